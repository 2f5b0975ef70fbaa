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
import signal
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "demos" / "many_particles.py"

# Parameters: disks of radius 0.063 (about 3 cells at n = 50) everywhere; seeds 1-4 (more
# where Psi1r's interval needs them).
SEEDS = [1, 2, 3, 4]
#: Strain 30, the averages over 10-30: seed 1 of phi0.3_We1, run to 50, forecasts 95 %
#: half-widths across 4 seeds of 3.8 % (eta_r) and 4.7 % (Psi1r) over 10-30, from its batch
#: means (the seeds' scatter taken as that of one seed's window means); the issue asks for 5 %.
#: A case whose seeds scatter more is taken further by a larger --strain.
STRAIN, FROM_STRAIN = 30.0, 10.0
#: Options of every case: the fields written every strain 1 (not every 10 steps: 50 MB a
#: seed instead of 500; the series are written every step).
COMMON = ["--write-every", "100"]


def case(disks: int, phi: float, we: float | None = 1.0, n: int = 50, side: float = 1.0,
         dt: float | None = None, seeds: list[int] = SEEDS, law: str | None = None,
         law_params: str | None = None, formulation: str | None = None) -> dict:
    """A case of the study: ``we`` None for the Newtonian fluid, ``law`` and ``law_params``
    (``NAME=VALUE``) for another law than Oldroyd-B, ``dt`` and ``formulation`` None for the
    demo's defaults."""
    return {"disks": disks, "phi": phi, "we": we, "n": n, "side": side, "dt": dt,
            "seeds": seeds, "law": law or ("oldroyd_b" if we else "newtonian"),
            "law_params": law_params, "formulation": formulation}


#: The cases in the order they run (the issue's: the phi = 0.3 fluids, then the phi
#: dependence, then the checks).
CASES: dict[str, dict] = {
    # Psi1r within 5 %: 11 seeds at We 1 and 6 at We 0.5 from the scatter of the first 4
    # (docs/studies/many_disk_study.md, the length of the runs)
    "phi0.3_We1": case(24, 0.3, seeds=list(range(1, 12))),
    "phi0.3_newtonian": case(24, 0.3, None),
    "phi0.3_We0.5": case(24, 0.3, 0.5, seeds=list(range(1, 7))),
    "phi0.3_giesekus_We1": case(24, 0.3, law="giesekus", law_params="alpha=0.2",
                                seeds=list(range(1, 12))),
    # We 2 in the log-conformation formulation: in the conformation one (the default), seeds
    # 1 and 2 blew up at strain 13.0 and 15.1 (docs/studies/many_disk_study.md)
    # eta_r's half-width 7.2 % over 4 seeds: 6 for 5 % (4.8 %, as t_{S-1}/sqrt(S) falls)
    "phi0.3_We2_log": case(24, 0.3, 2.0, formulation="log", seeds=list(range(1, 7))),
    # We 1 in the log formulation too: We 2 against it is We's effect alone, and it against
    # phi0.3_We1 the formulation's
    # Psi1r's half-width 11.4 % over 4 seeds, as phi0.3_We1's was: 11 seeds as there
    "phi0.3_We1_log": case(24, 0.3, formulation="log", seeds=list(range(1, 12))),
    "phi0.2_We1": case(16, 0.2),
    "phi0.2_newtonian": case(16, 0.2, None),
    "phi0.1_We1": case(8, 0.1),
    "phi0.1_newtonian": case(8, 0.1, None),
    # finite size: twice the area at the same phi, radius and h (71 cells of 0.0199), the
    # step so that a body at a sliding side (|U| about 0.72) moves a quarter of a cell
    "phi0.3_We1_side1.41": case(48, 0.3, side=math.sqrt(2), n=71, dt=1 / 150),
    # mesh: seed 1 at n = 100 (the step halved with h: a body moves the same part of a cell)
    "phi0.3_We1_n100": case(24, 0.3, n=100, dt=0.005, seeds=[1]),
}


