"""Stresses in the rod of a periodic response: bending, axial, combined; buckling margin.

:func:`peak_stress` turns a periodic orbit of the rod and the rod's SI
the rod's :class:`~cranksynth.RodUnits` into the engineer's numbers: the largest bending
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

Optionally ``curvature_weights(x, values)`` (values: the parameter vector): the
weights of the bending curvature when it is not v_xx, and ``axial_force_rates =
False`` when ``axial_force`` does not use the rates (they are then None).

The rod models (:func:`cranksynth.models.rod`) provide both: the single-mode
rod's deflection is ``v(t) sin(pi x)``, so its curvature is ``-pi^2 v sin(pi x)``,
and its axial force is eq. (4.9) of the dissertation with that shape; the
N-mode rod's are the sums over its modes.  The distributed (Timoshenko) rod
(:func:`cranksynth.models.distributed_rod`) gives its own strain measures: the
bending curvature is theta_x, the derivative of the sections' rotation (M = E I
theta_x, eq. 2.17; not v_xx), and the axial force is N = E A (e0 + 2 mu2 e0_t)
with the exact strain of the median line e0 = sqrt((1 + u_x)^2 + v_x^2) - 1
(eq. 2.16; docs/distributed.md 2.1, 8.4).  A model with ``shape_weights`` but
no ``axial_force`` gets bending stresses only.

Examples
--------
>>> import cranksynth as cs
>>> d, sc = cs.Design.from_physical(L=0.5, r=0.005, E=210e9, I=0.02 * 0.004**3 / 12,
...     A=0.02 * 0.004, rho=7850.0, m_slider=0.157, mu_c=3.56e7, variant="printed")
>>> st = cs.peak_stress(cs.periodic_orbit(d, sc.omega_from_rpm(3000.0)), sc)
>>> round(st.bending / 1e6)          # MPa, at mid-span (docs/strength.md section 2)
120
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from cranksynth.core._compile import compiled, start
from cranksynth.core.collocation import (
    PeriodicOrbit,
    has_values,
    refined_extreme,
    span_extreme,
    start_value_kernel,
    value_function,
)
from cranksynth.core.model import contract
from cranksynth.core.simulate import rhs_function
from cranksynth.errors import ParameterError
from cranksynth.rod.exact import start_axial_kernel
from cranksynth.rod.params import Design
from cranksynth.rod.reduced_model import ExactRodModel
from cranksynth.rod.units import RodUnits

__all__ = ["BendingPeak", "StressResult", "VALIDITY", "axial_force", "curvature", "curvature_weights",
           "deflection", "euler_load", "peak_bending", "peak_stress", "shape_weights", "static_buckling_load"]

#: The validity bound of the deflection, max |v(x, t)| / L: beyond a few per cent of
#: the rod length the single-mode, small-slope model (slopes pi v up to 0.06 rad,
#: the foreshortening kept to its first term) is outside what it was derived for.
VALIDITY = 0.02

PI = math.pi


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
    fn = contract(model).shape_weights
    if fn is None:
        raise ParameterError("model", model.name,
                             "a model with shape_weights(x, derivative) (the rod models): this one "
                             "has no deflected shape")
    return np.asarray(fn(_positions(x), _derivative(derivative)), float)


def _axial(model):
    """The model's axial-force function, or None."""
    return contract(model).axial_force


def deflection(orbit: PeriodicOrbit, x, t) -> np.ndarray:
    """v(x, t) / L on the orbit: ``(len(t), len(x))``."""
    W = shape_weights(orbit.model, x, 0)
    return orbit.state(np.atleast_1d(np.asarray(t, float))) @ W.T


def curvature_weights(orbit: PeriodicOrbit, x) -> np.ndarray:
    """Weights ``(len(x), n)`` of the bending curvature times L on the orbit's model: the
    model's ``curvature_weights(x, values)`` where it has one (the Timoshenko rod's theta_x,
    which depends on the parameters), else its ``shape_weights(x, 2)`` (v_xx)."""
    fn = contract(orbit.model).curvature_weights
    if fn is not None:
        return np.asarray(fn(_positions(x), np.asarray(orbit.design.vector(orbit.omega), float)), float)
    return shape_weights(orbit.model, x, 2)


