"""The JSON-lines sweep log: what makes a sweep resumable.

The first line is a header: the format version, the task's identity (name
and every parameter), the number of items, the chunk size and the creation
time.  Each further line is one finished item::

    {"index":3,"design":{"S":0.3,...},"values":{"amplitude":0.00231,...},"elapsed_s":0.0007,
     "cpu_s":0.0007,"worker":"host:pid"}
    {"index":9,"design":{...},"error":{"type":"ConvergenceError","message":"..."},...}

The warnings a chunk raised (in whichever process ran it) are on its first
record, ``"warnings": [{"category", "message", "filename", "lineno"}]``, and
the sweep warns them again in its own process.

A chunk's lines are written in one ``write`` and flushed at once, so a
killed sweep leaves at most a cut last line, which the next run discards
(the items on it are computed again, nothing else is).  A JSON float round
trip is exact, so numbers read back are bit-identical to the computed ones.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from cranksynth import files
from cranksynth.analysis.sweep.result import SweepFailure, SweepResult
from cranksynth.errors import ParameterError
from cranksynth.rod.params import Design

__all__ = ["LOG_FORMAT", "SweepLog", "compact", "encode_records", "now", "read_sweep"]

#: Format version of the JSON-lines sweep log (first line of every ``out`` file).
LOG_FORMAT = 1


def now() -> str:
    """The current UTC time, ISO 8601 to the second."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def compact(obj: Any, lenient: bool = False) -> str:
    """One-line JSON (NaN allowed); ``lenient``: anything without a JSON form by its repr
    (for identities only)."""
    def default(o: Any) -> Any:
        try:
            return files.to_jsonable(o)
        except TypeError:
            if lenient:
                return repr(o)
            raise

    return json.dumps(obj, default=default, separators=(",", ":"), allow_nan=True)


def encode_records(recs: Sequence[dict]) -> bytes:
    """The log's lines of item records (``{"index", "design", "values" or "error", ...}``)."""
    return "".join(compact(r) + "\n" for r in recs).encode()


def _task_diff(stored: Any, now_: dict) -> str:
    if not isinstance(stored, dict) or stored.get("name") != now_["name"]:
        name = stored.get("name") if isinstance(stored, dict) else stored
        return f"it was written by task {name!r}"
    a, b = stored.get("params") or {}, now_["params"]
    diff = [f"{k}={a.get(k)!r} there, {b.get(k)!r} now" for k in sorted(set(a) | set(b))
            if a.get(k) != b.get(k)]
    return "it has " + ", ".join(diff)


def _lock(fh: Any, path: Path) -> None:
    try:
        import fcntl
    except ImportError:  # not POSIX: no protection against two writers
        return
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        raise ParameterError("out", str(path), "a log no other running sweep is writing") from None


