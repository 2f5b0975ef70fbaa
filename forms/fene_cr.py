"""FENE-CR law (Chilcott-Rallison; 2-D, in-plane conformation A, tr A = 2 at rest):

    A^nabla = -f (A - I) / lam,   tau = eta_p / lam f (A - I),   f = L2 / (L2 - tr A),

written for tau with C = lam/eta_p tau = f (A - I), f = (L2 + tr C) / (L2 - 2) and
X = D ln f / Dt = (2 f div u + 2 L:C - f tr C / lam) / L2:

    d tau/dt + u.grad tau = L.tau + tau.L^T + f (2 eta_p D - tau) / lam + X tau.

In steady shear f is constant and the shear viscosity is eta_p at every rate; L2 -> inf gives
Oldroyd-B. Reference: M. D. Chilcott, J. M. Rallison, J. Non-Newtonian Fluid Mech. 29
(1988) 381-432.
"""

import ufl

PARAMETERS = {"L2": (100.0, "L2 > 2")}


def _f(tau, eta_p, lam, L2):
    return (L2 + lam / eta_p * ufl.tr(tau)) / (L2 - 2)


def rate(tau, u, s, eta_p, lam, L2):
    L = ufl.grad(u)
    f = _f(tau, eta_p, lam, L2)
    C = lam / eta_p * tau
    X = (2 * f * ufl.div(u) + 2 * ufl.inner(L, C) - f * ufl.tr(C) / lam) / L2
    r = ufl.dot(L, tau) + ufl.dot(tau, L.T) + f * (2 * eta_p * ufl.sym(L) - tau) / lam + X * tau
    return ufl.inner(r, s) * ufl.dx


def conformation(tau, eta_p, lam, L2):
    """A = I + C / f."""
    return ufl.Identity(2) + lam / eta_p * tau / _f(tau, eta_p, lam, L2)


def check(eta_p, lam, L2=100.0):
    if not lam > 0:
        raise ValueError(f"relaxation time lam = {lam} must be > 0 for FENE-CR")
    if not eta_p > 0:
        raise ValueError(f"polymer viscosity eta_p = {eta_p} must be > 0 for FENE-CR")


def dt_limit(lam, L2=100.0):
    """AB2 relaxation at the rest state's rate f / lam = a / lam: dt <= lam / (2 a),
    a = L2 / (L2 - 2): lam/2 as L2 -> inf, and small near L2 = 2."""
    return lam * (L2 - 2) / (2 * L2)
