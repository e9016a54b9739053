"""The dissertation's equation against the rod a study analyses.

The dissertation's single-mode equation (4.21) as printed (``variant="printed"``) is
12 % off the geometrically exact rod near the primary resonance and moves its folds by
about 2 % in speed (docs/exact.md).  :func:`dissertation_check` puts numbers on that for
a study's own rod: the printed form with the rod's S, xi, mu2, mu3 and mu4
(:func:`printed_form`) against the rod the study analyses, at the operating speed (max |v|,
and in mm and MPa for an SI rod), at each special point of the two responses over the
study's range (paired by :func:`cranksynth.rod.modal.pair_points`) and at the ends of the
principal parametric instability interval, with the differences in per cent (and rpm).

The work is bounded: the study's own response, orbit and interval of the rod are reused;
the printed form adds one frequency response over the study's range, one orbit at the
operating speed and one instability interval (a single-mode model: a fraction of a
second).
"""

from __future__ import annotations

import numpy as np

from cranksynth.errors import ConvergenceError
from cranksynth.rod.modal import pair_points
from cranksynth.rod.params import DESIGN_FIELDS, Design
from cranksynth.rod.units import NoUnits, RodUnits
from cranksynth.study import serialize as ser

#: The variant the section compares against: eq. (4.21) as printed.
PRINTED = "printed"

#: How the page names the rod forms a study can analyse.
MODEL_NAMES = {
    "exact": "the reduced exact rod",
    "galerkin": "the Galerkin rod of eq. (4.14)",
    "consistent": "the consistent form of eq. (4.20)",
    "distributed": "the distributed rod of chapter 2",
    PRINTED: "the dissertation's equation (4.21) as printed",
}


def printed_form(design: Design) -> Design:
    """The dissertation's printed single-mode equation (4.21) with ``design``'s S, xi,
    mu2, mu3 and mu4: one mode, no pin offset, no slider force, no distributed fields
    (it has none of them).

    Parameters
    ----------
    design : Design
        Any rod form.

    Returns
    -------
    Design
        ``variant="printed"``, ``modes=1``.

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth.study.dissertation import printed_form
    >>> printed_form(cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact", modes=3))
    Design(S=0.5, xi=0.01, mu2=0.02, mu3=0.0, mu4=0.0, variant='printed', modes=1)
    """
    return Design(**{k: getattr(design, k) for k in DESIGN_FIELDS}, variant=PRINTED, modes=1)


def left_out(design: Design) -> list[str]:
    """What of ``design`` the printed form does not model, one phrase each (empty for a rod
    the printed form describes whole)."""
    out = []
    if design.offset:
        out.append(f"the piston-pin offset (e/L = {design.offset:g})")
    if design.slider_force is not None:
        out.append("the slider (gas or process) force")
    if design.distributed:
        out.append(f"the axial field, shear flexibility and rotary inertia of the distributed rod "
                   f"(eta = {design.eta:g}, alpha2 = {design.alpha2:g})")
    if design.modes > 1:
        out.append(f"the rod's modes 2 to {design.modes}")
    return out


def _stress(orb, scales: RodUnits | None, validity: float) -> dict | None:
    """Peak bending and combined stress [MPa] of an orbit (None without scales; the combined
    one None for a model without an axial force, whose "combined" stress would be the
    bending stress alone)."""
    from cranksynth.rod.stress import peak_stress

    if scales is None:
        return None
    st = peak_stress(orb, scales, validity=validity)
    axial = st.axial_tension is not None
    return {"bending_mpa": ser.finite(st.bending / 1e6), "axial": axial,
            "combined_mpa": ser.finite(st.combined / 1e6) if axial else None}


def _orbit_side(orb, units: RodUnits | NoUnits, scales: RodUnits | None, validity: float) -> dict:
    """An orbit's row: max |v| (and mm), first harmonic, stability, stresses (with ``scales``)."""
    return {"amplitude": ser.finite(orb.amplitude), "amplitude_mm": units.mm(orb.amplitude),
            "harmonic_1": ser.finite(orb.harmonic(1)), "stable": bool(orb.stable),
            "spectral_radius": ser.finite(float(np.abs(orb.multipliers).max())),
            "beyond_validity": bool(orb.amplitude > validity), "stress": _stress(orb, scales, validity)}


def _percent(ours: float | None, theirs: float | None) -> float | None:
    """100 (theirs - ours) / ours: the printed form's value against the rod's, in %."""
    if ours is None or theirs is None or ours == 0.0:
        return None
    return ser.finite(100.0 * (theirs - ours) / ours)


