#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Map bytes against positioning accuracy: `ndtkit experiment positioning` once per map file
# encoding (and EA-NDT ground cell size), each against the raw encoding of the same run.
#
#   bench/map_encoding.sh [--data suburban|highway|kitti] [--out DIR] [--threads N] \
#                         [--json FILE] VARIANT...
#
# A VARIANT is NAME=YAML, the YAML a configuration fragment, e.g.
#   'q64=map_file: {mean_levels: 64}'  'g2=eandt: {ground_cell_size_m: 2}'
# The variant "raw" (the seed's map: 44 / 48-byte cells, 1 m ground cells) always runs first.
# Per variant and map (NDT 1 m, EA-NDT 1 m): cells, Eq. 8 bytes, file bytes, bytes per cell, share
# of the raw NDT 1 m bytes; per method (1 / 2 / 4 m source cells): success, ATE, and how far each
# scan's estimate moved from the raw map's (p50 / max, mm and degrees).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
data=suburban out=$(mktemp -d) threads=2 json=""
ndtkit=${NDTKIT_BIN:-$here/build/apps/ndtkit}
variants=()
while (($#)); do
  case $1 in
    --data) data=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --json) json=$2; shift 2 ;;
    -h|--help) sed -n '3,16p' "$0"; exit 0 ;;
    *) variants+=("$1"); shift ;;
  esac
done
case $data in
  suburban|highway) input=(--scenario "$data") ;;
  kitti) input=(--sequence "${NDTKIT_DATA:-$here/../shared/data}/kitti00_first16") ;;
  *) echo "map_encoding.sh: unknown --data $data" >&2; exit 2 ;;
esac
mkdir -p "$out"
run() {  # NAME YAML
  printf '%s\n' "$2" > "$out/$1.yaml"
  "$ndtkit" experiment positioning "${input[@]}" --out "$out/$1" --threads "$threads" \
    --config "$out/$1.yaml" > "$out/$1.log" 2>&1 || { tail -5 "$out/$1.log" >&2; exit 1; }
}
run raw $'map_file: {encoding: raw}\neandt: {ground_cell_size_m: 1}'
names=(raw)
for v in "${variants[@]}"; do
  run "${v%%=*}" "${v#*=}"
  names+=("${v%%=*}")
done
python3 - "$out" "$json" "${names[@]}" <<'EOF'
import json, math, sys
out, json_path, names = sys.argv[1], sys.argv[2], sys.argv[3:]

def tum(path):
    rows = {}
    for line in open(path):
        if line.strip() and not line.startswith('#'):
            v = [float(x) for x in line.split()]
            rows[round(v[0], 6)] = v[1:]
    return rows

def quat_angle_deg(a, b):  # TUM qx qy qz qw
    d = abs(sum(x * y for x, y in zip(a, b)))
    return math.degrees(2 * math.acos(min(1.0, d)))

def pct(v, p):
    v = sorted(v)
    return v[min(len(v) - 1, int(p * len(v)))] if v else float('nan')

base = json.load(open(f'{out}/raw/results.json'))
# Shares against the raw NDT 1 m map of the same reference poses (KITTI has two map sets).
ndt_raw = {m['reference']: m['size_eq8_bytes'] for m in base['maps'] if m['map_type'] == 'ndt'}
result = {'data': base['setup'], 'variants': []}
for name in names:
    r = json.load(open(f'{out}/{name}/results.json'))
    maps = [{'name': m['name'], 'cells': m['cells'], 'size_eq8_bytes': m['size_eq8_bytes'],
             'file_bytes': m['bytes'], 'bytes_per_cell': m['bytes'] / max(1, m['cells']),
             'share_of_raw_ndt_pct': 100.0 * m['bytes'] / ndt_raw[m['reference']]}
            for m in r['maps']]
    methods = []
    for row in r['rows']:
        if 'estimate' not in row:
            continue
        ref = next(b for b in base['rows'] if b['method'] == row['method'])
        a, b = tum(row['estimate']), tum(ref['estimate'])
        dp = [1000 * math.dist(a[t][:3], b[t][:3]) for t in a if t in b]
        dr = [quat_angle_deg(a[t][3:], b[t][3:]) for t in a if t in b]
        methods.append({'method': row['method'], 'success_pct': row['success_pct'],
                        'ate_pos_m': row['ate_pos_m'], 'ate_rot_deg': row['ate_rot_deg'],
                        'moved_p50_mm': pct(dp, 0.5), 'moved_max_mm': max(dp, default=0),
                        'moved_max_deg': max(dr, default=0)})
    result['variants'].append({'name': name, 'maps': maps, 'methods': methods})
print(f"| variant | map | cells | file B | B/cell | % of raw NDT 1 m |")
print("|---|---|---|---|---|---|")
for v in result['variants']:
    for m in v['maps']:
        print(f"| {v['name']} | {m['name']} | {m['cells']} | {m['file_bytes']} | "
              f"{m['bytes_per_cell']:.2f} | {m['share_of_raw_ndt_pct']:.2f} |")
print()
print("| variant | method | success % | ATE m / deg | moved from raw p50 / max mm, max deg |")
print("|---|---|---|---|---|")
for v in result['variants']:
    for m in v['methods']:
        print(f"| {v['name']} | {m['method']} | {m['success_pct']:.1f} | {m['ate_pos_m']:.4f} / "
              f"{m['ate_rot_deg']:.4f} | {m['moved_p50_mm']:.2f} / {m['moved_max_mm']:.2f}, "
              f"{m['moved_max_deg']:.4f} |")
if json_path:
    json.dump(result, open(json_path, 'w'), indent=1)
EOF
