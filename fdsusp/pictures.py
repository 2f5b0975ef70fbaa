"""Offscreen PNG snapshots of a cell field (tr A) with the disks drawn over it, by pyvista.

Also ``python -m fdsusp.pictures DATA.npz OUT.png``: :func:`snapshot` of the arrays in DATA.npz
(values, L, H, centers, radii, shift; optional title, clim, cmap, size, disk_color).
"""

import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyvista as pv

from fdsusp.frame import LeesEdwards

#: The folder that holds the fdsusp package.
_ROOT = Path(__file__).resolve().parent.parent


def _clip_to_box(poly: np.ndarray, L: float, H: float) -> np.ndarray:
    """The convex polygon `poly` (n, 2) clipped to [0, L] x [0, H] (Sutherland-Hodgman)."""
    for axis, bound, keep_below in ((0, 0.0, False), (0, L, True), (1, 0.0, False),
                                    (1, H, True)):
        if len(poly) == 0:
            break
        d = poly[:, axis] - bound
        inside = d <= 0 if keep_below else d >= 0
        out = []
        for i in range(len(poly)):
            j = (i + 1) % len(poly)
            if inside[i]:
                out.append(poly[i])
            if inside[i] != inside[j]:
                out.append(poly[i] + d[i] / (d[i] - d[j]) * (poly[j] - poly[i]))
        poly = np.array(out).reshape(-1, 2)
    return poly


def _disk_pieces(centers: np.ndarray, radii: np.ndarray, shift: float, L: float, H: float,
                 z: float, segments: int = 256,
                 outlines: np.ndarray | None = None) -> tuple[pv.PolyData, pv.PolyData]:
    """The disks and their periodic / Lees-Edwards images, clipped to the cell: (fill, outline)."""
    t = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring = np.column_stack([np.cos(t), np.sin(t)])
    points: list[np.ndarray] = []
    faces: list[int] = []
    lines: list[int] = []
    eps = 1e-9 * max(L, H)
    frame = LeesEdwards(L, H, shift)
    for i, (c, r) in enumerate(zip(centers, radii)):
        shape = r * ring if outlines is None else outlines[i]
        for image in frame.images_near_cell(c, r):
            poly = _clip_to_box(image + shape, L, H)
            if len(poly) < 3:
                continue
            n0 = sum(len(p) for p in points)
            points.append(poly)
            faces += [len(poly), *range(n0, n0 + len(poly))]
            # outline: the edges of the piece that are not on a side of the cell
            for i in range(len(poly)):
                a, b = poly[i], poly[(i + 1) % len(poly)]
                on_side = any(abs(a[ax] - s) < eps and abs(b[ax] - s) < eps
                              for ax, s in ((0, 0.0), (0, L), (1, 0.0), (1, H)))
                if not on_side:
                    lines += [2, n0 + i, n0 + (i + 1) % len(poly)]
    if not points:
        return pv.PolyData(), pv.PolyData()
    xyz = np.column_stack([np.vstack(points), np.full(sum(len(p) for p in points), z)])
    return (pv.PolyData(xyz, faces=np.array(faces)),
            pv.PolyData(xyz + [0.0, 0.0, z], lines=np.array(lines)))


