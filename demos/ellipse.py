# # One ellipse: Jeffery's orbit in the polymer
#
"""One freely suspended ellipse in simple shear: Jeffery's orbit, and what the polymer does to it.

Beyond the paper, which has disks only.
"""

# A rigid ellipse tumbles in shear, and in a dilute Newtonian fluid it follows Jeffery's
# orbit. This demo runs one ellipse, plots its angle beside Jeffery's and prints the period
# of its orbit against Jeffery's T_J; the polymer (Oldroyd-B at `--we`, or `--newtonian`)
# changes both.
#
# Run it with
#
# ```sh
# python3 demos/ellipse.py [--axes 0.2 0.1] [--angle 0] [--we 0.5] [--newtonian]
# python3 demos/ellipse.py --newtonian --axes 0.1 0.05 --n 40 --strain 16
# mpirun -n 2 python3 demos/ellipse.py --movie
# ```
#
# ## The problem
#
# A rigid ellipse of semi-axes a >= b (`--axes A B`), its axis a at `--angle` (radians,
# counter-clockwise from the flow direction x), centre `--center X Y`, torque- and
# force-free in the sliding bi-periodic cell L = H = 1 at shear rate 1, eta_s = eta_p = 0.5.
# It carries the rigid rows of the [one-disk demo](single_particle.md) at points equally
# spaced along its boundary, and its angle phi follows its spin by the AB2 step of the
# centres ([the model](../model.md#rigid-rings-section-22)). In a dilute Newtonian fluid
# Jeffery's orbit is, in 2-D,
#
# ```text
# d phi/dt = -rate (a^2 sin^2 phi + b^2 cos^2 phi) / (a^2 + b^2),
# period T_J = 2 pi (a/b + b/a) / rate     (phi turns by 2 pi; by pi in T_J/2),
# ```
#
# tan phi = (b/a) tan(psi0 - rate a b t / (a^2 + b^2)) (`fdsusp.post.orbits.jeffery`).
#
# ## Imports
#
# The options and the run come from `fdsusp.app.cli`; `fdsusp.post.orbits` has Jeffery's
# orbit and the period of a computed angle, `fdsusp.post.plots` the rheology plots.

import sys
from pathlib import Path

from mpi4py import MPI

import numpy as np

import fdsusp
from fdsusp.app import cli
from fdsusp.post.orbits import jeffery, jeffery_period, period
from fdsusp.post.plots import plot_rheology, read_series

# ## Parameters
#
# The ellipse, then the defaults of the run (everything not named keeps fdsusp's default).
# Each is an option (`--axes`, `--angle`, `--center`, `--n`, ...: [the options](#options)
# below).

# +
AXES, ANGLE, CENTER = (0.2, 0.1), 0.0, (0.5, 0.5)  # semi-axes a, b; angle of a; centre
#: Why the default time step (``--help``).
SCHEME = ("The default dt = 0.02 at n = 25 is twice the old 0.01 (2 substeps of 0.01): at "
          "strain 8 the angle within 3e-4 rad, omega, eta_r and Psi1r within 0.04 % of "
          "dt = 0.005 with the paper's scheme (docs/studies/substeps.md).")
DEFAULTS = fdsusp.Parameters.of(
    n=25,                           # cells per side of the square mesh
    we=0.5,                         # Weissenberg number lam * shear rate
    dt=0.02,                        # macro step: one flow solve per step
    strain=16.0,                    # final strain shear_rate * t
    output="results/ellipse",       # the run folder
    substeps="auto",                # stress substeps per flow solve, by the Courant number
    eta_x=0.5,                      # both-sides diffusion, eta_s (0: the paper's scheme)
    bodies=[{"shape": "ellipse", "center": list(CENTER),   # the one body, an ellipse
             "axes": list(AXES), "angle": ANGLE}],
)
# -


# ## The command line
#
# The options every particle demo shares (`cli.parser`), and the ellipse's own: `--axes`,
# `--angle` and `--center` replace those of the one body of the defaults (or of a
# `--config`); a bad value is refused by the check of the bodies (exit code 2).


