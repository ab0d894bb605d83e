# Two medmeshd replicas sharing one Redis, behind one address (docs/scaling.md):
#   REDIS_PASSWORD=change-me docker compose -f docker/compose.scale.yaml up --build
# http://127.0.0.1:8080/ is the viewer and the API, served round robin by either replica; a job
# posted to one is answered by both, and a replica that is killed loses no job.
x-medmeshd: &medmeshd
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: medmesh/medmeshd:0.1.0
  environment:
    MEDMESHD_WORKERS: "1"
    MEDMESHD_THREADS_PER_JOB: "1"
    MEDMESHD_QUEUE: "32"  # with --redis: jobs queued or running across both replicas
    MEDMESHD_REDIS: "redis://redis:6379"
    MEDMESHD_REDIS_PASSWORD: "${REDIS_PASSWORD:?set REDIS_PASSWORD}"
    MEDMESHD_REDIS_VISIBILITY_S: "30"
  depends_on: [redis]
  cpus: 1
  mem_limit: 4g
  read_only: true
  tmpfs:
    - /tmp
  stop_grace_period: 40s
  restart: unless-stopped
services:
  redis:
    image: redis:7.0-bookworm
    command: ["redis-server", "--requirepass", "${REDIS_PASSWORD:?set REDIS_PASSWORD}", "--appendonly", "yes",
              "--save", "", "--maxmemory", "2gb", "--maxmemory-policy", "noeviction"]
    volumes:
      - redis-data:/data
    restart: unless-stopped
  medmeshd-a: *medmeshd
  medmeshd-b: *medmeshd
  # One address for the viewer and clients; nginx passes each request to either replica.
  front:
    image: nginx:1.24-bookworm
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - ./nginx-scale.conf:/etc/nginx/conf.d/default.conf:ro
    depends_on: [medmeshd-a, medmeshd-b]
    restart: unless-stopped
volumes:
  redis-data:
