"""Rigid-ring disks: collocation points, relocation across the sliding frame, AB2 centres.

Relocation (25), (26) by the zone of the original point x = (x, y):

- above (y > H): x' = ((x - Delta)*, y - H), the velocity seen there is U' = U - shear_rate H;
- below (y < 0): x' = ((x + Delta)*, y + H), U' = U + shear_rate H;
- left or right only: x' = (x*, y); otherwise x' = x.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fdsusp.model.ab2 import AB2
from fdsusp.model.frame import LeesEdwards
from fdsusp.model.shapes import Circle, default_count, shape_of

__all__ = ["Bodies", "Circle", "OverlapError", "default_points", "net_forces"]


def net_forces(mag: np.ndarray, e: np.ndarray) -> np.ndarray:
    """(N, 2) forces F_i = sum_j f_ij e_ij of the pair forces of
    :meth:`Bodies.pair_forces`."""
    return np.einsum("ij,ijc->ic", mag, e)


class OverlapError(RuntimeError):
    """Two bodies overlap (the scheme has no collision model)."""


def default_points(radius: float, h: float) -> int:
    """About one collocation point per element along the ring of a disk, a multiple of 4 and
    at least 8 (32, 64, 128 for r = 0.2 on h = 1/25, 1/50, 1/100; any shape:
    :func:`fdsusp.model.shapes.default_count` of its perimeter)."""
    return default_count(2 * np.pi * radius, h)


@dataclass
class Bodies:
    """Rigid bodies: their shapes, and the state that the scheme advances, owned here.

    Attributes:
        shapes: (N,) shape of each body (:mod:`fdsusp.model.shapes`; :class:`Circle` for a disk).
        centers: (N, 2) centres, kept inside the cell by relocation.
        points: (N,) collocation points per body.
        angles: (N,) orientations (radians, counter-clockwise from the flow direction x),
            advanced by AB2 from the spins.
        U: (N, 2) translational velocities; omega: (N,) spins (last solve, :meth:`take`).
        history: AB2 history of the centres: the velocities of the step before, in the frame
            of the current centre; spin_history: that of the orientations.
        forces: (N, 2) external forces on the bodies (zero: force-free, as in the paper;
            :meth:`push`).
    """

    shapes: list
    centers: np.ndarray
    points: np.ndarray
    angles: np.ndarray = None
    U: np.ndarray = None
    omega: np.ndarray = None
    forces: np.ndarray = None
    history: AB2 = field(default_factory=AB2)
    spin_history: AB2 = field(default_factory=AB2)
    _contacts: tuple | None = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        self.shapes = list(self.shapes)
        n = len(self.shapes)
        self.centers = np.array(self.centers, dtype=float).reshape(-1, 2)
        self.points = np.array(self.points, dtype=int).reshape(-1)
        self.angles = np.zeros(n) if self.angles is None else np.asarray(self.angles, float)
        self.U = np.zeros((n, 2)) if self.U is None else np.asarray(self.U, dtype=float)
        self.omega = np.zeros(n) if self.omega is None else np.asarray(self.omega, dtype=float)
        self.forces = np.zeros((n, 2)) if self.forces is None else np.asarray(self.forces, float)

    @classmethod
    def disks(cls, centers, radii, points, **state) -> Bodies:
        """Disks of the given radii: bodies whose shapes are :class:`Circle`."""
        radii = np.array(radii, dtype=float).reshape(-1)
        return cls([Circle(r) for r in radii], centers, points, **state)

    @classmethod
    def of(cls, records: list[dict], points, **state) -> Bodies:
        """Bodies of records ``{"shape": name, "center": [x, y], ..., "angle": phi}``
        (:func:`fdsusp.model.shapes.shape_of`; angle 0 if not given)."""
        return cls([shape_of(r) for r in records], np.array([r["center"] for r in records]),
                   points, angles=np.array([r.get("angle", 0.0) for r in records], float),
                   **state)

    @classmethod
    def none(cls) -> Bodies:
        """No bodies: a particle-free cell."""
        return cls([], np.zeros((0, 2)), np.zeros(0, dtype=int))

    def state(self) -> dict[str, np.ndarray]:
        """The arrays a checkpoint keeps: centres, angles, velocities and AB2 histories."""
        out = dict(centers=self.centers, angles=self.angles, U=self.U, omega=self.omega)
        if self.history.previous is not None:
            out.update(U_prev=self.history.previous, omega_prev=self.spin_history.previous)
        return out

    def restore(self, arrays: dict[str, np.ndarray]) -> None:
        """Take the arrays of :meth:`state` (a checkpoint's; empty without bodies)."""
        if not len(self):
            return
        self.centers, self.angles = arrays["centers"], arrays["angles"]
        self.take(arrays["U"], arrays["omega"])
        self.history.previous = arrays.get("U_prev")
        self.spin_history.previous = arrays.get("omega_prev")

    def take(self, U: np.ndarray, omega: np.ndarray) -> None:
        """Take the velocities and spins of a flow solve."""
        self.U, self.omega = np.asarray(U, dtype=float), np.asarray(omega, dtype=float)

    def push(self, forces: np.ndarray) -> None:
        """Set the external forces on the bodies (the right-hand side of their force rows)."""
        self.forces = np.asarray(forces, dtype=float).reshape(-1, 2)

    def restart(self) -> None:
        """Forget the AB2 histories (the next step is forward Euler)."""
        self.history.restart()
        self.spin_history.restart()

    def __len__(self) -> int:
        return len(self.shapes)

    @property
    def radii(self) -> np.ndarray:
        """(N,) radii of disks (the radius of each Circle)."""
        return np.array([s.radius for s in self.shapes], dtype=float)

    def outlines(self, count: int = 256) -> np.ndarray:
        """(N, count, 2) outlines of the bodies relative to their centres (pictures)."""
        return np.array([s.outline(a, count) for s, a in zip(self.shapes, self.angles)])

    @property
    def reach(self) -> np.ndarray:
        """(N,) largest distance of each body's points from its centre."""
        return np.array([s.reach for s in self.shapes], dtype=float)

    def ring(self, i: int) -> np.ndarray:
        """(M, 2) original (unrelocated) collocation points of body i."""
        return self.shapes[i].boundary(self.centers[i], self.angles[i], self.points[i])

    def points_in_cell(self, frame: LeesEdwards):
        """All collocation points relocated into the cell by (25), and their disk numbers."""
        x = np.concatenate([self.ring(i) for i in range(len(self))])
        return frame.relocate(x)[0], np.repeat(np.arange(len(self)), self.points)

    def contacts(self, frame: LeesEdwards) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Smallest signed surface gap of every pair over its periodic and Lees-Edwards
        images (:meth:`fdsusp.model.shapes.Shape.contact`), as an (N, N) array (inf on the
        diagonal), the (N, N, 2) unit normals from j to i at it, and the (N, N, 2)
        separations X_i - X_j' of the centres from that image j' of j.

        Pairs of disks are done at once over the candidate images (the same numbers as one
        pair at a time: the first image of least gap), the others pair by pair; the result
        is kept until the bodies or the frame move (the repulsion and the overlap check of a
        step ask for the same)."""
        key = (self.centers.tobytes(), self.angles.tobytes(), frame.L, frame.H, frame.shift)
        if self._contacts is not None and self._contacts[0] == key:
            return self._contacts[1]
        n = len(self)
        g, e, s = np.full((n, n), np.inf), np.zeros((n, n, 2)), np.zeros((n, n, 2))
        disk = np.array([isinstance(sh, Circle) for sh in self.shapes], dtype=bool)
        both = disk[:, None] & disk[None, :] & ~np.eye(n, dtype=bool)
        if both.any():
            r = np.array([sh.radius if d else 0.0 for sh, d in zip(self.shapes, disk)])
            cand = np.stack(frame.candidates(self.centers[:, None, :]
                                             - self.centers[None, :, :]))   # (9, N, N, 2)
            dist = np.hypot(cand[..., 0], cand[..., 1])
            gaps = dist - (r[:, None] + r[None, :])
            k = np.argmin(gaps, axis=0)[None]                # the first image of least gap
            best = np.take_along_axis(gaps, k, 0)[0]
            sep = np.take_along_axis(cand, k[..., None], 0)[0]
            d = np.take_along_axis(dist, k, 0)[0]
            with np.errstate(invalid="ignore", divide="ignore"):
                normal = np.where((d > 0)[..., None], sep / d[..., None], [1.0, 0.0])
            g[both], e[both], s[both] = best[both], normal[both], sep[both]
        for i in range(n):
            for j in range(n):
                if i != j and not both[i, j]:
                    g[i, j], e[i, j], s[i, j] = self._contact(i, j, frame)
        self._contacts = (key, (g, e, s))
        return g, e, s

    def _contact(self, i: int, j: int,
                 frame: LeesEdwards) -> tuple[float, np.ndarray, np.ndarray]:
        """The smallest signed gap of bodies i and j over the images of j, the unit normal
        from j to i at it, and the separation of the centres from that image."""
        g, e, sep = np.inf, np.zeros(2), np.zeros(2)
        reach = self.shapes[i].reach + self.shapes[j].reach
        for s in frame.candidates(self.centers[i] - self.centers[j]):
            if np.hypot(*s) - reach < g:
                gap, normal = self.shapes[i].contact(s, self.angles[i], self.shapes[j],
                                                     self.angles[j])
                if gap < g:
                    g, e, sep = gap, normal, s
        return g, e, sep

    def gaps_to(self, i: int, frame: LeesEdwards) -> np.ndarray:
        """(N,) gaps of body i to every body (as a row of :meth:`gaps`; inf at i)."""
        return np.array([self._contact(i, j, frame)[0] if j != i else np.inf
                         for j in range(len(self))])

    def gaps(self, frame: LeesEdwards) -> np.ndarray:
        """Smallest signed surface gap of every pair over its periodic and Lees-Edwards
        images, as an (N, N) array (inf on the diagonal; :meth:`contacts`)."""
        return self.contacts(frame)[0]

    def pair_forces(self, frame: LeesEdwards, strength: float,
                    reach: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The short-range repulsion pair by pair: F_ij = f_ij e_ij on i from the nearest
        image j' of j, f_ij = strength (1 - gap_ij/reach)^2 for the gaps below ``reach``
        (zero otherwise), e_ij the unit normal from j to i at the gap (along the line of
        centres for disks).

        Returns:
            (N, N) magnitudes f_ij, (N, N, 2) directions e_ij and (N, N, 2) separations
            r_ij = X_i - X_j' of the centres (f_ji = f_ij, e_ji = -e_ij, r_ji = -r_ij).
        """
        n = len(self)
        if strength == 0 or reach == 0 or n < 2:
            return np.zeros((n, n)), np.zeros((n, n, 2)), np.zeros((n, n, 2))
        gap, e, r = self.contacts(frame)
        mag = np.where(gap < reach, strength * (1 - np.clip(gap, 0, None) / reach) ** 2, 0.0)
        return mag, e, r

    def repulsion(self, frame: LeesEdwards, strength: float, reach: float) -> np.ndarray:
        """(N, 2) short-range repulsive forces F_i = sum_j f_ij e_ij (:meth:`pair_forces`);
        zero when strength or reach is zero."""
        return net_forces(*self.pair_forces(frame, strength, reach)[:2])

    def inside(self, x: np.ndarray, frame: LeesEdwards) -> np.ndarray:
        """Mask of the points x (rows) inside a body or one of its images."""
        x = np.atleast_2d(x)[:, :2]
        hit = np.zeros(len(x), dtype=bool)
        for shape, c, a in zip(self.shapes, self.centers, self.angles):
            hit |= shape.contains(x, c, a, frame)
        return hit

    def advance(self, dt: float, frame: LeesEdwards) -> None:
        """Move the centres by AB2 (42) (forward Euler the first time) and relocate them by
        (25) in ``frame`` (the shift of the new step, the rate of this one); a relocated
        centre carries its velocity history by (26), (45)."""
        X = self.centers + self.history.increment(self.U, dt)
        self.angles = self.angles + self.spin_history.increment(self.omega, dt)
        self.centers, zone = frame.relocate(X)
        # U^n becomes the history of the next step, seen from the relocated centre
        self.history.previous = self.U - frame.velocity_jump(zone)
