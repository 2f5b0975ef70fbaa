"""docs/scripts/many_disk_study.py: one command runs the study's cases, a rerun skips what is
done, a larger --strain takes the finished seeds further, and the report holds each case's
ensemble rows."""

import csv
import importlib.util

import pytest
from support import ROOT, table

TINY = ["--disks", "4", "--phi", "0.2", "--n", "10", "--dt", "0.02", "--sample", "0.1",
        "--batches", "4"]


def study():
    spec = importlib.util.spec_from_file_location(
        "many_disk_study", ROOT / "docs" / "scripts" / "many_disk_study.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.serial
def test_run_rerun_extend_report(tmp_path, monkeypatch, capsys):
    """A study of one tiny case of two seeds: each seed reaches --strain, status says done,
    a rerun leaves the series bitwise as they were (nothing run), --strain 1.6 takes the
    finished seeds on to 1.6 with their first rows unchanged, and the report's rows are the
    case's ensemble.csv rows with the window."""
    S = study()
    monkeypatch.setattr(S, "CASES", {"tiny": (TINY, [1, 2])})
    monkeypatch.setattr(S, "FROM_STRAIN", 0.4)
    root, out = tmp_path / "study", tmp_path / "study.csv"
    args = ["--root", str(root), "--csv", str(out)]
    assert S.main(["run", *args, "--strain", "1.2"]) == 0
    for seed in (1, 2):
        head, t = table(root / "tiny" / f"seed{seed}")
        assert t[-1, head.index("strain")] == pytest.approx(1.2)
    capsys.readouterr()
    assert S.main(["status", *args, "--strain", "1.2"]) == 0
    assert "done" in capsys.readouterr().out
    before = (root / "tiny" / "seed1" / "timeseries.csv").read_bytes()
    assert S.main(["run", *args, "--strain", "1.2"]) == 0
    assert (root / "tiny" / "seed1" / "timeseries.csv").read_bytes() == before
    assert S.main(["run", *args, "--strain", "1.6"]) == 0
    after = (root / "tiny" / "seed1" / "timeseries.csv").read_bytes()
    assert after.startswith(before) and len(after) > len(before)
    head, t = table(root / "tiny" / "seed2")
    assert t[-1, head.index("strain")] == pytest.approx(1.6)
    assert S.main(["report", *args, "--strain", "1.6"]) == 0
    with open(root / "tiny" / "ensemble.csv") as f:
        want = list(csv.DictReader(f))
    with open(out) as f:
        got = list(csv.DictReader(f))
    assert [{k: r[k] for k in want[0]} for r in got] == want
    assert {(r["case"], r["from_strain"], r["to_strain"]) for r in got} == {("tiny", "0.4",
                                                                              "1.6")}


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
