"""Provenance of a computation: versions, git commit, platform, CPUs, options.

One helper for every result that is written to disk (studies, reports,
sweeps), so that they all record the same facts under the same keys.
Nothing here imports a numerical module: options objects are passed in.

Examples
--------
>>> from cranksynth._util.provenance import provenance
>>> p = provenance(source="doc example")
>>> sorted(p)[:4]
['command', 'cpu_count', 'git_commit', 'options']
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from dataclasses import asdict, is_dataclass
from functools import cache
from pathlib import Path

#: Distributions whose versions a provenance record lists.
DISTRIBUTIONS = ("cranksynth", "numpy", "scipy", "casadi", "cvxpy", "clarabel", "matplotlib", "rich")


def versions() -> dict[str, str]:
    """Python's version and each of :data:`DISTRIBUTIONS`' ("not installed" if absent)."""
    return dict(_versions())


@cache
def _versions() -> tuple[tuple[str, str], ...]:
    # read once per process: the metadata lookups cost as much as a small sweep, and
    # the modules a process has imported do not change under it
    from importlib import metadata

    out = [("python", platform.python_version())]
    for dist in DISTRIBUTIONS:
        try:
            out.append((dist, metadata.version(dist)))
        except metadata.PackageNotFoundError:
            out.append((dist, "not installed"))
    return tuple(out)


def git_commit(root: str | os.PathLike | None = None) -> str | None:
    """The commit of the source tree (with " (with uncommitted changes)" if it is
    dirty), or None outside a git checkout or without git.

    Parameters
    ----------
    root : path, optional
        The checkout; default the directory holding the ``cranksynth`` package.
    """
    root = Path(root) if root is not None else Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return None
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5, check=False)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return out.stdout.strip() + (" (with uncommitted changes)" if dirty.stdout.strip() else "")


def cpu_count() -> int:
    """CPUs of this machine (1 if unknown)."""
    return int(os.cpu_count() or 1)


def jsonable_field(value: object) -> bool:
    """Whether an options field is a plain JSON value (numbers, strings, lists of them)."""
    scalar = (bool, int, float, str)
    return value is None or isinstance(value, scalar) or (
        isinstance(value, (list, tuple)) and all(isinstance(x, scalar) for x in value))


def options_dict(options: object) -> dict:
    """The plain-valued fields of an options dataclass (nested options objects are left out:
    record them under their own name)."""
    if not is_dataclass(options) or isinstance(options, type):
        raise TypeError(f"an options dataclass instance, not {type(options).__name__}")
    return {k: v for k, v in asdict(options).items() if jsonable_field(v)}


def provenance(source: str = "", options: dict | None = None, command: str | None = None,
               **extra: object) -> dict:
    """A provenance record.

    Parameters
    ----------
    source : str
        Where the input came from ("default study", a file name...).
    options : dict, optional
        ``{name: options dataclass}``; each is recorded by :func:`options_dict`.
    command : str, optional
        The command line; default ``sys.argv`` joined, the program by its name only
        (``cranksynth report ...``, not the installation's path to it).
    **extra
        Further keys (timings, the spec...), stored as given.

    Returns
    -------
    dict
        ``source, started, versions, git_commit, platform, cpu_count, command,
        options`` and the extra keys.
    """
    rec = {"source": source, "started": time.strftime("%Y-%m-%d %H:%M:%S %z"), "versions": versions(),
           "git_commit": git_commit(), "platform": platform.platform(), "cpu_count": cpu_count(),
           "command": command if command is not None else _command_line(),
           "options": {k: options_dict(v) for k, v in (options or {}).items()}}
    rec.update(extra)
    return rec


def _command_line() -> str:
    """``sys.argv`` joined, argv[0] by its base name: a committed report's provenance names the
    command as the user types it, never the path of the machine it ran on."""
    if not sys.argv:
        return ""
    return " ".join([os.path.basename(sys.argv[0]), *sys.argv[1:]])
