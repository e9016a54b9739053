"""Nondimensionalize eq. (4.20) term by term and compare it with the printed eq. (4.21).

Run ``python3 docs/derive_consistent.py`` to print the comparison (see
docs/model.md for the write-up).  Three steps:

1. Eq. (4.20) exactly as printed (dimensional, F(t) = 0), every term with a
   label.  Each term is made dimensionless with the scalings of section 2.4::

       v_dim = L v,  t_dim = t / omega_1t,  omega = Omega omega_1t,  r = xi L,
       m4 = S rho A L,  mu_c = 2 E mu2 / omega_1t,
       mu_b = 2 rho A L^3 omega_1t mu3 / pi^4,  mu_s = 2 rho A L omega_1t mu4,
       E I = rho A L^4 omega_1t^2 / pi^4,

   divided by ``rho A L omega_1t^2``, and ``r sin(omega t) / L = xi sin(Omega t)``
   replaced by ``-sin(phi)`` (eq. 4.11).  A term that still contains L, rho, A,
   E or omega_1t is dimensionally inconsistent as printed; it is reported and
   read with the one power of L that makes it consistent.
2. The result ("consistent" variant) is compared, monomial by monomial in
   (v, v', v'', mu2, mu3, mu4), with eq. (4.21) as printed.
3. As an independent check of (4.20) itself, the Galerkin projection of the
   beam equation (4.7)/(4.14) with the axial force (4.9) and the bearing
   moments (4.17)-(4.18) onto the single mode v = V(t) sin(pi x/L) is
   recomputed and compared with (4.20), monomial by monomial.

The functions are importable (tests/test_model.py uses :func:`model_m_q`).
"""

from __future__ import annotations

import sympy as sp

pi = sp.pi

# dimensionless symbols
v, vd, vdd = sp.symbols("v vd vdd", real=True)
phi, phid, phidd = sp.symbols("phi phid phidd", real=True)
theta, Omega, xi, S = sp.symbols("theta Omega xi S", real=True)   # theta = Omega t = omega t_dim
mu2, mu3, mu4 = sp.symbols("mu2 mu3 mu4", nonnegative=True)
T = sp.tan(phi)

# dimensional symbols
V, Vd, Vdd = sp.symbols("V Vd Vdd", real=True)
phidot, phiddot = sp.symbols("phidot phiddot", real=True)
L, r, rho, A, E, I, m4, w1, omega = sp.symbols("L r rho A E I m4 omega_1t omega", positive=True)
mu_c, mu_b, mu_s = sp.symbols("mu_c mu_b mu_s", nonnegative=True)

#: the unknowns and damping parameters by which terms are grouped
GROUP_DIMLESS = (v, vd, vdd, mu2, mu3, mu4)
GROUP_DIM = (V, Vd, Vdd, mu_c, mu_b, mu_s)


def dimensional_420() -> list[tuple[str, sp.Expr]]:
    """Eq. (4.20) as printed, F(t) = 0, as (label, term) pairs (sum = 0)."""
    s_d, c_d = sp.sin(theta - phi), sp.cos(theta - phi)
    return [
        ("phi'' forcing", 2 * rho * A * L * phiddot / pi),
        ("a_y forcing", -4 * rho * A * r * s_d * omega**2 / pi),
        ("bending stiffness", E * I * pi**4 * V / L**4),
        ("-5/4 phi'^2 v", -sp.Rational(5, 4) * rho * A * phidot**2 * V),
        ("pi^2/3 phi'^2 v", rho * A * pi**2 * phidot**2 * V / 3),
        ("slider friction phi'", pi**2 * mu_s * V * phidot * sp.sin(phi) / (sp.cos(phi) * L)),
        ("bearing phi'", -pi**2 * mu_b * V * phidot * T / L**3),
        ("pi^2/3 phi'' T v", rho * A * pi**2 * V * phiddot * T / 3),
        ("slider friction omega", pi**2 * mu_s * r * omega * V * sp.sin(theta) / (L**2 * sp.cos(phi))),
        ("bearing omega", pi**2 * mu_b * omega * V * T / L**3),
        ("a_x axial v", rho * A * r * pi**2 * omega**2 * V * c_d / (2 * L)),
        ("a_y axial T v", -rho * A * r * pi**2 * omega**2 * V * T * s_d / (2 * L)),
        ("slider phi'^2 v", pi**2 * phidot**2 * m4 * V / L),
        ("slider phi'' T v", pi**2 * m4 * phiddot * V * sp.sin(phi) / (L * sp.cos(phi))),
        ("slider Z'' v", pi**2 * m4 * r * V * omega**2 * sp.cos(theta) / (L**2 * sp.cos(phi))),
        ("phi'' v^2", rho * A * pi * phiddot * V**2 / L),
        ("a_x T v^2", 2 * rho * A * r * pi * omega**2 * T * c_d * V**2 / L**2),
        ("cubic phi'' T v^3", rho * A * pi**2 * phiddot * V**3 * T / L**2),
        ("Kelvin-Voigt damping", pi**4 * I * mu_c * Vd / L**4),
        ("Coriolis v v'", 2 * rho * A * pi * phidot * V * Vd / L),
        ("phi' T v^2 v'", rho * A * pi**2 * phidot * T * Vd * V**2 / L**2),
        ("foreshortening v v'^2", pi**4 * m4 * V * Vd**2 / (2 * L**3)),
        ("slider friction v^2 v'", mu_s * pi**4 * V**2 * Vd / (4 * L**2)),
        ("inertia", (rho * A + rho * A * pi * V * T / L + pi**4 * m4 * V**2 / (2 * L**3)) * Vdd),
    ]


