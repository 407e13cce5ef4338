#!/usr/bin/env bash
# Measures mocapnet-server with mocapnet-client loadtest on loopback and
# prints a Markdown table (client/README.md holds the last run): single-frame
# estimate round trips over HTTP and ZeroMQ at concurrency 1, 8 and 64, with
# dynamic batching on and off, for lambda 1.0 and 2.0; latency p50/p99 and
# throughput in frames/s. The script starts the server itself (once per
# batching mode, on the ports below) and stops it afterwards.
# Usage: scripts/measure-server.sh [SECONDS_PER_CELL]   (default 5; 24 cells, about 2.5 minutes)
# Environment: MEASURE_HTTP_PORT (default 18080), MEASURE_ZMQ_PORT (15555).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-5}"
http_port="${MEASURE_HTTP_PORT:-18080}"
zmq_port="${MEASURE_ZMQ_PORT:-15555}"
server_bin=build/bin/mocapnet-server
client_bin=build/bin/mocapnet-client
for b in "$server_bin" "$client_bin"; do [[ -x $b ]] || { echo "measure-server: build $b first" >&2; exit 1; }; done

server_pid=""
stop_server() {
  if [[ -n $server_pid ]]; then
    kill -TERM "$server_pid" 2>/dev/null || true
    wait "$server_pid" 2>/dev/null || true
    server_pid=""
  fi
}
trap stop_server EXIT

start_server() {  # batching mode: on | off
  "$server_bin" --models models --http "127.0.0.1:$http_port" --zmq "tcp://127.0.0.1:$zmq_port" \
    --batch "$1" --log-level warn --max-connections-per-client 128 &  # the load comes from one address
  server_pid=$!
  for _ in $(seq 1 100); do  # models load in about a second
    if "$client_bin" loadtest --server "http://127.0.0.1:$http_port" --requests 1 >/dev/null 2>&1; then return; fi
    sleep 0.2
  done
  echo "measure-server: the server did not come up" >&2
  exit 1
}

echo "| batching | protocol | λ | concurrency | p50 ms | p99 ms | frames/s | errors |"
echo "|---|---|---|---|---|---|---|---|"
for batch in on off; do
  start_server "$batch"
  for protocol in http zmq; do
    if [[ $protocol == http ]]; then server="http://127.0.0.1:$http_port"; else server="tcp://127.0.0.1:$zmq_port"; fi
    for lambda in 1.0 2.0; do
      for concurrency in 1 8 64; do
        report=$("$client_bin" loadtest --server "$server" --concurrency "$concurrency" --duration "$seconds" \
                   --frames-per-request 1 --lambda "$lambda" --timeout-ms 30000 --json || true)
        jq -r --arg batch "$batch" --arg lambda "$lambda" '"| \($batch) | \(.protocol) | \($lambda) | \(.concurrency) | " +
          "\(.latency_ms.p50 * 100 | round / 100) | \(.latency_ms.p99 * 100 | round / 100) | " +
          "\(.frames_per_second | round) | \(.requests - .succeeded) |"' <<<"$report"
      done
    done
  done
  stop_server
done
