"""Run parameters: defaults, the checks that refuse bad input, and the record of a run."""

from __future__ import annotations

import json
import math
import numbers
import os
import types
import typing
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from fdsusp.flow import SOLVERS
from fdsusp.formfiles import _path as _law_path
from fdsusp.formfiles import law as load_law
from fdsusp.frame import LeesEdwards
from fdsusp.laws import dt_limit, file_hash, resolve
from fdsusp.particles import Bodies, Disks, default_points
from fdsusp.shear import Protocol, protocol

__all__ = ["COURANT_MAX", "DT_COUPLING_MAX", "Parameters", "check_output", "check_types"]

#: Largest Courant number |u|max dt / h of the explicit DG/AB2 stress update. The measured
#: AB2 limit of the upwind DQ1 operator (benchmarks/dg_stability.py) is 0.179 in the shear
#: flow, 0.167 in a uniform flow along x or y and 0.118 in a diagonal one; 0.125 admits the
#: paper's settings (dt = 0.01 at h = 1/25, 0.005 at 1/50).
COURANT_MAX = 0.125
#: Largest dt / lam of the AB2 relaxation (its stability limit is 1).
DT_LAM_MAX = 0.5
#: With disks the velocity answers the stress, at the rate (1 + eta_p/eta_s) / lam: the
#: largest dt (1 + eta_p/eta_s) / lam. benchmarks/dt_relaxation.py measured, at the Courant
#: limit (n = 25, r = 0.4), 0.25 stable and 0.375 (eta_p/eta_s = 0.25), 0.5 (1) unstable; away
#: from it 0.5 to 0.75 stable, on meshes n = 25 and 50 alike.
DT_COUPLING_MAX = 0.25
#: Most collocation points per disk, as a multiple of the default (about one per element).
POINTS_MAX_FACTOR = 4
#: Smallest eta_p / (eta_s + eta_p) of a polymer (0 is no polymer): below it lam / eta_p, which
#: scales tr A, loses all precision or overflows.
ETA_P_MIN = 1e-10
#: Most frames of a movie (each is kept as a picture in the run folder).
MOVIE_MAX = 2000
#: Places no run writes into.
SYSTEM_DIRS = ("/proc", "/sys")


def check_output(path) -> None:
    """Refuse an output folder that cannot be made or written, writing nothing.

    Refused, naming --output: an empty path, an existing file, a path under a file, a path
    under /proc or /sys, and a folder whose nearest existing parent is not writable (a
    read-only place, or no permission). ``os.devnull`` is accepted: a run that only steps
    (:meth:`fdsusp.simulation.Simulation.rows`) writes nothing.

    Raises:
        ValueError: For a bad folder.
    """
    def refuse(what):
        raise ValueError(f"output = {str(path)!r} (--output): {what}")

    if not isinstance(path, (str, os.PathLike)) or not str(path).strip():
        refuse("give a folder")
    if str(path) == os.devnull:
        return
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


def check_types(values: dict) -> None:
    """Refuse values of the wrong type for the Parameters fields they name (by the field
    annotations: a number for a float, also an integer; true or false for a bool; ...).

    Raises:
        ValueError: ``name = value: must be ...`` for the first value that does not fit.
    """
    hints = typing.get_type_hints(Parameters)
    for name, value in values.items():
        if name in hints and not _fits(value, hints[name]):
            raise ValueError(f"{name} = {value!r}: must be {_what(hints[name])}")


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


