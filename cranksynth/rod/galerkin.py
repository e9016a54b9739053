"""The flexible connecting rod with N flexural modes: Galerkin projection of the beam equation.

The transverse equation of the rod in the frame that rotates with the rigid
rod (origin at the crank pin A, x axis through the slider pin B), made
dimensionless as in docs/model.md (x in [0, 1], v = V/L, t = omega_1t t_dim,
divided by rho A L omega_1t^2)::

    (1/pi^4) (v_xxxx + 2 mu2 v_xxxxt) - (P v_x)_x + a_y = 0,      v = v_xx = 0 at x = 0, 1

(the sign of eq. (4.7); eq. (4.14) as printed has its right side's sign
flipped, which would give inertia and stiffness opposite signs), with the
axial force P(x, t) of eq. (4.9) in units of rho A L^2 omega_1t^2, is projected
onto sin(m pi x), m = 1..N, with the ansatz v(x, t) = sum_n q_n(t) sin(n pi x)
(q_n is the amplitude of mode n, in units of the rod length L).  The result is

    M(t, q) q'' = F(t, q, q'),    M = I + a b^T  (a rank-one update of the identity)

Every term, and the assumptions of the derivation, are listed in
:func:`modal_equations`; docs/model.md section 7 sets the single-mode (N = 1)
equation beside the printed eq. (4.21) and the "consistent" reading of (4.20).

The model follows the contract of the n-state core: :func:`rhs` is a pure
function ``rhs(t, x, p, modes) -> x'`` of CasADi SX arguments, ``t`` the
dimensionless time, ``x = (q_1..q_N, q_1'..q_N')``, ``p`` a dict of SX
parameters ``S, xi, mu2, mu3, mu4, omega`` (forcing period 2 pi / omega).
Nothing here is cached or stateful; the numeric projection integrals are
closed forms (:func:`coefficients`), checked against sympy in
docs/derive_galerkin.py and against Gauss quadrature in tests/test_galerkin.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from cranksynth.errors import ParameterError

PI = math.pi

#: Names of the entries of the parameter dict ``p`` (and of the vector of :func:`make_function`).
PARAMETERS = ("S", "xi", "mu2", "mu3", "mu4", "omega")

#: Largest number of modes accepted.  Mode n has the stiffness n^4 and the
#: decay rate mu2 n^4: at N = 12 the fastest mode decays 20736 times faster
#: than the first, beyond which explicit integrators and monodromy products
#: are of no use anyway (docs/model.md section 7).
MAX_MODES = 12


#: Terms of the exact rod that eq. (4.14) with the sine modes (4.19) leaves out, each
#: of the order the single-mode ODE keeps (docs/distributed.md 5.1, erratum E3), for
#: ``corrections=``: ``"guide"`` the slider-guide condition (4.16) v(1) = -u(1) tan(phi),
#: which sin(n pi x) violates; ``"axial_inertia"`` the axial displacement u in the
#: transverse acceleration (2 phi' u_t + phi'' u); ``"cubic"`` the rod's own axial
#: inertia and the exact curvature (cubic terms).
CORRECTIONS = ("guide", "axial_inertia", "cubic")


def _nodes(N: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1] for the corrections' x integrals: the
    integrands are trigonometric polynomials of wavenumber <= 4 N pi times x^2 at most,
    which 8 N + 16 nodes integrate to rounding (24 and 64 nodes agree to 1e-15 at N = 1)."""
    x, w = np.polynomial.legendre.leggauss(8 * N + 16)
    return (x + 1.0) / 2.0, w / 2.0


def _check_corrections(corrections: object) -> tuple[str, ...]:
    try:
        items = tuple(corrections)
    except TypeError:
        items = None
    if items is None or isinstance(corrections, str) or any(c not in CORRECTIONS for c in items):
        raise ParameterError("corrections", corrections, f"a subset of {CORRECTIONS}")
    return items


def _check_modes(modes: object) -> int:
    # bool is an int subclass; True would silently mean one mode
    if isinstance(modes, bool) or not isinstance(modes, (int, np.integer)) or not 1 <= modes <= MAX_MODES:
        raise ParameterError("modes", modes, f"an integer in 1..{MAX_MODES}")
    return int(modes)


