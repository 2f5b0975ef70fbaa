"""The five groups of a run's parameters, each a dataclass that checks itself: :class:`Fluid`
(the solvent, the polymer and its law), :class:`Particles` (the bodies and their contact
force), :class:`Shear` (the imposed shear history and the final strain), :class:`Numerics`
(the cell, its mesh, the time step and the solver) and :class:`Output` (what a run writes);
their flat names (:data:`FLAT`, those of the command line and of the older
``parameters.json``) and the check of a value's type against a field's annotation.

This module loads neither DOLFINx nor PETSc.
"""

from __future__ import annotations

import math
import numbers
import types
import typing
from dataclasses import dataclass, field, fields

import numpy as np

from fdsusp.fem.solvers import AUTO, SOLVERS
from fdsusp.laws.formfiles import law as load_law
from fdsusp.laws.interface import FORMULATIONS, has_log_form, resolve
from fdsusp.model.bodies import Bodies
from fdsusp.model.frame import LeesEdwards
from fdsusp.model.shapes import SHAPES, default_count, shape_of
from fdsusp.model.shear import Protocol, protocol

__all__ = ["FLAT", "FRAMES", "GROUPS", "Fluid", "Numerics", "Output", "Particles", "Shear",
           "check_types"]

#: The velocity references of the cell (``Numerics.frame``).
FRAMES = ("point", "balanced")
#: Most collocation points per disk, as a multiple of the default (about one per element).
POINTS_MAX_FACTOR = 4
#: Smallest eta_p / (eta_s + eta_p) of a polymer (0 is no polymer): below it lam / eta_p, which
#: scales tr A, loses all precision or overflows.
ETA_P_MIN = 1e-10
#: Smallest radius of a disk in cells of the mesh (below it the mesh does not see it), and
#: the radius below which a run is warned of as under-resolved (the paper's: 5 cells).
RADIUS_CELLS_MIN = 0.25
RADIUS_CELLS_WARN = 2
#: PETSc options that would change the saddle solver's type (refused: --solver chooses it).
SOLVER_TYPE_KEYS = ("ksp_type", "pc_type", "pc_factor_mat_solver_type", "mat_type")
#: a mesh finer than this is past any machine (the refusals' advice stops there).
N_MAX = 100_000
#: the largest |angle| of a body (rad): beyond, cos and sin of it lose digits to round-off.
ANGLE_MAX = 1000.0
#: Most frames of a movie (each is kept as a picture in the run folder).
MOVIE_MAX = 2000
#: Most stress substeps per macro step (a substep below 1e-8 of the macro step is refused).
SUBSTEPS_MAX = 10**8


def _what(hint, plural: bool = False) -> str:
    """A type annotation in words: "a number", "a list of integers", ..."""
    if hint is type(None):
        return "null"
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        names = [_what(h, plural) for h in typing.get_args(hint)]
        return ", ".join(names[:-1]) + " or " + names[-1]
    if typing.get_origin(hint) is list:
        (item,) = typing.get_args(hint) or (object,)
        return ("lists" if plural else "a list") + " of " + _what(item, plural=True)
    if hint is bool:
        return "true or false"
    word = {int: "integer", float: "number", str: "string"}.get(hint, "value")
    if plural:
        return word + "s"
    return ("an " if word[0] in "aeiou" else "a ") + word


def _fits(value, hint) -> bool:
    """Whether a value fits a type annotation of a Parameters field (ints for floats too)."""
    if hint is type(None):
        return value is None
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        return any(_fits(value, h) for h in typing.get_args(hint))
    if typing.get_origin(hint) is list or hint is list:
        (item,) = typing.get_args(hint) or (object,)
        return isinstance(value, (list, tuple, np.ndarray)) and all(_fits(v, item)
                                                                   for v in value)
    if hint is bool:
        return isinstance(value, (bool, np.bool_))
    if isinstance(value, (bool, np.bool_)):
        return hint is object
    if hint is int:
        return isinstance(value, numbers.Integral)
    if hint is float:
        return isinstance(value, numbers.Real)
    return hint is object or isinstance(value, hint)


