#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Draws ROADVIEW D5.7's Figure 6 and error-over-distance plots from `ndtkit experiment positioning`.

usage: /usr/bin/python3 scripts/plot_positioning.py OUT/results.json [OUT_DIR]
Writes (into OUT_DIR, default the folder of results.json):
  fig6_boxplots.png       horizontal and height error per method, box and whiskers; as in the
                          seed, errors above 1.0 m are cut off and their count is printed on top
  error_over_distance.png horizontal error of each method over the distance travelled
One figure per reference when the experiment has several (KITTI: ground truth and lidar odometry).
"""
import json
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

CUT_M = 1.0  # ROADVIEW D5.7 Figure 6: outliers above 1.0 m are cut out


def boxplots(rows, path, title):
    fig, axes = plt.subplots(1, 2, figsize=(max(6, 1.1 * len(rows) + 2), 4.5), sharey=True)
    names = [r["method"] for r in rows]
    for ax, key, label in zip(axes, ["horizontal_error_m", "height_error_m"],
                              ["horizontal error (m)", "height error (m)"]):
        data, cut = [], []
        for r in rows:
            e = r["per_scan"][key]
            data.append([x for x in e if x <= CUT_M] or [float("nan")])
            cut.append(sum(1 for x in e if x > CUT_M))
        ax.boxplot(data, showfliers=True)
        ax.set_xticks(range(1, len(names) + 1), names, rotation=45, ha="right")
        ax.set_ylim(0, CUT_M * 1.08)
        for i, n in enumerate(cut):
            if n:
                ax.text(i + 1, CUT_M * 1.02, f"+{n}", ha="center", fontsize=8, color="red")
        ax.set_ylabel(label)
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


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
        print(f"{out / f'fig6_boxplots{suffix}.png'}, {out / f'error_over_distance{suffix}.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
