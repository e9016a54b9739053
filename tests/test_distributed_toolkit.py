"""The distributed rod in the toolkit: ``cs.Design(..., eta=...)`` through the public API.

Independent references: the closed-form pinned-pinned Timoshenko frequencies
and the fixed bar with an end mass (beta tan beta = 1/S); the test-only Radau
IIA shooting collocation of tests/distributed_periodic.py on the flat
right-hand side of the same discretization; the galerkin single-mode design's special points, which the
rod's must approach as O(eta^2) (docs/distributed.md section 5).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import cranksynth as cs
from cranksynth.errors import ParameterError
from cranksynth.rod import distributed as D

sys.path.insert(0, str(Path(__file__).parent))
from distributed_periodic import Collocation, harmonic  # noqa: E402
from test_distributed import timoshenko  # noqa: E402

pi = math.pi
CASE5 = dict(S=0.5, xi=0.01, mu2=0.02)


def rod(eta: float = 0.01, **kw) -> cs.Design:
    return cs.Design(**dict(CASE5, eta=eta, alpha2=3.1, **kw))


# ---------------------------------------------------------------------------
# natural frequencies against closed forms
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("eta,a2,a3", [(0.02, 3.1, 1.0), (0.005, 3.1, 1.0), (0.00231, 3.06, 1.0)])
def test_transverse_frequencies_are_timoshenkos(eta, a2, a3):
    d = cs.Design(**CASE5, eta=eta, alpha2=a2, alpha3=a3, modes=4)
    w = cs.natural_frequencies(d, omega=0.0, kind="transverse")
    exact = np.array([timoshenko(n, eta, a2, a3) for n in range(1, 5)])
    assert w.shape == (4,)
    assert np.max(np.abs(w / exact - 1)) < 1e-6


@pytest.mark.parametrize("S", [0.5, 0.0, 2.0])
def test_lowest_axial_frequency_is_the_bar_with_the_end_mass(S):
    beta = pi / 2 if S == 0 else brentq(lambda b: b * math.tan(b) - 1 / S, 1e-9, pi / 2 - 1e-12)
    eta = 0.01
    d = cs.Design(S=S, xi=0.01, mu2=0.02, eta=eta, alpha2=3.1)
    w = cs.natural_frequencies(d, kind="axial")
    assert abs(w[0] / (beta / (pi**2 * eta)) - 1) < 1e-6
    both = cs.natural_frequencies(d, kind="all")
    assert np.allclose(both, np.sort(np.r_[cs.natural_frequencies(d, kind="transverse"), w]), rtol=1e-12)


# ---------------------------------------------------------------------------
# periodic orbit against the test-only collocation
# ---------------------------------------------------------------------------


def q1_observable(p: dict, omega: float, disc):
    """q_1 = 2 int v sin(pi x) dx of a state row, the slider's share of v included."""
    sl = D.layout(disc)
    wb, we = D.modal_weights(disc, 1)

    def q1(t, X):
        phi = -np.arcsin(p["xi"] * np.sin(omega * t))
        return X[:, sl["b"]] @ wb - p["eta"] ** 2 * np.sin(phi) * X[:, sl["delta"]][:, 0] * we

    return q1


def toolkit_harmonic(orb, q1, nq: int = 12) -> complex:
    """(1/T) int q1 exp(-i Omega t) dt on the toolkit orbit's collocation polynomial."""
    s, w = np.polynomial.legendre.leggauss(nq)
    s, w = (s + 1) / 2, w / 2
    t = ((orb.mesh_tau[:, None] + s[None, :] * orb.mesh_h[:, None]) * orb.period).ravel()
    wt = (orb.mesh_h[:, None] * w[None, :]).ravel()
    y = q1(t, orb.state(t))
    return complex(np.sum(wt * y * np.exp(-1j * orb.omega * t)))


