#!/usr/bin/env python3
"""module_test.py FFR SOURCE_DIR KSA_WORK WORK: the Python module (docs/python.md), imported from
the build tree (PYTHONPATH=build/python, set by CTest), against the command line.

1. build_model on the KSA grid equals `ffr build-model`'s model.json: A, B_disturbance, B_ibr and
   C within MODEL_REL_TOL, every other field exactly; a dict input gives the same model.
2. simulate on scenario 4 with the fixture's artifacts (tests/cli/ksa_artifacts.sh) reproduces
   the recorded answer tests/data/answers/s4-central.metrics.json under its tolerance table
   (tests/cli/compare_json.py, as cli.simulate.s4-central); its time series are the run's
   timeseries.csv, and the minimum of df_Central_hz is the metrics' min_deviation_hz.
3. The chain on dicts, on the corpus's small grid: reduce_model -> design_primary ->
   design_controller -> simulate, each stage fed the previous one's dict, equals the command
   line's chain on files (every matrix within MODEL_REL_TOL, the metrics exactly but for paths).
4. Bad input raises ffr.InputError (a ValueError) with the message the command line prints.
5. Large sparse matrices ("encoding": "coo", lib/io/json_matrix.hpp) on a 16-region make-grid
   ring: build_model's A is an ffr.SparseArray equal to the entries model.json stores, and is
   written back as the same entries; reduce_model's sparse dict passes to design_controller (its
   payload hash holds through the round trip).
"""
import json
import os
import pathlib
import subprocess
import sys
import tempfile

import numpy as np

import ffr

# The module and the command line run the same library code on the same input; the only other
# step is the JSON text round trip (shortest round-trip decimal both ways: exact). A difference
# beyond a few ulps would be a different code path.
MODEL_REL_TOL = 1e-14
# timeseries.csv holds 10 significant digits (lib/closedloop/run_output.cpp); metrics.json 17.
CSV_REL_TOL = 1e-9

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def close(a, b, what):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ok = a.shape == b.shape and bool(np.all(np.abs(a - b) <= MODEL_REL_TOL * max(1.0, np.max(np.abs(b), initial=0.0))))
    check(ok, f"{what}: shapes {a.shape} {b.shape}, max |diff| "
              f"{np.max(np.abs(a - b)) if a.shape == b.shape else 'n/a'}")


def plain(v):
    return json.loads(ffr.to_json(v))


