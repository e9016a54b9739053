"""Four-stroke (720 deg) slider forces, the gas preload in the natural frequencies, and design
optimization with a slider force (the distributed rod).

Independent references: a CVODES simulation from rest to the steady state over two
revolutions; the one-revolution orbit of a table whose two halves are equal (a force that
repeats every revolution gives a T-periodic response); the response to the two halves'
average (exact for the part of the response linear in the state, the rest quadratic in the
force); the pinned-pinned beam-column's closed form omega_n^2 = omega_n0^2 (1 - P/(n^2 P_E));
the static equilibrium and the Jacobian of the model's flat right-hand side by Newton on
central differences; a direct grid of the objective.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cranksynth as cs
from cranksynth.errors import ParameterError
from cranksynth.rod.slider import SliderForce

#: A thick-ish rod whose transients decay in a few revolutions (mu2 = 0.05).
ROD = dict(S=0.5, xi=0.03, mu2=0.05, eta=0.01, alpha2=3.06)
OMEGA = 0.5
#: A four-stroke-like gas force (units rho A L^2 omega_1t^2; the rod's buckling load is 0.1013):
#: the firing peak just after the second dead centre (370 deg) and a small one at 90 deg.
ANGLES = np.arange(0.0, 721.0, 15.0)


def _gas(scale: float = 1.0) -> np.ndarray:
    th = np.radians(ANGLES)
    f = 0.03 * scale * (np.exp(-((th - math.radians(370.0)) / 0.6) ** 2)
                        + 0.2 * np.exp(-((th - math.radians(90.0)) / 0.8) ** 2))
    f[-1] = f[0]
    return f


def _halves_averaged(force: np.ndarray) -> SliderForce:
    """The 360 deg table (F(theta) + F(theta + 360 deg)) / 2 of a 720 deg table on ANGLES."""
    f720 = SliderForce(tuple(ANGLES), tuple(force))
    ang = ANGLES[ANGLES <= 360.0]
    th = np.radians(ang)
    return SliderForce(tuple(ang), tuple(0.5 * (f720.value(th) + f720.value(th + 2 * math.pi))))


def _v(orb, t) -> np.ndarray:
    return orb.model.output @ orb.state(np.asarray(t, float)).T


def equal_halves_orbits(rod: dict, one: SliderForce, omega: float, v_tol: float, order_tol: float):
    """The orbits of a 360 deg table and of the 720 deg table made of it twice, and that table:
    the 2T orbit is the T orbit traversed twice (to ``v_tol`` of its amplitude), its half orders
    (harmonics 2n - 1 of Omega/2) are below 1e-6 of order 1 and its integer orders (harmonic 2n
    of Omega/2 is crank order n) the T orbit's to ``order_tol`` of its order 1."""
    ang = np.array(one.crank_angle_deg)
    twice = SliderForce(tuple(np.concatenate([ang, ang[1:] + 360.0])),
                        tuple(np.concatenate([one.force, one.force[1:]])))
    o1 = cs.periodic_orbit(cs.Design(**rod, slider_force=one), omega=omega)
    o2 = cs.periodic_orbit(cs.Design(**rod, slider_force=twice), omega=omega)
    assert (o1.k, o2.k) == (1, 2)
    ts = np.linspace(0.0, o2.period, 401)
    assert np.max(np.abs(_v(o2, ts) - _v(o1, ts))) < v_tol * o1.amplitude
    h1, h2 = o1.harmonics(3)[0], o2.harmonics(6)[0]
    assert np.max(h2[1::2]) < 1e-6 * h2[2]
    assert np.max(np.abs(h2[2::2] - h1[1:])) < order_tol * h1[1]
    return o1, o2, twice


