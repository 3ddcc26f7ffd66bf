#!/usr/bin/python3
"""Independent reference values for tests/reference/reference_test.cpp.

Regenerate (from the repository root, with Debian's python3, python3-scipy and python3-cvxopt;
scripts/setup.sh installs them):

    /usr/bin/python3 scripts/reference/make_references.py build/ffr

It runs the KSA 2030 pipeline with the given ffr binary in a scratch folder (build-model,
reduce-model, design-primary with configs/primary/ksa-2030.json, design-controller with
configs/mpc/ksa-2030.json: the commands of tests/cli/ksa_artifacts.sh), reads the artifacts and
computes, with scipy/numpy/cvxopt only (none of ffr's numerics):

  a. the eigenvalues of the full-order model's A (model.json, 42 states): scipy.linalg.eigvals,
     with their condition numbers and the defective clusters (KSA: three 2x2 Jordan blocks at
     -20, computed only to ~sqrt(eps); their mean is recorded for the test);
  b. the Hankel singular values of every region's single-area model G_i (the region's diagonal
     block of model.json's A, its column of B_disturbance and its row of C: the system
     reduce-model reduces, docs/reduction.md). HSVs do not depend on the realisation's
     minimality (the uncontrollable/unobservable part only adds zeros), so the full region is
     used, not ffr's minimal realisation: Gramians by scipy.linalg.solve_continuous_lyapunov,
     sigma = sqrt(eig(P Q)), the n_min largest kept (n_min from reduced.json);
  c. the observer's filter Riccati solution Sigma of
     A_a S + S A_a' + Q - S C_a' R^-1 C_a S = 0 (controller.json's observer block) by
     scipy.linalg.solve_continuous_are on the dual (A_a', C_a', Q, R);
  d. the condensed MPC QP of controller.json at the parameter p of design-controller's test solve
     ("1 s after a -0.02 pu step in Central, estimate -0.018 pu, no setpoint yet"): the state
     1 s after the step is sum_{k<5} Phi^k Gamma_d d (zero-order hold is exact for a constant
     input; Phi, Gamma_d from controller.json, dt = 0.2 s), solved by cvxopt.solvers.qp; then
     polished: cvxopt's active set fixed and the KKT system solved by numpy, kept only if
     feasible with multipliers >= 0 (the exact optimum up to round-off). Both are recorded.

It writes tests/reference/ksa-references.json (or --output). The C++ test recomputes every value
with ffr's library from the configs and compares, with the tolerances stated there.
"""
import argparse
import base64
import hashlib
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import scipy
import scipy.linalg as sla
import cvxopt
from cvxopt import matrix as cvx_matrix, solvers as cvx_solvers

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
REGENERATE = "/usr/bin/python3 scripts/reference/make_references.py build/ffr"


def fnv1a64(data: bytes) -> str:
    """FNV-1a 64 of the bytes (16 hex digits): the hash ffr recorded before it moved to SHA-256."""
    h = 0xCBF29CE484222325
    for b in data:
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return "%016x" % h


def file_record(path, name):
    data = open(path, "rb").read()
    return {"file": name, "fnv1a64": fnv1a64(data), "sha256": hashlib.sha256(data).hexdigest(),
            "bytes": len(data)}


def matrix(j):
    """An ffr JSON matrix: an array of rows, a flat vector, the packed form
    {"rows", "cols", "encoding": "base64-f64le-rowmajor", "data"} or the nonzero entries
    {"rows", "cols", "encoding": "coo", "row", "col", "value"} (lib/io/json_matrix.hpp)."""
    if isinstance(j, dict) and j.get("encoding") == "coo":
        m = np.zeros((j["rows"], j["cols"]))
        m[np.asarray(j["row"], dtype=int), np.asarray(j["col"], dtype=int)] = j["value"]
        return m
    if isinstance(j, dict):
        assert j["encoding"] == "base64-f64le-rowmajor", j["encoding"]
        raw = base64.b64decode(j["data"])
        m = np.frombuffer(raw, dtype="<f8").astype(float)
        assert m.size == j["rows"] * j["cols"]
        return m.reshape(j["rows"], j["cols"])
    return np.array(j, dtype=float)


