#!/usr/bin/env python3
"""The terminal-cost comparison: Table IV's scenario-4 row for controllers that differ only in
their terminal ingredients ("terminal": "none" and "lqr", docs/controller.md), each beside its
closed-loop certificate (ffr analyze), all read from the runs and the analyses.

Usage: terminal_table.py --run LABEL=RUNDIR:ANALYSIS.json [--run ...] --out terminal.md

Per run: the lowest region's min Δf, instantaneous and 0.5 s RoCoF, settling time, control
effort, violations and failed QPs (RUNDIR/metrics.json, as table4.py); the largest terminal-set
slack ε_T over the solves (RUNDIR/mpc_log.csv's eps_terminal, "—" without the column); the
certificate's spectral radius and slowest time constant (ANALYSIS.json's certificate).
"""
import argparse
import csv
import json
import os

import atomic  # noqa: E402


def load(path):
    with open(path) as f:
        return json.load(f)


def largest_eps_terminal(folder):
    """The largest ε_T of the run's solves, and how many solves there were (None without the
    column: a controller without a terminal set)."""
    with open(os.path.join(folder, "mpc_log.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows or "eps_terminal" not in rows[0]:
        return None, len(rows)
    return max(float(r["eps_terminal"]) for r in rows), len(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", action="append", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    lines = ["### Terminal cost and set: scenario 4 with and without (computed from the runs)", "",
             "| controller | min Δf [Hz] | RoCoF [Hz/s] | RoCoF 0.5 s [Hz/s] | settling [s] | "
             "effort 0-30 s | violations | failed QPs | max ε_T (solves) | certificate ρ | "
             "slowest mode τ [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for spec in args.run:
        label, rest = spec.split("=", 1)
        folder, analysis = rest.rsplit(":", 1)
        m = load(os.path.join(folder, "metrics.json"))
        r = min(m["regions"], key=lambda x: x["min_deviation_hz"])
        st = r["settling_time_s"]
        v = [k.replace("_", " ") for k, x in m["violations"].items() if x is not False]
        eps, solves = largest_eps_terminal(folder)
        cert = load(analysis)["certificate"]
        lines.append(
            f"| {label} | {r['min_deviation_hz']:.4f} | {r['max_rocof_hz_per_s']:.4f} | "
            f"{r['max_rocof_window_hz_per_s']:.4f} | {'NA' if st is None else f'{st:.2f}'} | "
            f"{m['control_effort']['abs']:.4f} | {', '.join(v) if v else 'none'} | "
            f"{m['failed_qp_solves']} | {'—' if eps is None else f'{eps:.3g} ({solves})'} | "
            f"{cert['spectral_radius']:.4f} | {cert['slowest_mode']['time_constant_s']:.3g} |")
    text = "\n".join(lines) + "\n"
    atomic.write_text(args.out, text)
    print(text, end="")


if __name__ == "__main__":
    main()
