"""``optimize(problem, method=...)``: SCP, the simultaneous NLP, multi-start."""

from __future__ import annotations

import enum
import itertools
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from cranksynth._util.data import deprecated_alias
from cranksynth.analysis.certificates import band_certificate
from cranksynth.analysis.design.problem import DesignProblem
from cranksynth.analysis.design.scp import SCPOptions, evaluate, scp
from cranksynth.errors import ConvergenceError, ParameterError, check_int
from cranksynth.rod import mms
from cranksynth.rod.params import Design

if TYPE_CHECKING:
    from cranksynth.analysis.design.terms import EvalCache

METHODS = ("auto", "scp", "nlp", "multistart")

#: Most start points of a multi-start (``grid ** number of variables`` plus a few):
#: each start is a whole SCP run.
MAX_STARTS = 1000

#: ``method="auto"`` searches globally (multi-start) up to this many variables, and runs
#: one local SCP beyond.
GLOBAL_MAX_VARIABLES = 3

#: Grid points per variable of the automatic global search, by number of variables: with
#: the start, the box centre and the multiple-scales suggestions, 1 variable gets about 8
#: SCP runs and 2 about 11.  Three variables get the four corners of the half fraction of
#: the 2^3 design (every pair of variables sees all four combinations of its bounds), the
#: centre and the start: 6 runs, each an SCP of many model evaluations.
AUTO_GRID = {1: 5, 2: 3}

#: Two local minima are the same when their variables agree to this fraction of each
#: variable's range (the SCP stops at a step of about 1e-6 of it).
SAME_MINIMUM = 1e-3

#: Two end points whose objectives agree to this (relative) and whose variables differ only
#: along variables the objective does not depend on at either (:data:`INACTIVE_TOL`) are one
#: minimum: a set of equally good designs, not several local minima (the SCP stops each run
#: at an objective within about 1e-7 of the flat minimum's).
SAME_OBJECTIVE = 1e-5

#: A variable is one the objective does not depend on at an end point when every component
#: of the objective changes by at most this fraction of |objective| over the variable's
#: range to first order (|df/dz| (hi - lo) <= INACTIVE_TOL |f|): zero, not merely small as at
#: a stationary point.
INACTIVE_TOL = 1e-9

#: A multi-start run that comes within this fraction of each variable's range of a local
#: minimum already found, at an objective no lower and feasible as it, is stopped and counted
#: as ending there (the rule of multi-level single linkage: a descent that reaches a known
#: minimum's neighbourhood ends in it).  It saves the runs from starts in the same basin.
MERGE_RADIUS = 1e-2


class _Merged(Exception):
    """A multi-start run reached a known local minimum's neighbourhood."""

    def __init__(self, index: int) -> None:
        super().__init__(index)
        self.index = index


class OptimizationStatus(enum.StrEnum):
    """How an optimization ended (the ``status`` of an :class:`OptimizationResult`)."""

    #: the method converged at a point meeting every constraint to ``feas_tol``
    CONVERGED = "converged"
    #: the end point violates a constraint by more than ``feas_tol`` (the message names it)
    INFEASIBLE = "infeasible"
    #: a feasible end point at which the method had not converged (SCP: the iteration limit,
    #: or a trust region collapsed by failed evaluations)
    NOT_CONVERGED = "not_converged"

    @classmethod
    def of(cls, converged: bool, feasible: bool) -> OptimizationStatus:
        """The status of an end point: INFEASIBLE before NOT_CONVERGED (an unmet constraint
        is the first thing to say)."""
        if not feasible:
            return cls.INFEASIBLE
        return cls.CONVERGED if converged else cls.NOT_CONVERGED


