"""HTML reports with figures and JSON data.

A report is a directory::

    DIR/index.html     self-contained page (figures embedded as data URIs,
                       inline CSS, no external resources: opens offline)
    DIR/fig_*.png      the figures as separate files
    DIR/data.json      every number shown on the page, under the keys the
                       page's <span data-key="..."> elements name
    DIR/.cranksynth-output.json   the marker: cranksynth's version and the
                       names of the files it wrote

written atomically: everything is built in a temporary directory beside DIR
and then renamed into place, so DIR is either the complete old report or the
complete new one (an existing DIR is replaced only after the new one is
whole; on Linux the two are swapped in one ``renameat2(RENAME_EXCHANGE)``).
An existing DIR is replaced only if it is empty or a previous cranksynth
output (its marker lists every file in it); anything else is refused before
any work, unless ``force=True`` (never the root, home or working directory or
their parents).  See :mod:`cranksynth._util.outdir`.

Public functions: :func:`study_report` (run a study and write its report),
:func:`write_report` (write a computed :class:`~cranksynth.study.StudyResult`),
:func:`optimization_report` (the report of an
:class:`~cranksynth.design.OptimizationResult`, used by its ``report``
method), :func:`render_study`, :func:`write_directory`.

Examples
--------
>>> from cranksynth.report import study_report
>>> path = study_report("report", quick=True, progress=False)   # doctest: +SKIP
>>> path.name                                                     # doctest: +SKIP
'index.html'
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from .._util import outdir
from ..study import StudyResult, optimization_data, plain, run_study
from ._html import Renderer, esc, figure, page, table

__all__ = ["optimization_report", "render_optimization", "render_study", "study_report",
           "write_directory", "write_report"]


# ---------------------------------------------------------------------------
# atomic directory output (cranksynth._util.outdir)
# ---------------------------------------------------------------------------

def write_directory(out: str | os.PathLike, files: dict[str, bytes], force: bool = False) -> Path:
    """Write ``files`` (name -> bytes) as the report directory ``out``, atomically.

    See :func:`cranksynth._util.outdir.write_directory`: the directory is
    replaced as a whole, and only if it is new, empty or a previous
    cranksynth output (``force=True`` replaces any other directory but the
    root, home or working directory and their parents).

    Raises
    ------
    ParameterError
        ``out`` is refused (a file, a directory holding files cranksynth did
        not write, not writable...).
    """
    return outdir.write_directory(out, files, force=force, kind="report")


def _json_ready(data: dict) -> tuple[dict, bytes]:
    """(data as read back from its JSON, the JSON bytes): the page is rendered
    from exactly the values a reader of data.json gets."""
    text = json.dumps(plain(data), indent=1, allow_nan=False)
    return json.loads(text), text.encode("utf-8")


# ---------------------------------------------------------------------------
# the study report
# ---------------------------------------------------------------------------

def _mults(r: Renderer, key: str) -> str:
    out = []
    for i, _ in enumerate(r.get(key) or []):
        re_ = r.num(f"{key}.{i}.0", "+.6f")
        im = r.get(f"{key}.{i}.1")
        out.append(re_ if not im else f"{re_} {r.num(f'{key}.{i}.1', '+.6f')}j")
    return ", ".join(out)


def _sp_rows(r: Renderer, key: str, si: bool) -> list[list[str]]:
    rows = []
    for i, _ in enumerate(r.get(key) or []):
        k = f"{key}.{i}"
        row = [r.text(f"{k}.label"), r.text(f"{k}.kind"), r.num(f"{k}.omega", ".7f")]
        if si:
            row.append(r.num(f"{k}.rpm", ".1f"))
        row += [r.num(f"{k}.amplitude", ".5g")]
        if si:
            row.append(r.num(f"{k}.amplitude_mm", ".4g"))
        row += [_mults(r, f"{k}.multipliers"), r.num(f"{k}.precision", ".1e")]
        rows.append(row)
    return rows


def _sp_head(si: bool) -> tuple[list[str], set[int]]:
    head = ["point", "kind", "Omega"] + (["rpm"] if si else []) + ["max |v|"] + (
        ["max |v_mid| [mm]"] if si else []) + ["Floquet multipliers", "location bound"]
    return head, set(range(2, len(head) - 2)) | {len(head) - 1}


def _section_design(r: Renderer) -> str:
    si = r.has("design.si")
    dim = [("S", "mass ratio m_slider / (rho A L)", ".6g"), ("xi", "length ratio r / L", ".6g"),
           ("mu2", "internal damping mu_c omega_1t / (2E)", ".6g"),
           ("mu3", "bearing friction", ".6g"), ("mu4", "slider friction", ".6g")]
    rows = [[f"<code>{n}</code>", esc(t), r.num(f"design.dimensionless.{n}", f)] for n, t, f in dim]
    rows.append(["variant", "form of the rod equation (see docs/model.md)", r.text("design.variant")])
    right = table(["symbol", "dimensionless parameter", "value"], rows, {2})
    left = ""
    if si:
        q = [("L", "rod length between pins", "m", ".4g"), ("r", "crank radius", "m", ".4g"),
             ("E", "Young's modulus", "Pa", ".4g"), ("I", "second moment of area", "m^4", ".5g"),
             ("A", "cross-section area", "m^2", ".4g"), ("rho", "density", "kg/m^3", ".5g"),
             ("m_slider", "slider mass", "kg", ".4g"), ("mu_c", "Kelvin-Voigt damping", "Pa s", ".4g"),
             ("mu_b", "bearing friction", "N m s", ".4g"), ("mu_s", "slider friction", "N s/m", ".4g"),
             ("rhoAL", "rod mass rho A L", "kg", ".5g")]
        rows = [[f"<code>{k}</code>", esc(t), r.num(f"design.si.{k}", f), esc(u)] for k, t, u, f in q]
        rows += [["<code>omega_1t</code>", "first flexural frequency", r.num("design.scales.omega_1t", ".6g"),
                  "rad/s"],
                 ["<code>f_1t</code>", "the same in Hz", r.num("design.scales.f_1t_hz", ".5g"), "Hz"],
                 ["", "crank speed at the first flexural frequency",
                  r.num("design.scales.rpm_at_omega_1", ".6g"), "rpm"]]
        left = table(["symbol", "SI quantity", "value", "unit"], rows, {2})
        body = f'<div class="grid2"><div><h3>The rod in SI units</h3>{left}</div>' \
               f'<div><h3>Dimensionless design (section 2.4)</h3>{right}</div></div>'
    else:
        body = f"<p>The design is given in dimensionless form (no SI rod: speeds are shown as Omega " \
               f"only).</p>{right}"
    return body


def _fig(r: Renderer, figs: dict, name: str, caption: str, alt: str) -> str:
    if name not in figs:
        return ""
    return figure(name, figs[name], caption, alt)


def _failed(r: Renderer, section: str) -> str:
    if r.has(f"{section}.error"):
        return f'<div class="fail">This section failed numerically: {r.text(section + ".error")}</div>'
    return ""


def _section_response(r: Renderer, figs: dict) -> str:
    if not r.has("response"):
        return _failed(r, "response")
    si = r.has("design.scales")
    rng = f"Omega = {r.num('response.omega_range.0', 'g')} to {r.num('response.omega_range.1', 'g')}"
    if si:
        rng += f" ({r.num('response.rpm_range.0', '.0f')} to {r.num('response.rpm_range.1', '.0f')} rpm)"
    out = [f"<p>The periodic response was continued by pseudo-arclength over {rng}: "
           f"{r.num('response.n_points', 'd')} points, stopped because: {r.text('response.stop_reason')}. "
           f"Its largest amplitude is max |v| = {r.num('response.peak.amplitude', '.5g')}"
           + (f" ({r.num('response.peak.amplitude_mm', '.4g')} mm at mid-span)" if si else "")
           + f" at Omega = {r.num('response.peak.omega', '.5g')}"
           + (f" ({r.num('response.peak.rpm', '.0f')} rpm)" if si else "") + ".</p>"]
    head, right = _sp_head(si)
    rows = _sp_rows(r, "response.special_points", si)
    out.append("<h3>Special points of the period-1 response</h3>")
    out.append(table(head, rows, right) if rows else "<p>No special points in the range.</p>")
    ui = r.get("response.unstable_intervals") or []
    if ui:
        items = []
        for i, _ in enumerate(ui):
            k = f"response.unstable_intervals.{i}"
            s = f"Omega {r.num(k + '.omega_from', '.5g')} to {r.num(k + '.omega_to', '.5g')}"
            if si:
                s += f" ({r.num(k + '.rpm_from', '.0f')} to {r.num(k + '.rpm_to', '.0f')} rpm)"
            items.append(f"<li>{s}</li>")
        out.append("<p>The period-1 response is unstable (between branch points) over:</p><ul>"
                   + "".join(items) + "</ul>")
    out.append(_failed(r, "pd_branches"))
    pb = r.get("pd_branches.branches") or []
    if pb:
        rows = []
        for i, _ in enumerate(pb):
            k = f"pd_branches.branches.{i}"
            sps = ", ".join(f"{r.text(f'{k}.special_points.{j}.label')} at Omega "
                            f"{r.num(f'{k}.special_points.{j}.omega', '.6f')}"
                            for j, _ in enumerate(r.get(f"{k}.special_points") or [])) or "&ndash;"
            rows.append([r.text(f"{k}.from"), r.num(f"{k}.from_omega", ".7f"), r.num(f"{k}.n_points", "d"),
                         f"{r.num(f'{k}.omega_min', '.5f')} to {r.num(f'{k}.omega_max', '.5f')}", sps,
                         r.text(f"{k}.stop_reason")])
        out.append("<h3>Period-2 branches</h3>")
        out.append(table(["from", "Omega at the PD", "points", "Omega range", "special points", "end"], rows,
                         {1, 2}))
    cap = ("<b>Frequency response.</b> Amplitude max |v| of the periodic response against the frequency "
           "ratio Omega (crank speed on the top axis): solid stable, dashed unstable; circles are folds "
           "(LP), squares period doublings (PD). The period-2 branches born at the PDs are drawn too. The "
           "amplitude axis is linear near zero and logarithmic above.")
    out.append(_fig(r, figs, "response", cap, "frequency response"))
    cap = ("<b>Stability along the branches.</b> The largest modulus of the two Floquet multipliers; above 1 "
           "(shaded) the period-1 response is unstable. Folds cross 1 with a multiplier +1, period doublings "
           "with -1.")
    out.append(_fig(r, figs, "stability", cap, "spectral radius along the branch"))
    return "".join(out)


def _section_operating(r: Renderer, figs: dict) -> str:
    if not r.has("operating"):
        return _failed(r, "operating")
    si = r.has("design.scales")
    rows = [["crank speed", r.num("operating.rpm", ".6g", "rpm") if si else "&ndash;"],
            ["frequency ratio Omega", r.num("operating.omega", ".6g")],
            ["amplitude max |v|", r.num("operating.amplitude", ".6g")]]
    if si:
        rows.append(["mid-span deflection amplitude", r.num("operating.amplitude_mm", ".4g", "mm")])
    rows += [["stable", r.flag("operating.stable")],
             ["largest |multiplier|", r.num("operating.spectral_radius", ".6f")],
             ["Floquet multipliers", _mults(r, "operating.multipliers")]]
    hrows = []
    for i, _ in enumerate(r.get("operating.harmonics") or []):
        k = f"operating.harmonics.{i}"
        hrows.append([r.num(f"{k}.order", "d"), r.num(f"{k}.amplitude", ".4e")]
                     + ([r.num(f"{k}.amplitude_mm", ".4g")] if si else []))
    out = ['<div class="grid2"><div>', table(["quantity", "value"], rows, {1}), "</div><div>",
           table(["harmonic k", "2|c_k|"] + (["[mm]"] if si else []), hrows, {0, 1, 2}), "</div></div>"]
    cap = (f"<b>Periodic response at the operating speed</b> Omega = {r.num('operating.omega', '.5g')}"
           + (f" ({r.num('operating.rpm', '.0f')} rpm)" if si else "")
           + ": v(t) over one crank revolution (left) and the Floquet multipliers with the unit circle "
             "(right).")
    out.append(_fig(r, figs, "operating", cap, "orbit at the operating speed"))
    return "".join(out)


def _section_instability(r: Renderer, figs: dict) -> str:
    if not r.has("instability"):
        return _failed(r, "instability")
    si = r.has("design.scales")
    out = []
    if r.get("instability.pd1") is None and r.get("instability.pd2") is None:
        out.append(f"<p>The response at Omega = {r.num('instability.near', 'g')} is stable against period "
                   "doubling: there is no principal parametric instability interval at this design "
                   f"(width {r.num('instability.width', 'g')}).</p>")
    else:
        rows = []
        for key in ("pd1", "pd2"):
            if r.get(f"instability.{key}") is None:
                rows.append([key.upper(), "outside the search range", "", ""])
                continue
            rows.append([r.text(f"instability.{key}.label"), r.num(f"instability.{key}.omega", ".7f"),
                         r.num(f"instability.{key}.rpm", ".1f") if si else "&ndash;",
                         r.num(f"instability.{key}.amplitude", ".5g")])
        rows.append(["width", r.num("instability.width", ".6f"),
                     r.num("instability.width_rpm", ".1f") if si else "&ndash;", ""])
        out.append(f"<p>Principal parametric resonance near Omega = {r.num('instability.near', 'g')}: the "
                   "period-1 response loses stability at PD1 and regains it at PD2 (complete interval: "
                   f"{r.flag('instability.complete', good=None)}).</p>")
        out.append(table(["", "Omega", "rpm", "max |v|"], rows, {1, 2, 3}))
    out.append(_failed(r, "tongue"))
    if r.get("tongue.available"):
        par = esc(r.get("tongue.parameter"))
        tip = ""
        if r.has("tongue.tip"):
            tip = (f" The tongue's tip, the least {par} at which this damped rod can be parametrically "
                   f"unstable, is at {par} = {r.num('tongue.tip.value', '.5g')}, Omega = "
                   f"{r.num('tongue.tip.omega', '.5g')}")
            if r.has("tongue.tip.crank_radius_mm"):
                tip += f" (a crank radius of {r.num('tongue.tip.crank_radius_mm', '.3g')} mm)"
            tip += (f"; this design's {par} = {r.num('tongue.design_value', '.5g')} is "
                    f"{r.num('tongue.margin_factor', '.3g')} times that.")
        out.append(f"<p>The PD curve was continued in (Omega, {par}) with "
                   f"{r.num('tongue.n_points', 'd')} points ({r.text('tongue.stop_reason')}).{tip}</p>")
        cap = (f"<b>Instability tongue.</b> The period-doubling curve in the (Omega, {par}) plane: inside "
               "(shaded) the period-1 response is parametrically unstable. The dashed line is this design; "
               "its intersections are PD1 and PD2 of the table above; the triangle marks the tip.")
        out.append(_fig(r, figs, "tongue", cap, "instability tongue"))
    elif r.has("tongue.note"):
        out.append(f"<p>{r.text('tongue.note')}</p>")
    return "".join(out)


def _section_superharmonic(r: Renderer, figs: dict) -> str:
    out = [_failed(r, "superharmonic")]
    si = r.has("design.scales")
    if r.has("superharmonic.curves"):
        rows = []
        for i, _ in enumerate(r.get("superharmonic.curves")):
            k = f"superharmonic.curves.{i}"
            rows.append([r.num(f"{k}.order", "d"), r.num(f"{k}.omega", ".6g")]
                        + ([r.num(f"{k}.rpm", ".1f")] if si else [])
                        + [r.num(f"{k}.at_design", ".4e")]
                        + ([r.num(f"{k}.at_design_mm", ".4g")] if si else [])
                        + [r.num(f"{k}.grid_min_S", ".4g"), r.num(f"{k}.grid_min_amplitude", ".4e")])
        head = (["harmonic k", "Omega"] + (["rpm"] if si else []) + ["2|c_k| at this design"]
                + (["[mm]"] if si else []) + ["S of the smallest on the grid", "smallest 2|c_k|"])
        out.append(f"<p>The superharmonic resonances: the k-th harmonic of the response at Omega = 1/k, "
                   f"against the mass ratio S over a grid of {r.num('superharmonic.S.0', 'g')} to "
                   f"{r.num('superharmonic.S.' + str(len(r.get('superharmonic.S')) - 1), 'g')}.</p>")
        out.append(table(head, rows, set(range(len(head)))))
        parts = [f"order {r.num(f'superharmonic.curves.{i}.order', 'd')} at Omega = "
                 f"{r.num(f'superharmonic.curves.{i}.omega', '.4g')}"
                 for i, _ in enumerate(r.get("superharmonic.curves"))]
        cap = ("<b>Superharmonic amplitudes against the mass ratio.</b> One panel per harmonic ("
               + "; ".join(parts) + "), amplitude 2|c_k| on a log scale, from periodic orbits along the S "
               f"grid. The dashed line is this design (S = {r.num('superharmonic.design_S', '.4g')})"
               "; where available, the multiple-scales S that suppresses the superharmonic and the optimized "
               "S are marked.")
        out.append(_fig(r, figs, "superharmonic", cap, "superharmonic amplitudes against S"))
    out.append(_failed(r, "harmonics"))
    if r.has("harmonics.amplitude"):
        peaks = r.get("harmonics.superharmonic_peaks") or []
        rows = []
        for i, _ in enumerate(peaks):
            k = f"harmonics.superharmonic_peaks.{i}"
            rows.append([r.num(f"{k}.order", "d"), r.num(f"{k}.omega", ".5g")]
                        + ([r.num(f"{k}.rpm", ".1f")] if si else [])
                        + [r.num(f"{k}.amplitude", ".4e")]
                        + ([r.num(f"{k}.amplitude_mm", ".4g")] if si else []))
        if rows:
            out.append("<h3>Superharmonic peaks along the run-up</h3>")
            out.append(table(["harmonic k", "Omega of the peak"] + (["rpm"] if si else []) + ["2|c_k|"]
                             + (["[mm]"] if si else []), rows, set(range(5))))
        cap = ("<b>Harmonic content of the response</b> from Omega = "
               f"{r.num('harmonics.omega_range.0', '.3g')} to {r.num('harmonics.omega_range.1', '.3g')} "
               f"({r.num('harmonics.n_points', 'd')} periodic orbits, each started from the previous one as "
               "in a run-up): amplitudes 2|c_k| of the first "
               f"{r.num('harmonics.kmax', 'd')} harmonics of the crank frequency. The k-th harmonic peaks "
               "near Omega = 1/k (dotted lines): the superharmonic resonances.")
        out.append(_fig(r, figs, "harmonics", cap, "harmonic content"))
    return "".join(out)


def _section_mms(r: Renderer, figs: dict) -> str:
    out = [_failed(r, "mms")]
    if not r.get("mms.available"):
        out.append('<div class="note">The multiple-scales (MMS) comparison is not available in this run: '
                   f"{r.text('mms.note')}. The numerical results above do not depend on it; rerun the "
                   "report once <code>cranksynth.mms</code> is installed to add the comparison.</div>")
        return "".join(out)
    si = r.has("design.scales")
    rows = []
    for i, _ in enumerate(r.get("mms.comparison") or []):
        k = f"mms.comparison.{i}"
        rows.append([r.text(f"{k}.kind"), r.text(f"{k}.label"), r.num(f"{k}.omega_numerics", ".6f"),
                     r.text(f"{k}.mms_label"), r.num(f"{k}.omega_mms", ".6f"),
                     r.num(f"{k}.difference", "+.2e"),
                     r.num(f"{k}.relative_difference", "+.2%")]
                    + ([r.num(f"{k}.rpm_numerics", ".1f"), r.num(f"{k}.rpm_mms", ".1f")] if si else []))
    head = ["kind", "numerics", "Omega (numerics)", "MMS", "Omega (MMS)", "MMS - numerics", "relative"] + (
        ["rpm (numerics)", "rpm (MMS)"] if si else [])
    out.append("<p>Each special point of the numerical response is paired with the nearest MMS prediction of "
               "the same kind (chapter 4 of the dissertation). The numerics are the reference; the MMS is "
               "a small-amplitude, weakly-nonlinear approximation.</p>")
    out.append(table(head, rows, {2, 4, 5, 6, 7, 8}) if rows else "<p>No MMS special points.</p>")
    if r.get("mms.note"):
        out.append(f'<div class="note">{r.text("mms.note")}</div>')
    cap = ("<b>Multiple scales against numerics.</b> The numerical frequency response (blue) with the MMS "
           "special points (crosses, or dotted lines where the MMS gives no amplitude) and the MMS "
           "frequency-response curves where the module offers them (orange).")
    out.append(_fig(r, figs, "mms", cap, "MMS against numerics"))
    return "".join(out)


def _optimization_body(r: Renderer, figs: dict, p: str = "optimization") -> str:
    out = [_failed(r, p)]
    if not r.has(f"{p}.variables"):
        return "".join(out)
    ok = r.get(f"{p}.success")
    out.append(f"<p>Problem <b>{r.text(p + '.name')}</b>: minimize {r.text(p + '.objective_type')} by "
               f"{r.text(p + '.method')} over the variables below, subject to "
               f"{r.num(p + '.n_constraints', 'd')} constraint samples (g &ge; 0). Result: "
               f"{r.flag(p + '.success', 'success', 'no success')} after {r.num(p + '.iterations', 'd')} "
               f"iterations; {r.text(p + '.message')}.</p>")
    if not ok:
        out.append('<div class="fail">The optimizer did not find a converged feasible design; the design '
                   'shown is the best it reached.</div>')
    rows = []
    for i, _ in enumerate(r.get(f"{p}.variables")):
        k = f"{p}.variables.{i}"
        rows.append([f"<code>{r.text(k + '.name')}</code>", r.num(k + ".lower", ".4g"),
                     r.num(k + ".upper", ".4g"),
                     r.num(k + ".start", ".6g"), r.num(k + ".optimum", ".6g"),
                     r.flag(k + ".at_bound", "at a bound", "interior", good=None)])
    out.append(table(["variable", "lower", "upper", "start", "optimum", ""], rows, {1, 2, 3, 4}))
    out.append(f"<p>Objective: {r.num(p + '.objective_start', '.6g')} at the start, "
               f"{r.num(p + '.objective', '.6g')} at the optimum; largest normalized constraint violation "
               f"{r.num(p + '.max_violation', '.2e')}; {r.num(p + '.n_satisfied', 'd')} of "
               f"{r.num(p + '.n_constraints', 'd')} constraint samples satisfied. Wall time "
               f"{r.num(p + '.timings.total', '.2f')} s.</p>")
    rows = [[r.text(f"{p}.tightest.{i}.constraint"), r.num(f"{p}.tightest.{i}.value", ".4e")]
            for i, _ in enumerate(r.get(f"{p}.tightest") or [])]
    if rows:
        out.append("<h3>Tightest constraints at the optimum</h3>" + table(["constraint", "g (>= 0 holds)"],
                                                                           rows, {1}))
    rows = [[r.text(f"{p}.constraints.{i}.constraint"),
             r.num(f"{p}.constraints.{i}.value", ".4e"), r.flag(f"{p}.constraints.{i}.satisfied")]
            for i, _ in enumerate(r.get(f"{p}.constraints") or [])]
    if rows:
        out.append("<details><summary>All constraint samples</summary>"
                   + table(["constraint", "g", "satisfied"], rows, {1}) + "</details>")
    # the response after optimization
    if r.has(f"{p}.response_after"):
        rows = _sp_rows(r, f"{p}.response_after.special_points", r.has("design.scales"))
        head, right = _sp_head(r.has("design.scales"))
        out.append("<h3>Special points of the optimized design</h3>"
                   + (table(head, rows, right) if rows else "<p>None in the range.</p>"))
    both = "optimization" in figs and r.has(f"{p}.response_after")
    cap = ("<b>Optimization.</b> The objective per iteration (with the largest constraint violation, red, "
           "where non-zero)" + (", and the frequency response near the parametric resonance before (grey) "
                                "and after (green)." if both else "."))
    out.append(_fig(r, figs, "optimization", cap, "optimization history"))
    # certificate
    c = f"{p}.certificate"
    out.append("<h3>Stability certificate</h3>")
    if not r.has(c):
        out.append('<div class="note">No stability certificate: the problem has no floquet_margin band, or '
                   "<code>cranksynth.design.certificate</code> is not available in this installation.</div>")
        return "".join(out)
    band = ""
    if r.has(c + ".omega"):
        band = f" over Omega = {r.num(c + '.omega.0', 'g')} to {r.num(c + '.omega.1', 'g')}"
        if r.has(c + ".rpm"):
            band += f" ({r.num(c + '.rpm.0', '.0f')} to {r.num(c + '.rpm.1', '.0f')} rpm)"
    out.append(f"<p>Certificate ({r.text(c + '.type')}){band}: "
               f"{r.flag(c + '.certified', 'CERTIFIED', 'NOT CERTIFIED')}; "
               f"{r.num(c + '.n_samples', 'd')} sampled monodromy matrices, largest certified bound "
               f"rho = {r.num(c + '.max_rho', '.6f')} against the required rho_max = "
               f"{r.num(c + '.rho_max', 'g')}.</p>")
    out.append(f'<div class="claim">{r.text(c + ".claim")}</div>')
    reasons = r.get(c + ".reasons") or []
    if reasons:
        out.append("<ul>" + "".join(f"<li>{r.text(f'{c}.reasons.{i}')}</li>" for i, _ in enumerate(reasons))
                   + "</ul>")
    cap = ("<b>Stability certificate.</b> The largest Floquet multiplier modulus along the continued branch "
           "over the certified band (line) and the bound rho_i certified at each sample by a Lyapunov "
           "matrix P_i (triangles), against the required rho_max (dashed).")
    out.append(_fig(r, figs, "certificate", cap, "stability certificate"))
    return "".join(out)


def _section_provenance(r: Renderer, prefix: str = "provenance") -> str:
    p = prefix
    v = r.get(f"{p}.versions") or {}
    rows = [[esc(k), r.text(f"{p}.versions.{k}")] for k in v]
    rows += [["git commit", r.text(f"{p}.git_commit")], ["platform", r.text(f"{p}.platform")],
             ["CPUs", r.num(f"{p}.cpu_count", "d")], ["started", r.text(f"{p}.started")],
             ["command", f'<span class="mono">{r.text(f"{p}.command")}</span>'],
             ["source", r.text(f"{p}.source")], ["reduced (quick) run", r.flag(f"{p}.quick", good=None)]]
    out = [table(["item", "value"], rows)]
    t = r.get(f"{p}.timings") or {}
    if t:
        rows = [[esc(k), r.num(f"{p}.timings.{k}", ".3f")] for k in t]
        out.append("<h3>Timings [s]</h3>" + table(["step", "wall time"], rows, {1}))
    for name in ("collocation", "continuation"):
        o = r.get(f"{p}.options.{name}") or {}
        if o:
            rows = [[f"<code>{esc(k)}</code>", _value(r, f"{p}.options.{name}.{k}")] for k in o]
            out.append(f"<details><summary>{esc(name)} options (defaults used)</summary>"
                       + table(["option", "value"], rows) + "</details>")
    return "".join(out)


def _value(r: Renderer, key: str) -> str:
    v = r.get(key)
    if isinstance(v, bool):
        return r.flag(key, "true", "false", good=None)
    if isinstance(v, (int, float)):
        return r.num(key, "d" if isinstance(v, int) else ".6g")
    if isinstance(v, list):
        return ", ".join(_value(r, f"{key}.{i}") for i in range(len(v)))
    return r.text(key)


def _summary(r: Renderer) -> str:
    si = r.has("design.scales")
    items = []
    if si:
        items.append(f"First flexural frequency {r.num('design.scales.omega_1t', '.5g', 'rad/s')}, the same "
                     f"as a crank speed of {r.num('design.scales.rpm_at_omega_1', '.0f', 'rpm')}.")
    items.append(f"Design S = {r.num('design.dimensionless.S', '.4g')}, "
                 f"xi = {r.num('design.dimensionless.xi', '.4g')}, "
                 f"mu2 = {r.num('design.dimensionless.mu2', '.4g')} ({r.text('design.variant')} model).")
    for i, _ in enumerate(r.get("response.special_points") or []):
        k = f"response.special_points.{i}"
        items.append(f"{r.text(k + '.label')} at Omega = {r.num(k + '.omega', '.6f')}"
                     + (f" ({r.num(k + '.rpm', '.0f')} rpm)" if si else "") + ".")
    if r.has("instability.width"):
        items.append(f"Parametric instability interval width {r.num('instability.width', '.5f')} in Omega"
                     + (f" ({r.num('instability.width_rpm', '.0f')} rpm)"
                        if si and r.has("instability.width_rpm") else "") + ".")
    if r.has("operating.amplitude"):
        items.append(f"At the operating speed Omega = {r.num('operating.omega', '.4g')}: max |v| = "
                     f"{r.num('operating.amplitude', '.4g')}"
                     + (f" ({r.num('operating.amplitude_mm', '.3g')} mm)" if si else "")
                     + f", stable: {r.flag('operating.stable')}.")
    if r.has("optimization.objective"):
        items.append(f"Optimization ({r.text('optimization.name')}): objective "
                     f"{r.num('optimization.objective_start', '.5g')} to "
                     f"{r.num('optimization.objective', '.5g')}, "
                     f"{r.flag('optimization.success', 'success', 'no success')}; certificate: "
                     + (r.flag("optimization.certificate.certified", "certified", "not certified")
                        if r.has("optimization.certificate") else "none") + ".")
    if not r.get("mms.available", True):
        items.append("MMS comparison: not available in this run (see its section).")
    return '<div class="summary"><ul>' + "".join(f"<li>{x}</li>" for x in items) + "</ul></div>"


def render_study(data: dict, figs: dict[str, bytes]) -> str:
    """index.html of a study (``data`` as read back from data.json)."""
    r = Renderer(data)
    body = [f'<p class="lead">{r.text("description")}</p>']
    for i, _ in enumerate(data.get("notes") or []):
        body.append(f'<div class="note">{r.text(f"notes.{i}")}</div>')
    body.append(_summary(r))
    nav = [("design", "Design"), ("response", "Frequency response"), ("operating", "Operating speed"),
           ("instability", "Parametric instability"), ("superharmonics", "Superharmonics"),
           ("mms", "MMS vs numerics"), ("optimization", "Optimization"), ("provenance", "Provenance")]
    sections = {
        "design": _section_design(r),
        "response": _section_response(r, figs),
        "operating": _section_operating(r, figs),
        "instability": _section_instability(r, figs),
        "superharmonics": _section_superharmonic(r, figs),
        "mms": _section_mms(r, figs),
        "optimization": (_optimization_body(r, figs) if isinstance(data.get("optimization"), dict)
                         else "<p>No optimization in this study.</p>"),
        "provenance": _section_provenance(r),
    }
    titles = dict(nav)
    for key, _ in nav:
        body.append(f'<section id="{key}"><h2>{esc(titles[key])}</h2>{sections[key]}</section>')
    files = "".join(f"<li><code>{r.text(f'figures.{i}.file')}</code></li>"
                    for i, _ in enumerate(data["figures"]))
    body.append(f"<h3>Files</h3><p>Beside this page: <code>data.json</code> and</p><ul>{files}</ul>")
    return page(str(data.get("title", "cranksynth report")), r.text("title"), "".join(body), nav)


def _make_figures(data: dict, objects: dict, table_: dict) -> dict[str, bytes]:
    from ._figures import png_bytes

    out = {}
    for name, fn in table_.items():
        fig = fn(data, objects)
        if fig is not None:
            out[name] = png_bytes(fig)
    return out


def write_report(result: StudyResult, out: str | os.PathLike, force: bool = False) -> Path:
    """Write the report of a computed study into the directory ``out``.

    Parameters
    ----------
    result : StudyResult
    out : path
        The report directory: new, empty or a previous cranksynth output
        (replaced atomically); see :func:`write_directory`.
    force : bool, default False
        Replace a directory holding files cranksynth did not write.

    Returns
    -------
    Path
        ``out/index.html``.

    Raises
    ------
    ParameterError
        ``out`` is refused (checked before the figures are drawn).
    """
    from ._figures import STUDY_FIGURES

    outdir.check_output_dir(out, force=force)
    t0 = time.perf_counter()
    data = dict(result.data)
    figs = _make_figures(data, result.objects, STUDY_FIGURES)
    data["figures"] = [{"name": n, "file": f"fig_{n}.png"} for n in figs]
    prov = dict(data.get("provenance") or {})
    prov.setdefault("timings", {})["figures"] = time.perf_counter() - t0
    data["provenance"] = prov
    data, blob = _json_ready(data)
    html_text = render_study(data, figs)
    files = {"index.html": html_text.encode("utf-8"), "data.json": blob}
    files.update({f"fig_{n}.png": png for n, png in figs.items()})
    return write_directory(out, files, force=force) / "index.html"


def study_report(out: str | os.PathLike, spec: dict | None = None, quick: bool = False,
                 progress: bool = True, problem=None, source: str = "default study",
                 force: bool = False) -> Path:
    """Run a study (:func:`cranksynth.study.run_study`) and write its report.

    Parameters
    ----------
    out : path
        The report directory (replaced atomically if it exists; checked
        before the study runs, see :func:`write_directory`).
    spec, quick, progress, problem, source
        As for :func:`~cranksynth.study.run_study`.
    force : bool, default False
        Replace a directory holding files cranksynth did not write.

    Returns
    -------
    Path
        ``out/index.html``.
    """
    outdir.check_output_dir(out, force=force)
    res = run_study(spec, quick=quick, progress=progress, problem=problem, source=source)
    return write_report(res, out, force=force)


# ---------------------------------------------------------------------------
# the optimization report
# ---------------------------------------------------------------------------

def render_optimization(data: dict, figs: dict[str, bytes]) -> str:
    """index.html of an optimization result."""
    r = Renderer(data)
    body = []
    for i, _ in enumerate(data.get("notes") or []):
        body.append(f'<div class="note">{r.text(f"notes.{i}")}</div>')
    nav = [("design", "Base design"), ("optimization", "Optimization"), ("provenance", "Provenance")]
    rows = [[f"<code>{k}</code>", r.num(f"base.{k}", ".6g"), r.num(f"optimization.design.{k}", ".6g")]
            for k in ("S", "xi", "mu2", "mu3", "mu4")]
    sections = {"design": table(["parameter", "base (start)", "optimized"], rows, {1, 2}),
                "optimization": _optimization_body(r, figs), "provenance": _section_provenance(r)}
    for key, t in nav:
        body.append(f'<section id="{key}"><h2>{esc(t)}</h2>{sections[key]}</section>')
    files = "".join(f"<li><code>{r.text(f'figures.{i}.file')}</code></li>"
                    for i, _ in enumerate(data["figures"]))
    body.append(f"<h3>Files</h3><p>Beside this page: <code>data.json</code> and</p><ul>{files}</ul>")
    return page(str(data.get("title", "optimization report")), r.text("title"), "".join(body), nav)


def optimization_report(result, directory: str | os.PathLike, force: bool = False) -> Path:
    """Write the report of an :class:`~cranksynth.design.OptimizationResult`.

    Writes ``index.html``, ``data.json`` (the result's numbers, and its full
    ``as_dict()`` under ``result``) and the figures (history; certificate if
    there is one) into ``directory``, atomically (see :func:`write_directory`
    for which directories are replaced).

    Parameters
    ----------
    result : OptimizationResult
    directory : path
    force : bool, default False
        Replace a directory holding files cranksynth did not write.

    Returns
    -------
    Path
        ``directory/index.html``.

    Raises
    ------
    ParameterError
        ``directory`` is refused (checked before anything is drawn).
    """
    from .._util.provenance import provenance
    from ._figures import fig_certificate, fig_optimization

    outdir.check_output_dir(directory, force=force)
    opt = optimization_data(result)
    data = {"schema": "cranksynth.report/1", "kind": "optimization",
            "title": f"Optimization report: {result.problem.name}", "notes": [],
            "base": {k: getattr(result.problem.base, k) for k in ("S", "xi", "mu2", "mu3", "mu4")},
            "optimization": opt, "result": plain(result.as_dict()),
            "provenance": provenance(source="optimization result", command="OptimizationResult.report",
                                     quick=False, timings=dict(result.timings))}
    if not result.success:
        data["notes"].append(f"The optimization did not succeed: {result.message}")
    figs = _make_figures(data, {}, {"optimization": fig_optimization, "certificate": fig_certificate})
    data["figures"] = [{"name": n, "file": f"fig_{n}.png"} for n in figs]
    data, blob = _json_ready(data)
    files = {"index.html": render_optimization(data, figs).encode("utf-8"), "data.json": blob}
    files.update({f"fig_{n}.png": png for n, png in figs.items()})
    return outdir.write_directory(directory, files, force=force, kind="optimization report") / "index.html"
