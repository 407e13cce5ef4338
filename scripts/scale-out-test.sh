#!/usr/bin/env bash
# Scale-out test with real components on loopback only: R mocapnet-server
# replicas behind Debian's nginx, routed by docker/nginx/routing.conf (the
# same file compose and Kubernetes use), driven by an independent bash + curl
# client through nginx. Not run by CI.
#
#   bash scripts/scale-out-test.sh [--replicas 3] [--sessions 12] [--frames 40]
#
# Phase 1: S parallel sessions of F numbered one-frame appends each; every
#   session's BVH must hold F frames + the T-pose frame, equal to the same
#   frames converted at once by the stateless POST /v1/bvh (so: complete and
#   in order), and the load must spread over all replicas (each replica's own
#   /metrics, read directly).
# Phase 2: the same, slower, and one replica is killed (SIGKILL) mid-run:
#   with Redis every session must complete; in memory exactly the sessions
#   that lived on it may fail, each reported by the client with the server's
#   answer, and every other session must complete.
# Then, if build/bin/mocapnet-client is built, its session load test through
# nginx, spread over the replicas.
# Exit 0 only if all of that holds. Everything is bounded in time and every
# process it starts is stopped on exit; the logs stay in the printed folder.
set -euo pipefail
cd "$(dirname "$0")/.."

# The whole run is bounded: re-run under timeout once.
if [[ -z "${MOCAPNET_SCALE_OUT_BOUNDED:-}" ]]; then
  MOCAPNET_SCALE_OUT_BOUNDED=1 exec timeout -k 10 600 bash "$0" "$@"
fi

replicas=3 sessions=12 frames=40 store=memory
[[ -x /usr/bin/redis-server ]] && store=redis
while (($#)); do
  case "$1" in
    --replicas) replicas="$2"; shift 2 ;;
    --sessions) sessions="$2"; shift 2 ;;
    --frames) frames="$2"; shift 2 ;;
    --session-store) store="$2"; shift 2 ;;
    *) echo "usage: $0 [--replicas N] [--sessions N] [--frames N] [--session-store redis|memory]" >&2; exit 2 ;;
  esac
done
[[ $store == redis || $store == memory ]] || { echo "scale-out-test: --session-store is redis or memory" >&2; exit 2; }
((replicas >= 2)) || { echo "scale-out-test: --replicas must be at least 2" >&2; exit 2; }

bin=build/bin
for b in mocapnet-server mocapnet; do
  [[ -x "$bin/$b" ]] || { echo "scale-out-test: $bin/$b missing; run bash scripts/build.sh" >&2; exit 2; }
done
bash scripts/install-deps.sh --deploy

work=$(mktemp -d /tmp/mocapnet-scale-out.XXXXXX)
pids=()
cleanup() {
  local pid
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  echo "scale-out-test: logs in $work"
}
trap cleanup EXIT
trap 'echo "scale-out-test: interrupted" >&2; exit 143' INT TERM

log() { echo "scale-out-test: $*"; }
fail() { echo "scale-out-test: FAILED: $*" >&2; exit 1; }

