"""Figures of `ffr simulate` run folders: the paper's Figs. 2, 7-12 and `ffr plot` (docs/plot.md).

Every function takes loaded runs (runs.Run) and returns a matplotlib figure at its print size.
"""
import numpy as np
from matplotlib.lines import Line2D

import style
from style import COLUMN_IN, PAGE_IN, DF_LABEL, T_LABEL, MU_LABEL


def region_colours(regions):
    return {r: style.SERIES[i % len(style.SERIES)] for i, r in enumerate(regions)}


def draw_ufls(ax, ufls_hz):
    ax.axhline(ufls_hz, color=style.UFLS_COLOUR, lw=0.9, ls=":", zorder=1)
    return Line2D([], [], color=style.UFLS_COLOUR, lw=0.9, ls=":", label=f"UFLS ({style.hz(ufls_hz)} Hz)")


def draw_instants(ax, instants, tmax):
    """The SCADA (MPC solve) instants as thin dashed vertical lines; the legend handle, or None."""
    shown = [t for t in instants if tmax is None or t <= tmax]
    for t in shown:
        ax.axvline(t, color=style.GREY, lw=0.5, ls=(0, (3, 2)), zorder=0)
    if not shown:
        return None
    return Line2D([], [], color=style.GREY, lw=0.5, ls=(0, (3, 2)), label="MPC (SCADA) instants")


def event_label(t, region, change):
    """A load event as the legend names it: ΔP < 0 (generation minus load) is a load increase."""
    sign = "+" if change < 0 else "−"
    return f"{sign}{abs(change):.3g} pu load, {region}, {t:g} s"


def draw_events(ax, events, colours, with_labels=True):
    """Load events as triangles on the top edge (the region's colour) and a dotted vertical line;
    their legend handles."""
    handles = []
    for t, region, change in events:
        c = colours.get(region, "k")
        ax.axvline(t, color=c, lw=0.7, ls=(0, (1, 1.5)), zorder=1)
        ax.plot([t], [1.0], marker="v", ms=5, color=c, mec="k", mew=0.4, ls="none",
                transform=ax.get_xaxis_transform(), clip_on=False, zorder=5)
        if with_labels:
            handles.append(Line2D([], [], marker="v", ms=5, color=c, mec="k", mew=0.4, ls=(0, (1, 1.5)),
                                  lw=0.7, label=event_label(t, region, change)))
    return handles


def grid_labels(ax, k, n, ncols, ylabel):
    """Axis labels of panel k of n in a grid of ncols columns: the y label on the first column,
    the time label and tick labels on the bottom row only."""
    if k % ncols == 0:
        ax.set_ylabel(ylabel)
    if k >= n - ncols:
        ax.set_xlabel(T_LABEL)
    else:
        ax.tick_params(labelbottom=False)


def panel_label(ax, text):
    """The name of a panel, above its top left corner (outside the data). A text, not a title:
    matplotlib places titles by measuring the axes at every draw (a tenth of the figure's time)."""
    ax.text(0.0, 1.0, text, transform=ax.transAxes, ha="left", va="bottom")


def region_handles(colours, lw=1.2):
    return [Line2D([], [], color=c, lw=lw, label=r) for r, c in colours.items()]


def style_handle(ls, label, lw=1.0):
    return Line2D([], [], color="k", lw=lw, ls=ls, label=label)


def frequency_panel(ax, run, colours, tmax, ls="-", lw=1.1):
    sel = run.t <= tmax if tmax else slice(None)
    for r, c in colours.items():
        ax.plot(run.t[sel], run.df(r)[sel], color=c, lw=lw, ls=ls)
    ax.set_ylabel(DF_LABEL)


def time_axis(ax, tmax):
    """0 to tmax, ticks at steps of 1, 2 or 5 (not 2.5)."""
    from matplotlib.ticker import MaxNLocator
    ax.set_xlim(0.0, tmax)
    ax.xaxis.set_major_locator(MaxNLocator(nbins=6, steps=[1, 2, 5, 10]))


def legend_axes(fig, gs, handles, ncol):
    """A legend in its own row of the grid (above the panels), outside every axes."""
    ax = fig.add_subplot(gs)
    ax.axis("off")
    ax.legend(handles=handles, loc="center", ncol=ncol, borderaxespad=0.0, handlelength=1.8,
              columnspacing=0.9)
    return ax


