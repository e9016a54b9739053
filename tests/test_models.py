"""User-defined models through the model contract: no rod code involved.

Each test compares with an independent computation: the exact steady state
of a linear system (complex amplitudes, ``expm``), and scipy shooting of a
nonlinear one written a second time in numpy.
"""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import brentq

import cranksynth as cs
from cranksynth.core.collocation import multiplier_errors
from cranksynth.models import ForcedODE

# ---------------------------------------------------------------------------
# a linear 3-mass chain  M q'' + C q' + K q = f cos(omega t)
# ---------------------------------------------------------------------------

MASS = np.diag([1.0, 2.0, 1.5])
KS = np.array([[3.0, -1.0, 0.0], [-1.0, 2.5, -1.5], [0.0, -1.5, 2.0]])
CS = 0.03 * KS + 0.02 * MASS
FORCE = np.array([1.0, 0.0, 0.5])


def chain_rhs(t, x, p):
    q, qd = x[:3], x[3:]
    Minv = np.linalg.inv(MASS)
    acc = ca.mtimes(ca.DM(Minv), ca.DM(FORCE) * p["f"] * ca.cos(p["omega"] * t)
                    - ca.mtimes(ca.DM(CS), qd) - ca.mtimes(ca.DM(KS), q))
    return ca.vertcat(qd, acc)


CHAIN = ForcedODE("chain3", n=6, rhs=chain_rhs, parameters={"f": 1.0, "omega": 1.0})


def _chain_exact(omega: float, t: np.ndarray) -> np.ndarray:
    Q = np.linalg.solve(KS - omega**2 * MASS + 1j * omega * CS, FORCE)
    e = np.exp(1j * omega * np.asarray(t))
    return np.concatenate([np.real(np.outer(e, Q)), np.real(np.outer(1j * omega * e, Q))], axis=1)


@pytest.mark.parametrize("omega", [0.4, 1.1, 2.3])
def test_linear_chain_orbit_is_the_complex_amplitude_solution(omega):
    opts = cs.CollocationOptions(h_max=0.1)
    orb = cs.periodic_orbit(CHAIN.at(f=1.0), omega, options=opts)
    assert orb.n == 6 and orb.multipliers.shape == (6,) and orb.stable
    t = orb.period * np.append(orb.mesh_tau, 1.0)
    exact = _chain_exact(omega, t)
    # mesh values are superconvergent (order 2 ncol = 8)
    assert np.abs(orb.x - exact).max() < 1e-9 * np.abs(exact).max()
    # the multipliers of the exact monodromy expm(A T)
    A = np.block([[np.zeros((3, 3)), np.eye(3)],
                  [-np.linalg.solve(MASS, KS), -np.linalg.solve(MASS, CS)]])
    ev = np.linalg.eigvals(expm(A * orb.period))
    assert cs.floquet.multiplier_distance(orb.multipliers, ev) < 1e-9
    # harmonics of any component: the amplitude of q_0 at the forcing frequency
    Q = np.linalg.solve(KS - omega**2 * MASS + 1j * omega * CS, FORCE)
    assert orb.harmonic(1, component=0) == pytest.approx(abs(Q[0]), rel=1e-9)
    assert orb.harmonic(1) == pytest.approx(abs(Q[0]), rel=1e-9)       # output: state 0
    assert orb.harmonic(2, component=2) < 1e-12


@pytest.mark.parametrize("omega", [0.3, 0.4])
def test_linear_chain_multipliers_are_resolved_at_default_options(omega):
    """The automatic mesh resolves the chain's fastest mode (1.82 rad per unit time),
    not only the forcing period: at Omega 0.4 h_max's 40 intervals left the
    multipliers 2.9e-8 off the exact monodromy expm(A T)."""
    orb = cs.periodic_orbit(CHAIN.at(), omega)
    A = np.block([[np.zeros((3, 3)), np.eye(3)],
                  [-np.linalg.solve(MASS, KS), -np.linalg.solve(MASS, CS)]])
    ev = np.linalg.eigvals(expm(A * orb.period))
    assert cs.floquet.multiplier_distance(orb.multipliers, ev) < 1e-9
    # the estimate the mesh is chosen by is exact for a constant-coefficient system
    err, _ = multiplier_errors(np.linalg.eigvals(A), orb.period, orb.ntst, orb.ncol)
    assert cs.floquet.multiplier_distance(orb.multipliers, ev) == pytest.approx(err.max(), rel=1e-3)


