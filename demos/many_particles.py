# # Many disks: long runs, ensembles and intervals
#
"""Many disks in the sliding cell for long times: the bulk rheology with 95 % confidence
intervals, and the microstructure."""

# The paper stops at six disks and strain 10 with "too much fluctuations in our data"
# (section 4.3). This demo goes on from there: tens of disks from seeded random
# configurations, run to a large strain, one run per seed; after the start-up it averages
# the bulk rheology over a window with two 95 % confidence intervals and measures the
# microstructure.
#
# Run it with
#
# ```sh
# python3 demos/many_particles.py [--disks 24] [--phi 0.3] [--seeds 1 2 3 4] [--jobs 2]
# python3 demos/many_particles.py --disks 48 --n 100 --dt 0.0025 --we 2 --formulation log
# ```
#
# ## The runs
#
# `--disks` N disks of equal radii, or radii spread by `--polydisperse S` (relative radii
# uniform in [1 - S, 1 + S], from the seed), at area fraction `--phi`, start from a seeded
# random configuration (`fdsusp.model.configurations.random_disks`, least gap `--min-gap`)
# in the sliding bi-periodic cell L = H = `--side` (`--n` cells per side) at shear rate 1,
# eta_s = eta_p = 0.5, Oldroyd-B at `--we` (`--newtonian`, `--law giesekus --law-param
# alpha=0.2` and the other run options apply), in the balanced frame (`--frame balanced`:
# no Courant limit from a disk at a sliding side), to strain `--strain`. With the paper's
# scheme (one stress step a flow solve) the step was 0.0025: at dt = 0.005 in the point
# frame, 24 disks (seed 1) warned of the Courant and coupling numbers and overlapped at
# strain 19.59 after a stress blow-up.
#
# Contact: the scheme has no collision model, and without one disks overlap in long runs
# (six equal disks by strain 4.7 at n = 50). The demo therefore turns on the short-range
# repulsion by default, `--repulsion 10 --repulsion-range 0.02`: for a gap g below the
# range, the force strength (1 - g/range)^2 along the normal, on both disks
# ([the model](../model.md#rigid-rings-section-22)).
#
# One run per seed: `--seeds S...`, each a case of `fdsusp.app.sweep` in the folder
# `seed<S>`, run to the final strain; `--jobs J` runs J at once, and under mpirun the ranks
# form groups of `--ranks-per-case`. Rerunning the command resumes the stopped ones and
# skips the done ones ([sweeps and ensembles](../guide/sweeps.md#ensembles-of-many-disks)).
#
# ## What it measures
#
# After the start-up (from strain `--from-strain`):
#
# - eta_r, Psi1r and N1: the mean of the seeds' window means, with two 95 % intervals
#   (`fdsusp.post.intervals.ensemble`): `ci95` by Student's t across the seeds' means (two
#   seeds or more), `ci95_batch` from the batch means of every seed pooled (`--batches`
#   contiguous batches per seed; the only one with one seed);
# - the microstructure of the centres in the time series every `--sample` strain: the pair
#   distribution g(r, theta) in the sheared frame, the nearest-neighbour bond angles, and
#   the fraction of disks in flow-aligned chains
#   (`fdsusp.post.microstructure.chain_fraction`: disks closer than half the mean radius
#   whose bond lies within pi/8 of the flow direction, linked into clusters of three or
#   more), with intervals as for the rheology.
#
# ## Imports
#
# The runs are cases of `fdsusp.app.sweep` (`fdsusp.app.cases`); `fdsusp.post` has the
# intervals and the microstructure.

import csv
import math
import sys
from pathlib import Path

from mpi4py import MPI

import numpy as np

import fdsusp
from fdsusp.app import cli, sweep
from fdsusp.app.cases import Case, check_cases
from fdsusp.model.configurations import random_disks
from fdsusp.post.intervals import ensemble
from fdsusp.post.microstructure import bond_angles, chain_fraction, pair_distribution
from fdsusp.post.plots import read_series

# ## Parameters
#
# The configurations, the averages, then the defaults of every seed's run (everything not
# named keeps fdsusp's default; each seed sets its disks and its folder). Each is an option
# ([the options](#options) below).

