#!/usr/bin/env bash
# The floor table of models/README.md ("Floor and foot contact"): the
# split's validation files as videos (mocapnet eval --sequence) filmed by a
# camera pitched down 0, 15 and 30 degrees (1.5, 1.5 and 2.5 m above the
# floor: a person 4-5 m away fits the 60 degree lens's frame), with
# --floor off and on, refinement on and the offline filter (what `mocapnet
# convert` does), noise 5 px. One Markdown report per run in OUT_DIR, and
# the floor rows of every run on standard output.
# Usage: scripts/eval-floor.sh DATA_ROOT OUT_DIR
# Environment: MOCAPNET_FLOOR_FRAMES (frames per clip, default 200),
# MOCAPNET_FLOOR_MOUNTS (pitch:height_mm pairs, default "0:1500 15:1500 30:2500").
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: $0 DATA_ROOT OUT_DIR"
data="${1:?$usage}"
out="${2:?$usage}"
tool=${MOCAPNET_TOOL:-build/bin/mocapnet}
frames=${MOCAPNET_FLOOR_FRAMES:-200}
mkdir -p "$out"
for mount in ${MOCAPNET_FLOOR_MOUNTS:-0:1500 15:1500 30:2500}; do
  pitch=${mount%%:*} height=${mount##*:}
  for floor in off on; do
    "$tool" eval --sequence --data "$data" --split models/cmu-split.txt --noise 5 --stride 4 \
      --limit-frames "$frames" --refine on --camera-pitch "$pitch" --camera-height "$height" --floor "$floor" \
      > "$out/floor-pitch$pitch-$floor.md"
    grep -- "+ floor $floor |" "$out/floor-pitch$pitch-$floor.md" | sed "s/^| /| $pitch° | $height | /"
  done
done
