"""Pareto fronts of two objectives by the epsilon-constraint method.

For objectives a and b of one design problem (its variables, bounds and
constraints), the front is traced by

    minimize a(z)  subject to  b(z) <= eps,  the problem's constraints,

for eps from min b up to b at the minimizer of a.  The two anchor points come
first (minimize a alone, minimize b alone); the eps solves then run in
increasing eps, each warm-started from the previous solution, which is
feasible for the next (larger) eps, so every solve starts feasible and a
never increases along the front.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from cranksynth._util.data import deprecated_alias
from cranksynth.analysis.design.optimize import METHODS, OptimizationResult, OptimizationStatus, optimize
from cranksynth.analysis.design.problem import DesignProblem
from cranksynth.analysis.design.scp import SCPOptions, evaluate
from cranksynth.analysis.design.terms import CONSTRAINTS, ObjectiveLimit, Term, objective_limit
from cranksynth.errors import ConvergenceError, ParameterError
from cranksynth.rod.params import Design


@dataclass(frozen=True)
class ParetoPoint:
    """One point of a Pareto front.

    Attributes
    ----------
    design : Design
    z : ndarray
        Variable values in ``problem.names`` order.
    a, b : float
        The two objectives at ``design`` (re-evaluated by the model).
    eps : float
        The bound on b this point satisfies: min b for the anchor minimizing
        b, b itself for the anchor minimizing a (a solved without it).
    status : OptimizationStatus
        The solve's: CONVERGED (``ok``) at a feasible point, INFEASIBLE or NOT_CONVERGED.
    message : str
    kind : {"anchor_b", "eps", "anchor_a"}
    result : OptimizationResult
    """

    design: Design
    z: np.ndarray
    a: float
    b: float
    eps: float
    status: OptimizationStatus
    message: str
    kind: str
    result: OptimizationResult = field(repr=False, default=None)

    @property
    def ok(self) -> bool:
        """Whether the solve converged to a feasible point."""
        return self.status is OptimizationStatus.CONVERGED

    success = deprecated_alias("success", "ok", lambda self: self.ok)

    def as_dict(self) -> dict:
        return {"design": self.design.as_dict(), "z": self.z.tolist(), "a": self.a, "b": self.b,
                "eps": self.eps, "success": self.ok, "message": self.message,
                "kind": self.kind, "iterations": None if self.result is None else self.result.iterations}


@dataclass(frozen=True)
class ParetoFront:
    """The outcome of :func:`pareto`.

    Attributes
    ----------
    problem : DesignProblem
        The problem whose variables, bounds and constraints were used.
    objectives : (Term, Term)
        (a, b): a is minimized subject to b <= eps.
    points : tuple of ParetoPoint
        In increasing eps: the anchor minimizing b first, the anchor
        minimizing a last.
    method : str
    timings : dict
        Seconds.
    """

    problem: DesignProblem = field(repr=False)
    objectives: tuple
    points: tuple
    method: str
    timings: dict = field(default_factory=dict)

    @property
    def a(self) -> np.ndarray:
        """Values of the first objective along the front."""
        return np.array([p.a for p in self.points])

    @property
    def b(self) -> np.ndarray:
        """Values of the second objective along the front."""
        return np.array([p.b for p in self.points])

    @property
    def eps(self) -> np.ndarray:
        """The bounds on b, increasing (min b ... b at the minimizer of a)."""
        return np.array([p.eps for p in self.points])

    @property
    def ok(self) -> bool:
        """Every solve converged to a feasible point."""
        return all(p.ok for p in self.points)

    success = deprecated_alias("success", "ok", lambda self: self.ok)

    def __len__(self) -> int:
        return len(self.points)

    def as_dict(self) -> dict:
        return {"problem": self.problem.as_dict(),
                "objectives": [t.as_dict() for t in self.objectives],
                "method": self.method, "points": [p.as_dict() for p in self.points],
                "success": self.ok, "timings": self.timings}


def _check_objective(name: str, term) -> Term:
    if not isinstance(term, Term) or isinstance(term, tuple(CONSTRAINTS.values())):
        raise ParameterError(name, term, "an objective term (superharmonic_amplitude, "
                             "instability_width, peak_amplitude, damping_cost, weighted)")
    return term


def _scalar(term: Term, problem: DesignProblem, z) -> float:
    sub = DesignProblem(problem.base, problem.variables, term, problem.constraints, problem.name)
    return evaluate(sub, np.asarray(z, float)).f


def _checked_arguments(problem, objectives, n, method) -> tuple[Term, Term]:
    """The two objectives of :func:`pareto`, with its problem, n and method checked."""
    if not isinstance(problem, DesignProblem):
        raise ParameterError("problem", problem, "a DesignProblem")
    if not isinstance(objectives, (tuple, list)) or len(objectives) != 2:
        raise ParameterError("objectives", objectives, "a pair (a, b) of objective terms")
    a = _check_objective("objectives[0]", objectives[0])
    b = _check_objective("objectives[1]", objectives[1])
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ParameterError("n", n, "an integer >= 2")
    if method not in METHODS or method == "nlp":
        raise ParameterError("method", method, "'scp' or 'multistart'")
    return a, b


def _printer():
    """A function printing one line of progress on stderr."""
    from rich.console import Console

    console = Console(stderr=True)

    def show(msg: str) -> None:
        console.print(msg, highlight=False)

    return show


def _eps_points(solve, problem: DesignProblem, a: Term, b: Term, eps_values: np.ndarray,
                anchor: ParetoPoint) -> list[ParetoPoint]:
    """The front's interior points: a minimized subject to b <= eps for each eps, in
    increasing eps, each solve warm-started from the last point that improved on a
    (``anchor``, the minimizer of b, first); a solve worse in a keeps the previous point."""
    points = [anchor]
    z, prev_a = anchor.z, anchor.a
    for k, eps in enumerate(eps_values, start=1):
        lim: ObjectiveLimit = objective_limit(b, float(eps))
        r = solve(a, z, (lim,), label=f"eps point {k}/{len(eps_values)}: b <= {eps:.6g}")
        bk = _scalar(b, problem, r.z)
        if r.objective > prev_a and r.ok:
            # never worse than the warm start (feasible for this eps)
            r_prev = points[-1]
            points.append(ParetoPoint(r_prev.design, r_prev.z, r_prev.a, r_prev.b, float(eps),
                                      r_prev.status, "kept the previous point (no improvement)",
                                      "eps", r))
            continue
        points.append(ParetoPoint(r.design, r.z, r.objective, bk, float(eps), r.status, r.message,
                                  "eps", r))
        z, prev_a = r.z, r.objective
    return points[1:]


def pareto(problem: DesignProblem, objectives: tuple, n: int = 7, method: str = "scp",
           options: SCPOptions | None = None, progress: bool = False) -> ParetoFront:
    """Trace the Pareto front of two objectives by the epsilon-constraint method.

    Parameters
    ----------
    problem : DesignProblem
        Supplies the variables, their bounds, the start and the constraints
        (kept in every solve); its own objective is not used.
    objectives : (Term, Term)
        (a, b): a is minimized subject to ``b <= eps``.
    n : int
        Points on the front, >= 2, both anchors included.
    method : {"scp", "multistart"}
        Passed to :func:`optimize` (the simultaneous NLP does not support
        ``objective_limit`` constraints).
    options : SCPOptions, optional
    progress : bool
        One line per solve and per iteration (stderr).

    Returns
    -------
    ParetoFront
        Points in increasing eps (a non-increasing, b non-decreasing).  With
        no trade-off (the minimizer of a also minimizes b) the front is the
        single point.

    Raises
    ------
    ParameterError
        Bad objectives, n or method.
    ConvergenceError
        An anchor solve found no feasible point (the problem's constraints
        cannot be met).

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth import design as dz
    >>> prob = dz.DesignProblem(base=cs.Design(S=0.05, xi=0.01, mu2=0.02),
    ...     variables={"S": (0.0, 0.3)}, objective=dz.superharmonic_amplitude(2, 0.5))
    >>> front = dz.pareto(prob, (dz.superharmonic_amplitude(2, 0.5), dz.instability_width(2.0)), n=4)
    >>> bool((np.diff(front.a) <= 1e-12).all() and (np.diff(front.b) >= -1e-9).all())
    True
    """
    a, b = _checked_arguments(problem, objectives, n, method)
    t0 = time.perf_counter()
    show = _printer() if progress else None

    def solve(objective, start, extra=(), label=""):
        sub = DesignProblem(problem.base, problem.variables, objective,
                            tuple(problem.constraints) + tuple(extra), problem.name,
                            None if start is None else tuple(float(v) for v in start))
        if show:
            show(f"pareto: {label}")
        return optimize(sub, method=method, options=options, progress=progress, certify=False)

    ra = solve(a, None, label="anchor: minimize a")
    rb = solve(b, None, label="anchor: minimize b")
    for which, r in (("a", ra), ("b", rb)):
        if r.max_violation > (options or SCPOptions()).feas_tol:
            raise ConvergenceError(f"pareto: the anchor minimizing {which} found no feasible point: "
                                   f"{r.message}")
    a_of_A, b_of_A = ra.objective, _scalar(b, problem, ra.z)
    a_of_B, b_of_B = _scalar(a, problem, rb.z), rb.objective
    if a_of_B < a_of_A:
        # The minimizer of b is better in a as well: the a-anchor was a local
        # minimum; the b-anchor then dominates it.
        ra, a_of_A, b_of_A = rb, a_of_B, b_of_B
    points = [ParetoPoint(rb.design, rb.z, a_of_B, b_of_B, b_of_B, rb.status, rb.message, "anchor_b", rb)]
    if b_of_A - b_of_B <= 1e-12 * max(1.0, abs(b_of_A)):
        return ParetoFront(problem, (a, b), tuple(points), method,
                           {"total": time.perf_counter() - t0})
    points += _eps_points(solve, problem, a, b, np.linspace(b_of_B, b_of_A, n)[1:-1], points[-1])
    points.append(ParetoPoint(ra.design, ra.z, a_of_A, b_of_A, b_of_A, ra.status, ra.message,
                              "anchor_a", ra))
    return ParetoFront(problem, (a, b), tuple(points), method, {"total": time.perf_counter() - t0})
