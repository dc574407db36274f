# Two ways in: a load-balanced Service that keeps each client on one replica (ClientIP
# affinity), and a headless Service whose DNS lists every ready pod for clients that hold
# several endpoints themselves (see README.md).
apiVersion: v1
kind: Service
metadata:
  name: plansidecar
  labels:
    app.kubernetes.io/name: plansidecar
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: plansidecar
  sessionAffinity: ClientIP
  sessionAffinityConfig:
    clientIP:
      timeoutSeconds: 10800
  ports:
    - name: zmq
      port: 5556
      targetPort: zmq
      protocol: TCP
---
apiVersion: v1
kind: Service
metadata:
  name: plansidecar-pods
  labels:
    app.kubernetes.io/name: plansidecar
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: plansidecar
  ports:
    - name: zmq
      port: 5556
      targetPort: zmq
      protocol: TCP
