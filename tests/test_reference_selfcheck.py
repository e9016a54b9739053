"""Checks of the independent reference (tests/reference.py) against itself and exact math.

The other tests trust ``reference``; these tests are why.  Nothing here uses
CasADi: the references checked against are sympy (exact derivatives), complex
steps, finite differences of the flow, Liouville's formula and the
dissertation's numbers.
"""

import math

import numpy as np
import pytest
import reference as ref
import sympy as sp

import cranksynth as cs

CASE5 = cs.case(5)


def _designs():
    return [cs.Design(S=0.7, xi=0.3, mu2=0.05, mu3=0.2, mu4=0.1, variant=v) for v in ref.VARIANTS]


def test_kinematics_closed_forms_match_sympy():
    t, xi, om = sp.symbols("t xi omega", real=True)
    phi = -sp.asin(xi * sp.sin(om * t))
    f = sp.lambdify((t, xi, om), [phi, sp.diff(phi, t), sp.diff(phi, t, 2)], "math")
    rng = np.random.default_rng(0)
    for _ in range(200):
        tt, x, o = rng.uniform(0, 30), rng.uniform(1e-3, 0.95), rng.uniform(0.1, 4)
        exact = f(tt, x, o)
        got = ref.kinematics(tt, x, o)
        # closed forms vs sympy's derivative, both in double precision: a few
        # ulps of the largest magnitude (xi Omega^2 / (1 - xi^2)^(3/2) for phi'')
        scale = [1.0, x * o / math.sqrt(1 - x * x), x * o**2 / (1 - x * x) ** 1.5]
        for e, g, s in zip(exact, got, scale, strict=True):
            assert abs(e - g) <= 1e-13 * s


@pytest.mark.parametrize("variant", ref.VARIANTS)
def test_fast_polynomial_form_matches_literal_transcription(variant):
    d = _designs()[ref.VARIANTS.index(variant)]
    rng = np.random.default_rng(1)
    for _ in range(300):
        t, om = rng.uniform(0, 40), rng.uniform(0.1, 4)
        x = rng.uniform(-0.3, 0.3, 2)
        m, terms = ref.equation_terms(t, x[0], x[1], d, om)
        # rounding in a sum of ~15 terms evaluated in different orders, with
        # arguments Omega t up to 160 rad (phase error ~ 160 eps): 1e-13 of the
        # largest term is ample and a coefficient error would show at O(1)
        scale = sum(abs(v) for v in terms.values()) / abs(m)
        assert abs(ref.rhs(t, x, d, om)[1] - ref.rhs_literal(t, x, d, om)[1]) <= 1e-13 * scale
        c = ref.coefficients(t, d, om)
        v, vd = x
        q = (c["1"] + c["vd"] * vd + c["v"] * v + c["v2"] * v**2 + c["v3"] * v**3
             + c["v vd"] * v * vd + c["v2 vd"] * v**2 * vd + c["v vd2"] * v * vd**2)
        assert abs(q - sum(terms.values())) <= 1e-13 * sum(abs(v) for v in terms.values())
        assert abs(c["m:1"] + c["m:v"] * v + c["m:v2"] * v**2 - m) <= 1e-15 * abs(m)


@pytest.mark.parametrize("variant", ref.VARIANTS)
def test_analytic_jacobian_matches_complex_step_of_literal_form(variant):
    d = _designs()[ref.VARIANTS.index(variant)]
    rng = np.random.default_rng(2)
    h = 1e-30
    for _ in range(100):
        t, om = rng.uniform(0, 40), rng.uniform(0.1, 4)
        x = rng.uniform(-0.3, 0.3, 2)
        J = ref.rhs_jacobian(t, x, d, om)
        for j in range(2):
            xc = x.astype(complex)
            xc[j] += 1j * h
            col = np.imag(ref.rhs_literal(t, xc, d, om)) / h   # exact to rounding
            assert np.allclose(J[:, j], col, rtol=1e-12, atol=1e-12 * np.abs(J).max())


