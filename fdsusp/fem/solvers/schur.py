"""The saddle-point system (44) with one factorisation per run: the Schur complement of the
moving constraint rows on the fixed part K0.

    K0 = [ K   Bf^T ]      fixed rows Bf: lambda_h, the reference velocity and e's tie
         [ Bf  0    ]      across x = 0, L (they do not change in time);

    [ K0  Bm^T ] [y ]   [b0]     moving rows Bm: the mortars of u and e at the shift, the
    [ Bm  Dm   ] [mu] = [gm]     rigid rings and the disk unknowns coupled to them by Dm.

K0 is regular and is factored once. Each step:

    z  = K0^-1 b0,    S = Dm - Bm G Bm^T,    S mu = gm - Bm z,    y = K0^-1 (b0 - Bm^T mu),

with G = (K0^-1)[C, C] on the unknowns C that the moving rows touch (the velocity's, and e's on
the sliding sides). G is kept from step to step: the mortars touch the top and bottom nodes
whatever the shift, and a ring only the nodes of the cells it crosses. Columns of G are
computed in blocks of K0 solves when rows
first touch an unknown, together with a band of unknowns around each ring (``band``), so a
disk has to move about a cell before its next block; unknowns no longer near any row are
dropped then. K0 is symmetric, so a column of K0^-1 is also its row. G, and its part Gu on
the unknowns the rows touch at this step, are held in :class:`Slots`, so that unknowns come and
go without copying the rest. A step costs two solves with the factors and dense algebra of the
size of the moving rows: S is factored by its sign structure, in single precision refined in
double (:mod:`fdsusp.fem.solvers.schur_factor`).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np
import scipy.sparse as sp

from fdsusp.fem.solvers import CacheFull, Solver, memory_budget

try:                          # y += A x in place: SciPy's own kernel, private, so with a fallback
    from scipy.sparse._sparsetools import csr_matvec
except ImportError:                                         # pragma: no cover
    csr_matvec = None
from fdsusp.fem.solvers.direct import SaddleSolver
from fdsusp.fem.solvers.scalapack import ScalapackFactor
from fdsusp.fem.solvers.schur_factor import SchurFactor

__all__ = ["HalfSlots", "Lower", "SchurSolver", "Slots", "cache_budget",
           "mirror_lower"]


def cache_budget(comm) -> float:
    """Bytes the cache of K0^-1 may take on each rank of ``comm``
    (:func:`fdsusp.fem.solvers.memory_budget`)."""
    return memory_budget(comm.size)


def mirror_lower(S: np.ndarray, block: int = 256) -> None:
    """Set the upper triangle of the square S to the transpose of its lower one, in place."""
    m = len(S)
    for j in range(0, m, block):
        S[j:j + block, j + block:] = S[j + block:, j:j + block].T
        D = S[j:j + block, j:j + block]
        up = np.triu_indices(len(D), 1)
        D[up] = D.T[up]


def scatter(P: np.ndarray, rows: np.ndarray, cols: np.ndarray, part: np.ndarray) -> None:
    """P[np.ix_(rows, cols)] = part, by flat indices into P (C-contiguous): several times
    faster than numpy's two index arrays."""
    flat = rows[:, None] * P.shape[1]
    flat = flat + cols[None, :]
    view = P.view()
    view.shape = (-1,)                               # raises where a copy would be needed
    view[flat] = part


