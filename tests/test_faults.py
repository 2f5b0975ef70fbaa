"""Runs that survive faults: checkpoint and resume, a kill, a blow-up, signals at any moment,
two runs into one folder, an error on one MPI rank."""

import json
import logging
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from support import ROOT, table

from fdsusp.parameters import Parameters
from fdsusp.run.runner import Runner
from fdsusp.run.simulation import Simulation

DEMOS = ROOT / "demos"
# two disks that cross the sliding top/bottom and the left/right sides within 40 steps
TWO = Parameters.of(n=8, dt=0.02, strain=0.8, disks=[[0.9, 0.93, 0.12], [0.35, 0.3, 0.15]],
                 write_every=3, checkpoint_every=7)
CASES = {
    "two disks, schur": TWO,
    # serial only: under MPI two identical direct runs differ by up to 5e-12 already (MUMPS's
    # parallel factorisation, measured), the Schur solver's by 1e-13
    "two disks, direct": pytest.param(TWO.replace(solver="direct"), marks=pytest.mark.serial),
    "two disks, 3 substeps, both-sides diffusion": TWO.replace(substeps=3, eta_x=0.5),
    "two disks, auto substeps": TWO.replace(substeps="auto", dt=0.04, eta_x=0.5),
    "reversal, no disk": TWO.replace(disks=[], shear="reversal",
                                 shear_options={"reverse_at": 0.5}),
    "oscillatory, Newtonian disk": TWO.replace(disks=[[0.5, 0.5, 0.2]], newtonian=True,
                                           shear="oscillatory", shear_options={"frequency": 2.0}),
}


def _series(folder):
    return table(folder)[1]


@pytest.mark.mpi
@pytest.mark.parametrize("P", CASES.values(), ids=CASES)
def test_resume_equals_uninterrupted(P, shared_tmp, comm):
    """A run stopped half-way (at its checkpoint) and resumed gives the time series of the run
    that went through: bitwise serially, to 1e-12 under MPI; the fields are readable."""
    P = P.replace(output=str(shared_tmp / "whole"))
    Runner(Simulation(P, comm)).run(progress=False)
    half = P.replace(output=str(shared_tmp / "half"), strain=P.shear.strain / 2)
    if half.shear.protocol == "reversal":
        half = half.replace(strain=0.6)                # stop after the reversal at 0.5
    Runner(Simulation(half, comm)).run(progress=False)
    rest = half.replace(strain=P.shear.strain)
    sim = Simulation(rest, comm)
    Runner(sim).run(progress=False, resume=True)
    assert sim.start == half.steps and sim.step == P.steps
    a, b = _series(shared_tmp / "whole"), _series(shared_tmp / "half")
    assert a.shape == b.shape == (P.steps + 1, a.shape[1])          # no row doubled
    if comm.size == 1:
        assert np.array_equal(a, b, equal_nan=True)
    else:
        assert np.nanmax(np.abs(a - b)) <= 1e-12 * np.nanmax(np.abs(a))
    if comm.rank == 0:
        times = _field_times(shared_tmp / "half")
        assert times == pytest.approx(sorted({*np.arange(0, P.steps + 1, 3) * P.numerics.dt,
                                              half.shear.strain, P.shear.strain}))


def test_movie_resumed_equals_uninterrupted(shared_tmp, comm):
    """The movie's pictures of a run stopped half-way and resumed are those of the run that
    went through, at every `movie` strain, and each movie has a frame per picture."""
    P = TWO.replace(disks=TWO.particles.disks[:1], output=str(shared_tmp / "whole"), movie=0.1)
    Runner(Simulation(P, comm)).run(progress=False)
    half = P.replace(output=str(shared_tmp / "half"), strain=P.shear.strain / 2)
    Runner(Simulation(half, comm)).run(progress=False)
    rest = Simulation(half.replace(strain=P.shear.strain), comm)
    Runner(rest).run(progress=False, resume=True)
    if comm.rank == 0:
        import imageio.v3 as iio

        shots = {}
        for run in ("whole", "half"):
            files = sorted((shared_tmp / run / "movie").glob("shot_*.npz"))
            shots[run] = [np.load(f)["values"] for f in files]
            assert [int(f.stem.split("_")[1]) for f in files] == list(range(0, 41, 5))
            assert len(iio.imread(shared_tmp / run / "movie.mp4", index=None)) == 9
        for a, b in zip(*shots.values()):
            assert np.allclose(a, b, rtol=1e-3 if comm.size > 1 else 0, atol=0)


READ_FIELDS = """
import json, sys
import pyvista as pv
r = pv.get_reader(sys.argv[1])
names = []
for t in r.time_values:
    r.set_active_time_value(t)
    names.append(sorted({k for b in r.read() if b is not None
                         for k in [*b.cell_data.keys(), *b.point_data.keys()]}))
print(json.dumps([list(r.time_values), names]))
"""


