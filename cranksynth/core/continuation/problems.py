"""Defining systems that the continuation engine follows.

One class, :class:`Problem`, covers every curve cranksynth continues: the
collocation system ``G(X, p) = 0`` of a forced periodic orbit with ``free``
parameters, completed by ``extras`` scalar equations on the monodromy
(``psi_LP = det(M - I) = 0`` for a fold curve, ``psi_PD = det(M + I) = 0``
for a period-doubling curve).  With one free parameter and no extra it is a
branch of periodic orbits; with two free parameters and one extra it is a
curve of folds or period doublings in (Omega, q).

Unknowns are followed in the coordinates ``y = (w * x_0, p_free)``: the state at
``t = 0``, weighted by the model's ``arclength_weights`` (1 unless the model
says otherwise, as AUTO's THU), and the free parameters.  The forced orbit is determined locally by
them, and the condensed collocation system (:mod:`cranksynth.core.collocation`)
reduces every linear solve to ``(n + n_free) x (n + n_free)``: with the mesh
recursion ``dx_j+1 = Phi_j dx_j + c_j + G_j dp`` the periodicity condition
is ``(M - I) dx_0 + S_N dp_free = -q_N``, each extra equation adds the row
``a . dx_0 + b . dp_free = -(psi + const)`` whose coefficients are exact
(:mod:`cranksynth.core.sensitivity`), and the pseudo-arclength condition one more
row.  The tangent is the null vector of the matrix without that last row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from cranksynth.core import floquet
from cranksynth.core import sensitivity as sens
from cranksynth.core.collocation import (
    NOISE_FACTOR,
    Linearization,
    System,
    has_values,
    residuals_within,
    step_converged,
)
from cranksynth.core.model import contract
from cranksynth.errors import ConvergenceError, ParameterError

#: Most Newton-chord iterations of one correction before full Newton takes over.
CHORD_MAX_ITER = 12

#: Chord iterations the step control counts as one Newton iteration.
CHORD_PER_NEWTON = 2

#: A chord iteration must shrink the residual at least by this factor (after
#: the first two, which relax the stiff fields); slower, full Newton takes over.
CHORD_RATE = 0.5


@dataclass
class Point:
    """A corrected point of a problem, with what the engine reuses."""

    x: np.ndarray          # (N, n) mesh states
    K: np.ndarray          # (N, nm) stages
    p: np.ndarray          # (np,) parameters
    lin: Linearization | None   # None once the engine has stepped past the point
    Ps: np.ndarray         # (N+1, n, n) prefix transfer products
    S: np.ndarray          # (N+1, n, nf) sensitivity of the mesh states to the free parameters
    J: np.ndarray          # (n + ne, n + nf) the Jacobian whose null vector is the tangent
    tangent: np.ndarray | None = None   # (n + nf,) unit
    iterations: int = 0

    @property
    def M(self) -> np.ndarray:
        return self.Ps[-1]


class Problem:
    """A forced periodic orbit with free parameters and extra monodromy equations.

    Parameters
    ----------
    system : collocation System
        The model, mesh and period multiple.
    config : Design or Configured
        The system's parameter values (for the parameter domain).
    free : tuple of int
        Indices of the free parameters in the model's parameter vector.
    extras : tuple of str
        Monodromy equations appended to G = 0, among "LP" and "PD";
        ``len(extras) == len(free) - 1``.
    newton_tol : float
    newton_max_iter : int
    arclength_weights : sequence of float or None
        The states' weights in the arclength (n, each > 0); None: the model's
        (:class:`~cranksynth.core.continuation.options.ContinuationOptions`).
    relaxation_iterations : int or None
        None: the model's.
    """

    def __init__(self, system: System, config, free: tuple[int, ...], extras: tuple[str, ...] = (),
                 newton_tol: float = 1e-11, newton_max_iter: int = 7,
                 arclength_weights=None, relaxation_iterations: int | None = None) -> None:
        if len(extras) != len(free) - 1:
            raise ValueError("a problem needs one free parameter more than extra equations")
        self.system = system
        self.config = config
        self.model = system.model
        self.free = tuple(int(i) for i in free)
        self.extras = tuple(extras)
        self.n = system.n
        self.nf = len(self.free)
        self.newton_tol = newton_tol
        self.newton_max_iter = newton_max_iter
        self.names = tuple(self.model.parameter_names[i] for i in self.free)
        # The arclength weights of the states: a model whose states have very
        # different physical sizes (the distributed rod stores u / eta^2, ~50
        # where v ~ 0.01) would otherwise measure the arclength, the tangent
        # angles and the step control in its largest states only.
        own = contract(self.model)
        self.w = self._weights(own, config, arclength_weights)
        self._unit = arclength_weights is None and own.arclength_weights is None
        # Newton iterations the corrector spends relaxing a stiff model's
        # quasi-static fields from any predictor (the step control discounts them)
        self.relaxation_iterations = (own.relaxation_iterations if relaxation_iterations is None
                                      else int(relaxation_iterations))
        # Newton-chord corrector (the previous point's factorized linearization,
        # residual-only evaluations): for a model whose full linearization costs
        # many residuals (the distributed rod); not on curves of special points,
        # whose extra equations need the monodromy at every iterate.
        self.chord = bool(has_values(self.model) and system.position_states and not self.extras)
        # ... and the same models predict along a parabola (see predict)
        self.curved = self.chord

    def _weights(self, own, config, given) -> np.ndarray:
        """The arclength weights: the options' (``given``), else the model's, else ones."""
        if given is not None:
            w = np.asarray(given, float)
            if w.shape != (self.n,):
                raise ParameterError("arclength_weights", f"{w.size} weights",
                                     f"{self.n} (one per state of model {own.name!r})")
            return w
        if own.arclength_weights is not None:
            return np.asarray(own.arclength_weights(config.vector(1.0)), float)
        return np.ones(self.n)

    # -- coordinates ---------------------------------------------------------------

    def y_of(self, x0: np.ndarray, p_free: np.ndarray) -> np.ndarray:
        """The continuation coordinates of a state at t = 0 and the free parameters."""
        return np.concatenate([x0 if self._unit else x0 * self.w, p_free])

    def y(self, pt: Point) -> np.ndarray:
        return self.y_of(pt.x[0], pt.p[list(self.free)])

    def _x0(self, dz: np.ndarray) -> np.ndarray:
        """A change of the state part of y as a change of x_0."""
        return dz if self._unit else dz / self.w

    def _check_domain(self, p: np.ndarray, it: int, hist: list) -> None:
        for i in self.free:
            name = self.model.parameter_names[i]
            try:
                self.model.check_value(name, p[i])
            except ParameterError:
                raise ConvergenceError(f"the corrector left the domain of {name} ({name}={p[i]:.6g})",
                                       it, hist) from None

    # -- evaluation ----------------------------------------------------------------

    def _evaluate(self, x: np.ndarray, K: np.ndarray, p: np.ndarray):
        """Linearization, condensed maps, the tangent Jacobian J, the extra
        residuals and their affine constants."""
        n, nf, free = self.n, self.nf, list(self.free)
        lin = self.system.linearize(x, K, p, self.free)
        Ps, Q = floquet.affine_prefix(lin.Phi, np.concatenate([lin.c[:, :, None], lin.G[:, :, free]], axis=2))
        q, S = Q[:, :, 0], Q[:, :, 1:]
        M = Ps[-1]
        J = np.zeros((n + len(self.extras), n + nf))
        J[:n, :n] = M - np.eye(n)
        J[:n, n:] = S[-1]
        psis, consts = [], []
        for e, kind in enumerate(self.extras):
            part = sens.monodromy_partials(self.system, lin, x, K, p, sens.dgdM(kind, M))
            wx = part.gx - np.einsum("jm,jmn->jn", part.gK, lin.B)
            J[n + e, :n] = np.einsum("jn,jnk->k", wx, Ps[:-1])
            J[n + e, n:] = (np.einsum("jn,jnp->p", wx, S[:-1])
                            - np.einsum("jm,jmp->p", part.gK, lin.E[:, :, free]) + part.gp[free])
            consts.append(float(np.einsum("jn,jn->", wx, q[:-1]) - np.einsum("jm,jm->", part.gK, lin.a)))
            sgn = -1.0 if kind == "LP" else 1.0
            psis.append(float(np.linalg.det(M + sgn * np.eye(n))))
        if not self._unit:
            J[:, :n] /= self.w[None, :]          # columns in the weighted coordinates of y
        return lin, Ps, q, S, J, np.array(psis), np.array(consts)

    def _chord(self, x: np.ndarray, K: np.ndarray, p: np.ndarray, nvec: np.ndarray, y_pred: np.ndarray,
               base: Point, hist: list) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """Newton-chord iterations from (x, K, p) with ``base``'s linearization
        (the predicted point's): residual-only evaluations, the stage solves
        with its factorized Schur complements, its mesh recursion and its
        tangent Jacobian.

        They stop once the residual is at the tolerance or stagnates at its
        rounding level with a step below the tolerance, when it contracts by
        less than :data:`CHORD_RATE` per iteration, or after
        :data:`CHORD_MAX_ITER`; full Newton then verifies or finishes.
        Returns the iterate of the smallest residual and the iterations spent.
        """
        n, free, system = self.n, list(self.free), self.system
        lin0 = base.lin
        h, N = system.mesh.h, system.ntst
        lu = scipy.linalg.lu_factor(np.vstack([base.J[:n], nvec[None, :]]), check_finite=False)
        Ef = lin0.E[:, :, free]
        q = np.zeros((N + 1, n))
        best = (math.inf, x, K, p)
        x, K, p = x.copy(), K.copy(), p.copy()
        prev = math.inf
        spent = 0
        while spent < CHORD_MAX_ITER:
            spent += 1
            R, C = system.residuals(x, K, p)
            ra = float(nvec @ (self.y_of(x[0], p[free]) - y_pred))
            period = system.period(p[-1])
            r = max(float(np.abs(R).max()) / period, float(np.abs(C).max()), abs(ra))
            if not math.isfinite(r):
                break
            hist.append(r)
            if r < best[0]:
                best = (r, x.copy(), K.copy(), p.copy())
            if r < self.newton_tol or (abs(ra) < self.newton_tol and residuals_within(
                    R, C, lin0.noise, period, self.newton_tol, NOISE_FACTOR)):
                break
            if r > CHORD_RATE * prev:
                break
            prev = r
            a = lin0.stages.solve_vector(R)
            c = C - h[:, None] * (a @ system.Bmat.T)
            for j in range(N):
                q[j + 1] = lin0.Phi[j] @ q[j] + c[j]
            d = scipy.linalg.lu_solve(lu, np.concatenate([-q[-1], [-ra]]), check_finite=False)
            dp = d[n:]
            dx = base.Ps[:-1] @ self._x0(d[:n]) + q[:-1] + base.S[:-1] @ dp
            dK = -(a + np.einsum("jab,jb->ja", lin0.B, dx) + Ef @ dp)
            if (abs(ra) < self.newton_tol and np.all(np.abs(dp) <= self.newton_tol * (1.0 + np.abs(p[free])))
                    and step_converged(R, C, lin0.noise, period, self.newton_tol, x, dx, K, dK)):
                break    # stagnated at the rounding level
            x += dx
            K += dK
            p[free] += dp
            if not all(np.isfinite(p[free])):
                break
        return best[1], best[2], best[3], spent

    def point(self, x: np.ndarray, K: np.ndarray, p: np.ndarray) -> Point:
        """The point at (x, K, p) as given, not corrected: for a solution known
        exactly, such as a period-k orbit repeated as a 2k one (Newton there
        only stirs the rounding along the pitchfork's null direction)."""
        lin, Ps, _, S, J, _, _ = self._evaluate(x, K, p)
        return Point(x.copy(), K.copy(), p.copy(), lin, Ps, S, J)

    def correct(self, x: np.ndarray, K: np.ndarray, p: np.ndarray, nvec: np.ndarray, y_pred: np.ndarray,
                max_iter: int | None = None, base: Point | None = None) -> Point:
        """Newton on [G = 0; extras = 0; nvec . (y - y_pred) = 0].

        With ``base`` (the point stepped from: a continuation step) and a
        problem with ``chord`` set, the first Newton step is followed by
        Newton-chord iterations with its linearization (:meth:`_chord`); full
        Newton then verifies the point (one linearization, which the point
        needs anyway for its monodromy and tangent) or finishes the correction.

        Raises
        ------
        ConvergenceError
            No convergence, divergence, a singular matrix or a parameter
            leaving its domain; carries the residual history.
        """
        n, free = self.n, list(self.free)
        x, K, p = x.copy(), K.copy(), p.copy()
        hist: list[float] = []
        max_iter = self.newton_max_iter if max_iter is None else max_iter
        chord = 0
        use_chord = self.chord and base is not None
        for it in range(max_iter + 1):
            if not np.all(np.isfinite(p)):
                raise ConvergenceError("the corrector produced non-finite parameters", it, hist)
            self._check_domain(p, it, hist)
            try:
                lin, Ps, q, S, J, psis, consts = self._evaluate(x, K, p)
            except np.linalg.LinAlgError as exc:
                raise ConvergenceError(f"singular stage Jacobian ({exc})", it, hist) from None
            y = self.y_of(x[0], p[free])
            ra = float(nvec @ (y - y_pred))
            period = self.system.period(p[-1])
            extra = max(abs(ra), float(np.abs(psis).max()) if psis.size else 0.0)
            r = max(lin.residual_norm(period), extra)
            hist.append(r)
            if not math.isfinite(r) or (it > 0 and r > 1e4 * max(hist[0], 1e-12)):
                raise ConvergenceError("the corrector diverged", it, hist)
            # a stiff model's collocation residual floors at its rounding level (collocation.NOISE_FACTOR)
            if r < self.newton_tol or (extra < self.newton_tol
                                       and lin.at_rounding_level(period, self.newton_tol)):
                return Point(x, K, p, lin, Ps, S, J, iterations=it + self._chord_effort(chord))
            if it == max_iter:
                break
            A = np.vstack([J, nvec[None, :]])
            rhs = np.concatenate([-q[-1], -(psis + consts), [-ra]])
            try:
                d = np.linalg.solve(A, rhs)
            except np.linalg.LinAlgError as exc:
                raise ConvergenceError(f"singular bordered system ({exc})", it, hist) from None
            dp = d[n:]
            dx = Ps[:-1] @ self._x0(d[:n]) + q[:-1] + S[:-1] @ dp
            dK = -(lin.a + np.einsum("jab,jb->ja", lin.B, dx) + lin.E[:, :, free] @ dp)
            if (extra < self.newton_tol and np.all(np.abs(dp) <= self.newton_tol * (1.0 + np.abs(p[free])))
                    and lin.converged_step(period, self.newton_tol, x, dx, K, dK)):
                return Point(x, K, p, lin, Ps, S, J, iterations=it + self._chord_effort(chord))
            x += dx
            K += dK
            p[free] += dp
            if use_chord and lin.stages is not None:
                # the first Newton step relaxes the stiff fields; chord steps with
                # its linearization (a residual costs ~1/25 of one) finish the
                # correction, and the next full evaluation verifies it
                x, K, p, chord = self._chord(x, K, p, nvec, y_pred, Point(x, K, p, lin, Ps, S, J), hist)
        raise ConvergenceError("the corrector did not converge", max_iter, hist)

    @staticmethod
    def _chord_effort(chord: int) -> int:
        """Chord iterations as the Newton iterations the step control counts
        (:data:`CHORD_PER_NEWTON` per Newton iteration: the corrector's effort at a given step
        size then matches full Newton's, measured on the distributed rod)."""
        return chord // CHORD_PER_NEWTON

    def tangent(self, pt: Point, ref: np.ndarray | None) -> np.ndarray:
        """Unit null vector of J, oriented along ``ref``."""
        t = np.linalg.svd(pt.J)[2][-1]
        if ref is not None and float(t @ ref) < 0:
            t = -t
        return t

    def predict(self, pt: Point, ds: float, prev: Point | None = None):
        """Predicted (x, K, p) a step ds along the tangent.

        With ``prev`` (the point before pt on the same mesh) and a problem
        that asks for it (``self.curved``), the curvature term of the parabola
        through prev with pt's value and tangent is added: the distributed
        rod's stiff axial field follows the square of the deflection, so the
        tangent alone leaves it a residual of order (1/eta^2) ds^2.
        """
        t = pt.tangent
        n, free = self.n, list(self.free)
        dx = pt.Ps[:-1] @ self._x0(t[:n]) + pt.S[:-1] @ t[n:]
        dK = -(np.einsum("jab,jb->ja", pt.lin.B, dx) + pt.lin.E[:, :, free] @ t[n:])
        p = pt.p.copy()
        p[free] += ds * t[n:]
        x, K = pt.x + ds * dx, pt.K + ds * dK
        if self.curved and prev is not None and prev.x.shape == pt.x.shape and prev.tangent is not None:
            h = float(prev.tangent @ (self.y(pt) - self.y(prev)))
            if h > 0.0:
                w = (ds / h) ** 2
                x += w * (prev.x - pt.x + h * dx)
                K += w * (prev.K - pt.K + h * dK)
                p[free] += w * (prev.p[free] - pt.p[free] + h * t[n:])
        return x, K, p

    def step(self, pt: Point, ds: float, max_iter: int | None = None, prev: Point | None = None) -> Point:
        """The corrected point at arclength ds along pt's tangent (``prev``: see :meth:`predict`)."""
        x, K, p = self.predict(pt, ds, prev)
        return self.correct(x, K, p, pt.tangent, self.y(pt) + ds * pt.tangent, max_iter=max_iter, base=pt)

    def at_value(self, pt: Point, i: int, value: float) -> Point:
        """The point near pt where free parameter i equals value (natural constraint)."""
        t = pt.tangent
        c = self.n + i
        ds = (value - pt.p[self.free[i]]) / t[c] if abs(t[c]) > 1e-12 else 0.0
        x, K, p = self.predict(pt, ds)
        e = np.zeros(self.n + self.nf)
        e[c] = 1.0
        y_pred = np.zeros(self.n + self.nf)
        y_pred[c] = value
        return self.correct(x, K, p, e, y_pred, max_iter=20)

    def start(self, x: np.ndarray, K: np.ndarray, p: np.ndarray, direction: np.ndarray) -> Point:
        """Correct a start with the first free parameter held, and orient its
        tangent along ``direction`` (in y)."""
        e = np.zeros(self.n + self.nf)
        e[self.n] = 1.0
        y_pred = np.zeros(self.n + self.nf)
        y_pred[self.n] = p[self.free[0]]
        pt = self.correct(x, K, p, e, y_pred, max_iter=20)
        pt.tangent = self.tangent(pt, direction)
        return pt

    # -- events --------------------------------------------------------------------

    def events(self, pt: Point) -> dict[str, float]:
        """Test functions at a point: psi_LP, psi_PD, psi_NS on orbit branches;
        TP (the second free parameter's tangent component) on curves."""
        if self.extras:
            return {"TP": float(pt.tangent[self.n + 1])}
        return floquet.event_functions(pt.M)
