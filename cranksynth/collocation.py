"""Periodic steady states by orthogonal collocation at Gauss points.

The forced problem fixes the period ``P = k 2 pi / Omega`` and the phase, so no
phase condition is needed.  Time is scaled to ``tau = t / P`` in [0, 1] so that
Omega is an ordinary parameter of the residual.  On each mesh interval
``[tau_j, tau_j + h_j]`` the unknowns are the mesh state ``x_j`` and the ``m``
stage slopes ``K_j,i`` of the m-stage Gauss-Legendre implicit Runge-Kutta method
(orthogonal collocation at Gauss points, in the Runge-Kutta basis)::

    K_j,i = P f(P (tau_j + c_i h_j), x_j + h_j sum_l a_il K_j,l, p)
    x_j+1 = x_j + h_j sum_i b_i K_j,i,        x_N = x_0.

One CasADi Function evaluates an interval's stage residual and its Jacobians;
it is ``map``-ped over all intervals and cached per (variant, ncol, ntst).
Newton is condensed interval by interval (NUMERICS.md): the stages are
eliminated with batched (2m x 2m) solves, leaving the 2 x 2 periodicity system
``(I - M) dx_0 = r``, where ``M = Phi_N-1 ... Phi_0`` is the monodromy matrix of
the discretization.  The same condensation gives the Floquet multipliers
(:mod:`cranksynth.floquet`), the continuation's bordered systems and the
design sensitivities.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from functools import cache, cached_property, lru_cache

import casadi as ca
import numpy as np

from . import floquet
from ._compile import compiled
from ._gauss import gauss_tableau, integrated_lagrange, lagrange_coefficients, lagrange_values
from .errors import ConvergenceError, ParameterError, check_omega, check_positive
from .model import NP, NX, rhs_expression, symbols
from .params import Design


@cache
def _basis(ncol: int, s: tuple[float, ...]) -> np.ndarray:
    """Cached W[q, l] = int_0^{s_q} L_l for the Gauss nodes of ncol."""
    c, _, _ = gauss_tableau(ncol)
    return integrated_lagrange(c, np.array(s))


@cache
def _lagrange_coef(ncol: int) -> np.ndarray:
    c, _, _ = gauss_tableau(ncol)
    return lagrange_coefficients(c)


@cache
def _quadrature(ncol: int, nq: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss rule on [0, 1] (nodes, weights) and the basis W at the nodes."""
    xg, wg = np.polynomial.legendre.leggauss(nq)
    s = (xg + 1) / 2
    return s, wg / 2, _basis(ncol, tuple(s))


class MeshWarning(UserWarning):
    """The mesh is too coarse for the requested accuracy."""


@dataclass(frozen=True)
class CollocationOptions:
    """How periodic orbits are discretized and solved.

    Parameters
    ----------
    ncol : int
        Gauss collocation points per interval, 1..7 (order 2 ncol at mesh points).
    ntst : int or None
        Number of mesh intervals.  None chooses it from the period:
        ``max(ntst_min, ceil(P / h_max))``.
    h_max : float
        Largest interval length in dimensionless time when ntst is None
        (the free period is 2 pi), > 0.
    ntst_min : int
        Smallest automatic ntst, >= 2.
    tol : float
        Newton tolerance on the scaled residual (stage residuals divided by
        P, continuity residuals), in (0, 1e-3].
    max_iter : int
        Newton iteration limit, >= 1.
    mesh_check : bool
        After convergence, re-solve on a mesh of half the intervals and warn
        (:class:`MeshWarning`) if the Richardson estimate of the multiplier
        error exceeds ``mesh_tol``.
    mesh_tol : float
        Accuracy asked of the multipliers by the mesh check.
    samples_per_interval : int
        Dense output samples per interval for ``orbit.t``/``orbit.v``, >= 1.
    """

    ncol: int = 4
    ntst: int | None = None
    h_max: float = 0.4
    ntst_min: int = 24
    tol: float = 1e-11
    max_iter: int = 25
    mesh_check: bool = False
    mesh_tol: float = 1e-9
    samples_per_interval: int = 8

    def __post_init__(self) -> None:
        if not isinstance(self.ncol, (int, np.integer)) or not 1 <= self.ncol <= 7:
            raise ParameterError("ncol", self.ncol, "an integer 1..7")
        if self.ntst is not None and (not isinstance(self.ntst, (int, np.integer)) or self.ntst < 2):
            raise ParameterError("ntst", self.ntst, "an integer >= 2 or None")
        check_positive("h_max", self.h_max)
        if int(self.ntst_min) < 2:
            raise ParameterError("ntst_min", self.ntst_min, ">= 2")
        tol = check_positive("tol", self.tol)
        if tol > 1e-3:
            raise ParameterError("tol", tol, "(0, 1e-3]")
        if int(self.max_iter) < 1:
            raise ParameterError("max_iter", self.max_iter, ">= 1")
        check_positive("mesh_tol", self.mesh_tol)
        if int(self.samples_per_interval) < 1:
            raise ParameterError("samples_per_interval", self.samples_per_interval, ">= 1")

    def intervals(self, period: float, xi: float = 0.0) -> int:
        """The number of mesh intervals for an orbit of this period.

        Orbits sharpen as the length ratio grows (the response and its
        nonlinear terms scale with xi), so beyond xi = 0.05 the interval length
        shrinks as 0.05 / xi: at xi = 0.1 the default 0.4 becomes 0.2, which
        brings the lower fold of Table 6.1 case 12 within 6e-8 of the
        tight-tolerance shooting reference (at 0.3 it was 2e-6 off).
        """
        if self.ntst is not None:
            return int(self.ntst)
        h = self.h_max * 0.05 / xi if xi > 0.05 else self.h_max
        return max(int(self.ntst_min), int(math.ceil(period / h)))


