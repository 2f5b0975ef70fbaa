"""Run parameters in groups, their defaults, the checks that refuse bad input, and the record
of a run.

:class:`Parameters` holds five groups, each a dataclass that checks itself: :class:`Fluid`
(the solvent, the polymer and its law), :class:`Particles` (the disks and their contact
force), :class:`Shear` (the imposed shear history and the final strain), :class:`Numerics`
(the cell, its mesh, the time step and the solver) and :class:`Output` (what a run writes).
The checks that tie groups together (the explicit stability limits, the disks in the cell)
are those of :meth:`Parameters.check`. :meth:`Parameters.of` takes the flat names of the
command line (``n``, ``we``, ``disks``, ``output``, ...: :data:`FLAT`), which is also how a
``parameters.json`` of the older flat layout is read.

This module loads neither DOLFINx nor PETSc.
"""

from __future__ import annotations

import json
import math
import numbers
import os
import types
import typing
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from fdsusp.checkpoint import replace_file
from fdsusp.formfiles import law as load_law
from fdsusp.formfiles import path as law_path
from fdsusp.frame import LeesEdwards
from fdsusp.laws import DT_LAM_MAX, FORMULATIONS, dt_limit, file_hash, has_log_form, resolve
from fdsusp.particles import Bodies
from fdsusp.shapes import SHAPES, default_count, shape_of
from fdsusp.shear import Protocol, protocol
from fdsusp.solvers import SOLVERS

__all__ = ["COUPLING_MEASURED_MAX", "COUPLING_SAFE", "COURANT_MAX", "COURANT_MEASURED_MAX",
           "DT_COUPLING_MAX", "FLAT", "FRAMES", "Fluid", "Numerics", "Output", "Parameters",
           "Particles", "Shear", "check_environment", "check_output", "check_reach",
           "check_types"]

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
#: The velocity references of the cell (``Numerics.frame``).
FRAMES = ("point", "balanced")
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
#: Most collocation points per disk, as a multiple of the default (about one per element).
POINTS_MAX_FACTOR = 4
#: Smallest eta_p / (eta_s + eta_p) of a polymer (0 is no polymer): below it lam / eta_p, which
#: scales tr A, loses all precision or overflows.
ETA_P_MIN = 1e-10
#: Smallest radius of a disk in cells of the mesh (below it the mesh does not see it), and
#: the radius below which a run is warned of as under-resolved (the paper's: 5 cells).
RADIUS_CELLS_MIN = 0.25
RADIUS_CELLS_WARN = 2
#: Most frames of a movie (each is kept as a picture in the run folder).
MOVIE_MAX = 2000
#: Most bytes of one name in a path (Linux's NAME_MAX, that of every common file system).
NAME_MAX = 255
#: Bytes a whole path may have (Linux's PATH_MAX, with its closing zero).
PATH_MAX = 4096
#: Most steps of a run: beyond it the time series alone is tens of GB and the run days long.
STEPS_MAX = 10**8
#: Bytes of a time-series row (about; more with disks).
ROW_BYTES = 350
#: Least seconds of a step per cell of the mesh (measured: 1.5e-5 at n = 100, 2.7e-5 at
#: n = 25; docs/results.md).
SECONDS_PER_CELL_STEP = 1e-5
#: Memory of a run: about this many bytes per cell (measured with demos/startup_shear.py:
#: 124 MB at n = 8, 207 MB at n = 32, 484 MB at n = 64) above a base of BYTES_BASE.
BYTES_PER_CELL = 9e4
BYTES_BASE = 1.2e8
#: Places no run writes into.
SYSTEM_DIRS = ("/proc", "/sys")


