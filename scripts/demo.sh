#!/usr/bin/env bash
# The README's main-job command. Builds mocapnet, renders four seconds of a
# generated walk as the OpenPose BODY25 files a detector would write for it
# (one file per frame, as OpenPose's --write_json does), and converts them to
# a BVH file with the shipped lambda 1.0 model.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
out="${1:-build/demo}"
rm -rf "$out/keypoints"
build/bin/mocapnet synth --procedural 120 --count 120 --sequence --noisy -o "$out/keypoints"
build/bin/mocapnet convert --from "$out/keypoints" --size 1920 1080 --fps 30 -o "$out/walk.bvh"
echo "BVH written to $out/walk.bvh (import it in Blender: File > Import > Motion Capture (.bvh))"
