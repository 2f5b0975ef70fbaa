import csv
import gc
import os
import subprocess
import sys
from pathlib import Path

from mpi4py import MPI

import pytest

import fdsusp  # noqa: F401  (one OpenBLAS thread, set before numpy loads)

ROOT = Path(__file__).resolve().parent.parent
LAWS = Path(__file__).resolve().parent / "laws"


def run(python, *args, mpi=0, demo=ROOT / "demos" / "startup_shear.py"):
    """Run a demo as a user does (under ``mpirun -n mpi`` if mpi), from the repository root.

    Returns:
        The completed process, with its output as text.
    """
    cmd = [python, str(demo), *args]
    if mpi:
        cmd = ["mpirun", "-n", str(mpi), "--oversubscribe", *cmd]
    env = {**os.environ, "OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env, timeout=600)


def table(folder):
    """The header and the (rows, columns) values of a run's timeseries.csv."""
    import numpy as np  # here: numpy must load after fdsusp (above)

    with open(Path(folder) / "timeseries.csv") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def pytest_collection_modifyitems(config, items):
    if MPI.COMM_WORLD.size > 1:
        skip = pytest.mark.skip(reason="serial only (starts processes or uses dense serial "
                                "algebra)")
        for item in items:
            if "serial" in item.keywords:
                item.add_marker(skip)


@pytest.fixture
def comm():
    return MPI.COMM_WORLD


@pytest.fixture(autouse=True)
def _collect():
    yield
    gc.collect()
    MPI.COMM_WORLD.barrier()


@pytest.fixture
def python():
    return sys.executable


@pytest.fixture
def shared_tmp(tmp_path, comm):
    """A temporary folder that is the same on every rank (rank 0's tmp_path)."""
    return Path(comm.bcast(str(tmp_path), root=0))
