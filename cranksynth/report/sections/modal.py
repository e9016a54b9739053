"""The modes: natural frequencies, the Campbell diagram's crossings and the modal convergence.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import flag, num, table, text, val
from cranksynth.report.data import Interval, OperatingCheck, ReportData
from cranksynth.report.sections.common import failed, fig, si_on, speed, warnings_of


def _modal_crossings(d: ReportData, si: bool) -> str:
    rows = []
    for c in d.modal.crossings or ():
        rows.append([num(c.order, "d"), num(c.mode, "d"), num(c.omega, ".6f")]
                    + ([num(c.rpm, ".1f")] if si else [])
                    + [num(c.frequency, ".6g"),
                       flag(c.modelled, "in the model", "left out", good=True)])
    if not rows:
        return "<p>No crank order meets a natural frequency inside the range.</p>"
    head = ["crank order k", "mode j", "Omega"] + (["rpm"] if si else []) + ["omega_j / omega_1t", "mode"]
    return table(head, rows, {0, 1, 2, 3} if si else {0, 1, 2})


def _modal_convergence(d: ReportData, si: bool) -> str:
    m = d.modal
    c = m.convergence
    ns = [str(n.value) for n in (c.modes if c is not None else None) or ()]
    if not ns:
        return ""
    fam = val(c.model) or "galerkin"
    if fam == "galerkin":
        out = [f"<h3>Modal convergence: {' and '.join(ns)} Galerkin modes</h3>",
               "<p>Each special point of the frequency response with "
               + " and ".join(f"N = {n}" for n in ns) + " modes of the Galerkin rod over the same range"
               + ("" if val(m.variant) == "galerkin" else
                  f" (N = 1 is the Galerkin single-mode equation, beside the {text(m.variant)} form "
                  "the other sections use; docs/model.md)") + ".</p>"]
    else:
        # a loaded exact rod against itself with more modes (the Galerkin rods carry no load)
        out = [f"<h3>Modal convergence: {' and '.join(ns)} modes</h3>",
               "<p>Each special point of the frequency response with "
               + " and ".join(f"N = {n}" for n in ns)
               + f" modes of the study's {text(c.model)} rod over the same range "
               "(its pin offset and slider force included).</p>"]
    rows = []
    for row_ in c.rows or ():
        omega, rpm, change = row_.omega or {}, row_.rpm or {}, row_.change or {}
        row = [text(row_.label)]
        for n in ns:
            row.append(num(omega.get(n), ".7f"))
            if si:
                row.append(num(rpm.get(n), ".1f"))
        row.append(num(change.get(ns[-1]), "+.2e"))
        rows.append(row)
    wrow = ["instability width"]
    for n in ns:
        wrow.append(modal_width((c.widths or {}).get(n)))
        if si:
            wrow.append("")
    wrow.append("")
    rows.append(wrow)
    head = ["point"] + [h for n in ns for h in ([f"Omega, N = {n}"] + ([f"rpm, N = {n}"] if si else []))]
    head.append(f"change N = {ns[0]} to {ns[-1]}")
    out.append(table(head, rows, set(range(1, len(head)))))
    new = c.new_points or ()
    if new:
        items = ", ".join(f"{text(p.label)} at Omega {num(p.omega, '.5f')}" for p in new)
        out.append(f'<div class="note">Only with {ns[-1]} modes: {items}. The {ns[0]}-mode model does '
                   "not see these points.</div>")
    return "".join(out)


def modal_width(w: Interval | None) -> str:
    """A width of the modal table by its status: exact, a lower bound (one end beyond the
    search range), or not found (neither end in it)."""
    if w is None:
        return "&ndash;"
    status = val(w.status)
    if status == "bound" and w.pd1 is None and w.pd2 is None:
        return (f"not found in Omega {num(w.omega_range[0], '.4g')} to "
                f"{num(w.omega_range[1], '.4g')}")
    if status == "bound":
        return "&ge; " + num(w.width, ".6f")
    if status == "other_instability":
        return "&ndash; (another instability)"
    return num(w.width, ".6f")


def _operating_check(k: OperatingCheck, si: bool) -> str:
    mm = (f" ({num(k.amplitude_mm, '.4g')} and {num(k.amplitude_more_mm, '.4g')}&nbsp;mm)"
          if si else "")
    cls = "note" if not val(k.converged) else "info"
    return (f'<div class="{cls}">At the operating speed, the largest deflection over the span is '
            f"{num(k.amplitude, '.5g')} with this model and "
            f"{num(k.amplitude_more, '.5g')} "
            f"with {num(k.modes, 'd')} modes{mm}: a change of "
            f"{num(k.relative_change, '+.2%')}; stable: {flag(k.stable, good=None)} and "
            f"{flag(k.stable_more, good=None)}. "
            f"{flag(k.converged, 'Converged in the modes', 'Not converged in the modes')} "
            f"(change within {num(k.threshold, '.0%')}, same stability).</div>")


def section_modal(d: ReportData, figs: dict) -> str:
    m = d.modal
    out = [failed(m)]
    if m.crossings is None:
        return "".join(out)
    si = si_on(d)
    hz = m.at_rest_hz or ()
    freqs = ", ".join(num(f, ".5g") + (
        f" ({num(hz[i] if i < len(hz) else None, '.4g')}&nbsp;Hz)" if si else "")
        for i, f in enumerate(m.at_rest or ()))
    if m.at_rest_axial:
        ax_hz = m.at_rest_axial_hz or ()
        axial = ", ".join(num(f, ".5g") + (
            f" ({num(ax_hz[i] if i < len(ax_hz) else None, '.4g')}&nbsp;Hz)" if si else "")
            for i, f in enumerate(m.at_rest_axial))
        freqs = f"transverse {freqs}; axial {axial}"
    out.append(f"<p>The natural frequencies of the rod at rest, in units of its first flexural frequency: "
               f"{freqs}. The model of this study has {num(m.model_modes, 'd')} flexural "
               f"mode{'' if val(m.model_modes) == 1 else 's'}; the "
               f"Campbell diagram draws {num(m.modes_shown, 'd')}, so that a crank order meeting a "
               "mode the model leaves out is seen. Each crossing is a speed where the k-th harmonic of the "
               "crank motion excites a mode (frozen-crank-angle averaging of the linearized rod; "
               "docs/numerics.md).</p>")
    for k in m.near_operating or ():
        out.append(f"<p>The operating speed is {num(k.margin_percent, '+.2f')} % off the crank-order "
                   f"{num(k.order, 'd')} excitation of mode {num(k.mode, 'd')} "
                   f"at {speed(d, k.omega, k.rpm, fmt='.5f')}, a mode this model leaves out.</p>")
    if m.operating_check is not None:
        out.append(_operating_check(m.operating_check, si))
    out.append(_modal_crossings(d, si))
    cap = ("<b>Campbell diagram.</b> Natural frequencies (solid: in the model; dashed: left out) and the "
           "crank-order lines k Omega against the speed; circles mark the crossings (open: a mode left out)"
           "; the dotted line is the operating speed.")
    out.append(fig(figs, "campbell", cap, "Campbell diagram"))
    out.append(_modal_convergence(d, si))
    out.append(warnings_of(m))
    return "".join(out)