@pytest.mark.slow
def test_linear_chain_frequency_response_is_complete_and_smooth():
    br = cs.frequency_response(CHAIN.at(), omega=(0.3, 2.5))
    assert br.complete and not br.special_points and br.stable.all()
    i = len(br) // 2
    exact = np.abs(np.linalg.solve(KS - br.omega[i] ** 2 * MASS + 1j * br.omega[i] * CS, FORCE))[0]
    assert br.amplitude[i] == pytest.approx(exact, rel=1e-5)     # polynomial max, O(h^5)


# ---------------------------------------------------------------------------
# a nonlinear 2-DOF Duffing-Mathieu system (4 states)
# ---------------------------------------------------------------------------

DM = {"zeta": 0.02, "eps": 0.2, "beta": 0.5, "kappa": 0.1, "w2": 1.7, "F": 0.02}


def dm_rhs(t, x, p):
    x1, x2, v1, v2 = x[0], x[1], x[2], x[3]
    w = p["omega"]
    a1 = (-2 * p["zeta"] * v1 - (1 + p["eps"] * ca.cos(w * t)) * x1 - p["beta"] * x1**3
          - p["kappa"] * (x1 - x2) + p["F"] * ca.cos(w * t))
    a2 = -2 * p["zeta"] * v2 - p["w2"] ** 2 * x2 - p["beta"] * x2**3 - p["kappa"] * (x2 - x1)
    return [v1, v2, a1, a2]


DUFFING_MATHIEU = ForcedODE("duffing_mathieu", n=4, rhs=dm_rhs, parameters={**DM, "omega": 1.0})


def _dm_numpy(t, y, w):
    """The same system in numpy, with its variational equations (the reference)."""
    x1, x2, v1, v2 = y[:4]
    z, e, b, k, w2, F = (DM[n] for n in ("zeta", "eps", "beta", "kappa", "w2", "F"))
    c = np.cos(w * t)
    f = np.array([v1, v2,
                  -2 * z * v1 - (1 + e * c) * x1 - b * x1**3 - k * (x1 - x2) + F * c,
                  -2 * z * v2 - w2**2 * x2 - b * x2**3 - k * (x2 - x1)])
    J = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [-(1 + e * c) - 3 * b * x1**2 - k, k, -2 * z, 0],
                  [k, -w2**2 - 3 * b * x2**2 - k, 0, -2 * z]])
    Y = y[4:].reshape(4, 4)
    return np.concatenate([f, (J @ Y).ravel()])


def _dm_shoot(w, x0):
    """Periodic orbit and monodromy by shooting (DOP853, rtol 1e-12)."""
    T = 2 * math.pi / w
    for _ in range(30):
        sol = solve_ivp(_dm_numpy, (0, T), np.concatenate([x0, np.eye(4).ravel()]), args=(w,),
                        method="DOP853", rtol=1e-12, atol=1e-14)
        xT, M = sol.y[:4, -1], sol.y[4:, -1].reshape(4, 4)
        r = xT - x0
        if np.abs(r).max() < 1e-12:
            return x0, M
        x0 = x0 - np.linalg.solve(M - np.eye(4), r)
    raise RuntimeError("shooting did not converge")


def _dm_pd(bracket, guess):
    cache = {"x": guess}

    def psi(w):
        x, M = _dm_shoot(w, cache["x"])
        cache["x"] = x
        return float(np.linalg.det(M + np.eye(4)))

    return brentq(psi, *bracket, xtol=1e-12)


