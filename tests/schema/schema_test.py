#!/usr/bin/env python3
"""schema_test.py FFR SOURCE_DIR WORK_DIR: the JSON Schemas of docs/schema/ (draft 2020-12) against
what ffr reads and writes (docs/schema/README.md).

1. Every schema is a valid draft 2020-12 schema, and every file kind ("schema" value) of configs/
   and of the pipeline's artifacts has one.
2. Every committed config under configs/ (and the test grids and scenarios) validates.
3. Every artifact kind, made here by ffr on the small test grid (model, reduced, primary,
   controller, an open- and a closed-loop run's metrics, a study's plan and summary, an
   assessment report), validates.
4. "$schema" (what an editor uses) is accepted at the top of an input file, and refused below it
   and as a non-string, with exit code 2.
5. The malformed-input corpus (tests/data/malformed/): each file is either not JSON (RFC 8259:
   truncated, a duplicate key, NaN: no schema can judge it), rejected by the schema, or accepted
   by it (an error only ffr can see: a region the grid lacks, min > max, a stale hash). Every file
   has its .expected refusal, which its malformed.* CTest test checks (exit code 2 and that
   message). The files the schemas accept are listed below (SCHEMA_ACCEPTS): a schema that
   becomes weaker or stronger, or a new corpus file, fails here until the list says so.

Uses /usr/bin/python3's jsonschema (Debian python3-jsonschema, 4.10: RefResolver).
"""
import json
import os
import pathlib
import shutil
import subprocess
import sys

from jsonschema import Draft202012Validator, RefResolver

# Corpus files that are valid JSON and pass their schema: refused by ffr for a reason a schema
# cannot state (cross-field, cross-file or numerical checks). Everything else the schema rejects.
SCHEMA_ACCEPTS = {
    # grid: names that must exist / be unique, connectivity, f0-relative thresholds, physics
    "grid/11-tie-unknown-region", "grid/12-tie-to-itself", "grid/13-duplicate-region",
    "grid/14-duplicate-tie-name", "grid/15-not-connected", "grid/17-parameter-set-wrong-model",
    "grid/18-unknown-parameter-set", "grid/21-ufls-above-f0", "grid/22-region-without-inertia",
    "grid/33-duplicate-unit-name", "grid/36-region-without-frequency-response",
    "grid/52-over-frequency-below-f0", "grid/53-recovery-band-beyond-ufls",
    "grid/58-region-column-clash", "grid/59-tie-column-clash",
    # scenario: regions of the grid, times within duration_s, sample counts, totals, grid edits
    "scenario/01-event-unknown-region", "scenario/02-event-after-end", "scenario/04-grid-missing",
    "scenario/09-too-many-samples", "scenario/10-too-long-for-default-step",
    "scenario/19-events-add-up-enormous", "scenario/20-events-add-up-over-time",
    "scenario/21-events-and-pseudorandom-add-up", "scenario/22-grid-set-index-enormous",
    "scenario/23-grid-set-value-out-of-range", "scenario/24-grid-set-capacity-denormal",
    "scenario/25-grid-set-removes-tie-lines",
    # scenario: the deadband's rules that span keys (hysteresis with a band, primary, zoh), the
    # hand-over without a deadband
    "scenario/26-deadband-without-hysteresis", "scenario/29-deadband-without-primary",
    "scenario/30-deadband-with-cvode", "scenario/31-handover-without-deadband",
    # primary design settings: min <= max, regions of the grid
    "primary/02-bounds-min-above-max", "primary/12-reference-unknown-region",
    # reduction settings: regions of the grid
    "reduction/08-region-order-unknown-region",
    # MPC settings: applied_steps < horizon_steps, one entry per region of the model
    "mpc/03-applied-not-below-horizon", "mpc/04-q-missing-region", "mpc/05-q-unknown-region",
    # study: product of the axes, files, pointers that name fields of the files, regions
    "study/08-sweep-product-enormous", "study/12-scenario-missing",
    "study/15-sweep-pointer-not-a-field", "study/16-region-unknown",
    "study/20-sweep-pointer-index-enormous", "study/21-sweep-grid-pointer-index-enormous",
    "study/22-sweep-grid-pointer-not-a-field", "study/23-axis-name-not-a-column",
    # reduced.json: matrix shapes and sizes that must agree, the payload hash (an in-range edit)
    "reduced/07-a-ragged", "reduced/11-state-names-short", "reduced/13-b-ibr-wrong-shape",
    "reduced/17-a-entry-edited",
    # primary.json: an in-range edit
    "primary-artifact/14-gamma-edited",
    # controller.json: sizes, detectability, stability, order, bounds, hashes, in-range edits
    "controller/09-h-data-short", "controller/14-regions-reordered",
    "controller/16-observer-gain-ragged", "controller/18-rocof-window-beyond-horizon",
    "controller/19-applied-steps-at-horizon", "controller/20-observer-gain-x1000",
    "controller/21-qp-h-entry-edited", "controller/22-qp-lower-plus-inf",
    "controller/23-qp-upper-minus-inf",
}
# At least this many corpus files must be rejected by their schema (the schemas are meant to
# catch every error of form: type, range, enum, unknown key, missing key); 135 when written.
MIN_SCHEMA_REJECTS = 135

