"""Entry points of continuation: frequency responses, branches in any
parameter, period-doubled branches, curves of folds and period doublings in
two parameters (instability tongues), and the instability width.

Every function here builds a :class:`~.problems.Problem`, runs the one engine
(:func:`~.engine.follow`) and returns a :class:`~.result.Branch` (or an
:class:`~.result.InstabilityInterval`).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from cranksynth._util.blas import single_threaded
from cranksynth.core import floquet
from cranksynth.core.collocation import (
    PeriodicOrbit,
    build_orbit,
    collocation_system,
    guess_from_orbit,
    has_values,
    intervals_for,
    orbit_amplitude,
    orbit_multiple,
    periodic_orbit,
)
from cranksynth.core.continuation.engine import Event, Found, Run, follow
from cranksynth.core.continuation.options import ContinuationOptions, TongueOptions
from cranksynth.core.continuation.problems import Point, Problem
from cranksynth.core.continuation.result import (
    Branch,
    InstabilityInterval,
    IntervalStatus,
    Segment,
    StopReason,
)
from cranksynth.core.model import check_system, domain_text
from cranksynth.core.special import SpecialPoint
from cranksynth.errors import ConvergenceError, ParameterError, check_finite, check_omega


def check_range(name: str, rng, lower: float | None = 0.0) -> tuple[float, float]:
    """A pair (lo, hi) of finite numbers with lo < hi (and lo >= lower)."""
    if isinstance(rng, (str, bytes)) or not hasattr(rng, "__len__") or len(rng) != 2:
        raise ParameterError(name, rng, "a pair (lo, hi)")
    lo, hi = (check_finite(name, v) for v in rng)
    if not lo < hi or (lower is not None and lo < lower):
        raise ParameterError(name, rng, "lo < hi" + (f" with lo >= {lower:g}" if lower is not None else ""))
    return lo, hi


def _options(options, cls=ContinuationOptions) -> ContinuationOptions:
    if options is None:
        return cls()
    if not isinstance(options, ContinuationOptions):
        raise ParameterError("options", type(options).__name__, f"a {cls.__name__}")
    return options


def _orbit_events() -> tuple[Event, ...]:
    return (Event("LP", cap=True), Event("PD", cap=True), Event("NS"))


def _accept_ns(kind: str, pt: Point) -> bool:
    # psi_NS of n > 2 also vanishes at a neutral saddle (a real pair with product 1)
    return kind != "NS" or pt.M.shape[0] == 2 or floquet.is_neimark_sacker(floquet.multipliers(pt.M))


def _config_at(config, problem: Problem, p: np.ndarray):
    """The configured system at a point (free design parameters replaced)."""
    changes = {problem.model.parameter_names[i]: float(p[i]) for i in problem.free
               if problem.model.parameter_names[i] != "omega"}
    return config.replace(**changes) if changes else config


def _system_of(problem: Problem, pt: Point):
    """The collocation system of a point (its own mesh on an adapted branch)."""
    system = problem.system
    if pt.x.shape[0] == system.ntst:
        return system
    return collocation_system(problem.model, system.ncol, pt.x.shape[0], system.k, system.scheme)


def _special(problem: Problem, config, f: Found, opts: ContinuationOptions, parameter: str) -> SpecialPoint:
    pt = f.point
    cfg = _config_at(config, problem, pt.p)
    system = _system_of(problem, pt)
    orb = build_orbit(system, cfg, float(pt.p[-1]), pt.x, pt.K, pt.lin,
                      [pt.lin.residual_norm(system.period(pt.p[-1]))], pt.iterations,
                      replace(opts.collocation, ntst=system.ntst))
    ip = problem.model.index(parameter)
    return SpecialPoint(kind=f.kind, omega=float(pt.p[-1]), amplitude=orb.amplitude,
                        multipliers=orb.multipliers, parameter=parameter, value=float(pt.p[ip]),
                        precision=float(f.precision), index=f.index, source="continuation", orbit=orb)


def _assemble(problem: Problem, config, runs: list[tuple[list, Run, bool]], parameter: str, kind: str,
              bounds: dict, opts: ContinuationOptions, k: int) -> Branch:
    """One Branch from engine runs: ``(points, run, joined)`` in order."""
    pts, segments, specials = [], [], []
    rejected, wall = 0, 0.0
    for points, run, joined in runs:
        start = len(pts)
        for f in run.found:
            specials.append(_special(problem, config, f, opts, parameter))
            object.__setattr__(specials[-1], "index", start + f.index)
        pts.extend(points)
        segments.append(Segment(start, len(pts), run.reason, run.detail, run.exit, joined))
        rejected += run.rejected
        wall += run.wall_time
    # the same point found from two runs (a shared start) is one point
    unique: list[SpecialPoint] = []
    for sp in sorted(specials, key=lambda s: s.index):
        if not any(u.kind == sp.kind and abs(u.omega - sp.omega) <= 1e-9 * max(1.0, abs(sp.omega))
                   and abs(u.value - sp.value) <= 1e-9 * max(1.0, abs(sp.value)) for u in unique):
            unique.append(sp)
    for kd in ("LP", "PD", "NS", "BP", "TP"):
        for j, sp in enumerate([s for s in unique if s.kind == kd]):
            object.__setattr__(sp, "label", f"{kd}{j + 1}")
    w = problem.model.output
    systems = [_system_of(problem, pt) for pt in pts]
    amp_norm = np.array([orbit_amplitude(sy.mesh, pt.x, pt.K, sy.ncol, w, sy.scheme)
                         for sy, pt in zip(systems, pts, strict=True)])
    if len({pt.x.shape for pt in pts}) == 1:
        states, stages = np.array([pt.x for pt in pts]), np.array([pt.K for pt in pts])
    else:
        # an adapted mesh: each point keeps its own (Branch.orbit(i) rebuilds it there)
        states, stages = np.empty(len(pts), dtype=object), np.empty(len(pts), dtype=object)
        states[:], stages[:] = [pt.x for pt in pts], [pt.K for pt in pts]
    mults = np.array([floquet.multipliers(pt.M) for pt in pts])
    ip = problem.model.index(parameter)
    return Branch(
        design=config, parameter=parameter, k=k, values=np.array([pt.p[ip] for pt in pts]),
        omega=np.array([pt.p[-1] for pt in pts]), amplitude=amp_norm[:, 0], norm=amp_norm[:, 1],
        stable=np.all(np.abs(mults) < 1.0, axis=1), multipliers=mults,
        x0=np.array([pt.x[0] for pt in pts]), special_points=unique, segments=tuple(segments),
        bounds=bounds, steps=len(pts) - len(runs), rejected=rejected, wall_time=wall, options=opts,
        states=states, stages=stages, kind=kind)


def _both_ways(bwd: Run, fwd: Run) -> list:
    """One curve through a start point: the backward run reversed, then the
    forward run without its (shared) start; event indices made relative to
    each list."""
    last = len(bwd.points) - 1
    for f in bwd.found:
        f.index = last - f.index - 1
    for f in fwd.found:
        f.index -= 1
    return [(bwd.points[::-1], bwd, False), (fwd.points[1:], fwd, True)]


def _orbit_point(problem: Problem, orbit: PeriodicOrbit, direction: float) -> Point:
    """A corrected start on the problem's mesh from an orbit, tangent along ``direction``."""
    x = orbit.mesh_x[:-1].copy()
    K = orbit.stages.reshape(orbit.ntst, -1).copy()
    p = np.asarray(orbit.design.vector(orbit.omega), float)
    ref = np.zeros(problem.n + problem.nf)
    ref[problem.n] = direction
    return problem.start(x, K, p, ref)