def test_duffing_mathieu_period_doublings_match_scipy_shooting():
    br = cs.frequency_response(DUFFING_MATHIEU.at(), omega=(1.5, 2.6))
    pds = br.points("PD")
    assert br.complete and [sp.kind for sp in br.special_points] == ["PD", "PD"]
    for sp in pds:
        assert sp.multipliers.shape == (4,)
        assert np.min(np.abs(sp.multipliers + 1.0)) < 1e-7
        ref = _dm_pd((sp.omega - 0.02, sp.omega + 0.02), sp.orbit.x0)
        assert sp.omega == pytest.approx(ref, abs=1e-7)
    # between the PDs the response is unstable, outside it is stable
    mid = 0.5 * (pds[0].omega + pds[1].omega)
    assert not cs.periodic_orbit(DUFFING_MATHIEU.at(), mid).stable
    assert cs.periodic_orbit(DUFFING_MATHIEU.at(), 1.6).stable


def test_duffing_mathieu_multipliers_match_shooting():
    orb = cs.periodic_orbit(DUFFING_MATHIEU.at(), 1.8)
    x, M = _dm_shoot(1.8, orb.x0)
    assert np.abs(orb.x0 - x).max() < 1e-9
    assert cs.floquet.multiplier_distance(orb.multipliers, np.linalg.eigvals(M)) < 1e-8


def test_duffing_mathieu_tongue_and_width():
    iv = cs.instability_width(DUFFING_MATHIEU.at(), near=2.1)
    assert iv.status is cs.IntervalStatus.COMPLETE and iv.width > 0.1
    cv = cs.tongue(DUFFING_MATHIEU.at(), parameter="eps", bounds=(0.0, 0.4), near=2.1)
    assert cv.kind == "PD" and cv.complete
    (w_tip, eps_tip), = cv.turning_points
    # just below the tip the orbit at its Omega is stable against period doubling, above it is not
    below = cs.periodic_orbit(DUFFING_MATHIEU.at(eps=0.99 * eps_tip), w_tip)
    above = cs.periodic_orbit(DUFFING_MATHIEU.at(eps=1.01 * eps_tip), w_tip)
    assert np.linalg.det(below.monodromy + np.eye(4)) > 0 > np.linalg.det(above.monodromy + np.eye(4))


def test_duffing_mathieu_period_doubled_branch_and_continuation_in_a_parameter():
    br = cs.frequency_response(DUFFING_MATHIEU.at(), omega=(1.5, 2.6))
    b2 = cs.period_doubled_branch(br.points("PD")[0], omega=(1.5, 2.6))
    assert b2.k == 2 and len(b2) > 5
    cb = cs.continuation(DUFFING_MATHIEU.at(), "eps", (0.0, 0.4), omega=2.1)
    assert cb.complete and cb.parameter == "eps"
    assert any(sp.kind == "PD" for sp in cb.special_points)


def test_duffing_mathieu_sensitivities_against_differences():
    from cranksynth.core import sensitivity as se

    sys0 = DUFFING_MATHIEU.at()
    orb = cs.periodic_orbit(sys0, 1.8)
    a, g = se.harmonic_gradient(orb, 1)
    i = DUFFING_MATHIEU.index("eps")
    h = 1e-6
    ap = cs.periodic_orbit(sys0.replace(eps=DM["eps"] + h), 1.8).harmonic(1)
    am = cs.periodic_orbit(sys0.replace(eps=DM["eps"] - h), 1.8).harmonic(1)
    assert g[i] == pytest.approx((ap - am) / (2 * h), rel=1e-5)


# ---------------------------------------------------------------------------
# n = 8
# ---------------------------------------------------------------------------


