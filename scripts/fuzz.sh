#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Builds the libFuzzer targets (fuzz/, clang-14 with ASan + UBSan) in build-fuzz/ and runs each.
#   scripts/fuzz.sh [--time SECONDS] [--jobs N] [--json FILE] [TARGET...]
# --time: seconds per target (default 60; CI runs 10, a campaign 1800 or more). --jobs: targets
# run at once (default 1). Each target starts from its seeds in fuzz/corpus/<target>, the
# inputs of ../shared/data/bad_inputs that suit it, and what earlier runs here found
# (build-fuzz/corpus/<target>, kept between runs). Prints executions and coverage per target;
# exits 1 if any target crashed, leaked, hung or ran out of memory, its input saved under
# build-fuzz/findings/<target>/.
set -euo pipefail
cd "$(dirname "$0")/.."
time_s=60 jobs=1 json="" targets=()
while (($#)); do
  case $1 in
    --time) time_s=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --json) json=$2; shift 2 ;;
    -h|--help) sed -n 3,11p "$0"; exit 0 ;;
    *) targets+=("$1"); shift ;;
  esac
done
all=(map_file tile_index pcd ply kitti pcap ros trajectory side_files config scenario interop)
((${#targets[@]})) || targets=("${all[@]}")
bash scripts/install_deps.sh
mkdir -p build-fuzz
log=build-fuzz/build.log
CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DNDTKIT_BUILD_FUZZ=ON -DNDTKIT_BUILD_TESTS=OFF -DNDTKIT_BUILD_APPS=OFF \
  -DNDTKIT_BUILD_BENCH=OFF > "$log" 2>&1 || { cat "$log"; exit 1; }
cmake --build build-fuzz --target ndtkit_fuzz_all fuzz_make_seeds -j "$(nproc)" >> "$log" 2>&1 \
  || { tail -50 "$log"; exit 1; }

data=${NDTKIT_DATA:-../shared/data}
work=$(mktemp -d)  # the targets' input files and libFuzzer's logs; removed at the end
trap 'rm -rf "$work"' EXIT

run_target() {  # run_target NAME: one fuzzing run, its summary line on stdout
  local t=$1 corpus=build-fuzz/corpus/$1 findings=build-fuzz/findings/$1
  mkdir -p "$corpus" "$findings" "$work/$t"
  local seeds=(fuzz/corpus/"$t")
  case $t in
    pcd) [[ -d $data/bad_inputs ]] && seeds+=("$work/$t/bad") && mkdir -p "$work/$t/bad" \
           && cp "$data"/bad_inputs/*.pcd "$work/$t/bad/" ;;
    ply) [[ -d $data/bad_inputs ]] && seeds+=("$work/$t/bad") && mkdir -p "$work/$t/bad" \
           && cp "$data"/bad_inputs/*.ply "$work/$t/bad/" ;;
    pcap) # the real captures' first 60 kB (under -max_len): cut, so the damage path is seeded too
       if [[ -d $data/formats/velodyne_pcap ]]; then
         mkdir -p "$work/$t/real" && seeds+=("$work/$t/real")
         for f in "$data"/formats/velodyne_pcap/*.pcap; do  # a 0 selector byte first
           { printf '\0'; head -c 60000 "$f"; } > "$work/$t/real/$(basename "$f")"; done
       fi
       if [[ -d $data/formats/ouster_pcap ]]; then  # selectors 3-5: the sensor; 6: metadata
         o=$data/formats/ouster_pcap
         { printf '\x03'; head -c 60000 "$o"/OS-1-32-G_v2.1.1_1024x10.pcap; } > "$work/$t/real/os1-32.pcap"
         { printf '\x04'; head -c 60000 "$o"/OS-0-32-U1_v2.2.0_1024x10.pcap; } > "$work/$t/real/os0-32.pcap"
         { printf '\x05'; head -c 60000 "$o"/OS-1-128_v2.3.0_1024x10_lb_n3.pcap; } > "$work/$t/real/os1-128.pcap"
         for f in "$o"/OS-*_1024x10.json; do
           { printf '\x06'; cat "$f"; } > "$work/$t/real/$(basename "$f")"; done
       fi ;;
    ros) # the small real rosbag2 databases and MCAP files, each with its selector byte first
       if [[ -d $data/formats/rosbag2_sqlite ]]; then
         mkdir -p "$work/$t/real" && seeds+=("$work/$t/real")
         for f in "$data"/formats/rosbag2_sqlite/{rosbag2_convert_a,rosbag2_talker}/*.db3; do
           { printf '\x08'; cat "$f"; } > "$work/$t/real/$(basename "$f")"; done
         for f in "$data"/formats/mcap/{rosbag2_talker,rosbag2_libmcap}/*.mcap; do
           { printf '\x09'; cat "$f"; } > "$work/$t/real/$(basename "$f")"; done
         for f in "$data"/formats/rosbag1/{rosbagjs_example-unsorted-chunks,rosbagjs_no-messages,ouster_512x10_raw}.bag; do
           { printf '\x0a'; cat "$f"; } > "$work/$t/real/$(basename "$f")"; done
       fi ;;
    scenario) [[ -d $data/bad_inputs ]] && seeds+=("$work/$t/bad") && mkdir -p "$work/$t/bad" \
           && cp "$data"/bad_inputs/*.yaml "$work/$t/bad/" ;;
  esac
  local rc=0
  # -rss_limit_mb: a reader asking for gigabytes is a finding, as the 85 GB PLY was.
  TMPDIR=$work/$t ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "build-fuzz/fuzz/fuzz_$t" "$corpus" "${seeds[@]}" -max_total_time="$time_s" -timeout=10 \
    -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 -artifact_prefix="$findings/" \
    > "$work/$t.log" 2>&1 || rc=$?
  local execs cov
  execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$work/$t.log" | grep -o '[0-9]*$' || true)
  cov=$(grep -o 'cov: [0-9]* ft: [0-9]*' "$work/$t.log" | tail -1 || true)
  printf '%s rc=%d execs=%s %s corpus=%s\n' "$t" "$rc" "${execs:-0}" "${cov:-cov: 0 ft: 0}" \
    "$(ls "$corpus" | wc -l)"
  if ((rc != 0)); then
    grep -E 'ERROR|SUMMARY|==[0-9]+==|Test unit written' "$work/$t.log" | head -20 >&2
    return 1
  fi
}

export -f run_target
export work data time_s
status=0
results=$(printf '%s\n' "${targets[@]}" | xargs -P "$jobs" -I{} bash -c 'run_target {}') || status=1
echo "$results"
if [[ -n $json ]]; then
  echo "$results" | /usr/bin/python3 -c '
import json, re, sys
rows = []
for line in sys.stdin:
    m = re.match(r"(\S+) rc=(\d+) execs=(\d+) cov: (\d+) ft: (\d+) corpus=(\d+)", line)
    if m:
        t, rc, ex, cov, ft, corp = m.groups()
        rows.append({"target": t, "rc": int(rc), "executions": int(ex), "coverage_edges": int(cov),
                     "features": int(ft), "corpus": int(corp)})
json.dump({"seconds_per_target": int(sys.argv[1]), "targets": rows}, open(sys.argv[2], "w"), indent=2)
' "$time_s" "$json"
fi
exit $status
