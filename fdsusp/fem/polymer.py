"""Polymer stress by DG/AB2 (43): element-local explicit updates of the DQ1 stress.

    M (tau^{n+1} - tau^n) / dt = 3/2 g(u^n, tau^n) - 1/2 g(u^{n-1}, tau^{n-1})

In the log formulation the same update advances Psi = log A of the conformation instead, with
the source of ``forms/log_conformation.py``, and tau = tau(exp(Psi)) (the law's ``stress``)
is interpolated at the DQ1 nodes after each step: A is positive definite there, and so in
every cell, whose bilinear basis functions are non-negative.

g is the right-hand side of (31): the law's source, upwind transport inside the cell and, on
its sides, inflow from the periodic image (Gamma4 <-> Gamma2 at the same y; Gamma3 sees
Gamma1 shifted by Delta, Gamma1 sees Gamma3 shifted by -Delta). M is block diagonal, so
M^{-1} is formed once, cell by cell. The first step has no g^{-1} and is forward Euler
(g^{-1} := g^0), which keeps the scheme second order overall.
"""

from __future__ import annotations

import math
from pathlib import Path

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np
import ufl
from dolfinx import fem

from fdsusp.fem import compat
from fdsusp.fem.boundary import SideTrace
from fdsusp.fem.cell import SIDE_TAGS, Cell
from fdsusp.laws.formfiles import load
from fdsusp.laws.interface import conformation, resolve, stress
from fdsusp.model import overlap
from fdsusp.model.ab2 import AB2
from fdsusp.model.frame import LeesEdwards

__all__ = ["Newtonian", "PolymerStress", "stress_space"]

#: Relative spread of the smallest eigenvalues of A among which :meth:`PolymerStress.health`
#: picks the node of smallest x, then y.
HEALTH_TIES = 1e-9
#: Target side, source side, sign of the shift, image function ("lr" or "tb").
_IMAGES = (("left", "right", 0.0, "lr"), ("right", "left", 0.0, "lr"),
           ("top", "bottom", 1.0, "tb"), ("bottom", "top", -1.0, "tb"))


def stress_space(msh):
    """The space of the polymer stress: discontinuous Q1, symmetric 2x2 tensors."""
    return compat.function_space(msh, "DQ", 1, (2, 2), symmetric=True)


def _block_inverse(S, a_mass) -> PETSc.Mat:
    """M^{-1} of a block-diagonal (discontinuous) mass matrix, cell by cell."""
    M = fem.petsc.assemble_matrix(a_mass)
    M.assemble()
    Minv = M.duplicate()
    bs = S.dofmap.index_map_bs
    im = S.dofmap.index_map
    ncell = S.mesh.topology.index_map(S.mesh.topology.dim).size_local
    blocks = compat.cell_dofs(S)[:ncell]
    gblocks = im.local_to_global(blocks.ravel()).reshape(blocks.shape)
    rows = (gblocks[:, :, None] * bs + np.arange(bs)).reshape(ncell, -1).astype(PETSc.IntType)
    for r in rows:
        Minv.setValues(r, r, np.linalg.inv(M.getValues(r, r)), addv=PETSc.InsertMode.INSERT)
    Minv.assemble()
    M.destroy()
    return Minv


