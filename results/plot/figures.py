#!/usr/bin/env python3
"""Every figure of ffr, in one process and one style (docs/plot.md).

Usage:
  figures.py main OUT [--only NAME,...] [--jobs N]
                                            the main job's figures from the folder OUT that
                                            results/Makefile fills (results/ksa); writes
                                            OUT/NAME.pdf and OUT/NAME.png for each, OUT/figures.md
                                            (the captions) and OUT/figures.json (the manifest:
                                            size, dpi, smallest font of every figure)
  figures.py runs RUN [RUN...] -o FILE [--label L]... [--regions A,B] [--tmax S]
                                            [--width column|page]
                                            one run folder of `ffr simulate`, or several compared
                                            (what `ffr plot` runs); FILE is .pdf, .png or .svg
  figures.py study DIR -o FILE [-o FILE] [--ufls HZ]
                                            a study folder (`ffr study run`)
  figures.py analysis ANALYSIS.json -o FILE [-o FILE]
                                            the analysis of a design (`ffr analyze`): the
                                            frequency responses and the primary loop gains

Errors are one line on stderr, `error: ...`, exit code 2 (bad input) or 1 (matplotlib or numpy
missing, a failure while drawing).
"""
import argparse
import contextlib
import json
import os
import signal
import sys


def fail(message, code=2):
    sys.stderr.write(f"error: {message}\n")
    sys.exit(code)


try:
    import numpy  # noqa: F401
    import matplotlib  # noqa: F401
except ImportError as e:  # the one dependency ffr itself does not have (scripts/setup.sh)
    fail(f"{sys.executable} cannot import {e.name or 'a module'} ({e}); the figures need "
         "python3-matplotlib and python3-numpy (scripts/setup.sh), or set FFR_PYTHON to a "
         "python3 that has them", 1)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import atomic  # noqa: E402
import runs as runs_mod  # noqa: E402

fig_design = fig_runs = fig_study = style = None  # load_plotting()


def load_plotting():
    """matplotlib.pyplot and the figure modules, imported once the inputs have been checked
    (pyplot takes most of a second to start; a refusal should not wait for it)."""
    global fig_design, fig_runs, fig_study, style
    import fig_design  # noqa: F811
    import fig_runs  # noqa: F811
    import fig_study  # noqa: F811
    import style  # noqa: F811
    style.apply()

MANIFEST_SCHEMA = "ffr.figures/1"
DAMPING = ["0.6", "0.7", "0.8", "0.9", "1.0"]  # runs/s6-damping-<D>


def load_json(path):
    with open(path) as f:
        return json.load(f)


def scheduled_band(controller_path, run):
    """band/λ_i per region (pu of the IBR rating), the controller's scheduled-power limit on μ_i
    (docs/controller.md)."""
    c = load_json(controller_path)
    band = c["settings"]["scheduled_band_pu"]
    share = {r["name"]: r["ibr_share"] for r in c["regions"]}
    return {r: (band[r] if isinstance(band, dict) else band) / share[r] for r in run.regions}


