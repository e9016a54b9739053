"""Studies centred on the user's operating speed (cranksynth.study.ranges, issue 22).

A rod file with an operating speed and no ``response.omega`` is studied over the
operating speed's neighbourhood and the resonances within a stated factor of it; the
rule's numbers are checked against its closed form, the reports of the two example
rods (examples/compressor_rod.toml, examples/engine_rod.toml) against
``cs.periodic_orbit`` and, independently, a scipy (DOP853) integration of eq. (4.21)
from rest to its steady state (tests/reference.py).
"""

from __future__ import annotations

import json
import math
import re
from html import unescape
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import reference

import cranksynth as cs
from cranksynth import cli
from cranksynth.rod.units import units_of
from cranksynth.study import DEFAULT_STUDY, load_rod_file, load_study_file, run_study, runner, study_spec
from cranksynth.study.ranges import RESONANCE_FACTOR, harmonics_range, study_range

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
COMPRESSOR = EXAMPLES / "compressor_rod.toml"
ENGINE = EXAMPLES / "engine_rod.toml"


def _steady_state(design, omega: float, samples: int = 64):
    """(t, states (samples, 2)) over the last forcing period of a DOP853 run from rest long
    enough (t >= 32 / mu2) for the free vibration, decaying like exp(-mu2 t), to fall by e^-32."""
    period = 2.0 * math.pi / omega
    n = math.ceil(32.0 / design.mu2 / period)
    t = np.linspace((n - 1) * period, n * period, samples)
    if design.variant in reference.VARIANTS:
        return t, reference.trace(design, omega, [0.0, 0.0], t, rtol=1e-11, atol=1e-13).T
    # any other rod (the exact rod, the default): scipy's DOP853 on the model's own right-hand
    # side, which shares no code with the collocation
    from scipy.integrate import solve_ivp

    from cranksynth.core.simulate import rhs_function

    f, p = rhs_function(design.model), np.asarray(design.vector(omega), float)
    sol = solve_ivp(lambda tt, x: np.asarray(f(tt, x, p), float).ravel(), (0.0, t[-1]),
                    np.zeros(design.model.n), method="DOP853", t_eval=t, rtol=1e-11, atol=1e-13)
    assert sol.success, sol.message
    return t, sol.y.T


def _page_text(path: Path, drop: str | None = None) -> str:
    """The page's visible text; ``drop``: a pattern of HTML removed first."""
    html = path.read_text()
    if drop is not None:
        html = re.sub(drop, " ", html, flags=re.S)
    html = re.sub(r"<img[^>]*>|<style.*?</style>|<script.*?</script>", " ", html, flags=re.S)
    return " ".join(unescape(re.sub(r"<[^>]+>", " ", html)).replace("\xa0", " ").split())


def _check_operating(data: dict, design, omega: float) -> None:
    """The report's response at the operating speed is cs.periodic_orbit's there and the
    steady state of an independent integration from rest."""
    orb = cs.periodic_orbit(design, omega)
    v = data["verdict"]
    assert v["omega"] == pytest.approx(omega, rel=1e-12)
    assert v["amplitude"] == pytest.approx(orb.amplitude, rel=1e-9)
    assert v["stable"] is bool(orb.stable)
    t, x = _steady_state(design, omega)
    scale = float(np.max(np.abs(x @ design.model.output)))
    assert np.max(np.abs(orb.state(t) - x)) < 1e-6 * scale
    # sampled at 64 points a period, the maximum is within 2e-3 of the located one
    assert scale == pytest.approx(v["amplitude"], rel=2e-3) and scale <= v["amplitude"] * (1 + 2e-6)


# ---------------------------------------------------------------------------
# the rule (fast)
# ---------------------------------------------------------------------------