def check_types(values: dict, group: type | None = None) -> None:
    """Refuse values of the wrong type for the parameters they name (by the annotations of
    the group's fields: a number for a float, also an integer; true or false for a bool; ...).

    Args:
        values: {name: value}: the flat names (:data:`FLAT`), or with ``group`` the names of
            its fields.
        group: One of the groups (:class:`Fluid`, ...), or None for flat names.

    Raises:
        ValueError: ``name = value: must be ...`` for the first value that does not fit.
    """
    for name, value in values.items():
        if group is not None:
            hints, key, label = typing.get_type_hints(group), name, name
        elif name in FLAT:
            g, key = FLAT[name]
            hints, label = typing.get_type_hints(GROUPS[g]), name
        else:
            continue
        if key in hints and not _fits(value, hints[key]):
            raise ValueError(f"{label} = {value!r}: must be {_what(hints[key])}")


def _not_finite(value) -> bool:
    """Whether a number, or any number in nested lists, is inf or nan."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return any(_not_finite(v) for v in value)
    return isinstance(value, numbers.Real) and not math.isfinite(value)


def _upgrade(data: dict) -> dict:
    """A record of an older version in today's keys: ``reverse_at`` and ``frequency`` were
    flat keys, now they are the shear protocol's options."""
    if isinstance(data, dict) and ({"reverse_at", "frequency"} & set(data)):
        data = dict(data)
        old = {k: data.pop(k) for k in ("reverse_at", "frequency") if k in data}
        for k, v in old.items():
            if not (v is None or isinstance(v, numbers.Real) and not isinstance(v, bool)):
                raise ValueError(f"{k} = {v!r}: must be a number")
        own = {"reversal": "reverse_at", "oscillatory": "frequency"}.get(data.get("shear"))
        if own in old and old[own] is not None and "shear_options" not in data:
            data["shear_options"] = {own: old[own]}
    return data


def _need(ok, msg) -> None:
    if not ok:
        raise ValueError(msg)


def _finite(group) -> None:
    """Refuse inf and nan in any field of a group (named by its flat name)."""
    check_types({f.name: getattr(group, f.name) for f in fields(group)}, type(group))
    for f in fields(group):
        v = getattr(group, f.name)
        _need(not _not_finite(v), f"{FLAT_NAME[type(group).__name__, f.name]} = {v}: must be "
              "finite (no inf or nan)")


@dataclass
class Fluid:
    """The fluid: a Newtonian solvent and a polymer with its constitutive law.

    Attributes:
        eta_s: Solvent viscosity.
        eta_p: Polymer viscosity.
        we: Weissenberg number lam * shear_rate.
        law: Constitutive form module: a name in forms/ or a path to a .py file.
        law_params: The law's own parameters by name (its ``PARAMETERS``, e.g.
            ``{"alpha": 0.1}`` for giesekus; ``--law-param alpha=0.1``); the others take the
            law's defaults (:mod:`fdsusp.laws.interface`).
        newtonian: A Newtonian fluid of viscosity eta_s + eta_p (no polymer stress).
        formulation: What the polymer update advances: "stress", tau itself (the paper's),
            or "log", Psi = log A of the conformation A (``--formulation log``; laws with a
            ``conformation_source``, :mod:`fdsusp.laws.interface`), which keeps A positive definite.
    """

    eta_s: float = 0.5
    eta_p: float = 0.5
    we: float = 0.5
    law: str = "oldroyd_b"
    law_params: dict = field(default_factory=dict)
    newtonian: bool = False
    formulation: str = "stress"

    @property
    def eta0(self) -> float:
        return self.eta_s + self.eta_p

    def check(self) -> None:
        """Refuse bad viscosities, We and law (the law is loaded, its parameters resolved)."""
        _finite(self)
        for name in ("eta_s", "eta_p"):
            v = getattr(self, name)
            _need(v >= 0, f"{name} = {v}: viscosities must be >= 0")
        _need(self.eta0 > 0, "eta_s + eta_p must be > 0")
        _need(self.formulation in FORMULATIONS, f"formulation = {self.formulation!r} "
              f"(--formulation): one of {', '.join(FORMULATIONS)}")
        law = load_law(self.law)
        if self.newtonian:
            return
        _need(self.formulation != "log" or has_log_form(law),
              f"formulation = 'log' (--formulation): law {self.law!r} has no "
              "conformation_source(A, lam, ...), the equation of its conformation that the "
              "log formulation needs (forms/law_template.py)")
        _need(self.eta_s > 0 or self.eta_p == 0,
              f"eta_s = 0 with a polymer (--eta-s): the explicit stress update needs a "
              f"solvent viscosity (the flow answers the stress at the rate |tau_p| / eta_s; "
              f"the run blows up at once); give eta_s > 0, or --newtonian for a fluid of "
              f"viscosity eta_p = {self.eta_p:g}")
        _need(self.eta_p == 0 or self.eta_p >= ETA_P_MIN * self.eta0,
              f"eta_p = {self.eta_p}: a polymer viscosity must be 0 or >= {ETA_P_MIN:g} "
              f"(eta_s + eta_p) = {ETA_P_MIN * self.eta0:.3g} (lam / eta_p scales tr A)")
        _need(self.we > 0, f"we = {self.we}: the Weissenberg number lam * shear_rate must be > 0")
        resolve(law, self.law_params, self.law)


