# The server's configuration: every option of mocapnet-server has a MOCAPNET_*
# variable (mocapnet-server --help); the pods read them all from here. The
# listen addresses are the image's defaults (docker/Dockerfile) and are not
# repeated here.
apiVersion: v1
kind: ConfigMap
metadata:
  name: mocapnet-config
data:
  MOCAPNET_LOG_LEVEL: info
  MOCAPNET_LOG_JSON: "1"
  # Sessions live in one pod's memory, about 18 KiB per frame held (measured,
  # docker/README.md "Memory"). The binary's defaults (64 sessions of up to
  # 18000 frames) would allow ~20 GiB; these keep the worst case,
  # 16 x 5400 x 18 KiB + the models' 230 MiB = 1.75 GiB, under the pod's
  # memory limit (statefulset.yaml). 5400 frames: 3 minutes at 30 fps.
  MOCAPNET_MAX_SESSIONS: "16"
  MOCAPNET_MAX_SESSION_FRAMES: "5400"
  MOCAPNET_SESSION_IDLE: "300"
  # Every request comes through nginx, which sets X-Forwarded-For: per-client
  # limits (sessions per client, --rate-limit) then count the real clients.
  MOCAPNET_TRUST_FORWARDED_FOR: "1"
  # Sessions live in Redis (redis.yaml), so any pod continues any session and
  # a pod's death or a scale change loses none (server/README.md, "Shared
  # session store"). MOCAPNET_MAX_SESSIONS and _PER_CLIENT then count the
  # sessions of all pods together; a pod caches at most that many.
  MOCAPNET_SESSION_STORE: redis://mocapnet-redis:6379
  # The forward-pass threads of a pod: match the CPU limit in statefulset.yaml.
  MOCAPNET_COMPUTE_THREADS: "2"
