"""The moving rows' Schur complement S factored over the ranks, by ScaLAPACK through PETSc's
MATSCALAPACK (double precision: PETSc here has double scalars only).

S has the sign structure of :mod:`fdsusp.fem.solvers.schur_factor`,

    S = [ A    C ]     A (na, na) negative definite, C (na, nb), Z (nb, nb), nb small
        [ C^T  Z ]     (the bodies' unknowns, 3 a disk),

so the bulk of the work is the Cholesky factor of the scaled A^ = -d A d (d = |diag A|^-1/2),
which ScaLAPACK computes in its 2-D block-cyclic layout over the ranks; each rank sets only
its own contiguous rows of A (PETSc moves them into that layout). C and Z come from the
bodies' coupling alone and are small: every rank holds them, and the Schur complement of A,

    T = Z + c^T A^-1 c,   c = d C   (Y = A^-1 c by one distributed multi-right-hand-side solve),

is factored on every rank. A solve then is one distributed solve with A^:

    y = A^-1 (d r_a),   x_b = T^-1 (r_b + c^T y),   x_a = -d (y - Y x_b).

Each solve is refined against S in double (S x by each rank's rows of A): the elimination
through T alone leaves backward errors of 2e-13 at cond A = 1e4, 5e-8 at 1e9 (hand-built S).
Every rank gets the whole x, the same bit for bit. Where A^ is not definite (ScaLAPACK's
Cholesky fails), the rows are gathered and S goes to :class:`SchurFactor` on every rank.
"""

from __future__ import annotations

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np
import scipy.linalg as sla

from fdsusp.fem.solvers.schur_factor import SchurFactor, refine

__all__ = ["ScalapackFactor"]


class ScalapackFactor:
    """S factored over the ranks of ``comm`` (module docstring). Made in two stages: the
    distributed matrix first, whose rows ``lo:hi`` this rank then computes and hands to
    :meth:`factor`.

    Args:
        na: The rows of S that touch velocities (A's size).
        comm: The communicator.
        iterations: Refinement steps at most.
    """

    kind = "scalapack"

    def __init__(self, na: int, comm, iterations: int = 30):
        self.na, self.comm, self.iterations = na, comm, iterations
        self.M = PETSc.Mat().create(comm=comm)
        self.lo, self.hi = self.rows(na, comm)
        own = self.hi - self.lo
        self.M.setSizes([(own, na), (own, na)])
        self.M.setType("scalapack")
        self.M.setUp()
        assert self.M.getOwnershipRange() == (self.lo, self.hi)
        #: the refinement steps of each solve, as SchurFactor's
        self.steps: list[int] = []
        self.serial: SchurFactor | None = None

    @staticmethod
    def rows(na: int, comm) -> tuple[int, int]:
        """The rows lo:hi of A on this rank: equal blocks, the last rank's the rest (as
        MATSCALAPACK requires)."""
        block = -(-na // comm.size)
        lo = min(comm.rank * block, na)
        return lo, min(lo + block, na)

    def _gather(self, part: np.ndarray) -> np.ndarray:
        """The rows of all ranks, in order, on every rank (part: this rank's rows)."""
        parts = self.comm.allgather(part)
        return np.concatenate(parts, axis=0)

    def factor(self, A_rows: np.ndarray, C: np.ndarray, Z: np.ndarray) -> None:
        """Factor S.

        Args:
            A_rows: (hi - lo, na) this rank's rows of A.
            C: (na, nb) every rank's copy.
            Z: (nb, nb) every rank's copy.
        """
        na, lo, hi = self.na, self.lo, self.hi
        self.nb = C.shape[1]
        diag = -self._gather(A_rows[np.arange(hi - lo), np.arange(lo, hi)])
        ok = self.comm.allreduce(bool((diag > 0).all()), op=MPI.LAND)
        if ok:
            self.d = d = 1.0 / np.sqrt(diag)
            rows = np.arange(lo, hi, dtype=PETSc.IntType)
            self.M.setValues(rows, np.arange(na, dtype=PETSc.IntType),
                             -(d[lo:hi, None] * A_rows * d[None, :]))
            self.M.assemble()
            self.M.setOption(PETSc.Mat.Option.SYMMETRIC, True)
            try:
                self.M.factorCholesky(self.M.getOrdering("natural")[0])
            except PETSc.Error:
                ok = False
            ok = self.comm.allreduce(ok, op=MPI.LAND)
        if not ok:                                 # every rank then holds S and factors it
            S = np.block([[self._gather(A_rows), C], [C.T, Z]])
            self.serial = SchurFactor(S, self.nb)
            self.kind = "gathered"
            return
        self.A_rows, self.C, self.Z = A_rows, C, Z     # the exact operator, for refinement
        self.x = self.M.createVecRight()
        self.b = self.M.createVecLeft()
        if self.nb:
            self.c = d[:, None] * C
            self.Y = self._solve_columns(self.c)
            T = Z + self.c.T @ self.Y
            try:
                self.T = ("cho", sla.cho_factor(T, lower=True))
            except np.linalg.LinAlgError:
                self.T = ("lu", sla.lu_factor(T))

    def _solve_columns(self, R: np.ndarray) -> np.ndarray:
        """A^-1 R on every rank (R (na, k) on every rank), by one distributed solve."""
        lo, hi = self.lo, self.hi
        B = PETSc.Mat().createDense([(hi - lo, self.na), (PETSc.DECIDE, R.shape[1])],
                                    comm=self.comm)
        B.setUp()
        B.getDenseArray()[:] = R[lo:hi]
        B.assemble()
        Bs = B.convert("scalapack")
        Xs = Bs.duplicate()
        self.M.matSolve(Bs, Xs)
        X = Xs.convert("dense")
        out = self._gather(X.getDenseArray().copy())
        for mat in (B, Bs, Xs, X):
            mat.destroy()
        return out

    def _solve_A(self, r: np.ndarray) -> np.ndarray:
        """A^-1 r on every rank (r (na,) on every rank)."""
        self.b.getArray()[:] = r[self.lo:self.hi]
        self.M.solve(self.b, self.x)
        return self._gather(self.x.getArray().copy())

    def solve(self, r: np.ndarray) -> np.ndarray:
        """S^-1 r (r on every rank; the result too), refined against S in double as
        :class:`SchurFactor`'s solves are."""
        if self.serial is not None:
            x = self.serial.solve(r)
            self.steps.append(self.serial.steps[-1])
            return x
        x, _, k = refine(r, self._approx, self._apply, self.iterations)
        self.steps.append(k)
        return x

    def _apply(self, x: np.ndarray) -> np.ndarray:
        """S x (x on every rank; the result too), from this rank's rows of A."""
        na = self.na
        out = np.empty(len(x))
        out[:na] = self._gather(self.A_rows @ x[:na])
        if self.nb:
            out[:na] += self.C @ x[na:]
            out[na:] = self.C.T @ x[:na] + self.Z @ x[na:]
        return out

    def _approx(self, r: np.ndarray) -> np.ndarray:
        """S^-1 r through the factors."""
        na, d = self.na, self.d
        y = self._solve_A(d * r[:na])
        x = np.empty(len(r))
        if self.nb:
            how, f = self.T
            rhs = r[na:] + self.c.T @ y
            x[na:] = sla.cho_solve(f, rhs) if how == "cho" else sla.lu_solve(f, rhs)
            y -= self.Y @ x[na:]
        x[:na] = -d * y
        return x

    def destroy(self) -> None:
        """Free the PETSc objects."""
        for obj in (self.M, getattr(self, "x", None), getattr(self, "b", None)):
            if obj is not None:
                obj.destroy()
