"""The cost of e's mortar across the sliding sides (issue 37) in the step of the solver
"invariant", side by side in one process: the same case with e's mortar off (the equations
before it was on) and on, one step of each in turn, so that the machine's load falls on both
alike. Seconds per step, wall and cpu, at the parts of :mod:`benchmarks.schur_floor`
(lookups, forming S, the rest of set_rows, the solves), medians over the steps.

    nice -n 10 python3 benchmarks/e_mortar.py --disks 24 --n 50 --steps 10
"""

import argparse
import functools
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
PARTS = ("lookups", "form_S", "set_rows", "solve", "step")


def clocked(obj, name: str, clock: dict, key: str) -> None:
    """Replace the method ``name`` of ``obj`` by one that adds its wall and cpu seconds to
    clock[key] (a pair)."""
    f = getattr(obj, name)

    @functools.wraps(f)
    def wrapper(*a, **k):
        t, c = time.perf_counter(), time.process_time()
        try:
            return f(*a, **k)
        finally:
            clock[key][0] += time.perf_counter() - t
            clock[key][1] += time.process_time() - c

    setattr(obj, name, wrapper)


def main(argv=None) -> None:
    sys.path.insert(0, str(HERE))
    from options import at_least

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--disks", type=at_least(1), default=24, help="disks (24)")
    ap.add_argument("--n", type=at_least(4), default=50, help="cells per side (50)")
    ap.add_argument("--phi", type=at_least(0.01, float, 0.5), default=0.3, help="area fraction")
    ap.add_argument("--seed", type=at_least(0), default=1, help="configuration seed (1)")
    ap.add_argument("--steps", type=at_least(1), default=10, help="timed steps of each (10)")
    a = ap.parse_args(argv)

    from mpi4py import MPI

    import numpy as np

    from fdsusp.fem.flow import Flow
    from fdsusp.model.configurations import random_disks
    from fdsusp.parameters import Parameters
    from fdsusp.run.simulation import Simulation

    dt = 0.25 / a.n
    P = Parameters.of(n=a.n, dt=dt, disks=random_disks(a.disks, a.phi, min_gap=0.02,
                                                       seed=a.seed),
                      solver="invariant", strain=(a.steps + 1) * dt, output="/dev/null")
    runs = {}
    for on in (False, True):
        sim = Simulation(P, MPI.COMM_WORLD)
        if not on:                          # the rows as before e's mortar was on
            sim.flow.constraint_rows = functools.partial(Flow.constraint_rows, sim.flow,
                                                         e_mortar=False)
        clock = {k: [0.0, 0.0] for k in PARTS}
        s = sim.flow.solver
        clocked(s, "_hold", clock, "lookups")
        clocked(s, "product", clock, "form_S")
        clocked(s, "set_rows", clock, "set_rows")
        clocked(s, "solve", clock, "solve")
        clocked(sim, "next_step", clock, "step")
        rows = sim.rows()
        next(rows)                          # the first solve
        runs[on] = (sim, rows, clock, [])
    for _ in range(a.steps):
        for on in (False, True):
            sim, rows, clock, per = runs[on]
            before = {k: tuple(v) for k, v in clock.items()}
            next(rows)
            per.append({k: (clock[k][0] - before[k][0], clock[k][1] - before[k][1])
                        for k in PARTS})
    print(f"{a.disks} disks, n {a.n}: medians over {a.steps} steps, seconds (wall / cpu)")
    print(f"{'e mortar':>9} " + " ".join(f"{p:>15}" for p in PARTS) + f" {'rows':>5} {'used':>5}")
    med = {}
    for on in (False, True):
        sim, _, _, per = runs[on]
        med[on] = {k: np.median([p[k] for p in per], axis=0) for k in PARTS}
        # set_rows holds the lookups and the forming of S: its rest is the factorisation
        s = sim.flow.solver
        print(f"{'on' if on else 'off':>9} " + " ".join(
            f"{med[on][k][0]:7.4f}/{med[on][k][1]:7.4f}" for k in PARTS)
            + f" {len(s.moving):5d} {len(s.used):5d}")
    print(f"{'on / off':>9} " + " ".join(
        f"{med[True][k][0] / med[False][k][0]:7.2f}/{med[True][k][1] / med[False][k][1]:7.2f}"
        for k in PARTS))
    for on in (False, True):
        runs[on][0].close()


if __name__ == "__main__":
    main()