@pytest.mark.slow
def test_four_stroke_orbit_spans_two_revolutions_and_is_the_simulated_steady_state():
    d = cs.Design(**ROD, slider_force=SliderForce(tuple(ANGLES), tuple(_gas())))
    assert d.model.forcing_revolutions == 2
    orb = cs.periodic_orbit(d, omega=OMEGA)
    P = orb.period
    assert orb.k == 2 and P == pytest.approx(4 * math.pi / OMEGA, rel=1e-15)
    # CVODES from the straight rod at rest, ten double revolutions (transients ~exp(-mu2 t) = 4e-6)
    n = 10
    tr = cs.simulate(d, omega=OMEGA, t_end=n * P, x0=np.zeros(d.model.n))
    last = tr.t >= (n - 1) * P - 1e-9
    gap = np.max(np.abs(tr.v[last] - _v(orb, tr.t[last] - (n - 1) * P)))
    assert gap < 2e-5 * orb.amplitude                 # measured 4.8e-6
    # not one-revolution periodic: the firing stroke and the other differ, half orders appear
    ts = np.linspace(0.0, P / 2, 257)
    assert np.max(np.abs(_v(orb, ts + P / 2) - _v(orb, ts))) > 0.05 * orb.amplitude
    assert orb.harmonic(1) > 1e-3 * orb.harmonic(2)   # crank order 1/2 against order 1
    # the largest compression follows the firing peak at 370 deg: crank angles run over the cycle
    from cranksynth.rod.units import RodUnits

    scales = RodUnits(omega_1t=100.0, length=0.5, E=210e9, I=1.0e-10, A=8e-5, rho=7850.0, c=0.002)
    st = cs.peak_stress(orb, scales)
    assert st.cycle_revolutions == 2 and 355.0 < st.crank_angle_deg(st.compression_t) < 395.0
    # the frequency response is the branch of these orbits
    br = cs.frequency_response(d, omega=(0.45, 0.6))
    assert br.k == 2 and br.complete
    i = int(np.argmin(np.abs(br.omega - OMEGA)))
    ref = cs.periodic_orbit(d, omega=float(br.omega[i]))
    assert br.orbit(i).amplitude == pytest.approx(ref.amplitude, rel=1e-6)   # measured 3e-8
    # an orbit of one revolution does not exist: k must hold whole forcing periods
    with pytest.raises(ParameterError, match="^k=1 is invalid: allowed a multiple of 2"):
        cs.periodic_orbit(d, omega=OMEGA, k=1)


@pytest.mark.slow
def test_four_stroke_table_of_two_equal_halves_gives_the_one_revolution_orbit():
    o1, o2, twice = equal_halves_orbits(ROD, _halves_averaged(_gas()), OMEGA, 1e-5, 1e-5)
    # the multipliers of the two-revolution map are those of one revolution squared
    m1 = np.sort_complex(o1.multipliers[:2] ** 2)
    assert np.max(np.abs(np.sort_complex(o2.multipliers[:2]) - m1)) < 1e-6
    # the design terms read crank orders: order 1 of the 2T orbit is the 360 deg orbit's order 1
    from cranksynth.analysis import design as dz
    from cranksynth.analysis.design.terms import EvalCache

    term = dz.superharmonic_amplitude(1, OMEGA)
    h = float(term.evaluate(EvalCache(cs.Design(**ROD, slider_force=twice))).values[0])
    assert h == pytest.approx(o1.harmonic(1), rel=1e-5)


@pytest.mark.slow
def test_four_stroke_response_averaged_over_its_halves_is_the_averaged_table_response():
    """Shifting the 2T orbit x(t) by one revolution gives the orbit of the shifted force (the
    mechanism is T-periodic), so (x(t) + x(t + T))/2 solves the rod's equations with the
    averaged force up to their nonlinearity in the state: the gap is quadratic in the force's
    half-order part (measured 0.6 % of the amplitude, 1/4 of it at half the force)."""
    gaps = []
    for scale in (1.0, 0.5):
        o2 = cs.periodic_orbit(cs.Design(**ROD, slider_force=SliderForce(tuple(ANGLES), tuple(_gas(scale)))),
                               omega=OMEGA)
        o1 = cs.periodic_orbit(cs.Design(**ROD, slider_force=_halves_averaged(_gas(scale))), omega=OMEGA)
        ts = np.linspace(0.0, o1.period, 257)
        mean = 0.5 * (_v(o2, ts) + _v(o2, ts + o1.period))
        gaps.append(np.max(np.abs(mean - _v(o1, ts))) / o1.amplitude)
    assert gaps[0] < 1e-2
    assert 3.6 < gaps[0] / gaps[1] < 4.4


