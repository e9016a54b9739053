"""Output directories: written whole or not at all, and never at the cost of a user's files.

A report directory ``DIR`` is written by :func:`write_directory`: the files go
into a fresh temporary directory ``.DIR.tmp-XXXXXXXX`` beside ``DIR``, which
then takes ``DIR``'s place (on Linux the two are swapped in one
``renameat2(RENAME_EXCHANGE)`` call), so ``DIR`` is always either the whole
old directory or the whole new one.

Every directory written carries a marker file, :data:`MARKER`
(``.cranksynth-output.json``), with the cranksynth version and the names of
the files written.  An existing ``DIR`` is replaced only if it is

* empty, or
* a previous cranksynth output: its marker lists every file in it (a report
  written before markers existed is recognised by its files: ``index.html``,
  ``data.json`` with a ``cranksynth.report/...`` schema, ``fig_*.png``).

Anything else (a user's file, a subdirectory, a directory of someone else's
work) is refused with a :class:`~cranksynth.errors.ParameterError` *before*
any computation (:func:`check_output_dir`); ``force=True`` (``--force``)
replaces such a directory, but never the working directory, a parent of it,
the home directory (or a parent of it) or ``/``.  The parent chain is checked
up front too: a path under a file, or in a directory that cannot be written,
is refused before the work starts.

A mount point cannot be swapped: an empty one (its file system's
``lost+found`` aside) or a previous output there is filled in place
(:func:`_fill_in_place`), and anything else in it is refused even with
``force``; its writability is probed in the mount point itself.

Temporary directories left by a run that was killed (kill -9, power loss)
are removed by the next write to the same ``DIR``, and only those: the name
must be ``.DIR.tmp-*`` (or ``.DIR.old-*``), the directory must hold a marker
whose writer is no longer running, and nothing but the files that marker
lists.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import re
import shutil
import socket
import stat
import tempfile
import time
import uuid
import warnings
from collections.abc import Mapping
from pathlib import Path

from cranksynth._util import interrupt
from cranksynth._version import __version__
from cranksynth.errors import ParameterError

#: Name of the marker file written into every output directory.
MARKER = ".cranksynth-output.json"

#: Format version of the marker's JSON.
MARKER_FORMAT = 1

#: Files of a report written before markers existed (see :func:`_legacy_report`).
_LEGACY = re.compile(r"^(index\.html|data\.json|fig_[A-Za-z0-9_.-]+\.png)$")

#: A stale temporary directory of a writer on another host is removed after this long [s].
_FOREIGN_HOST_AGE = 24 * 3600.0


# ---------------------------------------------------------------------------
# what is in a directory
# ---------------------------------------------------------------------------

def read_marker(directory: str | os.PathLike) -> dict | None:
    """The marker of ``directory`` as a dict, or None if it has no valid one."""
    path = Path(directory) / MARKER
    try:
        if path.is_symlink() or not path.is_file() or path.stat().st_size > 1_000_000:
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("cranksynth_output") != MARKER_FORMAT:
        return None
    files = data.get("files")
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        return None
    return data


def _legacy_report(directory: Path, names: list[str]) -> bool:
    """A report written before markers existed: only its own files, and its data.json says so."""
    if "data.json" not in names or not all(_LEGACY.match(n) for n in names):
        return False
    try:
        if (directory / "data.json").stat().st_size > 200_000_000:
            return False
        schema = json.loads((directory / "data.json").read_text(encoding="utf-8")).get("schema", "")
    except (OSError, ValueError, AttributeError):
        return False
    return isinstance(schema, str) and schema.startswith("cranksynth.report/")


#: What a file system keeps at its root (ext2/3/4's fsck directory): not a user's file.
_FS_OWN = ("lost+found",)


def is_mount_point(directory: str | os.PathLike) -> bool:
    """True if ``directory`` is the root of a mounted file system: it cannot be renamed,
    so an output there is written into it in place (see :func:`write_directory`)."""
    try:
        return os.path.ismount(directory) and not Path(directory).is_symlink()
    except OSError:
        return False


def foreign_entries(directory: str | os.PathLike) -> list[str]:
    """Entries of an existing directory that cranksynth did not write (sorted).

    Empty for an empty directory and for a previous cranksynth output (its
    marker lists every file; or a report from before markers, see the module
    docstring).  A subdirectory or a symbolic link is always foreign.

    Raises
    ------
    OSError
        The directory cannot be listed.
    """
    d = Path(directory)
    names = sorted(os.listdir(d))
    if is_mount_point(d):
        names = [n for n in names if n not in _FS_OWN]
    if not names:
        return []
    marker = read_marker(d)
    if marker is not None:
        ours = set(marker["files"]) | {MARKER}
    elif _legacy_report(d, names):
        ours = set(names)
    else:
        ours = set()
    return [n for n in names
            if n not in ours or (d / n).is_symlink() or not (d / n).is_file()]


# ---------------------------------------------------------------------------
# checks made before any computation
# ---------------------------------------------------------------------------

def _protected(real: Path) -> str | None:
    """Why ``real`` (a resolved path) must never be replaced, or None."""
    if real == Path(real.anchor):
        return "the root directory"
    try:
        cwd = Path.cwd().resolve()
    except OSError:                      # the working directory was deleted
        cwd = None
    if cwd is not None:
        if real == cwd:
            return "the working directory"
        if real in cwd.parents:
            return "a parent of the working directory"
    try:
        home = Path.home().resolve()
    except (RuntimeError, KeyError):     # no HOME and no passwd entry
        home = None
    if home is not None:
        if real == home:
            return "the home directory"
        if real in home.parents:
            return "a parent of the home directory"
    return None


def _probe_writable(directory: Path, name: str, shown: str) -> None:
    """Create and remove a directory in ``directory``: the only sure test of writability
    (os.access says yes to root on a read-only file system)."""
    try:
        probe = tempfile.mkdtemp(prefix=".cranksynth-probe-", dir=directory)
    except OSError as exc:
        raise ParameterError(name, shown, "a directory cranksynth can write",
                             f"not writable: cannot create files in {directory}: {exc.strerror or exc}"
                             ) from None
    os.rmdir(probe)


def _nearest_existing(p: Path) -> Path:
    for a in (p, *p.parents):
        if a.exists() or a.is_symlink():
            return a
    return Path(p.anchor)   # pragma: no cover - the root always exists


def _describe(names: list[str], limit: int = 4) -> str:
    shown = ", ".join(names[:limit])
    return shown + (f" and {len(names) - limit} more" if len(names) > limit else "")


def check_output_dir(out: str | os.PathLike, force: bool = False, name: str = "--out") -> Path:
    """Check that ``out`` may be written as an output directory; nothing is changed.

    Call it before the computation whose output goes there, so a refused
    directory costs nothing (:func:`write_directory` checks again).

    Parameters
    ----------
    out : str or path
        The directory.
    force : bool, default False
        Allow replacing an existing directory that holds files cranksynth
        did not write (they are deleted when the new output is in place).
    name : str, default "--out"
        How the user gave the directory (for the message).

    Returns
    -------
    Path
        ``out`` made absolute.

    Raises
    ------
    ParameterError
        ``out`` is empty; the root, home or working directory or a parent of
        these; a file or a symbolic link; a directory with files cranksynth
        did not write (unless ``force``); under a file; or not writable.
    """
    if not isinstance(out, (str, os.PathLike)):
        raise ParameterError(name, out, "a directory path")
    text = os.fspath(out)
    if isinstance(text, bytes) or not text.strip():
        raise ParameterError(name, text, "a directory path (an empty path was given)")
    p = Path(text).absolute()
    why = _protected(Path(os.path.realpath(p)))
    if why is not None:
        raise ParameterError(name, text, "a directory that is not " + why,
                             "cranksynth replaces DIR as a whole, so it never writes the root, home or "
                             "working directory (or their parents) even with --force; give a "
                             "subdirectory such as report")
    if p.is_symlink():
        raise ParameterError(name, text, "a directory, not a symbolic link (give the link's target)")
    if p.exists():
        if not p.is_dir():
            raise ParameterError(name, text, "a directory (a file of that name exists)")
        try:
            foreign = foreign_entries(p)
        except OSError as exc:
            raise ParameterError(name, text, "a readable directory", exc.strerror or str(exc)) from None
        if is_mount_point(p):
            # filled in place: what is there must be cranksynth's, even with --force (a mount
            # point cannot be swapped, and deleting a file system's content is not a report's job)
            if foreign:
                raise ParameterError(
                    name, text, "an empty mount point or a previous cranksynth output",
                    f"it is a mount point holding what cranksynth did not write: {_describe(foreign)}; "
                    "give a subdirectory")
            _probe_writable(p, name, text)
            return p
        if foreign and not force:
            raise ParameterError(
                name, text, "a new or empty directory, or a previous cranksynth output",
                f"it holds what cranksynth did not write: {_describe(foreign)}; give another "
                "directory, or add --force to replace it and delete those")
        _probe_writable(p.parent, name, text)
        return p
    anc = _nearest_existing(p.parent)
    if not anc.is_dir():
        raise ParameterError(name, text, "a path whose parents are directories",
                             f"{anc} is a file, not a directory")
    _probe_writable(anc, name, text)
    return p


def check_parent_dir(path: str | os.PathLike, name: str) -> Path:
    """Check a directory that outputs are written *into* (``reproduce --out``): it may
    exist and hold anything (nothing in it is removed), or be created.

    Raises
    ------
    ParameterError
        Empty path, an existing file, a parent that is a file, not writable.
    """
    text = os.fspath(path) if isinstance(path, (str, os.PathLike)) else None
    if not isinstance(text, str) or not text.strip():
        raise ParameterError(name, path, "a directory path (an empty path was given)")
    p = Path(text).absolute()
    if p.exists() and not p.is_dir():
        raise ParameterError(name, text, "a directory (a file of that name exists)")
    anc = _nearest_existing(p)
    if not anc.is_dir():
        raise ParameterError(name, text, "a path whose parents are directories",
                             f"{anc} is a file, not a directory")
    _probe_writable(anc, name, text)
    return p


def check_output_file(path: str | os.PathLike, name: str, stdout_ok: bool = True) -> Path | None:
    """Check an output file path (``--json``, ``--plot``) before the computation.

    Returns None for ``"-"`` (stdout, where allowed), else the absolute path
    (a symbolic link's target).  The file itself is replaced atomically when
    written (``files.atomic_write``); missing parent directories are created
    then.  An existing device or FIFO (``/dev/null``, ``/dev/stdout``) is
    accepted if it can be written: it is written in place.

    Raises
    ------
    ParameterError
        Empty path, an existing directory, a parent that is a file, or a
        directory that cannot be written.
    """
    text = os.fspath(path) if isinstance(path, (str, os.PathLike)) else None
    if not isinstance(text, str) or not text.strip():
        raise ParameterError(name, path, "a file path (an empty path was given)")
    if text == "-":
        if stdout_ok:
            return None
        raise ParameterError(name, text, "a file path (this output cannot go to stdout)")
    p = Path(text).absolute()
    if p.is_dir():
        raise ParameterError(name, text, "a file path (a directory of that name exists)")
    try:
        st = os.stat(p)
    except OSError:
        st = None
    if st is not None and not stat.S_ISREG(st.st_mode):
        # a device, a FIFO, /dev/stdout: written in place (files.atomic_write), not replaced
        if not os.access(p, os.W_OK):
            raise ParameterError(name, text, "a file cranksynth can write", "permission denied")
        return p
    if p.is_symlink():
        p = Path(os.path.realpath(p))       # the link's target is what gets replaced
    anc = _nearest_existing(p.parent)
    if not anc.is_dir():
        raise ParameterError(name, text, "a path whose parents are directories",
                             f"{anc} is a file, not a directory")
    _probe_writable(anc, name, text)
    return p


# ---------------------------------------------------------------------------
# writing
# ---------------------------------------------------------------------------

def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2 RENAME_EXCHANGE); False if unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    AT_FDCWD, RENAME_EXCHANGE = -100, 2
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    rc = fn(AT_FDCWD, os.fsencode(a), AT_FDCWD, os.fsencode(b), RENAME_EXCHANGE)
    return rc == 0


def _alive(pid: object) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:          # someone else's live process
        return True
    return True


def _stale_name(out: Path) -> re.Pattern:
    return re.compile(rf"^\.{re.escape(out.name)}\.(tmp|old)-[A-Za-z0-9_]+$")


def clean_stale(out: str | os.PathLike) -> list[Path]:
    """Remove the temporary directories that killed runs left beside ``out``.

    Only directories named ``.NAME.tmp-*`` or ``.NAME.old-*`` (``NAME`` =
    ``out``'s name) are considered, and of those only ones with a marker
    whose writer is gone (same host and its process no longer exists, or
    another host and a day old) and nothing but the files the marker lists.
    A ``.old-*`` directory (the previous output, kept aside by the fallback
    swap) is removed only when ``out`` itself exists.

    Returns
    -------
    list of Path
        What was removed.
    """
    out = Path(out).absolute()
    pattern = _stale_name(out)
    removed = []
    try:
        entries = list(os.scandir(out.parent))
    except OSError:
        return removed
    host = socket.gethostname()
    for e in entries:
        m = pattern.match(e.name)
        if not m or e.is_symlink() or not e.is_dir(follow_symlinks=False):
            continue
        if m.group(1) == "old" and not out.is_dir():
            continue          # the only copy of the previous output
        path = Path(e.path)
        marker = read_marker(path)
        if marker is None:
            continue
        if marker.get("host") == host:
            if marker.get("pid") == os.getpid() or _alive(marker.get("pid")):
                continue
        else:
            try:
                if time.time() - path.stat().st_mtime < _FOREIGN_HOST_AGE:
                    continue
            except OSError:
                continue
        try:
            if foreign_entries(path):
                continue
        except OSError:
            continue
        shutil.rmtree(path, ignore_errors=True)
        removed.append(path)
    return removed


def _remove_replaced(old: Path, force: bool, out: Path) -> None:
    """Delete the directory that was replaced, which now sits at ``old``.

    Only cranksynth's own files are deleted (all of it with ``force``).  If
    something else appeared in it after the up-front check, it is kept under
    a visible name beside the new output and a warning says where.
    """
    if force:
        shutil.rmtree(old, ignore_errors=True)
        return
    try:
        foreign = foreign_entries(old)
    except OSError:
        foreign = ["(unlistable)"]
    if not foreign:
        shutil.rmtree(old, ignore_errors=True)
        return
    kept = out.parent / f"{out.name}.kept-{time.strftime('%Y%m%d-%H%M%S')}-{uuid.uuid4().hex[:4]}"
    with contextlib.suppress(OSError):
        os.rename(old, kept)
        warnings.warn(f"{out} changed while cranksynth was writing it ({_describe(foreign)} appeared); "
                      f"the previous directory is kept as {kept}", RuntimeWarning, stacklevel=3)
        return
    warnings.warn(f"the previous {out} is kept as {old}", RuntimeWarning, stacklevel=3)


def write_directory(out: str | os.PathLike, files: Mapping[str, bytes], force: bool = False,
                    name: str = "--out", kind: str = "output") -> Path:
    """Write ``files`` (name -> bytes) as the directory ``out``, atomically.

    The marker (:data:`MARKER`) is written first into a fresh temporary
    directory beside ``out``, then the files (each flushed to disk), then the
    temporary directory takes the place of ``out``.  If anything fails, or
    the process is interrupted, ``out`` is left as it was and the temporary
    directory is removed (or, after kill -9, by the next write).

    Parameters
    ----------
    out : str or path
        The directory (see :func:`check_output_dir` for what is refused).
    files : mapping of str to bytes
        Plain file names (no directories, not the marker's name).
    force : bool, default False
        Replace a directory holding files cranksynth did not write.
    name : str, default "--out"
        How the user gave the directory (for messages).
    kind : str
        What the output is (``"report"``...), recorded in the marker.

    Returns
    -------
    Path
        ``out`` made absolute.

    Raises
    ------
    ParameterError
        ``out`` is refused (see :func:`check_output_dir`), or a file name is
        not a plain name.
    """
    interrupt.check()           # the command was interrupted: nothing is written
    out = check_output_dir(out, force=force, name=name)
    for fname in files:
        if (not isinstance(fname, str) or not fname or fname in (".", "..", MARKER)
                or "/" in fname or os.sep in fname or "\0" in fname):
            raise ParameterError("files", fname, f"plain file names other than {MARKER}")
    if out.is_dir() and is_mount_point(out):
        _fill_in_place(out, files, kind)
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    clean_stale(out)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    ours = tmp          # what to remove on failure: the new files, never the replaced directory
    try:
        marker = {"cranksynth_output": MARKER_FORMAT, "version": __version__, "kind": kind,
                  "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "host": socket.gethostname(),
                  "pid": os.getpid(), "files": sorted(files)}
        _write_file(tmp / MARKER, (json.dumps(marker, indent=1) + "\n").encode("utf-8"))
        for fname, content in files.items():
            _write_file(tmp / fname, content)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)       # mkdtemp makes 0700; a plain mkdir would not
        interrupt.check()
        if out.exists() or out.is_symlink():
            # again, just before the swap: the directory may have changed during the run
            check_output_dir(out, force=force, name=name)
            if _exchange(tmp, out):
                ours = None                 # tmp now holds the replaced directory
                _remove_replaced(tmp, force, out)
                return out
            old = out.parent / f".{out.name}.old-{uuid.uuid4().hex[:8]}"
            os.rename(out, old)
            try:
                os.rename(tmp, out)
            except BaseException:
                os.rename(old, out)
                raise
            ours = None
            _remove_replaced(old, force, out)
        else:
            os.rename(tmp, out)
            ours = None
    except BaseException:
        if ours is not None:
            shutil.rmtree(ours, ignore_errors=True)
        raise
    return out


def _marker(files: Mapping[str, bytes], kind: str) -> bytes:
    marker = {"cranksynth_output": MARKER_FORMAT, "version": __version__, "kind": kind,
              "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "host": socket.gethostname(),
              "pid": os.getpid(), "files": sorted(files)}
    return (json.dumps(marker, indent=1) + "\n").encode("utf-8")


def _fill_in_place(out: Path, files: Mapping[str, bytes], kind: str) -> None:
    """Write ``files`` into the mount point ``out`` (empty, or a previous output).

    A mount point cannot be swapped for a new directory, so each file is
    written beside its place and renamed onto it; the marker, listing the old
    files and the new, goes first, so whatever a kill leaves is recognised as
    cranksynth's and replaced by the next run.  On a failure the new files are
    removed again (an old output's files that were already replaced are not
    restored); the old output's files that the new one lacks are deleted last.
    """
    old = read_marker(out)
    previous = set(old["files"]) if old is not None else set()
    _atomic_file(out, MARKER, _marker(set(files) | previous, kind))
    written: list[str] = []
    try:
        for fname, content in files.items():
            _atomic_file(out, fname, content)
            written.append(fname)
    except BaseException:
        for fname in written:
            if fname not in previous:
                with contextlib.suppress(OSError):
                    os.unlink(out / fname)
        with contextlib.suppress(OSError):
            if old is not None:
                _atomic_file(out, MARKER, (json.dumps(old, indent=1) + "\n").encode("utf-8"))
            else:
                os.unlink(out / MARKER)
        raise
    for fname in sorted(previous - set(files)):
        p = out / fname
        if p.is_file() and not p.is_symlink():
            with contextlib.suppress(OSError):
                os.unlink(p)
    _atomic_file(out, MARKER, _marker(files, kind))


def _atomic_file(directory: Path, fname: str, content: bytes) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{fname}.", dir=directory)
    os.close(fd)
    try:
        _write_file(Path(tmp), content)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, directory / fname)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _write_file(path: Path, content: bytes) -> None:
    with open(path, "wb") as fh:
        fh.write(content)
        fh.flush()
        os.fsync(fh.fileno())
