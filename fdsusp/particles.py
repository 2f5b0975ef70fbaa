"""Rigid-ring disks: collocation points, relocation across the sliding frame, AB2 centres.

Relocation (25), (26) by the zone of the original point x = (x, y):

- above (y > H): x' = ((x - Delta)*, y - H), the velocity seen there is U' = U - shear_rate H;
- below (y < 0): x' = ((x + Delta)*, y + H), U' = U + shear_rate H;
- left or right only: x' = (x*, y); otherwise x' = x.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fdsusp.ab2 import AB2
from fdsusp.frame import LeesEdwards

__all__ = ["Disks", "OverlapError", "default_points"]


class OverlapError(RuntimeError):
    """Two disks overlap (the scheme has no collision model)."""


def default_points(radius: float, h: float) -> int:
    """About one collocation point per element along the ring, a multiple of 4 and at least 8
    (32, 64, 128 for r = 0.2 on h = 1/25, 1/50, 1/100)."""
    return max(8, int(4 * np.ceil(2 * np.pi * radius / (4 * h))))


@dataclass
class Disks:
    """Disks with centres, radii and collocation point counts, and their rigid motion.

    Attributes:
        centers: (N, 2) centres, kept inside the cell by relocation.
        radii: (N,) radii.
        points: (N,) collocation points per disk.
        U: (N, 2) translational velocities; omega: (N,) spins (last solve, :meth:`take`).
        history: AB2 history of the centres: the velocities of the step before, in the frame
            of the current centre.
        forces: (N, 2) external forces on the disks (zero: force-free, as in the paper;
            :meth:`push`).
    """

    centers: np.ndarray
    radii: np.ndarray
    points: np.ndarray
    U: np.ndarray = None
    omega: np.ndarray = None
    forces: np.ndarray = None
    history: AB2 = field(default_factory=AB2)

    def __post_init__(self):
        self.centers = np.array(self.centers, dtype=float).reshape(-1, 2)
        self.radii = np.array(self.radii, dtype=float).reshape(-1)
        self.points = np.array(self.points, dtype=int).reshape(-1)
        n = len(self.radii)
        self.U = np.zeros((n, 2)) if self.U is None else np.asarray(self.U, dtype=float)
        self.omega = np.zeros(n) if self.omega is None else np.asarray(self.omega, dtype=float)
        self.forces = np.zeros((n, 2)) if self.forces is None else np.asarray(self.forces, float)

    def take(self, U: np.ndarray, omega: np.ndarray) -> None:
        """Take the velocities and spins of a flow solve."""
        self.U, self.omega = np.asarray(U, dtype=float), np.asarray(omega, dtype=float)

    def push(self, forces: np.ndarray) -> None:
        """Set the external forces on the disks (the right-hand side of their force rows)."""
        self.forces = np.asarray(forces, dtype=float).reshape(-1, 2)

    def __len__(self) -> int:
        return len(self.radii)

    @property
    def area_fraction(self) -> float:
        return float(np.pi * np.sum(self.radii**2))

    def ring(self, i: int) -> np.ndarray:
        """(M, 2) original (unrelocated) collocation points of disk i, equally spaced from
        angle 0."""
        th = 2 * np.pi * np.arange(self.points[i]) / self.points[i]
        return self.centers[i] + self.radii[i] * np.column_stack([np.cos(th), np.sin(th)])

    def points_in_cell(self, frame: LeesEdwards):
        """All collocation points relocated into the cell by (25), and their disk numbers."""
        x = np.concatenate([self.ring(i) for i in range(len(self))])
        return frame.relocate(x)[0], np.repeat(np.arange(len(self)), self.points)

    def separations(self, frame: LeesEdwards) -> np.ndarray:
        """(N, N, 2) vectors X_i - X_j' to the nearest periodic or Lees-Edwards image j' of
        every other disk (zero on the diagonal)."""
        n = len(self)
        sep = np.zeros((n, n, 2))
        for i in range(n):
            for j in range(n):
                if i != j:
                    sep[i, j] = frame.nearest(self.centers[i] - self.centers[j])
        return sep

    def gaps(self, frame: LeesEdwards) -> np.ndarray:
        """Smallest surface gap of every pair over its periodic and Lees-Edwards images,
        as an (N, N) array (inf on the diagonal)."""
        g = np.hypot(*np.moveaxis(self.separations(frame), -1, 0))
        g -= self.radii[:, None] + self.radii[None, :]
        np.fill_diagonal(g, np.inf)
        return g

    def repulsion(self, frame: LeesEdwards, strength: float, reach: float) -> np.ndarray:
        """(N, 2) short-range repulsive forces F_i = sum_j strength (1 - gap_ij/reach)^2 e_ij
        over the pairs (nearest images) closer than ``reach``, e_ij the unit vector from j to
        i; zero when strength or reach is zero."""
        F = np.zeros((len(self), 2))
        if strength == 0 or reach == 0 or len(self) < 2:
            return F
        sep = self.separations(frame)
        dist = np.hypot(sep[..., 0], sep[..., 1])
        gap = dist - self.radii[:, None] - self.radii[None, :]
        near = (gap < reach) & ~np.eye(len(self), dtype=bool)
        mag = np.where(near, strength * (1 - np.clip(gap, 0, None) / reach) ** 2, 0.0)
        return np.einsum("ij,ijc->ic", mag / np.where(dist > 0, dist, 1.0), sep)

    def inside(self, x: np.ndarray, frame: LeesEdwards) -> np.ndarray:
        """Mask of the points x (rows) inside a disk or one of its images."""
        x = np.atleast_2d(x)[:, :2]
        hit = np.zeros(len(x), dtype=bool)
        for c, r in zip(self.centers, self.radii):
            hit |= frame.within(x, c, r)
        return hit

    def advance(self, dt: float, frame: LeesEdwards) -> None:
        """Move the centres by AB2 (42) (forward Euler the first time) and relocate them by
        (25) in ``frame`` (the shift of the new step, the rate of this one); a relocated
        centre carries its velocity history by (26), (45)."""
        X = self.centers + self.history.increment(self.U, dt)
        self.centers, zone = frame.relocate(X)
        # U^n becomes the history of the next step, seen from the relocated centre
        self.history.previous = self.U - frame.velocity_jump(zone)
