#!/usr/bin/env python3
"""analyze_check.py ANALYSIS.json MODEL.json PRIMARY.json: checks ffr analyze's document against
oracles computed here with numpy from model.json (A, B_disturbance, B_ibr, C) and primary.json
(θ and the converter constants; the filter F_i of docs/primary.md written out again below):

- the plant with every primary loop closed, assembled here, has the document's eigenvalues
  (numpy's LAPACK geev against ffr's Hessenberg QR; 1e-8 of the spectrum's scale);
- the full model's ΔP_i → Δf_i response, by a dense numpy solve, is the document's (1e-9 of its
  peak: both backward stable);
- each primary loop L_i = F_i G_i, G_i assembled and solved here (region i's F removed, the
  others closed), has |L_i| = 1 at every reported gain crossover (1e-8) and 180° − |∠L_i| = the
  phase margin there (1e-6°); the gain margin is 1/|L_i| at the phase crossover (1e-8);
- the certificate's spectral radius is the largest modulus of its modes once the equilibria it
  reports are set apart (exact: the same numbers); the nominal variation's certificate is the
  plain one (1e-12 relative) and the worst is the largest spectral radius of the cases (exact).
"""
import json
import math
import sys

import numpy as np


def fail(msg):
    sys.exit(f"FAIL: {msg}")


def primary_block(theta, conv):
    """F_i = (1 − γ) K̄_d / (1 + T_d s) + γ (2 H_c s + D_c) / (1 + T_c s) as z' = A z + B e,
    u = C z + D e (e = −Δf_i)."""
    td, tc = conv["t_d_s"], conv["t_c_s"]
    g, hc, dc, kd = theta["gamma"], theta["h_c"], theta["d_c"], theta["kbar_d"]
    A = np.diag([-1.0 / td, -1.0 / tc])
    B = np.array([(1.0 - g) * kd / td, 1.0 / tc])
    C = np.array([1.0, g * (dc - 2.0 * hc / tc)])
    D = g * 2.0 * hc / tc
    return A, B, C, D


def F(theta, conv, s):
    td, tc = conv["t_d_s"], conv["t_c_s"]
    g = theta["gamma"]
    return (1 - g) * theta["kbar_d"] / (1 + td * s) + g * (2 * theta["h_c"] * s + theta["d_c"]) / (1 + tc * s)


def closed(model, thetas, conv):
    """[x; z_1..z_N] with u_prim,i = C_i z_i − D_i Δf_i fed to B_ibr column i."""
    A, Bu, C = (np.array(model[k]) for k in ("A", "B_ibr", "C"))
    n, N = A.shape[0], Bu.shape[1]
    M = np.zeros((n + 2 * N, n + 2 * N))
    M[:n, :n] = A
    for i, th in enumerate(thetas):
        a, b, c, d = primary_block(th, conv)
        z = n + 2 * i
        cf = C[i]
        M[z:z + 2, z:z + 2] = a
        M[z:z + 2, :n] = -np.outer(b, cf)
        M[:n, :n] += np.outer(Bu[:, i], -d * cf)
        M[:n, z:z + 2] += np.outer(Bu[:, i], c)
    Bx = np.zeros((n + 2 * N, N))
    Bx[:n] = Bu
    Cf = np.zeros((N, n + 2 * N))
    Cf[:, :n] = C[:N]
    return M, Bx, Cf


def response(A, b, c, w):
    return c @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, b)


