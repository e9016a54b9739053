"""The peak searches of a periodic orbit.

:func:`orbit_amplitude` (max |y| and the RMS norm on the collocation polynomial),
:func:`refined_extreme` (max |w @ x(t)| after re-integrating the interval of the peak with
Gauss sub-steps from its superconvergent mesh state: as accurate as the multipliers) and
:func:`span_extreme` (the largest deflection, slope or curvature over the rod's span).
They read an orbit through :class:`MeshOrbit`, what they need of a
:class:`~cranksynth.core.collocation.result.PeriodicOrbit` (whose amplitude properties call
them, from the module above this one).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from cranksynth.core._gauss import basis_coefficients, gauss_rule, integrated_basis, lagrange_values
from cranksynth.core.collocation.mesh import Mesh
from cranksynth.core.collocation.system import collocation_system
from cranksynth.core.model import Model, contract
from cranksynth.errors import ParameterError


class MeshOrbit(Protocol):
    """What the peak searches read of a periodic orbit on its collocation mesh: the members
    of :class:`~cranksynth.core.collocation.result.PeriodicOrbit` they use (that module is
    above this one: the orbit's amplitude properties call these searches)."""

    design: object
    omega: float
    k: int
    period: float
    mesh_h: np.ndarray
    mesh_x: np.ndarray
    stages: np.ndarray
    model: Model
    ncol: int
    ntst: int
    scheme: str
    nodes: np.ndarray
    t: np.ndarray

    def locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def state(self, t: float | np.ndarray) -> np.ndarray: ...


def orbit_amplitude(mesh: Mesh, x: np.ndarray, K: np.ndarray, ncol: int,
                    w: np.ndarray, scheme: str = "gauss") -> tuple[float, float]:
    """max |y| and the RMS norm of y = w @ x, on the collocation polynomial
    (of the collocation ``scheme``).

    The extreme is bracketed by dense samples, then refined by Newton on
    y'(s) = 0 within the interval (y is a polynomial of degree ncol there).
    """
    N = mesh.ntst
    K0 = K.reshape(N, ncol, -1) @ w
    x0 = x @ w
    ns = 4 * ncol
    W = integrated_basis(ncol, tuple(np.arange(ns + 1) / ns), scheme)
    V = x0[:, None] + mesh.h[:, None] * (K0 @ W.T)                     # (N, ns+1)
    amp = float(np.abs(V).max())
    coef = basis_coefficients(ncol, scheme)                           # L_l, highest first
    for sign, idx in ((1.0, int(np.argmax(V))), (-1.0, int(np.argmin(V)))):
        j, q = divmod(idx, ns + 1)
        _, val = polynomial_extreme(x0[j], mesh.h[j], K0[j], coef, q / ns, sign)
        amp = max(amp, abs(val))
    s, wq, Wg = gauss_rule(ncol, ncol + 2, scheme)   # y^2 has degree 2 ncol: exact
    Vg = x0[:, None] + mesh.h[:, None] * (K0 @ Wg.T)
    norm = math.sqrt(float(np.sum(mesh.h[:, None] * wq[None, :] * Vg**2)))
    return amp, norm


def _horner(c: list[float], x: float) -> float:
    # the same operations as numpy.polyval, without its per-call overhead
    y = 0.0
    for ci in c:
        y = y * x + ci
    return y


def polynomial_extreme(x0v: float, h: float, K0: np.ndarray, coef: np.ndarray, s0: float,
                       sign: float) -> tuple[float, float]:
    """Newton on y'(s) = 0 for one interval's polynomial; returns (s, y(s))."""
    dpoly = h * (K0 @ coef)
    vpoly = np.polyint(dpoly)
    ddpoly = np.polyder(dpoly)
    dl, ddl = dpoly.tolist(), ddpoly.tolist()
    sj = float(s0)
    for _ in range(30):
        d2 = _horner(ddl, sj)
        if d2 == 0.0:
            break
        step = _horner(dl, sj) / d2
        sj -= step
        if abs(step) < 1e-15:
            break
    if not 0.0 <= sj <= 1.0:
        grid = np.linspace(0.0, 1.0, 65)
        vals = sign * np.polyval(vpoly, grid)
        sj = grid[int(np.argmax(vals))]
    vl = vpoly.tolist()
    return sj, x0v + _horner(vl, sj) - _horner(vl, 0.0)


def refined_extreme(orbit: MeshOrbit, w: np.ndarray, nsub: int = 4,
                    refinements: dict | None = None) -> tuple[float, float]:
    """max over the period of |w @ x(t)| and where, as accurate as ``orbit.amplitude``.

    The same procedure as the orbit's amplitude (the extreme bracketed on the
    collocation polynomial, then the interval re-integrated with ``nsub``
    Gauss sub-steps from its superconvergent mesh state and the extreme of the
    sub-step polynomial located by Newton), for any output weights ``w``.

    ``refinements``: a dict kept by the caller for this one orbit, in which the
    re-integrated intervals are stored and looked up (keyed by interval and
    ``nsub``): the re-integration does not depend on ``w``, so the many weights of
    a search over the span (:func:`span_extreme`) and several outputs of one orbit
    share it, with the same numbers as without it.  None: nothing is kept.

    Returns
    -------
    (value, t) : the maximum of |w @ x| and its time.
    """
    w = np.asarray(w, float).ravel()
    system = collocation_system(orbit.model, orbit.ncol, orbit.ntst, orbit.k, orbit.scheme)
    p = np.asarray(orbit.design.vector(orbit.omega), float)
    c = orbit.nodes
    coef = basis_coefficients(orbit.ncol, orbit.scheme)
    N, ns = orbit.ntst, 4 * orbit.ncol
    W = integrated_basis(orbit.ncol, tuple(np.arange(ns + 1) / ns), orbit.scheme)
    K0 = orbit.stages @ w
    V = (orbit.mesh_x[:-1] @ w)[:, None] + orbit.mesh_h[:, None] * (K0 @ W.T)

    def kguess(tau, hs):
        ts = (tau + c * hs) * orbit.period
        j, s = orbit.locate(ts)
        L = lagrange_values(c, s)
        return np.einsum("qm,qmn->qn", L, orbit.stages[j]).ravel()

    best, t_best = 0.0, 0.0
    for sign in (1.0, -1.0):
        idx = int(np.argmax(sign * V))
        j0, q = divmod(idx, ns + 1)
        # the extreme may sit just across an interval boundary: try the neighbours
        cands = {j0} | ({(j0 - 1) % N} if q <= 1 else set()) | ({(j0 + 1) % N} if q >= ns - 1 else set())
        for j in cands:
            done = None if refinements is None else refinements.get((j, nsub))
            if done is None:
                done = system.refine_interval(j, orbit.mesh_x[j], kguess, p, nsub)
                if refinements is not None:
                    refinements[(j, nsub)] = done
            taus, hs, xs, Ks = done
            Ks0 = Ks.reshape(nsub, orbit.ncol, -1) @ w
            Vs = (xs[:-1] @ w)[:, None] + hs[:, None] * (Ks0 @ W.T)
            i0, qq = divmod(int(np.argmax(sign * Vs)), ns + 1)
            # a sample at a sub-step end is shared with the neighbouring sub-step,
            # where the extreme may lie (the first of the tied samples is picked)
            subs = {i0} | ({i0 - 1} if qq == 0 and i0 > 0 else set()) | (
                {i0 + 1} if qq == ns and i0 < nsub - 1 else set())
            found = [(i, *polynomial_extreme(xs[i] @ w, hs[i], Ks0[i], coef,
                                             qq / ns if i == i0 else (1.0 if i < i0 else 0.0), sign))
                     for i in subs]
            i, s_at, val = max(found, key=lambda f: abs(f[2]))
            for v_, tau in ((abs(val), taus[i] + s_at * hs[i]),
                            (float(np.abs(Vs).max()), None)):
                if v_ > best:
                    best = v_
                    if tau is None:
                        ii, q2 = divmod(int(np.argmax(np.abs(Vs))), ns + 1)
                        tau = taus[ii] + q2 / ns * hs[ii]
                    t_best = float(tau * orbit.period)
    return float(best), t_best


def refined_amplitude(orb: MeshOrbit, nsub: int = 4) -> float:
    """max |y| of the primary output, accurate to the mesh values' superconvergent order."""
    return refined_extreme(orb, orb.model.output, nsub)[0]


def shape_weights_of(model: Model):
    fn = contract(model).shape_weights
    if fn is None:
        raise ParameterError("model", contract(model).name, "a model with a spatial shape "
                             "(shape_weights(x, derivative)): this one has none")
    return fn


def span_extreme(orbit: MeshOrbit, derivative: int = 0, nx: int = 41,
                 refinements: dict | None = None) -> tuple[float, float, float]:
    """max over x in [0, 1] and t of |shape_weights(x, derivative) @ x(t)|: (value, x, t),
    for a model with a spatial shape (``model.shape_weights``).

    The span is scanned on ``nx`` points with the dense samples, then the best
    position is refined by a bounded scalar search of the refined extreme.
    ``refinements``: the orbit's store of re-integrated intervals, shared by every
    evaluation of the search (:func:`refined_extreme`); None: a store of this call's own.
    """
    from scipy.optimize import minimize_scalar

    refinements = {} if refinements is None else refinements

    model = orbit.model
    shape = shape_weights_of(model)
    xs = np.linspace(0.0, 1.0, nx)
    ts = orbit.t
    F = np.abs(orbit.state(ts) @ shape(xs, derivative).T)
    i = int(np.argmax(F.max(axis=0)))

    def value(xv: float) -> float:
        return refined_extreme(orbit, shape([xv], derivative)[0], refinements=refinements)[0]

    lo, hi = xs[max(i - 1, 0)], xs[min(i + 1, nx - 1)]
    res = minimize_scalar(lambda xv: -value(xv), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-9})
    cands = [(value(xs[i]), xs[i]), (-res.fun, float(res.x))]
    best, xb = max(cands)
    return best, float(xb), refined_extreme(orbit, shape([xb], derivative)[0], refinements=refinements)[1]