# ---------------------------------------------------------------------------
# The discretized system
# ---------------------------------------------------------------------------


def stage_residual(variant: str, ncol: int):
    """Symbols and the SX stage residual of one collocation interval.

    Returns ``(x_j, K_j, tau_j, h_j, p, k, R)`` with
    ``R_i = K_i - P f(P (tau_j + c_i h_j), x_j + h_j sum_l a_il K_l, p)``,
    ``P = 2 pi k / Omega``.  Every function of the interval (residual and
    Jacobians here, second derivatives in :mod:`.sensitivity`, the NLP's
    constraints in :mod:`.design.nlp`) is built from this one expression.
    """
    c, A, _ = gauss_tableau(ncol)
    sym = symbols()
    f = ca.Function("f", [sym.t, sym.x, sym.p], [rhs_expression(sym, variant)])
    xj = ca.SX.sym("xj", NX)
    K = ca.SX.sym("K", NX * ncol)
    tau = ca.SX.sym("tau")
    h = ca.SX.sym("h")
    p = ca.SX.sym("p", NP)
    k = ca.SX.sym("k")
    P = 2 * ca.pi * k / p[NP - 1]
    Ks = [K[NX * i:NX * (i + 1)] for i in range(ncol)]
    R = []
    for i in range(ncol):
        Xi = xj + h * sum(A[i, l] * Ks[l] for l in range(ncol))
        R.append(Ks[i] - P * f(P * (tau + c[i] * h), Xi, p))
    return xj, K, tau, h, p, k, ca.vertcat(*R)


@cache
def _interval_function(variant: str, ncol: int) -> ca.Function:
    """One interval: (x_j, K_j, tau_j, h_j, p, k) -> [R | dR/dK | dR/dx | dR/dp]^T.

    The transposed block layout makes the mapped output, read column-major
    into a C-ordered numpy array of shape (N, 2m, 1 + 2m + 2 + NP), come out as
    ``[j, row, column]`` of the per-interval block: no copies or transposes.
    """
    xj, K, tau, h, p, k, R = stage_residual(variant, ncol)
    block = ca.densify(ca.horzcat(R, ca.jacobian(R, K), ca.jacobian(R, xj), ca.jacobian(R, p)))
    fun = ca.Function(f"interval_{variant}_{ncol}", [xj, K, tau, h, p, k], [block.T],
                      ["x", "K", "tau", "h", "p", "k"], ["block"])
    return compiled(fun)


@cache
def _mapped(variant: str, ncol: int, ntst: int) -> ca.Function:
    # p and k are shared by all intervals (reduce_in), the rest is mapped.
    return _interval_function(variant, ncol).map(f"intervals_{ntst}", "serial", ntst, [4, 5], [])


class _Evaluator:
    """Zero-copy evaluation of the mapped interval function into numpy buffers."""

    def __init__(self, F: ca.Function, ntst: int, ncol: int) -> None:
        m2 = NX * ncol
        self.buf, self.trigger = F.buffer()
        self.x = np.zeros((ntst, NX))
        self.K = np.zeros((ntst, m2))
        self.tau = np.zeros(ntst)
        self.h = np.zeros(ntst)
        self.p = np.zeros(NP)
        self.k = np.zeros(1)
        self.out = np.zeros((ntst, m2, 1 + m2 + NX + NP))
        for i, a in enumerate((self.x, self.K, self.tau, self.h, self.p, self.k)):
            self.buf.set_arg(i, memoryview(a))
        self.buf.set_res(0, memoryview(self.out))

    def __call__(self, x, K, p) -> np.ndarray:
        self.x[...] = x
        self.K[...] = K
        self.p[...] = p
        self.trigger()
        return self.out


