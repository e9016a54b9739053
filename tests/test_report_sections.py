"""The sections of a study page (cranksynth.report.sections): their order, and register_section.

The page is rendered from a committed example report's data.json (examples/reports/engine_rod:
an SI engine rod whose page shows every section but the start-and-optimum comparison).
"""

import json
import re
from pathlib import Path

import pytest

from cranksynth.report import register_section, render_study, sections
from cranksynth.report._html import text
from cranksynth.report.sections import common

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "reports" / "engine_rod"

#: The page's order: anchors of cranksynth.report.sections.SECTIONS.
ORDER = ["verdict", "design", "comparison", "response", "operating", "instability", "superharmonics",
         "modal", "distributed", "dissertation", "mms", "optimization", "provenance"]


@pytest.fixture(scope="module")
def data() -> dict:
    return json.loads((EXAMPLE / "data.json").read_text(encoding="utf-8"))


@pytest.fixture
def restored():
    """Leave SECTIONS as it was (register_section changes the list in place)."""
    saved = list(sections.SECTIONS)
    yield
    sections.SECTIONS[:] = saved


def shown(html: str) -> list[str]:
    return re.findall(r'<section id="([^"]+)">', html)


def body(html: str, anchor: str) -> str:
    return re.search(rf'<section id="{anchor}"><h2>[^<]*</h2>(.*?)</section>', html, re.S).group(1)


def test_the_sections_are_listed_in_the_page_order():
    assert [anchor for anchor, _, _ in sections.SECTIONS] == ORDER
    assert sections.SECTIONS is common.SECTIONS          # one list: register_section's
    assert register_section is common.register_section


def test_the_page_shows_the_sections_with_numbers_in_that_order(data):
    page = shown(render_study(data, {}))
    assert page == [a for a in ORDER if a in page]
    assert set(ORDER) - set(page) == {"comparison"}      # the example has no optimization start


def test_register_section_inserts_replaces_and_leaves_out_an_empty_one(data, restored):
    register_section("extra", "Extra", lambda d, figs: f"<p>{text(d.title)}</p>")
    register_section("early", "Early", lambda r, figs: "<p>early</p>", after="verdict")
    register_section("empty", "Empty", lambda r, figs: "")
    register_section("design", "Design", lambda r, figs: "<p>replaced</p>")
    html = render_study(data, {})
    page = shown(html)
    assert page[:3] == ["verdict", "early", "design"]
    assert page[-2:] == ["extra", "provenance"]           # by default just before Provenance
    assert "empty" not in page and page.count("design") == 1
    assert body(html, "design") == "<p>replaced</p>"
    assert body(html, "extra").startswith('<p><span data-key="title"')
