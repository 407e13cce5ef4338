#!/usr/bin/env bash
# Small, equal-budget training runs at lambda 3.0 that measure three design
# choices (reported in models/README.md):
#   1. two heading classes (the paper's B and C) against four 90-degree sectors;
#   2. (sin, cos) angle outputs against raw degrees (the +-180 wrap);
#   3. the paper's optimizer settings (RMSprop, lr 2.5e-5, batch 20) against
#      ours (Adam, lr 1e-3, batch 256).
# Every run sees the same number of training samples per class (EPOCHS x
# SAMPLES, so the comparison does not depend on what else the machine is
# doing) and reuses the shipped orientation encoder. These are short runs:
# they rank the choices early in training, they are not converged models.
# Usage: scripts/measure-design-choices.sh DATA_ROOT [EPOCHS] [SAMPLES_PER_EPOCH]
set -euo pipefail
cd "$(dirname "$0")/.."
data="${1:?usage: $0 DATA_ROOT [EPOCHS] [SAMPLES_PER_EPOCH]}"
epochs="${2:-2}"
samples="${3:-32768}"
out=build/measure
mkdir -p "$out"
cp build/bin/mocapnet "$out/mocapnet"
tool="$out/mocapnet"
common=(--data "$data" --split models/cmu-split.txt --stride 2 --lambda 3.0 --orientation-from models/lambda-2.0
        --minutes 10000 --epochs "$epochs" --samples-per-epoch "$samples" --validation-samples 2048
        --min-delta 0.0001 --threads 1 --seed 1)
run() {  # label, extra options...
  local label="$1"; shift
  rm -rf "$out/$label"
  "$tool" train "${common[@]}" --checkpoints "$out/$label/checkpoints" --out "$out/$label/lambda-3.0" "$@" \
    2> "$out/$label.log" || { cat "$out/$label.log"; exit 1; }
}
run two-classes
run four-classes --classes 4
run degrees --angle-encoding degrees
run paper-optimizer --optimizer rmsprop --lr 0.000025 --batch 20
# Warm starts chain the classes (each starts from the previous one), which
# favours runs with more classes; these two compare the class counts without.
run two-classes-cold --no-warm-start
run four-classes-cold --classes 4 --no-warm-start
for label in two-classes four-classes paper-optimizer two-classes-cold four-classes-cold; do
  "$tool" eval --data "$data" --split models/cmu-split.txt --models "$out/$label" --lambda 3.0 --noise 0,10 \
    --stride 16 --limit-frames 300 --no-baselines > "$out/$label.eval.md"
done
echo "== final validation lines (angle error of the angle encoders) =="
for label in two-classes four-classes degrees paper-optimizer two-classes-cold four-classes-cold; do
  echo "-- $label"; grep -E "^\[.*\] (B|C|sector[0-9]) epoch" "$out/$label.log" | awk '{k=$2} {last[k]=$0} END {for (k in last) print last[k]}'
done
echo "== MPJPE-PA on the validation split (300 frames per file, stride 16) =="
for label in two-classes four-classes paper-optimizer two-classes-cold four-classes-cold; do
  echo "-- $label"; grep -E "^\| mocapnet" "$out/$label.eval.md" | tail -2
done