@dataclass(frozen=True)
class Mesh:
    """A mesh of [0, 1]: left ends ``tau`` and widths ``h`` (ntst each)."""

    tau: np.ndarray
    h: np.ndarray

    @classmethod
    def uniform(cls, ntst: int) -> Mesh:
        edges = np.linspace(0.0, 1.0, ntst + 1)
        return cls(edges[:-1].copy(), np.diff(edges))

    @property
    def ntst(self) -> int:
        return len(self.h)


@dataclass(frozen=True)
class Linearization:
    """The condensed linearization of the collocation system at a point.

    With ``dK_j = -(a_j + B_j dx_j + E_j dp)`` the stage corrections and
    ``dx_j+1 = Phi_j dx_j + c_j + G_j dp`` the mesh recursion, the monodromy
    is ``M = Phi_N-1 ... Phi_0``.

    Attributes
    ----------
    R : (N, 2m) stage residuals;  C : (N, 2) continuity residuals
    a : (N, 2m); B : (N, 2m, 2); E : (N, 2m, NP)
    Phi : (N, 2, 2); c : (N, 2); G : (N, 2, NP)
    RK : (N, 2m, 2m) stage Jacobians dR/dK
    """

    R: np.ndarray
    C: np.ndarray
    a: np.ndarray
    B: np.ndarray
    E: np.ndarray
    Phi: np.ndarray
    c: np.ndarray
    G: np.ndarray
    RK: np.ndarray

    def residual_norm(self, period: float) -> float:
        return float(max(np.abs(self.R).max() / period, np.abs(self.C).max()))


class System:
    """The collocation system of one (design variant, ncol, mesh, k).

    Parameters are passed at evaluation, so one System serves a whole branch.
    """

    def __init__(self, variant: str, ncol: int, mesh: Mesh, k: int = 1) -> None:
        self.variant = variant
        self.ncol = ncol
        self.mesh = mesh
        self.k = int(k)
        self.c, self.A, self.b = gauss_tableau(ncol)
        self.F = _mapped(variant, ncol, mesh.ntst)
        self._eval = _Evaluator(self.F, mesh.ntst, ncol)
        self._eval.tau[...] = mesh.tau
        self._eval.h[...] = mesh.h
        self._eval.k[...] = self.k
        # Bmat maps an interval's stacked stages to sum_i b_i K_i.
        self.Bmat = np.kron(self.b[None, :], np.eye(NX))

    @property
    def ntst(self) -> int:
        return self.mesh.ntst

    def period(self, omega: float) -> float:
        return 2.0 * math.pi * self.k / omega

    def linearize(self, x: np.ndarray, K: np.ndarray, p: np.ndarray) -> Linearization:
        """Evaluate residuals and the condensed linearization.

        x : (N, 2) mesh states x_0..x_N-1;  K : (N, 2m) stages;  p : (NP,)
        """
        m2 = NX * self.ncol
        blk = self._eval(x, K, p)
        RK = blk[:, :, 1:1 + m2]
        R = blk[:, :, 0].copy()
        # Solve for [a | B | E] = RK^-1 [R | Rx | Rp] in one batched call.
        rhs = np.concatenate([blk[:, :, :1], blk[:, :, 1 + m2:]], axis=2)
        sol = np.linalg.solve(RK, rhs)
        a, B, E = sol[:, :, 0], sol[:, :, 1:1 + NX], sol[:, :, 1 + NX:]
        h = self.mesh.h
        C = x + h[:, None] * (K @ self.Bmat.T)
        C[:-1] -= x[1:]
        C[-1] -= x[0]
        hB = h[:, None, None] * self.Bmat[None]
        Phi = np.eye(NX)[None] - hB @ B
        c = C - h[:, None] * (a @ self.Bmat.T)
        G = -(hB @ E)
        return Linearization(R, C, a, B, E, Phi, c, G, RK.copy())

    def newton_step(self, lin: Linearization):
        """Solve the condensed Newton system for (dx, dK) at fixed parameters.

        Returns dx (N, 2), dK (N, 2m) and the monodromy M.
        """
        Ps, qs = floquet.affine_prefix(lin.Phi, lin.c)
        M = Ps[-1]
        dx0 = np.linalg.solve(np.eye(NX) - M, qs[-1])
        dx = (Ps[:-1] @ dx0) + qs[:-1]
        dK = -(lin.a + np.einsum("jab,jb->ja", lin.B, dx))
        return dx, dK, M

    def refine_interval(self, j: int, xj: np.ndarray, Kguess, p: np.ndarray, nsub: int,
                        tol: float = 1e-13):
        """Re-integrate interval j with nsub Gauss sub-steps from x_j.

        The mesh value x_j is superconvergent (error O(h^2m)) but the
        polynomial inside an interval is only O(h^(m+1)); sub-stepping from
        x_j makes interior values about as accurate as the mesh values.  Used
        to locate max |v| to the accuracy of the multipliers.

        Returns the sub-mesh left ends (tau), widths, states (nsub+1, 2) and
        stages (nsub, 2m).
        """
        fun = _interval_function(self.variant, self.ncol)
        hs = self.mesh.h[j] / nsub
        taus = self.mesh.tau[j] + hs * np.arange(nsub)
        xs = np.empty((nsub + 1, NX))
        Ks = np.empty((nsub, NX * self.ncol))
        xs[0] = xj
        m2 = NX * self.ncol
        for i in range(nsub):
            K = np.asarray(Kguess(taus[i], hs)).ravel()
            for _ in range(20):
                blk = np.asarray(fun(xs[i], K, taus[i], hs, p, self.k)).T
                R = blk[:, 0]
                if np.abs(R).max() < tol * max(1.0, np.abs(K).max()):
                    break
                K = K - np.linalg.solve(blk[:, 1:1 + m2], R)
            else:
                raise ConvergenceError("sub-step refinement did not converge", 20,
                                       [float(np.abs(R).max())])
            Ks[i] = K
            xs[i + 1] = xs[i] + hs * (self.Bmat @ K)
        return taus, np.full(nsub, hs), xs, Ks


