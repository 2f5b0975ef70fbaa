"""Checkpoints of a run: everything needed to continue it, written so that a kill at any moment
leaves the previous checkpoint whole.

A checkpoint is one ``.npz`` per rank (the rank's part of the distributed arrays), an optional
shared ``.npz`` (arrays every rank holds alike, written by rank 0) and ``checkpoint.json``,
which names them with their sizes in bytes. Each file is written under a temporary name,
synced and renamed; the record is renamed last, and only then are the files of the
checkpoint before it deleted. A write that fails (a full disk, a folder made read-only)
removes its temporary files and leaves the previous checkpoint as it was. A run resumes only
on the number of ranks that wrote it, since the arrays follow its partition of the mesh (the
same on every run: :func:`fdsusp.fem.cell.strips`).

A record is believed only as far as it agrees with itself and with its files
(:func:`record`, :meth:`Checkpoints.read`): its step, its name and the step kept inside the
rank files agree, the files it names lie in the checkpoint folder and have the sizes it
gives, and each of them loads.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from pathlib import Path

import numpy as np

from fdsusp.files import replace_file, savez

__all__ = ["Checkpoints", "WriteError", "check_time", "raise_any", "record"]

RECORD = "checkpoint.json"
#: The key of the step in each rank's file (beside the arrays of the run).
STEP_KEY = "checkpoint_step"


def _sync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def check_time(time, step: int, dt: float, where: str | Path = "") -> None:
    """Refuse a checkpoint whose time is not that of its step at this dt.

    Args:
        time: The time it records.
        step: The step it records.
        dt: The time step of the run that resumes it.
        where: The folder, for the message.

    Raises:
        ValueError: The record was edited, or belongs to another run.
    """
    if not (isinstance(time, (int, float)) and math.isclose(time, step * dt, rel_tol=1e-12,
                                                             abs_tol=1e-12 * dt)):
        raise ValueError(f"--resume{' ' + str(where) if where else ''}: the checkpoint says "
                         f"step {step} at time {time!r}, but step {step} of dt = {dt:g} is at "
                         f"time {step * dt:.10g}: the record was edited or belongs to another "
                         "run")


#: The version of the discrete equations that a checkpoint's fields and solver cache belong
#: to, raised whenever a change of the code changes the results of the same parameters (each
#: in docs/changelog.md). 1: the DEVSS variable tied across x = 0, L (checkpoints that record
#: their parameters but no version); 2: e tied across the sliding sides too, and the
#: balanced frame balanced in y (issue 37).
EQUATIONS = 2


def check_parameters(info: dict, P) -> None:
    """Refuse to resume the checkpoint whose facts are ``info`` with the parameters P
    (:class:`fdsusp.parameters.Parameters`) unless it was written with them, but for what may
    change when a run goes on (:data:`fdsusp.parameters.record.GOES_ON`).

    Raises:
        ValueError: a checkpoint that records no parameters (an older fdsusp), or equations of
            another version (:data:`EQUATIONS`), or each field that differs, named with both
            values.
    """
    if "parameters" not in info:
        raise ValueError("--resume: the checkpoint was written by an older fdsusp (before "
                         "December 2026): its flow had the DEVSS variable untied across "
                         "x = 0, L, so its solver cache and fields belong to other "
                         "equations, and it does not record its parameters; start the run "
                         "again")
    version = info.get("equations", 1)
    if version != EQUATIONS:
        raise ValueError(f"--resume: the checkpoint was written by fdsusp with version {version}"
                         f" of the discrete equations, this fdsusp has version {EQUATIONS} "
                         "(docs/changelog.md): going on would mix two discretisations in one "
                         "run; start the run again, or go on with the fdsusp that began it")
    changed = P.changes_from(info["parameters"])
    if changed:
        raise ValueError("--resume: the run's parameters changed since its checkpoint ("
                         + "; ".join(changed) + "): a resumed run goes on with the "
                         "parameters it was written with (only how far it runs, what it "
                         "writes and the solver may change)")


def _plain(name, what: str, where: Path) -> str:
    """A file name of the record: a plain name in the checkpoint folder (no path)."""
    if not isinstance(name, str) or not name or name in (".", "..") or "/" in name \
            or "\\" in name or "\0" in name:
        raise ValueError(f"--resume {where.parent}: {where / RECORD} names {what} {name!r}, "
                         "which is not a file of its folder: the record was not written by "
                         "fdsusp (or was edited)")
    return name


def record(folder) -> dict:
    """The checkpoint record of a run folder, checked against itself: its step, its name
    (``step<step>``) and the step of its facts agree, and the files it names are plain names
    of the checkpoint folder.

    Raises:
        ValueError: no record, or one that contradicts itself, naming the difference.
    """
    where = Path(folder) / "checkpoint"
    path = where / RECORD

    def refuse(what):
        raise ValueError(f"--resume {where.parent}: {path}: {what}; the record was not "
                         "written so by fdsusp (or was edited): resume from an intact "
                         "checkpoint or start the run again")

    try:
        rec = json.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"--resume {where.parent}: no checkpoint there ({path} is missing; a "
                         "run writes one at its first step, every --checkpoint-every steps, "
                         "when it is stopped, and at its end)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        refuse(f"cannot be read ({err})")
    if not isinstance(rec, dict) or not isinstance(rec.get("info"), dict):
        refuse("not a checkpoint record")
    step, ranks = rec.get("step"), rec.get("ranks")
    for key, value, low in (("step", step, 0), ("ranks", ranks, 1)):
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            refuse(f"{key} = {value!r} is not an integer >= {low}")
    info_step = rec["info"].get("step")
    if info_step != step:
        refuse(f"step = {step}, but its facts say step {info_step!r}")
    if rec.get("name") != f"step{step:09d}":
        refuse(f"step = {step}, but its files are named {rec.get('name')!r}, those of "
               "another step")
    _plain(rec["name"] + ".rank0.npz", "the file", where)
    if rec.get("shared") is not None:
        _plain(rec["shared"], "the shared file", where)
    sizes = rec.get("sizes", {})
    if not isinstance(sizes, dict):
        refuse(f"sizes = {sizes!r} is not an object")
    for name, size in sizes.items():
        _plain(name, "the file", where)
        if not isinstance(size, int) or isinstance(size, bool) or size < 0:
            refuse(f"the size of {name} = {size!r} is not an integer >= 0")
        _size(where, name, size)
    return rec


def _size(where: Path, name: str, want: int | None) -> None:
    """Refuse a file of a checkpoint that is missing or has not the size of its record."""
    path, say = where / name, f"--resume {where.parent}: the checkpoint file {where / name}"
    try:
        size = path.stat().st_size
    except OSError as err:
        raise ValueError(f"{say} is missing or unreadable ({err.strerror}); resume from an "
                         "intact checkpoint or start the run again") from None
    if want is not None and size != want:
        raise ValueError(f"{say} has {size} bytes, the record {want}: it was cut short or "
                         "changed; resume from an intact checkpoint or start the run again")


def _files(rec: dict | None) -> set[str]:
    """The files a record names."""
    if rec is None:
        return set()
    return {f"{rec['name']}.rank{r}.npz" for r in range(rec["ranks"])} | \
        ({rec["shared"]} if rec["shared"] is not None else set())


class WriteError(OSError):
    """A file of a run could not be written, raised alike on every rank (:func:`raise_any`)."""


def raise_any(comm, err: OSError | None, remove=()) -> None:
    """Raise :class:`WriteError` on every rank if any rank had a write error (collective),
    after removing this rank's files ``remove`` (those of a write that did not complete).

    Args:
        comm: Communicator.
        err: This rank's error, or None.
        remove: Paths to delete on failure.
    """
    errors = comm.allgather(None if err is None else (err.errno, err.strerror, err.filename))
    first = next((e for e in errors if e is not None), None)
    if first is None:
        return
    for f in remove:
        try:
            Path(f).unlink(missing_ok=True)
        except OSError:
            pass
    raise WriteError(*first)


class Checkpoints:
    """The checkpoints in ``folder/checkpoint``.

    Args:
        folder: The run folder.
        comm: The run's communicator.
    """

    def __init__(self, folder, comm):
        self.dir, self.comm = Path(folder) / "checkpoint", comm
        self.record: dict | None = None

    def exists(self) -> bool:
        return (self.dir / RECORD).is_file()

    def write(self, step: int, info: dict, local: dict[str, np.ndarray],
              shared: dict[str, np.ndarray] | None) -> None:
        """Write the checkpoint of a step (collective).

        Args:
            step: The step.
            info: JSON-able facts (every rank passes the same).
            local: This rank's arrays.
            shared: Arrays alike on every rank (rank 0's are written), or None to keep those
                of the previous checkpoint.

        Raises:
            WriteError: (every rank) a file could not be written: the temporary files are
                gone and the previous checkpoint is intact.
        """
        comm = self.comm
        name = f"step{step:09d}"
        old = _files(self.record)
        keep = self.record["shared"] if self.record is not None else None
        if shared is not None:
            keep = f"{name}.shared.npz"
        mine = {f"{name}.rank{comm.rank}.npz": {**local, STEP_KEY: np.array(step)}}
        if shared is not None and comm.rank == 0:
            mine[keep] = shared
        new = [self.dir / f for f in mine if f not in old]
        err, sizes = None, {}
        try:
            if comm.rank == 0:
                self.dir.mkdir(exist_ok=True)
            comm.barrier()
            for file, arrays in mine.items():
                replace_file(self.dir / file, lambda f, a=arrays: savez(f, a))
                sizes[file] = (self.dir / file).stat().st_size
        except OSError as e:
            err = e
        raise_any(comm, err, new)
        for d in comm.allgather(sizes):                 # every part is on disk
            sizes.update(d)
        if shared is None and keep in (self.record or {}).get("sizes", {}):
            sizes[keep] = self.record["sizes"][keep]
        record = {"step": step, "ranks": comm.size, "name": name, "shared": keep,
                  "sizes": sizes, "info": info}
        if comm.rank == 0:
            try:
                replace_file(self.dir / RECORD,
                         lambda f: f.write(json.dumps(record, indent=1).encode()))
                _sync_dir(self.dir)
            except OSError as e:
                err = e
        raise_any(comm, err, new)
        if comm.rank == 0:
            wanted = {RECORD} | _files(record)
            for f in self.dir.iterdir():
                if f.name not in wanted:
                    f.unlink(missing_ok=True)
        self.record = record
        comm.barrier()

    def read(self) -> tuple[dict, dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The last checkpoint: (record, this rank's arrays, the shared arrays), each file
        checked against the record (:func:`record`, the sizes, the step inside).

        Raises:
            ValueError: no checkpoint, one written by another number of ranks, or one that
                does not agree with itself or its files (naming the difference).
        """
        rec = record(self.dir.parent)
        if rec["ranks"] != self.comm.size:
            raise ValueError(f"--resume {self.dir.parent}: the checkpoint was written by "
                             f"{rec['ranks']} rank(s); resume it with mpirun -n "
                             f"{rec['ranks']} (this run has {self.comm.size})")
        local = self._load(rec, f"{rec['name']}.rank{self.comm.rank}.npz")
        shared = {} if rec["shared"] is None else self._load(rec, rec["shared"])
        inside = local.pop(STEP_KEY, None)
        if inside is not None and int(inside) != rec["step"]:
            raise ValueError(f"--resume {self.dir.parent}: {self.dir / RECORD} says step "
                             f"{rec['step']}, but its file {rec['name']}.rank"
                             f"{self.comm.rank}.npz holds step {int(inside)}: the record was "
                             "edited; resume from an intact checkpoint")
        self.record = rec
        return rec, local, shared

    def _load(self, rec: dict, name: str) -> dict[str, np.ndarray]:
        """The arrays of a file of the record, its size checked (ValueError, named)."""
        path = self.dir / name
        _size(self.dir, name, rec.get("sizes", {}).get(name))
        where = f"--resume {self.dir.parent}: the checkpoint file {path}"
        try:
            with np.load(path) as f:
                return dict(f)
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
            raise ValueError(f"{where} cannot be read ({type(err).__name__}: {err}); resume "
                             "from an intact checkpoint or start the run again") from None
