"""Symbolic re-derivation of the chapter-4 secular conditions (requires sympy).

An independent multiple-scales expansion of eq. (4.21), written from the
model's own terms (both variants, as :mod:`cranksynth.rod.single_mode` has them), used to
check every coefficient of :mod:`cranksynth.rod.mms.coefficients` and to find the
printed ones that are wrong (docs/mms.md).  Not needed at run time; import it
only with sympy installed.

Method.  Time scales T_n = epsilon^n t; ``xi = epsilon^p xi_p``;
``mu2 = epsilon^q mu2_q``; mu3, mu4 = O(1).  The crank kinematics are exact
functions of theta = Omega T0 (``sin(phi) = -xi sin(theta)``), expanded in xi.
Every quantity is a sum of ``epsilon^e x^n y^m`` with x = exp(i T0),
y = exp(i Omega T0); D0 multiplies such a term by i (n + m Omega).  Order by
order, the non-secular part of the right-hand side is solved,
``w = R / (1 - (n + m Omega)^2)``; at the last order, the terms proportional to
x^1 and to the near-resonant monomials (y^3 for Omega ~ 1/3, x^-2 y for
Omega ~ 3, ...) form the secular condition.

Examples
--------
>>> from cranksynth.rod.mms import derivation            # doctest: +SKIP
>>> c = derivation.secular_coefficients("third", "printed")   # doctest: +SKIP
>>> c["F3"]                                            # doctest: +SKIP
"""

from __future__ import annotations

from collections import defaultdict
from functools import cache

RESONANCES = ("half", "parametric", "primary", "parametric_nonlinear", "third", "sub")


def _sp():
    import sympy

    return sympy


@cache
def symbols():
    sp = _sp()
    S, xi, mu2, mu3, mu4, Om = sp.symbols("S xi mu2 mu3 mu4 Omega", real=True)
    A, Ab, dA1, dAb1, dA2, dAb2 = sp.symbols("A Abar dA1 dAb1 dA2 dAb2")
    return dict(S=S, xi=xi, mu2=mu2, mu3=mu3, mu4=mu4, Om=Om, A=A, Ab=Ab, dA1=dA1, dAb1=dAb1,
                dA2=dA2, dAb2=dAb2)


class _TS(dict):
    """Truncated series {(e, n, m): coeff} of eps^e x^n y^m."""

    E = 3

    def _wrap(self, b):
        return b if isinstance(b, _TS) else _TS({(0, 0, 0): b})

    def __add__(self, b):
        r = _TS(self)
        for k, c in self._wrap(b).items():
            r[k] = r.get(k, 0) + c
        return r

    __radd__ = __add__

    def __neg__(self):
        return _TS({k: -c for k, c in self.items()})

    def __sub__(self, b):
        return self + (-self._wrap(b))

    def __rsub__(self, b):
        return (-self) + b

    def __mul__(self, b):
        if not isinstance(b, _TS):
            return _TS({k: c * b for k, c in self.items()})
        r = defaultdict(lambda: 0)
        for (e1, n1, m1), c1 in self.items():
            for (e2, n2, m2), c2 in b.items():
                if e1 + e2 <= _TS.E:
                    r[(e1 + e2, n1 + n2, m1 + m2)] += c1 * c2
        return _TS(r)

    __rmul__ = __mul__

    def __truediv__(self, b):
        return _TS({k: c / b for k, c in self.items()})

    def __pow__(self, k: int):
        r = _TS({(0, 0, 0): 1})
        for _ in range(k):
            r = r * self
        return r

    def D0(self):
        sp, s = _sp(), symbols()
        return _TS({(e, n, m): c * sp.I * (n + m * s["Om"]) for (e, n, m), c in self.items()})

    def slow(self, k: int):
        """eps^k D_k acting on the amplitudes A, conj(A) in the coefficients."""
        sp, s = _sp(), symbols()
        img = {s["A"]: s["dA1"] if k == 1 else s["dA2"], s["Ab"]: s["dAb1"] if k == 1 else s["dAb2"]}
        r = _TS()
        for (e, n, m), c in self.items():
            if e + k > _TS.E:
                continue
            dc = sum(sp.diff(c, a) * b for a, b in img.items())
            if dc != 0:
                r[(e + k, n, m)] = r.get((e + k, n, m), 0) + dc
        return r


