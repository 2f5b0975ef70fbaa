"""benchmarks/cost_model.py at toy size: its counts against the solver's, its table and
figure, the model rebuilt from its saved measurements, and its refusals."""

import csv
import re
import subprocess

import pytest
from support import ROOT

SCRIPT = str(ROOT / "benchmarks" / "cost_model.py")


@pytest.mark.serial
def test_cost_model_at_toy_size(tmp_path, python):
    """The geometric counts (rows, touched unknowns, nnz of the moving rows, the mortar's
    fitted on other runs) equal the invariant solver's in the checked run; the table has a
    row per disks, mesh and ranks; --load of the saved measurements writes the same table,
    byte for byte (the times themselves are not asserted)."""
    out = [tmp_path / name for name in ("c.csv", "c.png", "m.json")]
    r = subprocess.run([python, SCRIPT, "--toy", "--csv", str(out[0]), "--figure", str(out[1]),
                        "--save", str(out[2])], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    found = re.findall(r"counts m (\d+) \(geometric (\d+)\), u (\d+) \((\d+)\), "
                       r"nnz (\d+) \((\d+)\)", r.stdout)
    assert len(found) == 1, r.stdout
    m, m_geo, u, u_geo, nnz, nnz_geo = found[0]
    assert (m, u, nnz) == (m_geo, u_geo, nnz_geo), r.stdout
    with open(out[0]) as f:
        rows = list(csv.DictReader(f))
    assert sorted((int(x["disks"]), int(x["n"]), int(x["ranks"])) for x in rows) == \
        [(k, n, p) for k in (2, 4) for n in (8, 12) for p in (1, 2)]
    assert all(float(x["step_s"]) > 0 and float(x["memory_gb"]) > 0 for x in rows), rows
    assert out[1].read_bytes()[:4] == b"\x89PNG"
    again = tmp_path / "again.csv"
    r = subprocess.run([python, SCRIPT, "--toy", "--load", str(out[2]), "--csv", str(again),
                        "--figure", str(tmp_path / "again.png")], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert subprocess.run(["cmp", str(out[0]), str(again)]).returncode == 0


@pytest.mark.serial
@pytest.mark.parametrize("args, words", [(["--check", "0:50"], "--check"),
                                         (["--check", "24x50"], "--check"),
                                         (["--check", "24:50:9"], "--check"),
                                         (["--steps", "0"], "--steps"),
                                         (["--calibrate", "6:25", "24:25"], "--calibrate"),
                                         (["--csv", "/no/such/folder/c.csv"], "--csv"),
                                         (["--load", "/no/such/file.json"], "--load"),
                                         (["--bandwidth", "0"], "--bandwidth")])
def test_cost_model_refuses_bad_input(tmp_path, python, args, words):
    """Bad options: exit 2 and a message naming the option, nothing written."""
    r = subprocess.run([python, SCRIPT, "--toy", "--csv", str(tmp_path / "c.csv"), "--figure",
                        str(tmp_path / "c.png"), *args], capture_output=True, text=True,
                       cwd=tmp_path, timeout=120)
    assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("height, u", [(8, 1), (8, 8), (8, 9), (8, 30), (512, 1500)])
def test_gu_bytes_are_those_halfslots_allocate(height, u):
    """The model's Gu on one rank (its lower block triangle) against the bytes a HalfSlots
    allocates for u unknowns, and against the count by hand: ceil(u / h) block rows, row k
    of h (k + 1) columns."""
    import importlib.util

    import numpy as np

    from fdsusp.fem.solvers.schur import HalfSlots

    spec = importlib.util.spec_from_file_location("cost_model", SCRIPT)
    model = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(model)
    G = HalfSlots(u + 5, height=height)
    G.add(np.arange(u), lambda rows, cols: np.ones((len(rows), len(cols))))
    k = -(-u // height)
    by_hand = 8 * sum(height * height * (j + 1) for j in range(k))
    assert G.M.nbytes == by_hand == model.gu_bytes(u, height)


@pytest.mark.serial
def test_cost_model_refuses_measurements_of_gu_whole(tmp_path, python):
    """--load of measurements without Gu's block height (an older script's, Gu held whole):
    exit 2 naming --load, nothing written."""
    old = tmp_path / "old.json"
    old.write_text('{"samples": {}, "pd_runs": [], "cal_runs": [], "check_runs": []}')
    out = tmp_path / "out"
    out.mkdir()
    r = subprocess.run([python, SCRIPT, "--load", str(old), "--csv", str(out / "c.csv"),
                        "--figure", str(out / "c.png")], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and "--load" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert list(out.iterdir()) == []
