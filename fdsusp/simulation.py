"""A run of the cell in time (section 3.3.2), with or without disks.

t = 0: tau_p = 0, solve (44) for u, U, omega. Then every step: the centres by AB2 (42) with
relocation (45), tau_p by DG/AB2 (43) from (u^n, tau^n) at Delta^n, then (44) with X^{n+1},
tau^{n+1} at Delta^{n+1} = H int_0^t^{n+1} shear_rate (fdsusp.shear).
"""

from __future__ import annotations

import math
import platform
import signal
import sys

import dolfinx
import numpy as np
from dolfinx import fem

from fdsusp import compat
from fdsusp.bulk import bulk_stress, rheology
from fdsusp.cell import Cell
from fdsusp.flow import Flow
from fdsusp.output import COLUMNS, RunOutput, trace_A
from fdsusp.overlap import wrap
from fdsusp.parameters import Parameters
from fdsusp.particles import OverlapError
from fdsusp.polymer import PolymerStress, stress_space

__all__ = ["Simulation"]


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
                                         P.lam)
        self.shear = P.history
        self.step = 0
        self._trA: fem.Function | None = None

    @property
    def columns(self) -> list[str]:
        """Time-series columns: the bulk rheology, then x, y, u, v, omega of each disk."""
        n = len(self.disks) if self.disks is not None else 0
        return COLUMNS + [f"{c}_{i}" for i in range(n) for c in ("x", "y", "u", "v", "omega")]

    @property
    def time(self) -> float:
        return self.step * self.params.dt

    def shift_at(self, step: int) -> float:
        """Delta* = (H int_0^t shear_rate) mod L at a step."""
        P = self.params
        return float(wrap(P.H * self.shear.strain(step * P.dt), P.L))

    @property
    def shift(self) -> float:
        return self.shift_at(self.step)

    def solve(self) -> dict[str, float]:
        """Solve the flow at the current step; return the bulk stress, rheology and disks."""
        P = self.params
        rate = self.shear.rate(self.time)
        if self.disks is not None and P.repulsion > 0:
            self.disks.forces = self.disks.repulsion(self.shift, P.L, P.H, P.repulsion,
                                                     P.repulsion_range)
        self.flow.solve(self.shift, rate * P.H, self.disks)
        s = bulk_stress(self.flow.lam, self.flow.constraints, self.cell.vertices["top"],
                        self.shift, P.L, P.H)
        r = rheology(s, P.eta0, P.eta_p, P.lam, P.shear_rate)
        if P.newtonian:
            r["psi1_r"] = math.nan
        row = {"time": self.time, "strain": P.shear_rate * self.time, "shift": self.shift,
               "shear_rate": rate, **s, **r}
        if self.disks is not None:
            d = self.disks
            for i in range(len(d)):
                row.update({f"x_{i}": d.centers[i, 0], f"y_{i}": d.centers[i, 1],
                            f"u_{i}": d.U[i, 0], f"v_{i}": d.U[i, 1], f"omega_{i}": d.omega[i]})
        return row

    def advance(self) -> dict[str, float]:
        """One time step: the centres, the stress, then the flow.

        Raises:
            OverlapError: two disks (or images) overlap after the move.
        """
        P = self.params
        if self.shear.jumps(self.time - P.dt, self.time):
            # u^n and u^(n-1) lie on either side of a jump of the rate: restart AB2
            if self.disks is not None:
                self.disks.U_prev = None
            if self.polymer is not None:
                self.polymer.previous = None
        if self.disks is not None:
            self.disks.advance(P.dt, self.shift_at(self.step + 1), self.shear.rate(self.time),
                               P.L, P.H)
        if self.polymer is not None:
            self.polymer.step(P.dt, self.shift)
        self.step += 1
        if self.disks is not None and len(self.disks) > 1:
            gaps = self.disks.gaps(self.shift, P.L, P.H)
            i, j = np.unravel_index(np.argmin(gaps), gaps.shape)
            if gaps[i, j] <= 0:
                raise OverlapError(f"disks {min(i, j)} and {max(i, j)} overlap at strain "
                                   f"{P.shear_rate * self.time:.4g} (step {self.step}, gap "
                                   f"{gaps[i, j]:.3g}); the run stops here")
        return self.solve()

    def snapshot(self, png) -> None:
        """Write a PNG of tr A (cell means) with the disks (:func:`fdsusp.pictures.snapshot`)."""
        P, comm = self.params, self.comm
        if self._trA is None:
            D0 = compat.function_space(self.cell.msh, "DG", 0)
            self._trA = fem.Function(D0)
            x = D0.tabulate_dof_coordinates()[:D0.dofmap.index_map.size_local, :2]
            self._trA_cells = np.floor(x / [P.L / P.n, P.H / P.n]).astype(int)
        compat.interpolate_expr(self._trA, trace_A(self.tau, P.lam / P.eta_p))
        own = len(self._trA_cells)
        parts = comm.gather((self._trA_cells, self._trA.x.array[:own].copy()), root=0)
        if comm.rank == 0:
            values = np.zeros((P.n, P.n))
            for ij, v in parts:
                values[ij[:, 1], ij[:, 0]] = v
            from fdsusp.pictures import snapshot

            d = self.disks
            snapshot(values, P.L, P.H, d.centers if d is not None else np.zeros((0, 2)),
                     d.radii if d is not None else np.zeros(0), self.shift, png,
                     title=f"strain {P.shear_rate * self.time:.4g}, We {P.we:g}")

    def rows(self):
        """Yield the time-series rows from the current step to the end, writing no files."""
        yield self.solve()
        while self.step < self.params.steps:
            yield self.advance()

    def run(self, progress: bool = True) -> dict[str, float]:
        """Run to the final strain, writing into the output folder; return the last row.

        Ctrl-C (or SIGTERM) stops after the step under way, and an overlap of disks stops the
        run with OverlapError; either way the files written stay valid.
        """
        P, comm = self.params, self.comm
        out = RunOutput(P.output, comm, self.columns)
        if comm.rank == 0:
            P.save(out.folder / "parameters.json", command=sys.argv, ranks=comm.size,
                   dolfinx=dolfinx.__version__, python=platform.python_version())
        inside = rings = None
        if self.disks is not None:
            def inside(x):
                return self.disks.inside(x, self.shift, P.L, P.H)

            def rings():
                return self.disks.points_in_cell(self.shift, P.L, P.H)
        out.open_fields(self.cell.msh, self.flow.u_h, self.flow.p_h, self.tau,
                        None if P.newtonian else P.lam / P.eta_p, inside, rings)
        stop: list[int] = []
        old = signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
        bar = None
        if progress and comm.rank == 0:
            from tqdm import tqdm
            bar = tqdm(total=P.steps, unit="step", file=sys.stderr, dynamic_ncols=True)
        shots = sorted(P.snapshots)

        def pictures(row):
            while shots and shots[0] <= row["strain"] + 1e-9 * P.dt:
                self.snapshot(out.folder / f"trA_{shots.pop(0):g}.png")

        try:
            for row in self.rows():
                out.row(row)
                if self.step % P.write_every == 0 or self.step == P.steps:
                    out.fields(self.time)
                pictures(row)
                if bar is not None and self.step > 0:
                    bar.set_postfix_str(f"strain {row['strain']:.3f}, rate "
                                        f"{row['shear_rate']:.3g}", refresh=False)
                    bar.update()
                if comm.allreduce(len(stop)):
                    break
        except KeyboardInterrupt:
            if comm.rank == 0:
                print(f"\ninterrupted at step {self.step}; output up to there is in "
                      f"{out.folder}", file=sys.stderr)
        finally:
            signal.signal(signal.SIGTERM, old)
            if bar is not None:
                bar.close()
            out.close()
        return row
