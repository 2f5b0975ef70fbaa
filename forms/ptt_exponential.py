"""Exponential Phan-Thien--Tanner law: f tau + lam tau^box = 2 eta_p D,
f = exp(eps lam/eta_p tr tau).

tau^box = tau^nabla + xi (D.tau + tau.D) is the Gordon-Schowalter derivative, so

    d tau/dt + u.grad tau = L.tau + tau.L^T - xi (D.tau + tau.D) - (f tau - 2 eta_p D) / lam

(eps = xi = 0: Oldroyd-B). tr tau is the trace of the 2x2 in-plane stress. Reference:
N. Phan-Thien, J. Rheol. 22 (1978) 259-283.
"""

import ufl

PARAMETERS = {"epsilon": (0.0, "epsilon >= 0"), "xi": (0.0, "0 <= xi < 2")}


def rate(tau, u, s, eta_p, lam, epsilon, xi):
    L = ufl.grad(u)
    D = ufl.sym(L)
    f = ufl.exp(epsilon * lam / eta_p * ufl.tr(tau))
    r = (ufl.dot(L, tau) + ufl.dot(tau, L.T) - xi * (ufl.dot(D, tau) + ufl.dot(tau, D))
         - (f * tau - 2 * eta_p * D) / lam)
    return ufl.inner(r, s) * ufl.dx


def check(eta_p, lam, epsilon=0.0, xi=0.0):
    if not lam > 0:
        raise ValueError(f"relaxation time lam = {lam} must be > 0 for PTT")
    if not eta_p > 0:
        raise ValueError(f"polymer viscosity eta_p = {eta_p} must be > 0 for PTT")
