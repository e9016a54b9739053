"""Stresses, optimization, tongues and sweeps of the chapter-2 distributed rod.

Independent references: the axial force of a rigid rod from d'Alembert's principle (written
out below from the crank kinematics alone), the N-mode Galerkin rod's bending stress in the
Euler-Bernoulli limit eta -> 0, scans of an objective over the optimized variable, finite
differences of tight orbits, the galerkin single-mode design's period doublings (which the
rod's approach as O(eta^2), docs/distributed.md 5.3, 8.4), and direct calls for the sweeps.
The rod is discretized at degree 8 here (``distributed_rod(1, degree=8)``: first harmonic of
q_1 within 5.5e-7 of the shipped degree at Omega = 1.5, docs/distributed.md 8.2) so that each
test takes seconds.
"""

from __future__ import annotations

import numpy as np
import pytest

import cranksynth as cs
from cranksynth.analysis import design as dz
from cranksynth.errors import ParameterError
from cranksynth.rod import distributed as D
from cranksynth.rod import stress
from cranksynth.rod.units import RodUnits

CASE5 = dict(S=0.5, xi=0.01, mu2=0.02, mu3=0.0, mu4=0.0)
#: A rod's SI scales (the stresses are compared between models at the same scales).
SCALES = RodUnits(omega_1t=100.0, length=0.5, E=210e9, I=1.0e-10, A=8e-5, rho=7850.0, c=0.002)


def rod(eta: float = 0.01, degree: int = 8, **kw):
    values = dict(CASE5, eta=eta, alpha2=3.1, alpha3=1.0)
    values.update(kw)
    return cs.models.distributed_rod(1, degree=degree).at(**values)


# ---------------------------------------------------------------------------
# peak stress
# ---------------------------------------------------------------------------


def rigid_axial_force(t, x, S: float, xi: float, mu4: float, om: float) -> np.ndarray:
    """N(x, t) / (rho A L^2 omega_1t^2) of a rigid rod (tension positive), by d'Alembert.

    The crank pin A = xi (cos theta, sin theta), theta = Omega t, the rod along
    e = (cos phi, sin phi) with sin phi = -xi sin theta, the slider at Z = xi cos theta +
    cos phi on the x axis, its inertia S Z'' and friction 2 mu4 Z' (units rho A L^2
    omega_1t^2), a guide force R normal to the axis, pins without moments.  The moment
    of the rod about A fixes the normal part of the end force, F_B . n = int_0^1 s a . n ds;
    the axial force is F_B . e - int_x^1 a . e ds, with a(s) = a_A + s (phi'' n - phi'^2 e).
    """
    th = om * np.asarray(t, float)
    phi = np.arcsin(-xi * np.sin(th))
    c, s = np.cos(phi), np.sin(phi)
    phid = -xi * om * np.cos(th) / c
    phidd = (xi * om**2 * np.sin(th) + s * phid**2) / c
    aA = -xi * om**2 * np.stack([np.cos(th), np.sin(th)])
    aAe = aA[0] * c + aA[1] * s
    aAn = -aA[0] * s + aA[1] * c
    Zd = -xi * om * np.sin(th) - s * phid
    Zdd = -xi * om**2 * np.cos(th) - c * phid**2 - s * phidd
    slider = S * Zdd + 2.0 * mu4 * Zd
    R = (aAn / 2.0 + phidd / 3.0 - slider * s) / c
    FBe = -slider * c + R * s
    X = np.asarray(x, float)[None, :]
    return FBe[:, None] - (aAe[:, None] * (1.0 - X) - phid[:, None] ** 2 * (1.0 - X**2) / 2.0)


