"""Giesekus law: tau + lam tau^nabla + (alpha lam / eta_p) tau . tau = 2 eta_p D.

    d tau/dt + u.grad tau = L.tau + tau.L^T - (tau - 2 eta_p D) / lam - (alpha / eta_p) tau.tau

with 0 <= alpha <= 1 the mobility factor (alpha = 0: Oldroyd-B). Reference: H. Giesekus,
J. Non-Newtonian Fluid Mech. 11 (1982) 69-109; R. B. Bird, R. C. Armstrong, O. Hassager,
Dynamics of Polymeric Liquids vol. 1, 2nd ed. (1987), section 4.5.
"""

import ufl

PARAMETERS = {"alpha": (0.0, "0 <= alpha <= 1")}


def rate(tau, u, s, eta_p, lam, alpha):
    """Oldroyd-B's source minus the quadratic Giesekus term."""
    L = ufl.grad(u)
    r = (ufl.dot(L, tau) + ufl.dot(tau, L.T) - (tau - 2 * eta_p * ufl.sym(L)) / lam
         - alpha / eta_p * ufl.dot(tau, tau))
    return ufl.inner(r, s) * ufl.dx


def conformation_source(A, lam, alpha):
    r"""The law for A = I + lam/eta_p tau: A^nabla = S(A),

    .. math:: S(A) = -\frac{1}{\lambda}\left[(A - I) + \alpha (A - I)^2\right].
    """
    X = A - ufl.Identity(2)
    return -(X + alpha * ufl.dot(X, X)) / lam


def check(eta_p, lam, alpha=0.0):
    if not lam > 0:
        raise ValueError(f"relaxation time lam = {lam} must be > 0 for Giesekus")
    if not eta_p > 0:
        raise ValueError(f"polymer viscosity eta_p = {eta_p} must be > 0 for Giesekus")
