"""The study's section ``mms``: the multiple-scales predictions beside the numerics."""

from __future__ import annotations

import numpy as np

from cranksynth.study import serialize as ser
from cranksynth.study.sections.common import (
    StudyRun,
)


def section_mms(run: StudyRun) -> None:
    """The multiple-scales predictions of chapter 4 beside the numerics (the single-mode
    equation only: another model gets a note saying so)."""
    from cranksynth.rod import mms

    design = run.design
    d = {"available": False, "note": "", "special_points": [], "comparison": [], "curves": [],
         "suppressing_S": []}
    run.data["mms"] = d
    if design.variant not in mms.MMS_VARIANTS:
        d["note"] = (f"the multiple-scales analysis of chapter 4 is that of the single-mode equation (4.21) "
                     f"({' or '.join(mms.MMS_VARIANTS)}); this study's rod is the {design.variant} form "
                     f"with {design.modes} mode{'s' if design.modes > 1 else ''}")
        run.note(f"The multiple-scales comparison is not in this report: {d['note']}.")
        return
    d["available"] = True
    d["special_points"] = [{**ser.point_data(sp, run.units), "window": list(w)}
                           for sp, w in mms.predicted_windows(design)]
    d["comparison"] = ser.compare_points(run.data["response"]["special_points"], d["special_points"],
                                         run.units)
    curves = [{"label": c.label, "omega": c.omega, "amplitude": c.amplitude, "harmonic": float(c.harmonic),
               "stable": c.stable} for c in mms.frequency_response(design, omega=(run.lo, run.hi))]
    run.objects["mms_curves"] = curves
    d["curves"] = [{"label": c["label"], "omega": ser.floats(c["omega"]),
                    "amplitude": ser.floats(c["amplitude"]), "harmonic": c["harmonic"],
                    "stable": [bool(x) for x in c["stable"]]} for c in curves]
    for order in (2, 3):
        vals = mms.suppressing_mass_ratio(order, mu3=design.mu3, mu4=design.mu4, variant=design.variant)
        d["suppressing_S"].append({"order": order, "S": ser.floats(np.atleast_1d(vals))})
