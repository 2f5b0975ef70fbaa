"""Offscreen snapshots and movies (fdsusp.post.pictures) rendered headless: size, content, the
cell's outline, the scalar bar beside the cell, disks and their images, collocation points."""

import os
import subprocess
import sys
import textwrap

import matplotlib.image
import numpy as np
import pytest

pytestmark = pytest.mark.serial  # renders in a subprocess without DISPLAY

L, H, SHIFT = 1.5, 1.0, 0.3
SIZE = (600, 400)
# an interior disk, one crossing the right side, one crossing the bottom (its Lees-Edwards
# image enters at the top, at x + shift - L)
CENTERS = [[0.5, 0.55], [1.45, 0.3], [1.3, 0.05]]
RADII = [0.15, 0.12, 0.1]
POINTS = [[0.9, 0.8], [0.2, 0.15]]   # marked points, away from the disks
# an ellipse (semi-axes 0.3, 0.08, axis at 0.5 rad) crossing the left side, its outline by hand
ELLIPSE = (np.array([0.1, 0.6]), 0.3, 0.08, 0.5)

SCRIPT = textwrap.dedent("""
    import os, sys
    import numpy as np
    assert not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY")
    from fdsusp.post.pictures import snapshot
    L, H, shift, size, centers, radii, points, (c, a, b, phi) = {args}
    nx, ny = 45, 30
    x = (np.arange(nx) + 0.5) * L / nx
    y = (np.arange(ny) + 0.5) * H / ny
    X, Y = np.meshgrid(x, y)
    values = 1 + 0.5 * np.sin(2 * np.pi * X / L) * np.cos(2 * np.pi * Y / H)
    # -26 inside the first disk (drawn over, and left out of the colour scale)
    inner = (X - 0.5) ** 2 + (Y - 0.55) ** 2 < 0.12 ** 2
    snapshot(np.where(inner, -26.0, values), L, H, centers, radii, shift, "disks.png",
             size=size)
    # the field alone, on the colour scale of the fluid of disks.png: its range outside the
    # disks and their images, listed by hand
    images = [(0.5, 0.55, 0.15), (1.45, 0.3, 0.12), (1.45 - L, 0.3, 0.12), (1.3, 0.05, 0.1),
              (1.3 + shift - L, 0.05 + H, 0.1)]
    fluid = np.all([(X - a) ** 2 + (Y - b) ** 2 >= r * r for a, b, r in images], axis=0)
    clim = (values[fluid].min(), values[fluid].max())
    snapshot(values, L, H, np.zeros((0, 2)), [], shift, "field.png", size=size, clim=clim)
    snapshot(values, L, H, centers, radii, shift, "titled.png", size=(320, 240),
             clim=(0, 2), title="strain 1", cmap="magma")
    snapshot(values, L, H, centers, radii, shift, "points.png", size=size, points=points)
    snapshot(np.zeros((0, 0)), L, H, centers, radii, shift, "alone.png", size=size)
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    R = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    ring = (R @ np.array([a * np.cos(t), b * np.sin(t)])).T
    snapshot(values, L, H, np.array([c]), [a], shift, "ellipse.png", size=size,
             outlines=ring[None])
    # a movie of three uniform fields 1, 2, 3 (one colour scale: dark purple to yellow)
    from fdsusp.post.pictures import frames
    shots = [dict(values=np.full((3, 3), v), L=L, H=H, centers=centers, radii=radii,
                  shift=shift, title=f"frame {{v}}") for v in (1.0, 2.0, 3.0)]
    frames(shots, "movie.mp4", size=size)
    frames(shots, "last.png", size=size)        # a PNG of several shots: the last one
    import imageio.v3 as iio
    np.save("movie.npy", iio.imread("movie.mp4", index=None))
    frames(shots, "movie.gif", size=size)
    np.save("gif.npy", iio.imread("movie.gif", index=None))
    import dolfinx.fem  # VTK can't draw beside DOLFINx: snapshot() uses a fresh interpreter
    snapshot(values, L, H, centers, radii, shift, "after_dolfinx.png", size=size)
""")


