"""One rule set that turns results into plain JSON data.

:func:`to_data` is the package's serializer: the study's ``data.json``, the
report, sweeps and tolerance studies write what it returns.  Its rules, in
the order they are tried:

- a mapping: a dict with string keys, each value converted;
- a list or tuple: a list, each item converted;
- a numpy array: its nested list, each item converted (a complex array's
  entries become ``[re, im]`` pairs);
- a bool (Python or numpy): a bool;
- an enum member: its value, converted (a ``StrEnum`` status gives its string);
- an integer (Python or numpy): an int;
- a float (Python or numpy): a float, ``None`` for NaN and the infinities (JSON has none);
- a complex number (Python or numpy): ``[re, im]``, each a float or ``None``;
- ``None`` and strings: unchanged;
- an object with an ``as_dict()`` method: its dict, converted;
- a dataclass without one: a dict of its fields in their order, converted
  (:func:`fields_data`);
- anything else: its ``str()``.

:func:`deprecated_alias` keeps a result's old field name readable (with a
DeprecationWarning) where the result convention (docs/architecture.md,
"Results") renamed it.

Nothing here imports a numerical module beyond numpy.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import warnings
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np


def finite(x: Any) -> float | None:
    """A finite float, or None for None, NaN and the infinities (JSON has no NaN)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def fields_data(obj: Any) -> dict:
    """A dataclass instance as a dict of its fields, in their order, each value through
    :func:`to_data` (what an ``as_dict`` that lists every field returns)."""
    return {f.name: to_data(getattr(obj, f.name)) for f in dataclasses.fields(obj)}


def to_data(obj: Any) -> Any:
    """Plain JSON data (dicts, lists, str, int, float, bool, None) of ``obj`` by the rules of
    this module's docstring: NaN and infinities become None, complex numbers ``[re, im]``,
    enums their values, dataclasses and objects with ``as_dict`` dicts."""
    if isinstance(obj, Mapping):
        return {str(k): to_data(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_data(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_data(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    # before int and str: an IntEnum or StrEnum member is written as its value
    if isinstance(obj, enum.Enum):
        return to_data(obj.value)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return finite(obj)
    if isinstance(obj, (complex, np.complexfloating)):
        return [finite(obj.real), finite(obj.imag)]
    if obj is None or isinstance(obj, str):
        return obj
    if callable(getattr(obj, "as_dict", None)):
        return to_data(obj.as_dict())
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return fields_data(obj)
    return str(obj)


def deprecated_alias(old: str, new: str, get: Callable[[Any], Any]) -> property:
    """A read-only property ``old`` that returns ``get(self)`` with a DeprecationWarning
    naming ``new``: the old name of a result's field kept for the callers that read it."""

    def fget(self: Any) -> Any:
        warnings.warn(f"{type(self).__name__}.{old} is deprecated; use {new}", DeprecationWarning,
                      stacklevel=2)
        return get(self)

    return property(fget, doc=f"Deprecated: use ``{new}``.")