#: The differences the answers need: (case, the case it is set against); "CASE/seedS" is seed
#: S of CASE alone (the mesh check sets one seed at n = 100 against the same seed at n = 50).
PAIRS = [("phi0.3_We0.5", "phi0.3_newtonian"), ("phi0.3_We1", "phi0.3_newtonian"),
         ("phi0.3_We1", "phi0.3_We0.5"), ("phi0.3_We2_log", "phi0.3_We1_log"),
         ("phi0.3_We1_log", "phi0.3_We1"),
         ("phi0.3_giesekus_We1", "phi0.3_We1"), ("phi0.2_We1", "phi0.2_newtonian"),
         ("phi0.1_We1", "phi0.1_newtonian"), ("phi0.3_We1", "phi0.2_We1"),
         ("phi0.2_We1", "phi0.1_We1"), ("phi0.3_newtonian", "phi0.2_newtonian"),
         ("phi0.2_newtonian", "phi0.1_newtonian"), ("phi0.3_We1_side1.41", "phi0.3_We1"),
         ("phi0.3_We1_n100", "phi0.3_We1/seed1")]
#: The quantities compared.
COMPARED = ("eta_r", "psi1_r", "N1", "shift_factor", "chain_fraction", "flow_bonds",
            "compression_bonds", "eta_r_direct")
#: The six unequal disks of the paper's section 4.3 (phi 0.296), this code's runs in the
#: balanced frame: the means over strain 5-10 of one run each, by We (docs/studies/
#: many_disks.md, "The unequal disks in the balanced frame").
SIX_DISKS = {0.5: {"eta_r": 2.225, "psi1_r": 1.914}, 1.0: {"eta_r": 2.364, "psi1_r": 2.361}}
#: The Giesekus fluid (alpha 0.2, eta_p / eta0 = 0.5) alone at We 1: eta / eta0 and
#: Psi1 / Psi1,0 of its steady shear (Bird, Armstrong & Hassager 1987, section 4.5; the law
#: is tested against it in tests/test_laws.py).
GIESEKUS_ALONE = {"eta_r": 0.8696, "psi1_r": 0.6153}


def options(c: dict) -> list[str]:
    """The options of many_particles.py for a case (but the seeds and the output)."""
    out = ["--disks", str(c["disks"]), "--phi", f"{c['phi']:g}", "--n", str(c["n"])]
    out += ["--newtonian"] if c["we"] is None else ["--we", f"{c['we']:g}"]
    if c["law"] not in ("oldroyd_b", "newtonian"):
        out += ["--law", c["law"], "--law-param", c["law_params"]]
    if c["side"] != 1.0:
        out += ["--side", repr(c["side"])]
    if c["dt"] is not None:
        out += ["--dt", repr(c["dt"])]
    if c["formulation"] is not None:
        out += ["--formulation", c["formulation"]]
    return out + COMMON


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


def commit() -> str | None:
    """The git commit of this checkout (with ``+changes`` if its tracked files differ from
    it), None outside a git checkout."""
    def git(*args):
        return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True,
                              text=True)

    head = git("rev-parse", "HEAD")
    if head.returncode != 0:
        return None
    dirty = git("status", "--porcelain", "--untracked-files=no").stdout.strip()
    return head.stdout.strip() + ("+changes" if dirty else "")


def same_code(a) -> str | None:
    """Why the study in ``--root`` may not go on with this checkout (None: it may): a study
    runs on one commit of fdsusp from start to end (``--root``/commit.txt records it), so
    that no seed mixes two versions of the numerics; ``--any-commit`` overrides."""
    now, record = commit(), a.root / "commit.txt"
    if record.is_file():
        then = record.read_text().strip()
        if then != now and not a.any_commit:
            return (f"--root {a.root}: the study was run by fdsusp {then}, this is {now}: "
                    "run it from a checkout of that commit (git worktree add DIR "
                    f"{then.split('+')[0]}), or pass --any-commit to mix them")
    elif now is not None:
        a.root.mkdir(parents=True, exist_ok=True)
        record.write_text(now + "\n")
    return None


def _wait(p: subprocess.Popen) -> int:
    """p's exit code; a SIGTERM to this process meanwhile is passed on to p (which stops
    after its step under way, as at Ctrl-C, which the terminal sends to both)."""
    old = signal.signal(signal.SIGTERM, lambda signum, frame: p.send_signal(signum))
    try:
        return p.wait()
    finally:
        signal.signal(signal.SIGTERM, old)


