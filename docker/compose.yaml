# mocapnet behind nginx: 3 server replicas (up to 4 with --scale server=4:
# docker/nginx/servers-compose.conf lists them) sharing their sessions in
# Redis (any replica continues any session), sessions routed by id for cache
# locality (docker/nginx/routing.conf). From the repository root:
#   docker compose -f docker/compose.yaml up --build
# then the API is at http://127.0.0.1:8080 (see docker/README.md).
name: mocapnet

services:
  server:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: mocapnet:latest
    # The image's defaults (docker/Dockerfile) bind 0.0.0.0:8080 and
    # tcp://0.0.0.0:5555 inside the container; any other option is a
    # MOCAPNET_* variable (mocapnet-server --help).
    environment:
      MOCAPNET_LOG_LEVEL: info
      # Every request comes through nginx (X-Forwarded-For): per-client limits
      # count the real clients, not nginx.
      MOCAPNET_TRUST_FORWARDED_FOR: "1"
      # Sessions live in Redis, not in a replica (server/README.md, "Shared
      # session store"); MOCAPNET_MAX_SESSIONS then counts all replicas' sessions.
      MOCAPNET_SESSION_STORE: redis://redis:6379
    depends_on:
      redis:
    # In memory only: losing Redis loses the sessions (clients get 404
    # unknown_session; the replicas answer 503 session_store_unavailable and
    # /readyz 503 while it is away, and recover by themselves). For sessions
    # that outlive a Redis restart, give it a volume and --appendonly yes.
    # 7.0, the line of Debian 12's redis-server that the tests run.
    image: redis:7.0
    command: ["redis-server", "--save", "", "--appendonly", "no", "--maxmemory", "1gb",
              "--maxmemory-policy", "noeviction"]
    expose: ["6379"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
    restart: unless-stopped

  nginx:
    # 1.28: the first stable line whose open-source upstream knows `resolve`.
    image: nginx:1.28
    depends_on:
      server:
        condition: service_healthy
    ports:
      # The Docker host's loopback only; write "8080:8080" to publish it on
      # every interface on purpose.
      - "127.0.0.1:8080:8080"
    volumes:
      # Replaces the image's default site: routing.conf is the whole http
      # server, mocapnet-servers.conf its list of replicas.
      - ./nginx/routing.conf:/etc/nginx/conf.d/default.conf:ro
      - ./nginx/servers-compose.conf:/etc/nginx/mocapnet-servers.conf:ro
    restart: unless-stopped
