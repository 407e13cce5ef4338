#!/usr/bin/env bash
# Installs mocapnet's dependencies from Debian's archive. The README's two
# commands, .ci/run and docker/Dockerfile all call this script; it is the only
# place that lists the packages.
#
#   bash scripts/install-deps.sh            build + test packages (CI, developers)
#   bash scripts/install-deps.sh --no-tests build packages only (the image's build stage)
#   bash scripts/install-deps.sh --deploy   also nginx, for scripts/scale-out-test.sh
#                                           (its curl + jq client uses the test packages)
# Then the browser viewer's npm packages (viewer/package-lock.json: three,
# esbuild, playwright-core) with `npm ci`, unless --no-tests: the build
# bundles them into the page mocapnet-server serves. Playwright never
# downloads a browser: the tests drive Debian's chromium.
set -euo pipefail
cd "$(dirname "$0")/.."

build_packages=(
  build-essential cmake pkg-config
  libeigen3-dev
  nlohmann-json3-dev libsimdjson-dev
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
# The browser viewer: node bundles it (scripts/build-viewer.sh), chromium
# runs its tests (viewer/tests/). Not with --no-tests: the image's server
# listens on all interfaces, where the viewer is off.
viewer_packages=(
  nodejs
  chromium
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
if ((with_tests)); then packages+=("${test_packages[@]}" "${viewer_packages[@]}"); fi

# npm: Debian's package, unless the installed nodejs brings its own npm
# (a nodejs from elsewhere conflicts with Debian's npm package).
if ((with_tests)) && ! command -v npm >/dev/null; then packages+=(npm); fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#packages[@]} packages present"
else
  SUDO=""
  if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
  echo "install-deps: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The viewer's packages, exactly as locked; skipped when node_modules was
# installed from this very lock (npm ci deletes and reinstalls it each time).
if ((with_tests)); then
  stamp=viewer/node_modules/.mocapnet-installed-lock.json
  if ! cmp -s viewer/package-lock.json "$stamp" 2>/dev/null; then
    echo "install-deps: npm ci in viewer/"
    (cd viewer && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error)
    cp viewer/package-lock.json "$stamp"
  else
    echo "install-deps: viewer/node_modules is installed from viewer/package-lock.json"
  fi
fi
