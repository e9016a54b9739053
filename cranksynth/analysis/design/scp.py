"""Sequential convex programming with cvxpy trust-region subproblems.

At an iterate z_k every objective sample and constraint is linearized with its
exact gradient; the convex subproblem (an LP) in the scaled step d,

    minimize    sum_g t_g + mu * sum_i s_i
    subject to  t_g >= (f_j + grad f_j . S d) / f_scale      j in group g
                (c_i + grad c_i . S d) / c_scale_i + s_i >= 0,  s_i >= 0
                lo <= z_k + S d <= hi,   ||d||_inf <= r,

(S = diag(hi - lo)) is solved with cvxpy; minimax objectives are in epigraph
form, and the elastic slacks s keep it feasible so an infeasible problem is
diagnosed instead of failing.  The step is accepted by the ratio of the true
to the predicted decrease of the exact-penalty merit
``f / f_scale + mu * sum_i max(0, -c_i / c_scale_i)``, and r adapts.
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass

import numpy as np

from cranksynth._util.data import deprecated_alias
from cranksynth._util.fields import strict_fields
from cranksynth.analysis.design.problem import DesignProblem
from cranksynth.analysis.design.terms import EvalCache, TermValue, evaluate_objective, scalar_objective
from cranksynth.errors import ConvergenceError, ParameterError, check_int, check_positive


@strict_fields
@dataclass(frozen=True)
class SCPOptions:
    """Options of the SCP method.

    Parameters
    ----------
    max_iter : int
        Iteration limit, an integer >= 1.
    radius0, radius_min, radius_max : float
        Trust-region radius in units of each variable's range, in (0, 1],
        radius_min <= radius0 <= radius_max.
    penalty : float
        Exact-penalty weight mu on normalized constraint violations.
    feas_tol : float
        Allowed normalized violation of a constraint at a solution.
    opt_tol : float
        Stop when the predicted merit decrease falls below this (relative).
    eta : float
        Accept a step when actual / predicted decrease > eta, in (0, 1).
    solver : str or None
        An installed cvxpy solver (default: CLARABEL).
    """

    max_iter: int = 40
    radius0: float = 0.2
    radius_min: float = 1e-7
    radius_max: float = 0.5
    penalty: float = 100.0
    feas_tol: float = 1e-6
    opt_tol: float = 1e-9
    eta: float = 0.1
    solver: str | None = None

    def __post_init__(self) -> None:
        for name in ("radius0", "radius_min", "radius_max", "penalty", "feas_tol", "opt_tol", "eta"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        object.__setattr__(self, "max_iter", check_int("max_iter", self.max_iter, 1))
        for name in ("radius0", "radius_min", "radius_max"):
            if getattr(self, name) > 1.0:
                raise ParameterError(name, getattr(self, name),
                                     "(0, 1] (a fraction of each variable's range)")
        if not self.radius_min <= self.radius0 <= self.radius_max:
            raise ParameterError("radius0", self.radius0,
                                 f"[radius_min, radius_max] = [{self.radius_min:g}, {self.radius_max:g}]")
        if not self.eta < 1.0:
            raise ParameterError("eta", self.eta, "(0, 1)")
        if self.solver is None:
            return
        import cvxpy as cp  # here, not at import: see cranksynth.core.lmi

        if not isinstance(self.solver, str) or self.solver.upper() not in cp.installed_solvers():
            raise ParameterError("solver", self.solver,
                                 f"None or an installed cvxpy solver: {', '.join(cp.installed_solvers())}")


@dataclass(frozen=True)
class Evaluation:
    """The problem's terms at one point."""

    z: np.ndarray
    objective: TermValue
    constraints: tuple
    f: float
    cache: EvalCache

    def violations(self, scales) -> np.ndarray:
        if not self.constraints:
            return np.zeros(0)
        g = np.concatenate([c.values / s for c, s in zip(self.constraints, scales, strict=True)])
        return np.maximum(0.0, -g)


class SCPStop(enum.StrEnum):
    """Why an SCP run ended (the ``status`` of an :class:`SCPRun`)."""

    NO_DECREASE = "no_decrease"
    SMALL_RADIUS = "small_radius"
    ITERATIONS = "iterations"
    EVALUATION_FAILED = "evaluation_failed"

    @property
    def converged(self) -> bool:
        return self in (SCPStop.NO_DECREASE, SCPStop.SMALL_RADIUS)

    @property
    def message(self) -> str:
        """The one-line text of this ending (an optimization's message)."""
        return _SCP_MESSAGES[self]


