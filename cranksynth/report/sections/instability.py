"""The parametric instability: its interval at the operating speed and the tongues.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import Renderer, esc, table
from cranksynth.report.sections.common import failed, fig, si_on, warnings_of


def _interval_rows(r: Renderer) -> list[list[str]]:
    si = si_on(r)
    rows = []
    if _neither_end(r):
        span = (f"Omega {r.num('instability.omega_range.0', '.4g')} to "
                f"{r.num('instability.omega_range.1', '.4g')}")
        for key in ("PD1", "PD2", "width"):
            rows.append([key, f"not found in {span}", "&ndash;", ""])
        return rows
    for key in ("pd1", "pd2"):
        if r.get(f"instability.{key}") is None:
            b = next(
                (i for i, x in enumerate(r.get("instability.bounds") or []) if x.get("end") == key.upper()),
                None,
            )
            if b is None:
                rows.append([key.upper(), "&ndash;", "&ndash;", ""])
                continue
            k = f"instability.bounds.{b}"
            rel = {"<": "&lt; ", ">": "&gt; "}[r.get(k + ".relation")]
            rows.append(
                [
                    f"{key.upper()} (beyond the search range)",
                    rel + r.num(k + ".omega", ".7f"),
                    (rel + r.num(k + ".rpm", ".1f")) if si else "&ndash;",
                    "",
                ]
            )
            continue
        rows.append(
            [
                r.text(f"instability.{key}.label"),
                r.num(f"instability.{key}.omega", ".7f"),
                r.num(f"instability.{key}.rpm", ".1f") if si else "&ndash;",
                r.num(f"instability.{key}.amplitude", ".5g"),
            ]
        )
    lower = r.get("instability.status") == "bound"
    rows.append(
        [
            "width" + (" (a lower bound)" if lower else ""),
            ("&ge; " if lower else "") + r.num("instability.width", ".6f"),
            (("&ge; " if lower else "") + r.num("instability.width_rpm", ".1f")) if si else "&ndash;",
            "",
        ]
    )
    return rows


def _neither_end(r: Renderer) -> bool:
    """A BOUND interval with neither period doubling located: its width is the search range's."""
    return (r.get("instability.status") == "bound" and r.get("instability.pd1") is None
            and r.get("instability.pd2") is None)


def _tongue_bounded(r: Renderer, par: str) -> str:
    """What a distributed rod's bounded tongue covers (its bounds, the step limit, complete or not)."""
    b = "tongue.bounded"
    if not r.has(b):
        return ""
    given = []
    if not r.get(b + ".given_bounds"):
        given.append(f"{par} from 0 to {r.num(b + '.factor', 'g')} times the design's")
    if not r.get(b + ".given_omega"):
        given.append(f"Omega over the located PD1 and PD2 widened by {r.num(b + '.window', 'g')} of the "
                     "interval's width on each side")
    why = (f" The distributed rod's default bounds: {'; '.join(given)}." if given
           else " The bounds are the study's tongue.bounds and tongue.omega.")
    def mm(key: str) -> str:
        if not r.has(key):
            return ""
        return f" (crank radius {r.num(key + '.0', '.4g')} to {r.num(key + '.1', '.4g')} mm)"

    def rpm(key: str) -> str:
        if not r.has(key):
            return ""
        return f" ({r.num(key + '.0', '.0f')} to {r.num(key + '.1', '.0f')} rpm)"

    cov = (
        f"{par} {r.num(b + '.covered.0', '.5g')} to {r.num(b + '.covered.1', '.5g')}{mm(b + '.covered_mm')}, "
        f"Omega {r.num(b + '.omega_covered.0', '.6g')} to {r.num(b + '.omega_covered.1', '.6g')}"
        f"{rpm(b + '.omega_covered_rpm')}"
    )
    if r.get("tongue.complete"):
        end = f"both ends of the curve left those bounds; it covers {cov}."
    else:
        end = f"the curve stopped inside them ({r.text('tongue.stop_reason')}); it covers only {cov}."
    return (
        f"<p>For the distributed rod the tongue is continued over {par} "
        f"{r.num('tongue.bounds.0', '.5g')} to {r.num('tongue.bounds.1', '.5g')}{mm(b + '.bounds_mm')} "
        f"and Omega {r.num('tongue.omega_bounds.0', '.6g')} to {r.num('tongue.omega_bounds.1', '.6g')}"
        f"{rpm(b + '.omega_bounds_rpm')}, at most {r.num(b + '.max_steps', 'd')} steps each way "
        f"from the PD: {end}{why}</p>"
    )


