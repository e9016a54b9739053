"""cranksynth.rod.mms against the numerical solution of eq. (4.21).

The numerical side: ``cranksynth.periodic_orbit`` (collocation; checked against
shooting in tests/test_collocation.py) for harmonics and Floquet multipliers,
``cranksynth.frequency_response`` for folds, and a small CVODES shooting with
pseudo-arclength below for the period-3 (subharmonic) branch, which the
collocation API cannot be started on from a state.
"""

from __future__ import annotations

import math
import warnings

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

import cranksynth as cs
from cranksynth.errors import ParameterError
from cranksynth.rod import mms
from cranksynth.rod.mms import coefficients as co
from cranksynth.rod.single_mode import rhs_expression, symbols

pi = math.pi


# ---------------------------------------------------------------------------
# numerical helpers
# ---------------------------------------------------------------------------


class _Chain:
    """periodic_orbit with the previous orbit as guess (a cheap continuation)."""

    def __init__(self, design):
        self.design, self.orbit = design, None

    def __call__(self, omega):
        self.orbit = cs.periodic_orbit(self.design, float(omega), guess=self.orbit)
        return self.orbit


def numerical_pd(design, guess, half_width):
    """PD of the period-1 branch near ``guess``: zero of det(M + I) by Brent."""
    orb = _Chain(design)

    def psi(w):
        return float(np.linalg.det(orb(w).monodromy + np.eye(2)))

    a, b = guess - half_width, guess + half_width
    fa, fb = psi(a), psi(b)
    while fa * fb > 0:
        half_width *= 1.6
        a, b = guess - half_width, guess + half_width
        fa, fb = psi(a), psi(b)
    return brentq(psi, a, b, xtol=1e-11)


def harmonic(design, omega, k):
    return cs.periodic_orbit(design, omega).harmonic(k)


def grid_minimum(values_S, amplitude):
    """Grid minimum refined by a parabola through the three lowest neighbours."""
    S = np.asarray(values_S)
    A = np.array([amplitude(s) for s in S])
    i = int(np.clip(np.argmin(A), 1, len(S) - 2))
    x, y = S[i - 1:i + 2], A[i - 1:i + 2]
    c = np.polyfit(x, y, 2)
    return float(-c[1] / (2 * c[0]))


_SHOOT = {}


def _shooting(variant):
    if variant not in _SHOOT:
        sym = symbols()
        tau = ca.SX.sym("tau")
        f = ca.substitute(rhs_expression(sym, variant), sym.t, tau)
        T = ca.SX.sym("T")
        dae = {"x": ca.vertcat(sym.x, tau), "p": ca.vertcat(sym.p, T), "ode": T * ca.vertcat(f, 1)}
        F = ca.integrator("mms_shoot", "cvodes", dae, 0.0, 1.0,
                          {"abstol": 1e-13, "reltol": 1e-11, "max_num_steps": 500000})
        x0, d5, W, k = ca.MX.sym("x0", 2), ca.MX.sym("d", 5), ca.MX.sym("W"), ca.MX.sym("k")
        xf = F(x0=ca.vertcat(x0, 0), p=ca.vertcat(d5, W, 2 * pi * k / W))["xf"][:2]
        _SHOOT[variant] = ca.Function("P", [x0, d5, W, k], [xf, ca.jacobian(xf, x0), ca.jacobian(xf, W)])
    return _SHOOT[variant]


def shoot(design, omega, x0, k):
    """Newton on the k-period shooting map; returns (x0, monodromy)."""
    P = _shooting(design.variant)
    x = np.array(x0, float)
    for _ in range(40):
        xf, J, _ = (np.asarray(a) for a in P(x, design.vector(omega)[:5], omega, k))
        r = xf.ravel() - x
        if np.linalg.norm(r) < 1e-11:
            return x, J
        x = x - np.linalg.solve(J - np.eye(2), r)
    raise RuntimeError("shooting did not converge")


