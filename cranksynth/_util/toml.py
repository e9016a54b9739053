"""The package's one TOML loader: every file problem is a ParameterError naming the file."""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tomllib
from collections.abc import Iterator

from cranksynth.errors import ParameterError

#: The largest input file read [bytes]: a study, rod or problem file is a few hundred
#: bytes; a cap checked before reading keeps /dev/zero or a huge sparse file from
#: filling the memory.
MAX_FILE_BYTES = 1_000_000


def _kind(mode: int) -> str:
    """What a non-regular file is, in words."""
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def read_input(path: str | os.PathLike, name: str = "file", what: str = "TOML file",
               limit: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of an input file: a regular file of at most ``limit`` bytes.

    The file is opened without blocking (a FIFO with no writer would block
    ``open``) and its type and size are checked on the open descriptor before
    anything is read; at most ``limit + 1`` bytes are read, so a file that
    grows after the check is refused too.

    Parameters
    ----------
    path : str or path
        The file.
    name : str, default "file"
        How the user gave the file: the name of the ParameterError.
    what : str, default "TOML file"
        What the file should be, for the message.
    limit : int, default :data:`MAX_FILE_BYTES`
        The largest size accepted [bytes], >= 0.

    Raises
    ------
    ParameterError
        Empty path, missing, a directory, a FIFO, device or socket, larger
        than ``limit``, or unreadable.
    """
    p = os.fspath(path)
    if p == "":
        raise ParameterError(name, p, f"the path of a {what} (an empty path was given)")
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    except FileNotFoundError:
        raise ParameterError(name, p, f"an existing {what}") from None
    except IsADirectoryError:
        raise ParameterError(name, p, f"a {what}, not a directory") from None
    except OSError as exc:
        if exc.errno == errno.ENXIO:         # a socket file: nothing to open
            raise ParameterError(name, p, f"a regular {what}", "it is a socket") from None
        raise ParameterError(name, p, f"a readable {what}", exc.strerror or type(exc).__name__) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ParameterError(name, p, f"a regular {what}", f"it is {_kind(st.st_mode)}")
        if st.st_size > limit:
            raise ParameterError(name, p, f"a {what} of at most {limit:,} bytes",
                                 f"it has {st.st_size:,} bytes")
        chunks, n = [], 0
        while n <= limit:
            b = os.read(fd, min(1 << 16, limit + 1 - n))
            if not b:
                break
            chunks.append(b)
            n += len(b)
        if n > limit:
            raise ParameterError(name, p, f"a {what} of at most {limit:,} bytes", "it grew while being read")
        return b"".join(chunks)
    except OSError as exc:
        raise ParameterError(name, p, f"a readable {what}", exc.strerror or type(exc).__name__) from None
    finally:
        os.close(fd)


def load_toml(path: str | os.PathLike, name: str = "file") -> dict:
    """Read a TOML file into a dict.

    Parameters
    ----------
    path : str or path
        The file: a regular file of at most :data:`MAX_FILE_BYTES` bytes,
        UTF-8 (a leading byte-order mark is allowed).
    name : str, default "file"
        How the user gave the file (``"file"``, ``"--physical"``...): the
        name of the ParameterError.

    Returns
    -------
    dict

    Raises
    ------
    ParameterError
        The file is refused by :func:`read_input` (missing, a directory, a
        FIFO or device, too large, unreadable), not UTF-8 (e.g. binary
        content) or not valid TOML; the message names the file and says why.
    """
    p = os.fspath(path)
    raw = read_input(p, name)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ParameterError(name, p, "a UTF-8 text file in TOML",
                             f"byte {exc.start} is not UTF-8: binary content?") from None
    # editors on Windows write a byte-order mark; TOML's parser calls it an invalid statement
    text = text.removeprefix("\ufeff")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(name, p, f"valid TOML ({exc})") from None


@contextlib.contextmanager
def naming_file(path: str | os.PathLike) -> Iterator[None]:
    """A ParameterError raised by the block about a file's content says which file.

    The error keeps its name (the key: ``rod.L``, ``operating.rpm``...), value
    and allowed range; ``in PATH`` is added to its reason unless the message
    names the file already.
    """
    p = os.fspath(path)
    try:
        yield
    except ParameterError as exc:
        if p in str(exc):
            raise
        why = f"{exc.why}; in {p}" if exc.why else f"in {p}"
        raise ParameterError(exc.name, exc.value, exc.allowed, why) from None
