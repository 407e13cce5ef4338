#!/usr/bin/env bash
# Writes proto/examples/walk-request.json, the bundled request body of the
# README's curl line: four seconds (120 frames at 30 fps) of the procedural
# walk rendered as the OpenPose BODY25 documents a detector writes, with
# detector-like noise, wrapped as a POST /v1/bvh (or /v1/estimate) body.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
build/bin/mocapnet synth --procedural 120 --count 120 --sequence --noisy -o "$dir" > /dev/null
{
  printf '{"width": 1920, "height": 1080, "fps": 30, "frames": [\n'
  first=1
  for f in "$dir"/sample_*_keypoints.json; do
    ((first)) || printf ',\n'
    first=0
    tr -d '\n' < "$f"
  done
  printf '\n]}\n'
} > proto/examples/walk-request.json
echo "wrote proto/examples/walk-request.json ($(wc -c < proto/examples/walk-request.json) bytes)"
