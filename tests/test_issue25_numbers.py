"""Issue 25's "wrong numbers" items, each reproduced against an independent computation."""

import json
import math
import re
import tomllib
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from reference import shooting_orbit, trace
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

import cranksynth as cs
from cranksynth.models import ForcedODE
from cranksynth.rod.units import units_of

# ------------------------------------------- 1. the sweep's harmonics in the model's scheme

def _duffing_rhs(t, x, p):
    return [x[1], -2 * p["zeta"] * x[1] - x[0] - p["beta"] * x[0] ** 3 + p["F"] * ca.cos(p["omega"] * t)]


class _RadauDuffing(ForcedODE):
    """A Duffing oscillator discretized with Radau IIA points (as the distributed rod is)."""

    collocation_scheme = "radau"


def _duffing_shooting_harmonics(zeta, beta, F, omega, x0, kmax=3, samples=256):
    """2|c_n| of x(t) on the periodic orbit by scipy shooting (rtol 1e-12) and an FFT."""
    P = 2 * math.pi / omega

    def f(t, x):
        return [x[1], -2 * zeta * x[1] - x[0] - beta * x[0] ** 3 + F * math.cos(omega * t)]

    def flow(x):
        return solve_ivp(f, (0.0, P), x, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]

    x0 = fsolve(lambda x: flow(x) - x, x0, xtol=1e-13)
    t = np.arange(samples) * P / samples
    y = solve_ivp(f, (0.0, P), x0, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t).y[0]
    c = np.fft.rfft(y) / samples
    return 2 * np.abs(c[:kmax + 1])


def test_sweep_orbit_harmonics_use_the_models_collocation_scheme():
    from cranksynth.analysis.sweep import orbit_task, sweep

    model = _RadauDuffing("duffing_radau", n=2, rhs=_duffing_rhs,
                          parameters={"zeta": 0.05, "beta": 0.5, "F": 0.3, "omega": 1.0})
    d, om = model.at(), 0.45            # near the 1/2 superharmonic: a sizeable third harmonic
    orb = cs.periodic_orbit(d, omega=om)
    assert orb.scheme == "radau"
    ref = _duffing_shooting_harmonics(0.05, 0.5, 0.3, om, orb.x0)
    assert ref[3] / ref[1] > 0.01
    # the Radau orbit's discretization error at the default mesh is ~1e-7 relative; the
    # Gauss weights on a Radau polynomial were 0.1 % (first) and 1 % (third harmonic) off
    assert orb.harmonics(3)[0][[1, 3]] == pytest.approx(ref[[1, 3]], rel=1e-5)
    one = orbit_task(d, omega=om)
    assert [one["harmonic1"], one["harmonic3"]] == pytest.approx(ref[[1, 3]], rel=1e-5)
    res = sweep([d], ("orbit", {"omega": om}), executor="serial", progress=False)
    assert res.values[0]["harmonic3"] == pytest.approx(ref[3], rel=1e-5)


# ------------------------------- 2. a tolerance study of a rod far below resonance

COMPRESSOR_ROD = Path(__file__).resolve().parents[1] / "examples" / "compressor_rod.toml"


@pytest.fixture(scope="module")
def compressor_study():
    # the printed form: the shooting references below are the single-mode equation's
    rod = {**tomllib.loads(COMPRESSOR_ROD.read_text())["rod"], "variant": "printed"}
    # the windows given: at 3600 rpm the rule searches neither the parametric interval (32 times the
    # operating speed) nor the superharmonic peaks (5.3 and 8 times), test_tolerance.py
    return cs.tolerance_study(rod, {"m_slider": "2g", "r": "0.02mm"}, n=8, rpm=3600, near=2.0,
                              orders={2: (0.425, 0.575), 3: (0.85 / 3, 1.15 / 3)}, executor="serial",
                              progress=False)


