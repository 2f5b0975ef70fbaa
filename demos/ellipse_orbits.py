# # Ellipse orbits against We
#
"""What the polymer does to a tumbling ellipse: the orbit period T(We)/T_J and the time spent
near the flow direction, for several aspect ratios."""

# A study built on the [one-ellipse demo](ellipse.md): one ellipse per case, each aspect
# ratio at each Weissenberg number, run for a few Jeffery periods; from each angle series it
# measures the period of the orbit and how long the ellipse lingers near the flow
# direction, and it says when an ellipse stops tumbling (ten cases at the defaults).
#
# Run it with
#
# ```sh
# python3 demos/ellipse_orbits.py [--ratios 2 4] [--we-list 0 0.5 1 2] [--n 50]
# python3 demos/ellipse_orbits.py --n 25 --dt 0.01 --ratios 2 --we-list 0 1
# ```
#
# ## The cases
#
# Each case is one ellipse of semi-axes a = `--major` and b = a/ratio (`--ratios`), centred
# in the sliding bi-periodic cell, its axis along the flow at the start, in the fluid of
# fdsusp (eta_s = eta_p = 0.5, Oldroyd-B; We = 0 is the Newtonian fluid) at each
# `--we-list` value, run to `--periods` Jeffery periods T_J = 2 pi (a/b + b/a) (strain,
# shear rate 1). The usual run options (`--n`, `--dt`, `--formulation`, `--frame`, ...)
# apply to every case.
#
# ## What it measures
#
# From the angle phi of each case (`fdsusp.post.orbits.orbit`):
#
# - T, the time between the last two turns by pi, times two, against T_J and against the
#   Newtonian case's T_0 on the same mesh (the confinement of the cell lengthens both
#   alike);
# - `near`: the fraction of the last half period (a turn by pi) spent within `--near` of
#   the flow direction, beside Jeffery's (2/pi) atan((a/b) tan(near));
# - a case that stops turning (no turn by pi in its last T_J, the angle changing by less
#   than 1e-3 rad per unit strain at the end) is reported `settled` with its final angle.
#
# ## Imports
#
# `fdsusp.post.orbits` has Jeffery's period and band and the analysis of an angle series;
# `check_reach` refuses a case this machine cannot run (too many steps, too little memory)
# before any case runs.

import csv
import math
import sys
from pathlib import Path

from mpi4py import MPI

import fdsusp
from fdsusp.app import cli
from fdsusp.post.orbits import NEAR, jeffery_near, jeffery_period, orbit
from fdsusp.post.plots import read_series
from fdsusp.run.preflight import check_reach, check_study

# ## Parameters
#
# The grid of cases, then the defaults of every case's run (everything not named keeps
# fdsusp's default; each case sets its ellipse, its We and its strain). Each is an option
# ([the options](#options) below).

# +
MAJOR = 0.2                         # semi-axis a (--major)
RATIOS = (2.0, 4.0)                 # aspect ratios a/b (--ratios)
WES = (0.0, 0.25, 0.5, 1.0, 2.0)    # Weissenberg numbers, 0 the Newtonian fluid (--we-list)
PERIODS = 2.5                       # Jeffery periods each case runs (--periods)
DEFAULTS = fdsusp.Parameters.of(
    n=50,                           # cells per side of the square mesh
    dt=0.01,                        # macro step: one flow solve per step
    output="results/ellipse_orbits",  # the study's folder, a run folder per case in it
    checkpoint_every=400,           # steps between checkpoints (a rerun resumes from them)
    substeps="auto",                # stress substeps per flow solve, by the Courant number
    eta_x=0.5,                      # both-sides diffusion, eta_s (0: the paper's scheme)
)
#: Why the default time step (``--help``).
SCHEME = ("The default dt = 0.01 at n = 50 is twice the old 0.005 (2 substeps of 0.005), the "
          "ratio measured on one ellipse at n = 25 (demos/ellipse.py; docs/studies/"
          "substeps.md).")
#: the columns of orbits.csv, a row per case
COLUMNS = ["ratio", "we", "n", "strain", "turns", "T", "T_over_TJ", "T_over_T0", "near",
           "near_jeffery", "settled", "final_angle"]
# -


# ## One case
#
# The ellipse of a case and its strain: `--periods` Jeffery periods rounded up to whole
# steps, in the folder `ar<ratio>_We<We>`.


def case(P: fdsusp.Parameters, ratio: float, we: float, major: float, periods: float,
         folder: Path) -> fdsusp.Parameters:
    """The parameters of one case: ``periods`` Jeffery periods, in whole steps."""
    body = {"shape": "ellipse", "center": [0.5, 0.5], "axes": [major, major / ratio],
            "angle": 0.0}
    TJ = jeffery_period(major, major / ratio)
    kw = {"newtonian": True} if we == 0 else {"newtonian": False, "we": we}
    return P.replace(bodies=[body], strain=round(P.numerics.dt * math.ceil(
        periods * TJ / P.numerics.dt), 12), output=str(folder / f"ar{ratio:g}_We{we:g}"),
        **kw)


