"""Do the demos' default runs (and a small steady sweep) give the same results as at another
commit?

Runs each demo with its defaults in this checkout and in a git worktree of ``--against``
(a commit), and prints the largest difference over the time-series columns both have (a
newer version may add columns), relative to the largest value (0 means bitwise equal). Used
to show that a refactor changes no result.

Run:  python3 benchmarks/same_results.py --against f979ff7 [--demos single_particle ...]
"""

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from options import ROOT, commit, worktree

DEMOS = ("startup_shear", "single_particle", "two_particles", "six_particles", "steady_rheology")
#: Options of a demo's run (the sweep: the small grid of tests/test_steady.py, whose table
#: steady.csv is compared too).
ARGS = {"steady_rheology": ["--n", "8", "--radii", "0.15", "0.25", "--we", "0.25",
                            "--newtonian", "--max-strain", "10"]}


def _columns(path: Path, prefix: str = "") -> dict[str, np.ndarray]:
    """A CSV table by column name."""
    t = np.genfromtxt(path, delimiter=",", names=True)
    return {prefix + c: np.atleast_1d(t[c]).astype(float) for c in t.dtype.names}


def series(checkout: Path, demo: str, out: Path) -> dict[str, np.ndarray]:
    """The time series of a demo's default run in a checkout (its fdsusp first on the path),
    by column; for the sweep, every case's and the numbers of steady.csv (not its seconds)."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    subprocess.run([sys.executable, str(checkout / "demos" / f"{demo}.py"), "--output",
                    str(out), "--no-progress", *ARGS.get(demo, [])], cwd=checkout, env=env,
                   check=True, stdout=subprocess.DEVNULL)
    if (out / "timeseries.csv").is_file():
        return _columns(out / "timeseries.csv")
    got = {}
    for f in sorted(out.glob("*/timeseries.csv")):
        got.update(_columns(f, f.parent.name + "/"))
    steady = _columns(out / "steady.csv", "steady/")
    got.update({k: v for k, v in steady.items() if k != "steady/seconds"})   # not wall times
    return got


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--against", required=True, help="the commit to compare with")
    ap.add_argument("--demos", nargs="+", default=DEMOS, choices=DEMOS)
    a = ap.parse_args()
    commit(ap, "--against", a.against)
    with tempfile.TemporaryDirectory() as tmp, worktree(a.against) as old:
        for demo in a.demos:
            x = series(old, demo, Path(tmp) / f"{demo}_old")
            y = series(ROOT, demo, Path(tmp) / f"{demo}_new")
            common = [c for c in x if c in y]          # a newer version may add columns
            same = all(x[c].shape == y[c].shape for c in common)
            X = np.concatenate([x[c] for c in common]) if same else np.full(1, np.nan)
            Y = np.concatenate([y[c] for c in common]) if same else np.full(1, np.nan)
            keep = np.isfinite(X) | np.isfinite(Y)
            diff = np.nanmax(np.abs(X[keep] - Y[keep])) / np.nanmax(np.abs(X[keep]))
            print(f"{demo:16s} {len(common)} columns in common of {len(x)} vs {len(y)}, "
                  f"{len(x[common[0]])} rows: max |difference| / max |value| = {diff:.3g}",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
