"""A run that writes its folder: a :class:`fdsusp.run.simulation.Simulation` stepped with the
observers of its outputs (:mod:`fdsusp.run.observers`).

The folder holds ``parameters.json``, the time series, the fields, the rings, pictures, the
movie and the checkpoints (:mod:`fdsusp.run.output`, :mod:`fdsusp.run.checkpoint`). A run goes on
from its folder's last checkpoint (``resume``), or, in the same process, from where the last
:meth:`Runner.run` ended (a sweep's next stretch: nothing is rebuilt or read back).
"""

from __future__ import annotations

import json
import platform
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

import dolfinx

from fdsusp.files import EXIT, WRITE_FAILED
from fdsusp.model.bodies import OverlapError
from fdsusp.parameters import Parameters
from fdsusp.run.checkpoint import Checkpoints, WriteError, raise_any
from fdsusp.run.checks import BlowUpError
from fdsusp.run.observers import Checkpointer, Files, Movie, Observer, Pictures, Progress, Stopped
from fdsusp.run.output import LOCKS, RUN_FILES, kept_rows
from fdsusp.run.preflight import check_output, check_reach

__all__ = ["Runner", "abort"]


def abort(comm) -> None:
    """Under MPI, print the exception being handled and end every rank (MPI_Abort), rather
    than leave the others waiting in a collective call; serially, do nothing. A file that
    could not be written (an OSError) is one line and the exit code
    :data:`fdsusp.files.WRITE_FAILED`; anything else a traceback and 1."""
    if comm.size == 1:
        return
    err = sys.exc_info()[1]
    if isinstance(err, OSError):
        print(f"rank {comm.rank} of {comm.size}: error: {written(err)}", file=sys.stderr)
    else:
        print(f"rank {comm.rank} of {comm.size}:", file=sys.stderr)
        traceback.print_exc()
    sys.stderr.flush()
    comm.Abort(WRITE_FAILED if isinstance(err, OSError) else EXIT["error"])


def written(err: OSError) -> str:
    """A write error in one line: the file and the reason."""
    return f"cannot write {err.filename or 'a file of the run'}: {err.strerror or err}"


def _code_history(path, P, step: int) -> dict:
    """The record's ``code_changed``: the hashes of the code (:meth:`Parameters.code`) that
    ran up to each step at which a resumed run went on with changed files
    (``--allow-changed-forms``), so that the record keeps what ran."""
    try:
        old = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return {}
    history = list(old.get("code_changed", []))
    if Parameters.code_changes(old, P.code()):
        history.append({"until_step": step, "law_hash": old.get("law_hash"),
                        "forms_hash": old.get("forms_hash")})
    return {"code_changed": history} if history else {}


def _close(observers, sim, done: bool) -> None:
    """Close every observer; a write error in one (a full disk) does not keep the others
    open: the first is raised after all are closed."""
    err = None
    for o in observers:
        try:
            o.close(sim, done)
        except OSError as e:
            err = err or e
    if err is not None and done:
        raise err


def _finished(path: Path, sim) -> dict | None:
    """The last row of a time series that ends at the simulation's step (every rank), or None
    if it goes on beyond it."""
    row: dict | ValueError | None = None
    if sim.comm.rank == 0:
        try:
            lines = kept_rows(path, sim.columns, sim.step + 1)
        except ValueError as err:
            row = err
        else:
            if len(lines) == sim.step + 2:
                row = dict(zip(sim.columns, map(float, lines[-1].decode().split(","))))
    row = sim.comm.bcast(row, root=0)
    if isinstance(row, ValueError):
        raise row
    sim.start = sim.step
    return row


