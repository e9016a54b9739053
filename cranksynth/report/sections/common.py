"""The pieces every section of a report page shares, and the list of the sections.

Numbers as ``data-key`` spans in the formats of the page (multipliers, speeds in
rpm beside Omega, rows of special points), a figure when it was drawn, why a
section has no numbers, the warnings of a section, hardware notes; and
:data:`SECTIONS` with :func:`register_section`, which :mod:`cranksynth.report.sections`
fills with the page's sections in their order.
"""

from __future__ import annotations

from collections.abc import Callable

from cranksynth.report._html import Renderer, figure


def mults(r: Renderer, key: str) -> str:
    out = []
    for i, _ in enumerate(r.get(key) or []):
        re_ = r.num(f"{key}.{i}.0", "+.6f")
        im = r.get(f"{key}.{i}.1")
        out.append(re_ if not im else f"{re_} {r.num(f'{key}.{i}.1', '+.6f')}j")
    return ", ".join(out)


def si_on(r: Renderer) -> bool:
    """Whether the study has an SI rod (speeds in rpm, deflections in mm)."""
    return r.has("design.scales")


def stress_on(r: Renderer) -> bool:
    return r.has("design.scales.euler_load")


def beyond(r: Renderer, key: str) -> str:
    """A mark for an amplitude beyond the model's validity bound."""
    if r.get(key):
        return ' <span class="bad" title="beyond the validity bound of the model">(beyond the model)</span>'
    return ""


def speed(r: Renderer, omega_key: str, rpm_key: str | None = None, rel: str = "", fmt: str = ".5g") -> str:
    """ "Omega = x (y rpm)", with a relation ("<", ">") for a bound."""
    rel = {"<": "&lt; ", ">": "&gt; "}.get(rel, "")
    if si_on(r) and rpm_key and r.has(rpm_key):
        return f"{rel}{r.num(rpm_key, '.0f')}&nbsp;rpm (Omega {rel}{r.num(omega_key, fmt)})"
    return f"Omega {rel}{r.num(omega_key, fmt)}"


def sp_rows(r: Renderer, key: str, si: bool, stress: bool | None = None) -> list[list[str]]:
    rows = []
    stress = si and stress_on(r) if stress is None else stress
    for i, _ in enumerate(r.get(key) or []):
        k = f"{key}.{i}"
        row = [r.text(f"{k}.label"), r.text(f"{k}.kind"), r.num(f"{k}.omega", ".7f")]
        if si:
            row.append(r.num(f"{k}.rpm", ".1f"))
        row += [r.num(f"{k}.amplitude", ".5g") + beyond(r, f"{k}.beyond_validity")]
        if si:
            row.append(r.num(f"{k}.amplitude_mm", ".4g"))
        if stress:
            row.append(r.num(f"{k}.bending_mpa", ".4g") if r.has(f"{k}.bending_mpa") else "&ndash;")
        row += [mults(r, f"{k}.multipliers"), r.num(f"{k}.precision", ".1e")]
        rows.append(row)
    return rows


def sp_head(si: bool, stress: bool = False) -> tuple[list[str], set[int]]:
    head = (
        ["point", "kind", "Omega"]
        + (["rpm"] if si else [])
        + ["max |v|"]
        + (["max |v_mid| [mm]"] if si else [])
        + (["bending [MPa]"] if si and stress else [])
        + ["Floquet multipliers", "location bound"]
    )
    return head, set(range(2, len(head) - 2)) | {len(head) - 1}


def fig(r: Renderer, figs: dict, name: str, caption: str, alt: str) -> str:
    if name not in figs:
        return ""
    return figure(name, figs[name], caption, alt)


def failed(r: Renderer, section: str) -> str:
    """Why a section has no numbers, in one line: left out by the range rule (``not_studied``),
    or not computed (``reason``; the full message with its iteration history stays in
    data.json under ``error``)."""
    if r.has(f"{section}.not_studied"):
        return f'<div class="note">Not studied: {r.text(section + ".not_studied")}.</div>'
    if r.has(f"{section}.reason"):
        return f'<div class="fail">This section could not be computed: {r.text(section + ".reason")}.</div>'
    return ""


def warnings_of(r: Renderer, section: str) -> str:
    """The warnings raised while a section was computed, shown beside it."""
    ws = r.get(f"{section}.warnings") or []
    if not ws:
        return ""
    items = "".join(
        f"<li><code>{r.text(f'{section}.warnings.{i}.category')}</code>: "
        f"{r.text(f'{section}.warnings.{i}.message')}</li>"
        for i, _ in enumerate(ws)
    )
    return f'<div class="note">Warnings while computing this section:<ul>{items}</ul></div>'


def hardware(r: Renderer, key: str) -> str:
    """Values outside plausible hardware, as notes."""
    flags = r.get(key) or []
    out = []
    for i, _ in enumerate(flags):
        k = f"{key}.{i}"
        cls = "fail" if r.get(f"{k}.level") == "warning" else "note"
        out.append(f'<div class="{cls}"><b>{r.text(k + ".item")}</b>: {r.text(k + ".text")}</div>')
    return "".join(out)


def judged(r: Renderer) -> str:
    """What the verdict is at: the operating speed, or the studied range's middle when the study
    gives no operating speed (never called an operating speed then)."""
    return "the operating speed" if r.get("verdict.operating_given", True) else "the studied range's middle"


def value(r: Renderer, key: str) -> str:
    v = r.get(key)
    if isinstance(v, bool):
        return r.flag(key, "true", "false", good=None)
    if isinstance(v, (int, float)):
        return r.num(key, "d" if isinstance(v, int) else ".6g")
    if isinstance(v, list):
        return ", ".join(value(r, f"{key}.{i}") for i in range(len(v)))
    return r.text(key)


#: The sections of a study page in order: (anchor, title, renderer).  A section whose
#: renderer returns "" is left out.  :mod:`cranksynth.report.sections` lists the page's
#: sections here; :func:`register_section` adds one.
SECTIONS: list[tuple[str, str, Callable[[Renderer, dict], str]]] = []


def register_section(
    anchor: str, title: str, renderer: Callable[[Renderer, dict], str], after: str | None = None
) -> None:
    """Add a section to the study page (after the section ``after``, or before Provenance).

    Parameters
    ----------
    anchor : str
        The section's id (and its key in data.json, by convention).
    title : str
    renderer : callable
        ``renderer(r, figs) -> str`` (see :mod:`cranksynth.report.sections`).
    after : str, optional
    """
    names = [a for a, _, _ in SECTIONS]
    if anchor in names:
        SECTIONS[names.index(anchor)] = (anchor, title, renderer)
        return
    i = names.index(after) + 1 if after in names else names.index("provenance")
    SECTIONS.insert(i, (anchor, title, renderer))
