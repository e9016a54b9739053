"""Compile CasADi Functions to native code, cached on disk, in the background.

CasADi's SX virtual machine interprets the collocation interval function
instruction by instruction; the same graph compiled by a C compiler runs an
order of magnitude faster (docs/exact.md section 5 measures it for the exact
rod), and it is the inner loop of every Newton step.  The C code is generated
once per graph and compiled into a shared library kept under
``$CRANKSYNTH_CACHE`` (default ``~/.cache/cranksynth``), keyed by a hash of the
serialized graph and the CasADi version, so later processes load it in
milliseconds.

A first run (an empty cache) does not compile its kernels one after the other
when the numerics first ask for each: :func:`start` queues a kernel as soon as
its graph is known (a study starts every kernel its sections will use before
the first section runs), and worker threads (``$CRANKSYNTH_COMPILE_JOBS``,
default 2) run the compilers, which are subprocesses, in parallel with each
other and with the numerics: one takes the largest queued build first, the others
the oldest.  :func:`compiled` returns the library when it is ready; a kernel still
queued is compiled at once in the asking thread rather than behind the others.

Concurrency and failure:

* each build runs in its own temporary directory in the cache and the finished
  library is renamed into place (atomic): processes compiling the same kernel
  at once each produce a whole library, and the last rename leaves one;
* a compile that fails or takes longer than ``$CRANKSYNTH_COMPILE_TIMEOUT``
  seconds (default 300) falls back to the virtual machine with a warning, once
  per process (the results are identical; only speed differs); a compiler that
  times out is killed with its whole process group (``cc`` runs ``cc1`` and
  ``as`` as children), as are compilers still running when the process exits.

A model whose graphs are large to build (the exact rod: its stage blocks' AD and
common-subexpression elimination cost far more than loading their library, and the
graph's hash needs them done; docs/numerics.md section 1 measures both) names what its
graphs depend on (``Model.kernel_key``), and :func:`compiled_keyed` finds the library of
a kernel from that key and a digest of the package's source and of CasADi's and numpy's
versions, without building the graph; a key not seen before (or any change to the
package's code) builds the graph and goes through :func:`compiled` as any other.

Set ``CRANKSYNTH_JIT=0`` to use the virtual machine throughout.
"""

from __future__ import annotations

import atexit
import hashlib
import os
import re
import shutil
import signal
import subprocess
import tempfile
import threading
import warnings
from collections.abc import Callable
from concurrent.futures import Future
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np

from cranksynth.errors import ParameterError

_warned = False

#: Generated C code above this size (bytes) is compiled at -O1, below it at -O2.
#: For the large graphs (the distributed rod's stage parts, 206-268 kB, the
#: two-mode Galerkin rod's condensed interval function, 508 kB) -O1 runs about as
#: fast as -O2 and compiles in a fraction of its time; for smaller ones -O2's
#: faster code pays (docs/distributed.md section 8.3 gives the measurements;
#: ``python bench/compile_flags.py`` prints them).
O1_ABOVE = 150_000

#: Optimization levels a caller may ask for (:func:`compiled`, :func:`start`).
LEVELS = ("-O0", "-O1", "-O2")

#: Default seconds a compile may take before it is killed.
TIMEOUT = 300.0


def _flags(csize: int, level: str | None = None) -> list[str]:
    if level is None:
        level = "-O1" if csize > O1_ABOVE else "-O2"
    return [level, "-fPIC", "-shared"]


def _check_level(level: str | None) -> str | None:
    if level is not None and level not in LEVELS:
        raise ParameterError("level", level, f"None or one of {', '.join(LEVELS)}")
    return level


def cache_dir() -> Path:
    base = os.environ.get("CRANKSYNTH_CACHE") or os.path.join(
        os.path.expanduser("~"), ".cache", "cranksynth")
    return Path(base)


def _compiler() -> str | None:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    return cc


def _env_number(name: str, default: float, lo: float, hi: float, integer: bool) -> float:
    text = os.environ.get(name)
    if not text:
        return default
    try:
        value = int(text) if integer else float(text)
    except ValueError:
        value = None
    if value is None or not lo <= value <= hi:
        raise ParameterError(name, text, f"{'an integer' if integer else 'a number'} in [{lo:g}, {hi:g}]")
    return value


