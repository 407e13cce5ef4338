#!/usr/bin/env bash
# Sessions in memory vs in the shared Redis store (server/README.md, "Shared
# session store"): real processes on loopback, Debian's redis-server without
# persistence, mocapnet-server with lambda 1.0 only.
#
#   bash scripts/measure-session-store.sh [--requests 600]
#
# 1. Append latency and throughput: `mocapnet-client loadtest --sessions`
#    (each worker its own session, numbered one-frame appends) at
#    concurrency 1 and 8 against a memory-store server and a Redis-store one.
# 2. Takeover cost: a session of 1000 frames appended on replica A (10
#    appends of 100), then its BVH fetched on replica B twice: the first
#    fetch replays the 1000 frames from Redis, the second only formats the
#    BVH; the difference is the replay. Median of 3 sessions. And the Redis
#    memory one such session uses (MEMORY USAGE of its keys).
# 3. Routing by session id or not: 200 numbered one-frame appends of one
#    session sent by curl all to replica A, or alternating between A and B
#    (each append then first replays the one the other replica committed):
#    the mean server time per append (the replicas' request histograms).
# Prints a markdown table. Bounded in time; stops everything it started.
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ -z "${MOCAPNET_MEASURE_BOUNDED:-}" ]]; then
  MOCAPNET_MEASURE_BOUNDED=1 exec timeout -k 10 600 bash "$0" "$@"
fi
requests=600
while (($#)); do
  case "$1" in
    --requests) requests="$2"; shift 2 ;;
    *) echo "usage: $0 [--requests N]" >&2; exit 2 ;;
  esac
done
bin=build/bin
for b in mocapnet-server mocapnet-client; do
  [[ -x "$bin/$b" ]] || { echo "measure-session-store: $bin/$b missing; run bash scripts/build.sh" >&2; exit 2; }
done
[[ -x /usr/bin/redis-server ]] || { echo "measure-session-store: no /usr/bin/redis-server (bash scripts/install-deps.sh)" >&2; exit 2; }

