#!/usr/bin/env bash
# The README's main-job command.
#  1. Builds mocapnet.
#  2. Renders four seconds of a generated walk as the OpenPose BODY25 files a
#     detector would write for it (one file per frame, as OpenPose's
#     --write_json does) and converts them locally with the shipped lambda 1.0
#     model: build/demo/walk.bvh.
#  3. Starts mocapnet-server on the shipped models (127.0.0.1, port
#     $MOCAPNET_DEMO_PORT, default 8080), turns the bundled keypoint file
#     proto/examples/walk-request.json into a BVH with one curl line
#     (build/demo/walk-server.bvh), and stops the server with SIGTERM.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
out="${1:-build/demo}"
port="${MOCAPNET_DEMO_PORT:-8080}"
mkdir -p "$out"
rm -rf "$out/keypoints"
build/bin/mocapnet synth --procedural 120 --count 120 --sequence --noisy -o "$out/keypoints"
build/bin/mocapnet convert --from "$out/keypoints" --size 1920 1080 --fps 30 -o "$out/walk.bvh"

build/bin/mocapnet-server --http "127.0.0.1:$port" --zmq off &
server=$!
trap 'kill "$server" 2>/dev/null || true' EXIT
for _ in $(seq 300); do
  curl -sf "http://127.0.0.1:$port/readyz" > /dev/null && break
  kill -0 "$server" 2>/dev/null || { echo "demo: mocapnet-server did not start (port $port in use? set MOCAPNET_DEMO_PORT)" >&2; exit 1; }
  sleep 0.1
done
echo "+ curl -fsS -H 'Content-Type: application/json' --data-binary @proto/examples/walk-request.json http://127.0.0.1:$port/v1/bvh -o $out/walk-server.bvh"
curl -fsS -H 'Content-Type: application/json' --data-binary @proto/examples/walk-request.json \
  "http://127.0.0.1:$port/v1/bvh" -o "$out/walk-server.bvh"
kill -TERM "$server"
wait "$server"
trap - EXIT
build/bin/mocapnet inspect "$out/walk-server.bvh" | head -4
echo "BVH written to $out/walk.bvh (local) and $out/walk-server.bvh (server)"
echo "(import them in Blender: File > Import > Motion Capture (.bvh))"
