"""The package's one TOML loader: every file problem is a ParameterError naming the file."""

from __future__ import annotations

import os
import tomllib

from ..errors import ParameterError


def load_toml(path: str | os.PathLike, name: str = "file") -> dict:
    """Read a TOML file into a dict.

    Parameters
    ----------
    path : str or path
        The file.
    name : str, default "file"
        How the user gave the file (``"file"``, ``"--physical"``...): the
        name of the ParameterError.

    Returns
    -------
    dict

    Raises
    ------
    ParameterError
        The file is missing, a directory, unreadable, not UTF-8 (e.g. binary
        content) or not valid TOML; the message names the file and says why.
    """
    p = os.fspath(path)
    if p == "":
        raise ParameterError(name, p, "the path of a TOML file (an empty path was given)")
    try:
        with open(p, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise ParameterError(name, p, "an existing TOML file") from None
    except IsADirectoryError:
        raise ParameterError(name, p, "a TOML file, not a directory") from None
    except OSError as exc:
        raise ParameterError(name, p, "a readable TOML file", exc.strerror or type(exc).__name__) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ParameterError(name, p, "a UTF-8 text file in TOML",
                             f"byte {exc.start} is not UTF-8: binary content?") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(name, p, f"valid TOML ({exc})") from None
