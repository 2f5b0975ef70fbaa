"""A test-side constitutive module: no source, so the stress is only transported,
d tau/dt + u . grad tau = 0 (same interface as forms/oldroyd_b.py)."""

import ufl
from ufl.domain import extract_unique_domain


def rate(tau, u, s, eta_p, lam):
    return ufl.inner(ufl.zero((2, 2)), s) * ufl.dx(domain=extract_unique_domain(s))


def check(eta_p, lam):
    pass
