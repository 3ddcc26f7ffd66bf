#!/usr/bin/env python3
"""Scaling study: the whole pipeline and one 60 s closed-loop run on synthetic grids of N regions
(ffr make-grid, ring and mesh topologies), with the wall time and peak memory of every stage.

Usage: scaling.py --ffr FFR --out DIR [--regions 4,8,16,25,50,100,200,400] [--topology ring,mesh]
                  [--mpc FILE] [--mpc-max-regions N] [--stages STAGE,...] [--max-states S]

docs/scaling.md is the users' guide (the columns, the targets). In short:
- make-grid (seed 1), build-model, design-primary (configs/primary/scaling.json: the paper's
  problem, 4 starts, each region's isolated nadir for its own dimensioning incident above
  UFLS + 0.01 Hz), reduce-model, design-controller (--mpc, default
  configs/mpc/generic.json plus "architecture": "distributed"; without the Ipopt reference
  solve) and simulate: 60 s
  after the dimensioning incident of the region with the largest rating S_T, MPC from 1 s.
- --mpc-max-regions N runs design-controller and simulate only for grids of at most N regions
  (the centralised MPC, configs/mpc/generic.json, is meant for N <= 32); --stages runs only the
  stages named (a stage needs the files of the ones before it).
- A stage ffr refuses is reported with its message; if design-controller is refused the run
  uses primary control only and its row is "partial".
Writes DIR/scaling.md (table and the targets' verdicts), DIR/scaling.csv, DIR/scaling.png
(log-log wall time per stage against N) and DIR/scaling-per-region.png; each grid's files in
DIR/TOPOLOGY/nN/.
"""
import argparse
import csv
import json
import os
import re
import subprocess
import sys

import matplotlib

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "plot"))
sys.path.insert(0, HERE)
import atomic  # noqa: E402
import scaling_table as st  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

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


def top_level_int(path, key):
    """An integer top-level key of a large JSON artifact, read without parsing the whole file
    (model.json is 110 MB at N = 400): the first `"key": digits` in the text."""
    with open(path) as fh:
        m = re.search(r'"%s"\s*:\s*(\d+)' % re.escape(key), fh.read())
    return int(m.group(1)) if m else None


def count_list(path, key):
    """len() of the list at `key` (the first such key in the text): counts its strings."""
    with open(path) as fh:
        text = fh.read()
    m = re.search(r'"%s"\s*:\s*\[' % re.escape(key), text)
    if not m:
        return None
    end = text.index("]", m.end())
    return len(re.findall(r'"(?:[^"\\]|\\.)*"', text[m.end():end]))


