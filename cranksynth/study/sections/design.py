"""The study's section ``design``: the design analysed, in both unit systems."""

from __future__ import annotations

import math

from cranksynth.study import serialize as ser
from cranksynth.study import verdict as vd
from cranksynth.study.sections.common import (
    StudyRun,
    si_data,
    si_rod,
)
from cranksynth.study.spec import describe_design, describe_rod, rod_title


def section_design(run: StudyRun) -> None:
    """The design analysed, in both unit systems, with its plausibility as hardware."""
    design, scales, units = run.design, run.scales, run.units
    rod = si_rod(run, design)
    # the exact rod's offset is part of its model, not of its parameter vector (design.fields)
    shown = design.fields + (("offset",) if design.variant == "exact" and design.offset else ())
    dd = {"dimensionless": {k: ser.finite(getattr(design, k)) for k in shown},
          "variant": design.variant, "si": si_data(rod), "scales": None, "subject": run.subject,
          "hardware": vd.hardware_flags(rod, design), "validity": run.validity}
    if scales is not None:
        dd["scales"] = {"omega_1t": ser.finite(scales.omega_1t),
                        "f_1t_hz": ser.finite(scales.omega_1t / (2 * math.pi)),
                        "rpm_at_omega_1": units.rpm(1.0), "length": ser.finite(scales.length),
                        "time": ser.finite(scales.time), "euler_load": ser.finite(scales.euler_load),
                        "validity_mm": ser.finite(1e3 * run.validity * scales.length)}
    run.data["design"] = dd
    # the page speaks about this rod, from its own numbers
    generated = describe_rod(rod) if rod is not None else describe_design(design)
    if design.slider_force is not None and scales is not None:
        f = design.slider_force
        peak, angle = f.largest()
        cycle = "the revolution" if f.revolutions == 1 else "the two revolutions of a four-stroke cycle"
        generated += (f" A slider (gas or process) force acts on the piston: a table of "
                      f"{len(f.force)} points over {cycle}, at most "
                      f"{peak * scales.force:.4g} N at a crank angle of "
                      f"{angle % (360.0 * f.revolutions):.1f} deg.")
    if run.subject == "optimum":
        generated = "The optimized design of the problem below. " + generated
    if run.data["description"] and "user_description" not in run.data:
        run.data["user_description"] = run.data["description"]
    run.data["description"] = generated
    if not run.data["title"]:
        run.data["title"] = rod_title(run.spec["rod"]) if scales is not None else (
            f"Design S = {design.S:.4g}, xi = {design.xi:.4g}, mu2 = {design.mu2:.4g}")
