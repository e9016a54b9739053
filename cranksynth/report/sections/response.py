"""The frequency response: its special points, the unstable and fold bands, the period doublings.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import Renderer, table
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


def _bands(r: Renderer) -> str:
    ui = r.get("response.unstable_intervals") or []
    if not ui:
        return ""
    items = []
    for i, _ in enumerate(ui):
        k = f"response.unstable_intervals.{i}"
        lo = speed(r, f"{k}.from.omega", f"{k}.from.rpm", r.get(f"{k}.from.relation"), ".7f")
        hi = speed(r, f"{k}.to.omega", f"{k}.to.rpm", r.get(f"{k}.to.relation"), ".7f")
        beside = [_checked_end(r, f"{k}.{e}") for e in ("from", "to") if r.get(f"{k}.{e}.checked.stable")]
        items.append(f"<li>{r.text(k + '.from.label')} to {r.text(k + '.to.label')}: {lo} to {hi}"
                     + "".join(beside) + "</li>")
    return (
        "<p>The period-1 response is unstable between these located special points. An end at the "
        "computed range's bound is checked by the orbit found from rest there (as <code>cranksynth "
        "orbit</code> finds it): where that orbit is unstable too the band runs past the range and the "
        "end is shown as a bound; where it is stable the band is an unstable branch beside it and stops "
        "there.</p><ul>" + "".join(items) + "</ul>"
    )


def _checked_end(r: Renderer, k: str) -> str:
    """The orbit found from rest at a band's end on the range bound, where it is stable."""
    amp = r.num(f"{k}.checked.amplitude", ".5g")
    mm = f" ({r.num(f'{k}.checked.amplitude_mm', '.4g')} mm)" if r.get(f"{k}.checked.amplitude_mm") else ""
    return f"; at the {r.text(k + '.label')} the orbit found from rest is stable, max |v| = {amp}{mm}"


def _pd_table(r: Renderer) -> str:
    pb = r.get("pd_branches.branches") or []
    if not pb:
        return ""
    si = si_on(r)
    rows, wild = [], []
    for i, _ in enumerate(pb):
        k = f"pd_branches.branches.{i}"
        sps = (
            ", ".join(
                f"{r.text(f'{k}.special_points.{j}.label')} at Omega "
                f"{r.num(f'{k}.special_points.{j}.omega', '.6f')}"
                for j, _ in enumerate(r.get(f"{k}.special_points") or [])
            )
            or "&ndash;"
        )
        amp = r.num(f"{k}.max_amplitude_mm", ".4g") + "&nbsp;mm" if si else r.num(f"{k}.max_amplitude", ".4g")
        rows.append(
            [
                r.text(f"{k}.from"),
                r.num(f"{k}.from_omega", ".7f"),
                r.num(f"{k}.n_points", "d"),
                f"{r.num(f'{k}.omega_min', '.5f')} to {r.num(f'{k}.omega_max', '.5f')}",
                amp + beyond(r, f"{k}.beyond_validity"),
                sps,
                r.text(f"{k}.stop_reason"),
            ]
        )
        if r.get(f"{k}.beyond_validity"):
            wild.append(r.text(f"{k}.from"))
    out = "<h3>Period-2 branches</h3>" + pd_bounded(r) + table(
        ["from", "Omega at the PD", "points", "Omega range", "largest amplitude", "special points", "end"],
        rows,
        {1, 2},
    )
    if wild:
        out += (
            '<div class="note">The period-2 branch from ' + ", ".join(wild) + " reaches amplitudes beyond "
            f"the model's validity bound (max |v| / L = {r.num('design.validity', 'g')}): that part is "
            "drawn for completeness, not as a prediction; the rod there would resonate far beyond its "
            "elastic range.</div>"
        )
    return out


