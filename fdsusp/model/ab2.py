"""Second-order Adams-Bashforth steps, shared by the polymer stress (43) and the disk centres
(42):

    y^{n+1} = y^n + dt (3/2 f^n - 1/2 f^{n-1}),

a forward Euler step when there is no f^{n-1} (the first step, and after a jump of the shear
rate), which keeps the scheme second order overall. When the step changes (the stress
substeps of ``substeps = "auto"``) the step is the variable-step AB2, second order too,

    y^{n+1} = y^n + dt ((1 + w/2) f^n - (w/2) f^{n-1}),   w = dt / dt^{n-1}.
"""

from __future__ import annotations

import numpy as np

__all__ = ["AB2"]


class AB2:
    """The history f^{n-1} of one AB2 update.

    Attributes:
        previous: f^{n-1}, or None before the first step and after :meth:`restart`.
        dt: The step that ``previous`` was taken with (None: as yet none).
    """

    def __init__(self):
        self.previous: np.ndarray | None = None
        self.dt: float | None = None

    def increment(self, f: np.ndarray, dt: float) -> np.ndarray:
        """dt (3/2 f - 1/2 f^{n-1}) (forward Euler without a history; the variable-step
        weights if dt is not the step before); f becomes the history of the next step."""
        prev = f if self.previous is None else self.previous
        w = 1.0 if self.previous is None or self.dt in (None, dt) else dt / self.dt
        self.previous, self.dt = f, dt
        if w == 1.0:
            return dt * (1.5 * f - 0.5 * prev)
        return dt * ((1 + w / 2) * f - (w / 2) * prev)

    def restart(self) -> None:
        """Forget the history: the next step is forward Euler."""
        self.previous = self.dt = None
