"""The study's section ``distributed``: whether the simple model is enough."""

from __future__ import annotations

from cranksynth.study import slender
from cranksynth.study.sections.common import (
    StudyRun,
    operating_omega,
    si_rod,
)


def section_distributed(run: StudyRun) -> None:
    """Whether the simple model is enough: a distributed rod against the single-mode and N-mode
    Galerkin rods (frequencies, the operating speed, the located special points); a single-mode
    SI rod's slenderness, first Timoshenko and axial frequencies (closed forms)."""
    if run.design.distributed:
        run.data["distributed"] = slender.distributed_check(
            run.design, run.scales, run.units, operating_omega(run), (run.lo, run.hi),
            run.objects.get("branch"), run.objects.get("operating_orbit"))
    elif run.scales is not None and run.scales.has_section and run.subject == "design":
        run.data["distributed"] = slender.slenderness_check(run.design, run.scales, si_rod(run, run.design))
    else:
        run.data["distributed"] = {"available": False}
