# Scrapes the coordinator and every worker: compose's DNS answers a
# service name with the address of each of its containers.
global:
  scrape_interval: 5s
scrape_configs:
  - job_name: coordinator
    dns_sd_configs:
      - names: [coordinator]
        type: A
        port: 9464
        refresh_interval: 5s
  - job_name: worker
    dns_sd_configs:
      - names: [worker]
        type: A
        port: 9465
        refresh_interval: 5s