def _shooting_harmonic(design, omega: float, order: int, samples: int = 256) -> float:
    orb = shooting_orbit(design, omega, x0_guess=cs.periodic_orbit(design, omega).x0)
    t = np.arange(samples) * (2 * math.pi / omega) / samples
    v = trace(design, omega, orb.x0, t)[0]
    return float(2 * abs(np.fft.rfft(v)[order]) / samples)


def test_tolerance_quantities_not_found_in_their_window_are_not_numbers(compressor_study):
    st = compressor_study
    d = st.design
    assert st.operating["omega"] == pytest.approx(0.0624, abs=1e-3) and d.xi == pytest.approx(0.125)
    # tight shooting from the collocation orbits: period-doubling unstable at near = 2 and at both
    # ends of the searched range 1.5..2.5 (+-25 % of near), so there is an interval, its ends are
    # beyond the range and 1 is no width
    assert cs.instability_width(d, near=2.0, omega=(1.5, 2.5)).status is cs.IntervalStatus.BOUND
    for om in (1.5, 2.0, 2.5):
        mults = shooting_orbit(d, om, x0_guess=cs.periodic_orbit(d, om).x0).multipliers
        assert min(m.real for m in mults) < -100.0
    lines = "\n".join(st.summary_lines())
    for name in ("pd1_rpm", "pd2_rpm", "width_rpm"):
        assert not np.isfinite(st.values(name)).any() and math.isnan(st.nominal_value(name))
        assert st.not_found_text(name).startswith("not found in 86582..144303 rpm")
        assert st.influence(name) is None
    assert f"{1.0 * st.physical.rpm_per_omega:.6g}" not in lines and not re.search(r"\bnan\b", lines)
    # the order-2 harmonic is largest at the band's lower end (0.425): no peak inside the band
    h_end, h_in = (_shooting_harmonic(d, om, 2) for om in (0.425, 0.43))
    assert h_end > h_in
    assert st.nominal["h2_peak"] == pytest.approx(h_end, rel=1e-5)
    assert not np.isfinite(st.values("h2_peak_mm")).any()
    assert "h2_peak_mm" in lines and "not found in 24531.6..33189.8 rpm" in lines


def test_tolerance_deflections_beyond_the_validity_bound_are_flagged(compressor_study, tmp_path):
    st = compressor_study
    L_mm = st.physical.mm_per_v
    assert st.validity_bound("h2_peak_mm") == pytest.approx(0.02 * L_mm)
    # the band's order-2 harmonic (shooting, above) is 6.7 mm: 2.8 times the 2.4 mm bound
    assert st.nominal["h2_peak"] * L_mm > 2 * st.validity_bound("h2_peak_mm")
    assert st.beyond_validity("h2_peak_mm") == st.n
    assert st.beyond_validity("deflection_mm") == 0
    lines = st.summary_lines()
    assert any(x.startswith("  note: h2_peak_mm is beyond the model's validity bound 2.4 mm") for x in lines)
    from cranksynth.report.tolerance import tolerance_report

    with warnings.catch_warnings():
        warnings.simplefilter("error")            # no raw matplotlib warning reaches the user
        page = tolerance_report(st, tmp_path / "tol").read_text()
    assert "beyond the model's validity" in page and "not found in 86582..144303 rpm" in page


def _spring_rhs(t, x, p):
    return [x[1], -2 * p["zeta"] * x[1] - p["k"] * x[0] + p["F"] * ca.cos(p["omega"] * t)]


SPRING = ForcedODE("spring", n=2, rhs=_spring_rhs, bounds={"k": (0.1, math.inf)},
                   parameters={"zeta": 0.05, "k": 1.0, "F": 0.1, "omega": 1.0})


