"""The Lees-Edwards frame on its own (docs/model.md, Frame; Hwang et al. 2004, (25), (26), (45)),
and the balanced frame of a run (the velocity reference).

Every test checks fdsusp.model.frame against an independent oracle: exact rational arithmetic, hand
computed cases, a simple shear field or brute force over the images
(x + m Delta + k L, y + m H); the balanced frame against the point frame and Simpson's rule.
"""

import dataclasses
import math
import subprocess
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from fdsusp.model.frame import LeesEdwards, wrap
from fdsusp.parameters import Parameters
from fdsusp.run.simulation import Simulation

L, H = 3.0, 1.7  # a cell that is not square, so that L and H cannot be swapped unnoticed


def exact_mod(x, period: float) -> Fraction:
    """x (a float or Fraction) mod period in exact rational arithmetic, in [0, period)."""
    fx, fp = Fraction(x), Fraction(period)
    return fx - math.floor(fx / fp) * fp


def circular_distance(a: float, b: float, period: float) -> float:
    """The distance of a and b on a circle of length period."""
    d = abs(a - b) % period
    return min(d, period - d)


def image(c, frame: LeesEdwards, m: int, k: int) -> np.ndarray:
    """The centre of the image (m, k) of c: (x + m Delta + k L, y + m H)."""
    return np.array([c[0] + m * frame.shift + k * frame.L, c[1] + m * frame.H])


def frames(rng, n: int = 8):
    """n frames of the cell L x H with random shifts in [0, L) and rates."""
    return [LeesEdwards(L, H, rng.uniform(0, L), rng.uniform(-2, 2)) for _ in range(n)]


# wrap


def test_wrap_matches_exact_mod():
    """wrap agrees with exact rational a mod period, negative numbers included."""
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(-100, 100, 500), rng.uniform(-1e-3, 1e-3, 100)])
    for period in (L, H, 0.1):
        got = wrap(x, period)
        for xi, gi in zip(x, got):
            ref = float(exact_mod(float(xi), period))
            assert circular_distance(gi, ref, period) <= 4 * np.spacing(period)


@pytest.mark.parametrize("period", [L, H, 0.1, 2.0])
def test_wrap_stays_in_range(period):
    """wrap(x) is in [0, period), also for tiny negative x, whose mod rounds to period."""
    x = np.array([-1e-300, -5e-324, -1e-17, -np.spacing(period), -period, -7.5 * period,
                  1e-300, 123.456, -123.456])
    got = wrap(x, period)
    assert np.all(got >= 0) and np.all(got < period)


@pytest.mark.parametrize("period", [1.5, 2.0, 0.75])
def test_wrap_of_exact_multiples_is_zero(period):
    """An exact multiple k period, k negative, zero or positive, wraps to 0."""
    k = np.arange(-4, 5)
    assert np.all(wrap(k * period, period) == 0.0)


@pytest.mark.parametrize("period", [L, H, 0.1, 1.0])
def test_wrap_just_below_period_stays_below(period):
    """The largest float below period (and below multiples of it) wraps to less than period."""
    below = np.nextafter(period, 0.0)
    assert wrap(below, period) == below
    x = np.nextafter(np.array([2.0, 3.0, -1.0, -2.0]) * period, -np.inf)
    got = wrap(x, period)
    assert np.all(got >= 0) and np.all(got < period)


# offset and the frozen frame


def test_offset_matches_exact_mod():
    """offset(strain) = (H strain) mod L, against exact rational arithmetic."""
    frame = LeesEdwards(L, H)
    for strain in np.random.default_rng(2).uniform(-50, 50, 300):
        got = frame.offset(float(strain))
        ref = float(exact_mod(Fraction(H) * Fraction(float(strain)), L))
        assert 0 <= got < L
        assert circular_distance(got, ref, L) <= 1e-12 * (1 + abs(H * strain))


@pytest.mark.parametrize("strain, delta", [(5.5, 1.5), (-0.5, 1.5), (4.0, 0.0), (0.0, 0.0)])
def test_offset_hand_cases(strain, delta):
    """offset by hand in a 2 x 1 cell."""
    assert LeesEdwards(2.0, 1.0).offset(strain) == delta


def test_at_returns_new_frame_and_keeps_original():
    """at() returns another frame with the new values; the original is unchanged."""
    frame = LeesEdwards(L, H, 0.4, 1.3)
    moved = frame.at(shift=0.9)
    faster = frame.at(rate=-2.0)
    assert moved is not frame and faster is not frame
    assert (moved.L, moved.H, moved.shift, moved.rate) == (L, H, 0.9, 1.3)
    assert (faster.L, faster.H, faster.shift, faster.rate) == (L, H, 0.4, -2.0)
    assert frame.at(shift=0.0).shift == 0.0  # a zero is a value, not "unchanged"
    assert (frame.L, frame.H, frame.shift, frame.rate) == (L, H, 0.4, 1.3)


