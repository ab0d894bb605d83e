apiVersion: apps/v1
kind: Deployment
metadata:
  name: medmeshd
  labels: {app.kubernetes.io/name: medmeshd}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: medmeshd}
  template:
    metadata:
      labels: {app.kubernetes.io/name: medmeshd}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      # Longer than the deadline of a request plus the drain (MEDMESHD_GRACE_S) and preStop sleep.
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: medmeshd
          image: medmesh/medmeshd:0.1.0
          ports:
            - {name: http, containerPort: 8080}
          envFrom:
            - configMapRef: {name: medmeshd}
          env:
            - name: MEDMESHD_TOKEN
              valueFrom:
                secretKeyRef: {name: medmeshd, key: token, optional: true}
            - name: MEDMESHD_REDIS_PASSWORD
              valueFrom:
                secretKeyRef: {name: medmeshd, key: redis-password}
          # Guaranteed QoS: requests = limits, CPU-bound work sized to the quota.
          resources:
            requests: {cpu: "2", memory: 4Gi}
            limits: {cpu: "2", memory: 4Gi}
          startupProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
            failureThreshold: 3
          lifecycle:
            preStop:
              exec: {command: ["sleep", "5"]}  # let endpoints drop the pod before SIGTERM
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: tmp
          emptyDir: {sizeLimit: 2Gi}
