#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""What calling ndtkit from Python costs: a 100 000-point scan registered (P2D and D2D) through
ndtkit.register, the call's wall time in Python against the C++ call's own duration (call_ms,
measured inside the binding around localization::register_scan), median of --repeat runs.

    PYTHONPATH=build/python /usr/bin/python3 bench/python_overhead.py [--repeat 15] [--json F]
"""
import argparse
import json
import statistics
import time

import numpy as np

import ndtkit

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--scenario", default="config/scenarios/suburban.yaml")
parser.add_argument("--points", type=int, default=100_000)
parser.add_argument("--repeat", type=int, default=15)
parser.add_argument("--json", default="")
args = parser.parse_args()

drive = ndtkit.simulate(args.scenario, 0)
target = ndtkit.Target.from_cloud(drive[0])
scan = drive[2]
pick = np.random.default_rng(1).choice(len(scan), args.points, replace=False)
source = ndtkit.PointCloud(scan.xyz[pick], intensity=scan.intensity[pick])
init = np.linalg.inv(drive.poses[0]) @ drive.poses[2]
rows = {}
for method in ("p2d", "d2d"):
    ndtkit.register(target, source, method, init=init)  # warm: the target's neighbour indexes
    wall, call = [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        r = ndtkit.register(target, source, method, init=init)
        wall.append(1e3 * (time.perf_counter() - t0))
        call.append(r["call_ms"])
    w, c = statistics.median(wall), statistics.median(call)
    rows[method] = {"python_ms": w, "cpp_ms": c, "overhead": (w - c) / c,
                    "iterations": r["iterations"], "points": args.points}
    print(f"{method}: Python {w:.2f} ms, C++ {c:.2f} ms, overhead {100 * (w - c) / c:.2f} % "
          f"({args.repeat} runs, {r['iterations']} iterations)")
if args.json:
    with open(args.json, "w") as f:
        json.dump(rows, f, indent=2)
