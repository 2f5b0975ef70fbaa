"""Do the four demos' default runs give the same time series as at another commit?

Runs each demo with its defaults in this checkout and in a git worktree of ``--against``
(a commit), and prints the largest difference of every time series relative to its largest
value (0 means bitwise equal). Used to show that a refactor changes no result.

Run:  python3 benchmarks/same_results.py --against f979ff7 [--demos single_particle ...]
"""

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DEMOS = ("startup_shear", "single_particle", "two_particles", "six_particles", "steady_rheology")
#: Options of a demo's run (the sweep: the small grid of tests/test_steady.py, whose table
#: steady.csv is compared too).
ARGS = {"steady_rheology": ["--n", "8", "--radii", "0.15", "0.25", "--we", "0.25",
                            "--newtonian", "--max-strain", "10"]}


def series(checkout: Path, demo: str, out: Path) -> np.ndarray:
    """The time series of a demo's default run in a checkout (its fdsusp first on the path);
    for the sweep, every case's time series and the numbers of steady.csv, one after the
    other."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    subprocess.run([sys.executable, str(checkout / "demos" / f"{demo}.py"), "--output",
                    str(out), "--no-progress", *ARGS.get(demo, [])], cwd=checkout, env=env,
                   check=True, stdout=subprocess.DEVNULL)
    if (out / "timeseries.csv").is_file():
        return np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    parts = [np.loadtxt(f, delimiter=",", skiprows=1).ravel()
             for f in sorted(out.glob("*/timeseries.csv"))]
    table = np.genfromtxt(out / "steady.csv", delimiter=",", names=True)
    numbers = [table[c] for c in table.dtype.names if c != "seconds"]   # not the wall time
    values = np.concatenate([np.atleast_1d(v).astype(float) for v in numbers])
    return np.concatenate(parts + [values[np.isfinite(values)]])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--against", required=True, help="the commit to compare with")
    ap.add_argument("--demos", nargs="+", default=DEMOS, choices=DEMOS)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach", str(old),
                        a.against], check=True)
        try:
            for demo in a.demos:
                x = series(old, demo, Path(tmp) / f"{demo}_old")
                y = series(ROOT, demo, Path(tmp) / f"{demo}_new")
                diff = (np.nanmax(np.abs(x - y)) / np.nanmax(np.abs(x))
                        if x.shape == y.shape else float("nan"))
                shape = " x ".join(map(str, x.shape)) + " vs " + " x ".join(map(str, y.shape))
                print(f"{demo:16s} {shape}: "
                      f"max |difference| / max |value| = {diff:.3g}", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)],
                           check=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
