"""Periodic orbits by collocation against an independent scipy shooting solution."""

import math
import warnings

import casadi as ca
import numpy as np
import pytest
import reference as ref

import cranksynth as cs
from cranksynth.core.collocation import CollocationOptions, mesh_error_estimate
from cranksynth.core.floquet import multiplier_distance, variational_monodromy

# Cases of Table 6.1 named by issue 3, at speeds across the whole range:
# below/at/above the primary resonance, inside the main nose of instability
# near Omega = 2 (unstable orbits, Newton must still converge) and at 3.
CASES = (4, 5, 6, 7, 9, 19, 26)
OMEGAS = (0.3, 0.5, 1.5, 2.0, 3.0)


@pytest.fixture(scope="module")
def shooting():
    cache = {}

    def get(case, omega, k=1, x0_guess=None):
        # The shooting Newton is started from the collocation orbit's x0 where
        # given: with xi = 0.05 the linear guess can lead it to a large,
        # unphysical orbit (|v| ~ 4 at case 9, Omega = 3).  Newton's root does
        # not depend on the guess, so agreement is still a real check.
        key = (case, omega, k)
        if key not in cache:
            cache[key] = ref.shooting_orbit(cs.case(case), omega, k=k, x0_guess=x0_guess)
        return cache[key]

    return get


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("omega", OMEGAS)
def test_orbit_matches_shooting(case, omega, shooting):
    orb = cs.periodic_orbit(cs.case(case), omega)
    so = shooting(case, omega, x0_guess=orb.x0)
    # Shooting with DOP853 at rtol 1e-12 is good to ~1e-11 in the multipliers;
    # the collocation error at the default mesh is below 1e-9 (see the mesh
    # test), so 1e-8 (the requirement) holds with margin.
    assert multiplier_distance(orb.multipliers, so.multipliers) < 1e-8
    assert abs(orb.amplitude - so.amplitude) < 1e-9
    np.testing.assert_allclose(orb.x0, so.x0, atol=1e-9)
    assert orb.stable == bool(np.all(np.abs(so.multipliers) < 1))


def test_unstable_orbit_in_the_nose(shooting):
    # Case 5 at Omega = 2 lies between PD1 = 1.8297 and PD2 = 2.2267.
    orb = cs.periodic_orbit(cs.case(5), 2.0)
    assert not orb.stable
    assert orb.multipliers[0].real < -1.0
    assert multiplier_distance(orb.multipliers, shooting(5, 2.0).multipliers) < 1e-8


def test_orbit_near_primary_resonance(shooting):
    # Largest amplitudes of the stable branch: linear guess is poor at xi=0.05.
    for case, omega in ((9, 0.5), (7, 0.98), (5, 0.85)):
        orb = cs.periodic_orbit(cs.case(case), omega)
        so = ref.shooting_orbit(cs.case(case), omega, x0_guess=orb.x0)
        assert multiplier_distance(orb.multipliers, so.multipliers) < 1e-8
        assert abs(orb.amplitude - so.amplitude) < 1e-9


@pytest.mark.parametrize("case,omega", [(5, 0.3), (5, 0.95), (8, 1 / 3), (7, 0.5), (8, 2.0)])
def test_mesh_doubling_changes_multipliers_below_1e9(case, omega):
    d = cs.case(case)
    orb = cs.periodic_orbit(d, omega)
    fine = cs.periodic_orbit(d, omega, guess=orb, options=CollocationOptions(ntst=2 * orb.ntst))
    assert multiplier_distance(orb.multipliers, fine.multipliers) < 1e-9


def test_monodromy_against_variational_equations():
    d = cs.case(8)
    for omega in (0.5, 1.2, 2.5):
        orb = cs.periodic_orbit(d, omega)
        x_end, M = variational_monodromy(d, omega, orb.x0, orb.period)
        np.testing.assert_allclose(x_end, orb.x0, atol=1e-10)
        np.testing.assert_allclose(M, orb.monodromy, atol=2e-9)


def test_liouville_determinant():
    # det M = exp(int tr A dt); tr A = -dq/dv' / m, so with mu3 = mu4 = 0 and
    # S = 0 the trace is -2 mu2 / m(t, v); at small amplitude det M ~ exp(-2 mu2 T).
    d = cs.Design(S=0.0, xi=1e-4, mu2=0.02, variant="printed")
    orb = cs.periodic_orbit(d, 1.5)
    T = 2 * math.pi / 1.5
    assert np.linalg.det(orb.monodromy) == pytest.approx(math.exp(-2 * 0.02 * T), rel=1e-5)


