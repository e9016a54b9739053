"""The Ritz-Galerkin discretization of the distributed rod: degrees, basis, state layout.

Integrated Legendre polynomials for the interior functions of u / eta^2 and v,
Legendre polynomials for the shear force g, the end functions of the slider's
elastic displacement delta, their values at the Gauss-Legendre nodes and the
constant mass blocks (docs/distributed.md section 3); :func:`layout` gives the
slices of the state vector (:mod:`cranksynth.rod.distributed`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.polynomial import legendre as npleg

from cranksynth.errors import ParameterError

__all__ = ["MODES_MAX", "PI", "Basis", "Discretization", "default_degree", "discretization", "layout",
           "minimum_degree"]

#: Largest number of flexural modes a discretization is built for.
MODES_MAX = 24
PI = math.pi


def minimum_degree(modes: int) -> int:
    """Smallest transverse polynomial degree accepted for ``modes`` flexural modes.

    Below it the highest requested mode sin(modes pi x) is not represented to
    better than about 1e-3 in frequency (docs/distributed.md, convergence table).
    """
    return 2 * modes + 2


def default_degree(modes: int) -> int:
    """Transverse degree shipped for ``modes`` modes: the first ``modes``
    pinned-pinned Timoshenko frequencies to better than 1e-8 relative
    (tests/test_distributed.py; convergence table in docs/distributed.md)."""
    return 2 * modes + 8


@dataclass(frozen=True)
class Discretization:
    """Polynomial degrees and quadrature of the Ritz-Galerkin discretization.

    Parameters
    ----------
    modes : int
        Number of flexural modes the discretization is meant to resolve, 1..24.
    degree : int
        Polynomial degree of v (theta has degree - 1), >= minimum_degree(modes).
    axial_degree : int
        Polynomial degree of the interior axial functions, 2..degree.
    quadrature : int
        Gauss-Legendre points for the (nonlinear) integrals, >= degree + 2
        (the mass and stiffness integrals are then exact).
    """

    modes: int
    degree: int
    axial_degree: int
    quadrature: int

    def __post_init__(self) -> None:
        for name in ("modes", "degree", "axial_degree", "quadrature"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, (int, np.integer)):
                raise ParameterError(name, val, "an integer")
        if not 1 <= self.modes <= MODES_MAX:
            raise ParameterError("modes", self.modes, f"an integer in [1, {MODES_MAX}]")
        lo = minimum_degree(self.modes)
        if self.degree < lo:
            raise ParameterError("degree", self.degree, f">= {lo} for modes={self.modes}",
                                 "the discretization is too coarse for the requested modes")
        if not 2 <= self.axial_degree <= self.degree:
            raise ParameterError("axial_degree", self.axial_degree, f"an integer in [2, {self.degree}]")
        if self.quadrature < self.degree + 2:
            raise ParameterError("quadrature", self.quadrature, f">= degree + 2 = {self.degree + 2}")

    @property
    def n_dof(self) -> int:
        """Generalized coordinates: 1 + (axial_degree - 1) + (degree - 1) + degree."""
        return self.axial_degree + 2 * self.degree - 1

    @property
    def n_state(self) -> int:
        return 2 * self.n_dof

    @cached_property
    def basis(self) -> Basis:
        return Basis.build(self.degree, self.axial_degree, self.quadrature)


def discretization(modes: int | Discretization, degree: int | None = None, axial_degree: int | None = None,
                   quadrature: int | None = None) -> Discretization:
    """The discretization for ``modes`` flexural modes (defaults: the shipped one).

    Defaults: ``degree = default_degree(modes)``, ``axial_degree = degree``,
    ``quadrature = ceil(1.5 degree) + 4``.  A :class:`Discretization` passes through.
    """
    if isinstance(modes, Discretization):
        return modes
    if isinstance(modes, bool) or not isinstance(modes, (int, np.integer)):
        raise ParameterError("modes", modes, f"an integer in [1, {MODES_MAX}]")
    if not 1 <= modes <= MODES_MAX:
        raise ParameterError("modes", modes, f"an integer in [1, {MODES_MAX}]")
    deg = default_degree(int(modes)) if degree is None else degree
    ax = deg if axial_degree is None else axial_degree
    nq = (math.ceil(1.5 * deg) + 4) if quadrature is None else quadrature
    return Discretization(int(modes), deg, ax, nq)


def _legendre_values(m_max: int, xi: np.ndarray, deriv: int = 0) -> np.ndarray:
    """(m_max + 1, len(xi)) values of d^deriv/dxi^deriv P_m(xi), m = 0..m_max."""
    out = np.empty((m_max + 1, xi.size))
    for m in range(m_max + 1):
        c = np.zeros(m + 1)
        c[m] = 1.0
        out[m] = npleg.legval(xi, npleg.legder(c, deriv) if deriv else c)
    return out


def _integrated(kmax: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """L_k(x) = int_0^x P_{k-1}(2s - 1) ds = (P_k - P_{k-2})(2x-1) / (2 (2k-1)), k = 2..kmax.

    Returns values, first and second x-derivatives, each (kmax - 1, len(x)).
    """
    xi = 2.0 * x - 1.0
    P = _legendre_values(kmax, xi)
    dP = _legendre_values(kmax, xi, 1)
    ks = np.arange(2, kmax + 1)
    val = np.array([(P[k] - P[k - 2]) / (2.0 * (2 * k - 1)) for k in ks]).reshape(len(ks), x.size)
    d1 = np.array([P[k - 1] for k in ks]).reshape(len(ks), x.size)
    d2 = np.array([2.0 * dP[k - 1] for k in ks]).reshape(len(ks), x.size)
    return val, d1, d2


@dataclass(frozen=True)
class Basis:
    """Basis functions at the quadrature nodes and the constant mass blocks."""

    degree: int
    axial_degree: int
    x: np.ndarray            # nodes in (0, 1)
    w: np.ndarray            # weights (sum 1)
    end_coef: np.ndarray     # e_v = x - sum_k end_coef[k] L_k, k = 2..degree
    end_coef_u: np.ndarray   # e_u likewise with k = 2..axial_degree
    ev: np.ndarray
    dev: np.ndarray
    eu: np.ndarray
    deu: np.ndarray
    Lv: np.ndarray           # (degree-1, nq)
    dLv: np.ndarray
    d2Lv: np.ndarray
    La: np.ndarray           # (axial_degree-1, nq)
    dLa: np.ndarray
    P: np.ndarray            # (degree, nq): P_m(2x-1), m < degree
    dP: np.ndarray           # d/dx
    Mv: np.ndarray           # int L_j L_k, (degree-1)^2
    Ma: np.ndarray           # (axial_degree-1)^2
    ev2: float               # int e_v^2
    eu2: float               # int e_u^2

    @staticmethod
    def build(degree: int, axial_degree: int, nq: int) -> Basis:
        t, wt = npleg.leggauss(nq)
        x, w = 0.5 * (t + 1.0), 0.5 * wt
        Lv, dLv, d2Lv = _integrated(degree, x)
        Mv = (Lv * w) @ Lv.T
        # end functions: x minus its L2 projection on each field's interior functions (exact:
        # nq >= degree + 2), so that the mass matrix has no end/interior coupling
        na = axial_degree - 1
        coef = np.linalg.solve(Mv, (Lv * w) @ x)
        coef_u = np.linalg.solve(Mv[:na, :na], (Lv[:na] * w) @ x)
        ev, dev = x - coef @ Lv, 1.0 - coef @ dLv
        eu, deu = x - coef_u @ Lv[:na], 1.0 - coef_u @ dLv[:na]
        P = _legendre_values(degree - 1, t)
        dP = 2.0 * _legendre_values(degree - 1, t, 1)
        return Basis(degree, axial_degree, x, w, coef, coef_u, ev, dev, eu, deu, Lv, dLv, d2Lv, Lv[:na],
                      dLv[:na], P, dP, Mv, Mv[:na, :na], float(w @ (ev * ev)), float(w @ (eu * eu)))

    def at(self, xs: np.ndarray) -> dict[str, np.ndarray]:
        """Basis values at arbitrary positions xs in [0, 1] (for the field helpers)."""
        xs = np.atleast_1d(np.asarray(xs, float))
        Lv, dLv, d2Lv = _integrated(self.degree, xs)
        t = 2.0 * xs - 1.0
        return {"x": xs, "Lv": Lv, "dLv": dLv, "d2Lv": d2Lv, "La": Lv[:self.axial_degree - 1],
                "dLa": dLv[:self.axial_degree - 1],
                "ev": xs - self.end_coef @ Lv, "dev": 1.0 - self.end_coef @ dLv,
                "eu": xs - self.end_coef_u @ Lv[:self.axial_degree - 1],
                "deu": 1.0 - self.end_coef_u @ dLv[:self.axial_degree - 1],
                "P": _legendre_values(self.degree - 1, t),
                "dP": 2.0 * _legendre_values(self.degree - 1, t, 1)}


def layout(modes: int | Discretization) -> dict[str, slice]:
    """Slices of the state vector: ``delta, a, b, g`` (positions) and
    ``delta_dot, a_dot, b_dot, g_dot`` (velocities, the stiff ones scaled by
    tau_a = pi^2 eta and tau_g = pi^2 eta^2 sqrt(alpha2 alpha3)); also ``q``
    (all positions), ``qdot`` (all velocities), ``axial`` and ``transverse``
    index arrays (as slices of q; the velocities are offset by n_dof)."""
    d = discretization(modes)
    na, nb, ng = d.axial_degree - 1, d.degree - 1, d.degree
    o = [0, 1, 1 + na, 1 + na + nb, 1 + na + nb + ng]
    n = d.n_dof
    s = {"delta": slice(o[0], o[1]), "a": slice(o[1], o[2]), "b": slice(o[2], o[3]), "g": slice(o[3], o[4])}
    for k in list(s):
        s[k + "_dot"] = slice(s[k].start + n, s[k].stop + n)
    s["q"], s["qdot"] = slice(0, n), slice(n, 2 * n)
    s["axial"], s["transverse"] = slice(0, o[2]), slice(o[2], o[4])
    return s

