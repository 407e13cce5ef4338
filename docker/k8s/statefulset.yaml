# The server pods. A StatefulSet, not a Deployment: consistent hashing needs
# one stable, distinct name per replica (mocapnet-0, mocapnet-1, ... in
# docker/nginx/servers-k8s.conf); a Deployment's pods have random names, and
# one Service name for all of them would defeat the hash (see that file).
# Pods are independent, so they start and stop in parallel.
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: mocapnet
spec:
  serviceName: mocapnet-pods
  replicas: 2
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: mocapnet
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mocapnet
    spec:
      # The server stops gracefully on SIGTERM within its HTTP read timeout;
      # its sessions live in Redis (configmap.yaml), so other pods continue them.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: server
          image: mocapnet:latest
          envFrom:
            - configMapRef:
                name: mocapnet-config
          ports:
            - name: http
              containerPort: 8080
            - name: zmq
              containerPort: 5555
          # From the measured resident memory (docker/README.md, "Memory"):
          # 230 MiB with both shipped models loaded, idle or under load, plus
          # ~18 KiB per session frame held. The request covers the models and
          # a few sessions; the limit the worst case that the session limits
          # of configmap.yaml allow (1.75 GiB).
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 2Gi
          # Loading the models takes a moment; until then neither probe runs.
          startupProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 2
            failureThreshold: 30
          # Ready: may get traffic. Only ready pods have a DNS name, so an
          # unready pod drops out of nginx's list (within its resolver's 5 s).
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
            timeoutSeconds: 2
          # Alive: restart a server that stopped answering at all.
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          # The server stops listening at once on SIGTERM (it has no drain
          # delay of its own): wait first, so that the pod's name is gone
          # from DNS and nginx's resolver (valid=5s) before it stops.
          lifecycle:
            preStop:
              exec:
                command: ["sleep", "7"]
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
