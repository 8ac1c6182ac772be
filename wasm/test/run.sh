#!/usr/bin/env bash
# Runs the browser test of the web build (wasm/test/browser-test.mjs) in Debian's headless Chromium,
# installing what it needs when it is missing: chromium (apt, as root) and playwright-core (npm, pinned in
# package.json; it never downloads a browser). Build the folder first with bash wasm/build.sh.
#
#   bash wasm/test/run.sh [--dist DIR] [--out DIR] [--no-webgpu]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
cd "$here/../.."

CHROMIUM=${CHROMIUM:-/usr/bin/chromium}
if [ ! -x "$CHROMIUM" ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends chromium
  else
    echo "wasm/test/run.sh: the browser test needs Chromium: sudo apt-get install -y chromium" >&2
    exit 1
  fi
fi
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends nodejs npm
  else
    echo "wasm/test/run.sh: node and npm are required: sudo apt-get install -y nodejs npm" >&2
    exit 1
  fi
fi
if [ ! -d "$here/node_modules/playwright-core" ]; then
  # PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD: playwright-core downloads nothing anyway; say so to be sure.
  (cd "$here" && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm install --no-audit --no-fund --loglevel=error)
fi

export CHROMIUM
exec node "$here/browser-test.mjs" "$@"
