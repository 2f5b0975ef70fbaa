"""Hostile input to every entry point, in one table (issues 8, 20, 33): every demo, ``python -m
fdsusp.post.average`` / ``post.pictures`` / ``app.sweep``, the benchmarks, the docs scripts
and the Python API. Each row is the input, the exit code expected (2: bad input; 0 for
``--help``) or the Python exception, and the words the message must hold (the option's own
name first); every row is also checked for no traceback on stderr, nothing written in the
test's folder (the output folder absent) and nothing written in /.

The rows run in this process (a demo's ``main(argv)``, a command's ``main``, a benchmark's
``main`` with its argv, a docs script by ``runpy`` as ``__main__``; one rank), grouped by entry
point into one test each (the suite's per-test clean-up costs a tenth of a second), so a
refusal costs milliseconds; a wrongly accepted input would run a tiny case (n = 8, 10 steps)
and fail its row. A sample of rows also runs as a user runs it, in a process of its own
(``slow``). A config never makes fdsusp import a law file that the command line does not
name, and the picture helper imports nothing from the working folder.
"""

import importlib
import importlib.util
import json
import math
import os
import runpy
import subprocess
import sys

from mpi4py import MPI

import numpy as np
import pytest
from support import demo

from fdsusp.parameters import Parameters, check_types
from fdsusp.run import preflight

pytestmark = pytest.mark.serial  # stderr and exit codes of one process

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TRANSPORT_ONLY = os.path.join(ROOT, "tests", "laws", "transport_only.py")
BASE = ["--n", "8", "--dt", "0.02", "--strain", "0.2", "--no-progress"]
S, ONE, TWO, SIX = "startup_shear", "single_particle", "two_particles", "six_particles"

# Law modules written for the test ({law:NAME} in the arguments below)
GOOD_LAW = """
import ufl

def rate(tau, u, s, eta_p, lam):
    return -ufl.inner(tau, s) / lam * ufl.dx

def check(eta_p, lam):
    pass
"""
LAWS = {
    "syntax": "def rate(tau, u, s, eta_p, lam)\n    return 0\n",
    "raises": "raise RuntimeError('this law is broken')\n",
    "norate": "def check(eta_p, lam):\n    pass\n",
    "nocheck": GOOD_LAW.replace("def check", "def check_it"),
    "notcallable": GOOD_LAW + "\nrate = 3\n",
    "notaform": GOOD_LAW.replace("-ufl.inner(tau, s) / lam * ufl.dx", "tau"),
    "badshape": GOOD_LAW.replace("ufl.inner(tau, s)", "ufl.inner(tau, u)"),
    "noarg": GOOD_LAW.replace("ufl.inner(tau, s)", "ufl.inner(tau, tau)"),
    "badcheck": GOOD_LAW.replace("    pass", "    return 1 / 0"),
    "good": GOOD_LAW,
}
# Records for --config ({cfg:NAME}): text, or an object written as JSON
CONFIGS = {
    "notjson": "{not json",
    "list": "[1, 2]",
    "noparams": {"command": ["x"]},
    "paramslist": {"parameters": [1, 2]},
    "unknown": {"parameters": {"frobnicate": 1}},
    "newtonian_str": {"parameters": {"newtonian": "no"}},
    "n_float": {"parameters": {"n": 8.5}},
    "n_null": {"parameters": {"n": None}},
    "we_str": {"parameters": {"we": "0.5"}},
    "bool_int": {"parameters": {"allow_large_dt": 1}},
    "points_str": {"parameters": {"points": "many"}},
    "points_floats": {"parameters": {"points": [8.5]}},
    "disks_str": {"parameters": {"disks": "none"}},
    "disks_short": {"parameters": {"disks": [[0.5, 0.5]]}},
    "disks_text": {"parameters": {"disks": [["a", 0.5, 0.1]]}},
    "reverse_str": {"parameters": {"reverse_at": "half"}},
    "snapshots_number": {"parameters": {"snapshots": 1}},
    "output_number": {"parameters": {"output": 5}},
    "solver_number": {"parameters": {"solver": 1}},
    "demo_number": {"parameters": {"demo": 5}},
    "we_inf": '{"parameters": {"we": Infinity}}',
    "law_outside": {"parameters": {"law": TRANSPORT_ONLY}},
    "single": {"parameters": {"demo": "single_particle.py", "n": 8}},
    "startup": {"parameters": {"demo": "startup_shear.py", "n": 8}},
}
# Tables for --shear table ({tab:NAME}), as bytes
TABLES = {
    "three_cells": b"time,shear_rate\n0,1,5\n",
    "one_cell": b"time,shear_rate\n0,1\n0.1\n",
    "words": b"time,shear_rate\n0,abc\n",
    "inf": b"time,shear_rate\n0,inf\n",
    "nohead": b"0,1\n",
    "empty": b"time,shear_rate\n",
    "latin1": b"time,shear_rate\n0,\xe9\n",
    "unordered": b"time,shear_rate\n0,1\n0.1,2\n0.05,1\n",
    "fast": b"time,shear_rate\n0,1\n0.1,10\n",
    "huge": b"\xef\xbb\xbftime,shear_rate\n0,1e308\n",
    "zero": b"time,shear_rate\n0,0\n0.1,0\n",
}
T = ["--shear", "table", "--table"]
# Run folders with a timeseries.csv ({tmp}/NAME): a good short one, and broken ones
SERIES = {
    "run": "time,strain,sigma12,N1,eta_r,psi1_r\n" + "".join(
        f"{t:g},{t:g},1.1,0.5,1.1,0.5\n" for t in (0.0, 0.1, 0.2)),
    "s_empty": "",
    "s_nostrain": "a,b\n1,2\n",
    "s_header": "strain,eta_r\n",
    "s_ragged": "strain,eta_r\n0.1,1\n0.2\n",
    "s_words": "strain,eta_r\n0.1,x\n",
    "s_nodefaults": "time,strain,shear_rate\n0,0,1\n1,1,1\n",
}

