# # Steady rheology of a regular array (section 4.1.3)
#
"""Steady bulk rheology of a suspension of disks in an Oldroyd-B fluid (paper, section 4.1.3)."""

# Section 4.1.3 of the paper computes the steady bulk rheology of a suspension of disks
# (Figs. 5-11): eta_r, Psi1r, N1 against sigma12, beta and the spin, over the area fraction
# and the Weissenberg number. This demo runs that grid as a sweep of independent cases and
# writes the table, the figures and the paper's statements measured on them.
#
# Run it with
#
# ```sh
# python3 demos/steady_rheology.py [--radii 0.1 0.2 0.3] [--we 0.5 1] [--newtonian]
# python3 demos/steady_rheology.py --paper --n 25 --dt 0.01 [--jobs 2]
# mpirun -n 4 python3 demos/steady_rheology.py --paper --ranks-per-case 2
# ```
#
# ## The problem
#
# One disk of radius r at the centre of the sliding bi-periodic cell L = H = 1 (shear rate
# 1, eta_s = eta_p = 0.5), as in the [one-disk demo](single_particle.md), stands for a
# regular array of disks at the area fraction phi = pi r^2 / (L H). Its configuration, seen
# from the cell, repeats every strain T = L / H = 1, so once the polymer stress has
# developed every response is periodic (Figs. 5, 6). The steady values of Figs. 7-11 are
# the means over a period of that state.
#
# For every radius of `--radii` and every Weissenberg number of `--we` (and, with
# `--newtonian`, a Newtonian fluid of viscosity eta_s + eta_p) a case runs whole periods at
# a time, continuing from its checkpoint, until the means of its last two periods of eta_r,
# Psi1r and omega agree to `--tol` (relative), or until `--max-strain` (then it is flagged
# as not converged). The mesh, time step and collocation points follow the demos' rules:
# `--n` cells per side, a stable macro step dt by default (below) and about one collocation
# point per element along the ring. `--paper` runs the paper's grid (radii 0.1 to 0.4, phi
# from 3.14 % to 50.3 %; We from 0.05 to 2.5 and the Newtonian fluid) at n = 50 (so
# dt = 0.01; `--n`, `--dt` override them).
#
# ## Imports
#
# `fdsusp` first, so that numpy starts with one OpenBLAS thread; the cases and their queue
# come from `fdsusp.app.cases` and `fdsusp.app.sweep`, the figures from `fdsusp.post.plots`.

import fdsusp  # noqa: I001  (one OpenBLAS thread, set before numpy loads)

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np
from mpi4py import MPI

from fdsusp.app import cli, sweep
from fdsusp.app.cases import Case, check_cases, finished
from fdsusp.fem.solvers import AUTO, AUTO_RULE
from fdsusp.model.bodies import default_points
from fdsusp.post.plots import fig9_units, plot_periodic, plot_steady

# ## Parameters
#
# The grid and its settings, the run every case starts from (each case sets its disk, We,
# step and folder), the paper's grid, the rule of the default step, and the columns of
# `steady.csv`. The grid and the run's settings are options ([the options](#options)
# below).

