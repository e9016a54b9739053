"""The reduced exact rod's pin offset, slider force and axial force (docs/exact.md section 6,
docs/slider-force.md).

Fast: the kinematic jet with an offset against the closed forms of the slider crank; the
axial force of the rigid rod (q = 0) against a Newton-Euler force analysis in the ground
frame; a constant end force lowers the linear frequencies as the beam-column's closed form
(Euler load 1/pi^2); the term-by-term equations with a force and an offset against the AD of
the Lagrangian; the rigid limit of peak_stress's compression (F / cos phi); Design,
from_physical and rod files.  Slow: orbits and axial forces against the distributed rod with
the same force and offset as eta -> 0.
"""

import math

import casadi as ca
import numpy as np
import pytest
import sympy as sp

import cranksynth as cs
from cranksynth.errors import ParameterError
from cranksynth.rod import exact as E
from cranksynth.rod.reduced_model import exact_rod, rod
from cranksynth.rod.slider import SliderForce

PI = math.pi
ANGLES = tuple(np.arange(0.0, 361.0, 30.0))


def _table(scale: float = 0.03, second: float = 0.01) -> SliderForce:
    """A smooth test cycle (a compression peak and a second harmonic), dimensionless."""
    th = np.radians(ANGLES)
    return SliderForce(ANGLES, tuple(scale * (1 + np.cos(th)) + second * np.sin(2 * th)))


def _constant(value: float) -> SliderForce:
    return SliderForce((0.0, 90.0, 180.0, 270.0, 360.0), (value,) * 5)


def _ground_kinematics():
    """(theta, xi, e, Omega) -> phi, phi', phi'', Z', Z'' by sympy from sin(phi) = e - xi sin(theta),
    Z = xi cos(theta) + cos(phi), theta = Omega t: an independent derivation of the jet."""
    t, xi, e, om = sp.symbols("t xi e om", real=True)
    phi = -sp.asin(xi * sp.sin(om * t) - e)
    Z = xi * sp.cos(om * t) + sp.cos(phi)
    out = [phi, sp.diff(phi, t), sp.diff(phi, t, 2), sp.diff(Z, t), sp.diff(Z, t, 2)]
    return sp.lambdify((t, xi, e, om), out, "math")


KIN = _ground_kinematics()


# --------------------------------------------------------------------------
# the jet and the rigid rod
# --------------------------------------------------------------------------

@pytest.mark.parametrize("xi, e", [(0.05, 0.1), (0.3, -0.4), (0.2, 0.0)])
def test_offset_jet_is_the_slider_cranks_closed_form(xi, e):
    """tan(phi), 1/cos(phi), phi', phi'', the crank pin's acceleration in the rod's frame
    (alpha, gamma) = -xi Omega^2 (cos, sin)(theta - phi) and Z', Z'' of the jet against sympy's
    derivatives of sin(phi) = e - xi sin(theta), to 1e-12."""
    om = 1.7
    for t in np.linspace(0.0, 2 * PI / om, 7):
        jet = dict(zip(E.JET, np.array(E.kinematics(t, xi, om, e)).ravel(), strict=True))
        phi, phid, phidd, Zd, Zdd = KIN(t, xi, e, om)
        th = om * t
        want = {"T": math.tan(phi), "sec": 1 / math.cos(phi), "phid": phid, "phid1": phidd,
                "alpha": -xi * om**2 * math.cos(th - phi), "gamma": -xi * om**2 * math.sin(th - phi),
                "Zd": Zd, "Zdd": Zdd, "P": 0.0}
        for k, v in want.items():
            assert abs(jet[k] - v) <= 1e-12 * max(1.0, abs(v)), (k, jet[k], v)


