"""The bounded sections of a distributed-rod study: period-2 branches, instability interval,
tongue, superharmonics against S and optimization.

Each section is run alone on a distributed design at small eta (the rod at its shipped
degree, as a study uses it) and its numbers are compared with the direct API call on the
same design, and with an independent check where one exists: a point of the tongue is a
period doubling of the design at that xi (a Floquet multiplier at -1), the optimum of the
section problem is where brentq puts the binding amplitude limit (orbits only).  What the
page says was covered is checked against the computed curves and branches.  A whole report
of the default rod as distributed runs behind ``CRANKSYNTH_FULL=1``.
"""

from __future__ import annotations

import numpy as np
import pytest

import cranksynth as cs
from cranksynth.core.continuation import ContinuationOptions, TongueOptions
from cranksynth.report import sections
from cranksynth.report._html import Renderer
from cranksynth.study import runner, serialize, study_spec
from cranksynth.study.spec import design_of, study_problem

CASE5 = {"S": 0.5, "xi": 0.01, "mu2": 0.02}
DESIGN = {**CASE5, "eta": 0.005, "alpha2": 3.1}


def study_run(extra: dict) -> runner.StudyRun:
    """A StudyRun of a distributed [design] study (or of ``extra``'s [rod]), as run_study builds
    it, without running it."""
    base = {"optimization": False, "response": {"omega": [0.44, 0.46]}, "operating": {"omega": 0.45},
            "harmonics": {"omega": [0.44, 0.46, 3]}}
    if "rod" not in extra:
        base["design"] = DESIGN
    spec = study_spec({**base, **extra})
    design, scales = design_of(spec)
    lo, hi = spec["response"]["omega"]
    run = runner.StudyRun(spec=spec, design=design, scales=scales, units=serialize.Units(scales), lo=lo,
                          hi=hi, near=float(spec["instability"]["near"]), problem=study_problem(spec, design),
                          data={"notes": []}, objects={"design": design}, start=design)
    run.bar = runner._Steps([], False)
    return run


def text(html: str) -> str:
    """The page's words without its tags (numbers stay as printed)."""
    import re

    return re.sub(r"\s+", " ", re.sub(r"<[^>]+>", "", html))


@pytest.fixture(scope="module")
def interval():
    run = study_run({})
    runner.section_instability(run)
    return run


def test_the_instability_interval_is_the_apis(interval):
    d = cs.Design(**DESIGN)
    iv = cs.instability_width(d, near=2.0)
    got = interval.data["instability"]
    assert got["status"] == "complete" and got["width"] == pytest.approx(iv.width, rel=1e-10)
    assert got["pd1"]["omega"] == pytest.approx(iv.pd1.omega, rel=1e-12)
    # each end is a period doubling: a multiplier of the orbit there at -1
    for key in ("pd1", "pd2"):
        m = cs.periodic_orbit(d, got[key]["omega"]).multipliers
        assert np.min(np.abs(m + 1.0)) < 1e-6, (key, m)
    page = text(sections.section_instability(Renderer(interval.data), {}))
    assert f"{got['width']:.6f}" in page and "both ends located: yes" in page


def _tongue_points_are_period_doublings(cv, design, points) -> None:
    for j in points:
        m = cs.periodic_orbit(design.replace(xi=float(cv.values[j])), float(cv.omega[j])).multipliers
        assert np.min(np.abs(m + 1.0)) < 1e-6, (j, cv.values[j], cv.omega[j])


