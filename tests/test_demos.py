"""Every demo at reduced size, serial and under mpirun -n 2: exit code, files, plots, and the
parallel time series equal to the serial one to 1e-8."""

import shutil

import numpy as np
import pytest
from support import ROOT, run, table

from fdsusp.post.plots import mesh_differences
from fdsusp.run.output import MAY_BE_NAN

pytestmark = pytest.mark.serial

SMALL = ["--n", "8", "--dt", "0.02", "--strain", "0.1", "--no-progress"]
DEMOS = {
    "startup_shear": ([], []),
    "single_particle": (["--center", "0.45", "0.9"], ["omega.png", "eta_r.png", "psi1_r.png"]),
    "two_particles": (["--distance", "0.05", "--snapshots", "0.1"],
                      ["orbit.png", "eta_r.png", "psi1_r.png", "trA_0.1.png"]),
    "six_particles": (["--radii", "unequal", "--n", "10", "--newtonian"], ["eta_r.png"]),
    "ellipse": (["--axes", "0.25", "0.1", "--center", "0.45", "0.9", "--angle", "0.5",
                 "--snapshots", "0.1", "--movie"],
                ["angle.png", "omega.png", "eta_r.png", "psi1_r.png", "trA_0.1.png"]),
}


@pytest.mark.skipif(shutil.which("mpirun") is None, reason="no mpirun")
@pytest.mark.parametrize("name", list(DEMOS))
def test_demo_serial_and_mpi(python, tmp_path, name):
    args, pngs = DEMOS[name]
    demo = ROOT / "demos" / f"{name}.py"
    tables = []
    for mpi, out in ((0, tmp_path / "serial"), (2, tmp_path / "mpi")):
        r = run(python, *SMALL, *args, "--output", str(out), mpi=mpi, demo=demo)
        assert r.returncode == 0, r.stderr
        for png in pngs:
            assert (out / png).read_bytes()[:4] == b"\x89PNG", png
        assert (out / "fields.xdmf").exists() and (out / "parameters.json").exists()
        if "--movie" in args:
            import imageio.v3 as iio

            assert iio.imread(out / "movie.mp4", index=None).shape[0] == 6   # a frame a step
        tables.append(table(out))
    (head, s), (_, p) = tables
    assert s.shape == p.shape and s.shape[0] == 6
    keep = [i for i, c in enumerate(head) if c not in MAY_BE_NAN or np.isfinite(s[:, i]).all()]
    scale = np.maximum(1.0, np.abs(s[:, keep]))
    assert np.abs((s[:, keep] - p[:, keep]) / scale).max() < 1e-8


@pytest.mark.skipif(shutil.which("mpirun") is None, reason="no mpirun")
def test_log_formulation_serial_and_mpi(python, tmp_path):
    """One disk at We = 0.5 in the log formulation: serial = mpirun -n 2 to 1e-8, every
    column (A_min and where it is included), A positive definite."""
    demo, tables = ROOT / "demos" / "single_particle.py", []
    for mpi, out in ((0, tmp_path / "serial"), (2, tmp_path / "mpi")):
        r = run(python, *SMALL, "--formulation", "log", "--output", str(out), mpi=mpi,
                demo=demo)
        assert r.returncode == 0, r.stderr
        tables.append(table(out))
    (head, s), (_, p) = tables
    assert s.shape == p.shape and s.shape[0] == 6
    assert np.abs((s - p) / np.maximum(1.0, np.abs(s))).max() < 1e-8
    assert (s[:, head.index("A_min")] > 0).all()


@pytest.mark.parametrize("name", ["single_particle", "two_particles"])
def test_paper_study_refused_whole(python, tmp_path, name):
    """A bad option of a --paper mesh study is refused before any of its runs writes."""
    out = tmp_path / "study"
    r = run(python, "--paper", "--strain", "-1", "--output", str(out),
            demo=ROOT / "demos" / f"{name}.py")
    assert r.returncode == 2 and "strain" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


def test_mesh_differences(tmp_path):
    """Values read at the step nearest each strain, and differences between neighbouring runs,
    on series made up for the test (run k holds 1 + strain + k/10, one step in 100)."""
    runs = {}
    for k, dt in enumerate((0.01, 0.005)):
        folder = tmp_path / f"run{k}"
        folder.mkdir()
        t = np.arange(0, 1 + dt / 2, dt)
        rows = ["strain,shear_rate,eta_r,omega_0"] + [
            f"{s:.17g},2.0,{1 + s + k / 10:.17g},{-2 * s:.17g}" for s in t]
        (folder / "timeseries.csv").write_text("\n".join(rows) + "\n")
        runs[f"run {k}"] = folder
    lines = mesh_differences(runs, ["eta_r", "omega_0"], [0.5, 1.0]).splitlines()
    assert len(lines) == 5
    g, name, a, b, d = lines[1].split()
    assert (float(g), name, float(a), float(b), float(d)) == (0.5, "eta_r", 1.5, 1.6, 0.1)
    g, name, a, b, d = lines[4].split()
    assert (name, float(a), float(b), float(d)) == ("omega/-rate", 1.0, 1.0, 0.0)
