"""Parameters of a run: the five groups (:mod:`fdsusp.parameters.groups`), the explicit
stability limits of dt (:mod:`fdsusp.parameters.limits`, computed once) and
:class:`Parameters`, which ties the groups together, checks them and records them
(:mod:`fdsusp.parameters.record`). The checks of the machine a run starts on (its output
folder, environment and memory) are :mod:`fdsusp.run.preflight`.

This package loads neither DOLFINx nor PETSc.
"""

from fdsusp.parameters.groups import (
    FLAT,
    FRAMES,
    GROUPS,
    Fluid,
    Numerics,
    Output,
    Particles,
    Shear,
    check_types,
)
from fdsusp.parameters.limits import (
    COUPLING_BSD_MEASURED_MAX,
    COUPLING_MEASURED_MAX,
    COUPLING_SAFE,
    COURANT_MAX,
    COURANT_MEASURED_MAX,
    DT_COUPLING_MAX,
    Limit,
    coupling_limits,
    exceeded,
)
from fdsusp.parameters.record import Parameters

__all__ = [
    "COUPLING_BSD_MEASURED_MAX", "COUPLING_MEASURED_MAX", "COUPLING_SAFE", "COURANT_MAX",
    "COURANT_MEASURED_MAX", "DT_COUPLING_MAX", "FLAT", "FRAMES", "GROUPS", "Fluid", "Limit",
    "Numerics", "Output", "Parameters", "Particles", "Shear", "check_types", "coupling_limits",
    "exceeded",
]
