#!/usr/bin/env python3
"""The KSA report in the paper's order: every table and figure of the paper's Sections II-V, our
values beside the paper's, the difference, and for each notable difference the assumption that
explains it (linked to where it is set) or a plain "not known".

Usage: report.py KSA_DIR [--out KSA_DIR/report.md] [--paper results/paper_values.json]

Reads the main job's outputs in KSA_DIR (model-*.json, fig2-*/metrics.json, primary*.json,
reduced.json, runs/*/metrics.json and mpc_log.csv) and the paper's transcribed values
(paper_values.json beside this script). Every "ours" cell names the file and JSON pointer it was
read from (CSV files: /ROW/COLUMN); every "paper" cell names its key in paper_values.json. Refuses
(exit 2, one line) a missing input or figure and a link to a heading that does not exist. Writes
the report atomically.
"""
import argparse
import csv
import json
import os
import re
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "plot"))
import atomic  # noqa: E402  (results/plot/atomic.py)

# The figure files the report links, by paper figure (file names relative to KSA_DIR).
FIGURES = {
    "fig2": "fig2.png",
    "fig5": "fig5.png",
    "fig6": "fig6.png",
    "fig7": "fig7.png",
    "fig8": "fig8.png",
    "fig9": "fig9.png",
    "fig10": "fig10.png",
    "fig11": "fig11.png",
    "fig12": "fig12.png",
}
# The tables of the main job that hold more than the report shows (linked, relative to KSA_DIR).
TABLES = {"table2": "table2.md", "fig2": "fig2.md", "table3": "table3.md", "fig6": "fig6.md",
          "table4": "table4.md"}
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Region order of the paper's tables (ours is C, E, S, W; rows are looked up by name).
PAPER_REGIONS = ["Eastern", "Central", "Western", "Southern"]
DAMPING = ["0.6", "0.7", "0.8", "0.9", "1.0"]


def signed(d, dec, paper=None):
    """ours − paper with `dec` decimals (no "-0.0"), and relative to the paper's value."""
    text = f"{d:+.{dec}f}"
    if float(text) == 0.0:
        text = f"{0.0:+.{dec}f}"
    if paper not in (None, 0) and float(text) != 0.0 and abs(100 * d / paper) >= 0.05:
        text += f" ({100 * d / abs(paper):+.1f} %)"
    return text


class ReportError(Exception):
    pass


def slug(heading):
    """GitHub's anchor of a Markdown heading: lower case, punctuation but '-' and '_' dropped,
    each space a hyphen."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


class Report:
    def __init__(self, ksa, out, paper):
        self.ksa, self.out = ksa, out
        self.out_dir = os.path.dirname(os.path.abspath(out))
        self.paper = paper
        self.files = {}
        self.lines = []
        self.rows = {}  # row id -> status, for the explanations

    # ----- inputs
    def _load(self, rel):
        if rel not in self.files:
            path = self._path(rel)
            if not os.path.exists(path):
                raise ReportError(f"{path}: missing (run the main job: make -C results)")
            with open(path, newline="") as f:
                if rel.endswith(".csv"):
                    self.files[rel] = list(csv.DictReader(f))
                else:
                    try:
                        self.files[rel] = json.load(f)
                    except json.JSONDecodeError as e:
                        raise ReportError(f"{path}: not JSON ({e})")
        return self.files[rel]

    def _path(self, rel):
        return os.path.normpath(os.path.join(self.ksa, rel))

    def src(self, rel, pointer):
        """(value, source text) for `pointer` (a JSON pointer; for CSV /ROW/COLUMN) in KSA_DIR/rel."""
        node = self._load(rel)
        for part in pointer.strip("/").split("/"):
            try:
                node = node[int(part)] if isinstance(node, list) else node[part]
            except (KeyError, IndexError, ValueError, TypeError):
                raise ReportError(f"{self._path(rel)}: no value at {pointer}")
        # Sources are named relative to the report's folder, so a reader (and the test) finds them.
        shown = os.path.relpath(self._path(rel), self.out_dir)
        return node, f"{shown}#{pointer}"

    def region(self, rel, name, list_key="regions"):
        for i, r in enumerate(self._load(rel)[list_key]):
            if r["name"] == name:
                return i
        raise ReportError(f"{self._path(rel)}: no region {name!r}")

    def pv(self, key):
        if key not in self.paper["values"]:
            raise ReportError(f"paper_values.json: no key {key!r}")
        return self.paper["values"][key]["value"]

    # ----- links
    def repo_link(self, rel, heading=None, text=None):
        """A link to a repository file (and heading), checked to exist."""
        path = os.path.join(REPO, rel)
        if not os.path.exists(path):
            raise ReportError(f"link target {rel}: no such file in the repository")
        anchor = ""
        if heading is not None:
            with open(path) as f:
                heads = [re.sub(r"^#+\s*", "", l.rstrip("\n")) for l in f if re.match(r"^#+\s", l)]
            if heading not in heads:
                raise ReportError(f"link target {rel}: no heading {heading!r}")
            anchor = "#" + slug(heading)
        target = os.path.relpath(path, self.out_dir) + anchor
        return f"[{text or rel}]({target})"

    def case(self, section, heading):
        return self.repo_link("docs/ksa-case.md", heading, f"docs/ksa-case.md §{section}")

    def output_link(self, rel, text=None):
        path = self._path(rel)
        if not os.path.exists(path):
            raise ReportError(f"{path}: missing (run the main job: make -C results)")
        return f"[{text or rel}]({os.path.relpath(path, self.out_dir)})"

    # ----- writing
    def add(self, *lines):
        self.lines.extend(lines)

    def heading(self, label, caption):
        self.add("", f"## {label}: {caption}", "")

    def table(self, rows):
        """rows: dicts from row()/note_row(). Columns: quantity, ours, paper, ours − paper, status,
        ours from, paper."""
        self.add("| quantity | ours | paper | ours − paper | | ours from | paper |",
                 "|---|---|---|---|---|---|---|")
        for r in rows:
            if any("|" in str(v) for v in r.values()):
                raise ReportError(f"row {r['what']!r}: a '|' would split the table cell")
            self.add(f"| {r['what']} | {r['ours']} | {r['paper']} | {r['diff']} | {r['status']} | "
                     f"{r['from']} | {r['paper_key']} |")

    def row(self, rid, what, rel, pointer, key=None, dec=4, paper_dec=None, bound=None):
        """One compared quantity. key: the paper's value (paper_values.json); bound: '>=' or '<='
        when the paper states a bound, not a value; dec: decimals printed for ours; paper_dec: the
        paper's printed decimals (equal to the paper within its rounding = 'matches')."""
        value, where = self.src(rel, pointer)
        if isinstance(value, str):  # a CSV cell
            value = float(value)
        r = {"what": what, "from": f"`{where}`", "paper": "—", "diff": "", "status": "",
             "paper_key": "(not given)" if key is None else f"`{key}`"}
        if isinstance(value, bool) or value is None or isinstance(value, dict):
            yes = bool(value)
            r["ours"] = "yes" if yes else "no"
            if key is not None:
                p = self.pv(key)
                r["paper"] = "yes" if p else "no"
                r["status"] = "matches" if yes == bool(p) else "**differs**"
        else:
            r["ours"] = f"{value:.{dec}f}"
            if key is not None:
                p = self.pv(key)
                pd = dec if paper_dec is None else paper_dec
                if bound is None:
                    r["paper"] = f"{p:.{pd}f}"
                    r["diff"] = signed(value - p, max(dec, pd), p)
                    same = abs(value - p) <= 0.5 * 10 ** -pd + 1e-12
                    r["status"] = "matches" if same else "**differs**"
                else:
                    r["paper"] = f"{bound} {p:.{pd}f}"
                    r["diff"] = signed(value - p, max(dec, pd))
                    ok = value >= p if bound == ">=" else value <= p
                    r["status"] = "holds" if ok else "**differs**"
        self.rows[rid] = r["status"]
        return r

    def why(self, explanations):
        """explanations: (row ids, text). A text is shown when one of its rows differs; a differing
        row without a text gets 'not known'."""
        differing = {rid for rid, s in self.rows.items() if s == "**differs**"}
        shown, covered = [], set()
        for rids, text in explanations:
            hit = differing & set(rids)
            if hit:
                shown.append(f"- {text}")
                covered |= hit
        for rid in sorted(differing - covered):
            shown.append(f"- `{rid}`: differs, and we do not know why.")
        if shown:
            self.add("", "Why they differ:", "", *shown)
        self.rows = {}

    def figure(self, key, alt):
        self.add(f"![{alt}]({os.path.relpath(self._path(FIGURES[key]), self.out_dir)})", "")
        if not os.path.exists(self._path(FIGURES[key])):
            raise ReportError(f"{self._path(FIGURES[key])}: missing (run the main job: make -C results)")


