"""The piston-pin offset (cranksynth.rod.slider) and its use in the distributed rod.

Independent references: the slider-crank's closed-form geometry (dead centres where rod
and crank are in line, the stroke between them), found here by root-finding on the
CasADi kinematics the rod models differentiate; the golden orbit of the distributed rod
written before the offset existed (tests/golden/make_offset_golden.py, base commit
45a91cf), which an orbit at offset 0 must reproduce to the last bit.
"""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

import cranksynth as cs
from cranksynth.errors import ParameterError
from cranksynth.rod import slider, stress
from cranksynth.rod.slider import SliderForce

GOLDEN = Path(__file__).parent / "golden" / "distributed_orbit_offset0.npz"
#: The golden orbit's design and speed (tests/golden/make_offset_golden.py).
GOLDEN_DESIGN = dict(S=0.5, xi=0.03, mu2=0.02, eta=0.01, alpha2=3.06)
GOLDEN_OMEGA = 0.7


def _slider_functions(xi: float, offset: float):
    """Z(theta), Z'(theta) and the guide height of B from the CasADi kinematics (Omega = 1)."""
    t = ca.SX.sym("t")
    phi, phid, _ = slider.rod_angle(t, xi, 1.0, offset)
    Z = xi * ca.cos(t) + ca.cos(phi)
    yB = xi * ca.sin(t) + ca.sin(phi)          # the slider pin B = A + (cos phi, sin phi)
    f = ca.Function("z", [t], [Z, ca.jacobian(Z, t), yB])
    return (lambda th: float(f(th)[0]), lambda th: float(f(th)[1]), lambda th: float(f(th)[2]))


@pytest.mark.parametrize("xi, offset", [(0.05, 0.0), (0.2, 0.1), (0.3, -0.25), (0.25, 0.6)])
def test_offset_dead_centres_and_stroke_equal_the_closed_form(xi, offset):
    Z, dZ, yB = _slider_functions(xi, offset)
    # the slider pin stays on the guide y = offset at every crank angle
    assert max(abs(yB(th) - offset) for th in np.linspace(0.0, 2 * math.pi, 37)) < 1e-15
    grid = np.linspace(-math.pi / 2, 3 * math.pi / 2, 401)
    vals = [dZ(th) for th in grid]
    roots = [brentq(dZ, grid[k], grid[k + 1], xtol=1e-15) for k in range(grid.size - 1)
             if vals[k] * vals[k + 1] < 0]
    assert len(roots) == 2
    outer, inner = sorted(roots, key=lambda th: -Z(th))
    th_o, th_i = slider.dead_centres(xi, offset)
    assert abs(outer - th_o) < 1e-10 and abs(inner - th_i) < 1e-10
    # the dead centres are where rod and crank are in line: |OB| = 1 + xi, 1 - xi
    assert abs(math.hypot(Z(outer), offset) - (1 + xi)) < 1e-14
    assert abs(math.hypot(Z(inner), offset) - (1 - xi)) < 1e-14
    assert abs((Z(outer) - Z(inner)) - slider.stroke(xi, offset)) < 1e-14
    if offset:
        # quick return: the working and return strokes take unequal crank angles
        assert abs((th_i - th_o) - math.pi) > 1e-3


def test_offset_zero_orbit_is_bit_identical_to_the_orbit_before_the_offset():
    orb = cs.periodic_orbit(cs.Design(**GOLDEN_DESIGN), omega=GOLDEN_OMEGA)
    assert np.array_equal(orb.x, np.load(GOLDEN)["x"])


def test_offset_changes_the_orbit_and_enters_the_parameter_vector():
    d = cs.Design(**GOLDEN_DESIGN, offset=0.1)
    assert d.vector(0.7)[d.model.index("offset")] == 0.1
    a0 = cs.periodic_orbit(cs.Design(**GOLDEN_DESIGN), omega=GOLDEN_OMEGA).amplitude
    a1 = cs.periodic_orbit(d, omega=GOLDEN_OMEGA).amplitude
    assert abs(a1 / a0 - 1) > 1e-3


