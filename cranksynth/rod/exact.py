"""The exact rod, reduced: N bending modes of the inextensible elastica behind the slider crank.

The eta -> 0 limit of the chapter-2 distributed rod (:mod:`cranksynth.rod.distributed`):
the planar elastica with the distributed rod's exact kinematics, pinned at the crank pin A
and at the slider pin B, whose pin stays on the slider guide.  This module writes its
Lagrangian in N bending coordinates q_n (v = sum_n q_n sin(n pi x) + w x, the w x part
keeping B on the guide) and returns its Euler-Lagrange equations: the Lagrangian is complete
to the fourth order in q (to the sixth in the terms that are not O(xi)), exact in xi, every
x integral a closed form (:func:`gram`, :func:`poly_cos`), so the graph has no quadrature loop.  The
output is the mid-span distance from the chord A-B, sum_n sin(n pi / 2) q_n.

Dimensionless as the rest of the toolkit: x in [0, 1] along the rod, v and u over L, t in
units of 1/omega_1t, energies over rho A L^3 omega_1t^2, in the frame that turns with the
rigid rod (origin A, x axis through the rigid-body position of B).

Derivation: docs/exact.md sections 1 (the fields, the Lagrangian and the output), 2 (the
closed forms and the equations term by term) and 3 (which terms, and their accuracy);
docs/derive_exact.py checks the projections with sympy.
"""

from __future__ import annotations

import math
from functools import cache

import casadi as ca
import numpy as np

from cranksynth._util.blas import single_threaded
from cranksynth.core._compile import compiled, start
from cranksynth.errors import ParameterError, check_int
from cranksynth.rod.slider import SliderForce

PI = math.pi

#: Names of the entries of the parameter vector (the rod's, omega last).
PARAMETERS = ("S", "xi", "mu2", "mu3", "mu4", "omega")

#: Most bending modes: mode n decays at mu2 n^4.  The stage block grows about as N^3
#: (21,746 instructions at N = 3, 245,940 at N = 8, docs/exact.md section 5), but gcc's time
#: at -O1 levels off with the size of the one function, so every N up to 8 compiles within
#: the compile timeout (docs/exact.md section 5 measures the compile times).
MAX_MODES = 8

def check_modes(modes: object) -> int:
    """``modes`` as an int in 1..:data:`MAX_MODES`, or ParameterError naming the field."""
    return check_int("modes", modes, 1, MAX_MODES)


# --------------------------------------------------------------------------
# Series arithmetic (lists of SX coefficients; None stands for an exact zero)
# --------------------------------------------------------------------------

def _add(out: list, i: int, value) -> None:
    out[i] = value if out[i] is None else out[i] + value


def _product(a: list, b: list, kmax: int, plus: float, odd: bool) -> list:
    """Coefficients k = 0..kmax of the product of two trigonometric series by the identity
    f(i) g(j) = (plus f'(i + j) + s f'(i - j))/2, with s = sign(i - j) when the result's
    functions are odd (sines), 1 when even; higher wavenumbers are dropped."""
    out = [None] * (kmax + 1)
    for i, ai in enumerate(a):
        if ai is None:
            continue
        for j, bj in enumerate(b):
            if bj is None:
                continue
            h = 0.5 * ai * bj
            if i + j <= kmax:
                _add(out, i + j, plus * h)
            d = i - j
            if abs(d) <= kmax and not (odd and d == 0):
                _add(out, abs(d), -h if odd and d < 0 else h)
    return out


def cos_product(a: list, b: list) -> list:
    """Coefficients of (sum_i a_i cos(i pi x)) (sum_j b_j cos(j pi x)) as a cosine series
    (cos(i) cos(j) = (cos(i + j) + cos(i - j))/2)."""
    return _product(a, b, len(a) + len(b) - 2, 1.0, False)


def sin_cos_product(a: list, b: list, kmax: int) -> list:
    """Coefficients k = 0..kmax of (sum_i a_i sin(i pi x)) (sum_j b_j cos(j pi x)) as a sine
    series (sin(i) cos(j) = (sin(i + j) + sin(i - j))/2); higher wavenumbers are dropped."""
    return _product(a, b, kmax, 1.0, True)


def sin_sin_product(a: list, b: list) -> list:
    """Coefficients of (sum_i a_i sin(i pi x)) (sum_j b_j sin(j pi x)) as a cosine series
    (sin(i) sin(j) = (cos(i - j) - cos(i + j))/2)."""
    return _product(a, b, len(a) + len(b) - 2, -1.0, False)


def _zero(c):
    return 0 if c is None else c


# --------------------------------------------------------------------------
# The basis of the fields: b_0 = 1, b_1 = x, b_{1+k} = sin(k pi x), k = 1..kmax
# --------------------------------------------------------------------------

def gram(kmax: int) -> np.ndarray:
    """The Gram matrix G_ij = int_0^1 b_i b_j dx of the basis 1, x, sin(k pi x) (k = 1..kmax),
    in closed form: int x^2 = 1/3, int sin(k pi x) = (1 - (-1)^k)/(k pi),
    int x sin(k pi x) = -(-1)^k/(k pi), int sin(j pi x) sin(k pi x) = delta_jk / 2."""
    K = kmax + 2
    G = np.zeros((K, K))
    G[0, 0], G[0, 1], G[1, 1] = 1.0, 0.5, 1.0 / 3.0
    k = np.arange(1, kmax + 1)
    alt = (-1.0) ** k
    G[0, 2:] = (1.0 - alt) / (k * PI)
    G[1, 2:] = -alt / (k * PI)
    G[2:, 2:] = 0.5 * np.eye(kmax)
    return G + np.triu(G, 1).T


def _integral_from_zero(c: list, K: int) -> list:
    """int_0^x sum_k c_k cos(k pi z) dz in the basis (length K): c_0 x + sum c_k sin(k pi x)/(k pi)."""
    out = [None] * K
    out[1] = c[0]
    for k in range(1, len(c)):
        if c[k] is not None:
            out[1 + k] = c[k] / (k * PI)
    return out