def run(names: list[str], a) -> int:
    """Run the cases named, one after the other; the worst exit code (5, a case stopped by
    a signal, stops the study: SIGTERM or Ctrl-C stops it after the step under way)."""
    why = same_code(a)
    if why is not None:
        print(f"many_disk_study.py: error: {why}", file=sys.stderr)
        return 2
    worst = 0
    for name in names:
        seeds = CASES[name]["seeds"]
        out = a.root / name
        out.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, str(DEMO), *options(CASES[name]), "--seeds",
               *map(str, seeds), "--jobs", str(a.jobs), "--strain", f"{a.strain:g}",
               "--from-strain", f"{FROM_STRAIN:g}", "--no-progress", "--output", str(out)]
        print(f"{name}: {' '.join(cmd[1:])}", flush=True)
        with open(a.root / f"{name}.log", "a") as log:
            code = _wait(subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT))
        print(f"{name}: exit {code} (log {a.root / name}.log)", flush=True)
        if code == 5:                                  # stopped by a signal: stop the study
            return code
        worst = max(worst, code)
    return worst


def status(names: list[str], a) -> int:
    """Print how far each seed of each case is."""
    for name in names:
        out = a.root / name
        seeds = CASES[name]["seeds"]
        reached = [_last_strain(out / f"seed{s}") for s in seeds]
        ready = (out / "ensemble.csv").is_file() and min(reached) >= a.strain - 1e-9
        print(f"{name:<22} {'done' if ready else '    '}  " + "  ".join(
            f"seed{s} {x:5.1f}/{a.strain:g}" for s, x in zip(seeds, reached)))
    return 0


def _reported(name: str, a) -> list[int]:
    """The seeds a case is reported on: all, once every seed reached --strain and its
    ensemble.csv is written; else those at --strain if they are at least as many as
    :data:`SEEDS` (a case whose seeds were added to); else none."""
    out, seeds = a.root / name, CASES[name]["seeds"]
    done = [s for s in seeds if _last_strain(out / f"seed{s}") >= a.strain - 1e-9]
    if done == seeds and (out / "ensemble.csv").is_file():
        return seeds
    return done if len(done) >= min(len(SEEDS), len(seeds)) and done != seeds else []


def _ensemble_rows(name: str, seeds: list[int], a) -> list[dict]:
    """The demo's ensemble rows of a case's seeds: its ensemble.csv if they are all the
    case's seeds, else the demo's own measure and table of these seeds."""
    if seeds == CASES[name]["seeds"]:
        with open(a.root / name / "ensemble.csv") as f:
            return list(csv.DictReader(f))
    from fdsusp.parameters import Parameters

    demo = _demo()
    _, opts = demo.arguments(options(CASES[name]) + [
        "--seeds", *map(str, seeds), "--strain", f"{a.strain:g}",
        "--from-strain", f"{FROM_STRAIN:g}"])
    runs = {}
    for s in seeds:
        folder = a.root / name / f"seed{s}"
        P = Parameters.from_file(folder / "parameters.json").replace(strain=a.strain)
        runs[s] = demo.measure(folder, P, opts)
    return demo.table(runs, opts.batches)


def _demo():
    """demos/many_particles.py as a module."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("many_particles", DEMO)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _window(folder: Path, columns: list[str], to: float) -> dict:
    """The columns of a run's time series over the strain window [FROM_STRAIN, to] (a seed
    may have run further, before the study's strain was lowered)."""
    from fdsusp.post.plots import read_series

    s = read_series(folder)
    win = (s["strain"] >= FROM_STRAIN - 1e-9) & (s["strain"] <= to + 1e-9)
    return {c: s[c][win] for c in columns}


def direct_rows(name: str, folder: Path, batches: int, to: float,
                seeds: list[int] | None = None) -> list[dict]:
    """The repulsion's direct part of eta_r and Psi1r (sigma12_direct / (eta0 rate),
    N1_direct / (2 eta_p lam rate^2) at rate 1, eta0 = 1, eta_p = 0.5), as the demo's
    ensemble rows: the mean of the seeds' window means and the two 95 % half-widths."""
    from fdsusp.post.intervals import ensemble

    c, out = CASES[name], []
    seeds = seeds or c["seeds"]
    wins = [_window(folder / f"seed{s}", ["sigma11_direct", "sigma22_direct",
                                                 "sigma12_direct"], to) for s in seeds]
    series = {"eta_r_direct": [w["sigma12_direct"] for w in wins]}
    if c["we"] is not None:
        series["psi1_r_direct"] = [(w["sigma11_direct"] - w["sigma22_direct"]) / c["we"]
                                   for w in wins]
    for q, x in series.items():
        e = ensemble(x, batches)
        out.append({"quantity": q, "mean": e["mean"], "ci95": e["ci"] if len(x) > 1
                    else e["ci_batch"], "ci95_batch": e["ci_batch"], "batches": batches,
                    "seeds": " ".join(map(str, seeds))})
    return out


