"""Derive the N-mode Galerkin equations of the rod from the beam equation and eq. (4.9) (sympy).

Run ``python3 docs/derive_galerkin.py`` to print every step (docs/model.md
section 7 is the write-up).  Everything is dimensionless (x in [0, 1],
v = V/L, t = omega_1t t_dim, forces over rho A L^2 omega_1t^2, couples over
rho A L^3 omega_1t^2; the scalings of docs/model.md section 1).  Four steps:

1. **Free body.**  The axial force at the slider pin, P_L, from the slider's
   equation of motion along the guide and the rod's moment balance about the
   crank pin A, with the bearing friction couples written from the relative
   rotations at A (crank/rod) and B (rod/slider).  Compared with the uniform
   part of eq. (4.9): it fixes the sign convention of M_A + M_B in (4.9)
   (M_A + M_B = minus the couples the bearings apply to the rod) and shows the
   one approximation (4.9) makes (1/cos(phi) on the foreshortening terms).
2. **Projection.**  The residual of mode m,
   ``R_m = 2 int_0^1 [(1/pi^4)(v_xxxx + 2 mu2 v_xxxxt) + a_y] sin(m pi x) dx
   + 2 int_0^1 P v_x (m pi) cos(m pi x) dx`` (the weak form of -(P v_x)_x; the
   boundary terms vanish with sin(0) = sin(m pi) = 0), for
   v = sum_n q_n sin(n pi x), n = 1..N, every integral done by sympy.
3. **N = 1** against the printed eq. (4.21) and the "consistent" reading of
   (4.20) (docs/derive_consistent.py), monomial by monomial.
4. **Linear limit**: the forcing of mode n.
5. **What neglecting u costs.**  For an inextensible rod the axial displacement
   is u = -(1/2) int_0^x v_z^2 dz = O(v^2).  (4.6)-(4.7) drop it from the
   accelerations; the terms dropped, projected, are of the same order as kept
   ones, and without them the Coriolis forces do work (their power
   sum_m q_m' R_m^Coriolis is not zero), which a gyroscopic force cannot.

The functions are importable: tests/test_galerkin.py checks
``cranksynth.rod.galerkin`` against :func:`modal_residuals` at random
points and the documented differences against :func:`compare_single_mode`.
"""

from __future__ import annotations

import importlib.util
import pathlib
from functools import cache

import sympy as sp

pi = sp.pi
HERE = pathlib.Path(__file__).resolve().parent

t, x, z = sp.symbols("t x z", real=True)
theta, Omega, xi, S = sp.symbols("theta Omega xi S", real=True)
mu2, mu3, mu4 = sp.symbols("mu2 mu3 mu4", nonnegative=True)
phi_s, phid_s, phidd_s = sp.symbols("phi phid phidd", real=True)
phi_f = sp.Function("phi")(t)


def _states(N: int):
    q = sp.symbols(f"q1:{N + 1}", real=True)
    qd = sp.symbols(f"qd1:{N + 1}", real=True)
    qdd = sp.symbols(f"qdd1:{N + 1}", real=True)
    return q, qd, qdd


def _time_symbols(expr: sp.Expr) -> sp.Expr:
    """phi(t) and its derivatives -> symbols, Omega t -> theta."""
    reps = {phi_f.diff(t, 2): phidd_s, phi_f.diff(t): phid_s}
    return expr.subs(reps).subs(phi_f, phi_s).subs(Omega * t, theta)


def accelerations(N: int):
    """a_x, a_y (eqs. 4.3-4.4 without u) and v, v_x for the N-mode ansatz."""
    q, qd, qdd = _states(N)
    modes = [sp.sin(n * pi * x) for n in range(1, N + 1)]
    v = sum(qi * m for qi, m in zip(q, modes, strict=True))
    vt = sum(qi * m for qi, m in zip(qd, modes, strict=True))
    vtt = sum(qi * m for qi, m in zip(qdd, modes, strict=True))
    ax = -xi * Omega**2 * sp.cos(theta - phi_s) - 2 * phid_s * vt - phidd_s * v - phid_s**2 * x
    ay = -xi * Omega**2 * sp.sin(theta - phi_s) + phidd_s * x + vtt - phid_s**2 * v
    return v, vt, vtt, ax, ay


def _rates(expr: sp.Expr, N: int) -> sp.Expr:
    """d/dt of an expression in q, qd (chain rule through the states)."""
    q, qd, qdd = _states(N)
    return sum(sp.diff(expr, a) * b for a, b in zip(q + qd, qd + qdd, strict=True))


def rigid_slider():
    """Z, Z', Z'' of the rigid-body slider position (eq. 4.12, over L), in the time symbols."""
    Z = xi * sp.cos(Omega * t) + sp.cos(phi_f)
    return tuple(_time_symbols(Z.diff(t, k)) for k in range(3))


