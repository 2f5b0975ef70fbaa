"""Cost per unit strain of the paper's scheme against substeps with both-sides diffusion
(issue 30, item 5), measured side by side in one process.

    python benchmarks/substeps_speed.py --case many24|two|r04 --n 50 \
        --old-dt 0.0025 --new-dt 0.01 [--window 0.1] [--repeat 2]

Each run builds its simulation, takes two macro steps (the first solve, the solver's set-up
and a first refill are not what a long run pays for), then times ``advance`` over ``--window``
of strain. The old scheme is ``--substeps 1 --eta-x 0`` at ``--old-dt``, the new one
``--substeps auto --eta-x eta_s`` at ``--new-dt``; they alternate ``--repeat`` times. Printed: the
seconds per unit strain of each run, the substeps auto chose, and the median ratio old / new.
Nothing is written.
"""

from __future__ import annotations

import argparse
import statistics
import time

from mpi4py import MPI

from options import at_least, checked
from substep_cost import CASES

from fdsusp.parameters import Parameters
from fdsusp.run.simulation import Simulation


def per_strain(P: Parameters, window: float) -> tuple[float, int]:
    """(seconds per unit strain over ``window`` after two macro steps, the substeps then)."""
    sim = Simulation(P)
    sim.advance(until=2 * P.step_strain)
    start = time.perf_counter()
    sim.advance(until=2 * P.step_strain + window)
    seconds = MPI.COMM_WORLD.allreduce(time.perf_counter() - start, op=MPI.MAX)
    substeps = getattr(sim, "substeps", 1)
    sim.close()
    return seconds / window, substeps


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", choices=list(CASES), default="many24")
    ap.add_argument("--n", type=at_least(2), default=50, help="cells per side (default 50)")
    ap.add_argument("--old-dt", type=at_least(1e-6, float), default=0.0025, dest="old_dt",
                    help="the paper's scheme's step (default 0.0025)")
    ap.add_argument("--new-dt", type=at_least(1e-6, float), default=0.01, dest="new_dt",
                    help="the macro step with substeps (default 0.01)")
    ap.add_argument("--window", type=at_least(1e-6, float), default=0.1,
                    help="strain timed (default 0.1)")
    ap.add_argument("--repeat", type=at_least(1), default=2, help="pairs of runs (default 2)")
    a = ap.parse_args(argv)
    base = dict(CASES[a.case](), n=a.n, output="/dev/null")
    strain = 2 * max(a.old_dt, a.new_dt) + a.window + max(a.old_dt, a.new_dt)
    old = checked(ap, Parameters.of(**base, dt=a.old_dt, substeps=1, eta_x=0.0,
                                    strain=round(strain / a.old_dt) * a.old_dt))
    new = checked(ap, Parameters.of(**base, dt=a.new_dt, substeps="auto",
                                    eta_x=old.fluid.eta_s,
                                    strain=round(strain / a.new_dt) * a.new_dt))
    ratios = []
    for _ in range(a.repeat):
        (t_old, _), (t_new, m) = per_strain(old, a.window), per_strain(new, a.window)
        ratios.append(t_old / t_new)
        if MPI.COMM_WORLD.rank == 0:
            print(f"{a.case} n {a.n}: old dt {a.old_dt:g} {t_old:.3g} s per strain, new dt "
                  f"{a.new_dt:g} (substeps {m}) {t_new:.3g} s per strain, old/new "
                  f"{ratios[-1]:.2f}", flush=True)
    if MPI.COMM_WORLD.rank == 0:
        print(f"median old/new over {a.repeat}: {statistics.median(ratios):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
