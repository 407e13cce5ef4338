#!/bin/bash
# The image's HEALTHCHECK: GET /healthz on the server's own HTTP port and
# succeed on 200. bash's /dev/tcp does the request, so the runtime image needs
# no curl (and none of curl's libraries). Bounded by `timeout`; Docker's
# --timeout bounds it too. Kubernetes does not use this: its probes are httpGet.
set -euo pipefail
port="${MOCAPNET_HTTP##*:}"  # MOCAPNET_HTTP is HOST:PORT
exec timeout 3 bash -c '
  exec 3<>"/dev/tcp/127.0.0.1/$1" || exit 1
  printf "GET /healthz HTTP/1.0\r\nHost: localhost\r\n\r\n" >&3
  read -r _ status _ <&3
  [[ "$status" == 200 ]]' healthcheck "$port"
