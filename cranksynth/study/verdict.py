"""What a designer acts on: bands from located points, speeds to avoid, margins, a verdict.

Pure functions of computed results and the study's numbers (nothing here
solves anything): the unstable bands of a branch with ends at its located
special points (:func:`unstable_bands`), the fold regions with the jumps
they cause on run-up and coast-down (:func:`fold_regions`), the speeds to
avoid (:func:`speeds_to_avoid`), the margins of the operating speed to each
of them (:func:`margins`), the hardware plausibility of an SI rod
(:func:`hardware_flags`) and the verdict (:func:`verdict`).
"""

from __future__ import annotations

import math

import numpy as np

from cranksynth.rod.units import NoUnits, RodUnits
from cranksynth.study import serialize as ser

#: Default threshold of a superharmonic peak among the speeds to avoid: its harmonic is at
#: least this fraction of the first harmonic at the same speed (it distorts the response by
#: that much).
SUPERHARMONIC_THRESHOLD = 0.1

#: Below this loss factor (2 mu2) a metal rod needs no added damping treatment; structural
#: metals have loss factors of about 1e-4 to 1e-2.
METAL_LOSS_FACTOR = 0.01

#: No solid material has a loss factor above about 1 (elastomers come close): beyond it the
#: damping is not a material's.
MAX_LOSS_FACTOR = 1.0


def _end(sp, w: float, units: RodUnits | NoUnits, bound: str) -> dict:
    """One end of a band: a located special point, or the range bound ``w`` the band runs past."""
    if sp is not None:
        return {"label": sp.label or sp.kind, "kind": sp.kind, "omega": ser.finite(sp.omega),
                "rpm": units.rpm(sp.omega), "located": True, "relation": "="}
    return {"label": "range " + ("start" if bound == "<" else "end"), "kind": "", "omega": ser.finite(w),
            "rpm": units.rpm(w), "located": False, "relation": bound}


def check_at(checks: list[dict] | None, omega: float | None) -> dict | None:
    """The checked orbit at a range end (``checks``: the orbits found from rest at the ends
    of the range, :func:`end_check`), or None where none was computed there."""
    for c in checks or ():
        if omega is not None and math.isclose(c["omega"], omega, rel_tol=1e-9, abs_tol=1e-12):
            return c
    return None


def _bound_end(e: dict, checks: list[dict] | None, rel: str) -> None:
    """A band's end at the range bound: where the response found from rest there is stable
    the band stops at the bound (it is an unstable branch beside that response); otherwise
    it runs past it (``rel``)."""
    c = check_at(checks, e["omega"])
    e["checked"] = c
    e["relation"] = "=" if c is not None and c.get("stable") else rel


def end_check(omega: float, orbit, units: RodUnits | NoUnits) -> dict:
    """The record of the orbit found from rest (``periodic_orbit`` with no guess) at a range
    end, or of its failure (``orbit`` None): what the bands' and the peak's ends are checked
    against."""
    if orbit is None:
        return {"omega": ser.finite(omega), "found": False, "stable": None, "amplitude": None,
                "amplitude_mm": None, "rpm": units.rpm(omega)}
    return {"omega": ser.finite(omega), "found": True, "stable": bool(orbit.stable),
            "amplitude": ser.finite(orbit.amplitude), "amplitude_mm": units.mm(orbit.amplitude),
            "rpm": units.rpm(omega)}


def unstable_bands(br, units: RodUnits | NoUnits, checks: list[dict] | None = None) -> list[dict]:
    """The speed bands over which a branch is unstable, each end the located special point
    where stability changes (or, where the band reaches the end of the computed range, that
    bound, marked ``located: False``).

    A bound end is checked against ``checks`` (:func:`end_check`, the orbits found from rest
    at the range's ends): where that orbit is stable the band is an unstable branch beside
    a stable response and stops at the bound (relation "=", ``checked`` the orbit); where it
    is unstable, or was not checked, the band runs past the range (relation "<" or ">").

    Returns
    -------
    list of dict
        ``from``, ``to`` (ends as above, from the lower to the higher speed),
        ``kinds`` (e.g. "LP-LP", "PD-PD") and ``complete`` (both ends located).
    """
    out = []
    for band in br.unstable_bands():
        lo, hi = _end(band.lo_point, band.lo, units, "<"), _end(band.hi_point, band.hi, units, ">")
        if not lo["located"]:
            _bound_end(lo, checks, "<")
        if not hi["located"]:
            _bound_end(hi, checks, ">")
        out.append({"from": lo, "to": hi, "kinds": f"{lo['kind'] or '?'}-{hi['kind'] or '?'}",
                    "complete": bool(lo["located"] and hi["located"]),
                    "rpm_width": units.rpm_width(hi["omega"] - lo["omega"]),
                    "omega_width": ser.finite(hi["omega"] - lo["omega"])})
    return out


