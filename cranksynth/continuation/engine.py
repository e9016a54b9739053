"""Pseudo-arclength continuation (PALC): the one engine of cranksynth.

:func:`follow` continues any :class:`~.problems.Problem` from a corrected
start point: predictor along the tangent, corrector Newton on the problem's
equations plus the arclength condition, step control, detection of events
by sign changes of their test functions between accepted points, and their
location by an Illinois (modified regula falsi) iteration in arclength, each
iterate a corrected point (:func:`locate`).

Step control (docs/numerics.md): the step grows after an easy correction
and shrinks after a hard one; a step is rejected and halved when the
corrector fails or the tangent turns more than ``max_angle``; and while a
test function marked ``cap`` approaches zero, a step may change it by at most
``psi_fraction`` of its value, so two close zeros (the two folds of Table
6.1 case 2 are 1.7e-4 apart in Omega) are not stepped over.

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

from ..errors import ConvergenceError
from .options import ContinuationOptions
from .problems import Point, Problem
from .result import StopReason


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


def _classify(problem: Problem, key: str, cur: Point, new: Point) -> str:
    """The kind of a sign change: LP on an orbit branch is a fold when the
    parameter turns, else a branch point; the other keys are their kinds."""
    if key == "LP" and not problem.extras:
        return "LP" if np.sign(cur.tangent[problem.n]) != np.sign(new.tangent[problem.n]) else "BP"
    return key


def follow(problem: Problem, start: Point, bounds: dict[int, tuple[float, float]], opts: ContinuationOptions,
           events: tuple[Event, ...], detect: tuple[str, ...], stop_on: tuple[str, ...] = (),
           monitor: Callable[[Point, Point], str] | None = None,
           progress: Callable[[float], None] | None = None,
           accept: Callable[[str, Point], bool] | None = None) -> Run:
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
    """
    t0 = time.perf_counter()
    pts = [start]
    found: list[Found] = []
    ds = opts.ds0
    rejected = 0
    reason, detail, exit_ = StopReason.MAX_STEPS, f"stopped after max_steps={opts.max_steps} steps", None
    cur = start
    psi_prev = problem.events(cur)
    rates: dict[str, float] = {}
    approaching: dict[str, bool] = {}
    capped = [ev.key for ev in events if ev.cap]
    name0 = problem.names[0]
    for _ in range(opts.max_steps):
        # cap the step so that no test function is stepped over (close pairs)
        cap = opts.ds_max
        for key, rate in rates.items():
            val = psi_prev[key]
            # Only a small test function that is heading for zero limits the
            # step: psi_LP >= (1 - sqrt(det M))^2 for a complex pair, so large
            # values (which oscillate fast at low Omega) cannot hide a zero.
            if rate > 0 and np.isfinite(val) and abs(val) < opts.psi_small and approaching[key]:
                cap = min(cap, max(opts.psi_fraction * abs(val) / rate, opts.ds_floor))
        ds_try = min(ds, cap)
        try:
            new = problem.step(cur, ds_try)
        except ConvergenceError:
            ds = ds_try * 0.5
            rejected += 1
            if ds < opts.ds_min:
                reason = StopReason.MIN_STEP
                detail = f"the corrector failed at the minimum step near {name0}={cur.p[problem.free[0]]:.8g}"
                break
            continue
        new.tangent = problem.tangent(new, cur.tangent)
        angle = math.acos(min(1.0, abs(float(new.tangent @ cur.tangent))))
        if angle > opts.max_angle and ds_try > 4 * opts.ds_min:
            ds = ds_try * 0.5
            rejected += 1
            continue
        psi_new = problem.events(new)
        # detection: sign changes between the accepted points
        step_found: list[Found] = []
        failed = None
        ended = None
        for ev in events:
            if ev.fn is not None:
                a, b = ev.value(problem, cur, cur), ev.value(problem, new, cur)
            else:
                a, b = psi_prev[ev.key], psi_new[ev.key]
            if not (np.isfinite(a) and np.isfinite(b)) or np.sign(a) == np.sign(b):
                continue
            kind = _classify(problem, ev.key, cur, new)
            if kind not in detect and ev.terminal is None:
                continue
            try:
                loc, prec = locate(problem, cur, new, ds_try, a, b, ev, opts)
            except ConvergenceError as exc:
                if not ev.robust:
                    failed = (kind, exc)
                    break
                # keep the better of the two bracketing points rather than nothing
                loc = cur if abs(a) < abs(b) else new
                prec = abs(problem.y(new)[ev.position] - problem.y(cur)[ev.position])
            if ev.terminal is not None:
                ended = (ev, loc)
                break
            if accept is not None and not accept(kind, loc):
                continue
            step_found.append(Found(kind, loc, float(prec), len(pts) - 1))
        if failed is not None:
            reason = StopReason.LOCATION_FAILED
            detail = f"could not locate a {failed[0]} near {name0}={cur.p[problem.free[0]]:.8g}: {failed[1]}"
            break
        if ended is not None:
            ev, loc = ended
            found.extend(f for f in step_found)
            pts.append(loc)
            reason = ev.terminal
            detail = f"{ev.key} at {name0}={loc.p[problem.free[0]]:.10g}"
            break
        ref = cur.p[problem.free[0]]
        step_found.sort(key=lambda f: abs(f.point.p[problem.free[0]] - ref))
        found.extend(step_found)
        hit = [f for f in step_found if f.kind in stop_on]
        if hit:
            reason = StopReason.STOPPED_AT_POINT
            detail = f"stopped at the first {hit[0].kind} ({name0}={hit[0].point.p[problem.free[0]]:.10g})"
            pts.append(new)
            break
        for key in capped:
            rates[key] = abs(psi_new[key] - psi_prev[key]) / ds_try
            approaching[key] = abs(psi_new[key]) < abs(psi_prev[key])
        pts.append(new)
        if progress is not None:
            progress(float(new.p[problem.free[0]]))
        psi_prev = psi_new
        prev, cur = cur, new
        # step adaptation from the corrector's effort
        if new.iterations <= 2:
            ds = min(ds_try * 1.6, opts.ds_max)
        elif new.iterations >= 5:
            ds = max(ds_try * 0.6, opts.ds_min)
        else:
            ds = ds_try
        out = _outside(problem, new, bounds)
        if out is not None:
            i, bound = out
            try:
                end = problem.at_value(prev, i, bound)
                end.tangent = problem.tangent(end, prev.tangent)
                pts[-1] = end
                found = [f for f in found if _inside(problem, f.point, bounds)]
            except ConvergenceError:
                pass
            reason, exit_ = StopReason.LEFT_RANGE, (problem.names[i], float(bound))
            detail = f"left the range at {problem.names[i]}={bound:g}"
            break
        if monitor is not None:
            msg = monitor(prev, new)
            if msg:
                reason, detail = StopReason.REJOINED, msg
                break
    return Run(pts, found, reason, detail, exit_, rejected, time.perf_counter() - t0)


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
