"""Steady rheology of one centred disk (paper, section 4.1.3) against the dilute limits, and
demos/steady_rheology.py as a user runs it: its files, the sweep serially, in jobs and in MPI
groups, a stopped sweep resumed, refused input."""

import contextlib
import csv
import io
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from support import ROOT
from support import demo as load_demo

from fdsusp.parameters import Parameters
from fdsusp.post.average import period_means, summary
from fdsusp.run.simulation import Simulation

DEMO = ROOT / "demos" / "steady_rheology.py"
demo = load_demo("steady_rheology")

# a small sweep: n = 8 (dt = 1/16, 2 stress substeps), two radii, one We and the Newtonian fluid
SMALL = ["--n", "8", "--radii", "0.15", "0.25", "--we", "0.25", "--newtonian",
         "--max-strain", "10", "--no-progress"]
NAMES = ["r0.15_We0.25", "r0.15_newtonian", "r0.25_We0.25", "r0.25_newtonian"]


def period_mean_series(comm, periods, columns, **kw):
    """Means over each whole period of a centred disk's run (no files written)."""
    P = Parameters.of(output=os.devnull, strain=float(periods), **kw)
    rows = list(Simulation(P, comm).rows())
    s = np.array([r["strain"] for r in rows])
    return {c: period_means(s, [r[c] for r in rows], 1.0) for c in columns}


# --- the oracles of section 4.1.3 ----------------------------------------------------------

def test_newtonian_einstein_limit_and_zero_normal_stress(comm):
    """Newtonian, small disks: <eta_r> -> 1 + 2 phi (2-D Einstein) as phi -> 0, and the
    period mean of N1 vanishes (the mirror symmetry N1(s) = -N1(1 - s)).

    Measured (eta_r - 1) / (2 phi) at r = 0.075, 0.1: 1.17, 1.08 (n = 16); 1.07, 1.05
    (n = 32); 1.02, 1.02 (n = 48); its excess over 1 falls with the mesh toward the O(phi)
    term. One period each: the Newtonian response has no memory.
    """
    for r in (0.075, 0.1):
        phi = math.pi * r**2
        excess = []
        for n in (24, 48):
            m = period_mean_series(comm, 1, ["eta_r", "N1"], n=n, dt=0.05, newtonian=True,
                                   disks=[[0.5, 0.5, r]])
            excess.append((m["eta_r"].mean[0] - 1) / (2 * phi) - 1)
            N1 = m["N1"]
            assert abs(N1.mean[0]) < 1e-6 * (N1.max[0] - N1.min[0])
        assert abs(excess[1]) < 0.05, excess                # within 5 % of 2 phi
        assert abs(excess[1]) < abs(excess[0]), excess       # and closer on the finer mesh


def test_small_we_departs_from_newtonian_as_we_squared(comm):
    """We -> 0: <omega> and <eta_r> tend to the Newtonian values, the departure even in We
    (the flow reversed is the mirror image), so O(We^2): it falls about 4 times when We
    halves.

    Measured (r = 0.2, n = 16, dt = 1/160): omega/(-rate) departs by 1.49e-3, 3.65e-4,
    8.0e-5 at We = 0.1, 0.05, 0.025 (ratios 4.1, 4.5). eta_r departs by 5.25e-3, 4.95e-3,
    4.96e-3: a We-independent 5e-3, the difference between the DQ1 polymer stress at
    We -> 0 and the Newtonian discretisation (it falls 3.5 times from n = 16 to 32), plus a
    We^2 part that has fallen below the time-step error by We = 0.025.
    """
    # dt = lam/4 at We = 0.025 is over the disks' coupling limit lam/8 (taken at the Courant
    # limit 0.125); at a Courant number of 0.075 up to 0.3 lam ran stably, and this one has
    # 0.05 (benchmarks/dt_relaxation.py)
    kw = dict(n=16, dt=0.00625, disks=[[0.5, 0.5, 0.2]], allow_large_dt=True)
    cols = ["eta_r", "omega_0"]
    newt = period_mean_series(comm, 2, cols, newtonian=True, **kw)
    d = {c: [] for c in cols}
    for we in (0.1, 0.05, 0.025):
        m = period_mean_series(comm, 2, cols, we=we, **kw)
        for c in cols:
            d[c].append(m[c].mean[-1] - newt[c].mean[-1])   # the second, steady period
    w = np.abs(d["omega_0"])
    assert 3 < w[0] / w[1] < 6 and 3 < w[1] / w[2] < 6, w
    e = d["eta_r"]
    assert max(np.abs(e)) < 0.01                             # the discretisation level
    assert abs(e[1] - e[2]) < abs(e[0] - e[1]) / 3, e        # the We-dependent part