def _field_times(folder):
    """The times of fields.xdmf as pyvista (VTK's XDMF reader) reads them, each time read, in
    a process of its own (VTK's wheel aborts in one that has loaded DOLFINx 0.9)."""
    r = subprocess.run([sys.executable, "-c", READ_FIELDS, str(folder / "fields.xdmf")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    times, names = json.loads(r.stdout.splitlines()[-1])
    assert all("p" in n for n in names)
    return times


def _demo(name, *args, env=None, **kw):
    return subprocess.Popen([sys.executable, str(DEMOS / name), *args], cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, **(env or {})}, **kw)


def _wait_for(test, timeout=120):
    t0 = time.time()
    while not test():
        assert time.time() - t0 < timeout, "timed out"
        time.sleep(0.05)


def _checkpoint_step(folder):
    try:
        return json.loads((folder / "checkpoint" / "checkpoint.json").read_text())["step"]
    except (OSError, ValueError):
        return -1


SMALL = ["--n", "8", "--dt", "0.02", "--write-every", "2", "--no-progress"]


@pytest.mark.serial
def test_kill_then_resume(tmp_path):
    """SIGKILL in the middle of a run: the fields up to the checkpoint stay readable, and
    --resume gives the uninterrupted run's time series byte for byte."""
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    args = [*SMALL, "--center", "0.9", "0.95"]
    p = _demo("single_particle.py", *args, "--strain", "1000", "--checkpoint-every", "10",
              "--output", str(cut))
    _wait_for(lambda: _checkpoint_step(cut) >= 30)
    p.kill()
    p.communicate()
    step = _checkpoint_step(cut)
    times = _field_times(cut)
    assert times[-1] >= step * 0.02 - 1e-12
    assert times == pytest.approx(0.04 * np.arange(len(times)))
    end = f"{(step + 20) * 0.02:.10g}"
    p = _demo("single_particle.py", "--resume", str(cut), "--strain", end, "--no-progress")
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    p = _demo("single_particle.py", *args, "--strain", end, "--output", str(whole))
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert (whole / "timeseries.csv").read_bytes() == (cut / "timeseries.csv").read_bytes()
    assert _field_times(whole) == _field_times(cut)


@pytest.mark.serial
def test_blow_up_stops_with_its_code(tmp_path):
    """dt far beyond lam/2 (allowed by --allow-large-dt) with the paper's scheme (auto
    substeps would take it): exit 4 at the step where the stress explodes, naming it and the
    cause; the files hold the finite steps before."""
    out = tmp_path / "run"
    p = _demo("startup_shear.py", *SMALL, "--we", "0.005", "--strain", "2",
              "--allow-large-dt", "--substeps", "1", "--eta-x", "0", "--output", str(out))
    _, err = p.communicate(timeout=300)
    assert p.returncode == 4, err
    assert "Traceback" not in err
    for words in ("blow-up at step", "strain", "tau_p", "dt > 0.0025, the limit of law "
                  "'oldroyd_b'", "--allow-large-dt"):
        assert words in err, words
    data = _series(out)
    step = int(err.split("blow-up at step ")[1].split()[0])
    assert data.shape[0] == step and np.isfinite(data).all()
    assert _field_times(out) == pytest.approx(0.02 * np.arange(0, step, 2))


@pytest.mark.serial
def test_run_warnings_are_one_line(tmp_path):
    """A measured-limit warning (a disk near the sliding side at the checked Courant limit:
    the flow there is faster than the rate H/2 the check assumes; one substep: auto substeps
    would follow the measured velocity) reads as fdsusp's own line, not as Python's file:line
    and source echo that look like a traceback."""
    p = _demo("single_particle.py", "--n", "8", "--dt", "0.03125", "--strain", "0.25",
              "--center", "0.5", "0.8", "--substeps", "1", "--no-progress", "--output",
              str(tmp_path / "run"))
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    said = [line for line in err.splitlines() if "measured Courant number" in line]
    assert said and all(line.startswith("fdsusp: warning: strain ") for line in said), err
    assert "RuntimeWarning" not in err and "return self" not in err and "simulation.py" not in err


# Each phase's function sends the signal to its own process: at the end of the set-up (the
# flow's factorisation), in the first solve and in the 5th stress update.
SELF_SIGNAL = """
import os, runpy, signal, sys
phase, sig, demo = sys.argv[1:4]
sys.argv = [demo, *sys.argv[4:]]
from fdsusp.fem import flow, polymer
target = {"setup": (flow.Flow, "__init__", 1), "first solve": (flow.Flow, "solve_assembled", 1),
          "loop": (polymer.PolymerStress, "step", 5)}[phase]
cls, name, at = target
orig, calls = getattr(cls, name), []
def patched(*a, **k):
    out = orig(*a, **k)
    calls.append(1)
    if len(calls) == at:
        os.kill(os.getpid(), getattr(signal, sig))
    return out
setattr(cls, name, patched)
runpy.run_path(demo, run_name="__main__")
"""


@pytest.mark.serial
@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("phase", ["setup", "first solve", "loop"])
def test_signal_at_any_moment(tmp_path, sig, phase):
    """SIGINT or SIGTERM during the set-up, the first solve or the loop: exit 5, the message
    says where it stopped, and the time series ends there."""
    out = tmp_path / "run"
    p = subprocess.Popen([sys.executable, "-c", SELF_SIGNAL, phase, sig,
                          str(DEMOS / "single_particle.py"), *SMALL, "--strain", "2",
                          "--output", str(out)], cwd=ROOT, text=True, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    _, err = p.communicate(timeout=300)
    assert p.returncode == 5, err
    assert "Traceback" not in err and f"stopped by {sig}" in err
    if phase == "setup":
        assert "during the set-up" in err and not out.exists()
        return
    data = _series(out)
    step = {"first solve": 0, "loop": 5}[phase]
    assert data.shape[0] == step + 1
    assert f"at strain {data[-1, 1]:.4g} of 2 (step {step} of 100)" in err
    assert _checkpoint_step(out) == step


@pytest.mark.serial
def test_one_folder_one_run(tmp_path):
    """A second run into a folder in use is refused, even with --overwrite; a finished run's
    folder is refused without --overwrite and replaced with it."""
    out = tmp_path / "run"
    args = [*SMALL, "--output", str(out)]
    first = _demo("startup_shear.py", *args, "--strain", "200")
    _wait_for(lambda: (out / "timeseries.csv").exists())
    for extra in ([], ["--overwrite"]):
        p = _demo("startup_shear.py", *args, "--strain", "0.1", *extra)
        _, err = p.communicate(timeout=120)
        assert p.returncode == 2 and "Traceback" not in err
        assert ("in use by another run" if extra else "already holds a run") in err
    first.send_signal(signal.SIGTERM)
    first.communicate(timeout=120)
    assert first.returncode == 5
    p = _demo("startup_shear.py", *args, "--strain", "0.1", "--overwrite")
    _, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    assert _series(out).shape[0] == 6


RAISE_ON_RANK_1 = """
import runpy, sys
from mpi4py import MPI
demo = sys.argv[1]
sys.argv = [demo, *sys.argv[2:]]
from fdsusp.fem import polymer
orig = polymer.PolymerStress.step
def step(self, *a, **k):
    if MPI.COMM_WORLD.rank == 1:
        raise RuntimeError("injected on rank 1")
    return orig(self, *a, **k)
polymer.PolymerStress.step = step
runpy.run_path(demo, run_name="__main__")
"""


@pytest.mark.serial
def test_error_on_one_rank_ends_all(tmp_path):
    """An exception on one rank of mpirun -n 2 ends the whole run within seconds, with the
    message."""
    env = {**os.environ, "OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
           "OMPI_MCA_rmaps_base_oversubscribe": "1"}
    t0 = time.time()
    r = subprocess.run(["mpirun", "-n", "2", sys.executable, "-c", RAISE_ON_RANK_1,
                        str(DEMOS / "startup_shear.py"), *SMALL, "--strain", "1",
                        "--output", str(tmp_path / "run")], cwd=ROOT, env=env, text=True,
                       capture_output=True, timeout=120)
    assert r.returncode != 0
    assert "injected on rank 1" in r.stderr + r.stdout
    assert time.time() - t0 < 60


def test_compiler_log_is_one_line(capsys):
    """The C compiler's log lines of the form compiler (setuptools, on the root logger) give
    one line, once; other records pass."""
    from fdsusp.app import console

    console.install()
    console._CompilerLog.said = False
    root = logging.getLogger()
    handler = logging.StreamHandler(sys.stderr)
    root.addHandler(handler)
    old = root.level
    root.setLevel(logging.INFO)
    try:
        for msg in ("running build_ext", "x86_64-linux-gnu-gcc -c form.c"):
            rec = logging.LogRecord("root", logging.INFO, "/x/setuptools/_distutils/spawn.py",
                                    1, msg, None, None)
            root.handle(rec)
        root.info("a line of the user's")
    finally:
        root.removeHandler(handler)
        root.setLevel(old)
    err = capsys.readouterr().err
    assert err.count("compiling the forms") == 1 and "gcc" not in err
    assert "a line of the user's" in err


def test_blow_up_cause_tells_the_transport_mode_the_coupling_and_a_sudden_growth():
    """With dt within its checks, a blow-up after the measured Courant number had been
    beyond its limit for many steps names the transport mode near a sliding side; one after
    the coupling number went beyond its limit names the coupling, with the dt that brings its
    value when it crossed to COUPLING_SAFE; a Courant crossing only just before is a sudden growth
    (docs/blowups.md)."""
    from types import SimpleNamespace

    from fdsusp.parameters import COUPLING_SAFE
    from fdsusp.run.checks import blow_up

    P = Parameters.of(n=25, dt=0.01, we=1.0, disks=[[0.5, 0.5, 0.2]])
    sim = SimpleNamespace(params=P, step=500, strain=5.0)
    slow = str(blow_up(sim, "u", {"courant": (3.0, 0.19, 300)}, {"courant": 0.2}))
    sudden = str(blow_up(sim, "u", {"courant": (4.98, 0.17, 498)}, {"courant": 0.17}))
    crossed = 2 * COUPLING_SAFE
    coupled = str(blow_up(sim, "u", {"coupling": (4.0, crossed, 400),
                                      "courant": (4.98, 0.17, 498)}))
    assert "near a sliding side the fluid can move faster" in slow and "--frame balanced" in slow
    assert "sudden growth" in sudden and "2 step(s) before" in sudden
    assert "coupling number" in coupled and "first at strain 4:" in coupled
    assert "reduce dt (now 0.01) to 0.005 " in coupled      # 0.01 COUPLING_SAFE / crossed
    # a slow transport mode that began before the coupling crossed is still named as such
    both = str(blow_up(sim, "u", {"coupling": (4.9, 1.1, 490), "courant": (3.0, 0.19, 300)}))
    assert "near a sliding side" in both
    assert "Courant" not in str(blow_up(sim, "u"))       # never beyond: the We advice


@pytest.mark.mpi
def test_coupling_number_beyond_its_limit_warns_and_is_named(comm):
    """Particle-free start-up shear with a small solvent viscosity (eta_s = 0.1, We = 2,
    n = 4) and dt for a steady coupling number 1.4: the explicit coupled update goes unstable
    (measured: steady K 1.10 runs to strain 12, 1.20 and 1.40 blow up; docs/blowups.md). The
    warning comes at the step where the exact start-up stress first gives K > the limit, and
    the blow-up names the coupling as its cause."""
    import warnings

    from fdsusp.parameters import COUPLING_MEASURED_MAX
    from fdsusp.run.checks import BlowUpError

    eta_s, eta_p, we = 0.1, 0.9, 2.0
    steady = eta_p * we + np.hypot(eta_p * we, eta_p)      # |tau| of steady shear, lam = We
    dt = 12.0 / np.ceil(12.0 / (1.4 * eta_s / steady))
    P = Parameters.of(n=4, we=we, dt=dt, strain=12.0, eta_s=eta_s, eta_p=eta_p,
                      output="/nonexistent")
    s = np.arange(1, 2000) * dt / we                        # t / lam of each step
    t11 = 2 * eta_p * we * (1 - (1 + s) * np.exp(-s))       # the exact start-up tau / 1
    t12 = eta_p * (1 - np.exp(-s))
    K = dt * (t11 / 2 + np.hypot(t11 / 2, t12)) / eta_s
    first = (np.argmax(K > COUPLING_MEASURED_MAX) + 1) * dt
    with warnings.catch_warnings(record=True) as caught, pytest.raises(BlowUpError) as err:
        warnings.simplefilter("always")
        Simulation(P, comm).advance()
    said = [str(w.message) for w in caught if "coupling number" in str(w.message)]
    if comm.rank == 0:
        assert len(said) == 1
        assert abs(float(said[0].split(":")[0].split()[1]) - first) <= 2 * dt + 1e-9
    assert "likely cause: the coupling number" in str(err.value)


# Records that cannot lie (issue 20): a resume believes the folder only as far as the record
# agrees with its files. Each tamper edits a copy of one tiny finished run; the resume is
# refused (exit 2, the difference named, no traceback) and leaves every file byte-equal.
def _edit_json(path, change):
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


def _relabel(folder, step):
    """The checkpoint of step 10 relabelled `step` everywhere in its record and file names."""
    ck = folder / "checkpoint"
    rec = json.loads((ck / "checkpoint.json").read_text())
    old, new = rec["name"], f"step{step:09d}"
    for f in ck.glob(old + ".*"):
        f.rename(ck / f.name.replace(old, new))
    rec.update(step=step, name=new, shared=rec["shared"].replace(old, new),
               sizes={k.replace(old, new): v for k, v in rec["sizes"].items()})
    rec["info"].update(step=step, time=step * 0.02, strain=step * 0.02)
    (ck / "checkpoint.json").write_text(json.dumps(rec))


def _truncate(path, size=1000):
    with open(path, "r+b") as f:
        f.truncate(size)


RANK0 = "run/checkpoint/step000000010.rank0.npz"
RECORD = "run/checkpoint/checkpoint.json"
TAMPER = {
    "law file edited": (lambda d: (d / "law.py").write_text((d / "law.py").read_text()
                                                            + "# edited\n"),
                        ["the law file changed", "--allow-changed-forms"]),
    "form module changed": (lambda d: _edit_json(d / "run/parameters.json", lambda r: r[
        "forms_hash"].update(transport="0" * 64)), ["forms/transport.py changed"]),
    "step relabelled": (lambda d: _edit_json(d / RECORD, lambda r:
                                             r.update(step=7)), ["step = 7", "facts say step 10"]),
    "facts of another step": (lambda d: _edit_json(d / RECORD, lambda r:
                                                   r["info"].update(step=7)),
                              ["step = 10", "facts say step 7"]),
    "relabelled throughout": (lambda d: _relabel(d / "run", 7), ["says step 7", "holds step 10"]),
    "time edited": (lambda d: _edit_json(d / RECORD, lambda r:
                                         r["info"].update(time=0.25)),
                    ["step 10 at time 0.25", "at time 0.2"]),
    "file outside the folder": (lambda d: _edit_json(d / RECORD,
                                                     lambda r: r.update(shared="../../x.npz")),
                                ["'../../x.npz'", "not a file of its folder"]),
    "record not JSON": (lambda d: (d / RECORD).write_text("{"),
                        ["checkpoint.json", "cannot be read"]),
    "npz truncated": (lambda d: _truncate(d / RANK0), ["step000000010.rank0.npz",
                                                        "has 1000 bytes"]),
    "npz truncated, size edited": (lambda d: (_truncate(d / RANK0), _edit_json(
        d / RECORD, lambda r: r["sizes"].update(
            {RANK0.split("/")[-1]: 1000}))), ["step000000010.rank0.npz", "cannot be read"]),
    "npz deleted": (lambda d: (d / RANK0).unlink(), ["step000000010.rank0.npz", "missing"]),
}


def _bytes(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != ".lock"}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished tiny run (n = 8, 10 steps) of a law file beside it: its folder."""
    folder = tmp_path_factory.mktemp("finished")
    (folder / "law.py").write_text((ROOT / "forms" / "oldroyd_b.py").read_text())
    code, err = _main("startup_shear", "--n", "8", "--dt", "0.02", "--strain", "0.2",
                      "--no-progress", "--law", str(folder / "law.py"), "--output",
                      str(folder / "run"))
    assert code == 0, err
    return folder


def _main(name, *argv):
    """(exit code, stderr) of a demo's main in this process."""
    import contextlib
    import io

    from support import demo

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            code = demo(name).main(list(argv))
        except SystemExit as stop:
            code = stop.code
    return code, err.getvalue()


def _copy(finished, tmp_path):
    """A copy of the finished run and its law, its record naming the copy of the law."""
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(finished, copy)
    _edit_json(copy / "run" / "parameters.json",
               lambda r: r["parameters"]["fluid"].update(law=str(copy / "law.py")))
    return copy


def _resume(folder, *extra):
    return _main("startup_shear", "--resume", str(folder / "run"), "--law",
                 str(folder / "law.py"), "--strain", "0.3", "--no-progress", *extra)


@pytest.mark.serial
@pytest.mark.parametrize("tamper, words", TAMPER.values(), ids=TAMPER)
def test_resume_refuses_a_record_that_lies(finished, tmp_path, tamper, words):
    copy = _copy(finished, tmp_path)
    tamper(copy)
    before = _bytes(copy)
    code, err = _resume(copy)
    assert code == 2, err
    assert "Traceback" not in err
    for w in words:
        assert w in err, err
    assert _bytes(copy) == before


@pytest.mark.serial
def test_resume_with_a_changed_law_is_recorded(finished, tmp_path):
    """--allow-changed-forms goes on with the edited law, and parameters.json keeps the hash
    of the file that ran up to the checkpoint (computed here from the file's bytes)."""
    import hashlib

    copy = _copy(finished, tmp_path)
    law = copy / "law.py"
    first = hashlib.sha256(law.read_bytes()).hexdigest()
    law.write_text(law.read_text() + "# edited\n")
    code, err = _resume(copy, "--allow-changed-forms")
    assert code == 0, err
    rec = json.loads((copy / "run" / "parameters.json").read_text())
    assert rec["law_hash"] == hashlib.sha256(law.read_bytes()).hexdigest()
    assert [(c["until_step"], c["law_hash"]) for c in rec["code_changed"]] == [(10, first)]


# I/O faults (issue 20): a full disk, a folder made read-only, a kill during a checkpoint
# write. Each ends with one line and exit code 6, leaves no *.tmp, keeps the last checkpoint
# resumable, and the resumed time series equals the uninterrupted run's byte for byte (cmp).
STARTUP = ["--n", "8", "--dt", "0.02", "--strain", "1", "--write-every", "1",
           "--checkpoint-every", "5", "--no-progress"]


@pytest.fixture
def tmpfs(tmp_path):
    """mount(size): a small tmpfs in tmp_path (root only; skipped where it cannot be made)."""
    made = []

    def mount(size):
        where = tmp_path / f"disk{len(made)}"
        where.mkdir()
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                           capture_output=True, text=True)
        if r.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip() or r.returncode}")
        made.append(where)
        return where

    yield mount
    for where in made:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The time series (bytes) of the startup run to strain 1 that went through."""
    out = tmp_path_factory.mktemp("whole") / "run"
    p = _demo("startup_shear.py", *STARTUP, "--output", str(out))
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    return (out / "timeseries.csv").read_bytes()


def _failed_cleanly(p, folder, words):
    _, err = p.communicate(timeout=300)
    assert p.returncode == 6, err
    assert "Traceback" not in err and "Exception ignored" not in err, err
    lines = [line for line in err.splitlines() if "error:" in line]
    assert len(lines) == 1, err
    for w in words:
        assert w in lines[0], err
    assert not list(folder.rglob("*.tmp"))
    return lines[0]


def _resumed_equals(folder, whole):
    p = _demo("startup_shear.py", "--resume", str(folder), "--no-progress")
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert (folder / "timeseries.csv").read_bytes() == whole


@pytest.mark.serial
def test_full_disk(tmpfs, uninterrupted):
    """The disk fills mid-run: exit 6 naming the file and the last checkpoint; with room made,
    --resume ends as the uninterrupted run."""
    disk = tmpfs("1m")
    out = disk / "run"
    line = _failed_cleanly(_demo("startup_shear.py", *STARTUP, "--output", str(out)), out,
                           ["cannot write", "No space left on device", "the last checkpoint",
                            "--resume"])
    step = _checkpoint_step(out)
    assert 0 < step < 50 and f"(step {step}," in line
    subprocess.run(["mount", "-o", "remount,size=8m", str(disk)], check=True)
    _resumed_equals(out, uninterrupted)


@pytest.mark.serial
def test_first_checkpoint_fails(tmpfs):
    """A disk too small for the first checkpoint (written at the first step): exit 6 saying
    there is nothing to resume, and --resume is refused as such."""
    out = tmpfs("120k") / "run"
    _failed_cleanly(_demo("startup_shear.py", *STARTUP, "--output", str(out)), out,
                    ["cannot write", "No space left on device", "no checkpoint was written"])
    assert not (out / "checkpoint" / "checkpoint.json").exists()
    p = _demo("startup_shear.py", "--resume", str(out), "--no-progress")
    _, err = p.communicate(timeout=300)
    assert p.returncode == 2 and "no checkpoint there" in err and "Traceback" not in err


# The `at`-th file a checkpoint writes (counted over the run's checkpoints: at steps 0, 5, 10,
# rank, shared, record; then rank, record): "kill" sends SIGKILL half-way through it;
# "read-only" refuses it and every file after, as a folder made read-only for the user does
# (root ignores permissions, and a remount read-only with files open is refused)
PATCH_CHECKPOINT_FILE = """
import errno, os, runpy, signal, sys
mode, at, demo = sys.argv[1], int(sys.argv[2]), sys.argv[3]
sys.argv = [demo, *sys.argv[4:]]
from fdsusp import files        # patched before any module takes its replace_file
orig, calls = files.replace_file, []
def half(f):
    f.write(b"PK\\x03\\x04 half a file")
    f.flush()
    os.kill(os.getpid(), signal.SIGKILL)
