#!/usr/bin/env python3
"""One closed-loop run in the paper's style: frequencies (Hz, UFLS line, MPC instants dashed)
and, below, the IBR signals (primary, MPC setpoint and total injection per region).

Usage: closed_loop_figure.py --run OUTDIR --out FIG.png [--title T] [--regions A,B]
       [--signals frequency|power|both] [--tmax S]

Reads OUTDIR/timeseries.csv, OUTDIR/metrics.json and, when present, OUTDIR/mpc_log.csv (the
output folder of `ffr simulate`).
"""
import argparse

import atomic  # noqa: E402  (results/plot/atomic.py)
import runs  # noqa: E402  (results/plot/runs.py)
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--title", default="")
    ap.add_argument("--regions", default="", help="comma-separated subset (default: all)")
    ap.add_argument("--signals", default="both", choices=["frequency", "power", "both"])
    ap.add_argument("--tmax", type=float, default=0.0)
    args = ap.parse_args()
    cols, metrics, instants = runs.read_run(args.run)
    regions = [r["name"] for r in metrics["regions"]]
    if args.regions:
        regions = [r for r in regions if r in args.regions.split(",")]
    panels = {"frequency": 1, "power": 1, "both": 2}[args.signals]
    fig, axes = plt.subplots(panels, 1, figsize=(8, 3.2 * panels + 0.6), dpi=120, sharex=True,
                             squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    t = cols["t_s"]
    k = 0
    if args.signals in ("frequency", "both"):
        ax = axes[k][0]
        k += 1
        for i, name in enumerate(regions):
            ax.plot(t, cols[f"df_{name}_hz"], color=colours[i % len(colours)], lw=1.3, label=name)
        ufls = metrics["ufls_deviation_hz"]
        ax.axhline(ufls, color="k", lw=1.0, ls=":", label=f"UFLS ({ufls:+.2f} Hz)")
        ax.set_ylabel("Δf [Hz]")
        ax.legend(loc="lower right", fontsize=8, ncol=2)
    if args.signals in ("power", "both"):
        ax = axes[k][0]
        for i, name in enumerate(regions):
            c = colours[i % len(colours)]
            ax.plot(t, cols[f"mu_{name}_pu"], color=c, lw=1.3, label=f"{name} total")
            ax.plot(t, cols[f"u_prim_{name}_pu"], color=c, lw=0.9, ls="--", label=f"{name} primary")
            ax.plot(t, cols[f"u_mpc_{name}_pu"], color=c, lw=0.9, ls="-.", label=f"{name} MPC")
        ax.set_ylabel("IBR injection [pu of rating]")
        ax.legend(loc="upper right", fontsize=7, ncol=len(regions))
    for row in axes:
        ax = row[0]
        for j, ti in enumerate(instants):
            ax.axvline(ti, color="0.5", lw=0.8, ls="--", label="MPC instants" if j == 0 else None)
        ax.grid(True, alpha=0.3)
        if args.tmax > 0:
            ax.set_xlim(0, args.tmax)
    axes[-1][0].set_xlabel("time [s]")
    axes[0][0].set_title(args.title)
    fig.tight_layout()
    atomic.save_png(fig, args.out)


if __name__ == "__main__":
    main()
