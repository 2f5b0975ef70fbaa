"""Time the set-up and, per step, the DG stress update, the assembly and the solve.

Runs the particle-free start-up (We = 0.5, Courant 0.1) at each n, and with one disk (r = 0.2,
centred, about one collocation point per element) at each n of --disk-n, in one process, so the
figures are side by side; prints seconds and the ratios between the parts, between meshes and
between the runs with and without the disk.

    python3 benchmarks/steps.py [--n 25 50 100] [--disk-n 25 50] [--steps 5]
    mpirun -n 2 python3 benchmarks/steps.py
"""

import argparse
import time

from mpi4py import MPI

from fdsusp.parameters import Parameters
from fdsusp.simulation import Simulation


def measure(n: int, steps: int, comm, disk: bool = False) -> dict[str, float]:
    dt = 0.1 / n / 0.5                          # Courant 0.1
    P = Parameters(n=n, dt=dt, strain=steps * dt, output="/dev/null",
                   disks=[[0.5, 0.5, 0.2]] if disk else [])
    comm.barrier()
    t0 = time.perf_counter()
    sim = Simulation(P, comm)
    sim.solve()
    comm.barrier()
    out = {"setup": time.perf_counter() - t0, "dg": 0.0, "assembly": 0.0, "solve": 0.0}
    for _ in range(steps):
        t = time.perf_counter()
        sim.polymer.step(P.dt, sim.shift)
        sim.step += 1
        comm.barrier()
        t1 = time.perf_counter()
        if sim.disks is not None:
            sim.disks.advance(P.dt, sim.shift, P.shear_rate, P.L, P.H)
        sim.flow.assemble(sim.shift, P.shear_rate * P.H, sim.disks)
        comm.barrier()
        t2 = time.perf_counter()
        sim.flow.solve_assembled()
        comm.barrier()
        t3 = time.perf_counter()
        out["dg"] += (t1 - t) / steps
        out["assembly"] += (t2 - t1) / steps
        out["solve"] += (t3 - t2) / steps
    out["unknowns"] = sim.flow.solver.A.getSize()[0]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, nargs="+", default=[25, 50, 100])
    ap.add_argument("--disk-n", type=int, nargs="*", default=[25, 50])
    ap.add_argument("--steps", type=int, default=5)
    a = ap.parse_args()
    comm = MPI.COMM_WORLD
    measure(4, 2, comm)                          # JIT compilation out of the way
    res = {n: measure(n, a.steps, comm) for n in a.n}
    disk = {n: measure(n, a.steps, comm, disk=True) for n in a.disk_n}
    if comm.rank == 0:
        print(f"ranks {comm.size}; seconds (set-up once, the rest per step)")
        print(f"{'n':>5} {'unknowns':>9} {'set-up':>8} {'DG':>8} {'assembly':>9} {'solve':>8} "
              f"{'step':>8} {'solve/step':>10}")
        rows = [(str(n), r) for n, r in res.items()] + [(f"{n}+d", r) for n, r in disk.items()]
        for name, r in rows:
            step = r["dg"] + r["assembly"] + r["solve"]
            print(f"{name:>5} {r['unknowns']:9d} {r['setup']:8.3f} {r['dg']:8.4f} "
                  f"{r['assembly']:9.4f} {r['solve']:8.3f} {step:8.3f} {r['solve'] / step:10.2f}")
        parts = ("setup", "dg", "assembly", "solve")
        ns = list(res)
        for a_, b_ in zip(ns[:-1], ns[1:]):
            ra, rb = res[a_], res[b_]
            print(f"n {b_} / n {a_}: " + ", ".join(f"{k} x{rb[k] / ra[k]:.2f}" for k in parts))
        for n in disk:
            if n in res:
                print(f"n {n}, disk / no disk: " + ", ".join(
                    f"{k} x{disk[n][k] / res[n][k]:.2f}" for k in parts))


if __name__ == "__main__":
    main()
