"""The command line the demos share: options onto Parameters, and a run with clear exits.

Exit codes: :data:`fdsusp.files.EXIT` (a run writes its first checkpoint at its first step).
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path

from fdsusp.app import console
from fdsusp.fem.solvers import AUTO, AUTO_RULE, SOLVERS
from fdsusp.files import EXIT
from fdsusp.laws import formfiles
from fdsusp.laws.interface import FORMULATIONS
from fdsusp.model.bodies import OverlapError
from fdsusp.model.shear import PROTOCOLS, read_table
from fdsusp.parameters import FRAMES, Parameters
from fdsusp.run import checkpoint
from fdsusp.run.preflight import check_environment, check_output, check_reach

__all__ = ["EXIT", "Stop", "guard", "mesh_study", "parser", "parameters", "run"]

#: Frames of ``--movie`` given without a strain between them: about this many over the run.
MOVIE_FRAMES = 100


class Parser(argparse.ArgumentParser):
    """argparse's parser that leaves each option's default on the parsed namespace
    (``_defaults``): ``--resume`` tells an option given from one left at its default."""

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[override]
        ns, rest = super().parse_known_args(args, namespace)
        ns._defaults = {}
        for a in self._actions:                     # the first of a dest sets its default
            ns._defaults.setdefault(a.dest, a.default)
        return ns, rest


def time_stepping(why: str) -> str:
    """The ``--help`` epilog of a demo: its default time stepping and ``why`` that step."""
    return ("Time stepping (docs/model.md): the flow is solved every macro step --dt; the "
            "stress is advanced in --substeps substeps of it (auto: the least count that "
            "keeps the measured Courant number of the substep within 0.125), with both-sides "
            "diffusion --eta-x (eta_s by default: it holds the coupling number "
            "dt |tau_p|max / eta_s of the macro step to 3 instead of 0.75). --substeps 1 "
            f"--eta-x 0 is the paper's scheme. {why}")


def parser(doc: str, defaults: Parameters, particles: bool = True,
           scheme: str | None = None) -> argparse.ArgumentParser:
    """An argument parser with the options every demo has (defaults shown from ``defaults``).

    Args:
        doc: The demo's docstring (its first line is the description).
        defaults: The demo's default parameters.
        particles: Add the options of the particle demos (``--newtonian``, ``--points``,
            ``--snapshots``, the repulsion).
        scheme: Why the demo's default time step is what it is (:func:`time_stepping`: the
            epilog of ``--help``).
    """
    D = defaults.flat()
    ap = Parser(description=doc.split("\n")[0],
                epilog=None if scheme is None else time_stepping(scheme))
    ap.add_argument("--config", help="repeat a run from its parameters.json (options given "
                    "override it)")
    ap.add_argument("--n", type=int, help=f"cells per side, >= 2 (default {D['n']})")
    ap.add_argument("--we", type=float, help=f"Weissenberg number lam * shear rate, > 0 "
                    f"(default {D['we']})")
    ap.add_argument("--dt", type=float, help="time step: the macro step of the flow solve, "
                    f"split into --substeps for the stress (default {D['dt']})")
    ap.add_argument("--strain", type=float, help=f"final strain shear_rate * t "
                    f"(default {D['strain']})")
    ap.add_argument("--shear", choices=list(PROTOCOLS), help="shear history: steady "
                    f"(start-up), reversal, oscillatory or table ({D['shear']})")
    for opt, (default, text) in SHEAR_FLAGS.items():
        ap.add_argument("--" + opt.replace("_", "-"), type=float, dest=opt,
                        help=text if default is None else f"{text} (default {default})")
    ap.add_argument("--table", metavar="FILE.csv", help="table shear: piecewise-constant "
                    "rates, a CSV with the header time,shear_rate (each rate from its time on)")
    ap.add_argument("--eta-s", type=float, dest="eta_s", help=f"solvent viscosity ({D['eta_s']})")
    ap.add_argument("--eta-p", type=float, dest="eta_p", help=f"polymer viscosity ({D['eta_p']})")
    ap.add_argument("--law", help="constitutive form module: name in forms/ or path to a copy "
                    f"({D['law']})")
    ap.add_argument("--law-param", action="append", dest="law_param", metavar="NAME=VALUE",
                    help="a parameter of the law (its PARAMETERS), e.g. alpha=0.1 for "
                    "giesekus; repeat for several")
    ap.add_argument("--formulation", choices=list(FORMULATIONS), help="what the polymer "
                    "update advances: stress (tau, the paper's) or log (Psi = log A of the "
                    f"conformation, A stays positive definite) (default {D['formulation']})")
    if particles:
        ap.add_argument("--newtonian", action="store_true", default=None,
                        help="Newtonian fluid of viscosity eta_s + eta_p (no polymer stress)")
        ap.add_argument("--points", type=int, help="collocation points per disk, >= 8 "
                        "(default " + ("about one per element along the ring)"
                                       if D["points"] is None else f"{D['points']})"))
        ap.add_argument("--snapshots", type=float, nargs="+", metavar="STRAIN",
                        help="write PNG pictures of tr A with the disks at these strains")
        ap.add_argument("--movie", type=_movie_strain, nargs="?", const="auto",
                        metavar="STRAIN",
                        help="write movie.mp4, an animation of tr A with the disks over the "
                        "run, a frame every STRAIN (if not given: about "
                        f"{MOVIE_FRAMES} frames)")
        off = D["repulsion"] == 0
        ap.add_argument("--repulsion", type=float, metavar="F0", help="strength of the "
                        "short-range repulsion between disks (default "
                        + ("0: off, as in the paper)" if off else f"{D['repulsion']:g})"))
        ap.add_argument("--repulsion-range", type=float, dest="repulsion_range",
                        help="gap below which the repulsion acts"
                        + ("" if off else f" (default {D['repulsion_range']:g})"))
    ap.add_argument("--write-every", type=int, dest="write_every",
                    help=f"write fields every this many steps (default {D['write_every']})")
    ap.add_argument("--allow-large-dt", action="store_true", default=None,
                    dest="allow_large_dt", help="skip the explicit-stability checks on dt")
    ap.add_argument("--frame", choices=list(FRAMES), help="velocity reference: point "
                    "(u(0, H/2) = 0, the paper's) or balanced (the sliding sides move at "
                    "+-shear_rate H/2 on average; keeps the explicit transport stable when a "
                    f"disk is near them) (default {D['frame']})")
    ap.add_argument("--substeps", type=substeps_type, metavar="M|auto", help="stress substeps "
                    "per flow solve: an integer >= 1 (1: the plain scheme) or auto (the least "
                    "that keeps the measured Courant number of the substep under its limit) "
                    f"(default {D['substeps']})")
    ap.add_argument("--eta-x", type=float, dest="eta_x", help="both-sides diffusion: an extra "
                    "viscosity on the implicit side of the flow solve balanced on the "
                    "extrapolated last velocity; stabilises the coupling of stress and flow "
                    "(0: none) (default " + (f"--eta-s, {D['eta_x']:g}" if D["eta_x"] ==
                                             D["eta_s"] > 0 else f"{D['eta_x']:g}") + ")")
    ap.add_argument("--solver", choices=[AUTO, *SOLVERS], help="saddle solver: schur (factor "
                    "once, fast), invariant (factor once, K0^-1 looked up: for many disks), "
                    "invariant-split (its dense work shared over the ranks: less memory a "
                    f"rank) or direct (factor every step, the reference); {AUTO_RULE} "
                    f"(default {D['solver']})")
    ap.add_argument("--petsc-option", action="append", dest="petsc_option",
                    metavar="KEY=VALUE", help="a PETSc option of the saddle solve, without "
                    "the leading '-' (prefix fdsusp_saddle_), e.g. mat_mumps_icntl_14=200; "
                    "repeat for several")
    ap.add_argument("--output", help=f"output folder (default {D['output']})")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--overwrite", action="store_true",
                    help="replace the run already in --output (refused otherwise)")
    ap.add_argument("--checkpoint-every", type=int, dest="checkpoint_every", metavar="STEPS",
                    help="write a checkpoint every this many steps, 0 for none (default: "
                    + ("at the first step, about every five minutes of work, and at the end)"
                       if D["checkpoint_every"] is None else
                       f"{D['checkpoint_every']}, and at the first step and the end)"))
    ap.add_argument("--resume", metavar="FOLDER", help="continue the run in FOLDER from its "
                    "last checkpoint (its parameters; --strain may extend it)")
    ap.add_argument("--allow-changed-forms", action="store_true", default=None,
                    dest="allow_changed_forms",
                    help="with --resume: continue although the law file or a form module of "
                    "forms/ changed since the run was made (refused otherwise; the change is "
                    "recorded in parameters.json)")
    return ap


def substeps_type(text: str) -> int | float | str:
    """The value of ``--substeps``: an integer, "auto", or what was given (a number that is
    not an integer, a word), for the check of the parameters to refuse by name."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _movie_strain(text: str) -> float | str:
    """The value of ``--movie``: a strain, or "auto" (the option alone: the argparse of
    Debian 12's Python 3.11 passes the const through the type too, that of Debian 13's
    Python does not)."""
    if text == "auto":
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid float value: {text!r}") from None
    if value == 0:              # the record's "no movie": on the command line, ask for none
        raise argparse.ArgumentTypeError(f"{text}: the strain between frames must be > 0 "
                                         "(leave --movie out for no movie)")
    return value


