"""The sweep engine: chunks, workers, the streamed log, resume.

:func:`sweep` cuts the designs into *chunks* of consecutive indices (their
size depends on the number of designs only, and is recorded in the log), and
runs one task call per chunk: in this process (``"serial"``), on local worker
processes started once for the sweep, on an executor you pass, or on Dask
(one Dask task per chunk).  A chunk travels to a worker as one pickled
payload; a user's model (a :class:`~cranksynth.models.ForcedODE`) travels
once per worker process and is kept there, so its compiled functions are
built once per worker, not once per chunk.  Finished chunks are written to
the log in the order they complete, each in one buffered write.

Every executor runs the same function on the same chunks, so all of them
give bit-identical numbers.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib
import os
import pickle
import socket
import time
import uuid
import warnings
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cloudpickle  # a task or model rhs defined in a script or notebook travels by value

from cranksynth._util.fields import strict_fields
from cranksynth._util.provenance import versions
from cranksynth.analysis.sweep.backends import SCHEDULER_TIMEOUT, START_METHODS, Backend
from cranksynth.analysis.sweep.designs import (
    MAX_ITEMS,
    as_system,
    check_sweep_size,
    max_workers,
    system_record,
)
from cranksynth.analysis.sweep.log import SweepLog, encode_records, now
from cranksynth.analysis.sweep.progress import progress as _progress
from cranksynth.analysis.sweep.result import SweepFailure, SweepResult
from cranksynth.analysis.sweep.tasks import Task, registry_state, resolve_task
from cranksynth.core.model import Configured
from cranksynth.errors import ConvergenceError, ParameterError, check_int, check_positive

__all__ = ["MAX_CHUNK", "SweepOptions", "default_chunk", "plan_chunks", "run_chunk", "run_packed",
           "sweep"]

#: The largest default chunk (designs per task call).  Each chunk costs the
#: sweeping process two pickled messages and its executor threads' wake-ups, and a
#: chained task (``orbit``) a cold start; beyond 128 designs that overhead is a
#: small part of a chunk's work (docs/sweeps.md, "Chunks").
MAX_CHUNK = 128


def default_chunk(n: int) -> int:
    """Designs per task call for a sweep of ``n``: ``n // 64`` between 1 and :data:`MAX_CHUNK`.

    It depends on ``n`` only (not on the executor or the worker count), so
    every executor cuts the sweep the same way: chunks of a chained task
    (warm starts) then give the same numbers everywhere.  At least 64
    chunks keep two to a few dozen workers busy to the end; at 128 designs of
    the fastest task the per-call cost (pickling, a pipe or a Dask round trip,
    and the cold start of a chained task) is a small fraction of the chunk
    (docs/sweeps.md, "Chunks" and "Performance").
    """
    return max(1, min(MAX_CHUNK, n // 64))


@strict_fields
@dataclass(frozen=True)
class SweepOptions:
    """How :func:`sweep` runs (options, separate from the designs and task).

    Parameters
    ----------
    workers : int, optional
        Local worker processes (``executor`` None or ``"local"``), 1 ..
        :func:`max_workers`; default ``min(2, cpu count)``.  Ignored by Dask
        (the cluster decides).
    max_pending : int, optional
        Chunks submitted ahead of the finished ones (>= 1); default two per
        worker (per Dask thread).  Bounds memory and what Ctrl-C discards.
    mp_context : {"fork", "spawn", "forkserver"}, optional
        Start method of local worker processes; default ``"fork"`` on Linux
        when the sweeping process runs one thread (the workers start in
        milliseconds), else ``"spawn"`` (safe with threads, the same on every
        OS, but each worker imports cranksynth anew).  A spawned
        worker needs a task (and model right-hand side) it can import or
        unpickle.
    catch : tuple of exception types
        Exceptions recorded as per-item failures; others stop the sweep.
    max_items : int, default MAX_ITEMS
        The largest sweep accepted (see :data:`MAX_ITEMS`).
    chunk : int, optional
        Designs per task call, 1 .. 10^4; default :func:`default_chunk`.  A
        resumed sweep uses the chunk size its log records.
    keep_workers : bool, default True
        Keep the local worker processes after a clean sweep for the next
        sweep of this process, which then starts at once (no fork, no
        copy-on-write faults; for spawned workers no new import).  They are
        reused while the worker count, the start method and the task
        registry are those they were started with; they are copies of this
        process as it was then, so a task that reads module state changed
        since needs ``keep_workers=False`` (or
        :func:`~cranksynth.analysis.sweep.close_workers` after the change).
        False: workers of their own for this sweep, stopped at its end.
    connect_timeout : float, default 10
        Seconds a Dask scheduler address (``executor="tcp://..."``) has to
        answer, in (0, 3600]; past it the sweep stops with a ParameterError
        named ``scheduler`` (also when something listens there but never
        answers).

    Local worker processes die with the process that started them: after
    Ctrl-C (or any error) the sweep stops them, and if the process is killed
    (even by SIGKILL) they exit at once (Linux: a parent-death signal;
    elsewhere within about a second).
    """

    workers: int | None = None
    max_pending: int | None = None
    mp_context: str | None = None
    catch: tuple = (ConvergenceError,)
    max_items: int = MAX_ITEMS
    chunk: int | None = None
    keep_workers: bool = True
    connect_timeout: float = SCHEDULER_TIMEOUT

    def __post_init__(self) -> None:
        t = check_positive("connect_timeout", self.connect_timeout)
        if t > 3600.0:
            raise ParameterError("connect_timeout", self.connect_timeout, "(0, 3600] seconds")
        object.__setattr__(self, "connect_timeout", t)
        if self.workers is not None:
            object.__setattr__(self, "workers", check_int("workers", self.workers, 1, max_workers()))
        if self.max_pending is not None:
            object.__setattr__(self, "max_pending", check_int("max_pending", self.max_pending, 1, 10**6))
        object.__setattr__(self, "max_items", check_int("max_items", self.max_items, 1))
        if self.chunk is not None:
            object.__setattr__(self, "chunk", check_int("chunk", self.chunk, 1, 10**4))
        if not isinstance(self.keep_workers, bool):
            raise ParameterError("keep_workers", self.keep_workers, "True or False")
        if self.mp_context is not None and (not isinstance(self.mp_context, str)
                                            or self.mp_context not in START_METHODS):
            raise ParameterError("mp_context", self.mp_context, "'fork', 'spawn' or 'forkserver'")
        catch = tuple(self.catch) if isinstance(self.catch, (tuple, list)) else (self.catch,)
        if not all(isinstance(c, type) and issubclass(c, BaseException) for c in catch):
            raise ParameterError("catch", self.catch, "a tuple of exception classes")
        object.__setattr__(self, "catch", catch)


# ------------------------------------------------------------------------- chunks


def plan_chunks(n: int, chunk: int, done: Iterable[int], chained: bool) -> list[tuple[list[int], list[int]]]:
    """The task calls of a sweep: (indices computed, indices recorded) per chunk.

    Chunk c holds the indices ``[c chunk, (c + 1) chunk)``; a chunk whose
    items are all in ``done`` is skipped.  For a chained task (warm starts) a
    partly recorded chunk is computed from its start up to its last missing
    item, so the warm-start chain and the numbers are those of an
    uninterrupted run; only the missing items are recorded.
    """
    done = set(done)
    out = []
    for start in range(0, n, chunk):
        idx = range(start, min(start + chunk, n))
        missing = [i for i in idx if i not in done]
        if not missing:
            continue
        out.append((list(range(start, missing[-1] + 1)) if chained else missing, missing))
    return out


def _worker_label() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def run_chunk(task: Task, indices: Sequence[int], designs: Sequence[Any],
              catch: tuple[type[BaseException], ...], keep: Sequence[int] | None = None) -> list[dict]:
    """Evaluate one chunk (in whichever process runs it); the records of ``keep``.

    Returns one record per kept index: ``{"index", "values" or "error",
    "elapsed_s", "worker"}`` (the sweep adds the design).
    """
    # a worker process's warnings would go to its own stderr (lost); recorded here, they
    # travel with the records, are kept in the log and are warned again by the sweep
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        outs = task.run(designs, catch)
    keep = set(indices if keep is None else keep)
    worker = _worker_label()
    recs = []
    for i, out in zip(indices, outs, strict=True):
        if i in keep:
            recs.append({"index": i, **out, "worker": worker})
    notes = warning_records(caught)
    if notes and recs:
        recs[0]["warnings"] = notes       # the chunk's, on its first record
    return recs


def warning_records(caught: Sequence[warnings.WarningMessage]) -> list[dict]:
    """Caught warnings as JSON records (category by its import path), each once."""
    out, seen = [], set()
    for w in caught:
        cat = w.category
        rec = {"category": f"{cat.__module__}.{cat.__qualname__}", "message": str(w.message),
               "filename": str(w.filename), "lineno": int(w.lineno or 0)}
        key = tuple(rec.values())
        if key not in seen:
            seen.add(key)
            out.append(rec)
    return out


def rewarn(rec: Mapping[str, Any]) -> None:
    """Warn again, in this process, a warning of :func:`warning_records` (the filters of
    this process decide whether it shows)."""
    path = str(rec.get("category", ""))
    module, _, name = path.rpartition(".")
    cat: Any = None
    with contextlib.suppress(Exception):
        cat = getattr(importlib.import_module(module), name)
    message = str(rec.get("message", ""))
    if not (isinstance(cat, type) and issubclass(cat, Warning)):
        cat, message = RuntimeWarning, f"{path}: {message}"   # a class this process cannot import
    warnings.warn_explicit(message, cat, str(rec.get("filename", "?")), int(rec.get("lineno", 0) or 0))


# ------------------------------------------------------------------- transport


#: Models of user systems unpickled in this (worker) process, by the sweep's token.
_MODELS: dict[str, Any] = {}


class Transport:
    """Pickles chunks for worker processes and Dask, each user model once per worker.

    A rod model pickles by reference (``rod(variant)``, cached).  A
    :class:`~cranksynth.models.ForcedODE` pickles as its definition, and
    unpickling builds a new model object, whose compiled functions the
    numerical layers would build again (they are cached per model object):
    here its systems travel as (token, values) and the model itself as bytes
    a worker unpickles only the first time it sees the token.
    """

    def __init__(self) -> None:
        self.token = uuid.uuid4().hex[:12]
        self.models: dict[int, tuple[str, bytes] | None] = {}
        self.task: tuple[Task, bytes] | None = None   # a sweep's one task and its pickle

    def close(self) -> None:
        """Forget this sweep's models (registered here for forked workers, which inherit them)."""
        for m in self.models.values():
            if m is not None:
                _MODELS.pop(m[0], None)

    def _model(self, model: Any) -> tuple[str, bytes] | None:
        key = id(model)
        if key not in self.models:
            try:
                by_reference = pickle.loads(pickle.dumps(model)) is model
            except Exception:  # noqa: BLE001 - not picklable by reference: by value below
                by_reference = False
            if by_reference:
                self.models[key] = None
            else:
                blob = _dumps(model, "designs", f"model {getattr(model, 'name', model)!r}")
                token = f"{self.token}-{len(self.models)}"
                self.models[key] = (token, blob)
                # a worker forked after this inherits the model object itself, with
                # whatever this process has compiled for it
                _MODELS[token] = model
        return self.models[key]

    def pack(self, task: Task, indices: Sequence[int], designs: Sequence[Any], catch: tuple,
             keep: Sequence[int], encode: bool = True) -> bytes:
        """One chunk as bytes for :func:`run_packed`; ``encode``: the worker also
        returns the records' log lines (the sweep keeps a log)."""
        items, models = [], {}
        for d in designs:
            m = self._model(d.model) if isinstance(d, Configured) else None
            if m is None:
                items.append(d)
            else:
                models[m[0]] = m[1]
                items.append((m[0], d.values))
        # the task (perhaps a user's function: cloudpickle) is pickled once per sweep and
        # unpickled once per worker; the chunk itself takes the standard pickler, which
        # is several times faster for the designs and leaves the cores to the workers
        if self.task is None or self.task[0] is not task:
            self.task = (task, _dumps(task, "task", task.name))
        payload = (self.task[1], list(indices), items, models, catch, list(keep), bool(encode))
        try:
            return pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL)
        except (pickle.PicklingError, TypeError, AttributeError):
            # a design only cloudpickle can carry (defined in a script): the same payload by value
            return _dumps(payload, "designs", "the designs of a chunk")


