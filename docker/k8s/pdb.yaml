apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: medmeshd
spec:
  minAvailable: 1
  selector:
    matchLabels: {app.kubernetes.io/name: medmeshd}