def _kinematics(p: int):
    sp, s = _sp(), symbols()
    half = sp.Rational(1, 2)
    sn = _TS({(0, 0, 1): 1 / (2 * sp.I), (0, 0, -1): -1 / (2 * sp.I)})
    cs = _TS({(0, 0, 1): half, (0, 0, -1): half})
    X = _TS({(p, 0, 0): s["xi"]})
    z = X * sn                                    # = -sin(phi)
    z2 = z * z
    cosphi = 1 - z2 * half - z2 * z2 * sp.Rational(1, 8)
    sec = 1 + z2 * half + z2 * z2 * sp.Rational(3, 8)
    phi = -(z + z2 * z * sp.Rational(1, 6) + z2 * z2 * z * sp.Rational(3, 40))
    phid = phi.D0()
    return dict(s=sn, c=cs, X=X, T=-(z * sec), sec=sec, phid=phid, phidd=phid.D0(),
                sin_tmp=sn * cosphi + X * sn * cs, cos_tmp=cs * cosphi - X * sn * sn)


def _lhs(v, vd, vdd, p: int, q: int, variant: str):
    """Left side of (4.21) with xi = eps^p xi_p and mu2 = eps^q mu2_q."""
    sp, s = _sp(), symbols()
    pi, Om, S = sp.pi, s["Om"], s["S"]
    k = _kinematics(p)
    X, T, phid, phidd, c = k["X"], k["T"], k["phid"], k["phidd"], k["c"]
    M2 = _TS({(q, 0, 0): s["mu2"]})
    mu3, mu4 = s["mu3"], s["mu4"]
    m = 1 + pi * T * v + (S / 2) * pi**4 * v * v
    Q = (2 * M2 * vd + (2 / pi) * (phidd - 2 * X * Om**2 * k["sin_tmp"])
         + v * (1 + pi**2 * (S + sp.Rational(1, 3)) * phidd * T
                + (pi**2 / 3 + pi**2 * S - sp.Rational(5, 4)) * phid * phid
                + (sp.Rational(1, 2) + S) * pi**2 * Om**2 * X * c * k["sec"])
         + v * v * (pi * phidd + 2 * pi * Om**2 * X * T * k["cos_tmp"])
         + (pi**4 / 2) * S * v * vd * vd)
    if variant == "printed":
        Q = Q + (v * (2 * mu3 * pi**2 * (Om - 2 * phid) * T + 2 * mu4 * pi**2 * (phid - Om) * T)
                 + 2 * pi * phid * T * v * vd + (pi**2 / 2) * phidd * T * v**3
                 + (pi**2 * phid * T + mu4 * pi**4) * v * v * vd)
    else:
        Q = Q + (v * ((2 * mu3 / pi**2) * (Om - phid) * T + 2 * mu4 * pi**2 * (phid - Om) * T)
                 + 2 * pi * phid * v * vd + pi**2 * phidd * T * v**3
                 + (pi**2 * phid * T + mu4 * pi**4 / 2) * v * v * vd)
    return m * vdd + Q


def _derivs(v, d1: bool, d2: bool):
    vd = v.D0()
    if d1:
        vd = vd + v.slow(1)
    if d2:
        vd = vd + v.slow(2)
    vdd = vd.D0()
    if d1:
        vdd = vdd + vd.slow(1)
    if d2:
        vdd = vdd + vd.slow(2)
    return vd, vdd


def _collect(F, e: int, keys) -> dict:
    sp = _sp()
    out: dict = {}
    for (ee, n, m), c in F.items():
        if ee == e and (n, m) in keys:
            out[(n, m)] = out.get((n, m), 0) - c
    return {k: sp.expand(c) for k, c in out.items()}


