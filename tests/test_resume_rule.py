"""A resumed run cannot mix two runs: the checkpoint carries the parameters it was written
with, and ``--resume`` refuses, by field and with both values, any change of them but those
that :data:`fdsusp.parameters.record.GOES_ON` allows (how far the run goes, what it writes,
the solver); a hand-edited ``parameters.json`` is caught the same way, with nothing written."""

import json
import shutil
from dataclasses import asdict
from pathlib import Path

import pytest
from support import ROOT, demo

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


def test_a_reversal_extended_is_the_same_run():
    """--strain extends a reversal that reverses at half its first strain: the same run; a
    reversal elsewhere is another run."""
    P = BASE.replace(shear="reversal")
    record = asdict(P)
    assert P.extended(0.08).changes_from(record) == []
    assert P.replace(shear_options={"reverse_at": 0.03}).changes_from(record) == [
        "shear.options: {'reverse_at': 0.02} in the checkpoint, {'reverse_at': 0.03} now"]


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


def _checkpoint_edited(tmp_path, edit) -> Path:
    """A tiny startup_shear run with its checkpoint's facts changed by ``edit(info)``."""
    out = tmp_path / "run"
    assert demo("startup_shear").main(["--n", "4", "--dt", "0.02", "--strain", "0.04",
                                       "--checkpoint-every", "1", "--no-progress", "--output",
                                       str(out)]) == 0
    path = out / "checkpoint" / "checkpoint.json"
    rec = json.loads(path.read_text())
    edit(rec["info"])
    path.write_text(json.dumps(rec))
    return out


def test_a_checkpoint_of_an_older_fdsusp_is_refused(tmp_path, capsys):
    """A checkpoint without the parameters it was written with (an fdsusp before the DEVSS tie
    of issue 37, whose solver cache belongs to other equations): --resume exit 2, saying so,
    the files unchanged."""
    out = _checkpoint_edited(tmp_path, lambda info: info.pop("parameters"))
    assert "written by an older fdsusp" in refused_resume("startup_shear", out, capsys)


@pytest.mark.parametrize("version", [None, 1, "x"])
def test_a_checkpoint_of_other_equations_is_refused(tmp_path, capsys, version):
    """A checkpoint of another version of the discrete equations (none recorded: version 1,
    before e's tie across the sliding sides and the balanced frame in y; or an edited one):
    --resume exit 2 naming both versions, the files unchanged."""
    from fdsusp.run.checkpoint import EQUATIONS

    def edit(info):
        assert info.pop("equations") == EQUATIONS             # as written
        if version is not None:
            info["equations"] = version

    err = refused_resume("startup_shear", _checkpoint_edited(tmp_path, edit), capsys)
    assert f"version {version or 1} of the discrete equations" in err
    assert f"has version {EQUATIONS}" in err


# The end to end rule: a checkpoint of single_particle.py, each field of its record edited in
# turn (in parameters.json, and in the checkpoint's own copy), then --resume.
RUN = ["--n", "8", "--dt", "0.02", "--strain", "0.04", "--checkpoint-every", "1",
       "--no-progress"]
#: A value of each field that GOES_ON lets change, valid for the run (a field that GOES_ON
#: allows without one here fails the test).
GOES_ON_VALUES = {"output.folder": "elsewhere", "output.write_every": 2,
                  "output.snapshots": [0.06], "output.movie": 0.02,
                  "output.checkpoint_every": 2, "shear.strain": 0.08,
                  "numerics.solver": "direct",
                  "numerics.petsc_options": {"mat_mumps_icntl_14": "50"},
                  "numerics.allow_large_dt": True}


@pytest.fixture(scope="module")
def stopped(tmp_path_factory):
    """A run of single_particle.py with its checkpoint at its end (strain 0.04)."""
    out = tmp_path_factory.mktemp("stopped") / "run"
    assert demo("single_particle").main([*RUN, "--output", str(out)]) == 0
    return out


def _record_fields(folder):
    """(group, key) of every field of the record of parameters.json, and ("demo", None)."""
    rec = json.loads((folder / "parameters.json").read_text())["parameters"]
    return [(g, k) for g, d in rec.items() if isinstance(d, dict) for k in d] + [("demo", None)]