def test_dilute_psi1_tends_to_the_fluid(comm):
    """Small phi: <Psi1r> -> 1, the particle-free Oldroyd-B value, its excess O(phi)
    (about 2 phi, the second-order-fluid limit 1 + 2 phi of Patankar and Hu).

    Measured (We = 0.25, n = 16): Psi1r = 1.0179, 1.0698 at r = 0.05, 0.1.
    """
    excess = {}
    for r in (0.05, 0.1):
        m = period_mean_series(comm, 5, ["psi1_r"], n=16, dt=1 / 64, we=0.25,
                               disks=[[0.5, 0.5, r]])["psi1_r"].mean
        assert abs(m[-1] - m[-2]) < 1e-3 * m[-1]             # steady
        excess[r] = m[-1] - 1
    assert 0 < excess[0.05] < 0.03
    assert 2.5 < excess[0.1] / excess[0.05] < 5.5            # phi ratio 4
    assert 0.5 < excess[0.1] / (2 * math.pi * 0.1**2) < 1.5


# --- the demo ------------------------------------------------------------------------------

def call(*args):
    """demos/steady_rheology.py's main in this process: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = demo.main([str(a) for a in args])
        except SystemExit as e:                              # argparse
            code = e.code
    return code, out.getvalue(), err.getvalue()


def steady_csv(folder):
    with open(folder / "steady.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return {r["case"]: r for r in rows}


def same_tables(a, b, tol=1e-8):
    """Two steady.csv tables agree: every number but the seconds to tol relative."""
    assert set(a) == set(b)
    for case in a:
        for k, v in a[case].items():
            if k == "seconds":
                continue
            w = b[case][k]
            try:
                x, y = float(v), float(w)
            except ValueError:
                assert v == w, (case, k)
                continue
            assert (math.isnan(x) and math.isnan(y)) or abs(x - y) <= tol * max(1, abs(x)), \
                (case, k, x, y)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The small sweep, serially in this process (rank 0's folder under MPI)."""
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    out = comm.bcast(str(tmp_path_factory.mktemp("reference") / "sweep"), root=0)
    code, stdout, stderr = call(*SMALL, "--output", out)
    assert code == 0, stderr
    return comm.bcast(out, root=0), stdout


