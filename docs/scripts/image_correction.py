"""What the bulk stress of the image-independent formula (issue 36, docs/model.md, "Forces
between the bodies") changes in a run with the repulsion: the run's own series against the
stress of the earlier formula, rebuilt from the same rows.

The earlier formula (the multipliers alone) differs from today's by the pairs that repel
across a side of the cell: 1/A sum_pairs F_pq a_pq^T, a_pq = (X_p - X_q) - r_pq the lattice
vector of the image q' nearest to p. The forces, and so the motion, are the same in both
(bit for bit), so this rebuilds the earlier N1 and sigma12, and hence eta_r and Psi1r, from
the centres and the shift of each row. (The earlier sigma11 and sigma22 also had another
pressure level, which the series does not keep; N1 does not depend on it.)

    python docs/scripts/image_correction.py RUN [RUN ...] [--from S] [--to S] [--csv OUT]

RUN: a run folder (``timeseries.csv`` and ``parameters.json``) of a run with the repulsion
on. Prints, per run, the mean of eta_r and Psi1r over the window (95 % batch-means
half-widths, 10 batches) by both formulas, the largest jump of each between two rows, and
the fraction of rows with a pair repelling across a side.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

from fdsusp import Bodies, Parameters
from fdsusp.model.frame import LeesEdwards
from fdsusp.post.intervals import batch_means
from fdsusp.post.plots import read_series


def earlier_minus_now(P: Parameters, s: dict, k: int) -> np.ndarray:
    """The 2 x 2 tensor (force index first) that the earlier formula added at row k."""
    n = len(P.particles.disks)
    c = np.c_[[s[f"x_{i}"][k] for i in range(n)], [s[f"y_{i}"][k] for i in range(n)]]
    radii = np.array(P.particles.disks)[:, 2]
    bodies = Bodies.disks(c, radii, np.full(n, 8))
    L, H = P.numerics.L, P.numerics.H
    frame = LeesEdwards(L, H, s["shift"][k], s["shear_rate"][k])
    mag, e, r = bodies.pair_forces(frame, P.particles.repulsion, P.particles.repulsion_range)
    a = c[:, None, :] - c[None, :, :] - r                       # the images' lattice vectors
    return -np.einsum("pq,pqi,pqj->ij", mag, e, a) / (2 * L * H)


def compare(folder: Path, start: float, stop: float | None) -> dict:
    """The window's means by both formulas, and the jumps, of one run."""
    P = Parameters.from_file(folder / "parameters.json")
    if P.particles.repulsion == 0:
        raise ValueError(f"{folder}: a run without the repulsion: both formulas agree")
    s = read_series(folder)
    stop = s["strain"][-1] if stop is None else stop
    win = np.flatnonzero((s["strain"] >= start - 1e-9) & (s["strain"] <= stop + 1e-9))
    if len(win) < 20:
        raise ValueError(f"{folder}: {len(win)} rows in strain [{start:g}, {stop:g}] (--from, "
                         "--to), fewer than 20")
    d = np.array([earlier_minus_now(P, s, k) for k in range(len(s["strain"]))])
    g, F = s["shear_rate"], P.fluid
    old = {"eta_r": s["eta_r"] + d[:, 0, 1] / (F.eta0 * g),
           "psi1_r": s["psi1_r"] + (d[:, 0, 0] - d[:, 1, 1]) / (2 * F.eta_p * P.lam * g**2)}
    out = {"run": str(folder), "from": start, "to": float(stop),
           "across": float(np.mean(np.abs(d[win]).max(axis=(1, 2)) > 0))}
    for key in ("eta_r", "psi1_r"):
        for name, x in (("now", s[key]), ("earlier", old[key])):
            m, hw = batch_means(x[win])
            out[f"{key}_{name}"], out[f"{key}_{name}_95"] = m, hw
            out[f"{key}_{name}_jump"] = float(np.abs(np.diff(x[win])).max())
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path, metavar="RUN", help="run folders")
    ap.add_argument("--from", dest="start", type=float, default=0.0,
                    help="start of the window, in strain (default 0)")
    ap.add_argument("--to", dest="stop", type=float, help="its end (default: the run's end)")
    ap.add_argument("--csv", type=Path, help="write the rows to this CSV file")
    args = ap.parse_args(argv)
    for f in args.runs:
        if not (f / "timeseries.csv").is_file() or not (f / "parameters.json").is_file():
            ap.error(f"RUN {f}: no timeseries.csv and parameters.json there")
    if not (math.isfinite(args.start) and args.start >= 0):
        ap.error(f"--from {args.start:g}: give a finite strain >= 0")
    if args.stop is not None and not args.stop > args.start:
        ap.error(f"--to {args.stop:g} must lie above --from {args.start:g}")
    if args.csv is not None and args.csv.is_dir():
        ap.error(f"--csv {args.csv}: a folder; give the file to write")
    try:
        rows = [compare(f, args.start, args.stop) for f in args.runs]
    except ValueError as err:
        ap.error(str(err))
    for r in rows:
        print(f"{r['run']} (strain {r['from']:g}-{r['to']:g}; a pair repels across a side "
              f"in {100 * r['across']:.0f} % of the rows)")
        for key in ("eta_r", "psi1_r"):
            print(f"  {key}: now {r[f'{key}_now']:.4f} +- {r[f'{key}_now_95']:.4f} "
                  f"(largest jump {r[f'{key}_now_jump']:.3g}), earlier "
                  f"{r[f'{key}_earlier']:.4f} +- {r[f'{key}_earlier_95']:.4f} "
                  f"(largest jump {r[f'{key}_earlier_jump']:.3g})")
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
