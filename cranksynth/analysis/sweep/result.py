"""The outcome of a sweep: per-design values, recorded failures, provenance."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cranksynth._util.data import fields_data
from cranksynth.errors import ParameterError

__all__ = ["SweepFailure", "SweepResult", "design_value"]


def design_value(design: Any, key: str) -> float:
    """A design parameter's value, from a configured system or its dict form (nan if absent)."""
    if isinstance(design, Mapping):
        v = design.get(key)
        return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan
    try:
        return float(design.value(key))
    except (ParameterError, AttributeError):
        return math.nan


def _parameter_names(designs: tuple) -> list[str]:
    seen: dict[str, None] = {}
    for d in designs[:1] + designs[-1:]:
        if isinstance(d, Mapping):
            seen.update(dict.fromkeys(k for k, v in d.items() if k not in ("model", "variant")
                                      and isinstance(v, (int, float)) and not isinstance(v, bool)))
        else:
            seen.update(dict.fromkeys(d.model.design_parameters))
    return list(seen)


@dataclass(frozen=True)
class SweepFailure:
    """An item whose task raised one of the recorded exception types.

    Attributes
    ----------
    index : int
        Position in the sweep's designs.
    design : configured system (or its dict form, from :func:`read_sweep`)
    error : str
        Exception class name (``"ConvergenceError"``).
    message : str
        The exception's message.
    """

    index: int
    design: Any
    error: str
    message: str

    def as_dict(self) -> dict:
        return fields_data(self)


@dataclass(frozen=True)
class SweepResult:
    """Outcome of :func:`~cranksynth.sweep`.

    Attributes
    ----------
    designs : tuple
        The swept designs (configured systems), in order.  :func:`read_sweep`
        gives a user model's designs as their dict form unless given the model.
    values : tuple of (dict or None)
        ``values[i]`` is the task's result ``{name: float}`` for ``designs[i]``,
        or None where it failed (see ``failures``) or, for :func:`read_sweep`
        of an unfinished log, was not computed.
    failures : tuple of SweepFailure
        Items whose task raised a recorded exception, by index.
    provenance : dict
        Task name and parameters, executor, workers, chunk size, the log path,
        counts (``n``, ``resumed``, ``computed``, ``failed``), start/finish
        times, wall time [s] and versions.
    """

    designs: tuple
    values: tuple
    failures: tuple
    provenance: dict = field(default_factory=dict)

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask of items with values."""
        return np.array([v is not None for v in self.values], dtype=bool)

    @property
    def keys(self) -> list[str]:
        """Value names returned by the task (union over items, first-seen order)."""
        seen: dict[str, None] = {}
        for v in self.values:
            if v:
                seen.update(dict.fromkeys(v))
        return list(seen)

    @property
    def parameters(self) -> list[str]:
        """The design parameters of the swept designs (the rod: S, xi, mu2, mu3, mu4)."""
        return _parameter_names(self.designs) if self.designs else []

    def array(self, key: str) -> np.ndarray:
        """One value across the designs as a float array (NaN where missing or failed).

        ``key`` may also be a design parameter (``"S"``, ``"xi"``...).
        """
        keys = self.keys
        if key not in keys and key in self.parameters:
            return np.array([design_value(d, key) for d in self.designs], dtype=float)
        if key not in keys:
            raise ParameterError("key", key, "one of " + ", ".join([*keys, *self.parameters]))
        return np.array([math.nan if v is None else v.get(key, math.nan) for v in self.values],
                        dtype=float)

    def table(self) -> np.ndarray:
        """A structured array: ``index``, the design parameters, ``ok`` and every value."""
        pars = [p for p in self.parameters if p not in self.keys]
        dtype = [("index", "i8"), *[(k, "f8") for k in pars], ("ok", "?"), *[(k, "f8") for k in self.keys]]
        out = np.zeros(len(self.designs), dtype=dtype)
        out["index"] = np.arange(len(self.designs))
        out["ok"] = self.ok
        for k in (*pars, *self.keys):
            out[k] = self.array(k)
        return out

    def as_dict(self) -> dict:
        """JSON-friendly form (written by ``cranksynth sweep --json``)."""
        return {"designs": [d if isinstance(d, Mapping) else d.as_dict() for d in self.designs],
                "values": list(self.values), "failures": [f.as_dict() for f in self.failures],
                "provenance": self.provenance}
