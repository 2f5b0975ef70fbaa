"""The step of the solver "invariant" at its parts, this checkout's against an earlier
revision's (by default ``main``), side by side in one run.

Each (case, revision) runs in a child process with that revision's ``fdsusp`` first on the
path (``git archive`` into a temporary folder), so that its peak resident memory (VmHWM) is
its own. A step is split where the solver is called: the lookups of the unknowns the rings
enter (``_hold``), forming S = Dm - Bm G Bm^T (``product``), the rest of ``set_rows`` (its
factorisation), the two solves with K0 and S (``solve``), the DG update (``polymer.step``)
and the rest (assembly, bodies, output). Seconds per step over ``--steps`` steps after the
set-up and the first solve (dt = 0.25/n, or ``--dt`` with substeps "auto"), and the CPU
seconds of the process per step (``cpu``: on a machine shared with other runs, closer to what
an idle one gives than the wall time); ratios are the earlier revision's over this one's, of
the same round (``--repeat`` rounds, the two revisions in turn, and their medians).

With ``--ranks P`` it runs this checkout instead on one rank and on P (``mpirun``), with S
whole on every rank and split over them (``SchurSolver.over_ranks``): each part of the step
is the slowest rank's, the peak memory the largest rank's, ``mem`` its ratio to one rank's,
and ``diff`` the largest difference of the last row of the time series from one rank's
(each quantity over max(1, |value|)). "P copies" are P one-rank runs at once, each part their
mean: P times one rank's step alone over theirs is what this machine lets P ranks gain at
most (its cores share clock, caches and memory, and with the other machines on its host), the
ceiling printed with the medians.

    nice -n 10 python3 benchmarks/schur_floor.py --cases 24:50 48:50 [--steps 5] [--repeat 3]
    nice -n 10 python3 benchmarks/schur_floor.py --kernels 1134 1782 3418
    python3 benchmarks/schur_floor.py --cases 2:12 --steps 2 --before HEAD   # toy size
    nice -n 10 python3 benchmarks/schur_floor.py --cases 48:100 --ranks 2 [--repeat 2]
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PARTS = ("lookups", "form_S", "factor", "solve", "dg", "rest")


def case(text: str) -> tuple[int, int]:
    """DISKS:N (disks at the area fraction, cells per side) as an argparse type."""
    try:
        disks, n = (int(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give DISKS:N, e.g. 24:50") from None
    if disks < 1 or n < 4:
        raise argparse.ArgumentTypeError(f"{text}: give at least 1 disk and n >= 4")
    return disks, n


def child(spec: dict) -> None:
    """One case in this process; prints a JSON line."""
    from mpi4py import MPI

    import fdsusp
    from fdsusp.model.configurations import random_disks
    from fdsusp.parameters import Parameters
    from fdsusp.run.simulation import Simulation

    sys.path.insert(0, str(HERE))
    from memory import status_kb
    from steps import timed

    from fdsusp.fem.solvers.schur import SchurSolver

    comm = MPI.COMM_WORLD
    if "over_ranks" in spec:
        SchurSolver.over_ranks = spec["over_ranks"]
    n, k, steps = spec["n"], spec["disks"], spec["steps"]
    dt = spec.get("dt") or 0.25 / n
    disks = random_disks(k, spec["phi"], min_gap=0.02, seed=spec["seed"])
    P = Parameters.of(n=n, dt=dt, disks=disks, solver="invariant", strain=steps * dt,
                      output="/dev/null", substeps="auto" if spec.get("dt") else 1)
    t0 = time.perf_counter()
    sim = Simulation(P, comm)
    built_gb = comm.allreduce(status_kb("VmHWM"), op=MPI.MAX) / 1e6   # tables, K0's factor
    s = sim.flow.solver
    clock = dict.fromkeys(("lookups", "form_S", "set_rows", "solve", "dg"), 0.0)
    timed(s, "_hold", clock, "lookups")
    for name in ("product", "upper_rows", "row_product"):   # S whole, a rank's block rows
        if hasattr(s, name):                               # (row_product: before 2026-12-25)
            timed(s, name, clock, "form_S")
    timed(s, "set_rows", clock, "set_rows")
    timed(s, "solve", clock, "solve")
    timed(sim.polymer, "step", clock, "dg")
    rows = sim.rows()
    next(rows)                                      # t = 0: the first solve
    setup = time.perf_counter() - t0
    first_gb = comm.allreduce(status_kb("VmHWM"), op=MPI.MAX) / 1e6   # and the first solve
    clock.update(dict.fromkeys(clock, 0.0))
    columns = s.stats["columns"]
    t1, c1 = time.perf_counter(), time.process_time()
    last = {}
    for row in rows:
        last = row
    step = (time.perf_counter() - t1) / steps
    cpu = (time.process_time() - c1) / steps
    out = {k: v / steps for k, v in clock.items()}
    out["factor"] = out.pop("set_rows") - out["lookups"] - out["form_S"]
    out["rest"] = step - sum(out[p] for p in PARTS[:-1])
    each = comm.allgather(out)                        # the ranks' parts
    out = {k: max(o[k] for o in each) for k in out}   # the slowest rank's
    out.update(step=step, cpu=cpu, setup=setup, ranks=comm.size, built_gb=built_gb,
               first_gb=first_gb,
               peak_gb=comm.allreduce(status_kb("VmHWM"), op=MPI.MAX) / 1e6,
               rows=len(s.moving), used=len(s.used), nnz=s.Bc.nnz,
               new=(s.stats["columns"] - columns) / steps, module=fdsusp.__file__,
               report=s.report(), last={k: float(v) for k, v in last.items()},
               each=each)
    if comm.rank == 0:
        print(json.dumps(out), flush=True)


def kernels(sizes: list[int], repeat: int = 3) -> None:
    """Seconds of the dense kernels of S at each size m (the least of ``repeat``): LU
    (dgetrf), Cholesky in double and single precision (dpotrf, spotrf), and SchurFactor's
    factors and one refined solve, on S = [A C; C^T 0] with A = -(X X^T / m + I) and 3 % body
    rows."""
    import numpy as np
    import scipy.linalg as sla
    from scipy.linalg import lapack

    from fdsusp.fem.solvers.schur_factor import SchurFactor

    def best(f, *args):
        t = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            f(*args)
            t.append(time.perf_counter() - t0)
        return min(t)

    def refined(S, nb, r):
        return SchurFactor(S, nb).solve(r)

    rng = np.random.default_rng(0)
    print(f"{'m':>6} {'getrf':>8} {'potrf':>8} {'spotrf':>8} {'SchurFactor':>11} {'steps':>5}")
    for m in sizes:
        nb = max(1, m // 33)
        X = rng.standard_normal((m - nb, m - nb))
        A = -(X @ X.T / m + np.eye(m - nb))
        C = rng.standard_normal((m - nb, nb))
        S = np.block([[A, C], [C.T, np.zeros((nb, nb))]])
        r = rng.standard_normal(m)
        t = [best(sla.lu_factor, S), best(lapack.dpotrf, -A),
             best(lapack.spotrf, -A.astype(np.float32)), best(refined, S, nb, r)]
        f = SchurFactor(S, nb)
        f.solve(r)
        print(f"{m:6d} " + " ".join(f"{x:8.4f}" for x in t[:3]) + f" {t[3]:11.4f} "
              f"{f.steps[0]:5d}", flush=True)


def run_case(spec: dict, path: str, ranks: int = 1, copies: int = 1) -> dict:
    """One case in a child process (under mpirun with ``ranks`` > 1); with ``copies`` > 1
    that many one-rank children at once, each part and the step their mean."""
    from options import child_env

    env = child_env(path, str(HERE))
    cmd = [sys.executable, __file__, "--child", json.dumps(spec)]
    if ranks > 1:
        cmd = ["mpirun", "--oversubscribe", "-n", str(ranks), *cmd]
    runs = [subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, cwd=path) for _ in range(copies)]
    out = []
    for p in runs:
        stdout, stderr = p.communicate()
        lines = [x for x in stdout.splitlines() if x.startswith("{")]
        if not lines:
            tail = stderr.strip().splitlines()
            return {"error": f"exit {p.returncode}: {tail[-1] if tail else 'no output'}"[:300]}
        out.append(json.loads(lines[-1]))
    for k in (*PARTS, "step", "cpu"):
        out[0][k] = sum(r[k] for r in out) / copies
    return out[0]


def main(argv=None) -> None:
    sys.path.insert(0, str(HERE))
    from options import at_least

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=case, nargs="+", default=[(24, 50), (48, 50)],
                    help="DISKS:N cases (24:50 48:50)")
    ap.add_argument("--phi", type=at_least(0.01, float, 0.5), default=0.3,
                    help="area fraction (0.3)")
    ap.add_argument("--seed", type=at_least(0), default=1, help="configuration seed (1)")
    ap.add_argument("--steps", type=at_least(1), default=5, help="timed steps (5)")
    ap.add_argument("--dt", type=at_least(1e-6, float, 0.1), default=None,
                    help="macro step, the stress substeps by the Courant number (default "
                    "0.25/n, one substep; the many_particles demo's: 0.01)")
    ap.add_argument("--before", default="main", help="the revision compared (main)")
    ap.add_argument("--repeat", type=at_least(1), default=1,
                    help="rounds of the two revisions in turn, and their medians (1)")
    ap.add_argument("--kernels", type=at_least(8), nargs="*", default=None, metavar="M",
                    help="only time the dense kernels of S at these sizes (e.g. 1782 3418)")
    ap.add_argument("--ranks", type=at_least(2), default=None, metavar="P",
                    help="this checkout on 1 rank and on P, with S whole on every rank and "
                    "split over them (instead of two revisions)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        child(json.loads(a.child))
        return
    if a.kernels is not None:
        kernels(a.kernels or [1134, 1782, 3418])
        return
    if a.ranks:
        codes = [("1 rank", str(ROOT), 1, None), (f"{a.ranks} copies", str(ROOT), 1, None),
                 (f"{a.ranks} whole", str(ROOT), a.ranks, False),
                 (f"{a.ranks} split", str(ROOT), a.ranks, True)]
        return compare(a, codes)
    r = subprocess.run(["git", "rev-parse", "--verify", "--quiet", a.before + "^{commit}"],
                       cwd=ROOT, capture_output=True, text=True)
    if r.returncode:
        ap.error(f"--before {a.before}: not a revision of {ROOT}")
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "archive", a.before], cwd=ROOT, check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        compare(a, [(a.before[:7], tmp, 1, None), ("this", str(ROOT), 1, None)])


def difference(ref: dict, got: dict) -> float:
    """The largest difference of the last rows' quantities, each over max(1, |ref|)."""
    keys = [k for k in ref if k in got and k != "step"]
    return max((abs(got[k] - ref[k]) / max(1.0, abs(ref[k])) for k in keys), default=0.0)


