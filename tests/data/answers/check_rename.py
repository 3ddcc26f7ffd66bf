#!/usr/bin/env python3
"""check_rename.py OLD_DIR NEW_DIR [RUNS_DIR]: the regenerated answer files differ from the old
ones only by nadir_hz/nadir_time_s -> min/max_deviation_*: every other value equal (exact), the old
signed nadir equal to the new extreme of larger magnitude (and its time). With RUNS_DIR, the new
min/max also equal the min/max of the run's timeseries.csv df column (to its 10 digits)."""
import csv, json, os, re, sys

old_dir, new_dir = sys.argv[1], sys.argv[2]
runs_dir = sys.argv[3] if len(sys.argv) > 3 else None
RENAMED_OLD = {"nadir_hz", "nadir_time_s"}
RENAMED_NEW = {"min_deviation_hz", "min_deviation_time_s", "max_deviation_hz", "max_deviation_time_s"}
bad = 0
for name in sorted(os.listdir(old_dir)):
    if not name.endswith(".metrics.json"):
        continue
    o = json.load(open(os.path.join(old_dir, name)))
    n = json.load(open(os.path.join(new_dir, name)))
    def strip(d):
        d = json.loads(json.dumps(d))
        # Provenance the comparison ignores (tolerances.json): the fixture's paths and artifacts.
        d.pop("artifacts", None)
        d["grid"].pop("file"); d["scenario"].pop("file")
        for r in d["regions"]:
            for k in RENAMED_OLD | RENAMED_NEW:
                r.pop(k, None)
        return d
    if strip(o) != strip(n):
        print(f"{name}: values other than the renamed fields differ"); bad += 1
        continue
    if o.get("artifacts", {}) != n.get("artifacts", {}):
        print(f"{name}: (artifacts provenance block differs: ignored, as by the comparison)")
    ts = None
    if runs_dir:
        run = name[: -len(".metrics.json")]
        with open(os.path.join(runs_dir, run, "timeseries.csv"), newline="") as f:
            ts = list(csv.DictReader(f))
    for ro, rn in zip(o["regions"], n["regions"]):
        assert set(ro) - set(rn) == RENAMED_OLD and set(rn) - set(ro) == RENAMED_NEW, name
        lo, hi = rn["min_deviation_hz"], rn["max_deviation_hz"]
        pick = ("min", lo, rn["min_deviation_time_s"]) if abs(lo) >= abs(hi) else ("max", hi, rn["max_deviation_time_s"])
        ok = ro["nadir_hz"] == pick[1] and ro["nadir_time_s"] == pick[2]
        line = (f"{name:40s} {rn['name']:8s} old nadir {ro['nadir_hz']:+.6f} at {ro['nadir_time_s']:6.2f} s"
                f" | new min {lo:+.6f} at {rn['min_deviation_time_s']:6.2f} s, max {hi:+.6f} at "
                f"{rn['max_deviation_time_s']:6.2f} s | nadir == {pick[0]}: {ok}")
        if ts is not None:
            col = [float(x[re.sub(r"[^A-Za-z0-9_]", "_", f"df_{rn['name']}_hz")]) for x in ts]
            tol = 1e-9 * max(abs(lo), abs(hi), 1e-12)
            tsok = abs(min(col) - lo) <= tol and abs(max(col) - hi) <= tol
            line += f" | timeseries min/max agree: {tsok}"
            ok = ok and tsok
        print(line)
        bad += not ok
print("OK" if bad == 0 else f"{bad} problems")
sys.exit(1 if bad else 0)
