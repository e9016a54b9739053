"""Pseudo-arclength continuation of periodic responses, with special points.

The branch is followed in the coordinates ``y = (x_0, lambda)``: the state at
``t = 0`` and the continuation parameter (Omega or a design parameter).  The
forced orbit is determined locally by ``(x_0, lambda)``, so these coordinates
parametrize the branch, and the condensed collocation system reduces every
linear solve to 3 x 3: with the mesh recursion
``dx_j+1 = Phi_j dx_j + c_j + g_j dlambda`` (see :mod:`cranksynth.collocation`)
the periodicity condition is ``(M - I) dx_0 + s_N dlambda = -q_N`` and the
pseudo-arclength condition one more row.  The tangent is the null vector of
the 2 x 3 matrix ``[M - I, s_N]``: the cross product of its rows.

Special points are detected by sign changes of the test functions of
:mod:`cranksynth.floquet` between accepted points and located by an Illinois
(modified regula falsi) iteration in arclength, each iterate a corrected
point on the branch.  The step is capped so that a test function approaching
zero is not stepped over (two close folds), and rejected when the tangent
turns too fast.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from . import floquet
from .collocation import (
    CollocationOptions,
    PeriodicOrbit,
    System,
    _amplitude,
    _build_orbit,
    _system,
    periodic_orbit,
)
from .errors import ConvergenceError, ParameterError, check_finite, check_omega, check_positive
from .model import NX, PARAMETERS
from .params import DESIGN_FIELDS, Design
from .special import SpecialPoint

PARAM_INDEX = {name: i for i, name in enumerate(PARAMETERS)}


@dataclass(frozen=True)
class ContinuationOptions:
    """How a branch is followed.

    Parameters
    ----------
    ds0, ds_min, ds_max : float
        Initial, smallest and largest arclength step in (x_0, lambda), > 0.
    max_steps : int
        Step limit (the branch records ``stop_reason="max_steps"``).
    newton_tol : float
        Corrector tolerance on the scaled residual.
    newton_max_iter : int
        Corrector iterations before a step is retried smaller.
    max_angle : float
        Largest angle [rad] between successive tangents before a step is
        rejected and retried smaller.
    psi_fraction : float
        A test function that approaches zero may change by at most this
        fraction of its value in one step (resolves close pairs of folds).
    psi_small : float
        The cap applies once |psi| is below this.
    ds_floor : float
        The step cap from ``psi_fraction`` never goes below this.
    locate_tol : float
        Location tolerance of special points in the parameter.
    locate_max_iter : int
    detect : tuple of str
        Kinds to detect, from "LP", "PD", "NS", "BP".
    collocation : CollocationOptions
        Mesh and Newton options; the mesh (fixed along a branch) is chosen
        for the longest period on the branch.
    """

    ds0: float = 0.01
    ds_min: float = 1e-8
    ds_max: float = 0.1
    max_steps: int = 20000
    newton_tol: float = 1e-11
    newton_max_iter: int = 7
    max_angle: float = 0.2
    psi_fraction: float = 0.8
    psi_small: float = 0.1
    ds_floor: float = 2e-6
    locate_tol: float = 1e-10
    locate_max_iter: int = 40
    detect: tuple = ("LP", "PD", "NS", "BP")
    collocation: CollocationOptions = field(default_factory=CollocationOptions)

    def __post_init__(self) -> None:
        for name in ("ds0", "ds_min", "ds_max", "newton_tol", "max_angle", "psi_fraction", "psi_small",
                     "ds_floor", "locate_tol"):
            check_positive(name, getattr(self, name))
        if not self.ds_min <= self.ds0 <= self.ds_max:
            raise ParameterError("ds0", self.ds0, f"[ds_min, ds_max] = [{self.ds_min}, {self.ds_max}]")
        for name in ("max_steps", "newton_max_iter", "locate_max_iter"):
            if int(getattr(self, name)) < 1:
                raise ParameterError(name, getattr(self, name), ">= 1")
        bad = set(self.detect) - {"LP", "PD", "NS", "BP"}
        if bad:
            raise ParameterError("detect", sorted(bad), 'a subset of ("LP", "PD", "NS", "BP")')


@dataclass(frozen=True)
class Branch:
    """A branch of periodic responses.

    Attributes
    ----------
    design : Design
        The design at the start (the continuation parameter varies along
        the branch if it is a design parameter).
    parameter : str
        "omega" or a design field.
    k : int
        Period multiple of the orbits (2 on a period-doubled branch).
    values : ndarray
        The parameter along the branch.
    omega : ndarray
        Omega along the branch (constant when another parameter varies).
    amplitude : ndarray
        max |v| per point (on the collocation polynomial, error O(h^5);
        special points carry the refined amplitude).
    norm : ndarray
        RMS of v per point.
    stable : ndarray of bool
    multipliers : (n, 2) complex ndarray
    x0 : (n, 2) ndarray
        State at t = 0 per point.
    special_points : list of SpecialPoint
        Located points, sorted along the branch.
    stop_reason : str
        Why the branch ended ("reached omega=3", "max_steps", ...).
    steps, rejected : int
        Accepted and rejected steps.
    wall_time : float
        Seconds.
    options : ContinuationOptions
    """

    design: Design
    parameter: str
    k: int
    values: np.ndarray
    omega: np.ndarray
    amplitude: np.ndarray
    norm: np.ndarray
    stable: np.ndarray
    multipliers: np.ndarray
    x0: np.ndarray
    special_points: list
    stop_reason: str
    steps: int
    rejected: int
    wall_time: float
    options: ContinuationOptions = field(repr=False)
    states: np.ndarray = field(repr=False)
    stages: np.ndarray = field(repr=False)

    def __len__(self) -> int:
        return len(self.values)

    def design_at(self, i: int) -> Design:
        """The design of point i (differs from ``design`` for design parameters)."""
        if self.parameter == "omega":
            return self.design
        return self.design.replace(**{self.parameter: float(self.values[i])})

    def orbit(self, i: int) -> PeriodicOrbit:
        """Rebuild the PeriodicOrbit of point i (multipliers recomputed)."""
        i = int(i) % len(self)
        d = self.design_at(i)
        ncol = self.stages.shape[2] // NX
        system = _system(d.variant, ncol, self.states.shape[1], self.k)
        p = np.array(d.vector(self.omega[i]))
        lin = system.linearize(self.states[i], self.stages[i], p)
        return _build_orbit(system, d, float(self.omega[i]), self.states[i], self.stages[i], lin,
                            [lin.residual_norm(system.period(p[-1]))], 0, self.options.collocation)

    def points(self, kind: str) -> list:
        """The special points of one kind."""
        return [sp for sp in self.special_points if sp.kind == kind]

    def as_dict(self) -> dict:
        return {
            "design": self.design.as_dict(), "parameter": self.parameter, "k": self.k,
            "values": self.values, "omega": self.omega, "amplitude": self.amplitude,
            "norm": self.norm, "stable": self.stable.astype(bool).tolist(),
            "multipliers": [[[float(z.real), float(z.imag)] for z in row] for row in self.multipliers],
            "special_points": [sp.as_dict() for sp in self.special_points],
            "stop_reason": self.stop_reason, "steps": self.steps, "rejected": self.rejected,
            "wall_time": self.wall_time,
        }


# ---------------------------------------------------------------------------
# The point-level machinery
# ---------------------------------------------------------------------------


@dataclass
class _Point:
    x: np.ndarray          # (N, 2)
    K: np.ndarray          # (N, 2m)
    p: np.ndarray          # (NP,)
    lin: object
    Ps: np.ndarray         # (N+1, 2, 2) prefix transfer products
    S: np.ndarray          # (N+1, 2) parameter sensitivity of the mesh states
    M: np.ndarray
    tangent: np.ndarray | None = None  # (3,) in (x_0, lambda), unit
    iterations: int = 0

    def y(self, ip: int) -> np.ndarray:
        return np.array([self.x[0, 0], self.x[0, 1], self.p[ip]])


class _Tracker:
    """Corrector, tangent and predictor for one system and parameter."""

    def __init__(self, system: System, ip: int, opts: ContinuationOptions) -> None:
        self.system = system
        self.ip = ip
        self.opts = opts

    def _prefix(self, lin):
        g = lin.G[:, :, self.ip]
        Ps, Q = floquet.affine_prefix(lin.Phi, np.stack([lin.c, g], axis=2))
        return Ps, Q

    def correct(self, x, K, p, n, y_pred, max_iter=None) -> _Point:
        """Newton on [G = 0; n . (y - y_pred) = 0] (n, y_pred in (x_0, lambda))."""
        ip, system = self.ip, self.system
        x, K, p = x.copy(), K.copy(), p.copy()
        hist = []
        max_iter = self.opts.newton_max_iter if max_iter is None else max_iter
        for it in range(max_iter + 1):
            if p[-1] <= 0 or not np.all(np.isfinite(p)):
                raise ConvergenceError("corrector left the domain (Omega <= 0)", it, hist)
            lin = system.linearize(x, K, p)
            Ps, Q = self._prefix(lin)
            y = np.array([x[0, 0], x[0, 1], p[ip]])
            ra = float(n @ (y - y_pred))
            r = max(lin.residual_norm(system.period(p[-1])), abs(ra))
            hist.append(r)
            if not math.isfinite(r) or (it > 0 and r > 1e4 * max(hist[0], 1e-12)):
                raise ConvergenceError("corrector diverged", it, hist)
            if r < self.opts.newton_tol:
                return _Point(x, K, p, lin, Ps, Q[:, :, 1], Ps[-1], iterations=it)
            if it == max_iter:
                break
            M = Ps[-1]
            qN, sN = Q[-1, :, 0], Q[-1, :, 1]
            A = np.zeros((3, 3))
            A[:2, :2] = M - np.eye(NX)
            A[:2, 2] = sN
            A[2] = n
            d = np.linalg.solve(A, np.concatenate([-qN, [-ra]]))
            dx0, dl = d[:2], d[2]
            dx = Ps[:-1] @ dx0 + Q[:-1, :, 0] + Q[:-1, :, 1] * dl
            dK = -(lin.a + np.einsum("jab,jb->ja", lin.B, dx) + lin.E[:, :, ip] * dl)
            x += dx
            K += dK
            p[ip] += dl
        raise ConvergenceError("corrector did not converge", max_iter, hist)

    def tangent(self, pt: _Point, ref: np.ndarray | None) -> np.ndarray:
        """Unit null vector of [M - I, s_N], oriented along ``ref``."""
        A = np.zeros((2, 3))
        A[:, :2] = pt.M - np.eye(NX)
        A[:, 2] = pt.S[-1]
        t = np.cross(A[0], A[1])
        nt = np.linalg.norm(t)
        if nt == 0.0 or not np.isfinite(nt):
            # [M - I, s] rank-deficient: a branch point; fall back to SVD.
            t = np.linalg.svd(A)[2][-1]
            nt = 1.0
        t = t / nt
        if ref is not None and float(t @ ref) < 0:
            t = -t
        return t

    def predict(self, pt: _Point, ds: float):
        """Predicted (x, K, p) a step ds along the tangent."""
        t = pt.tangent
        dx = pt.Ps[:-1] @ t[:2] + pt.S[:-1] * t[2]
        dK = -(np.einsum("jab,jb->ja", pt.lin.B, dx) + pt.lin.E[:, :, self.ip] * t[2])
        p = pt.p.copy()
        p[self.ip] += ds * t[2]
        return pt.x + ds * dx, pt.K + ds * dK, p

    def step_to(self, pt: _Point, ds: float) -> _Point:
        x, K, p = self.predict(pt, ds)
        y_pred = pt.y(self.ip) + ds * pt.tangent
        return self.correct(x, K, p, pt.tangent, y_pred)

    def at_value(self, pt: _Point, value: float) -> _Point:
        """The branch point with lambda = value near pt (natural constraint)."""
        t = pt.tangent
        ds = (value - pt.p[self.ip]) / t[2] if abs(t[2]) > 1e-12 else 0.0
        x, K, p = self.predict(pt, ds)
        y_pred = np.array([0.0, 0.0, value])
        return self.correct(x, K, p, np.array([0.0, 0.0, 1.0]), y_pred, max_iter=20)


# ---------------------------------------------------------------------------
# Special points
# ---------------------------------------------------------------------------


def _locate(tr: _Tracker, a: _Point, b: _Point, ds: float, fa: float, fb: float, key: str,
            opts: ContinuationOptions) -> tuple[_Point, float]:
    """Illinois iteration on the test function ``key`` along a's tangent.

    Each iterate is a corrected branch point at arclength s from ``a`` (the
    pseudo-arclength constraint of the step a -> b).  Returns the point and
    a bound on its error in the parameter: the bracket's spread in lambda
    plus the curvature term 0.5 |dlambda/ds(b) - dlambda/ds(a)| |s_b - s_a|
    (at a fold lambda is stationary, so the spread alone would understate it).
    """
    ip = tr.ip
    sa, sb = 0.0, ds
    la, lb = a.p[ip], b.p[ip]
    ta, tb = a.tangent[2], b.tangent[2]
    side = 0
    for _ in range(opts.locate_max_iter):
        s = sb - fb * (sb - sa) / (fb - fa) if fb != fa else 0.5 * (sa + sb)
        if not (min(sa, sb) < s < max(sa, sb)):
            s = 0.5 * (sa + sb)
        x, K, p = tr.predict(a, s)
        pt = tr.correct(x, K, p, a.tangent, a.y(ip) + s * a.tangent, max_iter=12)
        pt.tangent = tr.tangent(pt, a.tangent)
        f = floquet.event_functions(pt.M)[key]
        lam, tl = pt.p[ip], pt.tangent[2]
        if f == 0.0:
            return pt, 4 * np.finfo(float).eps * max(1.0, abs(lam))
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
        # never below the resolution of lambda itself in floating point
        prec = max(abs(la - lb) + 0.5 * abs(tb - ta) * abs(sb - sa),
                   4 * np.finfo(float).eps * max(1.0, abs(lam)))
        # lambda is accurate long before the point itself at a fold (lambda is
        # stationary there): also ask for a small arclength bracket, so the
        # returned orbit has its multiplier at +-1 to ~1e-8.
        if prec < opts.locate_tol and abs(sb - sa) < 1e-8:
            return pt, prec
    raise ConvergenceError(f"{key} location did not converge (bracket {abs(la - lb):.1e})",
                           opts.locate_max_iter, [abs(la - lb)])


def _make_special(tr: _Tracker, pt: _Point, kind: str, prec: float, index: int,
                  design: Design, parameter: str, opts: ContinuationOptions) -> SpecialPoint:
    d = _design_at(design, parameter, pt.p)
    orb = _build_orbit(tr.system, d, float(pt.p[-1]), pt.x, pt.K, pt.lin,
                       [pt.lin.residual_norm(tr.system.period(pt.p[-1]))], pt.iterations,
                       opts.collocation)
    return SpecialPoint(kind=kind, omega=float(pt.p[-1]), amplitude=orb.amplitude,
                        multipliers=orb.multipliers, parameter=parameter,
                        value=float(pt.p[tr.ip]), precision=float(prec), index=index,
                        source="continuation", orbit=orb)


def _design_at(design: Design, parameter: str, p: np.ndarray) -> Design:
    if parameter == "omega":
        return design
    return design.replace(**{parameter: float(p[PARAM_INDEX[parameter]])})


# ---------------------------------------------------------------------------
# The continuation loop
# ---------------------------------------------------------------------------


def _continue(tr: _Tracker, start: _Point, lo: float, hi: float, design: Design,
              parameter: str, opts: ContinuationOptions, stop=None, progress=None,
              stop_on: tuple = ()):
    t0 = time.perf_counter()
    ip = tr.ip
    pts = [start]
    specials: list[SpecialPoint] = []
    ds = opts.ds0
    rejected = 0
    reason = "max_steps"
    cur = start
    psi_prev = floquet.event_functions(cur.M)
    dpsi_rate: dict[str, float] = {}
    approaching: dict[str, bool] = {}
    for _ in range(opts.max_steps):
        # cap the step so that no test function is stepped over (close pairs)
        cap = opts.ds_max
        for key, rate in dpsi_rate.items():
            val = psi_prev[key]
            # Only a small test function that is heading for zero limits the
            # step: psi_LP >= (1 - sqrt(det M))^2 for a complex pair, so large
            # values (which oscillate fast at low Omega) cannot hide a zero.
            if rate > 0 and np.isfinite(val) and abs(val) < opts.psi_small and approaching[key]:
                cap = min(cap, max(opts.psi_fraction * abs(val) / rate, opts.ds_floor))
        ds_try = min(ds, cap)
        try:
            new = tr.step_to(cur, ds_try)
        except (ConvergenceError, np.linalg.LinAlgError):
            ds = ds_try * 0.5
            rejected += 1
            if ds < opts.ds_min:
                reason = (f"corrector failed at the minimum step near {parameter}="
                          f"{cur.p[ip]:.8g}")
                break
            continue
        new.tangent = tr.tangent(new, cur.tangent)
        angle = math.acos(min(1.0, abs(float(new.tangent @ cur.tangent))))
        if angle > opts.max_angle and ds_try > 4 * opts.ds_min:
            ds = ds_try * 0.5
            rejected += 1
            continue
        psi_new = floquet.event_functions(new.M)
        # detection: sign changes between the accepted points
        found = []
        for key in ("LP", "PD", "NS"):
            a, b = psi_prev[key], psi_new[key]
            if not (np.isfinite(a) and np.isfinite(b)) or np.sign(a) == np.sign(b):
                continue
            if key == "LP":
                kind = "LP" if np.sign(cur.tangent[2]) != np.sign(new.tangent[2]) else "BP"
            else:
                kind = key
            if kind not in opts.detect:
                continue
            try:
                loc, prec = _locate(tr, cur, new, ds_try, a, b, key, opts)
            except ConvergenceError as exc:
                reason = f"could not locate a {kind} near {parameter}={cur.p[ip]:.8g}: {exc}"
                found = None
                break
            found.append(_make_special(tr, loc, kind, prec, len(pts) - 1, design, parameter, opts))
        if found is None:
            break
        found.sort(key=lambda sp: abs(sp.value - cur.p[ip]))
        specials.extend(found)
        hit = [sp for sp in found if sp.kind in stop_on]
        if hit:
            reason = f"stopped at the first {hit[0].kind} ({parameter}={hit[0].value:.10g})"
            pts.append(new)
            break
        for key in ("LP", "PD"):
            dpsi_rate[key] = abs(psi_new[key] - psi_prev[key]) / ds_try
            approaching[key] = abs(psi_new[key]) < abs(psi_prev[key])
        pts.append(new)
        if progress is not None:
            progress(new.p[ip])
        psi_prev = psi_new
        cur = new
        # step adaptation from the corrector's effort
        if new.iterations <= 2:
            ds = min(ds_try * 1.6, opts.ds_max)
        elif new.iterations >= 5:
            ds = max(ds_try * 0.6, opts.ds_min)
        else:
            ds = ds_try
        lam = new.p[ip]
        if lam > hi or lam < lo:
            bound = hi if lam > hi else lo
            prev = pts[-2]
            try:
                end = tr.at_value(prev, bound)
                end.tangent = tr.tangent(end, prev.tangent)
                pts[-1] = end
                specials = [sp for sp in specials if lo <= sp.value <= hi]
            except ConvergenceError:
                pass
            reason = f"reached {parameter}={bound:g}"
            break
        if stop is not None:
            msg = stop(new)
            if msg:
                reason = msg
                break
    return pts, specials, reason, rejected, time.perf_counter() - t0


def _branch_from(pts, specials, reason, rejected, wall, tr: _Tracker, design: Design,
                 parameter: str, opts: ContinuationOptions) -> Branch:
    ip = tr.ip
    n = len(pts)
    mults = np.array([floquet.multipliers(pt.M) for pt in pts])
    amps = np.empty(n)
    norms = np.empty(n)
    for i, pt in enumerate(pts):
        amps[i], norms[i] = _amplitude(tr.system.mesh, pt.x, pt.K, tr.system.ncol)
    values = np.array([pt.p[ip] for pt in pts])
    # sort special points along the branch (by index, then by arclength order)
    specials = sorted(specials, key=lambda sp: (sp.index, 0))
    for kind in ("LP", "PD", "NS", "BP"):
        for j, sp in enumerate([s for s in specials if s.kind == kind]):
            object.__setattr__(sp, "label", f"{kind}{j + 1}")
    return Branch(
        design=design, parameter=parameter, k=tr.system.k, values=values,
        omega=np.array([pt.p[-1] for pt in pts]), amplitude=amps, norm=norms,
        stable=np.all(np.abs(mults) < 1.0, axis=1), multipliers=mults,
        x0=np.array([pt.x[0] for pt in pts]), special_points=specials, stop_reason=reason,
        steps=n - 1, rejected=rejected, wall_time=wall, options=opts,
        states=np.array([pt.x for pt in pts]), stages=np.array([pt.K for pt in pts]))


def _start_point(tr: _Tracker, orbit: PeriodicOrbit, ip: int, direction: float) -> _Point:
    x = orbit.mesh_x[:-1].copy()
    K = orbit.stages.reshape(orbit.ntst, -1).copy()
    p = np.array(orbit.design.vector(orbit.omega))
    pt = tr.correct(x, K, p, np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, p[ip]]), max_iter=20)
    pt.tangent = tr.tangent(pt, np.array([0.0, 0.0, direction]))
    return pt


def _check_range(name: str, rng, lower: float = 0.0) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in rng)
    except (TypeError, ValueError):
        raise ParameterError(name, rng, "a pair (lo, hi)") from None
    check_finite(name, lo)
    check_finite(name, hi)
    if not lower <= lo < hi:
        raise ParameterError(name, rng, f"lo < hi with lo >= {lower}")
    return lo, hi


def frequency_response(design: Design, omega: tuple[float, float] = (0.3, 3.0),
                       options: ContinuationOptions | None = None, k: int = 1,
                       start: PeriodicOrbit | None = None, progress=None) -> Branch:
    """Continue the periodic response in Omega over ``omega = (lo, hi)``.

    Starts from the orbit at ``lo`` (linear guess; or ``start``), follows the
    branch by pseudo-arclength through folds, and locates every LP, PD and NS
    to ``options.locate_tol`` in Omega.

    Parameters
    ----------
    design : Design
    omega : (float, float)
        Range 0 < lo < hi.
    options : ContinuationOptions, optional
    k : int
        Period multiple (1: the ordinary response).
    start : PeriodicOrbit, optional
        Start orbit (its omega is the start; the range is still [lo, hi]).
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
    """
    if not isinstance(design, Design):
        raise ParameterError("design", design, "a cranksynth.Design")
    lo, hi = _check_range("omega", omega, lower=0.0)
    check_omega(lo, "omega")
    opts = options or ContinuationOptions()
    ntst = opts.collocation.intervals(2 * math.pi * k / lo, design.xi)
    col = replace(opts.collocation, ntst=ntst)
    opts = replace(opts, collocation=col)
    system = _system(design.variant, col.ncol, ntst, int(k))
    tr = _Tracker(system, PARAM_INDEX["omega"], opts)
    if start is None:
        start = periodic_orbit(design, lo, options=col, k=k)
    elif start.ntst != ntst or start.k != k:
        start = periodic_orbit(design, start.omega, guess=start, options=col, k=k)
    pt = _start_point(tr, start, tr.ip, +1.0)
    pts, specials, reason, rej, wall = _continue(tr, pt, lo, hi, design, "omega", opts,
                                                 progress=progress)
    return _branch_from(pts, specials, reason, rej, wall, tr, design, "omega", opts)


def continuation(design: Design, parameter: str, range: tuple[float, float], omega: float,
                 start: PeriodicOrbit | None = None, direction: float = 1.0,
                 options: ContinuationOptions | None = None, k: int = 1, progress=None) -> Branch:
    """Continue the periodic response in a design parameter at fixed Omega.

    Parameters
    ----------
    design : Design
        The start design; ``getattr(design, parameter)`` must lie in ``range``.
    parameter : {"S", "xi", "mu2", "mu3", "mu4"}
    range : (float, float)
        Bounds of the parameter (inside its valid domain).
    omega : float
        The fixed frequency ratio.
    direction : float
        +1 to start towards ``hi``, -1 towards ``lo``.

    Returns
    -------
    Branch
        With ``parameter`` and ``values`` the design parameter.
    """
    if parameter not in DESIGN_FIELDS:
        raise ParameterError("parameter", parameter, f"one of {DESIGN_FIELDS} (or use frequency_response)")
    if not isinstance(design, Design):
        raise ParameterError("design", design, "a cranksynth.Design")
    lo, hi = _check_range("range", range, lower=0.0)
    if parameter == "xi" and hi >= 1.0:
        raise ParameterError("range", range, "within (0, 1) for xi")
    val = getattr(design, parameter)
    if not lo <= val <= hi:
        raise ParameterError(parameter, val, f"[{lo}, {hi}] (the continuation range)")
    omega = check_omega(omega)
    opts = options or ContinuationOptions()
    ntst = opts.collocation.intervals(2 * math.pi * k / omega,
                                      hi if parameter == "xi" else design.xi)
    col = replace(opts.collocation, ntst=ntst)
    opts = replace(opts, collocation=col)
    system = _system(design.variant, col.ncol, ntst, int(k))
    ip = PARAM_INDEX[parameter]
    tr = _Tracker(system, ip, opts)
    if start is None or start.ntst != ntst:
        start = periodic_orbit(design, omega, guess=start, options=col, k=k)
    pt = _start_point(tr, start, ip, float(np.sign(direction) or 1.0))
    pts, specials, reason, rej, wall = _continue(tr, pt, lo, hi, design, parameter, opts,
                                                 progress=progress)
    return _branch_from(pts, specials, reason, rej, wall, tr, design, parameter, opts)


def period_doubled_branch(point: SpecialPoint, omega: tuple[float, float] | None = None,
                          options: ContinuationOptions | None = None, delta: float = 1e-3,
                          progress=None) -> Branch:
    """Switch at a period doubling onto the period-2T branch and continue it.

    At a PD the T-periodic orbit, seen as a 2T-periodic one, sits at a
    pitchfork of the 2T problem.  The new branch starts from
    ``x_PD(t) + delta q(t)``, with ``q`` the Floquet eigenfunction of the
    multiplier -1 (``q(t + T) = -q(t)``), and is continued in Omega until it
    leaves ``omega`` or rejoins the T-periodic branch (at another PD).

    Parameters
    ----------
    point : SpecialPoint
        A PD located by :func:`frequency_response` (``point.orbit`` is used).
    omega : (float, float), optional
        Range; default (0.5 * Omega_PD, 1.5 * Omega_PD).
    delta : float
        Size of the initial offset along q (in x_0).

    Returns
    -------
    Branch
        With ``k = 2 * point.orbit.k``; the first point is the PD itself.
    """
    if point.kind != "PD" or point.orbit is None or point.parameter != "omega":
        raise ParameterError("point", point.kind, "a PD of a frequency response (with its orbit)")
    orb: PeriodicOrbit = point.orbit
    lo, hi = _check_range("omega", omega if omega is not None
                          else (0.5 * orb.omega, 1.5 * orb.omega))
    opts = options or ContinuationOptions()
    N = orb.ntst
    col = replace(opts.collocation, ntst=2 * N)
    opts = replace(opts, collocation=col)
    k2 = 2 * orb.k
    system = _system(orb.design.variant, orb.ncol, 2 * N, k2)
    tr = _Tracker(system, PARAM_INDEX["omega"], opts)
    x1 = orb.mesh_x[:-1]
    K1 = orb.stages.reshape(N, -1)
    # Two copies of the orbit on the doubled mesh: stages are dx/dtau, and the
    # doubled period doubles them.
    x2 = np.vstack([x1, x1])
    K2 = 2.0 * np.vstack([K1, K1])
    p = np.array(orb.design.vector(orb.omega))
    lin = system.linearize(x2, K2, p)
    Ps, _ = floquet.affine_prefix(lin.Phi, np.zeros((2 * N, NX)))
    ev, evec = np.linalg.eig(orb.monodromy)
    i = int(np.argmin(np.abs(ev + 1.0)))
    w = np.real(evec[:, i])
    w /= np.linalg.norm(w)
    q = Ps[:-1] @ w
    qK = -np.einsum("jab,jb->ja", lin.B, q)
    ncomp = np.array([w[0], w[1], 0.0])
    last_err = None
    for sgn in (1.0, -1.0):
        for d in (delta, 3 * delta, 0.3 * delta, 10 * delta):
            y_pred = np.array([x2[0, 0] + sgn * d * w[0], x2[0, 1] + sgn * d * w[1], p[-1]])
            try:
                pt = tr.correct(x2 + sgn * d * q, K2 + sgn * d * qK, p, ncomp, y_pred, max_iter=20)
            except ConvergenceError as exc:
                last_err = exc
                continue
            if _odd_part(pt.x) > 1e-3 * d:
                break
        else:
            continue
        break
    else:
        raise ConvergenceError(f"could not switch onto the period-doubled branch at Omega="
                               f"{orb.omega:.8g}: {last_err}")
    pd_pt = tr.correct(x2, K2, p, np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, p[-1]]), max_iter=5)
    pt.tangent = tr.tangent(pt, None)
    # orient away from the PD, in the direction of the offset
    if float(pt.tangent @ (pt.y(tr.ip) - pd_pt.y(tr.ip))) < 0:
        pt.tangent = -pt.tangent
    pd_pt.tangent = pt.tangent

    # The doubled orbit's odd part x(t) - x(t + T), projected on the initial
    # offset direction, is a signed distance from the period-1 branch: where the
    # 2T branch comes back to the T-branch (at another PD, a pitchfork of the
    # 2T problem) it passes through zero and changes sign.
    n_half = N
    direction = w.copy()

    def signed_odd(x: np.ndarray) -> float:
        return float((x[0] - x[n_half]) @ direction)

    sign0 = np.sign(signed_odd(pt.x))

    def rejoined(cur: _Point) -> str:
        if np.sign(signed_odd(cur.x)) != sign0:
            return f"rejoined the period-{orb.k} branch near Omega={cur.p[-1]:.8g}"
        return ""

    pts, specials, reason, rej, wall = _continue(tr, pt, lo, hi, orb.design, "omega", opts,
                                                 stop=rejoined, progress=progress)
    # the period-1 orbit's own PD shows up as a BP/LP of the 2T problem; keep
    # only points away from the start
    pts = [pd_pt] + pts
    return _branch_from(pts, specials, reason, rej, wall, tr, orb.design, "omega", opts)


def _odd_part(x: np.ndarray) -> float:
    """max |x(t) - x(t + P/2)| over the mesh of a doubled-period orbit."""
    n = x.shape[0] // 2
    return float(np.abs(x[:n] - x[n:]).max())