def test_harmonics_against_quadrature_of_shooting_trace(shooting):
    # c_n by an independent route: a dense DOP853 trace of the shooting orbit
    # integrated with the trapezoidal rule (spectrally accurate for periodic
    # integrands) on 4096 points.
    d = cs.case(8)
    omega = 0.5
    so = ref.shooting_orbit(d, omega)
    T = 2 * math.pi / omega
    t = np.linspace(0, T, 4097)[:-1]
    v = ref.trace(d, omega, so.x0, t)[0]
    orb = cs.periodic_orbit(d, omega)
    amp, phase = orb.harmonics(4)
    for n in range(1, 5):
        cn = np.mean(v * np.exp(-1j * n * omega * t))
        assert amp[n] == pytest.approx(2 * abs(cn), abs=1e-11)
        assert orb.harmonic(n) == amp[n]
    # superharmonic content at Omega = 1/2 is large at xi = 0.05 (Sec. 4.5)
    assert amp[2] > 0.1 * amp[1]


def test_evaluation_and_dense_output():
    d = cs.case(5)
    orb = cs.periodic_orbit(d, 1.5)
    assert orb.t[0] == 0.0 and orb.t[-1] == pytest.approx(orb.period)
    np.testing.assert_allclose(orb(orb.t)[:, 0], orb.v, atol=1e-15)
    np.testing.assert_allclose(orb(orb.t + orb.period), orb(orb.t), atol=1e-14)
    tr = ref.trace(d, 1.5, orb.x0, np.linspace(0, orb.period, 50)).T
    # interior points of the collocation polynomial: O(h^5) accurate
    np.testing.assert_allclose(orb(np.linspace(0, orb.period, 50)), tr, atol=1e-8)


def test_period_two_orbit_from_shooting_guess():
    # inside the nose the period-2 response exists; k = 2 machinery on the
    # same collocation system must reproduce a period-2 shooting orbit.
    d = cs.case(5)
    br = cs.frequency_response(d, omega=(1.7, 1.9))
    pd = br.points("PD")[0]
    b2 = cs.period_doubled_branch(pd, omega=(1.5, 1.9))
    i = len(b2) // 2
    orb2 = b2.orbit(i)
    so = ref.shooting_orbit(d, orb2.omega, k=2, x0_guess=orb2.x0)
    assert orb2.k == 2
    assert multiplier_distance(orb2.multipliers, so.multipliers) < 1e-8
    # it is a genuine period-2 orbit, not the period-1 one seen twice
    assert np.abs(orb2(0.0) - orb2(orb2.period / 2)).max() > 1e-3
    # a direct period-2 solve from that orbit converges to the same point
    again = cs.periodic_orbit(d, orb2.omega, guess=orb2, k=2,
                              options=CollocationOptions(ntst=orb2.ntst))
    assert multiplier_distance(again.multipliers, orb2.multipliers) < 1e-10


def test_convergence_error_carries_history():
    d = cs.case(5)
    with pytest.raises(cs.ConvergenceError) as exc:
        cs.periodic_orbit(d, 1.5, options=CollocationOptions(max_iter=1, tol=1e-20))
    assert exc.value.residuals and exc.value.iterations >= 1


