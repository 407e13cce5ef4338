#!/usr/bin/env bash
# Accuracy per detector layout, for the models under one folder: the
# per-frame evaluation of the split's validation files and of subject 14's
# held-out ASF/AMC trials (14_14, 14_20), rendering only the points each
# layout gives (mocapnet eval --layout), at noise 0, 5 and 10 px, through
# each lens (mocapnet eval --fov: rendered with it and given to the
# estimator). One JSON report per λ, layout, lens and evaluation:
# OUT_PREFIX-<eval>-<layout>-fov<degrees>-<lambda>.json, and a Markdown table
# of MPJPE-PA on standard output.
# MOCAPNET_LAYOUTS (default: body25-hands body25 coco17) and MOCAPNET_FOVS
# (default: 60, the training generator's and the estimator's default lens)
# choose the rows.
# Comparing two model folders (before and after a retrain) is running this
# twice with the same DATA_ROOT: frames, cameras and noise are seeded.
# Usage: scripts/eval-layouts.sh DATA_ROOT MODELS_DIR OUT_PREFIX [LAMBDA ...]   (default: 1.0 2.0)
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: $0 DATA_ROOT MODELS_DIR OUT_PREFIX [LAMBDA ...]"
data="${1:?$usage}"
models="${2:?$usage}"
out="${3:?$usage}"
shift 3
lambdas=("$@")
[[ $# -eq 0 ]] && lambdas=(1.0 2.0)
tool=${MOCAPNET_TOOL:-build/bin/mocapnet}
layouts=(${MOCAPNET_LAYOUTS:-body25-hands body25 coco17})
fovs=(${MOCAPNET_FOVS:-60})
mkdir -p "$(dirname "$out")"
echo "| λ | evaluation | layout | lens | σ 0 | σ 5 | σ 10 |"
echo "|---|---|---|---|---|---|---|"
for lambda in "${lambdas[@]}"; do
  for layout in "${layouts[@]}"; do
    for fov in "${fovs[@]}"; do
      common=(--models "$models" --lambda "$lambda" --layout "$layout" --fov "$fov" --noise 0,5,10 --no-baselines
              --format json --stride 8)
      name="$layout-fov$fov-$lambda"
      "$tool" eval --data "$data" --split models/cmu-split.txt "${common[@]}" > "$out-validation-$name.json"
      "$tool" eval --bvh "$data/cmu/14/14_14.amc,$data/cmu/14/14_20.amc" "${common[@]}" > "$out-subject14-$name.json"
      for kind in validation subject14; do
        jq -r --arg l "$lambda" --arg k "$kind" --arg y "$layout" --arg f "$fov°" \
          '[.overall[] | select(.method == "mocapnet") | .mpjpe_pa_mm * 10 | round / 10 | tostring] |
           "| \($l) | \($k) | \($y) | \($f) | " + join(" | ") + " |"' "$out-$kind-$name.json"
      done
    done
  done
done