def test_frame_is_frozen():
    """Assigning to a frame raises, so frames can be shared."""
    frame = LeesEdwards(L, H, 0.4, 1.3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        frame.shift = 1.0


# relocate (25) and the velocity jump (26), (45)

HAND = LeesEdwards(4.0, 2.0, shift=1.0)


@pytest.mark.parametrize("x, moved, zone", [
    ((1.0, 2.5), (0.0, 0.5), 1),    # above: ((x - Delta)*, y - H)
    ((0.5, 2.5), (3.5, 0.5), 1),    # above, x - Delta < 0 wraps
    ((5.5, 2.5), (0.5, 0.5), 1),    # above and right of the cell
    ((1.0, -0.5), (2.0, 1.5), -1),  # below: ((x + Delta)*, y + H)
    ((3.5, -0.5), (0.5, 1.5), -1),  # below, x + Delta >= L wraps
    ((-0.5, -0.5), (0.5, 1.5), -1),  # below and left of the cell
    ((5.0, 1.0), (1.0, 1.0), 0),    # right only: (x*, y)
    ((-1.0, 1.0), (3.0, 1.0), 0),   # left only
    ((1.25, 0.75), (1.25, 0.75), 0),  # inside: unchanged
    ((2.0, 2.0), (2.0, 2.0), 0),    # on y = H: not above (y > H)
    ((2.0, 0.0), (2.0, 0.0), 0),    # on y = 0: not below (y < 0)
], ids=["above", "above-wraps", "above-right", "below", "below-wraps", "below-left", "right",
        "left", "inside", "top-edge", "bottom-edge"])
def test_relocate_hand_cases(x, moved, zone):
    """relocate by hand in a 4 x 2 cell with Delta = 1, one case per zone."""
    got, z = HAND.relocate(np.array([x]))
    np.testing.assert_allclose(got, [moved], rtol=0, atol=1e-14)
    assert z.tolist() == [zone]


def random_points(rng, n: int = 2000) -> np.ndarray:
    """Points in and around the cell: x in [-L, 2L), y in [-H, 2H)."""
    return np.column_stack([rng.uniform(-L, 2 * L, n), rng.uniform(-H, 2 * H, n)])


def test_relocated_point_maps_back_by_image_offset():
    """A relocated point x' is an image of the original: x = x' + (zone Delta + k L, zone H)."""
    rng = np.random.default_rng(3)
    for frame in frames(rng):
        x = random_points(rng)
        moved, zone = frame.relocate(x)
        assert np.array_equal(zone, np.where(x[:, 1] > H, 1, np.where(x[:, 1] < 0, -1, 0)))
        k = (x[:, 0] - moved[:, 0] - zone * frame.shift) / L
        np.testing.assert_allclose(k, np.round(k), rtol=0, atol=1e-12)
        np.testing.assert_allclose(x[:, 1], moved[:, 1] + zone * H, rtol=0, atol=1e-12)


def test_relocated_points_are_in_the_cell():
    """Relocated points of the rows m = -1, 0, 1 lie in [0, L) x [0, H]."""
    rng = np.random.default_rng(4)
    for frame in frames(rng):
        moved, _ = frame.relocate(random_points(rng))
        assert np.all((moved[:, 0] >= 0) & (moved[:, 0] < L))
        assert np.all((moved[:, 1] >= 0) & (moved[:, 1] <= H))


def test_jump_is_rate_times_height():
    """The row above moves at f_x = rate H."""
    assert LeesEdwards(L, H, 0.3, 0.7).jump == pytest.approx(0.7 * H)


def test_velocity_jump_signs_match_26():
    """f' = -velocity_jump: (-rate H, 0) above, (+rate H, 0) below, 0 otherwise (26)."""
    frame = LeesEdwards(4.0, 2.0, 1.0, 0.75)
    f = -frame.velocity_jump(np.array([1, -1, 0]))
    np.testing.assert_array_equal(f, [[-1.5, 0.0], [1.5, 0.0], [0.0, 0.0]])


def test_relocated_centre_velocity_matches_45():
    """A centre relocated across Gamma3 (Gamma1) carries U - rate H (U + rate H) (45)."""
    frame = LeesEdwards(4.0, 2.0, 1.0, 0.75)
    U = np.array([[0.3, -0.2], [0.3, -0.2], [0.3, -0.2]])
    got = U - frame.velocity_jump(np.array([1, -1, 0]))
    np.testing.assert_array_equal(got, [[-1.2, -0.2], [1.8, -0.2], [0.3, -0.2]])


def test_velocity_jump_matches_simple_shear():
    """Simple shear u = (rate (y - H/2), 0) satisfies u(x) = u(x') + velocity_jump(zone)."""
    rng = np.random.default_rng(5)
    for frame in frames(rng):
        x = random_points(rng)
        moved, zone = frame.relocate(x)

        def shear(p, rate=frame.rate):
            return np.column_stack([rate * (p[:, 1] - H / 2), np.zeros(len(p))])

        np.testing.assert_allclose(shear(x), shear(moved) + frame.velocity_jump(zone),
                                   rtol=0, atol=1e-12)


# nearest, within, images_near_cell against brute force over the images


def test_nearest_matches_brute_force():
    """nearest(d) is the shortest of d - (m Delta + k L, m H), m in {-1, 0, 1}, k in -2..2."""
    rng = np.random.default_rng(6)
    for frame in frames(rng):
        for d in np.column_stack([rng.uniform(-L, L, 300), rng.uniform(-H, H, 300)]):
            got = frame.nearest(d.copy())
            cand = [d - (image((0.0, 0.0), frame, m, k)) for m in (-1, 0, 1)
                    for k in range(-2, 3)]
            best = min(np.hypot(*c) for c in cand)
            assert np.hypot(*got) == pytest.approx(best, rel=1e-12, abs=1e-14)
            assert min(np.hypot(*(got - c)) for c in cand) < 1e-12  # got is one of them


def test_nearest_leaves_its_argument_alone():
    """nearest does not modify the separation it is given."""
    d = np.array([2.9, -1.6])
    LeesEdwards(L, H, 0.8).nearest(d)
    np.testing.assert_array_equal(d, [2.9, -1.6])


def test_within_matches_brute_force():
    """within(x, c, r) marks the points closer than r to an image of c, by brute force."""
    rng = np.random.default_rng(7)
    for frame in frames(rng):
        x = np.column_stack([rng.uniform(0, L, 2000), rng.uniform(0, H, 2000)])
        c = np.array([rng.uniform(0, L), rng.uniform(0, H)])
        r = rng.uniform(0.05, 0.9) * min(L, H)
        dist = np.min([np.hypot(*(x - image(c, frame, m, k)).T) for m in (-1, 0, 1)
                       for k in range(-2, 3)], axis=0)
        clear = np.abs(dist - r) > 1e-9  # leave out ties within rounding
        got = frame.within(x, c, r)
        assert np.array_equal(got[clear], (dist < r)[clear])
        assert got.any() and not got.all()


def reaches_cell(p: np.ndarray, r: float, width: float = L, height: float = H) -> bool:
    """Whether the disk (p, r) overlaps the open cell (0, width) x (0, height)."""
    q = np.clip(p, 0.0, [width, height])
    return np.hypot(*(p - q)) < r


def brute_images(c, frame: LeesEdwards, r: float) -> list[np.ndarray]:
    """The images, m in -2..2 and k in -4..4, of the disk (c, r) that reach into the cell."""
    return [p for m in range(-2, 3) for k in range(-4, 5)
            if reaches_cell(p := image(c, frame, m, k), r - 1e-9)]


def found(p: np.ndarray, images) -> bool:
    """Whether p is one of images."""
    return any(np.hypot(*(p - q)) < 1e-9 for q in images)


def test_images_near_cell_finds_every_image_reaching_the_cell():
    """Every image of the disk that reaches into the cell is returned (brute force)."""
    rng = np.random.default_rng(8)
    missed = []
    for frame in frames(rng, 40):
        for _ in range(50):
            c = np.array([rng.uniform(0, L), rng.uniform(0, H)])
            r = rng.uniform(0.05, 0.45) * min(L, H)
            got = frame.images_near_cell(c, r)
            missed += [(frame.shift, c, r, p) for p in brute_images(c, frame, r)
                       if not found(p, got)]
    assert not missed, f"{len(missed)} images missed, e.g. (shift, c, r, image) {missed[0]}"


@pytest.mark.parametrize("shift, c, p", [
    (0.9, (0.9, 0.1), (-0.2, 1.1)),   # row above: c + (Delta - 2 L, H)
    (0.1, (0.9, 0.9), (-0.2, -0.1)),  # row below: c + (-Delta - L, -H)
], ids=["above", "below"])
def test_images_near_cell_finds_corner_image(shift, c, p):
    """In a unit cell, a disk of radius 0.3 at c has an image p across the cell's left corner."""
    frame = LeesEdwards(1.0, 1.0, shift)
    p = np.array(p)
    assert reaches_cell(p, 0.3, 1.0, 1.0)  # the oracle agrees that p reaches the cell
    assert found(p, frame.images_near_cell(np.array(c), 0.3))


def test_images_near_cell_returns_distinct_images_whose_box_meets_the_cell():
    """Each returned centre is a distinct image of c whose bounding box meets the cell."""
    rng = np.random.default_rng(9)
    for frame in frames(rng, 20):
        for _ in range(50):
            c = np.array([rng.uniform(0, L), rng.uniform(0, H)])
            r = rng.uniform(0.05, 0.45) * min(L, H)
            got = frame.images_near_cell(c, r)
            assert found(c, got)  # the disk itself
            for i, p in enumerate(got):
                m = round((p[1] - c[1]) / H)
                k = (p[0] - c[0] - m * frame.shift) / L
                assert m in (-1, 0, 1) and abs(p[1] - c[1] - m * H) < 1e-12
                assert abs(k - round(k)) < 1e-12
                assert -r < p[0] < L + r and -r < p[1] < H + r
                assert not found(p, got[:i])


# the frame needs no DOLFINx


@pytest.mark.serial
def test_frame_imports_without_dolfinx(python):
    """import fdsusp.model.frame loads neither dolfinx nor petsc4py."""
    code = ("import sys, fdsusp.model.frame; "
            "print(' '.join(m for m in ('dolfinx', 'petsc4py') if m in sys.modules))")
    out = subprocess.run([python, "-c", code], capture_output=True, text=True, timeout=120,
                         cwd=Path(__file__).resolve().parent.parent)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"fdsusp.model.frame loads {out.stdout.strip()}"


# the balanced frame of a run (fdsusp.run.simulation.Simulation._balance)


def _side_means(sim, comm) -> np.ndarray:
    """(mean u over Gamma3 + mean u over Gamma1) / 2, each component, by Simpson's rule on
    the Q2 nodes of the two sides (exact for the Q2 trace), from the nodal values."""
    V = sim.flow.V
    nloc = V.dofmap.index_map.size_local
    x = V.tabulate_dof_coordinates()[:nloc, :2]
    u = sim.flow.u_h.x.array.reshape(-1, 2)[:nloc]
    x, u = np.vstack(comm.allgather(x)), np.vstack(comm.allgather(u))
    L, H = sim.params.numerics.L, sim.params.numerics.H
    total = np.zeros(2)
    for level in (0.0, H):
        on = np.flatnonzero(np.abs(x[:, 1] - level) < 1e-9)
        order = on[np.argsort(x[on, 0])]
        f, s = u[order], x[order, 0]
        assert len(s) % 2 == 1 and np.allclose(np.diff(s), s[1] - s[0])
        weights = np.ones(len(s))
        weights[1:-1:2], weights[2:-1:2] = 4.0, 2.0
        total += (s[1] - s[0]) / 3 * weights @ f / L
    return total / 2


@pytest.mark.mpi
def test_balanced_frame_is_a_galilean_shift_in_x_and_y(comm, tmp_path):
    """--frame balanced at the first solve (tau = 0): the flow is the point frame's plus a
    uniform c = (c_x, c_y), U shifted by the same c, the bulk stress and the spin the same;
    and in the balanced frame the mean of u over the sliding sides is zero, each component
    (Simpson's rule on the nodes, not the code's forms)."""
    rows, flows, sims = {}, {}, {}
    for frame in ("point", "balanced"):
        P = Parameters.of(n=8, dt=0.02, strain=0.02, we=0.5, frame=frame,
                          bodies=[{"shape": "ellipse", "center": [0.4, 0.2], "axes": [0.2, 0.1],
                                   "angle": 0.5}], output=str(tmp_path / frame))
        sims[frame] = sim = Simulation(P, comm)
        rows[frame] = sim.solve()
        flows[frame] = sim.flow.u_h.x.array.reshape(-1, 2).copy()
    p, b = rows["point"], rows["balanced"]
    c = np.array([b["u_0"] - p["u_0"], b["v_0"] - p["v_0"]])
    assert np.abs(c).min() > 1e-4                   # the ellipse near y = 0 moves the sides
    for k in ("eta_r", "sigma12", "N1", "omega_0"):
        assert abs(b[k] - p[k]) < 1e-12 * max(1, abs(p[k])), k
    assert np.abs(flows["balanced"] - flows["point"] - c).max() < 1e-12
    assert np.abs(_side_means(sims["point"], comm) + c).max() < 1e-12
    assert np.abs(_side_means(sims["balanced"], comm)).max() < 1e-12
    for sim in sims.values():
        sim.close()
