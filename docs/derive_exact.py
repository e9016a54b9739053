"""Check the steps of the reduced exact rod (docs/exact.md, cranksynth.rod.exact) with sympy.

Run ``python3 docs/derive_exact.py``: each step prints what it checks and "ok" (an
AssertionError otherwise).  Dimensionless throughout (x in [0, 1], v, u over L, t in
1/omega_1t).

1. **Kinematics.**  The crank pin's velocity in frame components and the rigid-body
   acceleration field that the Lagrangian's potential term takes: a_x = alpha + beta x,
   a_y = gamma + phi'' x with alpha = -xi Omega^2 cos(Omega t - phi), beta = -phi'^2,
   gamma = -xi Omega^2 sin(Omega t - phi), from A' + omega x (omega x r) + omega' x r.
2. **Series of the exact strains** (inextensible rod, v_x = sin(theta)): the
   foreshortening density 1 - sqrt(1 - s^2), the squared curvature 1/(1 - s^2) factor and
   asin(s), to the orders the model keeps.
3. **Integration by parts** of the potential term: int_0^1 f(x) u(x) dx = -int_0^1 h(z) F(z) dz
   with u = -int_0^x h and F(z) = int_z^1 f, for f = alpha + beta x.
4. **Closed-form projections**: the Gram matrix of 1, x, sin(k pi x) and
   int x^p cos(k pi x), against sympy's integrals for k up to 6.
"""

from __future__ import annotations

import sympy as sp

t, x, z, xi, Om = sp.symbols("t x z xi Omega", real=True)
s = sp.symbols("s", real=True)


def kinematics() -> None:
    th = Om * t
    phi = -sp.asin(xi * sp.sin(th))
    phid = sp.diff(phi, t)
    # crank pin A = xi (cos th, sin th) in the guide frame, rotated into the rod frame by -phi
    A = sp.Matrix([xi * sp.cos(th), xi * sp.sin(th)])
    R = sp.Matrix([[sp.cos(phi), sp.sin(phi)], [-sp.sin(phi), sp.cos(phi)]])
    Vf = R * sp.diff(A, t)
    Ax, Ay = sp.simplify(Vf[0]), sp.simplify(Vf[1])
    assert sp.simplify(Ax - (-xi * Om * sp.sin(th - phi))) == 0
    assert sp.simplify(Ay - xi * Om * sp.cos(th - phi)) == 0
    # absolute acceleration of the rigid point at frame position (x, 0), frame components
    acc = R * sp.diff(A + R.T * sp.Matrix([x, 0]), t, 2)
    alpha = sp.diff(Ax, t) - phid * Ay
    gamma = sp.diff(Ay, t) + phid * Ax
    vals = {xi: sp.Rational(3, 10), Om: sp.Rational(17, 10), t: sp.Rational(2, 5), x: sp.Rational(3, 7)}
    for e in (acc[0] - (alpha - phid**2 * x), acc[1] - (gamma + sp.diff(phid, t) * x),
              alpha + xi * Om**2 * sp.cos(th - phi), gamma + xi * Om**2 * sp.sin(th - phi)):
        assert abs(float(e.subs(vals))) < 1e-13
    print("1. kinematics: V_A = xi Omega (-sin(th - phi), cos(th - phi)); a = (alpha + beta x, "
          "gamma + phi'' x): ok")


def series() -> None:
    assert sp.series(1 - sp.sqrt(1 - s**2), s, 0, 6).removeO() == s**2 / 2 + s**4 / 8
    assert sp.series(1 / (1 - s**2), s, 0, 6).removeO() == 1 + s**2 + s**4
    assert sp.series(sp.asin(s), s, 0, 5).removeO() == s + s**3 / 6
    print("2. series: 1 - sqrt(1 - v_x^2) = v_x^2/2 + v_x^4/8, theta_x^2 = v_xx^2 (1 + v_x^2 + v_x^4), "
          "asin v_x = v_x + v_x^3/6 (next terms O(v_x^6), O(v_x^6), O(v_x^5)): ok")


def by_parts() -> None:
    al, be = sp.symbols("alpha beta")
    # the identity holds for any integrable h; checked on a generic cubic
    c = sp.symbols("c0:4")
    hp = sum(ci * z**i for i, ci in enumerate(c))
    u = -sp.integrate(hp, (z, 0, x))
    lhs = sp.integrate((al + be * x) * u, (x, 0, 1))
    F = sp.integrate(al + be * x, (x, z, 1))
    rhs = -sp.integrate(hp * F, (z, 0, 1))
    assert sp.simplify(lhs - rhs) == 0
    assert sp.expand(F - (al * (1 - z) + be * (1 - z**2) / 2)) == 0
    print("3. int (alpha + beta x) u dx = -int h(z) (alpha (1 - z) + beta (1 - z^2)/2) dz: ok")


def projections() -> None:
    import pathlib
    import sys

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
    from cranksynth.rod import exact as E

    kmax = 6
    basis = [sp.Integer(1), x] + [sp.sin(k * sp.pi * x) for k in range(1, kmax + 1)]
    G = E.gram(kmax)
    for i, bi in enumerate(basis):
        for j, bj in enumerate(basis):
            assert abs(float(sp.integrate(bi * bj, (x, 0, 1))) - G[i, j]) < 1e-14
    for p in range(3):
        for k in range(kmax + 1):
            exact = float(sp.integrate(x**p * sp.cos(k * sp.pi * x), (x, 0, 1)))
            assert abs(exact - E.poly_cos(p, k)) < 1e-14
    print("4. Gram matrix of 1, x, sin(k pi x) and int x^p cos(k pi x), k <= 6: ok")


if __name__ == "__main__":
    kinematics()
    series()
    by_parts()
    projections()