def curvature(orbit: PeriodicOrbit, x, t) -> np.ndarray:
    """Bending curvature times L on the orbit, ``(len(t), len(x))``: d^2(v/L)/d(x/L)^2 for
    the Euler-Bernoulli rods, theta_x for the Timoshenko (distributed) rod
    (:func:`curvature_weights`)."""
    W = curvature_weights(orbit, x)
    return orbit.state(np.atleast_1d(np.asarray(t, float))) @ W.T


def _span_extreme(orbit: PeriodicOrbit, weights, nx: int, refinements: dict | None = None
                  ) -> tuple[float, float, float]:
    """max over x in [0, 1] and t of |weights(x) @ x(t)|: (value, x, t), for a model with a
    parameter-dependent curvature (the distributed rod).

    As :func:`~cranksynth.core.collocation.span_extreme` (a scan of ``nx`` positions on the
    dense samples, a bounded search in x, the extreme over the period refined as
    ``orbit.amplitude`` is), except that the search in x runs on the collocation
    polynomial near the peak time and only the final position is refined: each refinement
    re-integrates an interval of the large model (docs/strength.md section 8), and
    the peak is flat in x, so the polynomial's error moves the position, not the value,
    to first order.
    """
    from scipy.optimize import minimize_scalar

    xs = np.linspace(0.0, 1.0, nx)
    ts = orbit.t
    F = np.abs(orbit.state(ts) @ weights(xs).T)
    it, ix = np.unravel_index(int(np.argmax(F)), F.shape)
    dt = float(np.max(np.diff(ts)))
    tl = ts[it] + np.linspace(-2.0 * dt, 2.0 * dt, 81)
    Xl = orbit.state(tl)

    def local(xv: float) -> float:
        return float(np.max(np.abs(Xl @ weights([xv])[0])))

    lo, hi = xs[max(ix - 1, 0)], xs[min(ix + 1, nx - 1)]
    res = minimize_scalar(lambda xv: -local(xv), bounds=(lo, hi), method="bounded", options={"xatol": 1e-9})
    xb = float(res.x) if -res.fun > local(xs[ix]) else float(xs[ix])
    value, tb = refined_extreme(orbit, weights([xb])[0], refinements=refinements)
    return float(value), xb, float(tb)


def _bending_extreme(orbit: PeriodicOrbit, nx: int, refinements: dict) -> tuple[float, float, float]:
    """max over x and t of |curvature|: (value, x, t).  ``refinements``: the orbit's
    re-integrated intervals (:func:`~cranksynth.core.collocation.refined_extreme`), shared."""
    if contract(orbit.model).curvature_weights is None:
        return span_extreme(orbit, 2, nx, refinements)
    return _span_extreme(orbit, lambda x: curvature_weights(orbit, x), nx, refinements)


def _deflection_extreme(orbit: PeriodicOrbit, nx: int, refinements: dict) -> float:
    """max over x and t of |v| / L (``refinements`` as for :func:`_bending_extreme`)."""
    if contract(orbit.model).curvature_weights is None:
        return span_extreme(orbit, 0, nx, refinements)[0]
    return _span_extreme(orbit, lambda x: shape_weights(orbit.model, x, 0), nx, refinements)[0]


@cache
def _rhs(model):
    # compiled (once per model, cached on disk): the rates at every dense sample of every orbit
    # are most of the axial force's cost in CasADi's virtual machine; a model with its own
    # right-hand-side kernel (the staged exact rod's, for the Newton-chord corrector) is the
    # same graph: one library, not two
    if has_values(model):
        return value_function(model)
    return compiled(rhs_function(model))


def start_kernels(model) -> None:
    """Start compiling, in the background, the kernels of the axial force of ``model``'s orbits:
    the right-hand side it takes the rates from and the exact rod's force terms (returns at
    once; nothing for a model without an axial force or one that needs no rates)."""
    if _axial(model) is None or not contract(model).axial_force_rates:
        return
    if has_values(model):
        start_value_kernel(model)
    else:
        start(rhs_function(model))
    if isinstance(model, ExactRodModel):
        start_axial_kernel(model.modes, model.offset, model.slider_force)


def axial_force(orbit: PeriodicOrbit, x, t) -> np.ndarray | None:
    """P(x, t) / (rho A L^2 omega_1t^2) on the orbit, ``(len(t), len(x))``; None if the model
    gives no axial force.  The rates are the model's right-hand side at the orbit's states."""
    fn = _axial(orbit.model)
    if fn is None:
        return None
    t = np.atleast_1d(np.asarray(t, float))
    X = orbit.state(t)
    p = np.asarray(orbit.design.vector(orbit.omega), float)
    # a model that takes its strain rates from the velocity states says so (axial_force_rates =
    # False) and is spared the flat right-hand side (minutes to build for the distributed rod)
    rates = (np.asarray(_rhs(orbit.model)(t[None, :], X.T, p[:, None])).T
             if contract(orbit.model).axial_force_rates else None)
    return np.asarray(fn(t, X, rates, p, _positions(x)), float)