_SCP_MESSAGES = {
    SCPStop.NO_DECREASE: "converged: no predicted decrease within the trust region",
    SCPStop.SMALL_RADIUS: "converged: trust region below radius_min",
    SCPStop.ITERATIONS: "iteration limit reached",
    SCPStop.EVALUATION_FAILED: "trust region collapsed: evaluation failed near the iterate",
}


@dataclass(frozen=True)
class SCPRun:
    """The end of one SCP run.

    Attributes
    ----------
    evaluation : Evaluation
        The last accepted iterate, its objective and constraints.
    history : list of dict
        One entry per iteration.
    status : SCPStop
        Why it ended (``ok``: it converged; ``message`` says how).
    constraint_scales : list of numpy.ndarray
        The constraints' scales the merit function used.
    timings : dict
        Seconds: ``total``, ``evaluations``, ``subproblems``.
    """

    evaluation: Evaluation
    history: list
    status: SCPStop
    constraint_scales: list
    timings: dict

    @property
    def ok(self) -> bool:
        """Whether the run converged (no predicted decrease, or the trust region below
        ``radius_min``)."""
        return self.status.converged

    @property
    def message(self) -> str:
        """One line: how the run ended."""
        return self.status.message

    stop = deprecated_alias("stop", "status", lambda self: self.status)


def evaluate(problem: DesignProblem, z: np.ndarray) -> Evaluation:
    """Evaluate objective and constraints (values and gradients) at z."""
    cache = EvalCache(problem.design(z))
    obj = evaluate_objective(problem.objective, cache)
    cons = tuple(c.evaluate(cache) for c in problem.constraints)
    return Evaluation(np.array(z, float), obj, cons, scalar_objective(obj), cache)


def _merit(ev: Evaluation, fs: float, cs_: list, mu: float) -> float:
    return ev.f / fs + mu * float(ev.violations(cs_).sum())


@dataclass(frozen=True)
class _Linearization:
    """The objective and the constraints at an iterate, linear in the scaled step d
    (``z + S d``, S = hi - lo) and normalized by their scales.

    Attributes
    ----------
    groups : list of (int, int)
        The objective's minimax groups, as slices of its samples.
    f0, F : numpy.ndarray
        The objective samples over ``f_scale`` and their gradients in d.
    Gs : list of (numpy.ndarray, numpy.ndarray)
        Each constraint's values and gradients in d over its scale.
    """

    groups: list
    f0: np.ndarray
    F: np.ndarray
    Gs: list

    @classmethod
    def at(cls, ev: Evaluation, cols: list, Sc: np.ndarray, fs: float, cscales: list) -> _Linearization:
        F = ev.objective.grads[:, cols] * Sc[None, :] / fs
        Gs = [(c.values / s, c.grads[:, cols] * Sc[None, :] / s)
              for c, s in zip(ev.constraints, cscales, strict=True)]
        return cls(ev.objective.info["groups"], ev.objective.values / fs, F, Gs)

    def merit(self, step: np.ndarray, mu: float) -> float:
        """The linear model of the merit function at ``step``."""
        return sum(float((self.f0[a:b] + self.F[a:b] @ step).max()) for a, b in self.groups) + mu * sum(
            float(np.maximum(0.0, -(c0 + G @ step)).sum()) for c0, G in self.Gs)


def _step(lin: _Linearization, z: np.ndarray, lo: np.ndarray, hi: np.ndarray, Sc: np.ndarray, r: float,
          mu: float, solver: str | None, it: int) -> np.ndarray:
    """The convex subproblem's step d (scaled, within the radius r and the bounds)."""
    import cvxpy as cp

    # The LP is posed in u = d / r (so its unknowns are O(1) at any
    # radius), with each objective group shifted by its current maximum
    # and everything divided by kappa, the largest first-order change
    # attainable in the region: interior-point gap tolerances are absolute
    # and relative to |objective|, and unscaled they swamp the tiny model
    # decreases near a solution (the step then points the wrong way).
    u = cp.Variable(len(z))
    groups, f0, F, Gs = lin.groups, lin.f0, lin.F, lin.Gs
    t = cp.Variable(len(groups))
    kappa = r * max([float(np.abs(F).sum(axis=1).max())]
                    + [mu * float(np.abs(G).sum(axis=1).max()) for _, G in Gs if G.size])
    kappa = kappa if kappa > 0.0 else 1.0
    cons = []
    for gi, (a, b) in enumerate(groups):
        cons.append(t[gi] >= (f0[a:b] - f0[a:b].max()) / kappa + (r / kappa) * F[a:b] @ u)
    slack_terms = 0
    for c0, G in Gs:
        sl = cp.Variable(len(c0), nonneg=True)
        cons.append(c0 / kappa + (r / kappa) * G @ u + sl >= 0)
        slack_terms = slack_terms + cp.sum(sl)
    cons += [u >= np.maximum(-1.0, (lo - z) / (Sc * r)), u <= np.minimum(1.0, (hi - z) / (Sc * r))]
    prob = cp.Problem(cp.Minimize(cp.sum(t) + mu * slack_terms), cons)
    try:
        prob.solve(solver=solver or cp.CLARABEL)
    except cp.error.SolverError as exc:
        raise ConvergenceError(f"SCP subproblem solver failed at iteration {it}: {exc}") from None
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise ConvergenceError(f"SCP subproblem status {prob.status!r} at iteration {it}")
    step = np.clip(r * np.asarray(u.value).ravel(), -r, r)
    return (np.clip(z + Sc * step, lo, hi) - z) / Sc


