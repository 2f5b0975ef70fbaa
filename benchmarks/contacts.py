"""The pair search of the repulsion and the overlap check (issue 30: the rest of a many-disk
step): every pair of disks over its images at once (``Bodies.contacts``) against one pair at a
time (``Bodies._contact``, the path of the other shapes), side by side in one process, with
the results compared bit for bit.

    python benchmarks/contacts.py [--disks 24 48 96] [--phi 0.3] [--repeat 5]
    python benchmarks/contacts.py --disks 24 --steps 4 [--n 50]   (whole steps, in turn)

With ``--steps``, whole macro steps of a run (the many-disk demo's defaults: We 1, the
repulsion, dt 0.01) are timed in turn with each search, ``--repeat`` times.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from options import at_least

from fdsusp.model.bodies import Bodies
from fdsusp.model.configurations import random_disks
from fdsusp.model.frame import LeesEdwards


def pair_by_pair(b: Bodies, frame: LeesEdwards) -> tuple[np.ndarray, ...]:
    """The contacts of every ordered pair, one pair at a time."""
    n = len(b)
    g, e, s = np.full((n, n), np.inf), np.zeros((n, n, 2)), np.zeros((n, n, 2))
    for i in range(n):
        for j in range(n):
            if i != j:
                g[i, j], e[i, j], s[i, j] = b._contact(i, j, frame)
    return g, e, s


def steps(a, n: int) -> None:
    """Median seconds of a macro step with each pair search, in turn in one run."""
    from mpi4py import MPI

    from fdsusp.parameters import Parameters
    from fdsusp.run.simulation import Simulation

    P = Parameters.of(disks=random_disks(n, a.phi, None, 0.02, 1), n=a.n, dt=0.01, we=1.0,
                      strain=1e3, frame="balanced", repulsion=10.0, repulsion_range=0.02,
                      substeps="auto", eta_x=0.5, output="/dev/null")
    sim = Simulation(P, MPI.COMM_SELF)
    rows = sim.rows()
    next(rows), next(rows)                              # the set-up and a first step
    at_once = Bodies.contacts
    times: dict[str, list[float]] = {"pairs": [], "once": []}
    for _ in range(a.repeat):
        for kind in ("pairs", "once"):
            Bodies.contacts = at_once if kind == "once" else pair_by_pair
            t = time.perf_counter()
            for _ in range(a.steps):
                next(rows)
            times[kind].append((time.perf_counter() - t) / a.steps)
    Bodies.contacts = at_once
    old, new = (float(np.median(times[k])) for k in ("pairs", "once"))
    print(f"{n} disks, n = {a.n}: a macro step {old:.3f} s pair by pair, {new:.3f} s at once "
          f"(ratio {old / new:.2f})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--disks", type=at_least(2), nargs="+", default=[24, 48, 96])
    ap.add_argument("--phi", type=at_least(1e-6, float, below=0.6), default=0.3)
    ap.add_argument("--repeat", type=at_least(1), default=5)
    ap.add_argument("--steps", type=at_least(1), help="time whole macro steps, this many a "
                    "turn")
    ap.add_argument("--n", type=at_least(2), default=50, help="--steps: cells per side")
    a = ap.parse_args()
    if a.steps:
        for n in a.disks:
            steps(a, n)
        return
    frame = LeesEdwards(1.0, 1.0, 0.37)
    print(f"{'disks':>6} {'pair by pair s':>15} {'at once s':>10} {'ratio':>7}  same")
    for n in a.disks:
        d = np.array(random_disks(n, a.phi, None, 0.0, 1))
        times = {"pairs": [], "once": []}
        for _ in range(a.repeat):                     # in turn, so both see the same load
            b = Bodies.disks(d[:, :2], d[:, 2], np.full(n, 16))
            t = time.perf_counter()
            ref = pair_by_pair(b, frame)
            times["pairs"].append(time.perf_counter() - t)
            t = time.perf_counter()
            got = b.contacts(frame)                   # a new Bodies: nothing kept yet
            times["once"].append(time.perf_counter() - t)
        same = all(np.array_equal(x, y) for x, y in zip(ref, got))
        old, new = (float(np.median(times[k])) for k in ("pairs", "once"))
        print(f"{n:>6} {old:>15.4f} {new:>10.4f} {old / new:>7.1f}  {same}")


if __name__ == "__main__":
    main()
