"""The sliding bi-periodic constraint rows (32), (33) and the reference velocity.

Rows act on the monolithic velocity unknowns and are added to the assembled blocks by
:mod:`fdsusp.fem.solvers.direct`:

- lambda_h, nodal collocation between Gamma4 and Gamma2: u(0, y_k) - u(L, y_k) = 0 at every
  velocity node y_k, except the x row at one node, which is redundant with incompressibility and
  so fixes the pressure level (docs/model.md, Frame);
- lambda_v, continuous piecewise linear on Gamma3 and periodic (the hat of the corner node
  wraps around x = 0, L), the mortar (33)
  int mu (u(x, H) - u((x - shift)*, 0)) dx = int mu f dx, integrated exactly over the pieces
  where top edges overlap shifted bottom edges (wrap-around at x = L included);
- the reference u(0, H/2) = 0;
- the DEVSS variable e (Q1) tied the same way, without a jump (its gradient-like field does
  not jump across the sliding sides): e(0, y_k) - e(L, y_k) = 0 at every node (fixed rows),
  and the mortar int mu (e(x, H) - e((x - shift)*, 0)) dx = 0 with the same periodic
  multiplier space (moving rows).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from fdsusp.fem.boundary import SideNodes
from fdsusp.model import overlap
from fdsusp.model.frame import LeesEdwards

__all__ = ["Constraints", "fixed_rows", "mortar_rows", "rigid_rings", "sliding_periodic"]


@dataclass
class Rings:
    """Where the rigid-ring rows (41) and the bodies' unknowns sit among the rows.

    Attributes:
        rows: Per body, (M, 2) rows of its collocation multipliers (x, y).
        unknowns: (N, 3) positions of U_x, U_y, omega of each body in the multiplier block.
        moved: Per body, (M, 2) x - x' of its collocation points (zero unless relocated).
    """

    rows: list
    unknowns: np.ndarray
    moved: list


@dataclass
class Constraints:
    """Constraint rows B u = g and where each multiplier sits.

    Attributes:
        B: (m, N) sparse rows in monolithic numbering.
        g: (m,) right-hand side.
        h_rows: The lambda_h rows; h_node, h_comp: their left node and component.
        v_rows: (num_top_vertices, 2) row of each lambda_v nodal value (x, y); the last
            vertex (x = L) has the row of the first (x = 0): the multiplier is periodic.
        ref: The two rows of the reference velocity.
        e_rows: The rows tying the DEVSS variable e across Gamma4/Gamma2 (empty without e).
        D: Coupling among the multiplier-block unknowns (the body velocities), if any.
        rings: Where the rows of the rigid bodies sit (:func:`rigid_rings`), if any.
    """

    B: sp.csr_matrix
    g: np.ndarray
    h_rows: np.ndarray
    h_node: np.ndarray
    h_comp: np.ndarray
    v_rows: np.ndarray
    ref: np.ndarray
    e_rows: np.ndarray
    D: sp.csr_matrix | None = None
    rings: Rings | None = None

    @property
    def fixed(self) -> np.ndarray:
        """Positions of the rows that do not change in time, built first by
        :func:`fixed_rows`: lambda_h, the reference velocity and e's tie across Gamma4/Gamma2.
        The others (the mortars at the shift, the rings, the disk unknowns) move."""
        return np.concatenate([self.h_rows, self.ref, self.e_rows])


def _coo(rows, cols, vals, shape):
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=shape).tocsr()


def fixed_rows(left: SideNodes, right: SideNodes, H: float, N: int,
               pressure_level: bool = True,
               e_sides: tuple[SideNodes, SideNodes] | None = None) -> Constraints:
    """The rows that do not change in time: lambda_h, the reference velocity and the tie of
    the DEVSS variable e across Gamma4/Gamma2.

    Args:
        left, right: Velocity nodes on Gamma4 and Gamma2.
        H: Cell height.
        N: Number of monolithic unknowns (the columns).
        pressure_level: Drop the redundant lambda_h x row (False keeps it, and the saddle
            matrix is then singular: a check of the redundancy).
        e_sides: (left, right) nodes of e on Gamma4 and Gamma2, or None (no e).
    """
    for a, b in ((left, right), *([e_sides] if e_sides else [])):
        if not np.allclose(a.coord, b.coord, atol=1e-9 * H):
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
    # reference velocity u(0, H/2) = 0
    kref = int(np.argmin(np.abs(left.coord - H / 2)))
    ref = r + np.arange(2)
    for c in range(2):
        rows.append([r])
        cols.append([left.rows[kref, c]])
        vals.append([1.0])
        g.append(0.0)
        r += 1
    # e: nodal collocation at every node and component (no row is redundant: e enters no
    # other row)
    e0 = r
    if e_sides:
        el, er = e_sides
        for a, b in zip(el.rows.ravel(), er.rows.ravel()):
            rows.append([r, r])
            cols.append([a, b])
            vals.append([1.0, -1.0])
            g.append(0.0)
            r += 1
    return Constraints(_coo(rows, cols, vals, (r, N)), np.asarray(g), h_rows,
                       np.asarray(h_node), np.asarray(h_comp), np.zeros((0, 2), dtype=int), ref,
                       np.arange(e0, r))


def _mortar(target: SideNodes, source: SideNodes, degree: int, seg: overlap.Segments, st, sb, w,
            mu_rows: np.ndarray):
    """The entries of int mu_a (v(x, H) - v((x - shift)*, 0)) dx, mu_a the periodic hats of
    the top vertices, for every component of a Lagrange field of the given degree.

    Args:
        target, source: The field's nodes on Gamma3 and Gamma1.
        degree: The field's degree along the sides (2: Q2, 1: Q1).
        seg, st, sb, w: The overlap pieces and their Gauss points (:mod:`fdsusp.model.overlap`).
        mu_rows: (num_top_vertices - 1, bs) the row of each multiplier value.

    Returns:
        Lists rows, cols, vals.
    """
    nmu, bs = mu_rows.shape
    mu = overlap.p1_basis(st)                 # (2, nseg, nq)
    basis = overlap.q2_basis if degree == 2 else overlap.p1_basis
    rows, cols, vals = [], [], []
    for side, s, edge, sign in ((target, st, seg.target, 1.0), (source, sb, seg.source, -1.0)):
        psi = basis(s)                        # (degree + 1, nseg, nq)
        nodes = side.edges(degree)[edge]      # (nseg, degree + 1)
        # m[a, b, seg] = int mu_a psi_b over the piece
        mass = np.einsum("asq,bsq,sq->abs", mu, psi, w)
        for a in range(2):
            for b in range(degree + 1):
                for c in range(bs):
                    rows.append(mu_rows[(seg.target + a) % nmu, c])
                    cols.append(side.rows[nodes[:, b], c])
                    vals.append(sign * mass[a, b])
    return rows, cols, vals


def mortar_rows(cons: Constraints, top: SideNodes, bottom: SideNodes, top_vertices: np.ndarray,
                bottom_vertices: np.ndarray, frame: LeesEdwards,
                e_sides: tuple[SideNodes, SideNodes] | None = None) -> Constraints:
    """Add the moving rows of the sliding sides: the mortar lambda_v (33) at the frame's
    shift, with its velocity jump f_x = rate * H on the right-hand side, and the mortar of e,
    without a jump.

    The multipliers are continuous, piecewise linear on the top edges and periodic: the hat
    of the corner vertex is one function across x = 0, L, as every other vertex's across its
    two edges (so the rows are the same wherever the cell's sides x = 0, L fall).

    Args:
        cons: The rows so far (:func:`fixed_rows`).
        top, bottom: Velocity nodes on Gamma3 and Gamma1.
        top_vertices, bottom_vertices: Edge ends along Gamma3 and Gamma1.
        frame: The Lees-Edwards frame.
        e_sides: (top, bottom) nodes of e on Gamma3 and Gamma1, or None (no e).
    """
    r, N = cons.B.shape
    nmu = len(top_vertices) - 1               # the periodic hats
    seg = overlap.segments(top_vertices, bottom_vertices, frame.shift, frame.L)
    st, sb, w = seg.local(top_vertices, bottom_vertices, frame.shift, frame.L)
    mu_rows = np.arange(2 * nmu).reshape(nmu, 2)
    rows, cols, vals = _mortar(top, bottom, 2, seg, st, sb, w, mu_rows)
    m = 2 * nmu
    if e_sides:
        bs = e_sides[0].rows.shape[1]
        e_rows = m + np.arange(bs * nmu).reshape(nmu, bs)
        more = _mortar(e_sides[0], e_sides[1], 1, seg, st, sb, w, e_rows)
        rows, cols, vals = rows + more[0], cols + more[1], vals + more[2]
        m += bs * nmu
    gv = np.zeros(m)
    mu_int = np.einsum("asq,sq->as", overlap.p1_basis(st), w)
    for a in range(2):
        np.add.at(gv, mu_rows[(seg.target + a) % nmu, 0], mu_int[a] * frame.jump)
    Bv = _coo(rows, cols, vals, (m, N))
    v_rows = r + mu_rows[np.arange(nmu + 1) % nmu]
    return replace(cons, B=sp.vstack([cons.B, Bv]).tocsr(), g=np.concatenate([cons.g, gv]),
                   v_rows=v_rows)


def sliding_periodic(left: SideNodes, right: SideNodes, top: SideNodes, bottom: SideNodes,
                     top_vertices: np.ndarray, bottom_vertices: np.ndarray, frame: LeesEdwards,
                     N: int, pressure_level: bool = True, e_nodes: dict | None = None,
                     e_mortar: bool = True) -> Constraints:
    """All rows of the particle-free cell: :func:`fixed_rows`, then :func:`mortar_rows`.

    Args:
        e_nodes: The nodes of e on the sides, by name ("left", "right", "top", "bottom"), or
            None (no e: the Newtonian fluid).
        e_mortar: Tie e across the sliding sides too (its mortar, without a jump; the model's,
            docs/model.md, "The DEVSS variable across the sides"). False leaves e's traces on
            Gamma3 and Gamma1 free (a check of what the tie changes).
    """
    e = e_nodes or {}
    cons = fixed_rows(left, right, frame.H, N, pressure_level,
                      (e["left"], e["right"]) if e else None)
    return mortar_rows(cons, top, bottom, top_vertices, bottom_vertices, frame,
                       (e["top"], e["bottom"]) if e and e_mortar else None)


def rigid_rings(cons: Constraints, disks, points, frame: LeesEdwards) -> Constraints:
    """Add the rigid-ring rows (41), (36) of every disk, and its unknowns U_i, omega_i.

    At each collocation point x_k of disk i, relocated to x'_k by (25):
    u(x'_k) - U_i - omega_i k x (x_k - X_i) = f'_k, with f' = (-zone * jump, 0). The force-
    and torque-free rows are the transposed U, omega columns, so the matrix stays symmetric;
    an external force on a disk (``disks.forces``) is the right-hand side of its force rows.

    Args:
        cons: The rows of the cell.
        disks: The bodies (:class:`fdsusp.model.bodies.Bodies`).
        points: A :class:`fdsusp.fem.collocation.PointRows` of the velocity space.
        frame: As in :func:`sliding_periodic`.
    """
    m0, N = cons.B.shape
    npts = int(np.sum(disks.points))
    mp = 2 * npts
    unknowns = m0 + mp + np.arange(3 * len(disks)).reshape(-1, 3)
    rows, cols, vals = [], [], []
    drows, dcols, dvals = [], [], []
    g = np.zeros(mp + 3 * len(disks))
    p_rows, p_moved = [], []
    r = m0
    for i in range(len(disks)):
        x = disks.ring(i)
        xr, zone = frame.relocate(x)
        c, v = points.evaluate(xr)                       # (M, nb, 2), (M, nb)
        M = len(x)
        rr = r + np.arange(2 * M).reshape(M, 2)
        for comp in range(2):
            rows.append(np.repeat(rr[:, comp], c.shape[1]))
            cols.append(c[:, :, comp].ravel())
            vals.append(v.ravel())
        d = x - disks.centers[i]
        Ux, Uy, om = unknowns[i]
        # -U - omega k x d, with k x d = (-d_y, d_x)
        for rowc, col, val in ((rr[:, 0], Ux, -1.0), (rr[:, 1], Uy, -1.0),
                               (rr[:, 0], om, d[:, 1]), (rr[:, 1], om, -d[:, 0])):
            val = np.broadcast_to(val, rowc.shape)
            drows += [rowc, np.full_like(rowc, col)]
            dcols += [np.full_like(rowc, col), rowc]
            dvals += [val, val]
        g[rr[:, 0] - m0] = -zone * frame.jump
        # the force row -sum_k lambda_k = F: the fluid balances the external force F on disk i
        g[unknowns[i, :2] - m0] = disks.forces[i]
        p_rows.append(rr)
        p_moved.append(x - xr)
        r += 2 * M
    m = m0 + mp + 3 * len(disks)
    Bp = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(m, N)).tocsr()
    B = sp.vstack([cons.B, Bp[m0:]]).tocsr()
    D = sp.coo_matrix((np.concatenate(dvals), (np.concatenate(drows), np.concatenate(dcols))),
                      shape=(m, m)).tocsr()
    return replace(cons, B=B, g=np.concatenate([cons.g, g]), D=D,
                   rings=Rings(p_rows, unknowns, p_moved))
