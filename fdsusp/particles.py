"""Rigid-ring disks: collocation points, relocation across the sliding frame, AB2 centres.

Relocation (25), (26) by the zone of the original point x = (x, y):

- above (y > H): x' = ((x - Delta)*, y - H), the velocity seen there is U' = U - shear_rate H;
- below (y < 0): x' = ((x + Delta)*, y + H), U' = U + shear_rate H;
- left or right only: x' = (x*, y); otherwise x' = x.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fdsusp.overlap import wrap

__all__ = ["Disks", "OverlapError", "default_points", "relocate"]


class OverlapError(RuntimeError):
    """Two disks overlap (the scheme has no collision model)."""


def default_points(radius: float, h: float) -> int:
    """About one collocation point per element along the ring, a multiple of 4 and at least 8
    (32, 64, 128 for r = 0.2 on h = 1/25, 1/50, 1/100)."""
    return max(8, int(4 * np.ceil(2 * np.pi * radius / (4 * h))))


def relocate(x: np.ndarray, shift: float, L: float, H: float):
    """Relocate points (rows of x) into the cell by (25).

    Returns:
        (x', zone): relocated points and, per point, +1 above, -1 below, 0 otherwise. A point
        in the upper zone sees the fluid velocity of the cell plus zone * shear_rate * H.
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    zone = np.where(x[:, 1] > H, 1, np.where(x[:, 1] < 0, -1, 0))
    out = np.empty_like(x)
    out[:, 0] = wrap(x[:, 0] - zone * shift, L)
    out[:, 1] = x[:, 1] - zone * H
    return out, zone


@dataclass
class Disks:
    """Disks with centres, radii and collocation point counts, and their rigid motion.

    Attributes:
        centers: (N, 2) centres, kept inside the cell by relocation.
        radii: (N,) radii.
        points: (N,) collocation points per disk.
        U: (N, 2) translational velocities; omega: (N,) spins (last solve).
        U_prev: (N, 2) velocities of the step before, in the frame of the current centre.
        forces: (N, 2) external forces on the disks (zero: force-free, as in the paper).
    """

    centers: np.ndarray
    radii: np.ndarray
    points: np.ndarray
    U: np.ndarray = None
    omega: np.ndarray = None
    U_prev: np.ndarray | None = None
    forces: np.ndarray = None

    def __post_init__(self):
        self.centers = np.array(self.centers, dtype=float).reshape(-1, 2)
        self.radii = np.array(self.radii, dtype=float).reshape(-1)
        self.points = np.array(self.points, dtype=int).reshape(-1)
        n = len(self.radii)
        self.U = np.zeros((n, 2)) if self.U is None else np.asarray(self.U, dtype=float)
        self.omega = np.zeros(n) if self.omega is None else np.asarray(self.omega, dtype=float)
        self.forces = np.zeros((n, 2)) if self.forces is None else np.asarray(self.forces, float)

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

    def points_in_cell(self, shift: float, L: float, H: float):
        """All collocation points relocated into the cell by (25), and their disk numbers."""
        x = np.concatenate([self.ring(i) for i in range(len(self))])
        return relocate(x, shift, L, H)[0], np.repeat(np.arange(len(self)), self.points)

    def separations(self, shift: float, L: float, H: float) -> np.ndarray:
        """(N, N, 2) vectors X_i - X_j' to the nearest periodic or Lees-Edwards image j' of
        every other disk (zero on the diagonal)."""
        n = len(self)
        sep = np.zeros((n, n, 2))
        for i in range(n):
            for j in range(n):
                if i == j:
                    continue
                best = None
                for m in (-1, 0, 1):          # row of images: shifted by m Delta
                    dx = self.centers[i] - self.centers[j] - [m * shift, m * H]
                    dx[0] -= L * np.round(dx[0] / L)
                    if best is None or np.hypot(*dx) < np.hypot(*best):
                        best = dx
                sep[i, j] = best
        return sep

    def gaps(self, shift: float, L: float, H: float) -> np.ndarray:
        """Smallest surface gap of every pair over its periodic and Lees-Edwards images,
        as an (N, N) array (inf on the diagonal)."""
        g = np.hypot(*np.moveaxis(self.separations(shift, L, H), -1, 0))
        g -= self.radii[:, None] + self.radii[None, :]
        np.fill_diagonal(g, np.inf)
        return g

    def repulsion(self, shift: float, L: float, H: float, strength: float,
                  reach: float) -> np.ndarray:
        """(N, 2) short-range repulsive forces F_i = sum_j strength (1 - gap_ij/reach)^2 e_ij
        over the pairs (nearest images) closer than ``reach``, e_ij the unit vector from j to
        i; zero when strength or reach is zero."""
        F = np.zeros((len(self), 2))
        if strength == 0 or reach == 0 or len(self) < 2:
            return F
        sep = self.separations(shift, L, H)
        dist = np.hypot(sep[..., 0], sep[..., 1])
        gap = dist - self.radii[:, None] - self.radii[None, :]
        near = (gap < reach) & ~np.eye(len(self), dtype=bool)
        mag = np.where(near, strength * (1 - np.clip(gap, 0, None) / reach) ** 2, 0.0)
        return np.einsum("ij,ijc->ic", mag / np.where(dist > 0, dist, 1.0), sep)

    def inside(self, x: np.ndarray, shift: float, L: float, H: float) -> np.ndarray:
        """Mask of the points x (rows) inside a disk or one of its images."""
        x = np.atleast_2d(x)[:, :2]
        hit = np.zeros(len(x), dtype=bool)
        for c, r in zip(self.centers, self.radii):
            for m in (-1, 0, 1):
                d = x - (c + [m * shift, m * H])
                d[:, 0] -= L * np.round(d[:, 0] / L)
                hit |= np.hypot(d[:, 0], d[:, 1]) < r
        return hit

    def advance(self, dt: float, shift: float, shear_rate: float, L: float, H: float) -> None:
        """Move the centres by AB2 (42) (forward Euler the first time) and relocate them by
        (25); a relocated centre carries its velocity history by (26), (45)."""
        prev = self.U if self.U_prev is None else self.U_prev
        X = self.centers + dt * (1.5 * self.U - 0.5 * prev)
        self.centers, zone = relocate(X, shift, L, H)
        # U^n becomes the history of the next step, seen from the relocated centre
        self.U_prev = self.U - (zone * shear_rate * H)[:, None] * [1.0, 0.0]
