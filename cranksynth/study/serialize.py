"""JSON-ready numbers of cranksynth's results, with SI columns where a rod is known.

Each function turns one result (a special point, a branch, an instability
interval, a tongue, a certificate, an optimization, an orbit) into plain
dicts of floats, strings and lists; NaN and infinities become None (JSON
has none).  With the rod's :class:`~cranksynth.RodUnits` (from
``Design.from_physical``), every speed also comes in rpm, every deflection
in mm, every stress in MPa and every mass in g; with
:data:`~cranksynth.rod.units.NO_UNITS` (a dimensionless design), those entries are
None.  The study (:mod:`.runner`), the CLI and the report use these, so a
number means the same thing wherever it is shown.
"""

from __future__ import annotations

import math

import numpy as np

from cranksynth._util.aliases import deprecated_name
from cranksynth._util.data import finite, to_data
from cranksynth.rod.params import DESIGN_FIELDS
from cranksynth.rod.units import NO_UNITS, NoUnits, RodUnits, units_of


def floats(a) -> list:
    """An array as a list of finite floats (None for NaN)."""
    return [finite(v) for v in np.asarray(a, float).ravel()]


def complex_pairs(m) -> list:
    """Complex numbers as ``[re, im]`` pairs."""
    return [[finite(np.real(z)), finite(np.imag(z))] for z in np.asarray(m, complex).ravel()]


def plain(obj):
    """JSON-ready data of ``obj``: :func:`cranksynth._util.data.to_data` (numbers as floats,
    NaN -> None, tuples as lists, enums as their values, dataclasses and objects with
    ``as_dict`` as dicts)."""
    return to_data(obj)


def __getattr__(name: str):
    """``Units``, the deprecated name of :func:`cranksynth.rod.units.units_of` (``Units(scales)``
    gives the rod's :class:`~cranksynth.rod.units.RodUnits`, ``Units(None)`` :data:`NO_UNITS`)."""
    if name == "Units":
        return deprecated_name(__name__, name, "cranksynth.rod.units.units_of", units_of)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def point_data(sp, units: RodUnits | NoUnits, k: int = 1) -> dict:
    """A special point: kind, label ("PD1", "LP1 (2T)"), Omega and rpm, amplitude (and mm),
    location precision, multipliers, source."""
    mult = np.asarray(sp.multipliers, complex)
    return {"kind": sp.kind, "label": sp.label if k == 1 else f"{sp.label} ({k}T)",
            "omega": finite(sp.omega), "rpm": units.rpm(sp.omega), "amplitude": finite(sp.amplitude),
            "amplitude_mm": units.mm(sp.amplitude), "precision": finite(sp.precision),
            "multipliers": complex_pairs(mult), "source": sp.source}


def branch_data(br, units: RodUnits | NoUnits) -> dict:
    """A branch: its points (Omega, amplitude, stability, spectral radius), its runs
    (``segments``: start, stop, why each ended), completeness, special points."""
    rho = np.abs(br.multipliers).max(axis=1) if len(br) else np.zeros(0)
    return {"k": int(br.k), "n_points": len(br), "omega": floats(br.omega), "amplitude": floats(br.amplitude),
            "stable": [bool(s) for s in br.stable], "spectral_radius": floats(rho),
            "omega_min": finite(np.min(br.omega)), "omega_max": finite(np.max(br.omega)),
            "stop_reason": br.stop_detail, "stop": br.stop_reason.value, "complete": bool(br.complete),
            "segments": [s.as_dict() for s in br.segments],
            "steps": int(br.steps), "wall_time": finite(br.wall_time),
            "special_points": [point_data(sp, units, br.k) for sp in br.special_points]}


