"""A resumed run cannot mix two runs: the checkpoint carries the parameters it was written
with, and ``--resume`` refuses, by field and with both values, any change of them but those
that :data:`fdsusp.parameters.record.GOES_ON` allows (how far the run goes, what it writes,
the solver); a hand-edited ``parameters.json`` is caught the same way, with nothing written."""

import json
from dataclasses import asdict

import pytest
from support import demo

from fdsusp.parameters import Parameters
from fdsusp.parameters.record import GOES_ON

pytestmark = pytest.mark.serial   # the demo's exit code and stderr in this process

BASE = Parameters.of(n=8, dt=0.02, strain=0.04, we=0.5, disks=[[0.45, 0.9, 0.15]],
                     checkpoint_every=1, output="x")


def changed(value):
    """Another value of the same kind."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, (int, float)):
        return value + 1
    if isinstance(value, str):
        return value + "_other"
    if isinstance(value, list):
        return [*value, [0.1, 0.1, 0.05]]
    if isinstance(value, dict):
        return {**value, "extra": 1.0}
    return 1.0                                    # None


FIELDS = [(g, k) for g, d in asdict(BASE).items() if isinstance(d, dict) for k in d]


def refused_resume(name, out, capsys) -> str:
    """The demo's ``--resume`` of ``out`` to strain 0.06: its exit code must be 2 and the run's
    files unchanged; returns its stderr on one line."""
    files = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    capsys.readouterr()
    try:
        code = demo(name).main(["--resume", str(out), "--strain", "0.06", "--no-progress"])
    except SystemExit as stop:
        code = stop.code
    err = " ".join(capsys.readouterr().err.split())
    assert code == 2, err
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == files
    return err


@pytest.mark.parametrize("group, key", FIELDS, ids=[f"{g}.{k}" for g, k in FIELDS])
def test_every_field_is_compared_or_allowed(group, key):
    """Each field of the record changed in turn: named with both values, or allowed (by
    GOES_ON, documented), never dropped."""
    record = json.loads(json.dumps(asdict(BASE)))
    before = record[group][key]
    record[group][key] = changed(before)
    words = BASE.changes_from(record)
    if group in GOES_ON or f"{group}.{key}" in GOES_ON:
        assert words == []
    else:
        assert (f"{group}.{key}: {changed(before)!r} in the checkpoint, {before!r} now"
                in words)
    assert BASE.changes_from(json.loads(json.dumps(asdict(BASE)))) == []


def test_a_reversal_extended_is_the_same_run():
    """--strain extends a reversal that reverses at half its first strain: the same run; a
    reversal elsewhere is another run."""
    P = BASE.replace(shear="reversal")
    record = asdict(P)
    assert P.extended(0.08).changes_from(record) == []
    assert P.replace(shear_options={"reverse_at": 0.03}).changes_from(record) == [
        "shear.options: {'reverse_at': 0.02} in the checkpoint, {'reverse_at': 0.03} now"]


@pytest.mark.parametrize("edit, words", [
    (("fluid", "we", 0.7), "fluid.we: 0.5 in the checkpoint, 0.7 now"),
    (("fluid", "eta_s", 0.6), "fluid.eta_s: 0.5 in the checkpoint, 0.6 now"),
    (("numerics", "frame", "balanced"), "numerics.frame: 'point' in the checkpoint"),
    (("particles", "disks", [[0.5, 0.5, 0.21]]), "particles.disks: [[0.5, 0.5, 0.2]] in the"),
])
def test_an_edited_record_is_refused_by_name(tmp_path, capsys, edit, words):
    """single_particle.py stopped at its checkpoint; its parameters.json edited by hand; then
    --resume: exit 2 naming the field and both values, the run's files unchanged."""
    out = tmp_path / "run"
    argv = ["--n", "8", "--dt", "0.02", "--strain", "0.04", "--checkpoint-every", "1",
            "--no-progress", "--output", str(out)]
    assert demo("single_particle").main(argv) == 0
    path = out / "parameters.json"
    rec = json.loads(path.read_text())
    group, key, value = edit
    rec["parameters"][group][key] = value
    path.write_text(json.dumps(rec))
    err = refused_resume("single_particle", out, capsys)
    assert words in err and "Traceback" not in err, err


@pytest.mark.parametrize("name, words", [("many_particles", "each seed from its checkpoint"),
                                         ("ellipse_orbits", "each case from its checkpoint")])
def test_studies_say_how_they_go_on(tmp_path, capsys, name, words):
    """The demos that run several cases go on when run again; --resume says so (exit 2)."""
    with pytest.raises(SystemExit) as stop:
        demo(name).main(["--resume", str(tmp_path)])
    assert stop.value.code == 2 and words in capsys.readouterr().err


@pytest.mark.parametrize("strain", ["nan", "inf"])
def test_resume_to_a_strain_that_is_no_number_names_it(tmp_path, capsys, strain):
    """--resume with --strain nan or inf: exit 2 naming --strain (was a traceback)."""
    out = tmp_path / "run"
    assert demo("startup_shear").main(["--n", "4", "--dt", "0.02", "--strain", "0.04",
                                       "--no-progress", "--output", str(out)]) == 0
    capsys.readouterr()
    with pytest.raises(SystemExit) as stop:
        demo("startup_shear").main(["--resume", str(out), "--strain", strain, "--no-progress"])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and f"--strain {strain}: the final strain must be" in err, err


def test_a_checkpoint_of_an_older_fdsusp_is_refused(tmp_path, capsys):
    """A checkpoint without the parameters it was written with (an fdsusp before the DEVSS tie
    of issue 37, whose solver cache belongs to other equations): --resume exit 2, saying so,
    the files unchanged."""
    out = tmp_path / "run"
    assert demo("startup_shear").main(["--n", "4", "--dt", "0.02", "--strain", "0.04",
                                       "--checkpoint-every", "1", "--no-progress", "--output",
                                       str(out)]) == 0
    path = out / "checkpoint" / "checkpoint.json"
    rec = json.loads(path.read_text())
    del rec["info"]["parameters"]
    path.write_text(json.dumps(rec))
    assert "written by an older fdsusp" in refused_resume("startup_shear", out, capsys)
