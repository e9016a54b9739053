"""The physical (SI) tolerance study of the chapter-2 distributed rod.

Independent references: each sample's design rebuilt here by ``Design.from_physical`` from the
sample's drawn SI values, its stresses by a direct ``peak_stress`` call on that design's orbit,
the violation count from those direct stresses, the exact bending-stress gradient against
central differences (of the collocation polynomial at the peak, and with CRANKSYNTH_FULL=1 of
``peak_stress`` itself), and the command line against the API.

The study runs on the shipped 58-state rod (a physical rod's design is ``Design.from_physical``'s,
whose model is the shipped discretization): about 0.4 s a sample and 1.5 s for the nominal's exact
gradients on a quiet machine, so the module's one API study has two samples and the response group only; the
command line's run resumes its log (computing the nominal again, not the samples) and is a
CRANKSYNTH_FULL=1 test.
"""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
from cli_run import run
from rods import DEFAULT_ROD_TOML

import cranksynth as cs
from cranksynth.analysis.sweep import quantities as Q
from cranksynth.analysis.sweep.stats import wilson_interval
from cranksynth.errors import ParameterError

SECTION = {"model": "distributed", "G": 79e9, "shear_coefficient": 0.88}
ROD_TOML = DEFAULT_ROD_TOML + 'model = "distributed"\nG = 79e9\nshear_coefficient = 0.88\n'
ROD = tomllib.loads(ROD_TOML)
PLAIN = tomllib.loads(DEFAULT_ROD_TOML)
TOLS = {"m_slider": "2g", "G": "5%"}
LIMIT = "stress_MPa<=124.606"


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    return tmp_path_factory.mktemp("dtol") / "tol.jsonl"


@pytest.fixture(scope="module")
def study(log):
    return cs.tolerance_study(ROD, TOLS, n=2, rpm=3000, quantities=["response"], limits=[LIMIT],
                              executor="serial", progress=False, out=log)


def test_each_sample_is_from_physical_of_its_draws_and_its_stress_is_peak_stress(study):
    st = study
    m, G = st.sampled("m_slider"), st.sampled("G")
    assert np.all(np.abs(m - 0.157) <= 2e-3) and np.all(np.abs(G / 79e9 - 1) <= 0.05)
    assert np.ptp(m) > 0 and np.ptp(G) > 0
    assert st.physical.distributed and not st.failures
    nominal, sc = cs.Design.from_physical(**{**PLAIN, "model": "distributed", "G": 79e9,
                                             "shear_coefficient": 0.88})
    assert st.design == nominal
    omega = st.operating["omega"]
    assert omega == pytest.approx(sc.omega_from_rpm(3000.0), rel=1e-14)
    direct = []
    for i in range(st.n):
        d, sc_i = cs.Design.from_physical(**{**PLAIN, "m_slider": float(m[i])}, model="distributed",
                                          G=float(G[i]), shear_coefficient=0.88)
        # the sampled section: alpha2 = E / (k' G) at the drawn G, eta and alpha3 unchanged
        assert d.alpha2 == pytest.approx(210e9 / (0.88 * G[i]), rel=1e-15) and d.eta == nominal.eta
        assert st.samples.designs[i] == d
        ps = cs.peak_stress(cs.periodic_orbit(d, omega), sc_i)
        assert st.samples.array("peak_bending")[i] == ps.bending           # bit for bit
        assert st.samples.array("peak_combined")[i] == ps.combined
        assert st.values("stress_MPa")[i] == pytest.approx(ps.bending / 1e6, rel=1e-15)
        assert st.values("combined_MPa")[i] == pytest.approx(ps.combined / 1e6, rel=1e-15)
        direct.append(ps.bending / 1e6)
    # the limit's violations are the direct stresses above it, with their Wilson interval
    p = st.probability(LIMIT)
    k = sum(s > 124.606 for s in direct)
    assert p["violations"] == k and p["n"] == 2 and (p["lo"], p["hi"]) == wilson_interval(k, 2)
    # influence through the section: d stress / dG = d stress / d alpha2 * d alpha2 / dG,
    # d alpha2 / dG = -E / (k' G^2)
    g = st.gradient("stress_MPa")
    assert g["G"] == pytest.approx(st.gradients["peak_bending"]["alpha2"] * 1e-6
                                   * (-210e9 / (0.88 * 79e9**2)), rel=1e-12)
    assert st.influence("combined_MPa") is None
    assert {r["tolerance"] for r in st.influence("stress_MPa")} == {"m_slider", "G"}


