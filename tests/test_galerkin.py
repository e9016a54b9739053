"""cranksynth.rod.galerkin (the N-mode rod) against independent computations.

The independent references:

* ``docs/derive_galerkin.py``: sympy integrates the weak form of the PDE with
  the axial force (4.9) for the N-mode ansatz (no shared code);
* Gauss-Legendre quadrature (numpy) of the projection integrals;
* closed forms: the linear modal response, the modes at rest;
* ``tests/reference.py``: the printed and consistent single-mode equations;
* ``tests/pde_reference.py``: finite differences in x for the PDE itself,
  integrated with Radau to the periodic steady state (slow).

Periodic orbits of the Galerkin model are found here by plain shooting
(DOP853 on the state and variational equations of a CasADi Function, rtol
1e-11, Newton on x(T) - x(0)), not by the package's core.
"""

from __future__ import annotations

import importlib.util
import math
import pathlib
from functools import cache

import casadi as ca
import numpy as np
import pde_reference as pde
import pytest
import reference as ref
import sympy as sp
from scipy.integrate import solve_ivp

import cranksynth as cs
from cranksynth.rod import galerkin as gal
from cranksynth.rod import single_mode as model

ROOT = pathlib.Path(__file__).resolve().parents[1]
PI = math.pi


# --------------------------------------------------------------------------
# helpers: CasADi functions, shooting, harmonics
# --------------------------------------------------------------------------

@cache
def _functions(N: int):
    t, x, pv = ca.SX.sym("t"), ca.SX.sym("x", 2 * N), ca.SX.sym("p", 6)
    p = {k: pv[i] for i, k in enumerate(gal.PARAMETERS)}
    f = gal.rhs(t, x, p, N)
    return (ca.Function("f", [t, x, pv], [f]),
            ca.Function("fj", [t, x, pv], [f, ca.jacobian(f, x)]))


def _pvec(d, omega: float) -> list[float]:
    return [d.S, d.xi, d.mu2, d.mu3, d.mu4, float(omega)]


def _linear_modal(N: int, xi: float, mu2: float, om: float):
    """Closed-form steady response of q_n'' + 2 mu2 n^4 q_n' + n^4 q_n = (2/(n pi)) xi Om^2 sin(Om t).

    Returns the complex amplitudes c_n (q_n = c_n e^{i Om t} + c.c.) and the state at t = 0.
    """
    n = np.arange(1, N + 1)
    F = 2.0 / (n * PI) * xi * om**2
    # q = Im(Q e^{i Om t}), Q = F / (n^4 - Om^2 + 2 i mu2 n^4 Om); c = Q / (2i)
    Q = F / (n**4 - om**2 + 2j * mu2 * n**4 * om)
    return Q / 2j, np.r_[Q.imag, om * Q.real]


