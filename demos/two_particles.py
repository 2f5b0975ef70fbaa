# # Two disks that orbit each other (section 4.2)
#
"""Two disks placed point-symmetrically about the cell centre (paper, section 4.2)."""

# Section 4.2 of the paper follows two disks that the shear brings together (Figs. 12-19).
# The upper-left disk drifts right, the lower-right one left; they meet, and in the
# Oldroyd-B fluid keep orbiting each other (kissing-tumbling-tumbling), while in a Newtonian
# fluid they separate again. The motion stays point-symmetric about (0.5, 0.5). This demo
# runs the pair, plots the orbit of the upper-left disk and the bulk stress, and with
# `--paper` runs the paper's mesh study of Figs. 18-19.
#
# Run it with
#
# ```sh
# python3 demos/two_particles.py [--distance 0.025] [--we 0.5] [--newtonian]
# python3 demos/two_particles.py --snapshots 5.75 8.125 --strain 10
# python3 demos/two_particles.py --shear reversal     # forward, then back
# mpirun -n 2 python3 demos/two_particles.py --paper
# ```
#
# ## The problem
#
# Two disks of radius 0.12 at (0.5 - a, 0.5 + D) and (0.5 + a, 0.5 - D) (Fig. 12; D = 0.025
# and a = 0.25 by default: the paper gives D, not a), free of force and torque, in simple
# shear of an Oldroyd-B fluid (or a Newtonian one) in the sliding bi-periodic cell
# L = H = 1, shear rate 1, eta_s = eta_p = 0.5. Each disk carries the rigid-ring rows of the
# [one-disk demo](single_particle.md); the centres move by AB2 (42), and a centre that
# crosses the top or the bottom of the cell is relocated with its velocity history (45)
# ([the model](../model.md#rigid-rings-section-22)). The scheme has no collision model: a
# run in which the disks overlap stops.
#
# ## Imports
#
# The options and the run come from `fdsusp.app.cli`; `fdsusp.post.plots` draws the
# orbit, the rheology and the table of differences between meshes.

import sys
from pathlib import Path

from mpi4py import MPI

import fdsusp
from fdsusp.app import cli
from fdsusp.post.plots import mesh_report, plot_orbit, plot_rheology

# ## Parameters
#
# The pair, then the defaults of the run (everything not named keeps fdsusp's default; the
# disks are set from the pair by `disks` below) and the three runs of `--paper`. Each is an
# option (`--distance`, `--x-offset`, `--n`, ...: [the options](#options) below).

# +
# Parameters (L = H = 1, shear rate 1, eta_s = eta_p = 0.5)
RADIUS, DISTANCE, X_OFFSET = 0.12, 0.025, 0.25  # the disks' radius, D and a of Fig. 12
DEFAULTS = fdsusp.Parameters.of(
    n=25,                           # cells per side of the square mesh
    we=0.5,                         # Weissenberg number lam * shear rate
    dt=0.02,                        # macro step: one flow solve per step
    strain=8.0,                     # final strain shear_rate * t
    points=24,                      # collocation points per ring (the paper's at n = 25)
    substeps="auto",                # stress substeps per flow solve, by the Courant number
    eta_x=0.5,                      # both-sides diffusion, eta_s (0: the paper's scheme)
    output="results/two_particles",  # the run folder
)
#: Why the default time step (``--help``).
SCHEME = ("The default dt = 0.02 at n = 25 is twice the paper's 0.01 (2 substeps of 0.01): "
          "the orbit of Fig. 12 within 0.05 % of the cell of dt = 0.0025 to strain 15 "
          "(docs/studies/substeps.md). --paper uses the paper's steps.")
# Fig. 18-19: (n, points, dt), to strain 25
PAPER = [(25, 24, 0.01), (50, 48, 0.005), (100, 96, 0.0025)]
PAPER_STRAIN = 25.0                 # --paper: the final strain unless --strain is given
# -


# ## The pair
#
# The two centres of Fig. 12 from D and a, point-symmetric about the centre of the cell.


def disks(D: float, a: float = X_OFFSET) -> list[list[float]]:
    """The pair of Fig. 12: upper-left and lower-right, point-symmetric about (0.5, 0.5)."""
    return [[0.5 - a, 0.5 + D, RADIUS], [0.5 + a, 0.5 - D, RADIUS]]