def test_offset_refused_outside_the_distributed_rod_and_out_of_range():
    # the dissertation's forms refuse it; the default (the exact rod) has it
    for kw in (dict(variant="printed"), dict(variant="galerkin", modes=3), dict(variant="consistent")):
        with pytest.raises(ParameterError, match="offset.*exact rod.*distributed rod"):
            cs.Design(S=0.5, xi=0.03, mu2=0.02, offset=0.1, **kw)
    assert cs.Design(S=0.5, xi=0.03, mu2=0.02, offset=0.1).offset == 0.1
    with pytest.raises(ParameterError, match=r"offset.*1 - xi"):
        cs.Design(**GOLDEN_DESIGN, offset=0.97)
    with pytest.raises(ParameterError, match="offset"):
        cs.Design(**GOLDEN_DESIGN, offset=float("nan"))
    with pytest.raises(ParameterError, match="offset"):
        slider.stroke(0.5, 0.5)


def test_from_physical_offset_in_metres():
    si = dict(L=0.25, r=0.0125, E=210e9, I=0.020 * 0.004**3 / 12, A=0.020 * 0.004, rho=7850.0,
              m_slider=0.0785)
    d, _ = cs.Design.from_physical(**si, model="distributed", offset=0.02)
    assert d.offset == pytest.approx(0.08, rel=1e-15)
    with pytest.raises(ParameterError, match="offset.*distributed"):
        cs.Design.from_physical(**si, offset=0.02, variant="printed")
    assert cs.Design.from_physical(**si, offset=0.02)[0].offset == pytest.approx(0.08, rel=1e-15)
    with pytest.raises(ParameterError, match=r"offset.*L - r"):
        cs.Design.from_physical(**si, model="distributed", offset=0.24)


# ---------------------------------------------------------------------------
# the slider force
# ---------------------------------------------------------------------------

ANGLES = tuple(np.arange(0.0, 361.0, 30.0))


def _table(scale: float = 0.03) -> SliderForce:
    """A smooth test cycle (a compression peak and a second harmonic), dimensionless."""
    th = np.radians(ANGLES)
    return SliderForce(ANGLES, tuple(scale * (1 + np.cos(th)) + 0.01 * np.sin(2 * th)))


@pytest.mark.parametrize("angles, force, key, why", [
    ((0, 120, 240, 360), (1.0, 2.0, 3.0), "force", "unequal lengths"),
    ((0, 120, 120, 360), (1.0, 2.0, 3.0, 1.0), "crank_angle_deg", "increasing"),
    ((0, 120, 240, 360), (1.0, 2.0, 3.0, 1.5), "force", "periodic"),
    ((0, 120, 240, 360), (1.0, float("nan"), 3.0, 1.0), "force", "finite"),
    ((0, 120, float("inf"), 360), (1.0, 2.0, 3.0, 1.0), "crank_angle_deg", "finite"),
    ((0, 180, 360), (1.0, 2.0, 1.0), "crank_angle_deg", ">= 4 points"),
    ((0, 120, 240, 350), (1.0, 2.0, 3.0, 1.0), "crank_angle_deg", "360"),
    ((10, 120, 240, 360), (1.0, 2.0, 3.0, 1.0), "crank_angle_deg", "360"),
])
def test_slider_force_table_refuses_bad_tables(angles, force, key, why):
    with pytest.raises(ParameterError, match=key) as err:
        SliderForce(angles, force)
    assert why in str(err.value) and "\n" not in str(err.value)


