"""The exact rod as the default model of every answer, and its mode count chosen by
convergence (cranksynth.rod.modal.mode_count), against direct responses with more modes."""

import json
from pathlib import Path

import pytest
from cli_run import run

import cranksynth as cs
from cranksynth.rod.modal import ModeCountStatus
from cranksynth.study import design_of, load_rod_file, study_spec

ROOT = Path(__file__).resolve().parents[1]
CASE5 = {"S": 0.5, "xi": 0.01, "mu2": 0.02}


def amplitude(modes: int, omega: float) -> float:
    """max|v|/L of the exact rod's cold orbit with ``modes`` modes (the direct reference)."""
    return cs.periodic_orbit(cs.Design(**CASE5, variant="exact", modes=modes), omega).amplitude


@pytest.mark.slow
def test_one_more_mode_alone_would_pass_falsely():
    # the even-mode trap: at Omega 2.5 mode 2 barely moves the mid-span, mode 3 adds 2.3 %
    a1, a2, a3 = (amplitude(n, 2.5) for n in (1, 2, 3))
    assert abs(a2 - a1) < 1e-4 < abs(a3 - a1)
    mc = cs.mode_count(cs.Design(**CASE5), omega=2.5, cap=3)
    # N = 1 is refused (N + 2 moves it), so the cap of 3 is reached, and said so
    assert mc.status is ModeCountStatus.CAP_REACHED and not mc.converged
    assert (mc.modes, mc.compared, mc.design.modes) == (3, (1, 2, 3), 3)
    assert mc.response_change == pytest.approx(abs(a3 - a1), rel=1e-9)
    assert "NOT converged" in mc.summary() and "the cap" in mc.summary()


@pytest.mark.slow
def test_mode_count_at_one_speed_is_the_smallest_n_that_two_more_modes_confirm():
    a = {n: amplitude(n, 2.5) for n in range(1, 6)}
    mc = cs.mode_count(cs.Design(**CASE5), omega=2.5)
    assert mc.converged and mc.modes == 3 and mc.compared == (1, 2, 3, 4, 5)
    assert mc.response_change == pytest.approx(max(abs(a[4] - a[3]), abs(a[5] - a[3])), rel=1e-9)
    assert mc.response_change <= 1e-4
    # N = 2 is not enough: mode 3 moves it (so 3 is the smallest)
    assert abs(a[3] - a[2]) > 1e-4
    # started from the default, as the report does: three orbits, the same N
    assert cs.mode_count(cs.Design(**CASE5), omega=2.5, start=3).compared == (3, 4, 5)


@pytest.mark.slow
def test_mode_count_over_a_range_against_five_modes():
    d = cs.Design(**CASE5)
    mc = cs.mode_count(d, omega=(1.6, 2.5))
    assert mc.converged and mc.modes == 3
    five = cs.frequency_response(d.replace(modes=5), omega=(1.6, 2.5))
    two = cs.frequency_response(d.replace(modes=2), omega=(1.6, 2.5))
    pd5 = [sp.omega for sp in five.points("PD")]
    assert len(pd5) == 2 and [p.kind for p in mc.points] == ["PD", "PD"]
    assert [p.omega for p in mc.points] == pytest.approx(pd5, abs=1e-4)
    assert mc.point_change <= 1e-4 and mc.response_change <= 1e-4
    for w in (1.7, 2.0, 2.5):
        assert abs(amplitude(3, w) - amplitude(5, w)) <= 1e-4
    # N = 1 and 2 are not enough over this range: a PD of N = 1 and N = 2's response at 2.5 move
    one = cs.frequency_response(d.replace(modes=1), omega=(1.6, 2.5))
    pairs = zip(one.points("PD"), five.points("PD"), strict=True)
    assert max(abs(a.omega - b.omega) for a, b in pairs) > 1e-4
    assert len(two.points("PD")) == 2 and abs(amplitude(2, 2.5) - amplitude(4, 2.5)) > 1e-4


@pytest.mark.parametrize("kw,name", [
    ({"design": cs.Design(**CASE5, variant="printed")}, "design"),
    ({"omega": (2.0, 1.0)}, "omega"), ({"omega": 0.0}, "omega"), ({"omega": "2"}, "omega"),
    ({"omega": (1.0, 2.0, 3.0)}, "omega"), ({"cap": 2}, "cap"), ({"cap": 9}, "cap"),
    ({"tolerance": 0.0}, "tolerance"), ({"start": 4}, "start"),
])
def test_mode_count_bad_input(kw, name):
    args = {"design": cs.Design(**CASE5), "omega": 2.5, **kw}
    with pytest.raises(cs.ParameterError) as exc:
        cs.mode_count(**args)
    assert exc.value.name == name


