"""The provenance: versions, platform, command, timings and options.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import esc, flag, num, table, text
from cranksynth.report.data import Provenance
from cranksynth.report.sections.common import value


def section_provenance(p: Provenance) -> str:
    rows = [[esc(k), text(v)] for k, v in (p.versions or {}).items()]
    rows += [
        ["git commit", text(p.git_commit)],
        ["platform", text(p.platform)],
        ["CPUs", num(p.cpu_count, "d")],
        ["started", text(p.started)],
        ["command", f'<span class="mono">{text(p.command)}</span>'],
        ["source", text(p.source)],
        ["reduced (quick) run", flag(p.quick, good=None)],
    ]
    out = [table(["item", "value"], rows)]
    if p.timings:
        rows = [[esc(k), num(t, ".3f")] for k, t in p.timings.items()]
        out.append("<h3>Timings [s]</h3>" + table(["step", "wall time"], rows, {1}))
    for name in ("collocation", "continuation"):
        o = (p.options or {}).get(name) or {}
        if o:
            rows = [[f"<code>{esc(k)}</code>", value(x)] for k, x in o.items()]
            out.append(
                f"<details><summary>{esc(name)} options (defaults used)</summary>"
                + table(["option", "value"], rows)
                + "</details>"
            )
    return "".join(out)
