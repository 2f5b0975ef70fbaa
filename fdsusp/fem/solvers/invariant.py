"""The Schur solver of :mod:`fdsusp.fem.solvers.schur` with K0^-1 read from the cell's
invariance under shifts by a cell along x, instead of computed column by column (the solver
"invariant").

The mesh is a regular n x n grid, periodic in x through the lambda_h rows and e's ties, so
shifting every node by one cell along x maps K onto itself. K0 (K with the fixed rows) is not
quite invariant: the x row of lambda_h at one node is left out (it is redundant only together
with the mortar) and the reference velocity u(0, H/2) = 0 sits at one node. Tying the missing
pair across the seam (the row R, one row) makes the problem invariant but for the reference
node:

    G   = G'' + U W U^T,        U = K0^-1 R^T,  W = (R K0^-1 R^T)^-1   (adding the row R),
    G'' = P K# P^T,             P = I - 1 e^T  (per component, e the reference node),

where G is the block of K0^-1 on the unknowns the moving rows may touch: the velocity's and
the DEVSS variable e's on the sliding sides (its mortar's). 1 is the constant velocity of a
component (K0's null vector without the reference: e = 0 there, so P is the identity on e's
unknowns), and K# = (I - 1 w^T) G'' (I - w 1^T) (w uniform over the distinct velocity nodes)
is invariant: K#[a, b] = K#[a - s, b - s] for every shift s by whole cells. It is also
symmetric under the mirror y -> H - y, which turns the velocity's y component over: K#[a, b]
= s_a s_b K#[a', b'] (a' the mirror image of a, s = -1 on the y component). K# is kept for
the unknowns b of the first column of cells: the velocity's in the lower half, y <= H/2
(4 n + 4 columns over all the velocity nodes, the table Kref; a column above is read from
its image), and e's at x = 0 on the two sides (2 x 3 columns over every unknown, the table
Ke); an entry with an unknown of e is read from e's column. So any entry of G is a lookup and
a rank-1 correction. The solver checks this against K0 solves when it starts
and refuses a cell that is not invariant (a non-uniform mesh, say). The moving rows' block of
G, Gu, is then filled by lookups as rings enter other cells, without solves. Gu holds
K# itself, table entries only, and the rest of G enters S as low-rank updates instead of a
correction an entry of Gu:

    S = Bm G Bm^T = Bm K# Bm^T - (c g^T + g c^T) + (Bm V s)(Bm V)^T,
    c = Bm 1,  g = Bm K#[:, e] - c K#[e, e] / 2     (two columns each: the components),

the reference's part of P = I - 1 e^T by one symmetric rank-2k update (BLAS dsyr2k), the
rank-|R| rest by dsyrk.

The lookup is exactly symmetric, entry by entry, whatever else is looked up with it: the
tables hold the mean of K#[a, b] and K#[b, a], the rank-1 term is sum_k s_k V_ak V_bk
(W = Q diag(s / |l|) Q^T, V = U Q |l|^-1/2), and every entry is summed in the same order.
So Gu is known from its unknowns alone: a checkpoint keeps their list, not Gu (321 MB at 24
disks and n = 50), and a resumed run looks Gu up again and goes on as if it had not stopped
(under MPI with the tables, saved once; serially its slots too, as S depends on them in the
last bits). Memory: Gu (its lower block triangle on the unknowns the rows touch, 1.6 GB at 48
disks and n = 100), Kref (32 n^3 numbers: 0.26 GB at n = 100), Ke (48 n^2 numbers), V (a number
an unknown).

Split over the ranks (the solver "invariant-split" under MPI), each rank keeps its share of
Kref's columns, dealt round the ranks (:meth:`InvariantSolver.rank_of`), and Gu's block rows
each hold the unknowns of one rank (:class:`fdsusp.fem.solvers.schur.HalfSlots` with ``klass``):
as K# is exactly symmetric, a rank reads every entry of its rows of Gu from its own columns,
without messages. The set-up makes the whole table on every rank and then keeps the share;
a resumed run makes it again (its last bits then follow MUMPS's parallel factorisation, as
those of an uninterrupted run do).
"""

from __future__ import annotations

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np
import scipy.sparse as sp
from scipy.linalg import blas

