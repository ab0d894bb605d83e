# The shared job store of the medmeshd replicas (docs/scaling.md): one Redis 7.0 with a volume, a
# password from the `medmeshd` Secret (key redis-password) and a NetworkPolicy that admits only
# medmeshd pods (hiredis 0.14 has no TLS, so Redis must stay on the private network). With a
# managed Redis instead, drop this file from kustomization.yaml and point MEDMESHD_REDIS at it.
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: medmesh-redis
  labels: {app.kubernetes.io/name: medmesh-redis}
spec:
  serviceName: medmesh-redis
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: medmesh-redis}
  template:
    metadata:
      labels: {app.kubernetes.io/name: medmesh-redis}
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        fsGroup: 999
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: redis
          image: redis:7.0-bookworm
          # Jobs are transient (they expire with MEDMESHD_JOB_TTL_S): append-only persistence keeps
          # queued work across a Redis restart; maxmemory bounds uploads and results in flight.
          args: ["--requirepass", "$(REDIS_PASSWORD)", "--appendonly", "yes", "--save", "",
                 "--maxmemory", "3gb", "--maxmemory-policy", "noeviction"]
          env:
            - name: REDIS_PASSWORD
              valueFrom:
                secretKeyRef: {name: medmeshd, key: redis-password}
          ports:
            - {name: redis, containerPort: 6379}
          readinessProbe:
            exec: {command: ["sh", "-c", "redis-cli -a \"$REDIS_PASSWORD\" --no-auth-warning ping | grep -q PONG"]}
            periodSeconds: 5
          resources:
            requests: {cpu: 500m, memory: 4Gi}
            limits: {cpu: "1", memory: 4Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: data, mountPath: /data}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests: {storage: 8Gi}
---
apiVersion: v1
kind: Service
metadata:
  name: medmesh-redis
  labels: {app.kubernetes.io/name: medmesh-redis}
spec:
  selector: {app.kubernetes.io/name: medmesh-redis}
  ports:
    - {name: redis, port: 6379, targetPort: redis}
---
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: medmesh-redis
spec:
  podSelector:
    matchLabels: {app.kubernetes.io/name: medmesh-redis}
  policyTypes: [Ingress]
  ingress:
    - from:
        - podSelector:
            matchLabels: {app.kubernetes.io/name: medmeshd}
      ports:
        - {protocol: TCP, port: 6379}
