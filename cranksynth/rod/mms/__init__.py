"""The multiple-scales (MMS) analysis of chapter 4, checked against the numerics.

Each resonance of the dissertation's chapter 4 is a function of a
:class:`~cranksynth.Design` returning a frozen result with arrays of Omega and
amplitude, stability flags and the predicted special points, in physical
variables: the detunings and epsilon-orderings are converted consistently
(Omega = 2 + 2 epsilon sigma gives s = (Omega - 2)/2, and so on), so nothing
depends on the bookkeeping epsilon.

=====================================  =========================================
:func:`linear_response`                (4.23)-(4.26)
:func:`primary_resonance`              Omega ~ 1: (4.92)-(4.97)
:func:`parametric_resonance`           Omega ~ 2: (4.45)/(4.46), (4.61)-(4.71)
:func:`transition_curves`              (4.46) in the (Omega, xi) plane
:func:`superharmonic_resonance`        Omega ~ 1/2 (4.102)-(4.107), 1/3 (4.110)-(4.120)
:func:`subharmonic_resonance`          Omega ~ 3: (4.124)-(4.133)
:func:`nonlinearity_coefficients`      Delta_5 (4.58) beside Delta_2' (5.5)
:func:`predicted_special_points`       LP and PD as :class:`~cranksynth.SpecialPoint`
:func:`predicted_windows`              each of them with its formula's neighbourhood
:func:`suppressing_mass_ratio`         S minimizing the 1/2 or 1/3 superharmonic
:func:`frequency_response`             all curves over an Omega range (overlays)
=====================================  =========================================

Where the printed formulas are wrong (f7, f8 of Appendix E, the Omega ~ 3
coupling, the stability statement of (4.70)/(4.71), the conversion behind Table
6.2's PD column, ...), the module uses re-derived coefficients
(:mod:`cranksynth.rod.mms.derivation`, confirmed against the numerical periodic
response); docs/mms.md lists every disagreement.  Speeds outside a resonance's
neighbourhood raise :class:`MMSValidityWarning` (beyond +-25 %) or
:class:`~cranksynth.ParameterError` (beyond +-50 %).

Examples
--------
>>> import cranksynth as cs
>>> [(p.kind, round(p.omega, 4)) for p in cs.mms.predicted_special_points(cs.case(5))]
[('LP', 0.9296), ('LP', 0.8451), ('PD', 1.8067), ('PD', 2.1933)]
"""

from __future__ import annotations

import warnings

import numpy as np

from cranksynth.core.special import SpecialPoint
from cranksynth.errors import ParameterError, check_positive
from cranksynth.rod.mms._common import (
    FAR,
    MMS_VARIANTS,
    NEIGHBOURHOOD,
    Curve,
    MMSValidityWarning,
    check_design,
    check_int,
)
from cranksynth.rod.mms.coefficients import NonlinearityCoefficients, nonlinearity_coefficients
from cranksynth.rod.mms.linear import LinearResponse, linear_response
from cranksynth.rod.mms.parametric import ParametricResonance, parametric_resonance, transition_curves
from cranksynth.rod.mms.primary import PrimaryResonance, primary_resonance
from cranksynth.rod.mms.subharmonic import SubharmonicResonance, subharmonic_resonance
from cranksynth.rod.mms.superharmonic import (
    SuperharmonicResonance,
    superharmonic_resonance,
    suppressing_mass_ratio,
)
from cranksynth.rod.params import Design

__all__ = [
    "Curve", "FAR", "LinearResponse", "MMSValidityWarning", "MMS_VARIANTS", "NEIGHBOURHOOD",
    "NonlinearityCoefficients",
    "ParametricResonance", "PrimaryResonance", "SubharmonicResonance", "SuperharmonicResonance",
    "frequency_response", "linear_response", "nonlinearity_coefficients", "parametric_resonance",
    "predicted_special_points", "predicted_windows", "primary_resonance", "subharmonic_resonance",
    "superharmonic_resonance", "suppressing_mass_ratio", "transition_curves",
]


def predicted_special_points(design: Design, order: int = 1) -> list[SpecialPoint]:
    """The folds and period doublings of the period-1 response that MMS predicts.

    Parameters
    ----------
    design : Design
    order : {1, 2}
        1: the chapter-4 results: PD1, PD2 from (4.46), LPs from (4.92)/(4.97)
        (and folds of the 1/3 superharmonic, rarely present).  2: the PDs with
        the O(epsilon^2) correction (not in the dissertation).

    Returns
    -------
    list of SpecialPoint
        Sorted by Omega within each resonance, primary folds first in branch
        order (like :func:`cranksynth.frequency_response`): kind "LP"/"PD",
        ``source="mms"``, ``amplitude`` the MMS amplitude (a at an LP; the
        forced X (4.25) at a PD), ``precision`` the estimated O(epsilon^2)
        error for first-order PDs (nan otherwise), labels LP1, LP2, PD1, PD2.
        The subharmonic's folds are on the period-3 branch and not listed
        (see :func:`subharmonic_resonance`).

    Examples
    --------
    >>> import cranksynth as cs
    >>> pts = cs.mms.predicted_special_points(cs.case(5), order=2)
    >>> [round(p.omega, 4) for p in pts if p.kind == "PD"]
    [1.834, 2.2206]
    """
    return [sp for sp, _ in _predicted(design, order)]