def run_grid(args, ffr, topo, n, mpc_settings):
    d = os.path.join(args.out, topo, f"n{n}")
    os.makedirs(d, exist_ok=True)
    f = lambda name: os.path.join(d, name)  # noqa: E731
    row = {"topology": topo, "N": n, "scada_period_s": st.scada_period_s(mpc_settings)}
    limit = ["--max-states", str(args.max_states)] if args.max_states else []
    with_mpc = args.mpc_max_regions is None or n <= args.mpc_max_regions
    cmds = {
        "make-grid": [ffr, "make-grid", "--regions", str(n), "--topology", topo, "--seed", "1",
                      "-q", "-o", f("grid.json")] + limit,
        "build-model": [ffr, "build-model", f("grid.json"), "-q", "-o", f("model.json")] + limit,
        "design-primary": [ffr, "design-primary", f("grid.json"), "-q", "--settings",
                           os.path.join(CONFIGS, "primary", "scaling.json"), "-o",
                           f("primary.json")],
        "reduce-model": [ffr, "reduce-model", f("grid.json"), "-q", "-o", f("reduced.json")],
        "design-controller": [ffr, "design-controller", "--reduced", f("reduced.json"),
                              "--primary", f("primary.json"), "--mpc", args.mpc, "-q",
                              "--no-reference-solve", "-o", f("controller.json")],
        "simulate": [ffr, "simulate", f("scenario.json"), "-q", "-o", f("run")],
    }
    for name in st.STAGES:
        if name not in args.stages or (name in ("design-controller", "simulate") and not with_mpc):
            continue
        if name == "simulate":
            with open(f("grid.json")) as fh:
                grid = json.load(fh)
            k = st.largest_region(grid)
            region = grid["regions"][k]
            row["event_region"] = region["name"]
            has_mpc = row.get("design-controller_note", "x") == ""
            row["secondary"] = "mpc" if has_mpc else "none"
            scen = {"schema": "ffr.scenario/1", "name": f"scaling-{topo}-{n}",
                    "grid": "grid.json", "duration_s": 60.0,
                    "events": [{"region": region["name"], "time_s": 0.0,
                                "magnitude_pu": -region["dimensioning_incident_pu"]}],
                    "control": {"primary": "primary.json",
                                "secondary": "mpc" if has_mpc else "none",
                                "first_instant_s": 1.0}}
            if has_mpc:
                scen["control"]["controller"] = "controller.json"
            atomic.write_text(f("scenario.json"), json.dumps(scen, indent=1))
        wall, mem, rc, err = run_measured(cmds[name])
        row[name + "_s"], row[name + "_mib"] = wall, mem
        note = "" if rc == 0 else (err.splitlines()[0][:300] if err else f"exit {rc}")
        if name == "simulate" and rc == 0 and row["secondary"] != "mpc":
            note = "primary only (no controller)"
        row[name + "_note"] = note
        if rc != 0 and name != "design-controller":
            print(f"{topo} N = {n}: {name} failed: {note}", file=sys.stderr)
            break
        if name == "build-model" and rc == 0:
            row["states"] = count_list(f("model.json"), "state_names")
        if name == "reduce-model" and rc == 0:
            row["reduced_states"] = top_level_int(f("reduced.json"), "num_states")
        if name == "simulate" and rc == 0:
            with open(f("run/metrics.json")) as fh:
                row["metrics"] = json.load(fh)
    row["artifact_bytes"] = {a: os.path.getsize(f(a)) for a in st.ARTIFACTS if os.path.exists(f(a))}
    print(f"{topo} N = {n}: done", file=sys.stderr)
    return row


def save_png(fig, path):
    with atomic.open_atomic(path, "wb") as fh:
        fig.savefig(fh, format="png")