def pd_bounded(r: Renderer) -> str:
    """What a distributed rod's bounded period-2 branches cover (the window, the step limit,
    each branch cut by it)."""
    b = "pd_branches.bounded"
    if not r.has(b + ".omega"):
        return ""
    rng = f"Omega {r.num(b + '.omega.0', '.6g')} to {r.num(b + '.omega.1', '.6g')}"
    if si_on(r):
        rng += f" ({r.num(b + '.rpm.0', '.0f')} to {r.num(b + '.rpm.1', '.0f')} rpm)"
    cut = []
    for i, row in enumerate(r.get("pd_branches.branches") or []):
        if row.get("stop") == "max_steps":
            k = f"pd_branches.branches.{i}"
            cut.append(f"{r.text(k + '.from')} (Omega {r.num(k + '.omega_min', '.6g')} to "
                       f"{r.num(k + '.omega_max', '.6g')})")
    end = (
        "the step limit stopped the branch from " + ", ".join(cut) + ": it covers only that range."
        if cut
        else "each branch ended at that window or rejoined the period-1 response."
    )
    return (
        f"<p>For the distributed rod the period-2 branches are followed over {rng} only: the located "
        f"period doublings widened by {r.num(b + '.window', 'g')} of their spread on each side, inside the "
        f"response range, at most {r.num(b + '.max_steps', 'd')} continuation steps each; {end}</p>"
    )


def section_response(r: Renderer, figs: dict) -> str:
    if not r.has("response"):
        return failed(r, "response")
    si = si_on(r)
    rng = f"Omega = {r.num('response.omega_range.0', 'g')} to {r.num('response.omega_range.1', 'g')}"
    if si:
        rng += f" ({r.num('response.rpm_range.0', '.0f')} to {r.num('response.rpm_range.1', '.0f')} rpm)"
    out = [
        warnings_of(r, "response"),
        f"<p>The periodic response was continued by pseudo-arclength over {rng}: "
        f"{r.num('response.n_points', 'd')} points, stopped because: {r.text('response.stop_reason')}. "
        f"Its largest amplitude is max |v| = {r.num('response.peak.amplitude', '.5g')}"
        + (f" ({r.num('response.peak.amplitude_mm', '.4g')} mm at mid-span)" if si else "")
        + f" at Omega = {r.num('response.peak.omega', '.5g')}"
        + (f" ({r.num('response.peak.rpm', '.0f')} rpm)" if si else "")
        + beyond(r, "response.peak.beyond_validity")
        + ".</p>",
    ]
    if r.get("response.peak.other_orbit"):
        c = "response.peak.end_check"
        found = (f"another one: max |v| = {r.num(c + '.amplitude', '.5g')}"
                 + (f" ({r.num(c + '.amplitude_mm', '.4g')} mm)" if si and r.get(c + ".amplitude_mm") else "")
                 + (", stable" if r.get(c + ".stable") else ", unstable")) if r.get(c + ".found") else \
            "none (no periodic orbit converges there from the default starts)"
        out.append(f'<div class="note">That largest amplitude is at an end of the range, on an orbit the '
                   f"branch reached by continuation; the orbit found from rest at that speed is {found}. "
                   "Both coexist there; which one the rod is on depends on how it got there.</div>")
    head, right = sp_head(si, stress_on(r))
    rows = sp_rows(r, "response.special_points", si)
    out.append("<h3>Special points of the period-1 response</h3>")
    out.append(table(head, rows, right) if rows else "<p>No special points in the range.</p>")
    out.append(_bands(r))
    out.append(failed(r, "pd_branches"))
    out.append(_pd_table(r))
    cap = (
        "<b>Frequency response.</b> Amplitude max |v| of the periodic response against the frequency "
        "ratio Omega (crank speed on the top axis): solid stable, dashed unstable; circles are folds "
        "(LP), squares period doublings (PD). The period-2 branches born at the PDs are drawn too. The "
        "amplitude axis is linear near zero and logarithmic above"
        + (f"; above the dotted line (max |v| / L = {r.num('design.validity', 'g')}) the amplitudes are "
           "beyond the model's validity." if r.get("response.n_beyond_validity") or any(
               b.get("beyond_validity") for b in (r.get("pd_branches.branches") or [])) else ".")
    )
    out.append(fig(r, figs, "response", cap, "frequency response"))
    cap = (
        "<b>Stability along the branches.</b> The largest modulus of the Floquet multipliers; above 1 "
        "(shaded between the located special points) the period-1 response is unstable. Folds cross 1 "
        "with a multiplier +1, period doublings with -1."
    )
    out.append(fig(r, figs, "stability", cap, "spectral radius along the branch"))
    return "".join(out)
