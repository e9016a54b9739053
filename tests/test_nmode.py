"""The N-mode Galerkin rod through the toolkit: orbits, Floquet, continuation, modal tools.

The model's equations are checked against the PDE and sympy in
tests/test_galerkin.py; here the core's answers on it are checked against
closed forms (the linear modal response, the modes at rest), against the
single-mode "galerkin" variant (N = 1), and for convergence in N.
"""

import math

import numpy as np
import pytest

import cranksynth as cs


def _linear_Q(N: int, xi: float, mu2: float, om: float) -> np.ndarray:
    """Complex amplitudes Q_n of q_n = Im(Q_n e^{i Om t}):
    q_n'' + 2 mu2 n^4 q_n' + n^4 q_n = (2/(n pi)) xi Om^2 sin(Om t)."""
    n = np.arange(1, N + 1)
    return (2.0 / (n * math.pi)) * xi * om**2 / (n**4 - om**2 + 2j * mu2 * n**4 * om)


@pytest.mark.parametrize("om", [0.5, 1.5, 4.0])
def test_linear_limit_is_the_modal_closed_form(om):
    # xi -> 0: each mode's forced response is its modal equation's; the error is O(xi) relative
    errs = []
    for xi in (1e-3, 1e-4):
        d = cs.Design(S=0.5, xi=xi, mu2=0.02, modes=4, variant="galerkin")
        orb = cs.periodic_orbit(d, om)
        Q = _linear_Q(4, xi, 0.02, om)
        got = np.array([orb.harmonic(1, mode=j) for j in range(1, 5)])
        errs.append(np.abs(got - np.abs(Q)).max() / np.abs(Q).max())
    assert errs[0] < 5e-3
    # halving no better than O(xi): a tenth of xi gives at least a sixth of the error
    assert errs[1] < errs[0] / 6


def test_modes_at_rest_are_pinned_pinned_and_decay_as_mu2_n4():
    d = cs.Design(S=0.5, xi=1e-6, mu2=0.02, modes=4, variant="galerkin")
    fr = cs.natural_frequencies(d)
    assert np.allclose(fr, [1.0, 4.0, 9.0, 16.0], rtol=0, atol=1e-12)
    # Floquet exponents: real parts -mu2 n^4 (each mode a pair).  With xi -> 0 the
    # system is the unforced one, whatever the speed; the speed sets the period T and
    # so the smallest multiplier exp(-mu2 4^4 T): at Omega = 1.5 it is 5e-10, which the
    # product of the transfer matrices resolves to about 1e-16 / 5e-10 relative (at
    # Omega = 0.05 it would be exp(-643): lost to rounding, see docs/numerics.md).  The
    # automatic mesh (36 intervals) holds that multiplier to mesh_tol in absolute terms
    # only (its exponent 4e-6 off): 96 intervals resolve its decay rate to 1e-8.
    orb = cs.periodic_orbit(d, 1.5, options=cs.CollocationOptions(ntst=96))
    assert orb.multipliers.shape == (8,)
    re = np.sort(np.log(np.abs(orb.multipliers)) / orb.period)
    want = np.sort(np.repeat(-0.02 * np.arange(1, 5) ** 4, 2))
    assert np.allclose(re, want, rtol=1e-5)


def test_every_modes_decay_rate_is_resolved_at_low_speed_by_default():
    """At Omega 0.3 (period 21) and light damping the multipliers of modes 2 and 3
    matter (|mu| 0.51 and 0.034): the automatic mesh resolves them, not only the
    forcing.  On h_max's 53 intervals mode 3 decayed at -0.16109 for -0.162 and
    mode 2's multiplier was 4e-6 off."""
    mu2 = 0.002
    d = cs.Design(S=0.5, xi=1e-5, mu2=mu2, modes=3, variant="galerkin")
    orb = cs.periodic_orbit(d, 0.3)
    re = np.sort(np.log(np.abs(orb.multipliers)) / orb.period)
    # the linear modes at xi -> 0: q_n'' + 2 mu2 n^4 q_n' + n^4 q_n = 0, decay rate -mu2 n^4
    want = np.sort(np.repeat(-mu2 * np.arange(1, 4) ** 4, 2))
    assert np.allclose(re, want, rtol=1e-5, atol=0)


def test_one_mode_galerkin_rod_is_the_galerkin_variant():
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="galerkin")
    a = cs.frequency_response(d, omega=(0.8, 2.4))
    b = cs.frequency_response(d.replace(modes=1), omega=(0.8, 2.4))
    kinds = ["LP", "LP", "PD", "PD"]
    assert [s.kind for s in a.special_points] == [s.kind for s in b.special_points] == kinds
    assert np.allclose([s.omega for s in a.special_points], [s.omega for s in b.special_points], atol=1e-12)


def test_second_mode_brings_a_neimark_sacker_region_and_mid_span_misses_even_modes():
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, modes=2, variant="galerkin")
    br = cs.frequency_response(d, omega=(4.2, 5.5))
    ns = br.points("NS")
    assert len(ns) >= 1 and br.complete
    # at the NS a complex pair is on the unit circle
    assert np.min(np.abs(np.abs(ns[0].multipliers) - 1.0)) < 1e-6
    # near the second mode's resonance the mid-span (a node of sin 2 pi x) underestimates the deflection
    orb = cs.periodic_orbit(d, 3.9)
    assert orb.span_amplitude > 1.5 * orb.amplitude
    v = orb.deflection(np.linspace(0, 1, 101))
    assert orb.span_amplitude == pytest.approx(np.abs(v).max(), rel=1e-3)