# +
# Defaults (L = H = 1, shear rate 1, eta_s = eta_p = 0.5, the disk at the centre)
RADII = [0.1, 0.2, 0.3]             # disk radii of the grid (--radii)
WE = [0.5, 1.0]                     # Weissenberg numbers of the grid (--we)
N = 25                              # cells per side (--n)
TOL = 1e-3                          # relative agreement of the last two period means (--tol)
MAX_STRAIN = 40.0                   # most strain of a case (--max-strain)
OUTPUT = "results/steady_rheology"  # the sweep folder (--output)
BASE = fdsusp.Parameters.of(
    n=N,                            # cells per side of the square mesh
    dt=0.02,                        # macro step (each case sets its own: default_dt below)
    eta_s=0.5,                      # solvent viscosity
    eta_p=0.5,                      # polymer viscosity
    substeps="auto",                # stress substeps per flow solve, by the Courant number
    eta_x=0.5,                      # both-sides diffusion, eta_s (0: the paper's scheme)
    demo="single_particle.py",      # each case's folder is a run of the one-disk demo
)
# --paper: the grid of section 4.1.3 (its text gives phi from 3.14 % to 50.3 %, We up to 2.5)
PAPER_RADII = [0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4]
PAPER_WE = [0.05, 0.1, 0.25, 0.5, 1.0, 1.5, 2.0, 2.5]
PAPER_N = 50
# default macro step of a case: Courant number <= 0.25 (twice the substep's 0.125: the stress
# in auto substeps; the accuracy of the macro step was measured at twice the paper's step,
# docs/studies/substeps.md) and dt <= 3 lam / 8, a whole number of steps per period. With the
# paper's scheme (one stress step a flow solve) the explicit stress with a disk was less
# stable than its checks said: r = 0.2, n = 25, dt = 0.01 blew up at We = 0.05 (dt = 0.2 lam);
# both-sides diffusion lifts that limit to c = dt (1 + eta_p/eta_s) / lam = 3 (measured), here
# 0.75 (3 lam / 8 at eta_s = eta_p), half the checked 1.5.
COURANT, DT_LAM = 0.25, 0.375
NAME = "steady_rheology.py"          # the demo, for messages
FIG5_R, FIG6_WE = 0.2, 1.0          # Fig. 5 at the radius nearest 0.2, Fig. 6 at the We nearest 1
#: steady.csv: the case, then per response the period mean and the min and max over it.
RESPONSES = {"omega": "omega_0", "eta_r": "eta_r", "psi1_r": "psi1_r", "sigma12": "sigma12",
             "N1": "N1"}
HEAD = ["case", "r", "phi", "We", "law", "n", "dt", "points", "eta_s", "eta_p", "periods",
        "strain_from", "strain_to", "status", "converged", "change", "seconds"] + [
    f"{q}_{s}" for q in RESPONSES for s in ("mean", "min", "max")] + ["psi1_eta", "beta"]
# -


# ## The command line
#
# The sweep has its own parser: the grid, the settings every case shares and those of the
# sweep (`--jobs`, `--ranks-per-case`, `--output`); argparse refuses a bad option with exit
# code 2.


