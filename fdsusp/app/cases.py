"""The cases of a steady sweep: a case (:class:`Case`: a run with the period of its
response), what decides its results (:func:`settings`) and the record that marks it done
(``steady.json``: :func:`done`, :func:`finished`, :func:`record`), the checks of a sweep before
anything runs (:func:`check_cases`), and when a case is steady (:func:`plan`: decisions at whole
periods only, from the period means up to there, so a case stopped and resumed anywhere ends
as one that was not). Running them is :mod:`fdsusp.app.sweep`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fdsusp.parameters import Parameters
from fdsusp.post.average import Periods, period_means, relative_changes, steady
from fdsusp.run.preflight import check_environment, check_reach

__all__ = ["DONE_FILE", "FIRST", "KINEMATIC", "STRETCH_MAX", "Case", "check_cases", "checkpoint_of",
           "done", "finished", "periods_of", "plan", "record", "settings", "stats",
           "whole_periods"]

#: The file that marks a case done, with its results.
DONE_FILE = "steady.json"
#: Periods run before the first comparison.
FIRST = 2
#: Most periods in one stretch between decisions.
STRETCH_MAX = 8
#: Parameters that do not change the results (left out of the comparison of settings).
NOT_RESULTS = ("strain", "output", "write_every", "checkpoint_every", "snapshots", "movie",
               "demo")
#: Time-series columns that are positions and times, not responses (no statistics kept).
KINEMATIC = ("time", "strain", "shift", "shear_rate")




@dataclass
class Case:
    """One case of a sweep.

    Attributes:
        name: Its name, also its folder's under the sweep folder.
        params: The run (``output`` is the case folder; ``strain`` is set per stretch).
        period: Period of the response in the strain.
        columns: Time-series columns whose period means must agree (all-NaN ones, such as
            psi1_r of a Newtonian fluid, are left out).
    """

    name: str
    params: Parameters
    period: float = 1.0
    columns: list[str] = field(default_factory=lambda: ["eta_r", "psi1_r", "omega_0"])

    @property
    def folder(self) -> Path:
        return Path(self.params.output.folder)

    def to_dict(self) -> dict:
        return {"name": self.name, "params": self.params.flat(), "period": self.period,
                "columns": list(self.columns)}

    @classmethod
    def from_dict(cls, d: dict) -> Case:
        return cls(d["name"], Parameters.of(**d["params"]), float(d["period"]),
                   list(d["columns"]))


def _json(x):
    """x as JSON gives it back (tuples as lists, numpy numbers as floats)."""
    return json.loads(json.dumps(x, default=float))


def settings(case: Case, tol: float, max_strain: float) -> dict:
    """What decides a case's results: its parameters (but the output ones), tol, the max
    strain, the period and the converged columns. A case is done when its steady.json records
    the same."""
    p = {k: v for k, v in case.params.flat().items() if k not in NOT_RESULTS}
    return _json({"parameters": p, "tol": tol, "max_strain": max_strain,
                  "period": case.period, "columns": case.columns})


def _recorded_parameters(folder: Path) -> dict | None:
    """The parameters of the run in a folder, less the output ones, as this version reads
    its parameters.json (:meth:`Parameters.from_file`: older records are brought up to
    date); None if there is none or it cannot be read."""
    try:
        P = Parameters.from_file(folder / "parameters.json")
    except ValueError:
        return None
    return _json({k: v for k, v in P.flat().items() if k not in NOT_RESULTS})


def done(case: Case, tol: float, max_strain: float) -> dict | None:
    """The case's results if its steady.json records the same settings and its folder holds
    the run of its parameters, else None."""
    try:
        rec = json.loads((case.folder / DONE_FILE).read_text())
    except (OSError, ValueError):
        return None
    want = settings(case, tol, max_strain)
    got = rec.get("settings") if isinstance(rec, dict) else None
    if not isinstance(got, dict) or any(got.get(k) != v for k, v in want.items()
                                        if k != "parameters"):
        return None
    return rec if _recorded_parameters(case.folder) == want["parameters"] else None


def checkpoint_of(folder: Path) -> dict | None:
    """The checkpoint record of a case folder, None if there is none (or it is unreadable)."""
    try:
        return json.loads((folder / "checkpoint" / "checkpoint.json").read_text())
    except (OSError, ValueError):
        return None


def check_cases(cases: list[Case], tol: float, max_strain: float, ranks: int,
          overwrite: bool = False) -> None:
    """Refuse a sweep before anything runs.

    Refused: no cases, two cases with one folder, tol < 0 (0: every case runs to the max
    strain), a max strain below FIRST
    periods, parameters that :meth:`Parameters.check` refuses (at one period and at the max
    strain), a period that is not a whole number of steps, ``checkpoint_every`` 0 (the
    stretches go on from checkpoints), a case folder that holds a run of
    other parameters (unless ``overwrite``), and an unfinished case whose checkpoint was
    written by another number of ranks than ``ranks`` (unless ``overwrite``).

    Raises:
        ValueError: Naming the option or the case.
    """
    check_environment()
    if not cases:
        raise ValueError("the grid is empty: no case to run")
    folders = [c.folder.resolve() for c in cases]
    if len(set(folders)) < len(folders):
        raise ValueError("two cases share a folder (a radius or We given twice?)")
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol >= 0):
        raise ValueError(f"--tol {tol}: must be a number >= 0 (0: run to the max strain)")
    for c in cases:
        P, T = c.params, c.period
        if not (math.isfinite(max_strain) and max_strain >= FIRST * T - 1e-9 * T):
            raise ValueError(f"--max-strain {max_strain:g}: must be at least {FIRST} periods "
                             f"(strain {FIRST * T:g}), to compare two period means")
        if P.output.checkpoint_every == 0:
            raise ValueError("--checkpoint-every 0: a case runs in stretches, each going on "
                             "from the checkpoint that ends the last; give STEPS >= 1 (or "
                             "leave it out)")
        rate, n = P.shear.rate, P.numerics.n
        steps = T / P.step_strain
        if abs(steps - round(steps)) > 1e-9 * steps or round(steps) < 1:
            raise ValueError(f"--dt {P.numerics.dt:g}: a period (strain {T:g}) must be a whole "
                             f"number of steps, not {steps:.6g}; e.g. dt = "
                             f"{T / (rate * max(1, math.ceil(steps))):.6g}")
        for strain in (T, whole_periods(max_strain, T) * T):
            # the first stretch (its simulation is made for the last: pictures at later
            # strains are taken then)
            shots = [x for x in P.output.snapshots if x <= strain]
            try:
                P.replace(strain=strain, snapshots=shots).check()
                check_reach(P.replace(strain=strain))
            except ValueError as err:
                raise ValueError(f"case {c.name}: {err}") from None
        if n**2 < ranks:
            raise ValueError(f"--n {n}: {n**2} cells for {ranks} ranks per case; every "
                             "rank needs a cell (--ranks-per-case)")
        if overwrite or done(c, tol, max_strain) is not None:
            continue
        rec = _recorded_parameters(c.folder)
        if rec is None and (c.folder / "parameters.json").is_file():
            try:
                Parameters.from_file(c.folder / "parameters.json")
            except ValueError as err:
                raise ValueError(f"{c.folder} holds a run this version cannot read ({err}): "
                                 "pass --overwrite to redo the sweep's cases, or another "
                                 "--output") from None
        want = settings(c, tol, max_strain)["parameters"]
        if rec is not None and rec != want:
            diff = sorted(k for k in set(rec) | set(want) if rec.get(k) != want.get(k))
            raise ValueError(f"{c.folder} holds a run of other parameters ({', '.join(diff)}):"
                             " pass --overwrite to redo the sweep's cases, or another --output")
        ck = checkpoint_of(c.folder)
        if rec is not None and ck is not None and ck.get("ranks") != ranks:
            raise ValueError(f"{c.folder}: its checkpoint was written by {ck.get('ranks')} "
                             f"rank(s) per case; resume it with --ranks-per-case "
                             f"{ck.get('ranks')} (now {ranks}), or pass --overwrite")


def whole_periods(strain: float, T: float) -> int:
    """Whole periods in a strain."""
    return int(math.floor(strain / T + 1e-9))


def plan(means: dict[str, np.ndarray], tol: float, k_max: int) -> tuple[bool, int]:
    """Where a case stands, from the means of the whole periods run so far.

    The decisions are taken at whole periods k = FIRST, then k + the stretch decided there:
    one period, or, once three means give two changes that fall by a ratio q < 1, the
    periods in which the largest change should fall below tol at that rate (at most
    STRETCH_MAX). At each decision the case is finished if its last two period means agree
    to tol, or k reaches k_max. Every decision uses the means up to its own k only, so the
    decisions are the same however far the data go.

    Args:
        means: Column -> the means of the whole periods run (equal lengths; all-NaN columns
            are left out).
        tol: Relative tolerance; 0 runs every case to k_max (an ensemble of long runs).
        k_max: Most periods.

    Returns:
        (finished, k): finished after k periods, or run on to k periods.
    """
    means = {c: np.asarray(m, dtype=float) for c, m in means.items()
             if not np.all(np.isnan(m))}
    available = min((len(m) for m in means.values()), default=0)
    k = min(FIRST, k_max)
    while True:
        if k > available:
            return False, k
        part = {c: periods_of(m[:k]) for c, m in means.items()}
        converged = tol > 0 and steady(part, tol)[0]
        if converged or k >= k_max:
            return True, k
        k = min(k + _stretch({c: m[:k] for c, m in means.items()}, tol), k_max)


def periods_of(m: np.ndarray) -> Periods:
    """Period means m as :class:`fdsusp.post.average.Periods` of unit period."""
    return Periods(np.arange(len(m), dtype=float), 1.0, m, m, m)


def _stretch(means: dict[str, np.ndarray], tol: float) -> int:
    """Periods to run before the next decision (:func:`plan`); with tol = 0 (run to the
    max strain) the longest stretch."""
    if tol == 0:
        return STRETCH_MAX
    need = 1
    for m in means.values():
        if len(m) < 3:
            return 1
        d0, d1 = relative_changes(m[-3:])
        if not d1 > tol:
            continue
        q = d1 / d0 if d0 > 0 else math.inf
        if not 0 < q < 0.95:
            return 1
        need = max(need, math.ceil(math.log(tol / d1) / math.log(q)))
    return max(1, min(need, STRETCH_MAX))


def stats(series: dict[str, np.ndarray], T: float, k: int, columns) -> tuple[dict, dict]:
    """(means of the first k periods, {column: mean, min, max over period k}) of the
    response columns."""
    s = series["strain"]
    means, last = {}, {}
    if len(s) < 2 or k < 1:                          # stopped at the first row
        return {c: np.zeros(0) for c in columns}, {}
    for c in columns:
        p = period_means(s, series[c], T)
        means[c] = p.mean[:k]
        last[c] = {"mean": float(p.mean[k - 1]), "min": float(p.min[k - 1]),
                   "max": float(p.max[k - 1])}
    return means, last


def _nan_to_none(x):
    if isinstance(x, dict):
        return {k: _nan_to_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_nan_to_none(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def record(case, tol, max_strain, comm, status, k, changes, last, means, seconds, resumed,
           message=None) -> dict:
    """The steady.json of a case: its settings, status, periods, changes and statistics."""
    T = case.period
    conv = [v for c, v in changes.items()
            if c in case.columns and v is not None and math.isfinite(v)]
    return _nan_to_none(_json({
        "case": case.name, "settings": settings(case, tol, max_strain), "status": status,
        "converged": status == "converged", "message": message, "periods": k,
        "strain_from": (k - 1) * T if k else None, "strain_to": k * T if k else None,
        "change": max(conv) if conv else None, "changes": changes, "last_period": last,
        "period_means": {c: list(map(float, m)) for c, m in means.items()},
        "seconds": seconds, "resumed": resumed, "ranks": comm.size}))


def finished(folder) -> list[tuple[Case, dict]]:
    """Every case done in a sweep folder, of this sweep or of an earlier one (whose grid may
    have held other cases): each case folder whose steady.json agrees with its run by its own
    settings (:func:`done`), with that record, in name order."""
    out = []
    for d in sorted(Path(folder).iterdir()) if Path(folder).is_dir() else []:
        try:
            rec = json.loads((d / DONE_FILE).read_text())
            got = rec["settings"]
            P = Parameters.from_file(d / "parameters.json").replace(output=str(d))
            case = Case(d.name, P, float(got["period"]), list(got["columns"]))
        except (OSError, ValueError, KeyError, TypeError):
            continue
        rec = done(case, got["tol"], got["max_strain"])
        if rec is not None:
            out.append((case, rec))
    return out