@pytest.mark.slow
def test_a_tongue_cut_by_the_step_limit_says_what_it_covers_in_si(monkeypatch):
    """The default study's rod as the distributed rod (eta = 0.00231): two steps each way cut
    the tongue; the page gives the covered range in Omega and rpm, xi and crank radius."""
    from cranksynth.study import DEFAULT_STUDY
    from cranksynth.study.sections import tongue

    monkeypatch.setattr(tongue, "DISTRIBUTED_TONGUE_STEPS", 2)
    rod = {**DEFAULT_STUDY["rod"], "model": "distributed"}
    run = study_run({"rod": rod})
    runner.section_instability(run)
    runner.section_tongue(run)
    d, iv = run.design, run.objects["instability"]
    tg, cv = run.data["tongue"], run.objects["tongue"]
    # default bounds: xi from 0 to 1.25 times the design's, Omega over the located PDs widened
    # by a tenth of the interval on each side
    w = iv.pd2.omega - iv.pd1.omega
    assert tg["bounds"] == pytest.approx([0.0, 1.25 * rod["r"] / rod["L"]], rel=1e-14)
    assert tg["omega_bounds"] == pytest.approx([iv.pd1.omega - 0.1 * w, iv.pd2.omega + 0.1 * w], rel=1e-14)
    assert not tg["complete"] and tg["bounded"]["max_steps"] == 2
    assert tg["n_points"] == len(cv.values) <= 2 * 2 + 1
    b = tg["bounded"]
    assert b["covered"] == [float(np.min(cv.values)), float(np.max(cv.values))]
    assert b["omega_covered"] == [float(np.min(cv.omega)), float(np.max(cv.omega))]
    # SI: xi = r / L (crank radius), Omega = crank speed / omega_1t (the pinned-pinned
    # Euler-Bernoulli frequency of the rod)
    omega_1t = np.pi**2 * np.sqrt(rod["E"] * rod["I"] / (rod["rho"] * rod["A"] * rod["L"] ** 4))
    assert b["covered_mm"] == pytest.approx([1e3 * v * rod["L"] for v in b["covered"]], rel=1e-12)
    assert b["omega_covered_rpm"] == pytest.approx(
        [w_ * omega_1t * 60 / (2 * np.pi) for w_ in b["omega_covered"]], rel=1e-9)
    # the ends of the curve are period doublings of the design at their xi
    _tongue_points_are_period_doublings(cv, d, (0, len(cv.values) - 1))
    page = text(sections.section_instability(Renderer(run.data), {}))
    lo, hi = b["covered"]
    assert "the curve stopped inside them" in page and f"it covers only xi {lo:.5g} to {hi:.5g}" in page
    assert f"(crank radius {b['covered_mm'][0]:.4g} to {b['covered_mm'][1]:.4g} mm)" in page
    assert f"({b['omega_covered_rpm'][0]:.0f} to {b['omega_covered_rpm'][1]:.0f} rpm)" in page
    assert "from 0 to 1.25 times the design's" in page


@pytest.mark.skipif(not __import__("conftest").FULL, reason="about a minute: CRANKSYNTH_FULL=1")
def test_a_tongue_within_given_bounds_is_complete_and_the_apis(interval):
    interval.spec["tongue"] = {**interval.spec["tongue"], "bounds": [0.0095, 0.0105], "ds_max": 0.02}
    runner.section_tongue(interval)
    d, iv = interval.design, interval.objects["instability"]
    tg = interval.data["tongue"]
    bounds, om = runner.distributed_tongue_bounds(d, "xi", iv, [0.0095, 0.0105])
    cv = cs.special_point_curve(iv.pd1, "xi", bounds, omega=om, options=TongueOptions(
        ds_max=0.02, ds0=0.005, max_steps=runner.DISTRIBUTED_TONGUE_STEPS))
    assert tg["n_points"] == len(cv) and tg["values"] == pytest.approx(cv.values.tolist(), rel=1e-10)
    assert tg["complete"] and tg["bounded"]["given_bounds"] and not tg["bounded"]["given_omega"]
    assert tg["bounded"]["covered"] == pytest.approx(list(cv.covered), rel=1e-14)
    assert cv.covered[0] < 0.0095 + 1e-4 and cv.covered[1] > 0.0105 - 1e-4
    _tongue_points_are_period_doublings(cv, d, range(0, len(cv), 3))
    page = text(sections.section_instability(Renderer(interval.data), {}))
    assert "both ends of the curve left those bounds" in page
    assert f"xi {tg['bounded']['covered'][0]:.5g} to {tg['bounded']['covered'][1]:.5g}" in page
    # the study gave the xi bounds, not the Omega window: only the window is a default
    assert "The distributed rod's default bounds: Omega over the located PD1 and PD2 widened by 0.1" in page
    assert "xi from 0 to 1.25" not in page


