"""Exceptions raised by cranksynth.

Two kinds of failure are distinguished, because users react to them differently:

* :class:`ParameterError` -- the input is outside the model's domain (a user
  error; the CLI exits with status 2).
* :class:`ConvergenceError` -- a numerical method did not converge (the CLI
  exits with status 1).  It carries the iteration history so that the failure
  can be diagnosed instead of guessed at.

:class:`ExecutionError` is a third: what runs the computation failed (a lost
Dask scheduler; the CLI exits with status 1 too).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np

#: The longest name or value a ParameterError's message shows whole [characters of its repr]
#: (its reason: four times as many).
MAX_SHOWN = 200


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
        # a 1 MB string (or key) from a file would fill the one-line message
        msg = f"{_cut(str(name))}={_cut(repr(value))} is invalid: allowed {allowed}"
        if why:
            msg += f" ({_cut(str(why), 4 * MAX_SHOWN)})"
        super().__init__(msg)


def _cut(text: str, limit: int = MAX_SHOWN) -> str:
    """``text``, or its start and its length if longer than ``limit`` characters."""
    if len(text) <= limit:
        return text
    return f"{text[:limit // 2]}... ({len(text):,} characters)"


class ConvergenceError(RuntimeError):
    """A Newton iteration, integration or continuation failed to converge.

    Attributes
    ----------
    iterations : int
        Iterations performed before giving up.
    residuals : tuple of float
        Residual norm after each iteration (the history, for diagnosis).
    message : str
        The message without the iteration count and history that ``str()``
        appends.
    """

    def __init__(self, message: str, iterations: int = 0,
                 residuals: Sequence[float] = ()) -> None:
        self.message = message
        self.iterations = int(iterations)
        self.residuals = tuple(float(r) for r in residuals)
        hist = ", ".join(f"{r:.2e}" for r in self.residuals[-8:])
        full = message
        if self.residuals:
            full += f" after {self.iterations} iterations; residual history [{hist}]"
        super().__init__(full)


class ExecutionError(RuntimeError):
    """What runs the computation failed, not the computation: the Dask scheduler of a
    sweep was lost (killed, its network gone) while items were running.  Neither bad
    input nor a numerical failure; the CLI exits with status 1 and says what the sweep
    log keeps."""


class InfeasibleDesign(ConvergenceError):
    """A design term is undefined at a design (e.g. the instability width of a
    design whose response is unstable for another reason).  Optimizers treat
    the design as infeasible; elsewhere it is a numerical failure (CLI exit 1)."""


def _real(name: str, value: object, allowed: str) -> float:
    """``float(value)`` for a real number; a ParameterError for anything else.

    Booleans and strings are refused although Python converts them
    (``float(True) == 1.0``, ``float("1.5") == 1.5``): ``S = true`` or
    ``omega = "1.5"`` in a file is a mistake to report, not a value to guess.
    """
    if isinstance(value, (bool, np.bool_, str, bytes, bytearray)):
        raise ParameterError(name, value, allowed)
    if isinstance(value, np.ndarray):
        if value.ndim != 0 or value.dtype.kind not in "iuf":
            raise ParameterError(name, value, allowed)
        value = value.item()
    if not isinstance(value, numbers.Real):
        raise ParameterError(name, value, allowed)
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(name, value, allowed) from None
    if not math.isfinite(x):
        raise ParameterError(name, value, allowed)
    return x


def check_finite(name: str, value: float) -> float:
    """Return ``float(value)`` for a finite real number, else raise :class:`ParameterError`.

    Integers, floats and numpy scalars (or 0-d arrays) of those are accepted;
    bool, str, None, complex numbers and sequences are not.
    """
    return _real(name, value, "a finite real number")


def check_positive(name: str, value: float) -> float:
    """Finite and strictly positive (a real number, see :func:`check_finite`)."""
    x = _real(name, value, "a finite real number > 0")
    if x <= 0.0:
        raise ParameterError(name, value, "> 0")
    return x


def check_nonnegative(name: str, value: float) -> float:
    """Finite and >= 0 (a real number, see :func:`check_finite`)."""
    x = _real(name, value, "a finite real number >= 0")
    if x < 0.0:
        raise ParameterError(name, value, ">= 0")
    return x


def check_omega(value: float, name: str = "omega") -> float:
    """Validate an operating frequency ratio Omega (> 0, finite)."""
    return check_positive(name, value)


def check_int(name: str, value: object, lo: int | None = None, hi: int | None = None) -> int:
    """Return ``int(value)`` for an integer in ``[lo, hi]``, else raise :class:`ParameterError`.

    Python and numpy integers are accepted, and floats with an integral value
    (``4.0``: TOML and JSON readers may give those); bool, str, non-integral
    or non-finite floats are not: ``order = 2.5`` is refused, never rounded.

    Parameters
    ----------
    name : str
        The parameter's name as the user spells it.
    value : object
    lo, hi : int, optional
        Inclusive bounds.
    """
    if lo is not None and hi is not None:
        allowed = f"an integer {lo}..{hi}"
    elif lo is not None:
        allowed = f"an integer >= {lo}"
    elif hi is not None:
        allowed = f"an integer <= {hi}"
    else:
        allowed = "an integer"
    if isinstance(value, (bool, np.bool_, str, bytes, bytearray)):
        raise ParameterError(name, value, allowed)
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    if isinstance(value, numbers.Integral):
        n = int(value)
    elif isinstance(value, numbers.Real) and math.isfinite(float(value)) and float(value).is_integer():
        n = int(float(value))
    else:
        raise ParameterError(name, value, allowed)
    if (lo is not None and n < lo) or (hi is not None and n > hi):
        raise ParameterError(name, value, allowed)
    return n