BAD = [
    # not finite where a finite number is meant
    (S, ["--we", "inf"], ["we = inf", "finite"]),
    (S, ["--we", "nan"], ["we = nan", "finite"]),
    (S, ["--dt", "inf"], ["dt = inf", "finite"]),
    # stress substeps and both-sides diffusion (issue 30)
    (S, ["--substeps", "0"], ["substeps = 0", "--substeps", "integer >= 1 or auto"]),
    (S, ["--substeps", "1.5"], ["substeps = 1.5", "--substeps", "integer >= 1"]),
    (S, ["--substeps", "two"], ["substeps = 'two'", "--substeps", "or auto"]),
    (ONE, ["--substeps", "1000000000"], ["substeps = 1000000000", "below 1e-08 of the macro"]),
    (S, ["--eta-x", "-1"], ["eta_x = -1.0", "--eta-x", ">= 0"]),
    # the relaxation limit of the macro step with disks: c = dt (1 + eta_p/eta_s)/lam <= 0.25,
    # 0.75 with substeps, 1.5 with both-sides diffusion
    (ONE, ["--we", "0.05", "--substeps", "2", "--eta-x", "0"], ["0.75 lam", "(substeps)",
                                                                 "--eta-x 0.5"]),
    (ONE, ["--we", "0.02", "--substeps", "4", "--eta-x", "0.5"],
     ["1.5 lam", "(both-sides diffusion)", "dt <= 0.015"]),
    (S, ["--dt", "0.04", "--substeps", "1"], ["Courant number 0.16 > 0.125", "--substeps 2"]),
    (S, ["--dt", "nan"], ["dt = nan", "finite"]),
    (S, ["--strain", "inf"], ["strain = inf", "finite"]),
    (S, ["--eta-s", "inf"], ["eta_s = inf", "finite"]),
    (S, ["--eta-p", "nan"], ["eta_p = nan", "finite"]),
    (S, ["--shear", "oscillatory", "--frequency", "inf"], ["frequency = inf", "finite"]),
    (S, ["--shear", "reversal", "--reverse-at", "inf"], ["reverse_at = inf", "finite"]),
    (S, ["--shear", "reversal", "--reverse-at", "nan"], ["reverse_at = nan", "finite"]),
    (ONE, ["--radius", "inf"], ["disks", "finite"]),
    (ONE, ["--center", "nan", "0.5"], ["disks", "finite"]),
    (ONE, ["--repulsion", "inf", "--repulsion-range", "0.01"], ["repulsion = inf", "finite"]),
    (ONE, ["--repulsion", "1", "--repulsion-range", "nan"], ["repulsion_range = nan"]),
    (ONE, ["--snapshots", "inf"], ["snapshots", "finite"]),
    (TWO, ["--snapshots", "0.1", "nan"], ["snapshots", "finite"]),
    (TWO, ["--distance", "inf"], ["distance = inf", "[0, 0.5)"]),
    (TWO, ["--x-offset", "nan"], ["x_offset = nan", "[0, 0.5)"]),
    (SIX, ["--we", "inf"], ["we = inf", "finite"]),
    (SIX, ["--strain", "nan"], ["strain = nan", "finite"]),
    # a polymer viscosity so small that lam / eta_p overflows
    (S, ["--eta-p", "1e-320"], ["eta_p = 1e-320", "1e-10"]),
    (ONE, ["--eta-p", "1e-12"], ["eta_p = 1e-12", "1e-10"]),
    (S, ["--we", "1e300", "--eta-p", "1e-9"], ["lam / eta_p", "finite"]),
    # collocation points
    (ONE, ["--points", "100000000"], ["points = 100000000", "at most 48"]),
    (ONE, ["--points", "49"], ["points = 49", "at most 48"]),
    (TWO, ["--points", "33"], ["points = 33", "at most 32"]),
    # steps: at least one, a whole number of them
    (S, ["--dt", "0.5", "--strain", "0.2"], ["strain = 0.2", "--strain", "no step"]),
    (S, ["--strain", "0.21"], ["strain = 0.21", "whole number", "0.2"]),
    (S, ["--strain", "0.2000001"], ["whole number", "nearest allowed strain is 0.2"]),
    (TWO, ["--dt", "0.03"], ["strain = 0.2", "whole number", "0.21"]),
    # oscillatory shear: at least 20 steps per period
    (S, ["--shear", "oscillatory", "--frequency", "20"], ["--frequency", "--dt", "20",
                                                          "dt <= 0.01571"]),
    (SIX, ["--shear", "oscillatory", "--frequency", "100"], ["--frequency", "--dt"]),
    # seeds
    (SIX, ["--seed", "-1"], ["--seed", ">= 0"]),
    (SIX, ["--seed", "1.5"], ["--seed", "invalid int"]),
    # argparse
    (S, ["--n", "8.5"], ["--n", "invalid int"]),
    (ONE, ["--we", "abc"], ["--we", "invalid float"]),
    # laws
    (S, ["--law", "stokes"], ["law = 'stokes'", "rate"]),
    (SIX, ["--law", "transport"], ["law = 'transport'", "rate"]),
    (S, ["--law", "../tests/laws/transport_only"], ["../tests/laws/transport_only",
                                                    "oldroyd_b"]),
    (S, ["--law", "forms/oldroyd_b"], ["forms/oldroyd_b", ".py"]),
    (S, ["--law", "{law:missing}"], ["missing.py", "not found"]),
    (S, ["--law", "{law:syntax}"], ["syntax.py", "SyntaxError"]),
    (S, ["--law", "{law:raises}"], ["raises.py", "RuntimeError", "this law is broken"]),
    (S, ["--law", "{law:norate}"], ["norate.py", "rate"]),
    (ONE, ["--law", "{law:nocheck}"], ["nocheck.py", "check"]),
    (S, ["--law", "{law:notcallable}"], ["notcallable.py", "rate"]),
    (S, ["--law", "{law:notaform}"], ["notaform.py", "form linear in"]),
    (S, ["--law", "{law:badshape}"], ["badshape.py", "Shapes do not match"]),
    (TWO, ["--law", "{law:noarg}"], ["noarg.py", "form linear in"]),
    (S, ["--law", "{law:badcheck}"], ["badcheck.py", "check", "ZeroDivisionError"]),
    # output folders
    (S, ["--output", ""], ["--output", "give a folder"]),
    (S, ["--output", "{tmp}/file"], ["--output", "existing file"]),
    (ONE, ["--output", "{tmp}/file/run"], ["--output", "under the file"]),
    (S, ["--output", "/proc/fdsusp-run"], ["--output", "/proc"]),
    (S, ["--output", "{tmp}/loop1"], ["--output", "loop1 is a symbolic link to nothing or a loop"]),
    (ONE, ["--output", "{tmp}/loop1/run"], ["--output", "loop of links (-> 'loop2')"]),
    (S, ["--output", "{tmp}/dangling"], ["--output", "dangling is a symbolic link to nothing"]),
    (TWO, ["--output", "{tmp}/dangling/run"], ["--output", "-> '/nonexistent/fdsusp'"]),
    (S, ["--output", "{tmp}/" + "x" * 256], ["--output", "has 256 bytes", "255"]),
    (SIX, ["--output", "{tmp}/a/" + "\u00e9" * 128 + "/b"], ["--output", "has 256 bytes"]),
    (S, ["--output", "{tmp}/" + "/".join(["y" * 200] * 21)], ["--output", "more than the 4095"]),
    (TWO, ["--output", "/sys/fdsusp-run"], ["--output", "/sys"]),
    # --config files
    (S, ["--config", "{tmp}/none.json"], ["--config", "none.json", "no such file"]),
    (S, ["--config", "{tmp}"], ["--config", "is a folder"]),
    (S, ["--config", "{cfg:notjson}"], ["--config", "notjson.json", "not JSON"]),
    (S, ["--config", "{cfg:list}"], ["list.json", '"parameters"']),
    (ONE, ["--config", "{cfg:noparams}"], ["noparams.json", '"parameters"']),
    (S, ["--config", "{cfg:paramslist}"], ["paramslist.json", '"parameters"']),
    (S, ["--config", "{cfg:unknown}"], ["unknown.json", "'frobnicate'"]),
    (ONE, ["--config", "{cfg:newtonian_str}"], ["newtonian_str.json", "newtonian = 'no'",
                                                 "true or false"]),
    (S, ["--config", "{cfg:n_float}"], ["n_float.json", "n = 8.5", "an integer"]),
    (S, ["--config", "{cfg:n_null}"], ["n_null.json", "n = None", "an integer"]),
    (S, ["--config", "{cfg:we_str}"], ["we_str.json", "we = '0.5'", "a number"]),
    (S, ["--config", "{cfg:bool_int}"], ["bool_int.json", "allow_large_dt = 1"]),
    (ONE, ["--config", "{cfg:points_str}"], ["points_str.json", "points = 'many'"]),
    (TWO, ["--config", "{cfg:points_floats}"], ["points_floats.json", "points = [8.5]"]),
    (ONE, ["--config", "{cfg:disks_str}"], ["disks_str.json", "disks = 'none'"]),
    (ONE, ["--config", "{cfg:disks_short}"], ["disks", "[x, y, radius]"]),
    (SIX, ["--config", "{cfg:disks_text}"], ["disks_text.json", "disks"]),
    (S, ["--config", "{cfg:reverse_str}"], ["reverse_str.json", "reverse_at = 'half'"]),
    (ONE, ["--config", "{cfg:snapshots_number}"], ["snapshots_number.json", "snapshots = 1"]),
    (S, ["--config", "{cfg:output_number}"], ["output_number.json", "output = 5"]),
    (S, ["--config", "{cfg:solver_number}"], ["solver_number.json", "solver = 1"]),
    (S, ["--config", "{cfg:demo_number}"], ["demo_number.json", "demo = 5"]),
    (S, ["--config", "{cfg:we_inf}"], ["we = inf", "finite"]),
    # no code from data: a law outside forms/ in a record, not named by --law
    (S, ["--config", "{cfg:law_outside}"], ["--config", "transport_only.py", "--law"]),
    # options that a choice makes meaningless (issue 20)
    (ONE, ["--newtonian", "--law", "giesekus"], ["--law with --newtonian", "no polymer"]),
    (TWO, ["--newtonian", "--law-param", "alpha=0.1"], ["--law-param with --newtonian"]),
    (SIX, ["--newtonian", "--formulation", "log"], ["--formulation with --newtonian"]),
    (S, ["--allow-changed-forms"], ["--allow-changed-forms goes with --resume"]),
    (ONE, ["--movie", "abc"], ["--movie", "invalid float value: 'abc'"]),
    # tables: every line checked, the limits at the largest rate (issue 20)
    (S, [*T, "{tab:three_cells}"], ["three_cells.csv", "line 2 has 3 cells", "'0,1,5'"]),
    (S, [*T, "{tab:one_cell}"], ["one_cell.csv", "line 3 has 1 cells"]),
    (S, [*T, "{tab:words}"], ["words.csv", "line 2", "not two numbers"]),
    (S, [*T, "{tab:inf}"], ["inf.csv", "line 2", "finite"]),
    (S, [*T, "{tab:nohead}"], ["nohead.csv", "header time,shear_rate"]),
    (S, [*T, "{tab:empty}"], ["empty.csv", "no rows"]),
    (S, [*T, "{tab:latin1}"], ["latin1.csv", "cannot be read"]),
    (S, [*T, "{tab:unordered}"], ["times", "must start at 0 and increase"]),
    # the paper's scheme (auto substeps take this rate)
    (S, [*T, "{tab:fast}", "--substeps", "1"], ["Courant number 0.8 > 0.125",
                                                "largest rate 10 of the table"]),
    (ONE, [*T, "{tab:fast}", "--substeps", "1"], ["Courant number 0.8 > 0.125",
                                                  "largest rate 10 of the table"]),
    (S, [*T, "{tab:huge}"], ["table: rates up to 1e+308", "strain beyond"]),
    (S, [*T, "{tab:huge}", "--allow-large-dt"], ["table: rates up to 1e+308", "strain beyond"]),
    (S, ["--table", "{tab:fast}"], ["--table goes with --shear table", "here is steady"]),
    (S, [*T, "{tab:zero}"], ["table: every rate", "is 0", "nothing would move"]),
    (S, ["--eta-s", "0"], ["eta_s = 0 with a polymer (--eta-s)", "give eta_s > 0"]),
    (ONE, ["--eta-s", "0", "--allow-large-dt"], ["eta_s = 0 with a polymer"]),
    # runs out of reach, disks the mesh cannot see (issue 20)
    (S, ["--dt", "1e-10"], ["makes 2e+09 steps", "more than 1e+08", "days", "give dt >="]),
    (S, ["--n", "100000", "--dt", "1e-7", "--strain", "1e-7"], ["n = 100000 (--n)",
                                                                "GB of memory", "give n <="]),
    (ONE, ["--radius", "0.01"], ["disk 0: radius = 0.01", "under 0.25 of a cell",
                                 "n >= 25"]),
    # the record of another demo
    (TWO, ["--config", "{cfg:single}"], ["single.json", "single_particle.py",
                                         "two_particles.py"]),
    (SIX, ["--config", "{cfg:startup}"], ["startup.json", "startup_shear.py",
                                          "six_particles.py"]),
]