@dataclass
class Particles:
    """The rigid bodies and the optional contact force between them.

    Attributes:
        disks: Disks as [x, y, radius] each.
        bodies: Bodies of any shape (:data:`fdsusp.model.shapes.SHAPES`), after the disks, as
            ``{"shape": "ellipse", "center": [x, y], "axes": [a, b], "angle": phi}`` (or
            ``{"shape": "circle", "center": [x, y], "radius": r}``); angle in radians,
            counter-clockwise from the flow direction, 0 if not given.
        points: Collocation points per body (one number for all, a list, or None for about
            one per element along the boundary).
        repulsion: Strength F0 of the optional short-range repulsion between bodies (0: off,
            as in the paper): F_i = sum_j F0 (1 - gap_ij / repulsion_range)^2 e_ij over the
            pairs closer than repulsion_range, e_ij the unit normal between them at the gap.
        repulsion_range: Gap below which the repulsion acts.
    """

    disks: list[list[float]] = field(default_factory=list)
    bodies: list[dict] = field(default_factory=list)
    points: int | list[int] | None = None
    repulsion: float = 0.0
    repulsion_range: float = 0.0

    @property
    def count(self) -> int:
        """The number of bodies, disks included."""
        return len(self.disks) + len(self.bodies)

    def records(self) -> list[dict]:
        """Every body as a record, the disks first."""
        return [{"shape": "circle", "center": [x, y], "radius": r} for x, y, r in self.disks] \
            + list(self.bodies)

    def check(self, L: float, H: float, n: int) -> None:
        """Refuse bad bodies in the cell [0, L) x [0, H) meshed n x n: a size outside
        (0, min(L, H)/2), a centre outside the cell, too few or too many collocation points,
        bodies that overlap (images included), a repulsion half given."""
        _finite(self)
        for name in ("repulsion", "repulsion_range"):
            v = getattr(self, name)
            _need(v >= 0, f"{name} = {v} must be >= 0")
        _need((self.repulsion > 0) == (self.repulsion_range > 0), "repulsion and "
              "repulsion_range: give both > 0 to switch the repulsion on, or neither")
        _need(all(isinstance(x, (list, tuple)) and len(x) == 3 and all(
            isinstance(v, numbers.Real) for v in x) for x in self.disks),
              f"disks = {self.disks}: each disk is [x, y, radius], three numbers")
        d = np.array(self.disks, dtype=float)
        rmax = min(L, H) / 2
        for i, (x, y, r) in enumerate(d.reshape(-1, 3)):
            _need(0 < r < rmax, f"disk {i}: radius = {r:g} must be in (0, {rmax:g}) "
                  "(0 < r < min(L, H)/2)")
            _need(0 <= x < L and 0 <= y < H, f"disk {i}: centre ({x:g}, {y:g}) must lie in "
                  f"[0, L) x [0, H) = [0, {L:g}) x [0, {H:g})")
        for i, rec in enumerate(self.bodies):
            _check_body(i, rec, L, H)
        if not self.count:
            return
        word = "disk" if not self.bodies else "body"
        _need(self.points is None or np.size(self.points) in (1, self.count),
              f"points = {self.points}: give one count, or one per {word} ({self.count})")
        h = min(L, H) / n
        for i, rec in enumerate(self.records()):
            r, size = _size(i, rec, len(d))
            need = RADIUS_CELLS_MIN * min(L, H) / r
            _need(r >= RADIUS_CELLS_MIN * h, f"{size} is under {RADIUS_CELLS_MIN} of a cell "
                  f"(h = {h:.3g} at n = {n}): the mesh cannot see it; " + (
                      f"give n >= {math.ceil(need)}" if need <= N_MAX else
                      f"no mesh can (n >= {need:.3g} would be needed): is its size right?"))
        default = self.default_points(h)
        counts = default if self.points is None else \
            np.broadcast_to(np.array(self.points, dtype=object), (self.count,)).tolist()
        _need(min(counts) >= 8, f"points = {counts}: each {word} needs >= 8 collocation points")
        for i, (m, m0) in enumerate(zip(counts, default)):
            _need(m <= POINTS_MAX_FACTOR * m0,
                  f"points = {m} for {word} {i}: at most {POINTS_MAX_FACTOR * m0} "
                  f"({POINTS_MAX_FACTOR} x the default {m0}, about one per element along the "
                  f"ring at n = {n})")
        gaps = self.build(h).gaps(LeesEdwards(L, H))
        i, j = (int(k) for k in np.unravel_index(np.argmin(gaps), gaps.shape))
        _need(gaps[i, j] > 0, f"{'bodies' if self.bodies else 'disks'} {min(i, j)} and "
              f"{max(i, j)} overlap at the start (gap {gaps[i, j]:.3g}, periodic and "
              "Lees-Edwards images included)")

    def warnings(self, L: float, H: float, n: int) -> list[str]:
        """What makes the run of checked disks of doubtful meaning, with the numbers: a
        radius under :data:`RADIUS_CELLS_WARN` cells, fewer points than half the default
        (points more than two elements apart), or a disk so close to the limit radius that
        fewer than two cells lie between it and its own periodic image."""
        h, out = min(L, H) / n, []
        counts = np.broadcast_to(np.array(self.points if self.points is not None else 0),
                                 (self.count,))
        for i, (rec, m) in enumerate(zip(self.records(), counts)):
            shape = shape_of(rec)
            r, size = _size(i, rec, len(self.disks))
            name = size.split(":")[0]
            if r < RADIUS_CELLS_WARN * h:
                out.append(f"{size} is only {r / h:.2g} cells (h = {h:.3g} at n = {n}): "
                           f"under-resolved; n >= {math.ceil(RADIUS_CELLS_WARN * min(L, H) / r)}"
                           f" gives {RADIUS_CELLS_WARN} cells")
            default = default_count(shape.perimeter, h)
            if m and m < default / 2:
                out.append(f"{name}: {m} collocation points, {shape.perimeter / m / h:.2g} "
                           f"cells apart on the ring: under-resolved (the default is "
                           f"{default}, about one per element)")
            gap = min(L, H) - 2 * shape.reach
            if gap < 2 * h:
                reach = f"radius = {r:g}" if rec["shape"] == "circle" else \
                    f"its reach {shape.reach:g}"
                out.append(f"{name}: {reach} leaves {gap:.3g} ({gap / h:.2g} cells) between "
                           f"the {'disk' if rec['shape'] == 'circle' else 'body'} and its "
                           f"periodic image, near the limit min(L, H)/2 = {min(L, H) / 2:g}: "
                           "the gap is not resolved")
        return out

    def default_points(self, h: float) -> list[int]:
        """About one collocation point per element along each body's boundary
        (:func:`fdsusp.model.shapes.default_count`)."""
        return [default_count(shape_of(r).perimeter, h) for r in self.records()]

    def build(self, h: float) -> Bodies:
        """The bodies, with their collocation point counts on a mesh of width h (no bodies
        for none)."""
        records = self.records()
        if not records:
            return Bodies.none()
        if self.points is None:
            pts = np.array(self.default_points(h))
        else:
            pts = np.broadcast_to(np.asarray(self.points, dtype=int), (len(records),)).copy()
        return Bodies.of(records, pts)