# Corpus folder -> the schema its files are checked against; the patched artifacts' bases.
CORPUS = {
    "grid": "grid", "scenario": "scenario", "primary": "primary-design", "reduction": "reduction",
    "mpc": "mpc", "study": "study", "reduced": "reduced", "primary-artifact": "primary",
    "controller": "controller",
}
PATCH_BASE = {"reduced": "ok.reduced.json", "primary-artifact": "ok.primary.json",
              "controller": "inline.controller.json"}  # the corpus edits the QP in the JSON

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def strict_load(path):
    """RFC 8259 JSON: no NaN/Infinity, no duplicate keys (ffr refuses both); None if not JSON."""
    def pairs(items):
        keys = [k for k, _ in items]
        if len(keys) != len(set(keys)):
            raise ValueError("duplicate key")
        return dict(items)

    def constant(name):
        raise ValueError(name)

    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f, object_pairs_hook=pairs, parse_constant=constant)
    except (ValueError, RecursionError, UnicodeDecodeError):
        return None


class Schemas:
    def __init__(self, folder):
        self.folder = folder.resolve()
        self.store = {}
        self.by_kind = {}
        for p in sorted(self.folder.glob("*.schema.json")):
            s = json.loads(p.read_text())
            check(s.get("$schema") == "https://json-schema.org/draft/2020-12/schema",
                  f"{p.name}: $schema is draft 2020-12")
            try:
                Draft202012Validator.check_schema(s)
            except Exception as e:  # SchemaError: the schema itself is invalid
                check(False, f"{p.name} is not a valid draft 2020-12 schema: {e}")
            self.store[p.as_uri()] = s
            kind = s.get("properties", {}).get("schema", {}).get("const")
            if kind:
                self.by_kind[kind] = p.name
        self.names = {p.name for p in self.folder.glob("*.schema.json")}

    def validator(self, name):
        uri = (self.folder / name).as_uri()
        s = self.store[uri]
        return Draft202012Validator(s, resolver=RefResolver(uri, s, store=self.store))

    def errors(self, name, doc):
        return sorted(self.validator(name).iter_errors(doc), key=lambda e: list(e.absolute_path))


def describe(errors):
    e = errors[0]
    return "/" + "/".join(map(str, e.absolute_path)) + ": " + e.message[:160]


def validate_file(schemas, path, expect_kind=None):
    doc = strict_load(path)
    check(doc is not None, f"{path} is valid JSON")
    if doc is None:
        return
    kind = doc.get("schema") if isinstance(doc, dict) else None
    if expect_kind:
        check(kind == expect_kind, f"{path}: schema {kind!r} is {expect_kind!r}")
    name = schemas.by_kind.get(kind)
    check(name is not None, f"{path}: kind {kind!r} has a schema in docs/schema/")
    if name is None:
        return
    errs = schemas.errors(name, doc)
    check(not errs, f"{path} validates against {name}" + (f" ({describe(errs)})" if errs else ""))
    return name


def run(cmd, cwd, expect_rc=0):
    p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    check(p.returncode == expect_rc,
          f"{' '.join(map(str, cmd))}: exit {p.returncode}, expected {expect_rc} ({p.stderr.strip()[:300]})")
    return p


