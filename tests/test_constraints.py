"""The sliding bi-periodic rows: mortar patch test, exactness of the overlap integrals (of u and
of the DEVSS variable e, with periodic hats), and the rank of the constraint set (no redundant
rows; the dropped row is the only redundant one)."""

from petsc4py import PETSc

import numpy as np
import pytest
import scipy.integrate
import ufl
from dolfinx import fem

from fdsusp.fem import compat
from fdsusp.fem.cell import Cell
from fdsusp.fem.flow import Flow
from fdsusp.fem.polymer import stress_space
from fdsusp.model.frame import LeesEdwards, wrap

pytestmark = pytest.mark.mpi      # the constraint rows over ranks

GD, ETA_S, ETA_P = 1.0, 0.5, 0.5
SHIFTS = [0.0, 0.03, 0.3141, 0.5, 0.77, 0.999]


def make(comm, n, load=False):
    cell = Cell(comm, n)
    tau = fem.Function(stress_space(cell.msh)) if load else None
    return cell, Flow(cell, ETA_S, ETA_P, tau, solver="direct")


def global_vector(flow, f, k):
    """The monolithic vector with Function f in block k (others zero), on every rank."""
    comm = flow.cell.comm
    own = flow.sizes[k]
    idx = comm.allgather(flow.numbering[k][:own])
    val = comm.allgather(f.x.array[:own])
    x = np.zeros(flow.K.getSize()[0])
    x[np.concatenate(idx)] = np.concatenate(val)
    return x


def dense(M):
    """A serial PETSc matrix as a numpy array (copied while the dense Mat is alive)."""
    D = M.convert("dense", PETSc.Mat())
    out = D.getDenseArray().copy()
    D.destroy()
    return out


def shear(flow):
    u = fem.Function(flow.V)
    u.interpolate(lambda x: np.vstack([GD * (x[1] - 0.5), 0 * x[0]]))
    return u


@pytest.mark.parametrize("n", [4, 5])
def test_patch_rows(n, comm):
    """The exact shear satisfies every row, for shifts across [0, L)."""
    cell, flow = make(comm, n)
    x = global_vector(flow, shear(flow), 0)
    rng = np.random.default_rng(1)
    for shift in SHIFTS + list(rng.uniform(0, 1, 5)):
        c = flow.constraint_rows(LeesEdwards(cell.L, cell.H, shift, GD))
        assert np.abs(c.B @ x - c.g).max() < 1e-12


@pytest.mark.parametrize("n", [4, 5])
def test_patch_solve(n, comm):
    """With tau = 0 the saddle solve returns the exact shear, a constant p and e = 2 eta_p D."""
    cell, flow = make(comm, n)
    exact = shear(flow)
    rng = np.random.default_rng(2)
    for shift in rng.uniform(0, 1, 4):
        flow.solve(LeesEdwards(cell.L, cell.H, shift, GD))
        assert np.abs(flow.u_h.x.array - exact.x.array).max() < 1e-10
        p = flow.p_h.x.array
        pmin, pmax = comm.allreduce(p.min(), min), comm.allreduce(p.max(), max)
        assert pmax - pmin < 1e-10
        e = flow.e_h.x.array.reshape(-1, 3)
        assert np.abs(e - [0.0, ETA_P * GD, 0.0]).max() < 1e-10


def periodic_hat(xv, j):
    """The multiplier's hat of top vertex j as a function of x: periodic, so the corner's
    (j = 0 or the last) is one function across x = 0, L."""
    values = np.eye(len(xv))[j]
    values[[0, -1]] = values[[0, -1]].max()
    return lambda s: np.interp(s, xv, values)


def test_mortar_integrals_exact(comm):
    """Rows applied to u = (x^2, x) equal int mu_j (u(x, H) - u((x - Delta)*, 0)) dx, computed
    by adaptive quadrature split at the wrap-around point, mu_j the periodic hats."""
    cell, flow = make(comm, 5)
    u = fem.Function(flow.V)
    u.interpolate(lambda x: np.vstack([x[0] ** 2, x[0]]))
    x = global_vector(flow, u, 0)
    xv = cell.vertices["top"]
    for shift in (0.0, 0.137, 0.6, 0.93):
        c = flow.constraint_rows(LeesEdwards(cell.L, cell.H, shift))
        got = (c.B @ x)[c.v_rows]
        assert (c.v_rows[0] == c.v_rows[-1]).all()          # one multiplier at x = 0, L
        for j in range(len(xv)):
            hat = periodic_hat(xv, j)
            for comp, f in ((0, lambda s: s**2), (1, lambda s: s)):
                def integrand(s, f=f, hat=hat, shift=shift):
                    return hat(s) * (f(s) - f(wrap(s - shift, 1.0)))
                ref = scipy.integrate.quad(integrand, 0, 1, points=[shift, *xv], limit=200)[0]
                assert got[j, comp] == pytest.approx(ref, abs=1e-13)