def euler_load(scales: RodUnits) -> float:
    """Euler buckling load pi^2 E I / L^2 of the pinned-pinned rod [N]."""
    return scales.euler_load


def static_buckling_load(design: Design, scales: RodUnits) -> float:
    """The rod's static buckling load under an end force [N].

    The Euler load pi^2 E I / L^2 for the single-mode and Galerkin rods (they have no
    shear); for the distributed rod Engesser's load of the shear-flexible pinned rod,
    P_E / (1 + P_E / (k' G A)) = P_E / (1 + pi^2 alpha2 eta^2), the load at which the
    design refuses a slider force.

    Parameters
    ----------
    design : Design
        The rod (its eta and alpha2 for the distributed rod).
    scales : RodUnits
        From :meth:`Design.from_physical` (E, I, L).
    """
    p_e = scales.euler_load
    if not design.distributed:
        return p_e
    return p_e / (1.0 + math.pi**2 * design.alpha2 * design.eta**2)


# ---------------------------------------------------------------------------
# extremes
# ---------------------------------------------------------------------------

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
    compression_t : float or None
        When (dimensionless time) the compressive force is largest (None without an
        axial force).  :meth:`crank_angle_deg` turns any of the times into the crank
        angle Omega t [deg, 0..360) of the peak (0..720 for a four-stroke slider force).
    cycle_revolutions : int
        Revolutions of the forcing's cycle: 1, or 2 for a four-stroke (720 deg) slider
        force, whose crank angles run over the two revolutions of the table.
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
    compression_t: float | None = None
    cycle_revolutions: int = 1
    valid: bool = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "valid", bool(self.deflection_ratio <= self.validity))

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    def crank_angle_deg(self, t: float | None) -> float | None:
        """The crank angle Omega t [deg, in [0, 360), or [0, 720) over a four-stroke cycle] at the
        dimensionless time ``t`` of a peak (``bending_t``, ``combined_t``, ``compression_t``);
        None for None."""
        return None if t is None else float(np.degrees(self.omega * t) % (360.0 * self.cycle_revolutions))


@dataclass(frozen=True)
class BendingPeak:
    """The peak bending and combined stresses of a periodic response, where and when (SI
    units; the same numbers as :class:`StressResult`'s fields of the same names).

    Attributes
    ----------
    bending : float
        Largest bending stress E c |curvature| over the period and the span [Pa].
    bending_x, bending_t : float
        Where (fraction of L from the crank pin) and when (dimensionless time).
    combined : float
        Largest |P / A| + E c |curvature| at one point and time [Pa].
    combined_x, combined_t : float
    """

    bending: float
    bending_x: float
    bending_t: float
    combined: float
    combined_x: float
    combined_t: float


def _check(orbit, scales, nx, validity: float = VALIDITY) -> None:
    if not isinstance(orbit, PeriodicOrbit):
        raise ParameterError("orbit", type(orbit).__name__, "a PeriodicOrbit")
    if not isinstance(scales, RodUnits) or not scales.has_section:
        raise ParameterError("scales", scales, "RodUnits with the section and material (from "
                             "Design.from_physical)")
    if isinstance(nx, bool) or not isinstance(nx, (int, np.integer)) or not 5 <= nx <= 1001:
        raise ParameterError("nx", nx, "an integer 5..1001")
    if not (isinstance(validity, (int, float)) and 0.0 < validity <= 0.5):
        raise ParameterError("validity", validity, "a number in (0, 0.5]")


