"""What a run writes into its folder.

- ``parameters.json``: the parameters (enough to repeat the run) and facts of the machine;
- ``timeseries.csv``: one row per step, flushed as it is written, so a stopped run stays valid;
- ``fields.xdmf`` (+ ``.h5``): u, p, tau_p, tr A and the disks (1 in cells whose centre lies
  in a disk) over time, for ParaView's XDMF reader;
- ``rings.xdmf`` (with disks): the collocation points where the solver puts them (relocated
  into the cell), with the disk number, at the same times; plain XML, rewritten whole at each
  write so that it stays valid.
  XDMF holds only vertex (Q1) and cell (DG0) values on every DOLFINx version, so u is written
  at the vertices (exact there) and p, tau_p, tr A as cell means (exact for P1 and Q1 on
  rectangles); tensors as 3x3, the shape ParaView reads.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np
import ufl
from dolfinx import fem

from fdsusp import compat

__all__ = ["COLUMNS", "RunOutput", "trace_A"]

COLUMNS = ["time", "strain", "shift", "shear_rate", "sigma11", "sigma22", "sigma12", "sigma12_h",
           "N1", "eta_r", "psi1_r"]


class RunOutput:
    """The files of one run, opened on creation.

    Args:
        folder: Output folder (created).
        comm: Communicator; rank 0 writes the text files.
        columns: Time-series columns.
    """

    def __init__(self, folder, comm, columns=COLUMNS):
        self.folder, self.comm, self.columns = Path(folder), comm, list(columns)
        if comm.rank == 0:
            self.folder.mkdir(parents=True, exist_ok=True)
        comm.barrier()
        self._csv = None
        if comm.rank == 0:
            self._file = open(self.folder / "timeseries.csv", "w", newline="")
            self._csv = csv.writer(self._file)
            self._csv.writerow(self.columns)
            self._file.flush()
        self._xdmf = None

    def row(self, values: dict) -> None:
        """Append one row of the time series."""
        if self._csv is not None:
            self._csv.writerow([f"{values[c]:.17g}" for c in self.columns])
            self._file.flush()

    def open_fields(self, msh, u, p, tau, lam_over_eta_p: float | None, inside=None,
                    rings=None) -> None:
        """Prepare the field output of u (vector), p, tau (symmetric 2x2), tr A, and with
        ``inside`` (a mask function of points) the cells whose centres lie in a disk, with
        ``rings`` (a function giving the collocation points and their disk numbers) the
        points."""
        self._xdmf = compat.xdmf_file(self.comm, str(self.folder / "fields.xdmf"))
        self._xdmf.write_mesh(msh)
        W1 = compat.function_space(msh, "Lagrange", 1, (msh.geometry.dim,))
        D0 = compat.function_space(msh, "DG", 0)
        T0 = compat.function_space(msh, "DG", 0, (3, 3))
        self._u = fem.Function(W1, name="u")
        self._fields = [(self._u, None, u)]
        if p is not None:
            f = fem.Function(D0, name="p")
            self._fields.append((f, p, None))
        if tau is not None:
            t = tau
            f = fem.Function(T0, name="tau_p")
            self._fields.append((f, ufl.as_matrix([[t[0, 0], t[0, 1], 0], [t[1, 0], t[1, 1], 0],
                                                   [0, 0, 0]]), None))
            if lam_over_eta_p is not None:
                f = fem.Function(D0, name="trA")
                self._fields.append((f, trace_A(t, lam_over_eta_p), None))
        self._inside = None
        if inside is not None:
            self._inside = (fem.Function(D0, name="disks"), inside,
                            D0.tabulate_dof_coordinates()[:, :2])
        self._rings = rings
        self._frames: list[str] = []

    def fields(self, t: float) -> None:
        """Write the fields at time t."""
        for f, expr, src in self._fields:
            if src is not None:
                f.interpolate(src)
            else:
                compat.interpolate_expr(f, expr)
            self._xdmf.write_function(f, t)
        if self._inside is not None:
            f, inside, x = self._inside
            f.x.array[:] = inside(x).astype(float)
            self._xdmf.write_function(f, t)
        if self._rings is not None and self.comm.rank == 0:
            self._frames.append(_points_grid(t, *self._rings()))
            _write_xdmf(self.folder / "rings.xdmf", "rings", self._frames)

    def close(self) -> None:
        if self._csv is not None:
            self._file.close()
            self._csv = None
        if self._xdmf is not None:
            self._xdmf.close()
            self._xdmf = None


def trace_A(tau, lam_over_eta_p: float):
    """tr A = tr(I + lam/eta_p tau_p) of the 2-D conformation, as a UFL expression."""
    return 2 + lam_over_eta_p * ufl.tr(tau)


def _points_grid(t: float, x: np.ndarray, disk: np.ndarray) -> str:
    """One time of the points x (rows) as an XDMF polyvertex grid with their disk numbers."""
    n = len(x)
    xyz = " ".join(f"{a:.17g} {b:.17g} 0" for a, b in x[:, :2])
    ids = " ".join(str(int(i)) for i in disk)
    return (f'<Grid Name="points" GridType="Uniform"><Time Value="{t:.17g}"/>'
            f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1"/>'
            f'<Geometry GeometryType="XYZ"><DataItem Dimensions="{n} 3" Format="XML">{xyz}'
            '</DataItem></Geometry><Attribute Name="disk" AttributeType="Scalar" '
            f'Center="Node"><DataItem Dimensions="{n}" NumberType="Int" Format="XML">{ids}'
            "</DataItem></Attribute></Grid>")


def _write_xdmf(path: Path, name: str, grids: list[str]) -> None:
    """Write a temporal collection of grids, replacing the file atomically."""
    tmp = path.with_suffix(".xdmf.tmp")
    tmp.write_text('<?xml version="1.0"?>\n<Xdmf Version="3.0"><Domain>'
                   f'<Grid Name="{name}" GridType="Collection" CollectionType="Temporal">\n'
                   + "\n".join(grids) + "\n</Grid></Domain></Xdmf>\n")
    os.replace(tmp, path)
