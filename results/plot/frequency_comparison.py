#!/usr/bin/env python3
"""Regional frequency deviations of several ffr runs side by side: a CSV and a table (the figure
is figures.py's).

Usage: frequency_comparison.py --run LABEL=OUTDIR [--run ...] --out PREFIX [--title T]

Reads OUTDIR/timeseries.csv and OUTDIR/metrics.json of each run (the output folder of
`ffr simulate`). Writes PREFIX.csv (t_s and every run's df columns; runs must share their sample
times) and PREFIX.md (the minimum and maximum deviation and their times, RoCoF and the UFLS
verdict per run and region); prints PREFIX.md.
"""
import argparse
import csv
import os
import sys

import atomic  # noqa: E402  (results/plot/atomic.py)
import runs as runs_mod  # noqa: E402  (results/plot/runs.py)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", action="append", required=True, help="LABEL=OUTDIR")
    ap.add_argument("--out", required=True, help="output prefix")
    ap.add_argument("--title", default="")
    args = ap.parse_args()
    runs = []
    for spec in args.run:
        if "=" not in spec:
            sys.exit(f"error: --run {spec!r}: expected LABEL=OUTDIR")
        label, folder = spec.split("=", 1)
        runs.append((label, *runs_mod.read_run(folder)[:2]))

    regions = [r["name"] for r in runs[0][2]["regions"]]
    ufls = runs[0][2]["ufls_deviation_hz"]
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)

    t = runs[0][1]["t_s"]
    for label, cols, _ in runs[1:]:
        if cols["t_s"] != t:
            sys.exit(f"error: run {label!r} has other sample times than {runs[0][0]!r}")
    header = ["t_s"] + [f"df_{n}_hz[{label}]" for label, _, _ in runs for n in regions]
    with atomic.open_atomic(args.out + ".csv", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for j in range(len(t)):
            w.writerow([f"{t[j]:.6g}"] + [f"{cols[f'df_{n}_hz'][j]:.10g}"
                                           for _, cols, _ in runs for n in regions])

    lines = [f"### {args.title}" if args.title else "", "",
             f"UFLS limit {ufls:+.3f} Hz. RoCoF: instantaneous max |dΔf/dt| and the "
             f"{runs[0][2]['rocof_window_s']*1000:.0f} ms window average.", "",
             "| run | region | min Δf [Hz] | at [s] | max Δf [Hz] | at [s] | RoCoF [Hz/s] "
             "| RoCoF window [Hz/s] | UFLS |",
             "|---|---|---|---|---|---|---|---|---|"]
    for label, _, metrics in runs:
        for r in metrics["regions"]:
            verdict = "**below**" if r["ufls_crossed"] else "above"
            lines.append(f"| {label} | {r['name']} | {r['min_deviation_hz']:.4f} "
                         f"| {r['min_deviation_time_s']:.2f} | {r['max_deviation_hz']:+.4f} "
                         f"| {r['max_deviation_time_s']:.2f} "
                         f"| {r['max_rocof_hz_per_s']:.4f} | {r['max_rocof_window_hz_per_s']:.4f} "
                         f"| {verdict} |")
    text = "\n".join(lines).lstrip("\n") + "\n"
    atomic.write_text(args.out + ".md", text)
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