@pytest.mark.parametrize("k0, meaningful", [(1.0, False), (1.3, True)])
def test_influence_is_reported_only_where_the_linear_fit_holds(k0, meaningful):
    # x'' + 2 zeta x' + k x = F cos(t): max |x| = F / sqrt((k - 1)^2 + (2 zeta)^2) peaks at k = 1,
    # so over k = 1 +- 0.05 the amplitude is even in k - 1 and no slope describes it
    st = cs.tolerance_study(SPRING.at(k=k0), {"k": 0.05}, n=60, omega=1.0, quantities=["response"],
                            executor="serial", progress=False, seed=2)
    k = st.sampled("k")
    exact = 0.1 / np.hypot(k - 1.0, 0.1)
    assert st.values("amplitude") == pytest.approx(exact, rel=1e-6)
    A = np.column_stack([np.ones_like(k), k - k0])
    res = exact - A @ np.linalg.lstsq(A, exact, rcond=None)[0]
    r2 = 1 - res.var() / exact.var()
    chk = st.linear_check("amplitude")
    assert chk["r2"] == pytest.approx(r2, abs=1e-4)
    assert chk["meaningful"] is meaningful and bool(r2 >= 0.9) is meaningful
    assert (st.most_influential("amplitude") == "k") is meaningful
    row = next(x for x in st.summary_lines() if x.startswith("  amplitude "))
    assert row.endswith("- (see note)") is not meaningful


# ------------------------------- 3. the MMS comparison pairs like with like, where MMS holds

def _compressor_design():
    from cranksynth.analysis.sweep.tolerance import physical_rod

    # the printed form: the MMS formulas and the shooting references are the single-mode equation's
    return physical_rod(tomllib.loads(COMPRESSOR_ROD.read_text())["rod"], variant="printed")[0]


def test_mms_comparison_pairs_only_points_inside_the_formulas_validity():
    from cranksynth.study import serialize as ser

    d = _compressor_design()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", cs.mms.MMSValidityWarning)   # xi = 0.125: MMS says so itself
        windows = cs.mms.predicted_windows(d)
    pd_mms = [(sp, w) for sp, w in windows if sp.kind == "PD"]
    # (4.46) puts a PD at Omega 12.75 for xi = 0.125: far outside 2 +- 25 %
    assert any(sp.omega > 10 and w == (1.5, 2.5) for sp, w in pd_mms)
    # the numerical response has a period doubling near 0.4 (tight shooting: a multiplier crosses
    # -1 between 0.39 and 0.41), far from the parametric resonance the MMS PDs describe
    mins = [min(m.real for m in shooting_orbit(d, om, x0_guess=cs.periodic_orbit(d, om).x0).multipliers)
            for om in (0.39, 0.41)]
    assert mins[0] > -1.0 > mins[1]
    br = cs.frequency_response(d, omega=(0.3, 3.0))
    units = units_of(None)
    numeric = [ser.point_data(sp, units) for sp in br.special_points]
    assert any(p["kind"] == "PD" and 0.39 < p["omega"] < 0.41 for p in numeric)
    predicted = [{**ser.point_data(sp, units), "window": list(w)} for sp, w in windows]
    predicted.append({"kind": "LP", "label": "LPx", "omega": -0.00813, "window": [0.75, 1.25]})
    rows = ser.compare_points(numeric, predicted, units)
    for row in rows:
        assert row["omega_mms"] is None or row["omega_mms"] > 0          # no speed <= 0 is listed
        if row["omega_numerics"] is not None and row["omega_mms"] is not None:
            lo, hi = row["window"]
            assert lo <= row["omega_numerics"] <= hi and lo <= row["omega_mms"] <= hi
    far = [r for r in rows if r["omega_mms"] is not None and r["omega_mms"] > 10]
    assert far and all(r["valid"] is False and r["omega_numerics"] is None for r in far)
    pd04 = next(r for r in rows if r["kind"] == "PD" and r["omega_numerics"] is not None
                and 0.39 < r["omega_numerics"] < 0.41)
    assert pd04["omega_mms"] is None


# ------------------------- 4. bands from located points and a checked stability at each end

