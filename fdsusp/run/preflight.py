"""The checks of the machine before a run starts, each refusing with the parameter named and
writing nothing: the output folder (:func:`check_output`), fdsusp's environment variables
(:func:`check_environment`) and whether the run fits the machine's time and memory
(:func:`check_reach`).

This module loads neither DOLFINx nor PETSc.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

from fdsusp.parameters.groups import _need

if TYPE_CHECKING:
    from fdsusp.parameters import Parameters

__all__ = ["check_environment", "check_output", "check_reach", "check_study"]

#: Most bytes of one name in a path (Linux's NAME_MAX, that of every common file system).
NAME_MAX = 255
#: Bytes a whole path may have (Linux's PATH_MAX, with its closing zero).
PATH_MAX = 4096
#: Most steps of a run: beyond it the time series alone is tens of GB and the run days long.
STEPS_MAX = 10**8
#: Bytes of a time-series row (about; more with disks).
ROW_BYTES = 350
#: Least seconds of a step per cell of the mesh (measured: 1.5e-5 at n = 100, 2.7e-5 at
#: n = 25; docs/results.md).
SECONDS_PER_CELL_STEP = 1e-5
#: Memory of a run: about this many bytes per cell (measured with demos/startup_shear.py:
#: 124 MB at n = 8, 207 MB at n = 32, 484 MB at n = 64) above a base of BYTES_BASE.
BYTES_PER_CELL = 9e4
BYTES_BASE = 1.2e8
#: Places no run writes into.
SYSTEM_DIRS = ("/proc", "/sys")


def check_output(path) -> None:
    """Refuse an output folder that cannot be made or written, writing nothing.

    Refused, naming --output: an empty path, an existing file, a path under a file, a path
    under /proc or /sys, a name longer than :data:`NAME_MAX` bytes, a dangling symbolic link
    or a loop of them on the way, and a folder whose nearest existing parent is not writable
    (a read-only place, or no permission). ``os.devnull`` is accepted: a run that only steps
    (:meth:`fdsusp.run.simulation.Simulation.advance`) writes nothing.

    Raises:
        ValueError: For a bad folder.
    """
    def refuse(what):
        raise ValueError(f"output = {str(path)!r} (--output): {what}")

    if not isinstance(path, (str, os.PathLike)) or not str(path).strip():
        refuse("give a folder")
    if str(path) == os.devnull:
        return
    given = Path(os.path.abspath(path))
    if len(os.fsencode(given)) >= PATH_MAX:
        refuse(f"the path has {len(os.fsencode(given))} bytes, more than the {PATH_MAX - 1} "
               "a path may have")
    for part in given.parts:
        if len(os.fsencode(part)) > NAME_MAX:
            refuse(f"the name {part[:20]}... has {len(os.fsencode(part))} bytes, more than "
                   f"the {NAME_MAX} a file name may have")
    for a in (given, *given.parents):
        if os.path.islink(a) and not os.path.exists(a):
            refuse(f"{a} is a symbolic link to nothing or a loop of links "
                   f"(-> {os.readlink(a)!r})")
    p = Path(os.path.realpath(path))
    for system in SYSTEM_DIRS:
        if p == Path(system) or Path(system) in p.parents:
            refuse(f"lies under {system}, which holds no files of runs")
    if p.exists() and not p.is_dir():
        refuse("is an existing file, not a folder")
    parent = p
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        refuse(f"lies under the file {parent}")
    if not os.access(parent, os.W_OK | os.X_OK):
        refuse(f"cannot write in {parent} (read-only, or no permission)")


def check_study(path, marks) -> None:
    """Refuse the output folder of a study of several runs (a sweep, the orbits of
    ``demos/ellipse_orbits.py``) as :func:`check_output` does, and an existing folder that
    holds files but none of ``marks`` (the study's own files or case folders): a study gets a
    folder of its own, so ``--output /`` or a project's folder never receives its runs.

    Raises:
        ValueError: For a bad folder, naming --output.
    """
    check_output(path)
    p = Path(path)
    if not p.is_dir():
        return
    held = sorted(f.name for f in p.iterdir())
    if held and not any((p / m).exists() for m in marks):
        raise ValueError(f"output = {str(path)!r} (--output) holds files that are not this "
                         f"study's ({', '.join(held[:3])}{', ...' if len(held) > 3 else ''}): "
                         "a study gets a folder of its own, new or empty")


def check_environment(environ=os.environ) -> None:
    """Refuse environment variables of fdsusp with bad values, naming them as options are:
    ``FDSUSP_SCHUR_GB``, the memory of the Schur solver's cache per rank in GB, must be a
    finite number > 0.

    Raises:
        ValueError: For a bad value.
    """
    gb = environ.get("FDSUSP_SCHUR_GB")
    if gb is None:
        return
    try:
        ok = math.isfinite(float(gb)) and float(gb) > 0
    except ValueError:
        ok = False
    _need(ok, f"FDSUSP_SCHUR_GB = {gb!r} (environment variable): the memory of the Schur "
          "solver's cache per rank in GB, a number > 0 (e.g. FDSUSP_SCHUR_GB=2), or unset it "
          "(a quarter of the machine's memory)")


def check_reach(P: Parameters, memory: float | None = None) -> None:
    """Refuse a run that cannot be made on this machine, with the estimate: more than
    :data:`STEPS_MAX` steps (a tiny dt), or a mesh whose memory, about
    :data:`BYTES_PER_CELL` per cell, exceeds the machine's.

    Args:
        P: The parameters (checked).
        memory: The machine's memory in bytes (None: asked of the system).

    Raises:
        ValueError: naming dt or n, the estimate and what would fit.
    """
    N = P.numerics
    days = P.steps * SECONDS_PER_CELL_STEP * N.n**2 / 86400
    _need(P.steps <= STEPS_MAX,
          f"dt = {N.dt:g} with strain = {P.shear.strain:g} (--dt, --strain) makes {P.steps:.3g} "
          f"steps, more than {STEPS_MAX:.0e}: at least {days:.3g} days of work (at "
          f"{SECONDS_PER_CELL_STEP:g} s per cell and step, measured) and "
          f"{P.steps * ROW_BYTES / 1e9:.3g} GB of time series; give dt >= "
          f"{P.shear.strain / (P.shear.rate * STEPS_MAX):.3g}")
    if memory is None:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    need = BYTES_BASE + BYTES_PER_CELL * N.n**2
    fits = math.isqrt(max(int((memory - BYTES_BASE) / BYTES_PER_CELL), 4))
    _need(need <= memory,
          f"n = {N.n} (--n): {N.n**2:.3g} cells need about {need / 1e9:.3g} GB of memory "
          f"(about {BYTES_PER_CELL / 1e3:.0f} kB per cell, measured), more than the "
          f"{memory / 1e9:.3g} GB of this machine; give n <= {fits}")