# A case that stopped goes on from its checkpoint when the study is run again, and one that
# reached its strain is skipped (the runner does nothing past the end).


def run(P: fdsusp.Parameters, comm, stop: list) -> None:
    """Run a case, or resume it from its checkpoint (nothing is run once it is at its end);
    a signal in ``stop`` ends it after the step under way, with a checkpoint there."""
    resume = (Path(P.output.folder) / "checkpoint" / "checkpoint.json").exists()
    fdsusp.Runner(fdsusp.Simulation(P, comm)).run(progress=False, resume=resume, stop=stop)


# ## The figures
#
# `orbits.png`: T/T_J and `near` against We, a line per aspect ratio (dashed: Jeffery's
# `near`); `angles.png`: phi against the strain, a panel per aspect ratio.


def figures(rows: list[dict], series: dict, out: Path) -> None:
    """orbits.png and angles.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ratios = sorted({r["ratio"] for r in rows})
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.6), dpi=120)
    for ratio in ratios:
        rs = sorted((r for r in rows if r["ratio"] == ratio), key=lambda r: r["we"])
        we = [r["we"] for r in rs]
        a1.plot(we, [r["T_over_TJ"] for r in rs], "o-", label=f"a/b = {ratio:g}")
        line, = a2.plot(we, [r["near"] for r in rs], "o-", label=f"a/b = {ratio:g}")
        a2.axhline(rs[0]["near_jeffery"], ls="--", color=line.get_color(), lw=0.8)
    a1.set_xlabel("We")
    a1.set_ylabel(r"$T/T_J$")
    a2.set_xlabel("We")
    a2.set_ylabel(r"fraction of the period near the flow direction")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend()
    fig.tight_layout()
    fig.savefig(out / "orbits.png")
    plt.close(fig)
    fig, axes = plt.subplots(1, len(ratios), figsize=(4.5 * len(ratios), 3.6), dpi=120,
                             squeeze=False)
    for ax, ratio in zip(axes[0], ratios):
        for (rt, we), (t, phi) in sorted(series.items()):
            if rt == ratio:
                ax.plot(t, phi, label=f"We = {we:g}")
        ax.set_title(f"a/b = {ratio:g}")
        ax.set_xlabel(r"$\dot\gamma t$")
        ax.set_ylabel(r"$\phi$ (rad)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "angles.png")
    plt.close(fig)


# ## The study
#
# The options every particle demo shares and the study's own. The study goes on when its
# command is run again, so `--resume` is refused, and so are `--we`, `--strain` and
# `--newtonian`, which each case sets itself; a bad grid value is refused by name (exit code
# 2). Every case is checked before the first runs, then they run one after the other, each
# into its own run folder. A case whose stress blows up or whose ellipse overlaps its image
# is left out and the others go on; the study then ends with that case's exit code (4 or 3).
# Rank 0 then writes `orbits.csv` (the columns above), the two figures, and a line per case.
# What it gave at a/b = 2 and 4 on three meshes, and where the
# a/b = 4 ellipse stops tumbling: [ellipse orbits](../studies/ellipse.md).
#
# ```{figure} /figures/ellipse_orbits_n25.png
# :width: 80%
#
# T/T_J and the time near the flow direction against We, n = 25
# ```


def main(argv=None) -> int:
    comm = MPI.COMM_WORLD
    ap = cli.parser(__doc__, DEFAULTS, scheme=SCHEME)
    ap.add_argument("--ratios", type=float, nargs="+", default=list(RATIOS),
                    help="aspect ratios a/b >= 1 (default 2 4)")
    ap.add_argument("--we-list", type=float, nargs="+", default=list(WES),
                    help="Weissenberg numbers, 0 for the Newtonian fluid (default "
                         "0 0.25 0.5 1 2)")
    ap.add_argument("--major", type=float, default=MAJOR,
                    help=f"semi-axis a, 0 < a < 1/2 (default {MAJOR})")
    ap.add_argument("--periods", type=float, default=PERIODS,
                    help=f"Jeffery periods to run, > 1 (default {PERIODS})")
    ap.add_argument("--near", type=float, default=NEAR,
                    help="half-width (rad) of the band about the flow direction, in (0, pi/2) "
                         "(default pi/8)")
    a = ap.parse_args(argv)
    if a.resume is not None:
        ap.error("--resume: this study goes on when its command is run again (each case from "
                 "its checkpoint, the finished ones skipped)")
    fixed = [o for o in ("we", "strain", "newtonian") if getattr(a, o, None)]
    if fixed:
        ap.error(f"{', '.join('--' + o for o in fixed)}: each case sets its We (--we-list, 0 "
                 "for the Newtonian fluid) and its strain (--periods) itself; drop "
                 f"{'them' if len(fixed) > 1 else 'it'}")
    finite = math.isfinite
    for name, ok, rule in (("--ratios", all(finite(r) and r >= 1 for r in a.ratios),
                            "finite, >= 1"),
                           ("--we-list", all(finite(w) and w >= 0 for w in a.we_list),
                            "finite, >= 0"),
                           ("--major", 0 < a.major < 0.5, "in (0, 1/2)"),
                           ("--periods", finite(a.periods) and a.periods > 1, "finite, > 1"),
                           ("--near", 0 < a.near < math.pi / 2, "in (0, pi/2)")):
        if not ok:
            print(f"ellipse_orbits.py: error: {name} must be {rule}", file=sys.stderr)
            return cli.EXIT["bad input"]
    P0 = cli.parameters(a, DEFAULTS, demo="ellipse_orbits.py", ratios=None, we_list=None,
                        major=None, periods=None, near=None)
    out = Path(P0.output.folder)
    params = {(r, w): case(P0, r, w, a.major, a.periods, out) for r in a.ratios for w in a.we_list}
    try:
        for (r, w), P in params.items():
            try:
                P.check()
                check_reach(P)
            except ValueError as err:
                raise ValueError(f"the case a/b = {r:g}, We = {w:g}: {err}") from None
        check_study(out, ["orbits.csv", *(Path(P.output.folder).name for P in params.values())])
    except ValueError as err:
        if comm.rank == 0:
            print(f"ellipse_orbits.py: error: {err}", file=sys.stderr)
        return cli.EXIT["bad input"]
    failed: dict[tuple[float, float], int] = {}        # case -> its exit code
    with cli.Stop() as stop:
        for (r, w), P in params.items():
            N = P.numerics
            for warning in P.particles.warnings(N.L, N.H, N.n) if comm.rank == 0 else []:
                print(f"ellipse_orbits.py: warning: a/b = {r:g}: {warning}", file=sys.stderr)
            if comm.rank == 0:
                print(f"ellipse_orbits.py: a/b = {r:g}, We = {w:g}, n = {P.numerics.n}, "
                      f"to strain {P.shear.strain:g} -> {P.output.folder}", flush=True)
            try:
                run(P, comm, stop)
            except (fdsusp.BlowUpError, fdsusp.OverlapError) as err:
                if comm.rank == 0:
                    print(f"ellipse_orbits.py: stopped: a/b = {r:g}, We = {w:g}: {err}; the "
                          f"output in {P.output.folder} is valid up to the step before; the "
                          "other cases go on", file=sys.stderr)
                failed[r, w] = cli.EXIT["blow-up" if isinstance(err, fdsusp.BlowUpError)
                                        else "overlap"]
                continue
            if comm.allreduce(len(stop)):
                if comm.rank == 0:
                    print(f"ellipse_orbits.py: stopped by {stop[0]} in the case a/b = {r:g}, "
                          f"We = {w:g}, with a checkpoint there; run the same command again "
                          "to go on", file=sys.stderr)
                return cli.EXIT["stopped"]
    code = next(iter(failed.values()), 0)       # the first case's that failed, if one did
    if comm.rank != 0:
        return code
    rows, series, T0 = [], {}, {}
    for (r, w), P in sorted(params.items()):
        if (r, w) in failed:
            continue
        s = read_series(Path(P.output.folder))
        b = a.major / r
        TJ = jeffery_period(a.major, b)
        o = orbit(s["strain"], s["angle_0"], TJ, a.near)
        if w == 0:
            T0[r] = o["T"]
        series[r, w] = (s["strain"], s["angle_0"])
        rows.append({"ratio": r, "we": w, "n": P.numerics.n, "strain": s["strain"][-1],
                     **o, "T_over_TJ": o["T"] / TJ, "near_jeffery": jeffery_near(r, a.near)})
    if not rows:
        return code
    for row in rows:
        row["T_over_T0"] = row["T"] / T0.get(row["ratio"], math.nan)
    with open(out / "orbits.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for row in rows:
            w.writerow({k: row[k] for k in COLUMNS})
    figures(rows, series, out)
    for row in rows:
        print(f"ellipse_orbits.py: a/b = {row['ratio']:g}, We = {row['we']:g}: "
              f"{row['turns']} half turns, T/T_J = {row['T_over_TJ']:.4f}, "
              f"T/T_0 = {row['T_over_T0']:.4f}, near = {row['near']:.3f} "
              f"(Jeffery {row['near_jeffery']:.3f})"
              + (f", settled at {row['final_angle']:.4f} rad" if row["settled"] else ""))
    print(f"ellipse_orbits.py: orbits.csv, orbits.png, angles.png in {out}")
    for r, w in failed:
        print(f"ellipse_orbits.py: a/b = {r:g}, We = {w:g} is not in them: it stopped (above)",
              file=sys.stderr)
    return code


# `cli.guard` runs `main` with fdsusp's console policy and, under MPI, ends every rank when
# one fails instead of leaving the others waiting; the exit code is main's
# ([exit codes](../guide/long_runs.md#exit-codes)).

if __name__ == "__main__":
    sys.exit(cli.guard(main))
