"""The multiple-scales predictions against the numerics.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import num, table, text, val
from cranksynth.report.data import ReportData
from cranksynth.report.sections.common import failed, fig, si_on, warnings_of


def section_mms(d: ReportData, figs: dict) -> str:
    m = d.mms
    out = [failed(m)]
    if not val(m.available):
        out.append(
            '<div class="note">No multiple-scales (MMS) comparison for this rod: '
            f"{text(m.note)}. The numerical results above do not depend on it.</div>"
        )
        return "".join(out)
    si = si_on(d)
    rows, outside = [], []
    for c in m.comparison or ():
        if val(c.valid) is False:
            outside.append(f"{text(c.mms_label)} at Omega = {num(c.omega_mms, '.4g')} "
                           f"(its formula holds for Omega {num(c.window[0], '.4g')} to "
                           f"{num(c.window[1], '.4g')})")
            continue
        rows.append(
            [
                text(c.kind),
                text(c.label),
                num(c.omega_numerics, ".6f"),
                text(c.mms_label),
                num(c.omega_mms, ".6f"),
                num(c.difference, "+.2e"),
                num(c.relative_difference, "+.2%"),
            ]
            + ([num(c.rpm_numerics, ".1f"), num(c.rpm_mms, ".1f")] if si else [])
        )
    head = ["kind", "numerics", "Omega (numerics)", "MMS", "Omega (MMS)", "MMS - numerics", "relative"] + (
        ["rpm (numerics)", "rpm (MMS)"] if si else []
    )
    out.append(
        "<p>Each special point of the numerical response is paired with the nearest MMS prediction of "
        "the same kind (chapter 4 of the dissertation) inside the neighbourhood of the prediction's "
        "resonance (Omega within 25 % of 1 for the primary folds, of 2 for the parametric PDs, of 1/3 "
        "for the superharmonic's folds), where its formula holds. The numerics are the reference; the MMS is "
        "a small-amplitude, weakly-nonlinear, small-xi approximation, and its errors here are errors "
        "of that approximation (docs/mms.md).</p>"
    )
    out.append(warnings_of(m))
    out.append(table(head, rows, {2, 4, 5, 6, 7, 8}) if rows else "<p>No MMS special points.</p>")
    if outside:
        out.append('<div class="note">MMS special points outside their formula\'s validity, compared with '
                   "nothing: " + "; ".join(outside) + ".</div>")
    if val(m.note):
        out.append(f'<div class="note">{text(m.note)}</div>')
    cap = (
        "<b>Multiple scales against numerics.</b> The numerical frequency response (max |v|, blue) with the "
        "MMS special points (crosses, or dotted lines where the MMS gives no amplitude) and the MMS "
        "curves, one colour per harmonic (each is the amplitude of that harmonic of the response, not max "
        "|v|; dashed where the MMS predicts it unstable)."
    )
    out.append(fig(figs, "mms", cap, "MMS against numerics"))
    return "".join(out)