# +
# Parameters (L = H = 1, shear rate 1, eta_s = eta_p = 0.5)
DISKS = 24                          # number of disks (--disks)
PHI = 0.3                           # area fraction (--phi)
MIN_GAP = 0.02                      # least gap of the start (--min-gap)
SEEDS = [1]                         # one run per seed (--seeds)
FROM_STRAIN = 10.0                  # the averages start here (--from-strain)
SAMPLE = 0.5                        # strain between configurations of the microstructure
BATCHES = 10                        # batches of the batch means per seed (--batches)
DEFAULTS = fdsusp.Parameters.of(
    n=50,                           # cells per side of the square mesh
    dt=0.01,                        # macro step: one flow solve per step
    frame="balanced",               # the sliding sides at +-rate H/2 on average
    we=1.0,                         # Weissenberg number lam * shear rate
    strain=50.0,                    # final strain shear_rate * t
    substeps="auto",                # stress substeps per flow solve, by the Courant number
    eta_x=0.5,                      # both-sides diffusion, eta_s (0: the paper's scheme)
    repulsion=10.0,                 # strength of the short-range repulsion
    repulsion_range=0.02,           # the gap below which it acts
    checkpoint_every=400,           # steps between checkpoints (a rerun resumes from them)
    output="results/many_particles",  # the study's folder, seed<S> folders in it
)
#: Why the default time step (``--help``).
SCHEME = ("The default dt = 0.01 at n = 50 is 4 times the old 0.0025 (2 substeps of 0.005): "
          "the bodies bound it, not the stress: at dt 0.02 two disks approaching each other "
          "cross the repulsion range 0.02 in one step and a pair's outcome changes (measured "
          "at n = 25); at 0.01 both-sides diffusion, which holds the coupling number (up to "
          "1.2 with 24 disks), moves eta_r by -0.6 % at the start-up (n = 50, strain 1-2), a "
          "tenth of the 24-disk interval (docs/studies/substeps.md).")
#: the rows of ensemble.csv
QUANTITIES = ["eta_r", "psi1_r", "N1", "chain_fraction"]
NAME = "many_particles.py"          # the demo, for messages
# -


# ## The command line
#
# The options every particle demo shares and the ensemble's own. A rerun goes on by itself,
# so `--resume` is refused; every other option is checked by name before anything runs
# (exit code 2), and the disks are made per seed, below.


def arguments(argv=None):
    """(Parameters without disks, options); bad options exit with code 2."""
    ap = cli.parser(__doc__, DEFAULTS, scheme=SCHEME)
    ap.add_argument("--disks", type=int, default=DISKS, help=f"number of disks (default "
                    f"{DISKS})")
    ap.add_argument("--phi", type=float, default=PHI, help=f"area fraction in (0, pi/4) "
                    f"(default {PHI})")
    ap.add_argument("--side", type=float, help="side L = H of the square cell, > 0, with "
                    "--n cells per side (default 1; keep the cell size h = side/n)")
    ap.add_argument("--min-gap", type=float, default=MIN_GAP, dest="min_gap",
                    help=f"least gap of the start, >= 0 (default {MIN_GAP})")
    ap.add_argument("--polydisperse", type=float, default=0.0, metavar="S",
                    help="relative radii uniform in [1 - S, 1 + S], 0 <= S < 1 (default 0)")
    seeds = ap.add_mutually_exclusive_group()
    seeds.add_argument("--seeds", type=int, nargs="+", default=SEEDS,
                       help="one run per seed >= 0 (default 1)")
    seeds.add_argument("--seed", type=int, nargs=1, dest="seeds", metavar="S",
                       help="one run, of this seed (as --seeds S)")
    ap.add_argument("--from-strain", type=float, default=FROM_STRAIN, dest="from_strain",
                    help=f"the averages start here (default {FROM_STRAIN})")
    ap.add_argument("--sample", type=float, default=SAMPLE, help="strain between the "
                    f"configurations of the microstructure (default {SAMPLE})")
    ap.add_argument("--batches", type=int, default=BATCHES, help="batches of the batch "
                    f"means, >= 2 (default {BATCHES})")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once (serial; default 1)")
    ap.add_argument("--ranks-per-case", type=int, default=1, dest="ranks_per_case",
                    help="ranks per run under mpirun (default 1)")
    a = ap.parse_args(argv)
    if a.resume is not None:
        ap.error("--resume: this demo goes on when its command is run again (each seed from "
                 "its checkpoint, the finished ones skipped)")
    if a.side is not None and not (math.isfinite(a.side) and a.side > 0):
        ap.error(f"argument --side: must be a number > 0, not {a.side:g}")
    P = cli.parameters(a, DEFAULTS, demo=NAME, L=a.side, H=a.side, side=None, disks=None,
                       phi=None, min_gap=None,
                       polydisperse=None, seeds=None, from_strain=None, sample=None,
                       batches=None, jobs=None, ranks_per_case=None)
    strain = P.shear.strain
    rules = [("--strain", math.isfinite(strain) and strain > 0, "a finite number > 0"),
             ("--disks", a.disks >= 1, ">= 1"),
             ("--min-gap", math.isfinite(a.min_gap) and a.min_gap >= 0, "finite, >= 0"),
             ("--polydisperse", 0 <= a.polydisperse < 1, "in [0, 1)"),
             ("--seed/--seeds", min(a.seeds) >= 0 and len(set(a.seeds)) == len(a.seeds),
              "integers >= 0, each once"),
             ("--from-strain", 0 <= a.from_strain < P.shear.strain,
              f"in [0, --strain {P.shear.strain:g})"),
             ("--sample", math.isfinite(strain * a.sample) and 0 < a.sample <= strain / 2
              and abs(strain / a.sample - round(strain / a.sample)) < 1e-9,
              f"> 0, at most half --strain {strain:g} and divide it"),
             ("--sample", math.isfinite(a.sample / P.numerics.dt) and abs(
                 a.sample / P.numerics.dt - round(a.sample / P.numerics.dt)) < 1e-9,
              f"a whole number of steps of dt {P.numerics.dt:g} (the runs go in whole "
              "samples)"),
             ("--batches", a.batches >= 2, ">= 2"),
             ("--jobs", a.jobs >= 1, ">= 1"), ("--ranks-per-case", a.ranks_per_case >= 1,
                                              ">= 1")]
    for name, ok, rule in rules:
        if not ok:
            ap.error(f"argument {name}: must be {rule}")
    return P, a