def test_bands_and_fold_regions_use_located_points_and_checked_range_ends():
    from cranksynth.study import verdict as vd
    from cranksynth.study.commands import end_checks

    d = _compressor_design()
    br = cs.frequency_response(d, omega=(0.3, 3.0))
    units = units_of(None)
    checks = end_checks(d, (0.3, 3.0), units)
    # the orbit found from rest at 0.3 is the small stable one (tight shooting from it agrees),
    # while the branch also reaches 0.3 on a large orbit (the first segment's exit)
    sh = shooting_orbit(d, 0.3, x0_guess=cs.periodic_orbit(d, 0.3).x0)
    assert max(abs(m) for m in sh.multipliers) < 1.0
    assert checks[0]["stable"] and checks[0]["amplitude"] == pytest.approx(sh.amplitude, rel=1e-6)
    at_start = [a for w, a in zip(br.omega, br.amplitude, strict=True) if w == 0.3]
    assert max(at_start) > 20 * checks[0]["amplitude"]
    bands = vd.unstable_bands(br, units, checks)
    starts = [b for b in bands if not b["from"]["located"] and b["from"]["omega"] == 0.3]
    assert starts, "a band reaches the range start"
    for b in starts:                   # stops there, beside the stable orbit: no "< 0.3"
        assert b["from"]["relation"] == "=" and b["from"]["checked"]["stable"] is True
    # at 3.0 the orbit from rest is period-doubling unstable: that band runs past the range
    assert not checks[1]["stable"]
    assert any(b["to"]["relation"] == ">" for b in bands if not b["to"]["located"])
    # every fold of the branch bounds a fold region; a fold without its partner in the range
    # bounds one that runs to the range end (a bound), so the margins list a fold region
    folds = vd.fold_regions(br, units, checks)
    ends = {e["label"] for f in folds for e in (f["from"], f["to"]) if e["located"]}
    assert ends == {sp.label for sp in br.special_points if sp.kind == "LP"}
    lone = [f for f in folds if not f["complete"]]
    assert lone and all(f["from"]["relation"] == "<" or f["to"]["relation"] == ">" for f in lone)
    rows = vd.speeds_to_avoid(bands, folds, [], None, units)
    ms = vd.margins(0.0624, rows, units)
    assert vd._nearest(ms, ("LP",)) is not None


@pytest.mark.slow
def test_default_rod_response_starting_inside_its_fold_region():
    """Item 4 on the default rod (the exact rod, 3 modes): a range starting at Omega 0.91,
    between its folds (LP2 0.893 below the range, LP1 0.933 in it), where three orbits coexist."""
    from rest_reference import settle_from_rest

    from cranksynth.study import verdict as vd
    from cranksynth.study.commands import end_checks

    d = cs.Design(S=0.5, xi=0.01, mu2=0.02)
    assert d.variant == "exact"
    rng = (0.91, 1.5)
    br = cs.frequency_response(d, omega=rng)
    units = units_of(None)
    checks = end_checks(d, rng, units)
    # the state the rod settles to from rest at 0.91 (CVODES from q = q' = 0, shooting polish)
    rest = settle_from_rest(d, 0.91)
    assert rest.state is not None
    assert checks[0]["stable"] and checks[0]["amplitude"] == pytest.approx(rest.state.amplitude, rel=1e-6)
    at_start = [a for w, a in zip(br.omega, br.amplitude, strict=True) if w == 0.91]
    assert len(at_start) == 3 and max(at_start) > 3 * checks[0]["amplitude"]
    # the unstable middle branch reaches the start beside the stable orbit from rest: it stops
    # there ("="), it does not run below the range
    bands = vd.unstable_bands(br, units, checks)
    starts = [b for b in bands if not b["from"]["located"]]
    assert starts and all(b["from"]["relation"] == "=" and b["from"]["checked"]["stable"] for b in starts)
    assert not any(b["to"]["relation"] == ">" for b in bands)        # stable at 1.5, from rest too
    # the fold region LP1 bounds runs below the range start (its LP2 is below it): a bound
    folds = vd.fold_regions(br, units, checks)
    assert {e["label"] for f in folds for e in (f["from"], f["to"]) if e["located"]} == {"LP1"}
    assert [(f["from"]["relation"], f["complete"]) for f in folds] == [("<", False)]
    ms = vd.margins(1.2, vd.speeds_to_avoid(bands, folds, [], None, units), units)
    assert vd._nearest(ms, ("LP",)) is not None