def _orbit(N: int, d, om: float, x0=None, rtol: float = 1e-11, atol: float = 1e-15, tol: float = 1e-10,
           monodromy: bool = False):
    """Periodic orbit by Newton on x(T) - x(0); returns (x0, monodromy or None).

    Chord iterations: the monodromy from the variational equations at the
    start point, recomputed only when the residual stops falling tenfold per
    step (the orbits here are weakly nonlinear, so one matrix usually serves).
    Converged when max|x(T) - x(0)| <= tol max|x(0)| (the orbit scales with xi,
    so the test is relative); x(0) is then accurate to about that times
    |(M - I)^-1| <= 1 / (1 - max|multiplier|), a few times tol here.  With
    ``monodromy`` the matrix is recomputed at the converged orbit.
    """
    f, fj = _functions(N)
    pv = _pvec(d, om)
    n2 = 2 * N
    T = 2 * PI / om

    def var(t, y):
        xd, A = fj(t, y[:n2], pv)
        return np.r_[np.asarray(xd).ravel(), (np.asarray(A) @ y[n2:].reshape(n2, n2)).ravel()]

    def flow(x, with_M):
        if with_M:
            sol = solve_ivp(var, (0, T), np.r_[x, np.eye(n2).ravel()], method="DOP853", rtol=rtol, atol=atol)
        else:
            sol = solve_ivp(lambda t, y: np.asarray(f(t, y, pv)).ravel(), (0, T), x, method="DOP853",
                            rtol=rtol, atol=atol)
        assert sol.status == 0
        return sol.y[:n2, -1], (sol.y[n2:, -1].reshape(n2, n2) if with_M else None)

    x = _linear_modal(N, d.xi, d.mu2, om)[1] if x0 is None else np.asarray(x0, float)
    xT, M = flow(x, True)
    hist = []
    for _ in range(40):
        G = xT - x
        hist.append(float(np.max(np.abs(G))))
        if hist[-1] <= tol * np.max(np.abs(x)):
            return x, (flow(x, True)[1] if monodromy else M)
        x = x - np.linalg.solve(M - np.eye(n2), G)
        slow = len(hist) > 1 and hist[-1] > 0.1 * hist[-2]
        xT, M_new = flow(x, slow)
        M = M_new if slow else M
    raise AssertionError(f"shooting did not converge: {hist}")


def _samples(N: int, d, om: float, x0, k: int = 256, atol: float = 1e-15):
    f, _ = _functions(N)
    pv = _pvec(d, om)
    T = 2 * PI / om
    tt = np.arange(k) * T / k
    sol = solve_ivp(lambda t, y: np.asarray(f(t, y, pv)).ravel(), (0, T), x0, method="DOP853",
                    rtol=1e-12, atol=atol, t_eval=tt)
    assert sol.status == 0
    return tt, sol.y


def _harmonic(y: np.ndarray, k: int) -> np.ndarray:
    """Complex amplitude c_k of uniformly sampled periodic rows (y = sum c_k e^{ik theta} + c.c.)."""
    return np.fft.rfft(y, axis=-1)[..., k] / y.shape[-1]


def _midspan_orbit(N: int, d, om: float, x0=None):
    x, M = _orbit(N, d, om, x0)
    _, Y = _samples(N, d, om, x)
    vm = gal.midspan_weights(N) @ Y[:N]
    return x, M, vm


def _extend(x: np.ndarray, N: int, d, om: float) -> np.ndarray:
    """Guess for N modes from an (N-1)-mode orbit: the new mode's linear response appended."""
    lin = _linear_modal(N, d.xi, d.mu2, om)[1]
    return np.r_[x[:N - 1], lin[N - 1], x[N - 1:], lin[2 * N - 1]]


# --------------------------------------------------------------------------
# input checking
# --------------------------------------------------------------------------

@pytest.mark.parametrize("bad", [0, 13, -1, 2.0, True, "3", None])
def test_bad_modes_raise_parameter_error(bad):
    p = {k: ca.SX.sym(k) for k in gal.PARAMETERS}
    for call in (lambda: gal.rhs(ca.SX.sym("t"), ca.SX.sym("x", 4), p, bad),
                 lambda: gal.midspan_weights(bad), lambda: gal.coefficients(bad),
                 lambda: gal.shape_matrix([0.5], bad)):
        with pytest.raises(cs.ParameterError) as exc:
            call()
        assert exc.value.name == "modes" and exc.value.value is bad


def test_bad_state_and_parameters_raise():
    p = {k: ca.SX.sym(k) for k in gal.PARAMETERS}
    t = ca.SX.sym("t")
    with pytest.raises(cs.ParameterError) as exc:
        gal.rhs(t, ca.SX.sym("x", 5), p, 2)
    assert exc.value.name == "x"
    with pytest.raises(cs.ParameterError) as exc:
        gal.modal_equations(t, ca.SX.sym("q", 2), ca.SX.sym("qd", 3), p, 2)
    assert exc.value.name == "qd"
    with pytest.raises(cs.ParameterError) as exc:
        gal.rhs(t, ca.SX.sym("x", 4), {k: v for k, v in p.items() if k != "mu4"}, 2)
    assert exc.value.name == "p" and "mu4" in str(exc.value)
    with pytest.raises(cs.ParameterError):
        gal.mode_shape(1, [0.5, 1.2])
    with pytest.raises(cs.ParameterError):
        gal.mode_shape(1, [0.5], derivative=3)


