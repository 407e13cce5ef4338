# The shared session store of the server pods (MOCAPNET_SESSION_STORE in
# configmap.yaml): one Redis, in memory only (--save '' --appendonly no).
# Losing it loses the sessions (clients get 404 unknown_session, the pods
# answer 503 session_store_unavailable and /readyz 503 while it is away, and
# recover by themselves when it is back). For sessions that survive a Redis
# restart, add a PersistentVolumeClaim and --appendonly yes. The server talks
# to one address (no Sentinel or Cluster support): a Redis that survives its
# node needs a proxy in front that follows the primary (not done here).
# Memory: 1.90 KiB per session frame (inputs and rows; measured,
# server/README.md "Shared session store"), so 16 sessions of
# 5400 frames fit in 256 MiB; maxmemory refuses writes beyond it (the pods
# then answer 503) rather than evicting sessions.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mocapnet-redis
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: mocapnet-redis
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mocapnet-redis
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
      containers:
        - name: redis
          # Debian's Redis 7.0, as the tests use.
          image: redis:7.0
          args: ["--save", "", "--appendonly", "no", "--maxmemory", "400mb", "--maxmemory-policy", "noeviction",
                 "--protected-mode", "no"]
          ports:
            - name: redis
              containerPort: 6379
          resources:
            requests: {cpu: 100m, memory: 128Mi}
            limits: {memory: 512Mi}
          readinessProbe:
            exec: {command: ["redis-cli", "ping"]}
            periodSeconds: 5
          livenessProbe:
            tcpSocket: {port: redis}
            periodSeconds: 10
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
---
apiVersion: v1
kind: Service
metadata:
  name: mocapnet-redis
spec:
  selector:
    app.kubernetes.io/name: mocapnet-redis
  ports:
    - name: redis
      port: 6379
      targetPort: redis
