#!/usr/bin/env bash
# Retargets every copy of a CMU trial that exists in several skeleton
# conventions under DATA_ROOT (see DATA_ROOT/cmu/SOURCES.md) and prints, as a
# Markdown table, how far its body joints are from the reference copy:
# MPJPE after a per-frame similarity alignment over the 15 evaluation joints,
# cgspeed's added T-pose frames left out, at the best frame offset
# (mocapnet retarget --compare). Reads the data; writes nothing.
# Usage: scripts/retarget-agreement.sh DATA_ROOT
set -euo pipefail
cd "$(dirname "$0")/.."
data="${1:?usage: $0 DATA_ROOT}"
# trial, copy, reference (paths under DATA_ROOT)
pairs=(
  "01_01 cmu/01/01_01.bvh cmu_variants/alt_copies/01/01_01_daz.bvh"
  "01_01 cmu_variants/alt_copies/01/01_01_max.bvh cmu_variants/alt_copies/01/01_01_daz.bvh"
  "01_01 cmu/01/01_01.amc cmu_variants/alt_copies/01/01_01_daz.bvh"
  "05_20 cmu/05/05_20.bvh cmu_variants/alt_copies/05/05_20_daz.bvh"
  "11_01 cmu/11/11_01.amc cmu/11/11_01.bvh"
  "01_01 cmu/01/01_01.amc cmu/01/01_01.bvh"
  "01_01 cmu/01/01_01.amc cmu_variants/alt_copies/01/01_01_max.bvh"
  "14_14 cmu/14/14_14.amc cmu/14/14_14.bvh"
)
echo "| trial | copy (convention) | reference (convention) | frames | offset | mean mm | median | p95 | max |"
echo "|---|---|---|---:|---:|---:|---:|---:|---:|"
for pair in "${pairs[@]}"; do
  read -r trial copy reference <<<"$pair"
  line=$(build/bin/mocapnet retarget --from "$data/$copy" --compare "$data/$reference")
  # "<copy> (<conv>) vs <ref> (<conv>): N frames, offset O: MPJPE-PA mean A mm, median B, p95 C, max D"
  sed -E "s#^.* \(([a-z-]+)\) vs .* \(([a-z-]+)\): ([0-9]+) frames, offset (-?[0-9]+): MPJPE-PA mean ([0-9.]+) mm, median ([0-9.]+), p95 ([0-9.]+), max ([0-9.]+)\$#| $trial | $copy (\1) | $reference (\2) | \3 | \4 | \5 | \6 | \7 | \8 |#" <<<"$line"
done
