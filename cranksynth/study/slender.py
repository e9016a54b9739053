"""When the single-mode model is enough: the distributed rod against the simple one.

The chapter-2 distributed rod (``Design(..., eta=...)``) adds to the single-mode
equations the rod's shear flexibility and rotary inertia (which lower the
flexural frequencies, most for a stubby rod, large eta, or a soft shear
modulus, large alpha2), its axial inertia, and the bearing friction moments as
damping of every flexural mode (docs/distributed.md section 6).  This module
puts numbers on that for a study:

* :func:`distributed_check` -- a study of the distributed rod: its transverse
  and axial natural frequencies against the Euler-Bernoulli rod's, its
  response at the operating speed against the single-mode ("galerkin") and
  an N-mode Galerkin rod, and each special point the study's response located
  against the same points of those two over the same speed band;
* :func:`slenderness_check` -- a study of a single-mode rod in SI units: the
  rod's eta and alpha2, the first Timoshenko frequency (closed form,
  docs/distributed.md section 4.1) and the lowest axial frequency (4.2), and
  the damping the bearing friction would add; closed forms only, so it costs
  nothing.

Both return a JSON-ready dict with ``enough`` (whether the simple model is
enough by the stated criterion, :data:`THRESHOLDS`: True or False where every
part of it was checked, None where the parts checked pass and others were not
checked), ``reasons`` (what changes the answer, from the rod's own numbers),
``checked`` and ``unchecked`` (the parts of the criterion, :data:`CRITERIA`).
The closed forms check the frequency and the bearing damping only: the folds
and period doublings move by more than the frequency does (the default rod's
first frequency moves by -0.011 % while its distributed rod puts LP2 1.5 %
below the printed equation's), so a single-mode study's check never says the
simple model is enough.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from cranksynth.rod.modal import pair_points
from cranksynth.rod.params import DESIGN_FIELDS, Design, distributed_section
from cranksynth.rod.units import NoUnits, RodUnits
from cranksynth.study import serialize as ser

#: The criterion: the simple model is enough when the response at the operating speed
#: changes by at most ``amplitude`` (relative, with the same stability), the first
#: flexural frequency and every located special point by at most ``speed`` (relative,
#: in Omega), and the bearing friction adds at most ``damping`` to the first mode's
#: damping (relative to the internal damping mu2).
THRESHOLDS = {"amplitude": 0.05, "speed": 0.01, "damping": 0.05}

#: The parts of the criterion: the response at the operating speed, the first flexural
#: frequency, the located special points and the bearing friction's damping.
CRITERIA = ("response", "frequency", "special points", "damping")


def axial_frequency(S: float, eta: float) -> float:
    """The lowest axial frequency of the bar with the end mass S (units of omega_1t):
    beta / (pi^2 eta) with beta tan(beta) = 1/S (beta = pi/2 at S = 0; docs/distributed.md 4.2)."""
    if S == 0.0:
        beta = math.pi / 2
    else:
        beta = brentq(lambda b: b * math.tan(b) - 1.0 / S, 1e-12, math.pi / 2 - 1e-12, xtol=1e-15)
    return beta / (math.pi**2 * eta)


def _bearing(design: Design) -> dict:
    """The first mode's damping in the distributed rod, mu2 + 4 mu3/pi^2, against the single-mode
    equations' mu2 (where the bearing friction enters only through O(xi) terms)."""
    from cranksynth.rod.mms.distributed import modal_damping

    extra = 4.0 * design.mu3 / math.pi**2
    share = extra / design.mu2 if design.mu2 > 0 else (math.inf if extra > 0 else 0.0)
    return {"mu2": ser.finite(design.mu2), "mu3": ser.finite(design.mu3),
            "decay_distributed": ser.finite(modal_damping(design.mu2, design.mu3)),
            "decay_single_mode": ser.finite(design.mu2), "bearing_share": ser.finite(share),
            "bearing_share_infinite": bool(math.isinf(share))}


