"""Principal parametric resonance, Omega ~ 2 (section 4.3, eqs. (4.37)-(4.71))."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cranksynth.core.special import SpecialPoint
from cranksynth.errors import ParameterError
from cranksynth.rod.mms import coefficients as co
from cranksynth.rod.mms._common import (
    NEIGHBOURHOOD,
    Curve,
    CurveSet,
    check_choice,
    check_design,
    check_int,
    check_window,
    readonly,
    segments,
    warn,
)
from cranksynth.rod.mms.linear import linear_amplitude
from cranksynth.rod.params import Design


@dataclass(frozen=True)
class ParametricResonance(CurveSet):
    """The Omega ~ 2 analysis: transition curves, nontrivial branches, stability.

    Physical form (s = (Omega - 2)/2, from Omega = 2 + 2 epsilon sigma (4.37),
    (4.54)); ``v ~ a cos(Omega t / 2 - Phi)`` on the period-doubled branch::

        transition (4.45)/(4.46):  s^2 + mu2^2 = xi^2 G^2,   G^2 = 4 Delta_4^2 + pi^4 mu_lin^2
        branches (4.61):           (mu2 + c_nl a^2)^2 + (s + Delta a^2)^2 = xi^2 G^2

    ``mu_lin`` = mu4 - mu3 (printed variant; the dissertation drops mu3),
    ``c_nl`` = pi^4 mu4 / 8, ``Delta`` = Delta_5 (4.58) or Delta_2' (5.5).

    Attributes
    ----------
    design : Design
    nonlinearity : {"lumped", "distributed"}
    tongue : bool
        Whether the trivial (period-1) response loses stability at all
        (xi G > mu2).
    pd_omega : ndarray, shape (2,) or (0,)
        PD1, PD2 of (4.46): Omega = 2 -+ 2 sqrt(xi^2 G^2 - mu2^2).
    pd_omega_second_order : ndarray
        With the O(epsilon^2) correction
        (:func:`cranksynth.rod.mms.coefficients.pd_second_order_shift`).
    error_estimate : ndarray
        |pd_omega_second_order - pd_omega|: the size of the O(epsilon^2) term
        that the chapter-4 result neglects.
    width, width_second_order : float
        PD2 - PD1 (0 without a tongue).
    curves : tuple of Curve
        The trivial branch (amplitude: the forced response X (4.25), harmonic 1;
        stable outside the tongue) and the nontrivial period-doubled branch(es)
        (amplitude a of the Omega/2 harmonic, harmonic 0.5), with stability from
        the corrected Jacobian (4.70): unstable where
        c_nl (mu2 + c_nl a^2) + Delta (s + Delta a^2) < 0.
    branch_fold_omega : float
        Where the a2 and a3 branches meet (slider friction, c_nl > 0), nan otherwise.
    special_points : tuple of SpecialPoint
        PD1, PD2 (first order; ``precision`` carries ``error_estimate``), source "mms".
    """

    design: Design
    nonlinearity: str
    tongue: bool
    pd_omega: np.ndarray
    pd_omega_second_order: np.ndarray
    error_estimate: np.ndarray
    width: float
    width_second_order: float
    curves: tuple[Curve, ...]
    branch_fold_omega: float
    special_points: tuple[SpecialPoint, ...]


def _tongue(d: Design) -> tuple[float, float]:
    """(xi G, mu2)."""
    G = math.sqrt(4 * co.delta4(d.S) ** 2 + math.pi**4 * co.linear_friction(d.mu3, d.mu4, d.variant) ** 2)
    return d.xi * G, d.mu2


def transition_curves(design: Design, xi, order: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The transition curves (4.45)/(4.46) in the (Omega, xi) plane.

    Parameters
    ----------
    design : Design
        S, the damping and the variant (its xi is ignored).
    xi : array_like
        Length ratios in (0, 1).
    order : {1, 2}
        2 adds the O(epsilon^2) correction.

    Returns
    -------
    omega_pd1, omega_pd2 : ndarray
        NaN where xi G <= mu2 (no instability: below the tongue's tip).
    """
    d = check_design(design)
    order = check_int("order", order, 1, 2)
    x = np.atleast_1d(np.asarray(xi, float))
    if x.ndim != 1 or not np.all(np.isfinite(x)) or np.any(x <= 0) or np.any(x >= 1):
        raise ParameterError("xi", xi, "values in (0, 1)")
    lo, hi = np.full(x.shape, np.nan), np.full(x.shape, np.nan)
    for i, xv in enumerate(x):
        dd = d.replace(xi=float(xv))
        xg, mu = _tongue(dd)
        if xg > mu:
            d1 = np.array([-2.0, 2.0]) * math.sqrt(xg**2 - mu**2)
            w = 2.0 + d1 + (co.pd_second_order_shift(dd, d1) if order == 2 else 0.0)
            lo[i], hi[i] = w
    return readonly(lo), readonly(hi)


