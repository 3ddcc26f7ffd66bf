"""Figures of the design stages: the primary design (paper Fig. 5) and the model reduction (Fig. 6
and the frequency responses of the full and the reduced regions)."""
import numpy as np
from matplotlib.lines import Line2D

import runs
import style
from fig_runs import grid_labels, legend_axes, panel_label, time_axis, with_legend_row
from style import COLUMN_IN, PAGE_IN, DF_LABEL, T_LABEL

# Two curves of a panel closer than this everywhere overlap in print (a line is about 0.35 mm;
# the panels span 0.1-0.4 Hz over about 30 mm, so 0.003 Hz is under a line width): the panel
# says so, naming them and their largest difference.
OVERLAP_HZ = 3e-3


def read_csv_columns(path):
    with open(path, newline="") as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return runs.Columns({h: data[:, i] for i, h in enumerate(header)})  # names in column form


def primary_figure(designs):
    """Fig. 5: each region isolated after the design step, without IBR support (dashed, drawn
    last, over the others) and with each design's primary (solid, then dash-dot), every nadir
    marked; a panel where two curves overlap in print names them and their largest difference.
    designs: [(label, primary.json dict, columns)]."""
    regions = [r["name"] for r in designs[0][1]["regions"]]
    ufls = designs[0][1]["nadir_constraint"]["ufls_deviation_hz"]
    colours = [style.OKABE_ITO["blue"], style.OKABE_ITO["vermillion"], style.OKABE_ITO["green"]]
    dashes = ["-", (0, (5, 1.5, 1, 1.5)), (0, (1, 1))]
    markers = ["o", "s", "^"]
    short = ["no IBR"] + [f"design {k + 1}" for k in range(len(designs))]
    handles = [Line2D([], [], color="k", lw=0.9, ls="--", marker="v", ms=3.5, label="without IBR support")]
    handles += [Line2D([], [], color=colours[k], lw=1.2, ls=dashes[k], marker=markers[k], ms=3.5,
                       label=f"design {k + 1}: {style.name(label)}") for k, (label, _, _) in enumerate(designs)]
    handles.append(Line2D([], [], color=style.UFLS_COLOUR, lw=0.9, ls=":", label=f"UFLS ({style.hz(ufls)} Hz)"))
    ncols = 2
    nrows = (len(regions) + 1) // 2
    fig, axes, leg = with_legend_row(PAGE_IN, 0.5 + 1.55 * nrows, nrows, ncols, 2, sharex=True)
    t = designs[0][2]["t_s"]
    for k, name in enumerate(regions):
        ax = axes.flat[k]
        curves = [(designs[0][2]["t_s"], designs[0][2][f"df_{name}_without_ibr_hz"])]
        curves += [(cols["t_s"], cols[f"df_{name}_with_ibr_hz"]) for _, _, cols in designs]
        for j, (tt, y) in enumerate(curves[1:]):
            ax.plot(tt, y, color=colours[j], lw=1.6 if j == 0 else 1.1, ls=dashes[j], zorder=3 + j)
        ax.plot(*curves[0], color="k", lw=0.9, ls="--", zorder=8)
        for j, (tt, y) in enumerate(curves):
            i = int(np.argmin(y))
            ax.plot([tt[i]], [y[i]], marker="v" if j == 0 else markers[j - 1], ms=3.5,
                    color="k" if j == 0 else colours[j - 1], mec="k", mew=0.3, ls="none", zorder=9 + j)
        ax.axhline(ufls, color=style.UFLS_COLOUR, lw=0.9, ls=":")
        close = []
        for a in range(len(curves)):
            for b in range(a + 1, len(curves)):
                if len(curves[a][1]) == len(curves[b][1]):
                    d = float(np.max(np.abs(curves[a][1] - curves[b][1])))
                    if d < OVERLAP_HZ:
                        close.append(f"{short[a]} ≈ {short[b]} (≤ {d:.1g} Hz)")
        panel_label(ax, f"{name} (isolated)" + (": " + "; ".join(close) if close else ""))
        time_axis(ax, float(t[-1]))
        grid_labels(ax, k, len(regions), ncols, DF_LABEL)
    legend_axes(fig, leg, handles, 2)
    return fig


