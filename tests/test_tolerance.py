"""Tolerance studies: the fast per-sample methods against the robust ones, probabilities
against a closed form and against a 10x larger run, exact influences against a
regression of the samples, resume after kill -9, bad input named."""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from oscillator import OSCILLATOR, oscillator_amplitude

import cranksynth as cs
from cranksynth.analysis.sweep import quantities as Q
from cranksynth.analysis.sweep import read_sweep, tolerance_study
from cranksynth.analysis.sweep.stats import wilson_interval
from cranksynth.analysis.sweep.tolerance import physical_rod
from cranksynth.cli import main
from cranksynth.study import DEFAULT_STUDY

ROD = dict(DEFAULT_STUDY["rod"])
TOLS = {"m_slider": "2g", "r": "0.02mm", "mu_c": "10%"}
ROOT = str(Path(__file__).resolve().parents[1])


@pytest.fixture(scope="module")
def rod_nominal():
    design, phys = physical_rod(ROD)
    iv = cs.instability_width(design, near=2.0)
    peaks = {k: Q.band_peak(design, k, Q.peak_band(k)) for k in (2, 3)}
    return design, phys, iv, peaks


# --------------------------------------------------------------- per-sample numerics


@pytest.mark.slow
def test_fast_interval_ends_and_peaks_agree_with_continuation_and_band_scans(rod_nominal):
    design, _, iv, peaks = rod_nominal
    start = [iv.pd1.omega, iv.pd2.omega]
    spec = [[k, *Q.peak_band(k), peaks[k].omega] for k in (2, 3)]
    rng = np.random.default_rng(5)
    for _ in range(3):
        d = design.replace(S=design.S * (1 + 0.02 * rng.uniform(-1, 1)),
                           xi=design.xi * (1 + 0.01 * rng.uniform(-1, 1)),
                           mu2=design.mu2 * (1 + 0.1 * rng.uniform(-1, 1)))
        q = Q.quantities(d, near=2.0, pd_start=start, peaks=spec)
        assert q["pd_fallback"] == 0.0 and q["interval_status"] == 0.0
        ref = cs.instability_width(d, near=2.0)          # continuation, located to 1e-10
        assert abs(q["pd1"] - ref.pd1.omega) < 1e-9 and abs(q["pd2"] - ref.pd2.omega) < 1e-9
        for k in (2, 3):
            scan = Q.band_peak(d, k, Q.peak_band(k))     # a 61-point scan, then refined
            assert abs(q[f"h{k}_omega"] - scan.omega) < 1e-8
            assert q[f"h{k}_peak"] == pytest.approx(scan.harmonic(k), rel=1e-7)
            # a maximum: lower on both sides
            for dw in (-2e-4, 2e-4):
                opts = cs.CollocationOptions(ntst=scan.ntst)
                side = cs.periodic_orbit(d, q[f"h{k}_omega"] + dw, options=opts)
                assert side.harmonic(k) < q[f"h{k}_peak"]


def test_a_design_without_instability_interval_falls_back_to_the_continuation():
    d = cs.Design(S=0.5, xi=0.01, mu2=0.2, variant="printed")    # heavily damped: no parametric interval
    q = Q.quantities(d, near=2.0, pd_start=[1.83, 2.23])
    assert q["interval_status"] == 2.0 and q["width"] == 0.0 and math.isnan(q["pd1"])
    assert q["pd_fallback"] == 1.0


# ------------------------------------------------------ probabilities and influences


def test_wilson_interval_values():
    assert [round(x, 4) for x in wilson_interval(10, 100)] == [0.0552, 0.1744]   # the textbook case
    lo, hi = wilson_interval(0, 1000)
    assert lo == 0.0 and hi == pytest.approx(1.96**2 / (1000 + 1.96**2), rel=1e-3)
    assert wilson_interval(1000, 1000)[1] == 1.0
    with pytest.raises(cs.ParameterError):
        wilson_interval(3, 2)