def plot(rows, out):
    topos = sorted({r["topology"] for r in rows})
    styles = {t: s for t, s in zip(topos, ["-", "--", ":", "-."])}
    fig, ax = plt.subplots(figsize=(8, 5), dpi=120)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, s in enumerate(st.STAGES):
        for t in topos:
            pts = [(r["N"], r[s + "_s"]) for r in rows if r["topology"] == t and f"{s}_s" in r]
            if pts:
                ax.loglog(*zip(*pts), "o" + styles[t], color=colours[k % len(colours)],
                          lw=1.2, ms=3, label=f"{s} ({t})")
    for t in topos:  # the pipeline: complete rows, and the partial ones apart (not joined)
        for whole, mark, label in ((True, "o", "pipeline"), (False, "x", "stages run, partial")):
            pts = [(r["N"], st.pipeline_wall_s(r)) for r in rows if r["topology"] == t and
                   st.pipeline_wall_s(r) and st.complete(r) == whole]
            if pts:
                ax.loglog(*zip(*pts), mark + styles[t], color="black", lw=2.0 if whole else 0.8,
                          ms=4, label=f"{label} ({t})")
    ax.set_xlabel("regions N")
    ax.set_ylabel("wall time [s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    ax.set_title("Scaling of the ffr pipeline (synthetic grids; one process per stage)")
    fig.tight_layout()
    save_png(fig, os.path.join(out, "scaling.png"))
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, t in enumerate(topos):
        for whole in (True, False):
            pts = [(r["N"], 1e3 * st.pipeline_wall_s(r) / r["N"]) for r in rows
                   if r["topology"] == t and st.pipeline_wall_s(r) and st.complete(r) == whole]
            if pts:
                ax.semilogx(*zip(*pts), "o" + styles[t], color=colours[k % len(colours)],
                            mfc=None if whole else "none", lw=1.5 if whole else 0.8,
                            label=f"{t}, whole pipeline" if whole else
                            f"{t}, stages run (partial)")
    ax.axvline(st.FLAT_FROM_N, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("regions N")
    ax.set_ylabel("pipeline wall time per region [ms]")
    ax.set_ylim(bottom=0)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Per-region cost (flat: max/min < {st.FLAT_MAX_RATIO:g} from N = "
                 f"{st.FLAT_FROM_N})")
    fig.tight_layout()
    save_png(fig, os.path.join(out, "scaling-per-region.png"))
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ffr", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--regions", default="4,8,16,25,50,100,200,400")
    ap.add_argument("--topology", default="ring,mesh", help="comma-separated make-grid topologies")
    ap.add_argument("--mpc", default=None,
                    help="MPC settings (ffr.mpc/1) for design-controller, used as they are "
                    "(default: configs/mpc/generic.json with \"architecture\": \"distributed\", "
                    "written to DIR/mpc-distributed.json)")
    ap.add_argument("--mpc-max-regions", type=int, default=None,
                    help="run design-controller and simulate only for N <= this")
    ap.add_argument("--stages", default=",".join(st.STAGES),
                    help="comma-separated stages to run (default all)")
    ap.add_argument("--max-states", type=int, default=None,
                    help="make-grid's and build-model's --max-states (default theirs, 5000)")
    args = ap.parse_args()
    mpc_label = args.mpc or "configs/mpc/generic.json + architecture distributed"
    args.stages = args.stages.split(",")
    bad = [s for s in args.stages if s not in st.STAGES]
    if bad:
        print(f"error: --stages: got {bad[0]!r}; expected some of {','.join(st.STAGES)}",
              file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    if args.mpc is None:  # the distributed MPC: generic.json plus the architecture key
        with open(os.path.join(CONFIGS, "mpc", "generic.json")) as fh:
            mpc_settings = json.load(fh)
        mpc_settings["note"] = ("configs/mpc/generic.json with \"architecture\": \"distributed\" "
                                "(results/scaling.py's default)")
        mpc_settings["architecture"] = "distributed"
        args.mpc = os.path.join(args.out, "mpc-distributed.json")
        atomic.write_text(args.mpc, json.dumps(mpc_settings, indent=2, ensure_ascii=False) + "\n")
    else:
        try:
            with open(args.mpc) as fh:
                mpc_settings = json.load(fh)
        except (OSError, ValueError) as e:
            print(f"error: --mpc {args.mpc}: {e}", file=sys.stderr)
            return 2
        args.mpc = os.path.abspath(args.mpc)
    ffr = os.path.abspath(args.ffr)
    rows = []
    for topo in args.topology.split(","):
        for n in [int(x) for x in args.regions.split(",")]:
            rows.append(run_grid(args, ffr, topo, n, mpc_settings))

    keys = ["topology", "N", "states", "reduced_states", "event_region", "secondary"] + \
        [f"{s}_{k}" for s in st.STAGES for k in ("s", "mib", "note")] + \
        ["pipeline_s", "peak_mib", "per_region_ms", "complete"] + st.METRIC_KEYS + \
        ["scada_period_s", "budget_ratio"]
    with atomic.open_atomic(os.path.join(args.out, "scaling.csv"), newline="") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for r in rows:
            wall = st.pipeline_wall_s(r)
            extra = {"pipeline_s": wall, "peak_mib": st.peak_mib(r),
                     "per_region_ms": None if wall is None else 1e3 * wall / r["N"],
                     "complete": st.complete(r), "budget_ratio": st.budget_ratio(r)}
            extra.update({k: st.metric(r.get("metrics"), k) for k in st.METRIC_KEYS})
            w.writerow(["" if (v := {**r, **extra}.get(k)) is None else v for k in keys])
    title = (f"Scaling: synthetic {', '.join(args.topology.split(','))} grids, whole pipeline "
             f"and one 60 s closed-loop run (MPC settings: {mpc_label})")
    text = st.format_table(rows, title)
    atomic.write_text(os.path.join(args.out, "scaling.md"), text)
    print(text, end="")
    plot(rows, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
