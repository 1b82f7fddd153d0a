#!/usr/bin/env python3
"""Plot of bench/results/wavelet_k_sweep.csv (k_sweep.sh): relative L2 image error against the
uncompressed cube relight and against mc-render, versus the number of lighting coefficients,
for Haar with each term-selection rule and for SH at equal counts; one column per map.

usage: k_sweep_plot.py K_SWEEP.csv OUT.svg
"""
import csv
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("svg")
import matplotlib.pyplot as plt  # noqa: E402

STYLE = {
    "haar-magnitude": dict(color="tab:blue", marker="o", label="Haar, K largest |L|"),
    "haar-area": dict(color="tab:green", marker="s", label="Haar, area-weighted"),
    "haar-transport": dict(color="tab:red", marker="^", label="Haar, transport-weighted"),
    "sh": dict(color="black", marker="D", linestyle="--", label="SH, L² ≈ K"),
}


def main(path, out):
    rows = list(csv.DictReader(open(path)))
    envs = sorted({r["env"] for r in rows})
    series = defaultdict(list)
    floor = {}
    for r in rows:
        if r["method"] == "dense-cube":
            floor[r["env"]] = float(r["rel_err_vs_mc"])
            continue
        series[(r["env"], r["method"])].append(
            (int(r["coefficients"]), float(r["rel_err_vs_cube"]), float(r["rel_err_vs_mc"]))
        )
    fig, axes = plt.subplots(2, len(envs), figsize=(5.5 * len(envs), 8.5), squeeze=False, sharex=True)
    for col, env in enumerate(envs):
        for row, (idx, what) in enumerate([(1, "uncompressed cube transport"), (2, "mc-render reference")]):
            ax = axes[row][col]
            for method, style in STYLE.items():
                pts = sorted(series.get((env, method), []))
                if pts:
                    ax.loglog([p[0] for p in pts], [p[idx] for p in pts], **style)
            if idx == 2 and env in floor:
                ax.axhline(floor[env], color="grey", linewidth=0.8, label="uncompressed cube vs mc-render")
            ax.set_title(f"{env}: error vs {what}")
            ax.set_ylabel("relative L2 (RMSE) error, in mask")
            ax.grid(True, which="both", alpha=0.3)
            if row == 1:
                ax.set_xlabel("lighting coefficients (K, or L² for SH)")
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    print(f"plot: {out}", file=sys.stderr)


if __name__ == "__main__":
    main(*sys.argv[1:3])