# ## The seeds
#
# The disks of a seed (its radii, with `--polydisperse`, from the same seed), and a case of
# the sweep per seed, run in stretches of whole samples.


def configuration(P: fdsusp.Parameters, a, seed: int) -> list[list[float]]:
    """The disks of one seed in the cell of ``P``."""
    ratios = None
    if a.polydisperse > 0:
        rng = np.random.default_rng([seed, 1])
        ratios = rng.uniform(1 - a.polydisperse, 1 + a.polydisperse, a.disks)
    L, H = P.numerics.L, P.numerics.H
    return random_disks(a.disks, a.phi, ratios, a.min_gap, seed, L, H)


def cases(P: fdsusp.Parameters, a) -> list[Case]:
    """One sweep case per seed, run to the final strain (tol 0) in stretches of whole
    samples (its "period")."""
    out = Path(P.output.folder)
    return [Case(f"seed{s}", P.replace(disks=configuration(P, a, s),
                                             output=str(out / f"seed{s}")),
                       period=a.sample, columns=["eta_r", "psi1_r"]) for s in a.seeds]


# ## The statistics
#
# Of each run: its series in the window, and the configurations every `--sample` strain for
# the chains, the bond angles and the pair distribution.


def measure(folder: Path, P: fdsusp.Parameters, a) -> dict:
    """The window's series and statistics of one run (:data:`QUANTITIES`, g, bond angles):
    the window from --from-strain to --strain, also of a run that went further (a study
    asked for a shorter one since)."""
    s = read_series(folder)
    keep = s["strain"] <= P.shear.strain + 1e-9
    s = {k: v[keep] for k, v in s.items()}
    d = np.array(P.particles.disks)
    L, H = P.numerics.L, P.numerics.H
    win = s["strain"] >= a.from_strain - 1e-9
    out = {"strain": s["strain"], "series": {q: s[q] for q in QUANTITIES[:3]}}
    out["window"] = {q: s[q][win] for q in QUANTITIES[:3]}
    at = np.arange(a.from_strain, s["strain"][-1] + 1e-9, a.sample)
    rows = np.unique([int(np.argmin(np.abs(s["strain"] - t))) for t in at])
    frames = [np.c_[[s[f"x_{i}"][k] for i in range(len(d))],
                    [s[f"y_{i}"][k] for i in range(len(d))]] for k in rows]
    shifts = s["shift"][rows]
    out["frames"], out["shifts"] = frames, shifts
    chains = np.array([chain_fraction(c, d[:, 2], L, H, sh) for c, sh in zip(frames, shifts)])
    out["series"]["chain_fraction"] = (s["strain"][rows], chains)
    out["window"]["chain_fraction"] = chains
    out["angles"] = (np.concatenate([bond_angles(c, L, H, sh) for c, sh in zip(frames, shifts)])
                     if len(d) >= 2 else np.empty(0))     # one disk: no bonds
    return out