def test_range_rule_closed_form():
    """0.25x..4x the operating speed, widened to each resonance below it or at most 4x above
    it with its margin (15 %, the parametric 25 %); the others are named with their ratio."""
    w = 0.0623686150348273                     # the compressor rod at 3600 rpm
    r = study_range(w)
    assert r.omega == pytest.approx((w / 4, 4 * w), rel=1e-15) and r.orders == []
    assert [(x.key, x.studied) for x in r.resonances] == [
        ("superharmonic_3", False), ("superharmonic_2", False), ("primary", False), ("parametric", False)]
    assert [x.ratio for x in r.resonances] == pytest.approx([1 / 3 / w, 0.5 / w, 1 / w, 2 / w], rel=1e-15)
    r = study_range(0.18)                      # 1/3 and 1/2 within 4x, inside 0.045..0.72
    assert r.omega == pytest.approx((0.045, 0.72)) and r.orders == [2, 3]
    r = study_range(0.3)                       # the primary at 3.3x: up to 1.2 (> 1.15)
    assert r.omega == pytest.approx((0.075, 1.2)) and r.resonance("primary").studied
    assert not r.resonance("parametric").studied
    r = study_range(0.6)                       # the parametric at 3.3x: up to 1.25 x 2
    assert r.omega == pytest.approx((0.15, 2.5)) and r.resonance("parametric").studied
    r = study_range(2.5)                       # above every resonance: all passed on run-up
    assert r.omega == pytest.approx((0.85 / 3, 10.0)) and all(x.studied for x in r.resonances)
    assert study_range(0.125, first_frequency=0.5).orders == [2, 3]   # the rod's own frequency
    assert RESONANCE_FACTOR == 4.0
    with pytest.raises(cs.ParameterError, match="operating.omega"):
        study_range(0.0)


def test_a_rod_file_with_an_operating_speed_is_centred_and_optimizes_nothing():
    spec, prob = load_study_file(str(COMPRESSOR))
    full = study_spec(spec)
    assert prob is None and full["response"]["omega"] is None and full["harmonics"]["omega"] is None
    assert full["superharmonic"]["S"] is None and full["superharmonic"]["orders"] is None
    assert full["optimization"] is None and any("No design optimization" in n for n in full["notes"])
    # a range the file gives is the study's; the default study keeps its numbers and its problem
    given = study_spec({**spec, "response": {"omega": [0.05, 0.1]}})
    assert given["response"]["omega"] == [0.05, 0.1] and given["harmonics"]["omega"] == [0.05, 0.1, 221]
    # (the run-up sweep stops below the primary resonance)
    assert study_spec({**spec, "response": {"omega": [0.2, 3.0]}})["harmonics"]["omega"] == [0.2, 0.85, 221]
    default = study_spec()
    assert default["response"]["omega"] == DEFAULT_STUDY["response"]["omega"]
    assert default["optimization"] == DEFAULT_STUDY["optimization"]
    # the derived numbers: the rule at the rod's own operating speed and first frequency
    design, scales = load_rod_file(str(COMPRESSOR))
    rng = runner.centred_spec(full, design, scales, quick=False)
    w = scales.omega_from_rpm(3600.0)
    assert rng.omega == pytest.approx((w / 4, 4 * w), rel=1e-12) and rng.first_frequency == pytest.approx(1.0)
    assert full["response"]["omega"] == list(rng.omega) and full["harmonics"]["omega"] == [*rng.omega, 221]
    assert study_range(0.3).omega[1] == 1.2 and harmonics_range(*study_range(0.3).omega) == (0.075, 0.85)
    assert full["superharmonic"]["S"] == [0.0, 2 * design.S, 61] and full["superharmonic"]["orders"] == []


def test_validity_onset_is_the_first_crossing_in_speed():
    br = SimpleNamespace(omega=np.array([0.1, 0.2, 0.3, 0.25, 0.4]),
                         amplitude=np.array([0.01, 0.015, 0.03, 0.05, 0.01]))
    # crossings: 0.2 -> 0.3 at 0.2 + 0.1 * (0.02 - 0.015) / 0.015, and 0.25 -> 0.4 going down
    assert runner.validity_onset(br, 0.02) == pytest.approx(0.2 + 0.1 / 3, rel=1e-14)
    assert runner.validity_onset(br, 0.06) is None
    starts_beyond = SimpleNamespace(omega=np.array([0.5, 0.4, 0.3]), amplitude=np.array([0.1, 0.05, 0.01]))
    assert runner.validity_onset(starts_beyond, 0.02) == pytest.approx(0.3 + 0.1 * 0.01 / 0.04, rel=1e-14)