def _orbit_problem(config, parameter: str, ntst: int, k: int, opts: ContinuationOptions) -> Problem:
    model = config.model
    system = collocation_system(model, opts.collocation.ncol, ntst, int(k), opts.collocation.scheme)
    return Problem(system, config, (model.index(parameter),), (), opts.newton_tol, opts.newton_max_iter,
                   opts.arclength_weights, opts.relaxation_iterations)


def _follow_orbits(problem: Problem, start: Point, bounds, opts, progress=None, stop_on=(), monitor=None,
                   remesh=None):
    return follow(problem, start, bounds, opts, _orbit_events(), opts.detect, stop_on=stop_on,
                  monitor=monitor, progress=progress, accept=_accept_ns, remesh=remesh)


#: An adapted mesh is coarsened once it has this many times the intervals the
#: current period needs, and refined to this many times what it needs (so a
#: branch that slowly lowers Omega is not remeshed at every step).
REMESH_FACTOR = 1.25


def _adapts(design, opts: ContinuationOptions) -> bool:
    """Whether a frequency response adapts its mesh to the period along the
    branch: ``opts.adapt_mesh``, by default for models whose continuation
    corrector uses residual-only evaluations (the distributed rod), never
    for an explicit ``collocation.ntst``."""
    if opts.collocation.ntst is not None:
        return False
    if opts.adapt_mesh is not None:
        return bool(opts.adapt_mesh)
    return has_values(design.model)


class _Remesher:
    """The mesh of a frequency response follows the period: at each accepted
    point the intervals the period asks for (``intervals_for``, h_max over the
    period) are compared with the current mesh; past :data:`REMESH_FACTOR`
    the orbit is interpolated onto the new mesh and corrected there at the
    same Omega, and the tangent recomputed (as AUTO re-meshes every IAD steps,
    here by the period, which is what sets the forced orbit's resolution)."""

    def __init__(self, design, opts: ContinuationOptions, k: int) -> None:
        self.design, self.opts, self.k = design, opts, k
        self.auto = replace(opts.collocation, ntst=None)
        self.problems: dict[int, Problem] = {}

    def need(self, omega: float) -> int:
        return intervals_for(self.design, self.auto, 2 * math.pi * self.k / omega, omega)

    def problem(self, ntst: int) -> Problem:
        if ntst not in self.problems:
            self.problems[ntst] = _orbit_problem(self.design, "omega", ntst, self.k, self.opts)
        return self.problems[ntst]

    def __call__(self, problem: Problem, pt: Point) -> tuple[Problem, Point] | None:
        cur, need = problem.system.ntst, self.need(float(pt.p[-1]))
        if need > cur:
            new = int(math.ceil(REMESH_FACTOR * need))
        elif cur > REMESH_FACTOR * need or (cur > need == self.auto.ntst_min):
            new = need       # coarser, or down to the smallest mesh
        else:
            return None
        target = self.problem(new)
        omega = float(pt.p[-1])
        orb = build_orbit(problem.system, self.design, omega, pt.x, pt.K, pt.lin, [0.0], 0,
                          self.opts.collocation)
        x, K = guess_from_orbit(target.system, orb, omega)
        try:
            # corrected at the same Omega, its tangent oriented along the old one
            out = target.start(x, K, pt.p.copy(), pt.tangent)
        except ConvergenceError:
            return None      # keep the current mesh (finer than needed, or refined at the next point)
        return target, out