@pytest.mark.parametrize("omega", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_omega(omega):
    with pytest.raises(cs.ParameterError) as exc:
        cs.periodic_orbit(cs.case(5), omega)
    assert exc.value.name == "omega"


@pytest.mark.parametrize("kw,name", [({"ncol": 0}, "ncol"), ({"ntst": 1}, "ntst"),
                                     ({"tol": 1.0}, "tol"), ({"h_max": -1}, "h_max")])
def test_bad_options(kw, name):
    with pytest.raises(cs.ParameterError) as exc:
        CollocationOptions(**kw)
    assert exc.value.name == name


@pytest.mark.parametrize("scheme", ["gauss", "radau"])
def test_stability_function_is_the_pade_approximant(scheme):
    """R(z) of the two-stage methods in closed form: Gauss (1 + z/2 + z^2/12) /
    (1 - z/2 + z^2/12), Radau IIA (1 + z/3) / (1 - 2z/3 + z^2/6); and for four
    stages the tableau's own 1 + z b^T (I - z A)^-1 1."""
    from cranksynth.core._gauss import stability_function, tableau

    z = np.array([0.3 + 2j, -5 + 1j, -100.0, 4j])
    closed = ((1 + z / 2 + z**2 / 12) / (1 - z / 2 + z**2 / 12) if scheme == "gauss"
              else (1 + z / 3) / (1 - 2 * z / 3 + z**2 / 6))
    assert np.allclose(stability_function(z, 2, scheme), closed, rtol=1e-13, atol=0)
    _, A, b = tableau(4, scheme)
    direct = [1 + zz * b @ np.linalg.solve(np.eye(4) - zz * A, np.ones(4)) for zz in z]
    assert np.allclose(stability_function(z, 4, scheme), direct, rtol=1e-12, atol=0)


def test_multiplier_error_estimate_is_exact_for_a_constant_linear_system():
    """x' = J x + forcing on a mesh of N intervals has the discrete multipliers
    R(h lambda)^N: the estimate the automatic mesh uses reproduces the distance
    of the computed multipliers from exp(lambda T) on every mesh."""
    from cranksynth.core.collocation import multiplier_errors

    lam = np.array([-0.05 + 3.0j, -0.05 - 3.0j, -0.4 + 7.0j, -0.4 - 7.0j])

    def rhs(t, x, p):
        return [-0.05 * x[0] + 3 * x[1] + p["f"] * ca.cos(p["omega"] * t), -3 * x[0] - 0.05 * x[1],
                -0.4 * x[2] + 7 * x[3], -7 * x[2] - 0.4 * x[3] + p["f"] * ca.sin(p["omega"] * t)]

    m = cs.models.ForcedODE("rotations", n=4, rhs=rhs, parameters={"f": 1.0, "omega": 0.5})
    T = 2 * math.pi / 0.5
    for ntst in (30, 60, 120):
        orb = cs.periodic_orbit(m.at(), 0.5, options=CollocationOptions(ntst=ntst))
        err, size = multiplier_errors(lam, T, ntst, 4)
        assert np.allclose(size, np.exp(lam.real * T))
        assert multiplier_distance(orb.multipliers, np.exp(lam * T)) == pytest.approx(err.max(), rel=1e-4)
    # the automatic mesh: the pair of |mu| = 0.53 within mesh_tol (1e-9), the pair
    # of |mu| = 0.0066 (below MULTIPLIER_FLOOR) with its decay rate within RATE_TOL
    orb = cs.periodic_orbit(m.at(), 0.5)
    assert orb.ntst > CollocationOptions().intervals(T)
    big, small = orb.multipliers[:2], orb.multipliers[2:]
    assert multiplier_distance(big, np.exp(lam[:2] * T)) < 1e-9
    rate = np.log(np.abs(small)) / T
    assert np.abs(rate / -0.4 - 1.0).max() < 1e-5


def test_an_unreachable_mesh_tolerance_names_mesh_tol():
    with pytest.raises(cs.ParameterError) as exc:
        cs.periodic_orbit(cs.Design(S=0.5, xi=0.01, mu2=0.02, modes=2, variant="galerkin"), 0.3,
                          options=CollocationOptions(mesh_tol=1e-40))
    assert exc.value.name == "mesh_tol"


def test_mesh_check_warns_on_coarse_mesh():
    d = cs.case(8)
    with pytest.warns(cs.MeshWarning):
        cs.periodic_orbit(d, 1 / 3, options=CollocationOptions(ntst=8, mesh_check=True))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        orb = cs.periodic_orbit(d, 1 / 3, options=CollocationOptions(mesh_check=True))
    assert mesh_error_estimate(orb) < 1e-9


@pytest.mark.parametrize("call,field", [
    (lambda d: cs.periodic_orbit(d, 1e-6), "omega"),
    (lambda d: cs.frequency_response(d, omega=(1e-4, 0.5)), "omega"),
    (lambda d: cs.periodic_orbit(d, 1.0, k=10**9), "k"),
    (lambda d: cs.periodic_orbit(d, 1.0, k=True), "k"),
    (lambda d: cs.periodic_orbit(d, 1.0, options=5), "options"),
    (lambda d: cs.periodic_orbit(d, 1.0, options=CollocationOptions(h_max=1e-7)), "h_max"),
    (lambda d: cs.periodic_orbit(d, "1.5"), "omega"),
    (lambda d: cs.simulate(d, 0.5, t_end=1e300), "t_end"),
    (lambda d: cs.simulate(d, 0.5, t_end=1e9), "t_end"),
])
def test_work_is_bounded_before_allocation(call, field):
    """A request beyond the caps is a ParameterError naming the field, at once
    (the mesh of Omega = 1e-6 would be 1.6e7 intervals, about 19 GB)."""
    import time

    t0 = time.perf_counter()
    with pytest.raises(cs.ParameterError) as exc:
        call(cs.case(5))
    assert exc.value.name == field
    assert time.perf_counter() - t0 < 1.0


def test_a_singular_start_is_a_convergence_error_not_a_linalg_error():
    # xi = 0.9 at Omega = 0.3: the crank nearly stalls the rod, Newton meets a singular
    # matrix from the linear start and the simulation blows up; once a numpy
    # LinAlgError escaped, now every start's failure is reported in one ConvergenceError
    with pytest.raises(cs.ConvergenceError) as exc:
        cs.periodic_orbit(cs.Design(S=0.5, xi=0.9, mu2=0.02, variant="printed"), 0.3)
    assert "from the model start" in str(exc.value) and "from the simulation start" in str(exc.value)


@pytest.mark.slow
def test_a_diverging_simulation_start_is_given_up_at_the_rods_bound():
    # The 2-mode rod of case 11 at Omega = 3 folds beyond its validity: no start converges,
    # and the simulation from rest leaves the rod's bound (a deflection of one rod length)
    # within 20 periods.  Integrated on, CVODES took seconds to fail (up to 100000 steps
    # per quarter period as the motion exploded); the block check stops it there.
    import time

    d = cs.Design(**{**cs.case(11).as_dict(), "modes": 2, "variant": "galerkin"})
    t0 = time.perf_counter()
    with pytest.raises(cs.ConvergenceError) as exc:
        cs.periodic_orbit(d, 3.0)
    assert "from the simulation start: diverges" in str(exc.value)
    assert "in periods 10..20" in str(exc.value) and "the model's bound 1)" in str(exc.value)
    assert time.perf_counter() - t0 < 3.0
    # the history is given once, at the end, for the last start
    assert str(exc.value).count("residual history") == 2        # the model and the ramp start's


def _unstable_rhs(t, x, p):
    # x'' - 2 zeta x' + x = cos(omega t): a bounded forced part plus exp(zeta t) growth
    return ca.vertcat(x[1], ca.cos(p["omega"] * t) + 2 * p["zeta"] * x[1] - x[0])


def test_a_simulation_start_growing_a_thousandfold_is_given_up_without_a_bound():
    from cranksynth.core import collocation as co
    from cranksynth.core.collocation import starts
    from cranksynth.models import ForcedODE

    m = ForcedODE("unstable", n=2, rhs=_unstable_rhs, parameters={"zeta": 0.02, "omega": 0.5})
    assert m.output_bound == math.inf
    system = co.collocation_system(m, 4, 20, 1)
    # the first 10 periods (t up to 126) end exp(0.02 * 126) = 12 times above the start; a
    # thousand times their peak is passed at t = 126 + ln(1e3) / 0.02 = 471, period 37.5
    with pytest.raises(cs.ConvergenceError, match=r"diverges: max \|output\| .* in periods 30\.\.40"):
        starts.simulation_guess(system, m.at(), 0.5)


def test_second_order_stage_solves_are_the_dense_stage_jacobians():
    """The reduced stage elimination of q' = v s (SecondOrderStages: a (d m) Schur complement)
    against the dense stage Jacobian RK = I - P h (A (x) f_x) of the same stages, solved by
    LAPACK: RK^-1 r and RK^-T g (the sensitivities' adjoint solve) to rounding."""
    from cranksynth.core.collocation import SecondOrderStages

    rng = np.random.default_rng(4)
    J, m, d = 3, 4, 5
    n = 2 * d
    v = rng.uniform(0.5, 2.0, d)
    fx = np.zeros((J, m, n, n))
    fx[:, :, :d, d:] = np.diag(v)
    fx[:, :, d:, :] = rng.standard_normal((J, m, d, n))
    A = rng.standard_normal((m, m))
    Ph = rng.uniform(0.1, 0.3, J)
    _assert_dense_stage_solves(SecondOrderStages(fx, A, Ph, d), fx, A, Ph, rng.standard_normal((J, n * m, 3)))


def _dense_stage_jacobian(fxj: np.ndarray, A: np.ndarray, Phj: float) -> np.ndarray:
    """RK = I - P h (A (x) f_x) of one interval, dense, from its stage Jacobians (m, n, n)."""
    m, n = fxj.shape[:2]
    return np.eye(n * m) - Phj * np.block([[A[i, k] * fxj[i] for k in range(m)] for i in range(m)])


def _assert_dense_stage_solves(st, fx: np.ndarray, A: np.ndarray, Ph: np.ndarray, r: np.ndarray) -> None:
    """A stage elimination's RK^-1 r and RK^-T r against LAPACK on the dense RK, to rounding."""
    z, y = st.solve(r), st.solve_transposed(r)
    for j in range(len(Ph)):
        RK = _dense_stage_jacobian(fx[j], A, Ph[j])
        for got, want in ((z[j], np.linalg.solve(RK, r[j])), (y[j], np.linalg.solve(RK.T, r[j]))):
            assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))