def _edit(path, group, key, value, inside):
    rec = json.loads(path.read_text())
    d = rec[inside]
    if key is None:
        d[group] = value
    else:
        d[group][key] = value
    path.write_text(json.dumps(rec))


@pytest.mark.parametrize("where", ["parameters.json", "checkpoint"])
def test_resume_refuses_or_allows_every_field_of_the_record(stopped, tmp_path, capsys, where):
    """Each field of the record (from the record itself, so a new field is covered) changed in
    turn, then --resume: refused by name (exit 2, the run's files unchanged), or allowed by
    GOES_ON: then both checks of a resume (the demo's, before DOLFINx, and the simulation's,
    the same function) take the change, and the guide names it as one that may change."""
    from fdsusp.run import checkpoint

    guide = (ROOT / "docs" / "guide" / "long_runs.md").read_text()
    fields = _record_fields(stopped)
    assert len(fields) > 30 and ("fluid", "we") in fields
    allowed = []
    for group, key in fields:
        name = group if key is None else f"{group}.{key}"
        out = tmp_path / name
        shutil.copytree(stopped, out)
        rec = json.loads((out / "parameters.json").read_text())["parameters"]
        before = rec[group] if key is None else rec[group][key]
        goes_on = group in GOES_ON or name in GOES_ON
        value = GOES_ON_VALUES[name] if goes_on else changed(before)
        if where == "parameters.json":
            _edit(out / "parameters.json", group, key, value, "parameters")
        else:
            path = out / "checkpoint" / "checkpoint.json"
            rec = json.loads(path.read_text())
            (rec["info"]["parameters"] if key is None else rec["info"]["parameters"][group]
             )[key or group] = value
            path.write_text(json.dumps(rec))
        if not goes_on:
            err = refused_resume("single_particle", out, capsys)
            old, new = (before, value) if where == "parameters.json" else (value, before)
            assert "Traceback" not in err, err
            assert (f"{name}: {old!r} in the checkpoint, {new!r} now" in err
                    or f"parameters.json: {key} = {value!r}: must be" in err), (name, err)
            continue
        allowed.append(name)
        P, _ = demo("single_particle").arguments(["--resume", str(out), "--no-progress"])
        got = P.flat() if key is None else asdict(P)[group]
        if where == "parameters.json" and name != "output.folder":
            assert got[key] == value, name                 # the change is taken
        info = checkpoint.record(out)["info"]
        checkpoint.check_parameters(info, P)              # and the simulation's check too
        assert f"`{group if group in GOES_ON else name}`" in guide, name
    assert sorted(allowed) == sorted(n for n in GOES_ON_VALUES
                                     if any(n == f"{g}.{k}" for g, k in fields))


def test_a_resume_goes_on_with_an_allowed_change(stopped, tmp_path, capsys):
    """The solver changed in parameters.json (GOES_ON): --resume runs on to its strain with it
    (exit 0) and records it."""
    out = tmp_path / "run"
    shutil.copytree(stopped, out)
    _edit(out / "parameters.json", "numerics", "solver", "direct", "parameters")
    code = demo("single_particle").main(["--resume", str(out), "--strain", "0.06",
                                         "--no-progress"])
    assert code == 0, capsys.readouterr().err
    rec = json.loads((out / "parameters.json").read_text())["parameters"]
    assert rec["numerics"]["solver"] == "direct" and rec["shear"]["strain"] == 0.06


def test_the_api_refuses_a_resume_with_other_parameters(stopped, tmp_path):
    """Runner.run(resume=True) of a Simulation of other parameters than its checkpoint's: a
    ValueError naming the field and both values, the run's files unchanged."""
    from fdsusp.run.runner import Runner
    from fdsusp.run.simulation import Simulation

    out = tmp_path / "run"
    shutil.copytree(stopped, out)
    files = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    P = Parameters.from_file(out / "parameters.json").replace(we=0.7, strain=0.06,
                                                           output=str(out))
    with pytest.raises(ValueError, match=r"fluid\.we: 0\.5 in the checkpoint, 0\.7 now"):
        Runner(Simulation(P)).run(progress=False, resume=True)
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == files
