"""The optimization: its result, local minima, the optimum as hardware and its certificate.

The same body serves the study page and the optimization result's own page.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import Renderer, esc, table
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


def _local_minima(r: Renderer, p: str) -> str:
    mins = r.get(f"{p}.local_minima") or []
    if not mins:
        return ""
    names = list((mins[0].get("variables") or {}).keys())
    rows = []
    for i, m in enumerate(mins):
        k = f"{p}.local_minima.{i}"
        flat = "; ".join(f"<code>{esc(n)}</code> {r.num(f'{k}.spread.{n}.0', '.4g')} to "
                         f"{r.num(f'{k}.spread.{n}.1', '.4g')}" for n in m.get("inactive") or [])
        rows.append(
            [r.num(f"{k}.variables.{n}", ".6g") for n in names]
            + [r.num(f"{k}.objective", ".6g"), r.num(f"{k}.starts", "d"), flat or "&ndash;"]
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


def _si_optimum(r: Renderer, p: str) -> str:
    if not r.has(f"{p}.si"):
        return ""
    q = [
        ("m_slider_g", "slider mass", "g", ".4g"),
        ("r_mm", "crank radius", "mm", ".4g"),
        ("mu_c", "Kelvin-Voigt damping coefficient", "Pa s", ".4g"),
        ("mu_b", "bearing friction", "N m s", ".4g"),
        ("mu_s", "slider friction", "N s/m", ".4g"),
    ]
    rows = [
        [
            esc(t),
            r.num(f"{p}.start_si.{k}", f) if r.has(f"{p}.start_si") else "&ndash;",
            r.num(f"{p}.si.{k}", f),
            esc(u),
        ]
        for k, t, u, f in q
    ]
    return (
        "<h3>The optimum as hardware</h3>"
        + table(["quantity", "start", "optimum", "unit"], rows, {1, 2})
        + hardware(r, f"{p}.hardware")
    )


def _certificate(r: Renderer, figs: dict, c: str) -> str:
    out = ["<h3>Stability certificate</h3>"]
    if not r.has(c):
        out.append(
            '<div class="note">No stability certificate: the problem has no floquet_margin band.</div>'
        )
        return "".join(out)
    band = ""
    if r.has(c + ".omega"):
        band = f" over the band Omega = {r.num(c + '.omega.0', 'g')} to {r.num(c + '.omega.1', 'g')}"
        if r.has(c + ".rpm"):
            band += f" ({r.num(c + '.rpm.0', '.0f')} to {r.num(c + '.rpm.1', '.0f')} rpm)"
    out.append(
        f"<p>Certificate ({r.text(c + '.type')}){band}: "
        f"{r.flag(c + '.certified', 'CERTIFIED', 'NOT CERTIFIED')}; "
        f"{r.num(c + '.n_samples', 'd')} sampled monodromy matrices, largest certified bound "
        f"rho = {r.num(c + '.max_rho', '.6f')} against the required rho_max = "
        f"{r.num(c + '.rho_max', 'g')}.</p>"
    )
    if r.get(c + ".operating_inside") is not None:
        inside = r.get(c + ".operating_inside")
        out.append(
            f'<p class="{"ok" if inside else "bad"}">The operating speed '
            f"{speed(r, c + '.operating_omega', c + '.operating_rpm')} is "
            + (
                "inside the certified band."
                if inside
                else "OUTSIDE the certified band: the certificate says nothing about it."
            )
            + "</p>"
        )
    out.append(f'<div class="claim">{r.text(c + ".claim")}</div>')
    reasons = r.get(c + ".reasons") or []
    if reasons:
        out.append(
            "<ul>"
            + "".join(f"<li>{r.text(f'{c}.reasons.{i}')}</li>" for i, _ in enumerate(reasons))
            + "</ul>"
        )
    cap = (
        "<b>Stability certificate.</b> The largest Floquet multiplier modulus along the continued branch "
        "over the certified band (line) and the bound rho_i certified at each sample by a Lyapunov "
        "matrix P_i (triangles), against the required rho_max (dashed); the operating speed is the "
        "vertical line."
    )
    out.append(fig(r, figs, "certificate", cap, "stability certificate"))
    return "".join(out)


def optimization_body(r: Renderer, figs: dict, p: str = "optimization") -> str:
    out = [failed(r, p), warnings_of(r, p)]
    if not r.has(f"{p}.variables"):
        return "".join(out)
    ok = r.get(f"{p}.success")
    out.append(
        f"<p>Problem <b>{r.text(p + '.name')}</b>: minimize {r.text(p + '.objective_type')} by "
        f"{r.text(p + '.method')} over the variables below, subject to "
        f"{r.num(p + '.n_constraints', 'd')} constraint samples (g &ge; 0). Result: "
        f"{r.flag(p + '.success', 'success', 'no success')} after {r.num(p + '.iterations', 'd')} "
        f"iterations; {r.text(p + '.message')}.</p>"
    )
    b = f"{p}.bounded"
    if r.has(b):
        out.append(
            f"<p>For the distributed rod the optimization is one SCP run from the study's design, at most "
            f"{r.num(b + '.max_iter', 'd')} iterations"
            + (": it stopped at that limit." if r.get(b + ".at_limit") else ".")
            + "</p>"
        )
    if not ok:
        out.append(
            '<div class="fail">The optimizer did not find a converged feasible design; the design '
            "shown is the best it reached.</div>"
        )
    rows = []
    for i, _ in enumerate(r.get(f"{p}.variables")):
        k = f"{p}.variables.{i}"
        rows.append(
            [
                f"<code>{r.text(k + '.name')}</code>",
                r.num(k + ".lower", ".4g"),
                r.num(k + ".upper", ".4g"),
                r.num(k + ".start", ".6g"),
                r.num(k + ".optimum", ".6g"),
                r.flag(k + ".at_bound", "at a bound", "interior", good=None),
            ]
        )
    out.append(table(["variable", "lower", "upper", "start", "optimum", ""], rows, {1, 2, 3, 4}))
    out.append(
        f"<p>Objective: {r.num(p + '.objective_start', '.6g')} at the start, "
        f"{r.num(p + '.objective', '.6g')} at the optimum; largest normalized constraint violation "
        f"{r.num(p + '.max_violation', '.2e')}; {r.num(p + '.n_satisfied', 'd')} of "
        f"{r.num(p + '.n_constraints', 'd')} constraint samples satisfied. Wall time "
        f"{r.num(p + '.timings.total', '.2f')} s.</p>"
    )
    out.append(_si_optimum(r, p))
    out.append(_local_minima(r, p))
    rows = [
        [r.text(f"{p}.tightest.{i}.constraint"), r.num(f"{p}.tightest.{i}.value", ".4e")]
        for i, _ in enumerate(r.get(f"{p}.tightest") or [])
    ]
    if rows:
        out.append(
            "<h3>Tightest constraints at the optimum</h3>"
            + table(["constraint", "g (>= 0 holds)"], rows, {1})
        )
    rows = [
        [
            r.text(f"{p}.constraints.{i}.constraint"),
            r.num(f"{p}.constraints.{i}.value", ".4e"),
            r.flag(f"{p}.constraints.{i}.satisfied"),
        ]
        for i, _ in enumerate(r.get(f"{p}.constraints") or [])
    ]
    if rows:
        out.append(
            "<details><summary>All constraint samples</summary>"
            + table(["constraint", "g", "satisfied"], rows, {1})
            + "</details>"
        )
    if r.has(f"{p}.response_after"):
        rows = sp_rows(r, f"{p}.response_after.special_points", si_on(r), stress=False)
        head, right = sp_head(si_on(r), False)
        out.append(
            "<h3>Special points of the optimized design</h3>"
            + (table(head, rows, right) if rows else "<p>None in the range.</p>")
        )
    both = "optimization" in figs and r.has(f"{p}.response_after")
    cap = (
        "<b>Optimization.</b> The objective per iteration (with the largest constraint violation, red, "
        "where non-zero)"
        + (
            ", and the frequency response near the parametric resonance before (grey) and after (green)."
            if both
            else "."
        )
    )
    out.append(fig(r, figs, "optimization", cap, "optimization history"))
    if r.get(b + ".uncertified_band"):
        out.append(
            '<h3>Stability certificate</h3><div class="note">No stability certificate: the Lyapunov SDP '
            "of the floquet_margin band is not computed for the distributed rod (it grows like n^6 in the "
            f"rod's {r.num(b + '.states', 'd')} states; <code>cs.optimize(problem, certify=True)</code> "
            "computes it). The band is checked at its sampled speeds only (the constraint samples "
            "above).</div>"
        )
    else:
        out.append(_certificate(r, figs, f"{p}.certificate"))
    return "".join(out)


def section_optimization(r: Renderer, figs: dict) -> str:
    if not isinstance(r.get("optimization"), dict):
        return "<p>No optimization in this study.</p>"
    return optimization_body(r, figs)
