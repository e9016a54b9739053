"""Lyapunov certificates: SDP search, numpy verification, refutations, band and box.

Reference facts used:

* for one matrix the infimum of Lyapunov-certifiable rho is its spectral
  radius (classical; attained for diagonalizable matrices);
* M1 = [[.5, a], [0, .5]], M2 = M1^T are each stable (radius 0.5) but their
  midpoint has eigenvalues 0.5 +- a/2 and their product radius
  rho(M1 M2) = 9.4932 for a = 3, so no common P exists below
  sqrt(rho(M1 M2)) = 3.0811388 (the P-norm is submultiplicative);
* case 5 (xi = 0.01, S = 0.5, mu2 = 0.02) has PD1 at Omega = 1.8297367 and is
  stable on (0.3, 0.8) with spectral radius <= 0.85482.
"""

import dataclasses
import itertools

import cvxpy as cp
import numpy as np
import pytest

import cranksynth as cs
from cranksynth.analysis.certificates import (
    Certificate,
    CertificateOptions,
    band_certificate,
    lyapunov_certificate,
    lyapunov_refutation,
    p_norm,
    robust_certificate,
    verify_certificate,
)

PD1 = 1.8297367


def rot(theta):
    return np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])


@pytest.fixture(scope="module")
def case5():
    return cs.case(5)


@pytest.fixture(scope="module")
def band_low(case5):
    return band_certificate(case5, omega=(0.3, 0.8), samples=9)


# ---------------------------------------------------------------------------
# Single matrices
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("M", [
    0.7 * rot(1.0) @ np.array([[1.0, 0.3], [0.0, 1.0]]),        # complex pair, non-normal
    np.array([[0.6, 0.5], [-0.3, 0.4]]),                         # complex pair
    np.array([[0.9, 0.4], [0.0, -0.5]]),                         # real, distinct
    np.array([[-0.2, 1.5], [0.1, 0.3]]),                         # real, non-normal
])
def test_single_matrix_rho_is_spectral_radius(M):
    c = lyapunov_certificate([M])
    r = max(abs(np.linalg.eigvals(M)))
    assert c.verified and c.status == "certified"
    assert c.spectral_radius[0] == pytest.approx(r, rel=1e-14)
    # achieved rho: above the spectral radius (it cannot be below) by < 1e-6
    assert 0.0 <= c.rho[0] - r < 1e-6 * r
    assert c.rho_lower[0] == pytest.approx(r, rel=1e-14)
    # independent re-check of what was returned
    v = verify_certificate(c.P[0], c.rho[0], [M])
    assert v.verified and v.lmi_residual[0] < 0 and v.p_eigmin[0] >= 1 - 1e-9
    assert c.p_norm[0] <= c.rho[0]
    assert c.solver_status == ("optimal",)


def test_fixed_rho_feasibility_reports_margin():
    M = np.array([[0.6, 0.5], [-0.3, 0.4]])
    c = lyapunov_certificate([M], rho=0.9)
    assert c.verified and c.rho_requested == 0.9 and c.solves == 1
    assert c.margin[0] > 0.1            # rho^2 - |lambda|^2 = 0.42: a wide margin
    assert c.lmi_residual[0] < -c.verification.tolerance[0]


def test_radius_above_rho_is_refused_and_proved():
    """Decision: a fixed rho that cannot be certified returns verified=False (no exception)."""
    M = 0.7 * rot(1.0)                             # radius 0.7, complex pair
    c = lyapunov_certificate([M], rho=0.65)
    assert not c.verified and c.status == "refuted"
    assert "NOT CERTIFIED" in c.claim
    ref = c.refutations[0]
    assert ref.proved and ref.W_eigs[0] > 0.01     # W = (0.49 - 0.4225) Z: clearly definite
    assert ref.max_condition == np.inf
    # the dual proof is checked in numpy from its own fields
    W = sum(m @ z @ m.T - 0.65**2 * z for m, z in zip(ref.monodromies, ref.Z_psd, strict=True))
    assert np.linalg.eigvalsh(W)[0] > 0


