#!/usr/bin/env bash
# The browser build: a release build of the web entry (wasm/main.rs) for wasm32-unknown-unknown, the
# JavaScript bindings from wasm-bindgen-cli (pinned to the crate's wasm-bindgen version), an optional size
# pass with Binaryen's wasm-opt, and a static folder to serve with any web server.
#
#   bash wasm/build.sh [--out DIR] [--no-install] [--wasm-opt]
#
# --out DIR     where the static folder goes (default target/web-dist)
# --no-install  fail instead of installing the wasm32 target or wasm-bindgen-cli when they are missing
# --wasm-opt    also run Binaryen's wasm-opt -Oz when it is installed (Debian: apt-get install binaryen):
#               about 5% smaller raw, no smaller gzipped, two to three minutes more; off by default
#
# Nothing here downloads prebuilt binaries: the target comes from rustup, wasm-bindgen-cli is compiled
# from crates.io with cargo, wasm-opt is used only if the system has it.
set -euo pipefail
cd "$(dirname "$0")/.."

OUT=target/web-dist
INSTALL=1
OPT=0
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT="$2"; shift 2 ;;
    --no-install) INSTALL=0; shift ;;
    --wasm-opt) OPT=1; shift ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) echo "wasm/build.sh: unknown option $1" >&2; exit 2 ;;
  esac
done

# The wasm-bindgen version the crate pins (Cargo.lock); the CLI must match it exactly.
WB_VERSION=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock)
if [ -z "$WB_VERSION" ]; then
  echo "wasm/build.sh: no wasm-bindgen in Cargo.lock" >&2
  exit 1
fi

if command -v rustup >/dev/null 2>&1 && ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
  if [ "$INSTALL" = 1 ]; then
    rustup target add wasm32-unknown-unknown
  else
    echo "wasm/build.sh: the wasm32 target is missing: rustup target add wasm32-unknown-unknown" >&2
    exit 1
  fi
fi

WASM_BINDGEN=${WASM_BINDGEN:-wasm-bindgen}
if [ "$("$WASM_BINDGEN" --version 2>/dev/null | awk '{print $2}')" != "$WB_VERSION" ]; then
  if [ "$INSTALL" = 1 ]; then
    echo "== installing wasm-bindgen-cli $WB_VERSION (compiled from crates.io, a few minutes)"
    cargo install wasm-bindgen-cli --version "$WB_VERSION"
    WASM_BINDGEN="${CARGO_HOME:-$HOME/.cargo}/bin/wasm-bindgen"
  else
    echo "wasm/build.sh: wasm-bindgen $WB_VERSION is needed: cargo install wasm-bindgen-cli --version $WB_VERSION" >&2
    exit 1
  fi
fi

echo "== cargo build --profile web --target wasm32-unknown-unknown --features web --bin bt-builder-web"
start=$(date +%s)
cargo build --profile web --target wasm32-unknown-unknown --features web --bin bt-builder-web
echo "   built in $(( $(date +%s) - start )) s"
WASM=target/wasm32-unknown-unknown/web/bt-builder-web.wasm

rm -rf "$OUT"
mkdir -p "$OUT"
# No name section: about 1 MB less; panics still print their message and location.
"$WASM_BINDGEN" "$WASM" --out-dir "$OUT" --target web --no-typescript --remove-name-section --remove-producers-section
BG="$OUT/bt-builder-web_bg.wasm"

if [ "$OPT" = 1 ] && command -v wasm-opt >/dev/null 2>&1; then
  echo "== wasm-opt -Oz ($(wasm-opt --version))"
  # Rust enables these proposals for wasm32 by default; older Binaryens need them spelled out.
  if wasm-opt -Oz --enable-bulk-memory --enable-mutable-globals --enable-nontrapping-float-to-int \
      --enable-sign-ext --enable-reference-types --enable-multivalue "$BG" -o "$BG.opt"; then
    mv "$BG.opt" "$BG"
  else
    rm -f "$BG.opt"
    echo "   wasm-opt failed; keeping the unoptimised module" >&2
  fi
fi

cp wasm/index.html wasm/bt-builder.js "$OUT/"

raw=$(stat -c %s "$BG")
gz=$(gzip -9 -c "$BG" | wc -c)
echo "== $OUT: $(ls "$OUT" | tr '\n' ' ')"
awk -v r="$raw" -v g="$gz" \
  'BEGIN { printf "== wasm size: %d bytes raw (%.2f MB), %d bytes gzip -9 (%.2f MB)\n", r, r / 1048576, g, g / 1048576 }'
echo "   serve it with any static web server, e.g.: python3 -m http.server -d $OUT 8080"
