"""Seeded random configurations of non-overlapping disks at a given area fraction."""

from __future__ import annotations

import numpy as np

from fdsusp.frame import LeesEdwards
from fdsusp.particles import Bodies

__all__ = ["random_disks"]


def random_disks(count: int, phi: float, ratios=None, min_gap: float = 0.0, seed: int = 0,
                 L: float = 1.0, H: float = 1.0, tries: int = 100000) -> list[list[float]]:
    """Disks placed one by one at uniform random centres, each kept if its gaps to those
    already placed, periodic and Lees-Edwards images included (Delta = 0 at the start), are at
    least ``min_gap`` (random sequential addition, largest first).

    Args:
        count: Number of disks.
        phi: Area fraction sum(pi r^2) / (L H), in (0, pi/4).
        ratios: Relative radii (``count`` of them); None for equal radii. They are scaled so
            that the area fraction is ``phi`` exactly.
        min_gap: Smallest surface gap between any two disks.
        seed: Seed of the random generator (numpy's default_rng).
        L, H: Cell size.
        tries: Attempts per disk before giving up.

    Returns:
        [x, y, radius] per disk, as ``Parameters.disks`` takes them.

    Raises:
        ValueError: Bad arguments, or no room found for a disk in ``tries`` attempts.
    """
    if not (isinstance(count, int) and count >= 1):
        raise ValueError(f"count = {count} must be an integer >= 1")
    if not 0 < phi < np.pi / 4:
        raise ValueError(f"phi = {phi} must be in (0, pi/4)")
    w = np.ones(count) if ratios is None else np.asarray(ratios, dtype=float)
    if w.shape != (count,) or (w <= 0).any():
        raise ValueError(f"ratios = {ratios}: give {count} positive relative radii")
    radii = w * np.sqrt(phi * L * H / (np.pi * np.sum(w**2)))
    if 2 * radii.max() + min_gap >= min(L, H):
        raise ValueError(f"phi = {phi}: the largest disk (r = {radii.max():.4g}) does not fit "
                         f"its own images with min_gap = {min_gap}")
    rng = np.random.default_rng(seed)
    order = np.argsort(-radii, kind="stable")
    centers = np.zeros((count, 2))
    for k, i in enumerate(order):
        placed = order[:k]
        for _ in range(tries):
            c = rng.uniform([0.0, 0.0], [L, H])
            d = Bodies.disks(np.vstack([centers[placed], c]), np.append(radii[placed], radii[i]),
                      np.full(k + 1, 8))
            if k == 0 or d.gaps(LeesEdwards(L, H))[-1, :-1].min() >= min_gap:
                centers[i] = c
                break
        else:
            raise ValueError(f"no room for disk {k + 1} of {count} at phi = {phi} with "
                             f"min_gap = {min_gap} after {tries} tries; lower phi or min_gap, "
                             "or try another seed")
    return [[float(x), float(y), float(r)] for (x, y), r in zip(centers, radii)]
