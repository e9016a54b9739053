"""The distributed rod of chapter 2 (cranksynth.rod.distributed) and chapter 3's MMS results.

Independent references: the closed-form pinned-pinned Timoshenko frequencies,
the fixed bar with an end mass (beta tan beta = 1/S), the single-mode ODE of
cranksynth.rod.single_mode, scipy's Radau, and the model's own finer discretizations.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from cranksynth.errors import ParameterError
from cranksynth.rod import distributed as D
from cranksynth.rod.mms import coefficients as co
from cranksynth.rod.mms import distributed as md

sys.path.insert(0, str(Path(__file__).parent))
from distributed_periodic import Collocation, harmonic, scipy_residual  # noqa: E402

pi = math.pi
REST = dict(S=0.5, xi=0.0, mu2=0.0, mu3=0.0, mu4=0.0, omega=0.0, eta=0.02, alpha2=3.1, alpha3=1.0)


def timoshenko(n: int, eta: float, a2: float, a3: float) -> float:
    """Lower root of a2 a3 eta^4 W^2 - (1 + (a2 + a3) eta^2 k^2) W + k^4 = 0, W = pi^4 omega^2."""
    k2 = (n * pi) ** 2
    A, B, C = a2 * a3 * eta**4, 1 + (a2 + a3) * eta**2 * k2, k2 * k2
    W = (B - math.sqrt(B * B - 4 * A * C)) / (2 * A)
    return math.sqrt(W) / pi**2


def jacobian_at_rest(disc, p):
    return np.array(D.rhs_jacobian_function(disc)(0.0, np.zeros(disc.n_state), D.parameter_vector(p))[1])


# ---------------------------------------------------------------------------
# linearization at rest
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("eta,a2,a3", [(0.02, 3.1, 1.0), (0.1, 2.6, 1.2), (0.005, 3.1, 1.0)])
def test_transverse_frequencies_are_timoshenkos(eta, a2, a3):
    p = dict(REST, eta=eta, alpha2=a2, alpha3=a3)
    w = D.natural_frequencies(p, 4, "transverse")
    exact = np.array([timoshenko(n, eta, a2, a3) for n in range(1, 5)])
    # a stubby rod's second (shear) spectrum starts at the cut-off 1/(pi^2 eta^2 sqrt(a2 a3)) and
    # then interleaves with the flexural one: the uniform-shear mode (v = 0, theta constant)
    cutoff = 1 / (pi**2 * eta**2 * math.sqrt(a2 * a3))
    expected = np.sort(np.r_[exact, cutoff])[:4]
    assert np.max(np.abs(w / expected - 1)) < 1e-6
    if eta == 0.1:
        assert cutoff < exact[-1]              # the case where it matters
    # and the MMS module's closed form is the same function
    assert np.allclose([md.timoshenko_frequency(n, eta, a2, a3) for n in range(1, 5)], exact, rtol=1e-13)


@pytest.mark.parametrize("S", [pytest.param(0.5, marks=pytest.mark.slow), 0.0, 2.0])
def test_axial_frequency_is_the_bar_with_end_mass_and_converges_exponentially(S):
    beta = pi / 2 if S == 0 else brentq(lambda b: b * math.tan(b) - 1 / S, 1e-9, pi / 2 - 1e-12)
    eta = 0.01
    exact = beta / (pi**2 * eta)
    p = dict(REST, S=S, eta=eta)
    err = [abs(D.natural_frequencies(p, D.Discretization(1, 10, ax, 19), "axial")[0] / exact - 1)
           for ax in (2, 3, 4, 5, 6)]
    assert err[-1] < 1e-9
    for e0, e1 in zip(err[:-2], err[1:-1], strict=True):   # geometric, not algebraic, decrease
        assert e1 < e0 / 8
    shipped = D.natural_frequencies(p, 4, "axial")[0]
    assert abs(shipped / exact - 1) < 1e-6


def test_euler_bernoulli_limit_of_the_frequencies():
    """omega_n / n^2 - 1 = -Delta_3/n^2 + O(eta^4): the shift halves... quarters with eta."""
    shifts = []
    for eta in (4e-3, 2e-3, 1e-3):
        p = dict(REST, eta=eta)
        w = D.natural_frequencies(p, 3, "transverse")
        n = np.arange(1, 4)
        rel = w / n**2 - 1
        pred = np.array([-md.delta3(eta, 3.1, 1.0, k) / k**2 for k in n])
        assert np.all(np.abs(rel - pred) < 3 * (n * pi * eta) ** 4 * (3.1 + 1.0) ** 2)
        shifts.append(rel)
    ratio = np.array(shifts[0]) / np.array(shifts[1])
    assert np.all(np.abs(ratio - 4) < 0.05)


def test_axial_and_transverse_decouple_at_rest():
    disc = D.discretization(2)
    A = jacobian_at_rest(disc, dict(REST, mu2=0.02, mu3=0.01, mu4=0.05))
    sl = D.layout(disc)
    n = disc.n_dof
    ax = np.r_[np.arange(n)[sl["axial"]], n + np.arange(n)[sl["axial"]]]
    tr = np.r_[np.arange(n)[sl["transverse"]], n + np.arange(n)[sl["transverse"]]]
    assert np.max(np.abs(A[np.ix_(ax, tr)])) < 1e-12 * np.max(np.abs(A))
    assert np.max(np.abs(A[np.ix_(tr, ax)])) < 1e-12 * np.max(np.abs(A))


def test_bearing_friction_damps_at_the_rederived_rate():
    """(3.67)/(3.100) print a growth +n^2 mu3/pi^2; the rod's eigenvalues decay at 4 n^2 mu3/pi^2."""
    disc = D.discretization(2)
    p0 = dict(REST, eta=2e-3, mu2=0.0)
    rates = []
    for mu3 in (0.0, 0.01):
        lam = np.linalg.eigvals(jacobian_at_rest(disc, dict(p0, mu3=mu3)))
        lam = lam[lam.imag > 0.5]
        mode = [lam[np.argmin(np.abs(lam.imag - k * k))] for k in (1, 2)]
        rates.append([-m.real for m in mode])
    for k in (1, 2):
        got = rates[1][k - 1] - rates[0][k - 1]
        want = md.modal_damping(0.0, 0.01, k)
        assert abs(got / want - 1) < 0.02
        assert md.modal_damping(0.0, 0.01, k, "printed") < 0 < got