@pytest.fixture(scope="module")
def pictures(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pictures")
    env = {k: v for k, v in os.environ.items()
           if k not in ("DISPLAY", "WAYLAND_DISPLAY", "VTK_DEFAULT_OPENGL_WINDOW")}
    c, a, b, phi = ELLIPSE
    args = repr((L, H, SHIFT, SIZE, CENTERS, RADII, POINTS, (list(c), a, b, phi)))
    run = subprocess.run([sys.executable, "-c", SCRIPT.format(args=args)], cwd=folder,
                         env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    images = {name: matplotlib.image.imread(folder / f"{name}.png")[..., :3]
              for name in ("disks", "field", "titled", "after_dolfinx", "points", "ellipse",
                           "alone", "last")}
    images["movie"] = np.load(folder / "movie.npy") / 255.0
    images["gif"] = np.load(folder / "gif.npy")[..., :3] / 255.0
    return images


def pixel(image, x, y):
    """The RGB (0..1) of the pixel over the point (x, y) of the cell (placed by layout)."""
    from fdsusp.post.pictures import layout

    h, w = image.shape[:2]
    x0, y0, scale = layout(L, H, w, h)
    return image[int(round(h - 1 - (y0 + y * scale))), int(round(x0 + x * scale))]


def dark_near(image, x, y, r=1):
    """A dark pixel within r pixels of the one over (x, y) (lines are drawn to the pixel)."""
    from fdsusp.post.pictures import layout

    h, w = image.shape[:2]
    x0, y0, scale = layout(L, H, w, h)
    j, i = int(round(h - 1 - (y0 + y * scale))), int(round(x0 + x * scale))
    return bool(image[j - r:j + r + 1, i - r:i + r + 1].max(axis=2).min() < 0.3)


def white(rgb):
    return bool(np.min(rgb) > 0.94)


def test_size_and_content(pictures):
    assert pictures["movie"].shape[:3] == (3, SIZE[1], SIZE[0])
    assert pictures["gif"].shape[:3] == (3, SIZE[1], SIZE[0])
    assert pictures["disks"].shape[:2] == (SIZE[1], SIZE[0])
    assert pictures["field"].shape[:2] == (SIZE[1], SIZE[0])
    assert pictures["titled"].shape[:2] == (240, 320)
    for image in pictures.values():
        assert np.std(image) > 0.05  # not blank


def test_after_dolfinx(pictures):
    assert np.abs(pictures["after_dolfinx"] - pictures["disks"]).max() < 0.01


@pytest.mark.parametrize("x, y", [
    (0.5, 0.55),   # interior disk
    (1.45, 0.3),   # the disk crossing the right side ...
    (0.03, 0.3),   # ... and its periodic image at the left
    (1.3, 0.08),   # the disk crossing the bottom ...
    (1.3 + SHIFT - L, 0.98),  # ... and its Lees-Edwards image at the top, x + shift - L
])
def test_disks_drawn_white(pictures, x, y):
    assert white(pixel(pictures["disks"], x, y))
    assert not white(pixel(pictures["field"], x, y))


@pytest.mark.parametrize("along, inside", [
    (0.8, True), (-0.8, True),                 # towards the tips, the one across x = 0 too
    (0.8j, False), (-0.8j, False),             # as far along the minor axis: outside
    (0.9j * 0.08 / 0.3, True)])                # inside, close to the side
def test_ellipse_drawn_by_its_outline(pictures, along, inside):
    """The ellipse is filled white inside its own outline, not inside the circle of its
    reach; the part across the left side comes back at the right (x + L)."""
    c, a, b, phi = ELLIPSE
    z = complex(*c) + along * a * np.exp(1j * phi)
    x, y = z.real % L, z.imag
    assert white(pixel(pictures["ellipse"], x, y)) == inside, (x, y)
    assert not white(pixel(pictures["field"], x, y))


def test_field_outside_disks(pictures):
    # away from the disks the field shows: the same colours with and without disks, the
    # colour scale of the picture with disks the range of the fluid outside them
    for x, y in [(0.2, 0.8), (1.0, 0.5), (0.9, 0.25)]:
        assert not white(pixel(pictures["disks"], x, y))
        assert np.allclose(pixel(pictures["disks"], x, y), pixel(pictures["field"], x, y),
                           atol=0.02)
    # viridis, the right way up: the minimum 0.5 (dark purple) at (L/4, H/2), the maximum 1.5
    # (yellow) at (3L/4, H/2)
    low = pixel(pictures["field"], L / 4, H / 2)
    high = pixel(pictures["field"], 3 * L / 4, H / 2)
    assert high[0] > 0.8 and high[2] < 0.3
    assert low[0] < 0.4 and low[1] < 0.2


def test_outline_bar_and_points(pictures):
    """The cell's outline is black, the scalar bar lies right of the cell (outside it), the
    marked points are black dots and the margins are white."""
    image = pictures["field"]
    for x, y in [(0.0, 0.5), (L, 0.5), (0.7, 0.0), (0.7, H)]:       # on the outline
        assert dark_near(image, x, y), (x, y)
    for x, y in [(-0.03, 0.5), (0.7, -0.03), (0.7, H + 0.03)]:      # just outside it
        assert white(pixel(image, x, y)), (x, y)
    # the bar: a column right of the cell runs from dark (bottom) to yellow (top)
    from fdsusp.post.pictures import layout

    h, w = image.shape[:2]
    x0, y0, scale = layout(L, H, w, h)
    right = int(x0 + L * scale) + 8
    colourful = [i for i in range(right, w) if np.ptp(image[h // 2, i]) > 0.3]
    assert colourful, "no scalar bar right of the cell"
    column = image[:, colourful[len(colourful) // 2]]
    rows = [j for j in range(h) if np.ptp(column[j]) > 0.3]
    top, bottom = column[rows[2]], column[rows[-3]]
    assert top[0] > 0.8 and top[2] < 0.3            # yellow on top: the maximum
    assert bottom[0] < 0.4 and bottom[1] < 0.2      # dark purple below: the minimum
    for x, y in POINTS:
        assert dark_near(pictures["points"], x, y), (x, y)
        assert np.min(pixel(pictures["field"], x, y)) > 0.05       # not dark without them


def test_last_of_several_shots(pictures):
    """A PNG of several shots is the last one drawn whole: its disks white, the cell's outline
    dark (drawn after other shots, the bodies and the outline had been lost)."""
    image = pictures["last"]
    for x, y in CENTERS[:1]:
        assert white(pixel(image, x, y))
    for x, y in [(0.0, 0.5), (L, 0.5)]:
        assert dark_near(image, x, y), (x, y)
    assert not white(pixel(image, 0.2, 0.8))


def test_bodies_alone(pictures):
    """No field (a Newtonian fluid, values (0, 0)): the disks' outlines and the cell's are
    drawn as with one, the cell white elsewhere, and no scalar bar right of the cell."""
    from fdsusp.post.pictures import layout

    image = pictures["alone"]
    h, w = image.shape[:2]
    x0, y0, scale = layout(L, H, w, h)

    def lined(x, y):                                 # a grey or black pixel near (x, y)
        j, i = int(round(h - 1 - (y0 + y * scale))), int(round(x0 + x * scale))
        return bool(image[j - 2:j + 3, i - 2:i + 3].max(axis=2).min() < 0.6)

    (x, y), r = CENTERS[0], RADII[0]
    assert all(lined(x + r * np.cos(t), y + r * np.sin(t)) for t in np.linspace(0, 6, 7))
    assert white(pixel(image, x, y)) and white(pixel(image, x + 1.3 * r, y))
    for x, y in [(0.0, 0.5), (L, 0.5), (0.7, 0.0)]:
        assert dark_near(image, x, y), (x, y)
    for x, y in [(0.2, 0.8), (1.0, 0.5), (0.9, 0.25)]:
        assert white(pixel(image, x, y))
    right = int(x0 + L * scale) + 8
    assert not [i for i in range(right, w) if np.ptp(image[h // 2, i]) > 0.3]


@pytest.mark.parametrize("kind", ["movie", "gif"])
def test_movie_frames(pictures, kind):
    """Three frames of uniform fields 1, 2, 3 on one colour scale: the first the minimum's
    colour, the last the maximum's, the middle one between; the disks white in each (mp4
    and gif)."""
    movie = pictures[kind]
    first, middle, last = (pixel(movie[i], 0.2, 0.8) for i in range(3))
    assert first[0] < 0.4 and first[1] < 0.2                        # viridis minimum
    assert last[0] > 0.8 and last[2] < 0.3                          # viridis maximum
    assert first[1] < middle[1] < last[1]
    for frame in movie:
        assert white(pixel(frame, 0.5, 0.55))


def test_fluid_range_leaves_out_the_bodies():
    """The colour scale's range skips the samples inside the disks and their periodic and
    Lees-Edwards images (the value -26 there, the fluid's 2..5 elsewhere), and inside an
    ellipse given by its outline (the analytic inside as the oracle)."""
    from fdsusp.post.pictures import fluid_range

    ny, nx = 60, 90
    x = (np.arange(nx) + 0.5) * L / nx
    y = (np.arange(ny) + 0.5) * H / ny
    X, Y = np.meshgrid(x, y)
    fluid = 2 + 3 * (X / L) * (Y / H)
    images = [(0.5, 0.55, 0.15), (1.45, 0.3, 0.12), (1.45 - L, 0.3, 0.12), (1.3, 0.05, 0.1),
              (1.3 + SHIFT - L, 0.05 + H, 0.1)]
    solid = np.any([(X - a) ** 2 + (Y - b) ** 2 < r * r for a, b, r in images], axis=0)
    shot = dict(values=np.where(solid, -26.0, fluid), L=L, H=H, centers=CENTERS,
                radii=RADII, shift=SHIFT)
    assert fluid_range(shot) == (fluid[~solid].min(), fluid[~solid].max())
    assert fluid_range(dict(shot, values=np.zeros((0, 0)))) is None
    blown = np.where(solid, -26.0, fluid)
    blown[0, 0] = np.nan                                   # a blow-up's non-finite sample
    assert fluid_range(dict(shot, values=blown)) == (fluid[~solid].ravel()[1:].min(),
                                                     fluid[~solid].max())
    assert fluid_range(dict(shot, values=np.full((ny, nx), 3.0), centers=[[0.75, 0.5]],
                            radii=[2.0])) is None          # no fluid sample
    # the ellipse, crossing the left side (its image at x + L)
    (c, a, b, phi), t = ELLIPSE, np.linspace(0, 2 * np.pi, 400, endpoint=False)
    R = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    ring = (R @ np.array([a * np.cos(t), b * np.sin(t)])).T
    # inside; near: within a polygon's chord of the curve, undecided (the fluid's value there)
    inside, near = np.zeros(X.shape, dtype=bool), np.zeros(X.shape, dtype=bool)
    for cx in (c[0], c[0] + L):
        u, v = R.T @ np.array([(X - cx).ravel(), (Y - c[1]).ravel()])
        q = ((u / a) ** 2 + (v / b) ** 2).reshape(X.shape)
        inside |= q < 1
        near |= abs(q - 1) < 1e-3
    values = np.where(inside & ~near, -26.0, fluid)
    shot = dict(values=values, L=L, H=H, centers=[c], radii=[a], shift=SHIFT,
                outlines=ring[None])
    assert inside.any() and fluid_range(shot) == (fluid[~inside | near].min(),
                                                  fluid[~inside | near].max())
