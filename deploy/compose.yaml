# The collection service as a cluster on one machine:
#
#   deploy/build-images
#   docker-compose -f deploy/compose.yaml up --scale worker=3
#
# s3 (SeaweedFS) holds the shards; the coordinator keeps the campaign in
# redb on a named volume; workers lease, simulate and upload; the trainer
# trains the depth autoencoder on the bootstrap shards, publishes it, and
# once the campaign is done trains ActAIM from the coordinator's shard
# list; Prometheus scrapes the coordinator and every worker. `init` makes
# the cluster's secrets once, into the `secrets` volume: the token, a CA and
# the coordinator's certificate. gRPC runs over TLS with the token on every
# call; metrics stay plain HTTP (they carry no secret). No image is pulled:
# deploy/build-images builds them all from the package registries.
version: "3.8"

x-actaim: &actaim
  image: actaim-lite:latest
  pull_policy: never
  user: "65534:65534"
  environment:
    AWS_ACCESS_KEY_ID: actaim
    AWS_SECRET_ACCESS_KEY: actaim-cluster
    AWS_REGION: us-east-1
    AWS_ENDPOINT_URL: http://s3:8333
    AWS_ALLOW_HTTP: "true"
    RUST_LOG: info
  volumes:
    - secrets:/secrets:ro
  networks: [cluster]

services:
  init:
    <<: *actaim
    user: "0:0"
    command: ["cluster", "init", "--secrets", "/secrets"]
    volumes:
      - secrets:/secrets
    restart: "no"

  s3:
    image: actaim-s3:latest
    pull_policy: never
    environment:
      S3_BUCKETS: actaim
    command:
      - server
      - -dir=/data
      - -ip=s3
      - -ip.bind=0.0.0.0
      - -master.port=9333
      - -volume.port=8080
      - -volume.max=0
      - -filer
      - -s3
      - -s3.port=8333
      - -s3.port.iceberg=0
      - -s3.port.lance=0
      - -metricsPort=0
    volumes:
      - s3data:/data
    networks: [cluster]

  coordinator:
    <<: *actaim
    command:
      - coordinator
      - --campaign=/etc/actaim/campaign.toml
      - --listen=0.0.0.0:50051
      - --metrics=0.0.0.0:9464
      - --data=/state
      - --token-file=/secrets/token
      - --tls-cert=/secrets/tls.crt
      - --tls-key=/secrets/tls.key
    volumes:
      - secrets:/secrets:ro
      - state:/state
      - ./campaign.toml:/etc/actaim/campaign.toml:ro
    depends_on:
      init:
        condition: service_completed_successfully
    healthcheck:
      test: ["CMD", "/usr/local/bin/actaim", "cluster", "health", "--coordinator", "https://127.0.0.1:50051", "--tls-ca", "/secrets/ca.crt"]
      interval: 2s
      timeout: 5s
      retries: 30
    restart: unless-stopped

  worker:
    <<: *actaim
    command:
      - worker
      - --coordinator=https://coordinator:50051
      - --tls-ca=/secrets/ca.crt
      - --store=s3://actaim/shards
      - --threads=1
      - --metrics=0.0.0.0:9465
      - --token-file=/secrets/token
    depends_on:
      coordinator:
        condition: service_healthy
      s3:
        condition: service_started
    # A worker exits 0 when the campaign is done; it is restarted only
    # after a failure (e.g. the store not up yet).
    restart: on-failure

  trainer:
    <<: *actaim
    image: actaim-trainer:latest
    command:
      - train
      - campaign
      - --coordinator=https://coordinator:50051
      - --tls-ca=/secrets/ca.crt
      - --out=/runs
      - --token-file=/secrets/token
    volumes:
      - secrets:/secrets:ro
      - runs:/runs
    depends_on:
      coordinator:
        condition: service_healthy
    restart: on-failure

  prometheus:
    image: actaim-prometheus:latest
    pull_policy: never
    command:
      - --config.file=/etc/prometheus/prometheus.yml
      - --storage.tsdb.path=/prometheus
    volumes:
      - ./prometheus.yml:/etc/prometheus/prometheus.yml:ro
    ports:
      - "127.0.0.1:9090:9090"
    networks: [cluster]

networks:
  cluster: {}

volumes:
  secrets: {}
  s3data: {}
  state: {}
  runs: {}