def test_slider_force_spline_is_periodic_c2_and_its_casadi_form_equals_scipys():
    f = _table()
    assert np.array_equal(f.value(np.radians(ANGLES)), np.array(f.force))
    # periodic to the second derivative (C2 across 0 = 360 deg)
    for k in (0, 1, 2):
        assert abs(f.value(1e-13, k) - f.value(2 * math.pi - 1e-13, k)) < 1e-9
    t = ca.SX.sym("t")
    fun = ca.Function("f", [t], [f.expression(t)])
    th = np.random.default_rng(1).uniform(-7.0, 20.0, 200)
    assert max(abs(float(fun(x)) - float(f.value(x))) for x in th) < 1e-15
    four = SliderForce((0.0, 180.0, 360.0, 540.0, 720.0), (0.0, 1.0, 0.0, 0.0, 0.0))
    assert four.revolutions == 2 and float(four.value(2 * math.pi + math.pi)) == 0.0


def test_slider_force_refused_where_not_built_and_when_it_buckles_the_rod():
    with pytest.raises(ParameterError, match="slider_force.*distributed rod"):
        cs.Design(S=0.5, xi=0.03, mu2=0.02, slider_force=_table(), variant="printed")
    # a four-stroke table is the rod's: its orbits span two revolutions (tests/test_slider_cycle.py)
    four = SliderForce((0.0, 180.0, 360.0, 540.0, 720.0), (0.0, 0.01, 0.0, 0.0, 0.0))
    assert cs.Design(**GOLDEN_DESIGN, slider_force=four).model.forcing_revolutions == 2
    # Engesser's load of the shear-flexible rod: 1 / (pi^2 (1 + pi^2 alpha2 eta^2)) = 0.101287...
    critical = 1 / (math.pi**2 * (1 + math.pi**2 * 3.06 * 0.01**2))
    ok = SliderForce((0.0, 120.0, 240.0, 360.0), (0.0, 0.999 * critical, 0.0, 0.0))
    assert cs.Design(**GOLDEN_DESIGN, slider_force=ok).slider_force is ok
    bad = SliderForce((0.0, 120.0, 240.0, 360.0), (0.0, 1.001 * critical, 0.0, 0.0))
    with pytest.raises(ParameterError, match="slider_force.*buckl"):
        cs.Design(**GOLDEN_DESIGN, slider_force=bad)


@pytest.mark.slow
def test_rigid_rod_limit_axial_force_is_slider_force_over_cos_phi():
    """A stiff rod (eta = 0.002) at Omega = 1e-4: the inertia loads are O(xi Omega^2) ~ 1e-9 of
    the gas force, so the rod is a two-force member: its compression at both pins and at
    mid-span is F / cos(phi), with the offset's phi (the guide takes F tan(phi))."""
    xi, e, om = 0.2, 0.1, 1e-4
    f = _table()
    d = cs.Design(S=0.5, xi=xi, mu2=0.02, eta=0.002, alpha2=3.06, offset=e, slider_force=f)
    orb = cs.periodic_orbit(d, omega=om, options=cs.CollocationOptions(ntst=48))
    ts = orb.period * (np.arange(24) + 0.37) / 24
    N = stress.axial_force(orb, [0.0, 0.5, 1.0], ts)
    th = om * ts
    compression = f.value(th) / np.cos(np.arcsin(e - xi * np.sin(th)))
    assert np.max(np.abs(-N - compression[:, None])) < 1e-6 * np.max(np.abs(compression))


def _lowest_transverse_frequency(eta: float, force: float) -> float:
    """The lowest natural frequency of the rod at rest (xi = Omega = 0, no damping) under a constant
    slider force, about its statically compressed state (Newton on the model's own stage block)."""
    sf = None if force == 0 else SliderForce((0.0, 120.0, 240.0, 360.0), (force,) * 4)
    m = cs.models.distributed_rod(1, slider_force=sf)
    fun = m.stage_block_function(None)
    p = np.zeros(m.np)
    for k, v in dict(S=0.5, eta=eta, alpha2=3.06, alpha3=1.0).items():
        p[m.index(k)] = v
    x = np.zeros(m.n)
    for _ in range(8):
        blk = np.asarray(fun(0.0, x, p))
        x -= np.linalg.solve(blk[1:1 + m.n].T, blk[0])
    blk = np.asarray(fun(0.0, x, p))
    assert np.max(np.abs(blk[0])) < 1e-8
    lam = np.linalg.eigvals(blk[1:1 + m.n].T)
    return float(np.min(np.abs(lam.imag[lam.imag > 1e-9])))