def chain4_rhs(t, x, p):
    q, v = [x[i] for i in range(4)], [x[4 + i] for i in range(4)]
    acc = []
    for i in range(4):
        left = q[i - 1] if i > 0 else 0.0
        right = q[i + 1] if i < 3 else 0.0
        acc.append(-2 * p["zeta"] * v[i] - (2 * q[i] - left - right) - p["beta"] * q[i] ** 3
                   + (p["F"] * ca.cos(p["omega"] * t) if i == 0 else 0.0))
    return v + acc


@pytest.mark.slow
def test_an_eight_state_model_runs_end_to_end():
    m = ForcedODE("chain4", n=8, rhs=chain4_rhs,
                  parameters={"zeta": 0.03, "beta": 0.3, "F": 0.05, "omega": 1.0})
    br = cs.frequency_response(m.at(), omega=(0.2, 2.2))
    assert br.complete and br.multipliers.shape[1] == 8
    orb = br.orbit(len(br) // 2)
    assert orb.n == 8 and np.allclose(orb.state(orb.t[:5]) @ m.output, orb.v[:5])
    tr = cs.simulate(m.at(), 0.7, t_end=60.0, x0=np.zeros(8))
    assert tr.x.shape[1] == 8 and np.isfinite(tr.v).all()


# ---------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------


def _good(t, x, p):
    return [x[1], -x[0] + ca.cos(p["omega"] * t)]


@pytest.mark.parametrize("kw,field", [
    ({"rhs": lambda t, x, p: [x[1]]}, "rhs"),                                   # wrong length
    ({"rhs": lambda t, x, p: "x"}, "rhs"),                                      # not SX
    ({"rhs": lambda t, x, p: [x[1], p["nope"]]}, "rhs"),                        # raises inside
    ({"rhs": lambda t, x, p: [x[1], ca.SX.sym("z")]}, "rhs"),                   # stray symbol
    ({"parameters": {"k": 1.0}}, "parameters"),                                 # no omega
    ({"parameters": {"k": float("nan"), "omega": 1.0}}, "k"),                   # non-finite
    ({"parameters": {"k": "one", "omega": 1.0}}, "k"),                          # not a number
    ({"parameters": {"omega": -1.0}}, "omega"),
    ({"n": 0}, "n"), ({"n": 2.5}, "n"), ({"n": True}, "n"), ({"n": 10**6}, "n"),
    ({"rhs": 3}, "rhs"),
    ({"output": [1.0]}, "output"),
])
def test_forced_ode_bad_input_names_the_field(kw, field):
    args = {"name": "m", "n": 2, "parameters": {"k": 1.0, "omega": 1.0}, "rhs": _good, **kw}
    with pytest.raises(cs.ParameterError) as exc:
        ForcedODE(**args)
    assert exc.value.name == field


def test_configured_system_validates_names_and_values():
    m = ForcedODE("m", n=2, parameters={"k": 1.0, "omega": 1.0}, rhs=_good, bounds={"k": (0.0, 5.0)})
    with pytest.raises(cs.ParameterError) as exc:
        m.at(kk=2.0)
    assert exc.value.name == "kk"
    with pytest.raises(cs.ParameterError) as exc:
        m.at(k=7.0)
    assert exc.value.name == "k"
    with pytest.raises(cs.ParameterError) as exc:
        m.at(k=float("inf"))
    assert exc.value.name == "k"
    with pytest.raises(cs.ParameterError) as exc:
        m.at(omega=2.0)
    assert exc.value.name == "omega"
    assert m.at(k=2.0).k == 2.0 and m.at(k=2.0).replace(k=3.0).value("k") == 3.0


def test_a_model_without_a_steady_state_raises_convergence_error_not_an_orbit():
    # undamped resonance: x'' + x = cos(t) has no periodic solution at omega = 1
    m = ForcedODE("resonant", n=2, parameters={"omega": 1.0}, rhs=_good)
    with pytest.raises(cs.ConvergenceError) as exc:
        cs.periodic_orbit(m.at(), 1.0)
    assert exc.value.residuals
