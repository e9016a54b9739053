"""Outputs of the distributed rod along the span: deflection weights, modal amplitudes,
displacements, curvature and section forces."""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache

import casadi as ca
import numpy as np
from numpy.polynomial import legendre as npleg

from cranksynth.errors import ParameterError
from cranksynth.rod.distributed.basis import PI, Discretization, discretization, layout
from cranksynth.rod.distributed.lagrangian import kinematics, scales
from cranksynth.rod.distributed.parameters import parameter_vector, symbolic_parameters
from cranksynth.rod.slider import rod_angle

__all__ = ["deflection_weights", "field_function", "fields", "midspan_weights", "modal_weights"]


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
    pv, p = symbolic_parameters()
    sl = layout(disc)
    tau_a, tau_g = scales(p)
    scale = ca.vertcat(tau_a, tau_a * ca.DM.ones(disc.axial_degree - 1), ca.DM.ones(disc.degree - 1),
                       tau_g * ca.DM.ones(disc.degree))
    q, qd = x[sl["q"]], x[sl["qdot"]] / scale
    phi = rod_angle(t, p["xi"], p["omega"], p["offset"])[0]
    f = kinematics(disc.basis.at(np.array(xs)), q, t, p, sl, phi)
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
