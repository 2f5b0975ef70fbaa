"""Shear protocols: the imposed rate shear_rate(t) and the strain int_0^t shear_rate, whose
H-multiple is the Lees-Edwards offset Delta(t) (1) (exact integrals, not sums of steps).

- ``steady``: start-up of steady shear, rate0 from t = 0;
- ``reversal``: rate0 until t_r, then -rate0;
- ``oscillatory``: rate0 cos(omega t).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["PROTOCOLS", "Shear"]

PROTOCOLS = ("steady", "reversal", "oscillatory")


@dataclass(frozen=True)
class Shear:
    """An imposed shear history.

    Attributes:
        rate0: The nominal rate (the steady rate, or the amplitude).
        protocol: One of :data:`PROTOCOLS`.
        reverse_at: Time t_r of the reversal.
        frequency: Angular frequency omega of the oscillation.
    """

    rate0: float
    protocol: str = "steady"
    reverse_at: float = math.inf
    frequency: float = 1.0

    def rate(self, t: float) -> float:
        """shear_rate(t)."""
        if self.protocol == "reversal":
            return self.rate0 if t < self.reverse_at else -self.rate0
        if self.protocol == "oscillatory":
            return self.rate0 * math.cos(self.frequency * t)
        return self.rate0

    def jumps(self, t0: float, t1: float) -> bool:
        """Whether the rate jumps in (t0, t1] (AB2 then restarts with a forward Euler step,
        so that it does not extrapolate across the jump)."""
        return self.protocol == "reversal" and t0 < self.reverse_at <= t1

    def strain(self, t: float) -> float:
        """int_0^t shear_rate(s) ds."""
        if self.protocol == "reversal":
            return self.rate0 * (t if t < self.reverse_at else 2 * self.reverse_at - t)
        if self.protocol == "oscillatory":
            return self.rate0 * math.sin(self.frequency * t) / self.frequency
        return self.rate0 * t
