#!/usr/bin/env python3
"""Table IV: our closed-loop metrics beside the paper's, and the damping sweep (the table of
Fig. 10; the figure is figures.py's).

Usage: table4.py --run LABEL=OUTDIR[:REGION,...] [--run ...] --damping D=OUTDIR [...]
       --out table4.md

Each --run is one row group: the regions listed (default: the region with the lowest minimum
deviation) with the minimum deviation min Δf (the nadir of these under-frequency events, as the
paper's nadir column; with the maximum beside it when the run also goes well above nominal),
instantaneous and 0.5 s RoCoF, settling time (2 % of the largest excursion), the control effort
(∫0-30 s Σ|λ_i μ_i|) and the violated constraints, read from OUTDIR/metrics.json. The paper's
column is its Table IV (the numbers in docs/ksa-case.md), for comparison only.
"""
import argparse
import json
import os

import atomic  # noqa: E402

# The paper's Table IV as the case sheet quotes it (nadir Hz, RoCoF Hz/s, settling s, effort).
PAPER = {
    "s4-central": "-0.1441, 0.7184, 3.33 s, 0.5437, none",
    "s5-central-no-primary": "-0.3039, 0.7223, 5.51 s, 0.5764, scheduled power",
    "s7-multi-area": "W/E -0.1470/-0.1287, 0.3875/0.2025, 11.04/19.91 s, 1.2821, none",
    "s8-pseudorandom": "-0.0934..-0.1340, 0.5742, NA, 0.3072, scheduled power",
}


def load(folder):
    with open(os.path.join(folder, "metrics.json")) as f:
        return json.load(f)


def violations(m):
    v = [k.replace("_", " ") for k, x in m["violations"].items() if x is not False]
    return ", ".join(v) if v else "none"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", action="append", default=[])
    ap.add_argument("--damping", action="append", default=[])
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    lines = ["### Table IV: closed loop on the full-order plant (ours) and the paper's", "",
             "| scenario | mode | region | min Δf [Hz] | RoCoF [Hz/s] | RoCoF 0.5 s [Hz/s] | "
             "settling [s] | effort 0-30 s | violations | failed QPs | paper |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for spec in args.run:
        label, rest = spec.split("=", 1)
        folder, _, regs = rest.partition(":")
        m = load(folder)
        regions = m["regions"]
        if regs:
            regions = [r for r in regions if r["name"] in regs.split(",")]
        else:
            regions = [min(regions, key=lambda r: r["min_deviation_hz"])]
        for r in regions:
            st = r["settling_time_s"]
            lo, hi = r["min_deviation_hz"], r["max_deviation_hz"]
            # A run with several load changes (scenario 8): its lowest and highest Δf.
            nadir = f"{lo:.4f} / +{hi:.4f} (min / max)" if hi > 0.5 * abs(lo) else f"{lo:.4f}"
            lines.append(
                f"| {label} | {m['mode']} | {r['name']} | {nadir} | "
                f"{r['max_rocof_hz_per_s']:.4f} | {r['max_rocof_window_hz_per_s']:.4f} | "
                f"{'NA' if st is None else f'{st:.2f}'} | {m['control_effort']['abs']:.4f} | "
                f"{violations(m)} | {m['failed_qp_solves']} | {PAPER.get(label, '')} |")
    if args.damping:
        lines += ["", "Damping sweep (scenario 6, Central):", "",
                  "| D_i | min Δf [Hz] | settling [s] | effort |", "|---|---|---|---|"]
        nadirs = []
        for spec in args.damping:
            d, folder = spec.split("=", 1)
            m = load(folder)
            c = m["regions"][0]
            nadirs.append(c["min_deviation_hz"])
            st = c["settling_time_s"]
            lines.append(f"| {d} | {c['min_deviation_hz']:.4f} | {'NA' if st is None else f'{st:.2f}'} | "
                         f"{m['control_effort']['abs']:.4f} |")
        spread = (max(nadirs) - min(nadirs)) / abs(min(nadirs))
        lines += ["", f"Min Δf (nadir) spread over the damping values: {100 * spread:.2f} % of the deepest "
                  "(paper: under 4 %)."]
    text = "\n".join(lines) + "\n"
    atomic.write_text(args.out, text)
    print(text, end="")


if __name__ == "__main__":
    main()
