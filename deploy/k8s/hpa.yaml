# Planning is CPU-bound and each replica runs one worker per requested core, so CPU
# utilisation (against requests.cpu) tracks queue pressure. Scale-down is slow so that
# clients pinned to a replica are not moved every few minutes.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: plansidecar
  labels:
    app.kubernetes.io/name: plansidecar
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: plansidecar
  minReplicas: 2
  maxReplicas: 8
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 600
      policies:
        - type: Pods
          value: 1
          periodSeconds: 300