def capacity(rep, model, region, unit_type):
    """Row arguments for one unit type's capacity in a region, or None when the region has none."""
    i = rep.region(model, region)
    for j, m in enumerate(rep._load(model)["regions"][i]["machines"]):
        if m["type"] == unit_type:
            return model, f"/regions/{i}/machines/{j}/capacity_gw"
    return None


def mix_table(rep, table, model, grid):
    rows = []
    absent = []
    for row, label, unit_type in (("steam", "steam", "steam"), ("gas_diesel", "gas/diesel", "gas"),
                                  ("ccgt", "CCGT", "ccgt")):
        for reg in PAPER_REGIONS:
            key = f"{table}/{row}/{reg}"
            at = capacity(rep, model, reg, unit_type)
            if at is None:
                absent.append(f"{label} in {reg} (paper {rep.pv(key):.1f} GW)")
                continue
            rows.append(rep.row(f"{table}.{row}.{reg}", f"{label}, {reg} [GW]", *at, key=key, dec=1,
                                paper_dec=1))
    grid_rel = os.path.relpath(os.path.join(REPO, grid), rep.ksa)
    for reg in PAPER_REGIONS:
        i = rep.region(grid_rel, reg)
        rows.append(rep.row(f"{table}.renewable.{reg}", f"renewable (IBR), {reg} [GW]", grid_rel,
                            f"/regions/{i}/ibr_capacity_gw", key=f"{table}/renewable/{reg}", dec=1,
                            paper_dec=1))
    for reg in PAPER_REGIONS:
        i = rep.region(model, reg)
        rows.append(rep.row(f"{table}.total.{reg}", f"total S_T, {reg} [GW]", model,
                            f"/regions/{i}/base_gw", key=f"{table}/total/{reg}", dec=1, paper_dec=1))
    rows.append(rep.row(f"{table}.total.Total", "total, grid [GW]", model, "/system_base_gw",
                        key=f"{table}/total/Total", dec=1, paper_dec=1))
    return rows, absent


def paper_sums(rep, table):
    """The paper's own type totals against the sums of its region entries."""
    bad = []
    for row in ("steam", "gas_diesel", "ccgt", "renewable", "total"):
        s = sum(rep.pv(f"{table}/{row}/{r}") for r in PAPER_REGIONS)
        if abs(s - rep.pv(f"{table}/{row}/Total")) > 0.05 + 1e-9:
            bad.append(f"{row}: regions sum to {s:.1f}, the paper prints {rep.pv(f'{table}/{row}/Total'):.1f}")
    return bad