# ---- keypoints: one 40-frame walk, OpenPose BODY25 files ---------------------
"$bin/mocapnet" synth --procedural 120 --count 40 --sequence -o "$work/keypoints" >/dev/null
mapfile -t keypoint_files < <(ls "$work"/keypoints/*_keypoints.json)
width=1920 height=1080  # synth's default camera

# ---- the shared session store: Debian's redis-server, in memory only ----------
session_store=memory
if [[ $store == redis ]]; then
  for _ in 1 2 3 4 5; do  # a random free port; another if a process took it
    redis_port=$((20000 + RANDOM % 30000))
    /usr/bin/redis-server --port "$redis_port" --bind 127.0.0.1 --save '' --appendonly no --loglevel warning \
      >"$work/redis.log" 2>&1 &
    redis_pid=$!
    sleep 0.5
    kill -0 "$redis_pid" 2>/dev/null && break
  done
  kill -0 "$redis_pid" 2>/dev/null || fail "redis-server did not start: $(tail -3 "$work/redis.log")"
  pids+=("$redis_pid")
  session_store="redis://127.0.0.1:$redis_port"
  log "session store $session_store ($(/usr/bin/redis-server --version | cut -d' ' -f1-3))"
fi

# ---- replicas ----------------------------------------------------------------
ports=() server_pids=()
for ((r = 0; r < replicas; r++)); do
  # Port 0: the server picks a free port and logs it ("listening" event).
  "$bin/mocapnet-server" --http 127.0.0.1:0 --zmq off --log-json --models models --trust-forwarded-for \
    --session-store "$session_store" >"$work/server-$r.log" 2>&1 &
  server_pids+=($!) && pids+=($!)
done
for ((r = 0; r < replicas; r++)); do
  port=""
  for _ in $(seq 1 120); do  # loading both models takes a few seconds
    port=$(grep -o '"http":"127.0.0.1:[0-9]*"' "$work/server-$r.log" | grep -o '[0-9]*"$' | tr -d '"' || true)
    [[ -n "$port" ]] && break
    kill -0 "${server_pids[r]}" 2>/dev/null || fail "replica $r exited: $(tail -3 "$work/server-$r.log")"
    sleep 0.5
  done
  [[ -n "$port" ]] || fail "replica $r did not start within 60 s"
  curl -sf --max-time 5 "http://127.0.0.1:$port/readyz" >/dev/null || fail "replica $r not ready"
  ports+=("$port")
done
log "replicas on 127.0.0.1 ports ${ports[*]}"

# ---- nginx: Debian's, as this user, everything inside $work/nginx ----------
nginx_dir="$work/nginx"
source scripts/nginx-loopback.sh
# Which replica served each request: the test maps sessions to replicas.
start_loopback_nginx "$nginx_dir" "log_format routing '\$request_method \$uri \$status key=\$session_key upstream=\$upstream_addr';
  access_log $nginx_dir/access.log routing;" "${ports[@]}" || fail "no nginx"
pids+=("$nginx_pid")
lb=$nginx_url
log "nginx on $lb ($(nginx -v 2>&1))"

# ---- the client: one session per worker --------------------------------------
# call OUT METHOD PATH [curl args...]: the body goes to OUT, the status to stdout.
call() {
  local out=$1 method=$2 path=$3
  shift 3
  curl -sS --max-time 20 -o "$out" -w '%{http_code}' -X "$method" -H 'Content-Type: application/json' \
    "$@" "$lb$path" 2>>"$out.curl" || echo 000
}
# The frames of session i: the walk, started at frame i, so that every session
# has different motion and a mix-up between sessions would show.
frame_file() { echo "${keypoint_files[$((($1 + $2) % ${#keypoint_files[@]}))]}"; }

# worker I DIR DELAY: opens a session, appends $frames numbered frames one per
# request, checks the BVH, closes. Writes DIR/I.id, DIR/I.progress and either
# DIR/I.ok or DIR/I.lost (what the server answered).
worker() {
  local i=$1 dir=$2 delay=$3 f="$2/$1" code id k
  code=$(call "$f.open.json" POST /v1/sessions --data "{\"width\":$width,\"height\":$height,\"fps\":30}")
  [[ "$code" == 201 ]] || { echo "open: HTTP $code $(cat "$f.open.json")" >"$f.lost"; return; }
  id=$(jq -r .session "$f.open.json")
  echo "$id" >"$f.id"
  local attempt
  for ((k = 0; k < frames; k++)); do
    for attempt in 0 1 2 3 4 5 6 7 8 9; do
      code=$({ printf '{"first_frame":%d,"frame":' "$k"; cat "$(frame_file "$i" "$k")"; printf '}'; } |
        call "$f.append.json" POST "/v1/sessions/$id/frames" --data-binary @-)
      # With the shared store a replica's death loses nothing but the reply
      # in flight: send it again (numbered, so never applied twice).
      [[ $store == redis && ($code == 502 || $code == 503) ]] || break
      echo "frame $k: HTTP $code $(jq -c .error "$f.append.json" 2>/dev/null), retried" >>"$f.retries"
      sleep 0.3
    done
    if ((attempt > 0)) && [[ "$code" == 409 ]] && [[ $(jq -r .error.code "$f.append.json") == already_appended ]]; then
      echo "$((k + 1))" >"$f.progress"  # the lost reply's append had been applied
      continue
    fi
    if [[ "$code" != 200 ]]; then
      echo "session $id lost at frame $k: HTTP $code $(jq -c .error "$f.append.json" 2>/dev/null || head -c 200 "$f.append.json")" >"$f.lost"
      return
    fi
    [[ $(jq .first_frame "$f.append.json") == "$k" ]] || { echo "frame $k appended out of place" >"$f.bad"; return; }
    echo "$((k + 1))" >"$f.progress"
    [[ "$delay" == 0 ]] || sleep "$delay"
  done
  for attempt in 0 1 2 3 4; do
    code=$(call "$f.bvh" GET "/v1/sessions/$id/bvh")
    [[ $store == redis && ($code == 502 || $code == 503) ]] || break
    sleep 0.3
  done
  [[ "$code" == 200 ]] || { echo "session $id lost at GET bvh: HTTP $code $(head -c 200 "$f.bvh")" >"$f.lost"; return; }
  # The reference: the same frames at once through the stateless route, with
  # the sessions' default (causal) filter.
  { printf '{"width":%d,"height":%d,"fps":30,"temporal":{"filter":"causal"},"frames":[' "$width" "$height"
    for ((k = 0; k < frames; k++)); do ((k)) && printf ','; cat "$(frame_file "$i" "$k")"; done
    printf ']}'; } >"$f.convert.json"
  code=$(call "$f.reference.bvh" POST /v1/bvh --data-binary @"$f.convert.json")
  [[ "$code" == 200 ]] || { echo "POST /v1/bvh: HTTP $code $(head -c 200 "$f.reference.bvh")" >"$f.bad"; return; }
  local inspect
  inspect=$("$bin/mocapnet" inspect "$f.bvh" | head -1)
  [[ "$inspect" == *" $((frames + 1)) frames "* ]] || { echo "BVH: $inspect (want $((frames + 1)) frames)" >"$f.bad"; return; }
  cmp -s <(sed -n '/^MOTION/,$p' "$f.bvh") <(sed -n '/^MOTION/,$p' "$f.reference.bvh") ||
    { echo "session BVH differs from POST /v1/bvh of the same frames" >"$f.bad"; return; }
  code=$(call "$f.close.json" DELETE "/v1/sessions/$id")
  [[ "$code" == 200 ]] || { echo "DELETE: HTTP $code $(cat "$f.close.json")" >"$f.bad"; return; }
  touch "$f.ok"
}

# metric R NAME [FILTER]: the sum of a counter on replica R (read directly,
# not through nginx); FILTER is a regex on the labels, default the /v1 routes.
metric() {
  curl -sf --max-time 5 "http://127.0.0.1:${ports[$1]}/metrics" |
    awk -v name="$2" -v filter="${3:-route=\"/v1}" \
      'index($0, name) == 1 && ($0 ~ filter || name !~ /requests/) {s += $NF} END {print s + 0}'
}
# rss_mib PID: resident memory now / at its peak (VmRSS / VmHWM), MiB.
rss_mib() {
  awk '/^VmRSS/ {now = $2} /^VmHWM/ {peak = $2} END {printf "%.0f/%.0f", now / 1024, peak / 1024}' \
    "/proc/$1/status" 2>/dev/null || echo "-"
}

# replica_of ID: the replica nginx sent the create of session ID to.
replica_of() {
  local addr r
  addr=$(awk -v key="key=$1" '$1 == "POST" && $2 == "/v1/sessions" && $4 == key {print $5; exit}' \
    "$nginx_dir/access.log" | sed 's/^upstream=//')
  for ((r = 0; r < replicas; r++)); do [[ "$addr" == "127.0.0.1:${ports[r]}" ]] && echo "$r" && return; done
  echo "?"
}

# table PHASE_DIR: per replica, requests, sessions opened and memory.
declare -A before_requests before_sessions before_bvh before_replayed
snapshot() {
  local r
  for ((r = 0; r < replicas; r++)); do
    kill -0 "${server_pids[r]}" 2>/dev/null || continue
    before_requests[$r]=$(metric "$r" mocapnet_requests_total)
    before_sessions[$r]=$(metric "$r" mocapnet_sessions_opened_total)
    before_bvh[$r]=$(metric "$r" mocapnet_requests_total 'route="/v1/bvh"')
    before_replayed[$r]=$(metric "$r" mocapnet_session_replayed_frames_total)
  done
}
declare -A last_requests last_sessions last_bvh last_replayed
# "replayed": frames a replica replayed from the shared store (sessions it
# took over, or whose appends went elsewhere meanwhile).
table() {
  local r req ses bvh rep state
  printf '  %-8s %-6s %-10s %-14s %-12s %-9s %-13s %s\n' replica port "requests" "sessions open." "POST /v1/bvh" replayed \
    "RSS/peak MiB" state
  for ((r = 0; r < replicas; r++)); do
    if kill -0 "${server_pids[r]}" 2>/dev/null; then
      last_requests[$r]=$(metric "$r" mocapnet_requests_total)
      last_sessions[$r]=$(metric "$r" mocapnet_sessions_opened_total)
      last_bvh[$r]=$(metric "$r" mocapnet_requests_total 'route="/v1/bvh"')
      last_replayed[$r]=$(metric "$r" mocapnet_session_replayed_frames_total)
      state=alive
    else
      state="killed (counts read just before)"
    fi
    req=$((${last_requests[$r]} - ${before_requests[$r]:-0}))
    ses=$((${last_sessions[$r]} - ${before_sessions[$r]:-0}))
    bvh=$((${last_bvh[$r]} - ${before_bvh[$r]:-0}))
    rep=$((${last_replayed[$r]} - ${before_replayed[$r]:-0}))
    printf '  %-8s %-6s %-10s %-14s %-12s %-9s %-13s %s\n' "$r" "${ports[r]}" "$req" "$ses" "$bvh" "$rep" \
      "$(rss_mib "${server_pids[r]}")" "$state"
  done
}

run_phase() {  # run_phase NAME DELAY [KILL_REPLICA]
  local name=$1 delay=$2 victim=${3:-} dir="$work/$1" i wpids=()
  mkdir -p "$dir"
  snapshot
  for ((i = 0; i < sessions; i++)); do
    worker "$i" "$dir" "$delay" &
    wpids+=($!) && pids+=($!)
  done
  if [[ -n "$victim" ]]; then
    # Kill once every session is open and a third of the way through.
    for _ in $(seq 1 400); do
      local done_=0
      for ((i = 0; i < sessions; i++)); do
        [[ -f "$dir/$i.lost" || $(cat "$dir/$i.progress" 2>/dev/null || echo 0) -ge $((frames / 3)) ]] && done_=$((done_ + 1))
      done
      ((done_ == sessions)) && break
      sleep 0.1
    done
    table >/dev/null  # the victim's counters, read while it is alive
    kill -KILL "${server_pids[victim]}"
    wait "${server_pids[victim]}" 2>/dev/null || true
    log "$name: killed replica $victim (port ${ports[victim]}) with SIGKILL mid-run"
  fi
  for i in "${wpids[@]}"; do wait "$i" || true; done
}

summarize() {  # summarize NAME [KILLED_REPLICA]: prints the result, returns 1 if it is wrong
  local name=$1 victim=${2:-} dir="$work/$1" i r ok=0 lost=0 bad=0 wrong=0 lost_elsewhere=0
  local -A per_replica
  for ((i = 0; i < sessions; i++)); do
    r=$(replica_of "$(cat "$dir/$i.id" 2>/dev/null || echo none)")
    per_replica[$r]=$((${per_replica[$r]:-0} + 1))
    if [[ -f "$dir/$i.ok" ]]; then ok=$((ok + 1))
    elif [[ -f "$dir/$i.lost" ]]; then
      lost=$((lost + 1))
      echo "  client: replica $r: $(cat "$dir/$i.lost")"
      [[ "$r" == "$victim" ]] || lost_elsewhere=$((lost_elsewhere + 1))
    else
      bad=$((bad + 1))
      echo "  client: replica $r: session $i WRONG: $(cat "$dir/$i.bad" 2>/dev/null || echo 'no result')"
    fi
  done
  local spread=""
  for ((r = 0; r < replicas; r++)); do spread+=" replica $r: ${per_replica[$r]:-0},"; done
  log "$name: $sessions sessions ×$frames frames: $ok complete and in order, $lost lost, $bad wrong;" \
    "sessions per replica (nginx log):${spread%,}"
  table
  ((bad == 0)) || wrong=1
  ((lost_elsewhere == 0)) || { log "$name: $lost_elsewhere session(s) lost on a replica that was not killed"; wrong=1; }
  if [[ -z "$victim" ]]; then
    ((ok == sessions)) || wrong=1
    for ((r = 0; r < replicas; r++)); do
      ((${per_replica[$r]:-0} > 0)) || { log "$name: replica $r got no session"; wrong=1; }
      (($((${last_bvh[$r]} - ${before_bvh[$r]:-0})) > 0)) || log "$name: note: replica $r got no POST /v1/bvh"
    done
  elif [[ $store == redis ]]; then
    ((ok == sessions)) || { log "$name: with the shared store every session must complete"; wrong=1; }
    local retried
    retried=$(cat "$dir"/*.retries 2>/dev/null | wc -l)
    log "$name: the killed replica held ${per_replica[$victim]:-0} sessions; all continued elsewhere" \
      "($retried append(s) retried after a 502/503)"
  else
    ((lost == ${per_replica[$victim]:-0})) ||
      { log "$name: replica $victim held ${per_replica[$victim]:-0} sessions but $lost were lost"; wrong=1; }
  fi
  return "$wrong"
}

status=0
start=$SECONDS
run_phase balanced 0
summarize balanced || status=1
log "balanced: $((SECONDS - start)) s"
# The project's own client, when it is built: its session load test through
# nginx (each worker opens a session and sends numbered appends to it).
if [[ -x "$bin/mocapnet-client" ]]; then
  snapshot
  if timeout 180 "$bin/mocapnet-client" loadtest --server "$lb" --sessions --concurrency 6 --requests 600 \
    --json >"$work/loadtest.json" 2>"$work/loadtest.err"; then
    log "mocapnet-client loadtest --sessions: $(jq -c '{requests, succeeded, requests_per_second, latency_ms, errors}' "$work/loadtest.json")"
  else
    log "mocapnet-client loadtest FAILED: $(cat "$work/loadtest.err") $(cat "$work/loadtest.json")"
    status=1
  fi
  table
else
  log "no $bin/mocapnet-client: its loadtest phase is skipped"
fi
victim=$((replicas - 1))
start=$SECONDS
run_phase kill 0.1 "$victim"
summarize kill "$victim" || status=1
log "kill: $((SECONDS - start)) s"
# Sessions after the kill: all must work on the replicas that are left.
mkdir -p "$work/after"
worker 0 "$work/after" 0
[[ -f "$work/after/0.ok" ]] && log "after the kill: a new session completes on the remaining replicas" ||
  { log "after the kill: a new session FAILED: $(cat "$work"/after/0.* 2>/dev/null | head -c 300)"; status=1; }
# nginx, not the client, chooses session ids: a client's header is replaced.
chosen=0123456789abcdef0123456789abcdef
code=$(call "$work/after/chosen.json" POST /v1/sessions -H "X-Mocapnet-Session-Id: $chosen" \
  --data "{\"width\":$width,\"height\":$height}")
got=$(jq -r .session "$work/after/chosen.json" 2>/dev/null || echo none)
if [[ "$code" == 201 && "$got" != "$chosen" ]]; then
  log "a client's own X-Mocapnet-Session-Id is replaced by nginx's id"
  call "$work/after/chosen-close.json" DELETE "/v1/sessions/$got" >/dev/null
else
  log "FAILED: POST /v1/sessions with a client's X-Mocapnet-Session-Id: HTTP $code, id $got"; status=1
fi
((status == 0)) && log "PASSED" || log "FAILED"
exit "$status"
