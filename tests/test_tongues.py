"""Two-parameter LP/PD curves and the instability width."""

import numpy as np
import pytest
import reference as ref

import cranksynth as cs


@pytest.fixture(scope="module")
def case5_width():
    return cs.instability_width(cs.case(5))


def test_width_matches_frequency_response_and_shooting(case5_width):
    iv = case5_width
    assert iv.complete and iv.pd1.label == "PD1" and iv.pd2.label == "PD2"
    br = cs.frequency_response(cs.case(5), omega=(1.5, 2.6))
    pds = [sp.omega for sp in br.points("PD")]
    assert iv.pd1.omega == pytest.approx(pds[0], abs=1e-9)
    assert iv.pd2.omega == pytest.approx(pds[1], abs=1e-9)
    r1 = ref.shooting_special_point(cs.case(5), "PD", (1.5, 2.0))
    r2 = ref.shooting_special_point(cs.case(5), "PD", (2.0, 2.5))
    assert iv.width == pytest.approx(r2.omega - r1.omega, abs=1e-8)


def test_no_interval_gives_zero_width():
    # heavy damping, tiny xi: the parametric excitation is below threshold
    d = cs.Design(S=0.5, xi=0.001, mu2=0.05, variant="printed")
    orb = cs.periodic_orbit(d, 2.0)
    assert orb.stable
    iv = cs.instability_width(d)
    assert iv.width == 0.0 and iv.pd1 is None and iv.pd2 is None
    assert iv.status is cs.IntervalStatus.NO_INTERVAL and iv.complete


def test_other_instability_is_not_a_zero_width():
    # a heavy slider (S = 100) buckles the rod: at Omega = 2 a multiplier is
    # beyond +1, not below -1; there is no parametric interval to measure
    d = cs.Design(S=100.0, xi=0.01, mu2=0.02, variant="printed")
    orb = cs.periodic_orbit(d, 2.0)
    assert orb.multipliers[0].real > 1.0 and abs(orb.multipliers[0].imag) < 1e-12
    iv = cs.instability_width(d)
    assert iv.status is cs.IntervalStatus.OTHER_INSTABILITY
    assert np.isnan(iv.width) and not iv.complete


@pytest.fixture(scope="module")
def xi_tongue(case5_width):
    return cs.special_point_curve(case5_width.pd1, "xi", (0.0, 0.03), omega=(1.2, 3.0))


def test_pd_curve_passes_through_one_parameter_points(xi_tongue):
    cv = xi_tongue
    assert cv.kind == "PD" and cv.parameter == "xi"
    # the curve turns once, at the tip of the tongue, PD1 side below Omega_tip
    assert len(cv.turning_points) == 1
    om_tip, xi_tip = cv.turning_points[0]
    assert 0.0 < xi_tip < 0.01
    # points of the curve on either side of the tip are the PD1 / PD2 that a
    # one-parameter continuation at that xi locates
    for frac in (0.15, 0.4, 0.7, 0.9):
        i = int(frac * (len(cv.omega) - 1))
        iv = cs.instability_width(cs.case(5).replace(xi=float(cv.values[i])), near=om_tip)
        target = iv.pd1.omega if cv.omega[i] < om_tip else iv.pd2.omega
        assert cv.omega[i] == pytest.approx(target, abs=1e-8)


def test_tip_is_the_onset_of_instability(xi_tongue):
    om_tip, xi_tip = xi_tongue.turning_points[0]
    below = cs.instability_width(cs.case(5).replace(xi=0.995 * xi_tip), near=om_tip)
    above = cs.instability_width(cs.case(5).replace(xi=1.005 * xi_tip), near=om_tip)
    assert below.width == 0.0
    assert above.width > 0.0


def _tip_by_minimization(design, parameter, cv, xtol=1e-9):
    """The tip as the minimum over Omega of the boundary q_PD(Omega) (a
    bracketed root of det(M + I) in q at fixed Omega), by Brent's method on
    the Omega interval of the two curve points beside the least curve value:
    a route independent of the curve's turning-point location."""
    from scipy.optimize import brentq, minimize_scalar

    vals = np.asarray(cv.values, float)
    i = int(np.argmin(vals))
    w_lo, w_hi = sorted((float(cv.omega[max(i - 1, 0)]), float(cv.omega[min(i + 1, len(vals) - 1)])))
    q_hi = float(max(vals[max(i - 1, 0)], vals[min(i + 1, len(vals) - 1)])) * 1.05 + 1e-12
    q_lo = float(vals[i]) * 0.8
    cache = {"guess": None}

    def psi(q, w):
        orb = cs.periodic_orbit(design.replace(**{parameter: float(q)}), float(w), guess=cache["guess"])
        cache["guess"] = orb
        return float(np.linalg.det(orb.monodromy + np.eye(2)))

    def q_pd(w):
        return brentq(lambda q: psi(q, w), q_lo, q_hi, xtol=1e-14, rtol=4 * np.finfo(float).eps)

    res = minimize_scalar(q_pd, bounds=(w_lo, w_hi), method="bounded", options={"xatol": xtol})
    return float(res.x), float(res.fun)


def test_tip_matches_an_independent_minimization(xi_tongue):
    om, xi = _tip_by_minimization(cs.case(5), "xi", xi_tongue)
    assert xi_tongue.turning_points[0][1] == pytest.approx(xi, rel=1e-8)
    assert xi_tongue.turning_points[0][0] == pytest.approx(om, abs=1e-6)


def test_pd_curve_points_are_exact(xi_tongue):
    # every continued point satisfies psi_PD = 0 on its own orbit: re-solve a few
    cv = xi_tongue
    for i in np.linspace(0, len(cv.omega) - 1, 5).astype(int):
        d = cs.case(5).replace(xi=float(cv.values[i]))
        orb = cs.periodic_orbit(d, float(cv.omega[i]))
        assert abs(np.linalg.det(orb.monodromy + np.eye(2))) < 1e-7


def test_fold_curve_in_mass_ratio():
    br = cs.frequency_response(cs.case(5), omega=(0.8, 1.1))
    lp = br.points("LP")[0]
    cv = cs.special_point_curve(lp, "S", (0.3, 0.8), omega=(0.8, 1.1), both=True)
    assert cv.kind == "LP"
    i = int(np.argmin(np.abs(cv.values - 0.7)))
    s = float(cv.values[i])
    br2 = cs.frequency_response(cs.case(5).replace(S=s), omega=(0.8, 1.1))
    assert min(abs(sp.omega - cv.omega[i]) for sp in br2.points("LP")) < 1e-7


def test_bad_inputs(case5_width):
    with pytest.raises(cs.ParameterError):
        cs.special_point_curve(case5_width.pd1, "L", (0, 1))
    with pytest.raises(cs.ParameterError):
        cs.instability_width(cs.case(5), near=-2.0)
