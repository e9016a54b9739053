"""The study's section ``verdict``: speeds to avoid, the operating speed's margins, the verdict."""

from __future__ import annotations

from cranksynth.study import verdict as vd
from cranksynth.study.sections.common import (
    StudyRun,
)


def section_verdict(run: StudyRun) -> None:
    """Speeds to avoid, the operating speed's margins to them, and the verdict."""
    data = run.data
    threshold = float((run.spec.get("verdict") or {}).get("superharmonic_threshold",
                                                             vd.SUPERHARMONIC_THRESHOLD))
    resp = data.get("response") or {}
    peaks = vd.superharmonic_rows(data.get("harmonics"), threshold)
    rows = vd.speeds_to_avoid(resp.get("unstable_intervals", []), resp.get("fold_regions", []), peaks,
                              data.get("instability"), run.units)
    data["speeds_to_avoid"] = {"rows": rows, "superharmonic_peaks": peaks, "threshold": threshold}
    data["fold_regions"] = resp.get("fold_regions", [])
    op = data.get("operating") or {}
    data["margins"] = vd.margins(op["omega"], rows, run.units) if "omega" in op else []
    data["verdict"] = vd.verdict(data, threshold)
