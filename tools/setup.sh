#!/usr/bin/env bash
# Installs what casg needs to build, test and run on Debian 12, and only what is missing.
# Run as root (or with sudo). Every package here is named in README.md's dependency list.
set -euo pipefail

packages=(
  build-essential cmake pkg-config git
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers glslang-tools
  libglm-dev libeigen3-dev nlohmann-json3-dev libcli11-dev libgtest-dev
  libsndfile1-dev libsoxr-dev libebur128-dev zlib1g-dev libzip-dev libassimp-dev libespeak-ng-dev
  libopenmpi-dev openmpi-bin
  ffmpeg clang-format
  pybind11-dev python3-dev python3-numpy python3-pytest python3-scipy
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages are installed"
  exit 0
fi
echo "setup: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
