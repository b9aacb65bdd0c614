#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# The 3-D viewer in a real browser: `ndtkit view` writes the page of a map (and trajectories),
# Debian's Chromium opens it headless from the file (started here, it exits when done), the
# scene's counts are read from the page and compared with the map's, and a screenshot is saved.
#   scripts/test_viewer.sh BUILD_DIR MAP OUT_DIR [ndtkit view options...]
set -euo pipefail
cd "$(dirname "$0")/.."
build=$1 map=$2 out=$3
shift 3
command -v chromium > /dev/null || { echo "test_viewer.sh: chromium is not installed" >&2; exit 1; }
mkdir -p "$out"
"$build/apps/ndtkit" view --map "$map" -o "$out/view.html" "$@" > /dev/null 2>&1
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
# Software WebGL (SwiftShader): no GPU needed. --no-sandbox: CI runs as root.
flags=(--headless=new --no-sandbox --disable-gpu --use-angle=swiftshader --enable-unsafe-swiftshader
  --window-size=1280,800 --virtual-time-budget=60000 --user-data-dir="$profile" --no-first-run)
url="file://$(realpath "$out/view.html")${VIEW_HASH:+#$VIEW_HASH}"  # VIEW_HASH: a place (viewer)
timeout 300 chromium "${flags[@]}" --dump-dom "$url" 2> "$out/chromium.log" > "$out/dom.html"
body=$(grep -o '<body[^>]*>' "$out/dom.html" | head -1)
attr() { sed -n "s/.* data-$1=\"\([^\"]*\)\".*/\1/p" <<< "$body"; }
if [[ $(attr ready) != 1 ]]; then
  echo "test_viewer.sh: the page did not build its scene (see $out/chromium.log)" >&2
  exit 1
fi
cells=$({ "$build/apps/ndtkit" map info "$map" --json 2> /dev/null || true; } | sed -n 's/.*"cells": \([0-9]*\).*/\1/p' | head -1)
if [[ -n $cells && $(attr cells) != "$cells" ]]; then
  echo "test_viewer.sh: the page shows $(attr cells) cells, the map holds $cells" >&2
  exit 1
fi
timeout 300 chromium "${flags[@]}" --screenshot="$out/view.png" "$url" 2>> "$out/chromium.log"
test -s "$out/view.png"
echo "{\"cells\": $(attr cells), \"chunks\": $(attr chunks), \"trajectories\": $(attr trajectories)," \
  "\"tiles\": $(attr tiles), \"changes\": $(attr changes), \"triangles\": $(attr triangles)," \
  "\"draw_calls\": $(attr draw-calls), \"build_ms\": $(attr build-ms), \"screenshot\": \"$out/view.png\"}"
