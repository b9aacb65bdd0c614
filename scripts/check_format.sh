#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Fails, naming the files, when a C++ file of the repository drifts from .clang-format.
#   scripts/check_format.sh         check
#   scripts/check_format.sh --fix   reformat in place
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files --cached --others --exclude-standard -- '*.cpp' '*.hpp')
if [[ ${1:-} == --fix ]]; then
  clang-format -i "${files[@]}"
  exit 0
fi
drift=()
for f in "${files[@]}"; do
  clang-format --dry-run --Werror "$f" > /dev/null 2>&1 || drift+=("$f")
done
if ((${#drift[@]})); then
  echo "clang-format: ${#drift[@]} of ${#files[@]} files drift from .clang-format (scripts/check_format.sh --fix):" >&2
  printf '  %s\n' "${drift[@]}" >&2
  exit 1
fi
echo "clang-format: ${#files[@]} files, no drift"