@pytest.mark.parametrize("omega,tol", [(0.2, 1e-3), (0.5, 4e-3)])
def test_axial_force_is_the_rigid_rods_dalembert_force(omega, tol):
    """At low speed the rod's axial force E A (e0 + 2 mu2 e0_t) is the rigid rod's inertia force:
    the slider's and the rod's, with the slider friction.  What is left is the elastic part,
    O(max|v|) relative (the (2 phi' v' + phi'' v) terms of docs/strength.md 3: max|v| = 2.6e-4 at
    Omega = 0.2, 2.1e-3 at 0.5), and the axial dynamics, (Omega/10.9)^2 <= 2e-3."""
    d = rod(0.01, mu4=0.05)
    orb = cs.periodic_orbit(d, omega)
    xs = np.linspace(0.0, 1.0, 11)
    P = stress.axial_force(orb, xs, orb.t)
    R = rigid_axial_force(orb.t, xs, 0.5, 0.01, 0.05, omega)
    err = np.abs(P - R).max() / np.abs(R).max()
    assert err < tol, err
    st = cs.peak_stress(orb, SCALES)
    F = R * SCALES.force
    assert abs(st.axial_compression / (-F.min() / SCALES.A) - 1) < 2 * tol
    assert abs(st.axial_tension / (F.max() / SCALES.A) - 1) < 2 * tol


@pytest.mark.slow
def test_bending_stress_approaches_the_euler_bernoulli_rods_as_eta_falls():
    """The bending stress E c max|theta_x| / L of the Timoshenko rod against the 12-mode Galerkin
    rod's E c max|v_xx| / L (the Euler-Bernoulli limit; its own truncation: 2.8e-4 between 10 and
    12 modes): the difference shrinks with eta (measured 1.1e-3, 4.9e-4, 1.7e-4 at eta = 0.01,
    0.005, 0.0025)."""
    omega = 0.5
    ref = cs.peak_stress(cs.periodic_orbit(cs.Design(**CASE5, modes=12, variant="galerkin"), omega),
                         SCALES).bending
    diffs = []
    for eta in (0.01, 0.005, 0.0025):
        st = cs.peak_stress(cs.periodic_orbit(rod(eta), omega), SCALES)
        diffs.append(abs(st.bending / ref - 1))
        assert 0.44 < st.bending_x < 0.46          # the peak lies off mid-span (higher modes)
    assert diffs[0] > diffs[1] > diffs[2], diffs
    assert diffs[2] < 5e-4, diffs


def test_bending_moment_at_the_pins_is_the_bearing_friction_moment():
    """The bending moment E I theta_x at the crank pin is the bearing's friction moment
    mu_b (omega - phi_t - theta_t(0)) (docs/distributed.md 2.2, departure 5): theta_x(0) =
    -2 mu3 (Omega - phi' - theta'(0)), about 2e-2 here.  The rod meets it to 2.5e-6 (the
    Ritz form meets natural conditions weakly); v_xx, the Euler-Bernoulli curvature, misses
    it by 9e-5 (the shear part alpha2 eta^2 g_x of the curvature is the transverse load)."""
    om, mu3, eta = 0.5, 0.02, 0.01
    d = rod(eta, mu3=mu3)
    orb = cs.periodic_orbit(d, om)
    t = orb.t
    p = dict(zip(d.model.parameter_names, d.vector(om), strict=True))
    h = 1e-5

    def theta0(tt):
        return np.array([D.fields([0.0], ti, orb.state(np.array([ti]))[0], p, d.model.disc)["theta"][0]
                         for ti in tt])

    theta_t = (theta0(t + h) - theta0(t - h)) / (2 * h)
    phid = -0.01 * om * np.cos(om * t) / np.sqrt(1 - (0.01 * np.sin(om * t)) ** 2)
    moment = -2 * mu3 * (om - phid - theta_t)
    kappa = stress.curvature(orb, [0.0], t)[:, 0]
    assert np.abs(moment).min() > 1.9e-2
    assert np.abs(kappa - moment).max() < 1e-5
    assert np.abs(orb.deflection([0.0], derivative=2)[:, 0] - moment).max() > 5e-5
    st = cs.peak_stress(orb, SCALES)
    assert st.bending >= SCALES.E * SCALES.c * np.abs(kappa).max() / SCALES.length * (1 - 1e-12)


