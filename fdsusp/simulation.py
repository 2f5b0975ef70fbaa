"""The particle-free sliding bi-periodic cell in time (section 3.3.2).

t = 0: tau_p = 0, solve (44) for u. Then every step: tau_p by DG/AB2 (43) from (u^n, tau^n) at
Delta^n, then (44) with tau^{n+1} at Delta^{n+1} = shear_rate H t^{n+1}.
"""

from __future__ import annotations

import platform
import signal
import sys

import dolfinx
from dolfinx import fem

from fdsusp.bulk import bulk_stress, rheology
from fdsusp.cell import Cell
from fdsusp.flow import Flow
from fdsusp.output import RunOutput
from fdsusp.overlap import wrap
from fdsusp.parameters import Parameters
from fdsusp.polymer import PolymerStress, stress_space

__all__ = ["Simulation"]


class Simulation:
    """A run of the particle-free cell.

    Args:
        params: The parameters; checked before anything is built or written.
        comm: Communicator.
    """

    def __init__(self, params: Parameters, comm):
        params.check()
        self.params, self.comm = params, comm
        P = params
        self.cell = Cell(comm, P.n, P.L, P.H)
        self.tau = fem.Function(stress_space(self.cell.msh), name="tau_p")
        self.flow = Flow(self.cell, P.eta_s, P.eta_p, self.tau)
        self.polymer = PolymerStress(self.cell, self.flow.u_h, self.tau, P.law, P.eta_p, P.lam)
        self.step = 0

    @property
    def time(self) -> float:
        return self.step * self.params.dt

    @property
    def shift(self) -> float:
        """Delta* = (shear_rate H t) mod L."""
        P = self.params
        return float(wrap(P.shear_rate * P.H * self.time, P.L))

    def solve(self) -> dict[str, float]:
        """Solve the flow at the current step; return the bulk stress and rheology."""
        P = self.params
        self.flow.solve(self.shift, P.shear_rate * P.H)
        s = bulk_stress(self.flow.lam, self.flow.constraints, self.cell.vertices["top"],
                        self.shift, P.L, P.H)
        return {"time": self.time, "strain": P.shear_rate * self.time, "shift": self.shift,
                **s, **rheology(s, P.eta0, P.eta_p, P.lam, P.shear_rate)}

    def advance(self) -> dict[str, float]:
        """One time step: the stress, then the flow."""
        self.polymer.step(self.params.dt, self.shift)
        self.step += 1
        return self.solve()

    def run(self, progress: bool = True) -> dict[str, float]:
        """Run to the final strain, writing into the output folder; return the last row.

        Ctrl-C (or SIGTERM) stops after the step under way; the files written stay valid.
        """
        P, comm = self.params, self.comm
        out = RunOutput(P.output, comm)
        if comm.rank == 0:
            P.save(out.folder / "parameters.json", command=sys.argv, ranks=comm.size,
                   dolfinx=dolfinx.__version__, python=platform.python_version())
        out.open_fields(self.cell.msh, self.flow.u_h, self.flow.p_h, self.tau,
                        P.lam / P.eta_p if P.eta_p > 0 else None)
        stop = []
        old = signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
        bar = None
        if progress and comm.rank == 0:
            from tqdm import tqdm
            bar = tqdm(total=P.steps, unit="step", file=sys.stderr, dynamic_ncols=True)
        try:
            row = self.solve()
            out.row(row)
            out.fields(self.time)
            while self.step < P.steps:
                row = self.advance()
                out.row(row)
                if self.step % P.write_every == 0 or self.step == P.steps:
                    out.fields(self.time)
                if bar is not None:
                    bar.set_postfix_str(f"strain {row['strain']:.3f}", refresh=False)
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
