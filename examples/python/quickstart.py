#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""ndtkit from Python, notebook style: simulate a map drive and a later drive of the same road,
build an EA-NDT map from the first, position the second on it scan by scan, and evaluate.

    /usr/bin/python3 examples/python/quickstart.py [--scenario config/scenarios/suburban.yaml]
"""
import argparse
from pathlib import Path

import numpy as np

import ndtkit

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--scenario", default="config/scenarios/suburban.yaml")
parser.add_argument("--scans", type=int, default=20, help="scans of each drive")
parser.add_argument("--out", default="out/python-quickstart")
args = parser.parse_args()
out = Path(args.out)
out.mkdir(parents=True, exist_ok=True)

# %% Two drives of one scenario, their sweeps generated as they are read (nothing on disk).
map_drive, drive = ndtkit.simulate(args.scenario, 0), ndtkit.simulate(args.scenario, 1)
scan = drive[0]
print(f"{map_drive}: scan 0 holds {len(scan)} points; xyz is a {scan.xyz.dtype} view "
      f"{scan.xyz.shape}, labels {scan.labels.dtype}")

# %% An EA-NDT map of the map drive's first scans (on its reference poses), written to disk.
cfg = ndtkit.Config()
m = ndtkit.build_map(map_drive, "ea-ndt", cfg, frames=f"0:{args.scans}")
m.write(str(out / "map.ndtmap"))
print(f"{m}: {m.file_bytes} B on disk; cell means {m.means.shape}")

# %% Position the second drive scan by scan, from its first reference pose.
loc = ndtkit.Localizer(ndtkit.Target.from_map_file(str(out / "map.ndtmap")), cfg, "d2d")
poses, stamps = drive.poses, drive.stamps
loc.reset(poses[0], stamps[0], motion_per_scan=np.linalg.inv(poses[0]) @ poses[1])
estimates = [loc.step(drive[i], stamps[i]) for i in range(args.scans)]
est = np.array([e["T_map_lidar"] for e in estimates])
ape = ndtkit.ape(poses[: args.scans], est)
ok = sum(e["ok"] for e in estimates)
print(f"positioned {ok}/{args.scans} scans; APE mean {np.mean(ape):.3f} m, max {max(ape):.3f} m")

# %% One registration on its own, with its result: converged, judgement, Hessian. The scan is
# deskewed first (its points span a sweep of motion; the motion here is the reference's).
sweep = np.linalg.inv(poses[5]) @ poses[6]
r = ndtkit.register(ndtkit.Target.from_map_file(str(out / "map.ndtmap")),
                    drive[5].deskewed(sweep, stamps[6] - stamps[5]), "d2d",
                    init=poses[5] @ ndtkit.parse_pose("0.5 -0.3 0 0 0 2"), config=cfg)
err = np.linalg.norm(r["T_target_source"][:3, 3] - poses[5][:3, 3])
print(f"register from 0.6 m / 2 deg off: {r['judgement']} after {r['iterations']} iterations, "
      f"{err:.3f} m from the truth; Hessian eigenvalues >= {np.linalg.eigvalsh(r['hessian']).min():.1f}")
assert ok == args.scans and max(ape) < 0.2 and r["converged"] and err < 0.1