# ---------------------------------------------------------------------------
# optimization over the section (eta)
# ---------------------------------------------------------------------------

#: Degree 6 for the optimizer tests: the optimizer and its independent check use the same
#: discretization, so its accuracy (1.2e-4 in the forced axial field) does not enter.
OPT_DEGREE = 6


@pytest.mark.parametrize("name", ["eta", "S", "xi", "mu2"])
def test_gradients_over_the_section_are_the_finite_differences(name):
    """The exact gradients the optimizers use (implicit function theorem on the collocation
    system, the distributed rod's structured stage blocks) against central differences of
    orbits on the same mesh (h = 1e-4 of the value; the difference's own error ~1e-8)."""
    d = rod(0.015, degree=OPT_DEGREE)
    i = d.model.parameter_names.index(name)
    om = 1.2
    orb = cs.periodic_orbit(d, om)
    h1, gh = cs.sensitivity.harmonic_gradient(orb, 1)
    a, ga = cs.sensitivity.amplitude_gradient(orb)
    v = d.value(name)
    step = 1e-4 * v
    up = cs.periodic_orbit(d.replace(**{name: v + step}), om)
    dn = cs.periodic_orbit(d.replace(**{name: v - step}), om)
    assert up.ntst == dn.ntst == orb.ntst
    fd_h = (up.harmonic(1) - dn.harmonic(1)) / (2 * step)
    fd_a = (up.amplitude - dn.amplitude) / (2 * step)
    assert abs(gh[i] - fd_h) <= 1e-6 * abs(fd_h) + 1e-10, (gh[i], fd_h)
    assert abs(ga[i] - fd_a) <= 1e-5 * abs(fd_a) + 1e-9, (ga[i], fd_a)


def _section_problem(eta0: float, limit: float):
    """Minimize the first harmonic above resonance (Omega = 1.2: it falls as eta lowers omega_1)
    with the amplitude below resonance (Omega = 0.8: it grows) held under a limit."""
    return dz.DesignProblem(base=rod(eta0, degree=OPT_DEGREE), variables={"eta": (0.005, 0.03)},
                            objective=dz.superharmonic_amplitude(1, 1.2),
                            constraints=(dz.amplitude_limit(0.8, limit),))


@pytest.mark.slow
def test_optimizing_the_section_stops_where_the_amplitude_limit_binds(full):
    """The optimum of the one-variable problem is where the constraint becomes active: a scan
    shows the objective falling over the whole range and the constraint amplitude rising, and
    brentq on the constraint (orbits only, no gradients) gives eta* = 0.0187275; the SCP lands
    within 1e-6 of it.  From the infeasible side (eta = 0.02) it takes 3 iterations; from the
    feasible side (eta = 0.015, full run) 27, each linearized step overshooting the convex
    constraint and being rejected once before the radius fits."""
    from scipy.optimize import brentq

    limit = 0.0117
    base = rod(0.015, degree=OPT_DEGREE)
    scan = np.linspace(0.005, 0.03, 4)
    obj = [cs.periodic_orbit(base.replace(eta=e), 1.2).harmonic(1) for e in scan]
    con = [cs.periodic_orbit(base.replace(eta=e), 0.8).amplitude for e in scan]
    assert np.all(np.diff(obj) < 0) and np.all(np.diff(con) > 0)
    assert con[0] < limit < con[-1]
    root = brentq(lambda e: cs.periodic_orbit(base.replace(eta=e), 0.8).amplitude - limit,
                  0.015, 0.02, xtol=1e-9)
    best = cs.periodic_orbit(base.replace(eta=root), 1.2).harmonic(1)
    for eta0 in ((0.02, 0.015) if full else (0.02,)):
        res = cs.optimize(_section_problem(eta0, limit), method="scp")
        assert res.ok, res.message
        # the SCP stops on its predicted merit decrease (opt_tol): measured 2.5e-6 in eta, 1.5e-7
        # in the objective, on the feasible side
        assert abs(res.z[0] / root - 1) < 1e-5, (res.z, root)
        assert 0.0 <= res.objective / best - 1 < 1e-6, (res.objective, best)
        assert abs(res.objective / cs.periodic_orbit(res.design, 1.2).harmonic(1) - 1) < 1e-12
        assert res.design.value("eta") == res.z[0]