@single_threaded
def frequency_response(design, omega: tuple[float, float] = (0.3, 3.0),
                       options: ContinuationOptions | None = None, k: int | None = None,
                       start: PeriodicOrbit | None = None, progress=None) -> Branch:
    """Continue the periodic response in Omega over ``omega = (lo, hi)``.

    Starts from the orbit at ``lo`` (or ``start``), follows the branch by
    pseudo-arclength through folds, and locates every LP, PD and NS to
    ``options.locate_tol`` in Omega.  If the branch turns at a fold and
    leaves the range through its start, the response is continued a second
    time from ``hi`` downwards, so that the whole range is covered (both
    sides of the fold); ``branch.segments`` holds the runs and
    ``branch.complete`` says whether they cover [lo, hi].

    Parameters
    ----------
    design : Design or Configured
        The rod design or any configured model.
    omega : (float, float)
        Range 0 < lo < hi.
    options : ContinuationOptions, optional
    k : int, optional
        Period multiple 1..64; default the model's ``forcing_revolutions`` (the
        ordinary response: 1, or 2 for a rod with a four-stroke slider force),
        a given k a multiple of it (:func:`cranksynth.core.collocation.orbit_multiple`).
    start : PeriodicOrbit, optional
        Start orbit (its omega is the start; the range is still [lo, hi]), at
        an Omega inside [lo, hi] (ParameterError otherwise).
    progress : callable, optional
        Called with the current Omega after each accepted step.

    Returns
    -------
    Branch

    Examples
    --------
    >>> import cranksynth as cs
    >>> br = cs.frequency_response(cs.case(5), omega=(0.3, 3.0))
    >>> [(sp.kind, round(sp.omega, 6)) for sp in br.special_points]
    [('LP', 0.938551), ('LP', 0.906931), ('PD', 1.829737), ('PD', 2.226687)]
    >>> br.complete
    True
    """
    check_system(design, "design")
    lo, hi = check_range("omega", omega, lower=0.0)
    check_omega(lo, "omega")
    design.model.check_value("omega", hi)           # the model's speed bound (the rod's: 1000)
    k = orbit_multiple(design.model, k)
    opts = _options(options)
    adapt = _adapts(design, opts)
    remesh = _Remesher(design, opts, k) if adapt else None
    ntst = intervals_for(design, opts.collocation, 2 * math.pi * k / lo, lo)
    col = replace(opts.collocation, ntst=ntst)
    opts = replace(opts, collocation=col)
    problem = _orbit_problem(design, "omega", ntst, k, opts)
    if start is None:
        # the branch is followed through stable and unstable parts: any orbit at lo starts it
        start = periodic_orbit(design, lo, options=col, k=k, prefer_stable=False)
    elif not isinstance(start, PeriodicOrbit):
        raise ParameterError("start", type(start).__name__, "a PeriodicOrbit")
    elif not lo <= start.omega <= hi:
        # a start outside the range would be continued back into it (or never reach it)
        raise ParameterError("start", f"an orbit at Omega={start.omega:g}",
                             f"an orbit with Omega in the requested range [{lo:g}, {hi:g}]")
    elif start.ntst != ntst or start.k != k:
        start = periodic_orbit(design, start.omega, guess=start, options=col, k=k)
    bounds = {0: (lo, hi)}
    run = _follow_orbits(problem, _orbit_point(problem, start, +1.0), bounds, opts, progress, remesh=remesh)
    runs = [(run.points, run, False)]
    if run.reason is StopReason.LEFT_RANGE and run.exit is not None and run.exit[1] == lo:
        # Turned at a fold and came back out through the start: the part of
        # the range beyond the fold belongs to a branch this run never
        # reaches; continue it from the other end.
        try:
            top_problem = problem
            top_col = col
            if adapt:
                top_problem = remesh.problem(remesh.need(hi))
                top_col = replace(col, ntst=top_problem.system.ntst)
            top = periodic_orbit(design, hi, options=top_col, k=k, prefer_stable=False)
            back = _follow_orbits(top_problem, _orbit_point(top_problem, top, -1.0), bounds, opts, progress,
                                  remesh=remesh)
            back.detail = "continued from the other end: " + back.detail
            runs.append((back.points, back, False))
        except ConvergenceError as exc:
            run.detail += f"; no orbit found at the other end Omega={hi:g} ({exc})"
    return _assemble(problem, design, runs, "omega", "orbit", {"omega": (lo, hi)}, opts, k)


