#!/usr/bin/env bash
# The viewer's browser tests (viewer/tests/*.test.mjs): Debian's chromium,
# headless, driven by playwright-core, against the built mocapnet-server on
# a free 127.0.0.1 port with the shipped models. ctest runs it as
# viewer_browser; it exits 77 (ctest: skipped) and says why when chromium,
# node, viewer/node_modules or the built viewer is missing.
#
#   bash scripts/viewer-test.sh [--bin DIR]          # DIR: build/bin by default
#   bash scripts/viewer-test.sh --screenshot FILE    # also writes the live view to FILE
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="$root/build/bin"
screenshot=""
while (($#)); do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    --screenshot) screenshot="$2"; shift 2 ;;
    *) echo "viewer-test: unknown option '$1' (--bin DIR, --screenshot FILE)" >&2; exit 2 ;;
  esac
done
skip() { echo "viewer-test: SKIPPED: $*"; exit 77; }
chromium="${MOCAPNET_CHROMIUM:-/usr/bin/chromium}"
[[ -x "$chromium" ]] || skip "no $chromium (bash scripts/install-deps.sh installs Debian's chromium)"
command -v node >/dev/null || skip "no node (bash scripts/install-deps.sh installs nodejs)"
[[ -d "$root/viewer/node_modules/playwright-core" ]] || skip "no viewer/node_modules (bash scripts/install-deps.sh runs npm ci)"
[[ -f "$bin/viewer/index.html" ]] || skip "the viewer is not built ($bin/viewer/index.html; bash scripts/build.sh)"
[[ -x "$bin/mocapnet-server" ]] || { echo "viewer-test: no $bin/mocapnet-server" >&2; exit 1; }
export MOCAPNET_BIN="$bin" MOCAPNET_CHROMIUM="$chromium" PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1
if [[ -n "$screenshot" ]]; then export MOCAPNET_SCREENSHOT="$(realpath -m "$screenshot")"; fi
# Each test file gets 60 s at most (a page that never answers fails, not hangs).
exec node --test --test-timeout=60000 "$root"/viewer/tests/*.test.mjs
