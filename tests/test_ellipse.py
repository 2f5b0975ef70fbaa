"""An ellipse in the sliding cell: aspect ratio 1 is the disk, a resumed run is the run that
went through, the orientation column, and (slow) Jeffery's orbit and its invariance to the
sliding boundary."""

import numpy as np
import pytest
from support import table

from fdsusp.parameters import Parameters
from fdsusp.post import orbits
from fdsusp.run.runner import Runner
from fdsusp.run.simulation import Simulation


def ellipse(center, axes, angle=0.0):
    return {"shape": "ellipse", "center": list(center), "axes": list(axes), "angle": angle}


def rows(P, comm):
    return list(Simulation(P, comm).rows())


@pytest.mark.mpi
def test_aspect_ratio_one_is_the_disk(comm):
    """An ellipse of a = b (turned by 0.7) gives the time series of the disk to 1e-10, off
    the centre and across the sides, in the Oldroyd-B fluid; its angle is the disk's + 0.7."""
    base = Parameters.of(n=10, dt=0.02, strain=0.3, we=0.5, output="/dev/null")
    disk = rows(base.replace(disks=[[0.05, 0.93, 0.18]]), comm)
    ell = rows(base.replace(bodies=[ellipse((0.05, 0.93), (0.18, 0.18), 0.7)]), comm)
    assert len(disk) == len(ell) == 16
    for a, b in zip(disk, ell):
        for k, v in a.items():
            if k == "angle_0":
                assert abs(b[k] - v - 0.7) < 1e-10
            elif np.isfinite(v):
                assert abs(b[k] - v) <= 1e-10 * max(1.0, abs(v)), k
    assert disk[-1]["angle_0"] < -0.1 and abs(disk[-1]["x_0"] - 0.05) > 1e-3   # it moved


@pytest.mark.mpi
def test_resume_equals_uninterrupted(shared_tmp, comm):
    """An ellipse crossing the sides, stopped half-way and resumed: the time series of the
    run that went through, bitwise serially (to 1e-12 under MPI), the angle included."""
    P = Parameters.of(n=10, dt=0.02, strain=0.2, we=0.5, checkpoint_every=5,
                      bodies=[ellipse((0.1, 0.95), (0.25, 0.08), 0.4)],
                      output=str(shared_tmp / "whole"))
    Runner(Simulation(P, comm)).run(progress=False)
    half = P.replace(output=str(shared_tmp / "half"), strain=0.1)
    Runner(Simulation(half, comm)).run(progress=False)
    sim = Simulation(half.replace(strain=0.2), comm)
    Runner(sim).run(progress=False, resume=True)
    (head, a), (_, b) = table(shared_tmp / "whole"), table(shared_tmp / "half")
    assert a.shape == b.shape == (11, len(head)) and "angle_0" in head
    if comm.size == 1:
        assert np.array_equal(a, b, equal_nan=True)
    else:
        assert np.nanmax(np.abs(a - b)) <= 1e-12 * np.nanmax(np.abs(a))
    assert Parameters.from_file(shared_tmp / "half" / "parameters.json") == \
        half.replace(strain=0.2)


def test_jeffery_closed_form_and_period():
    """Jeffery's closed form (fdsusp.post.orbits) solves Jeffery's equation (against scipy's
    integrator, from three starts), its half turns come T_J/2 apart, and :func:`period` reads
    T_J back."""
    from scipy.integrate import solve_ivp

    a, b, rate = 0.3, 0.1, 2.0
    TJ = orbits.jeffery_period(a, b, rate)
    t = np.linspace(0, 1.3 * TJ, 4001)
    for phi0 in (0.0, 1.0, -2.0):
        ode = solve_ivp(lambda _, p: -rate * (a**2 * np.sin(p)**2 + b**2 * np.cos(p)**2)
                        / (a**2 + b**2), (0, t[-1]), [phi0], t_eval=t, rtol=1e-11, atol=1e-12)
        phi = orbits.jeffery(t, a, b, phi0, rate)
        assert np.abs(phi - ode.y[0]).max() < 1e-8
        assert np.diff(orbits.half_turns(t, phi)) == pytest.approx([TJ / 2] * 1, rel=1e-6)
        assert orbits.period(t, phi) == pytest.approx(TJ, rel=1e-6)


def orbit(comm, n, L, points, center=None, strain=None, a=0.1, b=0.05, dt=0.05):
    """t and phi of a Newtonian ellipse from phi = 0 over a whole Jeffery period (or
    ``strain``), at the centre of an L x L cell (or ``center``)."""
    steps = round((strain or 2 * np.pi * (a / b + b / a)) / dt)
    P = Parameters.of(n=n, L=L, H=L, dt=dt, strain=steps * dt, newtonian=True, points=points,
                      output="/dev/null", bodies=[ellipse(center or (L / 2, L / 2), (a, b))])
    r = rows(P, comm)
    return np.array([x["time"] for x in r]), np.array([x["angle_0"] for x in r])