def eta_x_follows(given: dict, base: Parameters) -> dict:
    """``given`` with eta_x = the eta_s given when eta_x is not given and the base ties them
    (its eta_x equals its eta_s > 0, as every demo's default does): both-sides diffusion
    stays eta_x = eta_s, the value its limits were measured at, whatever --eta-s."""
    eta_s = given.get("eta_s")
    if (isinstance(eta_s, (int, float)) and math.isfinite(eta_s) and eta_s > 0
            and "eta_x" not in given and base.numerics.eta_x == base.fluid.eta_s > 0):
        return {**given, "eta_x": given["eta_s"]}
    return given


def parameters(args: argparse.Namespace, defaults: Parameters, demo: str | None = None,
               **extra) -> Parameters:
    """Parameters from parsed options: the record of ``--config`` or the defaults, overridden
    by the options given and by ``extra`` (demo-specific fields, None for not given).

    Args:
        args: The parsed options (:func:`parser`).
        defaults: The demo's default parameters.
        demo: The demo's file name ("single_particle.py"): recorded as ``Parameters.demo``
            (so in parameters.json), and a ``--config`` or ``--resume`` record of another demo
            is refused.
        **extra: Demo-specific fields (None: not given).

    A ``--config`` record is refused (exit 2, the file and key named) when it cannot be read,
    is no record of a run, has an unknown key or a value of the wrong type, comes from another
    demo, or names a law outside forms/ that ``--law`` does not replace: a record never makes
    fdsusp import a file that the command line does not name.

    Raises:
        SystemExit: Code 2 (as argparse for a bad option), after ``demo: error: ...`` on
            stderr on rank 0, for a refused ``--config`` or ``--resume``.
    """
    try:
        if getattr(args, "resume", None) is not None:
            P = _resumed(args, extra)
            if demo is not None and P.demo not in (None, demo):
                raise ValueError(f"--resume {args.resume}: a run of {P.demo}, not of {demo}; "
                                 f"continue it with demos/{P.demo}")
            return P
        base = defaults
        if getattr(args, "allow_changed_forms", None):
            raise ValueError("--allow-changed-forms goes with --resume (it lets a resumed run "
                             "go on with changed law or form files)")
        if args.config is not None:
            try:
                base = Parameters.from_file(args.config, demo=demo)
            except ValueError as err:
                raise ValueError(f"--config {err}") from None
            if args.law is None and not formfiles.is_shipped(base.fluid.law):
                raise ValueError(f"--config {args.config}: law = {base.fluid.law!r} is not a "
                                 "law of forms/; fdsusp imports a law file only when the "
                                 f"command line names it: add --law {base.fluid.law}")
        shear = getattr(args, "shear", None) or base.shear.protocol
        if getattr(args, "table", None) is not None and shear != "table":
            raise ValueError(f"--table goes with --shear table (the shear here is {shear})")
        law_params, options = law_params_given(args), _shear_options(args)
        petsc = petsc_options_given(args)
        newtonian = getattr(args, "newtonian", None)
        if newtonian or (newtonian is None and base.fluid.newtonian):
            polymer = [o for o, v in (("--law", args.law), ("--law-param", law_params),
                                      ("--formulation", args.formulation)) if v]
            if polymer:
                raise ValueError(f"{' and '.join(polymer)} with --newtonian: a Newtonian "
                                 "fluid has no polymer, so no law; drop "
                                 f"{'them' if len(polymer) > 1 else 'it'} or --newtonian")
    except ValueError as err:
        from mpi4py import MPI

        if MPI.COMM_WORLD.rank == 0:
            print(f"{demo or Path(sys.argv[0]).name}: error: {err}", file=sys.stderr)
        raise SystemExit(EXIT["bad input"]) from None
    skip = {"config", "no_progress", "overwrite", "resume", "table", "law_param",
            "petsc_option", "allow_changed_forms", *SHEAR_FLAGS} | set(extra)
    given = {k: v for k, v in vars(args).items()
             if v is not None and k not in skip and not k.startswith("_")}
    F, S = base.fluid, base.shear
    if law_params:
        same = given.get("law", F.law) == F.law
        given["law_params"] = {**(F.law_params if same else {}), **law_params}
    elif given.get("law", F.law) != F.law:
        given["law_params"] = {}
    if petsc:
        given["petsc_options"] = {**base.numerics.petsc_options, **petsc}
    given.update({k: v for k, v in extra.items() if v is not None})
    shear = given.get("shear", S.protocol)
    if options or shear != S.protocol:
        given["shear_options"] = {**(S.options if shear == S.protocol else {}), **options}
    if demo is not None:
        given["demo"] = demo
    given = eta_x_follows(given, base)
    movie_auto = given.get("movie") == "auto"
    if movie_auto:
        given.pop("movie")
    P = base.replace(**given)
    if movie_auto:                                     # --movie alone: about 100 frames
        step = P.step_strain
        P = P.replace(movie=max(1, round(P.shear.strain / step / MOVIE_FRAMES)) * step)
    return P