#: Tasks unpickled in this (worker) process, by their pickled bytes (the last few sweeps').
_TASKS: dict[bytes, Task] = {}


def _task(blob: bytes) -> Task:
    task = _TASKS.get(blob)
    if task is None:
        if len(_TASKS) >= 8:
            _TASKS.clear()
        task = _TASKS[blob] = pickle.loads(blob)
    return task


def _dumps(obj: Any, name: str, what: str) -> bytes:
    try:
        return cloudpickle.dumps(obj)
    except Exception as exc:  # noqa: BLE001 - any pickling failure means the same to the user
        raise ParameterError(name, what, "something worker processes can receive (a module-level task "
                             "function, a model whose rhs pickles; or run with executor='serial')",
                             f"pickling failed: {type(exc).__name__}: {exc}") from None


def run_packed(blob: bytes) -> tuple[list[dict], bytes | None]:
    """The worker side of :class:`Transport`: unpack a chunk and run it.

    Returns its records and, for a sweep that keeps a log, their log lines:
    JSON-encoding the floats is the largest share of the sweeping process's own
    work, done here in parallel.  Without a log there is nothing to encode (nor
    to send back twice).
    """
    task_blob, indices, items, models, catch, keep, encode = pickle.loads(blob)
    task = _task(task_blob)
    designs = []
    for it in items:
        if isinstance(it, tuple):
            token, values = it
            model = _MODELS.get(token)
            if model is None:
                if len(_MODELS) >= 16:     # a kept worker serves many sweeps: the last few's models
                    _MODELS.clear()
                model = _MODELS[token] = pickle.loads(models[token])
            designs.append(Configured(model, values))
        else:
            designs.append(it)
    recs = run_chunk(task, indices, designs, catch, keep)
    if not encode:
        return recs, None
    at = dict(zip(indices, designs, strict=True))
    return recs, encode_records([_logged(r, system_record(at[r["index"]])) for r in recs])


