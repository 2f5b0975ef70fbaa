# # Start-up of simple shear, no particles
#
"""Start-up of simple shear of an Oldroyd-B fluid in the sliding bi-periodic cell."""

# The paper's frame (section 2) without particles: the sliding bi-periodic (Lees-Edwards)
# cell, started from rest in steady shear. The flow stays simple shear, so the computed bulk
# stress has an exact answer to meet: the start-up response of the Oldroyd-B fluid, which the
# demo prints beside it. It is the check of the frame, the forms and the time stepping before
# any particle enters, and what `make demo` runs (its output at the defaults is the README's
# quick start).
#
# Run it with
#
# ```sh
# python3 demos/startup_shear.py [--n 16] [--we 0.5] [--dt 0.025] [--strain 3]
# mpirun -n 2 python3 demos/startup_shear.py
# python3 demos/startup_shear.py --config results/startup_shear/parameters.json   # repeat
# ```
#
# ## The problem
#
# In Omega = [0, L] x [0, H], with no particles ([the model](../model.md)):
#
# ```text
# div sigma = 0,  div u = 0,  sigma = -p I + 2 eta_s D + tau_p,
# lam tau_p^nabla + tau_p - 2 eta_p D = 0,  tau_p(t = 0) = 0,
# ```
#
# with the Lees-Edwards conditions
#
# ```text
# u(x, H) = u((x - Delta)*, 0) + (shear_rate H, 0),  Delta = shear_rate H t,  a* = a mod L,
# ```
#
# periodic in x, and u(0, H/2) = 0. The weak form is (28)-(35) of
# Hwang, Hulsen & Meijer (2004): Q2 velocity, DPC1 pressure, Q1 DEVSS variable and DQ1
# stress by DG/AB2, the sliding constraints as multiplier rows. With eta0 = eta_s + eta_p the
# exact start-up is
#
# ```text
# eta_r(t) = 1 - (eta_p/eta0) exp(-t/lam),   Psi1r(t) = 1 - (1 + t/lam) exp(-t/lam).
# ```
#
# It holds for `--law oldroyd_b` under steady shear only; the other laws have their own
# homogeneous reference ([constitutive laws](../guide/laws.md)).
#
# ## Imports
#
# The demo is a thin layer over fdsusp: `fdsusp.app.cli` holds the options every demo
# shares, the run and its exit codes; `formfiles` tells which law file a name stands for.

import math
import sys

from mpi4py import MPI

import fdsusp
from fdsusp.app import cli
from fdsusp.laws import formfiles

# ## Parameters
#
# The defaults of the run; everything not named keeps fdsusp's default (the groups of
# `fdsusp.parameters.groups`). Each is also an option (`--n`, `--we`, ...: [the
# options](#options) below).

# +
# Defaults (L = H = 1, shear rate 1, eta_s = eta_p = 0.5)
DEFAULTS = fdsusp.Parameters.of(
    n=16,                           # cells per side of the square mesh
    we=0.5,                         # Weissenberg number lam * shear rate
    dt=0.025,                       # macro step: one flow solve per step
    strain=3.0,                     # final strain shear_rate * t
    substeps="auto",                # stress substeps per flow solve, by the Courant number
    eta_x=0.5,                      # both-sides diffusion, eta_s (0: the paper's scheme)
    output="results/startup_shear",  # the run folder
)
#: Why the default time step (``--help``).
SCHEME = ("The default dt = 0.025 takes 2 substeps of 0.0125 (the old step, Courant number "
          "0.1): homogeneous start-up is then exactly the AB2 recurrence of the substep, at "
          "half the flow solves.")
# -


# ## The command line
#
# The options every demo shares (`cli.parser`), with the defaults above shown in `--help`;
# a bad option, or a `--config` that does not fit, exits with code 2 before anything runs.


def arguments(argv=None):
    """(Parameters, options) of the command line; bad options and --config exit with code 2."""
    a = cli.parser(__doc__, DEFAULTS, particles=False, scheme=SCHEME).parse_args(argv)
    return cli.parameters(a, DEFAULTS, demo="startup_shear.py"), a


# ## The exact answer
#
# The analytic start-up above is exact only for the Oldroyd-B law file itself and a
# polymer; time-dependent protocols normalise eta_r and Psi1r with a nominal rate, which the
# demo says beside the values.


def exact(F) -> bool:
    """Whether the analytic start-up below is exact for the fluid F: Oldroyd-B's file itself
    (by name or path) with a polymer."""
    return not F.newtonian and F.eta_p > 0 and \
        formfiles.path(F.law) == formfiles.path("oldroyd_b")


def normalised(P) -> str:
    """What eta_r and Psi1r of a time-dependent shear are normalised with, in words."""
    S = P.shear
    if S.protocol == "table":
        return (f" (normalised with the nominal shear_rate {S.rate:g}, not with the rates of "
                "the table)")
    return f" (normalised with the rate amplitude {S.rate:g})" if S.protocol != "steady" else ""


# ## The run
#
# `cli.run` checks the parameters, runs the simulation with its observers and writes the run
# folder: `timeseries.csv` (a row per step: the bulk stress from the multipliers, eta_r,
# Psi1r), `parameters.json` (to repeat the run with `--config`) and `fields.xdmf`, which
# ParaView opens with its "Xdmf3 Reader T" (u, p, tau_p and tr A over time;
# [outputs](../guide/outputs.md)). Rank 0 then prints the final values and, where it is
# exact, the analytic start-up.


def main(argv=None) -> int:
    comm = MPI.COMM_WORLD
    P, a = arguments(argv)
    code, row = cli.run("startup_shear.py", P, a, comm)
    F, N = P.fluid, P.numerics
    if code != 0 or comm.rank != 0:
        return code
    print(f"strain {row['strain']:.4g} (t = {row['time']:.4g}, We = {F.we:g}, n = {N.n}, "
          f"dt = {N.dt:g}): eta_r = {row['eta_r']:.8f}, Psi1_r = {row['psi1_r']:.8f}"
          + normalised(P))
    if P.shear.protocol == "steady" and exact(F):
        # the exact start-up of Oldroyd-B (the other laws: fdsusp.app.verify.homogeneous_ode)
        t, lam = row["time"], P.lam
        eta = 1 - F.eta_p / F.eta0 * math.exp(-t / lam)
        psi = 1 - (1 + t / lam) * math.exp(-t / lam)
        print(f"  Oldroyd-B analytic: eta_r = {eta:.8f}, Psi1_r = {psi:.8f}")
    print(f"output in {P.output.folder}")
    return code


# `cli.guard` runs `main` with fdsusp's console policy and, under MPI, ends every rank when
# one fails instead of leaving the others waiting; the exit code is main's
# ([exit codes](../guide/long_runs.md#exit-codes)).

if __name__ == "__main__":
    sys.exit(cli.guard(main))
