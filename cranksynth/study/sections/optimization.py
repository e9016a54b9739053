"""The study's sections ``optimization`` (one design optimization with its certificate, and the
response after it) and, for a design problem's report, ``optimum`` (the optimum the rest analyses)."""

from __future__ import annotations

from cranksynth.errors import ConvergenceError
from cranksynth.study import serialize as ser
from cranksynth.study import verdict as vd
from cranksynth.study.sections.common import (
    StudyRun,
    operating_omega,
    si_data,
    si_rod,
)

#: SCP iteration limit of a distributed rod's optimization (SCP from the study's design: one
#: iteration evaluates the objective and every constraint sample with their exact gradients).
DISTRIBUTED_SCP_ITERATIONS = 12


def _optimize(run: StudyRun):
    from cranksynth.analysis.design import SCPOptions, optimize

    # a design-problem report's method is the optimizer's default; a study's is its table's
    method = None if run.subject == "optimum" else (run.spec.get("optimization") or {}).get("method")
    if run.problem.base.distributed:
        # SCP from the study's design, bounded; no Lyapunov certificate by default (the
        # optimizer's default_certify: its SDP grows like n^6 in the rod's states)
        res = optimize(run.problem, method="scp", options=SCPOptions(max_iter=DISTRIBUTED_SCP_ITERATIONS))
    else:
        res = optimize(run.problem, method=method, certify=True)
    run.objects["optimization"] = res
    d = ser.optimization_data(res, run.units, operating_omega(run))
    if run.problem.base.distributed:
        from cranksynth.analysis.design.terms import FloquetMargin

        banded = any(isinstance(c, FloquetMargin) for c in run.problem.constraints)
        d["bounded"] = {"max_iter": DISTRIBUTED_SCP_ITERATIONS, "states": int(run.problem.base.model.n),
                        "at_limit": bool(res.iterations >= DISTRIBUTED_SCP_ITERATIONS),
                        "uncertified_band": bool(banded and res.certificate is None)}
    if run.scales is not None and run.scales.has_section:
        si = run.scales.physical(res.design)
        d["si"] = si_data({**si, "mu_b": si["mu_b"], "mu_s": si["mu_s"]})
        d["start_si"] = si_data(si_rod(run, run.start))
    d["hardware"] = vd.hardware_flags(run.scales.physical(res.design) if run.scales is not None
                                      and run.scales.has_section else None, res.design)
    run.data["optimization"] = d
    if not res.ok:
        # an infeasible or unconverged optimization is a failure of the study (exit 1),
        # as it is for `cranksynth optimize`; the report still shows what was reached
        msg = f"design optimization did not succeed: {res.message}"
        run.failures.append(msg)
        run.incomplete.append(" ".join(msg.split()))
        run.note(msg)
    return res


def section_optimization(run: StudyRun) -> None:
    """One design optimization with its stability certificate, and the response after it."""
    from cranksynth.core.continuation import frequency_response

    res = _optimize(run)
    after = None
    try:
        after = frequency_response(res.design, omega=(run.lo, run.hi))
    except ConvergenceError as exc:
        run.data["optimization"]["response_after_error"] = str(exc)
    run.objects["response_after"] = after
    if after is not None:
        run.data["optimization"]["response_after"] = ser.branch_data(after, run.units)


def section_optimum(run: StudyRun) -> None:
    """A design problem's report: optimize first; the rest of the study analyses the optimum."""
    res = _optimize(run)
    run.design = res.design
    run.objects["design"] = res.design