def with_legend_row(width, height, nrows, ncols, legend_rows, sharex=False, sharey=False,
                    height_ratios=None):
    """A figure with a legend row on top and nrows x ncols panels; returns (fig, axes, legend_gs).
    The legend row is about 0.16 in per line of entries."""
    fig = style.plt.figure(figsize=(width, height))
    leg_h = 0.17 * legend_rows + 0.04
    ratios = [leg_h] + (height_ratios or [(height - leg_h) / nrows] * nrows)
    gs = fig.add_gridspec(nrows + 1, ncols, height_ratios=ratios)
    axes = np.empty((nrows, ncols), dtype=object)
    for i in range(nrows):
        for j in range(ncols):
            kw = {}
            if sharex and (i or j):
                kw["sharex"] = axes[0, 0]
            if sharey and (i or j):
                kw["sharey"] = axes[0, 0]
            axes[i, j] = fig.add_subplot(gs[i + 1, j], **kw)
    return fig, axes, gs[0, :]


def frequency_figure(runs, labels, tmax, events=True, width=COLUMN_IN, axes_height=2.0,
                     styles=("-", "--", "-.", ":"), event_run=0):
    """All regions' Δf, one colour per region and one line style per run (solid first): Figs. 2, 7,
    9 (frequency), 11. SCADA instants of the first run and load events read from it."""
    regions = runs[0].regions
    colours = region_colours(regions)
    handles = region_handles(colours)
    if len(runs) > 1:
        handles += [style_handle(styles[k % len(styles)], labels[k]) for k in range(len(runs))]
    ev = runs[event_run].events() if events else []
    n_entries = len(handles) + 1 + (1 if runs[0].instants else 0) + len(ev)
    ncol = 2
    rows = (n_entries + ncol - 1) // ncol
    fig, axes, leg = with_legend_row(width, round(axes_height + 0.17 * rows + 0.1, 2), 1, 1, rows)
    ax = axes[0, 0]
    for k, run in enumerate(runs):
        frequency_panel(ax, run, colours, tmax, ls=styles[k % len(styles)],
                        lw=1.1 if k == 0 else 0.9)
    handles.append(draw_ufls(ax, runs[0].metrics["ufls_deviation_hz"]))
    h = draw_instants(ax, runs[0].instants, tmax)
    if h:
        handles.append(h)
    handles += draw_events(ax, ev, colours)
    time_axis(ax, tmax or float(runs[0].t[-1]))
    ax.set_xlabel(T_LABEL)
    legend_axes(fig, leg, handles, ncol)
    return fig


def injection_figure(run, tmax, band=None):
    """Fig. 8: the IBR injection of every region, one panel each: primary, MPC setpoint and the
    total, each in its own colour (and dash), the SCADA instants and the scheduled band."""
    regions = run.regions
    ncols = 2
    nrows = (len(regions) + 1) // 2
    handles = [Line2D([], [], lw=1.1, **style.SIGNAL_STYLE["primary"], label="primary"),
               Line2D([], [], lw=1.1, **style.SIGNAL_STYLE["mpc"], label="MPC setpoint"),
               Line2D([], [], lw=1.3, **style.SIGNAL_STYLE["total"], label="total injection")]
    if band:
        handles.append(Line2D([], [], color=style.OKABE_ITO["vermillion"], lw=0.8, ls=style.BAND_LS,
                              label="scheduled band b/λᵢ"))
    handles.append(Line2D([], [], color=style.GREY, lw=0.5, ls=(0, (3, 2)), label="MPC (SCADA) instants"))
    fig, axes, leg = with_legend_row(PAGE_IN, 1.35 * nrows + 0.3, nrows, ncols, 1, sharex=True)
    sel = run.t <= tmax
    for k, r in enumerate(regions):
        ax = axes.flat[k]
        ax.plot(run.t[sel], run.cols[f"u_prim_{r}_pu"][sel], lw=1.1, **style.SIGNAL_STYLE["primary"])
        ax.plot(run.t[sel], run.cols[f"u_mpc_{r}_pu"][sel], lw=1.1, **style.SIGNAL_STYLE["mpc"])
        ax.plot(run.t[sel], run.cols[f"mu_{r}_pu"][sel], lw=1.3, **style.SIGNAL_STYLE["total"])
        if band:
            ax.axhline(band[r], color=style.OKABE_ITO["vermillion"], lw=0.8, ls=style.BAND_LS)
        draw_instants(ax, run.instants, tmax)
        time_axis(ax, tmax)
        panel_label(ax, r)
        grid_labels(ax, k, len(regions), ncols, "injection [pu]")
    legend_axes(fig, leg, handles, len(handles))
    return fig


