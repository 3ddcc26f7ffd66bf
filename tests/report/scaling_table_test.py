#!/usr/bin/env python3
"""scaling_table_test.py SOURCE_DIR: results/scaling_table.py (the scaling study's table logic)
on a hand-made fixture whose every expected number is worked out here by hand:
- the event region: the largest rating S_T = units' capacities + IBR capacity;
- metrics read at the top level or one object down, absent keys shown as "-";
- pipeline wall = sum of the stages' walls, peak = the largest stage peak, per region = wall / N;
- the budget ratio = area_solve_time_max_s / (applied_steps x dt_s);
- the targets: N = 100 wall < 10 s, peak < 1024 MiB, N = 400 wall < 60 s, per-region cost
  max/min < 1.5 over complete rows with N >= 25; partial rows count as not measured;
and that each verdict flips when its number crosses its limit.
"""
import copy
import os
import sys

sys.path.insert(0, os.path.join(sys.argv[1], "results"))
import scaling_table as st  # noqa: E402

TOL = 1e-12  # the fixture's sums and ratios of short decimals: exact to a few ulps
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def close(a, b, what):
    check(a is not None and abs(a - b) <= TOL * max(1.0, abs(b)), f"{what}: got {a}, expected {b}")


def row(topo, n, walls, mibs=None, metrics=None, secondary="mpc"):
    """A row with the six stages' walls (s) and peaks (MiB, default 100 each)."""
    r = {"topology": topo, "N": n, "secondary": secondary, "scada_period_s": 0.2 * 20,
         "metrics": metrics}
    for k, s in enumerate(st.STAGES):
        r[s + "_s"] = walls[k]
        r[s + "_mib"] = (mibs or [100.0] * 6)[k]
        r[s + "_note"] = ""
    return r


# The event region: ratings 3 + 1 = 4, 2 + 2.5 = 4.5, 4.5 (equal: the first wins), 0.5.
grid = {"regions": [
    {"name": "A", "units": [{"capacity_gw": 1.0}, {"capacity_gw": 2.0}], "ibr_capacity_gw": 1.0},
    {"name": "B", "units": [{"capacity_gw": 2.0}], "ibr_capacity_gw": 2.5},
    {"name": "C", "units": [{"capacity_gw": 4.5}], "ibr_capacity_gw": 0.0},
    {"name": "D", "units": [], "ibr_capacity_gw": 0.5}]}
check(st.largest_region(grid) == 1, "largest region: B (4.5 GW, before C's equal 4.5 GW)")
close(st.region_rating_gw(grid["regions"][0]), 4.0, "rating of A")

# Metrics: top level, one level down, absent.
m = {"failed_qp_solves": 2, "mpc": {"area_solve_time_max_s": 0.5, "qp_iterations_max": 17}}
check(st.metric(m, "failed_qp_solves") == 2, "metric at the top level")
check(st.metric(m, "qp_iterations_max") == 17, "metric one object down")
check(st.metric(m, "coordination_iterations_max") is None, "absent metric is None")
check(st.metric(None, "failed_qp_solves") is None, "no metrics.json")
check(st.scada_period_s({"dt_s": 0.2, "applied_steps": 20}) == 0.2 * 20, "SCADA period h dt")
check(st.scada_period_s({"dt_s": 0.2}) is None, "SCADA period without applied_steps")

# Rows: ring N = 25, 50, 100, 400 complete. Walls chosen so the sums are easy:
#  N = 25: 0.1 + 0.1 + 0.5 + 0.1 + 0.2 + 1.0 = 2.0 s -> 80 ms per region
#  N = 50: 4.0 s (x2) -> 80 ms;  N = 100: 9.0 s -> 90 ms;  N = 400: 44.0 s -> 110 ms
# max/min = 110 / 80 = 1.375 < 1.5: flat.
base = [0.1, 0.1, 0.5, 0.1, 0.2, 1.0]
rows = [row("ring", 25, base, metrics=m),
        row("ring", 50, [2 * x for x in base]),
        row("ring", 100, [4.5 * x for x in base], mibs=[10, 20, 900, 30, 1000, 800]),
        row("ring", 400, [22 * x for x in base]),
        # mesh N = 100 lacks the MPC (primary only): partial, not measured.
        row("mesh", 100, [4 * x for x in base], secondary="none"),
        row("mesh", 16, base)]
close(st.pipeline_wall_s(rows[0]), 2.0, "pipeline wall N = 25")
close(st.pipeline_wall_s(rows[2]), 9.0, "pipeline wall N = 100")
close(st.peak_mib(rows[2]), 1000.0, "peak N = 100: the largest stage")
close(st.budget_ratio(rows[0]), 0.5 / 4.0, "budget ratio 0.5 s / 4 s")
check(st.budget_ratio(rows[1]) is None, "budget ratio without metrics")
f = st.flatness(rows, "ring")
close(f[0], 110.0 / 80.0, "flatness max/min")
check(f[2] == 400 and f[1] in (25, 50), "flatness: min at N = 25 or 50, max at 400")
check(st.complete(rows[0]) and not st.complete(rows[4]), "complete: MPC in the loop")

