#!/usr/bin/env bash
# The one list of system packages that building, running and testing BT Builder needs on Debian.
# README command 1, tests/run.sh and .ci/run all call this script, so the three cannot drift apart.
# It installs only what is missing: `apt-get update` once, then one `apt-get install`. As root it runs
# apt-get itself; otherwise it uses sudo when there is one, else it prints the command to run and fails.
set -euo pipefail

# package                 why
pkgs=(
  pkg-config              # -sys crates find their C libraries with it
  libasound2-dev          # cpal (push-to-talk, read-aloud) links alsa-sys, whose build needs the ALSA headers
  mesa-vulkan-drivers     # lavapipe: a CPU Vulkan device, so wgpu renders without a GPU (app, render, tests)
  libvulkan1              # the Vulkan loader wgpu opens
  libx11-6                # the window (winit loads the X11 libraries at run time)
  libx11-xcb1
  libxcursor1
  libxrandr2
  libxi6
  libxkbcommon-x11-0
  xvfb                    # a real X display for the window tests and CI's start of the app
  xauth
  python3-pip             # PyPI behaviortreepy (a real BehaviorTree.CPP) for the XML tests
  chromium                # headless browser test of the WebAssembly build
)

missing=()
for entry in "${pkgs[@]}"; do
  p=${entry%% *}
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# Node.js and npm (mistreevous, the MDSL reference; playwright-core for the browser test): any install on
# the PATH will do, Debian's packages otherwise.
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: every system package is installed"
  exit 0
fi

echo "setup: installing ${missing[*]}"
if [ "$(id -u)" = 0 ]; then
  SUDO=()
elif command -v sudo >/dev/null 2>&1; then
  SUDO=(sudo)
else
  echo "setup: run as root: apt-get update && apt-get install -y --no-install-recommends ${missing[*]}" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update
"${SUDO[@]}" apt-get install -y --no-install-recommends "${missing[@]}"
