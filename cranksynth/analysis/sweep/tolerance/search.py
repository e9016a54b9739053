"""Where a tolerance study looks for the parametric interval and each superharmonic peak
(:mod:`cranksynth.rod.ranges`' windows), or why it does not."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from cranksynth.errors import ParameterError
from cranksynth.rod.modal import natural_frequencies
from cranksynth.rod.ranges import RESONANCES, Resonance, resonance, superharmonic

__all__ = ["Search", "first_frequency", "search_plan"]


@dataclass(frozen=True)
class Search:
    """Where a tolerance study looks for one resonance, or why it does not.

    The windows are those of :mod:`cranksynth.rod.ranges` (the report's rule): each
    resonance at its multiple of the rod's first natural frequency at rest, with its
    margin (the parametric interval +-25 % around 2 f1, a superharmonic peak of order k
    +-15 % around f1 / k); one further above the operating speed than
    :data:`~cranksynth.rod.ranges.RESONANCE_FACTOR` times it is not searched.

    Attributes
    ----------
    resonance : Resonance
        The resonance (its speed ``omega`` in Omega, its ratio to the operating speed,
        nan without one; ``studied``: searched).
    window : (float, float) or None
        The searched speeds (Omega); None when it is not searched.
    given : bool
        Whether the caller gave the place (``near``, an order's band) rather than the rule.
    """

    resonance: Resonance
    window: tuple[float, float] | None
    given: bool = False

    @property
    def searched(self) -> bool:
        return self.window is not None

    def text(self, rpm_per_omega: float | None = None) -> str:
        """One line: where it is searched (rpm for a physical rod), or why it is not."""
        r = self.resonance
        if self.window is None:
            return r.far_text(rpm_per_omega) + ": not searched"
        f, unit = (rpm_per_omega, "rpm") if rpm_per_omega else (1.0, "Omega")
        lo, hi = self.window
        where = ("the band given" if self.given and r.key != "parametric" else
                 f"+-{r.margin:.0%} around {'near' if self.given else 'it'}")
        return (f"the {r.name} at {r.omega * f:.6g} {unit} is searched in {lo * f:.6g}..{hi * f:.6g} {unit} "
                f"({where})")

    def as_dict(self, rpm_per_omega: float | None = None) -> dict:
        r = self.resonance
        rpm = (lambda w: w * rpm_per_omega) if rpm_per_omega else (lambda w: None)
        return {"key": r.key, "name": r.name, "omega": r.omega, "rpm": rpm(r.omega),
                "ratio": r.ratio, "margin": r.margin, "searched": self.searched, "given": self.given,
                "window": None if self.window is None else list(self.window),
                "window_rpm": None if self.window is None or not rpm_per_omega
                else [rpm(w) for w in self.window], "text": self.text(rpm_per_omega)}


def first_frequency(system: Any) -> float:
    """The first (transverse) natural frequency of the system at rest, Omega units."""
    f = natural_frequencies(system, omega=0.0, kind="transverse")
    if not len(f):
        raise ParameterError("rod", system.label(), "a system with an oscillatory mode at rest (its first "
                             "natural frequency places the searched windows); give near and the "
                             "orders' bands")
    return float(f[0])


def search_plan(system: Any, groups: tuple, operating: float | None, near: float | None,
                orders: dict[int, tuple[float, float] | None]) -> list[Search]:
    """Where the study looks for the parametric interval and each superharmonic peak:
    :mod:`cranksynth.rod.ranges`'s windows from the operating speed and the first natural
    frequency (``near`` and a given band instead where the caller gives them)."""
    out = []
    f1 = None
    if ("instability" in groups and near is None) or any(b is None for b in orders.values()):
        f1 = first_frequency(system)
    if "instability" in groups:
        key, name, multiple, margin = next(x for x in RESONANCES if x[0] == "parametric")
        if near is not None:
            # the caller places it: searched around near with the rule's margin
            r = Resonance(key, name, near, near / operating if operating else math.nan, True, margin)
        else:
            r = resonance(key, name, multiple, margin, operating, f1)
        out.append(Search(r, r.window if r.studied else None, near is not None))
    for k, band in orders.items():
        if band is not None:
            r = superharmonic(k, operating, 0.5 * (band[0] + band[1]) * k)
            out.append(Search(Resonance(r.key, r.name, r.omega, r.ratio, True, r.margin), band, True))
        else:
            r = superharmonic(k, operating, f1)
            out.append(Search(r, r.window if r.studied else None))
    return out
