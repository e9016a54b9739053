"""Strict reading of input tables (study files, problem files, rod files).

Every reader here raises :class:`~cranksynth.errors.ParameterError` naming
the field as the user wrote it, dotted by table (``operating.rmp``,
``superharmonic.orders``), with the allowed values; an unknown key also gets
a did-you-mean.  Nothing is coerced: a string is not a number, a bool is not
an integer, 2.5 is not an integer.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from cranksynth.errors import ParameterError, check_finite, check_int


def dotted(where: str, key: str) -> str:
    """``where.key`` (just ``key`` at the top level)."""
    return f"{where}.{key}" if where else str(key)


def suggestion(key: object, allowed: Iterable[str]) -> str:
    """``"did you mean 'rpm'?"`` for the closest allowed name, or ``""``."""
    close = difflib.get_close_matches(str(key), list(allowed), n=1, cutoff=0.6)
    if not close and isinstance(key, str):
        # a key in the wrong case (``Rpm``) is close although difflib's ratio is low
        close = [a for a in allowed if a.lower() == key.lower()]
    return f"did you mean {close[0]!r}?" if close else ""


def table(value: object, where: str, what: str = "a table") -> dict:
    """``value`` as a dict, or a ParameterError naming ``where``."""
    if not isinstance(value, Mapping):
        raise ParameterError(where, value, what)
    return dict(value)


def check_keys(tab: Mapping, allowed: Sequence[str], where: str, what: str = "") -> None:
    """Refuse keys of ``tab`` not in ``allowed``, naming the first and listing the allowed ones.

    Parameters
    ----------
    tab : mapping
    allowed : sequence of str
    where : str
        The table's dotted name (``""`` for the top level of a file).
    what : str, optional
        What the table is, for the message (``"a key of [operating]"``).
    """
    unknown = [k for k in tab if k not in allowed]
    if not unknown:
        return
    key = unknown[0]
    desc = what or (f"a key of [{where}]" if where else "a top-level key")
    why = suggestion(key, allowed)
    if len(unknown) > 1:
        others = ", ".join(map(str, unknown[1:]))
        why = (why + "; " if why else "") + f"also unknown: {others}"
    raise ParameterError(dotted(where, str(key)), tab[key], f"{desc}: {', '.join(allowed)}", why)


def require(tab: Mapping, required: Sequence[str], where: str, what: str = "") -> None:
    """Refuse a table that lacks required keys, naming all of them at once."""
    missing = [k for k in required if k not in tab]
    if missing:
        desc = what or f"[{where}] with every one of {', '.join(required)}"
        raise ParameterError(where or "file", dict(tab), desc, f"missing: {', '.join(missing)}")


def number(value: object, name: str, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, hi_open: bool = False) -> float:
    """A finite real number (not a bool or string) in an optional range."""
    try:
        x = check_finite(name, value)
    except ParameterError:
        raise ParameterError(name, value, interval(lo, hi, lo_open, hi_open)) from None
    if (lo is not None and (x < lo or (lo_open and x == lo))) or \
            (hi is not None and (x > hi or (hi_open and x == hi))):
        raise ParameterError(name, value, interval(lo, hi, lo_open, hi_open))
    return x


def interval(lo: float | None, hi: float | None, lo_open: bool = False, hi_open: bool = False) -> str:
    """The range in words: ``"(0, 1)"``, ``">= 0"``, ``"> 0"``."""
    if lo is not None and hi is not None:
        return f"a number in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f"a number {'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f"a number {'<' if hi_open else '<='} {hi:g}"
    return "a finite real number"


def integer(value: object, name: str, lo: int | None = None, hi: int | None = None) -> int:
    """An integer (not a bool, not 2.5) in an optional range."""
    return check_int(name, value, lo, hi)


def boolean(value: object, name: str) -> bool:
    """``true`` or ``false`` (not 0/1, not a string)."""
    if not isinstance(value, bool):
        raise ParameterError(name, value, "true or false")
    return value


def string(value: object, name: str, choices: Sequence[str] | None = None) -> str:
    """A string, optionally one of ``choices`` (with a did-you-mean)."""
    if not isinstance(value, str):
        raise ParameterError(name, value, "a string" if choices is None else
                             "one of " + ", ".join(map(repr, choices)))
    if choices is not None and value not in choices:
        raise ParameterError(name, value, "one of " + ", ".join(map(repr, choices)),
                             suggestion(value, choices))
    return value


def array(value: object, name: str, length: int | None = None, what: str = "") -> list:
    """A list (TOML array), of a given length when ``length`` is given."""
    if not isinstance(value, (list, tuple)) or (length is not None and len(value) != length):
        raise ParameterError(name, value, what or ("an array" if length is None else
                                                   f"an array of {length} values"))
    return list(value)


def speed_range(value: object, name: str) -> tuple[float, float]:
    """``[lo, hi]`` frequency ratios with 0 < lo < hi."""
    lo, hi = array(value, name, 2, "[lo, hi] with 0 < lo < hi")
    lo = number(lo, name, lo=0.0, lo_open=True)
    hi = number(hi, name, lo=0.0, lo_open=True)
    if not lo < hi:
        raise ParameterError(name, value, "[lo, hi] with 0 < lo < hi")
    return lo, hi


def value_grid(value: object, name: str, lo_bound: float, lo_open: bool, n_min: int, n_max: int,
               ) -> tuple[float, float, int]:
    """``[lo, hi, n]``: n points from lo to hi (lo < hi, n an integer in [n_min, n_max])."""
    what = (f"[lo, hi, n] with lo {'>' if lo_open else '>='} {lo_bound:g}, lo < hi and n an integer "
            f"{n_min}..{n_max}")
    lo, hi, n = array(value, name, 3, what)
    lo = number(lo, f"{name}[0]", lo=lo_bound, lo_open=lo_open)
    hi = number(hi, f"{name}[1]", lo=lo_bound, lo_open=lo_open)
    n = integer(n, f"{name}[2]", n_min, n_max)
    if not lo < hi:
        raise ParameterError(name, value, what)
    return lo, hi, n


def optional(tab: Mapping, key: str, default: Any = None) -> Any:
    """``tab[key]`` if present, else ``default`` (for readability at call sites)."""
    return tab[key] if key in tab else default
