"""Stresses in the rod of a periodic response: bending, axial, combined; buckling margin.

:func:`peak_stress` turns a periodic orbit of the rod and the rod's SI
:class:`~cranksynth.Scales` into the engineer's numbers: the largest bending
stress over the period and the span (from the curvature of the deflected
shape), the largest axial tension and compression (from the rod's axial
force), their combination at the outer fibre, a safety factor against an
allowable stress, and the largest compressive force against the Euler load.
docs/strength.md derives every formula.

What a model provides
---------------------
The stresses come from the model, not from a formula for one model:

* ``shape_weights(x, derivative)``: an ``(len(x), n)`` array W with
  ``W @ state`` the deflection v(x)/L (``derivative=0``), its slope
  (``1``) or its curvature times L (``2``) at the points ``x`` (fractions of
  the length, 0 at the crank pin, 1 at the slider pin);
* ``axial_force(t, states, rates, p, x)``: the axial force P(x, t) over
  ``rho A L^2 omega_1t^2`` (tension positive), an ``(len(t), len(x))``
  array, from the states, their time derivatives and the parameter vector.

The single-mode rod (:func:`cranksynth.models.rod`) is provided for here
(:func:`rod_shape_weights`, :func:`rod_axial_force`): its deflection is
``v(t) sin(pi x)``, so its curvature is ``-pi^2 v sin(pi x)``, and its axial
force is eq. (4.9) of the dissertation with that shape.  A model with
``shape_weights`` but no ``axial_force`` gets bending stresses only.

Examples
--------
>>> import cranksynth as cs
>>> d, sc = cs.Design.from_physical(L=0.5, r=0.005, E=210e9, I=0.02 * 0.004**3 / 12,
...     A=0.02 * 0.004, rho=7850.0, m_slider=0.157, mu_c=3.56e7)
>>> st = cs.peak_stress(cs.periodic_orbit(d, sc.omega_from_rpm(3000.0)), sc)
>>> round(st.bending / 1e6)          # MPa, at mid-span
120
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from ._gauss import basis_coefficients, gauss_tableau, integrated_basis, lagrange_values
from .collocation import PeriodicOrbit, collocation_system, polynomial_extreme
from .errors import ParameterError
from .models.rod import RodModel
from .params import Scales
from .simulate import rhs_function

__all__ = ["StressResult", "VALIDITY", "axial_force", "curvature", "deflection", "euler_load",
           "peak_stress", "rod_axial_force", "rod_shape_weights", "shape_weights"]

#: The validity bound of the deflection, max |v(x, t)| / L: beyond a few per cent of
#: the rod length the single-mode, small-slope model (slopes pi v up to 0.06 rad,
#: the foreshortening kept to its first term) is outside what it was derived for.
VALIDITY = 0.02

PI = math.pi


# ---------------------------------------------------------------------------
# the single-mode rod
# ---------------------------------------------------------------------------

def rod_shape_weights(x, derivative: int = 0) -> np.ndarray:
    """Shape weights of the single-mode rod, state (v, v'): v(x) = v sin(pi x).

    Parameters
    ----------
    x : array_like
        Positions over the length, in [0, 1].
    derivative : {0, 1, 2}
        Deflection, slope (pi v cos(pi x)) or curvature (-pi^2 v sin(pi x)),
        all over L (dimensionless; the SI curvature is this over L).

    Returns
    -------
    (len(x), 2) ndarray
    """
    x = _positions(x)
    f = {0: np.sin(PI * x), 1: PI * np.cos(PI * x), 2: -PI**2 * np.sin(PI * x)}[_derivative(derivative)]
    return np.column_stack([f, np.zeros_like(f)])


def _kinematics(t: np.ndarray, xi: float, om: float):
    """phi, phi', phi'' of eq. (4.11), closed forms (docs/model.md section 2)."""
    th = om * t
    w = xi * np.sin(th)
    r = np.sqrt(1.0 - w**2)
    phi = -np.arcsin(w)
    phid = -xi * om * np.cos(th) / r
    phidd = xi * (1.0 - xi**2) * om**2 * np.sin(th) / r**3
    return th, phi, phid, phidd


def rod_axial_force(t, states, rates, p, x, variant: str = "printed") -> np.ndarray:
    """Axial force of the single-mode rod, P(x, t) / (rho A L^2 omega_1t^2), tension positive.

    Eq. (4.9) of the dissertation with the deflection v(t) sin(pi x) (u
    neglected in the accelerations, as for eq. 4.6), written out in
    docs/strength.md: the rod's axial inertia between x and the slider, the
    slider's inertia and friction on its rigid-body motion and on the
    foreshortening, the bearing moments, and the tan(phi) share of the
    transverse inertia.  Its Galerkin projection reproduces the axial-force
    terms of the model's equation (tests/test_stress.py checks it term by
    term).

    Parameters
    ----------
    t : (m,) array_like
        Dimensionless times.
    states, rates : (m, 2) array_like
        (v, v') and their time derivatives (v', v'').
    p : array_like
        (S, xi, mu2, mu3, mu4, Omega).
    x : (k,) array_like
        Positions in [0, 1].
    variant : {"printed", "consistent"}
        Which equation's bearing term to follow (the only axial term in which
        the two differ by more than a misprint, docs/strength.md).

    Returns
    -------
    (m, k) ndarray
    """
    t = np.asarray(t, float).ravel()
    x = _positions(x)
    S, xi, _, mu3, mu4, om = (float(v) for v in np.asarray(p, float)[:6])
    states, rates = np.asarray(states, float), np.asarray(rates, float)
    v, vd, vdd = states[:, 0], states[:, 1], rates[:, 1]
    th, phi, phid, phidd = _kinematics(t, xi, om)
    T = np.tan(phi)
    c_tp, s_tp = np.cos(th - phi), np.sin(th - phi)
    col = (slice(None), None)
    X = x[None, :]
    # the rod's axial inertia from x to the slider, rho A int_L^x a_x dz
    rod = (-xi * om**2 * c_tp[col] * (X - 1.0)
           + ((2.0 * phid * vd + phidd * v) / PI)[col] * (np.cos(PI * X) + 1.0)
           - (phid**2)[col] * (X**2 - 1.0) / 2.0)
    # the slider: m4 (delta'' - Z''/cos phi) and mu_s (delta' - Z'/cos phi)
    slider = (S * (PI**2 / 2.0) * (vd**2 + v * vdd) + mu4 * PI**2 * v * vd
              - S * xi * om * np.cos(th) * (phid - om) / np.cos(phi) + S * T * phidd
              + 2.0 * mu4 * T * (phid - om))
    # the bearing moments (M_A + M_B) tan(phi) / L, as the variant's equation has them
    bearing = 2.0 * mu3 * (om - 2.0 * phid) * T if variant == "printed" else \
        (2.0 * mu3 / PI**4) * (om - phid) * T
    # rho A (tan phi / L) int_0^L (a_y x - a_x v) dx
    share = T * (-xi * om**2 * s_tp / 2.0 + phidd / 3.0 + vdd / PI + (2.0 / PI) * xi * om**2 * c_tp * v
                 + phid * v * vd + phidd * v**2 / 2.0)
    return rod + (slider + bearing + share)[col]


# ---------------------------------------------------------------------------
# the model's fields
# ---------------------------------------------------------------------------

def _positions(x) -> np.ndarray:
    x = np.atleast_1d(np.asarray(x, float)).ravel()
    if not np.all(np.isfinite(x)) or np.any(x < 0.0) or np.any(x > 1.0):
        raise ParameterError("x", x, "positions in [0, 1] (fractions of the rod length)")
    return x


def _derivative(k) -> int:
    if k not in (0, 1, 2) or isinstance(k, bool):
        raise ParameterError("derivative", k, "0 (deflection), 1 (slope) or 2 (curvature)")
    return int(k)


def shape_weights(model, x, derivative: int = 0) -> np.ndarray:
    """The model's shape weights (see the module docstring), or a ParameterError.

    Returns
    -------
    (len(x), model.n) ndarray
    """
    fn = getattr(model, "shape_weights", None)
    if callable(fn):
        W = np.asarray(fn(_positions(x), _derivative(derivative)), float)
    elif isinstance(model, RodModel):
        W = rod_shape_weights(x, derivative)
    else:
        raise ParameterError("model", getattr(model, "name", model),
                             "a model with shape_weights(x, derivative) (the rod models): this one "
                             "has no deflected shape")
    return W


def _axial(model):
    """The model's axial-force function, or None."""
    fn = getattr(model, "axial_force", None)
    if callable(fn):
        return fn
    if isinstance(model, RodModel):
        return lambda t, s, r, p, x: rod_axial_force(t, s, r, p, x, model.variant)
    return None


def deflection(orbit: PeriodicOrbit, x, t) -> np.ndarray:
    """v(x, t) / L on the orbit: ``(len(t), len(x))``."""
    W = shape_weights(orbit.model, x, 0)
    return orbit.state(np.atleast_1d(np.asarray(t, float))) @ W.T


def curvature(orbit: PeriodicOrbit, x, t) -> np.ndarray:
    """Curvature times L, d^2(v/L)/d(x/L)^2, on the orbit: ``(len(t), len(x))``."""
    W = shape_weights(orbit.model, x, 2)
    return orbit.state(np.atleast_1d(np.asarray(t, float))) @ W.T


@cache
def _rhs(model):
    return rhs_function(model)


def axial_force(orbit: PeriodicOrbit, x, t) -> np.ndarray | None:
    """P(x, t) / (rho A L^2 omega_1t^2) on the orbit, ``(len(t), len(x))``; None if the model
    gives no axial force.  The rates are the model's right-hand side at the orbit's states."""
    fn = _axial(orbit.model)
    if fn is None:
        return None
    t = np.atleast_1d(np.asarray(t, float))
    X = orbit.state(t)
    p = np.asarray(orbit.design.vector(orbit.omega), float)
    rates = np.asarray(_rhs(orbit.model)(t[None, :], X.T, p[:, None])).T
    return np.asarray(fn(t, X, rates, p, _positions(x)), float)


def euler_load(scales: Scales) -> float:
    """Euler buckling load pi^2 E I / L^2 of the pinned-pinned rod [N]."""
    return scales.euler_load


# ---------------------------------------------------------------------------
# extremes
# ---------------------------------------------------------------------------

def refined_extreme(orbit: PeriodicOrbit, w: np.ndarray, nsub: int = 4) -> tuple[float, float]:
    """max over the period of |w @ x(t)| and where, as accurate as ``orbit.amplitude``.

    The same procedure as the orbit's amplitude (the extreme bracketed on the
    collocation polynomial, then the interval re-integrated with ``nsub``
    Gauss sub-steps from its superconvergent mesh state and the extreme of the
    sub-step polynomial located by Newton), for any output weights ``w``.

    Returns
    -------
    (value, t) : the maximum of |w @ x| and its time.
    """
    w = np.asarray(w, float).ravel()
    system = collocation_system(orbit.model, orbit.ncol, orbit.ntst, orbit.k)
    p = np.asarray(orbit.design.vector(orbit.omega), float)
    c, _, _ = gauss_tableau(orbit.ncol)
    coef = basis_coefficients(orbit.ncol)
    N, ns = orbit.ntst, 4 * orbit.ncol
    W = integrated_basis(orbit.ncol, tuple(np.arange(ns + 1) / ns))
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
            taus, hs, xs, Ks = system.refine_interval(j, orbit.mesh_x[j], kguess, p, nsub)
            Ks0 = Ks.reshape(nsub, orbit.ncol, -1) @ w
            Vs = (xs[:-1] @ w)[:, None] + hs[:, None] * (Ks0 @ W.T)
            i, qq = divmod(int(np.argmax(sign * Vs)), ns + 1)
            s_at, val = polynomial_extreme(xs[i] @ w, hs[i], Ks0[i], coef, qq / ns, sign)
            for v_, tau in ((abs(val), taus[i] + s_at * hs[i]),
                            (float(np.abs(Vs).max()), None)):
                if v_ > best:
                    best = v_
                    if tau is None:
                        ii, q2 = divmod(int(np.argmax(np.abs(Vs))), ns + 1)
                        tau = taus[ii] + q2 / ns * hs[ii]
                    t_best = float(tau * orbit.period)
    return float(best), t_best


def _span_max(orbit: PeriodicOrbit, derivative: int, nx: int = 41) -> tuple[float, float, float]:
    """max over x in [0, 1] and t of |shape_weights(x, derivative) @ x(t)|: (value, x, t).

    The span is scanned on ``nx`` points with the dense samples, then the best
    position is refined by a bounded scalar search of the refined extreme.
    """
    from scipy.optimize import minimize_scalar

    model = orbit.model
    xs = np.linspace(0.0, 1.0, nx)
    ts = orbit.t
    F = np.abs(orbit.state(ts) @ shape_weights(model, xs, derivative).T)
    i = int(np.argmax(F.max(axis=0)))

    def value(xv: float) -> float:
        return refined_extreme(orbit, shape_weights(model, [xv], derivative)[0])[0]

    lo, hi = xs[max(i - 1, 0)], xs[min(i + 1, nx - 1)]
    res = minimize_scalar(lambda xv: -value(xv), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-9})
    cands = [(value(xs[i]), xs[i]), (-res.fun, float(res.x))]
    best, xb = max(cands)
    return best, float(xb), refined_extreme(orbit, shape_weights(model, [xb], derivative)[0])[1]


