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

__all__ = ["AUTO", "AUTO_RULE", "SOLVERS", "CacheFull", "Solver", "default_solver",
           "memory_budget", "solver_class"]

#: The saddle solvers: factor once and solve through the Schur complement of the moving rows,
#: K0^-1 cached by columns (:mod:`fdsusp.fem.solvers.schur`) or looked up from the cell's invariance
#: under shifts (:mod:`fdsusp.fem.solvers.invariant`), or factor the whole system at every step, the
#: reference (:mod:`fdsusp.fem.solvers.direct`).
SOLVERS = {"schur": "fdsusp.fem.solvers.schur:SchurSolver",
           "invariant": "fdsusp.fem.solvers.invariant:InvariantSolver",
           "direct": "fdsusp.fem.solvers.direct:SaddleSolver"}


#: The name that lets :func:`default_solver` choose (the parameters' default).
AUTO = "auto"

#: Bodies beyond which the direct solver is the default: at 96 disks a step of the Schur
#: solvers costs as much as the direct one's, at several times its memory (issue 32).
MANY_BODIES = 64

#: Bytes a rank of the invariant solver holds for its tables, per n^3: K# (512 n^3) and U,
#: U W, V (3 x 192 n^3); 1.1 GB at n = 100.
TABLE_BYTES = 1100

#: The rule of :func:`default_solver`, as ``--help`` and the guide state it.
AUTO_RULE = (f"auto takes invariant if its tables ({TABLE_BYTES} n^3 bytes a rank) "
             "fit the cache budget (a quarter of the memory shared by the ranks, or "
             f"FDSUSP_SCHUR_GB a rank), else schur; direct beyond {MANY_BODIES} bodies")


def default_solver(bodies: int, n: int, ranks: int, budget: float | None = None) -> str:
    """The solver :data:`AUTO` stands for (:data:`AUTO_RULE`), the one measured fastest: with
    up to 48 disks the invariant solver's step is the fastest or within 2 % of it (at n = 50
    and 100, one and two ranks: docs/studies/performance.md) and its set-up 3-5 times
    shorter than the schur solver's; at 96 disks no solver is faster than the direct one,
    which holds a fifth of the memory.

    Args:
        bodies: The number of bodies of the run.
        n: Cells per side.
        ranks: The number of ranks.
        budget: Bytes a rank may give the cache (default :func:`memory_budget`).
    """
    if bodies > MANY_BODIES:
        return "direct"
    budget = memory_budget(ranks) if budget is None else budget
    return "invariant" if TABLE_BYTES * n**3 <= budget else "schur"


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