def law_params_given(args: argparse.Namespace) -> dict:
    """The --law-param NAME=VALUE options as {name: float}; the names and ranges are checked
    with the law (:func:`fdsusp.laws.interface.resolve`).

    Raises:
        ValueError: a malformed option, named.
    """
    out = {}
    for item in getattr(args, "law_param", None) or []:
        name, eq, value = item.partition("=")
        if not eq or not name.strip().isidentifier():
            raise ValueError(f"--law-param {item!r}: give NAME=VALUE, as alpha=0.1")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--law-param {item!r}: {value!r} is not a number") from None
    return out


def petsc_options_given(args: argparse.Namespace) -> dict:
    """The --petsc-option KEY=VALUE options as {key: value} (strings; PETSc parses them).

    Raises:
        ValueError: a malformed option, named.
    """
    out = {}
    for item in getattr(args, "petsc_option", None) or []:
        key, eq, value = item.partition("=")
        key = key.strip().lstrip("-")
        if not eq or not key or not value.strip():
            raise ValueError(f"--petsc-option {item!r}: give KEY=VALUE, as "
                             "mat_mumps_icntl_14=200")
        out[key] = value.strip()
    return out


#: The options of the shear protocols given as numbers (``--reverse-at``, ``--frequency``).
SHEAR_FLAGS = {k: v for cls in PROTOCOLS.values() for k, v in cls.OPTIONS.items()
               if not isinstance(v[0], list)}


