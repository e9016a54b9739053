"""Coefficients of the chapter-4 secular conditions, re-derived and as printed.

The re-derived coefficients come from an independent multiple-scales
expansion of eq. (4.21) (:mod:`cranksynth.rod.mms.derivation`, sympy), for both
model variants, with mu3 and mu4 kept at O(1) (the dissertation orders mu3 as
O(epsilon^2) and drops it; with mu3 = 0 the structure is the dissertation's).
They were checked against the numerical periodic response (tests/test_mms.py,
docs/mms.md).  The printed ones are kept for comparison.

Notation (physical units, the bookkeeping epsilon absorbed): the secular
condition of a resonance is, for the complex amplitude ``A`` of the free
oscillation ``A exp(i t) + c.c.``,

    -2 i A' - 2 i mu2 A + C3 A^2 conj(A) + f7 xi^2 A + (forcing) = 0

with ``C3 = 8 Delta5 - 8 i c_nl``; ``f7`` and the forcing are complex.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cranksynth.errors import ParameterError, check_nonnegative
from cranksynth.rod.mms._common import MMS_VARIANTS as VARIANTS
from cranksynth.rod.params import Design

pi = math.pi


def delta4(S: float) -> float:
    """Delta_4 = (2 S + 1) pi^2 / 4, eq. (4.42) (= Delta_1' of (5.11))."""
    return (2.0 * S + 1.0) * pi**2 / 4.0


def delta5(S: float) -> float:
    """Delta_5 = pi^4 S / 8, eq. (4.58): the lumped model's cubic coefficient."""
    return pi**4 * S / 8.0


def delta2_distributed(S: float) -> float:
    """Delta_2' = (pi^2/3 + pi^2 S - 15/8) pi^2 / 8, eq. (5.5) (distributed model, n = 1).

    Same as the n = 1 cubic coefficient of (D.21) divided by 8.
    """
    return (pi**2 / 3.0 + pi**2 * S - 15.0 / 8.0) * pi**2 / 8.0


def nonlinear_damping(mu4: float, variant: str) -> float:
    """c_nl: the slider friction's cubic damping, (mu4/8) pi^4 in (4.56)/(4.87).

    The "consistent" variant has half the v^2 v' coefficient of (4.21), so half c_nl.
    """
    return mu4 * pi**4 / (8.0 if variant == "printed" else 16.0)


def linear_friction(mu3: float, mu4: float, variant: str) -> float:
    """mu_lin: the friction combination in the O(xi v) parametric term.

    (4.21) has ``v [2 mu3 pi^2 (Omega - 2 phi') + 2 mu4 pi^2 (phi' - Omega)] tan(phi)``
    whose O(xi) part is ``-2 pi^2 Omega (mu4 - mu3) tan(phi) v``: the bearing friction
    enters exactly like mu4 with the opposite sign (printed variant) or scaled by
    pi^-4 (consistent variant, ``(2 mu3/pi^2)(Omega - phi')``).  The dissertation
    drops mu3 by ordering it O(epsilon^2); it is kept here.
    """
    return mu4 - (mu3 if variant == "printed" else mu3 / pi**4)


def _check(S: float, mu3: float, mu4: float, variant: str) -> tuple[float, float, float, str]:
    S = check_nonnegative("S", S)
    mu3 = check_nonnegative("mu3", mu3)
    mu4 = check_nonnegative("mu4", mu4)
    if variant not in VARIANTS:
        raise ParameterError("variant", variant, " or ".join(map(repr, VARIANTS)))
    return S, mu3, mu4, variant


# ---------------------------------------------------------------------------
# Omega ~ 1/2 (eq. 4.102): forcing of the free oscillation, per xi^2
# ---------------------------------------------------------------------------


def half_forcing(S: float, mu3: float = 0.0, mu4: float = 0.0, variant: str = "printed") -> complex:
    """Complex forcing Gamma of (4.102), per xi^2: ``a = xi^2 |Gamma| / sqrt(s^2 + mu2^2)``.

    ``Gamma = pi mu_lin / 6 - i (3 - Delta_4) / (12 pi)``; with mu_lin = mu4 this
    is (4.102)-(4.107) (confirmed by the re-derivation, both variants).
    """
    S, mu3, mu4, variant = _check(S, mu3, mu4, variant)
    return complex(pi * linear_friction(mu3, mu4, variant) / 6.0, -(3.0 - delta4(S)) / (12.0 * pi))


# ---------------------------------------------------------------------------
# Omega ~ 1/3 (eqs. 4.108-4.113, Appendix E), re-derived
# ---------------------------------------------------------------------------


def third_f7(S: float, mu3: float = 0.0, mu4: float = 0.0, variant: str = "printed") -> complex:
    """Re-derived coefficient f7 of ``xi^2 A`` in the Omega ~ 1/3 secular condition.

    Real part: the shift of the free frequency (the printed f7_1 (E.2) has the
    wrong value, see docs/mms.md); imaginary part: the ``-(mu4/32) pi^2`` damping
    of (4.108) (halved in the consistent variant).
    """
    S, mu3, mu4, variant = _check(S, mu3, mu4, variant)
    common = pi**4 * S**2 / 630 + S * (pi**4 / 630 + 5 * pi**2 / 288) + pi**4 / 2520
    if variant == "printed":
        return complex(common + 2 * pi**4 * (mu4 - mu3) ** 2 / 35 - 7 / 72, -pi**2 * mu4 / 32)
    return complex(common + 2 * pi**4 * (mu4 - mu3 / pi**4) ** 2 / 35 - 5 / 72, -pi**2 * mu4 / 64)


def third_forcing(S: float, mu3: float = 0.0, mu4: float = 0.0, variant: str = "printed") -> complex:
    """Re-derived forcing F3 (per xi^3) of the Omega ~ 1/3 free oscillation.

    ``Im F3`` is the corrected f8_1 of (E.5); ``Re F3`` the friction part that
    (4.110)-(4.111) give as ``(mu4/1536) pi`` and then neglect (it is not small:
    at mu4 = 0.4 it, and the mu4^2 term of Im F3, dominate the resonance).
    """
    S, mu3, mu4, variant = _check(S, mu3, mu4, variant)
    im_S = -pi**3 * S**2 / 1440 + S * (-pi**3 / 1440 + 421 * pi / 23040)
    if variant == "printed":
        re = (S * (pi**3 * mu3 / 120 - pi**3 * mu4 / 120) + mu3 * (-13 * pi / 120 + pi**3 / 240)
              + mu4 * (-pi**3 / 240 + 677 * pi / 7680))
        im = (im_S + pi**3 * (mu4 - mu3) ** 2 / 40 - 29 / (384 * pi) - pi**3 / 5760 + 17 * pi / 2160)
    else:
        re = (S * (mu3 / (120 * pi) - pi**3 * mu4 / 120) + mu3 * (-7 / (80 * pi**3) + 1 / (240 * pi))
              + mu4 * (-pi**3 / 240 + 1349 * pi / 15360))
        im = (im_S + pi**3 * (mu4 - mu3 / pi**4) ** 2 / 40 - 89 / (1152 * pi) - pi**3 / 5760
              + 17 * pi / 2160)
    return complex(re, im)


def printed_f7_1(S: float) -> float:
    """f7_1 as printed in (E.2) (wrong; kept for comparison)."""
    return -17 / 72 - pi**4 / 1008 + 3 * pi**2 * S / 32 - pi**4 * S / 252 - pi**4 * S**2 / 252


def printed_f8_1(S: float) -> float:
    """f8_1 as printed in (E.5) (wrong; kept for comparison)."""
    return (-5 / (64 * pi) + 17 * pi / 2160 - pi**3 / 5760 + 461 * pi * S / 23040
            - pi**3 * S / 1440 - pi**3 * S**2 / 1440)


# ---------------------------------------------------------------------------
# Omega ~ 3 (eqs. 4.122-4.126), re-derived
# ---------------------------------------------------------------------------


def sub_f7(S: float, mu3: float = 0.0, mu4: float = 0.0, variant: str = "printed") -> complex:
    """Re-derived f7 of ``xi^2 A`` at Omega ~ 3 (the printed f7_2 (E.3) is wrong)."""
    S, mu3, mu4, variant = _check(S, mu3, mu4, variant)
    common = -81 * pi**4 * S**2 / 10 + S * (-81 * pi**4 / 10 + 405 * pi**2 / 32) - 81 * pi**4 / 40
    if variant == "printed":
        return complex(common - 18 * pi**4 * (mu4 - mu3) ** 2 / 5 + 297 / 8, -81 * pi**2 * mu4 / 32)
    return complex(common - 18 * pi**4 * (mu4 - mu3 / pi**4) ** 2 / 5 + 135 / 8, -81 * pi**2 * mu4 / 64)


def sub_forcing(S: float, mu3: float = 0.0, mu4: float = 0.0, variant: str = "printed") -> complex:
    """Re-derived coefficient G (per xi) of ``conj(A)^2`` at Omega ~ 3.

    Printed (4.122): ``2 j pi Omega xi + (9/8) mu4 pi^3 xi`` (= 6 j pi xi at Omega = 3).
    Re-derived: ``j (5 pi + 27 pi^3 S / 8) xi + (9/8) pi^3 mu4 xi`` (printed variant),
    ``j (2 pi + 27 pi^3 S / 8) xi + (9/16) pi^3 mu4 xi`` (consistent variant).  The
    S term (from the foreshortening inertia acting on the forced response) is
    missing from the lumped analysis although (5.34) of the distributed one has it.
    """
    S, mu3, mu4, variant = _check(S, mu3, mu4, variant)
    if variant == "printed":
        return complex(9 * pi**3 * mu4 / 8, 27 * pi**3 * S / 8 + 5 * pi)
    return complex(9 * pi**3 * mu4 / 16, 27 * pi**3 * S / 8 + 2 * pi)


def printed_f7_2(S: float) -> float:
    """f7_2 as printed in (E.3) (wrong; kept for comparison)."""
    return 387 / 8 - 27 * pi**4 / 80 + 243 * pi**2 * S / 32 - 27 * pi**4 * S / 20 - 27 * pi**4 * S**2 / 20


# ---------------------------------------------------------------------------
# Omega ~ 2 at second order (not in the dissertation): the O(xi^2) PD shift
# ---------------------------------------------------------------------------


def pd_second_order_shift(design: Design, first_order_offset: np.ndarray) -> np.ndarray:
    """O(epsilon^2) correction to the transition curves (4.45)/(4.46).

    With ``delta1 = Omega_PD - 2 = +-2 sqrt(xi^2 G^2 - mu2^2)`` the first-order
    offsets, the next term of ``Omega_PD`` is::

        delta2 = 2 xi^2 K - 2 mu2^2 - delta1^2 / 4 - 4 k_mu pi^2 mu4 mu2 xi^2 / delta1

        K = 9 pi^4 S^2/4 + (9 pi^4/4 - 40 pi^2/9) S + 9 pi^4/16 - k0 + (5 pi^4/4) mu_lin^2

    with k0 = 119/12 and k_mu = 16/9 (printed variant), 55/12 and 8/9 (consistent).
    Derived by a perturbed Hill determinant (harmonics Omega/2 and 3 Omega/2) of the
    variational equation about the forced response, expanded to O(xi^2)
    (:func:`cranksynth.rod.mms.derivation.pd_second_order`); confirmed against the
    numerical PDs, whose distance from the first-order prediction matches delta2 to
    O(xi^3) (tests/test_mms.py).
    """
    S, mu3, mu4, variant = _check(design.S, design.mu3, design.mu4, design.variant)
    ml = linear_friction(mu3, mu4, variant)
    k0, kmu = (119 / 12, 16 / 9) if variant == "printed" else (55 / 12, 8 / 9)
    K = (9 * pi**4 / 4 * S**2 + (9 * pi**4 / 4 - 40 * pi**2 / 9) * S + 9 * pi**4 / 16 - k0
         + 5 * pi**4 / 4 * ml**2)
    d1 = np.asarray(first_order_offset, float)
    xi, mu2 = design.xi, design.mu2
    with np.errstate(divide="ignore", invalid="ignore"):
        return 2 * xi**2 * K - 2 * mu2**2 - d1**2 / 4 - 4 * kmu * pi**2 * mu4 * mu2 * xi**2 / d1


# ---------------------------------------------------------------------------
# The nonlinearity comparison of chapter 5
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class NonlinearityCoefficients:
    """The cubic (backbone) coefficient of the lumped and the distributed model.

    Attributes
    ----------
    S : float
    lumped : float
        Delta_5 = pi^4 S / 8, eq. (4.58): lumped single-mode ODE (4.21).
    distributed : float
        Delta_2' = (pi^2/3 + pi^2 S - 15/8) pi^2/8, eq. (5.5): distributed model
        (chapter 3) with shear and rotary inertia removed and n = 1.
    difference : float
        distributed - lumped = (pi^2/3 - 15/8) pi^2/8, independent of S (about 1.745):
        the geometric nonlinearity the lumped model lacks.
    """

    S: float
    lumped: float
    distributed: float
    difference: float

    def backbone(self, amplitude: float, model: str = "lumped") -> float:
        """Omega of the primary-resonance backbone 1 - Delta a^2 (4.95) at amplitude a."""
        D = self.lumped if model == "lumped" else self.distributed
        return 1.0 - D * check_nonnegative("amplitude", amplitude) ** 2


def nonlinearity_coefficients(S: float) -> NonlinearityCoefficients:
    """Delta_5 (4.58) beside Delta_2' (5.5) for the mass ratio S.

    Examples
    --------
    >>> from cranksynth import mms
    >>> c = mms.nonlinearity_coefficients(0.5)
    >>> round(c.lumped, 4), round(c.distributed, 4)
    (6.0881, 7.8336)
    """
    S = check_nonnegative("S", S)
    lum, dis = delta5(S), delta2_distributed(S)
    return NonlinearityCoefficients(S, lum, dis, dis - lum)