class PolymerStress:
    """The DQ1 polymer stress of a cell, advanced by DG/AB2.

    Args:
        cell: The cell.
        u: Velocity Function (read at every step).
        tau: The stress Function, in :func:`stress_space` (advanced in place).
        law: Constitutive module (name in forms/ or path), see ``forms/oldroyd_b.py``.
        eta_p: Polymer viscosity.
        lam: Relaxation time.
        law_params: The law's own parameters (its ``PARAMETERS``; missing ones take their
            defaults, :func:`fdsusp.laws.interface.resolve`).
        formulation: "stress" (advance tau) or "log" (advance Psi = log A, the law's
            ``conformation_source``; tau follows from it).

    eta_p, lam and the law's parameters enter the form as ``fem.Constant``s (``constants``),
    so other values compile nothing new.
    """

    def __init__(self, cell: Cell, u: fem.Function, tau: fem.Function, law="oldroyd_b",
                 eta_p=0.5, lam=1.0, law_params: dict | None = None,
                 formulation: str = "stress"):
        self.cell, self.u, self.tau = cell, u, tau
        self.formulation = formulation
        self.law = load(law) if isinstance(law, (str, Path)) else law
        self.law_params = resolve(self.law, law_params or {}, getattr(law, "__name__", law))
        self.law.check(eta_p=eta_p, lam=lam, **self.law_params)
        tr = load("transport")
        msh = cell.msh
        S = self.S = tau.function_space
        self.ext = {"lr": fem.Function(S), "tb": fem.Function(S)}
        s, t = ufl.TestFunction(S), ufl.TrialFunction(S)
        n = ufl.FacetNormal(msh)
        ds = ufl.Measure("ds", domain=msh, subdomain_data=cell.facet_tags)
        c = {"eta_p": fem.Constant(msh, PETSc.ScalarType(eta_p)),
             "lam": fem.Constant(msh, PETSc.ScalarType(lam)),
             **{k: fem.Constant(msh, PETSc.ScalarType(v)) for k, v in self.law_params.items()}}
        self.constants = c
        own = {k: v for k, v in c.items() if k not in ("eta_p", "lam")}
        if formulation == "log":
            lc = load("log_conformation")
            q = self.psi = fem.Function(S, name="psi")

            def relax(A):
                return self.law.conformation_source(A, c["lam"], **own)

            source = lc.convection(q, u, s) + lc.relaxation(q, relax, s)
            self._tau_of_psi = stress(self.law, lc.exp_sym(q), c["eta_p"], c["lam"], own)
        else:
            q, source = self.tau, self.law.rate(self.tau, u, s, **c)
        self.q = q                                      # what the update advances
        g = (source + tr.advection(q, u, s)
             + tr.upwind_interior(q, u, s, n)
             + tr.upwind_inflow(q, self.ext["lr"], u, s, n,
                                ds((SIDE_TAGS["left"], SIDE_TAGS["right"])))
             + tr.upwind_inflow(q, self.ext["tb"], u, s, n,
                                ds((SIDE_TAGS["top"], SIDE_TAGS["bottom"]))))
        self.g_form = compat.form(g)
        self.Minv = _block_inverse(S, compat.form(ufl.inner(t, s) * ufl.dx))
        self.g = fem.petsc.create_vector(self.g_form)
        self.rate_vec = self.Minv.createVecLeft()
        self.traces = {k: SideTrace(S, side, cell.vertices[k], cell.comm)
                       for k, side in cell.sides.items()}
        self.history = AB2()
        self._health: tuple | None = None
        self._tau_again = None          # tau(Psi) interpolated again (log formulation)

    def conformation(self, tau=None):
        """The law's conformation A of ``tau`` (default the stress) as UFL, with this stress's
        constants (:func:`fdsusp.laws.interface.conformation`, default I + lam/eta_p tau)."""
        c = dict(self.constants)
        eta_p, lam = c.pop("eta_p"), c.pop("lam")
        return conformation(self.law, self.tau if tau is None else tau, eta_p, lam, c)

    def destroy(self) -> None:
        """Free the PETSc matrix and vectors (see :meth:`fdsusp.fem.flow.Flow.destroy`)."""
        for obj in (self.Minv, self.g, self.rate_vec):
            obj.destroy()

    def health(self) -> tuple[float, float, float]:
        """The smallest eigenvalue of the conformation A over the DQ1 nodes of the cell, and
        the node (x, y) where it is, the same on every rank: among the nodes within
        :data:`HEALTH_TIES` (relative) of the smallest value the one of smallest x, then y,
        so that round-off (another solver, another partition) does not move it. Below 0, A
        has lost its positive definiteness."""
        S, comm = self.S, self.cell.comm
        if self._health is None:
            X = S.tabulate_dof_coordinates()[:, :2]
            A = fem.Function(S)
            self._health = (A, compat.interpolate_expr(A, self.conformation()),
                            np.round(X / (1e-9 * self.cell.h)))
        else:
            self._health[1]()
        A, _, key = self._health
        own = S.dofmap.index_map.size_local
        a, b, c = A.x.array.reshape(-1, 3)[:own].T       # symmetric storage s00, s01, s11
        low = (a + c) / 2 - np.hypot((a - c) / 2, b)
        least = comm.allreduce(float(low.min(initial=np.inf)), op=MPI.MIN)
        near = np.flatnonzero(low <= least + HEALTH_TIES * max(1.0, abs(least)))
        best = (np.inf, np.inf)
        if len(near):
            k = near[np.lexsort((key[near, 1], key[near, 0]))[0]]
            best = (key[k, 0], key[k, 1])
        x, y = min(comm.allgather(best))
        scale = 1e-9 * self.cell.h
        return least, x * scale, y * scale

    def largest(self) -> float:
        """The largest |eigenvalue| of tau_p over the DQ1 nodes of the cell (its spectral norm,
        the same on every rank; inf if it is not finite)."""
        own = self.S.dofmap.index_map.size_local
        a, b, c = self.tau.x.array.reshape(-1, 3)[:own].T      # symmetric storage
        with np.errstate(all="ignore"):
            norm = float((np.abs(a + c) / 2 + np.hypot((a - c) / 2, b)).max(initial=0.0))
        return self.cell.comm.allreduce(norm if math.isfinite(norm) else math.inf, op=MPI.MAX)

    def restart(self) -> None:
        """Forget the AB2 history (the next step is forward Euler)."""
        self.history.restart()

    def state(self) -> dict[str, np.ndarray]:
        """The arrays for a checkpoint (this rank's): tau (or Psi) and its AB2 history."""
        key = "psi" if self.formulation == "log" else "tau"
        out = {key: self.q.x.array}
        if self.history.previous is not None:
            out[f"{key}_rate_prev"] = self.history.previous
        return out

    def restore(self, arrays: dict[str, np.ndarray]) -> None:
        """Take the arrays of :meth:`state`.

        Raises:
            ValueError: they are those of the other formulation.
        """
        key = "psi" if self.formulation == "log" else "tau"
        if key not in arrays:
            raise ValueError(f"--resume: the checkpoint holds no {key}: it was written in the "
                             "other formulation (--formulation)")
        self.q.x.array[:] = arrays[key]
        self.history.previous = arrays.get(f"{key}_rate_prev")
        self._update_tau()

    def _update_tau(self) -> None:
        """In the log formulation, tau of Psi at the DQ1 nodes."""
        if self.formulation == "log":
            if self._tau_again is None:
                self._tau_again = compat.interpolate_expr(self.tau, self._tau_of_psi)
            else:
                self._tau_again()

    def update_images(self, frame: LeesEdwards) -> None:
        """Set the exterior stress on every side from its periodic image.

        The image trace is L2-projected onto the linear trace of each target edge, integrated
        exactly over the overlap pieces (for Gamma2/Gamma4 this is a copy).
        """
        c, shift = self.cell, frame.shift
        traces = {k: tr.gather(self.q.x.array) for k, tr in self.traces.items()}
        for target, source, sign, key in _IMAGES:
            tv, sv = c.vertices[target], c.vertices[source]
            period = c.sides[target].period
            seg = overlap.segments(tv, sv, sign * shift, period)
            st, ss, w = seg.local(tv, sv, sign * shift, period)
            src = traces[source][seg.source]                        # (nseg, 2, bs)
            val = np.einsum("asq,sab->sqb", overlap.p1_basis(ss), src)
            rhs = np.zeros((len(tv) - 1, 2, src.shape[2]))
            np.add.at(rhs, seg.target, np.einsum("asq,sq,sqb->sab", overlap.p1_basis(st), w, val))
            h = np.diff(tv)[:, None, None]
            proj = np.empty_like(rhs)
            proj[:, 0] = (2 / h[:, 0]) * (2 * rhs[:, 0] - rhs[:, 1])
            proj[:, 1] = (2 / h[:, 0]) * (2 * rhs[:, 1] - rhs[:, 0])
            tt = self.traces[target]
            arr = self.ext[key].x.array.reshape(-1, tt.bs)
            arr[tt.lo] = proj[tt.edge, 0]
            arr[tt.hi] = proj[tt.edge, 1]
        for f in self.ext.values():
            f.x.scatter_forward()

    def rate(self, frame: LeesEdwards) -> np.ndarray:
        """d tau/dt = M^{-1} g(u, tau) (or d Psi/dt) as this rank's owned array."""
        self.update_images(frame)
        with self.g.localForm() as loc:
            loc.set(0.0)
        fem.petsc.assemble_vector(self.g, self.g_form)
        self.g.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        self.Minv.mult(self.g, self.rate_vec)
        return self.rate_vec.getArray(readonly=True).copy()

    def step(self, dt: float, frame: LeesEdwards) -> None:
        """One AB2 step from (u^n, tau^n) in the frame at t^n (forward Euler the first time)."""
        r = self.rate(frame)
        self.q.x.array[:len(r)] += self.history.increment(r, dt)
        self.q.x.scatter_forward()
        self._update_tau()


class Newtonian:
    """No polymer stress: the "law" of a Newtonian fluid, whose viscosity eta_s + eta_p the
    flow carries. It has the methods of :class:`PolymerStress`, doing nothing."""

    tau = None

    def conformation(self, tau=None):
        return None

    def step(self, dt: float, frame: LeesEdwards) -> None:
        pass

    def restart(self) -> None:
        pass

    def state(self) -> dict[str, np.ndarray]:
        return {}

    def health(self) -> tuple[float, float, float]:
        return (np.nan, np.nan, np.nan)

    def largest(self) -> float:
        return np.nan

    def restore(self, arrays: dict[str, np.ndarray]) -> None:
        pass

    def destroy(self) -> None:
        pass