def _vec(c: list) -> ca.SX:
    return ca.vertcat(*[_zero(v) for v in c])


# --------------------------------------------------------------------------
# The Lagrangian
# --------------------------------------------------------------------------

#: The kinematic quantities the Lagrangian takes, in the order of the jet :func:`kinematics`
#: returns: tan(phi), 1/cos(phi) and phi' each with their first two time derivatives
#: (the momenta carry the first, their time derivatives the second), then the rigid-body
#: acceleration field a_x = alpha + beta x, a_y = gamma + phi'' x (beta = -phi'^2), the
#: slider's rigid-body velocity and acceleration Z', Z'', and the slider force P(Omega t)
#: (units rho A L^2 omega_1t^2, positive towards the crank; 0 without one).
JET = ("T", "T1", "T2", "sec", "sec1", "sec2", "phid", "phid1", "phid2", "alpha", "gamma", "Zd", "Zdd", "P")

#: The entries of :data:`JET` that enter the Lagrangian undifferentiated (through the
#: potential): no time derivative of theirs is in the jet.
_FREE = ("alpha", "gamma", "Zd", "Zdd", "P")

#: Positions of the chains (quantity, first derivative, second derivative) in :data:`JET`.
_CHAINS = ((0, 1, 2), (3, 4, 5), (6, 7, 8))


@cache
def _kinematics_function(force: SliderForce | None = None) -> ca.Function:
    """(t, xi, Omega, offset) -> the jet :data:`JET`, exact (sin(phi) = offset - xi sin(Omega t),
    eq. 4.11 with the pin offset of :mod:`cranksynth.rod.slider`), by CasADi's AD of the
    closed forms in a symbol of its own (so that the model's time may be any expression).
    The slider force's table is compiled into the function (one per table)."""
    ts, xi, om, e = ca.SX.sym("t"), ca.SX.sym("xi"), ca.SX.sym("om"), ca.SX.sym("offset")
    th = om * ts
    sn, cn = ca.sin(th), ca.cos(th)
    sphi = e - xi * sn
    cphi = ca.sqrt(1 - sphi * sphi)
    phid = ca.jacobian(-ca.asin(xi * sn - e), ts)

    def d(expr):
        return ca.jacobian(expr, ts)

    T, sec = sphi / cphi, 1 / cphi
    # the crank pin's velocity xi Omega (-sin theta, cos theta) in the frame turned by phi
    Ax, Ay = -xi * om * (sn * cphi - cn * sphi), xi * om * (cn * cphi + sn * sphi)
    Zd = d(xi * cn + cphi)
    P = ca.SX(0) if force is None else force.expression(th)
    out = [T, d(T), d(d(T)), sec, d(sec), d(d(sec)), phid, d(phid), d(d(phid)),
           d(Ax) - phid * Ay, d(Ay) + phid * Ax, Zd, d(Zd), P]
    return ca.Function("exact_rod_kinematics", [ts, xi, om, e], [ca.vertcat(*out)])


def kinematics(t, xi, om, offset=0.0, force: SliderForce | None = None):
    """The jet :data:`JET` at time t (SX or float) for the length ratio xi, speed om, pin
    offset e/L (|offset| < 1 - xi, :func:`~cranksynth.rod.slider.check_offset`) and slider
    force table (dimensionless, :class:`~cranksynth.rod.slider.SliderForce`; None: no force)."""
    return _kinematics_function(force)(t, xi, om, offset)


def poly_cos(power: int, k: int) -> float:
    """int_0^1 x^power cos(k pi x) dx, power 0..2, k >= 0 (closed form)."""
    if k == 0:
        return 1.0 / (power + 1)
    a, sign = k * PI, (-1.0) ** k
    return (0.0, (sign - 1.0) / a**2, 2.0 * sign / a**2)[power]


def _poly_cos_vector(power: int, kmax: int) -> np.ndarray:
    """int_0^1 x^power cos(k pi x) dx for k = 0..kmax."""
    return np.array([poly_cos(power, k) for k in range(kmax + 1)])