class MainJob:
    """The main job's figures: name -> (caption, function drawing it from OUT)."""

    def __init__(self, out):
        self.out = out
        self._runs = {}
        self.notes = {}  # name -> extra markdown under the caption (tables)
        self.checks = {}  # name -> values for the manifest (the Bode peaks)

    def run(self, rel):
        if rel not in self._runs:
            self._runs[rel] = runs_mod.Run(os.path.join(self.out, rel))
        return self._runs[rel]

    def path(self, rel):
        return os.path.join(self.out, rel)

    # --- the figures, in the paper's order ---
    def fig2(self):
        return fig_runs.frequency_figure([self.run("fig2-2030"), self.run("fig2-pre-res")],
                                         ["2030 mix", "pre-RES mix"], tmax=30.0)

    def fig5(self):
        designs = []
        for label, stem in (("paper-problem", "primary"), ("UFLS-constrained", "primary-ufls")):
            designs.append((label, load_json(self.path(f"{stem}.json")),
                            fig_design.read_csv_columns(self.path(f"{stem}-responses.csv"))))
        return fig_design.primary_figure(designs)

    def fig6(self):
        return fig_design.reduction_figure(load_json(self.path("reduced.json")), "Western",
                                           self.path("responses/step_Western.csv"))

    def fig6_bode(self):
        data = fig_design.bode_data(load_json(self.path("model-2030.json")),
                                    load_json(self.path("reduced.json")))
        self.checks["fig6-bode"] = {
            d["name"]: {"grid_peak_error": d["grid_peak"], "grid_peak_rad_s": d["grid_peak_rad_s"],
                        "error_at_peak": d["error_at_peak"], "error_peak_rad_s": d["error_peak_rad_s"],
                        "error_hinf": d["error_hinf"], "error_bound": d["error_bound"]} for d in data}
        rows = ["| region | full → reduced states | H∞ error (AB13DD) | peak on the plot grid | at [rad/s] | bound 2Σσ |",
                "|---|---|---|---|---|---|"]
        rows += [f"| {d['name']} | {d['order_full']} → {d['order_reduced']} | {d['error_hinf']:.3e} | "
                 f"{d['grid_peak']:.3e} | {d['grid_peak_rad_s']:.3g} | {d['error_bound']:.3e} |" for d in data]
        self.notes["fig6-bode"] = "\n".join(rows)
        return fig_design.bode_figure(data)

    def fig7(self):
        return fig_runs.frequency_figure([self.run("runs/s4-central"), self.run("fig2-2030")],
                                         ["with IBR support", "without IBR support"],
                                         tmax=20.0)

    def fig8(self):
        run = self.run("runs/s4-central")
        return fig_runs.injection_figure(run, 20.0, scheduled_band(self.path("controller-ufls.json"), run))

    def fig9(self):
        run = self.run("runs/s5-central-no-primary")
        return fig_runs.no_primary_figure(run, self.run("fig2-2030"), 20.0,
                                          scheduled_band(self.path("controller-no-primary.json"), run))

    def fig10(self):
        runs = [self.run(f"runs/s6-damping-{d}") for d in DAMPING]
        fig, nadirs = fig_runs.damping_figure(runs, [float(d) for d in DAMPING], "Central", 20.0)
        deepest = min(v for _, v in nadirs)
        rows = ["| D_i [pu] | nadir [Hz] | at [s] |", "|---|---|---|"]
        rows += [f"| {d} | {v:.4f} | {t:.2f} |" for d, (t, v) in zip(DAMPING, nadirs)]
        spread = (max(v for _, v in nadirs) - deepest) / abs(deepest)
        rows.append("")
        rows.append(f"Nadir spread over the damping values: {100 * spread:.2f} % of the deepest "
                    "(paper: under 4 %).")
        self.notes["fig10"] = "\n".join(rows)
        return fig

    def fig11(self):
        return fig_runs.frequency_figure([self.run("runs/s7-multi-area")], [""], tmax=40.0)

    def fig12(self):
        return fig_runs.profile_figure(self.run("runs/s8-pseudorandom"), "Southern")

    def handover(self):  # Remark 3 hand-over (Remark 3)
        return fig_runs.handover_figure(self.run("runs/s4-central-deadband"),
                                        self.run("runs/s4-central-handover"), tmax=30.0)

    def damping_sweep(self):
        ufls = load_json(self.path("model-2030.json"))["ufls_deviation_hz"]
        return fig_study.study_figure(self.path("damping-sweep"), ufls)