def _size(i: int, rec: dict, disks: int) -> tuple[float, str]:
    """(the smallest half-width of body i, its words): a disk's radius, another shape's
    inner distance (an ellipse's minor semi-axis); bodies after the ``disks`` disks are
    numbered from 0 among the bodies."""
    shape = shape_of(rec)
    if rec["shape"] == "circle" and i < disks:
        return shape.inner, f"disk {i}: radius = {shape.inner:g}"
    k = i - disks
    return shape.inner, (f"bodies[{k}] ({rec['shape']}): its smallest half-width "
                         f"{shape.inner:g}")


def _check_body(i: int, rec, L: float, H: float) -> None:
    """Refuse a bad record of body i (:attr:`Particles.bodies`)."""
    what = f"bodies[{i}] = {rec}"
    _need(isinstance(rec, dict) and rec.get("shape") in SHAPES,
          f"{what}: give {{\"shape\": one of {', '.join(SHAPES)}, \"center\": [x, y], ...}}")
    _need(not _not_finite(list(rec.values())), f"{what}: must be finite (no inf or nan)")
    cls = SHAPES[rec["shape"]]
    keys = {"shape", "center", "angle", *cls.KEYS}
    _need(set(rec) <= keys and set(cls.KEYS) | {"center"} <= set(rec),
          f"{what}: the keys of shape {rec['shape']!r} are {', '.join(sorted(keys))} "
          "(angle optional)")
    try:
        c = np.asarray(rec["center"], dtype=float)
    except (TypeError, ValueError):
        c = np.full(1, np.nan)
    _need(c.shape == (2,) and 0 <= c[0] < L and 0 <= c[1] < H,
          f"{what}: centre must be [x, y] in [0, L) x [0, H) = [0, {L:g}) x [0, {H:g})")
    _need(isinstance(rec.get("angle", 0.0), numbers.Real), f"{what}: angle must be a number")
    _need(abs(rec.get("angle", 0.0)) <= ANGLE_MAX, f"{what}: angle must be in [-{ANGLE_MAX:g}, "
          f"{ANGLE_MAX:g}] rad (give it modulo pi: a larger angle loses its rotation's digits "
          "to round-off)")
    try:
        cls.read(rec).check(min(L, H) / 2)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{what}: {err}") from None