@pytest.mark.slow
def test_optimizing_section_and_mass_ratio_together(full):
    """Two variables, eta and S: a heavier slider lowers the response above resonance 11 times more
    per unit of the constraint it uses (at eta = 0.015: dh/dS / dA/dS = -11.3 against -1.71 for
    eta), so S goes to its bound and eta to where the amplitude limit binds at that S (brentq on
    orbits).  Measured: S = 0.99978 (the SCP's stopping precision, 2.7e-4 of the range), eta
    1.2e-5 below the root (feasible); 24 iterations, 10-28 s, hence full runs only."""
    if not full:
        pytest.skip("a two-variable SCP on the distributed rod (about 30 s); CRANKSYNTH_FULL=1")
    from scipy.optimize import brentq

    limit = 0.0117
    prob = dz.DesignProblem(base=rod(0.015, degree=OPT_DEGREE),
                            variables={"eta": (0.005, 0.03), "S": (0.2, 1.0)},
                            objective=dz.superharmonic_amplitude(1, 1.2),
                            constraints=(dz.amplitude_limit(0.8, limit),))
    res = cs.optimize(prob, method="scp")
    assert res.ok, res.message
    eta, S = res.z
    assert 1.0 - S < 1e-3, res.z
    at_S = rod(0.015, degree=OPT_DEGREE, S=float(S))
    root = brentq(lambda e: cs.periodic_orbit(at_S.replace(eta=e), 0.8).amplitude - limit, 0.015, 0.02,
                  xtol=1e-9)
    assert abs(eta / root - 1) < 5e-5, (eta, root)


def test_continuation_in_eta_reaches_the_direct_orbit():
    """The section as a continuation parameter (its arclength weights depend on eta themselves):
    from eta = 0.01 to 0.03 at Omega = 1.5 the branch ends on the orbit solved there directly
    (measured 2.7e-9 apart: the corrector's tolerance)."""
    d = rod(0.01, degree=OPT_DEGREE)
    br = cs.continuation(d, "eta", (0.01, 0.03), omega=1.5)
    assert br.complete
    end = int(np.argmin(np.abs(br.values - 0.03)))
    assert br.values[end] == pytest.approx(0.03, abs=1e-12)
    direct = cs.periodic_orbit(d.replace(eta=0.03), 1.5)
    assert abs(br.amplitude[end] / direct.amplitude - 1) < 1e-7


def test_the_simultaneous_nlp_refuses_the_distributed_rod():
    prob = _section_problem(0.02, 0.0117)
    with pytest.raises(ParameterError, match="method"):
        cs.optimize(prob, method="nlp")


def test_a_design_problem_takes_the_distributed_design_and_its_domain():
    d = cs.Design(**CASE5, eta=0.01, alpha2=3.1)
    prob = dz.DesignProblem(base=d, variables={"eta": (0.005, 0.02), "S": (0.1, 1.0)},
                            objective=dz.superharmonic_amplitude(1, 1.2))
    assert prob.design([0.012, 0.4]).eta == 0.012 and prob.design([0.012, 0.4]).S == 0.4
    assert prob.design([0.012, 0.4]).model is d.model
    with pytest.raises(ParameterError, match="eta"):
        dz.DesignProblem(base=d, variables={"eta": (0.0, 0.02)}, objective=dz.superharmonic_amplitude(1, 1.2))
    with pytest.raises(ParameterError, match="eta"):
        dz.DesignProblem(base=d, variables={"eta": (0.01, 0.3)}, objective=dz.superharmonic_amplitude(1, 1.2))
    with pytest.raises(ParameterError, match="variables"):
        dz.DesignProblem(base=cs.Design(**CASE5), variables={"eta": (0.005, 0.02)},
                         objective=dz.superharmonic_amplitude(1, 1.2))