def test_compiled_schur_elimination_is_the_dense_stage_jacobians():
    """The compiled Schur kernel (schur_function: the reduced stage elimination, the Schur
    complement's inverse and the mesh blocks of one interval) against the dense stage Jacobian
    RK = I - P h (A (x) f_x) solved by LAPACK: [a | B | E] = RK^-1 r, S^-1 against numpy's
    inverse of the Schur complement, and the mesh blocks h sum_i b_i [a_i | B_i | E_i]; the
    InvertedStages solves (the chord's RK^-1 r, the sensitivities' RK^-T g) to rounding."""
    from cranksynth.core._gauss import tableau
    from cranksynth.core.collocation import InvertedStages, SecondOrderStages, schur_function

    rng = np.random.default_rng(7)
    J, m, d = 3, 4, 3
    n = 2 * d
    _, A, b = tableau(m, "gauss")
    v = rng.uniform(0.5, 2.0, d)
    fx = np.zeros((J, m, n, n))
    fx[:, :, :d, d:] = np.diag(v)
    fx[:, :, d:, :] = 5.0 * rng.standard_normal((J, m, d, n))
    Ph = rng.uniform(0.1, 0.4, J)
    h = rng.uniform(0.01, 0.05, J)
    r = rng.standard_normal((J, n * m, n + 2))
    x, xn, K = rng.standard_normal((J, n)), rng.standard_normal((J, n)), rng.standard_normal((J, n * m))
    P = 7.0
    fun = schur_function(d, m, "gauss")
    Sinv = np.empty((J, d * m, d * m))
    for j in range(J):
        F = fx[j, :, d:, :].reshape(m * d, n).T
        sol, Si, mesh, noise = (np.array(o).T for o in fun(F, v, Ph[j], h[j], r[j].T, x[j], xn[j], K[j], P))
        # the rounding-level terms: max over the stages of |K_i| + |K_i - R_i| + P |f_x| (|x| + h |A| |K|)
        Ka = np.abs(K[j]).reshape(m, n)
        Xa = np.abs(x[j]) + h[j] * (np.abs(A) @ Ka)
        terms = Ka + np.abs(K[j] - r[j][:, 0]).reshape(m, n) + P * np.einsum("iab,ib->ia", np.abs(fx[j]), Xa)
        cont = np.abs(x[j]) + h[j] * (np.abs(b) @ Ka) + np.abs(xn[j])
        np.testing.assert_allclose(noise, np.vstack([terms.max(axis=0), cont]), rtol=1e-14)
        want = np.linalg.solve(_dense_stage_jacobian(fx[j], A, Ph[j]), r[j])
        assert np.max(np.abs(sol - want)) <= 1e-12 * np.max(np.abs(want))
        S = SecondOrderStages(fx[j:j + 1], A, Ph[j:j + 1], d).S[0]
        assert np.max(np.abs(Si - np.linalg.inv(S))) <= 1e-12 * np.max(np.abs(np.linalg.inv(S)))
        w = h[j] * np.einsum("i,iac->ac", b, want.reshape(m, n, n + 2))
        blocks = np.hstack([w[:, :1], np.eye(n) - w[:, 1:1 + n], -w[:, 1 + n:]])
        assert np.max(np.abs(mesh - blocks)) <= 1e-12
        Sinv[j] = Si
    g = rng.standard_normal((J, n * m, 2))
    _assert_dense_stage_solves(InvertedStages(fx, A, Ph, d, Sinv), fx, A, Ph, g)