# --------------------------------------------------------------------------
# the pieces: projection integrals, kinematics, mode shapes
# --------------------------------------------------------------------------

def test_projection_integrals_match_gauss_quadrature():
    # closed forms against 200-point Gauss-Legendre (exact to rounding for
    # these trigonometric integrands of wavenumber <= 36 pi)
    N = 12
    co = gal.coefficients(N)
    xg, wg = np.polynomial.legendre.leggauss(200)
    x, w = (xg + 1) / 2, wg / 2
    n = np.arange(1, N + 1)
    S = np.sin(np.outer(n, x) * PI)
    C = np.cos(np.outer(n, x) * PI)
    assert np.allclose(co.s, S @ w, rtol=0, atol=1e-14)
    assert np.allclose(co.c, S @ (w * x), rtol=0, atol=1e-14)
    # e: v_x(0) + v_x(1) per unit q_n
    assert np.allclose(co.e, n * PI * (1 + np.cos(n * PI)), rtol=0, atol=1e-12)
    dv = n[:, None] * PI * C                                # v_x of each mode at the nodes
    K1 = 2 * (dv * w * (x - 1)) @ dv.T
    K2 = 2 * (dv * w * (x**2 - 1) / 2) @ dv.T
    A = (np.cos(n * PI)[:, None] - C) / (n[:, None] * PI)   # int_1^x sin(k pi z) dz
    G = 2 * np.einsum("mj,nj,kj,j->mnk", dv, dv, A, w)
    scale = PI**2 * N**2
    assert np.max(np.abs(co.K1 - K1)) <= 1e-13 * scale
    assert np.max(np.abs(co.K2 - K2)) <= 1e-13 * scale
    assert np.max(np.abs(co.G - G)) <= 1e-13 * scale


def test_closed_form_kinematics_match_ad():
    t, xi, om = ca.SX.sym("t"), ca.SX.sym("xi"), ca.SX.sym("om")
    k = gal._kinematics(t, xi, om)
    phi = -ca.asin(xi * ca.sin(om * t))
    Z = xi * ca.cos(om * t) + ca.cos(phi)
    ad = {"phid": ca.jacobian(phi, t), "phidd": ca.jacobian(ca.jacobian(phi, t), t),
          "Zd": ca.jacobian(Z, t), "Zdd": ca.jacobian(ca.jacobian(Z, t), t), "tan_phi": ca.tan(phi),
          "cos_phi": ca.cos(phi), "sin_d": ca.sin(om * t - phi), "cos_d": ca.cos(om * t - phi)}
    keys = list(ad)
    F = ca.Function("k", [t, xi, om], [k[key] - ad[key] for key in keys])
    rng = np.random.default_rng(3)
    for _ in range(100):
        a = rng.uniform(0, 30), rng.uniform(1e-3, 0.9), rng.uniform(0.1, 4)
        scale = a[1] * a[2] ** 2 / (1 - a[1] ** 2) ** 1.5 + 1
        assert max(abs(float(v)) for v in F(*a)) <= 1e-13 * scale