v = {t: (verdict, d) for t, verdict, d in st.verdicts(rows)}
check(v["ring: N = 100 pipeline wall < 10 s"][0] == "met", "N = 100 wall 9 s: met")
check(v["ring: N = 100 peak memory < 1024 MiB"][0] == "met", "N = 100 peak 1000 MiB: met")
check(v["ring: N = 400 pipeline wall < 60 s"][0] == "met", "N = 400 wall 44 s: met")
flat_key = "ring: per-region cost flat from N = 25 (max/min of wall/N < 1.5)"
check(v[flat_key][0] == "met" and "1.38" in v[flat_key][1], "flat 1.375: met, printed 1.38")
check(v["mesh: N = 100 pipeline wall < 10 s"][0] == "not measured", "partial row: not measured")
check(v["mesh: N = 400 pipeline wall < 60 s"][0] == "not measured", "N not run: not measured")

# Each verdict flips across its limit.
worse = copy.deepcopy(rows)
worse[2]["simulate_s"] += 1.5   # N = 100: 10.5 s
worse[2]["design-controller_mib"] = 1025.0
worse[3]["simulate_s"] += 16.5  # N = 400: 60.5 s -> 151.25 ms per region; / 80 = 1.89
v = {t: verdict for t, verdict, _ in st.verdicts(worse)}
check(v["ring: N = 100 pipeline wall < 10 s"] == "NOT met", "N = 100 wall 10.5 s: not met")
check(v["ring: N = 100 peak memory < 1024 MiB"] == "NOT met", "peak 1025 MiB: not met")
check(v["ring: N = 400 pipeline wall < 60 s"] == "NOT met", "N = 400 wall 60.5 s: not met")
check(v[flat_key] == "NOT met", "flat 1.89: not met")
# A failed stage makes a row partial.
failed = copy.deepcopy(rows)
failed[2]["design-controller_note"] = "error: refused"
check(dict((t, x) for t, x, _ in st.verdicts(failed))["ring: N = 100 pipeline wall < 10 s"] ==
      "not measured", "failed stage: not measured")

# Artifact sizes: per region flat or not (the same max/min rule), "-" without every file.
sized = copy.deepcopy(rows)
for r, per_region_kb in zip(sized[:4], (100.0, 110.0, 120.0, 140.0)):  # max/min 1.4: flat
    total = per_region_kb * 1e3 * r["N"]
    r["artifact_bytes"] = {"model.json": total / 2, "reduced.json": total / 4,
                           "primary.json": total / 8, "controller.json": total / 8}
close(st.artifact_kb_per_region(sized[2]), 120.0, "artifacts per region N = 100")
check(st.artifact_kb_per_region(sized[4]) is None, "no artifact sizes: None")
art_key = "ring: artifacts' size per region flat from N = 25 (max/min < 1.5)"
v = {t: (verdict, d) for t, verdict, d in st.verdicts(sized)}
check(v[art_key][0] == "met" and "1.40" in v[art_key][1], "artifacts 1.4: met")
sized[3]["artifact_bytes"]["controller.json"] += 30e3 * 400  # 170 kB per region: 1.7
check(dict((t, x) for t, x, _ in st.verdicts(sized))[art_key] == "NOT met", "artifacts 1.7: not met")
check(dict((t, x) for t, x, _ in st.verdicts(rows))[art_key] == "not measured",
      "artifacts without sizes: not measured")
line100 = next(ln for ln in st.format_table(sized, "t").splitlines() if ln.startswith("| ring | 100 |"))
hdr_s = [c.strip() for c in next(ln for ln in st.format_table(sized, "t").splitlines()
                                 if ln.startswith("| topology")).strip("|").split("|")]
col_s = dict(zip(hdr_s, [c.strip() for c in line100.strip("|").split("|")]))
check(col_s["controller [MB]"] == "1.50" and col_s["artifacts [kB/region]"] == "120.0",
      "artifact columns printed")

# The table: "-" for absent metrics, the budget ratio printed, "(partial)" marked.
text = st.format_table(rows, "t")
line25 = next(ln for ln in text.splitlines() if ln.startswith("| ring | 25 |"))
cells = [c.strip() for c in line25.strip("|").split("|")]
hdr = [c.strip() for c in next(ln for ln in text.splitlines()
                               if ln.startswith("| topology")).strip("|").split("|")]
col = dict(zip(hdr, cells))
check(col["pipeline [s]"] == "2.00" and col["per region [ms]"] == "80.0", "N = 25 totals printed")
check(col["failed_qp_solves"] == "2" and col["coordination_iterations_max"] == "-",
      "metrics printed, absent as -")
check(col["architecture"] == "-", "a run without the architecture key shows -")
check(col["area_solve_time_max_s"] == "0.5" and col["budget"] == "0.125", "budget printed")
check("(partial)" in next(ln for ln in text.splitlines() if ln.startswith("| mesh | 100 |")),
      "partial row marked")

if failures:
    print(f"{len(failures)} check(s) failed")
    sys.exit(1)
print("scaling_table: all checks passed")