def test_devss_rows(comm):
    """The rows of e: at every node e(0, y) - e(L, y), and with the periodic hats of the top
    vertices int mu_j (e(x, H) - e((x - Delta)*, 0)) dx with no jump on the right-hand side,
    e's trace piecewise linear between its nodal values (adaptive quadrature)."""
    cell, flow = make(comm, 5)
    e = fem.Function(flow.E)
    X = flow.E.tabulate_dof_coordinates()
    f = [lambda x: x[:, 0] ** 2 + x[:, 1], lambda x: np.sin(3 * x[:, 0]) - x[:, 1] ** 2,
         lambda x: x[:, 0] * (1 + x[:, 1])]
    e.x.array[:] = np.column_stack([fc(X) for fc in f]).ravel()
    x = global_vector(flow, e, 2)
    xv = cell.vertices["top"]
    for shift in (0.0, 0.137, 0.6, 0.93):
        c = flow.constraint_rows(LeesEdwards(cell.L, cell.H, shift, 1.0), e_mortar=True)
        Bx = c.B @ x
        yl = flow.e_nodes["left"].coord
        for k, fc in enumerate(f):    # the nodal differences, node by node, component by component
            want = fc(np.column_stack([0 * yl, yl])) - fc(np.column_stack([0 * yl + 1, yl]))
            assert np.allclose(Bx[c.e_rows].reshape(-1, 3)[:, k], want, atol=1e-13)
        mortar = np.setdiff1d(np.arange(c.B.shape[0]), np.concatenate([c.fixed,
                                                                        c.v_rows.ravel()]))
        assert len(mortar) == 3 * (len(xv) - 1) and np.all(c.g[mortar] == 0)
        got = Bx[mortar].reshape(-1, 3)
        for j in range(len(xv) - 1):
            hat = periodic_hat(xv, j)
            for k, fc in enumerate(f):
                top = fc(np.column_stack([xv, 0 * xv + 1]))
                bottom = fc(np.column_stack([xv, 0 * xv]))

                def integrand(s, top=top, bottom=bottom, hat=hat, shift=shift):
                    return hat(s) * (np.interp(s, xv, top)
                                     - np.interp(wrap(s - shift, 1.0), xv, bottom))
                kinks = [shift, *xv, *wrap(xv + shift, 1.0)]
                ref = scipy.integrate.quad(integrand, 0, 1, points=kinks, limit=200)[0]
                assert got[j, k] == pytest.approx(ref, abs=1e-13)


@pytest.mark.serial
@pytest.mark.parametrize("shift", [0.0, 0.21, 0.5])
def test_constraint_rank(shift, comm):
    """[B; continuity] on the velocity has full row rank, the rows of e on e too, and so does
    the saddle matrix; keeping the dropped lambda_h x row makes exactly one row redundant (the
    pressure level)."""
    cell, flow = make(comm, 3)
    q, u = ufl.TestFunction(flow.Q), ufl.TrialFunction(flow.V)
    C = fem.petsc.assemble_matrix(compat.form(-q * ufl.div(u) * ufl.dx))
    C.assemble()
    C = dense(C)
    nu, npr = flow.sizes[0], flow.sizes[1]
    for keep, e_mortar in ((False, False), (True, False), (False, True)):
        c = flow.constraint_rows(LeesEdwards(cell.L, cell.H, shift, 1.0 / cell.H),
                                 pressure_level=not keep, e_mortar=e_mortar)
        B = c.B.toarray()
        on_u = np.abs(B[:, :nu]).sum(axis=1) > 0
        stack = np.vstack([B[on_u, :nu], C])
        rank = np.linalg.matrix_rank(stack)
        assert rank == stack.shape[0] - (1 if keep else 0)
        Be = B[~on_u][:, nu + npr:]                     # the rows of e, on e alone
        assert len(Be) == 3 * (len(cell.vertices["left"])
                               + (len(cell.vertices["top"]) - 1 if e_mortar else 0))
        assert np.linalg.matrix_rank(Be) == len(Be)
        flow.solver.set_rows(c.B)
        A = dense(flow.solver.A)
        sv = np.linalg.svd(A, compute_uv=False)
        assert (sv[-1] / sv[0] < 1e-13) == keep
    assert npr == C.shape[0]