def fold_of_branch(design, omega0, x0, k, direction, h=0.005, nmax=400):
    """Pseudo-arclength on (x0, Omega) from a k-periodic orbit until det(M - I) changes sign;
    returns the fold's Omega (secant on the test function)."""
    P = _shooting(design.variant)

    def G(y):
        xf, J, dW = (np.asarray(a) for a in P(y[:2], design.vector(y[2])[:5], y[2], k))
        return xf.ravel() - y[:2], np.hstack([J - np.eye(2), dW.reshape(2, 1)]), J

    y = np.array([*x0, omega0], float)
    _, DG, M = G(y)
    t = np.linalg.svd(DG)[2][-1]
    t *= direction * np.sign(t[2])
    psi_old = np.linalg.det(M - np.eye(2))
    for _ in range(nmax):
        for _attempt in range(10):
            yp = y + h * t
            z, ok = yp.copy(), False
            for _it in range(12):
                r, DG, M = G(z)
                F = np.concatenate([r, [t @ (z - yp)]])
                if np.linalg.norm(F) < 1e-11:
                    ok = True
                    break
                z = z - np.linalg.solve(np.vstack([DG, t]), F)
            if ok:
                break
            h /= 2
        else:
            raise RuntimeError("continuation failed")
        tn = np.linalg.svd(DG)[2][-1]
        tn = tn if tn @ t > 0 else -tn
        psi = np.linalg.det(M - np.eye(2))
        if psi * psi_old < 0:
            return float(y[2] + (z[2] - y[2]) * psi_old / (psi_old - psi))
        y, t, psi_old = z, tn, psi
    raise RuntimeError("no fold met")


# ---------------------------------------------------------------------------
# Omega ~ 2: PD1/PD2 within the estimated O(epsilon^2) error, shrinking with xi
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("scaling", ["distinguished", "fixed_mu2"])
def test_pd_within_estimated_error_and_error_shrinks(scaling):
    """mu2 = 4 xi keeps mu2 = O(epsilon) (the analysis' ordering) and includes the
    issue's (xi, mu2) = (0.005, 0.02); with mu2 = 0.02 fixed the tongue closes at
    xi = mu2/(2 Delta_4) = 0.00203, so that series stops at xi = 0.005."""
    xis = [0.0025, 0.005, 0.01] if scaling == "distinguished" else [0.005, 0.0075, 0.01]
    errors, ratios = [], []
    for xi in xis:
        d = cs.Design(S=0.5, xi=xi, mu2=4 * xi if scaling == "distinguished" else 0.02, variant="printed")
        r = mms.parametric_resonance(d)
        num = np.array([numerical_pd(d, w, 0.2 * e + 1e-4)
                        for w, e in zip(r.pd_omega_second_order, r.error_estimate, strict=True)])
        err = np.abs(num - r.pd_omega)
        # the first-order error is the estimated O(eps^2) term, up to O(eps^3)
        assert np.all(err <= 1.3 * r.error_estimate), (xi, num, r.pd_omega, r.error_estimate)
        # ... and the second-order prediction is an order closer
        assert np.all(np.abs(num - r.pd_omega_second_order) <= 25 * xi * r.error_estimate)
        errors.append(err.max())
        ratios.append(err.max() / xi**2)
        if scaling == "distinguished" and xi == 0.005:     # the point
            assert np.all(err <= r.error_estimate * 1.15)
    assert all(b > a for a, b in zip(errors, errors[1:], strict=False)), errors   # shrinks as xi -> 0
    if scaling == "distinguished":
        assert max(ratios) / min(ratios) < 1.25, ratios    # error ~ C xi^2


def test_pd_case5_against_reference_numbers():
    r = mms.parametric_resonance(cs.case(5))
    ref = np.array([1.8297367, 2.2266866])
    assert np.all(np.abs(ref - r.pd_omega) <= 1.3 * r.error_estimate)
    assert np.all(np.abs(ref - r.pd_omega_second_order) < 0.25 * np.abs(ref - r.pd_omega))
    # Table 6.2's "Analytical" PD column used Omega = 2 +- sqrt(...): half the width
    xg = 0.01 * math.sqrt(4 * co.delta4(0.5) ** 2)
    assert 2 - math.sqrt(xg**2 - 0.02**2) == pytest.approx(1.9034, abs=1e-4)
    assert r.pd_omega[0] == pytest.approx(2 - 2 * math.sqrt(xg**2 - 0.02**2))


@pytest.mark.filterwarnings("ignore:parametric resonance. no cubic term")
def test_bearing_friction_widens_tongue_as_mu_lin_predicts():
    """mu3 enters the O(xi) parametric term as mu4 - mu3 (dropped by the dissertation)."""
    w4 = np.diff([numerical_pd(cs.case(4), w, 0.003) for w in mms.parametric_resonance(cs.case(4))
                  .pd_omega_second_order])[0]
    w25 = np.diff([numerical_pd(cs.case(25), w, 0.003) for w in mms.parametric_resonance(cs.case(25))
                   .pd_omega_second_order])[0]
    p4, p25 = mms.parametric_resonance(cs.case(4)), mms.parametric_resonance(cs.case(25))
    assert w25 - w4 == pytest.approx(p25.width - p4.width, rel=0.1)
    assert w25 - w4 > 0.002


