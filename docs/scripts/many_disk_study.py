"""The many-disk study (issue 35, docs/studies/many_disk_study.md): many disks of one radius
for long times, with error bars, run and reported by one command.

Every case is a ``demos/many_particles.py`` ensemble of seeds in its own folder under
``--root``; ``run`` runs the cases named (all by default) one after the other, each with
``--jobs`` seeds at once, and records each seed as it reaches ``--strain``: what the report
needs of it (its batch means and configurations) goes into the case's file in ``--records``
(docs/many_disk_study/CASE.json, kept in the repository). A rerun skips the seeds recorded
and resumes the others from their checkpoints, so the study goes on across sessions, and
machines, by the same command; a larger ``--strain`` takes the finished seeds further.
``status`` shows how far each seed is, ``record`` records the finished seeds of a root
again, ``report`` writes the study's table (docs/many_disk_study.csv) and figures from the
records alone.

    python docs/scripts/many_disk_study.py run [CASE ...] [--jobs 2] [--root results/study]
    python docs/scripts/many_disk_study.py status [--root results/study]
    python docs/scripts/many_disk_study.py record [CASE ...] [--root results/study]
    python docs/scripts/many_disk_study.py report [CASE ...] [--csv FILE]
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import signal
import subprocess
import sys
from pathlib import Path

from fdsusp.app.sweep import strain_now

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "demos" / "many_particles.py"
#: The seeds' records (:func:`record`), kept in the repository.
RECORDS = ROOT / "docs" / "many_disk_study"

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
    # step so that a body at a sliding side (|U| about 0.72) moves a quarter of a cell;
    # Psi1r's half-width 9.8 % over 4 seeds: 9 for 5 % (4.7 %, as t_{S-1}/sqrt(S) falls)
    "phi0.3_We1_side1.41": case(48, 0.3, side=math.sqrt(2), n=71, dt=1 / 150,
                                seeds=list(range(1, 10))),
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


#: Seconds between looks for the seeds finished while a case runs.
LOOK = 60.0


def _wait(p: subprocess.Popen, every=lambda: None) -> int:
    """p's exit code, calling ``every()`` each :data:`LOOK` seconds meanwhile; a SIGTERM to this
    process meanwhile is passed on to p (which stops after its step under way, as at Ctrl-C,
    which the terminal sends to both)."""
    old = signal.signal(signal.SIGTERM, lambda signum, frame: p.send_signal(signum))
    try:
        while True:
            try:
                return p.wait(timeout=LOOK)
            except subprocess.TimeoutExpired:
                every()
    finally:
        signal.signal(signal.SIGTERM, old)


def run(names: list[str], a) -> int:
    """Run the cases named, one after the other, and record each seed that reaches --strain
    (:func:`record`); the seeds recorded at --strain are not run again. The worst exit code
    (5, a case stopped by a signal, stops the study: SIGTERM or Ctrl-C stops it after the step
    under way)."""
    why = same_code(a)
    if why is not None:
        print(f"many_disk_study.py: error: {why}", file=sys.stderr)
        return 2
    worst = 0
    for name in names:
        kept = _records(name, a)
        seeds = [s for s in CASES[name]["seeds"] if s not in kept]
        if not seeds:
            print(f"{name}: its seeds are recorded in {_record_file(name, a)}", flush=True)
            continue
        out = a.root / name
        out.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, str(DEMO), *options(CASES[name]), "--seeds",
               *map(str, seeds), "--jobs", str(a.jobs), "--strain", f"{a.strain:g}",
               "--from-strain", f"{FROM_STRAIN:g}", "--no-progress", "--output", str(out)]
        print(f"{name}: {' '.join(cmd[1:])}", flush=True)
        seen: set[int] = set()

        def record_finished(name=name, seeds=seeds, seen=seen):
            """Record the seeds at --strain since the last look (their last row is whole),
            while the others run: a lost machine loses only the seeds under way."""
            done = {s for s in seeds if strain_now(a.root / name / f"seed{s}") >=
                    a.strain - 1e-9}
            if done & seen:
                record([name], a, sorted(done & seen))
            seeds[:] = [s for s in seeds if s not in done & seen]
            seen |= done

        with open(a.root / f"{name}.log", "a") as log:
            code = _wait(subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT),
                         record_finished)
        print(f"{name}: exit {code} (log {a.root / name}.log)", flush=True)
        if seeds:
            record([name], a, seeds)
        if code == 5:                                  # stopped by a signal: stop the study
            return code
        worst = max(worst, code)
    return worst


def status(names: list[str], a) -> int:
    """Print how far each seed of each case is: recorded, or its strain in --root."""
    for name in names:
        kept, seeds = _records(name, a), CASES[name]["seeds"]
        reached = {s: strain_now(a.root / name / f"seed{s}") for s in seeds}
        done = all(s in kept for s in seeds)
        print(f"{name:<22} {'done' if done else '    '}  " + "  ".join(
            f"seed{s} " + ("recorded" if s in kept else f"{reached[s]:5.1f}/{a.strain:g}")
            for s in seeds))
    return 0


# ## The records
#
# What the report needs of a finished seed is kept in the repository, one file a case
# (docs/many_disk_study/CASE.json), so that the study outlives the machine that ran it: the
# batch means of the window's series and the configurations every --sample of it. The
# report reads only these; the runs themselves (tens of MB a seed) stay in --root.

#: The series a record keeps by their batch means (the repulsion's direct part of eta_r and
#: Psi1r: sigma12_direct / (eta0 rate), N1_direct / (2 eta_p lam rate^2) at rate 1, eta0 = 1,
#: eta_p = 0.5).
SERIES = ("eta_r", "psi1_r", "N1", "eta_r_direct", "psi1_r_direct")


def _record_file(name: str, a) -> Path:
    return a.records / f"{name}.json"


def _records(name: str, a) -> dict[int, dict]:
    """{seed: record} of a case's seeds recorded over the window [FROM_STRAIN, --strain]."""
    path = _record_file(name, a)
    if not path.is_file():
        return {}
    seeds = json.loads(path.read_text())["seeds"]
    return {int(s): r for s, r in seeds.items()
            if (r["from_strain"], r["to_strain"]) == (FROM_STRAIN, a.strain)}


