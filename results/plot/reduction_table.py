#!/usr/bin/env python3
"""The per-region reduction table (paper Sec. IV-C) from `ffr reduce-model` (Fig. 6 is
figures.py's).

Usage: reduction_table.py REDUCED.json --out TABLE.md

Writes TABLE.md (every region: orders, HSVs, rho, bound, H-inf error, RMSE, and the totals) and
prints it.
"""
import argparse
import json
import sys

import atomic  # noqa: E402  (results/plot/atomic.py)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("reduced")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    with open(args.reduced) as f:
        red = json.load(f)
    settings = red["settings"]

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
    atomic.write_text(args.out, text)
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