@lru_cache(maxsize=128)
def _system(variant: str, ncol: int, ntst: int, k: int) -> System:
    return System(variant, ncol, Mesh.uniform(ntst), k)


# ---------------------------------------------------------------------------
# The result
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class PeriodicOrbit:
    """A periodic steady state of eq. (4.21) on its collocation mesh.

    Attributes
    ----------
    design : Design
    omega : float
        Frequency ratio Omega.
    k : int
        Period multiple: the orbit has period ``k 2 pi / Omega`` (1 for the
        ordinary response, 2 on period-doubled branches).
    period : float
        ``k 2 pi / Omega`` in dimensionless time.
    mesh_x : (N+1, 2) ndarray
        States (v, v') at the mesh points tau_j (x_N = x_0).
    stages : (N, ncol, 2) ndarray
        Stage slopes dx/dtau at the Gauss points of each interval.
    t, v, vdot : ndarray
        Dense samples of the solution over one period (for plotting).
    monodromy : (2, 2) ndarray
        Monodromy matrix of the discretization (condensed collocation Jacobian).
    multipliers : (2,) complex ndarray
        Floquet multipliers, sorted by decreasing modulus.
    stable : bool
        All multipliers strictly inside the unit circle.
    amplitude : float
        max |v| over the period, computed on first access: located on the
        collocation polynomial, then refined by Gauss sub-steps from the
        (superconvergent) mesh state, so it is as accurate as the multipliers.
    amplitude_fast : float
        max |v| on the collocation polynomial itself (error O(h^(ncol+1));
        what branches store for plotting).
    norm : float
        RMS of v over the period, sqrt((1/P) int v^2 dt).
    iterations : int
        Newton iterations used.
    residuals : tuple of float
        Residual norm history.
    options : CollocationOptions
    """

    design: Design
    omega: float
    k: int
    period: float
    mesh_tau: np.ndarray = field(repr=False)
    mesh_h: np.ndarray = field(repr=False)
    mesh_x: np.ndarray = field(repr=False)
    stages: np.ndarray = field(repr=False)
    monodromy: np.ndarray = field(repr=False)
    multipliers: np.ndarray
    stable: bool
    amplitude_fast: float
    norm: float
    iterations: int
    residuals: tuple = field(repr=False)
    options: CollocationOptions = field(repr=False)
    @cached_property
    def _dense(self) -> tuple[np.ndarray, np.ndarray]:
        n = self.options.samples_per_interval
        s = np.arange(n) / n
        W = _basis(self.ncol, tuple(s))                                   # (n, m)
        X = self.mesh_x[:-1, None, :] + self.mesh_h[:, None, None] * np.einsum(
            "qm,jmn->jqn", W, self.stages)
        tau = (self.mesh_tau[:, None] + s[None, :] * self.mesh_h[:, None]).ravel()
        X = np.vstack([X.reshape(-1, NX), self.mesh_x[-1]])
        return np.append(tau, 1.0) * self.period, X

    @cached_property
    def amplitude(self) -> float:
        return _refined_amplitude(self)

    @property
    def t(self) -> np.ndarray:
        """Dense sample times over one period (samples_per_interval per interval)."""
        return self._dense[0]

    @property
    def v(self) -> np.ndarray:
        """Deflection v at :attr:`t`."""
        return self._dense[1][:, 0]

    @property
    def vdot(self) -> np.ndarray:
        """Velocity v' at :attr:`t`."""
        return self._dense[1][:, 1]

    @property
    def ntst(self) -> int:
        return len(self.mesh_h)

    @property
    def ncol(self) -> int:
        return self.stages.shape[1]

    @property
    def x0(self) -> np.ndarray:
        """State (v, v') at t = 0."""
        return self.mesh_x[0].copy()

    @property
    def spectral_radius(self) -> float:
        return float(np.abs(self.multipliers).max())

    def _eval_intervals(self, j: np.ndarray, s: np.ndarray) -> np.ndarray:
        c, _, _ = gauss_tableau(self.ncol)
        W = integrated_lagrange(c, s)                       # (q, m), arbitrary s
        Kj = self.stages[j]                                 # (q, m, 2)
        return self.mesh_x[j] + self.mesh_h[j][:, None] * np.einsum("qm,qmn->qn", W, Kj)

    def _locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tau = np.mod(np.asarray(t, float) / self.period, 1.0)
        edges = np.append(self.mesh_tau, 1.0)
        j = np.clip(np.searchsorted(edges, tau, side="right") - 1, 0, self.ntst - 1)
        s = (tau - self.mesh_tau[j]) / self.mesh_h[j]
        return j, s

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """State (v, v') at times t (periodically extended); shape (..., 2)."""
        t = np.asarray(t, float)
        j, s = self._locate(t.ravel())
        return self._eval_intervals(j, s).reshape(t.shape + (NX,))

    def harmonics(self, kmax: int) -> tuple[np.ndarray, np.ndarray]:
        """Amplitudes 2|c_n| and phases arg(c_n) of v for n = 0..kmax.

        ``c_n = (1/P) int_0^P v(t) exp(-i n 2 pi t / P) dt`` with P the orbit's
        period, so n counts multiples of the orbit's base frequency
        (``Omega / k``).  The integral is a Gauss rule with ncol + 8 + 2 kmax/ntst
        points per interval on the collocation polynomial: exact for the
        polynomial part and far below the discretization error for the
        exponential.  The n = 0 entry is the mean |c_0| (not doubled).
        """
        kmax = int(kmax)
        if kmax < 0:
            raise ParameterError("kmax", kmax, ">= 0")
        nq = self.ncol + 8 + int(math.ceil(2 * kmax / self.ntst))
        s, w, W = _quadrature(self.ncol, nq)
        v = (self.mesh_x[:-1, None, 0] + self.mesh_h[:, None]
             * np.einsum("qm,jm->jq", W, self.stages[:, :, 0])).ravel()
        tau = (self.mesh_tau[:, None] + s[None, :] * self.mesh_h[:, None]).ravel()
        ww = (w[None, :] * self.mesh_h[:, None]).ravel()
        n = np.arange(kmax + 1)
        cn = (np.exp(-2j * np.pi * np.outer(n, tau)) * (ww * v)[None, :]).sum(axis=1)
        amp = 2 * np.abs(cn)
        amp[0] = abs(cn[0].real)
        return amp, np.angle(cn)

    def harmonic(self, n: int) -> float:
        """Amplitude 2|c_n| of the n-th harmonic of the base frequency Omega/k."""
        return float(self.harmonics(n)[0][n])

    def as_dict(self) -> dict:
        return {
            "design": self.design.as_dict(), "omega": self.omega, "k": self.k,
            "period": self.period, "amplitude": self.amplitude, "norm": self.norm,
            "amplitude_fast": self.amplitude_fast,
            "stable": bool(self.stable), "multipliers": self.multipliers,
            "spectral_radius": self.spectral_radius, "ntst": self.ntst, "ncol": self.ncol,
            "iterations": self.iterations, "x0": self.x0,
            "harmonics": self.harmonics(6)[0],
        }