@dataclass
class Shear:
    """The imposed shear history.

    Attributes:
        protocol: Shear protocol: steady (start-up), reversal, oscillatory or table
            (:mod:`fdsusp.model.shear`; ``--shear``).
        rate: Imposed shear rate (the amplitude of a time-dependent one); eta_r and Psi1r
            are normalised with it (``shear_rate``).
        options: The protocol's own options (its ``OPTIONS``): ``reverse_at``, the nominal
            strain of a reversal (None: half the final strain); ``frequency`` omega of
            oscillatory shear shear_rate cos(omega t); ``times`` and ``rates`` of a table
            (``shear_options``).
        strain: Final nominal strain shear_rate * t.
    """

    protocol: str = "steady"
    rate: float = 1.0
    options: dict = field(default_factory=dict)
    strain: float = 3.0

    @property
    def history(self) -> Protocol:
        """The imposed shear history."""
        return protocol(self.protocol, self.rate, self.options, self.strain / self.rate)

    def check(self, dt: float, allow_large_dt: bool) -> None:
        """Refuse a bad rate, strain or protocol option for time step dt."""
        _finite(self)
        for name, v in (("shear_rate", self.rate), ("strain", self.strain)):
            _need(v > 0, f"{name} = {v} must be > 0")
        self.history.check(dt, self.strain / self.rate, allow_large_dt)