def _fields(jet: ca.SX, q: ca.SX, p: dict, modes: int) -> dict:
    """The position-like quantities of the Lagrangian, functions of (jet, q) only.

    The Lagrangian of :func:`energies` is built from their rates (:func:`_rate`) and
    the equations of :func:`equations_function` from their Jacobians in q and their
    second rates: both read them from here, so that they are one Lagrangian.  Keys:
    the series ``c2`` (v_x0^2) and ``c4`` (v_x0^4); ``delta``, ``w``, ``w2`` (w to
    O(q^3)), ``D``; ``cq`` = int x v0; ``U`` (u2 over the basis x, sin(k pi x),
    k = 1..2N), ``U4`` (u4 over x, sin(k pi x), k = 1..4N + 2), ``xU`` (int x b_j),
    ``G`` and ``G4`` (Gram blocks); ``th_x`` (theta_x to O(q^3), modes 1..N),
    ``theta0``, ``theta1``; the potential part ``V`` of L (the rigid-body field's
    potential and the phi'^2 terms, minus the strain energy) and the strain energy.
    """
    N = check_modes(modes)
    S = p["S"]
    k = {name: jet[i] for i, name in enumerate(JET)}
    T_, phid, phidd = k["T"], k["phid"], k["phid1"]
    n = np.arange(1, N + 1)
    npi = n * PI
    s = (1.0 - (-1.0) ** n) / npi                   # int sin(n pi x)
    c = -((-1.0) ** n) / npi                        # int x sin(n pi x)
    # v_x of the sine part as a cosine series, its square (wavenumbers 0..2N)
    a = [None] + [float(npi[i]) * q[i] for i in range(N)]
    c2 = cos_product(a, a)
    c2v = ca.vertcat(*[_zero(v) for v in c2])
    d2 = 0.5 * c2[0]                                # (1/2) int v_x0^2
    # foreshortening to O(q^4): delta = (1/2)(int v_x0^2 + w^2) + (1/8) int v_x0^4, w = T delta
    c4 = cos_product(c2, c2)                        # v_x0^4, wavenumbers 0..4N
    d4 = c4[0] / 8
    delta = d2 + d4 + 0.5 * (T_ * d2) ** 2
    w, w2 = T_ * delta, T_ * d2                     # v(1), and to O(q^3)
    D = -delta * k["sec"]                           # the slider's elastic displacement
    # the rigid-body acceleration field a_x = alpha + beta x, a_y = gamma + phi'' x
    alpha, beta, gamma = k["alpha"], -phid**2, k["gamma"]
    # int u and int x u with u = -int_0^x h, h = v_x^2/2 + v_x^4/8 (v_x = v_x0 + w):
    # int f u dx = -int h(z) F(z) dz, F(z) = int_z^1 f; here F = alpha (1 - z) + beta (1 - z^2)/2
    Pw = (alpha + beta / 2, -alpha, -beta / 2)      # F(z) as a quadratic in z
    i2 = sum(Pw[pw] * ca.dot(c2v, ca.DM(_poly_cos_vector(pw, 2 * N))) for pw in range(3))  # int v_x0^2 F
    c4v = _vec(c4)
    i4 = sum(Pw[pw] * ca.dot(c4v, ca.DM(_poly_cos_vector(pw, 4 * N))) for pw in range(3))  # int v_x0^4 F
    # int v_x0 F = sum n pi q_n int cos(n pi z) F(z)
    i1 = sum(Pw[pw] * ca.dot(ca.DM([npi[i] * poly_cos(pw, int(n[i])) for i in range(N)]), q)
             for pw in range(3))
    i0 = alpha / 2 + beta / 3                       # int F
    int_hF = 0.5 * i2 + w * i1 + 0.5 * w * w * i0 + i4 / 8
    cq = ca.dot(ca.DM(c), q)
    # the slider's rigid-body inertia force S Z'' and the slider force P both do work on D
    L_lin = (int_hF - gamma * (ca.dot(ca.DM(s), q) + w / 2) - phidd * (cq + w / 3)
             - (S * k["Zdd"] + k["P"]) * D)
    # u2 = -(1/2) int_0^x v_x0^2 over the basis x, sin(k pi x) (k = 1..2N), u3 = -w v0,
    # v = v0 + w x; u4 = -(1/8) int_0^x v_x0^4 (the rod's axial inertia on the exact
    # foreshortening)
    U = ca.vertcat(-0.5 * c2[0], *[-0.5 * _zero(c2[kk]) / (kk * PI) for kk in range(1, 2 * N + 1)])
    U4 = _vec([-0.125 * _zero(v) for v in _integral_from_zero(c4, 4 * N + 2)[1:]])
    G4 = gram(4 * N)[1:, 1:]                        # over x, sin(k pi x), k = 1..4N
    G = ca.sparsify(ca.DM(G4[:2 * N + 1, :2 * N + 1]))
    xU = ca.DM(G4[0, :2 * N + 1])                   # int x b_j
    qq = ca.dot(q, q)
    V_phi = 0.5 * phid**2 * (0.5 * qq + 2 * w2 * cq + w2**2 / 3 + ca.dot(U, ca.mtimes(G, U)))
    # strain energy: theta_x^2 = v_xx^2 / (1 - v_x^2) = v_xx^2 (1 + v_x^2 + v_x^4) + O(q^8);
    # g = v_xx v_x = (1/2)(v_x0^2)_x is a sine series
    n4 = ca.DM(npi**4)
    kk = np.arange(1, 2 * N + 1) * PI
    g = [None] + [None if c2[1 + j] is None else -0.5 * float(kk[j]) * c2[1 + j] for j in range(2 * N)]
    g2 = sin_sin_product(g, g)                      # v_xx^2 v_x^2, a cosine series
    Uel = (0.5 / PI**4) * (0.5 * ca.dot(n4, q * q) + g2[0] + g2[0] * c2[0]
                           + 0.5 * sum(_zero(g2[j]) * _zero(c2[j]) for j in range(1, 2 * N + 1)))
    # damping: theta_x = v_xx (1 + v_x^2 / 2) + O(q^5) as a sine series (modes 1..N suffice
    # to O(q^4) in R, the sines being orthogonal)
    b = [None] + [-float(npi[i] ** 2) * q[i] for i in range(N)]
    prod = sin_cos_product(b, c2, N)
    th_x = ca.vertcat(*[b[j] + 0.5 * _zero(prod[j]) for j in range(1, N + 1)])
    alt = (-1.0) ** n
    vx0 = ca.dot(ca.DM(npi), q) + w
    vx1 = ca.dot(ca.DM(npi * alt), q) + w
    theta0, theta1 = vx0 + vx0**3 / 6, vx1 + vx1**3 / 6            # asin(v_x) at the pins
    return {"c2": c2, "c4": c4, "delta": delta, "w": w, "w2": w2, "D": D, "cq": cq, "qq": qq,
            "U": U, "U4": U4, "xU": xU, "G": G, "G4": ca.sparsify(ca.DM(G4[:2 * N + 1, :])),
            "th_x": th_x, "theta0": theta0, "theta1": theta1, "V": V_phi + L_lin - Uel, "strain": Uel}


def _dissipations(f: dict, jet: ca.SX, p: dict) -> tuple[tuple, ...]:
    """The terms (c, o, s) of the Rayleigh function R = sum (c/2) |o + s'|^2 of the module
    docstring, s(jet, q) a field of :func:`_fields`, o a rate of the jet: the section's
    curvature rate (Kelvin-Voigt), the pins' relative rotation rates (bearings), the
    slider's velocity (Z' + D')."""
    mu2, mu3, mu4, om = p["mu2"], p["mu3"], p["mu4"], p["omega"]
    phid, Zd = jet[JET.index("phid")], jet[JET.index("Zd")]
    return ((mu2 / PI**4, 0.0, f["th_x"]),
            (2 * mu3 / PI**4, phid - om, f["theta0"]),        # (Omega - phi' - theta_t(0))^2
            (2 * mu3 / PI**4, phid, f["theta1"]),
            (2 * mu4, Zd, f["D"]))