def test_period_doubled_branch_amplitude():
    """(4.62): the stable nontrivial branch against the numerical period-2 branch (Omega/2 harmonic)."""
    from cranksynth.core.continuation import period_doubled_branch

    d = cs.Design(S=0.5, xi=0.005, mu2=0.02, variant="printed")
    pd2 = cs.frequency_response(d, omega=(1.5, 2.6)).points("PD")[-1]
    b2 = period_doubled_branch(pd2, omega=(1.6, 2.6))
    r = mms.parametric_resonance(d)
    (a2,) = [c for c in r.curves[1:] if c.stable.all()]
    for W in (2.0, 1.95):
        o = cs.periodic_orbit(d, W, guess=b2.orbit(int(np.argmin(np.abs(b2.omega - W)))), k=2)
        assert o.stable
        order = np.argsort(a2.omega)
        assert o.harmonics(1)[0][1] == pytest.approx(np.interp(W, a2.omega[order], a2.amplitude[order]),
                                                     rel=0.02)      # measured 0.8 %, 0.6 %


# ---------------------------------------------------------------------------
# superharmonics: amplitudes and the suppressing mass ratios
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("variant", ["printed", "consistent"])
@pytest.mark.parametrize("S,mu3,mu4", [(0.0, 0, 0), (0.5, 0, 0), (1.3, 0, 0), (0.5, 0, 0.4),
                                       (0.2, 0.05, 0.1)])
def test_third_forcing_matches_numerical_third_harmonic(variant, S, mu3, mu4):
    xi, mu2 = 0.002, 0.002
    d = cs.Design(S=S, xi=xi, mu2=mu2, mu3=mu3, mu4=mu4, variant=variant)
    r = mms.superharmonic_resonance(d, 3)
    num = harmonic(d, 1 / 3, 3)
    assert num == pytest.approx(r.amplitude_at_resonance, rel=0.01)
    if mu3 == mu4 == 0 and S > 0:     # the printed f8_1 (E.5) is off by 10-100 %
        printed = mms.superharmonic_resonance(d, 3, coefficients="printed")
        assert abs(printed.amplitude_at_resonance / num - 1) > 0.1


@pytest.mark.parametrize("S", [0.0, 0.5, 1.0])
def test_half_forcing_matches_numerical_second_harmonic(S):
    d = cs.Design(S=S, xi=0.002, mu2=0.002, variant="printed")
    r = mms.superharmonic_resonance(d, 2)
    assert harmonic(d, 0.5, 2) == pytest.approx(r.peak_amplitude, rel=0.005)


def test_third_frequency_shift_sign():
    """f7 shifts the 1/3 peak; the re-derived f7 has the sign of the numerics, (E.2) not."""
    d = cs.Design(S=1.0, xi=0.05, mu2=0.0005, variant="printed")
    r = mms.superharmonic_resonance(d, 3)
    ch = _Chain(d)
    w = np.linspace(1 / 3 - 3.0e-4, 1 / 3 - 0.5e-4, 101)
    h = np.array([ch(x).harmonic(3) for x in w])
    peak = w[int(np.argmax(h))]
    assert peak - 1 / 3 == pytest.approx(r.peak_omega - 1 / 3, rel=0.25)
    assert np.sign(co.printed_f7_1(1.0)) == np.sign(peak - 1 / 3)    # E.2: shift of the wrong sign


def test_suppressing_mass_ratio_order2_against_grid():
    S_mms = mms.suppressing_mass_ratio(2)
    assert len(S_mms) == 1 and S_mms[0] == pytest.approx(6 / pi**2 - 0.5)
    num = grid_minimum(np.arange(0.095, 0.1205, 0.0005),
                       lambda s: harmonic(cs.Design(S=s, xi=0.01, mu2=0.02, variant="printed"), 0.5, 2))
    assert num == pytest.approx(S_mms[0], abs=2e-4)       # measured: 1.7e-5


@pytest.mark.parametrize("variant", ["printed", "consistent"])
def test_suppressing_mass_ratio_order3_against_grid(variant):
    S_mms = mms.suppressing_mass_ratio(3, variant=variant)
    assert len(S_mms) == 2
    printed = mms.suppressing_mass_ratio(3, coefficients="printed")
    for s0 in S_mms:
        num = grid_minimum(np.linspace(s0 - 0.02, s0 + 0.02, 41),
                           lambda s: harmonic(cs.Design(S=s, xi=0.01, mu2=0.002, variant=variant), 1 / 3, 3))
        assert num == pytest.approx(s0, abs=3e-4)
        assert min(abs(num - p) for p in printed) > 1e-3   # E.5's roots 0.1446, 1.7747 are off


