"""The factorisation of the moving rows' Schur complement S by its sign structure, in single
precision refined against S in double.

Ordered with the rows that touch velocities first (the mortar, the rings) and the others (the
bodies' velocities, which only Dm couples) last,

    S = [ A    C ]     A = Dm[a, a] - Ba G Ba^T,   C = Dm[a, b],   Z = Dm[b, b].
        [ C^T  Z ]

G, the velocity block of K0^-1, is positive semi-definite (the energy of the constrained
Stokes problem: zero only on forces that the pressure and the fixed rows balance), so A is
negative definite when the moving rows are independent of those (the cell is regular), and
the Schur complement of A,

    T = Z - C^T A^-1 C = Z + W^T W,    W = L^-1 d C,    -d A d = L L^T  (d = |diag A|^-1/2),

is positive definite for rigid rings (Z = 0, C of full rank): S is indefinite, with exactly
as many positive eigenvalues as body unknowns (Haynsworth's inertia additivity). So S is
solved by the Cholesky factor L of the scaled -A (the scaling by its diagonal takes its
condition number from 2e6-3e7 to 5e3-6e4 at n = 25) and that of the small T, each solve
refined against S itself in double until the residual is at the bound of LAPACK's mixed
precision solvers (``dsposv``): max |S x - r| <= sqrt(m) eps |S|_inf max |x|. L is
computed in single precision (half the time of double, a quarter of LU's) unless the
refinement does not converge or single precision finds A not definite: then in double, and
if A is not definite even there, S is factored by LU.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack

__all__ = ["SchurFactor", "refine"]

EPS = np.finfo(np.float64).eps


def refine(r: np.ndarray, approx: Callable[[np.ndarray], np.ndarray],
           apply: Callable[[np.ndarray], np.ndarray], iterations: int):
    """x = S^-1 r by ``approx`` (an approximate S^-1), refined against ``apply`` (S itself)
    until the residual no longer halves or x no longer changes, at most ``iterations``
    steps. Returns (x, max |r - S x|, the steps taken)."""
    x = approx(r)
    res = r - apply(x)
    size = np.abs(res).max()
    k = 0
    while k < iterations:
        k += 1
        dx = approx(res)
        y = x + dx
        res_y = r - apply(y)
        size_y = np.abs(res_y).max()
        halved = size_y < 0.5 * size
        if size_y < size:
            x, res, size = y, res_y, size_y
        if not halved or np.abs(dx).max() <= EPS * np.abs(x).max():
            break
    return x, size, k


class SchurFactor:
    """The factors of S (module docstring) and solves with them.

    Args:
        S: (m, m) the Schur complement, the rows touching velocities first (kept, not
            copied: the exact operator of the refinement).
        bodies: The number of trailing rows that touch no velocity (Z's size).
        single: Factor A in single precision first.
        iterations: Refinement steps at most before the factors are computed again in a
            higher precision.
    """

    def __init__(self, S: np.ndarray, bodies: int = 0, single: bool = True,
                 iterations: int = 30):
        self.S, self.m, self.nb = S, len(S), bodies
        self.na = self.m - bodies
        self.iterations = iterations
        self.bound = np.sqrt(self.m) * EPS * lapack.dlange("1", S.T)   # |S|_inf
        #: the refinement steps of each solve, and the precision of the factors
        self.steps: list[int] = []
        self.kind = ""
        self._factor(np.float32 if single else np.float64)

    def _factor(self, dtype) -> None:
        """L and T (or LU of S if A is not negative definite) in ``dtype``."""
        na, S = self.na, self.S
        A = S[:na, :na]
        diag = -np.diagonal(A).copy()
        if not (diag > 0).all():
            return self._lu()
        d = 1.0 / np.sqrt(diag)
        L = np.empty((na, na), dtype=dtype, order="F")
        L[...] = A.T                                    # -d A d, in Fortran order
        dp = d.astype(dtype)
        L *= -dp[:, None]
        L *= dp[None, :]
        potrf, self.trtrs = lapack.get_lapack_funcs(("potrf", "trtrs"), (L,))
        L, info = potrf(L, lower=1, clean=0, overwrite_a=1)
        if info != 0:
            return self._factor(np.float64) if dtype == np.float32 else self._lu()
        self.L, self.d, self.dtype = L, d, dtype
        self.kind = "single" if dtype == np.float32 else "double"
        if self.nb:
            dC = np.asfortranarray(d[:, None] * S[:na, na:], dtype=dtype)
            self.W = self.trtrs(L, dC, lower=1)[0].astype(np.float64)
            T = S[na:, na:] + self.W.T @ self.W
            try:
                self.T = ("cho", sla.cho_factor(T, lower=True))
            except np.linalg.LinAlgError:
                self.T = ("lu", sla.lu_factor(T))

    def destroy(self) -> None:
        """Nothing to free (as :meth:`fdsusp.fem.solvers.scalapack.ScalapackFactor.destroy`)."""

    def _lu(self) -> None:
        self.kind, self.lu = "lu", sla.lu_factor(self.S)

    def _approx(self, r: np.ndarray) -> np.ndarray:
        """S^-1 r through the factors (in their precision)."""
        na, L, p = self.na, self.L, self.dtype
        y = self.trtrs(L, (self.d * r[:na]).astype(p), lower=1)[0].astype(np.float64)
        x = np.empty(self.m)
        if self.nb:
            how, f = self.T
            rhs = r[na:] + self.W.T @ y
            x[na:] = sla.cho_solve(f, rhs) if how == "cho" else sla.lu_solve(f, rhs)
            y -= self.W @ x[na:]
        x[:na] = self.trtrs(L, y.astype(p), lower=1, trans=1)[0]
        x[:na] *= -self.d
        return x

    def solve(self, r: np.ndarray) -> np.ndarray:
        """S^-1 r, refined (module docstring); by LU: LU's own."""
        if self.kind == "lu":
            self.steps.append(0)
            return sla.lu_solve(self.lu, r)
        x, size, k = refine(r, self._approx, lambda x: self.S @ x, self.iterations)
        if size <= self.bound * np.abs(x).max():
            self.steps.append(k)
            return x
        if self.kind == "single":                      # not converging: double factors
            self._factor(np.float64)
            return self.solve(r)
        self.steps.append(k)                           # as good as double can do
        return x