class Slots:
    """A symmetric matrix M over a changing set of unknowns, each held in a slot (a row and
    column of M), so that unknowns come and go without moving the others.

    Args:
        N: Number of unknowns (keys are 0 <= key < N).
        budget: Bytes M may take (:class:`fdsusp.fem.solvers.CacheFull` beyond).
        spare: Slots allocated per slot needed when M grows.
    """

    def __init__(self, N: int, budget: float = np.inf, spare: float = 1.25):
        self.budget = budget                           # bytes M may take
        self.spare = spare                             # slots grown per slot needed
        self.slot = np.full(N, -1, dtype=np.int64)     # slot of each unknown, -1: not held
        self.key = np.zeros(0, dtype=np.int64)         # unknown in each slot, -1: free
        self.M = np.zeros((0, 0))
        self._buf = np.zeros(0)                        # M's memory, M at its start
        self.reserve = 1.5                             # buffer per slot, per side, when new

    @property
    def size(self) -> int:
        return int(np.count_nonzero(self.key >= 0))

    def _resize(self, held: np.ndarray, cap: int) -> None:
        """M on ``cap`` slots, the ``held`` ones (ascending) first in their order, zeros
        elsewhere. In place when the buffer has room: the held rows and columns moved to the
        front, then the rows spread to the new length, backwards, so no two copies of M exist
        at once; else into a new buffer with room to grow (its untouched pages are not
        resident)."""
        k, old = len(held), len(self.key)
        if self._buf.size >= cap * cap:
            buf, M = self._buf, self.M
            for i in range(0, k, 256):                  # rows i.. from held[i..] >= i..
                rows = held[i:i + 256]
                M[i:i + len(rows), :k] = M[rows][:, held]
            for i in range(k - 1, -1, -1):              # from i * old to i * cap >= i * old
                buf[i * cap:i * cap + k] = buf[i * old:i * old + k]
                buf[i * cap + k:(i + 1) * cap] = 0.0
            buf[k * cap:cap * cap] = 0.0
        else:
            room = max(cap * cap, int(min((self.reserve * cap)**2, self.budget / 8)))
            buf = np.zeros(room)
            M = buf[:cap * cap].reshape(cap, cap)
            for i in range(0, k, 1024):                 # by rows: no third copy of M
                rows = held[i:i + 1024]
                M[i:i + len(rows), :k] = self.M[rows][:, held]
            self._buf = buf
        self.M = self._buf[:cap * cap].reshape(cap, cap)

    def has(self, keys: np.ndarray) -> np.ndarray:
        return self.slot[keys] >= 0

    def take(self, keys: np.ndarray, M: np.ndarray) -> None:
        """Hold exactly the unknowns ``keys``, in slots 0, 1, ..., with the entries M
        (copied as they are)."""
        self.slot[:] = -1
        self.key = keys.copy()
        self.slot[keys] = np.arange(len(keys))
        self._buf = np.array(M, dtype=np.float64).reshape(-1)
        self.M = self._buf.reshape(len(keys), len(keys))

    def keep(self, keys: np.ndarray) -> None:
        """Free the slots of the unknowns not in ``keys``."""
        held = self.key >= 0
        out = held & ~np.isin(self.key, keys)
        self.slot[self.key[out]] = -1
        self.key[out] = -1

    def add(self, keys: np.ndarray, entries: Callable, block: int | None = None) -> int:
        """Hold the unknowns ``keys`` (those not held yet get slots and their entries).

        Args:
            keys: Unknowns.
            entries: entries(rows, cols) -> M at the unknowns rows x cols, for cols among
                the new unknowns and rows all those held (new ones included).
            block: New unknowns per call of ``entries`` (None: all at once).

        Returns:
            The number of new unknowns.

        Raises:
            CacheFull: M would outgrow the budget (nothing is changed then).
        """
        new = keys[self.slot[keys] < 0]
        if not len(new):
            return 0
        free = np.flatnonzero(self.key < 0)
        if len(free) < len(new):                       # grow, with some to spare
            held = np.flatnonzero(self.key >= 0)
            cap = int(self.spare * max(len(held) + len(new), len(self.key)))
            if 8.0 * (cap**2 + len(self.key)**2) > self.budget:   # new and old at once
                cap = len(held) + len(new)
                if 8.0 * (cap**2 + len(self.key)**2) > self.budget:
                    raise CacheFull(f"{cap} cached unknowns need {8e-9 * cap**2:.1f} GB")
            self._resize(held, cap)
            key = np.full(cap, -1, dtype=np.int64)
            key[:len(held)] = self.key[held]
            self.key = key
            self.slot[key[:len(held)]] = np.arange(len(held))
            free = np.arange(len(held), cap)
        slots = free[:len(new)]
        self.key[slots], self.slot[new] = new, slots
        held = np.flatnonzero(self.key >= 0)
        step = block or len(new)
        for k in range(0, len(new), step):
            part = entries(self.key[held], new[k:k + step])
            self.M[held[:, None], slots[k:k + step]] = part
            self.M[slots[k:k + step, None], held] = part.T
        return len(new)


