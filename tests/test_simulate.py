"""cranksynth.core.simulate against the reference shooting solution and closed forms.

Also the variants' relation (where they must agree and where they must not)
and the failure modes (ConvergenceError, ParameterError).
"""

import math

import numpy as np
import pytest
import reference as ref
from scipy.integrate import solve_ivp

import cranksynth as cs

CASE5 = cs.case(5)
MU2 = 0.02


def _steady(design, omega, t_min=1600.0):
    """Simulate a whole number of periods >= t_min; return the last period's samples.

    t_min = 1600: the transient decays like exp(-mu2 t) (|multipliers| =
    exp(-mu2 T) for these designs), exp(-0.02 * 1600) = 1e-14.
    """
    T = 2 * np.pi / omega
    tr = cs.simulate(design, omega, math.ceil(t_min / T) * T)
    last = tr.last_periods(1)
    assert len(last.t) == tr.options.samples_per_period + 1
    return last.t[:-1], last.v[:-1], last.vdot[:-1]


def _H(nu, mu2=MU2):
    """Frequency response of v'' + 2 mu2 v' + v."""
    return 1.0 / (1.0 - nu**2 + 2j * mu2 * nu)


# --------------------------------------------------------------------------
# Long simulation vs shooting
# --------------------------------------------------------------------------

@pytest.mark.parametrize("omega", [0.5, 1.5])
def test_steady_state_matches_shooting(omega):
    orb = ref.shooting_orbit(CASE5, omega)
    # the orbit attracts (else the simulation need not approach it)
    assert np.max(np.abs(orb.multipliers)) < 0.95
    t, v, vdot = _steady(CASE5, omega)
    X = ref.trace(CASE5, omega, orb.x0, t - t[0])     # same phase: t[0] is a multiple of T
    # CVODES rtol 1e-11 over ~1600 time units (error damped at rate mu2):
    # measured 3e-11; the reference (DOP853, rtol 1e-12) is 10x tighter
    assert np.max(np.abs(v - X[0])) < 1e-8
    assert np.max(np.abs(vdot - X[1])) < 1e-8
    # the sampled maximum is below the true one by at most |v''| dt^2 / 8
    dt = t[1] - t[0]
    vdd = max(abs(ref.rhs(tt, x, CASE5, omega)[1]) for tt, x in zip(t, X.T, strict=True))
    assert 0 <= orb.amplitude - np.max(np.abs(v)) <= vdd * dt**2 / 8 + 1e-8


# --------------------------------------------------------------------------
# Linear limit, eqs. (4.23)-(4.26), and the second-order correction (4.29)
# --------------------------------------------------------------------------

def _fundamental_error_bound(omega, S=0.0):
    """Leading coefficient C in |c_1 / c_1,lin - 1| <= C xi^2 (S, mu3 = mu4 = 0 ... printed).

    With v = O(xi) every term dropped by (4.23) is O(xi^2) absolute; those at
    O(xi v) (the parametric term k cos(Omega t) v, k = (1/2 + S) pi^2 xi Omega^2,
    and the second harmonic of the forcing) produce only the harmonics 0 and
    2 Omega.  The fundamental therefore changes at O(xi^3) absolute, O(xi^2)
    relative, through (triangle inequality over the paths):
      - k cos * v2 (v2 the 0 and 2 Omega response):  (k^2/4)(1 + |H(2W)|)|H(W)| + (k/2)|H(2W)|
      - phi'^2 v and phi'' tan(phi) v (mean xi^2 Omega^2/2 and 2 Omega parts):
        (3/4) Omega^2 (|pi^2/3 + pi^2 S - 5/4| + pi^2 (S + 1/3)) |H(W)|
      - pi phi'' v^2 and pi tan(phi) v v'' (v^2 ~ |X|^2): 3 Omega^4 |H(W)|^2
      - the O(xi^3) part of the forcing (phi'' and sin(Omega t - phi)): 0.875
    (k, v2 per unit xi).  The higher orders are O(xi^3) relative: negligible
    for xi <= 1e-3.
    """
    kh = (0.5 + S) * np.pi**2 * omega**2
    H1, H2 = abs(_H(omega)), abs(_H(2 * omega))
    return (kh**2 / 4 * (1 + H2) * H1 + kh / 2 * H2
            + 0.75 * omega**2 * (abs(np.pi**2 / 3 + np.pi**2 * S - 1.25) + np.pi**2 * (S + 1 / 3)) * H1
            + 3 * omega**4 * H1**2 + 0.875)


