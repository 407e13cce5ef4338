#!/usr/bin/env bash
# Configures and builds mocapnet into build/ (Release, binaries in build/bin).
# Extra arguments go to CMake's configure step, e.g. -DMOCAPNET_PORTABLE=ON.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build build -j"${MOCAPNET_JOBS:-2}"
