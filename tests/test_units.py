"""The rod's SI units (cranksynth.rod.units): one RodUnits from Design.from_physical.

The conversions are checked against the closed forms of docs/model.md computed here from
the SI inputs (omega_1t = pi^2/L^2 sqrt(E I / (rho A))), the tolerance study's SI scales
against central differences of from_physical itself, and the deprecated names against
what they name.
"""

import math
import warnings

import pytest

import cranksynth as cs
from cranksynth.analysis.sweep import tolerance as T
from cranksynth.errors import ParameterError
from cranksynth.rod import params
from cranksynth.rod.units import NO_UNITS, RodUnits, units_of
from cranksynth.study import serialize

ROD = dict(L=0.5, r=0.005, E=210e9, I=0.020 * 0.004**3 / 12, A=0.020 * 0.004, rho=7850.0,
           m_slider=0.157, mu_c=3.56e7, mu_b=1e-4, mu_s=0.5)
W1 = math.pi**2 / ROD["L"] ** 2 * math.sqrt(ROD["E"] * ROD["I"] / (ROD["rho"] * ROD["A"]))


def test_from_physical_gives_the_units_with_the_si_rod_and_its_conversions():
    d, u = cs.Design.from_physical(**ROD, allowable=2e8)
    assert isinstance(u, cs.RodUnits)
    assert u.omega_1t == pytest.approx(W1, rel=1e-14) and u.time == 1.0 / u.omega_1t
    assert u.si == {k: float(ROD.get(k, 0.0)) for k in params.PHYSICAL_FIELDS[:10]}
    assert list(u.si) == list(params.PHYSICAL_FIELDS[:10]) and u.section is None and not u.distributed
    assert u.c == pytest.approx(0.002, rel=1e-14) and u.allowable == 2e8
    rpm = 60.0 * W1 / (2.0 * math.pi)
    assert u.rpm(0.5) == pytest.approx(0.5 * rpm, rel=1e-14) == u.rpm_from_omega(0.5)
    assert u.rpm_width(-0.1) == pytest.approx(-0.1 * rpm, rel=1e-14)
    assert u.rpm_per_omega == pytest.approx(rpm, rel=1e-14)
    assert u.mm(0.01) == pytest.approx(5.0, rel=1e-14) and u.mm_per_v == 500.0
    # the JSON forms: None for what has no value
    assert [u.rpm(x) for x in (None, math.nan, 0.0, -1.0)] == [None] * 4
    assert u.mm(None) is None and u.mm(math.inf) is None and u.rpm_width(math.nan) is None
    with pytest.raises(ParameterError, match="omega"):
        u.rpm_from_omega(0.0)
    # the inverse of from_physical
    back = u.physical(d)
    assert {k: back[k] for k in u.si} == pytest.approx(u.si, rel=1e-12)


def test_the_distributed_rod_s_units_carry_its_resolved_section():
    _, u = cs.Design.from_physical(**ROD, model="distributed", G=79e9)
    assert u.distributed
    assert u.section == params.distributed_section(ROD["E"], ROD["I"], ROD["rho"], G=79e9)


def test_the_tolerance_study_s_rod_is_from_physical_s_units():
    design, u = T.physical_rod({**ROD, "c": 0.0025, "variant": "printed"})
    ref_d, ref_u = cs.Design.from_physical(**ROD, c=0.0025, variant="printed")
    assert design == ref_d and u == ref_u and u.c == 0.0025
    assert u.as_dict()["si"] == u.si and u.as_dict()["rpm_per_omega"] == u.rpm_per_omega


@pytest.mark.parametrize(("name", "parameter"), [("m_slider", "S"), ("r", "xi"), ("mu_c", "mu2"),
                                                 ("mu_b", "mu3"), ("mu_s", "mu4"), ("G", "alpha2"),
                                                 ("J", "alpha3")])
def test_an_si_tolerance_s_scale_is_the_derivative_of_from_physical(name, parameter):
    _, u = cs.Design.from_physical(**ROD, model="distributed")
    x = u.si_value(name)
    h = 1e-4 * x

    def p(v):
        # the section's nu and k' held, as a sample's design holds them (tolerance.sampler)
        si = {**ROD, **({name: v} if name in ROD else {})}
        sec = {**u.section, **({name: v} if name in u.section else {})}
        return cs.Design.from_physical(**si, model="distributed", **sec)[0].value(parameter)

    # central differences: exact for the linear ones, O(h^2) = 1e-8 relative for alpha2(G)
    assert u.scale(name) == pytest.approx((p(x + h) - p(x - h)) / (2 * h), rel=1e-7)


def test_units_without_their_si_rod_or_section_say_what_is_missing():
    u = RodUnits(omega_1t=100.0, length=0.5)
    assert u.rpm(1.0) == pytest.approx(3000.0 / math.pi, rel=1e-14) and u.si is None
    with pytest.raises(ParameterError, match="RodUnits with E, I, A, rho and c"):
        _ = u.euler_load
    with pytest.raises(ParameterError, match="units"):
        u.scale("m_slider")
    _, full = cs.Design.from_physical(**ROD)
    with pytest.raises(ParameterError, match="name"):
        full.scale("L")


def test_a_dimensionless_study_converts_to_none():
    assert units_of(None) is NO_UNITS and NO_UNITS.si is None
    assert (NO_UNITS.rpm(1.0), NO_UNITS.mm(0.1), NO_UNITS.rpm_width(0.1)) == (None, None, None)
    _, u = cs.Design.from_physical(**ROD)
    assert units_of(u) is u
    with pytest.raises(ParameterError, match="units"):
        units_of({"omega_1t": 1.0})


def test_the_si_keys_are_one_list():
    assert params.PHYSICAL_ROD_KEYS == (*params.ROD_KEYS, "variant", "modes")
    assert params.ROD_KEYS == (*params.PHYSICAL_FIELDS, *params.PHYSICAL_DISTRIBUTED)


@pytest.mark.parametrize(("owner", "name", "new", "text"), [
    (cs, "Scales", RodUnits, "cranksynth.RodUnits"),
    (params, "Scales", RodUnits, "cranksynth.rod.units.RodUnits"),
    (serialize, "Units", units_of, "cranksynth.rod.units.units_of"),
    (cs.study, "Units", units_of, "cranksynth.rod.units.units_of"),
    (T, "ROD_KEYS", params.PHYSICAL_ROD_KEYS, "cranksynth.rod.params.PHYSICAL_ROD_KEYS")])
def test_the_old_names_warn_and_are_the_new_ones(owner, name, new, text):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        old = getattr(owner, name)
    assert old is new
    assert [(w.category, str(w.message), w.filename) for w in caught] == [
        (DeprecationWarning, f"{owner.__name__}.{name} is deprecated; use {text}", __file__)]


def test_the_old_physical_builds_the_tolerance_study_s_units():
    _, u = T.physical_rod(ROD)
    with pytest.warns(DeprecationWarning, match="Physical is deprecated"):
        old = T.Physical(u.si, u.c, u.omega_1t, u.section)
    assert old == u and old.stress_scales() == u.stress_scales()


def test_a_physical_distributed_rod_with_a_pin_offset_keeps_it_in_its_samples():
    design, u = T.physical_rod({**ROD, "model": "distributed", "offset": 0.01})
    assert design.offset == pytest.approx(0.02, rel=1e-14)
    d = T.sample_design(u, design, {"m_slider": 0.158})
    ref, _ = cs.Design.from_physical(**{**ROD, "m_slider": 0.158}, model="distributed", offset=0.01)
    assert d == ref
