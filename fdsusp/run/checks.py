"""The checks that stop a run gone wrong: observers of every step of a
:class:`fdsusp.run.simulation.Simulation` that raise instead of writing.

- :class:`BlowUp`: the velocity, the polymer stress or a body's velocity is not finite or
  beyond :data:`BLOWUP` times its scale, or the bulk stress is not finite
  (:class:`BlowUpError`, with the likely cause);
- :class:`Overlap`: two bodies (or images) overlap after a move
  (:class:`fdsusp.model.bodies.OverlapError`).
"""

from __future__ import annotations

import math
import warnings

from mpi4py import MPI

import numpy as np

from fdsusp.model.bodies import OverlapError
from fdsusp.parameters import (
    COUPLING_BSD_MEASURED_MAX,
    COURANT_MAX,
    COURANT_MEASURED_MAX,
    coupling_limits,
)
from fdsusp.run.observers import Observer
from fdsusp.run.output import MAY_BE_NAN

__all__ = ["BLOWUP", "BlowUp", "BlowUpError", "Overlap", "OverlapError"]

#: Steps that the measured Courant number must have been beyond its limit before a blow-up
#: for the blow-up to be put down to the slow transport mode of docs/blowups.md (which takes
#: a hundred steps and more); a crossing only just before is the blow-up's symptom.
COURANT_STEPS = 10
#: A stress beyond this many times eta0 * shear_rate * max(1, We), or a velocity beyond this
#: many times shear_rate * max(L, H), counts as a blow-up.
BLOWUP = 1e6
#: A body that moves more than this many cells in one macro step is warned of (the issue's
#: quarter cell: its ring rows and the explicit repulsion lag behind).
BODY_CELLS_MAX = 0.25
#: ... by more than this part of it: a body by a sliding side moves about as fast as the
#: side, which the many-disk demo's step (n = 50, dt 0.01) moves exactly a quarter cell.
BODY_CELLS_SLACK = 0.02


def measured_max(P) -> dict[str, float]:
    """The measured stability numbers of the explicit stress update and their limits: the
    Courant number of the substep, the coupling number of the macro step (raised by
    both-sides diffusion, :func:`fdsusp.parameters.coupling_limits`)."""
    return {"courant": COURANT_MEASURED_MAX, "coupling": coupling_limits(P)[0]}


def _substeps_advice(sim, value: float) -> str:
    """How to bring a measured Courant number ``value`` of the substep within its limit."""
    P = sim.params
    if P.numerics.auto_substeps:
        return "reduce dt (auto substeps follow the measured velocity, which grew within a step)"
    need = math.ceil(getattr(sim, "substeps", P.substeps) * value / COURANT_MAX)
    return f"raise --substeps to {need} (or auto), or reduce dt"


class BlowUpError(FloatingPointError):
    """The solution went non-finite or exploded."""


