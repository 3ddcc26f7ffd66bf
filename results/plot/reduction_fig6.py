#!/usr/bin/env python3
"""Paper Fig. 6 for one region, and the per-region reduction table, from `ffr reduce-model`.

Usage: reduction_fig6.py REDUCED.json RESPONSES_DIR --region NAME --out PREFIX [--max-order 3]

Writes PREFIX.png (top: step responses of the full model and r = 1..max-order; bottom left:
rho(r) = sum_1^r sigma / sum sigma, and the ratio of squares; bottom right: step-response RMSE for
r = 1..n_min), PREFIX.md (every region: orders, HSVs, rho, bound, H-inf error, RMSE, and the
totals) and prints PREFIX.md.
"""
import argparse
import csv
import json
import os
import sys

import atomic  # noqa: E402  (results/plot/atomic.py)
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("reduced")
    ap.add_argument("responses")
    ap.add_argument("--region", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--max-order", type=int, default=3)
    args = ap.parse_args()
    with open(args.reduced) as f:
        red = json.load(f)
    regions = {r["name"]: r for r in red["regions"]}
    if args.region not in regions:
        sys.exit(f"error: region {args.region!r} not in {args.reduced} ({', '.join(regions)})")
    reg = regions[args.region]
    with open(os.path.join(args.responses, f"step_{args.region}.csv"), newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], [[float(x) for x in r] for r in rows[1:]]
    cols = {h: [r[i] for r in data] for i, h in enumerate(header)}
    settings = red["settings"]

    fig = plt.figure(figsize=(8, 6), dpi=120)
    top = fig.add_subplot(2, 1, 1)
    top.plot(cols["t_s"], cols["full_hz"], "k-", lw=2.0, label=f"full ({reg['order_full']} states)")
    for r in range(1, min(args.max_order, reg["order_minimal"]) + 1):
        top.plot(cols["t_s"], cols[f"r{r}_hz"], "--", lw=1.3, label=f"r = {r}")
    top.set_xlabel("time [s]")
    top.set_ylabel("Δf [Hz]")
    top.set_title(f"{args.region}: step response to {settings['step_magnitude_pu']:+g} pu "
                  f"(region isolated), full and balanced truncations")
    top.grid(True, alpha=0.3)
    top.legend(fontsize=8)
    orders = list(range(1, reg["order_minimal"] + 1))
    left = fig.add_subplot(2, 2, 3)
    left.plot(orders, [100 * x for x in reg["rho_by_order"]], "o-", label="Σσ (paper eq. (61))")
    left.plot(orders, [100 * x for x in reg["rho_squared_by_order"]], "s--", label="Σσ²")
    left.set_xlabel("order r")
    left.set_ylabel("ρ(r) [%]")
    left.grid(True, alpha=0.3)
    left.legend(fontsize=8)
    right = fig.add_subplot(2, 2, 4)
    right.semilogy(orders, reg["step_rmse_by_order"], "o-")
    right.set_xlabel("order r")
    right.set_ylabel("step-response RMSE [Hz]")
    right.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    atomic.save_png(fig, args.out + ".png")

    lines = ["### Model reduction (paper Sec. IV-C, Fig. 6)", "",
             f"Minimal realisation tolerance {settings['minimal_realization_tolerance']:g}; "
             f"rule `{settings['rule']}`. ρ = Σ_1^r σ / Σ σ (paper), ρ₂ with squared HSVs. "
             f"Bound 2 Σ neglected σ; H∞ error ‖G_i − Ĝ_i‖∞ (pu/pu); RMSE of the "
             f"{settings['step_magnitude_pu']:+g} pu step response over {settings['step_horizon_s']:g} s.",
             "", "| region | full | minimal | reduced | σ1 | σ2 | σ3 | σ4 | ρ(r) | ρ₂(r) | bound | H∞ error | RMSE [Hz] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in red["regions"]:
        h = r["hsv"] + [float("nan")] * 4
        lines.append(f"| {r['name']} | {r['order_full']} | {r['order_minimal']} | {r['order_reduced']} | "
                     + " | ".join(f"{x:.3e}" for x in h[:4])
                     + f" | {100 * r['rho']:.3f} % | {100 * r['rho_squared']:.4f} % | {r['error_bound']:.3e} | "
                     f"{r['error_hinf']:.3e} | {r['step_rmse']:.3e} |")
    lines += ["", f"Totals: {red['num_states_full']} → {red['num_states_minimal']} → {red['num_states']} "
              f"states (full → minimal → reduced, tie-lines included)."]
    text = "\n".join(lines) + "\n"
    atomic.write_text(args.out + ".md", text)
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