def _causes(eta: float, alpha2: float, alpha3: float) -> str:
    """Which of slenderness and shear flexibility lowers the frequency, in words."""
    shear = alpha2 / (alpha2 + alpha3)
    return (f"eta = sqrt(I/A)/L = {eta:.3g} (L/h = {1 / (eta * math.sqrt(12.0)):.3g} for a rectangle), "
            f"alpha2 = E/(k' G) = {alpha2:.3g}, alpha3 = {alpha3:.3g}; shear flexibility makes "
            f"{100 * shear:.0f} % of the shift, rotary inertia the rest"
            + (" (a soft shear modulus)" if alpha2 > 6.0 else ""))


def _reasons_frequency(freq: dict, thr: float, eta: float, alpha2: float, alpha3: float) -> list[str]:
    ch = freq["relative_change"]
    if ch is None or abs(ch) <= thr:
        return []
    return [f"the first flexural frequency is {100 * abs(ch):.2g} % {'below' if ch < 0 else 'above'} the "
            f"Euler-Bernoulli rod's (beyond {100 * thr:g} %): {_causes(eta, alpha2, alpha3)}"]


def _reasons_bearing(b: dict, thr: float) -> list[str]:
    if b["bearing_share_infinite"] or (b["bearing_share"] or 0.0) > thr:
        share = ("all of it: mu2 = 0" if b["bearing_share_infinite"]
                 else f"{100 * b['bearing_share']:.3g} % of mu2")
        return [f"the bearing friction (mu3 = {b['mu3']:.3g}) damps the first mode by 4 mu3/pi^2 = "
                f"{4 * b['mu3'] / math.pi**2:.3g} ({share}, beyond {100 * thr:g} %), which the single-mode "
                "equations leave out: resonance peaks and instability widths change"]
    return []


def slenderness_check(design: Design, scales: RodUnits, rod: dict) -> dict:
    """The closed-form check of a single-mode study of an SI rod (see the module docstring).

    The rod's shear modulus is not part of a single-mode rod: nu = 0.3 and a rectangular
    section (k' = 0.85) are assumed unless the rod gives G, nu or shear_coefficient
    (which it may only with the distributed model), and the text says so.
    """
    from cranksynth.rod.mms.distributed import timoshenko_frequency

    sec = distributed_section(rod["E"], rod["I"], rod["rho"])
    eta = math.sqrt(rod["I"] / rod["A"]) / rod["L"]
    alpha2 = rod["E"] / (sec["shear_coefficient"] * sec["G"])
    alpha3 = 1.0
    w1 = timoshenko_frequency(1, eta, alpha2, alpha3)
    wa = axial_frequency(design.S, eta)
    hz = scales.omega_1t / (2.0 * math.pi)
    freq = {"mode": 1, "kind": "transverse", "omega": ser.finite(w1), "euler_bernoulli": 1.0,
            "relative_change": ser.finite(w1 - 1.0), "hz": ser.finite(w1 * hz)}
    axial = {"mode": 1, "kind": "axial", "omega": ser.finite(wa), "hz": ser.finite(wa * hz)}
    bearing = _bearing(design)
    reasons = (_reasons_frequency(freq, THRESHOLDS["speed"], eta, alpha2, alpha3)
               + _reasons_bearing(bearing, THRESHOLDS["damping"]))
    assumed = {"nu": 0.3, "shear_coefficient": ser.finite(sec["shear_coefficient"]),
               "G": ser.finite(sec["G"])}
    checked = ["frequency", "damping"]
    return {"available": True, "kind": "single-mode", "variant": design.variant, "modes": int(design.modes),
            "eta": ser.finite(eta), "alpha2": ser.finite(alpha2),
            "alpha3": alpha3, "assumed": assumed,
            "frequencies": [freq, axial], "bearing": bearing, "thresholds": dict(THRESHOLDS),
            # the closed forms cannot say "enough": the response and the special points are unchecked
            "enough": False if reasons else None, "reasons": reasons, "checked": checked,
            "unchecked": [c for c in CRITERIA if c not in checked]}