def main():
    ffr_exe, src, ksa, work = sys.argv[1], pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3]), pathlib.Path(sys.argv[4])
    work.mkdir(parents=True, exist_ok=True)
    check(issubclass(ffr.InputError, ValueError), "ffr.InputError is a ValueError")
    check(pathlib.Path(ffr._ffr.__file__).resolve().is_relative_to(pathlib.Path(os.environ["PYTHONPATH"]).resolve()),
          f"ffr._ffr is the build tree's ({ffr._ffr.__file__})")

    # 1. build_model against build-model.
    grid = src / "configs/ksa-2030.json"
    cli_model = work / "ksa.model.json"
    subprocess.run([ffr_exe, "build-model", str(grid), "-q", "-o", str(cli_model)], check=True)
    want = json.loads(cli_model.read_text())
    got = ffr.build_model(str(grid))
    for k in ("A", "B_disturbance", "B_ibr", "C"):
        check(isinstance(got[k], np.ndarray) and got[k].dtype == float, f"model {k} is a numpy array")
        close(got[k], want[k], f"model {k}")
    rest = {k: v for k, v in plain(got).items() if k not in ("A", "B_disturbance", "B_ibr", "C")}
    check(rest == {k: v for k, v in want.items() if k not in ("A", "B_disturbance", "B_ibr", "C")},
          "model: every other field as build-model writes it")
    check(got["A"].shape == (42, 42), f"KSA model has 42 states (got {got['A'].shape})")
    from_dict = ffr.build_model(json.loads(grid.read_text()))
    close(from_dict["A"], got["A"], "model from a dict: A")

    # 2. simulate s4 on the fixture's artifacts against the recorded answer.
    scenario = ksa / "configs/scenarios/s4-central.json"
    run = ffr.simulate(str(scenario), output_dir=str(work / "s4"))
    metrics_file = work / "s4.metrics.json"
    metrics_file.write_text(json.dumps(run["metrics"]))
    cmp = subprocess.run([sys.executable, str(src / "tests/cli/compare_json.py"), str(metrics_file),
                          str(src / "tests/data/answers/s4-central.metrics.json"),
                          "--table", str(src / "tests/data/answers/tolerances.json")],
                         capture_output=True, text=True)
    check(cmp.returncode == 0, f"s4 metrics reproduce the answer: {cmp.stdout}{cmp.stderr}")
    t, df = run["t"], run["timeseries"].get("df_Central_hz")
    check(isinstance(t, np.ndarray) and t[0] == 0.0 and abs(t[-1] - 60.0) < 1e-9,
          "s4 time series from 0 to 60 s")
    csv_rows = (work / "s4/timeseries.csv").read_text().strip().split("\n")
    check(df is not None and len(df) == len(csv_rows) - 1, "df_Central_hz has a sample per CSV row")
    central = next(r for r in run["metrics"]["regions"] if r["name"] == "Central")
    # The metrics' minimum is taken on the same output grid the CSV holds, written with 17 digits.
    check(df is not None and abs(float(np.min(df)) - central["min_deviation_hz"]) <= CSV_REL_TOL * abs(central["min_deviation_hz"]),
          f"min(df_Central_hz) = {np.min(df) if df is not None else None} is the metrics' {central['min_deviation_hz']}")
    check(run["mpc_log"] is not None and len(run["mpc_log"]) > 0, "s4 has an MPC log")

    # 3. The chain on dicts against the command line's chain on files, on the small grid.
    m = src / "tests/data/malformed"
    small = str(m / "grid-ok.json")
    mpc = str(src / "configs/mpc/generic.json")
    cli = work / "cli"
    cli.mkdir(exist_ok=True)
    for cmd in (["reduce-model", small, "-q", "-o", str(cli / "reduced.json")],
                ["design-primary", small, "--starts", "4", "-q", "-o", str(cli / "primary.json")],
                ["design-controller", "--reduced", str(cli / "reduced.json"), "--primary", str(cli / "primary.json"),
                 "--mpc", mpc, "--no-reference-solve", "--inline-qp", "-q", "-o", str(cli / "controller.json")]):  # a dict holds the QP inline
        subprocess.run([ffr_exe] + cmd, check=True)
    # A grid given as a dict is hashed as the text the module writes for it: the designs made
    # from one dict belong together (and the run is given the same dict as its grid).
    grid_doc = json.loads((m / "grid-ok.json").read_text())
    reduced = ffr.reduce_model(grid_doc)
    primary = ffr.design_primary(grid_doc, starts=4)
    controller = ffr.design_controller(reduced, primary, json.loads(pathlib.Path(mpc).read_text()),
                                       reference_solve=False)
    for name, got_doc in (("reduced", reduced), ("primary", primary), ("controller", controller)):
        want_doc = json.loads((cli / f"{name}.json").read_text())
        compare_docs(plain(got_doc), want_doc, name, "")
    check(isinstance(controller["qp"]["H"], ffr.PackedArray), "the controller's packed H is a numpy array")
    scenario_doc = json.loads((m / "controller/scenario.template").read_text())
    scenario_doc["grid"] = small
    scenario_doc["control"]["primary"] = str(cli / "primary.json")
    scenario_doc["control"]["controller"] = str(cli / "controller.json")
    (cli / "scenario.json").write_text(json.dumps(scenario_doc))
    subprocess.run([ffr_exe, "simulate", str(cli / "scenario.json"), "-q", "-o", str(cli / "run")], check=True)
    py_run = ffr.simulate(scenario_doc, primary=primary, controller=controller, grid=grid_doc)
    want_metrics = json.loads((cli / "run/metrics.json").read_text())
    got_metrics = py_run["metrics"]
    for doc in (want_metrics, got_metrics):  # the files' names and hashes differ (temporary copies)
        doc.pop("artifacts", None)
        doc.pop("scenario", None)
        doc["grid"].pop("file", None)
        doc["grid"].pop("hash_sha256", None)
    check(got_metrics == want_metrics, "the dict chain's run has the command line's metrics")
    want_csv = np.loadtxt(cli / "run/timeseries.csv", delimiter=",", skiprows=1)
    got_cols = np.column_stack([py_run["timeseries"][c] for c in py_run["timeseries"]])
    close(got_cols, want_csv, "the dict chain's time series")

    # 4. Errors: the command line's message, as an ffr.InputError.
    bad = "grid/07-inertia-zero.json"
    expected = (m / "grid/07-inertia-zero.expected").read_text().strip().split("\n")[0]
    cwd = os.getcwd()
    os.chdir(m)
    try:
        ffr.build_model(bad)
        check(False, f"build_model({bad}) raised nothing")
    except ffr.InputError as e:
        msg = "error: " + str(e)
        cmp = subprocess.run([sys.executable, str(src / "tests/cli/compare_message.py"), msg, expected],
                             capture_output=True, text=True)
        check(cmp.returncode == 0, f"build_model({bad}) message {msg!r} is {expected!r}")
    finally:
        os.chdir(cwd)
    try:
        ffr.simulate({"schema": "ffr.scenario/1", "name": "x", "grid": small, "duration_s": -1})
        check(False, "a dict scenario with duration_s -1 raised nothing")
    except ValueError as e:
        check(str(e) == "<scenario dict>: /duration_s: got -1; expected a number in (0, 1e+06] (s)",
              f"duration_s -1 in a dict: the message names the dict: {e}")

    # 5. Sparse matrices: stored by their nonzero entries, read as dense numpy arrays, written back
    # the same (exactly: the values are decimal text that round-trips).
    ring = work / "ring16.json"
    subprocess.run([ffr_exe, "make-grid", "--regions", "16", "--topology", "ring", "--seed", "1", "-q",
                    "-o", str(ring)], check=True)
    ring_model = work / "ring16.model.json"
    subprocess.run([ffr_exe, "build-model", str(ring), "-q", "-o", str(ring_model)], check=True)
    want = json.loads(ring_model.read_text())
    check(want["A"].get("encoding") == "coo", "a 16-region model's A is stored by its nonzero entries")
    got = ffr.build_model(str(ring))
    check(isinstance(got["A"], ffr.SparseArray), "... and read as an ffr.SparseArray")
    dense = np.zeros((want["A"]["rows"], want["A"]["cols"]))
    dense[want["A"]["row"], want["A"]["col"]] = want["A"]["value"]
    check(np.array_equal(np.asarray(got["A"]), dense), "the SparseArray holds the stored entries, exactly")
    check(plain(got)["A"] == want["A"], "... and to_json writes back the very same entries")
    ring_reduced = ffr.reduce_model(str(ring))
    ring_primary = ffr.design_primary(str(ring), starts=2)
    check(isinstance(ring_reduced["A"], ffr.SparseArray), "a 16-region reduced A is an ffr.SparseArray")
    ring_ctl = ffr.design_controller(ring_reduced, ring_primary, json.loads(pathlib.Path(mpc).read_text()),
                                     reference_solve=False)  # the reduced artifact's hash held
    check(ring_ctl["prediction"]["Phi"].shape[0] > 64, "the 16-region controller was designed")

    if failures:
        print(f"{len(failures)} failures")
        return 1
    print("python module tests passed")
    return 0


