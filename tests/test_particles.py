"""Rigid-ring disks: constraints after the solve, the bulk stress with crossing disks, symmetry,
Lees-Edwards invariance, the dilute limit and mesh convergence."""

import numpy as np
import pytest
import ufl
from dolfinx import fem

from fdsusp.fem import compat
from fdsusp.fem.bulk import bulk_stress
from fdsusp.fem.cell import Cell
from fdsusp.fem.flow import Flow
from fdsusp.fem.polymer import stress_space
from fdsusp.laws.formfiles import load
from fdsusp.model.bodies import Bodies, default_points
from fdsusp.model.frame import LeesEdwards
from fdsusp.parameters import Parameters
from fdsusp.run.simulation import Simulation

GD = 1.0


def newtonian(comm, n, centers, radii, shift, points=None):
    cell = Cell(comm, n)
    flow = Flow(cell, 0.5, 0.5, None, devss=False)
    pts = points or [default_points(r, cell.h) for r in radii]
    disks = Bodies.disks(centers, radii, pts)
    disks.take(*flow.solve(LeesEdwards(cell.L, cell.H, shift, GD), disks))
    return cell, flow, disks


def velocity_at(flow, x):
    """u at points x (rows), on every rank, from the collocation rows (gathered u)."""
    comm = flow.cell.comm
    own = flow.sizes[0]
    glob = np.zeros(flow.K.getSize()[0])
    glob[np.concatenate(comm.allgather(flow.numbering[0][:own]))] = \
        np.concatenate(comm.allgather(flow.u_h.x.array[:own]))
    cols, vals = flow.collocation.evaluate(x)
    return np.einsum("pb,pbc->pc", vals, glob[cols])


@pytest.mark.mpi
@pytest.mark.parametrize("center", [(0.5, 0.5), (0.02, 0.98), (0.97, 0.4)])
def test_rigid_ring_and_free_disk(center, comm):
    """After the solve u(x'_k) = U + omega k x (x_k - X) + f'_k at every point, and the
    collocated forces and torques sum to zero."""
    cell, flow, d = newtonian(comm, 10, [center], [0.2], 0.37)
    x = d.ring(0)
    xr, zone = LeesEdwards(1.0, 1.0, 0.37).relocate(x)
    u = velocity_at(flow, xr)
    r = x - d.centers[0]
    rigid = d.U[0] + d.omega[0] * np.column_stack([-r[:, 1], r[:, 0]])
    rigid[:, 0] -= zone * GD
    assert np.abs(u - rigid).max() < 1e-10
    lam = flow.multipliers[flow.constraints.rings.rows[0]]
    assert np.abs(lam.sum(axis=0)).max() < 1e-10
    assert abs(np.sum(r[:, 0] * lam[:, 1] - r[:, 1] * lam[:, 0])) < 1e-10
    if center != (0.5, 0.5):
        assert (zone != 0).any() or (xr[:, 0] != x[:, 0]).any()


@pytest.mark.mpi
@pytest.mark.parametrize("center", [(0.5, 0.5), (0.03, 0.96), (0.6, 0.1)])
def test_bulk_stress_with_disks(center, comm):
    """<sigma> from (39), (40) equals 1/A (int sigma_h + sum_k lambda_k x_k^T), the discrete
    bulk stress of fluid and rings, also when the ring crosses the sides."""
    cell = Cell(comm, 8)
    tau = fem.Function(stress_space(cell.msh))
    x = ufl.SpatialCoordinate(cell.msh)
    compat.interpolate_expr(tau, ufl.as_matrix([[1 + x[0], 0.2 * x[1]], [0.2 * x[1], x[0]]]))
    flow = Flow(cell, 0.5, 0.5, tau)
    d = Bodies.disks([center], [0.15], [24])
    shift = 0.41
    d.take(*flow.solve(LeesEdwards(cell.L, cell.H, shift, GD), d))
    u, p, e = flow.u_h, flow.p_h, flow.e_h
    sig = load("stokes").cauchy_stress(u, p, 0.5 + 0.5, e, tau)
    avg = np.array([[comm.allreduce(fem.assemble_scalar(compat.form(sig[i, j] * ufl.dx)))
                     for j in range(2)] for i in range(2)])
    lam = flow.multipliers[flow.constraints.rings.rows[0]]
    avg += lam.T @ d.ring(0)                          # sum_k lambda_k,i x_k,j
    b = bulk_stress(flow.multipliers, flow.constraints, cell.vertices["top"],
                    LeesEdwards(1.0, 1.0, shift))
    scale = np.abs(avg).max()
    assert abs(b["sigma11"] - avg[0, 0]) < 1e-9 * scale
    assert abs(b["sigma22"] - avg[1, 1]) < 1e-9 * scale
    assert abs(b["sigma12"] - avg[0, 1]) < 1e-9 * scale
    assert abs(b["sigma12_h"] - avg[1, 0]) < 1e-9 * scale
    assert abs(avg[0, 1] - avg[1, 0]) < 1e-9 * scale


