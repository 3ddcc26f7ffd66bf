#!/usr/bin/env python3
"""Paper Table III and Fig. 5 from `ffr design-primary` outputs.

Usage: primary_table3_fig5.py --design LABEL=PRIMARY.json=RESPONSES.csv [--design ...] --out PREFIX

The first design is the main one. Writes PREFIX.md (per design: our optimum beside the reference
(paper Table III) with K_eff, M_eff, the cost of both and the isolated nadirs with and without
IBR against UFLS), PREFIX.png (Fig. 5: each region isolated, 0.02 pu step, without IBR dashed,
each design solid, UFLS line) and prints PREFIX.md.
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
    ap.add_argument("--design", action="append", required=True, help="LABEL=PRIMARY.json=RESPONSES.csv")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    designs = []
    for spec in args.design:
        parts = spec.split("=")
        if len(parts) != 3:
            sys.exit(f"error: --design {spec!r}: expected LABEL=PRIMARY.json=RESPONSES.csv")
        label, pj, rc = parts
        with open(pj) as f:
            prim = json.load(f)
        with open(rc, newline="") as f:
            rows = list(csv.reader(f))
        cols = {h: [float(r[i]) for r in rows[1:]] for i, h in enumerate(rows[0])}
        designs.append((label, prim, cols))

    ufls = designs[0][1]["nadir_constraint"]["ufls_deviation_hz"]
    lines = ["### Primary design (paper Sec. IV-A, Table III)", ""]
    for label, prim, _ in designs:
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
    atomic.write_text(args.out + ".md", text)

    regions = [r["name"] for r in designs[0][1]["regions"]]
    fig, axes = plt.subplots(2, (len(regions) + 1) // 2, figsize=(9, 6), dpi=120, squeeze=False)
    for ax, name in zip(axes.flat, regions):
        t = designs[0][2]["t_s"]
        ax.plot(t, designs[0][2][f"df_{name}_without_ibr_hz"], "k--", lw=1.2, label="without IBR")
        for label, _, cols in designs:
            ax.plot(cols["t_s"], cols[f"df_{name}_with_ibr_hz"], "-", lw=1.4, label=f"with IBR ({label})")
        ax.axhline(ufls, color="r", lw=1.0, ls=":", label="UFLS")
        ax.set_title(f"{name} (isolated)")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("Δf [Hz]")
        ax.grid(True, alpha=0.3)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("Fig. 5: 0.02 pu load step, each region isolated")
    fig.tight_layout()
    atomic.save_png(fig, args.out + ".png")
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
