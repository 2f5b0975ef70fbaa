# # Six disks (section 4.3)
#
"""Six disks at area fraction 0.296 (paper, section 4.3)."""

# Section 4.3 of the paper shears six freely suspended disks at the area fraction
# phi = 0.296, of equal or of unequal radii (Fig. 20), and follows tr A of the conformation
# (Figs. 21, 22) and the bulk stress (Fig. 23) to strain 10, where "too much fluctuations"
# stop it. This demo runs either configuration and plots eta_r and Psi1r against the strain.
#
# Run it with
#
# ```sh
# python3 demos/six_particles.py [--radii unequal] [--we 1] [--snapshots 6]
# mpirun -n 2 python3 demos/six_particles.py --n 50 --dt 0.005 --strain 10
# ```
#
# ## The problem
#
# Six rigid, force- and torque-free disks in simple shear of an Oldroyd-B fluid in the
# sliding bi-periodic cell L = H = 1, shear rate 1, eta_s = eta_p = 0.5, each with the
# rigid-ring rows of the [one-disk demo](single_particle.md) and moving as in the
# [two-disk demo](two_particles.md). The paper's own configurations are not tabulated in it;
# the two below were made by
#
# ```text
# fdsusp.model.configurations.random_disks(6, 0.296, ratios, min_gap=0.03, seed=2004)
# ```
#
# and are written out, so runs are reproducible; `--seed S` makes a new one the same way
# (printed, and recorded in `parameters.json`). The paper's runs use n = 50
# (`--n 50 --dt 0.005`) and We = 0.5 and 1.
#
# ## Imports
#
# The options and the run come from `fdsusp.app.cli`, a new configuration from
# `random_disks`, the plots from `fdsusp.post.plots`.

import sys

from mpi4py import MPI

import fdsusp
from fdsusp.app import cli
from fdsusp.model.configurations import random_disks
from fdsusp.post.plots import plot_rheology

# ## Parameters
#
# The area fraction and the two configurations as [x, y, r] (`--radii equal`: r = 0.1253;
# `--radii unequal`: radii in the ratios 1.3 : 1.15 : 1 : 1 : 0.85 : 0.7), then the defaults of
# the run (everything not named keeps fdsusp's default; the disks and the output folder
# follow `--radii`). Each is an option ([the options](#options) below).

# +
# Parameters (L = H = 1, shear rate 1, eta_s = eta_p = 0.5)
PHI, MIN_GAP, RATIOS = 0.296, 0.03, [1.3, 1.15, 1.0, 1.0, 0.85, 0.7]  # of --seed: phi, gap, radii
CONFIGURATIONS = {                  # --radii: the disks [x, y, r] of seed 2004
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
DEFAULTS = fdsusp.Parameters.of(
    n=25,                           # cells per side of the square mesh
    we=0.5,                         # Weissenberg number lam * shear rate
    dt=0.02,                        # macro step: one flow solve per step
    strain=2.0,                     # final strain shear_rate * t
    substeps="auto",                # stress substeps per flow solve, by the Courant number
    eta_x=0.5,                      # both-sides diffusion, eta_s (0: the paper's scheme)
)
#: Why the default time step (``--help``).
SCHEME = ("The default dt = 0.02 at n = 25 is twice the paper's 0.01 (2 substeps of 0.01), "
          "the step measured within 0.05 % with one and two disks (docs/studies/substeps.md).")
# -


# ## The command line
#
# The options every particle demo shares (`cli.parser`), and the configuration's own:
# `--radii` picks one of the two above, `--seed` makes a new one of the same kind (refused,
# exit code 2, when negative or when `random_disks` cannot place the disks). Given
# with `--config`, they replace the recorded disks. The output folder is
# `results/six_particles_<radii>` unless `--output` is given.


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


# ## The run
#
# Rank 0 prints the configuration, then `cli.run` writes the run folder
# ([outputs](../guide/outputs.md)): the time series of every disk, `parameters.json`,
# `fields.xdmf`, `rings.xdmf`, the plots `eta_r.png` and `psi1_r.png` against the strain
# (Fig. 23) and `trA_<strain>.png` pictures at the strains of `--snapshots` (as Figs. 21,
# 22). The paper's settings and what they gave: [the paper comparisons](../results.md#six-disks);
# why two disks come to overlap without a repulsion, and the unequal disks in the balanced
# frame: [six and many disks](../studies/many_disks.md).
#
# ```{figure} /figures/six_equal_we0.5_trA_6.png
# :width: 80%
#
# tr A at strain 6, six equal disks, We = 0.5, n = 50
# ```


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


# `cli.guard` runs `main` with fdsusp's console policy and, under MPI, ends every rank when
# one fails instead of leaving the others waiting; the exit code is main's
# ([exit codes](../guide/long_runs.md#exit-codes)).

if __name__ == "__main__":
    sys.exit(cli.guard(main))
