"""The speed range of a study centred on the operating speed, and the resonances it covers.

A real rod runs far below its first flexural frequency (a compressor rod at
Omega = 0.06, an engine rod at 0.1 to 0.3): a range fixed in Omega (0.3 to 3)
would study speeds the machine never reaches and miss the one it runs at.  A
study file that gives an operating speed and no ``response.omega`` is studied
over :func:`study_range`:

* the operating speed's neighbourhood, :data:`NEIGHBOURHOOD` times it
  (0.25x to 4x), always;
* each resonance of :data:`RESONANCES` (the superharmonics at 1/3 and 1/2 of
  the first natural frequency, the primary resonance at it, the principal
  parametric resonance at twice it) that lies below the operating speed (the
  machine passes it on every run-up) or at most :data:`RESONANCE_FACTOR`
  times above it, with its own margin on each side (the superharmonic peaks
  are searched within 15 % of 1/k, the parametric interval of a damped rod
  spans about -10 % to +12 % of 2 at xi = 0.01 and widens with xi);
* a resonance further above is named, not studied: "far above the operating
  speed (x times)".

The harmonic content (the run-up sweep whose superharmonic peaks the verdict
lists) covers the same range up to :data:`HARMONICS_TOP` (:func:`harmonics_range`):
the superharmonic peaks lie below it, and a run-up through the primary resonance
jumps at its folds.

The tolerance study (:func:`cranksynth.analysis.sweep.tolerance_study`) searches the
parametric instability interval and the superharmonic peaks in the same
windows (:attr:`Resonance.window`) and does not search one that is far above
its operating speed; this module sits in the lowest layers so that the study
(``cranksynth.study``) and the sweeps below it share the one rule.

Nothing here solves anything; the first natural frequency is the caller's
(``cranksynth.natural_frequencies`` of the rod at rest).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cranksynth.errors import check_positive

#: The operating speed's neighbourhood, as multiples of the operating speed, always studied.
NEIGHBOURHOOD = (0.25, 4.0)

#: A resonance above the operating speed is studied when it is at most this many times the
#: operating speed; beyond, the page names it as far above.
RESONANCE_FACTOR = 4.0

#: The resonances that matter: (key, name, multiple of the first natural frequency, relative
#: margin studied on each side of it).
RESONANCES: tuple[tuple[str, str, float, float], ...] = (
    ("superharmonic_3", "superharmonic resonance of order 3", 1.0 / 3.0, 0.15),
    ("superharmonic_2", "superharmonic resonance of order 2", 0.5, 0.15),
    ("primary", "primary resonance", 1.0, 0.15),
    ("parametric", "principal parametric resonance", 2.0, 0.25),
)


#: The harmonic content of a study runs up to this speed (Omega), below the primary resonance
#: (the default study's 0.85): beyond, a run-up jumps at the primary's folds.
HARMONICS_TOP = 0.85


def harmonics_range(lo: float, hi: float) -> tuple[float, float]:
    """The run-up sweep's range inside a study's [lo, hi]: up to :data:`HARMONICS_TOP`, or all
    of it when the study lies above that."""
    return (lo, min(hi, HARMONICS_TOP)) if lo < HARMONICS_TOP else (lo, hi)


@dataclass(frozen=True)
class Resonance:
    """One resonance beside the operating speed.

    Attributes
    ----------
    key, name : str
        ``"superharmonic_3"``, ``"superharmonic_2"``, ``"primary"``, ``"parametric"`` and
        their names in words.
    omega : float
        Its speed, the multiple of the first natural frequency (frequency ratio Omega).
    ratio : float
        ``omega`` over the operating speed (> 1: above it).
    studied : bool
        Whether the range covers it with its margin.
    margin : float
        The relative margin studied on each side of ``omega`` (:data:`RESONANCES`).
    """

    key: str
    name: str
    omega: float
    ratio: float
    studied: bool
    margin: float = 0.0

    @property
    def window(self) -> tuple[float, float]:
        """The speeds (Omega) the rule studies around it: ``omega`` times 1 -+ ``margin``."""
        return (1.0 - self.margin) * self.omega, (1.0 + self.margin) * self.omega

    def far_text(self, rpm_per_omega: float | None = None) -> str:
        """``"the principal parametric resonance at 115400 rpm (Omega 2) is far above the
        operating speed (32 times)"``: why it is not studied (rpm with ``rpm_per_omega``)."""
        at = (f"{self.omega * rpm_per_omega:.0f} rpm (Omega {self.omega:.4g})" if rpm_per_omega
              else f"Omega {self.omega:.4g}")
        return f"the {self.name} at {at} is far above the operating speed ({self.ratio:.3g} times)"

    @property
    def order(self) -> int | None:
        """The superharmonic's order k (None for the others)."""
        return int(self.key.rsplit("_", 1)[1]) if self.key.startswith("superharmonic_") else None


