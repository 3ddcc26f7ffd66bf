#!/usr/bin/env python3
"""Paper Table III from `ffr design-primary` outputs (Fig. 5 is figures.py's).

Usage: primary_table3.py --design LABEL=PRIMARY.json [--design ...] --out TABLE.md

The first design is the main one. Writes TABLE.md (per design: our optimum beside the reference
(paper Table III) with K_eff, M_eff, the cost of both and the isolated nadirs with and without
IBR against UFLS) and prints it.
"""
import argparse
import json
import sys

import atomic  # noqa: E402  (results/plot/atomic.py)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--design", action="append", required=True, help="LABEL=PRIMARY.json")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    designs = []
    for spec in args.design:
        parts = spec.split("=")
        if len(parts) != 2:
            sys.exit(f"error: --design {spec!r}: expected LABEL=PRIMARY.json")
        label, pj = parts
        with open(pj) as f:
            designs.append((label, json.load(f)))

    ufls = designs[0][1]["nadir_constraint"]["ufls_deviation_hz"]
    lines = ["### Primary design (paper Sec. IV-A, Table III)", ""]
    for label, prim in designs:
        c = prim["cost"]
        nc = prim["nadir_constraint"]
        lines += [f"**{label}**: J = (1/T)∫ μ1 Δf² + μ2 (dΔf/dt)² + μ3 u² dt, T = {c['horizon_s']:g} s, "
                  f"μ = {c['mu']}, Δf in {c['frequency_unit']}, step {c['disturbance_pu']:+g} pu, "
                  f"{prim['multistart']['starts']} starts, {prim['solver']['backend']}"
                  + (f", isolated nadir ≥ UFLS + {nc['margin_hz']:g} Hz" if nc["enabled"] else "") + ".", "",
                  "| region | H_c | D_c | K̄_d | K_d | γ | K_eff | M_eff | cost | starts at best | paper H_c / D_c / K̄_d / γ | paper's θ cost (ratio) |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in prim["regions"]:
            ref = r.get("reference")
            ref_txt = (f"{ref['h_c']:.2f} / {ref['d_c']:.2f} / {ref['kbar_d']:.2f} / {ref['gamma']:.2f}"
                       if ref else "")
            ref_cost = f"{ref['cost']:.4e} ({ref['cost'] / r['cost']:.3f})" if ref else ""
            lines.append(f"| {r['name']} | {r['h_c']:.3f} | {r['d_c']:.3f} | {r['kbar_d']:.2f} | {r['k_d']:.3f} | "
                         f"{r['gamma']:.3f} | {r['k_eff']:.3f} | {r['m_eff']:.3f} | {r['cost']:.4e} | "
                         f"{r['starts_at_best']}/{len(r['starts'])} | {ref_txt} | {ref_cost} |")
        lines += ["", f"Isolated nadirs for the design step (UFLS {ufls:+.2f} Hz):", "",
                  "| region | without IBR [Hz] | with IBR [Hz] | with paper's θ [Hz] |", "|---|---|---|---|"]
        for r in prim["regions"]:
            ref = r.get("reference")
            flag = lambda v: f"{v:.4f}" + (" (below)" if v < ufls else "")
            lines.append(f"| {r['name']} | {flag(r['nadir_without_ibr_hz'])} | {flag(r['nadir_with_ibr_hz'])} | "
                         f"{flag(ref['nadir_hz']) if ref else ''} |")
        if not prim["regions"][0]["identifiable"]:
            lines += ["", "T_d = T_c: the controller depends only on K_eff and M_eff; " +
                      "; ".join(sorted({r['representative_rule'].split('; ', 1)[1] for r in prim['regions']})) + "."]
        lines.append("")
    text = "\n".join(lines)
    atomic.write_text(args.out, text)
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
