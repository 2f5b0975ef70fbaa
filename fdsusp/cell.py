"""The sliding bi-periodic cell: mesh, sides and their tags."""

from __future__ import annotations

import numpy as np
from dolfinx import mesh

from fdsusp.boundary import side_vertices, sides

__all__ = ["SIDE_TAGS", "Cell"]

#: Facet tags of the sides, numbered as the paper's Gamma_i.
SIDE_TAGS = {"bottom": 1, "right": 2, "top": 3, "left": 4}


class Cell:
    """A regular n x n quadrilateral mesh of [0, L] x [0, H].

    Attributes:
        msh: The mesh.
        sides: The four sides (:func:`fdsusp.boundary.sides`).
        vertices: Sorted vertex coordinates along each side (all ranks).
        facet_tags: Side facets tagged by :data:`SIDE_TAGS`.
        h: Cell width.
    """

    def __init__(self, comm, n: int, L: float = 1.0, H: float = 1.0):
        self.comm, self.n, self.L, self.H = comm, n, L, H
        self.msh = mesh.create_rectangle(comm, [np.array([0.0, 0.0]), np.array([L, H])],
                                         [n, n], cell_type=mesh.CellType.quadrilateral)
        tdim = self.msh.topology.dim
        self.msh.topology.create_connectivity(tdim - 1, tdim)
        self.sides = sides(L, H)
        self.vertices = {k: side_vertices(self.msh, s, comm) for k, s in self.sides.items()}
        self.h = min(L, H) / n
        idx, val = [], []
        for name, s in self.sides.items():
            f = mesh.locate_entities_boundary(
                self.msh, tdim - 1, lambda x, s=s: s.on(x.T, 1e-9 * s.period))
            idx.append(f)
            val.append(np.full(len(f), SIDE_TAGS[name], dtype=np.int32))
        facets, tags = np.concatenate(idx), np.concatenate(val)
        order = np.argsort(facets)
        self.facet_tags = mesh.meshtags(self.msh, tdim - 1, facets[order].astype(np.int32),
                                        tags[order])