def reduction_figure(reduced, region, responses_csv, max_order=3):
    """Fig. 6 for one region: top, the step response of the full model and of r = 1..max_order;
    bottom left, ρ(r) (paper eq. (61)) and the ratio of squares; bottom right, the step-response
    RMSE for every order."""
    reg = next(r for r in reduced["regions"] if r["name"] == region)
    cols = read_csv_columns(responses_csv)
    settings = reduced["settings"]
    fig = style.plt.figure(figsize=(COLUMN_IN, 3.9))
    gs = fig.add_gridspec(2, 2, height_ratios=[1.25, 1.0])
    top = fig.add_subplot(gs[0, :])
    top.plot(cols["t_s"], cols["full_hz"], color="k", lw=1.8, label=f"full ({reg['order_full']} states)")
    dashes = ["--", "-.", (0, (1, 1)), (0, (5, 1, 1, 1, 1, 1))]
    for r in range(1, min(max_order, reg["order_minimal"]) + 1):
        top.plot(cols["t_s"], cols[f"r{r}_hz"], color=style.SERIES[r - 1], lw=1.1,
                 ls=dashes[(r - 1) % len(dashes)], label=f"reduced, r = {r}")
    top.set_xlabel(T_LABEL)
    top.set_ylabel(f"Δf {region} [Hz]")
    top.set_xlim(0, float(cols["t_s"][-1]))
    style.legend_above(top, ncol=2)
    top.text(0.98, 0.97, f"{settings['step_magnitude_pu']:+g} pu step, region isolated".replace("-", "−"),
             transform=top.transAxes, ha="right", va="top")
    orders = np.arange(1, reg["order_minimal"] + 1)
    left = fig.add_subplot(gs[1, 0])
    left.plot(orders, 100 * np.array(reg["rho_by_order"]), "o-", color=style.SERIES[0], ms=3,
              label="Σσ (eq. (61))")
    left.plot(orders, 100 * np.array(reg["rho_squared_by_order"]), "s--", color=style.SERIES[1],
              ms=3, label="Σσ²")
    left.set_xlabel("order r")
    left.set_ylabel("ρ(r) [%]")
    left.set_xticks(orders)
    left.legend(loc="lower right")
    right = fig.add_subplot(gs[1, 1])
    right.semilogy(orders, reg["step_rmse_by_order"], "o-", color=style.SERIES[2], ms=3)
    right.set_xlabel("order r")
    right.set_ylabel("step RMSE [Hz]")
    right.set_xticks(orders)
    style.log_ticks(right)
    right.grid(True, which="major")
    return fig


def region_block(model, index):
    """The isolated region i of a full model (model.json): its diagonal block of A, the
    disturbance column and the Δf output (docs/reduction.md: G_i, no tie-lines)."""
    reg = model["regions"][index]
    a, n = reg["first_state"], reg["num_states"]
    A = np.array(model["A"])[a:a + n, a:a + n]
    B = np.array(model["B_disturbance"])[a:a + n, index:index + 1]
    C = np.zeros((1, n))
    C[0, reg["frequency_state"] - a] = 1.0
    return A, B, C


def frequency_response(A, B, C, w):
    """G(jω) = C (jωI − A)⁻¹ B of a SISO system at every ω of w (rad/s)."""
    n = A.shape[0]
    M = 1j * w[:, None, None] * np.eye(n)[None] - A[None]
    x = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (len(w), n, 1)))
    return (C[None] @ x)[:, 0, 0]