def _shear_options(args: argparse.Namespace) -> dict:
    """The shear options given on the command line (``--table`` read; ValueError if it
    cannot be)."""
    opts = {k: getattr(args, k) for k in SHEAR_FLAGS if getattr(args, k, None) is not None}
    if getattr(args, "table", None) is not None:
        opts.update(read_table(args.table))
    return opts


#: What may change when a run is resumed.
RESUME_OPTIONS = ("strain", "checkpoint_every", "write_every")


def _resumed(args: argparse.Namespace, extra: dict) -> Parameters:
    """The recorded parameters of the run in ``--resume``, with the options that may change.

    The record is believed only as far as it agrees with what the folder holds: the
    checkpoint record with itself (:func:`fdsusp.run.checkpoint.record`), the law file and the
    form modules with their recorded hashes (unless ``--allow-changed-forms``), the
    checkpoint's time with its step.
    """
    folder = Path(args.resume)
    ck = checkpoint.record(folder)
    path = folder / "parameters.json"
    P = Parameters.from_file(path)
    checkpoint.check_parameters(ck["info"], P)      # field by field, before DOLFINx loads
    law = getattr(args, "law", None)
    recorded = P.fluid.law
    if not formfiles.is_shipped(recorded) and (law is None or not _same_file(law, recorded)):
        raise ValueError(f"--resume {folder}: law = {recorded!r} is not a law of forms/; "
                         "fdsusp imports a law file only when the command line names it: add "
                         f"--law {recorded}")
    skip = {"no_progress", "resume", "law", "allow_changed_forms", *RESUME_OPTIONS}
    defaults = getattr(args, "_defaults", {})
    given = sorted(k for k, v in [*vars(args).items(), *extra.items()]
                   if v not in (None, False) and k not in skip and not k.startswith("_")
                   and not (k in defaults and v == defaults[k]))
    if law is not None and not _same_file(law, recorded):
        given.append("law")
    if given:
        raise ValueError(f"--resume {folder} continues the recorded run; only "
                         f"{', '.join('--' + o.replace('_', '-') for o in RESUME_OPTIONS)} may "
                         f"change (given: {', '.join('--' + g.replace('_', '-') for g in given)})")
    changes = Parameters.code_changes(json.loads(path.read_text()), P.code())
    if changes and not getattr(args, "allow_changed_forms", False):
        raise ValueError(f"--resume {folder}: {'; '.join(changes)} since the run was made: "
                         "its first part ran other equations; start it again, or pass "
                         "--allow-changed-forms to continue with the files as they are now")
    new = {k: getattr(args, k) for k in RESUME_OPTIONS if getattr(args, k, None) is not None}
    if "strain" in new and not (math.isfinite(new["strain"]) and new["strain"] > 0):
        raise ValueError(f"--strain {new['strain']:g}: the final strain must be a finite "
                         "number > 0")
    # a reversal stays where it was, whatever --strain
    P = P.extended(new.pop("strain", P.shear.strain)).replace(output=str(folder), **new)
    step = ck["step"]
    checkpoint.check_time(ck["info"].get("time"), step, P.numerics.dt, folder)
    if P.steps < step:
        raise ValueError(f"--strain {P.shear.strain:g}: the checkpoint in {folder} is at strain "
                         f"{P.strain_of(step):.6g}; give a larger one")
    return P


