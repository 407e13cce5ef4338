# mocapnet behind nginx: 3 server replicas (up to 4 with --scale server=4:
# docker/nginx/servers-compose.conf lists them), sessions routed by id
# (docker/nginx/routing.conf). From the repository root:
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
    deploy:
      replicas: 3
    # No published ports: HTTP goes through nginx. ZeroMQ is not proxied
    # (nginx cannot route its messages by session); a ZeroMQ client runs in
    # this network and connects to one replica's address, e.g.
    #   docker compose exec server getent hosts server
    expose: ["8080", "5555"]
    stop_grace_period: 30s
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
