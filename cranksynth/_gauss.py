"""Gauss-Legendre collocation tableaux and Lagrange-basis helpers."""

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


def lagrange_coefficients(c: np.ndarray) -> np.ndarray:
    """Monomial coefficients (highest degree first) of the Lagrange basis on c."""
    m = len(c)
    coef = np.empty((m, m))
    for l in range(m):
        others = np.delete(c, l)
        poly = np.poly(others)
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
def integrated_basis(ncol: int, s: tuple[float, ...]) -> np.ndarray:
    """Cached W[q, l] = int_0^{s_q} L_l for the Gauss nodes of ncol stages."""
    c, _, _ = gauss_tableau(ncol)
    return integrated_lagrange(c, np.array(s))


@cache
def basis_coefficients(ncol: int) -> np.ndarray:
    """Monomial coefficients of the Lagrange basis on the Gauss nodes of ncol."""
    c, _, _ = gauss_tableau(ncol)
    return lagrange_coefficients(c)


@cache
def gauss_rule(ncol: int, nq: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An nq-point Gauss rule on [0, 1] (nodes, weights) and the integrated
    basis W of the ncol-stage polynomial at its nodes."""
    xg, wg = np.polynomial.legendre.leggauss(nq)
    s = (xg + 1) / 2
    return s, wg / 2, integrated_basis(ncol, tuple(s))