# ---------------------------------------------------------------------------
# sweeps and tolerance studies
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("executor", ["serial", None])
def test_a_sweep_of_distributed_designs_is_the_direct_calls_bit_for_bit(executor):
    """A grid over eta and S through the sweep engine (in-process and on worker processes, which
    receive the model by pickling: distributed_rod's __reduce__) against orbit_task called here."""
    from cranksynth.analysis.sweep import grid_designs, orbit_task, sweep

    base = rod(0.01, degree=OPT_DEGREE)
    designs = grid_designs(base, {"eta": [0.01, 0.02], "S": [0.3]})
    assert [d.value("eta") for d in designs] == [0.01, 0.02]
    res = sweep(designs, ("orbit", {"omega": 1.5}), executor=executor, progress=False, workers=2)
    assert not res.failures
    direct = [orbit_task(d, 1.5) for d in designs]
    for key in ("amplitude", "harmonic1", "harmonic2", "max_multiplier", "stable"):
        assert res.array(key).tolist() == [r[key] for r in direct], key


def test_a_tolerance_study_of_a_distributed_design_is_the_direct_calls_bit_for_bit():
    """The Monte Carlo over S and eta (dimensionless): each sample's amplitude is the periodic orbit's
    at its drawn design, and the nominal gradient over eta is the one the optimizer uses."""
    base = rod(0.01, degree=OPT_DEGREE)
    st = cs.tolerance_study(base, {"S": 0.05, "eta": "10%"}, n=3, omega=1.5, quantities=["response"],
                            executor="serial", progress=False)
    S, eta = st.sampled("S"), st.sampled("eta")
    assert np.all(np.abs(eta / 0.01 - 1) <= 0.1) and np.ptp(eta) > 0
    amps = st.values("amplitude")
    for i in range(3):
        orb = cs.periodic_orbit(base.replace(S=float(S[i]), eta=float(eta[i])), 1.5)
        assert amps[i] == orb.amplitude_fast
    a, g = cs.sensitivity.amplitude_gradient(cs.periodic_orbit(base, 1.5))
    assert st.nominal_value("amplitude") == a
    assert st.gradients["amplitude"]["eta"] == g[base.model.parameter_names.index("eta")]


# the physical (SI) tolerance study of the distributed rod: tests/test_distributed_tolerance.py


# ---------------------------------------------------------------------------
# period doubling: the period-2 branch and the tongue
# ---------------------------------------------------------------------------


def test_the_period_two_branch_starts_at_the_located_period_doubling():
    """At PD2 the period-1 orbit has a multiplier -1; seen as a 2T orbit its monodromy is M^2, so the
    period-2 branch's first point has the multipliers lambda_i^2 (the -1 becomes +1, the pitchfork of
    the doubled problem); the branch then leans to lower speed with a growing amplitude (the softening
    principal parametric resonance, as the single-mode rod's, Figs. 4.2, 6.15)."""
    d = rod(0.01, degree=OPT_DEGREE)
    iv = cs.instability_width(d, near=2.03)
    assert iv.complete
    pd2 = iv.pd2
    lam = pd2.orbit.multipliers
    assert np.min(np.abs(lam + 1.0)) < 1e-7, lam[np.argsort(np.abs(lam + 1.0))[:2]]
    b2 = cs.period_doubled_branch(pd2, omega=(2.15, 2.4))       # a short stretch: it leaves at 2.15
    assert b2.k == 2 and b2.omega[0] == pd2.omega and len(b2.omega) > 6
    mu0 = np.asarray(b2.multipliers[0])
    sq = lam**2
    # the same spectrum: every squared multiplier of the PD orbit among the doubled orbit's
    for s in sq[np.abs(sq) > 1e-6]:
        assert np.min(np.abs(mu0 - s)) < 1e-7 * max(1.0, abs(s)), s
    assert np.min(np.abs(mu0 - 1.0)) < 1e-7
    assert b2.omega[5] < pd2.omega and b2.amplitude[5] > b2.amplitude[0]
    assert b2.stable[2:6].all()
    # a genuine period-2 orbit: the odd part x(t) - x(t + T) is not zero off the start
    n = b2.states.shape[1] // 2
    assert np.abs(b2.states[5, :n] - b2.states[5, n:]).max() > 1e-3