def parametric_resonance(design: Design, omega=None, n: int = 400,
                         nonlinearity: str = "lumped") -> ParametricResonance:
    """MMS analysis of the principal parametric resonance, eqs. (4.45)-(4.71).

    Parameters
    ----------
    design : Design
    omega : (float, float), optional
        Window; default (1.5, 2.5).  Beyond +-50 % of 2: error; beyond +-25 %:
        MMSValidityWarning.
    n : int
        Points per curve, 10..100000.
    nonlinearity : {"lumped", "distributed"}
        Delta_5 (4.58) or Delta_2' (5.5) in (5.15)-(5.16).

    Returns
    -------
    ParametricResonance

    Warns
    -----
    MMSValidityWarning
        If the tongue's half-width is not small compared with 2 (xi G > 0.25), or
        if without cubic terms (S = 0, mu4 = 0, lumped) the analysis predicts no
        saturation (no nontrivial branch at this order).

    Examples
    --------
    >>> import cranksynth as cs
    >>> r = cs.mms.parametric_resonance(cs.case(5))
    >>> [round(float(w), 4) for w in r.pd_omega], [round(float(w), 4) for w in r.pd_omega_second_order]
    ([1.8067, 2.1933], [1.834, 2.2206])
    """
    d = check_design(design)
    n = check_int("n", n, 10, 100000)
    nonlinearity = check_choice("nonlinearity", nonlinearity, ("lumped", "distributed"))
    lo, hi = check_window(omega, 2.0, "principal parametric (Omega ~ 2)")
    xg, mu = _tongue(d)
    D = co.delta5(d.S) if nonlinearity == "lumped" else co.delta2_distributed(d.S)
    c = co.nonlinear_damping(d.mu4, d.variant)
    tongue = xg > mu
    if xg > NEIGHBOURHOOD:
        warn(f"parametric resonance: xi G = {xg:.3g} > {NEIGHBOURHOOD}: the instability region is not "
             "a small neighbourhood of Omega = 2 and the first-order transition curves are inaccurate")
    # trivial branch
    w = np.linspace(lo, hi, n)
    P = (w - 2.0) / 2.0
    trivial_stable = P**2 + mu**2 >= xg**2
    curves = [Curve("trivial branch, stability (4.46)", w, linear_amplitude(d.xi, d.mu2, w),
                    trivial_stable, 1.0)]
    pts: list[SpecialPoint] = []
    fold = math.nan
    if tongue:
        P0 = math.sqrt(xg**2 - mu**2)
        d1 = np.array([-2 * P0, 2 * P0])
        pd = 2.0 + d1
        pd2 = pd + co.pd_second_order_shift(d, d1)
        err = np.abs(pd2 - pd)
        for k, (wk, ek) in enumerate(zip(pd, err, strict=True)):
            pts.append(SpecialPoint("PD", float(wk), amplitude=float(linear_amplitude(d.xi, d.mu2, wk)),
                                    precision=float(ek), source="mms", label=f"PD{k + 1}"))
        label = "period-doubled branch (4.61)" + (" with Delta_2' (5.5)" if nonlinearity == "distributed"
                                                  else "")
        if c > 0:
            th0 = math.acos(mu / xg)
            u = np.linspace(-1.0, 1.0, 2 * n)
            th = th0 * np.sin(0.5 * math.pi * u)          # denser near the PDs
            x = np.maximum((xg * np.cos(th) - mu) / c, 0.0)
            Pb = xg * np.sin(th) - D * x
            st = c * np.cos(th) + D * np.sin(th) >= 0
            branches = [(Pb, x, st)]
            if D > 0 and math.atan(c / D) < th0:
                thf = -math.atan(c / D)
                xf = (xg * math.cos(thf) - mu) / c
                fold = 2.0 + 2.0 * (xg * math.sin(thf) - D * xf)
        elif D > 0:
            branches = []
            for sgn in (-1.0, 1.0):
                xmax = max((sgn * P0 - (lo - 2.0) / 2.0) / D, 0.0)
                x = xmax * np.linspace(0.0, 1.0, n) ** 2
                branches.append((sgn * P0 - D * x, x, np.full(n, sgn > 0)))
        else:
            branches = []
            warn("parametric resonance: no cubic term at this order (S = 0, mu4 = 0): the analysis "
                 "predicts unbounded growth inside the tongue, no nontrivial branch (the numerics show a "
                 "weak hardening, section 6.4)")
        for Pb, x, st in branches:
            wb = 2.0 + 2.0 * Pb
            inside = (wb >= lo) & (wb <= hi)
            for s in segments(inside):
                curves.append(Curve(label, wb[s], np.sqrt(x[s]), st[s], 0.5))
        width, width2 = float(pd[1] - pd[0]), float(pd2[1] - pd2[0])
    else:
        pd = pd2 = err = np.zeros(0)
        width = width2 = 0.0
    return ParametricResonance(d, nonlinearity, bool(tongue), readonly(pd), readonly(pd2), readonly(err),
                               width, width2, tuple(curves), fold, tuple(pts))
