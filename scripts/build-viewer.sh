#!/usr/bin/env bash
# Builds the browser viewer (viewer/, served by mocapnet-server at /viewer)
# into OUT_DIR, build/bin/viewer by default (beside the server binary, where
# the server looks). The CMake target `viewer` runs it on every build.
# Without node or viewer/node_modules (scripts/install-deps.sh runs npm ci)
# it says so and builds nothing: the server still builds and answers
# /viewer with 503 viewer_not_built.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-$root/build/bin/viewer}"
if ! command -v node >/dev/null; then
  echo "viewer: not built (no node; bash scripts/install-deps.sh installs it)"
  exit 0
fi
if [[ ! -d "$root/viewer/node_modules/three" || ! -d "$root/viewer/node_modules/esbuild" ]]; then
  echo "viewer: not built (no viewer/node_modules; bash scripts/install-deps.sh runs npm ci there)"
  exit 0
fi
node "$root/viewer/build.mjs" "$out"
