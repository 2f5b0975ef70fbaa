"""Many disks: an ensemble over seeds through the sweep (files, intervals, rerun), and a long
run with repulsion stopped and resumed equal to the uninterrupted one."""

import csv
import shutil

import numpy as np
import pytest
from support import ROOT, demo, run, table

from fdsusp.parameters import Parameters
from fdsusp.post.intervals import ensemble
from fdsusp.run.runner import Runner
from fdsusp.run.simulation import Simulation

SMALL = ["--disks", "4", "--phi", "0.2", "--n", "10", "--dt", "0.02", "--strain", "1.2",
         "--from-strain", "0.4", "--sample", "0.1", "--batches", "4", "--no-progress"]


@pytest.mark.serial
@pytest.mark.skipif(shutil.which("mpirun") is None, reason="no mpirun")
def test_ensemble_of_two_seeds(python, tmp_path):
    """Two seeds in two jobs: each run reaches the final strain with its own configuration
    (the generator's, from its seed); ensemble.csv holds the intervals of the window's eta_r
    as fdsusp.post.intervals gives them from the time series read here; the figures are written;
    a rerun runs nothing and writes the same table."""
    out = tmp_path / "ens"
    r = run(python, *SMALL, "--seeds", "3", "7", "--jobs", "2", "--output", str(out),
            demo=ROOT / "demos" / "many_particles.py")
    assert r.returncode == 0, r.stderr
    M = demo("many_particles")
    windows = []
    for seed in (3, 7):
        head, t = table(out / f"seed{seed}")
        assert t[-1, head.index("strain")] == pytest.approx(1.2)
        disks = Parameters.from_file(out / f"seed{seed}" / "parameters.json").particles.disks
        assert [list(d) for d in disks] == M.random_disks(4, 0.2, None, 0.02, seed)
        win = t[:, head.index("strain")] >= 0.4 - 1e-9
        windows.append(t[win, head.index("eta_r")])
    with open(out / "ensemble.csv") as f:
        rows = {row["quantity"]: row for row in csv.DictReader(f)}
    assert set(rows) == {"eta_r", "psi1_r", "N1", "chain_fraction"}
    e = ensemble(windows, 4)
    assert rows["eta_r"]["batches"] == "4"
    for key, col in (("mean", "mean"), ("ci", "ci95"), ("ci_batch", "ci95_batch")):
        assert float(rows["eta_r"][col]) == pytest.approx(e[key], rel=1e-12), col
    assert 0 <= float(rows["chain_fraction"]["mean"]) <= 1
    for png in ("rheology.png", "pair_distribution.png", "bond_angles.png", "chains.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG", png
    before = (out / "ensemble.csv").read_bytes()
    series = (out / "seed3" / "timeseries.csv").read_bytes()
    r = run(python, *SMALL, "--seeds", "3", "7", "--output", str(out),
            demo=ROOT / "demos" / "many_particles.py")
    assert r.returncode == 0, r.stderr
    assert (out / "ensemble.csv").read_bytes() == before
    assert (out / "seed3" / "timeseries.csv").read_bytes() == series
    shorter = [("0.8" if k and SMALL[k - 1] == "--strain" else x) for k, x in enumerate(SMALL)]
    r = run(python, *shorter, "--seeds", "3", "7", "--output", str(out),
            demo=ROOT / "demos" / "many_particles.py")
    assert r.returncode == 0, r.stderr          # the seeds went further: the window to 0.8
    assert (out / "seed3" / "timeseries.csv").read_bytes() == series
    cut = []
    for seed, w in zip((3, 7), windows):
        head, t = table(out / f"seed{seed}")
        x = t[:, head.index("strain")]
        cut.append(t[(x >= 0.4 - 1e-9) & (x <= 0.8 + 1e-9), head.index("eta_r")])
        assert 0 < len(cut[-1]) < len(w)
    with open(out / "ensemble.csv") as f:
        rows = {row["quantity"]: row for row in csv.DictReader(f)}
    assert float(rows["eta_r"]["mean"]) == pytest.approx(ensemble(cut, 4)["mean"], rel=1e-12)


@pytest.mark.serial
def test_movie_of_a_run(python, tmp_path):
    """--movie gives each run a movie with a frame at every movie strain; each frame's disks
    sit at the centres of the time series at its strain, drawn as circles of their radii
    (the outlines are kept relative to the centres). --snapshots beyond the first stretch of
    the run (a sample, 0.1) are taken too. The movie is drawn once, at the run's end, from
    the pictures of all its stretches."""
    import imageio.v3 as iio

    out = tmp_path / "movie"
    args = {"1.2": "0.4", "0.4": "0.1", "4": "2"}      # strain, start of the window, batches
    small = [args.get(a, a) if k and SMALL[k - 1] in ("--strain", "--from-strain", "--batches")
             else a for k, a in enumerate(SMALL)]
    r = run(python, *small, "--seeds", "2", "--movie", "0.1", "--snapshots", "0.3",
            "--output", str(out), demo=ROOT / "demos" / "many_particles.py")
    assert r.returncode == 0, r.stderr
    run_dir = out / "seed2"
    assert (run_dir / "trA_0.3.png").is_file()
    assert len(iio.imread(run_dir / "movie.mp4", index=None)) == 5      # strains 0 .. 0.4
    assert r.stderr.count("drawing movie.mp4") == 1, r.stderr
    head, t = table(run_dir)
    radii = [d[2] for d in Parameters.from_file(run_dir / "parameters.json").particles.disks]
    shots = sorted((run_dir / "movie").glob("shot_*.npz"))
    assert len(shots) == 5
    for k, shot in enumerate(shots):
        d = np.load(shot)
        row = np.flatnonzero(np.isclose(t[:, head.index("strain")], 0.1 * k))[0]
        xy = np.array([[t[row, head.index(f"x_{i}")], t[row, head.index(f"y_{i}")]]
                       for i in range(4)])
        assert np.allclose(d["centers"], xy, atol=1e-12)
        dist = np.linalg.norm(d["outlines"], axis=2)          # relative to the centres
        assert np.allclose(dist, np.array(radii)[:, None], rtol=1e-9)


@pytest.mark.serial
def test_newtonian_movie_of_the_disks(python, tmp_path):
    """A Newtonian run has no tr A: its movie and pictures show the disks alone, a frame at
    every movie strain, the disks where the time series has them."""
    import imageio.v3 as iio

    out = tmp_path / "newtonian"
    small = [{"1.2": "0.4", "0.4": "0.1", "4": "2"}.get(a, a)
             if k and SMALL[k - 1] in ("--strain", "--from-strain", "--batches") else a
             for k, a in enumerate(SMALL)]
    r = run(python, *small, "--newtonian", "--seeds", "2", "--movie", "0.1", "--snapshots",
            "0.3", "--output", str(out), demo=ROOT / "demos" / "many_particles.py")
    assert r.returncode == 0, r.stderr
    run_dir = out / "seed2"
    assert len(iio.imread(run_dir / "movie.mp4", index=None)) == 5
    assert (run_dir / "trA_0.3.png").is_file()
    head, t = table(run_dir)
    last = np.load(sorted((run_dir / "movie").glob("shot_*.npz"))[-1])
    assert last["values"].size == 0 and "Newtonian" in str(last["title"])
    row = np.flatnonzero(np.isclose(t[:, head.index("strain")], 0.4))[0]
    xy = [[t[row, head.index(f"x_{i}")], t[row, head.index(f"y_{i}")]] for i in range(4)]
    assert np.allclose(last["centers"], xy, atol=1e-12)


@pytest.mark.serial
def test_seeds_that_blow_up_are_named_not_rerun(python, tmp_path):
    """dt eight times lam/2 (--we 0.005, --allow-large-dt) with the paper's scheme (one
    stress step a flow solve; auto substeps would take it): the explicit stress update is
    unstable, so both seeds of one disk (nothing to overlap) blow up (exit 4); each is named
    with its step, no ensemble is written, and the demo does not ask for a rerun that would
    end there again."""
    out = tmp_path / "ens"
    r = run(python, *SMALL, "--disks", "1", "--we", "0.005", "--allow-large-dt",
            "--substeps", "1", "--eta-x", "0", "--seeds", "3", "7", "--output", str(out),
            demo=ROOT / "demos" / "many_particles.py")
    assert r.returncode == 4, r.stderr
    for seed in (3, 7):
        assert f"seed{seed} left out: blow-up at step" in r.stderr, r.stderr
    assert "every seed ended early" in r.stderr and "rerun the command" not in r.stderr
    assert "Traceback" not in r.stderr and not (out / "ensemble.csv").exists()


@pytest.mark.mpi
def test_long_run_with_repulsion_resumes_bitwise(comm, shared_tmp):
    """Six disks close together with the repulsion on, stopped at its checkpoint and resumed:
    the time series of the run that went through, bitwise serially (1e-12 under MPI)."""
    from fdsusp.model.configurations import random_disks

    disks = random_disks(6, 0.3, None, 0.005, 11)
    P = Parameters.of(n=10, dt=0.02, strain=0.4, we=1.0, disks=disks, repulsion=10.0,
                      repulsion_range=0.05, checkpoint_every=10,
                      output=str(shared_tmp / "whole"))
    Runner(Simulation(P, comm)).run(progress=False)
    half = P.replace(output=str(shared_tmp / "half"), strain=0.2)
    Runner(Simulation(half, comm)).run(progress=False)
    Runner(Simulation(half.replace(strain=0.4), comm)).run(progress=False, resume=True)
    (head, a), (_, b) = table(shared_tmp / "whole"), table(shared_tmp / "half")
    assert a.shape == b.shape == (21, len(head))
    if comm.size == 1:
        assert np.array_equal(a, b, equal_nan=True)
    else:
        assert np.nanmax(np.abs(a - b)) <= 1e-12 * np.nanmax(np.abs(a))


@pytest.mark.serial
def test_one_disk_has_no_pairs(python, tmp_path):
    """One disk (Newtonian, tiny): the run and its ensemble end (exit 0) with the rheology
    and a chain fraction of exactly 0 (a chain needs two disks), and say that the pair
    figures are left out, instead of failing in the bond statistics."""
    out = tmp_path / "one"
    r = run(python, "--disks", "1", "--phi", "0.05", "--n", "8", "--dt", "0.02", "--strain",
            "0.2", "--sample", "0.1", "--from-strain", "0", "--newtonian", "--no-progress",
            "--output", str(out), demo=ROOT / "demos" / "many_particles.py")
    assert r.returncode == 0, r.stderr
    assert "one disk, no pairs" in r.stdout
    rows = {row["quantity"]: row for row in csv.DictReader(open(out / "ensemble.csv"))}
    assert float(rows["chain_fraction"]["mean"]) == 0.0
    assert (out / "rheology.png").exists() and not (out / "bond_angles.png").exists()


@pytest.mark.serial
def test_a_stopped_ensemble_writes_no_ensemble(tmp_path, monkeypatch, capsys):
    """A signal stops the sweep of two seeds after the first finished: exit 5, and no
    ensemble.csv that would look like the study's (was written over the one seed)."""
    M = demo("many_particles")

    def stopped(todo, *args, stop, **kw):
        stop.append("SIGTERM")
        return M.cli.EXIT["stopped"], [{"status": "converged"}, None]

    monkeypatch.setattr(M.sweep, "sweep", stopped)
    monkeypatch.setattr(M.sweep, "hold", lambda out, comm: None)
    out = tmp_path / "ens"
    code = M.main([*SMALL, "--seeds", "1", "2", "--output", str(out)])
    assert code == 5 and "no ensemble.csv" in capsys.readouterr().err
    assert not (out / "ensemble.csv").exists()


def test_side_of_the_cell():
    """``--side 1.5 --n 30``: the cell is 1.5 x 1.5 (h = 0.05), each seed's disks lie in it at
    the area fraction asked, sum(pi r^2) / side^2 = phi, with the radius of the unit cell's
    disks times the side (same phi, same count); a side <= 0 or not finite is refused."""
    M = demo("many_particles")
    P, a = M.arguments(["--side", "1.5", "--n", "30", "--disks", "6", "--phi", "0.2"])
    assert (P.numerics.L, P.numerics.H, P.numerics.n) == (1.5, 1.5, 30)
    (case,) = M.cases(P, a)
    d = np.array(case.params.particles.disks)
    assert np.pi * np.sum(d[:, 2]**2) / 1.5**2 == pytest.approx(0.2, rel=1e-12)
    assert (d[:, :2] >= 0).all() and (d[:, :2] < 1.5).all()
    P1, a1 = M.arguments(["--disks", "6", "--phi", "0.2"])
    r1 = np.array(M.cases(P1, a1)[0].params.particles.disks)[:, 2]
    assert d[:, 2] == pytest.approx(1.5 * r1, rel=1e-12)
    for bad in ("0", "-1", "nan", "inf"):
        with pytest.raises(SystemExit) as e:
            M.arguments(["--side", bad])
        assert e.value.code == 2


@pytest.mark.serial
@pytest.mark.parametrize("name", ["many_particles", "steady_rheology"])
def test_no_checkpoints_refused(name, tmp_path, capsys):
    """``--checkpoint-every 0`` in the demos that run stretch by stretch through the sweep
    (each stretch goes on from the checkpoint that ended the last): exit 2 naming the
    option, nothing written (was a traceback at the end of the first stretch)."""
    small = {"many_particles": SMALL, "steady_rheology": ["--radii", "0.2", "--n", "8",
                                                          "--no-progress"]}[name]
    out = tmp_path / "x"
    code = demo(name).main([*small, "--checkpoint-every", "0", "--output", str(out)])
    assert code == 2 and "--checkpoint-every 0" in capsys.readouterr().err
    assert not out.exists()