def _peaks(orbit: PeriodicOrbit, scales: RodUnits, nx: int, refinements: dict) -> tuple[BendingPeak, dict]:
    """The bending and combined peaks and the axial numbers of :func:`peak_stress` (its
    ``axial_tension`` ... ``compression_t`` fields, None without an axial force)."""
    L, E, c = scales.length, scales.E, scales.c
    kb, xb, tb = _bending_extreme(orbit, nx, refinements)
    bending = E * c * kb / L
    ts = orbit.t
    xs = np.linspace(0.0, 1.0, 4 * nx + 1)
    sig_b = E * c * np.abs(curvature(orbit, xs, ts)) / L
    P = axial_force(orbit, xs, ts)
    out = {"axial_tension": None, "axial_compression": None, "compression_force": None,
           "euler_ratio": None, "mode_force_min": None, "compression_t": None}
    if P is None:
        comb = sig_b
    else:
        F = P * scales.force                             # N
        sig_a = F / scales.A
        comb = np.abs(sig_a) + sig_b
        comp = float(max(0.0, -F.min()))
        t_comp = float(ts[np.unravel_index(int(np.argmin(F)), F.shape)[0]])
        # 2 int_0^1 F cos^2(pi x) dx by the trapezoidal rule on the fine grid
        wts = np.cos(PI * xs) ** 2
        mode = 2.0 * np.trapezoid(F * wts[None, :], xs, axis=1)
        out.update({"axial_tension": float(max(0.0, sig_a.max())),
                    "axial_compression": float(max(0.0, -sig_a.min())),
                    "compression_force": comp, "euler_ratio": comp / scales.euler_load,
                    "mode_force_min": float(mode.min()), "compression_t": t_comp})
    it, ix = np.unravel_index(int(np.argmax(comb)), comb.shape)
    combined, cx, ct = float(comb[it, ix]), float(xs[ix]), float(ts[it])
    # at the refined bending peak the combination is at least the bending stress plus the axial one there
    at_peak = bending + (0.0 if P is None else
                         abs(float(axial_force(orbit, [xb], [tb])[0, 0])) * scales.force / scales.A)
    if at_peak > combined:
        combined, cx, ct = at_peak, xb, tb
    return BendingPeak(float(bending), xb, tb, combined, cx, ct), out


def peak_bending(orbit: PeriodicOrbit, scales: RodUnits, nx: int = 41) -> BendingPeak:
    """The peak bending and combined stresses of :func:`peak_stress` alone, bit for bit its
    ``bending``/``combined`` numbers and their places, without the deflection extreme (a
    second search over the span) that only ``deflection_ratio`` needs: what a study of many
    samples that reports these two stresses asks for (cranksynth.analysis.sweep.quantities).

    Parameters and errors as :func:`peak_stress`'s (``nx``: 5..1001).
    """
    _check(orbit, scales, nx)
    return _peaks(orbit, scales, nx, {})[0]


def peak_stress(orbit: PeriodicOrbit, scales: RodUnits, nx: int = 41, validity: float = VALIDITY
                ) -> StressResult:
    """Peak bending, axial and combined stresses of a periodic response, with margins.

    Parameters
    ----------
    orbit : PeriodicOrbit
        A periodic response of a rod model (:func:`cranksynth.periodic_orbit`).
    scales : RodUnits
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
        RodUnits without a section (``RodUnits(omega_1t, length)`` alone), a model
        without a deflected shape, ``nx`` or ``validity`` out of range.

    Notes
    -----
    The bending stress is E c kappa with kappa the curvature of the model's
    deflected shape, maximized over the period (to the accuracy of
    ``orbit.amplitude``) and the span (scan, then a bounded search); for the
    single-mode rod it is E c (pi / L)^2 v_mid at mid-span, for the distributed
    rod E c |theta_x| / L (the span search then runs on the collocation
    polynomial near the peak time and only the final position is refined).
    The axial and
    combined stresses are maximized on the orbit's dense time samples and a
    grid of ``4 nx + 1`` positions (relative accuracy about 1e-4).
    """
    _check(orbit, scales, nx, validity)
    # the re-integrated intervals of the orbit, shared by the bending and deflection searches
    refinements: dict = {}
    peak, out = _peaks(orbit, scales, nx, refinements)
    dv = _deflection_extreme(orbit, nx, refinements)
    allowable = scales.allowable
    return StressResult(
        omega=float(orbit.omega), rpm=scales.rpm_from_omega(orbit.omega), bending=peak.bending,
        bending_x=peak.bending_x, bending_t=peak.bending_t, combined=peak.combined,
        combined_x=peak.combined_x, combined_t=peak.combined_t, allowable=allowable,
        safety_factor=None if allowable is None else allowable / peak.combined,
        euler_load=scales.euler_load, deflection_ratio=float(dv), validity=float(validity),
        cycle_revolutions=int(orbit.model.forcing_revolutions), **out)
