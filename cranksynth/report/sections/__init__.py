"""The sections of a report page: one renderer per section, listed in :data:`SECTIONS`.

A renderer is ``fn(d, figs) -> str``: ``d`` the page's typed data, a
:class:`~cranksynth.report.data.ReportData` (what data.json holds, one schema per
section: ``d.operating.rpm``), ``figs`` the figures by name.  It returns the
section's HTML or ``""`` when the data have nothing for it; every number it shows
is a ``data-key`` span of a leaf of ``d`` (``num(d.operating.rpm, ".6g", "rpm")``,
``text``, ``flag``; ``has`` and ``val`` say whether a field is there and give its
value; all re-exported here), so nothing on the page is computed here; a misspelt
field is an ``AttributeError``.  :func:`register_section` adds a
section (the N-mode rod's natural frequencies, a tolerance study...) without
touching the others.

Each section is a module of this package (``verdict``, ``design``, ``comparison``,
``response``, ``operating``, ``instability``, ``superharmonic``, ``modal``,
``distributed``, ``dissertation``, ``mms``, ``optimization``, ``provenance``); the
pieces they share, :data:`SECTIONS` and :func:`register_section` are in ``common``.
This module lists the page's sections in their order and re-exports the renderers
and the shared pieces.
"""

from __future__ import annotations

from cranksynth.report._html import flag, has, num, text, val
from cranksynth.report.sections.common import (
    SECTIONS,
    beyond,
    failed,
    fig,
    hardware,
    judged,
    mults,
    register_section,
    si_on,
    sp_head,
    sp_rows,
    speed,
    stress_on,
    value,
    warnings_of,
)
from cranksynth.report.sections.comparison import section_comparison
from cranksynth.report.sections.design import section_design
from cranksynth.report.sections.dissertation import section_dissertation
from cranksynth.report.sections.distributed import section_distributed
from cranksynth.report.sections.instability import section_instability
from cranksynth.report.sections.mms import section_mms
from cranksynth.report.sections.modal import modal_width, section_modal
from cranksynth.report.sections.operating import section_operating
from cranksynth.report.sections.optimization import optimization_body, section_optimization
from cranksynth.report.sections.provenance import section_provenance
from cranksynth.report.sections.response import pd_bounded, section_response
from cranksynth.report.sections.superharmonic import section_superharmonic
from cranksynth.report.sections.verdict import gas_load_text, section_verdict

# the private spellings tests/ reach these pieces by
_modal_width, _pd_bounded, _gas_load_text = modal_width, pd_bounded, gas_load_text

__all__ = [
    "SECTIONS", "beyond", "failed", "fig", "flag", "gas_load_text", "hardware", "has", "judged",
    "modal_width", "mults", "num", "optimization_body", "pd_bounded", "register_section",
    "section_comparison", "section_design", "section_dissertation", "section_distributed",
    "section_instability", "section_mms", "section_modal", "section_operating", "section_optimization",
    "section_provenance", "section_response", "section_superharmonic", "section_verdict", "si_on",
    "sp_head", "sp_rows", "speed", "stress_on", "text", "val", "value", "warnings_of",
]

# the page's order (a section whose renderer returns "" is left out)
SECTIONS.extend([
    ("verdict", "Verdict", section_verdict),
    ("design", "Design", section_design),
    ("comparison", "Start and optimum", section_comparison),
    ("response", "Frequency response", section_response),
    ("operating", "Operating speed", section_operating),
    ("instability", "Parametric instability", section_instability),
    ("superharmonics", "Superharmonics", section_superharmonic),
    ("modal", "Modes and Campbell diagram", section_modal),
    ("distributed", "Distributed rod vs the single-mode model", section_distributed),
    ("dissertation", "The dissertation's equation against the rod", section_dissertation),
    ("mms", "MMS vs numerics", section_mms),
    ("optimization", "Optimization", section_optimization),
    ("provenance", "Provenance", lambda d, figs: section_provenance(d.provenance)),
])