def test_real_eigenvalue_refusal_is_conditional():
    """Real dominant eigenvalue: W is only rank one, so the proof bounds cond(P)."""
    M = np.array([[0.9, 0.4], [0.0, -0.5]])
    c = lyapunov_certificate([M], rho=0.85)
    assert not c.verified and c.status == "not certified"
    ref = c.refutations[0]
    assert not ref.proved
    assert ref.max_condition > 1e6 > CertificateOptions().p_cap   # excludes every P the search allows
    assert "condition number" in ref.statement()


def test_solver_failure_raises(monkeypatch):
    def broken(self, *args, **kwargs):
        self._status = cp.INFEASIBLE
        return None

    monkeypatch.setattr(cp.Problem, "solve", broken)
    with pytest.raises(cs.ConvergenceError, match="infeasible"):
        lyapunov_certificate([np.eye(2) * 0.5], rho=0.9)


def test_scs_fallback_is_verified_in_numpy():
    M = np.array([[0.6, 0.5], [-0.3, 0.4]])
    c = lyapunov_certificate([M], solver="SCS")
    assert c.verified and c.solver == "SCS"
    assert 0 <= c.rho[0] - max(abs(np.linalg.eigvals(M))) < 1e-3


# ---------------------------------------------------------------------------
# Common P
# ---------------------------------------------------------------------------


def test_common_p_refused_for_unstable_hull():
    a = 3.0
    M1 = np.array([[0.5, a], [0.0, 0.5]])
    M2 = M1.T.copy()
    assert np.max(np.abs(np.linalg.eigvals(0.5 * (M1 + M2)))) == pytest.approx(0.5 + a / 2)
    bound = np.sqrt(np.max(np.abs(np.linalg.eigvals(M1 @ M2))))         # 3.0811388

    # each alone is a Jordan block: the infimum 0.5 is not attained, the search's
    # cond(P) <= p_cap costs ||[[.5, b], [0, .5]]|| = (b + sqrt(b^2 + 1)) / 2, b = a / sqrt(p_cap)
    each = lyapunov_certificate([M1, M2], mode="per_sample")
    b = a / np.sqrt(CertificateOptions().p_cap)
    assert each.verified and np.all(each.rho > 0.5)
    assert np.allclose(each.rho, (b + np.sqrt(b * b + 1)) / 2, rtol=1e-4)
    # a larger cap gets closer (0.5052 at 1e5), the verification tolerance rtol ||P|| limits it
    wide = lyapunov_certificate([M1, M2], mode="per_sample", options=CertificateOptions(p_cap=1e5))
    assert wide.verified and np.all((0.5 < wide.rho) & (wide.rho < 0.506))

    c = lyapunov_certificate([M1, M2], rho=0.99)
    assert not c.verified and c.status == "refuted" and c.refutations[0].proved
    assert c.refutations[0].W_eigs[0] > 1.0

    best = lyapunov_certificate([M1, M2])                # bisection on rho, common P
    assert best.verified and best.mode == "common"
    assert best.rho[0] >= bound * (1 - 1e-9)             # nothing below is possible
    assert best.rho[0] == pytest.approx(bound, rel=1e-6)
    assert best.rho_lower[0] == pytest.approx(bound, rel=1e-5)   # proved by a refutation
    assert best.rho_lower[0] <= best.rho[0]
    assert best.common_P is not None and each.common_P is None


def test_common_p_certifies_convex_hull_and_products():
    rng = np.random.default_rng(7)
    mats = [0.8 * rot(t) @ np.array([[1.0, 0.2 * rng.normal()], [0.0, 1.0]]) for t in (0.3, 1.1, 2.0)]
    c = lyapunov_certificate(mats)
    assert c.verified and "convex hull" in c.claim
    P, rho = c.common_P, c.rho[0]
    for w in rng.dirichlet(np.ones(3), size=50):
        H = sum(wi * m for wi, m in zip(w, mats, strict=True))
        assert p_norm(H, P) <= rho * (1 + 1e-12)
        assert verify_certificate(P, rho * (1 + 1e-6), [H]).verified
    prod = mats[0] @ mats[2] @ mats[1]
    assert p_norm(prod, P) <= rho**3 * (1 + 1e-12)


# ---------------------------------------------------------------------------
# Tampering
# ---------------------------------------------------------------------------


