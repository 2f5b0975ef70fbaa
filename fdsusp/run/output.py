"""What a run writes into its folder.

- ``parameters.json``: the parameters (enough to repeat the run) and facts of the machine;
- ``timeseries.csv``: one row per step, flushed as it is written, so a stopped run stays valid;
- ``fields.xdmf``: u, p, tau_p, tr A and the disks (1 in cells whose centre lies in a disk)
  over time, for ParaView's XDMF readers and pyvista. The data lie in ``fields/part_*.h5``,
  one part per stretch between checkpoints: a part is closed at each checkpoint and only
  then entered into ``fields.xdmf`` (rewritten whole, atomically), so a kill at any moment
  leaves every field time up to the last checkpoint readable;
- ``rings.xdmf`` (with disks): the collocation points where the solver puts them (relocated
  into the cell), with the disk number, at the same times; plain XML, rewritten whole at each
  write so that it stays valid;
- ``checkpoint/``: the last checkpoint (:mod:`fdsusp.run.checkpoint`).

XDMF holds only vertex (Q1) and cell (DG0) values on every DOLFINx version, so u is written
at the vertices of the mesh (exact there), and p, tau_p and tr A, which are discontinuous
(DPC1, DQ1), as Q1 fields on a second mesh ``cells``: the same cells, each with its own four
vertices (:func:`fdsusp.fem.compat.broken_mesh`). That is the DQ1 field exactly, jumps included,
on both DOLFINx versions; tensors as 3x3, the shape ParaView reads.
"""

from __future__ import annotations

import csv
import shutil
import sys
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import ufl
from dolfinx import fem

from fdsusp.fem import compat
from fdsusp.files import replace_file, savez, take_lock

__all__ = ["CELLS", "COLUMNS", "MAY_BE_NAN", "RUN_FILES", "Film", "RunOutput", "claim", "trace_A"]

#: Name of the mesh of the discontinuous fields in ``fields.xdmf`` (each cell its own vertices).
CELLS = "cells"

COLUMNS = ["time", "strain", "shift", "shear_rate", "sigma11", "sigma22", "sigma12", "sigma12_h",
           "N1", "eta_r", "psi1_r", "A_min", "A_min_x", "A_min_y", "courant",
           "coupling"]
#: Columns that are nan by design in some runs (a Newtonian fluid has no Psi1r, no A and no tau_p).
MAY_BE_NAN = ("psi1_r", "A_min", "A_min_x", "A_min_y", "coupling")
#: What a run writes into its folder besides the plots and pictures of the demos.
RUN_FILES = ("parameters.json", "timeseries.csv", "fields.xdmf", "fields", "rings.xdmf",
             "checkpoint", "movie", "movie.mp4")
#: What the demos write beside it (besides their pictures, ``*.png``): --overwrite removes it.
DEMO_FILES = ("steady.json",)
#: The locks a run folder may hold before its run writes (this run's, the sweep's).
LOCKS = (".lock", ".sweep.lock")
_XI = "http://www.w3.org/2001/XInclude"
ET.register_namespace("xi", _XI)
#: DOLFINx 0.9 writes the XInclude namespace as https://..., which is not XInclude's: VTK's
#: XDMF reader then finds no mesh in a time grid and crashes. fields.xdmf uses the right one.
_XI_WRONG = "{https://www.w3.org/2001/XInclude}"


def claim(folder, comm, overwrite: bool = False, resume: bool = False):
    """Take a run folder for this run: refuse one that holds another run (unless
    ``overwrite``, which deletes its files, or ``resume``), and lock it against other runs
    for as long as the returned lock is held (:class:`Lock`).

    Raises:
        ValueError: (every rank) the folder holds a run, or another run is using it; nothing
            is written then.
    """
    folder, err, lock = Path(folder), None, None
    created = not folder.exists()
    if comm.rank == 0:
        held = [f for f in RUN_FILES if (folder / f).exists()]
        strange = [] if held or not folder.is_dir() else sorted(
            f.name for f in folder.iterdir() if f.name not in LOCKS)
        if strange:
            err = (f"--output {folder} holds files that are not a run's ({', '.join(strange[:3])}"
                   f"{', ...' if len(strange) > 3 else ''}): a run gets a folder of its own, "
                   "new or empty")
        elif resume and not (folder / "checkpoint" / "checkpoint.json").is_file():
            err = (f"--resume {folder}: no checkpoint there (a run writes one every "
                   "--checkpoint-every steps and when it stops)")
        elif held and not (overwrite or resume):
            err = (f"--output {folder} already holds a run ({', '.join(held)}): pass "
                   "--overwrite to replace it, --resume to continue it, or another --output")
        else:
            try:
                old = held + [f.name for f in folder.glob("*.png")] + [
                    f for f in DEMO_FILES if (folder / f).exists()]
                lock, err = _lock(folder, old if overwrite and not resume else [])
            except OSError as e:
                err = f"--output {folder}: cannot write there ({e.strerror}: {e.filename})"
    err = comm.bcast(err, root=0)
    if err is not None:
        raise ValueError(err)
    return Lock(folder, lock, created)