def run_rows(P, comm):
    return list(Simulation(P, comm).rows())


@pytest.mark.mpi
@pytest.mark.parametrize("newt", [True, False])
def test_lees_edwards_invariance(newt, comm, tmp_path):
    """A centred disk and the same disk at (0.02, 0.98), crossing all four sides, give the same
    spin and bulk stress to discretisation error (n = 12 vs 24 sets the scale)."""
    def run(n, c):
        dt = 0.1 / n / 0.5
        P = Parameters.of(n=n, dt=dt, strain=6 * 0.1 / 12 / 0.5, newtonian=newt, we=0.5,
                       disks=[[*c, 0.2]], output=str(tmp_path), allow_large_dt=True)
        return run_rows(P, comm)[-1]
    a, b = run(12, (0.5, 0.5)), run(12, (0.02, 0.98))
    a2 = run(24, (0.5, 0.5))
    for k in ("omega_0", "eta_r", "N1"):
        scale = max(abs(a[k] - a2[k]), 1e-3)         # discretisation error of n = 12
        assert abs(a[k] - b[k]) < 3 * scale, k
    assert abs(b["sigma12"] - b["sigma12_h"]) < 1e-9


@pytest.mark.mpi
def test_centre_crossing_top_moves_on(comm, tmp_path):
    """A disk whose centre crosses Gamma3 reappears at the bottom shifted by -Delta, and goes on
    smoothly: unwrapped (y + H, x + Delta(t) after the crossing) its path has small second
    differences, and its velocity jumps by exactly -shear_rate H (U' = U - shear_rate H) while
    it stays the shear velocity shear_rate (y - H/2) of its own height (Lees-Edwards
    translation invariance)."""
    n, steps = 10, 30
    dt = 0.1 / n / 0.5
    P = Parameters.of(n=n, dt=dt, strain=steps * dt, newtonian=True, disks=[[0.3, 0.96, 0.12]],
                   output=str(tmp_path))
    sim = Simulation(P, comm)
    sim.solve()
    xs, ys, us, shifts = [], [], [], []
    for _ in range(steps):
        sim.bodies.U[0, 1] += 0.5                      # an imposed upward drift (kinematics)
        row = sim.next_step()
        xs.append(row["x_0"])
        ys.append(row["y_0"])
        us.append(row["u_0"])
        shifts.append(row["shift"])
    x, y, u = np.array(xs), np.array(ys), np.array(us)
    k = int(np.argmax(np.diff(y) < -0.5)) + 1         # first step below the top
    assert 2 < k < steps - 2 and y[k] < 0.1 and y[k - 1] > 0.9
    assert np.abs(u - GD * (y - 0.5)).max() < 2e-2
    y[k:] += 1.0
    x[k:] += np.array(shifts[k:])                     # the image row above moves with Delta
    x = np.unwrap(x, period=1.0)
    u[k:] += GD
    assert np.abs(np.diff(y, 2)).max() < 1e-3
    assert np.abs(np.diff(x, 2)).max() < 1e-3
    assert np.abs(np.diff(u)).max() < 0.05


