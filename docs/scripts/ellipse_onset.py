"""The a/b = 4 orbit across meshes: the period against We near the arrest, and where it stops.

Reads the ``orbits.csv`` of ``demos/ellipse_orbits.py`` studies, or run folders of it (a case
stopped once past its last needed half turn: its row is made by the demo's ``orbit``); any
number, on any meshes. A ring is a mesh n and its collocation points: those of a run folder
(a path given, or the case folder beside an ``orbits.csv``), else the default for n of the
demo's ellipse (a = ``MAJOR``); the Newtonian row of a ring gives its T_0. For one aspect
ratio it fits, on each ring with at least three turning cases of We >= ``FROM``, the
saddle-node law of a period near the onset of arrest,

    T / T_J = A + B / sqrt(We_c - We),

(a turn slowed by the ghost of the fixed point that appears at We_c); through three cases
the fit is exact, with four or more its residual is the check. Writes CSV (a row per ring
and We: T/T_J, T/T_0, near, settled and the fit's value) and FIGURE (T/T_J against We, each
ring's cases and fit, its settled cases as crosses at the bottom), and prints each ring's A,
B, We_c, the largest residual and the slope dT/dWe (in T_J) at We = 0.5 and 1. The README's
table:

    python docs/scripts/ellipse_onset.py docs/ellipse_onset_ar4.csv \
        docs/figures/ellipse_onset_ar4.png docs/ellipse_arrest_n25.csv \
        docs/ellipse_orbits_n50.csv docs/ellipse_orbits_n100.csv results/conv/n25/orbits.csv \
        results/conv/n25a/orbits.csv results/conv/n25_long/orbits.csv \
        results/conv/n50/orbits.csv results/conv/n50b/orbits.csv results/conv/n50c/orbits.csv \
        results/conv/n100/orbits.csv results/conv/n100b/ar4_We0.75 \
        results/conv/n50_p172/orbits.csv results/conv/n50_p172_we075/orbits.csv \
        results/conv/n50_p172_we1/ar4_We1 results/conv/n50_p172_we1125/orbits.csv \
        results/conv/n50_p172_we11875/orbits.csv results/conv/n50_p172_we121875/orbits.csv \
        results/conv/n50_p172_onset/ar4_We1.25 results/conv/n50_p172_we15/orbits.csv \
        results/conv/n50_p172_arrest/orbits.csv results/conv/n100_p172/ar4_We0 \
        results/conv/n100_p172_arrest/orbits.csv

with the studies (``demos/ellipse_orbits.py --formulation log --ratios 4 --output
results/conv/NAME``): n25 ``--n 25 --dt 0.01 --we-list 0.75 0.875``, n25a ``... --we-list 0.25
0.5``, n25_long ``... --we-list 1.125 --periods 4``; n50 ``--n 50 --dt 0.005 --we-list 0.5 0.75
--periods 1.6``, n50b ``... --we-list 0.875 --periods 1.9``, n50c ``... --we-list 1.125 --periods
2.8``; n100 ``--n 100 --dt 0.0025 --solver invariant --we-list 0.5 --periods 1.4``, n100b ``...
--we-list 0.75 --periods 1.45`` (stopped at strain 35.3, past its second half turn). At 172
points (``--points 172``; n = 50, dt 0.005): n50_p172 ``--we-list 0 0.5 --periods 1.2``,
n50_p172_we075 ``--we-list 0.75 --periods 1.6``, n50_p172_we1 ``--we-list 1 --periods 2.1``,
n50_p172_we1125 and n50_p172_we11875 ``--we-list 1.125`` (``1.1875``) ``--periods 3.2``,
n50_p172_we121875 ``--we-list 1.21875 --periods 2.2``, n50_p172_onset ``--we-list 1.25
--periods 3`` (stopped at strain 30.1, settled), n50_p172_we15 ``--we-list 1.5 --periods 1.5``,
n50_p172_arrest ``--we-list 2 --periods 1.01``; n = 100, dt 0.0025, ``--solver invariant``:
n100_p172 ``--we-list 0 --periods 1.05`` (stopped at strain 26.4, past its second half
turn), n100_p172_arrest ``--we-list 2 --periods 1.01``.
"""

