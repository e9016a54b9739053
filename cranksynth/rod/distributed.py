"""The distributed-parameter connecting rod of chapter 2 (eqs. 2.51-2.59), discretized.

A viscoelastic Timoshenko-type rod (axial displacement ``u``, transverse
displacement ``v``, bending angle ``theta``) in the frame that rotates with the
rigid-body rod, pinned at the crank pin A (x = 0) and at the slider B (x = 1),
with bearing friction moments at both pins and the slider mass and its viscous
friction as the end condition at x = 1.  Everything is dimensionless as in
section 2.4 (lengths over L, time t = omega_1t t_dim); docs/distributed.md
derives the equations, settles the misprints and reports the validation.

The equations of motion are the Lagrange-d'Alembert equations of the rod
with the exact strains of Chow's theory (2.5)-(2.8), Kelvin-Voigt dissipation
(2.16)-(2.17) (optionally on the shear strain too), the kinetic energy of the
rod, its sections' rotation and the slider, and the bearing and slider
friction as a Rayleigh function (docs/distributed.md section 2, with the
departures from the print).  They are discretized by Ritz-Galerkin in
integrated Legendre polynomials, with the slider's elastic displacement
``delta`` as a coordinate, so ``u(0) = v(0) = 0`` and ``v(1) = -u(1) tan(phi)``
(2.57) hold identically and the mass matrix is constant and block diagonal
(docs/distributed.md sections 2.3 and 3).

State layout (``n = 2 * n_dof``, ``n_dof = axial_degree + 2 * degree - 1``)::

    x = [delta | a (axial_degree-1) | b (degree-1) | g (degree)              positions
         | tau_a delta' | tau_a a' | b' | tau_g g']                          scaled velocities

(``a``, ``b`` the coefficients of u / eta^2 and v, ``g`` the shear force in
units of E I / L^2; docs/distributed.md section 3), with the axial time scale
``tau_a = pi^2 eta`` and the shear-branch time scale
``tau_g = pi^2 eta^2 sqrt(alpha2 alpha3)``: the velocities of the stiff fields
are measured on their own time scales so that the Jacobian's blocks are of
comparable size (the axial frequencies are ~ 1/(pi^2 eta), the second,
shear-dominated Timoshenko spectrum ~ 1/(pi^2 eta^2 sqrt(alpha2 alpha3))).
:func:`layout` returns the slices.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache, cached_property

import casadi as ca
import numpy as np
from numpy.polynomial import legendre as npleg

from cranksynth.errors import ParameterError, check_finite
from cranksynth.rod.slider import SliderForce, check_offset, rod_angle

__all__ = [
    "ETA_MAX", "MODES_MAX", "NODE_COORDINATES", "PARAMETERS", "Discretization", "Structure",
    "boundary_function", "boundary_second_function", "check_parameters", "default_degree",
    "deflection_weights", "discretization",
    "equations", "field_function", "fields", "layout", "mass_matrix", "midspan_weights", "minimum_degree",
    "modal_weights",
    "natural_frequencies", "node_function", "node_second_function",
    "outer_function", "outer_second_function", "parameter_vector", "rhs_function",
    "rhs_jacobian_function", "stage_block_function", "stage_parts_function", "stage_parts_layout",
    "structure", "velocity_function",
]

#: Parameter names, in the order of the parameter vector of :func:`rhs_function`.
#: ``offset`` is the piston-pin offset e/L (:mod:`cranksynth.rod.slider`:
#: sin(phi) = offset - xi sin(Omega t)).
PARAMETERS = ("S", "xi", "mu2", "mu3", "mu4", "omega", "eta", "alpha2", "alpha3", "offset")
#: Largest slenderness eta = sqrt(I/A)/L accepted (L/h ~ 1.4 for a rectangle: beyond any rod).
ETA_MAX = 0.2
#: Largest number of flexural modes a discretization is built for.
MODES_MAX = 24
PI = math.pi


# ---------------------------------------------------------------------------
# Discretization and basis
# ---------------------------------------------------------------------------


def minimum_degree(modes: int) -> int:
    """Smallest transverse polynomial degree accepted for ``modes`` flexural modes.

    Below it the highest requested mode sin(modes pi x) is not represented to
    better than about 1e-3 in frequency (docs/distributed.md, convergence table).
    """
    return 2 * modes + 2


def default_degree(modes: int) -> int:
    """Transverse degree shipped for ``modes`` modes: the first ``modes``
    pinned-pinned Timoshenko frequencies to better than 1e-8 relative
    (tests/test_distributed.py; convergence table in docs/distributed.md)."""
    return 2 * modes + 8


@dataclass(frozen=True)
class Discretization:
    """Polynomial degrees and quadrature of the Ritz-Galerkin discretization.

    Parameters
    ----------
    modes : int
        Number of flexural modes the discretization is meant to resolve, 1..24.
    degree : int
        Polynomial degree of v (theta has degree - 1), >= minimum_degree(modes).
    axial_degree : int
        Polynomial degree of the interior axial functions, 2..degree.
    quadrature : int
        Gauss-Legendre points for the (nonlinear) integrals, >= degree + 2
        (the mass and stiffness integrals are then exact).
    """

    modes: int
    degree: int
    axial_degree: int
    quadrature: int

    def __post_init__(self) -> None:
        for name in ("modes", "degree", "axial_degree", "quadrature"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, (int, np.integer)):
                raise ParameterError(name, val, "an integer")
        if not 1 <= self.modes <= MODES_MAX:
            raise ParameterError("modes", self.modes, f"an integer in [1, {MODES_MAX}]")
        lo = minimum_degree(self.modes)
        if self.degree < lo:
            raise ParameterError("degree", self.degree, f">= {lo} for modes={self.modes}",
                                 "the discretization is too coarse for the requested modes")
        if not 2 <= self.axial_degree <= self.degree:
            raise ParameterError("axial_degree", self.axial_degree, f"an integer in [2, {self.degree}]")
        if self.quadrature < self.degree + 2:
            raise ParameterError("quadrature", self.quadrature, f">= degree + 2 = {self.degree + 2}")

    @property
    def n_dof(self) -> int:
        """Generalized coordinates: 1 + (axial_degree - 1) + (degree - 1) + degree."""
        return self.axial_degree + 2 * self.degree - 1

    @property
    def n_state(self) -> int:
        return 2 * self.n_dof

    @cached_property
    def basis(self) -> _Basis:
        return _Basis.build(self.degree, self.axial_degree, self.quadrature)


def discretization(modes: int | Discretization, degree: int | None = None, axial_degree: int | None = None,
                   quadrature: int | None = None) -> Discretization:
    """The discretization for ``modes`` flexural modes (defaults: the shipped one).

    Defaults: ``degree = default_degree(modes)``, ``axial_degree = degree``,
    ``quadrature = ceil(1.5 degree) + 4``.  A :class:`Discretization` passes through.
    """
    if isinstance(modes, Discretization):
        return modes
    if isinstance(modes, bool) or not isinstance(modes, (int, np.integer)):
        raise ParameterError("modes", modes, f"an integer in [1, {MODES_MAX}]")
    if not 1 <= modes <= MODES_MAX:
        raise ParameterError("modes", modes, f"an integer in [1, {MODES_MAX}]")
    deg = default_degree(int(modes)) if degree is None else degree
    ax = deg if axial_degree is None else axial_degree
    nq = (math.ceil(1.5 * deg) + 4) if quadrature is None else quadrature
    return Discretization(int(modes), deg, ax, nq)


def _legendre_values(m_max: int, xi: np.ndarray, deriv: int = 0) -> np.ndarray:
    """(m_max + 1, len(xi)) values of d^deriv/dxi^deriv P_m(xi), m = 0..m_max."""
    out = np.empty((m_max + 1, xi.size))
    for m in range(m_max + 1):
        c = np.zeros(m + 1)
        c[m] = 1.0
        out[m] = npleg.legval(xi, npleg.legder(c, deriv) if deriv else c)
    return out


def _integrated(kmax: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """L_k(x) = int_0^x P_{k-1}(2s - 1) ds = (P_k - P_{k-2})(2x-1) / (2 (2k-1)), k = 2..kmax.

    Returns values, first and second x-derivatives, each (kmax - 1, len(x)).
    """
    xi = 2.0 * x - 1.0
    P = _legendre_values(kmax, xi)
    dP = _legendre_values(kmax, xi, 1)
    ks = np.arange(2, kmax + 1)
    val = np.array([(P[k] - P[k - 2]) / (2.0 * (2 * k - 1)) for k in ks]).reshape(len(ks), x.size)
    d1 = np.array([P[k - 1] for k in ks]).reshape(len(ks), x.size)
    d2 = np.array([2.0 * dP[k - 1] for k in ks]).reshape(len(ks), x.size)
    return val, d1, d2


@dataclass(frozen=True)
class _Basis:
    """Basis functions at the quadrature nodes and the constant mass blocks."""

    degree: int
    axial_degree: int
    x: np.ndarray            # nodes in (0, 1)
    w: np.ndarray            # weights (sum 1)
    end_coef: np.ndarray     # e_v = x - sum_k end_coef[k] L_k, k = 2..degree
    end_coef_u: np.ndarray   # e_u likewise with k = 2..axial_degree
    ev: np.ndarray
    dev: np.ndarray
    eu: np.ndarray
    deu: np.ndarray
    Lv: np.ndarray           # (degree-1, nq)
    dLv: np.ndarray
    d2Lv: np.ndarray
    La: np.ndarray           # (axial_degree-1, nq)
    dLa: np.ndarray
    P: np.ndarray            # (degree, nq): P_m(2x-1), m < degree
    dP: np.ndarray           # d/dx
    Mv: np.ndarray           # int L_j L_k, (degree-1)^2
    Ma: np.ndarray           # (axial_degree-1)^2
    ev2: float               # int e_v^2
    eu2: float               # int e_u^2

    @staticmethod
    def build(degree: int, axial_degree: int, nq: int) -> _Basis:
        t, wt = npleg.leggauss(nq)
        x, w = 0.5 * (t + 1.0), 0.5 * wt
        Lv, dLv, d2Lv = _integrated(degree, x)
        Mv = (Lv * w) @ Lv.T
        # end functions: x minus its L2 projection on each field's interior functions (exact:
        # nq >= degree + 2), so that the mass matrix has no end/interior coupling
        na = axial_degree - 1
        coef = np.linalg.solve(Mv, (Lv * w) @ x)
        coef_u = np.linalg.solve(Mv[:na, :na], (Lv[:na] * w) @ x)
        ev, dev = x - coef @ Lv, 1.0 - coef @ dLv
        eu, deu = x - coef_u @ Lv[:na], 1.0 - coef_u @ dLv[:na]
        P = _legendre_values(degree - 1, t)
        dP = 2.0 * _legendre_values(degree - 1, t, 1)
        return _Basis(degree, axial_degree, x, w, coef, coef_u, ev, dev, eu, deu, Lv, dLv, d2Lv, Lv[:na],
                      dLv[:na], P, dP, Mv, Mv[:na, :na], float(w @ (ev * ev)), float(w @ (eu * eu)))

    def at(self, xs: np.ndarray) -> dict[str, np.ndarray]:
        """Basis values at arbitrary positions xs in [0, 1] (for the field helpers)."""
        xs = np.atleast_1d(np.asarray(xs, float))
        Lv, dLv, d2Lv = _integrated(self.degree, xs)
        t = 2.0 * xs - 1.0
        return {"x": xs, "Lv": Lv, "dLv": dLv, "d2Lv": d2Lv, "La": Lv[:self.axial_degree - 1],
                "dLa": dLv[:self.axial_degree - 1],
                "ev": xs - self.end_coef @ Lv, "dev": 1.0 - self.end_coef @ dLv,
                "eu": xs - self.end_coef_u @ Lv[:self.axial_degree - 1],
                "deu": 1.0 - self.end_coef_u @ dLv[:self.axial_degree - 1],
                "P": _legendre_values(self.degree - 1, t),
                "dP": 2.0 * _legendre_values(self.degree - 1, t, 1)}


def layout(modes: int | Discretization) -> dict[str, slice]:
    """Slices of the state vector: ``delta, a, b, g`` (positions) and
    ``delta_dot, a_dot, b_dot, g_dot`` (velocities, the stiff ones scaled by
    tau_a = pi^2 eta and tau_g = pi^2 eta^2 sqrt(alpha2 alpha3)); also ``q``
    (all positions), ``qdot`` (all velocities), ``axial`` and ``transverse``
    index arrays (as slices of q; the velocities are offset by n_dof)."""
    d = discretization(modes)
    na, nb, ng = d.axial_degree - 1, d.degree - 1, d.degree
    o = [0, 1, 1 + na, 1 + na + nb, 1 + na + nb + ng]
    n = d.n_dof
    s = {"delta": slice(o[0], o[1]), "a": slice(o[1], o[2]), "b": slice(o[2], o[3]), "g": slice(o[3], o[4])}
    for k in list(s):
        s[k + "_dot"] = slice(s[k].start + n, s[k].stop + n)
    s["q"], s["qdot"] = slice(0, n), slice(n, 2 * n)
    s["axial"], s["transverse"] = slice(0, o[2]), slice(o[2], o[4])
    return s


# ---------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------


def check_parameters(p_values: Mapping[str, float]) -> dict[str, float]:
    """Validate numeric parameters; return them as floats.

    Ranges: S >= 0; 0 <= xi < 1; mu2, mu3, mu4 >= 0; omega >= 0;
    0 < eta <= 0.2; alpha2 > 0; alpha3 > 0; |offset| < 1 - xi (``offset`` may be
    left out: 0, a centred guide).

    Raises
    ------
    ParameterError
        Naming the first offending parameter.
    """
    if not isinstance(p_values, Mapping):
        raise ParameterError("p", p_values, f"a mapping with keys {PARAMETERS}")
    missing = [k for k in PARAMETERS if k not in p_values and k != "offset"]
    if missing:
        raise ParameterError(missing[0], None, "a value (required key of p)")
    # the pin offset is the one optional key: a centred guide unless given
    out = {k: check_finite(k, p_values.get(k, 0.0)) for k in PARAMETERS}
    for k in ("S", "mu2", "mu3", "mu4", "omega"):
        if out[k] < 0:
            raise ParameterError(k, p_values[k], ">= 0")
    if not 0.0 <= out["xi"] < 1.0:
        raise ParameterError("xi", p_values["xi"], "[0, 1)")
    if not 0.0 < out["eta"] <= ETA_MAX:
        raise ParameterError("eta", p_values["eta"], f"(0, {ETA_MAX}]",
                             "eta = sqrt(I/A)/L is the slenderness of a rod")
    for k in ("alpha2", "alpha3"):
        if out[k] <= 0:
            raise ParameterError(k, p_values[k], "> 0")
    check_offset(out["offset"], out["xi"])
    return out


def parameter_vector(p_values: Mapping[str, float]) -> np.ndarray:
    """Validated numeric parameter vector in the order of :data:`PARAMETERS`."""
    v = check_parameters(p_values)
    return np.array([v[k] for k in PARAMETERS])


def _symbolic_parameters() -> tuple[ca.SX, dict[str, ca.SX]]:
    pv = ca.SX.sym("p", len(PARAMETERS))
    return pv, {k: pv[i] for i, k in enumerate(PARAMETERS)}


# ---------------------------------------------------------------------------
# The Lagrangian
# ---------------------------------------------------------------------------


def _atan_minus_identity(z: ca.SX, below: float = 0.2, terms: int = 12) -> ca.SX:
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
class _Fields:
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


def _fields(B: dict | _Basis, q: ca.SX, t: ca.SX, p: Mapping[str, ca.SX], sl: dict[str, slice],
            phi: ca.SX) -> _Fields:
    """u, v, theta and the strains at the points of basis ``B`` (nodes or arbitrary xs)."""
    get = (lambda k: getattr(B, k)) if isinstance(B, _Basis) else B.__getitem__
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
    gamma = _atan_minus_identity(z) - vx * ux / (1 + ux) + vx_end + a2e * Pg
    return _Fields(u, ux, v, vx, theta, thetax, theta0, theta1, e0, gamma)


@dataclass(frozen=True)
class _Mechanics:
    T: ca.SX
    V: ca.SX
    R: ca.SX


def _mechanics(disc: Discretization, q: ca.SX, qd: ca.SX, t: ca.SX, p: Mapping[str, ca.SX],
               shear_damping: bool) -> _Mechanics:
    """Kinetic energy T, strain energy V and Rayleigh function R, all divided by E A L eta^2."""
    B = disc.basis
    sl = layout(disc)
    S, xi, mu2, mu3, mu4, Om = (p[k] for k in ("S", "xi", "mu2", "mu3", "mu4", "omega"))
    eta2 = p["eta"] ** 2
    phi, phid, _ = rod_angle(t, xi, Om, p["offset"])

    def dt(expr: ca.SX) -> ca.SX:
        return ca.jtimes(expr, q, qd) + ca.jacobian(expr, t)

    f = _fields(B, q, t, p, sl, phi)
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
    return _Mechanics(T, V, R)


def _scales(p: Mapping[str, ca.SX]) -> tuple[ca.SX, ca.SX]:
    """(tau_a, tau_g): the axial and shear-branch time scales of the scaled velocities."""
    return PI**2 * p["eta"], PI**2 * p["eta"] ** 2 * ca.sqrt(p["alpha2"] * p["alpha3"])


def _generalized_forces(disc: Discretization, t: ca.SX, q: ca.SX, qd: ca.SX, p: Mapping[str, ca.SX],
                        shear_damping: bool) -> ca.SX:
    """F in M(p) q'' = F(t, q, q', p) for the coordinates (delta, a, b, g)."""
    m = _mechanics(disc, q, qd, t, p, shear_damping)
    pq = ca.gradient(m.T, qd)
    return (ca.gradient(m.T, q) - ca.gradient(m.V, q) - ca.gradient(m.R, qd)
            - ca.jtimes(pq, q, qd) - ca.jacobian(pq, t))


def _delta_mass(disc: Discretization, t: ca.SX, p: Mapping[str, ca.SX]) -> ca.SX:
    """The slider coordinate's mass pi^4 eta^4 (cos^2 phi int e_u^2 + sin^2 phi int e_v^2 + S)."""
    B = disc.basis
    phi = rod_angle(t, p["xi"], p["omega"], p["offset"])[0]
    return PI**4 * p["eta"] ** 4 * (ca.cos(phi) ** 2 * B.eu2 + ca.sin(phi) ** 2 * B.ev2 + p["S"])


def _accelerations(disc: Discretization, t: ca.SX, F: ca.SX, p: Mapping[str, ca.SX]) -> ca.SX:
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
def _force_function(disc: Discretization, shear_damping: bool) -> ca.Function:
    """F(t, q, q', p) as a Function: the Lagrangian is differentiated with respect to
    independent symbols once per discretization, then called on the caller's expressions."""
    qs, qds = ca.SX.sym("q", disc.n_dof), ca.SX.sym("qd", disc.n_dof)
    ts = ca.SX.sym("t")
    psym, pd = _symbolic_parameters()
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
    tau_a, tau_g = _scales(p)
    scale = ca.vertcat(tau_a, tau_a * ca.DM.ones(disc.axial_degree - 1), ca.DM.ones(disc.degree - 1),
                       tau_g * ca.DM.ones(disc.degree))
    q = x[sl["q"]]
    s = x[sl["qdot"]]
    qd = s / scale
    Ffun = _force_function(disc, shear_damping)
    pvec = ca.vertcat(*[p[k] for k in PARAMETERS])
    F = Ffun(t, q, qd, pvec)
    if force is not None:
        F = F + ca.vertcat(_slider_load(t, p, force), ca.SX.zeros(n - 1))
    if form == "explicit":
        return ca.vertcat(qd, scale * _accelerations(disc, t, F, p))
    eta2 = p["eta"] ** 2
    rows = ca.vertcat(1 / eta2 * ca.DM.ones(disc.axial_degree), ca.DM.ones(disc.degree - 1),
                      1 / (p["alpha2"] * eta2) * ca.DM.ones(disc.degree))
    Mq = mass_matrix(disc, t, p)
    Mv = ca.mtimes([ca.diag(rows), Mq, ca.diag(1 / scale)])
    M = ca.diagcat(ca.SX.eye(n), Mv)
    return M, ca.vertcat(qd, rows * F)


# ---------------------------------------------------------------------------
# Cached numeric functions
# ---------------------------------------------------------------------------


@cache
def rhs_function(disc: Discretization, shear_damping: bool = True,
                 force: SliderForce | None = None) -> ca.Function:
    """Cached ``f(t, x, p) -> xdot`` with p the vector in :data:`PARAMETERS` order."""
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", disc.n_state)
    pv, pd = _symbolic_parameters()
    f = equations(t, x, pd, disc, shear_damping=shear_damping, force=force)
    return ca.Function("distributed_rhs", [t, x, pv], [f],
                       ["t", "x", "p"], ["xdot"])


@cache
def rhs_jacobian_function(disc: Discretization, shear_damping: bool = True,
                          force: SliderForce | None = None) -> ca.Function:
    """Cached ``(t, x, p) -> (xdot, df/dx)``."""
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", disc.n_state)
    pv, pd = _symbolic_parameters()
    f = equations(t, x, pd, disc, shear_damping=shear_damping, force=force)
    return ca.Function("distributed_rhs_jac", [t, x, pv], [f, ca.jacobian(f, x)], ["t", "x", "p"],
                       ["xdot", "A"])


# ---------------------------------------------------------------------------
# Structured evaluation: per-node functions and constant matrices
# ---------------------------------------------------------------------------
#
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
    (weight included); the same strains and energies as :func:`_mechanics`."""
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
    gamma = _atan_minus_identity(z, 0.05, 6) - vx * ux / (1 + ux) + vx_end + a2e * pg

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
    h = _atan_minus_identity(z, 0.05, 6) - vx * ux / (1 + ux)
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


def _slider_load(t: ca.SX, p: Mapping[str, ca.SX], force: SliderForce | None) -> ca.SX:
    """The slider force's generalized force on delta, -pi^4 eta^2 f(Omega t) (0 without one).

    f is the force in units of rho A L^2 omega_1t^2, positive towards the crank
    (-x): its virtual work -f delta X_B on X_B = Z + eta^2 delta, divided like the
    Lagrangian by E A L eta^2 (rho A L^2 omega_1t^2 / (E A eta^2) = pi^4).
    """
    if force is None:
        return ca.SX(0)
    return -PI**4 * p["eta"] ** 2 * force.expression(p["omega"] * t)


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
    return E + ca.vertcat(_slider_load(t, p, force), ca.SX.zeros(4))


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
    a = scale * M^-1 F (linear in F: the block inverse of :func:`_accelerations`)."""
    F, t = ca.SX.sym("F", disc.n_dof), ca.SX.sym("t")
    pv, p = _symbolic_in(order)
    a = _scale_vector(disc, p) * _accelerations(disc, t, F, p)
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
    aF = ca.jacobian(_scale_vector(disc, p) * _accelerations(disc, t, F, p), F)
    Z = ca.SX.sym("Z", disc.n_dof, disc.n_dof)
    # a Function of (t, p, Z) only: CasADi refuses it if da/dF still held F
    return ca.Function(name, [t, pv, Z],
                       [ca.densify(ca.gradient(ca.sum1(ca.sum2(Z * aF)), ca.vertcat(t, pv)))])


def _scale_vector(disc: Discretization, p: Mapping) -> ca.SX:
    """The velocity scaling (tau_a on the axial, tau_g on the shear coordinates, 1 on b)."""
    tau_a, tau_g = _scales(p)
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
    return ca.Function("outer_value", [F, t, pv], [_scale_vector(disc, p) * _accelerations(disc, t, F, p)])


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


def natural_frequencies(p_values: Mapping[str, float], modes: int | Discretization, kind: str = "all", *,
                        degree: int | None = None, axial_degree: int | None = None) -> np.ndarray:
    """Natural frequencies of the rod at rest (xi = Omega = 0, no damping), in units of omega_1t.

    The linearization at rest decouples into the transverse (Timoshenko,
    pinned-pinned) and the axial (fixed bar with the end mass S) problems.

    Parameters
    ----------
    p_values : mapping
        Numeric parameters (:data:`PARAMETERS`); only S, eta, alpha2, alpha3
        matter (xi, Omega and the damping are set to zero here).
    modes : int or Discretization
        Number of frequencies returned per kind (and the discretization).
    kind : {"all", "transverse", "axial"}
        ``"transverse"``: the ``modes`` lowest frequencies of the transverse
        block (flexural ones, n^2 (1 - O(eta^2)); for very stubby rods the
        shear branch can enter); ``"axial"``: the ``modes`` lowest axial ones
        (beta_k / (pi^2 eta) with beta tan(beta) = 1/S); ``"all"``: both, merged.

    Returns
    -------
    ndarray, sorted ascending.

    Raises
    ------
    ParameterError
        Bad parameters or kind; a discretization that does not hold ``modes``
        frequencies of the requested kind.

    Examples
    --------
    >>> from cranksynth.rod.distributed import natural_frequencies
    >>> p = dict(S=0.5, xi=0, mu2=0, mu3=0, mu4=0, omega=0, eta=1e-3, alpha2=3.1, alpha3=1.0)
    >>> [round(float(w), 4) for w in natural_frequencies(p, 2, "transverse")]
    [1.0, 3.9997]
    """
    disc = discretization(modes, degree, axial_degree)
    if kind not in ("all", "transverse", "axial"):
        raise ParameterError("kind", kind, "'all', 'transverse' or 'axial'")
    pv = dict(check_parameters(p_values))
    pv.update(xi=0.0, omega=0.0, mu2=0.0, mu3=0.0, mu4=0.0)
    A = np.array(rhs_jacobian_function(disc)(0.0, np.zeros(disc.n_state), parameter_vector(pv))[1])
    sl = layout(disc)
    n = disc.n_dof
    out = []
    for k in ("transverse", "axial"):
        if kind not in (k, "all"):
            continue
        idx = np.r_[np.arange(n)[sl[k]], n + np.arange(n)[sl[k]]]
        lam = np.linalg.eigvals(A[np.ix_(idx, idx)])
        w = np.sort(np.abs(lam.imag[lam.imag > 0]))
        if k == "axial" and w.size < disc.modes or k == "transverse" and w.size < disc.modes:
            raise ParameterError("modes", disc.modes, f"<= {w.size} {k} frequencies for {disc}",
                                 "the discretization is too coarse for the requested modes")
        out.append(w[:disc.modes])
    return np.sort(np.concatenate(out))


# ---------------------------------------------------------------------------
# Output helpers (deflection, curvature, forces along the rod)
# ---------------------------------------------------------------------------


def deflection_weights(modes: int | Discretization, xs) -> tuple[np.ndarray, np.ndarray]:
    """Weights of the transverse deflection at positions ``xs`` (in [0, 1]).

    ``v(xs, t) = Wb @ x[b] - eta^2 sin(phi(t)) x[delta] we`` (the second term is
    the slider's share, O(eta^2 xi u)).

    Returns
    -------
    Wb : ndarray, shape (len(xs), degree - 1)
    we : ndarray, shape (len(xs),)
    """
    d = discretization(modes)
    xs = np.atleast_1d(np.asarray(xs, float))
    if xs.ndim != 1 or np.any(~np.isfinite(xs)) or np.any(xs < 0) or np.any(xs > 1):
        raise ParameterError("xs", xs, "positions in [0, 1]")
    b = d.basis.at(xs)
    return b["Lv"].T.copy(), b["ev"].copy()


def midspan_weights(modes: int | Discretization) -> tuple[np.ndarray, float]:
    """:func:`deflection_weights` at x = 1/2: ``v_mid = wb @ x[b] - eta^2 sin(phi) x[delta] we``."""
    Wb, we = deflection_weights(modes, [0.5])
    return Wb[0], float(we[0])


def modal_weights(modes: int | Discretization, n: int = 1, points: int = 96) -> tuple[np.ndarray, float]:
    """Weights of the modal amplitude ``q_n(t) = 2 int_0^1 v(x, t) sin(n pi x) dx``.

    ``q_1`` is what the single-mode models (4.21) and (4.14)-Galerkin call v:
    ``q_n = wb @ x[b] - eta^2 sin(phi) x[delta] we``.  Gauss rule with ``points``
    nodes (exact to rounding for degree <= 60).
    """
    d = discretization(modes)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError("n", n, "a positive integer")
    t, wt = npleg.leggauss(points)
    xs, w = 0.5 * (t + 1.0), 0.5 * wt
    Wb, we = deflection_weights(d, xs)
    s = 2.0 * w * np.sin(n * PI * xs)
    return s @ Wb, float(s @ we)


@cache
def field_function(disc: Discretization, xs: tuple[float, ...], shear_damping: bool = True) -> ca.Function:
    """(t, x, p) -> (u, v, theta, curvature, axial_force, shear_force) at the positions ``xs``
    (one time; parameters in the order of :data:`PARAMETERS`): the SX Function behind :func:`fields`."""
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", disc.n_state)
    pv, p = _symbolic_parameters()
    sl = layout(disc)
    tau_a, tau_g = _scales(p)
    scale = ca.vertcat(tau_a, tau_a * ca.DM.ones(disc.axial_degree - 1), ca.DM.ones(disc.degree - 1),
                       tau_g * ca.DM.ones(disc.degree))
    q, qd = x[sl["q"]], x[sl["qdot"]] / scale
    phi = rod_angle(t, p["xi"], p["omega"], p["offset"])[0]
    f = _fields(disc.basis.at(np.array(xs)), q, t, p, sl, phi)
    eta2 = p["eta"] ** 2
    e0d = ca.jtimes(f.e0, q, qd) + ca.jacobian(f.e0, t)
    axial = (f.e0 + 2 * p["mu2"] * e0d) / eta2
    shear = f.gamma / (p["alpha2"] * eta2)
    if shear_damping:
        shear += 2 * p["mu2"] * (ca.jtimes(f.gamma, q, qd) + ca.jacobian(f.gamma, t)) / (p["alpha2"] * eta2)
    return ca.Function("distributed_fields", [t, x, pv], [f.u, f.v, f.theta, f.thetax, axial, shear],
                       ["t", "x", "p"], ["u", "v", "theta", "curvature", "axial_force", "shear_force"])


def fields(xs, t: float, state, p_values: Mapping[str, float], modes: int | Discretization,
           shear_damping: bool = True) -> dict[str, np.ndarray]:
    """Displacements, curvature and section forces along the rod at time t.

    Parameters
    ----------
    xs : array_like
        Positions x/L in [0, 1].
    t : float
        Dimensionless time omega_1t t.
    state : array_like
        State vector (layout of the module docstring).
    p_values : mapping
        Numeric parameters (:data:`PARAMETERS`).

    Returns
    -------
    dict of ndarray (each len(xs))
        ``u``, ``v`` (over L), ``theta`` [rad], ``curvature`` theta_x (times
        1/L: the bending moment is E I curvature / L, the bending stress at the
        fibre distance c is E c curvature / L), ``axial_force`` N L^2/(E I)
        (Kelvin-Voigt part included; N / A is the axial stress) and
        ``shear_force`` Q L^2/(E I).
    """
    d = discretization(modes)
    xs_arr = np.atleast_1d(np.asarray(xs, float))
    if xs_arr.ndim != 1 or np.any(~np.isfinite(xs_arr)) or np.any(xs_arr < 0) or np.any(xs_arr > 1):
        raise ParameterError("xs", xs, "positions in [0, 1]")
    x = np.asarray(state, float).ravel()
    if x.size != d.n_state:
        raise ParameterError("state", f"array of length {x.size}", f"length {d.n_state}")
    out = field_function(d, tuple(float(v) for v in xs_arr), bool(shear_damping))(
        float(t), x, parameter_vector(p_values))
    names = ("u", "v", "theta", "curvature", "axial_force", "shear_force")
    return {k: np.array(o).ravel() for k, o in zip(names, out, strict=True)}