def _scalings() -> dict:
    return {
        V: L * v, Vd: L * w1 * vd, Vdd: L * w1**2 * vdd,
        phidot: w1 * phid, phiddot: w1**2 * phidd, omega: Omega * w1, r: xi * L,
        m4: S * rho * A * L, mu_c: 2 * E * mu2 / w1, mu_b: 2 * rho * A * L**3 * w1 * mu3 / pi**4,
        mu_s: 2 * rho * A * L * w1 * mu4, I: rho * A * L**4 * w1**2 / (E * pi**4),
    }


def _canonical(expr: sp.Expr) -> sp.Expr:
    """Use sin(phi) = -xi sin(theta) where (4.20) has xi sin(theta); write sin/cos(phi) as tan."""
    expr = expr.subs(sp.sin(theta), -sp.sin(phi) / xi)
    expr = expr.subs(sp.sin(phi), sp.tan(phi) * sp.cos(phi))
    return sp.expand(sp.simplify(expr))


def nondimensional_terms(fix_dimensions: bool = True) -> list[tuple[str, sp.Expr, str]]:
    """Each term of (4.20) made dimensionless: (label, term, note).

    A term that does not become dimensionless is noted; with
    ``fix_dimensions`` it is multiplied by the power of L that removes the
    leftover (the only such term is the slider friction ``v^2 v'`` term).
    """
    out = []
    scale = rho * A * L * w1**2
    dims = {L, rho, A, E, w1}
    for label, term in dimensional_420():
        nd = sp.simplify(term.subs(_scalings()) / scale)
        note = ""
        left = nd.free_symbols & dims
        if left:
            if left != {L}:
                raise AssertionError(f"{label}: leftover {left}")
            p = sp.degree(sp.numer(sp.together(nd)), L) - sp.degree(sp.denom(sp.together(nd)), L)
            note = f"NOT dimensionless as printed (leftover L^{p})"
            if fix_dimensions:
                nd = sp.simplify(nd / L**p)
                note += f"; read with one more 1/L: {sp.simplify(term / L**p)}"
        out.append((label, _canonical(nd), note))
    return out


def printed_421() -> list[tuple[str, sp.Expr]]:
    """Eq. (4.21) as printed (docs/model.md section 3), as (label, term) pairs."""
    return [
        ("inertia", (1 + pi * T * v + S / 2 * pi**4 * v**2) * vdd),
        ("Kelvin-Voigt damping", 2 * mu2 * vd),
        ("forcing", 2 / pi * (phidd - 2 * xi * Omega**2 * sp.sin(theta - phi))),
        ("parametric", v * (1 + phidd * pi**2 * (S + sp.Rational(1, 3)) * T
                            + phid**2 * (pi**2 / 3 + pi**2 * S - sp.Rational(5, 4))
                            + (sp.Rational(1, 2) + S) * xi * Omega**2 * pi**2
                            * sp.cos(theta) / sp.cos(phi))),
        ("bearing", v * 2 * mu3 * (Omega - 2 * phid) * pi**2 * T),
        ("slider friction (linear)", v * 2 * mu4 * (phid - Omega) * pi**2 * T),
        ("quadratic", v**2 * (pi * phidd + 2 * pi * xi * Omega**2 * T * sp.cos(theta - phi))),
        ("v v'", 2 * pi * phid * vd * v * T),
        ("cubic", v**3 * (pi**2 / 2 * phidd * T)),
        ("foreshortening v v'^2", pi**4 / 2 * S * vd**2 * v),
        ("v^2 v'", v**2 * vd * (pi**2 * phid * T + mu4 * pi**4)),
    ]


