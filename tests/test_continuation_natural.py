"""The natural-parameter algorithm and the Branch helpers, against closed forms and the
branch's own points."""

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

import cranksynth as cs
from cranksynth.core.collocation import CollocationOptions
from cranksynth.core.continuation import NaturalOptions, NaturalStop, frequency_response, natural
from cranksynth.errors import ConvergenceError, ParameterError

ZETA, F = 0.05, 0.1
SECANT = NaturalOptions(predictor="secant", collocation=CollocationOptions(ntst=40))


def _linear(t, x, p):
    return [x[1], -2 * p["zeta"] * x[1] - x[0] + p["F"] * ca.cos(p["omega"] * t)]


def _duffing(t, x, p):
    return [x[1], -2 * p["zeta"] * x[1] - x[0] - p["beta"] * x[0] ** 3 + p["F"] * ca.cos(p["omega"] * t)]


LINEAR = cs.models.ForcedODE("nat_linear", n=2, rhs=_linear, parameters={"zeta": ZETA, "F": F, "omega": 1.0})
DUFFING = cs.models.ForcedODE("nat_duffing", n=2, rhs=_duffing,
                              parameters={"zeta": 0.05, "beta": 0.1, "F": 0.2, "omega": 1.0})


class _Bounded(cs.models.ForcedODE):
    # beyond |x0| = 0.5 a converged orbit is refused: the corrector must fail where the
    # linear response's closed-form amplitude passes 0.5
    output_bound = 0.5


BOUNDED = _Bounded("nat_bounded", n=2, rhs=_linear, parameters={"zeta": ZETA, "F": F, "omega": 1.0})


def amplitude(w, f=F):
    """max |x0| of x'' + 2 zeta x' + x = f cos(w t): f / |1 - w^2 + 2 i zeta w|."""
    return f / np.sqrt((1 - w**2) ** 2 + (2 * ZETA * w) ** 2)


@pytest.mark.parametrize("options", [NaturalOptions(), SECANT])
def test_linear_amplitude_along_omega_grid(options):
    ws = np.linspace(0.5, 1.5, 11)
    nb = natural(LINEAR.at(), ws, options=options)
    assert nb.status is NaturalStop.COMPLETE and nb.complete and nb.failure is None
    assert nb.solves == len(ws) and nb.halvings == 0
    np.testing.assert_array_equal(nb.values, ws)
    assert [o.omega for o in nb.orbits] == list(ws)
    # the collocation's error on these meshes is below 1e-10 relative
    np.testing.assert_allclose(nb.amplitude, amplitude(ws), rtol=1e-8)
    assert nb.stable.all()
    assert nb.ok and nb.message == f"complete: 11 of 11 values of omega, {nb.solves} solves"


def test_linear_amplitude_along_forcing_grid():
    fs = [0.05, 0.1, 0.2, 0.4]
    nb = natural(LINEAR.at(), fs, parameter="F", omega=0.9)
    assert nb.complete and nb.parameter == "F"
    assert [o.design.value("F") for o in nb.orbits] == fs
    np.testing.assert_allclose(nb.amplitude, amplitude(0.9, np.array(fs)), rtol=1e-8)


def test_secant_predictor_saves_iterations_on_a_nonlinear_branch():
    ws = np.linspace(0.5, 1.0, 11)
    prev = natural(DUFFING.at(), ws, options=NaturalOptions(collocation=SECANT.collocation))
    sec = natural(DUFFING.at(), ws, options=SECANT)
    assert prev.complete and sec.complete
    # the same orbits (Newton to its tolerance from either start) ...
    np.testing.assert_allclose(sec.amplitude, prev.amplitude, rtol=1e-9)
    # ... in fewer corrector iterations: the secant's start is O(h^2) off, the previous orbit's O(h)
    its = [sum(o.iterations for o in b.orbits[2:]) for b in (sec, prev)]
    assert its[0] < its[1]


