"""The ``cranksynth`` command line: orbit, response, simulate.

Run in-process through ``cli.main`` (a subprocess per test would cost about
a second of imports each).  Every number a command writes is compared with
the same computation through the Python API.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from cli_run import run
from rods import DEFAULT_ROD_TOML, SMALL_ROD_TOML

import cranksynth as cs
from cranksynth import cli

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def pairs(z):
    return [[float(np.real(m)), float(np.imag(m))] for m in np.asarray(z)]


def assert_png(path):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    import matplotlib.image

    img = matplotlib.image.imread(path)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100


# ---------------------------------------------------------------------------
# orbit
# ---------------------------------------------------------------------------


def test_orbit_json_matches_api(tmp_path, capsys):
    path = tmp_path / "orbit.json"
    rc, out, err = run(["orbit", "--case", 5, "--omega", 1.5, "--json", path], capsys)
    assert rc == 0, err
    data = json.loads(path.read_text())
    orb = cs.periodic_orbit(cs.case(5), omega=1.5)
    assert data["design"] == cs.case(5).as_dict()
    assert data["omega"] == orb.omega and data["k"] == 1
    assert data["period"] == orb.period
    assert data["amplitude"] == orb.amplitude
    assert data["stable"] is bool(orb.stable)
    assert data["multipliers"] == pairs(orb.multipliers)
    assert data["harmonics"] == orb.harmonics(6)[0].tolist()
    assert data["x0"] == orb.x0.tolist()
    assert data["t"] == orb.t.tolist() and data["v"] == orb.v.tolist()
    assert data["vdot"] == orb.vdot.tolist()
    # the summary names the amplitude and the multipliers
    assert f"{orb.amplitude:.8e}" in out
    assert "multipliers" in out


def test_orbit_json_to_stdout_is_pure_json(capsys):
    rc, out, err = run(["orbit", "--variant", "printed",
                        "--S", 0.5, "--xi", 0.01, "--mu2", 0.02, "--omega", 0.5,
                        "--json", "-"], capsys)
    assert rc == 0, err
    data = json.loads(out)
    orb = cs.periodic_orbit(cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed"), omega=0.5)
    assert data["amplitude"] == orb.amplitude
    assert data["multipliers"] == pairs(orb.multipliers)


def test_case_flag_is_overridden_by_explicit_flags(capsys):
    rc, out, err = run(["orbit", "--case", 8, "--mu2", 0.04, "--omega", 2.5, "--json", "-"], capsys)
    assert rc == 0, err
    d = json.loads(out)["design"]
    xi, S, _, mu3, mu4 = cs.TABLE_6_1[8]
    assert d == cs.Design(S=S, xi=xi, mu2=0.04, mu3=mu3, mu4=mu4, variant="printed").as_dict()


def test_orbit_k2_reports_the_repeated_period_one_orbit(capsys):
    rc, out, err = run(["orbit", "--case", 5, "--omega", 1.5, "--k", 2, "--json", "-"], capsys)
    assert rc == 0, err
    data = json.loads(out)
    orb = cs.periodic_orbit(cs.case(5), omega=1.5, k=2)
    assert data["k"] == 2 and data["period"] == orb.period
    assert math.isclose(data["period"], 2 * 2 * math.pi / 1.5, rel_tol=1e-15)
    assert data["period_one_repeated"] is True
    assert data["multipliers"] == pairs(orb.multipliers)


def test_orbit_plot_writes_png(tmp_path, capsys):
    path = tmp_path / "sub" / "orbit.png"
    rc, out, err = run(["orbit", "--case", 5, "--omega", 1.2, "--plot", path, "--quiet"], capsys)
    assert rc == 0, err
    assert out == ""
    assert_png(path)
    # atomic write: no temporary file left beside it
    assert [p.name for p in path.parent.iterdir()] == ["orbit.png"]


def test_convergence_failure_exits_1(monkeypatch, capsys):
    import cranksynth.core.collocation as col

    def fail(*a, **k):
        raise cs.ConvergenceError("collocation Newton did not converge", 3, [1.0, 0.5, 0.4])

    monkeypatch.setattr(col, "periodic_orbit", fail)
    rc, out, err = run(["orbit", "--variant", "printed", "--omega", 1.0], capsys)
    assert rc == 1
    assert err.count("\n") == 1 and "numerical failure" in err and "Traceback" not in err


# ---------------------------------------------------------------------------
# response
# ---------------------------------------------------------------------------


def test_response_json_and_table_match_api(tmp_path, capsys):
    path = tmp_path / "resp.json"
    rc, out, err = run(["response", "--case", 5, "--omega", 0.8, 1.1, "--json", path], capsys)
    assert rc == 0, err
    data = json.loads(path.read_text())
    br = cs.frequency_response(cs.case(5), omega=(0.8, 1.1))
    b = data["branch"]
    assert data["omega_range"] == [0.8, 1.1] and data["complete"] is True
    assert b["omega"] == br.omega.tolist()
    assert b["amplitude"] == br.amplitude.tolist()
    assert b["stable"] == br.stable.tolist()
    assert b["stop_reason"] == br.stop_reason
    got = [(p["kind"], p["label"], p["omega"], p["amplitude"], p["precision"]) for p in b["special_points"]]
    want = [(p.kind, p.label, p.omega, p.amplitude, p.precision) for p in br.special_points]
    assert got == want and len(want) >= 2
    assert data["pd_branches"] == []
    # the printed table: one row per special point, Omega to 9 decimals
    for sp in br.special_points:
        row = next(line for line in out.splitlines() if line.split()[:1] == [sp.label])
        assert f"{sp.omega:.9f}" in row


def test_response_pd_branches_json_and_plot(tmp_path, capsys):
    jpath, ppath = tmp_path / "r.json", tmp_path / "r.png"
    lo, hi = 1.7, 2.4
    rc, out, err = run(["response", "--case", 5, "--omega", lo, hi, "--pd-branches",
                        "--json", jpath, "--plot", ppath], capsys)
    assert rc == 0, err
    assert_png(ppath)
    data = json.loads(jpath.read_text())
    br = cs.frequency_response(cs.case(5), omega=(lo, hi))
    pds = br.points("PD")
    assert [p["label"] for p in data["branch"]["special_points"]] == [p.label for p in br.special_points]
    api = cs.period_doubled_branches(br, (lo, hi))
    assert len(data["pd_branches"]) == len(api) >= 1
    for entry, (pd, b2) in zip(data["pd_branches"], api, strict=True):
        assert entry["from"] == pd.label and entry["from_omega"] == pd.omega
        assert entry["branch"]["k"] == 2
        assert entry["branch"]["omega"] == b2.omega.tolist()
        assert entry["branch"]["amplitude"] == b2.amplitude.tolist()
        # the branch starts at its PD
        assert abs(entry["branch"]["omega"][0] - pd.omega) < 1e-9
    # against the continuation directly (nothing to trim in this short range)
    direct = cs.period_doubled_branch(pds[0], omega=(lo, hi),
                                      options=cs.ContinuationOptions(max_steps=500))
    assert data["pd_branches"][0]["branch"]["omega"] == direct.omega.tolist()
    assert "period-2 branch from PD1" in out


# ---------------------------------------------------------------------------
# simulate
# ---------------------------------------------------------------------------


def test_simulate_json_matches_api(capsys):
    rc, out, err = run(["simulate", "--case", 5, "--omega", 0.5, "--t-end", 30, "--json", "-"], capsys)
    assert rc == 0, err
    data = json.loads(out)
    tr = cs.simulate(cs.case(5), 0.5, t_end=30.0)
    assert data["t"] == tr.t.tolist() and data["v"] == tr.v.tolist()


# ---------------------------------------------------------------------------
# bad input: exit 2, one line naming the parameter
# ---------------------------------------------------------------------------

OMEGA = {"orbit": ["--omega", 1.0], "response": ["--omega", 0.5, 1.5],
         "simulate": ["--omega", 1.0, "--t-end", 10]}


@pytest.mark.parametrize("command", ["orbit", "response", "simulate"])
@pytest.mark.parametrize("flags, name", [
    (["--xi", 1.5], "xi"),
    (["--xi", 0], "xi"),
    (["--S", -1], "S"),
    (["--mu2", "nan"], "mu2"),
    (["--case", 28], "--case"),
])
def test_bad_design_exits_2_naming_the_parameter(command, flags, name, capsys):
    rc, out, err = run([command, *flags, *OMEGA[command]], capsys)
    assert rc == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"cranksynth: error: {name}=")


@pytest.mark.parametrize("argv", [
    ["orbit", "--omega", 0],
    ["orbit", "--omega", -1.0],
    ["simulate", "--omega", 0],
    ["response", "--omega", 0, 3.0],
    ["response", "--omega", 2.0, 1.0],
    ["response", "--omega", 0.4, 0.4],
    ["tongue", "--near", 2.0, "--omega", 2.1, 1.9],
])
def test_bad_omega_exits_2(argv, capsys):
    import time

    # refused before anything is computed (the exact rod's mode count would solve orbits first)
    t0 = time.process_time()
    rc, out, err = run(argv, capsys)
    assert rc == 2 and time.process_time() - t0 < 1.0
    assert err.count("\n") == 1 and "omega" in err and "Traceback" not in err


@pytest.mark.parametrize("command", ["orbit", "response", "simulate"])
def test_missing_omega_exits_2(command, capsys):
    rc, out, err = run([command, "--case", 5], capsys)
    assert rc == 2
    assert err.count("\n") == 1 and "--omega" in err


def test_response_needs_two_omegas(capsys):
    rc, out, err = run(["response", "--variant", "printed", "--omega", 1.0], capsys)
    assert rc == 2 and err.count("\n") == 1 and "--omega" in err


def test_case_and_physical_conflict(tmp_path, capsys):
    rod = tmp_path / "rod.toml"
    rod.write_text("[rod]\nL = 0.25\nr = 0.0125\nE = 210e9\nI = 1.0667e-10\nA = 8e-5\n"
                   "rho = 7850.0\nm_slider = 0.0785\n")
    rc, out, err = run(["orbit", "--physical", rod, "--case", 5, "--omega", 1.0], capsys)
    assert rc == 2 and err.startswith("cranksynth: error: --case=")


def test_bad_k_exits_2(capsys):
    rc, out, err = run(["orbit", "--variant", "printed", "--omega", 1.0, "--k", 0], capsys)
    assert rc == 2 and "--k" in err


# ---------------------------------------------------------------------------
# issue 14: SI results, validity notes, --version, examples, --csv
# ---------------------------------------------------------------------------

ROD_TOML = DEFAULT_ROD_TOML + "allowable = 250e6\n"


@pytest.fixture
def rod_file(tmp_path):
    f = tmp_path / "rod.toml"
    f.write_text(ROD_TOML)
    return f


def test_version(capsys):
    rc, out, err = run(["--version"], capsys)
    assert rc == 0 and out.strip() == f"cranksynth {cs.__version__}"


def test_python_dash_m_cranksynth_is_the_command():
    """`python -m cranksynth` runs main (`python -m cranksynth.cli` is run by the Ctrl-C tests of
    test_files_and_errors.py): a bad flag is main's one line and exit 2 (one process: about a
    second of CPU for its imports)."""
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "cranksynth", "orbit", "--nope"], capture_output=True,
                       text=True, timeout=60, check=False)
    assert p.returncode == 2 and p.stdout == "", p
    assert p.stderr == "cranksynth: error: unrecognized arguments: --nope\n", p


def test_each_command_has_its_own_examples(capsys):
    helps = {}
    for cmd in cli.COMMANDS:
        rc, out, _ = run([cmd, "--help"], capsys)
        assert rc == 0
        helps[cmd] = out.split("examples:", 1)[1] if "examples:" in out else ""
        assert f"cranksynth {cmd}" in helps[cmd], cmd
    assert len(set(helps.values())) == len(helps)
    rc, out, _ = run(["orbit", "--help"], capsys)
    assert "LO HI" not in out and "one value" in out
    rc, out, _ = run(["--help"], capsys)
    assert "``" not in out                      # no reStructuredText on the terminal


def test_orbit_in_si_units_with_stresses(rod_file, capsys):
    rc, out, err = run(["orbit", "--variant", "printed",
                        "--physical", rod_file, "--rpm", 3000, "--json", "-"], capsys)
    assert rc == 0, err
    data = json.loads(out)
    d, sc = cs.Design.from_physical(L=0.5, r=0.005, E=210e9, I=1.0666666666666667e-10, A=8.0e-5, rho=7850.0,
                                    m_slider=0.157, mu_c=3.56e7, allowable=250e6, variant="printed")
    orb = cs.periodic_orbit(d, sc.omega_from_rpm(3000.0))
    st = cs.peak_stress(orb, sc)
    assert data["rpm"] == pytest.approx(3000.0, rel=1e-12)
    assert data["amplitude_mm"] == pytest.approx(1e3 * 0.5 * orb.amplitude, rel=1e-12)
    assert data["stress"]["bending_mpa"] == pytest.approx(st.bending / 1e6, rel=1e-12)
    assert data["stress"]["safety_factor"] == pytest.approx(250e6 / st.combined, rel=1e-12)
    rc, out, err = run(["orbit", "--variant", "printed", "--physical", rod_file, "--rpm", 3000], capsys)
    assert f"max|v_mid| = {1e3 * 0.5 * orb.amplitude:.4g} mm" in out
    assert f"bending {st.bending / 1e6:.4g} MPa" in out and f"safety factor {250e6 / st.combined:.3g}" in out
    assert "Euler load" in out and "validity" not in out


def test_amplitudes_beyond_the_validity_bound_are_flagged(rod_file, capsys):
    rc, out, err = run(["orbit", "--variant", "printed", "--physical", rod_file, "--omega", 0.93], capsys)
    assert rc == 0
    assert "exceeds the model's validity bound 0.02" in out
    rc, out, err = run(["response", "--variant", "printed",
                        "--physical", rod_file, "--omega", 0.8, 1.1], capsys)
    assert rc == 0 and "period-1 max|v|/L" in out and "exceeds the model's validity bound" in out
    # the unstable band between the folds, from the located points, in rpm
    assert "unstable: LP2 Omega 0.9068447" in out and "to LP1 Omega 0.9385442" in out


def test_response_csv_has_every_point_and_every_special_point(tmp_path, capsys):
    path = tmp_path / "r.csv"
    rc, out, err = run(["response", "--case", 5, "--omega", 0.8, 1.1, "--csv", path, "--quiet"], capsys)
    assert rc == 0, err
    import csv

    rows = list(csv.DictReader(path.open()))
    br = cs.frequency_response(cs.case(5), omega=(0.8, 1.1))
    plain = [r for r in rows if not r["type"]]
    special = [r for r in rows if r["type"]]
    assert len(plain) == len(br) and len(special) == len(br.special_points)
    assert [float(r["omega"]) for r in plain] == br.omega.tolist()
    for r, sp in zip(special, br.special_points, strict=True):
        assert (r["type"], r["label"], float(r["omega"])) == (sp.kind, sp.label, sp.omega)
        # each special point follows the branch point before it
        assert rows[rows.index(r) - 1]["point"] == str(sp.index) or rows[rows.index(r) - 1]["type"]
    assert rows[0]["rpm"] == "" and rows[0]["stable"] in ("True", "False")


def test_reproduce_list(capsys):
    rc, out, err = run(["reproduce", "--list"], capsys)
    assert rc == 0 and "table_6_2" in out


PROBLEM_TINY_SLIDER = f"""
name = "a slider too light"
[rod]
{SMALL_ROD_TOML}[variables]
S = [0.0, 0.01]
[objective]
type = "superharmonic_amplitude"
order = 2
omega = 0.5
"""


def test_optimize_gives_the_optimum_as_hardware_and_flags_a_slider_lighter_than_its_pin(tmp_path, capsys):
    f = tmp_path / "p.toml"
    f.write_text(PROBLEM_TINY_SLIDER)
    rc, out, err = run(["optimize", f], capsys)
    assert rc == 0, err
    res = cs.optimize(cs.DesignProblem.from_toml(str(f)))
    m_slider = res.design.S * 7850.0 * 8.0e-5 * 0.25
    assert f"slider {1e3 * m_slider:.4g} g" in out and "crank radius 12.5 mm" in out
    pin = 7850.0 * math.pi / 4 * 0.004**2 * 0.02          # a steel pin of 4 mm diameter, 20 mm long
    assert m_slider < pin and "WARNING: slider mass" in out and f"{1e3 * pin:.3g} g" in out
    # the former table name still reads, with a note
    f.write_text(PROBLEM_TINY_SLIDER.replace("[rod]", "[physical]"))
    rc, out, err = run(["optimize", f, "--method", "scp"], capsys)
    notes = [line for line in err.splitlines() if line.startswith("cranksynth: note:")]
    assert rc == 0 and len(notes) == 1 and "[physical] table is now called [rod]" in notes[0]