def _fundamental(t, v, omega):
    return np.mean(v * np.exp(-1j * omega * t))        # v ~ 2 Re(c1 e^{i Omega t})


@pytest.mark.parametrize("omega", [0.5, 0.8, 1.5, pytest.param(3.0, marks=pytest.mark.slow)])
def test_linear_limit_amplitude_and_phase(omega):
    # xi = 5e-4 and 1e-3 rather than 1e-4: at 1e-4 the O(xi^2) ~ 1e-7 relative
    # truncation is within a factor of a few of CVODES's error on a 1e-5-sized
    # signal (measured ~4e-12 absolute), which would blur the xi^2 scaling
    errs = []
    for xi in (5e-4, 1e-3):
        d = cs.Design(S=0.0, xi=xi, mu2=MU2, variant="printed")
        t, v, _ = _steady(d, omega)
        c1 = _fundamental(t, v, omega)
        X, ph = ref.linear_response(xi, MU2, omega)
        # v = X sin(Omega t - ph) has c1 = -i X e^{-i ph} / 2
        amp, phase = 2 * abs(c1), -np.angle(2j * c1)
        rel = abs(2j * c1 / (X * np.exp(-1j * ph)) - 1)
        assert rel <= _fundamental_error_bound(omega) * xi**2
        assert abs(amp / X - 1) <= rel + 1e-15 and abs(phase - ph) <= 2 * rel + 1e-15
        errs.append(rel)
    # the discrepancy is truncation, O(xi^2): doubling xi quadruples it
    assert errs[1] / errs[0] == pytest.approx(4.0, rel=0.1)


@pytest.mark.parametrize("S,omega", [(0.0, 0.5), (0.0, 1.5), (0.5, 0.8)])
def test_second_order_correction(S, omega):
    # v = v1 + v2 + O(xi^3): v1 the linear response, v2 from (4.29) with the
    # damping kept: v2'' + 2 mu2 v2' + v2 = -k cos(Omega t) v1 + (2/pi) xi^2 Omega^2 sin(2 Omega t)
    xi = 1e-3
    d = cs.Design(S=S, xi=xi, mu2=MU2, variant="printed")
    t, v, _ = _steady(d, omega)
    th = omega * t
    X1 = (2 / np.pi) * xi * omega**2 * _H(omega)        # v1 = Im(X1 e^{i theta})
    k = (0.5 + S) * np.pi**2 * xi * omega**2
    v1 = np.imag(X1 * np.exp(1j * th))
    v2 = (np.imag((-k * X1 / 2 + (2 / np.pi) * xi**2 * omega**2) * _H(2 * omega) * np.exp(2j * th))
          - k / 2 * np.imag(X1))
    r1 = np.max(np.abs(v - v1)) / abs(X1)
    r2 = np.max(np.abs(v - v1 - v2)) / abs(X1)
    # the O(xi) remainder is there (so v2 is tested), and v2 removes it down to
    # O(xi^2); the bound of the fundamental, with the 3 Omega gain included
    bound = _fundamental_error_bound(omega, S) * max(1.0, abs(_H(3 * omega)) / abs(_H(omega)))
    assert 0.3 * xi < r1 < 20 * xi
    assert r2 <= bound * xi**2


# --------------------------------------------------------------------------
# Variants
# --------------------------------------------------------------------------