def test_restarts_past_a_fold():
    # up through the upper fold of the hardening Duffing response (LP1 1.1201): past it the
    # previous orbit leads nowhere and periodic_orbit's cold starts reach the lower branch
    ws = np.linspace(1.0, 1.2, 11)
    nb = natural(DUFFING.at(), ws)
    assert nb.complete
    jump = int(np.argmax(np.diff(-nb.amplitude))) + 1
    assert ws[jump - 1] < 1.1201 < ws[jump] and nb.amplitude[jump] < 0.5 * nb.amplitude[jump - 1]
    assert jump in nb.restarts and len(natural(LINEAR.at(), ws).restarts) == 0


def _crossing() -> float:
    """The speed at which the linear response's amplitude reaches the bound 0.5."""
    return brentq(lambda w: amplitude(w) - 0.5, 0.9, 0.95)


def test_failure_names_the_parameter_where_the_corrector_fails():
    ws = np.linspace(0.8, 1.0, 5)
    nb = natural(BOUNDED.at(), ws)
    wc = _crossing()
    assert nb.status is NaturalStop.FAILED and not nb.complete
    np.testing.assert_array_equal(nb.values, ws[:3])
    fl = nb.failure
    assert fl.reason is NaturalStop.FAILED and fl.halvings == 0
    assert fl.target == fl.value == ws[3] and fl.reached == ws[2] < wc < fl.value
    assert "beyond the model's bound" in fl.message
    # the run's one line says how far it got, where it stopped and the corrector's reason
    assert not nb.ok and nb.message.startswith(
        f"failed: 3 of 5 values of omega, stopped after {ws[2]:.6g} heading for {ws[3]:.6g} "
        f"(last solve at {ws[3]:.6g}, 0 halvings): ")
    assert nb.message.endswith(fl.message)
    with pytest.raises(ConvergenceError) as err:
        nb.require()
    assert err.value is fl.error


def test_halvings_step_up_to_the_failing_parameter():
    ws = np.linspace(0.8, 1.0, 5)
    nb = natural(BOUNDED.at(), ws, options=NaturalOptions(max_halvings=3))
    wc = _crossing()
    fl = nb.failure
    assert nb.status is NaturalStop.FAILED and fl.halvings == 3 and nb.halvings == 3
    # only grid values are returned; the stepping stones of 1/8 of the spacing end where the
    # corrector fails, the first one past the crossing
    np.testing.assert_array_equal(nb.values, ws[:3])
    assert fl.target == ws[3]
    assert fl.reached < wc < fl.value
    assert fl.value - fl.reached == pytest.approx((ws[3] - ws[2]) / 8, rel=1e-12)
    assert fl.value - wc <= (ws[3] - ws[2]) / 8


def test_bound_on_solves():
    nb = natural(LINEAR.at(), np.linspace(0.5, 0.7, 5), options=NaturalOptions(max_solves=3))
    assert nb.status is NaturalStop.MAX_SOLVES and nb.solves == 3 and len(nb) == 3
    assert nb.failure.reason is NaturalStop.MAX_SOLVES and nb.failure.target == pytest.approx(0.65)
    with pytest.raises(ConvergenceError, match="3 corrector solves"):
        nb.require()


@pytest.mark.parametrize("kwargs,field", [
    ({"parameter": "G", "omega": 1.0}, "parameter"),
    ({"parameter": "F"}, "omega"),
    ({"omega": 1.0}, "omega"),
    ({"values": []}, "values"),
    ({"values": [0.5, np.nan]}, "values"),
    ({"values": [0.5, 0.5], "options": SECANT}, "values"),
    ({"options": {"max_solves": 3}}, "options"),
])
def test_bad_requests(kwargs, field):
    kwargs = {"values": [0.5, 0.6], **kwargs}
    with pytest.raises(ParameterError, match=field):
        natural(LINEAR.at(), **kwargs)


@pytest.mark.parametrize("kwargs,field", [
    ({"predictor": "tangent"}, "predictor"), ({"max_halvings": 31}, "max_halvings"),
    ({"max_solves": 0}, "max_solves"), ({"predictor": "secant"}, "collocation"),
    ({"collocation": {"ntst": 4}}, "collocation"), ({"max_halving": 2}, "max_halving")])