def test_suppressing_mass_ratio_with_slider_friction():
    S3 = mms.suppressing_mass_ratio(3, mu4=0.4)
    assert len(S3) == 1
    num = grid_minimum(np.linspace(S3[0] - 0.1, S3[0] + 0.1, 41),
                       lambda s: harmonic(cs.Design(S=s, xi=0.002, mu2=0.002, mu4=0.4, variant="printed"),
                                          1 / 3, 3))
    assert num == pytest.approx(S3[0], abs=0.01)


# ---------------------------------------------------------------------------
# Omega ~ 3: the existence boundary of the subharmonic
# ---------------------------------------------------------------------------


@pytest.mark.slow
def test_subharmonic_fold_and_stability():
    d = cs.Design(S=0.5, xi=0.01, mu2=0.001, variant="printed")
    r = mms.subharmonic_resonance(d)
    (fold,) = r.fold_omega
    printed = mms.subharmonic_resonance(d, coefficients="printed")
    # numerical 3T orbits at Omega = 3.05: guess from the MMS upper (stable) and lower branch
    w0 = 3.05
    found = {}
    for c in r.curves:
        for j in np.flatnonzero(np.abs(c.omega - w0) < 2e-3):
            key = bool(c.stable[j])
            if key in found:
                continue
            a = c.amplitude[j]
            for beta in np.linspace(0, 2 * pi, 12, endpoint=False):
                lam = (2 / pi) * d.xi * w0**2 / (1 - w0**2)
                try:
                    x, M = shoot(d, w0, [a * math.cos(beta), a * w0 / 3 * math.sin(beta) + lam * w0], 3)
                except (RuntimeError, np.linalg.LinAlgError):
                    continue
                amp = math.hypot(x[0], (x[1] - lam * w0) * 3 / w0)
                if abs(amp - a) < 0.3 * a:
                    found[key] = (x, M, amp, a)
                    break
    assert set(found) == {True, False}
    x_st, M_st, amp_st, a_st = found[True]
    assert np.abs(np.linalg.eigvals(M_st)).max() < 1                       # upper branch stable
    assert np.abs(np.linalg.eigvals(found[False][1])).max() > 1            # lower branch a saddle
    assert amp_st == pytest.approx(a_st, rel=0.15)
    num_fold = fold_of_branch(d, w0, x_st, 3, direction=+1)
    assert num_fold == pytest.approx(fold, abs=0.01)                       # measured 3.10x vs 3.106
    assert abs(printed.fold_omega[0] - num_fold) > 0.05 if printed.fold_omega else True
    assert r.exists([3.0])[0] and not r.exists([3.2])[0]


# ---------------------------------------------------------------------------
# primary resonance and linear response
# ---------------------------------------------------------------------------


def test_linear_response_against_numerics():
    d = cs.Design(S=0.5, xi=0.001, mu2=0.02, variant="printed")
    w = np.array([0.3, 0.7, 1.5, 2.8])
    r = mms.linear_response(d, w)
    num = np.array([harmonic(d, x, 1) for x in w])
    np.testing.assert_allclose(r.amplitude, num, rtol=5e-3)
    assert r.valid.all()
    with pytest.warns(mms.MMSValidityWarning):
        r2 = mms.linear_response(cs.case(5), [0.95, 2.0])
    assert not r2.valid.any()


def test_primary_folds_against_continuation():
    """Folds: with the ordering xi = eps^3, mu2 = eps^2, the error relative to the
    detuning 1 - Omega_LP is O(eps^2) ~ xi^(2/3): it falls by 2^(-2/3) = 0.63 per halving."""
    errs = []
    for xi in (0.002, 0.001):
        mu2 = 0.01 * (xi / 0.002) ** (2 / 3)
        d = cs.Design(S=1.0, xi=xi, mu2=mu2, variant="printed")
        r = mms.primary_resonance(d)
        assert len(r.special_points) == 2
        br = cs.frequency_response(d, omega=(0.8, 1.1))
        num = sorted(p.omega for p in br.special_points if p.kind == "LP")
        assert len(num) == 2
        errs.append(max(abs(a - b) for a, b in zip(sorted(r.folds), num, strict=True)) / (1 - min(num)))
    assert errs[0] < 0.25                     # measured 0.21 (lower fold), 0.04 (upper)
    assert errs[1] / errs[0] < 0.75           # measured 0.64


