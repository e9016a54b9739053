"""The distributed rod's Lagrangian and its equations of motion (the flat SX form).

Strains of Chow's theory, kinetic and strain energy and the Rayleigh function
of the rod, its sections' rotation and the slider (docs/distributed.md section
2), the generalized forces, the block-diagonal mass matrix and the first-order
equations :func:`equations`, with the cached numeric functions built on them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from cranksynth.errors import ParameterError
from cranksynth.rod.distributed.basis import PI, Basis, Discretization, discretization, layout
from cranksynth.rod.distributed.parameters import PARAMETERS, symbolic_parameters
from cranksynth.rod.slider import SliderForce, rod_angle

__all__ = ["Kinematics", "Mechanics", "accelerations", "atan_minus_identity", "equations", "force_function",
           "kinematics", "mass_matrix", "mechanics", "rhs_function", "rhs_jacobian_function", "scales",
           "slider_load"]


def atan_minus_identity(z: ca.SX, below: float = 0.2, terms: int = 12) -> ca.SX:
    """atan(z) - z without cancellation for small z (the shear strain is a small difference).

    The series sum_{k>=1} (-1)^k z^(2k+1)/(2k+1) with ``terms`` terms is used for
    |z| < ``below`` (12 terms below 0.2, and 6 below 0.05, are exact to < 1e-16
    relative), the direct difference beyond (its rounding, eps |z|, is then below
    eps z^3 / (3 below^2)).
    """
    z2 = z * z
    series = 0
    for k in range(terms, 0, -1):
        series = (-1) ** k / (2 * k + 1) + z2 * series
    series = z * z2 * series
    return ca.if_else(ca.fabs(z) < below, series, ca.atan(z) - z)


@dataclass(frozen=True)
class Kinematics:
    u: ca.SX
    ux: ca.SX
    v: ca.SX
    vx: ca.SX
    theta: ca.SX
    thetax: ca.SX
    theta0: ca.SX
    theta1: ca.SX
    e0: ca.SX
    gamma: ca.SX


def kinematics(B: dict | Basis, q: ca.SX, t: ca.SX, p: Mapping[str, ca.SX], sl: dict[str, slice],
            phi: ca.SX) -> Kinematics:
    """u, v, theta and the strains at the points of basis ``B`` (nodes or arbitrary xs)."""
    get = (lambda k: getattr(B, k)) if isinstance(B, Basis) else B.__getitem__
    eta2 = p["eta"] ** 2
    a2e = p["alpha2"] * eta2
    cph, sph = ca.cos(phi), ca.sin(phi)
    delta, a, b, g = q[sl["delta"]][0], q[sl["a"]], q[sl["b"]], q[sl["g"]]

    def mv(M: np.ndarray, y: ca.SX) -> ca.SX:
        return ca.mtimes(ca.DM(M.T), y)

    u = eta2 * (delta * cph * ca.DM(get("eu")) + mv(get("La"), a))
    ux = eta2 * (delta * cph * ca.DM(get("deu")) + mv(get("dLa"), a))
    vx_end = -eta2 * delta * sph * ca.DM(get("dev"))
    v = -eta2 * delta * sph * ca.DM(get("ev")) + mv(get("Lv"), b)
    vxi = mv(get("dLv"), b)
    vx = vx_end + vxi
    Pg = mv(get("P"), g)
    theta = vxi - a2e * Pg
    thetax = mv(get("d2Lv"), b) - a2e * mv(get("dP"), g)
    # boundary values: L_k'(0) = P_{k-1}(-1) = (-1)^(k-1), L_k'(1) = 1; P_m(-1) = (-1)^m, P_m(1) = 1
    nb, ng = b.numel(), g.numel()
    s0b = ca.DM([(-1.0) ** (k - 1) for k in range(2, nb + 2)])
    s0g = ca.DM([(-1.0) ** m for m in range(ng)])
    theta0 = ca.dot(s0b, b) - a2e * ca.dot(s0g, g)
    theta1 = ca.sum1(b) - a2e * ca.sum1(g)
    # axial strain e0 = |r'| - 1 and shear gamma = atan2(v_x, 1 + u_x) - theta, both cancellation-free
    e0 = (2 * ux + ux**2 + vx**2) / (1 + ca.sqrt((1 + ux) ** 2 + vx**2))
    z = vx / (1 + ux)
    gamma = atan_minus_identity(z) - vx * ux / (1 + ux) + vx_end + a2e * Pg
    return Kinematics(u, ux, v, vx, theta, thetax, theta0, theta1, e0, gamma)


@dataclass(frozen=True)
class Mechanics:
    T: ca.SX
    V: ca.SX
    R: ca.SX


def mechanics(disc: Discretization, q: ca.SX, qd: ca.SX, t: ca.SX, p: Mapping[str, ca.SX],
               shear_damping: bool) -> Mechanics:
    """Kinetic energy T, strain energy V and Rayleigh function R, all divided by E A L eta^2."""
    B = disc.basis
    sl = layout(disc)
    S, xi, mu2, mu3, mu4, Om = (p[k] for k in ("S", "xi", "mu2", "mu3", "mu4", "omega"))
    eta2 = p["eta"] ** 2
    phi, phid, _ = rod_angle(t, xi, Om, p["offset"])

    def dt(expr: ca.SX) -> ca.SX:
        return ca.jtimes(expr, q, qd) + ca.jacobian(expr, t)

    f = kinematics(B, q, t, p, sl, phi)
    w = ca.DM(B.w)
    x = ca.DM(B.x)
    pi4 = PI**4
    # absolute velocity in frame components: crank pin + rotation + relative velocity
    th = Om * t - phi
    Vx = -xi * Om * ca.sin(th) + dt(f.u) - phid * f.v
    Vy = xi * Om * ca.cos(th) + phid * (x + f.u) + dt(f.v)
    # slider: X_B = Z + eta2 delta with Z = xi cos(Omega t) + cos(phi) (the rigid-body piston position)
    Xd = -xi * Om * ca.sin(Om * t) - ca.sin(phi) * phid + eta2 * qd[sl["delta"]][0]
    thd = dt(f.theta)
    T = (0.5 * pi4 * ca.dot(w, Vx**2 + Vy**2) + 0.5 * p["alpha3"] * eta2 * pi4 * ca.dot(w, (phid + thd) ** 2)
         + 0.5 * S * pi4 * Xd**2)
    V = 0.5 * ca.dot(w, f.e0**2) / eta2 + 0.5 * ca.dot(w, f.gamma**2) / (p["alpha2"] * eta2) \
        + 0.5 * ca.dot(w, f.thetax**2)
    e0d = dt(f.e0)
    R = (mu2 * ca.dot(w, e0d**2) / eta2 + mu2 * ca.dot(w, dt(f.thetax) ** 2)
         + mu3 * ((Om - phid - dt(f.theta0)) ** 2 + (phid + dt(f.theta1)) ** 2)
         + mu4 * pi4 * Xd**2)
    if shear_damping:
        R += mu2 * ca.dot(w, dt(f.gamma) ** 2) / (p["alpha2"] * eta2)
    return Mechanics(T, V, R)


def scales(p: Mapping[str, ca.SX]) -> tuple[ca.SX, ca.SX]:
    """(tau_a, tau_g): the axial and shear-branch time scales of the scaled velocities."""
    return PI**2 * p["eta"], PI**2 * p["eta"] ** 2 * ca.sqrt(p["alpha2"] * p["alpha3"])


def _generalized_forces(disc: Discretization, t: ca.SX, q: ca.SX, qd: ca.SX, p: Mapping[str, ca.SX],
                        shear_damping: bool) -> ca.SX:
    """F in M(p) q'' = F(t, q, q', p) for the coordinates (delta, a, b, g)."""
    m = mechanics(disc, q, qd, t, p, shear_damping)
    pq = ca.gradient(m.T, qd)
    return (ca.gradient(m.T, q) - ca.gradient(m.V, q) - ca.gradient(m.R, qd)
            - ca.jtimes(pq, q, qd) - ca.jacobian(pq, t))


def _delta_mass(disc: Discretization, t: ca.SX, p: Mapping[str, ca.SX]) -> ca.SX:
    """The slider coordinate's mass pi^4 eta^4 (cos^2 phi int e_u^2 + sin^2 phi int e_v^2 + S)."""
    B = disc.basis
    phi = rod_angle(t, p["xi"], p["omega"], p["offset"])[0]
    return PI**4 * p["eta"] ** 4 * (ca.cos(phi) ** 2 * B.eu2 + ca.sin(phi) ** 2 * B.ev2 + p["S"])


def accelerations(disc: Discretization, t: ca.SX, F: ca.SX, p: Mapping[str, ca.SX]) -> ca.SX:
    """q'' from F using the block structure of the mass matrix.

    In (delta, a, b, c) with c the Legendre coefficients of theta the mass
    matrix is blockdiag(m_delta(t), pi^4 eta^4 Ma, pi^4 Mv,
    alpha3 eta^2 pi^4 diag(1/(2m+1))); (b, g) -> (b, c) is c = Sh b - alpha2 eta^2 g
    with Sh the shift P_{k-1} <- L_k'.  Forces transform covariantly.
    """
    B = disc.basis
    sl = layout(disc)
    eta2 = p["eta"] ** 2
    a2e = p["alpha2"] * eta2
    pi4 = PI**4
    Fd, Fa, Fb, Fg = F[sl["delta"]], F[sl["a"]], F[sl["b"]], F[sl["g"]]
    ng = disc.degree
    Fc = -Fg / a2e
    Fbc = Fb + Fg[1:] / a2e                         # Sh^T F_g: drop the m = 0 entry
    dd = Fd / _delta_mass(disc, t, p)
    aa = ca.mtimes(ca.DM(np.linalg.inv(B.Ma)), Fa) / (pi4 * eta2**2)
    bb = ca.mtimes(ca.DM(np.linalg.inv(B.Mv)), Fbc) / pi4
    cc = ca.DM(2.0 * np.arange(ng) + 1.0) * Fc / (p["alpha3"] * eta2 * pi4)
    gg = (ca.vertcat(0, bb) - cc) / a2e
    return ca.vertcat(dd, aa, bb, gg)


def mass_matrix(disc: Discretization, t: ca.SX, p: Mapping[str, ca.SX]) -> ca.SX:
    """The generalized mass matrix M(t, p) of the coordinates (delta, a, b, g) (n_dof square, SX);
    only the slider entry depends on t."""
    B = disc.basis
    sl = layout(disc)
    eta2 = p["eta"] ** 2
    a2e = p["alpha2"] * eta2
    pi4 = PI**4
    n = disc.n_dof
    ng = disc.degree
    M = ca.SX.zeros(n, n)
    i0 = sl["delta"].start
    M[i0, i0] = _delta_mass(disc, t, p)
    M[sl["a"], sl["a"]] = pi4 * eta2**2 * ca.DM(B.Ma)
    Mc = p["alpha3"] * eta2 * pi4 * ca.DM(np.diag(1.0 / (2.0 * np.arange(ng) + 1.0)))
    Sh = ca.DM(np.vstack([np.zeros((1, ng - 1)), np.eye(ng - 1)]))
    M[sl["b"], sl["b"]] = pi4 * ca.DM(B.Mv) + ca.mtimes([Sh.T, Mc, Sh])
    M[sl["b"], sl["g"]] = -a2e * ca.mtimes(Sh.T, Mc)
    M[sl["g"], sl["b"]] = -a2e * ca.mtimes(Mc, Sh)
    M[sl["g"], sl["g"]] = a2e**2 * Mc
    return M


@cache
def force_function(disc: Discretization, shear_damping: bool) -> ca.Function:
    """F(t, q, q', p) as a Function: the Lagrangian is differentiated with respect to
    independent symbols once per discretization, then called on the caller's expressions."""
    qs, qds = ca.SX.sym("q", disc.n_dof), ca.SX.sym("qd", disc.n_dof)
    ts = ca.SX.sym("t")
    psym, pd = symbolic_parameters()
    return ca.Function("F", [ts, qs, qds, psym], [_generalized_forces(disc, ts, qs, qds, pd, shear_damping)])


def equations(t: ca.SX, x: ca.SX, p: Mapping[str, ca.SX], modes: int | Discretization, *,
              form: str = "explicit", degree: int | None = None, axial_degree: int | None = None,
              quadrature: int | None = None, shear_damping: bool = True, force: SliderForce | None = None):
    """Equations of motion of the discretized distributed rod.

    Parameters
    ----------
    t : casadi.SX
        Dimensionless time omega_1t t (a symbol: phi(t) is differentiated by AD).
    x : casadi.SX
        State column, length ``discretization(modes).n_state``; layout in the
        module docstring and :func:`layout`.
    p : dict of casadi.SX
        Keys :data:`PARAMETERS`: S (>= 0), xi (0..1), mu2, mu3, mu4 (>= 0),
        omega (forcing frequency ratio Omega, period 2 pi/Omega), eta in
        (0, 0.2], alpha2 = E/(k'G) > 0, alpha3 = J/(rho I) > 0.
    modes : int or Discretization
        Flexural modes to resolve (the degrees default to the shipped ones).
    form : {"explicit", "mass"}
        ``"explicit"``: the first-order ``x'`` (cheap: the mass matrix is
        inverted blockwise with constant matrices).  ``"mass"``: ``(M, F)``
        with ``M x' = F``, M = blockdiag(I, R M_q D^-1) where M_q is
        :func:`mass_matrix`, D the velocity scaling and R the row scaling
        (1/eta^2 on the axial rows, 1/(alpha2 eta^2) on the shear rows) that
        makes its entries O(1)-balanced.
    shear_damping : bool
        Apply the Kelvin-Voigt retardation time mu_c/E to the shear strain too
        (default).  ``False`` is the dissertation's (2.15), sigma_xy = G gamma:
        then the uniform-shear mode (theta uniform, v = 0) at the cut-off
        frequency 1/(pi^2 eta^2 sqrt(alpha2 alpha3)) is exactly undamped and every
        forced periodic orbit has a multiplier on the unit circle.
    force : SliderForce, optional
        The slider force F(Omega t) in units of rho A L^2 omega_1t^2, positive
        towards the crank (:mod:`cranksynth.rod.slider`).

    Returns
    -------
    casadi.SX or (casadi.SX, casadi.SX)
    """
    disc = discretization(modes, degree, axial_degree, quadrature)
    n = disc.n_dof
    if x.numel() != 2 * n:
        raise ParameterError("x", f"SX of length {x.numel()}", f"length {2 * n} for {disc}")
    missing = [k for k in PARAMETERS if k not in p]
    if missing:
        raise ParameterError(missing[0], None, "a symbol (required key of p)")
    if form not in ("explicit", "mass"):
        raise ParameterError("form", form, "'explicit' or 'mass'")
    sl = layout(disc)
    tau_a, tau_g = scales(p)
    scale = ca.vertcat(tau_a, tau_a * ca.DM.ones(disc.axial_degree - 1), ca.DM.ones(disc.degree - 1),
                       tau_g * ca.DM.ones(disc.degree))
    q = x[sl["q"]]
    s = x[sl["qdot"]]
    qd = s / scale
    Ffun = force_function(disc, shear_damping)
    pvec = ca.vertcat(*[p[k] for k in PARAMETERS])
    F = Ffun(t, q, qd, pvec)
    if force is not None:
        F = F + ca.vertcat(slider_load(t, p, force), ca.SX.zeros(n - 1))
    if form == "explicit":
        return ca.vertcat(qd, scale * accelerations(disc, t, F, p))
    eta2 = p["eta"] ** 2
    rows = ca.vertcat(1 / eta2 * ca.DM.ones(disc.axial_degree), ca.DM.ones(disc.degree - 1),
                      1 / (p["alpha2"] * eta2) * ca.DM.ones(disc.degree))
    Mq = mass_matrix(disc, t, p)
    Mv = ca.mtimes([ca.diag(rows), Mq, ca.diag(1 / scale)])
    M = ca.diagcat(ca.SX.eye(n), Mv)
    return M, ca.vertcat(qd, rows * F)



def slider_load(t: ca.SX, p: Mapping[str, ca.SX], force: SliderForce | None) -> ca.SX:
    """The slider force's generalized force on delta, -pi^4 eta^2 f(Omega t) (0 without one).

    f is the force in units of rho A L^2 omega_1t^2, positive towards the crank
    (-x): its virtual work -f delta X_B on X_B = Z + eta^2 delta, divided like the
    Lagrangian by E A L eta^2 (rho A L^2 omega_1t^2 / (E A eta^2) = pi^4).
    """
    if force is None:
        return ca.SX(0)
    return -PI**4 * p["eta"] ** 2 * force.expression(p["omega"] * t)


def _rhs_graph(disc: Discretization, shear_damping: bool,
               force: SliderForce | None) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """The symbols (t, x, p) and the explicit right-hand side of :func:`equations` on them."""
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", disc.n_state)
    pv, pd = symbolic_parameters()
    return t, x, pv, equations(t, x, pd, disc, shear_damping=shear_damping, force=force)


@cache
def rhs_function(disc: Discretization, shear_damping: bool = True,
                 force: SliderForce | None = None) -> ca.Function:
    """Cached ``f(t, x, p) -> xdot`` with p the vector in :data:`PARAMETERS` order."""
    t, x, pv, f = _rhs_graph(disc, shear_damping, force)
    return ca.Function("distributed_rhs", [t, x, pv], [f],
                       ["t", "x", "p"], ["xdot"])


@cache
def rhs_jacobian_function(disc: Discretization, shear_damping: bool = True,
                          force: SliderForce | None = None) -> ca.Function:
    """Cached ``(t, x, p) -> (xdot, df/dx)``."""
    t, x, pv, f = _rhs_graph(disc, shear_damping, force)
    return ca.Function("distributed_rhs_jac", [t, x, pv], [f, ca.jacobian(f, x)], ["t", "x", "p"],
                       ["xdot", "A"])