def check_output(path) -> None:
    """Refuse an output folder that cannot be made or written, writing nothing.

    Refused, naming --output: an empty path, an existing file, a path under a file, a path
    under /proc or /sys, a name longer than :data:`NAME_MAX` bytes, a dangling symbolic link
    or a loop of them on the way, and a folder whose nearest existing parent is not writable
    (a read-only place, or no permission). ``os.devnull`` is accepted: a run that only steps
    (:meth:`fdsusp.simulation.Simulation.advance`) writes nothing.

    Raises:
        ValueError: For a bad folder.
    """
    def refuse(what):
        raise ValueError(f"output = {str(path)!r} (--output): {what}")

    if not isinstance(path, (str, os.PathLike)) or not str(path).strip():
        refuse("give a folder")
    if str(path) == os.devnull:
        return
    given = Path(os.path.abspath(path))
    if len(os.fsencode(given)) >= PATH_MAX:
        refuse(f"the path has {len(os.fsencode(given))} bytes, more than the {PATH_MAX - 1} "
               "a path may have")
    for part in given.parts:
        if len(os.fsencode(part)) > NAME_MAX:
            refuse(f"the name {part[:20]}... has {len(os.fsencode(part))} bytes, more than "
                   f"the {NAME_MAX} a file name may have")
    for a in (given, *given.parents):
        if os.path.islink(a) and not os.path.exists(a):
            refuse(f"{a} is a symbolic link to nothing or a loop of links "
                   f"(-> {os.readlink(a)!r})")
    p = Path(os.path.realpath(path))
    for system in SYSTEM_DIRS:
        if p == Path(system) or Path(system) in p.parents:
            refuse(f"lies under {system}, which holds no files of runs")
    if p.exists() and not p.is_dir():
        refuse("is an existing file, not a folder")
    parent = p
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        refuse(f"lies under the file {parent}")
    if not os.access(parent, os.W_OK | os.X_OK):
        refuse(f"cannot write in {parent} (read-only, or no permission)")


def check_environment(environ=os.environ) -> None:
    """Refuse environment variables of fdsusp with bad values, naming them as options are:
    ``FDSUSP_SCHUR_GB``, the memory of the Schur solver's cache per rank in GB, must be a
    finite number > 0.

    Raises:
        ValueError: For a bad value.
    """
    gb = environ.get("FDSUSP_SCHUR_GB")
    if gb is None:
        return
    try:
        ok = math.isfinite(float(gb)) and float(gb) > 0
    except ValueError:
        ok = False
    _need(ok, f"FDSUSP_SCHUR_GB = {gb!r} (environment variable): the memory of the Schur "
          "solver's cache per rank in GB, a number > 0 (e.g. FDSUSP_SCHUR_GB=2), or unset it "
          "(a quarter of the machine's memory)")


