"""The frequency response: its special points, the unstable and fold bands, the period doublings.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import num, table, text, val
from cranksynth.report.data import IntervalEnd, ReportData
from cranksynth.report.sections.common import (
    beyond,
    failed,
    fig,
    si_on,
    sp_head,
    sp_rows,
    speed,
    stress_on,
    warnings_of,
)


def _bands(d: ReportData) -> str:
    ui = d.response.unstable_intervals or ()
    if not ui:
        return ""
    items = []
    for u in ui:
        lo = speed(d, u.from_.omega, u.from_.rpm, val(u.from_.relation), ".7f")
        hi = speed(d, u.to.omega, u.to.rpm, val(u.to.relation), ".7f")
        beside = [_checked_end(e) for e in (u.from_, u.to) if e.checked is not None and val(e.checked.stable)]
        items.append(f"<li>{text(u.from_.label)} to {text(u.to.label)}: {lo} to {hi}"
                     + "".join(beside) + "</li>")
    return (
        "<p>The period-1 response is unstable between these located special points. An end at the "
        "computed range's bound is checked by the orbit found from rest there (as <code>cranksynth "
        "orbit</code> finds it): where that orbit is unstable too the band runs past the range and the "
        "end is shown as a bound; where it is stable the band is an unstable branch beside it and stops "
        "there.</p><ul>" + "".join(items) + "</ul>"
    )


def _checked_end(e: IntervalEnd) -> str:
    """The orbit found from rest at a band's end on the range bound, where it is stable."""
    c = e.checked
    amp = num(c.amplitude, ".5g")
    mm = f" ({num(c.amplitude_mm, '.4g')} mm)" if val(c.amplitude_mm) else ""
    return f"; at the {text(e.label)} the orbit found from rest is stable, max |v| = {amp}{mm}"


def _pd_table(d: ReportData) -> str:
    pb = d.pd_branches.branches or ()
    if not pb:
        return ""
    si = si_on(d)
    rows, wild = [], []
    for b in pb:
        sps = (
            ", ".join(f"{text(p.label)} at Omega {num(p.omega, '.6f')}" for p in b.special_points or ())
            or "&ndash;"
        )
        amp = num(b.max_amplitude_mm, ".4g") + "&nbsp;mm" if si else num(b.max_amplitude, ".4g")
        rows.append(
            [
                text(b.from_),
                num(b.from_omega, ".7f"),
                num(b.n_points, "d"),
                f"{num(b.omega_min, '.5f')} to {num(b.omega_max, '.5f')}",
                amp + beyond(b.beyond_validity),
                sps,
                text(b.stop_reason),
            ]
        )
        if val(b.beyond_validity):
            wild.append(text(b.from_))
    out = "<h3>Period-2 branches</h3>" + pd_bounded(d) + table(
        ["from", "Omega at the PD", "points", "Omega range", "largest amplitude", "special points", "end"],
        rows,
        {1, 2},
    )
    if wild:
        out += (
            '<div class="note">The period-2 branch from ' + ", ".join(wild) + " reaches amplitudes beyond "
            f"the model's validity bound (max |v| / L = {num(d.design.validity, 'g')}): that part is "
            "drawn for completeness, not as a prediction; the rod there would resonate far beyond its "
            "elastic range.</div>"
        )
    return out


