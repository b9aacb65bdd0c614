#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Installs the ndtkit Python package built in BUILD_DIR (BUILD_DIR/python/ndtkit) for Debian's
# /usr/bin/python3, into its user site-packages (python3 -m site --user-site): `import ndtkit`
# then works from any folder, with Debian's numpy. Replaces an older install whole.
#   scripts/install_python.sh [BUILD_DIR]   (default build)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
src=$build/python/ndtkit
if ! compgen -G "$src/_ndtkit*.so" > /dev/null; then
  echo "install_python.sh: $src holds no built module (build with -DNDTKIT_BUILD_PYTHON=ON)" >&2
  exit 1
fi
site=$(/usr/bin/python3 -m site --user-site)
mkdir -p "$site"
tmp=$(mktemp -d "$site/.ndtkit.XXXXXX")
cp "$src"/__init__.py "$src"/_ndtkit*.so "$tmp/"
rm -rf "$site/ndtkit.old"
[[ -e $site/ndtkit ]] && mv "$site/ndtkit" "$site/ndtkit.old"
mv "$tmp" "$site/ndtkit"
rm -rf "$site/ndtkit.old"
echo "ndtkit Python module installed in $site/ndtkit"