@pytest.mark.slow
@pytest.mark.parametrize("omega", [0.5, 1.5])
def test_periodic_orbit_agrees_with_the_test_only_collocation(omega, full):
    """The toolkit's orbit (structured stage blocks, Radau IIA with 4 stages on its own mesh, condensed
    Newton) against the test-only shooting collocation (the flat SX right-hand side and its Jacobian,
    3-stage Radau IIA on 120 uniform steps) of the same spatial discretization; the discretization's
    own convergence is measured in tests/test_distributed.py and docs/distributed.md section 8."""
    if omega < 1 and not full:
        pytest.skip("one speed unless CRANKSYNTH_FULL=1 (about 90 s each)")
    d = rod(0.01)
    orb = cs.periodic_orbit(d, omega)
    p = dict(d.as_dict(), omega=omega)
    p.pop("variant")
    p.pop("modes")
    disc = D.discretization(1)
    assert d.model.disc == disc
    pv = D.parameter_vector(p)
    ref = Collocation(D.rhs_jacobian_function(disc), pv, "radau").orbit(omega, np.zeros(disc.n_state), 120)
    c_ref = harmonic(ref, q1_observable(p, omega, disc))
    c_kit = toolkit_harmonic(orb, q1_observable(p, omega, d.model.disc))
    assert abs(c_kit - c_ref) / abs(c_ref) < 1e-7
    # the orbit's own harmonic of mode 1 leaves out the slider's O(eta^2 xi) share only
    assert abs(orb.harmonic(1, mode=1) / (2 * abs(c_kit)) - 1) < 1e-5     # harmonic(): 2 |c_1|
    assert orb.stable and np.max(np.abs(ref.multipliers)) < 1


def test_floquet_multipliers_carry_the_first_modes_damping():
    """Away from resonance the leading pair is the first flexural mode's: |mu1 mu2| = exp(-2 r T) with
    its Kelvin-Voigt decay rate r = mu2 w_1^2 (w_1 the Timoshenko frequency; docs/distributed.md 5.2)."""
    d = rod(0.01)
    omega = 1.5
    orb = cs.periodic_orbit(d, omega)
    mu = orb.multipliers[np.argsort(-np.abs(orb.multipliers))]
    assert mu.shape == (d.model.n,) and orb.stable
    w1 = timoshenko(1, 0.01, 3.1, 1.0)
    rate = d.mu2 * w1**2
    assert abs(math.log(abs(mu[0] * mu[1])) / (-2 * rate * orb.period) - 1) < 0.03
    assert abs(mu[2]) < abs(mu[1]) ** 4      # every other mode decays far faster


def test_continuation_in_a_design_parameter_reaches_the_direct_orbit():
    d = rod(0.01)
    br = cs.continuation(d, "xi", (0.01, 0.02), omega=1.5)
    assert br.complete
    direct = cs.periodic_orbit(d.replace(xi=0.02), 1.5)
    end = int(np.argmin(np.abs(br.values - 0.02)))
    assert abs(br.amplitude[end] / direct.amplitude - 1) < 1e-6


# ---------------------------------------------------------------------------
# special points approach the single-mode ones as O(eta^2)
# ---------------------------------------------------------------------------


def _pds(design) -> list[float]:
    # continued both ways from the middle of the tongue, stopping at the located PDs
    iv = cs.instability_width(design, near=2.03)
    assert iv.pd1 is not None and iv.pd2 is not None, iv.status
    return [iv.pd1.omega, iv.pd2.omega]


def _lps(design) -> list[float]:
    br = cs.frequency_response(design, omega=(0.85, 1.0))
    lps = sorted(sp.omega for sp in br.special_points if sp.label.startswith("LP"))
    assert br.complete and len(lps) == 2, [(sp.label, sp.omega) for sp in br.special_points]
    return lps