CAPTIONS = {
    "fig2": "Fig. 2. Regional frequency deviations after a 0.02 pu load increase in Central, "
            "2030 mix (solid) and pre-RES mix (dashed); IBRs give no support (u = 0).",
    "fig5": "Fig. 5. Each region isolated (no tie-lines) after a 0.02 pu load increase, without "
            "IBR support (dashed) and with the optimised primary control of both designs: the "
            "paper's problem and the one with the isolated nadir at least UFLS + 0.01 Hz. A marker "
            "shows each design's nadir; a panel says when the two designs coincide.",
    "fig6": "Fig. 6. Western. Top: step response of the full model and of the balanced truncations "
            "r = 1..3 (region isolated). Bottom left: ρ(r), the ratio of eq. (61) and the ratio of "
            "squares. Bottom right: step-response RMSE against the order r.",
    "fig6-bode": "Fig. 6b. Gain of the full and of the reduced model of every region (region "
                 "isolated, input ΔP_i in pu, output Δf_i in pu), and the error gain |G_i − Ĝ_i| "
                 "with the H∞ error and its a-priori bound 2 Σ_{k>r} σ_k. Computed from model.json "
                 "and reduced.json.",
    "fig7": "Fig. 7. Regional frequency deviations after a 0.02 pu load increase in Central, with "
            "IBR support (solid: primary + MPC, the UFLS-constrained primary) and without (dashed: "
            "u = 0, the run of Fig. 2), 2030 mix. Dashed grey lines: the MPC (SCADA) instants.",
    "fig8": "Fig. 8. IBR injection in the four regions after a 0.02 pu load increase in Central: "
            "primary, MPC setpoint and total, in pu of each region's IBR rating; dotted: the "
            "scheduled band b/λ_i; dashed grey: the MPC instants.",
    "fig9": "Fig. 9. As Fig. 7 without primary control: the MPC alone (solid) and no IBR support "
            "(dashed). Below: the MPC injection of every region against its scheduled band (dotted).",
    "fig10": "Fig. 10. Frequency deviation of Central after a 0.02 pu load increase in Central "
             "with the full architecture, damping D_i of every region from 0.6 to 1.0 pu; the "
             "inset enlarges the nadirs (marked).",
    "fig11": "Fig. 11. Regional frequency deviations after a 0.02 pu load increase in Western at "
             "0 s and a 0.025 pu load increase in Eastern at 3 s (triangles), full architecture; "
             "dashed grey: the MPC instants.",
    "fig12": "Fig. 12. Regional frequency deviations under a multilevel pseudorandom load in "
             "Southern with Gaussian noise (below: the load change), full architecture; dashed "
             "grey: the MPC instants.",
    "handover": "Deadband hand-over (paper Remark 3). A 0.02 pu load increase in Central with a "
                "step deadband on primary regulation: without the hand-over (dashed) the primary "
                "output is cut as the frequency recovers into the band and the frequency "
                "re-deteriorates and fluctuates; with it (solid) the supervisor switches primary "
                "off bumplessly when every deviation is within band + margin and the MPC, "
                "predicting without primary, finishes the recovery. Middle: enlarged after 2 s "
                "with the band; below: the total IBR injection.",
    "damping-sweep": "Damping sweep (scenario 6 as a study): the worst minimum Δf over the regions "
                     "against the damping D_i of every region.",
}
ORDER = list(CAPTIONS)
RUN = ("timeseries.csv", "metrics.json")
# What each figure reads from OUT (a folder name stands for its run files).
INPUTS = {
    "fig2": ["fig2-2030/", "fig2-pre-res/"],
    "fig5": ["primary.json", "primary-responses.csv", "primary-ufls.json", "primary-ufls-responses.csv"],
    "fig6": ["reduced.json", "responses/step_Western.csv"],
    "fig6-bode": ["model-2030.json", "reduced.json"],
    "fig7": ["runs/s4-central/", "fig2-2030/"],
    "fig8": ["runs/s4-central/", "controller-ufls.json"],
    "fig9": ["runs/s5-central-no-primary/", "fig2-2030/", "controller-no-primary.json"],
    "fig10": [f"runs/s6-damping-{d}/" for d in DAMPING],
    "fig11": ["runs/s7-multi-area/"],
    "fig12": ["runs/s8-pseudorandom/"],
    "damping-sweep": ["damping-sweep/cases.csv", "model-2030.json"],
    "handover": ["runs/s4-central-deadband/", "runs/s4-central-handover/"],
}


def check_inputs(out, names):
    """Refuses (one line, exit 2) a folder that lacks a file some figure reads."""
    for name in names:
        for rel in INPUTS[name]:
            files = [rel + f for f in RUN] if rel.endswith("/") else [rel]
            for f in files:
                if not os.path.isfile(os.path.join(out, f)):
                    fail(f"{os.path.join(out, f)}: no such file (read by {name}); expected the "
                         "folder results/Makefile fills for the figures (docs/plot.md)")


def smallest(a, b):
    return b if a is None else (a if b is None else min(a, b))


