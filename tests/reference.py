"""Independent reference implementation of eq. (4.21), for the tests.

Everything here is plain ``math``/``numpy``/``scipy``: no CasADi and nothing
from ``cranksynth`` except that a design is read by duck typing (any object
with ``S, xi, mu2, mu3, mu4, variant`` attributes, e.g. ``cranksynth.Design``).
It is a second, separately written transcription of eq. (4.21) (docs/model.md section 3), so
that it checks ``cranksynth.rod.single_mode`` rather than repeating it.

Contents
--------
kinematics
    Exact rod angle ``phi = -asin(xi sin(Omega t))`` and hand-derived closed
    forms of ``phi'`` and ``phi''`` (checked against sympy in
    tests/test_reference_selfcheck.py).
equation_terms
    The literal, term-by-term transcription ``m v'' + sum(terms) = 0``.
coefficients, rhs, rhs_jacobian
    The same equation regrouped as a polynomial in ``(v, v')`` with
    t-periodic coefficients (fast; checked against ``equation_terms``).  The
    Jacobian is *analytic* (differentiated polynomial; checked against a
    complex step of the literal form).
shooting_orbit
    Periodic orbit by Newton on the shooting map (DOP853 on state +
    variational equations, rtol 1e-12).
shooting_special_point
    LP / PD located by pseudo-arclength continuation of the shooting system
    in (x0, Omega) and Brent's method in arclength on ``det(M - I)`` /
    ``det(M + I)``.

Time scaling.  Internally the orbit is integrated in the crank angle
``theta = Omega t`` (span fixed to ``2 pi k``), because then every coefficient is
a polynomial in Omega times a function of theta alone: the derivative of the
shooting map with respect to Omega (needed by the continuation) follows from an
exact parameter-sensitivity equation.

Reference values
----------------
Table 6.1 case 5 (xi = 0.01, S = 0.5, mu2 = 0.02, mu3 = mu4 = 0, variant
"printed"), period-1 branch, located with :func:`shooting_special_point`
(DOP853, rtol 1e-12, atol 1e-14; Newton residual < 1e-11; Brent in arclength
to 1e-12).  ``amplitude`` is max |v| over the period, ``multipliers`` the Floquet
multipliers at the point.

=====  ==================  ==============  ====================  =====================
kind   Omega               amplitude       multipliers           reached from
=====  ==================  ==============  ====================  =====================
LP     0.938550823186      0.0682689236    1, 0.77547226         0.9 increasing Omega
LP     0.906930688501      0.1365601260    1, 0.79316728         1.0 decreasing Omega
PD     1.829736733673      0.0091023757    -1, -0.87179540       1.7 increasing Omega
PD     2.226686649965      0.0080060737    -1, -0.89335672       2.4 decreasing Omega
=====  ==================  ==============  ====================  =====================

The first LP is where the lower (non-resonant) branch folds, the second where
the resonant branch folds (the response bends to lower Omega).  The Omega
values are reproduced to 2e-12 with rtol 1e-11 instead of 1e-12, with a
smaller arclength step, and (PD) by plain Brent in Omega on the period-1
branch.  They agree with the reference values of docs/validation.md section 2 (LP 0.9385508, 0.906931; PD
1.8297367, 2.2266866) to better than 3e-7 (0.906931 is given to 6 digits:
the difference there is 3.1e-7, within its rounding; the other three agree to
5e-8).  Available as :data:`REFERENCE_CASE5`.

One shooting orbit of case 5 at Omega = 1.5 from the linear guess costs about
0.04 s on the development machine (2 Newton iterations, amplitude search
included); locating one special point from a nearby start, 0.2-1 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

PI = math.pi
VARIANTS = ("printed", "consistent")

#: Newton tolerance on the max-norm of the shooting residual x(kT) - x(0).
NEWTON_TOL = 1e-11

#: Table 6.1 case 5, period-1 branch: (kind, Omega, amplitude, start, end) as
#: measured with :func:`shooting_special_point` (see the table above);
#: ``start, end`` is the ``bracket`` that reaches the point.
REFERENCE_CASE5 = (
    ("LP", 0.938550823186, 0.0682689236, 0.9, 0.95),
    ("LP", 0.906930688501, 0.1365601260, 1.0, 0.9),
    ("PD", 1.829736733673, 0.0091023757, 1.7, 2.0),
    ("PD", 2.226686649965, 0.0080060737, 2.4, 2.1),
)


class ShootingError(RuntimeError):
    """The reference Newton iteration or continuation did not converge."""

    def __init__(self, message: str, residuals: tuple[float, ...] = ()) -> None:
        self.residuals = tuple(residuals)
        if residuals:
            message += " (residual history " + ", ".join(f"{r:.2e}" for r in residuals[-8:]) + ")"
        super().__init__(message)


def _params(design) -> tuple[float, float, float, float, float, str]:
    variant = getattr(design, "variant", "printed")
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
    return (float(design.S), float(design.xi), float(design.mu2), float(design.mu3),
            float(design.mu4), variant)


# --------------------------------------------------------------------------
# Kinematics (eq. 4.11), closed forms
# --------------------------------------------------------------------------

def kinematics(t: float, xi: float, omega: float) -> tuple[float, float, float]:
    """Exact rod angle and its first two derivatives.

    With ``theta = Omega t``, ``w = xi sin(theta)`` and ``r = sqrt(1 - w^2) = cos(phi)``::

        phi   = -asin(w)
        phi'  = -xi Omega cos(theta) / r
        phi'' =  xi (1 - xi^2) Omega^2 sin(theta) / r^3

    (``phi''``: differentiate ``-w'/r`` with ``w'' = -Omega^2 w``; the numerator
    ``r^2 - xi^2 cos^2 theta`` collapses to ``1 - xi^2``.)

    Parameters
    ----------
    t : float
        Dimensionless time.
    xi : float
        Length ratio, 0 < xi < 1.
    omega : float
        Frequency ratio.

    Returns
    -------
    phi, phid, phidd : float
    """
    th = omega * t
    s, c = math.sin(th), math.cos(th)
    w = xi * s
    r = math.sqrt(1.0 - w * w)
    return -math.asin(w), -xi * omega * c / r, xi * (1.0 - xi * xi) * omega**2 * s / r**3


# --------------------------------------------------------------------------
# The equation, literal transcription of eq. (4.21) as printed (docs/model.md section 3)
# --------------------------------------------------------------------------

def equation_terms(t: float, v, vd, design, omega: float) -> tuple[object, dict[str, object]]:
    """Eq. (4.21) written term by term: ``m v'' + sum(terms.values()) = 0``.

    ``v`` and ``vd`` may be complex (only polynomial operations act on them),
    which the tests use for complex-step derivatives.

    Returns
    -------
    m : float or complex
        ``1 + pi T v + (S/2) pi^4 v^2``.
    terms : dict
        Every other term of the equation, keyed by a short name.
    """
    S, xi, mu2, mu3, mu4, variant = _params(design)
    Om = omega
    phi, phid, phidd = kinematics(t, xi, Om)
    T = math.tan(phi)
    pi = PI
    m = 1 + pi * T * v + (S / 2) * pi**4 * v**2
    terms = {
        "damping": 2 * mu2 * vd,
        "forcing": (2 / pi) * (phidd - 2 * xi * Om**2 * math.sin(Om * t - phi)),
        "stiffness": v * 1.0,
        "param_phidd": v * pi**2 * (S + 1 / 3) * phidd * T,
        "param_phid2": v * (pi**2 / 3 + pi**2 * S - 5 / 4) * phid**2,
        "param_axial": v * (0.5 + S) * pi**2 * xi * Om**2 * math.cos(Om * t) / math.cos(phi),
        "slider_friction_lin": v * 2 * mu4 * pi**2 * (phid - Om) * T,
        "quad": v**2 * (pi * phidd + 2 * pi * xi * Om**2 * T * math.cos(Om * t - phi)),
        "foreshortening": (pi**4 / 2) * S * v * vd**2,
        "v2vd_phid": pi**2 * phid * T * v**2 * vd,
    }
    if variant == "printed":
        terms["bearing"] = v * 2 * mu3 * pi**2 * (Om - 2 * phid) * T
        terms["vvd"] = 2 * pi * phid * T * v * vd
        terms["cubic"] = (pi**2 / 2) * phidd * T * v**3
        terms["slider_friction_cubic"] = mu4 * pi**4 * v**2 * vd
    else:
        terms["bearing"] = v * (2 * mu3 / pi**2) * (Om - phid) * T
        terms["vvd"] = 2 * pi * phid * v * vd
        terms["cubic"] = pi**2 * phidd * T * v**3
        terms["slider_friction_cubic"] = (mu4 * pi**4 / 2) * v**2 * vd
    return m, terms


def rhs_literal(t: float, x, design, omega: float) -> np.ndarray:
    """First-order form from :func:`equation_terms` (slow; for checks)."""
    m, terms = equation_terms(t, x[0], x[1], design, omega)
    return np.array([x[1], -sum(terms.values()) / m])


# --------------------------------------------------------------------------
# The same equation as a polynomial in (v, v'), coefficients in theta = Omega t
# --------------------------------------------------------------------------

def _theta_parts(theta: float, S: float, xi: float, mu3: float, mu4: float, variant: str):
    """Omega-free pieces of the coefficients at crank angle theta.

    Returns ``(m1, g0, a2, b1, g2, g3, g11, g21)`` such that, with ``Om`` the
    frequency ratio::

        m = 1 + m1 v + (S pi^4/2) v^2
        q = Om^2 (g0 + a2 v + g2 v^2 + g3 v^3) + Om (b1 v + g11 v v' + g21 v^2 v')
            + 2 mu2 v' + v + (pi^4 S/2) v v'^2 + k4 mu4 pi^4 v^2 v'

    with ``k4 = 1`` (printed) or ``1/2`` (consistent).  ``phi' = Om P1``,
    ``phi'' = Om^2 P2`` with P1, P2 functions of theta only.
    """
    pi = PI
    s, c = math.sin(theta), math.cos(theta)
    w = xi * s
    r = math.sqrt(1.0 - w * w)           # cos(phi)
    T = -w / r                           # tan(phi)
    P1 = -xi * c / r                     # phi' / Om
    P2 = xi * (1.0 - xi * xi) * s / (r * r * r)   # phi'' / Om^2
    sin_d = s * r + c * w                # sin(theta - phi), sin(phi) = -w
    cos_d = c * r - s * w                # cos(theta - phi)
    g0 = (2.0 / pi) * (P2 - 2.0 * xi * sin_d)
    a2 = (pi**2 * (S + 1.0 / 3.0) * P2 * T + (pi**2 / 3.0 + pi**2 * S - 1.25) * P1 * P1
          + (0.5 + S) * pi**2 * xi * c / r)
    g2 = pi * P2 + 2.0 * pi * xi * T * cos_d
    if variant == "printed":
        b1 = 2.0 * mu3 * pi**2 * (1.0 - 2.0 * P1) * T + 2.0 * mu4 * pi**2 * (P1 - 1.0) * T
        g11 = 2.0 * pi * P1 * T
        g3 = 0.5 * pi**2 * P2 * T
    else:
        b1 = (2.0 * mu3 / pi**2) * (1.0 - P1) * T + 2.0 * mu4 * pi**2 * (P1 - 1.0) * T
        g11 = 2.0 * pi * P1
        g3 = pi**2 * P2 * T
    g21 = pi**2 * P1 * T
    return pi * T, g0, a2, b1, g2, g3, g11, g21


def coefficients(t: float, design, omega: float) -> dict[str, float]:
    """Monomial coefficients of ``m`` and ``q`` at time t.

    Returns
    -------
    dict
        Keys ``"m:1", "m:v", "m:v2"`` for ``m`` and ``"1", "vd", "v", "v2", "v3",
        "v vd", "v2 vd", "v vd2"`` for ``q`` (``m v'' + q = 0``).
    """
    S, xi, mu2, mu3, mu4, variant = _params(design)
    Om = omega
    m1, g0, a2, b1, g2, g3, g11, g21 = _theta_parts(Om * t, S, xi, mu3, mu4, variant)
    k4 = 1.0 if variant == "printed" else 0.5
    return {
        "m:1": 1.0, "m:v": m1, "m:v2": 0.5 * S * PI**4,
        "1": Om**2 * g0, "vd": 2.0 * mu2, "v": 1.0 + Om**2 * a2 + Om * b1,
        "v2": Om**2 * g2, "v3": Om**2 * g3, "v vd": Om * g11,
        "v2 vd": Om * g21 + k4 * mu4 * PI**4, "v vd2": 0.5 * PI**4 * S,
    }


def _eval(theta: float, v: float, vd: float, Om: float, S: float, xi: float, mu2: float,
          mu3: float, mu4: float, variant: str, k4: float):
    """f2 = v'' and its partial derivatives (v, v', Omega at fixed theta)."""
    m1, g0, a2, b1, g2, g3, g11, g21 = _theta_parts(theta, S, xi, mu3, mu4, variant)
    m2 = 0.5 * S * PI**4
    c12 = m2
    c21 = k4 * mu4 * PI**4
    v2 = v * v
    Q2 = g0 + v * (a2 + v * (g2 + v * g3))
    Q1 = v * (b1 + vd * (g11 + v * g21))
    q = Om * Om * Q2 + Om * Q1 + 2.0 * mu2 * vd + v + c12 * v * vd * vd + c21 * v2 * vd
    m = 1.0 + v * (m1 + m2 * v)
    f2 = -q / m
    q_v = (Om * Om * (a2 + v * (2.0 * g2 + 3.0 * g3 * v)) + Om * (b1 + vd * (g11 + 2.0 * g21 * v))
           + 1.0 + c12 * vd * vd + 2.0 * c21 * v * vd)
    q_vd = Om * v * (g11 + g21 * v) + 2.0 * mu2 + 2.0 * c12 * v * vd + c21 * v2
    m_v = m1 + 2.0 * m2 * v
    a21 = (-q_v - f2 * m_v) / m
    a22 = -q_vd / m
    f2_om = -(2.0 * Om * Q2 + Q1) / m
    return f2, a21, a22, f2_om


def rhs(t: float, x, design, omega: float) -> np.ndarray:
    """Right-hand side ``x' = f(t, x)`` of eq. (4.21), ``x = (v, v')``.

    Parameters
    ----------
    t : float
    x : array_like, shape (2,)
    design : Design-like
    omega : float

    Returns
    -------
    ndarray, shape (2,)
    """
    S, xi, mu2, mu3, mu4, variant = _params(design)
    k4 = 1.0 if variant == "printed" else 0.5
    f2 = _eval(omega * t, float(x[0]), float(x[1]), omega, S, xi, mu2, mu3, mu4, variant, k4)[0]
    return np.array([float(x[1]), f2])


def rhs_jacobian(t: float, x, design, omega: float) -> np.ndarray:
    """Analytic Jacobian ``df/dx`` (2x2) of :func:`rhs`.

    Derived by hand from the polynomial form: ``d(-q/m)/dv = (-q_v - f2 m_v)/m``
    and ``d(-q/m)/dv' = -q_v'/m``.
    """
    S, xi, mu2, mu3, mu4, variant = _params(design)
    k4 = 1.0 if variant == "printed" else 0.5
    _, a21, a22, _ = _eval(omega * t, float(x[0]), float(x[1]), omega, S, xi, mu2, mu3, mu4,
                           variant, k4)
    return np.array([[0.0, 1.0], [a21, a22]])


def linear_response(xi: float, mu2: float, omega: float) -> tuple[float, float]:
    """Closed form (4.24)-(4.26): ``v = X sin(Omega t - varphi)``.

    ``varphi`` is the phase lag in [0, pi] (the quadrant of ``atan2``: above
    resonance the lag exceeds pi/2, which the printed ``tan^-1`` leaves implicit).
    """
    X = (2.0 / PI) * xi * omega**2 / math.hypot(1.0 - omega**2, 2.0 * mu2 * omega)
    return X, math.atan2(2.0 * mu2 * omega, 1.0 - omega**2)


# --------------------------------------------------------------------------
# Integration in theta = Omega t
# --------------------------------------------------------------------------

def _system(design, omega: float, mode: str):
    """``dy/dtheta`` for mode "x" (2 states), "var" (+ 2x2 Phi) or "sens" (+ dx/dOmega)."""
    S, xi, mu2, mu3, mu4, variant = _params(design)
    k4 = 1.0 if variant == "printed" else 0.5
    Om = float(omega)
    iOm = 1.0 / Om

    if mode == "x":
        def fun(th, y):
            f2 = _eval(th, y[0], y[1], Om, S, xi, mu2, mu3, mu4, variant, k4)[0]
            return [y[1] * iOm, f2 * iOm]
    elif mode == "var":
        def fun(th, y):
            f2, a21, a22, _ = _eval(th, y[0], y[1], Om, S, xi, mu2, mu3, mu4, variant, k4)
            p11, p12, p21, p22 = y[2], y[3], y[4], y[5]
            return [y[1] * iOm, f2 * iOm, p21 * iOm, p22 * iOm,
                    (a21 * p11 + a22 * p21) * iOm, (a21 * p12 + a22 * p22) * iOm]
    else:
        iOm2 = iOm * iOm

        def fun(th, y):
            f2, a21, a22, f2_om = _eval(th, y[0], y[1], Om, S, xi, mu2, mu3, mu4, variant, k4)
            p11, p12, p21, p22, s1, s2 = y[2], y[3], y[4], y[5], y[6], y[7]
            return [y[1] * iOm, f2 * iOm, p21 * iOm, p22 * iOm,
                    (a21 * p11 + a22 * p21) * iOm, (a21 * p12 + a22 * p22) * iOm,
                    s2 * iOm - y[1] * iOm2,
                    (a21 * s1 + a22 * s2) * iOm + f2_om * iOm - f2 * iOm2]
    return fun


def _integrate(design, omega, y0, span, mode, rtol, atol, dense=False):
    sol = solve_ivp(_system(design, omega, mode), (0.0, span), y0, method="DOP853",
                    rtol=rtol, atol=atol, dense_output=dense)
    if sol.status != 0 or not np.all(np.isfinite(sol.y[:, -1])):
        raise ShootingError(f"DOP853 failed at Omega={omega}: {sol.message}")
    return sol


def _flow(design, omega, x0, k, rtol, atol, sens=False):
    """x(kT), monodromy M and (if sens) d x(kT)/d Omega at fixed x0 (span 2 pi k in theta)."""
    mode = "sens" if sens else "var"
    y0 = [x0[0], x0[1], 1.0, 0.0, 0.0, 1.0] + ([0.0, 0.0] if sens else [])
    y = _integrate(design, omega, y0, 2.0 * PI * k, mode, rtol, atol).y[:, -1]
    M = np.array([[y[2], y[3]], [y[4], y[5]]])
    return y[:2], M, (y[6:8] if sens else None)


def trace(design, omega: float, x0, t, rtol: float = 1e-12, atol: float = 1e-14) -> np.ndarray:
    """States at times ``t`` (>= 0, increasing) of the solution with x(0) = x0.

    Returns
    -------
    ndarray, shape (2, len(t))
    """
    t = np.asarray(t, dtype=float)
    th = omega * t
    sol = solve_ivp(_system(design, omega, "x"), (0.0, float(th[-1])), list(x0), method="DOP853",
                    rtol=rtol, atol=atol, t_eval=th)
    if sol.status != 0:
        raise ShootingError(f"DOP853 failed: {sol.message}")
    return sol.y


def _amplitude(design, omega, x0, k, rtol, atol) -> float:
    """max |v| over one period: dense sampling, then Brent on the dense output."""
    span = 2.0 * PI * k
    sol = _integrate(design, omega, list(x0), span, "x", rtol, atol, dense=True).sol
    n = 512 * k
    th = np.linspace(0.0, span, n + 1)
    av = np.abs(sol(th)[0])
    i = int(np.argmax(av))
    h = span / n
    # periodic: a maximum at the ends may lie just across theta = 0 = span
    windows = [(max(0.0, th[i] - h), min(span, th[i] + h))]
    if i in (0, n):
        windows = [(0.0, h), (span - h, span)]
    best = av[i]
    for lo, hi in windows:
        res = minimize_scalar(lambda s: -abs(sol(s)[0]), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-12})
        best = max(best, -res.fun)
    return float(best)