def test_beam_column_frequency_tends_to_sqrt_one_minus_F_over_the_euler_load():
    """Pinned-pinned beam-column: omega_1(F) = omega_1(0) sqrt(1 - F/F_E), F_E = 1/pi^2 in these
    units (Euler-Bernoulli).  The Timoshenko rod departs from it by O(pi^2 eta^2 (alpha2 + alpha3))
    (shear and rotary inertia): the gap must shrink as eta^2 and be below 2e-5 at eta = 1e-3."""
    ratio = 0.7
    gaps = []
    for eta in (0.002, 0.001):
        w = _lowest_transverse_frequency(eta, ratio / math.pi**2) / _lowest_transverse_frequency(eta, 0.0)
        gaps.append(w - math.sqrt(1 - ratio))
    assert abs(gaps[1]) < 2e-5
    assert 3.8 < gaps[0] / gaps[1] < 4.2


def test_slider_force_enters_the_flat_and_the_structured_right_hand_sides_alike():
    """The flat Lagrangian right-hand side (rod.distributed.equations) and the structured
    stage blocks both carry the force as -pi^4 eta^2 f(Omega t) on the slider coordinate."""
    from cranksynth.rod import distributed as D

    f = _table()
    disc = D.Discretization(1, 6, 6, 13)
    model = cs.models.distributed_rod(1, degree=6, axial_degree=6, slider_force=f)
    x = 1e-3 * np.random.default_rng(4).standard_normal(model.n)
    p = dict(S=0.5, xi=0.1, mu2=0.02, mu3=0.01, mu4=0.02, eta=0.01, alpha2=3.1, alpha3=1.0, omega=1.3,
             offset=0.05)
    pk = np.array([p[k] for k in model.parameter_names])
    blk = np.asarray(model.stage_block_function(None)(0.7, x, pk))
    flat = np.asarray(D.rhs_function(disc, True, f)(0.7, x, D.parameter_vector(p))).ravel()
    bare = np.asarray(D.rhs_function(disc, True)(0.7, x, D.parameter_vector(p))).ravel()
    assert np.max(np.abs(blk[0] - flat)) < 1e-12 * (1 + np.max(np.abs(flat)))
    # the difference is the force alone: M^-1 of -pi^4 eta^2 f on delta, only in the delta acceleration
    dq = flat - bare
    d = disc.n_dof
    assert np.max(np.abs(np.delete(dq, d))) < 1e-12 * np.max(np.abs(flat))
    mass = math.pi**4 * 0.01**4 * (np.cos(np.arcsin(0.05 - 0.1 * np.sin(1.3 * 0.7))) ** 2 * disc.basis.eu2
                                   + (0.05 - 0.1 * np.sin(1.3 * 0.7)) ** 2 * disc.basis.ev2 + 0.5)
    tau_a = math.pi**2 * 0.01
    expected = tau_a * (-math.pi**4 * 0.01**2 * float(f.value(1.3 * 0.7))) / mass
    assert dq[d] == pytest.approx(expected, rel=1e-10)


def test_from_physical_slider_force_in_newtons_is_scaled_by_the_axial_force_unit():
    L, E, I = 0.25, 210e9, 0.020 * 0.004**3 / 12  # noqa: E741
    si = dict(L=L, r=0.0125, E=E, I=I, A=0.020 * 0.004, rho=7850.0, m_slider=0.0785)
    euler = math.pi**2 * E * I / L**2                          # 373.1 N
    sf = SliderForce((0.0, 120.0, 240.0, 360.0), (0.0, 0.5 * euler, 0.0, 0.0))
    d, sc = cs.Design.from_physical(**si, model="distributed", slider_force=sf)
    # rho A L^2 omega_1t^2 = pi^4 E I / L^2: the Euler load is 1/pi^2
    assert d.slider_force.force[1] == pytest.approx(0.5 / math.pi**2, rel=1e-13)
    with pytest.raises(ParameterError, match="slider_force"):
        cs.Design.from_physical(**si, slider_force=sf, variant="printed")
    with pytest.raises(ParameterError, match="slider_force.*buckl"):
        cs.Design.from_physical(**si, model="distributed", slider_force=sf.scaled(2.0))


