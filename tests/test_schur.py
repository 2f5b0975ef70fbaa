"""The factor-once solver (fdsusp.fem.solvers.schur) against the direct solve of the whole system
(fdsusp.fem.solvers.direct), which is the reference: same time series over runs whose rows
move, on any number of ranks."""


from mpi4py import MPI

import numpy as np
import pytest
import scipy.sparse as sp
from support import series
from test_invariant import used_factors

from fdsusp.fem.solvers import CacheFull
from fdsusp.fem.solvers.schur import HalfSlots, Slots
from fdsusp.parameters import Parameters
from fdsusp.run.simulation import Simulation

pytestmark = pytest.mark.mpi      # the factor-once solver over ranks

# Two disks whose rings cross the sliding top/bottom and the left/right sides during the run,
# moving far enough (in cells) for the cache of K0^-1 to be refilled and pruned
CROSSING = Parameters.of(n=16, dt=0.0125, strain=1.5, points=16, output="/dev/null",
                      disks=[[0.85, 0.9, 0.15], [0.15, 0.1, 0.15]])


@pytest.mark.parametrize("newtonian", [False, True])
def test_schur_equals_direct(newtonian):
    """Every column of the time series (bulk stress, rheology, disk motion) to 1e-8 relative,
    through refills of the cache of K0^-1 (new unknowns entering, old ones dropped)."""
    P = CROSSING.replace(newtonian=newtonian)
    ref, _ = series(P, "direct")
    got, sim = series(P, "schur")
    stats = sim.flow.solver.stats
    assert stats["refills"] >= 3 and stats["dropped"] > 0, stats
    # S by single precision at every step (whole on every rank under MPI)
    assert used_factors(sim) == {"single": len(got)}
    # the rings did cross: some collocation point was relocated at some step
    y = got[:, [sim.columns.index(f"y_{i}") for i in range(2)]]
    assert ((y + 0.15 > 1) | (y - 0.15 < 0)).any()
    keep = np.isfinite(ref).all(axis=0)
    scale = np.maximum(1.0, np.abs(ref[:, keep]))
    assert np.abs((got[:, keep] - ref[:, keep]) / scale).max() < 1e-8


def test_schur_particle_free():
    """Without disks only the mortar moves: start-up shear equals the direct solve."""
    P = Parameters.of(n=8, dt=0.025, strain=0.5, output="/dev/null")
    ref, _ = series(P, "direct")
    got, sim = series(P, "schur")
    assert sim.flow.solver.stats["refills"] == 1
    assert np.abs(got - ref).max() < 1e-10 * max(1.0, np.abs(ref).max())


