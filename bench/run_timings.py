#!/usr/bin/env python3
"""run_timings.py FFR SCENARIO [--controller CTL] [--npy] [--repeat N] [--report FILE]: where the
time of one `ffr simulate` (or, when FFR is ffr-run, one `ffr-run`; --npy: `--timeseries npy`) goes, over N runs (default 20) after one warm-up: the whole process's wall time
(start to exit, measured here) and the stages `--timings` prints (load, run, metrics, format,
write, sync; docs/outputs.md "Where the time goes"), each as min / median / max in ms. The runs
write into a scratch folder that is removed at the end."""
import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

STAGES = ["load", "run", "metrics", "format", "write", "sync"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("ffr")
    ap.add_argument("scenario")
    ap.add_argument("--controller", default=None)
    ap.add_argument("--npy", action="store_true")
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--report", default=None)
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix="ffr-bench-run-")
    sub = [] if os.path.basename(a.ffr) == "ffr-run" else ["simulate"]
    extra = (["--controller", a.controller] if a.controller else []) + \
        (["--timeseries", "npy"] if a.npy else [])
    cmd = [a.ffr] + sub + [a.scenario, "-q", "--timings"] + extra + ["-o", os.path.join(work, "run")]
    rows = {s: [] for s in STAGES + ["in simulate", "whole process"]}
    try:
        for i in range(a.repeat + 1):
            t0 = time.perf_counter()
            p = subprocess.run(cmd, capture_output=True, text=True)
            wall = 1e3 * (time.perf_counter() - t0)
            if p.returncode != 0:
                sys.exit(f"run_timings.py: {' '.join(cmd)} failed: {p.stderr.strip()}")
            line = [l for l in p.stderr.splitlines() if l.startswith("timings:")]
            if not line:
                sys.exit("run_timings.py: no timings line on stderr")
            if i == 0:
                continue  # the warm-up: files into the page cache
            for s in STAGES + ["in simulate"]:
                m = re.search(re.escape(s) + r" ([0-9.]+) ms", line[0])
                rows[s].append(float(m.group(1)))
            rows["whole process"].append(wall)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    out = [f"# ffr simulate {os.path.basename(a.scenario)}: where the time goes",
           "", f"`{' '.join(cmd[:-2])}`, "
           f"{a.repeat} runs after one warm-up; ms.", "",
           "| stage | min | median | max |", "|---|---:|---:|---:|"]
    for s, v in rows.items():
        out.append(f"| {s} | {min(v):.2f} | {statistics.median(v):.2f} | {max(v):.2f} |")
    text = "\n".join(out) + "\n"
    sys.stdout.write(text)
    if a.report:
        with open(a.report, "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
