"""The study's section ``comparison``: a design problem's start beside its optimum."""

from __future__ import annotations

import numpy as np

from cranksynth.study import serialize as ser
from cranksynth.study import verdict as vd
from cranksynth.study.sections.common import (
    StudyRun,
    operating_omega,
    si_data,
    si_rod,
)


def section_comparison(run: StudyRun) -> None:
    """The start design beside the optimum over the same speed band: response, special
    points, the response and stresses at the operating speed."""
    from cranksynth.core.collocation import periodic_orbit
    from cranksynth.core.continuation import frequency_response

    w = operating_omega(run)
    sides = {}
    for name, design in (("start", run.start), ("optimum", run.design)):
        br = (run.objects.get("branch") if name == "optimum"
              else frequency_response(design, omega=(run.lo, run.hi)))
        if name == "start":
            run.objects["response_start"] = br
        orb = run.objects.get("operating_orbit") if name == "optimum" else periodic_orbit(design, w)
        side = {"design": {k: ser.finite(getattr(design, k)) for k in design.fields},
                "si": si_data(si_rod(run, design)), "peak_amplitude": ser.finite(np.max(br.amplitude)),
                "peak_amplitude_mm": run.units.mm(np.max(br.amplitude)),
                "max_spectral_radius": ser.finite(np.abs(br.multipliers).max()),
                "complete": bool(br.complete),
                "special_points": [ser.point_data(sp, run.units) for sp in br.special_points],
                "unstable_intervals": vd.unstable_bands(br, run.units),
                "operating": ser.orbit_data(orb, run.units, 3)}
        if run.scales is not None and run.scales.has_section:
            from cranksynth.rod.stress import peak_stress

            side["operating"]["stress"] = ser.stress_data(peak_stress(orb, run.scales, validity=run.validity))
        sides[name] = side
    run.data["comparison"] = {"omega_range": [run.lo, run.hi], "rpm_range": [run.units.rpm(run.lo),
                              run.units.rpm(run.hi)], **sides}