def predicted_windows(design: Design, order: int = 1) -> list[tuple[SpecialPoint, tuple[float, float]]]:
    """Each point of :func:`predicted_special_points` with the neighbourhood of its
    resonance, where the formula that gave it applies.

    The window is ``center * (1 -+ NEIGHBOURHOOD)`` (Omega; the centre 1 for the
    primary resonance's folds, 1/3 for the superharmonic's, 2 for the parametric
    PDs): the expansions are about the centre, and beyond the window the
    ordering behind the formula fails.  A point outside its own window is a
    number of the formula, not a prediction of the rod; it compares with no
    numerical point, and a numerical point outside the window is not that
    resonance's.

    Returns
    -------
    list of (SpecialPoint, (lo, hi))
        In the order of :func:`predicted_special_points`.

    Examples
    --------
    >>> import cranksynth as cs
    >>> [(p.label, w) for p, w in cs.mms.predicted_windows(cs.case(5)) if p.kind == "PD"]
    [('PD1', (1.5, 2.5)), ('PD2', (1.5, 2.5))]
    """
    return [(sp, (c * (1 - NEIGHBOURHOOD), c * (1 + NEIGHBOURHOOD))) for sp, c in _predicted(design, order)]


def _predicted(design: Design, order: int) -> list[tuple[SpecialPoint, float]]:
    """The predicted points with the centre of their resonance (Omega)."""
    d = check_design(design)
    order = check_int("order", order, 1, 2)
    pts: list[tuple[SpecialPoint, float]] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MMSValidityWarning)
        prim = primary_resonance(d, n=200)
        third = superharmonic_resonance(d, 3, n=200)
        par = parametric_resonance(d, n=20)
    seen = set()
    for w in caught:
        msg = str(w.message)
        # the missing cubic term only concerns the period-doubled branch, not the PD points
        if issubclass(w.category, MMSValidityWarning) and "no cubic term" not in msg and msg not in seen:
            seen.add(msg)
            warnings.warn(msg, MMSValidityWarning, stacklevel=3)
    pts.extend((sp, 1.0) for sp in prim.special_points)
    pts.extend((sp, 1.0 / 3.0) for sp in third.special_points)
    pds = list(par.special_points) if order == 1 else [
        SpecialPoint("PD", float(w), amplitude=sp.amplitude, source="mms", label=f"PD{k + 1}")
        for k, (w, sp) in enumerate(zip(par.pd_omega_second_order, par.special_points, strict=True))]
    for sp in pds:
        if sp.omega > 0:
            pts.append((sp, 2.0))
        else:
            warnings.warn(f"parametric resonance: predicted {sp.label} at Omega = {sp.omega:.3g} <= 0 is "
                          "dropped (xi far too large for the analysis)", MMSValidityWarning, stacklevel=3)
    return pts


def frequency_response(design: Design, omega: tuple[float, float] = (0.3, 3.0),
                       n: int = 300) -> tuple[Curve, ...]:
    """Every MMS curve that falls in ``omega`` = (lo, hi): an overlay for the numerics.

    The linear response (4.25) over the whole range, and in each resonance's
    neighbourhood (+-25 %) that intersects the range: the primary branch, the
    superharmonics 1/2 and 1/3, the period-doubled branches at 2 and the
    subharmonic at 3.  Each :class:`Curve` says which harmonic its amplitude is.

    Parameters
    ----------
    design : Design
    omega : (float, float)
        0 < lo < hi.
    n : int
        Points per curve, 10..100000.

    Returns
    -------
    tuple of Curve
    """
    d = check_design(design)
    n = check_int("n", n, 10, 100000)
    try:
        lo, hi = omega
    except (TypeError, ValueError):
        raise ParameterError("omega", omega, "a pair (lo, hi) with 0 < lo < hi") from None
    lo, hi = check_positive("omega", lo), check_positive("omega", hi)
    if not lo < hi:
        raise ParameterError("omega", omega, "a pair (lo, hi) with 0 < lo < hi")
    out: list[Curve] = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MMSValidityWarning)
        lin = linear_response(d, np.linspace(lo, hi, 4 * n)).curve()
    out.append(lin)
    for center, make in ((1 / 3, lambda w: superharmonic_resonance(d, 3, w, n)),
                         (0.5, lambda w: superharmonic_resonance(d, 2, w, n)),
                         (1.0, lambda w: primary_resonance(d, w, n)),
                         (2.0, lambda w: parametric_resonance(d, w, n)),
                         (3.0, lambda w: subharmonic_resonance(d, w, n))):
        a, b = max(lo, center * (1 - NEIGHBOURHOOD)), min(hi, center * (1 + NEIGHBOURHOOD))
        if a >= b:
            continue
        res = make((a, b))
        curves = res.curves
        if center == 2.0:
            curves = tuple(c for c in curves if c.harmonic != 1.0)   # the trivial branch is `lin`
        out.extend(curves)
    return tuple(c for c in out if len(c) > 1)

