#!/usr/bin/env python3
"""Scaling study: the whole pipeline and one 60 s closed-loop run on synthetic grids of N regions
(ffr make-grid, ring topology), with the wall time and peak memory of every stage.

Usage: scaling.py --ffr FFR --out DIR [--regions 4,8,16,32,64,100] [--topology ring]

The primary design is UFLS-constrained (configs/primary/scaling.json): each region's isolated
nadir for its own dimensioning incident stays above UFLS + 0.01 Hz. The closed-loop run's event
is R1's dimensioning incident.

Writes DIR/scaling.md (table), DIR/scaling.csv and DIR/scaling.png (log-log wall time per stage
against N). design-controller runs without the Ipopt reference solve (--no-reference-solve), so that
its time is the design. A stage that ffr refuses (the dense MPC QP too large) is reported with
its message;
the closed-loop run then uses primary control only.
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import time

import matplotlib

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "plot"))
import atomic  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIGS = os.path.join(HERE, "..", "configs")


def run_measured(cmd):
    """Runs cmd under /usr/bin/time; returns (wall s, peak RSS MiB, exit code, stderr)."""
    p = subprocess.run(["/usr/bin/time", "-f", "FFR-TIME %e %M"] + cmd, stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, text=True)
    lines = p.stderr.strip().splitlines()
    timing = [ln for ln in lines if ln.startswith("FFR-TIME ")]
    wall, kib = (float(x) for x in timing[-1].split()[1:3]) if timing else (float("nan"), 0.0)
    err = "\n".join(ln for ln in lines if not ln.startswith("FFR-TIME ") and
                    not ln.startswith("Command exited"))
    return wall, kib / 1024.0, p.returncode, err


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ffr", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--regions", default="4,8,16,32,64,100")
    ap.add_argument("--topology", default="ring")
    args = ap.parse_args()
    ffr = os.path.abspath(args.ffr)
    os.makedirs(args.out, exist_ok=True)
    rows = []
    for n in [int(x) for x in args.regions.split(",")]:
        d = os.path.join(args.out, f"n{n}")
        os.makedirs(d, exist_ok=True)
        f = lambda name: os.path.join(d, name)  # noqa: E731
        row = {"N": n}
        wall, mem, rc, err = run_measured([ffr, "make-grid", "--regions", str(n), "--topology",
                                           args.topology, "--seed", "1", "-q", "-o",
                                           f("grid.json")])
        row["make-grid_s"], row["make-grid_mib"] = wall, mem
        row["make-grid_note"] = "" if rc == 0 else err.splitlines()[0][:300] if err else f"exit {rc}"
        if rc != 0:
            print(f"N = {n}: make-grid failed: {row['make-grid_note']}", file=sys.stderr)
            continue
        with open(f("grid.json")) as fh:
            grid = json.load(fh)
        incidents = [r["dimensioning_incident_pu"] for r in grid["regions"]]
        row["smallest_incident_pu"] = min(incidents)
        settings = os.path.join(CONFIGS, "primary", "scaling.json")
        stages = [
            ("build-model", [ffr, "build-model", f("grid.json"), "-o", f("model.json")]),
            ("reduce-model", [ffr, "reduce-model", f("grid.json"), "-q", "-o", f("reduced.json")]),
            ("design-primary", [ffr, "design-primary", f("grid.json"), "-q", "--settings",
                                settings, "-o", f("primary.json")]),
            ("design-controller", [ffr, "design-controller", "--reduced", f("reduced.json"),
                                   "--primary", f("primary.json"), "--mpc",
                                   os.path.join(CONFIGS, "mpc", "generic.json"), "-q",
                                   "--no-reference-solve", "-o",
                                   f("controller.json")]),
        ]
        for name, cmd in stages:
            wall, mem, rc, err = run_measured(cmd)
            row[name + "_s"], row[name + "_mib"] = wall, mem
            row[name + "_note"] = "" if rc == 0 else err.splitlines()[0][:300] if err else f"exit {rc}"
            if rc != 0 and name != "design-controller":
                print(f"N = {n}: {name} failed: {row[name + '_note']}", file=sys.stderr)
                break
        with open(f("model.json")) as fh:
            model = json.load(fh)
        row["states"] = len(model.get("state_names", []))
        with open(f("reduced.json")) as fh:
            row["reduced_states"] = len(json.load(fh)["A"])
        has_mpc = row.get("design-controller_note", "x") == ""
        # QP size, as condensed_size() counts it (N regions, L tie-lines, Ω = 30, n_r = 3).
        L = n if args.topology == "ring" and n > 2 else n - 1
        row["qp_variables"] = n * 30 + 3 * n + L
        row["qp_rows"] = 2 * 30 * n + 2 * 28 * n + 2 * 30 * L + 4 * 30 * n + 3 * n + L
        scen = {"schema": "ffr.scenario/1", "name": f"scaling-{n}", "grid": "grid.json",
                "duration_s": 60.0,
                "events": [{"region": "R1", "time_s": 0.0, "magnitude_pu": -incidents[0]}],
                "control": {"primary": "primary.json",
                            "secondary": "mpc" if has_mpc else "none",
                            "first_instant_s": 1.0}}
        if has_mpc:
            scen["control"]["controller"] = "controller.json"
        atomic.write_text(f("scenario.json"), json.dumps(scen, indent=1))
        wall, mem, rc, err = run_measured([ffr, "simulate", f("scenario.json"), "-q", "-o", f("run")])
        row["simulate_s"], row["simulate_mib"] = wall, mem
        row["simulate_note"] = ("" if has_mpc else "primary only") if rc == 0 else err[:300]
        rows.append(row)
        print(f"N = {n}: done", file=sys.stderr)

    stages = ["make-grid", "build-model", "reduce-model", "design-primary", "design-controller",
              "simulate"]
    with atomic.open_atomic(os.path.join(args.out, "scaling.csv"), newline="") as fh:
        w = csv.writer(fh)
        keys = ["N", "states", "reduced_states", "qp_variables", "qp_rows"] + \
            [f"{s}_{k}" for s in stages for k in ("s", "mib", "note")]
        w.writerow(keys)
        for r in rows:
            w.writerow([r.get(k, "") for k in keys])
    lines = ["### Scaling: synthetic ring grids, whole pipeline and one 60 s closed-loop run", "",
             "Wall time [s] and peak memory [MiB] of each stage (one process per stage).", "",
             "| N | states | reduced | QP vars x rows | " + " | ".join(stages) + " |",
             "|---|---|---|---|" + "---|" * len(stages)]
    notes = []
    for r in rows:
        cells = []
        for s in stages:
            if f"{s}_s" not in r:
                cells.append("-")
                continue
            cell = f"{r[s + '_s']:.2f} s, {r[s + '_mib']:.0f} MiB"
            if r.get(s + "_note"):
                cell += f" ({len(notes) + 1})"
                notes.append(f"({len(notes) + 1}) N = {r['N']}, {s}: {r[s + '_note']}")
            cells.append(cell)
        lines.append(f"| {r['N']} | {r.get('states', '')} | {r.get('reduced_states', '')} | "
                     f"{r['qp_variables']} x {r['qp_rows']} | " + " | ".join(cells) + " |")
    lines += [""] + notes
    text = "\n".join(lines) + "\n"
    atomic.write_text(os.path.join(args.out, "scaling.md"), text)
    print(text, end="")
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    for s in stages:
        pts = [(r["N"], r[s + "_s"]) for r in rows if f"{s}_s" in r]
        if pts:
            ax.loglog(*zip(*pts), "o-", label=s)
    ax.set_xlabel("regions N")
    ax.set_ylabel("wall time [s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Scaling of the ffr pipeline (synthetic ring grids)")
    fig.tight_layout()
    atomic.save_png(fig, os.path.join(args.out, "scaling.png"))


if __name__ == "__main__":
    main()
