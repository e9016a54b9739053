"""Parameter sweeps on local processes or a Dask cluster, streamed to disk.

A sweep evaluates one *task* (a function ``task(design) -> {name: float}``) on
many designs: a Monte Carlo over manufacturing tolerances
(:func:`tolerance_designs`), a design-space map (:func:`grid_designs`), or any
list of :class:`~cranksynth.Design`.  Where the work runs is an *executor*
argument, separate from what is asked:

* ``"serial"`` -- in this process, in index order;
* ``None`` / ``"local"`` -- a :class:`concurrent.futures.ProcessPoolExecutor`
  (``min(2, cpu count)`` workers unless ``workers`` says otherwise), or any
  :class:`concurrent.futures.Executor` you pass;
* a ``distributed.Client`` or a scheduler address such as
  ``"tcp://10.0.0.5:8786"`` -- a Dask cluster (``pip install "cranksynth[dask]"``).

With ``out="sweep.jsonl"`` every finished item is appended to that file as one
JSON line and flushed at once, so a sweep that is interrupted (Ctrl-C, a killed
job, a lost cluster) keeps everything it finished; running the same sweep again
with the same ``out`` reads the file, checks that it belongs to the same task
and designs, and computes only the items that are missing.  A last line cut
short by the interruption is discarded.

Per-item numerical failures (:class:`~cranksynth.ConvergenceError`) are recorded
with their message and do not stop the sweep; anything else (a bug in a task, a
worker that died) stops it, keeping what was finished.

Tasks are named in an open registry (:data:`TASKS`, :func:`register_task`);
``"steady_amplitude"`` is built in, ``"orbit"`` and ``"instability_width"``
become available when :func:`cranksynth.periodic_orbit` and
:func:`cranksynth.instability_width` exist.

Examples
--------
>>> import numpy as np
>>> import cranksynth as cs
>>> from cranksynth.sweep import grid_designs, sweep
>>> base = cs.Design(S=0.5, xi=0.01, mu2=0.02)
>>> designs = grid_designs(base, {"S": [0.0, 1.0]})
>>> res = sweep(designs, ("steady_amplitude", {"omega": 0.5}), executor="serial",
...             progress=False)
>>> [round(float(a), 5) for a in res.array("amplitude")]
[0.00219, 0.0027]
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import datetime as _dt
import functools
import itertools
import json
import math
import multiprocessing
import os
import platform
import queue
import socket
import sys
import time
import uuid
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import files
from .errors import ConvergenceError, ParameterError, check_finite, check_int, check_omega, check_positive
from .params import DESIGN_FIELDS, DESIGN_KEYS, Design

__all__ = [
    "MAX_ITEMS", "SweepFailure", "SweepOptions", "SweepResult", "TASKS", "Task", "TaskSpec",
    "available_tasks", "check_sweep_size", "grid_designs", "max_workers", "read_sweep",
    "register_task", "steady_amplitude", "sweep", "tolerance_designs",
]

#: Format version of the JSON-lines sweep log (first line of every ``out`` file).
LOG_FORMAT = 1

#: The largest sweep (number of designs) accepted unless ``max_items`` says otherwise
#: (:class:`SweepOptions`, :func:`grid_designs`, :func:`tolerance_designs`, ``--max-items``).
#: It is checked before anything is allocated: a grid of 10^8 points would hold
#: about 150 GB of designs and results before its first item is computed.
MAX_ITEMS = 100_000

#: Memory per item in this process (the Design, its result record and log line) [bytes],
#: for the cost shown when a sweep is refused.
_ITEM_BYTES = 1500

#: Seconds per item assumed in that cost (a fast task; steady_amplitude takes 0.05-2 s).
_ITEM_SECONDS = 0.1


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
        The cap (:data:`MAX_ITEMS` by default).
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
    raise ParameterError(
        name, n if value is None else value, f"at most {max_items:,} sweep items",
        f"this is {n:,} items: about {_human_bytes(n * _ITEM_BYTES)} of memory and, at "
        f"{_ITEM_SECONDS:g} s per item on {w} worker{'s' if w > 1 else ''}, "
        f"{_human_seconds(n * _ITEM_SECONDS / w)}; ask for {change}, split the sweep into several "
        "--out logs, or raise the cap (max_items=, --max-items) if you mean it")

_REQUIRED = object()


# --------------------------------------------------------------------------- tasks


@dataclass(frozen=True)
class TaskSpec:
    """A registered sweep task.

    Attributes
    ----------
    name : str
        Registry name (``"steady_amplitude"``...).
    func : callable
        ``func(design, **params) -> Mapping[str, float]``; must be picklable
        by reference (a module-level function) so that worker processes and
        Dask workers can import it.
    defaults : dict
        Parameter names and defaults; a value of ``REQUIRED`` marks a
        parameter without default.  Parameters not named here are rejected.
    validate : callable or None
        ``validate(params) -> params``: checks (and normalizes) the merged
        parameters before any work starts, raising :class:`ParameterError`.
    doc : str
        One line shown by ``cranksynth sweep --list-tasks``.
    requires : callable or None
        ``requires() -> str | None``: a reason the task cannot run in this
        installation (e.g. a module not yet there), or None when it can.
    """

    name: str
    func: Callable[..., Mapping[str, float]]
    defaults: dict = field(default_factory=dict)
    validate: Callable[[dict], dict] | None = None
    doc: str = ""
    requires: Callable[[], str | None] | None = None


#: The open task registry: name -> :class:`TaskSpec`.  Add to it with
#: :func:`register_task`.
TASKS: dict[str, TaskSpec] = {}

#: Marker for a task parameter without a default (use in ``defaults``).
REQUIRED = _REQUIRED


def register_task(name: str, func: Callable[..., Mapping[str, float]], *,
                  defaults: Mapping[str, Any] | None = None,
                  validate: Callable[[dict], dict] | None = None, doc: str = "",
                  requires: Callable[[], str | None] | None = None,
                  replace: bool = False) -> TaskSpec:
    """Add a named task to the registry.

    Parameters
    ----------
    name : str
        Registry name, non-empty.
    func : callable
        ``func(design, **params) -> dict of float``, a module-level function
        (worker processes import it by reference).
    defaults : mapping, optional
        Accepted parameters and their defaults (:data:`REQUIRED` for none).
    validate : callable, optional
        ``validate(params) -> params``, raising :class:`ParameterError`.
    doc : str
        One-line description.
    requires : callable, optional
        ``requires() -> str | None``, see :class:`TaskSpec`.
    replace : bool, default False
        Allow replacing an existing registration.

    Returns
    -------
    TaskSpec

    Raises
    ------
    ParameterError
        If ``name`` is taken (and ``replace`` is False) or ``func`` is not callable.
    """
    if not isinstance(name, str) or not name:
        raise ParameterError("name", name, "a non-empty string")
    if name in TASKS and not replace:
        raise ParameterError("name", name, "a task name not yet registered (or replace=True)")
    if not callable(func):
        raise ParameterError("func", func, "a callable func(design, **params) -> dict of floats")
    spec = TaskSpec(name, func, dict(defaults or {}), validate, doc, requires)
    TASKS[name] = spec
    return spec


def available_tasks() -> dict[str, str]:
    """Registered task names and their one-line descriptions (unavailable ones marked)."""
    out = {}
    for name, spec in sorted(TASKS.items()):
        why = spec.requires() if spec.requires else None
        out[name] = spec.doc + (f" [unavailable: {why}]" if why else "")
    return out


@dataclass(frozen=True)
class Task:
    """A task with its parameters, ready to be evaluated on designs.

    Parameters
    ----------
    name : str
        A registered task name (see :data:`TASKS`), or a label for ``func``.
    params : dict
        Task parameters, e.g. ``{"omega": 0.5}``; merged with the registered
        defaults and validated.
    func : callable, optional
        For an ad-hoc task: ``func(design) -> dict of float`` (``params`` are
        passed as keyword arguments).  When given, ``name`` is only a label.

    Examples
    --------
    >>> from cranksynth.sweep import Task
    >>> Task("steady_amplitude", {"omega": 0.5}).params["omega"]
    0.5
    """

    name: str
    params: dict = field(default_factory=dict)
    func: Callable[..., Mapping[str, float]] | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        params = dict(self.params or {})
        if self.func is not None:
            if not callable(self.func):
                raise ParameterError("task", self.func, "a callable task(design) -> dict of floats")
            object.__setattr__(self, "params", params)
            return
        spec = TASKS.get(self.name)
        if spec is None:
            raise ParameterError("task", self.name, "one of " + ", ".join(sorted(TASKS))
                                 + " or a callable task(design) -> dict of floats")
        why = spec.requires() if spec.requires else None
        if why:
            raise ParameterError("task", self.name, "a task available in this installation", why)
        for key in params:
            if key not in spec.defaults:
                raise ParameterError(key, params[key],
                                     f"a parameter of task {self.name!r}: "
                                     + ", ".join(spec.defaults))
        merged = {k: params.get(k, v) for k, v in spec.defaults.items()}
        for key, val in merged.items():
            if val is _REQUIRED:
                raise ParameterError(key, None, f"a value (required by task {self.name!r})")
        if spec.validate is not None:
            merged = dict(spec.validate(merged))
        object.__setattr__(self, "params", merged)
        object.__setattr__(self, "func", spec.func)

    @property
    def identity(self) -> dict:
        """JSON form that identifies the task in a sweep log (name and parameters).

        For an ad-hoc callable the parameters are its configuration: the
        fields of a dataclass instance that take part in equality
        (``field(compare=False)`` leaves one out), or a ``functools.partial``'s
        arguments.  Resuming a log checks this, so a changed configuration is
        not mistaken for the one that wrote the log.
        """
        spec = TASKS.get(self.name)
        params = dict(self.params)
        if spec is None or spec.func is not self.func:  # ad hoc
            params.update(_callable_config(self.func))
        return json.loads(_compact({"name": self.name, "params": params}, lenient=True))

    def __call__(self, design: Design) -> dict[str, float]:
        """Evaluate on one design; the result is checked to be a dict of floats."""
        out = self.func(design, **self.params)
        if not isinstance(out, Mapping):
            raise TypeError(f"task {self.name!r} returned {type(out).__name__}, "
                            "expected a dict of floats")
        vals = {}
        for key, val in out.items():
            try:
                vals[str(key)] = float(val)
            except (TypeError, ValueError):
                raise TypeError(f"task {self.name!r} returned {key}={val!r}, "
                                "expected a float") from None
        return vals


def _callable_config(func: Any) -> dict:
    if isinstance(func, functools.partial):
        return {"func": _label(func.func), "args": list(func.args), "keywords": dict(func.keywords),
                "config": _callable_config(func.func)}
    if dataclasses.is_dataclass(func) and not isinstance(func, type):
        return {f.name: getattr(func, f.name) for f in dataclasses.fields(func) if f.compare}
    return {}


def _label(func: Any) -> str:
    if isinstance(func, functools.partial):
        return _label(func.func)
    qual = getattr(func, "__qualname__", None) or type(func).__qualname__
    return f"{getattr(func, '__module__', None) or type(func).__module__}.{qual}"


def _resolve_task(task: Any) -> Task:
    if isinstance(task, Task):
        return task
    if isinstance(task, str):
        return Task(task)
    if isinstance(task, tuple) and len(task) == 2 and isinstance(task[0], str):
        if not isinstance(task[1], Mapping):
            raise ParameterError("task", task, "(name, {parameter: value})")
        return Task(task[0], dict(task[1]))
    if callable(task):
        return Task(_label(task), {}, func=task)
    raise ParameterError("task", task, "a task name, (name, params), a Task or a callable")


# ------------------------------------------------------------ built-in: steady amplitude


def steady_amplitude(design: Design, omega: float, v0: float = 0.0, vdot0: float = 0.0,
                     rtol: float = 1e-6, max_periods: int = 2000, max_multiple: int = 3,
                     samples_per_period: int = 128, v_max: float = 1.0) -> dict[str, float]:
    """Steady-state amplitude by time integration (the ``"steady_amplitude"`` task).

    Integrates eq. (4.21) with :func:`cranksynth.simulate` one forcing period
    T = 2 pi / Omega at a time (the coefficients are T-periodic, so each period
    restarts from t = 0 with the last state: the stroboscopic map), until the
    stroboscopic points repeat with period p in 1..``max_multiple``, then reports
    max |v| over the last p periods.  Extrema between output samples are located
    on the cubic Hermite interpolant of (v, v'), so the amplitude does not
    depend on the sampling to first order.

    Parameters
    ----------
    design : Design
    omega : float
        Frequency ratio Omega, > 0.
    v0, vdot0 : float, default 0
        Initial state at t = 0.  Where several stable responses coexist (between
        the folds of a resonance) this selects the one reached.
    rtol : float, default 1e-6
        Required relative accuracy of the stroboscopic point, in (0, 1e-2]:
        the estimated distance to the periodic orbit (successive differences
        extrapolated by their contraction ratio), over the state's size.
    max_periods : int, default 2000
        Give up (ConvergenceError) after this many periods, >= 2.
    max_multiple : int, default 3
        Largest period multiple p looked for (p = 2 past a period doubling,
        3 for the 1/3 subharmonic), >= 1.
    samples_per_period : int, default 128
        Output samples per period (>= 16).
    v_max : float, default 1.0
        A deflection |v| = |v_mid / L| beyond this is reported as divergence
        (ConvergenceError); the single-mode model is meaningless long before.

    Returns
    -------
    dict
        ``amplitude`` (max |v| over the last ``period_multiple`` periods),
        ``period_multiple`` (p), ``periods`` (periods integrated),
        ``residual`` (the estimated relative error at stop).

    Raises
    ------
    ParameterError
        For an invalid omega or option.
    ConvergenceError
        If no periodic state is reached within ``max_periods`` (e.g. no damping,
        a quasi-periodic or chaotic response) or the response diverges.

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth.sweep import steady_amplitude
    >>> r = steady_amplitude(cs.Design(S=0.5, xi=0.01, mu2=0.02), omega=0.5)
    >>> round(r["amplitude"], 6), r["period_multiple"]
    (0.002377, 1.0)
    """
    from .simulate import SimulationOptions, simulate

    p = _validate_steady({"omega": omega, "v0": v0, "vdot0": vdot0, "rtol": rtol,
                          "max_periods": max_periods, "max_multiple": max_multiple,
                          "samples_per_period": samples_per_period, "v_max": v_max})
    omega, rtol, m = p["omega"], p["rtol"], p["max_multiple"]
    period = 2.0 * math.pi / omega
    opts = SimulationOptions(samples_per_period=p["samples_per_period"])
    x = np.array([p["v0"], p["vdot0"]])
    points = [x]
    traces: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    history: list[float] = []
    for k in range(1, p["max_periods"] + 1):
        tr = simulate(design, omega, t_end=period, v0=x[0], vdot0=x[1], options=opts)
        if np.abs(tr.v).max() > p["v_max"]:
            raise ConvergenceError(f"the response diverged: |v| > v_max = {p['v_max']} at Omega="
                                   f"{omega} in period {k}", k, history)
        x = np.array([tr.v[-1], tr.vdot[-1]])
        points.append(x)
        traces.append((tr.t + 0.0, tr.v, tr.vdot))
        del traces[:-m]
        best = math.inf
        for mult in range(1, m + 1):
            if k < 3 * mult:
                break
            err = _strobe_error(points, mult, traces)
            best = min(best, err)
            if err <= rtol:
                # A transient rotating by ~2 pi / mult per period makes the
                # mult-th iterate converge first even when the orbit has period
                # 1: report the smallest period the converged points repeat with.
                mult = next(q for q in range(1, mult + 1)
                            if mult % q == 0 and _strobe_diff(points, q, traces) <= 10 * rtol)
                amp = max(_peak_abs(t, v, vd) for t, v, vd in traces[-mult:])
                return {"amplitude": amp, "period_multiple": float(mult), "periods": float(k),
                        "residual": err}
        history.append(best)
    raise ConvergenceError(f"no periodic steady state (period multiple <= {m}) at Omega={omega} "
                           f"within {p['max_periods']} periods (rtol={rtol})",
                           p["max_periods"], history)


def _state_scale(traces: list, p: int) -> np.ndarray:
    scale_v = max(max(np.abs(v).max() for _, v, _ in traces[-p:]), 1e-300)
    scale_d = max(max(np.abs(vd).max() for _, _, vd in traces[-p:]), 1e-300)
    return np.array([scale_v, scale_d])


def _strobe_diff(points: list[np.ndarray], p: int, traces: list, back: int = 0) -> float:
    """Relative max-norm difference of stroboscopic points p periods apart."""
    i = len(points) - 1 - back
    return float((np.abs(points[i] - points[i - p]) / _state_scale(traces, p)).max())


def _strobe_error(points: list[np.ndarray], p: int, traces: list) -> float:
    # Estimated relative distance of the last stroboscopic point from the
    # p-periodic orbit: the last difference of the p-th iterate map,
    # extrapolated geometrically by its contraction ratio (a plain difference
    # badly underestimates the error of a lightly damped rod, ratio ~ 1).
    a, b = _strobe_diff(points, p, traces), _strobe_diff(points, p, traces, back=p)
    if a == 0.0:
        return 0.0
    ratio = a / b if b > 0 else math.inf
    if ratio >= 0.999:
        return math.inf
    return a / (1.0 - ratio)


def _peak_abs(t: np.ndarray, v: np.ndarray, vdot: np.ndarray) -> float:
    """max |v| on the piecewise cubic Hermite interpolant of (t, v, vdot)."""
    h = np.diff(t)
    v0, v1, m0, m1 = v[:-1], v[1:], h * vdot[:-1], h * vdot[1:]
    a = 2 * v0 + m0 - 2 * v1 + m1
    b = -3 * v0 - 2 * m0 + 3 * v1 - m1
    c = m0
    best = float(np.abs(v).max())
    # roots of p'(s) = 3a s^2 + 2b s + c in (0, 1)
    A, B, C = 3 * a, 2 * b, c
    with np.errstate(invalid="ignore", divide="ignore"):
        disc = np.sqrt(np.maximum(B * B - 4 * A * C, 0.0))
        q = -0.5 * (B + np.copysign(disc, B))
        roots = [q / A, C / q]
        lin = np.abs(A) < 1e-14 * (np.abs(B) + np.abs(C) + 1e-300)
        roots.append(np.where(lin, -C / B, np.nan))
        for s in roots:
            ok = np.isfinite(s) & (s > 0) & (s < 1)
            if ok.any():
                ss = s[ok]
                val = ((a[ok] * ss + b[ok]) * ss + c[ok]) * ss + v0[ok]
                best = max(best, float(np.abs(val).max()))
    return best


def _validate_steady(p: dict) -> dict:
    p = dict(p)
    p["omega"] = check_omega(p["omega"])
    p["v0"] = check_finite("v0", p["v0"])
    p["vdot0"] = check_finite("vdot0", p["vdot0"])
    p["rtol"] = check_positive("rtol", p["rtol"])
    if p["rtol"] > 1e-2:
        raise ParameterError("rtol", p["rtol"], "(0, 1e-2]")
    for name, lo in (("max_periods", 2), ("max_multiple", 1), ("samples_per_period", 16)):
        p[name] = check_int(name, p[name], lo)
    p["v_max"] = check_positive("v_max", p["v_max"])
    return p


register_task(
    "steady_amplitude", steady_amplitude,
    defaults={"omega": REQUIRED, "v0": 0.0, "vdot0": 0.0, "rtol": 1e-6, "max_periods": 2000,
              "max_multiple": 3, "samples_per_period": 128, "v_max": 1.0},
    validate=_validate_steady,
    doc="max |v| of the steady state reached by time integration at omega "
        "(amplitude, period_multiple, periods, residual)")


# ------------------------------------------------- tasks on other layers (when present)


def _has_periodic_orbit() -> str | None:
    import cranksynth

    return None if callable(getattr(cranksynth, "periodic_orbit", None)) else \
        "cranksynth.periodic_orbit is not in this version"


def orbit_task(design: Design, omega: float, k: int = 1,
               options: Mapping[str, Any] | None = None) -> dict[str, float]:
    """Periodic orbit at omega by collocation (the ``"orbit"`` task).

    Parameters
    ----------
    design : Design
    omega : float
        Frequency ratio Omega, > 0.
    k : int, default 1
        Period multiple (see :func:`cranksynth.periodic_orbit`).
    options : dict, optional
        Fields of :class:`cranksynth.CollocationOptions` (a dict, so that the
        sweep log can record it).

    Returns
    -------
    dict
        ``amplitude`` (max |v| over the period), ``harmonic1``, ``harmonic2``,
        ``harmonic3`` (amplitudes 2|c_k| of the k-th harmonic of Omega),
        ``max_multiplier`` (largest Floquet multiplier modulus) and ``stable``
        (1.0 or 0.0).

    Raises
    ------
    ConvergenceError
        When Newton fails (recorded per item by :func:`sweep`).
    """
    import cranksynth

    opts = cranksynth.CollocationOptions(**options) if options else None
    orb = cranksynth.periodic_orbit(design, omega=omega, options=opts, k=k)
    mults = np.abs(np.asarray(orb.multipliers))
    return {"amplitude": float(orb.amplitude), "harmonic1": float(orb.harmonic(1)),
            "harmonic2": float(orb.harmonic(2)), "harmonic3": float(orb.harmonic(3)),
            "max_multiplier": float(mults.max()) if mults.size else math.nan,
            "stable": float(bool(orb.stable))}


def _validate_orbit(p: dict) -> dict:
    import cranksynth

    p = dict(p)
    p["omega"] = check_omega(p["omega"])
    p["k"] = check_int("k", p["k"], 1)
    opts = p["options"]
    if opts is not None:
        if not isinstance(opts, Mapping):
            raise ParameterError("options", opts, "a dict of CollocationOptions fields")
        try:
            cranksynth.CollocationOptions(**opts)
        except ParameterError as exc:
            raise ParameterError(f"options.{exc.name}", exc.value, exc.allowed, exc.why) from None
        except TypeError as exc:
            raise ParameterError("options", dict(opts), "fields of CollocationOptions", str(exc)) from None
        p["options"] = dict(opts)
    return p


register_task("orbit", orbit_task, defaults={"omega": REQUIRED, "k": 1, "options": None},
              validate=_validate_orbit, requires=_has_periodic_orbit,
              doc="periodic orbit at omega by collocation: amplitude, harmonic1-3, "
                  "max_multiplier, stable")


def _has_instability_width() -> str | None:
    return None


def instability_width_task(design: Design, **options: Any) -> dict[str, float]:
    """Width of the principal parametric instability (the ``"instability_width"`` task).

    Calls :func:`cranksynth.instability_width` with ``options``; a float
    result is reported as ``width``, a mapping or a result with ``as_dict()``
    as its float-valued fields.
    """
    from .continuation import instability_width

    res = instability_width(design, **options)
    if isinstance(res, (int, float, np.floating)):
        return {"width": float(res)}
    if hasattr(res, "as_dict"):
        res = res.as_dict()
    if isinstance(res, Mapping):
        return {k: float(v) for k, v in res.items()
                if isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)}
    return {k: float(getattr(res, k)) for k in ("width", "omega_lo", "omega_hi")
            if hasattr(res, k)}


def _validate_width(p: dict) -> dict:
    import inspect

    opts = p.get("options") or {}
    if not isinstance(opts, Mapping):
        raise ParameterError("options", opts, "a dict of keyword options for instability_width")
    from .continuation import instability_width

    params = [n for n in inspect.signature(instability_width).parameters if n != "design"]
    for key in opts:
        if key not in params:
            # found here, not as a TypeError in a worker that would stop the sweep
            raise ParameterError(f"options.{key}", opts[key], "a keyword of instability_width: "
                                 + ", ".join(params))
    return dict(opts)


register_task("instability_width", instability_width_task, defaults={"options": None},
              validate=_validate_width, requires=_has_instability_width,
              doc="width of the principal parametric instability region (cranksynth.instability_width)")


# ------------------------------------------------------------------ design generators


def _base_design(base: Design | Mapping) -> Design:
    if isinstance(base, Design):
        return base
    if isinstance(base, Mapping):
        return _design_from_mapping(base, "base")
    raise ParameterError("base", base, "a cranksynth.Design or a dict of its fields")


def _design_from_mapping(d: Mapping, what: str) -> Design:
    allowed = DESIGN_KEYS
    for key in d:
        if key not in allowed:
            raise ParameterError(str(key), d[key], f"a Design field ({', '.join(allowed)}) in {what}")
    for key in ("S", "xi", "mu2"):
        if key not in d:
            raise ParameterError(key, None, f"required in {what}")
    return Design(**dict(d))


def _check_names(names: Mapping[str, Any], what: str) -> None:
    for name in names:
        if name not in DESIGN_FIELDS:
            raise ParameterError(str(name), names[name], f"a design parameter "
                                 f"({', '.join(DESIGN_FIELDS)}) in {what}")


def grid_designs(base: Design | Mapping, axes: Mapping[str, Sequence[float]],
                 max_items: int = MAX_ITEMS) -> list[Design]:
    """The Cartesian grid of designs over some parameters, others from ``base``.

    Parameters
    ----------
    base : Design or dict
        Values of the parameters not swept (and the variant).
    axes : dict
        Parameter name (``"S"``, ``"xi"``, ``"mu2"``, ``"mu3"``, ``"mu4"``) ->
        1-D sequence of values (non-empty, finite).  The last axis varies
        fastest (C order), so ``np.reshape(result.array(key), shape)`` with
        ``shape = [len(v) for v in axes.values()]`` gives the map.
    max_items : int, default MAX_ITEMS
        The most designs the grid may have (the product of the axis lengths,
        checked before the grid is built).

    Returns
    -------
    list of Design

    Raises
    ------
    ParameterError
        Unknown parameter name, an empty or non-1-D axis, a value outside
        the parameter's domain (named by :class:`~cranksynth.Design`), or more
        than ``max_items`` designs (:func:`check_sweep_size`).

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth.sweep import grid_designs
    >>> g = grid_designs(cs.Design(S=0.5, xi=0.01, mu2=0.02), {"S": [0, 1], "xi": [0.01, 0.05]})
    >>> [(d.S, d.xi) for d in g]
    [(0.0, 0.01), (0.0, 0.05), (1.0, 0.01), (1.0, 0.05)]
    """
    base = _base_design(base)
    if not isinstance(axes, Mapping) or not axes:
        raise ParameterError("axes", axes, "a non-empty dict parameter -> values")
    _check_names(axes, "axes")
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
    return [base.replace(**dict(zip(names, combo, strict=True)))
            for combo in itertools.product(*values)]


def tolerance_designs(base: Design | Mapping, tolerances: Mapping[str, float], n: int,
                      seed: int | None = None, distribution: str = "uniform",
                      truncate: float = 3.0, max_items: int = MAX_ITEMS) -> list[Design]:
    """Random designs around ``base`` for a Monte Carlo over manufacturing tolerances.

    Parameters
    ----------
    base : Design or dict
        The nominal design.
    tolerances : dict
        Parameter name -> tolerance, in the parameter's own (dimensionless)
        units, finite and >= 0.  ``"uniform"``: values uniform in
        base +- tolerance; ``"normal"``: standard deviation ``tolerance``,
        truncated at +- ``truncate`` standard deviations (resampled beyond).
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
    list of Design

    Raises
    ------
    ParameterError
        Unknown parameter name, a negative or non-finite tolerance, a tolerance
        whose range leaves the parameter's domain (e.g. mu2 - tol < 0, or xi
        + tol >= 1), a bad ``n``, ``distribution`` or ``truncate``.

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth.sweep import tolerance_designs
    >>> ds = tolerance_designs(cs.Design(S=0.5, xi=0.01, mu2=0.02), {"S": 0.05}, n=3, seed=1)
    >>> all(0.45 <= d.S <= 0.55 for d in ds), len(ds)
    (True, 3)
    """
    base = _base_design(base)
    if not isinstance(tolerances, Mapping) or not tolerances:
        raise ParameterError("tolerances", tolerances, "a non-empty dict parameter -> tolerance")
    _check_names(tolerances, "tolerances")
    n = check_int("n", n, 1)
    check_sweep_size(n, max_items, "n", change="a smaller n (--montecarlo N)")
    if seed is not None:
        seed = check_int("seed", seed, 0)
    if not isinstance(distribution, str) or distribution not in ("uniform", "normal"):
        raise ParameterError("distribution", distribution, "'uniform' or 'normal'")
    truncate = check_positive("truncate", truncate)
    half = {}
    for name, tol in tolerances.items():
        tol = check_finite(f"tolerance of {name}", tol)
        if tol < 0:
            raise ParameterError(f"tolerance of {name}", tol, ">= 0")
        width = tol if distribution == "uniform" else truncate * tol
        nominal = getattr(base, name)
        lo, hi = nominal - width, nominal + width
        if lo < 0 or (name == "xi" and (lo <= 0 or hi >= 1)):
            dom = "(0, 1)" if name == "xi" else ">= 0"
            raise ParameterError(f"tolerance of {name}", tol,
                                 f"a range [{lo:g}, {hi:g}] inside {name}'s domain {dom}",
                                 f"nominal {name}={nominal:g}")
        half[name] = tol
    rng = np.random.default_rng(seed)
    draws = {}
    for name in DESIGN_FIELDS:  # fixed order: the same seed gives the same designs
        if name not in half:
            continue
        if distribution == "uniform":
            z = rng.uniform(-1.0, 1.0, size=n)
        else:
            z = rng.standard_normal(size=n)
            bad = np.abs(z) > truncate
            while bad.any():
                z[bad] = rng.standard_normal(size=int(bad.sum()))
                bad = np.abs(z) > truncate
        draws[name] = getattr(base, name) + half[name] * z
    return [base.replace(**{k: float(v[i]) for k, v in draws.items()}) for i in range(n)]


# ------------------------------------------------------------------------- results


@dataclass(frozen=True)
class SweepFailure:
    """An item whose task raised one of the recorded exception types.

    Attributes
    ----------
    index : int
        Position in the sweep's designs.
    design : Design
    error : str
        Exception class name (``"ConvergenceError"``).
    message : str
        The exception's message.
    """

    index: int
    design: Design
    error: str
    message: str

    def as_dict(self) -> dict:
        return {"index": self.index, "design": self.design.as_dict(), "error": self.error,
                "message": self.message}


@dataclass(frozen=True)
class SweepResult:
    """Outcome of :func:`sweep`.

    Attributes
    ----------
    designs : tuple of Design
        The swept designs, in order.
    values : tuple of (dict or None)
        ``values[i]`` is the task's result ``{name: float}`` for ``designs[i]``,
        or None where it failed (see ``failures``) or, for :func:`read_sweep`
        of an unfinished log, was not computed.
    failures : tuple of SweepFailure
        Items whose task raised a recorded exception, by index.
    provenance : dict
        Task name and parameters, executor, workers, the log path, counts
        (``n``, ``resumed``, ``computed``, ``failed``), start/finish times, wall
        time [s] and versions.
    """

    designs: tuple[Design, ...]
    values: tuple[dict | None, ...]
    failures: tuple[SweepFailure, ...]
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

    def array(self, key: str) -> np.ndarray:
        """One value across the designs as a float array (NaN where missing or failed).

        ``key`` may also be a design parameter (``"S"``, ``"xi"``...).
        """
        if key in DESIGN_FIELDS:
            return np.array([getattr(d, key) for d in self.designs], dtype=float)
        if key not in self.keys:
            raise ParameterError("key", key, "one of " + ", ".join([*self.keys, *DESIGN_FIELDS]))
        return np.array([math.nan if v is None else v.get(key, math.nan) for v in self.values],
                        dtype=float)

    def table(self) -> np.ndarray:
        """A structured array: ``index``, the design parameters, ``ok`` and every value."""
        names = ["index", *DESIGN_FIELDS, "ok", *self.keys]
        dtype = [("index", "i8"), *[(k, "f8") for k in DESIGN_FIELDS], ("ok", "?"),
                 *[(k, "f8") for k in self.keys]]
        out = np.zeros(len(self.designs), dtype=dtype)
        out["index"] = np.arange(len(self.designs))
        out["ok"] = self.ok
        for k in names[1:]:
            if k != "ok":
                out[k] = self.array(k)
        return out

    def as_dict(self) -> dict:
        """JSON-friendly form (written by ``cranksynth sweep --json``)."""
        return {"designs": [d.as_dict() for d in self.designs], "values": list(self.values),
                "failures": [f.as_dict() for f in self.failures], "provenance": self.provenance}


# ---------------------------------------------------------------------- the log file


def _compact(obj: Any, lenient: bool = False) -> str:
    def default(o: Any) -> Any:
        try:
            return files.to_jsonable(o)
        except TypeError:
            if lenient:  # identities only: anything without a JSON form by its repr
                return repr(o)
            raise

    return json.dumps(obj, default=default, separators=(",", ":"), allow_nan=True)


class _Log:
    """The JSON-lines sweep log: a header line, then one line per finished item."""

    def __init__(self, path: Path, task: Task, designs: Sequence[Design]) -> None:
        self.path = path
        self.fh = None
        self.done: dict[int, dict] = {}
        header = {"cranksynth_sweep": LOG_FORMAT, "task": task.identity, "n": len(designs),
                  "created": _now()}
        if path.is_dir():
            raise ParameterError("out", str(path), "a sweep-log file (.jsonl), not a directory")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fh = open(path, "a+b")  # noqa: SIM115 -- kept open for the whole sweep
        except OSError as exc:
            raise ParameterError("out", str(path), "a sweep-log file that can be created",
                                 exc.strerror or str(exc)) from None
        try:
            _lock(fh, path)
            fh.seek(0)
            data = fh.read()
            good = self._parse(data, task, designs)
            if good == 0 and data:
                # no complete header line: not a sweep log (a user's file without a
                # newline, say), and never truncated
                raise ParameterError("out", str(path), "a cranksynth sweep log or a new file",
                                     "it has content but no sweep-log header line")
            if good < len(data):
                fh.truncate(good)  # drop a line cut short by an interrupted run
            fh.seek(0, os.SEEK_END)
            if good == 0:
                fh.write((_compact(header) + "\n").encode())
                fh.flush()
        except BaseException:
            fh.close()
            raise
        self.fh = fh

    def _parse(self, data: bytes, task: Task, designs: Sequence[Design]) -> int:
        """Read existing records; return the byte length of the complete, valid prefix."""
        name = str(self.path)
        pos = 0
        lines = data.split(b"\n")
        for lineno, raw in enumerate(lines, start=1):
            last = lineno == len(lines)
            if last:  # no newline after it: empty, or cut short by a kill
                break
            try:
                rec = json.loads(raw)
            except ValueError:
                if lineno == len(lines) - 1 and not raw.strip():
                    break
                raise ParameterError("out", name, "a cranksynth sweep log",
                                     f"line {lineno} is not valid JSON") from None
            if lineno == 1:
                if not isinstance(rec, dict) or rec.get("cranksynth_sweep") != LOG_FORMAT:
                    raise ParameterError("out", name, "a cranksynth sweep log (format "
                                         f"{LOG_FORMAT}) or a new file", "its first line is no header")
                if rec.get("task") != task.identity:
                    raise ParameterError("out", name, f"a log of task {task.name!r} with these "
                                         "parameters", _task_diff(rec.get("task"), task.identity)
                                         + "; use another file for another task")
            else:
                self._check_record(rec, lineno, designs)
            pos += len(raw) + 1
        return pos

    def _check_record(self, rec: Any, lineno: int, designs: Sequence[Design]) -> None:
        name = str(self.path)
        try:
            i = int(rec["index"])
            stored = Design(**rec["design"])
            if ("values" in rec) == ("error" in rec):
                raise KeyError("values/error")
        except (KeyError, TypeError, ValueError) as exc:
            raise ParameterError("out", name, "a cranksynth sweep log",
                                 f"line {lineno} is not an item record ({exc})") from None
        if not 0 <= i < len(designs) or stored != designs[i]:
            mine = designs[i].as_dict() if 0 <= i < len(designs) else "no such item"
            raise ParameterError("out", name, "a log of the same designs",
                                 f"item {i} (line {lineno}) was {rec['design']} there, but is "
                                 f"{mine} now; use another file for other designs")
        self.done.setdefault(i, rec)

    def append(self, rec: dict) -> None:
        # One write of a whole line, flushed: a kill leaves at most one partial
        # last line, which the next run discards.
        self.fh.write((_compact(rec) + "\n").encode())
        self.fh.flush()

    def close(self) -> None:
        if self.fh is not None:
            with contextlib.suppress(OSError):
                self.fh.flush()
                os.fsync(self.fh.fileno())
            self.fh.close()
            self.fh = None


def _task_diff(stored: Any, now: dict) -> str:
    if not isinstance(stored, dict) or stored.get("name") != now["name"]:
        name = stored.get("name") if isinstance(stored, dict) else stored
        return f"it was written by task {name!r}"
    a, b = stored.get("params") or {}, now["params"]
    diff = [f"{k}={a.get(k)!r} there, {b.get(k)!r} now" for k in sorted(set(a) | set(b))
            if a.get(k) != b.get(k)]
    return "it has " + ", ".join(diff)


def _lock(fh: Any, path: Path) -> None:
    try:
        import fcntl
    except ImportError:  # not POSIX: no protection against two writers
        return
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        raise ParameterError("out", str(path), "a log no other running sweep is writing") from None


def read_sweep(path: str | os.PathLike) -> SweepResult:
    """Read a sweep log (finished or not) without computing anything.

    Parameters
    ----------
    path : str or path
        A ``.jsonl`` file written by :func:`sweep` (``out=``).

    Returns
    -------
    SweepResult
        Only the items recorded so far, in index order; their indices in the
        full sweep are ``provenance["indices"]``.

    Raises
    ------
    ParameterError
        If the file is missing or is not a sweep log.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ParameterError("path", str(path), "an existing sweep log") from None
    lines = data.split(b"\n")[:-1]  # the part after the last newline is incomplete
    recs = []
    header = None
    for lineno, raw in enumerate(lines, start=1):
        try:
            rec = json.loads(raw)
        except ValueError:
            raise ParameterError("path", str(path), "a cranksynth sweep log",
                                 f"line {lineno} is not valid JSON") from None
        if lineno == 1:
            header = rec
        else:
            recs.append(rec)
    if not isinstance(header, dict) or header.get("cranksynth_sweep") != LOG_FORMAT:
        raise ParameterError("path", str(path), "a cranksynth sweep log", "no header line")
    by_index: dict[int, dict] = {}
    for rec in recs:
        by_index.setdefault(int(rec["index"]), rec)
    idx = sorted(by_index)
    designs = tuple(Design(**by_index[i]["design"]) for i in idx)
    values = tuple(by_index[i].get("values") for i in idx)
    failures = tuple(SweepFailure(k, designs[k], by_index[i]["error"]["type"],
                                  by_index[i]["error"]["message"])
                     for k, i in enumerate(idx) if "error" in by_index[i])
    prov = {"task": header.get("task"), "n": header.get("n"), "out": str(path),
            "created": header.get("created"), "indices": idx}
    return SweepResult(designs, values, failures, prov)