# ---------------------------------------------------------------------------
# structure of the formulation
# ---------------------------------------------------------------------------


def test_mass_matrix_form_and_block_structure():
    disc = D.discretization(1)
    rng = np.random.default_rng(1)
    x = rng.normal(size=disc.n_state) * 1e-3
    p = D.parameter_vector(dict(REST, xi=0.05, omega=1.3, mu2=0.02, mu3=0.01, mu4=0.03))
    t = ca.SX.sym("t")
    xs = ca.SX.sym("x", disc.n_state)
    pv, pd = D.symbolic_parameters()
    M, F = D.equations(t, xs, pd, disc, form="mass")
    f = D.equations(t, xs, pd, disc)
    q, qd = ca.SX.sym("q", disc.n_dof), ca.SX.sym("qd", disc.n_dof)
    T = D.mechanics(disc, q, qd, t, pd, True).T
    chk = ca.Function("chk", [t, xs, q, qd, pv],
                      [ca.mtimes(M, f) - F, ca.hessian(T, qd)[0] - D.mass_matrix(disc, t, pd)])
    r1, r2 = chk(0.7, x, x[:disc.n_dof], x[disc.n_dof:], p)
    assert float(ca.norm_inf(r1)) < 1e-10
    assert float(ca.norm_inf(r2)) < 1e-12


