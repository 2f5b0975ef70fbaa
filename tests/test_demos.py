"""Every demo at reduced size, serial and under mpirun -n 2: exit code, files, plots, and the
parallel time series equal to the serial one to 1e-8."""

import shutil

import numpy as np
import pytest
from test_startup_demo import ROOT, run, table

pytestmark = pytest.mark.serial

SMALL = ["--n", "8", "--dt", "0.02", "--strain", "0.1", "--no-progress"]
DEMOS = {
    "startup_shear": ([], []),
    "single_particle": (["--center", "0.45", "0.9"], ["omega.png", "eta_r.png", "psi1_r.png"]),
    "two_particles": (["--distance", "0.05", "--snapshots", "0.1"],
                      ["orbit.png", "eta_r.png", "psi1_r.png", "trA_0.1.png"]),
    "six_particles": (["--radii", "unequal", "--n", "10", "--newtonian"], ["eta_r.png"]),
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
        tables.append(table(out))
    (head, s), (_, p) = tables
    assert s.shape == p.shape and s.shape[0] == 6
    keep = [i for i, c in enumerate(head) if c != "psi1_r" or np.isfinite(s[:, i]).all()]
    scale = np.maximum(1.0, np.abs(s[:, keep]))
    assert np.abs((s[:, keep] - p[:, keep]) / scale).max() < 1e-8
