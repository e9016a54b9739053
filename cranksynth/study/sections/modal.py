"""The study's section ``modal``: natural frequencies, the Campbell diagram, modal convergence."""

from __future__ import annotations

import numpy as np

from cranksynth.rod.modal import max_modes, with_modes
from cranksynth.study import serialize as ser
from cranksynth.study.sections.common import (
    FAR_SECTIONS,
    StudyRun,
    far_above,
    operating_omega,
    response_options,
)


def section_modal(run: StudyRun) -> None:
    """Natural frequencies, the Campbell diagram over the range and the modal convergence
    (the study's modes against one more), with the crossings of modes the model leaves out."""
    from cranksynth.study.commands import modal_result

    m_cfg = run.spec["modal"]
    n = int(run.design.modes)
    dist = run.design.distributed
    top = max_modes(run.design)
    # the distributed rod's check against the Galerkin rods is its own section
    conv = (n, n + 1) if m_cfg.get("convergence", True) and n < top and not dist else None
    # a centred study far below the parametric resonance compares no instability widths
    near = None if far_above(run, FAR_SECTIONS["instability"]) else run.near
    cb, mc, data = modal_result(run.design, run.scales, (run.lo, run.hi), orders=tuple(m_cfg["orders"]),
                                samples=int(m_cfg.get("samples", 60)), convergence=conv, near=near,
                                known=_known_response(run, near) if conv else None)
    run.objects["campbell"] = cb
    run.objects["modal_convergence"] = mc
    data.pop("command")
    data.pop("design")
    data["variant"] = run.design.variant
    w = operating_omega(run)
    data["operating_omega"] = ser.finite(w)
    data["near_operating"] = [
        {**c, "margin_percent": ser.finite(100.0 * (w - c["omega"]) / c["omega"])}
        for c in data["crossings"] if not c["modelled"] and abs(w - c["omega"]) <= 0.1 * c["omega"]]
    if n < top and not dist:
        data["operating_check"] = _operating_check(run, w, n + 1)
    run.data["modal"] = data


def _known_response(run: StudyRun, near: float | None) -> dict | None:
    """The study's own response and instability interval for the modal check's first N (the
    same computations it would repeat: the default options over the study's range), or None
    when the study's differ (a centred study's step limit) or a section did not give them."""
    br, iv = run.objects.get("branch"), run.objects.get("instability")
    n = int(run.design.modes)
    # a dissertation's form is checked on the Galerkin rods, not on its own model
    if response_options(run) is not None or br is None or with_modes(run.design, n) != run.design or (
            near is not None and (iv is None or iv.near != near)):
        return None
    return {n: (br, iv if near is not None else None)}


#: Relative change of the operating response with one more mode beyond which the
#: verdict cautions that the study's model is not converged there.
MODAL_CHANGE_CAUTION = 0.05


def _operating_check(run: StudyRun, w: float, modes: int) -> dict:
    """The response at the operating speed with ``modes`` modes beside the study's (the exact
    rod's own, the Galerkin rod's for the dissertation's forms: :func:`~cranksynth.rod.modal.with_modes`)."""
    from cranksynth.core.collocation import periodic_orbit

    base = run.objects.get("operating_orbit") or periodic_orbit(run.design, w)
    more = periodic_orbit(with_modes(run.design, modes), w)
    a0, a1 = base.span_amplitude, more.span_amplitude
    change = (a1 - a0) / a0 if a0 > 0 else None
    return {"modes": modes, "omega": ser.finite(w), "amplitude": ser.finite(a0),
            "amplitude_more": ser.finite(a1), "amplitude_mm": run.units.mm(a0),
            "amplitude_more_mm": run.units.mm(a1), "relative_change": ser.finite(change),
            "stable": bool(base.stable), "stable_more": bool(more.stable),
            "spectral_radius_more": ser.finite(float(np.abs(more.multipliers).max())),
            "converged": bool(change is not None and abs(change) <= MODAL_CHANGE_CAUTION
                              and base.stable == more.stable),
            "threshold": MODAL_CHANGE_CAUTION}