def _rigid_axial_force(t, x, S, xi, mu3, mu4, om, e, force):
    """The axial force of the rigid rod by a Newton-Euler force analysis in the ground frame:
    material point s at (1 - s) A + s B, accelerations (1 - s) a_A + s a_B; the slider along the
    guide S Z'' = -n_x(1) - F - 2 mu4 Z'; the moments about A, M_A + M_B + (B - A) x n(1) =
    (B - A) x (a_A / 6 + a_B / 3); n(s) = n(1) - int_s^1 a; N = n . (B - A)."""
    phi, phid, _, Zd, Zdd = KIN(t, xi, e, om)
    th = om * t
    eab = np.array([math.cos(phi), math.sin(phi)])
    aA = -xi * om**2 * np.array([math.cos(th), math.sin(th)])
    aB = np.array([Zdd, 0.0])
    F = 0.0 if force is None else float(force.value(th))
    MA, MB = (2 * mu3 / PI**4) * (om - phid), -(2 * mu3 / PI**4) * phid
    n1x = -S * Zdd - F - 2 * mu4 * Zd
    ab = aA / 6 + aB / 3
    rhs = eab[0] * ab[1] - eab[1] * ab[0] - MA - MB
    n1y = (rhs + eab[1] * n1x) / eab[0]
    n1 = np.array([n1x, n1y])
    x = np.asarray(x)
    n = n1[None, :] - (np.outer((1 - x) ** 2 / 2, aA) + np.outer((1 - x**2) / 2, aB))
    return n @ eab


@pytest.mark.parametrize("xi, e, om", [(0.05, 0.1, 0.8), (0.3, -0.2, 2.5), (0.01, 0.0, 1.0)])
def test_rigid_rod_axial_force_is_the_newton_euler_force_analysis(xi, e, om):
    """At q = q' = q'' = 0 the axial force is the rigid rod's: the slider's inertia, friction
    and gas force and the rod's own inertia, with the bearing moments, from a force analysis
    in the ground frame (sympy kinematics), to 1e-12 of its largest value."""
    S, mu3, mu4 = 0.7, 0.02, 0.03
    force = _table()
    xs = (0.0, 0.2, 0.5, 0.9, 1.0)
    z = np.zeros(3)
    fun = E.axial_force_function(3, xs, e, force)
    for t in np.linspace(0.0, 2 * PI / om, 9):
        got = np.array(fun(t, z, z, z, [S, xi, 0.02, mu3, mu4, om])).ravel()
        want = _rigid_axial_force(t, xs, S, xi, mu3, mu4, om, e, force)
        assert np.max(np.abs(got - want)) <= 1e-12 * max(np.max(np.abs(want)), 1e-3), (got, want)


# --------------------------------------------------------------------------
# the slider force in the equations
# --------------------------------------------------------------------------

@pytest.mark.parametrize("e", [0.0, 0.3])
def test_constant_compression_lowers_the_frequencies_as_the_beam_columns(e):
    """A constant force P on the slider, no crank motion (xi = 0), no damping: the rod is a
    two-force member compressed by P / cos(phi) (cos phi = sqrt(1 - e^2)); the linear
    frequencies about the straight rod are the pinned beam-column's,
    omega_n^2 = n^4 - n^2 pi^2 P / cos(phi), so the first falls as sqrt(1 - P/P_E) with the Euler
    load P_E = 1/pi^2 cos(phi) (closed form); and the axial force is -P / cos(phi) along the rod."""
    N = 3
    n = np.arange(1, N + 1)
    cphi = math.sqrt(1 - e * e)
    for ratio in (0.0, 0.4, 0.9):
        P = ratio * cphi / PI**2
        model = exact_rod(N, e, _constant(P))
        t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2 * N), ca.SX.sym("p", len(E.PARAMETERS))
        jac = ca.Function("j", [t, x, p], [ca.jacobian(model.expression(t, x, p), x)])
        A = np.array(jac(0.7, np.zeros(2 * N), [0.5, 0.0, 0.0, 0.0, 0.0, 1.0]))
        omega = np.sort(np.abs(np.linalg.eigvals(A).imag))[::2]
        np.testing.assert_allclose(omega, np.sqrt(n**4 - n**2 * PI**2 * P / cphi), rtol=1e-12)
        assert omega[0] == pytest.approx(math.sqrt(1 - ratio), rel=1e-12)
        Nx = model.axial_force([0.7], np.zeros((1, 2 * N)), np.zeros((1, 2 * N)),
                               [0.5, 0.0, 0.0, 0.0, 0.0, 1.0], [0.0, 0.5, 1.0])
        np.testing.assert_allclose(Nx, -P / cphi, rtol=1e-12, atol=1e-16)