@dataclass(frozen=True)
class StressResult:
    """Peak stresses of a periodic response (SI units).

    Attributes
    ----------
    omega : float
        The orbit's frequency ratio.
    rpm : float
        Its crank speed.
    bending : float
        Largest bending stress E c |curvature| over the period and the span [Pa].
    bending_x, bending_t : float
        Where (fraction of L from the crank pin) and when (dimensionless time).
    axial_tension : float or None
        Largest axial tensile stress P / A [Pa] (>= 0; None without an axial force).
    axial_compression : float or None
        Largest axial compressive stress [Pa], as a positive number.
    combined : float
        Largest |P / A| + E c |curvature| at one point and time: the outer fibre
        on the side where bending adds to the axial stress [Pa].
    combined_x, combined_t : float
    allowable : float or None
        The allowable stress given to :meth:`Design.from_physical` [Pa].
    safety_factor : float or None
        allowable / combined.
    compression_force : float or None
        Largest compressive axial force [N] (0 if the rod is never in compression).
    euler_load : float
        pi^2 E I / L^2 [N].
    euler_ratio : float or None
        compression_force / euler_load.
    mode_force_min : float or None
        Least mode-weighted axial force 2 int_0^1 P cos^2(pi x) dx [N]: what the
        first mode's stiffness sees (it would vanish at -euler_load).
    deflection_ratio : float
        Largest |v(x, t)| / L over period and span.
    validity : float
        The bound on it (:data:`VALIDITY`); ``valid`` says whether it holds.
    valid : bool
    """

    omega: float
    rpm: float
    bending: float
    bending_x: float
    bending_t: float
    axial_tension: float | None
    axial_compression: float | None
    combined: float
    combined_x: float
    combined_t: float
    allowable: float | None
    safety_factor: float | None
    compression_force: float | None
    euler_load: float
    euler_ratio: float | None
    mode_force_min: float | None
    deflection_ratio: float
    validity: float = VALIDITY
    valid: bool = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "valid", bool(self.deflection_ratio <= self.validity))

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def peak_stress(orbit: PeriodicOrbit, scales: Scales, nx: int = 41, validity: float = VALIDITY
                ) -> StressResult:
    """Peak bending, axial and combined stresses of a periodic response, with margins.

    Parameters
    ----------
    orbit : PeriodicOrbit
        A periodic response of a rod model (:func:`cranksynth.periodic_orbit`).
    scales : Scales
        From :meth:`Design.from_physical` (it carries E, I, A, rho, c and the
        allowable stress).
    nx : int
        Points of the span scan before refinement, 5..1001.
    validity : float
        The deflection bound max |v| / L flagged as beyond the model, in (0, 0.5].

    Returns
    -------
    StressResult

    Raises
    ------
    ParameterError
        Scales without a section (``Scales(omega_1t, length)`` alone), a model
        without a deflected shape, ``nx`` or ``validity`` out of range.

    Notes
    -----
    The bending stress is E c kappa with kappa the curvature of the model's
    deflected shape, maximized over the period (to the accuracy of
    ``orbit.amplitude``) and the span (scan, then a bounded search); for the
    single-mode rod it is E c (pi / L)^2 v_mid at mid-span.  The axial and
    combined stresses are maximized on the orbit's dense time samples and a
    grid of ``4 nx + 1`` positions (relative accuracy about 1e-4).
    """
    if not isinstance(orbit, PeriodicOrbit):
        raise ParameterError("orbit", type(orbit).__name__, "a PeriodicOrbit")
    if not isinstance(scales, Scales) or not scales.has_section:
        raise ParameterError("scales", scales, "Scales with the section and material (from "
                             "Design.from_physical)")
    if isinstance(nx, bool) or not isinstance(nx, (int, np.integer)) or not 5 <= nx <= 1001:
        raise ParameterError("nx", nx, "an integer 5..1001")
    if not (isinstance(validity, (int, float)) and 0.0 < validity <= 0.5):
        raise ParameterError("validity", validity, "a number in (0, 0.5]")
    L, E, c = scales.length, scales.E, scales.c
    kb, xb, tb = _span_max(orbit, 2, nx)
    bending = E * c * kb / L
    dv, _, _ = _span_max(orbit, 0, nx)
    ts = orbit.t
    xs = np.linspace(0.0, 1.0, 4 * nx + 1)
    sig_b = E * c * np.abs(curvature(orbit, xs, ts)) / L
    P = axial_force(orbit, xs, ts)
    out = {"axial_tension": None, "axial_compression": None, "compression_force": None,
           "euler_ratio": None, "mode_force_min": None}
    if P is None:
        comb = sig_b
    else:
        F = P * scales.force                             # N
        sig_a = F / scales.A
        comb = np.abs(sig_a) + sig_b
        comp = float(max(0.0, -F.min()))
        # 2 int_0^1 F cos^2(pi x) dx by the trapezoidal rule on the fine grid
        wts = np.cos(PI * xs) ** 2
        mode = 2.0 * np.trapezoid(F * wts[None, :], xs, axis=1)
        out.update({"axial_tension": float(max(0.0, sig_a.max())),
                    "axial_compression": float(max(0.0, -sig_a.min())),
                    "compression_force": comp, "euler_ratio": comp / scales.euler_load,
                    "mode_force_min": float(mode.min())})
    it, ix = np.unravel_index(int(np.argmax(comb)), comb.shape)
    combined, cx, ct = float(comb[it, ix]), float(xs[ix]), float(ts[it])
    # at the refined bending peak the combination is at least the bending stress plus the axial one there
    at_peak = bending + (0.0 if P is None else
                         abs(float(axial_force(orbit, [xb], [tb])[0, 0])) * scales.force / scales.A)
    if at_peak > combined:
        combined, cx, ct = at_peak, xb, tb
    allowable = scales.allowable
    return StressResult(
        omega=float(orbit.omega), rpm=scales.rpm_from_omega(orbit.omega), bending=float(bending),
        bending_x=xb, bending_t=tb, combined=combined, combined_x=cx, combined_t=ct,
        allowable=allowable, safety_factor=None if allowable is None else allowable / combined,
        euler_load=scales.euler_load, deflection_ratio=float(dv), validity=float(validity), **out)