def compare_docs(got, want, name, ptr):
    """Matrices (lists of rows, packed) within MODEL_REL_TOL, everything else exactly; paths and
    their hashes are not compared (the module's inputs are temporary files)."""
    if ptr.endswith("/source") or ptr.endswith("/time_s") or ptr.endswith("/payload_hash_sha256"):
        return
    if isinstance(want, dict) and want.get("encoding") == "base64-f64le-rowmajor":
        check(got == want, f"{name}{ptr}: the packed matrix, bit for bit")
        return
    if isinstance(want, list) and want and all(isinstance(r, list) for r in want) and \
            all(isinstance(x, (int, float)) for r in want for x in r):
        close(got, want, f"{name}{ptr}")
        return
    if isinstance(want, dict):
        check(isinstance(got, dict) and set(got) == set(want), f"{name}{ptr}: keys {sorted(set(got) ^ set(want)) if isinstance(got, dict) else got}")
        if isinstance(got, dict):
            for k in want:
                if k in got:
                    compare_docs(got[k], want[k], name, f"{ptr}/{k}")
        return
    if isinstance(want, list):
        check(isinstance(got, list) and len(got) == len(want), f"{name}{ptr}: length")
        if isinstance(got, list):
            for i, (g, w) in enumerate(zip(got, want)):
                compare_docs(g, w, name, f"{ptr}/{i}")
        return
    check(got == want, f"{name}{ptr}: {got!r} != {want!r}")


if __name__ == "__main__":
    sys.exit(main())