def instability_data(iv, units: RodUnits | NoUnits | None = None) -> dict:
    """An :class:`~cranksynth.InstabilityInterval`: PD1, PD2, the width (exact, or a lower
    bound with the missing end as a bound), its status."""
    units = units or NO_UNITS
    lo, hi = (float(w) for w in iv.omega_range)
    out = {"near": finite(iv.near), "width": finite(iv.width), "complete": bool(iv.complete),
           "status": iv.status.value, "width_rpm": units.rpm_width(iv.width),
           "pd1": None if iv.pd1 is None else point_data(iv.pd1, units),
           "pd2": None if iv.pd2 is None else point_data(iv.pd2, units),
           "omega_range": floats(iv.omega_range), "rpm_range": [units.rpm(lo), units.rpm(hi)],
           "bounds": []}
    if iv.status.value == "bound":
        # an end lies beyond the search range: say which, and the range end it lies beyond
        if iv.pd1 is None:
            out["bounds"].append({"end": "PD1", "relation": "<", "omega": finite(lo), "rpm": units.rpm(lo)})
        if iv.pd2 is None:
            out["bounds"].append({"end": "PD2", "relation": ">", "omega": finite(hi), "rpm": units.rpm(hi)})
    return out


def _tip_dict(w: float, q: float, par: str, units: RodUnits | NoUnits) -> dict:
    tip = {"omega": finite(w), "value": finite(q), "rpm": units.rpm(w)}
    if par == "xi" and isinstance(units, RodUnits):
        tip["crank_radius_mm"] = finite(1e3 * q * units.length)
    return tip


def tongue_data(cv, design, bounds, omega, units: RodUnits | NoUnits | None = None) -> dict:
    """A PD (or LP) curve in (Omega, parameter): its points, runs and where each left the
    bounds (for shading), its located turning points and the least one (``tip``).

    ``tip`` is the least parameter value among the curve's turning points,
    each located by the continuation engine (an Illinois iteration on the
    tangent's parameter component to an arclength bracket of 1e-11).
    """
    units = units or NO_UNITS
    par = cv.parameter
    v = design.value(par)
    tips = [{**_tip_dict(w, q, par, units), "located": True} for w, q in cv.turning_points]
    tip = dict(min(tips, key=lambda t: t["value"])) if tips else None
    return {"parameter": par, "kind": cv.kind, "available": True, "design_value": finite(v),
            "bounds": floats(bounds), "omega_bounds": floats(omega), "omega": floats(cv.omega),
            "values": floats(cv.values), "amplitude": floats(cv.amplitude), "n_points": len(cv.omega),
            "segments": [s.as_dict() for s in cv.segments],
            "tip": tip, "turning_points": tips,
            "stop_reason": cv.stop_detail, "complete": bool(cv.complete), "wall_time": finite(cv.wall_time),
            "margin_factor": None if tip is None or not tip["value"] else finite(v / tip["value"])}


def certificate_data(cert, units: RodUnits | NoUnits | None = None,
                     operating_omega: float | None = None) -> dict | None:
    """A band certificate (or a list of them: the first is shown, ``all`` has each):
    what it certifies, over which band (Omega and rpm), and whether the operating
    speed lies inside that band."""
    if cert is None:
        return None
    units = units or NO_UNITS
    if isinstance(cert, (list, tuple)):
        items = [certificate_data(c, units, operating_omega) for c in cert]
        return {**items[0], "all": items}

    def get(k, default=None):
        return getattr(cert, k, default)

    inner = get("certificate")
    sample = get("sample_omega")
    rho = get("rho")
    band = get("omega")
    out = {
        "type": type(cert).__name__,
        "certified": bool(get("certified", get("verified", False))),
        "verified": bool(get("verified", getattr(inner, "verified", False))),
        "status": str(get("status", getattr(inner, "status", ""))),
        "claim": str(get("claim", "")), "reasons": [str(r) for r in (get("reasons") or ())],
        "rho_max": finite(get("rho_max")), "omega": floats(band) if band is not None else None,
        "rpm": None, "sample_omega": floats(sample) if sample is not None else [],
        "rho": floats(rho) if rho is not None else [],
        "spectral_radius": floats(get("spectral_radius")) if get("spectral_radius") is not None else [],
        "branch_omega": floats(get("branch_omega")) if get("branch_omega") is not None else [],
        "branch_spectral_radius": floats(get("branch_spectral_radius"))
        if get("branch_spectral_radius") is not None else [],
        "n_samples": 0 if sample is None else int(np.size(sample)),
        "max_rho": None if rho is None or not np.size(rho) else finite(np.max(rho)),
        "solver": str(getattr(inner, "solver", "")),
        "wall_time": finite(get("wall_time")),
        "operating_omega": finite(operating_omega), "operating_rpm": units.rpm(operating_omega),
        "operating_inside": None,
    }
    if out["omega"]:
        out["rpm"] = [units.rpm(w) for w in out["omega"]] if units.si else None
        if operating_omega is not None:
            lo, hi = out["omega"][0], out["omega"][-1]
            out["operating_inside"] = bool(lo <= float(operating_omega) <= hi)
    return out


