"""The distributed rod's structured evaluation: per-node functions and constant matrices.

The stage blocks ``[f | df/dx | df/dp | df/dt]`` of the collocation, the
right-hand side alone and the second derivatives of the sensitivities, built
from the local forces of one quadrature node and of the boundary terms and the
constant maps of :func:`structure` (docs/distributed.md section 8.2).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from cranksynth.rod.distributed.basis import PI, Discretization, layout
from cranksynth.rod.distributed.lagrangian import accelerations, atan_minus_identity, scales, slider_load
from cranksynth.rod.distributed.parameters import PARAMETERS
from cranksynth.rod.slider import SliderForce, rod_angle

__all__ = ["NODE_COORDINATES", "Structure", "boundary_function", "boundary_second_function", "node_function",
           "node_second_function", "outer_function", "outer_second_function", "stage_block_function",
           "stage_parts_function", "stage_parts_layout", "stage_value_function", "structure",
           "velocity_function"]

# The Lagrangian is a sum over the quadrature nodes of a density that depends
# on the state only through eight local coordinates per node,
# Y_k = (delta, La a, La' a, Lv b, Lv' b, Lv'' b, P g, P' g) at x_k, and on
# five boundary coordinates (delta, theta(0) and theta(1) split into their b
# and g parts).  Both maps are constant (Y = B q), so the Euler-Lagrange forces
# are covariant: F = sum_k B_k^T E(Y_k, Y_k', t, p) + B_G^T E_G(...), with E the
# local forces of the density in its own coordinates.  The flat SX graph of
# :func:`rhs_function` differentiates the whole Lagrangian at once and its
# Jacobian has O(n^2 nq) nodes (minutes of C compilation for one mode); here
# the local functions have a few hundred nodes and the Jacobians are
# assembled with the constant matrices.

#: Local coordinates per quadrature node (see above).
NODE_COORDINATES = ("delta", "ua", "uax", "vb", "vbx", "vbxx", "pg", "pgx")


def _symbolic_in(order: tuple[str, ...]) -> tuple[ca.SX, dict[str, ca.SX]]:
    pv = ca.SX.sym("p", len(order))
    return pv, {k: pv[i] for i, k in enumerate(order)}


def _local_forces(Y: ca.SX, Yd: ca.SX, c: ca.SX, t: ca.SX, p: Mapping[str, ca.SX],
                  shear_damping: bool) -> ca.SX:
    """E = dL/dY - dR/dY' - (d^2 L/dY' dY) Y' - d^2 L/dY' dt of one node's density
    (weight included); the same strains and energies as :func:`mechanics`."""
    xi, mu2, Om = p["xi"], p["mu2"], p["omega"]
    eta2 = p["eta"] ** 2
    a2e = p["alpha2"] * eta2
    x, w, eu, deu, ev, dev = (c[i] for i in range(6))
    phi, phid, _ = rod_angle(t, xi, Om, p["offset"])
    delta, ua, uax, vb, vbx, vbxx, pg, pgx = (Y[i] for i in range(len(NODE_COORDINATES)))
    cph, sph = ca.cos(phi), ca.sin(phi)
    u = eta2 * (delta * cph * eu + ua)
    ux = eta2 * (delta * cph * deu + uax)
    vx_end = -eta2 * delta * sph * dev
    v = -eta2 * delta * sph * ev + vb
    vx = vx_end + vbx
    theta = vbx - a2e * pg
    thetax = vbxx - a2e * pgx
    e0 = (2 * ux + ux**2 + vx**2) / (1 + ca.sqrt((1 + ux) ** 2 + vx**2))
    z = vx / (1 + ux)
    # the short series (exact to rounding below 0.05) halves the node function's graph
    gamma = atan_minus_identity(z, 0.05, 6) - vx * ux / (1 + ux) + vx_end + a2e * pg

    def dt(e: ca.SX) -> ca.SX:
        return ca.jtimes(e, Y, Yd) + ca.jacobian(e, t)

    pi4 = PI**4
    th = Om * t - phi
    Vx = -xi * Om * ca.sin(th) + dt(u) - phid * v
    Vy = xi * Om * ca.cos(th) + phid * (x + u) + dt(v)
    T = w * (0.5 * pi4 * (Vx**2 + Vy**2) + 0.5 * p["alpha3"] * eta2 * pi4 * (phid + dt(theta)) ** 2)
    V = w * (0.5 * e0**2 / eta2 + 0.5 * gamma**2 / (p["alpha2"] * eta2) + 0.5 * thetax**2)
    R = w * mu2 * (dt(e0) ** 2 / eta2 + dt(thetax) ** 2)
    if shear_damping:
        R += w * mu2 * dt(gamma) ** 2 / (p["alpha2"] * eta2)
    pq = ca.gradient(T, Yd)
    return (ca.gradient(T, Y) - ca.gradient(V, Y) - ca.gradient(R, Yd) - ca.jtimes(pq, Y, Yd)
            - ca.jacobian(pq, t))


def _node_forces(Y: ca.SX, Yd: ca.SX, c: ca.SX, t: ca.SX, p: Mapping[str, ca.SX],
                 shear_damping: bool) -> ca.SX:
    """The same local forces as :func:`_local_forces`, written out.

    Inertia: for a point of the rod the Euler-Lagrange force of the kinetic
    energy is minus its absolute acceleration (frame components A_x, A_y, the
    parts not proportional to Y'' excluded: those are the mass matrix) times
    the point's virtual displacement, and the rotary inertia's is
    -J phi'' dtheta/dY (theta has no explicit time dependence).  Strain energy
    and dissipation: the section forces N = (e0 + 2 mu2 e0')/eta^2,
    Q = (gamma + 2 mu2 gamma')/(alpha2 eta^2) and M = theta_x + 2 mu2 theta_x'
    times the strains' gradients, with the derivatives of e0 and of
    atan(v_x/(1 + u_x)) - v_x in closed, cancellation-free form.  One level of
    automatic differentiation less than the Lagrangian form: the node
    function with its Jacobians has a third of the operations (1600 against
    5100), and the two agree to rounding (tests/test_distributed_toolkit.py).
    """
    xi, mu2, Om = p["xi"], p["mu2"], p["omega"]
    eta2 = p["eta"] ** 2
    a2e = p["alpha2"] * eta2
    x, w, eu, deu, ev, dev = (c[i] for i in range(6))
    phi, phid, phidd = rod_angle(t, xi, Om, p["offset"])
    delta, ua, uax, vb, vbx, vbxx, pg, pgx = (Y[i] for i in range(8))
    dd, dua, duax, dvb, dvbx, dvbxx, dpg, dpgx = (Yd[i] for i in range(8))
    cph, sph = ca.cos(phi), ca.sin(phi)
    pi4 = PI**4
    # the point: position, velocity, and the acceleration without its Y'' part
    u = eta2 * (delta * cph * eu + ua)
    v = -eta2 * delta * sph * ev + vb
    ud = eta2 * (eu * (dd * cph - delta * sph * phid) + dua)
    vd = -eta2 * ev * (dd * sph + delta * cph * phid) + dvb
    uddx = -eta2 * eu * (2 * dd * sph * phid + delta * (cph * phid**2 + sph * phidd))
    vddx = -eta2 * ev * (2 * dd * cph * phid + delta * (cph * phidd - sph * phid**2))
    th = Om * t - phi
    Ax = -xi * Om**2 * ca.cos(th) - phidd * v - 2 * phid * vd - phid**2 * (x + u) + uddx
    Ay = -xi * Om**2 * ca.sin(th) + phidd * (x + u) + 2 * phid * ud - phid**2 * v + vddx

    def vec(*a):
        return ca.vertcat(*a)

    du = vec(eta2 * cph * eu, eta2, 0, 0, 0, 0, 0, 0)
    dv = vec(-eta2 * sph * ev, 0, 0, 1, 0, 0, 0, 0)
    dth = vec(0, 0, 0, 0, 1, 0, -a2e, 0)
    ET = -w * pi4 * (du * Ax + dv * Ay) - w * p["alpha3"] * eta2 * pi4 * phidd * dth
    # strains, their rates and the section forces
    ux = eta2 * (delta * cph * deu + uax)
    vx_end = -eta2 * delta * sph * dev
    vx = vx_end + vbx
    thetax = vbxx - a2e * pgx
    r2 = (1 + ux) ** 2 + vx**2
    r = ca.sqrt(r2)
    e0 = (2 * ux + ux**2 + vx**2) / (1 + r)
    e0_ux, e0_vx = (1 + ux) / r, vx / r
    z = vx / (1 + ux)
    h = atan_minus_identity(z, 0.05, 6) - vx * ux / (1 + ux)
    h_ux, h_vx = -vx / r2, -(ux * (1 + ux) + vx**2) / r2
    gamma = h + vx_end + a2e * pg
    uxd = eta2 * (deu * (dd * cph - delta * sph * phid) + duax)
    vxd_end = -eta2 * dev * (dd * sph + delta * cph * phid)
    vxd = vxd_end + dvbx
    e0d = e0_ux * uxd + e0_vx * vxd
    N = (e0 + 2 * mu2 * e0d) / eta2
    Q = gamma
    if shear_damping:
        Q = Q + 2 * mu2 * (h_ux * uxd + h_vx * vxd + vxd_end + a2e * dpg)
    Q = Q / (p["alpha2"] * eta2)
    Mb = thetax + 2 * mu2 * (dvbxx - a2e * dpgx)
    dux = vec(eta2 * cph * deu, 0, eta2, 0, 0, 0, 0, 0)
    dvx = vec(-eta2 * sph * dev, 0, 0, 0, 1, 0, 0, 0)
    dvxe = vec(-eta2 * sph * dev, 0, 0, 0, 0, 0, 0, 0)
    dpg_ = vec(0, 0, 0, 0, 0, 0, 1, 0)
    dthx = vec(0, 0, 0, 0, 0, 1, 0, -a2e)
    EV = -w * (N * (e0_ux * dux + e0_vx * dvx) + Q * (h_ux * dux + h_vx * dvx + dvxe + a2e * dpg_)
               + Mb * dthx)
    return ET + EV



def _boundary_forces(Y: ca.SX, Yd: ca.SX, t: ca.SX, p: Mapping[str, ca.SX],
                     force: SliderForce | None = None) -> ca.SX:
    """The slider's inertia, friction and applied force and the bearing friction, in the
    boundary coordinates (delta, theta_b(0), theta_g(0), theta_b(1), theta_g(1)) with
    theta(x) = theta_b(x) - alpha2 eta^2 theta_g(x)."""
    S, xi, mu3, mu4, Om = (p[k] for k in ("S", "xi", "mu3", "mu4", "omega"))
    eta2 = p["eta"] ** 2
    a2e = p["alpha2"] * eta2
    phi, phid, _ = rod_angle(t, xi, Om, p["offset"])
    pi4 = PI**4
    Xd = -xi * Om * ca.sin(Om * t) - ca.sin(phi) * phid + eta2 * Yd[0]
    th0d = Yd[1] - a2e * Yd[2]
    th1d = Yd[3] - a2e * Yd[4]
    T = 0.5 * S * pi4 * Xd**2
    R = mu3 * ((Om - phid - th0d) ** 2 + (phid + th1d) ** 2) + mu4 * pi4 * Xd**2
    pq = ca.gradient(T, Yd)
    E = ca.gradient(T, Y) - ca.gradient(R, Yd) - ca.jtimes(pq, Y, Yd) - ca.jacobian(pq, t)
    if force is None:
        return E
    return E + ca.vertcat(slider_load(t, p, force), ca.SX.zeros(4))


@dataclass(frozen=True)
class Structure:
    """Constant matrices of the structured evaluation (see the section comment).

    Attributes
    ----------
    B : (8 nq, n_dof) ndarray
        Node-major map of the coordinates q to the local coordinates of every node.
    BG : (5, n_dof) ndarray
        Map of q to the boundary coordinates.
    consts : (6, nq) ndarray
        Per node: position, weight, e_u, e_u', e_v, e_v'.
    """

    B: np.ndarray
    BG: np.ndarray
    consts: np.ndarray


@cache
def structure(disc: Discretization) -> Structure:
    """The constant matrices of :func:`stage_block_function` for a discretization."""
    B = disc.basis
    sl = layout(disc)
    nq, n, nl = len(B.x), disc.n_dof, len(NODE_COORDINATES)
    Bm = np.zeros((nl * nq, n))
    for k in range(nq):
        r = nl * k
        Bm[r + 0, sl["delta"].start] = 1.0
        Bm[r + 1, sl["a"]], Bm[r + 2, sl["a"]] = B.La[:, k], B.dLa[:, k]
        Bm[r + 3, sl["b"]], Bm[r + 4, sl["b"]], Bm[r + 5, sl["b"]] = B.Lv[:, k], B.dLv[:, k], B.d2Lv[:, k]
        Bm[r + 6, sl["g"]], Bm[r + 7, sl["g"]] = B.P[:, k], B.dP[:, k]
    nb, ng = disc.degree - 1, disc.degree
    BG = np.zeros((5, n))
    BG[0, sl["delta"].start] = 1.0
    BG[1, sl["b"]] = [(-1.0) ** (k - 1) for k in range(2, nb + 2)]     # L_k'(0) = (-1)^(k-1)
    BG[2, sl["g"]] = [(-1.0) ** m for m in range(ng)]                   # P_m(-1)
    BG[3, sl["b"]] = 1.0
    BG[4, sl["g"]] = 1.0
    return Structure(Bm, BG, np.vstack([B.x, B.w, B.eu, B.deu, B.ev, B.dev]))


def _selected(pv: ca.SX, columns: tuple[int, ...] | None) -> ca.SX:
    """The parameter symbols whose derivatives are wanted (all for None)."""
    return pv if columns is None else ca.vertcat(*[pv[i] for i in columns])


def _with_jacobians(name: str, E: ca.SX, Y: ca.SX, Yd: ca.SX, extra: list, t: ca.SX, pv: ca.SX,
                    columns: tuple[int, ...] | None) -> ca.Function:
    out = [E, ca.jacobian(E, Y), ca.jacobian(E, Yd), ca.jacobian(E, _selected(pv, columns)),
           ca.jacobian(E, t)]
    return ca.Function(name, [Y, Yd, *extra, t, pv], [ca.densify(o) for o in out])


@cache
def node_function(order: tuple[str, ...] = PARAMETERS, shear_damping: bool = True,
                  columns: tuple[int, ...] | None = None) -> ca.Function:
    """(Y, Y', c, t, p) -> (E, dE/dY, dE/dY', dE/dp[:, columns], dE/dt) of one quadrature node."""
    nl = len(NODE_COORDINATES)
    Y, Yd, c, t = ca.SX.sym("Y", nl), ca.SX.sym("Yd", nl), ca.SX.sym("c", 6), ca.SX.sym("t")
    pv, p = _symbolic_in(order)
    return _with_jacobians("node", _node_forces(Y, Yd, c, t, p, shear_damping), Y, Yd, [c], t, pv, columns)


@cache
def boundary_function(order: tuple[str, ...] = PARAMETERS,
                      columns: tuple[int, ...] | None = None,
                      force: SliderForce | None = None) -> ca.Function:
    """(Y_G, Y_G', t, p) -> (E_G, dE_G/dY, dE_G/dY', dE_G/dp[:, columns], dE_G/dt) of the boundary terms
    (with the slider force ``force``, if given)."""
    Y, Yd, t = ca.SX.sym("Y", 5), ca.SX.sym("Yd", 5), ca.SX.sym("t")
    pv, p = _symbolic_in(order)
    return _with_jacobians("boundary", _boundary_forces(Y, Yd, t, p, force), Y, Yd, [], t, pv, columns)


@cache
def outer_function(disc: Discretization, order: tuple[str, ...] = PARAMETERS,
                   columns: tuple[int, ...] | None = None) -> ca.Function:
    """(F, t, p) -> (a, da/dF, da/dp[:, columns], da/dt): the scaled accelerations
    a = scale * M^-1 F (linear in F: the block inverse of :func:`accelerations`)."""
    F, t = ca.SX.sym("F", disc.n_dof), ca.SX.sym("t")
    pv, p = _symbolic_in(order)
    a = _scale_vector(disc, p) * accelerations(disc, t, F, p)
    out = [a, ca.jacobian(a, F), ca.jacobian(a, _selected(pv, columns)), ca.jacobian(a, t)]
    return ca.Function("outer", [F, t, pv], [ca.densify(o) for o in out])


@cache
def velocity_function(disc: Discretization, order: tuple[str, ...] = PARAMETERS,
                      columns: tuple[int, ...] | None = None) -> ca.Function:
    """p -> (v, dv/dp[:, columns]): the position rows of the state equation are
    q' = v * s (v = 1/scale, the inverse velocity scaling: 1/tau_a, 1, 1/tau_g)."""
    pv, p = _symbolic_in(order)
    v = 1 / _scale_vector(disc, p)
    return ca.Function("velocity", [pv], [v, ca.densify(ca.jacobian(v, _selected(pv, columns)))])


def _weighted_gradient(name: str, E: ca.SX, Y: ca.SX, Yd: ca.SX, extra: list, t: ca.SX,
                       pv: ca.SX) -> ca.Function:
    m = Y.numel()
    W, Wd = ca.SX.sym("W", m, m), ca.SX.sym("Wd", m, m)
    phi = ca.sum1(ca.sum2(W * ca.jacobian(E, Y))) + ca.sum1(ca.sum2(Wd * ca.jacobian(E, Yd)))
    grad = ca.densify(ca.gradient(phi, ca.vertcat(Y, Yd, t, pv)))
    return ca.Function(name, [Y, Yd, *extra, t, pv, W, Wd], [grad])


@cache
def node_second_function(order: tuple[str, ...] = PARAMETERS, shear_damping: bool = True,
                         name: str = "node_second") -> ca.Function:
    """(Y, Y', c, t, p, W, W') -> the gradient over (Y, Y', t, p) of W : dE/dY + W' : dE/dY'
    at one quadrature node (16 + 1 + len(order) entries; W, W' are 8 x 8 weights).

    The second derivatives of the stage blocks come from these: the force
    Jacobians are sums of the nodes' ``B_k^T dE/dY B_k`` with constant ``B_k``
    (:class:`~cranksynth.rod.distributed_blocks.StageSeconds`)."""
    nl = len(NODE_COORDINATES)
    Y, Yd, c, t = ca.SX.sym("Y", nl), ca.SX.sym("Yd", nl), ca.SX.sym("c", 6), ca.SX.sym("t")
    pv, p = _symbolic_in(order)
    return _weighted_gradient(name, _node_forces(Y, Yd, c, t, p, shear_damping), Y, Yd, [c], t, pv)


@cache
def boundary_second_function(order: tuple[str, ...] = PARAMETERS,
                             name: str = "boundary_second") -> ca.Function:
    """(Y_G, Y_G', t, p, W, W') -> the gradient over (Y_G, Y_G', t, p) of
    W : dE_G/dY + W' : dE_G/dY' of the boundary terms (W, W' 5 x 5)."""
    Y, Yd, t = ca.SX.sym("Y", 5), ca.SX.sym("Yd", 5), ca.SX.sym("t")
    pv, p = _symbolic_in(order)
    return _weighted_gradient(name, _boundary_forces(Y, Yd, t, p), Y, Yd, [], t, pv)


@cache
def outer_second_function(disc: Discretization, order: tuple[str, ...] = PARAMETERS,
                          name: str = "outer_second") -> ca.Function:
    """(t, p, Z) -> the gradient over (t, p) of Z : da/dF (1 + len(order) entries).

    ``a`` is linear in F, so da/dF (:func:`outer_function`) depends on (t, p) alone."""
    F, t = ca.SX.sym("F", disc.n_dof), ca.SX.sym("t")
    pv, p = _symbolic_in(order)
    aF = ca.jacobian(_scale_vector(disc, p) * accelerations(disc, t, F, p), F)
    Z = ca.SX.sym("Z", disc.n_dof, disc.n_dof)
    # a Function of (t, p, Z) only: CasADi refuses it if da/dF still held F
    return ca.Function(name, [t, pv, Z],
                       [ca.densify(ca.gradient(ca.sum1(ca.sum2(Z * aF)), ca.vertcat(t, pv)))])


def _scale_vector(disc: Discretization, p: Mapping) -> ca.SX:
    """The velocity scaling (tau_a on the axial, tau_g on the shear coordinates, 1 on b)."""
    tau_a, tau_g = scales(p)
    return ca.vertcat(tau_a, tau_a * ca.DM.ones(disc.axial_degree - 1), ca.DM.ones(disc.degree - 1),
                      tau_g * ca.DM.ones(disc.degree))


def _stage_graph(disc: Discretization, order: tuple[str, ...], shear_damping: bool,
                 columns: tuple[int, ...] | None, force: SliderForce | None = None) -> dict:
    """The MX pieces of one stage point's evaluation shared by :func:`stage_block_function`
    and :func:`stage_parts_function`: the symbols (t, x, p), the per-node local forces'
    Jacobians, the boundary terms', the outer map and its derivatives, the velocity
    scaling, and the forces' parameter and time columns."""
    st = structure(disc)
    nl, nq, d = len(NODE_COORDINATES), st.consts.shape[1], disc.n_dof
    npar = len(order) if columns is None else len(columns)
    node = node_function(order, shear_damping, columns).map(nq, "serial")
    bnd = boundary_function(order, columns, force)
    t, x, pv = ca.MX.sym("t"), ca.MX.sym("x", 2 * d), ca.MX.sym("p", len(order))
    q, s = x[:d], x[d:]
    inv, dinv = velocity_function(disc, order, columns)(pv)
    qd = inv * s
    sdinv = ca.mtimes(ca.diag(s), dinv)                           # d q'/dp
    B = ca.sparsify(ca.DM(st.B))
    BG = ca.sparsify(ca.DM(st.BG))
    Y = ca.reshape(ca.mtimes(B, q), nl, nq)
    Yd = ca.reshape(ca.mtimes(B, qd), nl, nq)
    E, EY, EYd, Ep, Et = node(Y, Yd, ca.DM(st.consts), ca.repmat(t, 1, nq), ca.repmat(pv, 1, nq))
    YG, YGd = ca.mtimes(BG, q), ca.mtimes(BG, qd)
    G, GY, GYd, Gp, Gt = bnd(YG, YGd, t, pv)
    F = ca.mtimes(B.T, ca.vec(E)) + ca.mtimes(BG.T, G)
    # the parameter columns of the forces but for F_q' dq'/dp (it needs the assembled F_q')
    Fp0 = ca.mtimes(B.T, ca.vertcat(*ca.horzsplit(Ep, npar))) + ca.mtimes(BG.T, Gp)
    Ft = ca.mtimes(B.T, ca.vec(Et)) + ca.mtimes(BG.T, Gt)
    a, aF, ap, at = outer_function(disc, order, columns)(F, t, pv)
    return {"t": t, "x": x, "p": pv, "B": B, "BG": BG, "nl": nl, "d": d, "inv": inv, "qd": qd,
            "sdinv": sdinv, "EY": EY, "EYd": EYd, "GY": GY, "GYd": GYd, "a": a, "aF": aF, "ap": ap,
            "Fp0": Fp0, "ft": ca.vertcat(ca.MX.zeros(d), ca.mtimes(aF, Ft) + at)}


def stage_block_function(disc: Discretization, order: tuple[str, ...] = PARAMETERS,
                         shear_damping: bool = True, columns: tuple[int, ...] | None = None,
                         name: str = "distributed_stage", force: SliderForce | None = None) -> ca.Function:
    """(t, x, p) -> [f | df/dx | df/dp[:, columns] | df/dt]^T ((2 + n + nc) x n), an MX graph.

    The same right-hand side as :func:`rhs_function` (to rounding; test), its
    Jacobians assembled from the per-node functions with the constant
    matrices of :func:`structure`: about 150 MX nodes whatever the degree,
    which compile in seconds (the flat SX Jacobian of one mode takes minutes).
    ``order`` is the order of the parameter vector, ``columns`` the
    parameters whose derivatives are computed (None: all).  The toolkit's
    collocation evaluates the same block faster with
    :class:`~cranksynth.rod.distributed_blocks.StageBlocks` (the assembly by BLAS);
    this graph serves the second derivatives (:mod:`cranksynth.core.sensitivity`).
    ``force`` is the slider force (:class:`~cranksynth.rod.slider.SliderForce`,
    dimensionless), if any.
    """
    g = _stage_graph(disc, order, shear_damping, columns, force)
    B, BG, nl, d, inv = g["B"], g["BG"], g["nl"], g["d"], g["inv"]

    def assemble(H: ca.MX, HG: ca.MX) -> ca.MX:
        # sum_k B_k^T H_k B_k + B_G^T H_G B_G with H_k the k-th nl x nl block of H
        blocks = ca.diagcat(*ca.horzsplit(H, nl))
        return ca.mtimes([B.T, blocks, B]) + ca.mtimes([BG.T, HG, BG])

    Fq = assemble(g["EY"], g["GY"])
    Fqd = assemble(g["EYd"], g["GYd"])
    aF = g["aF"]
    f = ca.vertcat(g["qd"], g["a"])
    fx = ca.vertcat(ca.horzcat(ca.MX.zeros(d, d), ca.diag(inv)),
                    ca.horzcat(ca.mtimes(aF, Fq), ca.mtimes([aF, Fqd, ca.diag(inv)])))
    Fp = g["Fp0"] + ca.mtimes(Fqd, g["sdinv"])
    fp = ca.vertcat(g["sdinv"], ca.mtimes(aF, Fp) + g["ap"])
    block = ca.densify(ca.horzcat(f, fx, fp, g["ft"]))
    return ca.Function(name, [g["t"], g["x"], g["p"]], [block.T], ["t", "x", "p"], ["block"])


def stage_parts_function(disc: Discretization, order: tuple[str, ...] = PARAMETERS,
                         shear_damping: bool = True, columns: tuple[int, ...] | None = None,
                         name: str = "distributed_parts", force: SliderForce | None = None) -> ca.Function:
    """(t, x, p) -> one column: the stage block of :func:`stage_block_function`
    before the assembly of its two force Jacobians, an MX graph.

    The column holds f (n), df/dt (n), the outer map da/dF (n_dof x n_dof)
    and its parameter columns da/dp (n_dof x nc), the forces' parameter
    columns without the term F_q' dq'/dp (n_dof x nc), dq'/dp (n_dof x nc),
    the per-node Jacobians dE/dY and dE/dY' (nl x nl nq each), the boundary
    terms' (5 x 5 each) and the velocity scaling v (n_dof): the matrices
    row-major but for the per-node Jacobians (column-major, node after node);
    :func:`stage_parts_layout` gives the offsets.  The assembly
    ``sum_k B_k^T H_k B_k`` is most of the block's work and runs far faster
    as BLAS products over many stage points at once
    (:class:`~cranksynth.rod.distributed_blocks.StageBlocks`) than as the
    per-point sparse products of the compiled graph.
    """
    g = _stage_graph(disc, order, shear_damping, columns, force)
    # the matrices transposed: column-major out of CasADi, they are row-major (C order)
    # in each point's slice of the numpy buffer
    parts = [ca.vertcat(g["qd"], g["a"]), g["ft"], g["aF"].T, g["ap"].T, g["Fp0"].T, g["sdinv"].T, g["EY"],
             g["EYd"], g["GY"].T, g["GYd"].T, g["inv"]]
    col = ca.vertcat(*[ca.vec(ca.densify(v)) for v in parts])
    return ca.Function(name, [g["t"], g["x"], g["p"]], [col], ["t", "x", "p"], ["parts"])


def stage_parts_layout(disc: Discretization, n_columns: int) -> dict[str, tuple[int, int]]:
    """(start, stop) of each part in the column of :func:`stage_parts_function`
    with ``n_columns`` parameter columns."""
    nl, nq, d = len(NODE_COORDINATES), len(disc.basis.x), disc.n_dof
    nc = n_columns
    sizes = (("f", 2 * d), ("ft", 2 * d), ("aF", d * d), ("ap", d * nc), ("Fp0", d * nc), ("sdinv", d * nc),
             ("EY", nl * nl * nq), ("EYd", nl * nl * nq), ("GY", 25), ("GYd", 25), ("v", d))
    out, at = {}, 0
    for key, size in sizes:
        out[key] = (at, at + size)
        at += size
    return out


def stage_value_function(disc: Discretization, order: tuple[str, ...] = PARAMETERS,
                         shear_damping: bool = True, name: str = "distributed_value",
                         force: SliderForce | None = None) -> ca.Function:
    """(t, x, p) -> f (n x 1): the right-hand side alone, an MX graph.

    The first column of :func:`stage_block_function`, from the same per-node
    local forces and constant matrices without their Jacobians: a Newton-chord
    corrector evaluates residuals with it at a fraction of the block's cost
    (the assembly of the two n_dof x n_dof force Jacobians is most of the
    block).
    """
    st = structure(disc)
    nl, nq, d = len(NODE_COORDINATES), st.consts.shape[1], disc.n_dof
    node = _value_function("node_value", order, shear_damping).map(nq, "serial")
    bnd = _value_function("boundary_value", order, shear_damping, force)
    t, x, pv = ca.MX.sym("t"), ca.MX.sym("x", 2 * d), ca.MX.sym("p", len(order))
    q, s = x[:d], x[d:]
    inv = velocity_function(disc, order, None)(pv)[0]
    qd = inv * s
    B = ca.sparsify(ca.DM(st.B))
    BG = ca.sparsify(ca.DM(st.BG))
    Y = ca.reshape(ca.mtimes(B, q), nl, nq)
    Yd = ca.reshape(ca.mtimes(B, qd), nl, nq)
    E = node(Y, Yd, ca.DM(st.consts), ca.repmat(t, 1, nq), ca.repmat(pv, 1, nq))
    G = bnd(ca.mtimes(BG, q), ca.mtimes(BG, qd), t, pv)
    F = ca.mtimes(B.T, ca.vec(E)) + ca.mtimes(BG.T, G)
    a = _outer_value_function(disc, order)(F, t, pv)
    return ca.Function(name, [t, x, pv], [ca.vertcat(qd, a)], ["t", "x", "p"], ["f"])


@cache
def _outer_value_function(disc: Discretization, order: tuple[str, ...]) -> ca.Function:
    """(F, t, p) -> a: the scaled accelerations of :func:`outer_function` alone."""
    F, t = ca.SX.sym("F", disc.n_dof), ca.SX.sym("t")
    pv, p = _symbolic_in(order)
    return ca.Function("outer_value", [F, t, pv], [_scale_vector(disc, p) * accelerations(disc, t, F, p)])


@cache
def _value_function(kind: str, order: tuple[str, ...], shear_damping: bool,
                    force: SliderForce | None = None) -> ca.Function:
    """The local forces of one node ("node_value") or of the boundary terms, without Jacobians."""
    pv, p = _symbolic_in(order)
    t = ca.SX.sym("t")
    if kind == "node_value":
        nl = len(NODE_COORDINATES)
        Y, Yd, c = ca.SX.sym("Y", nl), ca.SX.sym("Yd", nl), ca.SX.sym("c", 6)
        return ca.Function(kind, [Y, Yd, c, t, pv], [_node_forces(Y, Yd, c, t, p, shear_damping)])
    Y, Yd = ca.SX.sym("Y", 5), ca.SX.sym("Yd", 5)
    return ca.Function(kind, [Y, Yd, t, pv], [_boundary_forces(Y, Yd, t, p, force)])
