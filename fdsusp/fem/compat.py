"""The one place that knows DOLFINx versions (0.5.2 of Debian 12, 0.9 of Debian 13).

Everything is decided by feature tests, never by version strings. The rest of fdsusp sees only
UFL, petsc4py and the functions here.
"""

from __future__ import annotations

from petsc4py import PETSc

import dolfinx.fem.petsc  # noqa: F401  (0.9 does not import it with dolfinx.fem)
import numpy as np
import ufl
from dolfinx import fem, io

__all__ = [
    "LEGACY",
    "assemble_block_vector",
    "block_matrix",
    "block_vector",
    "broken_mesh",
    "cell_dofs",
    "cell_geometry",
    "evaluate",
    "form",
    "function_space",
    "interpolate_expr",
    "interpolation_points",
    "xdmf_file",
]

#: DOLFINx before the ``functionspace`` API (0.5.x): old element classes, symmetric-tensor
#: interpolation bug, ``jit_params`` keywords.
LEGACY = not hasattr(fem, "functionspace")


def function_space(msh, family: str, degree: int, shape: tuple | None = None,
                   symmetric: bool = False) -> fem.FunctionSpace:
    """A scalar, vector or (symmetric) tensor finite element space on ``msh``.

    Args:
        msh: The mesh.
        family: Element family, for example "Lagrange", "DQ", "DPC", "DG".
        degree: Polynomial degree.
        shape: Value shape, None for a scalar.
        symmetric: For a square tensor shape, store only the independent components.
    """
    if not LEGACY:
        if shape is None:
            return fem.functionspace(msh, (family, degree))
        if symmetric:
            return fem.functionspace(msh, (family, degree, shape, True))
        return fem.functionspace(msh, (family, degree, shape))
    c = msh.ufl_cell()
    if shape is None:
        el = ufl.FiniteElement(family, c, degree)
    elif len(shape) == 1:
        el = ufl.VectorElement(family, c, degree, dim=shape[0])
    elif symmetric:
        el = ufl.TensorElement(family, c, degree, shape=shape, symmetry=True)
    else:
        # basix 0.5 leaves `symmetric` out of the JIT signature: a distinct variant keeps a full
        # tensor space from reusing a compiled symmetric one (same basis for degree <= 2).
        el = ufl.TensorElement(family, c, degree, shape=shape, variant="equispaced")
    return fem.FunctionSpace(msh, el)


def form(f, jit_options: dict | None = None, form_compiler_options: dict | None = None):
    """Compile a UFL form (or nested list of forms)."""
    if LEGACY:
        return fem.form(f, jit_params=jit_options or {},
                        form_compiler_params=form_compiler_options or {})
    return fem.form(f, jit_options=jit_options or {},
                    form_compiler_options=form_compiler_options or {})


def block_matrix(a) -> PETSc.Mat:
    """The assembled monolithic matrix of a nested list of bilinear forms, no boundary
    conditions (numbered rank by rank, space by space: :mod:`fdsusp.fem.numbering`). After 0.9,
    ``assemble_matrix(a, kind="mpi")`` replaces ``assemble_matrix_block``."""
    K = fem.petsc.assemble_matrix_block(a, bcs=[])
    K.assemble()
    return K


def block_vector(F) -> PETSc.Vec:
    """A monolithic vector for a list of linear forms (as :func:`block_matrix` numbers)."""
    return fem.petsc.create_vector_block(F)


def assemble_block_vector(b: PETSc.Vec, F, a) -> None:
    """Assemble the linear forms F into b (zeroed first), no boundary conditions."""
    with b.localForm() as loc:
        loc.set(0.0)
    fem.petsc.assemble_vector_block(b, F, a, bcs=[])


def cell_dofs(V) -> np.ndarray:
    """Dof (block) numbers of every local cell as a (num_cells, dofs_per_cell) array."""
    dl = V.dofmap.list
    if hasattr(dl, "array"):  # AdjacencyList
        nc = V.mesh.topology.index_map(V.mesh.topology.dim).size_local \
            + V.mesh.topology.index_map(V.mesh.topology.dim).num_ghosts
        return dl.array.reshape(nc, -1)
    return np.asarray(dl)


def cell_geometry(msh, cells) -> np.ndarray:
    """(len(cells), nodes, gdim) coordinates of the geometry nodes of local cells."""
    dm = msh.geometry.dofmap
    if hasattr(dm, "links"):                     # 0.5: an AdjacencyList
        nodes = np.asarray(dm.array).reshape(-1, dm.offsets[1] - dm.offsets[0])
    else:
        nodes = np.asarray(dm)
    return msh.geometry.x[nodes[np.asarray(cells)], :msh.geometry.dim]


def interpolation_points(V) -> np.ndarray:
    """Reference interpolation points of V's element (a method before 0.10, then a property)."""
    p = V.element.interpolation_points
    return p() if callable(p) else p