def replace_file(path, write):
    calls.append(path.parent.name == "checkpoint")
    if mode == "read-only" and sum(calls) >= at:
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(path) + ".tmp")
    if mode == "kill" and sum(calls) == at and calls[-1]:
        write = half
    return orig(path, write)
files.replace_file = replace_file
runpy.run_path(demo, run_name="__main__")
"""


def _patched(mode, at, out):
    return subprocess.Popen([sys.executable, "-c", PATCH_CHECKPOINT_FILE, mode, str(at),
                             str(DEMOS / "startup_shear.py"), *STARTUP, "--output", str(out)],
                            cwd=ROOT, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


@pytest.mark.serial
def test_read_only_mid_run(tmp_path, uninterrupted):
    """The folder turns read-only at the third checkpoint (step 10): exit 6, the checkpoint of
    step 5 intact; made writable again, --resume ends as the uninterrupted run."""
    out = tmp_path / "run"
    _failed_cleanly(_patched("read-only", 6, out), out, ["cannot write", "Permission denied",
                                                         "(step 5,"])
    _resumed_equals(out, uninterrupted)


@pytest.mark.serial
@pytest.mark.parametrize("at", [4, 5, 7], ids=["rank file", "record", "a later record"])
def test_kill_during_a_checkpoint_write(tmp_path, uninterrupted, at):
    """SIGKILL while a checkpoint's rank file or record is half written: the checkpoint
    before stays whole, and --resume gives the uninterrupted time series byte for byte."""
    out = tmp_path / "run"
    p = _patched("kill", at, out)
    p.communicate(timeout=300)
    assert p.returncode == -signal.SIGKILL
    assert _checkpoint_step(out) == {4: 0, 5: 0, 7: 5}[at]
    _resumed_equals(out, uninterrupted)



@pytest.mark.serial
def test_resume_of_a_finished_run_writes_nothing(finished, tmp_path):
    """--resume of a run that has reached its strain leaves every file byte-equal."""
    copy = _copy(finished, tmp_path)
    before = _bytes(copy)
    code, err = _main("startup_shear", "--resume", str(copy / "run"), "--law",
                      str(copy / "law.py"), "--no-progress")
    assert code == 0, err
    assert _bytes(copy) == before


@pytest.mark.serial
def test_resume_keeps_the_line_ends(finished, tmp_path):
    """A time series written with CRLF line ends (before issue 20) goes on with CRLF: one line
    end throughout, as a fresh run's (LF) is."""
    copy = _copy(finished, tmp_path)
    series = copy / "run" / "timeseries.csv"
    assert b"\r" not in series.read_bytes()
    series.write_bytes(series.read_bytes().replace(b"\n", b"\r\n"))
    code, err = _resume(copy)
    assert code == 0, err
    lines = series.read_bytes().splitlines(keepends=True)
    assert len(lines) == 17 and all(line.endswith(b"\r\n") for line in lines)
    assert b"\r" not in b"".join(line[:-2] for line in lines)