@pytest.mark.slow
def test_period_two_branches_over_the_window_around_the_pds(monkeypatch):
    """A response band holding PD1 only (Omega 1.827 at eta = 0.005): the window is that PD
    widened by a tenth of its Omega, clipped to the band; three steps cut its branch."""
    from cranksynth.study.sections import pd_branches

    monkeypatch.setattr(pd_branches, "DISTRIBUTED_PD_STEPS", 3)
    run = study_run({"response": {"omega": [1.8, 1.85], "pd_max_steps": 50}, "operating": {"omega": 1.82},
                     "harmonics": {"omega": [1.8, 1.85, 3]}})
    runner.section_response(run)
    br = run.objects["branch"]
    pds = [sp.omega for sp in br.points("PD")]
    assert len(pds) == 1
    window = (max(1.8, pds[0] - 0.1 * pds[0]), min(1.85, pds[0] + 0.1 * pds[0]))
    runner.section_pd_branches(run)
    pb = run.data["pd_branches"]
    assert pb["bounded"]["omega"] == pytest.approx(list(window), rel=1e-14)
    assert pb["bounded"]["max_steps"] == 3           # the smaller of the study's 50 and the limit
    direct = cs.period_doubled_branches(br, window, ContinuationOptions(max_steps=3))
    assert [r["from"] for r in pb["branches"]] == [pd.label for pd, _ in direct]
    for row, (_, b) in zip(pb["branches"], direct, strict=True):
        assert row["n_points"] == len(b) and row["stop"] == b.stop_reason.value
        assert row["omega_min"] == pytest.approx(float(np.min(b.omega)), rel=1e-10)
        assert row["omega_max"] == pytest.approx(float(np.max(b.omega)), rel=1e-10)
    cut = [r for r in pb["branches"] if r["stop"] == "max_steps"]
    assert cut, "three steps end the branch from PD1 before the window's end"
    page = text(sections._pd_bounded(Renderer(run.data)))
    assert f"Omega {window[0]:.6g} to {window[1]:.6g} only" in page
    for r in cut:
        assert f"{r['from']} (Omega {r['omega_min']:.6g} to {r['omega_max']:.6g})" in page


@pytest.mark.slow
def test_superharmonics_on_a_reduced_s_grid():
    run = study_run({"superharmonic": {"S": [0.3, 0.7, 9], "orders": [2]}})
    runner.section_superharmonic(run)
    sh = run.data["superharmonic"]
    n = runner.DISTRIBUTED_SUPERHARMONIC_POINTS
    assert sh["n_points"] == n == len(sh["S"]) and sh["n_asked"] == 9
    assert sh["S"] == pytest.approx(np.linspace(0.3, 0.7, n).tolist(), rel=1e-14)
    d = cs.Design(**DESIGN)
    j = n // 2                                       # S = 0.5, the design's own
    cold = cs.periodic_orbit(d.replace(S=sh["S"][j]), 0.5).harmonic(2)
    assert sh["curves"][0]["amplitude"][j] == pytest.approx(cold, rel=1e-7)
    assert sh["curves"][0]["at_design"] == pytest.approx(cold, rel=1e-7)
    page = text(sections.section_superharmonic(Renderer({**run.data, "design": {}}), {}))
    assert f"a grid of {n} values from 0.3 to 0.7" in page and "(the study asked for 9)" in page


@pytest.mark.slow
def test_the_optimization_is_a_bounded_scp_landing_where_the_limit_binds():
    """The section problem of tests/test_distributed_design.py at the shipped degree: minimize
    the first harmonic at Omega = 1.2 over eta (it falls as eta grows, that file's scan) with
    the amplitude at 0.8 (which grows with eta) below 0.0117: the optimum is where the limit
    binds, checked on orbits without gradients (the amplitude there at the limit, a slightly
    larger eta beyond it)."""
    limit = 0.0117
    opt = {"variables": {"eta": [0.005, 0.03]},
           "objective": {"type": "superharmonic_amplitude", "order": 1, "omega": 1.2},
           "constraints": [{"type": "amplitude_limit", "omega": 0.8, "max_amplitude": limit}]}
    run = study_run({"design": {**CASE5, "eta": 0.019, "alpha2": 3.1}, "optimization": opt,
                     "response": {"omega": [0.79, 0.81]}, "operating": {"omega": 0.8},
                     "harmonics": {"omega": [0.79, 0.81, 3]}})
    runner.section_optimization(run)
    o = run.data["optimization"]
    assert o["method"] == "scp" and o["success"], o["message"]
    assert o["bounded"]["max_iter"] == runner.DISTRIBUTED_SCP_ITERATIONS >= o["iterations"]
    assert not o["bounded"]["at_limit"] and not o["bounded"]["uncertified_band"]
    eta = o["design"]["eta"]
    base = cs.Design(**CASE5, eta=0.019, alpha2=3.1)
    assert cs.periodic_orbit(base.replace(eta=eta), 0.8).amplitude == pytest.approx(limit, rel=1e-5)
    assert cs.periodic_orbit(base.replace(eta=eta * 1.001), 0.8).amplitude > limit
    best = cs.periodic_orbit(base.replace(eta=eta), 1.2).harmonic(1)
    assert o["objective"] == pytest.approx(best, rel=1e-9)
    assert "response_after" in o
    page = text(sections.optimization_body(Renderer({**run.data, "design": {}}), {}))
    assert f"at most {runner.DISTRIBUTED_SCP_ITERATIONS} iterations." in page