class BlowUp(Observer):
    """Raise :class:`BlowUpError` when the solution of a step is not finite or exploding.

    It also watches the two measured stability numbers of the explicit stress update, the
    Courant number (the ``courant`` column, limit
    :data:`fdsusp.parameters.COURANT_MEASURED_MAX`) and the coupling number (``coupling``,
    :data:`fdsusp.parameters.COUPLING_MEASURED_MAX`, with both-sides diffusion
    :data:`fdsusp.parameters.COUPLING_BSD_MEASURED_MAX`): once one is beyond its limit while dt
    passed its checks, it warns, and a blow-up after that names it as the likely cause."""

    def __init__(self):
        # the first step beyond each limit, (strain, value, step), and the largest healthy value
        self.first: dict[str, tuple[float, float, int]] = {}
        self.peak = {"courant": 0.0, "coupling": 0.0}
        self.within: bool | None = None                    # dt passed its checks (once)
        self.body_warned = False

    def row(self, sim, row: dict) -> None:
        P = sim.params
        if self.within is None:
            self.within = not P.over_limits()
        if self.within:
            for key in self.peak:
                self._watch(sim, key, row.get(key, math.nan))
        rate, size = P.shear.rate, max(P.numerics.L, P.numerics.H)
        b = sim.bodies
        checks = [("the velocity u", sim.flow.u_h.x.array, rate * size)]
        if sim.tau is not None:
            checks.append(("the polymer stress tau_p", sim.tau.x.array,
                           P.fluid.eta0 * rate * max(1.0, P.fluid.we)))
        checks.append(("the disk velocities", np.concatenate([b.U.ravel(), b.omega * size]),
                       rate * size))
        self._watch_bodies(sim)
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
        for key in self.peak:
            value = row.get(key, math.nan)
            if math.isfinite(value):
                self.peak[key] = max(self.peak[key], value)

    def _watch_bodies(self, sim) -> None:
        """Warn once of a body moving more than :data:`BODY_CELLS_MAX` cells a macro step
        (by more than :data:`BODY_CELLS_SLACK` of it)."""
        b, P = sim.bodies, sim.params
        if self.body_warned or not len(b):
            return
        with np.errstate(all="ignore"):
            speed = float(np.sqrt((b.U**2).sum(axis=1)).max())
        dt, h = P.numerics.dt, P.numerics.h
        if not (math.isfinite(speed)
                and speed * dt > BODY_CELLS_MAX * (1 + BODY_CELLS_SLACK) * h):
            return
        self.body_warned = True
        if sim.comm.rank == 0:
            fit = BODY_CELLS_MAX * h / speed              # rounded down, so below dt
            digits = 3 - math.floor(math.log10(fit)) - 1
            fit = math.floor(fit * 10**digits) / 10**digits
            warnings.warn(f"strain {sim.strain:.4g}: a body moves {speed * dt / h:.4g} cells in "
                          f"a macro step (|U|max = {speed:.4g}, dt = {dt:g}, h = {h:g}), more "
                          f"than {BODY_CELLS_MAX}: its rings and the explicit repulsion lag "
                          f"behind; reduce dt to {fit:g} or less", RuntimeWarning, stacklevel=5)

    def _watch(self, sim, key: str, value: float) -> None:
        """Note (and warn of) the first step whose measured number ``key`` is beyond its
        limit."""
        P, dt = sim.params, sim.params.numerics.dt
        limit = measured_max(P)[key]
        if key in self.first or not (math.isfinite(value) and value > limit):
            return
        self.first[key] = (sim.strain, value, sim.step)
        if sim.comm.rank != 0:
            return
        if key == "courant":
            sub = sim.substep
            speed = value * P.numerics.h / sub
            what = "dt/h" if sim.substeps == 1 else f"dt_s/h of the substep dt_s = {sub:.4g}"
            text = (f"the measured Courant number |u_h|max {what} = {value:.4g} is beyond "
                    f"{limit}, the AB2 limit of the stress transport (dt was checked with "
                    f"|u|max = shear_rate H/2 = {P.shear.rate * P.numerics.H / 2:g}; the flow "
                    f"has {speed:.3g}); if the stress blows up, bring the substep to "
                    f"{COURANT_MAX * P.numerics.h / speed:.3g}: "
                    f"{_substeps_advice(sim, value)}, or use --frame balanced")
        else:
            safe = coupling_limits(P)[1]
            text = (f"the coupling number dt |tau_p|max/eta_s = {value:.4g} of the macro step "
                    f"is beyond {limit}, the measured limit of the explicit stress that the "
                    "flow answers (a high stress, as in a narrow gap at high We; "
                    "docs/blowups.md); if the stress blows up, reduce dt to "
                    f"{dt * safe / value:.3g}{_bsd_advice(P)}")
        warnings.warn(f"strain {sim.strain:.4g}: {text}", RuntimeWarning, stacklevel=4)

    def _blow_up(self, sim, what: str) -> BlowUpError:
        return blow_up(sim, what, self.first, self.peak)


