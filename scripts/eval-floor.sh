#!/usr/bin/env bash
# The floor table of models/README.md ("Floor and foot contact"): the
# split's validation files as videos (mocapnet eval --sequence) filmed by a
# camera HEIGHT mm above the floor, pitched down 0, 15 and 30 degrees, with
# --floor off and on, refinement on and the offline filter (what `mocapnet
# convert` does), noise 5 px. One Markdown report per run in OUT_DIR, and
# the floor rows of every run on standard output.
# Usage: scripts/eval-floor.sh DATA_ROOT OUT_DIR [HEIGHT_MM]   (default 1500)
# Environment: MOCAPNET_FLOOR_FRAMES (frames per clip, default 200),
# MOCAPNET_FLOOR_PITCHES (default "0 15 30").
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: $0 DATA_ROOT OUT_DIR [HEIGHT_MM]"
data="${1:?$usage}"
out="${2:?$usage}"
height="${3:-1500}"
tool=${MOCAPNET_TOOL:-build/bin/mocapnet}
frames=${MOCAPNET_FLOOR_FRAMES:-200}
mkdir -p "$out"
for pitch in ${MOCAPNET_FLOOR_PITCHES:-0 15 30}; do
  for floor in off on; do
    "$tool" eval --sequence --data "$data" --split models/cmu-split.txt --noise 5 --stride 4 \
      --limit-frames "$frames" --refine on --camera-pitch "$pitch" --camera-height "$height" --floor "$floor" \
      > "$out/floor-pitch$pitch-$floor.md"
    grep -- "+ floor $floor |" "$out/floor-pitch$pitch-$floor.md" | sed "s/^| /| $pitch° | /"
  done
done
