#!/usr/bin/env bash
# Where an estimate request's time goes, over HTTP or ZeroMQ (server/README.md,
# "Where an HTTP request's time goes", "Where a ZeroMQ request's time goes"):
# starts mocapnet-server pinned to core 1, loads it from core 0 with
# single-frame estimates (mocapnet-client loadtest, λ 1.0), samples the
# server's threads and the load generator's with perf (cpu-clock, DWARF call
# stacks) for a few seconds in the middle of the load, and prints, for the
# server and then for the client, the share of that process's samples per part
# of the request and the CPU µs per request it makes (samples / 499 Hz over
# the requests answered in the sampled seconds) as Markdown tables.
# A sample belongs to the first of our functions found walking its stack from
# the leaf (so malloc under the reply's JSON counts as reply building, a futex
# wait under the batcher as queue); "kernel" is the part of each share spent
# in the kernel (system calls, scheduling, the loopback TCP stack). Over
# ZeroMQ, libzmq's code is told apart by the thread it runs on: called by our
# threads (poll, send, recv, the pipes to libzmq's I/O thread) or on libzmq's
# own I/O thread (TCP reads and writes, framing).
# Usage: scripts/profile-server.sh http|zmq [CONCURRENCY] [SECONDS]   (defaults 64, 6)
# Environment: PROFILE_PORT (default 18180), PROFILE_SERVER (the server binary,
# default build/bin/mocapnet-server), PROFILE_CLIENT (default
# build/bin/mocapnet-client), PROFILE_KEEP (a folder: the call stacks are kept there as
# server.txt and client.txt, one sample per paragraph, for a closer look). Needs perf (Debian linux-perf).
set -euo pipefail
cd "$(dirname "$0")/.."
protocol="${1:-}"
[[ $protocol == http || $protocol == zmq ]] || { echo "usage: $0 http|zmq [CONCURRENCY] [SECONDS]" >&2; exit 2; }
concurrency="${2:-64}"
seconds="${3:-6}"
port="${PROFILE_PORT:-${PROFILE_HTTP_PORT:-18180}}"
zmq_port=$((port + 1))
server_bin="${PROFILE_SERVER:-${PROFILE_HTTP_SERVER:-build/bin/mocapnet-server}}"  # another build, to compare
client_bin="${PROFILE_CLIENT:-build/bin/mocapnet-client}"
for b in "$server_bin" "$client_bin"; do [[ -x $b ]] || { echo "profile-server: build $b first" >&2; exit 1; }; done
command -v perf >/dev/null || { echo "profile-server: needs perf (apt-get install linux-perf)" >&2; exit 1; }
work=$(mktemp -d)
server_pid=""
cleanup() {
  [[ -n $server_pid ]] && { kill -TERM "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true; }
  rm -rf "$work"
}
trap cleanup EXIT

if [[ $protocol == http ]]; then zmq_flag=off; url="http://127.0.0.1:$port"; else
  zmq_flag="tcp://127.0.0.1:$zmq_port"; url="tcp://127.0.0.1:$zmq_port"; fi
taskset -c 1 "$server_bin" --models models --http "127.0.0.1:$port" --zmq "$zmq_flag" --log-level warn \
  --max-connections-per-client 128 &
server_pid=$!
for _ in $(seq 1 100); do
  if "$client_bin" loadtest --server "http://127.0.0.1:$port" --requests 1 >/dev/null 2>&1; then break; fi
  sleep 0.2
done
taskset -c 0 "$client_bin" loadtest --server "$url" --concurrency "$concurrency" \
  --duration $((seconds + 6)) --frames-per-request 1 --lambda 1.0 --json >"$work/load.json" &
load_pid=$!
sleep 2  # connections set up, batches at their steady size
# Each server thread's context switches and CPU time so far:
# "<tid> <name> <voluntary> <involuntary> <clock ticks>".
switches() {
  awk 'FNR == 1 { split(FILENAME, path, "/"); tid = path[5] }
       FILENAME ~ /status$/ && $1 == "Name:" { name[tid] = $2 }
       FILENAME ~ /status$/ && $1 == "voluntary_ctxt_switches:" { v[tid] = $2 }
       FILENAME ~ /status$/ && $1 == "nonvoluntary_ctxt_switches:" { n[tid] = $2 }
       FILENAME ~ /stat$/ { s = $0; sub(/.*\) /, "", s); split(s, f, " "); ticks[tid] = f[12] + f[13] }
       END { for (t in v) print t, name[t], v[t], n[t], ticks[t] }' \
    /proc/"$server_pid"/task/*/status /proc/"$server_pid"/task/*/stat 2>/dev/null | sort
}
switches >"$work/switches0"
perf record -q -F 499 --call-graph dwarf,16384 -p "$load_pid" -o "$work/client.data" -- sleep "$seconds" 2>/dev/null &
client_perf=$!
perf record -q -F 499 --call-graph dwarf,16384 -p "$server_pid" -o "$work/server.data" -- sleep "$seconds" 2>/dev/null
switches >"$work/switches1"
wait "$client_perf"
wait "$load_pid"
for side in server client; do
  perf script -i "$work/$side.data" --no-inline -F ip,sym,dso 2>/dev/null >"$work/$side.txt"
  [[ -n ${PROFILE_KEEP:-} ]] && mkdir -p "$PROFILE_KEEP" && cp "$work/$side.txt" "$PROFILE_KEEP/"