# --------------------------------------------------------------------------
# Projection integrals (closed forms)
# --------------------------------------------------------------------------

def _int_poly_cos(power: int, j: int) -> float:
    """int_0^1 x^power cos(j pi x) dx for power in {0, 1, 2}, integer j >= 0."""
    if j == 0:
        return 1.0 / (power + 1)
    a = j * PI
    sign = -1.0 if j % 2 else 1.0
    if power == 0:
        return 0.0
    if power == 1:
        return (sign - 1.0) / a**2
    return 2.0 * sign / a**2


def _int_cos3(k: int, n: int, m: int) -> float:
    """int_0^1 cos(k pi x) cos(n pi x) cos(m pi x) dx for positive integers."""
    # product-to-sum: (1/4) sum over the four sign combinations; only a zero
    # total wavenumber survives the integration over [0, 1]
    return 0.25 * sum(1.0 for s in (k + n - m, k - n + m, k - n - m) if s == 0)


@dataclass(frozen=True)
class GalerkinCoefficients:
    """Projection integrals of the N-mode rod equation (dimensionless, x in [0, 1]).

    Attributes
    ----------
    n : ndarray of int, shape (N,)
        Mode numbers 1..N.
    s : ndarray, shape (N,)
        int_0^1 sin(n pi x) dx = (1 - (-1)^n)/(n pi): the mean of mode n.
    c : ndarray, shape (N,)
        int_0^1 x sin(n pi x) dx = (-1)^(n+1)/(n pi): the first moment of mode n.
    e : ndarray, shape (N,)
        Coefficients of v_x(0) + v_x(1) = sum_n e_n q_n, e_n = n pi (1 + (-1)^n)
        (zero for the odd, symmetric modes).
    K1 : ndarray, shape (N, N)
        K1[m, n] = 2 n m pi^2 int_0^1 (x - 1) cos(n pi x) cos(m pi x) dx: projection of
        -((x - 1) v_x)_x, the axial-force profile of a uniform axial acceleration.
    K2 : ndarray, shape (N, N)
        K2[m, n] = 2 n m pi^2 int_0^1 ((x^2 - 1)/2) cos(n pi x) cos(m pi x) dx: the same
        for the profile of the centripetal acceleration -phi'^2 x.
    G : ndarray, shape (N, N, N)
        G[m, n, k] = 2 n m pi^2 int_0^1 A_k(x) cos(n pi x) cos(m pi x) dx with
        A_k(x) = int_1^x sin(k pi z) dz = (cos(k pi) - cos(k pi x))/(k pi): the
        axial force of an axial acceleration shaped like mode k, acting on mode n,
        projected on mode m.  Sparse: nonzero only for m = n or k = n + m or k = |n - m|.
    """

    n: np.ndarray
    s: np.ndarray
    c: np.ndarray
    e: np.ndarray
    K1: np.ndarray
    K2: np.ndarray
    G: np.ndarray


def coefficients(modes: int) -> GalerkinCoefficients:
    """The projection integrals for ``modes`` modes, in closed form.

    Parameters
    ----------
    modes : int
        Number of modes N, 1..12.

    Returns
    -------
    GalerkinCoefficients

    Examples
    --------
    >>> import math
    >>> from cranksynth.rod.galerkin import coefficients
    >>> co = coefficients(1)
    >>> float(round(co.K1[0, 0] / math.pi**2, 12)), float(round(co.G[0, 0, 0] / math.pi, 12))
    (-0.5, -1.0)
    """
    N = _check_modes(modes)
    n = np.arange(1, N + 1)
    alt = (-1.0) ** n
    s = (1.0 - alt) / (n * PI)
    c = -alt / (n * PI)
    e = n * PI * (1.0 + alt)
    K1 = np.zeros((N, N))
    K2 = np.zeros((N, N))
    G = np.zeros((N, N, N))
    for mi, m in enumerate(n):
        for ni, nn in enumerate(n):
            # int p(x) cos(n pi x) cos(m pi x) = (1/2)(int p cos((n-m) pi x) + int p cos((n+m) pi x))
            d, t = abs(int(nn - m)), int(nn + m)
            i0 = 0.5 * (_int_poly_cos(0, d) + _int_poly_cos(0, t))
            i1 = 0.5 * (_int_poly_cos(1, d) + _int_poly_cos(1, t))
            i2 = 0.5 * (_int_poly_cos(2, d) + _int_poly_cos(2, t))
            w = 2.0 * nn * m * PI**2
            K1[mi, ni] = w * (i1 - i0)
            K2[mi, ni] = w * 0.5 * (i2 - i0)
            for ki, k in enumerate(n):
                ck = -1.0 if k % 2 else 1.0
                G[mi, ni, ki] = w / (k * PI) * (ck * i0 - _int_cos3(int(k), int(nn), int(m)))
    return GalerkinCoefficients(n=n, s=s, c=c, e=e, K1=K1, K2=K2, G=G)


