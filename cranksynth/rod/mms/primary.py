"""Primary resonance, Omega ~ 1 (section 4.4, eqs. (4.87)-(4.99))."""

from __future__ import annotations

import math
from dataclasses import dataclass

from cranksynth.core.special import SpecialPoint
from cranksynth.errors import ParameterError
from cranksynth.rod.mms import coefficients as co
from cranksynth.rod.mms._common import (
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

#: Relative peak detuning Delta_5 a_p^2 beyond which the ordering fails.  At 1
#: the predicted peak reaches Omega = 0: Table 6.3's "limit of MMS".
DETUNING_LIMIT = 0.25


@dataclass(frozen=True)
class PrimaryResonance(CurveSet):
    """Frequency response near Omega = 1, eqs. (4.92)-(4.97).

    ``v ~ a cos(Omega t - Phi)`` with (physical units, s = Omega - 1)::

        a^2 [(mu2 + c_nl a^2)^2 + (s + Delta a^2)^2] = (xi/pi)^2          (4.92)

    ``Delta`` = Delta_5 (4.58) for the lumped model, Delta_2' (5.5) with
    ``nonlinearity="distributed"``; ``c_nl`` = pi^4 mu4/8 (printed variant).

    Attributes
    ----------
    design : Design
    nonlinearity : {"lumped", "distributed"}
    curves : tuple of Curve
        The response branch in branch order (one curve, or pieces where it
        leaves the window).
    omega, amplitude, stable : ndarray
        The curves joined with NaN (False) separators.
    peak_omega, peak_amplitude : float
        (4.94)-(4.95): a_p with (xi/pi)^2 = a_p^2 (mu2 + c_nl a_p^2)^2, at
        Omega = 1 - Delta a_p^2.
    special_points : tuple of SpecialPoint
        The folds (det of (4.96) = 0, the boundary of (4.97)), in branch order
        (first met coming from low Omega first), source "mms", labels LP1, LP2.
        Folds at Omega <= 0 (xi too large, Table 6.3) are left out.
    detuning : float
        Delta a_p^2, the predicted peak shift; the analysis needs it small.
    valid : bool
        detuning <= 0.25 and xi <= 0.1.
    """

    design: Design
    nonlinearity: str
    curves: tuple[Curve, ...]
    peak_omega: float
    peak_amplitude: float
    special_points: tuple[SpecialPoint, ...]
    detuning: float
    valid: bool

    @property
    def folds(self) -> tuple[float, ...]:
        """Omega of the predicted folds, in branch order."""
        return tuple(sp.omega for sp in self.special_points)


def primary_resonance(design: Design, omega=None, n: int = 400,
                      nonlinearity: str = "lumped") -> PrimaryResonance:
    """MMS frequency response of the primary resonance, eqs. (4.92)-(4.97).

    Parameters
    ----------
    design : Design
    omega : (float, float), optional
        Window in Omega; default (0.75, 1.25).  Beyond +-50 % of 1: error;
        beyond +-25 %: MMSValidityWarning.
    n : int
        Points per parametrization (the branch gets about 2 n), 10..100000.
    nonlinearity : {"lumped", "distributed"}
        Delta_5 (4.58) or, for comparison, the distributed model's Delta_2' (5.5)
        in (5.3)-(5.4).

    Returns
    -------
    PrimaryResonance

    Warns
    -----
    MMSValidityWarning
        If the predicted peak detuning Delta a_p^2 exceeds 0.25 (at 1 the peak
        is at Omega <= 0, the dissertation's Table 6.3 limit), or xi > 0.1.

    Examples
    --------
    >>> import cranksynth as cs
    >>> r = cs.mms.primary_resonance(cs.case(5))
    >>> [round(w, 4) for w in r.folds]
    [0.9296, 0.8451]
    """
    d = check_design(design)
    n = check_int("n", n, 10, 100000)
    nonlinearity = check_choice("nonlinearity", nonlinearity, ("lumped", "distributed"))
    lo, hi = check_window(omega, 1.0, "primary-resonance (Omega ~ 1)")
    if d.mu2 <= 0:
        raise ParameterError("mu2", d.mu2, "> 0", "the steady state (4.92) needs damping")
    D = co.delta5(d.S) if nonlinearity == "lumped" else co.delta2_distributed(d.S)
    c = co.nonlinear_damping(d.mu4, d.variant)
    F = d.xi / math.pi
    sol = solve_duffing(F, d.mu2, c, D, lo - 1.0, hi - 1.0, n)
    detuning = -sol.peak[0]
    valid = abs(detuning) <= DETUNING_LIMIT and d.xi <= 0.1
    if abs(detuning) > DETUNING_LIMIT:
        warn(f"primary resonance: predicted peak detuning Delta a_p^2 = {detuning:.3g} is not small "
             f"(> {DETUNING_LIMIT}); the multiple-scales ordering fails"
             + (" and the peak lies at Omega <= 0 (Table 6.3)" if detuning >= 1 else ""))
    w = 1.0 + sol.P
    inside = (w >= lo) & (w <= hi)
    label = "primary resonance (4.92)" + (" with Delta_2' (5.5)" if nonlinearity == "distributed" else "")
    curves = tuple(Curve(label + (f" part {i + 1}" if i else ""), w[s], sol.a[s], sol.stable[s], 1.0)
                   for i, s in enumerate(segments(inside)))
    pts, k = [], 0
    for P, a in sol.folds:
        if 1.0 + P <= 0:
            warn(f"primary resonance: a predicted fold lies at Omega = {1.0 + P:.3g} <= 0 and is dropped")
            continue
        k += 1
        pts.append(SpecialPoint("LP", 1.0 + P, amplitude=a, source="mms", label=f"LP{k}"))
    return PrimaryResonance(d, nonlinearity, curves, 1.0 + sol.peak[0], sol.peak[1], tuple(pts),
                            detuning, bool(valid))