import argparse
import csv
import math
import runpy
import warnings
from pathlib import Path

import numpy as np
from scipy.optimize import OptimizeWarning, curve_fit

from fdsusp import Parameters
from fdsusp.post.orbits import NEAR, jeffery_period, orbit
from fdsusp.post.plots import read_series

#: The semi-axis a of the demo's ellipse (its default, read from the demo).
MAJOR = runpy.run_path(str(Path(__file__).parents[2] / "demos" / "ellipse_orbits.py"))["MAJOR"]

RATIO, FROM = 4.0, 0.5


def law(we, A, B, we_c):
    """The saddle-node period T/T_J = A + B / sqrt(We_c - We)."""
    return A + B / np.sqrt(np.maximum(we_c - we, 1e-12))


def ring_points(P: Parameters) -> int:
    """The collocation points of a run's one body."""
    return int(np.ravel(P.particles.points)[0] if P.particles.points is not None
               else P.particles.default_points(P.numerics.L / P.numerics.n)[0])


def default_points(ratio: float, n: int) -> int:
    """The default points of the demo's ellipse on mesh n (no run folder to read)."""
    body = {"shape": "ellipse", "center": [0.5, 0.5], "axes": [MAJOR, MAJOR / ratio],
            "angle": 0.0}
    return ring_points(Parameters.of(bodies=[body], n=n))


def folder_row(folder: Path) -> dict:
    """The ``orbits.csv`` row of one run folder of the demo, with its points."""
    P = Parameters.from_file(folder / "parameters.json", demo="ellipse_orbits.py")
    (a, b), s = P.particles.bodies[0]["axes"], read_series(folder)
    TJ = jeffery_period(a, b)
    o = orbit(np.asarray(s["strain"]), np.asarray(s["angle_0"]), TJ, NEAR)
    return {"ratio": a / b, "we": 0.0 if P.fluid.newtonian else P.fluid.we, "n": P.numerics.n,
            "points": ring_points(P), "turns": o["turns"], "T_over_TJ": o["T"] / TJ,
            "near": o["near"], "settled": str(o["settled"]), "final_angle": o["final_angle"]}


def csv_rows(path: Path) -> list[dict]:
    """The rows of an ``orbits.csv``, each with the points of its case folder beside it."""
    with open(path, newline="") as f:
        found = list(csv.DictReader(f))
    for r in found:
        case = path.parent / f"ar{float(r['ratio']):g}_We{float(r['we']):g}" / "parameters.json"
        r["points"] = (ring_points(Parameters.from_file(case, demo="ellipse_orbits.py"))
                       if case.exists() else default_points(float(r["ratio"]), int(r["n"])))
    return found


def rows(paths: list[str]) -> list[dict]:
    """The rows of aspect ratio RATIO, numbers as floats, the last one of a (n, points, We)
    kept."""
    out = {}
    for path in map(Path, paths):
        for r in [folder_row(path)] if path.is_dir() else csv_rows(path):
            if float(r["ratio"]) == RATIO:
                key = int(r["n"]), int(r["points"]), float(r["we"])
                out[key] = {
                    "n": key[0], "points": key[1], "we": key[2], "turns": int(r["turns"]),
                    "T_over_TJ": float(r["T_over_TJ"]), "near": float(r["near"]),
                    "settled": str(r["settled"]) == "True",
                    "final_angle": float(r["final_angle"])}
    return [out[k] for k in sorted(out)]


def fit(data: list[dict]) -> tuple[np.ndarray, float] | None:
    """(A, B, We_c) and the largest residual of a mesh's turning cases of We >= FROM."""
    pts = [(r["we"], r["T_over_TJ"]) for r in data
           if r["we"] >= FROM and r["turns"] >= 2 and math.isfinite(r["T_over_TJ"])]
    if len(pts) < 3:
        return None
    we, T = np.array(pts).T
    with warnings.catch_warnings():          # no covariance through three points
        warnings.simplefilter("ignore", OptimizeWarning)
        p, _ = curve_fit(law, we, T, p0=[0.1, 0.9, we.max() + 0.2])
    return p, float(np.abs(law(we, *p) - T).max())