def run(cmd, cwd):
    print("+ " + " ".join(cmd), file=sys.stderr)
    subprocess.run(cmd, cwd=cwd, check=True, stdout=subprocess.DEVNULL)


def eigenvalues(model):
    A = matrix(model["A"])
    lam = sla.eigvals(A)
    # Canonical order: ascending real part, then ascending imaginary part; the real parts of a
    # conjugate pair are made equal first (they may differ in the last bit), so that the pair
    # sits together as (-im, +im).
    lam = np.array([complex(z.real, z.imag) for z in lam])
    order = sorted(range(lam.size), key=lambda k: (round(lam[k].real, 12), lam[k].imag))
    lam = lam[order]
    norm_a = float(np.linalg.norm(A, 2))
    radius = float(np.max(np.abs(lam)))
    # Condition numbers |y||x|/|y*x| (left and right eigenvectors), and the ill-conditioned
    # clusters: eigenvalues with kappa > 1e6 within 1e-4 rho of each other. A cluster from a
    # Jordan block is computed, by any backward-stable method, only to about sqrt(eps) (its members
    # split by ~ (eps ||A||)^(1/k)); its mean is well conditioned. Recorded with the Jordan
    # structure: nullities of (A - mu I) and (A - mu I)^2 at the cluster's mean mu.
    w, vl, vr = sla.eig(A, left=True, right=True)
    kappa_of = []
    for z in lam:
        k = int(np.argmin(np.abs(w - z)))
        y, x = vl[:, k], vr[:, k]
        kappa_of.append(float(np.linalg.norm(y) * np.linalg.norm(x) / abs(np.vdot(y, x))))
    clusters, taken = [], set()
    for i in range(lam.size):
        if i in taken or kappa_of[i] <= 1e6:
            continue
        members = [k for k in range(lam.size)
                   if k not in taken and kappa_of[k] > 1e6 and abs(lam[k] - lam[i]) <= 1e-4 * radius]
        taken.update(members)
        mu = complex(np.mean(lam[members]))
        M = A - mu.real * np.eye(A.shape[0]) if abs(mu.imag) < 1e-12 else None
        nullity = []
        if M is not None:
            for Mk in (M, M @ M):
                sv = np.linalg.svd(Mk, compute_uv=False)
                nullity.append(int(np.sum(sv < 1e-9 * sv[0])))
        clusters.append({
            "members": members,  # indices into "values"
            "multiplicity": len(members),
            "mean": [mu.real, mu.imag],
            "spread": float(max(abs(lam[k] - mu) for k in members)),
            "max_kappa": max(kappa_of[k] for k in members),
            "nullity_A_minus_mean": nullity[0] if nullity else None,
            "nullity_A_minus_mean_squared": nullity[1] if nullity else None,
        })
    return A, lam, norm_a, radius, kappa_of, clusters


