"""The study's section ``tongue``: the PD curve in (Omega, parameter) through the interval's PD."""

from __future__ import annotations

import numpy as np

from cranksynth.rod.params import Design
from cranksynth.study import serialize as ser
from cranksynth.study.sections.common import (
    DISTRIBUTED_PD_WINDOW,
    StudyRun,
    widened,
)
from cranksynth.study.spec import tongue_bounds


def section_tongue(run: StudyRun) -> None:
    """The PD curve in (Omega, parameter) through the interval's first PD (a distributed rod's
    over :func:`distributed_tongue_bounds` with a bounded step count)."""
    from cranksynth.core.continuation import TongueOptions, special_point_curve

    iv = run.objects.get("instability")
    t_cfg = run.spec["tongue"]
    par = t_cfg.get("parameter", "xi")
    if iv is None or (iv.pd1 or iv.pd2) is None:
        from cranksynth.study.commands import no_tongue_reason

        run.data["tongue"] = {"parameter": par, "available": False, "note": no_tongue_reason(iv)}
        return
    # without the study's own ds_max the curve takes TongueOptions' steps: each point is a
    # converged PD point and the tip is located, so a finer spacing only adds points to draw
    ds = float(t_cfg.get("ds_max", TongueOptions.ds_max))
    steps = TongueOptions.max_steps
    if run.design.distributed:
        bounds, om = distributed_tongue_bounds(run.design, par, iv, t_cfg.get("bounds"), t_cfg.get("omega"))
        steps = DISTRIBUTED_TONGUE_STEPS
    else:
        bounds, om = tongue_bounds(run.design, par, run.near, t_cfg.get("bounds"), t_cfg.get("omega"))
    cv = special_point_curve(iv.pd1 or iv.pd2, par, bounds, omega=om,
                             options=TongueOptions(ds_max=ds, ds0=min(TongueOptions.ds0, ds),
                                                   max_steps=steps))
    run.objects["tongue"] = cv
    run.data["tongue"] = ser.tongue_data(cv, run.design, bounds, om, run.units)
    if run.design.distributed:
        # what the bounded curve covered, from its own points (tongue_data has its completeness)
        run.data["tongue"]["bounded"] = {
            "max_steps": steps, "factor": DISTRIBUTED_TONGUE_FACTOR, "window": DISTRIBUTED_PD_WINDOW,
            "covered": ser.floats(cv.covered),
            "omega_covered": ser.floats((np.min(cv.omega), np.max(cv.omega))),
            "given_bounds": bool(t_cfg.get("bounds")), "given_omega": bool(t_cfg.get("omega"))}
        b = run.data["tongue"]["bounded"]
        if run.scales is not None:
            # the same ranges in the rod's units: crank speed, and xi as the crank radius
            b["omega_bounds_rpm"] = [run.units.rpm(w) for w in om]
            b["omega_covered_rpm"] = [run.units.rpm(w) for w in b["omega_covered"]]
            if par == "xi":
                b["covered_mm"] = [ser.finite(1e3 * v * run.scales.length) for v in b["covered"]]
                b["bounds_mm"] = [ser.finite(1e3 * v * run.scales.length) for v in bounds]


#: A distributed rod's tongue is continued from 0 to this multiple of the design's value of the
#: parameter (by default): the part of the curve through the tip and the design's two PDs.
DISTRIBUTED_TONGUE_FACTOR = 1.25


#: Step limit of a distributed rod's tongue in each direction from its PD (the default rod's
#: tongue as distributed is complete well within it; docs/distributed.md 8.4).
DISTRIBUTED_TONGUE_STEPS = 80


def distributed_tongue_bounds(design: Design, parameter: str, iv, bounds=None, omega=None):
    """Bounds of a distributed rod's tongue: the parameter from 0 to
    :data:`DISTRIBUTED_TONGUE_FACTOR` times its value (inside its domain), Omega over the
    located PDs of ``iv`` widened by :data:`DISTRIBUTED_PD_WINDOW` of the interval's
    width on each side; given ``bounds`` / ``omega`` are kept."""
    from cranksynth.core.continuation import domain_bounds

    if not bounds:
        v = float(getattr(design, parameter))
        top = DISTRIBUTED_TONGUE_FACTOR * v if v > 0 else 1.0
        bounds = domain_bounds(design, parameter, (0.0, min(0.99, top) if parameter == "xi" else top))
    if not omega:
        a = float(iv.pd1.omega) if iv.pd1 is not None else float(iv.omega_range[0])
        b = float(iv.pd2.omega) if iv.pd2 is not None else float(iv.omega_range[1])
        omega = widened(a, b)
    return (float(bounds[0]), float(bounds[1])), (float(omega[0]), float(omega[1]))
