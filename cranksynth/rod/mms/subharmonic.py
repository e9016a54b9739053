"""Subharmonic resonance Omega ~ 3 (section 4.7, eqs. (4.121)-(4.135))."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from cranksynth.core.special import SpecialPoint
from cranksynth.errors import ParameterError
from cranksynth.rod.mms import coefficients as co
from cranksynth.rod.mms._common import (
    FAR,
    Curve,
    CurveSet,
    check_choice,
    check_design,
    check_int,
    check_points,
    check_window,
    readonly,
    segments,
)
from cranksynth.rod.mms.superharmonic import COEFFICIENTS
from cranksynth.rod.params import Design

#: Largest amplitude traced on an unbounded branch (v = a L; far beyond MMS validity).
A_CAP = 0.5


@dataclass(frozen=True)
class SubharmonicResonance(CurveSet):
    """The Omega ~ 3 subharmonic: a free oscillation at Omega/3 sustained by the
    quadratic terms, ``v ~ a cos(Omega t/3 - Phi/3) + Lambda_4 sin(Omega t)`` (4.134).

    Nontrivial steady states (s = Omega/3 - 1, from Omega = 3 + 3 epsilon^2 sigma (4.121))::

        (s + Re f7 xi^2/2 + Delta_5 a^2)^2 + (mu_e + c_nl a^2)^2 = (|G| xi / 4)^2 a^2    (4.126)
        mu_e = mu2 - Im f7 xi^2 / 2

    The trivial state a = 0 always exists and is stable.

    Attributes
    ----------
    design : Design
    coefficients : {"derived", "printed"}
        Re-derived f7 and G (default) or the printed f7_2 (E.3) and
        ``2 j pi Omega xi + (9/8) mu4 pi^3 xi`` of (4.122).
    G : complex
        Coefficient of conj(A)^2 per xi.
    f7 : complex
    curves : tuple of Curve
        The nontrivial branch (amplitude of the Omega/3 harmonic, harmonic 1/3),
        stable on its upper part (larger a), a saddle on the lower part.
    fold_omega : tuple of float
        Existence boundaries: Omega where the two nontrivial states merge
        (a fold of the period-3 branch); for S > 0, mu4 = 0 the single upper
        bound: subharmonics exist for Omega below it.
    special_points : tuple of SpecialPoint
        The folds as LPs of the period-3 branch (label ``LP(3T)``); they are
        not points of the period-1 branch.
    slow_flow : tuple of float
        (g, mu_e, c_nl, Delta_5, shift) of the amplitude equation above, with
        g = |G| xi / 4 and shift = Re f7 xi^2 / 2.
    """

    design: Design
    coefficients: str
    G: complex
    f7: complex
    curves: tuple[Curve, ...]
    fold_omega: tuple[float, ...]
    special_points: tuple[SpecialPoint, ...]
    slow_flow: tuple[float, float, float, float, float]

    def exists(self, omega) -> np.ndarray:
        """Whether nontrivial subharmonic states exist at these Omega.

        The corrected criterion (4.131)/(4.132), for any mu4: the quadratic
        ``(D^2 + c^2) x^2 + (2 P D + 2 mu_e c - g^2) x + P^2 + mu_e^2 = 0`` in
        x = a^2 (P = s + shift, g = |G| xi/4) has a positive root.
        """
        w = check_points(omega, 3.0, "subharmonic (Omega ~ 3)")
        g, mu, c, D, shift = self.slow_flow
        P = w / 3.0 - 1.0 + shift
        b = 2 * P * D + 2 * mu * c - g**2
        A2 = D**2 + c**2
        if A2 == 0:
            return readonly(np.ones(w.shape, bool) if g > 0 else np.zeros(w.shape, bool))
        disc = b * b - 4 * A2 * (P**2 + mu**2)
        return readonly((disc >= 0) & (b < 0))


def _params(d: Design, coefficients: str) -> tuple[complex, complex]:
    if coefficients == "derived":
        return co.sub_forcing(d.S, d.mu3, d.mu4, d.variant), co.sub_f7(d.S, d.mu3, d.mu4, d.variant)
    return (complex(9 * math.pi**3 * d.mu4 / 8, 6 * math.pi),
            complex(co.printed_f7_2(d.S), -81 * math.pi**2 * d.mu4 / 32))


def subharmonic_resonance(design: Design, omega=None, n: int = 400,
                          coefficients: str = "derived") -> SubharmonicResonance:
    """MMS analysis of the subharmonic resonance Omega ~ 3, eqs. (4.124)-(4.133).

    Parameters
    ----------
    design : Design
    omega : (float, float), optional
        Window; default (2.25, 3.75).  Beyond +-50 % of 3: error; beyond +-25 %:
        MMSValidityWarning.
    n : int
        Points per branch arm, 10..100000.
    coefficients : {"derived", "printed"}
        The re-derived coefficients (default; the predicted existence boundary
        agrees with the numerics) or the printed ones.

    Returns
    -------
    SubharmonicResonance

    Examples
    --------
    >>> import cranksynth as cs
    >>> r = cs.mms.subharmonic_resonance(cs.Design(S=0.5, xi=0.01, mu2=0.001, variant="printed"))
    >>> [round(w, 3) for w in r.fold_omega]
    [3.106]
    """
    d = check_design(design)
    n = check_int("n", n, 10, 100000)
    coefficients = check_choice("coefficients", coefficients, COEFFICIENTS)
    lo, hi = check_window(omega, 3.0, "subharmonic (Omega ~ 3)")
    G, f7 = _params(d, coefficients)
    g = abs(G) * d.xi / 4
    mu = d.mu2 - f7.imag * d.xi**2 / 2
    if mu <= 0:
        raise ParameterError("mu2", d.mu2, "> 0", "the steady states (4.126) need damping")
    c = co.nonlinear_damping(d.mu4, d.variant)
    D = co.delta5(d.S)
    shift = f7.real * d.xi**2 / 2
    par = (g, mu, c, D, shift)
    # Parametrize the nontrivial states by the phase theta of
    #   mu + c a^2 = g a cos(theta),  P + D a^2 = g a sin(theta)
    arms = []
    if c == 0:
        # a = mu / (g cos theta) grows without bound towards theta = +-pi/2: stop at A_CAP
        ratio = mu / (g * A_CAP) if g > 0 else math.inf
        if ratio < 1:
            th = math.acos(ratio) * np.sin(0.5 * math.pi * np.linspace(-1, 1, 2 * n))
            arms.append((th, mu / (g * np.cos(th))))
    elif g * g >= 4 * c * mu:
        thm = math.acos(min(1.0, 2 * math.sqrt(c * mu) / g))
        th = thm * np.sin(0.5 * math.pi * np.linspace(-1, 1, n))
        disc = np.sqrt(np.maximum(g**2 * np.cos(th) ** 2 - 4 * c * mu, 0.0))
        lower = (g * np.cos(th) - disc) / (2 * c)
        upper = (g * np.cos(th) + disc) / (2 * c)
        arms.append((np.concatenate([th, th[::-1]]), np.concatenate([lower, upper[::-1]])))
    curves, folds = [], []
    for th, a in arms:
        x = a * a
        P = g * a * np.sin(th) - D * x
        qprime = 2 * D * (P + D * x) + 2 * c * (mu + c * x) - g**2
        w = 3.0 * (1.0 + P - shift)
        for i in np.flatnonzero(np.sign(qprime[1:]) * np.sign(qprime[:-1]) < 0):
            folds.append(_fold(th[i], th[i + 1], a[i], a[i + 1], par))
        inside = (w >= lo) & (w <= hi)
        label = "subharmonic Omega ~ 3 (4.126)" + (", printed coefficients" if coefficients == "printed"
                                                   else "")
        for k, s in enumerate(segments(inside)):
            curves.append(Curve(label + (f" part {k + 1}" if k else ""), w[s], a[s], qprime[s] > 0, 1 / 3))
    # folds far outside the resonance (a closed branch's far end) are extrapolation
    folds = sorted(f for f in folds if 3.0 * (1 - FAR) <= f[0] <= 3.0 * (1 + FAR))
    pts = tuple(SpecialPoint("LP", wf, amplitude=af, source="mms", label="LP(3T)") for wf, af in folds)
    return SubharmonicResonance(d, coefficients, G, f7, tuple(curves), tuple(wf for wf, _ in folds), pts, par)


def _fold(t0: float, t1: float, a0: float, a1: float, par) -> tuple[float, float]:
    """Locate Q'(x) = 0 between two branch points (same arm), by bisection in theta."""
    g, mu, c, D, shift = par

    def state(th: float, upper: bool) -> tuple[float, float]:
        if c == 0:
            a = mu / (g * math.cos(th))
        else:
            disc = math.sqrt(max(g**2 * math.cos(th) ** 2 - 4 * c * mu, 0.0))
            a = (g * math.cos(th) + (disc if upper else -disc)) / (2 * c)
        return a, g * a * math.sin(th) - D * a * a

    upper = c != 0 and (a0 + a1) / 2 > g * math.cos(0.5 * (t0 + t1)) / (2 * c)

    def qp(th: float) -> float:
        a, P = state(th, upper)
        x = a * a
        return 2 * D * (P + D * x) + 2 * c * (mu + c * x) - g**2

    th = brentq(qp, min(t0, t1), max(t0, t1), xtol=1e-15)
    a, P = state(th, upper)
    return 3.0 * (1.0 + P - shift), a