def build(rep):
    case = rep.case
    cl = rep.repo_link
    rep.add("# The paper's tables and figures (Sections II-V), ours beside the paper's", "",
            "Made by `results/report.py` from the outputs of the main job (`make -C results`); "
            "the paper's numbers are transcribed in " + cl("results/paper_values.json") + " (each "
            "with its table or figure, row and line of the paper's LaTeX source). Columns: *ours* "
            "and the file and JSON pointer it was read from (*ours from*, relative to this file; "
            "CSV files as /row/column), the paper's value and its key in paper_values.json, the "
            "difference, and *matches* when ours equals the paper's to the paper's printed digits "
            "(*holds* for a bound the paper states). Every assumption the project made is in " +
            cl("docs/ksa-case.md") + "; each difference below names the one that explains it, or "
            "says that we do not know.",
            "", "Section II (problem statement) has no table or figure; the items of Sections "
            "III-V follow in the paper's order.")

    # ---- Fig. 1
    rep.heading("Fig. 1", "SFR model of one operational region (schematic)")
    rep.add("The paper's block diagram of region i (swing equation, SG governors, IBR input, "
            "tie-lines); it has no numbers. Ours is the model `ffr build-model` builds, described in " +
            cl("docs/model.md") + "; its state order is the paper's appendix list (" +
            case(1, "1. Conventions used by every KSA file") + ").")

    # ---- Table I
    rep.heading("Table I", "pre-RES energy generation mix of the KSA grid")
    rows, absent = mix_table(rep, "table1", "model-pre-res.json", "configs/ksa-pre-res.json")
    rep.table(rows)
    rep.add("", "The capacities are inputs: the grid files transcribe the paper's Tables I and II, "
            "and these rows check the transcription as `ffr build-model` read it.")
    rep.add("", "Not in our grid: " + "; ".join(absent) + ". A 0.0 GW unit is left out of the grid "
            "file (it would only add states no input reaches; " +
            case(2, "2. Regions and installed capacity (paper Tables I and II)") + ").")
    bad = paper_sums(rep, "table1")
    rep.add("", "The paper's type totals against the sums of its region entries: " +
            ("; ".join(bad) if bad else "all agree (to 0.05 GW)") + ".")
    rep.why([])

    # ---- Table II
    rep.heading("Table II", "projected 2030 generation mix and regional inertia H_i")
    rows, absent = mix_table(rep, "table2", "model-2030.json", "configs/ksa-2030.json")
    for reg in PAPER_REGIONS:
        i = rep.region("model-2030.json", reg)
        rows.append(rep.row(f"table2.inertia.{reg}", f"H_i, {reg} [s]", "model-2030.json",
                            f"/regions/{i}/inertia_h_s", key=f"table2/inertia_h_s/{reg}", dec=3,
                            paper_dec=2))
    rep.table(rows)
    rep.add("", "Not in our grid: " + "; ".join(absent) + ". More columns (λ_i, β_i, pre-RES H_i) "
            "in " + rep.output_link(TABLES["table2"]) + ".")
    bad = paper_sums(rep, "table2")
    rep.add("", "The paper's type totals against the sums of its region entries: " +
            ("; ".join(bad) if bad else "all agree (to 0.05 GW)") + ".")
    h_s = 5.0 * rep.pv("table2/gas_diesel/Southern") / rep.pv("table2/total/Southern")
    h_ours = rep.src("model-2030.json", f"/regions/{rep.region('model-2030.json', 'Southern')}/inertia_h_s")[0]
    rep.why([(["table2.inertia.Southern"] if abs(h_ours - h_s) < 5e-4 else [],
              f"H_i Southern: the paper's own capacities give 5 s × {rep.pv('table2/gas_diesel/Southern'):.1f} GW "
              f"/ {rep.pv('table2/total/Southern'):.1f} GW = {h_s:.3f} s (eq. (5), H = 5 s for every "
              "synchronous unit); ours is computed from them, the paper prints another value. "
              "Set in " + case(3, "3. Inertia, damping and shares") + ", " +
              cl("configs/ksa-2030.json") + " (`regions[].reference.inertia_h_s` holds the printed one).")])

    # ---- Fig. 2
    rep.heading("Fig. 2", "0.02 pu load step in Central without IBR support, pre-RES (dashed) against 2030 (solid)")
    rep.figure("fig2", "Fig. 2")
    rows = []
    for run, label, key in (("fig2-2030", "2030", "fig2/central_2030_crosses_ufls"),
                            ("fig2-pre-res", "pre-RES", "fig2/pre_res_crosses_ufls")):
        m = f"{run}/metrics.json"
        for reg in ("Central", "Eastern", "Southern", "Western"):
            i = rep.region(m, reg)
            rows.append(rep.row(f"fig2.{label}.{reg}.nadir", f"{label}: min Δf {reg} [Hz]", m,
                                f"/regions/{i}/min_deviation_hz"))
        i = rep.region(m, "Central")
        rows.append(rep.row(f"fig2.{label}.ufls", f"{label}: Central crosses UFLS", m,
                            f"/regions/{i}/ufls_crossed", key=key))
    rep.table(rows)
    rep.add("", "The paper gives the figure only: the 2030 Central nadir crosses the UFLS limit "
            f"({rep.pv('text/ufls_hz'):.2f} Hz), the pre-RES one does not. Ours shows the same; its "
            "curves depend on turbine-governor data the paper does not give (" +
            case(4, "4. Turbine-governor models (the paper gives no parameters)") + ") and on the "
            "tie-line coefficient (" + case(5, "5. Tie-lines") + "). All regions in " +
            rep.output_link(TABLES["fig2"]) + ".")
    rep.why([])

    # ---- Fig. 3
    rep.heading("Fig. 3", "the two-layer control scheme (schematic)")
    rep.add("Block diagram: primary droop/VSM per region, MPC on the reduced model with a "
            "reduced-order observer, A/D and D/A at the SCADA rate; no numbers. Ours: " +
            cl("docs/architecture.md") + ", " + cl("docs/controller.md") + ".")

    # ---- Fig. 4
    rep.heading("Fig. 4", "timing of primary and secondary control (schematic)")
    log = "runs/s4-central/mpc_log.csv"
    rows = [rep.row("fig4.first", "scenario 4: first MPC instant [s]", log, "/0/t_s", key="fig7/first_mpc_s", dec=2, paper_dec=0),
            rep.row("fig4.second", "scenario 4: second MPC instant [s]", log, "/1/t_s", dec=2)]
    rep.table(rows)
    rep.add("", "The paper draws the primary running continuously and the MPC acting every T_s "
            "seconds; it gives no T_s. Ours: T_s = 4 s (20 steps of Δt = 0.2 s), chosen from the "
            "multi-area timing (" + case(9, "9. MPC and observer (paper Sec. IV-B, IV-C and V; `configs/mpc/*.json`)") +
            ", `applied_steps` in " + cl("configs/mpc/ksa-2030.json") + ").")
    rep.why([])

    # ---- Table III
    rep.heading("Table III", "optimised primary control parameters")
    names = (("h_c", "H_c", 2), ("d_c", "D_c", 2), ("kbar_d", "K̄_d", 2), ("k_d", "K_d", 2), ("gamma", "γ", 2))
    rows = []
    for reg in PAPER_REGIONS:
        i = rep.region("primary.json", reg)
        for k, label, d in names:
            rows.append(rep.row(f"table3.{k}.{reg}", f"{label}, {reg}", "primary.json", f"/regions/{i}/{k}",
                                key=f"table3/{k}/{reg}", dec=3, paper_dec=d))
    rep.add("The paper's problem (`configs/primary/ksa-2030.json`):", "")
    rep.table(rows)
    keff, rows2 = [], []
    for reg in PAPER_REGIONS:
        i = rep.region("primary.json", reg)
        g, kb, dc, hc = (rep.pv(f"table3/{k}/{reg}") for k in ("gamma", "kbar_d", "d_c", "h_c"))
        keff.append(f"{reg} {(1 - g) * kb + g * dc:.3f} / {2 * g * hc:.3f}")
        rows2 += [rep.row(f"table3.k_eff.{reg}", f"K_eff = (1−γ)K̄_d + γD_c, {reg}", "primary.json", f"/regions/{i}/k_eff", dec=3),
                  rep.row(f"table3.m_eff.{reg}", f"M_eff = 2γH_c, {reg}", "primary.json", f"/regions/{i}/m_eff", dec=3),
                  rep.row(f"table3.cost.{reg}", f"J at our optimum, {reg}", "primary.json", f"/regions/{i}/cost", dec=7),
                  rep.row(f"table3.refcost.{reg}", f"J at the paper's θ in our model, {reg}", "primary.json",
                          f"/regions/{i}/reference/cost", dec=7)]
    rep.add("", "The controller's effective gains and the cost (ours only):", "")
    rep.table(rows2)
    rep.add("", "With T_d = T_c the controller depends on K_eff and M_eff only; the paper's θ gives "
            "K_eff / M_eff = " + "; ".join(keff) + " (computed from its Table III).")
    rep.add("", "The UFLS-constrained design the closed-loop runs use, and the isolated nadirs: " +
            rep.output_link(TABLES["table3"]) + ".")
    diffs = [f"table3.{k}.{r}" for k, _, _ in names for r in PAPER_REGIONS]
    prim = rep._load("primary.json")["regions"]
    costlier = all(r["reference"]["cost"] > r["cost"] for r in prim)
    rep.why([(diffs,
              "Every parameter: the optimum depends on the plant, and the paper gives no "
              "turbine-governor data; ours are typical literature values (" +
              case(4, "4. Turbine-governor models (the paper gives no parameters)") + ")." +
              (" In our model the paper's θ costs more than our optimum in every region (rows *J at "
               "the paper's θ*), so the paper's point is not the optimum of our model." if costlier else "") +
              " Further open choices move it: the "
              "unit of Δf in the cost (pu), the horizon T = 20 s and T_d = T_c = 0.1 s (" +
              case(7, "7. Primary control (paper Sec. IV-A; `configs/primary/*.json`)") + ", " +
              cl("configs/primary/ksa-2030.json") + "). Which of them accounts for how much of the "
              "difference we do not know."),
             (diffs,
              "With T_d = T_c only K_eff and M_eff are determined; the four parameters reported are "
              "one point of the optimal set picked by a stated rule (" +
              cl("docs/primary.md", "Identifiability (T_d = T_c)", "docs/primary.md, Identifiability") +
              "), so H_c, D_c, K̄_d and γ cannot be compared one by one; K_eff and M_eff can.")])

    # ---- Fig. 5
    rep.heading("Fig. 5", "each region isolated, 0.02 pu step, with (solid) and without (dashed) IBR support")
    rep.figure("fig5", "Fig. 5")
    rows = []
    for reg in ("Central", "Eastern", "Southern", "Western"):
        i = rep.region("primary.json", reg)
        rows.append(rep.row(f"fig5.without.{reg}", f"without IBR: nadir {reg} [Hz]", "primary.json",
                            f"/regions/{i}/nadir_without_ibr_hz"))
    for design, label in (("primary.json", "paper's problem"), ("primary-ufls.json", "UFLS-constrained")):
        for reg in ("Central", "Eastern", "Southern", "Western"):
            i = rep.region(design, reg)
            rows.append(rep.row(f"fig5.{design}.{reg}", f"{label}: nadir with IBR {reg} [Hz]", design,
                                f"/regions/{i}/nadir_with_ibr_hz", key="text/ufls_deviation_hz", bound=">=", paper_dec=2))
    rep.table(rows)
    rep.add("", "The paper gives the figure only, and says the optimised parameters keep every "
            "region above UFLS (paper column: the UFLS deviation, Sec. III-D). The bound is checked "
            "for our optimum of the paper's problem and for our UFLS-constrained design (isolated "
            "nadir ≥ UFLS + 0.01 Hz, beyond the paper).")
    holds = all(rep.rows[f"fig5.primary-ufls.json.{r}"] == "holds" for r in ("Central", "Eastern", "Southern", "Western"))
    rep.why([([f"fig5.primary.json.{r}" for r in ("Central", "Eastern", "Southern", "Western")] if holds else [],
              "Paper's problem below UFLS: with our turbine data the paper's two claims (an interior "
              "optimum of its cost, every isolated region above UFLS) do not both hold (" +
              case(7, "7. Primary control (paper Sec. IV-A; `configs/primary/*.json`)") + ", open "
              "points). The remedy, beyond the paper, is the same cost with the nadir constrained (" +
              cl("docs/primary.md", "Beyond the paper: the UFLS-constrained design",
                 "docs/primary.md, UFLS-constrained design") + ", " +
              cl("configs/primary/ksa-2030-ufls.json") + "); that design holds the bound.")])

    # ---- Fig. 6
    rep.heading("Fig. 6", "reduction of the Western region: step responses, ρ(r) and RMSE")
    rep.figure("fig6", "Fig. 6")
    w = rep.region("reduced.json", "Western")
    rows = [rep.row("fig6.rho", "ρ(3) = Σ_1^3 σ / Σ σ, Western [%]", "reduced.json", f"/regions/{w}/rho", key="fig6/rho_r3_western_percent", dec=6),
            rep.row("fig6.rho2", "ρ₂(3) with squared HSVs, Western [%]", "reduced.json", f"/regions/{w}/rho_squared", key="fig6/rho_r3_western_percent", dec=6),
            rep.row("fig6.min", "minimal order, Western", "reduced.json", f"/regions/{w}/order_minimal", key="fig6/max_order_western", dec=0, paper_dec=0),
            rep.row("fig6.rmse", "step RMSE at r = 3, Western [Hz]", "reduced.json", f"/regions/{w}/step_rmse", dec=6),
            rep.row("fig6.full", "states, full model", "reduced.json", "/num_states_full", key="fig6/states_full", dec=0, paper_dec=0),
            rep.row("fig6.minimal", "states, minimal realisations", "reduced.json", "/num_states_minimal", key="fig6/states_minimal", dec=0, paper_dec=0),
            rep.row("fig6.reduced", "states, reduced (r_i = 3)", "reduced.json", "/num_states", key="fig6/states_reduced", dec=0, paper_dec=0)]
    # ρ is a fraction in reduced.json, a percentage in the paper: compare in %.
    for r in rows[:2]:
        frac = float(r["ours"])
        p = rep.pv("fig6/rho_r3_western_percent")
        r["paper"] = f"{p:.2f} %"
        r["diff"] = f"{100 * frac - p:+.4f} pp (ours × 100)"
        same = abs(100 * frac - p) <= 0.005 + 1e-12
        r["status"] = "matches" if same else "**differs**"
        rep.rows["fig6.rho" if r is rows[0] else "fig6.rho2"] = r["status"]
    rep.table(rows)
    rep.add("", "ρ is stored as a fraction; the difference column compares 100 × ours with the "
            "paper's percentage. Every region's HSVs, bound, H∞ error and RMSE: " +
            rep.output_link(TABLES["fig6"]) + ".")
    rho2 = 100 * rep.src("reduced.json", f"/regions/{w}/rho_squared")[0]
    rep.why([(["fig6.rho"] if abs(rho2 - rep.pv("fig6/rho_r3_western_percent")) < 0.01 else [],
              "ρ(3): the paper's eq. (61) ratio of HSV sums gives less than its 99.99 % for our "
              "model; the ratio of *squared* HSVs (ρ₂) is within 0.01 percentage points of it, so "
              "the paper's number matches the squared form. Both are reported (" +
              case(8, "8. Reduction (paper Sec. IV-C; `configs/reduction/ksa-default.json`)") + ")."),
             (["fig6.rho2"],
              "ρ₂(3): within the paper's \"approximately\" but not to its two decimals; the HSVs "
              "depend on the turbine data (" +
              case(4, "4. Turbine-governor models (the paper gives no parameters)") + ").")])

    # ---- Figs. 7-12 and Table IV share the closed-loop runs.
    s4, s5 = "runs/s4-central/metrics.json", "runs/s5-central-no-primary/metrics.json"
    s4p = "runs/s4-central-paper-primary/metrics.json"
    s7, s8 = "runs/s7-multi-area/metrics.json", "runs/s8-pseudorandom/metrics.json"
    c4 = rep.region(s4, "Central")
    ufls = rep.pv("text/ufls_deviation_hz")
    closed = (cl("docs/closed_loop.md", "5. The paper's scenarios (configs/scenarios, results/Makefile)",
                 "docs/closed_loop.md §5") + ", " + cl("configs/scenarios/s4-central.json"))
    plant = case(4, "4. Turbine-governor models (the paper gives no parameters)")
    rep.heading("Fig. 7", "0.02 pu in Central with the full architecture (primary + MPC)")
    rep.figure("fig7", "Fig. 7")
    rows = []
    for reg in ("Central", "Eastern", "Southern", "Western"):
        i = rep.region(s4, reg)
        rows.append(rep.row(f"fig7.{reg}", f"min Δf {reg} [Hz]", s4, f"/regions/{i}/min_deviation_hz",
                            key="table4/s4/nadir_hz" if reg == "Central" else None))
    rows.append(rep.row("fig7.paperprim", "min Δf Central, paper-problem primary [Hz]", s4p,
                        f"/regions/{rep.region(s4p, 'Central')}/min_deviation_hz", key="table4/s4/nadir_hz"))
    rows.append(rep.row("fig7.ufls", "Central crosses UFLS", s4, "/violations/ufls"))
    rows.append(rep.row("fig7.settle", "settling time Central [s]", s4, f"/regions/{c4}/settling_time_s",
                        key="fig7/regulated_within_s", dec=2, paper_dec=0))
    rep.table(rows)
    rep.add("", "Paper: the frequency stays above UFLS and is regulated to nominal within about "
            "three seconds. Ours stays above UFLS; its settling time (2 % of the largest excursion, "
            "as Table IV) is the row above.")
    pp = rep.src(s4p, f"/regions/{rep.region(s4p, 'Central')}/min_deviation_hz")[0]
    ours4 = rep.src(s4, f"/regions/{c4}/min_deviation_hz")[0]
    rep.why([(["fig7.Central", "fig7.paperprim"] if pp < ours4 and pp < ufls else [],
              "Nadir: our runs use the UFLS-constrained primary design (" + closed + "); with our "
              "optimum of the paper's own problem the nadir is deeper and crosses UFLS (row "
              "*paper-problem primary*). Neither equals the paper's: the primary gains and the "
              "plant both differ (" + plant + ", Table III above); how much each contributes we "
              "do not know."),
             (["fig7.settle"],
              "Settling: not known. The definition is the paper's (2 % band of the nadir, "
              + case(10, "10. Scenarios (paper Secs. III-D and V) and the metrics") + "). The "
              "plant (" + plant + ") and the MPC period T_s = 4 s (" +
              case(9, "9. MPC and observer (paper Sec. IV-B, IV-C and V; `configs/mpc/*.json`)") +
              "), neither of which the paper fixes, both shape the tail; we have not measured "
              "which one matters.")])

    rep.heading("Fig. 8", "control effort in the four regions, MPC instants dashed")
    rep.figure("fig8", "Fig. 8")
    rows = [rep.row("fig8.first", "first MPC instant [s]", log, "/0/t_s", key="fig7/first_mpc_s", dec=2, paper_dec=0),
            rep.row("fig8.sched", "within the scheduled power band", s4, "/violations/scheduled_power"),
            rep.row("fig8.effort", "control effort ∫₀³⁰ Σ_i abs(λ_i μ_i) dt", s4, "/control_effort/abs", key="table4/s4/effort")]
    # the row reads "violated"; the paper states "within": invert for the comparison
    v = rows[1]
    v["ours"] = "no" if v["ours"] == "yes" else "yes"
    v["what"] = "within the scheduled power band (ours: no violation recorded)"
    v["paper"] = "yes" if rep.pv("fig8/within_scheduled_power") else "no"
    v["paper_key"] = "`fig8/within_scheduled_power`"
    v["status"] = "matches" if v["ours"] == v["paper"] else "**differs**"
    v["from"] = v["from"] + " (inverted)"
    rep.rows["fig8.sched"] = v["status"]
    rep.table(rows)
    rep.why([(["fig8.effort"],
              "Control effort: the paper does not define it; ours is ∫₀³⁰ Σ_i |λ_i μ_i| dt with μ = "
              "primary + MPC, the reading that gives the paper's order of size (" +
              case(10, "10. Scenarios (paper Secs. III-D and V) and the metrics") + ", "
              "`control.effort_window_s` in " + cl("configs/scenarios/s4-central.json") + "). The "
              "remaining difference we do not know.")])

    rep.heading("Fig. 9", "scenario 4 without primary control (MPC only)")
    rep.figure("fig9", "Fig. 9")
    c5 = rep.region(s5, "Central")
    rows = [rep.row("fig9.nadir", "min Δf Central [Hz]", s5, f"/regions/{c5}/min_deviation_hz", key="table4/s5/nadir_hz"),
            rep.row("fig9.ufls", "Central crosses UFLS", s5, "/violations/ufls", key="fig9/crosses_ufls"),
            rep.row("fig9.openloop", "min Δf Central without any IBR support (Fig. 2) [Hz]", "fig2-2030/metrics.json",
                    f"/regions/{rep.region('fig2-2030/metrics.json', 'Central')}/min_deviation_hz"),
            rep.row("fig9.time", "time of the Central nadir [s]", s5, f"/regions/{c5}/min_deviation_time_s", dec=2),
            rep.row("fig9.first", "first MPC instant [s]", "runs/s5-central-no-primary/mpc_log.csv", "/0/t_s",
                    key="fig7/first_mpc_s", dec=2, paper_dec=0)]
    rep.table(rows)
    t_nadir = rep.src(s5, f"/regions/{c5}/min_deviation_time_s")[0]
    t_first = float(rep.src("runs/s5-central-no-primary/mpc_log.csv", "/0/t_s")[0])
    open_nadir = rep.src("fig2-2030/metrics.json", f"/regions/{rep.region('fig2-2030/metrics.json', 'Central')}/min_deviation_hz")[0]
    same_nadir = abs(open_nadir - rep.src(s5, f"/regions/{c5}/min_deviation_hz")[0]) < 5e-5
    rep.why([(["fig9.nadir"] if t_nadir < t_first and same_nadir else [],
              "Nadir: the first MPC command comes after the nadir (rows *time* and *first MPC*), so the "
              "nadir is that of the grid without IBR support (row *Fig. 2*): the difference is the "
              "plant, whose turbine data the paper does not give (" + plant + "), not the MPC.")])

    rep.heading("Fig. 10", "Central frequency for D_i from 0.6 to 1.0 (full architecture)")
    rep.figure("fig10", "Fig. 10")
    rows, nadirs = [], []
    for d in DAMPING:
        m = f"runs/s6-damping-{d}/metrics.json"
        i = rep.region(m, "Central")
        r = rep.row(f"fig10.{d}", f"min Δf Central, D_i = {d} [Hz]", m, f"/regions/{i}/min_deviation_hz",
                    key="fig10/nadir_lowest_hz", bound=">=")
        nadirs.append(rep.src(m, f"/regions/{i}/min_deviation_hz")[0])
        rows.append(r)
    rep.table(rows)
    spread = 100 * (max(nadirs) - min(nadirs)) / abs(min(nadirs))
    rep.add("", f"Computed from the rows above: the nadir moves by {spread:.2f} % of the deepest one "
            f"over D_i in [0.6, 1.0]; the paper says less than "
            f"{rep.pv('fig10/nadir_change_percent_max'):.0f} % (`fig10/nadir_change_percent_max`), "
            f"which {'holds' if spread < rep.pv('fig10/nadir_change_percent_max') else '**does not hold**'}. "
            "The paper's column is its bound (the minimum does not go below it).")
    rep.why([])

    rep.heading("Fig. 11", "0.02 pu in Western at 0 s and 0.025 pu in Eastern at 3 s")
    rep.figure("fig11", "Fig. 11")
    log7 = "runs/s7-multi-area/mpc_log.csv"
    rows = [rep.row("fig11.first", "first MPC instant [s]", log7, "/0/t_s", key="fig11/first_mpc_s", dec=2, paper_dec=0),
            rep.row("fig11.ufls", "a region crosses UFLS", s7, "/violations/ufls", key="fig11/crosses_ufls")]
    for reg in ("Western", "Eastern"):
        i = rep.region(s7, reg)
        rows.append(rep.row(f"fig11.{reg}", f"min Δf {reg} [Hz]", s7, f"/regions/{i}/min_deviation_hz",
                            key=f"table4/s7/{reg}/nadir_hz"))
    rep.table(rows)
    rep.why([(["fig11.Western", "fig11.Eastern"],
              "Nadirs: scenario 7 uses a scheduled band of ±0.02/λ_i (the paper's text) with our "
              "reading of where it applies, our T_s, and a seeded 80-90 % re-initialisation of the "
              "estimate whose draw the paper does not give (" +
              case(9, "9. MPC and observer (paper Sec. IV-B, IV-C and V; `configs/mpc/*.json`)") + ", " +
              case(10, "10. Scenarios (paper Secs. III-D and V) and the metrics") + ", " +
              cl("configs/scenarios/s7-multi-area.json") + "); which of these accounts for the "
              "difference we do not know.")])

    rep.heading("Fig. 12", "Southern: multilevel pseudorandom load steps with noise")
    rep.figure("fig12", "Fig. 12")
    so = rep.region(s8, "Southern")
    rows = [rep.row("fig12.sched", "scheduled power band violated", s8, "/violations/scheduled_power",
                    key="table4/s8/scheduled_power_violated")]
    if rep.src(s8, "/violations/scheduled_power")[0]:
        rows.append(rep.row("fig12.time", "time of the worst scheduled-power excess [s]", s8,
                            "/violations/scheduled_power/time_s", key="fig12/scheduled_violation_s", dec=2, paper_dec=0))
    rows.append(rep.row("fig12.min", "min Δf Southern [Hz]", s8, f"/regions/{so}/min_deviation_hz"))
    rows.append(rep.row("fig12.max", "max Δf Southern [Hz]", s8, f"/regions/{so}/max_deviation_hz"))
    rep.table(rows)
    rep.why([(["fig12.time"],
              "Time of the violation: the load profile is a seeded pseudorandom draw (magnitudes, "
              "durations and noise as the paper states, seeds ours); the paper's realisation is not "
              "given, so ours has other steps at other times (" +
              case(10, "10. Scenarios (paper Secs. III-D and V) and the metrics") + ", " +
              cl("configs/scenarios/s8-pseudorandom.json") + ").")])

    # ---- Table IV
    rep.heading("Table IV", "performance metrics across the simulation scenarios")
    rows = []
    for rid, run, reg, pkey in (("s4", s4, "Central", "table4/s4"), ("s5", s5, "Central", "table4/s5"),
                                ("s7W", s7, "Western", "table4/s7/Western"),
                                ("s7E", s7, "Eastern", "table4/s7/Eastern"),
                                ("s8", s8, "Southern", "table4/s8")):
        i = rep.region(run, reg)
        name = {"s4": "Central, baseline", "s5": "Central, no primary", "s7W": "multi-area, Western",
                "s7E": "multi-area, Eastern", "s8": "Southern, pseudorandom"}[rid]
        if rid != "s8":
            rows.append(rep.row(f"t4.{rid}.nadir", f"{name}: Δf nadir [Hz]", run, f"/regions/{i}/min_deviation_hz", key=f"{pkey}/nadir_hz"))
            rows.append(rep.row(f"t4.{rid}.rocof", f"{name}: max RoCoF [Hz/s]", run, f"/regions/{i}/max_rocof_hz_per_s", key=f"{pkey}/rocof_hz_per_s"))
            rows.append(rep.row(f"t4.{rid}.settle", f"{name}: settling [s]", run, f"/regions/{i}/settling_time_s", key=f"{pkey}/settling_s", dec=2))
        else:
            rows.append(rep.row("t4.s8.min", f"{name}: min Δf [Hz]", run, f"/regions/{i}/min_deviation_hz", key="table4/s8/nadir_first_hz"))
            rows.append(rep.row("t4.s8.max", f"{name}: max Δf [Hz]", run, f"/regions/{i}/max_deviation_hz", key="table4/s8/nadir_second_hz"))
            rows.append(rep.row(f"t4.{rid}.rocof", f"{name}: max RoCoF [Hz/s]", run, f"/regions/{i}/max_rocof_hz_per_s", key=f"{pkey}/rocof_hz_per_s"))
        if rid in ("s4", "s5", "s7W", "s8"):
            ekey = "table4/s7/effort" if rid == "s7W" else f"{pkey}/effort"
            vkey = "table4/s7/scheduled_power_violated" if rid == "s7W" else f"{pkey}/scheduled_power_violated"
            nm = "multi-area" if rid == "s7W" else name
            rows.append(rep.row(f"t4.{rid}.effort", f"{nm}: control effort", run, "/control_effort/abs", key=ekey))
            rows.append(rep.row(f"t4.{rid}.sched", f"{nm}: scheduled power violated", run, "/violations/scheduled_power", key=vkey))
    rep.table(rows)
    h_c = rep.src("model-2030.json", f"/regions/{rep.region('model-2030.json', 'Central')}/inertia_h_s")[0]
    rocof0 = 60.0 * 0.02 / (2 * h_c)
    settle = [rep.pv(k) for k in ("table4/s4/settling_s", "table4/s5/settling_s", "table4/s7/Western/settling_s",
                                  "table4/s7/Eastern/settling_s")]
    rep.add("", "The pseudorandom row: the paper prints \"−0.0934−0.1340\" with the footnote "
            "*Minimum-Maximum*; it reads either as a nadir range (−0.0934 to −0.1340 Hz) or as the "
            "minimum −0.0934 Hz and the maximum +0.1340 Hz. The rows compare our minimum with the "
            "first number and our maximum with the second, unsigned. The paper's settling time "
            "there is NA, as ours would be. All scenarios and the baselines (PI-AGC, primary only): " +
            rep.output_link(TABLES["table4"]) + ".")
    hp = rep.pv("table2/inertia_h_s/Central") + 0.005
    below = all(rep.pv(f"table4/{k}/rocof_hz_per_s") < 60.0 * 0.02 / (2 * hp) for k in ("s4", "s5"))
    grid45 = all(abs(s * 45 - round(s * 45)) < 0.01 for s in settle)
    band5 = rep.src(os.path.relpath(os.path.join(REPO, "configs/mpc/ksa-2030-no-primary.json"), rep.ksa),
                    "/scheduled_band_pu")[0]
    rep.why([(["t4.s4.nadir"], "s4 nadir: as Fig. 7 above (primary design and plant)."),
             (["t4.s5.nadir"], "s5 nadir: as Fig. 9 above (the plant; the MPC acts after the nadir)."),
             (["t4.s4.rocof", "t4.s5.rocof", "t4.s7W.rocof", "t4.s7E.rocof"] if below else [],
              f"Max RoCoF: right after a 0.02 pu step in Central nothing but inertia acts, so the "
              f"slope there is f0 ΔP / (2 H_C) = 60 × 0.02 / (2 × {h_c:.4f}) = {rocof0:.4f} Hz/s, and a "
              f"maximum over time cannot be smaller. With the paper's own H_C (printed {rep.pv('table2/inertia_h_s/Central'):.2f}, "
              f"i.e. in [{rep.pv('table2/inertia_h_s/Central') - 0.005:.3f}, {rep.pv('table2/inertia_h_s/Central') + 0.005:.3f}] s) "
              f"that slope is at least {60 * 0.02 / (2 * (rep.pv('table2/inertia_h_s/Central') + 0.005)):.4f} Hz/s, above the "
              "paper's values for both Central scenarios: the paper's RoCoF is not the exact "
              "instantaneous maximum (a sampled difference, a filter or a window; it does not say "
              "which). Why its values differ from ours we therefore do not know; the same holds for "
              "the smaller differences of scenario 7. Our 0.5 s window "
              "average is in " + rep.output_link(TABLES["table4"]) + "."),
             (["t4.s4.settle", "t4.s5.settle", "t4.s7W.settle", "t4.s7E.settle"],
              "Settling: same definition as the paper (footnote 2); not known why the times differ." +
              (" The paper's settling times are multiples of 1/45 s (" +
               ", ".join(f"{s:g} = {round(s * 45):d}/45" for s in settle) + "), so its samples were "
               "perhaps 1/45 s apart (ours 0.01 s); that cannot account for differences of seconds."
               if grid45 else "")),
             (["t4.s4.effort", "t4.s5.effort", "t4.s7W.effort", "t4.s8.effort"],
              "Control effort: our reading of an undefined metric (" +
              case(10, "10. Scenarios (paper Secs. III-D and V) and the metrics") + "); the scenario "
              "8 value also depends on its seeded draw."),
             (["t4.s5.sched"],
              "s5 scheduled power: the paper reports it violated, ours is not. We do not know why: "
              f"in ours the MPC-only loop keeps λ_i|μ_i| within ±{band5:g} pu (`scheduled_band_pu` of " +
              cl("configs/mpc/ksa-2030-no-primary.json") + "; violation definition in " +
              cl("docs/closed_loop.md", "4. Outputs", "docs/closed_loop.md §4") + "); the paper "
              "does not say how its violation was measured."),
             (["t4.s7W.nadir", "t4.s7E.nadir"], "s7 nadirs: as Fig. 11 above."),
             (["t4.s8.min", "t4.s8.max", "t4.s8.rocof"],
              "s8 extremes and RoCoF: another realisation of the pseudorandom profile (Fig. 12 above), and "
              "the paper's entry is ambiguous.")])
    beyond_paper(rep)
    return "\n".join(rep.lines).lstrip("\n") + "\n"


