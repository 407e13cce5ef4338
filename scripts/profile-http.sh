#!/usr/bin/env bash
# Where an HTTP estimate request's server time goes (server/README.md, "Where
# an HTTP request's time goes"): starts mocapnet-server pinned to core 1,
# loads it from core 0 with single-frame estimates (mocapnet-client loadtest,
# λ 1.0), samples the server's threads with perf (cpu-clock, DWARF call
# stacks) for a few seconds in the middle of the load, and prints the share of
# the server's samples per part of the request as a Markdown table.
# A sample belongs to the first of our functions found walking its stack from
# the leaf (so malloc under the reply's JSON counts as reply building, a futex
# wait under the batcher as queue); "kernel" is the part of each share spent
# in the kernel (system calls, scheduling, the loopback TCP stack).
# Usage: scripts/profile-http.sh [CONCURRENCY] [SECONDS]   (defaults 64, 6)
# Environment: PROFILE_HTTP_PORT (default 18180), PROFILE_HTTP_SERVER (the server binary,
# default build/bin/mocapnet-server). Needs perf (Debian linux-perf).
set -euo pipefail
cd "$(dirname "$0")/.."
concurrency="${1:-64}"
seconds="${2:-6}"
port="${PROFILE_HTTP_PORT:-18180}"
server_bin="${PROFILE_HTTP_SERVER:-build/bin/mocapnet-server}"  # another build, to compare
client_bin=build/bin/mocapnet-client
for b in "$server_bin" "$client_bin"; do [[ -x $b ]] || { echo "profile-http: build $b first" >&2; exit 1; }; done
command -v perf >/dev/null || { echo "profile-http: needs perf (apt-get install linux-perf)" >&2; exit 1; }
work=$(mktemp -d)
server_pid=""
cleanup() {
  [[ -n $server_pid ]] && { kill -TERM "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true; }
  rm -rf "$work"
}
trap cleanup EXIT

taskset -c 1 "$server_bin" --models models --http "127.0.0.1:$port" --zmq off --log-level warn \
  --max-connections-per-client 128 &
server_pid=$!
for _ in $(seq 1 100); do
  if "$client_bin" loadtest --server "http://127.0.0.1:$port" --requests 1 >/dev/null 2>&1; then break; fi
  sleep 0.2
done
taskset -c 0 "$client_bin" loadtest --server "http://127.0.0.1:$port" --concurrency "$concurrency" \
  --duration $((seconds + 4)) --frames-per-request 1 --lambda 1.0 --json >"$work/load.json" &
load_pid=$!
sleep 2  # connections set up, batches at their steady size
perf record -q -F 499 --call-graph dwarf,16384 -p "$server_pid" -o "$work/perf.data" -- sleep "$seconds" 2>/dev/null
wait "$load_pid"
perf script -i "$work/perf.data" --no-inline -F ip,sym,dso 2>/dev/null >"$work/stacks.txt"

jq -r '"concurrency \(.concurrency): \(.frames_per_second | round) frames/s, p50 \(.latency_ms.p50 * 100 | round / 100) ms, p99 \(.latency_ms.p99 * 100 | round / 100) ms (load: '"$(uptime | sed 's/.*load average: //')"')"' "$work/load.json"
echo
echo "| part | share of server CPU samples | of which kernel |"
echo "|---|---|---|"
# One sample per paragraph: its frames from the leaf down.
awk -v RS= '
  function part(frame) {
    if (frame ~ /Estimator::Estimate|MlpBank|BatchingEstimator::RunBatch/) return "estimate (forward pass)"
    if (frame ~ /BatchingEstimator::|CondVar|Mutex::/) return "queue: batcher hand-off, wakeups"
    if (frame ~ /Service::ParseRequest|ParseJson|ReadStateless|ParseDetections|SelectedPeople|FrameValues|Field\(|FindRefiner|ApplyProportions/) return "parse (JSON, fields, keypoints)"
    if (frame ~ /FrameJson|RowJson|JsonReply|HttpFront::Send|Service::Estimate|detail::serializer|EstimateReply/) return "reply building (JSON)"
    if (frame ~ /server::Connection::|ReplayStream|ServeConnection/) return "socket reads and writes (http_wire)"
    if (frame ~ /httplib::/) return "cpp-httplib (routing, headers)"
    if (frame ~ /Metrics::/) return "metrics"
    return ""
  }
  {
    n = split($0, lines, "\n")
    found = "other (threads starting, libc, kernel alone)"
    for (i = 1; i <= n; i++) { p = part(lines[i]); if (p != "") { found = p; break } }
    total++; count[found]++
    if (lines[1] ~ /kernel.kallsyms/) kernel[found]++
  }
  END {
    for (p in count) printf "| %s | %.1f %% | %.1f %% |\n", p, 100 * count[p] / total, 100 * kernel[p] / total
    printf "%d\n", total >"/dev/stderr"
  }' "$work/stacks.txt" 2>"$work/total" | sort -t'|' -k3 -rn
echo
echo "$(cat "$work/total") samples at 499 Hz over $seconds s."
