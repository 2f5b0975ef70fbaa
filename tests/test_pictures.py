"""Offscreen snapshots (fdsusp.pictures) rendered headless: size, content, disks and images."""

import os
import subprocess
import sys
import textwrap

import matplotlib.image
import numpy as np
import pytest

pytestmark = pytest.mark.serial  # renders in a subprocess without DISPLAY

L, H, SHIFT = 1.5, 1.0, 0.3
SIZE = (600, 400)  # aspect L / H: the cell fills the picture
# an interior disk, one crossing the right side, one crossing the bottom (its Lees-Edwards
# image enters at the top, at x + shift - L)
CENTERS = [[0.5, 0.55], [1.45, 0.3], [1.3, 0.05]]
RADII = [0.15, 0.12, 0.1]

SCRIPT = textwrap.dedent("""
    import os, sys
    import numpy as np
    assert not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY")
    from fdsusp.pictures import snapshot
    L, H, shift, size, centers, radii = {args}
    nx, ny = 45, 30
    x = (np.arange(nx) + 0.5) * L / nx
    y = (np.arange(ny) + 0.5) * H / ny
    X, Y = np.meshgrid(x, y)
    values = 1 + 0.5 * np.sin(2 * np.pi * X / L) * np.cos(2 * np.pi * Y / H)
    snapshot(values, L, H, centers, radii, shift, "disks.png", size=size)
    snapshot(values, L, H, np.zeros((0, 2)), [], shift, "field.png", size=size)
    snapshot(values, L, H, centers, radii, shift, "titled.png", size=(320, 240),
             clim=(0, 2), title="strain 1", cmap="magma")
    import dolfinx.fem  # VTK can't draw beside DOLFINx: snapshot() uses a fresh interpreter
    snapshot(values, L, H, centers, radii, shift, "after_dolfinx.png", size=size)
""")


@pytest.fixture(scope="module")
def pictures(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pictures")
    env = {k: v for k, v in os.environ.items()
           if k not in ("DISPLAY", "WAYLAND_DISPLAY", "VTK_DEFAULT_OPENGL_WINDOW")}
    args = repr((L, H, SHIFT, SIZE, CENTERS, RADII))
    run = subprocess.run([sys.executable, "-c", SCRIPT.format(args=args)], cwd=folder,
                         env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    return {name: matplotlib.image.imread(folder / f"{name}.png")[..., :3]
            for name in ("disks", "field", "titled", "after_dolfinx")}


def pixel(image, x, y):
    """The RGB (0..1) of the pixel over the point (x, y) of the cell (it fills the picture)."""
    h, w = image.shape[:2]
    return image[int((H - y) / H * h), int(x / L * w)]


def white(rgb):
    return bool(np.min(rgb) > 0.94)


def test_size_and_content(pictures):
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


def test_field_outside_disks(pictures):
    # away from the disks the field shows: the same colours with and without disks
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