def test_violation_probability_of_a_linear_oscillator_matches_the_closed_form():
    # x'' + 2 zeta x' + x = F cos t: amplitude F / (2 zeta) at omega = 1, so amplitude <= A
    # fails exactly when zeta < F / (2 A); zeta uniform in 0.05 +- 0.01
    zeta0, tol, F, A = 0.05, 0.01, 0.1, 1.1
    zstar = F / (2 * A)
    p_exact = (zstar - (zeta0 - tol)) / (2 * tol)
    st = tolerance_study(OSCILLATOR.at(zeta=zeta0, F=F), {"zeta": tol}, n=2000, omega=1.0, seed=3,
                         quantities=["response"], limits=[f"amplitude<={A}"], executor="serial",
                         progress=False)
    p = st.probability(f"amplitude<={A}")
    assert p["n"] == 2000 and p["failed"] == 0
    assert p["lo"] <= p_exact <= p["hi"]
    assert abs(p["p"] - p_exact) < 3 * math.sqrt(p_exact * (1 - p_exact) / 2000)
    zeta = st.sampled("zeta")
    assert p["violations"] == int((zeta < zstar).sum())          # sample by sample
    np.testing.assert_allclose(st.values("amplitude"), [oscillator_amplitude(z, F, 1.0) for z in zeta],
                               rtol=1e-8)
    # the exact sensitivity is dA/dzeta = -F / (2 zeta^2), and the influence its product with std
    g = st.gradient("amplitude")["zeta"]
    assert g == pytest.approx(-F / (2 * zeta0**2), rel=1e-7)
    infl = st.influence("amplitude")[0]
    assert infl["std"] == pytest.approx(tol / math.sqrt(3))
    assert infl["effect"] == pytest.approx(abs(g) * infl["std"])


@pytest.mark.slow
def test_exact_influences_agree_with_a_regression_of_the_samples():
    st = tolerance_study(ROD, {"m_slider": "1g", "r": "0.01mm", "mu_c": "5%"}, n=150, rpm=3000,
                         quantities=["response", "instability"], seed=2, progress=False, workers=2)
    assert st.failures == 0
    for q in ("pd1_rpm", "pd2_rpm", "width_rpm", "stress_MPa", "spectral_radius"):
        exact, fit = st.gradient(q), st.regression(q)
        assert fit["r2"] > 0.999, q
        for row in st.influence(q):
            if row["share"] > 0.05:          # the tolerances that matter are resolved by the fit
                t = row["tolerance"]
                assert fit["slopes"][t] == pytest.approx(exact[t], rel=0.03), (q, t)
        # the first-order std predicts the sample's
        assert st.linear_std(q) == pytest.approx(st.describe(q)["std"], rel=0.15), q
    assert st.influence("stress_MPa")[0]["tolerance"] == "r"     # the crank radius drives the response
    assert st.influence("spectral_radius")[0]["tolerance"] == "mu_c"


def test_si_and_dimensionless_tolerances_give_the_same_samples():
    design, phys = physical_rod(ROD)
    kw = dict(n=6, rpm=None, omega=1.3324347441073265, quantities=["response"], executor="serial",
              progress=False, seed=9)
    a = tolerance_study(ROD, {"m_slider": 0.002}, **kw)
    b = tolerance_study(design, {"S": 0.002 / (ROD["rho"] * ROD["A"] * ROD["L"])}, **kw)
    np.testing.assert_allclose(a.samples.array("S"), b.samples.array("S"), rtol=1e-14)
    np.testing.assert_allclose(a.values("amplitude"), b.values("amplitude"), rtol=1e-10)
    assert phys.c == pytest.approx(0.002, rel=1e-15)          # sqrt(3 I / A): the half-thickness
    assert "stress_MPa" not in b.quantities                   # a dimensionless design has no section


#: The rods whose samples' stresses are checked against peak_stress: the default (the exact
#: rod, 3 modes) and the two-mode Galerkin rod of (4.14), whose second mode's curvature the
#: single-mode formula E c pi^2 v_mid / L does not see.
STRESS_RODS = {"exact-3": ROD, "galerkin-2": {**ROD, "variant": "galerkin", "modes": 2}}