def _evaluated(problem: DesignProblem, z: np.ndarray) -> Evaluation | None:
    """The evaluation at z, or None where it fails (the trust region then shrinks)."""
    try:
        return evaluate(problem, z)
    except ConvergenceError:
        return None


def _radius(r: float, ratio: float, step: np.ndarray, opts: SCPOptions) -> float:
    """The trust region's next radius: grown after a very good full step, shrunk after a
    rejected one, and at most half the step after a poor one."""
    if ratio > opts.eta:
        if ratio > 0.75 and np.abs(step).max() > 0.9 * r:
            r = min(2.0 * r, opts.radius_max)
    else:
        r *= 0.3
    if ratio < 0.25:
        r = min(r, 0.5 * max(np.abs(step).max(), opts.radius_min))
    return r


def scp(problem: DesignProblem, options: SCPOptions | None = None, progress=None) -> SCPRun:
    """Run SCP from ``problem.start``.

    Returns
    -------
    SCPRun
    """
    opts = options or SCPOptions()
    cols = problem.columns
    lo, hi = problem.lower, problem.upper
    Sc = hi - lo
    z = problem.start
    t0 = time.perf_counter()
    t_eval = 0.0
    t_sub = 0.0
    ev = evaluate(problem, z)
    t_eval += time.perf_counter() - t0
    fs = max(abs(ev.f), 1e-12)
    cscales = [max(float(np.abs(c.values).max()), 1e-9) for c in ev.constraints]
    mu = opts.penalty
    r = opts.radius0
    history = []
    stop = SCPStop.ITERATIONS
    for it in range(int(opts.max_iter)):
        merit0 = _merit(ev, fs, cscales, mu)
        viol = ev.violations(cscales)
        history.append({"iteration": it, "z": ev.z.tolist(), "objective": ev.f,
                        "max_violation": float(viol.max()) if viol.size else 0.0,
                        "merit": merit0, "radius": r})
        if progress is not None:
            progress(it, ev)
        # --- convex subproblem -------------------------------------------------
        ts = time.perf_counter()
        lin = _Linearization.at(ev, cols, Sc, fs, cscales)
        step = _step(lin, z, lo, hi, Sc, r, mu, opts.solver, it)
        t_sub += time.perf_counter() - ts
        # the predicted decrease of the linear model at the step taken, in
        # numpy (not the solver's objective value, which carries its tolerance)
        predicted = merit0 - lin.merit(step, mu)
        if predicted <= opts.opt_tol * max(1.0, abs(merit0)):
            stop = SCPStop.NO_DECREASE
            break
        z_new = np.clip(z + Sc * step, lo, hi)
        te = time.perf_counter()
        ev_new = _evaluated(problem, z_new)
        t_eval += time.perf_counter() - te
        if ev_new is None:
            r *= 0.25
            history[-1]["accepted"] = False
            if r < opts.radius_min:
                stop = SCPStop.EVALUATION_FAILED
                break
            continue
        actual = merit0 - _merit(ev_new, fs, cscales, mu)
        ratio = actual / predicted
        history[-1].update({"predicted": predicted, "actual": actual, "accepted": ratio > opts.eta})
        if ratio > opts.eta:
            z, ev = z_new, ev_new
        r = _radius(r, ratio, step, opts)
        if r < opts.radius_min:
            stop = SCPStop.SMALL_RADIUS
            break
    timings = {"total": time.perf_counter() - t0, "evaluations": t_eval, "subproblems": t_sub}
    return SCPRun(ev, history, stop, cscales, timings)
