"""demos/single_particle.py as a user runs it, refused disks, and a run stopped by an overlap."""

import csv
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from support import ROOT, run, table

from fdsusp.model.bodies import OverlapError
from fdsusp.parameters import Parameters
from fdsusp.run.runner import Runner
from fdsusp.run.simulation import Simulation

DEMO = ROOT / "demos" / "single_particle.py"
PLAIN = ["--substeps", "1", "--eta-x", "0"]
SMALL = ["--n", "10", "--dt", "0.02", "--strain", "0.2", "--write-every", "5", "--no-progress"]
DISK = ["x_0", "y_0", "u_0", "v_0", "omega_0"]


@pytest.mark.serial
def test_outputs(python, tmp_path):
    """Columns, plots and the collocation points in rings.xdmf, for a disk that crosses the
    sides."""
    out = tmp_path / "run"
    r = run(python, *SMALL, "--center", "0.02", "0.98", "--output", str(out), demo=DEMO)
    assert r.returncode == 0, r.stderr
    head, data = table(out)
    assert set(DISK) <= set(head) and data.shape[0] == 11
    # the centre follows the recorded velocities by AB2 (42), Euler at the first step
    x, u = data[:, head.index("x_0")], data[:, head.index("u_0")]
    step = 0.02 * np.concatenate([[u[0]], 1.5 * u[1:-1] - 0.5 * u[:-2]])
    assert np.abs(np.diff(x) - step).max() < 1e-14 and u.min() > 0.4
    for png in ("omega.png", "eta_r.png", "psi1_r.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    grids = ET.parse(out / "rings.xdmf").findall(".//Grid[@Name='points']")
    assert [float(g.find("Time").get("Value")) for g in grids] == pytest.approx([0, 0.1, 0.2])
    M = 4 * int(np.ceil(2 * np.pi * 0.2 / 0.4))          # about one per element: 16
    for g in grids:
        x = np.array(g.find("Geometry/DataItem").text.split(), dtype=float).reshape(-1, 3)
        assert x.shape == (M, 3)
        assert (x[:, :2] >= 0).all() and (x[:, :2] <= 1).all()   # relocated into the cell


@pytest.mark.parametrize("disks", [
    [[0.5, 0.5, 0.2], [0.8, 0.5, 0.15]],                   # plainly
    [[0.5, 0.97, 0.1], [0.52, 0.04, 0.1]],                 # through the top and bottom
    [[0.02, 0.5, 0.1], [0.9, 0.52, 0.1]],                  # through the left and right
])
def test_overlap_at_start_refused(disks, tmp_path):
    with pytest.raises(ValueError, match="disks 0 and 1 overlap at the start"):
        Parameters.of(disks=disks, output=str(tmp_path / "never")).check()
    assert not (tmp_path / "never").exists()
    # apart, the same pairs are accepted
    Parameters.of(disks=[d[:2] + [0.03] for d in disks]).check()


@pytest.mark.mpi
def test_overlap_during_run_stops(comm, shared_tmp):
    """Two nearly touching disks (gap 0.004) on a coarse mesh come to overlap in the shear: the
    run stops with OverlapError, and the rows and fields written until then stay readable."""
    out = shared_tmp / "run"
    P = Parameters.of(n=8, dt=0.1, strain=5.0, newtonian=True, write_every=5,
                   disks=[[0.3, 0.52, 0.1], [0.5, 0.48, 0.1]], output=str(out))
    with pytest.raises(OverlapError, match="disks 0 and 1 overlap at strain") as err:
        Runner(Simulation(P, comm)).run(progress=False)
    step = int(str(err.value).split("(step ")[1].split(",")[0])
    assert 1 < step < P.steps
    comm.barrier()
    with open(out / "timeseries.csv") as f:
        rows = list(csv.reader(f))
    assert len(rows) == 1 + step and all(len(r) == len(rows[0]) for r in rows)
    assert float(rows[-1][0]) == pytest.approx((step - 1) * P.numerics.dt)
    nf = len(range(0, step, 5))
    assert len(ET.parse(out / "fields.xdmf").findall(".//Grid[@Name='u']/Grid")) == nf
    assert len(ET.parse(out / "rings.xdmf").findall(".//Grid[@Name='points']")) == nf


@pytest.mark.mpi
def test_repulsion_lets_the_run_go_on(comm):
    """The pair that overlaps at step 16 above runs to the end with the repulsion on
    (F0 = 1, range 0.01), and its gap stays positive."""
    P = Parameters.of(n=8, dt=0.1, strain=5.0, newtonian=True, repulsion=1.0,
                   repulsion_range=0.01, disks=[[0.3, 0.52, 0.1], [0.5, 0.48, 0.1]])
    sim = Simulation(P, comm)
    gaps = [sim.bodies.gaps(sim.frame)[0, 1] for _ in sim.rows()]
    assert len(gaps) == P.steps + 1 and min(gaps) > 0
    assert min(gaps) < 0.004                   # they did come close


def test_coupling_limit_at_its_boundary():
    """dt (1 + eta_p/eta_s) / lam <= 0.25 with disks (eta_s = eta_p, lam = 0.05: dt <=
    0.00625), not without them, and not with --allow-large-dt."""
    P = Parameters.of(n=25, we=0.05, dt=0.00625, strain=0.0625, disks=[[0.5, 0.5, 0.2]])
    P.check()
    over = P.replace(dt=0.0065, strain=0.065)
    with pytest.raises(ValueError, match=r"0.25 lam / \(1 \+ eta_p/eta_s\) = 0.00625"):
        over.check()
    over.replace(disks=[]).check()
    over.replace(allow_large_dt=True).check()
