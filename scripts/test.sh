#!/usr/bin/env bash
# The README's test command: installs the Debian dependencies, builds, and
# runs every test. .ci/run calls exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j2 --timeout 300
# Every fuzz target for a few seconds with a fixed seed, so the fuzz harness
# keeps building and running; the long run is `bash scripts/fuzz.sh`
# (README.md, "Reliability").
FUZZ_SEED=1 bash scripts/fuzz.sh 5
