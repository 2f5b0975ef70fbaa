"""The log-conformation form of a law: Psi = log A advanced instead of tau (Fattal &
Kupferman, JNNFM 123 (2004) 281; Hulsen, Fattal & Kupferman, JNNFM 127 (2005) 27-39).

A law with a conformation equation A^nabla = S(A) (S a function of A, so commuting with it)
gives, with grad u = Omega + B + N A^{-1} decomposed in A's eigenbasis,

    d Psi/dt + u . grad Psi = (Omega Psi - Psi Omega) + 2 B + S(A) A^{-1},   A = exp(Psi),

transported by the same DG upwind terms as tau (``forms/transport.py``). For 2x2 symmetric
matrices the first two terms have a closed form with no eigenvectors: with D, W the symmetric
and antisymmetric parts of L = grad u (L_ij = du_i/dx_j), P = Psi - (tr Psi / 2) I and
s^2 = ((Psi11 - Psi22)/2)^2 + Psi12^2 (s the half gap of Psi's eigenvalues),

    Omega Psi - Psi Omega + 2 B = (1 + s coth s) D + (1 - s coth s)/s^2 P.D.P - (P.W - W.P),

whose coefficients are even in s and smooth where the eigenvalues meet (2 D there, as
Omega Psi - Psi Omega vanishes and B = D). Likewise exp(Psi) = e^{tr Psi/2} (cosh s I +
sinh s / s P). Below s^2 = ``SERIES`` both use their Taylor series.
"""

import ufl

#: s^2 below which the coefficients are taken from their series (error below 1e-19).
SERIES = 1e-6
#: Quadrature degree of the two source terms. Their integrands are not polynomials, and UFL
#: would estimate degree 24 (convection) and 31 (relaxation), 15 times the cost of the
#: stress formulation's update (degree 6 there; benchmarks/formulations.py); 6 is used here.
QUADRATURE_DEGREE = 6
DX = ufl.dx(metadata={"quadrature_degree": QUADRATURE_DEGREE})


def _half_gap2(Psi):
    """s^2 = ((Psi11 - Psi22)/2)^2 + Psi12^2, and P = Psi - (tr Psi / 2) I."""
    P = Psi - ufl.tr(Psi) / 2 * ufl.Identity(2)
    return ((Psi[0, 0] - Psi[1, 1]) / 2) ** 2 + Psi[0, 1] ** 2, P


def _even(s2, exact, series):
    """exact(s) for s^2 >= SERIES, else its series in s^2."""
    s = ufl.sqrt(s2)
    return ufl.conditional(ufl.lt(s2, SERIES), series(s2), exact(s))


def exp_sym(Psi):
    r"""A = exp(Psi) of a symmetric 2x2 Psi,

    .. math:: e^{\mathrm{tr}\Psi/2}\left(\cosh s\, I + \frac{\sinh s}{s} P\right).
    """
    s2, P = _half_gap2(Psi)
    ch = _even(s2, ufl.cosh, lambda x: 1 + x / 2 + x**2 / 24)
    sh = _even(s2, lambda s: ufl.sinh(s) / s, lambda x: 1 + x / 6 + x**2 / 120)
    return ufl.exp(ufl.tr(Psi) / 2) * (ch * ufl.Identity(2) + sh * P)


def rotation_stretch(Psi, u):
    r"""Omega Psi - Psi Omega + 2 B, in closed form,

    .. math:: (1 + s\coth s) D + \frac{1 - s\coth s}{s^2} P D P - (P W - W P).
    """
    L = ufl.grad(u)
    D, W = ufl.sym(L), ufl.skew(L)
    s2, P = _half_gap2(Psi)
    g = _even(s2, lambda s: s / ufl.tanh(s), lambda x: 1 + x / 3 - x**2 / 45)
    h = _even(s2, lambda s: (1 - s / ufl.tanh(s)) / s**2, lambda x: -1 / 3 + x / 45)
    return (1 + g) * D + h * ufl.dot(ufl.dot(P, D), P) - (ufl.dot(P, W) - ufl.dot(W, P))


def convection(Psi, u, s):
    r"""The stretch and rotation of Psi by the flow, tested with s,

    .. math:: (\Omega\Psi - \Psi\Omega + 2B, s).
    """
    return ufl.inner(rotation_stretch(Psi, u), s) * DX


def relaxation(Psi, S, s):
    r"""The law's relaxation S(A) (of A^nabla = S(A)) in the log form, tested with s,

    .. math:: (S(A) A^{-1}, s), \quad A = e^\Psi,\ A^{-1} = e^{-\Psi}.
    """
    A = exp_sym(Psi)
    return ufl.inner(ufl.sym(ufl.dot(S(A), exp_sym(-Psi))), s) * DX