def no_primary_figure(run, open_loop, tmax, band=None):
    """Fig. 9: Δf with (solid, MPC only) and without (dashed) IBR support, and below each
    region's injection (the MPC setpoint: there is no primary) against its scheduled band."""
    regions = run.regions
    colours = region_colours(regions)
    handles = region_handles(colours) + [style_handle("-", "with IBR (MPC only)"),
                                         style_handle("--", "without IBR support")]
    ev = run.events()
    handles.append(None)  # UFLS, below
    if band:
        handles.append(Line2D([], [], color=style.GREY, lw=0.8, ls=style.BAND_LS,
                              label="band b/λᵢ (region colour)"))
    n_entries = len(handles) + 1 + len(ev)
    fig, axes, leg = with_legend_row(COLUMN_IN, 4.2, 2, 1, (n_entries + 1) // 2, sharex=True,
                                     height_ratios=None)
    top, bottom = axes[0, 0], axes[1, 0]
    frequency_panel(top, run, colours, tmax)
    frequency_panel(top, open_loop, colours, tmax, ls="--", lw=0.9)
    handles[handles.index(None)] = draw_ufls(top, run.metrics["ufls_deviation_hz"])
    h = draw_instants(top, run.instants, tmax)
    handles.append(h)
    handles += draw_events(top, ev, colours)
    sel = run.t <= tmax
    for r, c in colours.items():
        bottom.plot(run.t[sel], run.cols[f"mu_{r}_pu"][sel], color=c, lw=1.1)
        if band:
            bottom.axhline(band[r], color=c, lw=0.8, ls=style.BAND_LS)
    draw_instants(bottom, run.instants, tmax)
    bottom.set_ylabel(MU_LABEL.replace("IBR injection", "MPC injection"))
    bottom.set_xlabel(T_LABEL)
    top.tick_params(labelbottom=False)
    for ax in (top, bottom):
        time_axis(ax, tmax)
    legend_axes(fig, leg, [h for h in handles if h is not None], 2)
    return fig


def damping_figure(runs, damping, region, tmax):
    """Fig. 10: one region's Δf for each damping value, with an inset on the nadirs (each
    nadir marked) and the UFLS line."""
    colours = [style.SERIES[i % len(style.SERIES)] for i in range(len(runs))]
    markers = ["o", "s", "^", "D", "v", "P", "X", "*"]
    handles = [Line2D([], [], color=c, lw=1.1, marker=markers[i % len(markers)], ms=3.5,
                      label=f"Dᵢ = {d:.1f} pu") for i, (c, d) in enumerate(zip(colours, damping))]
    fig, axes, leg = with_legend_row(COLUMN_IN, 2.8, 1, 1, 2)
    ax = axes[0, 0]
    inset = ax.inset_axes([0.56, 0.3, 0.41, 0.45])
    nadirs = []
    for i, (run, c) in enumerate(zip(runs, colours)):
        sel = run.t <= tmax
        ax.plot(run.t[sel], run.df(region)[sel], color=c, lw=1.0)
        inset.plot(run.t[sel], run.df(region)[sel], color=c, lw=1.0)
        k = int(np.argmin(run.df(region)))
        nadirs.append((float(run.t[k]), float(run.df(region)[k])))
        inset.plot([run.t[k]], [run.df(region)[k]], marker=markers[i % len(markers)], ms=3.5,
                   color=c, mec="k", mew=0.3, ls="none", zorder=5)
    handles.append(draw_ufls(ax, runs[0].metrics["ufls_deviation_hz"]))
    ts = [n[0] for n in nadirs]
    vs = [n[1] for n in nadirs]
    span = max(vs) - min(vs)
    pad = max(span * 0.6, 0.002)
    inset.set_xlim(min(ts) - 0.35, max(ts) + 0.35)
    inset.set_ylim(min(vs) - pad, max(vs) + pad)
    from matplotlib.ticker import MaxNLocator
    inset.xaxis.set_major_locator(MaxNLocator(3))
    inset.yaxis.set_major_locator(MaxNLocator(3))
    inset.text(0.5, 1.0, "nadirs", transform=inset.transAxes, ha="center", va="bottom")
    ax.indicate_inset_zoom(inset, edgecolor="0.3", lw=0.5)
    time_axis(ax, tmax)
    ax.set_xlabel(T_LABEL)
    ax.set_ylabel(f"Δf {region} [Hz]")
    legend_axes(fig, leg, handles, 3)
    return fig, nadirs


