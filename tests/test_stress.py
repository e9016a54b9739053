"""Stresses of periodic responses (cranksynth.rod.stress) against independent computations.

* bending: the closed form E c (pi/L)^2 v_mid of a single-mode orbit; a
  finite-difference curvature of the deflection for a two-mode model whose
  peak is off mid-span; a brute-force maximum over a dense (x, t) grid;
* axial force: its Galerkin projection against the model's own equation
  (term by term, the documented misprints aside), and a rigid rod's force
  against finite differences of the slider's position;
* the Euler load, the safety factor, the validity flag, refusals.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import quad

import cranksynth as cs
from cranksynth.core.model import ForcedODE
from cranksynth.core.simulate import rhs_function
from cranksynth.rod import stress

PI = math.pi
ROD = dict(L=0.5, r=0.005, E=210e9, I=0.020 * 0.004**3 / 12, A=0.020 * 0.004, rho=7850.0,
           m_slider=0.157, mu_c=3.56e7)


@pytest.fixture(scope="module")
def default_rod():
    d, sc = cs.Design.from_physical(**ROD, variant="printed")
    return d, sc, cs.periodic_orbit(d, sc.omega_from_rpm(3000.0))


def test_bending_stress_is_the_closed_form_for_one_mode(default_rod):
    d, sc, orb = default_rod
    st = cs.peak_stress(orb, sc)
    v_mid = orb.amplitude * sc.length                      # m
    closed = sc.E * sc.c * (PI / sc.length) ** 2 * v_mid
    # the same refinement of the same polynomial as orbit.amplitude: agreement to rounding,
    # and the peak is at mid-span (the scan and the bounded search find x = 1/2 to 1e-9)
    assert st.bending == pytest.approx(closed, rel=1e-6)
    assert abs(st.bending_x - 0.5) < 1e-6
    assert 119e6 < st.bending < 122e6                      # "about 120 MPa" (issue 14)
    assert sc.c == pytest.approx(0.002, rel=1e-12)         # sqrt(3 I / A) = h/2 of the 4 mm depth
    assert st.deflection_ratio == pytest.approx(orb.amplitude, rel=1e-9) and st.valid


def test_euler_load_and_safety_factor():
    d, sc = cs.Design.from_physical(**ROD, allowable=250e6, variant="printed")
    assert sc.euler_load == pytest.approx(PI**2 * ROD["E"] * ROD["I"] / ROD["L"] ** 2, rel=1e-14)
    assert sc.force == pytest.approx(PI**2 * sc.euler_load, rel=1e-12)
    st = cs.peak_stress(cs.periodic_orbit(d, sc.omega_from_rpm(3000.0)), sc)
    assert st.safety_factor == pytest.approx(250e6 / st.combined, rel=1e-14)
    assert st.combined >= st.bending and st.combined <= st.bending + st.axial_tension + st.axial_compression
    assert st.euler_ratio == pytest.approx(st.compression_force / sc.euler_load, rel=1e-14)
    # a rod of the same length, twice as deep: the Euler load is 8 times larger (I ~ h^3)
    _, sc2 = cs.Design.from_physical(**{**ROD, "I": 8 * ROD["I"], "A": 2 * ROD["A"]})
    assert sc2.euler_load == pytest.approx(8 * sc.euler_load, rel=1e-12)
    assert sc2.c == pytest.approx(2 * sc.c, rel=1e-12)


def test_validity_flag_beyond_a_few_percent_of_L():
    d, sc = cs.Design.from_physical(**ROD, variant="printed")
    orb = cs.periodic_orbit(d, 0.92)                     # near the primary resonance: max |v| = 0.037
    st = cs.peak_stress(orb, sc)
    assert st.deflection_ratio == pytest.approx(orb.amplitude, rel=1e-9)
    assert st.deflection_ratio > stress.VALIDITY and not st.valid
    small = cs.peak_stress(cs.periodic_orbit(d, 0.4), sc)
    assert small.valid and small.deflection_ratio < 0.005


def test_refusals():
    d, sc = cs.Design.from_physical(**ROD, variant="printed")
    orb = cs.periodic_orbit(d, 0.5)
    with pytest.raises(cs.ParameterError):
        cs.peak_stress(orb, cs.RodUnits(omega_1t=sc.omega_1t, length=sc.length))
    with pytest.raises(cs.ParameterError):
        cs.peak_stress(orb, sc, nx=2)
    with pytest.raises(cs.ParameterError):
        cs.Design.from_physical(**ROD, c=-1.0)
    with pytest.raises(cs.ParameterError):
        cs.Design.from_physical(**ROD, allowable=0.0)
    duff = ForcedODE("duffing", n=2, rhs=lambda t, x, p: [x[1], -x[0] + p["F"] * ca.cos(p["omega"] * t)],
                     parameters={"F": 0.1, "omega": 1.0})
    with pytest.raises(cs.ParameterError, match="shape_weights"):
        cs.peak_stress(cs.periodic_orbit(duff.at(), 0.5), sc)


# ---------------------------------------------------------------------------
# several modes: a model that gives its own shape
# ---------------------------------------------------------------------------

class TwoModes(ForcedODE):
    """Two forced pinned-pinned modes, v(x, t) = q1 sin(pi x) + q2 sin(2 pi x)."""

    def shape_weights(self, x, derivative=0):
        x = np.asarray(x, float)
        k = np.array([PI, 2 * PI])
        S = np.sin(np.outer(x, k))
        C = np.cos(np.outer(x, k))
        f = {0: S, 1: C * k, 2: -S * k**2}[derivative]
        return np.hstack([f, np.zeros_like(f)])


def _two_modes():
    def rhs(t, x, p):
        q1, q2, u1, u2 = x[0], x[1], x[2], x[3]
        w = p["omega"]
        return [u1, u2, -0.04 * u1 - q1 + 0.01 * ca.cos(w * t),
                -0.16 * u2 - 16 * q2 + 0.08 * ca.sin(w * t)]
    return TwoModes("two_modes", n=4, rhs=rhs, parameters={"omega": 1.0})


def test_curvature_is_the_finite_difference_curvature_of_the_deflection():
    orb = cs.periodic_orbit(_two_modes().at(), 0.7)
    t = np.linspace(0.0, orb.period, 37)
    h = 1e-3
    for x in (0.13, 0.37, 0.5, 0.81):
        fd = (stress.deflection(orb, [x + h], t) - 2 * stress.deflection(orb, [x], t)
              + stress.deflection(orb, [x - h], t)) / h**2
        # central difference: error h^2 v''''/12 <= 1e-6 (2 pi)^4 |q| / 12, about 1e-4 of the curvature
        got = stress.curvature(orb, [x], t)
        assert np.abs(fd - got).max() <= 2e-4 * np.abs(got).max()
    # and the single-mode rod: its deflection is v(t) sin(pi x), the curvature -pi^2 of it
    d, _ = cs.Design.from_physical(**ROD, variant="printed")
    rod = cs.periodic_orbit(d, 0.6)
    tt = rod.t[::7]
    want = np.interp(tt, rod.t, rod.v) * np.sin(0.3 * PI)
    assert np.allclose(stress.deflection(rod, [0.3], tt)[:, 0], want, rtol=0, atol=1e-12)
    fd = (stress.deflection(rod, [0.3 + h], tt) - 2 * stress.deflection(rod, [0.3], tt)
          + stress.deflection(rod, [0.3 - h], tt)) / h**2
    assert np.abs(fd - stress.curvature(rod, [0.3], tt)).max() <= 1e-5 * np.abs(rod.v).max() * PI**2


def test_peak_bending_over_span_and_period_against_a_dense_grid():
    orb = cs.periodic_orbit(_two_modes().at(), 0.7)
    _, sc = cs.Design.from_physical(**ROD, variant="printed")
    st = cs.peak_stress(orb, sc)
    xs = np.linspace(0.0, 1.0, 2001)
    ts = np.linspace(0.0, orb.period, 4001)
    grid = np.abs(stress.curvature(orb, xs, ts)).max() * sc.E * sc.c / sc.length
    # a direct count over 8 million (x, t) points bounds the refined maximum from below and
    # comes within the grid's own resolution of it
    assert grid <= st.bending * (1 + 1e-9)
    assert st.bending <= grid * (1 + 1e-4)
    assert not 0.45 < st.bending_x < 0.55                 # the second mode moves the peak off mid-span


# ---------------------------------------------------------------------------
# the axial force
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("variant", ["printed", "consistent", "galerkin"])
def test_axial_force_projects_onto_the_models_equation(variant):
    """2 pi^2 v int_0^1 P cos^2(pi x) dx is the Galerkin projection of -(P v_x)_x; with the
    non-axial terms of the equation (inertia, damping, forcing, stiffness, the centrifugal
    -phi'^2 v) it must make the model's residual vanish at v'' = the model's acceleration,
    up to the terms in which the model differs from the projection (docs/model.md 4):
    printed 2 pi phi' T v v' (projection: no T); consistent pi^2 phi'' T v^3 (projection
    pi^2/2) and mu4 pi^4/2 v^2 v' (projection mu4 pi^4)."""
    rng = np.random.default_rng(7)
    d = cs.Design(S=0.7, xi=0.05, mu2=0.02, mu3=0.0, mu4=0.03, variant=variant)
    f = rhs_function(d.model)
    worst = 0.0
    for _ in range(12):
        t, om = rng.uniform(0, 10), rng.uniform(0.3, 3)
        v, vd = rng.uniform(-0.05, 0.05, 2)
        p = d.vector(om)
        x = np.array([v, vd])
        xd = np.asarray(f(t, x, p)).ravel()

        def weighted(s, t=t, x=x, xd=xd, p=p):
            return d.model.axial_force([t], [x], [xd], p, [s])[0, 0] * math.cos(PI * s) ** 2

        proj = 2 * PI**2 * v * quad(weighted, 0, 1, epsabs=1e-15, epsrel=1e-13)[0]
        th = om * t
        phi = -math.asin(d.xi * math.sin(th))
        phid = -d.xi * om * math.cos(th) / math.cos(phi)
        phidd = d.xi * (1 - d.xi**2) * om**2 * math.sin(th) / math.cos(phi) ** 3
        T = math.tan(phi)
        forcing = (2 / PI) * (phidd - 2 * d.xi * om**2 * math.sin(th - phi))
        rest = xd[1] + 2 * d.mu2 * vd + forcing + v - phid**2 * v
        if variant == "printed":
            model_minus_projection = 2 * PI * phid * (T - 1) * v * vd
        elif variant == "galerkin":
            model_minus_projection = 0.0       # the Galerkin rod is the projection itself
        else:
            model_minus_projection = (PI**2 / 2) * phidd * T * v**3 - d.mu4 * PI**4 / 2 * v**2 * vd
        worst = max(worst, abs(proj + rest + model_minus_projection))
    assert worst < 1e-12


def test_axial_force_of_a_rigid_rod_against_finite_differences():
    """v = 0: the slider end carries -(m4 Z'' + mu_s Z') / cos(phi) plus the tan(phi) share of the
    rod's transverse inertia; the crank end carries in addition the rod's axial inertia, the
    integral of -a_x = xi Omega^2 cos(theta - phi) + phi'^2 z over the length."""
    S, xi, mu4, om = 0.6, 0.08, 0.02, 1.3
    p = np.array([S, xi, 0.02, 0.0, mu4, om])
    h = 1e-4

    def phi(t):
        return -math.asin(xi * math.sin(om * t))

    def Z(t):                                      # slider position over L (eq. 4.12)
        return xi * math.cos(om * t) + math.cos(phi(t))

    for t in (0.3, 1.1, 2.0, 4.4):
        Zd = (Z(t + h) - Z(t - h)) / (2 * h)
        Zdd = (Z(t + h) - 2 * Z(t) + Z(t - h)) / h**2
        ph, phd = phi(t), (phi(t + h) - phi(t - h)) / (2 * h)
        phdd = (phi(t + h) - 2 * phi(t) + phi(t - h)) / h**2
        T = math.tan(ph)
        share = T * (-xi * om**2 * math.sin(om * t - ph) / 2 + phdd / 3)
        slider = -(S * Zdd + 2 * mu4 * Zd) / math.cos(ph)
        zero = np.zeros((1, 2))
        P = cs.models.rod("printed").axial_force([t], zero, zero, p, [0.0, 1.0])[0]
        assert P[1] == pytest.approx(slider + share, abs=1e-6)
        rod = quad(lambda z, t=t, ph=ph, phd=phd: xi * om**2 * math.cos(om * t - ph) + phd**2 * z, 0, 1)[0]
        assert P[0] - P[1] == pytest.approx(rod, abs=1e-6)


def test_default_rod_axial_numbers_are_plausible(default_rod):
    """Order of magnitude by hand: the slider's inertia m4 r omega^2 (1 + xi) = 78 N and the rod's
    rho A L r omega^2 = 155 N at 3000 rpm: the compression at the crank end is about their sum."""
    d, sc, orb = default_rod
    st = cs.peak_stress(orb, sc)
    w = 2 * PI * 3000 / 60
    by_hand = ROD["m_slider"] * ROD["r"] * w**2 * 1.01 + ROD["rho"] * ROD["A"] * ROD["L"] * ROD["r"] * w**2
    assert 0.85 * by_hand < st.compression_force < 1.05 * by_hand
    assert st.axial_compression == pytest.approx(st.compression_force / ROD["A"], rel=1e-12)