def seed_record(name: str, folder: Path, a) -> dict:
    """The record of one seed's run in ``folder`` over the window [FROM_STRAIN, --strain]:
    the batch means of :data:`SERIES` (None for a series that is not finite: Psi1r of the
    Newtonian fluid), and the demo's configurations every --sample of the window (centres,
    shifts, chain fractions), with the cell and the radii."""
    import numpy as np

    from fdsusp.parameters import Parameters
    from fdsusp.post.intervals import _batches
    from fdsusp.post.plots import read_series

    c, demo = CASES[name], _demo()
    _, opts = demo.arguments(options(c) + ["--strain", f"{a.strain:g}",
                                           "--from-strain", f"{FROM_STRAIN:g}"])
    P = Parameters.from_file(folder / "parameters.json").replace(strain=a.strain)
    m = demo.measure(folder, P, opts)
    s = read_series(folder)
    win = (s["strain"] >= FROM_STRAIN - 1e-9) & (s["strain"] <= a.strain + 1e-9)
    series = {q: m["window"][q] for q in SERIES[:3]}
    series["eta_r_direct"] = s["sigma12_direct"][win]
    if c["we"] is not None:
        series["psi1_r_direct"] = (s["sigma11_direct"][win] - s["sigma22_direct"][win]) / c["we"]
    record_ = (folder.parents[1] / "commit.txt")
    return {"commit": record_.read_text().strip() if record_.is_file() else None,
            "from_strain": FROM_STRAIN, "to_strain": a.strain, "batches": opts.batches,
            "batch_means": {q: _batches(x, opts.batches, q).tolist()
                            if np.isfinite(x).all() else None for q, x in series.items()},
            "L": P.numerics.L, "H": P.numerics.H,
            "radii": [d[2] for d in P.particles.disks],
            "sample_strains": m["series"]["chain_fraction"][0].tolist(),
            "shifts": np.asarray(m["shifts"]).tolist(),
            "frames": [np.asarray(f).tolist() for f in m["frames"]],
            "chain_fraction": m["window"]["chain_fraction"].tolist()}


def record(names: list[str], a, seeds: list[int] | None = None) -> int:
    """Record every seed in --root that reached --strain (:func:`seed_record`), or those of
    ``seeds`` that did, in its case's file of --records, beside the seeds recorded before (a
    seed recorded again replaces its record)."""
    for name in names:
        done = [s for s in (CASES[name]["seeds"] if seeds is None else seeds)
                if strain_now(a.root / name / f"seed{s}") >= a.strain - 1e-9]
        if not done:
            continue
        path = _record_file(name, a)
        kept = json.loads(path.read_text()) if path.is_file() else {"case": name, "seeds": {}}
        for s in done:
            kept["seeds"][str(s)] = seed_record(name, a.root / name / f"seed{s}", a)
        kept["seeds"] = dict(sorted(kept["seeds"].items(), key=lambda x: int(x[0])))
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(f'{{"case": {json.dumps(name)}, "seeds": {{\n' + ",\n".join(
            f"{json.dumps(k)}: {json.dumps(r, separators=(',', ':'))}"     # a line a seed
            for k, r in kept["seeds"].items()) + "\n}}\n")
        tmp.replace(path)                   # whole or not at all
        print(f"{name}: seeds {' '.join(map(str, done))} recorded in {path}", flush=True)
    return 0