# ---------------------------------------------------------------------------
# Amplitude and norm on the collocation polynomial
# ---------------------------------------------------------------------------


def _amplitude(mesh: Mesh, x: np.ndarray, K: np.ndarray, ncol: int) -> tuple[float, float]:
    """max |v| and the RMS norm of v, on the collocation polynomial.

    The extreme is bracketed by dense samples, then refined by Newton on
    v'(s) = 0 within the interval (v is a polynomial of degree ncol there).
    """
    N = mesh.ntst
    K0 = K.reshape(N, ncol, NX)[:, :, 0]
    ns = 4 * ncol
    W = _basis(ncol, tuple(np.arange(ns + 1) / ns))
    V = x[:, None, 0] + mesh.h[:, None] * (K0 @ W.T)                   # (N, ns+1)
    amp = float(np.abs(V).max())
    coef = _lagrange_coef(ncol)                                       # L_l, highest first
    for sign, idx in ((1.0, int(np.argmax(V))), (-1.0, int(np.argmin(V)))):
        j, q = divmod(idx, ns + 1)
        _, val = _poly_extreme(x[j, 0], mesh.h[j], K0[j], coef, q / ns, sign)
        amp = max(amp, abs(val))
    s, w, Wg = _quadrature(ncol, ncol + 2)   # v^2 has degree 2 ncol: exact
    Vg = x[:, None, 0] + mesh.h[:, None] * (K0 @ Wg.T)
    norm = math.sqrt(float(np.sum(mesh.h[:, None] * w[None, :] * Vg**2)))
    return amp, norm