def compare(a, codes: list[tuple[str, str, int, bool | None]]) -> None:
    """The cases run by each code (label, checkout, ranks, S over the ranks or not; "P
    copies": P one-rank runs at once), in turn for ``--repeat`` rounds; ratios to the first
    code's step, peak memory and last row."""
    print(f"{'case':>10} {'code':>9} " + " ".join(f"{p:>8}" for p in PARTS)
          + f" {'step':>7} {'cpu':>7} {'ratio':>6} {'peak GB':>7} {'mem':>5} {'diff':>8}"
          f" {'rows':>5} {'used':>6}", flush=True)
    for disks, n in a.cases:
        spec = {"n": n, "disks": disks, "phi": a.phi, "seed": a.seed, "steps": a.steps,
                "dt": a.dt}
        name = f"{disks}:{n}"
        rounds = []
        for _ in range(a.repeat):
            res: dict = {}
            for code, path, ranks, over in codes:
                one = spec if over is None else {**spec, "over_ranks": over}
                copies = int(code.split()[0]) if code.endswith("copies") else 1
                res[code] = r = run_case(one, path, ranks, copies)
                if "error" in r:
                    print(f"{name:>10} {code:>9} {r['error']}", flush=True)
                    continue
                first = res[codes[0][0]]
                nan = float("nan")
                ratio = first["step"] / r["step"] if "step" in first else nan
                mem = r["peak_gb"] / first["peak_gb"] if "step" in first else nan
                diff = difference(first["last"], r["last"]) if "step" in first else nan
                print(f"{name:>10} {code:>9} " + " ".join(f"{r[p]:8.4f}" for p in PARTS)
                      + f" {r['step']:7.4f} {r['cpu']:7.4f} {ratio:5.2f}x "
                      f"{r['peak_gb']:7.2f} {mem:5.2f} {diff:8.1e} {r['rows']:5d} "
                      f"{r['used']:6d}", flush=True)
                print(f"{'':>20} {r['report']}; peak GB {r['built_gb']:.2f} when set up, "
                      f"{r['first_gb']:.2f} after the first solve ({r['setup']:.1f} s)",
                      flush=True)
            rounds.append(res)
        if a.repeat > 1:
            medians(name, [c for c, *_ in codes], rounds)


