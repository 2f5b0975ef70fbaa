"""A sweep of independent cases, each run until its periodic state is steady, spread over
processes on one machine (``jobs``) or over groups of MPI ranks, and resumable.

A case is a run (:class:`fdsusp.parameters.Parameters`, its own folder) whose response has a
known period in the strain (one disk in the cell: T = L/H). It runs whole periods at a time,
one simulation continued stretch by stretch (:meth:`fdsusp.run.runner.Runner.run` with
``until``; after a stop, from its checkpoint with ``resume``), until the means of its last
two periods agree to ``tol`` relative in every converged column, or until ``max_strain``; its
results, the statistics of the last period, are then written to ``steady.json`` in its folder
(atomically), which is what marks it done.

The queue has no master: every worker (a process of ``jobs``, or the lead rank of an MPI group
of ``ranks_per_case`` ranks under mpirun) walks the cases in order and takes the first one it
can lock (``.sweep.lock`` in the case folder, flock) that is not done. Rerunning the same
sweep skips the cases that are done, resumes a stopped one from its checkpoint, and restarts
one that has no checkpoint. A case that ends in a blow-up (or an overlap) is done too, with
that status.

How many periods a stretch runs is decided at whole periods only, from the period means up
to there (:func:`fdsusp.app.cases.plan`), so a case stopped and resumed anywhere runs the
same stretches and ends with the same results as one that was not stopped. The cases, their
records and the checks of a sweep are :mod:`fdsusp.app.cases`.

Worker processes of ``jobs`` are ``python -m fdsusp.app.sweep SWEEP_JSON`` (the cases, written
into the sweep folder), each logging to ``logs/worker<j>.log`` there.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from fdsusp.app.cases import (
    DONE_FILE,
    FIRST,
    KINEMATIC,
    Case,
    checkpoint_of,
    done,
    periods_of,
    plan,
    record,
    stats,
    whole_periods,
)
from fdsusp.files import EXIT, take_lock, write_text
from fdsusp.post.average import relative_changes, steady
from fdsusp.run.preflight import check_study

__all__ = ["Monitor", "hold", "load", "run_case", "strain_now", "sweep", "work"]

#: The queue's lock file in a case folder (holds the pid of the worker running the case).
CLAIM = ".sweep.lock"
#: The sweep's record of its cases, read by the worker processes.
SWEEP_FILE = "sweep.json"
#: The lock of a sweep folder (holds the pid of the sweep using it): :func:`hold`.
QUEUE = ".sweep-queue.lock"


def run_case(case: Case, tol: float, max_strain: float, comm, stop=None) -> dict | None:
    """Run a case to its steady periodic state (or the max strain) and write its steady.json.

    It starts anew, or continues from the checkpoint in its folder, and runs the stretches
    of :func:`fdsusp.app.cases.plan`, each one :meth:`Runner.run` of the same simulation to a
    whole number of periods (nothing is rebuilt between them). The caller holds the case's
    queue lock. Collective over ``comm``.

    Args:
        case: The case.
        tol: Relative tolerance of successive period means.
        max_strain: Most strain (whole periods of it).
        comm: The ranks that run it.
        stop: A list that signal handlers fill (:class:`fdsusp.app.cli.Stop`).

    Returns:
        The record written to steady.json (every rank), or None when stopped.
    """
    from fdsusp.model.bodies import OverlapError
    from fdsusp.post.plots import plot_rheology, read_series
    from fdsusp.run.checks import BlowUpError
    from fdsusp.run.output import RUN_FILES, claim, draw_movie
    from fdsusp.run.runner import Runner
    from fdsusp.run.simulation import Simulation

    stop = [] if stop is None else stop
    P, T, folder = case.params, case.period, case.folder
    k_max = whole_periods(max_strain, T)
    t0 = time.perf_counter()
    lead = comm.rank == 0
    state = None
    if lead:
        if checkpoint_of(folder) is not None and (folder / "timeseries.csv").is_file():
            state = "resume"
        elif any((folder / f).exists() for f in RUN_FILES):
            state = "restart"                        # stopped before its first checkpoint
        else:
            state = "new"
    state = comm.bcast(state, root=0)
    resumed = state == "resume"
    lock = claim(folder, comm, overwrite=state == "restart", resume=resumed)
    status, message = "converged", None
    sim = runner = None

    def film() -> None:
        """The case's movie from the pictures of all its stretches, drawn once at its end
        (or where it stops)."""
        if P.output.movie:
            draw_movie(folder, comm)

    try:
        while True:
            decision = (False, min(FIRST, k_max))
            if lead and state == "resume":
                s = read_series(folder)
                means, _ = stats(s, T, whole_periods(s["strain"][-1], T), case.columns)
                decision = plan(means, tol, k_max)
            finished, k = comm.bcast(decision, root=0)
            if finished:
                break
            if comm.allreduce(len(stop)):
                film()
                return None
            if sim is None:                   # one simulation, continued stretch by stretch
                # made for the most strain, so that what it checks against the final strain
                # (pictures at later strains) holds; each stretch records its own strain
                sim = Simulation(P.extended(k_max * T), comm)
                runner = Runner(sim)
            try:
                runner.run(until=k * T, progress=False,
                           resume=state == "resume" and not sim.solved, stop=stop,
                           finish=False)
            except (BlowUpError, OverlapError) as err:
                status = "blow-up" if isinstance(err, BlowUpError) else "overlap"
                message = str(err)
                break
            state = "resume"
            if comm.allreduce(len(stop)):             # it wrote a checkpoint where it stopped
                film()
                return None
        film()
        rec = None
        if lead:
            s = read_series(folder)
            columns = [c for c in s if c not in KINEMATIC and not c.startswith(("x_", "y_"))]
            if status == "converged":
                means, last = stats(s, T, k, columns)
                ok, _ = steady({c: periods_of(means[c]) for c in case.columns}, tol)
                status = "converged" if ok else "not converged"
                changes = {c: float(relative_changes(m[-2:])[0]) if len(m) >= 2 else None
                           for c, m in means.items()}
                means = {c: means[c] for c in case.columns}
            else:                           # no steady values: the run did not get there
                n = whole_periods(s["strain"][-1], T)
                means, _ = stats(s, T, n, case.columns) if n else ({}, {})
                last = {c: {"mean": math.nan, "min": math.nan, "max": math.nan}
                        for c in columns}
                changes, k = {}, n
            rec = record(case, tol, max_strain, comm, status, k, changes, last, means,
                          time.perf_counter() - t0, resumed, message)
            try:
                plot_rheology({"": folder}, folder, P.fluid.newtonian, P.shear.rate)
            except Exception as err:                    # a plot is not worth the case
                print(f"{case.name}: plots not written: {err}", file=sys.stderr)
            write_text(folder / DONE_FILE, json.dumps(rec, indent=1) + "\n")
        return comm.bcast(rec, root=0)
    finally:
        if sim is not None:
            sim.close()
        lock.release()


def hold(folder, comm):
    """The lock of a sweep folder for this sweep (rank 0 holds the file, the other ranks
    None; close it at the end): a second sweep into a folder in use is refused, rather than
    sharing its queue and leaving its table without the cases the first one runs.

    Raises:
        ValueError: (every rank) another sweep holds it, naming its pid, or the folder is
            no place for a sweep (:func:`fdsusp.run.preflight.check_study`).
    """
    f, err = None, None
    if comm.rank == 0:
        try:
            check_study(folder, [SWEEP_FILE, QUEUE])
        except ValueError as e:
            err = str(e)
    err = comm.bcast(err, root=0)
    if err is not None:
        raise ValueError(err)
    if comm.rank == 0:
        f, pid = take_lock(Path(folder) / QUEUE)
        if f is None:
            err = (f"--output {folder} is in use by another sweep (pid {pid or '?'}); wait "
                   "for it to end, or give another --output")
    err = comm.bcast(err, root=0)
    if err is not None:
        raise ValueError(err)
    return f


class _Claim:
    """The queue lock of a case (rank 0 of the group holds it)."""

    def __init__(self, case: Case, comm):
        self.file, self.comm = None, comm
        if comm.rank == 0:
            self.file = take_lock(case.folder / CLAIM)[0]
        self.held = comm.bcast(self.file is not None, root=0)

    def release(self):
        if self.file is not None:
            self.file.seek(0)
            self.file.truncate()
            self.file.flush()
            self.file.close()
            self.file = None


def work(cases: list[Case], tol: float, max_strain: float, comm, stop=None) -> int:
    """Take cases from the queue and run them until none is left (collective over comm).

    Returns:
        An exit code: 0, 4 if a case of this worker blew up (3 overlapped), 5 if stopped.
    """
    stop = [] if stop is None else stop
    code = EXIT["done"]
    for case in cases:
        if comm.allreduce(len(stop)):
            return EXIT["stopped"]
        claim = _Claim(case, comm)
        if not claim.held:
            continue
        try:
            finished = done(case, tol, max_strain) is not None if comm.rank == 0 else None
            if comm.bcast(finished, root=0):
                continue
            rec = run_case(case, tol, max_strain, comm, stop)
        finally:
            claim.release()
        if rec is None:
            return EXIT["stopped"]
        if rec["status"] in ("blow-up", "overlap"):
            code = max(code, EXIT[rec["status"]])
    return EXIT["stopped"] if comm.allreduce(len(stop)) else code


def _line(rec: dict) -> str:
    """The report of a finished case."""
    if rec["status"] in ("converged", "not converged"):
        what = (f"{rec['status']} (change {rec['change']:.1e})" if rec["change"] is not None
                else rec["status"])
        if rec["status"] == "not converged":
            what += f" at strain {rec['strain_to']:g}"
    else:
        what = f"{rec['status']}: {rec['message']}"
    return (f"{rec['case']}: {rec['periods']} periods, {what}, {rec['seconds']:.1f} s"
            + (" (resumed)" if rec["resumed"] else ""))


class Monitor:
    """A line per case finished and one progress bar (cases done, time left), from the case
    folders, in a thread beside the work.

    Args:
        cases: The sweep's cases.
        tol, max_strain: Its settings.
        progress: Show the bar (else only the lines).
        every: Seconds between looks.
    """

    def __init__(self, cases, tol, max_strain, progress=True, every=0.5):
        self.cases, self.tol, self.max_strain, self.every = cases, tol, max_strain, every
        self.reported = {c.name for c in cases if done(c, tol, max_strain) is not None}
        self.records: dict[str, dict] = {}
        self._halt = threading.Event()
        # the streams of now: the form compiler redirects sys.stdout while it compiles
        self.out, self.err = sys.stdout, sys.stderr
        self.bar = None
        if progress:
            from tqdm import tqdm
            self.bar = tqdm(total=len(cases), initial=len(self.reported), unit="case",
                            file=self.err, dynamic_ncols=True)
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._halt.set()
        self._thread.join()
        self.look()
        if self.bar is not None:
            self.bar.close()

    def _say(self, msg: str) -> None:
        if self.bar is not None:
            self.bar.write(msg, file=self.out)
            self.out.flush()
        else:
            print(msg, file=self.out, flush=True)

    def _loop(self):
        while not self._halt.wait(self.every):
            self.look()

    def look(self) -> None:
        """Report the cases finished since the last look; show the running ones."""
        running = []
        for c in self.cases:
            if c.name in self.reported:
                continue
            rec = done(c, self.tol, self.max_strain)
            if rec is not None:
                self.reported.add(c.name)
                self.records[c.name] = rec
                self._say(_line(rec))
                if self.bar is not None:
                    self.bar.update(1)
                continue
            try:
                busy = (c.folder / CLAIM).read_text().strip()
            except OSError:
                busy = ""
            if busy:
                running.append(f"{c.name} {strain_now(c.folder):.3g}")
        if self.bar is not None:
            self.bar.set_postfix_str(("running: " + ", ".join(running)) if running else "",
                                     refresh=False)
            self.bar.refresh()


def strain_now(folder: Path) -> float:
    """The strain of the last row of a run's timeseries.csv (0 if there is none), read from
    the file's end: as much of it as holds the whole row (48 disks' rows are 6 kB)."""
    try:
        with open(folder / "timeseries.csv", "rb") as f:
            end, size = f.seek(0, os.SEEK_END), 4096
            while True:
                f.seek(max(0, end - size))
                lines = f.read().strip().splitlines()
                if len(lines) > 1 or size >= end:      # the last one whole
                    break
                size *= 2
        return float(lines[-1].split(b",")[1])
    except (OSError, IndexError, ValueError):
        return 0.0


def _spawn(folder: Path, jobs: int, stop) -> int:
    """Run the queue in ``jobs`` worker processes (``python -m fdsusp.app.sweep``); forward a
    stop to them; return the worst exit code."""
    logs = folder / "logs"
    logs.mkdir(exist_ok=True)
    procs, files = [], []
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    for j in range(jobs):
        f = open(logs / f"worker{j}.log", "w")
        files.append(f)
        procs.append(subprocess.Popen([sys.executable, "-m", "fdsusp.app.sweep",
                                       str(folder / SWEEP_FILE)], stdout=f,
                                      stderr=subprocess.STDOUT, env=env))
    forwarded = False
    try:
        while any(p.poll() is None for p in procs):
            if stop and not forwarded:
                for p in procs:
                    if p.poll() is None:
                        p.send_signal(signal.SIGTERM)
                forwarded = True
            time.sleep(0.2)
    finally:
        for f in files:
            f.close()
    codes = [p.returncode for p in procs]
    for j, c in enumerate(codes):
        if c is not None and c < 0 and stop:        # the stop reached it outside a case
            print(f"worker {j} stopped by {signal.Signals(-c).name} while it held no case "
                  "(starting or ending): nothing of it to resume", file=sys.stderr)
        elif c not in (EXIT["done"], EXIT["stopped"], EXIT["blow-up"], EXIT["overlap"]):
            tail = (logs / f"worker{j}.log").read_text().splitlines()[-15:]
            print(f"worker {j} failed (exit {c}); the end of {logs / f'worker{j}.log'}:\n"
                  + "\n".join(tail), file=sys.stderr)
    if stop:
        return EXIT["stopped"]
    bad = [c for c in codes if c not in (EXIT["done"], EXIT["blow-up"], EXIT["overlap"])]
    return max(bad) if bad else max(codes)


def sweep(cases: list[Case], folder, tol: float, max_strain: float, comm, jobs: int = 1,
          ranks_per_case: int = 1, progress: bool = True, overwrite: bool = False,
          stop=None) -> tuple[int, list[dict | None]]:
    """Run the cases of a sweep (collective over comm, all ranks of the job).

    Serially the cases run in this process (``jobs`` = 1) or in ``jobs`` worker processes;
    under MPI the ranks split into groups of ``ranks_per_case``, each taking cases from the
    queue. Rank 0 reports a line per finished case and the progress. The caller has checked
    the sweep (:func:`check`).

    Args:
        cases: The cases (their folders under ``folder``).
        folder: The sweep folder.
        tol, max_strain: Convergence settings (:func:`run_case`).
        comm: All the ranks.
        jobs: Worker processes (serial runs only).
        ranks_per_case: Ranks of a group (divides comm.size).
        progress: Show the progress bar.
        overwrite: Remove the cases' folders first (rank 0), so every case starts anew.
        stop: A list that signal handlers fill (:class:`fdsusp.app.cli.Stop`).

    Returns:
        (exit code, the record of each case or None for one not done), on every rank.
    """
    import shutil

    stop = [] if stop is None else stop
    folder = Path(folder)
    if comm.rank == 0:
        folder.mkdir(parents=True, exist_ok=True)
        if overwrite:
            for c in cases:
                if c.folder.exists():
                    shutil.rmtree(c.folder)
        write_text(folder / SWEEP_FILE, json.dumps(
            {"tol": tol, "max_strain": max_strain,
             "cases": [c.to_dict() for c in cases]}, indent=1) + "\n")
        said: dict[str, list[str]] = {}   # the bodies' warnings, once each, with their cases
        for c in cases:
            N = c.params.numerics
            for w in c.params.particles.warnings(N.L, N.H, N.n):
                said.setdefault(w, []).append(c.name)
        for w, names in said.items():
            print(f"warning: {w} ({', '.join(names[:3])}{', ...' if len(names) > 3 else ''})",
                  file=sys.stderr)
    comm.barrier()
    monitor = Monitor(cases, tol, max_strain, progress) if comm.rank == 0 else None
    if monitor is not None and monitor.reported:
        names = [c.name for c in cases if c.name in monitor.reported]
        print(f"{len(names)} of {len(cases)} cases done before (skipped)"
              + (f": {', '.join(names)}" if len(names) <= 8 else ""), flush=True)
    comm.barrier()                                   # what was done before, seen first
    try:
        if monitor is not None:
            monitor.__enter__()
        if jobs > 1:
            todo = len(cases) - len(monitor.reported)
            code = _spawn(folder, min(jobs, max(todo, 1)), stop) if todo else EXIT["done"]
        else:
            group = comm.Split(comm.rank // ranks_per_case, comm.rank) if comm.size > 1 \
                else comm
            try:
                code = work(cases, tol, max_strain, group, stop)
            finally:
                if group is not comm:
                    group.Free()
        code = comm.allreduce(code, op=_max_op())     # every group is through (rank 0 reports)
    finally:
        if monitor is not None:
            monitor.__exit__(None, None, None)
    records = [done(c, tol, max_strain) for c in cases] if comm.rank == 0 else None
    return code, comm.bcast(records, root=0)


def _max_op():
    from mpi4py import MPI

    return MPI.MAX


def load(path) -> tuple[list[Case], float, float]:
    """The cases and settings of a sweep.json.

    Raises:
        ValueError: it cannot be read or is not the record of a sweep (named).
    """
    try:
        d = json.loads(Path(path).read_text())
        return [Case.from_dict(c) for c in d["cases"]], float(d["tol"]), float(d["max_strain"])
    except (OSError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: cannot be read ({getattr(err, 'strerror', None) or err})") \
            from None
    except (ValueError, KeyError, TypeError, AttributeError) as err:
        raise ValueError(f"{path}: not the sweep.json of a sweep ({type(err).__name__}: "
                         f"{err})") from None


def main(argv=None) -> int:
    """A worker process: ``python -m fdsusp.app.sweep SWEEP_JSON``."""
    from mpi4py import MPI

    from fdsusp.app import console
    from fdsusp.app.cli import Stop

    console.install()
    ap = argparse.ArgumentParser(prog="python -m fdsusp.app.sweep", description="A worker of a "
                                 "steady sweep (demos/steady_rheology.py starts them): it "
                                 "takes the cases of SWEEP_JSON that no other worker has, one "
                                 "after the other.")
    ap.add_argument("sweep_json", metavar="SWEEP_JSON", help="the sweep.json in a sweep's "
                    "folder")
    a = ap.parse_args(argv)
    try:
        cases, tol, max_strain = load(a.sweep_json)
    except ValueError as err:
        if MPI.COMM_WORLD.rank == 0:
            print(f"{ap.prog}: error: {err}", file=sys.stderr)
        return EXIT["bad input"]
    with Stop() as stop:
        code = work(cases, tol, max_strain, MPI.COMM_WORLD, stop)
    print(f"worker {os.getpid()}: exit {code}", flush=True)
    return code


if __name__ == "__main__":
    sys.exit(main())