def test_campbell_crossings_are_where_the_orders_meet_the_modes():
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, modes=3, variant="galerkin")
    c = cs.campbell(d, omega=(0.1, 4.5), orders=(1, 2, 3))
    for x in c.crossings:
        assert x.order * x.omega == pytest.approx(cs.natural_frequencies(d, x.omega)[x.mode - 1], abs=1e-9)
    # the order-2 line meets mode 2 near Omega = 2 (the principal parametric resonance)
    assert any(x.order == 2 and x.mode == 2 and abs(x.omega - 2.0) < 0.01 for x in c.crossings)


def test_modal_convergence_of_case_5(full):
    """Special points of case 5 converge with N: the change from N = 5 to 6 is below 1e-6
    (full); by default N = 1..3 on 0.3..2.6, where they already settle."""
    modes, hi = ((1, 2, 3, 4, 5, 6), 3.0) if full else ((1, 2, 3), 2.6)
    mc = cs.modal_convergence(cs.case(5), omega=(0.3, hi), modes=modes, near=2.0)
    assert mc.rows and all(b.complete for b in mc.branches.values())
    last, prev = str(modes[-1]), str(modes[-2])
    for row in mc.rows:
        if row["kind"] in ("LP", "PD") and row["omega"][prev] is not None:
            assert abs(row["omega"][last] - row["omega"][prev]) < (1e-6 if full else 1e-4), row
    # and the single mode misses by more than the higher ones change
    w1 = [r["omega"]["1"] for r in mc.rows if r["kind"] == "PD"]
    wn = [r["omega"][last] for r in mc.rows if r["kind"] == "PD"]
    assert max(abs(a - b) for a, b in zip(w1, wn, strict=True)) > 1e-5
    assert mc.widths[modes[-1]].status is cs.IntervalStatus.COMPLETE


def test_modal_convergence_reuses_a_given_response_and_refuses_another():
    """A response and interval computed already for one N (a study's own) are used as given, and
    the rows are those of computing them afresh; a branch over another range, or of another N,
    is refused with the field named."""
    d1 = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="galerkin", modes=1)
    rng, near = (1.7, 2.4), 2.0
    br, iv = cs.frequency_response(d1, omega=rng), cs.instability_width(d1, near=near)
    fresh = cs.modal_convergence(d1, omega=rng, modes=(1, 2), near=near)
    given = cs.modal_convergence(d1, omega=rng, modes=(1, 2), near=near, known={1: (br, iv)})
    assert given.branches[1] is br and given.widths[1] is iv
    assert [r["label"] for r in given.rows] == [r["label"] for r in fresh.rows] == ["PD1", "PD2"]
    for a, b in zip(given.rows, fresh.rows, strict=True):
        # the same computations: the same located points (to the location tolerance)
        assert a["omega"]["1"] == pytest.approx(b["omega"]["1"], abs=1e-9)
        assert a["omega"]["2"] == b["omega"]["2"]
    other = cs.frequency_response(d1, omega=(1.7, 2.3))
    for bad in ({1: (other, iv)}, {2: (br, iv)}, {1: (br, None)}):
        with pytest.raises(cs.ParameterError) as exc:
            cs.modal_convergence(d1, omega=rng, modes=(1, 2), near=near, known=bad)
        assert exc.value.name == "known"


def test_bad_modes_input_names_the_field():
    for bad in (0, 13, 2.5, True, "4"):
        with pytest.raises(cs.ParameterError) as exc:
            cs.Design(S=0.5, xi=0.01, mu2=0.02, modes=bad, variant="galerkin")
        assert exc.value.name == "modes"
    with pytest.raises(cs.ParameterError) as exc:
        cs.Design(S=0.5, xi=0.01, mu2=0.02, modes=3, variant="printed")
    assert exc.value.name == "variant"
    with pytest.raises(cs.ParameterError) as exc:
        cs.natural_frequencies(cs.case(5), kind="axial")
    assert exc.value.name == "kind"


def test_bending_stress_of_several_modes_is_the_curvature_of_the_shape():
    # the N-mode rod's curvature (from the model's shape weights) against a finite
    # difference of its deflection, and peak_stress's bending against E c max|v_xx| / L
    d, sc = cs.Design.from_physical(L=0.5, r=0.005, E=210e9, I=0.02 * 0.004**3 / 12, A=0.02 * 0.004,
                                    rho=7850.0, m_slider=0.157, mu_c=3.56e7, modes=3, variant="galerkin")
    orb = cs.periodic_orbit(d, 2.6)
    h = 1e-4
    xs = np.linspace(0.05, 0.95, 19)
    fd = (orb.deflection(xs + h) - 2 * orb.deflection(xs) + orb.deflection(xs - h)) / h**2
    assert np.abs(fd - orb.deflection(xs, derivative=2)).max() < 1e-6 * np.abs(fd).max()
    st = cs.peak_stress(orb, sc)
    grid = np.abs(orb.deflection(np.linspace(0, 1, 401), orb.t[::2], derivative=2)).max()
    assert st.bending == pytest.approx(sc.E * sc.c * grid / sc.length, rel=2e-3)
    assert st.bending >= sc.E * sc.c * grid / sc.length * (1 - 1e-9)     # the located max is no lower
