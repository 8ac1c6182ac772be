#!/usr/bin/env bash
# Sets up what the test suite needs beyond cargo (the reference implementations it compares against) and
# runs the whole suite. Safe to run again: installs are skipped when present.
set -euo pipefail
cd "$(dirname "$0")/.."

# Mesa's lavapipe: a CPU Vulkan device, so the renderer's tests run without a GPU.
if ! ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends mesa-vulkan-drivers libvulkan1
  else
    echo "tests/run.sh: the rendering tests need Mesa's Vulkan drivers: sudo apt-get install -y mesa-vulkan-drivers libvulkan1" >&2
    exit 1
  fi
fi

# Xvfb: a real X display for the whole-window screenshot test.
if ! command -v xvfb-run >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends xvfb xauth
  else
    echo "tests/run.sh: the window screenshot test needs Xvfb: sudo apt-get install -y xvfb xauth" >&2
    exit 1
  fi
fi

# ALSA headers: cpal (voice input and read-aloud) links alsa-sys, whose build needs them.
if ! pkg-config --exists alsa 2>/dev/null; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends libasound2-dev
  else
    echo "tests/run.sh: building cpal needs the ALSA headers: sudo apt-get install -y libasound2-dev" >&2
    exit 1
  fi
fi

# Mistreevous (npm), the reference for MDSL parsing and execution semantics.
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends nodejs npm
  else
    echo "tests/run.sh: node and npm are required: sudo apt-get install -y nodejs npm" >&2
    exit 1
  fi
fi
if [ ! -d tests/conformance/node_modules/mistreevous ]; then
  (cd tests/conformance && npm install --no-audit --no-fund --loglevel=error)
fi

# BehaviorTree.CPP 4 (PyPI behaviortreepy), the reference for exported XML.
PYTHON=${PYTHON:-python3}
if ! "$PYTHON" -c 'import behaviortreepy' >/dev/null 2>&1; then
  "$PYTHON" -m pip install --quiet --disable-pip-version-check behaviortreepy==0.1.4 \
    || "$PYTHON" -m pip install --quiet --disable-pip-version-check --break-system-packages behaviortreepy==0.1.4
fi

# Unit and integration tests (the benchmarks are built by clippy --all-targets and run with cargo bench).
cargo test --lib --bins --tests "$@"

# The browser build (wasm/): the release web build, then its test in Debian's headless Chromium (installs
# the wasm32 target, wasm-bindgen-cli, chromium and playwright-core when missing). BT_SKIP_BROWSER=1 skips it.
if [ "${BT_SKIP_BROWSER:-0}" != 1 ]; then
  bash wasm/build.sh
  bash wasm/test/run.sh
fi
