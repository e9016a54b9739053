"""Frequency-response continuation: special points against independent references."""

import numpy as np
import pytest
import reference as ref

import cranksynth as cs
from cranksynth.core.collocation import CollocationOptions
from cranksynth.core.continuation import ContinuationOptions
from cranksynth.core.floquet import event_functions


@pytest.fixture(scope="module")
def case5():
    return cs.frequency_response(cs.case(5), omega=(0.3, 3.0))


def _kinds(br):
    return [(sp.kind, sp.omega) for sp in br.special_points]


def test_case5_points_match_design_numbers(case5):
    # docs/validation.md section 2 / issue 4: LP 0.9385508, 0.906931; PD 1.8297367, 2.2266866.
    got = _kinds(case5)
    assert [k for k, _ in got] == ["LP", "LP", "PD", "PD"]
    expected = [0.9385508, 0.906931, 1.8297367, 2.2266866]
    for (_, om), ex in zip(got, expected, strict=True):
        assert om == pytest.approx(ex, abs=1e-6)
    assert case5.stop_reason is cs.StopReason.LEFT_RANGE
    assert case5.segments[0].exit == ("omega", 3.0)
    assert case5.complete and case5.covered == (0.3, pytest.approx(3.0, abs=1e-12))
    assert case5.values[-1] == pytest.approx(3.0, abs=1e-12)


@pytest.mark.parametrize("kind,bracket,index", [
    ("LP", (0.9, 1.0), 0), ("LP", (1.0, 0.9), 1), ("PD", (1.5, 2.0), 2), ("PD", (2.0, 2.5), 3)])
def test_case5_points_match_shooting(case5, kind, bracket, index):
    sp = case5.special_points[index]
    rs = ref.shooting_special_point(cs.case(5), kind, bracket)
    # shooting locates to ~1e-11 (Brent in arclength, rtol 1e-12); ours to 1e-10
    assert sp.kind == kind
    assert sp.omega == pytest.approx(rs.omega, abs=1e-8)
    assert sp.amplitude == pytest.approx(rs.amplitude, abs=1e-8)
    assert sp.precision < 1e-7
    # the located orbit is where its test function vanishes
    psi = event_functions(sp.orbit.monodromy)[kind]
    assert abs(psi) < 1e-6


def test_stability_changes_at_special_points(case5):
    # unstable exactly between LP1/LP2 (middle branch) and PD1/PD2 (nose)
    om, st = case5.values, case5.stable
    lp1, lp2, pd1, pd2 = (sp.omega for sp in case5.special_points)
    i_lp1, i_lp2 = (sp.index for sp in case5.points("LP"))
    assert st[:i_lp1 + 1].all() and not st[i_lp1 + 1:i_lp2 + 1].any()
    inside = (om > pd1 + 1e-6) & (om < pd2 - 1e-6)
    outside = (om > lp1 + 0.05) & ((om < pd1 - 1e-6) | (om > pd2 + 1e-6))
    assert not st[inside].any()
    assert st[outside].all()


def test_case2_resolves_two_close_folds():
    # issue 4: AUTO's defaults report one fold where fine steps show two
    # (0.964565 and 0.964396, 1.7e-4 apart).
    br = cs.frequency_response(cs.case(2), omega=(0.3, 3.0))
    lps = [sp.omega for sp in br.points("LP")]
    assert len(lps) == 2
    assert lps[0] == pytest.approx(0.964565, abs=2e-6)
    assert lps[1] == pytest.approx(0.964396, abs=2e-6)


def test_case8_finds_pd_near_1_3517():
    br = cs.frequency_response(cs.case(8), omega=(0.3, 3.0))
    pds = [sp.omega for sp in br.points("PD")]
    assert len(pds) == 1 and pds[0] == pytest.approx(1.3517, abs=1e-4)
    rs = ref.shooting_special_point(cs.case(8), "PD", (1.2, 1.5))
    assert pds[0] == pytest.approx(rs.omega, abs=1e-8)


def _dense_scan(design, lo=0.3, hi=3.0, step=0.002):
    """Independent detection by natural-parameter sweeps up and down in Omega.

    PDs are bracketed by sign changes of det(M + I) along the up-sweep.  A
    sweep cannot follow a fold, so the two sweeps disagree exactly on the
    bistable intervals between a pair of folds: each run of grid points where
    they differ is bracketed by an LP at each end.
    """
    grid = np.arange(lo, hi + step / 2, step)
    up, down = [], []
    prev = None
    for om in grid:
        prev = cs.periodic_orbit(design, float(om), guess=prev)
        up.append(prev)
    prev = None
    for om in grid[::-1]:
        prev = cs.periodic_orbit(design, float(om), guess=prev)
        down.append(prev)
    down = down[::-1]
    pd = [(grid[i], grid[i + 1]) for i in range(len(grid) - 1)
          if np.sign(event_functions(up[i].monodromy)["PD"])
          != np.sign(event_functions(up[i + 1].monodromy)["PD"])]
    differ = np.array([np.abs(u.x0 - d.x0).max() > 1e-6 for u, d in zip(up, down, strict=True)])
    runs = []
    i = 0
    while i < len(grid):
        if differ[i]:
            j = i
            while j + 1 < len(grid) and differ[j + 1]:
                j += 1
            runs.append((i, j))
            i = j + 1
        else:
            i += 1
    lp = []
    for i, j in runs:
        lp.append((grid[max(i - 1, 0)], grid[i]))
        lp.append((grid[j], grid[min(j + 1, len(grid) - 1)]))
    return {"PD": pd, "LP": lp}