def optimization_data(res, units: RodUnits | NoUnits | None = None,
                      operating_omega: float | None = None) -> dict:
    """An OptimizationResult: variables (start, optimum, at a bound), every constraint
    sample in the user's terms, the history, each distinct local minimum of a global
    search, the certificate, and (with SI units) the optimum as hardware."""
    from cranksynth.analysis.design.optimize import sample_name

    units = units or NO_UNITS
    prob = res.problem
    start = dict(zip(prob.names, map(float, prob.start), strict=True))
    final = dict(zip(prob.names, map(float, res.z), strict=True))
    variables = [{"name": n, "lower": finite(lo), "upper": finite(hi), "start": finite(start[n]),
                  "optimum": finite(final[n]),
                  "at_bound": bool(min(final[n] - lo, hi - final[n]) <= 1e-4 * (hi - lo))}
                 for n, (lo, hi) in prob.variables.items()]
    hist = []
    for h in res.history:
        num = (int, float, np.floating, np.integer)
        row = {k: (finite(v) if isinstance(v, num) and not isinstance(v, bool) else v)
               for k, v in dict(h).items() if k != "z"}
        if "z" in h:
            row["z"] = floats(h["z"])
        hist.append(row)
    start_obj = next((finite(h["objective"]) for h in res.history if "objective" in h), None)
    index = dict(res.info.get("constraint_index", {}) or {})
    # "label" is the internal sample label (stable, for programs); "constraint" names the
    # sample as the problem file wrote it (for people)
    cons = [{"label": k, "constraint": sample_name(prob, index, k), "value": finite(v),
             "satisfied": bool(v >= -1e-12)} for k, v in res.constraints.items()]
    binding = sorted(cons, key=lambda c: abs(c["value"]) if c["value"] is not None else math.inf)
    return {
        "name": prob.name, "method": res.method, "success": bool(res.ok), "message": res.message,
        "iterations": int(res.iterations), "objective": finite(res.objective), "objective_start": start_obj,
        "objective_type": prob.objective.as_dict().get("type", ""), "problem": plain(prob.as_dict()),
        "variables": variables, "max_violation": finite(res.max_violation), "constraints": cons,
        "n_constraints": len(cons), "n_satisfied": sum(c["satisfied"] for c in cons),
        "tightest": binding[:3],
        "design": {k: finite(getattr(res.design, k)) for k in getattr(res.design, "fields", DESIGN_FIELDS)},
        "local_minima": [plain(m) for m in res.info.get("local_minima", [])],
        "history": hist, "timings": {k: finite(v) for k, v in dict(res.timings).items()},
        "certificate": certificate_data(res.certificate, units, operating_omega),
        "info": plain({k: v for k, v in res.info.items() if k != "local_minima"}),
    }


def orbit_data(orb, units: RodUnits | NoUnits | None = None, kmax: int = 6) -> dict:
    """A periodic orbit: speed (and rpm), amplitude (and mm), stability, multipliers,
    harmonics (and mm)."""
    units = units or NO_UNITS
    amps = orb.harmonics(int(kmax))[0]
    return {"omega": finite(orb.omega), "rpm": units.rpm(orb.omega), "k": int(orb.k),
            "period": finite(orb.period), "amplitude": finite(orb.amplitude),
            "amplitude_mm": units.mm(orb.amplitude), "stable": bool(orb.stable),
            "spectral_radius": finite(orb.spectral_radius), "multipliers": complex_pairs(orb.multipliers),
            "multiplier_moduli": floats(np.abs(orb.multipliers)),
            # harmonic n of the base frequency Omega / k is the crank order n / k (half orders
            # on the two-revolution orbits of a four-stroke slider force and of period doubling)
            "harmonics": [{"order": n, "crank_order": n / int(orb.k), "amplitude": finite(a),
                           "amplitude_mm": units.mm(a)} for n, a in enumerate(amps) if n >= 1]}