# ---------------------------------------------------------------------------
# rod files: offset and [slider_force]
# ---------------------------------------------------------------------------

ROD = """L = 0.25
r = 0.0125
E = 210e9
I = 1.0666666666666667e-10
A = 8e-5
rho = 7850.0
m_slider = 0.0785
mu_c = 8.9e6
{model}
offset = {offset}
"""


def _rod_file(tmp_path, table: str = "", model: str = 'model = "distributed"', offset: float = 0.0):
    path = tmp_path / "rod.toml"
    path.write_text(ROD.format(model=model, offset=offset) + table)
    return path


def test_rod_file_slider_force_from_bore_and_pressure_is_the_api_design(tmp_path):
    from cranksynth.study.spec import load_rod_file

    ang = [0, 90, 180, 270, 360]
    pressure = [3e5, 1e5, 0.0, 1e5, 3e5]
    table = f"[slider_force]\nbore = 0.02\ncrank_angle_deg = {ang}\npressure = {pressure}\n"
    path = _rod_file(tmp_path, table, offset=0.005)
    d, sc = load_rod_file(str(path))
    area = math.pi * 0.02**2 / 4
    ref, _ = cs.Design.from_physical(L=0.25, r=0.0125, E=210e9, I=1.0666666666666667e-10, A=8e-5, rho=7850.0,
                                     m_slider=0.0785, mu_c=8.9e6, model="distributed", offset=0.005,
                                     slider_force=SliderForce(ang, [area * p for p in pressure]))
    assert d == ref and d.offset == pytest.approx(0.02, rel=1e-14)
    assert d.slider_force.force[0] == pytest.approx(area * 3e5 / sc.force, rel=1e-13)


T5 = "[slider_force]\ncrank_angle_deg = [0, 90, 180, 270, 360]\n"


@pytest.mark.parametrize("table, key", [
    (T5 + "bore = 0.02\npressure = [1e5, 0, 0, 0, 2e5]\n", "slider_force.pressure"),
    (T5 + "force = [1, 2, 3]\n", "slider_force.force"),
    ("[slider_force]\nforce = [1, 2, 3, 4, 1]\ncrank_angle_deg = [0, 90, 270, 180, 360]\n",
     "slider_force.crank_angle_deg"),
    (T5 + "force = [1, nan, 3, 4, 1]\n", "slider_force.force"),
    (T5 + "bore = 0.2\npressure = [3e5, 0, 0, 0, 3e5]\n", "slider_force"),
    (T5 + "force = [1, 2, 3, 4, 1]\narea = 1e-3\n", "slider_force.area"),
])
def test_cli_bad_slider_force_tables_exit_2_with_one_line_naming_the_key(table, key, tmp_path, capsys):
    from cli_run import run

    rc, out, err = run(["orbit", "--physical", _rod_file(tmp_path, table), "--omega", 0.5], capsys)
    assert rc == 2 and err.count("\n") == 1 and f"{key}=" in err and "Traceback" not in err


def test_cli_offset_and_slider_force_without_the_distributed_rod_exit_2(tmp_path, capsys):
    from cli_run import run

    # the dissertation's forms have neither (the default, the exact rod, has both)
    path = _rod_file(tmp_path, model="", offset=0.01)
    rc, _, err = run(["orbit", "--physical", path, "--omega", 0.5, "--variant", "printed"], capsys)
    assert rc == 2 and "offset" in err and "distributed" in err
    path = _rod_file(tmp_path, T5 + "force = [1, 2, 3, 4, 1]\n", model="")
    rc, _, err = run(["orbit", "--physical", path, "--omega", 0.5, "--variant", "printed"], capsys)
    assert rc == 2 and "slider_force" in err and "distributed" in err


