"""Compare runs' time series with a reference run (issue 30): the means of omega_0, eta_r and
Psi1r over a strain window (e.g. one Lees-Edwards period), and the largest distance of body
0's (or every body's) centre from the reference's path (through the Lees-Edwards image), in % of L.

    python benchmarks/substeps_compare.py --window 5 6 REF_FOLDER RUN_FOLDER...
    python benchmarks/substeps_compare.py --path 15 [--all-bodies] REF_FOLDER RUN_FOLDER...
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np
from options import at_least


def series(folder: str) -> dict[str, np.ndarray]:
    """The columns of a run's timeseries.csv."""
    with open(Path(folder) / "timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def window_means(d: dict, lo: float, hi: float) -> dict[str, float]:
    """Means of omega_0, eta_r, Psi1r over the steps with lo <= strain < hi."""
    s = d["strain"]
    sel = (s > lo - 1e-9) & (s < hi - 1e-9)
    return {k: float(d[k][sel].mean()) for k in ("omega_0", "eta_r", "psi1_r")}


def path_distance(d: dict, ref: dict, until: float,
                  body: int = 0) -> tuple[float, float]:
    """The largest distance of a body's centre from the reference's (unit cell, through the
    Lees-Edwards image) over strain 0 to ``until``, sampled every 0.04, and where."""
    grid = np.arange(0, until + 1e-9, 0.04)
    at = {k: (np.interp(grid, d["strain"], d[k]), np.interp(grid, ref["strain"], ref[k]))
          for k in (f"x_{body}", f"y_{body}")}
    dx, dy = (at[k][0] - at[k][1] for k in (f"x_{body}", f"y_{body}"))
    wrap = np.round(dy)
    dx = dx - wrap * np.interp(grid, ref["strain"], ref["shift"])
    dx -= np.round(dx)
    dist = np.hypot(dx, dy - wrap)
    return float(dist.max()), float(grid[dist.argmax()])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--window", type=at_least(0.0, float), nargs=2, metavar=("FROM", "TO"))
    ap.add_argument("--path", type=at_least(1e-12, float), metavar="STRAIN")
    ap.add_argument("--all-bodies", action="store_true",
                    help="--path: the largest distance over every body, not body 0's")
    ap.add_argument("folders", nargs="+", help="the reference run's folder, then the others")
    a = ap.parse_args()
    if a.window is None and a.path is None:
        ap.error("give --window FROM TO or --path STRAIN (or both)")
    if a.window is not None and not a.window[0] < a.window[1]:
        ap.error(f"--window {a.window[0]:g} {a.window[1]:g}: FROM must be below TO")
    for f in a.folders:
        if not (Path(f) / "timeseries.csv").is_file():
            ap.error(f"{f}: no timeseries.csv (give run folders)")
    ref = series(a.folders[0])
    for folder in a.folders:
        d = series(folder)
        out = [f"{folder}: K max {np.nanmax(d['coupling']):.2f}"]
        if a.window:
            m, m0 = window_means(d, *a.window), window_means(ref, *a.window)
            out += [f"<{k}> {m[k]:.6f} ({100 * (m[k] / m0[k] - 1):+.3f} %)" for k in m]
        if a.path:
            bodies = range(sum(k.startswith("x_") for k in ref)) if a.all_bodies else [0]
            dist, where, i = max((*path_distance(d, ref, a.path, i), i) for i in bodies)
            out.append(f"max |X{i} - X{i}_ref| {100 * dist:.3f} % of L at strain {where:.2f}")
        print(", ".join(out))


if __name__ == "__main__":
    main()
