"""The study's section ``pd_branches``: the period-2 branches born at the period doublings."""

from __future__ import annotations

import math

import numpy as np

from cranksynth.study import serialize as ser
from cranksynth.study.sections.common import (
    DISTRIBUTED_PD_WINDOW,
    StudyRun,
    widened,
)


def section_pd_branches(run: StudyRun) -> None:
    """The period-2 branches born at the period doublings (a distributed rod's over the window
    around its located PDs, :func:`distributed_pd_window`, with a bounded step count)."""
    from cranksynth.core.continuation import ContinuationOptions, period_doubled_branches

    br = run.objects["branch"]
    steps = int(run.spec["response"].get("pd_max_steps", 2000))
    rng = (run.lo, run.hi)
    bound = None
    if run.design.distributed:
        steps = min(steps, DISTRIBUTED_PD_STEPS)
        rng = distributed_pd_window(br, run.lo, run.hi)
        bound = {"omega": ser.floats(rng) if rng else None, "max_steps": steps,
                 "window": DISTRIBUTED_PD_WINDOW,
                 "rpm": [run.units.rpm(w) for w in rng] if rng else None}
    pdl = period_doubled_branches(br, rng, ContinuationOptions(max_steps=steps)) if rng else []
    run.objects["pd_branches"] = pdl
    rows = []
    for pd, b in pdl:
        amax = float(np.max(b.amplitude)) if len(b) else math.nan
        rows.append({"from": pd.label, "from_omega": ser.finite(pd.omega),
                     "from_rpm": run.units.rpm(pd.omega),
                     **ser.branch_data(b, run.units), "max_amplitude": ser.finite(amax),
                     "max_amplitude_mm": run.units.mm(amax), "beyond_validity": bool(amax > run.validity)})
    run.data["pd_branches"] = {"branches": rows, "bounded": bound}


#: Step limit of each period-2 branch of a distributed rod (those of the default rod as
#: distributed reach the window's end in far fewer points: docs/distributed.md 8.4, from
#: ``python bench/distributed_report.py --rod default``).
DISTRIBUTED_PD_STEPS = 100


def distributed_pd_window(branch, lo: float, hi: float) -> tuple[float, float] | None:
    """The Omega window over which a distributed rod's period-2 branches are followed: the
    located PDs of ``branch`` widened by :data:`DISTRIBUTED_PD_WINDOW` of their spread on
    each side, clipped to the response range [lo, hi] (None without a PD)."""
    pds = [float(sp.omega) for sp in branch.points("PD")]
    if not pds:
        return None
    a, b = widened(min(pds), max(pds))
    return max(lo, a), min(hi, b)
