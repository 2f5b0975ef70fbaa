"""The saddle solvers of (44) by name, and the interface each one has.

A solver is one class in one file, entered here in :data:`SOLVERS` as "module:Class"; it is
imported only when a run asks for it, so this module (and the parameters that name a solver)
loads neither PETSc nor DOLFINx. The class gives:

- ``__init__(K, comm, B_fixed, options)``: K the assembled (u, p, e) block matrix, B_fixed
  the constraint rows that never change (lambda_h and the reference velocity), options the
  extra PETSc options of the run (``--petsc-option KEY=VALUE``, prefix ``fdsusp_saddle_``);
  a class with ``needs_flow = True`` also gets ``flow=`` the :class:`fdsusp.fem.flow.Flow`;
- ``set_rows(B, D, fixed, band)``: the constraint rows of this step (:class:`Solver`);
- ``solve(b, g)``: (this rank's owned x, all multipliers);
- ``state()``, ``shared_state()``, ``restore(arrays)``: what a checkpoint keeps of it;
- ``report()``: a line of statistics for the end of a run, or None;
- ``destroy()``: free its PETSc objects.
"""

from __future__ import annotations

import importlib
import os

__all__ = ["AUTO", "AUTO_RULE", "SOLVERS", "SPLIT_BLOCK", "CacheFull", "Solver", "default_solver",
           "memory_budget", "solver_class"]

#: The saddle solvers: factor once and solve through the Schur complement of the moving rows,
#: K0^-1 cached by columns (:mod:`fdsusp.fem.solvers.schur`) or looked up from the cell's invariance
#: under shifts (:mod:`fdsusp.fem.solvers.invariant`; "invariant-split" with the dense work shared
#: over the ranks), or factor the whole system at every step, the reference
#: (:mod:`fdsusp.fem.solvers.direct`).
SOLVERS = {"schur": "fdsusp.fem.solvers.schur:SchurSolver",
           "invariant": "fdsusp.fem.solvers.invariant:InvariantSolver",
           "invariant-split": "fdsusp.fem.solvers.invariant:SplitInvariantSolver",
           "direct": "fdsusp.fem.solvers.direct:SaddleSolver"}


#: The name that lets :func:`default_solver` choose (the parameters' default).
AUTO = "auto"

#: Bytes a rank of the invariant solver holds for its tables, per n^3: K# (256 n^3, its lower
#: half) and the set-up's solves (0.45 GB in all measured at n = 100); 0.5 GB at n = 100.
TABLE_BYTES = 500

#: The fewest unknowns the moving rows touched per body and cell side, measured at phi = 0.3:
#: 2.7 at 96 disks and n = 50 (rings share unknowns) to 5.4 at 24 disks; the cached block of
#: K0^-1 on them takes at least 8 (2.7 n bodies)^2 bytes.
BODY_UNKNOWNS = 2.7

#: Bytes of the block of K0^-1 the bodies touch (8 (2.7 n bodies)^2) from which, on several
#: ranks, the invariant solver's dense work is shared over them: measured on two ranks, at 48
#: disks, n = 50 and 24 disks, n = 100 (0.34 GB) 1.23 and 1.35 times the speed of S whole on
#: every rank, at 24 disks, n = 50 (0.08 GB) 0.89 times (benchmarks/schur_floor.py --ranks 2).
SPLIT_BLOCK = 0.2e9

#: The rule of :func:`default_solver`, as ``--help`` and the guide state it.
AUTO_RULE = ("auto takes, with bodies, invariant if its tables "
             f"({TABLE_BYTES} n^3 bytes a rank) and its share of the block of K0^-1 the "
             f"bodies touch (at least 8 ({BODY_UNKNOWNS} n "
             "bodies)^2 bytes: the lower half every rank keeps) fit the "
             "cache budget (a quarter of the memory "
             "shared by the ranks, or FDSUSP_SCHUR_GB a rank), on several ranks as "
             f"invariant-split once the block is {SPLIT_BLOCK / 1e9:g} GB or more, or where "
             "only a rank's share of that half fits; else schur if the block fits whole, "
             "else direct; without bodies schur")