# What each figure costs to draw and save (CPU seconds, KSA case, matplotlib 3.6): the workers
# are given the figures most expensive first, each to the least loaded (the longest-processing-
# time rule), which balances two workers within a few tenths of a second.
COST_S = {"fig6-bode": 1.5, "fig8": 0.9, "fig5": 0.8, "fig10": 0.65, "fig9": 0.6, "fig6": 0.6,
          "fig2": 0.55, "fig12": 0.5, "fig7": 0.4, "fig11": 0.4, "damping-sweep": 0.3,
          "handover": 0.6}


def render(job, name):
    fig = getattr(job, name.replace("-", "_"))()
    entry = style.save(fig, os.path.join(job.out, name))
    entry["caption"] = CAPTIONS[name]
    if name in job.checks:
        entry["checks"] = job.checks[name]
    return [name, entry, job.notes.get(name)]


def split(names, jobs):
    parts = [[] for _ in range(jobs)]
    load = [0.0] * jobs
    for n in sorted(names, key=lambda n: -COST_S.get(n, 1.0)):
        k = load.index(min(load))
        parts[k].append(n)
        load[k] += COST_S.get(n, 1.0)
    return [p for p in parts if p]


def render_all(job, names, jobs):
    """Renders the figures in `jobs` processes: this one and forked children (matplotlib is
    imported once, before the fork). A child sends its manifest entries back through a pipe; an
    interrupt stops the children first (their temporary files removed), then this process."""
    parts = split(names, max(1, jobs))
    children = []
    try:
        for part in parts[1:]:
            r, w = os.pipe()
            pid = os.fork()
            if pid == 0:  # the child: draw its part, send the entries, never return
                os.close(r)
                code = 0
                try:
                    data = json.dumps([render(job, n) for n in part]).encode()
                    with os.fdopen(w, "wb") as f:
                        f.write(data)
                except Interrupted as e:
                    code = 128 + e.signum
                except BaseException:  # noqa: B902  the traceback, then a failed exit code
                    import traceback
                    traceback.print_exc()
                    code = 1
                os._exit(code)
            os.close(w)
            children.append((pid, r, part))
        results = [render(job, n) for n in parts[0]]
        for pid, r, part in children:
            with os.fdopen(r, "rb") as f:
                data = f.read()
            code = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
            if code != 0:
                fail(f"drawing {', '.join(part)} failed (exit code {code})", 1)
            results += json.loads(data)
        children = []
        return results
    finally:
        for pid, _, _ in children:  # left only on an error or an interrupt
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGTERM)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)


def main_job(out, only, jobs):
    job = MainJob(out)
    names = only or ORDER
    unknown = [n for n in names if n not in CAPTIONS]
    if unknown:
        fail(f"--only {','.join(unknown)}: no such figure; expected some of {', '.join(ORDER)}")
    check_inputs(out, names)
    load_plotting()
    entries, notes = {}, {}
    for name, entry, note in render_all(job, names, jobs):
        entries[name] = entry
        if note:
            notes[name] = note
    if only:
        return
    lines = ["# Figures of the main job", "",
             "Each figure as PDF and 300-dpi PNG, drawn at its print size (3.5 in: one column, "
             "7.16 in: a page); `figures.json` lists the sizes and the smallest font.", ""]
    for name in ORDER:
        lines += [f"## {name}", "", f"![{name}]({name}.png)", "", CAPTIONS[name], ""]
        if name in notes:
            lines += [notes[name], ""]
    atomic.write_text(os.path.join(out, "figures.md"), "\n".join(lines))
    # The manifest last: it is make's target, so an interrupted run is redone.
    atomic.write_text(os.path.join(out, "figures.json"),
                      json.dumps({"schema": MANIFEST_SCHEMA, "figures": entries}, indent=1,
                                 sort_keys=True) + "\n")


