# CPU-bound service: scale on CPU. With a Prometheus adapter, medmesh_queue_depth (per pod) is the
# better signal (see the commented metric).
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: medmeshd
spec:
  scaleTargetRef: {apiVersion: apps/v1, kind: Deployment, name: medmeshd}
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
    # - type: Pods
    #   pods:
    #     metric: {name: medmesh_queue_depth}
    #     target: {type: AverageValue, averageValue: "4"}
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
