"""The pieces every section of a report page shares, and the list of the sections.

Numbers as ``data-key`` spans in the formats of the page (multipliers, speeds in
rpm beside Omega, rows of special points), a figure when it was drawn, why a
section has no numbers, the warnings of a section, hardware notes; and
:data:`SECTIONS` with :func:`register_section`, which :mod:`cranksynth.report.sections`
fills with the page's sections in their order.  They take the typed data of
:mod:`cranksynth.report.data` (its leaves carry their keys in data.json).
"""

from __future__ import annotations

from collections.abc import Callable

from cranksynth.report._html import figure, flag, has, num, text, val
from cranksynth.report.data import (
    Flag,
    HardwareFlag,
    Multipliers,
    Num,
    Raw,
    ReportData,
    Section,
    SpecialPoint,
)


def mults(ms: Multipliers | None) -> str:
    """Floquet multipliers as "+re" or "+re +imj"."""
    out = []
    for m in ms or ():
        re_ = num(m[0], "+.6f")
        im = m[1].value if len(m) > 1 else None
        out.append(re_ if not im else f"{re_} {num(m[1], '+.6f')}j")
    return ", ".join(out)


def si_on(d: ReportData) -> bool:
    """Whether the study has an SI rod (speeds in rpm, deflections in mm)."""
    return d.design.scales is not None


def stress_on(d: ReportData) -> bool:
    return d.design.scales is not None and has(d.design.scales.euler_load)


def beyond(x: Flag | None) -> str:
    """A mark for an amplitude beyond the model's validity bound."""
    if val(x):
        return ' <span class="bad" title="beyond the validity bound of the model">(beyond the model)</span>'
    return ""


def speed(d: ReportData, omega: Num | None, rpm: Num | None = None, rel: str | None = "",
          fmt: str = ".5g") -> str:
    """ "Omega = x (y rpm)", with a relation ("<", ">") for a bound."""
    rel = {"<": "&lt; ", ">": "&gt; "}.get(rel, "")
    if si_on(d) and has(rpm):
        return f"{rel}{num(rpm, '.0f')}&nbsp;rpm (Omega {rel}{num(omega, fmt)})"
    return f"Omega {rel}{num(omega, fmt)}"


def sp_rows(d: ReportData, points: tuple[SpecialPoint, ...] | None, si: bool,
            stress: bool | None = None) -> list[list[str]]:
    rows = []
    stress = si and stress_on(d) if stress is None else stress
    for p in points or ():
        row = [text(p.label), text(p.kind), num(p.omega, ".7f")]
        if si:
            row.append(num(p.rpm, ".1f"))
        row += [num(p.amplitude, ".5g") + beyond(p.beyond_validity)]
        if si:
            row.append(num(p.amplitude_mm, ".4g"))
        if stress:
            row.append(num(p.bending_mpa, ".4g") if has(p.bending_mpa) else "&ndash;")
        row += [mults(p.multipliers), num(p.precision, ".1e")]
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


def fig(figs: dict, name: str, caption: str, alt: str) -> str:
    if name not in figs:
        return ""
    return figure(name, figs[name], caption, alt)


def failed(section: Section) -> str:
    """Why a section has no numbers, in one line: left out by the range rule (``not_studied``),
    or not computed (``reason``; the full message with its iteration history stays in
    data.json under ``error``)."""
    if has(section.not_studied):
        return f'<div class="note">Not studied: {text(section.not_studied)}.</div>'
    if has(section.reason):
        return f'<div class="fail">This section could not be computed: {text(section.reason)}.</div>'
    return ""


def warnings_of(section: Section) -> str:
    """The warnings raised while a section was computed, shown beside it."""
    if not section.warnings:
        return ""
    items = "".join(f"<li><code>{text(w.category)}</code>: {text(w.message)}</li>" for w in section.warnings)
    return f'<div class="note">Warnings while computing this section:<ul>{items}</ul></div>'


def hardware(flags: tuple[HardwareFlag, ...] | None) -> str:
    """Values outside plausible hardware, as notes."""
    out = []
    for h in flags or ():
        cls = "fail" if val(h.level) == "warning" else "note"
        out.append(f'<div class="{cls}"><b>{text(h.item)}</b>: {text(h.text)}</div>')
    return "".join(out)


def judged(d: ReportData) -> str:
    """What the verdict is at: the operating speed, or the studied range's middle when the study
    gives no operating speed (never called an operating speed then)."""
    return "the operating speed" if val(d.verdict.operating_given, True) else "the studied range's middle"


def value(x: Raw) -> str:
    """Any JSON value as the page shows it: a flag, a number, a list of them, or a string."""
    v = x.value
    if isinstance(v, bool):
        return flag(x, "true", "false", good=None)
    if isinstance(v, (int, float)):
        return num(Num(v, x.key), "d" if isinstance(v, int) else ".6g")
    if isinstance(v, list):
        return ", ".join(value(Raw(item, f"{x.key}.{i}")) for i, item in enumerate(v))
    return text(x)


#: The sections of a study page in order: (anchor, title, renderer).  A section whose
#: renderer returns "" is left out.  :mod:`cranksynth.report.sections` lists the page's
#: sections here; :func:`register_section` adds one.
SECTIONS: list[tuple[str, str, Callable[[ReportData, dict], str]]] = []


def register_section(
    anchor: str, title: str, renderer: Callable[[ReportData, dict], str], after: str | None = None
) -> None:
    """Add a section to the study page (after the section ``after``, or before Provenance).

    Parameters
    ----------
    anchor : str
        The section's id (and its key in data.json, by convention).
    title : str
    renderer : callable
        ``renderer(data, figs) -> str``, ``data`` the page's
        :class:`~cranksynth.report.data.ReportData` (see :mod:`cranksynth.report.sections`).
    after : str, optional
    """
    names = [a for a, _, _ in SECTIONS]
    if anchor in names:
        SECTIONS[names.index(anchor)] = (anchor, title, renderer)
        return
    i = names.index(after) + 1 if after in names else names.index("provenance")
    SECTIONS.insert(i, (anchor, title, renderer))
