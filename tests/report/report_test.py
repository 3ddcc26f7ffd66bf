#!/usr/bin/env python3
"""report_test.py FFR SOURCE_DIR KSA_WORK TMP: results/report.py on a fixture made by ffr itself.

KSA_WORK is the ksa_artifacts fixture (tests/cli/ksa_artifacts.sh: a copy of configs/ and the
design artifacts under results/ksa). The test makes in TMP/ksa the outputs report.py reads, as
results/Makefile makes them (build-model, the Fig. 2 runs, the closed-loop runs, reduced and
primary designs copied from the fixture), runs report.py and checks, independently of it:
- the headings are the paper's tables and figures of Sections II-V, in the paper's order;
- every "ours" cell equals the value at the file and JSON pointer (CSV: /row/column) its row
  names, re-read here, within half a unit of the last printed digit (the printed rounding);
- every "paper" cell equals results/paper_values.json at the key its row names (same tolerance);
- every difference equals ours − paper of the printed values (tolerance: the two roundings and
  the difference's own), and "matches" means equal within the paper's printed digits;
- every link target exists (repository files inside the repository) and its #anchor is a
  heading of the target;
and that the checks fail on a report with one "ours" number changed, and that a missing input
makes report.py exit 2 with one line naming it and write nothing.
The figure and table files the report links are the plot scripts' outputs; they are not made
here (the plot scripts need seconds each): empty files stand for them, named by report.FIGURES
and report.TABLES.
"""
import concurrent.futures
import csv
import json
import os
import re
import shutil
import subprocess
import sys

PAPER_ORDER = ["Fig. 1", "Table I", "Table II", "Fig. 2", "Fig. 3", "Fig. 4", "Table III",
               "Fig. 5", "Fig. 6", "Fig. 7", "Fig. 8", "Fig. 9", "Fig. 10", "Fig. 11", "Fig. 12",
               "Table IV"]  # the paper's floats of Sections III-V in its order (II has none)
RUNS = ["s4-central", "s4-central-paper-primary", "s5-central-no-primary", "s7-multi-area",
        "s8-pseudorandom"] + [f"s6-damping-{d}" for d in ("0.6", "0.7", "0.8", "0.9", "1.0")]


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"FAIL: {' '.join(cmd)} exited {p.returncode}: {p.stderr.strip()}")


def make_fixture(ffr, src, work, ksa):
    shutil.rmtree(ksa, ignore_errors=True)
    os.makedirs(os.path.join(ksa, "runs"))
    cfg = os.path.join(work, "configs")
    for f in ("reduced.json", "primary.json", "primary-ufls.json"):
        shutil.copy(os.path.join(work, "results", "ksa", f), ksa)
    jobs = [[ffr, "build-model", os.path.join(cfg, "ksa-2030.json"), "-o", os.path.join(ksa, "model-2030.json")],
            [ffr, "build-model", os.path.join(cfg, "ksa-pre-res.json"), "-o", os.path.join(ksa, "model-pre-res.json")],
            [ffr, "simulate", os.path.join(cfg, "scenarios", "fig2-ksa-2030.json"), "-q", "-o", os.path.join(ksa, "fig2-2030")],
            [ffr, "simulate", os.path.join(cfg, "scenarios", "fig2-ksa-pre-res.json"), "-q", "-o", os.path.join(ksa, "fig2-pre-res")]]
    jobs += [[ffr, "simulate", os.path.join(cfg, "scenarios", f"{r}.json"), "-q", "-o", os.path.join(ksa, "runs", r)]
             for r in RUNS]
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        list(pool.map(run, jobs))
    sys.path.insert(0, os.path.join(src, "results"))
    import report  # results/report.py: only its file-name tables
    for name in list(report.FIGURES.values()) + list(report.TABLES.values()):
        open(os.path.join(ksa, name), "w").close()


def decimals(text):
    return len(text.split(".")[1]) if "." in text else 0


def number(text):
    """The leading number of a cell ('-0.1223', '>= -0.15', '99.99 %', '+0.0218 (+15.1 %)')."""
    m = re.match(r"\s*(?:>=|<=)?\s*([+-]?\d+(?:\.\d+)?)", text)
    return (float(m.group(1)), decimals(m.group(1))) if m else None


def lookup(path, pointer):
    if path.endswith(".csv"):
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        row, col = pointer.strip("/").split("/")
        return float(rows[1 + int(row)][rows[0].index(col)])
    with open(path) as f:
        node = json.load(f)
    for part in pointer.strip("/").split("/"):
        node = node[int(part)] if isinstance(node, list) else node[part]
    return node


def slugs(path):
    out = []
    with open(path) as f:
        for line in f:
            m = re.match(r"^#+\s+(.*?)\s*$", line)
            if m:
                out.append(re.sub(r"[^\w\- ]", "", m.group(1).lower()).replace(" ", "-"))
    return out


