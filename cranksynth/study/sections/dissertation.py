"""The study's section ``dissertation``: the printed equation (4.21) against the study's rod."""

from __future__ import annotations

from cranksynth.study import dissertation
from cranksynth.study.sections.common import (
    StudyRun,
    operating_omega,
    response_options,
    stress_available,
)


def section_dissertation(run: StudyRun) -> None:
    """The dissertation's printed equation (4.21) against the study's rod: the response at the
    operating speed, each special point, the instability interval's ends
    (:func:`cranksynth.study.dissertation.dissertation_check`; the rod's response, orbit and
    interval are the study's own)."""
    iv = run.objects.get("instability")
    d, bp = dissertation.dissertation_check(
        run.design, run.scales, run.units, operating_omega(run), (run.lo, run.hi), run.objects["branch"],
        orbit=run.objects.get("operating_orbit"), interval=iv, near=run.near, options=response_options(run),
        validity=run.validity, stresses=stress_available(run))
    if d["available"] and iv is None:
        # the instability section was left out (far above a centred study's range) or failed
        why = (run.data.get("instability") or {}).get("not_studied") or "its section did not compute it"
        d["instability_note"] = f"the rod's instability interval is not in this report ({why})"
    run.objects["dissertation_branch"] = bp
    run.data["dissertation"] = d