# --------------------------------------------------------------------------
# Kinematics
# --------------------------------------------------------------------------

def _kinematics(t, xi, om):
    """Exact rigid-body kinematics (eq. 4.11, sin(phi) = -xi sin(Omega t)) in closed form.

    Closed forms rather than AD in t, so that ``t`` may be any SX expression
    (a collocation time T (tau_j + c_i h_j), say).  With theta = Omega t,
    w = xi sin(theta), r = sqrt(1 - w^2) = cos(phi)::

        phi'  = -xi Omega cos(theta) / r,   phi'' = xi (1 - xi^2) Omega^2 sin(theta) / r^3
        Z  = xi cos(theta) + r              (slider position over L, eq. 4.12)
        Z' = -xi Omega sin(theta) + xi sin(theta) phi'
        Z'' = -xi Omega^2 cos(theta) - r phi'^2 + xi sin(theta) phi''

    (Z from Z = xi cos(theta) + cos(phi) differentiated with d cos(phi)/dt =
    -sin(phi) phi' = xi sin(theta) phi'.)  tests/test_galerkin.py checks them
    against CasADi AD of phi = -asin(xi sin(Omega t)).
    """
    th = om * t
    sn, cn = ca.sin(th), ca.cos(th)
    w = xi * sn
    r = ca.sqrt(1 - w * w)
    phid = -xi * om * cn / r
    phidd = xi * (1 - xi * xi) * om**2 * sn / r**3
    return {
        "cos_phi": r, "tan_phi": -w / r, "phid": phid, "phidd": phidd,
        # theta - phi with sin(phi) = -w, cos(phi) = r
        "sin_d": sn * r + cn * w, "cos_d": cn * r - sn * w,
        "Zd": -xi * om * sn + xi * sn * phid,
        "Zdd": -xi * om**2 * cn - r * phid**2 + xi * sn * phidd,
    }


def _column(name: str, value: object, n: int) -> ca.SX:
    try:
        col = ca.SX(value)
    except (NotImplementedError, TypeError, RuntimeError):
        raise ParameterError(name, value, f"a CasADi SX column of {n} entries") from None
    if col.numel() != n or not (col.size2() == 1 or col.size1() == 1):
        raise ParameterError(name, f"SX of shape {col.shape}", f"a CasADi SX column of {n} entries")
    return ca.reshape(col, n, 1)


def _params(p: object) -> dict:
    if not isinstance(p, dict):
        raise ParameterError("p", type(p).__name__, f"a dict with the keys {PARAMETERS}")
    missing = [k for k in PARAMETERS if k not in p]
    if missing:
        raise ParameterError("p", sorted(p), f"a dict with the keys {PARAMETERS} (missing {missing})")
    return {k: p[k] for k in PARAMETERS}


# --------------------------------------------------------------------------
# The modal equations
# --------------------------------------------------------------------------

