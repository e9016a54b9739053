"""Shared pieces of the multiple-scales (MMS) module: validation, validity
warnings, the curve record and the amplitude-equation solvers.

Every resonance of chapter 4 reduces, in physical variables, to one of two
steady-state amplitude equations for the amplitude ``a`` of the free
oscillation (``x = a**2``):

* Duffing type (primary resonance (4.92), superharmonic Omega ~ 1/3 (4.113))::

      x [(mu_e + c x)^2 + (P + D x)^2] = F^2,          P = s + shift

* parametric type (Omega ~ 2 (4.61), subharmonic Omega ~ 3 (4.126)), solved in
  their own modules.

``s`` is the detuning in physical units (``Omega - 1``, ``3 Omega - 1``, ...):
the bookkeeping epsilon has been absorbed, every quantity here is physical.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from cranksynth.errors import ParameterError, check_positive
from cranksynth.rod.params import Design

#: Relative detuning |Omega/Omega_r - 1| beyond which an analysis warns.
NEIGHBOURHOOD = 0.25
#: Relative detuning beyond which an analysis refuses (another resonance rules there).
FAR = 0.5
#: Length ratio beyond which chapter 6 finds MMS only qualitative.
XI_QUALITATIVE = 0.1


class MMSValidityWarning(UserWarning):
    """An MMS formula is evaluated where its ordering assumptions do not hold.

    Raised (as a warning) when a speed lies outside the resonance's
    neighbourhood, when the predicted detuning or amplitude is no longer small,
    or when xi exceeds the range where chapter 6 found the analysis reliable.
    The numbers are still returned, flagged in ``valid`` where applicable.
    """


def warn(msg: str) -> None:
    warnings.warn(msg, MMSValidityWarning, stacklevel=3)


#: Variants the multiple-scales coefficients are derived for ("galerkin" would get wrong ones).
MMS_VARIANTS = ("printed", "consistent")


def check_design(design: object) -> Design:
    if not isinstance(design, Design):
        raise ParameterError("design", design, "a cranksynth.Design")
    if design.variant not in MMS_VARIANTS:
        raise ParameterError("variant", design.variant, " or ".join(map(repr, MMS_VARIANTS)),
                             "the multiple-scales coefficients are derived for these variants only")
    if design.xi > XI_QUALITATIVE:
        warn(f"xi={design.xi:g} > {XI_QUALITATIVE}: chapter 6 found the multiple-scales results "
             "only qualitative there (Table 6.3); compare with the numerics")
    return design


def check_int(name: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise ParameterError(name, value, f"an integer in [{lo}, {hi}]")
    return int(value)


def check_choice(name: str, value: object, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ParameterError(name, value, " or ".join(map(repr, choices)))
    return str(value)


def check_window(omega: object, center: float, what: str) -> tuple[float, float]:
    """Validate an ``omega = (lo, hi)`` window around the resonance ``center``.

    ``None`` gives the default neighbourhood center * (1 -/+ NEIGHBOURHOOD).
    Beyond FAR (relative) the analysis does not apply: ParameterError.
    Beyond NEIGHBOURHOOD: MMSValidityWarning.
    """
    if omega is None:
        return center * (1 - NEIGHBOURHOOD), center * (1 + NEIGHBOURHOOD)
    try:
        lo, hi = omega  # type: ignore[misc]
    except (TypeError, ValueError):
        raise ParameterError("omega", omega, "a pair (lo, hi) with 0 < lo < hi") from None
    lo = check_positive("omega", lo)
    hi = check_positive("omega", hi)
    if not lo < hi:
        raise ParameterError("omega", omega, "a pair (lo, hi) with 0 < lo < hi")
    dev = max(abs(lo / center - 1), abs(hi / center - 1))
    if dev > FAR:
        raise ParameterError(
            "omega", omega, f"within [{center * (1 - FAR):g}, {center * (1 + FAR):g}]",
            f"the {what} analysis describes Omega near {center:g}; at relative detuning {dev:.2f} "
            "another resonance (or none) governs the response")
    if dev > NEIGHBOURHOOD:
        warn(f"omega window ({lo:g}, {hi:g}) extends to relative detuning {dev:.2f} from {center:g}: "
             f"the {what} analysis assumes a small detuning (<= {NEIGHBOURHOOD})")
    return lo, hi


def check_points(omega: object, center: float | None, what: str) -> np.ndarray:
    """Validate speeds given pointwise (scalar or array); warn/raise as check_window."""
    try:
        w = np.atleast_1d(np.asarray(omega, dtype=float))
    except (TypeError, ValueError):
        raise ParameterError("omega", omega, "finite positive numbers") from None
    if w.ndim != 1 or w.size == 0 or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise ParameterError("omega", omega, "finite positive numbers")
    if center is not None:
        dev = float(np.max(np.abs(w / center - 1)))
        if dev > FAR:
            raise ParameterError(
                "omega", omega, f"within [{center * (1 - FAR):g}, {center * (1 + FAR):g}]",
                f"the {what} analysis describes Omega near {center:g}")
        if dev > NEIGHBOURHOOD:
            warn(f"omega up to relative detuning {dev:.2f} from {center:g}: the {what} analysis "
                 f"assumes a small detuning (<= {NEIGHBOURHOOD})")
    return w


def readonly(a) -> np.ndarray:
    arr = np.array(a, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Curve:
    """One branch of an MMS frequency-response prediction.

    Attributes
    ----------
    label : str
        What the curve is, with its equation number.
    omega : ndarray
        Frequency ratio Omega along the branch (in branch order, not sorted:
        folds make Omega non-monotonic).
    amplitude : ndarray
        Amplitude of the harmonic ``harmonic * Omega`` of v (the MMS ``a``;
        for the linear/trivial curves the forced amplitude X of (4.25)).
    stable : ndarray of bool
        Stability of the steady state predicted by the slow-flow Jacobian.
    harmonic : float
        Which multiple of Omega the amplitude belongs to (1, 2, 3, 1/2, 1/3).
    """

    label: str
    omega: np.ndarray
    amplitude: np.ndarray
    stable: np.ndarray
    harmonic: float

    def __post_init__(self) -> None:
        for name in ("omega", "amplitude"):
            object.__setattr__(self, name, readonly(np.asarray(getattr(self, name), float)))
        object.__setattr__(self, "stable", readonly(np.asarray(self.stable, bool)))
        if not (self.omega.shape == self.amplitude.shape == self.stable.shape):
            raise ValueError("omega, amplitude and stable must have the same shape")

    def __len__(self) -> int:
        return int(self.omega.size)

    def as_dict(self) -> dict:
        return {"label": self.label, "harmonic": self.harmonic, "omega": self.omega.tolist(),
                "amplitude": self.amplitude.tolist(), "stable": self.stable.tolist()}


def join(curves: tuple[Curve, ...], field: str) -> np.ndarray:
    """Concatenate a field of several curves with NaN (False) separators."""
    parts = []
    for i, c in enumerate(curves):
        if i:
            parts.append(np.array([False if field == "stable" else np.nan]))
        parts.append(getattr(c, field))
    if not parts:
        return np.zeros(0, bool if field == "stable" else float)
    return readonly(np.concatenate(parts))


class CurveSet:
    """Mixin of the resonance results: their ``curves`` joined into arrays
    (NaN-separated), so ``result.omega``, ``.amplitude``, ``.stable`` plot as
    one line each."""

    @property
    def omega(self) -> np.ndarray:
        return join(self.curves, "omega")

    @property
    def amplitude(self) -> np.ndarray:
        return join(self.curves, "amplitude")

    @property
    def stable(self) -> np.ndarray:
        return join(self.curves, "stable")


def segments(mask: np.ndarray) -> list[slice]:
    """Contiguous True runs of a boolean mask."""
    m = np.asarray(mask, bool)
    if not m.any():
        return []
    d = np.diff(np.concatenate([[0], m.astype(int), [0]]))
    return [slice(a, b) for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True)]


# ---------------------------------------------------------------------------
# The Duffing-type amplitude equation
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class DuffingSolution:
    """Branch of ``x [(mu_e + c x)^2 + (P + D x)^2] = F^2`` in branch order."""

    P: np.ndarray            # detuning P = s + shift along the branch
    a: np.ndarray            # amplitude
    stable: np.ndarray
    folds: tuple[tuple[float, float], ...]   # (P, a) at det J = 0, in branch order
    peak: tuple[float, float]                # (P, a) at the maximum amplitude


def _cubic_root(c: float, mu: float, rhs: float) -> float:
    """Unique root a >= 0 of c a^3 + mu a = rhs (rhs >= 0, c >= 0, mu > 0)."""
    if rhs <= 0.0:
        return 0.0
    if c == 0.0:
        return rhs / mu
    hi = min(rhs / mu, (rhs / c) ** (1 / 3))
    return brentq(lambda a: c * a**3 + mu * a - rhs, 0.0, hi * (1 + 1e-12) + 1e-300, xtol=1e-16,
                  rtol=4 * np.finfo(float).eps)


def duffing_det(P: np.ndarray, x: np.ndarray, mu: float, c: float, D: float) -> np.ndarray:
    """det of the slow-flow Jacobian (4.96)/(4.119) up to a positive factor.

    Unstable where negative (4.97)/(4.120); the trace -2 mu - 4 c x is negative.
    """
    return (mu + c * x) * (mu + 3 * c * x) + (P + D * x) * (P + 3 * D * x)


def solve_duffing(F: float, mu: float, c: float, D: float, P_lo: float, P_hi: float,
                  n: int) -> DuffingSolution:
    """Trace the Duffing-type response over the detuning window [P_lo, P_hi].

    Parametrized by the phase psi in (-pi/2, pi/2) of (4.90)-(4.91)::

        mu a + c a^3 = F cos(psi),   (P + D a^2) a = F sin(psi)

    psi is monotone along the branch, so folds are passed smoothly.  Points
    whose P falls outside the window are dropped by the caller.
    """
    if not (F > 0 and mu > 0 and c >= 0):
        raise ValueError("solve_duffing needs F > 0, mu > 0, c >= 0")
    x_p = _cubic_root(c, mu, F) ** 2
    span = max(abs(P_lo), abs(P_hi)) + abs(D) * x_p + mu
    # psi range so that both ends lie outside the window (small a: P ~ mu tan psi)
    edge = math.atan(4.0 * span / mu)
    for _ in range(60):
        ends = [_duffing_point(F, mu, c, D, s * edge)[0] for s in (-1, 1)]
        if ends[0] < P_lo and ends[1] > P_hi:
            break
        edge = 0.5 * (edge + math.pi / 2)
    lin = np.arctan(np.linspace(-span, span, n) / mu)                 # uniform in P, linear case
    ang = np.linspace(-edge, edge, n)                                 # uniform in phase
    psi = np.unique(np.clip(np.concatenate([lin, ang, [0.0]]), -edge, edge))
    pts = np.array([_duffing_point(F, mu, c, D, p) for p in psi])
    P, a = pts[:, 0], pts[:, 1]
    det = duffing_det(P, a * a, mu, c, D)
    def g(q: float) -> float:
        Pq, aq = _duffing_point(F, mu, c, D, q)
        return float(duffing_det(Pq, aq * aq, mu, c, D))

    folds = [_duffing_point(F, mu, c, D, brentq(g, psi[i], psi[i + 1], xtol=1e-15))
             for i in np.flatnonzero(np.sign(det[1:]) * np.sign(det[:-1]) < 0)]
    peak = _duffing_point(F, mu, c, D, 0.0)
    return DuffingSolution(P, a, det >= 0, tuple((float(p), float(q)) for p, q in folds),
                           (float(peak[0]), float(peak[1])))


def _duffing_point(F: float, mu: float, c: float, D: float, psi: float) -> tuple[float, float]:
    a = _cubic_root(c, mu, F * math.cos(psi))
    if a == 0.0:
        return (math.copysign(math.inf, psi), 0.0)
    return (F * math.sin(psi) / a - D * a * a, a)