def _lock(folder: Path, remove: list[str]):
    """(the locked file, None), or (None, why not): the lock of a run folder, taken (made if
    need be) for this process, and then the files ``remove`` of the run it held deleted.

    Raises:
        OSError: the folder or its lock cannot be made or written.
    """
    lock, pid = take_lock(folder / ".lock")
    if lock is None:
        return None, f"--output {folder} is in use by another run (pid {pid or '?'})"
    for f in remove:
        p = folder / f
        shutil.rmtree(p) if p.is_dir() else p.unlink()
    return lock, None


class Lock:
    """The lock of a run folder (rank 0 holds the file, the other ranks None)."""

    def __init__(self, folder: Path, file, created: bool):
        self.folder, self.file, self.created = folder, file, created

    def release(self, tidy: bool = False) -> None:
        """Unlock; with ``tidy``, remove the folder if this run made it and wrote nothing."""
        if self.file is None:
            return
        self.file.close()
        self.file = None
        lock = self.folder / ".lock"
        if tidy and self.created and [f.name for f in self.folder.iterdir()] == [lock.name]:
            lock.unlink()
            self.folder.rmdir()


def kept_rows(path: Path, columns: list[str], rows: int) -> list[bytes]:
    """The lines of a time series (``timeseries.csv``) as written, bytes and line ends
    kept: the header and at least ``rows`` rows (a resumed run's).

    Raises:
        ValueError: it does not hold them (or has another header).
    """
    try:
        lines = path.read_bytes().splitlines(keepends=True)
    except OSError as err:
        raise ValueError(f"--resume: {path} cannot be read ({err.strerror})") from None
    header = lines[0].strip().decode(errors="replace").split(",") if lines else []
    if lines and header != columns:
        missing = [c for c in columns if c not in header]
        extra = [c for c in header if c not in columns]
        raise ValueError(f"--resume: {path} has the columns of another version of fdsusp "
                         f"(missing: {', '.join(missing) or 'none'}; not written now: "
                         f"{', '.join(extra) or 'none'}; or in another order): resume the run "
                         "with the version that started it")
    if len(lines) < rows + 1 or not lines[rows].endswith(b"\n"):
        raise ValueError(f"--resume: {path} does not hold the {rows} rows of the checkpoint")
    return lines


