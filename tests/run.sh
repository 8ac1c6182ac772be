#!/usr/bin/env bash
# Sets up what the test suite needs beyond cargo (the reference implementations it compares against) and
# runs the whole suite. Safe to run again: installs are skipped when present.
set -euo pipefail
cd "$(dirname "$0")/.."

# Every system package the build, the app and the tests need (the one list README command 1 and .ci/run use).
bash .ci/setup.sh

# Mistreevous (npm), the reference for MDSL parsing and execution semantics.
if [ ! -d tests/conformance/node_modules/mistreevous ]; then
  (cd tests/conformance && npm install --no-audit --no-fund --loglevel=error)
fi

# BehaviorTree.CPP 4 (PyPI behaviortreepy), the reference for exported XML.
PYTHON=${PYTHON:-python3}
if ! "$PYTHON" -c 'import behaviortreepy' >/dev/null 2>&1; then
  "$PYTHON" -m pip install --quiet --disable-pip-version-check behaviortreepy==0.1.4 \
    || "$PYTHON" -m pip install --quiet --disable-pip-version-check --break-system-packages behaviortreepy==0.1.4
fi

# PyPI pyzmq, the ZeroMQ client the Groot2 tests write their own protocol client with (tests/groot2/).
if ! "$PYTHON" -c 'import zmq' >/dev/null 2>&1; then
  "$PYTHON" -m pip install --quiet --disable-pip-version-check pyzmq==27.3.0 \
    || "$PYTHON" -m pip install --quiet --disable-pip-version-check --break-system-packages pyzmq==27.3.0
fi

# Unit and integration tests (the benchmarks are built by clippy --all-targets and run with cargo bench).
cargo test --lib --bins --tests "$@"

# The browser build (wasm/): the release web build, then its test in Debian's headless Chromium (installs
# the wasm32 target, wasm-bindgen-cli, chromium and playwright-core when missing). BT_SKIP_BROWSER=1 skips it.
if [ "${BT_SKIP_BROWSER:-0}" != 1 ]; then
  bash wasm/build.sh
  bash wasm/test/run.sh
fi