def test_primary_peak_equations():
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, mu4=0.1, variant="printed")
    r = mms.primary_resonance(d)
    c = co.nonlinear_damping(0.1, "printed")
    a = r.peak_amplitude
    assert (d.xi / pi) ** 2 == pytest.approx(a**2 * (d.mu2 + c * a**2) ** 2)          # (4.94)
    assert r.peak_omega == pytest.approx(1 - co.delta5(0.5) * a**2)                   # (4.95)
    # every curve point satisfies (4.92), and (4.97) flips sign exactly at the folds
    w, A = r.omega, r.amplitude
    ok = np.isfinite(w)
    x = A[ok] ** 2
    res = x * ((d.mu2 + c * x) ** 2 + (w[ok] - 1 + co.delta5(0.5) * x) ** 2) - (d.xi / pi) ** 2
    assert np.abs(res).max() < 1e-12


# ---------------------------------------------------------------------------
# the bookkeeping epsilon
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("eps", [0.3, 0.01])
def test_results_independent_of_bookkeeping_epsilon(eps):
    """Re-scale the physical outputs into the dissertation's epsilon variables and
    check its scaled equations hold for any epsilon."""
    d = cs.Design(S=0.7, xi=0.008, mu2=0.02, mu4=0.05, variant="printed")
    D5, D4 = co.delta5(0.7), co.delta4(0.7)
    # primary (4.92): xi = eps^3 xi3, mu2 = eps^2 mu22, Omega = 1 + eps^2 sigma2, v = eps a
    r = mms.primary_resonance(d)
    ok = np.isfinite(r.omega)
    a, s2 = r.amplitude[ok] / eps, (r.omega[ok] - 1) / eps**2
    xi3, mu22, mu40 = d.xi / eps**3, d.mu2 / eps**2, d.mu4
    lhs = a**2 * ((mu22 + mu40 * pi**4 * a**2 / 8) ** 2 + (s2 + D5 * a**2) ** 2)
    np.testing.assert_allclose(lhs, (xi3 / pi) ** 2, rtol=1e-9)
    # parametric (4.46) with Omega = 2 + 2 eps sigma1, xi = eps xi1, mu2 = eps mu21
    p = mms.parametric_resonance(d)
    s1, xi1, mu21 = (p.pd_omega - 2) / (2 * eps), d.xi / eps, d.mu2 / eps
    np.testing.assert_allclose(s1**2 + mu21**2, xi1**2 * (4 * D4**2 + pi**4 * mu40**2), rtol=1e-12)
    # nontrivial (4.61) with Omega = 2 + 2 eps^2 sigma2, xi = eps^2 xi2, mu2 = eps^2 mu22
    for cv in p.curves[1:]:
        a, s2, xi2 = cv.amplitude / eps, (cv.omega - 2) / (2 * eps**2), d.xi / eps**2
        res = ((mu22 + mu40 * pi**4 * a**2 / 8) ** 2 + (s2 + D5 * a**2) ** 2
               - xi2**2 * (4 * D4**2 + pi**4 * mu40**2))
        assert np.abs(res).max() < 1e-8 * xi2**2 * 4 * D4**2
    # superharmonic 1/2 (4.107) with Omega = (1 + eps sigma1)/2, xi = eps xi1
    h = mms.superharmonic_resonance(d, 2)
    a, s1 = h.amplitude / eps, (2 * h.omega - 1) / eps
    rhs = xi1**4 * ((mu40 * pi / 6) ** 2 + ((3 - D4) / (12 * pi)) ** 2)
    np.testing.assert_allclose((mu21**2 + s1**2) * a**2, rhs, rtol=1e-12)


# ---------------------------------------------------------------------------
# stability formulas against the slow flow's Jacobian
# ---------------------------------------------------------------------------


def _slow_flow_eigs(f, B, h=1e-7):
    """Eigenvalues of the real 2x2 Jacobian of B' = f(B) (B complex) at B."""
    J = np.empty((2, 2))
    for k, dB in enumerate((h, 1j * h)):
        dF = (f(B + dB) - f(B - dB)) / (2 * h)
        J[:, k] = [dF.real, dF.imag]
    return np.linalg.eigvals(J)