def _orbit_samples(design, omega, x0_guess=None, n=256):
    orb = ref.shooting_orbit(design, omega, x0_guess=x0_guess)
    t = np.linspace(0.0, orb.period, n + 1)[:-1]
    return orb, t, ref.trace(design, omega, orb.x0, t)


@pytest.mark.parametrize("omega", [0.7, 1.5])
def test_variants_agree_to_order_xi_squared_without_friction(omega):
    # With mu3 = mu4 = 0 the variants differ by
    #   q_p - q_c = 2 pi phi' (tan(phi) - 1) v v' - (pi^2/2) phi'' tan(phi) v^3,
    # dominated by -2 pi phi' v v' = O(xi v^2) = O(xi^3) (the cubic is O(xi^5)),
    # so the orbits differ by O(xi^2) relative.  Check (a) the xi^2 scaling and
    # (b) that the difference is the linear response to q_p - q_c evaluated on
    # the orbit, up to the parametric coupling k = (1/2+S) pi^2 xi Omega^2
    # neglected in that response: relative error <= k max(1, |H(2 Omega)|).
    scaled = []
    for xi in (0.005, 0.01):
        dp = cs.Design(S=0.5, xi=xi, mu2=MU2, variant="printed")
        dc = dp.replace(variant="consistent")
        orb, t, Xp = _orbit_samples(dp, omega)
        _, _, Xc = _orbit_samples(dc, omega, x0_guess=orb.x0)
        diff = Xp[0] - Xc[0]
        scaled.append(np.max(np.abs(diff)) / np.max(np.abs(Xp[0])) / xi**2)
        dq = np.array([sum(ref.equation_terms(tt, a, b, dp, omega)[1].values())
                       - sum(ref.equation_terms(tt, a, b, dc, omega)[1].values())
                       for tt, a, b in zip(t, Xp[0], Xp[1], strict=True)])
        nu = np.fft.fftfreq(t.size, 1.0 / t.size) * omega
        pred = np.real(np.fft.ifft(-np.fft.fft(dq) * _H(nu)))
        k = 1.0 * np.pi**2 * xi * omega**2
        assert np.max(np.abs(diff - pred)) <= k * max(1.0, abs(_H(2 * omega))) * np.max(np.abs(diff))
    # measured 1.06 (0.7) and 3.0 (1.5) at both xi: the ratio is xi-independent
    assert scaled[1] == pytest.approx(scaled[0], rel=0.05)
    assert 0.1 < scaled[1] < 10


def test_bearing_term_differs_by_pi_to_the_fourth():
    # printed 2 mu3 pi^2 (Omega - 2 phi') tan(phi) v, consistent
    # (2 mu3/pi^2)(Omega - phi') tan(phi) v: to first order in mu3 the change of
    # the orbit due to mu3 is pi^4 times larger in the printed variant, up to
    # (Omega - 2 phi')/(Omega - phi') = 1 + O(xi) and the O(mu3 pi^2 xi)
    # nonlinearity in mu3 of the printed effect (1.5e-3 here): allow 2 xi.
    omega, xi, mu3 = 1.5, 0.01, 0.01
    effect = {}
    for variant in ("printed", "consistent"):
        d0 = cs.Design(S=0.5, xi=xi, mu2=MU2, variant=variant)
        orb0, t, X0 = _orbit_samples(d0, omega)
        _, _, X1 = _orbit_samples(d0.replace(mu3=mu3), omega, x0_guess=orb0.x0)
        effect[variant] = X1[0] - X0[0]
    a, b = (np.max(np.abs(effect[k])) for k in ("printed", "consistent"))
    assert a / b == pytest.approx(np.pi**4, rel=2 * xi)
    assert np.max(np.abs(effect["printed"] - np.pi**4 * effect["consistent"])) <= 2 * xi * a
    # and the effect is real: far above the integration error (1e-12)
    assert b > 1e-8


# --------------------------------------------------------------------------
# Failures
# --------------------------------------------------------------------------

