#!/usr/bin/env bash
# Measures mocapnet-server with mocapnet-client loadtest on loopback against
# the estimator alone, and prints a Markdown table (client/README.md holds the
# last run): single-frame estimate round trips over HTTP and ZeroMQ at
# concurrency 1, 8 and 64 for lambda 1.0 and 2.0, with the server pinned to
# core 1 and the load generator to core 0 (taskset), and `mocapnet bench` (the
# estimator in process, one thread) on core 1 in the same run. Per cell:
# frames/s, its ratio to the in-process batch-64 rate of that lambda, latency
# p50 / p99 and p99 / p50; at concurrency 1 also the round trip (p50) minus
# the in-process single frame, which is what the protocol costs; and the
# mean frames per forward pass over the cell's runs (the server's
# mocapnet_batch_frames histogram, warm-up requests included) and the
# server's CPU time (user + system, /proc/PID/stat) per request over the
# cell's runs, which the other load on the machine changes far less than
# frames/s. Each cell
# runs REPEATS times and every column is the median of its runs. The script
# starts the server itself (once per batching mode, on the ports below) and
# stops it afterwards; server and bench use the same weights (the bench's
# default unless MEASURE_WEIGHTS says).
# Usage: scripts/measure-server.sh [SECONDS_PER_RUN] [REPEATS]   (default 5, 3: 12 cells, about 3.5 minutes)
# Environment: MEASURE_HTTP_PORT (default 18080), MEASURE_ZMQ_PORT (15555),
#   MEASURE_BATCHING ("on"; "on off" adds the rows without batching),
#   MEASURE_CONCURRENCY ("1 8 64"), MEASURE_WEIGHTS (fp32, bf16 or int8),
#   MEASURE_SERVER_FLAGS (more server options, e.g. "--batch-pacing off"),
#   MEASURE_SERVER (the server binary, default build/bin/mocapnet-server).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-5}"
repeats="${2:-3}"
http_port="${MEASURE_HTTP_PORT:-18080}"
zmq_port="${MEASURE_ZMQ_PORT:-15555}"
server_bin=${MEASURE_SERVER:-build/bin/mocapnet-server}  # another build, to compare
client_bin=build/bin/mocapnet-client
bench_bin=build/bin/mocapnet
for b in "$server_bin" "$client_bin" "$bench_bin"; do [[ -x $b ]] || { echo "measure-server: build $b first" >&2; exit 1; }; done
server_core=1
client_core=0

# The estimator in process for one lambda: "<weights> <single-frame ms> <batch-64 frames/s>".
bench() {
  taskset -c "$server_core" "$bench_bin" bench --lambda "$1" ${MEASURE_WEIGHTS:+--weights "$MEASURE_WEIGHTS"} |
    awk -F'|' -v l="$1" '$2 + 0 == l + 0 && $3 ~ /[a-z]/ { gsub(/ /, ""); sub(/ms/, "", $5); print $3, $5, $8 }'
}
declare -A inprocess
for lambda in 1.0 2.0; do
  inprocess[$lambda]=$(bench "$lambda")
  [[ -n ${inprocess[$lambda]} ]] || { echo "measure-server: mocapnet bench printed no row for lambda $lambda" >&2; exit 1; }
done
weights=$(cut -d' ' -f1 <<<"${inprocess[1.0]}")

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
  taskset -c "$server_core" "$server_bin" --models models --http "127.0.0.1:$http_port" \
    --zmq "tcp://127.0.0.1:$zmq_port" --batch "$1" --weights "$weights" --log-level warn \
    --max-connections-per-client 128 ${MEASURE_SERVER_FLAGS:-} &  # the load comes from one address
  server_pid=$!
  for _ in $(seq 1 100); do  # models load in about a second
    if "$client_bin" loadtest --server "http://127.0.0.1:$http_port" --requests 1 >/dev/null 2>&1; then return; fi
    sleep 0.2
  done
  echo "measure-server: the server did not come up" >&2
  exit 1
}