@pytest.mark.parametrize("mu4", [0.0, 0.05])
def test_stability_flags_match_slow_flow(mu4):
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, mu4=mu4, variant="printed")
    D5, c, F = co.delta5(0.5), co.nonlinear_damping(mu4, "printed"), d.xi / pi
    # primary: rotating frame, -2i B' + (2s - 2i mu2) B + (8 D5 - 8i c)|B|^2 B - i F = 0
    r = mms.primary_resonance(d)
    for cv in r.curves:
        for j in range(0, len(cv), 7):
            s, a = cv.omega[j] - 1, cv.amplitude[j]

            def f(B, s=s):
                return ((2 * s - 2j * d.mu2) * B + (8 * D5 - 8j * c) * abs(B) ** 2 * B - 1j * F) / (2j)

            B = _fixed_point(f, a)
            if B is None:
                continue
            stable = np.all(_slow_flow_eigs(f, B).real < 0)
            if bool(cv.stable[j]) != bool(stable) and _near_fold(r, cv.omega[j]):
                continue
            assert stable == cv.stable[j]
    # parametric: -2i B' + (2s - 2i mu2) B + (8 D5 - 8i c)|B|^2 B + Cp conj(B) = 0
    p = mms.parametric_resonance(d)
    Cp = complex(-(2 * 0.5 + 1) * pi**2 * d.xi, 2 * pi**2 * mu4 * d.xi)
    for cv in p.curves[1:]:
        for j in range(3, len(cv) - 3, 11):
            s, a = (cv.omega[j] - 2) / 2, cv.amplitude[j]

            def g(B, s=s):
                return ((2 * s - 2j * d.mu2) * B + (8 * D5 - 8j * c) * abs(B) ** 2 * B
                        + Cp * np.conj(B)) / (2j)

            B = _fixed_point(g, a)
            if B is None:
                continue
            assert bool(np.all(_slow_flow_eigs(g, B).real < 0)) == bool(cv.stable[j])


def _fixed_point(f, a):
    """A zero of f with |B| = a/2, by Newton from phases around the circle."""
    best = None
    for ph in np.linspace(0, 2 * pi, 24, endpoint=False):
        B = a / 2 * np.exp(1j * ph)
        for _ in range(50):
            J = np.empty((2, 2))
            for k, dB in enumerate((1e-9, 1e-9j)):
                dF = (f(B + dB) - f(B - dB)) / 2e-9
                J[:, k] = [dF.real, dF.imag]
            r = f(B)
            try:
                step = np.linalg.solve(J, [r.real, r.imag])
            except np.linalg.LinAlgError:
                break
            B = B - (step[0] + 1j * step[1])
            if abs(f(B)) < 1e-14:
                break
        if abs(f(B)) < 1e-13 and abs(2 * abs(B) - a) < 1e-6 * max(a, 1e-12):
            best = B
            break
    return best


def _near_fold(r, w):
    return any(abs(w - x) < 1e-3 for x in r.folds)


def test_printed_stability_statement_of_4_71_is_reversed():
    """(4.71)'s radicand is det J / 4 of (4.70); the text calls 'negative' stable, but
    det < 0 is a saddle; on the a2 branch (stable, conclusion (2)) it is positive."""
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed")
    p = mms.parametric_resonance(d)
    D5 = co.delta5(0.5)
    for cv in p.curves[1:]:
        x = cv.amplitude[5:-5] ** 2
        s = (cv.omega[5:-5] - 2) / 2
        radicand = D5 * x * (s + D5 * x)       # (4.71) with mu4 = 0
        assert np.all((radicand > 0) == cv.stable[5:-5])


