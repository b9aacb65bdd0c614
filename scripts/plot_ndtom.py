#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Draws Saarinen et al. (IROS 2013)'s Figures 5-6 from `ndtkit experiment occupancy` results.

usage: /usr/bin/python3 scripts/plot_ndtom.py RESULTS_JSON OUT_DIR
Writes fig5_consistency.png (Eq. 9 against the static ground truth) and fig6_self_test.png
(Eq. 11, the dynamic self-test) over the clamping limit, one line per adaptation cap M, and the
original NDT-OM (no cap, occupancy-grid update) as a dashed line.
"""
import json
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def series(rows, key):
    lines = {}
    for r in rows:
        label = "NDT-OM (original)" if r["max_points"] is None else f"M = {int(r['max_points'])}"
        lines.setdefault(label, []).append((r["clamp_logodds"], r[key]))
    return {k: sorted(v) for k, v in lines.items()}


def plot(rows, key, ylabel, title, path):
    fig, ax = plt.subplots(figsize=(6, 4))
    for label, pts in series(rows, key).items():
        xs, ys = zip(*pts)
        ax.plot(xs, ys, "k--" if "original" in label else "-o", label=label)
    ax.set_xscale("log")
    ax.set_xlabel("clamping limit |log-odds|")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    results = json.loads(pathlib.Path(sys.argv[1]).read_text())
    rows = results["rows"]
    out = pathlib.Path(sys.argv[2])
    out.mkdir(parents=True, exist_ok=True)
    plot(rows, "consistency", "consistency with ground truth (Eq. 9)",
         "Fig. 5: static ground truth vs dynamic map", out / "fig5_consistency.png")
    plot(rows, "self_test", "dynamic self-test (Eq. 11)",
         "Fig. 6: scans against the map before insertion", out / "fig6_self_test.png")


if __name__ == "__main__":
    main()