def _orbit_row(name: str, modes: int, orb, units: RodUnits | NoUnits) -> dict:
    return {"model": name, "modes": modes, "amplitude": ser.finite(orb.amplitude),
            "amplitude_mm": units.mm(orb.amplitude),
            "harmonic_1": ser.finite(orb.harmonic(1)), "stable": bool(orb.stable),
            "spectral_radius": ser.finite(float(np.abs(orb.multipliers).max()))}


def simple_models(design: Design) -> list[tuple[str, Design]]:
    """The single-mode ("galerkin", N = 1; key "single") rod and the N-mode Galerkin rod with
    N = modes + 1 (at least 2; key "nmode") of a distributed design's S, xi and damping."""
    base = {k: getattr(design, k) for k in DESIGN_FIELDS}
    n = max(2, design.modes + 1)
    return [("single", Design(**base, variant="galerkin")),
            ("nmode", Design(**base, variant="galerkin", modes=n))]


def distributed_check(design: Design, scales: RodUnits | None, units: RodUnits | NoUnits, omega: float,
                      band: tuple[float, float], branch=None, orbit=None) -> dict:
    """The distributed rod of a study against the single-mode and N-mode Galerkin rods.

    Parameters
    ----------
    design : Design
        The distributed rod (``design.distributed``).
    scales : RodUnits or None
    units : RodUnits or NoUnits
    omega : float
        The operating speed (frequency ratio).
    band : (float, float)
        The speed band of the study's response (the Galerkin rods are continued over it).
    branch : Branch, optional
        The study's frequency response of the distributed rod (its special points are
        compared); None: no special points.
    orbit : PeriodicOrbit, optional
        The distributed rod's orbit at ``omega`` (computed if not given).

    Returns
    -------
    dict
        ``frequencies`` (transverse and axial, with the Euler-Bernoulli n^2 and Hz for an
        SI rod), ``operating`` (one row per model, the relative change of each simple model),
        ``special_points`` (Omega of each point per model, relative change), ``bearing``,
        ``enough``, ``reasons``.
    """
    hz = None if scales is None else scales.omega_1t / (2.0 * math.pi)
    freqs = _frequency_rows(design, hz)
    others = simple_models(design)
    rows = _operating_rows(design, omega, orbit, others, units)
    points = [] if branch is None else _point_rows(branch, others, band, units)
    bearing = _bearing(design)
    thr = THRESHOLDS
    first = next(f for f in freqs if f["kind"] == "transverse")
    reasons = _reasons_frequency(first, thr["speed"], design.eta, design.alpha2, design.alpha3)
    reasons += _reasons_operating(rows, thr["amplitude"])
    reasons += _reasons_points(points, thr["speed"])
    reasons += _reasons_bearing(bearing, thr["damping"])
    reasons += _reasons_machine(design)
    unchecked = [] if branch is not None else ["special points"]
    return {"available": True, "kind": "distributed", "eta": ser.finite(design.eta),
            "alpha2": ser.finite(design.alpha2), "alpha3": ser.finite(design.alpha3),
            "modes": int(design.modes), "frequencies": freqs,
            "operating": {"omega": ser.finite(omega), "rpm": units.rpm(omega), "models": rows},
            "special_points": points, "band": [ser.finite(band[0]), ser.finite(band[1])],
            "compared_models": [{"key": name, "modes": d.modes} for name, d in others], "bearing": bearing,
            "thresholds": dict(thr), "enough": False if reasons else (True if not unchecked else None),
            "reasons": reasons, "checked": [c for c in CRITERIA if c not in unchecked],
            "unchecked": unchecked}


def _frequency_rows(design: Design, hz: float | None) -> list[dict]:
    """The distributed rod's transverse and axial natural frequencies, the transverse ones
    beside Euler-Bernoulli's j^2 (in Hz too when ``hz``, the Hz of Omega = 1, is known)."""
    from cranksynth.rod.modal import natural_frequencies

    freqs = []
    # the unloaded rod's: the table compares its slenderness corrections with Euler-Bernoulli's
    # j^2 (a slider force's preload would lower them as well, docs/slider-force.md section 6)
    bare = design if design.slider_force is None else design.replace(slider_force=None)
    for kind in ("transverse", "axial"):
        for j, w in enumerate(natural_frequencies(bare, kind=kind), start=1):
            row = {"mode": j, "kind": kind, "omega": ser.finite(w),
                   "hz": None if hz is None else ser.finite(w * hz)}
            if kind == "transverse":
                row.update(euler_bernoulli=float(j * j), relative_change=ser.finite(w / j**2 - 1.0))
            freqs.append(row)
    return freqs