def pd_bounded(d: ReportData) -> str:
    """What a distributed rod's bounded period-2 branches cover (the window, the step limit,
    each branch cut by it)."""
    b = d.pd_branches.bounded
    if b is None or b.omega is None:
        return ""
    rng = f"Omega {num(b.omega[0], '.6g')} to {num(b.omega[1], '.6g')}"
    if si_on(d):
        rng += f" ({num(b.rpm[0], '.0f')} to {num(b.rpm[1], '.0f')} rpm)"
    cut = []
    for row in d.pd_branches.branches or ():
        if val(row.stop) == "max_steps":
            cut.append(f"{text(row.from_)} (Omega {num(row.omega_min, '.6g')} to "
                       f"{num(row.omega_max, '.6g')})")
    end = (
        "the step limit stopped the branch from " + ", ".join(cut) + ": it covers only that range."
        if cut
        else "each branch ended at that window or rejoined the period-1 response."
    )
    return (
        f"<p>For the distributed rod the period-2 branches are followed over {rng} only: the located "
        f"period doublings widened by {num(b.window, 'g')} of their spread on each side, inside the "
        f"response range, at most {num(b.max_steps, 'd')} continuation steps each; {end}</p>"
    )


def _end_check(d: ReportData, si: bool) -> str:
    c = d.response.peak.end_check
    if c is None or not val(c.found):
        return "none (no periodic orbit converges there from the default starts)"
    return (f"another one: max |v| = {num(c.amplitude, '.5g')}"
            + (f" ({num(c.amplitude_mm, '.4g')} mm)" if si and val(c.amplitude_mm) else "")
            + (", stable" if val(c.stable) else ", unstable"))


def section_response(d: ReportData, figs: dict) -> str:
    s = d.response
    if not s.given:
        return failed(s)
    si = si_on(d)
    peak = s.peak
    rng = f"Omega = {num(s.omega_range[0], 'g')} to {num(s.omega_range[1], 'g')}"
    if si:
        rng += f" ({num(s.rpm_range[0], '.0f')} to {num(s.rpm_range[1], '.0f')} rpm)"
    out = [
        warnings_of(s),
        f"<p>The periodic response was continued by pseudo-arclength over {rng}: "
        f"{num(s.n_points, 'd')} points, stopped because: {text(s.stop_reason)}. "
        f"Its largest amplitude is max |v| = {num(peak.amplitude, '.5g')}"
        + (f" ({num(peak.amplitude_mm, '.4g')} mm at mid-span)" if si else "")
        + f" at Omega = {num(peak.omega, '.5g')}"
        + (f" ({num(peak.rpm, '.0f')} rpm)" if si else "")
        + beyond(peak.beyond_validity)
        + ".</p>",
    ]
    if val(peak.other_orbit):
        out.append(f'<div class="note">That largest amplitude is at an end of the range, on an orbit the '
                   f"branch reached by continuation; the orbit found from rest at that speed is "
                   f"{_end_check(d, si)}. "
                   "Both coexist there; which one the rod is on depends on how it got there.</div>")
    head, right = sp_head(si, stress_on(d))
    rows = sp_rows(d, s.special_points, si)
    out.append("<h3>Special points of the period-1 response</h3>")
    out.append(table(head, rows, right) if rows else "<p>No special points in the range.</p>")
    out.append(_bands(d))
    out.append(failed(d.pd_branches))
    out.append(_pd_table(d))
    wild = val(s.n_beyond_validity) or any(val(b.beyond_validity) for b in (d.pd_branches.branches or ()))
    cap = (
        "<b>Frequency response.</b> Amplitude max |v| of the periodic response against the frequency "
        "ratio Omega (crank speed on the top axis): solid stable, dashed unstable; circles are folds "
        "(LP), squares period doublings (PD). The period-2 branches born at the PDs are drawn too. The "
        "amplitude axis is linear near zero and logarithmic above"
        + (f"; above the dotted line (max |v| / L = {num(d.design.validity, 'g')}) the amplitudes are "
           "beyond the model's validity." if wild else ".")
    )
    out.append(fig(figs, "response", cap, "frequency response"))
    cap = (
        "<b>Stability along the branches.</b> The largest modulus of the Floquet multipliers; above 1 "
        "(shaded between the located special points) the period-1 response is unstable. Folds cross 1 "
        "with a multiplier +1, period doublings with -1."
    )
    out.append(fig(figs, "stability", cap, "spectral radius along the branch"))
    return "".join(out)