from fdsusp.fem.solvers.schur import (
    HalfSlots,
    Lower,
    SchurSolver,
    cache_budget,
    mirror_lower,
)

__all__ = ["InvariantSolver", "SplitInvariantSolver"]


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
    #: rows of a block row of Gu (:class:`fdsusp.fem.solvers.schur.Lower`)
    height = 512
    #: columns of K0^-1 a solve when the tables are made
    columns = 64

    def __init__(self, K: PETSc.Mat, comm, B_fixed: sp.csr_matrix, options: dict | None = None,
                 flow=None, block: int = 256):
        if flow is None:
            raise ValueError("the invariant solver needs the flow (its spaces)")
        super().__init__(K, comm, B_fixed, options, block)
        # refills are cheap here: Gu by its lower block triangle (half the memory), over
        # the ranks each rank's block rows of it
        self.Gu = self._half_slots()
        cell = flow.cell
        n = self.n = cell.n
        idx, x = _owned_nodes(flow.V, flow.numbering[0], comm)
        keys = [idx.ravel()]
        gx = [np.repeat(x[:, 0], 2)]
        gy = [np.repeat(x[:, 1], 2)]
        gc = [np.tile([0, 1], len(idx))]
        self.bs_e = 0                                        # e's components (0: no e)
        for j, side in enumerate(("bottom", "top") if flow.e_nodes else ()):
            nodes = flow.e_nodes[side]
            self.bs_e = bs = nodes.rows.shape[1]
            keys.append(nodes.rows.ravel())
            gx.append(np.repeat(nodes.coord, bs))
            gy.append(np.full(nodes.rows.size, j * cell.H))
            gc.append(np.tile(np.arange(bs), len(nodes.coord)))
        #: the unknowns looked up (at positions 0, 1, ...): the velocity's, then e's on the
        #: sliding sides (those its mortar touches)
        self.keys = np.concatenate(keys)
        self.vel = keys[0]
        nv = self.nv = len(self.vel)
        self.is_e = np.arange(len(self.keys)) >= nv
        # each unknown's grid node in half cells (x index mod 2n: x = L is x = 0), component
        ix = np.rint(np.concatenate(gx) / (cell.L / n) * 2).astype(np.int64)
        self.gx = ix % (2 * n)
        self.gy = np.rint(np.concatenate(gy) / (cell.H / n) * 2).astype(np.int64)
        self.gc = np.concatenate(gc)
        self.pos = np.full(self.N, -1, dtype=np.int64)     # unknown -> position in keys
        self.pos[self.keys] = np.arange(len(self.keys))
        first = ix < 2 * n                                   # the distinct nodes
        # at each grid node, the position of its (first) unknown: the velocity's, e's
        v = np.flatnonzero(first & ~self.is_e)
        self.at = np.full((2 * n, 2 * n + 1, 2), -1, dtype=np.int64)
        self.at[self.gx[v], self.gy[v], self.gc[v]] = v
        e = np.flatnonzero(first & self.is_e)
        self.e_at = np.full((n, 2, self.bs_e), -1, dtype=np.int64)
        self.e_at[self.gx[e] // 2, self.gy[e] // (2 * n), self.gc[e]] = e
        if (self.at < 0).any() or (self.e_at < 0).any() or (self.gx[self.is_e] % 2).any():
            raise RuntimeError("the velocity nodes do not form a regular grid: use the "
                               "solver 'schur'")
        self._layout()
        R = self._seam_rows(flow, B_fixed)
        self._reference(B_fixed)
        self._tables(R, first)
        self._check()

    # -- set-up -----------------------------------------------------------------------------

    def _layout(self) -> None:
        """Where each unknown sits in the table of e's columns, Ke: its row there is
        base + (x index shifted by the column's cell) * stride, and, for e's unknowns, its
        column col (docstring of :meth:`_Ke`)."""
        n, bs = self.n, self.bs_e
        self.e_rows0 = 2 * n * (2 * n + 1) * 2              # the velocity's rows, then e's
        rows = self.e_rows0 + 2 * n * bs
        side = self.gy // (2 * n)
        self.base = np.where(self.is_e, self.e_rows0 + side * bs + self.gc,
                             self.gy * 2 + self.gc)
        self.stride = np.where(self.is_e, bs, 2 * (2 * n + 1))
        self.col = np.where(self.is_e, (side * bs + self.gc) * rows, -1)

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
        """U W, U and K# on the first column of cells (module docstring): Kref on the
        velocity's columns and rows, Ke on e's columns and every row."""
        nk, nv, n = len(self.keys), self.nv, self.n
        touched = np.unique(R.indices)
        X = self.solve_columns(R, np.concatenate([self.keys, touched]))
        U = X[:nk]
        RGR = sp.csr_matrix((R.data, np.searchsorted(touched, R.indices), R.indptr),
                            shape=(R.shape[0], len(touched))) @ X[nk:]
        lam, Q = np.linalg.eigh(0.5 * (RGR + RGR.T))
        UW = (U @ Q / lam) @ Q.T                             # U W
        self.sign = np.sign(lam)
        self.V = U @ Q / np.sqrt(np.abs(lam))                # U W U^T = (V s) V^T
        # w_c: uniform over the distinct nodes, on velocity component c (1 is 0 on e)
        w = np.zeros((2, nk))
        for c in range(2):
            on = first & (self.gc == c) & ~self.is_e
            w[c, on] = 1.0 / np.count_nonzero(on)
        Wm = sp.lil_matrix((2, self.N))
        for c in range(2):
            Wm[c, self.vel] = w[c, :nv]
        G2w = self.solve_columns(Wm.tocsr(), self.keys)
        G2w -= UW @ (U.T @ w.T)                                # G'' = G - U W U^T

        def sharp(Kb, rows):                                   # (I - 1 w^T) per component
            for c in range(2):
                on = (self.gc[rows] == c) & ~self.is_e[rows]
                Kb[on] -= w[c, rows] @ Kb

        # the first column of cells, its lower half (the upper one is its mirror image)
        cols = np.flatnonzero(first & (self.gx < 2) & ~self.is_e & (self.gy <= n))
        vel = np.arange(nv)
        K = self.Kref = np.zeros((2, n + 1, 2, 2 * n, 2 * n + 1, 2))
        for k in range(0, len(cols), self.columns):           # K#[:, b], a block of b at once
            b = cols[k:k + self.columns]
            Kb = self.inverse_columns(self.vel[b], self.vel)
            Kb -= UW[:nv] @ U[b].T
            Kb -= G2w[:nv, self.gc[b]]
            sharp(Kb, vel)
            # K#[(ia, ja, ca), b] for b = (gx, gy, gc) in the first column of cells
            K[self.gx[b], self.gy[b], self.gc[b]] = Kb[self.at].transpose(3, 0, 1, 2)
        # the middle row, its own image, to its mean with it (so that every entry equals
        # its images exactly, up to their sign)
        K[:, n] = 0.5 * (K[:, n] + self.MIRROR * K[:, n, :, :, ::-1])
        self.Ke = np.zeros((0, 0))
        if not self.bs_e:
            return self._symmetrise()
        # K#[:, b] for e's b at x = 0, every row (1 is 0 at b: no G'' w term)
        b = self.e_at[0].ravel()
        rows = np.concatenate([self.at.ravel(), self.e_at.ravel()])
        self.Ke = np.empty((len(b), len(rows)))
        for k in range(0, len(b), self.columns):              # a block of b at once
            c = b[k:k + self.columns]
            Kb = self.inverse_columns(self.keys[c], self.keys)
            Kb -= UW @ U[c].T
            sharp(Kb, np.arange(nk))
            self.Ke[k:k + len(c)] = Kb[rows].T
        self._symmetrise()

    #: s_b s_a of the mirror by the components (c of b, c' of a), shaped as a slab
    #: [p, c, X, y', c'] of Kref, and as one [y, c, y', c'] of it
    MIRROR = np.array([1.0, -1.0])[None, :, None, None, None] * np.array([1.0, -1.0])
    TURN = MIRROR[:, :, 0]

    def _symmetrise(self) -> None:
        """Each table entry K#[a, b] and its transpose K#[b, a] set to their mean (images
        under the mirror stay images: the mean of images is the image of the mean). Entry
        [p, y, c, X, y', c'] of Kref is K#[a, b] for b at (p, y, c) in the first column of
        cells and a at the x index X shifted by b's cell; K#[b, a] is then [X % 2, y', c',
        (p - X + X % 2) mod 2n, y, c]. In Ke, K#[a, b] with a or b of e is read from b's
        column if b is of e, else from a's (a single entry): only e's rows of e's columns,
        [s, c, i, s', c'] (side, component, x index shifted, side', component'), have a
        partner, [s', c', -i mod n, s, c]. Kref holds y <= n: a partner above is read from
        its image, [X % 2, 2n - y', c', (p - X + X % 2) mod 2n, 2n - y, c] s_a s_b."""
        K, n, m = self.Kref, self.n, 2 * self.n

        def partners(q, Xq):                         # K#[b, a] of slab (q, Xq) as [y, c, y', c']
            S = K[q, :, :, Xq]                       # [y', c', y, c], y' <= n
            whole = np.concatenate([S, self.TURN * S[:n][::-1, :, ::-1]])   # every y'
            return whole.transpose(2, 3, 0, 1)[:n + 1]

        for p in range(2):
            for X in range(m):
                q, Xq = X % 2, (p - X + X % 2) % m
                if (q, Xq) < (p, X):
                    continue                                # done with its partner
                mine = 0.5 * (K[p, :, :, X] + partners(q, Xq))
                theirs = 0.5 * (K[q, :, :, Xq] + partners(p, X))
                K[p, :, :, X] = mine
                K[q, :, :, Xq] = theirs
        if self.bs_e:
            n, bs = self.n, self.bs_e
            E = self.Ke[:, self.e_rows0:].reshape(2, bs, n, 2, bs)
            E[:] = 0.5 * (E + E[:, :, (-np.arange(n)) % n].transpose(3, 4, 2, 0, 1))
        self._derive()

    def _derive(self) -> None:
        """The arrays the lookup reads, from the tables: Kref on its lower half (columns
        y <= H/2; the rest is their image, :meth:`_Kv`)."""
        n = self.n
        if self.Kref.shape[1] > n + 1:
            self.Kref = np.ascontiguousarray(self.Kref[:, :n + 1])
        self.Ke_flat = self.Ke.reshape(-1)
        # the grid indices in the narrowest integers that index Kref (fewer bytes to move)
        small = np.int32 if self.Kref.size < 2**31 else np.int64
        self.grid = tuple(g.astype(small) for g in (self.gx, self.gy, self.gc))
        columns = 4 * (n + 1)                       # Kref's, (p, y, c) in C order
        self.local = np.arange(columns, dtype=small)     # where each is held here
        self.Kref_flat = self.Kref.reshape(-1)
        every = np.arange(len(self.keys))
        # this rank's velocity unknowns (one of them stands in where e's are read, _K)
        self.mine = np.flatnonzero((self.rank_of(every) == self.comm.rank) & ~self.is_e)
        # the reference's columns K#[:, e_c], K#[e, e], and 1 (per component; 0 on e)
        self.Kr = self._K(every, self.ref)
        self.Krr = self._K(self.ref, self.ref)
        self.ones = np.zeros((len(self.keys), 2))
        self.ones[every[~self.is_e], self.gc[~self.is_e]] = 1.0
        if self.shared:                            # this rank's columns only
            mine = np.flatnonzero(np.arange(columns) % self.comm.size == self.comm.rank)
            self.Kref = self.Kref.reshape(columns, -1)[mine]
            self.Kref_flat = self.Kref.reshape(-1)
            self.local[:] = -1
            self.local[mine] = np.arange(len(mine))

    @property
    def shared(self) -> bool:
        """K# shared over the ranks by its columns (with Gu's block rows: the split solver
        under MPI), each rank holding those of its unknowns (:meth:`rank_of`)."""
        return self.distributed

    def rank_of(self, A: np.ndarray) -> np.ndarray:
        """The rank holding the column of K# of each position in ``A`` (and, split, Gu's
        rows of it): a velocity unknown's column of Kref (its x parity, its y or its image's,
        its component) round the ranks; e's (whose table Ke every rank holds) by position."""
        return np.where(self.is_e[A], A, self._column(A)) % self.comm.size

    def _column(self, B: np.ndarray) -> np.ndarray:
        """The column of Kref of each velocity unknown in ``B`` (its x parity, its y or its
        image's, its component; in C order of Kref's first three axes)."""
        gx, gy, gc = self.grid
        up = gy[B] > self.n                              # read from their image
        return ((gx[B] % 2) * (self.n + 1) + np.where(up, 2 * self.n - gy[B], gy[B])) * 2 \
            + gc[B]

    def _check(self) -> None:
        """The lookup against K0 solves at three velocity unknowns (inside, on the top and at
        the seam) and two of e (on the top and at the seam on the bottom)."""
        n = self.n
        probe = self.at[[n + 1, 2 * n - 1, 0], [n, 2 * n, 3], [0, 1, 0]]
        if self.bs_e:
            probe = np.concatenate([probe, self.e_at[[n - 1, 0], [1, 0],
                                                     [1 % self.bs_e, self.bs_e - 1]]])
        every = np.arange(len(self.keys))
        exact = self.inverse_columns(self.keys[probe], self.keys)
        looked = self.lookup(every, probe)
        err = np.abs(looked - exact).max() / np.abs(exact).max()
        if not err < 1e-9:
            raise RuntimeError(f"the cell is not invariant under shifts by a cell (lookup "
                               f"error {err:.1e}): use the solver 'schur'")
        self.check_error = float(err)

    # -- lookups ----------------------------------------------------------------------------

    def _Kv(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """K#[A, B] (A, B positions of velocity unknowns): (len(A), len(B)). A column b above
        y = H/2 is read from its image b', at a's image a', times s_a s_b (module
        docstring)."""
        gx, gy, gc = self.grid
        t = gx.dtype.type
        nx, ny = t(2 * self.n), t(2 * self.n + 1)       # 2n is also y's image: y' = 2n - y
        pb = gx[B] % 2
        up = gy[B] > self.n                              # columns read from their image
        # flat index into Kref: the column b's part, then a's node shifted by b's cell; the
        # first two by x index (nx rows), then at each a's (or a' for b')
        col = self.local[self._column(B)]
        if self.shared and (col < 0).any():
            raise RuntimeError("a column of K# held by another rank was read")
        col *= nx * ny * 2
        off = np.arange(nx, dtype=gx.dtype)[:, None] - (gx[B] - pb)[None, :]
        off += nx * (off < 0)
        off *= ny * 2
        off += col[None, :]
        d = off[gx[A]]
        if not up.any():
            d += (gy[A] * 2 + gc[A])[:, None]
            return np.take(self.Kref_flat, d)
        d += np.where(up, ((nx - gy[A]) * 2 + gc[A])[:, None], (gy[A] * 2 + gc[A])[:, None])
        out = np.take(self.Kref_flat, d)
        turn = (gc[A] == 1)[:, None] != (gc[B] == 1)[None, :]     # s_a s_b = -1
        turn &= up[None, :]
        np.negative(out, out=out, where=turn)
        return out

    def _Ke(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """K#[A, B] (A any positions, B e's): Ke's column of b (its side and component at
        x = 0), at the row of a's node shifted by b's cell (:meth:`_layout`)."""
        d = self.gx[A][:, None] - self.gx[B][None, :]
        d += 2 * self.n * (d < 0)
        d *= self.stride[A][:, None]
        d += self.base[A][:, None] + self.col[B][None, :]
        return np.take(self.Ke_flat, d)

    def _K(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """K#[A, B] (A, B positions in keys): (len(A), len(B)); an entry with an e unknown
        is read from e's column (b's, else a's), the same entry for K#[b, a]."""
        ea, eb = self.is_e[A], self.is_e[B]
        if not (ea.any() or eb.any()):
            return self._Kv(A, B)
        r = self.mine[0]                         # e's rows and columns are set after
        out = self._Kv(np.where(ea, r, A), np.where(eb, r, B))
        if ea.any():
            out[ea] = self._Ke(B, A[ea]).T
        if eb.any():
            out[:, eb] = self._Ke(A, B[eb])
        return out

    def _K_any(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """K#[A, B] for any A, B: :meth:`_K`, or, with K# shared, each column from its rank
        and summed over the ranks (collective; exact: one term an entry)."""
        if not self.shared:
            return self._K(A, B)
        own = self.rank_of(B) == self.comm.rank
        out = np.zeros((len(A), len(B)))
        if own.any():
            out[:, own] = self._K(A, B[own])
        self.comm.Allreduce(MPI.IN_PLACE, [out, MPI.DOUBLE], op=MPI.SUM)
        return out

    def lookup(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """G[A, B] (A, B positions in keys): the transpose of G[B, A] bit for bit, and each
        entry the same whatever else is looked up (einsum sums in a fixed order, BLAS does
        not). Collective where K# is shared (:attr:`shared`)."""
        out = self._G2(A, B)
        out += np.einsum("ik,jk->ij", self.V[A] * self.sign, self.V[B])
        return out

    def _G2(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """G''[A, B] = G[A, B] - (V s V^T)[A, B] (A, B positions in keys): table entries
        only, the transpose of G''[B, A] bit for bit. P = I - 1 e^T is the identity on e's
        unknowns (the constant velocity, K0's null vector without the reference, has e = 0):
        no reference term on their side."""
        ea, eb = self.is_e[A], self.is_e[B]
        ca, cb = np.where(ea, 0, self.gc[A]), np.where(eb, 0, self.gc[B])
        K = self._K_any(A, B)
        Kar, Kbr = self.Kr[A], self.Kr[B]                 # K#[a, ref], K#[ref, b]^T
        at_ref = np.take(Kar, cb, axis=1)                 # at ref_c(b), ref_c(a)
        at_ref += np.take(Kbr.T, ca, axis=0)
        out = K - at_ref
        out += np.take(np.take(self.Krr, ca, axis=0), cb, axis=1)
        if ea.any():                              # K#[a, b] - K#[a, ref_c(b)]
            out[ea] = K[ea] - Kar[ea][:, cb]
        if eb.any():                              # K#[a, b] - K#[ref_c(a), b]
            out[:, eb] = K[:, eb] - Kbr[eb].T[ca]
        if ea.any() and eb.any():
            out[np.ix_(ea, eb)] = K[np.ix_(ea, eb)]
        return out

    def _entries(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """K# at the unknowns rows x cols (Gu holds K#: the reference's and the rank-|R|
        parts of G enter S as low-rank updates, :meth:`product`)."""
        return self._K(self.pos[rows], self.pos[cols])

    def product(self, B: sp.csr_matrix, M: np.ndarray | Lower, rows: int = 128) -> np.ndarray:
        """B G B^T from Gu = K#[used, used] (B's columns at Gu's slots; module docstring):
        the lower triangle of B K# B^T (:meth:`fdsusp.fem.solvers.schur.Lower.lower_product`,
        or of a dense Gu: :meth:`fdsusp.fem.solvers.schur.SchurSolver.lower_product`), the
        reference's -(c g^T + g c^T) by a symmetric rank-2k update (BLAS dsyr2k) and the
        rank-|R| rest (B V s)(B V)^T by two rank-k ones (dsyrk, one per sign of s), all by
        rows in B's own order, mirrored. S depends on the slots of Gu in the last bits (its
        block rows): a resumed run takes them as they were (:meth:`restore`)."""
        S = M.lower_product(B) if isinstance(M, Lower) else SchurSolver.lower_product(B, M, rows)
        BV, c, g = self._low_rank(B)
        # into S's lower triangle (Fortran's upper)
        out = blas.dsyr2k(-1.0, c.T, g.T, beta=1.0, c=S.T, trans=1, overwrite_c=1)
        assert np.shares_memory(out, S)
        for s in (1.0, -1.0):
            part = np.ascontiguousarray(BV[:, self.sign == s])
            if part.shape[1]:
                out = blas.dsyrk(s, part.T, beta=1.0, c=S.T, trans=1, overwrite_c=1)
                assert np.shares_memory(out, S)
        mirror_lower(S)
        return S

    def _half_slots(self) -> HalfSlots:
        """An empty Gu: whole here, or each rank's block rows (:attr:`distributed`)."""
        return HalfSlots(self.N, cache_budget(self.comm), self.height,
                         self.comm if self.distributed else None,
                         (lambda keys: self.rank_of(self.pos[keys])) if self.shared else None)

    def upper_rows(self, B: sp.csr_matrix, M: np.ndarray | Lower,
                   spans: list[list[tuple[int, int]]]) -> list[np.ndarray]:
        """The block rows a:b of this rank (``spans[rank]``) of the upper triangle of B G B^T,
        from Gu = K#[used, used] (each rank's block rows of it:
        :meth:`fdsusp.fem.solvers.schur.Lower.upper_rows`): those of B K# B^T, of the
        reference's -(c g^T + g c^T) and of the rank-|R| rest (B V s)(B V)^T
        (:meth:`product`)."""
        if isinstance(M, Lower):
            out = M.upper_rows(B, spans)
        else:
            out = SchurSolver.upper_rows(self, B, M, spans)
        BV, c, g = self._low_rank(B)
        for (a, b), R in zip(spans[self.comm.rank], out):
            # R^T (Fortran's order) += x y^T, in place: -g c^T, -c g^T and BV (BV s)^T
            for x, y, alpha in ((g, c[a:b], -1.0), (c, g[a:b], -1.0),
                                (BV, BV[a:b] * self.sign, 1.0)):
                got = blas.dgemm(alpha, x[a:], y, beta=1.0, c=R.T, trans_b=1, overwrite_c=1)
                assert np.shares_memory(got, R)
        return out

    def _low_rank(self, B: sp.csr_matrix) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """B V, c = B 1 and g = B K#[:, e] - c K#[e, e] / 2 (module docstring; B's columns at
        Gu's slots), by rows in B's own order."""
        at = self.pos[self.Gu.key[B.indices]]
        Bk = sp.csr_matrix((B.data, at, B.indptr), shape=(B.shape[0], len(self.keys)))
        c = Bk @ self.ones
        return Bk @ self.V, c, Bk @ self.Kr - c @ (0.5 * self.Krr)

    def _hold(self, used: np.ndarray, band) -> None:
        """Gu = K#[used, used], the new unknowns' entries by lookup (``band`` is not
        needed)."""
        p = self.pos[used]
        if (p < 0).any():
            raise RuntimeError("the moving rows touch unknowns other than the velocity's "
                               "and e's on the sliding sides")
        self.Gu.keep(used)
        new = self.Gu.add(used, self._entries, self.block)
        self.stats["columns"] += new
        self.stats["refills"] += int(new > 0)

    TABLES = ("Kref", "Ke", "V", "sign")

    def state(self) -> dict[str, np.ndarray]:
        """The unknowns of Gu by slot, -1 where free (its entries are looked up again at a
        resume, into the same slots)."""
        return {"Gu_keys": self.Gu.key.copy()}

    def shared_state(self) -> dict[str, np.ndarray] | None:
        """Under MPI, once: the tables K#, V and s (rank 0's; {} on the others), so that a
        resumed run looks up the same entries (they come from MUMPS's parallel factorisation,
        which differs from run to run in the last bits). Serially None: the tables are the
        same at every start; and None with K# shared over the ranks (:attr:`shared`: each
        rank's share made again at a resume)."""
        if self.comm.size == 1 or self.shared or getattr(self, "_tables_saved", False):
            return None
        self._tables_saved = True
        if self.comm.rank != 0:
            return {}
        return {f"invariant_{k}": getattr(self, k) for k in self.TABLES}

    def restore(self, cache: dict[str, np.ndarray]) -> None:
        """Take the tables, if saved, and Gu: looked up on its unknowns (a checkpoint of an
        earlier version with Gu = G itself: its unknowns looked up, as Gu now holds K#)."""
        if not self.shared and all(f"invariant_{k}" in cache for k in self.TABLES):
            for k in self.TABLES:
                setattr(self, k, cache[f"invariant_{k}"].copy())
            self._derive()
            self._tables_saved = True
        if "Gu_keys" in cache:
            self.Gu = self._half_slots()
            self.Gu.place(cache["Gu_keys"], self._entries, self.block)

    def report(self) -> str:
        s = self.stats
        return (f"{self.name} solver: {s['columns']} unknowns looked up in {s['refills']} "
                f"blocks (lookup checked to {self.check_error:.1e}); {self.factor_report()}")


class SplitInvariantSolver(InvariantSolver):
    """:class:`InvariantSolver` with the columns of K#, Gu's block rows, the block rows of S
    and its factors shared over the ranks (module docstring,
    :class:`fdsusp.fem.solvers.schur.Lower`, :mod:`fdsusp.fem.solvers.scalapack`): less
    memory a rank, the same results (the solver "invariant-split"; on one rank it is
    "invariant")."""

    name = "invariant-split"
    over_ranks = True