@pytest.mark.parametrize("newt", [True, False])
def test_two_disks_point_symmetric(newt, comm, tmp_path):
    """Two disks placed point-symmetrically about (0.5, 0.5) stay so to 1e-8 (n = 20).

    The first solve (Delta = 0) is symmetric to round-off. At Delta != 0 the discrete problem is
    not exactly symmetric: the mortar multiplier lives on Gamma3 only, and a rotation by pi
    carries it to Gamma1. That asymmetry is a discretisation error, measured 4e-7 (2e-6 with
    the polymer) at n = 10 and 5e-9 at n = 20 over this run.
    """
    P = Parameters.of(n=20, dt=0.01, strain=0.4, we=0.5, newtonian=newt,
                   disks=[[0.38, 0.56, 0.1], [0.62, 0.44, 0.1]], output=str(tmp_path))
    rows = run_rows(P, comm)

    def asym(r):
        return max(abs(r["x_0"] + r["x_1"] - 1), abs(r["y_0"] + r["y_1"] - 1),
                   abs(r["u_0"] + r["u_1"]), abs(r["v_0"] + r["v_1"]),
                   abs(r["omega_0"] - r["omega_1"]))
    assert asym(rows[0]) < 1e-11
    assert max(asym(r) for r in rows) < 1e-8
    assert abs(rows[-1]["x_0"] - 0.38) > 0.01          # the disks did move


def test_newtonian_mirror_symmetry(comm):
    """Newtonian, one centred disk: eta_r(s) = eta_r(1 - s), omega(s) = omega(1 - s),
    N1(s) = -N1(1 - s) (mirror x -> L - x with reversal of the shear); the average of N1 over
    a period vanishes."""
    cell = Cell(comm, 10)
    flow = Flow(cell, 0.5, 0.5, None, devss=False)
    d = Bodies.disks([(0.5, 0.5)], [0.2], [28])
    out = []
    s = np.linspace(0, 1, 21)[:-1]
    for shift in s:
        d.take(*flow.solve(LeesEdwards(1.0, 1.0, shift, GD), d))
        b = bulk_stress(flow.multipliers, flow.constraints, cell.vertices["top"],
                    LeesEdwards(1.0, 1.0, shift))
        out.append([b["sigma12"], d.omega[0], b["sigma11"] - b["sigma22"]])
    out = np.array(out)
    mirror = out[(-np.arange(20)) % 20]               # values at 1 - s
    assert np.abs(out[:, 0] - mirror[:, 0]).max() < 1e-8
    assert np.abs(out[:, 1] - mirror[:, 1]).max() < 1e-8
    assert np.abs(out[:, 2] + mirror[:, 2]).max() < 1e-8
    assert abs(out[:, 2].mean()) < 1e-8
    assert np.abs(out[:, 2]).max() > 1e-3            # N1 itself is not zero


@pytest.mark.slow
@pytest.mark.serial   # n = 80: under MPI the Schur refill (dense RHS) is 3.5x slower
def test_dilute_limit(comm):
    """omega/(-shear_rate) -> 1/2 and (eta_r - 1)/phi -> 2 as r -> 0 (Newtonian, Delta = 1/2).
    Each radius is extrapolated in h from n = 40, 80 (second order, the rate is checked), then
    the three radii to phi = 0 by a line."""
    radii = np.array([0.1, 0.15, 0.2])
    phi = np.pi * radii**2
    vals = {}
    for n in (40, 80):
        for r in radii:
            cell, flow, d = newtonian(comm, n, [(0.5, 0.5)], [r], 0.5)
            b = bulk_stress(flow.multipliers, flow.constraints, cell.vertices["top"],
                            LeesEdwards(1.0, 1.0, 0.5))
            vals[n, r] = (-d.omega[0], (b["sigma12"] - 1) / (np.pi * r**2))
    est = np.array([[(4 * vals[80, r][k] - vals[40, r][k]) / 3 for k in range(2)]
                    for r in radii])
    err = np.array([[abs(vals[80, r][k] - vals[40, r][k]) for k in range(2)] for r in radii])
    print("n = 40, 80 values", vals, "extrapolated", est)
    spin0 = np.polyval(np.polyfit(phi, est[:, 0], 1), 0.0)
    visc0 = np.polyval(np.polyfit(phi, est[:, 1], 1), 0.0)
    print(f"phi -> 0: omega/(-rate) {spin0:.4f}, (eta_r - 1)/phi {visc0:.4f}")
    assert abs(spin0 - 0.5) < 0.01 + err[:, 0].max()
    assert abs(visc0 - 2.0) < 0.05 + err[:, 1].max()