# Beyond the paper (issue 21): the design's analysis and the terminal-cost comparison, linked
# when the main job made them (results/Makefile's analysis block; a folder without them, as the
# report test's, gets no section).
BEYOND = [("terminal.md", "the terminal-cost comparison: scenario 4 with `\"terminal\": \"none\"` and "
           "`\"lqr\"`, from the runs, each with its closed-loop certificate"),
          ("analysis.md", "the design's analysis (`ffr analyze`): the primary loops' margins, the "
           "eigenvalues, the certificate and its worst case over damping 0.6-1.0 pu and inertia ±20 %"),
          ("analysis.png", "its figure: the frequency responses of the full and the reduced model "
           "and the primary loop gains")]


def beyond_paper(rep):
    present = [(f, what) for f, what in BEYOND if os.path.exists(rep._path(f))]
    if not present:
        return
    rep.add("", "## Beyond the paper: the design's analysis", "",
            "Not in the paper (" + rep.repo_link("docs/analyze.md") + ", " +
            rep.repo_link("docs/controller.md", "Closed-loop certificate (`--grid`)") + "):", "")
    rep.add(*[f"- {rep.output_link(f)}: {what}." for f, what in present])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ksa", help="the main job's output folder (results/ksa)")
    ap.add_argument("--out", default=None, help="default: KSA/report.md")
    ap.add_argument("--paper", default=os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                     "paper_values.json"))
    args = ap.parse_args()
    out = args.out or os.path.join(args.ksa, "report.md")
    try:
        with open(args.paper) as f:
            paper = json.load(f)
        text = build(Report(args.ksa, out, paper))
    except (OSError, json.JSONDecodeError, ReportError) as e:
        print(f"report.py: {e}", file=sys.stderr)
        return 2
    atomic.write_text(out, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