def _reported(name: str, a) -> dict[int, dict]:
    """The records a case is reported on: all its seeds', once each is recorded; else those
    recorded if they are at least as many as :data:`SEEDS` (a case whose seeds were added
    to); else none."""
    kept, seeds = _records(name, a), CASES[name]["seeds"]
    done = {s: kept[s] for s in seeds if s in kept}
    return done if len(done) == len(seeds) or len(done) >= min(len(SEEDS), len(seeds)) else {}


def _demo():
    """demos/many_particles.py as a module."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("many_particles", DEMO)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _means(r: dict, q: str):
    """A record's batch means of q (nan where the series was not finite)."""
    import numpy as np

    x = r["batch_means"].get(q)
    return np.full(r["batches"], np.nan) if x is None else np.array(x)


def case_rows(recs: dict[int, dict]) -> list[dict]:
    """The demo's ensemble rows (its ensemble.csv) of the seeds recorded: eta_r, Psi1r, N1
    from their batch means, the chain fraction from its samples."""
    import numpy as np

    runs = {s: {"window": {**{q: _means(r, q) for q in SERIES[:3]},
                           "chain_fraction": np.array(r["chain_fraction"])}}
            for s, r in recs.items()}
    return _demo().table(runs, next(iter(recs.values()))["batches"])


def direct_rows(name: str, recs: dict[int, dict]) -> list[dict]:
    """The repulsion's direct part of eta_r and Psi1r (:data:`SERIES`), as the demo's
    ensemble rows: the mean of the seeds' window means and the two 95 % half-widths."""
    from fdsusp.post.intervals import ensemble

    out, batches = [], next(iter(recs.values()))["batches"]
    for q in SERIES[3:] if CASES[name]["we"] is not None else SERIES[3:4]:
        e = ensemble([_means(r, q) for r in recs.values()], batches)
        out.append({"quantity": q, "mean": e["mean"], "ci95": e["ci"] if len(recs) > 1
                    else e["ci_batch"], "ci95_batch": e["ci_batch"], "batches": batches,
                    "seeds": " ".join(map(str, recs))})
    return out


#: The bond angles counted (degrees from the flow direction, a bond and its reverse alike):
#: along the flow, and about the compressional axis (135 degrees); isotropic: 2/9 and 5/18.
BONDS = {"flow_bonds": ((0, 20), (160, 180)), "compression_bonds": ((110, 160),)}


def bond_rows(recs: dict[int, dict]) -> list[dict]:
    """The fractions of the nearest-neighbour bonds in the angle ranges of :data:`BONDS`, as
    the demo's ensemble rows: each seed's series of its configurations' fractions (every
    --sample of the window, one bond a disk), the mean across the seeds and the two 95 %
    half-widths (with as many batches as configurations, if fewer than the records')."""
    import numpy as np

    from fdsusp.post.intervals import ensemble
    from fdsusp.post.microstructure import bond_angles

    series = {q: [] for q in BONDS}
    for r in recs.values():
        theta = np.degrees([bond_angles(np.array(x), r["L"], r["H"], sh)
                            for x, sh in zip(r["frames"], r["shifts"])])
        for q, ranges in BONDS.items():
            inside = sum((theta >= lo) & (theta < hi) for lo, hi in ranges)
            series[q].append(inside.mean(axis=1))
    b = min(next(iter(recs.values()))["batches"], min(map(len, series["flow_bonds"])))
    return [{"quantity": q, "mean": (e := ensemble(x, b))["mean"], "ci95": e["ci"],
             "ci95_batch": e["ci_batch"], "batches": b,
             "seeds": " ".join(map(str, recs))} for q, x in series.items()]


