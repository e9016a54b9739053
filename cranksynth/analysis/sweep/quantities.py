"""What a tolerance study computes for one design: the quantities a designer signs off.

For a configured system (a rod design or ``model.at(...)``), in the model's
dimensionless terms (:mod:`cranksynth.analysis.sweep.tolerance` converts to SI):

* the response at the operating speed: ``amplitude`` (max |y| of the primary
  output, the rod's max |v_mid| / L), ``spectral_radius`` (largest Floquet
  multiplier modulus) and ``stable`` (1/0); given the rod's SI section
  (``stress``), also the rod's own peak stresses of that orbit from
  :func:`cranksynth.peak_stress`: ``peak_bending`` and ``peak_combined`` [Pa]
  (a physical rod's stress quantities, for every rod model);
* the principal parametric instability interval near ``near``: its ends
  ``pd1`` and ``pd2``, ``width`` and ``interval_status``
  (:data:`~cranksynth.analysis.sweep.tasks.STATUS_CODES`);
* superharmonic peaks: for each order k, the largest amplitude of the k-th
  harmonic over a band around 1/k (``h{k}_peak``) and where it is
  (``h{k}_omega``).

Each sample is computed on its own (cold starts), so its numbers do not
depend on the other samples, on the chunks or on the executor.  The ends of
the instability interval are found by Newton on ``det(M + I) = 0`` along
the orbit family, with the exact derivative along it
(:func:`cranksynth.core.sensitivity.monodromy_function_gradient`), from the
nominal design's period doublings and on the mesh
:func:`cranksynth.instability_width` uses (a tolerance study gives the
starts for models of up to :data:`NEWTON_MAX_STATES` states; larger ones run
the continuation directly); a peak by a secant iteration on
``dA/dOmega = 0`` with the exact slope (:func:`~cranksynth.core.sensitivity.harmonic_gradient`).
Where either does not converge, the robust method runs instead: the
continuation of :func:`cranksynth.instability_width`, or a scan of the band.
``tests/test_tolerance.py`` checks both against those robust methods.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from cranksynth.analysis.sweep.tasks import STATUS_CODES, register_task
from cranksynth.core._gauss import integrated_basis
from cranksynth.core.collocation import CollocationOptions, PeriodicOrbit, intervals_for, periodic_orbit
from cranksynth.core.continuation import IntervalStatus, NaturalOptions, instability_width, natural
from cranksynth.core.model import contract
from cranksynth.core.sensitivity import (
    harmonic_gradient,
    monodromy_function_gradient,
    orbit_linearization,
    state_sensitivities,
)
from cranksynth.errors import ConvergenceError, ParameterError, check_omega, check_positive
from cranksynth.rod.ranges import superharmonic
from cranksynth.rod.stress import curvature_weights, peak_bending
from cranksynth.rod.units import STRESS_FIELDS, RodUnits

__all__ = ["GROUPS", "NEWTON_MAX_STATES", "STRESS_SCALES", "band_peak", "bending_gradient", "interval_ends",
           "interval_mesh", "peak_band", "quantities", "refine_peak", "response_stress", "stress_scales",
           "validate_quantities"]

#: The quantity groups: what each computes.
GROUPS = {"response": ("amplitude", "spectral_radius", "stable"),
          "instability": ("pd1", "pd2", "width", "interval_status", "pd_fallback"),
          "superharmonic": ()}   # h{k}_peak, h{k}_omega for each order k

#: The :class:`~cranksynth.RodUnits` fields the ``stress`` parameter gives (SI: rad/s, m, Pa,
#: m^4, m^2, kg/m^3, m): what :func:`cranksynth.peak_stress` needs of the rod.
STRESS_SCALES = STRESS_FIELDS

#: Convergence of the Newton and secant iterations in Omega (the continuation
#: locates special points to 1e-10).
OMEGA_TOL = 1e-11

#: Iteration limit of those iterations before the robust method takes over.
MAX_ITER = 12

#: The largest model (states) whose samples' interval ends are found by Newton with the exact
#: derivative; larger models (the distributed rod, 46 states and more) go to the continuation
#: directly: the derivative contracts the monodromy's second derivatives, whose cost grows
#: far faster than the continuation's with the states, and on the 58-state rod Newton did not
#: reach OMEGA_TOL in MAX_ITER either (docs/sweeps.md, "Tolerance studies", measures both).
NEWTON_MAX_STATES = 24

#: Points of a band scan for a superharmonic peak (the resonance is about
#: 2 mu2 / k wide; the default band 0.3/k).
SCAN_POINTS = 61


def peak_band(order: int) -> tuple[float, float]:
    """The default band of the order-k superharmonic peak of a rod whose first natural
    frequency is 1: (0.85/k, 1.15/k), the window of :func:`cranksynth.rod.ranges.superharmonic`."""
    return superharmonic(order, None).window


def interval_mesh(system: Any, near: float, omega_range: tuple[float, float]) -> CollocationOptions:
    """The collocation options :func:`cranksynth.instability_width` uses on this range
    (a fixed mesh, fine enough for the lowest speed): the ends agree with it."""
    base = CollocationOptions()
    return replace(base, ntst=intervals_for(system, base, 2 * math.pi / omega_range[0], omega_range[0]))


def _flip(m: complex) -> bool:
    return abs(m.imag) <= 1e-9 * max(1.0, abs(m)) and m.real < -1.0


def _pd_newton(system: Any, w0: float, opts: CollocationOptions, lo: float, hi: float,
               guess: PeriodicOrbit | None = None) -> float | None:
    """Newton on g(Omega) = det(M + I) = 0 from w0 inside (lo, hi); None if it fails."""
    w, orb = float(w0), guess
    n = system.model.n
    for _ in range(MAX_ITER):
        try:
            # the orbit whose multiplier crosses -1 near w0, stable or not: no stable one is sought
            orb = periodic_orbit(system, w, guess=orb, options=opts, prefer_stable=False)
            g = float(np.linalg.det(orb.monodromy + np.eye(n)))
            dg = float(monodromy_function_gradient(orb, "PD")[-1])
        except (ConvergenceError, np.linalg.LinAlgError):
            return None
        if dg == 0.0 or not math.isfinite(g / dg):
            return None
        step = g / dg
        w -= step
        if not lo < w < hi:
            return None
        if abs(step) < OMEGA_TOL:
            return w
    return None


def interval_ends(system: Any, near: float, omega_range: tuple[float, float],
                  start: tuple[float, float] | None) -> dict[str, float]:
    """The principal parametric instability interval of one design.

    Parameters
    ----------
    system : configured system
    near : float
        A speed inside the interval (the rod's 2.0).
    omega_range : (float, float)
        The search range of :func:`cranksynth.instability_width`.
    start : (float, float) or None
        Newton starts for the two ends (the nominal design's); None uses the
        continuation only.

    Returns
    -------
    dict
        ``pd1``, ``pd2`` (nan where there is none), ``width``,
        ``interval_status`` and ``pd_fallback`` (1.0 where the continuation
        ran because Newton did not find an end, or found ends that do not
        bracket ``near``).
    """
    lo, hi = omega_range
    if start is not None:
        opts = interval_mesh(system, near, omega_range)
        # near is inside the interval: its period-1 orbit is unstable, no stable one is sought
        orb = periodic_orbit(system, near, options=opts, prefer_stable=False)
        if any(_flip(m) for m in orb.multipliers):
            pd1 = _pd_newton(system, start[0], opts, lo, near)
            pd2 = _pd_newton(system, start[1], opts, near, hi) if pd1 is not None else None
            if pd1 is not None and pd2 is not None:
                return {"pd1": pd1, "pd2": pd2, "width": pd2 - pd1,
                        "interval_status": STATUS_CODES[IntervalStatus.COMPLETE], "pd_fallback": 0.0}
    iv = instability_width(system, near=near, omega=omega_range)
    return {"pd1": iv.pd1.omega if iv.pd1 is not None else math.nan,
            "pd2": iv.pd2.omega if iv.pd2 is not None else math.nan, "width": float(iv.width),
            "interval_status": STATUS_CODES[iv.status], "pd_fallback": float(start is not None)}


def _slope(orb: PeriodicOrbit, order: int) -> tuple[float, float]:
    # crank order ``order`` is harmonic order k of Omega / k (k = 2: a four-stroke slider force)
    a, g = harmonic_gradient(orb, order * orb.k)
    return float(a), float(g[-1])


def refine_peak(system: Any, order: int, w0: float, band: tuple[float, float],
                opts: CollocationOptions, guess: PeriodicOrbit | None = None,
                h: float = 1e-4) -> PeriodicOrbit | None:
    """The local maximum of the order-k harmonic's amplitude near w0 inside ``band``:
    a secant iteration on dA/dOmega = 0 (exact slopes); None if it fails."""
    lo, hi = band
    try:
        o_a = periodic_orbit(system, w0, guess=guess, options=opts)
        w1 = w0 + h if w0 + h < hi else w0 - h
        o_b = periodic_orbit(system, w1, guess=o_a, options=opts)
        (_, s_a), (_, s_b) = _slope(o_a, order), _slope(o_b, order)
        a, b, cur = (w0, s_a), (w1, s_b), o_b
        for _ in range(MAX_ITER):
            if b[1] == a[1]:
                return None
            curv = (b[1] - a[1]) / (b[0] - a[0])
            w = b[0] - b[1] / curv
            if not lo < w < hi:
                return None
            cur = periodic_orbit(system, w, guess=cur, options=opts)
            a, b = b, (w, _slope(cur, order)[1])
            if abs(b[0] - a[0]) < OMEGA_TOL:
                # a maximum: the slope falls through zero
                return cur if curv < 0 else None
    except ConvergenceError:
        return None
    return None


def band_peak(system: Any, order: int, band: tuple[float, float],
              points: int = SCAN_POINTS) -> PeriodicOrbit:
    """The largest amplitude of the order-k harmonic over a band: a warm-started scan,
    then :func:`refine_peak` from its largest sample (the sample itself if the
    maximum is at an end of the band).

    Raises
    ------
    ConvergenceError
        An orbit of the scan does not converge.
    """
    lo, hi = band
    base = CollocationOptions()
    # the mesh of the orbits' period: the forcing's (two revolutions for a four-stroke force)
    k = system.model.forcing_revolutions
    opts = replace(base, ntst=intervals_for(system, base, 2 * math.pi * k / lo, lo))
    ws = np.linspace(lo, hi, points)
    orbits = natural(system, ws, options=NaturalOptions(collocation=opts)).require()
    amps = [o.harmonic(order * k) for o in orbits]
    i = int(np.argmax(amps))
    if 0 < i < points - 1:
        best = refine_peak(system, order, float(ws[i]), band, opts, guess=orbits[i],
                           h=float(ws[1] - ws[0]) / 4)
        if best is not None and best.harmonic(order * k) >= amps[i]:
            return best
    return orbits[i]


def stress_scales(stress: dict) -> RodUnits:
    """The :class:`~cranksynth.RodUnits` of a ``stress`` parameter (a dict of :data:`STRESS_SCALES`)."""
    return RodUnits(**{k: float(stress[k]) for k in STRESS_SCALES})


def response_stress(orbit: PeriodicOrbit, stress: dict) -> dict[str, float]:
    """``peak_bending`` and ``peak_combined`` [Pa] of an orbit, and where and when the bending
    peak is (``peak_bending_x``, fraction of L; ``peak_bending_t``, dimensionless time):
    :func:`cranksynth.peak_stress`'s numbers with the rod's SI section ``stress``, bit for bit, from
    :func:`cranksynth.rod.stress.peak_bending` (the deflection extreme, which a sample does not report,
    is not searched for)."""
    st = peak_bending(orbit, stress_scales(stress))
    return {"peak_bending": st.bending, "peak_combined": st.combined, "peak_bending_x": st.bending_x,
            "peak_bending_t": st.bending_t}


def bending_gradient(orbit: PeriodicOrbit, stress: dict, x: float, t: float) -> np.ndarray:
    """d(peak bending stress)/dp [Pa per unit of each parameter, Omega last] of a rod at its
    peak (x, t) (``peak_bending_x``, ``peak_bending_t`` of :func:`response_stress`): the
    derivative of :func:`cranksynth.peak_stress`'s ``bending``, E c |W(x; p) @ state(t)| / L,
    for every rod model (single-mode, N-mode, exact, distributed).

    The envelope theorem at the maximizer of |W(x; p) @ state(t)| over x and t, as
    :func:`cranksynth.core.sensitivity.amplitude_gradient` does over t: the state's exact
    sensitivity on the collocation polynomial at t (implicit function theorem), and the
    weights' own derivative.  W is the curvature weights of
    :func:`cranksynth.rod.stress.curvature_weights`: v_xx of the modal shape for the
    Euler-Bernoulli rods (no parameter in it), and for the distributed rod the Timoshenko
    curvature theta_x = v_xx - alpha2 eta^2 g_x, which depends on eta and alpha2 through its
    shear part only, whose derivatives are 2 / eta and 1 / alpha2 times that part.
    """
    sc = stress_scales(stress)
    model = orbit.model
    p = np.asarray(orbit.design.vector(orbit.omega), float)
    W = curvature_weights(orbit, np.array([x]))[0]
    dW = np.zeros((p.size, W.size))
    # the same test as peak_stress's: a model with its own curvature weights (the Timoshenko rod)
    own = contract(model)
    if own.curvature_weights is not None:
        shear = W - np.asarray(own.shape_weights(np.array([x]), 2), float)[0]
        names = list(model.parameter_names)
        ie, ia = names.index("eta"), names.index("alpha2")
        dW[ie], dW[ia] = 2.0 * shear / p[ie], shear / p[ia]
    system, lin, *_ = orbit_linearization(orbit)
    dx, dK = state_sensitivities(lin)
    j, s = orbit.locate(np.array([float(t)]))
    j, s = int(j[0]), float(s[0])
    Ws = integrated_basis(orbit.ncol, (s,), orbit.scheme)[0]                     # (ncol,)
    dKj = dK.reshape(orbit.ntst, orbit.ncol, system.n, -1)[j]                   # (ncol, n, np)
    dX = dx[j] + orbit.mesh_h[j] * np.einsum("m,mnp->np", Ws, dKj)              # (n, np)
    X = orbit.state(np.array([float(t)]))[0]
    return sc.E * sc.c / sc.length * float(np.sign(W @ X)) * (W @ dX + dW @ X)


def quantities(system: Any, omega: float | None = None, near: float | None = None,
               omega_range: Sequence[float] | None = None, pd_start: Sequence[float] | None = None,
               peaks: Sequence[Sequence[float]] = (), stress: dict | None = None) -> dict[str, float]:
    """The quantities of one design (the ``"tolerance_quantities"`` task).

    Parameters
    ----------
    system : configured system
    omega : float or None
        Operating speed (the rod's frequency ratio); None skips the response.
    near : float or None
        A speed inside the parametric instability interval; None skips it.
    omega_range : (float, float), optional
        Its search range (default ``(near / 2.5, 1.6 near)``, as
        :func:`cranksynth.instability_width`).
    pd_start : (float, float), optional
        Newton starts for its ends (the nominal design's); None: continuation.
    peaks : sequence of (order, lo, hi, start)
        Superharmonic peaks to locate: the harmonic order, its band and the
        secant's start (the nominal peak; nan scans the band).

    Returns
    -------
    dict
        See the module docstring.

    Raises
    ------
    ConvergenceError
        An orbit, the interval or a peak could not be computed (the sample is
        recorded as failed).
    """
    out: dict[str, float] = {}
    if omega is not None:
        orb = periodic_orbit(system, omega)
        out.update(amplitude=orb.amplitude_fast, spectral_radius=orb.spectral_radius,
                   stable=float(orb.stable))
        if stress is not None:
            out.update(response_stress(orb, stress))
    if near is not None:
        rng = tuple(omega_range) if omega_range is not None else (near / 2.5, 1.6 * near)
        out.update(interval_ends(system, near, rng, tuple(pd_start) if pd_start is not None else None))
    for order, lo, hi, w0 in peaks:
        order = int(order)
        best = None
        if math.isfinite(w0):
            k = system.model.forcing_revolutions
            opts = replace(CollocationOptions(), ntst=intervals_for(system, CollocationOptions(),
                                                                    2 * math.pi * k / lo, lo))
            best = refine_peak(system, order, float(w0), (lo, hi), opts)
        if best is None:
            best = band_peak(system, order, (lo, hi))
        out[f"h{order}_peak"] = best.harmonic(order * best.k)
        out[f"h{order}_omega"] = best.omega
    return out


def validate_quantities(p: dict) -> dict:
    """Check the parameters of :func:`quantities` (finite speeds, bands, orders)."""
    p = dict(p)
    if p["omega"] is not None:
        p["omega"] = check_omega(p["omega"])
    if p["near"] is not None:
        p["near"] = check_omega(p["near"], "near")
        rng = p["omega_range"]
        if rng is not None:
            lo, hi = (check_omega(x, "omega_range") for x in rng)
            if not lo < p["near"] < hi:
                raise ParameterError("omega_range", rng, f"(lo, hi) with lo < near={p['near']:g} < hi")
            p["omega_range"] = [lo, hi]
        if p["pd_start"] is not None:
            p["pd_start"] = [check_omega(x, "pd_start") for x in p["pd_start"]]
    peaks = []
    for item in p["peaks"] or ():
        if not isinstance(item, Sequence) or len(item) != 4:
            raise ParameterError("peaks", item, "(order, lo, hi, start) entries")
        order, lo, hi, w0 = item
        if not isinstance(order, int) or isinstance(order, bool) or not 1 <= order <= 16:
            raise ParameterError("peaks", item, "an integer order 1..16")
        lo, hi = check_omega(lo, "peaks"), check_omega(hi, "peaks")
        if not lo < hi:
            raise ParameterError("peaks", item, "a band lo < hi")
        peaks.append([order, lo, hi, float(w0)])
    p["peaks"] = peaks
    stress = p.get("stress")
    if stress is not None:
        if not isinstance(stress, dict) or set(stress) != set(STRESS_SCALES):
            raise ParameterError("stress", stress, "a dict of the rod's " + ", ".join(STRESS_SCALES)
                                 + " (SI)")
        p["stress"] = {k: check_positive(f"stress.{k}", stress[k]) for k in STRESS_SCALES}
    return p


register_task("tolerance_quantities", quantities,
              defaults={"omega": None, "near": None, "omega_range": None, "pd_start": None, "peaks": (),
                        "stress": None},
              validate=validate_quantities,
              doc="what a tolerance study computes per design: the response at omega, the "
                  "instability interval near `near`, superharmonic peaks; the response's peak "
                  "stresses given the rod's SI section `stress`")
