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
            - --tls-cert=/secrets/tls.crt
            - --tls-key=/secrets/tls.key
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9464
          # gRPC health over TLS: the kubelet's own grpc probe speaks only
          # plaintext, so the binary asks, trusting the cluster's CA.
          readinessProbe:
            exec:
              command: [/usr/local/bin/actaim, cluster, health, --coordinator, "https://127.0.0.1:50051", --tls-ca, /secrets/ca.crt]
            periodSeconds: 5
            timeoutSeconds: 5
          livenessProbe:
            exec:
              command: [/usr/local/bin/actaim, cluster, health, --coordinator, "https://127.0.0.1:50051", --tls-ca, /secrets/ca.crt]
            periodSeconds: 10
            timeoutSeconds: 5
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
            - name: secrets
              mountPath: /secrets
              readOnly: true
      volumes:
        - name: campaign
          configMap:
            name: campaign
        # token, ca.crt, tls.crt and tls.key in one folder.
        - name: secrets
          projected:
            defaultMode: 0400
            sources:
              - secret:
                  name: token
              - secret:
                  name: coordinator-tls
  volumeClaimTemplates:
    - metadata:
        name: state
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests:
            storage: 1Gi