class RunOutput:
    """The files of one run, opened on creation.

    Args:
        folder: Output folder (created).
        comm: Communicator; rank 0 writes the text files.
        columns: Time-series columns.
        keep_rows: Continue the time series of the folder after its first ``keep_rows`` rows
            (a resumed run) instead of starting a new one.
    """

    def __init__(self, folder, comm, columns=COLUMNS, keep_rows: int | None = None):
        self.folder, self.comm, self.columns = Path(folder), comm, list(columns)
        if comm.rank == 0:
            self.folder.mkdir(parents=True, exist_ok=True)
        comm.barrier()
        self._csv = None
        if comm.rank == 0:
            path = self.folder / "timeseries.csv"
            if keep_rows is None:
                self._file = open(path, "w", newline="")
                self._csv = csv.writer(self._file, lineterminator="\n")
                self._csv.writerow(self.columns)
            else:
                lines = kept_rows(path, self.columns, keep_rows)
                if len(lines) > keep_rows + 1:             # cut back to the checkpoint
                    replace_file(path, lambda f: f.write(b"".join(lines[:keep_rows + 1])))
                end = b"\r\n" if lines[0].endswith(b"\r\n") else b"\n"   # as written
                self._file = open(path, "a", newline="")
                self._csv = csv.writer(self._file, lineterminator=end.decode())
            self._file.flush()
        self._parts: FieldParts | None = None

    def row(self, values: dict) -> None:
        """Append one row of the time series."""
        if self._csv is not None:
            self._csv.writerow([f"{values[c]:.17g}" for c in self.columns])
            self._file.flush()

    def last_row(self) -> dict:
        """The last row of the time series (every rank)."""
        row = None
        if self.comm.rank == 0:
            with open(self.folder / "timeseries.csv") as f:
                *_, last = csv.reader(f)
            row = dict(zip(self.columns, map(float, last)))
        return self.comm.bcast(row, root=0)

    def open_fields(self, msh, u, p, tau, lam_over_eta_p, inside=None,
                    rings=None, parts: list[str] | None = None, until: float = 0.0) -> None:
        """Prepare the field output of u (vector), p, tau (symmetric 2x2), tr A, and with
        ``inside`` (a mask function of points) the cells whose centres lie in a disk, with
        ``rings`` (a function giving the collocation points and their disk numbers) the
        points.

        Args:
            parts: Continue after these closed parts (a resumed run; the others are deleted,
                and the rings after time ``until`` dropped), None for a new output.
        """
        self._meshes = [msh]
        W1 = compat.function_space(msh, "Lagrange", 1, (msh.geometry.dim,))
        self._u = fem.Function(W1, name="u")
        self._fields: list = [(self._u, lambda: self._u.interpolate(u), None)]
        cells = None
        if p is not None or tau is not None:
            cells = compat.broken_mesh(msh, CELLS)
            self._meshes.append(cells)

        def cellwise(name, expr, shape=None):
            """A DQ1 field of msh as Q1 on the cells' own vertices: exact."""
            D = compat.function_space(msh, "DQ", 1, shape)
            B = compat.function_space(cells, "Lagrange", 1, shape)
            d, b = fem.Function(D), fem.Function(B, name=name)
            src, dst = _same_points(D, B)
            bs = B.dofmap.index_map_bs
            again = []

            def fill():
                if again:
                    again[0]()
                else:
                    again.append(compat.interpolate_expr(d, expr))
                b.x.array.reshape(-1, bs)[dst] = d.x.array.reshape(-1, bs)[src]
                b.x.scatter_forward()
            self._fields.append((b, fill, f"/Xdmf/Domain/Grid[@Name='{CELLS}']"))

        if p is not None:
            cellwise("p", p)
        if tau is not None:
            t = tau
            cellwise("tau_p", ufl.as_matrix([[t[0, 0], t[0, 1], 0], [t[1, 0], t[1, 1], 0],
                                             [0, 0, 0]]), (3, 3))
            if lam_over_eta_p is not None:
                cellwise("trA", trace_A(t, lam_over_eta_p))
        if inside is not None:
            D0 = compat.function_space(msh, "DG", 0)
            f = fem.Function(D0, name="disks")
            x = D0.tabulate_dof_coordinates()[:, :2]

            def mask():
                f.x.array[:] = inside(x).astype(float)
            self._fields.append((f, mask, None))
        self._rings = rings
        self._frames: list[str] = []
        self._parts = FieldParts(self.folder, self.comm, parts)
        if rings is not None and parts is not None and self.comm.rank == 0:
            path = self.folder / "rings.xdmf"
            if path.is_file():
                self._frames = [ET.tostring(g, encoding="unicode").strip()
                                for g in ET.parse(path).iter("Grid")
                                if g.get("Name") == "points"
                                and float(g.find("Time").get("Value")) <= until]

    def fields(self, t: float) -> None:
        """Write the fields at time t."""
        xdmf = self._parts.file(self._meshes)
        for f, fill, mesh_xpath in self._fields:
            fill()
            if mesh_xpath is None:
                xdmf.write_function(f, t)
            else:
                xdmf.write_function(f, t, mesh_xpath)
        if self._rings is not None and self.comm.rank == 0:
            self._frames.append(_points_grid(t, *self._rings()))
            _write_xdmf(self.folder / "rings.xdmf", "rings", self._frames)

    def checkpoint(self) -> list[str]:
        """Close the field part under way (entering it into ``fields.xdmf``); return the
        closed parts."""
        return self._parts.close()

    def close(self) -> None:
        if self._csv is not None:
            self._file.close()
            self._csv = None
        if self._parts is not None:
            self._parts.close()
            self._parts = None


