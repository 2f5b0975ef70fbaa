"""Observers of a run: each output of a run folder is one, driven by
:class:`fdsusp.run.runner.Runner` (and the checks of :mod:`fdsusp.run.checks` by the simulation).

An observer has five hooks, each doing nothing by default: :meth:`~Observer.start` before
the first row of a run (or of its continuation), :meth:`~Observer.moved` after the bodies
and the stress have moved and before the flow is solved, :meth:`~Observer.row` after every
step's solve, :meth:`~Observer.checkpoint` for the facts a checkpoint keeps of it, and
:meth:`~Observer.close` at the end, whatever happened. A new output is one class here.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from mpi4py import MPI

import numpy as np

__all__ = ["CHECKPOINT_SECONDS", "Checkpointer", "Files", "Movie", "Observer", "Pictures",
           "Progress"]

#: Seconds of work between checkpoints when ``checkpoint_every`` is None.
CHECKPOINT_SECONDS = 300.0


class Stopped(Exception):
    """A signal asked the run to stop (a checkpoint of the step was written)."""


class Observer:
    """What watches a run (the hooks of the module docstring)."""

    def start(self, sim, end: int, resume: dict | None) -> None:
        """Before the first row: ``end`` the last step of this stretch, ``resume`` the
        checkpoint record the run continues from (None for a new run)."""

    def moved(self, sim) -> None:
        """After the move of a step, before its solve."""

    def row(self, sim, row: dict) -> None:
        """After the solve of a step (its time-series row)."""

    def checkpoint(self, sim) -> dict:
        """Facts to keep in a checkpoint record, as JSON (called as one is written)."""
        return {}

    def close(self, sim, done: bool) -> None:
        """At the end of a stretch, whatever happened; ``done``: it reached its last step or
        was stopped by a signal (not by an error)."""


class Files(Observer):
    """The time series, the fields and the rings of a run folder
    (:class:`fdsusp.run.output.RunOutput`).

    Args:
        folder: The run folder.
        write_every: Fields every this many steps (and at the last step).
    """

    def __init__(self, folder, write_every: int):
        self.folder, self.every = folder, write_every
        self.out: Any = None                          # the RunOutput, once started

    def start(self, sim, end, resume):
        from fdsusp.run.output import RunOutput

        self.end = end
        keep = sim.step + 1 if resume is not None else None
        self.out = RunOutput(self.folder, sim.comm, sim.columns, keep_rows=keep)
        b = sim.bodies

        def inside(x):
            return b.inside(x, sim.frame)

        def rings():
            return b.points_in_cell(sim.frame)

        has = len(b) > 0
        self.out.open_fields(sim.cell.msh, sim.flow.u_h, sim.flow.p_h, sim.tau,
                             sim.polymer.conformation, inside if has else None,
                             rings if has else None,
                             parts=None if resume is None else resume["info"]["fields"],
                             until=sim.time)

    def row(self, sim, row):
        self.out.row(row)
        if sim.step % self.every == 0 or sim.step == self.end:
            self.out.fields(sim.time)

    def checkpoint(self, sim):
        return {"fields": self.out.checkpoint()}

    def last_row(self) -> dict:
        return self.out.last_row()

    def close(self, sim, done):
        if self.out is not None:
            self.out.close()


class Pictures(Observer):
    """PNG pictures of tr A at given strains (``trA_<strain>.png``), at the first step at
    or after each."""

    def __init__(self, folder, strains: list[float]):
        self.folder, self.strains = folder, sorted(strains)

    def start(self, sim, end, resume):
        tol = 1e-9 * sim.params.numerics.dt
        self.shots = [s for s in self.strains
                      if not (resume is not None and s <= sim.strain + tol)]

    def row(self, sim, row):
        tol = 1e-9 * sim.params.numerics.dt
        while self.shots and self.shots[0] <= row["strain"] + tol:
            sim.snapshot(self.folder / f"trA_{self.shots.pop(0):g}.png")


class Movie(Observer):
    """The frames of ``movie.mp4`` (:class:`fdsusp.run.output.Film`), encoded at the end
    (``finish``; else by the caller)."""

    def __init__(self, folder, finish: bool = True):
        self.folder, self.finish = folder, finish

    def start(self, sim, end, resume):
        from fdsusp.run.output import Film

        self.film = Film(self.folder, sim.comm, sim.step if resume is not None else None)

    def row(self, sim, row):
        if sim.params.movie_frame(sim.step):
            self.film.add(sim.step, sim.picture())

    def close(self, sim, done):
        if done and self.finish:
            self.film.encode()


class Progress(Observer):
    """A progress bar on rank 0 (tqdm, on stderr)."""

    def start(self, sim, end, resume):
        self.bar = None
        if sim.comm.rank == 0:
            from tqdm import tqdm

            self.bar = tqdm(total=end, initial=sim.step, unit="step", file=sys.stderr,
                            dynamic_ncols=True)

    def row(self, sim, row):
        if self.bar is not None and sim.step > 0:
            self.bar.set_postfix_str(f"strain {row['strain']:.3f}, rate "
                                     f"{row['shear_rate']:.3g}", refresh=False)
            self.bar.update(sim.step - self.bar.n)

    def close(self, sim, done):
        if self.bar is not None:
            self.bar.close()


class Checkpointer(Observer):
    """Checkpoints (:class:`fdsusp.run.checkpoint.Checkpoints`): at the first step of a new run
    (so that a write error, a full disk, shows at once and a kill soon after leaves
    something to resume), every ``every`` steps (None: about every
    :data:`CHECKPOINT_SECONDS` of work; 0: never), at the last step, and when a
    signal asks the run to stop (``stop``, a list that signal handlers fill: then it raises
    :class:`Stopped` after writing it). It asks the other observers for their facts.
    """

    def __init__(self, ckpt, every: int | None, stop: list, observers: list[Observer]):
        self.ckpt, self.every, self.stop, self.observers = ckpt, every, stop, observers

    def start(self, sim, end, resume):
        self.end, self.last = end, time.perf_counter()
        self.first = resume is None                     # a new run: a checkpoint at once

    def row(self, sim, row):
        # a signal on any rank, and (without checkpoint_every) a checkpoint due
        flags = np.array([len(self.stop), time.perf_counter() - self.last > CHECKPOINT_SECONDS])
        sim.comm.Allreduce(MPI.IN_PLACE, flags, op=MPI.MAX)
        halt = bool(flags[0])
        due = (sim.step % self.every == 0) if self.every else bool(flags[1])
        due, self.first = due or self.first, False
        if self.every != 0 and (due or halt or sim.step == self.end):
            info, arrays = sim.state()
            for o in self.observers:
                info.update(o.checkpoint(sim))
            self.ckpt.write(sim.step, info, arrays, sim.shared_state())
            self.last = time.perf_counter()
        if halt:
            raise Stopped