def test_tolerance_refuses_a_rod_file_slider_force_rather_than_dropping_it(tmp_path, capsys):
    from cli_run import run

    path = _rod_file(tmp_path, T5 + "force = [1, 2, 3, 4, 1]\n")
    argv = ["tolerance", "--physical", path, "--rpm", 3000, "--tol", "m_slider=2g", "--n", 4]
    rc, out, err = run(argv, capsys)
    assert rc == 2 and err.count("\n") == 1 and "slider_force" in err and "Traceback" not in err


# ---------------------------------------------------------------------------
# the compressor cycle
# ---------------------------------------------------------------------------

def _crank_angle_at_displacement(s: float, xi: float) -> float:
    """Centred slider-crank: the crank angle in (pi, 2 pi) (the compression stroke) at which the
    piston is s (over L) from the outer dead centre, by the law of cosines L^2 = r^2 + Z^2 - 2 r Z cos."""
    Z = 1 + xi - s
    return 2 * math.pi - math.acos((Z * Z + xi * xi - 1) / (2 * xi * Z))


def test_compressor_cycle_events_equal_the_closed_form():
    ps, pd, c, n, xi = 1e5, 4e5, 0.05, 1.3, 0.25
    cyc = slider.compressor_cycle(ps, pd, c, n, xi=xi, bore=0.05)
    # compression ends at V/V_s = (1 + c)(ps/pd)^(1/n); re-expansion at c (pd/ps)^(1/n)
    s_d = 2 * xi * ((1 + c) * (ps / pd) ** (1 / n) - c)
    assert abs(math.radians(cyc.discharge_deg) - _crank_angle_at_displacement(s_d, xi)) < 1e-10
    s_s = 2 * xi * (c * (pd / ps) ** (1 / n) - c)
    assert abs(math.radians(cyc.suction_deg) - (2 * math.pi - _crank_angle_at_displacement(s_s, xi))) < 1e-10
    assert (cyc.outer_deg, cyc.inner_deg) == (0.0, 180.0)
    # the table holds every corner: the spline passes through (p - ambient) A there
    area = math.pi * 0.05**2 / 4
    for ang, p in ((cyc.suction_deg, ps), (cyc.discharge_deg, pd)):
        force = float(cyc.slider_force.value(math.radians(ang)))
        assert force == pytest.approx((p - 101325.0) * area, rel=1e-12)


@pytest.mark.parametrize("offset", [0.0, 0.1])
def test_compressor_cycle_indicated_work_equals_the_polytropic_closed_form(offset):
    """-loop integral of p dV = n/(n - 1) p_s V_s (1 + c - c r^(1/n)) (r^((n-1)/n) - 1), r = p_d/p_s:
    the work of the ideal cycle with clearance, whatever the kinematics (here by quadrature over
    the crank angle with the exact dV/dtheta)."""
    from scipy.integrate import quad

    ps, pd, c, n, xi = 1e5, 5e5, 0.06, 1.25, 0.2
    cyc = slider.compressor_cycle(ps, pd, c, n, xi=xi, offset=offset, area=1e-3)
    st = slider.stroke(xi, offset)

    def dv(th):
        s = offset - xi * math.sin(th)
        return -(-xi * math.sin(th) + s * xi * math.cos(th) / math.sqrt(1 - s * s)) / st

    events = sorted(math.radians(a) for a in (cyc.outer_deg, cyc.suction_deg, cyc.inner_deg,
                                              cyc.discharge_deg))
    work = -quad(lambda th: float(cyc.pressure(th)) * dv(th), 0.0, 2 * math.pi, points=events,
                 epsabs=0, epsrel=1e-13, limit=200)[0]
    r = pd / ps
    closed = n / (n - 1) * ps * (1 + c - c * r ** (1 / n)) * (r ** ((n - 1) / n) - 1)
    assert work == pytest.approx(closed, rel=1e-10)


