# Three ways in:
#  mocapnet       the entry point for HTTP: the nginx load balancer
#                 (nginx.yaml), which routes sessions by id to one pod.
#  mocapnet-pods  headless: one DNS name per ready server pod
#                 (mocapnet-0.mocapnet-pods, ...). nginx resolves these, and
#                 ZeroMQ clients may connect to one pod directly.
#  mocapnet-zmq   ZeroMQ through kube-proxy. It balances connections, not
#                 messages, so a session stays on the pod of the connection it
#                 was opened on; ClientIP affinity brings a reconnecting
#                 client back to the same pod. nginx does not proxy ZeroMQ.
apiVersion: v1
kind: Service
metadata:
  name: mocapnet
spec:
  selector:
    app.kubernetes.io/name: mocapnet-lb
  ports:
    - name: http
      port: 80
      targetPort: http
---
apiVersion: v1
kind: Service
metadata:
  name: mocapnet-pods
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: mocapnet
  ports:
    - name: http
      port: 8080
      targetPort: http
    - name: zmq
      port: 5555
      targetPort: zmq
---
apiVersion: v1
kind: Service
metadata:
  name: mocapnet-zmq
spec:
  selector:
    app.kubernetes.io/name: mocapnet
  sessionAffinity: ClientIP
  sessionAffinityConfig:
    clientIP:
      timeoutSeconds: 3600
  ports:
    - name: zmq
      port: 5555
      targetPort: zmq
