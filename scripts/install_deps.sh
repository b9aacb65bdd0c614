#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Installs every Debian 12 package ndtkit needs to build, test, benchmark and fuzz.
set -euo pipefail
SUDO=""
[[ $(id -u) -ne 0 ]] && SUDO="sudo"
PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libtbb-dev libyaml-cpp-dev libfmt-dev libspdlog-dev nlohmann-json3-dev
  libcli11-dev robin-map-dev libnanoflann-dev zlib1g-dev libzstd-dev libpcl-dev libembree-dev libpng-dev
  libpcap-dev libsqlite3-dev libgeographiclib-dev liblz4-dev libbz2-dev librosbag-storage-dev libssl-dev libgtest-dev libgmock-dev libbenchmark-dev libceres-dev liboctomap-dev
  clang-format python3-numpy python3-matplotlib python3-dev python3-pytest pybind11-dev
  clang-14 libclang-rt-14-dev libfuzzer-14-dev chromium
)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
command -v npm > /dev/null || missing+=(nodejs npm)  # the viewer's build (below)
if (( ${#missing[@]} )); then
  echo "installing: ${missing[*]}"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
# The 3-D viewer's script: three.js and esbuild from the npm registry at the versions of
# viewer/package-lock.json, bundled into viewer/dist/viewer.js (which `ndtkit view` inlines).
viewer="$(dirname "$0")/../viewer"
if [[ ! -f $viewer/dist/viewer.js || $viewer/src/main.js -nt $viewer/dist/viewer.js ||
      $viewer/package-lock.json -nt $viewer/dist/viewer.js ]]; then
  (cd "$viewer" && npm ci --no-audit --no-fund --loglevel=error && npm run --silent build)
fi