@pytest.mark.slow
@pytest.mark.serial   # as above; the solves under MPI: test_schur, test_rigid_ring_and_free_disk
def test_mesh_convergence(comm):
    """omega and eta_r at strain 1/4 (Newtonian, r = 0.2, about one point per element)
    converge as h falls (n = 20, 40, 80); the observed rate is reported and must exceed 1."""
    vals = []
    for n in (20, 40, 80):
        cell, flow, d = newtonian(comm, n, [(0.5, 0.5)], [0.2], 0.25)
        b = bulk_stress(flow.multipliers, flow.constraints, cell.vertices["top"],
                        LeesEdwards(1.0, 1.0, 0.25))
        vals.append([d.omega[0], b["sigma12"]])
    v = np.array(vals)
    diff = np.abs(np.diff(v, axis=0))
    rate = np.log2(diff[0] / diff[1])
    print(f"omega, eta_r at n = 20, 40, 80: {v.tolist()}; differences {diff.tolist()}; "
          f"rates {rate}")
    assert (diff[1] < diff[0]).all() and (rate > 1.0).all()


def test_external_force(comm):
    """A force on a disk enters its force row: U moves along it, linearly in it (Stokes), and
    a force-free disk has U_y = 0 at the centre; the repulsion pushes a close pair apart along
    the line of centres, equally and oppositely."""
    cell = Cell(comm, 10)
    flow = Flow(cell, 0.5, 0.5, None, devss=False)
    U = []
    for fy in (0.0, 1.0, 2.0):
        d = Bodies.disks([(0.5, 0.5)], [0.15], [24], forces=[[0.0, fy]])
        d.take(*flow.solve(LeesEdwards(1.0, 1.0, 0.3, GD), d))
        U.append(d.U[0].copy())
    U = np.array(U)
    assert U[1, 1] > 0.01 and abs(U[0, 1]) < 1e-8
    assert np.abs(U[2] - 2 * U[1] + U[0]).max() < 1e-10
    d = Bodies.disks([(0.3, 0.52), (0.55, 0.47)], [0.1, 0.1], [16, 16])
    F = d.repulsion(LeesEdwards(1.0, 1.0), 2.0, 0.1)
    e = d.centers[0] - d.centers[1]
    assert np.allclose(F[0], -F[1]) and abs(F[0, 0] * e[1] - F[0, 1] * e[0]) < 1e-14
    assert F[0] @ e > 0
    gap = np.hypot(*e) - 0.2
    assert np.hypot(*F[0]) == pytest.approx(2.0 * (1 - gap / 0.1) ** 2, rel=1e-14)
    assert np.allclose(d.repulsion(LeesEdwards(1.0, 1.0), 2.0, 0.01), 0)       # out of reach


def test_orientation_follows_the_spin(comm):
    """The orientation is the AB2 integral of the spins of the time series (Euler first):
    the exact discrete recurrence."""
    P = Parameters.of(n=8, dt=0.02, strain=0.2, disks=[[0.5, 0.5, 0.2]], output="/dev/null")
    sim = Simulation(P, comm)
    om = np.array([r["omega_0"] for r in sim.rows()])
    theta = P.numerics.dt * om[0]
    for k in range(1, len(om) - 1):
        theta += P.numerics.dt * (1.5 * om[k] - 0.5 * om[k - 1])
    assert abs(sim.bodies.angles[0] - theta) <= 1e-14 and theta < -0.05    # it turned