def test_natural_frequencies_of_the_exact_rod_carry_the_gas_preload():
    """cs.natural_frequencies linearizes the exact rod with its slider force: a constant
    P = 0.5 P_E gives the beam-column's sqrt(n^4 - n^2 pi^2 P) at rest (closed form, xi small:
    the rod angle's 1/cos(phi) is 1 + O(xi^2) at crank angle 0)."""
    P = 0.5 / PI**2
    d = cs.Design(S=0.5, xi=1e-4, mu2=0.0, variant="exact", modes=2, slider_force=_constant(P))
    n = np.arange(1, 3)
    np.testing.assert_allclose(cs.natural_frequencies(d, omega=0.0), np.sqrt(n**4 - n**2 * PI**2 * P),
                               rtol=1e-8)


def test_term_by_term_equations_with_force_and_offset_are_the_lagrangians():
    """The force's potential term and the offset's jet pass through the term-by-term
    assembly as through the AD of the Lagrangian: M and F to 1e-12 at random states."""
    N = 2
    rng = np.random.default_rng(22)
    new, old = E.equations_function(N), E._lagrangian_equations_function(N)
    force = _table(0.05)
    for _ in range(4):
        t = rng.uniform(0, 20)
        p = [rng.uniform(0, 2), rng.uniform(0.01, 0.3), rng.uniform(0, 0.1), rng.uniform(0, 0.05),
             rng.uniform(0, 0.05), rng.uniform(0.1, 5)]
        x = rng.normal(0, 0.1, 2 * N) / np.tile(np.arange(1, N + 1), 2)
        jet = E.kinematics(t, p[1], p[5], rng.uniform(-0.5, 0.5), force)
        assert float(jet[E.JET.index("P")]) == pytest.approx(float(force.value(p[5] * t)), abs=1e-15)
        for a, b in zip(new(jet, x[:N], x[N:], p), old(jet, x[:N], x[N:], p), strict=True):
            a, b = np.array(a), np.array(b)
            assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))


def test_slider_force_is_the_generalized_force_on_the_foreshortening():
    """The force changes only F, by -P dD/dq with D = -delta / cos(phi) the slider's elastic
    displacement along the guide (delta = (1/4) sum n^2 pi^2 q_n^2 + O(q^4)): compared with the
    equations without it, to 1e-12, at small q where the O(q^3) part of dD/dq is below 1e-12."""
    N = 3
    f = E.equations_function(N)
    p = [0.5, 0.2, 0.02, 0.01, 0.01, 1.3]
    q = np.array([1e-5, -4e-6, 2e-6])
    qd = np.array([1e-4, 3e-5, -2e-5])
    n = np.arange(1, N + 1)
    for t in (0.3, 2.1):
        jet0 = np.array(E.kinematics(t, p[1], p[5], 0.1)).ravel()
        jet1 = jet0.copy()
        jet1[E.JET.index("P")] = 0.04
        M0, F0 = (np.array(v) for v in f(jet0, q, qd, p))
        M1, F1 = (np.array(v) for v in f(jet1, q, qd, p))
        sec = jet0[E.JET.index("sec")]
        np.testing.assert_array_equal(M0, M1)
        np.testing.assert_allclose((F1 - F0).ravel(), 0.04 * sec * n**2 * PI**2 * q / 2,
                                   rtol=1e-6, atol=1e-15)


# --------------------------------------------------------------------------
# Design, from_physical, files, stresses
# --------------------------------------------------------------------------

def test_largest_force_of_a_table_with_constant_pieces_is_a_number():
    """A constant table (or a constant piece) has a derivative that vanishes identically; its
    largest force is still the table's (it was NaN, and a constant force beyond the buckling
    load passed the Design's check)."""
    assert _constant(0.02).largest() == (pytest.approx(0.02, abs=1e-17), 0.0)
    with pytest.raises(ParameterError, match=r"slider_force.*static buckling load"):
        cs.Design(S=0.5, xi=0.03, mu2=0.02, eta=0.01, alpha2=3.06, slider_force=_constant(0.2))


