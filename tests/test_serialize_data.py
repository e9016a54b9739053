"""The one serializer, ``cranksynth._util.data.to_data``, against hand-built cases, and the
``as_dict`` methods that call it against the dicts they wrote by hand."""

from __future__ import annotations

import enum
import json
import math
from dataclasses import dataclass, field

import numpy as np

from cranksynth._util.data import fields_data, finite, to_data
from cranksynth.study.serialize import plain


class _Colour(enum.StrEnum):
    RED = "red"


class _Plain(enum.Enum):
    ONE = 1


@dataclass(frozen=True)
class _Inner:
    z: complex
    colour: _Colour


@dataclass(frozen=True)
class _Outer:
    name: str
    values: np.ndarray
    inner: _Inner
    items: tuple = ()
    extra: dict = field(default_factory=dict)


class _WithAsDict:
    def as_dict(self) -> dict:
        return {"a": np.float64(math.inf), 2: (1, np.int32(3))}


def test_numbers_nan_and_infinities():
    assert to_data([1.5, math.nan, math.inf, -math.inf, np.float32(0.25), np.float64(math.nan)]) == [
        1.5, None, None, None, 0.25, None]
    assert to_data(np.int64(7)) == 7 and type(to_data(np.int64(7))) is int
    assert to_data(np.bool_(True)) is True and to_data(False) is False
    assert [finite(x) for x in (None, "2", math.nan, 3)] == [None, 2.0, None, 3.0]


def test_complex_numbers_are_pairs():
    assert to_data(1 + 2j) == [1.0, 2.0]
    assert to_data(np.complex64(0.5 - 1j)) == [0.5, -1.0]
    assert to_data(complex(math.nan, 1.0)) == [None, 1.0]
    assert to_data(np.array([1j, 2.0])) == [[0.0, 1.0], [2.0, 0.0]]


def test_enums_are_their_values():
    assert to_data(_Colour.RED) == "red" and type(to_data(_Colour.RED)) is str
    assert to_data(_Plain.ONE) == 1
    assert to_data({"s": [_Colour.RED, _Plain.ONE]}) == {"s": ["red", 1]}


def test_nested_dataclasses_mappings_and_as_dict():
    obj = _Outer("x", np.array([[1.0, math.nan]]), _Inner(3 - 4j, _Colour.RED), (1, (2.5,)),
                 {np.int64(1): _WithAsDict()})
    assert to_data(obj) == {"name": "x", "values": [[1.0, None]],
                            "inner": {"z": [3.0, -4.0], "colour": "red"},
                            "items": [1, [2.5]], "extra": {"1": {"a": None, "2": [1, 3]}}}
    assert fields_data(obj.inner) == {"z": [3.0, -4.0], "colour": "red"}
    # strict JSON: nothing of it needs NaN, numpy or an enum
    json.dumps(to_data(obj), allow_nan=False)


def test_other_objects_are_their_text_and_plain_is_to_data():
    class Thing:
        def __str__(self) -> str:
            return "thing"

    assert to_data(Thing()) == "thing" and to_data(None) is None and to_data("s") == "s"
    obj = {"a": (np.float64(math.nan), _Colour.RED, 1j)}
    assert plain(obj) == to_data(obj) == {"a": [None, "red", [0.0, 1.0]]}


def test_segment_as_dict_is_its_former_form():
    from cranksynth.core.continuation import Segment, StopReason

    for s in (Segment(0, 5, StopReason.LEFT_RANGE, "left by omega = 2.6", ("omega", 2.6), False),
              Segment(5, 9, StopReason.MAX_STEPS, "300 steps", None, True)):
        assert s.as_dict() == {"start": s.start, "stop": s.stop, "reason": s.reason.value,
                               "detail": s.detail, "exit": None if s.exit is None else list(s.exit),
                               "joined": s.joined}


def test_sweep_failure_and_limit_as_dict_are_their_former_forms():
    from cranksynth.analysis.sweep.result import SweepFailure
    from cranksynth.analysis.sweep.tolerance import parse_limit
    from cranksynth.rod.params import Design

    d = Design(S=0.4, xi=0.02, mu2=0.03)
    for design in (d, {"S": 0.4, "variant": "printed"}):
        f = SweepFailure(3, design, "ConvergenceError", "no convergence")
        assert f.as_dict() == {"index": 3, "design": design if isinstance(design, dict) else d.as_dict(),
                               "error": "ConvergenceError", "message": "no convergence"}
    lim = parse_limit("stress_MPa<=150")
    assert lim.as_dict() == {"quantity": "stress_MPa", "op": "<=", "value": 150.0,
                             "text": "stress_MPa <= 150"}