def region_hsv(model, reduced):
    A = matrix(model["A"])
    Bd = matrix(model["B_disturbance"])
    C = matrix(model["C"])
    out = []
    for i, (reg, rred) in enumerate(zip(model["regions"], reduced["regions"])):
        assert reg["name"] == rred["name"]
        f, n = reg["first_state"], reg["num_states"]
        Ai = A[f:f + n, f:f + n]
        Bi = Bd[f:f + n, i:i + 1]
        Ci = C[i:i + 1, f:f + n]
        # The region alone: the rest of B's column and C's row must be zero (the input and the
        # output are the region's own), else this is not G_i.
        assert np.all(np.delete(Bd[:, i], range(f, f + n)) == 0.0)
        assert np.all(np.delete(C[i, :], range(f, f + n)) == 0.0)
        assert np.all(np.linalg.eigvals(Ai).real < 0)
        P = sla.solve_continuous_lyapunov(Ai, -Bi @ Bi.T)
        Q = sla.solve_continuous_lyapunov(Ai.T, -Ci.T @ Ci)
        sig = np.sort(np.sqrt(np.abs(np.linalg.eigvals(P @ Q))))[::-1]
        # Cross-check by the square-root method on symmetric eigen-factors of P and Q (clipped at
        # zero: the Gramians of a non-minimal realisation are singular).
        wp, vp = np.linalg.eigh((P + P.T) / 2)
        wq, vq = np.linalg.eigh((Q + Q.T) / 2)
        Lp = vp * np.sqrt(np.clip(wp, 0, None))
        Lq = vq * np.sqrt(np.clip(wq, 0, None))
        sig2 = np.linalg.svd(Lq.T @ Lp, compute_uv=False)
        n_min = rred["order_minimal"]
        lyap_res_p = np.linalg.norm(Ai @ P + P @ Ai.T + Bi @ Bi.T) / np.linalg.norm(Bi @ Bi.T)
        lyap_res_q = np.linalg.norm(Ai.T @ Q + Q @ Ai + Ci.T @ Ci) / np.linalg.norm(Ci.T @ Ci)
        dc = float(-(Ci @ np.linalg.solve(Ai, Bi))[0, 0])
        out.append({
            "name": reg["name"],
            "order_full": n,
            "order_minimal": n_min,
            "hsv": [float(s) for s in sig[:n_min]],
            "hsv_discarded_max": float(sig[n_min:].max()) if n > n_min else 0.0,
            "hsv_square_root_method_max_rel_diff": float(
                np.max(np.abs(sig[:n_min] - sig2[:n_min])) / sig[0]),
            "lyapunov_relative_residuals": [float(lyap_res_p), float(lyap_res_q)],
            "dc_gain": dc,
            "ffr_artifact_hsv_max_rel_diff": float(
                np.max(np.abs(sig[:n_min] - np.array(rred["hsv"]))) / sig[0]),
            "ffr_artifact_dc_gain_full": rred["dc_gain_full"],
        })
    return out


def observer_sigma(controller):
    o = controller["observer"]
    Aa, Ca, Q, R = matrix(o["A"]), matrix(o["C"]), matrix(o["Q"]), matrix(o["R"])
    S = sla.solve_continuous_are(Aa.T, Ca.T, Q, R)
    S = (S + S.T) / 2
    Rinv = np.linalg.inv(R)
    res = Aa @ S + S @ Aa.T + Q - S @ Ca.T @ Rinv @ Ca @ S
    scale = (np.linalg.norm(Aa @ S, 1) * 2 + np.linalg.norm(Q, 1) +
             np.linalg.norm(S @ Ca.T @ Rinv @ Ca @ S, 1))
    closed = np.linalg.eigvals(Aa - S @ Ca.T @ Rinv @ Ca)
    open_eigs = np.linalg.eigvals(Aa)
    return {
        "Sigma": S,
        "relative_residual": float(np.linalg.norm(res, 1) / scale),
        "max_error_pole_real": float(closed.real.max()),
        "open_loop_eigenvalues_near_zero": int(np.sum(np.abs(open_eigs) < 1e-9)),
        "sigma_min_eig": float(np.linalg.eigvalsh(S).min()),
        "ffr_artifact_max_rel_diff": float(np.abs(S - matrix(o["Sigma"])).max() / np.abs(S).max()),
    }


def test_parameter(controller):
    pr, q = controller["prediction"], controller["qp"]
    assert pr["embedding"] == "exact" and abs(pr["dt_s"] - 0.2) < 1e-15
    Phi, Gd = matrix(pr["Phi"]), matrix(pr["Gamma_d"])
    nxi, N = Phi.shape[0], Gd.shape[1]
    d = np.zeros(N)
    d[0] = -0.02
    xi = np.zeros(nxi)
    for _ in range(5):  # 5 steps of 0.2 s: 1 s after the step, from rest
        xi = Phi @ xi + Gd @ d
    p = np.zeros(q["num_parameters"])
    assert p.size == nxi + 2 * N
    p[:nxi] = xi
    p[nxi] = -0.018  # the estimate of Central's step; the other estimates and u_{-1} are zero
    return p


