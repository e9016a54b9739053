"""The provenance: versions, platform, command, timings and options.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import Renderer, esc, table
from cranksynth.report.sections.common import value


def section_provenance(r: Renderer, prefix: str = "provenance") -> str:
    p = prefix
    v = r.get(f"{p}.versions") or {}
    rows = [[esc(k), r.text(f"{p}.versions.{k}")] for k in v]
    rows += [
        ["git commit", r.text(f"{p}.git_commit")],
        ["platform", r.text(f"{p}.platform")],
        ["CPUs", r.num(f"{p}.cpu_count", "d")],
        ["started", r.text(f"{p}.started")],
        ["command", f'<span class="mono">{r.text(f"{p}.command")}</span>'],
        ["source", r.text(f"{p}.source")],
        ["reduced (quick) run", r.flag(f"{p}.quick", good=None)],
    ]
    out = [table(["item", "value"], rows)]
    t = r.get(f"{p}.timings") or {}
    if t:
        rows = [[esc(k), r.num(f"{p}.timings.{k}", ".3f")] for k in t]
        out.append("<h3>Timings [s]</h3>" + table(["step", "wall time"], rows, {1}))
    for name in ("collocation", "continuation"):
        o = r.get(f"{p}.options.{name}") or {}
        if o:
            rows = [[f"<code>{esc(k)}</code>", value(r, f"{p}.options.{name}.{k}")] for k in o]
            out.append(
                f"<details><summary>{esc(name)} options (defaults used)</summary>"
                + table(["option", "value"], rows)
                + "</details>"
            )
    return "".join(out)