# --------------------------------------------------------------------------
# Shooting
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class ShootingOrbit:
    """A converged periodic orbit of eq. (4.21).

    Attributes
    ----------
    omega : float
    k : int
        The period is ``k * 2 pi / omega``.
    x0 : ndarray, shape (2,)
        State (v, v') at t = 0 (and at every multiple of the period).
    monodromy : ndarray, shape (2, 2)
    multipliers : ndarray of complex, shape (2,)
        Eigenvalues of the monodromy, sorted by decreasing modulus.
    amplitude : float
        max |v| over one period.
    iterations : int
        Newton updates performed.
    residual : float
        max |x(kT) - x0| at the returned x0.
    start : {"guess", "simulation"}
        Where the converged Newton iteration started: the given or linear
        guess, or the end state of a simulation (fallback).
    """

    omega: float
    k: int
    x0: np.ndarray
    monodromy: np.ndarray
    multipliers: np.ndarray
    amplitude: float
    iterations: int
    residual: float
    start: str = "guess"

    @property
    def period(self) -> float:
        """Period in dimensionless time."""
        return 2.0 * PI * self.k / self.omega


def _multipliers(M: np.ndarray) -> np.ndarray:
    ev = np.linalg.eigvals(M).astype(complex)
    return ev[np.argsort(-np.abs(ev), kind="stable")]


