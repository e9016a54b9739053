"""Design validation and the physical -> dimensionless conversion."""

import math

import pytest

import cranksynth as cs


def test_defaults_and_vector():
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02)
    # the default model is the reduced exact rod with the module's default mode count
    assert (d.mu3, d.mu4, d.variant, d.modes) == (0.0, 0.0, "exact", cs.params.DEFAULT_MODES)
    assert d.model is cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact", modes=3).model
    assert d.model.modes == 3 and d.model.n == 6
    assert d.vector(1.5).tolist() == [0.5, 0.01, 0.02, 0.0, 0.0, 1.5]


@pytest.mark.parametrize("modes", [1, 2, 5, 8])
def test_modes_without_a_variant_select_the_exact_rod(modes):
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, modes=modes)
    assert (d.variant, d.modes, d.model.variant, d.model.modes) == ("exact", modes, "exact", modes)


def test_the_dissertations_forms_are_explicit():
    for variant in ("printed", "consistent"):
        d = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant=variant)
        assert (d.variant, d.modes) == (variant, 1)
    assert cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="galerkin").modes == 1
    assert cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="galerkin", modes=12).modes == 12
    assert cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact").modes == cs.params.DEFAULT_MODES
    # Table 6.1's cases name the dissertation's computations: its printed equation
    assert cs.case(5).variant == "printed" and cs.case(5, variant="exact").modes == 3


@pytest.mark.parametrize("kw,allowed", [
    ({"modes": 9}, "1..8"), ({"modes": 0}, "1..8"), ({"modes": 2.5}, "1..8"), ({"modes": "3"}, "1..8"),
    ({"variant": "exact", "modes": 9}, "1..8"), ({"variant": "galerkin", "modes": 13}, "1..12"),
    ({"variant": "printed", "modes": 3}, "'galerkin' or 'exact'"),
])
def test_bad_modes_name_the_field_and_its_choices(kw, allowed):
    with pytest.raises(cs.ParameterError) as exc:
        cs.Design(S=0.5, xi=0.01, mu2=0.02, **kw)
    assert exc.value.name == ("variant" if kw.get("variant") == "printed" else "modes")
    assert allowed in exc.value.allowed and "\n" not in str(exc.value)
    if "variant" not in kw:
        # modes alone selects the exact rod: the message says so and where 9..12 modes are
        assert "exact rod" in str(exc.value) and "galerkin" in str(exc.value)


@pytest.mark.parametrize("field,value", [
    ("xi", 0.0), ("xi", 1.0), ("xi", 1.5), ("xi", -0.1), ("xi", float("nan")),
    ("S", -1.0), ("S", float("inf")), ("mu2", -0.01), ("mu3", -1e-9), ("mu4", float("nan")),
    ("mu2", "abc"),
])
def test_invalid_design_names_parameter(field, value):
    kw = dict(S=0.5, xi=0.01, mu2=0.02)
    kw[field] = value
    with pytest.raises(cs.ParameterError) as exc:
        cs.Design(**kw)
    assert exc.value.name == field
    assert field in str(exc.value)


def test_xi_message_says_why():
    with pytest.raises(cs.ParameterError, match="cannot complete a turn"):
        cs.Design(S=0.5, xi=1.2, mu2=0.02)


def test_unknown_variant():
    with pytest.raises(cs.ParameterError) as exc:
        cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exakt")
    assert exc.value.name == "variant"
    for name in ("printed", "consistent", "galerkin", "exact", "distributed"):
        assert repr(name) in exc.value.allowed


def test_replace_revalidates():
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed")
    assert d.replace(S=1.0).S == 1.0
    with pytest.raises(cs.ParameterError):
        d.replace(xi=2.0)


def test_from_physical_against_hand_computation():
    # Section 2.4: omega_1t^2 = E I pi^4 / (rho A L^4), S = m/(rho A L), ...
    L, r, E, rho = 0.25, 0.0125, 210e9, 7850.0
    b, h = 0.02, 0.004
    I, A = b * h**3 / 12, b * h
    mu_c, mu_b, mu_s, m = 8.9e6, 1e-4, 0.5, 0.0785
    d, sc = cs.Design.from_physical(L=L, r=r, E=E, I=I, A=A, rho=rho, m_slider=m,
                                    mu_c=mu_c, mu_b=mu_b, mu_s=mu_s)
    w = math.pi**2 / L**2 * math.sqrt(E / rho) * h / math.sqrt(12.0)  # rectangular section
    assert (d.variant, d.modes) == ("exact", cs.params.DEFAULT_MODES)   # the default rod
    assert sc.omega_1t == pytest.approx(w, rel=1e-13)
    assert d.xi == pytest.approx(0.05, rel=1e-14)
    assert d.S == pytest.approx(m / (rho * A * L), rel=1e-14)
    assert d.mu2 == pytest.approx(mu_c * w / (2 * E), rel=1e-14)
    assert d.mu3 == pytest.approx(mu_b * math.pi**4 / (2 * rho * A * L**3 * w), rel=1e-14)
    assert d.mu4 == pytest.approx(mu_s / (2 * rho * A * L * w), rel=1e-14)
    rpm = 4500.0
    assert sc.omega_from_rpm(rpm) == pytest.approx(2 * math.pi * rpm / 60 / w, rel=1e-14)
    assert sc.rpm_from_omega(sc.omega_from_rpm(rpm)) == pytest.approx(rpm, rel=1e-14)


@pytest.mark.parametrize("field,value", [
    ("L", 0.0), ("r", -0.01), ("E", float("nan")), ("I", 0.0), ("A", -1.0),
    ("rho", float("inf")), ("m_slider", -0.1), ("mu_c", -1.0), ("r", 0.3),
])
def test_from_physical_invalid(field, value):
    kw = dict(L=0.25, r=0.0125, E=210e9, I=1e-10, A=8e-5, rho=7850.0, m_slider=0.08)
    kw[field] = value
    with pytest.raises(cs.ParameterError) as exc:
        cs.Design.from_physical(**kw)
    assert exc.value.name == field


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_omega_validated_where_passed(bad):
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed")
    with pytest.raises(cs.ParameterError) as exc:
        cs.simulate(d, omega=bad, t_end=10.0)
    assert exc.value.name == "omega"