def _other_stable_amplitude(br, omega: float, skip: set[int]) -> float | None:
    """Amplitude of a stable part of the branch at ``omega`` away from the points ``skip``
    (linear interpolation between consecutive stable points that bracket omega)."""
    best = None
    w, a, s = np.asarray(br.omega), np.asarray(br.amplitude), np.asarray(br.stable)
    for p0, p1 in br.runs():
        for i in range(p0, p1 - 1):
            if i in skip or i + 1 in skip or not (s[i] and s[i + 1]):
                continue
            lo, hi = sorted((w[i], w[i + 1]))
            if lo <= omega <= hi and hi > lo:
                f = (omega - w[i]) / (w[i + 1] - w[i])
                val = float(a[i] + f * (a[i + 1] - a[i]))
                best = val if best is None or abs(val) > abs(best) else best
    return best


def fold_regions(br, units: RodUnits | NoUnits, checks: list[dict] | None = None) -> list[dict]:
    """Speed bands between pairs of folds (LP) of the period-1 response, where two stable
    responses coexist and the rod jumps between them.

    Folds pair along the branch (``Branch.fold_regions``: a fold followed by the unstable
    middle branch opens a region the next fold of its run closes).  A fold whose partner lies
    beyond the computed range bounds a region that runs to the run's end on its unstable
    side: that end is ``located: False`` with relation "<" or ">", and ``checked`` the orbit
    found from rest there (``checks``, :func:`end_check`).

    Each region gives its ends, and for each fold the direction of the speed sweep that
    reaches it on a stable branch ("run-up": the stable branch approaches the fold with
    rising speed; "coast-down": with falling speed), the amplitude there and the amplitude
    of the stable response the rod jumps to.
    """
    out = []
    for f in br.fold_regions():
        if not f.located:
            a, w = (f.lo_point, f.hi) if f.lo_point is not None else (f.hi_point, f.lo)
            rel = "<" if w < a.omega else ">"
            bound = {"label": "range " + ("start" if rel == "<" else "end"), "omega": ser.finite(w),
                     "rpm": units.rpm(w), "located": False, "relation": rel,
                     "checked": check_at(checks, w)}
            ends = sorted(({"label": a.label, "omega": ser.finite(a.omega), "rpm": units.rpm(a.omega),
                            "located": True, "relation": "="}, bound), key=lambda e: e["omega"])
            out.append({"from": ends[0], "to": ends[1], "jumps": _jumps(br, (a,), units), "complete": False})
            continue
        a, b = f.lo_point, f.hi_point
        out.append({"from": {"label": a.label, "omega": ser.finite(a.omega), "rpm": units.rpm(a.omega),
                             "located": True, "relation": "="},
                    "to": {"label": b.label, "omega": ser.finite(b.omega), "rpm": units.rpm(b.omega),
                           "located": True, "relation": "="},
                    "jumps": _jumps(br, (a, b), units), "complete": True})
    return sorted(out, key=lambda f: f["from"]["omega"])


def _jumps(br, folds: tuple, units: RodUnits | NoUnits) -> list[dict]:
    """The jumps at folds: the sweep reaching each on a stable branch and where it lands."""
    jumps = []
    for sp in folds:
        i = sp.index
        near = [j for j in (i, i + 1) if 0 <= j < len(br) and br.stable[j]]
        if not near:
            continue
        j = near[0]
        sweep = "run-up" if br.omega[j] < sp.omega else "coast-down"
        skip = set(range(max(0, i - 2), min(len(br), i + 3)))
        to = _other_stable_amplitude(br, sp.omega, skip)
        jumps.append({"at": sp.label, "omega": ser.finite(sp.omega), "rpm": units.rpm(sp.omega),
                      "sweep": sweep, "amplitude": ser.finite(sp.amplitude),
                      "amplitude_mm": units.mm(sp.amplitude), "to_amplitude": ser.finite(to),
                      "to_amplitude_mm": units.mm(to)})
    return jumps


