"""Chapter 3: multiple-scales results of the distributed-parameter rod (sections 3.1-3.6).

The chapter expands eqs. (2.51)-(2.59) in the slenderness (eta^2 = alpha1
epsilon^2) and projects each order on sin(n pi x).  The results here are in
physical variables (the bookkeeping epsilon absorbed: eta^2 alpha_i stands for
alpha1 alpha_i epsilon^2, xi for epsilon^k xi_k, amplitudes are the modal
amplitude q_n = 2 int v sin(n pi x) dx).  Where the print is garbled or
contradicts itself the formula is re-derived, and every choice is checked
against the numerics of :mod:`cranksynth.rod.distributed` (tests and
docs/distributed.md, which lists each disagreement with its evidence):

=====================================  ===============================================
:func:`natural_frequency`              omega_n = n^2 - Delta_3 (3.70), against the exact
                                       Timoshenko value :func:`timoshenko_frequency`
:func:`resonance_conditions`           Omega near omega_n, 2 omega_n, omega_n/2, omega_n/3, 3 omega_n
:func:`delta1`, :func:`delta2`,        coefficients (3.56), (3.69), (3.70)
:func:`delta3`
:func:`modal_damping`                  mu2 n^4 and the bearing term (printed: -n^2 mu3/pi^2,
                                       re-derived: +4 n^2 mu3/pi^2)
:func:`transition_curves`              principal parametric resonance (3.58)/(3.59), (3.80)
:func:`parametric_resonance`           its nontrivial branches (3.74)-(3.79)
:func:`primary_resonance`              (3.104)-(3.109)
:func:`superharmonic_half`             Omega ~ omega_n/2, (3.122)
:func:`superharmonic_third`            Omega ~ omega_n/3, (3.132) with f11, f21 of (A.30)-(A.31)
:func:`subharmonic_third`              Omega ~ 3 omega_n, (3.146)-(3.149) with f12, f31 (A.33)-(A.34)
:func:`shift_coefficient`              the xi^2 coefficient of the free frequency (f11 at
                                       Omega ~ 1/3, f12 at Omega ~ 3) measured on a model
                                       from its Floquet multipliers
=====================================  ===============================================

``coefficients="rederived"`` (default) uses the corrected forms,
``"printed"`` the dissertation's where they differ.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from cranksynth.core.collocation import periodic_orbit
from cranksynth.core.model import check_system, contract
from cranksynth.errors import ParameterError, check_nonnegative, check_positive
from cranksynth.rod.mms._common import check_choice, check_int, readonly, solve_duffing, warn

__all__ = [
    "COEFFICIENTS", "AmplitudeCurve", "ShiftCoefficient", "SubharmonicThird", "delta1", "delta2",
    "delta3", "f11", "f12", "f21", "f31", "half_forcing", "modal_damping", "natural_frequency",
    "nonlinear_damping", "parametric_resonance", "parametric_strength", "primary_resonance",
    "resonance_conditions", "shift_coefficient", "subharmonic_third", "superharmonic_half",
    "superharmonic_third", "timoshenko_frequency", "transition_curves",
]

pi = math.pi
COEFFICIENTS = ("rederived", "printed")


def _n(n: int) -> int:
    return check_int("n", n, 1, 50)


def _rod(p: Mapping[str, float]) -> dict[str, float]:
    """Validate the rod parameters used here (omega is not needed)."""
    if not isinstance(p, Mapping):
        raise ParameterError("p", p, "a mapping of S, xi, mu2, mu3, mu4, eta, alpha2, alpha3")
    out = {}
    for k in ("S", "mu2", "mu3", "mu4"):
        out[k] = check_nonnegative(k, p.get(k, 0.0))
    out["xi"] = check_nonnegative("xi", p.get("xi", 0.0))
    if out["xi"] >= 1:
        raise ParameterError("xi", p["xi"], "[0, 1)")
    eta = p.get("eta", 0.0)
    out["eta"] = check_nonnegative("eta", eta)
    if out["eta"] > 0.2:
        raise ParameterError("eta", eta, "[0, 0.2]")
    for k in ("alpha2", "alpha3"):
        out[k] = check_positive(k, p.get(k, 1.0))
    return out


# ---------------------------------------------------------------------------
# Coefficients
# ---------------------------------------------------------------------------


def delta1(S: float, n: int = 1) -> float:
    """Delta_1 = (1 + 2S)(n pi)^2 n^2 / 4, eq. (3.56): strength of the parametric term.

    For n = 1 it equals chapter 4's Delta_4 = (2S + 1) pi^2/4 (4.42).
    """
    return (1.0 + 2.0 * check_nonnegative("S", S)) * (_n(n) * pi) ** 2 * n**2 / 4.0


def delta2(S: float, n: int = 1, coefficients: str = "rederived") -> float:
    """Delta_2 of (3.69): the backbone coefficient, omega(a) = omega_n + Delta_2 a^2.

    ``(1/8)(n pi)^2 n^2 [15/8 - (1/3 + S)(n pi)^2]`` (3.69; (3.47) and (A.29)
    print 8/15 for 15/8, (3.127) a plus sign: both contradicted by (3.69),
    (3.152) and by the free-vibration backbone of the model, docs/distributed.md).
    Negative for every S >= 0, n >= 1: softening.  ``coefficients`` is accepted
    for symmetry; both give (3.69).
    """
    check_choice("coefficients", coefficients, COEFFICIENTS)
    n = _n(n)
    return (n * pi) ** 2 * n**2 / 8.0 * (15.0 / 8.0 - (1.0 / 3.0 + check_nonnegative("S", S)) * (n * pi) ** 2)


def delta3(eta: float, alpha2: float, alpha3: float, n: int = 1) -> float:
    """Delta_3 = (n^2/2)(n pi)^2 eta^2 (alpha2 + alpha3), eq. (3.70) with alpha1 eps^2 = eta^2.

    The downward shift of the n-th flexural frequency by shear deformation
    (alpha2) and rotary inertia (alpha3): the first term of the expansion of
    the exact Timoshenko frequency (:func:`timoshenko_frequency`).
    """
    n = _n(n)
    return n**2 / 2.0 * (n * pi) ** 2 * check_nonnegative("eta", eta) ** 2 * (
        check_positive("alpha2", alpha2) + check_positive("alpha3", alpha3))


def timoshenko_frequency(n: int, eta: float, alpha2: float, alpha3: float) -> float:
    """Exact n-th flexural frequency (units of omega_1t) of the pinned-pinned Timoshenko rod.

    With k = n pi and W = pi^4 omega^2 the frequency equation is

        alpha2 alpha3 eta^4 W^2 - (1 + (alpha2 + alpha3) eta^2 k^2) W + k^4 = 0

    (lower root; docs/distributed.md derives it from the linearized (2.51)-(2.53)).
    """
    n = _n(n)
    k2 = (n * pi) ** 2
    e2 = check_positive("eta", eta) ** 2
    a, b = check_positive("alpha2", alpha2), check_positive("alpha3", alpha3)
    B = 1.0 + (a + b) * e2 * k2
    disc = B * B - 4.0 * a * b * e2 * e2 * k2 * k2
    W = 2.0 * k2 * k2 / (B + math.sqrt(disc))         # lower root, cancellation-free
    return math.sqrt(W) / pi**2


def natural_frequency(n: int, eta: float = 0.0, alpha2: float = 1.0, alpha3: float = 1.0) -> float:
    """The MMS value omega_n - Delta_3 = n^2 - (n^2/2)(n pi)^2 eta^2 (alpha2 + alpha3).

    Warns (MMSValidityWarning) when Delta_3 exceeds 10 % of n^2: the expansion
    in eta^2 is then off the exact :func:`timoshenko_frequency` by more than
    about 1 % (docs/distributed.md section 6) and can even turn negative.
    """
    n = _n(n)
    shift = delta3(eta, alpha2, alpha3, n) if eta > 0 else 0.0
    if shift > 0.1 * n**2:
        warn(f"Delta_3 = {shift:.3g} is {shift / n**2:.0%} of omega_n = {n**2}: the eta^2 expansion of "
             "chapter 3 does not hold; use timoshenko_frequency")
    return n**2 - shift


def modal_damping(mu2: float, mu3: float, n: int = 1, coefficients: str = "rederived") -> float:
    """Linear decay rate of the n-th flexural mode: the mu_e of the amplitude equations.

    ``"rederived"``: mu2 n^4 + 4 n^2 mu3 / pi^2 (Kelvin-Voigt plus the bearing
    friction moments opposing the end rotations, from (2.56)/(2.58) with the
    signs of dissipative friction); ``"printed"``: mu2 n^4 - n^2 mu3 / pi^2
    ((3.67), (3.100): the bearings would pump energy in, at a quarter of the
    rate).  The numerics (eigenvalues of the linearized model) give the
    re-derived value (tests/test_distributed.py).
    """
    check_choice("coefficients", coefficients, COEFFICIENTS)
    n = _n(n)
    mu2, mu3 = check_nonnegative("mu2", mu2), check_nonnegative("mu3", mu3)
    if coefficients == "printed":
        return mu2 * n**4 - n**2 * mu3 / pi**2
    return mu2 * n**4 + 4.0 * n**2 * mu3 / pi**2


def nonlinear_damping(mu4: float, n: int = 1) -> float:
    """c of the mu4 a^3 term: (mu4/8)(n pi)^4 n^2 (3.67) (slider friction on the foreshortening rate)."""
    n = _n(n)
    return check_nonnegative("mu4", mu4) * (n * pi) ** 4 * n**2 / 8.0


def parametric_strength(S: float, mu4: float, n: int = 1, coefficients: str = "rederived") -> float:
    """G with s^2 + mu_e^2 = xi^2 G^2 on the transition curves.

    ``"rederived"`` (and (3.58)): G^2 = 4 Delta_1^2 + (n pi)^4 mu4^2 (the slider
    friction force adds a sin(Omega t) part in quadrature with the inertial
    cos(Omega t) part of the axial force); ``"printed"`` (3.59):
    G^2 = 4 Delta_1^2 - (n pi)^4 mu4^2.
    """
    check_choice("coefficients", coefficients, COEFFICIENTS)
    d1 = delta1(S, n)
    f = (n * pi) ** 4 * check_nonnegative("mu4", mu4) ** 2
    g2 = 4 * d1 * d1 + (f if coefficients == "rederived" else -f)
    return math.sqrt(max(g2, 0.0))


def resonance_conditions(n: int = 1, eta: float = 0.0, alpha2: float = 1.0,
                         alpha3: float = 1.0) -> dict[str, float]:
    """Where the resonances of section 3.1 occur for mode n (Omega values).

    ``primary`` omega_n, ``parametric`` 2 omega_n, ``superharmonic_2`` omega_n/2,
    ``superharmonic_3`` omega_n/3, ``subharmonic_3`` 3 omega_n, with omega_n the
    shifted frequency :func:`natural_frequency`.
    """
    w = natural_frequency(n, eta, alpha2, alpha3)
    return {"primary": w, "parametric": 2 * w, "superharmonic_2": w / 2, "superharmonic_3": w / 3,
            "subharmonic_3": 3 * w}


# ---------------------------------------------------------------------------
# Principal parametric resonance (3.2)
# ---------------------------------------------------------------------------


def transition_curves(p: Mapping[str, float], xi, n: int = 1,
                      coefficients: str = "rederived") -> tuple[np.ndarray, np.ndarray]:
    """Transition curves of the principal parametric resonance in the (Omega, xi) plane.

    ``Omega = 2 (omega_n - Delta_3) -+ 2 sqrt(xi^2 G^2 - mu_e^2)`` from (3.58)
    (or (3.80) with the Delta_3 shift), G of :func:`parametric_strength`, mu_e of
    :func:`modal_damping`.  NaN below the tongue's tip (xi G <= mu_e).

    Parameters
    ----------
    p : mapping
        S, mu2, mu3, mu4, eta, alpha2, alpha3 (xi is ignored).
    xi : array_like
        Length ratios in (0, 1).
    """
    r = _rod(p)
    x = np.atleast_1d(np.asarray(xi, float))
    if x.ndim != 1 or not np.all(np.isfinite(x)) or np.any(x <= 0) or np.any(x >= 1):
        raise ParameterError("xi", xi, "values in (0, 1)")
    G = parametric_strength(r["S"], r["mu4"], n, coefficients)
    mu = modal_damping(r["mu2"], r["mu3"], n, coefficients)
    c = 2 * natural_frequency(n, r["eta"], r["alpha2"], r["alpha3"])
    h = np.sqrt(np.maximum((x * G) ** 2 - mu**2, 0.0))
    lo, hi = c - 2 * h, c + 2 * h
    below = x * G <= mu
    lo[below] = np.nan
    hi[below] = np.nan
    return readonly(lo), readonly(hi)


@dataclass(frozen=True)
class AmplitudeCurve:
    """A steady-state branch of a chapter-3 amplitude equation.

    ``amplitude`` is the modal amplitude of the harmonic ``harmonic * Omega`` of q_n.
    """

    label: str
    omega: np.ndarray
    amplitude: np.ndarray
    stable: np.ndarray
    harmonic: float


def parametric_resonance(p: Mapping[str, float], omega=(1.6, 2.4), n: int = 1, points: int = 400,
                         coefficients: str = "rederived") -> tuple[AmplitudeCurve, ...]:
    """Nontrivial period-doubled branches of (3.74): a^2 = x with

        (mu_e + c x)^2 + (s + Delta_3 - Delta_2 x)^2 = xi^2 G^2,   s = (Omega - 2 n^2)/2

    (the printed (3.78)-(3.79) have s - Delta_3, contradicting (3.74) and (3.80)).
    Stability from the slow-flow Jacobian: a branch point is unstable where
    c (mu_e + c x) - Delta_2 (s + Delta_3 - Delta_2 x) < 0 (the saddle branch a_3).
    """
    r = _rod(p)
    n = _n(n)
    lo, hi = omega
    npts = check_int("points", points, 10, 10**5)
    w = np.linspace(check_positive("omega", lo), check_positive("omega", hi), npts)
    mu = modal_damping(r["mu2"], r["mu3"], n, coefficients)
    c = nonlinear_damping(r["mu4"], n)
    D2 = delta2(r["S"], n)
    D3 = delta3(r["eta"], r["alpha2"], r["alpha3"], n) if r["eta"] > 0 else 0.0
    R = r["xi"] * parametric_strength(r["S"], r["mu4"], n, coefficients)
    P = (w - 2 * n**2) / 2 + D3
    k = c * c + D2 * D2
    l_ = mu * c - P * D2
    m = mu * mu + P * P - R * R
    disc = l_ * l_ - k * m
    out = []
    for sign, label in ((1.0, "a2 (3.75)"), (-1.0, "a3 (3.76)")):
        x = (-l_ + sign * np.sqrt(np.where(disc >= 0, disc, np.nan))) / k
        ok = np.isfinite(x) & (x > 0)
        xa = np.where(ok, x, np.nan)
        st = c * (mu + c * xa) - D2 * (P - D2 * xa) >= 0
        out.append(AmplitudeCurve(label, readonly(w[ok]), readonly(np.sqrt(xa[ok])), readonly(st[ok]), 0.5))
    return tuple(out)


# ---------------------------------------------------------------------------
# Primary and secondary resonances
# ---------------------------------------------------------------------------


def _duffing_curve(label: str, F: float, mu: float, c: float, D: float, center: float, omega,
                   scale: float, points: int, harmonic: float) -> AmplitudeCurve:
    lo, hi = omega
    lo, hi = check_positive("omega", lo), check_positive("omega", hi)
    npts = check_int("points", points, 10, 10**5)
    sol = solve_duffing(F, mu, c, D, scale * lo - center, scale * hi - center, npts)
    w = (sol.P + center) / scale
    keep = (w >= lo) & (w <= hi)
    return AmplitudeCurve(label, readonly(w[keep]), readonly(sol.a[keep]), readonly(sol.stable[keep]),
                          harmonic)


def primary_resonance(p: Mapping[str, float], omega=(0.8, 1.2), n: int = 1, points: int = 400,
                      coefficients: str = "rederived") -> AmplitudeCurve:
    """Primary resonance, (3.104): ``a^2 [(mu_e + c a^2)^2 + (s + Delta_3 - Delta_2 a^2)^2] = F^2``.

    s = Omega - n^2, F = n xi / pi (the projection 2/(n pi) of the crank-pin
    forcing xi Omega^2 (1 - x) (3.28)-(3.29), over 2 omega_n).  The printed
    (3.104) doubles the bearing term (-2 n^2 mu3/pi^2) against (3.100)-(3.103);
    the re-derived mu_e is :func:`modal_damping`.
    """
    r = _rod(p)
    n = _n(n)
    D3 = delta3(r["eta"], r["alpha2"], r["alpha3"], n) if r["eta"] > 0 else 0.0
    F = n * r["xi"] / pi
    if F <= 0:
        raise ParameterError("xi", r["xi"], "> 0 for a forced response")
    mu = modal_damping(r["mu2"], r["mu3"], n, coefficients)
    # solve_duffing's x[(mu + c x)^2 + (P + D x)^2] = F^2 with P = s + Delta_3, D = -Delta_2
    return _duffing_curve("primary (3.104)", F, mu, nonlinear_damping(r["mu4"], n), -delta2(r["S"], n),
                          n**2 - D3, omega, 1.0, points, 1.0)


def half_forcing(S: float, mu4: float, n: int = 1) -> float:
    """|F| of the Omega ~ omega_n/2 superharmonic, (3.122) with its parentheses restored:

        F^2 = xi^4 [ (mu4 n pi / 6)^2 + (omega_n / (24 n pi))^2 (3 (1 - cos n pi) - 2 Delta_1 / n^2)^2 ]

    returned per xi^2.  Vanishes (for mu4 = 0) at 2 Delta_1 = 3 n^2 (1 - cos n pi), (3.125).
    """
    n = _n(n)
    a = check_nonnegative("mu4", mu4) * n * pi / 6.0
    b = n**2 / (24.0 * n * pi) * (3.0 * (1.0 - math.cos(n * pi)) - 2.0 * delta1(S, n) / n**2)
    return math.hypot(a, b)


def superharmonic_half(p: Mapping[str, float], omega=None, n: int = 1, points: int = 400,
                       coefficients: str = "rederived") -> AmplitudeCurve:
    """Superharmonic resonance Omega ~ omega_n/2, (3.122): a^2 (mu_e^2 + s^2) = xi^4 F_h^2.

    s = 2 Omega - omega_n; amplitude of the 2 Omega harmonic of q_n (linear in
    the free-oscillation amplitude at this order: no backbone).
    """
    r = _rod(p)
    n = _n(n)
    w0 = n**2 / 2.0
    omega = (0.8 * w0, 1.2 * w0) if omega is None else omega
    F = r["xi"] ** 2 * half_forcing(r["S"], r["mu4"], n)
    mu = modal_damping(r["mu2"], r["mu3"], n, coefficients)
    return _duffing_curve("superharmonic 1/2 (3.122)", max(F, 1e-300), mu, 0.0, 0.0, float(n**2), omega, 2.0,
                          points, 2.0)


def f11(S: float, n: int = 1) -> float:
    """f_1_1 of (A.30), as printed: wrong in sign and size (docs/distributed.md, erratum E1).

    The printed value is (A.26)'s f_1 at Omega = omega_n/3.  The rod's own
    coefficient, measured by :func:`shift_coefficient`, is +0.044 at S = 0.5
    (printed -0.261); pass the measured value as ``f11=`` to
    :func:`superharmonic_third`.
    """
    n = _n(n)
    d1 = delta1(S, n)
    c = math.cos(n * pi)
    return -91 * n**4 / 2304 + 11 * pi**2 * n**6 / 1728 + 5 * n**4 * c / 72 + 5 * n**2 * d1 / 144 - d1**2 / 63


def f21(S: float, n: int = 1) -> float:
    """f_2_1 of (A.31), as printed."""
    n = _n(n)
    d1 = delta1(S, n)
    c = math.cos(n * pi)
    return (-583 * n**3 / (36864 * pi) - 17 * pi * n**5 / 27648 + 61 * n**3 * c / (2304 * pi)
            + 37 * n * d1 / (11520 * pi) + n * d1 * c / (90 * pi) + d1**2 / (360 * n * pi))


def f12(S: float, n: int = 1) -> float:
    """f_1_2 of (A.33), as printed: far too small (docs/distributed.md, erratum E2).

    The printed value is (A.26)'s f_1 at Omega = 3 omega_n.  The rod's own
    coefficient, measured by :func:`shift_coefficient`, is about -670 at
    S = 0.5 (printed -3.80; chapter 4's lumped re-derivation gives -689);
    pass the measured value as ``f12=`` to :func:`subharmonic_third`.
    """
    n = _n(n)
    d1 = delta1(S, n)
    c = math.cos(n * pi)
    return (-1899 * n**4 / 256 - 87 * pi**2 * n**6 / 64 - 189 * n**4 * c / 8 + 405 * n**2 * d1 / 16
            - 27 * d1**2 / 5)


def f31(S: float, n: int = 1) -> float:
    """f_3_1 of (A.34), as printed."""
    n = _n(n)
    S = check_nonnegative("S", S)
    c = math.cos(n * pi)
    return (-189 / 64 * pi * n**5 - 9 / 16 * pi**3 * n**7 + 27 / 16 * n**3 * pi**3 + 27 / 8 * pi**3 * S * n**3
            - 9 / 4 * pi * n**5 * c)


def superharmonic_third(p: Mapping[str, float], omega=None, n: int = 1, points: int = 400,
                        coefficients: str = "rederived", f11: float | None = None) -> AmplitudeCurve:
    """Superharmonic resonance Omega ~ omega_n/3, (3.132):

        a^2 [(mu_e + c a^2 + (mu4/64)(n pi)^2 n^2 xi^2)^2 + (s + f11 xi^2/(2 n^2) + Delta_3 - Delta_2 a^2)^2]
            = (f21 xi^3 / n^2)^2,     s = 3 Omega - omega_n

    ((3.128) prints mu4 twice in the xi^2 damping term; (3.130)-(3.133) have it once).
    f21 is the printed (A.31) (within 2 % of the rod's, docs/distributed.md 5.2);
    ``f11`` defaults to the printed (A.30), which is wrong (:func:`f11`): give the
    coefficient measured on the model, ``shift_coefficient(design, omega_n/3).value``.
    """
    r = _rod(p)
    n = _n(n)
    w0 = n**2 / 3.0
    omega = (0.8 * w0, 1.2 * w0) if omega is None else omega
    xi = r["xi"]
    D3 = delta3(r["eta"], r["alpha2"], r["alpha3"], n) if r["eta"] > 0 else 0.0
    mu = modal_damping(r["mu2"], r["mu3"], n, coefficients) + r["mu4"] / 64 * (n * pi) ** 2 * n**2 * xi**2
    F = abs(f21(r["S"], n)) * xi**3 / n**2
    c11 = _f11(r["S"], n) if f11 is None else float(f11)
    if not math.isfinite(c11):
        raise ParameterError("f11", f11, "a finite number (or None for the printed (A.30))")
    shift = c11 * xi**2 / (2 * n**2) + D3
    return _duffing_curve("superharmonic 1/3 (3.132)", max(F, 1e-300), mu, nonlinear_damping(r["mu4"], n),
                          -delta2(r["S"], n), n**2 - shift, omega, 3.0, points, 3.0)


@dataclass(frozen=True)
class SubharmonicThird:
    """Omega ~ 3 omega_n, (3.146)-(3.149) (mu4 neglected as in the text).

    ``exists``: where p >= 0 and p^2 >= 4 q; ``a2``, ``a3`` the two nontrivial
    amplitudes of the Omega/3 harmonic (NaN where they do not exist).
    """

    omega: np.ndarray
    a2: np.ndarray
    a3: np.ndarray
    exists: np.ndarray


def subharmonic_third(p: Mapping[str, float], omega=None, n: int = 1, points: int = 400,
                      coefficients: str = "rederived", f12: float | None = None) -> SubharmonicThird:
    """Subharmonic resonance of order 3 (section 3.6), (3.146) solved for a^2:

        a^2 = [p_ +- sqrt(p_^2 - 4 Delta_2^2 q)] / (2 Delta_2^2),
        p_ = 2 Delta_2 (s + f12 xi^2/(2 n^2) + Delta_3) + (f31 xi / (4 n^2))^2,
        q  = mu_e^2 + (s + f12 xi^2/(2 n^2) + Delta_3)^2,     s = Omega/3 - omega_n

    with the printed f31 (A.34) and ``f12`` (default the printed (A.33), which is
    far too small, :func:`f12`: give ``shift_coefficient(design, 3 omega_n).value``).
    (3.147) prints sqrt(p^2 - 4 q):
    the Delta_2^2 under the root is lost, and with it the nontrivial branches
    would exist at any xi (even xi = 0) far from resonance.  The section 1.4
    heading calls it "order two"; its equations are order three.
    """
    r = _rod(p)
    n = _n(n)
    w0 = 3.0 * n**2
    lo, hi = (0.8 * w0, 1.2 * w0) if omega is None else omega
    npts = check_int("points", points, 10, 10**5)
    w = np.linspace(check_positive("omega", lo), check_positive("omega", hi), npts)
    D2 = delta2(r["S"], n)
    D3 = delta3(r["eta"], r["alpha2"], r["alpha3"], n) if r["eta"] > 0 else 0.0
    mu = modal_damping(r["mu2"], r["mu3"], n, coefficients)
    c12 = _f12(r["S"], n) if f12 is None else float(f12)
    if not math.isfinite(c12):
        raise ParameterError("f12", f12, "a finite number (or None for the printed (A.33))")
    P = w / 3 - n**2 + c12 * r["xi"] ** 2 / (2 * n**2) + D3
    pp = 2 * D2 * P + (f31(r["S"], n) * r["xi"] / (4 * n**2)) ** 2
    q = mu * mu + P * P
    disc = pp * pp - 4 * D2 * D2 * q
    ok = (pp >= 0) & (disc >= 0)
    root = np.sqrt(np.where(ok, disc, np.nan))
    a2 = np.sqrt((pp + root) / (2 * D2 * D2))
    a3 = np.sqrt(np.maximum((pp - root) / (2 * D2 * D2), 0.0))
    return SubharmonicThird(readonly(w), readonly(np.where(ok, a2, np.nan)),
                            readonly(np.where(ok, a3, np.nan)),
                            readonly(ok))


# the printed coefficients under names the f11=/f12= arguments do not shadow
_f11, _f12 = f11, f12


# ---------------------------------------------------------------------------
# The xi^2 frequency shift measured on a model
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ShiftCoefficient:
    """The coefficient f of the free-frequency shift -f xi^2 / 2 of mode 1 at one Omega.

    ``estimates[i] = -2 (omega(xi_i) - omega_0) / xi_i^2`` at the length
    ratios ``xi``; ``value`` their extrapolation to xi -> 0 (the next term of
    the expansion is O(xi^4) in the shift, O(xi^2) in the estimate);
    ``frequency`` omega_0, the damped free frequency about the orbit at
    ``xi[0] / 100``; ``frequencies`` omega(xi_i).
    """

    omega: float
    xi: tuple[float, ...]
    estimates: np.ndarray
    value: float
    frequency: float
    frequencies: np.ndarray


def _free_frequency(design, omega: float, near: float, undamped: bool) -> float:
    """The free frequency of the least-damped Floquet pair of the orbit at omega.

    A multiplier exp((-mu + i w) T) fixes w only modulo Omega and up to sign:
    the candidate j Omega +- arg(lambda) / T nearest ``near`` (reduced to the
    damped sqrt(near^2 - mu^2) if ``undamped``) is taken; a second candidate
    nearly as near (within twice the distance) is refused.
    """
    orb = periodic_orbit(design, omega)
    lam = orb.multipliers[int(np.argmax(np.abs(orb.multipliers)))]
    T = 2 * pi / omega
    if undamped:
        mu = -math.log(abs(lam)) / T
        near = math.sqrt(max(near * near - mu * mu, 0.0))
    th = abs(math.atan2(lam.imag, lam.real)) / T
    base = round(near / omega) * omega
    cand = sorted((base + j * omega + s * th for j in (-1, 0, 1) for s in (1.0, -1.0)),
                  key=lambda w: abs(w - near))
    if abs(cand[1] - near) < 2 * abs(cand[0] - near) and abs(cand[1] - cand[0]) > 1e-12:
        raise ParameterError("omega", omega, "a speed where the free frequency is not within a few of its "
                             f"shifts of a multiple of Omega/2 (candidates {cand[0]:.6f}, {cand[1]:.6f})")
    return cand[0]


def shift_coefficient(design, omega: float, xi=(0.01, 0.02),
                      frequency: float | None = None) -> ShiftCoefficient:
    """Measure the xi^2 coefficient of mode 1's free frequency at Omega on a model.

    The MMS secular conditions carry a term f xi^2 A that shifts the free
    frequency of mode 1 by -f xi^2 / 2 (f11 at Omega ~ 1/3, (3.129); f12 at
    Omega ~ 3, (3.143); chapter 4's Re f7 for the single-mode ODE).  Near the
    trivial response this frequency is the argument of the least-damped
    Floquet pair of the periodic orbit, so f follows from orbits at two
    length ratios (exact collocation multipliers, no fitting of amplitudes):
    ``-2 (omega(xi) - omega_0) / xi^2``, extrapolated as c0 + c2 xi^2.

    Parameters
    ----------
    design : Design or Configured
        Any rod design (single-mode, N-mode or distributed); its xi is replaced.
    omega : float
        Forcing frequency (units of omega_1t), > 0, away from the primary and
        parametric resonances (there the orbit is not near the trivial one).
    xi : pair of float
        Two distinct length ratios in (0, 0.2]; the shift must stay small
        against the distance of the free frequency from a multiple of Omega/2.
    frequency : float, optional
        Undamped first flexural frequency (units of omega_1t) to pick the
        branch of the multiplier's argument; default the model's lowest
        transverse natural frequency (the distributed rod) or 1.

    Returns
    -------
    ShiftCoefficient

    Raises
    ------
    ParameterError
        Bad xi or omega, or a speed where the free frequency is ambiguous.
    ConvergenceError
        An orbit failed.
    """
    omega = check_positive("omega", omega)
    try:
        xs = tuple(float(x) for x in xi)
    except (TypeError, ValueError):
        raise ParameterError("xi", xi, "two length ratios in (0, 0.2]") from None
    if len(xs) != 2 or not all(0 < x <= 0.2 for x in xs) or xs[0] == xs[1]:
        raise ParameterError("xi", xi, "two distinct length ratios in (0, 0.2]")
    if frequency is None:
        nf = contract(check_system(design, "design").model).natural_frequencies
        frequency = float(nf(design, kind="transverse")[0]) if nf is not None else 1.0
    frequency = check_positive("frequency", frequency)
    # the damped free frequency about the (nearly trivial) orbit at xi[0]/100
    w0 = _free_frequency(design.replace(xi=xs[0] / 100), omega, frequency, True)
    # then continuity: the candidate nearest omega_0 (the shifts are small against Omega/2)
    ws = np.array([_free_frequency(design.replace(xi=x), omega, w0, False) for x in xs])
    est = -2.0 * (ws - w0) / np.square(xs)
    a, b = xs[0] ** 2, xs[1] ** 2
    value = float((b * est[0] - a * est[1]) / (b - a))
    return ShiftCoefficient(float(omega), xs, readonly(est), value, float(w0), readonly(ws))
