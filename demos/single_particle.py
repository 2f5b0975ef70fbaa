# # One disk in simple shear (section 4.1)
#
"""One freely suspended disk in simple shear of an Oldroyd-B fluid (paper, section 4.1)."""

# Section 4.1 of the paper puts one rigid disk in the sliding bi-periodic cell and follows
# its spin and the bulk stress it causes (Figs. 4-6). Seen from the cell, the configuration
# repeats every unit of strain: the centred disk does not translate, it spins at a
# fluctuating omega(t), and once the polymer stress has developed every response has period
# 1 in shear_rate t (in a Newtonian fluid from the start). This demo runs that disk and plots
# omega, eta_r and Psi1r; `--paper` runs the paper's mesh study of Fig. 4.
#
# Run it with
#
# ```sh
# python3 demos/single_particle.py [--radius 0.2] [--center 0.5 0.5] [--we 0.5] [--newtonian]
# python3 demos/single_particle.py --paper [--strain 5]
# mpirun -n 2 python3 demos/single_particle.py
# ```
#
# ## The problem
#
# A rigid ring of radius r, centre (0.5, 0.5) by default, torque- and force-free, in the
# sliding bi-periodic cell L = H = 1 with shear rate 1 and eta_s = eta_p = 0.5. The flow is
# (28)-(35) of the paper, as in the [start-up demo](startup_shear.md): Q2/DPC1/Q1 flow with
# DEVSS and DQ1 stress by DG/AB2, the sliding constraints as multiplier rows, and for the
# disk the rigid-ring collocation rows (41): at each of the ring's points x_k
#
# ```text
# u(x'_k) - U - omega k x (x_k - X) = f'_k,
# ```
#
# x'_k the point relocated into the cell and f'_k the velocity jump of its zone (25), (26).
# The force- and torque-free rows (23), (24) are their transposed columns, so U and omega
# come out of the same saddle solve ([the model](../model.md#rigid-rings-section-22)).
#
# ## Imports
#
# The options and the run come from `fdsusp.app.cli`; `fdsusp.post.plots` draws the
# panels of Figs. 4-6 and the table of differences between meshes.

import sys
from pathlib import Path

from mpi4py import MPI

import fdsusp
from fdsusp.app import cli
from fdsusp.post.plots import mesh_report, plot_rheology

# ## Parameters
#
# The disk, then the defaults of the run (everything not named keeps fdsusp's default) and
# the three runs of `--paper`. The disk and each parameter are options (`--radius`,
# `--center`, `--n`, ...: [the options](#options) below).

# +
# Defaults: n = 25, r = 0.2, We = 0.5, strain 2 (L = H = 1, shear rate 1, eta_s = eta_p = 0.5)
RADIUS, CENTER = 0.2, (0.5, 0.5)    # the disk: radius and centre
DEFAULTS = fdsusp.Parameters.of(
    n=25,                           # cells per side of the square mesh
    we=0.5,                         # Weissenberg number lam * shear rate
    dt=0.02,                        # macro step: one flow solve per step
    strain=2.0,                     # final strain shear_rate * t
    disks=[[*CENTER, RADIUS]],      # one disk [x, y, r]
    substeps="auto",                # stress substeps per flow solve, by the Courant number
    eta_x=0.5,                      # both-sides diffusion, eta_s (0: the paper's scheme)
    output="results/single_particle",  # the run folder
)
#: Why the default time step (``--help``).
SCHEME = ("The default dt = 0.02 at n = 25 is twice the paper's 0.01 (2 substeps of 0.01): "
          "period means of omega, eta_r and Psi1r within 0.04 % of dt = 0.0025 at We = 0.5 "
          "and 2.5, r = 0.2; the r = 0.4, We = 2.5 disk that blows up with the paper's "
          "scheme at dt 0.01 runs (measured with 4 substeps; docs/studies/substeps.md). "
          "--paper uses the paper's steps.")
# Fig. 4: (n, points, dt)
PAPER = [(25, 32, 0.01), (50, 64, 0.005), (100, 128, 0.0025)]
PAPER_STRAIN = 5.0                  # --paper: the final strain unless --strain is given
# -


# ## The command line
#
# The options every particle demo shares (`cli.parser`), and the disk's own: `--radius` and
# `--center` replace the one disk of the defaults (or of a `--config`). `--paper` fixes the
# mesh, the points, the step, the disk and We itself, so giving them with it is refused
# (exit code 2) rather than ignored.