def _logged(rec: dict, form: dict) -> dict:
    """A finished item as the log and the sweep's records hold it."""
    return {"index": rec["index"], "design": form, **{k: v for k, v in rec.items() if k != "index"}}


# --------------------------------------------------------------------------- sweep


def _designs(designs: Any, max_items: int = MAX_ITEMS, workers: int | None = None) -> list:
    if isinstance(designs, (Mapping, str)) or hasattr(designs, "vector") or not isinstance(designs, Iterable):
        raise ParameterError("designs", designs, "a sequence of configured systems (Design, "
                             "model.at(...)) or dicts of Design fields")
    if hasattr(designs, "__len__"):
        check_sweep_size(len(designs), max_items, "designs", f"{len(designs)} designs", workers)
    out = [as_system(d, f"designs[{k}]") for k, d in enumerate(designs)]
    if not out:
        raise ParameterError("designs", [], "a non-empty sequence")
    return out


def sweep(designs: Sequence[Any], task: Any, executor: Any = None, out: str | os.PathLike | None = None,
          progress: bool = True, workers: int | None = None,
          options: SweepOptions | None = None) -> SweepResult:
    """Evaluate a task on many designs, in parallel, streaming results to ``out``.

    Parameters
    ----------
    designs : sequence of configured systems or dicts
        The items: rod :class:`~cranksynth.Design` s, ``model.at(...)`` of any
        model, or dicts of Design fields.  See :func:`grid_designs` and
        :func:`tolerance_designs`.
    task : str, (str, dict), Task or callable
        A registered task name (:data:`TASKS`), with parameters as
        ``("orbit", {"omega": 1.5})`` or ``Task(name, params)``, or a
        picklable callable ``task(design) -> dict of float`` (a module-level
        function, an instance of a module-level class, a ``functools.partial``
        of either; with cloudpickle, which dask brings, also a function
        defined in a script).
    executor : None, "local", "serial", concurrent.futures.Executor, distributed.Client or str
        Where to run: local processes (default), this process, an executor
        you manage, a Dask client you manage, or a Dask scheduler address
        (a client is opened and closed here).
    out : path, optional
        JSON-lines log (``.jsonl``).  Finished items are appended as they
        complete; if the file exists, its items are reused, not recomputed (it
        must come from the same task and designs).
    progress : bool, default True
        Show progress on stderr (a rich bar on a terminal, plain lines otherwise).
    workers : int, optional
        Shorthand for ``options=SweepOptions(workers=...)``.
    options : SweepOptions, optional

    Returns
    -------
    SweepResult
        In the order of ``designs``, whether computed now or read from ``out``.

    Raises
    ------
    ParameterError
        Bad designs, task, executor or options; ``out`` belonging to another
        sweep (task, or a design at some index, differs) or not a sweep log;
        a task or model that cannot be sent to worker processes; an
        unreachable scheduler.
    Exception
        Whatever a task raises other than ``options.catch`` (finished items
        stay in ``out``).

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth.analysis.sweep import sweep
    >>> ds = [cs.Design(S=s, xi=0.01, mu2=0.02) for s in (0.0, 0.5)]
    >>> res = sweep(ds, ("orbit", {"omega": 1.5}), executor="serial", progress=False)
    >>> bool(res.ok.all()), len(res.values)
    (True, 2)
    """
    if options is not None and not isinstance(options, SweepOptions):
        raise ParameterError("options", options, "a SweepOptions or None")
    opts = options or SweepOptions()
    if workers is not None:
        opts = dataclasses.replace(opts, workers=workers)
    if not isinstance(progress, bool):
        raise ParameterError("progress", progress, "True or False")
    designs = _designs(designs, opts.max_items, opts.workers)
    task = resolve_task(task)
    forms = [system_record(d) for d in designs]
    started, t0 = now(), time.perf_counter()
    chunk = opts.chunk or default_chunk(len(designs))
    log = SweepLog(Path(out), task.identity, task.name, forms, chunk) if out is not None else None
    try:
        if log is not None:
            if opts.chunk is not None and log.chunk != opts.chunk and log.done:
                raise ParameterError("chunk", opts.chunk, f"the chunk size of {out}: {log.chunk}",
                                     "a resumed sweep computes its chunks as the log's first run did")
            chunk = log.chunk
        records: dict[int, dict] = dict(log.done) if log else {}
        resumed = len(records)
        plan = plan_chunks(len(designs), chunk, records, task.chained)
        state = _Run(task, designs, forms, opts, records, log)
        kind, nworkers, method = state.execute(executor, plan, progress, resumed)
    finally:
        if log is not None:
            log.close()
    return _result(designs, records, task, {
        "executor": kind if plan else "none (all items resumed)", "workers": nworkers,
        "start_method": method, "workers_kept": state.backend is not None and state.backend.reused,
        "chunk": chunk, "out": None if out is None else str(out),
        "n": len(designs), "resumed": resumed, "computed": len(designs) - resumed, "started": started,
        "finished": now(), "wall_time_s": time.perf_counter() - t0})