def test_a_failed_section_reason_is_one_line_with_speeds_in_rpm():
    design, scales = load_rod_file(str(COMPRESSOR))
    onset = {"omega": 0.3, "rpm": scales.rpm_from_omega(0.3)}
    run = SimpleNamespace(units=units_of(scales), validity=0.02,
                          data={"response": {"validity_from": onset}})
    exc = cs.ConvergenceError("no periodic orbit found at Omega=0.7375: from the guess start: collocation "
                              "Newton: line search failed", 6, [8.15e-3, 7.42e-3, 6.73e-3])
    assert "residual history" in str(exc)
    reason = runner.failure_reason(exc, run)
    rpm = scales.rpm_from_omega(0.7375)
    assert reason == (f"no periodic orbit found at Omega=0.7375 ({rpm:.0f} rpm) (the response is beyond the "
                      f"model's validity, max |v|/L > 0.02, from {scales.rpm_from_omega(0.3):.0f} rpm up)")
    # a failure below the speed from which the response is beyond the bound does not blame it
    low = runner.failure_reason(cs.ConvergenceError("no periodic orbit found at Omega=0.2: x"), run)
    assert low == f"no periodic orbit found at Omega=0.2 ({scales.rpm_from_omega(0.2):.0f} rpm)"
    # a speed is given to 6 digits; without an SI rod, in Omega only
    run.units = units_of(None)
    exc = cs.ConvergenceError("no periodic orbit found at Omega=0.3699777610484377")
    long = runner.failure_reason(exc, run)
    assert long.startswith("no periodic orbit found at Omega=0.369978 (the response is beyond")


def test_report_exit_code_follows_the_verdict(tmp_path, monkeypatch, capsys):
    """Exit 0 with a note line for each section that could not be computed when the verdict at
    the operating speed was; 1 when it was not (and --verbose gives the full messages)."""
    import cranksynth.report as rep
    import cranksynth.study as st

    full = ("harmonics along the branch failed: no orbit at Omega=0.37: after 8 iterations; "
            "residual history [1]")
    why = "no orbit at Omega=0.37 (18511 rpm)"
    done = st.StudyResult(data={"harmonics": {"error": full, "reason": why}, "verdict": {"available": True}},
                          failures=[full])
    monkeypatch.setattr(st, "run_study", lambda *a, **k: done)
    monkeypatch.setattr(rep, "write_report", lambda res, out, force=False, jobs=None: tmp_path / "index.html")
    argv = ["report", "--out", str(tmp_path / "r"), "--quiet"]
    assert cli.main(argv) == 0 and capsys.readouterr().err == ""
    rc = cli.main(["report", "--out", str(tmp_path / "r"), "--verbose"])
    err = capsys.readouterr().err.splitlines()
    assert rc == 0 and err == [f"cranksynth: detail: {full}",
                               f"cranksynth: note: section harmonics not computed: {why}"]
    missing = st.StudyResult(data={"verdict": {"available": False}}, failures=["x"],
                             incomplete=[f"operating speed: {why}"])
    monkeypatch.setattr(st, "run_study", lambda *a, **k: missing)
    assert cli.main(argv) == 1
    assert capsys.readouterr().err == (f"cranksynth: numerical failure: operating speed: {why} (the report "
                                       "shows what was computed)\n")


# ---------------------------------------------------------------------------
# the example rods' reports (slow)
# ---------------------------------------------------------------------------

@pytest.mark.slow
def test_compressor_rod_report_is_about_its_operating_speed(tmp_path, capsys):
    out = tmp_path / "rep"
    rc = cli.main(["report", str(COMPRESSOR), "--out", str(out), "--quick", "--quiet"])
    assert rc == 0, capsys.readouterr().err
    d = json.loads((out / "data.json").read_text())
    design, scales = load_rod_file(str(COMPRESSOR))
    w = scales.omega_from_rpm(3600.0)
    rng = d["range"]
    assert rng["centred"] and rng["omega"][0] < w < rng["omega"][1]
    assert rng["rpm"] == pytest.approx([900.0, 14400.0], rel=1e-12)       # 0.25x and 4x of 3600 rpm
    assert d["response"]["omega_range"] == rng["omega"] and d["response"]["complete"]
    assert d["response"]["n_points"] >= runner.CENTRED_RESPONSE_STEPS       # a curve, not a polygon
    _check_operating(d, design, w)
    # no optimization was asked for, none ran; the resonances far above are named, not studied
    assert d["optimization"] is None and "optimization" not in d["provenance"]["timings"]
    for key in ("instability", "superharmonic"):
        assert "far above the operating speed" in d[key]["not_studied"]
    assert "far above the operating speed (32.1 times" in d["tongue"]["note"]
    page = _page_text(out / "index.html")
    assert "Speeds studied: 900 rpm (Omega 0.01559 ) to 14400 rpm (Omega 0.2495 )" in page
    assert "the primary resonance at 57721 rpm (Omega 1 ) is far above the operating speed ( 16 times)" \
        in page
    # no solver diagnostics (residual histories, iteration counts) on the page; the provenance's
    # tables of the options used name every option, relaxation_iterations among them
    shown = _page_text(out / "index.html", drop=r"<details><summary>\w+ options.*?</details>")
    assert "relaxation_iterations" in page and "Speeds studied" in shown
    assert "residual" not in shown and "iterations" not in shown