class Runner:
    """Steps a simulation and writes its run folder (``params.output``).

    Args:
        sim: The simulation.
        observers: More observers of every step, after those of the outputs.
    """

    def __init__(self, sim, observers: Sequence[Observer] = ()):
        if not all(hasattr(sim, a) for a in ("params", "comm", "rows")):
            raise TypeError(f"Runner(sim): a {type(sim).__name__} where a fdsusp.Simulation "
                            "goes; give Runner(Simulation(params))")
        odd = [type(o).__name__ for o in observers if not isinstance(o, Observer)]
        if odd:
            raise TypeError(f"Runner(observers=...): {', '.join(odd)} where fdsusp.Observer "
                            "objects go (subclass Observer and override its methods)")
        self.sim, self.extra = sim, list(observers)
        self.ckpt = Checkpoints(sim.params.output.folder, sim.comm)

    def observers(self, progress: bool, stop: list, finish: bool = True) -> list[Observer]:
        """The observers of the outputs the parameters ask for, then the given ones, the
        checkpoints last (``finish``: the movie drawn at the end)."""
        out, folder = self.sim.params.output, self.ckpt.dir.parent
        obs: list[Observer] = [Files(folder, out.write_every)]
        if out.snapshots:
            obs.append(Pictures(folder, out.snapshots))
        if out.movie:
            obs.append(Movie(folder, finish))
        if progress:
            obs.append(Progress())
        obs += self.extra
        return obs + [Checkpointer(self.ckpt, out.checkpoint_every, stop, obs)]

    def run(self, until: float | None = None, progress: bool = True, resume: bool = False,
            stop: list | None = None, finish: bool = True) -> dict:
        """Run to the strain ``until`` (None: the parameters' final strain), writing into the
        folder; return the last row. Called again, it goes on from where it ended.

        Args:
            until: The strain to run to.
            progress: Show a progress bar.
            resume: Continue from the folder's last checkpoint: the time series is cut back
                to its step and the field output goes on from there.
            stop: A list that signal handlers append to (:class:`fdsusp.app.cli.Stop`); the run
                stops after the step under way once any rank's is not empty.
            finish: Draw the movie (``movie.mp4``, with ``movie`` on) from all the pictures
                kept when this stretch ends; a caller running stretches gives False but for
                its last, or draws it itself (:meth:`fdsusp.run.output.Film.encode`).

        Raises:
            ValueError: The folder cannot be written, or its checkpoint does not fit.
            OverlapError: two disks overlap (the files stay valid up to the step before).
            BlowUpError: the solution went non-finite or exploded (likewise).
        """
        sim, comm = self.sim, self.sim.comm
        P = sim.params
        stop = [] if stop is None else stop
        check_output(P.output.folder)
        check_reach(P if until is None else P.extended(until))
        record = None
        if resume:
            record, arrays, shared = self.ckpt.read()
            sim.restore(record["info"], arrays, shared)
        elif not sim.solved:
            where = self.ckpt.dir.parent
            held = [f for f in RUN_FILES if (where / f).exists()]
            strange = [] if held or not where.is_dir() else sorted(
                f.name for f in where.iterdir() if f.name not in LOCKS)
            held, strange = comm.bcast((held, strange), root=0)
            if held:
                raise ValueError(f"output = {P.output.folder!r}: the folder holds a run "
                                 f"({', '.join(held)}); resume it (resume=True), remove it, "
                                 "or give another folder")
            if strange:
                raise ValueError(f"output = {P.output.folder!r}: the folder holds files that "
                                 f"are not a run's ({', '.join(strange[:3])}"
                                 f"{', ...' if len(strange) > 3 else ''}); a run gets a folder "
                                 "of its own, new or empty")
        if not resume and sim.solved:                  # goes on from the last run()
            record = self.ckpt.record
            if record is None or record["step"] != sim.step:
                raise ValueError("Runner.run goes on from its last checkpoint: give "
                                 "checkpoint_every != 0")
        end = sim.steps_to(until)
        folder = self.ckpt.dir.parent
        if resume and sim.step == end:
            row = _finished(folder / "timeseries.csv", sim)
            if row is not None:                        # nothing to do: nothing rewritten
                return row
        err = None
        if comm.rank == 0:
            try:
                folder.mkdir(parents=True, exist_ok=True)
                facts = _code_history(folder / "parameters.json", P, sim.step) if resume \
                    else {}
                P.extended(sim.strain_of(end)).save(
                    folder / "parameters.json", command=sys.argv, ranks=comm.size,
                    dolfinx=dolfinx.__version__, python=platform.python_version(), **facts)
            except OSError as e:
                err = e
        raise_any(comm, err)
        observers = self.observers(progress, stop, finish)
        files = observers[0]
        assert isinstance(files, Files)
        row, done = None, False
        try:
            for o in observers:
                o.start(sim, end, record)
            row = sim.advance(sim.strain_of(end), observers)
            done = True
        except Stopped:
            done = True
        except (OverlapError, BlowUpError, WriteError):  # alike on every rank: close the files
            raise
        except BaseException:                          # maybe on one rank only
            abort(comm)
            raise
        finally:
            if row is None and done:                   # resumed at the end
                row = files.last_row()
            _close(observers, sim, done)
        return row
