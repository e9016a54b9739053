"""Periodic orbits of a stiff forced ODE for the distributed-rod tests (not a test module).

Fixed-step collocation (Radau IIA or Gauss-Legendre, 3 stages) with the stages
condensed per step, and Newton shooting on the periodicity x(T) = x(0) with the
monodromy as the product of the per-step transfer matrices.  The lead's n-state
collocation core is not used, so the distributed model can be validated before it
lands; every orbit this computes is re-checked with scipy's variable-step Radau
(:func:`scipy_residual`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

_S6 = math.sqrt(6.0)
_S15 = math.sqrt(15.0)
TABLEAUX = {
    "radau": (np.array([(4 - _S6) / 10, (4 + _S6) / 10, 1.0]),
              np.array([[(88 - 7 * _S6) / 360, (296 - 169 * _S6) / 1800, (-2 + 3 * _S6) / 225],
                        [(296 + 169 * _S6) / 1800, (88 + 7 * _S6) / 360, (-2 - 3 * _S6) / 225],
                        [(16 - _S6) / 36, (16 + _S6) / 36, 1 / 9]]),
              np.array([(16 - _S6) / 36, (16 + _S6) / 36, 1 / 9])),
    "gauss": (np.array([0.5 - _S15 / 10, 0.5, 0.5 + _S15 / 10]),
              np.array([[5 / 36, 2 / 9 - _S15 / 15, 5 / 36 - _S15 / 30],
                        [5 / 36 + _S15 / 24, 2 / 9, 5 / 36 - _S15 / 24],
                        [5 / 36 + _S15 / 30, 2 / 9 + _S15 / 15, 5 / 36]]),
              np.array([5 / 18, 4 / 9, 5 / 18])),
}


@dataclass
class Orbit:
    x0: np.ndarray            # periodic state at t = 0
    X: np.ndarray             # mesh states, (n_steps + 1, n)
    K: np.ndarray             # stage slopes, (n_steps, s, n)
    monodromy: np.ndarray
    period: float
    iterations: int
    residual: float

    @property
    def multipliers(self) -> np.ndarray:
        lam = np.linalg.eigvals(self.monodromy)
        return lam[np.argsort(-np.abs(lam))]


class Collocation:
    """One forced system x' = f(t, x, p): fixed-step 3-stage collocation over a period."""

    def __init__(self, fjac: ca.Function, p: np.ndarray, tableau: str = "radau"):
        self.c, self.A, self.b = TABLEAUX[tableau]
        self.s = len(self.c)
        self.p = np.asarray(p, float)
        self.n = int(fjac.size1_in(1))
        self._map = fjac.map(self.s)

    def _eval(self, ts: np.ndarray, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f, J = self._map(ts[None, :], xs.T, np.repeat(self.p[:, None], self.s, axis=1))
        f = np.array(f).T
        J = np.array(J).reshape(self.n, self.s, self.n).transpose(1, 0, 2)   # (s, n, n)
        return f, J

    def step(self, t: float, h: float, x: np.ndarray, K: np.ndarray, tol: float = 1e-13,
             max_iter: int = 12) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Solve the stage equations; return (x_next, K, transfer matrix)."""
        n, s = self.n, self.s
        ts = t + self.c * h
        for _ in range(max_iter):
            Z = x[None, :] + h * self.A @ K
            f, J = self._eval(ts, Z)
            G = np.eye(s * n)
            for i in range(s):
                for j in range(s):
                    G[i * n:(i + 1) * n, j * n:(j + 1) * n] -= h * self.A[i, j] * J[i]
            r = (K - f).ravel()
            dK = np.linalg.solve(G, -r).reshape(s, n)
            K = K + dK
            if np.max(np.abs(h * dK)) <= tol * (1.0 + np.max(np.abs(x))):
                break
        else:
            raise RuntimeError(f"stage Newton did not converge at t={t:g}")
        dKdx = np.linalg.solve(G, np.concatenate(list(J), axis=0)).reshape(s, n, n)
        Phi = np.eye(n) + h * np.tensordot(self.b, dKdx, axes=1)
        return x + h * self.b @ K, K, Phi

    def orbit(self, omega: float, x0: np.ndarray, n_steps: int, tol: float = 1e-11,
              max_iter: int = 25, K: np.ndarray | None = None) -> Orbit:
        T = 2 * math.pi / omega
        h = T / n_steps
        x0 = np.asarray(x0, float).copy()
        if K is None:
            K = np.zeros((n_steps, self.s, self.n))
        hist = []
        for it in range(max_iter):
            X = np.empty((n_steps + 1, self.n))
            X[0] = x0
            M = np.eye(self.n)
            for j in range(n_steps):
                X[j + 1], K[j], Phi = self.step(j * h, h, X[j], K[j])
                M = Phi @ M
            r = X[-1] - x0
            hist.append(float(np.max(np.abs(r))))
            dx = np.linalg.solve(M - np.eye(self.n), -r)
            x0 = x0 + dx
            if np.max(np.abs(dx)) <= tol * (1.0 + np.max(np.abs(x0))):
                return Orbit(x0, X, K.copy(), M, T, it + 1, hist[-1])
        raise RuntimeError(f"shooting did not converge: residuals {hist}")


def scipy_residual(f: ca.Function, p: np.ndarray, omega: float, x0: np.ndarray, rtol: float = 1e-10,
                   atol: float = 1e-13, jac: ca.Function | None = None) -> tuple[float, object]:
    """Integrate one period with scipy's Radau from x0; return (max |x(T) - x0|, solution)."""
    T = 2 * math.pi / omega
    def fun(t, x):
        return np.array(f(t, x, p)).ravel()

    def jf(t, x):
        return np.array(jac(t, x, p)[1])

    sol = solve_ivp(fun, (0.0, T), x0, method="Radau", rtol=rtol, atol=atol, jac=None if jac is None else jf,
                    dense_output=True)
    if not sol.success:
        raise RuntimeError(sol.message)
    return float(np.max(np.abs(sol.y[:, -1] - x0))), sol


def harmonic(orbit: Orbit, observable, k: int = 1, tableau: str = "radau") -> complex:
    """c_k = (1/T) int_0^T y(t) exp(-i k Omega t) dt, y = observable(t, X) (vectorized over rows of X),
    from the collocation polynomials.

    The stage values are interpolated on each step (degree-s polynomial through
    x_j and the stage states), integrated by an 8-point Gauss rule.
    """
    c, A, _ = TABLEAUX[tableau]
    n_steps = orbit.K.shape[0]
    h = orbit.period / n_steps
    gx, gw = np.polynomial.legendre.leggauss(8)
    gx, gw = 0.5 * (gx + 1), 0.5 * gw
    nodes = np.concatenate([[0.0], c])
    # Lagrange basis on the nodes (0, c1, c2, c3), evaluated at the Gauss points
    Lg = np.array([[np.prod([(g - nodes[m]) / (nodes[l] - nodes[m]) for m in range(4) if m != l])
                    for l in range(4)] for g in gx])
    om = 2 * math.pi / orbit.period
    total = 0.0 + 0.0j
    for j in range(n_steps):
        Z = orbit.X[j][None, :] + h * A @ orbit.K[j]
        vals = observable((j + nodes) * h, np.vstack([orbit.X[j][None, :], Z]))
        y = Lg @ vals
        tt = (j + gx) * h
        total += h * np.sum(gw * y * np.exp(-1j * k * om * tt))
    return total / orbit.period
