"""Exceptions raised by cranksynth.

Two kinds of failure are distinguished, because users react to them differently:

* :class:`ParameterError` -- the input is outside the model's domain (a user
  error; the CLI exits with status 2).
* :class:`ConvergenceError` -- a numerical method did not converge (the CLI
  exits with status 1).  It carries the iteration history so that the failure
  can be diagnosed instead of guessed at.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np


class ParameterError(ValueError):
    """A parameter is outside its allowed range.

    Attributes
    ----------
    name : str
        The parameter's name as the user spells it (``"xi"``, ``"omega"``...).
    value : object
        The offending value.
    allowed : str
        The allowed range in words, e.g. ``"(0, 1)"``.
    """

    def __init__(self, name: str, value: object, allowed: str, why: str = "") -> None:
        self.name = name
        self.value = value
        self.allowed = allowed
        self.why = why
        msg = f"{name}={value!r} is invalid: allowed {allowed}"
        if why:
            msg += f" ({why})"
        super().__init__(msg)


class ConvergenceError(RuntimeError):
    """A Newton iteration, integration or continuation failed to converge.

    Attributes
    ----------
    iterations : int
        Iterations performed before giving up.
    residuals : tuple of float
        Residual norm after each iteration (the history, for diagnosis).
    """

    def __init__(self, message: str, iterations: int = 0,
                 residuals: Sequence[float] = ()) -> None:
        self.iterations = int(iterations)
        self.residuals = tuple(float(r) for r in residuals)
        hist = ", ".join(f"{r:.2e}" for r in self.residuals[-8:])
        full = message
        if self.residuals:
            full += f" after {self.iterations} iterations; residual history [{hist}]"
        super().__init__(full)


class InfeasibleDesign(ConvergenceError):
    """A design term is undefined at a design (e.g. the instability width of a
    design whose response is unstable for another reason).  Optimizers treat
    the design as infeasible; elsewhere it is a numerical failure (CLI exit 1)."""


def check_finite(name: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`ParameterError` if not finite.

    Booleans and strings are not numbers here (``True`` would be 1.0 and
    ``"1.5"`` would parse): both are refused.
    """
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise ParameterError(name, value, "a finite real number")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, value, "a finite real number") from None
    if not math.isfinite(x):
        raise ParameterError(name, value, "a finite real number")
    return x


def check_positive(name: str, value: float) -> float:
    """Finite and strictly positive."""
    x = check_finite(name, value)
    if x <= 0.0:
        raise ParameterError(name, value, "> 0")
    return x


def check_nonnegative(name: str, value: float) -> float:
    """Finite and >= 0."""
    x = check_finite(name, value)
    if x < 0.0:
        raise ParameterError(name, value, ">= 0")
    return x


def check_omega(value: float, name: str = "omega") -> float:
    """Validate an operating frequency ratio Omega (> 0, finite)."""
    return check_positive(name, value)


def check_int(name: str, value: object, lo: int | None = None, hi: int | None = None) -> int:
    """An integer in [lo, hi] (either end optional), or :class:`ParameterError`.

    Integral floats (``4.0``) are accepted; ``2.5``, booleans, strings and
    non-finite numbers are not.
    """
    allowed = ("an integer" + (f" >= {lo}" if lo is not None and hi is None else "")
               + (f" in {lo}..{hi}" if lo is not None and hi is not None else "")
               + (f" <= {hi}" if hi is not None and lo is None else ""))
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ParameterError(name, value, allowed)
    if isinstance(value, numbers.Integral):
        k = int(value)
    else:
        x = float(value)
        if not math.isfinite(x) or x != int(x):
            raise ParameterError(name, value, allowed)
        k = int(x)
    if (lo is not None and k < lo) or (hi is not None and k > hi):
        raise ParameterError(name, value, allowed)
    return k
