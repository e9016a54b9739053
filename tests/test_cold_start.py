"""Cold periodic orbits (no guess) against scipy simulations from rest.

Issue 24's robustness requirement: wherever the rod settles from the straight
start at rest to a stable period-1 state, a cold ``periodic_orbit`` returns
that state.  The references are computed here: ``solve_ivp`` from the
straight rod at rest, one forcing period at a time, until the period map has
converged (tests/steady_state.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import reference as R  # tests/reference.py: eq. (4.21) written independently
from steady_state import settle

import cranksynth as cs
from cranksynth.rod import distributed as D
from cranksynth.rod.cases import TABLE_6_1, case
from cranksynth.rod.distributed_model import distributed_rod

#: The issue's point: the distributed rod there failed from every cold start.
ISSUE = {"S": 1.5, "xi": 0.02, "mu2": 0.01, "eta": 0.0025, "alpha2": 3.06}


def _distributed_scipy(disc: D.Discretization, values: dict, omega: float):
    """scipy callables of the distributed rod's right-hand side and Jacobian."""
    full = {"mu3": 0.0, "mu4": 0.0, "alpha3": 1.0, "offset": 0.0, **values, "omega": omega}
    pv = np.array([full[k] for k in D.PARAMETERS], float)
    f, fj = D.rhs_function(disc), D.rhs_jacobian_function(disc)
    return (lambda t, x: np.array(f(t, x, pv)).ravel()), (lambda t, x: np.array(fj(t, x, pv)[1]))


def _assert_periodic(model, x0: np.ndarray, xT: np.ndarray, amplitude: float, rel: float) -> None:
    """The mid-span deflection and its rate return after one period to ``rel`` max|v|.  This is the
    default mesh's (24 intervals) time discretization error: at eta = 0.01 the stiff axial and shear
    coordinates return to about 1e-5 of their size (5e-9 on 96 intervals), the deflection and its
    rate to 2.5e-8 of max|v| (4e-12 on 96); at eta = 0.0025 the rate to 5.8e-7."""
    for w in (model.output, model.output_rate):
        assert abs(w @ xT - w @ x0) < rel * amplitude


@pytest.mark.slow
def test_issue_point_distributed_rod_cold_orbit(full):
    """The cold orbit at the issue's point is a stable fixed point of scipy's Radau period map
    (:func:`_assert_periodic`), and its max|v| is within 0.5 % of the geometrically exact rod's
    0.0685 (Exudyn, from a straight start; the distributed rod agrees with it to 0.4 %, DESIGN.md
    2).  With CRANKSYNTH_FULL=1 the straight start is simulated to steady state too (about 250
    periods of a stiff 58-state ODE: many minutes) and must give the same max|v| to 1e-6."""
    d = cs.Design(**ISSUE)
    orb = cs.periodic_orbit(d, 1.0)
    assert orb.stable
    assert abs(orb.amplitude - 0.0685) < 0.005 * 0.0685
    fun, jac = _distributed_scipy(d.model.disc, ISSUE, 1.0)
    from scipy.integrate import solve_ivp

    x0 = orb.state(0.0)
    sol = solve_ivp(fun, (0.0, 2 * math.pi), x0, method="Radau", jac=jac, rtol=1e-10, atol=1e-12)
    assert sol.success
    _assert_periodic(d.model, x0, sol.y[:, -1], orb.amplitude, 2e-6)
    if full:
        ref = settle(fun, jac, np.zeros(d.model.n), 1.0, d.model.output, rtol=1e-9, atol=1e-12,
                     tol=1e-9)
        assert ref is not None
        assert abs(orb.amplitude - ref.amplitude) < 1e-6 * ref.amplitude