def arguments(argv=None) -> argparse.Namespace:
    """The options (argparse exits with code 2 for a bad one)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--radii", type=float, nargs="+", metavar="R",
                    help=f"disk radii, 0 < r < 1/2 (default {' '.join(map(str, RADII))})")
    ap.add_argument("--we", type=float, nargs="+", metavar="WE",
                    help="Weissenberg numbers lam * shear rate, > 0 (default "
                    f"{' '.join(map(str, WE))}; none with --newtonian alone)")
    ap.add_argument("--newtonian", action="store_true", help="add the Newtonian fluid "
                    "(viscosity eta_s + eta_p) for every radius")
    ap.add_argument("--paper", action="store_true", help="the paper's grid (7 radii, 8 We and "
                    "the Newtonian fluid) at n = 50 (--n, --dt, --radii, --we override it)")
    ap.add_argument("--n", type=int, help=f"cells per side, >= 2 (default {N}; {PAPER_N} "
                    "with --paper)")
    ap.add_argument("--dt", type=float, help="macro step of every case (default, per case: "
                    "Courant number 0.25 and dt <= 3 lam/8, a whole number of steps per "
                    "period: 0.02 at n = 25, 1/54 there for We = 0.05)")
    ap.add_argument("--substeps", type=cli.substeps_type, help="stress substeps per flow "
                    f"solve, an integer or auto (default {BASE.numerics.substeps})")
    ap.add_argument("--eta-x", type=float, dest="eta_x", help="both-sides diffusion "
                    f"(default --eta-s, {BASE.numerics.eta_x:g}; 0: none)")
    ap.add_argument("--points", type=int, help="collocation points per disk, >= 8 (default: "
                    "about one per element along the ring)")
    ap.add_argument("--tol", type=float, default=TOL, help="relative agreement of the last "
                    f"two period means of eta_r, Psi1r and omega ({TOL:g})")
    ap.add_argument("--max-strain", type=float, default=MAX_STRAIN, dest="max_strain",
                    help=f"most strain of a case, whole periods of it ({MAX_STRAIN:g})")
    ap.add_argument("--eta-s", type=float, dest="eta_s", help=f"solvent viscosity "
                    f"({BASE.fluid.eta_s})")
    ap.add_argument("--eta-p", type=float, dest="eta_p", help=f"polymer viscosity "
                    f"({BASE.fluid.eta_p})")
    ap.add_argument("--law", help=f"constitutive form module ({BASE.fluid.law})")
    ap.add_argument("--law-param", action="append", dest="law_param", metavar="NAME=VALUE",
                    help="a parameter of the law, as alpha=0.1 (repeatable)")
    ap.add_argument("--formulation", choices=list(fdsusp.FORMULATIONS), help="advance the stress "
                    "or Psi = log A of the conformation (default "
                    f"{BASE.fluid.formulation})")
    ap.add_argument("--frame", choices=list(fdsusp.FRAMES), help="velocity reference: point "
                    "(u(0, H/2) = 0, the paper's) or balanced (the sliding sides at +-rate H/2 "
                    f"on average) (default {BASE.numerics.frame})")
    ap.add_argument("--jobs", type=int, default=1, help="cases at once on this machine, each "
                    "in its own process (serial runs; default 1)")
    ap.add_argument("--ranks-per-case", type=int, default=1, dest="ranks_per_case",
                    help="under mpirun: ranks per case; it must divide the ranks (default 1)")
    ap.add_argument("--write-every", type=int, dest="write_every", help="write the fields "
                    "every this many steps (default: once per period)")
    ap.add_argument("--checkpoint-every", type=int, dest="checkpoint_every", metavar="STEPS",
                    help="also checkpoint every this many steps (default: about every five "
                    "minutes of work; always at the end of each stretch)")
    ap.add_argument("--allow-large-dt", action="store_true", dest="allow_large_dt",
                    help="skip the explicit-stability checks on dt")
    ap.add_argument("--solver", choices=[AUTO, *fdsusp.SOLVERS], help="saddle solver: "
                    f"{AUTO_RULE} ({BASE.numerics.solver})")
    ap.add_argument("--petsc-option", action="append", dest="petsc_option",
                    metavar="KEY=VALUE", help="a PETSc option of every case's saddle solve, "
                    "without the leading '-', e.g. mat_mumps_icntl_14=200; repeat for several")
    ap.add_argument("--output", default=OUTPUT, help=f"sweep folder ({OUTPUT})")
    ap.add_argument("--overwrite", action="store_true", help="redo every case (removes the "
                    "cases' folders first)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap.parse_args(argv)


# ## The cases
#
# The default macro step of a case: the largest whole fraction of a period within the
# Courant number 0.25 and 3 lam/8 (the rule in the comment of the parameters).


def default_dt(n: int, we: float | None, period: float = 1.0) -> float:
    """The largest macro step dt = period / m (m whole) with Courant number <= 0.25 on the
    n x n cell (|u|max = 1/2) and dt <= 3 lam / 8 (None: a Newtonian fluid, the Courant number
    only)."""
    limit = COURANT * (1.0 / n) / 0.5
    if we is not None:
        limit = min(limit, DT_LAM * we)
    return period / math.ceil(period / limit - 1e-12)


# The grid of the options: each case the base run with its disk, its We (or the Newtonian
# fluid), its step and the fields written once per period, in its folder `r<r>_We<We>` or
# `r<r>_newtonian`; a bad grid is refused by name.


def grid(a: argparse.Namespace) -> tuple[list[Case], dict]:
    """The cases of the options, and the settings (n, dt, radii, We, newtonian).

    Raises:
        ValueError: An empty grid, a radius outside (0, 1/2), a We <= 0, a value given twice.
    """
    radii = a.radii or (PAPER_RADII if a.paper else RADII)
    if a.we is not None:
        wes = a.we
    elif a.paper:
        wes = PAPER_WE
    else:
        wes = [] if a.newtonian else WE
    newtonian = a.newtonian or (a.paper and a.we is None)
    for name, values in (("--radii", radii), ("--we", wes)):
        if len(set(values)) < len(values):
            raise ValueError(f"{name} {' '.join(f'{v:g}' for v in values)}: a value is given "
                             "twice")
    for r in radii:
        if not 0 < r < 0.5:
            raise ValueError(f"--radii {r:g}: a radius must be in (0, 0.5) (0 < r < "
                             "min(L, H)/2 of the unit cell)")
    for we in wes:
        if not we > 0:
            raise ValueError(f"--we {we:g}: a Weissenberg number must be > 0")
    if not radii or not (wes or newtonian):
        raise ValueError("the grid is empty: give --radii and --we or --newtonian")
    n = a.n if a.n is not None else (PAPER_N if a.paper else N)
    given = {k: getattr(a, k) for k in ("eta_s", "eta_p", "law", "points", "solver",
                                        "checkpoint_every", "formulation", "frame",
                                        "substeps", "eta_x")
             if getattr(a, k) is not None}
    law_params = cli.law_params_given(a)
    if law_params:
        given["law_params"] = law_params
    petsc = cli.petsc_options_given(a)
    if petsc:
        given["petsc_options"] = petsc
    given = cli.eta_x_follows(given, BASE)
    base = BASE.replace(n=n, allow_large_dt=a.allow_large_dt, **given)
    out = Path(a.output)
    cases = []
    for r in radii:
        for we in [*wes, *([None] if newtonian else [])]:
            dt = a.dt if a.dt is not None else default_dt(max(n, 1), we)
            every = max(1, round(1.0 / dt)) if dt > 0 else 1       # once per period
            every = every if a.write_every is None else a.write_every
            cases.append(_case(base.replace(dt=dt, write_every=every), out, r, we))
    # slowest first (the high We cases need the most periods), the Newtonian ones last
    cases.sort(key=lambda c: (c.params.fluid.newtonian, -c.params.fluid.we,
                              -c.params.particles.disks[0][2]))
    dts = sorted({c.params.numerics.dt for c in cases}, reverse=True)
    return cases, {"n": n, "dt": dts, "radii": radii, "we": wes, "newtonian": newtonian}


def _case(base: fdsusp.Parameters, out: Path, r: float, we: float | None) -> Case:
    """The case of a radius and a We (None: the Newtonian fluid)."""
    name = f"r{r:g}_" + ("newtonian" if we is None else f"We{we:g}")
    P = base.replace(we=base.fluid.we if we is None else we, newtonian=we is None,
                disks=[[0.5, 0.5, r]], output=str(out / name), strain=1.0)
    return Case(name, P)


# ## The table
#
# `steady.csv`, a row per case done: r, phi, We, law, n, dt, points, periods, the averaged
# period, status, and for omega/(-rate), eta_r, Psi1r, sigma12 and N1 the mean and the min
# and max over the last period, with Psi1r/eta_r and beta = Psi1r/eta_r^2 (47)-(48). It is
# written whole to a temporary file and then moved, so a reader never sees half a table.


def table(cases: list[Case], records: list[dict | None]) -> list[dict]:
    """The steady.csv rows of the cases that are done (grid order: r, then Newtonian, We)."""
    rows = []
    for c, rec in zip(cases, records):
        if rec is None:
            continue
        P = c.params
        r = P.particles.disks[0][2]
        row = {"case": c.name, "r": r, "phi": math.pi * r**2 / (P.numerics.L * P.numerics.H),
               "We": math.nan if P.fluid.newtonian else P.fluid.we,
               "law": "newtonian" if P.fluid.newtonian else P.fluid.law, "n": P.numerics.n,
               "dt": P.numerics.dt, "points": P.particles.points if P.particles.points is not
               None else default_points(r, P.numerics.h), "eta_s": P.fluid.eta_s,
               "eta_p": P.fluid.eta_p}
        for k in ("periods", "strain_from", "strain_to", "status", "converged", "change",
                  "seconds"):
            row[k] = rec[k]
        last = rec["last_period"]
        for q, col in RESPONSES.items():
            v = {s: _num(last.get(col, {}).get(s)) for s in ("mean", "min", "max")}
            if q == "omega":                          # omega / (-shear rate)
                v = {"mean": -v["mean"], "min": -v["max"], "max": -v["min"]}
                v = {s: x / P.shear.rate for s, x in v.items()}
            row.update({f"{q}_{s}": x for s, x in v.items()})
        row["psi1_eta"] = row["psi1_r_mean"] / row["eta_r_mean"]
        row["beta"] = row["psi1_r_mean"] / row["eta_r_mean"] ** 2
        rows.append(row)
    rows.sort(key=lambda w: (w["r"], w["law"] != "newtonian", _num(w["We"])))
    return rows


def _num(x) -> float:
    return math.nan if x is None else float(x)


def write_table(rows: list[dict], path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(HEAD)
        for row in rows:
            w.writerow([f"{v:.12g}" if isinstance(v, float) else
                        ("" if v is None else v) for v in (row[k] for k in HEAD)])
    tmp.replace(path)


def read_table(path) -> list[dict]:
    """The rows of a steady.csv, numbers as floats (converged as bool)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    out = []
    for r in rows:
        d = {}
        for k, v in r.items():
            if k in ("case", "law", "status"):
                d[k] = v
            elif k == "converged":
                d[k] = v == "True"
            else:
                d[k] = float(v) if v != "" else math.nan
        out.append(d)
    return out