@pytest.mark.serial
def test_lock_held_until_the_plots_are_drawn(tmp_path, monkeypatch):
    """The run folder stays locked while the demo draws its plots (a second lock of .lock,
    taken here, fails then)."""
    import fcntl

    from support import demo

    one, seen = demo("single_particle"), []

    def plot(runs, out, *a):
        with open(out / ".lock") as f:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
                seen.append("free")
            except BlockingIOError:
                seen.append("locked")

    monkeypatch.setattr(one, "plot_rheology", plot)
    code, err = _main("single_particle", "--n", "8", "--dt", "0.02", "--strain", "0.04",
                      "--no-progress", "--output", str(tmp_path / "run"))
    assert code == 0, err
    assert seen == ["locked"]


@pytest.mark.serial
def test_movie_on_a_full_disk(tmpfs, tmp_path, capsys):
    """python -m fdsusp.post.pictures into a full disk: ffmpeg says so only on its own stderr, so
    the movie is read back: exit 6 and one line, instead of a movie without its index."""
    from fdsusp.post import pictures

    shots = tmp_path / "shots"
    shots.mkdir()
    for i in range(3):
        np.savez(shots / f"shot_{i:09d}.npz", values=np.random.default_rng(i).random((32, 32)),
                 L=1.0, H=1.0, centers=np.zeros((0, 2)), radii=np.zeros(0), shift=0.0)
    capsys.readouterr()
    code = pictures.main([str(shots), str(tmpfs("20k") / "x.mp4"), "--size", "320", "240"])
    err = capsys.readouterr().err
    assert code == 6, err
    assert "cannot write" in err and "not written whole" in err and "Traceback" not in err


