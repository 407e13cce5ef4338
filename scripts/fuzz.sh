#!/usr/bin/env bash
# Fuzzes every parser of outside bytes (README.md, "Reliability"):
#   bash scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]
# Targets: bvh openpose mmpose csv model service json (default: all), 300 s each by
# default. Builds the clang/libFuzzer/ASan/UBSan configuration in build-fuzz/
# (and the normal build/, whose mocapnet command writes the seeds), writes
# the seeds (scripts/fuzz-seeds.sh), then runs the targets one after the
# other. A target's corpus grows in build-fuzz/corpus/<target>/; a crash,
# leak, timeout (10 s) or out-of-memory (2 GiB) input is saved to
# fuzz/crashers/<target>/. FUZZ_SEED=N fixes libFuzzer's random seed (CI).
# Exits non-zero if any target found something.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-300}
shift || true
targets=("$@")
((${#targets[@]})) || targets=(bvh openpose mmpose csv model service json)
jobs=${MOCAPNET_JOBS:-2}

[[ -x build/bin/mocapnet ]] || bash scripts/build.sh
cmake -S . -B build-fuzz -DMOCAPNET_FUZZ=ON -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_CXX_COMPILER=clang++-14 > /dev/null
cmake --build build-fuzz -j"$jobs" --target "${targets[@]/%/_fuzz}" model_fuzz
bash scripts/fuzz-seeds.sh

seed_args=()
[[ -n "${FUZZ_SEED:-}" ]] && seed_args=(-seed="$FUZZ_SEED")
mkdir -p build-fuzz/logs
failed=()
for t in "${targets[@]}"; do
  mkdir -p "build-fuzz/corpus/$t" "fuzz/crashers/$t"
  log=build-fuzz/logs/$t.log
  status=0
  "build-fuzz/bin/${t}_fuzz" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
    -dict="fuzz/dict/$t.dict" -artifact_prefix="fuzz/crashers/$t/" -print_final_stats=1 "${seed_args[@]}" \
    "build-fuzz/corpus/$t" "build-fuzz/seeds/$t" > "$log" 2>&1 || status=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  took=$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$log")
  if ((status)); then
    failed+=("$t")
    echo "fuzz: $t FOUND A PROBLEM (exit $status), see $log and fuzz/crashers/$t/:"
    grep -m3 -E '^==[0-9]+==ERROR|runtime error|^SUMMARY|Test unit written' "$log" || tail -5 "$log"
  else
    echo "fuzz: $t clean: ${runs:-?} executions in ${took:-?} s, corpus $(ls "build-fuzz/corpus/$t" | wc -l) inputs"
  fi
done
if ((${#failed[@]})); then
  echo "fuzz: problems in ${failed[*]}"
  exit 1
fi
