"""The four sides of the cell and the data living on them, gathered over all ranks.

Sides follow the paper: Gamma1 bottom (y = 0), Gamma2 right (x = L), Gamma3 top (y = H),
Gamma4 left (x = 0). Side data are O(n) numbers, so every rank holds all of them: the sliding,
non-conforming couplings then need no point location across ranks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fdsusp.fem.compat import cell_dofs

__all__ = ["sides", "Side", "SideNodes", "SideTrace", "side_vertices"]


@dataclass(frozen=True)
class Side:
    """A side: the coordinate that runs along it (0: x, 1: y) and its fixed level."""

    name: str
    along: int
    level: float
    period: float

    def on(self, x: np.ndarray, tol: float) -> np.ndarray:
        """Mask of the points x (rows) that lie on the side."""
        return np.abs(x[:, 1 - self.along] - self.level) < tol


def sides(L: float, H: float) -> dict[str, Side]:
    """The four sides of [0, L] x [0, H]."""
    return {"bottom": Side("bottom", 0, 0.0, L), "right": Side("right", 1, L, H),
            "top": Side("top", 0, H, L), "left": Side("left", 1, 0.0, H)}


def _tol(side: Side) -> float:
    return 1e-9 * side.period


def side_vertices(msh, side: Side, comm) -> np.ndarray:
    """Sorted coordinates, along the side, of the mesh vertices on it (all ranks)."""
    x = msh.geometry.x
    mine = x[side.on(x, _tol(side)), side.along]
    allx = np.sort(np.concatenate(comm.allgather(mine)))
    keep = np.concatenate([[True], np.diff(allx) > _tol(side)])
    return allx[keep]


@dataclass
class SideNodes:
    """The Lagrange nodes of a vector space on one side, ordered along it.

    Attributes:
        coord: (num_nodes,) coordinate along the side.
        rows: (num_nodes, bs) monolithic global index of each component.
    """

    coord: np.ndarray
    rows: np.ndarray

    @classmethod
    def build(cls, V, rows, side: Side, comm) -> SideNodes:
        """Gather the nodes of V on ``side``; ``rows`` are V's monolithic indices."""
        bs = V.dofmap.index_map_bs
        x = V.tabulate_dof_coordinates()
        on = np.flatnonzero(side.on(x, _tol(side)))
        mine = np.column_stack([x[on, side.along], rows.reshape(-1, bs)[on]])
        allrows = np.vstack(comm.allgather(mine))
        _, first = np.unique(allrows[:, 1], return_index=True)
        allrows = allrows[first]
        allrows = allrows[np.argsort(allrows[:, 0], kind="stable")]
        return cls(allrows[:, 0], allrows[:, 1:].astype(np.int64))

    def edges(self, degree: int = 2) -> np.ndarray:
        """(num_edges, degree + 1) node positions of each edge, in order along it (for degree
        2: vertex, midpoint, vertex; for degree 1: its two vertices)."""
        ne = (len(self.coord) - 1) // degree
        return degree * np.arange(ne)[:, None] + np.arange(degree + 1)


class SideTrace:
    """Traces of a discontinuous Q1 field on the edges of one side, gathered on all ranks.

    On an edge the trace is linear, fixed by the values of the owning cell's two dofs at the
    edge's vertices. ``lo`` and ``hi`` (dof blocks at the lower and upper vertex) describe
    the owned boundary cells of this rank; ``edge`` is their edge number.
    """

    def __init__(self, S, side: Side, vertices: np.ndarray, comm):
        self.side, self.vertices, self.comm = side, vertices, comm
        self.bs = S.dofmap.index_map_bs
        tdim = S.mesh.topology.dim
        ncell = S.mesh.topology.index_map(tdim).size_local
        dofs = cell_dofs(S)[:ncell]
        x = S.tabulate_dof_coordinates()
        on = side.on(x[dofs.ravel()], _tol(side)).reshape(dofs.shape)
        cells = np.flatnonzero(on.sum(axis=1) == 2)
        pair = np.array([dofs[c][on[c]] for c in cells], dtype=np.int64).reshape(-1, 2)
        t = x[pair, side.along]
        swap = t[:, 0] > t[:, 1]
        pair[swap] = pair[swap][:, ::-1]
        self.lo, self.hi = pair[:, 0], pair[:, 1]
        mid = 0.5 * (x[self.lo, side.along] + x[self.hi, side.along])
        self.edge = np.searchsorted(vertices, mid) - 1

    def gather(self, values: np.ndarray) -> np.ndarray:
        """All edge traces: (num_edges, 2, bs) values at the lower and upper vertex.

        Args:
            values: The field's local dof array (``u.x.array``).
        """
        v = values.reshape(-1, self.bs)
        mine = np.hstack([self.edge[:, None], v[self.lo], v[self.hi]])
        allv = np.vstack(self.comm.allgather(mine))
        out = np.empty((len(self.vertices) - 1, 2, self.bs))
        idx = allv[:, 0].astype(np.int64)
        out[idx, 0] = allv[:, 1:1 + self.bs]
        out[idx, 1] = allv[:, 1 + self.bs:]
        return out