#: resonance -> (center Omega, xi order p, mu2 order q, last order, particular at order 1,
#:               near-resonant monomials)
_SETUP = {
    "half": ("1/2", 1, 1, 2, True, [(1, 0), (0, 2)]),
    "parametric": ("2", 1, 1, 2, True, [(1, 0), (-1, 1)]),
    "primary": ("1", 3, 2, 3, False, [(1, 0), (0, 1)]),
    "parametric_nonlinear": ("2", 2, 2, 3, False, [(1, 0), (-1, 1)]),
    "third": ("1/3", 1, 2, 3, True, [(1, 0), (0, 3)]),
    "sub": ("3", 1, 2, 3, True, [(1, 0), (-2, 1)]),
}


def secular_terms(resonance: str, variant: str = "printed", at_resonance: bool = True) -> dict:
    """The secular condition of a resonance, term by term (sympy expressions).

    Returns a dict {(n, m): coefficient} of the monomials x^n y^m that are
    resonant with exp(i T0), at the last order of the expansion (epsilon^2 for
    "half"/"parametric", epsilon^3 otherwise).  ``at_resonance`` substitutes the
    resonance's Omega in the coefficients (consistent to leading order).
    """
    if resonance not in _SETUP:
        raise ValueError(f"resonance must be one of {RESONANCES}")
    sp, s = _sp(), symbols()
    center, p, q, E, particular, keys = _SETUP[resonance]
    _TS.E = E
    A, Ab, xi, Om, pi = s["A"], s["Ab"], s["xi"], s["Om"], sp.pi
    terms = {(1, 1, 0): A, (1, -1, 0): Ab}
    if particular:
        L = (2 / pi) * Om**2 / (1 - Om**2)                  # Lambda_4 / xi_1 (4.32)
        terms.update({(1, 0, 1): xi * L / (2 * sp.I), (1, 0, -1): -xi * L / (2 * sp.I)})
    v = _TS(terms)
    if E == 2:
        vd, vdd = _derivs(v, True, False)
        F = _lhs(v, vd, vdd, p, q, variant)
    else:
        vd, vdd = _derivs(v, False, False)
        F = _lhs(v, vd, vdd, p, q, variant)
        if particular:
            assert all(sp.simplify(c) == 0 for (e, _, _), c in F.items() if e == 1)
        R2 = {(n, m): -c for (e, n, m), c in F.items() if e == 2}
        w2 = {k: c / (1 - (k[0] + k[1] * Om) ** 2) for k, c in R2.items() if k not in ((1, 0), (-1, 0))}
        if any(sp.simplify(R2.get(k, 0)) != 0 for k in ((1, 0), (-1, 0))):
            raise AssertionError("unexpected secular term at order epsilon^2")
        v = v + _TS({(2, n, m): c for (n, m), c in w2.items()})
        vd, vdd = _derivs(v, False, True)
        F = _lhs(v, vd, vdd, p, q, variant)
    out = _collect(F, E, keys)
    if at_resonance:
        out = {k: sp.expand(c.subs(Om, sp.Rational(center))) for k, c in out.items()}
    return out


def secular_coefficients(resonance: str, variant: str = "printed") -> dict:
    """Named coefficients (per power of xi) of a resonance's secular condition.

    Keys: "cubic" (of A^2 conj(A)), "f7" (of xi^2 A, third/sub), "forcing"
    (of the near-resonant monomial per xi^k: F3 for "third", G of conj(A)^2 for
    "sub", Gamma for "half", the parametric coefficient of conj(A) for
    "parametric", the external forcing for "primary").
    """
    sp, s = _sp(), symbols()
    A, Ab, xi = s["A"], s["Ab"], s["xi"]
    t = secular_terms(resonance, variant)
    sec = sp.expand(t[(1, 0)])
    other = [k for k in t if k != (1, 0)][0]
    res = {"secular": sec, "near_resonant": t[other]}
    res["cubic"] = sec.coeff(A, 2).coeff(Ab, 1)
    lin = sec.coeff(A, 1).coeff(Ab, 0)
    for d in ("dA1", "dA2"):
        lin = lin.coeff(s[d], 0)
    res["f7"] = sp.expand(lin.coeff(xi, 2))
    f = sp.expand(t[other])
    if resonance == "sub":
        f = f.coeff(Ab, 2)
    if resonance == "parametric" or resonance == "parametric_nonlinear":
        f = f.coeff(Ab, 1)
    power = {"half": 2, "third": 3}.get(resonance, 1)
    res["forcing"] = sp.expand(f.coeff(xi, power))
    return res


