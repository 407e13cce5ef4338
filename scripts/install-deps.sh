#!/usr/bin/env bash
# Installs every build and test dependency of mocapnet from Debian's archive.
# The README's two commands and .ci/run both call this script; it is the only
# place that lists the packages.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libeigen3-dev
  nlohmann-json3-dev
  libcpp-httplib-dev
  libzmq3-dev cppzmq-dev
  libgtest-dev libgmock-dev
  libbenchmark-dev
  assimp-testmodels
  curl
  clang libclang-rt-14-dev
)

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