def test_kinematic_boundary_conditions_hold_identically():
    disc = D.discretization(1)
    rng = np.random.default_rng(2)
    x = rng.normal(size=disc.n_state) * 1e-2
    pvals = dict(REST, xi=0.2, omega=1.1, eta=0.05)
    for t in (0.3, 2.1):
        f = D.fields([0.0, 1.0], t, x, pvals, disc)
        phi = -math.asin(0.2 * math.sin(1.1 * t))
        assert abs(f["u"][0]) < 1e-15 and abs(f["v"][0]) < 1e-15
        assert abs(f["v"][1] + f["u"][1] * math.tan(phi)) < 1e-15
    wb, we = D.midspan_weights(disc)
    assert abs(D.fields([0.5], 0.0, x, pvals, disc)["v"][0] - wb @ x[D.layout(disc)["b"]]) < 1e-15


def test_bad_input_raises_parameter_error():
    bad_values = (("eta", 0.0), ("eta", 0.25), ("alpha2", 0.0), ("alpha3", -1.0), ("xi", 1.0), ("S", -0.1))
    for key, val in bad_values:
        with pytest.raises(ParameterError) as e:
            D.natural_frequencies(dict(REST, **{key: val}), 2)
        assert e.value.name == key
    with pytest.raises(ParameterError) as e:
        D.discretization(4, degree=9)
    assert e.value.name == "degree"
    for bad in (0, 25, 2.0):
        with pytest.raises(ParameterError):
            D.discretization(bad)
    with pytest.raises(ParameterError):
        D.natural_frequencies(REST, 2, kind="flexural")
    with pytest.raises(ParameterError):
        D.natural_frequencies({k: v for k, v in REST.items() if k != "alpha3"}, 2)
    with pytest.raises(ParameterError):
        D.natural_frequencies(REST, D.Discretization(3, 8, 2, 10), "axial")   # 2 axial dofs, 3 modes asked
    assert D.natural_frequencies(REST, D.Discretization(2, 6, 2, 8), "axial").size == 2


# ---------------------------------------------------------------------------
# chapter-3 coefficients against chapter 4 and the model
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("S", [0.0, 0.5, 1.7])
def test_chapter3_coefficients_reduce_to_chapter4_for_mode_1(S):
    assert math.isclose(md.delta1(S, 1), co.delta4(S), rel_tol=1e-14)
    assert math.isclose(md.delta2(S, 1), -co.delta2_distributed(S), rel_tol=1e-14)
    # the superharmonic-1/2 forcing vanishes at 2 Delta_1 = 6, S = (12/pi^2 - 1)/2 ~ 0.108 (3.125)
    assert md.half_forcing((12 / pi**2 - 1) / 2, 0.0) < 1e-15


def test_mms_frequency_shift_is_the_first_term_of_timoshenko():
    for eta in (0.004, 0.002):
        for n in (1, 2, 3):
            exact = timoshenko(n, eta, 3.1, 1.0)
            err = abs(md.natural_frequency(n, eta, 3.1, 1.0) - exact) / n**2
            assert err < 2 * ((n * pi * eta) ** 2 * 4.1) ** 2


# ---------------------------------------------------------------------------
# steady periodic response (slow: shooting with the stiff model)
# ---------------------------------------------------------------------------

BASE = dict(S=0.5, xi=0.01, mu2=0.02, mu3=0.0, mu4=0.0, eta=0.01, alpha2=3.1, alpha3=1.0)


def single_mode(form: str) -> ca.Function:
    """(4.21) as (t, x, p6) -> (xdot, A); 'faithful' = consistent with the printed v^3 coefficient."""
    from cranksynth.rod.single_mode import equation_terms, kinematics, symbols

    sym = symbols()
    m, q = equation_terms(sym, "consistent")
    if form == "faithful":
        phi, _, phidd = kinematics(sym.t, sym.p[1], sym.p[5])
        q = q - (pi**2 / 2) * phidd * ca.tan(phi) * sym.x[0] ** 3
    f = ca.vertcat(sym.x[1], -q / m)
    return ca.Function(form, [sym.t, sym.x, sym.p], [f, ca.jacobian(f, sym.x)])