@dataclass(frozen=True)
class OptimizationResult:
    """The outcome of :func:`optimize`.

    Attributes
    ----------
    design : Design
        The best design found (feasible if ``ok``).
    z : ndarray
        The variable values, in ``problem.names`` order.
    objective : float
        Objective value at ``design`` (re-evaluated by the numerical model).
    constraints : dict
        Label -> value of each constraint sample (``>= 0`` is satisfied).
    max_violation : float
        Largest normalized violation (0 when feasible).
    status : OptimizationStatus
        CONVERGED (``ok``: converged and feasible), INFEASIBLE or NOT_CONVERGED.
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
    status: OptimizationStatus
    message: str
    method: str
    iterations: int
    history: list
    problem: DesignProblem = field(repr=False)
    starts: list = field(default_factory=list)
    certificate: object = None
    timings: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Whether the optimization converged at a feasible point (``status`` CONVERGED)."""
        return self.status is OptimizationStatus.CONVERGED

    success = deprecated_alias("success", "ok", lambda self: self.ok)

    def as_dict(self) -> dict:
        return {
            "problem": self.problem.as_dict(), "design": self.design.as_dict(),
            "variables": dict(zip(self.problem.names, map(float, self.z), strict=True)),
            "objective": self.objective, "constraints": self.constraints,
            "max_violation": self.max_violation, "success": self.ok,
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


def optimize(problem: DesignProblem, method: str | None = "auto", options: SCPOptions | None = None,
             starts=None, grid: int | None = None, progress: bool = False, certify: bool | None = None
             ) -> OptimizationResult:
    """Optimize a design problem.

    Parameters
    ----------
    problem : DesignProblem
    method : {"auto", "scp", "nlp", "multistart"} or None
        ``"auto"`` (default; None means the same): a global search for small
        problems, ``"multistart"`` when the problem has at most
        :data:`GLOBAL_MAX_VARIABLES` (3) variables, one ``"scp"`` run beyond.
        ``"scp"``: sequential convex programming with cvxpy subproblems and
        exact gradients, from the base design.  ``"nlp"``: one simultaneous
        collocation NLP solved by IPOPT (single-speed harmonic objectives and
        limits only; not for the distributed rod, whose flat expression graph it
        would need: ParameterError).  ``"multistart"``: SCP from a grid of ``grid`` points
        per variable, from the start, the box centre, the analytical (MMS)
        suggestions where they apply, and from ``starts``; the best feasible
        end point wins, and every distinct local minimum found is reported
        (``info["local_minima"]``, best first; ``info["infeasible_ends"]``
        lists runs that stopped short of feasibility).  A run that reaches
        the neighbourhood of a minimum already found (:data:`MERGE_RADIUS`)
        is stopped and counted there.
    options : SCPOptions, optional
    starts : sequence of array_like, optional
        Extra start points for multi-start.
    grid : int, optional
        Grid points per variable for multi-start: an integer >= 2 with
        ``grid ** len(problem.variables) <= MAX_STARTS`` (1000); default
        :data:`AUTO_GRID` for one or two variables, the half-fraction corners
        for three, 3 beyond.
    progress : bool
        Print one line per iteration (stderr).
    certify : bool, optional
        Attach a stability certificate for the problem's floquet_margin bands;
        default (None): whenever the problem has such a band and its model is
        not evaluated by its own stage blocks (:func:`default_certify`: the
        distributed rod's Lyapunov SDPs take minutes per sample; True asks for
        them anyway).

    Returns
    -------
    OptimizationResult
        ``status`` INFEASIBLE (``ok`` False), with a message naming the unmet constraint,
        when no feasible point was found.  ``method`` is the method that ran
        (``"multistart"`` or ``"scp"`` for ``"auto"``).

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth import design as dz
    >>> prob = dz.DesignProblem(base=cs.Design(S=2.0, xi=0.05, mu2=0.02, variant="printed"),
    ...     variables={"S": (0.0, 2.5)}, objective=dz.superharmonic_amplitude(3, 1 / 3))
    >>> res = cs.optimize(prob)                  # global: two local minima, the lower one wins
    >>> res.method, round(res.design.S, 4), len(res.info["local_minima"])   # docs/validation.md 3
    ('multistart', 0.1438, 2)
    """
    if not isinstance(problem, DesignProblem):
        raise ParameterError("problem", problem, "a DesignProblem")
    if method is None:
        method = "auto"
    if not isinstance(method, str) or method not in METHODS:
        raise ParameterError("method", method, f"one of {METHODS}")
    if options is not None and not isinstance(options, SCPOptions):
        raise ParameterError("options", options, "an SCPOptions or None")
    if certify is None:
        certify = default_certify(problem)
    if method == "auto":
        method = "multistart" if len(problem.names) <= GLOBAL_MAX_VARIABLES else "scp"
    opts = options or SCPOptions()
    t0 = time.perf_counter()
    show, _ = _progress_printer(progress)
    cache = None
    if method == "nlp":
        res = _optimize_nlp(problem, opts, t0)
    elif method == "scp":
        res, cache = _scp_result(problem, opts, show)
        res = OptimizationResult(**{**res.__dict__, "timings": {**res.timings,
                                                                "total": time.perf_counter() - t0}})
    else:
        res = _multistart(problem, opts, show, starts, grid, t0)
    return _certify(res, cache) if certify else res


#: Most states of a model :func:`optimize` certifies by default.  The cost of the Lyapunov
#: SDP of one monodromy grows like n^6, so the bound admits every Galerkin rod (2 to 24
#: states, 1..12 modes) and exact rod (2 to 16, 1..8 modes) and leaves out the distributed
#: rod (34 states and more; docs/distributed.md section 8.4 measures its SDP).
CERTIFY_MAX_STATES = 24


def default_certify(problem: DesignProblem) -> bool:
    """Whether :func:`optimize` certifies by default: the problem has a floquet_margin band
    and its model has at most :data:`CERTIFY_MAX_STATES` states (the single-mode forms, the
    exact rod, the Galerkin rod; not the distributed rod, 34 to 94 states)."""
    from cranksynth.analysis.design.terms import FloquetMargin

    if not any(isinstance(c, FloquetMargin) for c in problem.constraints):
        return False
    return problem.base.model.n <= CERTIFY_MAX_STATES


def _optimize_nlp(problem: DesignProblem, opts: SCPOptions, t0: float) -> OptimizationResult:
    from cranksynth.analysis.design.nlp import solve_nlp

    run = solve_nlp(problem)
    z = run.z
    ev = evaluate(problem, z)       # independent re-check by the numerical model
    cscales = [max(float(np.abs(c.values).max()), 1e-9) for c in ev.constraints]
    cons, worst, index = _finish(problem, ev, cscales, opts.feas_tol)
    feasible = worst[0] <= opts.feas_tol
    msg = run.message + ("" if feasible else "; " + _infeasible(problem, index, worst))
    # IPOPT's failures raise in solve_nlp: what reaches here converged
    return OptimizationResult(problem.design(z), z, ev.f, cons, float(worst[0]),
                              OptimizationStatus.of(True, feasible), msg,
                              "nlp", int(run.stats.get("iter_count", 0)), [], problem,
                              timings={"total": time.perf_counter() - t0, **run.timings},
                              info={"constraint_index": index})


def _start_points(problem: DesignProblem, starts, grid: int | None) -> list[np.ndarray]:
    """The multi-start points: the start, the grid, the box centre, the user's, the MMS ones
    (duplicates removed)."""
    nv = len(problem.names)
    pts = [problem.start]
    if grid is None and nv == 3:
        lo, hi = problem.lower, problem.upper
        pts += [np.where(np.array(sg) > 0, hi, lo) for sg in itertools.product((-1, 1), repeat=3)
                if np.prod(sg) > 0]
    else:
        grid = AUTO_GRID.get(nv, 3) if grid is None else check_int("grid", grid, 2)
        if grid ** nv > MAX_STARTS:
            raise ParameterError("grid", grid, f"an integer >= 2 with grid ** {nv} <= {MAX_STARTS}",
                                 f"{grid} points per variable are {grid ** nv} SCP runs")
        axes = [np.linspace(lo, hi, grid) for lo, hi in problem.variables.values()]
        pts += [np.array(p) for p in itertools.product(*axes)]
    pts.append(0.5 * (problem.lower + problem.upper))
    pts += [np.clip(np.asarray(s, float), problem.lower, problem.upper) for s in (starts or [])]
    pts += _mms_starts(problem)
    uniq: list[np.ndarray] = []
    for p in pts:
        if not any(np.allclose(p, q) for q in uniq):
            uniq.append(p)
    return uniq


def _flat(r, i: int, span: np.ndarray) -> bool:
    """Whether the objective does not depend on variable i at the end point of run r
    (:data:`INACTIVE_TOL`; the run's last objective gradient, ``info["objective_gradient"]``)."""
    g = r.info.get("objective_gradient")
    if g is None:
        return False
    g = np.asarray(g, float).reshape(-1, len(span))
    return bool(np.max(np.abs(g[:, i])) * span[i] <= INACTIVE_TOL * max(abs(r.objective), 1e-12))


def _one_minimum(a, b, span: np.ndarray) -> bool:
    """Whether the end points a, b are one (flat) minimum: equally feasible, objectives equal
    to :data:`SAME_OBJECTIVE`, and wherever their variables differ (beyond SAME_MINIMUM) the
    objective depends on that variable at neither."""
    if a.ok != b.ok:
        return False
    apart = np.abs(a.z - b.z) / span > SAME_MINIMUM
    if not apart.any():
        return True
    if abs(a.objective - b.objective) > SAME_OBJECTIVE * max(abs(a.objective), abs(b.objective), 1e-12):
        return False
    return all(_flat(a, i, span) and _flat(b, i, span) for i in np.flatnonzero(apart))


def distinct_ends(problem: DesignProblem, results: list) -> list[dict]:
    """The distinct end points of a multi-start, best first (feasible ones first): each with
    its variables, objective, feasibility and how many starts ended there.

    End points that agree in every variable to :data:`SAME_MINIMUM` of its range are one;
    so are end points of one objective value (:data:`SAME_OBJECTIVE`) that differ only in
    variables the objective does not depend on (:data:`INACTIVE_TOL`): a flat minimum,
    reported once with ``inactive`` (those variables) and ``spread`` (each one's least and
    largest value over its end points).  ``variables`` is the best end point's.
    """
    span = problem.upper - problem.lower
    groups: list[list] = []
    for r in sorted(results, key=lambda r: (not r.ok, r.objective)):
        for g in groups:
            if _one_minimum(g[0], r, span):
                g.append(r)
                break
        else:
            groups.append([r])
    out = []
    for g in groups:
        Z = np.array([r.z for r in g])
        moved = [i for i in range(len(span)) if np.ptp(Z[:, i]) / span[i] > SAME_MINIMUM]
        out.append({"variables": dict(zip(problem.names, map(float, g[0].z), strict=True)),
                    "objective": float(g[0].objective), "feasible": bool(g[0].ok),
                    "max_violation": float(g[0].max_violation), "starts": len(g),
                    "inactive": [problem.names[i] for i in moved],
                    "spread": {problem.names[i]: [float(Z[:, i].min()), float(Z[:, i].max())]
                               for i in moved}})
    return out


def _multistart(problem: DesignProblem, opts: SCPOptions, show, starts, grid, t0: float
                ) -> OptimizationResult:
    span = problem.upper - problem.lower
    results, records = [], []
    found: list = []            # converged, feasible-or-not end points, one per basin

    def watch(it, ev):
        if show is not None:
            show(it, ev)
        viol = float(ev.violations([1.0] * len(ev.constraints)).max()) if ev.constraints else 0.0
        for k, r in enumerate(found):
            near = np.max(np.abs(ev.z - r.z) / span) <= MERGE_RADIUS
            if near and ev.f >= r.objective - 1e-12 * abs(r.objective) and (r.ok or viol > 0.0):
                raise _Merged(k)

    for p in _start_points(problem, starts, grid):
        try:
            r = _run_scp(problem.with_start(p), opts, watch)
        except _Merged as m:
            records.append({"start": p.tolist(), "end": found[m.index].z.tolist(),
                            "objective": found[m.index].objective, "success": found[m.index].ok,
                            "max_violation": found[m.index].max_violation, "merged": True})
            results.append(found[m.index])
            continue
        except ConvergenceError as exc:
            records.append({"start": p.tolist(), "error": str(exc)})
            continue
        results.append(r)
        if not any(np.max(np.abs(r.z - q.z) / span) <= SAME_MINIMUM for q in found):
            found.append(r)
        records.append({"start": p.tolist(), "end": r.z.tolist(), "objective": r.objective,
                        "ok": r.ok, "max_violation": r.max_violation, "merged": False})
    if not results:
        raise ConvergenceError("multi-start: every start failed")
    feas = [r for r in results if r.ok]
    best = min(feas or results, key=lambda r: (r.objective if feas else r.max_violation))
    ends = distinct_ends(problem, results)
    # a local minimum is a converged feasible end point; the others are where runs from
    # infeasible corners stopped short of feasibility
    minima = [e for e in ends if e["feasible"]]
    info = {**best.info, "local_minima": minima, "infeasible_ends": [e for e in ends if not e["feasible"]],
            # the variables the best minimum is flat in (its set of equally good designs)
            "inactive_variables": list(minima[0]["inactive"]) if minima else []}
    return OptimizationResult(**{**best.__dict__, "method": "multistart", "starts": records, "info": info,
                                 "timings": {"total": time.perf_counter() - t0}})


def _run_scp(problem: DesignProblem, opts: SCPOptions, show) -> OptimizationResult:
    return _scp_result(problem, opts, show)[0]


def _scp_result(problem: DesignProblem, opts: SCPOptions, show) -> tuple[OptimizationResult, EvalCache]:
    """One SCP run's result, and the orbits and branches of its end point (their EvalCache)."""
    run = scp(problem, opts, progress=show)
    ev, history, message = run.evaluation, run.history, run.message
    cons, worst, index = _finish(problem, ev, run.constraint_scales, opts.feas_tol)
    feasible = worst[0] <= opts.feas_tol
    if not feasible:
        message = f"{_infeasible(problem, index, worst)}; {message}"
    return OptimizationResult(problem.design(ev.z), ev.z, ev.f, cons, float(worst[0]),
                              OptimizationStatus.of(run.ok, feasible), message, "scp", len(history), history,
                              problem, timings=run.timings,
                              info={"objective_info": {k: v for k, v in ev.objective.info.items()
                                                       if k != "groups"},
                                    "constraint_index": index,
                                    # d(objective components)/d(variables) at the end point: which
                                    # variables the objective does not depend on there
                                    "objective_gradient": ev.objective.grads[:, problem.columns].tolist()}
                              ), ev.cache


def _mms_starts(problem: DesignProblem) -> list:
    """Start points suggested by the multiple-scales analysis (the S that
    suppresses a superharmonic), where the objective is one and S varies."""
    from cranksynth.analysis.design.terms import SuperharmonicAmplitude, Weighted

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


def _certify(res: OptimizationResult, cache: EvalCache | None = None) -> OptimizationResult:
    """``res`` with the certificates of its problem's floquet_margin bands; ``cache`` (the end
    point's, when it is ``res.design``) gives the bands' branches its last evaluation continued."""
    from cranksynth.analysis.design.terms import FloquetMargin

    bands = [c for c in res.problem.constraints if isinstance(c, FloquetMargin)]
    if not bands:
        return res
    from cranksynth.core.collocation import CollocationOptions

    # band_certificate continues its band at the default options, as the cache's branches are
    if cache is not None and (cache.design != res.design or cache.col != CollocationOptions()):
        cache = None
    certs = [band_certificate(res.design, omega=c.omega, samples=c.samples, rho_max=c.rho_max,
                              branch=None if cache is None else cache.computed_branch(*c.omega))
             for c in bands]
    return OptimizationResult(**{**res.__dict__, "certificate": certs[0] if len(certs) == 1 else certs})
