"""The configuration generator: exact area fraction, no overlaps (images included)."""

import itertools

import numpy as np
import pytest

from fdsusp.model.configurations import random_disks, random_ellipses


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
        random_disks(30, 0.7, ratios=np.linspace(1, 1.5, 30), min_gap=0.05, tries=50)


def test_random_disks_refused_beyond_jamming():
    """Equal disks grown by min_gap/2 to an area fraction past random sequential addition's
    jamming (0.547) are refused at once; by hand: 24 disks at phi = 0.5 have r = 0.08142, and
    grown by 0.01 they cover 0.5 (1 + 0.01/r)^2 = 0.630."""
    r = np.sqrt(0.5 / (24 * np.pi))
    with pytest.raises(ValueError, match=f"cover {0.5 * (1 + 0.01 / r) ** 2:.3g} of the cell"):
        random_disks(24, 0.5, min_gap=0.02)
    assert 0.5 * (1 + 0.001 / r) ** 2 < 0.547
    assert len(random_disks(24, 0.5, min_gap=0.002, seed=1)) == 24


def outline(e, count=1000):
    """Points of an ellipse record's boundary, sampled by hand."""
    t = np.linspace(0, 2 * np.pi, count, endpoint=False)
    (a, b), phi = e["axes"], e["angle"]
    x, y = a * np.cos(t), b * np.sin(t)
    return np.array(e["center"]) + np.c_[x * np.cos(phi) - y * np.sin(phi),
                                         x * np.sin(phi) + y * np.cos(phi)]


@pytest.mark.parametrize("seed", [0, 3])
def test_random_ellipses(seed):
    """Six ellipses a/b = 3 at phi = 0.3: the exact area fraction and aspect, every gap
    (between finely sampled outlines, 5 x 5 periodic images) at least min_gap, closer than
    circles about them would allow (the gap is the ellipses'), seeded; a given angle is kept."""
    phi, gap = 0.3, 0.01
    es = random_ellipses(6, phi, 3.0, min_gap=gap, seed=seed)
    ab = np.array([e["axes"] for e in es])
    assert abs(np.pi * np.sum(ab[:, 0] * ab[:, 1]) - phi) < 1e-12
    assert np.allclose(ab[:, 0] / ab[:, 1], 3.0, rtol=1e-14)
    rings = [outline(e) for e in es]
    least, reach = np.inf, np.inf
    for i, j in itertools.combinations(range(6), 2):
        for k, m in itertools.product(range(-2, 3), repeat=2):
            c = np.subtract(es[i]["center"], np.add(es[j]["center"], [k, m]))
            reach = min(reach, np.hypot(*c) - ab[i, 0] - ab[j, 0])
            if np.hypot(*c) - ab[i, 0] - ab[j, 0] < gap:      # else their circles are apart
                d = rings[i][:, None] - (rings[j] + [k, m])[None]
                least = min(least, np.sqrt((d**2).sum(axis=2)).min())
    assert least >= gap and reach < 0
    assert all(0 <= e["center"][0] < 1 and 0 <= e["center"][1] < 1 for e in es)
    assert random_ellipses(6, phi, 3.0, min_gap=gap, seed=seed) == es
    assert {e["angle"] for e in random_ellipses(3, 0.1, 2.0, angle=0.4, seed=seed)} == {0.4}


def test_random_ellipses_refuses():
    with pytest.raises(ValueError, match="aspect"):
        random_ellipses(3, 0.2, 0.5)
    with pytest.raises(ValueError, match="phi"):
        random_ellipses(3, 0.9, 2.0)
    with pytest.raises(ValueError, match="no room for ellipse"):
        random_ellipses(30, 0.6, 2.0, min_gap=0.05, tries=50)


@pytest.mark.parametrize("seed", range(6))
def test_contacts_of_disks_at_once_equal_pair_by_pair(seed):
    """The pair search of many disks (all pairs over the candidate images at once) gives the
    numbers of the one-pair-at-a-time search bit for bit (gaps, normals, separations), with
    a sheared frame, unequal radii and centres a little outside the cell; and its smallest
    gap is that of a brute search over a 7 x 7 block of Lees-Edwards images."""
    from fdsusp.model.bodies import Bodies
    from fdsusp.model.frame import LeesEdwards

    rng = np.random.default_rng(seed)
    n = 5 + 4 * seed
    d = np.array(random_disks(n, 0.3, rng.uniform(0.7, 1.3, n), 0.0, seed))
    d[:, :2] += rng.normal(0, 0.01, (n, 2))
    shift = rng.uniform(0, 1)
    frame = LeesEdwards(1.0, 1.0, shift)
    b = Bodies.disks(d[:, :2], d[:, 2], np.full(n, 16))
    g, e, s = b.contacts(frame)
    for i in range(n):
        for j in range(n):
            if i != j:
                got = b._contact(i, j, frame)
                assert g[i, j] == got[0] and (e[i, j] == got[1]).all() and (s[i, j] == got[2]).all()
    brute = min(np.hypot(d[i, 0] - d[j, 0] - k - m * shift, d[i, 1] - d[j, 1] - m)
                - d[i, 2] - d[j, 2] for i in range(n) for j in range(n) if i != j
                for k in range(-3, 4) for m in range(-3, 4))
    assert g[np.isfinite(g)].min() == pytest.approx(brute, abs=1e-14)