@single_threaded
def continuation(design, parameter: str, range: tuple[float, float], omega: float,
                 start: PeriodicOrbit | None = None, direction: float = 1.0,
                 options: ContinuationOptions | None = None, k: int | None = None, progress=None) -> Branch:
    """Continue the periodic response in one parameter at fixed Omega.

    The branch is followed from the start over the whole ``range``: first in
    ``direction``, then, from the start, the other way; the two runs form one
    curve (``branch.segments``).

    Parameters
    ----------
    design : Design or Configured
        The start system; its value of ``parameter`` must lie in ``range``.
    parameter : str
        A design parameter of the model (the rod: S, xi, mu2, mu3, mu4); for
        Omega use :func:`frequency_response`.
    range : (float, float)
        Bounds of the parameter (inside its valid domain).
    omega : float
        The fixed forcing frequency.
    start : PeriodicOrbit, optional
        The orbit to start from: at ``omega``, with its design's value of
        ``parameter`` inside ``range`` (ParameterError otherwise).
    direction : float
        +1 to start towards ``hi``, -1 towards ``lo``.
    k : int, optional
        Period multiple, as for :func:`frequency_response`.

    Returns
    -------
    Branch
        With ``parameter`` and ``values`` the parameter.
    """
    check_system(design, "design")
    model = design.model
    if parameter not in model.design_parameters:
        raise ParameterError("parameter", parameter,
                             f"one of {', '.join(model.design_parameters)} (or use frequency_response)")
    lo, hi = check_range("range", range, lower=None)
    for v in (lo, hi):
        model.check_value(parameter, v)
    val = design.value(parameter)
    if not lo <= val <= hi:
        raise ParameterError(parameter, val, f"[{lo}, {hi}] (the continuation range)")
    omega = check_omega(omega)
    k = orbit_multiple(model, k)
    direction = float(np.sign(check_finite("direction", direction)) or 1.0)
    opts = _options(options)
    # the mesh both ends of the range ask for (the length ratio's refinement, the modes' rates)
    P = 2 * math.pi * k / omega
    ntst = max(intervals_for(design.replace(**{parameter: v}), opts.collocation, P, omega) for v in (lo, hi))
    col = replace(opts.collocation, ntst=ntst)
    opts = replace(opts, collocation=col)
    problem = _orbit_problem(design, parameter, ntst, k, opts)
    if start is not None:
        if not isinstance(start, PeriodicOrbit):
            raise ParameterError("start", type(start).__name__, "a PeriodicOrbit")
        if not math.isclose(start.omega, omega, rel_tol=1e-12):
            raise ParameterError("start", f"an orbit at Omega={start.omega:g}",
                                 f"an orbit at the continuation's Omega = {omega:g}")
        at = start.design.value(parameter) if hasattr(start.design, "value") else None
        if at is not None and not lo <= at <= hi:
            raise ParameterError("start", f"an orbit at {parameter}={at:g}",
                                 f"an orbit with {parameter} in the requested range [{lo:g}, {hi:g}]")
    if start is None or start.ntst != ntst:
        start = periodic_orbit(design, omega, guess=start, options=col, k=k)
    bounds = {0: (lo, hi)}
    fwd = _follow_orbits(problem, _orbit_point(problem, start, direction), bounds, opts, progress)
    runs = [(fwd.points, fwd, False)]
    at_end = val == (hi if direction > 0 else lo)
    if not at_end:
        bwd = _follow_orbits(problem, _orbit_point(problem, start, -direction), bounds, opts, progress)
        # one curve through the start: the backward run reversed, then the forward run
        runs = _both_ways(bwd, fwd)
    return _assemble(problem, design, runs, parameter, "orbit", {parameter: (lo, hi)}, opts, k)


def _odd(x: np.ndarray) -> np.ndarray:
    """x(t) - x(t + P/2) on the mesh of a doubled-period orbit (flattened)."""
    n = x.shape[0] // 2
    return (x[:n] - x[n:]).ravel()


def _switch_point(problem: Problem, x2: np.ndarray, K2: np.ndarray, p: np.ndarray, w: np.ndarray,
                  q: np.ndarray, qK: np.ndarray, delta: float, omega: float) -> Point:
    """The first point of the period-doubled branch: the doubled PD orbit ``(x2, K2)`` offset
    along the eigenfunction ``q`` (stages ``qK``, ``w`` at t = 0) and corrected, trying both
    signs and offsets of 1, 3, 0.3 and 10 times ``delta`` until the corrected orbit has an odd
    part (else the corrector fell back onto the period-1 orbit)."""
    ncomp = np.concatenate([w * problem.w, [0.0]])      # the offset's direction in y
    last_err = None
    for sgn in (1.0, -1.0):
        for d in (delta, 3 * delta, 0.3 * delta, 10 * delta):
            y_pred = problem.y_of(x2[0] + sgn * d * w, p[-1:])
            try:
                cand = problem.correct(x2 + sgn * d * q, K2 + sgn * d * qK, p, ncomp, y_pred, max_iter=20)
            except ConvergenceError as exc:
                last_err = exc
                continue
            if np.abs(_odd(cand.x)).max() > 1e-3 * d:
                return cand
    raise ConvergenceError(f"could not switch onto the period-doubled branch at Omega="
                           f"{omega:.8g}: {last_err}")


