#!/usr/bin/env bash
# Runs the server's tests (every request path over real HTTP and ZeroMQ
# sockets: estimates, sessions, errors, faults, shutdown) under clang's
# AddressSanitizer with LeakSanitizer, in build-asan/. Fails on any leak or
# memory error. Not part of CI (a second full build); takes ~15 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
CXX=clang++ cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS="-fsanitize=address -fno-omit-frame-pointer" -DMOCAPNET_BUILD_BENCHMARKS=OFF > /dev/null
cmake --build build-asan -j2 --target server_tests
ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 build-asan/bin/server_tests
