"""Chapter 3's nonlinear and xi^2 results (cranksynth.rod.mms.distributed) against the distributed rod.

Independent references: the Floquet multipliers and period-2 / period-1 branches of the
rod's own periodic orbits (cranksynth.core.collocation / continuation), and chapter 4's symbolic
re-derivation (cranksynth.rod.mms.coefficients, itself checked against the single-mode ODE) for
the measuring method.  The rod is discretized at degree 8 (``distributed_rod(1, degree=8)``):
at Omega = 1/3 the xi^2 shift coefficient is 0.03940 at degree 8, 10 and 12 alike (5 digits),
while degree 6 gives 0.021 (its forced axial field is too coarse, docs/distributed.md 8.2);
the period-2 slopes change by 1e-3 relative from degree 8 to 10.  Numbers quoted here are
from ``studies/distributed_mms.py`` (docs/distributed.md 5.4).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cranksynth as cs
from cranksynth.errors import ParameterError
from cranksynth.rod.mms import coefficients as co
from cranksynth.rod.mms import distributed as md

DEGREE = 8


def rod(eta: float = 0.005, **kw):
    values = dict(S=0.5, xi=0.01, mu2=0.02, mu3=0.0, mu4=0.0, eta=eta, alpha2=3.1, alpha3=1.0)
    values.update(kw)
    return cs.models.distributed_rod(1, degree=DEGREE).at(**values)


# ---------------------------------------------------------------------------
# xi^2 frequency shift: f11 (Omega ~ 1/3) and f12 (Omega ~ 3)
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("variant", ["printed", "consistent"])
def test_the_shift_measurement_reproduces_chapter_4s_rederived_coefficients(variant):
    """The method: on the single-mode ODE the Floquet-measured xi^2 coefficient equals Re f7 of
    chapter 4's symbolic re-derivation (third_f7 at Omega = 1/3, sub_f7 at Omega = 3), which the
    ODE's harmonics confirm independently (tests/test_mms.py).  Measured 0.09 % and 0.08 %: the
    O(mu2^2, xi^4) remainder of the extrapolation."""
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant=variant)
    third = md.shift_coefficient(d, 1 / 3, xi=(0.02, 0.04))
    assert third.value == pytest.approx(co.third_f7(0.5, variant=variant).real, rel=3e-3)
    sub = md.shift_coefficient(d, 3.0, xi=(0.005, 0.01))
    assert sub.value == pytest.approx(co.sub_f7(0.5, variant=variant).real, rel=3e-3)
    # the measured frequency is the damped one, sqrt(1 - mu2^2)
    assert third.frequency == pytest.approx(math.sqrt(1 - 0.02**2), abs=1e-6)


@pytest.mark.parametrize("beta,gamma", [(14.38, 0.0), (0.0, 4.935), (14.38, 4.935)])
def test_the_shift_measurement_matches_averaging_on_a_cubic_oscillator(beta, gamma):
    """Closed form: for (1 + beta q^2) q'' + beta q q'^2 + 2 mu q' + q + gamma q^3 = (2/pi) xi
    Omega^2 sin(Omega t), averaging the linearization about the forced response Lambda sin(Omega t)
    gives the free frequency 1 + (3 gamma/4 - beta (1 + Omega^2)/4) Lambda^2, i.e.
    f = -2 (3 gamma/4 - beta (1 + Omega^2)/4) Lambda^2 / xi^2 (the values: the rod's cubic terms
    that (4.14) lacks, docs/distributed.md E1).  Measured within 1 % (the O(mu^2, xi^2) rest)."""
    import casadi as ca

    def rhs(t, x, p):
        q, v = x[0], x[1]
        force = (2 / math.pi) * p["xi"] * p["omega"] ** 2 * ca.sin(p["omega"] * t)
        return [v, (force - beta * q * v**2 - 2 * p["mu"] * v - q - gamma * q**3) / (1 + beta * q**2)]

    model = cs.models.ForcedODE(f"cubic_{beta}_{gamma}".replace(".", "p"), n=2, rhs=rhs,
                                parameters={"xi": 0.01, "mu": 0.02, "omega": 1.0})
    W = 1 / 3
    lam = (2 / math.pi) * W**2 / (1 - W**2)
    expected = -2 * (3 * gamma / 4 - beta * (1 + W**2) / 4) * lam**2
    r = md.shift_coefficient(model.at(), W, xi=(0.02, 0.04), frequency=1.0)
    assert r.value == pytest.approx(expected, rel=0.015, abs=1e-4)


def test_printed_f11_has_the_wrong_sign_on_the_rod():
    """Erratum E1: (A.30) gives f11 = -0.261 at S = 0.5 (the free frequency would rise by
    0.13 xi^2 near Omega = 1/3); the rod's orbits give +0.0446 (it falls by 0.022 xi^2).  The
    estimates at xi = 0.01 and 0.02 differ by 0.2 %, as an O(xi^2) remainder should (their
    extrapolation agrees with that of xi = 0.02, 0.04 to 2e-6)."""
    r = md.shift_coefficient(rod(), 1 / 3, xi=(0.01, 0.02))
    assert abs(r.estimates[1] - r.estimates[0]) < 0.01 * abs(r.value)
    assert r.frequency == pytest.approx(md.timoshenko_frequency(1, 0.005, 3.1, 1.0), abs=3e-4)   # damped
    printed = md.f11(0.5)
    assert printed < -0.2 and 0.03 < r.value < 0.06, (printed, r.value)
    # the superharmonic's resonance moves with the coefficient used: 3 Omega_r = omega_n - f11 xi^2/2
    xi = 0.05
    p = dict(S=0.5, xi=xi, mu2=0.02, eta=0.005, alpha2=3.1, alpha3=1.0)
    c_printed = md.superharmonic_third(p, points=4001)
    c_rod = md.superharmonic_third(p, points=4001, f11=r.value)
    peak = [3 * c.omega[int(np.argmax(c.amplitude))] for c in (c_printed, c_rod)]
    assert peak[1] - peak[0] == pytest.approx(-(r.value - printed) * xi**2 / 2, abs=3e-5)


def test_printed_f12_is_far_too_small_on_the_rod():
    """Erratum E2: (A.33) gives f12 = -3.80 at S = 0.5; the rod's orbits give about -700 (the
    parametric coupling Delta_1 xi cos(Omega t) acting twice dominates it, as in chapter 4's
    re-derived lumped sub_f7 = -689, which the rod is within a few per cent of)."""
    r = md.shift_coefficient(rod(), 3.0, xi=(0.005, 0.01))
    assert abs(r.estimates[1] - r.estimates[0]) < 0.1 * abs(r.value)        # measured 5.8 %
    assert r.value == pytest.approx(co.sub_f7(0.5).real, rel=0.05)           # measured -698 vs -689
    assert abs(md.f12(0.5)) < 0.01 * abs(r.value)
    # the subharmonic's existence window moves with it
    p = dict(S=0.5, xi=0.01, mu2=0.001, eta=0.005, alpha2=3.1, alpha3=1.0)
    w_printed = md.subharmonic_third(p, omega=(2.7, 3.3), points=2001)
    w_rod = md.subharmonic_third(p, omega=(2.7, 3.3), points=2001, f12=r.value)
    assert w_printed.exists.any() and w_rod.exists.any()
    assert w_rod.omega[w_rod.exists].max() > w_printed.omega[w_printed.exists].max() + 0.05


def test_shift_coefficient_refuses_bad_input():
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed")
    for bad in ((0.01,), (0.01, 0.01), (0.0, 0.01), (0.01, 0.3), "ab"):
        with pytest.raises(ParameterError, match="xi"):
            md.shift_coefficient(d, 1 / 3, xi=bad)
    with pytest.raises(ParameterError, match="omega"):
        md.shift_coefficient(d, -1.0)
    with pytest.raises(ParameterError, match="f11"):
        md.superharmonic_third(dict(S=0.5, xi=0.05, mu2=0.02), f11=float("nan"))
    with pytest.raises(ParameterError, match="f12"):
        md.subharmonic_third(dict(S=0.5, xi=0.01, mu2=0.001), f12=float("inf"))


# ---------------------------------------------------------------------------
# Nonlinear branches: Delta_2 and the mu4 a^3 damping (period-2 branches at the PDs)
# ---------------------------------------------------------------------------


def pd_slopes(design, window: float = 0.03) -> tuple[float, float]:
    """d(a^2)/dOmega at PD1 and PD2 of the period-2 branches born there (a: the Omega/2
    harmonic of q_1), from a quadratic fit a^2 = c1 x + c2 x^2, x = Omega - Omega_PD."""
    iv = cs.instability_width(design, near=2.0)
    assert iv.complete
    out = []
    for pd in (iv.pd1, iv.pd2):
        b = cs.period_doubled_branch(pd, omega=(pd.omega - 2 * window, pd.omega + 0.01))
        x = np.asarray(b.omega) - pd.omega
        a = np.array([b.orbit(i).harmonic(1, mode=1) for i in range(len(x))])
        sel = np.abs(x) < window
        assert sel.sum() >= 5 and np.all(x[sel] <= 1e-9)          # both lean to lower speed (softening)
        A = np.vstack([x[sel], x[sel] ** 2]).T
        out.append(float(np.linalg.lstsq(A, a[sel] ** 2, rcond=None)[0][0]))
    return out[0], out[1]


@pytest.mark.slow
def test_delta2_from_the_period_two_branches(full):
    """(3.74) with mu4 = 0: a^2 = (Omega - Omega_PD) / (2 Delta_2) at either PD, so
    Delta_eff = 1/(2 slope) is Delta_2 = -7.834 at both.  The rod gives Delta_2 -+ Gamma xi
    (PD2 / PD1, Gamma = 300: the next order of the expansion, not in chapter 3) plus an
    O(xi^2) part in the mean, and the axial inertia's amplification at 2 omega adds O(eta^2):
    measured (eta = 0.0025) means -7.976 and -7.876 at xi = 0.005, 0.0025 (mu2 = 2 xi), whose
    O(xi^2) extrapolation -7.843 is 0.1 % from Delta_2; the half-differences 1.51 and 0.75
    halve with xi."""
    if not full:
        pytest.skip("four period-2 branches of the distributed rod (about 40 s); CRANKSYNTH_FULL=1")
    D2 = md.delta2(0.5)
    xis, eta = (0.005, 0.0025), 0.0025
    means, halves = [], []
    for xi in xis:
        s1, s2 = pd_slopes(rod(eta, xi=xi, mu2=2 * xi))
        d1, d2 = 1 / (2 * s1), 1 / (2 * s2)
        means.append((d1 + d2) / 2)
        halves.append((d1 - d2) / 2)
        assert d2 < D2 < d1, (d1, d2, D2)
    assert means[-1] == pytest.approx(D2, rel=0.02)
    assert halves[-1] / xis[-1] == pytest.approx(300, rel=0.1)
    assert halves[1] / halves[0] == pytest.approx(0.5, abs=0.05)
    extrapolated = means[1] + (means[1] - means[0]) / 3
    assert extrapolated == pytest.approx(D2, rel=3e-3)


@pytest.mark.slow
def test_slider_friction_damping_of_the_period_two_branches(full):
    """The mu4 a^3 damping c = (mu4/8) pi^4 of (3.67): at the PDs (P = +-h, h the tongue's
    half-width) (3.74) gives Delta_eff = Delta_2 -+ mu_e c / h, i.e. mu4 = 0.2 moves
    Delta_eff at PD2 down and at PD1 up by 0.494 (xi = 0.005, mu2 = 0.01).  Measured: -0.552,
    +0.473 (mean 0.512, 4 % above); at xi = 0.0025, mu2 = 0.005 -0.517, +0.451 (mean 0.484,
    2 % below)."""
    if not full:
        pytest.skip("four period-2 branches of the distributed rod (about 40 s); CRANKSYNTH_FULL=1")
    xi, mu2, mu4 = 0.005, 0.01, 0.2
    base = pd_slopes(rod(xi=xi, mu2=mu2))
    fric = pd_slopes(rod(xi=xi, mu2=mu2, mu4=mu4))
    change = [1 / (2 * f) - 1 / (2 * b) for b, f in zip(base, fric, strict=True)]     # PD1, PD2
    c = md.nonlinear_damping(mu4)
    R = xi * md.parametric_strength(0.5, mu4)
    mu = md.modal_damping(mu2, 0.0)
    predicted = mu * c / math.sqrt(R * R - mu * mu)
    assert change[0] > 0 > change[1]
    assert (change[0] - change[1]) / 2 == pytest.approx(predicted, rel=0.08)


# ---------------------------------------------------------------------------
# Primary resonance: the bent branch and its folds against continuation
# ---------------------------------------------------------------------------


def mms_primary_folds(xi: float, mu2: float, eta: float) -> tuple[list[float], float, float]:
    """Folds of (3.104), its peak amplitude F/mu_e and the peak's speed, from the a-parametrization
    Omega = omega_n - Delta_3 + Delta_2 a^2 +- sqrt(F^2/a^2 - mu_e^2)."""
    F, mu, D2 = xi / math.pi, md.modal_damping(mu2, 0.0), md.delta2(0.5)
    centre = 1.0 - md.delta3(eta, 3.1, 1.0)
    a = np.linspace(1e-3 * F / mu, F / mu, 400001)[:-1]
    r = np.sqrt(F**2 / a**2 - mu**2)
    folds = []
    for sign in (1.0, -1.0):
        w = centre + D2 * a**2 + sign * r
        dw = np.diff(w)
        folds += [float(w[j + 1]) for j in np.flatnonzero(np.sign(dw[1:]) != np.sign(dw[:-1]))]
    ap = F / mu
    return sorted(folds), ap, centre + D2 * ap**2


@pytest.mark.slow
def test_primary_resonance_folds_and_peak_against_continuation(full):
    """(3.104) with the ordering xi = eps^3, mu2 = eps^2 (a ~ eps): its errors relative to the
    detuning, and the peak amplitude's relative error, are O(eps^2) ~ xi^(2/3), falling by
    2^(-2/3) = 0.63 per halving of xi.  Measured (eta = 0.005): xi = 0.002, mu2 = 0.01: folds
    0.97110, 0.97605 (MMS 0.96694, 0.97477: -0.144, -0.053 of 1 - Omega_LP), peak 0.06085 at
    0.97206 (MMS 0.06366 at 0.96775: +4.6 %, -0.154 of the detuning); xi = 0.001, mu2 = 0.0063:
    -0.089, -0.032, +3.0 %, -0.097 (ratios 0.62, 0.60, 0.65, 0.63).  The peak amplitude F/mu_e
    is exact in (3.104); its 4.6 % is the next order, which the ordering drops."""
    if not full:
        pytest.skip("two frequency responses of the distributed rod (about 100 s); CRANKSYNTH_FULL=1")
    errs = []
    for xi in (0.002, 0.001):
        mu2 = 0.01 * (xi / 0.002) ** (2 / 3)
        br = cs.frequency_response(rod(xi=xi, mu2=mu2), omega=(0.9, 1.02))
        lps = sorted(p.omega for p in br.points("LP"))
        assert len(lps) == 2
        amp = np.array([br.orbit(i).harmonic(1, mode=1) for i in range(len(br.omega))])
        i = int(np.argmax(amp))
        # the peak between the branch's points: the vertex of the parabola through the three
        # points around the largest (Omega is monotonic there, on the upper branch)
        assert br.omega[i - 1] < br.omega[i] < br.omega[i + 1]
        c2, c1, c0 = np.polyfit(br.omega[i - 1:i + 2], amp[i - 1:i + 2], 2)
        w_peak, a_peak = -c1 / (2 * c2), c0 - c1 * c1 / (4 * c2)
        folds, ap, wp = mms_primary_folds(xi, mu2, 0.005)
        assert len(folds) == 2
        e = [abs(f - n) / (1 - n) for f, n in zip(folds, lps, strict=True)]
        errs.append(e + [abs(ap / a_peak - 1), abs(wp - w_peak) / (1 - w_peak)])
    errs = np.array(errs)
    assert np.all(errs[0] < 0.2), errs
    assert np.all(errs[1] / errs[0] < 0.72) and np.all(errs[1] / errs[0] > 0.5), errs