def test_cli_tolerance_of_a_distributed_rod_file_prints_the_apis_numbers(study, log, tmp_path, capsys,
                                                                        full):
    """The command on the rod file, resuming the API study's log: it recomputes the nominal (its
    exact gradients) and takes both samples from the log (the same rod, tolerances, seed and
    task), and every line it prints after the first is the API's.  CRANKSYNTH_FULL=1 only (about
    7 s on a quiet machine); without it the command's distributed rod file is exercised by the
    bad-input tests below (a G tolerance out of range is only reached for the distributed rod)."""
    if not full:
        pytest.skip("CRANKSYNTH_FULL=1: the nominal's exact gradients again")
    path = tmp_path / "rod_d.toml"
    path.write_text(ROD_TOML)
    out_json = tmp_path / "tol.json"
    rc, out, err = run(["tolerance", "--physical", path, "--rpm", 3000, "--tol", "m_slider=2g",
                        "--tol", "G=5%", "--n", 2, "--quantities", "response", "--limit", LIMIT,
                        "--serial", "--json", out_json, "--out", log], capsys)
    assert rc == 0, err
    lines = out.splitlines()
    assert "(2 resumed;" in lines[0], lines[0]
    # every line after the first (which has the run's time) is the API study's
    want = study.summary_lines()
    assert lines[1:len(want)] == want[1:]
    assert any(line.lstrip().startswith("stress_MPa") and "MPa" in line for line in lines)
    data = json.loads(out_json.read_text())
    api = study.as_dict()
    for q, qa in zip(data["quantities"], api["quantities"], strict=True):
        assert q["name"] == qa["name"]
        assert q["nominal"] == qa["nominal"] and q["stats"]["mean"] == qa["stats"]["mean"], q["name"]
    assert data["physical"]["distributed"] is True and data["physical"]["section"]["G"] == 79e9
    assert data["limits"][0]["violations"] == api["limits"][0]["violations"]


def test_a_sample_design_is_from_physical_at_its_si_values_then_its_dimensionless_ones():
    """A study may mix SI tolerances with dimensionless ones (eta itself): the sample is the rod
    at the SI values with the dimensionless values set on it."""
    from cranksynth.analysis.sweep.tolerance import physical_rod, sample_design

    design, phys = physical_rod(ROD)
    d = sample_design(phys, design, {"m_slider": 0.158, "G": 75e9, "J": 9e-7, "eta": 0.003})
    ref, _ = cs.Design.from_physical(**{**PLAIN, "m_slider": 0.158}, model="distributed", G=75e9,
                                     shear_coefficient=0.88, J=9e-7)
    assert d == ref.replace(eta=0.003)
    assert d.alpha3 == pytest.approx(9e-7 / (7850.0 * PLAIN["I"]), rel=1e-15)
    assert phys.section == {"G": 79e9, "nu": 210e9 / (2 * 79e9) - 1, "shear_coefficient": 0.88,
                            "J": 7850.0 * PLAIN["I"]}


def test_on_worker_processes_the_samples_are_the_serial_ones(study, full):
    """The same study on two local worker processes (the model and the stress section travel to
    them): the samples' numbers bit for bit.  CRANKSYNTH_FULL=1 only (the nominal again)."""
    if not full:
        pytest.skip("CRANKSYNTH_FULL=1: the nominal's exact gradients again")
    st = cs.tolerance_study(ROD, TOLS, n=2, rpm=3000, quantities=["response"], limits=[LIMIT],
                            workers=2, progress=False)
    assert st.samples.provenance["workers"] == 2
    for key in ("peak_bending", "peak_combined", "amplitude", "spectral_radius"):
        assert st.samples.array(key).tolist() == study.samples.array(key).tolist(), key


