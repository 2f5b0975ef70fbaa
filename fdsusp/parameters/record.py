"""The parameters of a run: :class:`Parameters` ties the five groups together
(:mod:`fdsusp.parameters.groups`), checks them once (each group's own check, then those that
tie them, the stability limits of :mod:`fdsusp.parameters.limits`), converts between steps
and strains, and records a run (``parameters.json``: :meth:`Parameters.save`,
:meth:`Parameters.from_file`). :meth:`Parameters.of` takes the flat names of the command
line (``n``, ``we``, ``disks``, ``output``, ...: :data:`fdsusp.parameters.groups.FLAT`),
which is also how a ``parameters.json`` of the older flat layout is read.

This module loads neither DOLFINx nor PETSc.
"""

from __future__ import annotations

import json
import math
import typing
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from fdsusp.files import replace_file
from fdsusp.laws.formfiles import law as load_law
from fdsusp.laws.formfiles import path as law_path
from fdsusp.laws.interface import file_hash, resolve
from fdsusp.model.bodies import Bodies
from fdsusp.parameters.groups import (
    FLAT,
    GROUPS,
    Fluid,
    Numerics,
    Output,
    Particles,
    Shear,
    _finite,
    _group_values,
    _need,
    _upgrade,
    check_types,
)
from fdsusp.parameters.limits import COURANT_MAX, dt_coupling_max, exceeded, law_dt_limit

__all__ = ["GOES_ON", "Parameters"]

#: The largest both-sides diffusion eta_x, in units of eta_s + eta_p (far beyond it the flow
#: solve's matrix is dominated by it: 1e300 made MUMPS fail).
ETA_X_MAX = 1e6