def test_resume_of_a_time_series_with_other_columns_names_them(tmp_path):
    """A timeseries.csv written by another version (here without the coupling column, as
    before it existed) is refused naming the columns, not as missing rows; the same file
    with today's header is kept byte for byte."""
    from fdsusp.run.output import COLUMNS, kept_rows

    rows = [",".join(["1"] * (len(COLUMNS) - 1)) + "\n"] * 3
    old = tmp_path / "old.csv"
    old.write_text(",".join(c for c in COLUMNS if c != "coupling") + "\n" + "".join(rows))
    with pytest.raises(ValueError, match="missing: coupling; not written now: none"):
        kept_rows(old, COLUMNS, 2)
    new = tmp_path / "new.csv"
    new.write_bytes(b",".join(c.encode() for c in COLUMNS) + b"\r\n" + b"1\n2\n")
    assert kept_rows(new, COLUMNS, 2) == [",".join(COLUMNS).encode() + b"\r\n", b"1\n", b"2\n"]
    with pytest.raises(ValueError, match="does not hold the 3 rows"):
        kept_rows(new, COLUMNS, 3)


@pytest.mark.serial
def test_resume_after_the_fields_were_deleted(finished, tmp_path):
    """Fields deleted to make room: the resume goes on with one warning, its time series
    equal to the intact copy's resume byte for byte (cmp), and fields.xdmf holds the times
    the intact one holds after the checkpoint."""
    import shutil

    intact, gone = _copy(finished, tmp_path / "a"), _copy(finished, tmp_path / "b")
    shutil.rmtree(gone / "run" / "fields")
    code, err = _resume(intact)
    assert code == 0, err
    with pytest.warns(UserWarning, match="2 of the 2 parts of .* are missing") as caught:
        code, err = _resume(gone)
    assert code == 0 and "Traceback" not in err, err
    assert len(caught) == 1
    a, b = (c / "run" / "timeseries.csv" for c in (intact, gone))
    assert a.read_bytes() == b.read_bytes()
    end = 0.2 + 1e-9                                     # the checkpoint's time
    assert _field_times(gone / "run") == [t for t in _field_times(intact / "run") if t > end]


