"""The optimization: its result, local minima, the optimum as hardware and its certificate.

The same body serves the study page and the optimization result's own page.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import esc, flag, num, table, text, val
from cranksynth.report.data import Certificate, Optimization, OptimumSI, ReportData
from cranksynth.report.sections.common import (
    failed,
    fig,
    hardware,
    si_on,
    sp_head,
    sp_rows,
    speed,
    warnings_of,
)


def _local_minima(o: Optimization) -> str:
    mins = o.local_minima or ()
    if not mins:
        return ""
    names = list((mins[0].variables or {}).keys())
    rows = []
    for m in mins:
        spread = m.spread or {}
        flat = "; ".join(f"<code>{esc(n.value)}</code> {num(spread[n.value][0], '.4g')} to "
                         f"{num(spread[n.value][1], '.4g')}" for n in m.inactive or ())
        rows.append(
            [num((m.variables or {}).get(n), ".6g") for n in names]
            + [num(m.objective, ".6g"), num(m.starts, "d"), flat or "&ndash;"]
        )
    return (
        "<h3>Local minima found</h3><p>The search ran a local SCP from each start (a grid of the box, "
        "its centre, the base design and the multiple-scales suggestions); these are the distinct "
        "feasible end points, best first. End points of one objective value that differ only in "
        "variables the objective does not depend on are one flat minimum: the last column names those "
        "variables and the range their end points span (the variables given are one of them).</p>"
        + table(
            [f"<code>{esc(n)}</code>" for n in names]
            + ["objective", "starts ending here", "flat in (the objective does not depend on)"],
            rows,
            set(range(len(names) + 2)),
        )
    )


def _si_optimum(o: Optimization) -> str:
    if o.si is None:
        return ""
    q = [
        ("m_slider_g", "slider mass", "g", ".4g"),
        ("r_mm", "crank radius", "mm", ".4g"),
        ("mu_c", "Kelvin-Voigt damping coefficient", "Pa s", ".4g"),
        ("mu_b", "bearing friction", "N m s", ".4g"),
        ("mu_s", "slider friction", "N s/m", ".4g"),
    ]
    start = o.start_si or OptimumSI()
    rows = [
        [
            esc(t),
            num(getattr(start, k), f) if o.start_si is not None else "&ndash;",
            num(getattr(o.si, k), f),
            esc(u),
        ]
        for k, t, u, f in q
    ]
    return (
        "<h3>The optimum as hardware</h3>"
        + table(["quantity", "start", "optimum", "unit"], rows, {1, 2})
        + hardware(o.hardware)
    )


def _certificate(d: ReportData, figs: dict, c: Certificate | None) -> str:
    out = ["<h3>Stability certificate</h3>"]
    if c is None:
        out.append(
            '<div class="note">No stability certificate: the problem has no floquet_margin band.</div>'
        )
        return "".join(out)
    band = ""
    if c.omega is not None:
        band = f" over the band Omega = {num(c.omega[0], 'g')} to {num(c.omega[1], 'g')}"
        if c.rpm is not None:
            band += f" ({num(c.rpm[0], '.0f')} to {num(c.rpm[1], '.0f')} rpm)"
    out.append(
        f"<p>Certificate ({text(c.type)}){band}: "
        f"{flag(c.certified, 'CERTIFIED', 'NOT CERTIFIED')}; "
        f"{num(c.n_samples, 'd')} sampled monodromy matrices, largest certified bound "
        f"rho = {num(c.max_rho, '.6f')} against the required rho_max = "
        f"{num(c.rho_max, 'g')}.</p>"
    )
    if val(c.operating_inside) is not None:
        inside = val(c.operating_inside)
        out.append(
            f'<p class="{"ok" if inside else "bad"}">The operating speed '
            f"{speed(d, c.operating_omega, c.operating_rpm)} is "
            + (
                "inside the certified band."
                if inside
                else "OUTSIDE the certified band: the certificate says nothing about it."
            )
            + "</p>"
        )
    out.append(f'<div class="claim">{text(c.claim)}</div>')
    if c.reasons:
        out.append("<ul>" + "".join(f"<li>{text(t)}</li>" for t in c.reasons) + "</ul>")
    cap = (
        "<b>Stability certificate.</b> The largest Floquet multiplier modulus along the continued branch "
        "over the certified band (line) and the bound rho_i certified at each sample by a Lyapunov "
        "matrix P_i (triangles), against the required rho_max (dashed); the operating speed is the "
        "vertical line."
    )
    out.append(fig(figs, "certificate", cap, "stability certificate"))
    return "".join(out)


def _constraints(o: Optimization) -> str:
    out = []
    rows = [[text(c.constraint), num(c.value, ".4e")] for c in o.tightest or ()]
    if rows:
        out.append(
            "<h3>Tightest constraints at the optimum</h3>"
            + table(["constraint", "g (>= 0 holds)"], rows, {1})
        )
    rows = [[text(c.constraint), num(c.value, ".4e"), flag(c.satisfied)] for c in o.constraints or ()]
    if rows:
        out.append(
            "<details><summary>All constraint samples</summary>"
            + table(["constraint", "g", "satisfied"], rows, {1})
            + "</details>"
        )
    return "".join(out)


def optimization_body(d: ReportData, figs: dict) -> str:
    """The optimization's result (``d.optimization``): the study page's section and the body of an
    optimization result's own page."""
    o = d.optimization
    out = [failed(o), warnings_of(o)]
    if o.variables is None:
        return "".join(out)
    ok = val(o.success)
    out.append(
        f"<p>Problem <b>{text(o.name)}</b>: minimize {text(o.objective_type)} by "
        f"{text(o.method)} over the variables below, subject to "
        f"{num(o.n_constraints, 'd')} constraint samples (g &ge; 0). Result: "
        f"{flag(o.success, 'success', 'no success')} after {num(o.iterations, 'd')} "
        f"iterations; {text(o.message)}.</p>"
    )
    b = o.bounded
    if b is not None:
        out.append(
            f"<p>For the distributed rod the optimization is one SCP run from the study's design, at most "
            f"{num(b.max_iter, 'd')} iterations"
            + (": it stopped at that limit." if val(b.at_limit) else ".")
            + "</p>"
        )
    if not ok:
        out.append(
            '<div class="fail">The optimizer did not find a converged feasible design; the design '
            "shown is the best it reached.</div>"
        )
    rows = []
    for v in o.variables:
        rows.append(
            [
                f"<code>{text(v.name)}</code>",
                num(v.lower, ".4g"),
                num(v.upper, ".4g"),
                num(v.start, ".6g"),
                num(v.optimum, ".6g"),
                flag(v.at_bound, "at a bound", "interior", good=None),
            ]
        )
    out.append(table(["variable", "lower", "upper", "start", "optimum", ""], rows, {1, 2, 3, 4}))
    out.append(
        f"<p>Objective: {num(o.objective_start, '.6g')} at the start, "
        f"{num(o.objective, '.6g')} at the optimum; largest normalized constraint violation "
        f"{num(o.max_violation, '.2e')}; {num(o.n_satisfied, 'd')} of "
        f"{num(o.n_constraints, 'd')} constraint samples satisfied. Wall time "
        f"{num((o.timings or {}).get('total'), '.2f')} s.</p>"
    )
    out.append(_si_optimum(o))
    out.append(_local_minima(o))
    out.append(_constraints(o))
    if o.response_after is not None:
        rows = sp_rows(d, o.response_after.special_points, si_on(d), stress=False)
        head, right = sp_head(si_on(d), False)
        out.append(
            "<h3>Special points of the optimized design</h3>"
            + (table(head, rows, right) if rows else "<p>None in the range.</p>")
        )
    both = "optimization" in figs and o.response_after is not None
    cap = (
        "<b>Optimization.</b> The objective per iteration (with the largest constraint violation, red, "
        "where non-zero)"
        + (
            ", and the frequency response near the parametric resonance before (grey) and after (green)."
            if both
            else "."
        )
    )
    out.append(fig(figs, "optimization", cap, "optimization history"))
    if b is not None and val(b.uncertified_band):
        out.append(
            '<h3>Stability certificate</h3><div class="note">No stability certificate: the Lyapunov SDP '
            "of the floquet_margin band is not computed for the distributed rod (it grows like n^6 in the "
            f"rod's {num(b.states, 'd')} states; <code>cs.optimize(problem, certify=True)</code> "
            "computes it). The band is checked at its sampled speeds only (the constraint samples "
            "above).</div>"
        )
    else:
        out.append(_certificate(d, figs, o.certificate))
    return "".join(out)


def section_optimization(d: ReportData, figs: dict) -> str:
    if not d.optimization.given:
        return "<p>No optimization in this study.</p>"
    return optimization_body(d, figs)