def test_design_accepts_offset_and_force_for_the_exact_rod_and_checks_them():
    import json
    import pickle

    d = cs.Design(S=0.5, xi=0.05, mu2=0.02, variant="exact", modes=2, offset=0.1, slider_force=_table())
    assert d.model is exact_rod(2, 0.1, _table()) and d.model.offset == 0.1
    assert d.model.name.startswith("rod-exact-2-offset") and "force" in d.model.name
    assert cs.Design(**json.loads(json.dumps(d.as_dict()))) == d
    assert pickle.loads(pickle.dumps(d.model)) is d.model
    assert exact_rod(3) is rod("exact", 3) and rod("exact", 3).name == "rod-exact-3"
    assert "offset" not in cs.Design(S=0.5, xi=0.05, mu2=0.02, variant="exact").as_dict()
    with pytest.raises(ParameterError, match=r"offset.*1 - xi"):
        cs.Design(S=0.5, xi=0.05, mu2=0.02, variant="exact", offset=0.96)
    with pytest.raises(ParameterError, match=r"slider_force.*static buckling load"):
        cs.Design(S=0.5, xi=0.05, mu2=0.02, variant="exact", slider_force=_constant(1.001 / PI**2))
    # a four-stroke table: orbits of two revolutions (tests/test_exact_cycle.py)
    four = SliderForce((0.0, 180.0, 360.0, 540.0, 720.0), (0.0, 0.01, 0.0, 0.0, 0.0))
    d4 = cs.Design(S=0.5, xi=0.05, mu2=0.02, variant="exact", slider_force=four)
    assert d4.model.forcing_revolutions == 2
    for kw in (dict(variant="printed"), dict(variant="galerkin", modes=2)):
        with pytest.raises(ParameterError, match=r"offset.*exact rod"):
            cs.Design(S=0.5, xi=0.05, mu2=0.02, offset=0.1, **kw)
        with pytest.raises(ParameterError, match=r"slider_force.*exact rod"):
            cs.Design(S=0.5, xi=0.05, mu2=0.02, slider_force=_table(), **kw)


SI = dict(L=0.25, r=0.0125, E=210e9, I=0.020 * 0.004**3 / 12, A=0.020 * 0.004, rho=7850.0, m_slider=0.0785,
          mu_c=8.9e6)


def test_from_physical_exact_rod_takes_offset_in_metres_and_force_in_newtons():
    th = np.radians(ANGLES)
    sf = SliderForce(ANGLES, tuple(300.0 * (1 + np.cos(th))))
    d, sc = cs.Design.from_physical(**SI, variant="exact", modes=2, offset=0.01, slider_force=sf)
    unit = sc.rho * sc.A * sc.length**2 * sc.omega_1t**2          # rho A L^2 omega_1t^2 [N]
    assert d.variant == "exact" and d.offset == pytest.approx(0.04, rel=1e-15)
    np.testing.assert_allclose(d.slider_force.force, np.array(sf.force) / unit, rtol=1e-15)
    assert unit / PI**2 == pytest.approx(sc.euler_load, rel=1e-12)
    big = SliderForce(ANGLES, tuple(0.6 * sc.euler_load * (1 + np.cos(th))))
    with pytest.raises(ParameterError, match=r"slider_force.*N, the rod's static buckling load"):
        cs.Design.from_physical(**SI, variant="exact", slider_force=big)
    with pytest.raises(ParameterError, match=r"offset.*exact"):
        cs.Design.from_physical(**SI, variant="printed", offset=0.01)


