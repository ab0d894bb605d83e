# Local end-to-end: medmeshd with the shipped models on http://127.0.0.1:8080.
#   docker compose -f docker/compose.yaml up --build
services:
  medmeshd:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: medmesh/medmeshd:0.1.0
    ports:
      - "127.0.0.1:8080:8080"
    environment:
      MEDMESHD_WORKERS: "2"
      MEDMESHD_THREADS_PER_JOB: "1"
      MEDMESHD_QUEUE: "16"
      MEDMESHD_MAX_BODY_MB: "256"
      MEDMESHD_DEADLINE_S: "120"
      MEDMESHD_CORS_ORIGIN: "http://127.0.0.1:8000"
      # MEDMESHD_TOKEN: "change-me"
    cpus: 2
    mem_limit: 4g
    read_only: true
    tmpfs:
      - /tmp  # NIfTI uploads are decoded through a private temp file
    stop_grace_period: 40s  # > MEDMESHD_GRACE_S (30 s)
    restart: unless-stopped