@pytest.mark.parametrize("key", [pytest.param("exact-3", marks=pytest.mark.slow), "galerkin-2"])
def test_each_samples_stress_is_peak_stress_of_its_own_orbit(key):
    """stress_MPa and combined_MPa of every sample (and of the nominal) against a direct
    peak_stress call on that sample's own orbit, bit for bit: the study's stresses are the
    report's.  The default rod's nominal is 125.70 MPa at 3000 rpm, 4.3 % above the single-mode
    formula E c pi^2 v_mid / L on its mid-span deflection (120.47 MPa).  The default rod's case
    is in the slow tier (5 s loaded), the Galerkin rod's in the fast one (2.6 s)."""
    rod = STRESS_RODS[key]
    st = tolerance_study(rod, {"m_slider": "2g", "mu_c": "10%"}, n=2, rpm=3000, quantities=["response"],
                         executor="serial", progress=False, seed=4)
    assert not st.failures and st.design.modes == int(key[-1])
    _, sc = cs.Design.from_physical(**{k: v for k, v in rod.items() if k != "modes"},
                                    modes=rod.get("modes"))
    omega = st.operating["omega"]
    nominal_orbit = cs.periodic_orbit(st.design, omega)
    ps = cs.peak_stress(nominal_orbit, sc)
    assert st.nominal_value("stress_MPa") == ps.bending * 1e-6
    assert st.nominal_value("combined_MPa") == ps.combined * 1e-6
    for i, d in enumerate(st.samples.designs):
        ps = cs.peak_stress(cs.periodic_orbit(d, omega), sc)
        assert st.samples.array("peak_bending")[i] == ps.bending            # bit for bit
        assert st.samples.array("peak_combined")[i] == ps.combined
        assert st.values("stress_MPa")[i] == ps.bending * 1e-6
        assert st.values("combined_MPa")[i] == ps.combined * 1e-6
    # the influences are the exact gradient of that stress at the nominal peak, in MPa per kg
    x, t = st.nominal["peak_bending_x"], st.nominal["peak_bending_t"]
    g = Q.bending_gradient(nominal_orbit, st.physical.stress_scales(), x, t)
    names = list(st.design.model.parameter_names)
    dS = 1.0 / (ROD["rho"] * ROD["A"] * ROD["L"])             # dS / dm_slider
    assert st.gradient("stress_MPa")["m_slider"] == pytest.approx(g[names.index("S")] * 1e-6 * dS,
                                                                   rel=1e-12)
    if key == "exact-3":
        assert st.nominal_value("stress_MPa") == pytest.approx(125.70, abs=0.005)


def test_the_exact_rods_axial_force_is_compiled_once_for_any_peak_positions(monkeypatch):
    """peak_stress evaluates the axial force at each orbit's own peak position: the exact rod
    compiles it once per model (the positions are not part of the graph), not once per
    orbit (a compile is about 30 ms of CPU).  Counts the compiles over the peak_stress of
    eight orbits of the default rod whose bending peaks lie at eight different positions; the
    position-independent terms at one state are the same function wherever the force is
    asked for (the values against the rigid rod's Newton-Euler forces: tests/test_exact_loads.py)."""
    from cranksynth.rod import exact

    builds: list[str] = []
    real = exact.compiled

    def counting(f):
        builds.append(f.name())
        return real(f)

    monkeypatch.setattr(exact, "compiled", counting)
    exact.axial_terms_function.cache_clear()
    design, phys = physical_rod(ROD)
    _, sc = cs.Design.from_physical(**{k: v for k, v in ROD.items() if k != "modes"},
                                    modes=ROD.get("modes"))
    xs = set()
    for rpm in np.linspace(2000.0, 3500.0, 8):
        st = cs.peak_stress(cs.periodic_orbit(design, sc.omega_from_rpm(float(rpm))), sc)
        assert st.axial_compression is not None and st.axial_compression > 0.0
        xs.add(st.bending_x)
    assert len(xs) == 8                                   # eight peak positions
    assert builds == ["exact_rod_axial_terms_3"]          # one compile for all of them


def test_shared_refinements_give_the_unshared_extremes_bit_for_bit():
    """peak_stress's span searches share the orbit's re-integrated intervals
    (refined_extreme's ``refinements``): the extremes of the curvature at several positions
    and of the deflection, one store for all, against each computed on its own, bit for bit;
    the store re-integrates each interval once."""
    from cranksynth.core.collocation import refined_extreme

    design, _ = physical_rod(ROD)
    orbit = cs.periodic_orbit(design, 1.3324347441073265)
    W = np.vstack([design.model.shape_weights(np.array([0.3, 0.45, 0.55, 0.7]), 2),
                   design.model.shape_weights(np.array([0.5]), 0)])
    store: dict = {}
    for w in W:
        assert refined_extreme(orbit, w, refinements=store) == refined_extreme(orbit, w)
    assert 0 < len(store) < 2 * len(W)