def superharmonic_rows(harmonics: dict | None, threshold: float) -> list[dict]:
    """Superharmonic peaks of the run-up sweep, each with its ratio to the first harmonic at
    the same speed and whether it is above ``threshold`` (a speed to avoid)."""
    if not harmonics or "superharmonic_peaks" not in harmonics:
        return []
    w = np.asarray(harmonics["omega"], float)
    first = np.asarray(harmonics["amplitude"][0], float)
    rows = []
    for p in harmonics["superharmonic_peaks"]:
        if not p.get("interior"):
            continue                    # the window's edge: no peak inside the sweep
        j = int(np.argmin(np.abs(w - p["omega"])))
        ratio = p["amplitude"] / first[j] if first[j] > 0 else math.inf
        rows.append({**p, "first_harmonic": ser.finite(first[j]), "ratio": ser.finite(ratio),
                     "above_threshold": bool(ratio >= threshold)})
    return rows


def speeds_to_avoid(bands: list[dict], folds: list[dict], peaks: list[dict], instability: dict | None,
                    units: RodUnits | NoUnits) -> list[dict]:
    """Rows of the "speeds to avoid" table, sorted by speed: fold regions (jumps),
    parametric instability intervals (PD to PD, or a bound), other unstable bands,
    superharmonic peaks above the threshold."""
    rows = []
    for f in folds:
        rows.append({"what": "fold region: two stable responses, jumps between them", "kind": "LP",
                     "omega_from": f["from"]["omega"], "omega_to": f["to"]["omega"],
                     "rpm_from": f["from"]["rpm"], "rpm_to": f["to"]["rpm"],
                     "relation_from": f["from"].get("relation", "="),
                     "relation_to": f["to"].get("relation", "="),
                     "label": f"{f['from']['label']} to {f['to']['label']}"})
    for b in bands:
        if b["kinds"] == "LP-LP":
            continue                     # the middle branch of a fold region: listed above
        what = ("parametric instability: the period-1 response gives way to a period-2 one"
                if "PD" in b["kinds"] else "the period-1 response is unstable")
        rows.append({"what": what, "kind": b["kinds"], "omega_from": b["from"]["omega"],
                     "omega_to": b["to"]["omega"], "rpm_from": b["from"]["rpm"], "rpm_to": b["to"]["rpm"],
                     "relation_from": b["from"]["relation"], "relation_to": b["to"]["relation"],
                     "label": f"{b['from']['label']} to {b['to']['label']}"})
    have_pd = any("PD" in b["kinds"] for b in bands)
    if instability and not have_pd and (instability.get("pd1") or instability.get("pd2")):
        # the principal interval lies outside the response range: still a speed to avoid
        lo = instability.get("pd1") or {}
        hi = instability.get("pd2") or {}
        lo_w = lo.get("omega", instability["omega_range"][0])
        hi_w = hi.get("omega", instability["omega_range"][1])
        rows.append({"what": "parametric instability (principal, near Omega = 2)", "kind": "PD-PD",
                     "omega_from": lo_w, "omega_to": hi_w, "rpm_from": units.rpm(lo_w),
                     "rpm_to": units.rpm(hi_w),
                     "relation_from": "=" if lo else "<", "relation_to": "=" if hi else ">",
                     "label": f"{lo.get('label', 'PD1')} to {hi.get('label', 'PD2')}"})
    for p in peaks:
        if not p["above_threshold"]:
            continue
        rows.append({"what": f"superharmonic resonance of order {p['order']} (harmonic {p['order']} "
                             "of the crank speed at the first flexural frequency)", "kind": f"H{p['order']}",
                     "omega_from": p["omega"], "omega_to": p["omega"], "rpm_from": p["rpm"],
                     "rpm_to": p["rpm"],
                     "relation_from": "=", "relation_to": "=", "label": f"peak of 2|c_{p['order']}|"})
    return sorted(rows, key=lambda r: r["omega_from"] if r["omega_from"] is not None else math.inf)


def margins(omega: float, rows: list[dict], units: RodUnits | NoUnits) -> list[dict]:
    """The distance of the operating speed to each row of the speeds to avoid: 0 inside, else
    to the nearer end, in Omega, rpm and per cent of the operating speed (signed: negative
    when the band lies below)."""
    out = []
    for r in rows:
        lo, hi = r["omega_from"], r["omega_to"]
        if lo is None or hi is None:
            continue
        if lo <= omega <= hi and not (r["relation_from"] == "<" and r["relation_to"] == ">"):
            side, edge = "inside", omega
        elif omega < lo:
            side, edge = "above", lo
        else:
            side, edge = "below", hi
        d = edge - omega
        out.append({"label": r["label"], "what": r["what"], "kind": r["kind"], "side": side,
                    "edge_omega": ser.finite(edge), "edge_rpm": units.rpm(edge),
                    "margin_omega": ser.finite(d), "margin_rpm": units.rpm_width(d) if units.si else None,
                    "margin_percent": ser.finite(100.0 * d / omega),
                    "bound": bool((side == "above" and r["relation_from"] != "=")
                                  or (side == "below" and r["relation_to"] != "="))})
    return out