def _axial_parts(t, q, qd, p: dict, modes: int):
    """The pieces of the axial force P(x, t) of eq. (4.9) for the N-mode shape.

    Returns a dict: ``P_u0`` (the part uniform along the rod without q''),
    ``b`` (P_u = P_u0 + b . q''), and the profile ``P_d(x) = int_1^x a_x dz`` as
    ``c1 (x - 1) + c2 (x^2 - 1)/2 + sum_k rk_k (cos(k pi) - cos(k pi x))/(k pi)``
    (``c1``, ``c2``, ``rk``), with the kinematics (``k``) and the coefficients (``co``).
    """
    N = _check_modes(modes)
    q, qd = _column("q", q, N), _column("qd", qd, N)
    pr = _params(p)
    S, xi, mu2, mu3, mu4, om = (pr[k] for k in PARAMETERS)
    co = coefficients(N)
    k = _kinematics(t, xi, om)
    T, phid, phidd = k["tan_phi"], k["phid"], k["phidd"]
    pi = PI
    n = co.n.astype(float)
    n2 = ca.DM(n**2)
    s, c, e = ca.DM(co.s), ca.DM(co.c), ca.DM(co.e)

    # --- the part of the axial force P that is uniform along the rod (slider end force),
    # without its q'' terms, eq. (4.9):
    delta_d = (pi**2 / 2) * ca.dot(n2, q * qd)                  # foreshortening rate delta'
    delta_dd0 = (pi**2 / 2) * ca.dot(n2, qd * qd)               # delta'' without the q q'' part
    int_ay_x0 = (-xi * om**2 * k["sin_d"] / 2 + phidd / 3      # int a_y x dx without q''
                 - phid**2 * ca.dot(c, q))
    int_ax_v = (-xi * om**2 * k["cos_d"] * ca.dot(s, q)        # int a_x v dx
                - phid * ca.dot(q, qd) - (phidd / 2) * ca.dot(q, q) - phid**2 * ca.dot(c, q))
    bearing = -(2 * mu3 / pi**4) * (om - 2 * phid - ca.dot(e, qd)) * T
    P_u0 = (S * delta_dd0 + 2 * mu4 * delta_d + bearing + T * (int_ay_x0 - int_ax_v)
            - (S * k["Zdd"] + 2 * mu4 * k["Zd"]) / k["cos_phi"])
    # q'' enters P only here: P_u = P_u0 + b . q''  (rod transverse inertia in the moment
    # balance, T c_n; slider inertia on the foreshortening, S pi^2 n^2 q_n / 2)
    b = T * c + (S * pi**2 / 2) * n2 * q
    # --- the x-dependent part P_d(x) = int_1^x a_x dz (rod axial inertia)
    c1 = -xi * om**2 * k["cos_d"]                # uniform axial acceleration of the rod
    c2 = -phid**2                                 # centripetal -phi'^2 x
    rk = -2 * phid * qd - phidd * q               # Coriolis -2 phi' v_t and -phi'' v, mode by mode
    return {"P_u0": P_u0, "b": b, "c1": c1, "c2": c2, "rk": rk, "k": k, "co": co, "q": q, "qd": qd}


def axial_force(t, q, qd, qdd, p: dict, modes: int, x) -> ca.SX:
    """The axial force P(x, t) / (rho A L^2 omega_1t^2) of the N-mode rod, tension
    positive, at the positions x (fractions of the length): eq. (4.9) with
    v = sum_n q_n sin(n pi x), the same pieces the modal equations project
    (the slider's inertia and friction, the bearing moments, the tan(phi) share
    of the transverse inertia, the rod's axial inertia from x to the slider).

    Returns
    -------
    casadi.SX, (len(x), 1)
    """
    N = _check_modes(modes)
    parts = _axial_parts(t, q, qd, p, N)
    qdd = _column("qdd", qdd, N)
    P_u = parts["P_u0"] + ca.dot(parts["b"], qdd)
    xs = np.atleast_1d(np.asarray(x, float))
    n = np.arange(1, N + 1)
    prof = (np.cos(n * PI)[None, :] - np.cos(np.outer(xs, n) * PI)) / (n * PI)[None, :]   # (len(x), N)
    P_d = parts["c1"] * ca.DM(xs - 1.0) + parts["c2"] * ca.DM((xs**2 - 1.0) / 2.0) + ca.mtimes(ca.DM(prof),
                                                                                               parts["rk"])
    return P_u + P_d