def _speed_difference(ours: float | None, theirs: float | None, units: RodUnits | NoUnits) -> dict:
    """The printed form's speed against the rod's: in Omega, in % and in rpm (SI rod)."""
    if ours is None or theirs is None:
        return {"omega": None, "percent": None, "rpm": None}
    return {"omega": ser.finite(theirs - ours), "percent": _percent(ours, theirs),
            "rpm": units.rpm_width(theirs - ours)}


def _point_side(sp, units: RodUnits | NoUnits, validity: float) -> dict:
    return {"label": sp.label, "omega": ser.finite(sp.omega), "rpm": units.rpm(sp.omega),
            "amplitude": ser.finite(sp.amplitude), "amplitude_mm": units.mm(sp.amplitude),
            # nan > validity is False: an unknown amplitude is not flagged
            "beyond_validity": bool(sp.amplitude > validity)}


def _points(rod_points: list, printed_points: list, units: RodUnits | NoUnits,
            validity: float) -> tuple[list, list]:
    """Rows pairing each special point of the rod with the printed form's, and the printed
    form's points no rod point pairs with."""
    pairs = pair_points(rod_points, printed_points)
    rows = []
    for sp, q in zip(rod_points, pairs, strict=True):
        rows.append({"kind": sp.kind, "rod": _point_side(sp, units, validity),
                     "printed": None if q is None else _point_side(q, units, validity),
                     "difference": _speed_difference(sp.omega, None if q is None else q.omega, units),
                     "amplitude_percent": None if q is None else _percent(sp.amplitude, q.amplitude)})
    paired = {id(q) for q in pairs if q is not None}
    only = [{"kind": q.kind, **_point_side(q, units, validity)}
            for q in printed_points if id(q) not in paired]
    return rows, only


def _interval(rod_iv, printed_iv, units: RodUnits | NoUnits) -> dict:
    """Both instability intervals and the printed form's ends and width against the rod's."""
    def omega(sp):
        return None if sp is None else float(sp.omega)

    diff = {end: _speed_difference(omega(getattr(rod_iv, end)), omega(getattr(printed_iv, end)), units)
            for end in ("pd1", "pd2")}
    w0, w1 = ser.finite(rod_iv.width), ser.finite(printed_iv.width)
    both = rod_iv.complete and printed_iv.complete
    diff["width"] = {"omega": ser.finite(w1 - w0) if both else None,
                     "percent": _percent(w0, w1) if both else None,
                     "rpm": units.rpm_width(w1 - w0) if both else None}
    return {"rod": ser.instability_data(rod_iv, units), "printed": ser.instability_data(printed_iv, units),
            "difference": diff}