# ---------------------------------------------------------------------------
# natural frequencies with the gas preload
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("eta, bound", [(0.002, 4e-5), (0.001, 1e-5)])
def test_preloaded_frequencies_are_the_beam_columns(eta, bound):
    """Pinned-pinned beam-column under an end force P = P_E / 2: omega_n^2 = omega_n0^2 (1 -
    P / (n^2 P_E)), n = 1, 2, 3, against the rod's own unloaded frequencies.  The
    Timoshenko rod departs by O(pi^2 n^2 eta^2 (alpha2 + alpha3)) (measured -3.1e-5 for n = 1
    at eta = 0.002, -7.7e-6 at 0.001: the eta^2 law)."""
    rod = dict(S=0.5, xi=0.03, mu2=0.02, eta=eta, alpha2=3.06, modes=3)
    w0 = cs.natural_frequencies(cs.Design(**rod), kind="transverse")
    half = SliderForce((0.0, 120.0, 240.0, 360.0), (0.5 / math.pi**2,) * 4)
    w = cs.natural_frequencies(cs.Design(**rod, slider_force=half), kind="transverse")
    n = np.arange(1, 4)
    closed = w0 * np.sqrt(1 - 0.5 / n**2)
    assert np.max(np.abs(w / closed - 1)) < bound


def _flat_frequencies(rod: dict, force: float) -> np.ndarray:
    """Frequencies of the flat (Lagrangian) right-hand side linearized about its static state
    under the constant force, at rest: Newton with central differences for the Jacobian, on
    the flat graph (independent of the stage blocks natural_frequencies uses)."""
    from cranksynth.core.simulate import rhs_function

    const = SliderForce((0.0, 120.0, 240.0, 360.0), (force,) * 4)
    d = cs.Design(**{**rod, "xi": 1e-300, "mu2": 0.0}, slider_force=const)
    f = rhs_function(d.model)
    p = np.asarray(d.vector(1.0), float)
    p[d.model.index("xi")] = 0.0

    def fun(x):
        return np.asarray(f(0.3, x, p)).ravel()

    n = d.model.n

    def jac(x, h=1e-6):
        return np.column_stack([(fun(x + h * e) - fun(x - h * e)) / (2 * h) for e in np.eye(n)])

    x = np.zeros(n)
    r0 = np.max(np.abs(fun(x)))
    for _ in range(6):                  # Newton on the difference Jacobian
        x = x - np.linalg.solve(jac(x), fun(x))
    assert np.max(np.abs(fun(x))) < 1e-8 * r0
    lam = np.linalg.eigvals(jac(x))
    return np.sort(lam.imag[lam.imag > 1e-6])


def test_preloaded_frequencies_are_the_flat_models_linearization():
    """The cycle mean of a compressor-like table, and its value at 60 deg, as the preload."""
    th = np.radians(np.arange(0.0, 361.0, 30.0))
    table = SliderForce(tuple(np.arange(0.0, 361.0, 30.0)),
                        tuple(0.03 * (1 + np.cos(th)) + 0.01 * np.sin(2 * th)))
    rod = dict(S=0.5, xi=0.03, mu2=0.02, eta=0.01, alpha2=3.06)
    d = cs.Design(**rod, slider_force=table)
    for angle, force in ((None, table.mean()), (60.0, float(table.value(math.radians(60.0))))):
        ours = cs.natural_frequencies(d, crank_angle_deg=angle)              # (transverse, axial)
        flat = _flat_frequencies(rod, force)
        assert abs(ours[0] / flat[0] - 1) < 1e-7          # measured 2e-10, 3e-10
        assert np.min(np.abs(flat / ours[1] - 1)) < 1e-7   # 2e-9, 1.6e-8
        # the compression lowers the bending frequency (by about F / (2 F_E) at these loads)
        assert ours[0] < cs.natural_frequencies(cs.Design(**rod))[0] * (1 - 0.4 * force * math.pi**2)
    assert table.mean() == pytest.approx(0.03, rel=1e-12)     # the cosine and sine average to 0
    with pytest.raises(ParameterError, match="^crank_angle_deg=.*without a slider force"):
        cs.natural_frequencies(cs.Design(**rod), crank_angle_deg=60.0)