class FieldParts:
    """The field output as parts ``fields/part_NNNNNN.xdmf`` (+ ``.h5``) written by DOLFINx,
    and ``fields.xdmf``, which gathers the closed ones.

    Args:
        folder: The run folder.
        comm: Communicator.
        parts: Closed parts to continue after (the others are deleted), or None to start
            anew.
    """

    def __init__(self, folder: Path, comm, parts: list[str] | None = None):
        self.folder, self.comm = folder, comm
        self.dir = folder / "fields"
        self.closed: list[str] = []
        self.xdmf = None
        # rank 0: the mesh grids of the first part and each function's time grids so far
        self._meshes: list[ET.Element] = []
        self._series: dict[str, list[ET.Element]] = {}
        kept = list(parts or [])
        if comm.rank == 0:
            if parts is None and self.dir.exists():
                shutil.rmtree(self.dir)
            self.dir.mkdir(exist_ok=True)
            # parts deleted since (to make room): the fields go on without them
            kept = [n for n in kept if all((self.dir / f"{n}.{e}").is_file()
                                           for e in ("xdmf", "h5"))]
            if len(kept) < len(parts or []):
                warnings.warn(f"{len(parts or []) - len(kept)} of the {len(parts or [])} "
                              f"parts of {self.dir} are missing: fields.xdmf holds the other "
                              "parts and what the run writes from now on", stacklevel=2)
            keep = {f"{n}.{e}" for n in kept for e in ("xdmf", "h5")}
            for f in self.dir.iterdir():
                if f.name not in keep:
                    f.unlink()
            for name in kept:
                self._take(name)
            self._write_index()
        self.closed = comm.bcast(kept, root=0)
        comm.barrier()
        self.next = 1 + max((int(n.split("_")[1]) for n in parts or []), default=-1)

    def file(self, meshes):
        """The part under way (opened, with the meshes, on first use)."""
        if self.xdmf is None:
            self.name = f"part_{self.next:06d}"
            self.xdmf = compat.xdmf_file(self.comm, str(self.dir / f"{self.name}.xdmf"))
            for msh in meshes:
                self.xdmf.write_mesh(msh)
            self.next += 1
        return self.xdmf

    def close(self) -> list[str]:
        """Close the part under way, if any, and enter it into ``fields.xdmf``."""
        if self.xdmf is not None:
            self.xdmf.close()
            self.xdmf = None
            self.closed.append(self.name)
            if self.comm.rank == 0:
                self._take(self.name)
                self._write_index()
            self.comm.barrier()
        return list(self.closed)

    def _take(self, name: str) -> None:
        """Add the grids of a closed part, their data referred to in its HDF5 file."""
        domain = ET.parse(self.dir / f"{name}.xdmf").getroot().find("Domain")
        for item in domain.iter("DataItem"):
            if item.get("Format") == "HDF":
                item.text = f"fields/{item.text.strip()}"
        for inc in domain.iter(_XI_WRONG + "include"):   # DOLFINx 0.9's namespace
            inc.tag = f"{{{_XI}}}include"
        for g in domain.findall("Grid"):
            if g.get("GridType") == "Uniform":           # a mesh: the first of its name
                if g.get("Name") not in {m.get("Name") for m in self._meshes}:
                    self._meshes.append(g)
            else:
                self._series.setdefault(g.get("Name"), []).extend(g.findall("Grid"))

    def _write_index(self) -> None:
        """Write ``fields.xdmf``: the meshes of the first part, and each function's times from
        all closed parts."""
        root = ET.Element("Xdmf", Version="3.0")
        domain = ET.SubElement(root, "Domain")
        domain.extend(self._meshes)
        for name, grids in self._series.items():
            c = ET.SubElement(domain, "Grid", Name=name, GridType="Collection",
                              CollectionType="Temporal")
            c.extend(grids)
        ET.indent(root)
        replace_file(self.folder / "fields.xdmf", lambda f: ET.ElementTree(root).write(
            f, encoding="utf-8", xml_declaration=True))


class Film:
    """The pictures of a run's movie, kept as ``movie/shot_<step>.npz`` (each written
    atomically, so that a killed run keeps its frames), and ``movie.mp4`` made from them.

    Args:
        folder: The run folder.
        comm: Communicator; rank 0 writes.
        step: Continue at this step (a resumed run: later pictures are dropped), None to
            start anew.
    """

    def __init__(self, folder: Path, comm, step: int | None = None):
        self.dir, self.path, self.comm = folder / "movie", folder / "movie.mp4", comm
        if comm.rank == 0:
            if step is None and self.dir.exists():
                shutil.rmtree(self.dir)
            self.dir.mkdir(exist_ok=True)
            for f in self.dir.glob("shot_*.npz"):
                if step is not None and int(f.stem.split("_")[1]) > step:
                    f.unlink()

    def add(self, step: int, shot: dict | None) -> None:
        """Keep the picture of a step (the keywords of :func:`fdsusp.post.pictures.snapshot`; None
        on ranks other than 0)."""
        if shot is None:
            return
        arrays = {k: np.asarray(v, dtype=np.float16) if k == "values" else v
                  for k, v in shot.items() if v is not None}
        replace_file(self.dir / f"shot_{step:09d}.npz", lambda f: savez(f, arrays, True))

    def encode(self) -> None:
        """Write ``movie.mp4`` from the pictures kept (again: ``python -m fdsusp.post.pictures
        RUN/movie OUT.mp4``)."""
        draw_movie(self.dir.parent, self.comm)


