"""A run of the cell in time (section 3.3.2): the flow, the polymer stress and the bodies.

t = 0: tau_p = 0, solve (44) for u, U, omega. Then every (macro) step dt: the centres by AB2
(42) with relocation (45); tau_p by DG/AB2 (43) in m substeps dt/m, each from the velocity
extrapolated linearly from u^n and u^(n-1) to its time and in the Lees-Edwards frame of its
time (m = 1: from (u^n, tau^n) at Delta^n, the paper's step); then (44) with X^{n+1},
tau^{n+1} at Delta^{n+1} = H int_0^t^{n+1} shear_rate (fdsusp.model.shear), with both-sides
diffusion if eta_x > 0 (docs/model.md, time stepping).

A particle-free cell has no bodies (:meth:`fdsusp.model.bodies.Bodies.none`) and a Newtonian
fluid no polymer stress (:class:`fdsusp.fem.polymer.Newtonian`): the step is the same for all.
The checks (:mod:`fdsusp.run.checks`: blow-up, overlap) watch every step; what a run writes is
the business of :class:`fdsusp.run.runner.Runner` and its observers.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict

from mpi4py import MPI

import numpy as np
import ufl
from dolfinx import fem

from fdsusp.fem import compat
from fdsusp.fem.bulk import bulk_stress, direct_stress, rheology
from fdsusp.fem.cell import SIDE_TAGS, Cell
from fdsusp.fem.flow import Flow
from fdsusp.fem.polymer import Newtonian, PolymerStress, stress_space
from fdsusp.fem.solvers import AUTO, default_solver
from fdsusp.model.bodies import net_forces
from fdsusp.model.frame import LeesEdwards
from fdsusp.parameters import COURANT_MAX, Parameters
from fdsusp.parameters.groups import SUBSTEPS_MAX
from fdsusp.run.checkpoint import EQUATIONS, check_parameters, check_time
from fdsusp.run.checks import BlowUp, BlowUpError, Overlap, blow_up
from fdsusp.run.output import COLUMNS, trace_A
from fdsusp.run.preflight import STEPS_MAX

__all__ = ["BlowUpError", "Simulation"]

#: Both-sides diffusion where there is no u^(n-1) (the first solve, after a jump of the
#: rate): at most this many solves with u_x = the last u, until u changes by at most
#: BSD_START_TOL of |u|max (the plain (44), a fixed point of the iteration).
BSD_START_SOLVES = 200
BSD_START_TOL = 1e-12
#: substeps "auto" lowers the substep count only when the measured Courant number would
#: stay below this fraction of its limit (it raises it at once): the count seldom changes.
SUBSTEPS_LOWER_AT = 0.7

#: The stress components reported also by part (hydrodynamic, direct) when bodies repel.
DIRECT = ("sigma11", "sigma22", "sigma12")


def _non_finite(err: ValueError) -> bool:
    """Whether an error of a solve is SciPy's refusal of a non-finite array (its dense
    factorisations and solves check their input: ``array must not contain infs or NaNs``)."""
    return "infs or NaNs" in str(err)


class Simulation:
    """A run of the cell, in memory: it steps and reports, and writes no files.

    Args:
        params: The parameters; checked before anything is built.
        comm: Communicator.

    Attributes:
        cell: The mesh and its sides.
        flow: u, p, e and the saddle solver (:class:`fdsusp.fem.flow.Flow`).
        polymer: The polymer stress (:class:`fdsusp.fem.polymer.PolymerStress`), or
            :class:`fdsusp.fem.polymer.Newtonian`.
        bodies: The rigid bodies (:class:`fdsusp.model.bodies.Bodies`; none for a
            particle-free cell).
        checks: Observers of every step that stop a run gone wrong (:mod:`fdsusp.run.checks`).
        step: The step now; ``start``: where the last :meth:`advance` began.
        substeps: The stress substeps of the next macro step (chosen after every solve for
            ``substeps = "auto"``).
        u_prev: u^(n-1), this rank's array (None at the first step, after a jump of the rate
            and when neither substeps nor both-sides diffusion need it).
    """

    def __init__(self, params: Parameters, comm=None):
        if not isinstance(params, Parameters):
            raise TypeError(f"Simulation(params): a {type(params).__name__} where a "
                            "fdsusp.Parameters goes; give Parameters.of(...) (flat names) or "
                            "Parameters(fluid=..., ...)")
        if comm is not None and not isinstance(comm, MPI.Comm):
            raise TypeError(f"Simulation(comm=...): a {type(comm).__name__} where an MPI "
                            "communicator goes (mpi4py's MPI.COMM_WORLD, or None for it)")
        params.check()
        comm = MPI.COMM_WORLD if comm is None else comm
        self.params, self.comm = params, comm
        P, N, F = params, params.numerics, params.fluid
        self.cell = Cell(comm, N.n, N.L, N.H)
        self.bodies = P.bodies()
        options = dict(N.petsc_options) or None
        solver = N.solver if N.solver != AUTO else default_solver(len(self.bodies), N.n,
                                                                 comm.size)
        if F.newtonian:
            self.flow = Flow(self.cell, F.eta_s, F.eta_p, None, devss=False,
                             solver_options=options, solver=solver)
            self.polymer: PolymerStress | Newtonian = Newtonian()
        else:
            tau = fem.Function(stress_space(self.cell.msh), name="tau_p")
            self.flow = Flow(self.cell, F.eta_s, F.eta_p, tau, solver_options=options,
                             solver=solver, eta_x=N.eta_x)
            # the velocity the stress update sees: u^n, or extrapolated inside a macro step
            self.u_stress = fem.Function(self.flow.V, name="u_stress")
            self.polymer = PolymerStress(self.cell, self.u_stress, tau, F.law, F.eta_p, P.lam,
                                         F.law_params, F.formulation)
        self.shear = P.shear.history
        self.frame0 = LeesEdwards(N.L, N.H)
        self.checks = [BlowUp(), Overlap()]
        self.step = self.start = 0
        self.substeps = P.substeps
        self.u_prev: np.ndarray | None = None
        self.converge_u_x = True                       # both-sides diffusion: no u^(n-1)
        self._law_limit = math.inf if F.newtonian else P.law_limit()
        self.solved = False                            # the current step's row is out
        self.closed = False                            # close() freed the solver
        self._trA: tuple | None = None                # picture samples: k, X, cells, pixel
        self._side_mean: list | None = None            # the forms of the balanced frame

    @property
    def tau(self) -> fem.Function | None:
        """The polymer stress (None for a Newtonian fluid)."""
        return self.polymer.tau

    @property
    def columns(self) -> list[str]:
        """Time-series columns: the bulk rheology; with the repulsion on, the hydrodynamic and
        direct parts of the stress (``sigma11_hyd``, ..., ``sigma12_direct``: the columns
        sigma11, sigma22, sigma12 are their sums); then x, y, u, v, omega and angle (radians,
        counter-clockwise from the flow direction) of each body."""
        parts = ([f"{k}_{part}" for part in ("hyd", "direct") for k in DIRECT]
                 if self.params.particles.repulsion > 0 else [])
        return COLUMNS + parts + [f"{c}_{i}" for i in range(len(self.bodies))
                                  for c in ("x", "y", "u", "v", "omega", "angle")]

    @property
    def time(self) -> float:
        return self.step * self.params.numerics.dt

    @property
    def strain(self) -> float:
        """The nominal strain shear_rate * t now."""
        return self.params.shear.rate * self.time

    def frame_at(self, step: int) -> LeesEdwards:
        """The Lees-Edwards frame at a step: Delta* = (H int_0^t shear_rate) mod L and the
        rate at t."""
        return self.frame_at_time(step * self.params.numerics.dt)

    def frame_at_time(self, t: float) -> LeesEdwards:
        """The Lees-Edwards frame at time t (:meth:`frame_at`), also between steps."""
        return self.frame0.at(self.frame0.offset(self.shear.strain(t)), self.shear.rate(t))

    @property
    def frame(self) -> LeesEdwards:
        return self.frame_at(self.step)

    @property
    def shift(self) -> float:
        return self.frame.shift

    def steps_to(self, strain: float | None) -> int:
        """The step of a nominal strain (None: the final strain of the parameters).

        Raises:
            ValueError: a strain that is no finite number, or more than
                :data:`fdsusp.run.preflight.STEPS_MAX` steps beyond the current one (named
                ``until``, as :meth:`advance` takes it).
        """
        if strain is None:
            return self.params.steps
        if isinstance(strain, bool) or not isinstance(strain, numbers.Real) \
                or not math.isfinite(strain):
            raise ValueError(f"until = {strain!r}: give the strain to step to, a finite number")
        step = self.params.steps_to(strain)
        if step - self.step > STEPS_MAX:
            raise ValueError(f"until = {strain:g}: {step - self.step:.3g} steps from step "
                             f"{self.step}, more than {STEPS_MAX:.0e}")
        return step

    def strain_of(self, step: int) -> float:
        """The nominal strain of a step."""
        return self.params.strain_of(step)

    def solve(self) -> dict[str, float]:
        """Solve the flow at the current step; return its time-series row (the bulk stress,
        the rheology and the bodies' motion), after the checks."""
        self._open()
        P, frame, b = self.params, self.frame, self.bodies
        forced = P.particles.repulsion > 0
        if forced:
            pairs = b.pair_forces(frame, P.particles.repulsion, P.particles.repulsion_range)
            b.push(net_forces(*pairs[:2]))
        if isinstance(self.polymer, PolymerStress):   # a non-finite load: a blow-up, whatever
            q = self.polymer.q.x.array                # the solver
            if not self.comm.allreduce(bool(np.isfinite(q).all()), op=MPI.LAND):
                raise blow_up(self, "the polymer stress is not finite after its update "
                              "(before the flow solve)")
        try:
            U, omega = self.solve_flow(frame, b)
        except ValueError as err:      # SciPy's dense solves check their arrays (the Schur
            if not _non_finite(err):   # complement of the bodies): a blow-up, whatever met it
                raise
            raise blow_up(self, f"the flow solve met a non-finite value ({err})") from None
        if P.numerics.frame == "balanced":
            U = self._balance(U)
        if P.numerics.auto_substeps:
            self.substeps = self.choose_substeps()
        b.take(U, omega)
        s = bulk_stress(self.flow.multipliers, self.flow.constraints, self.cell.vertices["top"],
                        frame, b.forces if forced else None, b.centers,
                        self.flow.mean_pressure())
        parts = {}
        if forced:
            d = direct_stress(*pairs, frame)
            parts = {**{f"{k}_hyd": v for k, v in s.items() if k in DIRECT},
                     **{f"{k}_direct": d[k] for k in DIRECT}}
            s = {k: v + d[k] for k, v in s.items()}
        r = rheology(s, P.fluid.eta0, P.fluid.eta_p, P.lam, P.shear.rate)
        if P.fluid.newtonian:
            r["psi1_r"] = math.nan
        low, x, y = self.polymer.health()
        row = {"time": self.time, "strain": self.strain, "shift": frame.shift,
               "shear_rate": frame.rate, **s, **r, "A_min": low, "A_min_x": x, "A_min_y": y,
               "courant": self.courant(), "coupling": self.coupling(), **parts}
        for i in range(len(b)):
            row.update({f"x_{i}": b.centers[i, 0], f"y_{i}": b.centers[i, 1],
                        f"u_{i}": b.U[i, 0], f"v_{i}": b.U[i, 1], f"omega_{i}": b.omega[i],
                        f"angle_{i}": b.angles[i]})
        for c in self.checks:
            c.row(self, row)
        self.solved = True
        return row

    def solve_flow(self, frame: LeesEdwards, b) -> tuple[np.ndarray, np.ndarray]:
        """Solve (44) (:meth:`fdsusp.fem.flow.Flow.solve`). With both-sides diffusion the load
        holds u_x, the step's 2 u^n - u^(n-1) (:meth:`next_step`); where there is none (the
        first solve, after a jump of the rate) the solve is repeated with u_x = the last u
        until u stops changing, which is the plain (44)."""
        flow = self.flow
        if flow.u_x is None or not self.converge_u_x:
            return flow.solve(frame, b)
        for _ in range(BSD_START_SOLVES):
            flow.u_x.x.array[:] = flow.u_h.x.array
            U, omega = flow.solve(frame, b)
            change = np.abs(flow.u_h.x.array - flow.u_x.x.array).max(initial=0.0)
            size = np.abs(flow.u_h.x.array).max(initial=0.0)
            change, size = (self.comm.allreduce(x, op=MPI.MAX) for x in (change, size))
            if change <= BSD_START_TOL * size:
                break
        self.converge_u_x = False
        return U, omega

    def _speed(self, u: np.ndarray) -> float:
        """|u|max over the cell of a velocity array (inf if not finite)."""
        uv = u.reshape(-1, 2)
        with np.errstate(all="ignore"):
            speed = float(np.sqrt((uv**2).sum(axis=1)).max(initial=0.0))
        return self.comm.allreduce(speed if math.isfinite(speed) else math.inf, op=MPI.MAX)

    @property
    def substep(self) -> float:
        """The stress substep dt / m of the next macro step."""
        return self.params.numerics.dt / self.substeps

    def courant(self) -> float:
        """The measured Courant number |u_h|max dt_s / h of the solved velocity (inf if it is
        not finite) with dt_s the substep (:attr:`substep`), which the next stress update
        sees."""
        return self._speed(self.flow.u_h.x.array) * self.substep / self.cell.h

    def choose_substeps(self) -> int:
        """The substep count of the next macro step for ``substeps = "auto"``: the least m
        that keeps the Courant number of the fastest velocity the substeps see (u^n and its
        extrapolation 2 u^n - u^(n-1) to the step's end) within
        :data:`fdsusp.parameters.COURANT_MAX` and the substep within the law's limit; it is
        raised at once, lowered only when the smaller count stays below
        :data:`SUBSTEPS_LOWER_AT` of the limit (hysteresis)."""
        N = self.params.numerics
        un = self.flow.u_h.x.array
        speed = self._speed(un)
        if self.u_prev is not None:
            speed = max(speed, self._speed(2 * un - self.u_prev))
        if not math.isfinite(speed):
            return self.substeps                       # the blow-up check stops the run
        law = self._law_limit
        courant = speed * N.dt / self.cell.h
        need, low = (max(1, math.ceil(courant / (f * COURANT_MAX)), math.ceil(N.dt / law))
                     for f in (1.0, SUBSTEPS_LOWER_AT))
        m = need if need > self.substeps else min(low, self.substeps)
        return min(m, SUBSTEPS_MAX)

    def coupling(self) -> float:
        """The measured coupling number dt |tau_p|max / eta_s of the macro step dt (the
        spectral norm's largest value over the cell; nan for a Newtonian fluid): the explicit
        update of a stress that the flow answers goes unstable beyond about
        :data:`fdsusp.parameters.COUPLING_MEASURED_MAX`, with both-sides diffusion beyond
        :data:`fdsusp.parameters.COUPLING_BSD_MEASURED_MAX` (docs/blowups.md)."""
        largest, eta_s = self.polymer.largest(), self.params.fluid.eta_s
        if math.isnan(largest):
            return math.nan
        return self.params.numerics.dt * largest / eta_s if eta_s > 0 else math.inf

    def _balance(self, U: np.ndarray) -> np.ndarray:
        """Move the solution into the balanced frame (:class:`fdsusp.parameters.Numerics`):
        add c to u and to the bodies' U, c = -(mean u over Gamma3 + over Gamma1) / 2, each
        component: c_x centres the sides' mean x velocities at +-shear_rate H/2, c_y makes
        the mean flow across them zero. Neither depends on where the cell's sides x = 0, L
        fall (docs/model.md, the velocity reference); return the bodies' U."""
        if self._side_mean is None:
            ds = ufl.Measure("ds", domain=self.cell.msh, subdomain_data=self.cell.facet_tags)
            sides = (SIDE_TAGS["top"], SIDE_TAGS["bottom"])
            self._side_mean = [compat.form(self.flow.u_h[i] * ds(sides)) for i in range(2)]
        c = -0.5 * np.array([self.comm.allreduce(fem.assemble_scalar(f), op=MPI.SUM)
                             for f in self._side_mean]) / self.params.numerics.L
        self.flow.u_h.x.array.reshape(-1, 2)[:] += c
        U = np.array(U, dtype=float).reshape(-1, 2)
        U += c
        return U

    def next_step(self) -> dict[str, float]:
        """One time step: the centres, the stress, then the flow; its row.

        Raises:
            OverlapError: two bodies (or images) overlap after the move.
            BlowUpError: the solution went non-finite or exploded.
        """
        self._open()
        dt = self.params.numerics.dt
        if self.shear.jumps(self.time - dt, self.time):
            # u^n and u^(n-1) lie on either side of a jump of the rate: restart AB2, and
            # neither extrapolate from u^(n-1) nor balance both-sides diffusion on it
            self.bodies.restart()
            self.polymer.restart()
            self.u_prev = None
            self.converge_u_x = True
        self.bodies.advance(dt, self.frame.at(shift=self.frame_at(self.step + 1).shift))
        self.advance_stress()
        self.pass_velocity()
        self.step += 1
        self.solved = False
        for c in self.checks:
            c.moved(self)
        return self.solve()

    def pass_velocity(self) -> None:
        """Hand u^n on to the next solve, after the stress update of a macro step: both-sides
        diffusion's explicit side u_x = 2 u^n - u^(n-1) (u^n without u^(n-1)), and u^n kept
        as the next step's u^(n-1)."""
        un = self.flow.u_h.x.array
        if self.flow.u_x is not None and not self.converge_u_x:
            self.flow.u_x.x.array[:] = un if self.u_prev is None else 2 * un - self.u_prev
        if self.keeps_u_prev:
            self.u_prev = un.copy()

    @property
    def keeps_u_prev(self) -> bool:
        """Whether a step needs u^(n-1): substeps (to extrapolate the velocity) or both-sides
        diffusion (its explicit side)."""
        N = self.params.numerics
        return N.substeps != 1 or N.eta_x > 0

    def advance_stress(self, dt: float | None = None, frame: LeesEdwards | None = None) -> None:
        """The stress from t^n to t^n + dt in m = :attr:`substeps` DG/AB2 substeps of dt/m,
        the k-th in the Lees-Edwards frame of its time t^n + k dt/m with the velocity

            u^n + (k/m) (u^n - u^(n-1)),

        extrapolated linearly from the last two solves (u^n alone without u^(n-1)). The AB2
        history is the rate of the substep before, across macro steps. m = 1 is the plain
        step (43).

        Args:
            dt: The macro step (default: the run's).
            frame: One frame for every substep (default: each its own): the twin runs of
                benchmarks/coupled_modes.py, which do not advance the time.
        """
        if self.params.fluid.newtonian:
            return
        m, dt = self.substeps, self.params.numerics.dt if dt is None else dt
        un, prev = self.flow.u_h.x.array, self.u_prev
        for k in range(m):
            self.u_stress.x.array[:] = un if k == 0 or prev is None else \
                un + (k / m) * (un - prev)
            at = frame or (self.frame if k == 0 else self.frame_at_time(self.time + k * dt / m))
            self.polymer.step(dt / m, at)

    def rows(self, until: float | None = None):
        """Yield the time-series rows from the current step to the strain ``until`` (None:
        the final strain of the parameters), writing no files: first the current step's,
        unless it was yielded already (or restored from a checkpoint)."""
        self._open()
        end = self.steps_to(until)
        self.start = self.step
        if not self.solved:
            yield self.solve()
        while self.step < end:
            yield self.next_step()

    def advance(self, until: float | None = None, observers=()) -> dict[str, float] | None:
        """Step to the strain ``until`` (None: the final strain of the parameters), telling
        each observer of every row (:class:`fdsusp.run.observers.Observer`); return the last row
        (None if there was no step to make). Call it again to go on."""
        row = None
        for row in self.rows(until):
            for o in observers:
                o.row(self, row)
        return row

    def picture(self, samples: int | None = None) -> dict | None:
        """What a picture of tr A shows, on rank 0 (None on the others): the keywords of
        :func:`fdsusp.post.pictures.snapshot` but the file.

        tr A is sampled from the DQ1 stress itself, ``samples`` x ``samples`` points per cell
        (at the centres of equal sub-cells; default: about 400 across the cell), so the
        picture shows its variation inside the cells and its jumps between them.
        """
        P, comm, msh = self.params, self.comm, self.cell.msh
        n, L, H = P.numerics.n, P.numerics.L, P.numerics.H
        if P.fluid.newtonian:                      # no tr A: the bodies alone
            return None if comm.rank else self._bodies_shot(np.zeros((0, 0)), "Newtonian")
        k = samples or max(2, -(-400 // n))
        if self._trA is None or self._trA[0] != k:
            t = (np.arange(k) + 0.5) / k
            X = np.column_stack([np.repeat(t, k), np.tile(t, k)])
            cells = np.arange(msh.topology.index_map(2).size_local, dtype=np.int32)
            x = compat.evaluate(ufl.SpatialCoordinate(msh), X, msh, cells).reshape(-1, 2)
            pixel = np.floor(x / [L / (n * k), H / (n * k)]).astype(int)
            pixel = np.clip(pixel, 0, n * k - 1)
            self._trA = (k, X, cells, pixel)
        k, X, cells, pixel = self._trA
        values = compat.evaluate(trace_A(self.tau, self.polymer.conformation), X, msh, cells)
        parts = comm.gather((pixel, values.ravel()), root=0)
        if comm.rank != 0:
            return None
        image = np.zeros((n * k, n * k))
        for ij, v in parts:
            image[ij[:, 1], ij[:, 0]] = v
        return self._bodies_shot(image, f"We {P.fluid.we:g}")

    def _bodies_shot(self, image: np.ndarray, fluid: str) -> dict:
        """A picture's keywords: the samples ``image`` with the bodies over them."""
        P, b = self.params, self.bodies
        shot = dict(values=image, L=P.numerics.L, H=P.numerics.H, shift=self.shift,
                    title=f"strain {self.strain:.4g}, {fluid}", centers=b.centers,
                    radii=b.reach)
        if not len(b):
            return shot
        return dict(shot, outlines=b.outlines(), points=b.points_in_cell(self.frame)[0])

    def snapshot(self, png) -> None:
        """Write a PNG of tr A with the bodies (:meth:`picture`,
        :func:`fdsusp.post.pictures.snapshot`)."""
        shot = self.picture()
        if shot is not None:
            from fdsusp.post.pictures import snapshot

            snapshot(png=png, **shot)

    def close(self) -> None:
        """Free the solver's PETSc objects (the state stays readable; the run cannot go on).
        Call it when running many simulations in one process (benchmarks/memory.py)."""
        self.flow.destroy()
        self.polymer.destroy()
        self.closed = True

    def _open(self) -> None:
        if self.closed:
            raise RuntimeError("Simulation.close() freed this simulation's solver: it cannot "
                               "step or solve again (make a new Simulation, or resume it "
                               "from its checkpoint)")

    def state(self) -> tuple[dict, dict[str, np.ndarray]]:
        """What a checkpoint holds: (facts, this rank's arrays) of the current step, after its
        solve; the arrays alike on every rank are :meth:`shared_state`'s."""
        msh = self.cell.msh
        ncell = msh.topology.index_map(msh.topology.dim).size_local
        arrays = {"cells": np.asarray(msh.topology.original_cell_index[:ncell]),
                  **self.flow.state(), **self.polymer.state(), **self.bodies.state()}
        if self.u_prev is not None:
            arrays["flow_u_prev"] = self.u_prev
        info = {"step": self.step, "time": self.time, "strain": self.strain,
                "shift": self.shift, "solver": self.flow.solver.name,
                "parameters": asdict(self.params), "equations": EQUATIONS}
        if self.params.numerics.auto_substeps and isinstance(self.polymer, PolymerStress):
            info["substeps"] = self.substeps
            info["substep_prev"] = self.polymer.history.dt
        return info, arrays

    def shared_state(self) -> dict[str, np.ndarray] | None:
        """The large arrays of a checkpoint kept once for all ranks, if they changed since
        the last call (the Schur solver's cache), else None."""
        return self.flow.solver.shared_state()

    def restore(self, info: dict, arrays: dict[str, np.ndarray],
                shared: dict[str, np.ndarray]) -> None:
        """Take the state of a checkpoint (:meth:`state`, :meth:`shared_state`).

        Raises:
            ValueError: the checkpoint does not fit this run's mesh and partition.
        """
        check_parameters(info, self.params)           # the same on every rank
        msh = self.cell.msh
        ncell = msh.topology.index_map(msh.topology.dim).size_local
        cells = np.asarray(msh.topology.original_cell_index[:ncell])
        fits = np.array_equal(arrays.get("cells"), cells) and self.flow.fits(arrays)
        if not self.comm.allreduce(fits, op=MPI.LAND):
            raise ValueError("--resume: the checkpoint was written on another mesh or "
                             "partition of it; resume with the same parameters and ranks")
        own = {**self.polymer.state(), **self.bodies.state()}
        wrong = sorted(k for k, v in own.items() if k in arrays and v is not None
                       and np.shape(arrays[k]) != np.shape(v))
        missing = sorted(k for k in ("centers", "angles", "U", "omega")
                         if len(self.bodies) and k not in arrays)
        wrong = self.comm.allreduce(wrong + missing, op=MPI.SUM)
        if wrong:
            raise ValueError(f"--resume: the checkpoint's {', '.join(sorted(set(wrong)))} do "
                             "not fit this run (other disks or another law?); resume with the "
                             "same parameters")
        check_time(info["time"], int(info["step"]), self.params.numerics.dt)
        self.flow.restore(info["solver"], {**shared, **arrays})
        self.polymer.restore(arrays)
        self.bodies.restore(arrays)
        self.u_prev = arrays.get("flow_u_prev")
        self.converge_u_x = False
        if self.params.numerics.auto_substeps and isinstance(self.polymer, PolymerStress):
            self.substeps = int(info["substeps"])
            self.polymer.history.dt = info["substep_prev"]
        self.step = int(info["step"])
        self.solved = True
