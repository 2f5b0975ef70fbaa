"""The Schur solver of :mod:`fdsusp.fem.solvers.schur` with K0^-1 read from the cell's
invariance under shifts by a cell along x, instead of computed column by column (the solver
"invariant").

The mesh is a regular n x n grid, periodic in x through the lambda_h rows, so shifting every
node by one cell along x maps K onto itself. K0 (K with the fixed rows) is not quite
invariant: the x row of lambda_h at one node is left out (it is redundant only together with
the mortar) and the reference velocity u(0, H/2) = 0 sits at one node (the DEVSS variable e
is tied across x = 0, L by fixed rows). Tying the missing pair across the seam (the row R)
makes the problem invariant but for the reference node:

    G   = G'' + U W U^T,        U = (K0^-1 R^T)_u,  W = (R K0^-1 R^T)^-1   (adding rows R),
    G'' = P K# P^T,             P = I - 1 e^T  (per component, e the reference node),

where G is the velocity block of K0^-1 and K# = (I - 1 w^T) G'' (I - w 1^T) (w uniform over
the distinct nodes) is invariant: K#[a, b] = K#[a - s, b - s] for every shift s by whole
cells. K# is kept for the unknowns b of the first column of cells (8 n + 4 columns over all
the nodes), so any entry of G is a lookup and a rank-|R| correction. The solver checks this
against K0 solves when it starts and refuses a cell that is not invariant (a non-uniform
mesh, say). The moving rows' block of G, Gu, is then filled by lookups as rings
enter other cells, without solves. Gu holds G'' = G - U W U^T, table entries only; the
rank-|R| rest enters S as one matrix product, (Bm V s)(Bm V)^T, instead of |R| products an
entry of Gu (at 48 disks and n = 50 the lookups took 0.20 s a step, S 0.18 s).

The lookup is exactly symmetric, entry by entry, whatever else is looked up with it: the
table holds the mean of K#[a, b] and K#[b, a], the rank-|R| term is sum_k s_k V_ak V_bk
(W = Q diag(s / |l|) Q^T, V = U Q |l|^-1/2), and every entry is summed in the same order.
So Gu is known from its unknowns alone: a checkpoint keeps their list, not Gu (321 MB at 24
disks and n = 50), and a resumed run looks Gu up again and goes on as if it had not stopped
(under MPI with the tables, saved once). Memory: Gu (dense on the unknowns the rows touch),
K# (64 n^3 numbers: 0.5 GB at n = 100), V (3n + 4 numbers a velocity unknown).
"""

from __future__ import annotations

from petsc4py import PETSc

import numpy as np
import scipy.sparse as sp
from scipy.linalg import blas

from fdsusp.fem.solvers.schur import Panel, SchurSolver, Slots, cache_budget, mirror_lower

__all__ = ["InvariantSolver"]


def _owned_nodes(V, rows: np.ndarray, comm) -> tuple[np.ndarray, np.ndarray]:
    """(monolithic indices (k, bs), coordinates (k, 2)) of V's nodes, all ranks' owned."""
    bs = V.dofmap.index_map_bs
    nloc = V.dofmap.index_map.size_local
    x = V.tabulate_dof_coordinates()[:nloc, :2]
    idx = rows.reshape(-1, bs)[:nloc]
    return (np.vstack(comm.allgather(idx)).astype(np.int64), np.vstack(comm.allgather(x)))


