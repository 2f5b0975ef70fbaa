"""The inertialess flow problem of the cell: (28)-(30) with the constraint rows, solved as (44).

Unknowns u (Q2), p (DPC1), e (Q1 symmetric, the DEVSS variable 2 eta_p D) and the multipliers.
The block matrix K does not change in time; the rows B do, with the shift Delta. K is
symmetric (the continuity row carries -q), so the bordered matrix is factored as LDL^T.
"""

from __future__ import annotations

import warnings

from petsc4py import PETSc

import numpy as np
import ufl
from dolfinx import fem

from fdsusp.fem import compat
from fdsusp.fem.boundary import SideNodes
from fdsusp.fem.cell import Cell
from fdsusp.fem.collocation import PointRows
from fdsusp.fem.constraints import Constraints, rigid_rings, sliding_periodic
from fdsusp.fem.numbering import block_indices
from fdsusp.fem.solvers import CacheFull, Solver, solver_class
from fdsusp.laws.formfiles import load
from fdsusp.model.bodies import Bodies
from fdsusp.model.frame import LeesEdwards

__all__ = ["Flow"]


class Flow:
    """Velocity, pressure and DEVSS variable of the cell for a given polymer stress.

    Args:
        cell: The cell.
        eta_s: Solvent viscosity.
        eta_p: Polymer viscosity (the DEVSS scale).
        tau: The polymer stress Function (DQ1 symmetric) loading the flow; the caller keeps it
            current. None for no polymer load.
        devss: With the DEVSS variable e; False gives the Stokes problem with viscosity
            eta_s + eta_p (a Newtonian fluid).
        solver_options: Extra PETSc options of the saddle solve (prefix ``fdsusp_saddle_``).
        solver: A name of :data:`fdsusp.fem.solvers.SOLVERS`: "schur" (factor the fixed part
            once, :mod:`fdsusp.fem.solvers.schur`) or "direct" (factor the whole bordered
            matrix at every solve, :mod:`fdsusp.fem.solvers.direct`).
        eta_x: Both-sides diffusion: the viscous term of K carries eta_s + eta_p + eta_x and
            the load 2 eta_x (D[u_x], D[v]), ``u_x`` a velocity the caller sets (the
            extrapolated last one), so K stays constant and the term vanishes once u = u_x;
            0: none (``u_x`` is None).
    """

    def __init__(self, cell: Cell, eta_s: float, eta_p: float, tau: fem.Function | None = None,
                 devss: bool = True, solver_options: dict | None = None,
                 solver: str = "schur", eta_x: float = 0.0):
        make = solver_class(solver)
        st = load("stokes")
        msh = cell.msh
        self.cell = cell
        V = self.V = compat.function_space(msh, "Lagrange", 2, (2,))
        Q = self.Q = compat.function_space(msh, "DPC", 1)
        self.u_h = fem.Function(V, name="u")
        self.p_h = fem.Function(Q, name="p")
        u, p, v, q = (ufl.TrialFunction(V), ufl.TrialFunction(Q), ufl.TestFunction(V),
                      ufl.TestFunction(Q))
        c = lambda x: fem.Constant(msh, PETSc.ScalarType(x))  # noqa: E731
        zero = c(0.0)
        load_u = st.polymer_load(tau, v) if tau is not None else \
            ufl.inner(ufl.as_vector((zero, zero)), v) * ufl.dx
        self.u_x = fem.Function(V, name="u_x") if eta_x > 0 else None
        if self.u_x is not None:                       # both-sides diffusion's load
            load_u = load_u + st.viscous(self.u_x, v, c(eta_x))
        a = [[st.viscous(u, v, c(eta_s + eta_p + eta_x)), st.pressure(p, v)],
             [st.continuity(u, q), None]]
        F = [load_u, zero * q * ufl.dx]
        spaces, self.fields = [V, Q], [self.u_h, self.p_h]
        self.e_h = None
        if devss:
            E = self.E = compat.function_space(msh, "Lagrange", 1, (2, 2), symmetric=True)
            self.e_h = fem.Function(E, name="e")
            e, e_s = ufl.TrialFunction(E), ufl.TestFunction(E)
            a[0].append(st.devss_momentum(e, v))
            a[1].append(None)
            a.append([st.devss_rate(u, e_s), None, st.devss_mass(e, e_s, c(eta_p))])
            F.append(ufl.inner(zero * ufl.Identity(2), e_s) * ufl.dx)
            spaces.append(E)
            self.fields.append(self.e_h)
        self.a, self.F = compat.form(a), compat.form(F)
        self.K = compat.block_matrix(self.a)
        self.b = compat.block_vector(self.F)
        self.numbering = block_indices(spaces, cell.comm)   # monolithic row of every dof
        self.nodes = {k: SideNodes.build(V, self.numbering[0], s, cell.comm)
                      for k, s in cell.sides.items()}
        #: e's nodes on the sides (tied as u is, docs/model.md), None without e
        self.e_nodes = None if not devss else {
            k: SideNodes.build(self.E, self.numbering[2], s, cell.comm)
            for k, s in cell.sides.items()}
        self.sizes = [W.dofmap.index_map.size_local * W.dofmap.index_map_bs for W in spaces]
        self.collocation = PointRows(cell, V, self.numbering[0])
        self.solver_options = solver_options
        c0 = self.constraint_rows(LeesEdwards(cell.L, cell.H))
        self.B_fixed = c0.B[c0.fixed]
        self.solver: Solver = self._make(make)
        self.constraints: Constraints | None = None
        self.multipliers: np.ndarray | None = None
        self._p_integral = compat.form(self.p_h * ufl.dx)

    def mean_pressure(self) -> float:
        """The mean of p_h over the cell, (1/A) int p_h dx (on every rank)."""
        local = fem.assemble_scalar(self._p_integral)
        return self.cell.comm.allreduce(local) / (self.cell.L * self.cell.H)

    def use_solver(self, name: str) -> None:
        """Go on with another saddle solver (a name of :data:`fdsusp.fem.solvers.SOLVERS`)."""
        self.solver.destroy()
        self.solver = self._make(solver_class(name))

    def _make(self, make: type) -> Solver:
        """A saddle solver of the class ``make`` (given the flow if it needs it)."""
        extra = {"flow": self} if getattr(make, "needs_flow", False) else {}
        return make(self.K, self.cell.comm, self.B_fixed, self.solver_options, **extra)

    def state(self) -> dict[str, np.ndarray]:
        """The arrays of u, p, e (this rank's) and of the solver, for a checkpoint."""
        return {**{f"flow_{f.name}": f.x.array for f in self.fields}, **self.solver.state()}

    def fits(self, arrays: dict[str, np.ndarray]) -> bool:
        """Whether a checkpoint's arrays (:meth:`state`) fit this rank's fields."""
        return all(arrays.get(f"flow_{f.name}", np.zeros(0)).shape == f.x.array.shape
                   for f in self.fields)

    def restore(self, solver: str, arrays: dict[str, np.ndarray]) -> None:
        """Take a checkpoint's fields and solver state; ``solver`` is the name of the solver
        that wrote it (the direct one, if the run had fallen back to it)."""
        for f in self.fields:
            f.x.array[:] = arrays[f"flow_{f.name}"]
        if solver != self.solver.name:
            self.use_solver(solver)
        self.solver.restore(arrays)

    def constraint_rows(self, frame: LeesEdwards, **kw) -> Constraints:
        """The sliding bi-periodic rows in the frame (its shift Delta and jump f_x)."""
        c, nd = self.cell, self.nodes
        return sliding_periodic(nd["left"], nd["right"], nd["top"], nd["bottom"],
                                c.vertices["top"], c.vertices["bottom"], frame,
                                self.K.getSize()[0], e_nodes=self.e_nodes, **kw)

    def assemble(self, frame: LeesEdwards, bodies: Bodies | None = None) -> None:
        """Assemble the load of the current polymer stress and the rows in the frame (and
        those of the bodies), and border K with them."""
        compat.assemble_block_vector(self.b, self.F, self.a)
        cons = self.constraint_rows(frame)
        band = None
        if bodies is not None and len(bodies):
            cons = rigid_rings(cons, bodies, self.collocation, frame)
            band = lambda: self.band(bodies, frame)  # noqa: E731
        try:
            self.solver.set_rows(cons.B, cons.D, cons.fixed, band)
        except CacheFull as err:
            if self.cell.comm.rank == 0:
                warnings.warn(f"{err}; going on with the direct solver", RuntimeWarning,
                              stacklevel=2)
            self.use_solver("direct")
            self.solver.set_rows(cons.B, cons.D)
        self.constraints = cons

    def band(self, disks: Bodies, frame: LeesEdwards, width: float = 2.0) -> np.ndarray:
        """Velocity unknowns of the cells within ``width`` cells of a ring, images included:
        what the ring rows touch until a body has moved about that far (an annulus around
        each body from its inner distance to its reach: its ring for a disk, all the boundary
        sweeps as it turns for another shape)."""
        h = self.cell.h
        pts = []
        for X, s in zip(disks.centers, disks.shapes):
            num = 4 * int(width) + 1 + int(np.ceil(2 * (s.reach - s.inner) / h))
            for rho in np.linspace(max(s.inner - width * h, 0.0), s.reach + width * h, num):
                k = max(8, int(np.ceil(4 * np.pi * rho / h)))
                th = 2 * np.pi * np.arange(k) / k
                pts.append(X + rho * np.column_stack([np.cos(th), np.sin(th)]))
        x, _ = frame.relocate(np.vstack(pts))
        cols, _ = self.collocation.evaluate(x)
        return np.unique(cols)

    def destroy(self) -> None:
        """Free the PETSc matrix, vector and solver (the flow cannot solve afterwards): PETSc
        objects made from Python are not reliably freed by garbage collection
        (benchmarks/memory.py)."""
        self.K.destroy()
        self.b.destroy()
        self.solver.destroy()

    def solve_assembled(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Solve the assembled system (44): set u_h, p_h, e_h and the multipliers
        ``self.multipliers`` (where each sits: ``self.constraints``).

        Returns:
            The bodies' velocities U (N, 2) and spins omega (N,) (empty without bodies).
        """
        x, self.multipliers = self.solver.solve(self.b, self.constraints.g)
        off = 0
        for f, n in zip(self.fields, self.sizes):
            f.x.array[:n] = x[off:off + n]
            f.x.scatter_forward()
            off += n
        if self.constraints.rings is None:
            return np.zeros((0, 2)), np.zeros(0)
        pu = self.constraints.rings.unknowns
        return self.multipliers[pu[:, :2]], self.multipliers[pu[:, 2]]

    def solve(self, frame: LeesEdwards, bodies: Bodies | None = None):
        """Solve (44) with the current polymer stress in the frame (with the bodies' rows).

        Returns:
            As :meth:`solve_assembled`: the bodies' U and omega.
        """
        self.assemble(frame, bodies)
        return self.solve_assembled()
