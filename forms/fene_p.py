"""FENE-P law (2-D, in-plane conformation A, tr A = 2 at rest):

    A^nabla = -(f A - a I) / lam,   tau = eta_p / lam (f A - a I),
    f = L2 / (L2 - tr A),   a = L2 / (L2 - 2)   (tau = 0 at rest),

written for tau with B = f A = a I + lam/eta_p tau, f = 1 + tr B / L2 and
X = D ln f / Dt = (2 L:B - f (tr B - 2 a) / lam) / L2:

    d tau/dt + u.grad tau = eta_p/lam (L.B + B.L^T + X B) - f tau / lam.

L2 -> inf gives Oldroyd-B. Reference: R. B. Bird, P. J. Dotson, N. L. Johnson,
J. Non-Newtonian Fluid Mech. 7 (1980) 213-235; the tau form as in rheoTool's FENE-P
(F. Pimenta, M. A. Alves, rheoTool user guide).
"""

import ufl

PARAMETERS = {"L2": (100.0, "L2 > 2")}


def _b(tau, eta_p, lam, L2):
    return L2 / (L2 - 2) * ufl.Identity(2) + lam / eta_p * tau


def rate(tau, u, s, eta_p, lam, L2):
    L = ufl.grad(u)
    a = L2 / (L2 - 2)
    B = _b(tau, eta_p, lam, L2)
    f = 1 + ufl.tr(B) / L2
    X = (2 * ufl.inner(L, B) - f * (ufl.tr(B) - 2 * a) / lam) / L2
    r = eta_p / lam * (ufl.dot(L, B) + ufl.dot(B, L.T) + X * B) - f * tau / lam
    return ufl.inner(r, s) * ufl.dx


def conformation(tau, eta_p, lam, L2):
    """A = B / f."""
    B = _b(tau, eta_p, lam, L2)
    return B / (1 + ufl.tr(B) / L2)


def conformation_source(A, lam, L2):
    """The law's own equation: A^nabla = -(f A - a I) / lam."""
    f = L2 / (L2 - ufl.tr(A))
    return -(f * A - L2 / (L2 - 2) * ufl.Identity(2)) / lam


def stress(A, eta_p, lam, L2):
    """tau = eta_p / lam (f A - a I)."""
    f = L2 / (L2 - ufl.tr(A))
    return eta_p / lam * (f * A - L2 / (L2 - 2) * ufl.Identity(2))


def check(eta_p, lam, L2=100.0):
    if not lam > 0:
        raise ValueError(f"relaxation time lam = {lam} must be > 0 for FENE-P")
    if not eta_p > 0:
        raise ValueError(f"polymer viscosity eta_p = {eta_p} must be > 0 for FENE-P")


def dt_limit(lam, L2=100.0):
    """AB2 relaxation at the rest state's fastest rate: the trace of B = a I + lam/eta_p tau
    relaxes at a^2 / lam (f = a there, and X adds 2a/L2 = a - 1 times it), so
    dt <= lam / (2 a^2), a = L2 / (L2 - 2): lam/2 as L2 -> inf, and small near L2 = 2."""
    a = L2 / (L2 - 2)
    return lam / (2 * a * a)
