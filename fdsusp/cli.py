"""The command line the demos share: options onto Parameters, and a run with clear exits.

Exit codes: 0 done (or stopped by Ctrl-C/SIGTERM, output valid), 2 bad input (nothing
written), 3 two disks came to overlap (output up to there valid).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

from fdsusp.flow import SOLVERS
from fdsusp.parameters import Parameters
from fdsusp.particles import OverlapError
from fdsusp.shear import PROTOCOLS
from fdsusp.simulation import Simulation

__all__ = ["mesh_study", "parser", "parameters", "run"]


def parser(doc: str, defaults: Parameters, fluid: bool = True) -> argparse.ArgumentParser:
    """An argument parser with the options every demo has (defaults shown from ``defaults``).

    Args:
        doc: The demo's docstring (its first line is the description).
        defaults: The demo's default parameters.
        fluid: Add ``--newtonian`` and ``--points`` (the particle demos).
    """
    D = defaults
    ap = argparse.ArgumentParser(description=doc.split("\n")[0])
    ap.add_argument("--config", help="repeat a run from its parameters.json (options given "
                    "override it)")
    ap.add_argument("--n", type=int, help=f"cells per side, >= 2 (default {D.n})")
    ap.add_argument("--we", type=float, help=f"Weissenberg number lam * shear rate, > 0 "
                    f"(default {D.we})")
    ap.add_argument("--dt", type=float, help=f"time step (default {D.dt})")
    ap.add_argument("--strain", type=float, help=f"final strain shear_rate * t "
                    f"(default {D.strain})")
    ap.add_argument("--shear", choices=PROTOCOLS, help="shear history: steady (start-up), "
                    f"reversal or oscillatory ({D.shear})")
    ap.add_argument("--reverse-at", type=float, dest="reverse_at", metavar="STRAIN",
                    help="strain shear_rate * t of the reversal (default: half of --strain)")
    ap.add_argument("--frequency", type=float, help="angular frequency omega of oscillatory "
                    f"shear shear_rate cos(omega t) ({D.frequency})")
    ap.add_argument("--eta-s", type=float, dest="eta_s", help=f"solvent viscosity ({D.eta_s})")
    ap.add_argument("--eta-p", type=float, dest="eta_p", help=f"polymer viscosity ({D.eta_p})")
    ap.add_argument("--law", help="constitutive form module: name in forms/ or path to a copy "
                    f"({D.law})")
    if fluid:
        ap.add_argument("--newtonian", action="store_true", default=None,
                        help="Newtonian fluid of viscosity eta_s + eta_p (no polymer stress)")
        ap.add_argument("--points", type=int, help="collocation points per disk, >= 8 "
                        "(default: about one per element along the ring)")
        ap.add_argument("--snapshots", type=float, nargs="+", metavar="STRAIN",
                        help="write PNG pictures of tr A with the disks at these strains")
        ap.add_argument("--repulsion", type=float, metavar="F0", help="strength of the "
                        "short-range repulsion between disks (default 0: off, as in the paper)")
        ap.add_argument("--repulsion-range", type=float, dest="repulsion_range",
                        help="gap below which the repulsion acts")
    ap.add_argument("--write-every", type=int, dest="write_every",
                    help=f"write fields every this many steps ({D.write_every})")
    ap.add_argument("--allow-large-dt", action="store_true", default=None,
                    dest="allow_large_dt", help="skip the explicit-stability checks on dt")
    ap.add_argument("--solver", choices=SOLVERS, help="saddle solver: schur (factor once, "
                    "fast) or direct (factor every step, the reference) "
                    f"(default {D.solver})")
    ap.add_argument("--output", help=f"output folder (default {D.output})")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap


def parameters(args: argparse.Namespace, defaults: Parameters, **extra) -> Parameters:
    """Parameters from parsed options: the record of ``--config`` or the defaults, overridden
    by the options given and by ``extra`` (demo-specific fields, None for not given)."""
    base = Parameters.from_file(args.config) if args.config else defaults
    skip = {"config", "no_progress"} | set(extra)
    given = {k: v for k, v in vars(args).items() if v is not None and k not in skip}
    given.update({k: v for k, v in extra.items() if v is not None})
    return replace(base, **given)


def run(name: str, P: Parameters, progress: bool, comm) -> tuple[int, dict | None]:
    """Check P, run it, and report refusals and overlaps on stderr.

    Returns:
        (exit code, last time-series row or None).
    """
    try:
        sim = Simulation(P, comm)
    except ValueError as err:
        if comm.rank == 0:
            print(f"{name}: error: {err}", file=sys.stderr)
        return 2, None
    if comm.rank == 0:
        fluid = "Newtonian" if P.newtonian else f"{P.law}, We = {P.we:g}"
        disks = f", {len(P.disks)} disks (phi = {sim.disks.area_fraction:.4g})" \
            if sim.disks is not None else ""
        print(f"{name}: n = {P.n}, dt = {P.dt:g}, strain {P.strain:g} ({P.steps} steps), "
              f"{P.shear} shear, {fluid}{disks}, {comm.size} rank(s) -> {P.output}", flush=True)
    t0 = time.perf_counter()
    try:
        row = sim.run(progress=progress)
    except OverlapError as err:
        if comm.rank == 0:
            print(f"{name}: stopped: {err}; the output in {P.output} is valid up to there",
                  file=sys.stderr)
        return 3, None
    if comm.rank == 0:
        wall = time.perf_counter() - t0
        print(f"{name}: {sim.step} steps in {wall:.1f} s ({wall / max(sim.step, 1):.3g} s per "
              f"step); at strain {row['strain']:.4g}: eta_r = {row['eta_r']:.6g}, "
              f"Psi1_r = {row['psi1_r']:.6g}", flush=True)
        st = getattr(sim.flow.solver, "stats", None)
        if st is not None:
            print(f"{name}: schur solver: {st['columns']} columns of K0^-1 in {st['refills']} "
                  f"blocks, {st['seconds']:.1f} s", flush=True)
    return 0, row


def mesh_study(name: str, study: list[Parameters], progress: bool,
               comm) -> tuple[int, dict[str, Path]]:
    """Run the parameters of a mesh study one after the other, all checked before the first
    writes anything; a run stopped by an overlap does not stop the others.

    Returns:
        (exit code, label "h = 1/n" -> run folder of the runs made).
    """
    try:
        for P in study:
            P.check()
    except ValueError as err:
        if comm.rank == 0:
            print(f"{name}: error: {err}", file=sys.stderr)
        return 2, {}
    runs, worst = {}, 0
    for P in study:
        if comm.rank == 0:
            print(f"h = 1/{P.n}, {P.points} points, dt = {P.dt}", flush=True)
        code, _ = run(name, P, progress, comm)
        worst = max(worst, code)
        runs[f"h = 1/{P.n}"] = Path(P.output)
    return worst, runs