# ## The figures
#
# Figs. 7-11 from the table (`fig7a_eta_r.png`, `fig7b_psi1_r.png`,
# `fig8_psi1_over_eta.png`, `fig9_n1_sigma12.png`, `fig10_beta.png`, `fig11_omega.png`),
# and the time series of Figs. 5 (`fig5_r*.png`: each We at the radius nearest 0.2) and 6
# (`fig6_We*.png`: each radius at the We nearest 1, with the particle-free fluid).


def figures(cases: list[Case], rows: list[dict], folder: Path) -> list[Path]:
    """Figs. 5-11 of the cases that are done."""
    made = plot_steady(rows, folder)
    ok = {r["case"] for r in rows if r["status"] in ("converged", "not converged")}
    visco = [c for c in cases if c.name in ok and not c.params.fluid.newtonian]
    if visco:                                          # Fig. 5: each We at r nearest 0.2
        r5 = min({c.params.particles.disks[0][2] for c in visco}, key=lambda r: abs(r - FIG5_R))
        at = sorted((c for c in cases if c.name in ok and c.params.particles.disks[0][2] == r5),
                    key=lambda c: (not c.params.fluid.newtonian, c.params.fluid.we))
        runs = {("Newtonian" if c.params.fluid.newtonian else f"We = {c.params.fluid.we:g}"):
                c.folder for c in at}
        png = folder / f"fig5_r{r5:g}.png"
        plot_periodic(runs, png, f"r = {r5:g}")
        made.append(png)
        we6 = min({c.params.fluid.we for c in visco}, key=lambda w: abs(w - FIG6_WE))
        at = sorted((c for c in visco if c.params.fluid.we == we6),
                    key=lambda c: c.params.particles.disks[0][2])
        runs = {f"r = {c.params.particles.disks[0][2]:g}": c.folder for c in at}
        P = at[0].params
        png = folder / f"fig6_We{we6:g}.png"
        plot_periodic(runs, png, f"We = {we6:g}", pure=(we6, P.fluid.eta_s, P.fluid.eta_p))
        made.append(png)
    return made


