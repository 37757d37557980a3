# The workers: scale `replicas`. Each pod is named after itself (its host
# name), so a restarted pod settles what its predecessor left in the store.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: worker
spec:
  replicas: 3
  selector:
    matchLabels:
      app.kubernetes.io/name: worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: worker
        actaim.io/coordinator-client: "true"
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9465"
        prometheus.io/path: /metrics
    spec:
      securityContext:
        runAsUser: 65534
        runAsGroup: 65534
      # Room for the batch in hand (the preStop below waits for it).
      terminationGracePeriodSeconds: 180
      containers:
        - name: worker
          image: actaim-lite
          args:
            - worker
            - --coordinator=https://coordinator:50051
            - --tls-ca=/secrets/ca.crt
            - --store=s3://actaim/shards
            - --threads=1
            - --metrics=0.0.0.0:9465
            - --token-file=/secrets/token
          envFrom:
            - secretRef:
                name: s3
          ports:
            - name: metrics
              containerPort: 9465
          lifecycle:
            preStop:
              # Finish the batch in hand, commit it, then stop.
              exec:
                command: ["/usr/local/bin/actaim", "cluster", "drain", "--pid", "1", "--timeout-s", "170"]
          resources:
            # One CPU per simulation thread (--threads).
            requests:
              cpu: "1"
              memory: 1Gi
            limits:
              memory: 2Gi
          volumeMounts:
            - name: token
              mountPath: /secrets
              readOnly: true
            - name: spool
              mountPath: /tmp
      volumes:
        - name: token
          secret:
            secretName: token
            defaultMode: 0400
        - name: spool
          emptyDir: {}