def section_instability(r: Renderer, figs: dict) -> str:
    if not r.has("instability") or r.has("instability.not_studied"):
        return failed(r, "instability")
    out = [warnings_of(r, "instability")]
    status = r.get("instability.status")
    if status == "no_interval":
        out.append(
            f"<p>The response at Omega = {r.num('instability.near', 'g')} is stable against period "
            "doubling: there is no principal parametric instability interval at this design "
            f"(width {r.num('instability.width', 'g')}).</p>"
        )
    elif status == "other_instability":
        out.append(
            f"<p>The response at Omega = {r.num('instability.near', 'g')} is unstable for another "
            "reason than period doubling (a multiplier beyond +1): there is no parametric interval to "
            "measure.</p>"
        )
    elif _neither_end(r):
        span = f"{r.num('instability.omega_range.0', '.4g')} to {r.num('instability.omega_range.1', '.4g')}"
        out.append(
            f"<p>Principal parametric resonance near Omega = {r.num('instability.near', 'g')}: the period-1 "
            "response there is period-doubling unstable, and neither period doubling bounding that "
            f"instability was found in the searched range Omega {span}, so the interval's ends and width "
            "are not known (the instability covers at least the part of the range the branch "
            "followed).</p>"
        )
        out.append(table(["", "Omega", "rpm", "max |v|"], _interval_rows(r), {1, 2, 3}))
    else:
        span = f"{r.num('instability.omega_range.0', '.4g')} to {r.num('instability.omega_range.1', '.4g')}"
        out.append(
            f"<p>Principal parametric resonance near Omega = {r.num('instability.near', 'g')}, searched "
            f"over Omega {span}: the period-1 response loses stability at PD1 and regains it at PD2 "
            f"(both ends located: {r.flag('instability.complete', good=None)}).</p>"
        )
        out.append(table(["", "Omega", "rpm", "max |v|"], _interval_rows(r), {1, 2, 3}))
    out.append(failed(r, "tongue"))
    if r.get("tongue.available"):
        par = esc(r.get("tongue.parameter"))
        tip = ""
        if r.has("tongue.tip"):
            tip = (
                f" The tongue's tip, the least {par} at which this damped rod can be parametrically "
                f"unstable, is at {par} = {r.num('tongue.tip.value', '.5g')}, Omega = "
                f"{r.num('tongue.tip.omega', '.5g')}"
            )
            if r.has("tongue.tip.crank_radius_mm"):
                tip += f" (a crank radius of {r.num('tongue.tip.crank_radius_mm', '.3g')} mm)"
            tip += (
                f"; this design's {par} = {r.num('tongue.design_value', '.5g')} is "
                f"{r.num('tongue.margin_factor', '.3g')} times that."
            )
        out.append(
            f"<p>The PD curve was continued in (Omega, {par}) with "
            f"{r.num('tongue.n_points', 'd')} points ({r.text('tongue.stop_reason')}).{tip}</p>"
        )
        out.append(_tongue_bounded(r, par))
        cap = (
            f"<b>Instability tongue.</b> The period-doubling curve in the (Omega, {par}) plane: inside "
            "(shaded, closed along the plot's bounds where the curve leaves them) the period-1 response is "
            "parametrically unstable. The dashed line is this design; its intersections are PD1 and PD2 of "
            "the table above; the triangle marks the tip."
        )
        out.append(fig(r, figs, "tongue", cap, "instability tongue"))
    elif r.has("tongue.note"):
        out.append(f"<p>{r.text('tongue.note')}</p>")
    return "".join(out)
