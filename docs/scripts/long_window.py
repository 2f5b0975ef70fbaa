"""Long-window averages of runs that are not periodic, and their period means drawn.

For each run folder and start strain: the mean of the whole-period means of eta_r, Psi1r
and omega_0 from that strain on, its 95 % interval by batch means of the period means (5
batches, fdsusp.post.intervals.batch_means), their spread (standard deviation) and drift (slope
of a line through them, per unit strain); and FIGURE, the period means against the strain
with the interval as a band. The README's table of the densest and most elastic cases comes
from it:

    python docs/scripts/long_window.py docs/figures/issue16_r04_period_means.png \
        RUNS/r0.4_We1 15 RUNS/r0.4_We1.5 15 RUNS/r0.4_We2 15 RUNS/r0.4_We2.5 15
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from fdsusp.post.average import period_means
from fdsusp.post.intervals import batch_means
from fdsusp.post.plots import read_series

#: Batches of the batch means of a window (so at least as many whole periods in it).
BATCHES = 5
COLUMNS = {"eta_r": r"$\eta_r$ (period means)", "psi1_r": r"$\Psi_{1r}$ (period means)",
           "omega_0": r"$\omega/(-\dot\gamma)$"}


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("figure", help="the figure to write (PNG)")
    ap.add_argument("runs", nargs="+", metavar="RUN START",
                    help="a run folder and the strain its window starts at, repeated")
    args = ap.parse_args(argv)
    figure, rest = args.figure, args.runs
    if len(rest) % 2:
        ap.error(f"a run folder and a start strain each: {rest[-1]} has no start strain")
    if Path(figure).is_dir():
        ap.error(f"{figure}: a folder; give the figure's file")
    for folder, start in zip(rest[::2], rest[1::2]):
        if not (Path(folder) / "timeseries.csv").is_file():
            ap.error(f"{folder}: no timeseries.csv (not a run folder)")
        try:
            begin = float(start)
        except ValueError:
            ap.error(f"{folder}: start strain {start!r} is not a number")
        strain = read_series(Path(folder))["strain"]
        ok = np.isfinite(begin) and begin >= 0 and len(strain) > 0
        if not (ok and np.floor(strain[-1] - begin + 1e-9) >= BATCHES):
            ap.error(f"{folder}: start strain {start}: give a strain >= 0 with at least "
                     f"{BATCHES} whole periods after it (the run ends at strain "
                     f"{strain[-1] if len(strain) else 0:g})")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), dpi=120)
    for folder, start in zip(map(Path, rest[::2]), map(float, rest[1::2])):
        s = read_series(folder)
        print(f"{folder.name}: from strain {start:g} to {s['strain'][-1]:g}")
        for ax, c in zip(axes, COLUMNS):
            p = period_means(s["strain"], s[c], 1.0, 0.0)
            y = -p.mean if c == "omega_0" else p.mean
            line, = ax.plot(p.start + 0.5, y, ".-", ms=3, lw=0.8, label=folder.name)
            m = p.start >= start - 1e-9
            mean, ci = batch_means(y[m], BATCHES)
            ax.axhspan(mean - ci, mean + ci, color=line.get_color(), alpha=0.2)
            drift = np.polyfit(p.start[m], y[m], 1)[0]
            print(f"  {c}: {mean:.4f} +- {ci:.4f} ({m.sum()} periods, spread "
                  f"{y[m].std(ddof=1):.4f}, drift per strain {drift:.1e})")
    for ax, label in zip(axes, COLUMNS.values()):
        ax.set_xlabel(r"$\dot\gamma t$")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(figure)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
