#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Draws ROADVIEW D5.7's Figure 6 and error-over-distance plots from `ndtkit experiment positioning`.

usage: /usr/bin/python3 scripts/plot_positioning.py OUT/results.json [OUT_DIR]
Writes (into OUT_DIR, default the folder of results.json):
  fig6_boxplots.png       horizontal and height error per method, box and whiskers: the map-based
                          methods on an axis that follows their errors (to their 99.5th
                          percentile; the count above it printed on top), the GNSS row on a
                          panel of its own
  error_over_distance.png horizontal error of each method over the distance travelled
  trajectory_errors.png   each estimate top-down, coloured by its horizontal error
One figure per reference when the experiment has several (KITTI: ground truth and lidar odometry).
"""
import json
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import numpy as np  # noqa: E402

KEYS = [("horizontal_error_m", "horizontal error (m)"), ("height_error_m", "height error (m)")]


def is_gnss(row):
    return "GNSS" in row["method"]


def axis_top(rows, key):
    """The top of an axis that shows every box and whisker of `rows` and their outliers up to
    the 99.5th percentile (points above it are counted on top of the axis)."""
    tops = []
    for r in rows:
        e = np.asarray(r["per_scan"][key], float)
        e = e[np.isfinite(e)]
        if e.size:
            tops.append(np.percentile(e, 99.5))
    return 1.15 * max(tops) if tops and max(tops) > 0 else 1.0


def box_panel(ax, rows, key, label, top):
    data, above = [], []
    for r in rows:
        e = [x for x in r["per_scan"][key] if np.isfinite(x)]
        data.append([x for x in e if x <= top] or [float("nan")])
        above.append(sum(1 for x in e if x > top))
    ax.boxplot(data, showfliers=True)
    ax.set_xticks(range(1, len(rows) + 1), [r["method"] for r in rows], rotation=45, ha="right")
    ax.set_ylim(0, top)
    for i, n in enumerate(above):
        if n:
            ax.text(i + 1, top * 0.97, f"+{n}", ha="center", va="top", fontsize=8, color="red")
    ax.set_ylabel(label)
    ax.grid(True, axis="y", alpha=0.3)


def boxplots(rows, path, title):
    """ROADVIEW D5.7 Figure 6: the map-based methods on an axis that follows their errors, the
    GNSS row on a panel of its own (its errors are two orders of magnitude larger)."""
    groups = [g for g in ([r for r in rows if not is_gnss(r)], [r for r in rows if is_gnss(r)]) if g]
    fig, axes = plt.subplots(len(groups), 2, squeeze=False,
                             figsize=(max(7, 1.0 * len(rows) + 3), 3.6 * len(groups)),
                             gridspec_kw={"height_ratios": [2, 1][: len(groups)]})
    for gi, g in enumerate(groups):
        for ki, (key, label) in enumerate(KEYS):
            box_panel(axes[gi][ki], g, key, label, axis_top(g, key))
    fig.suptitle(f"{title} (whiskers: 1.5 IQR; +n: errors above the axis)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def read_tum_xy(path):
    xy = [list(map(float, line.split()[1:3])) for line in open(path) if line.strip() and
          not line.startswith("#")]
    return np.asarray(xy)


def trajectories(rows, path, title):
    """Each estimate top-down, each scan coloured by its horizontal error (one colour scale)."""
    sel = []
    for r in rows:
        est = r.get("estimate")
        if not est or not pathlib.Path(est).exists():
            continue
        xy, err = read_tum_xy(est), np.asarray(r["per_scan"]["horizontal_error_m"], float)
        if len(xy) == len(err) and len(xy):
            sel.append((r["method"], xy, err))
    if not sel:
        return False
    vmax = max(np.percentile(e, 99) for _, _, e in sel) or 1.0
    cols = min(3, len(sel))
    rows_n = (len(sel) + cols - 1) // cols
    fig, axes = plt.subplots(rows_n, cols, squeeze=False, figsize=(4.2 * cols, 3.6 * rows_n))
    for ax in axes.flat[len(sel):]:
        ax.axis("off")
    for ax, (name, xy, err) in zip(axes.flat, sel):
        sc = ax.scatter(xy[:, 0], xy[:, 1], c=err, s=6, cmap="viridis", vmin=0, vmax=vmax)
        ax.set_title(name, fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=7)
    fig.colorbar(sc, ax=axes.ravel().tolist(), label="horizontal error (m)")
    fig.suptitle(f"{title}: estimates top-down (x, y in m)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def over_distance(rows, path, title):
    fig, ax = plt.subplots(figsize=(7, 4))
    for r in rows:
        ps = r["per_scan"]
        ax.plot(ps["distance_m"], ps["horizontal_error_m"], label=r["method"], linewidth=1)
    ax.set_yscale("log")
    ax.set_xlabel("distance travelled along the reference (m)")
    ax.set_ylabel("horizontal error (m)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    results = pathlib.Path(argv[1])
    try:
        doc = json.loads(results.read_text())
        rows = [r for r in doc["rows"] if "per_scan" in r]
    except (OSError, ValueError, KeyError) as e:
        print(f"plot_positioning: {results}: {e}", file=sys.stderr)
        return 1
    if not rows:
        print(f"plot_positioning: {results}: no rows with per-scan errors", file=sys.stderr)
        return 1
    out = pathlib.Path(argv[2]) if len(argv) > 2 else results.parent
    out.mkdir(parents=True, exist_ok=True)
    refs = sorted({r.get("reference", "ground_truth") for r in rows})
    for ref in refs:
        sel = [r for r in rows if r.get("reference", "ground_truth") == ref]
        suffix = "" if ref == "ground_truth" else f"_{ref}"
        title = f"reference: {ref.replace('_', ' ')}"
        boxplots(sel, out / f"fig6_boxplots{suffix}.png", title)
        over_distance(sel, out / f"error_over_distance{suffix}.png", title)
        made = trajectories(sel, out / f"trajectory_errors{suffix}.png", title)
        print(f"{out / f'fig6_boxplots{suffix}.png'}, {out / f'error_over_distance{suffix}.png'}"
              + (f", {out / f'trajectory_errors{suffix}.png'}" if made else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
