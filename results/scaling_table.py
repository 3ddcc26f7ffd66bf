"""The scaling study's table logic (results/scaling.py; docs/scaling.md), without matplotlib or
ffr: the closed-loop event's region, the run's metrics, the per-row totals, the targets' verdicts
and the Markdown table. Tested by tests/report/scaling_table_test.py on a hand-made fixture.
"""

STAGES = ["make-grid", "build-model", "design-primary", "reduce-model", "design-controller",
          "simulate"]
# The run's metrics.json keys the table shows (read with .get: an absent key is "-").
METRIC_KEYS = ["architecture", "failed_qp_solves", "qp_iterations_max", "coordination_iterations_max",
               "coordination_iterations_mean", "area_solve_time_max_s", "solves_at_iteration_cap"]

# The targets (docs/scaling.md).
TARGET_N100_WALL_S = 10.0
TARGET_PEAK_MIB = 1024.0
TARGET_N400_WALL_S = 60.0
FLAT_FROM_N = 25
FLAT_MAX_RATIO = 1.5
# The artifacts whose sizes the table shows (row["artifact_bytes"]: file name -> bytes).
ARTIFACTS = ["model.json", "reduced.json", "primary.json", "controller.json"]


def region_rating_gw(region):
    """S_T(i): the region's rating, its units' capacities plus its IBR capacity (docs/grid.md)."""
    return sum(u.get("capacity_gw", 0.0) for u in region.get("units", [])) + \
        region.get("ibr_capacity_gw", 0.0)


def largest_region(grid):
    """Index of the region with the largest rating S_T (the first of equals)."""
    ratings = [region_rating_gw(r) for r in grid["regions"]]
    return max(range(len(ratings)), key=lambda i: (ratings[i], -i))


def metric(metrics, key):
    """metrics[key], else the key in one of metrics' objects one level down (the MPC's own
    block), else None."""
    if metrics is None:
        return None
    if key in metrics:
        return metrics[key]
    for v in metrics.values():
        if isinstance(v, dict) and key in v:
            return v[key]
    return None


def scada_period_s(mpc_settings):
    """T_s = applied_steps x dt_s (docs/controller.md), None if either is absent."""
    if "applied_steps" in mpc_settings and "dt_s" in mpc_settings:
        return mpc_settings["applied_steps"] * mpc_settings["dt_s"]
    return None


def complete(row):
    """Every stage ran and succeeded, with the MPC in the loop."""
    return all(f"{s}_s" in row and not row.get(f"{s}_note") for s in STAGES) and \
        row.get("secondary") == "mpc"


def pipeline_wall_s(row):
    """Sum of the wall times of the stages that ran (None if none did)."""
    walls = [row[f"{s}_s"] for s in STAGES if f"{s}_s" in row]
    return sum(walls) if walls else None


def peak_mib(row):
    """The largest peak memory of the stages that ran (each stage is its own process)."""
    peaks = [row[f"{s}_mib"] for s in STAGES if f"{s}_mib" in row]
    return max(peaks) if peaks else None


def budget_ratio(row):
    """area_solve_time_max_s over the SCADA period (the budget of one instant's solves)."""
    t, period = metric(row.get("metrics"), "area_solve_time_max_s"), row.get("scada_period_s")
    if t is None or not period:
        return None
    return t / period


def artifact_kb_per_region(row):
    """The artifacts' total size per region (kB), None unless every one of ARTIFACTS was written."""
    sizes = row.get("artifact_bytes", {})
    if not all(a in sizes for a in ARTIFACTS):
        return None
    return sum(sizes[a] for a in ARTIFACTS) / 1e3 / row["N"]


def flatness(rows, topology, per_region=None):
    """(max/min of pipeline wall / N (or of per_region(row)) over complete rows with
    N >= FLAT_FROM_N, the N of the min and of the max), or None with fewer than two such rows."""
    value = per_region or (lambda r: pipeline_wall_s(r) / r["N"])
    pts = [(r["N"], value(r)) for r in rows
           if r["topology"] == topology and r["N"] >= FLAT_FROM_N and complete(r) and
           value(r) is not None]
    if len(pts) < 2:
        return None
    lo, hi = min(pts, key=lambda p: p[1]), max(pts, key=lambda p: p[1])
    return hi[1] / lo[1], lo[0], hi[0]