def _same_file(a: str, b: str) -> bool:
    return Path(a).resolve() == Path(b).resolve() or a == b


class Stop(list):
    """SIGINT and SIGTERM handlers for the time of a run (a context manager): the first
    signal asks the run to stop after the step under way (it is appended here), a second
    SIGINT stops at once (KeyboardInterrupt)."""

    def __enter__(self):
        def handler(signum, frame):
            if signum == signal.SIGINT and self:
                raise KeyboardInterrupt
            self.append(signal.Signals(signum).name)

        self._old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)


def _say(comm, msg: str, err: bool = False) -> None:
    if comm.rank == 0:
        print(msg, file=sys.stderr if err else sys.stdout, flush=True)


def run(name: str, P: Parameters, args: argparse.Namespace, comm,
        plots: Callable[[Path], None] | None = None) -> tuple[int, dict | None]:
    """Check P, run it, and report refusals, stops and their causes (exit codes: module
    docstring).

    Args:
        name: The demo, for messages.
        P: The parameters.
        args: The demo's options (``no_progress``, ``resume``, ``overwrite``).
        comm: Communicator.
        plots: Draws the demo's plots into the run folder (called on rank 0 after a run
            that wrote a time series, the folder still locked: no other run can take it
            before the last file is written).

    Returns:
        (exit code, last time-series row, None if none was written).
    """
    from fdsusp.run.output import claim

    resume = getattr(args, "resume", None) is not None
    with Stop() as stop:
        try:
            P.check()
            check_environment()
            check_reach(P)
            check_output(P.output.folder)
            n = P.numerics.n
            if n**2 < comm.size:
                raise ValueError(f"n = {n} gives {n**2} cells for {comm.size} ranks: "
                                 f"every rank needs a cell, n >= {math.isqrt(comm.size - 1) + 1}")
            lock = claim(P.output.folder, comm, getattr(args, "overwrite", False), resume)
        except ValueError as err:
            _say(comm, f"{name}: error: {err}", err=True)
            return EXIT["bad input"], None
        try:
            code, row = _run(name, P, args, comm, resume, stop)
            if plots is not None and comm.rank == 0 and wrote(P) \
                    and code not in (EXIT["bad input"], EXIT["write failed"]):
                plots(Path(P.output.folder))
            return code, row
        finally:
            lock.release(tidy=True)


