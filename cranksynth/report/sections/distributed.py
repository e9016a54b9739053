"""The distributed rod against the single-mode model.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import Renderer, esc, table
from cranksynth.report.sections.common import failed, si_on, speed, warnings_of


def _distributed_frequencies(r: Renderer, si: bool) -> str:
    rows = []
    for i, _ in enumerate(r.get("distributed.frequencies") or []):
        k = f"distributed.frequencies.{i}"
        tr = r.get(f"{k}.kind") == "transverse"
        rows.append([r.text(f"{k}.kind"), r.num(f"{k}.mode", "d"), r.num(f"{k}.omega", ".7g")]
                    + ([r.num(f"{k}.hz", ".5g")] if si else [])
                    + [r.num(f"{k}.euler_bernoulli", "g") if tr else "&ndash;",
                       r.num(f"{k}.relative_change", "+.3%") if tr else "&ndash;"])
    head = ["kind", "mode", "omega / omega_1t"] + (["Hz"] if si else []) + ["Euler-Bernoulli", "change"]
    return table(head, rows, set(range(1, len(head))))


def _distributed_operating(r: Renderer, si: bool) -> str:
    rows = []
    for i, _ in enumerate(r.get("distributed.operating.models") or []):
        k = f"distributed.operating.models.{i}"
        name = r.get(f"{k}.model")
        label = ("distributed rod" if name == "distributed"
                 else f"Galerkin rod, N = {r.get(f'{k}.modes')}")
        rows.append([esc(label), r.num(f"{k}.amplitude", ".6g")]
                    + ([r.num(f"{k}.amplitude_mm", ".4g")] if si else [])
                    + [r.num(f"{k}.harmonic_1", ".6g"), r.flag(f"{k}.stable", good=None),
                       r.num(f"{k}.spectral_radius", ".6f"),
                       r.num(f"{k}.relative_change", "+.3%") if r.has(f"{k}.relative_change") else "&ndash;"])
    head = (["model", "max |v|"] + (["mm"] if si else [])
            + ["2|c_1|", "stable", "largest |multiplier|", "change"])
    return table(head, rows, set(range(1, len(head))))


def _distributed_points(r: Renderer, si: bool) -> str:
    models = r.get("distributed.compared_models") or []
    rows = []
    for i, _ in enumerate(r.get("distributed.special_points") or []):
        k = f"distributed.special_points.{i}"
        row = [r.text(f"{k}.label"), r.num(f"{k}.omega.distributed", ".7f")]
        if si:
            row.append(r.num(f"{k}.rpm", ".1f"))
        for m in models:
            row += [r.num(f"{k}.omega.{m['key']}", ".7f"), r.num(f"{k}.relative_change.{m['key']}", "+.3%")]
        rows.append(row)
    if not rows:
        return ("<p>The response of the distributed rod over the study's speed band has no special "
                "points to compare.</p>")
    head = ["point", "Omega, distributed"] + (["rpm"] if si else [])
    for m in models:
        head += [f"Omega, N = {m['modes']}", "change"]
    return table(head, rows, set(range(1, len(head))))


def section_distributed(r: Renderer, figs: dict) -> str:
    """The distributed rod against the single-mode model (or a single-mode rod's slenderness)."""
    out = [failed(r, "distributed")]
    if not r.get("distributed.available"):
        return "".join(out)
    si = si_on(r)
    thr = tuple(f"distributed.thresholds.{k}" for k in ("amplitude", "speed", "damping"))
    crit = (f"The criterion: the simple model is enough when the response at the operating speed changes by "
            f"at most {r.num(thr[0], '.0%')} (with the same stability), the first flexural frequency and "
            f"every located special point by at most {r.num(thr[1], '.0%')} in Omega, and the bearing "
            f"friction adds at most {r.num(thr[2], '.0%')} to the first mode's damping.")
    if r.get("distributed.kind") == "distributed":
        out.append(
            f"<p>This study's rod is the chapter-2 distributed rod (docs/distributed.md): eta = "
            f"{r.num('distributed.eta', '.4g')}, alpha2 = {r.num('distributed.alpha2', '.4g')}, alpha3 = "
            f"{r.num('distributed.alpha3', '.4g')}, {r.num('distributed.modes', 'd')} resolved mode(s). "
            "Below, its natural frequencies against the Euler-Bernoulli rod's, its response at the "
            "operating speed against the single-mode and an N-mode Galerkin rod with the same S, xi and "
            "damping, and the special points its response located over the study's band "
            f"(Omega {r.num('distributed.band.0', '.4g')} to {r.num('distributed.band.1', '.4g')}) against "
            f"theirs. {crit}</p>")
        out.append("<h3>Natural frequencies at rest</h3>" + _distributed_frequencies(r, si))
        out.append("<h3>At the operating speed "
                   + speed(r, "distributed.operating.omega", "distributed.operating.rpm") + "</h3>"
                   + _distributed_operating(r, si))
        out.append("<h3>Special points</h3>" + _distributed_points(r, si))
    else:
        out.append(
            f"<p>This study uses the {r.text('distributed.variant')} rod equations with "
            f"{r.num('distributed.modes', 'd')} flexural mode(s), not the distributed rod. "
            "The rod's slenderness is eta = sqrt(I/A)/L = "
            f"{r.num('distributed.eta', '.4g')} and its shear flexibility alpha2 = E/(k' G) = "
            f"{r.num('distributed.alpha2', '.4g')} (assuming nu = {r.num('distributed.assumed.nu', 'g')} "
            f"and a rectangle, k' = {r.num('distributed.assumed.shear_coefficient', '.3g')}; give "
            "<code>model = &quot;distributed&quot;</code> with G or nu and shear_coefficient in the rod "
            "table for the distributed rod). The closed forms of docs/distributed.md section 4 "
            "(pinned-pinned Timoshenko rod, bar with the end mass) give:</p>"
            f"{_distributed_frequencies(r, si)}<p>{crit}</p>")
    b = "distributed.bearing"
    out.append(f"<p>First-mode damping: {r.num(f'{b}.decay_distributed', '.4g')} in the distributed rod "
               f"(mu2 + 4 mu3/pi^2), {r.num(f'{b}.decay_single_mode', '.4g')} in the single-mode equations "
               "(where the bearing friction mu3 enters only through O(xi) terms).</p>")
    reasons = r.get("distributed.reasons") or []
    if reasons:
        items = "".join(f"<li>{r.text(f'distributed.reasons.{i}')}</li>" for i, _ in enumerate(reasons))
        out.append(f'<div class="note"><b>The simple model is not enough for this rod:</b><ul>{items}</ul>'
                   "</div>")
    elif r.get("distributed.enough") is True:
        out.append('<div class="info"><b>The simple model is enough for this rod</b> by the criterion '
                   "above.</div>")
    else:
        checked = ", ".join(esc(c) for c in r.get("distributed.checked") or [])
        unchecked = ", ".join(esc(c) for c in r.get("distributed.unchecked") or [])
        advice = (' (<code>model = &quot;distributed&quot;</code> in the rod table computes them)'
                  if r.get("distributed.kind") == "single-mode" else "")
        out.append(f'<div class="note">Not decided: the parts of the criterion checked here ({checked}) '
                   f"pass, but this study does not compare the {unchecked} with the distributed rod's"
                   f"{advice}, and those move by more than the frequency does (docs/distributed.md): the "
                   "simple model is not shown to be enough.</div>")
    out.append(warnings_of(r, "distributed"))
    return "".join(out)
