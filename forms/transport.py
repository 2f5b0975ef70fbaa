"""Discontinuous Galerkin upwind transport of the polymer stress, the convective part of (31).

With the law's source r(tau, grad u) the stress obeys d tau/dt + u . grad tau = r; tested with
s element by element and upwinded,

    (d tau/dt, s) = -(u . grad tau, s) + sum_K int_{dK, u.n<0} (u.n) (tau - tau_ext) : s ds
                    + (r, s).

These functions give the terms of the right-hand side except (r, s), which is the law's.
"""

import ufl


def advection(tau, u, s):
    r"""Volume convection, .. math:: -(u\cdot\nabla\tau, s)."""
    return -ufl.inner(ufl.dot(ufl.grad(tau), u), s) * ufl.dx


def upwind_interior(tau, u, s, n):
    r"""Upwind jump on interior facets, each counted once, with u_n = u.n^+,

    .. math:: \int_F [\min(u_n,0)\, s^+ + \max(u_n,0)\, s^-] : (\tau^+ - \tau^-)\, dS.
    """
    un = ufl.dot(u("+"), n("+"))
    inflow_plus = (un - abs(un)) / 2
    inflow_minus = (un + abs(un)) / 2
    jump = tau("+") - tau("-")
    return ufl.inner(inflow_plus * s("+") + inflow_minus * s("-"), jump) * ufl.dS


def upwind_inflow(tau, tau_ext, u, s, n, ds):
    r"""Inflow through the cell boundary, the exterior stress taken at the periodic image,

    .. math:: \int_{\Gamma} \min(u\cdot n, 0)\, (\tau - \tau_{ext}) : s\, ds.
    """
    un = ufl.dot(u, n)
    return ufl.inner((un - abs(un)) / 2 * (tau - tau_ext), s) * ds
