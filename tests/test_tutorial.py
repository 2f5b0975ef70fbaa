"""demos/tutorial.py, the Python API's walk-through: as a script (serially) and in the process
of every rank (the MPI pass), against what its two disks must show."""

import runpy
import sys

import numpy as np
import pytest
from support import ROOT, run, table

TUTORIAL = ROOT / "demos" / "tutorial.py"


def check(out, stdout):
    """The tutorial's run in ``out``: its first row point-symmetric (Delta = 0: the two disks
    mirror each other through the centre to round-off); the in-memory run at strain 1 equal
    to the written run there (to the printed digits); the bad value refused; the picture
    written."""
    assert "refused: we = -1.0" in stdout
    assert (out.parent / f"{out.name}_trA.png").read_bytes()[:4] == b"\x89PNG"
    head, s = table(out)
    c = {k: s[:, i] for i, k in enumerate(head)}
    first = max(abs(c["x_0"][0] + c["x_1"][0] - 1), abs(c["y_0"][0] + c["y_1"][0] - 1),
                abs(c["u_0"][0] + c["u_1"][0]), abs(c["omega_0"][0] - c["omega_1"][0]))
    assert first < 1e-11
    at1 = np.argmin(abs(c["strain"] - 1.0))
    line = next(x for x in stdout.splitlines() if x.startswith("strain 1:"))
    eta = float(line.split("eta_r = ")[1].split(",")[0])
    assert abs(eta - c["eta_r"][at1]) <= 5e-6


@pytest.mark.serial
def test_tutorial_as_a_script(python, tmp_path):
    """``python3 demos/tutorial.py FOLDER`` runs (exit 0) and gives what :func:`check` asks,
    with FOLDER's parent not there yet (as results/ of a fresh checkout: was a traceback at
    the picture)."""
    out = tmp_path / "results" / "serial"
    r = run(python, str(out), demo=TUTORIAL)
    assert r.returncode == 0, r.stderr
    check(out, r.stdout)


@pytest.mark.mpi
def test_tutorial_on_every_rank(comm, shared_tmp, capsys, monkeypatch):
    """The tutorial run in this process (under ``mpirun -n 2``: on both ranks, one cell):
    what :func:`check` asks, on rank 0's output. (Its series equal to the serial one is the
    demos' and the laws' serial = parallel tests: the same Simulation and Runner.)"""
    if comm.size == 1:
        pytest.skip("serially the script's test runs it")
    out = shared_tmp / "tutorial"
    monkeypatch.setattr(sys, "argv", [str(TUTORIAL), str(out)])
    runpy.run_path(str(TUTORIAL), run_name="__main__")
    stdout = comm.bcast(capsys.readouterr().out, root=0)
    comm.barrier()
    check(out, stdout)