def rod_q1_harmonic(p, omega, disc, n_steps=100, tableau="radau"):
    pv = D.parameter_vector(dict(p, omega=omega))
    col = Collocation(D.rhs_jacobian_function(disc), pv, tableau)
    orb = col.orbit(omega, np.zeros(disc.n_state), n_steps)
    sl = D.layout(disc)
    wb, we = D.modal_weights(disc, 1)

    def q1(t, X):
        phi = -np.arcsin(p["xi"] * np.sin(omega * t))
        return X[:, sl["b"]] @ wb - p["eta"] ** 2 * np.sin(phi) * X[:, sl["delta"]][:, 0] * we

    return orb, harmonic(orb, q1, tableau=tableau), pv


@pytest.mark.slow
def test_steady_response_tends_to_the_single_mode_ode(full):
    omegas = (0.5, 1.5) if full else (0.5,)
    etas = (0.02, 0.01, 0.005) if full else (0.02, 0.01)
    disc = D.discretization(1)
    for om in omegas:
        pv = np.array([BASE["S"], BASE["xi"], BASE["mu2"], 0.0, 0.0, om])
        ode = Collocation(single_mode("faithful"), pv).orbit(om, np.zeros(2), 400)
        ref = harmonic(ode, lambda t, X: X[:, 0])
        d = [rod_q1_harmonic(dict(BASE, eta=eta), om, disc, n_steps=80)[1] - ref for eta in etas]
        # the difference is O(eta^2) (shear, rotary and axial inertia) plus an eta-independent
        # remainder (Richardson) of O(xi^2) relative that no single-mode form has (docs/distributed.md 5.1)
        remainder = (4 * d[-1] - d[-2]) / 3
        assert abs(remainder) / abs(ref) < (5e-4 if om < 1 else 3e-3)
        assert abs(d[-1] - remainder) < abs(d[-2] - remainder) / 3.5
        if om < 1:
            assert 3.5 < abs(d[0]) / abs(d[1]) < 4.5


@pytest.mark.slow
def test_discretization_convergence_of_the_steady_response(full):
    """Doubling the polynomial degree (10 -> 20; reduced run 10 -> 12) changes the first harmonic of
    q_1 by < 1e-6 for a case-5-like rod with eta = 0.01 (measured: 3.5e-13)."""
    p = dict(BASE, eta=0.01)
    om = 0.5
    coarse = D.Discretization(1, 10, 10, 19)
    fine = D.Discretization(1, 20, 20, 34) if full else D.Discretization(1, 12, 12, 22)
    _, c_coarse, _ = rod_q1_harmonic(p, om, coarse, n_steps=80)
    _, c_fine, _ = rod_q1_harmonic(p, om, fine, n_steps=80)
    assert abs(c_coarse - c_fine) / abs(c_fine) < 1e-6


@pytest.mark.slow
def test_gauss_collocation_and_scipy_radau_agree_on_the_stiff_model():
    """Gauss collocation (the method of the n-state core) on a mesh that resolves neither the axial
    nor the shear time scale gives Radau IIA's orbit; scipy's variable-step Radau and BDF confirm it."""
    p = dict(BASE, eta=0.01)
    om = 0.5
    disc = D.Discretization(1, 10, 10, 19)
    orb, c_radau, pv = rod_q1_harmonic(p, om, disc, n_steps=80)
    _, c_gauss, _ = rod_q1_harmonic(p, om, disc, n_steps=80, tableau="gauss")
    assert abs(c_gauss - c_radau) / abs(c_radau) < 1e-7
    r, _ = scipy_residual(D.rhs_function(disc), pv, om, orb.x0, jac=D.rhs_jacobian_function(disc))
    assert r < 1e-7 * (1 + np.max(np.abs(orb.x0)))
    assert np.max(np.abs(orb.multipliers)) < 1
    # BDF too, without tiny steps: a few hundred over the period at rtol 1e-8 (measured 191 at 1e-6)
    f, fj = D.rhs_function(disc), D.rhs_jacobian_function(disc)
    sol = solve_ivp(lambda t, x: np.array(f(t, x, pv)).ravel(), (0, 2 * pi / om), orb.x0, method="BDF",
                    rtol=1e-8, atol=1e-11, jac=lambda t, x: np.array(fj(t, x, pv)[1]))
    assert sol.success and sol.t.size < 1500
    assert np.max(np.abs(sol.y[:, -1] - orb.x0)) < 1e-6 * (1 + np.max(np.abs(orb.x0)))

