"""The distributed rod against the single-mode model.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import esc, flag, has, num, table, text, val
from cranksynth.report.data import Distributed, ReportData, Thresholds
from cranksynth.report.sections.common import failed, si_on, speed, warnings_of


def _distributed_frequencies(s: Distributed, si: bool) -> str:
    rows = []
    for f in s.frequencies or ():
        tr = val(f.kind) == "transverse"
        rows.append([text(f.kind), num(f.mode, "d"), num(f.omega, ".7g")]
                    + ([num(f.hz, ".5g")] if si else [])
                    + [num(f.euler_bernoulli, "g") if tr else "&ndash;",
                       num(f.relative_change, "+.3%") if tr else "&ndash;"])
    head = ["kind", "mode", "omega / omega_1t"] + (["Hz"] if si else []) + ["Euler-Bernoulli", "change"]
    return table(head, rows, set(range(1, len(head))))


def _distributed_operating(s: Distributed, si: bool) -> str:
    rows = []
    for m in s.operating.models or ():
        name = val(m.model)
        label = ("distributed rod" if name == "distributed"
                 else f"Galerkin rod, N = {val(m.modes)}")
        rows.append([esc(label), num(m.amplitude, ".6g")]
                    + ([num(m.amplitude_mm, ".4g")] if si else [])
                    + [num(m.harmonic_1, ".6g"), flag(m.stable, good=None),
                       num(m.spectral_radius, ".6f"),
                       num(m.relative_change, "+.3%") if has(m.relative_change) else "&ndash;"])
    head = (["model", "max |v|"] + (["mm"] if si else [])
            + ["2|c_1|", "stable", "largest |multiplier|", "change"])
    return table(head, rows, set(range(1, len(head))))


def _distributed_points(s: Distributed, si: bool) -> str:
    models = s.compared_models or ()
    rows = []
    for p in s.special_points or ():
        omega, change = p.omega or {}, p.relative_change or {}
        row = [text(p.label), num(omega.get("distributed"), ".7f")]
        if si:
            row.append(num(p.rpm, ".1f"))
        for m in models:
            row += [num(omega.get(m.key.value), ".7f"), num(change.get(m.key.value), "+.3%")]
        rows.append(row)
    if not rows:
        return ("<p>The response of the distributed rod over the study's speed band has no special "
                "points to compare.</p>")
    head = ["point", "Omega, distributed"] + (["rpm"] if si else [])
    for m in models:
        head += [f"Omega, N = {m.modes.value}", "change"]
    return table(head, rows, set(range(1, len(head))))


def section_distributed(d: ReportData, figs: dict) -> str:
    """The distributed rod against the single-mode model (or a single-mode rod's slenderness)."""
    s = d.distributed
    out = [failed(s)]
    if not val(s.available):
        return "".join(out)
    si = si_on(d)
    thr = s.thresholds or Thresholds()
    crit = (f"The criterion: the simple model is enough when the response at the operating speed changes by "
            f"at most {num(thr.amplitude, '.0%')} (with the same stability), the first flexural frequency "
            "and "
            f"every located special point by at most {num(thr.speed, '.0%')} in Omega, and the bearing "
            f"friction adds at most {num(thr.damping, '.0%')} to the first mode's damping.")
    if val(s.kind) == "distributed":
        out.append(
            f"<p>This study's rod is the chapter-2 distributed rod (docs/distributed.md): eta = "
            f"{num(s.eta, '.4g')}, alpha2 = {num(s.alpha2, '.4g')}, alpha3 = "
            f"{num(s.alpha3, '.4g')}, {num(s.modes, 'd')} resolved mode(s). "
            "Below, its natural frequencies against the Euler-Bernoulli rod's, its response at the "
            "operating speed against the single-mode and an N-mode Galerkin rod with the same S, xi and "
            "damping, and the special points its response located over the study's band "
            f"(Omega {num(s.band[0], '.4g')} to {num(s.band[1], '.4g')}) against "
            f"theirs. {crit}</p>")
        out.append("<h3>Natural frequencies at rest</h3>" + _distributed_frequencies(s, si))
        out.append("<h3>At the operating speed "
                   + speed(d, s.operating.omega, s.operating.rpm) + "</h3>"
                   + _distributed_operating(s, si))
        out.append("<h3>Special points</h3>" + _distributed_points(s, si))
    else:
        out.append(
            f"<p>This study uses the {text(s.variant)} rod equations with "
            f"{num(s.modes, 'd')} flexural mode(s), not the distributed rod. "
            "The rod's slenderness is eta = sqrt(I/A)/L = "
            f"{num(s.eta, '.4g')} and its shear flexibility alpha2 = E/(k' G) = "
            f"{num(s.alpha2, '.4g')} (assuming nu = {num(s.assumed.nu, 'g')} "
            f"and a rectangle, k' = {num(s.assumed.shear_coefficient, '.3g')}; give "
            "<code>model = &quot;distributed&quot;</code> with G or nu and shear_coefficient in the rod "
            "table for the distributed rod). The closed forms of docs/distributed.md section 4 "
            "(pinned-pinned Timoshenko rod, bar with the end mass) give:</p>"
            f"{_distributed_frequencies(s, si)}<p>{crit}</p>")
    b = s.bearing
    out.append(f"<p>First-mode damping: {num(b.decay_distributed, '.4g')} in the distributed rod "
               f"(mu2 + 4 mu3/pi^2), {num(b.decay_single_mode, '.4g')} in the single-mode equations "
               "(where the bearing friction mu3 enters only through O(xi) terms).</p>")
    if s.reasons:
        items = "".join(f"<li>{text(t)}</li>" for t in s.reasons)
        out.append(f'<div class="note"><b>The simple model is not enough for this rod:</b><ul>{items}</ul>'
                   "</div>")
    elif val(s.enough) is True:
        out.append('<div class="info"><b>The simple model is enough for this rod</b> by the criterion '
                   "above.</div>")
    else:
        checked = ", ".join(esc(c.value) for c in s.checked or ())
        unchecked = ", ".join(esc(c.value) for c in s.unchecked or ())
        advice = (' (<code>model = &quot;distributed&quot;</code> in the rod table computes them)'
                  if val(s.kind) == "single-mode" else "")
        out.append(f'<div class="note">Not decided: the parts of the criterion checked here ({checked}) '
                   f"pass, but this study does not compare the {unchecked} with the distributed rod's"
                   f"{advice}, and those move by more than the frequency does (docs/distributed.md): the "
                   "simple model is not shown to be enough.</div>")
    out.append(warnings_of(s))
    return "".join(out)
