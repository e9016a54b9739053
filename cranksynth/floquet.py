"""Floquet multipliers from the condensed collocation Jacobian, test functions,
and an independent check by the variational equations.

For the 2 x 2 monodromy M the codimension-one events have smooth test
functions that are polynomials in (tr M, det M) (NUMERICS.md):

* fold (multiplier +1):            psi_LP = det(M - I) = 1 - tr M + det M
* period doubling (multiplier -1): psi_PD = det(M + I) = 1 + tr M + det M
* Neimark-Sacker (complex pair on |z| = 1): psi_NS = det M - 1, relevant only
  while tr^2 < 4 det.

Liouville: det M = exp(int tr A dt); with damping it is < 1, so NS cannot
occur for the damped rod, but it is detected anyway.
"""

from __future__ import annotations

from functools import cache

import casadi as ca
import numpy as np

from .model import NX, rhs_expression, symbols


def cumulative_products(Phi: np.ndarray) -> np.ndarray:
    """P_0 = I, P_j+1 = Phi_j P_j for a stack Phi of shape (N, n, n)."""
    N, n, _ = Phi.shape
    out = np.empty((N + 1, n, n))
    out[0] = np.eye(n)
    for j in range(N):
        out[j + 1] = Phi[j] @ out[j]
    return out


def affine_prefix(Phi: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Prefix products of the affine recursion y_j+1 = Phi_j y_j + c_j, y_0 free.

    ``c`` may carry several right-hand sides: shape (N, n) or (N, n, r).
    Returns ``P`` (N+1, n, n) and ``q`` (N+1, n[, r]) with
    ``y_j = P_j y_0 + q_j``.  A Hillis-Steele scan (log2 N batched matmuls of
    homogeneous matrices) instead of a Python loop over the intervals: the
    same products, an order of magnitude less interpreter overhead.
    """
    N, n, _ = Phi.shape
    vec = c.ndim == 2
    cc = c[:, :, None] if vec else c
    r = cc.shape[2]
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
    """Largest distance between two multiplier sets, matched optimally (2 x 2)."""
    a, b = np.asarray(a, complex), np.asarray(b, complex)
    d1 = max(abs(a[0] - b[0]), abs(a[1] - b[1]))
    d2 = max(abs(a[0] - b[1]), abs(a[1] - b[0]))
    return float(min(d1, d2))


def event_functions(M: np.ndarray) -> dict[str, float]:
    """psi_LP, psi_PD and psi_NS (see module docstring) of a 2 x 2 monodromy."""
    tr = float(np.trace(M))
    det = float(np.linalg.det(M))
    return {"LP": 1.0 - tr + det, "PD": 1.0 + tr + det,
            "NS": (det - 1.0) if tr * tr < 4.0 * det else float("nan")}


def jury_margins(M: np.ndarray, rho: float) -> np.ndarray:
    """Jury conditions for spectral radius <= rho of a 2 x 2 M, as g >= 0.

    g = [rho^2 - det, rho + det/rho - tr, rho + det/rho + tr]; all >= 0 iff
    both eigenvalues lie in the closed disc of radius rho.
    """
    tr = float(np.trace(M))
    det = float(np.linalg.det(M))
    return np.array([rho**2 - det, rho + det / rho - tr, rho + det / rho + tr])


@cache
def _variational_integrator(variant: str, rtol: float, atol: float) -> ca.Function:
    sym = symbols()
    tau = ca.SX.sym("tau")
    f = ca.substitute(rhs_expression(sym, variant), sym.t, tau)
    Y = ca.SX.sym("Y", NX, NX)
    A = ca.jacobian(f, sym.x)
    ode = ca.vertcat(f, ca.vec(A @ Y), 1)
    state = ca.vertcat(sym.x, ca.vec(Y), tau)
    T = ca.SX.sym("T")
    # Integrate on [0, 1] in s = (tau - t0)/T, scaling the ODE by T.
    return ca.integrator(f"variational_{variant}", "cvodes",
                         {"x": state, "p": ca.vertcat(sym.p, T), "ode": T * ode},
                         0.0, 1.0, {"abstol": atol, "reltol": rtol, "max_num_steps": 200000})


def variational_monodromy(design, omega: float, x0: np.ndarray, period: float,
                          rtol: float = 1e-12, atol: float = 1e-14) -> tuple[np.ndarray, np.ndarray]:
    """Integrate state and variational equations over one period with CVODES.

    An independent check of the collocation monodromy.

    Returns
    -------
    x_end : (2,) state after one period (equals x0 on a periodic orbit)
    M : (2, 2) monodromy matrix
    """
    F = _variational_integrator(design.variant, rtol, atol)
    s0 = np.concatenate([np.asarray(x0, float), np.eye(NX).ravel(order="F"), [0.0]])
    out = np.asarray(F(x0=s0, p=np.concatenate([design.vector(omega), [period]]))["xf"]).ravel()
    return out[:NX], out[NX:NX + NX * NX].reshape(NX, NX, order="F")