# The rows of `ensemble.csv`: per quantity its mean, the half-widths `ci95` and
# `ci95_batch`, the batches of the batch means (at most `--batches`) and the seeds.


def table(runs: dict[int, dict], batches: int) -> list[dict]:
    """The rows of ensemble.csv (:func:`fdsusp.post.intervals.ensemble` of each quantity; the
    chain fraction, sampled every --sample, in at most as many batches as samples)."""
    rows = []
    for q in QUANTITIES:
        series = [r["window"][q] for r in runs.values()]
        nb = min(batches, min(len(x) for x in series))
        if nb < batches:
            print(f"{NAME}: {q}: --batches {batches} reduced to {nb}, its samples in the window")
        if not all(np.isfinite(x).all() for x in series):        # Psi1r, N1: Newtonian
            e = {"mean": math.nan, "ci": math.nan, "ci_batch": math.nan}
        else:
            e = ensemble(series, nb)
        rows.append({"quantity": q, "mean": e["mean"],
                     "ci95": e["ci"] if len(series) >= 2 else e["ci_batch"],
                     "ci95_batch": e["ci_batch"], "batches": nb,
                     "seeds": " ".join(str(k) for k in runs)})
    return rows


# ## The figures
#
# `rheology.png` (eta_r and Psi1r of every seed, the band of the mean and its interval),
# `pair_distribution.png` and `bond_angles.png` (two disks or more) and `chains.png`.