done

jq -r '"\(.protocol) concurrency \(.concurrency): \(.frames_per_second | round) frames/s, p50 \(.latency_ms.p50 * 1000 | round) µs, p99 \(.latency_ms.p99 * 1000 | round) µs (load: '"$(uptime | sed 's/.*load average: //')"')"' "$work/load.json"
requests=$(jq -r ".requests_per_second * $seconds" "$work/load.json")

# One sample per paragraph: its frames from the leaf down.
table() {  # side: server | client
  echo
  echo "| $1: part | share of its CPU samples | of which kernel | CPU µs per request |"
  echo "|---|---|---|---|"
  awk -v RS= -v side="$1" -v proto="$protocol" -v hz=499 -v requests="$requests" '
    function server_part(frame) {
      if (frame ~ /Estimator::Estimate|MlpBank|BatchingEstimator::RunBatch/) return "estimate (forward pass)"
      if (proto == "zmq" && frame ~ /ZmqFront::Outbox|ZmqFront::UnreadReplies/) return "hand-off to the I/O thread (outbox, eventfd, unread ledger)"
      if (frame ~ /BatchingEstimator::|CondVar|Mutex::/) return "queue: batcher hand-off, wakeups"
      if (frame ~ /Service::ParseRequest|ParseJson|ReadStateless|ParseDetections|SelectedPeople|FrameValues|Field\(|FindRefiner|ApplyProportions|ZmqFront::ReadRequest/) return "parse (JSON, fields, keypoints)"
      if (frame ~ /FrameJson|RowJson|JsonReply|HttpFront::Send|Service::Estimate|detail::serializer|EstimateReply|ReplyMessage/) return "reply building (JSON)"
      if (frame ~ /server::Connection::|ReplayStream|ServeConnection/) return "socket reads and writes (http_wire)"
      if (frame ~ /httplib::/) return "cpp-httplib (routing, headers)"
      if (frame ~ /Metrics::/) return "metrics"
      if (frame ~ /ZmqFront::/) return "front: poll loop, envelopes, queues (zmq_front.cpp)"
      return ""
    }
    function client_part(frame) {
      if (frame ~ /ZmqConnection::Message|EstimateBody|Worker::Next/) return "request building"
      if (frame ~ /ParseJson|ReadReply|basic_json/) return "reply parsing (JSON)"
      if (frame ~ /ZmqConnection::|HttpConnection::|httplib::/) return "connection: send, poll, receive"
      if (frame ~ /Worker::Run|Connection::Call|RunLoadTest/) return "load test bookkeeping"
      return ""
    }
    function part(frame) { return side == "server" ? server_part(frame) : client_part(frame) }
    {
      n = split($0, lines, "\n")
      found = ""
      in_zmq = 0
      for (i = 1; i <= n && found == ""; i++) {
        if (proto == "zmq" && lines[i] ~ /libzmq/) { in_zmq = 1; continue }
        p = part(lines[i])
        if (p == "") continue
        # libzmq called by one of our functions counts as libzmq, under that caller (poll, send, recv):
        found = in_zmq ? "libzmq called by our threads (poll, send, recv)" : p
      }
      if (found == "") found = in_zmq ? "libzmq I/O thread (TCP, framing, pipes)" : "other (threads starting, libc, kernel alone)"
      total++; count[found]++
      if (lines[1] ~ /kernel.kallsyms/) kernel[found]++
    }
    END {
      for (p in count) printf "| %s | %.1f %% | %.1f %% | %.1f |\n", p, 100 * count[p] / total, 100 * kernel[p] / total, count[p] / hz / requests * 1e6
      printf "%d\n", total >"/dev/stderr"
    }' "$work/$1.txt" 2>"$work/$1.total" | sort -t'|' -k3 -rn
  printf '| all | 100 %% | | %.1f |\n' "$(awk -v t="$(cat "$work/$1.total")" -v r="$requests" 'BEGIN { print t / 499 / r * 1e6 }')"
}
table server
table client
echo
# Per busy thread, by its name (mn-<role>, server/src/thread_name.h; libzmq's are ZMQbg/*).
echo "Server threads over the sampled seconds, per request: CPU µs, context switches voluntary / involuntary:" \
  "$(join "$work/switches0" "$work/switches1" | awk -v r="$requests" -v hz="$(getconf CLK_TCK)" '
    { v = $7 - $3; n = $8 - $4; c = ($9 - $5) / hz * 1e6 / r
      if (v + n > 0.005 * r) printf "%s %s: %.0f µs, %.2f / %.2f; ", $2, $1, c, v / r, n / r }')"
echo "$(cat "$work/server.total") server and $(cat "$work/client.total") client samples at 499 Hz over $seconds s," \
  "$(printf %.0f "$requests") requests."