class InvariantSolver(SchurSolver):
    """The Schur complement solver with (K0^-1) on the velocity unknowns by lookup (module
    docstring; the solver "invariant").

    Args:
        K: Assembled block matrix (square, monolithic numbering).
        comm: Its communicator.
        B_fixed: The fixed rows (every rank holds them).
        options: Extra PETSc options of the factorisation of K0 (prefix ``fdsusp_saddle_``).
        flow: The :class:`fdsusp.fem.flow.Flow` (its cell, spaces V and E and numbering are read).
        block: New unknowns per lookup call.

    Raises:
        RuntimeError: The cell is not invariant under shifts by a cell (measured).
    """

    name = "invariant"
    needs_flow = True

    def __init__(self, K: PETSc.Mat, comm, B_fixed: sp.csr_matrix, options: dict | None = None,
                 flow=None, block: int = 256):
        if flow is None:
            raise ValueError("the invariant solver needs the flow (its spaces)")
        super().__init__(K, comm, B_fixed, options, block)
        # refills are cheap here: little to spare
        self.Gu = Slots(self.N, cache_budget(comm), spare=1.05)
        cell = flow.cell
        n = self.n = cell.n
        idx, x = _owned_nodes(flow.V, flow.numbering[0], comm)
        gx = np.rint(x[:, 0] / (cell.L / n) * 2).astype(np.int64)
        gy = np.rint(x[:, 1] / (cell.H / n) * 2).astype(np.int64)
        # every velocity unknown: its grid node (x index mod 2n: x = L is x = 0) and component
        self.vel = idx.ravel()
        self.gx = np.repeat(gx % (2 * n), 2)
        self.gy = np.repeat(gy, 2)
        self.gc = np.tile([0, 1], len(idx))
        self.pos = np.full(self.N, -1, dtype=np.int64)     # unknown -> position in vel
        self.pos[self.vel] = np.arange(len(self.vel))
        first = np.repeat(gx < 2 * n, 2)                     # the distinct nodes
        # at each grid node, the position of its (first) unknown
        self.at = np.full((2 * n, 2 * n + 1, 2), -1, dtype=np.int64)
        self.at[self.gx[first], self.gy[first], self.gc[first]] = np.flatnonzero(first)
        if (self.at < 0).any():
            raise RuntimeError("the velocity nodes do not form a regular grid: use the "
                               "solver 'schur'")
        R = self._seam_rows(flow, B_fixed)
        self._reference(B_fixed)
        self._tables(R, first)
        self._check()

    # -- set-up -----------------------------------------------------------------------------

    def _seam_rows(self, flow, B_fixed: sp.csr_matrix) -> sp.csr_matrix:
        """Rows u(0, y) - u(L, y) = 0 missing from the fixed rows (the dropped lambda_h x
        row; e is tied by fixed rows)."""
        B = B_fixed.tocsr()
        tied = {tuple(sorted(B.indices[B.indptr[k]:B.indptr[k + 1]]))
                for k in range(B.shape[0]) if B.indptr[k + 1] - B.indptr[k] == 2}
        left, right = flow.nodes["left"], flow.nodes["right"]
        pairs = [(a, b) for a, b in zip(left.rows.ravel(), right.rows.ravel())
                 if tuple(sorted((a, b))) not in tied]
        k = len(pairs)
        a = np.array(pairs, dtype=np.int64).reshape(-1, 2)
        return sp.csr_matrix((np.tile([1.0, -1.0], k), a.ravel(), 2 * np.arange(k + 1)),
                             shape=(k, self.N))

    def _reference(self, B_fixed: sp.csr_matrix) -> None:
        """The position of the reference unknown of each component (the one-entry rows)."""
        B = B_fixed.tocsr()
        one = [B.indices[B.indptr[k]] for k in range(B.shape[0])
               if B.indptr[k + 1] - B.indptr[k] == 1]
        ref = self.pos[np.array(one, dtype=np.int64)]
        if len(ref) != 2 or (ref < 0).any() or sorted(self.gc[ref]) != [0, 1]:
            raise RuntimeError("expected one reference row per velocity component")
        self.ref = ref[np.argsort(self.gc[ref])]              # by component

    def _tables(self, R: sp.csr_matrix, first: np.ndarray) -> None:
        """U W, U and K# on the first column of cells (module docstring)."""
        nv, n = len(self.vel), self.n
        touched = np.unique(R.indices)
        X = self.solve_columns(R, np.concatenate([self.vel, touched]))
        U = X[:nv]
        RGR = sp.csr_matrix((R.data, np.searchsorted(touched, R.indices), R.indptr),
                            shape=(R.shape[0], len(touched))) @ X[nv:]
        lam, Q = np.linalg.eigh(0.5 * (RGR + RGR.T))
        UW = (U @ Q / lam) @ Q.T                             # U W
        self.sign = np.sign(lam)
        self.V = U @ Q / np.sqrt(np.abs(lam))                # U W U^T = (V s) V^T
        # w_c: uniform over the distinct nodes, on component c
        w = np.zeros((2, nv))
        for c in range(2):
            on = first & (self.gc == c)
            w[c, on] = 1.0 / np.count_nonzero(on)
        cols = np.flatnonzero(first & (self.gx < 2))          # the first column of cells
        Wm = sp.lil_matrix((2, self.N))
        for c in range(2):
            Wm[c, self.vel] = w[c]
        G2w = self.solve_columns(Wm.tocsr(), self.vel)
        G2w -= UW @ (U.T @ w.T)                                # G'' = G - U W U^T
        self.Kref = np.zeros((2, 2 * n + 1, 2, 2 * n, 2 * n + 1, 2))
        for k in range(0, len(cols), self.block):             # K#[:, b], a block of b at once
            b = cols[k:k + self.block]
            Kb = self.inverse_columns(self.vel[b], self.vel)
            Kb -= UW @ U[b].T
            Kb -= G2w[:, self.gc[b]]
            for c in range(2):                                # (I - 1 w^T) per component
                on = self.gc == c
                Kb[on] -= w[c] @ Kb
            # K#[(ia, ja, ca), b] for b = (gx, gy, gc) in the first column of cells
            self.Kref[self.gx[b], self.gy[b], self.gc[b]] = \
                Kb[self.at].transpose(3, 0, 1, 2)
        self._symmetrise()

    def _symmetrise(self) -> None:
        """Each table entry K#[a, b] and its transpose K#[b, a] set to their mean. Entry
        [p, y, c, X, y', c'] is K#[a, b] for b at (p, y, c) in the first column of cells
        and a at the x index X shifted by b's cell; K#[b, a] is then [X % 2, y', c',
        (p - X + X % 2) mod 2n, y, c]."""
        K, m = self.Kref, 2 * self.n
        for p in range(2):
            for X in range(m):
                q, Xq = X % 2, (p - X + X % 2) % m
                if (q, Xq) < (p, X):
                    continue                                # done with its partner
                mean = 0.5 * (K[p, :, :, X] + K[q, :, :, Xq].transpose(2, 3, 0, 1))
                K[p, :, :, X] = mean
                K[q, :, :, Xq] = mean.transpose(2, 3, 0, 1)
        self._derive()

    def _derive(self) -> None:
        """The arrays the lookup reads, from the tables."""
        self.Kref_flat = self.Kref.reshape(-1)

    def _check(self) -> None:
        """The lookup against K0 solves at three unknowns (inside, on the top and at the
        seam)."""
        n = self.n
        probe = self.at[[n + 1, 2 * n - 1, 0], [n, 2 * n, 3], [0, 1, 0]]
        exact = self.inverse_columns(self.vel[probe], self.vel)
        looked = self.lookup(np.arange(len(self.vel)), probe)
        err = np.abs(looked - exact).max() / np.abs(exact).max()
        if not err < 1e-9:
            raise RuntimeError(f"the cell is not invariant under shifts by a cell (lookup "
                               f"error {err:.1e}): use the solver 'schur'")
        self.check_error = float(err)

    # -- lookups ----------------------------------------------------------------------------

    def _K(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """K#[A, B] (A, B positions in vel): (len(A), len(B))."""
        nx, ny = 2 * self.n, 2 * self.n + 1
        pb = self.gx[B] % 2
        # flat index into Kref: the column b's part, then a's node shifted by b's cell
        col = ((pb * ny + self.gy[B]) * 2 + self.gc[B]) * (nx * ny * 2)
        d = self.gx[A][:, None] - (self.gx[B] - pb)[None, :]
        d += nx * (d < 0)
        d *= ny * 2
        d += (col[None, :] + (self.gy[A] * 2 + self.gc[A])[:, None])
        return np.take(self.Kref_flat, d)

    def lookup(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """G[A, B] (A, B positions in vel): the transpose of G[B, A] bit for bit, and each
        entry the same whatever else is looked up (einsum sums in a fixed order, BLAS does
        not)."""
        out = self._G2(A, B)
        out += np.einsum("ik,jk->ij", self.V[A] * self.sign, self.V[B])
        return out

    def _G2(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """G''[A, B] = G[A, B] - (V s V^T)[A, B] (A, B positions in vel): table entries only,
        the transpose of G''[B, A] bit for bit."""
        r = self.ref
        out = self._K(A, B)
        out -= self._K(r, B)[self.gc[A]] + self._K(A, r)[:, self.gc[B]]   # at ref_c(a), ref_c(b)
        out += self._K(r, r)[np.ix_(self.gc[A], self.gc[B])]
        return out

    def _entries(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """G'' at the unknowns rows x cols (Gu holds G'': its rank-|R| rest is added to S,
        :meth:`product`)."""
        return self._G2(self.pos[rows], self.pos[cols])

    def product(self, B: sp.csr_matrix, M: np.ndarray, rows: int = 128) -> np.ndarray:
        """B G B^T from Gu = G''[used, used] (B's columns at Gu's slots): the lower triangle
        of B G'' B^T (:meth:`fdsusp.fem.solvers.schur.SchurSolver.lower_product`), plus the
        rank-|R| rest (B V s)(B V)^T by two symmetric rank-k updates (BLAS dsyrk, one per sign
        of s; B V by rows in B's own order, so that S does not depend on the slots and a
        resumed run forms the same S), mirrored."""
        S = SchurSolver.lower_product(B, M, rows)
        BV = self._BV(B)
        for s in (1.0, -1.0):                  # into S's lower triangle (Fortran's upper)
            part = np.ascontiguousarray(BV[:, self.sign == s])
            if part.shape[1]:
                out = blas.dsyrk(s, part.T, beta=1.0, c=S.T, trans=1, overwrite_c=1)
                assert np.shares_memory(out, S)
        mirror_lower(S)
        return S

    def row_product(self, B: sp.csr_matrix, M: np.ndarray, lo: int, hi: int,
                    rows: int = 128) -> np.ndarray:
        """Rows lo:hi of B G B^T from Gu = G''[used, used]: those of B G'' B^T and of the
        rank-|R| rest (B V s)(B V)^T (one product)."""
        out = SchurSolver.row_product(self, B, M, lo, hi, rows)
        BV = self._BV(B)
        out += (BV[lo:hi] * self.sign) @ BV.T
        return out

    def _BV(self, B: sp.csr_matrix) -> np.ndarray:
        """B V (B's columns at Gu's slots), by rows in B's own order."""
        at = self.pos[self.Gu.key[B.indices]]
        return sp.csr_matrix((B.data, at, B.indptr), shape=(B.shape[0], len(self.vel))) @ self.V

    def _hold(self, used: np.ndarray, band, mine: np.ndarray | None = None) -> None:
        """Gu = G''[used, used], the new unknowns' entries by lookup (``band`` is not needed);
        under MPI (``mine`` given: the unknowns this rank's rows of S touch) only its rows
        G''[mine, used], a :class:`fdsusp.fem.solvers.schur.Panel`."""
        p = self.pos[used]
        if (p < 0).any():
            raise RuntimeError("the moving rows touch unknowns other than the velocity's")
        if mine is not None:
            if not isinstance(self.Gu, Panel):
                self.Gu = Panel(self.N, self.Gu.budget)
            new = self.Gu.hold(mine, used, self._entries, self.block)
        else:
            assert isinstance(self.Gu, Slots)
            self.Gu.keep(used)
            new = self.Gu.add(used, self._entries, self.block)
        self.stats["columns"] += new
        self.stats["refills"] += int(new > 0)

    TABLES = ("Kref", "V", "sign")

    def state(self) -> dict[str, np.ndarray]:
        """The unknowns of Gu (its entries are looked up again at a resume)."""
        return {"Gu_keys": np.sort(self.Gu.key[self.Gu.key >= 0])}

    def shared_state(self) -> dict[str, np.ndarray] | None:
        """Under MPI, once: the tables K#, V and s (rank 0's; {} on the others), so that a
        resumed run looks up the same entries (they come from MUMPS's parallel factorisation,
        which differs from run to run in the last bits). Serially None: the tables are the
        same at every start."""
        if self.comm.size == 1 or getattr(self, "_tables_saved", False):
            return None
        self._tables_saved = True
        if self.comm.rank != 0:
            return {}
        return {f"invariant_{k}": getattr(self, k) for k in self.TABLES}

    def restore(self, cache: dict[str, np.ndarray]) -> None:
        """Take the tables, if saved, and Gu: looked up on its unknowns (a checkpoint of an
        earlier version with Gu = G itself: its unknowns looked up, as Gu now holds G'')."""
        if all(f"invariant_{k}" in cache for k in self.TABLES):
            for k in self.TABLES:
                setattr(self, k, cache[f"invariant_{k}"].copy())
            self._derive()
            self._tables_saved = True
        if "Gu_keys" in cache and self.distributed:   # looked up at the next rows
            self.Gu = Panel(self.N, self.Gu.budget)
        elif "Gu_keys" in cache:
            self.Gu = Slots(self.N, self.Gu.budget, self.Gu.spare)
            self.Gu.add(cache["Gu_keys"], self._entries, self.block)

    def report(self) -> str:
        s = self.stats
        return (f"invariant solver: {s['columns']} unknowns looked up in {s['refills']} "
                f"blocks (lookup checked to {self.check_error:.1e}); {self.factor_report()}")