#: The bond angles counted (degrees from the flow direction, a bond and its reverse alike):
#: along the flow, and about the compressional axis (135 degrees); isotropic: 2/9 and 5/18.
BONDS = {"flow_bonds": ((0, 20), (160, 180)), "compression_bonds": ((110, 160),)}


def bond_rows(name: str, a, batches: int, seeds: list[int] | None = None) -> list[dict]:
    """The fractions of the nearest-neighbour bonds in the angle ranges of :data:`BONDS`, as
    the demo's ensemble rows: each seed's series of its configurations' fractions (every
    strain 0.5 of the window, one bond a disk), the mean across the seeds and the two 95 %
    half-widths (with as many batches as configurations, if fewer than ``batches``)."""
    import numpy as np

    from fdsusp.post.intervals import ensemble
    from fdsusp.post.microstructure import bond_angles

    seeds, series = seeds or CASES[name]["seeds"], {q: [] for q in BONDS}
    for seed in seeds:
        frames, shifts, L, _ = _configurations(name, a, [seed])
        theta = np.degrees([bond_angles(x, L, L, sh) for x, sh in zip(frames, shifts)])
        for q, ranges in BONDS.items():
            inside = sum((theta >= lo) & (theta < hi) for lo, hi in ranges)
            series[q].append(inside.mean(axis=1))
    b = min(batches, min(map(len, series["flow_bonds"])))   # a short window: fewer batches
    return [{"quantity": q, "mean": (e := ensemble(x, b))["mean"], "ci95": e["ci"],
             "ci95_batch": e["ci_batch"], "batches": b,
             "seeds": " ".join(map(str, seeds))} for q, x in series.items()]


def shift_rows(name: str, a, batches: int, seeds: list[int] | None = None) -> list[dict]:
    """The paper's shift factor Psi1r / eta_r^2 (its (48)) as an ensemble row: each seed's
    ratio of its window means, their mean and 95 % half-width across the seeds (none for
    the Newtonian fluid). A case of one seed (the mesh check): its ratio, and the half-width
    across the ratios of its ``batches`` batches (cut as the batch means are)."""
    from fdsusp.post.intervals import _batches, across

    c = CASES[name]
    if c["we"] is None:
        return []
    seeds = seeds or c["seeds"]
    wins = [_window(a.root / name / f"seed{s}", ["eta_r", "psi1_r"], a.strain) for s in seeds]
    ratios = [w["psi1_r"].mean() / w["eta_r"].mean()**2 for w in wins]
    if len(ratios) > 1:
        mean, ci = across(ratios)
        return [{"quantity": "shift_factor", "mean": mean, "ci95": ci, "ci95_batch": math.nan,
                 "batches": "", "seeds": " ".join(map(str, seeds))}]
    w = {q: _batches(x, batches, q) for q, x in wins[0].items()}
    ci = across(w["psi1_r"] / w["eta_r"]**2)[1]
    return [{"quantity": "shift_factor", "mean": ratios[0], "ci95": ci, "ci95_batch": ci,
             "batches": batches, "seeds": str(seeds[0])}]


def seed_rows(root: Path, name: str, seed: int, batches: int, to: float) -> dict:
    """{(CASE/seedS, quantity): (mean, 95 % half-width from its batch means)} of one seed's
    eta_r, Psi1r and N1 over the window (N1 / (eta0 rate) at rate 1, eta0 = 1)."""
    from fdsusp.post.intervals import ensemble

    c, out = CASES[name], {}
    columns = ["eta_r", "N1"] + (["psi1_r"] if c["we"] is not None else [])
    win = _window(root / name / f"seed{seed}", columns, to)
    for q in columns:
        e = ensemble([win[q]], batches)
        out[(f"{name}/seed{seed}", q)] = (e["mean"], e["ci_batch"])
    return out


