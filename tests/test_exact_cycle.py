"""Four-stroke (720 deg) slider forces on the reduced exact rod (the default model), and its
natural frequencies under the gas preload (docs/slider-force.md sections 2a and 6).

Independent references: scipy's DOP853 on the model's own right-hand side from the straight
rod at rest to the steady state over many double revolutions, and its period map's
finite-difference Jacobian (the 2T map's multipliers); the one-revolution orbit of a 720 deg
table made of two equal halves; the rigid slider crank's Newton-Euler force analysis with the
gas force and the offset (closed form, tests/test_exact_loads.py); the pinned beam-column's
frequencies sqrt(n^4 - n^2 pi^2 P / cos(phi)) (closed form).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import cranksynth as cs
from cranksynth.core.simulate import rhs_function
from cranksynth.errors import ParameterError
from cranksynth.rod.slider import SliderForce

PI = math.pi
#: A damped rod whose transients decay in a few double revolutions (mu2 = 0.1), engine-like xi.
ROD = dict(S=0.5, xi=0.25, mu2=0.1, modes=2)
OMEGA = 0.5
ANGLES = np.arange(0.0, 721.0, 15.0)


def _gas(scale: float = 1.0) -> np.ndarray:
    """A four-stroke-like gas force (units rho A L^2 omega_1t^2; the Euler load is 1/pi^2 =
    0.1013): the firing peak just after the second dead centre (370 deg), a small one at 90 deg."""
    th = np.radians(ANGLES)
    f = 0.03 * scale * (np.exp(-((th - math.radians(370.0)) / 0.6) ** 2)
                        + 0.2 * np.exp(-((th - math.radians(90.0)) / 0.8) ** 2))
    f[-1] = f[0]
    return f


def _four_stroke(scale: float = 1.0) -> SliderForce:
    return SliderForce(tuple(ANGLES), tuple(_gas(scale)))


def _v(orb, t) -> np.ndarray:
    return orb.model.output @ orb.state(np.asarray(t, float)).T


def _dop853(d, omega: float):
    """x' = f(t, x) of the design's own CasADi right-hand side, for scipy."""
    f = rhs_function(d.model)
    p = np.asarray(d.vector(omega), float)
    return lambda t, x: np.asarray(f(t, x, p)).ravel()


def test_exact_rod_takes_a_four_stroke_table_and_its_orbits_span_two_revolutions():
    d = cs.Design(S=0.5, xi=0.05, mu2=0.02, slider_force=_four_stroke())
    assert d.variant == "exact" and d.model.forcing_revolutions == 2
    assert cs.Design(S=0.5, xi=0.05, mu2=0.02, slider_force=_four_stroke()).model is d.model
    assert cs.Design(S=0.5, xi=0.05, mu2=0.02).model.forcing_revolutions == 1
    with pytest.raises(ParameterError, match="^k=1 is invalid: allowed a multiple of 2"):
        cs.periodic_orbit(d, omega=OMEGA, k=1)


@pytest.mark.slow
def test_exact_four_stroke_orbit_is_the_dop853_steady_state_and_its_multipliers_the_2t_maps():
    """From the straight rod at rest, DOP853 (rtol 1e-11) over double revolutions until the 2T
    map stops moving the state: max|v| and the mid-span deflection at 9 times of the last 2T
    equal the orbit's; the finite-difference Jacobian of the simulated 2T map has the orbit's
    multipliers.  The two revolutions differ and crank order 1/2 is present."""
    d = cs.Design(**ROD, slider_force=_four_stroke())
    orb = cs.periodic_orbit(d, omega=OMEGA)
    P = orb.period
    assert orb.k == 2 and P == pytest.approx(4 * PI / OMEGA, rel=1e-15)
    fun = _dop853(d, OMEGA)
    n = d.model.n

    def period_map(x, rtol=1e-11):
        return solve_ivp(fun, (0.0, P), x, method="DOP853", rtol=rtol, atol=1e-14).y[:, -1]

    x = np.zeros(n)
    for periods in range(1, 40):  # noqa: B007 (the count is in the failure message)
        xn = period_map(x)
        step, x = float(np.max(np.abs(xn - x))), xn
        if step < 1e-11:
            break
    assert step < 1e-11, (periods, step)
    ts = np.linspace(0.0, P, 9)
    sol = solve_ivp(fun, (0.0, P), x, method="DOP853", rtol=1e-11, atol=1e-14, dense_output=True)
    v_sim = d.model.output @ sol.sol(ts)
    assert np.max(np.abs(v_sim - _v(orb, ts))) < 1e-7 * orb.amplitude
    fine = np.linspace(0.0, P, 20001)
    amp = float(np.max(np.abs(d.model.output @ sol.sol(fine))))
    assert amp == pytest.approx(orb.amplitude, rel=1e-6)
    # the 2T map's Jacobian by central differences of the simulation
    h = 1e-6
    J = np.column_stack([(period_map(x + h * e) - period_map(x - h * e)) / (2 * h) for e in np.eye(n)])
    mine = np.sort_complex(orb.multipliers)
    ref = np.sort_complex(np.linalg.eigvals(J))
    assert np.max(np.abs(mine - ref)) < 1e-6, (mine, ref)
    # not one-revolution periodic: half orders appear
    half = np.linspace(0.0, P / 2, 129)
    assert np.max(np.abs(_v(orb, half + P / 2) - _v(orb, half))) > 0.05 * orb.amplitude
    assert orb.harmonic(1) > 1e-3 * orb.harmonic(2)
    # the frequency response follows these orbits
    br = cs.frequency_response(d, omega=(0.45, 0.55))
    assert br.k == 2 and br.complete
    i = int(np.argmin(np.abs(br.omega - OMEGA)))
    ref_orbit = cs.periodic_orbit(d, omega=float(br.omega[i]))
    assert br.orbit(i).amplitude == pytest.approx(ref_orbit.amplitude, rel=1e-6)


def test_exact_four_stroke_table_of_two_equal_halves_gives_the_one_revolution_orbit():
    """A 720 deg table made of one 360 deg table twice: the 2T orbit is the T orbit traversed
    twice (the half orders vanish, the integer orders are the T orbit's), and the 2T map's
    multipliers are the T map's squared."""
    from test_slider_cycle import equal_halves_orbits

    ang = ANGLES[ANGLES <= 360.0]
    one = SliderForce(tuple(ang), tuple(_gas()[: ang.size - 1].tolist() + [_gas()[0]]))
    o1, o2, _ = equal_halves_orbits(ROD, one, OMEGA, 1e-6, 1e-6)
    m1 = np.sort_complex(o1.multipliers ** 2)
    assert np.max(np.abs(np.sort_complex(o2.multipliers) - m1)) < 1e-8


@pytest.mark.slow
def test_slow_four_stroke_exact_rods_axial_force_is_the_rigid_slider_cranks_force_analysis():
    """A slow rod (Omega = 1e-2, xi = 0.2, offset 0.1, the firing peak at 30 % of the Euler
    load): the axial force at both pins and at mid-span over the whole 720 deg cycle equals the
    rigid slider crank's Newton-Euler force analysis with the gas force, the offset and the
    inertia loads (closed form) to 1e-6 of the largest compression; peak_stress places the
    largest compression near the firing peak, within the 720 deg cycle."""
    from test_exact_loads import _rigid_axial_force

    from cranksynth.rod.units import RodUnits

    d = cs.Design(S=0.5, xi=0.2, mu2=0.05, mu3=0.01, mu4=0.01, modes=2, offset=0.1,
                  slider_force=_four_stroke())
    om = 1e-2
    orb = cs.periodic_orbit(d, omega=om)
    assert orb.k == 2
    t = np.linspace(0.0, orb.period, 145)
    x = orb.state(t)
    f = rhs_function(d.model)
    rates = np.asarray(f(t[None, :], x.T, np.asarray(d.vector(om), float)[:, None])).T
    xs = (0.0, 0.5, 1.0)
    got = d.model.axial_force(t, x, rates, d.vector(om), xs)
    want = np.array([_rigid_axial_force(ti, xs, d.S, d.xi, d.mu3, d.mu4, om, d.offset, d.slider_force)
                     for ti in t])
    assert np.max(np.abs(got - want)) < 1e-6 * np.max(np.abs(want))
    # the compression's peak follows the firing peak in the second revolution
    scales = RodUnits(omega_1t=100.0, length=0.5, E=210e9, I=1.0e-10, A=8e-5, rho=7850.0, c=0.002)
    st = cs.peak_stress(orb, scales)
    assert st.cycle_revolutions == 2 and 360.0 < st.crank_angle_deg(st.compression_t) < 385.0


# ---------------------------------------------------------------------------
# natural frequencies under the gas preload
# ---------------------------------------------------------------------------

def _compressor_like() -> SliderForce:
    ang = np.arange(0.0, 361.0, 30.0)
    th = np.radians(ang)
    return SliderForce(tuple(ang), tuple(0.03 * (1 + np.cos(th)) + 0.01 * np.sin(2 * th)))


def test_exact_rod_frequencies_at_rest_carry_the_mean_or_the_crank_angles_force():
    """At rest the exact rod is the pinned beam-column compressed by P / cos(phi), cos(phi) =
    sqrt(1 - offset^2): omega_n = sqrt(n^4 - n^2 pi^2 P / cos(phi)) with P the table's cycle mean
    (the default) or its value at the crank angle asked (closed form, undamped).  The force at
    crank angle 0 (0.06, twice the mean) was taken for the mean, and an angle was refused."""
    n = np.arange(1, 3)
    for table, angle, offset in ((_compressor_like(), 60.0, 0.0), (_four_stroke(), 400.0, 0.3)):
        c = math.sqrt(1 - offset**2)
        d = cs.Design(S=0.5, xi=0.2, mu2=0.0, modes=2, offset=offset, slider_force=table)
        for a, P in ((None, table.mean()), (angle, float(table.value(math.radians(angle))))):
            want = np.sqrt(n**4 - n**2 * PI**2 * P / c)
            np.testing.assert_allclose(cs.natural_frequencies(d, crank_angle_deg=a), want, rtol=1e-10)
    with pytest.raises(ParameterError, match="^crank_angle_deg=.*omega > 0"):
        cs.natural_frequencies(d, omega=0.5, crank_angle_deg=60.0)


def _halves_averaged(table: SliderForce) -> SliderForce:
    """The 360 deg table (F(theta) + F(theta + 360 deg)) / 2 of a 720 deg table on ANGLES: the
    periodic spline is linear in its data, so its spline is the two halves' average exactly."""
    ang = ANGLES[ANGLES <= 360.0]
    th = np.radians(ang)
    return SliderForce(tuple(ang), tuple(0.5 * (table.value(th) + table.value(th + 2 * PI))))


def test_exact_rod_frequencies_at_speed_average_a_four_stroke_force_over_its_two_revolutions():
    """The linearization about the straight rod is affine in the force at each instant and the
    mechanism repeats every revolution, so its average over the 720 deg cycle is the
    one-revolution average of the rod under the two halves' mean force (F(theta) +
    F(theta + 360 deg)) / 2.  Averaged over the first revolution only (the table's quiet
    half: 0.2 of the firing half's force) it was not."""
    table = _four_stroke()
    rod = dict(S=0.5, xi=0.2, mu2=0.02, modes=2)
    got = cs.natural_frequencies(cs.Design(**rod, slider_force=table), omega=0.5)
    want = cs.natural_frequencies(cs.Design(**rod, slider_force=_halves_averaged(table)), omega=0.5)
    # two Gauss rules of 64 points a revolution on a C2 spline: measured 6.5e-8 apart
    np.testing.assert_allclose(got, want, rtol=1e-6)


# ---------------------------------------------------------------------------
# the four-stroke example through the report's operating sections
# ---------------------------------------------------------------------------

@pytest.mark.slow
def test_four_stroke_engine_example_report_sections_read_crank_orders_and_the_720_deg_cycle():
    """examples/engine_four_stroke.toml (the exact rod, a 720 deg cylinder-pressure table, 6000 rpm)
    through the report's design, operating and verdict sections: the orbit spans two revolutions,
    the harmonics table lists crank orders 0.5, 1, 1.5, ..., the peaks' crank angles are
    peak_stress's within 0..720 deg, the gas force peaks in the firing revolution, and the largest
    compression lies between the gas force less the rigid bodies' largest pull and the gas force
    over cos(phi) (a physical bound)."""
    import re
    from html import unescape
    from pathlib import Path

    from test_slider_report import operating_sections

    from cranksynth.report import sections
    from cranksynth.report.data import from_data
    from cranksynth.study import load_study_file

    example = Path(__file__).resolve().parents[1] / "examples" / "engine_four_stroke.toml"
    raw, _ = load_study_file(str(example))
    run = operating_sections(raw)
    design, scales = run.design, run.scales
    assert design.variant == "exact" and design.model.forcing_revolutions == 2
    op = run.data["operating"]
    assert op["k"] == 2 and op["rpm"] == pytest.approx(6000.0, rel=1e-12)
    orders = [h["crank_order"] for h in op["harmonics"]]
    assert orders[:4] == [0.5, 1.0, 1.5, 2.0]
    orb = cs.periodic_orbit(design, scales.omega_from_rpm(6000.0))
    st = cs.peak_stress(orb, scales)
    data = op["stress"]
    assert run.data["verdict"]["stress"] == data
    for peak in ("bending", "combined", "compression"):
        assert data[f"{peak}_crank_deg"] == pytest.approx(st.crank_angle_deg(getattr(st, f"{peak}_t")),
                                                          abs=1e-9), peak
    assert 360.0 < data["gas_force_crank_deg"] < 380.0 and 360.0 < data["compression_crank_deg"] < 390.0
    assert data["buckling_ratio"] == pytest.approx(st.compression_force / scales.euler_load, rel=1e-9)
    rod = raw["rod"]
    w_si = 6000.0 * 2 * PI / 60
    pull = (rod["m_slider"] + rod["rho"] * rod["A"] * rod["L"]) * rod["r"] * w_si**2 * (1 + design.xi)
    gas = data["gas_force_max"]
    assert gas - pull < st.compression_force < gas / math.sqrt(1 - design.xi**2)
    html = sections.section_operating(from_data({**run.data, "design": run.data["design"]}), {})
    text = " ".join(unescape(re.sub(r"<[^>]+>", " ", html)).split())
    table = r"crank order 2\|c\| \[mm\] 0\.5 [0-9.e-]+ [0-9.]+ 1 [0-9.e-]+ [0-9.]+ 1\.5 "
    assert re.search(table, text), text


def test_four_stroke_rod_file_gives_the_exact_rod_with_the_pressure_times_the_bore_area(tmp_path):
    """The rod-file path (--physical) of examples/engine_four_stroke.toml: the default exact rod with
    the 720 deg table, each force the gauge pressure times pi bore^2 / 4 over rho A L^2 omega_1t^2
    (omega_1t = pi^2 sqrt(E I / (rho A L^4)), closed forms), its peak below the Euler load; the
    same table as a top-level rod file's [slider_force] gives the same design."""
    import tomllib
    from pathlib import Path

    from cranksynth.study import load_rod_file

    example = Path(__file__).resolve().parents[1] / "examples" / "engine_four_stroke.toml"
    raw = tomllib.loads(example.read_text())
    rod, table = raw["rod"], raw["rod"]["slider_force"]
    d, sc = load_rod_file(str(example))
    assert d.variant == "exact" and d.model.forcing_revolutions == 2 and d.slider_force.revolutions == 2
    w1 = PI**2 * math.sqrt(rod["E"] * rod["I"] / (rod["rho"] * rod["A"] * rod["L"] ** 4))
    unit = rod["rho"] * rod["A"] * rod["L"] ** 2 * w1**2
    want = np.array(table["pressure"]) * PI * table["bore"] ** 2 / 4 / unit
    np.testing.assert_allclose(d.slider_force.force, want, rtol=1e-12, atol=1e-15)
    assert d.slider_force.largest()[0] < 1 / PI**2
    lines = [f"{k} = {v!r}" for k, v in rod.items() if k != "slider_force"]
    lines += ["[slider_force]"] + [f"{k} = {table[k]!r}" for k in ("bore", "crank_angle_deg", "pressure")]
    flat = tmp_path / "rod.toml"
    flat.write_text("\n".join(lines) + "\n")
    d2, _ = load_rod_file(str(flat))
    assert d2 == d and d2.model is d.model
