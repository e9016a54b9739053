"""The parametric instability: its interval at the operating speed and the tongues.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import esc, flag, has, num, table, text, val
from cranksynth.report.data import Interval, Num, ReportData
from cranksynth.report.sections.common import failed, fig, si_on, warnings_of


def _interval_rows(d: ReportData) -> list[list[str]]:
    si = si_on(d)
    s = d.instability
    rows = []
    if _neither_end(s):
        span = f"Omega {num(s.omega_range[0], '.4g')} to {num(s.omega_range[1], '.4g')}"
        for key in ("PD1", "PD2", "width"):
            rows.append([key, f"not found in {span}", "&ndash;", ""])
        return rows
    for key, p in (("pd1", s.pd1), ("pd2", s.pd2)):
        if p is None:
            b = next((x for x in s.bounds or () if val(x.end) == key.upper()), None)
            if b is None:
                rows.append([key.upper(), "&ndash;", "&ndash;", ""])
                continue
            rel = {"<": "&lt; ", ">": "&gt; "}[val(b.relation)]
            rows.append(
                [
                    f"{key.upper()} (beyond the search range)",
                    rel + num(b.omega, ".7f"),
                    (rel + num(b.rpm, ".1f")) if si else "&ndash;",
                    "",
                ]
            )
            continue
        rows.append(
            [
                text(p.label),
                num(p.omega, ".7f"),
                num(p.rpm, ".1f") if si else "&ndash;",
                num(p.amplitude, ".5g"),
            ]
        )
    lower = val(s.status) == "bound"
    rows.append(
        [
            "width" + (" (a lower bound)" if lower else ""),
            ("&ge; " if lower else "") + num(s.width, ".6f"),
            (("&ge; " if lower else "") + num(s.width_rpm, ".1f")) if si else "&ndash;",
            "",
        ]
    )
    return rows


def _neither_end(s: Interval) -> bool:
    """A BOUND interval with neither period doubling located: its width is the search range's."""
    return val(s.status) == "bound" and s.pd1 is None and s.pd2 is None


def _tongue_bounded(d: ReportData, par: str) -> str:
    """What a distributed rod's bounded tongue covers (its bounds, the step limit, complete or not)."""
    t = d.tongue
    b = t.bounded
    if b is None:
        return ""
    given = []
    if not val(b.given_bounds):
        given.append(f"{par} from 0 to {num(b.factor, 'g')} times the design's")
    if not val(b.given_omega):
        given.append(f"Omega over the located PD1 and PD2 widened by {num(b.window, 'g')} of the "
                     "interval's width on each side")
    why = (f" The distributed rod's default bounds: {'; '.join(given)}." if given
           else " The bounds are the study's tongue.bounds and tongue.omega.")

    def mm(x: tuple[Num, ...] | None) -> str:
        if x is None:
            return ""
        return f" (crank radius {num(x[0], '.4g')} to {num(x[1], '.4g')} mm)"

    def rpm(x: tuple[Num, ...] | None) -> str:
        if x is None:
            return ""
        return f" ({num(x[0], '.0f')} to {num(x[1], '.0f')} rpm)"

    cov = (
        f"{par} {num(b.covered[0], '.5g')} to {num(b.covered[1], '.5g')}{mm(b.covered_mm)}, "
        f"Omega {num(b.omega_covered[0], '.6g')} to {num(b.omega_covered[1], '.6g')}"
        f"{rpm(b.omega_covered_rpm)}"
    )
    if val(t.complete):
        end = f"both ends of the curve left those bounds; it covers {cov}."
    else:
        end = f"the curve stopped inside them ({text(t.stop_reason)}); it covers only {cov}."
    return (
        f"<p>For the distributed rod the tongue is continued over {par} "
        f"{num(t.bounds[0], '.5g')} to {num(t.bounds[1], '.5g')}{mm(b.bounds_mm)} "
        f"and Omega {num(t.omega_bounds[0], '.6g')} to {num(t.omega_bounds[1], '.6g')}"
        f"{rpm(b.omega_bounds_rpm)}, at most {num(b.max_steps, 'd')} steps each way "
        f"from the PD: {end}{why}</p>"
    )


def _tongue(d: ReportData, figs: dict) -> str:
    t = d.tongue
    out = []
    par = esc(val(t.parameter))
    tip = ""
    if t.tip is not None:
        tip = (
            f" The tongue's tip, the least {par} at which this damped rod can be parametrically "
            f"unstable, is at {par} = {num(t.tip.value, '.5g')}, Omega = "
            f"{num(t.tip.omega, '.5g')}"
        )
        if has(t.tip.crank_radius_mm):
            tip += f" (a crank radius of {num(t.tip.crank_radius_mm, '.3g')} mm)"
        tip += (
            f"; this design's {par} = {num(t.design_value, '.5g')} is "
            f"{num(t.margin_factor, '.3g')} times that."
        )
    out.append(
        f"<p>The PD curve was continued in (Omega, {par}) with "
        f"{num(t.n_points, 'd')} points ({text(t.stop_reason)}).{tip}</p>"
    )
    out.append(_tongue_bounded(d, par))
    cap = (
        f"<b>Instability tongue.</b> The period-doubling curve in the (Omega, {par}) plane: inside "
        "(shaded, closed along the plot's bounds where the curve leaves them) the period-1 response is "
        "parametrically unstable. The dashed line is this design; its intersections are PD1 and PD2 of "
        "the table above; the triangle marks the tip."
    )
    out.append(fig(figs, "tongue", cap, "instability tongue"))
    return "".join(out)


def section_instability(d: ReportData, figs: dict) -> str:
    s = d.instability
    if not s.given or has(s.not_studied):
        return failed(s)
    out = [warnings_of(s)]
    status = val(s.status)
    if status == "no_interval":
        out.append(
            f"<p>The response at Omega = {num(s.near, 'g')} is stable against period "
            "doubling: there is no principal parametric instability interval at this design "
            f"(width {num(s.width, 'g')}).</p>"
        )
    elif status == "other_instability":
        out.append(
            f"<p>The response at Omega = {num(s.near, 'g')} is unstable for another "
            "reason than period doubling (a multiplier beyond +1): there is no parametric interval to "
            "measure.</p>"
        )
    elif _neither_end(s):
        span = f"{num(s.omega_range[0], '.4g')} to {num(s.omega_range[1], '.4g')}"
        out.append(
            f"<p>Principal parametric resonance near Omega = {num(s.near, 'g')}: the period-1 "
            "response there is period-doubling unstable, and neither period doubling bounding that "
            f"instability was found in the searched range Omega {span}, so the interval's ends and width "
            "are not known (the instability covers at least the part of the range the branch "
            "followed).</p>"
        )
        out.append(table(["", "Omega", "rpm", "max |v|"], _interval_rows(d), {1, 2, 3}))
    else:
        span = f"{num(s.omega_range[0], '.4g')} to {num(s.omega_range[1], '.4g')}"
        out.append(
            f"<p>Principal parametric resonance near Omega = {num(s.near, 'g')}, searched "
            f"over Omega {span}: the period-1 response loses stability at PD1 and regains it at PD2 "
            f"(both ends located: {flag(s.complete, good=None)}).</p>"
        )
        out.append(table(["", "Omega", "rpm", "max |v|"], _interval_rows(d), {1, 2, 3}))
    out.append(failed(d.tongue))
    if val(d.tongue.available):
        out.append(_tongue(d, figs))
    elif has(d.tongue.note):
        out.append(f"<p>{text(d.tongue.note)}</p>")
    return "".join(out)
