"""The special-point record shared by continuation, tongues and the MMS module."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

KINDS = ("LP", "PD", "NS", "BP", "TP")


@dataclass(frozen=True)
class SpecialPoint:
    """A bifurcation point of a branch of periodic responses.

    Attributes
    ----------
    kind : {"LP", "PD", "NS", "BP", "TP"}
        LP: fold (a multiplier through +1); PD: period doubling (through -1);
        NS: Neimark-Sacker (a complex pair through the unit circle); BP: branch
        point; TP: turning point of a curve of folds or period doublings in
        two parameters, where the second parameter is extremal (the tip of an
        instability tongue).
    omega : float
        Frequency ratio at the point.
    amplitude : float
        max |v| of the orbit there (nan where not known, e.g. some MMS points).
    multipliers : ndarray of complex
        Floquet multipliers at the located point (empty for MMS predictions).
    parameter : str
        The continuation parameter ("omega", "S", ...).
    value : float
        The parameter's value at the point (equals omega for frequency responses).
    precision : float
        Bound on the location error in ``value`` (the last secant bracket width
        for numerics; nan for analytical predictions).
    index : int
        Position along the branch (index of the branch point before it), -1 if
        not from a branch.
    source : str
        "continuation" or "mms".
    label : str
        Optional human label, e.g. "PD1".
    orbit : PeriodicOrbit or None
        The located orbit (continuation only): the start of a period-doubled
        branch, or a check by the user.
    """

    kind: str
    omega: float
    amplitude: float = float("nan")
    multipliers: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    parameter: str = "omega"
    value: float = float("nan")
    precision: float = float("nan")
    index: int = -1
    source: str = "continuation"
    label: str = ""
    orbit: object = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        if np.isnan(self.value) and self.parameter == "omega":
            object.__setattr__(self, "value", float(self.omega))

    def as_dict(self) -> dict:
        """JSON-friendly dict (multipliers as [re, im] pairs)."""
        return {
            "kind": self.kind, "label": self.label, "omega": float(self.omega),
            "amplitude": float(self.amplitude), "parameter": self.parameter,
            "value": float(self.value), "precision": float(self.precision),
            "index": int(self.index), "source": self.source,
            "multipliers": [[float(m.real), float(m.imag)] for m in np.asarray(self.multipliers)],
        }
