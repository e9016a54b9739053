"""Bad and extreme inputs: each is a one-line error naming the field, before any work.

The reproducers of the "nothing lost, nothing misreported" issue, outside the
numerical core: study files, problem files and ``--physical`` rod files with
unknown keys, wrong types and out-of-range values; the shared validators
(``check_finite`` & co., ``check_int``); ``Design.from_physical`` at the
edges of the floating-point range; CLI flags that used to run the whole
computation before failing, or to fail with a traceback.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from rods import DEFAULT_ROD_TOML

import cranksynth as cs
from cranksynth import cli
from cranksynth.errors import check_finite, check_int, check_nonnegative, check_positive
from cranksynth.study import load_study_file, study_spec

ROD = DEFAULT_ROD_TOML

PROBLEM = """name = "p"
[base]
S = 0.5
xi = 0.01
mu2 = 0.02
[variables]
S = [0.0, 1.0]
[objective]
type = "superharmonic_amplitude"
order = 2
omega = 0.5
"""


def run(argv, capsys):
    t0 = time.perf_counter()
    rc = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err, time.perf_counter() - t0


def assert_exit_2(argv, capsys, field: str) -> str:
    rc, out, err, dt = run(argv, capsys)
    assert rc == 2, (rc, err)
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"cranksynth: error: {field}="), err
    assert dt < 5.0
    return err


@pytest.fixture
def no_numerics(monkeypatch):
    """Every numerical entry point fails loudly: the input checks must come first."""
    import importlib

    def ran(*a, **k):
        raise AssertionError("a computation started before the input was checked")

    for mod, name in (("cranksynth.core.collocation", "periodic_orbit"),
                      ("cranksynth.core.collocation.orbit", "periodic_orbit"),
                      ("cranksynth.core.continuation", "frequency_response"),
                      ("cranksynth.core.simulate", "simulate"),
                      ("cranksynth.study", "run_study"), ("cranksynth.analysis.design", "optimize"),
                      ("cranksynth.core.continuation", "instability_width")):
        monkeypatch.setattr(importlib.import_module(mod), name, ran)


# ---------------------------------------------------------------------------
# the shared validators
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [True, False, np.bool_(True), "1.5", b"1", None, 1 + 2j, [1.0],
                                 np.array([1.0]), math.nan, math.inf, "nan"])
def test_check_finite_refuses_what_is_not_a_real_number(bad):
    for fn in (check_finite, check_positive, check_nonnegative):
        with pytest.raises(cs.ParameterError) as e:
            fn("x", bad)
        assert e.value.name == "x"


def test_check_finite_accepts_numbers():
    assert check_finite("x", 2) == 2.0 and check_finite("x", np.float32(0.5)) == 0.5
    assert check_positive("x", np.int64(3)) == 3.0 and check_nonnegative("x", np.array(0.0)) == 0.0


@pytest.mark.parametrize("bad", [2.5, True, "2", None, math.nan, math.inf, 1e300 + 0.5j, [2]])
def test_check_int_refuses_non_integers(bad):
    with pytest.raises(cs.ParameterError) as e:
        check_int("order", bad, 1)
    assert e.value.name == "order" and "integer" in e.value.allowed


def test_check_int_accepts_integers_and_integral_floats_and_bounds():
    assert check_int("n", 3) == 3 and check_int("n", np.int32(4), 1, 9) == 4 and check_int("n", 5.0) == 5
    with pytest.raises(cs.ParameterError, match="an integer 1..9"):
        check_int("n", 10, 1, 9)


def test_design_and_orbit_refuse_bools_and_strings():
    with pytest.raises(cs.ParameterError) as e:
        cs.Design(S=True, xi=0.01, mu2=0.02, variant="printed")
    assert e.value.name == "S"
    with pytest.raises(cs.ParameterError) as e:
        cs.periodic_orbit(cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed"), "1.5")
    assert e.value.name == "omega"


@pytest.mark.parametrize("kw, field", [
    ({"rho": 1e-320}, "rho"),                    # rho A L underflows: was a ZeroDivisionError
    ({"E": 1e308, "I": 1e308}, "E"),             # omega_1t overflows: was blamed on "mu2=nan"
    ({"r": 1e-320, "L": 1e10}, "r"),             # xi underflows to 0
    ({"mu_c": 1e300, "E": 1e-300}, "mu_c"),
])
def test_from_physical_names_the_physical_input_out_of_float_range(kw, field):
    base = dict(L=0.5, r=0.005, E=210e9, I=1.07e-10, A=8e-5, rho=7850.0, m_slider=0.157)
    with pytest.raises(cs.ParameterError) as e:
        cs.Design.from_physical(**{**base, **kw})
    assert e.value.name == field and "comes out as" in str(e.value)


# ---------------------------------------------------------------------------
# study files
# ---------------------------------------------------------------------------

STUDY_CASES = {
    "typo_rpm": ("[operating]\nrmp = 3500.0\n", "operating.rmp", "did you mean 'rpm'"),
    "typo_pd_branches": ("[response]\npd_brnches = true\n", "response.pd_brnches", "pd_branches"),
    "unknown_table": ("[operatng]\nrpm = 3500.0\n", "operatng", "operating"),
    "rod_and_design": (f"[rod]\n{ROD}[design]\nS = 0.5\nxi = 0.01\nmu2 = 0.02\n", "design", "not both"),
    "float_for_int": ("[harmonics]\nkmax = 2.5\n", "harmonics.kmax", "integer"),
    "bool_for_int": ("[response]\npd_max_steps = true\n", "response.pd_max_steps", "integer"),
    "string_for_number": ('[instability]\nnear = "two"\n', "instability.near", "> 0"),
    "string_for_range": ('[response]\nomega = "wide"\n', "response.omega", "lo < hi"),
    "string_for_rod_field": (f'[rod]\n{ROD.replace("L = 0.5", "L = " + chr(34) + "half" + chr(34))}',
                             "rod.L", "number"),
    "orders_0_7": ("[superharmonic]\norders = [0, 7]\n", "superharmonic.orders", "integer 2..10"),
    "orders_repeated": ("[superharmonic]\norders = [2, 2]\n", "superharmonic.orders", "distinct"),
    "S_grid_ending_in_0": ("[superharmonic]\nS = [0.0, 1.5, 0]\n", "superharmonic.S[2]", "integer 2.."),
    "S_grid_backwards": ("[superharmonic]\nS = [1.5, 0.0, 5]\n", "superharmonic.S", "lo < hi"),
    "S_grid_huge": ("[superharmonic]\nS = [0.0, 1.5, 100000000]\n", "superharmonic.S[2]", "1000"),
    "design_only_S": ("[design]\nS = 0.5\n", "design", "missing: xi, mu2"),
    "tongue_zeta": ('[tongue]\nparameter = "zeta"\n', "tongue.parameter", "'xi'"),
    "rpm_without_rod": ("[design]\nS = 0.5\nxi = 0.01\nmu2 = 0.02\n[operating]\nrpm = 3000.0\n",
                        "operating.rpm", "SI"),
    "rpm_and_omega": ("[operating]\nrpm = 3000.0\nomega = 1.2\n", "operating", "not both"),
    "optimization_true": ("optimization = true\n", "optimization", "false"),
    "optimization_typo": ("[optimization]\nvariabels = {S = [0.0, 1.0]}\n", "optimization.variabels",
                          "variables"),
    "optimization_bad_term": ('[optimization]\nvariables = {S = [0.0, 1.0]}\n[optimization.objective]\n'
                              'type = "superharmonic_amplitude"\norder = 2.5\n', "optimization.order",
                              "integer"),
    "harmonics_outside_response": ("[harmonics]\nomega = [5.0, 6.0, 11]\n", "harmonics.omega",
                                   "overlapping"),
    "nan_speed": ("[response]\nomega = [nan, 3.0]\n", "response.omega", "> 0"),
    "variant_typo": ('variant = "consistant"\n', "variant", "'consistent'"),
    "rod_all_missing": ("[rod]\nL = 0.5\n", "rod", "missing: r, E, I, A, rho, m_slider"),
}


@pytest.mark.parametrize("case", sorted(STUDY_CASES))
def test_malformed_study_files_name_the_field(case, tmp_path, capsys, no_numerics):
    text, field, words = STUDY_CASES[case]
    f = tmp_path / "study.toml"
    f.write_text(text)
    with pytest.raises(cs.ParameterError) as e:
        load_study_file(str(f))
    assert e.value.name == field, str(e.value)
    assert words in str(e.value)
    err = assert_exit_2(["report", f, "--out", tmp_path / "rep", "--quiet"], capsys, field)
    assert words in err
    assert not (tmp_path / "rep").exists()


def test_a_good_study_file_still_loads(tmp_path):
    f = tmp_path / "study.toml"
    f.write_text(f'name = "mine"\n[rod]\n{ROD}[operating]\nrpm = 3500.0\n[superharmonic]\norders = [2]\n'
                 "[harmonics]\nkmax = 4.0\n")
    spec, prob = load_study_file(str(f))
    assert prob is None and spec["operating"] == {"rpm": 3500.0}
    full = study_spec(spec)
    assert full["operating"] == {"rpm": 3500.0} and full["response"]["pd_branches"] is True


def test_dimensionless_study_without_operating_speed_uses_the_range_middle():
    full = study_spec({"design": {"S": 0.5, "xi": 0.01, "mu2": 0.02}})
    assert full["operating"] == {}


def test_study_optimization_replaces_the_default_problem_as_a_whole():
    full = study_spec({"optimization": {"variables": {"xi": [0.005, 0.02]},
                                        "objective": {"type": "instability_width"}}})
    assert full["optimization"]["variables"] == {"xi": [0.005, 0.02]}
    assert "constraints" not in full["optimization"]


# ---------------------------------------------------------------------------
# problem files
# ---------------------------------------------------------------------------

PROBLEM_CASES = {
    "float_order": (PROBLEM.replace("order = 2", "order = 2.5"), "order", "integer"),
    "bool_order": (PROBLEM.replace("order = 2", "order = true"), "order", "integer"),
    "string_weight": ('[base]\nS = 0.5\nxi = 0.01\nmu2 = 0.02\n[variables]\nS = [0.0, 1.0]\n'
                      '[objective]\ntype = "weighted"\n[[objective.terms]]\nweight = "heavy"\n'
                      'type = "damping_cost"\n', "weight", ">= 0"),
    "type_typo": (PROBLEM.replace('"superharmonic_amplitude"', '"superharmonic_amplitud"'), "type",
                  "did you mean 'superharmonic_amplitude'"),
    "field_typo": (PROBLEM.replace("order = 2", "ordr = 2"), "ordr", "did you mean 'order'"),
    "base_typo": (PROBLEM.replace("mu2 = 0.02\n[variables]", "mu2 = 0.02\nmu_2 = 0.1\n[variables]"),
                  "base.mu_2", "did you mean 'mu2'"),
    "base_missing": (PROBLEM.replace("xi = 0.01\nmu2 = 0.02\n", ""), "base", "missing: xi, mu2"),
    "name_not_string": (PROBLEM.replace('name = "p"', "name = 5"), "name", "string"),
    "string_omega": (PROBLEM.replace("omega = 0.5", 'omega = "wide"'), "omega", "> 0"),
    "samples_huge": (PROBLEM.replace("omega = 0.5", "omega = [0.4, 0.6]\nsamples = 100000000"),
                     "samples", "2..1000"),
    "band_of_three": (PROBLEM.replace("omega = 0.5", "omega = [0.4, 0.5, 0.6]"), "omega", "band"),
    "report_typo": (PROBLEM + "[report]\nresponse = {omega = [0.3, 2.5]}\noperatin = {omega = 1.0}\n",
                    "report.operatin", "operating"),
    "report_bad_value": (PROBLEM + "[report]\nresponse = {omega = [3.0, 0.3]}\n", "report.response.omega",
                         "lo < hi"),
    "physical_missing": ("[physical]\nL = 0.5\n[variables]\nS = [0.0, 1.0]\n[objective]\n"
                         'type = "damping_cost"\n', "physical", "missing: r, E, I, A, rho, m_slider"),
    "physical_extreme": ("[physical]\n" + ROD.replace("rho = 7850.0", "rho = 1e-320") + "[variables]\n"
                         'S = [0.0, 1.0]\n[objective]\ntype = "damping_cost"\n', "physical.rho",
                         "comes out as"),
}


@pytest.mark.parametrize("case", sorted(PROBLEM_CASES))
def test_malformed_problem_files_name_the_field(case, tmp_path, capsys, no_numerics):
    text, field, words = PROBLEM_CASES[case]
    f = tmp_path / "problem.toml"
    f.write_text(text)
    with pytest.raises(cs.ParameterError) as e:
        load_study_file(str(f))
    assert e.value.name == field, str(e.value)
    assert words in str(e.value)
    assert words in assert_exit_2(["optimize", f, "--quiet"], capsys, field)


def test_optimize_refuses_a_study_file(tmp_path, capsys, no_numerics):
    f = tmp_path / "study.toml"
    f.write_text("[operating]\nrpm = 3000.0\n")
    assert_exit_2(["optimize", f], capsys, "PROBLEM.toml")


def test_multistart_grid_is_capped_before_optimizing(tmp_path, capsys, no_numerics):
    f = tmp_path / "problem.toml"
    f.write_text(PROBLEM)
    assert_exit_2(["optimize", f, "--method", "multistart", "--grid", "5000"], capsys, "--grid")


# ---------------------------------------------------------------------------
# --physical rod files
# ---------------------------------------------------------------------------

ROD_CASES = {
    "rod_is_a_number": ("rod = 5\n", "rod", "table"),
    "binary": (bytes(range(256)), "--physical", "UTF-8"),
    "not_toml": ("L = = 1\n", "--physical", "valid TOML"),
    "typo_top_level": (ROD.replace("rho =", "roh ="), "roh", "did you mean 'rho'"),
    "typo_in_rod_table": ("[rod]\n" + ROD.replace("rho =", "rhoo ="), "rod.rhoo", "did you mean 'rho'"),
    "all_missing": ("L = 0.5\nr = 0.005\n", "--physical", "missing: E, I, A, rho, m_slider"),
    "string_value": (ROD.replace("E = 210e9", 'E = "steel"'), "E", "number"),
    "bool_value": (ROD.replace("mu_c = 3.56e7", "mu_c = true"), "mu_c", "number"),
    "design_table": ("[design]\nS = 0.5\nxi = 0.01\nmu2 = 0.02\n", "design", "[rod] table"),
    "study_file_typo": ("[rod]\n" + ROD + "[operating]\nrmp = 3500.0\n", "operating.rmp", "rpm"),
    "extreme": (ROD.replace("E = 210e9", "E = 1e308").replace("I = 1.0666666666666667e-10", "I = 1e308"),
                "E", "comes out as"),
}


@pytest.mark.parametrize("case", sorted(ROD_CASES))
def test_malformed_rod_files_name_the_field(case, tmp_path, capsys, no_numerics):
    content, field, words = ROD_CASES[case]
    f = tmp_path / "rod.toml"
    if isinstance(content, bytes):
        f.write_bytes(content)
    else:
        f.write_text(content)
    err = assert_exit_2(["orbit", "--physical", f, "--rpm", "3000"], capsys, field)
    assert words in err


def test_rod_file_variant_and_flag_must_agree(tmp_path, capsys, no_numerics):
    f = tmp_path / "rod.toml"
    f.write_text(ROD + 'variant = "consistent"\n')
    assert_exit_2(["orbit", "--physical", f, "--rpm", "3000", "--variant", "printed"], capsys, "--variant")


def test_good_rod_files_still_work(tmp_path, capsys):
    for text in (ROD, "[rod]\n" + ROD + "[operating]\nrpm = 3500.0\n", ROD + 'variant = "printed"\n'):
        f = tmp_path / "rod.toml"
        f.write_text(text)
        rc, out, err, _ = run(["orbit", "--physical", f, "--rpm", "3000", "--quiet"], capsys)
        assert rc == 0, err


# ---------------------------------------------------------------------------
# CLI flags
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("argv, field", [
    (["orbit", "--omega", "1.0", "--plot", "x.xyz"], "--plot"),
    (["response", "--omega", "0.5", "1.5", "--plot", "fig.docx"], "--plot"),
    (["orbit", "--omega", "1.0", "--plot", "-"], "--plot"),
    (["orbit", "--omega", "1.0", "--json", "."], "--json"),
    (["orbit", "--omega", "1.0", "--json", ""], "--json"),
    (["orbit", "--omega", "1.0", "--rpm", "3000"], "--rpm"),
    (["response", "--omega", "0.5", "1.5", "--pd-max-steps", "0"], "--pd-max-steps"),
    (["sweep", "--omega", "0.5", "--montecarlo", "3", "--tol", "S=0.01", "--seed", "-1"], "--seed"),
    (["sweep", "--omega", "0.5", "--grid", "S=0:1:nan"], "--grid"),
    (["sweep", "--omega", "0.5", "--grid", "S=0:inf:3"], "--grid"),
    (["sweep", "--omega", "0.5", "--grid", "S=0:1:3", "--workers", "100000"], "--workers"),
    (["sweep", "--omega", "0.5", "--grid", "S=0:1:3", "--max-items", "0"], "--max-items"),
    (["sweep", "--omega", "0.5", "--grid", "S=0:1:3", "--out", "."], "--out"),
    (["tongue", "--case", "5", "--near", "-2"], "--near"),
    (["tongue", "--case", "5", "--range", "0", "1.5"], "--range"),
    (["tongue", "--case", "5", "--omega", "2.5", "3.0"], "--near"),
])
def test_bad_flags_fail_before_the_computation(argv, field, tmp_path, monkeypatch, capsys, no_numerics):
    monkeypatch.chdir(tmp_path)
    assert_exit_2(argv, capsys, field)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv", [
    ["orbit", "--omega", "1.0", "--k", "nan"],
    ["orbit", "--omega", "1.0", "--k", "abc"],
    ["orbit", "--omega", "abc"],
    ["sweep", "--omega", "0.5", "--grid", "S=0:1:3", "--workers", "nan"],
    ["sweep", "--omega", "0.5", "--montecarlo", "1e3", "--tol", "S=0.01"],
    ["response", "--omega", "0.5", "1.5", "--pd-max-steps", "2.5"],
    ["orbit", "--no-such-flag"],
    ["no-such-command"],
    ["report", "--jobs", "3"],
    ["report", "--jobs", "two"],
])
def test_unparsable_flags_are_one_line_exit_2(argv, capsys, no_numerics):
    rc, out, err, dt = run(argv, capsys)
    assert rc == 2 and err.count("\n") == 1 and err.startswith("cranksynth: error: ") and dt < 5


def test_ctrl_c_exits_130_with_one_line(monkeypatch, capsys):
    import cranksynth.core.collocation as col

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(col, "periodic_orbit", interrupted)
    rc, out, err, _ = run(["orbit", "--variant", "printed", "--omega", "1.0"], capsys)
    assert rc == 130 and err == "cranksynth: interrupted\n"


def test_an_internal_error_is_one_line_not_a_traceback(monkeypatch, capsys):
    import cranksynth.core.collocation as col

    def bug(*a, **k):
        raise TypeError("a bug")

    monkeypatch.setattr(col, "periodic_orbit", bug)
    rc, out, err, _ = run(["orbit", "--variant", "printed", "--omega", "1.0"], capsys)
    assert rc == cli.EXIT_BUG and err.count("\n") == 1 and "TypeError: a bug" in err
    monkeypatch.setenv("CRANKSYNTH_TRACEBACK", "1")
    with pytest.raises(TypeError):
        cli.main(["orbit", "--variant", "printed", "--omega", "1.0"])


def test_multiline_messages_are_joined_on_one_line(monkeypatch, capsys):
    import cranksynth.core.collocation as col

    def fail(*a, **k):
        raise cs.ConvergenceError("line one\nline two")

    monkeypatch.setattr(col, "periodic_orbit", fail)
    rc, out, err, _ = run(["orbit", "--variant", "printed", "--omega", "1.0"], capsys)
    assert rc == 1 and err == "cranksynth: numerical failure: line one line two\n"