def dissertation_check(design: Design, scales: RodUnits | None, units: RodUnits | NoUnits, omega: float,
                       band: tuple[float, float], branch, orbit=None, interval=None, near: float = 2.0,
                       options=None, validity: float = 0.02, stresses: bool = False) -> tuple[dict, object]:
    """The dissertation's printed equation (4.21) against ``design``.

    Parameters
    ----------
    design : Design
        The rod the study analyses (any form).
    scales : RodUnits or None
        Its SI scales (rpm, mm, MPa); None for a dimensionless rod.
    units : RodUnits or NoUnits
    omega : float
        The operating speed (frequency ratio, > 0).
    band : (float, float)
        The study's speed range in Omega: the printed form's response covers the same.
    branch : Branch
        The study's frequency response of ``design`` over ``band`` (reused: its special
        points are compared).
    orbit : PeriodicOrbit, optional
        ``design``'s orbit at ``omega`` (computed if not given).
    interval : InstabilityInterval, optional
        ``design``'s principal parametric instability interval (the study's; None: no
        interval is compared, the printed form's is not computed).
    near : float
        The speed ``interval`` was searched from; the printed form's is searched from the same.
    options : ContinuationOptions, optional
        The options of the study's response (the printed form's uses the same).
    validity : float
        The deflection bound max |v| / L beyond which amplitudes are flagged.
    stresses : bool
        Whether to give the stresses at the operating speed (the study's: an SI rod with its
        section, a model with a deflected shape; the printed form has one).

    Returns
    -------
    data : dict
        JSON-ready: ``available`` (False with ``same`` True and a ``note`` when ``design``
        is itself the printed form), ``rod`` and ``printed`` (variant, modes, the name the
        page uses), ``left_out`` (what of the rod the printed form does not model),
        ``operating`` (``rod``, ``printed``: max |v|, mm, stability, stresses in MPa;
        ``difference``: max |v| and stresses in %), ``special_points`` (one row per point of
        the rod's response: ``rod``, ``printed`` or None, the printed point's ``difference``
        in Omega, % and rpm), ``printed_only`` (the printed form's points no rod point pairs
        with), ``instability`` (both intervals, ``difference`` of PD1, PD2 and the width;
        None without ``interval``), ``response`` (the printed form's branch, both peaks).
    printed_branch : Branch or None
        The printed form's frequency response (None when ``design`` is the printed form).

    Raises
    ------
    ConvergenceError
        The printed form's response stopped before the end of ``band``, or one of its orbits
        or its interval failed.

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth.rod.units import NO_UNITS
    >>> from cranksynth.study.dissertation import dissertation_check
    >>> rod = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact")
    >>> br = cs.frequency_response(rod, omega=(1.6, 2.6))
    >>> data, _ = dissertation_check(rod, None, NO_UNITS, 2.1, (1.6, 2.6), br,
    ...                              interval=cs.instability_width(rod, near=2.0))
    >>> [row["printed"]["label"] for row in data["special_points"]]
    ['PD1', 'PD2']
    >>> round(data["special_points"][0]["printed"]["omega"], 6)     # Table 6.1 case 5
    1.829737
    """
    from cranksynth.core.collocation import periodic_orbit
    from cranksynth.core.continuation import frequency_response, instability_width

    rod_name = MODEL_NAMES.get(design.variant, design.variant)
    if design.variant == PRINTED:
        return {"available": False, "same": True,
                "note": "this report's rod is the dissertation's equation (4.21) as printed, so there "
                        "is nothing to compare"}, None
    printed = printed_form(design)
    lo, hi = (float(w) for w in band)
    bp = frequency_response(printed, omega=(lo, hi), options=options)
    if not bp.complete:
        raise ConvergenceError(f"the printed equation's frequency response stopped at "
                               f"Omega={float(bp.omega[-1]):.6g} before {hi:g}: {bp.stop_detail}")
    orb = orbit if orbit is not None else periodic_orbit(design, omega)
    orb_p = periodic_orbit(printed, omega)
    with_stress = scales if stresses else None
    rod_op, pr_op = (_orbit_side(o, units, with_stress, validity) for o in (orb, orb_p))
    diff = {"amplitude_percent": _percent(rod_op["amplitude"], pr_op["amplitude"]),
            "amplitude_mm": (ser.finite(pr_op["amplitude_mm"] - rod_op["amplitude_mm"])
                             if units.si else None)}
    have = rod_op["stress"] is not None and pr_op["stress"] is not None
    for k in ("bending", "combined"):
        diff[f"{k}_percent"] = (_percent(rod_op["stress"][f"{k}_mpa"], pr_op["stress"][f"{k}_mpa"])
                                if have else None)
    rows, only = _points(list(branch.special_points), list(bp.special_points), units, validity)
    iv = None
    if interval is not None:
        iv = _interval(interval, instability_width(printed, near=near), units)

    def peak(br) -> dict:
        i = int(np.argmax(br.amplitude))
        return {"omega": ser.finite(br.omega[i]), "rpm": units.rpm(br.omega[i]),
                "amplitude": ser.finite(br.amplitude[i]), "amplitude_mm": units.mm(br.amplitude[i]),
                "beyond_validity": bool(br.amplitude[i] > validity)}

    pk, pk_p = peak(branch), peak(bp)
    data = {"available": True, "same": False,
            "rod": {"variant": design.variant, "modes": int(design.modes), "name": rod_name},
            "printed": {"variant": PRINTED, "modes": 1, "name": MODEL_NAMES[PRINTED],
                        "design": {k: ser.finite(getattr(printed, k)) for k in DESIGN_FIELDS}},
            "left_out": left_out(design),
            "operating": {"omega": ser.finite(omega), "rpm": units.rpm(omega), "rod": rod_op,
                          "printed": pr_op, "difference": diff},
            "special_points": rows, "printed_only": only, "instability": iv,
            "response": {"omega_range": [ser.finite(lo), ser.finite(hi)],
                         "rpm_range": [units.rpm(lo), units.rpm(hi)], "printed": ser.branch_data(bp, units),
                         "peak": {"rod": pk, "printed": pk_p,
                                  "amplitude_percent": _percent(pk["amplitude"], pk_p["amplitude"])}}}
    return data, bp