def _poly_extreme(x0v: float, h: float, K0: np.ndarray, coef: np.ndarray, s0: float,
                  sign: float) -> tuple[float, float]:
    """Newton on v'(s) = 0 for one interval's polynomial; returns (s, v(s))."""
    dpoly = h * (K0 @ coef)
    vpoly = np.polyint(dpoly)
    ddpoly = np.polyder(dpoly)
    sj = s0
    for _ in range(30):
        d2 = np.polyval(ddpoly, sj)
        if d2 == 0.0:
            break
        step = np.polyval(dpoly, sj) / d2
        sj -= step
        if abs(step) < 1e-15:
            break
    if not 0.0 <= sj <= 1.0:
        grid = np.linspace(0.0, 1.0, 65)
        vals = sign * np.polyval(vpoly, grid)
        sj = grid[int(np.argmax(vals))]
    return sj, x0v + np.polyval(vpoly, sj) - np.polyval(vpoly, 0.0)


def _refined_amplitude(orb: PeriodicOrbit, nsub: int = 4) -> float:
    """max |v| accurate to the mesh values' superconvergent order."""
    system = _system(orb.design.variant, orb.ncol, orb.ntst, orb.k)
    p = np.array(orb.design.vector(orb.omega))
    c, _, _ = gauss_tableau(orb.ncol)
    coef = _lagrange_coef(orb.ncol)
    N, ns = orb.ntst, 4 * orb.ncol
    W = _basis(orb.ncol, tuple(np.arange(ns + 1) / ns))
    K0 = orb.stages[:, :, 0]
    V = orb.mesh_x[:-1, None, 0] + orb.mesh_h[:, None] * (K0 @ W.T)

    def kguess(tau, hs):
        # stages of the sub-step from the coarse polynomial's derivative
        ts = (tau + c * hs) * orb.period
        j, s = orb._locate(ts)
        L = lagrange_values(c, s)
        return np.einsum("qm,qmn->qn", L, orb.stages[j]).ravel()

    best = 0.0
    for sign in (1.0, -1.0):
        idx = int(np.argmax(sign * V))
        j0, q = divmod(idx, ns + 1)
        # the extreme may sit just across an interval boundary: try neighbours
        cands = {j0} | ({(j0 - 1) % N} if q <= 1 else set()) | ({(j0 + 1) % N} if q >= ns - 1 else set())
        for j in cands:
            taus, hs, xs, Ks = system.refine_interval(j, orb.mesh_x[j], kguess, p, nsub)
            Ks0 = Ks.reshape(nsub, orb.ncol, NX)[:, :, 0]
            Vs = xs[:-1, None, 0] + hs[:, None] * (Ks0 @ W.T)
            i, qq = divmod(int(np.argmax(sign * Vs)), ns + 1)
            _, val = _poly_extreme(xs[i, 0], hs[i], Ks0[i], coef, qq / ns, sign)
            best = max(best, abs(val), float(np.abs(Vs).max()))
    return float(best)


# ---------------------------------------------------------------------------
# Guesses
# ---------------------------------------------------------------------------


def _linear_guess(system: System, design: Design, omega: float):
    """Stages and mesh states of the linear response (4.24)-(4.26)."""
    from .model import linear_response

    X, ph = linear_response(design.xi, design.mu2, omega)
    P = system.period(omega)
    tau = system.mesh.tau
    t = P * tau
    x = np.stack([X * np.sin(omega * t - ph), X * omega * np.cos(omega * t - ph)], axis=1)
    ts = P * (tau[:, None] + system.c[None, :] * system.mesh.h[:, None])
    dv = X * omega * np.cos(omega * ts - ph)
    dvd = -X * omega**2 * np.sin(omega * ts - ph)
    K = P * np.stack([dv, dvd], axis=2).reshape(system.ntst, -1)
    return x, K


def _guess_from_function(system: System, omega: float, fun, dfun):
    """Mesh states and stages from callables x(t) and x'(t) (arrays (.., 2))."""
    P = system.period(omega)
    t = P * system.mesh.tau
    ts = P * (system.mesh.tau[:, None] + system.c[None, :] * system.mesh.h[:, None])
    x = fun(t)
    K = P * dfun(ts.ravel()).reshape(system.ntst, -1)
    return x, K


