#!/usr/bin/python3
"""check_export.py MAT DIR: scipy.io.loadmat reads the file `ffr export` wrote
(tests/export/export_test.sh) and every exported quantity is compared with the JSON artifacts and
run files in DIR (read with json, csv and numpy); the time series' column names are checked to be
MATLAB identifiers and numpy field names; timeseries.npy (numpy.load) is checked against the CSV.
Exit 0 if all agree, 1 with one line per difference.

Tolerances:
  EXACT = 0: Python parses JSON numbers correctly rounded, as ffr does, so the .mat holds the
    very same doubles.
  CSV_REL = 5e-10: timeseries.npy holds full doubles, timeseries.csv 10 significant digits (%.10g
    rounds to within half a unit of the 10th digit), relative to each value.
  ROUND_REL = 1e-14: K_eff and M_eff, which the export computes from θ and primary.json records,
    the same formula rounded in another order.
  SOLVE_REL = 1e-9: an oracle recomputed by a linear solve (the QP's H has a condition number of
    about 1e5), relative to the largest entry.
"""
import base64
import csv
import json
import os
import re
import sys

import numpy as np
import scipy.io

EXACT, ROUND_REL, CSV_REL, SOLVE_REL = 0.0, 1e-14, 5e-10, 1e-9
IDENT = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,62}$")  # a MATLAB identifier (namelengthmax 63)
errors = []


def near(what, got, want, tol):
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    if got.shape != want.shape:
        errors.append(f"{what}: shape {got.shape}, expected {want.shape}")
        return
    if got.size == 0:
        return
    err = np.max(np.abs(got - want)) / max(1.0, np.max(np.abs(want)))
    if not err <= tol:
        errors.append(f"{what}: relative difference {err:.3g} > {tol:.3g}")


SIDECAR = None  # the controller's binary sidecar (docs/controller.md), read in main


def packed(x):
    if isinstance(x, dict) and "offset_bytes" in x:
        n = x["rows"] * x["cols"]
        return np.frombuffer(SIDECAR, "<f8", n, offset=x["offset_bytes"]).reshape(x["rows"], x["cols"])
    if isinstance(x, dict):
        return np.frombuffer(base64.b64decode(x["data"]), "<f8").reshape(x["rows"], x["cols"])
    return np.array(x, dtype=float)


def main():
    mat, base = sys.argv[1], sys.argv[2]
    S = scipy.io.loadmat(mat, simplify_cells=True)
    rd = lambda f: json.load(open(os.path.join(base, f)))
    names = sorted(k for k in S if not k.startswith("__"))
    if names != ["controller", "model", "primary", "reduced", "run", "run_2"]:
        errors.append(f"variables {names}")

    m, M = rd("model.json"), S["model"]
    for k in ("A", "B_disturbance", "B_ibr", "C"):
        near(f"model.{k}", M[k], m[k], EXACT)
    near("model.B", M["B"], np.hstack([m["B_disturbance"], m["B_ibr"]]), EXACT)
    if list(M["state_names"]) != m["state_names"]:
        errors.append("model.state_names differ")

    r, R = rd("reduced.json"), S["reduced"]
    near("reduced.A", R["A"], r["A"], EXACT)
    for i, g in enumerate(r["regions"]):
        Rg = R["regions"][i]
        near(f"reduced.regions[{i}].A", Rg["A"], g["reduced"]["A"], EXACT)
        dc = -np.atleast_2d(Rg["C"]) @ np.linalg.solve(Rg["A"], np.reshape(Rg["B"], (-1, 1)))
        near(f"reduced.regions[{i}] DC gain", dc.item(), g["dc_gain_reduced"], SOLVE_REL)

    p, P = rd("primary.json"), S["primary"]
    for i, g in enumerate(p["regions"]):
        F = P["regions"][i]
        near(f"primary.regions[{i}].K_eff", F["K_eff"], g["k_eff"], ROUND_REL)
        near(f"primary.regions[{i}].M_eff", F["M_eff"], g["m_eff"], ROUND_REL)
        # F_i(0) = -C A^-1 B + D = K_eff = (1 - γ) K̄_d + γ D_c
        f0 = -np.atleast_2d(F["C"]) @ np.linalg.solve(F["A"], np.reshape(F["B"], (-1, 1))) + F["D"]
        near(f"primary.regions[{i}] F(0)", f0.item(), (1 - g["gamma"]) * g["kbar_d"] + g["gamma"] * g["d_c"], SOLVE_REL)

    global SIDECAR
    k, K = rd("controller.json"), S["controller"]
    if "binary" in k["qp"]:
        SIDECAR = open(os.path.join(base, k["qp"]["binary"]["file"]), "rb").read()
    near("controller.observer.M", K["observer"]["M"], k["observer"]["gain"], EXACT)
    near("controller.observer.Sigma", K["observer"]["Sigma"], k["observer"]["Sigma"], EXACT)
    q, Q = k["qp"], K["mpc"]["qp"]
    for f in ("H", "G", "A", "E"):
        near(f"controller.mpc.qp.{f}", Q[f], packed(q[f]), EXACT)
    upper = packed(q["upper"]).ravel()
    fin = np.isfinite(upper)
    if not np.array_equal(np.isfinite(Q["upper"]), fin):
        errors.append("controller.mpc.qp.upper: infinite entries differ")
    near("controller.mpc.qp.upper", Q["upper"][fin], upper[fin], EXACT)
    nm = int(Q["num_moves"])
    H, G = packed(q["H"]), packed(q["G"])
    near("controller.mpc.K_unconstrained", K["mpc"]["K_unconstrained"], np.linalg.solve(H[:nm, :nm], G[:nm]), SOLVE_REL)

    # The run folders: the CSV's columns, named as in the header and safe, and the .npy run.
    path = os.path.join(base, "run", "timeseries.csv")
    with open(path, newline="") as f:
        header = next(csv.reader(f))
    for h in header:
        if not IDENT.match(h):
            errors.append(f"timeseries.csv column {h!r} is not a MATLAB identifier")
    table = np.genfromtxt(path, delimiter=",", names=True)
    if list(table.dtype.names) != header:  # genfromtxt keeps a safe name as it is
        errors.append(f"numpy.genfromtxt renamed the columns: {table.dtype.names}")
    npy = np.load(os.path.join(base, "run_npy", "timeseries.npy"))
    if list(npy.dtype.names) != header:
        errors.append(f"timeseries.npy fields {npy.dtype.names} are not the CSV columns")
    if list(S["run"]["timeseries"].keys()) != header:
        errors.append("run.timeseries fields are not the CSV columns in order")
    for h in header:
        near(f"run.timeseries.{h}", S["run"]["timeseries"][h], table[h], EXACT)
        near(f"run_2.timeseries.{h} (the .npy run)", S["run_2"]["timeseries"][h], npy[h], EXACT)
        a, c = npy[h], table[h]
        worst = np.max(np.abs(a - c) - CSV_REL * np.abs(a))
        if not worst <= 1e-300:
            errors.append(f"timeseries.npy {h}: differs from the CSV by more than {CSV_REL} relative")
    met = rd("run/metrics.json")
    near("run.metrics.regions[0].max_rocof_hz_per_s", S["run"]["metrics"]["regions"][0]["max_rocof_hz_per_s"],
         met["regions"][0]["max_rocof_hz_per_s"], EXACT)

    for e in errors:
        print(e)
    if not errors:
        print("check_export.py: the .mat (scipy.io.loadmat) and timeseries.npy (numpy.load) agree with the JSON and CSV")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