def solve_qp(controller, p):
    q = controller["qp"]
    H, G, c = matrix(q["H"]), matrix(q["G"]), matrix(q["c"]).reshape(-1)
    A, E = matrix(q["A"]), matrix(q["E"])
    lo, up = matrix(q["lower"]).reshape(-1), matrix(q["upper"]).reshape(-1)
    g = G @ p + c
    lo_p, up_p = lo - E @ p, up - E @ p
    eq = np.isfinite(lo) & np.isfinite(up) & (lo == up)
    ub = np.isfinite(up) & ~eq
    lb = np.isfinite(lo) & ~eq
    Gin = np.vstack([A[ub], -A[lb]])
    hin = np.concatenate([up_p[ub], -lo_p[lb]])
    cvx_solvers.options.update({"show_progress": False, "abstol": 1e-13, "reltol": 1e-13,
                                "feastol": 1e-13, "maxiters": 200, "refinement": 2})
    args = [cvx_matrix((H + H.T) / 2), cvx_matrix(g), cvx_matrix(Gin), cvx_matrix(hin)]
    if eq.any():
        args += [cvx_matrix(A[eq]), cvx_matrix(lo_p[eq])]
    sol = cvx_solvers.qp(*args)
    x = np.array(sol["x"]).reshape(-1)
    obj = float(0.5 * x @ H @ x + g @ x)
    viol = max(0.0, float(np.max(A @ x - up_p)), float(np.max(lo_p - A @ x)))
    z = np.array(sol["z"]).reshape(-1)
    stat = H @ x + g + Gin.T @ z
    if eq.any():
        stat += A[eq].T @ np.array(sol["y"]).reshape(-1)
    slack = hin - Gin @ x
    # Active-set polish (numpy only): the rows cvxopt ends with z > slack are taken as the active
    # set; the equality-constrained KKT system on it is solved directly, and the result is kept
    # only if it is feasible for every row and its multipliers are >= 0, i.e. it is the exact
    # optimum up to the KKT system's round-off, not an interior-point iterate.
    act = z > slack
    Ga, ha = Gin[act], hin[act]
    if eq.any():
        Ga, ha = np.vstack([Ga, A[eq]]), np.concatenate([ha, lo_p[eq]])
    n, na = H.shape[0], Ga.shape[0]
    K = np.block([[H, Ga.T], [Ga, np.zeros((na, na))]])
    rhs = np.concatenate([-g, ha])
    sol_k = np.linalg.solve(K, rhs)
    for _ in range(3):  # iterative refinement: the multipliers (~1e6) dwarf x (~1e-3)
        sol_k += np.linalg.solve(K, rhs - K @ sol_k)
    xp, lam = sol_k[:n], sol_k[n:]
    # Then the active rows exactly, by the H^-1-weighted projection onto them.
    HiGt = np.linalg.solve(H, Ga.T)
    xp = xp + HiGt @ np.linalg.solve(Ga @ HiGt, ha - Ga @ xp)
    n_ineq_act = int(act.sum())
    polish = {
        "active_rows": n_ineq_act,
        "kkt_condition_number": float(np.linalg.cond(K)),
        "min_multiplier": float(lam[:n_ineq_act].min()) if n_ineq_act else 0.0,
        "max_violation": float(max(0.0, np.max(Gin @ xp - hin))),
        "stationarity_inf": float(np.abs(H @ xp + g + Ga.T @ lam).max()),
        "max_abs_diff_to_cvxopt_x": float(np.abs(xp - x).max()),
    }
    assert polish["min_multiplier"] >= 0.0, polish
    assert polish["max_violation"] <= 1e-12, polish
    return {
        "x_polished": xp, "objective_polished": float(0.5 * xp @ H @ xp + g @ xp),
        "polish": polish,
        "x": x, "objective": obj, "status": sol["status"], "iterations": int(sol["iterations"]),
        "gap": float(sol["gap"]), "relative_gap": float(sol["relative gap"] or 0.0),
        "primal_violation": viol,
        "stationarity_inf": float(np.abs(stat).max()),
        "complementarity_max": float(np.max(np.abs(z * slack))),
        "active_rows": int(np.sum(slack < 1e-9)),
        "rows": {"total": int(A.shape[0]), "inequalities": int(Gin.shape[0]),
                 "equalities": int(eq.sum()),
                 "dropped_infinite": int(np.sum(~np.isfinite(lo) & ~eq) + np.sum(~np.isfinite(up) & ~eq))},
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("ffr", help="the ffr binary")
    ap.add_argument("--output", default=os.path.join(REPO, "tests/reference/ksa-references.json"))
    ap.add_argument("--keep", help="keep the artifacts in this folder")
    args = ap.parse_args()
    ffr = os.path.abspath(args.ffr)
    work = args.keep or tempfile.mkdtemp(prefix="ffr-references-")
    os.makedirs(work, exist_ok=True)
    try:
        # Relative paths inside the scratch folder: the artifacts record them, so they do not
        # depend on where the repository or the scratch folder is.
        shutil.rmtree(os.path.join(work, "configs"), ignore_errors=True)
        shutil.copytree(os.path.join(REPO, "configs"), os.path.join(work, "configs"))
        grid, prim_cfg, mpc_cfg = ("configs/ksa-2030.json", "configs/primary/ksa-2030.json",
                                   "configs/mpc/ksa-2030.json")
        run([ffr, "build-model", grid, "-o", "model.json"], work)
        run([ffr, "reduce-model", grid, "-q", "-o", "reduced.json"], work)
        run([ffr, "design-primary", grid, "--settings", prim_cfg, "-q", "-o", "primary.json"], work)
        run([ffr, "design-controller", "--reduced", "reduced.json", "--primary", "primary.json",
             "--mpc", mpc_cfg, "-q", "--no-reference-solve", "-o", "controller.json"], work)
        version = subprocess.run([ffr, "--version"], capture_output=True, text=True).stdout.strip()
        load = lambda name: json.load(open(os.path.join(work, name)))
        model, reduced, primary, controller = (load(n) for n in
                                               ("model.json", "reduced.json", "primary.json",
                                                "controller.json"))
        inputs = [file_record(os.path.join(work, n), n) for n in
                  (grid, prim_cfg, mpc_cfg, "model.json", "reduced.json", "primary.json",
                   "controller.json")]

        A, lam, norm_a, radius, kappa, clusters = eigenvalues(model)
        hsv = region_hsv(model, reduced)
        obs = observer_sigma(controller)
        p = test_parameter(controller)
        qp = solve_qp(controller, p)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)

    out = {
        "schema": "ffr.reference/1",
        "note": "Independent reference values for tests/reference/reference_test.cpp, computed "
                "with scipy/numpy/cvxopt from the artifacts of the KSA 2030 pipeline; see the "
                "header of scripts/reference/make_references.py for what each value is.",
        "regenerate": REGENERATE,
        "generated_by": {
            "command": "/usr/bin/python3 scripts/reference/make_references.py " + " ".join(
                sys.argv[1:]),
            "ffr_version": version,
            "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__, "cvxopt": cvxopt.__version__,
            "pipeline": [
                "ffr build-model configs/ksa-2030.json -o model.json",
                "ffr reduce-model configs/ksa-2030.json -q -o reduced.json",
                "ffr design-primary configs/ksa-2030.json --settings configs/primary/ksa-2030.json -q -o primary.json",
                "ffr design-controller --reduced reduced.json --primary primary.json --mpc configs/mpc/ksa-2030.json -q --no-reference-solve -o controller.json",
            ],
        },
        "inputs_note": "the configs and the artifacts made from them (relative names inside the "
                       "scratch folder); primary.json records its solve times, so its hash and "
                       "controller.json's (which records primary.json's hash) change from run to "
                       "run, the values do not",
        "inputs": inputs,
        "model_eigenvalues": {
            "method": "scipy.linalg.eigvals(A) of model.json (LAPACK dgeev)",
            "order": "ascending real part (rounded to 1e-12), then ascending imaginary part",
            "num_states": int(A.shape[0]),
            "norm2_A": norm_a, "spectral_radius": radius,
            "values": [[float(z.real), float(z.imag)] for z in lam],
            "condition_numbers": kappa,
            "defective_clusters_note": "eigenvalues with condition number > 1e6 grouped within "
                                       "1e-4 of the spectral radius; nullities of (A - mean I) "
                                       "and its square give the Jordan structure",
            "defective_clusters": clusters,
        },
        "hsv": {
            "method": "per region, G_i = (A_ii, B_d[region rows, i], C[i, region cols]) of "
                      "model.json; P, Q by scipy.linalg.solve_continuous_lyapunov; "
                      "sigma = sqrt(|eig(P Q)|) descending, the order_minimal largest",
            "regions": hsv,
        },
        "observer": {
            "method": "scipy.linalg.solve_continuous_are(A_a', C_a', Q, R) with controller.json's "
                      "observer A, C, Q, R; symmetrised",
            "relative_residual": obs["relative_residual"],
            "max_error_pole_real": obs["max_error_pole_real"],
            "open_loop_eigenvalues_near_zero": obs["open_loop_eigenvalues_near_zero"],
            "sigma_min_eigenvalue": obs["sigma_min_eig"],
            "ffr_artifact_max_rel_diff": obs["ffr_artifact_max_rel_diff"],
            "Sigma": [[float(v) for v in row] for row in obs["Sigma"]],
        },
        "primary_theta": {
            "note": "primary.json's converter and theta, passed to the C++ test so that it does "
                    "not rerun the primary optimisation",
            "converter": primary["converter"],
            "regions": [{k: r[k] for k in ("name", "h_c", "d_c", "kbar_d", "gamma")}
                        for r in primary["regions"]],
        },
        "qp": {
            "method": "cvxopt.solvers.qp on controller.json's condensed QP at p; two-sided rows "
                      "split into G x <= h, infinite bounds dropped; abstol = reltol = feastol "
                      "= 1e-13",
            "parameter_description": controller["test_solves"]["parameter"],
            "parameter_method": "xi_0 = sum_{k<5} Phi^k Gamma_d [-0.02, 0, 0, 0] (1 s, ZOH exact "
                                "for a step); dP_hat = [-0.018, 0, 0, 0]; u_{-1} = 0",
            "p": [float(v) for v in p],
            "status": qp["status"], "iterations": qp["iterations"],
            "gap": qp["gap"], "relative_gap": qp["relative_gap"],
            "primal_violation": qp["primal_violation"],
            "stationarity_inf": qp["stationarity_inf"],
            "complementarity_max": qp["complementarity_max"],
            "active_rows": qp["active_rows"],
            "rows": qp["rows"],
            "objective": qp["objective"],
            "x": [float(v) for v in qp["x"]],
            "polish_method": "cvxopt's active set (rows with z > slack) fixed, the KKT system "
                             "solved by numpy.linalg.solve; kept because feasible and every "
                             "multiplier >= 0 (checked): the optimum up to round-off",
            "polish": qp["polish"],
            "objective_polished": qp["objective_polished"],
            "x_polished": [float(v) for v in qp["x_polished"]],
        },
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.output)), exist_ok=True)
    with open(args.output, "w") as fh:
        json.dump(out, fh, indent=1)
        fh.write("\n")
    print("wrote %s" % args.output, file=sys.stderr)
    summary = {
        "eig radius": radius, "norm2 A": norm_a, "eig clusters": clusters,
        "hsv vs ffr artifact (rel sigma_1)": [h["ffr_artifact_hsv_max_rel_diff"] for h in hsv],
        "hsv sqrt-method diff": [h["hsv_square_root_method_max_rel_diff"] for h in hsv],
        "hsv discarded max": [h["hsv_discarded_max"] for h in hsv],
        "riccati residual": obs["relative_residual"],
        "sigma vs ffr artifact": obs["ffr_artifact_max_rel_diff"],
        "qp": {k: qp[k] for k in ("status", "iterations", "gap", "relative_gap", "objective",
                                  "primal_violation", "stationarity_inf", "complementarity_max",
                                  "active_rows", "polish", "objective_polished")},
    }
    print(json.dumps(summary, indent=1), file=sys.stderr)


if __name__ == "__main__":
    main()
