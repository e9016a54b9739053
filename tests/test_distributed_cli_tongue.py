"""`cranksynth tongue` and `cranksynth modal --convergence` on the distributed rod, and the
default bounds of a tongue from each parameter's domain.

References: the API on the same input (``cs.tongue``, ``cs.modal_convergence``: the command
must give its numbers bit for bit, it runs the same computation), the Floquet multiplier -1 of
an orbit computed directly at a point of a PD curve (what a period doubling is), each model's
``check_value`` (the domain it enforces) and the default rules written out here.  A PD curve of
the distributed rod costs tenths of a second a point (docs/distributed.md 8.4), so the command runs against
the API only with ``CRANKSYNTH_FULL=1``; the default run checks the argument paths and runs the
default eta tongue of a degree-6 rod for one step each way.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from cli_run import run
from oscillator import OSCILLATOR
from rods import DEFAULT_ROD_TOML

import cranksynth as cs
from cranksynth.core.continuation import StopReason, TongueOptions, default_tongue_bounds, domain_bounds
from cranksynth.errors import ParameterError
from cranksynth.study import load_rod_file
from cranksynth.study.commands import check_tongue_args

CASE5 = {"S": 0.5, "xi": 0.01, "mu2": 0.02}
FULL = __import__("conftest").FULL


@pytest.fixture
def dist_rod(tmp_path):
    path = tmp_path / "rod_d.toml"
    path.write_text(DEFAULT_ROD_TOML + 'model = "distributed"\nG = 79e9\nshear_coefficient = 0.88\n')
    return path


# ---------------------------------------------------------------------------
# the domain and the default bounds
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("model", [cs.Design(**CASE5, variant="printed").model,
                                   cs.Design(**CASE5, variant="galerkin", modes=3).model,
                                   cs.Design(**CASE5).model,
                                   cs.Design(**CASE5, eta=0.01, alpha2=3.1).model, OSCILLATOR],
                         ids=["printed", "galerkin3", "exact3", "distributed", "forced_ode"])
def test_model_domain_is_what_check_value_admits(model):
    """At each finite end of ``model.domain(name)`` check_value accepts the end iff it is
    closed, a value 1e-9 inside always, 1e-9 outside never."""
    for name in model.parameter_names:
        lo, hi, lo_open, hi_open = model.domain(name)
        for end, is_open, inward in ((lo, lo_open, 1.0), (hi, hi_open, -1.0)):
            if not math.isfinite(end):
                continue
            eps = 1e-9 * max(1.0, abs(end))
            model.check_value(name, end + inward * eps)
            with pytest.raises(ParameterError):
                model.check_value(name, end - inward * eps)
            if is_open:
                with pytest.raises(ParameterError):
                    model.check_value(name, end)
            else:
                model.check_value(name, end)
        if not math.isfinite(hi):
            model.check_value(name, 1e12 if lo >= 0 else -1e12)


def test_default_tongue_bounds_keep_the_single_mode_rule_and_clip_eta():
    """The rule (0, min(0.99, 5 xi)) for xi and (0, max(2 value, 1)) otherwise, clipped to the
    single-mode rod's domain (xi <= 0.95, mu2 <= 1); eta's (0, max(2 eta, 1)) is clipped to
    (0, 0.2]'s hull; the distributed rod's alpha2 and alpha3 (domains up to 100) keep the rule."""
    top = {"xi": 0.95, "mu2": 1.0}
    for design in (cs.case(5), cs.case(12),
                   cs.Design(S=2.0, xi=0.3, mu2=0.7, mu3=0.01, mu4=0.02, variant="printed")):
        for par in ("S", "xi", "mu2", "mu3", "mu4"):
            v = getattr(design, par)
            rule = (0.0, min(0.99, 5 * v)) if par == "xi" else (0.0, max(2 * v, 1.0))
            assert default_tongue_bounds(design, par) == (0.0, min(rule[1], top.get(par, rule[1])))
    d = cs.Design(**CASE5, eta=0.01, alpha2=3.1, alpha3=0.8)
    assert default_tongue_bounds(d, "eta") == (0.0, 0.2)
    assert default_tongue_bounds(d, "alpha2") == (0.0, 6.2)
    assert default_tongue_bounds(d, "alpha3") == (0.0, 1.6)
    assert default_tongue_bounds(d, "xi") == (0.0, 0.05)
    # the command's defaults (0 .. 3 x the value, xi <= 0.99, others >= 1) likewise
    for par, expect in (("eta", (0.0, 0.2)), ("alpha2", (0.0, 9.3)), ("S", (0.0, 1.5)), ("xi", (0.0, 0.03))):
        bounds, om, near = check_tongue_args(d, par, None, 2.0, None)
        assert bounds == pytest.approx(expect, rel=1e-15) and om == (1.2, 3.0)
    with pytest.raises(ParameterError) as e:
        domain_bounds(d, "eta", (0.3, 0.5))
    assert e.value.name == "bounds" and "(0, 0.2]" in str(e.value)
    with pytest.raises(ParameterError) as e:
        default_tongue_bounds(cs.case(5), "eta")
    assert e.value.name == "parameter"


@pytest.mark.slow
def test_default_eta_tongue_runs_inside_the_domain():
    """cs.tongue(design, "eta") with the default bounds (it was refused: max(2 eta, 1) = 1 lies
    outside (0, 0.2]) runs; one step each way (degree 6, seconds) stays inside the domain, is
    reported incomplete, and its new point is a period doubling: the orbit computed directly
    there has a multiplier within 1e-6 of -1."""
    d = cs.models.distributed_rod(1, degree=6).at(**CASE5, eta=0.005, alpha2=3.1)
    cv = cs.tongue(d, "eta", options=TongueOptions(max_steps=1))
    lo, hi = cv.bounds["eta"]
    assert 0.0 < lo < 1e-11 and hi == 0.2
    assert np.all((cv.values > 0.0) & (cv.values <= 0.2)) and len(cv) >= 2
    assert not cv.complete and {s.reason for s in cv.segments} == {StopReason.MAX_STEPS}
    i = int(np.argmax(np.abs(cv.values - 0.005)))
    assert abs(cv.values[i] - 0.005) > 1e-4                    # a step in eta was taken
    orb = cs.periodic_orbit(d.replace(eta=float(cv.values[i])), float(cv.omega[i]))
    assert np.min(np.abs(orb.multipliers + 1.0)) < 1e-6


# ---------------------------------------------------------------------------
# the commands' bad input (before any computation)
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("argv, field, allowed", [
    (["tongue", "--case", 5, "--eta", 0.01, "--alpha2", 3.1, "--param", "eta", "--range", 0, 0.3], "--range",
     "<= 0.2"),
    (["tongue", "--case", 5, "--eta", 0.01, "--alpha2", 3.1, "--param", "eta", "--range", -0.1, 0.1],
     "--range", "0 <= LO"),
    (["tongue", "--case", 5, "--param", "eta"], "--param", "one of S, xi, mu2, mu3, mu4"),
    (["tongue", "--case", 5, "--eta", 0.01, "--alpha2", 3.1, "--param", "zeta"], "--param", "alpha3"),
    (["tongue", "--case", 5, "--eta", 0.01, "--alpha2", 3.1, "--max-steps", 0], "--max-steps", "1..200000"),
    (["tongue", "--case", 5, "--max-steps", 200001], "--max-steps", "1..200000"),
    (["tongue", "--variant", "distributed"], "--eta", "(0, 0.2]"),
    (["tongue", "--case", 5, "--eta", 0.3, "--alpha2", 3.1], "--eta", "(0, 0.2]"),
    (["modal", "--eta", 0.01, "--alpha2", 3.1, "--convergence", 9, "--omega", 1.78, 1.86], "--convergence",
     "2..8"),
    (["modal", "--eta", 0.01, "--alpha2", 3.1, "--convergence", 1], "--convergence", "2..8"),
    (["modal", "--case", 5, "--convergence", 13], "--convergence", "2..12"),
    (["modal", "--convergence", 9], "--convergence", "2..8"),       # the exact rod, the default
    (["modal", "--physical", "DIST", "--convergence", 9], "--convergence", "2..8"),
])
def test_bad_tongue_and_convergence_flags_are_one_line_errors(argv, field, allowed, dist_rod, capsys):
    argv = [dist_rod if a == "DIST" else a for a in argv]
    rc, out, err = run(argv, capsys)
    assert rc == 2, (argv, err)
    assert err.count("\n") == 1 and err.startswith(f"cranksynth: error: {field}=") and allowed in err, err


def test_a_curve_stopped_by_the_step_limit_is_reported_and_drawn_incomplete(tmp_path, capsys):
    """Case 5 (single mode, fractions of a second): with --max-steps 3 the xi-curve stops short of
    xi [0, 0.03]; the command says INCOMPLETE, its covered range is the points' (inside the
    bounds), its points are cs.tongue's with the same limit, and the figure leaves the inside
    unshaded; the whole curve is complete, covers xi up to 0.03 and is shaded."""
    from cranksynth.plotting import plot_tongue, plt

    path = tmp_path / "t.json"
    rc, out, err = run(["tongue", "--case", 5, "--range", 0, 0.03, "--max-steps", 3, "--json", path], capsys)
    assert rc == 0, err
    data = json.loads(path.read_text())
    t = data["tongue"]
    ref = cs.tongue(cs.case(5), "xi", (0.0, 0.03), omega=(1.2, 3.0), options=TongueOptions(max_steps=3))
    assert t["values"] == ref.values.tolist() and t["omega"] == ref.omega.tolist()
    assert not t["complete"] and not ref.complete and "INCOMPLETE (at most 3 steps each way" in out
    lo, hi = t["covered"]["values"]
    assert (lo, hi) == (min(t["values"]), max(t["values"])) and 0.0 < lo < hi < 0.03
    assert t["covered"]["omega"] == [min(t["omega"]), max(t["omega"])]
    assert f"covering xi {lo:.6g}..{hi:.6g}" in out

    def shaded(d) -> bool:
        fig = plot_tongue(d)
        out = any(p.get_gid() == "tongue-inside" for p in fig.axes[0].patches)
        plt.close(fig)
        return out

    assert not shaded(data)
    rc, out, err = run(["tongue", "--case", 5, "--range", 0, 0.03, "--json", path], capsys)
    whole = json.loads(path.read_text())
    assert rc == 0 and whole["tongue"]["complete"] and whole["tongue"]["covered"]["values"][1] == 0.03
    assert "complete: each direction ended at the bounds" in out and shaded(whole)


# ---------------------------------------------------------------------------
# the commands against the API (a PD curve or a response per N: tens of seconds)
# ---------------------------------------------------------------------------


@pytest.mark.skipif(not FULL, reason="three PD curves of the distributed rod (a minute): CRANKSYNTH_FULL=1")
def test_cli_tongue_of_a_distributed_rod_file_is_the_api_tongue(dist_rod, tmp_path, capsys):
    """The default rod with model = "distributed" (eta = 0.0023): the xi-curve over a narrow
    range, complete (both runs left at the range's ends), equals cs.tongue on the same bounds,
    speeds and step limit bit for bit, in rpm through the rod's own scales; with one step each
    way over a wider range the curve is reported incomplete and covers less than its bounds."""
    design, sc = load_rod_file(str(dist_rod))
    assert design.distributed
    path = tmp_path / "t.json"
    rc, out, err = run(["tongue", "--physical", dist_rod, "--range", 0.0099, 0.0101, "--json", path], capsys)
    assert rc == 0, err
    data = json.loads(path.read_text())
    t = data["tongue"]
    ref = cs.tongue(design, "xi", (0.0099, 0.0101), near=2.0, omega=(1.2, 3.0),
                    options=TongueOptions(max_steps=25))
    assert t["omega"] == ref.omega.tolist() and t["values"] == ref.values.tolist()
    assert t["complete"] and ref.complete and t["max_steps"] == 25
    assert t["covered"]["values"] == [0.0099, 0.0101]
    w_lo, w_hi = float(ref.omega.min()), float(ref.omega.max())
    assert t["covered"]["rpm"] == pytest.approx([sc.rpm_from_omega(w_lo), sc.rpm_from_omega(w_hi)], rel=1e-12)
    r_lo, r_hi = sc.rpm_from_omega(w_lo), sc.rpm_from_omega(w_hi)
    assert f"Omega {w_lo:.6g}..{w_hi:.6g} ({r_lo:.1f}..{r_hi:.1f} rpm)" in out
    assert "complete: each direction ended at the bounds" in out
    # the PD1 of the interval at the design is the API's
    iv = cs.instability_width(design, near=2.0)
    assert data["instability"]["pd1"]["omega"] == iv.pd1.omega
    # one step each way: incomplete, said so, and the covered range is the points'
    rc, out, err = run(["tongue", "--physical", dist_rod, "--range", 0.005, 0.02, "--max-steps", 1,
                        "--json", path], capsys)
    assert rc == 0, err
    t = json.loads(path.read_text())["tongue"]
    assert not t["complete"] and "INCOMPLETE (at most 1 steps each way: --max-steps)" in out
    assert 0.005 < t["covered"]["values"][0] < t["covered"]["values"][1] < 0.02
    assert t["covered"]["values"] == [min(t["values"]), max(t["values"])]


@pytest.mark.skipif(not FULL, reason="four responses of the distributed rod (a minute): CRANKSYNTH_FULL=1")
def test_cli_modal_convergence_of_a_distributed_rod_file_is_the_api_one(dist_rod, tmp_path, capsys):
    """modal --convergence 2 on the default rod with model = "distributed" over a narrow band
    around PD1 (rpm of Omega 1.80..1.85 through the rod's scales): each N's special points and
    widths are cs.modal_convergence's on the same design, band and near, bit for bit, with
    their rpm; the distributed rod keeps its model for each N."""
    design, sc = load_rod_file(str(dist_rod))
    rpm = [sc.rpm_from_omega(1.80), sc.rpm_from_omega(1.85)]
    path = tmp_path / "m.json"
    rc, out, err = run(["modal", "--physical", dist_rod, "--rpm", *rpm, "--convergence", 2, "--samples", 4,
                        "--orders", 2, "--json", path], capsys)
    assert rc == 0, err
    conv = json.loads(path.read_text())["convergence"]
    lo, hi = (sc.omega_from_rpm(r) for r in rpm)
    ref = cs.modal_convergence(design, omega=(lo, hi), modes=(1, 2), near=2.0)
    assert conv["model"] == "distributed" and ref.branches[2].design.distributed
    assert [r["label"] for r in conv["rows"]] == [r["label"] for r in ref.rows] == ["PD1"]
    for row, r in zip(conv["rows"], ref.rows, strict=True):
        assert row["omega"] == r["omega"]
        for n, w in r["omega"].items():
            assert row["rpm"][n] == pytest.approx(sc.rpm_from_omega(w), rel=1e-12)
            assert f"{w:14.8f} ({sc.rpm_from_omega(w):7.1f})" in out
    for n in ("1", "2"):
        assert conv["widths"][n]["width"] == ref.widths[int(n)].width
    assert "modal convergence (distributed rod, its own model discretized for N = 1, 2 modes" in out
