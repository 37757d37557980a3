# The trainer: trains the autoencoder on the bootstrap, publishes it, and
# trains ActAIM from the coordinator's list once the campaign is done.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: runs
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests:
      storage: 5Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: trainer
spec:
  backoffLimit: 6
  template:
    metadata:
      labels:
        app.kubernetes.io/name: trainer
        actaim.io/coordinator-client: "true"
    spec:
      restartPolicy: OnFailure
      securityContext:
        runAsUser: 65534
        runAsGroup: 65534
        fsGroup: 65534
      containers:
        - name: trainer
          image: actaim-trainer
          args:
            - train
            - campaign
            - --coordinator=https://coordinator:50051
            - --tls-ca=/secrets/ca.crt
            - --out=/runs
            - --token-file=/secrets/token
          envFrom:
            - secretRef:
                name: s3
          resources:
            requests:
              cpu: "2"
              memory: 4Gi
          volumeMounts:
            - name: runs
              mountPath: /runs
            - name: token
              mountPath: /secrets
              readOnly: true
      volumes:
        - name: runs
          persistentVolumeClaim:
            claimName: runs
        - name: token
          secret:
            secretName: token
            defaultMode: 0400