# ------------- 5. an interval with neither end in the search range is not "stable", no value

def test_instability_with_neither_end_found_is_reported_as_not_found():
    from cranksynth.report.data import from_data
    from cranksynth.report.sections import _modal_width, section_instability
    from cranksynth.study import serialize as ser
    from cranksynth.study.commands import no_tongue_reason

    d = _compressor_design()
    iv = cs.instability_width(d, near=2.0)
    assert iv.status is cs.IntervalStatus.BOUND and iv.pd1 is None and iv.pd2 is None
    # tight shooting: the response at near = 2 is period-doubling unstable, not stable
    mults = shooting_orbit(d, 2.0, x0_guess=cs.periodic_orbit(d, 2.0).x0).multipliers
    assert min(m.real for m in mults) < -1.0
    note = no_tongue_reason(iv)
    assert "stable:" not in note and "period-doubling unstable" in note
    data = {"instability": ser.instability_data(iv), "tongue": {"available": False, "note": note},
            "modal": {"convergence": {"widths": {"1": iv.as_dict()}}}}
    data = json.loads(json.dumps(data, default=float))
    r = from_data(data)
    html = section_instability(r, {})
    text = re.sub(r"<[^>]+>", "", html)
    assert "not found in Omega 0.8 to 3.2" in text
    assert "&lt; 0.8" not in text and "&ge;" not in text and "2.4" not in text
    assert "is stable" not in text and "response there is period-doubling unstable" in text
    cell = re.sub(r"<[^>]+>", "", _modal_width(r.modal.convergence.widths["1"]))
    assert cell == "not found in Omega 0.8 to 3.2" and "2.4" not in cell


# ------------- 6. the slender-rod section claims no more than it checked

def test_single_mode_slenderness_check_does_not_claim_enough():
    from cranksynth.report.data import from_data
    from cranksynth.report.sections import section_distributed
    from cranksynth.study import slender
    from cranksynth.study.spec import DEFAULT_STUDY
    from cranksynth.study.verdict import verdict

    rod = dict(DEFAULT_STUDY["rod"])
    d, sc = cs.Design.from_physical(**rod)
    chk = slender.slenderness_check(d, sc, rod)
    # the closed forms pass (frequency -0.011 %, no bearing friction) ...
    assert chk["reasons"] == [] and abs(chk["frequencies"][0]["relative_change"]) < 1e-3
    # ... but they do not check the special points, which the criterion names
    assert chk["enough"] is None and "special points" in chk["unchecked"]
    data = json.loads(json.dumps({"distributed": chk}))
    text = re.sub(r"<[^>]+>", "", section_distributed(from_data(data), {}))
    assert "enough for this rod" not in text and "Not decided" in text and "special points" in text
    v = verdict({"operating": {"omega": 1.33, "stable": True}, "distributed": chk})
    assert not any("not enough" in c for c in v["cautions"])


@pytest.mark.slow
def test_default_rods_distributed_folds_move_beyond_the_criterion():
    # why the closed forms cannot say "enough" for the default rod: its distributed rod puts
    # LP2 1.5 % below the printed equation's (the criterion allows 1 %) while the first
    # frequency moves by 0.011 %
    from cranksynth.study import slender
    from cranksynth.study.spec import DEFAULT_STUDY

    rod = dict(DEFAULT_STUDY["rod"])
    d, _ = cs.Design.from_physical(**rod, variant="printed")
    dd, _ = cs.Design.from_physical(**rod, model="distributed")
    lp = {}
    for name, design in (("printed", d), ("distributed", dd)):
        br = cs.frequency_response(design, omega=(0.85, 0.97))
        lp[name] = {sp.label: sp.omega for sp in br.points("LP")}
    change = lp["distributed"]["LP2"] / lp["printed"]["LP2"] - 1.0
    assert change == pytest.approx(-0.0152, abs=5e-4)
    assert abs(change) > slender.THRESHOLDS["speed"]
    assert abs(cs.natural_frequencies(dd, kind="transverse")[0] - 1.0) < 2e-4