@dataclass
class Parameters:
    """Parameters of a run (units: L = H = 1, shear rate 1 by default).

    Attributes:
        n: Cells per side.
        we: Weissenberg number lam * shear_rate.
        dt: Time step.
        strain: Final nominal strain shear_rate * t.
        eta_s: Solvent viscosity.
        eta_p: Polymer viscosity.
        shear_rate: Imposed shear rate (the amplitude of a time-dependent one); eta_r and
            Psi1r are normalised with it.
        shear: Shear protocol: steady (start-up), reversal, oscillatory or table
            (:mod:`fdsusp.shear`).
        shear_options: The protocol's own options (its ``OPTIONS``): ``reverse_at``, the
            nominal strain of a reversal (None: half the final strain); ``frequency`` omega of
            oscillatory shear shear_rate cos(omega t); ``times`` and ``rates`` of a table.
        L: Cell width.
        H: Cell height.
        law: Constitutive form module: a name in forms/ or a path to a .py file.
        law_params: The law's own parameters by name (its ``PARAMETERS``, e.g.
            ``{"alpha": 0.1}`` for giesekus; ``--law-param alpha=0.1``); the others take the
            law's defaults (:mod:`fdsusp.laws`).
        newtonian: A Newtonian fluid of viscosity eta_s + eta_p (no polymer stress).
        disks: Disks as [x, y, radius] each.
        points: Collocation points per disk (one number for all, a list, or None for about
            one per element along the ring).
        repulsion: Strength F0 of the optional short-range repulsion between disks (0: off,
            as in the paper): F_i = sum_j F0 (1 - gap_ij / repulsion_range)^2 e_ij over the
            pairs closer than repulsion_range, e_ij the unit vector between the centres.
        repulsion_range: Gap below which the repulsion acts.
        output: Output folder.
        write_every: Write the fields every this many steps (the time series every step).
        snapshots: Nominal strains shear_rate * t at which to write a PNG of tr A with the
            disks (``trA_<strain>.png``, at the first step at or after each).
        movie: Nominal strain between the frames of ``movie.mp4``, an animation of tr A over
            the run (0: none), from the first step, and the last; the pictures are kept in
            ``movie/`` (:mod:`fdsusp.pictures`).
        allow_large_dt: Skip the explicit-stability checks on dt.
        solver: Saddle solver: "schur" factors the fixed part of (44) once and solves each
            step through the Schur complement of the moving rows (:mod:`fdsusp.schur`);
            "direct" factors the whole system at every step (the reference, slow).
        checkpoint_every: Write a checkpoint every this many steps (0: never; None: about
            every five minutes of work), and at the end (:mod:`fdsusp.checkpoint`).
        demo: The demo that makes the run ("single_particle.py"; None outside the demos),
            recorded with the parameters so that ``--config`` refuses the record of another
            demo (:meth:`from_file`).
    """

    n: int = 16
    we: float = 0.5
    dt: float = 0.0125
    strain: float = 3.0
    eta_s: float = 0.5
    eta_p: float = 0.5
    shear_rate: float = 1.0
    shear: str = "steady"
    shear_options: dict = field(default_factory=dict)
    L: float = 1.0
    H: float = 1.0
    law: str = "oldroyd_b"
    law_params: dict = field(default_factory=dict)
    newtonian: bool = False
    disks: list[list[float]] = field(default_factory=list)
    points: int | list[int] | None = None
    repulsion: float = 0.0
    repulsion_range: float = 0.0
    output: str = "results/startup_shear"
    write_every: int = 10
    snapshots: list[float] = field(default_factory=list)
    movie: float = 0.0
    allow_large_dt: bool = False
    solver: str = "schur"
    checkpoint_every: int | None = None
    demo: str | None = None

    def movie_frame(self, step: int) -> bool:
        """Whether the movie has a frame at this step: every ``movie`` strain (in whole
        steps) from the first step, and the last step."""
        every = max(1, round(self.movie / (self.shear_rate * self.dt)))
        return self.movie > 0 and (step % every == 0 or step == self.steps)

    @property
    def lam(self) -> float:
        """Relaxation time We / shear rate."""
        return self.we / self.shear_rate

    @property
    def history(self) -> Protocol:
        """The imposed shear history."""
        return protocol(self.shear, self.shear_rate, self.shear_options,
                        self.strain / self.shear_rate)

    @property
    def eta0(self) -> float:
        return self.eta_s + self.eta_p

    @property
    def steps(self) -> int:
        return int(round(self.strain / (self.shear_rate * self.dt)))

    @property
    def dt_coupling(self) -> float:
        """The largest dt of the explicit stress coupled to the disks:
        DT_COUPLING_MAX lam / (1 + eta_p/eta_s)."""
        return DT_COUPLING_MAX * self.lam * self.eta_s / self.eta0

    @property
    def courant(self) -> float:
        """|u|max dt / h, with |u|max = shear_rate H / 2 of the particle-free cell."""
        return abs(self.shear_rate) * self.H / 2 * self.dt / (min(self.L, self.H) / self.n)

    def check(self) -> None:
        """Raise ValueError, naming the parameter and its allowed range, for bad input.

        Nothing is written (the output folder is only looked at, :func:`check_output`), and the
        constitutive law is loaded and its interface checked (:func:`fdsusp.formfiles.law`).
        """
        def need(ok, msg):
            if not ok:
                raise ValueError(msg)

        check_types({f.name: getattr(self, f.name) for f in fields(self)})
        for f in fields(self):
            v = getattr(self, f.name)
            need(not _not_finite(v), f"{f.name} = {v}: must be finite (no inf or nan)")
        need(self.n >= 2, f"n = {self.n}: cells per side must be an integer >= 2")
        for name in ("L", "H", "shear_rate", "dt", "strain"):
            v = getattr(self, name)
            need(v > 0, f"{name} = {v} must be > 0")
        for name in ("repulsion", "repulsion_range"):
            v = getattr(self, name)
            need(v >= 0, f"{name} = {v} must be >= 0")
        need((self.repulsion > 0) == (self.repulsion_range > 0), "repulsion and "
             "repulsion_range: give both > 0 to switch the repulsion on, or neither")
        for name in ("eta_s", "eta_p"):
            v = getattr(self, name)
            need(v >= 0, f"{name} = {v}: viscosities must be >= 0")
        need(self.eta0 > 0, "eta_s + eta_p must be > 0")
        polymer = not self.newtonian
        if polymer:
            need(self.eta_p == 0 or self.eta_p >= ETA_P_MIN * self.eta0,
                 f"eta_p = {self.eta_p}: a polymer viscosity must be 0 or >= {ETA_P_MIN:g} "
                 f"(eta_s + eta_p) = {ETA_P_MIN * self.eta0:.3g} (lam / eta_p scales tr A)")
        with np.errstate(all="ignore"):            # quantities the run divides by, as floats
            x = {k: np.float64(getattr(self, k)) for k in ("L", "H", "n", "shear_rate", "dt",
                                                           "strain", "we", "eta_s", "eta_p")}
            derived = {"min(L, H) / n": min(x["L"], x["H"]) / x["n"],
                       "shear_rate * H": x["shear_rate"] * x["H"],
                       "shear_rate * dt": x["shear_rate"] * x["dt"],
                       "strain / (shear_rate * dt)": x["strain"] / (x["shear_rate"] * x["dt"]),
                       "eta_s + eta_p": x["eta_s"] + x["eta_p"]}
            if polymer:
                derived["lam = we / shear_rate"] = x["we"] / x["shear_rate"]
                if self.eta_p > 0:
                    derived["lam / eta_p"] = x["we"] / x["shear_rate"] / x["eta_p"]
        for name, v in derived.items():
            need(np.isfinite(v) and (v > 0 or name.startswith("lam")),
                 f"{name} = {v:g}: must be a finite number > 0 (the parameters are out of "
                 "floating-point range)")
        need(self.solver in SOLVERS, f"solver = {self.solver!r}: one of {', '.join(SOLVERS)}")
        self.history.check(self.dt, self.strain / self.shear_rate, self.allow_large_dt)
        step = self.shear_rate * self.dt
        steps = self.strain / step
        need(round(steps) >= 1, f"strain = {self.strain} with dt = {self.dt} (--strain, --dt) "
             f"gives no step: strain must be >= shear_rate * dt = {step:g}")
        need(abs(steps - round(steps)) <= 1e-9 * steps,
             f"strain = {self.strain} with dt = {self.dt} (--strain, --dt) is {steps:.6g} steps: "
             f"it must be a whole number of steps; the nearest allowed strain is "
             f"{round(steps) * step:.10g}")
        need(self.write_every >= 1, f"write_every = {self.write_every} must be an integer >= 1")
        need(self.checkpoint_every is None or self.checkpoint_every >= 0,
             f"checkpoint_every = {self.checkpoint_every} must be an integer >= 0 (0: none)")
        check_output(self.output)
        self._check_disks()
        law = load_law(self.law)
        need(self.movie == 0 or step <= self.movie <= self.strain,
             f"movie = {self.movie} (--movie): the strain between frames must be 0 (none) or "
             f"in [shear_rate * dt, strain] = [{step:g}, {self.strain:g}]")
        need(self.movie == 0 or self.strain / self.movie <= MOVIE_MAX,
             f"movie = {self.movie} (--movie) makes {self.strain / max(self.movie, 1e-300):.0f}"
             f" frames: at most {MOVIE_MAX}, a strain between frames >= "
             f"{self.strain / MOVIE_MAX:g}")
        if self.newtonian:
            need(not self.snapshots and not self.movie, "snapshots and movie (pictures of "
                 "tr A) need a polymer stress: not with newtonian")
            return
        need(all(0 <= s <= self.strain for s in self.snapshots),
             f"snapshots = {self.snapshots}: strains must be in [0, strain] = [0, {self.strain:g}]")
        need(self.we > 0, f"we = {self.we}: the Weissenberg number lam * shear_rate must be > 0")
        law_params = resolve(law, self.law_params, self.law)
        try:
            law.check(eta_p=self.eta_p, lam=self.lam, **law_params)
        except ValueError:
            raise
        except Exception as err:   # a user's law: any other error there is bad input too
            raise ValueError(f"law = {self.law!r}: check(eta_p={self.eta_p}, lam={self.lam}) "
                             f"fails: {type(err).__name__}: {err}") from None
        if not self.allow_large_dt:
            h = min(self.L, self.H) / self.n
            need(self.courant <= COURANT_MAX,
                 f"dt = {self.dt} gives Courant number {self.courant:.3g} > {COURANT_MAX} "
                 f"(|u|max = {self.shear_rate * self.H / 2:g}, h = {h:g}); allowed: dt <= "
                 f"{COURANT_MAX * h / (self.shear_rate * self.H / 2):.4g}, or pass "
                 "allow_large_dt (--allow-large-dt)")
            limit = dt_limit(law, self.lam, law_params)
            if limit == DT_LAM_MAX * self.lam:
                need(self.dt <= limit,
                     f"dt = {self.dt} > {DT_LAM_MAX} lam = {limit:g}: the explicit stress "
                     "update needs dt <= lam/2; or pass allow_large_dt (--allow-large-dt)")
            need(self.dt <= limit,
                 f"dt = {self.dt} > {limit:g}, the limit of law {self.law!r} for the explicit "
                 "stress update; or pass allow_large_dt (--allow-large-dt)")
            need(not self.disks or self.dt <= self.dt_coupling,
                 f"dt = {self.dt} > {DT_COUPLING_MAX} lam / (1 + eta_p/eta_s) = "
                 f"{self.dt_coupling:.4g}: with disks the explicit stress and the flow it "
                 "drives need it (benchmarks/dt_relaxation.py); or pass allow_large_dt "
                 "(--allow-large-dt)")

    def make_disks(self) -> Bodies:
        """The disks of the run, with their collocation point counts."""
        d = np.array(self.disks, dtype=float).reshape(-1, 3)
        h = min(self.L, self.H) / self.n
        if self.points is None:
            pts = np.array([default_points(r, h) for r in d[:, 2]], dtype=int)
        else:
            pts = np.broadcast_to(np.asarray(self.points, dtype=int), (len(d),)).copy()
        return Disks(d[:, :2], d[:, 2], pts)

    def _check_disks(self) -> None:
        d = np.array(self.disks, dtype=float)
        if d.size == 0:
            return
        if d.ndim != 2 or d.shape[1] != 3:
            raise ValueError(f"disks = {self.disks}: each disk is [x, y, radius]")
        rmax = min(self.L, self.H) / 2
        for i, (x, y, r) in enumerate(d):
            if not 0 < r < rmax:
                raise ValueError(f"disk {i}: radius = {r:g} must be in (0, {rmax:g}) "
                                 "(0 < r < min(L, H)/2)")
            if not (0 <= x < self.L and 0 <= y < self.H):
                raise ValueError(f"disk {i}: centre ({x:g}, {y:g}) must lie in [0, L) x [0, H) "
                                 f"= [0, {self.L:g}) x [0, {self.H:g})")
        if self.points is not None and np.size(self.points) not in (1, len(d)):
            raise ValueError(f"points = {self.points}: give one count, or one per disk "
                             f"({len(d)})")
        h = min(self.L, self.H) / self.n
        default = [default_points(r, h) for r in d[:, 2]]
        counts = default if self.points is None else \
            np.broadcast_to(np.array(self.points, dtype=object), (len(d),)).tolist()
        if min(counts) < 8:
            raise ValueError(f"points = {counts}: each disk needs >= 8 collocation points")
        for i, (m, m0) in enumerate(zip(counts, default)):
            if m > POINTS_MAX_FACTOR * m0:
                raise ValueError(f"points = {m} for disk {i}: at most {POINTS_MAX_FACTOR * m0} "
                                 f"({POINTS_MAX_FACTOR} x the default {m0}, about one per "
                                 f"element along the ring at n = {self.n})")
        disks = self.make_disks()
        gaps = disks.gaps(LeesEdwards(self.L, self.H))
        i, j = (int(k) for k in np.unravel_index(np.argmin(gaps), gaps.shape))
        if gaps[i, j] <= 0:
            raise ValueError(f"disks {min(i, j)} and {max(i, j)} overlap at the start (gap "
                             f"{gaps[i, j]:.3g}, periodic and Lees-Edwards images included)")

    def save(self, path: Path, **extra) -> None:
        """Write the parameters (and extra facts of the run) as JSON, with ``law_hash``, the
        sha256 of the law file's content."""
        try:
            facts = {"law_hash": file_hash(_law_path(self.law))}
        except (OSError, ValueError):
            facts = {}
        Path(path).write_text(json.dumps({"parameters": asdict(self), **facts, **extra},
                                         indent=2) + "\n")

    @classmethod
    def from_file(cls, path, demo: str | None = None) -> Parameters:
        """The parameters of a recorded run (``parameters.json``), with every key and the type
        of every value checked (:func:`check_types`; integers are taken for numbers).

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
        try:
            data = _upgrade(record["parameters"])
        except ValueError as err:
            refuse(err)
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(data) - set(known))
        if unknown:
            refuse(f"unknown parameter {unknown[0]!r}; known: {', '.join(known)}")
        try:
            check_types(data)
        except ValueError as err:
            refuse(err)
        made_by = data.get("demo")
        if demo is not None and made_by is not None and made_by != demo:
            refuse(f"demo = {made_by!r}: the record of a run of {made_by}, not of {demo}; "
                   f"repeat it with demos/{made_by}")
        hints = typing.get_type_hints(cls)
        data = {k: float(v) if hints[k] is float else v for k, v in data.items()}
        return cls(**data)