class Lower:
    """A symmetric matrix M held by its lower block triangle: block row k (rows k h to
    (k + 1) h - 1) as one (h, (k + 1) h) array up to and with its diagonal block, so that M
    takes about half the memory of the whole and grows by new block rows without moving the
    others. Only the lower triangle of a diagonal block is read (:meth:`lower_product`).

    Over the ranks of ``comm``, each rank holds only its own block rows (:meth:`owner`: each
    new one to the rank with the least so far, so that the ranks' shares of the triangle are
    equal to a block row); the others are None.

    Args:
        height: Rows h of a block row.
        comm: The ranks sharing M (None: M whole here).
    """

    def __init__(self, height: int = 512, comm=None):
        self.h, self.comm = height, comm
        self.P = 1 if comm is None else comm.size
        self.rank = 0 if comm is None else comm.rank
        self.rows: list[np.ndarray | None] = []
        self.owners: list[int] = []                        # of the block rows so far

    @property
    def shape(self) -> tuple[int, int]:
        c = self.h * len(self.rows)
        return (c, c)

    @property
    def nbytes(self) -> int:
        return sum(P.nbytes for P in self.rows if P is not None)

    def owner(self, k: int) -> int:
        """The rank holding block row k."""
        area = self.area(len(self.owners))
        while len(self.owners) <= k:
            r = int(np.argmin(area))
            area[r] += len(self.owners) + 1
            self.owners.append(r)
        return self.owners[k]

    def bytes_for(self, k: int) -> float:
        """Bytes of the largest rank's share of ``k`` block rows (the same on every rank, so
        that a budget refuses them on all ranks alike)."""
        if k:
            self.owner(k - 1)                               # dealt out up to there
        return 8.0 * self.h**2 * max(self.area(k))

    def grow(self, k: int) -> None:
        """At least ``k`` block rows (new ones zero; their untouched pages are not resident)."""
        while len(self.rows) < k:
            self.append(self.owner(len(self.rows)))

    def append(self, owner: int) -> None:
        """One more block row, held by the rank ``owner`` (zero)."""
        j = len(self.rows)
        if len(self.owners) == j:
            self.owners.append(owner)
        elif self.owners[j] != owner:                      # dealt ahead by bytes_for
            self.owners[j:] = [owner]
        self.rows.append(np.zeros((self.h, (j + 1) * self.h)) if owner == self.rank else None)

    def area(self, k: int | None = None) -> list[int]:
        """Each rank's blocks of h x h in the first ``k`` block rows (default: those made)."""
        area = [0] * self.P
        for j, r in enumerate(self.owners[:len(self.rows) if k is None else k]):
            area[r] += j + 1
        return area

    def put(self, rows: np.ndarray, cols: np.ndarray, part: np.ndarray) -> None:
        """M[rows, cols] = part and M[cols, rows] = part^T, where held (``rows`` and
        ``cols`` ascending)."""
        h = self.h
        lo = np.searchsorted(rows, h * np.arange(len(self.rows) + 1))
        at = np.searchsorted(cols, h * np.arange(len(self.rows) + 1))
        for k, P in enumerate(self.rows):
            if P is None:
                continue
            r, c = slice(lo[k], lo[k + 1]), slice(0, at[k + 1])  # rows in block row k
            if lo[k + 1] > lo[k] and at[k + 1]:
                scatter(P, rows[r] - k * h, cols[c], part[r, c])
            c = slice(at[k], at[k + 1])                    # columns in block row k: as rows
            if at[k + 1] > at[k] and lo[k + 1]:
                scatter(P, cols[c] - k * h, rows[:lo[k + 1]], part[:lo[k + 1], c].T)

    def lower_product(self, B: sp.csr_matrix, block: int = 256) -> np.ndarray:
        """The lower triangle of B M B^T (the upper one is not set), B sparse with M's columns.

        With M = L + L^T, L the block rows with the upper triangle of their diagonal blocks
        left out and the diagonal halved, B M B^T = X + X^T, X = sum_k B_k L_k B_{<=k}^T
        (B_k: B's columns of block row k, B_{<=k}: those up to its end). Each block row is read
        once, by the rows of B that touch it, so about half the memory traffic of B M B^T
        with M whole; the lower triangle is X + X^T there, exactly symmetric."""
        X = self._terms(B)
        for i in range(0, len(X), block):                 # lower triangle of X + X^T
            for j in range(0, i + 1, block):
                X[i:i + block, j:j + block] += X[j:j + block, i:i + block].T
        return X

    def upper_rows(self, B: sp.csr_matrix, spans: list[list[tuple[int, int]]],
                   tile: int = 256) -> list[np.ndarray]:
        """The block rows of the upper triangle of B M B^T held here (B sparse with M's
        columns), M shared over the ranks: for each block row a:b of rank r (``spans[r]``),
        (X + X^T)[a:b, a:] of each rank's sum X of its block rows' terms
        (:meth:`lower_product`), summed over the ranks into rank r, a block row a message (a
        reduce to its rank, in place: MPI's buffers then hold a block row, where a
        reduce-scatter would take a copy of all of X). Returns this rank's, in the order of
        ``spans[rank]``."""
        X = self._terms(B)
        m = len(X)
        rows = sorted((a, b, r) for r, own in enumerate(spans) for a, b in own)
        mine: dict[tuple[int, int], np.ndarray] = {}
        spare = np.empty(max((b - a) * (m - a) for a, b, _ in rows) if rows else 0)
        for a, b, r in rows:
            T = np.empty((b - a, m - a)) if r == self.rank else \
                spare[:(b - a) * (m - a)].reshape(b - a, m - a)
            for j in range(0, m - a, tile):                 # X[a:b, a:] + X[a:, a:b]^T
                k = min(j + tile, m - a)
                np.add(X[a:b, a + j:a + k], X[a + j:a + k, a:b].T, out=T[:, j:k])
            if self.P > 1:
                if r == self.rank:
                    self.comm.Reduce(MPI.IN_PLACE, [T, MPI.DOUBLE], op=MPI.SUM, root=r)
                else:
                    self.comm.Reduce([T, MPI.DOUBLE], None, op=MPI.SUM, root=r)
            if r == self.rank:
                mine[a, b] = T
        return [mine[a, b] for a, b in spans[self.rank]]

    def _terms(self, B: sp.csr_matrix) -> np.ndarray:
        """X = sum_k B_k L_k B_{<=k}^T over this rank's block rows (:meth:`lower_product`)."""
        m, h = B.shape[0], self.h
        Bc = B.tocsc()
        X = np.zeros((m, m))
        for k, P in enumerate(self.rows):
            if P is None:
                continue
            a, b = k * h, (k + 1) * h
            Bk = Bc[:, a:b]
            rk = np.unique(Bk.indices)                     # the rows of B that touch it
            if not len(rk):
                continue
            Bk = Bk.tocsr()[rk]
            W = Bk @ P                                     # (B_k L_k)[rk], diagonal block next
            D = np.tril(P[:, a:b], -1)
            D[np.diag_indices(h)] = 0.5 * np.diagonal(P[:, a:b])
            W[:, a:] = Bk @ D
            Ble = Bc[:, :b].tocsr()
            for r, w in zip(rk, W):                        # X[rk] += W B_{<=k}^T, by rows (W^T
                if csr_matvec is None:                     # whole would be a transposed copy)
                    X[r] += Ble @ w
                else:                                      # X[r] += Ble w in place
                    csr_matvec(m, b, Ble.indptr, Ble.indices, Ble.data, w, X[r])
        return X