def _nearest(ms: list[dict], kinds: tuple[str, ...]) -> dict | None:
    cands = [m for m in ms if any(m["kind"].startswith(k) for k in kinds)]
    return min(cands, key=lambda m: abs(m["margin_omega"])) if cands else None


def hardware_flags(si: dict | None, design) -> list[dict]:
    """Values outside plausible hardware, each ``{"item", "level", "text"}`` (level
    "warning" or "note").

    * a slider lighter than a pin of the rod's own material through its eye (diameter
      the section depth h = 2c, length the section width A/h): the slider carries at
      least its pin;
    * a loss factor 2 mu2 = mu_c omega_1t / E beyond any solid material (> 1), or, for a
      metal (E > 50 GPa), beyond structural metals (> 0.01: an added damping treatment).
    """
    flags = []
    eta = 2.0 * design.mu2
    if si is not None and si.get("c") and si.get("A"):
        h = 2.0 * si["c"]
        b = si["A"] / h
        pin = si["rho"] * math.pi / 4 * h**2 * b
        if si["m_slider"] < pin:
            text = (f"a slider of {1e3 * si['m_slider']:.3g} g is lighter than a pin of the rod's material "
                    f"through its eye ({1e3 * pin:.3g} g: {1e3 * h:.3g} mm diameter, {1e3 * b:.3g} mm long); "
                    "no real slider is that light")
            flags.append({"item": "slider mass", "level": "warning", "value": si["m_slider"], "limit": pin,
                          "text": text})
    if eta > MAX_LOSS_FACTOR:
        flags.append({"item": "damping", "level": "warning", "value": eta, "limit": MAX_LOSS_FACTOR,
                      "text": f"mu2 = {design.mu2:.3g} is a loss factor 2 mu2 = {eta:.3g}: beyond any solid "
                              "material (elastomers reach about 1)"})
    elif si is not None and si.get("E", 0) > 50e9 and eta > METAL_LOSS_FACTOR:
        text = (f"mu2 = {design.mu2:.3g} (mu_c = {si.get('mu_c', 0):.3g} Pa s) is a loss factor of {eta:.3g} "
                "at the first flexural frequency; structural metals have 1e-4 to 1e-2, so this much damping "
                "needs an added treatment (a constrained layer, a damped insert)")
        flags.append({"item": "damping", "level": "note", "value": eta, "limit": METAL_LOSS_FACTOR,
                      "text": text})
    return flags


class _DataUnits(NoUnits):
    """Units from a study's data (its rpm at Omega = 1), for conversions after the run."""

    def __init__(self, rpm_at_1: float | None) -> None:
        self.k = rpm_at_1

    @property
    def si(self) -> bool:
        return self.k is not None

    def rpm(self, omega):
        return None if self.k is None or omega is None else ser.finite(float(omega) * self.k)

    def rpm_width(self, d_omega):
        return self.rpm(d_omega)


def _units_of(data: dict) -> RodUnits | NoUnits:
    sc = (data.get("design") or {}).get("scales")
    return _DataUnits(sc["rpm_at_omega_1"] if sc else None)


def _reasons(op: dict, ms: list, stress: dict, at: str) -> list[str]:
    """Why the operating point is not ok: unstable, inside a region to avoid, beyond the
    model's validity, overstressed or at the buckling load."""
    reasons = []
    if not op.get("stable"):
        reasons.append(f"the periodic response at {at} is unstable")
    inside = [m for m in ms if m["side"] == "inside"]
    for m in inside:
        reasons.append(f"{at} lies inside a {m['what'].split(':')[0]} ({m['label']})")
    if stress and stress.get("valid") is False:
        reasons.append(f"the amplitude at {at} is beyond the model's validity bound")
    if stress.get("safety_factor") is not None and stress["safety_factor"] < 1.0:
        reasons.append("the combined stress exceeds the allowable stress")
    if stress.get("buckling_ratio") is not None and stress["buckling_ratio"] >= 1.0:
        reasons.append("the largest compression (gas plus inertia load) reaches the rod's static "
                       "buckling load")
    return reasons