def test_step_limit_raises_convergence_error():
    with pytest.raises(cs.ConvergenceError, match="CVODES"):
        cs.simulate(CASE5, 1.5, 10.0, options=cs.SimulationOptions(max_steps=1))


def test_singular_inertia_raises_convergence_error():
    # S = 0, xi = 0.5, undamped at Omega = 2: the deflection grows until the
    # inertia coefficient m = 1 + pi tan(phi) v reaches zero at t ~ 1.045 (the
    # equation itself is singular there), confirmed by the reference below
    d = cs.Design(S=0.0, xi=0.5, mu2=0.0, variant="printed")
    with pytest.raises(cs.ConvergenceError):
        cs.simulate(d, 2.0, 2.0)
    sol = solve_ivp(lambda t, x: ref.rhs(t, x, d, 2.0), (0.0, 2.0), [0.0, 0.0],
                    method="DOP853", rtol=1e-10, atol=1e-12)
    assert sol.status == -1 and sol.t[-1] == pytest.approx(1.0452, abs=1e-3)
    m, _ = ref.equation_terms(sol.t[-1], sol.y[0, -1], sol.y[1, -1], d, 2.0)
    assert abs(m) < 1e-6
    # just before, simulate still succeeds and agrees with the reference
    tr = cs.simulate(d, 2.0, 1.0)
    assert tr.v[-1] == pytest.approx(ref.trace(d, 2.0, [0.0, 0.0], [1.0])[0, -1], rel=1e-8)


@pytest.mark.parametrize("kwargs,name", [
    (dict(omega=0.0), "omega"), (dict(omega=-1.0), "omega"), (dict(omega=float("nan")), "omega"),
    (dict(t_end=0.0), "t_end"), (dict(t_end=float("inf")), "t_end"),
    (dict(t_start=20.0), "t_end"), (dict(t_start=float("nan")), "t_start"),
    (dict(v0=float("nan")), "v0"), (dict(vdot0=float("inf")), "vdot0"), (dict(v0="x"), "v0"),
    (dict(design="case5"), "design"),
])
def test_bad_inputs_name_the_parameter(kwargs, name):
    args = dict(design=CASE5, omega=1.5, t_end=10.0) | kwargs
    with pytest.raises(cs.ParameterError) as exc:
        cs.simulate(**args)
    assert exc.value.name == name and name in str(exc.value)


@pytest.mark.parametrize("kwargs,name", [
    (dict(rtol=0.0), "rtol"), (dict(rtol=0.1), "rtol"), (dict(atol=-1e-9), "atol"),
    (dict(samples_per_period=3), "samples_per_period"), (dict(max_steps=0), "max_steps"),
])
def test_bad_options_name_the_parameter(kwargs, name):
    with pytest.raises(cs.ParameterError) as exc:
        cs.SimulationOptions(**kwargs)
    assert exc.value.name == name and name in str(exc.value)


def test_trajectory_phase_with_t_start():
    # the forcing phase is Omega t with absolute t: starting at t_start = T
    # from the periodic state must reproduce the orbit from t = 0
    orb = ref.shooting_orbit(CASE5, 1.5)
    T = orb.period
    tr = cs.simulate(CASE5, 1.5, 3 * T, v0=orb.x0[0], vdot0=orb.x0[1], t_start=T)
    assert tr.t[0] == T and tr.t[-1] == pytest.approx(3 * T, rel=1e-15)
    X = ref.trace(CASE5, 1.5, orb.x0, tr.t - T)
    assert np.max(np.abs(tr.v - X[0])) < 1e-10
    assert np.max(np.abs(tr.vdot - X[1])) < 1e-10


def test_grid_spacing_is_one_over_samples_per_period():
    T = 2 * np.pi / 1.5
    tr = cs.simulate(CASE5, 1.5, 3 * T, t_start=T)
    assert len(tr.t) == 2 * tr.options.samples_per_period + 1