@pytest.fixture
def files(tmp_path, monkeypatch):
    """A folder with the laws and records above, and a function that fills the placeholders
    of an argument list; no bytecode is written beside the laws."""
    monkeypatch.setattr(sys, "dont_write_bytecode", True)
    (tmp_path / "file").write_text("a file, not a folder\n")
    (tmp_path / "loop1").symlink_to("loop2")
    (tmp_path / "loop2").symlink_to("loop1")
    (tmp_path / "dangling").symlink_to("/nonexistent/fdsusp")
    for name, text in LAWS.items():
        (tmp_path / f"{name}.py").write_text(text)
    for name, record in CONFIGS.items():
        text = record if isinstance(record, str) else json.dumps(record)
        (tmp_path / f"{name}.json").write_text(text)
    for name, data in TABLES.items():
        (tmp_path / f"{name}.csv").write_bytes(data)
    for name, arrays in (("shots", {"values": np.ones((2, 2)), "L": 1.0, "H": 1.0,
                                    "centers": np.zeros((0, 2)), "radii": np.zeros(0),
                                    "shift": 0.0}), ("nokeys", {"values": np.ones((2, 2))})):
        (tmp_path / name).mkdir()
        np.savez(tmp_path / name / "shot_000001.npz", **arrays)
    (tmp_path / "damaged").mkdir()
    (tmp_path / "damaged" / "shot_000001.npz").write_bytes(b"PK\x03\x04 not a zip")
    for name, text in SERIES.items():                  # run folders of time series
        (tmp_path / name).mkdir()
        (tmp_path / name / "timeseries.csv").write_text(text)
    Parameters.of(n=8, dt=0.1, strain=0.2, demo="startup_shear.py").save(
        tmp_path / "run" / "parameters.json")
    (tmp_path / "dir").mkdir()

    def fill(args):
        out = []
        for a in args:
            for kind, ext in (("law", ".py"), ("cfg", ".json"), ("tab", ".csv")):
                if a.startswith("{" + kind + ":"):
                    a = str(tmp_path / (a[len(kind) + 2:-1] + ext))
            out.append(a.replace("{tmp}", str(tmp_path)))
        return out
    return tmp_path, fill


