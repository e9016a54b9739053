"""Two-parameter curves of folds and period doublings; the instability width.

A fold (LP) or period doubling (PD) of the periodic response is a regular
solution of the extended system ``[G(X, Omega, q) = 0, psi(X, Omega, q) = 0]``
with ``psi = det(M - I)`` (LP) or ``det(M + I)`` (PD).  It is continued by
pseudo-arclength in ``(x_0, Omega, q)`` for a design parameter q; the
derivatives of psi with respect to every unknown are exact
(:mod:`cranksynth.sensitivity`), so the bordered Newton corrector converges
quadratically and each linear solve is 4 x 4 after condensation.

The PD curve in (Omega, xi) is the boundary of the main nose of instability
(Figs. 4.1, 4.9, 4.14 of the dissertation): continued from PD1 towards small
xi it turns at the tongue's tip (the least xi at which the damped rod can be
parametrically unstable) and comes back as PD2.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from . import sensitivity as sens
from .collocation import CollocationOptions, _amplitude, _system, periodic_orbit
from .continuation import (
    PARAM_INDEX,
    ContinuationOptions,
    _check_range,
    _continue,
    _start_point,
    _Tracker,
)
from .errors import ConvergenceError, ParameterError, check_omega
from .model import NX
from .params import DESIGN_FIELDS, Design
from .special import SpecialPoint


@dataclass(frozen=True)
class TongueOptions:
    """How LP/PD curves are followed.

    Parameters
    ----------
    ds0, ds_min, ds_max : float
        Arclength steps in (x_0, Omega, q).
    max_steps : int
    newton_tol : float
    newton_max_iter : int
    max_angle : float
        Largest turn of the tangent per step [rad].
    omega_min : float
        Smallest Omega the curve may reach (sets the mesh), > 0.
    collocation : CollocationOptions
    """

    ds0: float = 0.005
    ds_min: float = 1e-7
    ds_max: float = 0.03
    max_steps: int = 2000
    newton_tol: float = 1e-10
    newton_max_iter: int = 8
    max_angle: float = 0.15
    omega_min: float | None = None
    collocation: CollocationOptions = field(default_factory=CollocationOptions)


@dataclass(frozen=True)
class Curve:
    """A curve of LP or PD points in the (Omega, parameter) plane.

    Attributes
    ----------
    kind : {"LP", "PD"}
    parameter : str
    omega, values : ndarray
        The curve.
    amplitude : ndarray
        max |v| of the orbit at each point (polynomial value).
    turning_points : list of (omega, value)
        Where the parameter is extremal along the curve (the tip of the
        instability tongue; a cusp of the fold curves), located by an Illinois
        iteration on the tangent's parameter component (arclength bracket
        < 1e-11, so the value is accurate to the discretization).
    stop_reason : str
    design : Design
        The design at the start.
    """

    kind: str
    parameter: str
    omega: np.ndarray
    values: np.ndarray
    amplitude: np.ndarray
    turning_points: list
    stop_reason: str
    design: Design
    wall_time: float = 0.0

    def as_dict(self) -> dict:
        return {"kind": self.kind, "parameter": self.parameter, "omega": self.omega,
                "values": self.values, "amplitude": self.amplitude,
                "turning_points": [list(tp) for tp in self.turning_points],
                "stop_reason": self.stop_reason, "design": self.design.as_dict(),
                "wall_time": self.wall_time}


@dataclass
class _EPoint:
    x: np.ndarray
    K: np.ndarray
    p: np.ndarray
    lin: object
    cond: object
    tangent: np.ndarray | None = None
    iterations: int = 0

    def y(self, iq: int) -> np.ndarray:
        return np.array([self.x[0, 0], self.x[0, 1], self.p[-1], self.p[iq]])


class _Extended:
    """Corrector and tangent of the extended system in (x_0, Omega, q)."""

    def __init__(self, system, kind: str, iq: int, opts: TongueOptions) -> None:
        self.system, self.kind, self.iq, self.opts = system, kind, iq, opts
        self.cols = [PARAM_INDEX["omega"], iq]

    def _jac(self, x, K, p, lin, cond):
        M = cond.Ps[-1]
        part = sens.monodromy_partials(self.system, lin, x, K, p, sens.dgdM(self.kind, M))
        const, a, b = sens.row(lin, cond, part)
        psi = float(np.linalg.det(M - np.eye(NX)) if self.kind == "LP" else np.linalg.det(M + np.eye(NX)))
        J = np.zeros((3, 4))
        J[:2, :2] = M - np.eye(NX)
        J[:2, 2:] = cond.S[-1][:, self.cols]
        J[2, :2] = a
        J[2, 2:] = b[self.cols]
        rhs = np.concatenate([-cond.q[-1], [-(psi + const)]])
        return J, rhs, psi

    def correct(self, x, K, p, n, y_pred, max_iter=None) -> _EPoint:
        x, K, p = x.copy(), K.copy(), p.copy()
        hist = []
        max_iter = max_iter or self.opts.newton_max_iter
        for it in range(max_iter + 1):
            if p[-1] <= 0 or p[self.iq] < 0 or (self.iq == 1 and p[1] >= 1):
                raise ConvergenceError("extended corrector left the parameter domain", it, hist)
            lin = self.system.linearize(x, K, p)
            cond = sens.condense(lin)
            J, rhs, psi = self._jac(x, K, p, lin, cond)
            y = np.array([x[0, 0], x[0, 1], p[-1], p[self.iq]])
            ra = float(n @ (y - y_pred))
            r = max(lin.residual_norm(self.system.period(p[-1])), abs(psi), abs(ra))
            hist.append(r)
            if not math.isfinite(r) or (it > 1 and r > 1e3 * max(hist[0], 1e-10)):
                raise ConvergenceError("extended corrector diverged", it, hist)
            if r < self.opts.newton_tol:
                return _EPoint(x, K, p, lin, cond, iterations=it)
            if it == max_iter:
                break
            A = np.vstack([J, n])
            d = np.linalg.solve(A, np.concatenate([rhs, [-ra]]))
            dp = np.zeros_like(p)
            dp[self.cols] = d[2:]
            dx = cond.Ps[:-1] @ d[:2] + cond.q[:-1] + cond.S[:-1] @ dp
            dK = -(lin.a + np.einsum("jab,jb->ja", lin.B, dx) + lin.E @ dp)
            x += dx
            K += dK
            p += dp
        raise ConvergenceError(f"{self.kind}-curve corrector did not converge", max_iter, hist)

    def tangent(self, pt: _EPoint, ref) -> np.ndarray:
        J, _, _ = self._jac(pt.x, pt.K, pt.p, pt.lin, pt.cond)
        t = np.linalg.svd(J)[2][-1]
        if ref is not None and float(t @ ref) < 0:
            t = -t
        return t

    def predict(self, pt: _EPoint, ds: float):
        t = pt.tangent
        dp = np.zeros_like(pt.p)
        dp[self.cols] = t[2:]
        dx = pt.cond.Ps[:-1] @ t[:2] + pt.cond.S[:-1] @ dp
        dK = -(np.einsum("jab,jb->ja", pt.lin.B, dx) + pt.lin.E @ dp)
        return pt.x + ds * dx, pt.K + ds * dK, pt.p + ds * dp


def _locate_turning(ext: _Extended, a: _EPoint, b: _EPoint, ds: float, tol: float = 1e-11,
                    max_iter: int = 40) -> _EPoint:
    """The point between a and b where the parameter is extremal along the curve.

    Illinois iteration in arclength on the parameter component of the tangent
    (it changes sign there); each iterate is a corrected curve point.  The
    parameter is stationary at the turning point, so its error is quadratic in
    the arclength bracket, which is driven below ``tol``.
    """
    iq = 3
    sa, sb = 0.0, ds
    fa, fb = a.tangent[iq], b.tangent[iq]
    side = 0
    best = b
    for _ in range(max_iter):
        s = sb - fb * (sb - sa) / (fb - fa) if fb != fa else 0.5 * (sa + sb)
        if not (min(sa, sb) < s < max(sa, sb)):
            s = 0.5 * (sa + sb)
        x, K, p = ext.predict(a, s)
        pt = ext.correct(x, K, p, a.tangent, a.y(ext.iq) + s * a.tangent, max_iter=12)
        pt.tangent = ext.tangent(pt, a.tangent)
        f = pt.tangent[iq]
        best = pt
        if f == 0.0:
            break
        if np.sign(f) == np.sign(fa):
            sa, fa = s, f
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            sb, fb = s, f
            if side == 1:
                fa *= 0.5
            side = 1
        if abs(sb - sa) < tol:
            break
    return best


def _curve_one_way(ext: _Extended, start: _EPoint, q_range, omega_range, opts: TongueOptions):
    pts = [start]
    turning: list[tuple[float, float]] = []
    ds = opts.ds0
    reason = "max_steps"
    cur = start
    for _ in range(opts.max_steps):
        x, K, p = ext.predict(cur, ds)
        try:
            new = ext.correct(x, K, p, cur.tangent, cur.y(ext.iq) + ds * cur.tangent)
            new.tangent = ext.tangent(new, cur.tangent)
        except (ConvergenceError, np.linalg.LinAlgError):
            ds *= 0.5
            if ds < opts.ds_min:
                reason = f"corrector failed at the minimum step near Omega={cur.p[-1]:.8g}"
                break
            continue
        angle = math.acos(min(1.0, abs(float(new.tangent @ cur.tangent))))
        if angle > opts.max_angle and ds > 4 * opts.ds_min:
            ds *= 0.5
            continue
        if np.sign(new.tangent[3]) != np.sign(cur.tangent[3]):
            try:
                tp = _locate_turning(ext, cur, new, ds)
                turning.append((float(tp.p[-1]), float(tp.p[ext.iq])))
            except (ConvergenceError, np.linalg.LinAlgError):
                # keep the better of the two bracketing points rather than nothing
                q0, q1 = cur.p[ext.iq], new.p[ext.iq]
                pick = cur if abs(cur.tangent[3]) < abs(new.tangent[3]) else new
                turning.append((float(pick.p[-1]), float(q0 if pick is cur else q1)))
        pts.append(new)
        cur = new
        ds = min(ds * 1.5, opts.ds_max) if new.iterations <= 3 else max(ds * 0.7, opts.ds_min)
        q, om = new.p[ext.iq], new.p[-1]
        if not q_range[0] <= q <= q_range[1]:
            reason = f"left the range of {PARAMETER_NAME[ext.iq]}"
            break
        if not omega_range[0] <= om <= omega_range[1]:
            reason = f"left the Omega range ({om:.6g})"
            break
    return pts, reason, turning


PARAMETER_NAME = {v: k for k, v in PARAM_INDEX.items()}


def _start_extended(ext: _Extended, point: SpecialPoint, design: Design, col: CollocationOptions):
    orb = point.orbit
    if orb.ntst != ext.system.ntst:
        orb = periodic_orbit(orb.design, orb.omega, guess=orb,
                             options=replace(col, ntst=ext.system.ntst), k=orb.k)
    x = orb.mesh_x[:-1].copy()
    K = orb.stages.reshape(orb.ntst, -1).copy()
    p = np.array(orb.design.vector(orb.omega))
    # relocate on this mesh with q fixed
    n = np.array([0.0, 0.0, 0.0, 1.0])
    pt = ext.correct(x, K, p, n, np.array([0, 0, 0, p[ext.iq]]), max_iter=20)
    return pt


def special_point_curve(point: SpecialPoint, parameter: str, bounds: tuple[float, float],
                        omega: tuple[float, float] | None = None,
                        options: TongueOptions | None = None, both: bool = True) -> Curve:
    """Continue an LP or PD of a frequency response in (Omega, parameter).

    Parameters
    ----------
    point : SpecialPoint
        An LP or PD from :func:`cranksynth.frequency_response` (with its orbit).
    parameter : {"S", "xi", "mu2", "mu3", "mu4"}
    bounds : (float, float)
        Bounds of the parameter.
    omega : (float, float), optional
        Bounds of Omega; default (0.25 Omega*, 2.5 Omega*).
    both : bool
        Continue in both directions from the point (the whole curve).

    Returns
    -------
    Curve
    """
    if point.kind not in ("LP", "PD") or point.orbit is None:
        raise ParameterError("point", point.kind, "an LP or PD located by continuation")
    if parameter not in DESIGN_FIELDS:
        raise ParameterError("parameter", parameter, f"one of {DESIGN_FIELDS}")
    lo, hi = _check_range("bounds", bounds, lower=0.0)
    orb = point.orbit
    om_lo, om_hi = _check_range("omega", omega if omega is not None
                                else (0.25 * orb.omega, 2.5 * orb.omega))
    check_omega(om_lo, "omega")
    opts = options or TongueOptions()
    t0 = time.perf_counter()
    iq = PARAM_INDEX[parameter]
    col = opts.collocation
    ntst = col.intervals(2 * math.pi * orb.k / (opts.omega_min or om_lo),
                         hi if parameter == "xi" else orb.design.xi)
    system = _system(orb.design.variant, col.ncol, ntst, orb.k)
    ext = _Extended(system, point.kind, iq, opts)
    start = _start_extended(ext, point, orb.design, col)
    t = ext.tangent(start, np.array([0.0, 0.0, 0.0, 1.0]))
    start.tangent = t
    fwd, reason_f, turning = _curve_one_way(ext, start, (lo, hi), (om_lo, om_hi), opts)
    pts = fwd
    reason = reason_f
    if both:
        back_start = _EPoint(start.x, start.K, start.p, start.lin, start.cond, tangent=-t)
        bwd, reason_b, turn_b = _curve_one_way(ext, back_start, (lo, hi), (om_lo, om_hi), opts)
        pts = bwd[::-1] + fwd[1:]
        turning = turn_b[::-1] + turning
        reason = f"{reason_b} / {reason_f}"
    omegas = np.array([pt.p[-1] for pt in pts])
    vals = np.array([pt.p[iq] for pt in pts])
    amps = np.array([_amplitude(system.mesh, pt.x, pt.K, system.ncol)[0] for pt in pts])
    return Curve(kind=point.kind, parameter=parameter, omega=omegas, values=vals, amplitude=amps,
                 turning_points=turning, stop_reason=reason, design=orb.design,
                 wall_time=time.perf_counter() - t0)


@dataclass(frozen=True)
class InstabilityInterval:
    """The principal parametric instability interval around ``near``.

    Attributes
    ----------
    pd1, pd2 : SpecialPoint or None
        The period doublings bounding the interval (None where the interval
        runs past the search range or does not exist).
    width : float
        ``pd2.omega - pd1.omega``; 0 when the orbit at ``near`` is not
        parametrically unstable (no interval contains it).
    complete : bool
        Both ends found inside the search range.
    near : float
    omega_range : (float, float)
    """

    pd1: SpecialPoint | None
    pd2: SpecialPoint | None
    width: float
    complete: bool
    near: float
    omega_range: tuple

    def as_dict(self) -> dict:
        return {"pd1": None if self.pd1 is None else self.pd1.as_dict(),
                "pd2": None if self.pd2 is None else self.pd2.as_dict(),
                "width": self.width, "complete": self.complete, "near": self.near,
                "omega_range": list(self.omega_range)}


def instability_width(design: Design, near: float = 2.0, omega: tuple[float, float] | None = None,
                      options: ContinuationOptions | None = None) -> InstabilityInterval:
    """Width PD2 - PD1 of the principal parametric instability interval.

    The period-1 orbit at ``near`` is computed; if it is parametrically
    unstable (a multiplier < -1) the branch is continued down and up from
    ``near`` to the first period doubling on each side.

    Parameters
    ----------
    design : Design
    near : float
        A speed inside the interval (2 for the principal parametric
        resonance).
    omega : (float, float), optional
        Search range; default (near/2.5, 1.6 near).

    Returns
    -------
    InstabilityInterval
        ``width = 0`` where the response at ``near`` is stable against period
        doubling (no interval); ``complete = False`` if an end lies outside
        the search range (width is then a lower bound).
    """
    near = check_omega(near, "near")
    lo, hi = _check_range("omega", omega if omega is not None else (near / 2.5, 1.6 * near))
    if not lo < near < hi:
        raise ParameterError("near", near, f"inside the search range ({lo}, {hi})")
    opts = options or ContinuationOptions()
    ntst = opts.collocation.intervals(2 * math.pi / lo, design.xi)
    col = replace(opts.collocation, ntst=ntst)
    opts = replace(opts, collocation=col, detect=("PD",))
    orb = periodic_orbit(design, near, options=col)
    psi = float(np.linalg.det(orb.monodromy + np.eye(NX)))
    if psi > 0:
        return InstabilityInterval(None, None, 0.0, True, near, (lo, hi))
    system = _system(design.variant, col.ncol, ntst, 1)
    ends = []
    for direction in (-1.0, 1.0):
        tr = _Tracker(system, PARAM_INDEX["omega"], opts)
        pt = _start_point(tr, orb, tr.ip, direction)
        _, specials, reason, _, _ = _continue(tr, pt, lo, hi, design, "omega", opts,
                                              stop_on=("PD",))
        pds = [sp for sp in specials if sp.kind == "PD"]
        ends.append(pds[0] if pds else None)
    pd1, pd2 = ends
    if pd1 is not None:
        object.__setattr__(pd1, "label", "PD1")
    if pd2 is not None:
        object.__setattr__(pd2, "label", "PD2")
    w_lo = pd1.omega if pd1 is not None else lo
    w_hi = pd2.omega if pd2 is not None else hi
    return InstabilityInterval(pd1, pd2, float(w_hi - w_lo), pd1 is not None and pd2 is not None,
                               near, (lo, hi))


def tongue(design: Design, parameter: str = "xi", bounds: tuple[float, float] | None = None,
           near: float = 2.0, options: TongueOptions | None = None) -> Curve:
    """The boundary of the main nose of instability in (Omega, parameter).

    Starts from the PD1 of :func:`instability_width` at the design and
    continues the PD curve in both directions over ``bounds`` (default
    (0, 5 xi) for xi, (0, max(2 S, 1)) otherwise).
    """
    if parameter not in DESIGN_FIELDS:
        raise ParameterError("parameter", parameter, f"one of {DESIGN_FIELDS}")
    if bounds is None:
        v = getattr(design, parameter)
        bounds = (0.0, min(0.99, 5 * v)) if parameter == "xi" else (0.0, max(2 * v, 1.0))
    iv = instability_width(design, near)
    start = iv.pd1 or iv.pd2
    if start is None:
        raise ConvergenceError(f"no period doubling near Omega={near} at this design "
                               f"(the response there is stable): nothing to continue")
    return special_point_curve(start, parameter, bounds, omega=(0.3 * near, 1.8 * near),
                               options=options)