def test_bad_options(kwargs, field):
    with pytest.raises(ParameterError, match=field):
        NaturalOptions(**kwargs)


@pytest.fixture(scope="module")
def fold_branch():
    # the hardening Duffing response bends over: two folds bound the unstable middle branch
    return frequency_response(DUFFING.at(), omega=(0.8, 2.0))


def _passes(br, w: float) -> int:
    """How often the branch passes the speed w (sign changes of omega - w between points)."""
    d = np.asarray(br.omega) - w
    return int(np.sum(d[:-1] * d[1:] < 0))


def test_unstable_band_of_a_fold(fold_branch):
    br = fold_branch
    lps = sorted(sp.omega for sp in br.points("LP"))
    assert len(lps) == 2 and br.complete
    (band,) = br.unstable_bands()
    assert band.located and (band.lo, band.hi) == (lps[0], lps[1])
    # exactly the unstable points of the branch, each inside the band
    inside = np.zeros(len(br), bool)
    inside[band.first:band.last + 1] = True
    np.testing.assert_array_equal(inside, ~np.asarray(br.stable))
    # (the first unstable point is the corrected point beside the located fold: 1e-16 off it)
    assert np.all((br.omega[inside] >= band.lo - 1e-12) & (br.omega[inside] <= band.hi + 1e-12))


def test_fold_region_is_where_the_branch_passes_three_times(fold_branch):
    br = fold_branch
    (region,) = br.fold_regions()
    assert region.located and region.width > 0
    assert {region.lo_point.label, region.hi_point.label} == {"LP1", "LP2"}
    for w in np.linspace(region.lo, region.hi, 7)[1:-1]:
        assert _passes(br, w) == 3
    for w in (region.lo - 0.01, region.hi + 0.01, 0.9, 1.6):
        assert _passes(br, w) == 1


def test_peak_of_the_bent_response(fold_branch):
    br = fold_branch
    (i,) = br.peaks()
    a = np.asarray(br.amplitude)
    assert i == int(np.argmax(a)) and a[i - 1] < a[i] >= a[i + 1]
    # the peak of the upper branch lies just below the upper fold, on the stable side
    assert br.stable[i] and br.omega[i] < br.points("LP")[0].omega


def test_orbit_at_against_the_closed_form():
    br = frequency_response(LINEAR.at(), omega=(0.6, 1.4))
    for w in (0.65, 0.97, 1.0, 1.33):
        orb = br.orbit_at(w)
        assert orb.omega == w
        assert orb.amplitude == pytest.approx(amplitude(w), rel=1e-8)
    i = len(br) // 2
    at = br.orbit_at(float(br.omega[i]))
    np.testing.assert_array_equal(at.mesh_x, br.orbit(i).mesh_x)
    with pytest.raises(ParameterError, match="omega"):
        br.orbit_at(-1.0)


def test_orbit_at_takes_the_first_pass_in_a_fold_region(fold_branch):
    br = fold_branch
    region = br.fold_regions()[0]
    w = 0.5 * (region.lo + region.hi)
    # the first pass along the branch (from 0.8 up) is the upper, resonant branch
    first = int(np.nonzero((br.omega[:-1] - w) * (br.omega[1:] - w) <= 0)[0][0])
    lo_amp, hi_amp = sorted(br.amplitude[first:first + 2])
    assert lo_amp - 1e-3 <= br.orbit_at(w).amplitude <= hi_amp + 1e-3
    assert br.orbit_at(w).amplitude > max(br.amplitude[-1], 1.0)


def test_unstable_band_to_the_range_ends():
    # negative damping: every orbit is unstable (multipliers exp(+zeta T) outside the circle),
    # so the band is the whole computed range, neither end a located point
    br = frequency_response(LINEAR.at(zeta=-0.05), omega=(0.6, 0.8))
    assert not np.asarray(br.stable).any()
    (band,) = br.unstable_bands()
    assert not band.located and band.lo_point is None and band.hi_point is None
    assert (band.lo, band.hi) == br.covered and (band.first, band.last) == (0, len(br) - 1)
    assert br.fold_regions() == () and len(br.peaks()) == 0
