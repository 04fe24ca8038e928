#!/usr/bin/env bash
# Installs the Debian 12 packages the build, the tests and the demo need, only when one is missing.
# Safe to run again: it does nothing when everything is present.
set -euo pipefail
PACKAGES=(
  build-essential cmake pkg-config
  libeigen3-dev libglfw3-dev libosmesa6-dev libtinygltf-dev libstb-dev nlohmann-json3-dev
  libgtest-dev libbenchmark-dev libcli11-dev
  xvfb xauth gnuplot-nox doxygen mono-mcs mono-runtime
  clang libclang-rt-14-dev libfuzzer-14-dev
)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
$SUDO apt-get update -q
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