def test_rod_file_with_the_exact_rod_takes_offset_and_slider_force(tmp_path, capsys):
    """A rod file with variant = "exact", offset and [slider_force] gives the API's design; the
    printed variant refuses both (exit 2, one line naming the key)."""
    from cli_run import run

    from cranksynth.study.spec import load_rod_file

    body = "\n".join(f"{k} = {v!r}" for k, v in SI.items())
    table = ("[slider_force]\ncrank_angle_deg = [0, 90, 180, 270, 360]\n"
             "force = [600.0, 300.0, 0.0, 300.0, 600.0]\n")
    path = tmp_path / "rod.toml"
    path.write_text(f'variant = "exact"\nmodes = 2\noffset = 0.01\n{body}\n{table}')
    d, _ = load_rod_file(str(path))
    sf = SliderForce((0, 90, 180, 270, 360), (600.0, 300.0, 0.0, 300.0, 600.0))
    want, _ = cs.Design.from_physical(**SI, variant="exact", modes=2, offset=0.01, slider_force=sf)
    assert d == want
    bad = tmp_path / "bad.toml"
    bad.write_text(f'variant = "printed"\n{body}\n{table}')
    rc, _, err = run(["orbit", "--physical", str(bad), "--omega", 0.5], capsys)
    assert rc == 2 and err.count("\n") == 1 and "slider_force" in err and "exact" in err
    bad.write_text(f'variant = "printed"\noffset = 0.01\n{body}\n')
    rc, _, err = run(["orbit", "--physical", str(bad), "--omega", 0.5], capsys)
    assert rc == 2 and err.count("\n") == 1 and "offset" in err


@pytest.mark.slow
def test_peak_compression_of_a_slow_stiff_exact_rod_is_the_rigid_rods_force_analysis():
    """peak_stress takes the exact rod's axial force: for a slow stiff rod (Omega = 1e-2,
    max|v| = 1.4e-5) with a gas force and an offset the largest compression is the rigid rod's
    (the ground-frame force analysis above, on the orbit's samples and positions) to 1e-6: the
    two-force member's F / cos(phi) less the inertia load (-1.8e-3 of it here), and the
    axial stress is part of the combined stress."""
    th = np.radians(ANGLES)
    sf = SliderForce(ANGLES, tuple(100.0 * (1 + np.cos(th)) + 30.0 * np.sin(2 * th)))
    si = {**SI, "r": 0.05}
    d, sc = cs.Design.from_physical(**si, variant="exact", offset=0.02, slider_force=sf)
    om = 1e-2
    orb = cs.periodic_orbit(d, omega=om, options=cs.CollocationOptions(ntst=48))
    st = cs.peak_stress(orb, sc)
    xs = np.linspace(0.0, 1.0, 4 * 41 + 1)
    rigid = np.array([_rigid_axial_force(t, xs, d.S, d.xi, d.mu3, d.mu4, om, d.offset, d.slider_force)
                      for t in orb.t]) * sc.force
    assert st.compression_force == pytest.approx(-rigid.min(), rel=1e-6)
    two_force = max(float(sf.value(om * t)) / math.cos(math.asin(d.offset - d.xi * math.sin(om * t)))
                    for t in orb.t)
    assert 1e-3 < 1 - st.compression_force / two_force < 3e-3
    assert st.combined > st.bending
    assert st.euler_ratio == pytest.approx(-rigid.min() / sc.euler_load, rel=1e-6)


# --------------------------------------------------------------------------
# against the distributed rod as eta -> 0 (slow)
# --------------------------------------------------------------------------

#: (S, xi, mu2, mu3, mu4, offset, force scale, Omega)
LOADED = [(0.5, 0.05, 0.03, 0.01, 0.01, 0.1, 0.01, 0.5)]