def _cautions(data: dict, ms: list, at: str) -> list[str]:
    """Why the operating point needs caution: near a speed to avoid, a mode count not
    converged there, a model that is not enough for the rod."""
    caution = []
    for m in ms:
        if m["side"] != "inside" and m["margin_percent"] is not None and abs(m["margin_percent"]) < 10.0:
            caution.append(f"within 10 % of a speed to avoid ({m['label']})")
    chk = (data.get("modal") or {}).get("operating_check")
    if chk and not chk["converged"]:
        what = (f"changes by {100 * chk['relative_change']:+.1f} %" if chk["stable"] == chk["stable_more"]
                else f"is {'stable' if chk['stable_more'] else 'unstable'}")
        caution.append(f"with {chk['modes']} modes the response at {at} {what}: the "
                       f"{chk['modes'] - 1}-mode answer is not converged there (analyse with modes = "
                       f"{chk['modes']})")
    dist = data.get("distributed") or {}
    # enough None: the parts checked pass, others were not checked (no caution, no claim)
    if dist.get("available") and dist.get("enough") is False:
        simple = ("the single-mode model" if dist["kind"] == "distributed"
                  else "this study's model")
        advice_ = ("" if dist["kind"] == "distributed" else
                   ' (analyse with model = "distributed" in the rod table)')
        caution.append(f"{simple} is not enough for this rod{advice_}: " + "; ".join(dist["reasons"]))
    return caution


def _nearest_superharmonic(data: dict, omega: float) -> dict | None:
    """The margin from ``omega`` to the nearest superharmonic peak, with whether the peak is
    above the threshold (None without peaks)."""
    peaks = data.get("speeds_to_avoid", {}).get("superharmonic_peaks", [])
    peak_rows = [{"what": f"superharmonic peak of order {p['order']}", "kind": f"H{p['order']}",
                  "omega_from": p["omega"], "omega_to": p["omega"], "relation_from": "=", "relation_to": "=",
                  "label": f"peak of 2|c_{p['order']}|"} for p in peaks]
    sup = _nearest(margins(omega, peak_rows, _units_of(data)), ("H",))
    if sup is not None:
        p = next(p for p in peaks if f"peak of 2|c_{p['order']}|" == sup["label"])
        sup.update({"above_threshold": p["above_threshold"], "ratio": p["ratio"]})
        if not p["above_threshold"]:
            sup["label"] += " (below the threshold)"
    return sup


def _runup_advice(data: dict, omega: float) -> list[dict]:
    """The jumps of each fold region below ``omega`` (a run-up passes them), each marked
    beyond the model's validity where it is."""
    advice = []
    bound = (data.get("design") or {}).get("validity")
    for f in data.get("fold_regions") or []:
        below = f["to"]["omega"] is not None and f["to"]["omega"] < omega
        if below:
            jumps = [{**j, "beyond_validity": bool(bound is not None and max(
                j["amplitude"] or 0.0, j["to_amplitude"] or 0.0) > bound)} for j in f["jumps"]]
            advice.append({"region": f"{f['from']['label']} to {f['to']['label']}", "jumps": jumps})
    return advice


def verdict(data: dict, threshold: float = SUPERHARMONIC_THRESHOLD) -> dict:
    """The verdict at the operating speed from the study's data (``operating``, ``response``,
    ``instability``, ``harmonics`` sections already filled).

    Returns
    -------
    dict
        ``status`` ("ok", "caution", "not ok"), ``reasons`` (why not ok / caution),
        the operating point's numbers, ``nearest`` margins to a fold region, an
        instability interval and a superharmonic peak, and ``advice``.
    """
    op = data.get("operating") or {}
    if "omega" not in op:
        return {"available": False}
    ms = data.get("margins") or []
    stress = op.get("stress") or {}
    given = bool(op.get("given", True))
    # a study without an operating speed is judged at its range's middle: never called one
    at = "the operating speed" if given else "the middle of the studied range"
    reasons, caution = _reasons(op, ms, stress, at), _cautions(data, ms, at)
    status = "not ok" if reasons else ("caution" if caution else "ok")
    near = {"fold_region": _nearest(ms, ("LP",)), "instability": _nearest(ms, ("PD",)),
            "superharmonic": _nearest_superharmonic(data, op["omega"])}
    advice = _runup_advice(data, op["omega"])
    return {"available": True, "status": status, "reasons": reasons, "cautions": caution,
            "operating_given": given,
            "omega": op["omega"], "rpm": op.get("rpm"), "stable": op.get("stable"),
            "amplitude": op.get("amplitude"), "amplitude_mm": op.get("amplitude_mm"),
            "stress": stress or None, "nearest": near, "runup_advice": advice, "threshold": threshold}
