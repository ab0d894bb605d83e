# Scale on the shared queue (docs/scaling.md, "Autoscaling"): medmesh_shared_queue_depth is the
# number of jobs queued or running across all replicas, the same on every pod, so it is read as an
# External metric (prometheus-adapter rule in docs/scaling.md) with a target per replica. CPU stays
# as a floor for synchronous /v1/optimize traffic, which does not go through the queue.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: medmeshd
spec:
  scaleTargetRef: {apiVersion: apps/v1, kind: Deployment, name: medmeshd}
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: External
      external:
        metric: {name: medmesh_shared_queue_depth}
        # Two workers per pod (configmap.yaml): aim for two jobs in the system per replica.
        target: {type: AverageValue, averageValue: "2"}
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
