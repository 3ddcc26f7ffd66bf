#!/usr/bin/python3
"""recompute.py ASSESSMENT_JSON CONTINGENCY VARIANT RUN_DIR CONTROLLER_JSON

The oracle of tests/cli/assess_test.sh: re-checks one run of an `ffr assess` report from the
same run made by `ffr simulate` (RUN_DIR/timeseries.csv, the scenario document the report
records), computed here from the samples alone, independently of lib/assess:

  min/max deviation    the extreme samples of df_REGION_hz and the first time each is attained;
  rocof                max |df(t_k) - df(t_k - w)| / w over the window ends t_k >= t_0 + w,
                       df(t_k - w) interpolated linearly (docs/outputs.md section 4);
  recovery             from the last incident t_inc, the first instant after which |df| <= band
                       to the end (interpolated crossing after the last sample outside), minus t_inc;
  ufls, over_frequency, rocof, recovery margins: the signed margins of docs/assess.md section 4;
  headroom             min over samples of min(mu + P*, 1 - P* - mu) + 10 x the QP feasibility
                       tolerance (controller.json), per region;
  operating limits     metrics.json's violations (the run summary) against the headroom, slew,
                       scheduled-power and tie-line checks, and the failed QP solves.

Tolerances (named): the CSV holds 10 significant digits, so a deviation agrees to 1e-9 Hz
(DEV_TOL), a RoCoF (a difference over w >= 0.1 s) to 1e-8 Hz/s (ROCOF_TOL), a recovery time (a
crossing interpolated on a slope of at least ~1e-4 Hz/s) to 1e-5 s (TIME_TOL), the headroom to
1e-9 pu (MU_TOL). Every pass/fail flag must match its margin's sign. Exit 0 if all agree, 1 with
one line per difference.
"""
import csv
import json
import re
import sys


def column(key):
    """A column name as ffr writes it (docs/outputs.md §1): '-', '.' in a grid name as '_'."""
    return re.sub(r"[^A-Za-z0-9_]", "_", key)


DEV_TOL, ROCOF_TOL, TIME_TOL, MU_TOL = 1e-9, 1e-8, 1e-5, 1e-9


