"""The Schur solver with K0^-1 looked up from the cell's invariance under shifts
(fdsusp.fem.solvers.invariant) against K0 solves and against the direct solve of the whole
system (fdsusp.fem.solvers.direct), the reference: the same time series over runs whose rings
move into other cells and across the sides, with 1, 2, 6 and 24 disks and three bodies, on any
number of ranks; resumed equal to uninterrupted; chosen by name; a cell that is not invariant
refused."""

import json
import os

from mpi4py import MPI

import numpy as np
import pytest
from support import run, series, table

from fdsusp.fem.solvers import solver_class
from fdsusp.fem.solvers.invariant import InvariantSolver
from fdsusp.model.configurations import random_disks
from fdsusp.parameters import Parameters
from fdsusp.run.runner import Runner
from fdsusp.run.simulation import Simulation

BASE = Parameters.of(n=16, dt=0.0125, output="/dev/null")
# two disks whose rings cross the sliding top/bottom and the left/right sides (test_schur.py)
CROSSING = BASE.replace(strain=1.0, points=16, disks=[[0.85, 0.9, 0.15], [0.15, 0.1, 0.15]])
CASES = {
    "1 disk": BASE.replace(strain=0.25, disks=[[0.5, 0.93, 0.2]]),
    "2 crossing": CROSSING,
    "6 disks": BASE.replace(strain=0.1, disks=random_disks(6, 0.3, min_gap=0.02, seed=1)),
    "24 disks": BASE.replace(n=25, dt=0.01, strain=0.05,
                             disks=random_disks(24, 0.3, min_gap=0.02, seed=2)),
    # an ellipse across the sliding sides, a disk astride x = 0, an ellipse inside
    "3 bodies": BASE.replace(strain=0.1, bodies=[
        {"shape": "ellipse", "center": [0.3, 0.02], "axes": [0.2, 0.1], "angle": 0.3},
        {"shape": "circle", "center": [0.0, 0.5], "radius": 0.15},
        {"shape": "ellipse", "center": [0.65, 0.62], "axes": [0.18, 0.09], "angle": -0.5}]),
}


def used_factors(sim) -> dict:
    """How often S was factored each way ({kind: count}, the kinds used)."""
    f = sim.flow.solver.factors
    return {k: v for k, v in f.items() if k not in ("steps", "solves") and v}


def close(got, ref):
    """The largest difference relative to max(1, |ref|), over the finite columns."""
    keep = np.isfinite(ref).all(axis=0)
    return np.abs((got[:, keep] - ref[:, keep]) / np.maximum(1.0, np.abs(ref[:, keep]))).max()


@pytest.mark.mpi
@pytest.mark.parametrize("newtonian, solver", [(False, "invariant"), (True, "invariant"),
                                               (False, "invariant-split")])
