"""Sweep tasks: the open registry and the built-in tasks.

A task evaluates one configured system to a dict of floats.  A registered
task may also evaluate a whole *chunk* of designs in one call (``batch``):
the ``orbit`` task follows a grid line with warm starts, the tolerance
study's task starts every sample from the nominal design's orbits.  Workers
get one call per chunk, so the per-design cost is the solver's.

Tasks are named in :data:`TASKS`; :func:`register_task` adds one.  Built in:
``steady_amplitude`` (time integration), ``orbit`` (collocation and
Floquet) and ``instability_width`` (the principal parametric interval);
:mod:`cranksynth.analysis.sweep.quantities` registers ``tolerance_quantities``.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cranksynth._util.fields import strict_fields
from cranksynth.analysis.sweep.designs import design_parameters
from cranksynth.analysis.sweep.log import compact
from cranksynth.analysis.sweep.steady import steady_amplitude, validate_steady
from cranksynth.core.collocation import CollocationOptions, periodic_orbit
from cranksynth.core.continuation import IntervalStatus, instability_width
from cranksynth.errors import ParameterError, check_int, check_omega

__all__ = ["REQUIRED", "TASKS", "Task", "TaskSpec", "available_tasks", "instability_width_task",
           "on_grid_line", "orbit_batch", "orbit_task", "orbit_values", "register_task",
           "registry_state", "resolve_task", "task_label"]


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


#: Marker for a task parameter without a default (use in ``defaults``).
REQUIRED: Any = _Required()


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
    batch : callable or None
        ``batch(designs, catch, **params) -> list of outcomes``, one per
        design in order, each ``{"values": {name: float}}`` or ``{"error":
        {"type": ..., "message": ...}}`` with ``"elapsed_s"`` (wall) and
        optionally ``"cpu_s"`` (this process's CPU time): evaluates a
        chunk in one call (exceptions of the types ``catch`` become error
        outcomes, any other propagates).  None: ``func`` item by item.
    chained : bool
        Whether a batch's outcome for one design depends on the designs before
        it in the chunk (warm starts).  A resumed sweep then recomputes a
        partly recorded chunk from its start (recording only what is missing),
        so its numbers are those of an uninterrupted run.
    """

    name: str
    func: Callable[..., Mapping[str, float]]
    defaults: dict = field(default_factory=dict)
    validate: Callable[[dict], dict] | None = None
    doc: str = ""
    batch: Callable[..., list] | None = None
    chained: bool = False


#: The open task registry: name -> :class:`TaskSpec`.  Add to it with :func:`register_task`.
TASKS: dict[str, TaskSpec] = {}


