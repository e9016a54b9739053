"""The single-mode rod ODE, eq. (4.21) of the dissertation, as CasADi expressions.

The model is a pure factory: :func:`rhs_function` returns a cached CasADi
``Function`` ``f(t, x, p) -> xdot`` with the state ``x = (v, v')`` and the
parameter vector ``p = (S, xi, mu2, mu3, mu4, Omega)`` all symbolic, so one
graph serves every design and speed (continuation steps never rebuild it).

Kinematics are exact (eq. 4.11): ``sin(phi) = -xi sin(Omega t)``; CasADi
differentiates ``phi = -asin(xi sin(Omega t))`` for ``phi'`` and ``phi''``
instead of using the truncated series (4.22).

Two variants:

``"printed"``
    eq. (4.21) exactly as printed (the one behind the dissertation's Table 6.2).
``"consistent"``
    a term-by-term nondimensionalization of the dimensional eq. (4.20); it
    differs from the printed form in four terms (derivation in docs/model.md):

    ===========================  ===========================  ==========================
    term                         printed (4.21)               consistent (from 4.20)
    ===========================  ===========================  ==========================
    cubic                        (pi^2/2) phi'' T v^3         pi^2 phi'' T v^3
    v v'                         2 pi phi' T v v'             2 pi phi' v v'
    slider friction v^2 v'       mu4 pi^4 v^2 v'              (mu4 pi^4 / 2) v^2 v'
    bearing friction             2 mu3 pi^2 (Omega-2phi') T v (2 mu3/pi^2)(Omega-phi') T v
    ===========================  ===========================  ==========================
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca

PI = ca.pi

#: The forms of the single-mode equation (see the module docstring).
VARIANTS = ("printed", "consistent")

#: Order of the entries of the parameter vector p.
PARAMETERS = ("S", "xi", "mu2", "mu3", "mu4", "omega")
NP = len(PARAMETERS)
NX = 2


@dataclass(frozen=True)
class Symbols:
    """The CasADi symbols the expressions are written in."""

    t: ca.SX
    x: ca.SX
    p: ca.SX


def kinematics(t: ca.SX, xi: ca.SX, omega: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Exact rod angle phi(t) and its first two time derivatives (eq. 4.11).

    Returns
    -------
    phi, phi_dot, phi_ddot : casadi.SX
        Angle [rad] of the rod with the slider axis and its derivatives with
        respect to the dimensionless time t.
    """
    phi = -ca.asin(xi * ca.sin(omega * t))
    phid = ca.jacobian(phi, t)
    phidd = ca.jacobian(phid, t)
    return phi, phid, phidd


def equation_terms(sym: Symbols, variant: str) -> tuple[ca.SX, ca.SX]:
    """Split eq. (4.21) as ``m(t, v) v'' + q(t, v, v') = 0``.

    Returns
    -------
    m, q : casadi.SX
        The inertia coefficient ``1 + pi T v + (S/2) pi^4 v^2`` and all other
        terms.
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
    S, xi, mu2, mu3, mu4, Om = (sym.p[i] for i in range(NP))
    v, vd = sym.x[0], sym.x[1]
    t = sym.t
    phi, phid, phidd = kinematics(t, xi, Om)
    T = ca.tan(phi)
    pi = PI
    m = 1 + pi * T * v + (S / 2) * pi**4 * v**2
    q = (2 * mu2 * vd
         + (2 / pi) * (phidd - 2 * xi * Om**2 * ca.sin(Om * t - phi))
         + v * (1 + pi**2 * (S + 1.0 / 3.0) * phidd * T
                + (pi**2 / 3 + pi**2 * S - 5.0 / 4.0) * phid**2
                + (0.5 + S) * pi**2 * xi * Om**2 * ca.cos(Om * t) / ca.cos(phi))
         + v**2 * (pi * phidd + 2 * pi * xi * Om**2 * T * ca.cos(Om * t - phi))
         + (pi**4 / 2) * S * v * vd**2)
    if variant == "printed":
        q += (v * (2 * mu3 * pi**2 * (Om - 2 * phid) * T + 2 * mu4 * pi**2 * (phid - Om) * T)
              + 2 * pi * phid * T * v * vd
              + (pi**2 / 2) * phidd * T * v**3
              + (pi**2 * phid * T + mu4 * pi**4) * v**2 * vd)
    else:
        q += (v * ((2 * mu3 / pi**2) * (Om - phid) * T + 2 * mu4 * pi**2 * (phid - Om) * T)
              + 2 * pi * phid * v * vd
              + pi**2 * phidd * T * v**3
              + (pi**2 * phid * T + mu4 * pi**4 / 2) * v**2 * vd)
    return m, q


def symbols() -> Symbols:
    """Fresh symbols t (1), x (2) and p (6)."""
    return Symbols(t=ca.SX.sym("t"), x=ca.SX.sym("x", NX), p=ca.SX.sym("p", NP))


def rhs_expression(sym: Symbols, variant: str = "printed") -> ca.SX:
    """First-order form ``x' = f(t, x, p)`` with ``x = (v, v')`` (2x1 SX)."""
    m, q = equation_terms(sym, variant)
    return ca.vertcat(sym.x[1], -q / m)


@cache
def rhs_function(variant: str = "printed") -> ca.Function:
    """Cached CasADi Function ``f(t, x, p) -> xdot``.

    Parameters
    ----------
    variant : {"printed", "consistent"}

    Examples
    --------
    >>> from cranksynth.rod.single_mode import rhs_function
    >>> f = rhs_function("printed")
    >>> xdot = f(0.0, [0.0, 0.0], [0.5, 0.01, 0.02, 0, 0, 1.5])
    >>> float(xdot[0])
    0.0
    """
    sym = symbols()
    return ca.Function(f"rod_rhs_{variant}", [sym.t, sym.x, sym.p],
                       [rhs_expression(sym, variant)], ["t", "x", "p"], ["xdot"])


@cache
def rhs_jacobian_function(variant: str = "printed") -> ca.Function:
    """Cached ``(t, x, p) -> (xdot, df/dx)`` for variational equations."""
    sym = symbols()
    f = rhs_expression(sym, variant)
    return ca.Function(f"rod_rhs_jac_{variant}", [sym.t, sym.x, sym.p],
                       [f, ca.jacobian(f, sym.x)], ["t", "x", "p"], ["xdot", "A"])


def linear_response(xi: float, mu2: float, omega: float) -> tuple[float, float]:
    """Amplitude and phase of the linearized response, eqs. (4.24)-(4.26).

    ``v(t) = X sin(Omega t - varphi)`` solves
    ``v'' + 2 mu2 v' + v = (2/pi) xi Omega^2 sin(Omega t)`` (4.23).

    Returns
    -------
    X : float
        Amplitude (4.25).
    varphi : float
        Phase lag in [0, pi] [rad] (4.26, taken in the right quadrant: above
        resonance the lag exceeds pi/2).
    """
    import math

    X = (2 / math.pi) * xi * omega**2 / math.sqrt((1 - omega**2) ** 2 + 4 * mu2**2 * omega**2)
    varphi = math.atan2(2 * mu2 * omega, 1 - omega**2)
    return X, varphi
