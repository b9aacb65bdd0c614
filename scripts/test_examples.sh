#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# ndtkit as a downstream project sees it: installs the build in BUILD_DIR into a prefix,
# configures examples/ against it with find_package(ndtkit), builds and runs both examples.
#   scripts/test_examples.sh [BUILD_DIR]   (default build)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
prefix=$build/install-prefix
rm -rf "$prefix" "$build/examples"
cmake --install "$build" --prefix "$prefix" > /dev/null
cmake -S examples -B "$build/examples" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$PWD/$prefix" > /dev/null
cmake --build "$build/examples" -j "$(nproc)"
"$build/examples/register_two_scans" --scenario config/scenarios/suburban.yaml
"$build/examples/map_and_localize" config/scenarios/suburban.yaml 2