def check_reach(P: Parameters, memory: float | None = None) -> None:
    """Refuse a run that cannot be made on this machine, with the estimate: more than
    :data:`STEPS_MAX` steps (a tiny dt), or a mesh whose memory, about
    :data:`BYTES_PER_CELL` per cell, exceeds the machine's.

    Args:
        P: The parameters (checked).
        memory: The machine's memory in bytes (None: asked of the system).

    Raises:
        ValueError: naming dt or n, the estimate and what would fit.
    """
    N = P.numerics
    days = P.steps * SECONDS_PER_CELL_STEP * N.n**2 / 86400
    _need(P.steps <= STEPS_MAX,
          f"dt = {N.dt:g} with strain = {P.shear.strain:g} (--dt, --strain) makes {P.steps:.3g} "
          f"steps, more than {STEPS_MAX:.0e}: at least {days:.3g} days of work (at "
          f"{SECONDS_PER_CELL_STEP:g} s per cell and step, measured) and "
          f"{P.steps * ROW_BYTES / 1e9:.3g} GB of time series; give dt >= "
          f"{P.shear.strain / (P.shear.rate * STEPS_MAX):.3g}")
    if memory is None:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    need = BYTES_BASE + BYTES_PER_CELL * N.n**2
    fits = math.isqrt(max(int((memory - BYTES_BASE) / BYTES_PER_CELL), 4))
    _need(need <= memory,
          f"n = {N.n} (--n): {N.n**2:.3g} cells need about {need / 1e9:.3g} GB of memory "
          f"(about {BYTES_PER_CELL / 1e3:.0f} kB per cell, measured), more than the "
          f"{memory / 1e9:.3g} GB of this machine; give n <= {fits}")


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
            law's defaults (:mod:`fdsusp.laws`).
        newtonian: A Newtonian fluid of viscosity eta_s + eta_p (no polymer stress).
        formulation: What the polymer update advances: "stress", tau itself (the paper's),
            or "log", Psi = log A of the conformation A (``--formulation log``; laws with a
            ``conformation_source``, :mod:`fdsusp.laws`), which keeps A positive definite.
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
        bodies: Bodies of any shape (:data:`fdsusp.shapes.SHAPES`), after the disks, as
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
        d = np.array(self.disks, dtype=float)
        _need(d.size == 0 or d.ndim == 2 and d.shape[1] == 3,
              f"disks = {self.disks}: each disk is [x, y, radius]")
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
        for i, r in enumerate(d.reshape(-1, 3)[:, 2]):
            _need(r >= RADIUS_CELLS_MIN * h, f"disk {i}: radius = {r:g} is under "
                  f"{RADIUS_CELLS_MIN} of a cell (h = {h:.3g} at n = {n}): the mesh cannot "
                  f"see it; give n >= {math.ceil(RADIUS_CELLS_MIN * min(L, H) / r)}")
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
        d = np.array(self.disks, dtype=float).reshape(-1, 3)
        h, out = min(L, H) / n, []
        counts = np.broadcast_to(np.array(self.points if self.points is not None else 0),
                                 (self.count,))[:len(d)]            # the disks come first
        for i, (r, m) in enumerate(zip(d[:, 2], counts)):
            if r < RADIUS_CELLS_WARN * h:
                out.append(f"disk {i}: radius = {r:g} is only {r / h:.2g} cells (h = {h:.3g} "
                           f"at n = {n}): under-resolved; n >= "
                           f"{math.ceil(RADIUS_CELLS_WARN * min(L, H) / r)} gives "
                           f"{RADIUS_CELLS_WARN} cells")
            if m and m < default_count(2 * math.pi * r, h) / 2:
                out.append(f"disk {i}: {m} collocation points, {2 * math.pi * r / m / h:.2g} "
                           f"cells apart on the ring: under-resolved (the default is "
                           f"{default_count(2 * math.pi * r, h)}, about one per element)")
            gap = min(L, H) - 2 * r
            if gap < 2 * h:
                out.append(f"disk {i}: radius = {r:g} leaves {gap:.3g} ({gap / h:.2g} cells) "
                           f"between the disk and its periodic image, near the limit "
                           f"min(L, H)/2 = {min(L, H) / 2:g}: the gap is not resolved")
        return out

    def default_points(self, h: float) -> list[int]:
        """About one collocation point per element along each body's boundary
        (:func:`fdsusp.shapes.default_count`)."""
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
    c = np.asarray(rec["center"], dtype=float)
    _need(c.shape == (2,) and 0 <= c[0] < L and 0 <= c[1] < H,
          f"{what}: centre must be [x, y] in [0, L) x [0, H) = [0, {L:g}) x [0, {H:g})")
    _need(isinstance(rec.get("angle", 0.0), numbers.Real), f"{what}: angle must be a number")
    try:
        cls.read(rec).check(min(L, H) / 2)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{what}: {err}") from None


@dataclass
class Shear:
    """The imposed shear history.

    Attributes:
        protocol: Shear protocol: steady (start-up), reversal, oscillatory or table
            (:mod:`fdsusp.shear`; ``--shear``).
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
        solver: Saddle solver, a name of :data:`fdsusp.solvers.SOLVERS`: "schur" factors the
            fixed part of (44) once and solves each step through the Schur complement of the
            moving rows (:mod:`fdsusp.schur`); "invariant" does the same with K0^-1 looked up
            from the cell's invariance under shifts instead of solved for (:mod:
            `fdsusp.invariant`, for many disks); "direct" factors the whole system at every
            step (the reference, slow).
        petsc_options: Extra PETSc options of the saddle solve, {key: value} without the
            prefix ``fdsusp_saddle_`` (``--petsc-option KEY=VALUE``), e.g.
            ``{"mat_mumps_icntl_14": "200"}``; they replace the defaults.
        allow_large_dt: Skip the explicit-stability checks on dt.
        frame: The velocity reference: "point", u(0, H/2) = 0 (the paper's), or "balanced":
            after every solve the constant (c, 0) is added to u and to the bodies' U so that
            the mean u_x over Gamma3 plus that over Gamma1 is zero, the sides then moving at
            +-shear_rate H/2 on average. Every row of (44) is invariant to this change of
            Galilean frame; the bodies' x drift by int c dt against the point frame. A disk
            near a sliding side drives the point frame's fluid at y = H to 0.8 shear_rate H,
            beyond the explicit transport limit that the check of dt assumes
            (docs/blowups.md).
    """

    n: int = 16
    L: float = 1.0
    H: float = 1.0
    dt: float = 0.0125
    solver: str = "schur"
    petsc_options: dict = field(default_factory=dict)
    allow_large_dt: bool = False
    frame: str = "point"

    @property
    def h(self) -> float:
        """The cell width min(L, H) / n."""
        return min(self.L, self.H) / self.n

    def check(self) -> None:
        """Refuse a bad mesh, cell, time step, solver or PETSc option."""
        _finite(self)
        _need(self.n >= 2, f"n = {self.n}: cells per side must be an integer >= 2")
        for name in ("L", "H", "dt"):
            v = getattr(self, name)
            _need(v > 0, f"{name} = {v} must be > 0")
        _need(self.solver in SOLVERS, f"solver = {self.solver!r}: one of {', '.join(SOLVERS)}")
        _need(self.frame in FRAMES, f"frame = {self.frame!r} (--frame): one of "
              f"{', '.join(FRAMES)}")
        for k, v in self.petsc_options.items():
            _need(isinstance(k, str) and k.replace("_", "").isalnum() and not
                  isinstance(v, (dict, list)) and not k.startswith("fdsusp_saddle_"),
                  f"petsc_options: {k!r} = {v!r} (--petsc-option KEY=VALUE): give an option "
                  "name without the leading '-' or the prefix fdsusp_saddle_, and a value, as "
                  "mat_mumps_icntl_14=200")


@dataclass
class Output:
    """What a run writes, and where.

    Attributes:
        folder: Output folder (``output``, ``--output``).
        write_every: Write the fields every this many steps (the time series every step).
        snapshots: Nominal strains shear_rate * t at which to write a PNG of tr A with the
            disks (``trA_<strain>.png``, at the first step at or after each).
        movie: Nominal strain between the frames of ``movie.mp4``, an animation of tr A over
            the run (0: none), from the first step, and the last; the pictures are kept in
            ``movie/`` (:mod:`fdsusp.pictures`).
        checkpoint_every: Write a checkpoint every this many steps (0: never; None: about
            every five minutes of work), and at the end (:mod:`fdsusp.checkpoint`).
    """

    folder: str = "results/startup_shear"
    write_every: int = 10
    snapshots: list[float] = field(default_factory=list)
    movie: float = 0.0
    checkpoint_every: int | None = None

    def check(self, strain: float, step: float, pictures: bool) -> None:
        """Refuse bad output settings for a run to ``strain`` in steps of ``step`` strain;
        ``pictures``: whether tr A exists to be drawn. The folder itself is checked only when
        a run starts (:func:`check_output`)."""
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
        if not pictures:
            _need(not self.snapshots and not self.movie, "snapshots and movie (pictures of "
                  "tr A) need a polymer stress: not with newtonian")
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


@dataclass
class Parameters:
    """Parameters of a run (units: L = H = 1, shear rate 1 by default), in groups.

    Build them from groups, ``Parameters(fluid=Fluid(we=1.0), particles=Particles(disks=
    [[0.5, 0.5, 0.2]]))``, or from the flat names of the command line,
    ``Parameters.of(we=1.0, disks=[[0.5, 0.5, 0.2]])``.

    Attributes:
        fluid: :class:`Fluid`.
        particles: :class:`Particles`.
        shear: :class:`Shear`.
        numerics: :class:`Numerics`.
        output: :class:`Output`.
        demo: The demo that makes the run ("single_particle.py"; None outside the demos),
            recorded with the parameters so that ``--config`` refuses the record of another
            demo (:meth:`from_file`).
    """

    fluid: Fluid = field(default_factory=Fluid)
    particles: Particles = field(default_factory=Particles)
    shear: Shear = field(default_factory=Shear)
    numerics: Numerics = field(default_factory=Numerics)
    output: Output = field(default_factory=Output)
    demo: str | None = None

    @classmethod
    def of(cls, **flat) -> Parameters:
        """Parameters from flat names (:data:`FLAT`: ``n``, ``we``, ``disks``, ``output``,
        ...) and ``demo``, the others their defaults."""
        return cls().replace(**flat)

    def replace(self, **flat) -> Parameters:
        """A copy with the parameters given by flat name (or whole groups, or ``demo``)."""
        demo = flat.pop("demo", self.demo)
        groups = {g: flat.pop(g) for g in list(flat) if g in GROUPS and
                  isinstance(flat[g], GROUPS[g])}
        for g, values in _group_values(flat).items():
            groups[g] = replace(groups.get(g, getattr(self, g)), **values)
        return replace(self, demo=demo, **groups)

    def extended(self, strain: float) -> Parameters:
        """The parameters of this run taken on (or cut back) to another final strain, its
        shear history kept: a reversal at half the old strain stays there."""
        S = self.shear
        if strain == S.strain:
            return self
        options = S.options
        if S.protocol == "reversal" and options.get("reverse_at") is None:
            options = {**options, "reverse_at": S.strain / 2}
        return replace(self, shear=replace(S, strain=strain, options=options))

    def flat(self) -> dict:
        """The parameters by flat name, and ``demo`` (the layout of the command line)."""
        return {**{k: getattr(getattr(self, g), f) for k, (g, f) in FLAT.items()},
                "demo": self.demo}

    def movie_frame(self, step: int) -> bool:
        """Whether the movie has a frame at this step: every ``movie`` strain (in whole
        steps) from the first step, and the last step."""
        movie = self.output.movie
        every = max(1, round(movie / (self.shear.rate * self.numerics.dt)))
        return movie > 0 and (step % every == 0 or step == self.steps)

    @property
    def lam(self) -> float:
        """Relaxation time We / shear rate."""
        return self.fluid.we / self.shear.rate

    @property
    def steps(self) -> int:
        """Time steps to the final strain."""
        return int(round(self.shear.strain / (self.shear.rate * self.numerics.dt)))

    @property
    def dt_coupling(self) -> float:
        """The largest dt of the explicit stress coupled to the disks:
        DT_COUPLING_MAX lam / (1 + eta_p/eta_s)."""
        return DT_COUPLING_MAX * self.lam * self.fluid.eta_s / self.fluid.eta0

    @property
    def courant(self) -> float:
        """|u|max dt / h, with |u|max = |shear_rate|max H / 2 of the particle-free cell at the
        largest rate the protocol imposes (:meth:`fdsusp.shear.Protocol.max_rate`)."""
        N = self.numerics
        return self.max_rate * N.H / 2 * N.dt / N.h

    @property
    def max_rate(self) -> float:
        """The largest |shear_rate(t)| of the run (the nominal rate but for a table)."""
        S = self.shear
        return S.history.max_rate(S.strain / S.rate)

    def dt_limit(self) -> float:
        """The law's largest dt of the explicit stress update (:func:`fdsusp.laws.dt_limit`,
        by default lam/2)."""
        law = load_law(self.fluid.law)
        return dt_limit(law, self.lam, resolve(law, self.fluid.law_params, self.fluid.law))

    def over_limits(self) -> list[str]:
        """The explicit stability limits that dt exceeds, in words (none: [])."""
        over = []
        if self.courant > COURANT_MAX:
            over.append(f"Courant number {self.courant:.3g} > {COURANT_MAX}")
        if not self.fluid.newtonian:
            limit = self.dt_limit()
            if self.numerics.dt > limit:
                over.append(f"dt > {limit:g}, the limit of law {self.fluid.law!r} (We = "
                            f"{self.fluid.we:g})")
            if self.particles.count and self.numerics.dt > self.dt_coupling:
                over.append(f"dt > {DT_COUPLING_MAX} lam / (1 + eta_p/eta_s) = "
                            f"{self.dt_coupling:.4g} with disks")
        return over

    def check(self) -> None:
        """Raise ValueError, naming the parameter and its allowed range, for bad input: each
        group's own check, then those that tie them together.

        Nothing is written or looked at (the output folder is checked when a run starts,
        :func:`check_output`), and the constitutive law is loaded and its interface checked
        (:func:`fdsusp.formfiles.law`).
        """
        F, S, N, out = self.fluid, self.shear, self.numerics, self.output
        _need(self.demo is None or isinstance(self.demo, str),
              f"demo = {self.demo!r}: must be a string or null")
        N.check()
        _finite(S)
        F.check()
        with np.errstate(all="ignore"):            # quantities the run divides by, as floats
            x = {k: np.float64(v) for k, v in (("L", N.L), ("H", N.H), ("n", N.n),
                                               ("shear_rate", S.rate), ("dt", N.dt),
                                               ("strain", S.strain), ("we", F.we),
                                               ("eta_s", F.eta_s), ("eta_p", F.eta_p))}
            derived = {"min(L, H) / n": min(x["L"], x["H"]) / x["n"],
                       "shear_rate * H": x["shear_rate"] * x["H"],
                       "shear_rate * dt": x["shear_rate"] * x["dt"],
                       "strain / (shear_rate * dt)": x["strain"] / (x["shear_rate"] * x["dt"]),
                       "eta_s + eta_p": x["eta_s"] + x["eta_p"]}
            if not F.newtonian:
                derived["lam = we / shear_rate"] = x["we"] / x["shear_rate"]
                if F.eta_p > 0:
                    derived["lam / eta_p"] = x["we"] / x["shear_rate"] / x["eta_p"]
        for name, v in derived.items():
            _need(np.isfinite(v) and (v > 0 or name.startswith("lam")),
                  f"{name} = {v:g}: must be a finite number > 0 (the parameters are out of "
                  "floating-point range)")
        S.check(N.dt, N.allow_large_dt)
        step = S.rate * N.dt
        steps = S.strain / step
        _need(round(steps) >= 1, f"strain = {S.strain} with dt = {N.dt} (--strain, --dt) "
              f"gives no step: strain must be >= shear_rate * dt = {step:g}")
        _need(abs(steps - round(steps)) <= 1e-9 * steps,
              f"strain = {S.strain} with dt = {N.dt} (--strain, --dt) is {steps:.6g} steps: it "
              f"must be a whole number of steps; the nearest allowed strain is "
              f"{round(steps) * step:.10g}")
        self.particles.check(N.L, N.H, N.n)
        out.check(S.strain, step, pictures=not F.newtonian)
        if F.newtonian:
            return
        law = load_law(F.law)
        law_params = resolve(law, F.law_params, F.law)
        try:
            law.check(eta_p=F.eta_p, lam=self.lam, **law_params)
        except ValueError:
            raise
        except Exception as err:   # a user's law: any other error there is bad input too
            raise ValueError(f"law = {F.law!r}: check(eta_p={F.eta_p}, lam={self.lam}) "
                             f"fails: {type(err).__name__}: {err}") from None
        if N.allow_large_dt:
            return
        h = N.h
        rate = self.max_rate
        at = "" if rate == abs(S.rate) else f" at the largest rate {rate:g} of the {S.protocol}"
        _need(self.courant <= COURANT_MAX,
              f"dt = {N.dt} gives Courant number {self.courant:.3g} > {COURANT_MAX} "
              f"(|u|max = {rate * N.H / 2:g}{at}, h = {h:g}); allowed: dt <= "
              f"{COURANT_MAX * h / (rate * N.H / 2):.4g}, or pass "
              "allow_large_dt (--allow-large-dt)")
        limit = dt_limit(law, self.lam, law_params)
        if limit == DT_LAM_MAX * self.lam:
            _need(N.dt <= limit,
                  f"dt = {N.dt} > {DT_LAM_MAX} lam = {limit:g}: the explicit stress "
                  "update needs dt <= lam/2; or pass allow_large_dt (--allow-large-dt)")
        given = "".join(f", {k} = {v!r}" for k, v in law_params.items())
        _need(N.dt <= limit,
              f"dt = {N.dt} > {limit:.6g}, the limit of law {F.law!r} (lam = {self.lam:g}"
              f"{given}) for the explicit stress update; or pass allow_large_dt "
              "(--allow-large-dt)")
        _need(not self.particles.count or N.dt <= self.dt_coupling,
              f"dt = {N.dt} > {DT_COUPLING_MAX} lam / (1 + eta_p/eta_s) = "
              f"{self.dt_coupling:.4g}: with disks the explicit stress and the flow it "
              "drives need it (benchmarks/dt_relaxation.py); or pass allow_large_dt "
              "(--allow-large-dt)")

    def bodies(self) -> Bodies:
        """The disks of the run as bodies, with their collocation point counts."""
        return self.particles.build(self.numerics.h)

    def code(self) -> dict:
        """The code files the run takes its equations from, by their sha256: ``law_hash``, the
        law file's, and ``forms_hash``, those of the shipped form modules of the flow and the
        transport ({module: sha256}); a file that cannot be read is left out."""
        names = ["stokes"]
        if not self.fluid.newtonian:
            names.append("transport")
            if self.fluid.formulation == "log":
                names.append("log_conformation")
        facts: dict = {"forms_hash": {}}
        for key, name in [("law_hash", self.fluid.law), *((n, n) for n in names)]:
            try:
                digest = file_hash(law_path(name))
            except (OSError, ValueError):
                continue
            if key == "law_hash":
                facts[key] = digest
            else:
                facts["forms_hash"][name] = digest
        return facts

    def unused(self) -> list[str]:
        """The recorded parameters that this run does not use (a Newtonian fluid has no
        polymer: no law, We or formulation), by flat name."""
        if not self.fluid.newtonian:
            return []
        return ["we", "law", "law_params", "formulation"]

    def save(self, path: Path, **extra) -> None:
        """Write the parameters, in groups (and extra facts of the run), as JSON, with the
        hashes of the code it runs (:meth:`code`) and the parameters it does not use
        (:meth:`unused`)."""
        unused = {"unused": self.unused()} if self.unused() else {}
        text = json.dumps({"parameters": asdict(self), **self.code(), **unused, **extra},
                          indent=2) + "\n"
        replace_file(Path(path), lambda f: f.write(text.encode()))

    @staticmethod
    def code_changes(recorded: dict, now: dict) -> list[str]:
        """The code files that changed between a record's hashes (:meth:`code`, as
        ``parameters.json`` holds them) and those of now, in words (none: []); a hash the
        record lacks (an older record) is not compared."""
        out = []
        pairs = [("the law file", recorded.get("law_hash"), now.get("law_hash"))]
        old_forms = recorded.get("forms_hash") if isinstance(recorded.get("forms_hash"),
                                                             dict) else {}
        pairs += [(f"forms/{k}.py", v, now.get("forms_hash", {}).get(k))
                  for k, v in old_forms.items()]
        for what, before, after in pairs:
            if before is not None and before != after:
                out.append(f"{what} changed (sha256 {str(before)[:12]} recorded, "
                           f"{str(after)[:12] if after else 'unreadable'} now)")
        return out

    @classmethod
    def from_file(cls, path, demo: str | None = None) -> Parameters:
        """The parameters of a recorded run (``parameters.json``, in groups or in the older
        flat layout), with every key and the type of every value checked
        (:func:`check_types`; integers are taken for numbers).

        Args:
            path: The file.
            demo: The demo that reads it: a record of another demo is refused. A record
                without ``demo`` (an older one, or made outside the demos) is taken.

        Raises:
            ValueError: ``path: ...`` naming what is wrong: no such file, not JSON, no
                "parameters" object, an unknown key, a value of the wrong type, another demo.
        """
        def refuse(what):
            raise ValueError(f"{path}: {what}")

        try:
            text = Path(path).read_text()
        except FileNotFoundError:
            refuse("no such file")
        except IsADirectoryError:
            refuse("is a folder: give its parameters.json")
        except (OSError, UnicodeDecodeError) as err:
            refuse(f"cannot be read: {err}")
        try:
            record = json.loads(text)
        except json.JSONDecodeError as err:
            refuse(f"not JSON: {err}")
        if not isinstance(record, dict) or not isinstance(record.get("parameters"), dict):
            refuse('not a record of a run: no "parameters" object (a parameters.json that a '
                   "run wrote)")
        data = dict(record["parameters"])
        grouped = {g: data.pop(g) for g in GROUPS if isinstance(data.get(g), dict)}
        try:
            flat = _upgrade(data)
            made_by = flat.pop("demo", None)
            check_types(flat)
            values = _group_values(flat)
            for g, d in grouped.items():
                unknown = sorted(set(d) - {f.name for f in fields(GROUPS[g])})
                if unknown:
                    raise ValueError(f"unknown parameter {g}.{unknown[0]!r}; known: "
                                     f"{', '.join(f.name for f in fields(GROUPS[g]))}")
                check_types(d, GROUPS[g])
                values[g].update(d)
        except ValueError as err:
            refuse(err)
        if not (made_by is None or isinstance(made_by, str)):
            refuse(f"demo = {made_by!r}: must be a string or null")
        if demo is not None and made_by is not None and made_by != demo:
            refuse(f"demo = {made_by!r}: the record of a run of {made_by}, not of {demo}; "
                   f"repeat it with demos/{made_by}")
        groups = {}
        for g, d in values.items():
            hints = typing.get_type_hints(GROUPS[g])
            groups[g] = GROUPS[g](**{k: float(v) if hints[k] is float else v
                                     for k, v in d.items()})
        return cls(demo=made_by, **groups)
