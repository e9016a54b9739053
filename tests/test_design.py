"""Design optimization (issue 6): optima against independent searches,
exact gradients against central differences, constrained problems re-checked
by fresh model calls, infeasibility, input errors, multi-start, Pareto fronts
and the ``cranksynth optimize`` command.

No expected optimum is written down here: every reference number comes from
an independent computation in the test (grids and golden-section searches on
``periodic_orbit``, fresh ``frequency_response`` / ``instability_width``).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from cli_run import run

import cranksynth as cs
from cranksynth.analysis import design as dz
from cranksynth.analysis.design.terms import CONSTRAINTS, EvalCache, evaluate_objective
from cranksynth.rod.params import DESIGN_FIELDS

GOLD = (math.sqrt(5.0) - 1.0) / 2.0


# ---------------------------------------------------------------------------
# independent references
# ---------------------------------------------------------------------------


def golden_section(f, a: float, b: float, tol: float = 1e-9) -> tuple[float, float]:
    """Minimize a unimodal f on [a, b] (plain golden section, no derivatives)."""
    c, d = b - GOLD * (b - a), a + GOLD * (b - a)
    fc, fd = f(c), f(d)
    while b - a > tol:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - GOLD * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + GOLD * (b - a)
            fd = f(d)
    x = 0.5 * (a + b)
    return x, f(x)


def grid_then_golden(base: cs.Design, order: int, omega: float, lo: float, hi: float, n: int):
    """Fine grid of periodic_orbit harmonics over S, then golden section
    between the neighbours of the best grid point."""
    S = np.linspace(lo, hi, n)
    amps, prev = [], None
    for s in S:
        prev = cs.periodic_orbit(base.replace(S=float(s)), omega, guess=prev)
        amps.append(prev.harmonic(order))
    i = int(np.argmin(amps))
    a, b = S[max(i - 1, 0)], S[min(i + 1, n - 1)]
    s_star, f_star = golden_section(
        lambda s: cs.periodic_orbit(base.replace(S=s), omega).harmonic(order), a, b)
    return {"S_grid": float(S[i]), "h_grid": float(amps[i]), "S": s_star, "h": f_star,
            "step": float(S[1] - S[0]), "S_axis": S, "h_axis": np.array(amps)}


H2_BASE = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed")
H3_BASE = cs.Design(S=0.5, xi=0.05, mu2=0.02, variant="printed")


@pytest.fixture(scope="module")
def h2_reference():
    return grid_then_golden(H2_BASE, 2, 0.5, 0.0, 1.0, 201)


@pytest.fixture(scope="module")
def h3_reference():
    return grid_then_golden(H3_BASE, 3, 1.0 / 3.0, 0.0, 2.5, 251)


def h2_problem(**kw):
    return dz.DesignProblem(base=H2_BASE, variables={"S": (0.0, 1.0)},
                            objective=dz.superharmonic_amplitude(2, 0.5), **kw)


def h3_problem(start_S: float = 0.5):
    return dz.DesignProblem(base=H3_BASE.replace(S=start_S), variables={"S": (0.0, 2.5)},
                            objective=dz.superharmonic_amplitude(3, 1.0 / 3.0))


# ---------------------------------------------------------------------------
# single-variable optima
# ---------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("which", ["h2", "h3"])
def test_single_variable_optimum_matches_grid_search(which, request):
    # only the reference this case needs: the h3 grid is the slow tier's
    ref = request.getfixturevalue(f"{which}_reference")
    prob = h2_problem() if which == "h2" else h3_problem()
    scp = cs.optimize(prob, method="scp")
    nlp = cs.optimize(prob, method="nlp")
    assert scp.ok and nlp.ok, (scp.message, nlp.message)
    # the grid's best point is within one step, the golden-section minimizer within 1e-3
    assert abs(ref["S_grid"] - ref["S"]) <= ref["step"]
    assert abs(scp.design.S - ref["S"]) < 1e-3
    assert abs(nlp.design.S - ref["S"]) < 1e-3
    assert abs(scp.design.S - nlp.design.S) < 1e-5
    # and the optimum is no worse than anything the grid saw
    assert scp.objective <= ref["h_grid"] * (1 + 1e-9)
    assert scp.objective == pytest.approx(ref["h"], rel=1e-6)
    # the reported objective is the model's own value at the reported design
    fresh = cs.periodic_orbit(scp.design, prob.objective.omega).harmonic(prob.objective.order)
    assert scp.objective == pytest.approx(fresh, rel=1e-10)


# ---------------------------------------------------------------------------
# gradients of every term type against central differences
# ---------------------------------------------------------------------------

# every parameter off its bound
GENERIC = cs.Design(S=0.3, xi=0.02, mu2=0.02, mu3=0.005, mu4=0.01, variant="printed")

TERMS = {
    "superharmonic_amplitude": dz.superharmonic_amplitude(2, 0.5),
    "superharmonic_amplitude_band": dz.superharmonic_amplitude(3, (0.3, 0.36), samples=3),
    "peak_amplitude": dz.peak_amplitude((0.8, 1.1)),
    "instability_width": dz.instability_width(2.0),
    "damping_cost": dz.damping_cost(mu2=1.0, mu4=2.0),
    "weighted": dz.weighted((1.0, dz.superharmonic_amplitude(2, 0.5)), (0.5, dz.damping_cost())),
    "floquet_margin": dz.floquet_margin((0.3, 0.8), 0.98, samples=3),
    "amplitude_limit": dz.amplitude_limit(0.5, 0.01),
    "amplitude_limit_band": dz.amplitude_limit((0.45, 0.55), 0.01, samples=3),
    "superharmonic_limit": dz.superharmonic_limit(2, 0.5, 1e-3),
    "objective_limit": dz.objective_limit(dz.instability_width(2.0), 0.5),
}


def _values(term, design):
    cache = EvalCache(design)
    if isinstance(term, tuple(CONSTRAINTS.values())):
        return term.evaluate(cache)
    return evaluate_objective(term, cache)


@pytest.mark.parametrize("kind", sorted(TERMS))
def test_term_gradients_match_central_differences(kind):
    term = TERMS[kind]
    tv = _values(term, GENERIC)
    h = 1e-6
    fd = np.zeros_like(tv.grads)
    for k, name in enumerate(DESIGN_FIELDS):
        v = getattr(GENERIC, name)
        plus = _values(term, GENERIC.replace(**{name: v + h})).values
        minus = _values(term, GENERIC.replace(**{name: v - h})).values
        assert plus.shape == minus.shape == tv.values.shape   # the same samples
        fd[:, k] = (plus - minus) / (2 * h)
    # 1e-5 relative per entry; entries far below their row's largest one
    # (e.g. a multiplier's sensitivity to bearing friction) are resolved by
    # the differences only to ~1e-10 absolute, hence the floor
    floor = 1e-8 * np.abs(fd).max(axis=1, keepdims=True)
    err = np.abs(tv.grads - fd)
    assert (err <= 1e-5 * np.abs(fd) + floor).all(), (kind, tv.labels, tv.grads, fd)


def test_band_terms_include_the_peak_between_samples():
    # 3 samples over (0.3, 0.36) straddle the 1/3 superharmonic; its located
    # peak is an extra value, at least as large as a dense scan's maximum
    term = dz.superharmonic_amplitude(3, (0.3, 0.36), samples=3)
    tv = _values(term, GENERIC)
    assert len(tv.values) == 4 and 0.3 < tv.info["omega_peak"] < 0.36
    ws = np.linspace(0.3, 0.36, 301)
    dense, prev = [], None
    for w in ws:
        prev = cs.periodic_orbit(GENERIC, w, guess=prev)
        dense.append(prev.harmonic(3))
    assert tv.values.max() >= max(dense) * (1 - 1e-9)
    assert tv.values.max() == pytest.approx(max(dense), rel=1e-3)


# ---------------------------------------------------------------------------
# a constrained problem, re-checked independently
# ---------------------------------------------------------------------------

CAP = 3e-5
BAND = (0.3, 0.8)
RHO = 0.98


def constrained_problem():
    return dz.DesignProblem(
        base=cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed"),
        variables={"S": (0.0, 1.0), "mu2": (0.01, 0.03)},
        objective=dz.instability_width(2.0),
        constraints=[dz.superharmonic_limit(2, 0.5, max_amplitude=CAP),
                     dz.floquet_margin(BAND, RHO, samples=9)],
        name="width with a superharmonic cap")


def independent_check(design: cs.Design) -> dict:
    """Objective and constraints from fresh model calls (not the optimizer's)."""
    h2 = cs.periodic_orbit(design, 0.5).harmonic(2)
    br = cs.frequency_response(design, omega=BAND)
    inside = [sp for sp in br.special_points if BAND[0] < sp.omega < BAND[1]]
    rho = max(float(np.abs(br.multipliers).max()),
              max(cs.periodic_orbit(design, w).spectral_radius for w in np.linspace(*BAND, 9)))
    iv = cs.instability_width(design)
    return {"h2": h2, "rho": rho, "special": inside, "width": iv.width, "complete": iv.complete,
            "feasible": h2 <= CAP * (1 + 1e-6) and rho <= RHO and not inside}


def model_evaluations(res) -> int:
    """Initial point plus one per trial step (each history entry that was tried)."""
    return 1 + sum(1 for h in res.history if "accepted" in h)


@pytest.fixture(scope="module")
def constrained_result():
    return cs.optimize(constrained_problem(), certify=True)


def test_constrained_result_satisfies_every_constraint_when_rechecked(constrained_result):
    res = constrained_result
    assert res.ok, res.message
    chk = independent_check(res.design)
    assert chk["feasible"], chk
    assert chk["complete"]
    assert res.objective == pytest.approx(chk["width"], rel=1e-9)
    assert res.constraints["h2@0.5<=3e-05"] == pytest.approx(CAP - chk["h2"], abs=1e-12)


def best_feasible_on_grid(k: int) -> tuple[float, int]:
    """(smallest width among feasible points of a k x k grid, number feasible)."""
    prob = constrained_problem()
    best, nfeas = math.inf, 0
    for s in np.linspace(*prob.variables["S"], k):
        for m in np.linspace(*prob.variables["mu2"], k):
            d = prob.base.replace(S=float(s), mu2=float(m))
            if cs.periodic_orbit(d, 0.5).harmonic(2) > CAP:    # cheap test first
                continue
            chk = independent_check(d)
            if chk["feasible"]:
                nfeas += 1
                best = min(best, chk["width"])
    return best, nfeas


def test_constrained_result_beats_a_grid_of_the_same_budget(constrained_result):
    res = constrained_result
    n = model_evaluations(res)
    k = max(2, math.ceil(math.sqrt(n)))           # k^2 >= n: the grid gets at least the same budget
    best, _ = best_feasible_on_grid(k)
    assert res.objective < best     # (inf when no grid point is feasible at all)
    # a grid with about 10x the budget finds feasible points, all worse
    best, nfeas = best_feasible_on_grid(3 * k + 2)
    assert nfeas > 0 and res.objective < best


def test_constrained_result_carries_a_certificate_checked_in_numpy(constrained_result):
    cert = constrained_result.certificate
    assert cert is not None and cert.certified, getattr(cert, "reasons", None)
    assert cert.certificate.verified
    d = constrained_result.design
    for i, w in enumerate(cert.sample_omega):
        M = cs.periodic_orbit(d, float(w)).monodromy     # fresh, not the certificate's copy
        P = np.asarray(cert.certificate.P[i])
        assert np.allclose(P, P.T)
        assert np.linalg.eigvalsh(P).min() > 0
        lmi = M.T @ P @ M - RHO**2 * P
        assert np.linalg.eigvalsh(0.5 * (lmi + lmi.T)).max() < 0


# ---------------------------------------------------------------------------
# infeasible problems and input errors
# ---------------------------------------------------------------------------


def test_infeasible_problem_names_the_constraint(h2_reference):
    cap = 0.5 * h2_reference["h"]          # below what any S achieves
    prob = dz.DesignProblem(base=H2_BASE, variables={"S": (0.0, 1.0)},
                            objective=dz.damping_cost(),
                            constraints=[dz.superharmonic_limit(2, 0.5, max_amplitude=cap)])
    res = cs.optimize(prob)
    assert not res.ok
    label = f"h2@0.5<={cap:g}"
    # the message names the constraint as written, not the internal sample label (kept in the data)
    assert res.message.startswith(f"infeasible: [[constraints]] 1, superharmonic_limit (order = 2, "
                                  f"omega = 0.5, max_amplitude = {cap:g}): the order-2 harmonic")
    assert label not in res.message and "@" not in res.message
    assert res.constraints[label] < 0 and res.max_violation > 0
    assert res.describe_constraint(label) in res.message
    # the least-violating point is the suppressing mass ratio
    assert abs(res.design.S - h2_reference["S"]) < 1e-3


def test_constraint_violations_are_described_as_the_user_wrote_them():
    fm = dz.floquet_margin((0.3, 0.8), rho_max=0.98)
    assert fm.spec() == "floquet_margin (omega = [0.3, 0.8], rho_max = 0.98, samples = 9)"
    text = fm.violation("jury3@0.8", -0.01)
    assert "Omega = 0.8" in text and "rho_max = 0.98" in text and "jury" not in text
    assert "period-doubling" in text and "fold" in fm.violation("jury2@0.5", -1.0)
    al = dz.amplitude_limit(0.5, max_amplitude=0.01)
    assert al.violation("amp@0.5", -0.002) == "max|v| at Omega = 0.5 is 0.012, above max_amplitude = 0.01"
    ol = dz.objective_limit(dz.instability_width(2.0), 0.1)
    assert ol.spec().startswith("objective_limit (bound = 0.1 on instability_width (near = 2")
    prob = dz.DesignProblem(base=H2_BASE, variables={"S": (0.0, 1.0)}, objective=dz.damping_cost(),
                            constraints=[al, fm])
    from cranksynth.analysis.design.optimize import describe_sample

    assert describe_sample(prob, {"jury1@0.3": 1}, "jury1@0.3", -1e-3).startswith(
        "[[constraints]] 2, floquet_margin (omega = [0.3, 0.8], rho_max = 0.98, samples = 9): at Omega = 0.3")


@pytest.mark.parametrize("bounds", [(0.3, 0.3), (0.6, 0.2)])
def test_empty_bounds_are_parameter_errors(bounds):
    with pytest.raises(cs.ParameterError, match="empty") as exc:
        dz.DesignProblem(base=H2_BASE, variables={"S": bounds},
                         objective=dz.superharmonic_amplitude(2, 0.5))
    assert exc.value.name == "S"


def test_unknown_variable_is_a_parameter_error():
    with pytest.raises(cs.ParameterError) as exc:
        dz.DesignProblem(base=H2_BASE, variables={"mass": (0.0, 1.0)},
                         objective=dz.superharmonic_amplitude(2, 0.5))
    assert exc.value.name == "variables" and exc.value.value == "mass"


GOOD_TOML = """
name = "t"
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
[[constraints]]
type = "floquet_margin"
omega = [0.3, 0.8]
rho_max = 0.98
"""

BAD_TOML = {
    "missing_objective": (GOOD_TOML.split("[objective]")[0], "objective"),
    "missing_variables": (GOOD_TOML.replace("[variables]\nS = [0.0, 1.0]\n", ""), "variables"),
    "missing_base": (GOOD_TOML.replace("[base]\nS = 0.5\nxi = 0.01\nmu2 = 0.02\n", ""), "base"),
    "unknown_type": (GOOD_TOML.replace('"superharmonic_amplitude"', '"superharmonic_height"'), "type"),
    "unknown_field": (GOOD_TOML.replace("rho_max = 0.98", "rho_maximum = 0.98"), "rho_maximum"),
    "bad_value": (GOOD_TOML.replace("omega = 0.5", 'omega = "fast"'), "omega"),
    "bad_band": (GOOD_TOML.replace("omega = [0.3, 0.8]", "omega = [0.3]"), "omega"),
    "scalar_bounds": (GOOD_TOML.replace("S = [0.0, 1.0]", "S = 0.5"), "variables.S"),
    "unknown_variable": (GOOD_TOML.replace("S = [0.0, 1.0]", "Q = [0.0, 1.0]"), "variables"),
    "empty_bounds": (GOOD_TOML.replace("S = [0.0, 1.0]", "S = [1.0, 0.0]"), "S"),
    "unknown_table": (GOOD_TOML + "\n[solver]\nx = 1\n", "solver"),
    "bad_rod_key": ("[rod]\nL = 0.25\nbogus = 1\n[variables]"
                    + GOOD_TOML.split("[variables]", 1)[1], "rod.bogus"),
    "syntax": ("[base\nS = 0.5", "file"),
}


@pytest.mark.parametrize("case_name", sorted(BAD_TOML))
def test_malformed_problem_files_are_parameter_errors(case_name, tmp_path):
    text, field = BAD_TOML[case_name]
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(cs.ParameterError) as exc:
        dz.DesignProblem.from_toml(str(path))
    assert exc.value.name == field


def test_good_problem_file_round_trips(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(GOOD_TOML)
    prob = dz.DesignProblem.from_toml(str(path))
    assert prob.names == ("S",) and prob.variables["S"] == (0.0, 1.0)
    assert isinstance(prob.objective, dz.SuperharmonicAmplitude)
    assert isinstance(prob.constraints[0], dz.FloquetMargin)
    assert dz.DesignProblem.from_dict(prob.as_dict()).as_dict() == prob.as_dict()


# ---------------------------------------------------------------------------
# multi-start
# ---------------------------------------------------------------------------


def test_multistart_finds_the_global_minimum_a_single_start_misses(h3_reference):
    # the 3rd harmonic at Omega = 1/3 has two local minima in S; from S = 2
    # a single SCP run descends into the upper one
    prob = h3_problem(start_S=2.0)
    single = cs.optimize(prob, method="scp")
    multi = cs.optimize(prob, method="multistart", grid=3)
    assert single.ok and multi.ok
    assert abs(single.design.S - h3_reference["S"]) > 0.5      # a different, local minimum
    assert multi.objective < single.objective
    assert abs(multi.design.S - h3_reference["S"]) < 1e-3
    # and multi-start returns the best of its starts
    ends = [r["objective"] for r in multi.starts if r.get("success")]
    assert multi.objective == min(ends)
    assert any(abs(r["start"][0] - 2.0) < 1e-12 for r in multi.starts)


def test_the_default_method_is_global_for_few_variables(h3_reference):
    """Issue 14: from S = 2 the default (method "auto") finds the lower of the two local minima
    of the 3rd harmonic at Omega = 1/3 (a single SCP run ends in the upper one), reports both,
    and takes under 2 s of CPU (the compiled kernel warmed first, as in any session; CPU, not
    wall time, so that a loaded machine does not fail it: it runs in this one thread)."""
    import time

    prob = h3_problem(start_S=2.0)
    cs.periodic_orbit(prob.base, 1.0 / 3.0)
    t0 = time.process_time()
    res = cs.optimize(prob)
    dt = time.process_time() - t0
    assert res.method == "multistart" and res.ok
    assert round(res.design.S, 4) == 0.1438 and abs(res.design.S - h3_reference["S"]) < 1e-3
    assert dt < 2.0, dt
    minima = res.info["local_minima"]
    assert len(minima) == 2 and minima[0]["objective"] == res.objective
    upper = cs.optimize(prob, method="scp")
    assert abs(minima[1]["variables"]["S"] - upper.design.S) < 1e-3 * 2.5
    assert minima[1]["objective"] > minima[0]["objective"]
    # every start is accounted for, in one basin or the other
    assert sum(m["starts"] for m in minima) == len(res.starts)
    # beyond three variables the default is one local run
    four = dz.DesignProblem(base=cs.Design(S=0.5, xi=0.01, mu2=0.02, mu3=0.01, mu4=0.01, variant="printed"),
                            variables={"S": (0.0, 1.0), "mu2": (0.01, 0.03), "mu3": (0.0, 0.02),
                                       "mu4": (0.0, 0.02)},
                            objective=dz.damping_cost(mu2=1.0, mu3=1.0, mu4=1.0))
    assert cs.optimize(four).method == "scp"


@pytest.mark.slow
def test_a_floquet_margin_problem_is_certified_by_default():
    band = dz.floquet_margin((0.3, 0.6), rho_max=0.98, samples=4)
    res = cs.optimize(h2_problem(constraints=[band]))
    assert res.ok and res.certificate is not None
    assert res.certificate.certified and res.certificate.certificate.verified
    assert tuple(res.certificate.omega) == (0.3, 0.6)
    assert cs.optimize(h2_problem(constraints=[band]), certify=False).certificate is None
    assert cs.optimize(h2_problem(), method="scp").certificate is None      # no band: nothing to certify


# ---------------------------------------------------------------------------
# Pareto fronts
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def front():
    prob = dz.DesignProblem(base=cs.Design(S=0.05, xi=0.01, mu2=0.02, variant="printed"),
                            variables={"S": (0.0, 0.3)},
                            objective=dz.superharmonic_amplitude(2, 0.5))
    return dz.pareto(prob, (dz.superharmonic_amplitude(2, 0.5), dz.instability_width(2.0)), n=5)


def test_pareto_front_is_monotone_and_meets_each_bound(front, h2_reference):
    assert len(front) == 5 and front.ok
    assert (np.diff(front.a) <= 1e-15).all()             # a non-increasing as eps grows
    assert (np.diff(front.eps) > 0).all()
    for p in front.points:
        # each point re-checked by a fresh instability_width call
        w = cs.instability_width(p.design).width
        assert w == pytest.approx(p.b, rel=1e-9)
        assert w <= p.eps * (1 + 1e-6)
        assert cs.periodic_orbit(p.design, 0.5).harmonic(2) == pytest.approx(p.a, rel=1e-9)
    # the anchors: min b (width grows with S here, so S = 0) and min a
    assert front.points[0].kind == "anchor_b" and front.points[-1].kind == "anchor_a"
    assert front.b[0] <= min(cs.instability_width(cs.Design(S=s, xi=0.01, mu2=0.02, variant="printed")).width
                             for s in np.linspace(0.0, 0.3, 4)) * (1 + 1e-9)
    assert abs(front.points[-1].design.S - h2_reference["S"]) < 1e-3


def test_pareto_input_errors():
    prob = h2_problem()
    a, b = dz.superharmonic_amplitude(2, 0.5), dz.instability_width(2.0)
    with pytest.raises(cs.ParameterError, match="n="):
        dz.pareto(prob, (a, b), n=1)
    with pytest.raises(cs.ParameterError):
        dz.pareto(prob, (a, dz.floquet_margin()), n=3)
    with pytest.raises(cs.ParameterError):
        dz.pareto(prob, (a,), n=3)
    with pytest.raises(cs.ParameterError):
        dz.pareto(prob, (a, b), n=3, method="nlp")


# ---------------------------------------------------------------------------
# cranksynth optimize
# ---------------------------------------------------------------------------


@pytest.mark.slow
def test_cli_optimize_writes_the_api_result(tmp_path, capsys):
    path = tmp_path / "p.toml"
    path.write_text(GOOD_TOML)
    out_json = tmp_path / "r.json"
    rc, out, err = run(["optimize", path, "--json", out_json], capsys)
    assert rc == 0, err
    data = json.loads(out_json.read_text())
    res = cs.optimize(dz.DesignProblem.from_toml(str(path)))
    assert data["variables"]["S"] == pytest.approx(float(res.z[0]), abs=1e-12)
    assert data["objective"] == pytest.approx(res.objective, rel=1e-12)
    assert data["success"] is True
    assert "iteration" in err            # progress on stderr
    assert f"{res.z[0]:.8g}" in out


def test_cli_optimize_infeasible_exits_1_naming_the_constraint(tmp_path, capsys):
    path = tmp_path / "p.toml"
    path.write_text(GOOD_TOML.replace('type = "floquet_margin"\nomega = [0.3, 0.8]\nrho_max = 0.98',
                                      'type = "superharmonic_limit"\norder = 2\nomega = 0.5\n'
                                      'max_amplitude = 1e-6'))
    rc, out, err = run(["optimize", path, "--quiet"], capsys)
    assert rc == 1 and err.count("\n") == 1
    want = ("infeasible: [[constraints]] 1, superharmonic_limit (order = 2, omega = 0.5, "
            "max_amplitude = 1e-06)")
    assert want in err and "h2@" not in err


@pytest.mark.parametrize("case_name", ["unknown_field", "unknown_variable", "empty_bounds", "syntax"])
def test_cli_optimize_bad_problem_exits_2_with_one_line(case_name, tmp_path, capsys):
    text, field = BAD_TOML[case_name]
    path = tmp_path / "p.toml"
    path.write_text(text)
    rc, out, err = run(["optimize", path], capsys)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and "Traceback" not in err
