"""Natural-parameter continuation: periodic orbits along a grid of one parameter.

Each grid value is solved by :func:`~cranksynth.core.collocation.periodic_orbit`
(the corrector) from a predicted orbit: the previous solution, or the secant of the
last two.  Where the corrector fails, the step towards the grid value is halved (a
bounded number of times) and the intermediate values serve as stepping stones.  It is
the algorithm of a warm-started run-up: simple and cheap where the orbit depends
smoothly on the parameter, unable to pass a fold (there the corrector fails and the
result says at which value and why).  Pseudo-arclength continuation
(:func:`~cranksynth.core.continuation.engine.follow`) follows a branch through folds.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from cranksynth._util.fields import strict_fields
from cranksynth.core.collocation import CollocationOptions, OrbitStart, PeriodicOrbit, periodic_orbit
from cranksynth.errors import ConvergenceError, ParameterError, check_int

#: Predictors of :class:`NaturalOptions`.
PREDICTORS = ("previous", "secant")

#: Most halvings of one step :class:`NaturalOptions` may allow (a step of 2^-30 of the grid spacing).
MAX_HALVINGS = 30

#: Most corrector solves one run may be allowed.
MAX_SOLVES = 200_000


class NaturalStop(enum.StrEnum):
    """Why a natural-parameter run ended (a stable machine-readable string)."""

    COMPLETE = "complete"
    """Every grid value has an orbit."""
    FAILED = "failed"
    """The corrector failed at ``NaturalFailure.value`` after the allowed halvings."""
    MAX_SOLVES = "max_solves"
    """The bound on corrector solves (``NaturalOptions.max_solves``) was reached."""


@strict_fields
@dataclass(frozen=True)
class NaturalOptions:
    """How a natural-parameter run steps along its grid.

    Parameters
    ----------
    predictor : {"previous", "secant"}
        The start of each corrector solve: the previous orbit as it is (the
        default), or the linear extrapolation of the last two orbits' mesh
        states and stages to the new value (the secant; it needs one fixed
        mesh, ``collocation.ntst`` given, so that the two orbits' states
        correspond point by point).  The first value starts from the run's
        ``guess`` (or cold), the second from the first orbit.
    max_halvings : int
        Halvings of the step towards one grid value after corrector failures,
        0 .. 30 (0, the default: the first failure ends the run).
    max_solves : int
        Corrector solves of the whole run, stepping stones and failures
        included, 1 .. 200000 (the run then stops with
        ``NaturalStop.MAX_SOLVES``).
    collocation : CollocationOptions or None
        The corrector's options; None (default) is ``periodic_orbit``'s default.
    """

    predictor: str = "previous"
    max_halvings: int = 0
    max_solves: int = 10_000
    collocation: CollocationOptions | None = None

    def __post_init__(self) -> None:
        if self.predictor not in PREDICTORS:
            raise ParameterError("predictor", self.predictor, f"one of {PREDICTORS}")
        for name, lo, hi in (("max_halvings", 0, MAX_HALVINGS), ("max_solves", 1, MAX_SOLVES)):
            object.__setattr__(self, name, check_int(name, getattr(self, name), lo, hi))
        if self.collocation is not None and not isinstance(self.collocation, CollocationOptions):
            raise ParameterError("collocation", type(self.collocation).__name__,
                                 "None or a CollocationOptions")
        if self.predictor == "secant" and (self.collocation is None or self.collocation.ntst is None):
            raise ParameterError("collocation", "no fixed mesh (ntst None)",
                                 "a CollocationOptions with ntst given for the secant predictor")


@dataclass(frozen=True)
class NaturalFailure:
    """Where and why a natural-parameter run stopped short of its grid.

    Attributes
    ----------
    reason : NaturalStop
        FAILED (the corrector) or MAX_SOLVES (the bound on solves).
    value : float
        The parameter value of the last corrector solve that failed (a
        stepping stone after halvings).
    target : float
        The grid value the run was heading for.
    reached : float or None
        The last value with an orbit (None: the first grid value failed).
    halvings : int
        Halvings of the step towards ``target`` when the run stopped.
    message : str
        The corrector's error message (or the bound that was reached).
    error : ConvergenceError
        The corrector's exception (:meth:`NaturalBranch.require` raises it again).
    """

    reason: NaturalStop
    value: float
    target: float
    reached: float | None
    halvings: int
    message: str
    error: ConvergenceError = field(repr=False, compare=False)


@dataclass(frozen=True)
class NaturalBranch:
    """The orbits of a natural-parameter run at the grid values it reached.

    Attributes
    ----------
    parameter : str
        The stepped parameter ("omega" or a parameter of the configured system).
    grid : ndarray
        The requested values, in order.
    values : ndarray
        The grid values that have an orbit: a prefix of ``grid``.
    orbits : tuple of PeriodicOrbit
        One per entry of ``values``.
    status : NaturalStop
    failure : NaturalFailure or None
        Where the run stopped (None when ``status`` is COMPLETE).
    solves : int
        Corrector solves, stepping stones and failures included.
    halvings : int
        Step halvings over the run.
    options : NaturalOptions
    """

    parameter: str
    grid: np.ndarray
    values: np.ndarray
    orbits: tuple
    status: NaturalStop
    failure: NaturalFailure | None
    solves: int
    halvings: int
    options: NaturalOptions = field(repr=False)

    def __len__(self) -> int:
        return len(self.orbits)

    @property
    def complete(self) -> bool:
        """Every grid value has an orbit."""
        return self.status is NaturalStop.COMPLETE

    @property
    def ok(self) -> bool:
        """The run reached the end of its grid (``complete``)."""
        return self.complete

    @property
    def message(self) -> str:
        """One line: how many grid values have an orbit and, if the run stopped, where and why."""
        done = f"{len(self.values)} of {len(self.grid)} values of {self.parameter}"
        if self.failure is None:
            return f"complete: {done}, {self.solves} solves"
        f = self.failure
        at = "before the first value" if f.reached is None else f"after {f.reached:.6g}"
        return (f"{f.reason.value}: {done}, stopped {at} heading for {f.target:.6g} "
                f"(last solve at {f.value:.6g}, {f.halvings} halvings): {f.message}")

    @property
    def amplitude(self) -> np.ndarray:
        """max |y| of the primary output per orbit (the orbits' refined ``amplitude``)."""
        return np.array([o.amplitude for o in self.orbits], float)

    @property
    def stable(self) -> np.ndarray:
        """Stability per orbit."""
        return np.array([o.stable for o in self.orbits], bool)

    @property
    def restarts(self) -> np.ndarray:
        """Indices of the orbits after the first that ``periodic_orbit`` reached from a cold
        start, not from the predicted orbit (``PeriodicOrbit.start``): where the predicted
        orbit failed, past a fold, the run may have landed on another branch."""
        return np.array([i for i, o in enumerate(self.orbits) if i and o.start not in
                         (OrbitStart.GUESS, OrbitStart.NONE)], int)

    def require(self) -> tuple:
        """The orbits of every grid value.

        Raises
        ------
        ConvergenceError
            The run did not reach the end of its grid: the corrector's own error
            where it failed, or one naming the bound on solves.
        """
        if self.failure is not None:
            raise self.failure.error
        return self.orbits


def _secant(prev: PeriodicOrbit, last: PeriodicOrbit, p0: float, p1: float, p2: float) -> PeriodicOrbit:
    """``last`` with its mesh states and stages moved along the secant from ``prev``
    (at p0) through ``last`` (at p1) to p2: the predicted orbit the corrector starts from."""
    if last.mesh_x.shape != prev.mesh_x.shape or not np.array_equal(last.mesh_h, prev.mesh_h):
        # NaturalOptions refuses the secant without a fixed mesh, so the meshes agree
        raise ParameterError("collocation", "orbits on different meshes", "one fixed mesh (ntst given)")
    f = (p2 - p1) / (p1 - p0)
    return replace(last, mesh_x=last.mesh_x + f * (last.mesh_x - prev.mesh_x),
                   stages=last.stages + f * (last.stages - prev.stages))


def _grid(values: Sequence[float] | np.ndarray, predictor: str) -> np.ndarray:
    try:
        g = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ParameterError("values", values, "a sequence of finite parameter values") from None
    if g.size == 0 or g.size > MAX_SOLVES or not np.all(np.isfinite(g)):
        raise ParameterError("values", values, f"1 .. {MAX_SOLVES} finite parameter values")
    if predictor == "secant" and g.size > 1 and np.any(np.diff(g) == 0):
        raise ParameterError("values", values, "distinct successive values for the secant predictor")
    return g


def natural(system, values: Sequence[float] | np.ndarray, *, parameter: str = "omega",
            omega: float | None = None, guess: PeriodicOrbit | None = None,
            options: NaturalOptions | None = None, k: int | None = None,
            corrector: Callable[[float, PeriodicOrbit | None], PeriodicOrbit] | None = None
            ) -> NaturalBranch:
    """Periodic orbits along a grid of one parameter, each predicted from the ones before.

    Parameters
    ----------
    system : Design or Configured
        The configured system; for a parameter other than omega its value is
        replaced by each grid value (``system.replace``).
    values : sequence of float
        The grid, in the order it is walked (1 .. 200000 finite values; for the
        secant predictor no two successive equal); for omega each > 0.
    parameter : str
        "omega" (default) or a parameter of the system.
    omega : float or None
        The forcing frequency when ``parameter`` is not omega (required then,
        refused for omega).
    guess : PeriodicOrbit or None
        The start of the first solve (None: ``periodic_orbit``'s cold starts).
    options : NaturalOptions or None
        Predictor, halvings, the bound on solves, the corrector's options.
    k : int or None
        Period multiple of the orbits (``periodic_orbit``'s ``k``).
    corrector : callable or None
        ``corrector(value, guess) -> PeriodicOrbit`` in place of
        ``periodic_orbit`` (a cache of orbits); it raises ConvergenceError on
        failure.  ``k`` and ``options.collocation`` are then the corrector's
        business.

    Returns
    -------
    NaturalBranch
        The orbits at the grid values reached, and why the run ended.

    Raises
    ------
    ParameterError
        Bad grid, parameter, omega or options (the corrector's own refusals of
        a value propagate: a bad value is not a convergence failure).
    """
    opts = options if options is not None else NaturalOptions()
    if not isinstance(opts, NaturalOptions):
        raise ParameterError("options", type(opts).__name__, "None or a NaturalOptions")
    grid = _grid(values, opts.predictor)
    solve = corrector if corrector is not None else _corrector(system, parameter, omega, opts, k)
    values_done: list[float] = []
    orbits: list[PeriodicOrbit] = []
    counts = {"solves": 0, "halvings": 0}
    failure, status = None, NaturalStop.COMPLETE
    for target in grid:
        failure = _reach(solve, float(target), values_done, orbits, guess, opts, counts)
        if failure is not None:
            status = failure.reason
            break
        values_done.append(float(target))
    return NaturalBranch(parameter, grid, np.array(values_done, float), tuple(orbits), status, failure,
                         counts["solves"], counts["halvings"], opts)


def _corrector(system, parameter: str, omega: float | None, opts: NaturalOptions, k: int | None):
    """``periodic_orbit`` at a value of the parameter from a guess."""
    col = opts.collocation
    if parameter == "omega":
        if omega is not None:
            raise ParameterError("omega", omega, "None when the stepped parameter is omega")
        return lambda v, g: periodic_orbit(system, v, guess=g, options=col, k=k)
    names = tuple(system.model.parameter_names)
    if parameter not in names[:-1]:
        raise ParameterError("parameter", parameter, f"one of {names}")
    if omega is None:
        raise ParameterError("omega", omega, f"a forcing frequency > 0 when {parameter} is stepped")
    return lambda v, g: periodic_orbit(system.replace(**{parameter: v}), omega, guess=g, options=col, k=k)


def _reach(solve, target: float, values: list, orbits: list, guess, opts: NaturalOptions,
           counts: dict) -> NaturalFailure | None:
    """Solve at ``target`` from the last orbit, halving the step on failure; append the
    orbit to ``orbits`` (the stepping stones are not kept) or return the failure."""
    if not orbits:
        base, start = None, guess
        stones: list[tuple[float, PeriodicOrbit]] = []
    else:
        base, start = values[-1], orbits[-1]
        stones = [(values[-2], orbits[-2])] if len(orbits) > 1 else []
    # the stepping stones are base + t (target - base) with t = m / 2^j: exact in binary
    t, h, halvings = 0.0, 1.0, 0
    cur_val, cur_orb = base, start
    while True:
        if counts["solves"] >= opts.max_solves:
            msg = f"the bound of {opts.max_solves} corrector solves was reached before {target:g}"
            return NaturalFailure(NaturalStop.MAX_SOLVES, target, target, cur_val, halvings, msg,
                                  ConvergenceError(msg))
        t_next = min(t + h, 1.0)
        value = target if t_next == 1.0 or base is None else base + t_next * (target - base)
        pred = cur_orb
        if opts.predictor == "secant" and stones and cur_orb is not None:
            pred = _secant(stones[-1][1], cur_orb, stones[-1][0], cur_val, value)
        counts["solves"] += 1
        try:
            orb = solve(value, pred)
        except ConvergenceError as exc:
            if base is None or halvings >= opts.max_halvings:
                return NaturalFailure(NaturalStop.FAILED, value, target, cur_val, halvings, str(exc), exc)
            halvings += 1
            counts["halvings"] += 1
            h /= 2.0
            continue
        if t_next == 1.0 or base is None:
            orbits.append(orb)
            return None
        stones.append((cur_val, cur_orb))
        t, cur_val, cur_orb = t_next, value, orb
