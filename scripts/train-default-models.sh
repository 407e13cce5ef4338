#!/usr/bin/env bash
# Trains the shipped models from the CMU files of models/cmu-split.txt
# (daz-friendly BVH, and the other conventions retargeted on load).
#
#   scripts/train-default-models.sh DATA_ROOT OUT_DIR [INIT_DIR]
#
# Writes OUT_DIR/lambda-2.0, then OUT_DIR/lambda-1.0, which reuses lambda
# 2.0's orientation encoder (class A does not depend on lambda). Both use the
# detector augmentation (offline/dataset.h, DetectorAugmentation: missing
# hands, feet and face points, guessed hidden joints, lenses of 40-90 deg,
# body proportions, near and far people).
#
# Without INIT_DIR the networks start from random weights (budgets of about
# 100 minutes for both on a 2-core machine). With INIT_DIR (a folder holding
# lambda-2.0 and lambda-1.0, e.g. the previous shipped models from
# `git archive f71ad37 models | tar -x`) every group is fine-tuned from
# those weights and input statistics at a lower learning rate, in about
# 70 minutes: how the shipped models were made (models/README.md).
# Checkpoints go to build/train/; running the script again resumes.
# A checkpoint of other motion (e.g. of an older split) is refused: delete
# build/train/ to start over.
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: $0 DATA_ROOT OUT_DIR [INIT_DIR]"
data="${1:?$usage}"
out="${2:?$usage}"
init="${3:-}"
# A private copy of the tool, so rebuilding during the hours of training
# cannot change the program half way.
mkdir -p build/train "$out"
cp build/bin/mocapnet build/train/mocapnet
common=(--data "$data" --split models/cmu-split.txt --stride 2 --batch 256 --optimizer adam
        --lr-plateau 0.5 --epochs 40 --seed 1 --min-delta 0.0001 --augmentation detectors)
# --min-delta: our losses are MSEs of (sin, cos) pairs and of standardized
# root targets, around 0.01-0.05 once trained, where the paper's 0.001 (on
# losses in degrees squared) would stop every encoder after a few epochs;
# 0.0001 keeps training while the loss still falls by a few percent.
if [[ -n "$init" ]]; then
  run=fine-tune
  two=(--lr 0.0003 --init-from "$init/lambda-2.0" --orientation-minutes 6 --minutes 12)
  one=(--lr 0.0003 --init-from "$init/lambda-1.0" --minutes 18)
else
  run=scratch
  two=(--lr 0.001 --orientation-minutes 11 --minutes 20)
  one=(--lr 0.001 --minutes 27)
fi
build/train/mocapnet train "${common[@]}" "${two[@]}" --lambda 2.0 \
  --checkpoints "build/train/$run-2.0" --out "$out/lambda-2.0"
build/train/mocapnet train "${common[@]}" "${one[@]}" --lambda 1.0 --orientation-from "$out/lambda-2.0" \
  --checkpoints "build/train/$run-1.0" --out "$out/lambda-1.0"
