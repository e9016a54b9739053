"""Pseudo-arclength continuation (PALC): the one engine of cranksynth.

:func:`follow` continues any :class:`~.problems.Problem` from a corrected
start point: predictor along the tangent, corrector Newton on the problem's
equations plus the arclength condition, step control, detection of events
by sign changes of their test functions between accepted points, and their
location by an Illinois (modified regula falsi) iteration in arclength, each
iterate a corrected point (:func:`locate`).

Step control (docs/numerics.md): the step grows after an easy correction
and shrinks after a hard one, and never beyond the step at which the last
tangent turn would reach :data:`ANGLE_TARGET` of ``max_angle`` (the turn grows
with the step, as in COCO's atlas); a step is rejected and retried smaller
when the corrector fails or the tangent turns more than ``max_angle``; and
while a test function marked ``cap`` approaches zero, a step may change it by
at most ``psi_fraction`` of its value, so two close zeros (the two folds of
Table 6.1 case 2 are 1.7e-4 apart in Omega) are not stepped over.  Such a cap
shortens the step it binds only: the controller's step is kept for the steps
after the zero.

The run stops when a free parameter leaves its bounds (the last point is
corrected onto the bound), at ``max_steps``, when the corrector fails at the
smallest step, at the first special point of a ``stop_on`` kind, or when a
``monitor`` says so.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cranksynth.core.continuation.options import ContinuationOptions
from cranksynth.core.continuation.problems import Point, Problem
from cranksynth.core.continuation.result import StopReason
from cranksynth.errors import ConvergenceError

#: The step after an accepted one is at most the step at which the tangent
#: would turn by this fraction of ``max_angle`` (the turn taken proportional
#: to the step): growing into a rejection costs a whole correction.
ANGLE_TARGET = 0.8


@dataclass(frozen=True)
class Event:
    """A test function the engine watches.

    Attributes
    ----------
    key : str
        Name in ``problem.events(point)``.
    cap : bool
        Limit the step while the function approaches zero.
    bracket_tol : float
        Location stops once the arclength bracket is this small (and the
        parameter is located to ``locate_tol``).
    position : int
        Which entry of y the location precision is measured in.
    robust : bool
        On a failed location keep the better bracketing point instead of
        stopping the run.
    fn : callable, optional
        ``fn(point, reference) -> float``: a test function relative to the
        last accepted point (instead of ``problem.events``), e.g. the
        projection of a period-doubled orbit's odd part on the previous one.
    terminal : StopReason, optional
        A located zero ends the run there (the located point is the last
        point; it is not a special point).
    """

    key: str
    cap: bool = False
    bracket_tol: float = 1e-8
    position: int = -1
    robust: bool = False
    fn: Callable | None = None
    terminal: StopReason | None = None

    def value(self, problem: Problem, pt: Point, ref: Point) -> float:
        return float(self.fn(pt, ref)) if self.fn is not None else problem.events(pt)[self.key]


@dataclass
class Found:
    """A located event: its kind, the point, the location bound, its index."""

    kind: str
    point: Point
    precision: float
    index: int


@dataclass
class Run:
    """The raw result of one :func:`follow`."""

    points: list
    found: list
    reason: StopReason
    detail: str
    exit: tuple | None
    rejected: int
    wall_time: float
    extra: dict = field(default_factory=dict)


def locate(problem: Problem, a: Point, b: Point, ds: float, fa: float, fb: float, event: Event,
           opts: ContinuationOptions) -> tuple[Point, float]:
    """Illinois iteration on an event's test function along a's tangent.

    Each iterate is a corrected point at arclength s from ``a`` (the
    pseudo-arclength constraint of the step a -> b).  Returns the point and a
    bound on its error in y[event.position]: the bracket's spread plus the
    curvature term 0.5 |dy/ds(b) - dy/ds(a)| |s_b - s_a| (at a fold the
    parameter is stationary, so the spread alone would understate it).
    """
    pos = event.position
    sa, sb = 0.0, ds
    la, lb = problem.y(a)[pos], problem.y(b)[pos]
    ta, tb = a.tangent[pos], b.tangent[pos]
    side = 0
    eps = 4 * np.finfo(float).eps
    for _ in range(opts.locate_max_iter):
        s = sb - fb * (sb - sa) / (fb - fa) if fb != fa else 0.5 * (sa + sb)
        if not (min(sa, sb) < s < max(sa, sb)):
            s = 0.5 * (sa + sb)
        pt = problem.step(a, s, max_iter=12)
        pt.tangent = problem.tangent(pt, a.tangent)
        f = event.value(problem, pt, a)
        lam, tl = problem.y(pt)[pos], pt.tangent[pos]
        if f == 0.0:
            return pt, eps * max(1.0, abs(lam))
        if np.sign(f) == np.sign(fa):
            sa, fa, la, ta = s, f, lam, tl
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            sb, fb, lb, tb = s, f, lam, tl
            if side == 1:
                fa *= 0.5
            side = 1
        # never below the resolution of the value itself in floating point
        prec = max(abs(la - lb) + 0.5 * abs(tb - ta) * abs(sb - sa), eps * max(1.0, abs(lam)))
        # the value is accurate long before the point itself at a fold (it is
        # stationary there): also ask for a small arclength bracket, so the
        # returned orbit has its multiplier at +-1 to ~1e-8.
        if prec < opts.locate_tol and abs(sb - sa) < event.bracket_tol:
            return pt, prec
    raise ConvergenceError(f"{event.key} location did not converge (bracket {abs(la - lb):.1e})",
                           opts.locate_max_iter, [abs(la - lb)])


#: A real multiplier at least this large in modulus at both ends of a step, with opposite
#: signs, went through infinity: no step the controller accepts carries a multiplier of the
#: orbit from beyond this through +1, 0 and -1 (the test functions' caps see it coming).
POLE_MODULUS = 100.0


def through_pole(a: np.ndarray, b: np.ndarray) -> float | None:
    """The largest real multiplier of ``a`` (monodromy at one end of a step) if exactly one
    real multiplier of modulus at least :data:`POLE_MODULUS` changed sign between ``a`` and
    ``b`` (the other real ones and the complex ones keeping their count), else None.

    A smooth flow's monodromy is finite, so a multiplier that changes sign through
    infinity is the discretization's: one interval's collocation transfer map
    ``R(h J)`` passed a pole of the stability function (``h`` times the orbit's own
    local rates near a pole of the Gauss method, Re > 0), and ``det(M - I)`` and
    ``det(M + I)`` changed sign with it, without a zero.  (Two large real multipliers
    may also reach the negative axis through a complex pair: their count changes by two.)
    """
    def real_parts(M: np.ndarray) -> np.ndarray:
        mu = np.linalg.eigvals(M)
        return mu[np.abs(mu.imag) <= 1e-9 * np.abs(mu)].real

    ra, rb = real_parts(a), real_parts(b)
    if ra.size != rb.size or ra.size == 0:
        return None
    up = int(np.sum(ra >= POLE_MODULUS)) - int(np.sum(rb >= POLE_MODULUS))
    down = int(np.sum(rb <= -POLE_MODULUS)) - int(np.sum(ra <= -POLE_MODULUS))
    if abs(up) == 1 and up == down:
        return float(ra[np.argmax(np.abs(ra))])
    return None


def _classify(problem: Problem, key: str, cur: Point, new: Point) -> str:
    """The kind of a sign change: LP on an orbit branch is a fold when the
    parameter turns, else a branch point; the other keys are their kinds."""
    if key == "LP" and not problem.extras:
        return "LP" if np.sign(cur.tangent[problem.n]) != np.sign(new.tangent[problem.n]) else "BP"
    return key


class _Stop(Exception):
    """Ends a run: carries the reason and its sentence."""

    def __init__(self, reason: StopReason, detail: str, exit_: tuple | None = None) -> None:
        super().__init__(detail)
        self.reason, self.detail, self.exit = reason, detail, exit_


class _Follower:
    """The state of one run of :func:`follow` and its steps."""

    def __init__(self, problem: Problem, start: Point, bounds: dict, opts: ContinuationOptions,
                 events: tuple[Event, ...], detect: tuple[str, ...], stop_on: tuple[str, ...],
                 monitor, progress, accept, remesh=None) -> None:
        self.problem, self.bounds, self.opts = problem, bounds, opts
        self.remesh = remesh
        self.events, self.detect, self.stop_on = events, detect, stop_on
        self.monitor, self.progress, self.accept = monitor, progress, accept
        self.pts: list[Point] = [start]
        self.found: list[Found] = []
        self.ds = opts.ds0
        self.rejected = 0
        self.cur = start
        self.psi = problem.events(start)
        self.rates: dict[str, float] = {}
        self.approaching: dict[str, bool] = {}
        self.capped = [ev.key for ev in events if ev.cap]
        self.name0 = problem.names[0]
        self.angle = 0.0           # the tangent turn of the last attempted step [rad]

    def where(self, pt: Point, fmt: str = ".8g") -> str:
        return f"{self.name0}={pt.p[self.problem.free[0]]:{fmt}}"

    def step_cap(self) -> float:
        """The largest step: no test function that approaches zero may be stepped over."""
        cap = self.opts.ds_max
        for key, rate in self.rates.items():
            val = self.psi[key]
            # Only a small test function that is heading for zero limits the
            # step: psi_LP >= (1 - sqrt(det M))^2 for a complex pair, so large
            # values (which oscillate fast at low Omega) cannot hide a zero.
            if rate > 0 and np.isfinite(val) and abs(val) < self.opts.psi_small and self.approaching[key]:
                cap = min(cap, max(self.opts.psi_fraction * abs(val) / rate, self.opts.ds_floor))
        return cap

    def attempt(self, ds: float) -> Point | None:
        """A corrected, accepted-angle point a step ds ahead, or None (retry smaller)."""
        try:
            new = self.problem.step(self.cur, ds, prev=self.pts[-2] if len(self.pts) > 1 else None)
        except ConvergenceError:
            self.ds, self.rejected = ds * 0.5, self.rejected + 1
            if self.ds < self.opts.ds_min:
                raise _Stop(StopReason.MIN_STEP, "the corrector failed at the minimum step near "
                            + self.where(self.cur)) from None
            return None
        new.tangent = self.problem.tangent(new, self.cur.tangent)
        self.angle = angle = math.acos(min(1.0, abs(float(new.tangent @ self.cur.tangent))))
        if angle > self.opts.max_angle and ds > 4 * self.opts.ds_min:
            # the turn grows with the step: retry at the step that would turn
            # by ANGLE_TARGET of the limit (at most half, at least a quarter)
            self.ds = ds * min(0.5, max(0.25, ANGLE_TARGET * self.opts.max_angle / angle))
            self.rejected += 1
            return None
        return new

    def detect_events(self, new: Point, psi_new: dict, ds: float) -> list[Found]:
        """Located special points between cur and new; a terminal event stops the run."""
        cur, problem = self.cur, self.problem
        out: list[Found] = []
        for ev in self.events:
            if ev.fn is not None:
                a, b = ev.value(problem, cur, cur), ev.value(problem, new, cur)
            else:
                a, b = self.psi[ev.key], psi_new[ev.key]
            if not (np.isfinite(a) and np.isfinite(b)) or np.sign(a) == np.sign(b):
                continue
            if ev.key in ("LP", "PD") and not problem.extras:
                big = through_pole(cur.M, new.M)
                if big is not None:
                    raise _Stop(StopReason.UNRESOLVED,
                                f"the mesh of {problem.system.ntst} intervals does not resolve the orbit "
                                f"near {self.where(cur)}: a multiplier of its monodromy went through "
                                f"infinity ({big:.3g} to {through_pole(new.M, cur.M):.3g}; a pole of the "
                                f"collocation, not a special point)")
            kind = _classify(problem, ev.key, cur, new)
            if kind not in self.detect and ev.terminal is None:
                continue
            try:
                loc, prec = locate(problem, cur, new, ds, a, b, ev, self.opts)
            except ConvergenceError as exc:
                if not ev.robust:
                    raise _Stop(StopReason.LOCATION_FAILED,
                                f"could not locate a {kind} near {self.where(cur)}: {exc}") from None
                # keep the better of the two bracketing points rather than nothing
                loc = cur if abs(a) < abs(b) else new
                prec = abs(problem.y(new)[ev.position] - problem.y(cur)[ev.position])
            if ev.terminal is not None:
                self.found.extend(out)
                self.pts.append(loc)
                raise _Stop(ev.terminal, f"{ev.key} at {self.where(loc, '.10g')}")
            if self.accept is None or self.accept(kind, loc):
                out.append(Found(kind, loc, float(prec), len(self.pts) - 1))
        ref = cur.p[problem.free[0]]
        out.sort(key=lambda f: abs(f.point.p[problem.free[0]] - ref))
        return out

    def advance(self, new: Point, psi_new: dict, ds: float, capped: bool = False) -> Point:
        """Accept new (reached by a step ds, ``capped`` when a test function's
        cap set it below the controller's step): update the test-function rates,
        the step, the progress."""
        for key in self.capped:
            self.rates[key] = abs(psi_new[key] - self.psi[key]) / ds
            self.approaching[key] = abs(psi_new[key]) < abs(self.psi[key])
        self.pts.append(new)
        if self.progress is not None:
            self.progress(float(new.p[self.problem.free[0]]))
        self.psi = psi_new
        prev, self.cur = self.cur, new
        if len(self.pts) >= 3:
            # only the last two points are stepped from (check_bounds corrects
            # from prev): the earlier ones keep what the branch records, not
            # their linearization (megabytes per point for a large model)
            self.pts[-3] = _light(self.pts[-3])
        # step adaptation from the corrector's effort; a stiff model's first
        # iteration only relaxes its quasi-static fields onto the predicted point
        effort = new.iterations - self.problem.relaxation_iterations
        if effort >= 5:
            self.ds = max(ds * 0.6, self.opts.ds_min)
        elif capped:
            # an easy correction at a step shortened by a test function's cap
            # says nothing of the controller's own step: keep it for the steps
            # after the zero (regrowing from the cap's floor, 2e-6, took some
            # twenty steps per special point)
            pass
        elif effort <= 2:
            self.ds = min(ds * 1.6, self.opts.ds_max)
        else:
            self.ds = ds
        if self.angle > 0.0:
            by_angle = ds * ANGLE_TARGET * self.opts.max_angle / self.angle
            self.ds = max(min(self.ds, by_angle), self.opts.ds_min)
        return prev

    def check_bounds(self, prev: Point, new: Point) -> None:
        """Past a bound: correct the last point onto it and stop."""
        out = _outside(self.problem, new, self.bounds)
        if out is None:
            return
        i, bound = out
        try:
            end = self.problem.at_value(prev, i, bound)
            end.tangent = self.problem.tangent(end, prev.tangent)
            self.pts[-1] = end
            self.found = [f for f in self.found if _inside(self.problem, f.point, self.bounds)]
        except ConvergenceError:
            pass
        name = self.problem.names[i]
        raise _Stop(StopReason.LEFT_RANGE, f"left the range at {name}={bound:g}", (name, float(bound)))

    def step(self) -> None:
        cap = self.step_cap()
        ds = min(self.ds, cap)
        new = self.attempt(ds)
        if new is None:
            return
        psi_new = self.problem.events(new)
        step_found = self.detect_events(new, psi_new, ds)
        self.found.extend(step_found)
        hit = [f for f in step_found if f.kind in self.stop_on]
        if hit:
            self.pts.append(new)
            raise _Stop(StopReason.STOPPED_AT_POINT,
                        f"stopped at the first {hit[0].kind} ({self.where(hit[0].point, '.10g')})")
        prev = self.advance(new, psi_new, ds, capped=cap < self.ds)
        self.check_bounds(prev, new)
        if self.monitor is not None:
            msg = self.monitor(prev, new)
            if msg:
                raise _Stop(StopReason.REJOINED, msg)
        if self.remesh is not None:
            out = self.remesh(self.problem, new)
            if out is not None:
                # the same orbit on the mesh its period asks for: the branch
                # records it and steps on from it (the previous point stays on
                # its own mesh; only cur and the points after it are stepped from)
                self.problem, self.cur = out
                self.pts[-1] = self.cur
                self.psi = self.problem.events(self.cur)


def follow(problem: Problem, start: Point, bounds: dict[int, tuple[float, float]], opts: ContinuationOptions,
           events: tuple[Event, ...], detect: tuple[str, ...], stop_on: tuple[str, ...] = (),
           monitor: Callable[[Point, Point], str] | None = None,
           progress: Callable[[float], None] | None = None,
           accept: Callable[[str, Point], bool] | None = None,
           remesh: Callable[[Problem, Point], tuple[Problem, Point] | None] | None = None) -> Run:
    """Continue ``problem`` from ``start`` (tangent set) until a stop.

    Parameters
    ----------
    bounds : dict
        ``{i: (lo, hi)}`` for positions i in the free parameters.
    events : tuple of Event
        Test functions to watch.
    detect : tuple of str
        Kinds to keep (after classification).
    stop_on : tuple of str
        Kinds at which the run stops.
    monitor : callable, optional
        ``monitor(prev, new) -> str``: a non-empty text stops the run with
        ``StopReason.REJOINED`` (the period-doubled branch's return).
    progress : callable, optional
        Called with the first free parameter after each accepted step.
    accept : callable, optional
        ``accept(kind, located_point) -> bool`` filters located points
        (e.g. a neutral saddle is not a Neimark-Sacker point).
    remesh : callable, optional
        ``remesh(problem, point) -> (problem, point) or None`` after each
        accepted step: the same point corrected on another mesh and the
        problem on that mesh, with which the run continues (a mesh adapted
        to the period along a frequency response); None keeps the mesh.
        The points of the run then lie on different meshes.
    """
    t0 = time.perf_counter()
    run = _Follower(problem, start, bounds, opts, events, detect, stop_on, monitor, progress, accept, remesh)
    reason, detail, exit_ = StopReason.MAX_STEPS, f"stopped after max_steps={opts.max_steps} steps", None
    try:
        for _ in range(opts.max_steps):
            run.step()
    except _Stop as stop:
        reason, detail, exit_ = stop.reason, stop.detail, stop.exit
    return Run(run.pts, run.found, reason, detail, exit_, run.rejected, time.perf_counter() - t0)


def _light(pt: Point) -> Point:
    """The point without its linearization and prefix products (its monodromy kept)."""
    if pt.lin is None:
        return pt
    return Point(pt.x, pt.K, pt.p, None, pt.Ps[-1:], pt.S[-1:], pt.J, tangent=pt.tangent,
                 iterations=pt.iterations)


def _outside(problem: Problem, pt: Point, bounds: dict) -> tuple[int, float] | None:
    for i, (lo, hi) in bounds.items():
        v = pt.p[problem.free[i]]
        if v > hi:
            return i, hi
        if v < lo:
            return i, lo
    return None


def _inside(problem: Problem, pt: Point, bounds: dict) -> bool:
    return all(lo <= pt.p[problem.free[i]] <= hi for i, (lo, hi) in bounds.items())
