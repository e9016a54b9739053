"""The multiple-scales predictions against the numerics.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import Renderer, table
from cranksynth.report.sections.common import failed, fig, si_on, warnings_of


def section_mms(r: Renderer, figs: dict) -> str:
    out = [failed(r, "mms")]
    if not r.get("mms.available"):
        out.append(
            '<div class="note">No multiple-scales (MMS) comparison for this rod: '
            f"{r.text('mms.note')}. The numerical results above do not depend on it.</div>"
        )
        return "".join(out)
    si = si_on(r)
    rows, outside = [], []
    for i, c in enumerate(r.get("mms.comparison") or []):
        k = f"mms.comparison.{i}"
        if c.get("valid") is False:
            outside.append(f"{r.text(k + '.mms_label')} at Omega = {r.num(k + '.omega_mms', '.4g')} "
                           f"(its formula holds for Omega {r.num(k + '.window.0', '.4g')} to "
                           f"{r.num(k + '.window.1', '.4g')})")
            continue
        rows.append(
            [
                r.text(f"{k}.kind"),
                r.text(f"{k}.label"),
                r.num(f"{k}.omega_numerics", ".6f"),
                r.text(f"{k}.mms_label"),
                r.num(f"{k}.omega_mms", ".6f"),
                r.num(f"{k}.difference", "+.2e"),
                r.num(f"{k}.relative_difference", "+.2%"),
            ]
            + ([r.num(f"{k}.rpm_numerics", ".1f"), r.num(f"{k}.rpm_mms", ".1f")] if si else [])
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
    out.append(warnings_of(r, "mms"))
    out.append(table(head, rows, {2, 4, 5, 6, 7, 8}) if rows else "<p>No MMS special points.</p>")
    if outside:
        out.append('<div class="note">MMS special points outside their formula\'s validity, compared with '
                   "nothing: " + "; ".join(outside) + ".</div>")
    if r.get("mms.note"):
        out.append(f'<div class="note">{r.text("mms.note")}</div>')
    cap = (
        "<b>Multiple scales against numerics.</b> The numerical frequency response (max |v|, blue) with the "
        "MMS special points (crosses, or dotted lines where the MMS gives no amplitude) and the MMS "
        "curves, one colour per harmonic (each is the amplitude of that harmonic of the response, not max "
        "|v|; dashed where the MMS predicts it unstable)."
    )
    out.append(fig(r, figs, "mms", cap, "MMS against numerics"))
    return "".join(out)
