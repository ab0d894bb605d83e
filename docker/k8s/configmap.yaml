apiVersion: v1
kind: ConfigMap
metadata:
  name: medmeshd
  labels: {app.kubernetes.io/name: medmeshd}
data:
  MEDMESHD_HOST: "0.0.0.0"
  MEDMESHD_PORT: "8080"
  # workers × threads-per-job must not exceed the CPU limit below (medmeshd checks cgroup cpu.max).
  MEDMESHD_WORKERS: "2"
  MEDMESHD_THREADS_PER_JOB: "1"
  MEDMESHD_QUEUE: "16"
  MEDMESHD_MAX_BODY_MB: "256"
  MEDMESHD_MAX_VOXELS: "67108864"
  MEDMESHD_MAX_FACES: "5000000"
  MEDMESHD_DEADLINE_S: "120"
  MEDMESHD_JOB_TTL_S: "3600"
  MEDMESHD_GRACE_S: "30"
  # Jobs shared by every replica (docs/scaling.md): any pod answers for any job, and a job of a pod
  # that dies is finished by another. The password comes from the Secret (deployment.yaml).
  MEDMESHD_REDIS: "redis://medmesh-redis:6379"
  MEDMESHD_REDIS_VISIBILITY_S: "30"
  MEDMESHD_REDIS_MAX_ATTEMPTS: "3"