def _rayleigh(f: dict, jet: ca.SX, q: ca.SX, qd: ca.SX, p: dict) -> ca.SX:
    """The Rayleigh function R of the module docstring from the fields of :func:`_fields`."""
    return sum(0.5 * c * ca.sumsqr(o + _rate(s, jet, q, qd)) for c, o, s in _dissipations(f, jet, p))


def energies(jet: ca.SX, q: ca.SX, qd: ca.SX, p: dict, modes: int) -> dict:
    """The Lagrangian L = T - U and the Rayleigh function R of the module docstring (SX).

    T is the kinetic energy up to total time derivatives (which leave the equations
    unchanged): its part linear in the elastic fields is written as the potential of the
    rigid-body acceleration field, -int (a_x u + a_y v) dx - S Z'' D, so that the
    fourth-order parts of u and D enter through two scalar integrals only.  Returns a dict
    with ``L``, ``R`` and the fields' scalars ``delta`` (foreshortening), ``w`` (v(1)),
    ``D`` (the slider's elastic displacement along the guide), ``theta0``, ``theta1`` (the
    end rotations).  ``jet`` is a symbol of the entries :data:`JET`: time derivatives are
    taken by AD along (the jet's own derivative, q') (:func:`rate`).
    """
    N = check_modes(modes)
    f = _fields(jet, q, p, N)
    phid = jet[JET.index("phid")]

    def rate(e):
        return _rate(e, jet, q, qd)

    U, G, w2, cq = f["U"], f["G"], f["w2"], f["cq"]
    Ut, U4t, w2d = rate(U), rate(f["U4"]), rate(w2)
    cqd = rate(cq)
    int_u2_v0t = U[0] * cqd + 0.5 * ca.dot(U[1:N + 1], qd)
    int_u2t_v0 = Ut[0] * cq + 0.5 * ca.dot(Ut[1:N + 1], q)
    int_xu2, int_xu2t = ca.dot(f["xU"], U), ca.dot(f["xU"], Ut)
    Q = (0.25 * ca.dot(qd, qd) + w2d * cqd + w2d**2 / 6                      # (1/2) int v_t^2
         + phid * (int_u2_v0t - int_u2t_v0 + 0.5 * w2d * f["qq"] + w2d * int_xu2 - w2 * int_xu2t)
         + 0.5 * ca.dot(Ut, ca.mtimes(G, Ut))
         + ca.dot(Ut, ca.mtimes(f["G4"], U4t))                               # int u2_t u4_t
         + 0.5 * p["S"] * rate(f["D"]) ** 2)
    return {"L": Q + f["V"], "R": _rayleigh(f, jet, q, qd, p), "strain": f["strain"],
            "delta": f["delta"], "w": f["w"], "D": f["D"], "theta0": f["theta0"], "theta1": f["theta1"]}


def _rate(e: ca.SX, jet: ca.SX, q: ca.SX, qd: ca.SX) -> ca.SX:
    """The time derivative of an expression of (jet, q) along (jet', q'): each chain of
    :data:`JET` shifts by one derivative; the quantities without a chain must not occur
    in what is differentiated (the rigid-body field enters the potential only)."""
    shift = [0] * len(JET)
    for chain in _CHAINS:
        for lo, hi in zip(chain[:-1], chain[1:], strict=True):
            shift[lo] = jet[hi]
    free = [jet[c[-1]] for c in _CHAINS] + [jet[JET.index(k)] for k in _FREE]
    if any(ca.depends_on(e, f) for f in free):
        raise RuntimeError("an expression differentiated in time depends on the top of a jet chain")
    return ca.jtimes(e, ca.vertcat(jet, q), ca.vertcat(*shift, qd))


class _Terms:
    """The Euler-Lagrange terms of a Lagrangian written as products of rates of
    position-like quantities r(jet, q) (:func:`_fields`), assembled into ``M q'' = F``.

    With J = dr/dq and r'' = J q'' + r''_0 (r''_0: the second rate at q'' = 0, the jet
    shifted twice), a term (1/2) r'^T W r' (W constant) contributes J^T W J to M and
    -J^T W r''_0 to F; a term r1'^T W r2' its two cross products; a gyroscopic term
    s(jet, q)^T r' contributes -(J^T s' - (ds/dq)^T r') to F (no mass: d/dt dr'/dq' =
    dr'/dq); a potential V(jet, q) its gradient.  Each is a product of the fields' series,
    so the graph is the size of the products, not of the Lagrangian's derivatives.
    """

    def __init__(self, jet: ca.SX, q: ca.SX, qd: ca.SX) -> None:
        self.jet, self.q, self.qd = jet, q, qd
        N = q.numel()
        self.M = ca.SX.zeros(N, N)
        self.F = ca.SX.zeros(N, 1)

    def rate(self, e: ca.SX) -> ca.SX:
        return _rate(e, self.jet, self.q, self.qd)

    def parts(self, r) -> tuple[ca.SX, ca.SX]:
        """(J, r''_0) of a column r(jet, q), or r itself when it is that pair already."""
        if isinstance(r, tuple):
            return r
        return ca.jacobian(r, self.q), self.rate(self.rate(r))

    def square(self, r, W) -> None:
        """(1/2) r'^T W r', W symmetric constant (a matrix, or a scalar for a scalar r)."""
        J, a0 = self.parts(r)
        WJ = ca.mtimes(W, J)
        self.M += ca.mtimes(J.T, WJ)
        self.F -= ca.mtimes(WJ.T, a0)

    def cross(self, r1, r2, W) -> None:
        """r1'^T W r2', W constant."""
        J1, a1 = self.parts(r1)
        J2, a2 = self.parts(r2)
        WJ2 = ca.mtimes(W, J2)
        JW1J2 = ca.mtimes(J1.T, WJ2)
        self.M += JW1J2 + JW1J2.T
        self.F -= ca.mtimes(J1.T, ca.mtimes(W, a2)) + ca.mtimes(WJ2.T, a1)

    def gyroscopic(self, s: ca.SX, r: ca.SX) -> None:
        """s^T r' with s(jet, q) a column of r's size."""
        J = ca.jacobian(r, self.q)
        self.F -= ca.mtimes(J.T, self.rate(s)) - ca.mtimes(ca.jacobian(s, self.q).T, self.rate(r))

    def potential(self, V: ca.SX) -> None:
        self.F += ca.gradient(V, self.q)

    def dissipation(self, c, o, s: ca.SX) -> None:
        """A Rayleigh term (c/2) |o + s'|^2, s(jet, q), o free of q and q': its force
        -dR/dq' = -c J^T (o + s') (s' = J q' + the jet's part), written with J = ds/dq
        rather than by AD of R (whose q' gradient, differentiated again for the stage
        block's Jacobian, is the larger graph)."""
        self.F -= c * ca.mtimes(ca.jacobian(s, self.q).T, o + self.rate(s))


