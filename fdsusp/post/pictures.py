"""Offscreen pictures and movies of a cell field (tr A) with the disks drawn over it, by
pyvista (movies encoded by imageio's ffmpeg plugin).

Also ``python -m fdsusp.post.pictures FOLDER OUT``: :func:`frames` of the shots saved in FOLDER
(``shot_*.npz``, each with the arrays of :func:`snapshot`: values, L, H, centers, radii,
shift; optional title, clim, outlines, points) into OUT, a PNG or a movie.
"""

import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyvista as pv

from fdsusp.files import EXIT, WRITE_FAILED
from fdsusp.model.frame import LeesEdwards

#: The folder that holds the fdsusp package.
_ROOT = Path(__file__).resolve().parents[2]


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


def _inside(x: np.ndarray, y: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Points (x, y) inside the polygon ``poly`` (K, 2), by the crossings of a ray along x."""
    inside = np.zeros(x.shape, dtype=bool)
    for (ax, ay), (bx, by) in zip(poly, np.roll(poly, -1, axis=0)):
        crosses = (ay > y) != (by > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            at = ax + (y - ay) * (bx - ax) / (by - ay)
        inside ^= crosses & (x < at)
    return inside


def fluid_range(shot: dict) -> tuple[float, float] | None:
    """(min, max) of a shot's finite samples in the fluid: those whose pixel centre lies
    outside every body as drawn (its images included), or None if there are none. The samples inside
    a body are the fluid's continued into it (the rigid ring constrains its boundary only)
    and are drawn over; a colour scale from them hides the fluid's range."""
    values = np.asarray(shot["values"], dtype=float)
    if not values.size:
        return None
    ny, nx = values.shape
    L, H = float(shot["L"]), float(shot["H"])
    dx, dy = L / nx, H / ny
    solid = np.zeros(values.shape, dtype=bool)
    frame = LeesEdwards(L, H, float(shot["shift"]))
    outlines = shot.get("outlines")
    centers = np.asarray(shot["centers"], dtype=float).reshape(-1, 2)
    radii = np.asarray(shot["radii"], dtype=float).reshape(-1)
    for i, (c, r) in enumerate(zip(centers, radii)):
        for image in frame.images_near_cell(c, r):
            # the pixels (columns, rows) within the body's reach r of its centre
            cols, rows = (slice(max(0, int((image[k] - r) // d)),
                                min(m, int(np.ceil((image[k] + r) / d))))
                          for k, d, m in ((0, dx, nx), (1, dy, ny)))
            y, x = np.meshgrid((np.arange(ny)[rows] + 0.5) * dy,
                               (np.arange(nx)[cols] + 0.5) * dx, indexing="ij")
            if outlines is None:
                inside = (x - image[0]) ** 2 + (y - image[1]) ** 2 < r * r
            else:
                inside = _inside(x, y, image + np.asarray(outlines[i], dtype=float))
            solid[rows, cols] |= inside
    fluid = values[~solid & np.isfinite(values)]
    return (float(fluid.min()), float(fluid.max())) if fluid.size else None


def snapshot(values: np.ndarray, L: float, H: float, centers: np.ndarray, radii: np.ndarray,
             shift: float, png: str | os.PathLike, size: Sequence[int] = (960, 800),
             clim: Sequence[float] | None = None, title: str | None = None,
             cmap: str = "viridis", disk_color: str = "white",
             outlines: np.ndarray | None = None, points: np.ndarray | None = None) -> Path:
    """Write a PNG of a field sampled on [0, L] x [0, H] with the disks drawn over it.

    The samples are drawn as flat pixels (no lighting) inside the outline of the cell, with a
    vertical scalar bar "tr A" to the right of the cell and the title above it (parallel
    projection down z). Each disk is a filled circle of `disk_color` with a black outline,
    clipped to the cell, together with the parts of its images (x + k L, y) and
    (x + m shift + k L, y + m H), k, m in {-1, 0, 1}, inside the cell; `points` (the
    collocation points) are drawn as black dots. Renders offscreen: with no DISPLAY (and no
    VTK_DEFAULT_OPENGL_WINDOW) it uses EGL, so it needs no X server. Call it on one MPI rank
    only, with the values gathered there. In a process that has loaded DOLFINx it draws in a
    fresh, isolated interpreter (``python -I``, which imports nothing from the working
    folder): DOLFINx loads its C++ libraries with RTLD_GLOBAL, and their std::regex internals
    (C++11 string ABI) then displace those of the VTK wheel (old ABI), which aborts with
    std::bad_alloc when it lays out the scalar bar.

    Args:
        values: (ny, nx) samples; row j holds the samples of y in [j H/ny, (j+1) H/ny],
            column i those of x in [i L/nx, (i+1) L/nx]; (0, 0): none, the bodies alone on
            white (a Newtonian fluid), without the scalar bar.
        L: width of the cell.
        H: height of the cell.
        centers: (N, 2) disk centres.
        radii: (N,) disk radii (with ``outlines``: the bodies' reach from their centres).
        shift: Lees-Edwards offset Delta of the row of cells above.
        png: the file to write.
        size: (width, height) of the picture in pixels.
        clim: (min, max) of the colour scale; the range of `values` in the fluid if None
            (:func:`fluid_range`).
        title: text above the cell, if any.
        cmap: a matplotlib colour map name.
        disk_color: fill colour of the disks.
        outlines: (N, K, 2) outline of each body relative to its centre (a body's shape,
            :meth:`fdsusp.model.bodies.Bodies.outlines`); None: circles of the radii.
        points: (M, 2) points to mark (the collocation points in the cell), or None.

    Returns:
        The path of the PNG written.

    Raises:
        ValueError: `values` not 2-D, or `centers` / `radii` of the wrong shapes.
    """
    frame = dict(values=values, L=L, H=H, centers=centers, radii=radii, shift=shift,
                 clim=clim, title=title, outlines=outlines, points=points)
    return frames([frame], png, size=size, cmap=cmap, disk_color=disk_color)


def frames(shots: Sequence[dict], path: str | os.PathLike, size: Sequence[int] = (960, 800),
           cmap: str = "viridis", disk_color: str = "white", fps: int = 15) -> Path:
    """Draw pictures as :func:`snapshot` does, one per dict of its arguments (values, L, H,
    centers, radii, shift; optional clim, title, outlines, points), into one PNG (the last
    shot) or into the frames of a movie (``.mp4``, by imageio's ffmpeg plugin, ``fps``
    frames a second; ``.gif`` by Pillow), drawn by one renderer.

    Raises:
        ValueError: A shot's arrays of the wrong shapes.
    """
    for shot in shots:
        v = np.asarray(shot["values"])
        c = np.asarray(shot["centers"]).reshape(-1, 2)
        if v.ndim != 2 or len(np.asarray(shot["radii"]).reshape(-1)) != len(c):
            raise ValueError(f"values must be (ny, nx) and radii match centers: got {v.shape}, "
                             f"{c.shape}, {np.shape(shot['radii'])}")
    path = Path(path)
    if not shots:
        raise ValueError(f"{path}: no pictures to draw")
    if "dolfinx.cpp" in sys.modules:
        _isolated(shots, path, size=size, cmap=cmap, disk_color=disk_color, fps=fps)
        return path
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    w, h = int(size[0]), int(size[1])
    plotter = pv.Plotter(off_screen=True, window_size=[w, h])
    try:
        movie = path.suffix.lower() in (".mp4", ".gif")
        if not movie:                                   # a PNG: the last shot alone
            shots = shots[-1:]
        # the colour scale: the fluid's range, one for the whole of a movie, unless the
        # shots bring their own
        ranges = [r for r in map(fluid_range, shots) if r is not None]
        if ranges:
            whole = (min(r[0] for r in ranges), max(r[1] for r in ranges))
            shots = [s if s.get("clim") is not None else dict(s, clim=whole)
                     for s in shots]
        if movie:
            if path.suffix.lower() == ".gif":
                plotter.open_gif(str(path), fps=fps)
            else:
                # macro blocks of 2: H.264 (yuv420p) needs even sizes, not multiples of 16
                plotter.open_movie(str(path), framerate=fps, quality=8, macro_block_size=2)
        for shot in shots:
            plotter.clear()
            _draw(plotter, shot, w, h, cmap, disk_color)
            if movie:
                plotter.write_frame()
            else:
                plotter.screenshot(str(path))
    finally:
        plotter.close()
    if path.suffix.lower() == ".mp4":
        _whole(path, len(shots))
    return path


def _whole(path: Path, count: int) -> None:
    """Check that ffmpeg wrote the movie whole (it reports a full disk on its own stderr
    only, and the file is left without its index).

    Raises:
        OSError: the movie cannot be read back, or has another number of frames.
    """
    import imageio_ffmpeg

    try:
        frames_read, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    except (RuntimeError, OSError):
        frames_read = None
    if frames_read != count:
        raise OSError(None, f"the movie was not written whole ({frames_read} of {count} "
                      "frames readable; a full disk?)", str(path))


def layout(L: float, H: float, w: int, h: int) -> tuple[float, float, float]:
    """Where a picture of w x h pixels puts the cell: (x0, y0, scale), the pixel of its corner
    (0, 0) counted from the picture's bottom left, and pixels per unit length. A margin of
    4 % of the height surrounds the cell, 20 % of the width on the right holds the scalar bar
    and 8 % of the height on top the title."""
    margin, bar, band = 0.04 * h, 0.2 * w, 0.08 * h
    scale = min((h - 2 * margin - band) / H, (w - 2 * margin - bar) / L)
    return margin, margin + (h - 2 * margin - band - scale * H) / 2, scale


def _field(plotter, values: np.ndarray, L: float, H: float, clim, cmap: str, w: int, h: int,
           x0: float, scale: float) -> None:
    """The samples of tr A as flat pixels of the cell, and their scalar bar to its right."""
    ny, nx = values.shape
    grid = pv.ImageData(dimensions=(nx + 1, ny + 1, 1), spacing=(L / nx, H / ny, 1.0))
    grid.cell_data["tr A"] = values.ravel()
    plotter.add_mesh(grid, scalars="tr A", preference="cell", cmap=cmap,
                     clim=None if clim is None else (float(clim[0]), float(clim[1])),
                     lighting=False, scalar_bar_args={
                         "title": " ", "color": "black", "vertical": True,
                         "position_x": (x0 + scale * L) / w + 0.04, "position_y": 0.1,
                         "width": 0.08, "height": 0.75, "n_labels": 5, "fmt": "%.3g",
                         "label_font_size": max(9, h // 50),
                         "unconstrained_font_size": True}, render=False)
    # the bar's title above its top label (VTK's own title sits on that label)
    plotter.add_text("tr A", position=(int(x0 + scale * L + 0.04 * w), int(0.88 * h)),
                     font_size=max(8, h // 60), color="black", render=False)


def _draw(plotter, shot: dict, w: int, h: int, cmap: str, disk_color: str) -> None:
    """One picture of :func:`frames` into the plotter."""
    L, H = float(shot["L"]), float(shot["H"])
    values = np.asarray(shot["values"], dtype=float)
    clim = shot.get("clim")
    plotter.background_color = pv.Color("white")
    x0, y0, scale = layout(L, H, w, h)
    if values.size:
        _field(plotter, values, L, H, clim, cmap, w, h, x0, scale)
    z = 1e-3 * max(L, H)
    fill, outline = _disk_pieces(np.asarray(shot["centers"], dtype=float).reshape(-1, 2),
                                 np.asarray(shot["radii"], dtype=float).reshape(-1),
                                 float(shot["shift"]), L, H, z=z,
                                 outlines=shot.get("outlines"))
    lw = max(1, w // 400)
    if fill.n_points:
        plotter.add_mesh(fill, color=disk_color, lighting=False, render=False)
        plotter.add_mesh(outline, color="black", line_width=lw, lighting=False, render=False)
    box = np.array([[0, 0, 3 * z], [L, 0, 3 * z], [L, H, 3 * z], [0, H, 3 * z]])
    plotter.add_mesh(pv.PolyData(box, lines=[5, 0, 1, 2, 3, 0]), color="black",
                     line_width=lw + 1, lighting=False, render=False)
    points = shot.get("points")
    if points is not None and len(points):
        xyz = np.column_stack([np.asarray(points, dtype=float)[:, :2],
                               np.full(len(points), 4 * z)])
        plotter.add_mesh(pv.PolyData(xyz), color="black", point_size=max(3, w // 160),
                         render_points_as_spheres=True, lighting=False, render=False)
    if shot.get("title"):
        plotter.add_text(str(shot["title"]), position=(int(x0), int(h - 0.065 * h)),
                         font_size=max(8, h // 60), color="black", render=False)
    # the camera: the cell's corner at pixel (x0, y0), `scale` pixels per unit
    cx, cy = (w / 2 - x0) / scale, (h / 2 - y0) / scale
    plotter.camera_position = [(cx, cy, 10 * max(L, H)), (cx, cy, 0.0), (0.0, 1.0, 0.0)]
    plotter.camera.parallel_projection = True
    plotter.camera.parallel_scale = h / 2 / scale
    plotter.reset_camera_clipping_range()


def movie(folder: str | os.PathLike, path: str | os.PathLike, **options) -> Path:
    """Encode the shots kept in ``folder`` (``shot_*.npz``, in name order) as the movie
    ``path`` (:func:`frames`; beside DOLFINx in a fresh interpreter, see :func:`snapshot`)."""
    folder, path = Path(folder), Path(path)
    if "dolfinx.cpp" in sys.modules:
        _run_isolated(folder, path, options)
    else:
        frames([_load(f) for f in sorted(folder.glob("shot_*.npz"))], path, **options)
    return path


def _isolated(shots: Sequence[dict], path: Path, **options) -> None:
    """:func:`frames` in a fresh, isolated interpreter (see :func:`snapshot`)."""
    with tempfile.TemporaryDirectory() as tmp:
        for i, shot in enumerate(shots):
            np.savez(Path(tmp) / f"shot_{i:06d}.npz",
                     **{k: v for k, v in shot.items() if v is not None})
        _run_isolated(Path(tmp), path, options)


def _run_isolated(folder: Path, path: Path, options: dict) -> None:
    """``python -I -m fdsusp.post.pictures FOLDER PATH`` with ``options`` (see :func:`main`)."""
    with tempfile.TemporaryDirectory() as tmp:
        np.savez(Path(tmp) / "options.npz", **options)
        # isolated (-I): neither the working folder nor PYTHON* variables reach sys.path, so a
        # pyvista.py (or fdsusp/) lying in the working folder is not imported; fdsusp is found
        # as installed, or else beside this file. Run in the temporary folder, with the paths
        # made absolute.
        code = ("import sys; sys.path.append(sys.argv.pop(1)); "
                "from fdsusp.post.pictures import main; sys.exit(main(sys.argv[1:]))")
        run = subprocess.run([sys.executable, "-I", "-c", code, str(_ROOT),
                              str(folder.absolute()), str(path.absolute()),
                              "--options", str(Path(tmp) / "options.npz")],
                             capture_output=True, text=True, cwd=tmp)
    if run.returncode == WRITE_FAILED:                  # a full disk: as a write error here
        raise OSError(None, run.stderr.strip().splitlines()[-1].split(": ")[-1], str(path))
    if run.returncode:
        raise RuntimeError(f"the picture {path} failed:\n{run.stderr}")


def _load(npz_path) -> dict:
    with np.load(npz_path) as npz:
        return {k: npz[k].item() if npz[k].ndim == 0 else npz[k] for k in npz.files}


#: What ``python -m fdsusp.post.pictures`` writes, by the suffix of OUT.
SUFFIXES = (".png", ".mp4", ".gif")
#: The keys every shot has (:func:`snapshot`).
SHOT_KEYS = ("values", "L", "H", "centers", "radii", "shift")


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m fdsusp.post.pictures FOLDER OUT``: :func:`frames` of the shots FOLDER/shot_*.npz
    (a run's ``movie/``) into OUT, a PNG (the last shot) or a movie (.mp4, .gif).

    Bad input (no such folder, no shots, a shot that cannot be read or lacks an array, an
    unknown suffix, an OUT that cannot be written, a size or a rate out of range) is refused
    with one line on stderr and exit code 2; nothing is written then.

    Returns:
        The exit code: 0 done, 2 bad input, 6 OUT could not be written (a full disk).
    """
    import argparse

    ap = argparse.ArgumentParser(prog="python -m fdsusp.post.pictures", description="Draw the "
                                 "pictures a run kept (RUN/movie/shot_*.npz) again, into a "
                                 "PNG (the last one) or a movie (.mp4, .gif).")
    ap.add_argument("folder", help="the folder of the pictures, RUN/movie")
    ap.add_argument("out", help="what to write: OUT.png, OUT.mp4 or OUT.gif")
    ap.add_argument("--fps", type=int, default=15, help="frames a second of a movie, 1 to "
                    "120 (default 15)")
    ap.add_argument("--size", type=int, nargs=2, default=(960, 800), metavar=("W", "H"),
                    help="pixels, 16 to 8192 each (default 960 800)")
    ap.add_argument("--options", help=argparse.SUPPRESS)     # keywords of _run_isolated
    a = ap.parse_args(argv)
    try:
        options = _load(a.options) if a.options else {"fps": a.fps, "size": a.size}
        shots = _shots(Path(a.folder), Path(a.out), options)
        frames(shots, a.out, **options)
    except ValueError as err:
        print(f"{ap.prog}: error: {err}", file=sys.stderr)
        return EXIT["bad input"]
    except OSError as err:                              # a full disk, a read-only folder
        print(f"{ap.prog}: error: cannot write {err.filename or a.out}: "
              f"{err.strerror or err}", file=sys.stderr)
        return EXIT["write failed"]
    return EXIT["done"]


def _shots(folder: Path, out: Path, options: dict) -> list[dict]:
    """The shots of FOLDER for OUT, every input checked (ValueError, named)."""
    fps, size = options.get("fps", 15), tuple(options.get("size", (960, 800)))
    if not 1 <= int(fps) <= 120:
        raise ValueError(f"--fps {fps}: give 1 to 120 frames a second")
    if not all(16 <= int(v) <= 8192 for v in size):
        raise ValueError(f"--size {size[0]} {size[1]}: give 16 to 8192 pixels each")
    if out.suffix.lower() not in SUFFIXES:
        raise ValueError(f"{out}: give a name ending in {', '.join(SUFFIXES)}")
    if out.is_dir() or not out.parent.is_dir() or not os.access(out.parent, os.W_OK):
        raise ValueError(f"{out}: cannot be written (is it a folder, or is its folder missing "
                         "or read-only?)")
    if not folder.is_dir():
        raise ValueError(f"{folder}: no such folder (give RUN/movie of a run made with "
                         "--movie)")
    files = sorted(folder.glob("shot_*.npz"))
    if not files:
        raise ValueError(f"{folder}: no pictures (shot_*.npz) in it; a run made with --movie "
                         "keeps them in RUN/movie")
    shots = []
    for f in files:
        try:
            shot = _load(f)
        except Exception as err:        # numpy raises many kinds for a damaged file
            raise ValueError(f"{f}: cannot be read ({type(err).__name__}: {err})") from None
        missing = [k for k in SHOT_KEYS if k not in shot]
        if missing:
            raise ValueError(f"{f}: not a picture of a run: no {', '.join(missing)}")
        shots.append(shot)
    return shots


if __name__ == "__main__":
    sys.exit(main())