class HalfSlots(Slots):
    """:class:`Slots` with M held by its lower block triangle (:class:`Lower`): half the
    memory, and growth by new block rows, never a copy. Slots are numbered as in
    :class:`Slots`, so B M B^T depends on which slot holds which unknown only in the last
    bits (the split by block rows): :meth:`place` restores a layout.

    Over the ranks of ``comm`` the slots are the same on every rank and each rank holds
    and fills only its own block rows (:class:`Lower`): its share of the entries. With
    ``klass`` each unknown has its rank: it gets a slot in a block row of that rank (so a
    rank's rows are its own unknowns'), new block rows going to the rank with the least of
    the triangle among those short of slots.

    Args:
        N: Number of unknowns (keys are 0 <= key < N).
        budget: Bytes M may take (:class:`fdsusp.fem.solvers.CacheFull` beyond; a rank's).
        height: Rows of a block row of M.
        comm: The ranks sharing M (None: M whole here).
        klass: klass(keys) -> the rank of each unknown (None: any slot).
    """

    M: Lower                                               # type: ignore[assignment]

    def __init__(self, N: int, budget: float = np.inf, height: int = 512, comm=None,
                 klass: Callable[[np.ndarray], np.ndarray] | None = None):
        super().__init__(N, budget, spare=1.0)
        self.M = Lower(height, comm)
        self.klass = klass if self.M.P > 1 else None

    def take(self, keys: np.ndarray, M: np.ndarray) -> None:
        raise NotImplementedError("HalfSlots are looked up again (place), not copied")

    def _room(self, cap: int) -> None:
        """Block rows for at least ``cap`` slots (the new slots free).

        Raises:
            CacheFull: M would outgrow the budget.
        """
        k = -(-cap // self.M.h)
        if self.M.bytes_for(k) > self.budget:
            raise CacheFull(f"{cap} cached unknowns need {1e-9 * self.M.bytes_for(k):.1f} GB")
        self.M.grow(k)
        key = np.full(k * self.M.h, -1, dtype=np.int64)
        key[:len(self.key)] = self.key
        self.key = key

    def _fill(self, slots: np.ndarray, entries: Callable, block: int | None) -> None:
        """The entries of the unknowns at ``slots`` with every unknown held (over the
        ranks: in this rank's block rows only)."""
        held = np.flatnonzero(self.key >= 0)
        step = block or len(slots)
        if self.M.P > 1:
            return self._fill_mine(held, np.sort(slots), entries, step)
        for k in range(0, len(slots), step):
            part = slots[k:k + step]
            self.M.put(held, part, entries(self.key[held], self.key[part]))

    def _fill_mine(self, held: np.ndarray, slots: np.ndarray, entries: Callable,
                   step: int, group: int = 64) -> None:
        """:meth:`_fill` in this rank's block rows, each entry looked up with a column in
        them: for the new unknowns z in this rank's block rows, entries(rows, z) at the held
        rows of the triangle's entries (rows up to z's block row, and this rank's after);
        for the other z, entries(z, rows) at this rank's held rows from z's block row on (so
        with ``klass`` a rank reads only its own unknowns' columns). The z go by whole block
        rows, at least ``group`` and at most ``step`` a lookup. The lookup gives each entry
        the same bit for bit, whatever is looked up with it, and G[b, a] = G[a, b]."""
        M, h, key = self.M, self.M.h, self.key
        mine = np.array([P is not None for P in M.rows])
        at = held // h
        own = held[mine[at]]                               # this rank's held rows
        here = mine[slots // h]
        for z, rows_of in ((slots[here], True), (slots[~here], False)):
            zb, first = z // h, 0
            while first < len(z):                          # z[first:last], whole block rows
                end = np.searchsorted(zb, zb[min(first + group, len(z)) - 1], side="right")
                last = min(max(end, first + 1), first + step, len(z))
                zc, lo, hi = z[first:last], zb[first], zb[last - 1]
                first = last
                if rows_of:                                 # z's columns
                    rows = held[(at <= hi) | (mine[at] & (at >= lo))]
                    M.put(rows, zc, entries(key[rows], key[zc]))
                else:                                       # my rows' columns
                    rows = own[own >= lo * h]
                    if len(rows):
                        M.put(rows, zc, entries(key[zc], key[rows]).T)

    def add(self, keys: np.ndarray, entries: Callable, block: int | None = None) -> int:
        """As :meth:`Slots.add` (the new unknowns in the lowest free slots)."""
        new = keys[self.slot[keys] < 0]
        if not len(new):
            return 0
        if self.klass is not None:
            slots = self._by_rank(new)
        else:
            free = np.flatnonzero(self.key < 0)
            if len(free) < len(new):
                self._room(len(self.key) - len(free) + len(new))
                free = np.flatnonzero(self.key < 0)
            slots = free[:len(new)]
        self.key[slots], self.slot[new] = new, slots
        self._fill(slots, entries, block)
        return len(new)

    def _by_rank(self, new: np.ndarray) -> np.ndarray:
        """Slots for the unknowns ``new`` in block rows of their ranks (:attr:`klass`), the
        lowest free ones, new block rows made where a rank is short.

        Raises:
            CacheFull: M would outgrow the budget (nothing is changed then).
        """
        M, h = self.M, self.M.h
        rank = self.klass(new)
        owner = np.repeat(M.owners[:len(M.rows)], h)
        free = self.key < 0
        short = [int(np.count_nonzero(rank == r)) - int(np.count_nonzero(free & (owner == r)))
                 for r in range(M.P)]
        area = M.area()
        more: list[int] = []                               # the new block rows' ranks
        while max(short) > 0:
            r = min((r for r in range(M.P) if short[r] > 0), key=lambda r: (area[r], r))
            area[r] += len(M.rows) + len(more) + 1
            short[r] -= h
            more.append(r)
        if 8.0 * h * h * max(area) > self.budget:
            raise CacheFull(f"{self.size + len(new)} cached unknowns need "
                            f"{8e-9 * h * h * max(area):.1f} GB a rank")
        for r in more:
            M.append(r)
        if more:
            key = np.full(len(M.rows) * h, -1, dtype=np.int64)
            key[:len(self.key)] = self.key
            self.key = key
            owner = np.repeat(M.owners[:len(M.rows)], h)
        slots = np.empty(len(new), dtype=np.int64)
        for r in range(M.P):
            on = rank == r
            slots[on] = np.flatnonzero((self.key < 0) & (owner == r))[:np.count_nonzero(on)]
        return slots

    def place(self, key: np.ndarray, entries: Callable, block: int | None = None) -> None:
        """Hold the unknowns ``key`` at those slots (-1: free), as :attr:`key` was: a layout
        kept (a checkpoint's), so that B M B^T is formed as it was bit for bit."""
        self.slot[:] = -1
        self.key = np.zeros(0, dtype=np.int64)
        if self.klass is not None:
            owners = self._owners_of(key)
            if owners is None:                          # not by rank: slots given anew
                self.add(key[key >= 0], entries, block)
                return
            for r in owners:
                self.M.append(r)
            self.key = np.full(len(owners) * self.M.h, -1, dtype=np.int64)
        else:
            self._room(len(key))
        self.key[:len(key)] = key
        held = np.flatnonzero(self.key >= 0)
        self.slot[self.key[held]] = held
        self._fill(held, entries, block)

    def _owners_of(self, key: np.ndarray) -> list[int] | None:
        """The rank of each block row of the layout ``key`` (:meth:`place`): that of its
        unknowns, or, with none, the rank with the least of the triangle so far; None where
        a block row holds unknowns of two ranks (a layout made without :attr:`klass`)."""
        h, owners = self.M.h, []
        area = [0] * self.M.P
        for j in range(-(-len(key) // h)):
            part = key[j * h:(j + 1) * h]
            ranks = np.unique(self.klass(part[part >= 0]))
            if len(ranks) > 1:
                return None
            r = int(ranks[0]) if len(ranks) else int(np.argmin(area))
            area[r] += j + 1
            owners.append(r)
        return owners


class SchurSolver(Solver):
    """Solves of K bordered by fixed and moving constraint rows, K0 factored once (the
    solver "schur"; it raises :class:`fdsusp.fem.solvers.CacheFull` when the cache of K0^-1
    would outgrow :func:`cache_budget`).

    Args:
        K: Assembled block matrix (square, monolithic numbering).
        comm: Its communicator.
        B_fixed: The fixed rows (every rank holds them).
        options: Extra PETSc options of the factorisation of K0 (prefix ``fdsusp_saddle_``).
        block: Columns of K0^-1 computed per multi-RHS solve.
    """

    def __init__(self, K: PETSc.Mat, comm, B_fixed: sp.csr_matrix, options: dict | None = None,
                 block: int = 256):
        self.comm, self.block = comm, block
        self.K0 = SaddleSolver(K, comm, options=options)
        self.K0.set_rows(B_fixed)
        self.K0.factor()
        self.N = K.getSize()[0]
        self.lo, self.hi = self.K0.A.getOwnershipRange()
        self.G = Slots(self.N, cache_budget(comm))   # (K0^-1)[C, C] on the cached unknowns C
        # its copy on the unknowns the moving rows touch now
        self.Gu: Slots = Slots(self.N)
        #: columns of K0^-1 computed, the blocks of them, the seconds they took, and the
        #: columns dropped from the cache
        self.stats = {"columns": 0, "refills": 0, "seconds": 0.0, "dropped": 0}
        #: the factorisations of S by precision (SchurFactor.kind) and refinement steps
        self.factors = {"single": 0, "double": 0, "lu": 0, "scalapack": 0,
                        "scalapack_double": 0, "gathered": 0,
                        "steps": 0, "solves": 0}
        self._saved_refills = -1                        # at the last shared_state()
        #: S factored over the ranks (ScaLAPACK), not on every rank whole
        self.distributed = comm.size > 1 and self.over_ranks
        self.factor: SchurFactor | ScalapackFactor | None = None      # that of this step
        self.grids: tuple | None = None                 # BLACS's, when S is over the ranks

    name = "schur"
    #: Under MPI, S formed by rows and factored over the ranks
    #: (:mod:`fdsusp.fem.solvers.scalapack`) rather than whole on every rank, and the
    #: invariant solver's Gu shared by block rows and K# by columns: less memory a rank (0.56
    #: of one rank's at 48 disks, n = 100, two ranks), so on in the solver "invariant-split"
    #: (the schur solver's caches stay whole on every rank either way)
    over_ranks = False

    def state(self) -> dict[str, np.ndarray]:
        """The small cache Gu (each rank's own copy)."""
        return self.cache("Gu")

    def shared_state(self) -> dict[str, np.ndarray] | None:
        """The cache G when it changed since the last call (rank 0's; {} on the others)."""
        if self.stats["refills"] == self._saved_refills:
            return None
        self._saved_refills = int(self.stats["refills"])
        return self.cache("G") if self.comm.rank == 0 else {}

    def report(self) -> str:
        s = self.stats
        return (f"schur solver: {s['columns']} columns of K0^-1 in {s['refills']} blocks, "
                f"{s['seconds']:.1f} s; {self.factor_report()}")

    def factor_report(self) -> str:
        """How S was factored (:class:`fdsusp.fem.solvers.schur_factor.SchurFactor`), for
        report()."""
        f = self.factors
        kinds = ", ".join(f"{f[k]} {k}" for k in self.factors
                          if k not in ("steps", "solves") and f[k])
        steps = f["steps"] / max(f["solves"], 1)
        return f"S factored {kinds or 'never'}, {steps:.1f} refinement steps a solve"

    def cache(self, *names: str) -> dict[str, np.ndarray]:
        """The cached parts of K0^-1, "G" and (or) "Gu", by unknown (for a checkpoint)."""
        out = {}
        for name in names:
            C = getattr(self, name)
            held = np.flatnonzero(C.key >= 0)
            held = held[np.argsort(C.key[held])]
            out[f"{name}_keys"], out[name] = C.key[held], C.M[np.ix_(held, held)]
        return out

    def restore(self, cache: dict[str, np.ndarray]) -> None:
        """Take the caches of :meth:`cache` (written by the same number of ranks). They are
        taken as they were, not quite symmetric, so that the run goes on bitwise as if it
        had not stopped."""
        for name, C in (("G", self.G), ("Gu", self.Gu)):
            if name not in cache:
                continue
            assert isinstance(C, Slots)                 # whole on every rank here
            C.take(cache[f"{name}_keys"], cache[name])
        self._saved_refills = int(self.stats["refills"])

    def set_rows(self, B: sp.csr_matrix, D: sp.csr_matrix | None = None,
                 fixed: np.ndarray | None = None,
                 band: Callable[[], np.ndarray] | None = None) -> None:
        """Take the rows of this step.

        Args:
            B: (m, N) all constraint rows (every rank), the fixed ones at ``fixed`` equal to
                ``B_fixed``.
            D: (m, m) coupling among the multiplier-block unknowns, or None.
            fixed: Positions of the fixed rows in B.
            band: Unknowns worth caching besides those B touches now (called only when B
                touches unknowns not yet cached).
        """
        m = B.shape[0]
        self.m, self.fixed = m, np.asarray(fixed)
        moving = np.setdiff1d(np.arange(m), self.fixed)
        Bm = B[moving].tocsr()
        # the rows touching velocities first, then the bodies' unknowns (SchurFactor)
        touch = np.diff(Bm.indptr) > 0
        order = np.concatenate([np.flatnonzero(touch), np.flatnonzero(~touch)])
        self.moving, Bm = moving[order], Bm[order]
        # the touched unknowns, in the order the rows first touch them (given slots in that
        # order, a ring's unknowns sit together: InvariantSolver's S from Gu's block rows)
        first = np.unique(Bm.indices, return_index=True)[1]
        used = Bm.indices[np.sort(first)]
        self._hold(used, band)
        self.used = used
        # Bm with its columns at the slots of Gu
        self.Bc = sp.csr_matrix((Bm.data, self.Gu.slot[Bm.indices], Bm.indptr),
                                shape=(len(self.moving), len(self.Gu.key)))
        Dm = None if D is None else D[self.moving][:, self.moving].tocoo()
        if self.factor is not None:                     # freed before the next S is formed
            self.factor.destroy()
            self.factor = None
        if self.distributed:
            return self._factor_over_ranks(int(np.count_nonzero(touch)), Dm)
        S = self.product(self.Bc, self.Gu.M)
        np.negative(S, out=S)                           # in place: no second S
        if Dm is not None:                              # its few entries, not a dense copy
            S[Dm.row, Dm.col] += Dm.data
        self.factor = SchurFactor(S, int(np.count_nonzero(~touch)))

    def _factor_over_ranks(self, na: int, Dm: sp.coo_matrix | None) -> None:
        """S factored over the ranks (:class:`fdsusp.fem.solvers.scalapack.ScalapackFactor`),
        each rank forming its own block rows of A = Dm[a, a] - Ba G Ba^T (of its upper
        triangle), and C, Z (from Dm)."""
        if self.grids is None:                          # made once, freed by destroy()
            self.grids = ScalapackFactor.grids(self.comm)
        F = ScalapackFactor(na, self.comm, grids=self.grids)
        spans = [F.spans_of(na, self.comm, F.block, r) for r in range(self.comm.size)]
        parts = self.upper_rows(self.Bc[:na], self.Gu.M, spans)
        for R in parts:
            np.negative(R, out=R)                       # in place: no second copy
        nb = len(self.moving) - na
        C, Z = np.zeros((na, nb)), np.zeros((nb, nb))
        if Dm is not None:                              # symmetric: its upper triangle in A
            for (a, b), R in zip(F.spans, parts):
                at = (Dm.row >= a) & (Dm.row < b) & (Dm.col >= a) & (Dm.col < na)
                np.add.at(R, (Dm.row[at] - a, Dm.col[at] - a), Dm.data[at])
            top, right = Dm.row < na, Dm.col >= na
            np.add.at(C, (Dm.row[top & right], Dm.col[top & right] - na), Dm.data[top & right])
            low = ~top & right
            np.add.at(Z, (Dm.row[low] - na, Dm.col[low] - na), Dm.data[low])
        F.factor(parts, C, Z)
        self.factor = F

    def upper_rows(self, B: sp.csr_matrix, M: np.ndarray,
                   spans: list[list[tuple[int, int]]]) -> list[np.ndarray]:
        """The block rows a:b of this rank (``spans[rank]``) of the upper triangle of
        B M B^T, (B M B^T)[a:b, a:], for a sparse B and a symmetric dense M."""
        out = []
        for a, b in spans[self.comm.rank]:
            BM = B[a:b] @ M
            out.append(np.ascontiguousarray((B[a:] @ np.ascontiguousarray(BM.T)).T))
        return out

    def product(self, B: sp.csr_matrix, M: np.ndarray, rows: int = 128) -> np.ndarray:
        """B M B^T for a sparse B and a symmetric dense M, exactly symmetric
        (:meth:`lower_product` and its mirror)."""
        S = SchurSolver.lower_product(B, M, rows)
        mirror_lower(S)
        return S

    @staticmethod
    def lower_product(B: sp.csr_matrix, M: np.ndarray, rows: int = 128) -> np.ndarray:
        """The lower triangle of B M B^T (by blocks of ``rows`` columns; the upper one is not
        set), by blocks of ``rows`` rows of B M (whose transpose, as a whole, would be copied
        at once: 1 s of the 3 s of a 48-disk step at n = 100)."""
        m = B.shape[0]
        S = np.empty((m, m))
        for i in range(0, m, rows):
            BM = B[i:i + rows] @ M
            S[i:, i:i + rows] = B[i:] @ np.ascontiguousarray(BM.T)
        return S

    def _hold(self, used: np.ndarray, band: Callable[[], np.ndarray] | None) -> None:
        """Hold (K0^-1)[used, used] in Gu, from the cache G (refilled when needed)."""
        if not self.G.has(used).all():
            self._refill(used if band is None else np.union1d(used, band()), used)
        # the touched unknowns change only when a ring point enters another cell
        assert isinstance(self.Gu, Slots)
        self.Gu.keep(used)
        G = self.G
        self.Gu.add(used, lambda rows, cols: G.M[np.ix_(G.slot[rows], G.slot[cols])])

    def _fits(self, want: np.ndarray, used: np.ndarray) -> bool:
        """Whether caching ``want`` keeps G (during its growth, old and new) and Gu within
        the budget."""
        cap = len(self.G.key)
        g = cap**2 if len(want) <= cap else (1.25 * len(want))**2 + cap**2
        return 8.0 * (g + 1.25**2 * len(used)**2) <= self.G.budget

    def _refill(self, want: np.ndarray, used: np.ndarray) -> None:
        """Cache the unknowns ``want`` (falling back to ``used`` alone when the band does not
        fit the budget), dropping the others.

        Raises:
            CacheFull: not even ``used`` fits.
        """
        t0 = time.perf_counter()
        n0 = self.G.size
        if want is not used and not self._fits(want, used):
            want = used                                 # no band then
        if not self._fits(want, used):
            raise CacheFull(f"the moving rows touch {len(want)} unknowns: their block of "
                            f"K0^-1 needs {8e-9 * len(want)**2:.1f} GB per rank, over the "
                            f"budget of {1e-9 * self.G.budget:.1f} GB (FDSUSP_SCHUR_GB)")
        self.G.keep(want)
        self.stats["dropped"] += n0 - self.G.size
        def entries(rows, cols):
            return self.inverse_columns(cols, rows)

        self.stats["columns"] += self.G.add(want, entries, self.block)
        self.stats["refills"] += 1
        self.stats["seconds"] += time.perf_counter() - t0

    def inverse_columns(self, cols: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """(K0^-1)[rows, cols] by one multi-RHS solve (every rank gets all of it)."""
        k = len(cols)
        E = sp.csr_matrix((np.ones(k), cols, np.arange(k + 1)), shape=(k, self.N))
        return self.solve_columns(E, rows)

    def solve_columns(self, R: sp.csr_matrix, rows: np.ndarray) -> np.ndarray:
        """(K0^-1 R^T)[rows, :] by one multi-RHS solve, R (k, N) the right-hand sides as rows
        (every rank holds all of R, and gets all of the result).

        Serially the right-hand sides go to MUMPS as a sparse matrix (ICNTL(20) = 1), which
        prunes the forward solve (2.4 times faster at n = 50 for unit columns); MUMPS refuses
        that under MPI here, where they go dense.
        """
        k, comm = R.shape[0], self.comm
        R = R.tocsr()
        R.sort_indices()
        R = sp.csr_matrix((R.data, R.indices, R.indptr), shape=(k, self.K0.A.getSize()[0]))
        X = PETSc.Mat().createDense(((self.hi - self.lo, PETSc.DECIDE), (PETSc.DECIDE, k)),
                                    comm=comm)
        X.setUp()
        if comm.size == 1:
            Et = PETSc.Mat().createAIJ((k, self.hi), comm=comm,
                                       csr=(R.indptr.astype(PETSc.IntType),
                                            R.indices.astype(PETSc.IntType), R.data))
            Et.assemble()
            E = PETSc.Mat().createTranspose(Et)
        else:
            Et = None
            E = X.duplicate()
            arr = E.getDenseArray()
            arr[:] = R[:, self.lo:self.hi].T.toarray()
            E.assemble()
        self.K0.factor_matrix().matSolve(E, X)
        x = X.getDenseArray()
        own = (rows >= self.lo) & (rows < self.hi)
        out = np.zeros((len(rows), k))
        out[own] = x[rows[own] - self.lo]
        for M in (E, X, Et):
            if M is not None:
                M.destroy()
        if comm.size > 1:                          # each row on one rank: in place, unpickled
            comm.Allreduce(MPI.IN_PLACE, [out, MPI.DOUBLE], op=MPI.SUM)
        return out

    def _gather_x(self, y: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """Values of the distributed K-part y (owned array) at global indices idx."""
        own = (idx >= self.lo) & (idx < self.hi)
        out = np.zeros(len(idx))
        out[own] = y[idx[own] - self.lo]
        return self.comm.allreduce(out, op=MPI.SUM) if self.comm.size > 1 else out

    def destroy(self) -> None:
        """Free the factorisation of K0 (:meth:`fdsusp.fem.solvers.direct.SaddleSolver.destroy`)
        and a distributed one of S."""
        self.K0.destroy()
        if self.factor is not None:
            self.factor.destroy()
        for g in self.grids or ():
            g.exit()
        self.grids = None

    def solve(self, b: PETSc.Vec, g: np.ndarray):
        """Solve with the rows of :meth:`set_rows`.

        Args:
            b: Right-hand side of the K rows (owned values are read).
            g: (m,) right-hand side of all constraint rows (every rank).

        Returns:
            (x, mult): this rank's owned solution of the K rows, and all multipliers (every rank),
            as :meth:`fdsusp.fem.solvers.direct.SaddleSolver.solve` returns them.
        """
        gf, gm = g[self.fixed], g[self.moving]
        z, _ = self.K0.solve(b, gf)
        zu = np.zeros(len(self.Gu.key))
        zu[self.Gu.slot[self.used]] = self._gather_x(z, self.used)
        f = self.factor
        mu = f.solve(gm - self.Bc @ zu)
        if len(f.steps) == 1:                           # its first solve: the kind is known
            self.factors[f.kind] += 1
        self.factors["steps"] += f.steps[-1]
        self.factors["solves"] += 1
        if self.comm.size > 1:                          # the same on every rank
            mu = self.comm.bcast(mu, root=0)
        r = b.copy()
        own = (self.used >= self.lo) & (self.used < min(self.hi, self.N))
        arr = r.getArray()
        arr[self.used[own] - self.lo] -= (self.Bc.T @ mu)[self.Gu.slot[self.used[own]]]
        r.setArray(arr)
        x, lf = self.K0.solve(r, gf)
        r.destroy()
        mult = np.empty(self.m)
        mult[self.fixed], mult[self.moving] = lf, mu
        return x, mult
