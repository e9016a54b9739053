"""The linearized response, eqs. (4.23)-(4.26)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cranksynth.rod.mms import coefficients as co
from cranksynth.rod.mms._common import Curve, check_design, check_points, readonly, warn
from cranksynth.rod.params import Design

#: The linear estimate is flagged invalid where the primary resonance's
#: nonlinear detuning/damping at its amplitude exceeds this fraction of the
#: distance sqrt((Omega - 1)^2 + mu2^2) from resonance.
NONLINEAR_FRACTION = 0.1


@dataclass(frozen=True)
class LinearResponse:
    """The steady state of (4.23), ``v = X sin(Omega t - varphi)``.

    Attributes
    ----------
    design : Design
    omega : ndarray
        Frequency ratios.
    amplitude : ndarray
        X of (4.25) (first harmonic).
    phase : ndarray
        varphi of (4.26) in [0, pi] (atan2 quadrant: above resonance the lag
        exceeds pi/2, which the printed arctan leaves ambiguous).
    valid : ndarray of bool
        False where (4.24) is not the observed steady state to leading order:
        near Omega = 1 where the nonlinear detuning Delta_5 X^2 (or the slider
        friction's c_nl X^2) is at least 10 % of the distance from resonance (use
        :func:`primary_resonance`), and inside the predicted parametric tongue
        (4.46), where it is unstable (use :func:`parametric_resonance`).
    """

    design: Design
    omega: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    valid: np.ndarray

    def curve(self) -> Curve:
        """As a :class:`Curve` (stable = valid)."""
        return Curve("linear response (4.25)", self.omega, self.amplitude, self.valid, 1.0)


def linear_amplitude(xi: float, mu2: float, omega: np.ndarray) -> np.ndarray:
    """X of (4.25): (2/pi) xi Omega^2 / sqrt((1 - Omega^2)^2 + 4 mu2^2 Omega^2)."""
    w = np.asarray(omega, float)
    return (2 / math.pi) * xi * w**2 / np.sqrt((1 - w**2) ** 2 + 4 * mu2**2 * w**2)


def linear_response(design: Design, omega) -> LinearResponse:
    """Linearized steady state, eqs. (4.24)-(4.26).

    Parameters
    ----------
    design : Design
    omega : float or array_like
        Frequency ratios > 0.

    Returns
    -------
    LinearResponse

    Raises
    ------
    ParameterError
        For a non-Design or non-positive/non-finite omega.

    Warns
    -----
    MMSValidityWarning
        Where the linear estimate is not the steady state (see ``valid``).

    Examples
    --------
    >>> import cranksynth as cs
    >>> r = cs.mms.linear_response(cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed"), [0.5, 1.5])
    >>> [round(float(x), 6) for x in r.amplitude]
    [0.002121, 0.011446]
    """
    d = check_design(design)
    w = check_points(omega, None, "linear")
    X = linear_amplitude(d.xi, d.mu2, w)
    phase = np.arctan2(2 * d.mu2 * w, 1 - w**2)
    x = X * X
    nl = np.hypot(co.delta5(d.S) * x, co.nonlinear_damping(d.mu4, d.variant) * x)
    valid = nl < NONLINEAR_FRACTION * np.hypot(w - 1, d.mu2)
    G2 = d.xi**2 * (4 * co.delta4(d.S) ** 2 + math.pi**4 * co.linear_friction(d.mu3, d.mu4, d.variant) ** 2)
    if G2 > d.mu2**2:
        half = 2 * math.sqrt(G2 - d.mu2**2)
        valid &= ~((w > 2 - half) & (w < 2 + half))
    if not valid.all():
        bad = w[~valid]
        warn(f"the linear response (4.24) is not the steady state at {bad.size} of the speeds "
             f"(Omega in [{bad.min():g}, {bad.max():g}]): near Omega = 1 the nonlinearity detunes it "
             "(primary_resonance), near Omega = 2 it is parametrically unstable (parametric_resonance)")
    return LinearResponse(d, readonly(w), readonly(X), readonly(phase), readonly(valid))