@pytest.mark.slow
def test_issue_point_on_a_coarse_discretization():
    """The issue's failure on a discretization of degree 6 (34 states): from every start but the
    homotopy in eta it fails as the shipped one does (measured: model start, ramp and simulation
    in 30 s); the cold orbit is stable and a fixed point of scipy's Radau period map.  (rtol 1e-8:
    the same returns as at 1e-10 to 4e-12 of max|v|, in a third of the time; the deflection's rate
    returns to 1.7e-6 of max|v|, the default mesh's time discretization at this degree.)"""
    from scipy.integrate import solve_ivp

    m = distributed_rod(1, degree=6, axial_degree=6)
    system = m.at(**ISSUE)
    orb = cs.periodic_orbit(system, 1.0)
    assert orb.stable
    fun, jac = _distributed_scipy(m.disc, ISSUE, 1.0)
    x0 = orb.state(0.0)
    sol = solve_ivp(fun, (0.0, 2 * math.pi), x0, method="Radau", jac=jac, rtol=1e-8, atol=1e-10)
    assert sol.success
    _assert_periodic(m, x0, sol.y[:, -1], orb.amplitude, 5e-6)


@pytest.mark.slow
def test_distributed_cold_orbit_at_small_eta_comes_from_the_thick_rod():
    """eta = 0.01 (the issue's point, a rod four times thicker than the issue's) fails from the linear
    response; the cold solve reaches it by the homotopy in eta from 0.02, and the orbit it returns
    is a fixed point of scipy's Radau period map."""
    from scipy.integrate import solve_ivp

    values = {**ISSUE, "eta": 0.01}
    d = cs.Design(**values)
    orb = cs.periodic_orbit(d, 1.0)
    assert orb.stable
    fun, jac = _distributed_scipy(d.model.disc, values, 1.0)
    x0 = orb.state(0.0)
    sol = solve_ivp(fun, (0.0, 2 * math.pi), x0, method="Radau", jac=jac, rtol=1e-10, atol=1e-12)
    assert sol.success
    _assert_periodic(d.model, x0, sol.y[:, -1], orb.amplitude, 2e-7)


def test_model_start_alone_fails_at_the_issue_point():
    """Without the homotopy the cold start has no way to the orbit at eta = 0.01: the linear response
    is far off at resonance and Newton from it fails (what the homotopy start is there for)."""
    m = distributed_rod(1)
    system = m.at(**{**ISSUE, "eta": 0.01})
    from cranksynth.core import collocation as C
    from cranksynth.core.collocation.starts import model_guess

    opts = C.CollocationOptions()
    sys_ = C.collocation_system(m, opts.ncol, C.intervals_for(system, opts, 2 * math.pi), 1)
    x, K = model_guess(sys_, system, 1.0)
    with pytest.raises(cs.ConvergenceError):
        C.solve_collocation(sys_, np.asarray(system.vector(1.0), float), x, K, opts.tol, 12,
                            min_damping=C.MODEL_START_DAMPING, stall=4)


# -- the single-mode rod: Table 6.1 x 20 speeds, and xi up to 0.35 ------------------------------

OMEGAS = tuple(float(w) for w in np.linspace(0.3, 3.0, 20))
#: (xi, S) of the large-xi grid (mu2 = 0.02) and its speeds (real rods run at Omega << 1)
XI_GRID = tuple((xi, S) for xi in (0.1, 0.2, 0.35) for S in (0.0, 0.5, 1.0))
XI_OMEGAS = (0.1, 0.3, 0.5, 0.7, 0.9)

#: A reduced set: the primary resonance and its fold region (cases 5, 9, 12, slider friction 20),
#: Omega 0.3, case 1's peak past a sub-step end, the top speed, and large xi at low speed.
REDUCED = ((5, 0.3), (5, OMEGAS[4]), (5, OMEGAS[5]), (12, OMEGAS[5]), (9, OMEGAS[4]), (20, OMEGAS[5]),
           (1, OMEGAS[4]), (27, OMEGAS[19]))
REDUCED_XI = ((0.35, 0.5, 0.3), (0.2, 1.0, 0.5))