def medians(name: str, codes: list[str], rounds: list[dict]) -> None:
    """The medians over the rounds of a case: step, cpu and peak of each revision, and of the
    ratios of the step and of the cpu (the earlier revision's over this one's, a round each)."""
    import statistics

    ok = [r for r in rounds if all("step" in r[c] for c in codes)]
    if not ok:
        return
    for c in codes:
        med = {k: statistics.median(r[c][k] for r in ok) for k in ("step", "cpu", "peak_gb")}
        print(f"{name:>10} {c:>7} median of {len(ok)}: step {med['step']:.4f} cpu "
              f"{med['cpu']:.4f} peak {med['peak_gb']:.2f} GB", flush=True)
    for c in codes[1:]:
        for k in ("step", "cpu"):
            ratio = statistics.median(r[codes[0]][k] / r[c][k] for r in ok)
            print(f"{name:>10} {c:>9} median ratio of the {k}: {ratio:.2f}x", flush=True)
    for c in (c for c in codes if c.endswith("copies")):
        P = int(c.split()[0])
        ceiling = [P * r[codes[0]]["step"] / r[c]["step"] for r in ok]
        print(f"{name:>10} ceiling for {P} ranks, {P} x one rank's step alone over {P} copies' "
              f"at once: {statistics.median(ceiling):.2f}x in the median "
              f"({min(ceiling):.2f}-{max(ceiling):.2f})", flush=True)


if __name__ == "__main__":
    main()