def _peak_case():
    """The SI section, parameters, degree-8 rod, speed and orbit of the bending-gradient tests."""
    sc = dict(omega_1t=100.0, length=0.5, E=210e9, I=1.0e-10, A=8e-5, rho=7850.0, c=0.002)
    base = dict(S=0.5, xi=0.01, mu2=0.02, mu3=0.0, mu4=0.0, eta=0.01, alpha2=3.1, alpha3=1.0)
    model = cs.models.distributed_rod(1, degree=8)
    om = 1.33
    return sc, base, model, om, cs.periodic_orbit(model.at(**base), om)


def test_the_bending_gradient_is_the_envelope_derivative_at_the_peak():
    """bending_gradient against central differences of E c |W(x*; p) @ x(t*; p)| / L at the
    nominal peak (x*, t*): the envelope theorem's derivative (measured 7e-10 relative for S,
    5e-6 for mu2, the rest between) on the 46-state degree-8 rod, including the curvature
    weights' own dependence on eta and alpha2."""
    sc, base, model, om, orb = _peak_case()
    r = Q.response_stress(orb, sc)
    x, t = r["peak_bending_x"], r["peak_bending_t"]
    g = Q.bending_gradient(orb, sc, x, t)
    k = sc["E"] * sc["c"] / sc["length"]
    assert abs(r["peak_bending"] / (k * abs(cs.stress.curvature(orb, [x], [t])[0, 0])) - 1) < 1e-6
    names = list(model.parameter_names)
    for name, h in (("S", 1e-4), ("mu2", 1e-4), ("eta", 1e-6), ("alpha2", 1e-3)):
        f = []
        for sgn in (1.0, -1.0):
            o = cs.periodic_orbit(model.at(**{**base, name: base[name] + sgn * h}), om)
            f.append(k * abs(cs.stress.curvature(o, [x], [t])[0, 0]))
        fd = (f[0] - f[1]) / (2 * h)
        assert abs(g[names.index(name)] / fd - 1) < 2e-5, (name, g[names.index(name)], fd)


def test_the_bending_gradient_against_central_differences_of_peak_stress(full):
    """The same gradient against peak_stress itself (the refined extreme over span and period):
    within 1e-4 (measured 6.7e-5 for mu2, 5e-6 and below for S, eta, alpha2: the collocation
    polynomial's sensitivity against the re-integrated extreme's, as amplitude_gradient's).
    CRANKSYNTH_FULL=1 only: eight peak_stress calls, about 15 s."""
    if not full:
        pytest.skip("CRANKSYNTH_FULL=1: eight peak_stress calls")
    sc, base, model, om, orb = _peak_case()
    r = Q.response_stress(orb, sc)
    g = Q.bending_gradient(orb, sc, r["peak_bending_x"], r["peak_bending_t"])
    names = list(model.parameter_names)
    for name, h in (("S", 1e-4), ("mu2", 1e-4), ("eta", 1e-6), ("alpha2", 1e-3)):
        f = [Q.response_stress(cs.periodic_orbit(model.at(**{**base, name: base[name] + s * h}), om),
                               sc)["peak_bending"] for s in (1.0, -1.0)]
        fd = (f[0] - f[1]) / (2 * h)
        assert abs(g[names.index(name)] / fd - 1) < 1e-4, (name, g[names.index(name)], fd)


