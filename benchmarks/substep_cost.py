"""Per-step cost of the flow solve and of one stress substep (issue 30), measured in one run,
for the cost model C = (T_flow + m T_stress + T_rest) / dt of a unit strain.

    python benchmarks/substep_cost.py --case one|two|r04|many24 [--n 50] [--steps 20] \
        [--solver schur|invariant]

Printed: the median wall time of a flow solve (Flow.solve), of a stress substep
(PolymerStress.step) and of a whole plain step (Simulation.next_step, one substep) over
--steps steps after two warm-up steps, and T_flow / T_stress.
"""

from __future__ import annotations

import argparse
import time

from mpi4py import MPI

import numpy as np
from options import at_least, checked

from fdsusp.fem.solvers import SOLVERS
from fdsusp.model.configurations import random_disks
from fdsusp.parameters import Parameters
from fdsusp.run.simulation import Simulation

CASES = {
    "one": lambda: dict(disks=[[0.5, 0.5, 0.2]], we=0.5),
    "two": lambda: dict(disks=[[0.25, 0.525, 0.12], [0.75, 0.475, 0.12]], we=0.5),
    "r04": lambda: dict(disks=[[0.5, 0.5, 0.4]], we=2.5, formulation="log", frame="balanced"),
    "many24": lambda: dict(disks=random_disks(24, 0.3, None, 0.02, 1), we=1.0,
                           frame="balanced", repulsion=10.0, repulsion_range=0.02),
}


def timed(obj, name: str, log: list) -> None:
    """Wrap obj.name to append the wall time of every call to log."""
    f = getattr(obj, name)

    def wrapper(*args, **kw):
        t0 = time.perf_counter()
        out = f(*args, **kw)
        log.append(time.perf_counter() - t0)
        return out

    setattr(obj, name, wrapper)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=list(CASES), default="one")
    ap.add_argument("--n", type=at_least(2), default=50)
    ap.add_argument("--steps", type=at_least(1), default=20)
    ap.add_argument("--solver", choices=list(SOLVERS), default="schur")
    a = ap.parse_args()
    P = checked(ap, Parameters.of(n=a.n, dt=0.0025, strain=1.0, solver=a.solver,
                                  allow_large_dt=True, output="/tmp/substep_cost",
                                  **CASES[a.case]()))
    t0 = time.perf_counter()
    sim = Simulation(P, MPI.COMM_SELF)
    sim.solve()
    setup = time.perf_counter() - t0
    flow, stress, step = [], [], []
    for _ in range(2):
        sim.next_step()
    timed(sim.flow, "solve", flow)
    timed(sim.polymer, "step", stress)
    for _ in range(a.steps):
        t = time.perf_counter()
        sim.next_step()
        step.append(time.perf_counter() - t)
    f, s, w = (float(np.median(x)) for x in (flow, stress, step))
    print(f"{a.case} n {a.n} {a.solver}: set-up {setup:.1f} s; per step (median of "
          f"{a.steps}): flow {f:.4f} s, stress substep {s:.4f} s, whole step {w:.4f} s, rest "
          f"{w - f - s:.4f} s; flow/stress {f / s:.1f}", flush=True)


if __name__ == "__main__":
    main()
