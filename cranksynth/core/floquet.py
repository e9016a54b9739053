"""Floquet multipliers from the condensed collocation Jacobian, test functions,
and an independent check by the variational equations.

The monodromy M (n x n) is the product of the per-interval transfer matrices
of the collocation discretization.  The codimension-one events of a forced
periodic response have smooth test functions of M:

* fold (a multiplier through +1):            psi_LP = det(M - I)
* period doubling (a multiplier through -1): psi_PD = det(M + I)
* Neimark-Sacker (a complex pair through |z| = 1):
  psi_NS = prod_{i<j} (lambda_i lambda_j - 1), the determinant of the
  bialternate product ``M (.) M - I``; it also vanishes at a neutral saddle
  (a real pair with product 1), which :func:`is_neimark_sacker` tells apart.

For n = 2 these are polynomials in (tr M, det M): psi_LP = 1 - tr M + det M,
psi_PD = 1 + tr M + det M, psi_NS = det M - 1 (used while the pair is complex).
Liouville: det M = exp(int tr A dt); with damping it is < 1, so an NS cannot
occur for the damped rod, but it is detected anyway.

Accuracy: the product of the transfer matrices is accurate to about
``eps * ||M||`` in absolute terms, so multipliers much smaller than the
largest (strongly damped higher modes, ``exp(-2 pi mu2 n^4 / Omega)``) carry
that absolute error; the stability decision only needs the leading ones.
"""

from __future__ import annotations

from functools import cache

import casadi as ca
import numpy as np
from scipy.optimize import linear_sum_assignment

from cranksynth.core.model import Model


def cumulative_products(Phi: np.ndarray) -> np.ndarray:
    """P_0 = I, P_j+1 = Phi_j P_j for a stack Phi of shape (N, n, n)."""
    N, n, _ = Phi.shape
    out = np.empty((N + 1, n, n))
    out[0] = np.eye(n)
    for j in range(N):
        out[j + 1] = Phi[j] @ out[j]
    return out


#: Largest state dimension whose prefix products use the Hillis-Steele scan:
#: the rod models up to their 12 modes (n = 24) keep it (and its rounding).
SCAN_MAX = 24


