"""One freely suspended ellipse in simple shear: Jeffery's orbit, and what the polymer does to it.

A rigid ellipse of semi-axes a >= b (``--axes A B``, default 0.2 0.1), its axis a at
``--angle`` (radians, counter-clockwise from the flow direction x; default 0), centre
``--center X Y`` (0.5 0.5), torque- and force-free in the sliding bi-periodic cell L = H = 1 at
shear rate 1, eta_s = eta_p = 0.5, Oldroyd-B at ``--we`` (0.5) or ``--newtonian``. In a
dilute Newtonian fluid the ellipse tumbles on Jeffery's orbit, in 2-D

    d phi/dt = -rate (a^2 sin^2 phi + b^2 cos^2 phi) / (a^2 + b^2),
    period T_J = 2 pi (a/b + b/a) / rate     (phi turns by 2 pi; by pi in T_J/2),

tan phi = (b/a) tan(psi0 - rate a b t / (a^2 + b^2)) (:func:`fdsusp.post.orbits.jeffery`).

Output (``--output``, default results/ellipse): timeseries.csv (x_0, y_0, u_0, v_0, omega_0
and angle_0, the orientation phi), parameters.json, fields.xdmf, rings.xdmf, the plots
angle.png (phi against the strain, with Jeffery's phi beside it), omega.png, eta_r.png and
psi1_r.png, and with ``--snapshots`` / ``--movie`` pictures and movie.mp4 of tr A with the
ellipse. It prints the orbit period from the angle (:func:`fdsusp.post.orbits.period`)
against T_J.

Run:  python3 demos/ellipse.py [--axes 0.2 0.1] [--angle 0] [--we 0.5] [--newtonian]
      python3 demos/ellipse.py --newtonian --axes 0.1 0.05 --n 40 --strain 16
      mpirun -n 2 python3 demos/ellipse.py --movie
"""

import sys
from pathlib import Path

from mpi4py import MPI

import numpy as np

import fdsusp
from fdsusp.app import cli
from fdsusp.post.orbits import jeffery, jeffery_period, period
from fdsusp.post.plots import plot_rheology, read_series

AXES, ANGLE, CENTER = (0.2, 0.1), 0.0, (0.5, 0.5)
#: Why the default time step (``--help``).
SCHEME = ("The default dt = 0.02 at n = 25 is twice the old 0.01 (2 substeps of 0.01): at "
          "strain 8 the angle within 3e-4 rad, omega, eta_r and Psi1r within 0.04 % of "
          "dt = 0.005 with the paper's scheme (docs/studies/substeps.md).")
DEFAULTS = fdsusp.Parameters.of(n=25, we=0.5, dt=0.02, strain=16.0, output="results/ellipse",
                                substeps="auto", eta_x=0.5,
                         bodies=[{"shape": "ellipse", "center": list(CENTER),
                                  "axes": list(AXES), "angle": ANGLE}])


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


if __name__ == "__main__":
    sys.exit(cli.guard(main))