def arguments(argv=None):
    """(Parameters, options) of the command line; bad options and --config exit with code 2."""
    ap = cli.parser(__doc__, DEFAULTS, scheme=SCHEME)
    ap.add_argument("--radius", type=float, help=f"disk radius, 0 < r < 1/2 (default {RADIUS})")
    ap.add_argument("--center", type=float, nargs=2, metavar=("X", "Y"),
                    help=f"disk centre in [0, 1) x [0, 1) (default {CENTER[0]} {CENTER[1]})")
    ap.add_argument("--paper", action="store_true", help="the convergence study of Fig. 4")
    a = ap.parse_args(argv)
    fixed = [o for o in ("n", "dt", "points", "we", "radius", "center")
             if getattr(a, o, None) is not None]
    if a.paper and fixed:
        ap.error(f"{', '.join('--' + o for o in fixed)} with --paper: the study of Fig. 4 sets "
                 "n, the points, dt, the disk and We itself; drop them (--strain, the solver "
                 "and the output may be given)")
    P = cli.parameters(a, DEFAULTS, demo="single_particle.py", radius=None, center=None,
                       paper=None)
    if a.radius is not None or a.center is not None:
        x, y, r = P.particles.disks[0] if len(P.particles.disks) == 1 else [*CENTER, RADIUS]
        cx, cy = a.center if a.center is not None else (x, y)
        P = P.replace(disks=[[cx, cy, a.radius if a.radius is not None else r]])
    return P, a


# ## The run, or the study
#
# One run writes the run folder ([outputs](../guide/outputs.md)): `timeseries.csv` (a row
# per step with x_0, y_0, u_0, v_0 and omega_0 beside the bulk stress), `parameters.json`,
# `fields.xdmf` (u, p, tau_p, tr A and the disks as cells) and `rings.xdmf` (the collocation
# points and rings), then the plots `omega.png` (omega / (-shear rate)), `eta_r.png` and
# `psi1_r.png` against shear_rate t, the panels of Figs. 4-6. At the defaults it ends with
# `omega/(-rate) = 0.4727, eta_r = 1.2499, Psi1_r = 1.1967` (serially).
#
# `--paper` runs the convergence study of Fig. 4 instead: n = 25, 50, 100 with 32, 64, 128
# points and dt = 0.01, 0.005, 0.0025 (r = 0.2, We = 0.5), into the subfolders `h25`,
# `h50`, `h100`, plots the three together and prints (and writes to `mesh_differences.txt`)
# the values and their differences between meshes at five strains. What it gave:
# [the paper comparisons](../results.md#one-disk).
#
# ```{figure} /figures/single_particle_eta_r.png
# :width: 80%
#
# eta_r of the Fig. 4 study (`--paper`): n = 25, 50, 100
# ```


def main(argv=None) -> int:
    comm = MPI.COMM_WORLD
    P, a = arguments(argv)
    if not a.paper:
        code, row = cli.run("single_particle.py", P, a, comm, plots=lambda out: plot_rheology(
            {"": out}, out, P.fluid.newtonian, P.shear.rate))
        if row is not None and comm.rank == 0:
            spin = -row["omega_0"] / P.shear.rate
            print(f"strain {row['strain']:.4g}: omega/(-rate) = {spin:.6f}, "
                  f"eta_r = {row['eta_r']:.6f}, Psi1_r = {row['psi1_r']:.6f}")
            print(f"output and plots in {P.output.folder}")
        return code
    study = [P.replace(n=n, points=points, dt=dt, disks=[[*CENTER, RADIUS]], we=0.5,
                     strain=a.strain or PAPER_STRAIN, output=str(Path(P.output.folder) / f"h{n}"))
             for n, points, dt in PAPER]
    code, runs = cli.mesh_study("single_particle.py", study, a, comm)
    if code == 2:
        return code
    if comm.rank == 0:
        plot_rheology(runs, Path(P.output.folder), P.fluid.newtonian, P.shear.rate)
        mesh_report(runs, ["omega_0", "eta_r", "psi1_r"], study[0].shear.strain,
                    Path(P.output.folder))
        print(f"plots and mesh_differences.txt in {P.output.folder}")
    return code


# `cli.guard` runs `main` with fdsusp's console policy and, under MPI, ends every rank when
# one fails instead of leaving the others waiting; the exit code is main's
# ([exit codes](../guide/long_runs.md#exit-codes)).

if __name__ == "__main__":
    sys.exit(cli.guard(main))