def main():
    ffr = os.path.abspath(sys.argv[1]) if os.sep in sys.argv[1] else sys.argv[1]
    src, work = pathlib.Path(sys.argv[2]).resolve(), pathlib.Path(sys.argv[3]).resolve()
    schemas = Schemas(src / "docs/schema")
    print(f"{len(schemas.store)} schemas; kinds: {', '.join(sorted(schemas.by_kind))}")

    # 2. Committed configs.
    configs = sorted((src / "configs").rglob("*.json"))
    check(len(configs) >= 30, f"configs/ has its {len(configs)} files")
    used = set()
    for p in configs + [src / "tests/data/ring3-hydro.json", src / "tests/data/malformed/grid-ok.json",
                        src / "tests/data/malformed/scenario-ok.json"]:
        used.add(validate_file(schemas, p))
    print(f"{len(configs)} configs validate")

    # 3. Artifacts, made on the small grid of the corpus (as fixture.mpc-artifacts makes them).
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    m = src / "tests/data/malformed"
    shutil.copy(m / "grid-ok.json", work / "grid-ok.json")
    shutil.copy(m / "scenario-ok.json", work / "ol.scenario.json")
    run([ffr, "build-model", src / "configs/ksa-2030.json", "-q", "-o", "ksa.model.json"], work)
    run([ffr, "reduce-model", "grid-ok.json", "-q", "-o", "ok.reduced.json"], work)
    run([ffr, "design-primary", "grid-ok.json", "-q", "-o", "ok.primary.json"], work)
    run([ffr, "design-controller", "--reduced", "ok.reduced.json", "--primary", "ok.primary.json",
         "--mpc", src / "configs/mpc/generic.json", "--no-reference-solve", "-q",
         "-o", "ok.controller.json"], work)
    # The same controller with its QP inline (--inline-qp), the malformed corpus's base.
    run([ffr, "design-controller", "--reduced", "ok.reduced.json", "--primary", "ok.primary.json",
         "--mpc", src / "configs/mpc/generic.json", "--no-reference-solve", "--inline-qp", "-q",
         "-o", "inline.controller.json"], work)
    template = (m / "controller/scenario.template").read_text()
    (work / "cl.scenario.json").write_text(
        template.replace("@OUT@", "ok.controller.json").replace("../", ""))
    run([ffr, "simulate", "ol.scenario.json", "-q", "-o", "run-ol"], work)
    run([ffr, "simulate", "cl.scenario.json", "-q", "-o", "run-cl"], work)
    (work / "tiny.study.json").write_text(json.dumps({
        "schema": "ffr.study/1", "name": "tiny",
        "variants": [{"name": "open", "scenario": "ol.scenario.json"}],
        "sweep": {"axes": [{"name": "damping", "grid": ["/regions/0/damping_pu"], "values": [0.5, 1.0]}]}}))
    run([ffr, "study", "run", "tiny.study.json", "-q", "-o", "study"], work)
    (work / "tiny.assessment.json").write_text(json.dumps({
        "schema": "ffr.assessment/1", "name": "tiny", "grid": "grid-ok.json",
        "primary": "ok.primary.json", "controller": "ok.controller.json",
        "variants": ["full"], "incidents": ["North"], "duration_s": 960}))
    run([ffr, "assess", "tiny.assessment.json", "-q", "-o", "assess"], work)
    artifacts = {
        "ksa.model.json": "ffr.model/1", "ok.reduced.json": "ffr.reduced/1",
        "ok.primary.json": "ffr.primary/1", "ok.controller.json": "ffr.controller/1",
        "inline.controller.json": "ffr.controller/1",
        "run-ol/metrics.json": "ffr.metrics/1", "run-cl/metrics.json": "ffr.metrics/1",
        "study/plan.json": "ffr.study-plan/1", "study/summary.json": "ffr.study-summary/1",
        "assess/assessment.json": "ffr.assessment-report/1",
        "tiny.study.json": "ffr.study/1", "tiny.assessment.json": "ffr.assessment/1",
        "cl.scenario.json": "ffr.scenario/1",
    }
    for rel, kind in artifacts.items():
        if (work / rel).exists():
            used.add(validate_file(schemas, work / rel, kind))
        else:
            check(False, f"{rel} was written")
    unused = schemas.names - used - {"common.schema.json"}
    check(not unused, f"every schema validated some file (unused: {sorted(unused)})")

    # 4. "$schema" in input files.
    grid = json.loads((m / "grid-ok.json").read_text())
    with_schema = {"$schema": "../../docs/schema/grid.schema.json", **grid}
    (work / "grid-schema.json").write_text(json.dumps(with_schema))
    check(not schemas.errors("grid.schema.json", with_schema), "a grid with \"$schema\" validates")
    run([ffr, "build-model", "grid-schema.json", "-q", "-o", "grid-schema.model.json"], work)
    run([ffr, "build-model", "grid-ok.json", "-q", "-o", "grid-plain.model.json"], work)
    if (work / "grid-schema.model.json").exists():
        a = json.loads((work / "grid-schema.model.json").read_text())
        b = json.loads((work / "grid-plain.model.json").read_text())
        check(all(a[k] == b[k] for k in ("A", "B_disturbance", "B_ibr", "C")),
              "the grid with \"$schema\" gives the same model")
    mpc = json.loads((src / "configs/mpc/generic.json").read_text())
    (work / "mpc-schema.json").write_text(json.dumps({"$schema": "mpc.schema.json", **mpc}))
    run([ffr, "design-controller", "--reduced", "ok.reduced.json", "--primary", "ok.primary.json",
         "--mpc", "mpc-schema.json", "--no-reference-solve", "-q", "-o", "mpc-schema.controller.json"], work)
    nested = json.loads(json.dumps(grid))
    nested["regions"][0]["$schema"] = "grid.schema.json"
    (work / "grid-nested-schema.json").write_text(json.dumps(nested))
    p = run([ffr, "build-model", "grid-nested-schema.json", "-q", "-o", "x.json"], work, 2)
    check("/regions/0/$schema: unknown key" in p.stderr, f"nested \"$schema\" refused by name: {p.stderr.strip()}")
    check(bool(schemas.errors("grid.schema.json", nested)), "nested \"$schema\" rejected by the schema")
    (work / "grid-number-schema.json").write_text(json.dumps({"$schema": 7, **grid}))
    p = run([ffr, "build-model", "grid-number-schema.json", "-q", "-o", "x.json"], work, 2)
    check("/$schema: got 7; expected a string" in p.stderr, f"non-string \"$schema\" refused: {p.stderr.strip()}")
    check(not (work / "x.json").exists(), "a refused grid writes nothing")

    # 5. The malformed corpus.
    accepted, rejected, not_json = [], [], []
    sys.path.insert(0, str(src / "tests/cli"))
    import corrupt  # tests/cli/corrupt.py: makes each patched copy as the malformed.* tests do
    (work / "corrupt").mkdir()
    for folder, schema_name in CORPUS.items():
        d = m / folder
        files = sorted(d.glob("*.patch")) if folder in PATCH_BASE else sorted(d.glob("*.json"))
        check(len(files) > 0, f"corpus {folder}/ has files")
        for f in files:
            case = f"{folder}/{f.stem}"
            check((d / (f.stem + ".expected")).is_file(), f"{case} has its .expected refusal")
            path = f
            if folder in PATCH_BASE:
                path = work / "corrupt" / f"{folder}-{f.stem}.json"
                sys.argv = ["corrupt.py", str(work / PATCH_BASE[folder]), str(f), str(path)]
                corrupt.main()
            doc = strict_load(path)
            if doc is None:
                not_json.append(case)
                continue
            errs = schemas.errors(schema_name + ".schema.json", doc)
            (rejected if errs else accepted).append(case)
            if errs:
                print(f"  rejected {case}: {describe(errs)}")
    print(f"corpus: {len(rejected)} rejected by their schema, {len(accepted)} accepted "
          f"(semantic errors), {len(not_json)} not JSON")
    for c in sorted(set(accepted) - SCHEMA_ACCEPTS):
        check(False, f"{c}: accepted by its schema but not listed in SCHEMA_ACCEPTS")
    for c in sorted(SCHEMA_ACCEPTS - set(accepted)):
        check(False, f"{c}: listed in SCHEMA_ACCEPTS but " +
              ("rejected by its schema" if c in rejected else "not JSON" if c in not_json else "not in the corpus"))
    check(len(rejected) >= MIN_SCHEMA_REJECTS,
          f"at least {MIN_SCHEMA_REJECTS} corpus files rejected by their schema (got {len(rejected)})")

    if failures:
        print(f"{len(failures)} failures")
        return 1
    print("schema tests passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
