"""``optimize(problem, method=...)``: SCP, the simultaneous NLP, multi-start."""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field

import numpy as np

from .. import mms
from ..errors import ConvergenceError, ParameterError, check_int
from ..params import Design
from .certificate import band_certificate
from .problem import DesignProblem
from .scp import SCPOptions, evaluate, scp

METHODS = ("scp", "nlp", "multistart")

#: Most start points of a multi-start (``grid ** number of variables`` plus a few):
#: each start is a whole SCP run.
MAX_STARTS = 1000


@dataclass(frozen=True)
class OptimizationResult:
    """The outcome of :func:`optimize`.

    Attributes
    ----------
    design : Design
        The best design found (feasible if ``success``).
    z : ndarray
        The variable values, in ``problem.names`` order.
    objective : float
        Objective value at ``design`` (re-evaluated by the numerical model).
    constraints : dict
        Label -> value of each constraint sample (``>= 0`` is satisfied).
    max_violation : float
        Largest normalized violation (0 when feasible).
    success : bool
        Converged and feasible.
    message : str
        Why it stopped; for infeasible problems, which constraint could not
        be met.
    method : str
    iterations : int
    history : list of dict
        One entry per iteration (z, objective, max_violation, radius, ...).
    starts : list of dict
        For multi-start: each start and where it ended.
    certificate : object or None
        Stability certificate of the final design (see :mod:`.certificate`).
    timings : dict
        Seconds.
    problem : DesignProblem
    """

    design: Design
    z: np.ndarray
    objective: float
    constraints: dict
    max_violation: float
    success: bool
    message: str
    method: str
    iterations: int
    history: list
    problem: DesignProblem = field(repr=False)
    starts: list = field(default_factory=list)
    certificate: object = None
    timings: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {
            "problem": self.problem.as_dict(), "design": self.design.as_dict(),
            "variables": dict(zip(self.problem.names, map(float, self.z), strict=True)),
            "objective": self.objective, "constraints": self.constraints,
            "max_violation": self.max_violation, "success": self.success,
            "message": self.message, "method": self.method, "iterations": self.iterations,
            "history": self.history, "starts": self.starts, "timings": self.timings,
            "certificate": None if self.certificate is None else
            (self.certificate.as_dict() if hasattr(self.certificate, "as_dict") else str(self.certificate)),
            "info": self.info,
        }

    def describe_constraint(self, label: str) -> str:
        """A constraint sample in the user's terms: which ``[[constraints]]`` entry it belongs to,
        that entry as written, and what the sample's value means.

        ``label`` is a key of :attr:`constraints` (an internal sample label such
        as ``"jury1@0.8"``).
        """
        return describe_sample(self.problem, self.info.get("constraint_index", {}), label,
                               self.constraints.get(label, float("nan")))


def _finish(problem: DesignProblem, ev, cscales, feas_tol: float):
    """(label -> value of every constraint sample, worst (normalized violation, label, value),
    label -> index of its constraint in ``problem.constraints``)."""
    cons, index = {}, {}
    worst = (0.0, None, None)
    for i, (c, s) in enumerate(zip(ev.constraints, cscales, strict=True)):
        for lab, v in zip(c.labels, c.values, strict=True):
            cons[lab] = float(v)
            index[lab] = i
            if -v / s > worst[0]:
                worst = (-v / s, lab, v)
    return cons, worst, index


def describe_sample(problem: DesignProblem, index: dict, label: str, value: float) -> str:
    """``[[constraints]] 2, superharmonic_limit (order = 2, ...): <what the value means>``.

    The internal sample labels (``jury1@0.8``, ``h2@0.5<=1e-06``) stay in the
    data; messages name the constraint as the user wrote it.
    """
    i = index.get(label)
    if i is None or not 0 <= i < len(problem.constraints):
        return f"constraint sample {label}"
    term = problem.constraints[i]
    return f"[[constraints]] {i + 1}, {term.spec()}: {term.violation(label, value)}"