@pytest.mark.slow
@pytest.mark.parametrize("point", LOADED)
def test_exact_rod_with_force_and_offset_is_the_distributed_rods_eta_to_zero_limit(point):
    """The same slider force and offset on the distributed rod at eta = 0.0025 and 0.00125,
    extrapolated in eta^2: max|v| and harmonics 1-2 of the exact rod (N = 3) within 0.5 %
    (a harmonic below 1 % of max|v| to 0.5 % of max|v|, as docs/exact.md section 4), h3 within
    1 %, and its
    axial force N(x, t) at 7 points along the rod and 64 times within the tolerance of
    docs/exact.md section 6 of the largest |N|."""
    from test_exact import chord_distance_orbit

    S, xi, mu2, mu3, mu4, e, scale, om = point
    rod = dict(S=S, xi=xi, mu2=mu2, mu3=mu3, mu4=mu4, offset=e, slider_force=_table(scale))
    xs = (0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0)
    ts = np.arange(64) * (2 * PI / om) / 64
    ref, axial = {}, {}
    for eta in (0.0025, 0.00125):
        # two modes' degree (12): at the default degree (10) the distributed rod's axial strain at
        # the pins does not converge as eta -> 0 (1.6 % of max|N| off at x = 0, eta = 0.000625)
        d = cs.Design(**rod, eta=eta, alpha2=3.1, modes=2)
        ref[eta] = chord_distance_orbit(d, om)
        axial[eta] = cs.stress.axial_force(cs.periodic_orbit(d, omega=om), xs, ts)
    limit = ref[0.00125] + (ref[0.00125] - ref[0.0025]) / 3
    N_limit = axial[0.00125] + (axial[0.00125] - axial[0.0025]) / 3
    d = cs.Design(**rod, variant="exact", modes=3)
    o = cs.periodic_orbit(d, omega=om)
    mine = np.array([o.amplitude] + [o.harmonic(k) for k in (1, 2, 3)])
    rel = np.abs(mine / limit - 1)
    small = limit < 0.01 * limit[0]
    rel[small] = np.abs(mine - limit)[small] / limit[0]
    err = np.abs(cs.stress.axial_force(o, xs, ts) - N_limit).max(axis=0) / np.abs(N_limit).max()
    print("max|v|, h1..h3:", mine, limit, rel, "axial force:", err)
    # h3 (3 % of max|v| here) to 1 %: measured 0.78 %, as at xi = 0.08 without a load (docs/exact.md 4)
    assert np.all(rel < (0.005, 0.005, 0.005, 0.01)), (mine, limit, rel)
    assert np.all(err < AXIAL_TOLERANCE), err


#: The axial force's tolerance against the distributed rod's limit, of its largest |N|: measured
#: 2.3e-4 at the pins, 2.9e-5 at mid-span (docs/exact.md section 6).
AXIAL_TOLERANCE = 1e-3


@pytest.mark.slow
def test_report_of_an_exact_compressor_rod_gives_buckling_ratio_and_crank_angles_of_peak_stress():
    """examples/compressor_gas_rod.toml with the exact rod (variant = "exact" instead of the
    distributed model) through the report's design, operating and verdict sections: the
    buckling load is the Euler load, the buckling ratio and every peak's crank angle those of
    peak_stress at the operating speed, and the largest compression lies between the gas force
    less the rigid bodies' largest pull and the gas force over cos(phi) (a physical bound)."""
    from test_slider_report import EXAMPLE, operating_sections

    from cranksynth.study import load_study_file

    raw, _ = load_study_file(str(EXAMPLE))
    rod_si = {k: v for k, v in raw["rod"].items() if k != "model"}
    run = operating_sections({**raw, "rod": rod_si, "variant": "exact"})
    design, scales = run.design, run.scales
    assert design.variant == "exact" and design.slider_force is not None
    st_data = run.data["operating"]["stress"]
    assert run.data["verdict"]["stress"] == st_data
    w = scales.omega_from_rpm(2400.0)
    st = cs.peak_stress(cs.periodic_orbit(design, w), scales)
    assert st_data["buckling_load"] == pytest.approx(scales.euler_load, rel=1e-12)
    assert st_data["buckling_ratio"] == pytest.approx(st.compression_force / scales.euler_load, rel=1e-9)
    for peak in ("bending", "combined", "compression"):
        assert st_data[f"{peak}_crank_deg"] == pytest.approx(st.crank_angle_deg(getattr(st, f"{peak}_t")),
                                                             abs=1e-9), peak
    w_si = 2400.0 * 2 * math.pi / 60
    masses = rod_si["m_slider"] + rod_si["rho"] * rod_si["A"] * rod_si["L"]
    pull = masses * rod_si["r"] * w_si**2 * (1 + design.xi)
    gas = st_data["gas_force_max"]
    assert gas - pull < st.compression_force < gas / math.sqrt(1 - design.xi**2)
    assert st_data["axial_compression_mpa"] > 0 and st_data["combined_mpa"] > st_data["bending_mpa"]
    assert "offset" not in run.data["design"]["dimensionless"]           # the example has none
    off = operating_sections({**raw, "rod": {**rod_si, "offset": 0.002}, "variant": "exact"})
    assert off.data["design"]["dimensionless"]["offset"] == pytest.approx(0.008, rel=1e-12)