def test_the_galerkin_rods_axial_force_functions_of_many_peak_positions_stay_bounded():
    """The Galerkin rod compiles its axial force for a tuple of positions: a tolerance study
    (every sample a peak_stress at its own peak position) must not keep one function per
    sample.  Its cache holds at most AXIAL_CACHE position tuples, the most recent."""
    from cranksynth.rod.reduced_model import AXIAL_CACHE, _axial_function

    xs = [(0.5 + 1e-7 * i,) for i in range(AXIAL_CACHE + 3)]
    for x in xs:
        _axial_function(1, x)
    assert _axial_function.cache_info().currsize <= AXIAL_CACHE
    before = _axial_function.cache_info().hits
    _axial_function(1, xs[-1])                            # the latest is kept
    assert _axial_function.cache_info().hits == before + 1


@pytest.mark.slow
@pytest.mark.parametrize("key", list(STRESS_RODS))
def test_the_bending_gradient_of_an_nmode_rod_against_central_differences_of_peak_stress(key):
    """bending_gradient on the Euler-Bernoulli N-mode rods (the curvature weights v_xx carry no
    parameter) against central differences of peak_stress's bending (the refined extreme over
    span and period, re-located at each side) in S, xi, mu2 and Omega at the default rod's
    3000 rpm, within 1e-6 relative (measured 1.3e-7 at most, S and mu2 of the Galerkin rod:
    the collocation polynomial's sensitivity against the re-integrated extreme's, and the
    differences' own truncation; the distributed rod's test, tests/test_distributed_tolerance.py,
    allows 1e-4)."""
    design, phys = physical_rod(STRESS_RODS[key])
    sc = phys.stress_scales()
    om = 3000.0 / phys.rpm_per_omega
    orb = cs.periodic_orbit(design, om)
    r = Q.response_stress(orb, sc)
    g = Q.bending_gradient(orb, sc, r["peak_bending_x"], r["peak_bending_t"])
    names = list(design.model.parameter_names)
    assert len(g) == len(names) and names[-1] == "omega"          # Omega last
    for name, h in (("S", 1e-4), ("xi", 1e-6), ("mu2", 1e-5), ("omega", 1e-5)):
        f = []
        for sgn in (1.0, -1.0):
            if name == "omega":
                o = cs.periodic_orbit(design, om + sgn * h)
            else:
                o = cs.periodic_orbit(design.replace(**{name: design.value(name) + sgn * h}), om)
            f.append(Q.response_stress(o, sc)["peak_bending"])
        fd = (f[0] - f[1]) / (2 * h)
        got = g[names.index(name)]
        assert abs(got / fd - 1) < 1e-6, (key, name, got, fd)


@pytest.mark.slow
def test_violation_probability_against_a_ten_times_larger_run(full):
    """The study's estimate against a direct count on 10x the samples (independent draws):
    the larger run's frequency lies inside the smaller run's 95 % Wilson interval, and the
    two agree within their combined standard error.  Reduced: 50 and 500 samples of the
    response (a response sample of the default rod is about 16 ms of CPU, its stresses two
    thirds of it); CRANKSYNTH_FULL=1: the whole 10^4-sample study and 10^5 of the response."""
    n = 10_000 if full else 50
    tol = {"m_slider": "5g", "r": "0.05mm", "mu_c": "10%"}
    limit = "stress_MPa<=126"
    small = tolerance_study(ROD, tol, n=n, rpm=3000, seed=11, limits=[limit], progress=False, workers=2,
                            quantities=None if full else ["response"])
    big = tolerance_study(ROD, tol, n=10 * n, rpm=3000, seed=12, limits=[limit], progress=False, workers=2,
                          quantities=["response"], max_items=10 * n)
    p1, p2 = small.probability(limit), big.probability(limit)
    assert p1["failed"] == 0 and p2["failed"] == 0
    assert p1["lo"] <= p2["p"] <= p1["hi"], (p1, p2)
    se = math.sqrt(p1["p"] * (1 - p1["p"]) / p1["n"] + p2["p"] * (1 - p2["p"]) / p2["n"])
    assert abs(p1["p"] - p2["p"]) <= 3 * se
    assert 0.02 < p2["p"] < 0.5                       # a limit that is neither always nor never met


