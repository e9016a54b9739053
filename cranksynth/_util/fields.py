"""Keyword checking of the public design and options dataclasses.

A dataclass's generated ``__init__`` answers a misspelt or missing field with a
bare TypeError (``__init__() got an unexpected keyword argument 'mu5'``) that
names neither the class's fields nor the one meant.  :func:`strict_fields`
wraps it so that the same mistakes raise :class:`FieldError`, a
:class:`~cranksynth.errors.ParameterError` naming the field, the fields the
class has and the closest one, as the TOML readers do (:mod:`.tables`).  It is
also a TypeError, so code that caught the dataclass's error still does.
``dataclasses.replace(obj, foo=1)`` (and ``Design.replace``) goes through the
same ``__init__`` and is checked too.
"""

from __future__ import annotations

import functools
import inspect
from dataclasses import is_dataclass
from typing import TypeVar

from cranksynth._util.tables import suggestion
from cranksynth.errors import ParameterError

T = TypeVar("T", bound=type)


class FieldError(ParameterError, TypeError):
    """An unknown, missing or surplus field of a design or options dataclass.

    A missing field has no value to show: its message says what is missing
    instead of ParameterError's ``name=value is invalid``.
    """

    def __init__(self, name: str, value: object, allowed: str, why: str = "",
                 message: str | None = None) -> None:
        super().__init__(name, value, allowed, why)
        if message is not None:
            self.args = (message,)


def strict_fields(cls: T) -> T:
    """Class decorator (written above ``@dataclass``): wrong keywords become a :class:`FieldError`.

    The wrapped ``__init__`` calls the generated one; only when that raises a
    TypeError are the arguments bound to its signature to find the mistake
    (a correct call costs nothing more: sweeps build 10^5 designs).

    Parameters
    ----------
    cls : type
        A dataclass.  A subclass that is a dataclass of its own has its own
        ``__init__`` and needs the decorator too.

    Returns
    -------
    type
        ``cls``, its ``__init__`` replaced.
    """
    if not is_dataclass(cls):
        raise TypeError(f"strict_fields needs a dataclass, not {cls.__name__}")
    init = cls.__init__
    sig = inspect.signature(init)
    params = [p for p in sig.parameters.values() if p.name != "self"]
    names = [p.name for p in params]
    required = [p.name for p in params if p.default is inspect.Parameter.empty]
    # the fields with init=False (RodUnits.time) are not arguments: naming one is an unknown field
    listed = ", ".join(names)

    @functools.wraps(init)
    def __init__(self, *args, **kwargs) -> None:  # noqa: N807 -- it is the class's __init__
        try:
            init(self, *args, **kwargs)
        except TypeError:
            # a TypeError from inside __post_init__ is not a keyword mistake: re-raised as it is
            try:
                sig.bind(self, *args, **kwargs)
            except TypeError:
                _refuse(cls.__name__, names, required, listed, args, kwargs)
            raise

    cls.__init__ = __init__
    return cls


def _refuse(cls_name: str, names: list[str], required: list[str], listed: str,
            args: tuple, kwargs: dict) -> None:
    """Raise the FieldError that says why ``args, kwargs`` do not bind (or return if none fits)."""
    unknown = [k for k in kwargs if k not in names]
    if unknown:
        key = unknown[0]
        why = suggestion(key, names)
        if len(unknown) > 1:
            why = (why + "; " if why else "") + f"also unknown: {', '.join(unknown[1:])}"
        raise FieldError(key, kwargs[key], f"a field of {cls_name}: {listed}", why)
    if len(args) > len(names):
        raise FieldError(cls_name, args, f"at most {len(names)} positional values ({listed})",
                         f"{len(args)} were given")
    given = set(names[:len(args)])
    twice = [k for k in kwargs if k in given]
    if twice:
        raise FieldError(twice[0], kwargs[twice[0]], f"one value of {cls_name}.{twice[0]}",
                         "it was given both by position and by name")
    missing = [k for k in required if k not in given and k not in kwargs]
    if missing:
        raise FieldError(missing[0], None, f"a value ({cls_name} requires {', '.join(required)})",
                         message=f"{missing[0]} is missing: {cls_name} requires "
                         f"{', '.join(required)} (missing: {', '.join(missing)})")