def general_third_coefficients(variant: str = "printed") -> tuple:
    """f7(Omega) and f8(Omega) (mu = 0) as functions of Omega, beside (E.1) and (E.4).

    Returns (f7, f8, E1, E4): sympy expressions in S and Omega; ``f8`` is the
    imaginary part of the y^3 coefficient per xi^3 (the convention of (E.4)).
    """
    sp, s = _sp(), symbols()
    S, Om, pi = s["S"], s["Om"], sp.pi
    t = secular_terms("third", variant, at_resonance=False)
    zero = {s["mu2"]: 0, s["mu3"]: 0, s["mu4"]: 0}
    sec = sp.expand(t[(1, 0)])
    f7 = sec.coeff(s["A"], 1).coeff(s["Ab"], 0).coeff(s["dA2"], 0).subs(zero).coeff(s["xi"], 2)
    f8 = sp.expand(t[(0, 3)].subs(zero).coeff(s["xi"], 3) / sp.I)
    E1 = (5 * Om**2 / 8 + 6 * pi**2 * S * Om**4 / (1 - Om**2) ** 2 - 2 * Om**2 / (1 - Om**2)
          - 4 * Om**4 / (1 - Om**2) + pi**4 * Om**4 / (16 * (1 - (1 + Om) ** 2))
          + pi**4 * S * Om**4 / (4 * (1 - (1 + Om) ** 2)) + pi**4 * S**2 * Om**4 / (4 * (1 - (1 + Om) ** 2)))
    E4 = (-5 * Om**2 / (8 * pi) + pi * Om**4 / (4 * (1 - 4 * Om**2)) + pi * S * Om**4 / (2 * (1 - 4 * Om**2))
          + 9 * pi * S * Om**8 / (1 - Om**2) ** 3 - 5 * Om**6 / (2 * pi * (1 - Om**2) ** 2)
          - 5 * Om**4 / (16 * pi * (1 - Om**2)) + pi * Om**4 / (6 * (1 - Om**2))
          + pi * S * Om**4 / (2 * (1 - Om**2)) - pi**3 * Om**6 / (16 * (1 - 4 * Om**2) * (1 - Om**2))
          - pi**3 * S * Om**6 / (4 * (1 - 4 * Om**2) * (1 - Om**2))
          - pi**3 * S**2 * Om**6 / (4 * (1 - 4 * Om**2) * (1 - Om**2)))
    return f7, f8, E1, E4


# ---------------------------------------------------------------------------
# Second order at Omega ~ 2: perturbed Hill determinant
# ---------------------------------------------------------------------------


