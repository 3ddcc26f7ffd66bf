#!/usr/bin/env python3
"""Paper Table II's inertia row from model.json files: ours beside the published values.

Usage: inertia_table.py MODEL.json [MODEL.json ...] --out TABLE.md   (prints the table too)
"""
import argparse
import json
import os
import sys

import atomic  # results/plot/atomic.py


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="+")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    lines = ["### Regional inertia H_i = Σ S_m H_m / S_T (paper eq. (5), Table II)", "",
             "| grid | region | S_T [GW] | H_i [s] | paper H_i [s] | λ_i (IBR share) | β_i [pu] |",
             "|---|---|---|---|---|---|---|"]
    for path in args.models:
        with open(path) as f:
            m = json.load(f)
        for r in m["regions"]:
            ref = r.get("reference_inertia_h_s")
            ref_txt = "" if ref is None else f"{ref:.2f}"
            if ref is not None and abs(round(r["inertia_h_s"], 2) - ref) > 1e-9:
                ref_txt += " (differs)"
            lines.append(f"| {m['source']['grid_name']} | {r['name']} | {r['base_gw']:.1f} | "
                         f"{r['inertia_h_s']:.2f} | {ref_txt} | {r['ibr_share']:.3f} | "
                         f"{r['beta_pu']:.2f} |")
    lines += ["", "Southern: 2.7 GW x 5 s / 10.7 GW = 1.262 s; the paper prints 1.23."]
    text = "\n".join(lines) + "\n"
    atomic.write_text(args.out, text)
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