def bode_data(model, reduced, points=600):
    """Per region: ω, |G_i|, |Ĝ_i| and |G_i − Ĝ_i| on a log grid that holds the error's peak
    frequency from reduced.json; the peak of |G_i − Ĝ_i| over that grid, and its value at the
    peak frequency reduced.json reports (tests/cli/check_figures.py compares it with the H∞
    error)."""
    out = []
    index = {r["name"]: k for k, r in enumerate(model["regions"])}
    for reg in reduced["regions"]:
        A, B, C = region_block(model, index[reg["name"]])
        rd = reg["reduced"]
        Ar, Br, Cr = np.array(rd["A"]), np.array(rd["B"]), np.array(rd["C"])
        Br = Br.reshape(-1, 1) if Br.ndim == 1 else Br
        Cr = Cr.reshape(1, -1) if Cr.ndim == 1 else Cr
        w = np.logspace(-3, 2, points)
        peak_w = reg["error_peak_rad_s"]
        if peak_w > 0:
            w = np.unique(np.concatenate([w, [peak_w]]))
        g = frequency_response(A, B, C, w)
        gr = frequency_response(Ar, Br, Cr, w)
        err = np.abs(g - gr)
        k = int(np.argmax(err))
        at = np.array([float(peak_w)])  # the peak AB13DD found (0 for a peak at DC)
        at_peak = float(np.abs(frequency_response(A, B, C, at) - frequency_response(Ar, Br, Cr, at))[0])
        out.append({"name": reg["name"], "w": w, "full": np.abs(g), "reduced": np.abs(gr),
                    "error": err, "grid_peak": float(err[k]), "grid_peak_rad_s": float(w[k]),
                    "error_at_peak": at_peak, "error_peak_rad_s": float(peak_w),
                    "error_hinf": reg["error_hinf"], "error_bound": reg["error_bound"],
                    "order_full": reg["order_full"], "order_reduced": reg["order_reduced"]})
    return out


def bode_figure(data):
    """Top row: the gain |G_i(jω)| of the full and the reduced model of every region; bottom
    row: the error gain |G_i − Ĝ_i| with the H∞ error (SLICOT AB13DD) and its a-priori bound
    2 Σ_{k>r} σ_k."""
    n = len(data)
    handles = [Line2D([], [], color="k", lw=1.6, label="full model"),
               Line2D([], [], color=style.OKABE_ITO["orange"], lw=1.1, ls="--", label="reduced model"),
               Line2D([], [], color=style.OKABE_ITO["blue"], lw=1.0,
                      label="error |Gᵢ − Ĝᵢ|"),
               Line2D([], [], color=style.OKABE_ITO["vermillion"], lw=0.9, ls="-.",
                      label="H∞ error ‖Gᵢ − Ĝᵢ‖∞"),
               Line2D([], [], color=style.OKABE_ITO["green"], lw=0.9, ls=":",
                      label="bound 2 Σ σₖ, k > r")]
    fig, axes, leg = with_legend_row(PAGE_IN, 3.7, 2, n, 2, height_ratios=[1.0, 1.0])
    for j, d in enumerate(data):
        top, bot = axes[0, j], axes[1, j]
        top.loglog(d["w"], d["full"], color="k", lw=1.6)
        top.loglog(d["w"], d["reduced"], color=style.OKABE_ITO["orange"], lw=1.1, ls="--")
        top.text(0.04, 0.06, f"{d['name']}: {d['order_full']} → {d['order_reduced']} states",
                 transform=top.transAxes, ha="left", va="bottom",
                 bbox=dict(fc="white", ec="none", alpha=0.85, pad=1.0))
        bot.loglog(d["w"], d["error"], color=style.OKABE_ITO["blue"], lw=1.0)
        bot.axhline(d["error_hinf"], color=style.OKABE_ITO["vermillion"], lw=0.9, ls="-.")
        bot.axhline(d["error_bound"], color=style.OKABE_ITO["green"], lw=0.9, ls=":")
        lo = max(float(np.min(d["error"])), d["error_hinf"] * 1e-4)
        bot.set_ylim(lo, d["error_bound"] * 3.0)
        for ax in (top, bot):
            ax.set_xlim(d["w"][0], d["w"][-1])
            ax.set_xticks([1e-3, 1e-1, 1e1])
            style.log_ticks(ax, x=True, y=True)
            ax.grid(True, which="major")
        bot.set_xlabel("ω [rad/s]")
        if j == 0:
            top.set_ylabel("gain [pu/pu]")
            bot.set_ylabel("error gain [pu/pu]")
    legend_axes(fig, leg, handles, 3)
    return fig