def main():
    doc, model, prim = (json.load(open(p)) for p in sys.argv[1:4])
    if doc.get("schema") != "ffr.analysis/1":
        fail(f"schema {doc.get('schema')}")
    conv = prim["converter"]
    thetas = [{k: r[k] for k in ("h_c", "d_c", "kbar_d", "gamma")} for r in prim["regions"]]
    names = [r["name"] for r in model["regions"]]
    w = np.array(doc["frequency_grid"]["w_rad_s"])
    loops = doc["primary_loops"]["regions"]
    if [r["name"] for r in loops] != names:
        fail("regions")
    # Eigenvalues of the plant with every primary loop closed.
    M, _, _ = closed(model, thetas, conv)
    ev = np.linalg.eigvals(M)
    scale = np.max(np.abs(ev))
    pcl = doc["primary_closed_loop"]
    got = [complex(*m["eigenvalue"]) for m in pcl["modes"]]
    if len(got) + pcl["zero_modes"] != len(ev):
        fail(f"{len(got)} modes + {pcl['zero_modes']} at 0, expected {len(ev)}")
    for s in got:
        if np.min(np.abs(ev - s)) > 1e-8 * scale:
            fail(f"mode {s} not an eigenvalue (nearest {np.min(np.abs(ev - s))})")
    for m in pcl["modes"]:
        s = complex(*m["eigenvalue"])
        if abs(m["damping"] - (-s.real / abs(s))) > 1e-12:
            fail(f"damping of {s}")
    # Frequency responses of the full model (ΔP_i → Δf_i).
    A, Bd, C = (np.array(model[k]) for k in ("A", "B_disturbance", "C"))
    for i, r in enumerate(doc["frequency_responses"]["regions"]):
        mag = np.array(r["full"]["magnitude"])
        if len(mag) != len(w) or len(r["reduced"]["magnitude"]) != len(w):
            fail("response lengths")
        for k in range(0, len(w), 41):
            g = response(A, Bd[:, i], C[i], w[k])
            if abs(abs(g) - mag[k]) > 1e-9 * mag.max():
                fail(f"{r['name']} |G| at {w[k]}: {mag[k]} vs {abs(g)}")
    # The primary loops.
    for i, r in enumerate(loops):
        open_thetas = [dict(t) for t in thetas]
        open_thetas[i] = {"gamma": 0.0, "h_c": 0.0, "d_c": 0.0, "kbar_d": 0.0}
        Mo, Bo, Co = closed(model, open_thetas, conv)
        L = lambda x: F(thetas[i], conv, 1j * x) * response(Mo, Bo[:, i], Co[i], x)  # noqa: E731
        m = r["interconnected"]
        for wc, pm in zip(m["gain_crossovers_rad_s"], m["phase_margins_deg"]):
            lc = L(wc)
            if abs(abs(lc) - 1.0) > 1e-8:
                fail(f"{r['name']}: |L(j{wc})| = {abs(lc)}")
            want = 180.0 - abs(math.degrees(np.angle(lc)))
            if abs(pm - want) > 1e-6:
                fail(f"{r['name']}: phase margin {pm} vs {want}")
        if not m["gain_crossovers_rad_s"] and max(abs(L(x)) for x in w[::10]) >= 1.0:
            fail(f"{r['name']}: |L| reaches 1 and no gain crossover is reported")
        if m["gain_crossovers_rad_s"] and m["phase_margin_deg"] != min(m["phase_margins_deg"]):
            fail(f"{r['name']}: the phase margin is not the smallest")
        if m["phase_crossover_rad_s"] is not None:
            gm = 1.0 / abs(L(m["phase_crossover_rad_s"]))
            if abs(gm - m["gain_margin"]) > 1e-8 * gm:
                fail(f"{r['name']}: gain margin {m['gain_margin']} vs {gm}")
        if m["open_loop_unstable_poles"] != 0:
            fail(f"{r['name']}: unstable open loop")
    # The certificate and its variations.
    cert = doc["certificate"]
    left_out = cert["equilibria"]["tie_line_zero_modes"] + cert["equilibria"]["setpoint_redistribution_modes"]
    mods = [complex(*e["eigenvalue"]) for e in cert["modes"]]
    near = sorted(range(len(mods)), key=lambda k: abs(mods[k] - 1.0))[:left_out]
    rest = max(abs(mods[k]) for k in range(len(mods)) if k not in near)
    if rest != cert["spectral_radius"]:
        fail(f"spectral radius {cert['spectral_radius']} vs {rest}")
    cases = doc["variations"]["cases"]
    nominal = [c for c in cases if c["nominal"]]
    if len(nominal) != 1 or abs(nominal[0]["spectral_radius"] - cert["spectral_radius"]) > 1e-12 * cert["spectral_radius"]:
        fail(f"nominal case {nominal} vs the certificate {cert['spectral_radius']}")
    worst = doc["variations"]["worst"]
    if worst["spectral_radius"] != max(c["spectral_radius"] for c in cases):
        fail("worst is not the max")
    print(f"ok: analysis.json ({len(got)} modes, {len(loops)} loops, {len(cases)} variations)")


if __name__ == "__main__":
    main()