@pytest.mark.parametrize("method", ["nlp", "multistart"])
def test_a_distributed_study_refuses_a_method_other_than_scp(method):
    opt = {"variables": {"eta": [0.005, 0.03]}, "method": method,
           "objective": {"type": "superharmonic_amplitude", "order": 1, "omega": 1.2}}
    with pytest.raises(cs.ParameterError) as e:
        study_spec({"design": DESIGN, "optimization": opt})
    assert e.value.name == "optimization.method"
    spec = study_spec({"design": DESIGN, "optimization": {**opt, "method": "scp"}})
    assert study_problem(spec, design_of(spec)[0]).variables == {"eta": (0.005, 0.03)}


def test_only_a_problem_of_its_own_is_optimized(tmp_path):
    """Without an [optimization] table a distributed study has none (the page says why); a
    design-problem file's report optimizes its problem, with no such note."""
    from cranksynth.study import load_study_file

    full = study_spec({"design": DESIGN})
    assert full["optimization"] is None
    assert sum("No design optimization" in n for n in full["notes"]) == 1
    p = tmp_path / "problem.toml"
    p.write_text("[base]\nS = 0.5\nxi = 0.01\nmu2 = 0.02\neta = 0.01\nalpha2 = 3.1\n"
                 "[variables]\neta = [0.005, 0.02]\n"
                 '[objective]\ntype = "superharmonic_amplitude"\norder = 1\nomega = 1.2\n')
    spec, prob = load_study_file(str(p))
    full = study_spec(spec)
    assert prob.base.distributed and full["optimization"] is None
    assert not any("No design optimization" in n for n in full["notes"])


@pytest.mark.skipif(not __import__("conftest").FULL, reason="minutes: CRANKSYNTH_FULL=1")
def test_the_default_rod_as_distributed_gives_every_section(tmp_path):
    """The default study with its rod as the distributed rod: every section runs, bounded, and
    the instability interval is the API's (the whole report: measured in docs/distributed.md 8.4)."""
    from cranksynth.report import write_report
    from cranksynth.study import DEFAULT_STUDY, run_study

    res = run_study({"rod": {**DEFAULT_STUDY["rod"], "model": "distributed"}}, progress=False)
    d = res.data
    assert not res.failures, res.failures
    for key in ("pd_branches", "instability", "tongue", "superharmonic"):
        assert isinstance(d.get(key), dict) and "error" not in d[key], (key, d.get(key))
    dd, _ = cs.Design.from_physical(**DEFAULT_STUDY["rod"], model="distributed")
    assert d["instability"]["width"] == pytest.approx(cs.instability_width(dd, near=2.0).width, rel=1e-9)
    assert [b["from"] for b in d["pd_branches"]["branches"]] == ["PD1", "PD2"]
    assert d["superharmonic"]["n_points"] == runner.DISTRIBUTED_SUPERHARMONIC_POINTS
    assert d["tongue"]["complete"] and d["tongue"]["tip"] is not None
    # no [optimization] table of its own: no optimization, and the page says why
    assert d["optimization"] is None and any("No design optimization" in n for n in d["notes"])
    page = write_report(res, tmp_path / "rep").read_text()
    assert "For the distributed rod the tongue is continued over xi" in page
    assert "For the distributed rod the period-2 branches are followed over" in page
