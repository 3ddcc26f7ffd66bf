#!/usr/bin/python3
"""oracle.py MODEL_JSON SCENARIO OUTPUT...: checks the installed-tree consumer's numbers
(tests/install/consumer/main.cpp; tests/install/consumer_test.sh) against numpy on the model that
the installed ffr wrote (A, B_disturbance, C of model.json), computed another way:

- the outputs at the end of the run (CVODE through ffr::runtime) against the steady state of the
  step, y = -C A^-1 B_d dP (a linear solve). The scenario is long enough for the transient to
  have decayed below 1e-9 of the step (checked here from the slowest eigenvalue).
- the Hankel singular values (SLICOT through ffr::design) against sqrt(eig(Wc Wo)), the Gramians
  solved as the Kronecker-product linear systems of the Lyapunov equations (compared squared).
"""
import json
import sys

import numpy as np

# |y_end - y_ss| <= TOL_Y * max|y_ss|: CVODE runs at rtol 1e-8, atol 1e-10 (sim::IntegratorOptions)
# and settles onto the equilibrium (measured 2e-11 of it), and the transient left at the end is
# below 1e-9 of the step (asserted below). A wrong B_d column, sign or gain is off by O(1).
TOL_Y = 1e-8
# |hsv^2 - hsv_ref^2| <= TOL_HSV2 * hsv_1^2, on the squares, the eigenvalues of Wc Wo that numpy
# computes: their error is about eps * |Wc| |Wo| times the Kronecker solve's and the eigenvalue
# problem's conditioning (measured 4e-14 here). The square roots of the smallest ones are only
# good to sqrt(eps) * hsv_1 that way (the model has two HSVs near 0: numpy 8e-9 where SLICOT's
# factored Gramians give 6e-33), hence the squares. A wrong Gramian, a permuted input or a lost
# state moves the large ones by far more.
TOL_HSV2 = 1e-12
# The transient left at the end of the run, relative to the step: exp(max Re(eig A) * (T - t_step)).
MAX_TRANSIENT = 1e-9


def parse(path):
    values = {}
    with open(path) as f:
        for line in f:
            name, value = line.split()
            values[name] = value
    return values


def main():
    model_path, scenario_path, outputs = sys.argv[1], sys.argv[2], sys.argv[3:]
    model = json.load(open(model_path))
    scenario = json.load(open(scenario_path))
    A = np.array(model["A"], dtype=float)
    Bd = np.array(model["B_disturbance"], dtype=float)
    C = np.array(model["C"], dtype=float)
    n = A.shape[0]
    regions = [r["name"] for r in model["regions"]]

    dp = np.zeros(len(regions))
    last_event = 0.0
    for event in scenario["events"]:
        dp[regions.index(event["region"])] += event["magnitude_pu"]
        last_event = max(last_event, event["time_s"])
    y_ss = -C @ np.linalg.solve(A, Bd @ dp)
    abscissa = max(np.linalg.eigvals(A).real)
    transient = np.exp(abscissa * (scenario["duration_s"] - last_event))
    if not abscissa < 0 or transient > MAX_TRANSIENT:
        sys.exit(f"oracle: the scenario is too short for a steady state: exp({abscissa:.4g} s^-1 x "
                 f"{scenario['duration_s'] - last_event} s) = {transient:.3g} > {MAX_TRANSIENT}")

    eye = np.eye(n)
    K = np.kron(eye, A) + np.kron(A, eye)  # vec(A X + X A^T) = K vec(X) (column-major vec)
    Wc = np.linalg.solve(K, -(Bd @ Bd.T).reshape(-1, order="F")).reshape(n, n, order="F")
    Wo = np.linalg.solve(K.T, -(C.T @ C).reshape(-1, order="F")).reshape(n, n, order="F")
    hsv_ref = np.sort(np.sqrt(np.abs(np.linalg.eigvals(Wc @ Wo).real)))[::-1]

    failures = []
    for path in outputs:
        got = parse(path)
        if int(got["states"]) != n:
            failures.append(f"{path}: states {got['states']}, model.json has {n}")
        if got["version"] != model["ffr_version"]:
            failures.append(f"{path}: version {got['version']}, the installed ffr is {model['ffr_version']}")
        # The run ends at the scenario's duration (sim::sample_times ends on it exactly).
        if not abs(float(got["t_end_s"]) - scenario["duration_s"]) <= 1e-9 * scenario["duration_s"]:
            failures.append(f"{path}: the run ended at {got['t_end_s']} s, not {scenario['duration_s']} s")
        for k, name in enumerate(model["output_names"]):
            y = float(got[f"y.{name}"])
            err = abs(y - y_ss[k])
            print(f"{path}: y.{name} = {y:.10g}, steady state {y_ss[k]:.10g}, |error| {err:.2e}")
            if not err <= TOL_Y * max(abs(y_ss)):
                failures.append(f"{path}: y.{name} = {y!r}, expected {y_ss[k]!r} within "
                                f"{TOL_Y} x {max(abs(y_ss)):.3g}")
        count = sum(1 for key in got if key.startswith("hsv."))
        hsv = np.array([float(got[f"hsv.{k}"]) for k in range(count)])
        if hsv.size != n:
            failures.append(f"{path}: {hsv.size} Hankel singular values, expected {n}")
            continue
        err = max(abs(hsv**2 - hsv_ref**2)) / hsv_ref[0] ** 2
        print(f"{path}: {n} Hankel singular values, sigma_1 = {hsv[0]:.10g}, "
              f"max |sigma^2 - ref^2| / sigma_1^2 = {err:.2e}")
        if not err <= TOL_HSV2:
            failures.append(f"{path}: Hankel singular values {hsv} against {hsv_ref}: squares off "
                            f"by {err:.3g} x sigma_1^2 > {TOL_HSV2}")
    if failures:
        sys.exit("oracle: FAILED:\n  " + "\n  ".join(failures))
    print(f"oracle: {len(outputs)} consumer(s) agree with numpy")


if __name__ == "__main__":
    main()
