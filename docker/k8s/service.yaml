apiVersion: v1
kind: Service
metadata:
  name: medmeshd
  labels: {app.kubernetes.io/name: medmeshd}
spec:
  selector: {app.kubernetes.io/name: medmeshd}
  ports:
    - {name: http, port: 80, targetPort: http}