def _points(full: bool):
    if full:
        pts = [(case(c), w) for c in TABLE_6_1 for w in OMEGAS]
        pts += [(cs.Design(S=S, xi=xi, mu2=0.02, variant="printed"), w)
                for xi, S in XI_GRID for w in XI_OMEGAS]
    else:
        pts = [(case(c), w) for c, w in REDUCED]
        pts += [(cs.Design(S=S, xi=xi, mu2=0.02, variant="printed"), w) for xi, S, w in REDUCED_XI]
    return pts


@pytest.mark.slow
def test_cold_orbits_are_the_states_a_simulation_from_rest_settles_to(full):
    """At every point where DOP853 (rtol 1e-11) from v = v' = 0 settles to a period-1 state, the cold
    orbit is stable and has its max|v| to 1e-6 relative and its state at t = 0 to 1e-6 of max|x|.
    (DOP853 rather than Radau: the single-mode ODE is not stiff, and Radau takes ten times longer.)"""
    bad, settled = [], 0
    for d, w in _points(full):
        ref = settle(lambda t, x, d=d, w=w: R.rhs(t, x, d, w), None, np.zeros(2), w, np.array([1.0, 0.0]),
                     method="DOP853")
        if ref is None:
            continue
        settled += 1
        try:
            orb = cs.periodic_orbit(d, w)
        except cs.ConvergenceError as exc:
            bad.append((d, w, f"cold failure: {exc.message}"))
            continue
        dx = float(np.max(np.abs(orb.state(0.0) - ref.x)))
        rel = abs(orb.amplitude - ref.amplitude) / ref.amplitude
        if not orb.stable or rel > 1e-6 or dx > 1e-6 * np.max(np.abs(ref.x)):
            bad.append((d, w, f"stable={orb.stable} max|v| {orb.amplitude:.9g} vs {ref.amplitude:.9g}, "
                              f"|dx0| {dx:.2e}"))
    assert settled >= (len(_points(full)) // 2)
    assert not bad, bad


# -- the exact rod and the distributed rod against the exact rod simulated from rest ---------------
#
# The reference (tests/rest_reference.py) is the exact rod simulated from rest by CVODES and
# polished by shooting, with its Floquet multipliers: a stable period-1 state, or none.  The
# exact rod's cold orbit must be that state (max|v| to 1e-4); the distributed rod at eta 0.0025
# is another model, within 0.5 % of the exact rod (1.5 % where max|v| > 0.06; docs/distributed.md).

#: The distributed rod the cold solves are checked on (docs/distributed.md).
THIN = {"eta": 0.0025, "alpha2": 3.06}


def _distributed_tolerance(amplitude: float, xi: float) -> float:
    """The distributed rod's distance from the exact rod: 0.5 %, 1.5 % above max|v| = 0.06 (xi <=
    0.1, docs/exact.md section 4); beyond xi = 0.1 2 % (measured up to 1.1 % at xi = 0.35)."""
    if xi > 0.1:
        return 0.02
    return 0.015 if amplitude > 0.06 else 0.005


def _check_cold(values: dict, omega: float, modes: int, distributed: bool) -> list[str]:
    """What is wrong with the cold solves at one point (empty: nothing)."""
    from rest_reference import settle_from_rest

    exact = cs.Design(**values, variant="exact", modes=modes)
    ref = settle_from_rest(exact, omega)
    runs = [("exact", exact, lambda a: 1e-4)]
    if distributed:
        runs.append(("distributed", cs.Design(**values, **THIN),
                     lambda a: _distributed_tolerance(a, values["xi"])))
    bad = []
    for name, design, rtol in runs:
        try:
            orb = cs.periodic_orbit(design, omega)
        except cs.ConvergenceError as exc:
            if ref.state is not None:
                bad.append(f"{name} {values} Omega {omega}: cold failure where the rod settles to "
                           f"{ref.state.amplitude:.6g}: {exc.message}")
            continue
        if ref.state is None:
            if orb.stable:
                bad.append(f"{name} {values} Omega {omega}: a stable orbit where the rod from rest "
                           f"has none ({ref.why})")
            continue
        rel = abs(orb.amplitude - ref.state.amplitude) / ref.state.amplitude
        if not orb.stable or rel > rtol(ref.state.amplitude):
            bad.append(f"{name} {values} Omega {omega}: stable={orb.stable}, max|v| {orb.amplitude:.8g} "
                       f"against {ref.state.amplitude:.8g} ({rel:.1e})")
        if name == "exact":
            # the same model: the same multipliers as the shooting's monodromy.  2e-7: the default
            # mesh's own error at N = 5, Omega 3.5 (24 intervals) is 1.1e-7 (on 48 intervals 7e-11
            # from the shooting's), beyond the 1e-9 the automatic mesh aims at
            mu, ref_mu = np.asarray(orb.multipliers), np.asarray(ref.state.multipliers)
            dmu = max(float(np.abs(mu - m).min()) for m in ref_mu)
            if dmu > 2e-7:
                bad.append(f"exact {values} Omega {omega}: multipliers {dmu:.1e} from the shooting's")
    return bad


def test_exact_rod_cold_solve_at_a_real_rods_length_ratio():
    """xi = 0.35, Omega = 0.3 (a real rod's crank ratio and speed): the exact rod's cold orbit is the
    state it settles to from rest, with the shooting's multipliers."""
    assert not _check_cold({"S": 1.0, "xi": 0.35, "mu2": 0.05}, 0.3, 3, False)


def test_cold_orbits_name_their_start():
    """A cold orbit says which start reached it: case 5 at Omega 0.5 (far from resonance) from the
    linear response; the same orbit as a guess at a neighbouring speed is the guess's."""
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02)
    orb = cs.periodic_orbit(d, 0.5)
    assert orb.stable and orb.start is cs.OrbitStart.MODEL
    assert cs.periodic_orbit(d, 0.52, guess=orb).start is cs.OrbitStart.GUESS
    with pytest.raises(cs.ParameterError, match="prefer_stable"):
        cs.periodic_orbit(d, 0.5, prefer_stable="yes")


