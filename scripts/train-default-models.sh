#!/usr/bin/env bash
# Trains the shipped models from the CMU files of models/cmu-split.txt
# (daz-friendly BVH, and the other conventions retargeted on load):
# models/lambda-2.0, then models/lambda-1.0, which reuses lambda 2.0's
# orientation encoder (class A does not depend on lambda).
# Usage: scripts/train-default-models.sh DATA_ROOT [LAMBDA ...]   (default: 2.0 1.0)
# Checkpoints go to build/train/; running the script again resumes.
# The budgets below are what fits one working session on a 2-core machine
# (about 100 minutes for both); they are the first shipped models' budgets
# plus about a third for the third more poses the retargeted files added,
# so that each network sees about as many epochs.
# A checkpoint of other motion (e.g. of an older split) is refused: delete
# build/train/lambda-* to start over.
set -euo pipefail
cd "$(dirname "$0")/.."
data="${1:?usage: $0 DATA_ROOT [LAMBDA ...]}"
shift
lambdas=("$@")
[[ $# -eq 0 ]] && lambdas=(2.0 1.0)
# A private copy of the tool, so rebuilding during the hours of training
# cannot change the program half way.
mkdir -p build/train
cp build/bin/mocapnet build/train/mocapnet
common=(--data "$data" --split models/cmu-split.txt --stride 2 --batch 256 --optimizer adam --lr 0.001
        --lr-plateau 0.5 --epochs 40 --seed 1 --min-delta 0.0001)
# --min-delta: our losses are MSEs of (sin, cos) pairs and of standardized
# root targets, around 0.01-0.05 once trained, where the paper's 0.001 (on
# losses in degrees squared) would stop every encoder after a few epochs;
# 0.0001 keeps training while the loss still falls by a few percent.
for lambda in "${lambdas[@]}"; do
  case "$lambda" in
    2.0) build/train/mocapnet train "${common[@]}" --lambda 2.0 --orientation-minutes 11 --minutes 20 \
           --checkpoints build/train/lambda-2.0 --out models/lambda-2.0 ;;
    1.0) build/train/mocapnet train "${common[@]}" --lambda 1.0 --orientation-from models/lambda-2.0 --minutes 27 \
           --checkpoints build/train/lambda-1.0 --out models/lambda-1.0 ;;
    *) echo "no recipe for lambda $lambda" >&2; exit 2 ;;
  esac
done
