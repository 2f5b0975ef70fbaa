"""Momentum, continuity and DEVSS terms of the combined weak form, (28)-(30).

Each function takes UFL objects and returns one UFL form (:func:`cauchy_stress` the stress
expression these terms balance); nothing here creates DOLFINx objects, so every term can be
checked alone. The signs make the assembled block matrix symmetric (the continuity row is
multiplied by -1 with respect to the paper).
"""

import ufl


def D(u):
    """Rate of deformation D[u] = (grad u + grad u^T)/2."""
    return ufl.sym(ufl.grad(u))


def cauchy_stress(u, p, eta0, e=None, tau=None):
    r"""Discrete Cauchy stress of the fluid, .. math:: \sigma_h = -p I + 2\eta_0 D[u] - e + \tau_p.

    The momentum rows (28) say (sigma_h, D[v]) = 0: viscous + pressure + devss_momentum =
    polymer_load. The viscous term carries the whole eta0 = eta_s + eta_p and the DEVSS variable
    e = 2 eta_p D takes the polymer part out again. The Newtonian fluid has no e and no tau_p,
    sigma_h = -p I + 2 eta0 D[u] (docs/model.md).

    Args:
        u: Velocity.
        p: Pressure.
        eta0: Viscosity of the viscous term (eta_s + eta_p).
        e: DEVSS variable, or None (no DEVSS).
        tau: Polymer stress, or None (no polymer load).
    """
    sigma = -p * ufl.Identity(u.ufl_shape[0]) + 2 * eta0 * D(u)
    if e is not None:
        sigma = sigma - e
    if tau is not None:
        sigma = sigma + tau
    return sigma


def viscous(u, v, eta0):
    r"""Viscous term with the zero-shear viscosity, .. math:: (2\eta_0 D[u], D[v])."""
    return 2 * eta0 * ufl.inner(D(u), D(v)) * ufl.dx


def pressure(p, v):
    r"""Pressure term, .. math:: -(p, \nabla\cdot v)."""
    return -p * ufl.div(v) * ufl.dx


def continuity(u, q):
    r"""Incompressibility (29), sign flipped for symmetry, .. math:: -(q, \nabla\cdot u) = 0."""
    return -q * ufl.div(u) * ufl.dx


def devss_momentum(e, v):
    r"""DEVSS correction in the momentum equation (28), .. math:: -(e, D[v])."""
    return -ufl.inner(e, D(v)) * ufl.dx


def devss_rate(u, e_s):
    r"""Coupling of the DEVSS variable to the velocity (30), .. math:: -(e_s, D[u])."""
    return -ufl.inner(e_s, D(u)) * ufl.dx


def devss_mass(e, e_s, eta_p):
    r"""Projection mass of the DEVSS variable e = 2 eta_p D (30),
    .. math:: \frac{1}{2\eta_p} (e_s, e)."""
    return ufl.inner(e_s, e) / (2 * eta_p) * ufl.dx


def polymer_load(tau, v):
    r"""Polymer stress acting on the fluid, moved to the right-hand side of (28),
    .. math:: -(\tau_p, D[v]).

    (The paper prints +(tau_p, D[v]); with sigma = -pI + 2 eta_s D + tau_p the balance
    int sigma : D[v] = boundary terms gives the minus sign, which the start-up shear oracle
    confirms.)
    """
    return -ufl.inner(tau, D(v)) * ufl.dx