class SweepLog:
    """An open sweep log, exclusively locked (POSIX ``flock``) while the sweep runs.

    Parameters
    ----------
    path : Path
        The ``.jsonl`` file; created (with its parents) if missing.
    identity : dict
        The task's identity (:attr:`Task.identity`); an existing log must have it.
    name : str
        The task's name, for messages.
    records : sequence of dict
        The JSON form of every design, in order; an existing log's items must
        match them at their indices.
    chunk : int
        The chunk size to record in a new log's header.

    Attributes
    ----------
    done : dict
        index -> record of the items already in the log.
    chunk : int
        The chunk size of the log (an existing log's own; 1 for a log written
        before chunks were recorded).
    fd : int
        The file descriptor (forked worker processes close their copy).

    Raises
    ------
    ParameterError
        ``path`` is a directory, cannot be created, is not a sweep log (a
        user's file is never truncated), belongs to another task or other
        designs, has a bad line before its end, or another sweep holds it.
    """

    def __init__(self, path: Path, identity: dict, name: str, records: Sequence[dict], chunk: int) -> None:
        self.path = path
        self.fh = None
        self.done: dict[int, dict] = {}
        self.chunk = int(chunk)
        header = {"cranksynth_sweep": LOG_FORMAT, "task": identity, "n": len(records),
                  "chunk": self.chunk, "created": now()}
        if path.is_dir():
            raise ParameterError("out", str(path), "a sweep-log file (.jsonl), not a directory")
        if path.exists() and not path.is_file():
            # a FIFO or a device cannot be read back to resume (a FIFO would block the sweep)
            raise ParameterError("out", str(path), "a regular sweep-log file (.jsonl)",
                                 "it is a device, FIFO or socket")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fh = open(path, "a+b")  # noqa: SIM115 -- kept open for the whole sweep
        except OSError as exc:
            raise ParameterError("out", str(path), "a sweep-log file that can be created",
                                 exc.strerror or str(exc)) from None
        try:
            _lock(fh, path)
            fh.seek(0)
            data = fh.read()
            good = self._parse(data, identity, name, records)
            if good == 0 and data:
                # no complete header line: not a sweep log (a user's file without a
                # newline, say), and never truncated
                raise ParameterError("out", str(path), "a cranksynth sweep log or a new file",
                                     "it has content but no sweep-log header line")
            if good < len(data):
                fh.truncate(good)  # drop a line cut short by an interrupted run
            fh.seek(0, os.SEEK_END)
            if good == 0:
                fh.write((compact(header) + "\n").encode())
                fh.flush()
        except BaseException:
            fh.close()
            raise
        self.fh = fh
        self.fd = fh.fileno()

    def _parse(self, data: bytes, identity: dict, name: str, records: Sequence[dict]) -> int:
        """Read existing records; return the byte length of the complete, valid prefix."""
        where = str(self.path)
        pos = 0
        lines = data.split(b"\n")
        for lineno, raw in enumerate(lines, start=1):
            if lineno == len(lines):  # no newline after it: empty, or cut short by a kill
                break
            try:
                rec = json.loads(raw)
            except ValueError:
                if lineno == len(lines) - 1 and not raw.strip():
                    break
                raise ParameterError("out", where, "a cranksynth sweep log",
                                     f"line {lineno} is not valid JSON") from None
            if lineno == 1:
                if not isinstance(rec, dict) or rec.get("cranksynth_sweep") != LOG_FORMAT:
                    raise ParameterError("out", where, "a cranksynth sweep log (format "
                                         f"{LOG_FORMAT}) or a new file", "its first line is no header")
                if rec.get("task") != identity:
                    raise ParameterError("out", where, f"a log of task {name!r} with these "
                                         "parameters", _task_diff(rec.get("task"), identity)
                                         + "; use another file for another task")
                # a log written before chunks were recorded computed every item alone
                self.chunk = int(rec.get("chunk", 1))
            else:
                self._check_record(rec, lineno, records)
            pos += len(raw) + 1
        return pos

    def _check_record(self, rec: Any, lineno: int, records: Sequence[dict]) -> None:
        where = str(self.path)
        try:
            i = int(rec["index"])
            stored = rec["design"]
            if not isinstance(stored, dict) or ("values" in rec) == ("error" in rec):
                raise KeyError("values/error")
        except (KeyError, TypeError, ValueError) as exc:
            raise ParameterError("out", where, "a cranksynth sweep log",
                                 f"line {lineno} is not an item record ({exc})") from None
        if not 0 <= i < len(records) or stored != records[i]:
            mine = records[i] if 0 <= i < len(records) else "no such item"
            raise ParameterError("out", where, "a log of the same designs",
                                 f"item {i} (line {lineno}) was {stored} there, but is "
                                 f"{mine} now; use another file for other designs")
        self.done.setdefault(i, rec)

    def append(self, recs: Sequence[dict], encoded: bytes | None = None) -> None:
        """Append finished items: one write of whole lines, flushed (a kill leaves at
        most one partial last line, which the next run discards).  ``encoded``: the
        same records as :func:`encode_records` gives them (a worker encoded them)."""
        if recs:
            self.fh.write(encode_records(recs) if encoded is None else encoded)
            self.fh.flush()

    def close(self) -> None:
        """Flush, fsync and close (idempotent)."""
        if self.fh is not None:
            with contextlib.suppress(OSError):
                self.fh.flush()
                os.fsync(self.fh.fileno())
            self.fh.close()
            self.fh = None


def _design_of(d: Mapping, model: Any) -> Any:
    if "model" in d:
        if model is not None and getattr(model, "name", None) == d["model"]:
            return model.at(**{k: v for k, v in d.items() if k != "model"})
        return dict(d)
    try:
        return Design(**d)
    except (TypeError, ParameterError):
        return dict(d)


def read_sweep(path: str | os.PathLike, model: Any = None) -> SweepResult:
    """Read a sweep log (finished or not) without computing anything.

    Parameters
    ----------
    path : str or path
        A ``.jsonl`` file written by :func:`~cranksynth.sweep` (``out=``).
    model : Model, optional
        The model of a user's configured systems: their designs are then
        ``model.at(...)``; without it they stay dicts (rod designs are always
        :class:`~cranksynth.Design`).

    Returns
    -------
    SweepResult
        Only the items recorded so far, in index order; their indices in the
        full sweep are ``provenance["indices"]``.

    Raises
    ------
    ParameterError
        If the file is missing or is not a sweep log.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ParameterError("path", str(path), "an existing sweep log") from None
    lines = data.split(b"\n")[:-1]  # the part after the last newline is incomplete
    recs = []
    header = None
    for lineno, raw in enumerate(lines, start=1):
        try:
            rec = json.loads(raw)
        except ValueError:
            raise ParameterError("path", str(path), "a cranksynth sweep log",
                                 f"line {lineno} is not valid JSON") from None
        if lineno == 1:
            header = rec
        else:
            recs.append(rec)
    if not isinstance(header, dict) or header.get("cranksynth_sweep") != LOG_FORMAT:
        raise ParameterError("path", str(path), "a cranksynth sweep log", "no header line")
    by_index: dict[int, dict] = {}
    for rec in recs:
        by_index.setdefault(int(rec["index"]), rec)
    idx = sorted(by_index)
    designs = tuple(_design_of(by_index[i]["design"], model) for i in idx)
    values = tuple(by_index[i].get("values") for i in idx)
    failures = tuple(SweepFailure(k, designs[k], by_index[i]["error"]["type"],
                                  by_index[i]["error"]["message"])
                     for k, i in enumerate(idx) if "error" in by_index[i])
    prov = {"task": header.get("task"), "n": header.get("n"), "chunk": header.get("chunk", 1),
            "out": str(path), "created": header.get("created"), "indices": idx}
    return SweepResult(designs, values, failures, prov)