def profile_figure(run, region, tmax=None):
    """Fig. 12: every region's Δf and, below, the disturbance profile of `region` (the true ΔP
    with its noise), the SCADA instants in both."""
    regions = run.regions
    colours = region_colours(regions)
    tmax = tmax or float(run.t[-1])
    handles = region_handles(colours)
    rows = (len(regions) + 3 + 1) // 2
    fig, axes, leg = with_legend_row(COLUMN_IN, round(3.1 + 0.17 * rows, 2), 2, 1, rows,
                                     sharex=True, height_ratios=[1.7, 1.0])
    top, bottom = axes[0, 0], axes[1, 0]
    frequency_panel(top, run, colours, tmax)
    handles.append(draw_ufls(top, run.metrics["ufls_deviation_hz"]))
    h = draw_instants(top, run.instants, tmax)
    if h:
        handles.append(h)
    draw_instants(bottom, run.instants, tmax)
    dp = run.cols[f"dp_{region}_pu"]
    # Plotted as a load (the paper's profile): load change = −(generation − load).
    bottom.plot(run.t, -dp, color=colours[region], lw=0.8, drawstyle="steps-post")
    handles.append(Line2D([], [], color=colours[region], lw=0.8,
                          label=f"load change, {region}"))
    bottom.set_ylabel(f"load {region} [pu]")
    bottom.set_xlabel(T_LABEL)
    for ax in (top, bottom):
        time_axis(ax, tmax)
    top.tick_params(labelbottom=False)
    legend_axes(fig, leg, handles, 2)
    return fig


def generic_figure(runs, labels, tmax=None, regions=None, width=None):
    """`ffr plot`: one run (Δf with UFLS, SCADA instants and load events; the IBR injection of
    a closed-loop run; the true disturbance), or several (one panel per region, one colour per
    run)."""
    all_regions = runs[0].regions
    regions = regions or all_regions
    if len(runs) == 1:
        return single_run_figure(runs[0], tmax, regions, width or COLUMN_IN)
    return comparison_figure(runs, labels, tmax, regions, width or PAGE_IN)


def single_run_figure(run, tmax, regions, width):
    colours = {r: c for r, c in region_colours(run.regions).items() if r in regions}
    tmax = tmax or float(run.t[-1])
    ev = run.events()
    few = len(ev) <= 6
    loaded = [r for r in run.regions if np.any(run.cols[f"dp_{r}_pu"] != 0.0)]
    nrows = 1 + (1 if run.closed_loop else 0) + (0 if few else 1)
    handles = region_handles(colours)
    n_entries = len(handles) + 2 + (len(ev) if few else 0)
    ncol = 2 if width < 5 else 4
    rows = (n_entries + ncol - 1) // ncol
    ratios = [1.6] + [1.0] * (nrows - 1)
    fig, axes, leg = with_legend_row(width, round(2.0 + 1.0 * (nrows - 1) + 0.17 * rows, 2), nrows,
                                     1, rows, sharex=True, height_ratios=ratios)
    ax = axes[0, 0]
    frequency_panel(ax, run, colours, tmax)
    handles.append(draw_ufls(ax, run.metrics["ufls_deviation_hz"]))
    h = draw_instants(ax, run.instants, tmax)
    if h:
        handles.append(h)
    if few:
        handles += draw_events(ax, ev, colours)
    row = 1
    sel = run.t <= tmax
    if run.closed_loop:
        b = axes[row, 0]
        for r, c in colours.items():
            b.plot(run.t[sel], run.cols[f"mu_{r}_pu"][sel], color=c, lw=1.0)
        draw_instants(b, run.instants, tmax)
        b.set_ylabel("IBR injection\n[pu of rating]")
        row += 1
    if not few:
        b = axes[row, 0]
        for r in loaded:
            b.plot(run.t[sel], -run.cols[f"dp_{r}_pu"][sel], color=region_colours(run.regions)[r],
                   lw=0.8, drawstyle="steps-post")
        b.set_ylabel("load change [pu]")
    for a in axes[:, 0]:
        time_axis(a, tmax)
    for a in axes[:-1, 0]:
        a.tick_params(labelbottom=False)
    axes[-1, 0].set_xlabel(T_LABEL)
    legend_axes(fig, leg, handles, ncol)
    return fig


