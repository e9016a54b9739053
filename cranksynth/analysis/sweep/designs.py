"""The designs a sweep evaluates: grids, Monte Carlo draws, the size cap.

A design is any *configured system* (docs/architecture.md): a rod
:class:`~cranksynth.Design` or ``model.at(...)`` of a user's
:class:`~cranksynth.models.ForcedODE`.  The generators vary the design
parameters of its model (``system.model.design_parameters``) through
``system.replace(**changes)``, so they work for every model, and every value
is validated by the model's own domain (``model.check_value``).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from cranksynth.core.model import check_system
from cranksynth.errors import ParameterError, check_finite, check_int, check_positive
from cranksynth.rod.params import Design

__all__ = ["MAX_ITEMS", "as_system", "check_sweep_size", "check_tolerances", "design_parameters", "draw",
           "grid_designs", "max_workers", "system_record", "tolerance_designs", "tolerance_std",
           "variates"]

#: The largest sweep (number of designs) accepted unless ``max_items`` says otherwise
#: (:class:`~cranksynth.analysis.sweep.SweepOptions`, :func:`grid_designs`, :func:`tolerance_designs`,
#: ``--max-items``).  It is checked before anything is allocated: a grid of 10^8 points
#: would hold about 150 GB of designs and results before its first item is computed.
MAX_ITEMS = 100_000

#: Memory per item in the sweeping process (the design, its result record and log line)
#: [bytes], for the cost shown when a sweep is refused.
ITEM_BYTES = 1500

#: Seconds per item of a fast and of a slow task, for that cost: estimates of the order of
#: the ``orbit`` task and of ``steady_amplitude`` (docs/sweeps.md, "Tasks" and "Performance").
ITEM_SECONDS = (1e-3, 0.1)


def max_workers() -> int:
    """The most local worker processes a sweep may start: 4 per CPU (at least 8).

    More only oversubscribes the CPUs (each worker also holds its own copy of
    the compiled model, about 100 MB).
    """
    return max(8, 4 * (os.cpu_count() or 1))


def _human_bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} TB"  # pragma: no cover


def _human_seconds(t: float) -> str:
    for unit, sec in (("years", 365 * 86400), ("days", 86400), ("hours", 3600), ("minutes", 60)):
        if t >= sec:
            return f"{t / sec:.3g} {unit}"
    return f"{t:.3g} s"


def check_sweep_size(n: int, max_items: int = MAX_ITEMS, name: str = "designs", value: object = None,
                     workers: int | None = None, change: str = "fewer designs") -> int:
    """Refuse a sweep of more than ``max_items`` items, saying what it would cost.

    Parameters
    ----------
    n : int
        Number of items asked for.
    max_items : int
        The cap (:data:`MAX_ITEMS` by default), >= 1.
    name, value : str, object
        The field the user gave (``"--grid"``, ``"n"``...) and its value, for the message.
    workers : int, optional
        Worker processes, for the time estimate (default ``min(2, cpus)``).
    change : str
        What to change, in the user's terms (``"fewer points per --grid axis"``).

    Returns
    -------
    int
        ``n``.

    Raises
    ------
    ParameterError
        If ``n > max_items``.
    """
    max_items = check_int("max_items", max_items, 1)
    if n <= max_items:
        return n
    w = workers or min(2, os.cpu_count() or 1)
    fast, slow = (n * s / w for s in ITEM_SECONDS)
    raise ParameterError(
        name, n if value is None else value, f"at most {max_items:,} sweep items",
        f"this is {n:,} items: about {_human_bytes(n * ITEM_BYTES)} of memory and, on {w} "
        f"worker{'s' if w > 1 else ''}, from {_human_seconds(fast)} (1 ms an item, the orbit task) "
        f"to {_human_seconds(slow)} (0.1 s an item, steady_amplitude); ask for {change}, split the "
        "sweep into several --out logs, or raise the cap (max_items=, --max-items) if you mean it")


# ------------------------------------------------------------------ configured systems


def _design_from_mapping(d: Mapping, what: str) -> Design:
    # every field of a Design (the parameters, variant and whatever else it grows)
    allowed = tuple(f.name for f in dataclasses.fields(Design))
    for key in d:
        if key not in allowed:
            raise ParameterError(str(key), d[key], f"a Design field ({', '.join(allowed)}) in {what}")
    for key in ("S", "xi", "mu2"):
        if key not in d:
            raise ParameterError(key, None, f"required in {what}")
    return Design(**dict(d))


def as_system(obj: Any, what: str = "design") -> Any:
    """A configured system: a Design or ``model.at(...)`` as is, a dict of Design fields
    as a :class:`~cranksynth.Design`.

    Raises
    ------
    ParameterError
        Anything else, or a dict with an unknown or missing field (named).
    """
    if isinstance(obj, Mapping):
        return _design_from_mapping(obj, what)
    if isinstance(obj, (str, bytes)):
        raise ParameterError(what, obj, "a configured system: a cranksynth.Design, model.at(...) "
                             "or a dict of Design fields")
    try:
        return check_system(obj, what)
    except ParameterError:
        raise ParameterError(what, type(obj).__name__, "a configured system: a cranksynth.Design, "
                             "model.at(...) or a dict of Design fields") from None


def design_parameters(system: Any) -> tuple[str, ...]:
    """The parameters a configured system fixes (all of its model's but omega)."""
    return tuple(system.model.design_parameters)


def system_record(system: Any) -> dict:
    """The JSON form of a configured system in a sweep log (``system.as_dict()``)."""
    return system.as_dict()


def _check_names(system: Any, names: Mapping[str, Any], what: str) -> None:
    allowed = design_parameters(system)
    for name in names:
        if name not in allowed:
            raise ParameterError(str(name), names[name], f"a design parameter of {system.model.name!r} "
                                 f"({', '.join(allowed)}) in {what}")


# ------------------------------------------------------------------------- generators


def grid_designs(base: Any, axes: Mapping[str, Sequence[float]], max_items: int = MAX_ITEMS) -> list:
    """The Cartesian grid of designs over some parameters, the others from ``base``.

    Parameters
    ----------
    base : Design, configured system or dict
        Values of the parameters not swept (and the rod's variant); a dict
        holds the fields of a :class:`~cranksynth.Design`.
    axes : dict
        Design parameter of ``base``'s model (the rod: ``"S"``, ``"xi"``,
        ``"mu2"``, ``"mu3"``, ``"mu4"``) -> 1-D sequence of values (non-empty,
        finite, inside the parameter's domain).  The last axis varies fastest
        (C order), so ``np.reshape(result.array(key), shape)`` with
        ``shape = [len(v) for v in axes.values()]`` gives the map, and
        consecutive designs along the last axis form the grid lines that tasks
        such as ``orbit`` follow with warm starts.
    max_items : int, default MAX_ITEMS
        The most designs the grid may have (the product of the axis lengths,
        checked before the grid is built).

    Returns
    -------
    list of configured systems (of ``base``'s type)

    Raises
    ------
    ParameterError
        Unknown parameter name, an empty or non-1-D axis, a value outside
        the parameter's domain (named by the model), or more than
        ``max_items`` designs (:func:`check_sweep_size`).

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth.analysis.sweep import grid_designs
    >>> g = grid_designs(cs.Design(S=0.5, xi=0.01, mu2=0.02), {"S": [0, 1], "xi": [0.01, 0.05]})
    >>> [(d.S, d.xi) for d in g]
    [(0.0, 0.01), (0.0, 0.05), (1.0, 0.01), (1.0, 0.05)]
    """
    base = as_system(base, "base")
    if not isinstance(axes, Mapping) or not axes:
        raise ParameterError("axes", axes, "a non-empty dict parameter -> values")
    _check_names(base, axes, "axes")
    values = []
    for name, vals in axes.items():
        if isinstance(vals, (str, bytes, Mapping)) or not isinstance(vals, (Sequence, np.ndarray)):
            raise ParameterError(name, vals, "a non-empty 1-D sequence of values")
        if isinstance(vals, np.ndarray) and (vals.ndim != 1 or vals.dtype.kind not in "iuf"):
            raise ParameterError(name, vals, "a non-empty 1-D sequence of numbers")
        if len(vals) == 0:
            raise ParameterError(name, vals, "a non-empty 1-D sequence of values")
        values.append(vals)
    check_sweep_size(math.prod(len(v) for v in values), max_items, "axes",
                     {k: f"{len(v)} values" for k, v in axes.items()}, change="fewer values per axis")
    values = [[check_finite(name, x) for x in vals] for name, vals in zip(axes, values, strict=True)]
    names = list(axes)
    return [base.replace(**dict(zip(names, combo, strict=True))) for combo in itertools.product(*values)]


def tolerance_std(tolerance: float, distribution: str = "uniform", truncate: float = 3.0) -> float:
    """Standard deviation of a parameter drawn by :func:`tolerance_designs`.

    ``"uniform"`` in nominal +- tol: tol / sqrt(3).  ``"normal"`` with standard
    deviation tol truncated at +- ``truncate`` tol: tol sqrt(1 - 2 a phi(a) /
    (2 Phi(a) - 1)) with a = truncate (0.9866 tol at a = 3).
    """
    if distribution == "uniform":
        return tolerance / math.sqrt(3.0)
    a = float(truncate)
    phi = math.exp(-0.5 * a * a) / math.sqrt(2.0 * math.pi)
    mass = math.erf(a / math.sqrt(2.0))          # 2 Phi(a) - 1
    return tolerance * math.sqrt(1.0 - 2.0 * a * phi / mass)


def check_tolerances(base: Any, tolerances: Mapping[str, float], distribution: str = "uniform",
                     truncate: float = 3.0, label: str = "tolerance of {}") -> dict[str, float]:
    """Validated tolerances: known names, finite and >= 0, and a range inside the domain.

    The range is nominal +- tol (uniform) or nominal +- ``truncate`` tol
    (normal); both ends are checked by the model (``model.check_value``).

    Raises
    ------
    ParameterError
        Named ``label.format(name)`` ("tolerance of S"), or the parameter
        itself when it is not a design parameter.
    """
    if not isinstance(tolerances, Mapping) or not tolerances:
        raise ParameterError("tolerances", tolerances, "a non-empty dict parameter -> tolerance")
    _check_names(base, tolerances, "tolerances")
    model = base.model
    out = {}
    for name, tol in tolerances.items():
        key = label.format(name)
        tol = check_finite(key, tol)
        if tol < 0:
            raise ParameterError(key, tol, ">= 0")
        width = tol if distribution == "uniform" else truncate * tol
        nominal = base.value(name)
        lo, hi = nominal - width, nominal + width
        for end in (lo, hi):
            try:
                model.check_value(name, end)
            except ParameterError as exc:
                raise ParameterError(key, tol, f"a range [{lo:g}, {hi:g}] inside {name}'s domain "
                                     f"{exc.allowed}", f"nominal {name}={nominal:g}") from None
        out[name] = tol
    return out


def tolerance_designs(base: Any, tolerances: Mapping[str, float], n: int, seed: int | None = None,
                      distribution: str = "uniform", truncate: float = 3.0,
                      max_items: int = MAX_ITEMS) -> list:
    """Random designs around ``base`` for a Monte Carlo over manufacturing tolerances.

    Parameters
    ----------
    base : Design, configured system or dict
        The nominal design.
    tolerances : dict
        Design parameter -> tolerance, in the parameter's own (dimensionless)
        units, finite and >= 0.  ``"uniform"``: values uniform in
        nominal +- tolerance; ``"normal"``: standard deviation ``tolerance``,
        truncated at +- ``truncate`` standard deviations (resampled beyond).
        (SI tolerances of a physical rod: :func:`cranksynth.tolerance_study`.)
    n : int
        Number of designs, an integer 1..``max_items``.
    seed : int, optional
        Seed of :func:`numpy.random.default_rng`, an integer >= 0; the same
        seed gives the same designs.  None draws fresh entropy.
    distribution : {"uniform", "normal"}
    truncate : float, default 3
        Truncation of the normal distribution in standard deviations, > 0.
    max_items : int, default MAX_ITEMS
        The most designs allowed (checked before any is drawn).

    Returns
    -------
    list of configured systems

    Raises
    ------
    ParameterError
        Unknown parameter name, a negative or non-finite tolerance, a tolerance
        whose range leaves the parameter's domain (e.g. mu2 - tol < 0, or xi
        + tol >= 1), a bad ``n``, ``seed``, ``distribution`` or ``truncate``.

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth.analysis.sweep import tolerance_designs
    >>> ds = tolerance_designs(cs.Design(S=0.5, xi=0.01, mu2=0.02), {"S": 0.05}, n=3, seed=1)
    >>> all(0.45 <= d.S <= 0.55 for d in ds), len(ds)
    (True, 3)
    """
    base = as_system(base, "base")
    if not isinstance(tolerances, Mapping) or not tolerances:
        raise ParameterError("tolerances", tolerances, "a non-empty dict parameter -> tolerance")
    _check_names(base, tolerances, "tolerances")
    n = check_int("n", n, 1)
    check_sweep_size(n, max_items, "n", change="a smaller n (--montecarlo N)")
    if seed is not None:
        seed = check_int("seed", seed, 0)
    if not isinstance(distribution, str) or distribution not in ("uniform", "normal"):
        raise ParameterError("distribution", distribution, "'uniform' or 'normal'")
    truncate = check_positive("truncate", truncate)
    half = check_tolerances(base, tolerances, distribution, truncate)
    draws = draw(base, half, n, seed, distribution, truncate)
    return [base.replace(**{k: float(v[i]) for k, v in draws.items()}) for i in range(n)]


def variates(base: Any, names: Any, n: int, seed: int | None, distribution: str,
             truncate: float) -> dict[str, np.ndarray]:
    """Standardized random variates z (parameter -> (n,) array) of :func:`draw`: uniform in
    [-1, 1] or standard normal truncated at +- ``truncate``, one array per parameter in
    ``names``, drawn in the model's order (whatever the order of ``names``) so that the
    same seed gives the same values."""
    rng = np.random.default_rng(seed)
    out = {}
    for name in design_parameters(base):
        if name not in names:
            continue
        if distribution == "uniform":
            z = rng.uniform(-1.0, 1.0, size=n)
        else:
            z = rng.standard_normal(size=n)
            bad = np.abs(z) > truncate
            while bad.any():
                z[bad] = rng.standard_normal(size=int(bad.sum()))
                bad = np.abs(z) > truncate
        out[name] = z
    return out


def draw(base: Any, tolerances: Mapping[str, float], n: int, seed: int | None,
         distribution: str, truncate: float) -> dict[str, np.ndarray]:
    """The random values of :func:`tolerance_designs` (parameter -> (n,) array), unchecked:
    nominal + tolerance z with z from :func:`variates`."""
    z = variates(base, tolerances, n, seed, distribution, truncate)
    return {name: base.value(name) + tolerances[name] * v for name, v in z.items()}