def test_verification_catches_tampered_P():
    M = np.array([[0.6, 0.5], [-0.3, 0.4]])
    c = lyapunov_certificate([M, 0.9 * M.T], mode="per_sample")
    assert c.verified
    bad = c.P.copy()
    bad[0, 0, 1] += 0.6 * bad[0, 0, 0]                          # one entry: P[0] not symmetric
    t1 = dataclasses.replace(c, P=bad)
    assert not t1.verified and list(t1.certified) == [False, True]
    assert t1.verification.asymmetry[0] > 0.1
    sym = c.P.copy()
    sym[0] = sym[0] + np.array([[0.0, 5.0], [5.0, 0.0]]) * sym[0, 0, 0]   # symmetric, indefinite
    v = verify_certificate(sym, c.rho, c.monodromies)
    assert not v.verified and v.p_eigmin[0] < 0
    assert not dataclasses.replace(c, P=sym).verified
    # a tighter rho than the spectral radius can never pass
    t2 = dataclasses.replace(c, rho=c.rho * 0.99)
    assert not t2.verified and np.all(t2.lmi_residual > 0)
    # arrays are read-only: no silent in-place tampering
    with pytest.raises(ValueError):
        c.P[0, 0, 0] = 0.0
    # a "common" certificate whose P differ between matrices is not accepted
    cc = lyapunov_certificate([M, 0.9 * M.T])
    assert cc.verified
    assert not Certificate(cc.monodromies, c.P, cc.rho, mode="common").verified


# ---------------------------------------------------------------------------
# Bad input
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("mats, kw, name", [
    ([], {}, "monodromies"),
    ([np.zeros((2, 3))], {}, "monodromies[0]"),
    ([np.eye(2), np.eye(3)], {}, "monodromies[1]"),
    ([np.array([[np.nan, 0], [0, 1]])], {}, "monodromies[0]"),
    (np.eye(2), {}, "monodromies"),
    ([np.eye(2)], {"rho": 0.0}, "rho"),
    ([np.eye(2)], {"rho": -1.0}, "rho"),
    ([np.eye(2)], {"rho": float("nan")}, "rho"),
    ([np.eye(2)], {"mode": "each"}, "mode"),
    ([np.eye(2)], {"solver": "NOPE"}, "solver"),
])
def test_bad_matrix_input(mats, kw, name):
    with pytest.raises(cs.ParameterError) as e:
        lyapunov_certificate(mats, **kw)
    assert e.value.name == name


def test_bad_band_and_box_input(case5):
    with pytest.raises(cs.ParameterError, match="rho_max"):
        band_certificate(case5, omega=(0.3, 0.8), rho_max=1.5)
    with pytest.raises(cs.ParameterError, match="omega"):
        band_certificate(case5, omega=(0.8, 0.3))
    with pytest.raises(cs.ParameterError, match="samples"):
        band_certificate(case5, omega=(0.3, 0.8), samples=1)
    with pytest.raises(cs.ParameterError, match="samples"):
        band_certificate(case5, omega=(0.3, 0.8), samples=[0.2, 0.5])
    with pytest.raises(cs.ParameterError, match="unknown tolerance name"):
        robust_certificate(case5, omega=(0.3, 0.8), tolerances={"omega": 0.1})
    with pytest.raises(cs.ParameterError, match="tolerances"):
        robust_certificate(case5, omega=(0.3, 0.8), tolerances={"S": -0.1})
    with pytest.raises(cs.ParameterError, match="mu3"):          # mu3 = 0: the box leaves mu3 >= 0
        robust_certificate(case5, omega=(0.3, 0.8), tolerances={"mu3": 0.01})
    with pytest.raises(cs.ParameterError, match="grid"):
        robust_certificate(case5, omega=(0.3, 0.8), tolerances={"S": 0.01}, grid=1)
    with pytest.raises(cs.ParameterError, match="p_cap"):
        CertificateOptions(p_cap=0.5)


# ---------------------------------------------------------------------------
# The rod: band and box
# ---------------------------------------------------------------------------


