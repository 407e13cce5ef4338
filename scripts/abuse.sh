#!/usr/bin/env bash
# The attacks of issue 25 ("Hardening, round 2") against a mocapnet-server
# with default limits on loopback: build/bin/mocapnet-abuse runs each attack
# (bounded in bytes and time; attackers connect from 127.0.0.2) and prints
# what the server did, whether that is what server/README.md ("Threat
# model") promises, the server's memory, and whether a normal client on
# 127.0.0.1 was answered within 1 s meanwhile; it ends with SIGTERM and the
# time the server takes to exit. Exits 1 if anything was not as promised.
# The server runs with API keys (for the session-ownership attack) and
# otherwise default options.
# Usage: scripts/abuse.sh [--short] [--bin DIR]   (--short: CI volumes, under a minute)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=build/bin
short=()
while (($#)); do
  case "$1" in
    --short) short=(--short) ;;
    --bin) bin="$2"; shift ;;
    *) echo "abuse: unknown option '$1' (--short, --bin DIR)" >&2; exit 2 ;;
  esac
  shift
done
for b in mocapnet-server mocapnet-abuse; do [[ -x $bin/$b ]] || { echo "abuse: build $bin/$b first" >&2; exit 1; }; done

work=$(mktemp -d)
key=abuse-key-a-0123456789 other=abuse-key-b-0123456789
"$bin/mocapnet-server" --http 127.0.0.1:0 --zmq tcp://127.0.0.1:0 --api-keys "$key,$other" --log-json \
  2> "$work/server.log" &
pid=$!
trap 'kill -KILL $pid 2> /dev/null || true; wait $pid 2> /dev/null || true; rm -rf "$work"' EXIT
listening=""
for _ in $(seq 600); do
  listening=$(jq -c 'select(.event == "listening")' "$work/server.log" 2> /dev/null || true)
  [[ -n $listening ]] && break
  kill -0 $pid 2> /dev/null || { cat "$work/server.log" >&2; exit 1; }
  sleep 0.1
done
[[ -n $listening ]] || { echo "abuse: the server did not start" >&2; exit 1; }
http_port=$(jq -r '.http | split(":") | last' <<< "$listening")
zmq_endpoint=$(jq -r .zmq <<< "$listening")
status=0
timeout 600 "$bin/mocapnet-abuse" --http "$http_port" --zmq "$zmq_endpoint" --pid "$pid" \
  --key "$key" --other-key "$other" "${short[@]}" || status=1
# mocapnet-abuse ends with SIGTERM; the server must exit 0 within 5 s more.
(sleep 5; kill -KILL $pid 2> /dev/null) &
watchdog=$!
if ! wait $pid; then
  echo "abuse: the server did not exit cleanly after SIGTERM (killed or failed); its log:" >&2
  tail -20 "$work/server.log" >&2
  status=1
fi
kill $watchdog 2> /dev/null || true
exit $status