@dataclass
class Numerics:
    """The cell, its mesh, the time step and the saddle solver.

    Attributes:
        n: Cells per side.
        L: Cell width.
        H: Cell height.
        dt: Time step.
        solver: Saddle solver, a name of :data:`fdsusp.fem.solvers.SOLVERS`: "schur" factors the
            fixed part of (44) once and solves each step through the Schur complement of the
            moving rows (:mod:`fdsusp.fem.solvers.schur`); "invariant" does the same with K0^-1
            looked up from the cell's invariance under shifts instead of solved for
            (:mod:`fdsusp.fem.solvers.invariant`, for many disks); "invariant-split" shares
            its dense work over the ranks (less memory a rank); "direct" factors the whole
            system at every step (the reference, slow); "auto" chooses by the bodies, the
            mesh and the ranks (:func:`fdsusp.fem.solvers.default_solver`).
        petsc_options: Extra PETSc options of the saddle solve, {key: value} without the
            prefix ``fdsusp_saddle_`` (``--petsc-option KEY=VALUE``), e.g.
            ``{"mat_mumps_icntl_14": "200"}``; they replace the defaults.
        allow_large_dt: Skip the explicit-stability checks on dt.
        frame: The velocity reference: "point", u(0, H/2) = 0 (the paper's), or "balanced":
            after every solve the constant c = (c_x, c_y) is added to u and to the bodies' U
            so that the mean u over Gamma3 plus that over Gamma1 is zero, the sides then
            moving at +-shear_rate H/2 on average with no mean flow across them. Every row of
            (44) is invariant to this change of Galilean frame; the bodies drift by int c dt
            against the point frame, and a configuration and its translate along x by whole
            cells run alike (the point frame's reference node is not translated). A disk
            near a sliding side drives the point frame's fluid at y = H to 0.8 shear_rate H,
            beyond the explicit transport limit that the check of dt assumes
            (docs/blowups.md).
        substeps: Stress substeps per flow solve: the flow (44) is solved every macro step
            dt, the stress advanced by DG/AB2 in ``substeps`` steps of dt/substeps with the
            velocity extrapolated linearly from the last two solves, each in the Lees-Edwards
            frame of its time (docs/model.md, time stepping); 1 is the plain scheme (43);
            "auto" the least count that keeps the measured Courant number of the substep
            under its limit, re-chosen as the flow changes.
        eta_x: Both-sides diffusion: an extra viscosity on the implicit side of (44),
            2 eta_x (D[u^{n+1}], D[v]), balanced by the same term on the extrapolated last
            velocity 2 u^n - u^{n-1} on the right-hand side (the residual is O(dt^2) and zero
            for a steady flow); it stabilises the explicit coupling of the stress and the
            flow (docs/model.md). K0 stays constant. 0: none.
    """

    n: int = 16
    L: float = 1.0
    H: float = 1.0
    dt: float = 0.0125
    solver: str = AUTO
    petsc_options: dict = field(default_factory=dict)
    allow_large_dt: bool = False
    frame: str = "point"
    substeps: int | str = 1
    eta_x: float = 0.0

    @property
    def h(self) -> float:
        """The cell width min(L, H) / n."""
        return min(self.L, self.H) / self.n

    @property
    def auto_substeps(self) -> bool:
        """Whether the substep count is chosen as the run goes (``substeps = "auto"``)."""
        return self.substeps == "auto"

    def check(self) -> None:
        """Refuse a bad mesh, cell, time step, solver or PETSc option."""
        m = self.substeps
        _need(m == "auto" or isinstance(m, numbers.Integral) and not isinstance(m, bool)
              and m >= 1, f"substeps = {m!r} (--substeps): must be an integer >= 1 or auto")
        _need(not isinstance(m, int) or m <= SUBSTEPS_MAX, f"substeps = {m} (--substeps) makes the "
              f"substep dt/substeps below {1 / SUBSTEPS_MAX:g} of the macro step dt: at most "
              f"{SUBSTEPS_MAX:.0e}")
        _finite(self)
        _need(self.n >= 2, f"n = {self.n}: cells per side must be an integer >= 2")
        _need(self.n <= N_MAX, f"n = {self.n} (--n): at most {N_MAX} cells per side")
        for name in ("L", "H", "dt"):
            v = getattr(self, name)
            _need(v > 0, f"{name} = {v} must be > 0")
        _need(self.eta_x >= 0, f"eta_x = {self.eta_x} (--eta-x): must be >= 0 (0: no "
              "both-sides diffusion)")
        _need(self.solver in (AUTO, *SOLVERS),
              f"solver = {self.solver!r}: one of {', '.join((AUTO, *SOLVERS))}")
        _need(self.frame in FRAMES, f"frame = {self.frame!r} (--frame): one of "
              f"{', '.join(FRAMES)}")
        for k, v in self.petsc_options.items():
            _need(isinstance(k, str) and k.replace("_", "").isalnum() and not
                  isinstance(v, (dict, list)) and not k.startswith("fdsusp_saddle_"),
                  f"petsc_options: {k!r} = {v!r} (--petsc-option KEY=VALUE): give an option "
                  "name without the leading '-' or the prefix fdsusp_saddle_, and a value, as "
                  "mat_mumps_icntl_14=200")
            _need(k not in SOLVER_TYPE_KEYS, f"petsc_options: {k} (--petsc-option): the saddle "
                  "solve is an LU factorisation by MUMPS, factored once where it can be; the "
                  "option may tune it (mat_mumps_icntl_*, mat_mumps_cntl_*) but not change its "
                  "type (choose a solver with --solver)")
            kind = int if k.startswith("mat_mumps_icntl_") else \
                float if k.startswith("mat_mumps_cntl_") else None
            if kind is not None:
                try:
                    kind(str(v))
                except ValueError:
                    _need(False, f"petsc_options: {k} = {v!r} (--petsc-option): MUMPS takes "
                          f"{'an integer' if kind is int else 'a number'} there")


