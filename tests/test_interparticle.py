"""The bulk stress with forces between the bodies (the repulsion): the same whichever image
represents a body, continuous as bodies cross the sides, and its direct part Batchelor's
-(1/A) sum over pairs F_ij r_ij^T (docs/model.md, Bulk stress)."""

import numpy as np
import pytest

import fdsusp

pytestmark = pytest.mark.mpi      # the pair sums and the multipliers over ranks

STRESS = ("sigma11", "sigma22", "sigma12", "sigma12_h", "N1", "eta_r")
PARTS = [f"{k}_{part}" for part in ("hyd", "direct") for k in ("sigma11", "sigma22", "sigma12")]
#: The repulsion of the tests: F0 = 10 below a gap of 0.05.
F0, RANGE = 10.0, 0.05


def run(disks, folder, n=20, strain=0.01, dt=0.01, repulsion=F0, first=False):
    """The rows of a Newtonian run of the disks [x, y, r] with the repulsion, to the strain
    (first: the row of the first solve alone)."""
    P = fdsusp.Parameters.of(n=n, dt=dt, strain=strain, newtonian=True, disks=disks,
                             repulsion=repulsion, repulsion_range=RANGE, output=str(folder),
                             allow_large_dt=True)
    sim = fdsusp.Simulation(P)
    rows = [sim.solve()]
    while not first and sim.step < P.steps:
        rows.append(sim.next_step())
    sim.close()
    return rows


def first_row(disks, folder, n=20):
    """The time-series row of the first solve of the disks with the repulsion."""
    return run(disks, folder, n, first=True)[0]


def translated(disks, dx, dy=0.0):
    """The disks moved by (dx, dy), centres back into the unit cell."""
    return [[(x + dx) % 1.0, (y + dy) % 1.0, r] for x, y, r in disks]


def test_direct_part_of_a_pair(tmp_path):
    """Two disks of radius 0.1 whose gap 0.02 lies across x = 0: the direct part is
    -(1/A) F r^T with F = F0 (1 - 0.02/0.05)^2 = 3.6 along the line of centres, r = 0.22."""
    row = first_row([[0.89, 0.5, 0.1], [0.11, 0.5, 0.1]], tmp_path)
    f, r = F0 * (1 - 0.02 / RANGE) ** 2, 0.22
    assert abs(row["sigma11_direct"] + f * r) < 1e-12
    assert abs(row["sigma22_direct"]) < 1e-12 and abs(row["sigma12_direct"]) < 1e-12
    for k in ("sigma11", "sigma22", "sigma12"):
        assert abs(row[k] - row[f"{k}_hyd"] - row[f"{k}_direct"]) < 1e-12


@pytest.mark.parametrize("disks, shift", [
    # a repelling pair astride x = 0, and the same pair by half the cell: inside it
    ([[0.89, 0.5, 0.1], [0.11, 0.5, 0.1]], (0.5, 0.0)),
    # a cluster of four astride x = 0, two pairs repelling across it
    ([[0.93, 0.36, 0.09], [0.13, 0.34, 0.1], [0.02, 0.56, 0.08], [0.2, 0.55, 0.07]],
     (0.5, 0.0)),
])
def test_translation_by_half_the_cell(disks, shift, tmp_path):
    """A translation along x by half the cell maps the mesh and every tie onto themselves: it
    changes no column of the stress, nor the spins. (Not so along y: the mortar sits at
    y = 0, H; along x bodies astride the sliding sides too, tests/test_seam.py.)"""
    a = first_row(disks, tmp_path / "a")
    b = first_row(translated(disks, *shift), tmp_path / "b")
    assert abs(a["sigma11_direct"]) > 0.1              # the bodies do repel each other
    # the relocated points differ by round-off (x - L against x), which the saddle's
    # condition amplifies: 1e-14 for the pair, 1e-9 for the cluster (before: 0.1-4)
    scale = max(abs(a[k]) for k in STRESS)
    for k in (*STRESS, *PARTS):
        assert abs(a[k] - b[k]) < 1e-8 * scale, k
    for i in range(len(disks)):
        assert abs(a[f"omega_{i}"] - b[f"omega_{i}"]) < 1e-8


@pytest.mark.parametrize("pair, move", [
    ([[0.4, 0.89, 0.1], [0.4, 0.11, 0.1]], (0.0, 0.5)),      # astride y = 0
    ([[0.93, 0.06, 0.09], [0.13, 0.04, 0.1]], (0.5, 0.5)),   # astride x = 0 and y = 0
])
def test_pair_astride_the_sliding_sides(pair, move, tmp_path):
    """A repelling pair astride the sliding sides, and the same pair moved into the middle
    of the cell (a Lees-Edwards translation): the stress differs by a discretisation error
    that falls with h (n = 16, 32). Before the direct part and the image correction they
    differed by |F| H / A (0.4-0.8 here) at every n."""
    rows = {(name, n): first_row(disks, tmp_path / f"{name}{n}", n=n)
            for n in (16, 32) for name, disks in (("astride", pair),
                                                  ("inside", translated(pair, *move)))}
    direct = max(abs(rows["astride", 16][f"{k}_direct"]) for k in ("sigma11", "sigma22"))
    assert direct > 0.1                                  # the pair repels
    for k in ("sigma11", "sigma22", "sigma12", "N1"):
        d16, d32 = (abs(rows["astride", n][k] - rows["inside", n][k]) for n in (16, 32))
        assert d16 < 0.5 * direct and d32 < 0.5 * d16 + 1e-3 * direct, k


@pytest.mark.parametrize("pair, wraps", [
    ([[0.97, 0.8, 0.1], [0.97, 0.58, 0.1]], "x"),        # both centres across x = L
    ([[0.5, 0.999, 0.1], [0.5, 0.779, 0.1]], "y"),       # one across the sliding side
])
def test_continuous_across_crossings(pair, wraps, tmp_path):
    """A repelling pair moves a centre across a side: the stress changes at the steps where a
    centre wraps no more than at the others (before the fix it jumped there by |F| L / A)."""
    rows = run(pair, tmp_path, 16, 0.8, 0.02, repulsion=1.0 if wraps == "x" else F0)
    c = np.array([[r[f"{wraps}_0"], r[f"{wraps}_1"]] for r in rows])
    at = np.flatnonzero((np.abs(np.diff(c, axis=0)) > 0.5).any(axis=1)) + 1
    assert len(at) >= {"x": 2, "y": 1}[wraps], at
    assert (np.abs([rows[k]["sigma22_direct"] for k in at]) > 0.01).all()   # repelling
    others = np.setdiff1d(np.arange(1, len(rows)), at)
    for k in ("sigma11", "sigma22", "sigma12", "sigma22_hyd"):
        d = np.abs(np.diff([r[k] for r in rows]))
        assert d[at - 1].max() <= 2 * d[others - 1].max() + 1e-12, k