def verdicts(rows):
    """[(target, verdict, detail)] per topology; verdict "met", "NOT met" or "not measured"."""
    out = []
    for topo in sorted({r["topology"] for r in rows}):
        by_n = {r["N"]: r for r in rows if r["topology"] == topo}

        def at(n, what, value, limit, unit):
            r = by_n.get(n)
            if r is None or not complete(r):
                return (f"{topo}: N = {n} {what} < {limit:g} {unit}", "not measured",
                        "the whole pipeline with the MPC did not run" if r else "N not run")
            v = value(r)
            return (f"{topo}: N = {n} {what} < {limit:g} {unit}",
                    "met" if v < limit else "NOT met", f"{v:.2f} {unit}")

        out.append(at(100, "pipeline wall", pipeline_wall_s, TARGET_N100_WALL_S, "s"))
        out.append(at(100, "peak memory", peak_mib, TARGET_PEAK_MIB, "MiB"))
        out.append(at(400, "pipeline wall", pipeline_wall_s, TARGET_N400_WALL_S, "s"))
        def flat(name, per_region=None):
            f = flatness(rows, topo, per_region)
            if f is None:
                return (name, "not measured", "fewer than two complete rows with N >= "
                        f"{FLAT_FROM_N}")
            return (name, "met" if f[0] < FLAT_MAX_RATIO else "NOT met",
                    f"max/min = {f[0]:.2f} (min at N = {f[1]}, max at N = {f[2]})")

        out.append(flat(f"{topo}: per-region cost flat from N = {FLAT_FROM_N} "
                        f"(max/min of wall/N < {FLAT_MAX_RATIO:g})"))
        out.append(flat(f"{topo}: artifacts' size per region flat from N = {FLAT_FROM_N} "
                        f"(max/min < {FLAT_MAX_RATIO:g})", artifact_kb_per_region))
    return out


def cell(v, fmt):
    return "-" if v is None else fmt.format(v)


def format_table(rows, title):
    """The Markdown table: one row per (topology, N), then the notes and the verdicts."""
    lines = [f"### {title}", "",
             "Wall time [s] and peak memory [MiB] of each stage (one process per stage); "
             "pipeline = the sum of the stages' wall times; per region = pipeline / N. MPC "
             "columns from the closed-loop run's metrics.json (\"-\": not in it); budget = "
             "area_solve_time_max_s / SCADA period; controller = controller.json's size; "
             "artifacts = model.json, reduced.json, primary.json and controller.json together, "
             "per region.", "",
             "| topology | N | states | reduced | " + " | ".join(STAGES) +
             " | pipeline [s] | peak [MiB] | per region [ms] | " + " | ".join(METRIC_KEYS) +
             " | budget | controller [MB] | artifacts [kB/region] |",
             "|---|---:|---:|---:|" + "---|" * len(STAGES) + "---:|---:|---:|" +
             "---:|" * len(METRIC_KEYS) + "---:|---:|---:|"]
    notes = []
    for r in rows:
        cells = []
        for s in STAGES:
            if f"{s}_s" not in r:
                cells.append("-")
                continue
            c = f"{r[s + '_s']:.2f} s, {r[s + '_mib']:.0f} MiB"
            if r.get(s + "_note"):
                notes.append(f"({len(notes) + 1}) {r['topology']} N = {r['N']}, {s}: "
                             f"{r[s + '_note']}")
                c += f" ({len(notes)})"
            cells.append(c)
        wall = pipeline_wall_s(r)
        per = None if wall is None else 1e3 * wall / r["N"]
        mets = [metric(r.get("metrics"), k) for k in METRIC_KEYS]
        ctl = r.get("artifact_bytes", {}).get("controller.json")
        ctl = None if ctl is None else ctl / 1e6
        met_cells = ["-" if v is None else (f"{v:.3g}" if isinstance(v, float) else str(v))
                     for v in mets]
        lines.append(f"| {r['topology']} | {r['N']} | {cell(r.get('states'), '{}')} | "
                     f"{cell(r.get('reduced_states'), '{}')} | " + " | ".join(cells) +
                     f" | {cell(wall, '{:.2f}')}{'' if complete(r) else ' (partial)'} | "
                     f"{cell(peak_mib(r), '{:.0f}')} | {cell(per, '{:.1f}')} | " +
                     " | ".join(met_cells) + f" | {cell(budget_ratio(r), '{:.3f}')} | "
                     f"{cell(ctl, '{:.2f}')} | {cell(artifact_kb_per_region(r), '{:.1f}')} |")
    lines += [""] + notes + ([""] if notes else [])
    lines += ["**Targets** (docs/scaling.md): \"partial\" rows (a stage not run or failed, or no "
              "MPC in the loop) count as not measured.", "",
              "| target | verdict | measured |", "|---|---|---|"]
    lines += [f"| {t} | {v} | {d} |" for t, v, d in verdicts(rows)]
    return "\n".join(lines) + "\n"