def _nan_in_the_stress(sim, monkeypatch):
    """A NaN in the stress after its update (on rank 0 only)."""
    if sim.comm.rank == 0:
        sim.polymer.q.x.array[0] = np.nan


def _nan_in_the_flow_load(sim, monkeypatch):
    """A NaN in the flow solve's load (the explicit side u_x of both-sides diffusion, every
    rank), the stress finite: the solve's velocity, or the Schur complement's right-hand side,
    goes non-finite."""
    passed = sim.pass_velocity

    def poisoned():
        passed()
        sim.flow.u_x.x.array[:] = np.nan
    monkeypatch.setattr(sim, "pass_velocity", poisoned)


def _nan_in_the_schur_complement(sim, monkeypatch):
    """A NaN in the Schur complement of the bodies as it is factored (every rank): SciPy's
    factorisation refuses it (ValueError, once met as exit 2, 'bad input')."""
    from fdsusp.fem.solvers import schur_factor

    made = schur_factor.SchurFactor.__init__

    def poisoned(self, S, *args, **kw):
        S[0, 0] = np.nan
        made(self, S, *args, **kw)
    monkeypatch.setattr(schur_factor.SchurFactor, "__init__", poisoned)


BLOW_UPS = [("stress", _nan_in_the_stress, "polymer stress is not finite", "schur"),
            ("stress", _nan_in_the_stress, "polymer stress is not finite", "invariant"),
            ("stress", _nan_in_the_stress, "polymer stress is not finite", "direct"),
            ("flow solve", _nan_in_the_flow_load, "(not finite|non-finite)", "schur"),
            ("flow solve", _nan_in_the_flow_load, "(not finite|non-finite)", "invariant"),
            ("flow solve", _nan_in_the_flow_load, "(not finite|non-finite)", "direct"),
            ("Schur complement", _nan_in_the_schur_complement, "non-finite", "schur"),
            ("Schur complement", _nan_in_the_schur_complement, "non-finite", "invariant")]


