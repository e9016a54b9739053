"""The modes: natural frequencies, the Campbell diagram's crossings and the modal convergence.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import Renderer, table
from cranksynth.report.sections.common import failed, fig, si_on, speed, warnings_of


def _modal_crossings(r: Renderer, si: bool) -> str:
    rows = []
    for i, _ in enumerate(r.get("modal.crossings") or []):
        k = f"modal.crossings.{i}"
        rows.append([r.num(f"{k}.order", "d"), r.num(f"{k}.mode", "d"), r.num(f"{k}.omega", ".6f")]
                    + ([r.num(f"{k}.rpm", ".1f")] if si else [])
                    + [r.num(f"{k}.frequency", ".6g"),
                       r.flag(f"{k}.modelled", "in the model", "left out", good=True)])
    if not rows:
        return "<p>No crank order meets a natural frequency inside the range.</p>"
    head = ["crank order k", "mode j", "Omega"] + (["rpm"] if si else []) + ["omega_j / omega_1t", "mode"]
    return table(head, rows, {0, 1, 2, 3} if si else {0, 1, 2})


def _modal_convergence(r: Renderer, si: bool) -> str:
    ns = [str(n) for n in r.get("modal.convergence.modes") or []]
    if not ns:
        return ""
    fam = r.get("modal.convergence.model") or "galerkin"
    if fam == "galerkin":
        out = [f"<h3>Modal convergence: {' and '.join(ns)} Galerkin modes</h3>",
               "<p>Each special point of the frequency response with "
               + " and ".join(f"N = {n}" for n in ns) + " modes of the Galerkin rod over the same range"
               + ("" if r.get("modal.variant") == "galerkin" else
                  f" (N = 1 is the Galerkin single-mode equation, beside the {r.text('modal.variant')} form "
                  "the other sections use; docs/model.md)") + ".</p>"]
    else:
        # a loaded exact rod against itself with more modes (the Galerkin rods carry no load)
        out = [f"<h3>Modal convergence: {' and '.join(ns)} modes</h3>",
               "<p>Each special point of the frequency response with "
               + " and ".join(f"N = {n}" for n in ns)
               + f" modes of the study's {r.text('modal.convergence.model')} rod over the same range "
               "(its pin offset and slider force included).</p>"]
    rows = []
    for i, _ in enumerate(r.get("modal.convergence.rows") or []):
        k = f"modal.convergence.rows.{i}"
        row = [r.text(f"{k}.label")]
        for n in ns:
            row.append(r.num(f"{k}.omega.{n}", ".7f"))
            if si:
                row.append(r.num(f"{k}.rpm.{n}", ".1f"))
        row.append(r.num(f"{k}.change.{ns[-1]}", "+.2e"))
        rows.append(row)
    wrow = ["instability width"]
    for n in ns:
        wrow.append(modal_width(r, f"modal.convergence.widths.{n}"))
        if si:
            wrow.append("")
    wrow.append("")
    rows.append(wrow)
    head = ["point"] + [h for n in ns for h in ([f"Omega, N = {n}"] + ([f"rpm, N = {n}"] if si else []))]
    head.append(f"change N = {ns[0]} to {ns[-1]}")
    out.append(table(head, rows, set(range(1, len(head)))))
    new = r.get("modal.convergence.new_points") or []
    if new:
        items = ", ".join(f"{r.text(f'modal.convergence.new_points.{i}.label')} at Omega "
                          f"{r.num(f'modal.convergence.new_points.{i}.omega', '.5f')}"
                          for i, _ in enumerate(new))
        out.append(f'<div class="note">Only with {ns[-1]} modes: {items}. The {ns[0]}-mode model does '
                   "not see these points.</div>")
    return "".join(out)


def modal_width(r: Renderer, k: str) -> str:
    """A width of the modal table by its status: exact, a lower bound (one end beyond the
    search range), or not found (neither end in it)."""
    if not r.has(k):
        return "&ndash;"
    status = r.get(k + ".status")
    if status == "bound" and r.get(k + ".pd1") is None and r.get(k + ".pd2") is None:
        return (f"not found in Omega {r.num(k + '.omega_range.0', '.4g')} to "
                f"{r.num(k + '.omega_range.1', '.4g')}")
    if status == "bound":
        return "&ge; " + r.num(k + ".width", ".6f")
    if status == "other_instability":
        return "&ndash; (another instability)"
    return r.num(k + ".width", ".6f")


def section_modal(r: Renderer, figs: dict) -> str:
    out = [failed(r, "modal")]
    if not r.has("modal.crossings"):
        return "".join(out)
    si = si_on(r)
    n_rest = len(r.get("modal.at_rest") or [])
    freqs = ", ".join(r.num(f"modal.at_rest.{i}", ".5g") + (
        f" ({r.num(f'modal.at_rest_hz.{i}', '.4g')}&nbsp;Hz)" if si else "") for i in range(n_rest))
    n_ax = len(r.get("modal.at_rest_axial") or [])
    if n_ax:
        axial = ", ".join(r.num(f"modal.at_rest_axial.{i}", ".5g") + (
            f" ({r.num(f'modal.at_rest_axial_hz.{i}', '.4g')}&nbsp;Hz)" if si else "") for i in range(n_ax))
        freqs = f"transverse {freqs}; axial {axial}"
    out.append(f"<p>The natural frequencies of the rod at rest, in units of its first flexural frequency: "
               f"{freqs}. The model of this study has {r.num('modal.model_modes', 'd')} flexural "
               f"mode{'' if r.get('modal.model_modes') == 1 else 's'}; the "
               f"Campbell diagram draws {r.num('modal.modes_shown', 'd')}, so that a crank order meeting a "
               "mode the model leaves out is seen. Each crossing is a speed where the k-th harmonic of the "
               "crank motion excites a mode (frozen-crank-angle averaging of the linearized rod; "
               "docs/numerics.md).</p>")
    for i, _ in enumerate(r.get("modal.near_operating") or []):
        k = f"modal.near_operating.{i}"
        out.append(f"<p>The operating speed is {r.num(f'{k}.margin_percent', '+.2f')} % off the crank-order "
                   f"{r.num(f'{k}.order', 'd')} excitation of mode {r.num(f'{k}.mode', 'd')} "
                   f"at {speed(r, f'{k}.omega', f'{k}.rpm', fmt='.5f')}, a mode this model leaves out.</p>")
    if r.has("modal.operating_check"):
        k = "modal.operating_check"
        mm = (f" ({r.num(f'{k}.amplitude_mm', '.4g')} and {r.num(f'{k}.amplitude_more_mm', '.4g')}&nbsp;mm)"
              if si else "")
        cls = "note" if not r.get(f"{k}.converged") else "info"
        out.append(f'<div class="{cls}">At the operating speed, the largest deflection over the span is '
                   f"{r.num(f'{k}.amplitude', '.5g')} with this model and "
                   f"{r.num(f'{k}.amplitude_more', '.5g')} "
                   f"with {r.num(f'{k}.modes', 'd')} modes{mm}: a change of "
                   f"{r.num(f'{k}.relative_change', '+.2%')}; stable: {r.flag(f'{k}.stable', good=None)} and "
                   f"{r.flag(f'{k}.stable_more', good=None)}. "
                   f"{r.flag(f'{k}.converged', 'Converged in the modes', 'Not converged in the modes')} "
                   f"(change within {r.num(f'{k}.threshold', '.0%')}, same stability).</div>")
    out.append(_modal_crossings(r, si))
    cap = ("<b>Campbell diagram.</b> Natural frequencies (solid: in the model; dashed: left out) and the "
           "crank-order lines k Omega against the speed; circles mark the crossings (open: a mode left out)"
           "; the dotted line is the operating speed.")
    out.append(fig(r, figs, "campbell", cap, "Campbell diagram"))
    out.append(_modal_convergence(r, si))
    out.append(warnings_of(r, "modal"))
    return "".join(out)