# ## The command line
#
# The options every particle demo shares (`cli.parser`), and the pair's own: `--distance`
# and `--x-offset` place the pair again, each refused outside [0, 0.5) (exit code 2).


def arguments(argv=None):
    """(Parameters, options) of the command line; bad options and --config exit with code 2."""
    ap = cli.parser(__doc__, DEFAULTS, scheme=SCHEME)
    ap.add_argument("--distance", type=float, help="distance D of each centre from the "
                    f"horizontal centre line, 0 <= D < 0.5 (default {DISTANCE})")
    ap.add_argument("--x-offset", type=float, dest="x_offset", help="horizontal distance a of "
                    f"each centre from x = 0.5, 0 <= a < 0.5 (default {X_OFFSET})")
    ap.add_argument("--paper", action="store_true", help="the mesh study of Fig. 18-19")
    a = ap.parse_args(argv)
    P = cli.parameters(a, DEFAULTS.replace(disks=disks(DISTANCE)), demo="two_particles.py",
                       distance=None, x_offset=None, paper=None)
    if a.distance is not None or a.x_offset is not None:
        D = DISTANCE if a.distance is None else a.distance
        off = X_OFFSET if a.x_offset is None else a.x_offset
        for name, v in (("distance", D), ("x_offset", off)):
            if not 0 <= v < 0.5:
                if MPI.COMM_WORLD.rank == 0:
                    print(f"two_particles.py: error: {name} = {v} must be in [0, 0.5)",
                          file=sys.stderr)
                raise SystemExit(2)
        P = P.replace(disks=disks(D, off))
    return P, a


# ## The run, or the study
#
# One run writes the run folder ([outputs](../guide/outputs.md)): `timeseries.csv` with
# x_i, y_i, u_i, v_i, omega_i of both disks, `parameters.json`, `fields.xdmf` and
# `rings.xdmf`, then the plots `orbit.png` (the upper-left disk, as Figs. 13, 15 and 19),
# `eta_r.png` and `psi1_r.png` (Fig. 17), and `trA_<strain>.png` pictures at the strains of
# `--snapshots` (as Fig. 14). By strain 8 (the default) the pair has only come close;
# `--strain 25` shows the orbits.
#
# `--paper` runs the mesh study of Figs. 18-19 instead: n = 25, 50, 100 with 24, 48, 96
# points and dt = 0.01, 0.005, 0.0025 to strain 25, into the subfolders `h25`, `h50`,
# `h100`, plots the three together (`orbit.png`, `eta_r.png`, `psi1_r.png`) and prints (and
# writes to `mesh_differences.txt`) eta_r, Psi1r and the upper-left centre and their
# differences between meshes at five strains. What it gave:
# [the paper comparisons](../results.md#two-disks).
#
# ```{figure} /figures/two_particles_orbit.png
# :width: 80%
#
# The orbit of the upper-left disk, the Fig. 19 study (`--paper`)
# ```


def main(argv=None) -> int:
    comm = MPI.COMM_WORLD
    P, a = arguments(argv)
    if not a.paper:
        def plots(out):
            plot_orbit({"": out}, 0, out / "orbit.png")
            plot_rheology({"": out}, out, P.fluid.newtonian)
            print(f"plots in {out}")

        code, _ = cli.run("two_particles.py", P, a, comm, plots=plots)
        return code
    study = [P.replace(n=n, points=points, dt=dt, strain=a.strain or PAPER_STRAIN,
                     output=str(Path(P.output.folder) / f"h{n}")) for n, points, dt in PAPER]
    code, runs = cli.mesh_study("two_particles.py", study, a, comm)
    if code == 2:
        return code
    if comm.rank == 0:
        out = Path(P.output.folder)
        plot_orbit(runs, 0, out / "orbit.png")
        plot_rheology(runs, out, P.fluid.newtonian)
        mesh_report(runs, ["eta_r", "psi1_r", "x_0", "y_0"], study[0].shear.strain, out)
        print(f"plots and mesh_differences.txt in {out}")
    return code


# `cli.guard` runs `main` with fdsusp's console policy and, under MPI, ends every rank when
# one fails instead of leaving the others waiting; the exit code is main's
# ([exit codes](../guide/long_runs.md#exit-codes)).

if __name__ == "__main__":
    sys.exit(cli.guard(main))