def _terms(t, q, qd, p: dict, modes: int):
    """(a, b, R0): M = I + a b^T and the residual R0 = R(q'' = 0), R = M q'' - F."""
    N = _check_modes(modes)
    parts = _axial_parts(t, q, qd, p, N)
    q, qd, k, co = parts["q"], parts["qd"], parts["k"], parts["co"]
    pr = _params(p)
    xi, mu2, om = pr["xi"], pr["mu2"], pr["omega"]
    phid, phidd = k["phid"], k["phidd"]
    n = co.n.astype(float)
    n2, n4 = ca.DM(n**2), ca.DM(n**4)
    s, c = ca.DM(co.s), ca.DM(co.c)
    P_u0, b, c1, c2, rk = parts["P_u0"], parts["b"], parts["c1"], parts["c2"], parts["rk"]
    # a uniform P acts on mode m as (m pi)^2 q_m P
    a = PI**2 * n2 * q
    # the x-dependent part P_d(x), projected
    proj_d = ca.mtimes(c1 * ca.DM(co.K1) + c2 * ca.DM(co.K2), q)
    for ki in range(N):
        Gk = ca.sparsify(ca.DM(co.G[:, :, ki]))
        proj_d += rk[ki] * ca.mtimes(Gk, q)

    # --- transverse load of the rigid-body acceleration a_y = -xi Omega^2 sin(theta - phi) + phi'' x
    f = -2 * xi * om**2 * k["sin_d"] * s + 2 * phidd * c

    R0 = (2 * mu2 * n4 * qd + n4 * q           # Kelvin-Voigt damping and bending stiffness
          + f                                   # rigid-body transverse inertia load
          - phid**2 * q                         # -phi'^2 v in a_y (centrifugal)
          + a * P_u0                            # uniform axial force on each mode
          + proj_d)                             # rod axial inertia profile, mode coupling
    return a, b, R0