def test_jeffery_orbit(comm):
    """Newtonian, a/L = 0.1, aspect ratio 2 (n = 30, 32 points): the period from the angle
    within 1 % of T_J = 2 pi (a/b + b/a); phi(t) against Jeffery's closed form over the whole
    period within 0.1 rad, and within 0.02 rad on the time scaled by the measured period (the
    shape of the orbit). Measured: T/T_J - 1 = -0.84 %, 0.079 rad and 0.0097 rad; the period
    error falls with h as about h^0.5 (-1.34 %, -0.84 %, -0.50 % at n = 15, 30, 60 with about
    one point per element), the confinement adds < 0.2 % (:func:`test_cell_size`)."""
    t, phi = orbit(comm, 30, 1.0, 32)
    T, TJ = orbits.period(t, phi), orbits.jeffery_period(0.1, 0.05)
    err = np.abs(phi - orbits.jeffery(t, 0.1, 0.05)).max()
    shape = np.abs(phi - orbits.jeffery(t * TJ / T, 0.1, 0.05)).max()
    print(f"T/T_J - 1 = {T / TJ - 1:.4e}, max |phi - phi_J| = {err:.3e}, scaled {shape:.3e}")
    assert len(orbits.half_turns(t, phi)) == 2 and abs(T / TJ - 1) < 0.01
    assert err < 0.1 and shape < 0.02


@pytest.mark.mpi
def test_orbit_across_the_sliding_boundary(comm):
    """An ellipse whose centre starts at (0.03, 0.97), crossing all four sides, turns as one at
    the centre of the cell (Lees-Edwards invariance) to the discretisation error, which the
    difference between n = 20 and n = 30 at the centre sets."""
    kw = dict(strain=4.0, a=0.15, b=0.06, dt=0.04)
    _, far = orbit(comm, 20, 1.0, 24, center=(0.03, 0.97), **kw)
    _, mid = orbit(comm, 20, 1.0, 24, **kw)
    _, fine = orbit(comm, 30, 1.0, 36, **kw)
    scale = np.abs(mid - fine).max()
    print(f"max |far - centre| = {np.abs(far - mid).max():.3e}, n = 20 vs 30: {scale:.3e}")
    assert mid[-1] < -1.0 and np.abs(far - mid).max() < scale


@pytest.mark.slow
@pytest.mark.serial          # a study of the cell size; an orbit on 2 ranks: test_orbit_across_*
def test_cell_size(comm):
    """The same ellipse on the same local mesh (h = 1/30, 32 points) in cells L = 1 and 2
    (a/L = 0.1, 0.05): the periods differ by less than 0.2 % of T_J, so a/L = 0.1 is dilute
    to well within the 1 % of :func:`test_jeffery_orbit` and the error left there is the
    mesh's. Measured (half periods): -0.81 % at L = 1, -0.92 % at L = 2."""
    TJ = orbits.jeffery_period(0.1, 0.05)
    err = [orbits.period(*orbit(comm, n, L, 32, strain=0.55 * TJ)) / TJ - 1
           for n, L in ((30, 1.0), (60, 2.0))]
    print(f"T/T_J - 1 at a/L = 0.1, 0.05: {err}")
    assert max(abs(e) for e in err) < 0.01 and abs(err[0] - err[1]) < 0.002


@pytest.mark.mpi
def test_overlap_of_two_ellipses_names_them(comm, shared_tmp):
    """Two nearly touching ellipses (gap 0.006) on a coarse mesh with a large step come to
    overlap in the shear (as the disks of test_particle_demo): the run stops with an overlap
    of the bodies named by their shapes, after the first step."""
    from fdsusp.model.bodies import OverlapError

    P = Parameters.of(n=8, dt=0.1, strain=5.0, newtonian=True, output=str(shared_tmp / "o"),
                      bodies=[ellipse((0.3, 0.52), (0.1, 0.08)),
                              ellipse((0.5, 0.48), (0.1, 0.08))])
    with pytest.raises(OverlapError, match=r"bodies 0 \(ellipse\) and 1 \(ellipse\) "
                                           r"overlap at strain .* \(step (\d+),") as err:
        for _ in Simulation(P, comm).rows():
            pass
    assert int(str(err.value).split("(step ")[1].split(",")[0]) > 1


