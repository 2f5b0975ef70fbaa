"""The configuration generator: exact area fraction, no overlaps (images included)."""

import itertools

import numpy as np
import pytest

from fdsusp.configurations import random_disks


def brute_gaps(disks, L=1.0, H=1.0):
    """Smallest surface gap of every pair over a 5 x 5 block of periodic images (the cell
    is not sheared at the start, so the Lees-Edwards images are the periodic ones)."""
    d = np.array(disks)
    out = np.inf
    for i, j in itertools.combinations(range(len(d)), 2):
        for k, m in itertools.product(range(-2, 3), repeat=2):
            dist = np.hypot(d[i, 0] - d[j, 0] - k * L, d[i, 1] - d[j, 1] - m * H)
            out = min(out, dist - d[i, 2] - d[j, 2])
    return out


@pytest.mark.parametrize("ratios", [None, [1.4, 1.2, 1.0, 1.0, 0.8, 0.7]])
@pytest.mark.parametrize("seed", [0, 1, 7])
def test_random_disks(ratios, seed):
    phi, gap = 0.296, 0.02
    disks = random_disks(6, phi, ratios=ratios, min_gap=gap, seed=seed)
    r = np.array(disks)[:, 2]
    assert abs(np.pi * np.sum(r**2) - phi) < 1e-12
    if ratios is not None:
        assert np.allclose(r / r[-1], np.array(ratios) / ratios[-1], rtol=1e-14)
    assert brute_gaps(disks) >= gap - 1e-14
    assert all(0 <= x < 1 and 0 <= y < 1 for x, y, _ in disks)
    assert random_disks(6, phi, ratios=ratios, min_gap=gap, seed=seed) == disks   # seeded


def test_random_disks_refuses():
    with pytest.raises(ValueError, match="phi"):
        random_disks(6, 0.8)
    with pytest.raises(ValueError, match="ratios"):
        random_disks(3, 0.2, ratios=[1, 2])
    with pytest.raises(ValueError, match="no room"):
        random_disks(30, 0.7, min_gap=0.05, tries=50)