work=$(mktemp -d /tmp/mocapnet-session-store.XXXXXX)
pids=()
cleanup() {
  local pid
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT

mkdir -p "$work/models"
ln -s "$PWD/models/lambda-1.0" "$work/models/lambda-1.0"
ln -s "$PWD/models/channel-limits.json" "$work/models/channel-limits.json"

redis_port=$((20000 + RANDOM % 30000))
/usr/bin/redis-server --port "$redis_port" --bind 127.0.0.1 --save '' --appendonly no --loglevel warning \
  >"$work/redis.log" 2>&1 &
pids+=($!)
store="redis://127.0.0.1:$redis_port"

# start NAME STORE: a server on a free port; sets port_NAME.
start() {
  "$bin/mocapnet-server" --models "$work/models" --http 127.0.0.1:0 --zmq off --log-json --session-store "$2" \
    >"$work/$1.log" 2>&1 &
  pids+=($!)
}
port_of() {
  local port="" _
  for _ in $(seq 1 120); do
    port=$(grep -o '"http":"127.0.0.1:[0-9]*"' "$work/$1.log" | grep -o '[0-9]*"$' | tr -d '"' || true)
    [[ -n "$port" ]] && { echo "$port"; return; }
    sleep 0.5
  done
  echo "measure-session-store: $1 did not start: $(tail -3 "$work/$1.log")" >&2
  exit 1
}
start memory memory
start a "$store"
start b "$store"
memory=$(port_of memory) a=$(port_of a) b=$(port_of b)
curl -sf --max-time 5 "http://127.0.0.1:$a/readyz" >/dev/null || { echo "measure-session-store: the Redis replica is not ready" >&2; exit 1; }

# loadtest PORT C: "frames/s p50 p90 p99" of numbered one-frame appends.
loadtest() {
  "$bin/mocapnet-client" loadtest --server "http://127.0.0.1:$1" --sessions --concurrency "$2" \
    --requests "$requests" --json | jq -r '"\(.requests_per_second) \(.latency_ms.p50) \(.latency_ms.p90) \(.latency_ms.p99)"'
}

echo "| store | concurrency | appends/s (1 frame each) | latency p50 ms | p90 ms | p99 ms |"
echo "|---|---|---|---|---|---|"
for c in 1 8; do
  for s in memory redis; do
    port=$memory
    [[ $s == redis ]] && port=$a
    read -r rps p50 p90 p99 < <(loadtest "$port" "$c")
    printf '| %s | %d | %.0f | %.2f | %.2f | %.2f |\n' "$s" "$c" "$rps" "$p50" "$p90" "$p99"
  done
done

# ---- takeover: 1000 frames on A, the BVH on B -------------------------------
walk=proto/examples/walk-request.json
for k in $(seq 0 9); do
  jq -c --argjson k "$k" '{first_frame: (100 * $k), frames: [range(0; 100) as $i | .frames[(100 * $k + $i) % 120]]}' \
    "$walk" >"$work/part-$k.json"
done
time_get() { curl -sf --max-time 60 -o /dev/null -w '%{time_total}' "$1"; }
replays=() formats=()
for run in 1 2 3; do
  id=$(curl -sf --max-time 10 -H 'Content-Type: application/json' -d '{"width":1920,"height":1080}' \
    "http://127.0.0.1:$a/v1/sessions" | jq -r .session)
  for k in $(seq 0 9); do
    curl -sf --max-time 30 -o /dev/null -H 'Content-Type: application/json' --data-binary @"$work/part-$k.json" \
      "http://127.0.0.1:$a/v1/sessions/$id/frames"
  done
  if ((run == 1)); then  # what one session of 1000 frames holds in Redis (redis-cli: redis-tools, redis-server's dependency)
    bytes=0
    for key in meta inputs rows; do
      bytes=$((bytes + $(redis-cli -p "$redis_port" MEMORY USAGE "mocapnet:session:$id:$key" SAMPLES 0)))
    done
  fi
  first=$(time_get "http://127.0.0.1:$b/v1/sessions/$id/bvh")
  second=$(time_get "http://127.0.0.1:$b/v1/sessions/$id/bvh")
  replays+=("$(awk -v a="$first" -v b="$second" 'BEGIN {print a - b}')") formats+=("$second")
  curl -sf --max-time 10 -o /dev/null -X DELETE "http://127.0.0.1:$a/v1/sessions/$id"
done
median() { printf '%s\n' "$@" | sort -g | sed -n 2p; }
replayed=$(curl -sf "http://127.0.0.1:$b/metrics" | awk '/^mocapnet_session_replayed_frames_total/ {print $2}')

# ---- routing by id or not: one session's appends on one replica, or alternating
# Server time per append (the replicas' own request histograms: the client's
# process start-up, here ~90 ms a curl, is not the server's).
# frames_route PORT: "sum count" of the append route's request durations.
frames_route() {
  curl -sf --max-time 5 "http://127.0.0.1:$1/metrics" | awk '
    /^mocapnet_request_duration_seconds_(sum|count)\{protocol="http",route="\/v1\/sessions\/\{id\}\/frames"\}/ {
      if ($1 ~ /_sum/) s = $2; else c = $2 }
    END {print s + 0, c + 0}'
}
# stream PORT_EVEN PORT_ODD: mean server milliseconds of 200 numbered one-frame appends in turn.
jq -c '.frames[0]' "$walk" >"$work/frame.json"
stream() {
  local id k port s0 c0 s1 c1 t0 u0 t1 u1
  id=$(curl -sf --max-time 10 -H 'Content-Type: application/json' -d '{"width":1920,"height":1080}' \
    "http://127.0.0.1:$1/v1/sessions" | jq -r .session)
  read -r s0 c0 < <(frames_route "$1")
  read -r t0 u0 < <(frames_route "$2")
  for ((k = 0; k < 200; k++)); do
    port=$1
    ((k % 2)) && port=$2
    { printf '{"first_frame":%d,"frame":' "$k"; cat "$work/frame.json"; printf '}'; } |
      curl -sf --max-time 10 -o /dev/null -H 'Expect:' -H 'Content-Type: application/json' --data-binary @- \
        "http://127.0.0.1:$port/v1/sessions/$id/frames"
  done
  read -r s1 c1 < <(frames_route "$1")
  read -r t1 u1 < <(frames_route "$2")
  if [[ $1 == "$2" ]]; then t1=$t0 u1=$u0; fi  # one replica: counted once
  awk -v a="$s0" -v b="$s1" -v c="$t0" -v d="$t1" -v n="$c0" -v m="$c1" -v o="$u0" -v p="$u1" \
    'BEGIN {print 1000 * ((b - a) + (d - c)) / ((m - n) + (p - o))}'
}
same=$(stream "$a" "$a")
alternating=$(stream "$a" "$b")
echo
printf 'takeover of a 1000-frame session: replay %.0f ms (median of 3; the BVH itself %.0f ms); replica B replayed %s frames\n' \
  "$(awk -v s="$(median "${replays[@]}")" 'BEGIN {print s * 1000}')" \
  "$(awk -v s="$(median "${formats[@]}")" 'BEGIN {print s * 1000}')" "$replayed"
printf 'one session, 200 numbered one-frame appends: all on one replica %.2f ms per append (server time), alternating between two %.2f ms\n' \
  "$same" "$alternating"
printf 'Redis memory of that session: %d bytes (%.2f KiB per frame)\n' "$bytes" "$(awk -v b="$bytes" 'BEGIN {print b / 1000 / 1024}')"
