#!/usr/bin/env bash
# The README's main-job command. Builds mocapnet, renders 20 samples of a
# generated walking motion as OpenPose BODY25 files (what a detector would output
# for that motion), and reads them back through the keypoint pipeline.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
out="${1:-build/demo}"
build/bin/mocapnet synth --procedural 120 --count 20 --class C -o "$out/keypoints"
build/bin/mocapnet keypoints --from "$out/keypoints" --size 1920 1080
echo "keypoints in $out/keypoints, ground truth in $out/keypoints/ground_truth.bvh"