def main(out_csv: str, figure: str, *paths: str) -> None:
    data = rows(list(paths))
    rings: dict[tuple[int, int], list[dict]] = {}
    for r in data:
        rings.setdefault((r["n"], r["points"]), []).append(r)
    fits = {}
    for (n, m), mine in rings.items():
        T0 = next((r["T_over_TJ"] for r in mine if r["we"] == 0), math.nan)
        for r in mine:
            r["T_over_T0"] = r["T_over_TJ"] / T0
        fits[n, m] = fit(mine)
        turns = [r["we"] for r in mine if r["turns"] >= 1 or not r["settled"]]
        stops = [r["we"] for r in mine if r["settled"]]
        line = f"n = {n}, {m} points: turns up to We = {max(turns):g}"
        line += f", settled from {min(stops):g}" if stops else ""
        if fits[n, m]:
            (A, B, wc), res = fits[n, m]
            slope = [B / 2 * (wc - w) ** -1.5 for w in (0.5, 1.0)]
            line += (f"; fit A = {A:.4f}, B = {B:.4f}, We_c = {wc:.4f}, residual {res:.1e}, "
                     f"dT/dWe (T_J) {slope[0]:.3f} at We 0.5, {slope[1]:.3f} at 1")
        print(line)
    with open(out_csv, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["n", "points", "we", "turns", "T_over_TJ", "T_over_T0", "near", "settled",
                    "final_angle", "fit"])
        for r in data:
            p = fits[r["n"], r["points"]]
            value = (f"{law(r['we'], *p[0]):.6g}"
                     if p and FROM <= r["we"] < p[0][2] else "")
            w.writerow([r["n"], r["points"], r["we"], r["turns"], f"{r['T_over_TJ']:.6g}",
                        f"{r['T_over_T0']:.6g}", f"{r['near']:.6g}", r["settled"],
                        f"{r['final_angle']:.6g}", value])
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.8), dpi=120)
    for k, ((n, m), ring) in enumerate(rings.items()):
        mine = [r for r in ring if math.isfinite(r["T_over_TJ"])]
        line, = ax.plot([r["we"] for r in mine], [r["T_over_TJ"] for r in mine], "o",
                        label=f"n = {n}, {m} points")
        stops = [r["we"] for r in ring if r["settled"]]
        ax.plot(stops, [0.78 - 0.03 * k] * len(stops), "x", color=line.get_color())
        if fits[n, m]:
            p = fits[n, m][0]
            we = np.linspace(0, p[2] - 0.01, 200)
            ax.plot(we[we >= FROM], law(we[we >= FROM], *p), "-", color=line.get_color(),
                    lw=0.8, label=f"fit, We_c = {p[2]:.3f}")
            ax.axvline(p[2], ls=":", color=line.get_color(), lw=0.8)
    ax.set_ylim(0.65, 3.5)
    ax.set_xlabel("We")
    ax.set_ylabel(r"$T/T_J$")
    ax.set_title(f"a/b = {RATIO:g}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(figure)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("csv", help="the CSV to write (a row per ring and We)")
    ap.add_argument("figure", help="the figure to write (PNG)")
    ap.add_argument("paths", nargs="+", metavar="PATH",
                    help="an orbits.csv of demos/ellipse_orbits.py, or a run folder of it")
    args = ap.parse_args()
    for path in args.paths:
        if not Path(path).exists():
            ap.error(f"{path}: no such file or folder")
    for out in (args.csv, args.figure):
        if Path(out).is_dir():
            ap.error(f"{out}: a folder; give a file to write")
    try:
        if not rows(args.paths):
            ap.error(f"no case of a/b = {RATIO:g} in {' '.join(args.paths)} (give orbits.csv "
                     "files or case folders of demos/ellipse_orbits.py)")
    except (ValueError, KeyError) as err:
        ap.error(f"{err}: not an orbits.csv or a case folder of demos/ellipse_orbits.py")
    main(args.csv, args.figure, *args.paths)