def test_band_low_speeds_certified(band_low):
    bc = band_low
    assert bc.certified and bc.reasons == () and "CERTIFIED" in bc.claim
    assert "Between the samples nothing is proved" in bc.claim
    assert not bc.special_points and bc.branch_reached
    assert len(bc.sample_omega) == 9                 # the worst branch point is the end, a sample
    c = bc.certificate
    assert c.mode == "per_sample" and c.verified
    # one matrix each: achieved rho = spectral radius up to the bisection tolerance
    assert np.all(c.rho >= c.spectral_radius)
    assert np.max(c.rho - c.spectral_radius) < 1e-6
    assert np.max(c.rho) == pytest.approx(np.max(bc.branch_spectral_radius), abs=1e-6)
    assert np.max(c.rho) == pytest.approx(0.85482, abs=1e-5)
    # the samples' monodromies are those of periodic orbits at the sample speeds
    orb = cs.periodic_orbit(cs.case(5), 0.55)
    j = int(np.argmin(abs(bc.sample_omega - 0.55)))
    assert np.allclose(c.monodromies[j], orb.monodromy, atol=1e-8)


def test_band_certificate_of_a_computed_branch_continues_nothing(case5, band_low, monkeypatch):
    # the branch an optimizer's last evaluation continued over the band: the same certificate,
    # without continuing the band again
    from cranksynth.analysis import certificates

    def no_continuation(*args, **kwargs):
        raise AssertionError("the band was continued again")

    monkeypatch.setattr(certificates, "frequency_response", no_continuation)
    bc = band_certificate(case5, omega=(0.3, 0.8), samples=9, branch=band_low.branch)
    assert bc.branch is band_low.branch and bc.certified
    assert np.array_equal(bc.sample_omega, band_low.sample_omega)
    # the same monodromies; the SDP's rho to its rounding (two fresh runs differ by 4e-16)
    assert np.array_equal(bc.certificate.monodromies, band_low.certificate.monodromies)
    assert np.allclose(bc.certificate.rho, band_low.certificate.rho, rtol=0, atol=1e-12)
    # a branch of another band or design is refused before anything is computed
    for design, band in ((case5, (0.3, 0.7)), (case5.replace(S=0.6), (0.3, 0.8))):
        with pytest.raises(cs.ParameterError, match="branch"):
            band_certificate(design, omega=band, branch=band_low.branch)


def test_scp_certificate_uses_the_last_evaluations_branch(monkeypatch):
    # optimize(method="scp") certifies its optimum from the band its last evaluation continued:
    # band_certificate continues nothing, and its numbers are those of a fresh certificate
    from cranksynth import design as dz
    from cranksynth.analysis import certificates

    prob = dz.DesignProblem(base=cs.case(5), variables={"mu2": (0.01, 0.03)},
                            objective=dz.instability_width(near=2.0),
                            constraints=[dz.floquet_margin((0.3, 0.8), 0.98, samples=5)])
    calls = []
    real = certificates.frequency_response
    monkeypatch.setattr(certificates, "frequency_response", lambda *a, **k: calls.append(a) or real(*a, **k))
    res = cs.optimize(prob, method="scp", certify=True)
    assert res.ok and calls == []
    monkeypatch.undo()
    fresh = band_certificate(res.design, omega=(0.3, 0.8), samples=5, rho_max=0.98)
    assert np.array_equal(res.certificate.branch_omega, fresh.branch_omega)
    assert np.array_equal(res.certificate.certificate.monodromies, fresh.certificate.monodromies)
    assert np.allclose(res.certificate.certificate.rho, fresh.certificate.rho, rtol=0, atol=1e-12)


def test_band_with_period_doubling_refused(case5):
    bc = band_certificate(case5, omega=(1.7, 2.0), samples=9)
    assert not bc.certified
    pds = [sp for sp in bc.special_points if sp.kind == "PD"]
    assert len(pds) == 1 and pds[0].omega == pytest.approx(PD1, abs=1e-6)
    assert bc.reasons[0].startswith("PD1 (PD) at Omega = 1.82973")
    assert "NOT CERTIFIED" in bc.claim and "PD1" in bc.claim
    assert np.max(bc.branch_spectral_radius) > 1.0
    # the unstable samples beyond PD1 get rho = their radius > 1: certified LMI, no stability
    beyond = bc.sample_omega > PD1
    assert np.all(bc.rho[beyond] > 1.0)


def test_band_refused_when_radius_exceeds_rho_max(case5):
    bc = band_certificate(case5, omega=(0.3, 0.8), samples=5, rho_max=0.8)
    assert not bc.certified
    assert any("branch spectral radius reaches 0.85" in r for r in bc.reasons)
    assert any("achieved rho >= rho_max" in r for r in bc.reasons)