@pytest.mark.parametrize("kw, key", [
    (dict(discharge=0.9e5), "discharge"),
    (dict(discharge=1e8), "discharge"),             # the clearance gas fills the cylinder: no delivery
    (dict(clearance=0.0), "clearance"),
    (dict(n=0.9), "n"),
    (dict(bore=None), "bore"),
    (dict(area=1e-3), "bore"),
    (dict(offset=0.9), "offset"),
])
def test_compressor_cycle_refuses_bad_inputs(kw, key):
    args = dict(suction=1e5, discharge=4e5, clearance=0.05, n=1.3, xi=0.25, bore=0.05)
    args.update(kw)
    with pytest.raises(ParameterError, match=f"^{key}="):
        slider.compressor_cycle(**args)


def test_design_with_offset_and_force_round_trips_through_json_and_pickle():
    import json
    import pickle

    d = cs.Design(**GOLDEN_DESIGN, offset=0.05, slider_force=_table())
    assert cs.Design(**json.loads(json.dumps(d.as_dict()))) == d
    assert pickle.loads(pickle.dumps(d.model)) is d.model          # processes share the cached model
    assert "offset" not in cs.Design(S=0.5, xi=0.03, mu2=0.02, variant="printed").as_dict()


@pytest.mark.slow
def test_slenderness_check_never_calls_the_simple_rods_enough_for_an_offset_or_a_slider_force():
    """The single-mode and Galerkin rods have neither: the study's comparison must say so whatever
    the numbers (here a small offset and a small force, whose responses barely differ)."""
    from cranksynth.rod.units import NO_UNITS
    from cranksynth.study.slender import distributed_check

    for kw, word in ((dict(offset=0.01), "offset"), (dict(slider_force=_table(0.001)), "slider force")):
        out = distributed_check(cs.Design(**GOLDEN_DESIGN, **kw), None, NO_UNITS, 0.5, (0.3, 0.6))
        assert not out["enough"] and any(word in r for r in out["reasons"])


@pytest.mark.slow
def test_peak_compression_crank_angle_in_the_rigid_limit_is_where_F_over_cos_phi_peaks():
    """peak_stress gives the crank angle of its peaks: for a slow stiff rod with a gas force the
    largest compression is the two-force member's max of F / cos(phi) over the crank angle (found
    here by a bounded scalar maximization of the closed form), to the orbit's sample spacing."""
    from scipy.optimize import minimize_scalar

    si = dict(L=0.25, r=0.05, E=210e9, I=0.020 * 0.004**3 / 12, A=0.020 * 0.004, rho=7850.0, m_slider=0.0785,
              mu_c=8.9e6)
    th = np.radians(ANGLES)
    sf = SliderForce(ANGLES, tuple(100.0 * (1 + np.cos(th)) + 30.0 * np.sin(2 * th)))
    d, sc = cs.Design.from_physical(**si, model="distributed", offset=0.02, slider_force=sf)
    om = 1e-4
    orb = cs.periodic_orbit(d, omega=om, options=cs.CollocationOptions(ntst=48))
    st = cs.peak_stress(orb, sc)

    def compression(t):
        return float(sf.value(t)) / math.cos(math.asin(d.offset - d.xi * math.sin(t)))

    k = int(np.argmax([compression(t) for t in np.linspace(0, 2 * math.pi, 721)]))
    lo, hi = math.radians(k / 2 - 1), math.radians(k / 2 + 1)
    best = minimize_scalar(lambda t: -compression(t), bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-10})
    spacing = math.degrees(om * float(np.max(np.diff(orb.t))))
    assert abs(st.crank_angle_deg(st.compression_t) - math.degrees(best.x) % 360) <= spacing
    assert st.compression_force == pytest.approx(-best.fun, rel=1e-4)