def _u4_parts(q: ca.SX, qd: ca.SX, c2: list) -> tuple[ca.SX, ca.SX]:
    """(J, r''_0) of U4 = -(1/8) int_0^x v_x0^4 (over x, sin(k pi x), k = 1..4N) by the
    series' own product rule, not AD: with a = v_x0 (a_n = n pi q_n), c2 = a a, c4 = c2 c2,
    dc4/dq_m = 4 m pi (c2 a) cos(m pi x) (one series h = v_x0^3, shifted by m: O(N) per
    column instead of a pass through the product c2 c2), and at q'' = 0
    c4'' = 2 (c2 c2'' + c2' c2'), c2' = 2 a a', c2'' = 2 a' a'."""
    N = q.numel()
    npi = [(n + 1) * PI for n in range(N)]
    a = [None] + [npi[i] * q[i] for i in range(N)]
    ad = [None] + [npi[i] * qd[i] for i in range(N)]
    h = cos_product(c2, a)
    K = 4 * N + 1                                   # x, sin(k pi x), k = 1..4N

    def integral(c: list) -> ca.SX:
        # -(1/8) int_0^x sum c_k cos(k pi z) dz over the basis: c_0 x + c_k sin(k pi x)/(k pi)
        out = [None] * K
        out[0] = c[0]
        for k in range(1, min(len(c), K)):
            if c[k] is not None:
                out[k] = c[k] / (k * PI)
        return -0.125 * _vec(out)

    cols = [integral([None if v is None else 4 * npi[m] * v
                      for v in cos_product(h, [None] * (m + 1) + [1.0])]) for m in range(N)]
    c2d = [None if v is None else 2 * v for v in cos_product(a, ad)]
    c2dd = [None if v is None else 2 * v for v in cos_product(ad, ad)]
    c4dd = [None if x is None and y is None else 2 * (_zero(x) + _zero(y))
            for x, y in zip(cos_product(c2, c2dd), cos_product(c2d, c2d), strict=True)]
    return ca.horzcat(*cols), integral(c4dd)


@cache
def equations_function(modes: int) -> ca.Function:
    """The Euler-Lagrange equations as ``(jet, q, q', p) -> (M, F)`` with ``M q'' = F``.

    The equations of the Lagrangian :func:`energies` (M = d^2 L / dq'^2, symmetric,
    I/2 + O(q); F = dL/dq - d/dt(dL/dq') + M q'' - dR/dq'), written term by term from the
    fields' series (:class:`_Terms`) instead of by differentiating L: the same equations
    to rounding (tests/test_exact.py against :func:`_lagrangian_equations_function`).
    ``jet`` holds the kinematics :data:`JET` (:func:`kinematics`).  Built once per N
    (cached in the process).
    """
    N = check_modes(modes)
    jet, q, qd = ca.SX.sym("jet", len(JET)), ca.SX.sym("q", N), ca.SX.sym("qd", N)
    pv = ca.SX.sym("p", len(PARAMETERS))
    p = {k: pv[i] for i, k in enumerate(PARAMETERS)}
    f = _fields(jet, q, p, N)
    phid = jet[JET.index("phid")]
    U, w2, cq = f["U"], f["w2"], f["cq"]
    e = _Terms(jet, q, qd)
    # (1/2) int v_t^2 = (1/4) q'.q' + w2' cq' + w2'^2 / 6
    e.M += 0.5 * ca.SX.eye(N)
    e.cross(w2, cq, 1.0)
    e.square(w2, 1.0 / 3.0)
    # the gyroscopic terms phi' (int u2 v0_t - int u2_t v0 + w2' ((1/2) q.q + int x u2) - w2 int x u2_t)
    e.gyroscopic(phid * U[0], cq)
    e.gyroscopic(0.5 * phid * U[1:N + 1], q)
    e.gyroscopic(-phid * ca.vertcat(cq, 0.5 * q, ca.SX.zeros(N, 1)) - phid * w2 * f["xU"], U)
    e.gyroscopic(phid * (0.5 * f["qq"] + ca.dot(f["xU"], U)), w2)
    # (1/2) int u2_t^2, int u2_t u4_t, the slider's (S/2) D'^2
    e.square(U, f["G"])
    e.cross(U, _u4_parts(q, qd, f["c2"]), f["G4"])
    e.square(f["D"], p["S"])
    e.potential(f["V"])
    for c, o, s in _dissipations(f, jet, p):
        e.dissipation(c, o, s)
    return ca.Function(f"exact_rod_{N}", [jet, q, qd, pv], [e.M, e.F], ["jet", "q", "qd", "p"], ["M", "F"])


