"""demos/startup_shear.py as a user runs it: files, repeatability, MPI, refused input."""

import signal
import subprocess
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from support import ROOT, run, table

from fdsusp.parameters import Parameters

DEMO = ROOT / "demos" / "startup_shear.py"
SMALL = ["--n", "4", "--dt", "0.02", "--strain", "0.2", "--write-every", "5", "--no-progress"]
REQUIRED = ["time", "strain", "shift", "sigma11", "sigma22", "sigma12", "N1", "eta_r", "psi1_r"]

pytestmark = pytest.mark.serial


def test_outputs(python, tmp_path):
    out = tmp_path / "run"
    r = run(python, *SMALL, "--output", str(out))
    assert r.returncode == 0, r.stderr
    assert "eta_r" in r.stdout and "analytic" in r.stdout
    head, data = table(out)
    assert set(REQUIRED) <= set(head)
    assert data.shape[0] == 11                      # t = 0 and 10 steps
    assert np.allclose(data[:, head.index("time")], 0.02 * np.arange(11))
    # XDMF: the mesh and u, p, tau_p, trA at t = 0, 0.1, 0.2
    tree = ET.parse(out / "fields.xdmf")
    for name in ("u", "p", "tau_p", "trA"):
        grids = tree.findall(f".//Grid[@Name='{name}']/Grid")
        assert len(grids) == 3, name
        times = [float(g.find("Time").get("Value")) for g in grids]
        assert np.allclose(times, [0.0, 0.1, 0.2])
    att = tree.find(".//Attribute[@Name='tau_p']")
    assert att.get("AttributeType") == "Tensor"
    assert all(f.stat().st_size > 0 for f in (out / "fields").glob("part_*.h5"))
    # the record repeats the run
    again = tmp_path / "again"
    r = run(python, "--config", str(out / "parameters.json"), "--output", str(again),
            "--no-progress")
    assert r.returncode == 0, r.stderr
    assert np.array_equal(table(again)[1], data)
    assert Parameters.from_file(out / "parameters.json").numerics.n == 4


def test_large_dt_override():
    P = Parameters.of(n=4, dt=0.5)
    with pytest.raises(ValueError, match="Courant"):
        P.check()
    Parameters.of(n=4, dt=0.5, allow_large_dt=True).check()


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_interrupt_leaves_valid_output(python, tmp_path, sig):
    """Ctrl-C (SIGINT) or SIGTERM in a long run: exit 5 after the step under way, every row
    whole, the fields readable up to there."""
    out = tmp_path / "run"
    cmd = [python, str(DEMO), "--n", "8", "--dt", "0.01", "--strain", "100", "--write-every",
           "3", "--no-progress", "--output", str(out)]
    # SIGINT as at a terminal, even when the test itself runs where it is ignored (a
    # background job of a non-interactive shell)
    p = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    csv_file = out / "timeseries.csv"
    for _ in range(600):
        if csv_file.exists() and len(csv_file.read_text().splitlines()) > 10:
            break
        time.sleep(0.1)
    p.send_signal(getattr(signal, sig))
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == 5, stderr
    head, data = table(out)
    steps = data.shape[0] - 1
    assert 9 <= steps < 10000 and np.allclose(data[:, 0], 0.01 * np.arange(steps + 1))
    grids = ET.parse(out / "fields.xdmf").findall(".//Grid[@Name='u']/Grid")
    assert len(grids) == len(range(0, steps + 1, 3))
    assert f"strain {steps * 0.01:.4g}" in stdout


def test_analytic_only_where_exact(tmp_path):
    """The analytic start-up is printed for Oldroyd-B's own file only: not for FENE-CR (12 %
    off), a copy of a law elsewhere, a Newtonian fluid or eta_p = 0."""
    from support import demo

    copy = tmp_path / "oldroyd_b.py"
    copy.write_text((ROOT / "forms" / "oldroyd_b.py").read_text())
    exact = demo("startup_shear").exact
    assert exact(Parameters.of(law="oldroyd_b").fluid)
    assert exact(Parameters.of(law=str(ROOT / "forms" / "oldroyd_b.py")).fluid)
    for fluid in (dict(law="fene_cr"), dict(law="giesekus"), dict(law=str(copy)),
                  dict(newtonian=True), dict(eta_p=0.0)):
        assert not exact(Parameters.of(**fluid).fluid), fluid