@pytest.mark.mpi
@pytest.mark.parametrize("where, inject, words, solver", BLOW_UPS,
                         ids=[f"{w}-{s}" for w, _, _, s in BLOW_UPS])
def test_a_non_finite_value_is_a_blow_up_wherever_it_shows(where, inject, words, solver, comm,
                                                           monkeypatch):
    """A NaN after two good steps, in the stress, in the flow solve's load or in the Schur
    complement: BlowUpError at step 3 on every rank, with its cause, whatever the solver (the
    dense Schur complement met it as a ValueError of SciPy: exit 2, 'bad input')."""
    from fdsusp.run.checks import BlowUpError

    sim = Simulation(Parameters.of(n=8, dt=0.02, strain=0.2, disks=[[0.5, 0.5, 0.2]],
                                   solver=solver, eta_x=0.5), comm)
    sim.advance(until=0.04)
    inject(sim, monkeypatch)
    with pytest.raises(BlowUpError, match=f"blow-up at step 3 .*{words}.*likely cause"):
        sim.advance(until=0.08)


@pytest.mark.serial
def test_a_blow_up_in_the_schur_complement_is_exit_4(tmp_path, monkeypatch, capsys):
    """The demo's exit code of a NaN met in the Schur complement: 4 (blow-up) with its cause,
    not 2 (bad input); the series holds the good steps before it."""
    from support import demo

    from fdsusp.fem.solvers import schur_factor

    made, count = schur_factor.SchurFactor.__init__, []

    def poisoned(self, S, *args, **kw):            # the third factorisation: step 2
        count.append(1)
        if len(count) == 3:
            S[0, 0] = np.nan
        made(self, S, *args, **kw)
    monkeypatch.setattr(schur_factor.SchurFactor, "__init__", poisoned)
    out = tmp_path / "run"
    capsys.readouterr()
    code = demo("single_particle").main(["--n", "8", "--dt", "0.02", "--strain", "0.2",
                                         "--solver", "schur", "--no-progress", "--output",
                                         str(out)])
    err = capsys.readouterr().err
    assert code == 4, err
    assert "blow-up at step" in err and "non-finite" in err and "likely cause" in err, err
    assert "Traceback" not in err
    step = int(err.split("blow-up at step ")[1].split()[0])
    data = _series(out)
    assert data.shape[0] == step and np.isfinite(data).all()
