"""The log-conformation formulation (``--formulation log``, forms/log_conformation.py).

Oracles: numpy's eigh and scipy's expm/logm for the closed-form 2x2 decomposition; the
homogeneous start-up ODE integrated by scipy (tests/test_laws.py) with its dt^2 rate; the
stress formulation, which solves the same problem (one disk: the two agree to the mesh error);
serial = mpirun -n 2; a resumed run = the uninterrupted one.
"""

from mpi4py import MPI

import numpy as np
import pytest
import scipy.linalg as sla
import ufl
from dolfinx import fem, mesh
from test_laws import CASES

from fdsusp.app import verify
from fdsusp.fem import compat
from fdsusp.laws.formfiles import load
from fdsusp.parameters import Parameters
from fdsusp.run.runner import Runner
from fdsusp.run.simulation import Simulation

LC = load("log_conformation")


def _closed_form(Psi: np.ndarray, L: np.ndarray):
    """exp(Psi) and Omega Psi - Psi Omega + 2 B of the UFL forms, evaluated at a point of a
    one-cell mesh, with the velocity u = L x."""
    msh = mesh.create_unit_square(MPI.COMM_SELF, 1, 1, mesh.CellType.quadrilateral)
    P, G = fem.Constant(msh, Psi), fem.Constant(msh, L)
    u = ufl.dot(G, ufl.SpatialCoordinate(msh))
    at = (np.array([[0.5, 0.5]]), msh, np.array([0]))
    return (compat.evaluate(LC.exp_sym(P), *at).reshape(2, 2),
            compat.evaluate(LC.rotation_stretch(P, u), *at).reshape(2, 2))


def _by_eigenvectors(Psi, L):
    """Omega Psi - Psi Omega + 2 B by the decomposition grad u = Omega + B + N A^-1 in A's
    eigenbasis (Fattal & Kupferman 2004)."""
    mu, R = np.linalg.eigh(Psi)
    lam = np.exp(mu)
    M = R.T @ L @ R
    B = R @ np.diag(np.diag(M)) @ R.T
    om = (lam[1] * M[0, 1] + lam[0] * M[1, 0]) / (lam[1] - lam[0])
    Om = R @ np.array([[0.0, om], [-om, 0.0]]) @ R.T
    return Om @ Psi - Psi @ Om + 2 * B


def _by_logm(Psi, L, h=1e-5):
    """d/dt log A along dA/dt = L A + A L^T (the convected part alone), by central
    differences of scipy's logm."""
    A = sla.expm(Psi)
    dA = L @ A + A @ L.T
    return np.real(sla.logm(A + h * dA) - sla.logm(A - h * dA)) / (2 * h)


def _spd(rng, gap, center=0.0):
    """A symmetric Psi with eigenvalues center +- gap/2 in a random basis."""
    t = rng.uniform(0, np.pi)
    R = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    return R @ np.diag([center - gap / 2, center + gap / 2]) @ R.T


def test_closed_form_against_numpy():
    """Random and nearly degenerate Psi (eigenvalue gaps from 3 down to 1e-12, and 0):
    exp(Psi) = expm to 1e-13 relative; the rotation-stretch term = the eigenvector
    decomposition to 1e-11 (where the gap leaves that well conditioned, >= 1e-3) and = the
    derivative of logm to 1e-7 (everywhere); at a zero gap it is 2D exactly."""
    rng = np.random.default_rng(2004)
    for gap in (3.0, 1.0, 0.1, 1e-3, 1e-5, 1e-8, 1e-12, 0.0):
        for _ in range(3):
            Psi, L = _spd(rng, gap, rng.normal()), rng.normal(size=(2, 2))
            A, R = _closed_form(Psi, L)
            assert np.abs(A - sla.expm(Psi)).max() <= 1e-13 * np.abs(A).max()
            scale = np.abs(L).max()
            assert np.abs(R - _by_logm(Psi, L)).max() <= 1e-7 * scale, gap
            if gap >= 1e-3:
                assert np.abs(R - _by_eigenvectors(Psi, L)).max() <= 1e-11 * scale, gap
            if gap == 0.0:
                assert np.abs(R - (L + L.T)).max() <= 1e-14 * scale


def _ode_error(law, we, dt, tmp_path, comm, strain=1.0):
    params, make = CASES[law]
    P = Parameters.of(n=2, we=we, dt=dt, strain=strain, law=law, law_params=params,
                      formulation="log", output=str(tmp_path))
    t, s12, n1 = (np.array(v) for v in verify.startup(P, comm))
    e12, en1 = verify.homogeneous_ode(make(P), P, t)
    scale = max(np.abs(e12).max(), np.abs(en1).max())
    return max(np.abs(s12 - e12).max(), np.abs(n1 - en1).max()) / scale


@pytest.mark.parametrize("we", [0.5, 2.0, 10.0])
@pytest.mark.parametrize("law", ["oldroyd_b", "giesekus", "fene_p"])
def test_startup_against_ode(law, we, tmp_path, comm):
    """Particle-free start-up shear in the log formulation: sigma12 and N1 against the ODE
    of tau (FENE-P: of its conformation, L2 = 10), at all steps to strain 1 (dt = 0.02: an
    AB2 error of a few 1e-4), and second order in dt (0.04, 0.02, 0.01)."""
    errors = [_ode_error(law, we, dt, tmp_path, comm) for dt in (0.04, 0.02, 0.01)]
    rates = np.log2(np.array(errors[:-1]) / errors[1:])
    print(f"{law}, We = {we}: errors {errors}, rates {rates}")
    assert errors[1] < 2e-3
    assert (rates > 1.8).all() and (rates < 2.2).all()