def differences(got: dict, pairs: list[tuple[str, str]] = PAIRS) -> list[dict]:
    """Each pair's difference of the means of each quantity of :data:`COMPARED`, with its 95 %
    half-width (the two half-widths added in quadrature: independent runs) and whether it is
    significant at 95 % (the difference larger than its half-width). ``got`` maps (case,
    quantity) to (mean, half-width); pairs and quantities not both there (or not finite) are
    left out."""
    out = []
    for case, other in pairs:
        for q in COMPARED:
            if (case, q) not in got or (other, q) not in got:
                continue
            (m1, h1), (m2, h2) = got[(case, q)], got[(other, q)]
            if not all(map(math.isfinite, (m1, h1, m2, h2))):
                continue
            d, h = m1 - m2, math.hypot(h1, h2)
            out.append({"case": case, "against": other, "quantity": q, "difference": d,
                        "ci95": h, "significant": abs(d) > h})
    return out


def report(names: list[str], a) -> int:
    """The study's table (``--csv``) from the cases' seeds done (:func:`_reported`): each case's
    ensemble.csv rows (mean, 95 % half-widths across the seeds and from the batch means),
    the repulsion's direct part (:func:`direct_rows`), the bond fractions (:func:`bond_rows`)
    and the shift factor (:func:`shift_rows`), with the case's parameters and strain window;
    the differences of :data:`PAIRS` beside it (``*_differences.csv``, :func:`differences`);
    then the figures (:func:`figures`) into ``--figures``. With ``--keep``, a case not done in
    ``--root`` keeps its rows of the existing ``--csv`` (a study whose runs are spread over
    roots, or partly lost), and the figures, which read the runs, are left as they are."""
    rows, kept, from_csv = [], {}, []
    if a.keep and a.csv.is_file():
        with open(a.csv) as f:
            for r in csv.DictReader(f):
                kept.setdefault(r["case"], []).append(r)
    for name in names:
        seeds = _reported(name, a)
        if not seeds and name in kept:
            print(f"{name}: not done in {a.root}, its rows kept from {a.csv}")
            rows += kept[name]
            from_csv.append(name)
            continue
        if not seeds:
            print(f"{name}: not done, left out")
            continue
        if seeds != CASES[name]["seeds"]:
            print(f"{name}: on its seeds done, {' '.join(map(str, seeds))}")
        c = CASES[name]
        meta = {"case": name, "disks": c["disks"], "phi": c["phi"], "law": c["law"],
                "we": c["we"] if c["we"] is not None else math.nan, "n": c["n"],
                "side": c["side"], "from_strain": FROM_STRAIN, "to_strain": a.strain}
        table = _ensemble_rows(name, seeds, a)
        batches = int(next(r for r in table if r["quantity"] == "eta_r")["batches"])
        rows += [{**meta, **r} for r in table
                 + direct_rows(name, a.root / name, batches, a.strain, seeds)
                 + bond_rows(name, a, batches, seeds) + shift_rows(name, a, batches, seeds)]
    if not rows:
        print("no case done: no table written")
        return 1
    with open(a.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"{len(rows)} rows -> {a.csv}")
    got = {(r["case"], r["quantity"]): (float(r["mean"]), float(r["ci95"])) for r in rows}
    batches = {r["case"]: int(r["batches"]) for r in rows if r["quantity"] == "eta_r"}
    for name in {n for pair in PAIRS for n in pair if "/seed" in n}:   # a seed alone
        base, seed = name.split("/seed")
        if base in batches and base not in from_csv:
            got.update(seed_rows(a.root, base, int(seed), batches[base], a.strain))
    diff = differences(got)
    path = a.csv.with_name(a.csv.stem + "_differences.csv")
    if a.keep and path.is_file():          # a seed alone of a kept case: its rows kept too
        with open(path) as f:
            diff += [r for r in csv.DictReader(f) if "/seed" in r["against"]
                     and r["against"].split("/seed")[0] in from_csv]
        order = {pair: i for i, pair in enumerate(PAIRS)}
        diff.sort(key=lambda r: (order.get((r["case"], r["against"]), len(PAIRS)),
                                 COMPARED.index(r["quantity"])))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["case", "against", "quantity", "difference", "ci95",
                                          "significant"])
        w.writeheader()
        w.writerows(diff)
    print(f"{len(diff)} differences -> {path}")
    if a.figures is None:
        print("figures: not written (cases named: the study's figures show every case; "
              "--figures FOLDER draws them from these alone)")
    elif from_csv:
        print(f"figures: left as they are in {a.figures} (the runs of {', '.join(from_csv)} "
              f"are not in {a.root})")
    else:
        figures(rows, a)
    return 0