@pytest.mark.slow
def test_engine_rod_report_studies_its_superharmonics(tmp_path):
    """xi = 0.3 at 9000 rpm: the superharmonic resonances of order 3 and 2 (1.85 and 2.8 times
    the operating speed) are in the range and computed, the primary and parametric ones are
    named; a section that cannot be computed says why in one line."""
    from cranksynth.report import write_report

    spec, _ = load_study_file(str(ENGINE))
    # the range rule's orders on the dissertation's single-mode form: on the exact rod (the
    # file's default) this quick study's superharmonic section gives no curves
    res = run_study({**spec, "variant": "printed", "response": {"pd_branches": False},
                     "modal": {"convergence": False}}, quick=True, progress=False)
    d = res.data
    design, scales = load_rod_file(str(ENGINE), variant="printed")
    w = scales.omega_from_rpm(9000.0)
    assert d["range"]["omega"] == pytest.approx([w / 4, 4 * w], rel=1e-12)
    assert [r["studied"] for r in d["range"]["resonances"]] == [True, True, False, False]
    assert [c["order"] for c in d["superharmonic"]["curves"]] == [2, 3]
    assert not res.incomplete and d["verdict"]["available"] and d["optimization"] is None
    _check_operating(d, design, w)
    page = _page_text(write_report(res, tmp_path / "rep"))
    assert "the primary resonance at 50034 rpm (Omega 1 ) ( 5.56 times the operating speed)" in page
    assert "residual" not in page
    for name, sec in d.items():
        if isinstance(sec, dict) and "reason" in sec:
            assert "\n" not in sec["reason"] and "residual" not in sec["reason"], name
            assert f"This section could not be computed: {sec['reason']}" in page.replace(" .", ".")


@pytest.mark.slow
def test_an_operating_speed_beyond_the_models_validity_is_named(tmp_path):
    """The engine rod at 16500 rpm: its response there is beyond the 2 % validity bound (as
    cs.periodic_orbit finds it); the operating section says so in one line naming the speed."""
    from cranksynth.report import write_report

    spec, _ = load_study_file(str(ENGINE))
    res = run_study({**spec, "operating": {"rpm": 16500.0}, "response": {"pd_branches": False},
                     "modal": {"convergence": False}}, quick=True, progress=False)
    design, scales = load_rod_file(str(ENGINE))
    w = scales.omega_from_rpm(16500.0)
    orb = cs.periodic_orbit(design, w)
    assert orb.amplitude > 0.02
    onset = res.data["response"]["validity_from"]
    assert onset["omega"] < w
    reason = res.data["operating"]["validity_reason"]
    assert reason == (f"The response at the operating speed 16500 rpm (Omega {w:.4g}) is beyond the model's "
                      f"validity: max |v|/L = {orb.amplitude:.3g} > 0.02; the response exceeds it from "
                      f"{onset['rpm']:.0f} rpm up")
    assert res.data["verdict"]["status"] == "not ok"
    page = _page_text(write_report(res, tmp_path / "rep"))
    assert reason in page