def _operating_rows(design: Design, omega: float, orbit, others: list,
                    units: RodUnits | NoUnits) -> list[dict]:
    """One row per model at the operating speed, the distributed rod's first; each simple
    model's with its amplitude's relative change."""
    from cranksynth.core.collocation import periodic_orbit

    orb = orbit if orbit is not None else periodic_orbit(design, omega)
    rows = [_orbit_row("distributed", design.modes, orb, units)]
    for name, d in others:
        rows.append(_orbit_row(name, d.modes, periodic_orbit(d, omega), units))
    a0 = rows[0]["amplitude"]
    for r in rows[1:]:
        r["relative_change"] = ser.finite((r["amplitude"] - a0) / a0) if a0 else None
    return rows


def _point_rows(branch, others: list, band: tuple[float, float], units: RodUnits | NoUnits) -> list[dict]:
    """Each special point of the distributed rod's branch with the paired point of each simple
    model's frequency response over ``band`` and its relative change (None: no pair)."""
    from cranksynth.core.continuation import frequency_response

    points = []
    ours = list(branch.special_points)
    simple = {name: pair_points(ours, frequency_response(d, omega=band).special_points)
              for name, d in others}
    for k, sp in enumerate(ours):
        row = {"label": sp.label, "kind": sp.kind, "omega": {"distributed": ser.finite(sp.omega)},
               "rpm": units.rpm(sp.omega), "relative_change": {}}
        for name, pairs in simple.items():
            w = None if pairs[k] is None else float(pairs[k].omega)
            row["omega"][name] = ser.finite(w)
            row["relative_change"][name] = None if w is None else ser.finite((w - sp.omega) / sp.omega)
        points.append(row)
    return points


def _reasons_operating(rows: list[dict], threshold: float) -> list[str]:
    """The single-mode response at the operating speed changed beyond ``threshold`` or of
    another stability than the distributed rod's."""
    single = rows[1]
    change, same = single["relative_change"], single["stable"] == rows[0]["stable"]
    if change is None or abs(change) > threshold or not same:
        what = (f"changes by {100 * change:+.3g} %" if change is not None and same else
                f"is {'stable' if single['stable'] else 'unstable'} where the distributed rod's is not")
        return [f"the single-mode response at the operating speed {what} against the distributed "
                f"rod's (beyond {100 * threshold:g} % or a change of stability)"]
    return []


def _reasons_points(points: list[dict], threshold: float) -> list[str]:
    """The distributed rod's special points the single-mode rod misses or moves beyond
    ``threshold``."""
    reasons = []
    for p in points:
        ch = p["relative_change"].get("single")
        if ch is None:
            reasons.append(f"the single-mode rod has no {p['kind']} near the distributed rod's {p['label']} "
                           f"at Omega {p['omega']['distributed']:.6g}")
        elif abs(ch) > threshold:
            reasons.append(f"the single-mode rod puts {p['label']} {100 * ch:+.3g} % off the distributed "
                           f"rod's Omega {p['omega']['distributed']:.6g} (beyond {100 * threshold:g} %)")
    return reasons


def _reasons_machine(design: Design) -> list[str]:
    """The pin offset and the slider force, which only the distributed rod models."""
    reasons = []
    # the single-mode and Galerkin rods have neither: whatever the numbers, they do not model this machine
    if design.offset:
        reasons.append(f"the rod has a pin offset (e/L = {design.offset:g}), which only the distributed "
                       "rod models")
    if design.slider_force is not None:
        reasons.append("the rod carries a slider force, which only the distributed rod models")
    return reasons
