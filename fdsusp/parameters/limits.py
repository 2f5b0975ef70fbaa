"""The explicit stability limits of the time step, each computed in one place with one message.

The stress update is explicit (DG/AB2) and runs in m substeps dt_s = dt/m of the macro step
dt of the flow (``Numerics.substeps``). The substep has two limits: the Courant number of the
transport (:data:`COURANT_MAX`) and the law's own limit (:func:`fdsusp.laws.interface.dt_limit`,
lam/2 by default). The macro step has those of the coupling of the stress to the flow it
drives, which subcycling does not lift (over a macro step the substeps integrate the
extrapolated velocity: AB2 at dt) but both-sides diffusion does (``Numerics.eta_x`` >=
eta_s, :func:`stabilised`): with bodies the relaxation limit (:data:`DT_COUPLING_MAX`,
:func:`dt_coupling_max`) and, measured as a run goes, the coupling number
(:func:`coupling_limits`). :func:`exceeded` says which a run's dt is beyond: the check of the
parameters refuses the first (unless ``allow_large_dt``), and a blow-up names them all. The
measured limits of a step (:data:`COURANT_MEASURED_MAX`, :data:`COUPLING_MEASURED_MAX`) are
those that the checks of a run watch (:mod:`fdsusp.run.checks`).

This module loads neither DOLFINx nor PETSc.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fdsusp.laws.formfiles import law as load_law
from fdsusp.laws.interface import dt_limit, resolve

__all__ = ["COUPLING_BSD_MEASURED_MAX", "COUPLING_BSD_SAFE", "COUPLING_MEASURED_MAX",
           "COUPLING_SAFE", "COURANT_MAX", "COURANT_MEASURED_MAX", "DT_COUPLING_BSD_MAX",
           "DT_COUPLING_MAX", "DT_COUPLING_SUBSTEPS_MAX", "Limit", "coupling_limits",
           "dt_coupling_max", "exceeded", "law_dt_limit", "stabilised"]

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
#: The same with both-sides diffusion of eta_x >= eta_s (:func:`stabilised`): the homogeneous
#: cell of docs/blowups.md holds K = 4 for 40 strains (6 blows up) and the twin runs on the
#: r = 0.4, We = 2.5 state are stable to K = 6.1 (benchmarks/coupled_modes.py; docs/studies/
#: substeps.md).
COUPLING_BSD_MEASURED_MAX = 3.0
COUPLING_BSD_SAFE = 2.0
#: The relaxation limit on c = dt (1 + eta_p/eta_s) / lam of the macro step with substeps
#: (the stress's own relaxation is then the substep's): twin runs of one disk r = 0.4 at
#: We = 0.05, 8 substeps, measured c = 1.5 stable and 2 unstable; with both-sides diffusion
#: (eta_x = eta_s) c = 3 stable. Half of each, for the ratios eta_p/eta_s not measured.
DT_COUPLING_SUBSTEPS_MAX = 0.75
DT_COUPLING_BSD_MAX = 1.5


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
        return (f"dt = {dt} (--dt) is beyond a limit of the explicit stress update: "
                f"{self.words} "
                f"({self.why}); or pass allow_large_dt (--allow-large-dt)")


def stabilised(P) -> bool:
    """Whether the coupling of stress and flow is stabilised: both-sides diffusion with
    eta_x >= eta_s, the setting its limits were measured at."""
    return P.numerics.eta_x > 0 and P.numerics.eta_x >= P.fluid.eta_s


def coupling_limits(P) -> tuple[float, float]:
    """The measured coupling number's limit dt |tau_p|max / eta_s of the macro step, and the
    value the advice aims at: :data:`COUPLING_MEASURED_MAX`, :data:`COUPLING_SAFE`, or with
    both-sides diffusion (:func:`stabilised`) :data:`COUPLING_BSD_MEASURED_MAX`,
    :data:`COUPLING_BSD_SAFE`."""
    if stabilised(P):
        return COUPLING_BSD_MEASURED_MAX, COUPLING_BSD_SAFE
    return COUPLING_MEASURED_MAX, COUPLING_SAFE


def dt_coupling_max(P) -> float:
    """The largest c = dt (1 + eta_p/eta_s) / lam of the macro step with bodies:
    :data:`DT_COUPLING_MAX` for the plain step, :data:`DT_COUPLING_SUBSTEPS_MAX` with
    substeps, :data:`DT_COUPLING_BSD_MAX` with both-sides diffusion (:func:`stabilised`)."""
    if stabilised(P):
        return DT_COUPLING_BSD_MAX
    return DT_COUPLING_MAX if P.numerics.substeps == 1 else DT_COUPLING_SUBSTEPS_MAX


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
    m = P.substeps
    sub = "" if m == 1 else f" of the substep dt/{m}"
    more = "" if m == 1 else f" (with {m} substeps: dt <= {m} times that)"
    if P.courant > COURANT_MAX:
        rate = P.max_rate
        at = "" if rate == abs(S.rate) else f" at the largest rate {rate:g} of the {S.protocol}"
        need = math.ceil(P.courant * m / COURANT_MAX)
        out.append(Limit(f"Courant number {P.courant:.3g}{sub} > {COURANT_MAX}",
                         f"|u|max = {rate * N.H / 2:g}{at}, h = {N.h:g}; allowed: dt <= "
                         f"{COURANT_MAX * N.h / (rate * N.H / 2):.4g} per stress (sub)step: "
                         f"--substeps {need} (or auto) at dt = {N.dt:g}"))
    if F.newtonian:
        return out
    limit = law_dt_limit(P)
    if N.dt / m > limit:
        params = resolve(load_law(F.law), F.law_params, F.law)
        given = "".join(f", {k} = {v!r}" for k, v in params.items())
        what = "dt" if m == 1 else f"dt/{m} = {N.dt / m:.6g}"
        out.append(Limit(f"{what} > {limit:.6g}, the limit of law {F.law!r}",
                         f"lam = {P.lam:g}{given}, We = {F.we:g}; lam/2 unless the law "
                         f"says otherwise; allowed: dt <= {limit:.6g}{more}"))
    if P.particles.count and N.dt > P.dt_coupling:
        how = ("both-sides diffusion" if stabilised(P) else
               "substeps" if m != 1 else "the plain step")
        out.append(Limit(f"dt > {dt_coupling_max(P)} lam / (1 + eta_p/eta_s) = "
                         f"{P.dt_coupling:.4g} with disks ({how})",
                         "the explicit stress and the flow it drives on the macro step, "
                         f"benchmarks/dt_relaxation.py and coupled_modes.py; allowed: dt <= "
                         f"{P.dt_coupling:.4g}" + ("" if stabilised(P) else
                                                   f", with --eta-x {F.eta_s:g} (both-sides "
                                                   "diffusion) more")))
    return out