def test_mode_shapes_and_midspan_weights():
    x = np.linspace(0, 1, 7)
    P0, P2 = gal.shape_matrix(x, 5), gal.shape_matrix(x, 5, derivative=2)
    n = np.arange(1, 6)
    assert np.allclose(P0, np.sin(np.outer(x, n) * PI), atol=1e-15)
    assert np.allclose(P2, -(n * PI) ** 2 * P0, atol=1e-12)
    # curvature: second difference of the deflection (h^2 accurate)
    h = 1e-4
    xs = np.array([0.3])
    fd = (gal.shape_matrix(xs + h, 5) - 2 * gal.shape_matrix(xs, 5) + gal.shape_matrix(xs - h, 5)) / h**2
    assert np.allclose(fd, gal.shape_matrix(xs, 5, 2), rtol=1e-6)
    assert np.array_equal(gal.midspan_weights(6), gal.shape_matrix([0.5], 6)[0].round(15) + 0.0)
    assert gal.mode_shape(3, 0.5, derivative=1) == pytest.approx(3 * PI * math.cos(1.5 * PI), abs=1e-15)


# --------------------------------------------------------------------------
# against the sympy derivation of the PDE's projection
# --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def derivation():
    spec = importlib.util.spec_from_file_location("derive_galerkin", ROOT / "docs" / "derive_galerkin.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_free_body_fixes_the_bearing_sign_convention(derivation):
    # The slider-end axial force from the slider's equation of motion and the rod's
    # moment balance about A (bearing couples from the relative rotations) equals
    # the uniform part of (4.9) with M_A + M_B = -(couples on the rod), up to the
    # 1/cos(phi) that (4.9) drops on the foreshortening terms; the couples as
    # printed in (4.17)-(4.18) differ from the physical ones by the phi' at B.
    dg = derivation
    N = 2
    fb, p49 = dg.slider_end_force_free_body(N), dg.slider_end_force_49(N)
    _, d1, d2 = dg.foreshortening(N)
    assert sp.simplify(fb - p49 - (1 / sp.cos(dg.phi_s) - 1) * (dg.S * d2 + 2 * dg.mu4 * d1)) == 0
    printed = dg.slider_end_force_49(N, printed_bearings=True)
    assert sp.simplify(p49 - printed - 4 * dg.mu3 * dg.phid_s * sp.tan(dg.phi_s) / sp.pi**4) == 0
    # forcing of each mode in the linear limit: (2/(n pi)) xi Omega^2 sin(theta)
    for n, f in enumerate(dg.linear_forcing(2), 1):
        assert sp.simplify(f - 2 * dg.xi * dg.Omega**2 * sp.sin(dg.theta) / (n * sp.pi)) == 0


@pytest.mark.slow
def test_neglecting_u_makes_the_coriolis_forces_do_work(derivation):
    # A Coriolis force is gyroscopic: its power in the rotating frame is zero.
    # Chapter 4 (and so this model, as specified) drops the axial displacement u
    # from a_y while keeping the Coriolis term -2 phi' v_t of a_x in P; with the
    # inextensible u = -(1/2) int_0^x v_z^2 restored in a_y (2 phi' u_t) the power
    # vanishes identically, without it it does not (docs/model.md section 7.2).
    dg = derivation
    for N in (1, 2):
        assert dg.coriolis_power(N, with_u=True) == 0
        assert dg.coriolis_power(N, with_u=False) != 0
    # mode 1: the dropped a_y terms cancel the kept 2 pi phi' v v' exactly and halve
    # pi phi'' v^2; the rod's own axial inertia adds (pi^4/6 - 3 pi^2/16)(v^2 v'' + v v'^2)
    ay, ax = dg.dropped_u_terms(1)
    q, qd, qdd = (s[0] for s in dg._states(1))
    assert sp.expand(ay[0] - (-2 * sp.pi * dg.phid_s * q * qd - sp.pi / 2 * dg.phidd_s * q**2)) == 0
    c = sp.pi**4 / 6 - 3 * sp.pi**2 / 16
    assert sp.expand(ax[0] - c * (q**2 * qdd + q * qd**2)) == 0


def _residual_function(N: int):
    """CasADi (t, q, qd, qdd, p) -> M q'' - F, and the sum of |terms| scale."""
    t, q, qd, qdd, pv = (ca.SX.sym("t"), ca.SX.sym("q", N), ca.SX.sym("qd", N), ca.SX.sym("qdd", N),
                         ca.SX.sym("p", 6))
    p = {k: pv[i] for i, k in enumerate(gal.PARAMETERS)}
    M, F = gal.modal_equations(t, q, qd, p, N)
    return ca.Function("R", [t, q, qd, qdd, pv], [ca.mtimes(M, qdd) - F])


@pytest.mark.parametrize("N", [1, *(pytest.param(n, marks=pytest.mark.slow) for n in (2, 3))])
def test_modal_equations_match_sympy_projection(derivation, N, full):
    if N == 3 and not full:
        pytest.skip("N = 3 sympy projection (~15 s) runs with CRANKSYNTH_FULL=1")
    dg = derivation
    res = dg.modal_residuals(N)
    q, qd, qdd = dg._states(N)
    args = (dg.t, *q, *qd, *qdd, dg.S, dg.xi, dg.mu2, dg.mu3, dg.mu4, dg.Omega)
    fs = [sp.lambdify(args, dg.exact_kinematics(r), "math") for r in res]
    # the same residual with |each monomial| summed: the scale of the rounding
    scales = [sp.lambdify(args, dg.exact_kinematics(sp.Add(*[abs(a) for a in sp.Add.make_args(r)])), "math")
              for r in res]
    R = _residual_function(N)
    rng = np.random.default_rng(20 + N)
    worst = 0.0
    for _ in range(60):
        tt, om = rng.uniform(0, 40), rng.uniform(0.1, 4.0)
        pv = [rng.uniform(0, 2), rng.uniform(1e-3, 0.5), rng.uniform(0, 0.5), rng.uniform(0, 0.5),
              rng.uniform(0, 0.5), om]
        st = rng.uniform(-0.1, 0.1, 3 * N)
        a = (tt, *st, *pv)
        got = np.asarray(R(tt, st[:N], st[N:2 * N], st[2 * N:], pv)).ravel()
        for m in range(N):
            err = abs(got[m] - fs[m](*a)) / scales[m](*a)
            worst = max(worst, err)
    # two evaluations of ~100 terms in a different order: rounding ~1e-15 of
    # the term scale; a wrong coefficient anywhere is > 1e-4 of it at random points
    assert worst <= 1e-12


def test_rhs_equals_solve_of_mass_matrix():
    # the Sherman-Morrison q'' against a dense LU solve of M q'' = F
    N = 5
    t, x, pv = ca.SX.sym("t"), ca.SX.sym("x", 2 * N), ca.SX.sym("p", 6)
    p = {k: pv[i] for i, k in enumerate(gal.PARAMETERS)}
    M, F = gal.modal_equations(t, x[:N], x[N:], p, N)
    A = ca.Function("A", [t, x, pv], [gal.rhs(t, x, p, N), M, F])
    rng = np.random.default_rng(5)
    for _ in range(50):
        pv_ = [rng.uniform(0, 2), rng.uniform(0, 0.5), 0.02, 0.1, 0.2, rng.uniform(0.1, 4)]
        xs = rng.uniform(-0.05, 0.05, 2 * N)
        f, Mv, Fv = (np.asarray(v) for v in A(rng.uniform(0, 30), xs, pv_))
        want = np.linalg.solve(Mv, Fv).ravel()
        assert np.array_equal(f[:N].ravel(), xs[N:])
        assert np.allclose(f[N:].ravel(), want, rtol=1e-12, atol=1e-13 * np.max(np.abs(Fv)))


# --------------------------------------------------------------------------
# N = 1 against the printed and consistent single-mode equations
# --------------------------------------------------------------------------

def test_single_mode_differs_from_printed_and_consistent_exactly_as_documented(derivation):
    # symbolic: monomial by monomial (docs/model.md section 7)
    for other, want in (("printed", {"v mu3", "v vd"}),
                        ("consistent", {"v mu3", "v^3", "v^2 vd mu4"})):
        rows = derivation.compare_single_mode(other)
        assert {mono for mono, _, _, same in rows if not same} == want, other
    # numerical: the model's N = 1 terms against tests/reference.py at random points
    R = _residual_function(1)
    rng = np.random.default_rng(7)
    for _ in range(300):
        tt, om = rng.uniform(0, 50), rng.uniform(0.1, 4.0)
        S, xi, mu2, mu3, mu4 = rng.uniform(0, 2), rng.uniform(1e-3, 0.5), *rng.uniform(0, 0.5, 3)
        v, vd, vdd = rng.uniform(-0.2, 0.2, 3)
        got = float(R(tt, v, vd, vdd, [S, xi, mu2, mu3, mu4, om]))
        phi, phid, phidd = ref.kinematics(tt, xi, om)
        T = math.tan(phi)
        for variant in ("printed", "consistent"):
            d = cs.Design(S=S, xi=xi, mu2=mu2, mu3=mu3, mu4=mu4, variant=variant)
            m, terms = ref.equation_terms(tt, v, vd, d, om)
            other = m * vdd + sum(terms.values())
            scale = abs(m * vdd) + sum(abs(x) for x in terms.values())
            # the galerkin terms that differ, each written out
            diff = (-(2 * mu3 / PI**2) * (om - 2 * phid) * T * v - terms["bearing"]
                    + 2 * PI * phid * v * vd - terms["vvd"])
            if variant == "consistent":
                diff += ((PI**2 / 2) * phidd * T * v**3 - terms["cubic"]
                         + mu4 * PI**4 * v**2 * vd - terms["slider_friction_cubic"])
            assert abs(got - other - diff) <= 1e-12 * scale, variant


def test_galerkin_variant_in_the_two_state_model():
    # the single-mode "galerkin" rod is the N = 1 modal equation
    sym = model.symbols()
    expr = cs.models.rod("galerkin").expression(sym.t, sym.x, sym.p)
    F1 = ca.Function("a", [sym.t, sym.x, sym.p], [expr[1]])
    f, _ = _functions(1)
    rng = np.random.default_rng(8)
    for _ in range(50):
        pv = [rng.uniform(0, 2), rng.uniform(1e-3, 0.5), 0.02, rng.uniform(0, 0.5), rng.uniform(0, 0.5),
              rng.uniform(0.1, 4)]
        tt, xs = rng.uniform(0, 30), rng.uniform(-0.1, 0.1, 2)
        assert float(F1(tt, xs, pv)) == pytest.approx(float(f(tt, xs, pv)[1]), rel=1e-13, abs=1e-15)
    assert cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="galerkin").variant == "galerkin"
    # the multiple-scales coefficients exist for printed and consistent only: refuse, do
    # not silently use another variant's
    with pytest.raises(cs.ParameterError) as exc:
        cs.mms.primary_resonance(cs.case(5, variant="galerkin"))
    assert exc.value.name == "variant"


