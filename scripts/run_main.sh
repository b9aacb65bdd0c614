#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# The README's main job: install, build Release, run the built-in demonstration on the
# simulated street (map from one pass, positioning of the other scans by P2D and D2D).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
bash scripts/build.sh build -DNDTKIT_BUILD_TESTS=OFF
out=${1:-out/demo}
./build/apps/ndtkit demo --out "$out"
echo "results: $out/results.json, map: $out/map.ndtmap"
./build/apps/ndtkit map info "$out/map.ndtmap" --json
