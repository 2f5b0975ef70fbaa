"""A run of the cell in time (section 3.3.2), with or without disks.

t = 0: tau_p = 0, solve (44) for u, U, omega. Then every step: the centres by AB2 (42) with
relocation (45), tau_p by DG/AB2 (43) from (u^n, tau^n) at Delta^n, then (44) with X^{n+1},
tau^{n+1} at Delta^{n+1} = H int_0^t^{n+1} shear_rate (fdsusp.shear).
"""

from __future__ import annotations

import math
import platform
import sys
import time
import traceback

from mpi4py import MPI

import dolfinx
import numpy as np
import ufl
from dolfinx import fem

from fdsusp import compat
from fdsusp.bulk import bulk_stress, rheology
from fdsusp.cell import Cell
from fdsusp.checkpoint import Checkpoints
from fdsusp.flow import Flow
from fdsusp.frame import LeesEdwards
from fdsusp.output import COLUMNS, Film, RunOutput, trace_A
from fdsusp.parameters import COURANT_MAX, DT_COUPLING_MAX, DT_LAM_MAX, Parameters
from fdsusp.particles import OverlapError
from fdsusp.polymer import PolymerStress, stress_space
from fdsusp.saddle import SaddleSolver
from fdsusp.schur import SchurSolver

__all__ = ["BlowUpError", "Simulation", "abort"]

#: A stress beyond this many times eta0 * shear_rate * max(1, We), or a velocity beyond this
#: many times shear_rate * max(L, H), counts as a blow-up.
BLOWUP = 1e6
#: Seconds of work between checkpoints when ``checkpoint_every`` is None.
CHECKPOINT_SECONDS = 300.0


class BlowUpError(FloatingPointError):
    """The solution went non-finite or exploded."""


def abort(comm) -> None:
    """Under MPI, print the exception being handled and end every rank (MPI_Abort), rather
    than leave the others waiting in a collective call; serially, do nothing."""
    if comm.size == 1:
        return
    print(f"rank {comm.rank} of {comm.size}:", file=sys.stderr)
    traceback.print_exc()
    sys.stderr.flush()
    comm.Abort(1)