def test_omega_sensitivity_matches_finite_differences_of_flow():
    # d x(2 pi k; x0, Omega)/dOmega in theta-time from the sensitivity equation,
    # vs a central difference: truncation h^2 |x'''| ~ 1e-8, integration noise
    # 1e-13/h ~ 1e-9, so agreement to 1e-6 relative checks the equation
    for d in _designs():
        x0, om, h = np.array([0.02, -0.01]), 1.3, 1e-4
        _, _, s = ref._flow(d, om, x0, 1, 1e-13, 1e-15, sens=True)
        xp = ref._flow(d, om + h, x0, 1, 1e-13, 1e-15)[0]
        xm = ref._flow(d, om - h, x0, 1, 1e-13, 1e-15)[0]
        fd = (xp - xm) / (2 * h)
        assert np.allclose(s, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


@pytest.mark.parametrize("omega", [0.5, 1.5, 2.8])
def test_shooting_orbit_is_periodic_and_monodromy_consistent(omega):
    orb = ref.shooting_orbit(CASE5, omega)
    assert orb.residual < ref.NEWTON_TOL and orb.start == "guess"
    # an independent integration (t-time, other tolerances) returns to x0
    xT = ref.trace(CASE5, omega, orb.x0, [orb.period], rtol=1e-11, atol=1e-13)[:, -1]
    assert np.max(np.abs(xT - orb.x0)) < 1e-10
    # monodromy vs central differences of the flow (error ~ h^2 + 1e-12/h)
    h = 1e-5
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        xp = ref._flow(CASE5, omega, orb.x0 + e, 1, 1e-12, 1e-14)[0]
        xm = ref._flow(CASE5, omega, orb.x0 - e, 1, 1e-12, 1e-14)[0]
        assert np.allclose(orb.monodromy[:, j], (xp - xm) / (2 * h), atol=1e-6)
    # Liouville: det M = exp(int_0^T tr A dt), tr A = d f2 / d v'
    tt = np.linspace(0.0, orb.period, 2001)
    X = ref.trace(CASE5, omega, orb.x0, tt[1:])
    X = np.column_stack([orb.x0, X])
    tr = np.array([ref.rhs_jacobian(t, X[:, i], CASE5, omega)[1, 1] for i, t in enumerate(tt)])
    w = np.full(tt.size, 2.0)
    w[1:-1:2] = 4.0
    w[0] = w[-1] = 1.0
    integral = (tt[1] - tt[0]) / 3.0 * np.dot(w, tr)    # Simpson, error ~ 1e-12 here
    assert abs(np.linalg.det(orb.monodromy) - math.exp(integral)) < 1e-9
    # amplitude: the max over a grid of spacing h is a lower bound within
    # |v''| h^2 / 8; a second, 2000x finer grid around the coarse maximum (an
    # independent t-time integration) must then agree to |v''| (h/2000)^2/8
    # plus the two integrations' difference (measured ~1e-13; the brief asks
    # for ~1e-12): this checks the refinement on the dense output
    vmax = np.max(np.abs(X[0]))
    vdd = max(abs(ref.rhs(t, X[:, i], CASE5, omega)[1]) for i, t in enumerate(tt))
    dt = tt[1] - tt[0]
    assert vmax <= orb.amplitude + 1e-13
    assert orb.amplitude - vmax <= vdd * dt**2 / 8
    i = int(np.argmax(np.abs(X[0])))
    fine = np.linspace(max(tt[i] - dt, 1e-9), tt[i] + dt, 4001)
    vfine = np.max(np.abs(ref.trace(CASE5, omega, orb.x0, fine)[0]))
    assert abs(orb.amplitude - vfine) <= vdd * (fine[1] - fine[0]) ** 2 / 8 + 1e-12


def test_shooting_is_tolerance_independent():
    a = ref.shooting_orbit(CASE5, 1.5)
    b = ref.shooting_orbit(CASE5, 1.5, rtol=1e-10, atol=1e-13)
    assert np.max(np.abs(a.x0 - b.x0)) < 1e-10
    assert abs(a.amplitude - b.amplitude) < 1e-10
    assert np.allclose(a.multipliers, b.multipliers, atol=1e-8)


def test_period_two_orbit_of_a_period_one_solution():
    # the period-1 orbit seen as a period-2 orbit: same x0, monodromy M^2
    a = ref.shooting_orbit(CASE5, 1.5)
    b = ref.shooting_orbit(CASE5, 1.5, k=2, x0_guess=a.x0)
    assert np.max(np.abs(b.x0 - a.x0)) < 1e-11
    assert np.allclose(b.monodromy, a.monodromy @ a.monodromy, atol=1e-9)
    assert b.period == pytest.approx(2 * a.period)


def test_fallback_to_simulation(monkeypatch):
    calls = []
    newton = ref._newton

    def failing_first(*args, **kw):
        calls.append(args[2])
        if len(calls) == 1:
            raise ref.ShootingError("forced failure")
        return newton(*args, **kw)

    monkeypatch.setattr(ref, "_newton", failing_first)
    orb = ref.shooting_orbit(CASE5, 1.5)
    monkeypatch.undo()
    assert orb.start == "simulation" and len(calls) == 2
    # the second Newton started from the simulation's end state, which is close
    # to the orbit (transient e^(-mu2 t) over t ~ 25/mu2), not from the guess
    assert np.max(np.abs(calls[1] - orb.x0)) < 1e-6 < np.max(np.abs(calls[0] - orb.x0))
    assert np.max(np.abs(orb.x0 - ref.shooting_orbit(CASE5, 1.5).x0)) < 1e-12


def test_shooting_raises_instead_of_returning_garbage():
    # S = 0, xi = 0.5, undamped, Omega = 2: the inertia coefficient
    # 1 + pi tan(phi) v vanishes along the way (see test_simulate); no periodic
    # orbit is reachable from the linear guess nor by simulation
    d = cs.Design(S=0.0, xi=0.5, mu2=0.0, variant="printed")
    with pytest.raises(ref.ShootingError):
        ref.shooting_orbit(d, 2.0)


@pytest.mark.slow
def test_case5_special_points(full):
    pts = ref.REFERENCE_CASE5 if full else ref.REFERENCE_CASE5[::2]
    design_numbers = {0.938550823186: 0.9385508, 0.906930688501: 0.906931,
                      1.829736733673: 1.8297367, 2.226686649965: 2.2266866}
    for kind, omega, amp, lo, hi in pts:
        sp_ = ref.shooting_special_point(CASE5, kind, (lo, hi))
        assert sp_.kind == kind
        # Brent in arclength to 1e-12: the table's 12 digits, up to rounding
        assert abs(sp_.omega - omega) < 2e-12
        assert abs(sp_.amplitude - amp) < 1e-9
        target = 1.0 if kind == "LP" else -1.0
        assert np.min(np.abs(sp_.multipliers - target)) < 1e-9
        # the reference values (docs/validation.md section 2) are rounded to 7 decimals (6 for 0.906931)
        assert abs(sp_.omega - design_numbers[omega]) < (5e-7 if omega < 0.91 else 1e-7)


def test_special_point_outside_bracket_raises():
    # no PD between 1.0 and 1.6 on case 5's period-1 branch
    with pytest.raises(ref.ShootingError, match="no PD"):
        ref.shooting_special_point(CASE5, "PD", (1.2, 1.6))