def evaluate(expr, X: np.ndarray, msh, cells: np.ndarray) -> np.ndarray:
    """A UFL expression at the reference points X (k, tdim) of local cells: (cells, k, ...)
    (``Expression.eval`` takes the mesh first after 0.5)."""
    e = fem.Expression(expr, X)
    cells = np.asarray(cells, dtype=np.int32)
    values = e.eval(cells) if LEGACY else e.eval(msh, cells)
    return np.asarray(values).reshape(len(cells), len(X), *ufl.shape(expr))


def _is_symmetric(V) -> bool:
    shape = V.ufl_element().value_shape() if callable(V.ufl_element().value_shape) \
        else V.ufl_element().value_shape
    return len(shape) == 2 and V.dofmap.index_map_bs == shape[0] * (shape[0] + 1) // 2


def interpolate_expr(u: fem.Function, expr):
    """Interpolate a UFL expression into ``u``, right for symmetric tensor spaces too; returns
    a function without arguments that interpolates it again (the expression compiled once:
    building an Expression costs a JIT-cache lookup, several ms).

    DOLFINx 0.5 stores rows 0, 1, 2 of the evaluated 2x2 tensor for a symmetric space and so
    loses s11; it is fed [[s00, s01], [s11, s11]] instead.
    """
    V = u.function_space
    # a zero on the mesh gives constant expressions the domain that Expression needs
    shape = tuple(ufl.shape(expr))
    expr = expr + fem.Constant(V.mesh, np.zeros(shape, dtype=PETSc.ScalarType))
    if LEGACY and _is_symmetric(V):
        expr = ufl.as_matrix([[expr[0, 0], expr[0, 1]], [expr[1, 1], expr[1, 1]]])
    e = fem.Expression(expr, interpolation_points(V))

    def again() -> None:
        u.interpolate(e)
    again()
    return again


def broken_mesh(msh, name: str = "cells"):
    """The owned quadrilaterals of ``msh``, each with its own four vertices, kept on their rank
    (no ghosts, local order possibly changed): a Q1 function on it is a DQ1 function of msh.

    The partitioner keeps every cell where it is; 0.5 calls it with (comm, parts, tdim, cells,
    ghost mode), 0.9 with (comm, parts, cell types, [cells]); 0.9 takes a basix element where
    0.5 takes a UFL mesh.
    """
    from dolfinx import graph, mesh

    nc = msh.topology.index_map(msh.topology.dim).size_local
    x = cell_geometry(msh, np.arange(nc)).reshape(-1, msh.geometry.dim)
    first = msh.topology.index_map(msh.topology.dim).local_range[0]
    cells = (4 * (first + np.arange(nc, dtype=np.int64)))[:, None] + np.arange(4)
    rank = msh.comm.rank
    adjacency = getattr(graph, "adjacencylist", None) or graph.create_adjacencylist

    def keep(comm, parts, kind, local, *ghost_mode):
        return adjacency(np.full(nc, rank, dtype=np.int32))

    if LEGACY:
        domain = ufl.Mesh(ufl.VectorElement("Lagrange", ufl.quadrilateral, 1))
        b = mesh.create_mesh(msh.comm, cells, x, domain, ghost_mode=mesh.GhostMode.none,
                             partitioner=keep)
    else:
        import basix.ufl

        domain = basix.ufl.element("Lagrange", "quadrilateral", 1,
                                   shape=(msh.geometry.dim,))
        b = mesh.create_mesh(msh.comm, cells, x, domain, partitioner=keep)
    b.name = name
    return b


def rectangle(comm, corners, n: list[int], destinations):
    """A quadrilateral mesh of a rectangle, its cells sent where ``destinations`` says.

    ``destinations(cells, parts)`` takes every rank's cells (their vertex numbers, in the
    input order) and returns, for each, its rank followed by the ranks that ghost it. 0.5 calls
    the partitioner with (comm, parts, tdim, cells, ghost mode), 0.9 with (comm, parts, cell
    types, [cells]).
    """
    from dolfinx import graph, mesh

    adjacency = getattr(graph, "adjacencylist", None) or graph.create_adjacencylist

    def partition(comm, parts, kind, local, *ghost_mode):
        mine = np.asarray(local.array if LEGACY else local[0], dtype=np.int64).reshape(-1, 4)
        every = comm.allgather(mine)
        first = sum(len(c) for c in every[:comm.rank])
        dest = destinations(np.concatenate(every), parts)[first:first + len(mine)]
        offsets = np.cumsum([0] + [len(d) for d in dest], dtype=np.int32)
        data = np.concatenate([np.zeros(0, np.int32)] + [np.asarray(d, np.int32) for d in dest])
        return adjacency(data, offsets)

    return mesh.create_rectangle(comm, [np.asarray(c, dtype=float) for c in corners], n,
                                 cell_type=mesh.CellType.quadrilateral, partitioner=partition)


def xdmf_file(comm, path: str) -> io.XDMFFile:
    """An XDMF file opened for writing (Q1 and DG0 fields write right on every version)."""
    return io.XDMFFile(comm, path, "w")