# ## The paper's statements
#
# The statements of section 4.1.3 measured on the table, printed and written to
# `paper_checks.txt`.


def paper_checks(rows: list[dict]) -> list[str]:
    """The statements of the paper's section 4.1.3, measured on the converged rows of
    steady.csv.

    - Einstein (2-D): eta_r = 1 + 2 phi as phi -> 0: (eta_r - 1) / (2 phi) of the Newtonian
      case at the smallest phi;
    - the pure Oldroyd-B fluid: Psi1r -> 1 as phi -> 0 (at the smallest phi, over We);
    - Fig. 9: N1 ~ sigma12^2, the log-log slope of <N1> against <sigma12> over We, per phi,
      in the figure's units (eta_p = lam = 1);
    - Fig. 10: beta = Psi1r / eta_r^2 against the second-order-fluid 1 / (1 + 2 phi): the
      largest relative difference over We, up to phi = 0.13 and over all phi;
    - Fig. 11: the spin slows with We: 1 - <omega>(We) / <omega>(Newtonian) at the largest We,
      per phi;
    - Psi1r at the two smallest We, per phi (the paper's Fig. 7b has it rise with We).
    """
    good = [w for w in rows if w["converged"]]
    phis = sorted({w["phi"] for w in good})
    if not phis:
        return []
    left = [f"{w['case']} ({w['status']})" for w in rows if not w["converged"]]
    newt = {w["phi"]: w for w in good if w["law"] == "newtonian"}
    poly = [w for w in good if w["law"] != "newtonian"]
    wes = sorted({w["We"] for w in poly})
    at = {(w["phi"], w["We"]): w for w in poly}
    out = []
    if phis[0] in newt:
        w = newt[phis[0]]
        out.append(f"Einstein: (eta_r - 1) / (2 phi) = {(w['eta_r_mean'] - 1) / (2 * w['phi']):.4f}"
                   f" at phi = {w['phi']:.4f} (Newtonian; 1 as phi -> 0)")
    small = [at[phis[0], we]["psi1_r_mean"] for we in wes if (phis[0], we) in at]
    if small:
        out.append(f"Psi1r at phi = {phis[0]:.4f}: {min(small):.4f} to {max(small):.4f} over "
                   "We (1 as phi -> 0)")
    slopes = []
    for phi in phis:
        g = [at[phi, we] for we in wes if (phi, we) in at]
        if len(g) >= 2:
            x, y = np.log([fig9_units(w) for w in g]).T
            slopes.append(np.polyfit(x, y, 1)[0])
    if slopes:
        out.append(f"Fig. 9 slopes of log N1 vs log sigma12: {min(slopes):.3f} to "
                   f"{max(slopes):.3f} over {len(slopes)} phi (2: N1 ~ sigma12^2)")
    for limit in (0.13, 1.0):
        dev = [abs(at[phi, we]["beta"] * (1 + 2 * phi) - 1) for phi in phis if phi <= limit
               for we in wes if (phi, we) in at]
        if dev:
            out.append(f"Fig. 10: beta within {100 * max(dev):.1f} % of 1 / (1 + 2 phi) for "
                       f"phi <= {min(limit, phis[-1]):.3f}")
    if wes:
        red = [f"{100 * (1 - at[phi, wes[-1]]['omega_mean'] / newt[phi]['omega_mean']):.0f} %"
               f" (phi {phi:.3f})" for phi in phis if phi in newt and (phi, wes[-1]) in at]
        if red:
            out.append(f"Fig. 11: spin reduction at We = {wes[-1]:g}: " + ", ".join(red))
    if len(wes) >= 2:
        pair = [f"{at[phi, wes[0]]['psi1_r_mean']:.3f} vs {at[phi, wes[1]]['psi1_r_mean']:.3f}"
                for phi in phis if (phi, wes[0]) in at and (phi, wes[1]) in at]
        if pair:
            out.append(f"Psi1r at We = {wes[0]:g} vs {wes[1]:g}, phi from {phis[0]:.3f} to "
                       f"{phis[-1]:.3f}: " + "; ".join(pair))
    if left:
        out.append("left out (not converged): " + ", ".join(left))
    return out


