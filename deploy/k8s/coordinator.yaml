# One coordinator: its campaign state (redb) on a PersistentVolumeClaim, so
# that a rescheduled pod resumes the campaign.
apiVersion: v1
kind: Service
metadata:
  name: coordinator
spec:
  selector:
    app.kubernetes.io/name: coordinator
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
    - name: metrics
      port: 9464
      targetPort: metrics
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: coordinator
spec:
  serviceName: coordinator
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: coordinator
  template:
    metadata:
      labels:
        app.kubernetes.io/name: coordinator
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      securityContext:
        runAsUser: 65534
        runAsGroup: 65534
        fsGroup: 65534
      containers:
        - name: coordinator
          image: actaim-lite
          args:
            - coordinator
            - --campaign=/etc/actaim/campaign.toml
            - --listen=0.0.0.0:50051
            - --metrics=0.0.0.0:9464
            - --data=/state
            - --token-file=/secrets/token
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9464
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            failureThreshold: 6
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
          volumeMounts:
            - name: state
              mountPath: /state
            - name: campaign
              mountPath: /etc/actaim
              readOnly: true
            - name: token
              mountPath: /secrets
              readOnly: true
      volumes:
        - name: campaign
          configMap:
            name: campaign
        - name: token
          secret:
            secretName: token
            defaultMode: 0400
  volumeClaimTemplates:
    - metadata:
        name: state
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests:
            storage: 1Gi
