#!/usr/bin/env python3
"""The distributed MPC against the centralised one on KSA (docs/controller.md "Distributed MPC"):
scenarios 4 and 7 closed loop with the centralised controller and with the distributed one at
1 and 3 coordination iterations per SCADA instant and iterated to convergence; Table IV's metrics
side by side.

Usage: distributed.py --ffr FFR --out DIR --reduced R --primary P --grid G

Each controller is designed from the settings the KSA runs use (configs/mpc/ksa-2030.json for s4,
ksa-2030-wide-band.json for s7) with "architecture" and "coordination" added; each scenario is
the committed one with its controller replaced. Writes DIR/distributed.md and the runs in DIR.
"""
import argparse
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "plot"))
import atomic  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIGS = os.path.join(HERE, "..", "configs")
# (scenario, MPC settings, the regions Table IV reports)
CASES = [("s4-central", "ksa-2030.json", ["Central"]),
         ("s7-multi-area", "ksa-2030-wide-band.json", ["Western", "Eastern"])]
# (label, coordination iterations; None: the centralised QP)
MODES = [("centralised", None), ("distributed, 1 iteration", 1),
         ("distributed, 3 iterations", 3), ("distributed, converged", 1000)]


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit(f"distributed.py: {' '.join(cmd)} failed (exit {p.returncode}): {p.stderr.strip()}")


LOCAL_QP_CAP = 10000


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for k in ("ffr", "out", "reduced", "primary", "grid"):
        ap.add_argument("--" + k, required=True)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    rows = []
    for scen, mpc, regions in CASES:
        for label, iterations in MODES:
            tag = f"{scen}-{'central' if iterations is None else iterations}"
            with open(os.path.join(CONFIGS, "mpc", mpc)) as fh:
                settings = json.load(fh)
            if iterations is not None:
                settings["architecture"] = "distributed"
                settings["coordination"] = {"max_iterations": iterations, "tolerance": 1e-12}
                # A local QP's first solve, from its unconstrained start, takes far more
                # Goldfarb-Idnani iterations than the centralised QP's warm ones (1720 for
                # Eastern at s7's first instant, against the KSA configs' cap of 1000): the
                # cap of configs/mpc/generic.json.
                settings["qp"] = dict(settings.get("qp", {}), max_iterations=LOCAL_QP_CAP)
            mpc_file = os.path.join(a.out, tag + ".mpc.json")
            atomic.write_text(mpc_file, json.dumps(settings, indent=1))
            ctl = os.path.join(a.out, tag + ".controller.json")
            run([a.ffr, "design-controller", "--reduced", a.reduced, "--primary", a.primary,
                 "--mpc", mpc_file, "-q", "--no-reference-solve", "-o", ctl])
            with open(os.path.join(CONFIGS, "scenarios", scen + ".json")) as fh:
                sc = json.load(fh)
            sc["grid"] = os.path.abspath(a.grid)
            sc["control"]["primary"] = os.path.abspath(a.primary)
            sc["control"]["controller"] = os.path.abspath(ctl)
            sc_file = os.path.join(a.out, tag + ".scenario.json")
            atomic.write_text(sc_file, json.dumps(sc, indent=1))
            out = os.path.join(a.out, tag)
            run([a.ffr, "simulate", sc_file, "-q", "-o", out])
            with open(os.path.join(out, "metrics.json")) as fh:
                m = json.load(fh)
            viol = [k.replace("_", " ") for k, v in m["violations"].items() if v]
            for r in m["regions"]:
                if r["name"] not in regions:
                    continue
                rows.append([scen, label, r["name"], f"{r['min_deviation_hz']:.4f}",
                             f"{r['max_rocof_window_hz_per_s']:.4f}",
                             "NA" if r["settling_time_s"] is None else f"{r['settling_time_s']:.2f}",
                             f"{m['control_effort']['abs']:.4f}", ", ".join(viol) or "none",
                             str(m["failed_qp_solves"]),
                             f"{m['qp_iterations_max']} / {m['qp_iteration_cap']}",
                             "-" if iterations is None else
                             f"{m['coordination_iterations_mean']:.1f} / {m['coordination_iterations_max']}"])
    lines = ["### Distributed MPC against the centralised one (KSA, Table IV's metrics)", "",
             "Same prediction model, weights and limits; per-area observers in the distributed runs, "
             "the centralised Kalman-Bucy filter in the centralised ones.", "",
             "| scenario | controller | region | min Δf [Hz] | RoCoF 0.5 s [Hz/s] | settling [s] | "
             "effort 0-30 s | violations | failed QPs | most QP iterations / cap | "
             "coordination iterations (mean / max) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    atomic.write_text(os.path.join(a.out, "distributed.md"), "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
