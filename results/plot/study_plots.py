#!/usr/bin/env python3
"""Plots of a study folder (`ffr study run`): box plots per variant of the worst (lowest) minimum
deviation, the settling time and the control effort, with the share of cases above UFLS (Monte
Carlo); or the worst minimum deviation against the first axis (sweep).

Usage: study_plots.py STUDYDIR --out FIG.png [--title T] [--ufls HZ]
"""
import argparse
import csv
import os

import atomic  # noqa: E402
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("--out", required=True)
    ap.add_argument("--title", default="")
    ap.add_argument("--ufls", type=float, default=-0.15)
    args = ap.parse_args()
    with open(os.path.join(args.dir, "cases.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    variants = list(dict.fromkeys(r["variant"] for r in rows))
    header = list(rows[0].keys())
    sweep = "event1_region" not in header
    if sweep:
        axis = header[2]
        fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
        for v in variants:
            pts = [(float(r[axis]), float(r["worst_min_deviation_hz"])) for r in rows if r["variant"] == v]
            ax.plot(*zip(*pts), "o-", label=v)
        ax.axhline(args.ufls, color="k", ls=":", lw=1, label="UFLS")
        ax.set_xlabel(axis)
        ax.set_ylabel("worst min Δf [Hz]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(args.title)
    else:
        fig, axes = plt.subplots(1, 3, figsize=(12, 4), dpi=120)
        series = [("worst_min_deviation_hz", "worst min Δf [Hz]"), ("settling_time_s", "settling time [s]"),
                  ("effort", "control effort 0-30 s [pu·s]")]
        for ax, (col, label) in zip(axes, series):
            data = [[float(r[col]) for r in rows if r["variant"] == v and r[col] != ""]
                    for v in variants]
            ax.boxplot(data, labels=variants, showfliers=True)
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
            if col == "worst_min_deviation_hz":
                ax.axhline(args.ufls, color="k", ls=":", lw=1)
                for i, v in enumerate(variants):
                    vr = [r for r in rows if r["variant"] == v]
                    share = 100.0 * sum(r["above_ufls"] == "1" for r in vr) / len(vr)
                    ax.text(i + 1, ax.get_ylim()[1], f"{share:.0f} % above UFLS", ha="center",
                            va="bottom", fontsize=8)
        fig.suptitle(args.title)
    fig.tight_layout()
    atomic.save_png(fig, args.out)


if __name__ == "__main__":
    main()