# ---------------------------------------------------------------------------
# the derivation (sympy), the distributed coefficient, the printed tables
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("variant", ["printed", "consistent"])
def test_coefficients_equal_symbolic_rederivation(variant):
    pytest.importorskip("sympy")
    from cranksynth.rod.mms import derivation as dv

    s = dv.symbols()
    vals = {s["S"]: 0.37, s["mu3"]: 0.05, s["mu4"]: 0.11}
    args = (0.37, 0.05, 0.11, variant)
    for name, fun in (("third", (co.third_forcing, co.third_f7)), ("sub", (co.sub_forcing, co.sub_f7)),
                      ("half", (co.half_forcing, None))):
        c = dv.secular_coefficients(name, variant)
        assert complex(c["forcing"].subs(vals)) == pytest.approx(fun[0](*args), abs=1e-13)
        if fun[1] is not None:
            assert complex(c["f7"].subs(vals)) == pytest.approx(fun[1](*args), abs=1e-12)
        assert complex(c["cubic"].subs(vals)) == pytest.approx(
            complex(8 * co.delta5(0.37), -8 * co.nonlinear_damping(0.11, variant)), abs=1e-12) \
            if name != "half" else True
    # primary, parametric: the printed structure (4.39), (4.55), (4.86)
    par = dv.secular_coefficients("parametric", variant)
    G = abs(complex(par["forcing"].subs(vals))) / 2
    mu_lin = co.linear_friction(0.05, 0.11, variant)
    assert G == pytest.approx(math.sqrt(4 * co.delta4(0.37) ** 2 + pi**4 * mu_lin**2))
    prim = dv.secular_coefficients("primary", variant)
    assert complex(prim["forcing"]) == pytest.approx(-1j / pi)
    # the printed f8_1 (E.5) and f7_1 (E.2) are not what (4.21) gives
    f8 = dv.secular_coefficients("third", variant)["forcing"].subs({s["mu3"]: 0, s["mu4"]: 0})
    assert complex(f8.subs(s["S"], 0.5)).imag != pytest.approx(co.printed_f8_1(0.5), rel=0.05)
    assert complex(f8.subs(s["S"], 0.5)).real == 0       # f8 is the i-part: no friction, no real part


@pytest.mark.slow
def test_pd_second_order_symbolic(full):
    pytest.importorskip("sympy")
    from cranksynth.rod.mms import derivation as dv

    for variant in (("printed", "consistent") if full else ("printed",)):
        c2, s2 = dv.pd_second_order(variant)
        S, xi, mu2, mu4 = 0.37, 0.004, 0.01, 0.05
        d = cs.Design(S=S, xi=xi, mu2=mu2, mu4=mu4, variant=variant)
        p = mms.parametric_resonance(d)
        d1 = p.pd_omega - 2
        syms = {str(x): x for x in s2.free_symbols}
        for k in range(2):
            val = float(s2.subs({syms["S"]: S, syms["m"]: mu2 / xi, syms["s1"]: d1[k] / (2 * xi),
                                 syms.get("mu4", 0): mu4, syms.get("mu3", 0): 0}))
            assert 2 * xi**2 * val == pytest.approx(p.pd_omega_second_order[k] - p.pd_omega[k], rel=1e-10)


def test_general_f7_disagrees_with_E1():
    pytest.importorskip("sympy")
    from cranksynth.rod.mms import derivation as dv

    f7, f8, E1, E4 = dv.general_third_coefficients("printed")
    s = dv.symbols()
    at = {s["S"]: 0.5, s["Om"]: 1 / 3}
    assert float(E1.subs(at)) == pytest.approx(co.printed_f7_1(0.5))      # E.2 is E.1 at 1/3
    assert float(E4.subs(at)) == pytest.approx(co.printed_f8_1(0.5))      # E.5 is E.4 at 1/3
    assert float(f7.subs(at)) == pytest.approx(co.third_f7(0.5).real)
    assert float(f8.subs(at)) == pytest.approx(co.third_forcing(0.5).imag)
    assert abs(float(f7.subs(at)) - float(E1.subs(at))) > 0.2


def test_distributed_nonlinearity_coefficient():
    c = mms.nonlinearity_coefficients(0.5)
    assert c.lumped == pytest.approx(pi**4 * 0.5 / 8)
    assert c.distributed == pytest.approx((pi**2 / 3 + pi**2 * 0.5 - 15 / 8) * pi**2 / 8)
    # (5.5) is the n = 1 cubic coefficient of (D.21), divided by 8
    assert 8 * c.distributed == pytest.approx(((1 / 3 + 0.5) * pi**2 - 15 / 8) * pi**2)
    assert c.difference == pytest.approx(mms.nonlinearity_coefficients(0.0).distributed)
    lum = mms.primary_resonance(cs.case(5))
    dis = mms.primary_resonance(cs.case(5), nonlinearity="distributed")
    assert dis.peak_omega < lum.peak_omega            # "slightly stronger nonlinearity" (5.1)
    assert c.backbone(0.1) == pytest.approx(1 - c.lumped * 0.01)