def pd_second_order(variant: str = "printed"):
    """O(xi^2) term of the transition curves, by a perturbed Hill determinant.

    The variational equation of (4.21) about the forced response
    ``v* = xi Lambda sin(theta)`` (its O(xi mu2) and O(xi^2) parts only enter at
    O(xi^3)) is expanded to O(xi^2); a period-doubled solution
    ``sum_k c_k exp(i k theta/2)``, k in {-3, -1, 1, 3}, exists where the Hill
    determinant vanishes.  With ``Omega = 2 + 2 (xi s1 + xi^2 s2)`` and
    ``mu2 = xi m`` the O(xi^2) part of the (Schur-reduced) determinant gives the
    first-order curve (4.46) and the O(xi^3) part gives s2 (linear in it).

    Returns
    -------
    c2, s2 : sympy expressions
        c2 = 0 is (4.46) in (s1, m); s2 in terms of s1, m, S, mu3, mu4.
    """
    sp = _sp()
    th, xi, Om, S, mu2, mu3, mu4 = sp.symbols("theta xi Omega S mu2 mu3 mu4", real=True)
    v, vd, vdd, Ls, y = sp.symbols("v vd vdd Lsym y")
    pi, I = sp.pi, sp.I
    phi = -sp.asin(xi * sp.sin(th))
    phid = Om * sp.diff(phi, th)
    phidd = Om * sp.diff(phid, th)
    T, sec = sp.tan(phi), 1 / sp.cos(phi)
    m = 1 + pi * T * v + (S / 2) * pi**4 * v**2
    q = (2 * mu2 * vd + (2 / pi) * (phidd - 2 * xi * Om**2 * sp.sin(th - phi))
         + v * (1 + pi**2 * (S + sp.Rational(1, 3)) * phidd * T
                + (pi**2 / 3 + pi**2 * S - sp.Rational(5, 4)) * phid**2
                + (sp.Rational(1, 2) + S) * pi**2 * xi * Om**2 * sp.cos(th) * sec)
         + v**2 * (pi * phidd + 2 * pi * xi * Om**2 * T * sp.cos(th - phi)) + (pi**4 / 2) * S * v * vd**2)
    if variant == "printed":
        q += (v * (2 * mu3 * pi**2 * (Om - 2 * phid) * T + 2 * mu4 * pi**2 * (phid - Om) * T)
              + 2 * pi * phid * T * v * vd + (pi**2 / 2) * phidd * T * v**3
              + (pi**2 * phid * T + mu4 * pi**4) * v**2 * vd)
    else:
        q += (v * ((2 * mu3 / pi**2) * (Om - phid) * T + 2 * mu4 * pi**2 * (phid - Om) * T)
              + 2 * pi * phid * v * vd + pi**2 * phidd * T * v**3
              + (pi**2 * phid * T + mu4 * pi**4 / 2) * v**2 * vd)
    F = m * vdd + q
    star = {v: xi * Ls * sp.sin(th), vd: xi * Ls * Om * sp.cos(th), vdd: -xi * Ls * Om**2 * sp.sin(th)}
    L = (2 / pi) * Om**2 / (1 - Om**2)
    coef = []
    for var in (vdd, vd, v):
        a = sp.expand(sp.series(sp.diff(F, var).subs(star), xi, 0, 3).removeO())
        a = sp.expand(a.subs({sp.sin(th): (y - 1 / y) / (2 * I), sp.cos(th): (y + 1 / y) / 2}))
        P = sp.Poly(sp.expand(a * y**8), y)
        coef.append({h: P.coeff_monomial(y ** (h + 8)).subs(Ls, L) for h in range(-4, 5)})
    A2, A1, A0 = coef
    e, s1, s2, mm = sp.symbols("epsilon s1 s2 m")
    sub = {Om: 2 + 2 * (e * s1 + e**2 * s2), mu2: e * mm, xi: e}

    def trunc(x, n):
        return sp.expand(sp.series(sp.expand(x).subs(sub), e, 0, n + 1).removeO())

    def H(j, k, n):
        if (j - k) % 2:
            return 0
        h = (j - k) // 2
        lam = I * k * Om / 2
        return trunc(A2.get(h, 0) * lam**2 + A1.get(h, 0) * lam + A0.get(h, 0), n)

    B = sp.Matrix(2, 2, lambda r, c: H([-1, 1][r], [-1, 1][c], 2))
    corr = sp.zeros(2, 2)
    for k3 in (-3, 3):
        Ekk = H(k3, k3, 0)
        for r, jj in enumerate((-1, 1)):
            for c, kk in enumerate((-1, 1)):
                corr[r, c] += trunc(H(jj, k3, 1) * H(k3, kk, 1) / Ekk, 2)
    det = sp.expand(trunc((B - corr).det(), 3))
    c2 = sp.factor(det.coeff(e, 2))
    (s2_sol,) = sp.solve(det.coeff(e, 3), s2)
    return c2, sp.expand(sp.simplify(s2_sol))
