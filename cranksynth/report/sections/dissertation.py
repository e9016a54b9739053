"""The dissertation's printed equation (4.21) against the rod the study analyses.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import Renderer, esc, table
from cranksynth.report.sections.common import beyond, failed, fig, judged, si_on, speed, warnings_of


def _opt(r: Renderer, key: str, fmt: str, unit: str = "") -> str:
    """A number, or a dash where data.json has none (a point without a partner, no stress)."""
    return r.num(key, fmt, unit) if r.has(key) else "&ndash;"


def _dissertation_operating(r: Renderer, si: bool) -> str:
    k = "dissertation.operating"
    rows = [["max |v| = max |v_mid| / L", _opt(r, f"{k}.rod.amplitude", ".5g"),
             _opt(r, f"{k}.printed.amplitude", ".5g"),
             _opt(r, f"{k}.difference.amplitude_percent", "+.3g", "%")]]
    if si:
        rows.append(["max |v_mid| [mm]", _opt(r, f"{k}.rod.amplitude_mm", ".4g"),
                     _opt(r, f"{k}.printed.amplitude_mm", ".4g"),
                     _opt(r, f"{k}.difference.amplitude_mm", "+.3g", "mm")])
    if r.has(f"{k}.rod.stress") and r.has(f"{k}.printed.stress"):
        rows.append(["bending stress [MPa]", r.num(f"{k}.rod.stress.bending_mpa", ".4g"),
                     r.num(f"{k}.printed.stress.bending_mpa", ".4g"),
                     _opt(r, f"{k}.difference.bending_percent", "+.3g", "%")])
        # a model without an axial force has no combined stress to set beside the other's
        rows.append(["bending + axial stress [MPa]"]
                    + [r.num(f"{k}.{side}.stress.combined_mpa", ".4g") if r.get(f"{k}.{side}.stress.axial")
                       else "no axial force in this model" for side in ("rod", "printed")]
                    + [_opt(r, f"{k}.difference.combined_percent", "+.3g", "%")])
    rows += [["periodic response", r.flag(f"{k}.rod.stable", "stable", "UNSTABLE"),
              r.flag(f"{k}.printed.stable", "stable", "UNSTABLE"), ""],
             ["largest |Floquet multiplier|", r.num(f"{k}.rod.spectral_radius", ".4f"),
              r.num(f"{k}.printed.spectral_radius", ".4f"), ""]]
    for side in ("rod", "printed"):
        if r.get(f"{k}.{side}.beyond_validity"):
            rows[0][1 if side == "rod" else 2] += beyond(r, f"{k}.{side}.beyond_validity")
    return table(["", "the rod", "eq. (4.21) printed", "printed &minus; rod"], rows, {1, 2, 3})


def _dissertation_points(r: Renderer, si: bool) -> str:
    rows = []
    unit = "rpm" if si else "Omega"
    for i, _ in enumerate(r.get("dissertation.special_points") or []):
        k = f"dissertation.special_points.{i}"
        row = [r.text(f"{k}.rod.label"), r.num(f"{k}.rod.omega", ".6f")]
        row += [r.num(f"{k}.rod.rpm", ".0f")] if si else []
        if r.has(f"{k}.printed"):
            row += [r.text(f"{k}.printed.label"), r.num(f"{k}.printed.omega", ".6f")]
            row += [r.num(f"{k}.printed.rpm", ".0f")] if si else []
            row += [r.num(f"{k}.difference.rpm", "+.0f") if si else r.num(f"{k}.difference.omega", "+.5f"),
                    r.num(f"{k}.difference.percent", "+.3g", "%")]
        else:
            row += ["none of its kind near it", ""] + ([""] if si else []) + ["", ""]
        rows.append(row)
    for i, _ in enumerate(r.get("dissertation.printed_only") or []):
        k = f"dissertation.printed_only.{i}"
        rows.append(["none of its kind near it", ""] + ([""] if si else [])
                    + [r.text(f"{k}.label"), r.num(f"{k}.omega", ".6f")]
                    + ([r.num(f"{k}.rpm", ".0f")] if si else []) + ["", ""])
    if not rows:
        return "<p>Neither response has a special point in the studied range.</p>"
    head = (["the rod", "Omega"] + (["rpm"] if si else []) + ["eq. (4.21) printed", "Omega"]
            + (["rpm"] if si else []) + [f"printed &minus; rod [{unit}]", "in %"])
    return table(head, rows, set(range(len(head))) - {0, 3 if si else 2})


def _dissertation_interval(r: Renderer, si: bool) -> str:
    k = "dissertation.instability"
    if not r.has(k):
        note = r.text("dissertation.instability_note") if r.has("dissertation.instability_note") else ""
        return f"<p>Not compared: {note}.</p>" if note else ""
    rows = []
    for end, what in (("pd1", "lower end (PD1)"), ("pd2", "upper end (PD2)")):
        cells = [esc(what)]
        for side in ("rod", "printed"):
            key = f"{k}.{side}.{end}"
            if r.has(key):
                cells.append(speed(r, f"{key}.omega", f"{key}.rpm", fmt=".6f"))
            else:
                b = next((j for j, x in enumerate(r.get(f"{k}.{side}.bounds") or [])
                          if x["end"] == end.upper()), None)
                bk = f"{k}.{side}.bounds.{b}"
                cells.append("not found" if b is None else
                             speed(r, f"{bk}.omega", f"{bk}.rpm", r.get(f"{bk}.relation"), fmt=".6f"))
        d = f"{k}.difference.{end}"
        cells.append((_opt(r, f"{d}.rpm", "+.0f", "rpm") if si else _opt(r, f"{d}.omega", "+.5f"))
                     + " / " + _opt(r, f"{d}.percent", "+.3g", "%") if r.has(f"{d}.percent") else "&ndash;")
        rows.append(cells)
    w = f"{k}.difference.width"

    def width(side: str) -> str:
        # an interval with an end beyond the search range has a lower bound for its width
        rel = "&ge; " if r.get(f"{k}.{side}.status") == "bound" else ""
        if not r.has(f"{k}.{side}.width"):
            return f"none ({r.text(f'{k}.{side}.status')})"
        omega = f"Omega {rel}{r.num(f'{k}.{side}.width', '.6f')}"
        return f"{rel}{r.num(f'{k}.{side}.width_rpm', '.0f', 'rpm')} ({omega})" if si else omega

    rows.append(["width PD2 &minus; PD1", width("rod"), width("printed"),
                 (_opt(r, f"{w}.rpm", "+.0f", "rpm") if si else _opt(r, f"{w}.omega", "+.5f"))
                 + " / " + _opt(r, f"{w}.percent", "+.3g", "%") if r.has(f"{w}.percent") else "&ndash;"])
    return table(["", "the rod", "eq. (4.21) printed", "printed &minus; rod"], rows, {1, 2, 3})


def section_dissertation(r: Renderer, figs: dict) -> str:
    """The dissertation's printed single-mode equation (4.21) against the rod the report analyses."""
    k = "dissertation"
    if not r.has(k):
        return ""
    if r.get(f"{k}.same"):
        return f"<p>No comparison: {r.text(k + '.note')}.</p>"
    if not r.get(f"{k}.available"):
        return failed(r, k)
    si = si_on(r)
    modes = r.get(f"{k}.rod.modes")
    out = [
        f"<p>The dissertation's equation (4.21) as printed (<code>variant=&quot;printed&quot;</code>: one "
        f"mode, this rod's S = {r.num(k + '.printed.design.S', '.5g')}, "
        f"xi = {r.num(k + '.printed.design.xi', '.5g')}, mu2 = {r.num(k + '.printed.design.mu2', '.5g')}, "
        f"mu3 = {r.num(k + '.printed.design.mu3', '.4g')}, mu4 = {r.num(k + '.printed.design.mu4', '.4g')}) "
        f"over the same speeds, beside the rod this report analyses, {r.text(k + '.rod.name')} with "
        f"{r.num(k + '.rod.modes', 'd')} mode{'s' if modes != 1 else ''} (every other section is about "
        "the rod): what a design read off the dissertation's equation gets wrong for this rod. Differences "
        "are the printed equation's value minus the rod's, in per cent of the rod's; docs/exact.md says "
        "where the two forms part.</p>"]
    left = r.get(f"{k}.left_out") or []
    if left:
        items = "; ".join(r.text(f"{k}.left_out.{i}") for i, _ in enumerate(left))
        out.append(f'<div class="note">The printed equation leaves out what this rod has: {items}. Its '
                   "numbers below are without them, the rod's with them.</div>")
    out.append(f"<h3>At {judged(r)} {speed(r, k + '.operating.omega', k + '.operating.rpm')}</h3>"
               + _dissertation_operating(r, si))
    p = f"{k}.response.peak"
    out.append("<p>The largest response over the studied range: the rod's "
               + (r.num(f"{p}.rod.amplitude_mm", ".4g", "mm") if si else r.num(f"{p}.rod.amplitude", ".5g"))
               + beyond(r, f"{p}.rod.beyond_validity")
               + f" at {speed(r, p + '.rod.omega', p + '.rod.rpm', fmt='.4g')}, the printed equation's "
               + (r.num(f"{p}.printed.amplitude_mm", ".4g", "mm") if si
                  else r.num(f"{p}.printed.amplitude", ".5g"))
               + beyond(r, f"{p}.printed.beyond_validity")
               + f" at {speed(r, p + '.printed.omega', p + '.printed.rpm', fmt='.4g')} "
               f"({_opt(r, p + '.amplitude_percent', '+.3g', '%')}).</p>")
    rng = " to ".join(speed(r, f"{k}.response.omega_range.{i}", f"{k}.response.rpm_range.{i}", fmt=".4g")
                      for i in (0, 1))
    out.append(f"<h3>Special points from {rng}</h3><p>Each fold (LP), period doubling (PD) and "
               "Neimark-Sacker point (NS) of the rod's response beside the same point of the printed "
               "equation's (points of one kind paired in their order along the branches when both have "
               "as many, else the nearest within 10 % in speed).</p>" + _dissertation_points(r, si))
    iv = _dissertation_interval(r, si)
    if iv:
        out.append("<h3>Principal parametric instability interval</h3>" + iv)
    cap = ("<b>The dissertation's equation against the rod.</b> The frequency response of the rod this "
           "report analyses (thin blue line) and of eq. (4.21) as printed with the same S, xi and damping "
           "(wide orange band: where the two agree the blue line runs inside it), over the studied range; "
           f"dashed where unstable; the dotted line is {judged(r)}.")
    out.append(fig(r, figs, "dissertation", cap, "the dissertation's equation against the rod"))
    out.append(warnings_of(r, k))
    return "".join(out)
