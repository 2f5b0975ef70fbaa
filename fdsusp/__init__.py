"""fdsusp: rigid disks in a viscoelastic fluid in a sliding bi-periodic cell, on DOLFINx.

OpenBLAS runs one thread per process unless OPENBLAS_NUM_THREADS (or OMP_NUM_THREADS) says
otherwise: with a thread per core, MPI ranks or other work on the same cores make its threads
spin against each other (set-up ten times slower, measured). This takes effect when fdsusp is
imported before numpy, as the demos do.
"""

import os

if not any(k in os.environ for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")):
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
