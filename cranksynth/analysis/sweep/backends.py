"""Where a sweep's chunks run: local worker processes, an executor, or Dask.

Local workers are started by the first sweep that needs them, before its
progress bar: on Linux they are forked from the sweeping process when it runs
a single thread (they start in milliseconds with the model's compiled
functions already loaded), otherwise spawned (a fresh interpreter that
imports cranksynth).  A sweep that ends cleanly leaves them
running for the next sweep of the same process (like joblib's reusable
executor), which then starts at once; :func:`close_workers` stops them, and
so does the interpreter's exit.  They die with the process that started them:
Ctrl-C stops them at once (they are not kept after it, nor after any error),
and if that process is killed (even by SIGKILL) the kernel kills them (Linux
``PR_SET_PDEATHSIG``), with a watchdog thread as the second line of defence.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import multiprocessing.connection
import os
import queue
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterable
from typing import Any

from cranksynth.errors import ExecutionError, ParameterError

__all__ = ["Backend", "START_METHODS", "close_workers", "dask_client", "default_start_method",
           "is_dask_client", "kept_workers", "worker_init", "worker_ready"]

#: Start methods of local worker processes a sweep accepts.
START_METHODS = ("fork", "spawn", "forkserver")

#: Seconds a sweep waits for a Dask scheduler to answer before it says the address is
#: unreachable (``SweepOptions.connect_timeout``, ``--connect-timeout``).
SCHEDULER_TIMEOUT = 10.0


def default_start_method() -> str:
    """``"fork"`` on Linux when this process runs one (Python) thread, else ``"spawn"``.

    Forking a process with other threads can deadlock the child (a lock held
    by a thread that does not exist there); with one thread it is safe, and
    the workers start at once with the model's compiled functions already
    loaded, instead of importing cranksynth anew.
    """
    if sys.platform.startswith("linux") and threading.active_count() == 1:
        return "fork"
    return "spawn"


class _Kept:
    """The local pool a clean sweep left running, with the process that made it."""

    pool: cf.ProcessPoolExecutor | None = None
    key: tuple | None = None               # (workers, start method, state at the fork)
    pid: int | None = None                 # a forked child must not use its parent's pool


def _healthy(pool: cf.ProcessPoolExecutor, n: int) -> bool:
    # concurrent.futures has no public health check; its flags and process table are
    # what its own submit() consults
    if getattr(pool, "_broken", False) or getattr(pool, "_shutdown_thread", False):
        return False
    procs = list((getattr(pool, "_processes", None) or {}).values())
    if len(procs) != n:
        return False
    # a dead worker's sentinel (a pipe only the worker held open) is readable at once;
    # Process.is_alive() is not to be trusted here: the pool's own thread may be reaping
    # that worker at the same moment, and then is_alive()'s waitpid fails and says "alive"
    try:
        return not multiprocessing.connection.wait([p.sentinel for p in procs], timeout=0)
    except (OSError, ValueError):          # a sentinel already closed: the pool is going
        return False


def _take_kept(n: int, method: str | None, state: Any) -> tuple[cf.ProcessPoolExecutor, str] | None:
    """The kept pool if it has ``n`` live workers, start ``method`` (when given) and the
    caller's ``state``; it is then the caller's until :meth:`Backend.close` keeps it
    again.  Any other kept pool is stopped (and its threads joined, so that the thread
    count tells again whether forking is safe): a process holds at most one idle pool."""
    pool, key = _Kept.pool, _Kept.key
    _Kept.pool = _Kept.key = None
    if pool is None:
        return None
    if (_Kept.pid == os.getpid() and key[0] == n and (method is None or key[1] == method)
            and key[2] == state and _healthy(pool, n)):
        return pool, key[1]
    if _Kept.pid == os.getpid():
        _stop(pool)
    return None


def _stop(pool: cf.ProcessPoolExecutor) -> None:
    for proc in list(getattr(pool, "_processes", {}).values()):
        with contextlib.suppress(Exception):
            proc.kill()
    with contextlib.suppress(Exception):
        pool.shutdown(wait=True, cancel_futures=True)


def kept_workers() -> list[int]:
    """Process ids of the local workers kept for the next sweep of this process ([] if none)."""
    if _Kept.pool is None or _Kept.pid != os.getpid():
        return []
    return sorted(p.pid for p in getattr(_Kept.pool, "_processes", {}).values())


def close_workers() -> None:
    """Stop the local worker processes kept for the next sweep (if any).

    A sweep that ended cleanly leaves its local workers idle for the next one
    (they hold a copy of this process's memory, and no CPU); the interpreter's
    exit stops them too.
    """
    pool = _Kept.pool
    _Kept.pool = _Kept.key = None
    if pool is not None and _Kept.pid == os.getpid():
        _stop(pool)


def worker_init(parent_pid: int | None, close_fd: int | None = None) -> None:
    """Initializer of local worker processes: they die with the sweep that started them.

    Ctrl-C (SIGINT reaches the whole process group) is left to the parent,
    which stops the workers and keeps the log consistent; a worker that
    handled it too would print a traceback of its own.  If the parent dies
    without stopping them (kill -9, a crash), Linux's parent-death signal
    (prctl PR_SET_PDEATHSIG) kills each worker at once; elsewhere, and
    against a parent that died before this ran, a watchdog thread polls the
    parent pid.  A forked worker closes its copy of the sweep log
    (``close_fd``): only the sweep writes it.
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if close_fd is not None:
        with contextlib.suppress(OSError):
            os.close(close_fd)
    if sys.platform.startswith("linux"):
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            PR_SET_PDEATHSIG = 1
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    ppid = os.getppid()
    if parent_pid is not None and ppid != parent_pid:
        os._exit(1)                    # the parent is already gone (we were re-parented)

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != ppid:
                os._exit(1)

    threading.Thread(target=watch, name="cranksynth-parent-watchdog", daemon=True).start()


def worker_ready() -> int:
    """A no-op run once per worker at the start (it makes the pool start its processes)."""
    return os.getpid()


def is_dask_client(obj: Any) -> bool:
    mod = sys.modules.get("distributed")
    return mod is not None and isinstance(obj, mod.Client)


def dask_client(address: str, timeout: float = SCHEDULER_TIMEOUT) -> Any:
    """A Dask client of the scheduler at ``address``.

    The connection is made in a thread of its own and given up after
    ``timeout`` seconds: distributed's own timeout covers the TCP connect, not
    the handshake, so a port where something listens but never answers would
    hold ``distributed.Client`` for ever.

    Raises
    ------
    ParameterError
        Named ``scheduler``: dask is not installed, or no scheduler answers at
        ``address`` within ``timeout`` seconds.
    """
    try:
        import distributed
    except ImportError:
        raise ParameterError("scheduler", address, "a scheduler address with dask installed",
                             "pip install 'cranksynth[dask]'") from None
    box: dict = {}
    lock = threading.Lock()

    def connect() -> None:
        try:
            client = distributed.Client(address, timeout=f"{timeout:g}s")
        except BaseException as exc:  # noqa: BLE001 - handed to the caller below
            box["error"] = exc
            return
        with lock:
            if box.get("abandoned"):      # the caller gave up: nobody will close it
                with contextlib.suppress(Exception):
                    client.close()
                return
            box["client"] = client

    t = threading.Thread(target=connect, name="cranksynth-dask-connect", daemon=True)
    t.start()
    t.join(timeout + 1.0)       # the client's own timeout first, when it covers the failure
    with lock:
        if "client" not in box and "error" not in box:
            box["abandoned"] = True
            raise ParameterError("scheduler", address, "the address of a running dask scheduler",
                                 f"something listens there but did not answer as a dask scheduler "
                                 f"within {timeout:g} s")
    if "client" in box:
        return box["client"]
    exc = box["error"]
    if isinstance(exc, (OSError, TimeoutError)):
        raise ParameterError("scheduler", address, "the address of a running dask scheduler",
                             f"none answered within {timeout:g} s: {exc or type(exc).__name__}") from None
    if isinstance(exc, Exception):  # something answered, but not as a dask scheduler
        raise ParameterError("scheduler", address, "the address of a running dask scheduler",
                             f"connecting failed: {type(exc).__name__}: {exc}") from None
    raise exc


class Backend:
    """Submit chunks and hand back finished futures, for concurrent.futures or Dask alike.

    Parameters
    ----------
    executor : None, "local", a concurrent.futures.Executor, a distributed.Client or an address
    workers : int or None
        Local processes (default ``min(2, cpus)``).
    mp_context : str or None
        Their start method (None: :func:`default_start_method`).
    close_fd : int, optional
        A descriptor forked workers close (the sweep log).
    keep : bool
        Local workers: take those an earlier sweep kept (if they match), and
        keep them after a clean sweep; False starts new ones and stops them.
    state : hashable
        What the workers must have been forked with to be reused (the task
        registry's :func:`~cranksynth.analysis.sweep.tasks.registry_state`).
    connect_timeout : float
        Seconds a scheduler address has to answer (see :func:`dask_client`).
    """

    def __init__(self, executor: Any, workers: int | None, mp_context: str | None,
                 close_fd: int | None = None, keep: bool = True, state: Any = None,
                 connect_timeout: float = SCHEDULER_TIMEOUT) -> None:
        self.owned = None          # an executor/client we created and must close
        self.client = None
        self.pool = None
        self.kind = ""
        self.start_method = None
        self.reused = False        # local workers kept from an earlier sweep of this process
        self.keep, self.state = False, None
        self.done: queue.Queue = queue.Queue()
        if isinstance(executor, str) and executor not in ("local", "serial"):
            if ":" not in executor:
                raise ParameterError("executor", executor, "'local', 'serial', a dask "
                                     "distributed.Client or a scheduler address like tcp://host:8786")
            self.client = self.owned = dask_client(executor, connect_timeout)
            self.kind = f"dask:{executor}"
        elif is_dask_client(executor):
            self.client = executor
            self.kind = f"dask:{getattr(executor.scheduler, 'address', '?')}"
        elif executor is None or executor == "local":
            n = workers if workers is not None else min(2, os.cpu_count() or 1)
            self.keep, self.state = keep, state
            if keep:
                kept = _take_kept(n, mp_context, state)
            else:
                close_workers()        # its threads would make forking unsafe
                kept = None
            if kept is not None:
                self.pool, method = kept
                self.reused = True
            else:
                # the kept pool's own threads are not the caller's: with no pool kept,
                # the thread count says whether forking is safe
                method = mp_context or default_start_method()
                self.pool = self._start(n, method, close_fd)
            self.owned = self.pool
            self.workers = n
            self.start_method = method
            self.kind = f"local processes ({method})"
        elif isinstance(executor, cf.Executor):
            self.pool = executor
            self.kind = type(executor).__name__
        else:
            raise ParameterError("executor", executor, "None, 'local', 'serial', a "
                                 "concurrent.futures.Executor, a dask distributed.Client "
                                 "or a scheduler address")
        if self.client is not None:
            self.workers = sum(self.client.nthreads().values()) or 1
        elif not hasattr(self, "workers"):
            self.workers = getattr(executor, "_max_workers", None) or 1
        self.token = uuid.uuid4().hex[:12]

    @staticmethod
    def _start(n: int, method: str, close_fd: int | None) -> cf.ProcessPoolExecutor:
        ctx = multiprocessing.get_context(method)
        # a forkserver's workers are its children, not ours: only spawn/fork children
        # can check that their parent is this process
        parent = None if method == "forkserver" else os.getpid()
        pool = cf.ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=worker_init,
                                      initargs=(parent, close_fd if method == "fork" else None))
        # start them now (a forked pool starts all at its first submit), before any
        # thread of the sweep (the progress bar's) exists
        for _ in range(n):
            pool.submit(worker_ready)
        return pool

    def submit(self, fn: Callable, arg: Any, key: str) -> Any:
        """Run ``fn(arg)``; ``key`` names the task on Dask.

        Raises
        ------
        ExecutionError
            The Dask scheduler is gone.
        """
        if self.client is not None:
            try:
                fut = self.client.submit(fn, arg, key=f"cranksynth-sweep-{self.token}-{key}", pure=False)
            except Exception as exc:  # noqa: BLE001 - submitting runs nothing of the task's
                raise self._lost(exc) from None
        else:
            fut = self.pool.submit(fn, arg)
        fut.add_done_callback(self.done.put)
        return fut

    def result(self, fut: Any) -> Any:
        """The value of a finished future; a task's own exception is raised as it is.

        Raises
        ------
        ExecutionError
            On Dask, the future did not end in the task (its status is not
            ``finished`` or ``error``: the scheduler or the connection to it
            was lost, and the future was cancelled).
        """
        if self.client is None:
            return fut.result()
        status = getattr(fut, "status", "")
        if status == "error":
            return fut.result()           # raises the task's exception
        if status == "finished":
            try:
                return fut.result()       # fetched from a worker: the connection may be gone
            except (KeyboardInterrupt, SystemExit):
                raise
            except BaseException as exc:  # noqa: BLE001 - distributed's cancellation is asyncio's
                raise self._lost(exc) from None
        raise self._lost(f"a chunk's future ended {status or 'without a status'}")

    def _lost(self, what: BaseException | str) -> ExecutionError:
        if isinstance(what, BaseException):
            what = f"{type(what).__name__}: {what}"
        what = " ".join(str(what).split())[:200]
        return ExecutionError(f"the Dask scheduler {self.kind.removeprefix('dask:')} was lost during "
                              f"the sweep ({what})")

    def next_done(self) -> Any:
        while True:  # short timeouts keep Ctrl-C responsive
            with contextlib.suppress(queue.Empty):
                return self.done.get(timeout=0.2)

    def cancel(self, futures: Iterable[Any]) -> None:
        for f in futures:
            with contextlib.suppress(Exception):
                f.cancel()

    def close(self, wait: bool = True, kill: bool = False) -> None:
        """Close an executor we created.  After a clean sweep (``wait`` and not
        ``kill``) local workers are kept for the next sweep of this process;
        after an error they are shut down without waiting for items still
        running, and ``kill`` (after Ctrl-C) stops them at once: an item still
        running would otherwise hold up the exit."""
        if self.owned is None:
            return
        owned, self.owned = self.owned, None
        if self.client is not None:
            with contextlib.suppress(Exception):
                owned.close()
            return
        if kill:
            # ProcessPoolExecutor has no public way to stop running items (3.14's
            # terminate_workers); its process table is the documented-by-use way
            _stop(owned)
            return
        if wait and self.keep and _healthy(owned, self.workers):
            close_workers()            # (none is kept while a sweep holds its pool)
            _Kept.pool, _Kept.pid = owned, os.getpid()
            _Kept.key = (self.workers, self.start_method, self.state)
            return
        owned.shutdown(wait=wait, cancel_futures=True)