@dataclass
class Output:
    """What a run writes, and where.

    Attributes:
        folder: Output folder (``output``, ``--output``).
        write_every: Write the fields every this many steps (the time series every step).
        snapshots: Nominal strains shear_rate * t at which to write a PNG of tr A with the
            disks (``trA_<strain>.png``, at the first step at or after each; in a Newtonian
            fluid the disks alone).
        movie: Nominal strain between the frames of ``movie.mp4``, an animation of tr A (in
            a Newtonian fluid the disks alone) over the run (0: none), from the first step,
            and the last; the pictures are kept in ``movie/`` (:mod:`fdsusp.post.pictures`).
        checkpoint_every: Write a checkpoint every this many steps (0: never; None: about
            every five minutes of work), and at the end (:mod:`fdsusp.run.checkpoint`).
    """

    folder: str = "results/startup_shear"
    write_every: int = 10
    snapshots: list[float] = field(default_factory=list)
    movie: float = 0.0
    checkpoint_every: int | None = None

    def check(self, strain: float, step: float) -> None:
        """Refuse bad output settings for a run to ``strain`` in steps of ``step`` strain.
        The folder itself is checked only when a run starts
        (:func:`fdsusp.run.preflight.check_output`)."""
        _finite(self)
        _need(self.write_every >= 1, f"write_every = {self.write_every} must be an integer >= 1")
        _need(self.checkpoint_every is None or self.checkpoint_every >= 0,
              f"checkpoint_every = {self.checkpoint_every} must be an integer >= 0 (0: none)")
        _need(self.movie == 0 or step <= self.movie <= strain,
              f"movie = {self.movie} (--movie): the strain between frames must be 0 (none) or "
              f"in [shear_rate * dt, strain] = [{step:g}, {strain:g}]")
        _need(self.movie == 0 or strain / self.movie <= MOVIE_MAX,
              f"movie = {self.movie} (--movie) makes {strain / max(self.movie, 1e-300):.0f}"
              f" frames: at most {MOVIE_MAX}, a strain between frames >= {strain / MOVIE_MAX:g}")
        _need(all(0 <= s <= strain for s in self.snapshots),
              f"snapshots = {self.snapshots}: strains must be in [0, strain] = [0, {strain:g}]")


#: The groups of :class:`Parameters` by name.
GROUPS = {"fluid": Fluid, "particles": Particles, "shear": Shear, "numerics": Numerics,
          "output": Output}
#: The flat name of every parameter (the command line's, and the older parameters.json's):
#: its group and field.
FLAT = {**{f.name: (g, f.name) for g, cls in GROUPS.items() for f in fields(cls)},
        "shear": ("shear", "protocol"), "shear_rate": ("shear", "rate"),
        "shear_options": ("shear", "options"), "output": ("output", "folder")}
for _name in ("protocol", "rate", "options", "folder"):
    del FLAT[_name]
#: The flat name of a group's field, by (class name, field).
FLAT_NAME = {(GROUPS[g].__name__, f): name for name, (g, f) in FLAT.items()}


def _group_values(flat: dict) -> dict[str, dict]:
    """{group: {field: value}} of flat names (:data:`FLAT`).

    Raises:
        ValueError: An unknown name.
    """
    out: dict[str, dict] = {g: {} for g in GROUPS}
    for k, v in flat.items():
        if k not in FLAT:
            raise ValueError(f"unknown parameter {k!r}; known: {', '.join(FLAT)}, demo")
        g, f = FLAT[k]
        out[g][f] = v
    return out