def _newton(design, omega, x, k, rtol, atol, max_iter=30):
    hist: list[float] = []
    x = np.asarray(x, dtype=float).copy()
    step = math.inf
    for it in range(max_iter + 1):
        xT, M, _ = _flow(design, omega, x, k, rtol, atol)
        G = xT - x
        res = float(np.max(np.abs(G)))
        hist.append(res)
        if not math.isfinite(res) or res > 1e3 * max(hist[0], 1e-3):
            break
        # accept when the residual is small *and* the iterate is settled: after a
        # Newton step of size < 1e-7 the error is ~ C 1e-14 (quadratic
        # convergence), whereas |G| < 1e-11 alone allows x0 errors of
        # |G| |(M - I)^-1|
        if res < NEWTON_TOL and (step < 1e-7 or res < 1e-14):
            return x, M, it, res
        if it == max_iter:
            break
        dx = np.linalg.solve(M - np.eye(2), G)
        step = float(np.max(np.abs(dx)))
        x = x - dx
    raise ShootingError(f"shooting Newton did not converge at Omega={omega}", tuple(hist))


def _linear_guess(design, omega) -> np.ndarray:
    X, ph = linear_response(float(design.xi), float(design.mu2), omega)
    return np.array([-X * math.sin(ph), X * omega * math.cos(ph)])


