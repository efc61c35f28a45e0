#!/usr/bin/env bash
# fluidbed set-up: installs the Debian packages it needs (only those missing; seconds when all are present),
# then configures and builds in ./build (Release, -O3 -march=native by default).
#   usage: tools/setup.sh [--no-build]     env: BUILD_DIR (default build), BUILD_TYPE (default Release), JOBS
set -euo pipefail
cd "$(dirname "$0")/.."

PKGS=(build-essential cmake pkg-config git
      openmpi-bin libopenmpi-dev petsc-dev libhdf5-openmpi-dev hdf5-tools libmetis-dev libyaml-dev
      libgtest-dev googletest python3 python3-matplotlib python3-numpy)

missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "fluidbed setup: installing ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

[ "${1:-}" = "--no-build" ] && exit 0
BUILD_DIR=${BUILD_DIR:-build}
BUILD_TYPE=${BUILD_TYPE:-Release}
JOBS=${JOBS:-$(nproc)}
if [ ! -f "$BUILD_DIR/CMakeCache.txt" ]; then
  cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE="$BUILD_TYPE" >/dev/null
fi
log="$BUILD_DIR/build.log"
if ! cmake --build "$BUILD_DIR" -j "$JOBS" > "$log" 2>&1; then
  grep -E "error|Error" "$log" | head -40
  echo "fluidbed setup: the build failed; the full log is $log"
  exit 1
fi
echo "fluidbed setup: built $BUILD_DIR/bin/fluidbed ($BUILD_TYPE)"