class _Run:
    """One execution of a sweep's plan: the records, the log, the progress."""

    def __init__(self, task: Task, designs: list, forms: list[dict], opts: SweepOptions,
                 records: dict, log: SweepLog | None) -> None:
        self.task, self.designs, self.forms, self.opts = task, designs, forms, opts
        self.records, self.log = records, log
        self.backend: Backend | None = None

    def finish(self, recs: list[dict], bar: Any, encoded: bytes | None = None) -> None:
        full = []
        for r in recs:
            for w in r.get("warnings", ()):
                rewarn(w)
            rec = _logged(r, self.forms[r["index"]])
            self.records[rec["index"]] = rec
            full.append(rec)
        if self.log is not None:
            self.log.append(full, encoded)
        bar.advance(len(full), failed=sum("error" in r for r in full))

    def execute(self, executor: Any, plan: list, progress: bool, resumed: int) -> tuple[str, int, str | None]:
        task, opts = self.task, self.opts
        serial = executor == "serial"
        transport = Transport()
        payloads = None
        if plan and not serial:
            # a task or model that cannot travel is bad input, found before any worker starts
            first = plan[0]
            payloads = {0: transport.pack(task, first[0], [self.designs[i] for i in first[0]],
                                          opts.catch, first[1], self.log is not None)}

        def start(bar: Any) -> None:
            if plan and not serial:
                bar.note("starting workers")
                fd = self.log.fd if self.log is not None else None
                self.backend = Backend(executor, opts.workers, opts.mp_context, close_fd=fd,
                                       keep=opts.keep_workers, state=registry_state(),
                                       connect_timeout=opts.connect_timeout)
                n = self.backend.workers
                bar.note(f"on {n} {'worker' if n == 1 else 'workers'}"
                         + (" (kept from the last sweep)" if self.backend.reused else ""))

        clean = interrupted = False
        try:
            with _progress(progress, len(self.designs), resumed, task.name, before=start) as bar:
                if serial:
                    for idx, keep in plan:
                        self.finish(run_chunk(task, idx, [self.designs[i] for i in idx], opts.catch, keep),
                                    bar)
                elif plan:
                    try:
                        self._drive(plan, transport, payloads, bar)
                    except BrokenProcessPool:
                        if not self.backend.reused:
                            raise
                        # a kept worker died while idle (the OOM killer, a signal): the
                        # kernel may still be tearing it down when the health check runs,
                        # so the first use is the check that tells.  The workers were
                        # never the caller's request: the chunks not yet recorded run
                        # on new ones, and the provenance says none was kept.
                        self.backend.close(kill=True)
                        self.backend = None
                        start(bar)
                        rest = [c for c in plan if c[0][0] not in self.records]
                        self._drive(rest, transport, {}, bar)
            clean = True
        except KeyboardInterrupt:
            interrupted = True
            raise
        finally:
            if self.backend is not None:
                self.backend.close(wait=clean, kill=interrupted)
            transport.close()
        if serial or not plan:
            return "serial", 1, None
        b = self.backend
        return b.kind, b.workers, b.start_method

    def _drive(self, plan: list, transport: Transport, payloads: dict, bar: Any) -> None:
        backend = self.backend
        limit = self.opts.max_pending or 2 * max(1, backend.workers)
        todo = iter(enumerate(plan))
        pending: set = set()

        def refill() -> None:
            while len(pending) < limit:
                nxt = next(todo, None)
                if nxt is None:
                    return
                c, (idx, keep) = nxt
                blob = payloads.pop(c, None) or transport.pack(
                    self.task, idx, [self.designs[i] for i in idx], self.opts.catch, keep,
                    self.log is not None)
                pending.add(backend.submit(run_packed, blob, str(idx[0])))

        try:
            refill()
            while pending:
                fut = backend.next_done()
                if fut not in pending:
                    continue
                pending.discard(fut)
                recs, encoded = backend.result(fut)     # re-raises a task's unrecorded exception
                self.finish(recs, bar, encoded)
                refill()
        except BaseException:
            backend.cancel(pending)
            raise


def _result(designs: Sequence[Any], records: dict, task: Task, prov: dict) -> SweepResult:
    values, failures = [], []
    for i, d in enumerate(designs):
        rec = records[i]
        if "error" in rec:
            values.append(None)
            failures.append(SweepFailure(i, d, rec["error"]["type"], rec["error"]["message"]))
        else:
            values.append({k: float(v) for k, v in rec["values"].items()})
    prov = {"task": task.identity, **prov, "failed": len(failures), "versions": versions(),
            "host": socket.gethostname()}
    return SweepResult(tuple(designs), tuple(values), tuple(failures), prov)