@cache
def _lagrangian_equations_function(modes: int) -> ca.Function:
    """The Euler-Lagrange equations as ``(jet, q, q', p) -> (M, F)`` by CasADi's AD of the
    Lagrangian :func:`energies`: the reference of :func:`equations_function` (the same
    equations, tests/test_exact.py), too big a graph to compile for N > 1.

    M = d^2 L / dq'^2 (symmetric, I/2 + O(q)); F = dL/dq - d/dt(dL/dq') + M q'' (its part
    without q'') - dR/dq'.  ``jet`` holds the kinematics :data:`JET` (:func:`kinematics`).
    Built once per N (cached in the process).
    """
    N = check_modes(modes)
    jet, q, qd = ca.SX.sym("jet", len(JET)), ca.SX.sym("q", N), ca.SX.sym("qd", N)
    pv = ca.SX.sym("p", len(PARAMETERS))
    p = {k: pv[i] for i, k in enumerate(PARAMETERS)}
    e = energies(jet, q, qd, p, N)
    L = e["L"]
    mom = ca.gradient(L, qd)
    M = ca.jacobian(mom, qd)
    F = ca.gradient(L, q) - _rate(mom, jet, q, qd) - ca.gradient(e["R"], qd)
    return ca.Function(f"exact_rod_lagrangian_{N}", [jet, q, qd, pv], [M, F],
                       ["jet", "q", "qd", "p"], ["M", "F"])


def rhs(t: ca.SX, x: ca.SX, p: ca.SX, modes: int, offset: float = 0.0,
        force: SliderForce | None = None) -> ca.SX:
    """First-order form ``x' = f(t, x, p)``, ``x = (q_1..q_N, q_1'..q_N')``.

    Parameters
    ----------
    t : casadi.SX
        Dimensionless time (any SX expression).
    x : casadi.SX
        State column of 2 N entries: the modal amplitudes q_n [units of L] and their rates.
    p : casadi.SX
        Parameter column in the order of :data:`PARAMETERS` (S >= 0, 0 < xi < 1, mu2, mu3,
        mu4 >= 0, omega > 0; not range-checked here, they may be symbols).
    modes : int
        N, 1..8.
    offset : float, default 0
        The pin offset e/L, |offset| < 1 - xi (:mod:`cranksynth.rod.slider`; not checked here).
    force : SliderForce, optional
        The slider force in units of rho A L^2 omega_1t^2 (positive towards the crank): its
        virtual work -P dD on the slider's elastic displacement D (:data:`JET`'s ``P``).

    Returns
    -------
    casadi.SX, (2 N, 1)
        q'' = M^-1 F by CasADi's symbolic LU: M stays within O(q) of I/2, so the pivots
        frozen at the symbolic stage are the identity's.

    Examples
    --------
    >>> import casadi as ca
    >>> from cranksynth.rod.exact import rhs
    >>> rhs(ca.SX.sym("t"), ca.SX.sym("x", 4), ca.SX.sym("p", 6), 2).shape
    (4, 1)
    """
    N = check_modes(modes)
    if x.numel() != 2 * N:
        raise ParameterError("x", f"SX of {x.numel()} entries", f"a column of {2 * N}")
    q, qd = x[:N], x[N:]
    M, F = equations_function(N)(kinematics(t, p[1], p[5], offset, force), q, qd, p)
    return ca.vertcat(qd, ca.solve(M, F))


def stage_block_function(modes: int, columns: tuple[int, ...] | None = None,
                         name: str | None = None, offset: float = 0.0,
                         force: SliderForce | None = None) -> ca.Function:
    """(t, x, p) -> [f | df/dx | df/dp[:, columns] | df/dt]^T ((2 + n + nc) x n), an SX Function.

    The stage evaluation of the model contract (:class:`~cranksynth.core.model.Model`):
    the collocation compiles it once per N and evaluates it stage point by stage point,
    instead of inlining the right-hand side and its Jacobian at every stage of an interval
    function.  ``columns``: the parameters whose derivatives are computed (None: all);
    ``offset``, ``force``: the mechanism's pin offset and slider force (:func:`rhs`).
    """
    N = check_modes(modes)
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2 * N), ca.SX.sym("p", len(PARAMETERS))
    f = rhs(t, x, p, N, offset, force)
    pc = p if columns is None else ca.vertcat(*[p[c] for c in columns])
    block = ca.densify(ca.horzcat(f, ca.jacobian(f, x), ca.jacobian(f, pc), ca.jacobian(f, t)))
    # the Jacobians repeat subexpressions AD does not share (a quarter of the graph)
    block = ca.cse(block)
    return ca.Function(name or f"stage_exact_rod_{N}", [t, x, p], [block.T], ["t", "x", "p"], ["block"])


def stage_second_function(modes: int, name: str | None = None, offset: float = 0.0,
                          force: SliderForce | None = None) -> ca.Function:
    """(t, x, p, W) -> [psi | dpsi/dx | dpsi/dp | dpsi/dt] ((2 + n + np) x 1), an SX Function,
    with ``psi = W : df/dx`` (W n x n): the stage second derivatives of
    :mod:`cranksynth.core.sensitivity`, from the SX right-hand side's Jacobian and its gradient.

    The generic form (``sensitivity.stage_second_function``) takes the reverse derivative of
    the compiled stage block's MX call; this graph, common subexpressions eliminated, has
    less C, compiles at -O0 in a fraction of the generic graph's -O1 time and still runs
    faster a stage point (docs/exact.md section 2 measures both).  ``offset``, ``force``:
    as for :func:`rhs`.
    """
    N = check_modes(modes)
    n = 2 * N
    t, x, p, W = ca.SX.sym("t"), ca.SX.sym("x", n), ca.SX.sym("p", len(PARAMETERS)), ca.SX.sym("W", n, n)
    psi = ca.sum1(ca.sum2(W * ca.jacobian(rhs(t, x, p, N, offset, force), x)))
    out = ca.densify(ca.vertcat(psi, ca.gradient(psi, x), ca.gradient(psi, p), ca.gradient(psi, t)))
    return ca.Function(name or f"second_exact_rod_{N}", [t, x, p, W], [ca.cse(out)], ["t", "x", "p", "W"],
                       ["second"])