# ---------------------------------------------------------------------------
# design optimization with a slider force
# ---------------------------------------------------------------------------


def test_the_force_unit_involves_none_of_the_design_variables():
    """The dimensionless table is F / (rho A L^2 omega_1t^2) = F L^2 / (pi^4 E I): a slider mass
    (S), crank radius (xi), damping or cross-section area (eta = sqrt(I/A)/L at fixed I) changes
    nothing in it, so an optimizer that holds the table fixed holds the force in N."""
    si = dict(L=0.25, r=0.0125, E=210e9, I=0.020 * 0.004**3 / 12, A=0.020 * 0.004, rho=7850.0,
              m_slider=0.0785, mu_c=8.9e6)
    newton = SliderForce((0.0, 90.0, 180.0, 270.0, 360.0), (300.0, 50.0, 0.0, 20.0, 300.0))
    ref, _ = cs.Design.from_physical(**si, model="distributed", slider_force=newton)
    for change in (dict(m_slider=0.2), dict(r=0.02), dict(mu_c=2e7), dict(A=0.8 * si["A"], rho=5000.0)):
        d, _ = cs.Design.from_physical(**{**si, **change}, model="distributed", slider_force=newton)
        assert np.allclose(d.slider_force.force, ref.slider_force.force, rtol=1e-14, atol=0)
        assert (d.S, d.xi, d.mu2, d.eta) != (ref.S, ref.xi, ref.mu2, ref.eta)


@pytest.mark.slow
def test_optimum_with_a_slider_force_is_the_grids():
    """The order-2 harmonic at Omega = 0.5 against S, with the force of the frequency test: the
    force's own second harmonic and the mechanism's cancel near S = 3.84 (2|c_2| 4.3e-5, against
    2e-3 at the ends of [3, 5]).  A grid of 21 orbits and Brent's method between its best
    neighbours give the minimizer the optimizer must reach."""
    from scipy.optimize import minimize_scalar

    from cranksynth.analysis import design as dz

    th = np.radians(np.arange(0.0, 361.0, 30.0))
    table = SliderForce(tuple(np.arange(0.0, 361.0, 30.0)),
                        tuple(0.03 * (1 + np.cos(th)) + 0.01 * np.sin(2 * th)))
    d = cs.Design(S=4.5, xi=0.03, mu2=0.02, eta=0.01, alpha2=3.06, slider_force=table)

    def h2(s: float) -> float:
        return cs.periodic_orbit(d.replace(S=float(s)), 0.5).harmonic(2)

    grid = np.linspace(3.0, 5.0, 21)
    vals = np.array([h2(s) for s in grid])
    i = int(np.argmin(vals))
    assert 0 < i < grid.size - 1                           # an interior minimum
    # Brent's bounded minimization between the best point's neighbours (no derivatives)
    best = minimize_scalar(h2, bounds=(grid[i - 1], grid[i + 1]), method="bounded", options={"xatol": 1e-6})
    s_star = float(best.x)
    prob = dz.DesignProblem(base=d, variables={"S": (3.0, 5.0)}, objective=dz.superharmonic_amplitude(2, 0.5))
    res = cs.optimize(prob, method="scp")
    assert res.ok, res.message
    assert res.design.slider_force is table                # the force held fixed
    assert abs(res.design.S - s_star) < 1e-3
    assert res.objective <= vals[i] * (1 + 1e-9)
    assert res.objective == pytest.approx(h2(s_star), rel=1e-4)
