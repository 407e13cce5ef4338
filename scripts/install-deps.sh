#!/usr/bin/env bash
# Installs mocapnet's dependencies from Debian's archive. The README's two
# commands, .ci/run and docker/Dockerfile all call this script; it is the only
# place that lists the packages.
#
#   bash scripts/install-deps.sh            build + test packages (CI, developers)
#   bash scripts/install-deps.sh --no-tests build packages only (the image's build stage)
#   bash scripts/install-deps.sh --deploy   also nginx, for scripts/scale-out-test.sh
#                                           (its curl + jq client uses the test packages)
set -euo pipefail

build_packages=(
  build-essential cmake pkg-config
  libeigen3-dev
  nlohmann-json3-dev
  libcpp-httplib-dev
  libzmq3-dev cppzmq-dev
  libhiredis-dev
  libceres-dev
)
test_packages=(
  libgtest-dev libgmock-dev
  libbenchmark-dev
  assimp-testmodels
  curl wrk jq
  redis-server
  clang libclang-rt-14-dev
)
# Not for CI: only the local scale-out test needs a real load balancer.
deploy_packages=(
  nginx
)

packages=("${build_packages[@]}")
with_tests=1
for arg in "$@"; do
  case "$arg" in
    --no-tests) with_tests=0 ;;
    --deploy) packages+=("${deploy_packages[@]}") ;;
    *) echo "install-deps: unknown option '$arg' (--no-tests, --deploy)" >&2; exit 2 ;;
  esac
done
if ((with_tests)); then packages+=("${test_packages[@]}"); fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
