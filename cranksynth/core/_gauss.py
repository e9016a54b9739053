"""Collocation tableaux (Gauss-Legendre, Radau IIA) and Lagrange-basis helpers.

The collocation layer uses Gauss-Legendre points (order 2m at the mesh
points, A-stable, the choice of AUTO and COCO) unless a model asks for Radau
IIA points (order 2m - 1, L-stable): the stability function of the m-stage
Gauss method tends to (-1)^m as h lambda -> -inf, so a strongly damped mode
that the mesh does not resolve gets a multiplier near +-1 instead of near 0,
while Radau IIA maps it to 0 (docs/numerics.md).  Every helper takes the
scheme; the default is Gauss.
"""

from __future__ import annotations

from functools import cache

import numpy as np


@cache
def gauss_tableau(m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The m-stage Gauss-Legendre Runge-Kutta method (order 2m).

    Returns
    -------
    c : (m,) nodes in (0, 1)
    A : (m, m) with A[i, l] = int_0^{c_i} L_l(s) ds
    b : (m,) weights int_0^1 L_l(s) ds
    """
    x, _ = np.polynomial.legendre.leggauss(m)
    c = (x + 1.0) / 2.0
    A = integrated_lagrange(c, c)
    b = integrated_lagrange(c, np.array([1.0]))[0]
    return c, A, b


#: The collocation schemes.
SCHEMES = ("gauss", "radau")


@cache
def radau_tableau(m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The m-stage Radau IIA Runge-Kutta method (order 2m - 1, stage order m, L-stable).

    Nodes are the zeros of P_m(x) - P_{m-1}(x) on [-1, 1] mapped to [0, 1]; the
    last is 1, so the weights b are the last row of A.

    Returns
    -------
    c : (m,) nodes in (0, 1], c[-1] = 1
    A : (m, m) with A[i, l] = int_0^{c_i} L_l(s) ds
    b : (m,) weights int_0^1 L_l(s) ds
    """
    leg = np.polynomial.legendre
    coef = np.zeros(m + 1)
    coef[m] = 1.0
    coef[m - 1] -= 1.0
    x = np.sort(np.real(leg.legroots(coef)))
    x[-1] = 1.0
    c = (x + 1.0) / 2.0
    A = integrated_lagrange(c, c)
    b = integrated_lagrange(c, np.array([1.0]))[0]
    return c, A, b


def tableau(m: int, scheme: str = "gauss") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(c, A, b) of the m-stage collocation method of a scheme ("gauss" or "radau")."""
    if scheme == "gauss":
        return gauss_tableau(m)
    if scheme == "radau":
        return radau_tableau(m)
    raise ValueError(f"unknown collocation scheme {scheme!r}")


@cache
def stability_roots(m: int, scheme: str = "gauss") -> tuple[np.ndarray, np.ndarray]:
    """Zeros and poles of the stability function of the m-stage method.

    ``R(z) = 1 + z b^T (I - z A)^-1 1 = det(I - z (A - 1 b^T)) / det(I - z A)``
    (the matrix determinant lemma), so ``R(z) = prod(1 - z alpha) / prod(1 - z beta)``
    with alpha the eigenvalues of ``A - 1 b^T`` and beta those of A: the
    (m, m) Pade approximant of exp(z) for Gauss, the (m - 1, m) one for Radau IIA.
    """
    _, A, b = tableau(m, scheme)
    return np.linalg.eigvals(A - np.outer(np.ones(m), b)), np.linalg.eigvals(A)


def stability_function(z: np.ndarray, m: int, scheme: str = "gauss") -> np.ndarray:
    """R(z) of the m-stage method: one step of ``y' = lambda y`` multiplies y by R(h lambda)."""
    alpha, beta = stability_roots(m, scheme)
    z = np.asarray(z, complex)[..., None]
    return np.prod(1.0 - z * alpha, axis=-1) / np.prod(1.0 - z * beta, axis=-1)


def lagrange_coefficients(c: np.ndarray) -> np.ndarray:
    """Monomial coefficients (highest degree first) of the Lagrange basis on c."""
    m = len(c)
    coef = np.empty((m, m))
    for l in range(m):
        others = np.delete(c, l)
        poly = np.atleast_1d(np.poly(others))      # one node: the constant 1 (np.poly gives a 0-d array)
        coef[l] = poly / np.polyval(poly, c[l])
    return coef


def integrated_lagrange(c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Matrix W[q, l] = int_0^{s_q} L_l(sigma) d sigma for nodes c."""
    coef = lagrange_coefficients(np.asarray(c, float))
    s = np.asarray(s, float)
    out = np.empty((len(s), len(c)))
    for l in range(len(c)):
        ip = np.polyint(coef[l])
        out[:, l] = np.polyval(ip, s) - np.polyval(ip, 0.0)
    return out


def lagrange_values(c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Matrix L[q, l] = L_l(s_q)."""
    coef = lagrange_coefficients(np.asarray(c, float))
    s = np.asarray(s, float)
    return np.stack([np.polyval(coef[l], s) for l in range(len(c))], axis=1)


def lagrange_derivatives(c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Matrix D[q, l] = L_l'(s_q)."""
    coef = lagrange_coefficients(np.asarray(c, float))
    s = np.asarray(s, float)
    return np.stack([np.polyval(np.polyder(coef[l]), s) for l in range(len(c))], axis=1)


@cache
def integrated_basis(ncol: int, s: tuple[float, ...], scheme: str = "gauss") -> np.ndarray:
    """Cached W[q, l] = int_0^{s_q} L_l for the collocation nodes of ncol stages."""
    c, _, _ = tableau(ncol, scheme)
    return integrated_lagrange(c, np.array(s))


@cache
def basis_coefficients(ncol: int, scheme: str = "gauss") -> np.ndarray:
    """Monomial coefficients of the Lagrange basis on the collocation nodes of ncol."""
    c, _, _ = tableau(ncol, scheme)
    return lagrange_coefficients(c)


@cache
def gauss_rule(ncol: int, nq: int, scheme: str = "gauss") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An nq-point Gauss rule on [0, 1] (nodes, weights) and the integrated
    basis W of the ncol-stage collocation polynomial at its nodes."""
    xg, wg = np.polynomial.legendre.leggauss(nq)
    s = (xg + 1) / 2
    return s, wg / 2, integrated_basis(ncol, tuple(s), scheme)
