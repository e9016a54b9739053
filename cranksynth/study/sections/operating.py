"""The study's section ``operating``: the periodic response at the operating speed."""

from __future__ import annotations

from cranksynth.rod.params import Design
from cranksynth.rod.stress import StressResult, static_buckling_load
from cranksynth.rod.units import RodUnits
from cranksynth.study import serialize as ser
from cranksynth.study.sections.common import (
    StudyRun,
    given_operating,
    operating_omega,
    stress_available,
    validity_onset_text,
)
from cranksynth.study.spec import DEFAULT_STUDY


def no_operating_note(run: StudyRun, w: float) -> str:
    """The one line of a study that gives no operating speed: which range it studies and why,
    in rpm for an SI rod, and that the verdict is at the range's middle ``w`` (Omega)."""
    u = run.units

    def at(x: float) -> str:
        return f"{u.rpm(x):.0f} rpm (Omega {x:.4g})" if u.si else f"Omega {x:.4g}"

    lo, hi = run.lo, run.hi
    default = [lo, hi] == list(DEFAULT_STUDY["response"]["omega"])
    why = ("the range the study gives (response.omega)" if not default else
           "the default range in units of the rod's first flexural frequency, from below its "
           "superharmonic resonance of order 3 to above its principal parametric resonance")
    return (f"No operating speed was given (no [operating] table): the study covers {at(lo)} to {at(hi)}, "
            f"{why}; the operating-speed section and the verdict are at its middle, {at(w)}, not at an "
            "operating speed (give [operating] rpm to centre the study on one).")


def section_operating(run: StudyRun) -> None:
    """The periodic response at the operating speed."""
    from cranksynth.core.collocation import periodic_orbit

    w = operating_omega(run)
    given = given_operating(run.spec, run.scales) is not None
    if not given:
        run.note(no_operating_note(run, w))
    orb = periodic_orbit(run.design, w)
    run.objects["operating_orbit"] = orb
    run.data["operating"] = ser.orbit_data(orb, run.units, int(run.spec["harmonics"]["kmax"]))
    run.data["operating"]["given"] = given
    run.data["operating"]["beyond_validity"] = bool(orb.amplitude > run.validity)
    if orb.amplitude > run.validity:
        at = f"{run.units.rpm(w):.0f} rpm (Omega {w:.4g})" if run.units.si else f"Omega {w:.4g}"
        onset = validity_onset_text(run)
        run.data["operating"]["validity_reason"] = (
            f"The response at the operating speed {at} is beyond the model's validity: max |v|/L = "
            f"{orb.amplitude:.3g} > {run.validity:g}" + (f"; the response exceeds it from {onset} up" if onset
                                                       else ""))
    if stress_available(run):
        from cranksynth.rod.stress import peak_stress

        st = peak_stress(orb, run.scales, validity=run.validity)
        run.objects["operating_stress"] = st
        run.data["operating"]["stress"] = ser.stress_data(st)
        if run.design.slider_force is not None:
            run.data["operating"]["stress"].update(gas_load_data(run.design, run.scales, st))


def gas_load_data(design: Design, scales: RodUnits, st: StressResult) -> dict:
    """The slider force's numbers at the operating speed, in N: the largest gas force and its
    crank angle, the rod's static buckling load under an end force and the buckling ratio of
    the largest compression (gas plus inertia load, from the rod's own axial strain).

    Parameters
    ----------
    design : Design
        A distributed rod with a ``slider_force``.
    scales : RodUnits
        Its SI scales (from :meth:`Design.from_physical`).
    st : StressResult
        :func:`cranksynth.peak_stress` of its orbit at the operating speed.
    """
    peak, angle = design.slider_force.largest()
    load = static_buckling_load(design, scales)
    comp = st.compression_force
    return {"gas_force_max": ser.finite(peak * scales.force),
            # within the table's cycle: 0..720 deg for a four-stroke force
            "gas_force_crank_deg": ser.finite(angle % (360.0 * design.slider_force.revolutions)),
            "buckling_load": ser.finite(load),
            "buckling_ratio": None if comp is None else ser.finite(comp / load)}
