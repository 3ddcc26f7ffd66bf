#!/usr/bin/env python3
"""The hand-over pair (paper Remark 3; docs/closed_loop.md section 6): the deadband on primary
regulation without and with the supervisor's hand-over to the MPC, from the runs' files.

Usage: handover_table.py --run LABEL=OUTDIR [--run ...] --out handover.md

Per run, over all regions (b: the deadband's half-width from metrics.json):
- first recovery: the first time every |Δf_i| is within b after the excursion left it;
- re-deteriorations: the times some |Δf_i| leaves the band b again after the first recovery;
- worst |Δf| after the first recovery (mHz);
- injection variation: Σ_i Σ_k |μ_i(t_k+1) − μ_i(t_k)| after the first recovery, the total
  IBR injection's movement (pu of each region's IBR rating): the power fluctuations;
- late peak-to-peak: max over regions of max Δf_i − min Δf_i over the last 20 s (mHz);
- settled: the time after which every |Δf_i| stays within b;
- primary re-engagements after the first engagement (metrics.json deadband.engagements);
- the hand-over instant (metrics.json handover.time_s), or "none".
"""
import argparse
import csv
import json
import os

import atomic  # noqa: E402

LATE_WINDOW_S = 20.0


def read(folder):
    with open(os.path.join(folder, "metrics.json")) as f:
        metrics = json.load(f)
    with open(os.path.join(folder, "timeseries.csv"), newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], [[float(x) for x in r] for r in rows[1:]]
    regions = [r["name"] for r in metrics["regions"]]
    t = [r[0] for r in data]
    df = {g: [r[header.index(f"df_{g}_hz")] for r in data] for g in regions}
    mu = {g: [r[header.index(f"mu_{g}_pu")] for r in data] for g in regions}
    return metrics, t, df, mu


def summarise(metrics, t, df, mu):
    band = metrics["deadband"]["band_hz"]
    n = len(t)
    worst = [max(abs(df[g][k]) for g in df) for k in range(n)]
    left = next((k for k in range(n) if worst[k] > band), None)
    first = next((k for k in range(left, n) if worst[k] <= band), None) if left is not None else None
    redet, peak_after = 0, 0.0
    if first is not None:
        inside = True
        for k in range(first, n):
            peak_after = max(peak_after, worst[k])
            if inside and worst[k] > band:
                redet += 1
            inside = worst[k] <= band
    variation = 0.0
    if first is not None:
        variation = sum(abs(mu[g][k + 1] - mu[g][k]) for g in mu for k in range(first, n - 1))
    last_out = max((k for k in range(n) if worst[k] > band), default=None)
    settled = t[last_out + 1] if last_out is not None and last_out + 1 < n else None
    t_late = t[-1] - LATE_WINDOW_S
    p2p = max(max(v for tk, v in zip(t, df[g]) if tk >= t_late) -
              min(v for tk, v in zip(t, df[g]) if tk >= t_late) for g in df)
    reeng = sum(max(0, e - 1) for e in metrics["deadband"]["engagements"])
    ho = metrics.get("handover", {})
    return {
        "first": t[first] if first is not None else None,
        "redet": redet,
        "peak_after_mhz": 1e3 * peak_after,
        "p2p_mhz": 1e3 * p2p,
        "variation": variation,
        "settled": settled,
        "reeng": reeng,
        "handover": ho.get("time_s") if ho.get("handed_over") else None,
        "band": band,
    }


def fmt_t(v):
    return "never" if v is None else f"{v:.2f} s"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", action="append", required=True, metavar="LABEL=OUTDIR")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    rows = []
    for spec in a.run:
        label, folder = spec.split("=", 1)
        rows.append((label, summarise(*read(folder))))
    band = rows[0][1]["band"]
    lines = [f"### Deadband hand-over (Remark 3): band ±{band * 1e3:g} mHz on primary regulation, "
             "0.02 pu load step in Central", "",
             "| run | hand-over | first recovery | re-deteriorations | worst abs(Δf) after [mHz] "
             "| injection variation after [pu] "
             f"| late peak-to-peak (last {LATE_WINDOW_S:g} s) [mHz] | settled in band | primary re-engagements |",
             "|---|---|---|---|---|---|---|---|---|"]
    for label, s in rows:
        lines.append(f"| {label} | {fmt_t(s['handover']) if s['handover'] is not None else 'none'} | "
                     f"{fmt_t(s['first'])} | {s['redet']} | {s['peak_after_mhz']:.2f} | "
                     f"{s['variation']:.4f} | "
                     f"{s['p2p_mhz']:.3f} | {fmt_t(s['settled'])} | {s['reeng']} |")
    lines += ["", "Computed from each run's timeseries.csv and metrics.json by "
              "results/plot/handover_table.py (definitions in its docstring)."]
    atomic.write_text(a.out, "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