def register_task(name: str, func: Callable[..., Mapping[str, float]], *,
                  defaults: Mapping[str, Any] | None = None,
                  validate: Callable[[dict], dict] | None = None, doc: str = "",
                  batch: Callable[..., list] | None = None, chained: bool | None = None,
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
    batch : callable, optional
        ``batch(designs, catch, **params)``, see :class:`TaskSpec`.
    chained : bool, optional
        See :class:`TaskSpec`; default True when ``batch`` is given.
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
    if batch is not None and not callable(batch):
        raise ParameterError("batch", batch, "a callable batch(designs, catch, **params) or None")
    spec = TaskSpec(name, func, dict(defaults or {}), validate, doc, batch,
                    bool(batch is not None if chained is None else chained))
    TASKS[name] = spec
    return spec


def registry_state() -> tuple:
    """What of the registry a forked worker holds: (name, registration id) pairs.

    Local workers kept from an earlier sweep are forks of this process as it
    was then; they serve a new sweep only while this is unchanged (a task
    registered or replaced since would be missing or stale there).
    """
    return tuple((name, id(spec)) for name, spec in TASKS.items())


def available_tasks() -> dict[str, str]:
    """Registered task names and their one-line descriptions."""
    return {name: spec.doc for name, spec in sorted(TASKS.items())}


def _floats(name: str, out: Any) -> dict[str, float]:
    if not isinstance(out, Mapping):
        raise TypeError(f"task {name!r} returned {type(out).__name__}, expected a dict of floats")
    vals = {}
    for key, val in out.items():
        try:
            vals[str(key)] = float(val)
        except (TypeError, ValueError):
            raise TypeError(f"task {name!r} returned {key}={val!r}, expected a float") from None
    return vals


@strict_fields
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
    >>> from cranksynth.analysis.sweep import Task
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
        for key in params:
            if key not in spec.defaults:
                raise ParameterError(key, params[key],
                                     f"a parameter of task {self.name!r}: " + ", ".join(spec.defaults))
        merged = {k: params.get(k, v) for k, v in spec.defaults.items()}
        for key, val in merged.items():
            if val is REQUIRED:
                raise ParameterError(key, None, f"a value (required by task {self.name!r})")
        if spec.validate is not None:
            merged = dict(spec.validate(merged))
        object.__setattr__(self, "params", merged)
        object.__setattr__(self, "func", spec.func)

    @property
    def spec(self) -> TaskSpec | None:
        """The registration this task runs (None for an ad-hoc callable)."""
        spec = TASKS.get(self.name)
        return spec if spec is not None and spec.func is self.func else None

    @property
    def chained(self) -> bool:
        """Whether outcomes depend on the designs before them in a chunk (see TaskSpec)."""
        spec = self.spec
        return bool(spec is not None and spec.batch is not None and spec.chained)

    @property
    def identity(self) -> dict:
        """JSON form that identifies the task in a sweep log (name and parameters).

        For an ad-hoc callable the parameters are its configuration: the
        fields of a dataclass instance that take part in equality
        (``field(compare=False)`` leaves one out), or a ``functools.partial``'s
        arguments.  Resuming a log checks this, so a changed configuration is
        not mistaken for the one that wrote the log.
        """
        params = dict(self.params)
        if self.spec is None:
            params.update(_callable_config(self.func))
        return json.loads(compact({"name": self.name, "params": params}, lenient=True))

    def __call__(self, design: Any) -> dict[str, float]:
        """Evaluate on one design; the result is checked to be a dict of floats."""
        return _floats(self.name, self.func(design, **self.params))

    def run(self, designs: Sequence[Any], catch: tuple[type[BaseException], ...]) -> list[dict]:
        """Evaluate a chunk: one outcome per design (see :class:`TaskSpec`), in order.

        Exceptions of the types ``catch`` are outcomes; any other propagates.
        """
        spec = self.spec
        if spec is not None and spec.batch is not None:
            outs = spec.batch(list(designs), catch, **self.params)
            if len(outs) != len(designs):
                raise RuntimeError(f"task {self.name!r} returned {len(outs)} outcomes for "
                                   f"{len(designs)} designs")
            for o in outs:
                if "values" in o:
                    o["values"] = _floats(self.name, o["values"])
            return outs
        outs = []
        for d in designs:
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                out: dict[str, Any] = {"values": self(d)}
            except catch as exc:
                out = {"error": error_record(exc)}
            out["elapsed_s"] = round(time.perf_counter() - t0, 6)
            out["cpu_s"] = round(time.process_time() - c0, 6)
            outs.append(out)
        return outs


def error_record(exc: BaseException) -> dict:
    """The log's form of a recorded per-item failure."""
    return {"type": type(exc).__name__, "message": str(exc)}


def _callable_config(func: Any) -> dict:
    if isinstance(func, functools.partial):
        return {"func": task_label(func.func), "args": list(func.args), "keywords": dict(func.keywords),
                "config": _callable_config(func.func)}
    if dataclasses.is_dataclass(func) and not isinstance(func, type):
        return {f.name: getattr(func, f.name) for f in dataclasses.fields(func) if f.compare}
    return {}


def task_label(func: Any) -> str:
    """``module.qualname`` of a callable (a partial's function; an instance's class)."""
    if isinstance(func, functools.partial):
        return task_label(func.func)
    qual = getattr(func, "__qualname__", None) or type(func).__qualname__
    return f"{getattr(func, '__module__', None) or type(func).__module__}.{qual}"


def resolve_task(task: Any) -> Task:
    """A :class:`Task` from a name, ``(name, params)``, a Task or a callable."""
    if isinstance(task, Task):
        return task
    if isinstance(task, str):
        return Task(task)
    if isinstance(task, tuple) and len(task) == 2 and isinstance(task[0], str):
        if not isinstance(task[1], Mapping):
            raise ParameterError("task", task, "(name, {parameter: value})")
        return Task(task[0], dict(task[1]))
    if callable(task):
        return Task(task_label(task), {}, func=task)
    raise ParameterError("task", task, "a task name, (name, params), a Task or a callable")


# ------------------------------------------------------------------ steady amplitude

register_task(
    "steady_amplitude", steady_amplitude,
    defaults={"omega": REQUIRED, "v0": 0.0, "vdot0": 0.0, "rtol": 1e-6, "max_periods": 2000,
              "max_multiple": 3, "samples_per_period": 128, "v_max": 1.0},
    validate=validate_steady,
    doc="max |v| of the steady state reached by time integration at omega "
        "(amplitude, period_multiple, periods, residual)")


# ----------------------------------------------------------------------------- orbit


def orbit_values(orb, refine: bool = False) -> dict[str, float]:
    """The ``orbit`` task's values of a periodic orbit.

    ``amplitude`` is max |y| on the collocation polynomial
    (``orb.amplitude_fast``; relative error about 1e-8 on the default mesh)
    or, with ``refine``, the refined ``orb.amplitude`` (several ms more);
    the harmonics are the orbit's own (``orb.harmonics(3)``, in the model's
    collocation scheme).
    """
    amp = orb.amplitude if refine else orb.amplitude_fast
    h = orb.harmonics(3)[0]
    mults = np.abs(np.asarray(orb.multipliers))
    return {"amplitude": float(amp), "harmonic1": float(h[1]), "harmonic2": float(h[2]),
            "harmonic3": float(h[3]), "max_multiplier": float(mults.max()) if mults.size else math.nan,
            "stable": float(bool(orb.stable))}


def on_grid_line(a: Any, b: Any) -> bool:
    """Whether two designs of one model differ in at most one design parameter (are
    neighbours along a grid line: a warm start from one to the other is continuation)."""
    if a is None or a.model is not b.model:
        return False
    return sum(a.value(p) != b.value(p) for p in design_parameters(a)) <= 1


def orbit_task(design: Any, omega: float, k: int | None = None, options: Mapping[str, Any] | None = None,
               refine: bool = False) -> dict[str, float]:
    """Periodic orbit at omega by collocation (the ``"orbit"`` task), one design.

    Parameters
    ----------
    design : Design or configured system
    omega : float
        Forcing frequency (the rod's frequency ratio Omega), > 0.
    k : int, optional
        Period multiple (see :func:`cranksynth.periodic_orbit`); default the model's
        (1; 2 for a four-stroke slider force).
    options : dict, optional
        Fields of :class:`cranksynth.CollocationOptions` (a dict, so that the
        sweep log can record it).
    refine : bool, default False
        Report the refined amplitude (see :func:`orbit_values`).

    Returns
    -------
    dict
        ``amplitude`` (max |y| of the primary output over the period: the
        rod's max |v|), ``harmonic1``, ``harmonic2``, ``harmonic3`` (amplitudes
        2|c_k| of the k-th harmonic of omega / k), ``max_multiplier`` (largest
        Floquet multiplier modulus) and ``stable`` (1.0 or 0.0).

    Raises
    ------
    ConvergenceError
        When Newton fails from every start (recorded per item by a sweep).
    """
    opts = CollocationOptions(**options) if options else None
    return orbit_values(periodic_orbit(design, omega=omega, options=opts, k=k), refine)


def orbit_batch(designs: Sequence[Any], catch: tuple, omega: float, k: int | None = None,
                options: Mapping[str, Any] | None = None, refine: bool = False) -> list[dict]:
    """The ``orbit`` task on a chunk: along a grid line each orbit starts from the last.

    A design that differs from the one before it in one parameter only (a
    neighbour on a grid line, :func:`on_grid_line`) starts Newton from the
    previous orbit, as a natural continuation would, and so follows the
    branch through a fold region; others start cold.  The rule depends on
    the designs alone, so every executor gives the same numbers for the same
    chunks.
    """
    # one validated options object for the chunk (periodic_orbit would build the default anew
    # for every design)
    opts = CollocationOptions(**(options or {}))
    outs: list[dict] = []
    prev = prev_design = None
    for d in designs:
        t0, c0 = time.perf_counter(), time.process_time()
        guess = prev if on_grid_line(prev_design, d) else None
        try:
            orb = periodic_orbit(d, omega=omega, guess=guess, options=opts, k=k)
            out: dict[str, Any] = {"values": orbit_values(orb, refine)}
            prev, prev_design = orb, d
        except catch as exc:
            out = {"error": error_record(exc)}
            prev = prev_design = None
        out["elapsed_s"] = round(time.perf_counter() - t0, 6)
        out["cpu_s"] = round(time.process_time() - c0, 6)
        outs.append(out)
    return outs


def _validate_orbit(p: dict) -> dict:
    p = dict(p)
    p["omega"] = check_omega(p["omega"])
    p["k"] = None if p["k"] is None else check_int("k", p["k"], 1)
    if not isinstance(p["refine"], bool):
        raise ParameterError("refine", p["refine"], "true or false")
    opts = p["options"]
    if opts is not None:
        if not isinstance(opts, Mapping):
            raise ParameterError("options", opts, "a dict of CollocationOptions fields")
        try:
            CollocationOptions(**opts)
        except ParameterError as exc:
            raise ParameterError(f"options.{exc.name}", exc.value, exc.allowed, exc.why) from None
        except TypeError as exc:
            raise ParameterError("options", dict(opts), "fields of CollocationOptions", str(exc)) from None
        p["options"] = dict(opts)
    return p


register_task("orbit", orbit_task, defaults={"omega": REQUIRED, "k": None, "options": None, "refine": False},
              validate=_validate_orbit, batch=orbit_batch,
              doc="periodic orbit at omega by collocation, warm-started along grid lines: amplitude, "
                  "harmonic1-3, max_multiplier, stable (refine=true: the refined amplitude)")


# ----------------------------------------------------------------- instability width

#: Numeric codes of :class:`~cranksynth.IntervalStatus` in the ``status`` value.
STATUS_CODES = {IntervalStatus.COMPLETE: 0.0, IntervalStatus.BOUND: 1.0,
                IntervalStatus.NO_INTERVAL: 2.0, IntervalStatus.OTHER_INSTABILITY: 3.0}


def instability_width_task(design: Any, options: Mapping[str, Any] | None = None) -> dict[str, float]:
    """The principal parametric instability interval (the ``"instability_width"`` task).

    Calls :func:`cranksynth.instability_width` with the keyword ``options``.

    Returns
    -------
    dict
        ``width``, ``pd1`` and ``pd2`` (the ends in Omega, nan where there is
        none), ``complete`` (1.0 when the width is exact) and ``status``
        (:data:`STATUS_CODES`: 0 complete, 1 bound, 2 no interval, 3 other
        instability).
    """
    iv = instability_width(design, **dict(options or {}))
    return {"width": float(iv.width), "pd1": iv.pd1.omega if iv.pd1 is not None else math.nan,
            "pd2": iv.pd2.omega if iv.pd2 is not None else math.nan,
            "complete": float(iv.complete), "status": STATUS_CODES[iv.status]}


def _validate_width(p: dict) -> dict:
    opts = p.get("options") or {}
    if not isinstance(opts, Mapping):
        raise ParameterError("options", opts, "a dict of keyword options for instability_width")
    params = [n for n in inspect.signature(instability_width).parameters if n != "design"]
    for key in opts:
        if key not in params:
            # found here, not as a TypeError in a worker that would stop the sweep
            raise ParameterError(f"options.{key}", opts[key], "a keyword of instability_width: "
                                 + ", ".join(params))
    return {"options": dict(opts)}


register_task("instability_width", instability_width_task, defaults={"options": None},
              validate=_validate_width,
              doc="principal parametric instability interval (cranksynth.instability_width): width, "
                  "pd1, pd2, complete, status")
