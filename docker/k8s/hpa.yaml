# Scales the server pods on CPU (inference is CPU-bound; memory barely moves
# with load, see docker/README.md). maxReplicas must not exceed the pods
# listed in docker/nginx/servers-k8s.conf (6).
#
# Every change of the pod count moves a share of the session ids to other pods
# (consistent hashing keeps it to about 1/N). With the sessions in Redis
# (configmap.yaml) none is lost: the new pod replays each moved session's
# frames once (0.3-0.45 s per 1000 frames, server/README.md). With
# MOCAPNET_SESSION_STORE=memory those sessions would be lost; scale-down stays
# slow for that case and to keep replays rare.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: mocapnet
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: StatefulSet
    name: mocapnet
  minReplicas: 2
  maxReplicas: 6
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleDown:
      # Longer than the session idle timeout (MOCAPNET_SESSION_IDLE, 300 s),
      # one pod at a time.
      stabilizationWindowSeconds: 600
      policies:
        - type: Pods
          value: 1
          periodSeconds: 300
