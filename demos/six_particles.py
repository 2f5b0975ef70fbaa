"""Six disks at area fraction 0.296 (paper, section 4.3).

Six freely suspended disks in simple shear of an Oldroyd-B fluid in the sliding bi-periodic
cell L = H = 1, shear rate 1, eta_s = eta_p = 0.5, in one of two configurations of the same
area fraction phi = 0.296 (as Fig. 20): ``--radii equal`` (r = 0.1253) or ``--radii unequal``
(radii in the ratios 1.3 : 1.15 : 1 : 1 : 0.85 : 0.7). Both are written out below, so runs are
reproducible; they were made by

    fdsusp.model.configurations.random_disks(6, 0.296, ratios, min_gap=0.03, seed=2004)

and ``--seed S`` makes a new one the same way (printed, and recorded in parameters.json).
The paper's own configurations are not tabulated in it.

Output (``--output``, default results/six_particles_<radii>): the usual files, eta_r.png and
psi1_r.png against the strain (Fig. 23) and trA_<strain>.png pictures at ``--snapshots``
(as Fig. 21, 22). The paper's runs use n = 50 (``--n 50 --dt 0.005``) and We = 0.5 and 1.

Run:  python3 demos/six_particles.py [--radii unequal] [--we 1] [--snapshots 6]
      mpirun -n 2 python3 demos/six_particles.py --n 50 --dt 0.005 --strain 10
"""

import sys

from mpi4py import MPI

import fdsusp
from fdsusp.app import cli
from fdsusp.model.configurations import random_disks
from fdsusp.post.plots import plot_rheology

# Parameters (L = H = 1, shear rate 1, eta_s = eta_p = 0.5)
PHI, MIN_GAP, RATIOS = 0.296, 0.03, [1.3, 1.15, 1.0, 1.0, 0.85, 0.7]
CONFIGURATIONS = {
    "equal": [
        [0.64020301650983, 0.2909062789972692, 0.12531275959933347],
        [0.9162728739344316, 0.6627875405741911, 0.12531275959933347],
        [0.18573211345174745, 0.45684378199051934, 0.12531275959933347],
        [0.6193520785468459, 0.704843647477887, 0.12531275959933347],
        [0.37723155257979457, 0.16712451509988968, 0.12531275959933347],
        [0.2956905358346986, 0.8731966679229647, 0.12531275959933347],
    ],
    "unequal": [
        [0.64020301650983, 0.2909062789972692, 0.1599353973315825],
        [0.9162728739344316, 0.6627875405741911, 0.14148131302409217],
        [0.18573211345174745, 0.45684378199051934, 0.1230272287166019],
        [0.6193520785468459, 0.704843647477887, 0.1230272287166019],
        [0.2956905358346986, 0.8731966679229647, 0.10457314440911161],
        [0.5557135410100141, 0.941327519200639, 0.08611906010162133],
    ],
}
DEFAULTS = fdsusp.Parameters.of(n=25, we=0.5, dt=0.02, strain=2.0, substeps="auto", eta_x=0.5)
#: Why the default time step (``--help``).
SCHEME = ("The default dt = 0.02 at n = 25 is twice the paper's 0.01 (2 substeps of 0.01), "
          "the step measured within 0.05 % with one and two disks (docs/studies/substeps.md).")


def arguments(argv=None):
    """(Parameters, options) of the command line; bad options and --config exit with code 2.

    ``--radii`` or ``--seed`` given with ``--config`` replace the recorded disks.
    """
    ap = cli.parser(__doc__, DEFAULTS.replace(output="results/six_particles_<radii>"),
                    scheme=SCHEME)
    ap.add_argument("--radii", choices=list(CONFIGURATIONS),
                    help="the configuration: equal or unequal radii (default equal)")
    ap.add_argument("--seed", type=int, help="a new configuration from this seed (>= 0) "
                    "instead")
    a = ap.parse_args(argv)
    chosen = a.radii is not None or a.seed is not None
    radii = a.radii or "equal"
    disks = CONFIGURATIONS[radii]
    if a.seed is not None:
        if a.seed < 0:
            ap.error(f"argument --seed: {a.seed}: a seed must be an integer >= 0")
        try:
            disks = random_disks(6, PHI, None if radii == "equal" else RATIOS, MIN_GAP, a.seed)
        except ValueError as err:
            ap.error(f"argument --seed: {err}")
    base = DEFAULTS.replace(disks=disks, output=f"results/six_particles_{radii}")
    P = cli.parameters(a, base, demo="six_particles.py", radii=None, seed=None,
                       disks=disks if chosen else None)
    a.radii = radii
    return P, a


def main(argv=None) -> int:
    comm = MPI.COMM_WORLD
    P, a = arguments(argv)
    if comm.rank == 0:
        print(f"configuration {a.radii}" + (f", seed {a.seed}" if a.seed is not None else "")
              + ": [x, y, r] =\n  " + "\n  ".join(f"[{x:.6f}, {y:.6f}, {r:.6f}]"
                                                  for x, y, r in P.particles.disks), flush=True)
    def plots(out):
        plot_rheology({"": out}, out, P.fluid.newtonian)
        print(f"plots in {out}")

    code, _ = cli.run("six_particles.py", P, a, comm, plots=plots)
    return code


if __name__ == "__main__":
    sys.exit(cli.guard(main))