def shooting_orbit(design, omega: float, k: int = 1, x0_guess=None, rtol: float = 1e-12,
                   atol: float = 1e-14) -> ShootingOrbit:
    """Periodic orbit of period ``k 2 pi/Omega`` by Newton on the shooting map.

    Parameters
    ----------
    design : Design-like
    omega : float
        Frequency ratio, > 0.
    k : int, default 1
        Period multiple (2 for a period-doubled orbit).
    x0_guess : array_like, optional
        Initial state guess; default the linear response (4.24)-(4.26).
    rtol, atol : float
        DOP853 tolerances (for the state and the variational equations).

    Returns
    -------
    ShootingOrbit

    Raises
    ------
    ShootingError
        If Newton (residual max-norm < 1e-11) fails from the guess and also from
        the end state of a long simulation started at the guess.

    Notes
    -----
    Newton converges to the orbit nearest the guess, which need not be the
    stable one where several coexist.
    """
    omega = float(omega)
    if not omega > 0:
        raise ValueError(f"omega must be > 0, got {omega}")
    guess = _linear_guess(design, omega) if x0_guess is None else np.asarray(x0_guess, float)
    start = "guess"
    try:
        x0, M, it, res = _newton(design, omega, guess, k, rtol, atol)
    except ShootingError as first:
        start = "simulation"
        # let the transient decay (rate ~ mu2) for a whole number of periods
        n_per = max(20, math.ceil(25.0 / max(float(design.mu2), 0.005) * omega / (2 * PI * k)))
        try:
            sol = _integrate(design, omega, list(guess), 2 * PI * k * n_per, "x", 1e-9, 1e-12)
            x0, M, it, res = _newton(design, omega, sol.y[:, -1], k, rtol, atol)
        except ShootingError as second:
            raise ShootingError(f"{first}; after simulation: {second}", second.residuals) from None
    amp = _amplitude(design, omega, x0, k, rtol, atol)
    return ShootingOrbit(omega, k, x0, M, _multipliers(M), amp, it, res, start)