def default_solver(bodies: int, n: int, ranks: int, budget: float | None = None) -> str:
    """The solver :data:`AUTO` stands for (:data:`AUTO_RULE`), the one measured fastest where
    it fits: with 1-96 disks the invariant solver's step is the fastest or within 2 % of it
    (n = 50 and 100, one and two ranks: docs/studies/performance.md; at 96 disks and n = 50
    2.99 s against the direct solver's 3.87 s, issue 32), its set-up 3-5 times shorter than
    the schur solver's. Where the cache would not fit, a run would go on with the direct
    solver after the set-up: so direct at once. Without bodies (only the mortar rows move)
    both Schur solvers do the same work a step, and the invariant one's tables only cost:
    3 times the set-up and 2.6 times the memory of the schur solver at n = 100 (120 s and
    2.7 GB against 42 s and 1.0 GB, benchmarks/solvers.py --disks 0). On several ranks
    "invariant-split" from :data:`SPLIT_BLOCK` on (at 48 disks and n = 100 on two ranks 1.4
    times the speed of S whole on every rank, 1.3-1.6 times that of one rank), and where
    the invariant solver's half of the block does not fit a rank but its share does.

    Args:
        bodies: The number of bodies of the run.
        n: Cells per side.
        ranks: The number of ranks.
        budget: Bytes a rank may give the cache (default :func:`memory_budget`).
    """
    budget = memory_budget(ranks) if budget is None else budget
    block = 8.0 * (BODY_UNKNOWNS * n * bodies)**2
    half = block / 2                         # each rank keeps its lower block triangle
    split = ranks > 1 and block >= SPLIT_BLOCK
    if bodies and TABLE_BYTES * n**3 + half <= budget:
        return "invariant-split" if split else "invariant"
    if bodies and ranks > 1 and TABLE_BYTES * n**3 + half / ranks <= budget:
        return "invariant-split"             # its share fits where the whole half does not
    return "schur" if block <= budget else "direct"


def memory_budget(ranks: int) -> float:
    """Bytes the cache of K0^-1 may take on each rank: ``FDSUSP_SCHUR_GB`` (GB per rank) if
    set, else a quarter of the machine's memory shared by the ``ranks``."""
    gb = os.environ.get("FDSUSP_SCHUR_GB")
    if gb is not None:
        return float(gb) * 1e9
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 4 / ranks


class CacheFull(MemoryError):
    """A solver would outgrow its memory budget: the run goes on with the direct solver."""


class Solver:
    """The interface of a saddle solver (see the module docstring); the defaults keep no
    state and report nothing."""

    #: The name it is registered under.
    name = ""

    def set_rows(self, B, D=None, fixed=None, band=None) -> None:
        """Take the constraint rows of this step.

        Args:
            B: (m, N) all constraint rows, in monolithic numbering.
            D: (m, m) coupling among the multiplier-block unknowns, or None.
            fixed: Positions in B of the rows equal to ``B_fixed``.
            band: A callable giving unknowns the rows may touch soon (a cache may use it).
        """
        raise NotImplementedError

    def solve(self, b, g):
        """Solve with the rows of :meth:`set_rows`: b the K rows' right-hand side (a PETSc
        vector), g the constraint rows' (m,). Returns (x, multipliers): this rank's owned
        solution of the K rows, and all multipliers on every rank."""
        raise NotImplementedError

    def state(self) -> dict:
        """The arrays for a checkpoint (this rank's)."""
        return {}

    def shared_state(self) -> dict | None:
        """Large arrays for a checkpoint, kept once for all ranks, when they changed since the
        last call (None: unchanged, or none)."""
        return None

    def restore(self, arrays: dict) -> None:
        """Take the arrays of :meth:`state` and :meth:`shared_state`."""

    def report(self) -> str | None:
        """A line of statistics of the run so far, or None."""
        return None

    def destroy(self) -> None:
        """Free the PETSc objects (the solver cannot solve afterwards)."""


def solver_class(name: str) -> type:
    """The class of the solver registered as ``name``.

    Raises:
        ValueError: An unknown name (the known ones named).
    """
    if name not in SOLVERS:
        raise ValueError(f"solver = {name!r}: one of {', '.join(SOLVERS)}")
    module, cls = SOLVERS[name].split(":")
    return getattr(importlib.import_module(module), cls)