@pytest.mark.slow
def test_special_points_approach_the_single_mode_ones_as_eta_squared(full):
    """d(eta) = (rod's point) - (galerkin single-mode point) = d0 + c eta^2 + ...: the eta-dependent
    part falls by 4 per halving of eta; d0, an O(xi^2) remainder that no single-mode form has
    (docs/distributed.md 5.1, 5.3), is small."""
    etas = (0.02, 0.01, 0.005)
    single = cs.Design(**CASE5, variant="galerkin")
    finders = (_pds, _lps) if full else (_pds,)
    for find in finders:
        ref = np.array(find(single))
        d = np.array([np.array(find(rod(eta))) - ref for eta in etas])      # (eta, point)
        ratio = (d[0] - d[1]) / (d[1] - d[2])
        remainder = d[2] - (d[1] - d[2]) / 3                                   # Richardson, eta -> 0
        assert np.all(np.abs(d[2]) < np.abs(d[0])), (find.__name__, d)
        if find is _pds:
            # PD1 at 4 per halving; PD2 at ~5.8 over 0.02 -> 0.005: the axial-inertia amplification
            # of the parametric forcing adds an eta^4 part there (docs/distributed.md 5.3)
            assert abs(ratio[0] - 4) < 0.4 and 3.6 < ratio[1] < 6.5, (d, ratio)
            assert np.all(np.abs(remainder) < 6e-3), remainder
        else:
            # the fold at the higher speed (max |v| = 0.07) at 4 per halving; the one at the lower
            # speed (max |v| = 0.14) falls more slowly (3.1) and keeps a remainder of about -0.018:
            # at that amplitude the exact strains of the rod and the cubic truncation of the
            # single-mode equations differ by more than eta does (docs/distributed.md 8.4)
            assert abs(ratio[1] - 4) < 0.4 and abs(remainder[1]) < 6e-3, (d, ratio, remainder)
            assert 2.5 < ratio[0] < 4.4 and abs(remainder[0]) < 0.03, (d, ratio, remainder)


# ---------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("kw,field", [
    (dict(eta=0.0, alpha2=3.1), "eta"),
    (dict(eta=0.3, alpha2=3.1), "eta"),
    (dict(eta=-0.01, alpha2=3.1), "eta"),
    (dict(eta=0.01, alpha2=0.0), "alpha2"),
    (dict(eta=0.01, alpha2=-1.0), "alpha2"),
    (dict(eta=0.01, alpha2=3.1, alpha3=0.0), "alpha3"),
    (dict(eta=0.01, alpha2=3.1, alpha3=-2.0), "alpha3"),
    (dict(alpha2=3.1), "alpha2"),
    (dict(alpha3=1.2), "alpha3"),
    (dict(eta=0.01), "alpha2"),
    (dict(eta=0.01, alpha2=3.1, variant="printed"), "variant"),
])
def test_bad_input_names_the_field(kw, field):
    with pytest.raises(ParameterError) as err:
        cs.Design(**CASE5, **kw)
    assert err.value.field == field if hasattr(err.value, "field") else field in str(err.value)


def test_bad_kind_and_omega_are_refused():
    d = rod(0.01)
    with pytest.raises(ParameterError, match="kind"):
        cs.natural_frequencies(d, kind="shear")
    with pytest.raises(ParameterError, match="omega"):
        cs.natural_frequencies(d, omega=-1.0)


def test_structured_stage_block_equals_the_flat_right_hand_side():
    """The toolkit evaluates the rod by its structured stage blocks; they equal the flat SX right-hand
    side of rod.distributed and its Jacobian (degree 6 keeps the flat Jacobian cheap)."""
    disc = D.Discretization(1, 6, 6, 13)
    model = cs.models.distributed_rod(1, degree=6, axial_degree=6)
    rng = np.random.default_rng(3)
    x = 1e-3 * rng.standard_normal(model.n)
    p = dict(S=0.5, xi=0.01, mu2=0.02, mu3=0.01, mu4=0.02, eta=0.01, alpha2=3.1, alpha3=1.2, omega=1.3,
             offset=0.05)
    pk = np.array([p[k] for k in model.parameter_names])
    blk = np.asarray(model.stage_block_function(None)(0.7, x, pk)).T        # (n, 2 + n + np)
    f, J = D.rhs_jacobian_function(disc)(0.7, x, D.parameter_vector(p))
    f, J = np.asarray(f).ravel(), np.asarray(J)
    assert np.max(np.abs(blk[:, 0] - f)) < 1e-12 * (1 + np.max(np.abs(f)))
    assert np.max(np.abs(blk[:, 1:1 + model.n] - J)) < 1e-10 * (1 + np.max(np.abs(J)))