def snapshot(values: np.ndarray, L: float, H: float, centers: np.ndarray, radii: np.ndarray,
             shift: float, png: str | os.PathLike, size: Sequence[int] = (800, 800),
             clim: Sequence[float] | None = None, title: str | None = None,
             cmap: str = "viridis", disk_color: str = "white",
             outlines: np.ndarray | None = None) -> Path:
    """Write a PNG of cell values on [0, L] x [0, H] with the disks drawn over them.

    The field is drawn cell by cell (flat colours, no lighting) with a horizontal scalar bar
    "tr A" over the bottom of the picture; the cell fills the picture (parallel projection down
    z; fitted inside it if the aspect ratios differ). Each disk is a filled circle of
    `disk_color` with a black outline, clipped to the cell, together with the parts of its
    images (x + k L, y) and (x + m shift + k L, y + m H), k, m in {-1, 0, 1}, inside the cell.
    Renders offscreen: with no DISPLAY (and no VTK_DEFAULT_OPENGL_WINDOW) it uses EGL, so it
    needs no X server. Call it on one MPI rank only, with the values gathered there. In a
    process that has loaded DOLFINx it draws in a fresh, isolated interpreter (``python -I``,
    which imports nothing from the working folder): DOLFINx loads its C++ libraries with
    RTLD_GLOBAL, and their std::regex internals (C++11 string ABI) then displace those of the
    VTK wheel (old ABI), which aborts with std::bad_alloc when it lays out the scalar bar.

    Args:
        values: (ny, nx) cell values; row j holds the cells with y in [j H/ny, (j+1) H/ny],
            column i those with x in [i L/nx, (i+1) L/nx].
        L: width of the cell.
        H: height of the cell.
        centers: (N, 2) disk centres.
        radii: (N,) disk radii (with ``outlines``: the bodies' reach from their centres).
        shift: Lees-Edwards offset Delta of the row of cells above.
        png: the file to write.
        size: (width, height) of the picture in pixels.
        clim: (min, max) of the colour scale; the range of `values` if None.
        title: text at the top left of the picture, if any.
        cmap: a matplotlib colour map name.
        disk_color: fill colour of the disks.
        outlines: (N, K, 2) outline of each body relative to its centre (a body's shape,
            :meth:`fdsusp.particles.Bodies.outlines`); None: circles of the radii.

    Returns:
        The path of the PNG written.

    Raises:
        ValueError: `values` not 2-D, or `centers` / `radii` of the wrong shapes.
    """
    values = np.asarray(values, dtype=float)
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if values.ndim != 2 or len(radii) != len(centers):
        raise ValueError(f"values must be (ny, nx) and radii match centers: got {values.shape}, "
                         f"{centers.shape}, {radii.shape}")
    if "dolfinx.cpp" in sys.modules:
        data: dict[str, Any] = dict(values=values, L=L, H=H, centers=centers, radii=radii,
                                    shift=shift, size=size, cmap=cmap, disk_color=disk_color)
        data.update({k: v for k, v in (("clim", clim), ("title", title), ("outlines", outlines))
                     if v is not None})
        with tempfile.TemporaryDirectory() as tmp:
            np.savez(Path(tmp) / "snapshot.npz", **data)
            # isolated (-I): neither the working folder nor PYTHON* variables reach sys.path,
            # so a pyvista.py (or fdsusp/) lying in the working folder is not imported;
            # fdsusp is found as installed, or else beside this file. Run in the temporary
            # folder, with the picture's path made absolute.
            code = ("import sys; sys.path.append(sys.argv.pop(1)); "
                    "from fdsusp.pictures import _main; _main(sys.argv[1:])")
            run = subprocess.run([sys.executable, "-I", "-c", code, str(_ROOT),
                                  str(Path(tmp) / "snapshot.npz"), str(Path(png).absolute())],
                                 capture_output=True, text=True, cwd=tmp)
        if run.returncode:
            raise RuntimeError(f"the picture {png} failed:\n{run.stderr}")
        return Path(png)
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    ny, nx = values.shape
    grid = pv.ImageData(dimensions=(nx + 1, ny + 1, 1), spacing=(L / nx, H / ny, 1.0))
    grid.cell_data["tr A"] = values.ravel()
    w, h = int(size[0]), int(size[1])
    plotter = pv.Plotter(off_screen=True, window_size=[w, h])
    try:
        plotter.background_color = pv.Color("white")
        plotter.add_mesh(grid, scalars="tr A", preference="cell", cmap=cmap,
                         clim=None if clim is None else (float(clim[0]), float(clim[1])),
                         lighting=False, scalar_bar_args={
                             "title": "tr A", "color": "black", "background_color": "white",
                             "fill": True, "position_x": 0.25, "position_y": 0.01,
                             "width": 0.5, "height": 0.12, "vertical": False, "n_labels": 4,
                             "fmt": "%.3g", "title_font_size": max(10, h // 40),
                             "label_font_size": max(9, h // 50),
                             "unconstrained_font_size": True})
        fill, outline = _disk_pieces(centers, radii, shift, L, H, z=1e-3 * max(L, H),
                                     outlines=outlines)
        if fill.n_points:
            plotter.add_mesh(fill, color=disk_color, lighting=False)
            plotter.add_mesh(outline, color="black", line_width=max(1, w // 400),
                             lighting=False)
        if title:
            plotter.add_text(title, position="upper_left", font_size=12, color="black")
        plotter.camera_position = [(L / 2, H / 2, 10 * max(L, H)), (L / 2, H / 2, 0.0),
                                   (0.0, 1.0, 0.0)]
        plotter.camera.parallel_projection = True
        plotter.camera.parallel_scale = max(H / 2, L / 2 * h / w)
        plotter.reset_camera_clipping_range()
        plotter.screenshot(str(png))
    finally:
        plotter.close()
    return Path(png)


def _main(argv: Sequence[str]) -> None:
    """``python -m fdsusp.pictures DATA.npz OUT.png``: :func:`snapshot` of DATA.npz's arrays."""
    with np.load(argv[0]) as npz:
        arrays = {k: npz[k].item() if npz[k].ndim == 0 else npz[k] for k in npz.files}
    snapshot(png=argv[1], **arrays)


if __name__ == "__main__":
    _main(sys.argv[1:])
