#!/usr/bin/env bash
# Installs everything mjcable needs on a fresh Debian/Ubuntu machine with Python >= 3.10:
# Mesa's EGL and OSMesa (off-screen rendering on the CPU) and the Python package with its test
# extras. Safe to run again. Set MJCABLE_SKIP_APT=1 to skip the system packages.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ "${MJCABLE_SKIP_APT:-0}" != "1" ] && command -v apt-get >/dev/null 2>&1; then
  need=()
  for pkg in libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6; do
    dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
  done
  if [ "${#need[@]}" -gt 0 ]; then
    sudo=""
    [ "$(id -u)" -ne 0 ] && command -v sudo >/dev/null 2>&1 && sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${need[@]}"
  fi
fi

python3 -m pip install -q --disable-pip-version-check -e ".[test]"
