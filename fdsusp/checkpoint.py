"""Checkpoints of a run: everything needed to continue it, written so that a kill at any moment
leaves the previous checkpoint whole.

A checkpoint is one ``.npz`` per rank (the rank's part of the distributed arrays), an optional
shared ``.npz`` (arrays every rank holds alike, written by rank 0) and ``checkpoint.json``,
which names them. Each file is written under a temporary name, synced and renamed; the record
is renamed last, and only then are the files of the checkpoint before it deleted. A run resumes
only on the number of ranks that wrote it, since the arrays follow its partition of the mesh.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

__all__ = ["Checkpoints"]

RECORD = "checkpoint.json"


def _replace(path: Path, write) -> None:
    """Write ``path`` atomically: write(file) to a temporary file, sync it, rename it."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _sync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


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
        """
        comm = self.comm
        if comm.rank == 0:
            self.dir.mkdir(exist_ok=True)
        comm.barrier()
        name = f"step{step:09d}"
        _replace(self.dir / f"{name}.rank{comm.rank}.npz", lambda f: np.savez(f, **local))
        keep = self.record["shared"] if self.record is not None else None
        if shared is not None:
            keep = f"{name}.shared.npz"
            if comm.rank == 0:
                _replace(self.dir / keep, lambda f: np.savez(f, **shared))
        comm.barrier()                                  # every part is on disk
        record = {"step": step, "ranks": comm.size, "name": name, "shared": keep, "info": info}
        if comm.rank == 0:
            _replace(self.dir / RECORD, lambda f: f.write(json.dumps(record, indent=1).encode()))
            _sync_dir(self.dir)
            wanted = {RECORD, keep} | {f"{name}.rank{r}.npz" for r in range(comm.size)}
            for f in self.dir.iterdir():
                if f.name not in wanted:
                    f.unlink()
        self.record = record
        comm.barrier()

    def read(self) -> tuple[dict, dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The last checkpoint: (record, this rank's arrays, the shared arrays).

        Raises:
            ValueError: no checkpoint, or it was written by another number of ranks.
        """
        path = self.dir / RECORD
        if not path.is_file():
            raise ValueError(f"--resume {self.dir.parent}: no checkpoint there ({path} is "
                             "missing)")
        record = json.loads(path.read_text())
        if record["ranks"] != self.comm.size:
            raise ValueError(f"--resume {self.dir.parent}: the checkpoint was written by "
                             f"{record['ranks']} rank(s); resume it with mpirun -n "
                             f"{record['ranks']} (this run has {self.comm.size})")
        self.record = record
        with np.load(self.dir / f"{record['name']}.rank{self.comm.rank}.npz") as f:
            local = dict(f)
        shared = {}
        if record["shared"] is not None:
            with np.load(self.dir / record["shared"]) as f:
                shared = dict(f)
        return record, local, shared
