"""Behaviour preserved: today's numbers against the golden file of the single-mode core.

tests/golden/special_points.json was written by tests/golden/make_golden.py
from the two-state core before it became the layered, any-model core: every
located special point of the 27 Table 6.1 cases in both variants, and the
default study's report numbers (on the printed form, the single-mode core's).
The same algorithms on the same meshes must give the same numbers to rounding
(1e-9 asserted).  The one exception is the tongue tip's Omega: the golden value
came from a Brent minimization with ``xatol = 1e-9`` of the PD boundary, whose minimum is flat in Omega (the
parameter is stationary there, so Omega is the poorly determined
coordinate); the engine now locates the turning point to an arclength
bracket of 1e-11.  Its xi agrees to 1e-9 relative, its Omega to 5e-8.
Seven special points' amplitudes were replaced (printed 17 LP2, 24 PD1;
consistent 5 LP1, 8 LP2, 21 LP2, 24 LP2, 26 LP1): the golden values had
been refined on the sub-step before a peak that lies just past a sub-step
end, 4e-10 to 5e-8 low; the values now in the file agree to 4e-12 with
max|v| of one DOP853 period (rtol 1e-12) from the orbit's start.
"""

import json
from pathlib import Path

import numpy as np
import pytest

import cranksynth as cs
from cranksynth.study import run_study

GOLDEN = json.loads((Path(__file__).parent / "golden" / "special_points.json").read_text())


@pytest.mark.parametrize("variant", ["printed", pytest.param("consistent", marks=pytest.mark.slow)])
def test_table_6_1_special_points_unchanged(variant):
    for n in range(1, 28):
        want = GOLDEN["cases"][f"{variant}/{n}"]
        br = cs.frequency_response(cs.case(n, variant=variant), omega=(0.3, 3.0))
        got = br.special_points
        assert [sp.kind for sp in got] == [p["kind"] for p in want], (variant, n)
        for sp, p in zip(got, want, strict=True):
            assert sp.omega == pytest.approx(p["omega"], abs=1e-9), (variant, n, sp.label)
            assert sp.amplitude == pytest.approx(p["amplitude"], abs=1e-9), (variant, n, sp.label)
            assert np.abs(np.sort_complex(sp.multipliers)
                          - np.sort_complex(np.array([complex(*m) for m in p["multipliers"]]))).max() < 1e-8
        assert br.complete, (variant, n)


#: The tongue's step of the golden run (the study's default then; now TongueOptions' own).
GOLDEN_TONGUE_STEP = {"ds_max": 0.01}


@pytest.fixture(scope="module")
def report_data():
    # the golden numbers are the single-mode core's: the default study on the printed (4.21),
    # its tongue followed with the steps the golden run took
    return run_study({"variant": "printed", "tongue": GOLDEN_TONGUE_STEP}, quick=False, progress=False).data


def test_default_tongue_step_locates_the_same_tip():
    # the study's tongue now takes TongueOptions' steps (a third of the points): the located
    # tip is the golden one to the PD points' own convergence (newton_tol 1e-10), not rounding
    from cranksynth.core.continuation import TongueOptions, special_point_curve
    from cranksynth.study.spec import design_of, study_spec, tongue_bounds

    design, _ = design_of(study_spec({"variant": "printed"}))
    iv = cs.instability_width(design, near=2.0)
    bounds, om = tongue_bounds(design, "xi", 2.0)
    cv = special_point_curve(iv.pd1, "xi", bounds, omega=om, options=TongueOptions())
    ((w, xi),) = cv.turning_points
    g = GOLDEN["report"]["tongue.tip"]
    assert xi == pytest.approx(g["value"], rel=1e-8)
    assert w == pytest.approx(g["omega"], abs=5e-8)
    assert cv.complete and len(cv.omega) < 80


def test_default_report_numbers_unchanged(report_data):
    d, g = report_data, GOLDEN["report"]
    got = [(p["kind"], p["omega"], p["amplitude"]) for p in d["response"]["special_points"]]
    want = [(p["kind"], p["omega"], p["amplitude"]) for p in g["response.special_points"]]
    assert [a[0] for a in got] == [b[0] for b in want]
    assert np.allclose([a[1:] for a in got], [b[1:] for b in want], rtol=0, atol=1e-9)
    for k in ("omega", "amplitude", "spectral_radius"):
        assert d["operating"][k] == pytest.approx(g["operating"][k], abs=1e-9)
    assert np.allclose([h["amplitude"] for h in d["operating"]["harmonics"]], g["operating.harmonics"],
                       rtol=0, atol=1e-12)
    iv = d["instability"]
    assert iv["width"] == pytest.approx(g["instability"]["width"], abs=1e-9)
    assert iv["pd1"]["omega"] == pytest.approx(g["instability"]["pd1"], abs=1e-9)
    assert iv["pd2"]["omega"] == pytest.approx(g["instability"]["pd2"], abs=1e-9)
    tip = d["tongue"]["tip"]
    assert tip["value"] == pytest.approx(g["tongue.tip"]["value"], rel=1e-9)
    assert tip["omega"] == pytest.approx(g["tongue.tip"]["omega"], abs=5e-8)
    for c, gc in zip(d["superharmonic"]["curves"], g["superharmonic"], strict=True):
        assert c["order"] == gc["order"]
        assert np.allclose(c["amplitude"], gc["amplitude"], rtol=1e-9, atol=1e-15)
        assert c["at_design"] == pytest.approx(gc["at_design"], rel=1e-9)
    pdb = [[(p["kind"], p["omega"]) for p in b["special_points"]] for b in d["pd_branches"]["branches"]]
    assert [[k for k, _ in b] for b in pdb] == [[p["kind"] for p in b] for b in g["pd_branches"]]
    for b, gb in zip(pdb, g["pd_branches"], strict=True):
        assert np.allclose([w for _, w in b], [p["omega"] for p in gb], rtol=0, atol=1e-9)
    o = d["optimization"]
    assert o["objective"] == pytest.approx(g["optimization"]["objective"], rel=1e-9)
    for k, v in g["optimization"]["design"].items():
        assert o["design"][k] == pytest.approx(v, rel=1e-9, abs=1e-12)
