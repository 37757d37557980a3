# The collection service on Kubernetes: `kubectl apply -k deploy/k8s` (after
# pushing the images to your registry and setting `images:` below, and the
# secrets in secrets/). Rendered and checked against the Kubernetes schemas
# offline by deploy/check-k8s.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: actaim
labels:
  - pairs:
      app.kubernetes.io/part-of: actaim
    includeSelectors: false
resources:
  - namespace.yaml
  - coordinator.yaml
  - worker.yaml
  - trainer.yaml
  - network-policy.yaml
configMapGenerator:
  - name: campaign
    files:
      - campaign.toml
secretGenerator:
  # What every client holds: the shared bearer token and the cluster's CA
  # (make both, and the coordinator's certificate below, with
  # `actaim cluster init --secrets DIR`).
  - name: token
    files:
      - token=secrets/token
      - ca.crt=secrets/ca.crt
  # The coordinator's certificate and key: mounted by the coordinator only.
  - name: coordinator-tls
    type: kubernetes.io/tls
    files:
      - tls.crt=secrets/tls.crt
      - tls.key=secrets/tls.key
  # The S3 store: AWS_* variables (endpoint, region, keys).
  - name: s3
    envs:
      - secrets/s3.env
images:
  # Point these at your registry: e.g. newName: registry.example/actaim-lite
  - name: actaim-lite
    newTag: latest
  - name: actaim-trainer
    newTag: latest
