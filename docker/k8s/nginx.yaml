# The load balancer: open-source nginx with the routing rules of
# docker/nginx/routing.conf (the ConfigMap mocapnet-nginx is generated from
# that file and servers-k8s.conf by docker/kustomization.yaml). Every nginx
# replica computes the same hash ring from the same pod names, so any of them
# sends a session to the same pod.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mocapnet-lb
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: mocapnet-lb
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mocapnet-lb
    spec:
      containers:
        - name: nginx
          # 1.28: the first stable line whose open-source upstream knows `resolve`.
          image: nginx:1.28
          ports:
            - name: http
              containerPort: 8080
          volumeMounts:
            # Replaces the image's default site; routing.conf includes
            # mocapnet-servers.conf relative to /etc/nginx.
            - name: config
              mountPath: /etc/nginx/conf.d/default.conf
              subPath: routing.conf
            - name: config
              mountPath: /etc/nginx/mocapnet-servers.conf
              subPath: servers-k8s.conf
          resources:
            requests: {cpu: 100m, memory: 64Mi}
            limits: {memory: 256Mi}
          # TCP, not HTTP: /healthz would go through to the server pods, and
          # nginx is healthy even while they are not.
          readinessProbe:
            tcpSocket: {port: http}
            periodSeconds: 5
          livenessProbe:
            tcpSocket: {port: http}
            periodSeconds: 10
      volumes:
        - name: config
          configMap:
            name: mocapnet-nginx
