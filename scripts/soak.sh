#!/usr/bin/env bash
# Soak test: mocapnet-client loadtest against one mocapnet-server on loopback
# for MINUTES (default 10) at concurrency 64, half the workers sending
# single-frame estimates, half streaming numbered appends into sessions, in
# rounds (a fresh set of sessions per round; 30 s by default, so that no
# session reaches the server's 18000-frame limit at one frame per append).
# Prints per round the requests, errors, latency p50/p99 of both halves and
# the server's resident memory, then the memory at the end against the first
# round's (after warm-up). Exits 1 if any request failed or memory grew by
# more than MOCAPNET_SOAK_RSS_GROWTH_MB (default 64) MB.
# Usage: scripts/soak.sh [MINUTES] [ROUND_SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
minutes="${1:-10}"
round="${2:-30}"
port="${MOCAPNET_SOAK_PORT:-18480}"
growth_limit_mb="${MOCAPNET_SOAK_RSS_GROWTH_MB:-64}"
server=build/bin/mocapnet-server
client=build/bin/mocapnet-client
for b in "$server" "$client"; do [[ -x $b ]] || { echo "soak: build $b first" >&2; exit 1; }; done
command -v jq > /dev/null || { echo "soak: jq is needed (scripts/install-deps.sh)" >&2; exit 1; }

work=$(mktemp -d)
"$server" --http "127.0.0.1:$port" --zmq off --log-level warn --max-sessions 128 --max-sessions-per-client 64 --max-connections-per-client 128 2> "$work/server.log" &
pid=$!
trap 'kill -TERM $pid 2>/dev/null; wait $pid 2>/dev/null; rm -rf "$work"' EXIT
for _ in $(seq 600); do
  curl -sf "http://127.0.0.1:$port/readyz" > /dev/null && break
  kill -0 $pid 2> /dev/null || { cat "$work/server.log" >&2; exit 1; }
  sleep 0.1
done
rss_mb() { awk '/VmRSS/ {printf "%.1f", $2 / 1024}' "/proc/$pid/status"; }

rounds=$(( minutes * 60 / round ))
errors=0
first_rss=""
echo "| round | estimate requests | session appends | errors | estimate p50 / p99 ms | append p50 / p99 ms | server RSS MB |"
echo "|---|---|---|---|---|---|---|"
for r in $(seq "$rounds"); do
  "$client" loadtest --server "http://127.0.0.1:$port" --concurrency 32 --duration "$round" --json \
    > "$work/estimate.json" 2> "$work/estimate.err" &
  a=$!
  "$client" loadtest --server "http://127.0.0.1:$port" --concurrency 32 --duration "$round" --sessions --json \
    > "$work/sessions.json" 2> "$work/sessions.err" &
  b=$!
  wait $a || true
  wait $b || true
  for f in estimate sessions; do
    [[ -s $work/$f.json ]] || { echo "soak: loadtest ($f) failed:"; cat "$work/$f.err"; exit 1; } >&2
  done
  rss=$(rss_mb)
  [[ -n $first_rss ]] || first_rss=$rss
  e=$(jq ".requests - .succeeded" "$work/estimate.json")
  s=$(jq ".requests - .succeeded" "$work/sessions.json")
  errors=$(( errors + e + s ))
  printf '| %d | %s | %s | %d | %s / %s | %s / %s | %s |\n' "$r" \
    "$(jq .requests "$work/estimate.json")" "$(jq .requests "$work/sessions.json")" $(( e + s )) \
    "$(jq .latency_ms.p50 "$work/estimate.json")" "$(jq .latency_ms.p99 "$work/estimate.json")" \
    "$(jq .latency_ms.p50 "$work/sessions.json")" "$(jq .latency_ms.p99 "$work/sessions.json")" "$rss"
done
last_rss=$(rss_mb)
growth=$(awk -v a="$first_rss" -v b="$last_rss" 'BEGIN {printf "%.1f", b - a}')
echo
echo "errors: $errors; server RSS after round 1: $first_rss MB, at the end: $last_rss MB (growth $growth MB, limit $growth_limit_mb MB)"
awk -v g="$growth" -v l="$growth_limit_mb" 'BEGIN {exit !(g <= l)}' || { echo "soak: memory grew by $growth MB" >&2; exit 1; }
(( errors == 0 )) || exit 1
