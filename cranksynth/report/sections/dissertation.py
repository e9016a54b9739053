"""The dissertation's printed equation (4.21) against the rod the study analyses.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import esc, flag, has, num, table, text, val
from cranksynth.report.data import (
    Difference,
    DissertationOperating,
    DissertationSide,
    Interval,
    Num,
    ReportData,
)
from cranksynth.report.sections.common import beyond, failed, fig, judged, si_on, speed, warnings_of


def _opt(x: Num | None, fmt: str, unit: str = "") -> str:
    """A number, or a dash where data.json has none (a point without a partner, no stress)."""
    return num(x, fmt, unit) if has(x) else "&ndash;"


def _dissertation_operating(o: DissertationOperating, si: bool) -> str:
    rod, printed = o.rod or DissertationSide(), o.printed or DissertationSide()
    diff = o.difference or Difference()
    rows = [["max |v| = max |v_mid| / L", _opt(rod.amplitude, ".5g"),
             _opt(printed.amplitude, ".5g"),
             _opt(diff.amplitude_percent, "+.3g", "%")]]
    if si:
        rows.append(["max |v_mid| [mm]", _opt(rod.amplitude_mm, ".4g"),
                     _opt(printed.amplitude_mm, ".4g"),
                     _opt(diff.amplitude_mm, "+.3g", "mm")])
    if rod.stress is not None and printed.stress is not None:
        rows.append(["bending stress [MPa]", num(rod.stress.bending_mpa, ".4g"),
                     num(printed.stress.bending_mpa, ".4g"),
                     _opt(diff.bending_percent, "+.3g", "%")])
        # a model without an axial force has no combined stress to set beside the other's
        rows.append(["bending + axial stress [MPa]"]
                    + [num(side.stress.combined_mpa, ".4g") if val(side.stress.axial)
                       else "no axial force in this model" for side in (rod, printed)]
                    + [_opt(diff.combined_percent, "+.3g", "%")])
    rows += [["periodic response", flag(rod.stable, "stable", "UNSTABLE"),
              flag(printed.stable, "stable", "UNSTABLE"), ""],
             ["largest |Floquet multiplier|", num(rod.spectral_radius, ".4f"),
              num(printed.spectral_radius, ".4f"), ""]]
    for i, side in ((1, rod), (2, printed)):
        if val(side.beyond_validity):
            rows[0][i] += beyond(side.beyond_validity)
    return table(["", "the rod", "eq. (4.21) printed", "printed &minus; rod"], rows, {1, 2, 3})


def _dissertation_points(d: ReportData, si: bool) -> str:
    rows = []
    unit = "rpm" if si else "Omega"
    for p in d.dissertation.special_points or ():
        row = [text(p.rod.label), num(p.rod.omega, ".6f")]
        row += [num(p.rod.rpm, ".0f")] if si else []
        if p.printed is not None:
            diff = p.difference or Difference()
            row += [text(p.printed.label), num(p.printed.omega, ".6f")]
            row += [num(p.printed.rpm, ".0f")] if si else []
            row += [num(diff.rpm, "+.0f") if si else num(diff.omega, "+.5f"),
                    num(diff.percent, "+.3g", "%")]
        else:
            row += ["none of its kind near it", ""] + ([""] if si else []) + ["", ""]
        rows.append(row)
    for p in d.dissertation.printed_only or ():
        rows.append(["none of its kind near it", ""] + ([""] if si else [])
                    + [text(p.label), num(p.omega, ".6f")]
                    + ([num(p.rpm, ".0f")] if si else []) + ["", ""])
    if not rows:
        return "<p>Neither response has a special point in the studied range.</p>"
    head = (["the rod", "Omega"] + (["rpm"] if si else []) + ["eq. (4.21) printed", "Omega"]
            + (["rpm"] if si else []) + [f"printed &minus; rod [{unit}]", "in %"])
    return table(head, rows, set(range(len(head))) - {0, 3 if si else 2})


def _difference(x: Difference | None, si: bool) -> str:
    """Printed minus rod, in rpm (or Omega) and per cent; a dash without a percentage."""
    if x is None or not has(x.percent):
        return "&ndash;"
    speed_ = _opt(x.rpm, "+.0f", "rpm") if si else _opt(x.omega, "+.5f")
    return speed_ + " / " + _opt(x.percent, "+.3g", "%")


def _interval_end(d: ReportData, interval: Interval | None, end: str) -> str:
    """An end of one side's interval: its speed, the bound beyond the search range, or none."""
    interval = interval or Interval()
    p = interval.pd1 if end == "pd1" else interval.pd2
    if p is not None:
        return speed(d, p.omega, p.rpm, fmt=".6f")
    b = next((x for x in interval.bounds or () if x.end.value == end.upper()), None)
    return "not found" if b is None else speed(d, b.omega, b.rpm, val(b.relation), fmt=".6f")


