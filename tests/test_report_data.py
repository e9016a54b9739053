"""The typed data of a report page (cranksynth.report.data): the reader and what it refuses.

The committed example reports (examples/reports/: an engine rod and a compressor rod, SI, every
section but the comparison) are read back: every leaf's key names its value in data.json (checked
with the dotted-key lookup of cranksynth.report._html), a misspelt field fails, a value of the
wrong type is refused naming its key, and the committed index.html is rendered again byte for
byte from its data.json.
"""

import copy
import dataclasses
import json
from pathlib import Path

import pytest

from cranksynth.errors import ParameterError
from cranksynth.report import register_section, render_study, sections
from cranksynth.report._html import MissingKey, lookup, num
from cranksynth.report.data import Flag, Num, Raw, ReportData, Text, from_data

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "reports"


def _example(name: str) -> tuple[dict, dict[str, bytes]]:
    d = EXAMPLES / name
    figs = {f.stem[4:]: f.read_bytes() for f in d.glob("fig_*.png")}
    return json.loads((d / "data.json").read_text()), figs


def _leaves(x):
    """Every leaf of a typed value (dataclasses, tuples and dicts of them)."""
    if isinstance(x, (Num, Text, Flag, Raw)):
        yield x
    elif dataclasses.is_dataclass(x):
        for f in dataclasses.fields(x):
            yield from _leaves(getattr(x, f.name))
    elif isinstance(x, (tuple, list)):
        for v in x:
            yield from _leaves(v)
    elif isinstance(x, dict):
        for v in x.values():
            yield from _leaves(v)


@pytest.fixture(scope="module")
def engine():
    return _example("engine_rod")


@pytest.mark.parametrize("name", ["engine_rod", "compressor_rod"])
def test_every_leaf_names_its_value_in_data_json(name):
    data, _ = _example(name)
    leaves = list(_leaves(from_data(data)))
    assert len(leaves) > 300                      # the page's numbers, not a handful
    for leaf in leaves:
        assert lookup(data, leaf.key) == leaf.value, leaf.key


def test_sections_present_and_absent(engine):
    data, _ = engine
    d = from_data(data)
    assert d.operating.given and d.response.given and not d.comparison.given
    assert d.operating.rpm.value == data["operating"]["rpm"]
    assert d.operating.rpm.key == "operating.rpm"
    assert d.response.special_points[0].omega.key == "response.special_points.0.omega"
    assert d.comparison.optimum is None            # an absent field is None
    # a JSON null is a leaf whose value is None: the page shows a dash with its key
    nulled = copy.deepcopy(data)
    nulled["operating"]["rpm"] = None
    x = from_data(nulled).operating.rpm
    assert x == Num(None, "operating.rpm")
    assert num(x) == '<span class="n" data-key="operating.rpm" data-fmt="none">&ndash;</span>'
    with pytest.raises(MissingKey):               # an absent one cannot be shown
        num(d.comparison.omega_range)


def test_a_misspelt_field_fails(engine):
    data, figs = engine
    d = from_data(data)
    with pytest.raises(AttributeError, match="rmp"):
        d.operating.rmp  # noqa: B018
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.operating.rpm = None
    saved = list(sections.SECTIONS)
    try:
        register_section("typo", "Typo", lambda d, figs: num(d.operating.rmp))
        with pytest.raises(AttributeError, match="rmp"):
            render_study(data, figs)
    finally:
        sections.SECTIONS[:] = saved              # register_section changes the list in place


@pytest.mark.parametrize("path, value, message", [
    (("operating", "rpm"), "fast", "operating.rpm='fast' is invalid: allowed a number or null (a str in"),
    (("operating", "stable"), 1, "operating.stable=1 is invalid: allowed true, false or null (an int"),
    (("response", "special_points", 0, "label"), 2.0,
     "response.special_points.0.label=2.0 is invalid: allowed a string or null (a float"),
    (("response", "special_points"), {"a": 1}, "response.special_points={'a': 1} is invalid: allowed a list"),
    (("operating", "stress"), [1], "operating.stress=[1] is invalid: allowed an object (a list"),
    (("modal",), "none", "modal='none' is invalid: allowed an object (a str"),
    (("provenance", "timings", "total"), True, "provenance.timings.total=True is invalid: allowed a number"),
])
def test_a_value_of_the_wrong_type_is_refused_naming_its_key(engine, path, value, message):
    data = copy.deepcopy(engine[0])
    node = data
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value
    with pytest.raises(ParameterError) as err:
        from_data(data)
    assert str(err.value).startswith(message)
    assert "\n" not in str(err.value)
    with pytest.raises(ParameterError) as err:
        render_study(data, engine[1])
    assert str(err.value).startswith(message)


def test_an_empty_or_partial_data_dict_reads():
    d = from_data({})
    assert d == ReportData()
    assert not d.verdict.given and d.verdict.stress is None
    d = from_data({"operating": {"reason": "no orbit", "omega": 1.5}})
    assert d.operating.reason.value == "no orbit" and d.operating.rpm is None


@pytest.mark.parametrize("name", ["engine_rod", "compressor_rod"])
def test_the_committed_example_page_renders_again_byte_for_byte(name):
    data, figs = _example(name)
    assert render_study(data, figs) == (EXAMPLES / name / "index.html").read_text()
