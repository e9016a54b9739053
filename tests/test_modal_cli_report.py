"""The N-mode rod through the CLI and the report: `cranksynth modal`, --modes, the
report's modal section (Campbell crossings, modal convergence, the operating check)."""

import contextlib
import io
import json

import numpy as np
import pytest

import cranksynth as cs
from cranksynth import cli
from cranksynth.study import run_study, verdict


def run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = cli.main(argv)
    return rc, out.getvalue(), err.getvalue()


def test_modal_crossings_are_the_pinned_beam_orders(tmp_path):
    """Case 5 (xi = 0.01): the averaged frequencies stay within O(xi^2) of n^2, so order k
    meets mode j at Omega = j^2 / k; every such crossing in (0.3, 5) is found, no other."""
    path = tmp_path / "m.json"
    rc, out, err = run(["modal", "--case", "5", "--omega", "0.3", "5", "--json", str(path), "--quiet"])
    assert rc == 0, err
    data = json.loads(path.read_text())
    expect = sorted((j * j / k, k, j) for k in (1, 2, 3, 4) for j in (1, 2) if 0.3 < j * j / k < 5)
    got = sorted((c["omega"], c["order"], c["mode"]) for c in data["crossings"])
    assert [(k, j) for _, k, j in got] == [(k, j) for _, k, j in expect]
    for (w, _, _), (w0, _, _) in zip(got, expect, strict=True):
        assert w == pytest.approx(w0, rel=1e-3)
    # the crossings are where k Omega meets the frequency, to the root finder's tolerance
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, mu3=0.0, mu4=0.0, modes=2, variant="galerkin")
    for c in data["crossings"]:
        f = cs.natural_frequencies(d, c["omega"])[c["mode"] - 1]
        assert c["order"] * c["omega"] == pytest.approx(f, abs=1e-9)
    assert [c["modelled"] for c in data["crossings"]] == [c["mode"] == 1 for c in data["crossings"]]


def test_modal_convergence_cli_matches_the_api():
    rc, out, err = run(["modal", "--case", "5", "--omega", "1.5", "2.6", "--convergence", "2",
                        "--orders", "2", "--json", "-", "--quiet"])
    assert rc == 0, err
    data = json.loads(out)
    conv = cs.modal_convergence(cs.case(5), omega=(1.5, 2.6), modes=(1, 2), near=2.0)
    labels = [r["label"] for r in data["convergence"]["rows"]]
    assert labels == [r["label"] for r in conv.rows] and "PD1" in labels
    for row, ref in zip(data["convergence"]["rows"], conv.rows, strict=True):
        assert row["omega"]["2"] == pytest.approx(ref["omega"]["2"], abs=1e-9)


@pytest.mark.parametrize("argv, field", [
    (["modal", "--case", "5", "--convergence", "1"], "--convergence"),
    (["orbit", "--case", "5", "--omega", "1", "--modes", "13"], "--modes"),
    (["orbit", "--case", "5", "--omega", "1", "--modes", "2", "--variant", "printed"], "--variant"),
    (["simulate", "--modes", "2", "--omega", "0.5", "--t-end", "10", "--v0", "0.01"], "--v0"),
    (["simulate", "--modes", "2", "--omega", "0.5", "--t-end", "10", "--x0", "0", "0"], "--x0"),
    (["modal", "--case", "5", "--orders", "0"], "--orders"),
])
def test_bad_modal_flags_are_one_line_errors(argv, field):
    rc, out, err = run(argv)
    assert rc == 2
    assert err.count("\n") == 1 and field in err


def test_orbit_with_modes_has_2n_multipliers():
    rc, out, err = run(["orbit", "--case", "5", "--omega", "0.5", "--modes", "3", "--json", "-"])
    assert rc == 0, err
    data = json.loads(out)
    # --modes without --variant: the exact rod with that many modes (the case's parameters)
    ref = cs.periodic_orbit(cs.case(5).replace(modes=3, variant="exact"), 0.5)
    assert len(data["multipliers"]) == 6
    assert data["amplitude"] == pytest.approx(ref.amplitude, rel=1e-10)


@pytest.mark.slow
def test_report_modal_section_flags_a_speed_the_second_mode_changes():
    """Case 5 at Omega = 4.7: one mode is stable there, two modes have crossed the
    Neimark-Sacker point near Omega = 4.53, so the study's model is not converged at its
    operating speed and the verdict says so."""
    spec = {"design": {"S": 0.5, "xi": 0.01, "mu2": 0.02, "variant": "printed"},
            "response": {"omega": [4.0, 5.0],
            "pd_branches": False}, "operating": {"omega": 4.7}, "optimization": False,
            "superharmonic": {"S": [0.4, 0.6, 2]}, "harmonics": {"omega": [4.0, 4.2, 5]},
            "instability": {"near": 4.5}, "modal": {"orders": [1, 2]}}
    res = run_study(spec, progress=False)
    m = res.data["modal"]
    chk = m["operating_check"]
    single = cs.periodic_orbit(cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed"), 4.7)
    two = cs.periodic_orbit(cs.Design(S=0.5, xi=0.01, mu2=0.02, modes=2, variant="galerkin"), 4.7)
    assert single.stable and not two.stable
    assert chk["stable"] and not chk["stable_more"] and not chk["converged"]
    assert chk["amplitude_more"] == pytest.approx(two.span_amplitude, rel=1e-9)
    v = res.data["verdict"]
    assert v["status"] in ("caution", "not ok")
    assert any("with 2 modes" in c for c in v["cautions"])
    new = m["convergence"]["new_points"]
    assert any(p["kind"] == "NS" and 4.5 < p["omega"] < 4.6 for p in new)


def test_verdict_modal_caution_from_the_check_alone():
    base = {"operating": {"omega": 1.0, "stable": True}, "margins": []}
    ok = {**base, "modal": {"operating_check": {"converged": True}}}
    assert verdict.verdict(ok)["status"] == "ok"
    bad = {**base, "modal": {"operating_check": {"converged": False, "modes": 2, "stable": True,
                                                 "stable_more": True, "relative_change": 0.2}}}
    v = verdict.verdict(bad)
    assert v["status"] == "caution" and "+20.0 %" in v["cautions"][0]


def test_campbell_plot_draws_every_frequency_and_order():
    from cranksynth.plotting import plot_campbell

    cb = cs.campbell(cs.Design(S=0.5, xi=0.01, mu2=0.02, modes=2, variant="galerkin"), omega=(0.3, 3.0),
                     samples=8, orders=(1, 2))
    fig = plot_campbell(cb, rpm=2251.7, modelled=1)
    ax = fig.axes[0]
    styles = [ln.get_linestyle() for ln in ax.lines[:2]]
    assert styles == ["-", "--"]
    marks = [ln for ln in ax.lines if ln.get_marker() == "o"]
    assert len(marks) == len(cb.crossings) and np.isclose(ax.get_xlim()[1], 3.0)
