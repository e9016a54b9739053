"""Superharmonic resonances Omega ~ 1/2 (section 4.5) and Omega ~ 1/3 (section 4.6)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cranksynth.core.special import SpecialPoint
from cranksynth.errors import ParameterError, check_nonnegative, check_positive
from cranksynth.rod.mms import coefficients as co
from cranksynth.rod.mms._common import MMS_VARIANTS as VARIANTS
from cranksynth.rod.mms._common import (
    NEIGHBOURHOOD,
    Curve,
    CurveSet,
    check_choice,
    check_design,
    check_int,
    check_window,
    segments,
    solve_duffing,
    warn,
)
from cranksynth.rod.params import Design

COEFFICIENTS = ("derived", "printed")


@dataclass(frozen=True)
class SuperharmonicResonance(CurveSet):
    """Free oscillation near Omega = 1/order riding on the forced response.

    ``v ~ Lambda_4 sin(Omega t) + a cos(order Omega t - Phi)`` ((4.105), (4.115)).

    order 2, eqs. (4.102)-(4.107), s = 2 Omega - 1::

        (s^2 + mu2^2) a^2 = xi^4 |Gamma|^2,   |Gamma|^2 = (pi mu_lin/6)^2 + ((3 - Delta_4)/(12 pi))^2

    order 3, eqs. (4.110)-(4.120), s = 3 Omega - 1::

        a^2 [(mu_e + c_nl a^2)^2 + (s + Re f7 xi^2/2 + Delta_5 a^2)^2] = |F3|^2 xi^6,
        mu_e = mu2 - Im f7 xi^2 / 2

    with f7, F3 re-derived (:mod:`cranksynth.rod.mms.coefficients`) or, with
    ``coefficients="printed"``, f7_1 (E.2) and f8_1 (E.5) as (4.113) uses them.

    Attributes
    ----------
    design : Design
    order : {2, 3}
    coefficients : {"derived", "printed"}
    forcing : complex
        Gamma (per xi^2) or F3 (per xi^3); ``|forcing| xi^order`` drives the
        free oscillation.
    frequency_shift : float
        Re f7 xi^2 / 2 (order 3; 0 for order 2): the free oscillation's
        detuning at zero amplitude.
    curves : tuple of Curve
        Amplitude a of the harmonic ``order * Omega``, in branch order.
    omega, amplitude, stable : ndarray
        The curves joined.
    peak_omega, peak_amplitude : float
    amplitude_at_resonance : float
        a at Omega = 1/order exactly (what the suppressing mass ratio minimizes).
    special_points : tuple of SpecialPoint
        Folds of the order-3 response (rare: they need a large amplitude), labels
        ``LP1(1/3)``...; empty for order 2 (a linear resonance, (4.107)).
    suppressing_S : tuple of float
        :func:`suppressing_mass_ratio` for this order and friction.
    """

    design: Design
    order: int
    coefficients: str
    forcing: complex
    frequency_shift: float
    curves: tuple[Curve, ...]
    peak_omega: float
    peak_amplitude: float
    amplitude_at_resonance: float
    special_points: tuple[SpecialPoint, ...]
    suppressing_S: tuple[float, ...]


def _third(d: Design, coefficients: str) -> tuple[complex, complex]:
    if coefficients == "derived":
        return (co.third_f7(d.S, d.mu3, d.mu4, d.variant), co.third_forcing(d.S, d.mu3, d.mu4, d.variant))
    # (4.113): f7_1 of (E.2), the (mu4/32) pi^2 damping of (4.108), |f8_1| of (E.5), mu4 xi^3 dropped
    return complex(co.printed_f7_1(d.S), -math.pi**2 * d.mu4 / 32), complex(0.0, co.printed_f8_1(d.S))


def superharmonic_resonance(design: Design, order: int, omega=None, n: int = 400,
                            coefficients: str = "derived") -> SuperharmonicResonance:
    """MMS frequency response of the superharmonic resonance Omega ~ 1/order.

    Parameters
    ----------
    design : Design
    order : {2, 3}
        2: Omega ~ 1/2, eqs. (4.102)-(4.107); 3: Omega ~ 1/3, eqs. (4.110)-(4.120).
    omega : (float, float), optional
        Window; default 1/order * (0.75, 1.25).  Beyond +-50 %: error; beyond
        +-25 %: MMSValidityWarning.
    n : int
        Points per curve, 10..100000.
    coefficients : {"derived", "printed"}
        Order 3 only: the re-derived f7, F3 (default; they agree with the
        numerics) or the printed (E.2), (E.5).  Order 2: (4.107) is correct as
        printed; "printed" only drops mu3 (the dissertation's ordering).

    Returns
    -------
    SuperharmonicResonance

    Examples
    --------
    >>> import cranksynth as cs
    >>> r = cs.mms.superharmonic_resonance(cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed"), 2)
    >>> round(r.peak_omega, 6), round(r.peak_amplitude, 8)
    (0.5, 0.00025661)
    """
    d = check_design(design)
    order = check_int("order", order, 2, 3)
    n = check_int("n", n, 10, 100000)
    coefficients = check_choice("coefficients", coefficients, COEFFICIENTS)
    center = 1.0 / order
    lo, hi = check_window(omega, center, f"superharmonic (Omega ~ 1/{order})")
    sup = suppressing_mass_ratio(order, mu3=d.mu3, mu4=d.mu4, variant=d.variant, coefficients=coefficients)
    if order == 2:
        mu3 = d.mu3 if coefficients == "derived" else 0.0
        gam = co.half_forcing(d.S, mu3, d.mu4, d.variant)
        if d.mu2 <= 0:
            raise ParameterError("mu2", d.mu2, "> 0", "the steady state (4.107) needs damping")
        w = np.linspace(lo, hi, n)
        a = d.xi**2 * abs(gam) / np.hypot(2 * w - 1, d.mu2)
        curve = Curve("superharmonic Omega ~ 1/2 (4.107)", w, a, np.ones(n, bool), 2.0)
        peak = d.xi**2 * abs(gam) / d.mu2
        return SuperharmonicResonance(d, 2, coefficients, gam, 0.0, (curve,), 0.5, peak, peak, (), sup)
    f7, F3 = _third(d, coefficients)
    mu_e = d.mu2 - f7.imag * d.xi**2 / 2
    if mu_e <= 0:
        raise ParameterError("mu2", d.mu2, "> 0", "the steady state (4.113) needs damping")
    c = co.nonlinear_damping(d.mu4, d.variant)
    D = co.delta5(d.S)
    shift = f7.real * d.xi**2 / 2
    F = abs(F3) * d.xi**3
    label = "superharmonic Omega ~ 1/3 (4.113)" + (", printed f7_1, f8_1" if coefficients == "printed"
                                                   else "")
    if F == 0.0:
        w = np.linspace(lo, hi, n)
        curve = Curve(label, w, np.zeros(n), np.ones(n, bool), 3.0)
        return SuperharmonicResonance(d, 3, coefficients, F3, shift, (curve,), (1 - shift) / 3, 0.0, 0.0,
                                      (), sup)
    sol = solve_duffing(F, mu_e, c, D, 3 * lo - 1 + shift, 3 * hi - 1 + shift, n)
    s = sol.P - shift
    w = (1.0 + s) / 3.0
    inside = (w >= lo) & (w <= hi)
    curves = tuple(Curve(label + (f" part {i + 1}" if i else ""), w[g], sol.a[g], sol.stable[g], 3.0)
                   for i, g in enumerate(segments(inside)))
    peak_s = sol.peak[0] - shift
    if abs(peak_s) > NEIGHBOURHOOD:
        warn(f"superharmonic 1/3: predicted peak detuning {peak_s:.3g} is not small; the ordering fails")
    pts = tuple(SpecialPoint("LP", (1.0 + P - shift) / 3.0, amplitude=a, source="mms",
                             label=f"LP{k + 1}(1/3)") for k, (P, a) in enumerate(sol.folds))
    a_res = _amplitude_at(F, mu_e, c, D, shift)
    return SuperharmonicResonance(d, 3, coefficients, F3, shift, curves, (1.0 + peak_s) / 3.0, sol.peak[1],
                                  a_res, pts, sup)


def _amplitude_at(F: float, mu: float, c: float, D: float, P: float) -> float:
    """Largest a with a^2 [(mu + c a^2)^2 + (P + D a^2)^2] = F^2 (cubic in a^2)."""
    poly = np.polynomial.Polynomial([-F**2, mu**2 + P**2, 2 * (mu * c + P * D), c**2 + D**2])
    r = [z.real for z in poly.roots() if abs(z.imag) <= 1e-9 * max(1.0, abs(z)) and z.real > 0]
    return math.sqrt(max(r)) if r else 0.0


def suppressing_mass_ratio(order: int, *, mu3: float = 0.0, mu4: float = 0.0, variant: str = "printed",
                           coefficients: str = "derived", S_max: float = 10.0) -> tuple[float, ...]:
    """Mass ratios S that minimize the superharmonic's forcing, ascending.

    The free oscillation of the Omega ~ 1/order superharmonic is driven by a
    forcing xi^order |Gamma(S)| (order 2, (4.107)) or xi^order |F3(S)| (order 3,
    (4.113)); the S that minimize it suppress the superharmonic independently of
    xi and mu2 to leading order (sections 4.5, 4.6, 4.8.3).

    Parameters
    ----------
    order : {2, 3}
    mu3, mu4 : float
        Bearing and slider friction (>= 0); they change the order-3 minimizers.
    variant : {"printed", "consistent"}
    coefficients : {"derived", "printed"}
        Order 3: the re-derived F3 (default) or the roots of the printed f8_1 (E.5).
    S_max : float
        Search S in [0, S_max].

    Returns
    -------
    tuple of float
        Order 2: (6/pi^2 - 1/2,) = (0.10793,), where Delta_4 = 3 (any friction).
        Order 3, no friction: the two roots of the corrected f8_1,
        (0.14324, 1.52278) for the printed variant (the text's "about 1.40"
        and "about 1.44" are neither; the printed (E.5) gives 0.14460, 1.77472).
        With friction: the local minimizers of |F3(S)| (no longer zeros).

    Examples
    --------
    >>> from cranksynth import mms
    >>> [round(s, 5) for s in mms.suppressing_mass_ratio(2)]
    [0.10793]
    >>> [round(s, 5) for s in mms.suppressing_mass_ratio(3)]
    [0.14324, 1.52278]
    """
    order = check_int("order", order, 2, 3)
    mu3 = check_nonnegative("mu3", mu3)
    mu4 = check_nonnegative("mu4", mu4)
    if variant not in VARIANTS:
        raise ParameterError("variant", variant, " or ".join(map(repr, VARIANTS)))
    coefficients = check_choice("coefficients", coefficients, COEFFICIENTS)
    S_max = check_positive("S_max", S_max)
    if order == 2:
        s = 6.0 / math.pi**2 - 0.5
        return (s,) if s <= S_max else (S_max,)
    if coefficients == "printed":
        pi = math.pi
        roots = np.roots([-pi**3 / 1440, 461 * pi / 23040 - pi**3 / 1440,
                          -5 / (64 * pi) + 17 * pi / 2160 - pi**3 / 5760])
        return tuple(sorted(float(r.real) for r in roots if abs(r.imag) < 1e-12 and 0 <= r.real <= S_max))
    # |F3(S)|^2 with Re F3 linear and Im F3 quadratic in S: stationary points of a quartic
    z0 = co.third_forcing(0.0, mu3, mu4, variant)
    z1 = co.third_forcing(1.0, mu3, mu4, variant)
    z2 = co.third_forcing(2.0, mu3, mu4, variant)
    re = np.polynomial.Polynomial.fit([0, 1, 2], [z0.real, z1.real, z2.real], 2, domain=[0, 2], window=[0, 2])
    im = np.polynomial.Polynomial.fit([0, 1, 2], [z0.imag, z1.imag, z2.imag], 2, domain=[0, 2], window=[0, 2])
    g = re * re + im * im
    dg, ddg = g.deriv(), g.deriv(2)
    cand = [float(r.real) for r in dg.roots()
            if abs(r.imag) < 1e-9 and 0 <= r.real <= S_max and ddg(r.real) > 0]
    if dg(0.0) > 0:
        cand.append(0.0)
    return tuple(sorted(cand))