def test_robust_small_tolerances(case5, band_low):
    tol = {"S": 0.01, "mu2": 0.001}
    rc = robust_certificate(case5, omega=(0.3, 0.8), tolerances=tol, grid=3, samples=9)
    assert rc.certified and rc.reasons == ()
    assert len(rc.nodes) == 9 and len(rc.certificate.monodromies) == 81
    vertices = {(d.S, d.mu2) for d in rc.nodes}
    assert {(0.49, 0.019), (0.49, 0.021), (0.51, 0.019), (0.51, 0.021)} <= vertices
    c = rc.certificate
    assert c.mode == "common" and c.verified
    rho = c.rho[0]
    assert c.spectral_radius.max() <= rho < 0.98
    assert rho - c.spectral_radius.max() < 1e-3          # common P costs little: ~3e-4
    assert c.rho_lower[0] <= rho
    assert "convex hull" in rc.claim and "does NOT prove" in rc.claim
    # 9 speeds are too coarse in Omega for the first-order estimate to say anything
    assert not rc.estimate.suggests and "does NOT suggest" in rc.claim


def test_robust_estimate_on_narrow_band(case5):
    tol = {"S": 0.01, "mu2": 0.001}
    rc = robust_certificate(case5, omega=(0.7, 0.8), tolerances=tol, grid=3, samples=9)
    assert rc.certified
    e = rc.estimate
    assert e.parameters == ("S", "mu2", "omega")
    assert np.allclose(e.half_width, [0.005, 0.0005, 0.00625])
    assert e.suggests and e.drift_within_margin and e.worst_ratio < 1
    assert "suggests" in rc.claim
    # spot check against the truth at the corners of the worst cells (clipped to the box)
    P = rc.certificate.common_P
    s = len(rc.sample_omega)
    box = [(0.49, 0.51), (0.019, 0.021), (0.7, 0.8)]
    for i in np.argsort(-e.linearized)[:2]:
        g, j = divmod(int(i), s)
        node, w = rc.nodes[g], rc.sample_omega[j]
        guess = cs.periodic_orbit(node, w)
        ranges = [(max(v - h, lo), min(v + h, hi))
                  for v, h, (lo, hi) in zip((node.S, node.mu2, w), e.half_width, box, strict=True)]
        true = max(float(p_norm(cs.periodic_orbit(node.replace(S=a, mu2=b), om, guess=guess).monodromy, P))
                   for a, b, om in itertools.product(*ranges))
        assert true <= e.linearized[i] + 1e-4       # the first-order model was not optimistic here
        assert true < rc.rho_max


def test_monodromy_derivatives_match_differences(case5):
    from cranksynth.analysis.certificates import _dM_dp

    orb = cs.periodic_orbit(case5, 0.75)
    D = _dM_dp(orb)
    h = 1e-6
    for k, name in ((0, "S"), (2, "mu2")):
        v = getattr(case5, name)
        Mp = cs.periodic_orbit(case5.replace(**{name: v + h}), 0.75, guess=orb).monodromy
        Mm = cs.periodic_orbit(case5.replace(**{name: v - h}), 0.75, guess=orb).monodromy
        assert np.allclose(D[:, :, k], (Mp - Mm) / (2 * h), rtol=1e-5, atol=1e-7)
    Mp = cs.periodic_orbit(case5, 0.75 + h, guess=orb).monodromy
    Mm = cs.periodic_orbit(case5, 0.75 - h, guess=orb).monodromy
    assert np.allclose(D[:, :, 5], (Mp - Mm) / (2 * h), rtol=1e-5, atol=1e-6)


def test_refutation_api():
    a = 3.0
    M1 = np.array([[0.5, a], [0.0, 0.5]])
    ref = lyapunov_refutation([M1, M1.T], rho=2.0)
    assert ref.proved and ref.rho == 2.0
    assert np.all(np.linalg.eigvalsh(ref.Z_psd) >= -1e-15)      # PSD up to rounding
    assert np.trace(ref.Z_psd, axis1=1, axis2=2).sum() == pytest.approx(1.0)
    assert not lyapunov_refutation([M1, M1.T], rho=3.1).proved   # a common P exists at 3.1
