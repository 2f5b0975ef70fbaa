"""The sliding bi-periodic constraint rows (32), (33) and the reference velocity.

Rows act on the monolithic velocity unknowns and are added to the assembled blocks by
:mod:`fdsusp.saddle`:

- lambda_h, nodal collocation between Gamma4 and Gamma2: u(0, y_k) - u(L, y_k) = 0 at every
  velocity node y_k, except the x row at one node, which is redundant with incompressibility and
  so fixes the pressure level (MODEL.md, Frame);
- lambda_v, continuous piecewise linear on Gamma3, the mortar (33)
  int mu (u(x, H) - u((x - shift)*, 0)) dx = int mu f dx, integrated exactly over the pieces
  where top edges overlap shifted bottom edges (wrap-around at x = L included);
- the reference u(0, H/2) = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from fdsusp import overlap
from fdsusp.boundary import SideNodes

__all__ = ["Constraints", "sliding_periodic"]


@dataclass
class Constraints:
    """Constraint rows B u = g and where each multiplier sits.

    Attributes:
        B: (m, N) sparse rows in monolithic numbering.
        g: (m,) right-hand side.
        h_rows: The lambda_h rows; h_node, h_comp: their left node and component.
        v_rows: (num_top_vertices, 2) row of each lambda_v nodal value (x, y).
        ref: The two rows of the reference velocity.
    """

    B: sp.csr_matrix
    g: np.ndarray
    h_rows: np.ndarray
    h_node: np.ndarray
    h_comp: np.ndarray
    v_rows: np.ndarray
    ref: np.ndarray

    @property
    def m(self) -> int:
        return self.B.shape[0]


def _coo(rows, cols, vals, shape):
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=shape).tocsr()


def sliding_periodic(left: SideNodes, right: SideNodes, top: SideNodes, bottom: SideNodes,
                     top_vertices: np.ndarray, bottom_vertices: np.ndarray, shift: float,
                     jump: float, L: float, H: float, N: int,
                     pressure_level: bool = True) -> Constraints:
    """Build all rows of the particle-free cell.

    Args:
        left, right, top, bottom: Velocity nodes on the four sides.
        top_vertices, bottom_vertices: Edge ends along Gamma3 and Gamma1.
        shift: Delta, the offset of the rows of cells above and below.
        jump: f_x = shear rate * H, the velocity jump from bottom to top.
        L, H: Cell size.
        N: Number of monolithic unknowns (the columns).
        pressure_level: Drop the redundant lambda_h x row (False keeps it, and the saddle
            matrix is then singular: a check of the redundancy).
    """
    if not np.allclose(left.coord, right.coord, atol=1e-9 * H):
        raise ValueError("the nodes of Gamma2 and Gamma4 do not face each other")
    nl = len(left.coord)
    rows, cols, vals, g = [], [], [], []
    r = 0

    # lambda_h: nodal collocation; the x row at node 1 is dropped (pressure level)
    h_node, h_comp = [], []
    for k in range(nl):
        for c in range(2):
            if pressure_level and c == 0 and k == 1:
                continue
            rows.append([r, r])
            cols.append([left.rows[k, c], right.rows[k, c]])
            vals.append([1.0, -1.0])
            h_node.append(k)
            h_comp.append(c)
            g.append(0.0)
            r += 1
    h_rows = np.arange(r)

    # lambda_v: mortar over exact overlaps
    nv = len(top_vertices)
    v_rows = r + np.arange(2 * nv).reshape(nv, 2)
    seg = overlap.segments(top_vertices, bottom_vertices, shift, L)
    st, sb, w = seg.local(top_vertices, bottom_vertices, shift, L)
    mu = overlap.p1_basis(st)                 # (2, nseg, nq)
    gv = np.zeros((nv, 2))
    for side, s, edge, sign in ((top, st, seg.target, 1.0), (bottom, sb, seg.source, -1.0)):
        psi = overlap.q2_basis(s)             # (3, nseg, nq)
        nodes = side.edges()[edge]            # (nseg, 3)
        # m[a, b, seg] = int mu_a psi_b over the piece
        mass = np.einsum("asq,bsq,sq->abs", mu, psi, w)
        for a in range(2):
            for b in range(3):
                for c in range(2):
                    rows.append(v_rows[seg.target + a, c])
                    cols.append(side.rows[nodes[:, b], c])
                    vals.append(sign * mass[a, b])
    mu_int = np.einsum("asq,sq->as", mu, w)
    for a in range(2):
        np.add.at(gv[:, 0], seg.target + a, mu_int[a] * jump)
    g.extend(gv.ravel())
    r += 2 * nv

    # reference velocity u(0, H/2) = 0
    kref = int(np.argmin(np.abs(left.coord - H / 2)))
    ref = r + np.arange(2)
    for c in range(2):
        rows.append([r])
        cols.append([left.rows[kref, c]])
        vals.append([1.0])
        g.append(0.0)
        r += 1

    B = _coo(rows, cols, vals, (r, N))
    return Constraints(B, np.asarray(g), h_rows, np.asarray(h_node), np.asarray(h_comp),
                       v_rows, ref)