@single_threaded
def period_doubled_branch(point: SpecialPoint, omega: tuple[float, float] | None = None,
                          options: ContinuationOptions | None = None, delta: float = 1e-3,
                          progress=None) -> Branch:
    """Switch at a period doubling onto the period-2T branch and continue it.

    At a PD the T-periodic orbit, seen as a 2T-periodic one, sits at a
    pitchfork of the 2T problem.  The new branch starts from
    ``x_PD(t) + delta q(t)``, with ``q`` the Floquet eigenfunction of the
    multiplier -1 (``q(t + T) = -q(t)``), and is continued in Omega until it
    leaves ``omega`` or rejoins the T-periodic branch (at another PD: there
    the odd part ``x(t) - x(t + T)`` passes through zero and reverses, which
    stops the run with ``StopReason.REJOINED``).

    Parameters
    ----------
    point : SpecialPoint
        A PD located by :func:`frequency_response` (``point.orbit`` is used).
    omega : (float, float), optional
        Range; default (0.5 * Omega_PD, 1.5 * Omega_PD).
    delta : float
        Size of the initial offset along q (in x_0), in (0, 0.1].

    Returns
    -------
    Branch
        With ``k = 2 * point.orbit.k``; the first point is the PD itself.
    """
    if not isinstance(point, SpecialPoint) or point.kind != "PD" or point.orbit is None \
            or point.parameter != "omega":
        raise ParameterError("point", getattr(point, "kind", point),
                             "a PD of a frequency response (with its orbit)")
    delta = check_finite("delta", delta)
    if not 0.0 < delta <= 0.1:
        raise ParameterError("delta", delta, "(0, 0.1]")
    orb: PeriodicOrbit = point.orbit
    lo, hi = check_range("omega", omega if omega is not None else (0.5 * orb.omega, 1.5 * orb.omega))
    check_omega(lo, "omega")
    opts = _options(options)
    N = orb.ntst
    col = replace(opts.collocation, ntst=2 * N)
    opts = replace(opts, collocation=col)
    k2 = 2 * orb.k
    cfg = orb.design
    problem = _orbit_problem(cfg, "omega", 2 * N, k2, opts)
    n = problem.n
    x1 = orb.mesh_x[:-1]
    K1 = orb.stages.reshape(N, -1)
    # Two copies of the orbit on the doubled mesh: stages are dx/dtau, and the
    # doubled period doubles them.
    x2 = np.vstack([x1, x1])
    K2 = 2.0 * np.vstack([K1, K1])
    p = np.asarray(cfg.vector(orb.omega), float)
    # the mesh maps only (Phi, B): the problem's own columns, whose stage evaluation the
    # branch compiles anyway (a structured model's all-column variant would be one more)
    lin = problem.system.linearize(x2, K2, p, problem.free)
    Ps, _ = floquet.affine_prefix(lin.Phi, np.zeros((2 * N, n)))
    ev, evec = np.linalg.eig(orb.monodromy)
    i = int(np.argmin(np.abs(ev + 1.0)))
    w = np.real(evec[:, i])
    w /= np.linalg.norm(w)
    q = Ps[:-1] @ w
    qK = -np.einsum("jab,jb->ja", lin.B, q)
    pt = _switch_point(problem, x2, K2, p, w, q, qK, delta, orb.omega)
    # the PD orbit repeated solves the doubled problem as well as it solves its own
    pd_pt = problem.point(x2, K2, p)
    pt.tangent = problem.tangent(pt, None)
    # orient away from the PD, in the direction of the offset
    if float(pt.tangent @ (problem.y(pt) - problem.y(pd_pt))) < 0:
        pt.tangent = -pt.tangent
    pd_pt.tangent = pt.tangent
    top = [float(np.linalg.norm(_odd(pt.x)))]

    def slid(prev: Point, new: Point) -> str:
        # the odd part all but vanished without reversing: the run slid from
        # the pitchfork onto the period-1 branch itself
        size = float(np.linalg.norm(_odd(new.x)))
        top[0] = max(top[0], size)
        if size < 1e-6 * top[0]:
            return f"rejoined the period-{orb.k} branch near Omega={new.p[-1]:.8g}"
        return ""

    # Back on the period-1 branch at another PD (a pitchfork of the 2T
    # problem), the odd part passes through zero and reverses: a sign change
    # of its projection on the previous point's odd part, located like any
    # special point, ends the branch exactly there.
    rejoin = Event(f"rejoined the period-{orb.k} branch", bracket_tol=1e-10, position=n,
                   fn=lambda pt, ref: float(_odd(pt.x) @ _odd(ref.x)), terminal=StopReason.REJOINED)
    run = follow(problem, pt, {0: (lo, hi)}, opts, _orbit_events() + (rejoin,), opts.detect,
                 monitor=slid, progress=progress, accept=_accept_ns)
    for f in run.found:
        f.index += 1
    return _assemble(problem, cfg, [([pd_pt] + run.points, run, False)], "omega", "orbit",
                     {"omega": (lo, hi)}, opts, k2)


