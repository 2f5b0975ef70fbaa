"""The many-disk study (issue 35, docs/studies/many_disk_study.md): many disks of one radius
for long times, with error bars, run and reported by one command.

Every case is a ``demos/many_particles.py`` ensemble of seeds in its own folder under
``--root``; ``run`` runs the cases named (all by default) one after the other, each with
``--jobs`` seeds at once. A rerun skips the seeds that are done and resumes the others from
their checkpoints, so the study goes on across sessions by the same command; a larger
``--strain`` takes the finished seeds further. ``status`` shows how far each seed is,
``report`` writes the study's table (docs/many_disk_study.csv) from the finished cases.

    python docs/scripts/many_disk_study.py run [CASE ...] [--jobs 2] [--root results/study]
    python docs/scripts/many_disk_study.py status [--root results/study]
    python docs/scripts/many_disk_study.py report [--root results/study] [--csv FILE]
"""

from __future__ import annotations

import argparse
import csv
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "demos" / "many_particles.py"

# Parameters: disks of radius 0.063 (about 3 cells at n = 50) everywhere; seeds 1-4.
SEEDS = [1, 2, 3, 4]
STRAIN, FROM_STRAIN = 50.0, 10.0
OLDROYD = ["--we", "1"]
#: The cases in the order they run (the issue's: the phi = 0.3 fluids, then the phi
#: dependence, then the checks): name -> (options of many_particles.py, seeds).
CASES: dict[str, tuple[list[str], list[int]]] = {
    "phi0.3_We1": (["--disks", "24", "--phi", "0.3", *OLDROYD], SEEDS),
    "phi0.3_newtonian": (["--disks", "24", "--phi", "0.3", "--newtonian"], SEEDS),
    "phi0.3_We0.5": (["--disks", "24", "--phi", "0.3", "--we", "0.5"], SEEDS),
    "phi0.3_giesekus_We1": (["--disks", "24", "--phi", "0.3", *OLDROYD, "--law", "giesekus",
                             "--law-param", "alpha=0.2"], SEEDS),
    "phi0.3_We2": (["--disks", "24", "--phi", "0.3", "--we", "2"], SEEDS),
    "phi0.2_We1": (["--disks", "16", "--phi", "0.2", *OLDROYD], SEEDS),
    "phi0.2_newtonian": (["--disks", "16", "--phi", "0.2", "--newtonian"], SEEDS),
    "phi0.1_We1": (["--disks", "8", "--phi", "0.1", *OLDROYD], SEEDS),
    "phi0.1_newtonian": (["--disks", "8", "--phi", "0.1", "--newtonian"], SEEDS),
    # finite size: twice the area at the same phi, radius and h (71 cells of 0.0199)
    "phi0.3_We1_side1.41": (["--disks", "48", "--phi", "0.3", *OLDROYD,
                             "--side", f"{math.sqrt(2):.12g}", "--n", "71", "--dt", "0.007"],
                            SEEDS),
    # mesh: seed 1 at n = 100 (the step halved with h: a body moves the same part of a cell)
    "phi0.3_We1_n100": (["--disks", "24", "--phi", "0.3", *OLDROYD, "--n", "100", "--dt",
                         "0.005"], [1]),
}


def _last_strain(folder: Path) -> float:
    """The strain of the last row of a run's timeseries.csv (0 if there is none)."""
    try:
        with open(folder / "timeseries.csv", "rb") as f:
            f.seek(0, 2)
            f.seek(max(0, f.tell() - 4096))
            last = f.read().decode().strip().splitlines()[-1]
        return float(last.split(",")[1])
    except (OSError, IndexError, ValueError):
        return 0.0


def run(names: list[str], a) -> int:
    """Run the cases named, one after the other; the worst exit code (5 stops at once)."""
    worst = 0
    for name in names:
        options, seeds = CASES[name]
        out = a.root / name
        out.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, str(DEMO), *options, "--seeds", *map(str, seeds), "--jobs",
               str(a.jobs), "--strain", f"{a.strain:g}", "--from-strain", f"{FROM_STRAIN:g}",
               "--no-progress", "--output", str(out)]
        print(f"{name}: {' '.join(cmd[1:])}", flush=True)
        with open(a.root / f"{name}.log", "a") as log:
            code = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT).returncode
        print(f"{name}: exit {code} (log {a.root / name}.log)", flush=True)
        if code == 5:                                  # stopped by a signal: stop the study
            return code
        worst = max(worst, code)
    return worst


def status(names: list[str], a) -> int:
    """Print how far each seed of each case is."""
    for name in names:
        out = a.root / name
        seeds = CASES[name][1]
        reached = [_last_strain(out / f"seed{s}") for s in seeds]
        ready = (out / "ensemble.csv").is_file() and min(reached) >= a.strain - 1e-9
        print(f"{name:<22} {'done' if ready else '    '}  " + "  ".join(
            f"seed{s} {x:5.1f}/{a.strain:g}" for s, x in zip(seeds, reached)))
    return 0


def report(names: list[str], a) -> int:
    """The study's table from the cases whose seeds are all done: each case's ensemble.csv
    rows (mean, 95 % half-widths across the seeds and from the batch means), with the case's
    strain window."""
    rows = []
    for name in names:
        table = a.root / name / "ensemble.csv"
        seeds = CASES[name][1]
        if not table.is_file() or min(_last_strain(a.root / name / f"seed{s}")
                                       for s in seeds) < a.strain - 1e-9:
            print(f"{name}: not done, left out")
            continue
        with open(table) as f:
            for r in csv.DictReader(f):
                rows.append({"case": name, "from_strain": FROM_STRAIN, "to_strain": a.strain,
                             **r})
    if not rows:
        print("no case done: no table written")
        return 1
    with open(a.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"{len(rows)} rows -> {a.csv}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["run", "status", "report"])
    ap.add_argument("cases", nargs="*", metavar="CASE",
                    help=f"cases (default all, in this order): {', '.join(CASES)}")
    ap.add_argument("--root", type=Path, default=Path("results/study"),
                    help="folder of the cases (default results/study)")
    ap.add_argument("--jobs", type=int, default=1, help="seeds of a case at once (default 1)")
    ap.add_argument("--strain", type=float, default=STRAIN,
                    help=f"final strain of every seed, > {FROM_STRAIN:g} (default {STRAIN:g})")
    ap.add_argument("--csv", type=Path, default=ROOT / "docs" / "many_disk_study.csv",
                    help="report: the table written (default docs/many_disk_study.csv)")
    a = ap.parse_args(argv)
    unknown = [c for c in a.cases if c not in CASES]
    if unknown:
        ap.error(f"argument CASE: unknown {', '.join(unknown)} (choose from "
                 f"{', '.join(CASES)})")
    if a.jobs < 1:
        ap.error(f"argument --jobs: must be >= 1, not {a.jobs}")
    if not (math.isfinite(a.strain) and a.strain > FROM_STRAIN):
        ap.error(f"argument --strain: must be a number > {FROM_STRAIN:g}, not {a.strain:g}")
    names = a.cases or list(CASES)
    return {"run": run, "status": status, "report": report}[a.what](names, a)


if __name__ == "__main__":
    sys.exit(main())