# --------------------------------------------------------------------------
# limits with closed forms
# --------------------------------------------------------------------------

@pytest.mark.slow
def test_linear_limit_matches_modal_closed_form():
    # xi -> 0: q_n'' + 2 mu2 n^4 q_n' + n^4 q_n = (2/(n pi)) xi Omega^2 sin(Omega t) for every n
    # (docs/derive_galerkin.py step 4).  The neglected terms are O(xi q) (parametric,
    # producing the harmonics 0 and 2 Omega) and O(xi^2) (kinematics): each mode's
    # signal agrees to O(xi) relative, its fundamental to O(xi^2).  Omega = 4 is the
    # second mode's resonance.
    N = 4
    base = cs.Design(S=0.5, xi=0.01, mu2=0.02, mu3=0.08, mu4=0.4, variant="printed")
    # the constants grow like pi^2 Omega^2 times the resonant gains (measured: signal
    # 53 at Omega = 1/2, where the first mode's 2nd harmonic is resonant, x 1/(2 mu2);
    # 184 at Omega = 4, where the second mode is): xi is chosen to keep xi C << 1
    for om, xi0 in ((0.5, 1e-3), (1.5, 1e-3), (4.0, 1e-4)):
        sig, fund = [], []
        for xi in (xi0, xi0 / 10):
            d = base.replace(xi=xi)
            # relative tolerances only: mode 4 is ~1e-8 at Omega = 1/2
            x, _ = _orbit(N, d, om, atol=1e-22, tol=1e-13)
            tt, Y = _samples(N, d, om, x, atol=1e-22)
            c_cf = _linear_modal(N, xi, d.mu2, om)[0]
            q_cf = 2 * np.real(np.outer(c_cf, np.exp(1j * om * tt)))
            sig.append(np.max(np.abs(Y[:N] - q_cf), axis=1) / np.max(np.abs(q_cf), axis=1))
            fund.append(np.abs(_harmonic(Y[:N], 1) - c_cf) / np.abs(c_cf))
        sig, fund = np.array(sig), np.array(fund)
        assert np.all(sig[0] <= 250 * xi0) and np.all(fund[0] <= 2.5e4 * xi0**2), (om, sig, fund)
        # the orders: ratios 10 and 100 between xi0 and xi0/10 (the next order's share
        # is about xi0 C, below 20 %)
        r1, r2 = sig[0] / sig[1], fund[0] / fund[1]
        assert np.all((r1 > 8) & (r1 < 12.5)), (om, r1)
        assert np.all((r2 > 80) & (r2 < 125)), (om, r2)


