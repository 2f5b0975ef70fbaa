"""The moving rows' Schur complement S factored over the ranks by ScaLAPACK, in single
precision refined against S in double, as :mod:`fdsusp.fem.solvers.schur_factor` does on one
rank.

S has the sign structure of :mod:`fdsusp.fem.solvers.schur_factor`,

    S = [ A    C ]     A (na, na) negative definite, C (na, nb), Z (nb, nb), nb small
        [ C^T  Z ]     (the bodies' unknowns, 3 a disk),

so the bulk of the work is the Cholesky factor of the scaled A^ = -d A d (d = |diag A|^-1/2),
which ScaLAPACK's ``p?potrf`` computes in its 2-D block-cyclic layout over a grid of the
ranks. Each rank hands over its own block rows of A's upper triangle, A[a:b, a:] for every
P-th block of rows (:meth:`ScalapackFactor.spans_of`), which are, A being symmetric, the lower
parts of its block columns in ScaLAPACK's (Fortran) order: on a grid of one row of ranks (2
and 3 ranks) they are the factor's own layout, on others ``p?gemr2d`` moves them into it.
C and Z come from the bodies' coupling alone
and are small: every rank holds them, and the Schur complement of A,

    T = Z + W^T W,   W = L^-1 c,   c = d C,   A^ = L L^T

(W by one distributed triangular solve with the nb right-hand sides), is factored on every
rank. A solve then is two distributed triangular solves with one right-hand side:

    z = L^-1 (d r_a),   x_b = T^-1 (r_b + W^T z),   x_a = -d L^-T (z - W x_b).

Each solve is refined against S in double (S x from each rank's rows of A) to the bound of
:class:`fdsusp.fem.solvers.schur_factor.SchurFactor`; where single precision does not reach it,
A^ is factored again in double. Every rank gets the whole x, the same bit for bit. Where A^ is
not definite (the Cholesky fails in double), the rows are gathered and S goes to
:class:`SchurFactor` on every rank.

ScaLAPACK is the library PETSc itself links (Debian's ``libscalapack-openmpi``), called
through ctypes (PETSc's MATSCALAPACK has double scalars only: 3.9 times the time of the
single-precision factor on one rank).
"""

from __future__ import annotations

import ctypes
import ctypes.util

from mpi4py import MPI
from petsc4py import PETSc  # noqa: F401  (loads PETSc, and with it ScaLAPACK)

import numpy as np
import scipy.linalg as sla

from fdsusp.fem.solvers.schur_factor import EPS, SchurFactor, refine

__all__ = ["Grid", "ScalapackFactor"]

_int = ctypes.c_int


def _library() -> ctypes.CDLL:
    """The ScaLAPACK library: the one this process has loaded (with PETSc), else found."""
    with open("/proc/self/maps") as maps:
        for line in maps:
            if "libscalapack" in line:
                return ctypes.CDLL(line.split()[-1])
    name = ctypes.util.find_library("scalapack-openmpi") or ctypes.util.find_library("scalapack")
    if name is None:
        raise RuntimeError("ScaLAPACK is not installed (Debian: libscalapack-openmpi2.2)")
    return ctypes.CDLL(name)


def _ref(v: int):
    return ctypes.byref(_int(v))


