"""Two disks placed point-symmetrically about the cell centre (paper, section 4.2).

Two disks of radius 0.12 at (0.5 - a, 0.5 + D) and (0.5 + a, 0.5 - D) (Fig. 12; D = 0.025
and a = 0.25 by default: the paper gives D, not a) in simple shear of an Oldroyd-B fluid (or
a Newtonian one) in the sliding bi-periodic cell L = H = 1, shear rate 1, eta_s = eta_p = 0.5.
The upper-left disk drifts right, the lower-right one left; they meet, and in the Oldroyd-B
fluid keep orbiting each other (kissing-tumbling-tumbling), while in a Newtonian fluid they
separate again. The motion stays point-symmetric about (0.5, 0.5).

Output (``--output``, default results/two_particles): the usual files (timeseries.csv with
x_i, y_i, u_i, v_i, omega_i of both disks, parameters.json, fields.xdmf, rings.xdmf) and the
PNG plots orbit.png (the upper-left disk, Fig. 13, 15, 19), eta_r.png and psi1_r.png (Fig. 17),
and trA_<strain>.png pictures at the strains of ``--snapshots`` (as Fig. 14).

``--paper`` runs the mesh study of Fig. 18-19: n = 25, 50, 100 with 24, 48, 96 points and
dt = 0.01, 0.005, 0.0025 to strain 25, into subfolders h25, h50, h100, and plots the three
together (orbit.png, eta_r.png, psi1_r.png); it prints (and writes to mesh_differences.txt)
eta_r, Psi1r and the upper-left centre and their differences between meshes at five strains.

Run:  python3 demos/two_particles.py [--distance 0.025] [--we 0.5] [--newtonian]
      python3 demos/two_particles.py --snapshots 5.75 8.125 --strain 10
      python3 demos/two_particles.py --shear reversal     (forward, then back)
      mpirun -n 2 python3 demos/two_particles.py --paper
"""

import sys
from pathlib import Path

from mpi4py import MPI

import fdsusp
from fdsusp.app import cli
from fdsusp.post.plots import mesh_report, plot_orbit, plot_rheology

# Parameters (L = H = 1, shear rate 1, eta_s = eta_p = 0.5)
RADIUS, DISTANCE, X_OFFSET = 0.12, 0.025, 0.25
DEFAULTS = fdsusp.Parameters.of(n=25, we=0.5, dt=0.02, strain=8.0, points=24, substeps="auto",
                                eta_x=0.5,
                      output="results/two_particles")
#: Why the default time step (``--help``).
SCHEME = ("The default dt = 0.02 at n = 25 is twice the paper's 0.01 (2 substeps of 0.01): "
          "the orbit of Fig. 12 within 0.05 % of the cell of dt = 0.0025 to strain 15 "
          "(docs/studies/substeps.md). --paper uses the paper's steps.")
# Fig. 18-19: (n, points, dt), to strain 25
PAPER = [(25, 24, 0.01), (50, 48, 0.005), (100, 96, 0.0025)]
PAPER_STRAIN = 25.0


def disks(D: float, a: float = X_OFFSET) -> list[list[float]]:
    """The pair of Fig. 12: upper-left and lower-right, point-symmetric about (0.5, 0.5)."""
    return [[0.5 - a, 0.5 + D, RADIUS], [0.5 + a, 0.5 - D, RADIUS]]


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


if __name__ == "__main__":
    sys.exit(cli.guard(main))