def foreshortening(N: int):
    """delta = (1/2) int v_x^2 dx (eq. 4.13) and its first two time derivatives."""
    v = accelerations(N)[0]
    delta = sp.integrate(sp.expand(v.diff(x) ** 2), (x, 0, 1)) / 2
    d1 = _rates(delta, N)
    return sp.simplify(delta), d1, sp.expand(_rates(d1, N))


def bearing_couples(N: int, printed: bool = False):
    """The friction couples the bearings apply to the rod at A and B (counter-clockwise).

    The crank turns at Omega, the rod's end sections at phi' + v_xt(0) and
    phi' + v_xt(1), the slider does not turn; each couple opposes the relative
    rotation, with mu_b -> 2 mu3 / pi^4 (section 2.4).  With ``printed`` the
    couples are minus the M_A, M_B of eqs. (4.17)-(4.18) as printed.
    """
    v = accelerations(N)[0]
    _, qd, _ = _states(N)
    q, _, _ = _states(N)
    vxt = _rates(v.diff(x), N)
    k = 2 * mu3 / pi**4
    if printed:
        MA = -k * (Omega - phid_s - vxt.subs(x, 0))
        MB = -k * (phid_s - vxt.subs(x, 1))
        return -MA, -MB
    return k * (Omega - phid_s - vxt.subs(x, 0)), -k * (phid_s + vxt.subs(x, 1))


def slider_end_force_free_body(N: int, exact_geometry: bool = False) -> sp.Expr:
    """Axial force at the slider pin from Newton's law for the slider and the rod's moment balance.

    Unknowns P_L (tension at B, along the rod) and R_B (force of the slider on
    the rod across it).  Moment of the rod about A (mass per length 1, lever
    1): ``int (x a_y - v a_x) dx = C_A + C_B + R_B``.  Slider, along the guide:
    ``S X_B'' = -P_L cos(phi) + R_B sin(phi) - 2 mu4 X_B'`` (the rod pulls the
    slider with -(P_L i + R_B j), i = (cos phi, sin phi), j = (-sin phi, cos phi)).
    The slider position: X_B = Z - delta (the elastic shortening of the chord
    taken along the guide, as eq. 4.9 does) or, with ``exact_geometry``,
    X_B = Z - delta / cos(phi) (the chord 1 - delta between the pins).
    """
    v, _, _, ax, ay = accelerations(N)
    PL, RB = sp.symbols("P_L R_B")
    CA, CB = bearing_couples(N)
    inertia = sp.integrate(sp.expand(x * ay - v * ax), (x, 0, 1))
    Z, Zd, Zdd = rigid_slider()
    delta, d1, d2 = foreshortening(N)
    if exact_geometry:
        dc = sp.Function("delta")(t) / sp.cos(phi_f)
        dc1, dc2 = (_time_symbols(dc.diff(t, k)) for k in (1, 2))
        dd = sp.Function("delta")(t)
        reps = {dd.diff(t, 2): d2, dd.diff(t): d1, dd: delta}
        Xd, Xdd = Zd - dc1.subs(reps), Zdd - dc2.subs(reps)
    else:
        Xd, Xdd = Zd - d1, Zdd - d2
    sol = sp.solve([sp.Eq(inertia, CA + CB + RB),
                    sp.Eq(S * Xdd, -PL * sp.cos(phi_s) + RB * sp.sin(phi_s) - 2 * mu4 * Xd)],
                   [PL, RB], dict=True)[0]
    return sp.expand(sol[PL])


def slider_end_force_49(N: int, printed_bearings: bool = False) -> sp.Expr:
    """The uniform part of eq. (4.9), P(1, t), with M_A + M_B = -(C_A + C_B)."""
    v, _, _, ax, ay = accelerations(N)
    CA, CB = bearing_couples(N, printed=printed_bearings)
    Z, Zd, Zdd = rigid_slider()
    _, d1, d2 = foreshortening(N)
    T = sp.tan(phi_s)
    return sp.expand(S * d2 - (CA + CB) * T + 2 * mu4 * d1
                     + T * sp.integrate(sp.expand(ay * x - ax * v), (x, 0, 1))
                     - (S * Zdd + 2 * mu4 * Zd) / sp.cos(phi_s))


def axial_force(N: int) -> sp.Expr:
    """P(x, t) of eq. (4.9): the uniform part plus the rod's axial inertia int_1^x a_x dz."""
    ax = accelerations(N)[3]
    return slider_end_force_49(N) + sp.integrate(ax.subs(x, z), (z, 1, x))