@pytest.mark.slow
def test_a_cold_start_that_reaches_an_unstable_orbit_tries_the_others():
    """xi 0.35, S 1, mu2 0.02, Omega 0.5: from rest the exact rod settles to a stable state of max|v|
    0.317; the linear response converges to an unstable orbit (max|v| 0.092, |multiplier| 4.2) and the
    ramp to another (0.297).  The cold solve goes on to the simulation start and returns the stable
    state, the one from rest (max|v| to 1e-4, the multipliers to 2e-7 of the shooting's)."""
    values = {"S": 1.0, "xi": 0.35, "mu2": 0.02}
    assert not _check_cold(values, 0.5, 3, False)
    design = cs.Design(**values, variant="exact", modes=3)
    orb = cs.periodic_orbit(design, 0.5)
    assert orb.stable and orb.start is cs.OrbitStart.SIMULATION
    # without the preference the first orbit reached is returned: the linear response's
    first = cs.periodic_orbit(design, 0.5, prefer_stable=False)
    assert not first.stable and first.start is cs.OrbitStart.MODEL
    assert abs(first.amplitude - 0.092) < 0.005


@pytest.mark.slow
def test_distributed_cold_solve_at_a_real_rods_speed():
    """xi = 0.35, Omega = 0.1: the distributed rod's cold orbit is the state the exact rod settles to
    from rest (its mesh of 0.05 / xi over the long period once passed the memory cap: 1100
    intervals of 58 states, a ParameterError; below Omega 0.3 the refinement now adds the
    intervals it adds at 0.3, collocation.REFINED_SPEED)."""
    assert not _check_cold({"S": 1.0, "xi": 0.35, "mu2": 0.02}, 0.1, 3, True)


