"""The subcycled stress update and both-sides diffusion (issue 30), against oracles that are
not the code: the plain step (43) written out here, the analytic Oldroyd-B start-up, the
homogeneous ODE (scipy, 1e-12), the AB2 recurrence of the homogeneous ODE and the analytic
steady shear stress."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_startup_shear import ab2_oracle, run

from fdsusp.model.ab2 import AB2
from fdsusp.parameters import Parameters
from fdsusp.run.simulation import Simulation

# one disk crossing the sliding top side within the run
CROSSING = Parameters.of(n=8, we=1.0, dt=0.02, strain=0.4, disks=[[0.3, 0.88, 0.2]])
# two disks, the rate reversed half-way (a jump: both AB2 updates restart)
REVERSAL = Parameters.of(n=8, dt=0.02, strain=0.4, disks=[[0.9, 0.93, 0.12], [0.35, 0.3, 0.15]],
                         shear="reversal", shear_options={"reverse_at": 0.2})


def plain_series(P, comm):
    """The time series of the plain step (43) as it was before substeps: the centres, one
    DG/AB2 stress step from (u^n, tau^n) in the frame of t^n, the flow."""
    sim = Simulation(P, comm)
    rows, dt = [sim.solve()], P.numerics.dt
    while sim.step < P.steps:
        if sim.shear.jumps(sim.time - dt, sim.time):
            sim.bodies.restart()
            sim.polymer.restart()
        sim.bodies.advance(dt, sim.frame.at(shift=sim.frame_at(sim.step + 1).shift))
        sim.u_stress.x.array[:] = sim.flow.u_h.x.array
        sim.polymer.step(dt, sim.frame)
        sim.step += 1
        for c in sim.checks:
            c.moved(sim)
        rows.append(sim.solve())
    return np.array([list(r.values()) for r in rows])


@pytest.mark.parametrize("P", [CROSSING, REVERSAL], ids=["one disk crossing", "reversal"])
def test_one_substep_is_the_plain_scheme_bitwise(P, comm, tmp_path):
    P = P.replace(substeps=1, eta_x=0.0, output=str(tmp_path))
    rows, _ = run(P, comm)
    assert np.array_equal(np.array([list(r.values()) for r in rows]), plain_series(P, comm),
                          equal_nan=True)


@pytest.mark.parametrize("m, we, strain", [(2, 0.5, 1.0), (4, 0.5, 1.0), (4, 2.0, 2.0)])
def test_startup_second_order_with_substeps(m, we, strain, comm, tmp_path):
    # u does not change in homogeneous start-up: (m, dt) is the AB2 recurrence of dt/m (m = 1
    # is tests/test_startup_shear.py's)
    errors = []
    for dt in (0.05, 0.025, 0.0125):
        P = Parameters.of(n=3, we=we, dt=dt, strain=strain, substeps=m, output=str(tmp_path))
        rows, _ = run(P, comm)
        eta, psi, _ = ab2_oracle(P.replace(dt=dt / m, substeps=1), P.steps * m)
        assert np.abs(np.array([r["eta_r"] for r in rows]) - eta[::m]).max() < 1e-9
        assert np.abs(np.array([r["psi1_r"] for r in rows]) - psi[::m]).max() < 1e-9
        t, lam = rows[-1]["time"], P.lam
        exact = (1 - P.fluid.eta_p / P.fluid.eta0 * np.exp(-t / lam),
                 1 - (1 + t / lam) * np.exp(-t / lam))
        errors.append([abs(rows[-1]["eta_r"] - exact[0]), abs(rows[-1]["psi1_r"] - exact[1])])
    rates = np.log2(np.array(errors)[:-1] / np.array(errors)[1:])
    assert (rates > 1.9).all() and (rates < 2.1).all(), (errors, rates)


def oscillatory_error(comm, tmp_path, dt, m, w=2.0, t_end=2.0, alpha=0.0, formulation="stress",
                      eta_x=0.0, n=3, counts=None):
    """Max error of the homogeneous stress at t_end in shear rate cos(w t) (Giesekus of
    mobility alpha; 0: Oldroyd-B) against the ODE; ``counts``: a list to which the substep
    count of every macro step is appended."""
    law = {"law": "giesekus", "law_params": {"alpha": alpha}} if alpha else {}
    P = Parameters.of(n=n, we=1.0, dt=dt, strain=t_end, substeps=m, shear="oscillatory",
                      shear_options={"frequency": w}, formulation=formulation, eta_x=eta_x,
                      output=str(tmp_path), **law)
    sim = Simulation(P, comm)
    sim.solve()
    while sim.step < P.steps:
        if counts is not None:
            counts.append(sim.substeps)
        sim.next_step()
    lam, etap = P.lam, P.fluid.eta_p

    def f(t, y):
        T = np.array([[y[0], y[1]], [y[1], y[2]]])
        L = np.array([[0.0, np.cos(w * t)], [0.0, 0.0]])
        R = L @ T + T @ L.T - (T - etap * (L + L.T)) / lam - alpha / etap * T @ T
        return [R[0, 0], R[0, 1], R[1, 1]]

    exact = solve_ivp(f, (0, t_end), [0, 0, 0], rtol=1e-12, atol=1e-14, method="DOP853").y[:, -1]
    own = sim.tau.x.array.reshape(-1, 3)[:sim.polymer.S.dofmap.index_map.size_local]
    tau = comm.allreduce(own.sum(axis=0)) / comm.allreduce(len(own))
    return np.abs(tau - exact).max()


@pytest.mark.parametrize("m", [2, 4])
def test_substeps_second_order_where_the_velocity_changes(m, comm, tmp_path):
    # the rate cos(2t) changes the velocity every step: held at u^n the scheme is first order
    e = np.array([oscillatory_error(comm, tmp_path, dt, m) for dt in (0.04, 0.02, 0.01)])
    rates = np.log2(e[:-1] / e[1:])
    assert (rates > 1.9).all() and (rates < 2.1).all(), (e, rates)


@pytest.mark.parametrize("formulation", ["stress", "log"])
def test_substeps_second_order_giesekus(formulation, comm, tmp_path):
    e = np.array([oscillatory_error(comm, tmp_path, dt, 2, alpha=0.2, formulation=formulation,
                                    eta_x=0.5 if formulation == "log" else 0.0)
                  for dt in (0.04, 0.02, 0.01)])
    rates = np.log2(e[:-1] / e[1:])
    assert (rates > 1.9).all() and (rates < 2.1).all(), (e, rates)


def test_variable_step_ab2_second_order():
    # y' = -y + sin(3t), y(0) = 1, with steps h, 2h, 2h, h, h repeated: against the exact
    # solution, order 2 (rates 2.21, 2.12; the fixed-step weights give 0.95-0.97, measured)
    def f(t, y):
        return -y + np.sin(3 * t)

    def exact(t):
        return (1 + 0.3) * np.exp(-t) + (np.sin(3 * t) - 3 * np.cos(3 * t)) / 10

    errors = []
    for h in (0.005, 0.0025, 0.00125):
        ab2, y, t = AB2(), np.array([1.0]), 0.0
        for dt in [h, 2 * h, 2 * h, h, h] * int(round(0.2 / h)):      # to t = 1.4
            y = y + ab2.increment(f(t, y), dt)
            t += dt
        errors.append(abs(y[0] - exact(t)))
    rates = np.log2(np.array(errors)[:-1] / np.array(errors)[1:])
    assert (rates > 1.9).all() and (rates < 2.3).all(), (errors, rates)


def test_auto_substeps_change_with_the_flow_and_stay_second_order(comm, tmp_path):
    # the rate cos(2t) moves the Courant number of the macro step (0.15 |cos 2t| at
    # dt/h = 0.3) across its limit 0.125: auto takes 2 substeps near the peaks, 1 between;
    # dt/h fixed, so the pattern is alike at each dt; against the ODE, order 2
    e, patterns = [], []
    for k in (1, 2, 4):
        counts: list[int] = []
        e.append(oscillatory_error(comm, tmp_path, 0.1 / k, "auto", n=3 * k, t_end=3.0,
                                   counts=counts))
        patterns.append(counts)
    assert all(set(c) == {1, 2} for c in patterns)
    changes = [int(np.count_nonzero(np.diff(c))) for c in patterns]
    assert changes[0] >= 3 and len(set(changes)) == 1, changes
    rates = np.log2(np.array(e)[:-1] / np.array(e)[1:])
    assert (rates > 1.8).all() and (rates < 2.2).all(), (e, rates)


@pytest.mark.parametrize("m", [1, 3])
def test_both_sides_diffusion_leaves_homogeneous_startup_exact(m, comm, tmp_path):
    # u^(n+1) = u^n = u^(n-1) in homogeneous shear: the extra term cancels, the AB2
    # recurrence of dt/m
    P = Parameters.of(n=4, we=2.0, dt=0.0137 * m, strain=20 * 0.0137 * m, substeps=m,
                      eta_x=1.5, output=str(tmp_path))
    rows, _ = run(P, comm)
    eta, psi, _ = ab2_oracle(P.replace(dt=0.0137, strain=20 * 0.0137 * m), 20 * m)
    assert np.abs(np.array([r["eta_r"] for r in rows]) - eta[::m]).max() < 1e-9
    assert np.abs(np.array([r["psi1_r"] for r in rows]) - psi[::m]).max() < 1e-9


def test_both_sides_diffusion_stable_at_coupling_3(comm, tmp_path):
    # docs/blowups.md: eta_s = 0.1, We = 2, n = 4 blows up from round-off beyond K = 1.2
    # (without both-sides diffusion at K = 3 at strain 5.9, measured); eta_x = eta_s holds
    # K = 3 and ends at the exact steady stress
    eta_s, we = 0.1, 2.0
    eta_p = 1 - eta_s
    steady = np.array([2 * eta_p * we, eta_p, 0.0])          # tau11, tau12, tau22, rate 1
    norm = eta_p * we + np.hypot(eta_p * we, eta_p)
    strain = 30.0
    dt = strain / np.ceil(strain / (3.0 * eta_s / norm))
    P = Parameters.of(n=4, we=we, dt=dt, strain=strain, eta_s=eta_s, eta_p=eta_p, substeps=4,
                      eta_x=eta_s, allow_large_dt=True, output=str(tmp_path))
    rows, sim = run(P, comm)
    assert 2.99 < dt * norm / eta_s <= 3.0
    assert rows[-1]["coupling"] == pytest.approx(dt * norm / eta_s, rel=1e-5)
    tau = sim.tau.x.array.reshape(-1, 3)
    assert np.abs(tau - steady).max() < 1e-5 * norm


@pytest.mark.mpi
def test_substeps_serial_equals_two_ranks(comm, tmp_path):
    """One disk crossing the sliding side with 3 substeps and both-sides diffusion: the
    series on all ranks equals the serial one (each rank's own run on COMM_SELF)."""
    from mpi4py import MPI

    if comm.size == 1:
        pytest.skip("compares ranks: under mpirun -n 2")
    P = CROSSING.replace(substeps=3, eta_x=0.5, output=str(tmp_path))
    rows, _ = run(P, comm)
    alone, _ = run(P, MPI.COMM_SELF)
    a, b = (np.array([list(r.values()) for r in x]) for x in (rows, alone))
    assert np.nanmax(np.abs(a - b)) <= 1e-10 * np.nanmax(np.abs(a))


def test_coupling_warning_at_the_stabilised_limit(comm):
    """Start-up shear of docs/blowups.md (eta_s = 0.1, We = 2, n = 4) at a steady coupling
    number 3.5 with both-sides diffusion (eta_x = eta_s, stable to 4 there): the warning comes
    at the step where the exact start-up stress first gives K > 3 (the stabilised limit), and
    the run ends at the exact steady stress."""
    import warnings

    from fdsusp.parameters import COUPLING_BSD_MEASURED_MAX

    eta_s, eta_p, we = 0.1, 0.9, 2.0
    steady = eta_p * we + np.hypot(eta_p * we, eta_p)
    dt = 12.0 / np.ceil(12.0 / (3.5 * eta_s / steady))
    P = Parameters.of(n=4, we=we, dt=dt, strain=12.0, eta_s=eta_s, eta_p=eta_p, substeps=4,
                      eta_x=eta_s, output="/nonexistent")
    assert not P.over_limits()
    s = np.arange(1, 2000) * dt / we                        # t / lam of each step
    t11 = 2 * eta_p * we * (1 - (1 + s) * np.exp(-s))       # the exact start-up tau / 1
    t12 = eta_p * (1 - np.exp(-s))
    K = dt * (t11 / 2 + np.hypot(t11 / 2, t12)) / eta_s
    first = (np.argmax(K > COUPLING_BSD_MEASURED_MAX) + 1) * dt
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        row = Simulation(P, comm).advance()
    said = [str(w.message) for w in caught if "coupling number" in str(w.message)]
    if comm.rank == 0:
        assert len(said) == 1 and "--eta-x" not in said[0]
        assert abs(float(said[0].split(":")[0].split()[1]) - first) <= 2 * dt + 1e-9
    # strain 12 = 6 lam: tau12 = eta_p (1 - e^-6) of the exact start-up
    assert row["eta_r"] == pytest.approx((eta_s + eta_p * (1 - np.exp(-6.0))), rel=2e-3)


def test_a_body_moving_more_than_a_quarter_cell_is_warned_of(comm, tmp_path):
    """A disk near the top side moves at about 0.36: at dt 0.1, h = 1/8 that is 0.29 cells a
    step (the substeps keep the stress's own limits): warned of once, with the numbers, when
    the speed of the time series says so, the advised dt below dt and a quarter cell at
    most at the speed warned of; at dt 0.05 not."""
    import warnings

    said = {}
    for dt in (0.1, 0.05):
        P = Parameters.of(n=8, dt=dt, strain=0.4, we=1.0, substeps="auto",
                          disks=[[0.5, 0.88, 0.1]], output=str(tmp_path))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rows, _ = run(P, comm)
        cells = max(np.hypot(r["u_0"], r["v_0"]) for r in rows) * dt / P.numerics.h
        said[dt] = ([str(w.message) for w in caught if "a body moves" in str(w.message)],
                    cells)
    if comm.rank == 0:
        assert said[0.1][1] > 0.25 and len(said[0.1][0]) == 1 and "cells in a macro step" in \
            said[0.1][0][0]
        text = said[0.1][0][0]
        speed = float(text.split("|U|max = ")[1].split(",")[0])
        advised = float(text.split("reduce dt to ")[1].split(" ")[0])
        assert advised < 0.1 and 0.99 * 0.25 <= advised * speed * 8 <= 0.25 * (1 + 1e-3)
        assert said[0.05][1] < 0.25 and not said[0.05][0]


def test_a_body_at_the_speed_of_a_side_a_quarter_cell_a_step_is_not_warned_of():
    """At the many-disk demo's step (n = 50, dt 0.01) a sliding side moves exactly a quarter
    cell a step, and a body beside it about as far: within 2 % of the quarter cell no
    warning (the many-disk study's runs warned at |U| 0.5000x: 'reduce dt to 0.01');
    beyond, one warning naming the speed."""
    import types
    import warnings

    from mpi4py import MPI

    from fdsusp.run.checks import BlowUp

    class Bodies:
        def __init__(self, U):
            self.U = U

        def __len__(self):
            return len(self.U)

    P = Parameters.of(n=50, dt=0.01)
    for speed, warned in ((0.5 * (1 + 1e-6), False), (0.5 * 1.019, False), (0.5 * 1.021, True)):
        sim = types.SimpleNamespace(bodies=Bodies(np.array([[0.0, speed]])), params=P,
                                    strain=1.0, comm=MPI.COMM_SELF)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            BlowUp()._watch_bodies(sim)
        said = [str(w.message) for w in caught if "a body moves" in str(w.message)]
        assert bool(said) == warned, (speed, said)
        if warned:
            assert f"|U|max = {speed:.4g}" in said[0]


@pytest.mark.parametrize("argv, want", [([], 0.5), (["--eta-s", "0.2"], 0.2),
                                        (["--eta-s", "0.2", "--eta-x", "0.7"], 0.7),
                                        (["--eta-s", "0.2", "--eta-x", "0"], 0.0),
                                        (["--eta-x", "0.3"], 0.3)])
def test_eta_x_follows_eta_s(argv, want):
    """The demos' both-sides diffusion is eta_x = eta_s by default (the value its limits were
    measured at): a given --eta-s moves it, a given --eta-x wins; the same in the sweep."""
    from support import demo

    P, _ = demo("single_particle").arguments(argv)
    assert P.numerics.eta_x == want
    S = demo("steady_rheology")
    cases, _ = S.grid(S.arguments(["--radii", "0.2", "--we", "1", *argv]))
    assert [c.params.numerics.eta_x for c in cases] == [want]
