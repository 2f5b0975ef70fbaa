"""A test-side constitutive module: no source, so the stress is only transported,
d tau/dt + u . grad tau = 0 (same interface as forms/oldroyd_b.py)."""

import ufl


def rate(tau, u, s, eta_p, lam):
    return ufl.inner(ufl.zero((2, 2)), s) * ufl.dx(domain=s.ufl_domain())


def check(eta_p, lam):
    pass