def compile_timeout() -> float:
    """Seconds a compile may take (``$CRANKSYNTH_COMPILE_TIMEOUT``, 0.01..86400, default 300)."""
    return _env_number("CRANKSYNTH_COMPILE_TIMEOUT", TIMEOUT, 0.01, 86400.0, integer=False)


def compile_jobs() -> int:
    """Background compiler threads (``$CRANKSYNTH_COMPILE_JOBS``, 1..64, default 2)."""
    return int(_env_number("CRANKSYNTH_COMPILE_JOBS", 2, 1, 64, integer=True))


def c_name(text: str) -> str:
    """``text`` as part of a C identifier (the names of the compiled functions): every
    character that is not a word character becomes an underscore."""
    return re.sub(r"\W", "_", text)


def library_path(f: ca.Function) -> Path:
    """Where the compiled library of ``f`` is cached."""
    # the optimization level is not part of the key: a library built at -O0, -O1 or -O2
    # (no fast-math at any) computes the same function, so any serves
    key = hashlib.sha256((ca.__version__ + f.serialize()).encode()).hexdigest()[:20]
    return cache_dir() / f"{f.name()}_{key}.so"


class _Job:
    """One library to build: the generated C file in its own temporary directory."""

    def __init__(self, cc: str, cfile: Path, lib: Path, timeout: float, level: str | None = None) -> None:
        self.cc, self.cfile, self.lib, self.timeout, self.level = cc, cfile, lib, timeout, level
        self.tmp = cfile.parent
        self.size = cfile.stat().st_size
        self.future: Future = Future()
        self._claimed = False

    def claim(self) -> bool:
        """Whether the calling thread is the one to run the job (the first to ask)."""
        with _lock:
            if self._claimed:
                return False
            self._claimed = True
            if self in _pending:
                _pending.remove(self)
            return True

    def run(self) -> None:
        error = None
        try:
            out = self.cfile.with_suffix(".so")
            cmd = [self.cc, *_flags(self.size, self.level), str(self.cfile), "-o", str(out), "-lm"]
            _run_compiler(cmd, self.timeout)
            os.replace(out, self.lib)   # atomic: concurrent processes never see half a file
        except (OSError, subprocess.SubprocessError) as exc:
            error = exc
        except BaseException as exc:
            # an interrupt: a later compiled() of this graph builds it afresh rather than
            # waiting for ever (or re-raising the interrupt)
            _discard(self.tmp)
            with _lock:
                if _jobs.get(self.lib) is self:
                    del _jobs[self.lib]
            self.future.set_exception(exc)
            raise
        finally:
            # before the waiters wake: when compiled() returns, the build directory is gone
            _discard(self.tmp)
        if error is None:
            self.future.set_result(self.lib)
        else:
            self.future.set_exception(error)


_lock = threading.Lock()
_jobs: dict[Path, _Job] = {}
#: Queued builds, in the order they were started (the order the numerics will need
#: them, as far as the starter knows).  Worker 1 takes the largest generated C first,
#: the others the oldest: the longest build starts at once, while the rest follow in
#: order of need (and the numerics build a kernel they need now in their own thread).
_pending: list[_Job] = []
_ready = threading.Condition(_lock)
_workers: list[threading.Thread] = []
_running: set[subprocess.Popen] = set()
_tempdirs: set[Path] = set()


def _discard(tmp: Path) -> None:
    shutil.rmtree(tmp, ignore_errors=True)
    with _lock:
        _tempdirs.discard(tmp)