def sample_name(problem: DesignProblem, index: dict, label: str) -> str:
    """A constraint sample in the user's terms, whether met or not:
    ``[[constraints]] 2, floquet_margin (...) at Omega = 0.8``."""
    i = index.get(label)
    if i is None or not 0 <= i < len(problem.constraints):
        return label
    term = problem.constraints[i]
    where = label.split("@", 1)[1].split("<", 1)[0] if "@" in label else ""
    part = term.sample_part(label)
    return (f"[[constraints]] {i + 1}, {term.spec()}" + (f" at Omega = {where}" if where else "")
            + (f" ({part})" if part else ""))


def _infeasible(problem: DesignProblem, index: dict, worst) -> str:
    norm, label, value = worst
    return (f"infeasible: {describe_sample(problem, index, label, value)} "
            f"(normalized violation {norm:.2e})")


def _progress_printer(enabled: bool):
    if not enabled:
        return None, None
    from rich.console import Console

    console = Console(stderr=True)

    def show(it, ev):
        console.print(f"  iteration {it:3d}  objective {ev.f:.6e}  z = "
                      + ", ".join(f"{v:.6g}" for v in ev.z), highlight=False)

    return show, console


def optimize(problem: DesignProblem, method: str = "scp", options: SCPOptions | None = None,
             starts=None, grid: int = 3, progress: bool = False, certify: bool = False
             ) -> OptimizationResult:
    """Optimize a design problem.

    Parameters
    ----------
    problem : DesignProblem
    method : {"scp", "nlp", "multistart"}
        ``"scp"``: sequential convex programming with cvxpy subproblems and
        exact gradients.  ``"nlp"``: one simultaneous collocation NLP solved
        by IPOPT (single-speed harmonic objectives and limits only).
        ``"multistart"``: SCP from a coarse grid of ``grid`` points per
        variable, from the analytical (MMS) suggestions where they apply,
        and from ``starts``; the best feasible end point wins.
    options : SCPOptions, optional
    starts : sequence of array_like, optional
        Extra start points for multi-start.
    grid : int
        Grid points per variable for multi-start: an integer >= 2 with
        ``grid ** len(problem.variables) <= MAX_STARTS`` (1000).
    progress : bool
        Print one line per iteration (stderr).
    certify : bool
        Attach a stability certificate for the problem's floquet_margin bands.

    Returns
    -------
    OptimizationResult
        ``success`` is False, with a message naming the unmet constraint,
        when no feasible point was found.

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth import design as dz
    >>> prob = dz.DesignProblem(base=cs.Design(S=0.5, xi=0.01, mu2=0.02),
    ...     variables={"S": (0.0, 1.0)}, objective=dz.superharmonic_amplitude(2, 0.5))
    >>> res = cs.optimize(prob)
    >>> res.success, round(res.design.S, 3)
    (True, 0.108)
    """
    if not isinstance(problem, DesignProblem):
        raise ParameterError("problem", problem, "a DesignProblem")
    if not isinstance(method, str) or method not in METHODS:
        raise ParameterError("method", method, f"one of {METHODS}")
    if options is not None and not isinstance(options, SCPOptions):
        raise ParameterError("options", options, "an SCPOptions or None")
    opts = options or SCPOptions()
    t0 = time.perf_counter()
    show, _ = _progress_printer(progress)
    if method == "nlp":
        from .nlp import solve_nlp

        z, _, status, stats, tim = solve_nlp(problem)
        ev = evaluate(problem, z)       # independent re-check by the numerical model
        cscales = [max(float(np.abs(c.values).max()), 1e-9) for c in ev.constraints]
        cons, worst, index = _finish(problem, ev, cscales, opts.feas_tol)
        feasible = worst[0] <= opts.feas_tol
        msg = f"IPOPT: {status}" + ("" if feasible else "; " + _infeasible(problem, index, worst))
        res = OptimizationResult(problem.design(z), z, ev.f, cons, float(worst[0]), feasible, msg,
                                 "nlp", int(stats.get("iter_count", 0)), [], problem,
                                 timings={"total": time.perf_counter() - t0, **tim},
                                 info={"constraint_index": index})
        return _certify(res) if certify else res
    if method == "scp":
        res = _run_scp(problem, opts, show)
        res = OptimizationResult(**{**res.__dict__, "timings": {**res.timings,
                                                                "total": time.perf_counter() - t0}})
        return _certify(res) if certify else res
    # multi-start
    grid = check_int("grid", grid, 2)
    if grid ** len(problem.names) > MAX_STARTS:
        raise ParameterError("grid", grid,
                             f"an integer >= 2 with grid ** {len(problem.names)} <= {MAX_STARTS}",
                             f"{grid} points per variable are {grid ** len(problem.names)} SCP runs")
    pts = [problem.start]
    axes = [np.linspace(lo, hi, grid) for lo, hi in problem.variables.values()]
    pts += [np.array(p) for p in itertools.product(*axes)]
    pts += [np.clip(np.asarray(s, float), problem.lower, problem.upper) for s in (starts or [])]
    pts += _mms_starts(problem)
    uniq = []
    for p in pts:
        if not any(np.allclose(p, q) for q in uniq):
            uniq.append(p)
    results, records = [], []
    for p in uniq:
        try:
            r = _run_scp(problem.with_start(p), opts, show)
        except ConvergenceError as exc:
            records.append({"start": p.tolist(), "error": str(exc)})
            continue
        results.append(r)
        records.append({"start": p.tolist(), "end": r.z.tolist(), "objective": r.objective,
                        "success": r.success, "max_violation": r.max_violation})
    if not results:
        raise ConvergenceError("multi-start: every start failed")
    feas = [r for r in results if r.success]
    best = min(feas or results, key=lambda r: (r.objective if feas else r.max_violation))
    res = OptimizationResult(**{**best.__dict__, "method": "multistart", "starts": records,
                                "timings": {"total": time.perf_counter() - t0}})
    return _certify(res) if certify else res


