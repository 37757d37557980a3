# Only workers and the trainer reach the coordinator's gRPC port; its
# metrics port is open to scrapers.
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: coordinator
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: coordinator
  policyTypes: [Ingress]
  ingress:
    - from:
        - podSelector:
            matchLabels:
              actaim.io/coordinator-client: "true"
      ports:
        - port: 50051
    - ports:
        - port: 9464