def test_lookup_is_the_inverse(newtonian, solver):
    """Every entry of the block of K0^-1 on the unknowns the moving rows may touch (the
    velocity's and, with e, e's on the sliding sides, which its mortar touches), looked up,
    against K0 solves of every unit column (the oracle: the factorisation itself, not the
    invariance), to 1e-11; split over the ranks, each rank holding its share of the columns
    of K# (the lookup collective)."""
    P = Parameters.of(n=6, dt=0.02, strain=0.02, output="/dev/null", solver=solver,
                      newtonian=newtonian)
    comm = MPI.COMM_WORLD
    sim = Simulation(P, comm)
    s = sim.flow.solver
    e = sim.flow.e_nodes
    sides = [] if newtonian else [e["top"].rows.ravel(), e["bottom"].rows.ravel()]
    assert sorted(s.keys) == sorted(np.concatenate([s.vel, *sides]))
    columns = 2 * (s.n + 1) * 2                  # the columns y <= H/2: the rest by the mirror
    if s.shared:                                 # each column on one rank, a share of them
        assert comm.allreduce(len(s.Kref)) == columns
        assert len(s.Kref) in (columns // comm.size, -(-columns // comm.size))
    else:
        assert s.Kref.shape[:3] == (2, s.n + 1, 2)
    every = np.arange(len(s.keys))
    exact = s.inverse_columns(s.keys, s.keys)
    looked = s.lookup(every, every)
    assert np.abs(looked - exact).max() <= 1e-11 * np.abs(exact).max()
    # the invariance is the cell's, not the lookup's: K0^-1 itself is not invariant
    v = np.arange(s.nv)
    shift = s.at[(s.gx[v] + 2) % (2 * s.n), s.gy[v], s.gc[v]]
    ex = exact[:s.nv, :s.nv]
    assert np.abs(ex[np.ix_(shift, shift)] - ex).max() > 1e-3 * np.abs(exact).max()
    sim.close()


@pytest.mark.mpi
@pytest.mark.parametrize("solver", ["invariant", "invariant-split"])
def test_lookup_is_symmetric_entry_by_entry(solver):
    """K0 is symmetric, and so is every looked-up entry, bit for bit: G[a, b] = G[b, a], and
    an entry is the same whichever other entries are looked up with it (what lets a
    checkpoint keep Gu's unknowns instead of Gu, and a rank read an entry of its rows from
    its own columns of K#)."""
    P = Parameters.of(n=6, dt=0.02, strain=0.02, output="/dev/null", solver=solver)
    sim = Simulation(P, MPI.COMM_WORLD)
    s = sim.flow.solver
    rng = np.random.default_rng(4)
    A = rng.permutation(len(s.keys))[:200]
    B = rng.permutation(len(s.keys))[:150]
    assert s.is_e[A].any() and s.is_e[B].any() and not s.is_e[A].all()   # e's and u's
    G = s.lookup(A, B)
    assert np.array_equal(s.lookup(B, A).T, G)
    for _ in range(5):
        i = np.sort(rng.choice(len(A), rng.integers(1, len(A)), replace=False))
        j = np.sort(rng.choice(len(B), rng.integers(1, len(B)), replace=False))
        assert np.array_equal(s.lookup(A[i], B[j]), G[np.ix_(i, j)])
    sim.close()


@pytest.mark.mpi
@pytest.mark.parametrize("case, height, over", [(c, 512, False) for c in CASES]
                         + [("2 crossing", 8, False), ("24 disks", 64, False),
                            ("1 disk", 8, True), ("2 crossing", 8, True),
                            ("6 disks", 64, True), ("24 disks", 64, True)])
def test_invariant_equals_direct(case, height, over, monkeypatch):
    """Every column of the time series (bulk stress, rheology, disk motion) to 1e-10
    relative, as rings move into other cells (new unknowns looked up, old ones dropped). The
    reference is the direct solve on one rank (each rank's own): under MPI the direct solve
    differs from itself in serial by up to 3.4e-10 (6 disks), this solver by 2.3e-12. Gu by
    block rows of ``height`` slots: one at these sizes, or many (S from them all); with
    ``over`` the solver "invariant-split": under MPI Gu's block rows shared over the ranks
    and S factored over them (ScaLAPACK)."""
    monkeypatch.setattr(InvariantSolver, "height", height)
    P = CASES[case]
    ref, _ = series(P, "direct", MPI.COMM_SELF)
    got, sim = series(P, "invariant-split" if over else "invariant")
    # sigma11 and sigma22 carry the pressure level, the worst-conditioned direction (set by
    # one collocation row): 24 disks at n = 25 give 5e-11 there serially, 1.2e-10 on two
    # ranks, while N1 = sigma11 - sigma22 and every other column agree to 4e-12
    level = [sim.columns.index(c) for c in ("sigma11", "sigma22")]
    rest = [k for k in range(len(sim.columns)) if k not in level]
    assert close(got[:, rest], ref[:, rest]) < 1e-10
    assert close(got[:, level], ref[:, level]) < 1e-9
    s = sim.flow.solver
    assert len(s.Gu.M.rows) >= (5 if height < 512 else 1)       # block rows of Gu
    assert s.is_e[s.pos[s.used]].any()           # e's mortar: e's unknowns looked up too
    stats = s.stats
    assert stats["refills"] >= 2, stats
    # S by its single-precision Cholesky factors at every step (fdsusp.fem.solvers.schur_factor),
    # on every rank under MPI, or over them (fdsusp.fem.solvers.scalapack)
    split = over and MPI.COMM_WORLD.size > 1
    assert used_factors(sim) == {"scalapack" if split else "single": len(got)}
    if split:                                     # each rank holds its block rows of Gu,
        held = [P is not None for P in s.Gu.M.rows]   # of its own unknowns
        assert (np.sum(MPI.COMM_WORLD.allgather(held), axis=0) == 1).all()
        h, key = s.Gu.M.h, s.Gu.key
        mine = np.repeat(held, h) & (key >= 0)
        assert mine.any() and (s.rank_of(s.pos[key[mine]]) == MPI.COMM_WORLD.rank).all()
    if case == "2 crossing":               # some ring point was relocated
        y = got[:, [sim.columns.index(f"y_{i}") for i in range(2)]]
        assert ((y + 0.15 > 1) | (y - 0.15 < 0)).any()


@pytest.mark.mpi
def test_particle_free():
    """Without disks only the mortar moves: start-up shear equals the direct solve."""
    P = BASE.replace(n=8, dt=0.025, strain=0.25)
    ref, _ = series(P, "direct")
    got, _ = series(P, "invariant")
    assert close(got, ref) < 1e-12


@pytest.mark.mpi
@pytest.mark.parametrize("height, over", [(512, False), (8, False), (8, True)])
def test_resume_equals_uninterrupted(shared_tmp, comm, height, over, monkeypatch):
    """A run stopped half-way and resumed (its checkpoint with Gu's unknowns by slot, not Gu)
    gives the time series of the run that went through: byte for byte serially, also with Gu
    in many block rows (S from them depends on the slots in the last bits); under MPI within
    1e-12 plus twice the difference between two uninterrupted runs (MUMPS's parallel
    factorisation, test_faults.py)."""
    monkeypatch.setattr(InvariantSolver, "height", height)
    name = "invariant-split" if over else "invariant"             # Gu shared over the ranks
    P = CROSSING.replace(n=8, dt=0.02, strain=0.4, solver=name, write_every=3,
                         checkpoint_every=7, output=str(shared_tmp / "whole"))
    Runner(Simulation(P, comm)).run(progress=False)
    half = P.replace(output=str(shared_tmp / "half"), strain=0.2)
    Runner(Simulation(half, comm)).run(progress=False)
    ranks = sorted((shared_tmp / "half" / "checkpoint").glob("*.rank*.npz"))
    kept = np.load(ranks[0])
    assert "Gu" not in kept.files and len(kept["Gu_keys"]) > 0       # Gu: looked up again
    sim = Simulation(half.replace(strain=P.shear.strain), comm)
    Runner(sim).run(progress=False, resume=True)
    assert sim.step == P.steps and sim.flow.solver.name == name
    a, b = table(shared_tmp / "whole")[1], table(shared_tmp / "half")[1]
    assert a.shape == b.shape and a.shape[0] == P.steps + 1
    if comm.size == 1:
        whole = (shared_tmp / "whole" / "timeseries.csv").read_bytes()
        assert (shared_tmp / "half" / "timeseries.csv").read_bytes() == whole
    else:   # the oracle: a second uninterrupted run, for the run-to-run noise of MUMPS's
        # parallel factorisation (none on Debian 12; 3.2e-12 of max |a| on Debian 13)
        Runner(Simulation(P.replace(output=str(shared_tmp / "again")), comm)).run(
            progress=False)
        noise = np.nanmax(np.abs(a - table(shared_tmp / "again")[1]))
        assert np.nanmax(np.abs(a - b)) <= 2 * noise + 1e-12 * np.nanmax(np.abs(a))


SCRIPT = """
import json, sys
from mpi4py import MPI
import numpy as np
from fdsusp.parameters import Parameters
from fdsusp.run.simulation import Simulation
P = Parameters.of(**json.loads(sys.argv[1]))
sim = Simulation(P, MPI.COMM_WORLD)
rows = np.array([[r[c] for c in sim.columns] for r in sim.rows()])
if MPI.COMM_WORLD.rank == 0:
    np.save(sys.argv[2], rows)
"""


@pytest.mark.serial
def test_serial_equals_two_ranks(tmp_path, python):
    """The 6-disk case on one rank and under ``mpirun -n 2``: the same time series to 1e-8."""
    script = tmp_path / "series.py"
    script.write_text(SCRIPT)
    spec = json.dumps(CASES["6 disks"].replace(solver="invariant").flat())
    out = {}
    for mpi in (0, 2):
        out[mpi] = tmp_path / f"rows{mpi}.npy"
        r = run(python, spec, str(out[mpi]), mpi=mpi, demo=script)
        assert r.returncode == 0, r.stderr
    assert close(np.load(out[2]), np.load(out[0])) < 1e-8


def test_chosen_by_name_and_refused_where_not_invariant(monkeypatch):
    """``solver="invariant"`` reaches the flow; on a cell whose K0^-1 is not invariant (one
    node moved) the solver refuses to start, naming the other solver."""
    P = BASE.replace(n=4, strain=0.0125, disks=[[0.5, 0.5, 0.2]], solver="invariant")
    sim = Simulation(P, MPI.COMM_WORLD)
    sim.solve()
    assert type(sim.flow.solver) is solver_class("invariant")
    assert "looked up" in sim.flow.solver.report()
    sim.close()
    from fdsusp.fem.solvers import invariant

    real = invariant.InvariantSolver.lookup

    def skewed(self, A, B):                 # as if one node's column were another's
        out = real(self, A, B)
        return out * (1 + 1e-3 * (A[:, None] == 5))

    monkeypatch.setattr(invariant.InvariantSolver, "lookup", skewed)
    with pytest.raises(RuntimeError, match="not invariant.*schur"):
        Simulation(P, MPI.COMM_WORLD)


@pytest.mark.mpi
def test_default_chosen_by_bodies_mesh_and_ranks(monkeypatch, comm):
    """The default solver ("auto") is the one of the rule that ``--help`` states: invariant
    while its tables, 500 n^3 bytes, and its share of the bodies' block, 8 (2.7 n bodies)^2
    bytes (half, its lower triangle, on every rank), fit the budget of a rank
    (FDSUSP_SCHUR_GB, else a quarter of the memory shared by the ranks), on several ranks as
    invariant-split once the block is 0.2 GB or more; else on several ranks invariant-split
    while the tables and a rank's share of that half fit; else schur while the block fits
    whole; else direct; and schur without bodies. The edges are computed here from those
    numbers, not taken from the code."""
    from fdsusp.fem.solvers import AUTO, AUTO_RULE, default_solver

    assert Parameters.of().numerics.solver == AUTO and "500 n^3" in AUTO_RULE
    P = BASE.replace(n=4, strain=0.0125, disks=[[0.5, 0.5, 0.2]])
    sim = Simulation(P, comm)
    assert sim.flow.solver.name == "invariant" and "looked up" in sim.flow.solver.report()
    sim.close()
    tables, block = 500 * 50**3, 8 * (2.7 * 50 * 12)**2     # n = 50, 12 bodies
    for ranks in (1, 2, 3):
        half = block / 2
        edges = [(1.001 * (tables + half), "invariant")]
        if ranks > 1:                                # its share of the half fits a rank
            edges += [(0.999 * (tables + half), "invariant-split"),
                      (1.001 * (tables + half / ranks), "invariant-split")]
        edges += [(0.999 * (tables + half / ranks), "schur"), (0.999 * block, "direct")]
        for gb, chosen in edges:
            monkeypatch.setenv("FDSUSP_SCHUR_GB", str(gb / 1e9))
            assert default_solver(12, 50, ranks) == chosen, (ranks, gb, chosen)
    monkeypatch.delenv("FDSUSP_SCHUR_GB")
    memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    n = int((memory / 4 / 1.5 / 500) ** (1 / 3))       # fits one rank's budget, not two's
    assert [default_solver(1, n, r) for r in (1, 2)] == ["invariant", "schur"]   # the tables
    assert default_solver(0, 50, 1) == "schur"               # without bodies
    # a block of 0.2 GB or more (here 48 bodies at n = 50: 8 (2.7 50 48)^2 = 0.34 GB): shared
    # over several ranks, whole on one
    assert "0.2 GB" in AUTO_RULE and 8 * (2.7 * 50 * 48)**2 > 0.2e9 > 8 * (2.7 * 50 * 24)**2
    assert [default_solver(48, 50, r) for r in (1, 2)] == ["invariant", "invariant-split"]
    assert default_solver(24, 50, 2) == "invariant"


@pytest.mark.serial
def test_solver_benchmark_writes_every_solver(tmp_path, python):
    """benchmarks/solvers.py at toy size: a row per solver, without error, and the plot (the
    times themselves are not asserted)."""
    import csv
    import subprocess

    from support import ROOT

    from fdsusp.fem.solvers import SOLVERS

    r = subprocess.run([python, str(ROOT / "benchmarks" / "solvers.py"), "--disks", "2",
                        "--n", "8", "--ranks", "1", "--steps", "2", "--output", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "solvers.csv") as f:
        rows = list(csv.DictReader(f))
    assert sorted(row["solver"] for row in rows) == sorted(SOLVERS)
    assert all(not row["error"] and float(row["step_s"]) > 0 for row in rows), rows
    assert (tmp_path / "solvers.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.serial
@pytest.mark.parametrize("args, words", [(["--solvers", "bogus"], "invalid choice"),
                                         (["--disks", "-1"], "--disks"),
                                         (["--steps", "0"], "--steps"),
                                         (["--phi", "0.9"], "--phi")])
def test_solver_benchmark_refuses_bad_input(tmp_path, python, args, words):
    """Bad options: exit 2, a message naming the option, nothing written."""
    import subprocess

    from support import ROOT

    r = subprocess.run([python, str(ROOT / "benchmarks" / "solvers.py"), *args, "--output",
                        str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def _git_checkout() -> bool:
    import subprocess

    from support import ROOT

    r = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True)
    return r.returncode == 0


@pytest.mark.serial
def test_floor_benchmark_runs(python):
    """benchmarks/schur_floor.py at toy size against this checkout's own HEAD: a row per
    revision with every part of the step (the times themselves are not asserted)."""
    import subprocess

    from support import ROOT

    if not _git_checkout():
        pytest.skip("not a git checkout (the benchmark archives a revision)")
    r = subprocess.run([python, str(ROOT / "benchmarks" / "schur_floor.py"), "--cases", "2:8",
                        "--steps", "1", "--before", "HEAD"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rows = [line.split() for line in r.stdout.splitlines() if line.split()[:1] == ["2:8"]]
    assert [row[:2] for row in rows] == [["2:8", "HEAD"], ["2:8", "this"]], r.stdout
    assert all(float(x) >= 0 for row in rows for x in row[2:9]), r.stdout
    assert r.stdout.count("invariant solver:") == 2, r.stdout       # each run's report


@pytest.mark.serial
def test_floor_benchmark_over_ranks(python):
    """schur_floor.py --ranks 2 at toy size: a row for one rank, two copies of it at once,
    two ranks with S whole on every rank and two with it split over them, each with the same
    last row of the time series as one rank's to 1e-9 (the oracle: the serial solve; the
    copies' exactly), and the ceiling of two ranks from the copies."""
    import subprocess

    from support import ROOT

    r = subprocess.run([python, str(ROOT / "benchmarks" / "schur_floor.py"), "--cases", "2:8",
                        "--steps", "2", "--ranks", "2", "--repeat", "2"], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    rows = [line.split() for line in r.stdout.splitlines() if line.split()[:1] == ["2:8"]]
    rows = [row for row in rows if len(row) == 17]                 # the rounds' rows
    assert [row[1:3] for row in rows] == 2 * [["1", "rank"], ["2", "copies"], ["2", "whole"],
                                              ["2", "split"]]
    assert all(float(row[-3]) <= 1e-9 for row in rows), r.stdout      # the diff column
    assert all(float(row[-3]) == 0 for row in rows[1::4]), r.stdout   # the copies: the same run
    assert "ceiling for 2 ranks" in r.stdout, r.stdout
    assert r.stdout.count("S factored 3 scalapack") == 2, r.stdout     # 2 steps + t = 0, split


@pytest.mark.serial
@pytest.mark.parametrize("args, words", [(["--cases", "2x8"], "--cases"),
                                         (["--ranks", "1"], "--ranks"),
                                         (["--cases", "0:8"], "--cases"),
                                         (["--steps", "0"], "--steps"),
                                         (["--dt", "0"], "--dt"),
                                         (["--repeat", "0"], "--repeat"),
                                         (["--before", "no-such-revision"], "--before")])
def test_floor_benchmark_refuses_bad_input(python, args, words):
    """Bad options: exit 2 and a message naming the option, before anything runs."""
    import subprocess

    from support import ROOT

    r = subprocess.run([python, str(ROOT / "benchmarks" / "schur_floor.py"), *args],
                       capture_output=True, text=True)
    assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr, r.stderr
