"""The study's section ``response``: the frequency response over the range (required)."""

from __future__ import annotations

import math

import numpy as np

from cranksynth.errors import ConvergenceError
from cranksynth.study import serialize as ser
from cranksynth.study import verdict as vd
from cranksynth.study.sections.common import (
    StudyRun,
    response_options,
    stress_available,
)


def section_response(run: StudyRun) -> None:
    """The frequency response over the range (required: a failure stops the study)."""
    from cranksynth.core.continuation import frequency_response

    lo, hi, units = run.lo, run.hi, run.units

    def cb(w: float) -> None:
        run.bar.fraction((w - lo) / (hi - lo))

    br = frequency_response(run.design, omega=(lo, hi), options=response_options(run), progress=cb)
    run.objects["branch"] = br
    d = ser.branch_data(br, units)
    d.update({"omega_range": [lo, hi], "rpm_range": [units.rpm(lo), units.rpm(hi)],
              "complete": bool(br.complete)})
    i = int(np.argmax(br.amplitude))
    d["peak"] = {"omega": ser.finite(br.omega[i]), "rpm": units.rpm(br.omega[i]),
                 "amplitude": ser.finite(br.amplitude[i]), "amplitude_mm": units.mm(br.amplitude[i])}
    # the orbit found from rest at each end of the range (as `cranksynth orbit` finds it): a
    # branch can reach an end on another orbit (inside a fold region), and a band or the
    # peak there describes that orbit, not the response the rod starts on
    from cranksynth.study.commands import end_checks

    checks = end_checks(run.design, (lo, hi), units)
    d["end_checks"] = checks
    peak_check = vd.check_at(checks, d["peak"]["omega"])
    if peak_check is not None:
        d["peak"]["end_check"] = peak_check
        d["peak"]["other_orbit"] = bool(peak_check["amplitude"] is None or not math.isclose(
            peak_check["amplitude"], d["peak"]["amplitude"], rel_tol=1e-6))
    # the unstable bands end at the located special points (and a checked range end), not at
    # continuation points
    d["unstable_intervals"] = vd.unstable_bands(br, units, checks)
    d["fold_regions"] = vd.fold_regions(br, units, checks)
    _flag_amplitudes(run, d)
    run.data["response"] = d
    if not d["complete"]:
        raise ConvergenceError(f"the frequency response stopped at Omega={float(br.omega[-1]):.6g} "
                               f"before {hi:g}: {br.stop_detail}")


def _flag_amplitudes(run: StudyRun, d: dict) -> None:
    """Mark special points beyond the validity bound; bending stress at each (SI rod)."""
    br_points = {sp.label: sp for sp in run.objects["branch"].special_points}
    for p in d["special_points"]:
        p["beyond_validity"] = bool(p["amplitude"] is not None and p["amplitude"] > run.validity)
        sp = br_points.get(p["label"])
        if stress_available(run) and sp is not None and sp.orbit is not None:
            from cranksynth.rod.stress import peak_stress

            p["bending_mpa"] = ser.finite(peak_stress(sp.orbit, run.scales).bending / 1e6)
    d["peak"]["beyond_validity"] = bool(d["peak"]["amplitude"] > run.validity)
    d["n_beyond_validity"] = int(np.sum(np.asarray(run.objects["branch"].amplitude) > run.validity))
    w = validity_onset(run.objects["branch"], run.validity)
    d["validity_from"] = None if w is None else {"omega": ser.finite(w), "rpm": run.units.rpm(w)}


def validity_onset(branch, bound: float) -> float | None:
    """The lowest speed at which the branch's amplitude exceeds ``bound`` (linear between the
    two points that straddle it; the point's own speed where the branch starts beyond it),
    None where it never does."""
    w, a = np.asarray(branch.omega, float), np.asarray(branch.amplitude, float)
    out = [float(w[i]) for i in np.flatnonzero(a > bound)
           if i == 0 or a[i - 1] > bound]       # the branch starts (or a joined run restarts) beyond it
    for i in np.flatnonzero((a[:-1] <= bound) & (a[1:] > bound) | (a[:-1] > bound) & (a[1:] <= bound)):
        f = (bound - a[i]) / (a[i + 1] - a[i])
        out.append(float(w[i] + f * (w[i + 1] - w[i])))
    return min(out) if out else None
