"""The terms of the exact rod that eq. (4.14) with the sine modes lacks (galerkin ``corrections``).

docs/distributed.md 5.1 and 5.4 (erratum E3).  The cheap tests check each
correction's terms at one mode against closed forms derived by hand from the
inextensible rod (independent of the module's quadrature and of its closed-form
kinematics), and the reciprocity of the inertia (a Lagrangian system's mass
matrix is symmetric).  The slow test checks that with all three corrections the
galerkin rod is the eta -> 0 limit of the distributed rod to O(xi^4) relative:
the first harmonic at Omega = 1.5, xi = 0.02, where the two differed by 5.7e-3.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from cranksynth.errors import ParameterError
from cranksynth.rod import galerkin as gal

PI = math.pi


def _residual(corrections, N, xi=0.1, om=0.7):
    """R(t, q, q', q'') = M q'' - F as a CasADi Function, S = 0.5, no damping."""
    t, q, qd, qdd = (ca.SX.sym(n, m) for n, m in (("t", 1), ("q", N), ("qd", N), ("qdd", N)))
    p = {"S": 0.5, "xi": xi, "mu2": 0.0, "mu3": 0.0, "mu4": 0.0, "omega": om}
    M, F = gal.modal_equations(t, q, qd, p, N, corrections)
    return ca.Function("R", [t, q, qd, qdd], [ca.mtimes(M, qdd) - F, M]), t


def _tan_phi_derivatives(xi, om, t):
    """tan(phi), its first and second time derivatives by AD of phi = -asin(xi sin(Omega t))."""
    s = ca.SX.sym("s")
    T = ca.tan(-ca.asin(xi * ca.sin(om * s)))
    Td = ca.jacobian(T, s)
    f = ca.Function("T", [s], [T, Td, ca.jacobian(Td, s)])
    return [float(v) for v in f(t)]


def _phi_derivatives(xi, om, t):
    s = ca.SX.sym("s")
    phi = -ca.asin(xi * ca.sin(om * s))
    phid = ca.jacobian(phi, s)
    f = ca.Function("phi", [s], [phid, ca.jacobian(phid, s)])
    return [float(v) for v in f(t)]


STATES = [(0.3, 0.05, -0.2, 0.7), (1.9, -0.03, 0.4, -1.1), (4.4, 0.08, 0.1, 0.3)]


@pytest.mark.parametrize("t, q, qd, qdd", STATES)
def test_one_mode_corrections_match_hand_derivation(t, q, qd, qdd):
    """N = 1: with v = q sin(pi x) + w x, the inextensible u = -(1/2) int_0^x v_z^2 =
    -(pi^2/4) q^2 (x + sin(2 pi x)/(2 pi)) and delta = -u(1) = pi^2 q^2/4:

    guide: w = delta tan(phi) (4.16), its inertia 2 int w'' x sin(pi x) = (2/pi) w''
      = (pi/2) (T q^2)'';
    axial_inertia: 2 int (2 phi' u_t + phi'' u) sin(pi x) = -(pi/2) (phi'' q^2 + 4 phi' q q')
      (int x sin(pi x) = 1/pi, int sin(2 pi x) sin(pi x) = 0);
    cubic: int u_t^2 = (pi^4/4)(1/3 - 3/(8 pi^2)) q^2 q'^2 and (1/pi^4) int v_xx^2 v_x^2
      = (pi^2/8) q^4 give beta' (q^2 q'' + q q'^2) + gamma q^3 with
      beta' = pi^2 (pi^2/6 - 3/16) = 14.38, gamma = pi^2/2 (docs/distributed.md 5.2, Delta_2)."""
    xi, om = 0.1, 0.7
    base, _ = _residual((), 1, xi, om)
    r0 = float(base(t, q, qd, qdd)[0])
    T, Td, Tdd = _tan_phi_derivatives(xi, om, t)
    phid, phidd = _phi_derivatives(xi, om, t)
    beta, gamma = PI**2 * (PI**2 / 6 - 3 / 16), PI**2 / 2
    expected = {
        "guide": (PI / 2) * (Tdd * q**2 + 4 * Td * q * qd + 2 * T * (qd**2 + q * qdd)),
        "axial_inertia": -(PI / 2) * (phidd * q**2 + 4 * phid * q * qd),
        "cubic": beta * (q**2 * qdd + q * qd**2) + gamma * q**3,
    }
    for name, value in expected.items():
        f, _ = _residual((name,), 1, xi, om)
        got = float(f(t, q, qd, qdd)[0]) - r0
        # rounding of O(1e-3) terms against an O(1) residual
        assert got == pytest.approx(value, rel=1e-12, abs=1e-15), name
    f, _ = _residual(gal.CORRECTIONS, 1, xi, om)
    assert float(f(t, q, qd, qdd)[0]) - r0 == pytest.approx(sum(expected.values()), rel=1e-12, abs=1e-15)
    assert abs(expected["guide"]) > 1e-4       # the terms are not negligible at these states


def test_guide_condition_makes_the_inertia_reciprocal():
    """A Lagrangian system's mass matrix is symmetric.  (4.14) projected on sin(n pi x) has
    M = I + a b^T with the O(xi q) part pi^2 m^2 q_m T c_n, not symmetric; the slider-guide
    condition (4.16) supplies its transpose.  N = 3 at a generic state, xi = 0.1."""
    rng = np.random.default_rng(7)
    q, qd, qdd = (0.05 * rng.standard_normal(3) for _ in range(3))
    base, _ = _residual((), 3)
    M = np.array(base(0.8, q, qd, qdd)[1])
    asym = np.abs(M - M.T).max()
    assert asym > 1e-3
    for corr in (("guide",), gal.CORRECTIONS):
        f, _ = _residual(corr, 3)
        M = np.array(f(0.8, q, qd, qdd)[1])
        assert np.abs(M - M.T).max() < 1e-15 * np.abs(M).max() * 10


def test_corrected_rhs_solves_the_mass_matrix_and_bad_names_raise():
    N = 2
    t, x = ca.SX.sym("t"), ca.SX.sym("x", 2 * N)
    p = {"S": 0.5, "xi": 0.1, "mu2": 0.02, "mu3": 0.0, "mu4": 0.0, "omega": 0.7}
    f = ca.Function("f", [t, x], [gal.rhs(t, x, p, N, gal.CORRECTIONS)])
    M, F = gal.modal_equations(t, x[:N], x[N:], p, N, gal.CORRECTIONS)
    g = ca.Function("g", [t, x], [M, F])
    xv = np.array([0.04, -0.02, 0.1, 0.3])
    Mv, Fv = (np.array(v) for v in g(1.3, xv))
    assert np.allclose(np.array(f(1.3, xv))[N:, 0], np.linalg.solve(Mv, Fv)[:, 0], rtol=1e-13, atol=1e-15)
    for bad in ("guide", ("shear",), 3):
        with pytest.raises(ParameterError, match="corrections"):
            gal.rhs(t, x, p, N, bad)


@pytest.mark.slow
def test_corrected_galerkin_is_the_eta_limit_of_the_rod(full):
    """Omega = 1.5, xi = 0.02, case 5: the distributed rod's c_1 (Richardson on eta = 0.01,
    0.005) differs from (4.14) projected on one mode (the faithful form) by 5.7e-3 relative
    (docs/distributed.md 5.1); with the three corrections by 1.8e-4 (the modes beyond the
    first, 1.4e-4, and the Richardson error, ~1e-4).  Reduced: the corrections move the
    one-mode c_1 by the documented 5.5e-3; full: against the rod."""
    import sys
    sys.path.insert(0, "studies")
    from distributed_periodic import Collocation, harmonic
    from galerkin_corrections import q1_of

    om, xi = 1.5, 0.02
    pv = np.array([0.5, xi, 0.02, 0.0, 0.0, om])
    N = 1

    def c1(corr):
        t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2 * N), ca.SX.sym("p", 6)
        f = gal.rhs(t, x, {k: p[i] for i, k in enumerate(gal.PARAMETERS)}, N, corr)
        fj = ca.Function("f", [t, x, p], [f, ca.jacobian(f, x)])
        orb = Collocation(fj, pv).orbit(om, np.zeros(2 * N), 200)
        return harmonic(orb, q1_of(xi, om, N, "guide" in corr))

    plain, corrected = c1(()), c1(gal.CORRECTIONS)
    # documented 5.51e-3 (docs/distributed.md 5.1)
    assert 4.5e-3 < abs(corrected - plain) / abs(plain) < 6.5e-3
    if not full:
        return
    from distributed_rod import BASE, D, rod_orbit
    base = dict(BASE, xi=xi)
    cs = [rod_orbit(dict(base, eta=eta), om, D.discretization(1))[1] for eta in (0.01, 0.005)]
    rod = (4 * cs[1] - cs[0]) / 3
    assert abs(plain - rod) / abs(rod) > 4e-3
    assert abs(corrected - rod) / abs(rod) < 3e-4