class Grid:
    """A BLACS process grid over ``comm`` (collective): ``rows`` x ``cols`` ranks in
    row-major order, and block-cyclic layouts on it; :meth:`exit` frees it.

    Args:
        comm: The communicator.
        rows: Process rows (``cols`` = comm.size / rows; default: the most, at most sqrt(P),
            that divide P).
    """

    def __init__(self, comm, rows: int | None = None):
        P = comm.size
        if rows is None:
            rows = max(r for r in range(1, int(np.sqrt(P)) + 1) if P % r == 0)
        self.lib = L = _library()
        L.numroc_.restype = _int
        self.rows, self.cols = rows, P // rows
        self.handle = L.Csys2blacs_handle(ctypes.c_void_p(MPI._handleof(comm)))
        self.ctxt = _int(self.handle)
        L.Cblacs_gridinit(ctypes.byref(self.ctxt), b"R", self.rows, self.cols)
        at = [_int() for _ in range(4)]
        L.Cblacs_gridinfo(self.ctxt, *(ctypes.byref(a) for a in at))
        self.myrow, self.mycol = at[2].value, at[3].value

    def exit(self) -> None:
        """Free the grid and BLACS's handle of the communicator (collective)."""
        if self.ctxt is not None:
            self.lib.Cblacs_gridexit(self.ctxt)
            self.lib.Cfree_blacs_system_handle(self.handle)
            self.ctxt = None

    def local(self, n: int, nb: int, along: str) -> np.ndarray:
        """The global indices, in order, of this rank's rows (``along`` "rows") or columns
        ("cols") of an n-long dimension in blocks of nb."""
        me, procs = (self.myrow, self.rows) if along == "rows" else (self.mycol, self.cols)
        k = self.lib.numroc_(_ref(n), _ref(nb), _ref(me), _ref(0), _ref(procs))
        i = np.arange(k)
        return (i // nb * procs + me) * nb + i % nb

    def descriptor(self, m: int, n: int, mb: int, nb: int):
        """ScaLAPACK's descriptor of an m x n matrix in mb x nb blocks on this grid."""
        desc, info = (_int * 9)(), _int()
        lld = max(1, len(self.local(m, mb, "rows")))
        self.lib.descinit_(desc, _ref(m), _ref(n), _ref(mb), _ref(nb), _ref(0), _ref(0),
                           ctypes.byref(self.ctxt), _ref(lld), ctypes.byref(info))
        assert info.value == 0, f"descinit: {info.value}"
        return desc


def _p(a: np.ndarray):
    return a.ctypes.data_as(ctypes.c_void_p)


class ScalapackFactor:
    """S factored over the ranks of ``comm`` (module docstring). This rank computes its block
    rows of A's upper triangle (:attr:`spans`) and hands them to :meth:`factor`.

    Args:
        na: The rows of S that touch velocities (A's size).
        comm: The communicator.
        iterations: Refinement steps at most.
        block: ScaLAPACK's block size (and that of the block rows).
        grids: (the 2-D grid, the 1 x P one) of ``comm`` to use (kept: the caller frees
            them); None: made here, freed by :meth:`destroy`.
    """

    kind = "scalapack"

    def __init__(self, na: int, comm, iterations: int = 30, block: int = 64,
                 grids: tuple[Grid, Grid] | None = None):
        self.na, self.comm, self.iterations, self.block = na, comm, iterations, block
        #: this rank's block rows a:b of A
        self.spans = self.spans_of(na, comm, block)
        self.own = grids is None
        # the factor's grid, and 1 x P for the block rows as handed over (as columns)
        self.grid, self.column = grids or self.grids(comm)
        #: the refinement steps of each solve, as SchurFactor's
        self.steps: list[int] = []
        self.serial: SchurFactor | None = None
        self.dtype = np.float32

    @staticmethod
    def grids(comm) -> tuple[Grid, Grid]:
        """The grids of a factor over ``comm``: the 2-D one and 1 x P (collective)."""
        return Grid(comm), Grid(comm, 1)

    @staticmethod
    def spans_of(na: int, comm, block: int = 64, rank: int | None = None) -> list[tuple[int, int]]:
        """The block rows a:b of A held by this rank (or ``rank``): every P-th block of
        ``block`` rows, from the rank's own (the block columns of the 1 x P grid)."""
        r = comm.rank if rank is None else rank
        return [(a, min(a + block, na)) for a in range(r * block, na, comm.size * block)]

    def _sum(self, y: np.ndarray) -> np.ndarray:
        """The sum over the ranks of y, in the ranks' order: the same bits on every rank."""
        ys = np.empty((self.comm.size, len(y)))
        self.comm.Allgather([np.ascontiguousarray(y, dtype=float), MPI.DOUBLE],
                            [ys, MPI.DOUBLE])
        return ys.sum(axis=0)

    def _product(self, x: np.ndarray, f=None) -> np.ndarray:
        """A x (or, with ``f`` = np.abs, |A| x), from this rank's block rows (the rank's part:
        :meth:`_sum` sums them)."""
        y = np.zeros(self.na)
        for (a, b), R in zip(self.spans, self.parts):
            R = R if f is None else f(R)
            y[a:b] += R @ x[a:]
            y[b:] += R[:, b - a:].T @ x[a:b]                 # the lower triangle, mirrored
        return y

    def _whole(self) -> np.ndarray:
        """A on every rank (from the block rows: each entry from one rank, summed)."""
        A = np.zeros((self.na, self.na))
        for (a, b), R in zip(self.spans, self.parts):
            A[a:b, a:] = R
        self.comm.Allreduce(MPI.IN_PLACE, [A, MPI.DOUBLE], op=MPI.SUM)
        low = np.tril_indices(self.na, -1)
        A[low] = A.T[low]
        return A

    def factor(self, parts: list[np.ndarray], C: np.ndarray, Z: np.ndarray) -> None:
        """Factor S.

        Args:
            parts: A[a:b, a:] for each block row a:b of :attr:`spans` (kept: the exact
                operator).
            C: (na, nb) every rank's copy.
            Z: (nb, nb) every rank's copy.
        """
        na = self.na
        self.nb = C.shape[1]
        self.parts, self.C, self.Z = parts, C, Z
        diag = np.zeros(na)
        for (a, b), R in zip(self.spans, parts):
            diag[a:b] = -np.diagonal(R[:, :b - a])
        diag = self._sum(diag)
        ok = bool((diag > 0).all())
        if ok:
            self.d = 1.0 / np.sqrt(diag)
            ok = self._factor(np.float32) or self._factor(np.float64)
        if not ok:                                 # every rank then holds S and factors it
            S = np.block([[self._whole(), C], [C.T, Z]])
            self.serial = SchurFactor(S, self.nb)
            self.kind = "gathered"
            return
        m = na + self.nb
        rows_a = self._sum(self._product(np.ones(na), np.abs)) + np.abs(C).sum(axis=1)
        size = max(rows_a.max(initial=0.0),
                   (np.abs(C).sum(axis=0) + np.abs(Z).sum(axis=1)).max(initial=0.0))
        self.bound = np.sqrt(m) * EPS * size               # sqrt(m) eps |S|_inf

    def _call(self, name: str, *args) -> int:
        """ScaLAPACK's routine p<s|d><name> with ``args`` (then info and the hidden lengths
        of its one-character arguments)."""
        info = _int()
        f = getattr(self.grid.lib, f"p{'s' if self.dtype == np.float32 else 'd'}{name}_")
        f(*args, ctypes.byref(info), ctypes.c_size_t(1))
        return info.value

    def _factor(self, dtype) -> bool:
        """A^'s Cholesky factor over the grid in ``dtype``, and T; whether A^ is definite
        there (the same answer on every rank)."""
        na, g, d, nb = self.na, self.grid, self.d, self.block
        self.dtype = dtype
        # -d A d: this rank's block rows in C order are, in Fortran order, the lower parts of
        # its block columns of the 1 x P grid (A is symmetric): no transposed copy
        dp = d.astype(dtype)
        src = np.zeros((sum(b - a for a, b in self.spans), na), dtype=dtype)
        at = 0
        for (a, b), R in zip(self.spans, self.parts):
            part = src[at:at + b - a, a:]
            part[...] = R
            part *= -dp[a:b, None]
            part *= dp[None, a:]
            at += b - a
        self.ri, ci = g.local(na, nb, "rows"), g.local(na, nb, "cols")
        self.desc = g.descriptor(na, na, nb, nb)
        mine = np.concatenate([np.arange(a, b) for a, b in self.spans] or [np.arange(0)])
        if g.rows == 1 and np.array_equal(ci, mine):       # the factor's layout already
            self.L = src.T
        else:
            self.L = np.zeros((len(self.ri), len(ci)), dtype=dtype, order="F")
            src_desc = self.column.descriptor(na, na, na, nb)
            gemr2d = getattr(g.lib, f"p{'s' if dtype == np.float32 else 'd'}gemr2d_")
            gemr2d(_ref(na), _ref(na), _p(src.T if len(src) else np.zeros(1, dtype)),
                   _ref(1), _ref(1), src_desc, _p(self.L), _ref(1), _ref(1), self.desc,
                   ctypes.byref(self.column.ctxt))
        del src
        info = self._call("potrf", b"L", _ref(na), _p(self.L), _ref(1), _ref(1), self.desc)
        if not self.comm.allreduce(info == 0, op=MPI.LAND):
            return False
        self.kind = "scalapack" if dtype == np.float32 else "scalapack_double"
        if self.nb:
            self.W = self._triangular(d[:, None] * self.C)
            T = self.Z + self.W.T @ self.W
            try:
                self.T = ("cho", sla.cho_factor(T, lower=True))
            except np.linalg.LinAlgError:
                self.T = ("lu", sla.lu_factor(T))
        return True

    def _triangular(self, R: np.ndarray, trans: bool = False) -> np.ndarray:
        """L^-1 R, or L^-T R, on every rank (R (na, k) or (na,) on every rank), by one
        distributed triangular solve (``p?trsm``) in the factors' precision."""
        na, g, nb = self.na, self.grid, self.block
        R2 = R.reshape(na, -1)
        k = R2.shape[1]
        cj = g.local(k, nb, "cols")
        X = np.asfortranarray(R2[np.ix_(self.ri, cj)], dtype=self.dtype)
        if not X.size:                                  # ScaLAPACK reads the first entry
            X = np.zeros((max(1, len(self.ri)), max(1, len(cj))), dtype=self.dtype, order="F")
        desc = g.descriptor(na, k, nb, nb)
        one = np.ones(1, dtype=self.dtype)
        trsm = getattr(g.lib, f"p{'s' if self.dtype == np.float32 else 'd'}trsm_")
        trsm(b"L", b"L", b"T" if trans else b"N", b"N", _ref(na), _ref(k), _p(one),
             _p(self.L), _ref(1), _ref(1), self.desc, _p(X), _ref(1), _ref(1), desc,
             *[ctypes.c_size_t(1)] * 4)                  # the four characters' lengths
        out = np.zeros((na, k))
        out[np.ix_(self.ri, cj)] = X[:len(self.ri), :len(cj)]
        self.comm.Allreduce(MPI.IN_PLACE, out, op=MPI.SUM)   # one rank holds each entry
        return out.reshape(R.shape)

    def solve(self, r: np.ndarray) -> np.ndarray:
        """S^-1 r (r on every rank; the result too), refined against S in double as
        :class:`SchurFactor`'s solves are (factored again in double when single precision
        does not reach the bound)."""
        if self.serial is not None:
            x = self.serial.solve(r)
            self.steps.append(self.serial.steps[-1])
            return x
        x, size, k = refine(r, self._approx, self._apply, self.iterations)
        if size > self.bound * np.abs(x).max() and self.dtype == np.float32 \
                and self._factor(np.float64):
            return self.solve(r)
        self.steps.append(k)
        return x

    def _apply(self, x: np.ndarray) -> np.ndarray:
        """S x (x on every rank; the result too), from this rank's block rows of A."""
        na = self.na
        out = np.empty(len(x))
        out[:na] = self._sum(self._product(x[:na]))
        if self.nb:
            out[:na] += self.C @ x[na:]
            out[na:] = self.C.T @ x[:na] + self.Z @ x[na:]
        return out

    def _approx(self, r: np.ndarray) -> np.ndarray:
        """S^-1 r through the factors."""
        na, d = self.na, self.d
        z = self._triangular(d * r[:na])
        x = np.empty(len(r))
        if self.nb:
            how, f = self.T
            rhs = r[na:] + self.W.T @ z
            x[na:] = sla.cho_solve(f, rhs) if how == "cho" else sla.lu_solve(f, rhs)
            z -= self.W @ x[na:]
        x[:na] = -d * self._triangular(z, trans=True)
        return x

    def destroy(self) -> None:
        """Free the grids if made here (collective)."""
        if self.own:
            for g in (self.grid, self.column):
                g.exit()
            self.own = False
