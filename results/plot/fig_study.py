"""Figures of a study folder (`ffr study run`, docs/study.md): a sweep (the worst minimum Δf of
each variant against the first axis) or a Monte Carlo study (box plots per variant of the worst
minimum Δf, the settling time and the control effort, with the share of cases above UFLS)."""
import csv
import os

from matplotlib.lines import Line2D

import style
from fig_runs import legend_axes, with_legend_row
from style import COLUMN_IN, PAGE_IN


def read_cases(folder):
    with open(os.path.join(folder, "cases.csv"), newline="") as f:
        return list(csv.DictReader(f))


def study_figure(folder, ufls_hz):
    rows = read_cases(folder)
    variants = list(dict.fromkeys(r["variant"] for r in rows))
    header = list(rows[0].keys())
    if "event1_region" not in header:
        return sweep_figure(rows, variants, header[2], ufls_hz)
    return monte_carlo_figure(rows, variants, ufls_hz)


def sweep_figure(rows, variants, axis, ufls_hz):
    markers = ["o", "s", "^", "D"]
    handles = []
    fig, axes, leg = with_legend_row(COLUMN_IN, 2.3, 1, 1, 1)
    ax = axes[0, 0]
    for k, v in enumerate(variants):
        pts = [(float(r[axis]), float(r["worst_min_deviation_hz"])) for r in rows if r["variant"] == v]
        c = style.SERIES[k % len(style.SERIES)]
        ax.plot(*zip(*pts), marker=markers[k % len(markers)], ms=4, color=c, lw=1.0)
        handles.append(Line2D([], [], color=c, marker=markers[k % len(markers)], ms=4,
                              label=style.name(v)))
    ax.axhline(ufls_hz, color=style.UFLS_COLOUR, lw=0.9, ls=":")
    handles.append(Line2D([], [], color=style.UFLS_COLOUR, lw=0.9, ls=":", label=f"UFLS ({style.hz(ufls_hz)} Hz)"))
    ax.set_xlabel(style.name(axis))
    ax.set_ylabel(style.name("worst_min_deviation_hz"))
    ax.margins(x=0.05)
    legend_axes(fig, leg, handles, len(handles))
    return fig


def monte_carlo_figure(rows, variants, ufls_hz):
    series = ["worst_min_deviation_hz", "settling_time_s", "effort"]
    fig, axes, leg = with_legend_row(PAGE_IN, 2.7, 1, 3, 1)
    names = [style.name(v).replace(" + ", "\n+ ").replace(" only", "\nonly") for v in variants]
    for ax, col in zip(axes[0], series):
        data = [[float(r[col]) for r in rows if r["variant"] == v and r[col] != ""] for v in variants]
        ax.boxplot(data, labels=names, showfliers=True, widths=0.55,
                   medianprops=dict(color=style.OKABE_ITO["vermillion"], lw=1.2),
                   flierprops=dict(marker="o", ms=2.5, mec=style.OKABE_ITO["blue"], mew=0.5))
        ax.set_ylabel(style.name(col))
        ax.grid(True, axis="y")
        ax.grid(False, axis="x")
        if col == "worst_min_deviation_hz":
            ax.axhline(ufls_hz, color=style.UFLS_COLOUR, lw=0.9, ls=":")
            for i, v in enumerate(variants):
                vr = [r for r in rows if r["variant"] == v]
                share = 100.0 * sum(r["above_ufls"] == "1" for r in vr) / len(vr)
                ax.annotate(f"{share:.0f} %", (i + 1, 1.0), xycoords=("data", "axes fraction"),
                            xytext=(0, 2), textcoords="offset points", ha="center", va="bottom")
    handles = [Line2D([], [], color=style.UFLS_COLOUR, lw=0.9, ls=":", label=f"UFLS ({style.hz(ufls_hz)} Hz)"),
               Line2D([], [], color=style.OKABE_ITO["vermillion"], lw=1.2, label="median"),
               Line2D([], [], color="none", label=f"above the boxes (left): share of the {len(rows) // len(variants)} "
                                                  "cases above UFLS")]
    legend_axes(fig, leg, handles, 3)
    return fig
