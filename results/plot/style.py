"""The shared style of every ffr figure (docs/plot.md): IEEE sizes, fonts, the Okabe-Ito palette,
readable names, and the saving of a figure as PDF and 300-dpi PNG with its smallest font size.

A figure is one column (3.5 in) or one page (7.16 in) wide and is drawn at that size, so the
fonts (8 pt and more) are the printed sizes. Titles are not drawn: captions belong in the text
(figures.md). Legends go outside the data, above the axes.
"""
import io
import math
import os

import atomic  # results/plot/atomic.py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.text import Text  # noqa: E402

COLUMN_IN = 3.5   # IEEE column width
PAGE_IN = 7.16    # IEEE two-column (page) width
DPI = 300         # PNG resolution
MIN_FONT_PT = 8.0
FONT_PT = 8.0

# Okabe & Ito (2008), "Color universal design": distinguishable with every common colour-vision
# deficiency. Yellow (#F0E442) is kept last: it is faint on white.
OKABE_ITO = {"black": "#000000", "orange": "#E69F00", "sky": "#56B4E9", "green": "#009E73",
             "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00", "purple": "#CC79A7"}
SERIES = [OKABE_ITO[c] for c in ("blue", "vermillion", "green", "purple", "orange", "sky",
                                 "black", "yellow")]
# The IBR signals (Figs. 8, 9): one colour each, and a dash pattern as well, for grey-scale print.
SIGNAL_STYLE = {"primary": dict(color=OKABE_ITO["orange"], ls="--"),
                "mpc": dict(color=OKABE_ITO["blue"], ls="-."),
                "total": dict(color=OKABE_ITO["black"], ls="-")}
GREY = "0.55"         # SCADA (MPC) instants
BAND_LS = (0, (4, 1, 1, 1, 1, 1))  # the scheduled band (dash-dot-dot: UFLS is dotted)
UFLS_COLOUR = OKABE_ITO["black"]  # dotted: the regions take the colours

# Readable names for the internal ones (study variants, controller modes, sweep axes, designs).
NAMES = {
    "full": "primary + MPC",
    "primary_only": "primary only",
    "pi_agc": "primary + PI-AGC",
    "no_ibr_support": "no IBR support",
    "open_loop": "no IBR support",
    "mpc_only": "MPC only (no primary)",
    "primary_and_mpc": "primary + MPC",
    "primary_and_pi_agc": "primary + PI-AGC",
    "pi_agc_only": "PI-AGC only",
    "damping_pu": "damping Dᵢ [pu]",
    "worst_min_deviation_hz": "worst minimum Δf [Hz]",
    "settling_time_s": "settling time [s]",
    "effort": "control effort, 0-30 s [pu s]",
    "paper-problem": "paper's problem",
    "UFLS-constrained": "nadir ≥ UFLS + 0.01 Hz",
}

DF_LABEL = "Δf [Hz]"
T_LABEL = "time [s]"
MU_LABEL = "IBR injection [pu of rating]"


def hz(value):
    """A signed value with a true minus sign, as the tick labels have: −0.15."""
    return f"{value:+.2f}".replace("-", "−")


def name(key):
    """The readable name of an internal one (itself when there is none)."""
    return NAMES.get(key, key)


def apply():
    plt.rcParams.update({
        "font.size": FONT_PT, "axes.labelsize": FONT_PT, "axes.titlesize": FONT_PT,
        "xtick.labelsize": FONT_PT, "ytick.labelsize": FONT_PT, "legend.fontsize": FONT_PT,
        "legend.title_fontsize": FONT_PT, "figure.titlesize": FONT_PT,
        "font.family": "DejaVu Sans", "mathtext.fontset": "dejavusans",
        "lines.linewidth": 1.0, "axes.linewidth": 0.6, "grid.linewidth": 0.4,
        "xtick.major.width": 0.6, "ytick.major.width": 0.6, "xtick.major.size": 2.5,
        "ytick.major.size": 2.5, "axes.grid": True, "grid.alpha": 0.35,
        "axes.prop_cycle": matplotlib.cycler(color=SERIES),
        "legend.frameon": False, "legend.handlelength": 2.2, "legend.columnspacing": 1.0,
        "legend.handletextpad": 0.4, "legend.borderaxespad": 0.2, "legend.labelspacing": 0.25,
        "axes.xmargin": 0.0, "figure.dpi": DPI, "savefig.dpi": DPI,
        "pdf.fonttype": 3,  # subset Type 3 fonts: small files, fast to write
        # No mathtext: labels use Unicode (Δf, λᵢ, H∞), so every glyph is the 8-pt text itself
        # (mathtext subscripts would be 0.7 of it) and no TeX parser runs.
        "text.parse_math": False,
        "figure.constrained_layout.use": True,
        "figure.constrained_layout.h_pad": 0.02, "figure.constrained_layout.w_pad": 0.02,
    })