def _bsd_advice(P) -> str:
    """The advice to stabilise the coupling, unless it is
    (:func:`fdsusp.parameters.coupling_limits`)."""
    if coupling_limits(P)[0] == COUPLING_BSD_MEASURED_MAX:
        return ""
    return (f", or use both-sides diffusion, --eta-x {P.fluid.eta_s:g} (eta_s), which holds "
            f"to about {COUPLING_BSD_MEASURED_MAX:g}")


def blow_up(sim, what: str, first=None, peak=None) -> BlowUpError:
    """The error of a blow-up at the simulation's step, with its likely cause: ``first`` the
    first step beyond each measured limit and ``peak`` the largest healthy values, as
    :class:`BlowUp` keeps them."""
    P = sim.params
    first, peak = first or {}, peak or {}
    over = P.over_limits()
    courant, coupling = first.get("courant"), first.get("coupling")
    slow = courant is not None and sim.step - courant[2] >= COURANT_STEPS
    if over:
        cause = (f"dt = {P.numerics.dt:g} is beyond the explicit stability limits "
                 f"({', '.join(over)}) that --allow-large-dt skipped: reduce dt")
    elif coupling is not None and not (slow and courant[2] < coupling[2]):
        limit, safe = coupling_limits(P)
        cause = (f"the coupling number dt |tau_p|max/eta_s of the macro step went beyond "
                 f"{limit}, the measured limit of the explicit stress that the "
                 f"flow answers (first at strain {coupling[0]:.4g}: {coupling[1]:.3g}): the "
                 f"stress is too high for this dt; reduce dt (now {P.numerics.dt:g}) to "
                 f"{P.numerics.dt * safe / coupling[1]:.3g} or less, as the stress "
                 f"still grows{_bsd_advice(P)} (docs/blowups.md)")
    elif slow:
        cause = (f"the measured Courant number |u_h|max dt_s/h of the stress (sub)step went "
                 f"beyond {COURANT_MEASURED_MAX}, the AB2 limit of the explicit stress "
                 f"transport (first at strain {courant[0]:.4g}: {courant[1]:.3g}; largest "
                 f"{peak.get('courant', courant[1]):.3g}): near a sliding side the fluid can "
                 "move faster than the shear_rate H/2 that the check of dt assumes; "
                 f"{_substeps_advice(sim, peak.get('courant', courant[1]))} (now "
                 f"{P.numerics.dt:g}), or use --frame balanced (docs/blowups.md)")
    elif courant is not None:
        cause = (f"a sudden growth: the measured Courant number |u_h|max dt_s/h crossed "
                 f"{COURANT_MEASURED_MAX} only {sim.step - courant[2]} step(s) before (strain "
                 f"{courant[0]:.4g}), so not the slow transport mode near a sliding side: try "
                 f"a smaller dt (now {P.numerics.dt:g})")
    elif not P.fluid.newtonian:
        cause = (f"the stress grows without bound at We = {P.fluid.we:g}: try a smaller dt "
                 f"(now {P.numerics.dt:g}), a finer mesh (n = {P.numerics.n}) or a lower We")
    else:
        cause = f"try a smaller dt (now {P.numerics.dt:g})"
    return BlowUpError(f"blow-up at step {sim.step} (strain {sim.strain:.4g}): {what}; likely "
                       f"cause: {cause}")


class Overlap(Observer):
    """Raise :class:`fdsusp.model.bodies.OverlapError` when two bodies overlap after a move
    (the scheme has no collision model)."""

    def moved(self, sim) -> None:
        b = sim.bodies
        if len(b) < 2:
            return
        gaps = b.gaps(sim.frame)
        i, j = sorted(int(k) for k in np.unravel_index(np.argmin(gaps), gaps.shape))
        if gaps[i, j] <= 0:
            names = {b.shapes[k].name for k in (i, j)}
            pair = f"disks {i} and {j}" if names == {"circle"} else \
                f"bodies {i} ({b.shapes[i].name}) and {j} ({b.shapes[j].name})"
            raise OverlapError(f"{pair} overlap at strain "
                               f"{sim.strain:.4g} (step {sim.step}, gap {gaps[i, j]:.3g}); the "
                               "run stops here")
