#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# kill -9 at random moments of `map tile`, `map build` and `localize` writing over existing
# outputs, then checks what is left: the old output intact or the new one whole (byte for byte
# the output of an uninterrupted run), never a mix; a killed localize's OUTPUT.partial holds
# only whole poses, as many as it finished; the next run removes what the killed ones left.
#   scripts/kill_matrix.sh [--kills 20] [--build build] [--json FILE]
set -euo pipefail
cd "$(dirname "$0")/.."
kills=20 build=build json=""
while (($#)); do
  case $1 in
    --kills) kills=$2; shift 2 ;;
    --build) build=$2; shift 2 ;;
    --json) json=$2; shift 2 ;;
    -h|--help) sed -n 3,7p "$0"; exit 0 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
nd=$(realpath "$build/apps/ndtkit")
w=$(mktemp -d)
trap 'rm -rf "$w"' EXIT
cd "$w"
"$nd" sim --scenario suburban --duration 6 --lidar hdl64 -o sim > /dev/null
"$nd" map build --sequence sim/february --cell-size 1 -o a.ndtmap > /dev/null 2>&1
"$nd" map build --sequence sim/february --cell-size 2 -o b.ndtmap > /dev/null 2>&1

digest() {  # digest PATH: one hash of a file, or of a folder's files and names
  if [[ -d $1 ]]; then (cd "$1" && find . -type f | sort | xargs sha256sum | sha256sum | cut -c1-16)
  elif [[ -f $1 ]]; then sha256sum < "$1" | cut -c1-16
  else echo missing; fi
}
seconds() {  # seconds COMMAND...: how long it takes
  local t0; t0=$(date +%s%N); ("$@") > /dev/null 2>&1
  awk -v a="$t0" -v b="$(date +%s%N)" 'BEGIN { printf "%.3f", (b - a) / 1e9 }'
}

declare -A old new took
# Each case: how to make the old output, the command writing the new one over it, the output.
setup_tile() { rm -rf T; "$nd" map tile --map a.ndtmap -o T --tile-size 10 > /dev/null 2>&1; }
# (exec: run in the background, the job's pid is ndtkit's own, which kill -9 then hits)
run_tile() { exec "$nd" map tile --map b.ndtmap -o T --tile-size 3; }
setup_build() { cp a.ndtmap M.ndtmap; }
run_build() { exec "$nd" map build --sequence sim/june --cell-size 1 -o M.ndtmap; }
setup_localize() { printf '# old\n' > est.tum; rm -f est.tum.partial; }
run_localize() { exec "$nd" localize --map a.ndtmap --sequence sim/june -o est.tum; }
out_tile=T out_build=M.ndtmap out_localize=est.tum

declare -A kept_old kept_new mixed
partial_bad=0 partial_poses=0 dead=0
for c in tile build localize; do
  out_var=out_$c; out=${!out_var}
  setup_$c; old[$c]=$(digest "$out")
  took[$c]=$(seconds run_$c); new[$c]=$(digest "$out")
  kept_old[$c]=0 kept_new[$c]=0 mixed[$c]=0
  for ((i = 0; i < kills; i++)); do
    setup_$c
    run_$c > /dev/null 2>&1 &
    pid=$!
    sleep "$(awk -v t="${took[$c]}" -v r=$RANDOM 'BEGIN { printf "%.3f", t * r / 32767 }')"
    kill -9 $pid 2> /dev/null || true
    wait $pid 2> /dev/null || true
    d=$(digest "$out")
    dead=$((dead + $(find . -maxdepth 1 -name '*.ndtkit-*' | wc -l)))
    if [[ $d == "${old[$c]}" ]]; then kept_old[$c]=$((kept_old[$c] + 1))
    elif [[ $d == "${new[$c]}" ]]; then kept_new[$c]=$((kept_new[$c] + 1))
    else mixed[$c]=$((mixed[$c] + 1)); echo "$c kill $i: output neither old nor new" >&2; fi
    if [[ $c == localize && -f est.tum.partial ]]; then
      # Whole poses only: a header, then lines of 8 numbers.
      n=$(grep -vc '^#' est.tum.partial || true)
      partial_poses=$((partial_poses + n))
      awk '!/^#/ && NF != 8 { bad = 1 } END { exit bad }' est.tum.partial \
        || partial_bad=$((partial_bad + 1))
    fi
  done
done
# The next writer removes what the killed ones left (their temporaries carry dead pids).
setup_tile; (run_tile) > /dev/null 2>&1; (run_build) > /dev/null 2>&1
left=$(find . -maxdepth 1 -name '*.ndtkit-*' | wc -l)
status=0
for c in tile build localize; do
  printf '%-9s %3d kills: old kept %3d, new whole %3d, mixed %d (uninterrupted %.2f s)\n' "$c" \
    "$kills" "${kept_old[$c]}" "${kept_new[$c]}" "${mixed[$c]}" "${took[$c]}"
  ((mixed[$c] == 0)) || status=1
done
echo "localize partial files: $partial_poses poses kept over the kills, $partial_bad with a cut line"
echo "temporaries the killed runs left: $dead (each removed by the next writer); left at the end: $left"
((partial_bad == 0 && left == 0)) || status=1
if [[ -n $json ]]; then
  cd - > /dev/null
  printf '{"kills": %d, "tile": [%d, %d, %d], "build": [%d, %d, %d], "localize": [%d, %d, %d], "partial_poses": %d, "partial_cut": %d, "temporaries_of_killed_runs": %d, "temporaries_left": %d}\n' \
    "$kills" "${kept_old[tile]}" "${kept_new[tile]}" "${mixed[tile]}" "${kept_old[build]}" \
    "${kept_new[build]}" "${mixed[build]}" "${kept_old[localize]}" "${kept_new[localize]}" \
    "${mixed[localize]}" "$partial_poses" "$partial_bad" "$dead" "$left" > "$json"
fi
exit $status
