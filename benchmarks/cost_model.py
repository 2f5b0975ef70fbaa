"""A cost model of the many-body step of the dense Schur route (the solver "invariant",
S factored by :mod:`fdsusp.fem.solvers.schur_factor` on one rank; over several, with
``SchurSolver.over_ranks``, Gu's block rows shared over the ranks and S factored by
:mod:`fdsusp.fem.solvers.scalapack` in single precision), from its kernels measured at small
size and their counts, checked against whole steps measured here.

The kernels, each timed on its own with the solvers' own code:

- ``lookup``: seconds per entry of K0^-1 looked up into Gu (``InvariantSolver._entries``
  through ``HalfSlots.add``, tables of the real shape at each n);
- ``form``: S = B K# B^T - (c g^T + g c^T) + (B V s)(B V)^T (``InvariantSolver.product``;
  B with the rings' real sparsity, its columns at Gu's slots in the order the rows first
  touch them): from Gu's lower block triangle (``Lower.lower_product``) seconds per
  nnz(B) (u + m)/2, the rest per m^2 (|R| + 1);
- ``symmetrise``: over P ranks, each rank's sum X of its block rows' terms zeroed and the
  block rows of the upper triangle of X + X^T made from it (``Lower.upper_rows`` with no
  block rows of Gu), seconds per m^2;
- ``factor``: ``SchurFactor`` on a synthetic S of m rows (3 % body rows): seconds per flop
  of its single precision Cholesky (na^3 / 3 + na^2 nb);
- ``refine``: seconds per m^2 of one refinement step of ``SchurFactor.solve``;
- ``ps``: ``ScalapackFactor`` on one and two ranks (``--scalapack-child`` under mpirun):
  its single-precision Cholesky (p?potrf), the solve for W (nb right-hand sides), the rest
  of the factor, and a refined solve with its solves of one right-hand side;
- the mesh parts, from whole steps of small calibration runs: the two K0 solves of each
  solve (per n^2 log n), the DG update (per n^2), the rest of the step (per n^2 and per
  disk), the memory outside the dense arrays (per n^2 log n), and the step of ``direct``
  (per n^3 and n^2).

The counts (rows m, body rows nb, touched unknowns u, nnz(B), seam rows |R|) follow from the
configuration and the mesh (:func:`counts`: the rings' points and the cells they cross; the
mortar's rows and entries fitted on the calibration runs), and the unknowns entering per step
are the fraction ``nu`` of u the calibration runs measure. :func:`predict` composes them
into seconds per step and GB per rank on P ranks (one rank: Gu by its lower block
triangle, :func:`gu_bytes`; the route over the ranks as built: the largest rank's block rows
of Gu, :func:`gu_shares`, X whole on every rank, reduced to each rank's block rows of
S's upper triangle, ScaLAPACK's Cholesky, the rank's share of K#'s columns, whole at the
set-up, V and the rest whole on every rank; the network by ``--latency`` and
``--bandwidth``, assumed). Writes the predicted table (``--csv``) and its figure
(``--figure``); prints the check, measured over predicted (on 2-4 ranks with S over the
ranks).

    nice -n 10 python3 benchmarks/cost_model.py                 # about 10 min, loaded
    python3 benchmarks/cost_model.py --far-rank 48:50          # S's far blocks: their rank
    python3 benchmarks/cost_model.py --toy --csv /tmp/c.csv --figure /tmp/c.png   # seconds
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import resource
import subprocess
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
FIELDS = ["disks", "n", "ranks", "rows", "used", "lookups_s", "form_s", "factor_s",
          "solve_s", "mesh_s", "step_s", "direct_s", "memory_gb", "tables_gb", "dense_gb"]
DISKS, MESHES, RANKS = (48, 96, 192, 384), (100, 200, 400), (1, 2, 4, 16, 64, 256)
GB = 1e9


def case(text: str) -> tuple[int, int, int]:
    """DISKS:N[:RANKS] as an argparse type."""
    try:
        parts = [int(x) for x in text.split(":")]
        disks, n, ranks = (parts + [1])[:3] if len(parts) in (2, 3) else (None, None, None)
    except ValueError:
        disks = None
    if disks is None:
        raise argparse.ArgumentTypeError(f"{text!r}: give DISKS:N or DISKS:N:RANKS, e.g. 24:50")
    if disks < 1 or n < 4 or not 1 <= ranks <= 4:
        raise argparse.ArgumentTypeError(f"{text}: give at least 1 disk, n >= 4 and 1-4 ranks")
    return disks, n, ranks


def configuration(disks: int, phi: float, seed: int) -> list[list[float]]:
    """Random disks at area fraction phi, their smallest gap 0.45 of a radius (0.02 at 48)."""
    from fdsusp.model.configurations import random_disks

    gap = 0.45 * np.sqrt(phi / (np.pi * disks))
    return random_disks(disks, phi, min_gap=gap, seed=seed)


# -- counts -----------------------------------------------------------------------------------

def ring_cells(disks, n: int) -> tuple[int, list[np.ndarray]]:
    """The rings' collocation points (their number) and, per disk, the cell (i, j) of each
    point (the points of :func:`fdsusp.model.bodies.default_points`, wrapped into the unit
    cell as at zero shift)."""
    from fdsusp.model.bodies import default_points

    points, cells = 0, []
    for x, y, r in disks:
        p = default_points(r, 1.0 / n)
        t = 2 * np.pi * np.arange(p) / p
        px, py = (x + r * np.cos(t)) % 1.0, (y + r * np.sin(t)) % 1.0
        cells.append(np.minimum((px * n).astype(int), n - 1) * n
                     + np.minimum((py * n).astype(int), n - 1))
        points += p
    return points, cells


def cell_nodes(cells: np.ndarray, n: int) -> np.ndarray:
    """(len(cells), 9) the Q2 nodes of each cell i n + j (node X (2 n + 1) + Y)."""
    a = np.arange(3)
    X = 2 * (cells // n)[:, None, None] + a[None, :, None]
    Y = 2 * (cells % n)[:, None, None] + a[None, None, :]
    return (X * (2 * n + 1) + Y).reshape(len(cells), 9)


def counts(disks, n: int, mortar: dict) -> dict:
    """m, na, nb, u, nnz and |R| of the rings and the mortar at zero shift (Q2 cells: a ring
    row touches the 9 nodes of its point's cell; the mortar every node of the top and the
    bottom, of u and of the DEVSS variable e (Q1, 3 components: 6 (n + 1) unknowns);
    ``mortar``: its rows and entries per n, fitted)."""
    points, cells = ring_cells(disks, n)
    nodes = set((np.concatenate([cell_nodes(c, n) for c in cells]).ravel() if cells
                 else []).tolist())
    side = np.arange(2 * n + 1) * (2 * n + 1)
    nodes.update(side.tolist())
    nodes.update((side + 2 * n).tolist())
    mrows = round(mortar["rows"][0] * n + mortar["rows"][1])
    na = 2 * points + mrows
    return {"m": na + 3 * len(disks), "na": na, "nb": 3 * len(disks),
            "u": 2 * len(nodes) + 6 * (n + 1),
            "nnz": 18 * points + round(mortar["nnz"][0] * n + mortar["nnz"][1]),
            "R": mortar["R"],
            "points": points}


def ring_rows(disks, n: int) -> np.ndarray:
    """(2 points, 9) the velocity unknowns (grid numbering: 2 node + component) of each ring
    row: a point's x row then its y row, disk after disk (as
    :func:`fdsusp.fem.constraints.rigid_rings` orders them)."""
    _, cells = ring_cells(disks, n)
    node = cell_nodes(np.concatenate(cells), n)
    return np.stack([2 * node, 2 * node + 1], axis=1).reshape(2 * len(node), 9)


def ring_unknowns(disks, n: int) -> np.ndarray:
    """The unknowns the rings touch, in the order their rows first touch them (the order of
    Gu's slots: :meth:`fdsusp.fem.solvers.schur.SchurSolver.set_rows`)."""
    cols = ring_rows(disks, n).ravel()
    return cols[np.sort(np.unique(cols, return_index=True)[1])]


def ring_matrix(disks, n: int, seed: int = 0):
    """B (2 points x u, sparse) with the rings' sparsity (9 entries a row in its point's
    cell, random values), its columns numbered over the unknowns it touches in the order of
    :func:`ring_unknowns` (as Gu's slots)."""
    import scipy.sparse as sp

    cols = ring_rows(disks, n)
    used = ring_unknowns(disks, n)
    number = np.empty(cols.max() + 1, dtype=np.int64)
    number[used] = np.arange(len(used))
    cols = np.sort(number[cols], axis=1)
    rng = np.random.default_rng(seed)
    return sp.csr_matrix((rng.standard_normal(cols.size), cols.ravel(),
                          9 * np.arange(len(cols) + 1)), shape=(len(cols), len(used)))


# -- kernels ----------------------------------------------------------------------------------

def best(f, repeat: int = 3) -> float:
    """The least of ``repeat`` timings of f()."""
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        t.append(time.perf_counter() - t0)
    return min(t)


def synthetic_S(m: int, seed: int = 0) -> tuple[np.ndarray, int]:
    """S = [A C; C^T 0] with A = -(X X^T / m + I) negative definite, 3 % body rows."""
    rng = np.random.default_rng(seed)
    nb = max(1, m // 33)
    X = rng.standard_normal((m - nb, m - nb))
    A = -(X @ X.T / m + np.eye(m - nb))
    C = rng.standard_normal((m - nb, nb))
    return np.block([[A, C], [C.T, np.zeros((nb, nb))]]), nb


def lookup_stub(n: int):
    """An InvariantSolver without its set-up: tables of the real shape at n (random entries:
    the lookup's cost depends on the shapes only) and the grid of velocity unknowns."""
    from mpi4py import MPI

    from fdsusp.fem.solvers.invariant import InvariantSolver

    s = object.__new__(InvariantSolver)
    s.n, s.comm, s.distributed = n, MPI.COMM_SELF, False
    X, Y = np.meshgrid(np.arange(2 * n + 1), np.arange(2 * n + 1), indexing="ij")
    s.gx = np.repeat(X.ravel() % (2 * n), 2)
    s.gy = np.repeat(Y.ravel(), 2)
    s.gc = np.tile([0, 1], X.size)
    s.N = len(s.gx)
    s.pos = s.keys = np.arange(s.N)           # the unknowns numbered as the grid
    s.ref = np.array([2 * n * (2 * n + 1) // 2 * 2, 2 * n * (2 * n + 1) // 2 * 2 + 1])
    s.Kref = np.random.default_rng(0).standard_normal((2, n + 1, 2, 2 * n, 2 * n + 1, 2))
    s.Ke, s.bs_e = np.zeros((0, 0)), 0           # the velocity's lookups only
    s.is_e = np.zeros(s.N, dtype=bool)
    s._derive()
    return s


def kernels(sizes: list[int], meshes: list[int], forms: list[tuple[int, int]],
            symmetrise: list[int], phi: float, seed: int, repeat: int = 3) -> dict:
    """Each kernel timed at its sizes (module docstring), the coefficients fitted by least
    squares (:func:`coefficients`). Returns {"samples": {...}}."""
    import scipy.sparse as sp

    from fdsusp.fem.solvers.invariant import InvariantSolver
    from fdsusp.fem.solvers.schur import HalfSlots, Lower
    from fdsusp.fem.solvers.schur_factor import SchurFactor

    samples: dict[str, list] = {"factor": [], "refine": [], "lookup": [], "form": [],
                                "symmetrise": []}
    for m in sizes:
        S, nb = synthetic_S(m)
        na = m - nb
        t = best(partial(SchurFactor, S, nb), repeat)
        f = SchurFactor(S, nb)
        r = np.random.default_rng(1).standard_normal(m)
        ts = best(partial(f.solve, r), repeat)
        samples["factor"].append((m, na, nb, t, na**3 / 3 + na**2 * nb))
        samples["refine"].append((m, ts / (1 + f.steps[-1]), m * m))
        print(f"  factor m {m:6d}: {t:.4f} s; a refinement step {ts / (1 + f.steps[-1]):.5f} s",
              flush=True)
    for n in meshes:
        s = lookup_stub(n)
        used = ring_unknowns(configuration(12, phi, seed), n)
        rng = np.random.default_rng(seed)
        new = rng.choice(used, min(256, len(used) // 4), replace=False)
        t = min(lookup_time(s, used, new) for _ in range(repeat))
        samples["lookup"].append((n, t / (len(new) * len(used)), len(used)))
        print(f"  lookup n {n:4d}: {1e9 * t / (len(new) * len(used)):.1f} ns an entry "
              f"({len(used)} x {len(new)})", flush=True)
    for k, n in forms:
        disks = configuration(k, phi, seed)
        B = ring_matrix(disks, n, seed)
        m, u = B.shape
        X = np.random.default_rng(2).standard_normal((u, 64))
        M = X @ X.T                                       # a dense symmetric u x u
        R = 1                                             # the seam rows (issue 37)
        stub = product_stub(np.random.default_rng(3).standard_normal((m, R)))
        # Gu by its lower block triangle, B's columns at its slots (B's own order)
        G = HalfSlots(u, height=InvariantSolver.height)
        G.add(np.arange(u), lambda rows, cols, M=M: M[np.ix_(rows, cols)], 1024)
        B = sp.csr_matrix((B.data, B.indices, B.indptr), shape=(m, len(G.key)))
        t_half = best(partial(G.M.lower_product, B), repeat)
        t_all = best(partial(InvariantSolver.product, stub, B, G.M), repeat)
        samples["form"].append((k, n, m, u, B.nnz, t_all - t_half, R, t_half))
        print(f"  form S {k}:{n} (m {m}, u {u}): block rows {t_half:.4f} s + "
              f"{t_all - t_half:.4f} s (rank-|R| rest)", flush=True)
    for m in symmetrise:              # over P ranks: X zeroed, its upper block rows of X + X^T
        B = sp.csr_matrix((m, 1))
        spans = [[(a, min(a + 64, m)) for a in range(0, m, 64)]]
        t = best(partial(Lower(InvariantSolver.height).upper_rows, B, spans), repeat)
        samples["symmetrise"].append((m, t))
        print(f"  X zeroed and its upper block rows of X + X^T, m {m}: {t:.4f} s", flush=True)
    return {"samples": samples}


def coefficients(samples: dict) -> dict:
    """The kernels' coefficients (module docstring) from their timings: the factor's
    seconds per flop by least squares, the rest at the largest size timed (out of cache).
    Forming S from Gu's block rows streams half of Gu per nnz(B), and its second product
    (by rows) half of B per row: "form_half" per nnz (u + m)/2; X zeroed and the upper
    block rows of X + X^T made (over P ranks) "symmetrise" per m^2."""
    fa = np.array([x[4] for x in samples["factor"]])
    ft = np.array([x[3] for x in samples["factor"]])
    big = max(samples["form"], key=lambda x: x[2])
    return {"factor": float(fa @ ft / (fa @ fa)),
            "refine": samples["refine"][-1][1] / samples["refine"][-1][2],
            "lookup": {int(x[0]): x[1] for x in samples["lookup"]},
            "form_half": big[7] / (big[4] * (big[3] + big[2]) / 2),
            "form_rank": big[5] / (big[2] ** 2 * (big[6] + 1)),
            "symmetrise": samples["symmetrise"][-1][1] / samples["symmetrise"][-1][0] ** 2}


def scalapack_coefficients(runs: list[dict]) -> dict:
    """ScaLAPACK's coefficients from :func:`scalapack_kernels` on one rank: seconds per flop
    of p?potrf (na^3 / 3, least squares) and of the solve for W (na^2 nb), the rest of
    the factor (the rows to single precision and to the grid, T) per na^2, a solve with one
    right-hand side per na^2 and the rest of a refinement step (S x from the rows) per m^2,
    these at the largest size timed; and, for the record, p?potrf's seconds per flop of a
    rank on two ranks (na^3 / 6 each)."""
    one = [x for x in runs if x["ranks"] == 1]
    big = max(one, key=lambda x: x["m"])

    def fit(xs, key, flops):
        f = np.array([flops(x) for x in xs])
        return float(f @ np.array([x[key] for x in xs]) / (f @ f))

    out = {"potrf": fit(one, "potrf", lambda x: x["na"] ** 3 / 3),
           "W": fit(one, "W", lambda x: x["na"] ** 2 * x["nb"])}
    two = [x for x in runs if x["ranks"] == 2]
    if two:
        out["potrf_2"] = fit(two, "potrf", lambda x: x["na"] ** 3 / 6)
    out["rest"] = (big["factor"] - big["potrf"] - big["W"]) / big["na"] ** 2
    out["rhs1"] = big["rhs1"] / big["na"] ** 2
    out["apply"] = (big["solve"] / (1 + big["steps"]) - big["rhs1"]) / big["m"] ** 2
    return out


def product_stub(BV: np.ndarray):
    """An InvariantSolver for :meth:`InvariantSolver.product` alone: B V given, signs +-,
    and the reference's c and g (two columns each) of the same kind."""
    from fdsusp.fem.solvers.invariant import InvariantSolver

    stub = object.__new__(InvariantSolver)
    stub.sign = np.where(np.arange(BV.shape[1]) % 2, -1.0, 1.0)
    cg = np.random.default_rng(4).standard_normal((2, len(BV), 2))
    stub._low_rank = lambda B: (BV, cg[0], cg[1])
    return stub


def lookup_time(s, used: np.ndarray, new: np.ndarray) -> float:
    """Seconds to add the unknowns ``new`` to the HalfSlots (Gu's, as the solver holds it)
    holding the rest of ``used`` (in the free slots of those that left, as in a run: keep,
    then add all ``used``), entries by the solver ``s``'s lookup."""
    from fdsusp.fem.solvers.invariant import InvariantSolver
    from fdsusp.fem.solvers.schur import HalfSlots

    G = HalfSlots(s.N, height=InvariantSolver.height)
    G.add(used, lambda rows, cols: np.zeros((len(rows), len(cols))))
    G.keep(np.setdiff1d(used, new))
    t0 = time.perf_counter()
    G.add(used, s._entries, 256)
    return time.perf_counter() - t0


def lookup_per_entry(coef: dict, n: int) -> float:
    """Seconds per looked-up entry at n: the measured value, or a power law in n through the
    measured ones (the tables outgrow the caches)."""
    table = {int(k): v for k, v in coef["lookup"].items()}
    if n in table:
        return table[n]
    ns = np.array(sorted(table))
    ts = np.array([table[k] for k in ns])
    if len(ns) == 1:
        return float(ts[0])
    p = np.polyfit(np.log(ns), np.log(ts), 1)
    return float(np.exp(np.polyval(p, np.log(n))))


def scalapack_kernels(sizes: list[int], repeat: int = 2) -> list[dict]:
    """ScalapackFactor (single precision) on this communicator, by part, the slowest rank's:
    the whole factor, its Cholesky (p?potrf), its solve for W (p?trsm, nb right-hand
    sides), one refined solve and its solves with one right-hand side (the model's c_ps,
    c_W, c_g, c_pr and c_pa)."""
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    out = []
    for m in sizes:
        S, nb = synthetic_S(m)
        na = m - nb
        r = np.random.default_rng(1).standard_normal(m)
        runs = []
        for _ in range(repeat):
            comm.barrier()
            runs.append(scalapack_factor(S, na, comm))
        # the same run on every rank (each factor has its own BLACS grids): the least of
        # the slowest rank's times
        slowest = [comm.allreduce(x[1], op=MPI.MAX) for x in runs]
        F, t, clock = runs[int(np.argmin(slowest))]
        for other in runs:
            if other[0] is not F:
                other[0].destroy()
        part = {k: clock[k] for k in ("potrf", "W")}
        F.solve(r)
        for k in clock:
            clock[k] = 0.0
        ts = best(partial(F.solve, r), repeat)
        calls = (1 + F.steps[-1]) * repeat               # solves with one right-hand side
        res = {"m": m, "na": na, "nb": nb, "ranks": comm.size, "factor": t, **part,
               "solve": ts, "steps": F.steps[-1], "rhs1": clock["rhs1"] / calls,
               "kind": F.kind}
        F.destroy()
        out.append({k: comm.allreduce(v, op=MPI.MAX) if isinstance(v, float) else v
                    for k, v in res.items()})
    return out


def scalapack_factor(S: np.ndarray, na: int, comm):
    """(ScalapackFactor of S, the seconds it took, the seconds of its parts: "potrf", "W"
    (the solve with the nb right-hand sides), "rhs1" (solves with one)), each rank setting
    its own block rows."""
    from fdsusp.fem.solvers.scalapack import ScalapackFactor

    clock = {"potrf": 0.0, "W": 0.0, "rhs1": 0.0}
    t0 = time.perf_counter()
    F = ScalapackFactor(na, comm)
    call, columns = F._call, F._triangular

    def timed_call(name, *args):
        t = time.perf_counter()
        info = call(name, *args)
        if name == "potrf":
            clock["potrf"] += time.perf_counter() - t
        return info

    def timed_columns(R, trans=False):
        t = time.perf_counter()
        X = columns(R, trans)
        clock["rhs1" if R.ndim == 1 else "W"] += time.perf_counter() - t
        return X

    F._call, F._triangular = timed_call, timed_columns
    F.factor([S[a:b, a:na].copy() for a, b in F.spans], S[:na, na:].copy(),
             S[na:, na:].copy())
    return F, time.perf_counter() - t0, clock


# -- whole steps ------------------------------------------------------------------------------

def child(spec: dict) -> None:
    """One run in this process (under mpirun on every rank): the parts of a step (seconds,
    rank 0's; memory the largest rank's), its counts; rank 0 prints a JSON line."""
    from mpi4py import MPI

    sys.path.insert(0, str(HERE))
    from memory import status_kb
    from steps import timed

    from fdsusp.fem.solvers.scalapack import ScalapackFactor
    from fdsusp.fem.solvers.schur import SchurSolver
    from fdsusp.fem.solvers.schur_factor import SchurFactor
    from fdsusp.parameters import Parameters
    from fdsusp.run.simulation import Simulation

    comm = MPI.COMM_WORLD
    n, k, steps, solver = spec["n"], spec["disks"], spec["steps"], spec["solver"]
    # S over the ranks (the route modelled on P > 1), as schur_floor.py sets it
    SchurSolver.over_ranks = spec.get("over_ranks", comm.size > 1)
    dt = 0.25 / n
    disks = configuration(k, spec["phi"], spec["seed"])
    P = Parameters.of(n=n, dt=dt, disks=disks, solver=solver, strain=steps * dt,
                      output="/dev/null")
    comm.barrier()
    t0 = time.perf_counter()
    sim = Simulation(P, comm)
    s = sim.flow.solver
    parts = ("lookups", "form_S", "set_rows", "solve", "S_solve", "dg")
    clock = dict.fromkeys(parts, 0.0)
    timed(sim.polymer, "step", clock, "dg")
    if solver != "direct":
        timed(s, "_hold", clock, "lookups")
        timed(s, "upper_rows" if s.distributed else "product", clock, "form_S")
        timed(s, "set_rows", clock, "set_rows")
        timed(s, "solve", clock, "solve")
        for F in (SchurFactor, ScalapackFactor):
            timed(F, "solve", clock, "S_solve")
    rows = sim.rows()
    next(rows)                                      # t = 0: the first solve
    comm.barrier()
    setup = time.perf_counter() - t0
    clock.update(dict.fromkeys(clock, 0.0))
    stats = dict(getattr(s, "stats", {"columns": 0}))
    solves = dict(getattr(s, "factors", {"solves": 0, "steps": 0}))
    load = os.getloadavg()[0]
    cpu = resource.getrusage(resource.RUSAGE_SELF)
    t1 = time.perf_counter()
    for _ in rows:
        pass
    comm.barrier()
    step = (time.perf_counter() - t1) / steps
    end = resource.getrusage(resource.RUSAGE_SELF)
    used = end.ru_utime + end.ru_stime - cpu.ru_utime - cpu.ru_stime
    out = {p: v / steps for p, v in clock.items()}
    out["cpu"] = comm.allreduce(used / (step * steps), op=MPI.SUM) / comm.size
    out.update(step=step, setup=setup, ranks=comm.size, n=n, disks=k, solver=solver,
               load=(load + os.getloadavg()[0]) / 2,
               peak_gb=comm.allreduce(status_kb("VmHWM"), op=MPI.MAX) / 1e6,
               rss_gb=comm.allreduce(status_kb("VmRSS"), op=MPI.MAX) / 1e6)
    if solver != "direct":
        f = s.factors
        out.update(m=len(s.moving), na=int(np.count_nonzero(np.diff(s.Bc.indptr) > 0)),
                   u=len(s.used), nnz=int(s.Bc.nnz), R=int(s.V.shape[1]),
                   points=int(np.sum(sim.bodies.points)),
                   new=(s.stats["columns"] - stats["columns"]) / steps,
                   solves=(f["solves"] - solves["solves"]) / steps,
                   refine=(f["steps"] - solves["steps"]) / max(f["solves"] - solves["solves"], 1),
                   tables_gb=(s.Kref.nbytes + s.V.nbytes) / GB,
                   gu_gb=comm.allreduce(s.Gu.M.nbytes, op=MPI.MAX) / GB,
                   double=f["scalapack_double"], report=s.report())
        out["nb"] = out["m"] - out["na"]
        out["K0_solve"] = out["solve"] - out["S_solve"]
        out["factor"] = out["set_rows"] - out["lookups"] - out["form_S"]
        out["rest"] = step - out["set_rows"] - out["solve"] - out["dg"]
    else:
        out["rest"] = step - out["dg"]
    sim.close()
    if comm.rank == 0:
        print(json.dumps(out), flush=True)


def scalapack_run(sizes: list[int], ranks: int) -> list[dict] | dict:
    """:func:`scalapack_kernels` on ``ranks`` processes (under mpirun, also one); its list,
    or {"error": ...}."""
    return child_run(["--scalapack-child", json.dumps(sizes)], ranks, "[", mpirun=True)


def run(spec: dict, ranks: int = 1) -> dict:
    """A child run (``ranks`` processes); its JSON line, or {"error": ...}."""
    return child_run(["--child", json.dumps(spec)], ranks, "{")


def child_run(args: list[str], ranks: int, first: str, mpirun: bool = False):
    """The last JSON line (starting with ``first``) of this script run with ``args`` on
    ``ranks`` processes (under mpirun if more than one, or ``mpirun``), or {"error": ...}."""
    cmd = [sys.executable, __file__, *args]
    if ranks > 1 or mpirun:
        cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-n", str(ranks), *cmd]
    from options import child_env

    r = subprocess.run(cmd, capture_output=True, text=True, env=child_env(str(ROOT), str(HERE)))
    lines = [x for x in r.stdout.splitlines() if x.startswith(first)]
    if not lines:
        tail = r.stderr.strip().splitlines()
        return {"error": f"exit {r.returncode}: {tail[-1] if tail else 'no output'}"[:300]}
    return json.loads(lines[-1])


def calibrate(runs: list[dict], direct: list[dict], height: int) -> dict:
    """The mesh parts' coefficients from whole steps (module docstring), least squares;
    ``height``: that of Gu's block rows."""
    from scipy.optimize import nnls

    def lsq(A, b):
        return [float(x) for x in np.linalg.lstsq(np.array(A, float), np.array(b, float),
                                                  rcond=None)[0]]

    def nonnegative(A, b):
        return [float(x) for x in nnls(np.array(A, float), np.array(b, float))[0]]

    def nlog(n):
        return n * n * np.log(n)

    c = {"K0": lsq([[nlog(r["n"])] for r in runs],
                   [r["K0_solve"] / max(r["solves"], 1) for r in runs])[0],
         "dg": lsq([[r["n"] ** 2] for r in runs], [r["dg"] for r in runs])[0],
         # none negative: the k^2 term (the pair search, now cheap) fitted at 48 disks or
         # fewer came out below zero and made the rest negative at 384 disks
         "rest": nonnegative([[r["n"] ** 2, r["disks"], r["disks"] ** 2] for r in runs],
                             [r["rest"] for r in runs]),
         "nu": float(np.mean([r["new"] / r["u"] for r in runs])),
         "solves": float(np.mean([r["solves"] for r in runs])),
         "refine": float(np.mean([r["refine"] for r in runs])),
         "mortar": {"rows": lsq([[r["n"], 1] for r in runs],
                                [r["na"] - 2 * r["points"] for r in runs]),
                    "nnz": lsq([[r["n"], 1] for r in runs],
                               [r["nnz"] - 18 * r["points"] for r in runs]),
                    "R": int(round(np.mean([r["R"] for r in runs])))}}
    # the peak memory outside the tables, Gu and S (the check compares peaks)
    c["base"] = lsq([[nlog(r["n"]), 1] for r in runs],
                    [r["peak_gb"] * GB - dense_bytes(r, 1, height)[0] for r in runs])
    if direct:                          # its step at its disks, less their part of the rest
        steps = [d["step"] - c["rest"][1] * d["disks"] - c["rest"][2] * d["disks"] ** 2
                 for d in direct]
        c["direct"] = lsq([[d["n"] ** 3, d["n"] ** 2] for d in direct], steps) \
            if len(direct) > 1 else [steps[0] / direct[0]["n"] ** 3, 0.0]
    return c


# -- the model --------------------------------------------------------------------------------

def block_owners(k: int, P: int) -> list[int]:
    """The rank of each of k block rows of Gu on P ranks, as
    :meth:`fdsusp.fem.solvers.schur.Lower.owner` assigns them: each new block row (row j of
    j + 1 blocks) to the rank with the least blocks so far, the lowest such rank."""
    area, owners = [0] * P, []
    for j in range(k):
        r = int(np.argmin(area))
        area[r] += j + 1
        owners.append(r)
    return owners


def gu_shares(u: int, height: int, P: int = 1) -> tuple[float, float]:
    """(bytes, lookups) of the largest rank's share of Gu holding u unknowns on P ranks:
    its block rows of Gu's lower block triangle (ceil(u / h) block rows of h rows, block row
    k of (k + 1) h columns, as ``HalfSlots`` allocates them, shared by
    :func:`block_owners`), and the fraction of a new unknown's u entries it looks up (a new
    unknown in block row j: the h entries of each of its block rows k > j, and, where block
    row j is its own, the (j + 1) h of its row; over j uniform, (2k + 1) h / K per block row
    k)."""
    k = -(-u // height)
    if k == 0:
        return 0.0, 0.0
    owners = np.array(block_owners(k, P))
    j = np.arange(k)
    area = np.bincount(owners, weights=j + 1, minlength=P)
    entries = np.bincount(owners, weights=2 * j + 1, minlength=P)
    return 8.0 * height**2 * float(area.max()), float(entries.max()) / k**2


def gu_bytes(u: int, height: int, P: int = 1) -> float:
    """Bytes of the largest rank's share of Gu (:func:`gu_shares`; one rank: all of it)."""
    return gu_shares(u, height, P)[0]


def grid_rows(P: int) -> int:
    """The rows of ranks of ScaLAPACK's grid on P ranks (:class:`fdsusp.fem.solvers.
    scalapack.Grid`'s default: the most, at most sqrt(P), that divide P)."""
    return max(r for r in range(1, int(np.sqrt(P)) + 1) if P % r == 0)


def dense_bytes(c: dict, P: int, height: int) -> tuple[float, float]:
    """(tables + dense arrays, tables) bytes a rank of the counts c on P ranks, in the
    steps: the tables K# (its columns y <= H/2; on P > 1 the rank's share of them, dealt
    round the ranks) and V (whole on every rank), Gu (its lower block triangle in
    block rows of ``height``; on P > 1 the largest rank's block rows, :func:`gu_bytes`), and
    at the peak: on one rank S (8 m^2) and its single factor; on P > 1, a bound: the rank's
    sum X of its block rows' terms (8 na^2, whole on every rank) while it is reduced to the
    ranks' block rows of A's upper triangle a block row a message (``Lower.upper_rows``),
    and the factor's arrays (A's block rows in double, 4 na^2 / P, the factor in single,
    4 na^2 / P, and on a grid of more than one row of ranks psgemr2d's copy, 4 na^2 / P),
    which do not all live at once; the small blocks C, W (and T)."""
    n, m, na, nb, u, R = c["n"], c["m"], c["na"], c["nb"], c["u"], c["R"]
    columns = 4 * (n + 1)                              # of K#, each 2n (2n + 1) 2 numbers
    tables = 8.0 * (-(-columns // P) * 4 * n * (2 * n + 1) + 2 * (2 * n + 1) ** 2 * R)
    if P == 1:
        dense = gu_bytes(u, height) + 8 * m * m + 4 * na * na + 8 * na * nb + 8 * m * R
    else:
        dense = (gu_bytes(u, height, P) + 8 * na * na + (12 if grid_rows(P) > 1 else 8)
                 * na * na / P
                 + 8 * (2 * na * nb + nb * nb) + 8 * m * R)
    return tables + dense, tables


def predict(c: dict, k: int, P: int, K: dict, net: dict) -> dict:
    """Seconds per step by part and GB per rank, the counts c of k disks on P ranks (module
    docstring; the formulas are in docs/studies/performance.md)."""
    n, m, na, nb, u, nnz, R = (c[x] for x in ("n", "m", "na", "nb", "u", "nnz", "R"))
    co = K["coef"]
    new = K["cal"]["nu"] * u
    solves, refine = K["cal"]["solves"], K["cal"]["refine"]
    alpha, beta = net["latency"], 1.0 / net["bandwidth"]
    lg = np.log2(P) if P > 1 else 0.0
    per_entry = lookup_per_entry(co, n)
    if P == 1:
        lookups = per_entry * new * u
        form = co["form_half"] * nnz * (u + m) / 2 + co["form_rank"] * m * m * (R + 1)
        factor = co["factor"] * (na ** 3 / 3 + na * na * nb)
        solve = solves * (1 + refine) * co["refine"] * m * m
    else:
        ps = K["ps"]
        lookups = per_entry * new * u * gu_shares(u, K["height"], P)[1]   # its block rows
        # its block rows' terms, X zeroed and the upper block rows of X + X^T over na^2 on
        # every rank, the reduces to the ranks' block rows (a block row each; their sums),
        # the rank-|R| term of its block rows
        blocks = na / 64                                         # ScaLAPACK's block size
        form = (co["form_half"] * nnz * (u + m) / 2 / P + co["form_rank"] * m * na * R / P
                / 2 + co["symmetrise"] * na * na * (1 + (P - 1) / (2 * P))
                + alpha * blocks * lg + beta * 4 * na * na * (P - 1) / P)
        gemr2d = beta * 4 * na * na / P + alpha * (P - 1) if grid_rows(P) > 1 else 0.0
        factor = ((ps["potrf"] * na ** 3 / 3 + ps["W"] * na * na * nb
                   + ps["rest"] * na * na) / P
                  + beta * 4 * na * na * (1 + lg / 4) / np.sqrt(P) + alpha * blocks * (6 + lg)
                  + gemr2d                                       # block rows to a 2-D grid
                  + 2 * alpha * blocks * (1 + lg) + beta * 16 * na * nb + alpha * lg)   # W
        step = ((ps["rhs1"] * na * na + ps["apply"] * m * m) / P
                + 2 * alpha * blocks * (1 + lg)                  # two triangular solves
                + 2 * alpha * lg + beta * 8 * (2 * na + m))       # y summed, S x gathered
        solve = solves * (1 + refine) * step
    cal = K["cal"]
    rest_k = cal["rest"][1] * k + cal["rest"][2] * k * k      # the disks' part of the rest
    mesh = (solves * cal["K0"] * n * n * np.log(n) + cal["dg"] * n * n
            + cal["rest"][0] * n * n + rest_k) / P
    total, tables = dense_bytes(c, P, K["height"])
    whole = dense_bytes(c, 1, K["height"])[1]        # the set-up makes all of K# on every rank
    base = cal["base"][0] * n * n * np.log(n) / P + cal["base"][1]
    d = cal.get("direct", [0.0, 0.0])
    return {"disks": k, "n": n, "ranks": P, "rows": m, "used": u, "lookups_s": lookups,
            "form_s": form, "factor_s": factor, "solve_s": solve, "mesh_s": mesh,
            "step_s": lookups + form + factor + solve + mesh,
            "direct_s": (d[0] * n ** 3 + d[1] * n * n + rest_k) / P,
            "memory_gb": (max(total, whole) + base) / GB, "tables_gb": tables / GB,
            "dense_gb": (total - tables) / GB}


def measured_counts(r: dict) -> dict:
    return {x: r[x] for x in ("n", "m", "na", "nb", "u", "nnz", "R")}


def plot(rows: list[dict], checks: list[tuple[dict, dict]], png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.6))
    meshes = sorted({r["n"] for r in rows})
    disks = sorted({r["disks"] for r in rows})
    for r0 in ({"n": n, "disks": k} for n in meshes for k in disks):
        sel = [r for r in rows if r["n"] == r0["n"] and r["disks"] == r0["disks"]]
        style = {"color": f"C{disks.index(r0['disks'])}",
                 "ls": ("-", "--", ":")[meshes.index(r0["n"]) % 3], "marker": "o", "ms": 3}
        P = [r["ranks"] for r in sel]
        ax[0].plot(P, [r["step_s"] for r in sel], label=f"{r0['disks']} disks, n = {r0['n']}",
                   **style)
        ax[1].plot(P, [r["memory_gb"] for r in sel], **style)
    for n in meshes:
        sel = [r for r in rows if r["n"] == n and r["disks"] == disks[0]]
        ax[0].plot([r["ranks"] for r in sel], [r["direct_s"] for r in sel], color="k",
                   ls=("-", "--", ":")[meshes.index(n) % 3], lw=0.8,
                   label=f"direct, {disks[0]} disks, n = {n} (ideal over the ranks)")
    for a, y in zip(ax[:2], ("predicted seconds per step", "predicted GB per rank")):
        a.set_xlabel("ranks")
        a.set_ylabel(y)
        a.set_xscale("log", base=2)
        a.set_yscale("log")
        ticks = sorted({r["ranks"] for r in rows})
        a.set_xticks(ticks, [str(t) for t in ticks])
        a.grid(True, which="both", alpha=0.3)
    ax[0].legend(fontsize=6, ncol=2)
    for meas, pred in checks:
        mk = "o" if meas["ranks"] == 1 else "s"
        ax[2].loglog(pred["step_s"], meas["step"], mk, color=f"C{meas['ranks'] - 1}")
        ax[2].annotate(f"{meas['disks']}:{meas['n']}:{meas['ranks']}",
                       (pred["step_s"], meas["step"]), fontsize=6)
    if checks:
        lo = min(min(p["step_s"], m["step"]) for m, p in checks) / 1.5
        hi = max(max(p["step_s"], m["step"]) for m, p in checks) * 1.5
        ax[2].plot([lo, hi], [lo, hi], "k-", lw=0.8)
    ax[2].set_xlabel("predicted s per step")
    ax[2].set_ylabel("measured s per step (o: 1 rank, s: 2 ranks)")
    ax[2].grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


# -- far blocks -------------------------------------------------------------------------------

def far_rank(disks: int, n: int, phi: float, seed: int, tols=(1e-4, 1e-6, 1e-8, 1e-10)) -> None:
    """The numerical rank of blocks of S between groups of rings: the disks split by their
    centre's x into four quarters of the cell; the ring rows of the quarter [0, 1/4) against
    its neighbour [1/4, 1/2) and against the opposite [1/2, 3/4) (S after the first solve)."""
    from mpi4py import MPI

    from fdsusp.parameters import Parameters
    from fdsusp.run.simulation import Simulation

    conf = configuration(disks, phi, seed)
    P = Parameters.of(n=n, dt=0.25 / n, disks=conf, solver="invariant", strain=0.25 / n,
                      output="/dev/null")
    sim = Simulation(P, MPI.COMM_WORLD)
    s = sim.flow.solver
    next(sim.rows())
    S = -s.product(s.Bc, s.Gu.M)
    points = np.asarray(sim.bodies.points)
    first = s.m - 2 * int(points.sum()) - 3 * len(points)          # the first ring row
    disk_of = np.full(s.m, -1)
    disk_of[first:first + 2 * points.sum()] = np.repeat(np.arange(len(points)), 2 * points)
    row_disk = disk_of[s.moving]
    quarter = np.floor(4 * np.asarray(sim.bodies.centers)[:, 0] % 4).astype(int)
    rows = [np.flatnonzero((row_disk >= 0) & (quarter[np.maximum(row_disk, 0)] == q))
            for q in range(4)]
    scale = np.linalg.norm(S, 2)
    print(f"S: {len(S)} rows, |S|_2 = {scale:.3e}; disks per quarter "
          f"{[int(np.sum(quarter == q)) for q in range(4)]}")
    print(f"{'block':>22} {'size':>11} {'|block|/|S|':>11} "
          + " ".join(f"{'rank ' + format(t, '.0e'):>11}" for t in tols))
    for name, a, b in (("diagonal [0,1/4)", 0, 0), ("near [0,1/4)-[1/4,1/2)", 0, 1),
                       ("far [0,1/4)-[1/2,3/4)", 0, 2)):
        sv = np.linalg.svd(S[np.ix_(rows[a], rows[b])], compute_uv=False)
        ranks = [int(np.sum(sv > t * scale)) for t in tols]
        print(f"{name:>22} {len(rows[a]):5d}x{len(rows[b]):<5d} {sv[0] / scale:11.3e} "
              + " ".join(f"{x:11d}" for x in ranks), flush=True)
    sim.close()


# -- main -------------------------------------------------------------------------------------

def main(argv=None) -> int:
    sys.path.insert(0, str(HERE))
    from options import at_least

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--toy", action="store_true",
                    help="toy sizes throughout (seconds; for the tests)")
    ap.add_argument("--calibrate", type=case, nargs="+", default=None, metavar="DISKS:N",
                    help="runs the mesh parts are fitted on (6:25 24:25 48:25 6:50 12:50)")
    ap.add_argument("--check", type=case, nargs="*", default=None, metavar="DISKS:N[:RANKS]",
                    help="runs checked against the model (24:50 48:50 96:50 24:100 48:100 "
                         "24:50:2 48:50:2 48:100:2; on 2-4 ranks S over the ranks)")
    ap.add_argument("--steps", type=at_least(1), default=5, help="timed steps a run (5)")
    ap.add_argument("--phi", type=at_least(0.01, float, 0.5), default=0.3,
                    help="area fraction (0.3)")
    ap.add_argument("--seed", type=at_least(0), default=1, help="configuration seed (1)")
    ap.add_argument("--latency", type=at_least(0.0, float), default=2e-6,
                    help="network latency assumed a message, s (2e-6)")
    ap.add_argument("--bandwidth", type=at_least(1e6, float), default=1e10,
                    help="network bandwidth assumed a rank, bytes/s (1e10)")
    ap.add_argument("--csv", default=str(ROOT / "docs" / "cost_model.csv"),
                    help="the predicted table (docs/cost_model.csv)")
    ap.add_argument("--figure", default=str(ROOT / "docs" / "figures" / "cost_model.png"),
                    help="its figure (docs/figures/cost_model.png)")
    ap.add_argument("--far-rank", type=case, default=None, metavar="DISKS:N",
                    help="only the numerical rank of S's far blocks (e.g. 48:50)")
    ap.add_argument("--save", default=None, metavar="FILE",
                    help="write every measurement to this JSON file")
    ap.add_argument("--load", default=None, metavar="FILE",
                    help="measure nothing: the model from a JSON file of --save")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--scalapack-child", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        child(json.loads(a.child))
        return 0
    if a.scalapack_child:
        res = scalapack_kernels(json.loads(a.scalapack_child))
        from mpi4py import MPI
        if MPI.COMM_WORLD.rank == 0:
            print(json.dumps(res), flush=True)
        return 0
    if a.far_rank:
        far_rank(a.far_rank[0], a.far_rank[1], a.phi, a.seed)
        return 0
    for name in ("csv", "figure") + (("save",) if a.save else ()):
        folder = Path(getattr(a, name)).resolve().parent
        if not folder.is_dir():
            ap.error(f"--{name} {getattr(a, name)}: no folder {folder}")
    if a.calibrate and len({n for _, n, _ in a.calibrate}) < 2:
        ap.error("--calibrate: give runs at two meshes at least (the n^2 log n fits)")
    if a.load:
        try:
            M = json.loads(Path(a.load).read_text())
        except (OSError, ValueError) as err:
            ap.error(f"--load {a.load}: {err}")
        if "height" not in M:
            ap.error(f"--load {a.load}: measured by an older cost_model.py (Gu held whole); "
                     "measure again")
        if "ps_runs" not in M:
            ap.error(f"--load {a.load}: measured by an older cost_model.py (ScaLAPACK in "
                     "double through PETSc); measure again")
    else:
        M = measure(a)
        if "error" in M:
            print(M["error"], file=sys.stderr)
            return 1
        if a.save:
            Path(a.save).write_text(json.dumps(M))
    report(M, a)
    return 0


def measure(a) -> dict:
    """Every measurement of the model: the kernels, the calibration runs and the checked
    runs (the JSON of ``--save``)."""
    toy = a.toy
    cal_cases = a.calibrate or ([(2, 8, 1), (4, 8, 1), (2, 12, 1)] if toy else
                                [(6, 25, 1), (24, 25, 1), (48, 25, 1), (6, 50, 1), (12, 50, 1)])
    check_cases = a.check if a.check is not None else (
        [(3, 10, 1), (3, 10, 2)] if toy else
        [(24, 50, 1), (48, 50, 1), (96, 50, 1), (24, 100, 1), (48, 100, 1), (24, 50, 2),
         (48, 50, 2), (48, 100, 2)])
    from fdsusp.fem.solvers.invariant import InvariantSolver

    print(f"kernels (load {os.getloadavg()[0]:.1f}):", flush=True)
    M = kernels(sizes=[60, 120] if toy else [500, 1000, 2000],
                meshes=[6, 8] if toy else [25, 50, 100],
                forms=[(2, 8), (4, 8)] if toy else [(12, 25), (24, 50), (48, 50), (48, 100)],
                symmetrise=[60, 120] if toy else [1000, 2000, 4000], phi=a.phi,
                seed=a.seed, repeat=1 if toy else 3)
    M["height"] = InvariantSolver.height
    M["ps_runs"] = []
    for ranks in (1, 2):
        res = scalapack_run([60, 120] if toy else [500, 1000, 2000, 3000], ranks)
        if isinstance(res, dict):
            return {"error": f"ScaLAPACK on {ranks} ranks: {res['error']}"}
        M["ps_runs"] += res
        for p in res:
            print(f"  ScaLAPACK on {ranks} rank(s), m {p['m']} ({p['kind']}): factor "
                  f"{p['factor']:.4f} s (pspotrf {p['potrf']:.4f} s, W {p['W']:.4f} s), a "
                  f"refined solve {p['solve']:.4f} s ({p['steps']} steps; one right-hand "
                  f"side {p['rhs1']:.5f} s)", flush=True)
    spec = {"phi": a.phi, "seed": a.seed, "steps": a.steps}
    print("calibration runs:", flush=True)
    M["cal_runs"], M["direct_runs"], M["check_runs"] = [], [], []
    for k, n, _ in cal_cases:
        res = run({**spec, "disks": k, "n": n, "solver": "invariant"})
        if "error" in res:
            return {"error": f"calibration run {k}:{n}: {res['error']}"}
        M["cal_runs"].append(res)
        print(f"  {k}:{n} invariant: step {res['step']:.4f} s (load {res['load']:.1f})",
              flush=True)
    for n in sorted({n for _, n, _ in cal_cases} | (set() if toy else {100})):
        res = run({**spec, "disks": 2 if toy else 6, "n": n, "solver": "direct"})
        if "error" not in res:
            M["direct_runs"].append(res)
            print(f"  {res['disks']}:{n} direct: step {res['step']:.4f} s", flush=True)
    print("checked runs:", flush=True)
    for k, n, ranks in check_cases:
        res = run({**spec, "disks": k, "n": n, "solver": "invariant"}, ranks)
        if "error" in res:
            print(f"  {k}:{n}:{ranks}: {res['error']}", flush=True)
            continue
        M["check_runs"].append(res)
        print(f"  {k}:{n}:{ranks}: step {res['step']:.4f} s (load {res['load']:.1f})",
              flush=True)
    return M


def report(M: dict, a) -> None:
    """The model from the measurements M: the check (measured / predicted), the predicted
    table (``--csv``) and the figure (``--figure``)."""
    K = {"coef": coefficients(M["samples"]), "height": M["height"],
         "cal": calibrate(M["cal_runs"], M["direct_runs"], M["height"]),
         "ps": scalapack_coefficients(M["ps_runs"])}
    net = {"latency": a.latency, "bandwidth": a.bandwidth}
    print("check, measured / predicted (the counts as measured):", flush=True)
    head = ("case", "lookups", "form_S", "factor", "solve", "mesh", "step", "GB/rank", "load",
            "cpu")
    print(" ".join(f"{h:>9}" for h in head), flush=True)
    checks = []
    keys = ("lookups_s", "form_s", "factor_s", "solve_s", "mesh_s", "step_s", "memory_gb")
    for res in M["check_runs"]:
        k, n, ranks = res["disks"], res["n"], res["ranks"]
        pred = predict(measured_counts(res), k, ranks, K, net)
        checks.append((res, pred))
        meas = (res["lookups"], res["form_S"], res["factor"], res["S_solve"],
                res["K0_solve"] + res["dg"] + res["rest"], res["step"], res["peak_gb"])
        print(f"{f'{k}:{n}:{ranks}':>9} " + " ".join(f"{x / max(pred[y], 1e-12):9.2f}"
                                                    for x, y in zip(meas, keys))
              + f" {res['load']:9.1f} {res['cpu']:9.2f}", flush=True)
        print(f"{'':>9}  measured: " + " ".join(f"{x:.4g}" for x in meas)
              + "; predicted: " + " ".join(f"{pred[y]:.4g}" for y in keys), flush=True)
        geo = counts(configuration(k, a.phi, a.seed), n, K["cal"]["mortar"])
        gu = (f"; Gu {res['gu_gb']:.3f} GB a rank "
              f"({gu_bytes(res['u'], K['height'], ranks) / GB:.3f})")
        print(f"{'':>9}  counts m {res['m']} (geometric {geo['m']:.0f}), u {res['u']} "
              f"({geo['u']}), nnz {res['nnz']} ({geo['nnz']:.0f}){gu}; {res['report']}",
              flush=True)
    rows = []
    for k in ([2, 4] if a.toy else DISKS):
        conf = configuration(k, a.phi, a.seed)
        for n in ([8, 12] if a.toy else MESHES):
            c = {**counts(conf, n, K["cal"]["mortar"]), "n": n}
            rows += [predict(c, k, P, K, net) for P in ((1, 2) if a.toy else RANKS)]
    with open(a.csv, "w", newline="") as f:
        w = csv.DictWriter(f, FIELDS)
        w.writeheader()
        for row in rows:
            w.writerow({x: (f"{row[x]:.4g}" if isinstance(row[x], float) else row[x])
                        for x in FIELDS})
    print("predicted (s per step, GB per rank):", flush=True)
    print(" ".join(f"{h:>9}" for h in FIELDS), flush=True)
    for row in rows:
        print(" ".join(f"{row[x]:9.4g}" if isinstance(row[x], float) else f"{row[x]:>9}"
                       for x in FIELDS), flush=True)
    plot(rows, checks, Path(a.figure))
    print(f"coefficients: {json.dumps(K['coef'])}\ncalibration: {json.dumps(K['cal'])}\n"
          f"ScaLAPACK: {json.dumps(K['ps'])}\nwrote {a.csv} and {a.figure}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