def _check_against_scan(design):
    br = cs.frequency_response(design, omega=(0.3, 3.0))
    scan = _dense_scan(design)
    for kind in ("PD", "LP"):
        found = [sp.omega for sp in br.points(kind)]
        for a, b in scan[kind]:
            assert any(a - 1e-9 <= om <= b + 1e-9 for om in found), (kind, a, b, found)
    # no spurious points: every PD is bracketed by the scan, and every fold
    # pair wider than two grid steps is a bistable run the sweeps disagree on
    for om in (sp.omega for sp in br.points("PD")):
        assert any(a - 1e-9 <= om <= b + 1e-9 for a, b in scan["PD"]), ("PD", om)
    lps = sorted(sp.omega for sp in br.points("LP"))
    assert len(lps) % 2 == 0
    for a, b in zip(lps[::2], lps[1::2], strict=True):
        if b - a > 0.004:
            assert any(x - 1e-9 <= a <= y + 1e-9 for x, y in scan["LP"]), ("LP", a)
            assert any(x - 1e-9 <= b <= y + 1e-9 for x, y in scan["LP"]), ("LP", b)
    assert not br.points("NS") and not br.points("BP")


@pytest.mark.slow
def test_every_case_against_dense_scan(full):
    cases = range(1, 28) if full else (2, 7, 9, 23)
    for c in cases:
        _check_against_scan(cs.case(c))


def test_refinement_changes_no_point_by_more_than_1e_7(case5):
    fine = ContinuationOptions(ds_max=0.025, ds0=0.005,
                               collocation=CollocationOptions(h_max=0.2))
    br = cs.frequency_response(cs.case(5), omega=(0.3, 3.0), options=fine)
    a = [sp.omega for sp in case5.special_points]
    b = [sp.omega for sp in br.special_points]
    assert len(a) == len(b)
    assert max(abs(x - y) for x, y in zip(a, b, strict=True)) < 1e-7


def test_failure_is_recorded_not_silent():
    opts = ContinuationOptions(newton_max_iter=1, ds_min=5e-3, ds0=0.05, ds_max=0.05,
                               newton_tol=1e-13)
    br = cs.frequency_response(cs.case(9), omega=(0.3, 3.0), options=opts)
    assert br.stop_reason is cs.StopReason.MIN_STEP
    assert "minimum step" in br.stop_detail
    assert br.values[-1] < 3.0 and not br.complete


def test_continuation_in_mass_ratio_matches_point_solves():
    d = cs.case(5)
    br = cs.continuation(d, "S", (0.5, 1.5), omega=0.5)
    assert br.parameter == "S" and br.values[-1] == pytest.approx(1.5, abs=1e-12)
    for i in (len(br) // 3, len(br) - 1):
        orb = cs.periodic_orbit(d.replace(S=float(br.values[i])), 0.5)
        assert br.amplitude[i] == pytest.approx(orb.amplitude_fast, abs=1e-10)
        assert np.abs(br.multipliers[i] - orb.multipliers).max() < 1e-9


def test_period_doubled_branch_from_pd2_is_stable_and_bends_left(case5):
    # softening principal parametric resonance (Figs. 4.2, 6.15): the
    # nontrivial branch from PD2 leans to lower Omega and is stable.
    pd2 = case5.points("PD")[1]
    b2 = cs.period_doubled_branch(pd2, omega=(1.6, 2.4))
    assert b2.k == 2
    assert b2.omega[5] < pd2.omega and b2.amplitude[5] > b2.amplitude[0]
    assert b2.stable[2:].all()


def test_period_doubled_branches_cut_where_the_loop_rejoins():
    """Case 5: the branch from PD1 returns at PD2; it is cut there, and PD2 gets no second copy."""
    br = cs.frequency_response(cs.case(5), omega=(0.3, 3.0))
    pd1, pd2 = br.points("PD")
    got = cs.period_doubled_branches(br, (0.3, 3.0))
    assert len(got) == 1 and got[0][0] is pd1
    b2 = got[0][1]
    assert abs(b2.omega[-1] - pd2.omega) < 1e-6
    assert b2.stop_reason is cs.StopReason.REJOINED and "rejoined" in b2.stop_detail
    # up to the cut the loop is traversed once: one fold, and it lies below both PDs
    folds = b2.points("LP")
    assert len(folds) == 1 and folds[0].omega < pd1.omega
    # each point of the cut branch is a genuine period-2 orbit away from its ends
    n = b2.states.shape[1] // 2
    odd = np.abs(b2.states[:, :n] - b2.states[:, n:]).max(axis=(1, 2))
    assert odd[len(odd) // 2] > 1e-2


@pytest.mark.parametrize("kw,name", [({"omega": (0.0, 3.0)}, "omega"), ({"omega": (2.0, 1.0)}, "omega")])
def test_bad_range(kw, name):
    with pytest.raises(cs.ParameterError) as exc:
        cs.frequency_response(cs.case(5), **kw)
    assert exc.value.name == name


def test_bad_parameter_name():
    with pytest.raises(cs.ParameterError) as exc:
        cs.continuation(cs.case(5), "L", (0, 1), omega=0.5)
    assert exc.value.name == "parameter"