# ------------- 8. a flat minimum is one minimum, with the variables it is flat in

@pytest.mark.parametrize("variant", ["printed", "exact"])   # exact: the default rod (3 modes)
def test_multistart_reports_a_flat_minimum_once_with_its_inactive_variable(variant):
    from cranksynth.analysis import design as dz

    base = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant=variant)
    assert variant == "printed" or base == cs.Design(S=0.5, xi=0.01, mu2=0.02)
    prob = dz.DesignProblem(base=base, variables={"S": (0.0, 1.0), "mu2": (0.01, 0.03)},
                            objective=dz.damping_cost(mu2=1.0),
                            constraints=[dz.superharmonic_limit(2, 0.5, 3e-4)])
    res = cs.optimize(prob)
    assert res.method == "multistart" and res.ok
    # the objective is mu2 itself (closed form): its minimum is the bound 0.01 for every
    # feasible S, so the runs end along S at one objective value: one minimum, flat in S
    minima = res.info["local_minima"]
    assert len(minima) == 1 and minima[0]["objective"] == pytest.approx(0.01, rel=1e-6)
    assert minima[0]["inactive"] == ["S"] and res.info["inactive_variables"] == ["S"]
    lo, hi = minima[0]["spread"]["S"]
    assert hi - lo > 0.1
    assert minima[0]["starts"] == sum(1 for r in res.starts if "end" in r)
    if variant == "printed":
        # the far end of the spread is a feasible design too: its 2nd harmonic at Omega 0.5
        # by tight shooting (of the printed equation, tests/reference.py) is within the limit
        d = cs.Design(S=hi, xi=0.01, mu2=0.01, variant="printed")
        sh = shooting_orbit(d, 0.5, x0_guess=cs.periodic_orbit(d, 0.5).x0)
        t = np.arange(256) * (2 * math.pi / 0.5) / 256
        h2 = 2 * abs(np.fft.rfft(trace(d, 0.5, sh.x0, t)[0])[2]) / 256
        assert h2 <= 3e-4 * (1 + 1e-5)
    from cranksynth.cli.optimize import optimum_si_lines

    lines = "\n".join(optimum_si_lines(res, None))
    assert "another local minimum" not in lines and "does not depend on S" in lines


@pytest.mark.slow
def test_compressor_study_checks_its_range_ends_and_pairs_mms_points_in_their_windows():
    """The study of examples/compressor_rod.toml over the issue's range Omega 0.3..3 (items 3,
    4, 5; the file itself is centred on its operating speed, below 0.3): its largest
    amplitude sits at the range start on a coexisting orbit, which the page says beside the
    orbit found from rest; no band runs below the range start; no MMS pair crosses windows."""
    from cranksynth.study import run_study

    spec = tomllib.loads(COMPRESSOR_ROD.read_text())
    # the items are the dissertation's single-mode equation's (its MMS pairs)
    res = run_study({**spec, "variant": "printed", "optimization": None, "response": {"omega": [0.3, 3.0]}},
                    quick=True, progress=False)
    resp = res.data["response"]
    start = resp["end_checks"][0]
    sh = shooting_orbit(res.objects["design"], 0.3, x0_guess=cs.periodic_orbit(res.objects["design"], 0.3).x0)
    assert start["stable"] and start["amplitude"] == pytest.approx(sh.amplitude, rel=1e-6)
    peak = resp["peak"]
    assert peak["omega"] == 0.3 and peak["other_orbit"] and peak["amplitude"] > 20 * start["amplitude"]
    assert not any(b["from"]["relation"] == "<" for b in resp["unstable_intervals"])
    for row in res.data["mms"]["comparison"]:
        assert row["omega_mms"] is None or row["omega_mms"] > 0
        if row["omega_numerics"] is not None and row["omega_mms"] is not None:
            assert row["window"][0] <= row["omega_numerics"] <= row["window"][1]
    assert "stable:" not in res.data["tongue"]["note"]