def period_doubled_branches(branch: Branch, omega: tuple[float, float] | None = None,
                            options: ContinuationOptions | None = None) -> list[tuple[SpecialPoint, Branch]]:
    """The period-2 branches that leave the PDs of a frequency response.

    Parameters
    ----------
    branch : Branch
        A period-1 frequency response (:func:`frequency_response`).
    omega : (float, float), optional
        Range in which to follow the new branches (default: the branch's).
    options : ContinuationOptions, optional

    Returns
    -------
    list of (SpecialPoint, Branch)
        One entry per distinct branch: the PD it starts from and the branch.
        A branch that returns to the period-1 response at another PD
        (``StopReason.REJOINED``) is that PD's branch too, traversed
        backwards, so that PD gets no branch of its own.

    Raises
    ------
    ConvergenceError
        Branch switching failed at a PD.
    """
    if not isinstance(branch, Branch) or branch.kind != "orbit" or branch.parameter != "omega":
        raise ParameterError("branch", type(branch).__name__, "a frequency response (Branch in omega)")
    rng = omega if omega is not None else branch.bounds["omega"]
    out: list = []
    reached: list[float] = []
    for pd in branch.points("PD"):
        if any(abs(pd.omega - w) < 1e-3 for w in reached):
            continue
        b2 = period_doubled_branch(pd, omega=rng, options=options)
        if b2.stop_reason is StopReason.REJOINED:
            reached.append(float(b2.omega[-1]))
        out.append((pd, b2))
    return out


# ---------------------------------------------------------------------------
# Curves of folds and period doublings in two parameters
# ---------------------------------------------------------------------------


@single_threaded
def special_point_curve(point: SpecialPoint, parameter: str, bounds: tuple[float, float],
                        omega: tuple[float, float] | None = None,
                        options: TongueOptions | None = None, both: bool = True,
                        progress=None) -> Branch:
    """Continue an LP or PD of a frequency response in (Omega, parameter).

    A fold (LP) or period doubling (PD) is a regular solution of the
    extended system ``[G(X, Omega, q) = 0, psi(X, Omega, q) = 0]`` with
    ``psi = det(M - I)`` (LP) or ``det(M + I)`` (PD); it is continued by the
    engine in ``(x_0, Omega, q)`` with exact derivatives of psi
    (:mod:`cranksynth.core.sensitivity`).  Turning points of q along the curve
    (the tip of an instability tongue, the cusp of the fold curves) are
    located by an Illinois iteration on the tangent's q-component (kind
    "TP"; ``curve.turning_points``).

    Parameters
    ----------
    point : SpecialPoint
        An LP or PD from :func:`frequency_response` (with its orbit).
    parameter : str
        A design parameter of the model.
    bounds : (float, float)
        Bounds of the parameter.
    omega : (float, float), optional
        Bounds of Omega; default (0.25 Omega*, 2.5 Omega*).
    options : TongueOptions, optional
    both : bool
        Continue in both directions from the point (the whole curve).
    progress : callable, optional
        Called with Omega after each accepted step (of either direction).

    Returns
    -------
    Branch
        ``kind`` "LP" or "PD", ``values`` the parameter, ``omega`` Omega.
    """
    if not isinstance(point, SpecialPoint) or point.kind not in ("LP", "PD") or point.orbit is None:
        raise ParameterError("point", getattr(point, "kind", point), "an LP or PD located by continuation")
    orb = point.orbit
    cfg = orb.design
    model = cfg.model
    if parameter not in model.design_parameters:
        raise ParameterError("parameter", parameter, f"one of {', '.join(model.design_parameters)}")
    lo, hi = check_range("bounds", bounds, lower=None)
    om_lo, om_hi = check_range("omega", omega if omega is not None else (0.25 * orb.omega, 2.5 * orb.omega))
    check_omega(om_lo, "omega")
    opts = _options(options, TongueOptions)
    # the parameter's domain bounds the curve too (S >= 0, 0 < xi < 1 ...)
    lo = max(lo, _domain_edge(model, parameter, lo, +1))
    hi = min(hi, _domain_edge(model, parameter, hi, -1))
    omega_min = getattr(opts, "omega_min", None) or om_lo
    col = opts.collocation
    ntst = max(intervals_for(cfg.replace(**{parameter: v}), col, 2 * math.pi * orb.k / omega_min, omega_min)
               for v in (lo, hi))
    col = replace(col, ntst=ntst)
    opts = replace(opts, collocation=col)
    system = collocation_system(model, col.ncol, ntst, orb.k, col.scheme)
    problem = Problem(system, cfg, (model.index("omega"), model.index(parameter)), (point.kind,),
                      opts.newton_tol, opts.newton_max_iter,
                      opts.arclength_weights, opts.relaxation_iterations)
    if orb.ntst != ntst:
        orb = periodic_orbit(cfg, orb.omega, guess=orb, options=col, k=orb.k)
    x = orb.mesh_x[:-1].copy()
    K = orb.stages.reshape(orb.ntst, -1).copy()
    p = np.asarray(cfg.vector(orb.omega), float)
    # relocate on this mesh with q fixed
    n = problem.n
    e = np.zeros(n + 2)
    e[n + 1] = 1.0
    y0 = np.zeros(n + 2)
    y0[n + 1] = p[problem.free[1]]
    start = problem.correct(x, K, p, e, y0, max_iter=20)
    start.tangent = problem.tangent(start, e)
    box = {0: (om_lo, om_hi), 1: (lo, hi)}
    events = (Event("TP", bracket_tol=1e-11, position=n + 1, robust=True),)
    fwd = follow(problem, start, box, opts, events, ("TP",), progress=progress)
    runs = [(fwd.points, fwd, False)]
    if both:
        back = Point(start.x, start.K, start.p, start.lin, start.Ps, start.S, start.J, tangent=-start.tangent)
        bwd = follow(problem, back, box, opts, events, ("TP",), progress=progress)
        runs = _both_ways(bwd, fwd)
    return _assemble(problem, cfg, runs, parameter, point.kind,
                     {"omega": (om_lo, om_hi), parameter: (lo, hi)}, opts, orb.k)


