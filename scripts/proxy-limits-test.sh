#!/usr/bin/env bash
# The per-client connection bound of docker/nginx/routing.conf, checked with
# Debian's real nginx on loopback in front of a real mocapnet-server (run as
# behind every deployment's nginx: --trust-forwarded-for, so the server's own
# per-address bound is off and only nginx's holds). From one client address
# it opens 4 more connections than the bound, each holding a request whose
# body keeps trickling in; exactly the 4 beyond the bound must be refused with
# 503 too_many_connections (nginx counts a connection once its request head
# is read, whatever the order), while a request from another address gets
# 200, and one more from the crowded address 503. Once the holders are gone,
# that address is served again. Bounded in time; stops what it starts.
#
#   bash scripts/proxy-limits-test.sh [--bin DIR]    (ctest proxy_limits when nginx is installed)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=build/bin
while (($#)); do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    *) echo "usage: $0 [--bin DIR]" >&2; exit 2 ;;
  esac
done
[[ -x "$bin/mocapnet-server" ]] || { echo "proxy-limits-test: build $bin/mocapnet-server first" >&2; exit 2; }
command -v nginx >/dev/null || PATH=$PATH:/usr/sbin
command -v nginx >/dev/null || { echo "proxy-limits-test: no nginx (bash scripts/install-deps.sh --deploy)" >&2; exit 2; }

work=$(mktemp -d /tmp/mocapnet-proxy-limits.XXXXXX)
pids=()
cleanup() {
  local pid
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  if [[ -z "${KEEP:-}" ]]; then rm -rf "$work"; else echo "kept $work"; fi
}
trap cleanup EXIT
log() { echo "proxy-limits-test: $*"; }
fail() { echo "proxy-limits-test: FAILED: $*" >&2; exit 1; }

# The bound, read from the configuration under test.
bound=$(sed -n 's/^ *limit_conn mocapnet_per_client \([0-9]*\);/\1/p' docker/nginx/routing.conf)
[[ -n "$bound" ]] || fail "no 'limit_conn mocapnet_per_client N;' in docker/nginx/routing.conf"
extra=4

"$bin/mocapnet-server" --http 127.0.0.1:0 --zmq off --log-json --trust-forwarded-for 2>"$work/server.log" &
pids+=($!)
port=""
for _ in $(seq 1 600); do  # loading the models takes seconds, more on a loaded machine
  port=$(grep -o '"http":"127.0.0.1:[0-9]*"' "$work/server.log" | grep -o '[0-9]*"$' | tr -d '"' || true)
  [[ -n "$port" ]] && break
  kill -0 "${pids[0]}" 2>/dev/null || fail "the server exited: $(tail -3 "$work/server.log")"
  sleep 0.2
done
[[ -n "$port" ]] || fail "the server did not start within 120 s"

source scripts/nginx-loopback.sh
start_loopback_nginx "$work/nginx" "access_log $work/nginx/access.log;" "$port" || fail "no nginx"
pids+=("$nginx_pid")
lb_port=${nginx_url##*:}
log "nginx $(nginx -v 2>&1 | sed 's/.*\///') on $nginx_url, bound $bound requests in progress per client address"

# hold I: a POST from 127.0.0.1 whose 100-byte body comes a byte a second
# (never whole while the test runs); what nginx answered goes to $work/reply.I.
hold() {
  local i=$1
  exec 3<>"/dev/tcp/127.0.0.1/$lb_port"
  printf 'POST /v1/estimate HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n' >&3
  (for _ in $(seq 1 15); do printf ' ' >&3 2>/dev/null || exit 0; sleep 1; done) &
  local trickle=$!
  timeout 8 cat <&3 >"$work/reply.$i" || true  # cat writes what it reads at once
  kill "$trickle" 2>/dev/null || true
  wait "$trickle" 2>/dev/null || true
  exec 3>&-
}
holders=()
for ((i = 0; i < bound + extra; i++)); do
  hold "$i" &
  holders+=($!)
done
sleep 2  # the holders' heads reach nginx (a refusal needs no more; counting does not depend on it)
other=$(curl -sS --max-time 20 --interface 127.0.0.2 -o "$work/other.json" -w '%{http_code}' "$nginx_url/healthz" || echo 000)
crowded=$(curl -sS --max-time 20 -o "$work/crowded.json" -w '%{http_code}' "$nginx_url/healthz" || echo 000)
for pid in "${holders[@]}"; do wait "$pid" || true; done
# nginx frees a connection's slot when it reads the holder's close, a moment
# after the holder exits: the address is served again within 5 s.
for ((try = 0; try < 50; try++)); do
  after=$(curl -sS --max-time 20 -o /dev/null -w '%{http_code}' "$nginx_url/healthz" || echo 000)
  [[ $after == 200 ]] && break
  sleep 0.1
done

refused=0 answered_otherwise=0 held=0
for ((i = 0; i < bound + extra; i++)); do
  if grep -q '^HTTP/1.1 503' "$work/reply.$i" && grep -q '"too_many_connections"' "$work/reply.$i"; then
    refused=$((refused + 1))
  elif [[ -s "$work/reply.$i" ]]; then
    answered_otherwise=$((answered_otherwise + 1))
    log "holder $i got: $(head -1 "$work/reply.$i")"
  else
    held=$((held + 1))
  fi
done
log "$((bound + extra)) connections from 127.0.0.1: $refused refused 503 too_many_connections, $held held, $answered_otherwise answered otherwise"
log "meanwhile: another address $other, one more from 127.0.0.1 $crowded $(jq -c .error.code "$work/crowded.json" 2>/dev/null); afterwards from 127.0.0.1: $after"
((refused == extra && held == bound && answered_otherwise == 0)) || fail "want exactly $extra refused and $bound held"
[[ $other == 200 ]] || fail "a client on another address got $other"
[[ $crowded == 503 ]] && grep -q too_many_connections "$work/crowded.json" || fail "one more from the crowded address got $crowded"
[[ $after == 200 ]] || fail "after the holders ended, 127.0.0.1 got $after"
grep -q 'limiting connections by zone "mocapnet_per_client"' "$work/nginx/error.log" || fail "nginx logged no refusal"
log "ok"