# --------------------------------------------------------------------------
# The axial force: the multiplier of the inextensibility constraint
# --------------------------------------------------------------------------

# one function per model (modes, offset, slider force), compiled once: the positions are not
# part of the graph, so a tolerance study asking at each orbit's own peak position compiles
# nothing per sample
@cache
def axial_terms_function(modes: int, offset: float = 0.0, force: SliderForce | None = None) -> ca.Function:
    """(t, q, q', q'', p) -> the position-independent terms of the axial force (one time; map
    it over times), natively compiled (:func:`cranksynth.core._compile.compiled`) once per model:
    ``(n1x, n1y, alpha, gamma, phi'^2, phi'', w, a_x (4N+1), a_y (4N+1))``, the pin force
    n(1) in frame components, the kinematics and the acceleration series whose integrals from
    x to 1 :func:`axial_force_at` takes in closed form at any x in [0, 1].

    The axial force is the inextensible rod's force along its tangent, in units of
    rho A L^2 omega_1t^2, tension positive, from the balance of momentum of the rod between x
    and the slider pin B; a_x and a_y are the series coefficients (over x, sin(k pi x),
    k <= 4 N) of the absolute acceleration's parts beyond alpha - phi'^2 z and
    gamma + phi'' z.  Derivation: docs/exact.md section 6 (Axial force).

    Parameters
    ----------
    modes : int
        N, 1..:data:`MAX_MODES` (a ParameterError names ``modes`` outside).
    offset, force : float, SliderForce or None
        The mechanism's pin offset and slider force, as for :func:`rhs`.
    """
    return compiled(axial_terms_graph(modes, offset, force))


@cache
def axial_terms_graph(modes: int, offset: float = 0.0, force: SliderForce | None = None) -> ca.Function:
    """The SX Function :func:`axial_terms_function` compiles (one per model): a background
    start of its compile (:func:`start_axial_kernel`) and the compiled function share it."""
    N = check_modes(modes)
    t, q, qd, qdd = ca.SX.sym("t"), ca.SX.sym("q", N), ca.SX.sym("qd", N), ca.SX.sym("qdd", N)
    pv = ca.SX.sym("p", len(PARAMETERS))
    p = {k: pv[i] for i, k in enumerate(PARAMETERS)}
    jet = ca.SX.sym("jet", len(JET))
    k = {name: jet[i] for i, name in enumerate(JET)}
    f = _fields(jet, q, p, N)
    shift = [0] * len(JET)
    for chain in _CHAINS:
        for lo, hi in zip(chain[:-1], chain[1:], strict=True):
            shift[lo] = jet[hi]

    def rate(e):
        return _rate(e, jet, q, qd)

    def rate2(e):
        # the second rate: the first's derivative along (jet', q', q'')
        return ca.jtimes(rate(e), ca.vertcat(jet, q, qd), ca.vertcat(*shift, qd, qdd))

    phid, phidd, alpha, gamma = k["phid"], k["phid1"], k["alpha"], k["gamma"]
    S, mu3, mu4, om = p["S"], p["mu3"], p["mu4"], p["omega"]
    w, delta, D = f["w"], f["delta"], f["D"]
    # u and v over one basis x, sin(k pi x), k = 1..4N: u = u2 + u3 + u4 with u3 = -w v0 - w^2 x / 2
    # (the cross and square terms of (v_x0 + w)^2 / 2), v = w x + v0
    nb = 4 * N + 1
    u = f["U4"] + ca.vertcat(f["U"], ca.SX.zeros(nb - 2 * N - 1, 1))
    u = u + ca.vertcat(-w * w / 2, -w * q, ca.SX.zeros(nb - N - 1, 1))
    v = ca.vertcat(w, q, ca.SX.zeros(nb - N - 1, 1))
    ut, utt, vt, vtt = rate(u), rate2(u), rate(v), rate2(v)
    G = ca.sparsify(ca.DM(gram(4 * N)[1:, 1:]))                                # int b_i b_j
    int_b = ca.DM(gram(4 * N)[0, 1:])                                          # int b_j
    int_zb = ca.DM(gram(4 * N)[1, 1:])                                         # int x b_j

    def inner(a, b):
        return ca.dot(a, ca.mtimes(G, b))

    # the balance of moments about A: int (z + u, v) x a dz, term by term (the phi'^2 (z + u) v
    # terms of (z + u) a_y and v a_x cancel)
    MA = (2 * mu3 / PI**4) * (om - phid - rate(f["theta0"]))
    MB = -(2 * mu3 / PI**4) * (phid + rate(f["theta1"]))
    Mr = (gamma * (0.5 + ca.dot(int_b, u))
          + phidd * (1 / 3 + 2 * ca.dot(int_zb, u) + inner(u, u) + inner(v, v))
          + ca.dot(int_zb, vtt) + inner(u, vtt) - inner(v, utt)
          + 2 * phid * (ca.dot(int_zb, ut) + inner(u, ut) + inner(v, vt))
          - alpha * ca.dot(int_b, v) - MA - MB)
    Pg = -S * (k["Zdd"] + rate2(D)) - k["P"] - 2 * mu4 * (k["Zd"] + rate(D))
    c = 1 / k["sec"]
    s = k["T"] * c
    det = c * (1 - delta) - s * w
    n1x = (Pg * (1 - delta) + s * Mr) / det
    n1y = (c * Mr + w * Pg) / det
    ax = -phid**2 * u + utt - 2 * phid * vt - phidd * v
    ay = phidd * u + vtt + 2 * phid * ut - phid**2 * v
    terms = ca.vertcat(n1x, n1y, alpha, gamma, phid**2, phidd, w, ax, ay)
    Tf = ca.Function("terms", [jet, q, qd, qdd, pv], [terms])
    body = Tf(kinematics(t, pv[1], pv[5], offset, force), q, qd, qdd, pv)
    # the offset and the table are part of the graph, so of the compiled library's key
    return ca.Function(f"exact_rod_axial_terms_{N}", [t, q, qd, qdd, pv], [body],
                       ["t", "q", "qd", "qdd", "p"], ["terms"])