#: What a resumed run may change (by group or group.field): how far it runs, what it writes
#: and how the flow is solved (the direct solver and its options give the same flow).
GOES_ON = ("output", "shear.strain", "numerics.solver", "numerics.petsc_options",
           "numerics.allow_large_dt")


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

    def __post_init__(self) -> None:
        for g, kind in GROUPS.items():
            value = getattr(self, g)
            if not isinstance(value, kind):
                hint = (f"{kind.__name__}(**{g})" if isinstance(value, dict)
                        else f"{kind.__name__}(...)")
                raise TypeError(f"Parameters({g}=...): a {type(value).__name__} where a "
                                f"fdsusp.{kind.__name__} goes; give {hint}, or the flat names "
                                "to Parameters.of")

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
        every = max(1, round(movie / self.step_strain))
        return movie > 0 and (step % every == 0 or step == self.steps)

    @property
    def lam(self) -> float:
        """Relaxation time We / shear rate."""
        return self.fluid.we / self.shear.rate

    @property
    def step_strain(self) -> float:
        """The nominal strain of one step, shear_rate * dt."""
        return self.shear.rate * self.numerics.dt

    @property
    def steps(self) -> int:
        """Time steps to the final strain."""
        return self.steps_to(self.shear.strain)

    def steps_to(self, strain: float) -> int:
        """The step of a nominal strain (the nearest)."""
        return int(round(strain / self.step_strain))

    def strain_of(self, step: int) -> float:
        """The nominal strain of a step."""
        return step * self.shear.rate * self.numerics.dt

    @property
    def dt_coupling(self) -> float:
        """The largest macro step of the explicit stress coupled to the disks:
        c lam / (1 + eta_p/eta_s), c of the scheme
        (:func:`fdsusp.parameters.limits.dt_coupling_max`)."""
        return dt_coupling_max(self) * self.lam * self.fluid.eta_s / self.fluid.eta0

    @property
    def courant(self) -> float:
        """|u|max dt_s / h of the stress substep dt_s = dt / :attr:`substeps`, with |u|max =
        |shear_rate|max H / 2 of the particle-free cell at the largest rate the protocol
        imposes (:meth:`fdsusp.model.shear.Protocol.max_rate`)."""
        N = self.numerics
        return self.max_rate * N.H / 2 * (N.dt / self.substeps) / N.h

    @property
    def substeps(self) -> int:
        """The stress substeps per macro step: ``numerics.substeps``, or for "auto" the least
        count that the checks of dt allow (the Courant number with |u|max = |shear_rate|max
        H / 2 and the law's limit; a run then re-chooses it from the measured velocity)."""
        N = self.numerics
        if not N.auto_substeps:
            return int(N.substeps)
        courant = self.max_rate * N.H / 2 * N.dt / N.h
        law = math.inf if self.fluid.newtonian else self.law_limit()
        return max(1, math.ceil(courant / COURANT_MAX), math.ceil(N.dt / law))

    def law_limit(self) -> float:
        """The law's limit of the stress (sub)step (:func:`fdsusp.laws.interface.dt_limit`,
        lam/2 unless the law says otherwise)."""
        return law_dt_limit(self)

    @property
    def max_rate(self) -> float:
        """The largest |shear_rate(t)| of the run (the nominal rate but for a table)."""
        S = self.shear
        return S.history.max_rate(S.strain / S.rate)

    def over_limits(self) -> list[str]:
        """The explicit stability limits that dt is beyond, in words (none: [];
        :func:`fdsusp.parameters.limits.exceeded`)."""
        return [limit.words for limit in exceeded(self)]

    def check(self) -> None:
        """Raise ValueError, naming the parameter and its allowed range, for bad input: each
        group's own check, then those that tie them together. Parameters that passed are
        not checked again (until they change): a run checks them once.

        Nothing is written or looked at (the output folder is checked when a run starts,
        :func:`fdsusp.run.preflight.check_output`), and the constitutive law is loaded and its
        interface checked (:func:`fdsusp.laws.formfiles.law`).
        """
        if self.__dict__.get("_checked") == repr(self):
            return
        self._check()
        self.__dict__["_checked"] = repr(self)

    def _check(self) -> None:
        F, S, N, out = self.fluid, self.shear, self.numerics, self.output
        _need(self.demo is None or isinstance(self.demo, str),
              f"demo = {self.demo!r}: must be a string or null")
        N.check()
        _finite(S)
        _need(S.rate > 0, f"shear_rate = {S.rate:g}: must be > 0 (time is measured in "
              "1/shear_rate; a rate that changes in time or sign is --shear oscillatory, "
              "reversal or table)")
        _need(S.strain > 0, f"strain = {S.strain:g} (--strain): the final strain must be > 0")
        F.check()
        _need(N.eta_x <= ETA_X_MAX * F.eta0, f"eta_x = {N.eta_x:g} (--eta-x): at most "
              f"{ETA_X_MAX:g} (eta_s + eta_p) = {ETA_X_MAX * F.eta0:g}; both-sides diffusion "
              "of the order of eta_s stabilises the coupling (docs/model.md)")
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
        step = self.step_strain
        steps = S.strain / step
        _need(round(steps) >= 1, f"strain = {S.strain} with dt = {N.dt} (--strain, --dt) "
              f"gives no step: strain must be >= shear_rate * dt = {step:g}")
        _need(abs(steps - round(steps)) <= 1e-9 * steps,
              f"strain = {S.strain} with dt = {N.dt} (--strain, --dt) is {steps:.6g} steps: it "
              f"must be a whole number of steps; the nearest allowed strain is "
              f"{round(steps) * step:.10g}")
        self.particles.check(N.L, N.H, N.n)
        out.check(S.strain, step)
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
        over = exceeded(self)
        _need(not over, over and over[0].refusal(N.dt))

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
        polymer: no law, We or formulation, and no stress to substep or stabilise), by flat
        name."""
        if not self.fluid.newtonian:
            return []
        return ["we", "law", "law_params", "formulation", "substeps", "eta_x"]

    def save(self, path: Path, **extra) -> None:
        """Write the parameters, in groups (and extra facts of the run), as JSON, with the
        hashes of the code it runs (:meth:`code`) and the parameters it does not use
        (:meth:`unused`)."""
        unused = {"unused": self.unused()} if self.unused() else {}
        text = json.dumps({"parameters": asdict(self), **self.code(), **unused, **extra},
                          indent=2) + "\n"
        replace_file(Path(path), lambda f: f.write(text.encode()))

    def changes_from(self, recorded: dict) -> list[str]:
        """The parameters that differ from a record (:func:`dataclasses.asdict` of the
        parameters a checkpoint was written with), in words naming the field and both values
        (none: []). What may change when a run goes on is not compared: :data:`GOES_ON`."""
        def normal(d: dict) -> dict:
            shear = dict(d.get("shear", {}))
            options = dict(shear.get("options", {}))
            if shear.get("protocol") == "reversal" and options.get("reverse_at") is None:
                options["reverse_at"] = shear.get("strain", 0) / 2   # as extended() keeps it
            shear["options"] = options
            fluid = dict(d.get("fluid", {}))
            law = str(fluid.get("law"))
            if law.endswith(".py"):          # a law file may move with its run: its name
                fluid["law"] = Path(law).name  # here, its content by hash (code_changes)
            return {**d, "shear": shear, "fluid": fluid}

        old, now = (normal(json.loads(json.dumps(d))) for d in (recorded, asdict(self)))
        out = [f"demo: {old.get('demo')!r} in the checkpoint, {now['demo']!r} now"
               ] if old.get("demo") != now["demo"] else []
        for g in GROUPS:
            a = old.get(g) if isinstance(old.get(g), dict) else {}
            for k in sorted(set(a) | set(now[g])):
                if g not in GOES_ON and f"{g}.{k}" not in GOES_ON and a.get(k) != now[g].get(k):
                    out.append(f"{g}.{k}: {a.get(k)!r} in the checkpoint, {now[g].get(k)!r} "
                               "now")
        return out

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

