#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# The README's test command: install, build, run every test.
#   scripts/test.sh             Release build in build/
#   scripts/test.sh --sanitize  AddressSanitizer + UndefinedBehaviorSanitizer build in build-asan/
# Both build with warnings as errors; the Release run first checks the formatting and last builds
# and runs examples/ against the installed package.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
if [[ ${1:-} == --sanitize ]]; then
  bash scripts/build.sh build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DNDTKIT_SANITIZE=ON \
    -DNDTKIT_WERROR=ON -DNDTKIT_BUILD_TESTS=ON -DNDTKIT_BUILD_BENCH=OFF -DNDTKIT_BUILD_APPS=OFF
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1
  ctest --test-dir build-asan --output-on-failure --no-tests=error -j 2
else
  # Options named: build/ may hold run_main.sh's configuration, which leaves the tests out.
  bash scripts/check_format.sh
  bash scripts/build.sh build -DNDTKIT_WERROR=ON -DNDTKIT_BUILD_TESTS=ON -DNDTKIT_BUILD_APPS=ON \
    -DNDTKIT_BUILD_BENCH=ON
  ctest --test-dir build --output-on-failure --no-tests=error -j 2
  # ndtkit as a library: examples/ built against the installed package with find_package(ndtkit).
  bash scripts/test_examples.sh build
  # The Python module installed for /usr/bin/python3 and used from outside the tree: the
  # notebook-style example (ctest ran its pytest suite on the build tree).
  bash scripts/install_python.sh build > /dev/null
  (cd /tmp && /usr/bin/python3 -c "import ndtkit; help(ndtkit.register)" | grep -q "T_target_source")
  /usr/bin/python3 examples/python/quickstart.py --scenario config/scenarios/suburban.yaml \
    --out build/ci-python > /dev/null
  # The CLI end to end: the demo and a map round trip.
  ./build/apps/ndtkit config dump > /dev/null
  ./build/apps/ndtkit demo --out build/ci-demo --scans 9 > /dev/null
  ./build/apps/ndtkit map info build/ci-demo/map.ndtmap --json > /dev/null
  ./build/apps/ndtkit sim --scenario suburban --duration 0.3 --lidar hdl64 -o build/ci-sim > /dev/null
  ./build/apps/ndtkit map build --sequence build/ci-sim/february --cell-size 1 -o build/ci-sim/f.ndtmap > /dev/null
  # The drive written as MCAP and as a ROS 1 bag positions as the KITTI folder does, pose for pose
  # (the IMU left out: the recordings hold the scans; their stamps are rounded to nanoseconds).
  ./build/apps/ndtkit localize --map build/ci-sim/f.ndtmap --sequence build/ci-sim/june --imu none \
    -o build/ci-sim/loc-kitti.tum > /dev/null 2>&1
  for rec in mcap bag; do
    ./build/apps/ndtkit convert build/ci-sim/june -o build/ci-sim/june.$rec > /dev/null
    ./build/apps/ndtkit localize --map build/ci-sim/f.ndtmap --sequence build/ci-sim/june.$rec --imu none \
      --poses build/ci-sim/june/poses.txt --poses-format kitti -o build/ci-sim/loc-$rec.tum > /dev/null 2>&1
    cmp <(cut -d' ' -f2- build/ci-sim/loc-kitti.tum) <(cut -d' ' -f2- build/ci-sim/loc-$rec.tum)
  done
  ./build/apps/ndtkit map build --type ea-ndt --sequence build/ci-sim/february \
    -o build/ci-sim/f-ea.ndtmap --dump build/ci-sim/stages --json > /dev/null
  ./build/apps/ndtkit map info build/ci-sim/f-ea.ndtmap --json > build/ci-sim/f-ea.json
  ./build/apps/ndtkit map build --type ea-ndt --labeller geometric --weather-filter dror \
    --sequence build/ci-sim/february -o build/ci-sim/f-ea-w.ndtmap --json | grep '"weather_filter": "dror"' > /dev/null
  # Labelled scans on a map of the geometric labeller's classes: class matching goes off, said so.
  # (grep reads to the end: grep -q would stop the logging command with SIGPIPE under pipefail.)
  ./build/apps/ndtkit localize --map build/ci-sim/f-ea-w.ndtmap --sequence build/ci-sim/june \
    -o build/ci-sim/geo.tum 2>&1 | grep "class matching is off" > /dev/null
  grep -q '"type": "ea-ndt"' build/ci-sim/f-ea.json
  grep -q '"cells_per_class"' build/ci-sim/f-ea.json
  # The map file says what its labels mean.
  grep -q '"label_space": "semantic"' build/ci-sim/f-ea.json
  ./build/apps/ndtkit map info build/ci-sim/f-ea-w.ndtmap --json > build/ci-sim/f-ea-w.json
  grep -q '"label_space": "geometric"' build/ci-sim/f-ea-w.json
  test -s build/ci-sim/stages/cells.ply
  ./build/apps/ndtkit map score --map build/ci-sim/f-ea.ndtmap --sequence build/ci-sim/june \
    --frames 0: --json > /dev/null
  # Map update (NDT-OM) of the February map with the June drive, and the local-map odometry.
  ./build/apps/ndtkit map update --map build/ci-sim/f.ndtmap --sequence build/ci-sim/june \
    -o build/ci-sim/f-updated.ndtmap --png build/ci-sim/change.png --json | grep -q '"removed"'
  ./build/apps/ndtkit map info build/ci-sim/f-updated.ndtmap --json > /dev/null
  # Compact and raw map files: raw and back gives the same bytes; the size keys are there.
  ./build/apps/ndtkit map encode --map build/ci-sim/f-ea.ndtmap --encoding raw -o build/ci-sim/raw.ndtmap
  ./build/apps/ndtkit map encode --map build/ci-sim/raw.ndtmap -o build/ci-sim/again.ndtmap
  cmp build/ci-sim/f-ea.ndtmap build/ci-sim/again.ndtmap
  ./build/apps/ndtkit map info build/ci-sim/raw.ndtmap --json | grep -q '"encoding": "raw"'
  ./build/apps/ndtkit map info build/ci-sim/f-ea.ndtmap --json | grep -q '"bytes_per_cell_on_disk"'
  # Exports: cells with covariances (PCD), sampled points (PCD, LAS), Autoware's divided map,
  # which map build reads back.
  for f in cells-pcd points-pcd las; do
    ext=pcd; [[ $f == las ]] && ext=las
    ./build/apps/ndtkit map export --map build/ci-sim/f-ea.ndtmap --format $f \
      -o build/ci-sim/export-$f.$ext --json | grep -q '"points"'
  done
  ./build/apps/ndtkit map export --map build/ci-sim/f-ea.ndtmap --format autoware \
    -o build/ci-sim/autoware --json | grep -q '"tiles"'
  ./build/apps/ndtkit map build --cloud build/ci-sim/autoware -o build/ci-sim/from-autoware.ndtmap \
    --json | grep -q '"cells"'
  # The 3-D viewer in headless Chromium: the page of the EA-NDT map with two trajectories and a
  # scan builds its scene (the cell count read from the page is the map's) and is photographed.
  bash scripts/test_viewer.sh build build/ci-sim/f-ea.ndtmap build/ci-view \
    --trajectory build/ci-sim/loc-kitti.tum --reference build/ci-sim/loc-mcap.tum \
    --scan build/ci-sim/june/velodyne/000002.bin | grep -q '"trajectories": 2'
  # A tiled map and localisation on the window that follows the vehicle.
  ./build/apps/ndtkit map tile --map build/ci-sim/f.ndtmap -o build/ci-sim/tiles --tile-size 10 --json \
    | grep -q '"largest_tile_cells"'
  ./build/apps/ndtkit localize --map build/ci-sim/tiles --sequence build/ci-sim/june --tile-radius 30 \
    --tile-reload 1 -o build/ci-sim/tiled.tum --json | grep -q '"reloads"'
  test -s build/ci-sim/change.png
  # A tiled map, and the changes between two maps (a map update's before and after), viewed.
  bash scripts/test_viewer.sh build build/ci-sim/tiles build/ci-view-tiles | grep -q '"tiles": [1-9]'
  bash scripts/test_viewer.sh build build/ci-sim/f.ndtmap build/ci-view-changes \
    --changes build/ci-sim/f-ea.ndtmap | grep -q '"changes": [1-9]'
  # Bad input: an error naming the problem (before any work where it can), no crash.
  expect_error() {  # expect_error TEXT COMMAND...: COMMAND must fail, not by a signal, printing TEXT
    local rc=0
    "${@:2}" > build/ci-bad.log 2>&1 || rc=$?
    ((rc > 0 && rc < 128)) && grep -q "$1" build/ci-bad.log
  }
  expect_error "is a directory" ./build/apps/ndtkit map info build/ci-sim
  expect_error "does not exist" ./build/apps/ndtkit map build --sequence build/ci-sim/february \
    -o build/ci-missing/f.ndtmap
  expect_error "is a file, not a folder" ./build/apps/ndtkit map tile --map build/ci-sim/f.ndtmap \
    -o build/ci-sim/f.ndtmap
  rm -rf build/ci-sim/no-gnss && mkdir -p build/ci-sim/no-gnss
  cp -r build/ci-sim/june/{velodyne,poses.txt,times.txt,calib.txt} build/ci-sim/no-gnss/
  expect_error "gnss_ppk.txt does not exist" ./build/apps/ndtkit odometry \
    --sequence build/ci-sim/no-gnss --gnss ppk -o build/ci-sim/no-gnss.tum
  # An unreadable scan in a drive is a dropped frame: localize names it, goes on, keeps the rest.
  rm -rf build/ci-sim/torn && cp -r build/ci-sim/june build/ci-sim/torn
  head -c 1000 build/ci-sim/june/velodyne/000001.bin > build/ci-sim/torn/velodyne/000001.bin
  ./build/apps/ndtkit localize --map build/ci-sim/f.ndtmap --sequence build/ci-sim/torn \
    -o build/ci-sim/torn.tum --report build/ci-sim/torn.json > build/ci-sim/torn.log 2>&1
  grep -q "scan 1 skipped: .*000001.bin" build/ci-sim/torn.log
  grep -q '"skipped": 1' build/ci-sim/torn.json
  (($(grep -vc '^#' build/ci-sim/torn.tum) == $(ls build/ci-sim/june/velodyne | wc -l) - 1))
  ./build/apps/ndtkit experiment localmap --scenario suburban --duration 1 --columns 360 \
    --out build/ci-localmap --json | grep -q '"ndt_keyframes"'
  if [[ -x build/bench/ndtkit_bench_occupancy ]]; then
    ./build/bench/ndtkit_bench_occupancy --scenario suburban --scans 2 --repeat 1 \
      --resolutions 1.0 --json | grep -q '"octomap_discrete_ms"'
  fi
  # Georeferencing: the chain and its Table 2 on the short drive, the entropy of its poses.
  ./build/apps/ndtkit sim --scenario suburban --duration 2 --lidar hdl64 -o build/ci-geo > /dev/null
  ./build/apps/ndtkit georef --sequence build/ci-geo/february -o build/ci-geo/out \
    --scan-stride 5 --json | grep -q '"best": "graph_gnss"'
  test -s build/ci-geo/out/poses.tum
  test -s build/ci-geo/out/table2.md
  # Its accumulated cloud builds both maps; a cloud takes no scan options.
  ./build/apps/ndtkit map build --cloud build/ci-geo/out/cloud.pcd -o build/ci-geo/cloud.ndtmap \
    --json | grep -q '"cloud": "build/ci-geo/out/cloud.pcd"'
  ./build/apps/ndtkit map build --cloud build/ci-geo/out/cloud.pcd --type ea-ndt \
    -o build/ci-geo/cloud-ea.ndtmap --json | grep -q '"label_space": "semantic"'
  ./build/apps/ndtkit map info build/ci-geo/cloud-ea.ndtmap --json | grep -q '"frame": "map"'
  expect_error "apply to --sequence only" ./build/apps/ndtkit map build \
    --cloud build/ci-geo/out/cloud.pcd --weather-filter dror -o build/ci-geo/x.ndtmap
  expect_error "either --sequence DIR or --cloud FILE" ./build/apps/ndtkit map build \
    --cloud build/ci-geo/out/cloud.pcd --sequence build/ci-geo/february -o build/ci-geo/x.ndtmap
  ./build/apps/ndtkit entropy --sequence build/ci-geo/february --poses build/ci-geo/out/poses.tum \
    --scan-stride 5 --json | grep -q '"mme"'
  ./build/apps/ndtkit map build --sequence build/ci-geo/february --poses build/ci-geo/out/poses.tum \
    -o build/ci-geo/georef.ndtmap > /dev/null
  ./build/apps/ndtkit map info build/ci-geo/georef.ndtmap --json > /dev/null
  # A drive placed on Earth: written as ROS 1 bags whose NavSatFix fixes put the simulator's world
  # at a geodetic origin, georeferenced and mapped in that origin's frame (the map keeps it); a
  # later part, recorded on its own (its first fix elsewhere), positioned from GNSS on the map: the
  # map's origin puts its fixes in the map frame, and its poses are within 0.1 m of the truth.
  origin="60.4518 22.2666 25"
  ./build/apps/ndtkit convert build/ci-geo/february -o build/ci-geo/feb.bag --gnss ppk \
    --geodetic-origin "$origin" > /dev/null 2>&1
  ./build/apps/ndtkit convert build/ci-geo/february --frames 10: -o build/ci-geo/late.bag \
    --gnss ppk --geodetic-origin "$origin" > /dev/null 2>&1
  ./build/apps/ndtkit georef --sequence build/ci-geo/feb.bag --geodetic-origin "$origin" \
    -o build/ci-geo/bag-out --no-entropy --no-cloud > /dev/null 2>&1
  grep -q "^# geodetic_origin: $origin\$" build/ci-geo/bag-out/poses.tum
  ./build/apps/ndtkit map build --sequence build/ci-geo/feb.bag --poses build/ci-geo/bag-out/poses.tum \
    -o build/ci-geo/placed.ndtmap > /dev/null 2>&1
  ./build/apps/ndtkit map info build/ci-geo/placed.ndtmap --json | grep -q '"latitude_deg": 60.4518'
  tail -n +11 build/ci-geo/february/poses.txt > build/ci-geo/late_poses.txt
  ./build/apps/ndtkit localize --map build/ci-geo/placed.ndtmap --sequence build/ci-geo/late.bag \
    --init gnss --poses build/ci-geo/late_poses.txt --poses-format kitti -o build/ci-geo/late.tum \
    2>&1 | grep "into the map's frame (geodetic origin $origin)" > /dev/null
  ./build/apps/ndtkit eval --gt build/ci-geo/late_poses.txt --gt-format kitti \
    --est build/ci-geo/late.tum --json | awk '/"ate_pos_m"/ {ok = $2 + 0 < 0.1} END {exit !ok}'
  data=${NDTKIT_DATA:-../shared/data}
  if [[ -d $data/kitti00_first16 ]]; then
    ./build/apps/ndtkit odometry --sequence "$data/kitti00_first16" -o build/ci-geo/kitti.tum --json > /dev/null
    # A KITTI sequence's camera poses against lidar poses: refused, converted with its calib.txt;
    # an SE(3) alignment of its straight first 16 scans is reported as such.
    expect_error "holds camera poses" ./build/apps/ndtkit eval --gt "$data/kitti00_first16/poses.txt" \
      --gt-format kitti --gt-times "$data/kitti00_first16/times.txt" --est build/ci-geo/kitti.tum
    ./build/apps/ndtkit eval --gt "$data/kitti00_first16/poses.txt" --gt-format kitti \
      --gt-times "$data/kitti00_first16/times.txt" --gt-calib "$data/kitti00_first16/calib.txt" \
      --est build/ci-geo/kitti.tum --align se3 --json > build/ci-eval.json
    grep -q '"align_degenerate": true' build/ci-eval.json && grep -q '"ate_rot_deg": null' build/ci-eval.json
    # Positioning, against KITTI's poses and against the lidar-consistent reference, and its plots.
    # (into a file: grep -q on the pipe would stop reading early and fail the run with SIGPIPE)
    ./build/apps/ndtkit experiment positioning --sequence "$data/kitti00_first16" \
      --out build/ci-kitti-pos --json > build/ci-kitti-pos.json
    grep -q '"lidar_odometry"' build/ci-kitti-pos.json
    /usr/bin/python3 scripts/plot_positioning.py build/ci-kitti-pos/results.json > /dev/null
    test -s build/ci-kitti-pos/fig6_boxplots.png
    test -s build/ci-kitti-pos/error_over_distance.png
    test -s build/ci-kitti-pos/trajectory_errors.png
    ./build/apps/ndtkit config dump --config build/ci-kitti-pos/config.yaml > /dev/null  # reads back
  fi
  # Drives by path: a Velodyne capture described, converted to the KITTI layout, and its
  # odometry from the capture and from the conversion the same; a scan folder of its scans.
  if [[ -d $data/formats/velodyne_pcap ]]; then
    pcap=$data/formats/velodyne_pcap/hdl32_example.pcap
    ./build/apps/ndtkit info "$pcap" --json > build/ci-pcap.json
    grep -q '"sensor": "HDL-32E"' build/ci-pcap.json && grep -q '"scans": 5' build/ci-pcap.json
    rm -rf build/ci-pcap && ./build/apps/ndtkit convert "$pcap" -o build/ci-pcap --json > /dev/null
    ./build/apps/ndtkit odometry --sequence "$pcap" --gnss none --quiet -o build/ci-pcap-a.tum
    ./build/apps/ndtkit odometry --sequence build/ci-pcap --gnss none --quiet -o build/ci-pcap-b.tum
    cmp build/ci-pcap-a.tum build/ci-pcap-b.tum
    for rec in mcap bag; do  # the same drive as a recording: the same poses (stamps to the ns)
      ./build/apps/ndtkit convert "$pcap" -o build/ci-pcap.$rec --json > /dev/null
      ./build/apps/ndtkit odometry --sequence build/ci-pcap.$rec --gnss none --quiet -o build/ci-pcap-$rec.tum
      cmp <(cut -d' ' -f2- build/ci-pcap-a.tum) <(cut -d' ' -f2- build/ci-pcap-$rec.tum)
    done
    ./build/apps/ndtkit info build/ci-pcap/velodyne --json | grep -q '"kind": "scan folder"'
    expect_error "not a drive" ./build/apps/ndtkit info build/ci-pcap/times.txt
    # An Ouster capture with its metadata beside it, the same through its conversion; ouster-ros
    # packets in a ROS 1 bag; a capture without its metadata is refused saying what to give.
    os=$data/formats/ouster_pcap/OS-1-128_v2.3.0_1024x10_lb_n3.pcap
    ./build/apps/ndtkit info "$os" --json > build/ci-ouster.json
    grep -q '"sensor": "OS-1-128"' build/ci-ouster.json && grep -q '"scans": 3' build/ci-ouster.json
    rm -rf build/ci-ouster && ./build/apps/ndtkit convert "$os" -o build/ci-ouster --json > /dev/null
    ./build/apps/ndtkit odometry --sequence "$os" --gnss none --quiet -o build/ci-ouster-a.tum
    ./build/apps/ndtkit odometry --sequence build/ci-ouster --gnss none --quiet -o build/ci-ouster-b.tum
    cmp build/ci-ouster-a.tum build/ci-ouster-b.tum
    ./build/apps/ndtkit info "$data/formats/rosbag1/ouster_512x10_raw.bag" --json | grep -q '"sensor": "OS-0-128"'
    mkdir -p build/ci-ouster-alone && cp "$os" build/ci-ouster-alone/
    expect_error "metadata JSON" ./build/apps/ndtkit info build/ci-ouster-alone/"$(basename "$os")"
    # A VLP-32C set to a forward view, its sweeps cut behind the vehicle.
    v32=$data/formats/rosbag2_sqlite/nebula_velodyne_vlp32c
    ./build/apps/ndtkit info "$v32/1713492677464078412" --lidar-calibration "$v32/VLP32.yaml" \
      --lidar-scan-phase 180 --json > build/ci-vlp32.json
    grep -q '"sensor": "VLP-32C"' build/ci-vlp32.json && grep -q '"scans": 5' build/ci-vlp32.json
    bag=$data/formats/rosbag2_sqlite/nebula_velodyne_vlp16/1673400471837873222
    ./build/apps/ndtkit info "$bag" --json > build/ci-bag.json
    grep -q '"return_mode": "dual"' build/ci-bag.json && grep -q '"scans": 4' build/ci-bag.json
    expect_error "no lidar topic" ./build/apps/ndtkit info "$data/formats/rosbag2_sqlite/rosbag2_talker"
    expect_error "no topic /nothing" ./build/apps/ndtkit info "$bag" --lidar-topic /nothing
  fi
  # register: the transform and the aligned cloud written, a wrong optimum refused (exit 3).
  if [[ -d $data/scanpair_velodyne_pcd ]]; then
    pair=$data/scanpair_velodyne_pcd
    ./build/apps/ndtkit register --target "$pair/251370668.pcd" --source "$pair/251371071.pcd" \
      --output-transform build/ci-T.txt --output-cloud build/ci-aligned.pcd --json > build/ci-reg.json
    grep -q '"judgement": "ok"' build/ci-reg.json && (($(wc -l < build/ci-T.txt) == 4))
    test -s build/ci-aligned.pcd
    rc=0
    ./build/apps/ndtkit register --target "$pair/251370668.pcd" --source "$pair/251371071.pcd" \
      --init "0 0 0 0 0 120" > build/ci-reg-bad.log 2>&1 || rc=$?
    ((rc == 3)) && grep -q "poor_fit" build/ci-reg-bad.log
  fi
  if [[ -d $data/trajectories ]]; then
    ./build/apps/ndtkit eval --gt "$data/trajectories/KITTI_00_gt.txt" \
      --est "$data/trajectories/KITTI_00_ORB.txt" --format kitti --align se3 --json > /dev/null
  fi
fi