def _group(expr: sp.Expr, gens) -> dict:
    poly = sp.Poly(sp.expand(expr), *gens)
    return dict(poly.as_dict())


def _monomial(key, gens) -> str:
    parts = [str(g) if e == 1 else f"{g}^{e}" for g, e in zip(gens, key, strict=True) if e]
    return " ".join(parts) or "1"


def compare(a: sp.Expr, b: sp.Expr, gens, pretty: bool = False) -> list[tuple[str, sp.Expr, sp.Expr, bool]]:
    """Coefficients of each monomial in ``gens``: (monomial, coef_a, coef_b, equal).

    ``equal`` is decided by ``simplify(expand_trig(coef_a - coef_b)) == 0``;
    ``pretty`` also simplifies the coefficients for display (slower).
    """
    ga, gb = _group(a, gens), _group(b, gens)
    rows = []
    for key in sorted(set(ga) | set(gb), key=lambda k: (sum(k), k)):
        ca, cb = ga.get(key, sp.S.Zero), gb.get(key, sp.S.Zero)
        diff = sp.simplify(sp.expand_trig(ca - cb))
        if pretty:
            ca, cb = sp.simplify(ca), sp.simplify(cb)
        rows.append((_monomial(key, gens), ca, cb, diff == 0))
    return rows


def consistent_421() -> sp.Expr:
    """The left-hand side of the consistent equation (sum of nondimensional (4.20) terms)."""
    return sp.Add(*[t for _, t, _ in nondimensional_terms(True)])


def printed_421_expr() -> sp.Expr:
    """The left-hand side of the printed (4.21)."""
    return sp.Add(*[t for _, t in printed_421()])


def model_m_q(variant: str = "consistent") -> tuple[sp.Expr, sp.Expr, tuple]:
    """``m, q`` with ``m v'' + q = 0`` and exact kinematics, as functions of t.

    Returns
    -------
    m, q : sympy.Expr
        In the symbols ``args = (t, v, vd, S, xi, mu2, mu3, mu4, Omega)``.
    args : tuple of sympy.Symbol
    """
    lhs = consistent_421() if variant == "consistent" else printed_421_expr()
    t = sp.Symbol("t", real=True)
    ph = -sp.asin(xi * sp.sin(Omega * t))
    lhs = lhs.subs({phidd: sp.diff(ph, t, 2), phid: sp.diff(ph, t)}).subs(
        {phi: ph, theta: Omega * t})
    m = sp.diff(lhs, vdd)
    q = sp.expand(lhs - m * vdd)
    return m, q, (t, v, vd, S, xi, mu2, mu3, mu4, Omega)


