"""Argument types shared by the benchmarks: bad values end in argparse's exit 2 with a line
naming the option, before anything runs."""

import argparse
import contextlib
import math
import os
import subprocess
import tempfile
from pathlib import Path

#: The repository the benchmarks belong to.
ROOT = Path(__file__).resolve().parents[1]


def child_env(*paths: str) -> dict:
    """The environment of a child run (mpirun, or a script) with ``paths`` first on its
    Python path: root allowed to run OpenMPI, and without the OMPI_/PMIX_ variables of an MPI
    process that started this one (mpirun takes them for its own job and fails or hangs)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_"))}
    env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               PYTHONPATH=os.pathsep.join(paths))
    return env


def at_least(low: float, kind=int, below: float | None = None):
    """An argparse type: a number of ``kind`` with low <= value (< below, if given)."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not (math.isfinite(value) and value >= low) or (below is not None
                                                           and not value < below):
            top = "" if below is None else f" and below {below}"
            finite = "" if math.isfinite(value) else "a finite number "
            raise argparse.ArgumentTypeError(f"{text}: give {finite}at least {low}{top}")
        return value
    return parse


def checked(ap: argparse.ArgumentParser, P):
    """P after its own check (as a run makes it), or argparse's exit 2 naming the problem."""
    try:
        P.check()
    except ValueError as err:
        ap.error(str(err))
    return P


def commit(ap: argparse.ArgumentParser, option: str, rev: str) -> None:
    """Exit 2 naming ``option`` unless ``rev`` is a commit of this repository."""
    if subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify", "--quiet",
                       f"{rev}^{{commit}}"], capture_output=True).returncode:
        ap.error(f"argument {option}: {rev!r} is not a commit of {ROOT}")


@contextlib.contextmanager
def worktree(rev: str):
    """A temporary detached worktree of this repository at ``rev``, removed at the end."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "old"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach",
                        str(path), rev], check=True, capture_output=True)
        try:
            yield path
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(path)], capture_output=True)
