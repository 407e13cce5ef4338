#!/usr/bin/env bash
# Every accuracy evaluation the model card reports, for the models under one
# folder, written as Markdown files OUT_PREFIX-<kind>-<lambda>.md:
#   frames    per-frame accuracy on the split's validation files (noise 0-20 px)
#   sequence  the same files as videos through the temporal filters
#   subject14 subject 14's ASF/AMC trials (14_14, 14_20), held out of the
#             split entirely and retargeted on load: an unseen person doing
#             everyday motion, the kind the retargeted training files add
# Comparing two model folders (e.g. before and after a retrain) is running
# this twice with the same DATA_ROOT: the frames, cameras and noise are
# seeded, so both see exactly the same inputs.
# Usage: scripts/eval-models.sh DATA_ROOT MODELS_DIR OUT_PREFIX [LAMBDA ...]   (default: 1.0 2.0)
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
split=models/cmu-split.txt
mkdir -p "$(dirname "$out")"
for lambda in "${lambdas[@]}"; do
  common=(--models "$models" --lambda "$lambda")
  "$tool" eval --data "$data" --split "$split" "${common[@]}" --noise 0,5,10,15,20 --stride 8 \
    > "$out-frames-$lambda.md"
  "$tool" eval --sequence --data "$data" --split "$split" "${common[@]}" --noise 0,5,10 --stride 4 \
    > "$out-sequence-$lambda.md"
  "$tool" eval --bvh "$data/cmu/14/14_14.amc,$data/cmu/14/14_20.amc" --baseline-split "$split" \
    --baseline-data "$data" "${common[@]}" --noise 0,5,10 --stride 8 > "$out-subject14-$lambda.md"
  echo "lambda $lambda: $out-{frames,sequence,subject14}-$lambda.md"
done
