"""Averages of a run's time series over whole periods of the strain, and the steady state.

A disk centred in the sliding bi-periodic cell sees the same configuration of itself and its
images every strain T = L / H (time L / (shear rate H)), so once the stress has developed
every quantity repeats with that period (paper, section 4.1.2). The steady values of section
4.1.3 are the means over a whole period, and the periodic state is steady when the means of
successive periods agree. Everything here integrates in the strain by the trapezoid rule on
the rows, with the values at the ends of a period interpolated linearly when they fall
between rows, so a series that is linear between rows is averaged exactly.

For runs without a period (two or six disks) :func:`window` gives the mean and the spread
after a strain, and :func:`find_period` estimates a period from the series itself.

Command: ``python -m fdsusp.post.average RUN_FOLDER --from-strain S [--period T|auto]``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fdsusp.files import EXIT

__all__ = ["Periods", "find_period", "period_means", "relative_changes", "steady",
           "window"]

#: Slack, in units of the row spacing, by which a period end may pass the last row.
_SLACK = 1e-6


def _integral(s: np.ndarray, y: np.ndarray, a: float, b: float) -> tuple[float, float, float]:
    """(int_a^b y ds, min, max of y on [a, b]) of the piecewise linear y(s) through the rows."""
    ya, yb = np.interp([a, b], s, y)
    inner = (s > a) & (s < b)
    ss = np.concatenate([[a], s[inner], [b]])
    yy = np.concatenate([[ya], y[inner], [yb]])
    return float(np.sum(0.5 * (yy[1:] + yy[:-1]) * np.diff(ss))), float(yy.min()), \
        float(yy.max())


@dataclass
class Periods:
    """Means, minima and maxima of a series over consecutive whole periods.

    Attributes:
        start: Strain at the start of each period.
        period: The period (strain).
        mean: Mean over each period.
        min: Minimum over each period (of the rows and the interpolated ends).
        max: Maximum over each period.
    """

    start: np.ndarray
    period: float
    mean: np.ndarray
    min: np.ndarray
    max: np.ndarray

    def __len__(self) -> int:
        return len(self.mean)


def period_means(strain, values, period: float, start: float = 0.0) -> Periods:
    """Means over the whole periods [start + kT, start + (k + 1)T] that the rows cover.

    Args:
        strain: Increasing strains of the rows.
        values: The series at the rows (NaN rows make NaN means).
        period: T > 0.
        start: Strain of the first period's start (>= the first row).

    Raises:
        ValueError: For a period <= 0, fewer than two rows, strains not increasing, or a start
            outside the rows.
    """
    s, y = np.asarray(strain, dtype=float), np.asarray(values, dtype=float)
    if not period > 0:
        raise ValueError(f"period = {period}: must be > 0")
    if s.ndim != 1 or s.shape != y.shape or len(s) < 2:
        raise ValueError("strain and values: two equal-length series of >= 2 rows")
    if not np.all(np.diff(s) > 0):
        raise ValueError("strain: the rows must have increasing strains")
    slack = _SLACK * float(np.min(np.diff(s)))
    if not s[0] - slack <= start <= s[-1] + slack:
        raise ValueError(f"start = {start:g}: outside the rows' strains [{s[0]:g}, {s[-1]:g}]")
    count = int(math.floor((s[-1] - start + slack) / period))
    starts = start + period * np.arange(max(count, 0))
    out = np.full((3, len(starts)), np.nan)
    for k, a in enumerate(starts):
        b = min(a + period, s[-1])                   # within the slack of the last row
        area, lo, hi = _integral(s, y, max(a, s[0]), b)
        out[:, k] = area / period, lo, hi
    return Periods(starts, float(period), *out)


def relative_changes(means) -> np.ndarray:
    """|m_k - m_(k-1)| / |m_k| between successive period means (k >= 1); 0 where both are 0."""
    m = np.asarray(means, dtype=float)
    d = np.abs(np.diff(m))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(d == 0, 0.0, d / np.abs(m[1:]))


def steady(periods: dict[str, Periods], tol: float) -> tuple[bool, float]:
    """Whether the last two period means of every series agree to ``tol`` relative.

    Series whose means are all NaN (Psi1r of a Newtonian run) are left out.

    Returns:
        (converged, the largest relative change between the last two periods; inf with
        fewer than two periods).
    """
    worst = 0.0
    for p in periods.values():
        if np.all(np.isnan(p.mean)):
            continue
        if len(p) < 2:
            return False, math.inf
        change = float(relative_changes(p.mean[-2:])[0])
        worst = max(worst, change if math.isfinite(change) else math.inf)
    return worst <= tol, worst


def window(strain, values, start: float, stop: float | None = None) -> dict[str, float]:
    """Mean, standard deviation, minimum and maximum over the strains [start, stop].

    The mean and the deviation are integrals in the strain (trapezoid), so uneven rows
    weigh by their spacing.

    Args:
        strain: Increasing strains of the rows.
        values: The series.
        start: First strain (>= the first row).
        stop: Last strain (None: the last row).
    """
    s, y = np.asarray(strain, dtype=float), np.asarray(values, dtype=float)
    b = s[-1] if stop is None else min(stop, s[-1])
    a = max(start, s[0])
    if not b > a:
        raise ValueError(f"from strain {start:g}: no rows after it (the run ends at "
                         f"strain {s[-1]:g})")
    area, lo, hi = _integral(s, y, a, b)
    mean = area / (b - a)
    var, _, _ = _integral(s, (y - mean) ** 2, a, b)
    return {"mean": mean, "std": math.sqrt(max(var / (b - a), 0.0)), "min": lo, "max": hi,
            "from": a, "to": b}


def find_period(strain, values, start: float = 0.0, threshold: float = 0.1,
                longest: float | None = None) -> float:
    """Estimate the period of a series after a strain from the series alone.

    The YIN estimate (de Cheveigne & Kawahara 2002): the mean squared difference
    d(tau) = <(y(s + tau) - y(s))^2> on the rows, normalised by its running mean, has its
    first dip below ``threshold`` at the period; the dip is refined by a parabola through its
    three rows. A linear drift is taken out first. Rows must be equally spaced.

    Args:
        strain: Equally spaced increasing strains.
        values: The series.
        start: Use the rows from this strain on.
        threshold: Dip level of the normalised difference.
        longest: Longest period looked for (default: half the rows after ``start``).

    Raises:
        ValueError: For uneven rows, too few of them, a constant series, or no dip.
    """
    s, y = np.asarray(strain, dtype=float), np.asarray(values, dtype=float)
    keep = s >= start
    s, y = s[keep], y[keep]
    if len(s) < 8:
        raise ValueError(f"from strain {start:g}: too few rows ({len(s)}) to find a period")
    ds = np.diff(s)
    h = float(ds.mean())
    if np.abs(ds - h).max() > 1e-6 * h:
        raise ValueError("strain: find_period needs equally spaced rows")
    y = y - np.polyval(np.polyfit(s - s[0], y, 1), s - s[0])    # without a linear drift
    if not np.any(np.abs(y) > 1e-14 * max(1.0, np.abs(values).max())):
        raise ValueError("the series is constant: it has no period")
    lags = len(y) // 2 if longest is None else min(int(round(longest / h)), len(y) - 2)
    d = np.array([np.mean((y[k:] - y[:-k]) ** 2) for k in range(1, lags + 1)])
    cum = np.cumsum(d) / np.arange(1, lags + 1)
    dn = d / np.where(cum > 0, cum, 1.0)
    below = np.flatnonzero(dn < threshold)
    if not below.size:
        raise ValueError(f"from strain {start:g}: no period found (the normalised difference "
                         f"stays above {threshold:g} up to a period of {lags * h:g}; is the "
                         "state periodic there?)")
    k = int(below[0])
    while k + 1 < lags and dn[k + 1] < dn[k]:           # down to the bottom of the dip
        k += 1
    lag = k + 1.0
    if 0 < k < lags - 1:
        a, b, c = dn[k - 1], dn[k], dn[k + 1]
        den = a - 2 * b + c
        if den > 0:
            lag += 0.5 * (a - c) / den
    return lag * h


# --- the command ---------------------------------------------------------------------------

def _known_period(folder: Path) -> float | None:
    """T = L / H for a run with at most one disk under steady shear (its parameters.json);
    none for other shapes (an ellipse turns with its own period)."""
    from fdsusp.parameters import Parameters

    try:
        P = Parameters.from_file(folder / "parameters.json")
    except ValueError:
        return None
    if P.shear.protocol == "steady" and len(P.particles.disks) <= 1 and not P.particles.bodies:
        return P.numerics.L / P.numerics.H
    return None


def summary(folder, start: float, period: float | str | None = None,
            columns: list[str] | None = None) -> dict:
    """The averages of a run's time series after a strain (what the command prints).

    Args:
        folder: Run folder (with timeseries.csv).
        start: Strain from which to average.
        period: Strain period: a number, "auto" (:func:`find_period` on eta_r), or None
            (L / H for a run with at most one disk under steady shear, else none).
        columns: Columns (default: those of eta_r, psi1_r, sigma12, N1 and every
            omega_i that the file has).

    Returns:
        {"window": {column: window stats}, "period": T or None, "periods": {column:
        {"start": [...], "mean": [...], "min": [...], "max": [...]}}, "change": {column:
        relative change of the last two period means}}.
    """
    from fdsusp.post.plots import read_series

    folder = Path(folder)
    s = read_series(folder)
    if not len(s["strain"]):
        raise ValueError(f"{folder / 'timeseries.csv'}: no rows yet (the run wrote its header "
                         "only)")
    if columns is None:                     # the defaults the file has
        columns = [c for c in ["eta_r", "psi1_r", "sigma12", "N1"] if c in s] + sorted(
            (c for c in s if c.startswith("omega_")), key=lambda c: int(c.split("_")[1]))
        if not columns:
            raise ValueError(f"{folder / 'timeseries.csv'} has none of the default columns "
                             f"eta_r, psi1_r, sigma12, N1, omega_i: name them with "
                             f"--columns (it has {', '.join(s)})")
    unknown = [c for c in columns if c not in s]
    if unknown:
        raise ValueError(f"--columns {' '.join(unknown)}: not in {folder / 'timeseries.csv'} "
                         f"(it has {', '.join(s)})")
    columns = [c for c in columns if not np.all(np.isnan(s[c]))]
    strain = s["strain"]
    out: dict = {"folder": str(folder), "from_strain": start, "rows": len(strain),
                 "window": {c: window(strain, s[c], start) for c in columns}}
    if period is None:
        period = _known_period(folder)
    elif period == "auto":
        period = find_period(strain, s["eta_r"], start)
    out["period"] = None if period is None else float(period)
    if period is not None and (strain[-1] - max(start, strain[0])) / float(period) > len(strain):
        raise ValueError(f"--period {float(period):g}: more periods than the {len(strain)} rows "
                         f"of {folder / 'timeseries.csv'} (strain {strain[0]:g} to "
                         f"{strain[-1]:g}); give a longer period")
    out["periods"], out["change"] = {}, {}
    if period is not None:
        for c in columns:
            p = period_means(strain, s[c], float(period), max(start, strain[0]))
            out["periods"][c] = {"start": p.start.tolist(), "mean": p.mean.tolist(),
                                 "min": p.min.tolist(), "max": p.max.tolist()}
            if len(p) >= 2:
                out["change"][c] = float(relative_changes(p.mean[-2:])[0])
    return out


def _print(res: dict) -> None:
    w = res["window"]
    print(f"{res['folder']}: {res['rows']} rows; from strain {res['from_strain']:g} to "
          f"{next(iter(w.values()))['to']:g}" if w else res["folder"])
    print(f"{'column':<10} {'mean':>13} {'std':>11} {'min':>13} {'max':>13}")
    for c, v in w.items():
        print(f"{c:<10} {v['mean']:13.7g} {v['std']:11.4g} {v['min']:13.7g} {v['max']:13.7g}")
    if res["period"] is None:
        return
    cols = list(res["periods"])
    n = len(res["periods"][cols[0]]["mean"]) if cols else 0
    print(f"\nwhole periods of strain {res['period']:.6g} from strain {res['from_strain']:g}: "
          f"{n}")
    if n == 0:
        return
    print(f"{'start':>8} " + " ".join(f"{c:>13}" for c in cols))
    for k in range(n):
        print(f"{res['periods'][cols[0]]['start'][k]:8.4g} "
              + " ".join(f"{res['periods'][c]['mean'][k]:13.7g}" for c in cols))
    if res["change"]:
        print("relative change of the last two period means: " + ", ".join(
            f"{c} {v:.2e}" for c, v in res["change"].items()))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fdsusp.post.average", description="Means of a "
                                 "run's time series after a strain, and over its whole periods "
                                 "(one disk under steady shear: the period L/H of the strain)")
    ap.add_argument("folder", help="run folder (with timeseries.csv)")
    ap.add_argument("--from-strain", type=float, default=0.0, dest="from_strain",
                    metavar="S", help="average from this strain on (default 0)")
    ap.add_argument("--period", help="strain period: a number, or 'auto' to estimate it from "
                    "eta_r (default: L/H for at most one disk under steady shear, else none)")
    ap.add_argument("--columns", nargs="+", help="time-series columns (default: eta_r, "
                    "psi1_r, sigma12, N1 and the disks' omega_i)")
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    a = ap.parse_args(argv)
    folder = Path(a.folder)
    if not (folder / "timeseries.csv").is_file():
        print(f"{ap.prog}: error: {folder}: no timeseries.csv there", file=sys.stderr)
        return EXIT["bad input"]
    if not (math.isfinite(a.from_strain) and a.from_strain >= 0):
        print(f"{ap.prog}: error: --from-strain {a.from_strain:g}: a finite strain >= 0",
              file=sys.stderr)
        return EXIT["bad input"]
    period: float | str | None = a.period
    if a.period not in (None, "auto"):
        try:
            period = float(a.period)
        except ValueError:
            period = math.nan
        if not (math.isfinite(period) and period > 0):
            print(f"{ap.prog}: error: --period {a.period}: a finite number > 0 or 'auto'",
                  file=sys.stderr)
            return EXIT["bad input"]
    try:
        res = summary(folder, a.from_strain, period, a.columns)
    except ValueError as err:
        print(f"{ap.prog}: error: {err}", file=sys.stderr)
        return EXIT["bad input"]
    if a.json:
        print(json.dumps(res, indent=1))
    else:
        _print(res)
    return EXIT["done"]


if __name__ == "__main__":
    sys.exit(main())
