#!/usr/bin/env bash
# The real-sample table of models/README.md ("MocapNET's real sample"): how
# far `mocapnet convert`'s motion projects from MocapNET's OpenPose sample
# (dataset/sample.csv of github.com/FORTH-ModelBasedTracker/MocapNET, a
# MocapNET 2 CSV with coordinates normalized 0..1; not part of this
# repository), refinement off and on, proportions off and auto, through
# MocapNET's own camera (1920 x 1080, fx 582.18, fy 582.53, centred: the
# GoPro Hero4 full-HD model its tools default to; here fx = fy = 582.35)
# and this project's default 60 degree lens. Per configuration the
# --reprojection file goes to OUT_DIR (with a line per point: distances and
# the projection's mean offset from the keypoint); the Markdown table to
# standard output.
# Usage: scripts/eval-real-sample.sh PATH_TO_SAMPLE OUT_DIR
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: $0 PATH_TO_SAMPLE OUT_DIR"
sample="${1:?$usage}"
out="${2:?$usage}"
tool=${MOCAPNET_TOOL:-build/bin/mocapnet}
mkdir -p "$out"
echo "| camera | refine | proportions | frames | all raw | all fitted | torso raw / fitted | elbows | hands | knees | feet | body | fingers |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for camera in "focal 582.35" "fov 60"; do
  for setting in "off off" "on off" "on auto"; do
    refine=${setting% *} proportions=${setting#* }
    name="$out/${camera// /}-refine$refine-proportions$proportions"
    "$tool" convert --from "$sample" --size 1920 1080 --${camera% *} "${camera#* }" --refine "$refine" \
      --proportions "$proportions" -o "$name.bvh" --reprojection "$name.txt" --quiet
    awk -v cam="$camera" -v r="$refine" -v p="$proportions" '
      /^# frames measured:/ { frames = $4 }
      $1 ~ /^(torso|elbows|hands|knees|feet|all|body|fingers)$/ { raw[$1] = $2; fit[$1] = $3 }
      END {
        printf "| %s | %s | %s | %s | %s %% | %s %% | %s / %s | %s / %s | %s / %s | %s / %s | %s / %s | %s / %s | %s / %s |\n", cam, r, p,
               frames, raw["all"], fit["all"], raw["torso"], fit["torso"], raw["elbows"], fit["elbows"],
               raw["hands"], fit["hands"], raw["knees"], fit["knees"], raw["feet"], fit["feet"],
               raw["body"], fit["body"], raw["fingers"], fit["fingers"]
      }' "$name.txt"
  done
done