def _run_scp(problem: DesignProblem, opts: SCPOptions, show) -> OptimizationResult:
    ev, history, converged, message, cscales, timings = scp(problem, opts, progress=show)
    cons, worst, index = _finish(problem, ev, cscales, opts.feas_tol)
    feasible = worst[0] <= opts.feas_tol
    if not feasible:
        message = f"{_infeasible(problem, index, worst)}; {message}"
    return OptimizationResult(problem.design(ev.z), ev.z, ev.f, cons, float(worst[0]),
                              bool(converged and feasible), message, "scp", len(history), history,
                              problem, timings=timings,
                              info={"objective_info": {k: v for k, v in ev.objective.info.items()
                                                       if k != "groups"},
                                    "constraint_index": index})


def _mms_starts(problem: DesignProblem) -> list:
    """Start points suggested by the multiple-scales analysis (the S that
    suppresses a superharmonic), where the objective is one and S varies."""
    from .terms import SuperharmonicAmplitude, Weighted

    if "S" not in problem.names or not isinstance(problem.base, Design):
        return []
    terms = [t for _, t in problem.objective.terms] if isinstance(problem.objective, Weighted) \
        else [problem.objective]
    out = []
    for t in terms:
        if isinstance(t, SuperharmonicAmplitude) and int(t.order) in (2, 3):
            try:
                s_vals = np.atleast_1d(mms.suppressing_mass_ratio(int(t.order)))
            except Exception:  # noqa: BLE001 - an analytical hint must never stop the optimizer
                continue
            for s in s_vals:
                z = problem.start.copy()
                z[problem.names.index("S")] = float(s)
                out.append(np.clip(z, problem.lower, problem.upper))
    return out


def _certify(res: OptimizationResult) -> OptimizationResult:
    from .terms import FloquetMargin

    bands = [c for c in res.problem.constraints if isinstance(c, FloquetMargin)]
    if not bands:
        return res
    certs = [band_certificate(res.design, omega=c.omega, samples=c.samples, rho_max=c.rho_max)
             for c in bands]
    return OptimizationResult(**{**res.__dict__, "certificate": certs[0] if len(certs) == 1 else certs})