def _foreshortening_profile(N: int, x: np.ndarray) -> np.ndarray:
    """U[i, n, k] with u(x_i) = -(1/2) q^T U[i] q the inextensible axial displacement
    -(1/2) int_0^x v_z^2 dz of v = sum q_n sin(n pi x): n k pi^2 int_0^x cos(n pi z) cos(k pi z) dz."""
    n = np.arange(1, N + 1, dtype=float)
    d = n[:, None] - n[None, :]
    sm = n[:, None] + n[None, :]
    xs = np.asarray(x, float)[:, None, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        diff = np.where(d == 0, xs, np.sin(d * PI * xs) / np.where(d == 0, 1.0, d * PI))
    return 0.5 * (n[:, None] * n[None, :] * PI**2) * (diff + np.sin(sm * PI * xs) / (sm * PI))


def _corrections(t, q, qd, p: dict, modes: int, corrections: tuple[str, ...]):
    """(dM, dR0): what each correction adds to M and to R0 = R(q'' = 0) of equation m.

    ``guide``: v = sum q_n sin(n pi x) + w(t) x with w = v(1) = delta tan(phi)
    (eq. 4.16, u(1) = -delta): the end term's inertia w'' x projected,
    2 c_m w''; its q'' part makes M symmetric (it is the transpose of the T c_n
    part of b).  The end term's other contributions (to a_x, to -(P v_x)_x, to the
    moment balance about A) are O(xi^2 q^3) or smaller and left out.
    ``axial_inertia``: 2 int (2 phi' u_t + phi'' u) sin(m pi x) dx with the
    inextensible u = -(1/2) int_0^x v_z^2 (the transverse side of the gyroscopic
    pair whose axial side, -2 phi' v_t - phi'' v in a_x, eq. (4.9) keeps).
    ``cubic``: the Euler-Lagrange terms of int u_t^2 dx (the rod's axial inertia
    on the foreshortening) and of -(1/pi^4) int v_xx^2 v_x^2 dx (the exact
    curvature theta_x = v_xx / sqrt(1 - v_x^2) of the inextensible rod).
    """
    N = modes
    k = _kinematics(t, p["xi"], p["omega"])
    co = coefficients(N)
    n = co.n.astype(float)
    n2, c = ca.DM(n**2), ca.DM(co.c)
    dM = ca.SX.zeros(N, N)
    dR = ca.SX.zeros(N, 1)
    if "guide" in corrections:
        T, phid, phidd, r = k["tan_phi"], k["phid"], k["phidd"], k["cos_phi"]
        Td = phid / r**2                              # d tan(phi)/dt = phi'/cos^2(phi)
        Tdd = (phidd + 2 * T * phid**2) / r**2
        delta = (PI**2 / 4) * ca.dot(n2, q * q)
        delta_d = (PI**2 / 2) * ca.dot(n2, q * qd)
        delta_dd0 = (PI**2 / 2) * ca.dot(n2, qd * qd)  # delta'' without its q q'' part
        dR += 2 * c * (Tdd * delta + 2 * Td * delta_d + T * delta_dd0)
        dM += ca.mtimes(2 * c, (T * (PI**2 / 2) * n2 * q).T)
    inertia, cubic = "axial_inertia" in corrections, "cubic" in corrections
    if inertia or cubic:
        xq, wq = _nodes(N)
        U = _foreshortening_profile(N, xq)
        sin_w = np.sin(np.outer(xq, n) * PI) * wq[:, None]          # (nodes, N)
        L = 0
        for i, x in enumerate(xq):
            Ui = ca.DM(U[i])
            ut = -ca.dot(q, ca.mtimes(Ui, qd))      # one expression for both corrections
            if inertia:
                u = -0.5 * ca.dot(q, ca.mtimes(Ui, q))
                dR += 2 * ca.DM(sin_w[i]) * (2 * k["phid"] * ut + k["phidd"] * u)
            if cubic:
                vx = ca.dot(ca.DM(n * PI * np.cos(n * PI * x)), q)
                vxx = ca.dot(ca.DM(-((n * PI) ** 2) * np.sin(n * PI * x)), q)
                L = L + wq[i] * (ut**2 - vxx**2 * vx**2 / PI**4)
        if cubic:
            # Euler-Lagrange d/dt dL/dq' - dL/dq (L carries no explicit t)
            g = ca.gradient(L, qd)
            dM += ca.jacobian(g, qd)
            dR += ca.mtimes(ca.jacobian(g, q), qd) - ca.gradient(L, q)
    return dM, dR


def modal_equations(t: ca.SX, q: ca.SX, qd: ca.SX, p: dict, modes: int,
                    corrections=()) -> tuple[ca.SX, ca.SX]:
    """Mass matrix and right side of the N-mode rod equations, ``M(t, q) q'' = F(t, q, q')``.

    Galerkin projection, 2 int_0^1 (.) sin(m pi x) dx (so the coefficient of
    q_m'' is 1), of the transverse beam equation (sign of eq. 4.7) with the
    axial force P(x, t) of eq. (4.9), for v(x, t) = sum_n q_n(t) sin(n pi x).
    Dimensionless throughout: x in [0, 1], v in units of the rod length L,
    t in units of 1/omega_1t, exact kinematics sin(phi) = -xi sin(theta).
    Chapter 4's assumptions hold (Euler-Bernoulli rod, axial displacement u
    neglected, pinned-pinned modes, no piston force); without ``corrections``
    the equations are (4.14)'s, with the bearing moments (4.17)-(4.18), the
    sign of (4.18)'s phi' corrected.  The only linear coupling of the modes is the rod's own axial
    inertia (the K1, K2, G coefficients of :class:`GalerkinCoefficients`).

    Derivation, every term and the assumptions: docs/model.md sections 7.1-7.2;
    the terms ``corrections`` adds: docs/distributed.md section 5.1 (E3).

    Parameters
    ----------
    t : casadi.SX
        Dimensionless time (scalar; any SX expression).
    q, qd : casadi.SX
        Modal amplitudes q_1..q_N [units of L] and their rates, columns of N.
    p : dict
        SX (or float) values of ``S`` (mass ratio, >= 0), ``xi`` (length ratio,
        0 < xi < 1), ``mu2``, ``mu3``, ``mu4`` (damping, >= 0) and ``omega``
        (frequency ratio Omega, > 0).  Values are not range-checked (they may be
        symbols).
    modes : int
        Number of modes N, 1..12.
    corrections : iterable of str, optional
        Terms of the exact rod to add (a subset of :data:`CORRECTIONS`; default
        none, eq. (4.14) as chapter 4 projects it).  All three make the N-mode
        equations the eta -> 0 limit of the distributed rod to O(xi^2) relative
        (docs/distributed.md 5.1, E3).

    Returns
    -------
    M : casadi.SX, shape (N, N)
        Mass matrix I + a b^T, a_m = (m pi)^2 q_m, b_n = T c_n + (S pi^2/2) n^2 q_n
        (T = tan(phi), c_n = (-1)^(n+1)/(n pi)); det M = 1 + b . a (for N = 1
        this is 1 + pi T v + (S/2) pi^4 v^2 of eq. 4.21).
    F : casadi.SX, shape (N, 1)
        Right side: every term of the equations but the q'' terms, moved over.

    Raises
    ------
    ParameterError
        If ``modes`` is not an integer in 1..12, ``q`` or ``qd`` is not a column
        of N entries, ``p`` lacks a parameter, or ``corrections`` names an unknown term.

    Examples
    --------
    >>> import casadi as ca
    >>> from cranksynth.rod.galerkin import PARAMETERS, modal_equations
    >>> p = {k: ca.SX.sym(k) for k in PARAMETERS}
    >>> M, F = modal_equations(ca.SX.sym("t"), ca.SX.sym("q", 3), ca.SX.sym("qd", 3), p, 3)
    >>> M.shape, F.shape
    ((3, 3), (3, 1))
    """
    corrections = _check_corrections(corrections)
    a, b, R0 = _terms(t, q, qd, p, modes)
    M = ca.SX.eye(a.numel()) + ca.mtimes(a, b.T)
    if corrections:
        dM, dR = _corrections(t, _column("q", q, a.numel()), _column("qd", qd, a.numel()), _params(p),
                              a.numel(), corrections)
        M, R0 = M + dM, R0 + dR
    return M, -R0


def rhs(t: ca.SX, x: ca.SX, p: dict, modes: int, corrections=()) -> ca.SX:
    """First-order form ``x' = f(t, x, p)`` of the N-mode equations, ``x = (q, q')``.

    ``q'' = M^-1 F`` by the Sherman-Morrison formula: M = I + a b^T, so
    ``q'' = F - a (b . F) / (1 + b . a)``.  Exact, O(N) operations, and no
    pivoting in the expression graph (``casadi.solve`` would build a symbolic
    LU of N^3/3 operations whose pivot choice is frozen at the symbolic stage).
    The denominator det M = 1 + b . a is also where the single-mode equation
    becomes singular; it stays near 1 for |q| << 1.

    Parameters
    ----------
    t : casadi.SX
        Dimensionless time.
    x : casadi.SX
        State, a column of 2N: q_1..q_N, then q_1'..q_N'.
    p : dict
        Parameters, see :func:`modal_equations`.
    modes : int
        N, 1..12.
    corrections : iterable of str, optional
        Terms of the exact rod to add (a subset of :data:`CORRECTIONS`; default
        none, eq. (4.14) as chapter 4 projects it).  All three make the N-mode
        equations the eta -> 0 limit of the distributed rod to O(xi^2) relative
        (docs/distributed.md 5.1, E3).

    Returns
    -------
    casadi.SX, shape (2N, 1)

    Examples
    --------
    >>> import casadi as ca
    >>> from cranksynth.rod.galerkin import PARAMETERS, rhs
    >>> p = {k: ca.SX.sym(k) for k in PARAMETERS}
    >>> rhs(ca.SX.sym("t"), ca.SX.sym("x", 4), p, 2).shape
    (4, 1)
    """
    N = _check_modes(modes)
    corrections = _check_corrections(corrections)
    x = _column("x", x, 2 * N)
    q, qd = x[:N], x[N:]
    if corrections:
        # M is no longer a rank-one update; it stays within O(q) of I, so the
        # pivots CasADi's symbolic LU freezes are those of the identity
        M, F = modal_equations(t, q, qd, p, N, corrections)
        return ca.vertcat(qd, ca.solve(M, F))
    a, b, R0 = _terms(t, q, qd, p, N)
    F = -R0
    qdd = F - a * (ca.dot(b, F) / (1 + ca.dot(b, a)))
    return ca.vertcat(qd, qdd)


def make_function(modes: int) -> ca.Function:
    """A CasADi Function ``(t, x, p) -> xdot`` with p the vector in the order of :data:`PARAMETERS`.

    A convenience for numerical use (the contract itself is :func:`rhs`);
    built anew on each call.

    Examples
    --------
    >>> from cranksynth.rod.galerkin import make_function
    >>> f = make_function(2)
    >>> f(0.0, [0, 0, 0, 0], [0.5, 0.01, 0.02, 0, 0, 1.5]).full().ravel()[:2].tolist()
    [0.0, 0.0]
    """
    N = _check_modes(modes)
    t, x, pv = ca.SX.sym("t"), ca.SX.sym("x", 2 * N), ca.SX.sym("p", len(PARAMETERS))
    p = {k: pv[i] for i, k in enumerate(PARAMETERS)}
    return ca.Function(f"rod_galerkin_{N}", [t, x, pv], [rhs(t, x, p, N)], ["t", "x", "p"], ["xdot"])


# --------------------------------------------------------------------------
# Mode shapes: deflection, slope and curvature from the modal amplitudes
# --------------------------------------------------------------------------

def mode_shape(n: int, x, derivative: int = 0) -> np.ndarray:
    """Mode n, sin(n pi x), or its first or second derivative in x.

    Parameters
    ----------
    n : int
        Mode number, 1..12.
    x : array_like
        Positions along the rod over its length, in [0, 1] (x = 0 the crank pin A,
        x = 1 the slider pin B).
    derivative : {0, 1, 2}
        0: sin(n pi x); 1: the slope n pi cos(n pi x); 2: the curvature
        -(n pi)^2 sin(n pi x) (of v = V/L with respect to x = X/L: the physical
        curvature is this over L).

    Returns
    -------
    ndarray, the shape of x
    """
    n = _check_modes(n)
    if derivative not in (0, 1, 2):
        raise ParameterError("derivative", derivative, "0, 1 or 2")
    x = np.asarray(x, dtype=float)
    if np.any(x < 0.0) or np.any(x > 1.0) or not np.all(np.isfinite(x)):
        raise ParameterError("x", x, "positions in [0, 1]")
    k = n * PI
    if derivative == 0:
        return np.sin(k * x)
    if derivative == 1:
        return k * np.cos(k * x)
    return -(k**2) * np.sin(k * x)


def shape_matrix(x, modes: int, derivative: int = 0) -> np.ndarray:
    """Matrix Phi with ``v(x_i, t) = (Phi @ q(t))_i`` (or the slope / curvature at x_i).

    Parameters
    ----------
    x : array_like, 1-D
        Positions in [0, 1].
    modes : int
        N, 1..12.
    derivative : {0, 1, 2}
        See :func:`mode_shape`; 2 gives the curvature v_xx = -sum q_n (n pi)^2 sin(n pi x),
        the quantity the bending stress E (c/L) v_xx follows (c the distance from the
        neutral axis).

    Returns
    -------
    ndarray, shape (len(x), N)

    Examples
    --------
    >>> import numpy as np
    >>> from cranksynth.rod.galerkin import shape_matrix
    >>> np.round(shape_matrix([0.25, 0.5], 2), 12).tolist()
    [[0.707106781187, 1.0], [1.0, 0.0]]
    """
    N = _check_modes(modes)
    x = np.atleast_1d(np.asarray(x, dtype=float))
    if x.ndim != 1:
        raise ParameterError("x", x.shape, "a 1-D array of positions in [0, 1]")
    return np.column_stack([mode_shape(n, x, derivative) for n in range(1, N + 1)])


def midspan_weights(modes: int) -> np.ndarray:
    """Weights w with the mid-span deflection ``v(1/2, t) = w @ q(t)``.

    w_n = sin(n pi / 2) = 1, 0, -1, 0, 1, ... (exact: the even, antisymmetric
    modes do not move the mid-span).

    Examples
    --------
    >>> from cranksynth.rod.galerkin import midspan_weights
    >>> midspan_weights(5).tolist()
    [1.0, 0.0, -1.0, 0.0, 1.0]
    """
    N = _check_modes(modes)
    return np.array([(0.0, 1.0, 0.0, -1.0)[n % 4] for n in range(1, N + 1)])