def comparison_figure(runs, labels, tmax, regions, width):
    colours = [style.SERIES[i % len(style.SERIES)] for i in range(len(runs))]
    styles = ["-", "--", "-.", ":"]
    tmax = tmax or min(float(r.t[-1]) for r in runs)
    ncols = 2 if len(regions) > 1 else 1
    nrows = (len(regions) + ncols - 1) // ncols
    handles = [Line2D([], [], color=c, lw=1.1, ls=styles[k % len(styles)], label=labels[k])
               for k, c in enumerate(colours)]
    handles.append(Line2D([], [], color=style.UFLS_COLOUR, lw=0.9, ls=":", label="UFLS"))
    ncol = min(len(handles), 3)
    fig, axes, leg = with_legend_row(width, 0.5 + 1.5 * nrows, nrows, ncols,
                                     (len(handles) + ncol - 1) // ncol, sharex=True)
    for k, r in enumerate(regions):
        ax = axes.flat[k]
        for j, (run, c) in enumerate(zip(runs, colours)):
            sel = run.t <= tmax
            ax.plot(run.t[sel], run.df(r)[sel], color=c, lw=1.0, ls=styles[j % len(styles)])
        draw_ufls(ax, runs[0].metrics["ufls_deviation_hz"])
        time_axis(ax, tmax)
        panel_label(ax, r)
        grid_labels(ax, k, len(regions), ncols, DF_LABEL)
    for ax in axes.flat[len(regions):]:
        ax.axis("off")
    legend_axes(fig, leg, handles, ncol)
    return fig


# ---- Remark 3 hand-over (Remark 3) ------------------------------------------------------------------
def handover_figure(without, with_handover, tmax, t_zoom=2.0):
    """The deadband pair: Δf of every region without (dashed) and with (solid) the hand-over,
    enlarged after t_zoom around the band ±b (dash-dot-dot), and below the total IBR injection μ
    of every region; a black dotted line at the hand-over instant."""
    regions = with_handover.regions
    colours = region_colours(regions)
    band = with_handover.metrics["deadband"]["band_hz"]
    t_h = with_handover.metrics["handover"].get("time_s")
    handles = region_handles(colours) + [style_handle("--", "deadband, no hand-over"),
                                         style_handle("-", "deadband + hand-over"),
                                         Line2D([], [], color=style.GREY, lw=0.8, ls=style.BAND_LS,
                                                label=f"deadband ±{band * 1e3:g} mHz")]
    if t_h is not None:
        handles.append(Line2D([], [], color="k", lw=0.8, ls=":", label=f"hand-over ({t_h:g} s)"))
    fig, axes, leg = with_legend_row(COLUMN_IN, 5.0, 3, 1, (len(handles) + 1) // 2, sharex=False)
    full, zoom, inj = axes[0, 0], axes[1, 0], axes[2, 0]
    for ax, t0 in ((full, 0.0), (zoom, t_zoom)):
        for run, ls, lw in ((without, "--", 0.9), (with_handover, "-", 1.1)):
            sel = (run.t >= t0) & (run.t <= tmax)
            for r, c in colours.items():
                ax.plot(run.t[sel], run.df(r)[sel], color=c, ls=ls, lw=lw)
        ax.set_ylabel(DF_LABEL)
    for s in (-1.0, 1.0):
        zoom.axhline(s * band, color=style.GREY, lw=0.8, ls=style.BAND_LS)
    lo = min(float(np.min(run.df(r)[run.t >= t_zoom])) for run in (without, with_handover) for r in regions)
    hi = max(float(np.max(run.df(r)[run.t >= t_zoom])) for run in (without, with_handover) for r in regions)
    pad = 0.1 * max(hi - lo, 2 * band)
    zoom.set_ylim(min(lo, -band) - pad, max(hi, band) + pad)
    zoom.set_xlim(t_zoom, tmax)
    for run, ls, lw in ((without, "--", 0.9), (with_handover, "-", 1.1)):
        sel = run.t <= tmax
        for r, c in colours.items():
            inj.plot(run.t[sel], run.cols[f"mu_{r}_pu"][sel], color=c, ls=ls, lw=lw)
    inj.set_ylabel(MU_LABEL.replace(" of rating", ""))
    inj.set_xlabel(T_LABEL)
    for ax in (full, inj):
        time_axis(ax, tmax)
    if t_h is not None:
        for ax in (full, zoom, inj):
            ax.axvline(t_h, color="k", lw=0.8, ls=":", zorder=1)
    panel_label(zoom, f"after {t_zoom:g} s")
    legend_axes(fig, leg, handles, 2)
    return fig