def galerkin_420() -> sp.Expr:
    """Single-mode Galerkin projection of (4.7) with the axial force (4.9), F(t) = 0.

    Beam equation (sign of (4.7); (4.14) as printed has the right side's sign
    flipped): ``EI v_xxxx + mu_c I v_xxxxt - (P v_x)_x + rho A a_y = 0`` with
    ``a_x = -r w^2 cos(wt - phi) - 2 phi' v_t - phi'' v - phi'^2 x`` and
    ``a_y = -r w^2 sin(wt - phi) + phi'' x + v_tt - phi'^2 v`` (u neglected,
    eqs. 4.6-4.7), ``P`` from (4.9) with ``delta = (1/2) int v_x^2 dx`` (4.13),
    ``Z = r cos(wt) + L cos(phi)`` (4.12) and the bearing moments of
    (4.17)-(4.18): ``M_A = -mu_b (w - phi' - v_xt(0))``, ``M_B = -mu_b (phi' - v_xt(L))``.
    Projected with ``(2/L) int_0^L (.) sin(pi x/L) dx`` (so the coefficient of
    ``rho A V''`` is 1, as in (4.20)).
    """
    t, x, z = sp.symbols("t x z", real=True)
    Vf, ph = sp.Function("V")(t), sp.Function("phi")(t)
    mode = sp.sin(pi * x / L)
    vx = Vf * mode
    th = omega * t
    ax = (-r * omega**2 * sp.cos(th - ph) - 2 * ph.diff(t) * vx.diff(t) - ph.diff(t, 2) * vx
          - ph.diff(t) ** 2 * x)
    ay = (-r * omega**2 * sp.sin(th - ph) + ph.diff(t, 2) * x + vx.diff(t, 2)
          - ph.diff(t) ** 2 * vx)
    delta = sp.integrate(vx.diff(x) ** 2, (x, 0, L)) / 2
    Z = r * sp.cos(th) + L * sp.cos(ph)
    vxt = vx.diff(x).diff(t)
    MA = -mu_b * (omega - ph.diff(t) - vxt.subs(x, 0))
    MB = -mu_b * (ph.diff(t) - vxt.subs(x, L))
    P = (rho * A * sp.integrate(ax.subs(x, z), (z, L, x)) + m4 * delta.diff(t, 2)
         + (MA + MB) * sp.tan(ph) / L + mu_s * delta.diff(t)
         + rho * A * sp.tan(ph) / L * sp.integrate(ay * x - ax * vx, (x, 0, L))
         + (-m4 * Z.diff(t, 2) - mu_s * Z.diff(t)) / sp.cos(ph))
    # -(P v_x)_x projected: integrate by parts (boundary terms vanish with sin(0) = sin(pi) = 0)
    proj_P = (2 / L) * sp.integrate(sp.expand(P * vx.diff(x) * mode.diff(x)), (x, 0, L))
    proj_rest = (2 / L) * sp.integrate(
        sp.expand((E * I * vx.diff(x, 4) + mu_c * I * vx.diff(x, 4).diff(t) + rho * A * ay) * mode),
        (x, 0, L))
    expr = sp.expand(proj_P + proj_rest)
    reps = {Vf.diff(t, 2): Vdd, Vf.diff(t): Vd, ph.diff(t, 2): phiddot, ph.diff(t): phidot}
    expr = expr.subs(reps).subs({Vf: V, ph: phi}).subs(th, theta)
    return sp.expand(expr)


def _canonical_dim(expr: sp.Expr) -> sp.Expr:
    """sin(theta - phi), cos(theta - phi) expanded; sin(phi) -> tan cos; r sin(theta) -> -L sin(phi)."""
    expr = sp.expand(sp.expand_trig(expr))
    expr = expr.subs(sp.sin(theta), -L * sp.sin(phi) / r)
    expr = expr.subs(sp.sin(phi), sp.tan(phi) * sp.cos(phi))
    return sp.expand(expr)


def galerkin_vs_420(pretty: bool = False) -> list[tuple[str, sp.Expr, sp.Expr, bool]]:
    """Monomial-by-monomial comparison of :func:`galerkin_420` with (4.20) as printed."""
    g = _canonical_dim(galerkin_420())
    p = _canonical_dim(sp.Add(*[t for _, t in dimensional_420()]))
    return compare(g, p, GROUP_DIM, pretty)


def main() -> None:  # pragma: no cover - printing
    print("Step 1. Eq. (4.20) term by term, made dimensionless (divided by rho A L omega_1t^2):\n")
    for label, term, note in nondimensional_terms(True):
        print(f"  {label:24s} {sp.sstr(term)}")
        if note:
            print(f"  {'':24s} ** {note}")
    print("\nStep 2. Consistent (from 4.20) vs printed (4.21), coefficient of each monomial:\n")
    ndiff = 0
    for mono, ca, cb, eq in compare(consistent_421(), printed_421_expr(), GROUP_DIMLESS, pretty=True):
        mark = "same" if eq else "DIFFERENT"
        ndiff += not eq
        print(f"  [{mark:9s}] {mono:12s} from (4.20): {sp.sstr(ca)}")
        if not eq:
            print(f"  {'':24s}printed:     {sp.sstr(cb)}")
    print(f"\n  {ndiff} monomials differ.")
    print("\nStep 3. Galerkin projection of (4.7) + (4.9) vs (4.20) as printed (dimensional):\n")
    for mono, ca, cb, eq in galerkin_vs_420(pretty=True):
        mark = "same" if eq else "DIFFERENT"
        print(f"  [{mark:9s}] {mono:12s} Galerkin: {sp.sstr(ca)}")
        if not eq:
            print(f"  {'':24s}(4.20):   {sp.sstr(cb)}")


if __name__ == "__main__":
    main()