# ------------------------------------------------------------------------ executors


def _worker_init(parent_pid: int | None) -> None:
    """Initializer of local worker processes: they die with the sweep that started them.

    Ctrl-C (SIGINT reaches the whole process group) is left to the parent,
    which stops the workers and keeps the log consistent; a worker that
    handled it too would print a traceback of its own.  If the parent dies
    without stopping them (kill -9, a crash), Linux's parent-death signal
    (prctl PR_SET_PDEATHSIG) kills each worker at once; elsewhere, and
    against a parent that died before this ran, a watchdog thread polls the
    parent pid.
    """
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            PR_SET_PDEATHSIG = 1
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    ppid = os.getppid()
    if parent_pid is not None and ppid != parent_pid:
        os._exit(1)                    # the parent is already gone (we were re-parented)

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != ppid:
                os._exit(1)

    threading.Thread(target=watch, name="cranksynth-parent-watchdog", daemon=True).start()


def _run_item(task: Task, index: int, design: Design, catch: tuple[type[BaseException], ...]) -> dict:
    """Evaluate one item (runs in the worker)."""
    t0 = time.perf_counter()
    rec: dict[str, Any] = {"index": index, "design": design.as_dict()}
    try:
        rec["values"] = task(design)
    except catch as exc:
        rec["error"] = {"type": type(exc).__name__, "message": str(exc)}
    rec["elapsed_s"] = round(time.perf_counter() - t0, 6)
    rec["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return rec


class _Backend:
    """Submit items and hand back finished futures, for concurrent.futures or Dask alike."""

    def __init__(self, executor: Any, workers: int | None, mp_context: str | None) -> None:
        self.owned = None          # an executor/client we created and must close
        self.client = None
        self.kind = ""
        self.done: queue.Queue = queue.Queue()
        if isinstance(executor, str) and executor not in ("local", "serial"):
            if ":" not in executor:
                raise ParameterError("executor", executor, "'local', 'serial', a dask "
                                     "distributed.Client or a scheduler address like tcp://host:8786")
            self.client = self.owned = _dask_client(executor)
            self.kind = f"dask:{executor}"
        elif _is_dask_client(executor):
            self.client = executor
            self.kind = f"dask:{getattr(executor.scheduler, 'address', '?')}"
        elif executor is None or executor == "local":
            n = workers if workers is not None else min(2, os.cpu_count() or 1)
            ctx = multiprocessing.get_context(mp_context or "spawn")
            # a forkserver's workers are its children, not ours: only spawn/fork children
            # can check that their parent is this process
            parent = None if ctx.get_start_method() == "forkserver" else os.getpid()
            self.pool = self.owned = cf.ProcessPoolExecutor(max_workers=n, mp_context=ctx,
                                                            initializer=_worker_init, initargs=(parent,))
            self.workers = n
            self.kind = f"local processes ({ctx.get_start_method()})"
        elif isinstance(executor, cf.Executor):
            self.pool = executor
            self.kind = type(executor).__name__
        else:
            raise ParameterError("executor", executor, "None, 'local', 'serial', a "
                                 "concurrent.futures.Executor, a dask distributed.Client "
                                 "or a scheduler address")
        if self.client is not None:
            self.workers = sum(self.client.nthreads().values()) or 1
        elif not hasattr(self, "workers"):
            self.workers = getattr(executor, "_max_workers", None) or 1
        self.token = uuid.uuid4().hex[:12]

    def submit(self, fn: Callable, *args: Any) -> Any:
        if self.client is not None:
            fut = self.client.submit(fn, *args, key=f"cranksynth-sweep-{self.token}-{args[1]}",
                                     pure=False)
        else:
            fut = self.pool.submit(fn, *args)
        fut.add_done_callback(self.done.put)
        return fut

    def next_done(self) -> Any:
        while True:  # short timeouts keep Ctrl-C responsive
            with contextlib.suppress(queue.Empty):
                return self.done.get(timeout=0.2)

    def cancel(self, futures: Iterable[Any]) -> None:
        for f in futures:
            with contextlib.suppress(Exception):
                f.cancel()

    def close(self, wait: bool = True, kill: bool = False) -> None:
        """Close an executor we created.  ``kill``: stop our worker processes now
        (after Ctrl-C: an item still running would otherwise hold up the exit)."""
        if self.owned is None:
            return
        if self.client is not None:
            with contextlib.suppress(Exception):
                self.owned.close()
            return
        if kill:
            # ProcessPoolExecutor has no public way to stop running items (3.14's
            # terminate_workers); its process table is the documented-by-use way
            for proc in list(getattr(self.owned, "_processes", {}).values()):
                with contextlib.suppress(Exception):
                    proc.kill()
            with contextlib.suppress(Exception):
                self.owned.shutdown(wait=True, cancel_futures=True)
            return
        # after an error, don't wait for items still running
        self.owned.shutdown(wait=wait, cancel_futures=True)


def _is_dask_client(obj: Any) -> bool:
    mod = sys.modules.get("distributed")
    return mod is not None and isinstance(obj, mod.Client)


def _dask_client(address: str) -> Any:
    try:
        import distributed
    except ImportError:
        raise ParameterError("executor", address, "a scheduler address with dask installed",
                             "pip install 'cranksynth[dask]'") from None
    try:
        return distributed.Client(address, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise ParameterError("scheduler", address, "the address of a running dask scheduler",
                             str(exc) or type(exc).__name__) from None


# ---------------------------------------------------------------------------- sweep


@dataclass(frozen=True)
class SweepOptions:
    """How :func:`sweep` runs (options, separate from the designs and task).

    Parameters
    ----------
    workers : int, optional
        Local worker processes (``executor`` None or ``"local"``), >= 1;
        default ``min(2, cpu count)``.  Ignored by Dask (the cluster decides).
    max_pending : int, optional
        Items submitted ahead of the finished ones (>= 1); default four per
        worker (per Dask thread).  Bounds memory for very long sweeps.
    mp_context : {"spawn", "forkserver", "fork"}, optional
        Start method of local worker processes; default ``"spawn"`` (safe with
        the threads of the progress bar and Dask, the same on every OS).  Use
        ``"fork"`` to run a task defined interactively (not importable).
    catch : tuple of exception types
        Exceptions recorded as per-item failures; others stop the sweep.
    max_items : int, default MAX_ITEMS
        The largest sweep accepted (see :data:`MAX_ITEMS`).

    Local worker processes die with the sweep: after Ctrl-C the parent stops
    them, and if the parent is killed (even by SIGKILL) they exit at once
    (Linux: a parent-death signal; elsewhere within about a second).  At most
    :func:`max_workers` of them.
    """

    workers: int | None = None
    max_pending: int | None = None
    mp_context: str | None = None
    catch: tuple = (ConvergenceError,)
    max_items: int = MAX_ITEMS

    def __post_init__(self) -> None:
        if self.workers is not None:
            object.__setattr__(self, "workers", check_int("workers", self.workers, 1, max_workers()))
        if self.max_pending is not None:
            object.__setattr__(self, "max_pending", check_int("max_pending", self.max_pending, 1, 10**6))
        object.__setattr__(self, "max_items", check_int("max_items", self.max_items, 1))
        if self.mp_context is not None and (not isinstance(self.mp_context, str)
                                            or self.mp_context not in ("spawn", "forkserver", "fork")):
            raise ParameterError("mp_context", self.mp_context, "'spawn', 'forkserver' or 'fork'")
        catch = tuple(self.catch) if isinstance(self.catch, (tuple, list)) else (self.catch,)
        if not all(isinstance(c, type) and issubclass(c, BaseException) for c in catch):
            raise ParameterError("catch", self.catch, "a tuple of exception classes")
        object.__setattr__(self, "catch", catch)


def sweep(designs: Sequence[Design | Mapping], task: Any, executor: Any = None,
          out: str | os.PathLike | None = None, progress: bool = True,
          workers: int | None = None, options: SweepOptions | None = None) -> SweepResult:
    """Evaluate a task on many designs, in parallel, streaming results to ``out``.

    Parameters
    ----------
    designs : sequence of Design or dict
        The items (dicts are turned into :class:`~cranksynth.Design`).  See
        :func:`grid_designs` and :func:`tolerance_designs`.
    task : str, (str, dict), Task or callable
        A registered task name (:data:`TASKS`), with parameters as
        ``("steady_amplitude", {"omega": 0.5})`` or ``Task(name, params)``, or
        a picklable callable ``task(design) -> dict of float`` (a module-level
        function, or an instance of a module-level class).
    executor : None, "local", "serial", concurrent.futures.Executor, distributed.Client or str
        Where to run: local processes (default), this process, an executor
        you manage, a Dask client you manage, or a Dask scheduler address
        (a client is opened and closed here).
    out : path, optional
        JSON-lines log (``.jsonl``).  Finished items are appended as they
        complete; if the file exists, its items are reused, not recomputed (it
        must come from the same task and designs).
    progress : bool, default True
        Show a progress bar (rich, on stderr).
    workers : int, optional
        Shorthand for ``options=SweepOptions(workers=...)``.
    options : SweepOptions, optional

    Returns
    -------
    SweepResult
        In the order of ``designs``, whether computed now or read from ``out``.

    Raises
    ------
    ParameterError
        Bad designs, task, executor or options; ``out`` belonging to another
        sweep (task, or a design at some index, differs) or not a sweep log.
    Exception
        Whatever a task raises other than ``options.catch`` (finished items
        stay in ``out``).

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth.sweep import sweep
    >>> ds = [cs.Design(S=s, xi=0.01, mu2=0.02) for s in (0.0, 0.5)]
    >>> res = sweep(ds, ("steady_amplitude", {"omega": 0.5}), executor="serial", progress=False)
    >>> bool(res.ok.all()), len(res.values)
    (True, 2)
    """
    if options is not None and not isinstance(options, SweepOptions):
        raise ParameterError("options", options, "a SweepOptions or None")
    opts = options or SweepOptions()
    if workers is not None:
        opts = dataclasses.replace(opts, workers=workers)
    if not isinstance(progress, bool):
        raise ParameterError("progress", progress, "True or False")
    designs = _designs(designs, opts.max_items, opts.workers)
    task = _resolve_task(task)
    started, t0 = _now(), time.perf_counter()
    log = _Log(Path(out), task, designs) if out is not None else None
    records: dict[int, dict] = dict(log.done) if log else {}
    resumed = len(records)
    todo = [i for i in range(len(designs)) if i not in records]
    backend = None
    kind, nworkers = "serial", 1
    clean = interrupted = False
    try:
        with _progress(progress, len(designs), resumed, task.name) as bar:
            if todo and executor == "serial":
                for i in todo:
                    rec = _run_item(task, i, designs[i], opts.catch)
                    _finish(rec, records, log, bar)
            elif todo:
                bar.note("starting workers")
                backend = _Backend(executor, opts.workers, opts.mp_context)
                kind, nworkers = backend.kind, backend.workers
                bar.note(f"on {nworkers} {'worker' if nworkers == 1 else 'workers'}")
                _drive(backend, task, designs, todo, opts, records, log, bar)
        clean = True
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        if backend is not None:
            backend.close(wait=clean, kill=interrupted)
        if log is not None:
            log.close()
    return _result(designs, records, task, {
        "executor": kind if todo else "none (all items resumed)", "workers": nworkers,
        "out": None if out is None else str(out), "n": len(designs), "resumed": resumed,
        "computed": len(designs) - resumed, "started": started, "finished": _now(),
        "wall_time_s": time.perf_counter() - t0})


def _drive(backend: _Backend, task: Task, designs: Sequence[Design], todo: list[int],
           opts: SweepOptions, records: dict, log: _Log | None, bar: Any) -> None:
    limit = opts.max_pending or 4 * max(1, backend.workers)
    it = iter(todo)
    pending: set = set()

    def refill() -> None:
        while len(pending) < limit:
            i = next(it, None)
            if i is None:
                return
            pending.add(backend.submit(_run_item, task, i, designs[i], opts.catch))

    try:
        refill()
        while pending:
            fut = backend.next_done()
            if fut not in pending:
                continue
            pending.discard(fut)
            rec = fut.result()  # re-raises a task's unrecorded exception
            _finish(rec, records, log, bar)
            refill()
    except BaseException:
        backend.cancel(pending)
        raise


def _finish(rec: dict, records: dict, log: _Log | None, bar: Any) -> None:
    records[rec["index"]] = rec
    if log is not None:
        log.append(rec)
    bar.advance(failed="error" in rec)


def _result(designs: Sequence[Design], records: dict, task: Task, prov: dict) -> SweepResult:
    import casadi

    import cranksynth

    values, failures = [], []
    for i, d in enumerate(designs):
        rec = records[i]
        if "error" in rec:
            values.append(None)
            failures.append(SweepFailure(i, d, rec["error"]["type"], rec["error"]["message"]))
        else:
            values.append({k: float(v) for k, v in rec["values"].items()})
    prov = {"task": task.identity, **prov, "failed": len(failures),
            "versions": {"cranksynth": getattr(cranksynth, "__version__", "?"),
                         "numpy": np.__version__, "casadi": casadi.__version__,
                         "python": platform.python_version()},
            "host": socket.gethostname()}
    return SweepResult(tuple(designs), tuple(values), tuple(failures), prov)


def _designs(designs: Any, max_items: int = MAX_ITEMS, workers: int | None = None) -> list[Design]:
    if isinstance(designs, (Design, Mapping, str)) or not isinstance(designs, Iterable):
        raise ParameterError("designs", designs, "a sequence of Design (or dicts of their fields)")
    if hasattr(designs, "__len__"):
        check_sweep_size(len(designs), max_items, "designs", f"{len(designs)} designs", workers)
    out = []
    for k, d in enumerate(designs):
        if isinstance(d, Design):
            out.append(d)
        elif isinstance(d, Mapping):
            out.append(_design_from_mapping(d, f"designs[{k}]"))
        else:
            raise ParameterError(f"designs[{k}]", d, "a Design or a dict of its fields")
    if not out:
        raise ParameterError("designs", [], "a non-empty sequence")
    return out


class _Bar:
    """Progress of a sweep: a rich bar on a terminal, plain lines otherwise (a log file,
    a CI job), from the start: before the first item is done the user sees what runs."""

    def __init__(self, progress: Any, task_id: Any, name: str, total: int = 0, done: int = 0,
                 plain: bool = False) -> None:
        self.progress, self.task_id, self.name, self.failed = progress, task_id, name, 0
        self.total, self.done, self.plain = total, done, plain
        self.first = done + 1
        self.t0 = self.last = time.monotonic()
        self.extra = ""

    def _line(self, text: str) -> None:
        sys.stderr.write(text + "\n")
        sys.stderr.flush()

    def note(self, text: str) -> None:
        """Say what is happening (starting workers...) before items finish."""
        self.extra = text
        if self.progress is not None:
            self.progress.update(self.task_id, description=f"sweep {self.name} ({text})")
        elif self.plain:
            self._line(f"sweep {self.name}: {self.done}/{self.total} items, {text}")

    def advance(self, failed: bool = False) -> None:
        self.failed += bool(failed)
        self.done += 1
        if self.progress is not None:
            desc = f"sweep {self.name}" + (f" ({self.failed} failed)" if self.failed else "")
            self.progress.update(self.task_id, advance=1, description=desc)
        elif self.plain:
            now = time.monotonic()
            # the first item, then every 5 s or 10 % (whichever comes first), and the last
            step = max(1, self.total // 10)
            if self.done in (self.first, self.total) or now - self.last >= 5.0 or self.done % step == 0:
                self.last = now
                self._line(f"sweep {self.name}: {self.done}/{self.total} items"
                           + (f" ({self.failed} failed)" if self.failed else "")
                           + f", {now - self.t0:.1f} s")


@contextlib.contextmanager
def _progress(enabled: bool, total: int, done: int, name: str):
    if not enabled:
        yield _Bar(None, None, name, total, done)
        return
    if not sys.stderr.isatty():
        bar = _Bar(None, None, name, total, done, plain=True)
        bar._line(f"sweep {name}: {total} items" + (f", {done} resumed from the log" if done else ""))
        yield bar
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    prog = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), TimeRemainingColumn(), console=Console(stderr=True))
    with prog:
        tid = prog.add_task(f"sweep {name}", total=total, completed=done)
        yield _Bar(prog, tid, name, total, done)


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
