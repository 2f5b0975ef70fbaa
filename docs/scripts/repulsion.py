"""How the many-disk rheology depends on the short-range repulsion: runs of the same
configuration at several (strength, range), compared over one strain window.

For each run folder (of ``demos/many_particles.py --seed S``, its ``seed<S>`` folder): the
mean of eta_r and Psi1r over the window [FROM, TO] of the strain, with the 95 % half-width by
batch means (10 batches, :func:`fdsusp.post.intervals.batch_means`), the chain fraction sampled
every 0.5 strain (batch means over its samples), and the least surface gap between two disks
(nearest image) over the window with the mean number of pairs closer than the repulsion
range. Writes CSV (one row a run) and FIGURE (the running means of eta_r
and Psi1r from FROM, and the least gap, against the strain). The README's repulsion table:

    python docs/scripts/repulsion.py docs/repulsion_seed1.csv docs/figures/repulsion_seed1.png \
        10 25 results/rep/F10_r0.02/seed1 results/rep/F40_r0.02/seed1 \
        results/rep/F10_r0.01/seed1 results/rep/F40_r0.01/seed1
"""

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from fdsusp.parameters import Parameters
from fdsusp.post.intervals import batch_means
from fdsusp.post.microstructure import chain_fraction, separations
from fdsusp.post.plots import read_series

SAMPLE, BATCHES = 0.5, 10


def centres(s: dict, k: int, count: int) -> np.ndarray:
    """The (count, 2) centres at row k of the series."""
    return np.c_[[s[f"x_{i}"][k] for i in range(count)], [s[f"y_{i}"][k] for i in range(count)]]


def gaps(c: np.ndarray, radii: np.ndarray, L: float, H: float, shift: float) -> np.ndarray:
    """The surface gaps of the pairs of disks at centres c (nearest images)."""
    d = np.hypot(*np.moveaxis(separations(c, L, H, shift), -1, 0))
    gap = d - radii[:, None] - radii[None, :]
    return gap[np.triu_indices(len(radii), 1)]


def measure(folder: Path, start: float, stop: float) -> dict:
    """The window's statistics of one run, and its series for the figure."""
    P = Parameters.from_file(folder / "parameters.json")
    radii = np.array(P.particles.disks)[:, 2]
    F, rng = P.particles.repulsion, P.particles.repulsion_range
    L, H = P.numerics.L, P.numerics.H
    s = read_series(folder)
    if s["strain"][-1] < stop - 1e-9:
        raise ValueError(f"{folder}: reaches strain {s['strain'][-1]:g}, not {stop:g}")
    win = (s["strain"] >= start - 1e-9) & (s["strain"] <= stop + 1e-9)
    rows = np.unique([int(np.argmin(np.abs(s["strain"] - t)))
                      for t in np.arange(start, stop + 1e-9, SAMPLE)])
    frames = [(centres(s, k, len(radii)), s["shift"][k]) for k in rows]
    chains = [chain_fraction(c, radii, L, H, shift) for c, shift in frames]
    g = np.array([gaps(c, radii, L, H, shift) for c, shift in frames])
    least = g.min(axis=1)
    out = {"run": folder.parent.name, "repulsion": F, "repulsion_range": rng,
           "from": start, "to": stop}
    for q in ("eta_r", "psi1_r"):
        out[q], out[f"{q}_ci95"] = batch_means(s[q][win], BATCHES)
    out["chain_fraction"], out["chain_fraction_ci95"] = batch_means(chains, BATCHES)
    out["least_gap"] = float(least.min())
    out["pairs_within_range"] = float(np.mean(np.sum(g < rng, axis=1)))
    out["series"] = (s["strain"][win], {q: s[q][win] for q in ("eta_r", "psi1_r")},
                     s["strain"][rows], least)
    return out


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("table", type=Path, help="the CSV to write (a row a run)")
    ap.add_argument("figure", type=Path, help="the figure to write (PNG)")
    ap.add_argument("start", type=float, help="the window's first strain")
    ap.add_argument("stop", type=float, help="the window's last strain")
    ap.add_argument("runs", nargs="+", type=Path, metavar="RUN",
                    help="a seed folder of demos/many_particles.py")
    args = ap.parse_args(argv)
    table, figure, start, stop = args.table, args.figure, args.start, args.stop
    if not start < stop:
        ap.error(f"the window: start {start:g} must be below stop {stop:g}")
    if not (np.isfinite(start) and start >= 0):
        ap.error(f"the window: start {start:g} must be a finite strain >= 0")
    for out in (table, figure):
        if out.is_dir():
            ap.error(f"{out}: a folder; give a file to write")
    for f in args.runs:
        if not (f / "timeseries.csv").is_file() or not (f / "parameters.json").is_file():
            ap.error(f"{f}: no timeseries.csv and parameters.json (not a run folder)")
        try:
            disks = Parameters.from_file(f / "parameters.json").particles.count
        except ValueError as err:
            ap.error(str(err))
        if disks < 2:
            ap.error(f"{f}: a run of {disks} disk(s): the gaps need two or more (a seed "
                     "folder of demos/many_particles.py)")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    try:
        runs = [measure(f, start, stop) for f in args.runs]
    except ValueError as err:                   # a window with too few rows for its batches
        ap.error(f"the window from {start:g} to {stop:g}: {err}")
    keys = [k for k in runs[0] if k != "series"]
    with open(table, "w", newline="") as f:
        w = csv.DictWriter(f, keys)
        w.writeheader()
        w.writerows({k: r[k] for k in keys} for r in runs)
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), dpi=120)
    for r in runs:
        t, ys, tg, least = r["series"]
        label = f"F = {r['repulsion']:g}, range {r['repulsion_range']:g}"
        for ax, q in zip(axes, ("eta_r", "psi1_r")):
            ax.plot(t, np.cumsum(ys[q]) / np.arange(1, len(t) + 1), label=label)
        axes[2].plot(tg, least, lw=0.8, label=label)
        print(f"{label}: eta_r {r['eta_r']:.3f} +- {r['eta_r_ci95']:.3f}, psi1_r "
              f"{r['psi1_r']:.3f} +- {r['psi1_r_ci95']:.3f}, chains {r['chain_fraction']:.3f} "
              f"+- {r['chain_fraction_ci95']:.3f}, least gap {r['least_gap']:.4f}, "
              f"pairs within range {r['pairs_within_range']:.2f}")
    for ax, y in zip(axes, (r"$\eta_r$ (running mean)", r"$\Psi_{1r}$ (running mean)",
                            "least gap between disks")):
        ax.set_xlabel(r"strain $\dot\gamma t$")
        ax.set_ylabel(y)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(figure)
    print(f"{table}, {figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
