"""Start-up of simple shear of an Oldroyd-B fluid in the sliding bi-periodic cell.

Strong form (MODEL.md): in Omega = [0, L] x [0, H], with no particles,

    div sigma = 0,  div u = 0,  sigma = -p I + 2 eta_s D + tau_p,
    lam tau_p^nabla + tau_p - 2 eta_p D = 0,  tau_p(t = 0) = 0,

with the Lees-Edwards conditions u(x, H) = u((x - Delta)*, 0) + (shear_rate H, 0),
Delta = shear_rate H t, periodic in x, and u(0, H/2) = 0. The weak form is (28)-(35) of Hwang,
Hulsen & Meijer (2004): Q2 velocity, DPC1 pressure, Q1 DEVSS variable and DQ1 stress by DG/AB2,
the sliding constraints as multiplier rows.

The flow stays simple shear, so the bulk stress from the multipliers follows the exact
start-up response

    eta_r(t) = 1 - (eta_p/eta0) exp(-t/lam),   Psi1r(t) = 1 - (1 + t/lam) exp(-t/lam),

which the demo prints beside the computed values at the end.

Output (``--output``, default results/startup_shear): timeseries.csv, parameters.json and
fields.xdmf, which ParaView opens with its "Xdmf3 Reader T" (u, p, tau_p, trA over time).

Run:  python3 demos/startup_shear.py [--n 16] [--we 0.5] [--dt 0.0125] [--strain 3]
      mpirun -n 2 python3 demos/startup_shear.py
      python3 demos/startup_shear.py --config results/startup_shear/parameters.json  (repeat)
"""

import argparse
import math
import sys
from dataclasses import replace

from mpi4py import MPI

from fdsusp.parameters import Parameters
from fdsusp.simulation import Simulation

# Defaults (L = H = 1, shear rate 1, eta_s = eta_p = 0.5)
DEFAULTS = Parameters(n=16, we=0.5, dt=0.0125, strain=3.0, output="results/startup_shear")


def arguments(argv=None) -> tuple[Parameters, bool]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", help="repeat a run from its parameters.json (other options "
                    "given override it)")
    ap.add_argument("--n", type=int, help=f"cells per side, >= 2 (default {DEFAULTS.n})")
    ap.add_argument("--we", type=float, help=f"Weissenberg number lam * shear rate, > 0 "
                    f"(default {DEFAULTS.we})")
    ap.add_argument("--dt", type=float, help=f"time step (default {DEFAULTS.dt})")
    ap.add_argument("--strain", type=float, help=f"final strain shear_rate * t "
                    f"(default {DEFAULTS.strain})")
    ap.add_argument("--eta-s", type=float, dest="eta_s", help="solvent viscosity (0.5)")
    ap.add_argument("--eta-p", type=float, dest="eta_p", help="polymer viscosity (0.5)")
    ap.add_argument("--law", help="constitutive form module: name in forms/ or path to a copy "
                    "(oldroyd_b)")
    ap.add_argument("--write-every", type=int, dest="write_every",
                    help="write fields every this many steps (10)")
    ap.add_argument("--allow-large-dt", action="store_true", default=None,
                    dest="allow_large_dt", help="skip the explicit-stability checks on dt")
    ap.add_argument("--output", help=f"output folder (default {DEFAULTS.output})")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    a = ap.parse_args(argv)
    base = Parameters.from_file(a.config) if a.config else DEFAULTS
    given = {k: v for k, v in vars(a).items()
             if v is not None and k not in ("config", "no_progress")}
    return replace(base, **given), not a.no_progress


def main(argv=None) -> int:
    comm = MPI.COMM_WORLD
    P, progress = arguments(argv)
    try:
        sim = Simulation(P, comm)
    except ValueError as err:
        if comm.rank == 0:
            print(f"startup_shear.py: error: {err}", file=sys.stderr)
        return 2
    row = sim.run(progress=progress)
    if comm.rank == 0:
        t, lam = row["time"], P.lam
        eta = 1 - P.eta_p / P.eta0 * math.exp(-t / lam)
        psi = 1 - (1 + t / lam) * math.exp(-t / lam)
        print(f"strain {row['strain']:.4g} (t = {t:.4g}, We = {P.we:g}, n = {P.n}, dt = {P.dt:g})")
        print(f"  eta_r  = {row['eta_r']:.8f}   analytic {eta:.8f}")
        print(f"  Psi1_r = {row['psi1_r']:.8f}   analytic {psi:.8f}")
        print(f"output in {P.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