def test_orbit_analysis_of_jeffery_and_of_a_settling_angle():
    """The reading of an angle series (fdsusp.post.orbits.orbit): on Jeffery's closed form the
    period is T_J and the time near the flow direction is the closed-form fraction (counted
    here on a fine grid of the orbit); an angle that relaxes to a constant is settled there."""
    a, b, near = 0.2, 0.05, np.pi / 8
    TJ = orbits.jeffery_period(a, b)
    t = np.linspace(0, 2.5 * TJ, 20001)
    o = orbits.orbit(t, orbits.jeffery(t, a, b), TJ, near)
    assert abs(o["T"] / TJ - 1) < 1e-4 and not o["settled"] and o["turns"] == 5
    fine = np.linspace(0, TJ / 2, 200001)
    wrapped = (orbits.jeffery(fine, a, b) + np.pi / 2) % np.pi - np.pi / 2
    assert abs(orbits.jeffery_near(a / b, near) - np.mean(np.abs(wrapped) < near)) < 1e-4
    assert abs(o["near"] - orbits.jeffery_near(a / b, near)) < 1e-3
    settle = -0.3 + 0.5 * np.exp(-t / 5)
    s = orbits.orbit(t, settle, TJ, near)
    assert s["settled"] and s["turns"] == 0 and abs(s["final_angle"] + 0.3) < 1e-6


@pytest.mark.serial                  # starts the demo itself
def test_orbit_study_runs_and_skips_done_cases(python, tmp_path):
    """The study at a tiny size (Newtonian, n = 8): orbits.csv with T/T_0 = 1 for the
    Newtonian case, T/T_J near 1 (the coarse mesh's error), the figures; a rerun runs
    nothing (the time series is left as it was)."""
    import csv

    from support import ROOT, run

    args = ["--n", "8", "--dt", "0.04", "--ratios", "2", "--we-list", "0", "--periods", "1.1",
            "--output", str(tmp_path / "o")]
    r = run(python, *args, demo=ROOT / "demos" / "ellipse_orbits.py")
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "o" / "orbits.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert float(row["T_over_T0"]) == 1.0 and abs(float(row["T_over_TJ"]) - 1) < 0.1
    for png in ("orbits.png", "angles.png"):
        assert (tmp_path / "o" / png).read_bytes()[:4] == b"\x89PNG"
    series = (tmp_path / "o" / "ar2_We0" / "timeseries.csv").read_bytes()
    r = run(python, *args, demo=ROOT / "demos" / "ellipse_orbits.py")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "o" / "ar2_We0" / "timeseries.csv").read_bytes() == series


@pytest.mark.serial                  # starts the demo itself
def test_orbit_study_stopped_and_resumed(python, tmp_path):
    """Ctrl-C while a case of the study runs: exit 5 saying so, no traceback, a checkpoint
    (was a KeyboardInterrupt traceback, and SIGTERM left none); the same command again ends
    the study, its case's time series byte for byte that of the study run through."""
    import signal
    import subprocess
    import sys
    import time

    from support import ROOT, run

    demo = ROOT / "demos" / "ellipse_orbits.py"
    args = ["--n", "8", "--dt", "0.04", "--ratios", "2", "--we-list", "0", "--periods", "1.1"]
    whole = run(python, *args, "--output", str(tmp_path / "whole"), demo=demo)
    assert whole.returncode == 0, whole.stderr
    out = tmp_path / "o"
    p = subprocess.Popen([sys.executable, str(demo), *args, "--output", str(out)], cwd=ROOT,
                         text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    series = out / "ar2_We0" / "timeseries.csv"
    t0 = time.time()
    while not (series.exists() and len(series.read_text().splitlines()) > 20):
        assert time.time() - t0 < 300 and p.poll() is None, p.communicate()
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    _, stderr = p.communicate(timeout=300)
    assert p.returncode == 5 and "stopped by SIGINT" in stderr and "Traceback" not in stderr
    assert (out / "ar2_We0" / "checkpoint" / "checkpoint.json").exists()
    assert not (out / "orbits.csv").exists()
    r = run(python, *args, "--output", str(out), demo=demo)
    assert r.returncode == 0, r.stderr
    assert series.read_bytes() == (tmp_path / "whole" / "ar2_We0" / "timeseries.csv").read_bytes()


@pytest.mark.serial                  # runs the demo in this process, cases one after another
def test_orbit_study_goes_on_past_a_case_that_blows_up(tmp_path, monkeypatch, capsys):
    """A case that blows up is left out of orbits.csv, the other cases run and are written,
    and the study ends with the blow-up's exit code 4 (it used to end at the first)."""
    import csv
    import importlib.util

    from support import ROOT

    import fdsusp

    spec = importlib.util.spec_from_file_location("ellipse_orbits",
                                                  ROOT / "demos" / "ellipse_orbits.py")
    demo = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(demo)
    run = demo.run

    def blow_up_at_we_1(P, comm, stop):
        if P.fluid.we == 1.0:
            raise fdsusp.BlowUpError("injected")
        return run(P, comm, stop)

    monkeypatch.setattr(demo, "run", blow_up_at_we_1)
    out = tmp_path / "o"
    code = demo.main(["--n", "8", "--dt", "0.04", "--ratios", "2", "--we-list", "1", "0",
                      "--periods", "1.1", "--output", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 4, err
    assert "a/b = 2, We = 1: injected" in err and "a/b = 2, We = 1 is not in them" in err
    with open(out / "orbits.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert float(row["we"]) == 0 and float(row["T_over_T0"]) == 1.0