def figure(width_in, height_in, nrows=1, ncols=1, **kw):
    """A figure of exactly width x height inches (constrained layout keeps it that size)."""
    fig, axes = plt.subplots(nrows, ncols, figsize=(width_in, height_in), squeeze=False, **kw)
    return fig, axes


def legend_above(ax, handles=None, labels=None, ncol=3, **kw):
    """A legend above the axes, outside the data; constrained layout makes room for it."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    return ax.legend(handles, labels, loc="lower left", bbox_to_anchor=(0.0, 1.01, 1.0, 0.1),
                     mode="expand", ncol=ncol, borderaxespad=0.0, **kw)


SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def power_of_ten(value, _pos=None):
    """A log-axis tick label as Unicode text, 10⁻³ (matplotlib's own needs mathtext)."""
    if value <= 0:
        return ""
    e = math.log10(value)
    return f"10{str(round(e)).translate(SUPERSCRIPT)}" if abs(e - round(e)) < 1e-9 else ""


def log_ticks(ax, x=False, y=True):
    """Decade labels in Unicode on the log axes of ax, no minor ticks (making their many tick
    objects costs a third of a log figure's time)."""
    from matplotlib.ticker import FuncFormatter, NullLocator
    for on, axis in ((x, ax.xaxis), (y, ax.yaxis)):
        if on:
            axis.set_major_formatter(FuncFormatter(power_of_ten))
            axis.set_minor_locator(NullLocator())


def smallest_font_pt(fig):
    """The smallest size (pt) of any visible, non-empty text of the figure (tick labels, legend
    entries, annotations). Call it after a draw: tick labels are made when the figure is drawn."""
    sizes = [t.get_fontsize() for t in fig.findobj(Text)
             if t.get_visible() and t.get_text().strip() and t.get_figure() is fig]
    return min(sizes) if sizes else None


def save(fig, stem, formats=("pdf", "png")):
    """Writes fig as STEM.pdf and STEM.png (300 dpi), each atomically (atomic.py), at the figure's
    own size (no tight bounding box: it would change the size). Returns the manifest entry."""
    os.makedirs(os.path.dirname(os.path.abspath(stem)) or ".", exist_ok=True)
    files = []
    for fmt in formats:
        path = f"{stem}.{fmt}"
        buf = io.BytesIO()
        # No creation date: the same inputs give the same bytes.
        meta = {"CreationDate": None} if fmt == "pdf" else ({"Date": None} if fmt == "svg" else {})
        # PNG: zlib level 1 instead of 6 (PIL's default): half the encoding time, files 20 % larger.
        extra = {"pil_kwargs": {"compress_level": 1}} if fmt == "png" else {}
        fig.savefig(buf, format=fmt, dpi=DPI, metadata=meta, **extra)
        # The layout is in figure coordinates, the same at any dpi: keep the first one (a
        # constrained layout costs as much as drawing the figure).
        fig.set_layout_engine("none")
        with atomic.open_atomic(path, "wb") as f:
            f.write(buf.getvalue())
        files.append(os.path.basename(path))
    w, h = fig.get_size_inches()
    entry = {"files": files, "width_in": round(float(w), 4), "height_in": round(float(h), 4),
             "dpi": DPI, "min_font_pt": smallest_font_pt(fig)}
    plt.close(fig)
    return entry


def save_as(fig, path):
    """Writes fig to one file, its format from the extension (.pdf, .png, .svg)."""
    stem, ext = os.path.splitext(path)
    return save(fig, stem, formats=(ext[1:].lower(),))