def _integrate_01(expr: sp.Expr, gens) -> sp.Expr:
    """int_0^1 expr dx, coefficient by coefficient of the monomials in ``gens``."""
    poly = sp.Poly(sp.expand(expr), *gens)
    out = sp.S.Zero
    for mono, coef in poly.terms():
        c = sp.integrate(sp.expand(sp.expand_trig(coef)) if coef.has(x) else coef, (x, 0, 1))
        out += sp.Mul(*[g**e for g, e in zip(gens, mono, strict=True)]) * c
    return out


@cache
def modal_residuals(N: int) -> tuple[sp.Expr, ...]:
    """R_1..R_N: the projected equations, ``R_m = 0``, in the time symbols and states.

    Free symbols: theta, phi, phid, phidd, xi, Omega, S, mu2, mu3, mu4 and
    q1.., qd1.., qdd1.. (see :func:`_states`).
    """
    q, qd, qdd = _states(N)
    v, vt, _, _, ay = accelerations(N)
    P = axial_force(N)
    gens = q + qd + qdd
    out = []
    for m in range(1, N + 1):
        w = sp.sin(m * pi * x)
        lin = (v.diff(x, 4) + 2 * mu2 * vt.diff(x, 4)) / pi**4 + ay
        r = 2 * _integrate_01(lin * w, gens) + 2 * _integrate_01(P * v.diff(x) * w.diff(x), gens)
        out.append(sp.expand(r))
    return tuple(out)


def exact_kinematics(expr: sp.Expr) -> sp.Expr:
    """Substitute phi = -asin(xi sin(Omega t)) and its derivatives (eq. 4.11), theta = Omega t."""
    ph = -sp.asin(xi * sp.sin(Omega * t))
    return expr.subs({phidd_s: sp.diff(ph, t, 2), phid_s: sp.diff(ph, t)}).subs(
        {phi_s: ph, theta: Omega * t})


