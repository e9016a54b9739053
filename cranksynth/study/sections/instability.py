"""The study's section ``instability``: the principal parametric instability interval."""

from __future__ import annotations

from cranksynth.study import serialize as ser
from cranksynth.study.sections.common import (
    StudyRun,
)


def section_instability(run: StudyRun) -> None:
    """The principal parametric instability interval around ``near``."""
    from cranksynth.core.continuation import instability_width

    iv = instability_width(run.design, near=run.near)
    run.objects["instability"] = iv
    run.data["instability"] = ser.instability_data(iv, run.units)