def test_modes_at_rest_frequencies_and_decay():
    # xi = 0: the linearization is q_n'' + 2 mu2 n^4 q_n' + n^4 q_n = 0 exactly:
    # eigenvalues -mu2 n^4 +- i n^2 sqrt(1 - mu2^2 n^4), |lambda| = n^2
    N, mu2 = 4, 0.02
    t, x, pv = ca.SX.sym("t"), ca.SX.sym("x", 2 * N), ca.SX.sym("p", 6)
    p = {k: pv[i] for i, k in enumerate(gal.PARAMETERS)}
    f = gal.rhs(t, x, p, N)
    J = ca.Function("J", [t, x, pv], [ca.jacobian(f, x)])
    n = np.arange(1, N + 1)
    for xi, om, tol in ((0.0, 0.3, 1e-12), (1e-7, 0.01, 1e-6)):
        lam = np.linalg.eigvals(np.asarray(J(1.7, np.zeros(2 * N), [0.5, xi, mu2, 0.1, 0.3, om])))
        lam = lam[np.argsort(np.abs(lam))]
        assert np.allclose(np.abs(lam), np.repeat(n**2, 2), rtol=tol)
        assert np.allclose(lam.real, -mu2 * np.repeat(n**4, 2), rtol=tol)
    # Floquet exponents of the (tiny) periodic orbit at small xi and Omega: Re = -mu2 n^4.
    # mu2 small so that the fastest multiplier, exp(-mu2 256 T) = 2e-3, is computed to
    # ~1e-8 relative from a monodromy accurate to ~1e-11
    d = cs.Design(S=0.5, xi=1e-4, mu2=0.002, mu3=0.08, mu4=0.4, variant="printed")
    om = 0.5
    _, M = _orbit(N, d, om, monodromy=True)
    rho = np.linalg.eigvals(M)
    re = np.sort(np.log(np.abs(rho)) / (2 * PI / om))
    want = np.sort(-d.mu2 * np.repeat(n**4, 2))
    # away from the parametric resonances the terms of order xi move the
    # exponents by O(xi^2); 1e-4 mu2 also covers the monodromy's accuracy
    assert np.allclose(re, want, rtol=0, atol=1e-4 * d.mu2)