def test_compiled_schur_linearization_is_the_factorized_ones(monkeypatch):
    """The exact rod of 3 modes (the default model) on its stagewise path: the linearization
    from the compiled Schur kernel against the one from the Schur complements factorized by
    LAPACK interval by interval (SCHUR_COMPILED_MAX 0), at an orbit of the primary resonance:
    every block, the columns of the parameters not asked for nan in both."""
    from cranksynth.core import collocation as co
    from cranksynth.core.collocation import kernels

    d3 = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact", modes=3)
    orb = cs.periodic_orbit(d3, omega=1.2)
    system = co.collocation_system(d3.model, 4, orb.ntst, 1)
    x, K = orb.mesh_x[:-1], orb.stages.reshape(orb.ntst, -1)
    p = np.asarray(d3.vector(1.2), float)
    assert co.schur_compiled(system.position_states, system.ncol, (5,))
    got = system.linearize(x, K, p, (5,))
    assert isinstance(got.stages, co.InvertedStages)
    monkeypatch.setattr(kernels, "SCHUR_COMPILED_MAX", 0)
    want = system.linearize(x, K, p, (5,))
    assert not isinstance(want.stages, co.InvertedStages)
    for name in ("R", "C", "a", "B", "E", "Phi", "c", "G"):
        a, b = getattr(got, name), getattr(want, name)
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
        ok = ~np.isnan(b)
        assert np.max(np.abs(a[ok] - b[ok])) <= 1e-13 * max(1.0, np.max(np.abs(b[ok]))), name
    for a, b in zip(got.noise, want.noise, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-14)