def main():
    rep_path, cont, var, run_dir, ctl_path = sys.argv[1:6]
    rep = json.load(open(rep_path))
    lim = rep["limits"]
    c = next(x for x in rep["contingencies"] if x["name"] == cont)
    run = next(x for x in c["runs"] if x["variant"] == var)
    t_inc = c["last_incident_s"]
    rows = list(csv.DictReader(open(run_dir + "/timeseries.csv")))
    t = [float(r["t_s"]) for r in rows]
    ctl = json.load(open(ctl_path))
    settings = ctl["settings"]
    p_star = settings["p_star"]
    qp_tol = 10.0 * settings.get("qp", {}).get("feasibility_tolerance", 1e-9)
    errors = []

    def near(what, got, want, tol):
        if not abs(got - want) <= tol:
            errors.append(f"{cont} x {var}: {what}: report {got!r}, recomputed {want!r} (tol {tol})")

    w, band, t_rec = lim["rocof_window_s"], lim["recovery_band_hz"], lim["recovery_time_s"]
    if not run["ran"]:
        errors.append(f"{cont} x {var}: did not run: {run['failure']}")
    for reg in run["regions"]:
        name = reg["region"]
        df = [float(r[column("df_" + name + "_hz")]) for r in rows]
        lo = min(df); hi = max(df)
        near(name + " min_deviation_hz", reg["min_deviation_hz"], lo, DEV_TOL)
        near(name + " min_deviation_time_s", reg["min_deviation_time_s"], t[df.index(lo)], 1e-9)
        near(name + " max_deviation_hz", reg["max_deviation_hz"], hi, DEV_TOL)
        near(name + " max_deviation_time_s", reg["max_deviation_time_s"], t[df.index(hi)], 1e-9)
        # RoCoF over full windows.
        best = 0.0
        j = 0
        for k in range(len(t)):
            tk = t[k] - w
            if tk < t[0] - 1e-12 * max(1.0, abs(t[0])):
                continue
            while j + 1 < len(t) and t[j + 1] <= tk:
                j += 1
            if j + 1 < len(t) and t[j] < tk:
                a = (tk - t[j]) / (t[j + 1] - t[j])
                back = df[j] + a * (df[j + 1] - df[j])
            else:
                back = df[j]
            best = max(best, abs(df[k] - back) / w)
        # Recovery from t_inc.
        last_out = None
        for k in range(len(t)):
            if t[k] >= t_inc and abs(df[k]) > band:
                last_out = k
        if last_out is None:
            rec = 0.0
        elif last_out == len(t) - 1:
            rec = None
        else:
            k = last_out
            s = band if df[k] > 0 else -band
            tc = t[k] + (s - df[k]) / (df[k + 1] - df[k]) * (t[k + 1] - t[k])
            rec = tc - t_inc
        checks = {ch["name"]: ch for ch in reg["checks"]}
        want = {
            "ufls": (lo, lim["ufls_deviation_hz"], lo - lim["ufls_deviation_hz"], DEV_TOL),
            "over_frequency": (hi, lim["over_frequency_deviation_hz"], lim["over_frequency_deviation_hz"] - hi, DEV_TOL),
            "rocof": (best, lim["rocof_limit_hz_per_s"], lim["rocof_limit_hz_per_s"] - best, ROCOF_TOL),
        }
        if rec is not None:
            want["recovery"] = (rec, t_rec, t_rec - rec, TIME_TOL)
        elif checks["recovery"]["passed"]:
            errors.append(f"{name}: recovery passed but |df| > band at the run's end")
        mu = [float(r[column("mu_" + name + "_pu")]) for r in rows]
        head = min(min(m + p_star, 1.0 - p_star - m) for m in mu) + qp_tol
        want["headroom"] = (None, None, head, MU_TOL)
        for key, (value, limit, margin, tol) in want.items():
            ch = checks[key]
            if value is not None:
                near(name + " " + key + " value", ch["value"], value, tol)
                near(name + " " + key + " limit", ch["limit"], limit, 1e-12)
            near(name + " " + key + " margin", ch["margin"], margin, tol)
        for ch in reg["checks"]:
            if ch["passed"] != (ch["margin"] >= 0):
                errors.append(f"{name} {ch['name']}: passed={ch['passed']} but margin {ch['margin']}")
        if reg["passed"] != all(ch["passed"] for ch in reg["checks"]):
            errors.append(f"{name}: region verdict disagrees with its checks")
    verdict = run["ran"] and all(r["passed"] for r in run["regions"]) and all(
        ch["passed"] for ch in run["network_checks"])
    if run["passed"] != verdict:
        errors.append(f"{cont} x {var}: run verdict {run['passed']}, its checks say {verdict}")
    # metrics.json of the same run (the deviation fields, when it has them).
    m = json.load(open(run_dir + "/metrics.json"))
    for mr in m.get("regions", []):
        rr = next((r for r in run["regions"] if r["region"] == mr.get("name")), None)
        if rr is None:
            continue
        for key in ("min_deviation_hz", "max_deviation_hz"):
            if key in mr:
                near(mr["name"] + " metrics.json " + key, rr[key], mr[key], DEV_TOL)
    # The operating limits against metrics.json's violations (closedloop::summarise: the worst
    # excess over the run and where): a limit it reports violated fails at that region or line
    # with margin = -worst excess (1e-12, the same doubles), and is the worst margin of its kind;
    # a limit it reports met passes everywhere.
    viol = m["violations"]
    for key in ("scheduled_power", "headroom", "slew", "tie_line"):
        if key == "tie_line":
            found = [(ch["detail"].split()[1], ch) for ch in run["network_checks"] if ch["name"] == key]
        else:
            found = [(r["region"], ch) for r in run["regions"] for ch in r["checks"] if ch["name"] == key]
        if not found:
            errors.append(f"no {key} checks")
            continue
        v = viol[key]
        if v is False:
            bad = [w for w, ch in found if not ch["passed"]]
            if bad:
                errors.append(f"{key}: metrics.json reports none, the report fails {bad}")
        else:
            at = [ch for w, ch in found if w == v["where"]]
            if not at or at[0]["passed"]:
                errors.append(f"{key}: metrics.json reports {v}, the report does not fail {v['where']}")
            else:
                near(key + " margin at " + v["where"], at[0]["margin"], -v["worst_excess"], 1e-12)
                near(key + " time at " + v["where"], at[0]["time_s"], v["time_s"], 1e-9)
            worst = min(ch["margin"] for w, ch in found)
            near(key + " worst margin", worst, -v["worst_excess"], 1e-12)
    if run["failed_qp_solves"] != m["failed_qp_solves"]:
        errors.append(f"failed_qp_solves {run['failed_qp_solves']}, metrics.json {m['failed_qp_solves']}")
    for e in errors:
        print(e)
    if not errors:
        print(f"{cont} x {var}: {len(run['regions'])} regions agree with the recomputation")
    sys.exit(1 if errors else 0)


main()