def draw_movie(folder: Path, comm) -> None:
    """Write a run's ``movie.mp4`` from the pictures it kept (``movie/shot_*.npz``), if any
    (rank 0)."""
    folder = Path(folder)
    if comm.rank == 0 and (folder / "movie").is_dir():
        from fdsusp.post.pictures import movie

        count = len(list((folder / "movie").glob("shot_*.npz")))
        if count:
            print(f"fdsusp: drawing movie.mp4 ({count} frames)", file=sys.stderr, flush=True)
            movie(folder / "movie", folder / "movie.mp4")


def _same_points(D, B) -> tuple[np.ndarray, np.ndarray]:
    """(src, dst): the owned cells' dofs of D (DQ1 on a mesh) and the dofs of B (Q1 on its
    :func:`fdsusp.fem.compat.broken_mesh`) at the same points of the same cells, so that
    ``b[dst] = d[src]`` copies the field."""
    def keys(V):
        msh = V.mesh
        nc = msh.topology.index_map(msh.topology.dim).size_local
        dofs = compat.cell_dofs(V)[:nc]
        mid = compat.cell_geometry(msh, np.arange(nc)).mean(axis=1)
        x = V.tabulate_dof_coordinates()[:, :2][dofs]
        k = np.concatenate([np.repeat(mid[:, None], dofs.shape[1], axis=1), x], axis=2)
        return dofs.ravel(), k.reshape(-1, 4)

    (d, kd), (b, kb) = keys(D), keys(B)
    scale = 1e-9 * max(np.abs(kd).max(initial=0.0), 1.0)
    od = np.lexsort(np.round(kd / scale).T[::-1])
    ob = np.lexsort(np.round(kb / scale).T[::-1])
    if not np.allclose(kd[od], kb[ob], atol=10 * scale):
        raise RuntimeError("the cellwise output mesh does not match the mesh")
    return d[od], b[ob]


def trace_A(tau, lam_over_eta_p):
    """tr A of the 2-D conformation, as a UFL expression: tr(I + lam/eta_p tau_p) for a number
    lam/eta_p (entering as a ``fem.Constant``: a new value compiles nothing new), or the trace
    of ``lam_over_eta_p(tau)`` for a law's conformation hook (a callable tau -> A, as
    :meth:`fdsusp.fem.polymer.PolymerStress.conformation`)."""
    if callable(lam_over_eta_p):
        return ufl.tr(lam_over_eta_p(tau))
    c = fem.Constant(tau.function_space.mesh, float(lam_over_eta_p))
    return 2 + c * ufl.tr(tau)


def _points_grid(t: float, x: np.ndarray, disk: np.ndarray) -> str:
    """One time of the points x (rows) as an XDMF polyvertex grid with their disk numbers.

    The cells (one vertex each) are listed: without a connectivity, ParaView's Xdmf3 readers
    make the points but no cells, which its Points and Surface views then do not draw.
    """
    n = len(x)
    xyz = " ".join(f"{a:.17g} {b:.17g} 0" for a, b in x[:, :2])
    ids = " ".join(str(int(i)) for i in disk)
    cells = " ".join(map(str, range(n)))
    return (f'<Grid Name="points" GridType="Uniform"><Time Value="{t:.17g}"/>'
            f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1">'
            f'<DataItem Dimensions="{n} 1" NumberType="Int" Format="XML">{cells}</DataItem>'
            '</Topology>'
            f'<Geometry GeometryType="XYZ"><DataItem Dimensions="{n} 3" Format="XML">{xyz}'
            '</DataItem></Geometry><Attribute Name="disk" AttributeType="Scalar" '
            f'Center="Node"><DataItem Dimensions="{n}" NumberType="Int" Format="XML">{ids}'
            "</DataItem></Attribute></Grid>")


def _write_xdmf(path: Path, name: str, grids: list[str]) -> None:
    """Write a temporal collection of grids, replacing the file atomically."""
    text = ('<?xml version="1.0"?>\n<Xdmf Version="3.0"><Domain>'
            f'<Grid Name="{name}" GridType="Collection" CollectionType="Temporal">\n'
            + "\n".join(grids) + "\n</Grid></Domain></Xdmf>\n")
    replace_file(path, lambda f: f.write(text.encode()))