def test_amplitude_finds_a_peak_just_past_a_sub_step_end():
    """Case 1 at Omega = 0.3 + 4 (2.7 / 19): the peak of v lies 1.8e-3 past the end of a refinement
    sub-step, where the two sub-steps share the largest sample; max|v| must still be the shooting
    reference's (DOP853, rtol 1e-12) to 1e-9, not the sub-step end's value (1.2e-6 low)."""
    omega = 0.3 + 4 * 2.7 / 19
    orb = cs.periodic_orbit(cs.case(1), omega)
    so = ref.shooting_orbit(cs.case(1), omega)
    assert abs(orb.amplitude - so.amplitude) < 1e-9 * so.amplitude


def test_start_kernels_starts_the_compiled_schur_kernel_of_a_structured_model(monkeypatch):
    """A structured model's kernels are its own, built when first asked for; only the compiled
    Schur kernel of its stage elimination is started early (the study runner's background
    builds): for the exact rod of 3 modes (d m = 12), not for 5 (d m = 20, the LAPACK path)."""
    from cranksynth.core import collocation as co
    from cranksynth.core.collocation import kernels

    started = []
    monkeypatch.setattr(kernels, "start_compile", lambda f: started.append(f.name()))
    co.start_kernels(cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact", modes=3).model)
    assert started == ["schur_gauss_3_4"]
    started.clear()
    co.start_kernels(cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact", modes=5).model)
    assert started == []


def test_compiled_schur_linearization_reads_any_array_layout():
    """The compiled Schur kernel reads raw buffers: mesh states and stages given as Fortran-
    ordered copies and as strided views give the linearization of the C-ordered arrays."""
    from cranksynth.core import collocation as co

    d3 = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact", modes=3)
    orb = cs.periodic_orbit(d3, omega=1.5)
    system = co.collocation_system(d3.model, 4, orb.ntst, 1)
    x, K = orb.mesh_x[:-1].copy(), orb.stages.reshape(orb.ntst, -1).copy()
    p = np.asarray(d3.vector(1.5), float)
    want = system.linearize(x, K, p, (5,))
    wide = np.zeros((orb.ntst, 2 * K.shape[1]))
    wide[:, ::2] = K
    for xs, Ks in ((np.asfortranarray(x), np.asfortranarray(K)), (x, wide[:, ::2])):
        got = system.linearize(xs, Ks, p, (5,))
        for name in ("a", "B", "Phi", "c"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
        for a, b in zip(got.noise, want.noise, strict=True):
            np.testing.assert_array_equal(a, b)
