"""File output: a file is written whole or not at all (a device or FIFO: whole content, in place)."""

from __future__ import annotations

import json
import os
import stat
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


def _same_stream(st: os.stat_result) -> Any:
    """This process's stdout or stderr if ``st`` is the file it writes to, else None."""
    for fd, stream in ((1, sys.stdout), (2, sys.stderr)):
        try:
            if os.path.samestat(st, os.fstat(fd)):
                return stream
        except OSError:
            continue
    return None


def _stream(path: Path, st: os.stat_result, writer: Callable[[str], None]) -> None:
    """Write into an existing non-regular file (a device, a FIFO, /dev/stdout) in place.

    Such a file cannot be replaced by a rename without destroying it, and need
    not be: the content is made whole in a private temporary file first, so a
    failing writer sends nothing.  A target that is this process's own stdout
    or stderr (``/dev/stdout``) is written through that stream, in order with
    what else the process prints.
    """
    with tempfile.TemporaryDirectory(prefix="cranksynth-") as d:
        tmp = os.path.join(d, "out" + path.suffix)
        writer(tmp)
        with open(tmp, "rb") as fh:
            data = fh.read()
    stream = _same_stream(st)
    if stream is not None:
        stream.flush()
        buf = getattr(stream, "buffer", None)
        if buf is not None:
            buf.write(data)
        else:                       # a text-only replacement (a test's capture)
            stream.write(data.decode("utf-8", "replace"))
        stream.flush()
        return
    with open(path, "wb") as fh:    # a FIFO: blocks until a reader opens it, as any writer does
        fh.write(data)


def atomic_write(path: str | os.PathLike, writer: Callable[[str], None]) -> Path:
    """Call ``writer(tmp_path)`` then rename the temporary file onto ``path``.

    The temporary file sits in the destination's directory so the rename is
    atomic on POSIX; on any failure it is removed and the old file (if any)
    is left untouched.  A symbolic link keeps being a link: the file it
    points to is replaced (or created).  An existing file that is not a
    regular file (a character device such as /dev/null, a FIFO, a socket, or
    /dev/stdout) is never renamed over: the finished content is written into
    it in place.

    Raises
    ------
    ParameterError
        ``path`` is a directory (or a link to one).
    """
    from cranksynth._util import interrupt
    from cranksynth.errors import ParameterError

    interrupt.check()           # the command was interrupted: nothing is written
    path = Path(path)
    try:
        st = os.stat(path)
    except OSError:
        st = None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise ParameterError("path", os.fspath(path), "a file path, not a directory")
    if st is not None and (not stat.S_ISREG(st.st_mode) or _same_stream(st) is not None):
        _stream(path, st, writer)
        return path
    if path.is_symlink():
        path = Path(os.path.realpath(path))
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

    from cranksynth.errors import ParameterError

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
