"""Exact derivatives of periodic orbits, multipliers and special points.

Everything follows from the implicit function theorem on the condensed
collocation system (NUMERICS.md, "Sensitivities"):

* orbit sensitivities: with the mesh recursion
  ``dx_j+1 = Phi_j dx_j + G_j dp`` and periodicity, ``dx_0/dp = (I - M)^-1 s_N``
  and ``dK_j/dp = -(B_j dx_j/dp + E_j)``;
* derivatives of any smooth scalar g(M) of the monodromy (trace, determinant,
  the test functions, the Jury margins): ``M = L_j Phi_j P_j`` for every
  interval, so ``dg = sum_j <W_j, dPhi_j>`` with ``W_j = L_j^T (dg/dM) P_j^T``,
  and ``dPhi_j = -h_j Bmat RK_j^-1 (dRx_j - dRK_j B_j)``.  The contraction
  with the second derivatives of the stage residual is one reverse-mode
  CasADi evaluation per interval (``_second_function``), exact, no finite
  differences;
* the location of a special point: ``E = [G; psi] = 0`` in (X, Omega), so
  ``dOmega*/dp`` comes from a 3 x 3 condensed solve.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from . import floquet
from ._compile import compiled
from .collocation import Linearization, System, stage_residual
from .model import NP, NX


@cache
def _second_function(variant: str, ncol: int) -> ca.Function:
    """(x, K, tau, h, p, k, Lam, Gam) -> grad_z [Lam : Rx - Gam : RK], z = (x, K, p)."""
    xj, K, tau, h, p, k, R = stage_residual(variant, ncol)
    m2 = NX * ncol
    Lam = ca.SX.sym("Lam", m2, NX)
    Gam = ca.SX.sym("Gam", m2, m2)
    phi = ca.sum1(ca.sum2(Lam * ca.jacobian(R, xj))) - ca.sum1(ca.sum2(Gam * ca.jacobian(R, K)))
    z = ca.vertcat(xj, K, p)
    fun = ca.Function(f"second_{variant}_{ncol}", [xj, K, tau, h, p, k, Lam, Gam],
                      [ca.densify(ca.gradient(phi, z))])
    return compiled(fun)


@cache
def _second_mapped(variant: str, ncol: int, ntst: int) -> ca.Function:
    return _second_function(variant, ncol).map(f"second_{ntst}", "serial", ntst, [4, 5], [])


@dataclass(frozen=True)
class MonodromyPartials:
    """Partial derivatives of a scalar g(M) with the other unknowns held fixed.

    Attributes
    ----------
    gx : (N, 2)    dg/dx_j
    gK : (N, 2m)   dg/dK_j
    gp : (NP,)     dg/dp (explicit)
    """

    gx: np.ndarray
    gK: np.ndarray
    gp: np.ndarray


def suffix_products(Phi: np.ndarray) -> np.ndarray:
    """L_j = Phi_N-1 ... Phi_j+1 for j = 0..N-1 (L_N-1 = I)."""
    N, n, _ = Phi.shape
    out = np.empty((N, n, n))
    acc = np.eye(n)
    for j in range(N - 1, -1, -1):
        out[j] = acc
        acc = acc @ Phi[j]
    return out


def monodromy_partials(system: System, lin: Linearization, x: np.ndarray, K: np.ndarray,
                       p: np.ndarray, dgdM: np.ndarray) -> MonodromyPartials:
    """Partials of a scalar g(M) given ``dgdM = dg/dM`` (2 x 2) at M.

    Exact: contracts the second derivatives of the stage residuals with the
    adjoint weights of the transfer-matrix product.
    """
    N, m2 = system.ntst, NX * system.ncol
    Ps = floquet.cumulative_products(lin.Phi)[:-1]           # P_j = Phi_j-1 ... Phi_0
    Ls = suffix_products(lin.Phi)
    W = np.transpose(Ls, (0, 2, 1)) @ dgdM[None] @ np.transpose(Ps, (0, 2, 1))
    hBW = system.mesh.h[:, None, None] * (system.Bmat.T[None] @ W)     # (N, 2m, 2)
    Lam = np.linalg.solve(np.transpose(lin.RK, (0, 2, 1)), hBW)       # RK^-T (h B^T W)
    Gam = Lam @ np.transpose(lin.B, (0, 2, 1))                        # (N, 2m, 2m)
    F = _second_mapped(system.variant, system.ncol, N)
    # mapped inputs are the per-interval matrices side by side
    Lam_in = np.concatenate(list(Lam), axis=1)
    Gam_in = np.concatenate(list(Gam), axis=1)
    g = np.asarray(F(x.T, K.T, system.mesh.tau[None, :], system.mesh.h[None, :], p, system.k,
                     Lam_in, Gam_in))                               # (16, N)
    g = -g.T
    return MonodromyPartials(gx=g[:, :NX], gK=g[:, NX:NX + m2], gp=g[:, NX + m2:].sum(axis=0))


def _cof(M: np.ndarray) -> np.ndarray:
    """Cofactor matrix: d det(M)/dM for 2 x 2."""
    return np.array([[M[1, 1], -M[1, 0]], [-M[0, 1], M[0, 0]]])


def dgdM(kind: str, M: np.ndarray) -> np.ndarray:
    """dg/dM for g in {"trace", "det", "LP", "PD"} (2 x 2 monodromy)."""
    eye = np.eye(NX)
    if kind == "trace":
        return eye
    if kind == "det":
        return _cof(M)
    if kind == "LP":      # det(M - I)
        return _cof(M - eye)
    if kind == "PD":      # det(M + I)
        return _cof(M + eye)
    raise ValueError(f"unknown monodromy function {kind!r}")


@dataclass(frozen=True)
class Condensed:
    """Affine maps of the mesh states under a Newton-type correction.

    dx_j = Ps[j] dx_0 + q[j] + S[j] dp  (q: the residual part, S: (N+1, 2, NP))
    """

    Ps: np.ndarray
    q: np.ndarray
    S: np.ndarray


def condense(lin: Linearization) -> Condensed:
    c = np.concatenate([lin.c[:, :, None], lin.G], axis=2)
    Ps, Q = floquet.affine_prefix(lin.Phi, c)
    return Condensed(Ps=Ps, q=Q[:, :, 0], S=Q[:, :, 1:])


def row(lin: Linearization, cond: Condensed, part: MonodromyPartials):
    """Linearization of g along a Newton correction: dg = g0 + a . dx_0 + b . dp.

    Returns (g_affine_constant, a (2,), b (NP,)) where the constant collects
    the residual terms (zero at a converged point).
    """
    # effective mesh-state weights after eliminating the stages
    wx = part.gx - np.einsum("jm,jmn->jn", part.gK, lin.B)          # (N, 2)
    a = np.einsum("jn,jnk->k", wx, cond.Ps[:-1])
    const = float(np.einsum("jn,jn->", wx, cond.q[:-1]) - np.einsum("jm,jm->", part.gK, lin.a))
    b = (np.einsum("jn,jnp->p", wx, cond.S[:-1]) - np.einsum("jm,jmp->p", part.gK, lin.E)
         + part.gp)
    return const, a, b


def state_sensitivities(lin: Linearization, cond: Condensed | None = None):
    """dx_j/dp (N, 2, NP) and dK_j/dp (N, 2m, NP) at a converged orbit (IFT)."""
    cond = cond or condense(lin)
    M = cond.Ps[-1]
    dx0 = np.linalg.solve(np.eye(NX) - M, cond.S[-1])                 # (2, NP)
    dx = cond.Ps[:-1] @ dx0[None] + cond.S[:-1]
    dK = -(lin.B @ dx + lin.E)
    return dx, dK


def total_derivative(lin: Linearization, cond: Condensed, part: MonodromyPartials) -> np.ndarray:
    """dg/dp along the solution manifold (all NP parameters)."""
    M = cond.Ps[-1]
    _, a, b = row(lin, cond, part)
    dx0 = np.linalg.solve(np.eye(NX) - M, cond.S[-1])
    return a @ dx0 + b



def orbit_linearization(orbit):
    """(system, lin, x, K, p) at a converged PeriodicOrbit."""
    from .collocation import _system

    d = orbit.design
    system = _system(d.variant, orbit.ncol, orbit.ntst, orbit.k)
    x = orbit.mesh_x[:-1]
    K = orbit.stages.reshape(orbit.ntst, -1)
    p = np.array(d.vector(orbit.omega))
    return system, system.linearize(x, K, p), x, K, p


def monodromy_function_gradient(orbit, kind: str) -> np.ndarray:
    """d g(M) / dp along the orbit family, g in {"trace", "det", "LP", "PD"}.

    Returns an array over the model parameters (S, xi, mu2, mu3, mu4, omega).
    """
    system, lin, x, K, p = orbit_linearization(orbit)
    cond = condense(lin)
    part = monodromy_partials(system, lin, x, K, p, dgdM(kind, cond.Ps[-1]))
    return total_derivative(lin, cond, part)


def special_point_gradient(point) -> np.ndarray:
    """dOmega*/dp of a located LP or PD (p = S, xi, mu2, mu3, mu4; omega entry 0).

    The point solves E = [G; psi] = 0 in (X, Omega); by the implicit function
    theorem [[M - I, s_Omega], [a, b_Omega]] [dx_0; dOmega] = -[s_p; b_p].
    """
    orb = point.orbit
    system, lin, x, K, p = orbit_linearization(orb)
    cond = condense(lin)
    M = cond.Ps[-1]
    part = monodromy_partials(system, lin, x, K, p, dgdM(point.kind, M))
    _, a, b = row(lin, cond, part)
    A = np.zeros((3, 3))
    A[:2, :2] = M - np.eye(NX)
    A[:2, 2] = cond.S[-1][:, NP - 1]
    A[2, :2] = a
    A[2, 2] = b[NP - 1]
    rhs = -np.vstack([cond.S[-1], b[None, :]])          # (3, NP)
    sol = np.linalg.solve(A, rhs)
    g = sol[2].copy()
    g[NP - 1] = 0.0
    return g


def harmonic_weights(mesh_tau: np.ndarray, mesh_h: np.ndarray, ncol: int, n: int):
    """Weights with c_n = sum_j alpha_j v(tau_j) + sum_jl beta_jl K_jl[v].

    The same Gauss quadrature as :meth:`PeriodicOrbit.harmonics` written as a
    linear functional of the mesh states and stages.
    """
    from .collocation import _quadrature

    nq = ncol + 8 + int(np.ceil(2 * n / len(mesh_h)))
    s, w, W = _quadrature(ncol, nq)
    tau = mesh_tau[:, None] + s[None, :] * mesh_h[:, None]
    e = np.exp(-2j * np.pi * n * tau) * (w[None, :] * mesh_h[:, None])     # (N, q)
    return e.sum(axis=1), mesh_h[:, None] * (e @ W)


def harmonic_gradient(orbit, n: int) -> tuple[float, np.ndarray]:
    """Amplitude 2|c_n| of the n-th harmonic and its gradient over p.

    c_n is linear in the mesh states and stages (the same quadrature as
    :meth:`PeriodicOrbit.harmonics`), so dc_n/dp follows from the state
    sensitivities exactly.
    """
    if n < 1:
        raise ValueError("n must be >= 1")
    system, lin, x, K, p = orbit_linearization(orbit)
    dx, dK = state_sensitivities(lin)
    N, m = orbit.ntst, orbit.ncol
    alpha, beta = harmonic_weights(orbit.mesh_tau, orbit.mesh_h, m, n)
    K0 = K.reshape(N, m, NX)[:, :, 0]
    c = np.sum(alpha * x[:, 0]) + np.sum(beta * K0)
    dK0 = dK.reshape(N, m, NX, -1)[:, :, 0, :]
    dc = np.einsum("j,jp->p", alpha, dx[:, 0, :]) + np.einsum("jm,jmp->p", beta, dK0)
    amp = 2 * abs(c)
    grad = 2 * np.real(np.conj(c) * dc) / abs(c) if abs(c) > 0 else np.zeros(NP)
    return float(amp), grad


def amplitude_gradient(orbit) -> tuple[float, np.ndarray]:
    """max |v| and its gradient over p (envelope theorem at the maximizer).

    The maximizer t* is located on the collocation polynomial; the value
    returned is the polynomial's (``orbit.amplitude_fast``) so value and
    gradient are consistent.
    """
    from .collocation import _basis, _lagrange_coef, _poly_extreme

    system, lin, x, K, p = orbit_linearization(orbit)
    dx, dK = state_sensitivities(lin)
    N, m = orbit.ntst, orbit.ncol
    K0 = K.reshape(N, m, NX)[:, :, 0]
    ns = 4 * m
    Wd = _basis(m, tuple(np.arange(ns + 1) / ns))
    V = x[:, None, 0] + orbit.mesh_h[:, None] * (K0 @ Wd.T)
    coef = _lagrange_coef(m)
    best = None
    for sign, idx in ((1.0, int(np.argmax(V))), (-1.0, int(np.argmin(V)))):
        j, q = divmod(idx, ns + 1)
        sj, val = _poly_extreme(x[j, 0], orbit.mesh_h[j], K0[j], coef, q / ns, sign)
        if best is None or abs(val) > abs(best[2]):
            best = (j, sj, val)
    j, sj, val = best
    Ws = _basis(m, (float(sj),))[0]                                   # (m,)
    dK0 = dK.reshape(N, m, NX, -1)[j, :, 0, :]
    dv = dx[j, 0, :] + orbit.mesh_h[j] * (Ws @ dK0)
    return float(abs(val)), float(np.sign(val)) * dv
