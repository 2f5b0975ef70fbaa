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
    fitted on other runs) equal the invariant solver's in the checked runs (on one rank and
    on two, S factored over the ranks by ScaLAPACK there); the table has a
    row per disks, mesh and ranks; --load of the saved measurements writes the same table,
    byte for byte (the times themselves are not asserted)."""
    out = [tmp_path / name for name in ("c.csv", "c.png", "m.json")]
    r = subprocess.run([python, SCRIPT, "--toy", "--csv", str(out[0]), "--figure", str(out[1]),
                        "--save", str(out[2])], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    found = re.findall(r"counts m (\d+) \(geometric (\d+)\), u (\d+) \((\d+)\), "
                       r"nnz (\d+) \((\d+)\)", r.stdout)
    assert len(found) == 2, r.stdout                       # on one rank and on two
    for m, m_geo, u, u_geo, nnz, nnz_geo in found:
        assert (m, u, nnz) == (m_geo, u_geo, nnz_geo), r.stdout
    assert "S factored 6 scalapack" in r.stdout, r.stdout   # two ranks: S over the ranks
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
    import numpy as np

    from fdsusp.fem.solvers.schur import HalfSlots

    model = _model()
    G = HalfSlots(u + 5, height=height)
    G.add(np.arange(u), lambda rows, cols: np.ones((len(rows), len(cols))))
    k = -(-u // height)
    by_hand = 8 * sum(height * height * (j + 1) for j in range(k))
    assert G.M.nbytes == by_hand == model.gu_bytes(u, height)


def _model():
    import importlib.util

    spec = importlib.util.spec_from_file_location("cost_model", SCRIPT)
    model = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(model)
    return model


def test_gu_share_by_hand():
    """Five block rows of h = 8 on two ranks, shared as each goes to the rank with the
    least blocks so far: row 0 (1 block) to rank 0, row 1 (2) to rank 1 (0 < 1), row 2 (3)
    to rank 0 (1 < 2), row 3 (4) to rank 1 (2 < 4), row 4 (5) to rank 0 (4 < 6). Rank 0
    holds 1 + 3 + 5 = 9 blocks of 8 x 8, rank 1 2 + 4 = 6. A new unknown (uniform over the
    rows) has (2k + 1) h / 5 of its 40 entries in block row k: rank 0 looks up
    (1 + 5 + 9) / 25 of them, rank 1 (3 + 7) / 25."""
    model = _model()
    assert model.block_owners(5, 2) == [0, 1, 0, 1, 0]
    assert model.gu_shares(40, 8, 2) == (8 * 64 * 9, 15 / 25)
    assert model.gu_shares(33, 8, 2) == (8 * 64 * 9, 15 / 25)   # ceil(33 / 8) = 5 rows
    assert model.gu_shares(40, 8, 1) == (8 * 64 * 15, 1.0)


@pytest.mark.parametrize("height, u, P", [(8, 40, 2), (8, 100, 3), (8, 257, 4), (16, 1000, 7)])
def test_gu_share_is_what_lower_allocates(height, u, P):
    """The largest rank's share of Gu in the model against the bytes each rank's
    :class:`fdsusp.fem.solvers.schur.Lower` allocates for ceil(u / h) block rows (a stand-in
    communicator of P ranks: Lower reads only its size and rank), and the shares against
    the whole triangle: they add up to it and differ by at most the largest block row."""
    from types import SimpleNamespace

    from fdsusp.fem.solvers.schur import Lower

    model = _model()
    k = -(-u // height)
    held = []
    for rank in range(P):
        L = Lower(height, SimpleNamespace(size=P, rank=rank))
        L.grow(k)
        held.append(L.nbytes)
    block = 8 * height * height
    assert sum(held) == block * k * (k + 1) // 2
    assert max(held) - min(held) <= block * k
    assert model.gu_bytes(u, height, P) == max(held)


@pytest.mark.serial
@pytest.mark.parametrize("measured", [
    '{"samples": {}, "pd_runs": [], "cal_runs": [], "check_runs": []}',       # Gu whole
    '{"samples": {}, "height": 512, "pd_runs": [], "cal_runs": [], "check_runs": []}'])
def test_cost_model_refuses_measurements_of_older_routes(tmp_path, python, measured):
    """--load of measurements without Gu's block height (an older script's, Gu held whole)
    or without ScaLAPACK's single-precision kernels (PETSc's double one timed): exit 2
    naming --load, nothing written."""
    old = tmp_path / "old.json"
    old.write_text(measured)
    out = tmp_path / "out"
    out.mkdir()
    r = subprocess.run([python, SCRIPT, "--load", str(old), "--csv", str(out / "c.csv"),
                        "--figure", str(out / "c.png")], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and "--load" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert list(out.iterdir()) == []


@pytest.mark.parametrize("height, k, P", [(8, 5, 2), (4, 7, 3)])
def test_gu_lookups_are_those_halfslots_make(height, k, P):
    """The model's share of a new unknown's entries that the largest rank looks up, against
    the entries each rank's ``HalfSlots`` asks for: every one of u = k h held unknowns in
    turn dropped and added again (a stand-in communicator of P ranks), the entries counted
    and averaged over the u unknowns."""
    from types import SimpleNamespace

    import numpy as np

    from fdsusp.fem.solvers.schur import HalfSlots

    model = _model()
    u = k * height
    keys = np.arange(u)
    shares = []
    for rank in range(P):
        asked = 0
        for s in range(u):
            G = HalfSlots(u, height=height, comm=SimpleNamespace(size=P, rank=rank))
            G.add(keys, lambda rows, cols: np.zeros((len(rows), len(cols))))
            G.keep(np.delete(keys, s))
            part: list[int] = []

            def entries(rows, cols, part=part):
                part.append(len(rows) * len(cols))
                return np.zeros((len(rows), len(cols)))

            G.add(keys, entries)
            asked += sum(part)
        shares.append(asked / u / u)
    assert sum(shares) == pytest.approx(1.0, abs=1e-12)
    assert max(shares) == pytest.approx(model.gu_shares(u, height, P)[1], abs=1e-12)


@pytest.mark.serial
def test_the_documented_table_is_its_measurements(tmp_path, python):
    """docs/cost_model.csv is what the script makes of the measurements saved beside it
    (docs/cost_model.json), byte for byte: the table, the formulas and the measurements
    agree."""
    out = tmp_path / "c.csv"
    r = subprocess.run([python, SCRIPT, "--load", str(ROOT / "docs" / "cost_model.json"),
                        "--csv", str(out), "--figure", str(tmp_path / "c.png")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert out.read_bytes() == (ROOT / "docs" / "cost_model.csv").read_bytes()