class Simulation:
    """A run of the cell.

    Args:
        params: The parameters; checked before anything is built or written.
        comm: Communicator.
    """

    def __init__(self, params: Parameters, comm):
        params.check()
        self.params, self.comm = params, comm
        P = params
        self.cell = Cell(comm, P.n, P.L, P.H)
        self.disks = P.make_disks() if len(P.disks) else None
        self.tau, self.polymer = None, None
        if P.newtonian:
            self.flow = Flow(self.cell, P.eta_s, P.eta_p, None, devss=False, solver=P.solver)
        else:
            self.tau = fem.Function(stress_space(self.cell.msh), name="tau_p")
            self.flow = Flow(self.cell, P.eta_s, P.eta_p, self.tau, solver=P.solver)
            self.polymer = PolymerStress(self.cell, self.flow.u_h, self.tau, P.law, P.eta_p,
                                         P.lam, P.law_params)
        self.shear = P.history
        self.frame0 = LeesEdwards(P.L, P.H)
        self.step = self.start = 0                     # the step now, and where run() began
        self._saved_refills = -1                       # the Schur cache's, at the last save
        self._trA: tuple | None = None                # picture samples: k, X, cells, pixel

    @property
    def columns(self) -> list[str]:
        """Time-series columns: the bulk rheology, then x, y, u, v, omega of each disk."""
        n = len(self.disks) if self.disks is not None else 0
        return COLUMNS + [f"{c}_{i}" for i in range(n) for c in ("x", "y", "u", "v", "omega")]

    @property
    def time(self) -> float:
        return self.step * self.params.dt

    def frame_at(self, step: int) -> LeesEdwards:
        """The Lees-Edwards frame at a step: Delta* = (H int_0^t shear_rate) mod L and the
        rate at t."""
        t = step * self.params.dt
        return self.frame0.at(self.frame0.offset(self.shear.strain(t)), self.shear.rate(t))

    @property
    def frame(self) -> LeesEdwards:
        return self.frame_at(self.step)

    @property
    def shift(self) -> float:
        return self.frame.shift

    def solve(self) -> dict[str, float]:
        """Solve the flow at the current step; return the bulk stress, rheology and disks."""
        P, frame = self.params, self.frame
        if self.disks is not None and P.repulsion > 0:
            self.disks.push(self.disks.repulsion(frame, P.repulsion, P.repulsion_range))
        motion = self.flow.solve(frame, self.disks)
        if motion is not None:
            self.disks.take(*motion)
        self._check_health()
        s = bulk_stress(self.flow.multipliers, self.flow.constraints, self.cell.vertices["top"],
                        frame)
        r = rheology(s, P.eta0, P.eta_p, P.lam, P.shear_rate)
        if P.newtonian:
            r["psi1_r"] = math.nan
        row = {"time": self.time, "strain": P.shear_rate * self.time, "shift": frame.shift,
               "shear_rate": frame.rate, **s, **r}
        bad = sorted(k for k, v in row.items() if not math.isfinite(v) and k != "psi1_r")
        if self.comm.allreduce(len(bad)):
            self._blow_up("the bulk stress (" + ", ".join(bad) + ") is not finite")
        if self.disks is not None:
            d = self.disks
            for i in range(len(d)):
                row.update({f"x_{i}": d.centers[i, 0], f"y_{i}": d.centers[i, 1],
                            f"u_{i}": d.U[i, 0], f"v_{i}": d.U[i, 1], f"omega_{i}": d.omega[i]})
        return row

    def _check_health(self) -> None:
        """Raise BlowUpError if the stress or the velocity (or a disk's) is not finite or
        beyond :data:`BLOWUP` times its scale."""
        P = self.params
        checks = [("the velocity u", self.flow.u_h.x.array, P.shear_rate * max(P.L, P.H))]
        if self.tau is not None:
            checks.append(("the polymer stress tau_p", self.tau.x.array,
                           P.eta0 * P.shear_rate * max(1.0, P.we)))
        if self.disks is not None:
            checks.append(("the disk velocities", np.concatenate(
                [self.disks.U.ravel(), self.disks.omega * max(P.L, P.H)]),
                P.shear_rate * max(P.L, P.H)))
        big = np.array([np.max(np.abs(a), initial=0.0) for _, a, _ in checks])
        big[np.isnan(big)] = np.inf                     # MPI's MAX may drop a NaN
        self.comm.Allreduce(MPI.IN_PLACE, big, op=MPI.MAX)
        for (what, _, scale), m in zip(checks, big):
            if not m <= BLOWUP * abs(scale):
                self._blow_up(f"{what} is {'not finite' if not math.isfinite(m) else 'exploding'}"
                              f" (max |.| = {m:.3g}, its scale {abs(scale):.3g})")

    def _blow_up(self, what: str):
        P = self.params
        strain = P.shear_rate * self.time
        over = []
        if P.courant > COURANT_MAX:
            over.append(f"Courant number {P.courant:.3g} > {COURANT_MAX}")
        if not P.newtonian and P.dt > DT_LAM_MAX * P.lam:
            over.append(f"dt > {DT_LAM_MAX} lam = {DT_LAM_MAX * P.lam:g} (We = {P.we:g})")
        if not P.newtonian and P.disks and P.dt > P.dt_coupling:
            over.append(f"dt > {DT_COUPLING_MAX} lam / (1 + eta_p/eta_s) = "
                        f"{P.dt_coupling:.4g} with disks")
        if over:
            cause = (f"dt = {P.dt:g} is beyond the explicit stability limits "
                     f"({', '.join(over)}) that --allow-large-dt skipped: reduce dt")
        elif not P.newtonian:
            cause = (f"the stress grows without bound at We = {P.we:g}: try a smaller dt "
                     f"(now {P.dt:g}), a finer mesh (n = {P.n}) or a lower We")
        else:
            cause = f"try a smaller dt (now {P.dt:g})"
        raise BlowUpError(f"blow-up at step {self.step} (strain {strain:.4g}): {what}; likely "
                          f"cause: {cause}")

    def advance(self) -> dict[str, float]:
        """One time step: the centres, the stress, then the flow.

        Raises:
            OverlapError: two disks (or images) overlap after the move.
        """
        P = self.params
        if self.shear.jumps(self.time - P.dt, self.time):
            # u^n and u^(n-1) lie on either side of a jump of the rate: restart AB2
            if self.disks is not None:
                self.disks.restart()
            if self.polymer is not None:
                self.polymer.history.restart()
        if self.disks is not None:
            self.disks.advance(P.dt, self.frame.at(shift=self.frame_at(self.step + 1).shift))
        if self.polymer is not None:
            self.polymer.step(P.dt, self.frame)
        self.step += 1
        if self.disks is not None and len(self.disks) > 1:
            gaps = self.disks.gaps(self.frame)
            i, j = np.unravel_index(np.argmin(gaps), gaps.shape)
            if gaps[i, j] <= 0:
                raise OverlapError(f"disks {min(i, j)} and {max(i, j)} overlap at strain "
                                   f"{P.shear_rate * self.time:.4g} (step {self.step}, gap "
                                   f"{gaps[i, j]:.3g}); the run stops here")
        return self.solve()

    def picture(self, samples: int | None = None) -> dict | None:
        """What a picture of tr A shows, on rank 0 (None on the others): the keywords of
        :func:`fdsusp.pictures.snapshot` but the file.

        tr A is sampled from the DQ1 stress itself, ``samples`` x ``samples`` points per cell
        (at the centres of equal sub-cells; default: about 400 across the cell), so the
        picture shows its variation inside the cells and its jumps between them.
        """
        P, comm, msh = self.params, self.comm, self.cell.msh
        k = samples or max(2, -(-400 // P.n))
        if self._trA is None or self._trA[0] != k:
            t = (np.arange(k) + 0.5) / k
            X = np.column_stack([np.repeat(t, k), np.tile(t, k)])
            cells = np.arange(msh.topology.index_map(2).size_local, dtype=np.int32)
            x = compat.evaluate(ufl.SpatialCoordinate(msh), X, msh, cells).reshape(-1, 2)
            pixel = np.floor(x / [P.L / (P.n * k), P.H / (P.n * k)]).astype(int)
            pixel = np.clip(pixel, 0, P.n * k - 1)
            self._trA = (k, X, cells, pixel)
        k, X, cells, pixel = self._trA
        values = compat.evaluate(trace_A(self.tau, self.polymer.conformation), X, msh, cells)
        parts = comm.gather((pixel, values.ravel()), root=0)
        if comm.rank != 0:
            return None
        image = np.zeros((P.n * k, P.n * k))
        for ij, v in parts:
            image[ij[:, 1], ij[:, 0]] = v
        shot = dict(values=image, L=P.L, H=P.H, shift=self.shift,
                    title=f"strain {P.shear_rate * self.time:.4g}, We {P.we:g}")
        d = self.disks
        if d is None:
            return dict(shot, centers=np.zeros((0, 2)), radii=np.zeros(0))
        return dict(shot, centers=d.centers, radii=d.reach, outlines=d.outlines(),
                    points=d.points_in_cell(self.frame)[0])

    def snapshot(self, png) -> None:
        """Write a PNG of tr A with the disks (:meth:`picture`,
        :func:`fdsusp.pictures.snapshot`)."""
        shot = self.picture()
        if shot is not None:
            from fdsusp.pictures import snapshot

            snapshot(png=png, **shot)

    def close(self) -> None:
        """Free the solver's PETSc objects (the state stays readable; the run cannot go on).
        Call it when running many simulations in one process (benchmarks/memory.py)."""
        self.flow.destroy()
        if self.polymer is not None:
            self.polymer.destroy()

    def rows(self, resume: bool = False):
        """Yield the time-series rows from the current step to the end, writing no files
        (with ``resume``, the current step's row is not repeated: the state is that of
        :meth:`restore`)."""
        if not resume:
            yield self.solve()
        while self.step < self.params.steps:
            yield self.advance()

    def state(self) -> tuple[dict, dict[str, np.ndarray]]:
        """What a checkpoint holds: (facts, this rank's arrays) of the current step, after its
        solve."""
        msh = self.cell.msh
        ncell = msh.topology.index_map(msh.topology.dim).size_local
        arrays = {"cells": np.asarray(msh.topology.original_cell_index[:ncell])}
        for f in self.flow.fields:
            arrays[f"flow_{f.name}"] = f.x.array
        if self.tau is not None:
            arrays["tau"] = self.tau.x.array
            if self.polymer.history.previous is not None:
                arrays["tau_rate_prev"] = self.polymer.history.previous
        if self.disks is not None:
            d = self.disks
            arrays.update(centers=d.centers, angles=d.angles, U=d.U, omega=d.omega)
            if d.history.previous is not None:
                arrays["U_prev"] = d.history.previous
                arrays["omega_prev"] = d.spin_history.previous
        sv = self.flow.solver
        solver = "schur" if isinstance(sv, SchurSolver) else "direct"
        if isinstance(sv, SchurSolver):                 # its small cache (the big one: _cache)
            arrays.update(sv.cache("Gu"))
        info = {"step": self.step, "time": self.time, "strain": self.params.shear_rate *
                self.time, "shift": self.shift, "solver": solver}
        return info, arrays

    def restore(self, info: dict, arrays: dict[str, np.ndarray],
                shared: dict[str, np.ndarray]) -> None:
        """Take the state of a checkpoint (:meth:`state`, and the cache of the Schur solver).

        Raises:
            ValueError: the checkpoint does not fit this run's mesh and partition.
        """
        msh = self.cell.msh
        ncell = msh.topology.index_map(msh.topology.dim).size_local
        cells = np.asarray(msh.topology.original_cell_index[:ncell])
        fits = np.array_equal(arrays["cells"], cells)
        for f in self.flow.fields:
            fits &= arrays.get(f"flow_{f.name}", np.zeros(0)).shape == f.x.array.shape
        if not self.comm.allreduce(fits, op=MPI.LAND):
            raise ValueError("--resume: the checkpoint was written on another mesh or "
                             "partition of it; resume with the same parameters and ranks")
        for f in self.flow.fields:
            f.x.array[:] = arrays[f"flow_{f.name}"]
        if self.tau is not None:
            self.tau.x.array[:] = arrays["tau"]
            self.polymer.history.previous = arrays.get("tau_rate_prev")
        if self.disks is not None:
            d = self.disks
            d.centers, d.angles = arrays["centers"], arrays["angles"]
            d.take(arrays["U"], arrays["omega"])
            d.history.previous = arrays.get("U_prev")
            d.spin_history.previous = arrays.get("omega_prev")
        if info["solver"] == "direct" and isinstance(self.flow.solver, SchurSolver):
            self.flow.solver = SaddleSolver(self.flow.K, self.comm, self.flow.solver_options)
        elif isinstance(self.flow.solver, SchurSolver):
            self.flow.solver.restore({**shared, **arrays})
        self.step = int(info["step"])

    def _cache(self) -> dict[str, np.ndarray] | None:
        """The Schur solver's cache if it changed since the last call (else None)."""
        sv = self.flow.solver
        if not isinstance(sv, SchurSolver) or sv.stats["refills"] == self._saved_refills:
            return None
        self._saved_refills = int(sv.stats["refills"])
        return sv.cache("G") if self.comm.rank == 0 else {}

    def run(self, progress: bool = True, resume: bool = False, stop=None) -> dict[str, float]:
        """Run to the final strain, writing into the output folder; return the last row.

        Args:
            progress: Show a progress bar.
            resume: Continue from the folder's last checkpoint: the time series is cut back
                to its step and the field output goes on from there.
            stop: A list that signal handlers append to (:class:`fdsusp.cli.Stop`); the run
                stops after the step under way once any rank's is not empty.

        Raises:
            OverlapError: two disks overlap (the files stay valid up to the step before).
            BlowUpError: the solution went non-finite or exploded (likewise).
        """
        P, comm = self.params, self.comm
        stop = [] if stop is None else stop
        ckpt = Checkpoints(P.output, comm)
        fields = None
        if resume:
            record, arrays, shared = ckpt.read()
            self.restore(record["info"], arrays, shared)
            sv = self.flow.solver
            self._saved_refills = int(sv.stats["refills"]) if isinstance(sv, SchurSolver) else -1
            fields = record["info"]["fields"]
        self.start = self.step
        out = RunOutput(P.output, comm, self.columns, keep_rows=self.step + 1 if resume else None)
        if comm.rank == 0:
            P.save(out.folder / "parameters.json", command=sys.argv, ranks=comm.size,
                   dolfinx=dolfinx.__version__, python=platform.python_version())
        inside = rings = None
        if self.disks is not None:
            def inside(x):
                return self.disks.inside(x, self.frame)

            def rings():
                return self.disks.points_in_cell(self.frame)
        out.open_fields(self.cell.msh, self.flow.u_h, self.flow.p_h, self.tau,
                        None if P.newtonian else self.polymer.conformation, inside, rings,
                        parts=fields, until=self.time)
        bar = None
        if progress and comm.rank == 0:
            from tqdm import tqdm
            bar = tqdm(total=P.steps, initial=self.step, unit="step", file=sys.stderr,
                       dynamic_ncols=True)
        shots = [s for s in sorted(P.snapshots)
                 if not (resume and s <= P.shear_rate * self.time + 1e-9 * P.dt)]
        every, last = P.checkpoint_every, time.perf_counter()
        film = Film(out.folder, comm, self.step if resume else None) if P.movie else None

        def pictures(row):
            while shots and shots[0] <= row["strain"] + 1e-9 * P.dt:
                self.snapshot(out.folder / f"trA_{shots.pop(0):g}.png")
            if film is not None and P.movie_frame(self.step):
                film.add(self.step, self.picture())

        def checkpoint():
            info, arrays = self.state()
            info["fields"] = out.checkpoint()
            ckpt.write(self.step, info, arrays, self._cache())

        row = None
        try:
            for row in self.rows(resume):
                out.row(row)
                if self.step % P.write_every == 0 or self.step == P.steps:
                    out.fields(self.time)
                pictures(row)
                if bar is not None and self.step > 0:
                    bar.set_postfix_str(f"strain {row['strain']:.3f}, rate "
                                        f"{row['shear_rate']:.3g}", refresh=False)
                    bar.update(self.step - bar.n)
                # a signal on any rank, and (without checkpoint_every) a checkpoint due
                flags = np.array([len(stop), time.perf_counter() - last > CHECKPOINT_SECONDS])
                comm.Allreduce(MPI.IN_PLACE, flags, op=MPI.MAX)
                halt = bool(flags[0])
                due = (self.step % every == 0) if every else bool(flags[1])
                if every != 0 and (due or halt or self.step == P.steps):
                    checkpoint()
                    last = time.perf_counter()
                if halt:
                    break
        except (OverlapError, BlowUpError):            # alike on every rank: close the files
            raise
        except BaseException:                          # maybe on one rank only
            abort(comm)
            raise
        finally:
            if bar is not None:
                bar.close()
            out.close()
        if film is not None:
            film.encode()
        if row is None:                                 # resumed at the end
            row = out.last_row()
        return row