# ---------------------------------------------------------------------------
# mms.distributed: internal consistency of the amplitude equations
# ---------------------------------------------------------------------------

ROD = dict(S=0.5, xi=0.01, mu2=0.02, mu3=0.0, mu4=0.0, eta=0.005, alpha2=3.1, alpha3=1.0)


@pytest.mark.parametrize("S", [0.0, 0.5, 1.0])
def test_half_superharmonic_forcing_equals_chapter_4s_for_mode_1(S):
    """(3.122) with its parentheses restored is chapter 4's re-derived (4.102) forcing for n = 1."""
    assert math.isclose(md.half_forcing(S, 0.0), abs(co.half_forcing(S)), rel_tol=1e-13)
    assert math.isclose(md.half_forcing(S, 0.1), abs(co.half_forcing(S, mu4=0.1)), rel_tol=1e-13)


def test_transition_curves_width_center_and_tip():
    xi = np.array([0.001, 0.01, 0.02])
    lo, hi = md.transition_curves(ROD, xi)
    G = 2 * md.delta1(0.5)
    center = 2 * (1 - md.delta3(0.005, 3.1, 1.0))
    assert np.isnan(lo[0]) and np.isnan(hi[0])          # below the tip xi = mu2 / G = 0.002
    assert np.allclose((lo[1:] + hi[1:]) / 2, center)
    assert np.allclose((hi[1:] - lo[1:]) / 4, np.sqrt((xi[1:] * G) ** 2 - 0.02**2))
    # mu4 widens the tongue in the re-derived form and narrows it in (3.59)'s
    w_re = np.diff(md.transition_curves(dict(ROD, mu4=0.05), [0.01]), axis=0)[0, 0]
    w_pr = np.diff(md.transition_curves(dict(ROD, mu4=0.05), [0.01], coefficients="printed"), axis=0)[0, 0]
    assert w_re > hi[1] - lo[1] > w_pr


def test_primary_resonance_peak_and_backbone():
    p = dict(ROD, xi=0.002)
    r = md.primary_resonance(p, omega=(0.95, 1.05), points=2000)
    k = int(np.argmax(r.amplitude))
    a_p = r.amplitude[k]
    assert math.isclose(a_p, (p["xi"] / pi) / 0.02, rel_tol=1e-6)          # F / mu_e
    pred = 1 - md.delta3(0.005, 3.1, 1.0) + md.delta2(0.5) * a_p**2
    assert abs(r.omega[k] - pred) < 2e-4
    assert np.all(r.stable[[0, -1]])


def test_parametric_branches_start_at_the_transition_curves():
    p = dict(ROD, mu4=0.05)
    lo, hi = md.transition_curves(p, [p["xi"]])
    branches = md.parametric_resonance(p, omega=(1.7, 2.3), points=20001)
    a2 = branches[0]
    # the stable branch a2 exists inside the tongue and its amplitude vanishes at its edges
    inside = (a2.omega > lo[0] + 1e-3) & (a2.omega < hi[0] - 1e-3)
    assert inside.sum() > 100 and np.all(a2.stable[inside])
    edge = np.argmin(np.abs(a2.omega - hi[0]))
    assert a2.amplitude[edge] < 0.1 * np.max(a2.amplitude)