def figures(rows: list[dict], a) -> None:
    """study_rheology.png: eta_r and Psi1r with their 95 % intervals against We at phi 0.3
    and against phi at We 1, beside the one-disk regular array at the same phi (the steady
    sweep, docs/steady_n50.csv, interpolated linearly in phi) and the 2-D Einstein line
    1 + 2 phi, and the six disks of section 4.3 (:data:`SIX_DISKS`); study_shift_factor.png:
    Psi1r / eta_r^2 against 1 / (1 + 2 phi), each We (a little apart) beside the one disk
    and the paper's SOF limit;
    study_pair_distribution.png and study_bond_angles.png: g(r, theta) and the
    nearest-neighbour bond angles of each phi = 0.3 fluid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    a.figures.mkdir(parents=True, exist_ok=True)
    got = {(r["case"], r["quantity"]): (float(r["mean"]), float(r["ci95"])) for r in rows}
    cases = {r["case"] for r in rows}
    array = _regular_array()
    fig, ax = plt.subplots(2, 2, figsize=(9, 6.4), dpi=120)
    for j, (q, label) in enumerate([("eta_r", r"$\eta_r$"), ("psi1_r", r"$\Psi_{1r}$")]):
        # against We at phi = 0.3 (the Newtonian eta_r at We = 0)
        for form, fmt, lab in ((None, "o", "24 random disks"),
                               ("log", "v", "24 random disks, log formulation")):
            pts = [(CASES[c]["we"] or 0.0, *got[(c, q)]) for c in cases
                   if CASES[c]["phi"] == 0.3 and CASES[c]["disks"] == 24
                   and CASES[c]["n"] == 50 and CASES[c]["formulation"] == form
                   and CASES[c]["law"] in ("oldroyd_b", "newtonian") and (c, q) in got
                   and np.isfinite(got[(c, q)][0])]
            if pts:
                x, m, ci = np.array(sorted(pts)).T
                ax[j, 0].errorbar(x, m, ci, fmt=fmt, capsize=3, label=lab,
                                  color="C0" if form is None else "C4")
        for c in cases:
            if CASES[c]["law"] == "giesekus" and (c, q) in got:
                ax[j, 0].errorbar([CASES[c]["we"]], [got[(c, q)][0]], [got[(c, q)][1]],
                                  fmt="s", capsize=3, label="24 random disks, Giesekus 0.2")
                ax[j, 0].plot([CASES[c]["we"]], [GIESEKUS_ALONE[q]], "s", mfc="none",
                              color="C1", label="Giesekus 0.2 fluid alone")
        ax[j, 0].plot(list(SIX_DISKS), [v[q] for v in SIX_DISKS.values()], "D", mfc="none",
                      color="C2", label="six disks (4.3), one run each")
        we = sorted(w for w in array if w > 0)
        ax[j, 0].plot(we, [np.interp(0.3, *array[w][q]) for w in we], "k-", lw=0.8,
                      label="one disk, regular array")
        if q == "eta_r":
            ax[j, 0].plot([0], [np.interp(0.3, *array[0.0][q])], "k^", label="(Newtonian)")
        ax[j, 0].set_xlabel("We")
        # against phi at We = 1 (and the Newtonian eta_r)
        for we_, fmt, lab in ((1.0, "o", "random, We 1"), (None, "v", "random, Newtonian")):
            pts = [(CASES[c]["phi"], *got[(c, q)]) for c in cases if CASES[c]["we"] == we_
                   and CASES[c]["law"] != "giesekus" and CASES[c]["n"] == 50
                   and CASES[c]["formulation"] is None
                   and CASES[c]["side"] == 1.0 and (c, q) in got
                   and np.isfinite(got[(c, q)][0])]
            if pts:
                x, m, ci = np.array(sorted(pts)).T
                ax[j, 1].errorbar(x, m, ci, fmt=fmt, capsize=3, label=lab)
        for w, ls, lab in ((1.0, "-", "one disk, We 1"), (0.0, "--", "one disk, Newtonian")):
            if q == "eta_r" or w > 0:
                ax[j, 1].plot(*array[w][q], "k" + ls, lw=0.8, label=lab)
        if q == "eta_r":
            phi = np.linspace(0, 0.35, 8)
            ax[j, 1].plot(phi, 1 + 2 * phi, ":", color="gray", label="1 + 2 phi (Einstein)")
        ax[j, 1].set_xlabel(r"$\phi$")
        ax[j, 1].set_xlim(0, 0.4)
        for k in (0, 1):
            ax[j, k].set_ylabel(label)
            ax[j, k].grid(alpha=0.3)
            ax[j, k].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.figures / "study_rheology.png")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5, 3.6), dpi=120)
    wes = sorted({CASES[c]["we"] for c in cases if CASES[c]["law"] == "oldroyd_b"})
    for c in sorted(cases):
        if CASES[c]["law"] == "oldroyd_b" and CASES[c]["side"] == 1.0 and CASES[c]["n"] == 50:
            y, dy = got[(c, "shift_factor")]
            k = wes.index(CASES[c]["we"])
            log = CASES[c]["formulation"] == "log"
            ax.errorbar([1 / (1 + 2 * CASES[c]["phi"]) + 0.006 * (k - 1) + 0.003 * log], [y],
                        [dy], fmt="v" if log else "o", capsize=3, color=f"C{k}")
    for k, we in enumerate(wes):
        ax.plot([], [], "o", color=f"C{k}", label=f"random disks, We {we:g}")
    ax.plot([], [], "v", color="gray", label="(log formulation)")
    phi, e = array[1.0]["eta_r"]
    ax.plot(1 / (1 + 2 * phi), array[1.0]["psi1_r"][1] / e**2, "k-", lw=0.8,
            label="one disk, regular array, We 1")
    x = np.array([1 / (1 + 2 * 0.4), 1.0])
    ax.plot(x, x, ":", color="gray", label=r"$1/(1 + 2\phi)$ (the paper's SOF limit)")
    ax.set_xlabel(r"$1/(1 + 2\phi)$")
    ax.set_ylabel(r"$\Psi_{1r} / \eta_r^2$")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.figures / "study_shift_factor.png")
    plt.close(fig)
    seeds = {r["case"]: [int(x) for x in r["seeds"].split()] for r in rows}
    _pair_panel(sorted((c for c in cases if CASES[c]["phi"] == 0.3 and CASES[c]["disks"] == 24
                        and CASES[c]["n"] == 50),
                       key=lambda c: (CASES[c]["law"] == "giesekus", CASES[c]["we"] or 0.0)),
                a, plt, seeds)


def _regular_array() -> dict[float, dict[str, tuple]]:
    """The one-disk regular array of the steady sweep at n = 50 (docs/steady_n50.csv):
    {We (0: Newtonian): {quantity: (phi, values)}}, in increasing phi."""
    import numpy as np

    with open(ROOT / "docs" / "steady_n50.csv") as f:
        rows = list(csv.DictReader(f))
    points: dict[float, dict[str, list]] = {}
    for r in rows:
        we = 0.0 if r["law"] == "newtonian" else float(r["We"])
        d = points.setdefault(we, {"eta_r": [], "psi1_r": []})
        for q in d:
            d[q].append((float(r["phi"]), float(r[f"{q}_mean"])))
    return {we: {q: tuple(np.array(sorted(v)).T) for q, v in d.items()}
            for we, d in points.items()}


def _configurations(name: str, a, seeds: list[int] | None = None
                    ) -> tuple[list, list, float, float]:
    """(frames, shifts, L, mean radius) of a case's seeds (default all): the centres every
    strain 0.5 of the window."""
    import numpy as np

    from fdsusp.parameters import Parameters
    from fdsusp.post.plots import read_series

    frames, shifts = [], []
    for seed in seeds or CASES[name]["seeds"]:
        folder = a.root / name / f"seed{seed}"
        P = Parameters.from_file(folder / "parameters.json")
        s = read_series(folder)
        at = np.arange(FROM_STRAIN, min(s["strain"][-1], a.strain) + 1e-9, 0.5)
        rows = np.unique(np.searchsorted(s["strain"], at - 1e-9))
        rows = rows[rows < len(s["strain"])]
        n = len(P.particles.disks)
        frames += [np.c_[[s[f"x_{i}"][j] for i in range(n)],
                         [s[f"y_{i}"][j] for i in range(n)]] for j in rows]
        shifts += list(s["shift"][rows])
    radius = float(np.mean([d[2] for d in P.particles.disks]))
    return frames, shifts, P.numerics.L, radius


def _pair_panel(names: list[str], a, plt, seeds: dict[str, list[int]]) -> None:
    """study_pair_distribution.png: g(r, theta) in the sheared frame of each case's seeds,
    from their configurations every strain 0.5 of the window, out to 4 radii a;
    study_bond_angles.png: the distributions of their nearest-neighbour bond angles."""
    import numpy as np

    from fdsusp.post.microstructure import bond_angles, pair_distribution

    if not names:
        return
    fig = plt.figure(figsize=(2.6 * len(names) + 1.0, 3.2), dpi=120)
    angles = {}
    for k, name in enumerate(names):
        frames, shifts, L, radius = _configurations(name, a, seeds[name])
        angles[name] = np.concatenate([bond_angles(c, L, L, sh)
                                       for c, sh in zip(frames, shifts)])
        # out to 4 radii (the contact at 2 and the next shell), in the sheared frame
        reach = min(L / 2, 4 * radius)
        r_edges, t_edges = np.linspace(0, reach, 21), np.linspace(0, 2 * np.pi, 37)
        g = pair_distribution(frames, L, L, shifts, r_edges, t_edges)
        ax = fig.add_subplot(1, len(names), k + 1, projection="polar")
        ax.grid(False)
        mesh = ax.pcolormesh(t_edges, r_edges / radius, g, cmap="viridis", shading="flat",
                             vmin=0, vmax=6)
        ax.set_title(name.replace("phi0.3_", "").replace("_", " "), fontsize=9, pad=12)
        ax.set_thetagrids([0, 90, 180, 270], fontsize=7)
        ax.set_rgrids([2, 4], labels=["2a", "4a"], fontsize=6, color="white", angle=60)
    fig.subplots_adjust(left=0.03, right=0.9, wspace=0.35)
    fig.colorbar(mesh, ax=fig.axes, label=r"$g(r, \theta)$", shrink=0.8, fraction=0.02,
                 pad=0.04)
    fig.savefig(a.figures / "study_pair_distribution.png")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5.5, 3.6), dpi=120)
    for name, x in angles.items():
        ax.hist(np.degrees(x), bins=18, range=(0, 180), density=True, histtype="step",
                lw=1.2, label=name.replace("phi0.3_", "").replace("_", " "))
    ax.axhline(1 / 180, color="k", ls="--", lw=0.8, label="isotropic")
    ax.set_xlabel("nearest-neighbour bond angle (degrees from the flow direction)")
    ax.set_ylabel("density")
    ax.set_xlim(0, 180)
    ax.legend(fontsize=7, loc="upper center")
    fig.tight_layout()
    fig.savefig(a.figures / "study_bond_angles.png")
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["run", "status", "report"])
    ap.add_argument("cases", nargs="*", metavar="CASE",
                    help=f"cases (default all, in this order): {', '.join(CASES)}")
    ap.add_argument("--root", type=Path, default=Path("results/study"),
                    help="folder of the cases (default results/study)")
    ap.add_argument("--jobs", type=int, default=1, help="seeds of a case at once (default 1)")
    ap.add_argument("--any-commit", action="store_true", help="run: go on with a study made "
                    "by another commit of fdsusp (refused otherwise: its seeds would mix two "
                    "versions of the numerics)")
    ap.add_argument("--strain", type=float, default=STRAIN,
                    help=f"final strain of every seed, > {FROM_STRAIN:g} (default {STRAIN:g})")
    ap.add_argument("--csv", type=Path, default=ROOT / "docs" / "many_disk_study.csv",
                    help="report: the table written (default docs/many_disk_study.csv)")
    ap.add_argument("--figures", type=Path, default=None,
                    help="report: the figures' folder (default docs/figures, when no CASE is "
                    "named: the study's figures show every case)")
    ap.add_argument("--keep", action="store_true", help="report: a case not done in --root "
                    "keeps its rows of the existing --csv (the figures are then not written)")
    a = ap.parse_args(argv)
    unknown = [c for c in a.cases if c not in CASES]
    if unknown:
        ap.error(f"argument CASE: unknown {', '.join(unknown)} (choose from "
                 f"{', '.join(CASES)})")
    if a.jobs < 1:
        ap.error(f"argument --jobs: must be >= 1, not {a.jobs}")
    if not (math.isfinite(a.strain) and a.strain > FROM_STRAIN):
        ap.error(f"argument --strain: must be a number > {FROM_STRAIN:g}, not {a.strain:g}")
    if a.what != "run" and not a.root.is_dir():
        ap.error(f"argument --root: no such folder: {a.root} (run the study first)")
    names = a.cases or list(CASES)
    if a.figures is None and not a.cases:
        a.figures = ROOT / "docs" / "figures"
    return {"run": run, "status": status, "report": report}[a.what](names, a)


if __name__ == "__main__":
    sys.exit(main())