def _domain_edge(model, name: str, value: float, direction: int) -> float:
    """``value`` if the parameter may take it, else the nearest admissible
    value in ``direction`` (open domain ends are approached to 1e-9)."""
    try:
        model.check_value(name, value)
        return value
    except ParameterError:
        pass
    for step in (1e-12, 1e-9, 1e-6):
        v = value + direction * step * max(1.0, abs(value))
        try:
            model.check_value(name, v)
            return v
        except ParameterError:
            continue
    raise ParameterError(name, value, "a bound inside the parameter's domain")


@single_threaded
def instability_width(design, near: float = 2.0, omega: tuple[float, float] | None = None,
                      options: ContinuationOptions | None = None) -> InstabilityInterval:
    """Width PD2 - PD1 of the principal parametric instability interval.

    The period-1 orbit at ``near`` is computed.  If it is parametrically
    unstable (a real multiplier < -1) the branch is continued down and up
    from ``near`` to the first period doubling on each side.  If it is
    stable against period doubling but unstable otherwise (a multiplier
    beyond +1: e.g. a buckled state of a heavy slider), there is no
    parametric interval to measure: the status says so and the width is nan.

    Parameters
    ----------
    design : Design or Configured
    near : float
        A speed inside the interval (2 for the rod's principal parametric
        resonance), > 0.
    omega : (float, float), optional
        Search range; default (near/2.5, 1.6 near).

    Returns
    -------
    InstabilityInterval
        ``status`` COMPLETE (both ends found), BOUND (an end beyond the range:
        the width is a lower bound), NO_INTERVAL (width 0) or
        OTHER_INSTABILITY (width nan).
    """
    check_system(design, "design")
    near = check_omega(near, "near")
    lo, hi = check_range("omega", omega if omega is not None else (near / 2.5, 1.6 * near))
    check_omega(lo, "omega")
    if not lo < near < hi:
        raise ParameterError("near", near, f"inside the search range ({lo:g}, {hi:g})")
    opts = _options(options)
    ntst = intervals_for(design, opts.collocation, 2 * math.pi / lo, lo)
    col = replace(opts.collocation, ntst=ntst)
    opts = replace(opts, collocation=col, detect=("PD",))
    # near is inside the interval: its period-1 orbit is unstable, no stable one is sought
    orb = periodic_orbit(design, near, options=col, prefer_stable=False)
    mults = orb.multipliers

    def flip(m: complex) -> bool:
        return abs(m.imag) <= 1e-9 * max(1.0, abs(m)) and m.real < -1.0

    flips = [m for m in mults if flip(m)]
    others = [m for m in mults if abs(m) > 1.0 and not flip(m)]
    if not flips:
        status = IntervalStatus.OTHER_INSTABILITY if others else IntervalStatus.NO_INTERVAL
        return InstabilityInterval(None, None, math.nan if others else 0.0, status, near, (lo, hi), mults)
    problem = _orbit_problem(design, "omega", ntst, 1, opts)
    ends = []
    for direction in (-1.0, 1.0):
        run = _follow_orbits(problem, _orbit_point(problem, orb, direction), {0: (lo, hi)}, opts,
                             stop_on=("PD",))
        pds = [f for f in run.found if f.kind == "PD"]
        ends.append(_special(problem, design, pds[0], opts, "omega") if pds else None)
    pd1, pd2 = ends
    if pd1 is not None:
        object.__setattr__(pd1, "label", "PD1")
    if pd2 is not None:
        object.__setattr__(pd2, "label", "PD2")
    w_lo = pd1.omega if pd1 is not None else lo
    w_hi = pd2.omega if pd2 is not None else hi
    status = IntervalStatus.COMPLETE if pd1 is not None and pd2 is not None else IntervalStatus.BOUND
    return InstabilityInterval(pd1, pd2, float(w_hi - w_lo), status, near, (lo, hi), mults)