def _kill_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def _run_compiler(cmd: list[str], timeout: float) -> None:
    """Run the compiler in a process group of its own, killed whole on a timeout."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    with _lock:
        _running.add(proc)
    try:
        try:
            out, err = proc.communicate(timeout=timeout)
        except BaseException:
            # the driver's children (cc1, as) would outlive a kill of the driver alone
            _kill_group(proc)
            proc.communicate()
            raise
    finally:
        with _lock:
            _running.discard(proc)
    if proc.returncode != 0:
        raise subprocess.CalledProcessError(proc.returncode, cmd, out, err)


def _worker(index: int) -> None:
    while True:
        with _ready:
            while not _pending:
                _ready.wait()
            job = max(_pending, key=lambda j: j.size) if index == 1 else _pending[0]
            _pending.remove(job)
            job._claimed = True
        job.run()


def _ensure_workers() -> None:
    with _lock:
        while len(_workers) < compile_jobs():
            t = threading.Thread(target=_worker, args=(len(_workers),), name=f"cranksynth-cc-{len(_workers)}",
                                 daemon=True)
            t.start()
            _workers.append(t)


@atexit.register
def _shutdown() -> None:
    # daemon workers stop with the interpreter; their compilers and temporary
    # directories must not outlive it
    with _lock:
        procs, dirs = list(_running), list(_tempdirs)
    for proc in procs:
        _kill_group(proc)
    for d in dirs:
        shutil.rmtree(d, ignore_errors=True)


def _failed(exc: BaseException) -> _Job:
    """A job that has already failed (nothing to run, no directory of its own)."""
    job = _Job.__new__(_Job)
    job.tmp = None
    job._claimed = True
    job.future = Future()
    job.future.set_exception(exc)
    return job


def _job(f: ca.Function, level: str | None = None) -> _Job | Path | None:
    """The build job of ``f`` (queued now if new), its cached library, or None (no JIT)."""
    _check_level(level)
    if os.environ.get("CRANKSYNTH_JIT", "1") == "0":
        return None
    cc = _compiler()
    if cc is None:
        return None
    # read (and checked) whether or not this kernel needs a build, so a bad setting is
    # reported at the first kernel rather than at the first cache miss
    timeout = compile_timeout()
    compile_jobs()
    lib = library_path(f)
    with _lock:
        job = _jobs.get(lib)
        if job is not None and job.future.done() and job.future.exception() is None and not lib.exists():
            del _jobs[lib]          # built, then removed from the cache (by hand): build again
            job = None
    if job is not None:
        return job
    if lib.exists():
        return lib
    name = f.name()
    tmp = None
    try:
        lib.parent.mkdir(parents=True, exist_ok=True)
        # the C code is generated here, in the calling thread (CasADi's code generator
        # is not documented as thread-safe); only the compiler runs in the background
        tmp = Path(tempfile.mkdtemp(prefix=f".build-{name}-", dir=lib.parent))
        with _lock:
            _tempdirs.add(tmp)
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        cg.add(f)
        cg.generate(str(tmp) + os.sep)
        job = _Job(cc, tmp / f"{name}.c", lib, timeout, level)
    except (OSError, RuntimeError) as exc:
        if tmp is not None:
            _discard(tmp)
        job = _failed(exc)
    with _lock:
        known = _jobs.setdefault(lib, job)
    if known is not job:            # another thread queued it meanwhile
        if job.tmp is not None:
            _discard(job.tmp)
        return known
    if not job.future.done():
        _ensure_workers()
        with _ready:
            if not job._claimed:
                _pending.append(job)
                _ready.notify_all()
    return job


def start(f: ca.Function, level: str | None = None) -> None:
    """Start compiling ``f`` in the background, if it is not cached (returns at once).

    A later :func:`compiled` of the same graph waits for this build instead of
    starting another.  ``level``: as for :func:`compiled`.
    """
    _job(f, level)


def idle() -> bool:
    """Whether no build is queued or running in this process: a process forked now inherits
    no half-done build (whose compiler thread the fork would not have, so that a kernel the
    child needs would be waited for for ever)."""
    with _lock:
        return all(job.future.done() for job in _jobs.values())


def _warn_vm(text: str) -> None:
    global _warned
    if not _warned:
        warnings.warn(text, RuntimeWarning, stacklevel=3)
        _warned = True


def compiled(f: ca.Function, level: str | None = None) -> ca.Function:
    """A natively compiled equivalent of ``f`` (or ``f`` itself, the virtual machine,
    if compiling fails: a warning says so once per process).

    ``level``: the C compiler's optimization level, one of :data:`LEVELS`, for a kernel
    whose caller knows it is evaluated too few times to repay -O1's compile (-O0
    compiles the exact rod's large stage blocks several times faster and runs them a
    few times slower, docs/exact.md section 5); None (the default) chooses by the size
    of the generated C (:data:`O1_ABOVE`).  The first build of a graph sets its level: the level is not
    part of the cache key (every level computes the same function).
    """
    job = _job(f, level)
    if job is None:
        if os.environ.get("CRANKSYNTH_JIT", "1") != "0":
            _warn_vm("no C compiler found: CasADi functions run in the (slower) virtual machine")
        return f
    if isinstance(job, _Job):
        if job.claim():             # still queued: build it now rather than behind the others
            job.run()
        try:
            lib = job.future.result()
        except (OSError, subprocess.SubprocessError, RuntimeError) as exc:
            _warn_vm(f"compiling {f.name()} failed ({exc}); using the CasADi virtual machine")
            return f
    else:
        lib = job
    return ca.external(f.name(), str(lib))


@cache
def source_digest() -> str:
    """A digest of every module of the package and of the CasADi and numpy versions: with a
    model's :attr:`kernel_key` (its constructor's arguments) everything its graphs are built
    from, so a change to any of the package's code reads no index entry written before it."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256(f"{ca.__version__}\0{np.__version__}".encode())
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


