"""The distributed rod in the CLI, the study, problem and rod files and the report.

Each number a command or report gives is compared with the Python API on the
same design, and the distributed rod's frequencies with the closed forms of
docs/distributed.md section 4 (pinned-pinned Timoshenko rod; the bar with the
end mass, beta tan beta = 1/S), computed here independently of the package.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib

import numpy as np
import pytest
from cli_run import run
from rods import DEFAULT_ROD_TOML
from scipy.optimize import brentq

import cranksynth as cs
from cranksynth.report import write_report
from cranksynth.rod import modal
from cranksynth.study import design_of, load_rod_file, load_study_file, run_study, slender, study_spec
from cranksynth.study.spec import study_problem
from cranksynth.study.verdict import verdict

CASE5 = {"S": 0.5, "xi": 0.01, "mu2": 0.02}
DEFAULT_ROD = tomllib.loads(DEFAULT_ROD_TOML)


def timoshenko(n: int, eta: float, alpha2: float, alpha3: float = 1.0) -> float:
    """Lower root of alpha2 alpha3 eta^4 W^2 - (1 + (alpha2 + alpha3) eta^2 k^2) W + k^4 = 0,
    W = pi^4 omega^2, k = n pi (docs/distributed.md 4.1), solved as a quadratic here."""
    k2 = (n * math.pi) ** 2
    a, b, c = alpha2 * alpha3 * eta**4, -(1.0 + (alpha2 + alpha3) * eta**2 * k2), k2**2
    W = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
    return math.sqrt(W) / math.pi**2


def axial(S: float, eta: float) -> float:
    beta = math.pi / 2 if S == 0 else brentq(lambda b: b * math.tan(b) - 1 / S, 1e-9, math.pi / 2 - 1e-12)
    return beta / (math.pi**2 * eta)


# ---------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------


def test_cli_orbit_with_eta_is_the_api_orbit(tmp_path, capsys):
    path = tmp_path / "orbit.json"
    rc, out, err = run(["orbit", "--case", 5, "--eta", 0.01, "--alpha2", 3.1, "--omega", 1.5,
                        "--json", path], capsys)
    assert rc == 0, err
    d = cs.Design(**CASE5, eta=0.01, alpha2=3.1)
    data = json.loads(path.read_text())
    assert data["design"] == d.as_dict() and data["design"]["variant"] == "distributed"
    orb = cs.periodic_orbit(d, 1.5)
    assert data["amplitude"] == pytest.approx(orb.amplitude, rel=1e-10)
    assert len(data["multipliers"]) == d.model.n == 58
    assert max(math.hypot(*m) for m in data["multipliers"]) == pytest.approx(orb.spectral_radius, rel=1e-8)
    assert f"max|v| = {orb.amplitude:.8e}" in out and "and 50 more of modulus" in out
    # a distinct model: its first modal harmonic lies O(eta^2) off the single-mode rod's
    # (6.1e-3 at eta = 0.01, Omega = 1.5: docs/distributed.md 5.1)
    single = cs.periodic_orbit(cs.Design(**CASE5, variant="galerkin"), 1.5)
    rel = abs(orb.harmonic(1, mode=1) / single.harmonic(1, mode=1) - 1.0)
    assert 3e-3 < rel < 1.2e-2


@pytest.fixture
def rod_files(tmp_path):
    plain = tmp_path / "rod.toml"
    plain.write_text(DEFAULT_ROD_TOML)
    dist = tmp_path / "rod_d.toml"
    dist.write_text(DEFAULT_ROD_TOML + 'model = "distributed"\nG = 79e9\nshear_coefficient = 0.88\n')
    return plain, dist


@pytest.mark.parametrize("argv, field", [
    (["orbit", "--case", 5, "--eta", 0.5, "--alpha2", 3, "--omega", 1], "--eta"),
    (["orbit", "--case", 5, "--eta", 0.0, "--alpha2", 3, "--omega", 1], "--eta"),
    (["orbit", "--case", 5, "--eta", 0.01, "--omega", 1], "--alpha2"),
    (["orbit", "--case", 5, "--eta", 0.01, "--alpha2", -3, "--omega", 1], "--alpha2"),
    (["orbit", "--alpha2", 3, "--omega", 1], "--alpha2"),
    (["orbit", "--alpha3", 2, "--omega", 1], "--alpha3"),
    (["orbit", "--variant", "distributed", "--omega", 1], "--eta"),
    (["orbit", "--eta", 0.01, "--alpha2", 3, "--variant", "galerkin", "--omega", 1], "--variant"),
    (["orbit", "--eta", 0.01, "--alpha2", 3, "--modes", 9, "--omega", 1], "--modes"),
    (["orbit", "--physical", "PLAIN", "--eta", 0.01, "--omega", 1], "--eta"),
])
def test_commands_refuse_the_distributed_rod_naming_the_field(argv, field, rod_files, capsys):
    plain, dist = rod_files
    argv = [{"PLAIN": plain, "DIST": dist}.get(a, a) for a in argv]
    rc, out, err = run(argv, capsys)
    assert rc == 2, (argv, err)
    assert err.count("\n") == 1 and err.startswith(f"cranksynth: error: {field}="), err


def test_cli_modal_of_a_distributed_rod_file_in_hz(rod_files, tmp_path, capsys):
    _, dist = rod_files
    path = tmp_path / "modal.json"
    rc, out, err = run(["modal", "--physical", dist, "--rpm", 500, 8000, "--samples", 4,
                        "--json", path], capsys)
    assert rc == 0, err
    data = json.loads(path.read_text())
    r = DEFAULT_ROD
    eta = math.sqrt(r["I"] / r["A"]) / r["L"]
    alpha2 = r["E"] / (0.88 * 79e9)
    S = r["m_slider"] / (r["rho"] * r["A"] * r["L"])
    f1t = math.sqrt(r["E"] * r["I"] * math.pi**4 / (r["rho"] * r["A"] * r["L"] ** 4)) / (2 * math.pi)
    assert data["at_rest"][0] == pytest.approx(timoshenko(1, eta, alpha2), rel=1e-6)
    assert data["at_rest_axial"][0] == pytest.approx(axial(S, eta), rel=1e-6)
    assert data["at_rest_hz"][0] == pytest.approx(timoshenko(1, eta, alpha2) * f1t, rel=1e-6)
    assert data["at_rest_axial_hz"][0] == pytest.approx(axial(S, eta) * f1t, rel=1e-6)
    assert f"({data['at_rest_hz'][0]:.4g} Hz)" in out and f"axial: {data['at_rest_axial'][0]:.6g}" in out


# ---------------------------------------------------------------------------
# rod, study and problem files
# ---------------------------------------------------------------------------


def test_a_distributed_rod_file_is_from_physical(rod_files, tmp_path):
    plain, dist = rod_files
    want = cs.Design.from_physical(**DEFAULT_ROD, model="distributed", G=79e9, shear_coefficient=0.88)
    assert load_rod_file(str(dist)) == want
    # the same rod as a study file's [rod] table, and as --variant distributed with the defaults
    study = tmp_path / "study.toml"
    study.write_text("[rod]\n" + dist.read_text())
    assert load_rod_file(str(study)) == want
    assert design_of(study_spec(load_study_file(str(study))[0])) == want
    steel = cs.Design.from_physical(**DEFAULT_ROD, model="distributed")
    assert load_rod_file(str(plain), variant="distributed") == steel
    assert steel[0].alpha2 == pytest.approx(2.6 * (12 + 3.3) / 13.0, rel=1e-14)   # nu = 0.3, rectangle


@pytest.mark.parametrize("extra, field", [
    ('G = 79e9\n', "G"),                                   # a section key without the model
    ('model = "timoshenko"\n', "model"),
    ('model = "distributed"\nnu = 0.7\n', "nu"),
    ('model = "distributed"\nshear_coefficient = 1.5\n', "shear_coefficient"),
    ('model = "distributed"\nJ = "heavy"\n', "J"),
])
def test_bad_distributed_rod_keys_are_named(extra, field, tmp_path):
    f = tmp_path / "rod.toml"
    f.write_text(DEFAULT_ROD_TOML + extra)
    with pytest.raises(cs.ParameterError) as e:
        load_rod_file(str(f))
    assert e.value.name == field
    f.write_text("[rod]\n" + DEFAULT_ROD_TOML + extra)
    with pytest.raises(cs.ParameterError) as e:
        load_study_file(str(f))
    assert e.value.name == f"rod.{field}"


def _toml_table(name: str, d: dict) -> str:
    def val(v):
        return f'"{v}"' if isinstance(v, str) else repr(v)
    return f"[{name}]\n" + "".join(f"{k} = {val(v)}\n" for k, v in d.items() if v is not None)


def test_a_study_file_with_eta_round_trips(tmp_path):
    d = cs.Design(**CASE5, mu3=0.01, eta=0.0123, alpha2=2.9, alpha3=1.1, modes=2)
    f = tmp_path / "study.toml"
    f.write_text(_toml_table("design", d.as_dict()) + "[response]\nomega = [0.4, 0.6]\n")
    spec, prob = load_study_file(str(f))
    full = study_spec(spec)
    got, scales = design_of(full)
    assert got == d and scales is None and full["optimization"] is None
    assert got.as_dict() == d.as_dict()
    # a problem file's [base]: the problem's as_dict round-trips through from_dict
    p = tmp_path / "problem.toml"
    p.write_text(_toml_table("base", d.as_dict()) + '[variables]\nS = [0.0, 1.0]\n'
                 '[objective]\ntype = "superharmonic_amplitude"\norder = 2\nomega = 0.5\n')
    spec, prob = load_study_file(str(p))
    assert prob.base == d
    assert cs.DesignProblem.from_dict(prob.as_dict()).base == d
    assert design_of(study_spec(spec))[0] == d


@pytest.mark.parametrize("design, field", [
    ({"eta": 0.3, "alpha2": 3.0}, "design.eta"),
    ({"eta": 0.0, "alpha2": 3.0}, "design.eta"),
    ({"eta": -0.01, "alpha2": 3.0}, "design.eta"),
    ({"eta": "thin", "alpha2": 3.0}, "design.eta"),
    ({"eta": 0.01}, "design.alpha2"),
    ({"eta": 0.01, "alpha2": 0.0}, "design.alpha2"),
    ({"alpha2": 3.0}, "design.alpha2"),
    ({"eta": 0.01, "alpha2": 3.0, "alpha3": -1.0}, "design.alpha3"),
    ({"eta": 0.01, "alpha2": 3.0, "modes": 9}, "design.modes"),
    ({"eta": 0.01, "alpha2": 3.0, "variant": "printed"}, "design.variant"),
])
def test_a_bad_distributed_design_table_is_named(design, field, tmp_path):
    f = tmp_path / "study.toml"
    f.write_text(_toml_table("design", {**CASE5, **design}))
    with pytest.raises(cs.ParameterError) as e:
        load_study_file(str(f))
    assert e.value.name == field, e.value


def test_a_distributed_study_takes_an_optimization_table_for_scp(tmp_path):
    f = tmp_path / "study.toml"
    table = ('[optimization]\nvariables = {S = [0.0, 1.0], eta = [0.005, 0.02]}\n'
             'objective = {type = "instability_width"}\n')
    f.write_text(_toml_table("design", {**CASE5, "eta": 0.01, "alpha2": 3.0}) + table)
    spec, _ = load_study_file(str(f))
    full = study_spec(spec)
    prob = study_problem(full, design_of(full)[0])
    assert prob.base == cs.Design(**CASE5, eta=0.01, alpha2=3.0)
    assert prob.variables == {"S": (0.0, 1.0), "eta": (0.005, 0.02)}
    # the NLP method does not take the rod's stage blocks: refused before any computation
    f.write_text(f.read_text().replace("[optimization]\n", '[optimization]\nmethod = "nlp"\n'))
    with pytest.raises(cs.ParameterError) as e:
        load_study_file(str(f))
    assert e.value.name == "optimization.method"


# ---------------------------------------------------------------------------
# the report
# ---------------------------------------------------------------------------

#: A band without special points; the bounded sections on narrow settings (each compared
#: with its API call in tests/test_distributed_report.py), no optimization.
SMALL_BAND = {"design": {**CASE5, "eta": 0.005, "alpha2": 3.1}, "response": {"omega": [0.44, 0.46]},
              "operating": {"omega": 0.45}, "harmonics": {"omega": [0.44, 0.46, 3]},
              "modal": {"samples": 4, "orders": [1, 2]}, "optimization": False,
              "tongue": {"bounds": [0.0095, 0.0105], "ds_max": 0.02},
              "superharmonic": {"S": [0.4, 0.6, 2], "orders": [2]}}


@pytest.fixture(scope="module")
def small_band():
    return run_study(SMALL_BAND, progress=False)


@pytest.mark.slow
def test_a_distributed_report_on_a_small_band(small_band, tmp_path):
    res = small_band
    assert not res.failures, res.failures
    data = res.data
    d = cs.Design(**CASE5, eta=0.005, alpha2=3.1)
    assert data["design"]["variant"] == "distributed" and data["design"]["dimensionless"]["eta"] == 0.005
    dist = data["distributed"]
    assert dist["kind"] == "distributed"
    fr = {f["kind"]: f for f in dist["frequencies"]}
    assert fr["transverse"]["omega"] == pytest.approx(timoshenko(1, 0.005, 3.1), rel=1e-6)
    assert fr["axial"]["omega"] == pytest.approx(axial(0.5, 0.005), rel=1e-6)
    rows = {r["model"]: r for r in dist["operating"]["models"]}
    assert rows["distributed"]["amplitude"] == pytest.approx(cs.periodic_orbit(d, 0.45).amplitude, rel=1e-9)
    single = cs.periodic_orbit(cs.Design(**CASE5, variant="galerkin"), 0.45).amplitude
    assert rows["single"]["amplitude"] == pytest.approx(single, rel=1e-9)
    assert rows["single"]["relative_change"] == pytest.approx(single / rows["distributed"]["amplitude"] - 1,
                                                              rel=1e-9)
    # a slender rod: every change is within the stated criterion, and the verdict says so
    assert abs(fr["transverse"]["relative_change"]) < slender.THRESHOLDS["speed"]
    assert dist["enough"] and dist["reasons"] == []
    assert not any("not enough" in c for c in data["verdict"]["cautions"])
    # the band has no period doubling: no period-2 branch; the interval and tongue at Omega = 2
    assert data["pd_branches"]["branches"] == [] and data["pd_branches"]["bounded"]["omega"] is None
    assert data["instability"]["status"] == "complete" and data["tongue"]["complete"]
    assert data["superharmonic"]["S"] == [0.4, 0.6]
    assert data["optimization"] is None
    page = write_report(res, tmp_path / "rep").read_text()
    assert "For the distributed rod the tongue is continued over xi" in page
    assert 'id="distributed"' in page and "The simple model is enough for this rod" in page
    assert "eta" in page and "alpha2" in page


@pytest.mark.slow
def test_the_verdict_cautions_when_the_simple_model_is_not_enough(small_band):
    data = copy.deepcopy(small_band.data)
    data["distributed"].update(enough=False, reasons=["the first flexural frequency is 2 % below"])
    v = verdict(data)
    assert v["status"] == "caution"
    assert any("the single-mode model is not enough" in c and "2 % below" in c for c in v["cautions"])


def test_a_single_mode_study_states_the_slenderness():
    d, sc = cs.Design.from_physical(**DEFAULT_ROD)
    chk = slender.slenderness_check(d, sc, DEFAULT_ROD)
    dd, _ = cs.Design.from_physical(**DEFAULT_ROD, model="distributed")
    # the closed forms against the distributed model's own eigenvalues
    assert chk["eta"] == pytest.approx(dd.eta, rel=1e-14) and chk["alpha2"] == pytest.approx(dd.alpha2)
    fr = {f["kind"]: f for f in chk["frequencies"]}
    assert fr["transverse"]["omega"] == pytest.approx(cs.natural_frequencies(dd, kind="transverse")[0],
                                                      rel=1e-6)
    assert fr["axial"]["omega"] == pytest.approx(cs.natural_frequencies(dd, kind="axial")[0], rel=1e-6)
    assert fr["transverse"]["hz"] == pytest.approx(fr["transverse"]["omega"] * sc.omega_1t / (2 * math.pi))
    assert chk["enough"] is None and chk["reasons"] == []       # closed forms pass, points unchecked
    # a stubby rod (L = 40 mm of the same section: eta = 0.029) and strong bearing friction
    stubby = {**DEFAULT_ROD, "L": 0.04, "r": 0.0004, "mu_c": 2.3e5, "mu_b": 1e-3}
    d, sc = cs.Design.from_physical(**stubby)
    chk = slender.slenderness_check(d, sc, stubby)
    shift = timoshenko(1, math.sqrt(stubby["I"] / stubby["A"]) / 0.04, chk["alpha2"]) - 1
    assert chk["frequencies"][0]["relative_change"] == pytest.approx(shift, rel=1e-9) and shift < -0.01
    assert not chk["enough"] and len(chk["reasons"]) == 2
    assert "first flexural frequency" in chk["reasons"][0] and "bearing friction" in chk["reasons"][1]
    assert 4 * d.mu3 / math.pi**2 > 0.05 * d.mu2


@pytest.mark.skipif(not __import__("conftest").FULL, reason="minutes: CRANKSYNTH_FULL=1")
def test_a_stubby_distributed_rod_moves_the_folds_beyond_the_criterion():
    """eta = 0.02: the folds of case 5 lie 1.6 % and 2.9 % below the single-mode rod's
    (docs/distributed.md 6.1), beyond the 1 % criterion."""
    spec = {"design": {**CASE5, "eta": 0.02, "alpha2": 3.1}, "response": {"omega": [0.85, 1.0]},
            "operating": {"omega": 0.8}, "harmonics": {"omega": [0.85, 1.0, 3]}, "modal": {"samples": 4}}
    res = run_study(spec, progress=False)
    dist = res.data["distributed"]
    single = cs.frequency_response(cs.Design(**CASE5, variant="galerkin"), omega=(0.85, 1.0))
    lps = sorted(sp.omega for sp in single.points("LP"))
    rows = sorted(dist["special_points"], key=lambda p: p["omega"]["distributed"])
    assert [p["kind"] for p in rows] == ["LP", "LP"]
    assert [p["omega"]["single"] for p in rows] == pytest.approx(lps, rel=1e-9)
    for p in rows:
        assert p["relative_change"]["single"] == pytest.approx(
            p["omega"]["single"] / p["omega"]["distributed"] - 1, rel=1e-9)
        assert p["relative_change"]["single"] > 0.01
    assert not dist["enough"] and res.data["verdict"]["status"] in ("caution", "not ok")
    assert np.isfinite([p["omega"]["nmode"] for p in rows]).all()


def test_fold_pairs_pair_in_branch_order_not_by_distance():
    """A fold pair moved by more than its own width (eta = 0.02: LP1 0.923 against 0.938, LP2
    0.886 against 0.912, docs/distributed.md 6.1) pairs LP1 with LP1 although the other rod's
    LP2 lies nearer; with unequal counts each point takes the nearest of its kind."""
    from types import SimpleNamespace as P

    ours = [P(kind="LP", omega=0.923), P(kind="LP", omega=0.886), P(kind="PD", omega=1.80)]
    theirs = [P(kind="LP", omega=0.938), P(kind="LP", omega=0.912), P(kind="PD", omega=1.83),
              P(kind="PD", omega=2.23)]
    got = modal.pair_points(ours, theirs)
    assert [q.omega for q in got] == [0.938, 0.912, 1.83]
    assert modal.pair_points([P(kind="NS", omega=1.0)], theirs) == [None]


@pytest.mark.skipif(not __import__("conftest").FULL, reason="about a minute: CRANKSYNTH_FULL=1")
def test_modal_convergence_of_the_distributed_rod_keeps_its_model():
    """N = 1 -> 2 for the distributed rod refines its own discretization (degree 10 -> 12):
    its PD1 moves by less than 1e-7 (its degree-10 field already holds what mode 2 adds),
    while the Galerkin rod's PD1 moves by 8.8e-4 from N = 1 to 2 over the same window."""
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, eta=0.01, alpha2=3.1)
    mc = cs.modal_convergence(d, omega=(1.78, 1.86), modes=(1, 2), near=None)
    gal = cs.modal_convergence(cs.case(5), omega=(1.78, 1.86), modes=(1, 2), near=None)
    assert [r["label"] for r in mc.rows] == ["PD1"] == [r["label"] for r in gal.rows]
    assert mc.branches[2].design.distributed and mc.branches[2].design.modes == 2
    assert abs(mc.rows[0]["change"]["2"]) < 1e-7 < 1e-4 < abs(gal.rows[0]["change"]["2"])
