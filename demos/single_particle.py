"""One freely suspended disk in simple shear of an Oldroyd-B fluid (paper, section 4.1).

A rigid ring of radius r, centre (0.5, 0.5) by default, torque- and force-free, in the sliding
bi-periodic cell L = H = 1 with shear rate 1 and eta_s = eta_p = 0.5. The flow is (28)-(35):
Q2/DPC1/Q1 flow with DEVSS, DQ1 stress by DG/AB2, the sliding constraints and the rigid-ring
collocation rows (41) as multiplier rows. The centred disk does not translate; it spins at a
fluctuating omega(t), and every response has period 1 in shear_rate t once the stress has
developed (Newtonian: from the start).

Output (``--output``, default results/single_particle): timeseries.csv (with x_0, y_0, u_0,
v_0, omega_0), parameters.json, fields.xdmf (u, p, tau_p, trA and the disks as cells) and
rings.xdmf (the collocation points and rings), and the PNG plots omega.png
(omega / (-shear rate)), eta_r.png and psi1_r.png against shear_rate t (the panels of Fig. 4-6).

``--paper`` runs the convergence study of Fig. 4: n = 25, 50, 100 with 32, 64, 128 points and
dt = 0.01, 0.005, 0.0025 (r = 0.2, We = 0.5), into subfolders h25, h50, h100, plots the three
together and prints (and writes to mesh_differences.txt) the values and their differences
between meshes at five strains.

Run:  python3 demos/single_particle.py [--radius 0.2] [--center 0.5 0.5] [--we 0.5] [--newtonian]
      python3 demos/single_particle.py --paper [--strain 5]
      mpirun -n 2 python3 demos/single_particle.py
"""

import sys
from pathlib import Path

from mpi4py import MPI

import fdsusp
from fdsusp.app import cli
from fdsusp.post.plots import mesh_report, plot_rheology

# Defaults: n = 25, r = 0.2, We = 0.5, strain 2 (L = H = 1, shear rate 1, eta_s = eta_p = 0.5)
RADIUS, CENTER = 0.2, (0.5, 0.5)
DEFAULTS = fdsusp.Parameters.of(n=25, we=0.5, dt=0.02, strain=2.0, disks=[[*CENTER, RADIUS]],
                                substeps="auto", eta_x=0.5, output="results/single_particle")
#: Why the default time step (``--help``).
SCHEME = ("The default dt = 0.02 at n = 25 is twice the paper's 0.01 (2 substeps of 0.01): "
          "period means of omega, eta_r and Psi1r within 0.04 % of dt = 0.0025 at We = 0.5 "
          "and 2.5, r = 0.2; the r = 0.4, We = 2.5 disk that blows up with the paper's "
          "scheme at dt 0.01 runs (measured with 4 substeps; docs/studies/substeps.md). "
          "--paper uses the paper's steps.")
# Fig. 4: (n, points, dt)
PAPER = [(25, 32, 0.01), (50, 64, 0.005), (100, 128, 0.0025)]
PAPER_STRAIN = 5.0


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


if __name__ == "__main__":
    sys.exit(cli.guard(main))