def _load_consistent():
    spec = importlib.util.spec_from_file_location("derive_consistent", HERE / "derive_consistent.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def single_mode_lhs() -> sp.Expr:
    """R_1 for N = 1 in the symbols of derive_consistent.py (v, vd, vdd)."""
    dc = _load_consistent()
    q, qd, qdd = _states(1)
    r = modal_residuals(1)[0]
    return sp.expand(r.subs({q[0]: dc.v, qd[0]: dc.vd, qdd[0]: dc.vdd}))


def _canonical(expr: sp.Expr) -> sp.Expr:
    """Trigonometric sums expanded, sin(theta) -> -sin(phi)/xi (eq. 4.11), sin(phi) -> T cos(phi)."""
    expr = sp.expand(sp.expand_trig(expr))
    expr = expr.subs(sp.sin(theta), -sp.sin(phi_s) / xi)
    expr = expr.subs(sp.sin(phi_s), sp.tan(phi_s) * sp.cos(phi_s))
    return sp.expand(expr)


def compare_single_mode(other: str = "printed"):
    """Monomial-by-monomial comparison of the N = 1 Galerkin equation with ``other``.

    Returns derive_consistent.compare's rows (monomial, coef_galerkin,
    coef_other, equal) in the monomials of (v, v', v'', mu2, mu3, mu4).
    """
    dc = _load_consistent()
    g = _canonical(single_mode_lhs())
    o = dc.printed_421_expr() if other == "printed" else dc.consistent_421()
    return dc.compare(g, _canonical(o), dc.GROUP_DIMLESS)


def linear_forcing(N: int) -> list[sp.Expr]:
    """Forcing of each mode in the linear limit: -R_m at q = 0, to first order in xi.

    phi = -xi sin(theta) + O(xi^3), so phi' = -xi Omega cos(theta),
    phi'' = xi Omega^2 sin(theta), sin(theta - phi) = sin(theta) + O(xi).
    """
    q, qd, qdd = _states(N)
    eps = sp.Symbol("epsilon")
    zero = {s: 0 for s in q + qd + qdd}
    out = []
    for r in modal_residuals(N):
        r0 = r.subs(zero).subs({phi_s: -eps * xi * sp.sin(theta), phid_s: -eps * xi * Omega * sp.cos(theta),
                                phidd_s: eps * xi * Omega**2 * sp.sin(theta), xi: eps * xi},
                               simultaneous=True)
        # first order in epsilon: the derivative at 0 (r0 vanishes at epsilon = 0)
        out.append(sp.simplify(-sp.diff(r0, eps).subs(eps, 0)))
    return out


def axial_displacement(N: int) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """u = -(1/2) int_0^x v_z^2 dz of an inextensible rod (u(0) = 0 at the crank pin), u_t, u_tt."""
    v = accelerations(N)[0]
    ux = -sp.expand(v.diff(x) ** 2) / 2
    u = sp.integrate(sp.expand(sp.expand_trig(ux)).subs(x, z), (z, 0, x))
    ut = sp.expand(_rates(u, N))
    return sp.expand(u), ut, sp.expand(_rates(ut, N))


@cache
def dropped_u_terms(N: int) -> tuple[tuple[sp.Expr, ...], tuple[sp.Expr, ...]]:
    """The projected terms (4.6)-(4.7) drop with u, leading order, per mode m.

    Returns (a_y part, axial-inertia part): ``2 int (phi'' u + 2 phi' u_t) sin(m pi x)``
    (the rod's angular acceleration and Coriolis acceleration acting on the axial
    displacement, in a_y) and ``2 int (int_1^x u_tt dz) v_x (m pi) cos(m pi x)``
    (the rod's own axial inertia of the foreshortening, in P).  The other u terms
    (-phi'^2 u in a_x, the u parts of int a_y x) are O(xi^2 v^2) or smaller.
    """
    v = accelerations(N)[0]
    u, ut, utt = axial_displacement(N)
    Pu = sp.integrate(utt.subs(x, z), (z, 1, x))
    gens = _states(N)[0] + _states(N)[1] + _states(N)[2]
    ay, ax = [], []
    for m in range(1, N + 1):
        w = sp.sin(m * pi * x)
        ay.append(sp.expand(2 * _integrate_01((phidd_s * u + 2 * phid_s * ut) * w, gens)))
        ax.append(sp.expand(2 * _integrate_01(Pu * v.diff(x) * w.diff(x), gens)))
    return tuple(ay), tuple(ax)


def coriolis_power(N: int, with_u: bool) -> sp.Expr:
    """sum_m q_m' (Coriolis terms of R_m) with the Coriolis accelerations only, T -> 0.

    The Coriolis acceleration is -2 phi' v_t in a_x (through P) and, with u,
    +2 phi' u_t in a_y.  A gyroscopic force does no work: the power must vanish.
    """
    q, qd, _ = _states(N)
    _, vt, _, _, _ = accelerations(N)
    v = accelerations(N)[0]
    Pd = sp.integrate((-2 * phid_s * vt).subs(x, z), (z, 1, x))
    ut = axial_displacement(N)[1] if with_u else sp.S.Zero
    gens = q + qd
    power = sp.S.Zero
    for m in range(1, N + 1):
        w = sp.sin(m * pi * x)
        r = 2 * _integrate_01(Pd * v.diff(x) * w.diff(x), gens) + 2 * _integrate_01(2 * phid_s * ut * w, gens)
        power += qd[m - 1] * r
    return sp.factor(sp.expand(power))


def main() -> None:  # pragma: no cover - printing
    N = 2
    print("Step 1. Slider-end axial force: free body vs eq. (4.9) with M_A + M_B = -(C_A + C_B):\n")
    fb = slider_end_force_free_body(N)
    p49 = slider_end_force_49(N)
    diff = sp.simplify(fb - p49)
    _, d1, d2 = foreshortening(N)
    print(f"  free body - (4.9) = {sp.factor(diff)}")
    print("  = (1/cos(phi) - 1) (S delta'' + 2 mu4 delta')?",
          sp.simplify(diff - (1 / sp.cos(phi_s) - 1) * (S * d2 + 2 * mu4 * d1)) == 0)
    pr = slider_end_force_49(N, printed_bearings=True)
    print(f"  physical couples - (4.17)-(4.18) as printed, in P: {sp.factor(sp.simplify(p49 - pr))}")
    print("\nStep 2. Projected equations, N = 2 (R_m = 0):\n")
    for m, r in enumerate(modal_residuals(N), 1):
        print(f"  R_{m} = {sp.sstr(sp.collect(r, _states(N)[2]))}\n")
    print("Step 3. N = 1 against (4.21) printed and against the consistent reading of (4.20):\n")
    for other in ("printed", "consistent"):
        for mono, cg, co, same in compare_single_mode(other):
            if not same:
                print(f"  [{other:10s}] {mono:12s} galerkin: {sp.sstr(sp.simplify(cg))}")
                print(f"  {'':13s}{'':12s} {other}: {sp.sstr(sp.simplify(co))}")
    print("\nStep 4. Linear limit, forcing of mode n (right side of q_n'' + 2 mu2 n^4 q_n' + n^4 q_n):\n")
    for n, f in enumerate(linear_forcing(3), 1):
        print(f"  mode {n}: {sp.sstr(f)}")
    print("\nStep 5. Terms dropped with u = -(1/2) int_0^x v_z^2 (inextensible), N = 1:\n")
    ay, ax = dropped_u_terms(1)
    print(f"  a_y (phi'' u + 2 phi' u_t): {sp.sstr(ay[0])}")
    print(f"  P (rod axial inertia):      {sp.sstr(ax[0])}")
    for N in (1, 2):
        print(f"  Coriolis power, N = {N}: without u {sp.sstr(coriolis_power(N, False))}; "
              f"with u {sp.sstr(coriolis_power(N, True))}")


if __name__ == "__main__":
    main()
