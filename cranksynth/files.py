"""Atomic file output: a file is written whole or not at all."""

from __future__ import annotations

import json
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


def to_jsonable(obj: Any) -> Any:
    """JSON form of numpy arrays and scalars, complex numbers and objects with ``as_dict``."""
    if isinstance(obj, np.ndarray):
        if np.iscomplexobj(obj):
            return [[float(z.real), float(z.imag)] for z in obj.ravel()]
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, (complex, np.complexfloating)):
        return [float(obj.real), float(obj.imag)]
    if isinstance(obj, np.bool_):
        return bool(obj)
    if hasattr(obj, "as_dict"):
        return obj.as_dict()
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def dumps(data: Any) -> str:
    """JSON text, numpy arrays and complex numbers converted; NaN kept as NaN."""
    return json.dumps(data, default=to_jsonable, indent=1)


def atomic_write(path: str | os.PathLike, writer: Callable[[str], None]) -> Path:
    """Call ``writer(tmp_path)`` then rename the temporary file onto ``path``.

    The temporary file sits in the destination's directory so the rename is
    atomic on POSIX; on any failure it is removed and the old file (if any)
    is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        writer(tmp)
        # mkstemp creates 0600; give the file the permissions an ordinary
        # open() would (0666 less the umask)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write text atomically; ``"-"`` writes to stdout."""
    if str(path) == "-":
        sys.stdout.write(text)
        if not text.endswith("\n"):
            sys.stdout.write("\n")
        return

    def w(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    atomic_write(path, w)


def write_json(path: str | os.PathLike, data: Any) -> None:
    """Write JSON atomically (``"-"`` for stdout)."""
    write_text(path, dumps(data))


def figure_format(path: str | os.PathLike) -> str:
    """The figure format a path asks for: its suffix, lower case (``"png"`` without one)."""
    return Path(path).suffix.lstrip(".").lower() or "png"


def check_figure_format(path: str | os.PathLike, name: str = "--plot") -> str:
    """The format of ``path`` if matplotlib can write it, else a ParameterError.

    Checked before a computation whose figure goes there (``--plot x.xyz``
    fails at once, not after the work).
    """
    from matplotlib.backend_bases import FigureCanvasBase

    from .errors import ParameterError

    fmt = figure_format(path)
    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    if fmt not in formats:
        raise ParameterError(name, os.fspath(path), "a file name ending in a figure format: ."
                             + ", .".join(formats))
    return fmt


def save_figure(fig: Any, path: str | os.PathLike, **kw: Any) -> None:
    """Save a matplotlib figure atomically, format from the path's suffix."""
    fmt = figure_format(path)
    atomic_write(path, lambda tmp: fig.savefig(tmp, format=fmt, **kw))


def write_csv(path: str | os.PathLike, header: list[str], rows: list[list[Any]]) -> None:
    """Write a CSV table atomically (``"-"`` for stdout); None is written as an empty cell."""
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow(["" if v is None else v for v in row])
    write_text(path, buf.getvalue())
