"""Cost per unit strain of the paper's scheme against substeps with both-sides diffusion
(issue 30, item 5), measured side by side in one process.

    python benchmarks/substeps_speed.py --case many24|two|r04 --n 50 \
        --old-dt 0.0025 --new-dt 0.01 [--window 0.1] [--repeat 2]

Each run builds its simulation, takes two macro steps (the first solve, the solver's set-up
and a first refill are not what a long run pays for), then times ``advance`` over ``--window``
of strain. The old scheme is ``--substeps 1 --eta-x 0`` at ``--old-dt``, the new one
``--substeps auto --eta-x eta_s`` at ``--new-dt``; they alternate ``--repeat`` times. Printed: the
seconds per unit strain of each run (wall and cpu: the cpu time is the sturdier under load),
the substeps auto chose, and the median ratios old / new.
Nothing is written.

With ``--old-commit REV`` the old scheme runs with fdsusp as it was at the git revision REV
(a temporary worktree of this repository, removed at the end), the new one with this
checkout, each in a fresh process in turn: what a run cost before a change (for issue 30,
4227867, the last commit before the substeps) against now. Serial only.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from mpi4py import MPI

from options import ROOT, at_least, checked, commit, worktree
from substep_cost import CASES

from fdsusp.parameters import Parameters
from fdsusp.run.simulation import Simulation


def per_strain(P: Parameters, window: float) -> tuple[float, float, int]:
    """(wall and cpu seconds per unit strain over ``window`` after two macro steps, the
    substeps then); the cpu time is the process's, the largest over the ranks."""
    sim = Simulation(P)
    sim.advance(until=2 * P.step_strain)
    start, cpu = time.perf_counter(), time.process_time()
    sim.advance(until=2 * P.step_strain + window)
    wall, cpu = (MPI.COMM_WORLD.allreduce(t, op=MPI.MAX)
                 for t in (time.perf_counter() - start, time.process_time() - cpu))
    substeps = getattr(sim, "substeps", 1)
    sim.close()
    return wall / window, cpu / window, substeps


#: What a fresh process runs with the fdsusp on its path: per_strain of Parameters.of(**KW).
SNIPPET = """
import json, sys, time
from fdsusp.parameters import Parameters
from fdsusp.run.simulation import Simulation
P = Parameters.of(**json.loads(sys.argv[1]))
window = float(sys.argv[2])
sim = Simulation(P)
sim.advance(until=2 * P.step_strain)
start, cpu = time.perf_counter(), time.process_time()
sim.advance(until=2 * P.step_strain + window)
print(json.dumps([(time.perf_counter() - start) / window, (time.process_time() - cpu) / window,
                  getattr(sim, "substeps", 1)]))
sim.close()
"""


def per_strain_with(path: Path, kw: dict, window: float) -> tuple[float, float, int]:
    """per_strain in a fresh process with the fdsusp of ``path`` (a checkout)."""
    env = dict(os.environ, PYTHONPATH=str(path))
    out = subprocess.run([sys.executable, "-c", SNIPPET, json.dumps(kw), repr(window)],
                         cwd=path, env=env, capture_output=True, text=True)
    if out.returncode:
        raise SystemExit(f"substeps_speed.py: the run with {path} failed:\n{out.stderr}")
    wall, cpu, substeps = json.loads(out.stdout.strip().splitlines()[-1])
    return wall, cpu, substeps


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
    ap.add_argument("--old-commit", metavar="REV", dest="old_commit",
                    help="run the old scheme with fdsusp at this git revision (serial)")
    a = ap.parse_args(argv)
    if a.old_commit:
        commit(ap, "--old-commit", a.old_commit)
        if MPI.COMM_WORLD.size > 1:
            ap.error("argument --old-commit: serial only (run without mpirun)")
    base = dict(CASES[a.case](), n=a.n, output="/dev/null")
    strain = 2 * max(a.old_dt, a.new_dt) + a.window + max(a.old_dt, a.new_dt)
    old = checked(ap, Parameters.of(**base, dt=a.old_dt, substeps=1, eta_x=0.0,
                                    strain=round(strain / a.old_dt) * a.old_dt))
    new = checked(ap, Parameters.of(**base, dt=a.new_dt, substeps="auto",
                                    eta_x=old.fluid.eta_s,
                                    strain=round(strain / a.new_dt) * a.new_dt))
    if not a.old_commit:
        return compare(a, base, old, new, None)
    with worktree(a.old_commit) as old_tree:
        return compare(a, base, old, new, old_tree)


def compare(a, base: dict, old: Parameters, new: Parameters, old_tree: Path | None) -> int:
    """Time the old and the new scheme in turn, ``a.repeat`` times; print the ratios."""
    ratios, cpu_ratios = [], []
    for _ in range(a.repeat):
        if old_tree is None:
            t_old, c_old, _ = per_strain(old, a.window)
            t_new, c_new, m = per_strain(new, a.window)
        else:                         # the old code knows neither substeps nor eta_x
            t_old, c_old, _ = per_strain_with(old_tree, dict(base, dt=a.old_dt,
                                                      strain=old.shear.strain), a.window)
            # a fresh process too, as the old one
            t_new, c_new, m = per_strain_with(ROOT, dict(base, dt=a.new_dt, substeps="auto",
                                                  eta_x=new.numerics.eta_x,
                                                  strain=new.shear.strain), a.window)
        ratios.append(t_old / t_new)
        cpu_ratios.append(c_old / c_new)
        if MPI.COMM_WORLD.rank == 0:
            print(f"{a.case} n {a.n}: old dt {a.old_dt:g} {t_old:.3g} s per strain (cpu "
                  f"{c_old:.3g}), new dt {a.new_dt:g} (substeps {m}) {t_new:.3g} s per strain "
                  f"(cpu {c_new:.3g}), old/new {ratios[-1]:.2f} (cpu {cpu_ratios[-1]:.2f})",
                  flush=True)
    if MPI.COMM_WORLD.rank == 0:
        print(f"median old/new over {a.repeat}: {statistics.median(ratios):.2f} (cpu "
              f"{statistics.median(cpu_ratios):.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
