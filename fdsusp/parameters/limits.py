"""The explicit stability limits of the time step, each computed in one place with one message.

The stress update is explicit (DG/AB2), so dt has three limits: the Courant number of the
transport (:data:`COURANT_MAX`), the law's own limit (:func:`fdsusp.laws.interface.dt_limit`,
lam/2 by default) and, with bodies, the coupling of the stress to the flow it drives
(:data:`DT_COUPLING_MAX`). :func:`exceeded` says which a run's dt is beyond: the check of the
parameters refuses the first (unless ``allow_large_dt``), and a blow-up names them all. The
measured limits of a step (:data:`COURANT_MEASURED_MAX`, :data:`COUPLING_MEASURED_MAX`) are
those that the checks of a run watch (:mod:`fdsusp.run.checks`).

This module loads neither DOLFINx nor PETSc.
"""

from __future__ import annotations

from dataclasses import dataclass

from fdsusp.laws.formfiles import law as load_law
from fdsusp.laws.interface import dt_limit, resolve

__all__ = ["COUPLING_MEASURED_MAX", "COUPLING_SAFE", "COURANT_MAX", "COURANT_MEASURED_MAX",
           "DT_COUPLING_MAX", "Limit", "exceeded"]

#: Largest Courant number |u|max dt / h of the explicit DG/AB2 stress update. The measured
#: AB2 limit of the upwind DQ1 operator (benchmarks/dg_stability.py) is 0.179 in the shear
#: flow, 0.167 in a uniform flow along x or y and 0.118 in a diagonal one; 0.125 admits the
#: paper's settings (dt = 0.01 at h = 1/25, 0.005 at 1/50).
COURANT_MAX = 0.125
#: With disks the velocity answers the stress, at the rate (1 + eta_p/eta_s) / lam: the
#: largest dt (1 + eta_p/eta_s) / lam. benchmarks/dt_relaxation.py measured, at the Courant
#: limit (n = 25, r = 0.4), 0.25 stable and 0.375 (eta_p/eta_s = 0.25), 0.5 (1) unstable; away
#: from it 0.5 to 0.75 stable, on meshes n = 25 and 50 alike.
DT_COUPLING_MAX = 0.25
#: Largest measured Courant number |u_h|max dt / h of a step before a warning: the AB2 limit
#: of the upwind DQ1 transport in a uniform flow (benchmarks/dg_stability.py). The check of dt
#: (:data:`COURANT_MAX`) assumes |u|max = shear_rate H / 2; near a disk at a sliding side the
#: fluid moves faster and the boundary row of cells goes unstable (docs/blowups.md).
COURANT_MEASURED_MAX = 0.167
#: Largest measured coupling number dt |tau_p|max / eta_s: where the stress is high the flow
#: answers a change of it at the rate |tau_p| / eta_s, through the stretch L.tau + tau.L^T,
#: and the explicit update of the two goes unstable (docs/blowups.md: twin runs from saved
#: states, benchmarks/coupled_modes.py). COUPLING_SAFE is the value that the advice aims at.
COUPLING_MEASURED_MAX = 0.75
COUPLING_SAFE = 0.4


@dataclass(frozen=True)
class Limit:
    """A stability limit that dt is beyond.

    Attributes:
        words: What is beyond what, with the numbers ("Courant number 0.8 > 0.125").
        why: What sets the limit, and the dt it allows.
    """

    words: str
    why: str

    def refusal(self, dt: float) -> str:
        """The message that refuses dt for this limit."""
        return (f"dt = {dt} is beyond a limit of the explicit stress update: {self.words} "
                f"({self.why}); or pass allow_large_dt (--allow-large-dt)")


def law_dt_limit(P) -> float:
    """The law's limit of the stress step (:func:`fdsusp.laws.interface.dt_limit`) for the
    parameters P (:class:`fdsusp.parameters.Parameters`, with a polymer)."""
    F = P.fluid
    law = load_law(F.law)
    return dt_limit(law, P.lam, resolve(law, F.law_params, F.law))


def exceeded(P) -> list[Limit]:
    """The explicit stability limits that the dt of the parameters P is beyond, the Courant
    number first, then (with a polymer) the law's limit and that of the coupling to the bodies.

    Args:
        P: :class:`fdsusp.parameters.Parameters`, its groups checked.
    """
    F, S, N = P.fluid, P.shear, P.numerics
    out = []
    if P.courant > COURANT_MAX:
        rate = P.max_rate
        at = "" if rate == abs(S.rate) else f" at the largest rate {rate:g} of the {S.protocol}"
        out.append(Limit(f"Courant number {P.courant:.3g} > {COURANT_MAX}",
                         f"|u|max = {rate * N.H / 2:g}{at}, h = {N.h:g}; allowed: dt <= "
                         f"{COURANT_MAX * N.h / (rate * N.H / 2):.4g}"))
    if F.newtonian:
        return out
    limit = law_dt_limit(P)
    if N.dt / P.substeps > limit:
        params = resolve(load_law(F.law), F.law_params, F.law)
        given = "".join(f", {k} = {v!r}" for k, v in params.items())
        out.append(Limit(f"dt > {limit:.6g}, the limit of law {F.law!r}",
                         f"lam = {P.lam:g}{given}, We = {F.we:g}; lam/2 unless the law "
                         f"says otherwise; allowed: dt <= {limit:.6g}"))
    if P.particles.count and N.dt > P.dt_coupling:
        out.append(Limit(f"dt > {DT_COUPLING_MAX} lam / (1 + eta_p/eta_s) = "
                         f"{P.dt_coupling:.4g} with disks",
                         "the explicit stress and the flow it drives, "
                         f"benchmarks/dt_relaxation.py; allowed: dt <= {P.dt_coupling:.4g}"))
    return out