def shift_rows(name: str, recs: dict[int, dict]) -> list[dict]:
    """The paper's shift factor Psi1r / eta_r^2 (its (48)) as an ensemble row: each seed's
    ratio of its window means, their mean and 95 % half-width across the seeds (none for
    the Newtonian fluid). A case of one seed (the mesh check): its ratio, and the half-width
    across the ratios of its batches' means."""
    from fdsusp.post.intervals import across

    if CASES[name]["we"] is None:
        return []
    ratios = [_means(r, "psi1_r").mean() / _means(r, "eta_r").mean()**2 for r in recs.values()]
    if len(ratios) > 1:
        mean, ci = across(ratios)
        return [{"quantity": "shift_factor", "mean": mean, "ci95": ci, "ci95_batch": math.nan,
                 "batches": "", "seeds": " ".join(map(str, recs))}]
    (seed, r), = recs.items()
    ci = across(_means(r, "psi1_r") / _means(r, "eta_r")**2)[1]
    return [{"quantity": "shift_factor", "mean": ratios[0], "ci95": ci, "ci95_batch": ci,
             "batches": r["batches"], "seeds": str(seed)}]


def seed_rows(name: str, seed: int, r: dict) -> dict:
    """{(CASE/seedS, quantity): (mean, 95 % half-width from its batch means)} of one seed's
    eta_r, Psi1r and N1 over the window (N1 / (eta0 rate) at rate 1, eta0 = 1)."""
    from fdsusp.post.intervals import ensemble

    columns = ["eta_r", "N1"] + (["psi1_r"] if CASES[name]["we"] is not None else [])
    return {(f"{name}/seed{seed}", q): ((e := ensemble([_means(r, q)], r["batches"]))["mean"],
                                        e["ci_batch"]) for q in columns}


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
    """The study's table (``--csv``) from the records of the cases' seeds (:func:`_reported`):
    each case's ensemble rows (mean, 95 % half-widths across the seeds and from the batch
    means, :func:`case_rows`), the repulsion's direct part (:func:`direct_rows`), the bond
    fractions (:func:`bond_rows`) and the shift factor (:func:`shift_rows`), with the case's
    parameters and strain window; the differences of :data:`PAIRS` beside it
    (``*_differences.csv``, :func:`differences`); then the figures (:func:`figures`) into
    ``--figures``. With ``--keep``, a case not recorded, or on fewer seeds than its rows of
    the existing ``--csv`` hold, keeps those rows (runs lost before they were recorded, and
    run again seed by seed), and the figures of the configurations
    are left as they are while a phi = 0.3 case has no records."""
    rows, kept, from_csv, recorded = [], {}, [], {}
    if a.keep and a.csv.is_file():
        with open(a.csv) as f:
            for r in csv.DictReader(f):
                kept.setdefault(r["case"], []).append(r)
    for name in names:
        recs = _reported(name, a)
        if recs and name in kept and len(recs) < len(kept[name][0]["seeds"].split()):
            print(f"{name}: {len(recs)} seeds recorded, fewer than the "
                  f"{len(kept[name][0]['seeds'].split())} of its rows in {a.csv}")
            recs = {}                                   # a case is not reported on less
        if not recs and name in kept:
            print(f"{name}: not recorded in {a.records}, its rows kept from {a.csv}")
            rows += kept[name]
            from_csv.append(name)
            continue
        if not recs:
            print(f"{name}: not done, left out")
            continue
        if list(recs) != CASES[name]["seeds"]:
            print(f"{name}: on its seeds done, {' '.join(map(str, recs))}")
        recorded[name] = recs
        c = CASES[name]
        meta = {"case": name, "disks": c["disks"], "phi": c["phi"], "law": c["law"],
                "we": c["we"] if c["we"] is not None else math.nan, "n": c["n"],
                "side": c["side"], "from_strain": FROM_STRAIN, "to_strain": a.strain}
        rows += [{**meta, **r} for r in case_rows(recs) + direct_rows(name, recs)
                 + bond_rows(recs) + shift_rows(name, recs)]
    if not rows:
        print("no case done: no table written")
        return 1
    with open(a.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"{len(rows)} rows -> {a.csv}")
    got = {(r["case"], r["quantity"]): (float(r["mean"]), float(r["ci95"])) for r in rows}
    for name in {n for pair in PAIRS for n in pair if "/seed" in n}:   # a seed alone
        base, seed = name.split("/seed")
        if int(seed) in recorded.get(base, {}):
            got.update(seed_rows(base, int(seed), recorded[base][int(seed)]))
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
    else:
        figures(rows, recorded, a)
    return 0


