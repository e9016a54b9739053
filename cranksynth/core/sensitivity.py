"""Exact derivatives of periodic orbits, multipliers and special points.

Everything follows from the implicit function theorem on the condensed
collocation system (docs/numerics.md section 5):

* orbit sensitivities: with the mesh recursion
  ``dx_j+1 = Phi_j dx_j + G_j dp`` and periodicity, ``dx_0/dp = (I - M)^-1 s_N``
  and ``dK_j/dp = -(B_j dx_j/dp + E_j)``;
* derivatives of any smooth scalar g(M) of the monodromy (trace, determinant,
  the test functions, the Jury margins): ``M = L_j Phi_j P_j`` for every
  interval, so ``dg = sum_j <W_j, dPhi_j>`` with ``W_j = L_j^T (dg/dM) P_j^T``,
  and ``dPhi_j = -h_j Bmat RK_j^-1 (dRx_j - dRK_j B_j)``.  The contraction
  with the second derivatives of the stage residual is one reverse-mode
  CasADi evaluation per interval (``_second_function``), exact, no finite
  differences; for large models (the stagewise collocation path) one per
  stage point of the right-hand side's Jacobian contracted with a weight
  matrix (``stage_second_function``, or the model's own
  ``stage_second_evaluator``: the distributed rod's node functions and BLAS
  products, :class:`~cranksynth.rod.distributed_blocks.StageSeconds`), chained
  through the stage states, the period and the stage times in numpy;
* the location of a special point: ``E = [G; psi] = 0`` in (X, Omega), so
  ``dOmega*/dp`` comes from a 3 x 3 condensed solve.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from cranksynth._util.blas import single_threaded
from cranksynth.core import floquet
from cranksynth.core._compile import c_name, compiled
from cranksynth.core._compile import start as start_compile
from cranksynth.core._gauss import basis_coefficients, integrated_basis
from cranksynth.core.collocation import (
    STAGEWISE_MIN,
    Linearization,
    System,
    collocation_scheme,
    collocation_system,
    model_kernel,
    polynomial_extreme,
    stage_residual,
    structured,
)
from cranksynth.core.collocation import harmonic_weights as harmonic_quadrature
from cranksynth.core.collocation import start_kernels as collocation_start
from cranksynth.core.model import Model, contract


@cache
def _second_function(model: Model, ncol: int, scheme: str) -> ca.Function:
    """(x, K, tau, h, p, k, Lam, Gam) -> grad_z [Lam : Rx - Gam : RK], z = (x, K, p)."""
    return compiled(_second_graph(model, ncol, scheme))


@cache
def _second_graph(model: Model, ncol: int, scheme: str) -> ca.Function:
    xj, K, tau, h, p, k, R = stage_residual(model, ncol, scheme)
    n = model.n
    m2 = n * ncol
    Lam = ca.SX.sym("Lam", m2, n)
    Gam = ca.SX.sym("Gam", m2, m2)
    phi = ca.sum1(ca.sum2(Lam * ca.jacobian(R, xj))) - ca.sum1(ca.sum2(Gam * ca.jacobian(R, K)))
    z = ca.vertcat(xj, K, p)
    name = c_name(model.name)
    # Gauss graphs keep the names they always had (and so their cached libraries)
    tag = "" if scheme == "gauss" else f"_{scheme}"
    return ca.Function(f"second_{name}_{ncol}{tag}", [xj, K, tau, h, p, k, Lam, Gam],
                       [ca.densify(ca.gradient(phi, z))])


def start_kernels(model: Model, ncol: int = 4) -> None:
    """Start compiling, in the background, the kernels an orbit of ``model`` and its
    parameter derivatives use (:func:`cranksynth.core.collocation.start_kernels` and the
    interval second derivatives); returns at once."""
    collocation_start(model, ncol)
    if not structured(model) and model.n * ncol <= STAGEWISE_MIN:
        start_compile(_second_graph(model, ncol, collocation_scheme(model)))


@cache
def _second_mapped(model: Model, ncol: int, ntst: int, scheme: str) -> ca.Function:
    return _second_function(model, ncol, scheme).map(f"second_{ntst}", "serial", ntst, [4, 5], [])


@cache
def stage_second_function(model: Model) -> ca.Function:
    """(t, x, p, W) -> [psi, dpsi/dx (n), dpsi/dp (np), dpsi/dt] with psi = W : df/dx(t, x, p).

    The weighted Jacobian's gradient: one reverse sweep over the Jacobian's
    graph per stage point.  A structured model's Jacobian is its assembled
    MX graph (``stage_block_function``), whose reverse derivative CasADi
    builds from the per-node functions' own; others' from the SX expression.
    A model with ``stage_second_evaluator`` (the distributed rod, the exact rod
    from two modes) computes the same gradients faster (:func:`_stagewise_second`
    uses it); this graph stays its reference (tests/test_distributed_response.py,
    tests/test_exact.py).
    """
    # a model with its own evaluator takes this graph as its tests' reference only: -O0
    # compiles its large C source several times faster than -O1 (bench/compile_flags.py)
    level = "-O0" if _stage_seconds_of(model) else None
    if structured(model):
        return model_kernel(model, "stage_second", lambda: _stage_second_graph(model), level)
    return compiled(_stage_second_graph(model), level)


def _stage_seconds_of(model: Model) -> bool:
    """Whether the model evaluates the stage second derivatives itself (``stage_second_evaluator``)."""
    return contract(model).stage_second_evaluator is not None


def _stage_second_graph(model: Model) -> ca.Function:
    n, npar = model.n, model.np
    if structured(model):
        blockf = model.stage_block_function(None)
        t, x, p, W = ca.MX.sym("t"), ca.MX.sym("x", n), ca.MX.sym("p", npar), ca.MX.sym("W", n, n)
        fx = blockf(t, x, p)[1:1 + n, :].T
    else:
        t, x, p, W = ca.SX.sym("t"), ca.SX.sym("x", n), ca.SX.sym("p", npar), ca.SX.sym("W", n, n)
        fx = ca.jacobian(model.expression(t, x, p), x)
    psi = ca.sum1(ca.sum2(W * fx))
    out = ca.densify(ca.vertcat(psi, ca.gradient(psi, x), ca.gradient(psi, p), ca.gradient(psi, t)))
    name = c_name(model.name)
    return ca.Function(f"stage_second_{name}", [t, x, p, W], [out])


@cache
def _stage_second_mapped(model: Model, count: int) -> ca.Function:
    return stage_second_function(model).map(f"stage_second_{count}", "serial", count, [2], [])


@cache
def _stage_seconds(model: Model, count: int) -> Callable[..., np.ndarray] | None:
    """The model's own evaluator of :func:`stage_second_function` at ``count`` points
    (``stage_second_evaluator``: the distributed rod's, by node functions and BLAS), or None."""
    make = contract(model).stage_second_evaluator
    return None if make is None else make(count)


def _stagewise_second(system: System, x: np.ndarray, K: np.ndarray, p: np.ndarray, Lam: np.ndarray,
                      B: np.ndarray) -> np.ndarray:
    """grad_z [Lam : Rx - Gam : RK] per interval, z = (x_j, K_j, p), from the stage points,
    with Gam = Lam B^T (B: the linearization's dK/dx, (N, nm, n)).

    With R_i = K_i - P f(t_i, X_i, p), Rx_i = -P f_x,i and RK_il = delta_il I -
    P h a_il f_x,i the contraction is sum_i W_i : f_x(t_i, X_i, p) (a constant
    dropped), W_i = P (-Lam_i + h sum_l a_il Gam_il) = P (-Lam_i + h Lam_i
    (sum_l a_il B_l)^T) (Gam itself, (nm)^2 per interval, is not formed).  Its gradient: d/dx_j =
    sum_i g_i, d/dK_l = h sum_i a_il g_i (g_i the gradient in the stage state
    X_i = x_j + h sum_l a_il K_l), d/dp_k = sum_i dpsi_i/dp_k, and for omega,
    on which the period P = 2 pi k/omega and the stage times t_i = P (tau + c_i
    h) depend, d/domega = sum_i [dpsi_i/domega - psi_i/omega - (t_i/omega) dpsi_i/dt].
    Returns (N, n + nm + np) like the interval function.
    """
    n, m, npar = system.n, system.ncol, system.npar
    N = system.ntst
    h, tau = system.mesh.h, system.mesh.tau
    omega = float(p[-1])
    P = system.period(omega)
    A = system.A
    Lam4 = Lam.reshape(N, m, n, n)
    AB = (A @ B.reshape(N, m, n * n)).reshape(N, m, n, n)                              # sum_l a_il B_l
    W = P * (-Lam4 + h[:, None, None, None] * (Lam4 @ np.swapaxes(AB, 2, 3)))          # (N, m, n, n)
    X = x[:, None, :] + h[:, None, None] * np.einsum("il,jln->jin", A, K.reshape(N, m, n))
    ts = P * (tau[:, None] + system.c[None, :] * h[:, None])                           # (N, m)
    ev = _stage_seconds(system.model, N * m)
    if ev is not None:
        out = ev(ts.ravel(), X.reshape(-1, n), p, W.reshape(N * m, n, n)).reshape(N, m, 2 + n + npar)
    else:
        F = _stage_second_mapped(system.model, N * m)
        # W enters column-major: per point its transpose in C order
        Wc = np.ascontiguousarray(np.transpose(W, (0, 1, 3, 2))).reshape(N * m * n, n).T
        out = np.asarray(F(ts.reshape(1, -1), X.reshape(-1, n).T, p, Wc)).T.reshape(N, m, 2 + n + npar)
    psi, gx, gp, gt = out[..., 0], out[..., 1:1 + n], out[..., 1 + n:1 + n + npar], out[..., -1]
    dx = gx.sum(axis=1)
    dK = (h[:, None, None] * np.einsum("il,jin->jln", A, gx)).reshape(N, m * n)
    dp = gp.sum(axis=1)
    dp[:, -1] -= (psi.sum(axis=1) + (ts * gt).sum(axis=1)) / omega
    return np.concatenate([dx, dK, dp], axis=1)


@dataclass(frozen=True)
class MonodromyPartials:
    """Partial derivatives of a scalar g(M) with the other unknowns held fixed.

    Attributes
    ----------
    gx : (N, n)    dg/dx_j
    gK : (N, nm)   dg/dK_j
    gp : (np,)     dg/dp (explicit)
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
    """Partials of a scalar g(M) given ``dgdM = dg/dM`` (n x n) at M.

    Exact: contracts the second derivatives of the stage residuals with the
    adjoint weights of the transfer-matrix product.
    """
    n = system.n
    N, m2 = system.ntst, n * system.ncol
    Ps = floquet.cumulative_products(lin.Phi)[:-1]           # P_j = Phi_j-1 ... Phi_0
    Ls = suffix_products(lin.Phi)
    W = np.transpose(Ls, (0, 2, 1)) @ dgdM[None] @ np.transpose(Ps, (0, 2, 1))
    hBW = system.mesh.h[:, None, None] * (system.Bmat.T[None] @ W)     # (N, nm, n)
    Lam = lin.stage_solve_transposed(hBW)                             # RK^-T (h B^T W)
    if system.stagewise:
        g = -_stagewise_second(system, x, K, np.asarray(p, float), Lam, lin.B)
    else:
        Gam = Lam @ np.transpose(lin.B, (0, 2, 1))                    # (N, nm, nm)
        F = _second_mapped(system.model, system.ncol, N, system.scheme)
        # mapped inputs are the per-interval matrices side by side
        Lam_in = np.concatenate(list(Lam), axis=1)
        Gam_in = np.concatenate(list(Gam), axis=1)
        g = np.asarray(F(x.T, K.T, system.mesh.tau[None, :], system.mesh.h[None, :], p, system.k,
                         Lam_in, Gam_in))                               # (n + nm + np, N)
        g = -g.T
    return MonodromyPartials(gx=g[:, :n], gK=g[:, n:n + m2], gp=g[:, n + m2:].sum(axis=0))


def _cof(M: np.ndarray) -> np.ndarray:
    """Cofactor matrix: d det(M)/dM = adj(M)^T."""
    return floquet.adjugate(M).T


def dgdM(kind: str, M: np.ndarray) -> np.ndarray:
    """dg/dM for g in {"trace", "det", "LP", "PD"} (n x n monodromy)."""
    eye = np.eye(M.shape[0])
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

    dx_j = Ps[j] dx_0 + q[j] + S[j] dp  (q: the residual part, S: (N+1, n, np))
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

    Returns (g_affine_constant, a (n,), b (np,)) where the constant collects
    the residual terms (zero at a converged point).
    """
    # effective mesh-state weights after eliminating the stages
    wx = part.gx - np.einsum("jm,jmn->jn", part.gK, lin.B)          # (N, n)
    a = np.einsum("jn,jnk->k", wx, cond.Ps[:-1])
    const = float(np.einsum("jn,jn->", wx, cond.q[:-1]) - np.einsum("jm,jm->", part.gK, lin.a))
    b = (np.einsum("jn,jnp->p", wx, cond.S[:-1]) - np.einsum("jm,jmp->p", part.gK, lin.E)
         + part.gp)
    return const, a, b


def state_sensitivities(lin: Linearization, cond: Condensed | None = None):
    """dx_j/dp (N, n, np) and dK_j/dp (N, nm, np) at a converged orbit (IFT)."""
    cond = cond or condense(lin)
    M = cond.Ps[-1]
    dx0 = np.linalg.solve(np.eye(M.shape[0]) - M, cond.S[-1])         # (n, np)
    dx = cond.Ps[:-1] @ dx0[None] + cond.S[:-1]
    dK = -(lin.B @ dx + lin.E)
    return dx, dK


def total_derivative(lin: Linearization, cond: Condensed, part: MonodromyPartials) -> np.ndarray:
    """dg/dp along the solution manifold (all np parameters)."""
    M = cond.Ps[-1]
    _, a, b = row(lin, cond, part)
    dx0 = np.linalg.solve(np.eye(M.shape[0]) - M, cond.S[-1])
    return a @ dx0 + b


def orbit_linearization(orbit):
    """(system, lin, x, K, p) at a converged PeriodicOrbit."""
    system = collocation_system(orbit.model, orbit.ncol, orbit.ntst, orbit.k, orbit.scheme)
    x = orbit.mesh_x[:-1]
    K = orbit.stages.reshape(orbit.ntst, -1)
    p = np.asarray(orbit.design.vector(orbit.omega), float)
    return system, system.linearize(x, K, p), x, K, p


@single_threaded
def monodromy_function_gradient(orbit, kind: str | np.ndarray) -> np.ndarray:
    """d g(M) / dp along the orbit family, g in {"trace", "det", "LP", "PD"},
    or any smooth g given by its derivative ``dg/dM`` (an n x n array).

    Returns an array over the model's parameters (the rod: S, xi, mu2, mu3, mu4, omega).
    """
    system, lin, x, K, p = orbit_linearization(orbit)
    cond = condense(lin)
    G = dgdM(kind, cond.Ps[-1]) if isinstance(kind, str) else np.asarray(kind, float)
    part = monodromy_partials(system, lin, x, K, p, G)
    return total_derivative(lin, cond, part)


@single_threaded
def spectral_radius_gradient(orbit) -> tuple[float, np.ndarray]:
    """The spectral radius |lambda_1| of the monodromy and its gradient over p.

    For a simple leading multiplier with right and left eigenvectors v, u:
    d lambda / dM_ab = conj(u_a) v_b / (u^H v), so
    d|lambda|/dM = Re(conj(lambda) conj(u) v^T) / (|lambda| u^H v): one
    adjoint contraction (:func:`monodromy_function_gradient`).  Smooth where
    the leading multiplier is simple (a complex pair counts once: both have
    the same modulus and the same gradient).
    """
    M = orbit.monodromy
    ev, V = np.linalg.eig(M)
    i = int(np.argmax(np.abs(ev)))
    lam, v = ev[i], V[:, i]
    evl, U = np.linalg.eig(M.T)
    u = U[:, int(np.argmin(np.abs(evl - lam)))]       # u^T M = lambda u^T (u conj-free for real M)
    W = np.outer(u, v) / (u @ v)                       # d lambda / dM
    G = np.real(np.conj(lam) * W) / abs(lam)
    return float(abs(lam)), monodromy_function_gradient(orbit, G)


@single_threaded
def special_point_gradient(point) -> np.ndarray:
    """dOmega*/dp of a located LP or PD (over the model's parameters; omega entry 0).

    The point solves E = [G; psi] = 0 in (X, Omega); by the implicit function
    theorem [[M - I, s_Omega], [a, b_Omega]] [dx_0; dOmega] = -[s_p; b_p].
    """
    orb = point.orbit
    system, lin, x, K, p = orbit_linearization(orb)
    cond = condense(lin)
    M = cond.Ps[-1]
    n, npar = system.n, system.npar
    part = monodromy_partials(system, lin, x, K, p, dgdM(point.kind, M))
    _, a, b = row(lin, cond, part)
    A = np.zeros((n + 1, n + 1))
    A[:n, :n] = M - np.eye(n)
    A[:n, n] = cond.S[-1][:, npar - 1]
    A[n, :n] = a
    A[n, n] = b[npar - 1]
    rhs = -np.vstack([cond.S[-1], b[None, :]])          # (n + 1, np)
    sol = np.linalg.solve(A, rhs)
    g = sol[n].copy()
    g[npar - 1] = 0.0
    return g


def harmonic_weights(mesh_tau: np.ndarray, mesh_h: np.ndarray, ncol: int, n: int,
                     scheme: str = "gauss") -> tuple[np.ndarray, np.ndarray]:
    """Weights with c_n = sum_j alpha_j y(tau_j) + sum_jl beta_jl K_jl[y]: row n of
    :func:`cranksynth.core.collocation.harmonic_weights` (the quadrature of
    :meth:`PeriodicOrbit.harmonics`, on the collocation polynomial of ``scheme``)."""
    A, B = harmonic_quadrature(mesh_tau, mesh_h, ncol, n, scheme)
    return A[n], B[n]


@single_threaded
def harmonic_gradient(orbit, n: int, weights: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """Amplitude 2|c_n| of the n-th harmonic and its gradient over p.

    The signal is ``weights @ x`` (default: the model's primary output, the
    rod's mid-span deflection).  c_n is linear in the mesh states and stages
    (the same quadrature as :meth:`PeriodicOrbit.harmonics`), so dc_n/dp
    follows from the state sensitivities exactly.
    """
    if n < 1:
        raise ValueError("n must be >= 1")
    system, lin, x, K, p = orbit_linearization(orbit)
    w = orbit.model.output if weights is None else np.asarray(weights, float)
    dx, dK = state_sensitivities(lin)
    N, m = orbit.ntst, orbit.ncol
    alpha, beta = harmonic_weights(orbit.mesh_tau, orbit.mesh_h, m, n, orbit.scheme)
    K0 = K.reshape(N, m, -1) @ w
    c = np.sum(alpha * (x @ w)) + np.sum(beta * K0)
    dK0 = np.einsum("jmnp,n->jmp", dK.reshape(N, m, system.n, -1), w)
    dc = np.einsum("j,jp->p", alpha, np.einsum("jnp,n->jp", dx, w)) + np.einsum("jm,jmp->p", beta, dK0)
    amp = 2 * abs(c)
    grad = 2 * np.real(np.conj(c) * dc) / abs(c) if abs(c) > 0 else np.zeros(system.npar)
    return float(amp), grad


@single_threaded
def amplitude_gradient(orbit) -> tuple[float, np.ndarray]:
    """max |y| of the primary output and its gradient over p (envelope theorem
    at the maximizer).

    The maximizer t* is located on the collocation polynomial; the value
    returned is the polynomial's (``orbit.amplitude_fast``) so value and
    gradient are consistent.
    """
    system, lin, x, K, p = orbit_linearization(orbit)
    w = orbit.model.output
    dx, dK = state_sensitivities(lin)
    N, m = orbit.ntst, orbit.ncol
    K0 = K.reshape(N, m, -1) @ w
    y = x @ w
    ns = 4 * m
    Wd = integrated_basis(m, tuple(np.arange(ns + 1) / ns), orbit.scheme)
    V = y[:, None] + orbit.mesh_h[:, None] * (K0 @ Wd.T)
    coef = basis_coefficients(m, orbit.scheme)
    best = None
    for sign, idx in ((1.0, int(np.argmax(V))), (-1.0, int(np.argmin(V)))):
        j, q = divmod(idx, ns + 1)
        sj, val = polynomial_extreme(y[j], orbit.mesh_h[j], K0[j], coef, q / ns, sign)
        if best is None or abs(val) > abs(best[2]):
            best = (j, sj, val)
    j, sj, val = best
    Ws = integrated_basis(m, (float(sj),), orbit.scheme)[0]           # (m,)
    dK0 = np.einsum("mnp,n->mp", dK.reshape(N, m, system.n, -1)[j], w)
    dv = dx[j].T @ w + orbit.mesh_h[j] * (Ws @ dK0)
    return float(abs(val)), float(np.sign(val)) * dv