# --------------------------------------------------------------------------
# Special points by pseudo-arclength continuation of the shooting system
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class ShootingSpecialPoint:
    """A located fold (LP) or period doubling (PD).

    Attributes
    ----------
    kind : {"LP", "PD"}
    omega : float
    x0 : ndarray, shape (2,)
    multipliers : ndarray of complex
    amplitude : float
    psi : float
        The test function ``det(M -/+ I)`` at the returned point.
    steps : int
        Continuation steps taken before the event was bracketed.
    """

    kind: str
    omega: float
    x0: np.ndarray
    multipliers: np.ndarray
    amplitude: float
    psi: float
    steps: int


def _psi(kind: str, M: np.ndarray) -> float:
    return float(np.linalg.det(M - np.eye(2) if kind == "LP" else M + np.eye(2)))


def _tangent(M: np.ndarray, G_om: np.ndarray) -> np.ndarray:
    J = np.column_stack([M - np.eye(2), G_om])
    t = np.cross(J[0], J[1])            # null vector of a 2x3 matrix
    return t / np.linalg.norm(t)


def _correct(design, k, y_anchor, tang, sigma, y_start, rtol, atol, max_iter=12):
    """Newton on [x(kT; x0, Om) - x0 = 0, tang.(y - y_anchor) = sigma], y = (x0, Om)."""
    y = np.asarray(y_start, float).copy()
    hist = []
    for it in range(max_iter + 1):
        if not y[2] > 0:
            break
        xT, M, G_om = _flow(design, y[2], y[:2], k, rtol, atol, sens=True)
        G = xT - y[:2]
        arc = float(tang @ (y - y_anchor) - sigma)
        res = float(np.max(np.abs(G)))
        hist.append(res)
        if not math.isfinite(res):
            break
        if res < NEWTON_TOL and abs(arc) < 1e-13:
            return y, M, G_om, it
        if it == max_iter:
            break
        J = np.zeros((3, 3))
        J[:2, :2] = M - np.eye(2)
        J[:2, 2] = G_om
        J[2] = tang
        y = y - np.linalg.solve(J, np.r_[G, arc])
    raise ShootingError("pseudo-arclength corrector did not converge", tuple(hist))


