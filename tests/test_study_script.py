"""docs/scripts/many_disk_study.py: one command runs the study's cases, a rerun skips what is
done, a larger --strain takes the finished seeds further, and the report holds each case's
ensemble rows."""

import csv
import importlib
import importlib.util
import math

import numpy as np
import pytest
from support import ROOT, table

from fdsusp.post.intervals import ensemble

TINY = ["--sample", "0.1", "--batches", "4", "--repulsion-range", "0.15"]  # pairs repel


def study():
    spec = importlib.util.spec_from_file_location(
        "many_disk_study", ROOT / "docs" / "scripts" / "many_disk_study.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def same_table(got, want):
    """The CSV ``got`` is ``want``: bit for bit, but for the 95 % half-widths on another
    SciPy than the one that wrote ``want``, whose Student t quantile differs in its last bits
    (``stats.t.ppf(0.975, 5)``: 4e-10 relatively between SciPy 1.10 and 1.15, Debian 12 and
    13): those to 1e-9 relatively."""
    import scipy

    if got.read_bytes() == want.read_bytes():
        return
    with open(got, newline="") as f, open(want, newline="") as g:
        a, b = list(csv.reader(f)), list(csv.reader(g))
    assert scipy.__version__ != WROTE_WITH and len(a) == len(b) and a[0] == b[0], got
    loose = [i for i, k in enumerate(a[0]) if k.startswith("ci95")]
    for x, y in zip(a[1:], b[1:]):
        assert [v for i, v in enumerate(x) if i not in loose] == \
            [v for i, v in enumerate(y) if i not in loose], x
        for i in loose:
            assert float(x[i]) == pytest.approx(float(y[i]), rel=1e-9, nan_ok=True), (x, i)


#: The SciPy of Debian 12, which writes the committed table.
WROTE_WITH = "1.10.1"


def test_report_keeps_the_rows_of_runs_elsewhere(tmp_path, capsys):
    """From the committed records, ``report --keep`` writes the study's own table back bit for
    bit (:func:`same_table`; the cases not recorded keep their rows), its differences as the
    committed ones (those of a seed alone of a case not recorded kept from the differences
    file), and the figures of the means; the figures of the configurations only once every
    phi = 0.3 case is recorded. Without --keep and with no records it writes nothing."""
    S = study()
    table_, diffs = ROOT / "docs" / "many_disk_study.csv", ROOT / "docs" / \
        "many_disk_study_differences.csv"
    out, empty = tmp_path / "study.csv", tmp_path / "empty"
    empty.mkdir()
    out.write_bytes(table_.read_bytes())
    args = ["report", "--csv", str(out), "--figures", str(tmp_path / "figures")]
    assert S.main([*args, "--records", str(empty)]) == 1
    assert out.read_bytes() == table_.read_bytes()
    assert not (tmp_path / "study_differences.csv").exists()
    lines = diffs.read_bytes().splitlines(keepends=True)     # only a seed alone's rows
    (tmp_path / "study_differences.csv").write_bytes(
        b"".join(lines[:1] + [x for x in lines[1:] if b"/seed" in x.split(b",")[1]]))
    capsys.readouterr()
    assert S.main([*args, "--keep"]) == 0
    same_table(out, table_)
    same_table(tmp_path / "study_differences.csv", diffs)
    for png in ("study_rheology.png", "study_shift_factor.png"):
        assert (tmp_path / "figures" / png).read_bytes()[:4] == b"\x89PNG", png
    recorded = {p.stem for p in S.RECORDS.glob("*.json")}
    phi03 = {c for c, v in S.CASES.items() if v["phi"] == 0.3 and v["disks"] == 24
             and v["n"] == 50}
    assert (tmp_path / "figures" / "study_pair_distribution.png").exists() == (phi03 <=
                                                                                recorded)
    if not phi03 <= recorded:
        assert "left as they are" in capsys.readouterr().out


@pytest.mark.serial
def test_run_rerun_extend_report(tmp_path, monkeypatch, capsys):
    """A study of one tiny case of two seeds: each seed reaches --strain and is recorded (seed
    1 while seed 2 runs), status says done,
    a rerun leaves the series bitwise as they were (nothing run), --strain 1.6 takes the
    finished seeds on to 1.6 with their first rows unchanged, and the report's rows are the
    case's ensemble.csv rows with the window."""
    S = study()
    monkeypatch.setattr(S, "CASES", {"tiny": S.case(4, 0.2, n=10, dt=0.02, seeds=[1, 2])})
    monkeypatch.setattr(S, "COMMON", TINY)
    monkeypatch.setattr(S, "FROM_STRAIN", 0.4)
    root, out = tmp_path / "study", tmp_path / "study.csv"
    args = ["--root", str(root), "--csv", str(out), "--figures", str(tmp_path / "figures"),
            "--records", str(tmp_path / "records")]
    monkeypatch.setattr(S, "LOOK", 0.05)           # seed 1 recorded while seed 2 runs
    calls, record = [], S.record
    monkeypatch.setattr(S, "record", lambda names, a, seeds=None: (
        calls.append((list(seeds), p.poll() is None)), record(names, a, seeds))[1])
    popen = S.subprocess.Popen

    def keep(*args, **kwargs):
        global p
        p = popen(*args, **kwargs)
        return p

    monkeypatch.setattr(S.subprocess, "Popen", keep)
    assert S.main(["run", *args, "--strain", "1.2"]) == 0
    assert calls[0] == ([1], True) and [s for c, _ in calls for s in c] == [1, 2]
    for seed in (1, 2):
        head, t = table(root / "tiny" / f"seed{seed}")
        assert t[-1, head.index("strain")] == pytest.approx(1.2)
    monkeypatch.undo()
    monkeypatch.setattr(S, "CASES", {"tiny": S.case(4, 0.2, n=10, dt=0.02, seeds=[1, 2])})
    monkeypatch.setattr(S, "COMMON", TINY)
    monkeypatch.setattr(S, "FROM_STRAIN", 0.4)
    capsys.readouterr()
    assert S.main(["status", *args, "--strain", "1.2"]) == 0
    assert "done" in (said := capsys.readouterr().out) and said.count("recorded") == 2
    before = (root / "tiny" / "seed1" / "timeseries.csv").read_bytes()
    assert S.main(["run", *args, "--strain", "1.2"]) == 0
    assert (root / "tiny" / "seed1" / "timeseries.csv").read_bytes() == before
    assert S.main(["run", *args, "--strain", "1.6"]) == 0
    after = (root / "tiny" / "seed1" / "timeseries.csv").read_bytes()
    assert after.startswith(before) and len(after) > len(before)
    head, t = table(root / "tiny" / "seed2")
    assert t[-1, head.index("strain")] == pytest.approx(1.6)
    assert S.main(["report", *args[2:], "--strain", "1.6"]) == 0
    with open(root / "tiny" / "ensemble.csv") as f:
        want = list(csv.DictReader(f))
    with open(out) as f:
        got = list(csv.DictReader(f))
    assert [{k: r[k] for k in want[0]} for r in got[:len(want)]] == want
    assert {(r["case"], r["from_strain"], r["to_strain"]) for r in got} == {("tiny", "0.4",
                                                                              "1.6")}
    # the direct part of eta_r: the ensemble of the seeds' sigma12_direct over the window
    # (eta0 = 1, rate 1), read here from the series
    windows = []
    for seed in (1, 2):
        head, t = table(root / "tiny" / f"seed{seed}")
        win = t[:, head.index("strain")] >= 0.4 - 1e-9
        windows.append(t[win, head.index("sigma12_direct")])
    e = ensemble(windows, 4)
    (direct,) = [r for r in got if r["quantity"] == "eta_r_direct"]
    assert abs(e["mean"]) > 1e-6                          # the pairs do repel
    assert float(direct["mean"]) == pytest.approx(e["mean"], rel=1e-12, abs=1e-15)
    assert float(direct["ci95"]) == pytest.approx(e["ci"], rel=1e-12, abs=1e-15)
    # the bond fractions: each seed's nearest neighbours found by hand over the 3 x 3 images
    # (j + (m shift + k L, m H)) at the window's strains every --sample, counted in the ranges
    fractions = {q: [] for q in S.BONDS}
    for seed in (1, 2):
        head, t = table(root / "tiny" / f"seed{seed}")
        col = {h: t[:, i] for i, h in enumerate(head)}
        rows = [int(np.argmin(abs(col["strain"] - x))) for x in np.arange(0.4, 1.6 + 1e-9, 0.1)]
        per = {q: [] for q in S.BONDS}
        for r in rows:
            c = [(col[f"x_{i}"][r], col[f"y_{i}"][r]) for i in range(4)]
            angles = []
            for i in range(4):
                best = min((math.hypot(*b), b) for j in range(4) if j != i
                           for m in (-1, 0, 1) for k in (-1, 0, 1)
                           for b in [(c[j][0] + m * col["shift"][r] + k - c[i][0],
                                      c[j][1] + m - c[i][1])])[1]
                angles.append(math.degrees(math.atan2(best[1], best[0])) % 180)
            for q, ranges in S.BONDS.items():
                per[q].append(np.mean([any(lo <= x < hi for lo, hi in ranges)
                                       for x in angles]))
        for q in S.BONDS:
            fractions[q].append(np.array(per[q]))
    for q in S.BONDS:
        (row,) = [r for r in got if r["quantity"] == q]
        e = ensemble(fractions[q], 4)                  # 13 configurations: 4 batches
        assert float(row["mean"]) == pytest.approx(e["mean"], rel=1e-12, abs=1e-15), q
        assert float(row["ci95"]) == pytest.approx(e["ci"], rel=1e-12, abs=1e-15), q
    # the shift factor: each seed's ratio of its window means (of the samples its 4 batches
    # keep: the first len % 4 dropped), across the seeds
    ratios = []
    for seed in (1, 2):
        head, t = table(root / "tiny" / f"seed{seed}")
        win = t[t[:, head.index("strain")] >= 0.4 - 1e-9]
        win = win[len(win) % 4:]
        ratios.append(win[:, head.index("psi1_r")].mean() / win[:, head.index("eta_r")].mean()**2)
    (shift,) = [r for r in got if r["quantity"] == "shift_factor"]
    assert float(shift["mean"]) == pytest.approx(np.mean(ratios), rel=1e-12)
    assert float(shift["ci95"]) == pytest.approx(12.7062047 * abs(ratios[0] - ratios[1]) / 2,
                                                 rel=1e-6)     # t_{0.975, 1} s / sqrt(2)
    # a case whose seeds were added to (seed 3 not run) reports on its seeds done: the
    # same rows as the demo's ensemble.csv of those seeds
    monkeypatch.setattr(S, "CASES", {"tiny": S.case(4, 0.2, n=10, dt=0.02, seeds=[1, 2, 3])})
    monkeypatch.setattr(S, "SEEDS", [1, 2])
    assert S.main(["report", *args[2:], "--strain", "1.6"]) == 0
    with open(out) as f:
        partial = list(csv.DictReader(f))
    assert [r["quantity"] for r in partial] == [r["quantity"] for r in got]
    for r, g in zip(partial, got):
        assert r["seeds"] == "1 2" and r["batches"] == g["batches"], r["quantity"]
        for k in ("mean", "ci95", "ci95_batch"):
            assert float(r[k]) == pytest.approx(float(g[k]), rel=1e-12, abs=1e-15, nan_ok=True)
    for png in ("study_rheology.png", "study_shift_factor.png"):
        assert (tmp_path / "figures" / png).read_bytes()[:4] == b"\x89PNG", png
    # a case of one seed (the mesh check): its shift factor's half-width from its batches,
    # the ratios of the batches' means (by hand: the last rows cut into equal batches)
    monkeypatch.setattr(S, "CASES", {"tiny": S.case(4, 0.2, n=10, dt=0.02, seeds=[1])})
    monkeypatch.setattr(S, "SEEDS", [1])
    assert S.main(["report", *args[2:], "--strain", "1.6"]) == 0
    with open(out) as f:
        one = list(csv.DictReader(f))
    (shift,) = [r for r in one if r["quantity"] == "shift_factor"]
    b = int(shift["batches"])
    head, t = table(root / "tiny" / "seed1")
    win = t[(t[:, head.index("strain")] >= 0.4 - 1e-9)
            & (t[:, head.index("strain")] <= 1.6 + 1e-9)]
    cut = {q: win[len(win) % b:, head.index(q)].reshape(b, -1).mean(axis=1)
           for q in ("eta_r", "psi1_r")}
    ratios = cut["psi1_r"] / cut["eta_r"]**2
    t95 = {2: 12.7062047, 3: 4.30265273, 4: 3.18244631, 5: 2.77644511, 10: 2.26215716}[b]
    assert shift["seeds"] == "1" and b == int(one[0]["batches"])
    assert float(shift["mean"]) == pytest.approx(cut["psi1_r"].mean() / cut["eta_r"].mean()**2,
                                                 rel=1e-12)
    assert float(shift["ci95"]) == pytest.approx(t95 * ratios.std(ddof=1) / np.sqrt(b),
                                                 rel=1e-6)
    # a case named without --figures: the table, but not the study's figures from it alone
    shown = ROOT / "docs" / "figures" / "study_rheology.png"
    before = shown.read_bytes()
    capsys.readouterr()
    assert S.main(["report", "tiny", "--records", str(tmp_path / "records"), "--csv",
                   str(tmp_path / "one.csv"), "--strain", "1.6"]) == 0
    assert "figures: not written" in capsys.readouterr().out
    assert (tmp_path / "one.csv").is_file() and shown.read_bytes() == before
    # the records outlive the runs: without --root's runs the report is the same bit for
    # bit, and a rerun runs nothing (the seeds recorded), nor makes the case's folder again
    (tmp_path / "again").mkdir()
    root.rename(tmp_path / "gone")
    assert S.main(["report", "tiny", "--records", str(tmp_path / "records"), "--csv",
                   str(tmp_path / "again" / "one.csv"), "--strain", "1.6"]) == 0
    for f in ("one.csv", "one_differences.csv"):
        assert (tmp_path / "again" / f).read_bytes() == (tmp_path / f).read_bytes(), f
    assert S.main(["run", *args, "--strain", "1.6"]) == 0
    assert not (root / "tiny").exists()
    # with --keep, rows on more seeds than recorded (runs lost, being made again seed by
    # seed) are kept as they are; rows on as many seeds are replaced by the records'
    with open(tmp_path / "one.csv", newline="") as f:
        lines = list(csv.reader(f))
    assert {x[-1] for x in lines[1:]} == {"1"}
    more, edited = tmp_path / "more.csv", tmp_path / "edited.csv"
    for path, change in ((more, lambda x: x[:-1] + ["1 2"]), (edited, lambda x: x)):
        rows = [lines[0]] + [change(list(x)) for x in lines[1:]]
        if path == edited:
            rows[1][lines[0].index("mean")] = "123.0"
        with open(path, "w", newline="") as f:
            csv.writer(f).writerows(rows)
    for table_, want in ((more, more.read_bytes()), (edited, (tmp_path / "one.csv").read_bytes())):
        assert table_.read_bytes() != (tmp_path / "one.csv").read_bytes()
        assert S.main(["report", "tiny", "--keep", "--records", str(tmp_path / "records"),
                       "--csv", str(table_), "--strain", "1.6"]) == 0
        assert table_.read_bytes() == want, table_


def test_differences_and_their_significance():
    """The differences of the pairs: the means' difference, the half-widths added in
    quadrature (3-4-5) and significant where the difference is larger (hand arithmetic); a
    pair or a quantity missing on either side, or not finite, is left out."""
    S = study()
    got = {("a", "eta_r"): (3.0, 0.3), ("b", "eta_r"): (2.0, 0.4),
           ("a", "psi1_r"): (1.0, 0.3), ("b", "psi1_r"): (1.2, 0.4),
           ("a", "N1"): (1.0, float("nan")), ("b", "N1"): (1.0, 0.1),
           ("a", "chain_fraction"): (0.1, 0.1)}
    rows = S.differences(got, [("a", "b"), ("a", "c")])
    assert [(r["case"], r["against"], r["quantity"], r["significant"]) for r in rows] == [
        ("a", "b", "eta_r", True), ("a", "b", "psi1_r", False)]
    assert rows[0]["difference"] == 1.0 and rows[0]["ci95"] == pytest.approx(0.5, rel=1e-15)
    assert rows[1]["difference"] == pytest.approx(-0.2) and rows[1]["ci95"] == \
        pytest.approx(0.5, rel=1e-15)


@pytest.mark.parametrize("argv, words", [(["run", "nocase"], "CASE"),
                                         (["run", "--jobs", "0"], "--jobs"),
                                         (["status", "--strain", "nan"], "--strain"),
                                         (["report", "--strain", "5"], "--strain")])
def test_bad_input(argv, words, capsys, tmp_path):
    """Unknown cases, --jobs < 1 and a --strain not beyond the window's start: exit 2,
    naming the argument, nothing written."""
    S = study()
    with pytest.raises(SystemExit) as e:
        S.main([*argv, "--root", str(tmp_path / "r")])
    assert e.value.code == 2 and words in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_a_study_of_another_commit_refused(tmp_path, monkeypatch, capsys):
    """A study whose commit.txt names another commit of fdsusp than this checkout's is not
    gone on with (exit 2, naming --root and --any-commit; no case folder made): its seeds
    would mix two versions of the numerics."""
    S = study()
    if S.commit() is None:
        pytest.skip("not a git checkout")
    monkeypatch.setattr(S, "CASES", {"tiny": S.case(4, 0.2, n=10, dt=0.02, seeds=[1])})
    root = tmp_path / "study"
    root.mkdir()
    (root / "commit.txt").write_text("0123abc\n")
    assert S.main(["run", "--root", str(root), "--records", str(tmp_path / "records")]) == 2
    err = capsys.readouterr().err
    assert "0123abc" in err and "--any-commit" in err and "--root" in err
    assert not (root / "tiny").exists()


def test_every_case_reaches_the_demo_as_written():
    """Each case's options, as run, parse in demos/many_particles.py into the case's own
    parameters (a case whose option the demo dropped or read otherwise would run another
    study than the one written down)."""
    import sys

    S = study()
    sys.path.insert(0, str(S.DEMO.parent))
    try:
        demo = importlib.import_module("many_particles")
    finally:
        sys.path.pop(0)
    for name, c in S.CASES.items():
        P, a = demo.arguments(S.options(c) + ["--seeds", *map(str, c["seeds"])])
        f = P.fluid
        assert (a.disks, a.phi, P.numerics.n, a.seeds) == (c["disks"], c["phi"], c["n"],
                                                           c["seeds"]), name
        assert P.numerics.L == pytest.approx(c["side"], rel=1e-12), name
        assert f.newtonian == (c["we"] is None) and f.law == ("oldroyd_b" if c["law"] ==
                                                               "newtonian" else c["law"]), name
        if c["we"] is not None:
            assert f.we == c["we"], name
        assert f.formulation == (c["formulation"] or "stress"), name
        if c["dt"] is not None:
            assert P.numerics.dt == c["dt"], name


@pytest.mark.serial
def test_a_stopped_study_stops_its_case(tmp_path, monkeypatch):
    """SIGTERM to the study while a case runs reaches the case (it was left running, an
    orphan, before): the study returns 5 once the case has stopped after its step under
    way, the seed's checkpoint is there, and a rerun takes the seed on to the end."""
    import os
    import signal
    import threading
    import time

    S = study()
    monkeypatch.setattr(S, "CASES", {"tiny": S.case(4, 0.2, n=10, dt=0.02, seeds=[1])})
    monkeypatch.setattr(S, "COMMON", TINY)
    monkeypatch.setattr(S, "FROM_STRAIN", 0.4)
    root = tmp_path / "study"
    series = root / "tiny" / "seed1" / "timeseries.csv"

    def stop_when_running():
        while not (series.is_file() and len(series.read_text().splitlines()) > 3):
            time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=stop_when_running, daemon=True).start()
    records = ["--records", str(tmp_path / "records")]      # never the repository's
    assert S.main(["run", "--root", str(root), "--strain", "20", *records]) == 5
    head, t = table(root / "tiny" / "seed1")
    stopped = t[-1, head.index("strain")]
    assert 0 < stopped < 1 and (root / "tiny" / "seed1" / "checkpoint").exists()
    assert S.main(["run", "--root", str(root), "--strain", "1", *records]) == 0
    head, t = table(root / "tiny" / "seed1")
    assert t[-1, head.index("strain")] == pytest.approx(1.0)


@pytest.mark.parametrize("width", [3, 700, 5000])
def test_the_last_strain_of_rows_of_any_width(tmp_path, width):
    """The strain of a series' last row, as written, for rows narrower and wider than the
    first read from the file's end (48 disks write 6 kB a row: their seeds, never seen at
    the strain, were not recorded); 0 for a series with no row, or no file."""
    S = study()
    rng = np.random.default_rng(width)
    head = ",".join(["time", "strain"] + [f"x{i}" for i in range(width)])
    rows = [rng.random(width + 2) for _ in range(5)]
    rows[-1][1] = 29.999999999999996
    (tmp_path / "timeseries.csv").write_text(head + "\n" + "".join(
        ",".join(repr(float(v)) for v in r) + "\n" for r in rows))
    assert S.strain_now(tmp_path) == rows[-1][1]
    (tmp_path / "timeseries.csv").write_text(head + "\n")
    assert S.strain_now(tmp_path) == 0.0
    assert S.strain_now(tmp_path / "none") == 0.0