# ---------------------------------------------------------------------- executors


@pytest.mark.slow
def test_dask_gives_the_local_numbers(tmp_path):
    distributed = pytest.importorskip("distributed")
    kw = dict(n=6, rpm=3000, quantities=["response", "instability"], progress=False)
    local = tolerance_study(ROD, TOLS, executor="serial", **kw)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        dask = tolerance_study(ROD, TOLS, executor=cluster.scheduler_address, **kw)
    assert local.samples.values == dask.samples.values


def _session(sid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            with contextlib.suppress(OSError):
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
                if int(fields[3]) == sid and fields[0] != "Z":
                    out.append(int(d.name))
    return out


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_study_resumes_repeating_nothing(tmp_path):
    log = tmp_path / "t.jsonl"
    cli = ["tolerance", "--tol", "m_slider=2g", "--tol", "mu_c=10%", "--n", "60", "--quantities",
           "response,instability", "--out", str(log), "--quiet"]
    argv = [sys.executable, "-m", "cranksynth.cli", *cli, "--workers", "2"]
    proc = subprocess.Popen(argv, start_new_session=True, env={**os.environ, "PYTHONPATH": ROOT},
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if log.exists() and log.read_bytes().count(b'"index"') >= 10:
                break
            time.sleep(0.05)
        assert proc.poll() is None, proc.stderr.read()
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 15
        while _session(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _session(proc.pid) == []                        # the workers died with it
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.stderr.close()
    before = read_sweep(log)
    done = set(before.provenance["indices"])
    assert 10 <= len(done) < 60
    js = tmp_path / "t.json"
    assert main([*cli, "--serial", "--json", str(js)]) == 0
    data = json.loads(js.read_text())
    assert data["provenance"]["resumed"] == len(done) and data["provenance"]["computed"] == 60 - len(done)
    idx = [json.loads(x)["index"] for x in log.read_text().split("\n")[1:-1]]
    assert sorted(idx) == list(range(60))                     # each sample recorded once
    fresh = tolerance_study(ROD, {"m_slider": "2g", "mu_c": "10%"}, n=60, rpm=3000, executor="serial",
                            quantities=["response", "instability"], progress=False)
    assert read_sweep(log).values == fresh.samples.values      # the same numbers as an unbroken run


# --------------------------------------------------------------- report, CLI, input


@pytest.mark.slow
def test_report_page_reads_every_number_from_data_json(tmp_path):
    from cranksynth.report.tolerance import tolerance_report

    st = tolerance_study(ROD, TOLS, n=8, rpm=3000, limits=["stress_MPa<=125.7", "pd1_rpm>=4118"],
                         executor="serial", progress=False)
    page = tolerance_report(st, tmp_path / "rep")
    html = page.read_text()
    data = json.loads((tmp_path / "rep" / "data.json").read_text())
    assert {f["name"] for f in data["figures"]} == {"hist_instability", "hist_response", "hist_superharmonic",
                                                    "influence"}
    for f in data["figures"]:
        assert (tmp_path / "rep" / f["file"]).read_bytes()[:4] == b"\x89PNG"
    import re

    from cranksynth.report._html import lookup
    spans = re.findall(r'data-key="([^"]+)" data-fmt="([^"]+)">([^<]*)<', html)
    assert len(spans) > 100
    for key, fmt, text in spans:
        v = lookup(data, key)
        if fmt == "none":
            assert v is None
        elif fmt == "str":
            assert text == str(v).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
        elif not fmt.startswith("bool"):
            assert text == format(v, fmt), key
    assert "Wilson" in html and "stress_MPa" in html
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    with pytest.raises(cs.ParameterError):
        tolerance_report(st, tmp_path / "mine")
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep"


def test_cli_tolerance_on_the_default_rod(tmp_path, capsys):
    js = tmp_path / "t.json"
    assert main(["tolerance", "--variant", "printed",
                 "--tol", "m_slider=2g", "--tol", "r=0.02mm", "--n", "10", "--quantities",
                 "response", "--limit", "stress_MPa<=120.5", "--serial", "--json", str(js)]) == 0
    out = capsys.readouterr().out
    assert "3000 rpm" in out and "stress_MPa" in out and "MPa" in out and "157 g +- 2 g" in out
    assert "Wilson" in out
    data = json.loads(js.read_text())
    stress = next(q for q in data["quantities"] if q["name"] == "stress_MPa")
    assert stress["nominal"] == pytest.approx(120.366, abs=0.01) and stress["most_influential"] == "r"


@pytest.mark.parametrize("rod_file", [False, True])
def test_cli_modes_reach_the_study(rod_file, tmp_path, capsys):
    """`tolerance --modes 1` runs the default rod (no rod flags, or the same rod as a
    --physical file) as the exact rod with one mode: the study's design has it, and its nominal
    stress is a direct peak_stress of that rod's own orbit at the operating speed (120.05 MPa,
    not the three modes' 125.70 MPa)."""
    js = tmp_path / "t.json"
    rod = []
    if rod_file:
        (tmp_path / "rod.toml").write_text("".join(f"{k} = {v!r}\n" for k, v in ROD.items()))
        rod = ["--physical", str(tmp_path / "rod.toml"), "--rpm", "3000"]
    assert main(["tolerance", *rod, "--modes", "1", "--tol", "m_slider=2g", "--n", "2", "--quantities",
                 "response", "--serial", "--json", str(js)]) == 0
    assert "model: the exact rod with N = 1 modes" in capsys.readouterr().out
    data = json.loads(js.read_text())
    assert data["design"]["variant"] == "exact" and data["design"]["modes"] == 1
    design, sc = cs.Design.from_physical(**ROD, modes=1)
    assert design.modes == 1 and data["operating"]["rpm"] == 3000.0
    omega = data["operating"]["omega"]
    assert omega == pytest.approx(sc.omega_from_rpm(3000.0), rel=1e-14)
    ps = cs.peak_stress(cs.periodic_orbit(design, omega), sc)
    stress = next(q for q in data["quantities"] if q["name"] == "stress_MPa")
    assert stress["nominal"] == pytest.approx(ps.bending * 1e-6, rel=1e-9)
    assert abs(stress["nominal"] - 125.70) > 5.0


@pytest.mark.parametrize("tols, kw, name", [
    ({"m_slider": "-2g"}, {}, "tolerance of m_slider"),
    ({"m_slider": "200g"}, {}, "tolerance of m_slider"),          # beyond the mass itself
    ({"r": "6mm"}, {}, "tolerance of r"),                          # the crank radius would reach 0
    ({"mu_c": "40%"}, {"distribution": "normal"}, "tolerance of mu_c"),   # 3 sigma below 0
    ({"S": 0.6}, {}, "tolerance of S"),
    ({"m_slider": "2 kilo"}, {}, "tolerance of m_slider"),
    ({"Q": 0.1}, {}, "Q"),
    ({"m_slider": "1g", "S": 0.001}, {}, "S"),                     # two tolerances of one parameter
    ({}, {}, "tolerances"),
    (TOLS, {"n": 0}, "n"),
    (TOLS, {"n": 200_001, "max_items": 200_000}, "n"),
    (TOLS, {"seed": -1}, "seed"),
    (TOLS, {"limits": ["stress<=3"]}, "limits"),
    (TOLS, {"limits": ["stress_MPa=3"]}, "limits"),
    (TOLS, {"rpm": None}, "rpm"),
    (TOLS, {"quantities": ["noise"]}, "quantities"),
])
def test_bad_input_is_named_before_any_work(tols, kw, name):
    args = {"n": 10, "rpm": 3000, **kw}
    t0 = time.perf_counter()
    with pytest.raises(cs.ParameterError) as e:
        tolerance_study(ROD, tols, executor="serial", progress=False, **args)
    assert e.value.name == name
    assert time.perf_counter() - t0 < 2.0
    with pytest.raises(cs.ParameterError) as e:
        tolerance_study(cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed"), {"m_slider": 0.001}, n=3,
                        omega=1.3,
                        executor="serial", progress=False)
    assert e.value.name == "m_slider"                              # SI names need a physical rod


@pytest.mark.parametrize("args, flag", [
    (["--tol", "m_slider=-1g"], "tolerance of m_slider"),
    (["--tol", "m_slider=2g", "--n", "0"], "--n"),
    (["--tol", "m_slider=2g", "--n", "100001"], "--n"),
    (["--tol", "m_slider=2g", "--limit", "stress"], "--limit"),
    (["--tol", "m_slider=2g", "--scheduler", "nowhere"], "--scheduler"),
    (["--n", "10"], "--tol"),
    (["--tol", "m_slider=2g", "--rpm", "3000", "--omega", "1.3"], "--rpm"),
    (["--tol", "m_slider=2g", "--modes", "9"], "--modes"),                  # the exact rod's 1..8
    (["--tol", "m_slider=2g", "--modes", "0"], "--modes"),
    (["--tol", "m_slider=2g", "--variant", "galerkin", "--modes", "13"], "--modes"),
    (["--tol", "m_slider=2g", "--variant", "printed", "--modes", "2"], "--variant"),
    (["--tol", "S=0.01", "--S", "0.5", "--modes", "9"], "--modes"),
])
def test_cli_bad_input_exits_2_with_one_line(args, flag, capsys):
    assert main(["tolerance", *args, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"cranksynth: error: {flag}=")


@pytest.mark.slow
def test_cli_unreachable_scheduler_exits_2_within_seconds(capsys):
    import socket

    pytest.importorskip("distributed")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.perf_counter()
    assert main(["tolerance", "--variant", "printed",
                 "--tol", "m_slider=2g", "--n", "10", "--quantities", "response",
                 "--scheduler", f"tcp://127.0.0.1:{port}", "--quiet"]) == 2
    assert time.perf_counter() - t0 < 15
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("cranksynth: error: --scheduler=")


# ---------------------------------------------------------------------------
# where the resonances are searched: the range rule of cranksynth.rod.ranges
# ---------------------------------------------------------------------------

COMPRESSOR = Path(ROOT) / "examples" / "compressor_rod.toml"


def _spring_rhs(t, x, p):
    import casadi as ca

    return [x[1], -2 * p["zeta"] * x[1] - p["k"] * x[0] + p["F"] * ca.cos(p["omega"] * t)]


@pytest.mark.parametrize("w", [0.0624, 0.09, 0.13, 0.2, 0.3, 1.0])
def test_search_windows_are_the_range_rule_around_the_systems_own_frequency(w):
    """A spring x'' + 2 zeta x' + k x = F cos(Omega t) has f1 = sqrt(k) = 0.5: the parametric
    interval is searched in 2 f1 (1 -+ 0.25), the order-k peak in f1 / k (1 -+ 0.15), each only
    when it is at most 4 times the operating speed w (closed form, written out here)."""
    from cranksynth.analysis.sweep.tolerance import search_plan

    spring = cs.models.ForcedODE("spring", n=2, rhs=_spring_rhs,
                                 parameters={"zeta": 0.05, "k": 0.25, "F": 0.1, "omega": 1.0}).at()
    f1 = math.sqrt(0.25)
    got = {x.resonance.key: x for x in search_plan(spring, ("instability", "superharmonic"), w, None,
                                                 {2: None, 3: None, 4: None})}
    expect = {"parametric": (2 * f1, 0.25)} | {f"superharmonic_{k}": (f1 / k, 0.15) for k in (2, 3, 4)}
    for key, (at, margin) in expect.items():
        x = got[key]
        assert x.resonance.omega == pytest.approx(at, rel=1e-12)
        assert x.resonance.ratio == pytest.approx(at / w, rel=1e-12)
        if at <= 4.0 * w:
            assert x.window == pytest.approx(((1 - margin) * at, (1 + margin) * at), rel=1e-12)
            assert "is searched in" in x.text()
        else:
            assert x.window is None and x.text().endswith(f"({at / w:.3g} times): not searched")
    # a given near or band is searched whatever the operating speed
    given = search_plan(spring, ("instability", "superharmonic"), 0.01, 1.2, {2: (0.2, 0.3)})
    assert [x.window for x in given] == [pytest.approx((0.9, 1.5)), (0.2, 0.3)]


def _compressor_rod() -> dict:
    import tomllib

    return tomllib.loads(COMPRESSOR.read_text())["rod"]


def test_a_compressor_rod_study_runs_no_parametric_search_and_says_why(tmp_path):
    """At 3600 rpm the compressor rod's 2 omega_1t (omega_1t = pi^2 sqrt(E I / (rho A L^4))) is 32
    times the operating speed and f1/2, f1/3 are 8 and 5.3 times: nothing is searched, the
    samples carry no interval or peak, and neither the JSON nor the page holds a search bound."""
    from cranksynth.report.tolerance import tolerance_report

    rod = _compressor_rod()
    st = tolerance_study(rod, {"m_slider": "2g"}, n=3, rpm=3600, executor="serial", progress=False)
    w1 = math.pi**2 * math.sqrt(rod["E"] * rod["I"] / (rod["rho"] * rod["A"] * rod["L"] ** 4))
    w_op = 3600 * 2 * math.pi / 60
    assert st.groups == ("response",) and st.near is None and st.orders == () and st.windows == {}
    assert not {"pd1", "pd2", "width", "h2_peak", "h3_peak"} & set(st.samples.keys)
    assert st.samples.designs[0] is not None and st.samples.ok.all()
    data = st.as_dict()
    rows = {x["key"]: x for x in data["searches"]}
    for key, multiple in (("parametric", 2.0), ("superharmonic_2", 0.5), ("superharmonic_3", 1 / 3)):
        x = rows[key]
        assert not x["searched"] and x["window"] is None and x["window_rpm"] is None
        assert x["ratio"] == pytest.approx(multiple * w1 / w_op, rel=1e-9)
        assert x["rpm"] == pytest.approx(multiple * w1 * 60 / (2 * math.pi), rel=1e-9)
    lines = "\n".join(st.summary_lines())
    assert (f"the principal parametric resonance at {2 * w1 * 60 / (2 * math.pi):.0f} rpm (Omega 2) is far "
            f"above the operating speed ({2 * w1 / w_op:.3g} times): not searched") in lines
    # no number of the JSON is a window of a resonance that was not searched
    rpm1 = w1 * 60 / (2 * math.pi)
    bounds = [f * m * rpm1 for m, marg in ((2.0, 0.25), (0.5, 0.15), (1 / 3, 0.15))
              for f in (1 - marg, 1 + marg)]

    def numbers(obj):
        if isinstance(obj, dict):
            for v in obj.values():
                yield from numbers(v)
        elif isinstance(obj, (list, tuple)):
            for v in obj:
                yield from numbers(v)
        elif isinstance(obj, float):
            yield obj

    for v in numbers(data):
        for b in bounds:
            assert v != pytest.approx(b, rel=1e-6) and v != pytest.approx(b / rpm1, rel=1e-6)
    html = tolerance_report(st, tmp_path / "rep").read_text()
    assert "far above the operating speed" in html and "not searched" in html
    # asked for the instability only, there is nothing to compute: one line saying why
    with pytest.raises(cs.ParameterError, match="quantities.*far above the operating speed"):
        tolerance_study(rod, {"m_slider": "2g"}, n=3, rpm=3600, quantities=["instability"],
                        executor="serial", progress=False)


def _json_without_run(path: Path) -> dict:
    data = json.loads(path.read_text())
    for k in ("timings", "provenance"):
        data.pop(k)
    return data


def test_cli_takes_the_operating_speed_from_the_rod_file(tmp_path, capsys, monkeypatch):
    """`--physical rod.toml` without --rpm is the file's [operating] rpm: the same study as
    --rpm 3600, bit for bit, the file read once for the rod and its speed; a different --rpm is
    refused in one line naming it."""
    from cranksynth.study import spec

    reads = []
    real = spec.load_toml
    monkeypatch.setattr(spec, "load_toml",
                        lambda path, *a, **k: reads.append(str(path)) or real(path, *a, **k))
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    argv = ["tolerance", "--physical", str(COMPRESSOR), "--tol", "m_slider=2g", "--n", "2", "--serial",
            "--quiet"]
    assert main([*argv, "--json", str(a)]) == 0
    assert reads == [str(COMPRESSOR)]
    assert main([*argv, "--rpm", "3600", "--json", str(b)]) == 0
    da, db = _json_without_run(a), _json_without_run(b)
    assert da["operating"]["rpm"] == 3600.0 and da == db
    capsys.readouterr()
    assert main([*argv, "--rpm", "3000"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("cranksynth: error: --rpm=3000") and "3600" in err
    assert main([*argv, "--omega", "0.05"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("cranksynth: error: --omega=0.05")
