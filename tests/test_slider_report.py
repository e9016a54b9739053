"""The slider force in study files and in the report's verdict and operating section.

Independent references: the Design of a study file's ``[rod]`` with a ``[rod.slider_force]``
table against ``Design.from_physical`` called directly with the force in N (pressure times
pi bore^2 / 4); the report's buckling ratio against the largest compression of
``peak_stress`` on an orbit computed here, over Engesser's closed-form load of the
shear-flexible pinned rod P_E / (1 + P_E / (k' G A)) from the rod's SI numbers (E, I, L,
A, G = E / (2 (1 + nu)), the rectangle's k' = 10 (1 + nu) / (12 + 11 nu)); the crank angles
against ``StressResult.crank_angle_deg`` of the same peaks; every data-key span of the
rendered sections against the data it was rendered from.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

import cranksynth as cs
from cranksynth.errors import ParameterError
from cranksynth.report import sections
from cranksynth.report._html import lookup
from cranksynth.report.data import from_data
from cranksynth.rod.slider import SliderForce
from cranksynth.rod.units import units_of
from cranksynth.study import load_study_file, runner, study_spec
from cranksynth.study.spec import design_of, load_rod_file, study_problem

EXAMPLE = Path(__file__).parent.parent / "examples" / "compressor_gas_rod.toml"

#: The SI rod of the tests (the example's rod: steel, 250 mm, 20 mm x 4 mm, 12.5 mm crank).
ROD = dict(L=0.25, r=0.0125, E=210e9, I=1.0666666666666667e-10, A=8e-5, rho=7850.0, m_slider=0.0785,
           mu_c=8.9e6)
ROD_TOML = "\n".join(f"{k} = {v!r}" for k, v in ROD.items())
ANGLES = [0, 90, 180, 270, 360]
PRESSURE = [8e5, 1e5, 0.0, 2e5, 8e5]            # Pa, gauge
BORE = 0.03


def _study_file(tmp_path: Path, model: str = 'model = "distributed"\n', table: str | None = None,
                top: str = "") -> Path:
    table = table if table is not None else (f"bore = {BORE}\ncrank_angle_deg = {ANGLES}\n"
                                             f"pressure = {PRESSURE}\n")
    path = tmp_path / "rod_study.toml"
    path.write_text(f"{top}[rod]\n{ROD_TOML}\n{model}\n[rod.slider_force]\n{table}\n"
                    "[operating]\nrpm = 2400.0\n")
    return path


def _api_design() -> tuple[cs.Design, cs.RodUnits]:
    area = math.pi * BORE**2 / 4
    return cs.Design.from_physical(**ROD, model="distributed",
                                   slider_force=SliderForce(ANGLES, [area * p for p in PRESSURE]))


def test_study_file_slider_force_gives_the_api_design(tmp_path):
    path = _study_file(tmp_path)
    raw, problem = load_study_file(str(path))
    assert problem is None
    d, sc = design_of(study_spec(raw))
    ref, ref_sc = _api_design()
    assert d == ref and sc == ref_sc
    assert d.slider_force is not None
    assert d.slider_force.force[0] == pytest.approx(math.pi * BORE**2 / 4 * 8e5 / sc.force, rel=1e-13)
    # the same study file as a rod file (--physical) keeps the force
    d2, _ = load_rod_file(str(path))
    assert d2 == ref
    # the top-level variant selects the distributed rod as model = "distributed" does
    path = _study_file(tmp_path, model="", top='variant = "distributed"\n')
    assert design_of(study_spec(load_study_file(str(path))[0]))[0] == ref


@pytest.mark.parametrize("model, top", [("", 'variant = "consistent"\n'), ("", 'variant = "printed"\n'),
                                        ("", 'variant = "galerkin"\n')])
def test_study_file_slider_force_refused_for_the_single_mode_rods(model, top, tmp_path):
    path = _study_file(tmp_path, model=model, top=top)
    with pytest.raises(ParameterError, match=r"rod\.slider_force.*distributed") as err:
        load_study_file(str(path))
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("table, key", [
    (f"bore = {BORE}\ncrank_angle_deg = {ANGLES}\npressure = [8e5, 1e5, 0, 2e5, 7e5]\n",
     "rod.slider_force.pressure"),
    (f"crank_angle_deg = {ANGLES}\nforce = [1, 2, 3]\n", "rod.slider_force.force"),
    (f"crank_angle_deg = {ANGLES}\nforce = [1, 2, 3, 4, 1]\narea = 1e-3\n", "rod.slider_force.area"),
    (f"crank_angle_deg = {ANGLES}\nforce = [1, 2, 3, 4, 1]\nboer = 1e-3\n", "rod.slider_force.boer"),
])
def test_cli_report_bad_study_slider_force_exit_2_one_line(table, key, tmp_path, capsys):
    from cli_run import run

    path = _study_file(tmp_path, table=table)
    rc, _, err = run(["report", path, "--out", tmp_path / "rep"], capsys)
    assert rc == 2 and err.count("\n") == 1 and f"{key}=" in err and "Traceback" not in err
    assert not (tmp_path / "rep").exists()


def test_a_study_optimization_of_a_rod_with_a_slider_force_keeps_the_force(tmp_path):
    """The problem's base is the study's design with its force, scaled from N as
    Design.from_physical scales it; the variables change S and xi, not the force."""
    path = _study_file(tmp_path)
    path.write_text(path.read_text() + '[optimization]\nvariables = {S = [0.2, 0.8], xi = [0.03, 0.07]}\n'
                    'objective = {type = "peak_amplitude", omega = [0.25, 0.28]}\n')
    raw, _ = load_study_file(str(path))
    spec = study_spec(raw)
    design, _ = design_of(spec)
    prob = study_problem(spec, design)
    api, _ = _api_design()
    assert prob.base == design and prob.base.slider_force == api.slider_force
    assert prob.names == ("S", "xi")
    moved = prob.design([0.3, 0.06])
    assert (moved.S, moved.xi) == (0.3, 0.06) and moved.slider_force == api.slider_force


def test_a_problem_files_rod_takes_a_slider_force_in_the_exact_and_distributed_rod_only(tmp_path, capsys):
    from cli_run import run

    from cranksynth.analysis.design import DesignProblem

    body = (f"crank_angle_deg = {ANGLES}\nforce = [1, 2, 3, 4, 1]\n[variables]\nS = [0.2, 0.8]\n"
            '[objective]\ntype = "peak_amplitude"\nomega = [0.25, 0.28]\n')
    path = tmp_path / "problem.toml"
    path.write_text(f"[rod]\n{ROD_TOML}\nmodel = \"distributed\"\n[rod.slider_force]\n{body}")
    prob = DesignProblem.from_toml(str(path))
    api, _ = cs.Design.from_physical(**ROD, model="distributed",
                                     slider_force=SliderForce(ANGLES, [1, 2, 3, 4, 1]))
    assert prob.base == api
    # no model: the default, the exact rod, which has the force too
    path.write_text(f"[rod]\n{ROD_TOML}\n[rod.slider_force]\n{body}")
    exact, _ = cs.Design.from_physical(**ROD, slider_force=SliderForce(ANGLES, [1, 2, 3, 4, 1]))
    assert DesignProblem.from_toml(str(path)).base == exact and exact.variant == "exact"
    # the dissertation's single-mode form has none
    path.write_text(f"[rod]\n{ROD_TOML}\nvariant = \"printed\"\n[rod.slider_force]\n{body}")
    rc, _, err = run(["optimize", path], capsys)
    assert rc == 2 and err.count("\n") == 1 and "rod.slider_force=" in err and "distributed rod" in err


def test_a_problem_whose_eta_bound_buckles_the_rod_under_its_force_is_refused():
    from cranksynth.analysis import design as dz

    force = SliderForce((0.0, 120.0, 240.0, 360.0), (0.0, 0.09, 0.0, 0.0))
    d = cs.Design(S=0.5, xi=0.03, mu2=0.02, eta=0.01, alpha2=3.06, slider_force=force)
    # Engesser's load 1/(pi^2 (1 + pi^2 alpha2 eta^2)) reaches 0.09 at eta = 0.0613
    eta_max = math.sqrt((1 / (math.pi**2 * 0.09) - 1) / (math.pi**2 * 3.06))
    ok = dz.DesignProblem(base=d, variables={"eta": (0.005, 0.99 * eta_max)},
                          objective=dz.superharmonic_amplitude(2, 0.5))
    assert ok.names == ("eta",)
    with pytest.raises(ParameterError, match="^eta=.*slider force") as err:
        dz.DesignProblem(base=d, variables={"eta": (0.005, 1.01 * eta_max)},
                         objective=dz.superharmonic_amplitude(2, 0.5))
    assert "\n" not in str(err.value)


def test_cli_tolerance_refuses_a_study_files_slider_force(tmp_path, capsys):
    from cli_run import run

    path = _study_file(tmp_path)
    rc, _, err = run(["tolerance", "--physical", path, "--rpm", 2400, "--tol", "m_slider=2g", "--n", 4],
                     capsys)
    assert rc == 2 and err.count("\n") == 1 and "slider_force" in err and "Traceback" not in err


def engesser_load(rod: dict, nu: float = 0.3) -> float:
    """P_E / (1 + P_E / (k' G A)) [N]: the pinned shear-flexible rod's buckling load under an end
    force, with steel's nu and the rectangle's shear coefficient (from_physical's defaults)."""
    p_e = math.pi**2 * rod["E"] * rod["I"] / rod["L"] ** 2
    G = rod["E"] / (2 * (1 + nu))
    k = 10 * (1 + nu) / (12 + 11 * nu)
    return p_e / (1 + p_e / (k * G * rod["A"]))


def _spans_equal_data(html: str, data: dict) -> int:
    spans = re.findall(r'data-key="([^"]+)" data-fmt="([^"]+)">([^<]*)<', html)
    for key, fmt, text in spans:
        v = lookup(data, key)
        if fmt == "none":
            assert v is None, key
        elif fmt == "str":
            assert text == str(v).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;"), key
        elif fmt.startswith("bool:"):
            yes, no = fmt[5:].split("|")
            assert text == (yes if v else no), key
        else:
            assert text == format(v, fmt), key
    return len(spans)


@pytest.fixture(scope="module")
def operating_run():
    """The example's study run through its design, operating and verdict sections (no response:
    the verdict's margins are then empty, its stress numbers are the operating section's)."""
    raw, _ = load_study_file(str(EXAMPLE))
    return operating_sections(raw)


def operating_sections(raw: dict) -> runner.StudyRun:
    """A study file's content run through its design, operating and verdict sections over the
    band Omega 0.25..0.28 (the example's operating speed), without an optimization."""
    spec = study_spec({**raw, "optimization": False, "response": {"omega": [0.25, 0.28]},
                       "harmonics": {"omega": [0.25, 0.28, 3]}})
    design, scales = design_of(spec)
    run = runner.StudyRun(spec=spec, design=design, scales=scales, units=units_of(scales), lo=0.25,
                          hi=0.28, near=float(spec["instability"]["near"]),
                          problem=study_problem(spec, design),
                          data={"notes": [], "title": "", "description": ""}, objects={"design": design},
                          start=design)
    run.bar = runner._Steps([], False)
    runner.section_design(run)
    runner.section_operating(run)
    runner.section_verdict(run)
    return run


@pytest.mark.slow
def test_report_buckling_ratio_and_crank_angles_are_peak_stress_s(operating_run):
    run = operating_run
    rod = {k: v for k, v in run.spec["rod"].items() if k != "slider_force"}
    st_data = run.data["operating"]["stress"]
    assert run.data["verdict"]["stress"] == st_data
    # an orbit computed here, at the example's operating speed
    w = run.scales.omega_from_rpm(2400.0)
    assert run.data["operating"]["omega"] == pytest.approx(w, rel=1e-12)
    st = cs.peak_stress(cs.periodic_orbit(run.design, w), run.scales)
    load = engesser_load(rod)
    assert st_data["buckling_load"] == pytest.approx(load, rel=1e-12)
    assert st_data["buckling_ratio"] == pytest.approx(st.compression_force / load, rel=1e-9)
    f_max, f_deg = run.design.slider_force.largest()
    assert st_data["gas_force_max"] == pytest.approx(f_max * run.scales.force, rel=1e-12)
    assert st_data["gas_force_crank_deg"] == pytest.approx(f_deg % 360, abs=1e-9)
    assert f"at most {st_data['gas_force_max']:.4g} N" in run.data["description"]
    # gas plus inertia: near the outer dead centre, where the gas force peaks, the decelerating
    # piston and rod pull on the rod, at most (m_slider + rho A L) r omega^2 (1 + xi) (rigid bodies);
    # the compression never exceeds the gas force over cos(phi) there
    w_si = 2400.0 * 2 * math.pi / 60
    pull = (rod["m_slider"] + rod["rho"] * rod["A"] * rod["L"]) * rod["r"] * w_si**2 * (1 + run.design.xi)
    gas = st_data["gas_force_max"]
    assert gas - pull < st.compression_force < gas / math.sqrt(1 - run.design.xi**2)
    for peak in ("bending", "combined", "compression"):
        assert st_data[f"{peak}_crank_deg"] == pytest.approx(st.crank_angle_deg(getattr(st, f"{peak}_t")),
                                                             abs=1e-9), peak
    assert st_data["combined_mpa"] == pytest.approx(st.combined / 1e6, rel=1e-9)
    assert st_data["bending_mpa"] == pytest.approx(st.bending / 1e6, rel=1e-9)
    # the page shows each of them, every span equal to the data
    data = json.loads(json.dumps(run.data))
    r = from_data(data)
    html = sections._gas_load_text(r.verdict.stress) + sections.section_operating(r, {})
    keys = set(re.findall(r'data-key="([^"]+)"', html))
    for k in ("combined_mpa", "buckling_ratio", "buckling_load", "bending_crank_deg", "combined_crank_deg",
              "compression_crank_deg", "gas_force_max"):
        assert f"verdict.stress.{k}" in keys and f"operating.stress.{k}" in keys, k
    assert _spans_equal_data(html, data) > 20



@pytest.mark.parametrize("ratio, refused", [(1.02, True), (0.98, False)])
def test_verdict_is_not_ok_when_the_compression_reaches_the_buckling_load(ratio, refused):
    from cranksynth.study import verdict as vd

    stress = {"buckling_ratio": ratio, "valid": True, "safety_factor": None}
    v = vd.verdict({"operating": {"omega": 0.3, "stable": True, "stress": stress}, "margins": []})
    assert (v["status"] == "not ok") is refused
    assert any("buckling load" in r for r in v["reasons"]) is refused


def test_a_four_stroke_gas_force_peak_is_placed_within_its_720_deg_cycle():
    from types import SimpleNamespace

    ang = list(range(0, 721, 30))
    force = [1000.0 * math.exp(-((a - 370.0) / 40.0) ** 2) for a in ang]
    force[-1] = force[0]
    d, sc = cs.Design.from_physical(**ROD, model="distributed", slider_force=SliderForce(ang, force))
    peak, angle = d.slider_force.largest()
    assert 360.0 < angle < 380.0
    # the operating section's numbers (no compression: only the gas force's are read here)
    data = runner.gas_load_data(d, sc, SimpleNamespace(compression_force=None))
    assert data["gas_force_crank_deg"] == pytest.approx(angle, abs=1e-12)
    assert data["gas_force_max"] == pytest.approx(peak * sc.force, rel=1e-14)