def test_law_without_conformation_source_refused(tmp_path):
    """The log formulation needs the law's conformation equation: refused for a law without
    it (PTT, whose Gordon-Schowalter derivative is not upper convected), naming the hook."""
    P = Parameters.of(law="ptt_linear", formulation="log", output=str(tmp_path))
    with pytest.raises(ValueError, match="conformation_source"):
        P.check()
    with pytest.raises(ValueError, match="formulation = 'tensor'"):
        Parameters.of(formulation="tensor").check()


def _one_disk(n, formulation, output, strain=1.0):
    return Parameters.of(n=n, dt=0.25 / n, strain=strain, we=0.5,
                         disks=[[0.5, 0.5, 0.2]], formulation=formulation, output=str(output))


@pytest.mark.slow
@pytest.mark.serial           # a mesh study; serial = mpirun -n 2: tests/test_demos.py
def test_one_disk_log_and_stress_agree_to_the_mesh_error(comm, shared_tmp):
    """One disk at We = 0.5 to strain 1: the log and stress formulations, two consistent
    discretisations of one problem, differ by less than 0.3 % of eta_r, Psi1r and the spin,
    and by less on the finer mesh (n = 12, 24; measured at n = 48 too: 5e-4, 9e-4, 7e-5);
    A stays positive definite in the log run."""
    diffs = []
    for n in (12, 24):
        rows = {f: list(Simulation(_one_disk(n, f, shared_tmp / f"{f}{n}"), comm).rows())
                for f in ("stress", "log")}
        diffs.append([max(abs(a[c] - b[c]) for a, b in zip(rows["stress"], rows["log"]))
                      for c in ("eta_r", "psi1_r", "omega_0")])
        assert min(r["A_min"] for r in rows["log"]) > 0
    print(f"max |log - stress| of eta_r, Psi1r, omega at n = 12, 24: {diffs}")
    assert all(d < 3e-3 for d in diffs[0])
    assert all(fine < coarse for coarse, fine in zip(*diffs))


@pytest.mark.slow
@pytest.mark.serial           # 1,500 steps at n = 25
def test_log_runs_past_the_stress_blow_up(comm, shared_tmp):
    """One disk r = 0.4 (phi = 0.503) at We = 2.5, n = 25, dt = 0.01: the stress formulation
    loses the definiteness of A from strain 0.43 and blows up at strain 7.27 (measured); the
    log formulation runs past 7.3 with A positive definite at every step."""
    def run(formulation, strain):
        P = Parameters.of(n=25, dt=0.01, strain=strain, we=2.5, disks=[[0.5, 0.5, 0.4]],
                          formulation=formulation, output=str(shared_tmp / formulation))
        return Simulation(P, comm).rows()

    from fdsusp.run.checks import BlowUpError

    with pytest.raises(BlowUpError, match=r"blow-up at step 7[0-4]\d \(strain"):
        for _ in run("stress", 7.5):
            pass
    assert min(r["A_min"] for r in run("log", 7.5)) > 0


@pytest.mark.mpi
def test_resume_equals_uninterrupted(comm, shared_tmp):
    """A log run stopped half-way at its checkpoint and resumed gives the uninterrupted time
    series: bitwise serially, 1e-12 under MPI."""
    P = _one_disk(8, "log", shared_tmp / "whole", strain=0.5)
    Runner(Simulation(P, comm)).run(progress=False)
    half = P.replace(output=str(shared_tmp / "half"), strain=0.25)
    Runner(Simulation(half, comm)).run(progress=False)
    Runner(Simulation(half.replace(strain=0.5), comm)).run(progress=False, resume=True)
    if comm.rank == 0:
        a, b = (np.loadtxt(shared_tmp / k / "timeseries.csv", delimiter=",", skiprows=1)
                for k in ("whole", "half"))
        assert a.shape == b.shape
        if comm.size == 1:
            assert np.array_equal(a, b, equal_nan=True)
        else:
            assert np.nanmax(np.abs(a - b) / np.maximum(1, np.abs(a))) < 1e-12


@pytest.mark.mpi
@pytest.mark.parametrize("formulation", ["stress", "log"])
def test_health_columns_against_the_exact_start_up(formulation, tmp_path, comm):
    """The A_min column of particle-free Oldroyd-B start-up shear against the smallest
    eigenvalue of the exact A(t) = I + lam/eta_p tau(t): A11 = 1 + 2 We^2 (1 - (1 + s) e^-s),
    A12 = We (1 - e^-s), A22 = 1, s = t/lam (to the AB2 error, dt = 0.02); the coupling column
    against dt |tau|/eta_s, |tau| the largest |eigenvalue| of that tau."""
    we = 2.0
    P = Parameters.of(n=2, we=we, dt=0.02, strain=2.0, formulation=formulation,
                      output=str(tmp_path))
    rows = list(Simulation(P, comm).rows())
    for r in rows:
        s = r["time"] / P.lam
        a = 1 + 2 * we**2 * (1 - (1 + s) * np.exp(-s))
        b, c = we * (1 - np.exp(-s)), 1.0
        exact = (a + c) / 2 - np.hypot((a - c) / 2, b)
        assert abs(r["A_min"] - exact) < 2e-3 * max(1, abs(exact))
        assert -1e-12 <= r["A_min_x"] <= 1 + 1e-12 and -1e-12 <= r["A_min_y"] <= 1 + 1e-12
        t11, t12 = P.fluid.eta_p / P.lam * (a - 1), P.fluid.eta_p / P.lam * b
        norm = abs(t11) / 2 + np.hypot(t11 / 2, t12)
        assert abs(r["coupling"] - P.numerics.dt * norm / P.fluid.eta_s) < 2e-3 * P.numerics.dt
    assert rows[-1]["A_min"] < 0.5                   # it did fall
    assert rows[-1]["coupling"] > 0.02 and rows[0]["coupling"] == 0
