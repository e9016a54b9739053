"""The discretized collocation system of one (model, ncol, mesh, period multiple k, scheme).

:class:`System` evaluates the stage and continuity residuals and the condensed
:class:`Linearization` (the stages eliminated interval by interval, leaving the mesh
recursion ``dx_j+1 = Phi_j dx_j + c_j + G_j dp``), on the compiled interval function or, for
large and structured models, stagewise from the stage function; its Newton step solves the
n x n periodicity system, and :meth:`System.refine_interval` re-integrates one interval
with Gauss sub-steps.  The convergence tests at the rounding level of stiff models
(:func:`residuals_within`, :func:`step_converged`) are here, with the Linearization that
applies them; :func:`collocation_system` caches a System per model and uniform mesh.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from cranksynth._util.blas import single_threaded
from cranksynth.core import floquet
from cranksynth.core._gauss import tableau
from cranksynth.core.collocation.kernels import (
    CONDENSE_MAX,
    STAGEWISE_MIN,
    IntervalEvaluator,
    ValueEvaluator,
    collocation_scheme,
    interval_function,
    mapped_intervals,
    parameter_columns,
    schur_compiled,
    schur_mapped,
    stage_evaluator,
    structured,
)
from cranksynth.core.collocation.mesh import Mesh
from cranksynth.core.collocation.stages import InvertedStages, SecondOrderStages
from cranksynth.core.model import SCHEMES, Model, contract
from cranksynth.errors import ConvergenceError, ParameterError

#: A residual within this many times its estimated rounding level counts as
#: converged (:meth:`Linearization.at_rounding_level`).  The estimate
#: eps (|K| + P |f| + P |f_x| |X|) bounds the measured floor of the
#: distributed rod's rows to within a factor 0.5..1.3 (docs/distributed.md).
NOISE_FACTOR = 8.0

#: Within this many times its rounding level a residual has stagnated: Newton
#: is then converged when its next step is below the tolerance relative to the
#: size of each state (:meth:`Linearization.converged_step`, AUTO's EPSU test).
#: The rounding estimate misses cancellation inside f: the distributed rod's
#: shear rows compute (v'' - theta'') / (alpha2 eta^2) and floor at up to 14
#: times it (measured at Omega = 0.852).
STAGNATION_FACTOR = 1000.0


def residuals_within(R: np.ndarray, C: np.ndarray, noise: tuple[np.ndarray, np.ndarray] | None,
                     period: float, tol: float, factor: float) -> bool:
    """Every stage residual within tol P and every continuity residual within
    tol, or within ``factor`` times its rounding level ``noise`` (False
    without one): the test of :meth:`Linearization.at_rounding_level`."""
    if noise is None:
        return False
    nR, nC = noise
    return bool(np.all(np.abs(R) <= np.maximum(tol * period, factor * nR))
                and np.all(np.abs(C) <= np.maximum(tol, factor * nC)))


def step_converged(R: np.ndarray, C: np.ndarray, noise: tuple[np.ndarray, np.ndarray] | None,
                   period: float, tol: float, x: np.ndarray, dx: np.ndarray, K: np.ndarray,
                   dK: np.ndarray) -> bool:
    """Newton has converged as far as rounding allows: the residuals R, C have
    stagnated near their rounding level (:data:`STAGNATION_FACTOR`) and the
    next correction of every state and stage is below ``tol`` relative to
    that component's size over the orbit (1 + max |x_i|), as AUTO's EPSU.
    False without a rounding estimate (``noise`` None)."""
    if not residuals_within(R, C, noise, period, tol, STAGNATION_FACTOR):
        return False
    sx = 1.0 + np.abs(x).max(axis=0)
    sK = 1.0 + np.abs(K).max(axis=0)
    return bool(np.all(np.abs(dx) <= tol * sx) and np.all(np.abs(dK) <= tol * sK))


@dataclass(frozen=True)
class Linearization:
    """The condensed linearization of the collocation system at a point.

    With ``dK_j = -(a_j + B_j dx_j + E_j dp)`` the stage corrections and
    ``dx_j+1 = Phi_j dx_j + c_j + G_j dp`` the mesh recursion, the monodromy
    is ``M = Phi_N-1 ... Phi_0``.

    Attributes
    ----------
    R : (N, nm) stage residuals;  C : (N, n) continuity residuals
    a : (N, nm); B : (N, nm, n); E : (N, nm, np)
    Phi : (N, n, n); c : (N, n); G : (N, n, np)
    RK : (N, nm, nm) stage Jacobians dR/dK, or None where the stage
    elimination is structured (``stages``; :meth:`stage_solve_transposed`
    solves with RK^T either way)
    stages : SecondOrderStages or None
    noise : the rounding levels of R and C (stagewise path), or None
    """

    R: np.ndarray
    C: np.ndarray
    a: np.ndarray
    B: np.ndarray
    E: np.ndarray
    Phi: np.ndarray
    c: np.ndarray
    G: np.ndarray
    RK: np.ndarray | None

    stages: SecondOrderStages | None = field(default=None, repr=False)
    noise: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    def residual_norm(self, period: float) -> float:
        return float(max(np.abs(self.R).max() / period, np.abs(self.C).max()))

    def at_rounding_level(self, period: float, tol: float) -> bool:
        """Every residual within ``tol`` (as :meth:`residual_norm`) or, where
        its own terms are so large that rounding alone exceeds that, within
        :data:`NOISE_FACTOR` times its rounding level (``noise``, estimated on
        the stagewise path: False where it is not).

        A stiff model's residual cannot fall below the rounding of the terms
        it is made of: for the distributed rod the axial rows carry the
        foreshortening v_x^2 / (2 eta^2), about 50 for the default rod, times
        stiffness entries of order 1/(pi^2 eta), so their residual floors at
        about 1e-9 against the 1e-11 the other rows reach.  Newton has then
        converged as far as floating point allows; further iterations only
        permute the rounding.
        """
        return residuals_within(self.R, self.C, self.noise, period, tol, NOISE_FACTOR)

    def converged_step(self, period: float, tol: float, x: np.ndarray, dx: np.ndarray, K: np.ndarray,
                       dK: np.ndarray) -> bool:
        """:func:`step_converged` at this linearization's residuals (False off
        the stagewise path: no rounding estimate)."""
        return step_converged(self.R, self.C, self.noise, period, tol, x, dx, K, dK)

    def stage_solve_transposed(self, g: np.ndarray) -> np.ndarray:
        """RK^-T g per interval, g of shape (N, n m, C)."""
        if self.stages is not None:
            return self.stages.solve_transposed(g)
        return np.linalg.solve(np.transpose(self.RK, (0, 2, 1)), g)


class System:
    """The collocation system of one (model, ncol, mesh, k, scheme).

    Parameters are passed at evaluation, so one System serves a whole branch.
    ``scheme`` is "gauss" or "radau", None for the model's (:func:`collocation_scheme`).
    """

    def __init__(self, model: Model, ncol: int, mesh: Mesh, k: int = 1, scheme: str | None = None) -> None:
        self.model = model
        self.n = model.n
        self.npar = model.np
        self.ncol = ncol
        self.mesh = mesh
        self.k = int(k)
        if scheme is not None and scheme not in SCHEMES:
            raise ParameterError("scheme", scheme, "None, 'gauss' or 'radau'")
        self.scheme = collocation_scheme(model) if scheme is None else scheme
        self.c, self.A, self.b = tableau(ncol, self.scheme)
        nm = self.n * ncol
        self.condensed = nm <= CONDENSE_MAX
        self.stagewise = nm > STAGEWISE_MIN or structured(model)
        d = contract(model).position_states
        self.position_states = d if d > 0 and 2 * d == self.n and self.stagewise else 0
        if not self.stagewise:
            self.F = mapped_intervals(model, ncol, mesh.ntst, self.condensed, self.scheme)
            self._eval = IntervalEvaluator(self.F, mesh.ntst, ncol, self.n, self.npar, self.condensed)
            self._eval.tau[...] = mesh.tau
            self._eval.h[...] = mesh.h
            self._eval.k[...] = self.k
        # Bmat maps an interval's stacked stages to sum_i b_i K_i.
        self.Bmat = np.kron(self.b[None, :], np.eye(self.n))
        self._stage_evaluators: dict = {}
        self._value_evaluator: ValueEvaluator | None = None
        self._schur: tuple | None = None

    @property
    def ntst(self) -> int:
        return self.mesh.ntst

    def period(self, omega: float) -> float:
        return 2.0 * math.pi * self.k / omega

    def stage_blocks(self, x: np.ndarray, K: np.ndarray, tau: np.ndarray, h: np.ndarray,
                     p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """R (J, nm), dR/dK (J, nm, nm), dR/dx (J, nm, n), dR/dp (J, nm, np) of J
        intervals with left ends tau and widths h, from the model's right-hand
        side and its derivatives at the stage points (the stagewise path).
        See :meth:`stage_evaluation` for the formulas.
        """
        R, Rx, Rp, fx, P, _ = self.stage_evaluation(x, K, tau, h, p)
        return R, self.stage_jacobian(fx, h, P), Rx, Rp

    def stage_jacobian(self, fx: np.ndarray, h: np.ndarray, P: float) -> np.ndarray:
        """dR/dK (J, nm, nm) from the stage Jacobians fx (J, m, n, n)."""
        n, m = self.n, self.ncol
        J = len(h)
        RK = np.zeros((J, m, n, m, n))
        eye = np.eye(n)
        for i in range(m):
            for l in range(m):
                RK[:, i, :, l, :] = -P * self.A[i, l] * h[:, None, None] * fx[:, i]
            RK[:, i, :, i, :] += eye
        return RK.reshape(J, m * n, m * n)

    def _stage_points(self, x: np.ndarray, K: np.ndarray, tau: np.ndarray, h: np.ndarray):
        """The stages (J, m, n), the stage states X_i = x + h sum_l a_il K_l (J, m, n) and
        the stage times in periods, tau + c_i h (J, m), of J intervals."""
        J = len(h)
        Ks = K.reshape(J, self.ncol, self.n)
        X = x[:, None, :] + h[:, None, None] * np.einsum("il,jln->jin", self.A, Ks)
        return Ks, X, tau[:, None] + self.c[None, :] * h[:, None]

    def _continuity(self, x: np.ndarray, K: np.ndarray) -> np.ndarray:
        """The continuity residuals x_j + h_j sum_i b_i K_ji - x_j+1 (N, n), periodic."""
        C = x + self.mesh.h[:, None] * (K @ self.Bmat.T)
        C[:-1] -= x[1:]
        C[-1] -= x[0]
        return C

    def stage_evaluation(self, x: np.ndarray, K: np.ndarray, tau: np.ndarray, h: np.ndarray,
                         p: np.ndarray, columns: tuple[int, ...] | None = None):
        """R (J, nm), dR/dx (J, nm, n), dR/dp (J, nm, nc), the stage Jacobians
        f_x (J, m, n, n), the period P and the stage states X (J, m, n), for J
        intervals (the stagewise path); ``columns`` selects the parameters of
        dR/dp (None: all).  R, dR/dx and dR/dp are views of :meth:`stage_rhs`'s
        one array.
        """
        rhs, fx, P, X = self.stage_rhs(x, K, tau, h, p, columns)
        n = self.n
        return rhs[:, :, 0], rhs[:, :, 1:1 + n], rhs[:, :, 1 + n:], fx, P, X

    def stage_rhs(self, x: np.ndarray, K: np.ndarray, tau: np.ndarray, h: np.ndarray,
                  p: np.ndarray, columns: tuple[int, ...] | None = None):
        """[R | dR/dx | dR/dp] (J, nm, 1 + n + nc) in one array (the right-hand
        sides of the stage elimination), the stage Jacobians f_x (J, m, n, n), the
        period P and the stage states X (J, m, n), for J intervals (the stagewise
        path); ``columns`` selects the parameters of dR/dp (None: all).

        With ``P = 2 pi k / omega``, ``t_i = P (tau + c_i h)`` and the stage
        states ``X_i = x + h sum_l a_il K_l``: ``R_i = K_i - P f(t_i, X_i, p)``,
        so ``dR_i/dK_l = delta_il I - P h a_il f_x``, ``dR_i/dx = -P f_x``,
        ``dR_i/dp = -P f_p`` and, because P and t_i depend on omega,
        ``dR_i/domega = (P/omega) f + (P^2/omega)(tau + c_i h) f_t - P f_omega``.
        """
        n, m, npar = self.n, self.ncol, self.npar
        cols = list(range(npar)) if columns is None else list(columns)
        nc = len(cols)
        J = len(h)
        omega = float(p[-1])
        P = self.period(omega)
        Ks, X, s = self._stage_points(x, K, tau, h)
        key = (J * m, columns)
        ev = self._stage_evaluators.get(key)
        if ev is None:
            ev = self._stage_evaluators[key] = stage_evaluator(self.model, J * m, columns)
        blk = ev((P * s).ravel(), X.reshape(-1, n), p).reshape(J, m, n, -1)  # (J, m, n, 2 + n + nc)
        f, fx = blk[..., 0], blk[..., 1:1 + n]
        ft = blk[..., 1 + n + nc]
        # [R | Rx | Rp] in one array (the linearization's right-hand sides, R, Rx and Rp
        # its views): -P [f | f_x | f_p], then R = K - P f and omega's column completed
        rhs = -P * blk[..., :1 + n + nc]
        rhs[..., 0] += Ks
        if npar - 1 in cols:
            rhs[..., 1 + n + cols.index(npar - 1)] += (P / omega) * f + (P * P / omega) * s[:, :, None] * ft
        return rhs.reshape(J, m * n, 1 + n + nc), fx, P, X

    def residuals(self, x: np.ndarray, K: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The stage residuals R (N, nm) and continuity residuals C (N, n) alone,
        from the model's right-hand side without its derivatives (a model with
        :func:`has_values`; the chord iterations of the continuation corrector).
        The same R and C as :meth:`linearize` (to rounding)."""
        n, m = self.n, self.ncol
        J = self.ntst
        P = self.period(float(p[-1]))
        Ks, X, s = self._stage_points(x, K, self.mesh.tau, self.mesh.h)
        ev = self._value_evaluator
        if ev is None:
            ev = self._value_evaluator = ValueEvaluator(self.model, J * m)
        f = ev((P * s).ravel(), X.reshape(-1, n), p).reshape(J, m, n)
        return (Ks - P * f).reshape(J, m * n), self._continuity(x, K)

    def rounding_levels(self, x: np.ndarray, K: np.ndarray, R: np.ndarray, fx: np.ndarray,
                        X: np.ndarray, P: float, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Estimated rounding errors of the stage residuals (N, nm) and the
        continuity residuals (N, n).

        A stage residual is computed from terms of size |K_i| + P |f_i| +
        P |f_x| |X_i|^ (f is a sum of terms of size |f_x| |X|), with
        |X_i|^ = |x_j| + h sum_l |a_il| |K_l| the size of what the stage state is
        summed from; a continuity residual from |x_j| + h |b| |K| + |x_j+1|.
        Each state's equation gets the largest of its values over the orbit
        (its rounding propagates through the periodic coupling; a pointwise
        bound underestimated the measured floor by up to 30 where a term
        crosses zero).  Times eps.
        """
        n, m = self.n, self.ncol
        J = len(h)
        Ka = np.abs(K)
        Xa = np.abs(x)[:, None, :] + h[:, None, None] * np.einsum("il,jln->jin", np.abs(self.A),
                                                                   Ka.reshape(J, m, n))
        terms = (Ka + np.abs(K - R)).reshape(J, m, n) + P * np.einsum("jiab,jib->jia", np.abs(fx), Xa)
        eps = np.finfo(float).eps
        hb = h[:, None] * (Ka @ np.abs(self.Bmat.T))
        nC = np.abs(x) + hb + np.abs(np.roll(x, -1, axis=0))
        nR = np.broadcast_to(terms.max(axis=(0, 1)), (J, m, n)).reshape(J, m * n)
        return eps * nR, eps * np.broadcast_to(nC.max(axis=0), (J, n))

    def linearize(self, x: np.ndarray, K: np.ndarray, p: np.ndarray, columns=None) -> Linearization:
        """Evaluate residuals and the condensed linearization.

        x : (N, n) mesh states x_0..x_N-1;  K : (N, nm) stages;  p : (np,)
        columns : parameter indices whose derivatives (E, G) are needed, or
        None for all.  A structured model (:func:`parameter_columns`) then
        computes only those; the other columns of E and G are nan, so a
        consumer that reads them cannot go unnoticed.

        Raises
        ------
        numpy.linalg.LinAlgError
            A singular stage Jacobian (callers turn it into a ConvergenceError).
        """
        n, nm, npar = self.n, self.n * self.ncol, self.npar
        if self.stagewise:
            cols = parameter_columns(self.model, columns)
            h = self.mesh.h
            rhs, fx, P, X = self.stage_rhs(x, K, self.mesh.tau, h, np.asarray(p, float), cols)
            R = rhs[:, :, 0].copy()        # kept by the Linearization; rhs is not
            stages = None
            if self.position_states and schur_compiled(self.position_states, self.ncol, cols):
                return self._schur_linearization(x, K, R, rhs, fx, P, cols)
            if self.position_states:
                # the reduced elimination needs no full stage Jacobian (it would take
                # N (n m)^2 doubles, 8 MB per point of a branch for the default rod)
                RK = None
                stages = SecondOrderStages(fx, self.A, P * h, self.position_states)
                sol = stages.solve(rhs)
            else:
                RK = self.stage_jacobian(fx, h, P)
                sol = np.linalg.solve(RK, rhs)
            if not np.all(np.isfinite(sol)):
                raise np.linalg.LinAlgError("singular stage Jacobian")
            if cols is not None:
                full = np.full((len(h), nm, 1 + n + npar), np.nan)
                full[:, :, :1 + n] = sol[:, :, :1 + n]
                full[:, :, [1 + n + c for c in cols]] = sol[:, :, 1 + n:]
                sol = full
            # only a structured (stiff) model converges to a rounding floor above the
            # tolerance; the other stagewise models keep the plain residual test
            noise = self.rounding_levels(x, K, R, fx, X, P, h) if structured(self.model) else None
            return self._condensed(x, K, R, RK, sol, stages, noise)
        blk = self._eval(x, K, p)
        R = blk[:, :, 0].copy()
        if self.condensed:
            sol = blk[:, :, 1:2 + n + npar]
            if not np.all(np.isfinite(sol)):
                raise np.linalg.LinAlgError("singular stage Jacobian")
            a, B, E = sol[:, :, 0].copy(), sol[:, :, 1:1 + n].copy(), sol[:, :, 1 + n:].copy()
            RK = blk[:, :, 2 + n + npar:].copy()
            m = self._eval.mesh
            C = m[:, :, 0].copy()
            C[:-1] -= x[1:]
            C[-1] -= x[0]
            c = C - m[:, :, 1]
            Phi, G = m[:, :, 2:2 + n].copy(), m[:, :, 2 + n:].copy()
            return Linearization(R, C, a, B, E, Phi, c, G, RK)
        RK = blk[:, :, 1:1 + nm].copy()
        # Solve for [a | B | E] = RK^-1 [R | Rx | Rp] in one batched call.
        rhs = np.concatenate([blk[:, :, :1], blk[:, :, 1 + nm:]], axis=2)
        return self._condensed(x, K, R, RK, np.linalg.solve(RK, rhs))

    def _schur_linearization(self, x, K, R, rhs, fx, P, cols) -> Linearization:
        """The Linearization of the stagewise path from the compiled Schur kernel
        (:func:`schur_function`, one parameter column ``cols``): the elimination,
        the Schur complements' inverses, the mesh blocks and the terms of the
        rounding levels in one mapped call."""
        n, m, d, npar = self.n, self.ncol, self.position_states, self.npar
        J = len(self.mesh.h)
        # the kernel reads raw buffers: every input a contiguous float64 array of its own
        F = np.ascontiguousarray(fx[:, :, d:, :], dtype=float)   # (J, m, d, n): F, column-major
        h = np.ascontiguousarray(self.mesh.h, dtype=float)
        c = P * h
        r = np.ascontiguousarray(rhs, dtype=float)
        sol = np.empty((J, n * m, n + 2))
        Sinv = np.empty((J, d * m, d * m))
        mesh = np.empty((J, n, n + 2))
        terms = np.empty((J, 2, n))
        xc = np.ascontiguousarray(x, dtype=float)
        xn = np.roll(xc, -1, axis=0)
        Kc = np.ascontiguousarray(K, dtype=float)
        Pv = np.array([P], dtype=float)
        # q' = v s checked on the first linearization; Sinv is filled below
        stages = InvertedStages(fx, self.A, c, d, Sinv, check=self._schur is None)
        kernel = self._schur
        if kernel is None:
            kernel = self._schur = schur_mapped(d, m, self.scheme, J).buffer()
        buf, trigger = kernel
        for i, a in enumerate((F, stages.v, c, h, r, xc, xn, Kc, Pv)):
            buf.set_arg(i, memoryview(a))
        for i, a in enumerate((sol, Sinv, mesh, terms)):
            buf.set_res(i, memoryview(a))
        trigger()
        if not (np.all(np.isfinite(sol)) and np.all(np.isfinite(Sinv))):
            raise np.linalg.LinAlgError("singular stage Jacobian")
        E = np.full((J, n * m, npar), np.nan)
        E[:, :, cols[0]] = sol[:, :, 1 + n]
        G = np.full((J, n, npar), np.nan)
        G[:, :, cols[0]] = mesh[:, :, 1 + n]
        C = self._continuity(x, K)
        noise = None
        if structured(self.model):
            # System.rounding_levels from the kernel's terms
            eps = np.finfo(float).eps
            top = terms[:, 0].max(axis=0)
            noise = (eps * np.broadcast_to(np.tile(top, m), (J, n * m)),
                     eps * np.broadcast_to(terms[:, 1].max(axis=0), (J, n)))
        return Linearization(R, C, sol[:, :, 0], sol[:, :, 1:1 + n], E, mesh[:, :, 1:1 + n],
                             C - mesh[:, :, 0], G, None, stages, noise)

    def _condensed(self, x, K, R, RK, sol, stages: SecondOrderStages | None = None,
                   noise: tuple | None = None) -> Linearization:
        """The Linearization from the stage elimination ``sol = RK^-1 [R | Rx | Rp]``."""
        n = self.n
        a, B, E = sol[:, :, 0], sol[:, :, 1:1 + n], sol[:, :, 1 + n:]
        h = self.mesh.h
        C = self._continuity(x, K)
        # h sum_i b_i B_i: the weighted sum of the stage blocks (Bmat's kron
        # structure, not a product with its zeros)
        m = self.ncol
        J = len(h)
        Phi = np.eye(n)[None] - h[:, None, None] * np.einsum("i,jiab->jab", self.b, B.reshape(J, m, n, n))
        c = C - h[:, None] * (a @ self.Bmat.T)
        G = -h[:, None, None] * np.einsum("i,jiap->jap", self.b, E.reshape(J, m, n, -1))
        return Linearization(R, C, a, B, E, Phi, c, G, RK, stages, noise)

    def newton_step(self, lin: Linearization):
        """Solve the condensed Newton system for (dx, dK) at fixed parameters.

        Returns dx (N, n), dK (N, nm) and the monodromy M.
        """
        Ps, qs = floquet.affine_prefix(lin.Phi, lin.c)
        M = Ps[-1]
        dx0 = np.linalg.solve(np.eye(self.n) - M, qs[-1])
        dx = (Ps[:-1] @ dx0) + qs[:-1]
        dK = -(lin.a + np.einsum("jab,jb->ja", lin.B, dx))
        return dx, dK, M

    @single_threaded
    def refine_interval(self, j: int, xj: np.ndarray, Kguess, p: np.ndarray, nsub: int,
                        tol: float = 1e-13):
        """Re-integrate interval j with nsub Gauss sub-steps from x_j.

        The mesh value x_j is superconvergent (error O(h^2m)) but the
        polynomial inside an interval is only O(h^(m+1)); sub-stepping from
        x_j makes interior values about as accurate as the mesh values.  Used
        to locate max |y| to the accuracy of the multipliers.

        Returns the sub-mesh left ends (tau), widths, states (nsub+1, n) and
        stages (nsub, nm).
        """
        fun = None if self.stagewise else interval_function(self.model, self.ncol, self.scheme)
        hs = self.mesh.h[j] / nsub
        taus = self.mesh.tau[j] + hs * np.arange(nsub)
        n, nm = self.n, self.n * self.ncol
        xs = np.empty((nsub + 1, n))
        Ks = np.empty((nsub, nm))
        xs[0] = xj
        for i in range(nsub):
            K = np.asarray(Kguess(taus[i], hs)).ravel()
            for _ in range(20):
                floor = 0.0
                if fun is None:
                    hh, xi, Ki = np.array([hs]), xs[i][None], K[None]
                    cols = parameter_columns(self.model, (self.npar - 1,))
                    Rb, _, _, fx, P, X = self.stage_evaluation(xi, Ki, taus[i:i + 1], hh, p, cols)
                    R = Rb[0]
                    # a stiff model's stages converge to their rounding level (NOISE_FACTOR)
                    if structured(self.model):
                        floor = NOISE_FACTOR * float(self.rounding_levels(xi, Ki, Rb, fx, X, P, hh)[0].max())
                else:
                    blk = np.asarray(fun(xs[i], K, taus[i], hs, p, self.k)).T
                    R = blk[:, 0]
                if np.abs(R).max() < max(tol * max(1.0, np.abs(K).max()), floor):
                    break
                if fun is not None:
                    K = K - np.linalg.solve(blk[:, 1:1 + nm], R)
                elif self.position_states:
                    # the reduced elimination (the Schur complement of the velocity
                    # stages: a quarter of the unknowns of the stage Jacobian)
                    st = SecondOrderStages(fx, self.A, P * hh, self.position_states)
                    K = K - st.solve_vector(R[None])[0]
                else:
                    K = K - np.linalg.solve(self.stage_jacobian(fx, hh, P)[0], R)
            else:
                raise ConvergenceError("sub-step refinement did not converge", 20,
                                       [float(np.abs(R).max())])
            Ks[i] = K
            xs[i + 1] = xs[i] + hs * (self.Bmat @ K)
        return taus, np.full(nsub, hs), xs, Ks


def collocation_system(model: Model, ncol: int, ntst: int, k: int, scheme: str | None = None) -> System:
    """The cached collocation System of a model on a uniform mesh; ``scheme`` None: the
    model's (as ``CollocationOptions.scheme``)."""
    return _collocation_system(model, ncol, ntst, k, collocation_scheme(model) if scheme is None else scheme)


@lru_cache(maxsize=128)
def _collocation_system(model: Model, ncol: int, ntst: int, k: int, scheme: str) -> System:
    return System(model, ncol, Mesh.uniform(ntst), k, scheme)