def check(report_path, src):
    """The list of problems of a report (empty: all checks pass), and the number of cells checked."""
    text = open(report_path).read()
    folder = os.path.dirname(os.path.abspath(report_path))
    with open(os.path.join(src, "results", "paper_values.json")) as f:
        paper = json.load(f)["values"]
    bad, checked = [], 0
    labels = [m.group(1) for m in re.finditer(r"^## ((?:Fig\.|Table) [0-9IVX]+):", text, re.M)]
    if labels != PAPER_ORDER:
        bad.append(f"headings {labels}, expected {PAPER_ORDER}")
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not line.startswith("| ") or cells[0] == "quantity":
            continue
        if len(cells) != 7:  # a '|' inside a cell splits it: the row would be wrong and unchecked
            bad.append(f"table row with {len(cells)} cells: {line}")
            continue
        what, ours, pap, diff, status, frm, key = cells
        m = re.match(r"`([^`#]+)#([^`]+)`( \(inverted\))?$", frm)
        if not m:
            bad.append(f"{what}: no source ({frm})")
            continue
        value = lookup(os.path.join(folder, m.group(1)), m.group(2))
        if ours in ("yes", "no"):
            truth = bool(value) != bool(m.group(3))
            if (ours == "yes") != truth:
                bad.append(f"{what}: ours {ours}, {m.group(1)}#{m.group(2)} holds {value!r}")
        else:
            o, od = number(ours)
            # the printed rounding of the source value; 1e-12 for the binary representation
            if abs(o - float(value)) > 0.5 * 10 ** -od + 1e-12:
                bad.append(f"{what}: ours {ours}, {m.group(1)}#{m.group(2)} holds {value!r}")
        checked += 1
        km = re.match(r"`([^`]+)`$", key)
        if not km:
            continue
        pv = paper[km.group(1)]["value"]
        if pap in ("yes", "no"):
            if (pap == "yes") != bool(pv):
                bad.append(f"{what}: paper {pap}, paper_values {km.group(1)} = {pv!r}")
            if status in ("matches", "**differs**") and (status == "matches") != (ours == pap):
                bad.append(f"{what}: status {status} for ours {ours}, paper {pap}")
            continue
        p, pd = number(pap)
        if abs(p - pv) > 0.5 * 10 ** -pd + 1e-12:
            bad.append(f"{what}: paper {pap}, paper_values {km.group(1)} = {pv!r}")
        scale = 100.0 if "(ours × 100)" in diff else 1.0  # ρ: a fraction against a percentage
        d, dd = number(diff)
        o, od = number(ours)
        tol = scale * 0.5 * 10 ** -od + 0.5 * 10 ** -pd + 0.5 * 10 ** -dd + 1e-12
        if abs(d - (scale * o - p)) > tol:
            bad.append(f"{what}: difference {diff}, ours − paper = {scale * o - p}")
        if status in ("matches", "**differs**"):
            same = abs(scale * float(value) - pv) <= 0.5 * 10 ** -pd + 1e-12
            if same != (status == "matches"):
                bad.append(f"{what}: status {status}, but |ours − paper| = {abs(scale * float(value) - pv)}")
        checked += 1
    for m in re.finditer(r"\]\(([^)\s]+)\)", text):
        target, _, anchor = m.group(1).partition("#")
        path = os.path.normpath(os.path.join(folder, target))
        if not os.path.exists(path):
            bad.append(f"link {m.group(1)}: no such file")
            continue
        if not (path.startswith(os.path.abspath(src) + os.sep) or path.startswith(folder + os.sep)):
            bad.append(f"link {m.group(1)}: outside the repository and the output folder")
        if anchor and anchor not in slugs(path):
            bad.append(f"link {m.group(1)}: no heading with anchor #{anchor}")
        checked += 1
    return bad, checked


def main():
    if len(sys.argv) != 5:
        print("usage: report_test.py FFR SOURCE_DIR KSA_WORK TMP", file=sys.stderr)
        return 2
    ffr, src, work, tmp = (os.path.abspath(a) for a in sys.argv[1:])
    ksa = os.path.join(tmp, "ksa")
    make_fixture(ffr, src, work, ksa)
    script = os.path.join(src, "results", "report.py")
    out = os.path.join(ksa, "report.md")
    run([sys.executable, script, ksa])
    bad, checked = check(out, src)
    # The report compares well over a hundred quantities and links: far fewer means rows were lost.
    if checked < 150:
        bad.append(f"only {checked} cells and links checked")
    for b in bad:
        print("FAIL:", b)

    # The checks must catch a changed "ours" number (here the s4 Central nadir, first digit).
    text = open(out).read()
    tampered = os.path.join(ksa, "tampered.md")
    row = re.search(r"^\| min Δf Central \[Hz\] \| (-0\.\d+) \|", text, re.M)
    if row is None:
        print("FAIL: no s4 Central nadir row to tamper with")
        return 1
    changed = f"{float(row.group(1)) - 0.1:.4f}"
    with open(tampered, "w") as f:
        f.write(text.replace(row.group(0), row.group(0).replace(row.group(1), changed), 1))
    if not any("min Δf Central [Hz]: ours" in b for b in check(tampered, src)[0]):
        print("FAIL: a changed ours value passed the checks")
        bad.append("tamper")

    # A missing input: exit 2, one line naming the file, no report written.
    os.remove(os.path.join(ksa, "runs", "s8-pseudorandom", "metrics.json"))
    missing_out = os.path.join(ksa, "missing.md")
    p = subprocess.run([sys.executable, script, ksa, "--out", missing_out], capture_output=True, text=True)
    lines = p.stderr.strip().splitlines()
    if p.returncode != 2 or len(lines) != 1 or "s8-pseudorandom/metrics.json" not in lines[0] \
            or os.path.exists(missing_out):
        print(f"FAIL: missing input: exit {p.returncode}, stderr {p.stderr!r}, "
              f"report written: {os.path.exists(missing_out)}")
        bad.append("missing")
    print(f"{checked} cells and links checked; {len(bad)} problems")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
