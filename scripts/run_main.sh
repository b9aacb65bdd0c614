#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# The README's main job: install, build Release, run ROADVIEW D5.7's positioning experiment on the
# built-in simulated suburban scenario (two drives months apart, snow on the map drive, fog on
# the other): NDT and EA-NDT maps at 1 m from drive 1, D2D positioning of drive 2 with 1, 2 and
# 4 m source cells from a perturbed start, and the online GNSS row. Prints Tables 3 and 4 and
# draws Figure 6.
#   scripts/run_main.sh [OUT_DIR]   (default out/positioning)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
bash scripts/build.sh build -DNDTKIT_BUILD_TESTS=OFF
bash scripts/install_python.sh build  # `import ndtkit` for /usr/bin/python3 (docs/python.md)
out=${1:-out/positioning}
./build/apps/ndtkit experiment positioning --scenario suburban --out "$out" --threads "$(nproc)"
# ROADVIEW D5.7 Figure 6 (box plots of horizontal and height error) and error over distance.
/usr/bin/python3 scripts/plot_positioning.py "$out/results.json"
echo "tables: $out/table3.md, $out/table4.md; every figure: $out/results.json;"
echo "plots: $out/fig6_boxplots.png, $out/error_over_distance.png, $out/trajectory_errors.png;"
echo "configuration: $out/config.yaml"
echo "maps: $out/maps/; trajectories and per-scan reports: $out/estimates/; drives: $out/sim/"