def domain_bounds(design, parameter: str, bounds: tuple[float, float]) -> tuple[float, float]:
    """``bounds`` of a design parameter clipped to the closed hull of its domain.

    The domain is the model's (``model.domain``: e.g. xi in (0, 1), eta in
    (0, 0.2], S >= 0).  An open end of the domain stays as the bound (xi's 0,
    eta's 0): :func:`special_point_curve` approaches it to 1e-12 relative, as
    it does for bounds given by the caller.

    Parameters
    ----------
    design : Design or Configured
    parameter : str
        A design parameter of the model.
    bounds : (float, float)
        lo < hi, finite.

    Returns
    -------
    (float, float)
        The clipped (lo, hi), lo < hi.

    Raises
    ------
    ParameterError
        An unknown parameter, or bounds that do not meet the domain (the
        clipped range would be empty).
    """
    check_system(design, "design")
    model = design.model
    if parameter not in model.design_parameters:
        raise ParameterError("parameter", parameter, f"one of {', '.join(model.design_parameters)}")
    lo, hi = check_range("bounds", bounds, lower=None)
    dom = model.domain(parameter)
    c_lo, c_hi = max(lo, dom[0]), min(hi, dom[1])
    if not c_lo < c_hi:
        raise ParameterError("bounds", list(bounds),
                             f"a range that meets {parameter}'s domain {domain_text(dom)}")
    return float(c_lo), float(c_hi)


def default_tongue_bounds(design, parameter: str) -> tuple[float, float]:
    """The default bounds of :func:`tongue`: (0, min(0.99, 5 xi)) for xi,
    (0, max(2 value, 1)) otherwise, clipped to the parameter's domain
    (:func:`domain_bounds`: eta's (0, 0.2] gives (0, 0.2), xi's (0, 0.95]
    caps 5 xi at 0.95, mu2's [0, 1] caps 2 mu2 at 1)."""
    check_system(design, "design")
    if parameter not in design.model.design_parameters:
        raise ParameterError("parameter", parameter, f"one of {', '.join(design.model.design_parameters)}")
    v = check_finite(parameter, design.value(parameter))
    raw = (0.0, min(0.99, 5 * v)) if parameter == "xi" else (0.0, max(2 * v, 1.0))
    return domain_bounds(design, parameter, raw)


def tongue(design, parameter: str = "xi", bounds: tuple[float, float] | None = None,
           near: float = 2.0, options: TongueOptions | None = None,
           omega: tuple[float, float] | None = None, progress=None) -> Branch:
    """The boundary of the main nose of instability in (Omega, parameter).

    Starts from the PD1 of :func:`instability_width` at the design and
    continues the PD curve in both directions over ``bounds`` (default
    :func:`default_tongue_bounds`: (0, 5 xi) for xi, (0, max(2 value, 1))
    otherwise, inside the parameter's domain) and ``omega``.

    Parameters
    ----------
    design : Design or Configured
    parameter : str
        A design parameter of the model.
    bounds : (float, float), optional
        Bounds of the parameter (given bounds are not clipped: one outside
        the domain is refused by :func:`special_point_curve`).
    near : float
        A speed inside the instability interval, > 0 (2: the principal
        parametric resonance).
    options : TongueOptions, optional
        ``max_steps`` bounds each direction of the curve (and so its cost:
        tenths of a second a point for the distributed rod, docs/distributed.md 8.4).
    omega : (float, float), optional
        Bounds of Omega; default (0.3 near, 1.8 near).
    progress : callable, optional
        Called with Omega after each accepted step of the curve.

    Returns
    -------
    Branch
        ``kind`` "PD"; ``complete`` says whether every run ended at the bounds.

    Raises
    ------
    ParameterError
        An unknown parameter, bad bounds or speeds.
    ConvergenceError
        No period doubling near ``near`` (the response there is stable
        against period doubling): there is no tongue through this design.
    """
    check_system(design, "design")
    model = design.model
    if parameter not in model.design_parameters:
        raise ParameterError("parameter", parameter, f"one of {', '.join(model.design_parameters)}")
    if bounds is None:
        bounds = default_tongue_bounds(design, parameter)
    near = check_omega(near, "near")
    om = check_range("omega", omega if omega is not None else (0.3 * near, 1.8 * near))
    iv = instability_width(design, near)
    start = iv.pd1 or iv.pd2
    if start is None:
        raise ConvergenceError(f"no period doubling near Omega={near:g} at this design "
                               f"({iv.status.value}): no tongue to continue")
    return special_point_curve(start, parameter, bounds, omega=om, options=options, progress=progress)


__all__ = ["check_range", "continuation", "default_tongue_bounds", "domain_bounds", "frequency_response",
           "instability_width", "period_doubled_branch", "period_doubled_branches", "special_point_curve",
           "tongue"]