# ## The sweep
#
# Every option and the whole grid are checked, and the folder held against a second sweep
# into it, before any case runs (exit code 2). The cases are independent: `--jobs N` runs N
# at once on this machine; under `mpirun -n N` the ranks form groups of `--ranks-per-case`
# ranks, each taking cases from the queue. Rerunning the same command skips the cases that
# are done, resumes a stopped one from its checkpoint and writes `steady.csv` and the
# figures again ([sweeps and ensembles](../guide/sweeps.md), with the exit codes).


def _refuse(comm, msg: str) -> int:
    if comm.rank == 0:
        print(f"{NAME}: error: {msg}", file=sys.stderr, flush=True)
    return cli.EXIT["bad input"]


def main(argv=None) -> int:
    comm = MPI.COMM_WORLD
    a = arguments(argv)
    try:
        if a.jobs < 1:
            raise ValueError(f"--jobs {a.jobs}: must be >= 1")
        if a.jobs > 1 and comm.size > 1:
            raise ValueError(f"--jobs {a.jobs} under mpirun ({comm.size} ranks): the ranks "
                             "already share the cases; use --ranks-per-case")
        k = a.ranks_per_case
        if k < 1 or comm.size % k:
            raise ValueError(f"--ranks-per-case {k}: must be >= 1 and divide the {comm.size} "
                             "rank(s)")
        if not a.tol > 0:
            raise ValueError(f"--tol {a.tol}: must be a number > 0")
        if a.max_strain is not None and not math.isfinite(a.max_strain):
            raise ValueError(f"--max-strain {a.max_strain}: must be finite")
        if a.dt is not None and not (math.isfinite(a.dt) and a.dt > 0):
            raise ValueError(f"--dt {a.dt}: must be a finite number > 0")
        cases, info = grid(a)
        err = None
        if comm.rank == 0:
            try:
                check_cases(cases, a.tol, a.max_strain, k, a.overwrite)
            except ValueError as e:
                err = str(e)
        err = comm.bcast(err, root=0)
        if err is not None:
            raise ValueError(err)
        queue = sweep.hold(a.output, comm)
    except ValueError as err:
        return _refuse(comm, str(err))
    try:
        return _sweep(a, cases, info, comm)
    finally:
        if queue is not None:
            queue.close()