def _run(name, P, args, comm, resume, stop) -> tuple[int, dict | None]:
    from fdsusp.run.checks import BlowUpError
    from fdsusp.run.runner import Runner
    from fdsusp.run.simulation import Simulation

    F, N, S, out = P.fluid, P.numerics, P.shear, P.output.folder
    for warning in P.particles.warnings(N.L, N.H, N.n):
        _say(comm, f"{name}: warning: {warning}", err=True)
    fluid = "Newtonian" if F.newtonian else f"{F.law}, We = {F.we:g}"
    disks = f", {P.particles.count} bodies" if P.particles.count else ""
    _say(comm, f"{name}: n = {N.n}, dt = {N.dt:g}, strain {S.strain:g} ({P.steps} steps), "
         f"{S.protocol} shear, {fluid}{disks}, {comm.size} rank(s) -> {out}"
         + (" (resumed)" if resume else ""))
    t0 = time.perf_counter()
    try:
        sim = Simulation(P, comm)
    except ValueError as err:
        _say(comm, f"{name}: error: {err}", err=True)
        return EXIT["bad input"], None
    try:                                   # the solver's PETSc objects freed at the end
        if comm.allreduce(len(stop)):
            _say(comm, f"{name}: stopped by {stop[0] if stop else 'a signal'} during the set-up, "
                 f"before the first step; nothing written to {out}", err=True)
            return EXIT["stopped"], None
        row, code = None, EXIT["done"]
        try:
            row = Runner(sim).run(progress=not getattr(args, "no_progress", False),
                                  resume=resume, stop=stop)
        except ValueError as err:                           # a checkpoint that does not fit
            _say(comm, f"{name}: error: {err}", err=True)
            return EXIT["bad input"], None
        except (OverlapError, BlowUpError) as err:
            code = EXIT["overlap" if isinstance(err, OverlapError) else "blow-up"]
            _say(comm, f"{name}: stopped: {err}; the output in {out} is valid up to the "
                 "step before", err=True)
        except KeyboardInterrupt:
            code = EXIT["stopped"]
            stop.append("SIGINT")
        except OSError as err:                              # a full disk, a read-only folder
            from fdsusp.run.runner import written

            _say(comm, f"{name}: error: {written(err)}; {_last_checkpoint(out)}", err=True)
            return EXIT["write failed"], None
        if comm.allreduce(len(stop)) and code == EXIT["done"]:
            code = EXIT["stopped"]
        steps, wall = sim.step - sim.start, time.perf_counter() - t0
        if code == EXIT["stopped"]:
            _say(comm, f"{name}: stopped by {stop[0] if stop else 'a signal'} at strain "
                 f"{sim.strain:.4g} of {S.strain:g} (step {sim.step} of {P.steps}); "
                 f"the output in {out} is valid up to there; continue with --resume "
                 f"{out}", err=True)
        if code in (EXIT["overlap"], EXIT["blow-up"]) or row is None:
            return code, row
        _say(comm, f"{name}: {steps} steps in {wall:.1f} s ({wall / max(steps, 1):.3g} s per "
             f"step); at strain {row['strain']:.4g} of {S.strain:g}: eta_r = {row['eta_r']:.6g}, "
             f"Psi1_r = {row['psi1_r']:.6g}")
        report = sim.flow.solver.report()
        if report is not None:
            _say(comm, f"{name}: {report}")
        return code, row
    finally:
        sim.close()