#: Graphs :func:`start_keyed` built, by index path, until :func:`compiled_keyed` of the same
#: key takes them: a first run builds each keyed graph once (the exact rod's stage blocks are
#: its costliest graphs to build, bench/cold_start.py), not once to start it and again to load it.
_started: dict[Path, ca.Function] = {}


def _index_path(key: str) -> Path:
    digest = hashlib.sha256(f"{key}\0{source_digest()}".encode()).hexdigest()[:24]
    return cache_dir() / "index" / f"{digest}.txt"


def compiled_keyed(key: str, build: Callable[[], ca.Function], level: str | None = None) -> ca.Function:
    """:func:`compiled` of ``build()``, without calling ``build`` when an earlier process
    compiled the kernel ``key`` names.

    Parameters
    ----------
    key : str
        Everything the graph depends on besides the package's source and the library
        versions (:func:`source_digest`): the model's ``kernel_key``, which kernel, its
        columns.  Two graphs with one key would share a library: the key must name them all.
    build : callable
        () -> the SX/MX Function, called only when the index has no library for the key.
    level : str, optional
        The compiler's optimization level, as for :func:`compiled`.

    Returns
    -------
    casadi.Function
        The cached library loaded (``casadi.external``), or ``compiled(build())``.
    """
    if os.environ.get("CRANKSYNTH_JIT", "1") == "0" or _compiler() is None:
        return compiled(build(), level)
    try:
        index = _index_path(key)
    except OSError:             # the package's source unreadable: no index, the graph-keyed cache
        return compiled(build(), level)
    with _lock:
        f = _started.pop(index, None)
    entry = _indexed(index)
    if entry is not None:
        try:
            return ca.external(*entry)
        except RuntimeError:    # an unloadable library: build the graph
            pass
    if f is None:
        f = build()
    out = compiled(f, level)
    lib = library_path(f)
    if out is not f and lib.is_file():
        # written whole (a rename) so that a concurrent reader sees an entry or none
        tmp = None
        try:
            index.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".index-", dir=index.parent)
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(f"{f.name()}\n{lib.name}\n")
            os.replace(tmp, index)
        except OSError:         # no entry: the next process builds the graph again
            if tmp is not None:
                Path(tmp).unlink(missing_ok=True)
    return out


def _indexed(index: Path) -> tuple[str, str] | None:
    """(function name, library path) of an index entry whose library exists, else None
    (no entry, a torn one, or its library gone)."""
    try:
        name, file = index.read_text(encoding="utf-8").split("\n")[:2]
    except (OSError, ValueError):
        return None
    lib = cache_dir() / file
    return (name, str(lib)) if lib.is_file() and lib.parent == cache_dir() else None


def start_keyed(key: str, build: Callable[[], ca.Function], level: str | None = None) -> None:
    """Start compiling ``build()`` in the background (:func:`start`), unless the index
    already has the library of the kernel ``key`` names: then nothing is built, and a
    later :func:`compiled_keyed` of that key loads it (returns at once).

    The graph built here is kept for the first :func:`compiled_keyed` of ``key``, which
    then waits for this build without building the graph again; a second start of the
    same key builds nothing."""
    if os.environ.get("CRANKSYNTH_JIT", "1") == "0" or _compiler() is None:
        return
    try:
        index = _index_path(key)
    except OSError:             # the package's source unreadable: the graph-keyed cache
        index = None
    if index is not None:
        with _lock:
            if index in _started:
                return
        if _indexed(index) is not None:
            return
    f = build()
    if index is not None:
        with _lock:
            _started[index] = f
    start(f, level)