# Rank 0 then writes the table of every case done in the folder (those of earlier sweeps
# kept), the figures and the paper's statements, and names the cases left undone or blown
# up. The paper's grid at n = 25 and 50:
# [the paper comparisons](../results.md#steady-rheology-coarse-mesh); the densest and most
# elastic cases, and Psi1r as We -> 0: [steady rheology](../studies/steady.md).
#
# ```{figure} /figures/steady_n50_fig7a_eta_r.png
# :width: 80%
#
# Fig. 7a at n = 50: eta_r
# ```


def _sweep(a, cases: list[Case], info: dict, comm) -> int:
    """Run the checked sweep in its held folder; write the table and the figures of every
    case done there; the exit code."""
    k = a.ranks_per_case
    out = Path(a.output)
    groups = comm.size // k
    if comm.rank == 0:
        fluids = [f"We {' '.join(f'{w:g}' for w in info['we'])}"] if info["we"] else []
        fluids += ["Newtonian"] if info["newtonian"] else []
        where = (f"{a.jobs} jobs" if a.jobs > 1 else
                 f"{groups} group(s) of {k} rank(s)" if comm.size > 1 else "serial")
        dts = " ".join(f"{d:g}" for d in info["dt"])
        print(f"{NAME}: {len(cases)} cases (r {' '.join(f'{r:g}' for r in info['radii'])}; "
              f"{', '.join(fluids)}), n = {info['n']}, dt = {dts}, tol {a.tol:g}, max strain "
              f"{a.max_strain:g}, {where} -> {out}", flush=True)
    with cli.Stop() as stop:
        code, records = sweep.sweep(cases, out, a.tol, a.max_strain, comm, jobs=a.jobs,
                                    ranks_per_case=k, progress=not a.no_progress,
                                    overwrite=a.overwrite, stop=stop)
    if comm.rank == 0:
        names = {c.name for c in cases}                 # and the cases done before, kept
        earlier = [(c, rec) for c, rec in finished(out) if c.name not in names]
        every = cases + [c for c, _ in earlier]
        rows = table(every, records + [rec for _, rec in earlier])
        write_table(rows, out / "steady.csv")
        figures(every, rows, out)
        checks = paper_checks(rows)
        (out / "paper_checks.txt").write_text("".join(line + "\n" for line in checks))
        for line in checks:
            print(f"{NAME}: {line}", flush=True)
        left = [c.name for c, rec in zip(cases, records) if rec is None]
        kept = f" (and {len(earlier)} done before, kept)" if earlier else ""
        print(f"{NAME}: {len(cases) - len(left)} of {len(cases)} cases done{kept}; steady.csv "
              f"and the figures in {out}", flush=True)
        if left and code == cli.EXIT["done"]:
            code = cli.EXIT["stopped"]
        if left:
            why = "stopped" if code == cli.EXIT["stopped"] else "not done"
            print(f"{NAME}: {why}: {', '.join(left)}; rerun the same command to finish them "
                  "(done cases are skipped, a stopped one resumes from its checkpoint)",
                  file=sys.stderr, flush=True)
        bad = [r["case"] for r in rows if r["status"] in ("blow-up", "overlap")]
        if bad:
            print(f"{NAME}: blew up: {', '.join(bad)} (steady.csv: status blow-up)",
                  file=sys.stderr, flush=True)
    comm.barrier()                                    # the table and figures are written
    return code


# `cli.guard` runs `main` with fdsusp's console policy and, under MPI, ends every rank when
# one fails instead of leaving the others waiting; the exit code is main's.

if __name__ == "__main__":
    sys.exit(cli.guard(main))