def listing(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def run_demo(name, argv, capsys):
    """(exit code, stderr) of the demo's main(argv) in this process."""
    capsys.readouterr()
    try:
        code = demo(name).main(argv)
    except SystemExit as stop:
        code = stop.code
    return code, capsys.readouterr().err


def test_one_rank():
    assert MPI.COMM_WORLD.size == 1


def test_read_only_output_refused(tmp_path, capsys, monkeypatch):
    """An output whose nearest existing folder cannot be written (a read-only place): asked
    with os.access (root may write anywhere, so the answer is made up here)."""
    real = os.access
    locked = tmp_path / "locked"
    locked.mkdir()
    monkeypatch.setattr(preflight.os, "access",
                        lambda p, mode: False if str(p) == str(locked) else real(p, mode))
    code, err = run_demo(S, [*BASE, "--output", str(locked / "a" / "b")], capsys)
    assert code == 2 and "--output" in err and "cannot write in" in err, err
    assert listing(tmp_path) == ["locked"]


def test_accepted_records(files, capsys):
    """What a record may hold: a law outside forms/ when --law names it too, a record without
    "demo" (older), integers for numbers; the demo is recorded in the parameters."""
    folder, fill = files
    (folder / "old.json").write_text(json.dumps({"parameters": {"n": 8, "we": 1, "dt": 0.02}}))
    P, _ = demo(ONE).arguments(["--config", str(folder / "old.json")])
    assert (P.numerics.n, P.fluid.we, P.demo) == (8, 1.0, "single_particle.py")
    assert isinstance(P.fluid.we, float)
    P, _ = demo(S).arguments(fill(["--config", "{cfg:law_outside}", "--law", TRANSPORT_ONLY]))
    assert P.fluid.law == TRANSPORT_ONLY
    P, _ = demo(S).arguments(fill(["--config", "{cfg:law_outside}", "--law", "oldroyd_b"]))
    assert P.fluid.law == "oldroyd_b"
    P = Parameters.of(n=8, dt=0.02, strain=0.2, law=str(folder / "good.py"), output=str(folder))
    P.check()
    P, _ = demo(TWO).arguments([*BASE, "--output", str(folder / "run")])
    P.check()
    P.save(folder / "parameters.json")
    assert json.loads((folder / "parameters.json").read_text())["parameters"]["demo"] == \
        "two_particles.py"
    assert Parameters.from_file(folder / "parameters.json", demo="two_particles.py") == P
    with pytest.raises(ValueError, match="not of single_particle.py"):
        Parameters.from_file(folder / "parameters.json", demo="single_particle.py")
    assert os.devnull == "/dev/null"
    Parameters.of(output=os.devnull).check()           # steps only, writes nothing


def test_check_types_from_annotations():
    """One check of every field's type, from the dataclass annotations."""
    check_types({"n": np.int64(3), "we": 1, "points": [8, np.int64(9)],
                                   "disks": [[0.5, np.float64(0.5), 0.1]],
                                   "shear_options": {}})
    for bad in ({"n": True}, {"we": False}, {"newtonian": 0}, {"points": [8, None]},
                {"disks": [0.5, 0.5, 0.1]}, {"law": None}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            check_types(bad)


def test_pictures_ignore_the_working_folder(tmp_path, monkeypatch):
    """The picture helper's fresh interpreter (used beside DOLFINx) does not import a
    pyvista.py lying in the working folder."""
    import dolfinx.cpp  # noqa: F401  (so that snapshot draws in a fresh interpreter)

    from fdsusp.post.pictures import snapshot

    marker = tmp_path / "imported"
    (tmp_path / "pyvista.py").write_text(f"open({str(marker)!r}, 'w').write('x')\n"
                                         "raise SystemExit('the wrong pyvista')\n")
    monkeypatch.chdir(tmp_path)
    png = snapshot(np.ones((4, 4)), 1.0, 1.0, [[0.5, 0.5]], [0.2], 0.0, "picture.png",
                   size=(64, 64))
    assert (tmp_path / "picture.png").read_bytes()[:4] == b"\x89PNG" and png.name == \
        "picture.png"
    assert not marker.exists()


def test_help_names_true_defaults(capsys):
    """--help names the folder a demo writes by default, and no default that is not one."""
    with pytest.raises(SystemExit):
        demo(SIX).arguments(["--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "(default results/six_particles_<radii>)" in out
    assert "results/startup_shear" not in out and "default None" not in out
    P, _ = demo(SIX).arguments(["--radii", "unequal"])
    assert P.output.folder == "results/six_particles_unequal"
    many = demo("many_particles")
    with pytest.raises(SystemExit):
        many.arguments(["--help"])
    out = " ".join(capsys.readouterr().out.split())
    D = many.DEFAULTS.flat()                            # the demo's own, not the paper's
    assert D["repulsion"] > 0 and "as in the paper" not in out
    assert f"between disks (default {D['repulsion']:g})" in out
    assert f"acts (default {D['repulsion_range']:g})" in out
    assert f"(default: {D['checkpoint_every']}, and at the first step" in out


def test_movie_alone_and_unused_parameters(tmp_path):
    """--movie alone (Debian 12's argparse passes its const through the type) gives about 100
    frames; a Newtonian run records the polymer's parameters as unused."""
    P, _ = demo(ONE).arguments(["--movie", "--strain", "2", "--dt", "0.01"])
    assert P.output.movie == pytest.approx(0.02)        # 200 steps / 100 frames
    P, _ = demo(ONE).arguments(["--newtonian"])
    P.save(tmp_path / "parameters.json")
    rec = json.loads((tmp_path / "parameters.json").read_text())
    assert rec["unused"] == ["we", "law", "law_params", "formulation", "substeps", "eta_x"]


def test_table_read_strictly(tmp_path):
    """A table with a UTF-8 byte-order mark and blank lines is read as written; its largest
    rate, not the nominal one, sets the Courant number (10 * H/2 * dt / h by hand)."""
    from fdsusp.model.shear import read_table

    path = tmp_path / "t.csv"
    path.write_bytes(b"\xef\xbb\xbftime,shear_rate\r\n0,1\r\n\r\n0.1, -10\r\n\n")
    options = read_table(path)
    assert options == {"times": [0.0, 0.1], "rates": [1.0, -10.0]}
    P = Parameters.of(n=8, dt=0.002, strain=0.2, shear="table", shear_options=options)
    P.check()
    assert P.courant == pytest.approx(10 * 0.5 * 0.002 * 8)
    assert P.replace(strain=0.1).courant == pytest.approx(0.5 * 0.002 * 8)   # before it
    fast = P.replace(dt=0.02, allow_large_dt=True)
    assert fast.over_limits() == ["Courant number 0.8 > 0.125"]   # what a blow-up blames


@pytest.mark.parametrize("value", ["abc", "-1", "0", "nan", "inf", ""])
def test_environment_checked(value, files, capsys, monkeypatch):
    """FDSUSP_SCHUR_GB is refused by name, as an option is, before anything is written."""
    folder, _ = files
    monkeypatch.setenv("FDSUSP_SCHUR_GB", value)
    code, err = run_demo(ONE, [*BASE, "--output", str(folder / "never")], capsys)
    assert code == 2 and f"FDSUSP_SCHUR_GB = {value!r} (environment variable)" in err, err
    assert "Traceback" not in err and not (folder / "never").exists()


def test_disks_warned_with_the_numbers():
    """Disks the mesh or the points resolve poorly, or that nearly touch their own image, are
    warned of with the numbers (worked out here by hand)."""
    from fdsusp.parameters import Particles

    assert Particles(disks=[[0.5, 0.5, 0.2]]).warnings(1, 1, 25) == []
    small, = Particles(disks=[[0.5, 0.5, 0.1]]).warnings(1, 1, 8)          # 0.1 / 0.125
    assert "radius = 0.1 is only 0.8 cells" in small and "n >= 20" in small
    near = Particles(disks=[[0.5, 0.5, 0.45]]).warnings(1, 1, 8)[-1]      # 1 - 0.9 = 0.1
    assert "leaves 0.1 (0.8 cells)" in near
    sparse, = Particles(disks=[[0.5, 0.5, 0.2]], points=8).warnings(1, 1, 25)
    assert "8 collocation points, 3.9 cells apart" in sparse and "default is 32" in sparse


# python -m fdsusp.post.pictures and python -m fdsusp.app.sweep: (entry, argv, words) of bad input
ENTRIES = [
    ("pictures", [], ["required: folder, out"]),
    ("pictures", ["{tmp}/none", "{tmp}/x.mp4"], ["none: no such folder"]),
    ("pictures", ["{tmp}/shots", "{tmp}/x.avi"], ["x.avi", ".png, .mp4, .gif"]),
    ("pictures", ["{tmp}/shots", "/nonexistent/x.mp4"], ["x.mp4: cannot be written"]),
    ("pictures", ["{tmp}/shots", "{tmp}"], ["give a name ending in"]),
    ("pictures", ["{tmp}", "{tmp}/x.mp4"], ["no pictures (shot_*.npz)"]),
    ("pictures", ["{tmp}/damaged", "{tmp}/x.gif"], ["shot_000001.npz: cannot be read"]),
    ("pictures", ["{tmp}/nokeys", "{tmp}/x.png"], ["not a picture of a run: no L, H"]),
    ("pictures", ["{tmp}/shots", "{tmp}/x.mp4", "--fps", "0"], ["--fps 0", "1 to 120"]),
    ("pictures", ["{tmp}/shots", "{tmp}/x.mp4", "--size", "8", "8"], ["--size 8 8"]),
    ("pictures", ["{tmp}/shots", "{tmp}/x.mp4", "--fps", "x"], ["--fps", "invalid int"]),
    ("average", [], ["required: folder"]),
    ("average", ["{tmp}/none"], ["none: no timeseries.csv there"]),
    ("average", ["{tmp}/run", "--from-strain", "-1"], ["--from-strain -1", "finite strain >= 0"]),
    ("average", ["{tmp}/run", "--from-strain", "nan"], ["--from-strain nan", "finite strain"]),
    ("average", ["{tmp}/run", "--from-strain", "5"], ["no rows after it", "ends at strain 0.2"]),
    ("average", ["{tmp}/run", "--period", "0"], ["--period 0", "a finite number > 0 or 'auto'"]),
    ("average", ["{tmp}/run", "--period", "abc"], ["--period abc"]),
    ("average", ["{tmp}/run", "--columns", "nope"], ["--columns nope", "not in"]),
    ("average", ["{tmp}/run", "--batches", "3"], ["unrecognized arguments: --batches"]),
    ("sweep", [], ["required: SWEEP_JSON"]),
    ("sweep", ["{tmp}/none.json"], ["none.json: cannot be read"]),
    ("sweep", ["{cfg:list}"], ["list.json: not the sweep.json of a sweep"]),
    ("sweep", ["{cfg:single}"], ["single.json: not the sweep.json of a sweep"]),
]


#: The modules of the commands: ``python -m fdsusp.<module>`` (the old spelling
#: ``python -m fdsusp.<entry>`` still runs them).
MODULES = {"average": "post.average", "pictures": "post.pictures", "sweep": "app.sweep"}


@pytest.mark.serial
@pytest.mark.parametrize("entry", ["pictures", "sweep", "average"])
def test_old_spellings_run_the_commands(entry, tmp_path):
    """``python -m fdsusp.average`` (and pictures, sweep) runs the command as before: its
    refusal of a missing file, exit 2."""
    r = subprocess.run([sys.executable, "-m", f"fdsusp.{entry}", str(tmp_path / "none")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert f"python -m fdsusp.{MODULES[entry]}" in r.stderr and "Traceback" not in r.stderr


# The other demos and the benchmarks: (kind, name, argv, words); each refuses before it runs
# (the demos with --output in the test's folder, given first: Python 3.13 takes an option after
# "--axes 0.2" as its missing value; the benchmarks from the test's folder)
OTHERS = [
    ("demo", "steady_rheology", ["--radii", "-0.1"], ["--radii -0.1", "in (0, 0.5)"]),
    ("demo", "steady_rheology", ["--radii", "0.6"], ["--radii 0.6", "in (0, 0.5)"]),
    ("demo", "steady_rheology", ["--we", "0"], ["--we 0", "must be > 0"]),
    ("demo", "steady_rheology", ["--tol", "0"], ["--tol 0", "> 0"]),
    ("demo", "steady_rheology", ["--max-strain", "-1"], ["--max-strain -1", "2 periods"]),
    ("demo", "steady_rheology", ["--jobs", "0"], ["--jobs 0", ">= 1"]),
    ("demo", "steady_rheology", ["--n", "1"], ["n = 1", ">= 2"]),
    ("demo", "steady_rheology", ["--dt", "nan"], ["--dt nan", "finite number > 0"]),
    ("demo", "steady_rheology", ["--ranks-per-case", "0"], ["--ranks-per-case 0"]),
    ("demo", "many_particles", ["--disks", "0"], ["--disks", ">= 1"]),
    ("demo", "many_particles", ["--sample", "0.025", "--dt", "0.01"],
     ["--sample", "whole number of steps of dt 0.01", "!period"]),
    ("demo", "many_particles", ["--phi", "0.95"], ["phi = 0.95", "(0, pi/4)"]),
    ("demo", "many_particles", ["--phi", "0"], ["phi = 0.0", "(0, pi/4)"]),
    ("demo", "many_particles", ["--phi", "0.6"], ["phi = 0.6", "random sequential addition"]),
    ("demo", "many_particles", ["--seeds", "1", "1"], ["--seed/--seeds", "each once"]),
    ("demo", "many_particles", ["--seed", "-1"], ["--seed/--seeds", ">= 0"]),
    ("demo", "many_particles", ["--seed", "1", "2"], ["unrecognized arguments: 2"]),
    ("demo", "many_particles", ["--strain", "-1"], ["--strain", "> 0"]),
    ("demo", "many_particles", ["--from-strain", "60"], ["--from-strain", "[0, --strain 50)"]),
    ("demo", "many_particles", ["--sample", "0.3"], ["--sample", "at most half --strain 50",
                                                      "and divide it"]),
    ("demo", "many_particles", ["--batches", "1"], ["--batches", ">= 2"]),
    ("demo", "many_particles", ["--polydisperse", "1"], ["--polydisperse", "[0, 1)"]),
    ("demo", "many_particles", ["--min-gap", "-0.1"], ["--min-gap", ">= 0"]),
    ("demo", "ellipse", ["--axes", "0.1", "0.2"], ["axes = [0.1, 0.2]", "0 < b <= a < 0.5"]),
    ("demo", "ellipse", ["--axes", "0.6", "0.1"], ["axes = [0.6, 0.1]", "0 < b <= a < 0.5"]),
    ("demo", "ellipse", ["--axes", "0", "0"], ["0 < b <= a < 0.5"]),
    ("demo", "ellipse", ["--axes", "0.2"], ["--axes", "expected 2 arguments"]),
    ("demo", "ellipse", ["--angle", "nan"], ["must be finite"]),
    ("demo", "ellipse", ["--we", "-1"], ["we = -1.0", "must be > 0"]),
    ("demo", "ellipse_orbits", ["--ratios", "0.5"], ["--ratios", ">= 1"]),
    ("demo", "ellipse_orbits", ["--periods", "0"], ["--periods", "> 1"]),
    ("demo", "ellipse_orbits", ["--near", "0"], ["--near", "(0, pi/2)"]),
    ("demo", "ellipse_orbits", ["--major", "0.6"], ["--major", "(0, 1/2)"]),
    ("demo", "ellipse_orbits", ["--we-list", "-1"], ["--we-list", ">= 0"]),
    ("bench", "small_we", ["--flux", "sideways"], ["--flux", "not 'sideways'"]),
    ("bench", "small_we", ["--flux"], ["--flux needs a value"]),
    ("bench", "small_we", ["--jobs", "2"], ["--jobs", "without the flux"]),
    ("bench", "small_we", ["--radii", "9"], ["--radii 9", "in (0, 0.5)"]),
    ("bench", "steps", ["--disks", "-1"], ["--disks", "give at least 0"]),
    ("bench", "steps", ["--steps", "0"], ["--steps", "give at least 1"]),
    ("bench", "solvers", ["--solvers", "nope"], ["--solvers", "invalid choice: 'nope'"]),
    ("bench", "schur_krylov", ["--disks", "0"], ["--disks", "at least 1"]),
    ("bench", "schur_krylov", ["--rtol", "2"], ["--rtol", "below 1.0"]),
    ("bench", "memory", ["--runs", "2"], ["--runs", "give at least 3"]),
    ("bench", "memory", ["--n", "x"], ["--n", "not a number: 'x'"]),
    ("bench", "dt_relaxation", ["--we", "inf"], ["--we", "give a finite number at least"]),
    ("bench", "dt_relaxation", ["--radius", "0.6"], ["--radius", "below 0.5"]),
    ("bench", "coupled_modes", ["--we", "-1"], ["--we", "give at least 1e-12"]),
    ("bench", "coupled_modes", ["--homogeneous", "1"], ["--homogeneous", "below 1.0"]),
    ("bench", "coupled_modes", [], ["--at is needed"]),
    ("bench", "coupled_modes", ["--at", "0.123"], ["112.3 steps", "whole number of steps"]),
    ("bench", "coupled_modes", ["--at", "0.1", "--radius", "0.7"], ["--radius", "below 0.5"]),
    ("bench", "coupled_modes", ["--substeps", "0"], ["--substeps", "give at least 1"]),
    ("bench", "coupled_modes", ["--eta-x", "-1"], ["--eta-x", "give at least 0.0"]),
    ("bench", "substeps_order", ["--substeps", "0"], ["--substeps", "give at least 1"]),
    ("bench", "substeps_order", ["--dts", "0.03"], ["strain = 1.0", "whole number of steps"]),
    ("bench", "substep_cost", ["--case", "three"], ["--case", "invalid choice: 'three'"]),
    ("bench", "substep_cost", ["--steps", "0"], ["--steps", "give at least 1"]),
    ("bench", "substeps_speed", ["--repeat", "0"], ["--repeat", "give at least 1"]),
    ("bench", "substeps_speed", ["--old-commit", "no-such-commit"], ["not a commit of"]),
    ("bench", "substeps_compare", ["--path", "1", "nowhere"], ["nowhere: no timeseries.csv"]),
    ("bench", "substeps_compare", ["--window", "2", "1", "x"], ["FROM must be below TO"]),
    ("bench", "formulations", ["--n", "1"], ["--n", "give at least 2"]),
    ("bench", "formulations", ["--repeat", "0"], ["--repeat", "give at least 1"]),
    ("bench", "sliding_inflow", ["nope"], ["invalid choice: 'nope'"]),
    ("bench", "sliding_inflow", ["march", "--dt", "nan"], ["--dt", "finite number"]),
    ("bench", "sliding_inflow", ["spectrum", "--radius", "0.7"], ["--radius", "below 0.5"]),
    ("bench", "same_results", ["--against", "no-such-commit"], ["not a commit of"]),
    ("bench", "dg_stability", ["--n", "1"], ["--n", "give at least 2"]),
]


def test_api_step_after_close_is_an_exception(comm):
    """Simulation.advance, rows, next_step and solve after close(): a RuntimeError (was a
    segmentation fault in PETSc); the state stays readable."""
    from fdsusp.run.simulation import Simulation

    sim = Simulation(Parameters.of(n=4, dt=0.02, strain=0.04), comm)
    row = sim.advance(until=0.02)
    sim.close()
    for call in (lambda: sim.advance(until=0.04), lambda: next(sim.rows()), sim.next_step,
                 sim.solve):
        with pytest.raises(RuntimeError, match="close"):
            call()
    assert sim.step == 1 and row["strain"] == pytest.approx(0.02)


def test_overwrite_removes_the_pictures_of_another_demo(tmp_path, capsys):
    """--overwrite of a folder that another demo's run left (with its own pictures): the run
    that replaces it leaves none of the old pictures."""
    out = tmp_path / "run"
    argv = ["--n", "4", "--dt", "0.025", "--strain", "0.05", "--no-progress", "--output",
            str(out)]
    assert run_demo("two_particles", [*argv, "--distance", "0.05"], capsys)[0] == 0
    assert (out / "orbit.png").exists()
    assert run_demo("single_particle", [*argv, "--overwrite"], capsys)[0] == 0
    assert not (out / "orbit.png").exists() and (out / "omega.png").exists()


def test_runner_into_a_folder_holding_a_run_is_refused(tmp_path):
    """The Python API: Runner.run into a folder that holds a run (not resume) is a
    ValueError naming it, the run's files unchanged."""
    from fdsusp.run.runner import Runner
    from fdsusp.run.simulation import Simulation

    P = Parameters.of(n=4, dt=0.025, strain=0.05, output=str(tmp_path / "run"))
    Runner(Simulation(P)).run(progress=False)
    before = (tmp_path / "run" / "timeseries.csv").read_bytes()
    with pytest.raises(ValueError, match="the folder holds a run"):
        Runner(Simulation(P)).run(progress=False)
    assert (tmp_path / "run" / "timeseries.csv").read_bytes() == before


def test_sweep_worker_stopped_outside_a_case_is_not_failed(tmp_path, monkeypatch, capsys):
    """A worker that the forwarded stop ends before it installed its handler (exit -15): said
    to be stopped, not "failed", and the sweep's code is 5."""
    import signal

    from fdsusp.app import sweep

    class Ended:
        returncode = -signal.SIGTERM

        def __init__(self, *args, **kw):
            pass

        def poll(self):
            return self.returncode

    monkeypatch.setattr(sweep.subprocess, "Popen", Ended)
    (tmp_path / "logs").mkdir()
    (tmp_path / "logs" / "worker0.log").write_text("")
    assert sweep._spawn(tmp_path, 1, ["SIGTERM"]) == 5
    err = capsys.readouterr().err
    assert "worker 0 stopped by SIGTERM while it held no case" in err and "failed" not in err


def _ellipse(a, b, angle=0.0):
    return {"shape": "ellipse", "center": [0.5, 0.5], "axes": [a, b], "angle": angle}


@pytest.mark.parametrize("body, words", [
    (_ellipse(0.2, 0.05), "bodies[0] (ellipse): its smallest half-width 0.05 is only 0.8 cells"),
    (_ellipse(0.49, 0.2), "its reach 0.49 leaves 0.02 (0.32 cells) between the body and its "
                          "periodic image"),
])
def test_bodies_get_the_warnings_disks_get(body, words):
    P = Parameters.of(n=16, bodies=[body])
    P.check()
    assert any(words in w for w in P.particles.warnings(1.0, 1.0, 16))


# ---------------------------------------------------------------------------------------
# The table: (entry point, input, exit code or exception, words). The entry points:
# "demo:NAME" (demos/NAME.py's main, given --output in the test's folder first unless the
# input resumes), "module:NAME" (python -m fdsusp.<MODULES[NAME]>), "bench:NAME"
# (benchmarks/NAME.py), "script:NAME" (docs/scripts/NAME.py), "tutorial" (demos/tutorial.py,
# a script) and "api" (the input is a function of the test's folder). A word starting with
# "!" must not be in the message (another demo's option, a wrong cause).
BENCHMARKS = sorted(f[:-3] for f in os.listdir(os.path.join(ROOT, "benchmarks"))
                    if f.endswith(".py") and f != "options.py")
DOCS_SCRIPTS = sorted(f[:-3] for f in os.listdir(os.path.join(ROOT, "docs", "scripts"))
                      if f.endswith(".py"))
DEMOS = sorted(f[:-3] for f in os.listdir(os.path.join(ROOT, "demos"))
               if f.endswith(".py") and f != "tutorial.py")
# a short ensemble of one disk, a short orbit study and a small sweep: run only if wrongly
# accepted
MANY = ["--disks", "1", "--n", "8", "--dt", "0.02", "--strain", "0.4", "--from-strain", "0.2",
        "--sample", "0.2", "--no-progress"]
ORBITS = ["--n", "25", "--ratios", "2", "--we-list", "0", "--periods", "1.01", "--no-progress"]
STEADY = ["--radii", "0.2", "--we", "0.5", "--n", "8", "--no-progress"]
_SIM: list = []


def _sim():
    """A small simulation shared by the API's rows (stepped in memory, writing nothing)."""
    from fdsusp.run.simulation import Simulation

    if not _SIM:
        _SIM.append(Simulation(Parameters.of(n=4, dt=0.02, strain=0.04)))
    return _SIM[0]


def _runner(folder, **flat):
    from fdsusp.run.runner import Runner
    from fdsusp.run.simulation import Simulation

    Runner(Simulation(Parameters.of(n=4, dt=0.02, strain=0.04, **flat))).run(progress=False)


def _api(make):
    def call(folder):
        from fdsusp.run.runner import Runner
        from fdsusp.run.simulation import Simulation

        make(folder, Simulation, Runner)
    return call


# The demos' own refusals, once each a process of its own (tests/test_startup_demo.py,
# test_particle_demo.py, test_steady.py): (input, words)
PLAIN = ["--substeps", "1", "--eta-x", "0"]
STARTUP = [
    (["--we", "-0.5"], ["we = -0.5", "lam", "> 0"]),
    (["--we", "0"], ["we", "> 0"]),
    (["--eta-s", "-1"], ["eta_s", ">= 0"]),
    (["--eta-p", "-0.1"], ["eta_p", ">= 0"]),
    (["--n", "1"], ["n = 1", ">= 2"]),
    # the paper's scheme (one stress step a flow solve; auto substeps would take these)
    (["--dt", "0.5", "--substeps", "1"], ["Courant", "dt <="]),
    (["--we", "0.05", "--n", "2", "--dt", "0.1", "--substeps", "1"], ["lam", "dt"]),
    (["--law", "no_such_law"], ["no_such_law", "oldroyd_b"]),
    (["--frobnicate", "1"], ["unrecognized", "--frobnicate"]),
]
PARTICLE = [
    (["--radius", "0"], ["radius = 0", "(0, 0.5)"]),
    (["--radius", "-0.1"], ["radius = -0.1", "(0, 0.5)"]),
    (["--radius", "0.5"], ["radius = 0.5", "(0, 0.5)"]),
    (["--points", "6"], ["points", ">= 8"]),
    (["--center", "1.2", "0.5"], ["centre", "[0, 1)"]),
    (["--we", "0"], ["we", "> 0"]),
    (["--shear", "reversal", "--reverse-at", "5"], ["reverse_at = 5", "(0, 2)"]),
    (["--shear", "oscillatory", "--frequency", "0"], ["frequency = 0", "> 0"]),
    (["--shear", "sideways"], ["--shear", "invalid choice"]),
    (["--repulsion", "-1", "--repulsion-range", "0.1"], ["repulsion = -1", ">= 0"]),
    (["--repulsion", "1"], ["repulsion_range", "both"]),
    (["--snapshots", "3"], ["snapshots", "[0, 2]"]),
    # the paper's scheme (one stress step a flow solve, no both-sides diffusion)
    (["--we", "0.05", "--dt", "0.01", *PLAIN], ["dt = 0.01", "(1 + eta_p/eta_s) = 0.00625",
                                                "disks"]),
    (["--we", "0.05", "--dt", "0.005", "--eta-s", "0.2", "--eta-p", "0.8", *PLAIN],
     ["dt = 0.005", "= 0.0025"]),
    # the demo's scheme: c = dt (1 + eta_p/eta_s) / lam <= 1.5 with both-sides diffusion
    (["--we", "0.05", "--dt", "0.05"], ["dt = 0.05", "1.5 lam / (1 + eta_p/eta_s) = 0.0375"]),
    (["--movie", "-1"], ["movie = -1", "[0.02, 2]"]),            # [dt, strain]
    (["--movie", "3"], ["movie = 3", "[0.02, 2]"]),
]
SWEEP = [
    (["--radii", "0.5"], ["--radii 0.5", "(0, 0.5)"]),
    (["--radii", "0", "0.2"], ["--radii 0", "(0, 0.5)"]),
    (["--radii", "-0.1"], ["--radii -0.1"]),
    (["--radii"], ["--radii", "expected at least one argument"]),
    (["--radii", "0.2", "0.2"], ["--radii 0.2 0.2", "twice"]),
    (["--we", "0"], ["--we 0", "> 0"]),
    (["--we", "1", "-2"], ["--we -2", "> 0"]),
    (["--jobs", "0"], ["--jobs 0", ">= 1"]),
    (["--ranks-per-case", "0"], ["--ranks-per-case 0", "divide"]),
    (["--ranks-per-case", "3"], ["--ranks-per-case 3", "divide"]),
    (["--tol", "0"], ["--tol 0", "> 0"]),
    (["--max-strain", "1"], ["--max-strain 1", "2 periods"]),
    (["--dt", "0.03"], ["--dt 0.03", "whole number of steps"]),
    (["--n", "1"], ["n = 1", ">= 2"]),
    (["--we", "0.01", "--dt", "0.01", "--substeps", "1"],
     ["dt = 0.01", "dt > 0.005, the limit of law 'oldroyd_b'"]),
    (["--substeps", "0"], ["substeps = 0", "--substeps"]),
    (["--points", "6"], ["points", ">= 8"]),
]


MORE = [
    # options that another would make meaningless, or that would be ignored (kind 2)
    ("demo:single_particle", ["--paper", "--n", "8", "--dt", "0.01"], 2,
     ["--n, --dt with --paper"]),
    ("demo:many_particles", ["--seed", "2", "--seeds", "1", "3"], 2,
     ["--seed", "not allowed with argument"]),
    ("demo:ellipse_orbits", ["--we", "1", "--newtonian"], 2, ["--we, --newtonian: each case"]),
    ("demo:ellipse_orbits", ["--strain", "3"], 2, ["--strain: each case sets"]),
    ("demo:ellipse", ["--movie", "0"], 2, ["--movie", "the strain between frames must be > 0"]),
    ("demo:steady_rheology", [*STEADY, "--petsc-option", "pc_type=lu"], 2,
     ["pc_type (--petsc-option): the saddle solve"]),
    ("demo:steady_rheology", [*STEADY, "--write-every", "0"], 2,
     ["write_every = 0 must be an integer >= 1"]),
    # PETSc options that change the solver's type or are malformed (kind 4)
    ("demo:single_particle", [*BASE, "--petsc-option", "ksp_type=cg"], 2,
     ["ksp_type (--petsc-option): the saddle solve is an LU factorisation"]),
    ("demo:single_particle", [*BASE, "--petsc-option", "pc_type=jacobi"], 2,
     ["pc_type (--petsc-option): the saddle solve"]),
    ("demo:single_particle", [*BASE, "--petsc-option", "pc_factor_mat_solver_type=superlu"], 2,
     ["--petsc-option", "not change its type"]),
    ("demo:single_particle", [*BASE, "--petsc-option", "mat_mumps_icntl_14=abc"], 2,
     ["mat_mumps_icntl_14 = 'abc' (--petsc-option): MUMPS takes an integer there"]),
    ("demo:single_particle", [*BASE, "--petsc-option", "mat_mumps_cntl_1=x"], 2,
     ["--petsc-option", "MUMPS takes a number there"]),
    # bounds and folders (kind 6)
    ("demo:ellipse_orbits", ["--periods", "1e9", "--n", "4"], 2, ["more than 1e+08"]),
    ("demo:startup_shear", [*BASE, "--output", "{tmp}"], 2,
     ["--output", "holds files that are not a run's", "a folder of its own"]),
    ("demo:many_particles", [*MANY, "--output", "{tmp}"], 2,
     ["--output", "holds files that are not this study's"]),
    ("demo:many_particles", [*MANY, "--output", "{tmp}/file"], 2, ["--output", "existing file"]),
    ("demo:steady_rheology", [*STEADY, "--output", "{tmp}"], 2,
     ["--output", "holds files that are not this study's"]),
    ("demo:steady_rheology", [*STEADY, "--output", "{tmp}/file"], 2,
     ["--output", "existing file"]),
    ("demo:ellipse_orbits", [*ORBITS, "--output", "{tmp}"], 2,
     ["--output", "holds files that are not this study's"]),
    ("demo:ellipse_orbits", [*ORBITS, "--output", "{tmp}/file"], 2,
     ["--output", "existing file"]),
    ("demo:ellipse_orbits", ["--periods", "inf"], 2, ["--periods", "finite"]),
    ("demo:ellipse_orbits", ["--ratios", "inf"], 2, ["--ratios", "finite"]),
    ("demo:ellipse_orbits", ["--we-list", "inf"], 2, ["--we-list", "finite"]),
    ("demo:many_particles", ["--strain", "inf"], 2, ["--strain", "finite"]),
    ("demo:many_particles", ["--min-gap", "inf"], 2, ["--min-gap", "finite"]),
    # misleading words (kind 5): the option the user gave, and no other demo's
    ("demo:many_particles", ["--sample", "inf"], 2, ["--sample", "!--max-strain"]),
    ("demo:many_particles", ["--sample", "40"], 2, ["--sample", "at most half --strain 50",
                                                    "!--max-strain"]),
    ("demo:ellipse_orbits", ["--n", "25", "--ratios", "2", "--we-list", "1e-6"], 2,
     ["(--dt)", "allowed: dt <= 7.5e-07"]),
    ("demo:two_particles", [*BASE, "--we", "0.001"], 2, ["(--dt)", "allowed: dt <="]),
    ("demo:single_particle", [*BASE, "--strain", "0"], 2,
     ["strain = 0 (--strain)", "must be > 0", "!floating-point"]),
    ("demo:startup_shear", [*BASE, "--strain", "-1"], 2,
     ["strain = -1 (--strain)", "!floating-point"]),
    ("demo:single_particle", [*BASE, "--eta-x", "1e300"], 2,
     ["eta_x = 1e+300 (--eta-x): at most 1e+06 (eta_s + eta_p)"]),
    ("demo:single_particle", [*BASE, "--n", "99999999999999999999"], 2,
     ["n = 99999999999999999999 (--n): at most 100000"]),
    ("demo:ellipse_orbits", [*ORBITS, "--snapshots", "1000"], 2,
     ["the case a/b = 2, We = 0:", "snapshots = [1000.0]", "[0, 15.87]"]),
    # the tutorial is a script: --help is help, and its folder is checked before it runs
    ("tutorial", ["--help"], 0, ["usage:", "output"]),
    ("tutorial", ["{tmp}/file"], 2, ["{tmp}/file", "existing file", "!--output"]),
    ("tutorial", ["{tmp}"], 2, ["holds files"]),
    ("tutorial", ["a", "b"], 2, ["unrecognized arguments: b"]),
    # --help is help everywhere (kind 7)
    *[(f"demo:{name}", ["--help"], 0, ["usage:"]) for name in DEMOS],
    *[(f"module:{m}", ["--help"], 0, [f"python -m fdsusp.{MODULES[m]}"]) for m in MODULES],
    *[(f"bench:{name}", ["--help"], 0, ["usage:"]) for name in BENCHMARKS],
    *[(f"script:{name}", ["--help"], 0, ["usage:"]) for name in DOCS_SCRIPTS],
    # the docs scripts on missing, empty, foreign or too short inputs, folders for files
    ("script:many_disk_study", ["report", "--root", "{tmp}/missing"], 2,
     ["--root", "record --root {tmp}/missing"]),
    ("script:many_disk_study", ["status", "--root", "{tmp}/missing"], 2, ["--root"]),
    ("script:many_disk_study", ["run", "nocase"], 2, ["CASE", "nocase"]),
    ("script:many_disk_study", ["run", "--jobs", "0"], 2, ["--jobs"]),
    ("script:many_disk_study", ["run", "--strain", "nan"], 2, ["--strain"]),
    ("script:many_disk_study", ["run", "--strain", "10"], 2, ["--strain", "> 10"]),
    ("bench:contacts", ["--disks", "1"], 2, ["--disks"]),
    ("bench:contacts", ["--repeat", "0"], 2, ["--repeat"]),
    ("bench:contacts", ["--phi", "0.9"], 2, ["--phi"]),
    ("bench:contacts", ["--steps", "0"], 2, ["--steps"]),
    ("script:image_correction", ["{tmp}/missing"], 2, ["{tmp}/missing"]),
    ("script:image_correction", ["{tmp}/run"], 2, ["a run without the repulsion"]),
    ("script:image_correction", ["{tmp}/run", "--from", "nan"], 2, ["--from nan"]),
    ("script:image_correction", ["{tmp}/run", "--to", "nan"], 2, ["--to nan"]),
    ("script:image_correction", ["{tmp}/run", "--csv", "{tmp}/dir"], 2, ["--csv", "a folder"]),
    ("script:long_window", ["{tmp}/f.png", "{tmp}/missing", "1"], 2, ["{tmp}/missing"]),
    ("script:long_window", ["{tmp}/f.png", "{tmp}/run", "nan"], 2, ["start strain nan"]),
    ("script:long_window", ["{tmp}/f.png", "{tmp}/run", "100"], 2,
     ["start strain 100", "5 whole periods after it", "ends at strain 0.2"]),
    ("script:long_window", ["{tmp}/f.png", "{tmp}/run", "abc"], 2,
     ["start strain 'abc' is not a number"]),
    ("script:long_window", ["{tmp}/dir", "{tmp}/run", "0"], 2, ["dir: a folder"]),
    ("script:repulsion", ["{tmp}/t.csv", "{tmp}/f.png", "1", "2", "{tmp}/missing"], 2,
     ["{tmp}/missing"]),
    ("script:repulsion", ["{tmp}/t.csv", "{tmp}/f.png", "0.1", "0.2", "{tmp}/run"], 2,
     ["a run of 0 disk(s)"]),
    ("script:repulsion", ["{tmp}/t.csv", "{tmp}/f.png", "nan", "0.2", "{tmp}/run"], 2,
     ["start nan"]),
    ("script:repulsion", ["{tmp}/t.csv", "{tmp}/f.png", "0.2", "0.1", "{tmp}/run"], 2,
     ["start 0.2 must be below stop 0.1"]),
    ("script:repulsion", ["{tmp}/dir", "{tmp}/f.png", "0.1", "0.2", "{tmp}/run"], 2,
     ["dir: a folder"]),
    ("script:ellipse_onset", ["{tmp}/t.csv", "{tmp}/f.png", "{tmp}/missing"], 2,
     ["{tmp}/missing"]),
    ("script:ellipse_onset", ["{tmp}/o.csv", "{tmp}/o.png", "{tab:empty}"], 2,
     ["no case of a/b = 4"]),
    ("script:ellipse_onset", ["{tmp}/o.csv", "{tmp}/o.png", "{tab:words}"], 2,
     ["'ratio': not an orbits.csv"]),
    ("script:ellipse_onset", ["{tmp}/o.csv", "{tmp}/o.png", "{tmp}/dir"], 2,
     ["dir/parameters.json: no such file"]),
    ("script:ellipse_onset", ["{tmp}/o.csv", "{tmp}/o.png", "{tmp}/run"], 2,
     ["a run of startup_shear.py, not of ellipse_orbits.py"]),
    ("script:ellipse_onset", ["{tmp}/dir", "{tmp}/o.png", "{tmp}/run"], 2, ["dir: a folder"]),
    ("script:check_site", ["{tmp}/site"], 2, ["{tmp}/site"]),
    ("script:check_site", ["--nope"], 2, ["unrecognized arguments: --nope"]),
    # python -m fdsusp.post.average on broken or short series (kind 4)
    ("module:average", ["{tmp}/run", "--period", "-1"], 2, ["--period -1"]),
    ("module:average", ["{tmp}/run", "--period", "inf"], 2, ["--period inf", "finite"]),
    ("module:average", ["{tmp}/run", "--period", "1e-300"], 2,
     ["--period 1e-300", "more periods than the 3 rows"]),
    ("module:average", ["{tmp}/s_empty"], 2, ["s_empty/timeseries.csv",
                                              "no header with a strain column"]),
    ("module:average", ["{tmp}/s_nostrain"], 2, ["no header with a strain column"]),
    ("module:average", ["{tmp}/s_header"], 2, ["s_header/timeseries.csv", "no rows yet"]),
    ("module:average", ["{tmp}/s_ragged"], 2, ["row 3 has 1 values, the header 2"]),
    ("module:average", ["{tmp}/s_words"], 2, ["row 2 holds a value that is not a number"]),
    ("module:average", ["{tmp}/s_nodefaults"], 2, ["none of the default columns",
                                                   "--columns"]),
    # the Python API: an exception naming the argument, never a crash
    ("api", lambda d: Parameters(fluid={"we": 1.0}), TypeError,
     ["Parameters(fluid=...)", "Fluid"]),
    ("api", lambda d: Parameters(numerics={"n": 8}), TypeError,
     ["Parameters(numerics=...)", "Numerics"]),
    ("api", lambda d: Parameters(particles=[[0.5, 0.5, 0.1]]), TypeError,
     ["Parameters(particles=...)", "Particles"]),
    ("api", lambda d: Parameters.of(shear_rate=0.0).check(), ValueError,
     ["shear_rate = 0: must be > 0 (time"]),
    ("api", lambda d: Parameters.of(shear_rate=-1.0).check(), ValueError,
     ["shear_rate = -1: must be > 0 (time"]),
    ("api", lambda d: Parameters.of(n="8").check(), ValueError, ["n = '8'", "integer"]),
    ("api", lambda d: Parameters.of(frobnicate=1), ValueError, ["'frobnicate'"]),
    ("api", lambda d: Parameters.of(strain=-1.0).check(), ValueError, ["strain = -1", "> 0"]),
    ("api", lambda d: Parameters.from_file(d / "dir"), ValueError, ["dir: is a folder"]),
    ("api", lambda d: Parameters.of(n=16, bodies=[_ellipse(0.2, 1e-300)]).check(), ValueError,
     ["its smallest half-width 1e-300 is under 0.25 of a cell"]),
    ("api", lambda d: Parameters.of(n=16, bodies=[_ellipse(0.2, 0.01)]).check(), ValueError,
     ["bodies[0] (ellipse): its smallest half-width 0.01 is under 0.25"]),
    ("api", lambda d: Parameters.of(n=16, bodies=[_ellipse(0.2, 0.1, 1e9)]).check(),
     ValueError, ["angle must be in [-1000, 1000] rad"]),
    ("api", lambda d: Parameters.of(n=16, disks=[[]]).check(), ValueError,
     ["disks = [[]]: each disk is [x, y, radius], three numbers"]),
    ("api", lambda d: Parameters.of(n=16, disks=[["0.5", 0.5, 0.1]]).check(), ValueError,
     ["disks = [['0.5', 0.5, 0.1]]: must be a list of lists of numbers"]),
    ("api", lambda d: Parameters.of(n=16, bodies=[{}]).check(), ValueError,
     ['bodies[0] = {}: give {"shape"']),
    ("api", lambda d: Parameters.of(n=16, bodies=[{"shape": "ellipse", "center": ["a", 0.5],
                                                   "axes": [0.2, 0.1]}]).check(), ValueError,
     ["centre must be [x, y] in [0, L)"]),
    ("api", _api(lambda d, Simulation, Runner: Simulation({"n": 4})), TypeError,
     ["Simulation(params)", "a dict where a fdsusp.Parameters goes"]),
    ("api", _api(lambda d, Simulation, Runner: Simulation(Parameters.of(n=4), comm=3)),
     TypeError, ["Simulation(comm=...)"]),
    ("api", _api(lambda d, Simulation, Runner: Runner(None)), TypeError, ["Runner(sim)"]),
    ("api", _api(lambda d, Simulation, Runner: Runner(Parameters.of(n=4))), TypeError,
     ["Runner(sim)", "a Parameters where a fdsusp.Simulation goes"]),
    ("api", _api(lambda d, Simulation, Runner: Runner(_sim(), observers=[1])), TypeError,
     ["Runner(observers=...)"]),
    ("api", lambda d: _sim().advance(until=math.nan), ValueError, ["until = nan"]),
    ("api", lambda d: _sim().advance(until=math.inf), ValueError, ["until = inf"]),
    ("api", lambda d: _sim().advance(until="1"), ValueError, ["until = '1'"]),
    ("api", lambda d: _sim().advance(until=1e9), ValueError,
     ["until = 1e+09", "more than 1e+08"]),
    ("api", lambda d: _runner(d, output=str(d)), ValueError,
     ["holds files that are not a run's"]),
    ("api", lambda d: _runner(d, output=str(d / "file")), ValueError, ["existing file"]),
]

ROWS = ([(f"demo:{name}", [*BASE, *args], 2, words) for name, args, words in BAD]
        + [(f"module:{entry}", args, 2, words) for entry, args, words in ENTRIES]
        + [(f"{kind}:{name}", args, 2, words) for kind, name, args, words in OTHERS]
        + [("demo:startup_shear", [*args, "--no-progress"], 2, words) for args, words in STARTUP]
        + [("demo:single_particle", [*args, "--no-progress"], 2, words)
           for args, words in PARTICLE]
        + [("demo:steady_rheology", ["--n", "8", *args, "--no-progress"], 2, words)
           for args, words in SWEEP]
        + MORE)


def _call(entry, argv, folder, monkeypatch):
    """The exit code of one entry point given argv, in this process (SystemExit's code)."""
    kind, _, name = entry.partition(":")
    try:
        if kind == "demo":
            given = "--resume" in argv or argv == ["--help"]
            return demo(name).main(argv if given else ["--output", str(folder / "never"),
                                                       *argv])
        if kind == "module":
            return importlib.import_module(f"fdsusp.{MODULES[name]}").main(argv)
        if kind == "bench":
            monkeypatch.setattr(sys, "argv", [f"{name}.py", *argv])
            spec = importlib.util.spec_from_file_location(
                f"fdsusp_bench_{name}", os.path.join(ROOT, "benchmarks", name + ".py"))
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            return module.main()
        path = os.path.join(ROOT, "demos", "tutorial.py") if kind == "tutorial" else \
            os.path.join(ROOT, "docs", "scripts", name + ".py")
        monkeypatch.setattr(sys, "argv", [path, *argv])
        runpy.run_path(path, run_name="__main__")
        return 0
    except SystemExit as stop:
        return stop.code


def _row(entry, given, expect, words, folder, fill, capsys, monkeypatch) -> str | None:
    """Run a row; what is wrong with the outcome, or None."""
    before, root = listing(folder), sorted(os.listdir("/"))
    capsys.readouterr()
    if entry == "api":
        try:
            given(folder)
            said, got = "", "no exception"
        except Exception as err:                       # the row says which
            said, got = str(err), type(err)
        out, err = capsys.readouterr()
    else:
        words = fill(words)
        got = _call(entry, fill(given), folder, monkeypatch)
        out, err = capsys.readouterr()
        said = out if expect == 0 else err
    said = " ".join(said.split())
    if got != expect:
        return f"got {got}, not {expect}: {said[-400:]}"
    wrong = [w for w in words if (w[1:] in said if w.startswith("!") else w not in said)]
    if wrong:
        return f"the message lacks (or has) {wrong}: {said[-400:]}"
    if "Traceback" in err:
        return f"a traceback: {err[-400:]}"
    if listing(folder) != before:
        return f"wrote {sorted(set(listing(folder)) ^ set(before))[:5]}"
    if sorted(os.listdir("/")) != root:
        return "wrote into /"
    return None


ENTRY_POINTS = sorted({r[0] for r in ROWS})


@pytest.mark.parametrize("entry", ENTRY_POINTS)
def test_hostile_input(entry, files, capsys, monkeypatch):
    """Every row of the entry point: the exit code (or exception) and words of its row, no
    traceback, nothing written."""
    folder, fill = files
    monkeypatch.chdir(folder)
    monkeypatch.syspath_prepend(os.path.join(ROOT, "benchmarks"))
    rows = [r for r in ROWS if r[0] == entry]
    failed = [f"{given if entry != 'api' else k}: {why}" for k, (_, given, expect, words)
              in enumerate(rows)
              if (why := _row(entry, given, expect, words, folder, fill, capsys, monkeypatch))]
    assert not failed, "\n".join(failed)


def test_every_entry_point_has_rows():
    """Every demo, command, benchmark and docs script has rows, --help among them."""
    want = ({f"demo:{d}" for d in DEMOS} | {f"module:{m}" for m in MODULES}
            | {f"bench:{b}" for b in BENCHMARKS} | {f"script:{s}" for s in DOCS_SCRIPTS}
            | {"tutorial", "api"})
    assert want <= set(ENTRY_POINTS)
    helped = {r[0] for r in ROWS if r[1] == ["--help"] and r[2] == 0}
    assert want - {"api"} <= helped


# A sample of the rows run as a user runs them, each in a process of its own: the process's
# exit code and its stderr are the point.
SAMPLE = [("demos/single_particle.py", ["--we", "abc"], 2, "--we"),
          ("demos/tutorial.py", ["--help"], 0, "usage:"),
          ("demos/many_particles.py", ["--sample", "inf"], 2, "--sample"),
          ("benchmarks/steps.py", ["--n", "0"], 2, "--n"),
          ("docs/scripts/repulsion.py", ["t.csv", "f.png", "0.1", "0.2", "missing"], 2,
           "missing"),
          ("-m fdsusp.post.average", ["missing"], 2, "missing")]


@pytest.mark.slow
@pytest.mark.parametrize("script, argv, code, word", SAMPLE, ids=[s for s, *_ in SAMPLE])
def test_a_sample_as_processes(script, argv, code, word, python, tmp_path):
    """The exit code and the message of the process, no traceback, nothing written."""
    cmd = [python, *script.split()] if script.startswith("-m") else \
        [python, os.path.join(ROOT, script)]
    r = subprocess.run([*cmd, *argv], capture_output=True, text=True, cwd=tmp_path,
                       timeout=300)
    said = r.stdout if code == 0 else r.stderr
    assert r.returncode == code and word in said, r.stderr
    assert "Traceback" not in r.stderr and listing(tmp_path) == []