def _guess_from_orbit(system: System, orbit: PeriodicOrbit, omega: float):
    """Reuse an orbit as a guess (same mesh: as is; else interpolated)."""
    if (orbit.ntst == system.ntst and orbit.ncol == system.ncol and orbit.k == system.k
            and np.allclose(orbit.mesh_h, system.mesh.h)):
        return orbit.mesh_x[:-1].copy(), orbit.stages.reshape(orbit.ntst, -1).copy()
    if orbit.k != system.k:
        raise ParameterError("guess", f"orbit with k={orbit.k}", f"an orbit with k={system.k}")
    # Different mesh: evaluate in phase (tau), so an orbit at
    # a neighbouring Omega maps onto the same forcing phase.
    scale = orbit.period / system.period(omega)

    def fun(t):
        return orbit(np.asarray(t) * scale)

    def dfun(t):
        # x'(t) from the polynomial's stage interpolation; the derivative of the
        # guess in the new time is the old derivative times scale.
        t = np.asarray(t) * scale
        j, s = orbit._locate(t)
        c, _, _ = gauss_tableau(orbit.ncol)
        L = lagrange_values(c, s)
        dtau = np.einsum("qm,qmn->qn", L, orbit.stages[j])
        return dtau / orbit.period * scale

    return _guess_from_function(system, omega, fun, dfun)


def _simulation_guess(system: System, design: Design, omega: float, periods: int = 60):
    """The last period of a long simulation from the linear-response state.

    Used where the linear guess is poor (near resonance at larger xi): the
    simulation settles on the stable response that a physical rod would show.
    """
    from .model import linear_response, rhs_function
    from .simulate import SimulationOptions, _grid_integrator, simulate

    X, ph = linear_response(design.xi, design.mu2, omega)
    Pf = 2 * math.pi / omega
    # Enough forcing periods for transients to decay by ~exp(-12) at rate mu2:
    # Newton then converges from there in a few iterations.
    n_per = min(4000, max(periods, int(math.ceil(12.0 / max(design.mu2, 1e-3) / Pf))))
    tr = simulate(design, omega, t_end=n_per * Pf, v0=-X * math.sin(ph),
                  vdot0=X * omega * math.cos(ph),
                  options=SimulationOptions(rtol=1e-9, atol=1e-12, samples_per_period=4))
    P = system.period(omega)
    nodes = np.concatenate([P * system.mesh.tau,
                            (P * (system.mesh.tau[:, None] + system.c[None, :]
                                  * system.mesh.h[:, None])).ravel()])
    grid = np.unique(nodes)
    # One orbit period on exactly the nodes needed, started a whole number of
    # forcing periods in, so the forcing phase at each node is right.
    start = grid[0] if grid[0] == 0.0 else 0.0
    rel = tuple(np.concatenate([[0.0], grid[grid > start]]))
    F = _grid_integrator(design.variant, 1e-10, 1e-12, 100000, rel)
    res = F(x0=np.array([tr.v[-1], tr.vdot[-1], n_per * Pf]), p=design.vector(omega))
    xs = np.vstack([[tr.v[-1], tr.vdot[-1]], np.asarray(res["xf"])[:2].T])
    states = xs[np.searchsorted(np.asarray(rel), nodes)]
    f = rhs_function(design.variant)
    fx = np.asarray(f(nodes[None, :] + n_per * Pf, states.T, design.vector(omega))).T
    N, m = system.ntst, system.ncol
    x = states[:N]
    K = P * fx[N:].reshape(N, m * NX)
    return x, K


# ---------------------------------------------------------------------------
# Newton
# ---------------------------------------------------------------------------


def solve_collocation(system: System, p: np.ndarray, x: np.ndarray, K: np.ndarray,
                      tol: float, max_iter: int):
    """Damped condensed Newton at fixed parameters.

    Returns
    -------
    x, K, lin, history
        The solution, the linearization at it (for the multipliers) and the
        residual history.

    Raises
    ------
    ConvergenceError
    """
    P = system.period(p[-1])
    lin = system.linearize(x, K, p)
    r = lin.residual_norm(P)
    history = [r]
    it = 0
    while r > tol:
        if it >= max_iter:
            raise ConvergenceError("collocation Newton did not converge", it, history)
        dx, dK, _ = system.newton_step(lin)
        lam = 1.0
        while True:
            xt, Kt = x + lam * dx, K + lam * dK
            lin_t = system.linearize(xt, Kt, p)
            rt = lin_t.residual_norm(P)
            # Accept full steps near convergence (quadratic phase) and any step
            # that reduces the residual; otherwise backtrack.
            if np.isfinite(rt) and (rt < r or rt < 10 * tol):
                break
            lam *= 0.5
            if lam < 1e-4:
                raise ConvergenceError("collocation Newton: line search failed", it + 1,
                                       history + [rt])
        x, K, lin, r = xt, Kt, lin_t, rt
        it += 1
        history.append(r)
    return x, K, lin, history, it