def _last_checkpoint(folder) -> str:
    """What a run that could not write its folder leaves to resume, in words."""
    try:
        rec = checkpoint.record(folder)
    except ValueError:
        return f"no checkpoint was written: nothing to resume in {folder}"
    return (f"the last checkpoint (step {rec['step']}, strain {rec['info'].get('strain', 0):.4g})"
            f" is intact: make room (or make the folder writable) and continue with --resume "
            f"{folder}")


def mesh_study(name: str, study: list[Parameters], args: argparse.Namespace,
               comm) -> tuple[int, dict[str, Path]]:
    """Run the parameters of a mesh study one after the other, all checked before the first
    writes anything; a run stopped by an overlap or a blow-up does not stop the others, a
    signal does.

    Returns:
        (exit code, label "h = 1/n" -> run folder of the runs made).
    """
    try:
        if getattr(args, "resume", None) is not None:
            raise ValueError("--resume continues one run: give the folder of one of the "
                             "study's runs (without --paper)")
        for P in study:
            P.check()
    except ValueError as err:
        _say(comm, f"{name}: error: {err}", err=True)
        return EXIT["bad input"], {}
    runs: dict[str, Path] = {}
    worst = EXIT["done"]
    for P in study:
        _say(comm, f"h = 1/{P.numerics.n}, {P.particles.points} points, dt = {P.numerics.dt}")
        code, _ = run(name, P, args, comm)
        if code == EXIT["bad input"]:
            return code, runs
        worst = max(worst, code)
        if wrote(P):
            runs[f"h = 1/{P.numerics.n}"] = Path(P.output.folder)
        if code == EXIT["stopped"]:
            break
    return worst, runs


def wrote(P: Parameters) -> bool:
    """Whether the run of P wrote a time series (to plot)."""
    return (Path(P.output.folder) / "timeseries.csv").is_file()


def guard(main, argv=None) -> int:
    """main(argv) with fdsusp's console policy (:func:`fdsusp.app.console.install`), and
    under MPI an error on one rank ends all ranks (MPI_Abort) after printing it, instead of
    leaving the others waiting."""
    from mpi4py import MPI

    console.install()
    comm = MPI.COMM_WORLD
    try:
        return main(argv)
    except (SystemExit, KeyboardInterrupt):
        raise
    except BaseException:
        from fdsusp.run.runner import abort

        abort(comm)
        raise