def period_one_repeated(orb, rtol: float = 1e-7) -> bool:
    """Whether a period-k orbit is the model's ordinary orbit (the forcing's period, 1
    revolution or 2 for a four-stroke slider force) traversed more than once:
    x(t + P_f) = x(t) to ``rtol`` of the orbit's size, on 257 points of a period."""
    base = int(orb.model.forcing_revolutions)
    if orb.k <= base:
        return False
    ts = np.linspace(0.0, orb.period, 257)
    shift = np.abs(orb(ts + orb.period * base / orb.k) - orb(ts)).max()
    return bool(shift < rtol * max(1e-12, float(np.abs(orb.mesh_x).max())))


def compare_points(numeric: list, predicted: list, units: RodUnits | NoUnits) -> list:
    """Pair each numerical LP/PD with the nearest unused predicted (MMS) point of its kind
    inside that point's validity window (``window``: (lo, hi) in Omega, the neighbourhood
    of its resonance, :func:`cranksynth.rod.mms.predicted_windows`; a point without one pairs
    anywhere).  A predicted point outside its own window is listed unpaired with ``valid``
    False; one at Omega <= 0 is not listed (it is no speed)."""

    def inside(p: dict, omega: float) -> bool:
        w = p.get("window")
        return w is None or w[0] <= omega <= w[1]

    predicted = [p for p in predicted if p.get("omega") is not None and p["omega"] > 0]
    valid = [inside(p, p["omega"]) for p in predicted]
    rows, used = [], set()
    for sp in numeric:
        cands = [(abs(p["omega"] - sp["omega"]), j) for j, p in enumerate(predicted)
                 if p.get("kind") == sp["kind"] and j not in used and valid[j] and inside(p, sp["omega"])]
        row = {"kind": sp["kind"], "label": sp["label"], "omega_numerics": sp["omega"],
               "rpm_numerics": sp["rpm"], "omega_mms": None, "rpm_mms": None, "difference": None,
               "relative_difference": None, "mms_label": "", "valid": True, "window": None}
        if cands:
            _, j = min(cands)
            used.add(j)
            p = predicted[j]
            row.update({"omega_mms": finite(p["omega"]), "rpm_mms": units.rpm(p["omega"]),
                        "difference": finite(p["omega"] - sp["omega"]),
                        "relative_difference": finite((p["omega"] - sp["omega"]) / sp["omega"]),
                        "mms_label": p.get("label", ""), "window": p.get("window")})
        rows.append(row)
    for j, p in enumerate(predicted):
        if j not in used:
            rows.append({"kind": p.get("kind", ""), "label": "", "omega_numerics": None, "rpm_numerics": None,
                         "omega_mms": finite(p.get("omega")), "rpm_mms": units.rpm(p.get("omega")),
                         "difference": None, "relative_difference": None, "mms_label": p.get("label", ""),
                         "valid": valid[j], "window": p.get("window")})
    return rows


def stress_data(st) -> dict:
    """A :class:`~cranksynth.StressResult` in MPa and N (and the raw SI values)."""
    mpa = {k: (None if getattr(st, k) is None else finite(getattr(st, k) / 1e6))
           for k in ("bending", "axial_tension", "axial_compression", "combined", "allowable")}
    return {"bending_mpa": mpa["bending"], "axial_tension_mpa": mpa["axial_tension"],
            "axial_compression_mpa": mpa["axial_compression"], "combined_mpa": mpa["combined"],
            "allowable_mpa": mpa["allowable"], "safety_factor": finite(st.safety_factor),
            "bending_x": finite(st.bending_x), "combined_x": finite(st.combined_x),
            "compression_force": finite(st.compression_force), "euler_load": finite(st.euler_load),
            "euler_ratio": finite(st.euler_ratio), "mode_force_min": finite(st.mode_force_min),
            "deflection_ratio": finite(st.deflection_ratio), "validity": finite(st.validity),
            "valid": bool(st.valid), "rpm": finite(st.rpm), "omega": finite(st.omega),
            # the crank angle Omega t of each peak [deg]
            "bending_crank_deg": finite(st.crank_angle_deg(st.bending_t)),
            "combined_crank_deg": finite(st.crank_angle_deg(st.combined_t)),
            "compression_crank_deg": finite(st.crank_angle_deg(st.compression_t))}