def _build_orbit(system: System, design: Design, omega: float, x: np.ndarray, K: np.ndarray,
                 lin: Linearization, history, it: int, options: CollocationOptions) -> PeriodicOrbit:
    M = floquet.monodromy(lin.Phi)
    mults = floquet.multipliers(M)
    amp, norm = _amplitude(system.mesh, x, K, system.ncol)
    return PeriodicOrbit(
        design=design, omega=float(omega), k=system.k, period=system.period(omega),
        mesh_tau=system.mesh.tau, mesh_h=system.mesh.h,
        mesh_x=np.vstack([x, x[:1]]), stages=K.reshape(system.ntst, system.ncol, NX),
        monodromy=M, multipliers=mults, stable=bool(np.all(np.abs(mults) < 1.0)),
        amplitude_fast=amp, norm=norm, iterations=it, residuals=tuple(history), options=options)


def periodic_orbit(design: Design, omega: float, guess: PeriodicOrbit | None = None,
                   options: CollocationOptions | None = None, k: int = 1) -> PeriodicOrbit:
    """The periodic steady state of eq. (4.21) at frequency ratio ``omega``.

    Parameters
    ----------
    design : Design
    omega : float
        Frequency ratio Omega > 0.
    guess : PeriodicOrbit, optional
        A nearby orbit (e.g. at a neighbouring Omega) to start Newton from.
        Without one, Newton starts from the linear response (4.24); if that
        fails, from the last period of a long simulation.
    options : CollocationOptions, optional
    k : int, default 1
        Period multiple: solve for an orbit of period ``k 2 pi / Omega``
        (k = 2 for period-doubled responses).  A period-k solve from the
        linear guess converges to the period-1 orbit; start period-doubled
        branches from :func:`cranksynth.floquet.pd_guess` or continuation.

    Returns
    -------
    PeriodicOrbit

    Raises
    ------
    ParameterError
        Invalid omega, design or options.
    ConvergenceError
        Newton failed from every start; carries the residual history.

    Examples
    --------
    >>> import cranksynth as cs
    >>> orb = cs.periodic_orbit(cs.Design(S=0.5, xi=0.01, mu2=0.02), omega=1.5)
    >>> orb.stable, round(orb.amplitude, 6)
    (True, 0.011463)
    """
    if not isinstance(design, Design):
        raise ParameterError("design", design, "a cranksynth.Design")
    omega = check_omega(omega)
    if not isinstance(k, (int, np.integer)) or k < 1:
        raise ParameterError("k", k, "an integer >= 1")
    opts = options or CollocationOptions()
    P = 2 * math.pi * k / omega
    system = _system(design.variant, opts.ncol, opts.intervals(P, design.xi), int(k))
    p = np.array(design.vector(omega))
    starts = []
    if guess is not None:
        starts.append(("guess", lambda: _guess_from_orbit(system, guess, omega)))
    starts.append(("linear", lambda: _linear_guess(system, design, omega)))
    starts.append(("simulation", lambda: _simulation_guess(system, design, omega)))
    failures = []
    for name, make in starts:
        x, K = make()
        try:
            x, K, lin, hist, it = solve_collocation(system, p, x, K, opts.tol, opts.max_iter)
        except ConvergenceError as exc:
            failures.append((name, exc))
            continue
        orb = _build_orbit(system, design, omega, x, K, lin, hist, it, opts)
        if opts.mesh_check:
            _check_mesh(orb, design, omega, opts)
        return orb
    last = failures[-1][1]
    msg = "; ".join(f"from the {n} start: {e}" for n, e in failures)
    raise ConvergenceError(f"no periodic orbit found at Omega={omega}: {msg}", last.iterations,
                           last.residuals)


def mesh_error_estimate(orbit: PeriodicOrbit) -> float:
    """Richardson estimate of the multipliers' discretization error.

    Re-solves on a mesh of half the intervals (the method converges at
    order 2 ncol) and returns ``|lambda_N - lambda_N/2| / (2^(2 ncol) - 1)``.
    """
    opts = orbit.options
    coarse = CollocationOptions(ncol=opts.ncol, ntst=max(2, orbit.ntst // 2), tol=opts.tol,
                                max_iter=opts.max_iter)
    o2 = periodic_orbit(orbit.design, orbit.omega, guess=orbit, options=coarse, k=orbit.k)
    diff = floquet.multiplier_distance(orbit.multipliers, o2.multipliers)
    return diff / (2 ** (2 * opts.ncol) - 1)


def _check_mesh(orb: PeriodicOrbit, design: Design, omega: float, opts: CollocationOptions) -> None:
    err = mesh_error_estimate(orb)
    if err > opts.mesh_tol:
        warnings.warn(
            f"mesh of ntst={orb.ntst} may be too coarse at Omega={omega:g} (xi={design.xi:g}): "
            f"estimated multiplier error {err:.1e} > mesh_tol {opts.mesh_tol:.0e}; "
            f"increase ntst or decrease h_max", MeshWarning, stacklevel=3)