def test_subharmonic_needs_a_large_enough_xi():
    """With (3.147)'s printed root sqrt(p^2 - 4q) the branches would exist at xi -> 0."""
    lo = md.subharmonic_third(dict(ROD, xi=0.001))
    assert not lo.exists.any()
    hi = md.subharmonic_third(dict(ROD, xi=0.2, mu2=0.001))
    assert hi.exists.any()
    assert np.all(hi.a2[hi.exists] >= hi.a3[hi.exists])


def test_mms_bad_input():
    with pytest.raises(ParameterError):
        md.delta1(0.5, n=0)
    with pytest.raises(ParameterError):
        md.modal_damping(0.02, 0.0, coefficients="lumped")
    with pytest.raises(ParameterError):
        md.transition_curves(ROD, [1.5])
    with pytest.raises(ParameterError):
        md.primary_resonance(dict(ROD, eta=0.5))


@pytest.mark.slow
def test_half_superharmonic_peak_of_the_model_matches_3_122():
    """At Omega = omega_1T / 2 the 2 Omega harmonic of q_1 is the free oscillation of (3.122)."""
    p = dict(BASE, eta=0.005)
    disc = D.discretization(1)
    w1 = md.timoshenko_frequency(1, 0.005, 3.1, 1.0)
    om = w1 / 2
    pv = D.parameter_vector(dict(p, omega=om))
    col = Collocation(D.rhs_jacobian_function(disc), pv)
    orb = col.orbit(om, np.zeros(disc.n_state), 100)
    sl = D.layout(disc)
    wb, we = D.modal_weights(disc, 1)

    def q1(t, X):
        phi = -np.arcsin(p["xi"] * np.sin(om * t))
        return X[:, sl["b"]] @ wb - p["eta"] ** 2 * np.sin(phi) * X[:, sl["delta"]][:, 0] * we

    a_num = 2 * abs(harmonic(orb, q1, k=2))
    a_mms = p["xi"] ** 2 * md.half_forcing(p["S"], 0.0) / md.modal_damping(p["mu2"], 0.0)
    # first-order MMS: the non-resonant 2 Omega response (O(xi^2) without the 1/mu2) is left out
    assert abs(a_num / a_mms - 1) < 0.05


def test_field_helpers_on_known_states():
    """A uniform stretch u = eps x gives N L^2/(E I) = eps/eta^2; a pure mode-1 bend v = A sin(pi x)
    (theta = v_x, no shear) gives curvature -A pi^2 sin(pi x) and q_1 = A."""
    disc = D.discretization(2)
    sl = D.layout(disc)
    pvals = dict(REST, eta=0.01)
    eps = 1e-6
    x = np.zeros(disc.n_state)
    x[sl["delta"]] = eps / pvals["eta"] ** 2
    x[sl["a"]] = x[sl["delta"]][0] * disc.basis.end_coef_u
    xs = np.linspace(0, 1, 7)
    f = D.fields(xs, 0.0, x, pvals, disc)
    assert np.allclose(f["u"], eps * xs, atol=1e-18)
    assert np.allclose(f["axial_force"], eps / pvals["eta"] ** 2, rtol=1e-9)
    assert np.max(np.abs(f["curvature"])) < 1e-15
    y = np.zeros(disc.n_state)
    grid = np.linspace(0, 1, 300)
    Wb, _ = D.deflection_weights(disc, grid)
    A = 1e-3
    y[sl["b"]] = np.linalg.lstsq(Wb, A * np.sin(pi * grid), rcond=None)[0]
    g = D.fields(xs, 0.0, y, pvals, disc)
    assert np.allclose(g["curvature"], -A * pi**2 * np.sin(pi * xs), atol=1e-7 * A)   # degree-12 fit
    wb, we = D.modal_weights(disc, 1)
    assert abs(wb @ y[sl["b"]] - A) < 1e-12 * A
    assert np.allclose(g["v"], A * np.sin(pi * xs), atol=1e-11 * A)


def test_mms_frequency_warns_where_the_eta_expansion_fails():
    from cranksynth.rod.mms import MMSValidityWarning

    with pytest.warns(MMSValidityWarning):
        md.natural_frequency(1, 0.1, 30.0, 1.0)