def shooting_special_point(design, kind: str, bracket: tuple[float, float], k: int = 1,
                           x0_guess=None, rtol: float = 1e-12, atol: float = 1e-14,
                           ds: float = 0.01, ds_max: float = 0.02,
                           max_steps: int = 400) -> ShootingSpecialPoint:
    """Locate the first LP or PD met when continuing from ``bracket[0]`` towards ``bracket[1]``.

    The orbit at ``Omega = bracket[0]`` (from :func:`shooting_orbit`, so it should
    be unique there or ``x0_guess`` should select it) is continued by
    pseudo-arclength in ``(x0, Omega)``, initially in the direction of
    ``bracket[1]``.  The test function ``det(M - I)`` (LP) or ``det(M + I)`` (PD)
    is monitored; at its first sign change Brent's method in the arclength
    (each iterate a corrected point on the branch) locates the zero to 1e-12
    in arclength, i.e. below 1e-11 in Omega.  A fold in Omega is handled
    because the branch is parametrized by arclength, not by Omega.

    Parameters
    ----------
    design : Design-like
    kind : {"LP", "PD"}
    bracket : (float, float)
        Start and end speeds; the branch may turn inside, but the search fails
        if Omega leaves the closed interval before the event.
    k : int
        Period multiple of the branch.
    x0_guess : array_like, optional
        Guess for the starting orbit.
    rtol, atol : float
        DOP853 tolerances.
    ds, ds_max : float
        Initial and largest arclength step in (v0, v0', Omega).
    max_steps : int

    Returns
    -------
    ShootingSpecialPoint

    Raises
    ------
    ShootingError
        If no event is found in the interval or a corrector fails repeatedly.
    """
    if kind not in ("LP", "PD"):
        raise ValueError(f"kind must be 'LP' or 'PD', got {kind!r}")
    om0, om1 = float(bracket[0]), float(bracket[1])
    lo, hi = min(om0, om1), max(om0, om1)
    orb = shooting_orbit(design, om0, k=k, x0_guess=x0_guess, rtol=rtol, atol=atol)
    y = np.r_[orb.x0, om0]
    _, M, G_om = _flow(design, om0, orb.x0, k, rtol, atol, sens=True)
    tang = _tangent(M, G_om)
    if tang[2] * (om1 - om0) < 0:
        tang = -tang
    psi = _psi(kind, M)
    for step in range(max_steps):
        try:
            y_new, M_new, G_new, nit = _correct(design, k, y, tang, ds, y + ds * tang, rtol, atol)
        except ShootingError:
            ds *= 0.5
            if ds < 1e-7:
                raise
            continue
        psi_new = _psi(kind, M_new)
        if psi * psi_new <= 0.0:
            y_a, t_a, y_b, h = y, tang, y_new, ds
            last = {"y": y_b}

            def f(sig, y_a=y_a, t_a=t_a, y_b=y_b, h=h, last=last):
                start = y_a + (sig / h) * (y_b - y_a)
                yy, MM, _, _ = _correct(design, k, y_a, t_a, sig, start, rtol, atol)
                last["y"], last["M"] = yy, MM
                return _psi(kind, MM)

            sig = brentq(f, 0.0, h, xtol=1e-12, rtol=4 * np.finfo(float).eps)
            f(sig)
            yy, MM = last["y"], last["M"]
            amp = _amplitude(design, yy[2], yy[:2], k, rtol, atol)
            return ShootingSpecialPoint(kind, float(yy[2]), yy[:2].copy(), _multipliers(MM), amp,
                                        _psi(kind, MM), step + 1)
        if not lo - 1e-12 <= y_new[2] <= hi + 1e-12:
            break
        t_new = _tangent(M_new, G_new)
        if t_new @ tang < 0:
            t_new = -t_new
        cos_angle = float(t_new @ tang)
        y, tang, psi = y_new, t_new, psi_new
        if nit <= 3 and cos_angle > 0.999:
            ds = min(1.5 * ds, ds_max)
        elif nit > 5 or cos_angle < 0.99:
            ds *= 0.5
    raise ShootingError(f"no {kind} found continuing from Omega={om0} towards {om1}")