def test_table_6_3_mms_limit_and_warning():
    """Table 6.3's MMS column: the xi at which Delta_5 a_p^2 = 1 (peak at Omega = 0)."""
    printed = {(0.5, 0.04): 0.05, (1.0, 0.04): 0.036, (0.5, 0.02): 0.025, (1.0, 0.02): 0.018}
    for (S, mu2), xi_lim in printed.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", mms.MMSValidityWarning)
            xi = brentq(lambda x, S=S, mu2=mu2: mms.primary_resonance(
                cs.Design(S=S, xi=x, mu2=mu2, variant="printed"), n=10).detuning - 1, 1e-3, 0.09)
        assert xi == pytest.approx(xi_lim, abs=1.5e-3)
    with pytest.warns(mms.MMSValidityWarning) as rec:
        r8 = mms.primary_resonance(cs.case(8))
    assert any("Table 6.3" in str(w.message) for w in rec)
    assert all(p.omega > 0 for p in r8.special_points)


def test_predicted_special_points_compare_with_continuation():
    d = cs.case(5)
    pts = mms.predicted_special_points(d)
    assert all(isinstance(p, cs.SpecialPoint) and p.source == "mms" for p in pts)
    assert [p.kind for p in pts] == ["LP", "LP", "PD", "PD"]
    assert [p.label for p in pts] == ["LP1", "LP2", "PD1", "PD2"]
    num = cs.frequency_response(d, omega=(0.3, 3.0)).special_points
    assert [p.kind for p in num] == [p.kind for p in pts]
    for p, q in zip(pts, num, strict=True):
        if p.kind == "PD":
            assert abs(p.omega - q.omega) <= 1.3 * p.precision
        else:
            assert abs(p.omega - q.omega) < 0.07      # primary folds: O(1) errors at xi = 0.01 (docs)
    assert not mms.predicted_special_points(cs.case(1))[0].kind == "LP"    # S = 0: linear primary


# ---------------------------------------------------------------------------
# input validation and neighbourhood warnings
# ---------------------------------------------------------------------------


def test_validation_and_neighbourhood():
    d = cs.case(5)
    with pytest.raises(ParameterError, match="design"):
        mms.primary_resonance("case 5")
    with pytest.raises(ParameterError, match="omega"):
        mms.parametric_resonance(d, omega=(0.5, 0.9))          # far from 2: refuse
    with pytest.warns(mms.MMSValidityWarning, match="detuning"):
        mms.parametric_resonance(d, omega=(1.4, 2.6))          # 30 % off: warn
    with pytest.raises(ParameterError, match="omega"):
        mms.primary_resonance(d, omega=(1.2, 1.1))
    with pytest.raises(ParameterError, match="omega"):
        mms.linear_response(d, [0.5, -1.0])
    with pytest.raises(ParameterError, match="omega"):
        mms.linear_response(d, [float("nan")])
    with pytest.raises(ParameterError, match="order"):
        mms.superharmonic_resonance(d, 4)
    with pytest.raises(ParameterError, match="order"):
        mms.suppressing_mass_ratio(1)
    with pytest.raises(ParameterError, match="coefficients"):
        mms.superharmonic_resonance(d, 3, coefficients="guess")
    with pytest.raises(ParameterError, match="n"):
        mms.primary_resonance(d, n=2)
    with pytest.raises(ParameterError, match="mu4"):
        mms.suppressing_mass_ratio(3, mu4=-1)
    with pytest.raises(ParameterError, match="mu2"):
        mms.primary_resonance(cs.Design(S=0.5, xi=0.01, mu2=0.0, variant="printed"))
    with pytest.raises(ParameterError, match="xi"):
        mms.transition_curves(d, [0.01, 1.5])
    with pytest.raises(ParameterError, match="omega"):
        mms.subharmonic_resonance(d, omega=(1.0, 2.0))
    with pytest.warns(mms.MMSValidityWarning, match="xi"):
        mms.parametric_resonance(cs.case(11))
    with pytest.warns(mms.MMSValidityWarning, match="no cubic"):
        mms.parametric_resonance(cs.case(4))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mms.superharmonic_resonance(d, 3)                      # in its neighbourhood: silent
        mms.predicted_special_points(d)


def test_results_are_frozen():
    r = mms.parametric_resonance(cs.case(5))
    with pytest.raises(AttributeError):
        r.width = 1.0
    with pytest.raises(ValueError):
        r.pd_omega[0] = 1.0
    with pytest.raises(ValueError):
        r.curves[0].omega[0] = 1.0


def test_frequency_response_overlay():
    curves = mms.frequency_response(cs.case(5), omega=(0.3, 3.0))
    harmonics = sorted({c.harmonic for c in curves})
    assert harmonics == [1 / 3, 0.5, 1.0, 2.0, 3.0]
    for c in curves:
        assert np.all((c.omega >= 0.3) & (c.omega <= 3.0))