# --------------------------------------------------------------------------
# convergence in N and the PDE itself
# --------------------------------------------------------------------------

@pytest.mark.slow
def test_midspan_amplitude_converges_with_modes(full):
    # mode n is forced like 1/n and responds like 1/n^5 away from its
    # resonances; the even modes do not move the mid-span, so the error
    # falls in pairs: N = 1, 2 -> 3, 4 -> 5, 6 (measured against N = 7)
    cases = [(8, 0.5), (5, 1.2), (8, 1.2)] if full else [(8, 1.2)]
    for n_case, om in cases:
        d = cs.case(n_case, variant="galerkin")
        amp, x = [], None
        for N in range(1, 8):
            x, _, vm = _midspan_orbit(N, d, om, None if x is None else _extend(x, N, d, om))
            amp.append(np.abs(vm).max())
        err = np.abs(np.array(amp[:-1]) - amp[-1]) / amp[-1]
        pairs = [max(err[0], err[1]), max(err[2], err[3]), max(err[4], err[5])]
        assert pairs[0] > 3 * pairs[1] and pairs[1] > 3 * pairs[2], (n_case, om, err)
        assert err[0] < 1e-2      # the single mode is within 1 % at mid-span here


@pytest.mark.slow
def test_galerkin_matches_method_of_lines_pde(full):
    # Table 6.1 case 23 (xi = 0.05, S = 0.5, mu2 = 0.02, mu4 = 0.4): every
    # term but the bearing one is active and large.  PDE on n = 40 and 80
    # intervals, Richardson-extrapolated (error O(h^4) after, measured
    # |R - v80| ~ 1e-3 of v80 before); Galerkin with N = 6 (N = 8 moves it by
    # < 3e-5).  Tolerance 2e-4 relative: 5x the sum of both estimates; the
    # single-mode equation misses the 2nd harmonic by 3e-3 here.
    d = cs.case(23, variant="galerkin")
    speeds = (0.5, 0.7, 1.2) if full else (0.7,)
    for om in speeds:
        x, _, vm = _midspan_orbit(6, d, om)
        g_amp, g_h2 = np.abs(vm).max(), abs(_harmonic(vm, 2))
        vals = {}
        for n in (40, 80):
            # Radau rtol 1e-8 and a period-map residual of 1e-7: both far below 2e-4
            ss = pde.steady_state(d, om, n=n, rtol=1e-8, atol=1e-11, tol=1e-7)
            vals[n] = (np.abs(ss.v_mid).max(), abs(pde.harmonics(ss.v_mid)[2]))
        p_amp, p_h2 = ((4 * b - a) / 3 for a, b in zip(vals[40], vals[80], strict=True))
        assert abs(g_amp - p_amp) <= 2e-4 * p_amp, (om, g_amp, p_amp)
        assert abs(g_h2 - p_h2) <= 2e-4 * p_h2, (om, g_h2, p_h2)