def test_rod_and_study_files_default_to_the_exact_rod(tmp_path):
    d, _ = load_rod_file(str(ROOT / "examples" / "engine_rod.toml"))
    assert (d.variant, d.modes) == ("exact", cs.params.DEFAULT_MODES)
    d, _ = design_of(study_spec({"design": dict(CASE5)}))
    assert (d.variant, d.modes) == ("exact", cs.params.DEFAULT_MODES)
    d, _ = design_of(study_spec({"design": dict(CASE5), "variant": "printed"}))
    assert (d.variant, d.modes) == ("printed", 1)
    rod = tmp_path / "rod.toml"
    rod.write_text("modes = 2\n" + (ROOT / "examples" / "engine_rod.toml").read_text())
    d, _ = load_rod_file(str(rod))
    assert (d.variant, d.modes) == ("exact", 2)


def test_cli_states_the_model(capsys, tmp_path):
    rc, out, _ = run(["orbit", "--omega", 2.5, "--modes", 3], capsys)
    assert rc == 0 and out.splitlines()[0] == "model: the exact rod with N = 3 modes (modes as given)"
    # the same orbit as the API's default design
    amp = float(out.splitlines()[1].split("max|v| = ")[1].split(",")[0])
    assert amp == pytest.approx(cs.periodic_orbit(cs.Design(**CASE5), 2.5).amplitude, rel=1e-8)
    rc, out, _ = run(["orbit", "--omega", 2.5, "--variant", "printed"], capsys)
    assert rc == 0
    assert out.splitlines()[0] == "model: the dissertation's equation (4.21) as printed (one mode)"
    rc, out, _ = run(["modal", "--omega", 0.1, 1.0, "--samples", 4], capsys)
    assert rc == 0 and out.splitlines()[0].startswith("model: the exact rod with N = 3 modes (the modes")
    rc, out, _ = run(["sweep", "--omega", 0.5, "--grid", "S=0.4,0.5", "--serial", "--modes", 1], capsys)
    assert rc == 0 and out.splitlines()[0].startswith("model: the exact rod with N = 1 modes (not chosen")


@pytest.mark.parametrize("modes,variant,flag", [(9, None, "--modes"), (0, "exact", "--modes"),
                                                (3, "printed", "--variant")])
def test_cli_bad_modes_name_the_flag(capsys, modes, variant, flag):
    argv = ["orbit", "--omega", 1.5, "--modes", modes] + ([] if variant is None else ["--variant", variant])
    rc, out, err = run(argv, capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and flag in err and "Traceback" not in err


@pytest.mark.slow
def test_cli_commands_choose_n_by_convergence_over_their_speeds(capsys, tmp_path):
    for argv, where in ((["orbit", "--omega", 2.5], "Omega 2.5"),
                        (["simulate", "--omega", 2.5, "--t-end", 20], "Omega 2.5"),
                        (["response", "--omega", 2.4, 2.8], "Omega 2.4..2.8"),
                        (["tongue", "--omega", 1.7, 2.4, "--range", 0.005, 0.02], "Omega 1.7..2.4")):
        rc, out, err = run(argv, capsys)
        assert rc == 0, err
        line = out.splitlines()[0]
        assert line.startswith(f"model: the exact rod with N = 3 modes (converged over {where}:")
    path = tmp_path / "o.json"
    rc, _, _ = run(["orbit", "--omega", 2.5, "--json", path], capsys)
    model = json.loads(path.read_text())["model"]
    assert (model["modes"], model["status"], model["compared"]) == (3, "converged", [1, 2, 3, 4, 5])


@pytest.mark.slow
def test_the_default_report_states_the_exact_rod_and_its_n(tmp_path):
    from cranksynth.report import write_report
    from cranksynth.study import run_study

    res = run_study(quick=True, progress=False)
    model = res.data["model"]
    assert res.data["design"]["variant"] == "exact"
    # N = 3 checked at the operating speed with 4 and 5 modes, as the page says
    assert (model["modes"], model["status"], model["compared"]) == (3, "converged", [3, 4, 5])
    w = res.data["range"]["operating_omega"]
    assert model["omega"] == [w, w]
    d = res.objects["design"]
    assert (d.variant, d.modes) == ("exact", 3)
    # the modal check's N = 3 is the study's own response and interval, not a second computation
    mc = res.objects["modal_convergence"]
    assert mc.branches[3] is res.objects["branch"] and mc.widths[3] is res.objects["instability"]
    a = {n: cs.periodic_orbit(d.replace(modes=n), w).amplitude for n in (3, 4, 5)}
    assert max(abs(a[4] - a[3]), abs(a[5] - a[3])) == pytest.approx(model["response_change"], rel=1e-9)
    assert model["response_change"] <= 1e-4
    page = write_report(res, tmp_path / "r").read_text()
    assert "the exact rod with N = 3 modes (converged over Omega" in page
    assert "at the operating speed only" in page