def figures(runs: dict[int, dict], rows: list[dict], P: fdsusp.Parameters, a, out: Path) -> None:
    """rheology.png, pair_distribution.png, bond_angles.png, chains.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    stats = {r["quantity"]: r for r in rows}
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), dpi=120)
    for ax, q, label in zip(axes, ["eta_r", "psi1_r"], [r"$\eta_r$", r"$\Psi_{1r}$"]):
        for seed, r in runs.items():
            ax.plot(r["strain"], r["series"][q], lw=0.7, label=f"seed {seed}")
        m, ci = stats[q]["mean"], stats[q]["ci95"]
        if np.isfinite(m):
            ax.axhspan(m - ci, m + ci, color="k", alpha=0.15, label="mean, 95 %")
        ax.axvline(a.from_strain, color="k", ls=":", lw=0.8)
        ax.set_xlabel(r"$\dot\gamma t$")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "rheology.png")
    plt.close(fig)

    if len(P.particles.disks) < 2:
        print(f"{NAME}: one disk, no pairs: no pair_distribution.png, bond_angles.png")
    else:
        _pairs(runs, P, out, plt)

    fig, ax = plt.subplots(figsize=(5, 3.6), dpi=120)
    for seed, r in runs.items():
        ax.plot(*r["series"]["chain_fraction"], lw=0.8, label=f"seed {seed}")
    ax.set_xlabel(r"$\dot\gamma t$")
    ax.set_ylabel("fraction of disks in flow-aligned chains")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "chains.png")
    plt.close(fig)


def _pairs(runs: dict[int, dict], P: fdsusp.Parameters, out: Path, plt) -> None:
    """pair_distribution.png and bond_angles.png (two disks or more)."""
    L, H = P.numerics.L, P.numerics.H
    r_mean = float(np.mean([d[2] for d in P.particles.disks]))
    r_edges = np.linspace(0, min(L, H) / 2, 41)
    t_edges = np.linspace(0, 2 * np.pi, 37)
    g = np.mean([pair_distribution(r["frames"], L, H, r["shifts"], r_edges, t_edges)
                 for r in runs.values()], axis=0)
    fig = plt.figure(figsize=(5, 4.4), dpi=120)
    ax = fig.add_subplot(projection="polar")
    ax.grid(False)                           # pcolormesh over a grid is deprecated (mpl 3.5)
    mesh = ax.pcolormesh(t_edges, r_edges / r_mean, g, cmap="viridis", shading="flat")
    fig.colorbar(mesh, ax=ax, label=r"$g(r, \theta)$")
    ax.set_title(r"pair distribution, $r$ in mean radii", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "pair_distribution.png")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5, 3.6), dpi=120)
    angles = np.concatenate([r["angles"] for r in runs.values()])
    ax.hist(np.degrees(angles), bins=36, range=(0, 180), density=True)
    ax.axhline(1 / 180, color="k", ls="--", lw=0.8, label="isotropic")
    ax.set_xlabel("nearest-neighbour bond angle (degrees from the flow direction)")
    ax.set_ylabel("density")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "bond_angles.png")
    plt.close(fig)


# ## The ensemble
#
# The cases are checked (and the folder held against a second run into it) before any
# runs; then the sweep runs every seed, resuming the stopped ones. Rank 0 leaves out a seed
# that blew up or overlapped (named), measures the others and writes `ensemble.csv`, the
# figures and a line per quantity; `--movie` adds a movie to each run folder. A stop before
# every seed finished writes no `ensemble.csv`: it would not be the study's. 24 disks to
# strain 50 and what the repulsion changes:
# [six and many disks](../studies/many_disks.md#many-disks-long-runs-and-the-repulsion).
#
# ```{figure} /figures/many_particles_seed1_strain12.png
# :width: 80%
#
# eta_r and Psi1r of 24 disks, seed 1, to strain 12 (`--strain 12`; the band: the mean
# over strain 10-12, from one seed)
# ```


def main(argv=None) -> int:
    comm = MPI.COMM_WORLD
    P, a = arguments(argv)
    out = Path(P.output.folder)
    try:
        if a.jobs > 1 and comm.size > 1:
            raise ValueError(f"--jobs {a.jobs} under mpirun: use --ranks-per-case")
        if comm.size % a.ranks_per_case:
            raise ValueError(f"--ranks-per-case {a.ranks_per_case}: must divide the "
                             f"{comm.size} rank(s)")
        todo = cases(P, a)
        err = None
        if comm.rank == 0:
            try:
                check_cases(todo, 0.0, P.shear.strain, a.ranks_per_case, a.overwrite)
            except ValueError as e:
                err = str(e)
        err = comm.bcast(err, root=0)
        if err is not None:
            raise ValueError(err)
        queue = sweep.hold(out, comm)
    except ValueError as err:
        if comm.rank == 0:
            print(f"{NAME}: error: {err}", file=sys.stderr, flush=True)
        return cli.EXIT["bad input"]
    try:
        if comm.rank == 0:
            print(f"{NAME}: {a.disks} disks, phi = {a.phi:g}, seeds "
                  f"{' '.join(map(str, a.seeds))}, n = {P.numerics.n}, dt = {P.numerics.dt:g},"
                  f" to strain {P.shear.strain:g} -> {out}", flush=True)
        with cli.Stop() as stop:
            code, records = sweep.sweep(todo, out, 0.0, P.shear.strain, comm, jobs=a.jobs,
                                        ranks_per_case=a.ranks_per_case,
                                        progress=not a.no_progress, overwrite=a.overwrite,
                                        stop=stop)
    finally:
        if queue is not None:
            queue.close()
    if comm.rank != 0:
        return code
    if code == cli.EXIT["stopped"] or (stop and any(rec is None for rec in records)):
        print(f"{NAME}: stopped before every seed finished: no ensemble.csv (it would not be "
              "the study's); run the command again to go on", file=sys.stderr)
        return cli.EXIT["stopped"]
    ended = {c.name: rec["message"] for c, rec in zip(todo, records)
             if rec is not None and rec["status"] in ("blow-up", "overlap")}
    for name, message in ended.items():
        print(f"{NAME}: {name} left out: {message}", file=sys.stderr)
    done = {int(c.name[4:]): c for c, rec in zip(todo, records)
            if rec is not None and c.name not in ended}
    if not done:
        if len(ended) < len(todo):
            why = f"; rerun the command to go on ({len(todo) - len(ended)} unfinished)"
        else:
            why = ": every seed ended early (see above), and a rerun ends there again"
        print(f"{NAME}: no run finished{why}", file=sys.stderr)
        return code
    runs = {s: measure(c.folder, c.params, a) for s, c in done.items()}
    rows = table(runs, a.batches)
    with open(out / "ensemble.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["quantity", "mean", "ci95", "ci95_batch", "batches",
                                           "seeds"])
        w.writeheader()
        w.writerows(rows)
    figures(runs, rows, next(iter(done.values())).params, a, out)
    for r in rows:
        print(f"{NAME}: {r['quantity']:<15} {r['mean']:.5g} +- {r['ci95']:.3g} (95 %; "
              f"batch means {r['ci95_batch']:.3g}; seeds {r['seeds']})")
    print(f"{NAME}: ensemble.csv and the figures in {out}")
    return code


# `cli.guard` runs `main` with fdsusp's console policy and, under MPI, ends every rank when
# one fails instead of leaving the others waiting; the exit code is main's
# ([exit codes](../guide/long_runs.md#exit-codes)).

if __name__ == "__main__":
    sys.exit(cli.guard(main))