def _margin_text(loop):
    """'PM 114°/115°, GM ∞/∞' for a region of ffr.analysis/1's primary_loops: the loop with
    the other regions' primary closed / the region isolated (PM none: |L| never crosses 1)."""
    def pm(m):
        return "none" if m["phase_margin_deg"] is None else f"{m['phase_margin_deg']:.0f}°"

    def gm(m):
        return "∞" if m["gain_margin_db"] is None else f"{m['gain_margin_db']:.1f} dB"
    a, b = loop["interconnected"], loop["isolated"]
    return f"PM {pm(a)}/{pm(b)}, GM {gm(a)}/{gm(b)}"


def analysis_figure(doc):
    """The analysis of a design (ffr analyze, docs/analyze.md), one column per region. Top: the
    gain of the full and the reduced model from ΔP_i to Δf_i (interconnected, no IBR control);
    middle: their phase; bottom: the primary loop gain |L_i(jω)|, the other regions' loops
    closed (solid) and the region isolated (dash-dot), the crossover of the smallest phase
    margin marked and the margins above the panel (the isolated region's after the slash)."""
    w = np.array(doc["frequency_grid"]["w_rad_s"])
    responses = doc["frequency_responses"]["regions"]
    loops = {r["name"]: r for r in doc["primary_loops"]["regions"]}
    n = len(responses)
    handles = [Line2D([], [], color="k", lw=1.6, label="full model"),
               Line2D([], [], color=style.OKABE_ITO["orange"], lw=1.1, ls="--", label="reduced model"),
               Line2D([], [], color=style.OKABE_ITO["blue"], lw=1.1,
                      label="loop Lᵢ = FᵢGᵢ, other regions' primary closed"),
               Line2D([], [], color=style.OKABE_ITO["vermillion"], lw=1.0, ls="-.",
                      label="loop Lᵢ, region isolated"),
               Line2D([], [], color=style.OKABE_ITO["blue"], marker="o", ms=3.5, ls="none",
                      label="gain crossover |Lᵢ| = 1")]
    fig, axes, leg = with_legend_row(PAGE_IN, 4.9, 3, n, 2)
    for j, r in enumerate(responses):
        gain, phase, loop = axes[0, j], axes[1, j], axes[2, j]
        gain.loglog(w, r["full"]["magnitude"], color="k", lw=1.6)
        gain.loglog(w, r["reduced"]["magnitude"], color=style.OKABE_ITO["orange"], lw=1.1, ls="--")
        phase.semilogx(w, r["full"]["phase_deg"], color="k", lw=1.6)
        phase.semilogx(w, r["reduced"]["phase_deg"], color=style.OKABE_ITO["orange"], lw=1.1, ls="--")
        loop.loglog(w, r["loop"]["magnitude"], color=style.OKABE_ITO["blue"], lw=1.1)
        loop.loglog(w, r["loop_isolated"]["magnitude"], color=style.OKABE_ITO["vermillion"], lw=1.0, ls="-.")
        loop.axhline(1.0, color=style.GREY, lw=0.6, ls=":")
        m = loops[r["name"]]
        for key, colour in (("interconnected", "blue"), ("isolated", "vermillion")):
            wc = m[key]["gain_crossover_rad_s"]
            if wc is not None:
                loop.plot([wc], [1.0], marker="o", ms=3.5, color=style.OKABE_ITO[colour], ls="none")
        panel_label(gain, r["name"])
        panel_label(loop, _margin_text(m))
        for ax in (gain, phase, loop):
            ax.set_xlim(w[0], w[-1])
            ax.set_xticks([t for t in (1e-3, 1e-1, 1e1, 1e3) if w[0] <= t <= w[-1]])
            ax.grid(True, which="major")
        style.log_ticks(gain, x=True, y=True)
        style.log_ticks(phase, x=True, y=False)
        style.log_ticks(loop, x=True, y=True)
        loop.set_xlabel("ω [rad/s]")
        if j == 0:
            gain.set_ylabel("|Δfᵢ/ΔPᵢ| [pu/pu]")
            phase.set_ylabel("∠Δfᵢ/ΔPᵢ [°]")
            loop.set_ylabel("|Lᵢ| [pu/pu]")
    legend_axes(fig, leg, handles, 3)
    return fig
