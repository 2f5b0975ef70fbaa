"""fdsusp: rigid disks in a viscoelastic fluid in a sliding bi-periodic cell, on DOLFINx.

The public API (``demos/tutorial.py`` shows it at work)::

    import fdsusp
    P = fdsusp.Parameters(fluid=fdsusp.Fluid(we=1.0, law="giesekus",
                                             law_params={"alpha": 0.1}),
                          particles=fdsusp.Particles(disks=[[0.3, 0.5, 0.1], [0.7, 0.5, 0.1]]))
    sim = fdsusp.Simulation(P)          # builds; writes nothing
    row = sim.advance(until=1.0)        # steps in memory to strain 1: its last row
    sim.close()
    fdsusp.Runner(fdsusp.Simulation(P)).run()   # a run that writes P.output.folder

- :class:`Simulation` (the run in memory), :class:`Runner` (a run that writes its folder),
  :class:`Observer` (a new output);
- :class:`Parameters` and its groups :class:`Fluid`, :class:`Particles`, :class:`Shear`,
  :class:`Numerics`, :class:`Output`;
- the bodies: :class:`Bodies`, with the shape :class:`Circle`;
- the constitutive laws: :func:`law_names` (those in forms/), :func:`load_law`;
- the shear protocols: :data:`PROTOCOLS`, :class:`Steady`, :class:`Reversal`,
  :class:`Oscillatory`, :class:`Table`;
- the saddle solvers: :data:`SOLVERS`; the velocity frames :data:`FRAMES`; the stress
  formulations :data:`FORMULATIONS`;
- ``__version__``.

The names load their modules on first use, so ``import fdsusp`` (and the pure layers:
:mod:`fdsusp.model`, :mod:`fdsusp.laws`, :mod:`fdsusp.parameters`, :mod:`fdsusp.post`,
:mod:`fdsusp.files`) load neither DOLFINx nor PETSc. The folders are the layers, lowest first
(docs/model.md, Code map): ``model``, ``laws`` and ``files``; ``fem`` (the finite-element
problem and its ``solvers``); ``parameters`` and ``post``; ``run``; ``app``.

OpenBLAS runs one thread per process unless OPENBLAS_NUM_THREADS (or OMP_NUM_THREADS) says
otherwise: with a thread per core, MPI ranks or other work on the same cores make its threads
spin against each other (set-up ten times slower, measured). Imported before numpy, fdsusp
sets OPENBLAS_NUM_THREADS; after it, it asks the OpenBLAS already loaded for one thread.
"""

import importlib
import os
import sys
from importlib import metadata


def _one_blas_thread() -> None:
    """One OpenBLAS thread: by the environment before numpy loads it, else by OpenBLAS's
    own call (the library found only if already loaded, nothing loaded here)."""
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    if "numpy" not in sys.modules:
        return
    import ctypes

    try:
        blas = ctypes.CDLL("libopenblas.so.0", mode=os.RTLD_NOLOAD)
        blas.openblas_set_num_threads(1)
    except (OSError, AttributeError):           # another BLAS, or none loaded yet
        pass


if not any(k in os.environ for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")):
    _one_blas_thread()

try:
    __version__ = metadata.version("fdsusp")
except metadata.PackageNotFoundError:          # a checkout on the path, not installed
    __version__ = "0.1.0"

#: Public name -> "module:attribute".
_API = {
    "Simulation": "run.simulation:Simulation", "Runner": "run.runner:Runner",
    "Observer": "run.observers:Observer", "BlowUpError": "run.checks:BlowUpError",
    "OverlapError": "model.bodies:OverlapError",
    "Parameters": "parameters:Parameters", "Fluid": "parameters:Fluid",
    "Particles": "parameters:Particles", "Shear": "parameters:Shear",
    "Numerics": "parameters:Numerics", "Output": "parameters:Output",
    "Bodies": "model.bodies:Bodies", "Circle": "model.bodies:Circle",
    "law_names": "laws.formfiles:laws", "load_law": "laws.formfiles:law",
    "PROTOCOLS": "model.shear:PROTOCOLS", "Steady": "model.shear:Steady",
    "Reversal": "model.shear:Reversal", "Oscillatory": "model.shear:Oscillatory",
    "Table": "model.shear:Table",
    "SOLVERS": "fem.solvers:SOLVERS", "FRAMES": "parameters:FRAMES",
    "FORMULATIONS": "laws.interface:FORMULATIONS",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name not in _API:
        raise AttributeError(f"module 'fdsusp' has no attribute {name!r}")
    module, attr = _API[name].split(":")
    return getattr(importlib.import_module(f"fdsusp.{module}"), attr)


def __dir__():
    return sorted(set(globals()) | set(_API))