#: (values, Omega, modes, distributed) of the slow grid: the primary resonance and its fold region,
#: the parametric region (no stable period-1 state), points where the cold solve fails and the rod
#: from rest has no period-1 state, high speeds with 5 modes, large xi at low speed, slider friction.
COLD_GRID = (
    ({"S": 0.5, "xi": 0.01, "mu2": 0.02}, 0.92, 3, True),
    ({"S": 0.5, "xi": 0.01, "mu2": 0.02}, 1.87, 3, False),
    ({"S": 0.0, "xi": 0.05, "mu2": 0.02}, 1.092, 3, True),
    ({"S": 0.0, "xi": 0.05, "mu2": 0.02}, 2.916, 3, False),
    ({"S": 1.0, "xi": 0.05, "mu2": 0.02}, 2.655, 3, False),
    ({"S": 0.5, "xi": 0.05, "mu2": 0.02}, 2.916, 3, False),
    ({"S": 0.5, "xi": 0.01, "mu2": 0.02, "mu4": 0.4}, 1.092, 3, False),
    ({"S": 1.0, "xi": 0.02, "mu2": 0.03}, 3.5, 5, False),
    ({"S": 0.5, "xi": 0.01, "mu2": 0.02}, 5.0, 5, False),
    ({"S": 0.5, "xi": 0.35, "mu2": 0.02}, 0.3, 3, True),
    ({"S": 1.0, "xi": 0.2, "mu2": 0.02}, 0.7, 3, False),
    ({"S": 0.0, "xi": 0.35, "mu2": 0.02}, 0.05, 3, True),
)


@pytest.mark.slow
def test_cold_solves_of_the_exact_and_distributed_rods_are_the_states_from_rest():
    """Each point of :data:`COLD_GRID`: where the exact rod settles from rest to a stable period-1
    state, both cold solves return it; where it does not, neither claims a stable orbit."""
    bad = [b for values, w, modes, dist in COLD_GRID for b in _check_cold(values, w, modes, dist)]
    assert not bad, bad


@pytest.mark.slow
def test_a_cold_start_that_converges_beyond_the_rods_bound_is_no_orbit():
    """examples/compressor_rod.toml (S = 3.86, xi = 0.125) on the exact rod of two modes at
    Omega 1.65: the slider's peak inertia force S xi Omega^2 (1 + xi) is 14.6 times the Euler
    load 1/pi^2 (closed form), and scipy's DOP853 from the straight rod at rest swings to a
    mid-span deflection of 0.89 rod lengths within 10 revolutions (45 times the validity
    bound): no small steady state.  The simulation start's Newton converged (residual 1.8e-12)
    to a state of max|v| = 47 rod lengths, a root of the truncated equations, which
    periodic_orbit returned as the orbit (its amplitude then failed to refine); it is a
    failed start now, named in the error."""
    from scipy.integrate import solve_ivp

    from cranksynth.core.simulate import rhs_function

    d = cs.Design(S=3.8580246913580245, xi=0.125, mu2=0.01986071203799714, modes=2)
    om = 1.65
    assert d.S * d.xi * om**2 * (1 + d.xi) * math.pi**2 == pytest.approx(14.6, abs=0.05)
    f, p = rhs_function(d.model), np.asarray(d.vector(om), float)
    ts = np.linspace(0.0, 10 * 2 * math.pi / om, 2001)
    sol = solve_ivp(lambda t, x: np.asarray(f(t, x, p)).ravel(), (0.0, ts[-1]), np.zeros(d.model.n),
                    method="DOP853", rtol=1e-9, atol=1e-12, t_eval=ts)
    assert sol.success and np.max(np.abs(d.model.output @ sol.y)) > 0.5
    with pytest.raises(cs.ConvergenceError, match=r"from the simulation start: converged to a state beyond "
                                                  r"the model's bound: max \|output\| 47\.3 > 1"):
        cs.periodic_orbit(d, omega=om)