@dataclass(frozen=True)
class StudyRange:
    """The range of a study centred on its operating speed.

    Attributes
    ----------
    omega : (float, float)
        The range in Omega.
    operating : float
        The operating speed (Omega).
    first_frequency : float
        The rod's first natural frequency at rest (in omega_1t: 1 for the single-mode rod).
    resonances : tuple of Resonance
        Every resonance of :data:`RESONANCES`, studied or not.
    """

    omega: tuple[float, float]
    operating: float
    first_frequency: float
    resonances: tuple[Resonance, ...]

    def resonance(self, key: str) -> Resonance:
        return next(r for r in self.resonances if r.key == key)

    @property
    def orders(self) -> list[int]:
        """The superharmonic orders the range covers."""
        return sorted(r.order for r in self.resonances if r.order is not None and r.studied)


def resonance(key: str, name: str, multiple: float, margin: float, operating: float | None,
              first_frequency: float) -> Resonance:
    """One resonance at ``multiple`` times the first natural frequency, studied when it is at
    most :data:`RESONANCE_FACTOR` times the operating speed (both in Omega, > 0).  Without an
    operating speed (None) nothing places it far above one: it is studied, ``ratio`` nan."""
    at = multiple * first_frequency
    if operating is None:
        return Resonance(key, name, at, math.nan, True, margin)
    return Resonance(key, name, at, at / operating, at <= RESONANCE_FACTOR * operating, margin)


def superharmonic(order: int, operating: float | None, first_frequency: float = 1.0) -> Resonance:
    """The superharmonic resonance of ``order`` k (>= 2) at ``first_frequency / k``, with the
    superharmonics' margin of :data:`RESONANCES` (the orders 2 and 3 are theirs; higher
    orders follow the same rule); ``operating`` as for :func:`resonance`."""
    margin = next(m for key, _, _, m in RESONANCES if key.startswith("superharmonic_"))
    w = None if operating is None else check_positive("operating.omega", operating)
    return resonance(f"superharmonic_{order}", f"superharmonic resonance of order {order}", 1.0 / order,
                     margin, w, check_positive("first_frequency", first_frequency))


def study_range(operating: float, first_frequency: float = 1.0) -> StudyRange:
    """The range of :mod:`this module's <cranksynth.study.ranges>` rule around ``operating``.

    Parameters
    ----------
    operating : float
        The operating speed, frequency ratio Omega > 0.
    first_frequency : float
        The rod's first natural frequency at rest (Omega units, > 0).

    Returns
    -------
    StudyRange

    Raises
    ------
    ParameterError
        A speed or frequency that is not a finite positive number.

    Examples
    --------
    >>> r = study_range(0.0624)                 # a compressor rod at 3600 rpm
    >>> [round(w, 4) for w in r.omega], r.orders
    ([0.0156, 0.2496], [])
    >>> [round(w, 4) for w in study_range(0.2).omega], study_range(0.2).orders
    ([0.05, 0.8], [2, 3])
    """
    w = check_positive("operating.omega", operating)
    f1 = check_positive("first_frequency", first_frequency)
    lo, hi = NEIGHBOURHOOD[0] * w, NEIGHBOURHOOD[1] * w
    out = []
    for key, name, multiple, margin in RESONANCES:
        r = resonance(key, name, multiple, margin, w, f1)
        if r.studied:
            lo, hi = min(lo, r.window[0]), max(hi, r.window[1])
        out.append(r)
    return StudyRange((lo, hi), w, f1, tuple(out))
