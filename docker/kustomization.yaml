# All Kubernetes objects of mocapnet:  kubectl apply -k docker/
# (`kubectl kustomize docker/` prints them). It lives here, not in k8s/, so
# that the nginx ConfigMap is generated from docker/nginx/, the one copy of the
# routing rules shared with compose.yaml and scripts/scale-out-test.sh.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
# docker/nginx/servers-k8s.conf names the pods with this namespace.
namespace: mocapnet
resources:
  - k8s/namespace.yaml
  - k8s/configmap.yaml
  - k8s/redis.yaml
  - k8s/statefulset.yaml
  - k8s/services.yaml
  - k8s/hpa.yaml
  - k8s/nginx.yaml
configMapGenerator:
  - name: mocapnet-nginx
    files:
      - nginx/routing.conf
      - nginx/servers-k8s.conf
images:
  # Where the image was pushed (docker/README.md, "Build").
  - name: mocapnet
    newName: mocapnet
    newTag: latest