def _dissertation_interval(d: ReportData, si: bool) -> str:
    iv = d.dissertation.instability
    if iv is None:
        note = d.dissertation.instability_note
        note = text(note) if has(note) else ""
        return f"<p>Not compared: {note}.</p>" if note else ""
    diffs = iv.difference or {}
    rows = []
    for end, what in (("pd1", "lower end (PD1)"), ("pd2", "upper end (PD2)")):
        cells = [esc(what)] + [_interval_end(d, side, end) for side in (iv.rod, iv.printed)]
        cells.append(_difference(diffs.get(end), si))
        rows.append(cells)

    def width(interval: Interval) -> str:
        # an interval with an end beyond the search range has a lower bound for its width
        rel = "&ge; " if val(interval.status) == "bound" else ""
        if not has(interval.width):
            return f"none ({text(interval.status)})"
        omega = f"Omega {rel}{num(interval.width, '.6f')}"
        return f"{rel}{num(interval.width_rpm, '.0f', 'rpm')} ({omega})" if si else omega

    rows.append(["width PD2 &minus; PD1", width(iv.rod), width(iv.printed),
                 _difference(diffs.get("width"), si)])
    return table(["", "the rod", "eq. (4.21) printed", "printed &minus; rod"], rows, {1, 2, 3})


def section_dissertation(d: ReportData, figs: dict) -> str:
    """The dissertation's printed single-mode equation (4.21) against the rod the report analyses."""
    s = d.dissertation
    if not s.given:
        return ""
    if val(s.same):
        return f"<p>No comparison: {text(s.note)}.</p>"
    if not val(s.available):
        return failed(s)
    si = si_on(d)
    design = s.printed.design
    modes = val(s.rod.modes)
    out = [
        f"<p>The dissertation's equation (4.21) as printed (<code>variant=&quot;printed&quot;</code>: one "
        f"mode, this rod's S = {num(design.S, '.5g')}, "
        f"xi = {num(design.xi, '.5g')}, mu2 = {num(design.mu2, '.5g')}, "
        f"mu3 = {num(design.mu3, '.4g')}, mu4 = {num(design.mu4, '.4g')}) "
        f"over the same speeds, beside the rod this report analyses, {text(s.rod.name)} with "
        f"{num(s.rod.modes, 'd')} mode{'s' if modes != 1 else ''} (every other section is about "
        "the rod): what a design read off the dissertation's equation gets wrong for this rod. Differences "
        "are the printed equation's value minus the rod's, in per cent of the rod's; docs/exact.md says "
        "where the two forms part.</p>"]
    if s.left_out:
        items = "; ".join(text(t) for t in s.left_out)
        out.append(f'<div class="note">The printed equation leaves out what this rod has: {items}. Its '
                   "numbers below are without them, the rod's with them.</div>")
    o = s.operating
    out.append(f"<h3>At {judged(d)} {speed(d, o.omega, o.rpm)}</h3>"
               + _dissertation_operating(o, si))
    peak = s.response.peak
    rod, printed = peak.rod, peak.printed
    out.append("<p>The largest response over the studied range: the rod's "
               + (num(rod.amplitude_mm, ".4g", "mm") if si else num(rod.amplitude, ".5g"))
               + beyond(rod.beyond_validity)
               + f" at {speed(d, rod.omega, rod.rpm, fmt='.4g')}, the printed equation's "
               + (num(printed.amplitude_mm, ".4g", "mm") if si else num(printed.amplitude, ".5g"))
               + beyond(printed.beyond_validity)
               + f" at {speed(d, printed.omega, printed.rpm, fmt='.4g')} "
               f"({_opt(peak.amplitude_percent, '+.3g', '%')}).</p>")
    rpm = s.response.rpm_range or ()
    rng = " to ".join(speed(d, s.response.omega_range[i], rpm[i] if i < len(rpm) else None, fmt=".4g")
                      for i in (0, 1))
    out.append(f"<h3>Special points from {rng}</h3><p>Each fold (LP), period doubling (PD) and "
               "Neimark-Sacker point (NS) of the rod's response beside the same point of the printed "
               "equation's (points of one kind paired in their order along the branches when both have "
               "as many, else the nearest within 10 % in speed).</p>" + _dissertation_points(d, si))
    iv = _dissertation_interval(d, si)
    if iv:
        out.append("<h3>Principal parametric instability interval</h3>" + iv)
    cap = ("<b>The dissertation's equation against the rod.</b> The frequency response of the rod this "
           "report analyses (thin blue line) and of eq. (4.21) as printed with the same S, xi and damping "
           "(wide orange band: where the two agree the blue line runs inside it), over the studied range; "
           f"dashed where unstable; the dotted line is {judged(d)}.")
    out.append(fig(figs, "dissertation", cap, "the dissertation's equation against the rod"))
    out.append(warnings_of(s))
    return "".join(out)