def affine_prefix(Phi: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Prefix products of the affine recursion y_j+1 = Phi_j y_j + c_j, y_0 free.

    ``c`` may carry several right-hand sides: shape (N, n) or (N, n, r).
    Returns ``P`` (N+1, n, n) and ``q`` (N+1, n[, r]) with
    ``y_j = P_j y_0 + q_j``.  Up to :data:`SCAN_MAX` states a Hillis-Steele
    scan (log2 N batched matmuls of homogeneous matrices) instead of a Python
    loop over the intervals: the same products, an order of magnitude less
    interpreter overhead; beyond, the loop (fewer flops).
    """
    N, n, _ = Phi.shape
    vec = c.ndim == 2
    cc = c[:, :, None] if vec else c
    r = cc.shape[2]
    if n > SCAN_MAX:
        # the scan does log2 N times the products of the loop: beyond two dozen
        # states (SCAN_MAX) the products cost more than the interpreter's loop
        P = np.empty((N + 1, n, n))
        q = np.empty((N + 1, n, r))
        P[0], q[0] = np.eye(n), 0.0
        for j in range(N):
            np.matmul(Phi[j], P[j], out=P[j + 1])
            q[j + 1] = Phi[j] @ q[j] + cc[j]
        return P, (q[:, :, 0] if vec else q)
    H = np.zeros((N + 1, n + r, n + r))
    H[:, n:, n:] = np.eye(r)
    H[0, :n, :n] = np.eye(n)
    H[1:, :n, :n] = Phi
    H[1:, :n, n:] = cc
    step = 1
    while step <= N:
        # H_j <- H_j @ H_j-step for j >= step (later factors multiply on the left)
        H[step:] = H[step:] @ H[:-step]
        step *= 2
    q = H[:, :n, n:]
    return H[:, :n, :n], (q[:, :, 0] if vec else q)


def monodromy(Phi: np.ndarray) -> np.ndarray:
    """M = Phi_N-1 ... Phi_0 (the transfer matrices of the mesh intervals)."""
    M = np.eye(Phi.shape[1])
    for j in range(Phi.shape[0]):
        M = Phi[j] @ M
    return M


def multipliers(M: np.ndarray) -> np.ndarray:
    """Eigenvalues of M as complex, sorted by decreasing modulus."""
    ev = np.linalg.eigvals(M).astype(complex)
    return ev[np.argsort(-np.abs(ev), kind="stable")]


def multiplier_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance between two multiplier sets, optimally matched."""
    a, b = np.asarray(a, complex), np.asarray(b, complex)
    if a.shape != b.shape:
        raise ValueError(f"multiplier sets of different sizes ({a.size}, {b.size})")
    D = np.abs(a[:, None] - b[None, :])
    if a.size == 2:
        return float(min(max(D[0, 0], D[1, 1]), max(D[0, 1], D[1, 0])))
    # bottleneck matching: minimize the largest pairwise distance
    best = np.inf
    for thr in np.unique(D):
        if thr >= best:
            break
        r, c = linear_sum_assignment(np.where(D <= thr, 0.0, 1.0))
        if np.all(D[r, c] <= thr):
            best = float(thr)
    return float(best)


def ns_function(mults: np.ndarray) -> float:
    """prod_{i<j} (lambda_i lambda_j - 1): zero where two multipliers have
    product 1 (a complex pair on the unit circle, or a neutral saddle)."""
    lam = np.asarray(mults, complex)
    iu = np.triu_indices(lam.size, 1)
    return float(np.real(np.prod(lam[iu[0]] * lam[iu[1]] - 1.0)))


def event_functions(M: np.ndarray) -> dict[str, float]:
    """psi_LP, psi_PD and psi_NS (see the module docstring) of a monodromy.

    For n = 2, psi_NS is ``det M - 1`` while the pair is complex and nan when
    it is real (two real multipliers cannot cross the circle as a pair).
    """
    n = M.shape[0]
    if n == 2:
        tr = float(np.trace(M))
        det = float(np.linalg.det(M))
        return {"LP": 1.0 - tr + det, "PD": 1.0 + tr + det,
                "NS": (det - 1.0) if tr * tr < 4.0 * det else float("nan")}
    eye = np.eye(n)
    return {"LP": float(np.linalg.det(M - eye)), "PD": float(np.linalg.det(M + eye)),
            "NS": ns_function(np.linalg.eigvals(M))}


def is_neimark_sacker(mults: np.ndarray, tol: float = 1e-6) -> bool:
    """True when a complex pair lies on the unit circle (not a neutral saddle)."""
    lam = np.asarray(mults, complex)
    on = lam[(np.abs(np.abs(lam) - 1.0) < tol) & (np.abs(lam.imag) > tol)]
    return on.size >= 2


def jury_margins(M: np.ndarray, rho: float) -> np.ndarray:
    """Jury conditions for spectral radius <= rho of a 2 x 2 M, as g >= 0.

    g = [rho^2 - det, rho + det/rho - tr, rho + det/rho + tr]; all >= 0 iff
    both eigenvalues lie in the closed disc of radius rho.
    """
    tr = float(np.trace(M))
    det = float(np.linalg.det(M))
    return np.array([rho**2 - det, rho + det / rho - tr, rho + det / rho + tr])


def adjugate(A: np.ndarray) -> np.ndarray:
    """adj(A) = det(A) A^-1, computed stably (also at singular A) from the SVD.

    With A = U S V^T, adj(A) = det(U) det(V) V diag(prod_{j != i} s_j) U^T.
    d det(A) / dA = adj(A)^T.
    """
    n = A.shape[0]
    if n == 1:
        return np.ones((1, 1))
    if n == 2:
        return np.array([[A[1, 1], -A[0, 1]], [-A[1, 0], A[0, 0]]])
    U, s, Vt = np.linalg.svd(A)
    sign = np.linalg.det(U) * np.linalg.det(Vt)
    prods = np.array([np.prod(np.delete(s, i)) for i in range(n)])
    return sign * (Vt.T * prods[None, :]) @ U.T


@cache
def _variational_integrator(model: Model, rtol: float, atol: float) -> ca.Function:
    n = model.n
    ts, xs, ps = ca.SX.sym("t"), ca.SX.sym("x", n), ca.SX.sym("p", model.np)
    tau = ca.SX.sym("tau")
    f = ca.substitute(model.expression(ts, xs, ps), ts, tau)
    Y = ca.SX.sym("Y", n, n)
    A = ca.jacobian(f, xs)
    ode = ca.vertcat(f, ca.vec(A @ Y), 1)
    state = ca.vertcat(xs, ca.vec(Y), tau)
    T = ca.SX.sym("T")
    # Integrate on [0, 1] in s = (tau - t0)/T, scaling the ODE by T.
    return ca.integrator("variational", "cvodes",
                         {"x": state, "p": ca.vertcat(ps, T), "ode": T * ode},
                         0.0, 1.0, {"abstol": atol, "reltol": rtol, "max_num_steps": 200000})


def variational_monodromy(system, omega: float, x0: np.ndarray, period: float,
                          rtol: float = 1e-12, atol: float = 1e-14) -> tuple[np.ndarray, np.ndarray]:
    """Integrate state and variational equations over one period with CVODES.

    An independent check of the collocation monodromy.

    Parameters
    ----------
    system : Design or Configured

    Returns
    -------
    x_end : (n,) state after one period (equals x0 on a periodic orbit)
    M : (n, n) monodromy matrix
    """
    n = system.model.n
    F = _variational_integrator(system.model, rtol, atol)
    s0 = np.concatenate([np.asarray(x0, float), np.eye(n).ravel(order="F"), [0.0]])
    p = np.concatenate([np.asarray(system.vector(omega), float), [period]])
    out = np.asarray(F(x0=s0, p=p)["xf"]).ravel()
    return out[:n], out[n:n + n * n].reshape(n, n, order="F")