# ---------------------------------------------------------------------------
# bad input: one line naming the field, before anything is computed
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("rod, tols, field", [
    ({**PLAIN, "nu": 0.3}, {"m_slider": "2g"}, "nu"),                  # a section key without the model
    ({**PLAIN, "G": 80e9}, {"m_slider": "2g"}, "G"),
    ({**PLAIN, "model": "timoshenko"}, {"m_slider": "2g"}, "model"),
    ({**ROD, "shear_coefficient": 1.5}, {"m_slider": "2g"}, "shear_coefficient"),
    (PLAIN, {"G": "5%"}, "G"),                                          # G is the distributed rod's
    (ROD, {"G": "100%"}, "tolerance of G"),                             # G - tol = 0: alpha2 infinite
    (ROD, {"J": -1e-8}, "tolerance of J"),
    (ROD, {"J": "5kg"}, "tolerance of J"),
    (ROD, {"G": "2GPa", "shear_coefficient": 0.01}, "shear_coefficient"),
])
def test_bad_input_is_one_parameter_error_naming_the_field(rod, tols, field):
    with pytest.raises(ParameterError) as exc:
        cs.tolerance_study(rod, tols, n=2, rpm=3000, quantities=["response"], executor="serial",
                           progress=False)
    assert exc.value.name == field, str(exc.value)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("argv, field", [
    (["--tol", "G=120%"], "tolerance of G"),
    (["--tol", "J=-1"], "tolerance of J"),
    (["--tol", "m_slider=2g", "--modes", 9], "--modes"),                 # its range is 1..8
    (["--tol", "m_slider=2g", "--n", 0], "--n"),
    (["--tol", "m_slider=2g", "--limit", "stress<=3"], "--limit"),
])
def test_cli_bad_input_is_one_line_naming_the_field(argv, field, tmp_path, capsys):
    path = tmp_path / "rod_d.toml"
    path.write_text(ROD_TOML)
    rc, out, err = run(["tolerance", "--physical", path, "--rpm", 3000, "--serial", *argv], capsys)
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith(f"cranksynth: error: {field}="), err
    assert "tolerance study" not in out


def test_cli_distributed_design_flags_need_eta(capsys):
    rc, out, err = run(["tolerance", "--variant", "distributed", "--tol", "S=0.01", "--n", 2, "--serial"],
                       capsys)
    assert rc == 2 and err.count("\n") == 1 and err.startswith("cranksynth: error: --eta="), err


def test_the_report_page_of_the_distributed_study_reads_its_numbers_from_data_json(study, tmp_path):
    import re

    from cranksynth.report._html import lookup
    from cranksynth.report.tolerance import tolerance_report

    page = tolerance_report(study, tmp_path / "rep")
    html = page.read_text()
    data = json.loads((tmp_path / "rep" / "data.json").read_text())
    spans = re.findall(r'data-key="([^"]+)" data-fmt="([^"]+)">([^<]*)<', html)
    assert len(spans) > 50
    for key, fmt, text in spans:
        v = lookup(data, key)
        if fmt not in ("none", "str") and not fmt.startswith("bool"):
            assert text == format(v, fmt), key
    names = [q["name"] for q in data["quantities"]]
    assert names == ["deflection_mm", "stress_MPa", "combined_MPa", "spectral_radius"]
    i = names.index("stress_MPa")
    assert data["quantities"][i]["nominal"] == study.nominal_value("stress_MPa")
    assert "|theta_x| / L (theta_x, the distributed rod's rotation field)" in html.replace("&#x27;", "'")
    assert "(pi/L)^2 v_mid" not in html


def test_the_instability_samples_of_the_distributed_rod_run_the_continuation():
    """Above NEWTON_MAX_STATES states the samples' interval ends are instability_width's (the
    exact-derivative Newton costs 11 s an iteration on the 58-state rod): each sample's ends are
    the direct call's, bit for bit.  The degree-6 rod (34 states) keeps it to seconds."""
    model = cs.models.distributed_rod(1, degree=6)
    assert model.n > Q.NEWTON_MAX_STATES
    base = model.at(S=0.5, xi=0.01, mu2=0.02, eta=0.01, alpha2=3.1)
    st = cs.tolerance_study(base, {"S": 0.01}, n=1, quantities=["instability"], executor="serial",
                            progress=False)
    d = st.samples.designs[0]
    # searched within +-25 % of twice the rod's first natural frequency (cranksynth.rod.ranges)
    f1 = float(cs.natural_frequencies(base, kind="transverse")[0])
    iv = cs.instability_width(d, near=2.0 * f1, omega=(1.5 * f1, 2.5 * f1))
    assert st.values("pd1")[0] == iv.pd1.omega and st.values("pd2")[0] == iv.pd2.omega
    assert st.samples.array("pd_fallback")[0] == 0.0 and "pd1" in st.gradients