def start_axial_kernel(modes: int, offset: float = 0.0, force: SliderForce | None = None) -> None:
    """Start compiling :func:`axial_terms_function`'s kernel in the background (returns at once;
    :func:`cranksynth.core._compile.start`)."""
    start(axial_terms_graph(check_modes(modes), float(offset), force))


@single_threaded
def axial_force_at(terms: np.ndarray, q: np.ndarray, x) -> np.ndarray:
    """The axial force N(x, t) from the terms of :func:`axial_terms_function` at m times:
    ``(m, len(x))``.

    The integrals int_x^1 of the basis x, sin(k pi x) are closed forms, (1 - x^2) / 2 and
    (cos(k pi x) - (-1)^k) / (k pi), and v_x = sum_n n pi cos(n pi x) q_n + w, so any x
    costs a few products with the terms and no compiled function of its own.

    Parameters
    ----------
    terms : (m, 7 + 2 (4 N + 1)) ndarray
        The terms at m times.
    q : (m, N) ndarray
        The modal coordinates at those times.
    x : (k,) array_like
        Positions in [0, 1] (fractions of the length from the crank pin).
    """
    T, q = np.atleast_2d(np.asarray(terms, float)), np.atleast_2d(np.asarray(q, float))
    x = np.atleast_1d(np.asarray(x, float)).ravel()
    N = q.shape[1]
    nb = 4 * N + 1
    n1x, n1y, alpha, gamma, phid2, phidd, w = (T[:, i:i + 1] for i in range(7))
    K = np.arange(1, 4 * N + 1)
    # n(x) = n(1) - int_x^1 a dz over (1, 1 - x, int_x^1 b_j), the first b_j being x: one product
    # a component, (m, nb + 2) by (nb + 2, k)
    B = np.vstack([np.ones_like(x), 1.0 - x, (1.0 - x * x) / 2.0,
                   ((np.cos(np.outer(K, x) * PI) - ((-1.0) ** K)[:, None]) / (K * PI)[:, None])])
    ax, ay = T[:, 7:7 + nb], T[:, 7 + nb:7 + 2 * nb]
    nx_ = np.hstack([n1x, -alpha, phid2 - ax[:, :1], -ax[:, 1:]]) @ B
    ny_ = np.hstack([n1y, -gamma, -phidd - ay[:, :1], -ay[:, 1:]]) @ B
    npi = np.arange(1, N + 1) * PI
    vx = np.hstack([q, w]) @ np.vstack([npi[:, None] * np.cos(np.outer(npi, x)), np.ones_like(x)])
    return np.sqrt(1.0 - vx * vx) * nx_ + vx * ny_


def axial_force_function(modes: int, xs: tuple[float, ...], offset: float = 0.0,
                         force: SliderForce | None = None):
    """(t, q, q', q'', p) -> the axial force N(x, t) at the positions ``xs`` at one time,
    ``(len(xs),)``, in units of rho A L^2 omega_1t^2, tension positive
    (:func:`axial_terms_function`, :func:`axial_force_at`): the model's compiled terms, any
    positions."""
    fun = axial_terms_function(check_modes(modes), float(offset), force)
    x = np.asarray(xs, float)

    def axial(t, q, qd, qdd, p) -> np.ndarray:
        T = np.asarray(fun(t, q, qd, qdd, p), float).T
        return axial_force_at(T, np.asarray(q, float).reshape(1, -1), x)[0]

    return axial


def axial_force(t, states, rates, p, x, modes: int, offset: float = 0.0,
                force: SliderForce | None = None) -> np.ndarray:
    """The axial force N(x, t) / (rho A L^2 omega_1t^2), tension positive, on states of the
    reduced exact rod (:func:`axial_terms_function`, :func:`axial_force_at`): ``(len(t), len(x))``.

    Parameters
    ----------
    t : (m,) array_like
        Dimensionless times.
    states, rates : (m, 2 N) array_like
        (q, q') and their time derivatives (q', q'').
    p : array_like
        The parameter vector of :data:`PARAMETERS`.
    x : (k,) array_like
        Positions in [0, 1].
    modes, offset, force
        The model's N, pin offset e/L and slider force (dimensionless).
    """
    N = check_modes(modes)
    t = np.atleast_1d(np.asarray(t, float)).ravel()
    X, R = np.atleast_2d(np.asarray(states, float)), np.atleast_2d(np.asarray(rates, float))
    if X.shape != (t.size, 2 * N) or R.shape != X.shape:
        raise ParameterError("states", f"arrays of shapes {X.shape}, {R.shape}", f"({t.size}, {2 * N}) each")
    fun = axial_terms_function(N, float(offset), force).map(t.size, "serial")
    pm = np.repeat(np.asarray(p, float)[:, None], t.size, axis=1)
    T = np.asarray(fun(t[None, :], X[:, :N].T, X[:, N:].T, R[:, N:].T, pm)).T
    return axial_force_at(T, X[:, :N], x)


__all__ = ["JET", "MAX_MODES", "PARAMETERS", "axial_force", "axial_force_at",
           "axial_force_function", "axial_terms_function", "axial_terms_graph",
           "check_modes", "cos_product", "energies", "equations_function",
           "gram", "kinematics", "poly_cos", "rhs", "sin_cos_product", "sin_sin_product",
           "stage_block_function", "start_axial_kernel"]