@pytest.mark.mpi
def test_outputs(reference, comm):
    from pathlib import Path

    out, stdout = Path(reference[0]), reference[1]
    if comm.rank == 0:
        for name in NAMES:                                   # a line per case
            assert f"{name}: " in stdout and " periods, converged" in stdout
    table = steady_csv(out)
    assert list(next(iter(table.values()))) == demo.HEAD
    assert sorted(table) == NAMES
    for name, row in table.items():
        r = float(row["r"])
        assert float(row["phi"]) == pytest.approx(math.pi * r * r)
        assert row["status"] == "converged" and row["converged"] == "True"
        assert int(row["periods"]) >= 2 and float(row["change"]) <= 1e-3
        assert float(row["strain_to"]) == float(row["periods"])
        assert row["n"] == "8" and float(row["dt"]) == 1 / 16
        for q in demo.RESPONSES:
            lo, mid, hi = (float(row[f"{q}_{s}"]) for s in ("min", "mean", "max"))
            assert lo <= mid <= hi or (name.endswith("newtonian") and q == "psi1_r")
        if name.endswith("newtonian"):
            assert row["law"] == "newtonian" and math.isnan(float(row["We"]))
            assert math.isnan(float(row["psi1_r_mean"])) and row["periods"] == "2"
        else:
            psi, eta = float(row["psi1_r_mean"]), float(row["eta_r_mean"])
            assert float(row["beta"]) == pytest.approx(psi / eta**2)
            assert float(row["psi1_eta"]) == pytest.approx(psi / eta)
        # the case folder, as the single-particle demo writes it, read by fdsusp.post.average
        case = out / name
        for f in ("timeseries.csv", "parameters.json", "fields.xdmf", "steady.json",
                  "eta_r.png", "omega.png"):
            assert (case / f).exists(), (name, f)
        res = summary(case, float(row["strain_from"]))
        assert res["periods"]["eta_r"]["mean"][0] == pytest.approx(float(row["eta_r_mean"]),
                                                                   rel=1e-11)
        assert -res["periods"]["omega_0"]["mean"][0] == pytest.approx(
            float(row["omega_mean"]), rel=1e-11)
    for png in ("fig5_r0.25", "fig6_We0.25", "fig7a_eta_r", "fig7b_psi1_r",
                "fig8_psi1_over_eta", "fig9_n1_sigma12", "fig10_beta", "fig11_omega"):
        assert (out / f"{png}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png


@pytest.mark.mpi
def test_rerun_skips_and_refuses_other_parameters(reference, comm, shared_tmp):
    """Rerunning the same sweep runs nothing and writes the same table; other parameters
    into the same folder are refused (nothing run), and --overwrite redoes a case, the
    cases done before that its grid lacks kept in steady.csv."""
    import shutil
    from pathlib import Path

    out = shared_tmp / "copy"
    if comm.rank == 0:
        shutil.copytree(reference[0], out)
    comm.barrier()
    t0 = time.perf_counter()
    code, stdout, stderr = call(*SMALL, "--output", out)
    assert code == 0, stderr
    assert time.perf_counter() - t0 < 30
    if comm.rank == 0:
        assert "4 of 4 cases done before (skipped)" in stdout and " periods," not in stdout
    same_tables(steady_csv(Path(reference[0])), steady_csv(out), tol=0)
    code, _, stderr = call(*SMALL, "--output", out, "--points", "12")
    assert code == 2
    if comm.rank == 0:
        assert "holds a run of other parameters (points)" in stderr and "--overwrite" in stderr
    code, stdout, stderr = call("--n", "8", "--radii", "0.15", "--newtonian", "--max-strain",
                                "4", "--no-progress", "--output", out, "--overwrite")
    assert code == 0, stderr
    if comm.rank == 0:
        assert "r0.15_newtonian: 2 periods, converged" in stdout
        assert "(and 3 done before, kept)" in stdout
    table = steady_csv(out)                              # a subset rerun adds, never drops
    assert sorted(table) == NAMES and table["r0.15_newtonian"]["periods"] == "2"
    same_tables({k: v for k, v in steady_csv(Path(reference[0])).items()
                 if k != "r0.15_newtonian"},
                {k: v for k, v in table.items() if k != "r0.15_newtonian"}, tol=0)


def test_default_dt():
    """The macro step (issue 30): Courant number 0.25 (|u|max = 1/2; the stress in auto
    substeps of 0.125), dt <= 3 lam/8, whole steps per period."""
    assert 1 / demo.default_dt(25, 0.05) == 54                  # 3 lam/8 = 1/53.3
    assert demo.default_dt(25, 0.1) == demo.default_dt(25, None) == 0.02
    assert demo.default_dt(50, 0.05) == 0.01
    assert demo.default_dt(8, 0.25) == 1 / 16
    assert 1 / demo.default_dt(30, 0.3) == 60                   # 1/60 <= 1/60, whole


def run(*args, mpi=0, **kw):
    cmd = [sys.executable, str(DEMO), *map(str, args)]
    if mpi:
        cmd = ["mpirun", "-n", str(mpi), "--oversubscribe", *cmd]
    env = {**os.environ, "OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env,
                          timeout=600, **kw)


@pytest.mark.serial
def test_jobs_and_mpi_groups_equal_serial(reference, tmp_path):
    """The same sweep in two worker processes (--jobs 2), in two MPI groups of one rank and
    in one group of two ranks gives the serial steady.csv (to 1e-8)."""
    from pathlib import Path

    ref = steady_csv(Path(reference[0]))
    for name, extra, mpi in [("jobs", ["--jobs", "2"], 0),
                             ("groups", ["--ranks-per-case", "1"], 2),
                             ("shared", ["--ranks-per-case", "2"], 2)]:
        out = tmp_path / name
        r = run(*SMALL, *extra, "--output", out, mpi=mpi)
        assert r.returncode == 0, (name, r.stderr)
        for case in NAMES:
            assert f"{case}: " in r.stdout, (name, r.stdout)
        assert {"jobs": "2 jobs", "groups": "2 group(s) of 1 rank(s)",
                "shared": "1 group(s) of 2 rank(s)"}[name] in r.stdout
        same_tables(ref, steady_csv(out))
    assert (tmp_path / "jobs" / "logs" / "worker1.log").is_file()


@pytest.mark.serial
def test_second_sweep_into_a_folder_in_use_refused(tmp_path):
    """While a sweep runs in a folder, a second one into it is refused (exit 2, the first's
    pid named), and the first goes on."""
    out = tmp_path / "sweep"
    p = subprocess.Popen([sys.executable, str(DEMO), *SMALL, "--output", str(out)], cwd=ROOT,
                         text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        t0 = time.time()
        while not (out / ".sweep-queue.lock").is_file() or \
                not (out / ".sweep-queue.lock").read_text():
            assert time.time() - t0 < 120 and p.poll() is None, p.communicate()
            time.sleep(0.02)
        code, _, err = call(*SMALL, "--output", out)
        assert code == 2 and f"in use by another sweep (pid {p.pid})" in err, err
        assert p.poll() is None
    finally:
        p.send_signal(signal.SIGTERM)
        p.communicate(timeout=120)
    assert p.returncode == 5


@pytest.mark.serial
def test_jobs_refused_under_mpi(tmp_path):
    r = run(*SMALL, "--jobs", "2", "--output", tmp_path / "never", mpi=2)
    assert r.returncode == 2 and "--jobs 2 under mpirun" in r.stderr
    assert not (tmp_path / "never").exists()


@pytest.mark.serial
def test_stopped_sweep_resumes(reference, tmp_path):
    """Ctrl-C after the first case is done: exit 5, that case recorded; the same command
    again runs only the others (the stopped one from its checkpoint), and the table is the
    uninterrupted sweep's."""
    from pathlib import Path

    out = tmp_path / "sweep"
    p = subprocess.Popen([sys.executable, str(DEMO), *SMALL, "--output", str(out)], cwd=ROOT,
                         text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    t0 = time.time()
    while not list(out.glob("*/steady.json")):
        assert time.time() - t0 < 120 and p.poll() is None, p.communicate()
        time.sleep(0.02)
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == 5, stderr
    assert "Traceback" not in stderr
    first = [d.name for d in out.iterdir() if (d / "steady.json").exists()]
    assert len(first) >= 1 and "rerun the same command" in stderr
    left = [n for n in NAMES if n not in first]
    assert left, "the sweep ended before the stop"
    assert f"{len(first)} of 4 cases done" in stdout
    stamps = {n: (out / n / "steady.json").stat().st_mtime_ns for n in first}
    r = run(*SMALL, "--output", out)
    assert r.returncode == 0, r.stderr
    ran = [line.split(":")[0] for line in r.stdout.splitlines() if " periods, " in line]
    assert sorted(ran) == sorted(left), r.stdout
    for n in first:
        assert (out / n / "steady.json").stat().st_mtime_ns == stamps[n]
    same_tables(steady_csv(Path(reference[0])), steady_csv(out))


def test_paper_checks_of_a_known_table():
    """paper_checks on a table built from the second-order fluid: eta_r = 1 + 2 phi,
    Psi1r = 1 + 2 phi (so beta = 1 / (1 + 2 phi) exactly), a spin 0.5 (Newtonian) and
    0.3 at the largest We: Einstein 1, Psi1r -> 1 + 2 phi_min, slopes 2, beta within 0 %,
    a 40 % spin reduction."""
    rows = []
    for r in (0.1, 0.2):
        phi = math.pi * r**2
        base = dict(r=r, phi=phi, eta_s=0.5, eta_p=0.5, status="converged", converged=True,
                    eta_r_mean=1 + 2 * phi)
        rows.append(dict(base, law="newtonian", We=math.nan, omega_mean=0.5,
                         psi1_r_mean=math.nan, beta=math.nan))
        for we in (0.5, 1.0, 2.0):
            rows.append(dict(base, law="oldroyd_b", We=we, psi1_r_mean=1 + 2 * phi,
                             beta=1 / (1 + 2 * phi), omega_mean=0.3 if we == 2.0 else 0.4))
    rows.append(dict(rows[-1], case="r0.2_We4", We=4.0, status="blow-up", converged=False,
                     psi1_r_mean=100.0, beta=100.0))       # left out
    lines = demo.paper_checks(rows)
    text = "\n".join(lines)
    assert "(eta_r - 1) / (2 phi) = 1.0000" in text
    assert f"Psi1r at phi = {math.pi * 0.01:.4f}: {1 + 2 * math.pi * 0.01:.4f}" in text
    assert "slopes of log N1 vs log sigma12: 2.000 to 2.000 over 2 phi" in text
    assert "beta within 0.0 %" in text
    assert "spin reduction at We = 2: 40 % (phi 0.031), 40 % (phi 0.126)" in text
    assert lines[-1] == "left out (not converged): r0.2_We4 (blow-up)"