@pytest.mark.slow
def test_the_tongue_tip_approaches_the_single_mode_ones_as_eta_squared(full):
    """The tip of the principal parametric tongue in (Omega, xi), the least crank radius that
    destabilizes, of the rod at eta = 0.02, 0.01, 0.005 against the galerkin single-mode design's:
    the differences fall by about 4 per halving of eta (O(eta^2), docs/distributed.md 8.4).
    Measured (degree 8): Omega_tip 1.984873, 1.996642, 1.999629 against 2.000783 (the differences
    fall by 3.94), xi_tip 1.7707e-3, 1.9622e-3, 2.0106e-3 against 2.0261e-3 (by 3.96); the
    Richardson remainders at eta -> 0 are -1.6e-4 and 6e-7.  Each curve is about 150 s on the
    shared machine (its corrector contracts the monodromy's second derivatives over 46 states),
    hence full runs only."""
    if not full:
        pytest.skip("three PD curves of the distributed rod (about 8 minutes); CRANKSYNTH_FULL=1")

    def tip(design):
        iv = cs.instability_width(design, near=2.0)
        cv = cs.special_point_curve(iv.pd1, "xi", (0.0, 0.005), omega=(1.8, 2.25))
        assert cv.complete and len(cv.turning_points) == 1, cv.turning_points
        return np.array(cv.turning_points[0])

    base = dict(CASE5, xi=0.0035)
    ref = tip(cs.Design(**base, variant="galerkin"))
    d = np.array([tip(rod(eta, **base)) - ref for eta in (0.02, 0.01, 0.005)])     # (eta, (Omega, xi))
    ratio = (d[0] - d[1]) / (d[1] - d[2])
    assert np.all(np.abs(d[2]) < np.abs(d[1])) and np.all(np.abs(d[1]) < np.abs(d[0])), d
    assert np.all(np.abs(ratio - 4) < 0.4), (d, ratio)
    remainder = d[2] - (d[1] - d[2]) / 3
    assert abs(remainder[0]) < 5e-4 and abs(remainder[1]) < 5e-6, remainder


def test_a_floquet_margin_problem_of_the_distributed_rod_is_not_certified_by_default():
    """The Lyapunov SDP of one 34-state monodromy takes 31 s (58 states: minutes), so the default
    certificate is for the small models; the single-mode rod's problem keeps it."""
    from cranksynth.analysis.design.optimize import default_certify

    cons = (dz.floquet_margin((0.5, 0.6), samples=2),)
    big = dz.DesignProblem(base=rod(0.01, degree=OPT_DEGREE), variables={"eta": (0.005, 0.02)},
                           objective=dz.superharmonic_amplitude(1, 1.2), constraints=cons)
    small = dz.DesignProblem(base=cs.Design(**CASE5, variant="printed"), variables={"S": (0.1, 1.0)},
                             objective=dz.superharmonic_amplitude(1, 1.2), constraints=cons)
    assert not default_certify(big) and default_certify(small)
    # the default exact rod (3 modes, 6 states) keeps it too
    exact = dz.DesignProblem(base=cs.Design(**CASE5), variables={"S": (0.1, 1.0)},
                             objective=dz.superharmonic_amplitude(1, 1.2), constraints=cons)
    assert exact.base.model.n == 6 and default_certify(exact)
    assert not default_certify(dz.DesignProblem(base=cs.Design(**CASE5, variant="printed"),
                                                variables={"S": (0.1, 1.0)},
                                                objective=dz.superharmonic_amplitude(1, 1.2)))