# Frames and forward passes of one lambda so far (the server's batch histogram): "<frames> <passes>".
batches() {
  curl -sf "http://127.0.0.1:$http_port/metrics" | awk -v l="$1" '
    index($0, "mocapnet_batch_frames_sum{lambda=\"" l "\"}") == 1 { f = $2 }
    index($0, "mocapnet_batch_frames_count{lambda=\"" l "\"}") == 1 { n = $2 }
    END { print f + 0, n + 0 }'
}

# One cell: the medians of `repeats` loadtest runs as "frames/s p50 p99 p99/p50 errors".
cell() {  # server URL, lambda, concurrency
  for _ in $(seq 1 "$repeats"); do
    taskset -c "$client_core" "$client_bin" loadtest --server "$1" --concurrency "$3" --duration "$seconds" \
      --frames-per-request 1 --lambda "$2" --timeout-ms 30000 --json || true
  done | jq -rs 'def median: sort | .[length / 2 | floor];
    [(map(.frames_per_second) | median), (map(.latency_ms.p50) | median), (map(.latency_ms.p99) | median),
     (map(.latency_ms.p99 / .latency_ms.p50) | median), (map(.requests - .succeeded) | add), (map(.requests) | add)] | @tsv'
}

# The server's CPU time so far (user + system), in clock ticks.
server_ticks() { awk '{ print $14 + $15 }' "/proc/$server_pid/stat"; }
ticks_per_second=$(getconf CLK_TCK)

echo "In process (\`mocapnet bench\`, core $server_core, $weights weights): λ 1.0 single frame" \
  "$(cut -d' ' -f2 <<<"${inprocess[1.0]}") ms, batch 64 $(cut -d' ' -f3 <<<"${inprocess[1.0]}") frames/s;" \
  "λ 2.0 $(cut -d' ' -f2 <<<"${inprocess[2.0]}") ms, $(cut -d' ' -f3 <<<"${inprocess[2.0]}") frames/s." \
  "Load: $(uptime | sed 's/.*load average: /load average /')."
echo
echo "| batching | protocol | λ | concurrency | frames/s | × in-process batch 64 | p50 ms | p99 ms | p99 / p50 | p50 − in-process single frame, ms | frames per forward pass | server CPU µs per request | errors |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for batch in ${MEASURE_BATCHING:-on}; do
  start_server "$batch"
  for protocol in http zmq; do
    if [[ $protocol == http ]]; then server="http://127.0.0.1:$http_port"; else server="tcp://127.0.0.1:$zmq_port"; fi
    for lambda in 1.0 2.0; do
      read -r _ single batch64 <<<"${inprocess[$lambda]}"
      for concurrency in ${MEASURE_CONCURRENCY:-1 8 64}; do
        read -r frames0 passes0 < <(batches "$lambda")
        ticks0=$(server_ticks)
        read -r fps p50 p99 spread errors requests < <(cell "$server" "$lambda" "$concurrency")
        ticks1=$(server_ticks)
        read -r frames1 passes1 < <(batches "$lambda")
        awk -v b="$batch" -v p="$protocol" -v l="$lambda" -v c="$concurrency" -v fps="$fps" -v p50="$p50" \
            -v p99="$p99" -v s="$spread" -v e="$errors" -v single="$single" -v b64="$batch64" \
            -v f="$((frames1 - frames0))" -v n="$((passes1 - passes0))" -v t="$((ticks1 - ticks0))" \
            -v hz="$ticks_per_second" -v r="$requests" 'BEGIN {
          extra = c == 1 ? sprintf("%.2f", p50 - single) : "—"
          printf "| %s | %s | %s | %s | %d | %.2f | %.2f | %.2f | %.1f | %s | %.1f | %.0f | %d |\n",
                 b, p, l, c, fps + 0.5, fps / b64, p50, p99, s, extra, (n > 0 ? f / n : 0),
                 (r > 0 ? t / hz * 1e6 / r : 0), e }'
      done
    done
  done
  stop_server
done
# The machine's other load drifts: the estimator again, after the cells, for comparison.
echo
echo "In process again after the cells: λ 1.0 $(bench 1.0 | cut -d' ' -f3) frames/s, λ 2.0 $(bench 2.0 | cut -d' ' -f3)" \
  "frames/s (batch 64). Load: $(uptime | sed 's/.*load average: /load average /')."
