"""cranksynth.rod.single_mode (CasADi) against the independent reference and the sympy derivation.

Three independent transcriptions of eq. (4.21) meet here: ``cranksynth.rod.single_mode``
(CasADi, phi' and phi'' by AD), ``tests/reference.py`` (numpy, closed-form
kinematics) and ``docs/derive_consistent.py`` (sympy, the consistent variant
*derived* from the dimensional eq. (4.20)).
"""

import importlib.util
import math
import pathlib

import casadi as ca
import numpy as np
import pytest
import reference as ref
import sympy as sp

import cranksynth as cs
from cranksynth.rod import single_mode as model

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _random_design(rng, variant):
    # every term significant: damping, friction and S of order one, xi up to
    # 0.5 (|v| <= 0.2 keeps m = 1 + pi T v + ... away from zero)
    return cs.Design(S=rng.uniform(0, 2), xi=rng.uniform(1e-3, 0.5), mu2=rng.uniform(0, 0.5),
                     mu3=rng.uniform(0, 0.5), mu4=rng.uniform(0, 0.5), variant=variant)


def _points(variant, n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        d = _random_design(rng, variant)
        yield rng.uniform(0, 50), rng.uniform(-0.2, 0.2, 2), d, rng.uniform(0.1, 4.0)


def _term_scale(t, x, d, om):
    m, terms = ref.equation_terms(t, x[0], x[1], d, om)
    return sum(abs(v) for v in terms.values()) / abs(m)


@pytest.mark.parametrize("variant", ["printed", "consistent"])
def test_rhs_matches_reference(variant):
    f = model.rhs_function(variant)
    for t, x, d, om in _points(variant, 400, seed=10):
        got = np.asarray(f(t, x, d.vector(om))).ravel()
        want = ref.rhs(t, x, d, om)
        assert got[0] == x[1]
        # relative to the size of the terms summed: rounding of ~15 terms in a
        # different order plus the phase Omega t (up to 200 rad, ~2e-14 of
        # argument error) gives <= 4e-14 (measured); a wrong coefficient in any
        # term is O(1e-3) or more of this scale at random points
        assert abs(got[1] - want[1]) <= 1e-12 * _term_scale(t, x, d, om)


def _casadi_monomials(variant):
    """Exact monomial coefficients of m and q by AD at v = v' = 0."""
    sym = model.symbols()
    m, q = model.equation_terms(sym, variant)
    v, vd = sym.x[0], sym.x[1]

    def d(e, *wrt):
        for w in wrt:
            e = ca.jacobian(e, w)
        return ca.substitute(e, sym.x, ca.DM.zeros(2))

    outs = {
        "m:1": d(m), "m:v": d(m, v), "m:v2": d(m, v, v) / 2,
        "1": d(q), "vd": d(q, vd), "v": d(q, v), "v2": d(q, v, v) / 2, "v3": d(q, v, v, v) / 6,
        "v vd": d(q, v, vd), "v2 vd": d(q, v, v, vd) / 2, "v vd2": d(q, v, vd, vd) / 2,
    }
    keys = list(outs)
    return keys, ca.Function("mono", [sym.t, sym.p], [outs[k] for k in keys])


@pytest.mark.parametrize("variant", ["printed", "consistent"])
def test_each_monomial_coefficient_matches_reference(variant):
    # q is a polynomial in (v, v') (degree 3): comparing coefficient by
    # coefficient catches an error in a term too small to show in the sum
    keys, F = _casadi_monomials(variant)
    rng = np.random.default_rng(11)
    got, want = {k: [] for k in keys}, {k: [] for k in keys}
    for _ in range(200):
        d = _random_design(rng, variant)
        t, om = rng.uniform(0, 50), rng.uniform(0.1, 4.0)
        vals = F(t, d.vector(om))
        c = ref.coefficients(t, d, om)
        for k, val in zip(keys, vals, strict=True):
            got[k].append(float(val))
            want[k].append(c[k])
    for k in keys:
        g, w = np.array(got[k]), np.array(want[k])
        # each coefficient is a short product of kinematic factors: agreement to
        # 1e-12 of its own range over the sample (rounding is ~1e-14)
        assert np.max(np.abs(g - w)) <= 1e-12 * np.max(np.abs(w)), k


@pytest.mark.parametrize("variant", ["printed", "consistent"])
def test_jacobian_matches_reference(variant):
    J = model.rhs_jacobian_function(variant)
    for t, x, d, om in _points(variant, 200, seed=12):
        xdot, A = J(t, x, d.vector(om))
        Aref = ref.rhs_jacobian(t, x, d, om)
        # as above; the scale of d f2/dv is the terms' scale over |v|
        scale = _term_scale(t, x, d, om) / max(abs(x[0]), 1e-3) + 1.0
        assert np.max(np.abs(np.asarray(A) - Aref)) <= 1e-12 * scale
        assert np.allclose(np.asarray(xdot).ravel(), ref.rhs(t, x, d, om), rtol=0,
                           atol=1e-12 * _term_scale(t, x, d, om))


def test_kinematics_match_closed_form():
    t, xi, om = ca.SX.sym("t"), ca.SX.sym("xi"), ca.SX.sym("om")
    F = ca.Function("k", [t, xi, om], list(model.kinematics(t, xi, om)))
    rng = np.random.default_rng(13)
    for _ in range(100):
        args = rng.uniform(0, 30), rng.uniform(1e-3, 0.95), rng.uniform(0.1, 4)
        got = [float(v) for v in F(*args)]
        want = ref.kinematics(*args)
        scale = args[1] * args[2] ** 2 / (1 - args[1] ** 2) ** 1.5
        assert np.allclose(got, want, rtol=0, atol=1e-13 * max(1.0, scale))


def test_linear_response_formula():
    # (4.25)-(4.26) against the reference's own transcription; the phase is
    # the lag in [0, pi] (above resonance it exceeds pi/2)
    for om in (0.3, 0.99, 1.0, 1.01, 2.5):
        X, ph = model.linear_response(0.01, 0.02, om)
        Xr, phr = ref.linear_response(0.01, 0.02, om)
        assert X == pytest.approx(Xr, rel=1e-15) and ph == pytest.approx(phr, rel=1e-15)
        assert 0 <= ph <= math.pi and (ph > math.pi / 2) == (om > 1)


# --------------------------------------------------------------------------
# The sympy derivation of the consistent variant (docs/derive_consistent.py)
# --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def derivation():
    spec = importlib.util.spec_from_file_location("derive_consistent",
                                                  ROOT / "docs" / "derive_consistent.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("variant", ["consistent", "printed"])
def test_sympy_equation_matches_model(derivation, variant):
    # "consistent": derived by sympy from (4.20); "printed": transcribed in the
    # script from (4.21).  Both against CasADi's m and q at random points
    m_s, q_s, args = derivation.model_m_q(variant)
    fm, fq = (sp.lambdify(args, e, "math") for e in (m_s, q_s))
    sym = model.symbols()
    m_c, q_c = model.equation_terms(sym, variant)
    F = ca.Function("mq", [sym.t, sym.x, sym.p], [m_c, q_c])
    for t, x, d, om in _points(variant, 100, seed=14):
        mc, qc = (float(v) for v in F(t, x, d.vector(om)))
        a = (t, x[0], x[1], d.S, d.xi, d.mu2, d.mu3, d.mu4, om)
        scale = _term_scale(t, x, d, om)
        assert abs(fm(*a) - mc) <= 1e-13 * abs(mc)
        assert abs(fq(*a) - qc) <= 1e-12 * scale * abs(mc)


def test_derivation_finds_exactly_the_documented_differences(derivation):
    rows = derivation.compare(derivation.consistent_421(), derivation.printed_421_expr(),
                              derivation.GROUP_DIMLESS)
    differing = {mono for mono, _, _, same in rows if not same}
    # docs/model.md section 4 lists four differences: bearing, v v', v^3, mu4 v^2 v'
    assert differing == {"v mu3", "v vd", "v^3", "v^2 vd mu4"}
    notes = [(label, note) for label, _, note in derivation.nondimensional_terms() if note]
    # the only term of (4.20) that is not dimensionally consistent as printed
    assert [label for label, _ in notes] == ["slider friction v^2 v'"]


def test_galerkin_rederivation_of_4_20(derivation):
    # projecting (4.7) with the axial force (4.9) onto the mode reproduces
    # (4.20) except in three terms; in two of them it sides with the printed
    # (4.21): cubic pi^2/2 and slider friction mu_s pi^4/(2 L^3) -> mu4 pi^4
    rows = {mono: (g, p) for mono, g, p, same in derivation.galerkin_vs_420() if not same}
    assert set(rows) == {"V mu_b", "V^3", "V^2 Vd mu_s"}
    dc = derivation
    g3, p3 = rows["V^3"]
    assert sp.simplify(g3 - p3 / 2) == 0
    gs, _ = rows["V^2 Vd mu_s"]
    assert sp.simplify(gs - sp.pi**4 / (2 * dc.L**3)) == 0
    # nondimensional: mu_s pi^4/(2 L^3) V^2 V' / (rho A L w1^2) = mu4 pi^4 v^2 v'
    nd = (gs * dc.V**2 * dc.Vd * dc.mu_s).subs(dc._scalings()) / (dc.rho * dc.A * dc.L * dc.w1**2)
    assert sp.simplify(nd - dc.mu4 * sp.pi**4 * dc.v**2 * dc.vd) == 0
    gb, _ = rows["V mu_b"]
    # (4.17)-(4.18) as printed give M_A + M_B = -mu_b omega (the v_xt terms
    # cancel for the symmetric mode), not mu_b (omega - phi')
    assert sp.simplify(gb + sp.pi**2 * dc.omega * sp.tan(dc.phi) / dc.L**3) == 0