def test_a_rod_file_without_an_operating_speed_says_so_in_rpm():
    """A study of its own [rod] and no [operating] has no operating speed (not the default rod's
    3000 rpm): one note names the range studied and why, in rpm (omega_1t 60 / (2 pi) per unit of
    Omega, omega_1t = pi^2 sqrt(E I / (rho A L^4))); the section and the verdict at the range's
    middle are cs.periodic_orbit's there, and the verdict never says "operating speed"."""
    from cranksynth.study import design_of, verdict

    spec, _ = load_study_file(str(COMPRESSOR))
    # the printed form: at Omega 1.65 this rod's period-1 orbit is far out of the validity bound
    # (max|v| 0.10) and strongly unstable (|mu| 537); the exact rod's cold solve of 2 and 3 modes
    # does not find it there
    spec = {**{k: v for k, v in spec.items() if k != "operating"}, "variant": "printed"}
    full = study_spec(spec)
    assert full["operating"] == {} and full["response"]["omega"] == DEFAULT_STUDY["response"]["omega"]
    design, scales = design_of(full)
    rod = spec["rod"]
    w1 = math.pi**2 * math.sqrt(rod["E"] * rod["I"] / (rod["rho"] * rod["A"] * rod["L"] ** 4))
    rpm1 = w1 * 60 / (2 * math.pi)
    run = runner.StudyRun(spec=full, design=design, scales=scales, units=units_of(scales), lo=0.3,
                          hi=3.0, near=2.0, problem=None, data={"notes": []}, objects={}, start=design)
    runner.section_operating(run)
    notes = run.data["notes"]
    assert len(notes) == 1 and "\n" not in notes[0]
    assert notes[0].startswith(f"No operating speed was given (no [operating] table): the study covers "
                               f"{0.3 * rpm1:.0f} rpm (Omega 0.3) to {3 * rpm1:.0f} rpm (Omega 3), the "
                               "default range")
    assert f"at its middle, {1.65 * rpm1:.0f} rpm (Omega 1.65), not at an operating speed" in notes[0]
    op = run.data["operating"]
    assert op["given"] is False and op["omega"] == 1.65
    assert op["amplitude"] == pytest.approx(cs.periodic_orbit(design, 1.65).amplitude, rel=1e-12)
    v = verdict.verdict(run.data)
    assert v["available"] and v["operating_given"] is False and v["reasons"]
    assert not any("operating speed" in x for x in v["reasons"] + v["cautions"])
    assert runner.range_data(run)["operating_given"] is False
    # the verdict section of the page: "operating speed" only where it says none was given
    from cranksynth.report import sections
    from cranksynth.report.data import from_data

    data = {**run.data, "range": runner.range_data(run), "verdict": v, "speeds_to_avoid": {"threshold": 0.1}}
    text = " ".join(unescape(re.sub(r"<[^>]+>", " ", sections.section_verdict(from_data(data), {}))).split())
    assert "Omega 1.65 , the middle of the studied range (no operating speed was given)" in text
    assert "operating speed" not in text.replace("no operating speed was given", "")
    # with an operating speed the verdict is about it
    run.spec = study_spec({**spec, "operating": {"rpm": 3600.0}, "response": {"omega": [0.3, 3.0]}})
    run.data = {"notes": []}
    runner.section_operating(run)
    assert run.data["notes"] == [] and run.data["operating"]["given"] is True


@pytest.mark.slow
def test_an_operating_speed_where_the_rod_grows_from_rest_past_its_length_says_so():
    """examples/compressor_rod.toml on the exact rod (the default, N = 3) at Omega 3: the
    slider's inertia is 48 times the Euler load each revolution, scipy's DOP853 from rest swings
    past 0.5 rod lengths within 10 revolutions, and periodic_orbit finds no orbit.  With no
    response onset to name, the section's one line says that from rest the response grows far
    beyond the validity bound there (it said only "no periodic orbit found")."""
    from scipy.integrate import solve_ivp

    from cranksynth.core.simulate import rhs_function
    from cranksynth.errors import ConvergenceError
    from cranksynth.study import design_of

    spec, _ = load_study_file(str(COMPRESSOR))
    full = study_spec({**spec, "operating": {"omega": 3.0}})
    design, scales = design_of(full)
    assert design.variant == "exact" and design.modes == 3
    f, p = rhs_function(design.model), np.asarray(design.vector(3.0), float)
    ts = np.linspace(0.0, 10 * 2 * math.pi / 3.0, 2001)
    sol = solve_ivp(lambda t, x: np.asarray(f(t, x, p)).ravel(), (0.0, ts[-1]), np.zeros(design.model.n),
                    method="DOP853", rtol=1e-9, atol=1e-12, t_eval=ts)
    assert sol.success and np.max(np.abs(design.model.output @ sol.y)) > 0.5
    run = runner.StudyRun(spec=full, design=design, scales=scales, units=units_of(scales), lo=0.3,
                          hi=3.0, near=2.0, problem=None, data={"notes": []}, objects={}, start=design)
    with pytest.raises(ConvergenceError) as info:
        runner.section_operating(run)
    reason = runner.failure_reason(info.value, run)
    rpm = scales.rpm_from_omega(3.0)
    want = (rf"no periodic orbit found at Omega=3 \({rpm:.0f} rpm\) \(from rest the response grows to "
            r"max \|v\|/L = 1\.[0-9]+ there, far beyond the model's validity, 0\.02\)")
    assert re.fullmatch(want, reason), reason
