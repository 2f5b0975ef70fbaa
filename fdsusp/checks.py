"""The checks that stop a run gone wrong: observers of every step of a
:class:`fdsusp.simulation.Simulation` that raise instead of writing.

- :class:`BlowUp`: the velocity, the polymer stress or a body's velocity is not finite or
  beyond :data:`BLOWUP` times its scale, or the bulk stress is not finite
  (:class:`BlowUpError`, with the likely cause);
- :class:`Overlap`: two bodies (or images) overlap after a move
  (:class:`fdsusp.particles.OverlapError`).
"""

from __future__ import annotations

import math
import warnings

from mpi4py import MPI

import numpy as np

from fdsusp.observers import Observer
from fdsusp.output import MAY_BE_NAN
from fdsusp.parameters import COURANT_MAX, COURANT_MEASURED_MAX
from fdsusp.particles import OverlapError

__all__ = ["BLOWUP", "BlowUp", "BlowUpError", "Overlap", "OverlapError"]

#: Steps that the measured Courant number must have been beyond its limit before a blow-up
#: for the blow-up to be put down to the slow transport mode of docs/blowups.md (which takes
#: a hundred steps and more); a crossing only just before is the blow-up's symptom.
COURANT_STEPS = 10
#: A stress beyond this many times eta0 * shear_rate * max(1, We), or a velocity beyond this
#: many times shear_rate * max(L, H), counts as a blow-up.
BLOWUP = 1e6


class BlowUpError(FloatingPointError):
    """The solution went non-finite or exploded."""


class BlowUp(Observer):
    """Raise :class:`BlowUpError` when the solution of a step is not finite or exploding.

    It also watches the measured Courant number (the ``courant`` column): once beyond
    :data:`fdsusp.parameters.COURANT_MEASURED_MAX` while dt passed its check, it warns, and a
    blow-up after that names it as the likely cause."""

    def __init__(self):
        self.first: tuple[float, float, int] | None = None   # (strain, Courant, step) first
        #                                                        beyond the limit
        self.peak = 0.0                                   # the largest of the healthy steps

    def row(self, sim, row: dict) -> None:
        P = sim.params
        courant = row.get("courant", 0.0)
        if self.first is None and math.isfinite(courant) and courant > COURANT_MEASURED_MAX \
                and P.courant <= COURANT_MAX:
            self.first = (sim.strain, courant, sim.step)
            if sim.comm.rank == 0:
                speed = courant * P.numerics.h / P.numerics.dt
                warnings.warn(
                    f"strain {sim.strain:.4g}: the measured Courant number |u_h|max dt/h = "
                    f"{courant:.4g} is beyond {COURANT_MEASURED_MAX}, the AB2 limit of the "
                    f"stress transport (dt was checked with |u|max = shear_rate H/2 = "
                    f"{P.shear.rate * P.numerics.H / 2:g}; the flow has {speed:.3g}); if the "
                    f"stress blows up, reduce dt to {COURANT_MAX * P.numerics.h / speed:.3g} or "
                    "use --frame balanced", RuntimeWarning, stacklevel=3)
        rate, size = P.shear.rate, max(P.numerics.L, P.numerics.H)
        b = sim.bodies
        checks = [("the velocity u", sim.flow.u_h.x.array, rate * size)]
        if sim.tau is not None:
            checks.append(("the polymer stress tau_p", sim.tau.x.array,
                           P.fluid.eta0 * rate * max(1.0, P.fluid.we)))
        checks.append(("the disk velocities", np.concatenate([b.U.ravel(), b.omega * size]),
                       rate * size))
        big = np.array([np.max(np.abs(a), initial=0.0) for _, a, _ in checks])
        big[np.isnan(big)] = np.inf                     # MPI's MAX may drop a NaN
        sim.comm.Allreduce(MPI.IN_PLACE, big, op=MPI.MAX)
        for (what, _, scale), m in zip(checks, big):
            if not m <= BLOWUP * abs(scale):
                raise self._blow_up(sim, f"{what} is "
                                    f"{'not finite' if not math.isfinite(m) else 'exploding'} "
                                    f"(max |.| = {m:.3g}, its scale {abs(scale):.3g})")
        bad = sorted(k for k, v in row.items() if not math.isfinite(v) and k not in MAY_BE_NAN)
        if sim.comm.allreduce(len(bad)):
            raise self._blow_up(sim, "the bulk stress (" + ", ".join(bad) + ") is not finite")
        self.peak = max(self.peak, courant)

    def _blow_up(self, sim, what: str) -> BlowUpError:
        return _blow_up(sim, what, self.first, self.peak)


def _blow_up(sim, what: str, first=None, peak=0.0) -> BlowUpError:
    """The error of a blow-up at the simulation's step, with its likely cause."""
    P = sim.params
    over = P.over_limits()
    if not over and first is not None and sim.step - first[2] < COURANT_STEPS:
        cause = (f"a sudden growth: the measured Courant number |u_h|max dt/h crossed "
                 f"{COURANT_MEASURED_MAX} only {sim.step - first[2]} step(s) before (strain "
                 f"{first[0]:.4g}), so not the slow transport mode near a sliding side; a "
                 f"coupled mode seen at high We (docs/blowups.md, open): try a smaller dt (now "
                 f"{P.numerics.dt:g})")
    elif not over and first is not None:
        cause = (f"the measured Courant number |u_h|max dt/h went beyond "
                 f"{COURANT_MEASURED_MAX}, the AB2 limit of the explicit stress transport "
                 f"(first at strain {first[0]:.4g}: {first[1]:.3g}; largest {peak:.3g}): near "
                 "a sliding side the fluid can move faster than the shear_rate H/2 that the "
                 f"check of dt assumes; reduce dt (now {P.numerics.dt:g}) or use --frame "
                 "balanced (docs/blowups.md)")
    elif over:
        cause = (f"dt = {P.numerics.dt:g} is beyond the explicit stability limits "
                 f"({', '.join(over)}) that --allow-large-dt skipped: reduce dt")
    elif not P.fluid.newtonian:
        cause = (f"the stress grows without bound at We = {P.fluid.we:g}: try a smaller dt "
                 f"(now {P.numerics.dt:g}), a finer mesh (n = {P.numerics.n}) or a lower We")
    else:
        cause = f"try a smaller dt (now {P.numerics.dt:g})"
    return BlowUpError(f"blow-up at step {sim.step} (strain {sim.strain:.4g}): {what}; likely "
                       f"cause: {cause}")


class Overlap(Observer):
    """Raise :class:`fdsusp.particles.OverlapError` when two bodies overlap after a move
    (the scheme has no collision model)."""

    def moved(self, sim) -> None:
        b = sim.bodies
        if len(b) < 2:
            return
        gaps = b.gaps(sim.frame)
        i, j = np.unravel_index(np.argmin(gaps), gaps.shape)
        if gaps[i, j] <= 0:
            raise OverlapError(f"disks {min(i, j)} and {max(i, j)} overlap at strain "
                               f"{sim.strain:.4g} (step {sim.step}, gap {gaps[i, j]:.3g}); the "
                               "run stops here")