def figures(rows: list[dict], recorded: dict[str, dict[int, dict]], a) -> None:
    """study_rheology.png: eta_r and Psi1r with their 95 % intervals against We at phi 0.3
    and against phi at We 1, beside the one-disk regular array at the same phi (the steady
    sweep, docs/steady_n50.csv, interpolated linearly in phi) and the 2-D Einstein line
    1 + 2 phi, and the six disks of section 4.3 (:data:`SIX_DISKS`); study_shift_factor.png:
    Psi1r / eta_r^2 against 1 / (1 + 2 phi), each We (a little apart) beside the one disk
    and the paper's SOF limit;
    study_pair_distribution.png and study_bond_angles.png: g(r, theta) and the
    nearest-neighbour bond angles of each phi = 0.3 fluid, from its records (left as they
    are while one of them has none)."""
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
    names = sorted((c for c in cases if CASES[c]["phi"] == 0.3 and CASES[c]["disks"] == 24
                    and CASES[c]["n"] == 50),
                   key=lambda c: (CASES[c]["law"] == "giesekus", CASES[c]["we"] or 0.0))
    if all(c in recorded for c in names):
        _pair_panel(names, recorded, a, plt)
    else:
        print(f"figures: study_pair_distribution.png and study_bond_angles.png left as they are "
              f"in {a.figures} ({', '.join(c for c in names if c not in recorded)} not "
              "recorded)")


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


def _configurations(recs: dict[int, dict]) -> tuple[list, list, float, float, float]:
    """(frames, shifts, L, H, mean radius) of a case's records: the centres every --sample
    of the window."""
    import numpy as np

    frames = [np.array(x) for r in recs.values() for x in r["frames"]]
    shifts = [sh for r in recs.values() for sh in r["shifts"]]
    r = next(iter(recs.values()))
    return frames, shifts, r["L"], r["H"], float(np.mean(r["radii"]))


def _pair_panel(names: list[str], recorded: dict[str, dict[int, dict]], a, plt) -> None:
    """study_pair_distribution.png: g(r, theta) in the sheared frame of each case's seeds,
    from their configurations every --sample of the window, out to 4 radii a;
    study_bond_angles.png: the distributions of their nearest-neighbour bond angles."""
    import numpy as np

    from fdsusp.post.microstructure import bond_angles, pair_distribution

    if not names:
        return
    fig = plt.figure(figsize=(2.6 * len(names) + 1.0, 3.2), dpi=120)
    angles = {}
    for k, name in enumerate(names):
        frames, shifts, L, H, radius = _configurations(recorded[name])
        angles[name] = np.concatenate([bond_angles(c, L, H, sh)
                                       for c, sh in zip(frames, shifts)])
        # out to 4 radii (the contact at 2 and the next shell), in the sheared frame
        reach = min(L / 2, 4 * radius)
        r_edges, t_edges = np.linspace(0, reach, 21), np.linspace(0, 2 * np.pi, 37)
        g = pair_distribution(frames, L, H, shifts, r_edges, t_edges)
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
    ap.add_argument("what", choices=["run", "status", "record", "report"])
    ap.add_argument("cases", nargs="*", metavar="CASE",
                    help=f"cases (default all, in this order): {', '.join(CASES)}")
    ap.add_argument("--root", type=Path, default=None, help="run, status, record: folder of "
                    "the cases' runs (default results/study; report reads the records alone)")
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
    ap.add_argument("--records", type=Path, default=RECORDS, help="the seeds' records, a "
                    "file a case (default docs/many_disk_study)")
    ap.add_argument("--keep", action="store_true", help="report: a case not recorded keeps "
                    "its rows of the existing --csv")
    a = ap.parse_intermixed_args(argv)
    unknown = [c for c in a.cases if c not in CASES]
    if unknown:
        ap.error(f"argument CASE: unknown {', '.join(unknown)} (choose from "
                 f"{', '.join(CASES)})")
    if a.jobs < 1:
        ap.error(f"argument --jobs: must be >= 1, not {a.jobs}")
    if not (math.isfinite(a.strain) and a.strain > FROM_STRAIN):
        ap.error(f"argument --strain: must be a number > {FROM_STRAIN:g}, not {a.strain:g}")
    if a.what == "report" and a.root is not None:
        ap.error(f"argument --root: report reads the records alone (--records), not the runs "
                 f"in {a.root}; record a root's finished seeds by: record --root {a.root}")
    a.root = a.root or Path("results/study")
    if a.what in ("status", "record") and not a.root.is_dir():
        ap.error(f"argument --root: no such folder: {a.root} (run the study first)")
    names = a.cases or list(CASES)
    if a.figures is None and not a.cases:
        a.figures = ROOT / "docs" / "figures"
    return {"run": run, "status": status, "record": record, "report": report}[a.what](
        names, a)


if __name__ == "__main__":
    sys.exit(main())
