"""Tight-tolerance shooting reference for any model of the n-state contract (the N-mode rod).

The counterpart of the single-mode reference in bench/auto_vs_cranksynth.py for
models it cannot transcribe by hand: the right-hand side is the model's own
CasADi expression (the same equations AUTO reads from the generated .ode file
and cranksynth collocates), and what is independent of both is the method:
scipy's DOP853 at rtol 1e-12, atol 1e-14 on the state, its variational
equations and its Omega-sensitivity, integrated in the forcing phase
``theta = Omega t`` over ``[theta0, theta0 + 2 pi]`` (so Omega is an ordinary
parameter of the flow).

A special point is refined by Newton's method on ``(z0, Omega)`` (the phase
theta0 of the start fixed) for

* ``z(theta0 + 2 pi) - z0 = 0`` (one forcing period maps z0 to itself), with the
  exact Jacobian ``[M - I, dz/dOmega]``;
* ``psi(M) = 0``: ``det(M - I)`` (LP), ``det(M + I)`` (PD), ``|mu|^2 - 1`` of the
  complex pair nearest the unit circle (NS, AUTO's TR), whose derivatives are
  forward differences (step 1e-7 relative) taken on perturbed copies integrated in
  the same solve, so they share its steps.

Example
-------
>>> import cranksynth as cs
>>> from bench.nmode_shooting import Shooting
>>> sh = Shooting(cs.Design(S=0.5, xi=0.01, mu2=0.02, modes=2))     # doctest: +SKIP
>>> sh.refine("PD", 1.8297, z0, theta0=0.0).omega                    # doctest: +SKIP
1.82971962...
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

RTOL, ATOL = 1e-12, 1e-14


@dataclass(frozen=True)
class ShootingPoint:
    """A special point located by shooting."""

    kind: str
    omega: float
    amplitude: float
    multipliers: np.ndarray = field(repr=False)
    z0: np.ndarray = field(repr=False)
    theta0: float = 0.0
    residual: float = float("nan")
    iterations: int = 0
    converged: bool = False
    seed_omega: float = float("nan")
    time_s: float = 0.0


def psi(kind: str, M: np.ndarray) -> float:
    """Test function of a special point on the monodromy matrix."""
    n = M.shape[0]
    if kind == "LP":
        return float(np.linalg.det(M - np.eye(n)))
    if kind == "PD":
        return float(np.linalg.det(M + np.eye(n)))
    if kind in ("NS", "TR"):
        mu = np.linalg.eigvals(M)
        cplx = mu[np.abs(mu.imag) > 1e-10]
        if not len(cplx):
            return float("nan")
        m = cplx[np.argmin(np.abs(np.abs(cplx) - 1.0))]
        return float(abs(m) ** 2 - 1.0)
    raise ValueError(f"kind must be LP, PD, NS or TR, got {kind!r}")


class Shooting:
    """Shooting on one forcing period of ``design`` (any configured model)."""

    def __init__(self, design, output: np.ndarray | None = None) -> None:
        self.design = design
        model = design.model
        n = self.n = model.n
        self.output = np.asarray(model.output if output is None else output, float)
        th, om = ca.SX.sym("theta"), ca.SX.sym("omega")
        z = ca.SX.sym("z", n)
        Phi, S = ca.SX.sym("Phi", n, n), ca.SX.sym("S", n)
        pv = ca.vertcat(*[float(v) for v in design.vector(1.0)[:-1]], om)
        g = model.expression(th / om, z, pv) / om           # dz/dtheta
        J = ca.jacobian(g, z)
        gom = ca.jacobian(g, om)
        y = ca.vertcat(z, ca.vec(Phi), S)
        dy = ca.vertcat(g, ca.vec(ca.mtimes(J, Phi)), ca.mtimes(J, S) + gom)
        self.ny = int(y.numel())
        self._f = ca.Function("shoot", [th, y, om], [dy])
        self._g = ca.Function("rhs", [th, z, om], [g])
        self._maps: dict[int, ca.Function] = {}

    def _mapped(self, k: int) -> ca.Function:
        if k not in self._maps:
            self._maps[k] = self._f.map(k)
        return self._maps[k]

    def flow(self, theta0: float, z0s: np.ndarray, omegas: np.ndarray, dense: bool = False):
        """Copies (z0s (K, n), omegas (K,)) over one period from theta0, in one solve.

        Returns end states (K, n), monodromies (K, n, n), Omega-sensitivities (K, n)
        and the solve_ivp solution.
        """
        z0s = np.atleast_2d(np.asarray(z0s, float))
        K, n = z0s.shape
        om = np.asarray(omegas, float).reshape(1, K)
        y0 = np.zeros((self.ny, K))
        y0[:n] = z0s.T
        y0[n:n + n * n] = np.eye(n).reshape(-1, 1, order="F")
        F = self._mapped(K)

        def rhs(th, y):
            return np.asarray(F(th, y.reshape(self.ny, K, order="F"), om)).ravel(order="F")

        sol = solve_ivp(rhs, (theta0, theta0 + 2 * math.pi), y0.ravel(order="F"), method="DOP853",
                        rtol=RTOL, atol=ATOL, dense_output=dense)
        if sol.status != 0:
            raise RuntimeError(f"shooting integration failed: {sol.message}")
        Y = sol.y[:, -1].reshape(self.ny, K, order="F")
        zT = Y[:n].T
        M = np.stack([Y[n:n + n * n, k].reshape(n, n, order="F") for k in range(K)])
        Sv = Y[n + n * n:].T
        return zT, M, Sv, sol

    def orbit(self, omega: float, z0, theta0: float = 0.0, tol: float = 1e-12, max_iter: int = 20):
        """Periodic orbit at fixed Omega by Newton on the shooting map: (z0, M, iterations)."""
        z = np.asarray(z0, float).copy()
        it = 0
        while it < max_iter:
            it += 1
            zT, M, _, _ = self.flow(theta0, z[None], np.array([omega]))
            dz = np.linalg.solve(M[0] - np.eye(self.n), -(zT[0] - z))
            z = z + dz
            if np.abs(dz).max() < tol:
                break
        zT, M, _, _ = self.flow(theta0, z[None], np.array([omega]))
        return z, M[0], it

    def refine(self, kind: str, omega: float, z0, theta0: float = 0.0, *, tol: float = 1e-11,
               max_iter: int = 15, max_jump: float = 0.05) -> ShootingPoint:
        """Newton's method on (z0, Omega) for a periodic orbit with psi(M) = 0 (see module)."""
        n = self.n
        u = np.r_[np.asarray(z0, float), float(omega)]
        t_start = time.perf_counter()
        converged, it, r = False, 0, np.full(n + 1, np.inf)
        while it < max_iter:
            it += 1
            hz = 1e-7 * max(1e-2, np.abs(u[:n]).max())
            hw = 1e-7 * max(1.0, abs(u[n]))
            Z = np.repeat(u[None, :n], n + 2, axis=0)
            W = np.full(n + 2, u[n])
            Z[np.arange(1, n + 1), np.arange(n)] += hz
            W[n + 1] += hw
            zT, M, Sv, _ = self.flow(theta0, Z, W)
            p0 = psi(kind, M[0])
            r = np.r_[zT[0] - u[:n], p0]
            J = np.zeros((n + 1, n + 1))
            J[:n, :n] = M[0] - np.eye(n)
            J[:n, n] = Sv[0]
            J[n, :n] = [(psi(kind, M[j + 1]) - p0) / hz for j in range(n)]
            J[n, n] = (psi(kind, M[n + 1]) - p0) / hw
            if not np.all(np.isfinite(J)) or not np.isfinite(p0):
                break
            try:
                du = np.linalg.solve(J, -r)
            except np.linalg.LinAlgError:
                break
            u = u + du
            if not np.all(np.isfinite(u)) or u[n] <= 0 or abs(du[n]) > max_jump:
                break
            if abs(du[n]) < tol and np.abs(du[:n]).max() < 10 * tol and np.abs(r).max() < 1e-8:
                converged = True
                break
        zT, M, _, sol = self.flow(theta0, u[None, :n], np.array([u[n]]), dense=True)
        r = np.r_[zT[0] - u[:n], psi(kind, M[0])]
        tt = np.linspace(sol.t[0], sol.t[-1], 4001)
        amp = float(np.abs(self.output @ sol.sol(tt)[:n]).max())
        ok = converged and np.abs(r).max() < 1e-8
        return ShootingPoint(kind=kind, omega=float(u[n]), amplitude=amp,
                             multipliers=np.linalg.eigvals(M[0]), z0=u[:n].copy(), theta0=theta0,
                             residual=float(np.abs(r).max()), iterations=it, converged=ok,
                             seed_omega=float(omega), time_s=time.perf_counter() - t_start)
