# plansidecar replicas. Each replica is independent (its own scenes and last-known state):
# see README.md in this folder before raising replicas.
# The token comes from a Secret you create (never commit it):
#   kubectl create secret generic plansidecar --from-literal=api-token="$(openssl rand -hex 32)"
apiVersion: apps/v1
kind: Deployment
metadata:
  name: plansidecar
  labels:
    app.kubernetes.io/name: plansidecar
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: plansidecar
  template:
    metadata:
      labels:
        app.kubernetes.io/name: plansidecar
    spec:
      terminationGracePeriodSeconds: 40  # SIGTERM drains in-flight plans (<= 30 s planning time)
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: plansidecar
          image: plansidecar:latest
          imagePullPolicy: IfNotPresent
          ports:
            - name: zmq
              containerPort: 5556
              protocol: TCP
          env:
            - name: PLANSIDECAR_HOST
              value: "0.0.0.0"
            - name: PLANSIDECAR_PORT
              value: "5556"
            - name: PLANSIDECAR_ROBOT
              value: "panda"
            # Keep equal to resources.requests.cpu: one planning worker per requested core.
            - name: PLANSIDECAR_WORKERS
              value: "2"
            # The HPA scales on CPU use, and a worker polling for its next job counts as CPU use
            # (up to 2 ms per plan at light load): off here, so utilisation means planning.
            - name: PLANSIDECAR_WORKER_LINGER_MS
              value: "0"
            - name: PLANSIDECAR_API_TOKEN
              valueFrom:
                secretKeyRef:
                  name: plansidecar
                  key: api-token
            - name: XDG_CACHE_HOME
              value: /cache
          resources:
            requests:
              cpu: "2"
              memory: 512Mi  # ~200 MiB per worker + ~35 MiB server (panda, measured)
            limits:
              memory: 2Gi
          # ping answers from the event loop even while every worker is busy planning, so a
          # long plan never fails a probe; it fails when the process is stuck or gone.
          startupProbe:
            exec:
              command: ["plansidecar", "ping", "--host", "127.0.0.1"]
            periodSeconds: 5
            timeoutSeconds: 5
            failureThreshold: 36  # up to 3 min to load the robot and build caches
          readinessProbe:
            exec:
              command: ["plansidecar", "ping", "--host", "127.0.0.1"]
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 2
          livenessProbe:
            exec:
              command: ["plansidecar", "ping", "--host", "127.0.0.1"]
            periodSeconds: 20
            timeoutSeconds: 5
            failureThreshold: 3
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: cache
              mountPath: /cache
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: cache
          emptyDir: {}
        - name: tmp
          emptyDir: {}