def test_inverse_columns_are_the_inverse():
    """K0 times the computed columns of K0^-1 is the identity on those columns (checked on
    the assembled K0 itself, with a product independent of the factorisation)."""
    P = Parameters.of(n=4, dt=0.05, strain=0.05, output="/dev/null")
    sim = Simulation(P, MPI.COMM_WORLD)
    solver = sim.flow.solver
    K0 = solver.K0.A
    N0 = K0.getSize()[0]
    cols = np.array([0, 7, N0 // 2, N0 - 1])
    rows = np.arange(N0)
    X = solver.inverse_columns(cols, rows)                   # (N0, 4), every rank
    lo, hi = K0.getOwnershipRange()
    for k, c in enumerate(cols):
        x, y = K0.createVecs()
        x.setArray(X[lo:hi, k])
        K0.mult(x, y)
        e = np.zeros(hi - lo)
        if lo <= c < hi:
            e[c - lo] = 1.0
        assert np.abs(y.getArray() - e).max() < 1e-10


@pytest.mark.parametrize("spare", [1.05, 1.25])
def test_slots_hold_the_entries(spare):
    """Slots over random sets of unknowns coming and going (with growth, in place in the
    buffer and into a new one) hold exactly the entries of a fixed symmetric matrix at the
    unknowns held."""
    rng = np.random.default_rng(3)
    A = rng.standard_normal((600, 600))               # more rows than a block of moves
    A += A.T
    s = Slots(600, spare=spare)
    grown = {"in place": 0, "new buffer": 0}
    for it in range(60):                              # a set that grows, with ups and downs
        count = min(450, 20 + 7 * it + int(rng.integers(0, 40)))
        keys = np.sort(rng.choice(600, count, replace=False))
        s.keep(keys)
        buf, cap = s._buf, len(s.key)
        s.add(keys, lambda rows, cols: A[np.ix_(rows, cols)], block=7)
        if len(s.key) != cap:
            grown["in place" if s._buf is buf else "new buffer"] += 1
        assert s.size == len(keys) and s.has(keys).all()
        pos = s.slot[keys]
        assert np.array_equal(s.M[np.ix_(pos, pos)], A[np.ix_(keys, keys)])
    assert grown["in place"] >= 1 and grown["new buffer"] >= 1, grown


def test_half_slots_hold_the_entries():
    """HalfSlots over random sets of unknowns coming and going (growing by block rows) hold
    the entries of a fixed symmetric matrix at the unknowns held, each on or below the
    diagonal of its slots, and take place()'d layouts slot for slot; the lower triangle of
    B M B^T from them equals the dense product (the oracle: B A B^T by matrix products)."""
    rng = np.random.default_rng(4)
    A = rng.standard_normal((700, 700))
    A += A.T
    s = HalfSlots(700, height=32)
    rows = []
    for it in range(50):
        count = min(600, 15 + 9 * it + int(rng.integers(0, 40)))
        keys = np.sort(rng.choice(700, count, replace=False))
        s.keep(keys)
        s.add(keys, lambda rows, cols: A[np.ix_(rows, cols)], block=11)
        rows.append(len(s.M.rows))
        assert s.size == len(keys) and s.has(keys).all()
        pos = s.slot[keys]
        i, j = np.maximum.outer(pos, pos), np.minimum.outer(pos, pos)
        held = np.array([[s.M.rows[a // 32][a % 32, b] for a, b in zip(ra, rb)]
                         for ra, rb in zip(i, j)])
        assert np.array_equal(held, A[np.ix_(keys, keys)])
        B = sp.random(45, 700, density=0.04, random_state=it, format="csr")[:, keys]
        Bs = sp.csr_matrix((B.data, pos[B.indices], B.indptr), shape=(45, len(s.key)))
        low = np.tril_indices(45)
        ref = B @ (B @ A[np.ix_(keys, keys)]).T
        S = s.M.lower_product(Bs, block=8)
        assert np.abs(S[low] - ref[low]).max() <= 1e-13 * np.abs(ref).max()
    assert rows[-1] > rows[0] > 0 and s.M.nbytes == 8 * 32**2 * rows[-1] * (rows[-1] + 1) // 2
    again = HalfSlots(700, height=32)
    again.place(s.key, lambda rows, cols: A[np.ix_(rows, cols)], block=13)
    assert np.array_equal(again.key, s.key) and np.array_equal(again.slot, s.slot)
    assert np.array_equal(again.M.lower_product(Bs, block=8)[low], S[low])
    with pytest.raises(CacheFull, match="cached unknowns"):
        HalfSlots(700, budget=8.0 * 32**2 * 3, height=32).add(
            np.arange(100), lambda rows, cols: A[np.ix_(rows, cols)])


def test_scatter():
    """scatter writes what numpy's P[np.ix_(rows, cols)] = part writes (the oracle), and
    refuses a P it would have to copy."""
    from fdsusp.fem.solvers.schur import scatter

    rng = np.random.default_rng(5)
    P = rng.standard_normal((9, 13))
    Q = P.copy()
    rows, cols = np.array([0, 4, 5, 8]), np.array([1, 2, 7, 12, 3])
    part = rng.standard_normal((4, 5))
    P[np.ix_(rows, cols)] = part
    scatter(Q, rows, cols, part)
    assert np.array_equal(Q, P)
    with pytest.raises(AttributeError):
        scatter(Q[:, ::2], rows, cols[:3] // 2, part[:, :3])


class Ranks:
    """The size and the rank of a communicator, for what needs no messages."""

    def __init__(self, size: int, rank: int):
        self.size, self.rank = size, rank


@pytest.mark.parametrize("by_rank", [False, True])
def test_half_slots_over_the_ranks(comm, by_rank):
    """HalfSlots shared over P ranks (3 simulated here, and the real ones under MPI): the
    block rows are each held by one rank, the shares of the triangle equal to a block row,
    each rank's held entries are those of a fixed symmetric matrix as unknowns come and go,
    the ranks' terms summed give the lower triangle of the dense B A B^T, and each rank's
    block rows of the upper triangle of B M B^T (summed by a reduce each) are those of the
    dense product, every row on one rank.
    ``by_rank``: each unknown has its rank (key mod P, ``klass``), and the block rows of a
    rank hold only its unknowns (their shares then follow the unknowns, not the area)."""
    from fdsusp.fem.solvers.scalapack import ScalapackFactor

    rng = np.random.default_rng(6)
    A = rng.standard_normal((700, 700))
    A += A.T

    def entries(rows, cols):
        return A[np.ix_(rows, cols)]

    sets = [np.sort(rng.choice(700, min(600, 40 + 23 * it), replace=False)) for it in range(12)]
    B = sp.random(45, 700, density=0.04, random_state=1, format="csr")
    for ranks in [[Ranks(3, r) for r in range(3)], [comm]]:
        size = ranks[0].size

        def klass(keys, size=size):
            return keys % size

        shares = [HalfSlots(700, height=32, comm=c, klass=klass if by_rank else None)
                  for c in ranks]
        for keys in sets:
            for s in shares:
                s.keep(keys)
                s.add(keys, entries, block=11)
        keys, s = sets[-1], shares[0]
        pos = s.slot[keys]
        assert all(np.array_equal(t.slot, s.slot) for t in shares)
        owners = [[P is not None for P in t.M.rows] for t in shares]
        if len(ranks) == 1:
            owners = comm.allgather(owners[0])
        assert (np.sum(owners, axis=0) == 1).all()      # each block row on one rank
        if by_rank and size > 1:                        # of its own unknowns
            for t in shares:
                held = np.repeat([P is not None for P in t.M.rows], 32) & (t.key >= 0)
                assert held.any() and (t.key[held] % size == t.M.rank).all()
        for t in shares:                            # the entries a rank holds
            for k, P in enumerate(t.M.rows):
                if P is None:
                    continue
                held = pos[(pos >= 32 * k) & (pos < 32 * (k + 1))]
                for a in held:
                    cols = pos[pos <= a]
                    assert np.array_equal(P[a - 32 * k, cols],
                                          A[s.key[a], s.key[cols]])
        Bs = sp.csr_matrix((B[:, keys].data, pos[B[:, keys].indices], B[:, keys].indptr),
                           shape=(45, len(s.key)))
        ref = B[:, keys] @ (B[:, keys] @ A[np.ix_(keys, keys)]).T
        if len(ranks) > 1:                          # simulated: the terms summed
            X = sum(t.M._terms(Bs) for t in shares)
            low = np.tril_indices(45)
            assert np.abs((X + X.T)[low] - ref[low]).max() <= 1e-13 * np.abs(ref).max()
            area = [t.M.nbytes for t in shares]
            if not by_rank:
                assert max(area) - min(area) <= 8 * 32**2 * len(s.M.rows)
                assert all(t.M.bytes_for(len(s.M.rows)) == max(area) for t in shares)
        else:
            spans = [ScalapackFactor.spans_of(45, comm, 4, r) for r in range(comm.size)]
            assert sorted(i for own in spans for a, b in own for i in range(a, b)) \
                == list(range(45))                  # every row on one rank
            parts = s.M.upper_rows(Bs, spans, tile=7)
            assert len(parts) == len(spans[comm.rank])
            for (a, b), R in zip(spans[comm.rank], parts):
                assert np.abs(R - ref[a:b, a:]).max() <= 1e-13 * np.abs(ref).max()
            assert comm.allreduce(s.M.nbytes) == HalfSlots(700, height=32).M.bytes_for(
                len(s.M.rows))
            if not by_rank:
                assert comm.allreduce(s.M.nbytes, op=MPI.MAX) == s.M.bytes_for(len(s.M.rows))


def test_half_slots_by_rank_placed_again():
    """A layout of HalfSlots with ``klass`` (3 simulated ranks) placed again: the same slots,
    owners and entries; a layout made without ``klass`` (block rows of mixed ranks): the same
    unknowns, each block row then of one rank."""
    rng = np.random.default_rng(7)
    A = rng.standard_normal((500, 500))
    A += A.T

    def entries(rows, cols):
        return A[np.ix_(rows, cols)]

    def klass(keys):
        return keys % 3

    keys = np.sort(rng.choice(500, 300, replace=False))
    for r in range(3):
        s = HalfSlots(500, height=16, comm=Ranks(3, r), klass=klass)
        s.add(keys[:200], entries, block=7)
        s.keep(keys[50:])
        s.add(keys[50:], entries, block=7)
        again = HalfSlots(500, height=16, comm=Ranks(3, r), klass=klass)
        again.place(s.key, entries, block=5)
        assert np.array_equal(again.key, s.key) and again.M.owners == s.M.owners
        for P, Q in zip(s.M.rows, again.M.rows):
            assert (P is None and Q is None) or np.array_equal(P, Q)
        mixed = HalfSlots(500, height=16, comm=Ranks(3, r))
        mixed.add(keys, entries)
        other = HalfSlots(500, height=16, comm=Ranks(3, r), klass=klass)
        other.place(mixed.key, entries)
        held = other.key >= 0
        assert np.array_equal(np.sort(other.key[held]), keys)
        rank = np.repeat(other.M.owners, 16)
        assert (klass(other.key[held]) == rank[held]).all()


def test_over_budget_goes_on_direct(monkeypatch):
    """A cache budget too small for the touched unknowns: the run goes on with the direct
    solver, with a warning, and gives the direct time series; a budget that holds them but
    not the band gives it too."""
    P = CROSSING.replace(strain=0.25)
    ref, _ = series(P, "direct")
    for gb, kind in (("1e-4", "SaddleSolver"), ("0.02", "SchurSolver")):
        monkeypatch.setenv("FDSUSP_SCHUR_GB", gb)
        if kind == "SaddleSolver" and MPI.COMM_WORLD.rank == 0:   # rank 0 warns
            with pytest.warns(RuntimeWarning, match="direct solver"):
                got, sim = series(P, "schur")
        else:
            got, sim = series(P, "schur")
        assert type(sim.flow.solver).__name__ == kind
        if kind == "SchurSolver":                    # refilled at every new unknown
            assert sim.flow.solver.stats["refills"] > 5
        assert np.abs(got - ref).max() < 1e-8 * max(1.0, np.abs(ref).max())


def bordered_S(na: int, nb: int, cond: float, seed: int = 0):
    """A hand-built S = [A C; C^T 0] with A = -Q diag(cond^-k/(na-1)) Q^T negative definite
    of condition ``cond`` (Q random orthogonal, so that A's diagonal is about uniform and its
    scaling does not help) and C (na, nb) random of full rank: the sign structure of the
    moving rows' Schur complement (fdsusp.fem.solvers.schur_factor)."""
    rng = np.random.default_rng(seed)
    Q = np.linalg.qr(rng.standard_normal((na, na)))[0]
    A = -(Q * np.logspace(0, -np.log10(cond), na)) @ Q.T
    A = 0.5 * (A + A.T)
    C = rng.standard_normal((na, nb))
    S = np.block([[A, C], [C.T, np.zeros((nb, nb))]])
    return S


@pytest.mark.parametrize("cond, kind", [(1e4, "single"), (1e9, "double")])
def test_schur_factor_reaches_the_stated_accuracy(cond, kind):
    """S x = r for a hand-built S with a known x: the normwise backward error within the
    stated bound sqrt(m) eps (LAPACK's dsposv), and so the error in x within cond(S) times
    it; single precision where cond(A) eps_single < 1 (1e4), and at cond(A) = 1e9, where
    single precision cannot converge, the factors computed again in double."""
    from fdsusp.fem.solvers.schur_factor import EPS, SchurFactor

    na, nb = 300, 12
    S = bordered_S(na, nb, cond)
    x_true = np.random.default_rng(1).standard_normal(na + nb)
    r = S @ x_true
    f = SchurFactor(S, nb)
    x = f.solve(r)
    assert f.kind == kind
    m = na + nb
    berr = np.abs(S @ x - r).max() / (np.abs(S).sum(axis=1).max() * np.abs(x).max())
    assert berr <= np.sqrt(m) * EPS
    ev = np.abs(np.linalg.eigvalsh(S))
    assert np.abs(x - x_true).max() <= ev.max() / ev.min() * np.sqrt(m) * EPS \
        * np.abs(x_true).max()


def test_schur_factor_falls_back_to_lu():
    """An S whose velocity block is not negative definite (one eigenvalue of A flipped): LU,
    and the solution of the hand-built system to round-off."""
    from fdsusp.fem.solvers.schur_factor import SchurFactor

    S = bordered_S(80, 6, 1e3)
    w, Q = np.linalg.eigh(S[:80, :80])
    S[:80, :80] = (Q * np.where(np.arange(80) == 40, -w, w)) @ Q.T
    x_true = np.linspace(-1.0, 2.0, 86)
    f = SchurFactor(S, 6)
    x = f.solve(S @ x_true)
    assert f.kind == "lu"
    assert np.abs(x - x_true).max() < 1e-9


@pytest.mark.parametrize("cond", [1e4, 1e9])
def test_scalapack_factor_solves_over_the_ranks(cond, comm):
    """The factors of S over the ranks (ScaLAPACK's Cholesky of the scaled A, single
    precision refined in double) solve the hand-built S with a known x on every rank alike:
    normwise backward error within sqrt(m) eps (LAPACK's dsposv bound) and so the error in x
    within cond(S) times it; the same x on every rank, bit for bit. Single precision serves
    at cond 1e4; at 1e9 it does not reach the bound and A is factored again in double."""
    from fdsusp.fem.solvers.scalapack import ScalapackFactor
    from fdsusp.fem.solvers.schur_factor import EPS

    na, nb = 300, 12
    S = bordered_S(na, nb, cond)
    x_true = np.random.default_rng(1).standard_normal(na + nb)
    r = S @ x_true
    f = ScalapackFactor(na, comm, block=16)
    f.factor([S[a:b, a:na].copy() for a, b in f.spans], S[:na, na:], S[na:, na:])
    x = f.solve(r)
    assert f.kind == ("scalapack" if cond < 1e6 else "scalapack_double")
    assert comm.allreduce(sum(b - a for a, b in f.spans)) == na
    m = na + nb
    berr = np.abs(S @ x - r).max() / (np.abs(S).sum(axis=1).max() * np.abs(x).max())
    assert berr <= np.sqrt(m) * EPS
    ev = np.abs(np.linalg.eigvalsh(S))
    assert np.abs(x - x_true).max() <= ev.max() / ev.min() * np.sqrt(m) * EPS \
        * np.abs(x_true).max()
    assert all(np.array_equal(x, y) for y in comm.allgather(x))
    f.destroy()


def test_scalapack_factor_gathers_an_indefinite_A(comm):
    """An S whose velocity block is not negative definite (one eigenvalue of A flipped), its
    block rows over the ranks: the Cholesky fails in single and in double on every rank, S is
    gathered whole (the block rows mirrored) and factored by LU on every rank, and the
    hand-built system solved to round-off, the same x on every rank, bit for bit."""
    from fdsusp.fem.solvers.scalapack import ScalapackFactor

    S = bordered_S(80, 6, 1e3)
    w, Q = np.linalg.eigh(S[:80, :80])
    S[:80, :80] = (Q * np.where(np.arange(80) == 40, -w, w)) @ Q.T
    S[:80, :80] = 0.5 * (S[:80, :80] + S[:80, :80].T)
    x_true = np.linspace(-1.0, 2.0, 86)
    f = ScalapackFactor(80, comm, block=8)
    f.factor([S[a:b, a:80].copy() for a, b in f.spans], S[:80, 80:], S[80:, 80:])
    x = f.solve(S @ x_true)
    assert f.kind == "gathered" and f.serial is not None and f.serial.kind == "lu"
    assert np.array_equal(f.serial.S, S)                # the whole S from the block rows
    assert np.abs(x - x_true).max() < 1e-9
    assert all(np.array_equal(x, y) for y in comm.allgather(x))
    f.destroy()


@pytest.mark.serial
def test_moving_rows_schur_complement_signs():
    """The S the solvers form has the sign structure the factorisation assumes: on 6 disks
    its block on the rows touching velocities is negative definite and S has exactly as many
    positive eigenvalues as body unknowns (3 a disk), measured by eigenvalues."""
    from fdsusp.model.configurations import random_disks

    P = Parameters.of(n=16, dt=0.0125, strain=0.0125, output="/dev/null", solver="invariant",
                      disks=random_disks(6, 0.3, min_gap=0.02, seed=1))
    sim = Simulation(P, MPI.COMM_WORLD)
    sim.solve()
    f = sim.flow.solver.factor
    ev = np.linalg.eigvalsh(0.5 * (f.S + f.S.T))
    evA = np.linalg.eigvalsh(0.5 * (f.S[:f.na, :f.na] + f.S[:f.na, :f.na].T))
    assert f.nb == 18 and (evA < 0).all()
    assert np.count_nonzero(ev > 0) == 18 and np.count_nonzero(ev < 0) == len(ev) - 18
    assert f.kind == "single"
    sim.close()


@pytest.mark.parametrize("solver", ["schur", "invariant"])
def test_over_the_ranks_equals_direct(solver, comm, monkeypatch):
    """S formed by rows and factored over the ranks by ScaLAPACK (``over_ranks``, off by
    default): the time series of the crossing disks equal to the direct solve's to 1e-8, S
    factored that way at every step under MPI (serially S stays whole)."""
    from fdsusp.fem.solvers.schur import SchurSolver

    monkeypatch.setattr(SchurSolver, "over_ranks", True)
    P = CROSSING.replace(strain=0.5)
    ref, _ = series(P, "direct")
    got, sim = series(P, solver)
    assert used_factors(sim) == {"single" if comm.size == 1 else "scalapack": len(got)}
    keep = np.isfinite(ref).all(axis=0)
    scale = np.maximum(1.0, np.abs(ref[:, keep]))
    assert np.abs((got[:, keep] - ref[:, keep]) / scale).max() < 1e-8