def plot_runs(args):
    ext = os.path.splitext(args.output)[1].lower()
    if ext not in (".pdf", ".png", ".svg"):
        fail(f"-o {args.output}: got the extension {ext or '(none)'!r}; expected .pdf, .png or .svg")
    if args.label and len(args.label) != len(args.runs):
        fail(f"--label: got {len(args.label)} labels for {len(args.runs)} runs; expected one per run")
    loaded = []
    for folder in args.runs:
        for f in ("timeseries.csv", "metrics.json"):
            if not os.path.isfile(os.path.join(folder, f)):
                fail(f"{folder}: holds no {f}; expected a run folder of ffr simulate")
        try:
            loaded.append(runs_mod.Run(folder))
        except (ValueError, KeyError, json.JSONDecodeError) as e:
            fail(f"{folder}: cannot read the run ({type(e).__name__}: {e}); expected a run folder "
                 "of ffr simulate")
    regions = loaded[0].regions
    for folder, run in zip(args.runs[1:], loaded[1:]):
        if run.regions != regions:
            fail(f"{folder}: regions {','.join(run.regions)}; expected those of {args.runs[0]} "
                 f"({','.join(regions)}) to compare them")
    chosen = None
    if args.regions:
        chosen = args.regions.split(",")
        missing = [r for r in chosen if r not in regions]
        if missing:
            fail(f"--regions {args.regions}: {','.join(missing)} not in the run; expected some of "
                 f"{','.join(regions)}")
    if args.tmax is not None and not args.tmax > 0:
        fail(f"--tmax {args.tmax}: expected a time > 0 s")
    labels = args.label or [os.path.basename(os.path.normpath(r)) for r in args.runs]
    load_plotting()
    width = {"column": style.COLUMN_IN, "page": style.PAGE_IN, None: None}[args.width]
    fig = fig_runs.generic_figure(loaded, labels, args.tmax, chosen, width)
    style.save_as(fig, args.output)


def plot_study(args):
    load_plotting()
    for path in args.output:
        style.save_as(fig_study.study_figure(args.dir, args.ufls), path)


ANALYSIS_SCHEMA = "ffr.analysis/1"


def plot_analysis(args):
    for path in args.output:
        ext = os.path.splitext(path)[1].lower()
        if ext not in (".pdf", ".png", ".svg"):
            fail(f"-o {path}: got the extension {ext or '(none)'!r}; expected .pdf, .png or .svg")
    try:
        doc = load_json(args.file)
    except (OSError, ValueError) as e:
        fail(f"{args.file}: cannot read it ({type(e).__name__}: {e}); expected an ffr.analysis/1 "
             "file of ffr analyze")
    if not isinstance(doc, dict) or doc.get("schema") != ANALYSIS_SCHEMA:
        got = doc.get("schema") if isinstance(doc, dict) else type(doc).__name__
        fail(f"{args.file}: /schema: got {json.dumps(got)}; expected \"{ANALYSIS_SCHEMA}\" (ffr analyze)")
    load_plotting()
    for path in args.output:
        style.save_as(fig_design.analysis_figure(doc), path)


class Interrupted(BaseException):
    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def on_signal(signum, _frame):
    raise Interrupted(signum)


def main():
    # SIGINT/SIGTERM: every figure is written atomically (atomic.py removes its temporary file),
    # so an interrupt leaves each output as it was or complete; one line, exit 128 + signal.
    for sig in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, on_signal)
    try:
        run_command()
    except Interrupted as e:
        fail(f"interrupted by {signal.Signals(e.signum).name}; outputs left as they were or "
             "complete", 128 + e.signum)


def run_command():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    m = sub.add_parser("main")
    m.add_argument("out")
    m.add_argument("--only", default="")
    m.add_argument("--jobs", type=int, default=min(2, len(os.sched_getaffinity(0))),
                   help="processes drawing (default: 2, or 1 on one core)")
    r = sub.add_parser("runs")
    r.add_argument("runs", nargs="+")
    r.add_argument("-o", "--output", required=True)
    r.add_argument("--label", action="append", default=[])
    r.add_argument("--regions", default="")
    r.add_argument("--tmax", type=float, default=None)
    r.add_argument("--width", choices=["column", "page"], default=None)
    s = sub.add_parser("study")
    s.add_argument("dir")
    s.add_argument("-o", "--output", action="append", required=True, help="repeatable")
    s.add_argument("--ufls", type=float, default=-0.15)
    an = sub.add_parser("analysis")
    an.add_argument("file")
    an.add_argument("-o", "--output", action="append", required=True, help="repeatable")
    args = ap.parse_args()
    if args.command == "analysis":
        plot_analysis(args)
    elif args.command == "main":
        main_job(args.out, [n for n in args.only.split(",") if n], args.jobs)
    elif args.command == "runs":
        plot_runs(args)
    else:
        plot_study(args)


if __name__ == "__main__":
    main()