def arguments(argv=None):
    """(Parameters, options) of the command line; bad options and --config exit with code 2."""
    ap = cli.parser(__doc__, DEFAULTS, scheme=SCHEME)
    ap.add_argument("--axes", type=float, nargs=2, metavar=("A", "B"),
                    help=f"semi-axes 0 < b <= a < 1/2 (default {AXES[0]} {AXES[1]})")
    ap.add_argument("--angle", type=float,
                    help=f"initial angle of the axis a, radians from x (default {ANGLE})")
    ap.add_argument("--center", type=float, nargs=2, metavar=("X", "Y"),
                    help=f"centre in [0, 1) x [0, 1) (default {CENTER[0]} {CENTER[1]})")
    a = ap.parse_args(argv)
    P = cli.parameters(a, DEFAULTS, demo="ellipse.py", axes=None, angle=None, center=None)
    if a.axes is not None or a.angle is not None or a.center is not None:
        body = dict(P.particles.bodies[0]) if len(P.particles.bodies) == 1 else \
            dict(DEFAULTS.particles.bodies[0])
        for key, v in (("axes", a.axes), ("angle", a.angle), ("center", a.center)):
            if v is not None:
                body[key] = v
        P = P.replace(bodies=[body])
    return P, a


# ## The angle against Jeffery's
#
# The computed angle and Jeffery's orbit from the same start, against the strain.


def plot_angle(folder: Path, a: float, b: float, rate: float) -> None:
    """angle.png: phi against the strain, with Jeffery's orbit from the same start."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = read_series(folder)
    fig, ax = plt.subplots(figsize=(5, 3.6), dpi=120)
    ax.plot(s["strain"], s["angle_0"], label="computed")
    ax.plot(s["strain"], jeffery(s["time"], a, b, s["angle_0"][0], rate), "--",
            label="Jeffery")
    ax.set_xlabel(r"$\dot\gamma t$")
    ax.set_ylabel(r"$\phi$ (rad)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(folder / "angle.png")
    plt.close(fig)


# ## The run
#
# `cli.run` writes the run folder ([outputs](../guide/outputs.md)): `timeseries.csv` (x_0,
# y_0, u_0, v_0, omega_0 and angle_0, the orientation phi), `parameters.json`,
# `fields.xdmf` and `rings.xdmf`; with `--snapshots` or `--movie`, pictures and `movie.mp4`
# of tr A with each body's own outline. Then rank 0 draws `angle.png` (phi against the
# strain, with Jeffery's phi beside it), `omega.png`, `eta_r.png` and `psi1_r.png`, and
# prints the orbit period from the angle (`fdsusp.post.orbits.period`) against T_J. The
# orbit in the polymer, its convergence and where it stops tumbling:
# [ellipse orbits](../studies/ellipse.md).
#
# ```{figure} /figures/ellipse_angles_n25.png
# :width: 80%
#
# The angle against the strain (from `ellipse_orbits.py` at n = 25)
# ```


def main(argv=None) -> int:
    comm = MPI.COMM_WORLD
    P, a = arguments(argv)
    code, row = cli.run("ellipse.py", P, a, comm)
    body = P.particles.bodies[0]
    ea, eb = body["axes"]
    if cli.wrote(P) and comm.rank == 0:
        out = Path(P.output.folder)
        plot_rheology({"": out}, out, P.fluid.newtonian, P.shear.rate)
        plot_angle(out, ea, eb, P.shear.rate)
        if row is not None:
            s = read_series(out)
            T, TJ = period(s["strain"], s["angle_0"]), jeffery_period(ea, eb)
            print(f"strain {row['strain']:.4g}: angle = {row['angle_0']:.6f}, "
                  f"omega/(-rate) = {-row['omega_0'] / P.shear.rate:.6f}, "
                  f"eta_r = {row['eta_r']:.6f}, Psi1_r = {row['psi1_r']:.6f}")
            print(f"orbit period (strain) T = {T:.5g}, Jeffery's T_J = {TJ:.5g}, "
                  f"T/T_J = {T / TJ:.5g}" if np.isfinite(T) else
                  f"no half turn yet (Jeffery's T_J = {TJ:.5g}): run to a larger --strain")
            print(f"output and plots in {P.output.folder}")
    return code


# `cli.guard` runs `main` with fdsusp's console policy and, under MPI, ends every rank when
# one fails instead of leaving the others waiting; the exit code is main's
# ([exit codes](../guide/long_runs.md#exit-codes)).

if __name__ == "__main__":
    sys.exit(cli.guard(main))
