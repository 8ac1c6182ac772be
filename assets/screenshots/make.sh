#!/usr/bin/env bash
# Makes the README's screenshot from the app itself: builds bt-builder, opens it on the built-in cafe demo
# in a virtual X display, lets `--screenshot` run 60 ticks and save the whole window, and puts the PNG at
# assets/screenshots/app.png (only when the app wrote a complete image; the old one stays otherwise).
#
#   assets/screenshots/make.sh [--release] [OUT.png]
#
# Debug build by default (--release for the release build). Needs Xvfb and Mesa's Vulkan drivers
# (lavapipe renders without a GPU): `bash .ci/setup.sh` installs both.
set -euo pipefail
cd "$(dirname "$0")/../.."

profile=debug
cargo_flags=()
out=assets/screenshots/app.png
for arg in "$@"; do
  case "$arg" in
    --release) profile=release; cargo_flags=(--release) ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    -*) echo "make.sh: unknown option $arg" >&2; exit 2 ;;
    *) out=$arg ;;
  esac
done

command -v xvfb-run >/dev/null 2>&1 || { echo "make.sh: xvfb-run is missing: run bash .ci/setup.sh" >&2; exit 1; }

cargo build "${cargo_flags[@]}" --bin bt-builder
bin=target/$profile/bt-builder

# The app's window is 1600x960; the screen matches it, so nothing is cut off. WGPU_BACKEND=vulkan picks
# lavapipe (or a real GPU's driver) over GL.
tmp=$(mktemp --suffix=.png)
trap 'rm -f "$tmp"' EXIT
WGPU_BACKEND=${WGPU_BACKEND:-vulkan} \
  xvfb-run -a -s "-screen 0 1600x960x24" "$bin" --no-session --screenshot "$tmp"

# A PNG starts with its 8-byte signature and its IHDR chunk holds the width and height.
if [ "$(head -c 8 "$tmp" | od -An -tx1 | tr -d ' \n')" != "89504e470d0a1a0a" ]; then
  echo "make.sh: the app did not write a PNG" >&2
  exit 1
fi
size=$(od -An -tu1 -j16 -N8 "$tmp" | awk '{printf "%dx%d", $1*16777216+$2*65536+$3*256+$4, $5*16777216+$6*65536+$7*256+$8}')
mkdir -p "$(dirname "$out")"
cp "$tmp" "$out.tmp" && mv "$out.tmp" "$out"
echo "make.sh: wrote $out ($size)"
