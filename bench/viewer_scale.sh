#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# The viewer on a 1 km map: a synthetic road corridor (ground, two facades, poles: numpy) built
# into an NDT map of about 100 000 1 m cells, its `ndtkit view` page opened in headless Chromium;
# prints the page's figures (cells, LOD chunks, triangles and draw calls of the first frame,
# scene build time) beside the triangles all cells would cost at the finest level.
#   bench/viewer_scale.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build} out=${2:-$build/bench-viewer}
mkdir -p "$out"
PYTHONPATH=$build/python /usr/bin/python3 - "$out/corridor.pcd" << 'PY'
import sys
import numpy as np
import ndtkit
rng = np.random.default_rng(5)
n = 3_000_000
x = rng.uniform(0, 1000, n)
kind = rng.integers(0, 4, n)
y = np.where(kind == 0, rng.uniform(-40, 40, n), np.where(kind == 1, -12.0, 12.0))
y = np.where(kind == 3, np.round(x / 25) % 2 * 24 - 12 + rng.normal(0, 0.05, n), y)
z = np.where(kind == 0, 0.02 * rng.standard_normal(n), rng.uniform(0, 9, n))
pts = np.stack([x, y + 0.03 * rng.standard_normal(n), z], 1).astype(np.float32)
ndtkit.write_cloud(sys.argv[1], ndtkit.PointCloud(pts))
PY
"$build/apps/ndtkit" map build --cloud "$out/corridor.pcd" -o "$out/corridor.ndtmap" > /dev/null 2>&1
cells=$("$build/apps/ndtkit" map info "$out/corridor.ndtmap" --json | sed -n 's/.*"cells": \([0-9]*\).*/\1/p' | head -1)
t0=$(date +%s.%N)
bash scripts/test_viewer.sh "$build" "$out/corridor.ndtmap" "$out" > "$out/page.json"
t1=$(date +%s.%N)
echo "map: $cells cells; page $(stat -c %s "$out/view.html") B; finest level for every cell: $((cells * 80)) triangles"
echo "whole map: $(cat "$out/page.json") (two headless loads: $(echo "$t1 - $t0" | bc) s)"
VIEW_HASH="target=500,0,0&distance=60" bash scripts/test_viewer.sh "$build" "$out/corridor.ndtmap" \
  "$out/close" > "$out/close.json"
echo "60 m from its middle: $(cat "$out/close.json")"