def test_multipliers_of_every_mode_match_shooting_at_low_speed():
    """A lightly damped three-mode rod at Omega 0.3: the default mesh resolves each
    multiplier against the monodromy of a DOP853 shooting (rtol 1e-11): from
    |mu| = 0.05 up within 1e-9, below (mode 3, |mu| = 0.034) its decay rate
    within 1e-5 relative.  h_max's 53 intervals were 4.4e-3 off."""
    from scipy.optimize import linear_sum_assignment

    N, om = 3, 0.3
    d = cs.Design(S=0.5, xi=0.01, mu2=0.002, modes=N, variant="galerkin")
    x0, M = _orbit(N, d, om, monodromy=True)
    orb = cs.periodic_orbit(d, om)
    assert np.abs(orb.x0 - x0).max() < 1e-11
    ev = np.linalg.eigvals(M)
    r, c = linear_sum_assignment(np.abs(orb.multipliers[:, None] - ev[None, :]))
    got, want = orb.multipliers[r], ev[c]
    big = np.abs(want) >= 0.05
    assert big.sum() == 4 and np.abs(got - want)[big].max() < 1e-9
    rate = np.log(np.abs(got[~big])) / np.log(np.abs(want[~big]))
    assert np.abs(rate - 1.0).max() < 1e-5
