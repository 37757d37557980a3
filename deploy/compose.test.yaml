# deploy/test-cluster's overrides of compose.yaml: its campaign, a quick
# trainer, and no published port (the test reaches Prometheus over the
# cluster's network).
version: "3.8"
services:
  coordinator:
    volumes:
      - ./campaign-test.toml:/etc/actaim/campaign.toml:ro
  trainer:
    command:
      - train
      - campaign
      - --coordinator=https://coordinator:50051
      - --tls-ca=/secrets/ca.crt
      - --out=/runs
      - --token-file=/secrets/token
      - --epochs=1
      - --poll-s=1
