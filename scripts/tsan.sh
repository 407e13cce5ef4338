#!/usr/bin/env bash
# Runs the concurrent tests under clang's ThreadSanitizer, in build-tsan/:
# the server's tests (HTTP and ZeroMQ fronts, batcher, sessions, events,
# faults, shutdown), the client's tests (against in-process servers and its
# own binaries) and, where Debian's redis-server is installed, the shared
# session store's tests (replica processes, themselves built with TSAN).
# The build also turns the thread-safety analysis into errors
# (-Werror=thread-safety; thread_annotations.h). Fails on any error or race
# report, also one from a child process (each report is a file in
# build-tsan/tsan-reports/). README.md, "Reliability" (Threads).
#   bash scripts/tsan.sh [GTEST_FILTER]
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${MOCAPNET_JOBS:-2}
dir=build-tsan

cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_CXX_FLAGS="-fsanitize=thread -fno-omit-frame-pointer -Werror=thread-safety" \
  -DMOCAPNET_BUILD_BENCHMARKS=OFF > /dev/null
targets=(server_tests client_tests)
redis=$([[ -x /usr/bin/redis-server ]] && echo yes || true)  # the path session_store_test.cpp starts
[[ -n "$redis" ]] && targets+=(session_store_tests)
cmake --build "$dir" -j"$jobs" --target "${targets[@]}"

reports=$PWD/$dir/tsan-reports
rm -rf "$reports" && mkdir -p "$reports"
# halt_on_error: the first race ends the process (and fails its test).
# tsan.supp: reports inside uninstrumented third-party libraries, each with its reason.
export TSAN_OPTIONS="halt_on_error=1 exitcode=66 second_deadlock_stack=1 log_path=$reports/report \
suppressions=$PWD/scripts/tsan.supp"
filter=${1:-*}
status=0
for t in "${targets[@]}"; do
  echo "tsan: $t"
  "$dir/bin/$t" --gtest_filter="$filter" --gtest_brief=1 || status=$?
done
if compgen -G "$reports/report.*" > /dev/null; then
  echo "tsan: reports in $reports:"
  grep -h -m2 -E '^WARNING: ThreadSanitizer|^SUMMARY' "$reports"/report.* || true
  status=1
fi
[[ -n "$redis" ]] || echo "tsan: session_store_tests skipped (no redis-server; scripts/install-deps.sh installs it)"
exit "$status"
