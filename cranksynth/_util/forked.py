"""A function run in a forked process beside this one (the study's sections, the report's figures).

:func:`start` forks, runs ``fn(*args)`` in the child and sends its return value (pickled)
back through a pipe; :meth:`Forked.result` waits for it, or raises in this process what the
function raised there.  A fork inherits everything computed so far (compiled kernels,
monkeypatches, the arguments themselves: nothing is pickled on the way in), so only the
result has to pickle.  :func:`available` says whether a second process can pay: the fork
start method and two CPUs for this process.
"""

from __future__ import annotations

import multiprocessing
import os
import traceback
from collections.abc import Callable


def can_fork() -> bool:
    """Whether processes can be forked here (the fork start method: POSIX)."""
    return "fork" in multiprocessing.get_all_start_methods()


def available() -> bool:
    """Whether processes can be forked here and this process may use two CPUs or more."""
    if not can_fork():
        return False
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return cpus >= 2


def _child(conn, fn: Callable, args: tuple) -> None:
    try:
        conn.send(("done", fn(*args)))
    except BaseException as exc:        # whatever stops it goes to the parent
        # the class and state rather than the exception: an exception whose __init__ takes
        # other arguments than its args (ParameterError) does not unpickle
        try:
            conn.send(("raised", (type(exc), exc.args, vars(exc)), traceback.format_exc()))
        except Exception:               # a state that does not pickle: its text
            conn.send(("raised", None, traceback.format_exc()))
    finally:
        conn.close()


class Forked:
    """A running forked process (from :func:`start`) and the end of its pipe."""

    def __init__(self, fn: Callable, args: tuple) -> None:
        ctx = multiprocessing.get_context("fork")
        self._conn, child = ctx.Pipe(duplex=False)
        # a daemon: an interrupted parent does not wait for it
        self._proc = ctx.Process(target=_child, args=(child, fn, args), daemon=True)
        self._proc.start()
        child.close()

    def result(self):
        """The function's return value; what it raised, raised here (a RuntimeError with the
        child's traceback when that does not pickle or the child died)."""
        try:
            msg = self._conn.recv()
        except EOFError:
            msg = ("raised", None, f"the forked process ended without a result (exit code "
                                   f"{self._proc.exitcode})")
        finally:
            self._proc.join()
            self._conn.close()
        if msg[0] == "done":
            return msg[1]
        if msg[1] is not None:
            cls, args, state = msg[1]
            exc = cls.__new__(cls, *args)
            exc.args = args
            exc.__dict__.update(state)
            raise exc
        raise RuntimeError(f"the forked process failed: {msg[2]}")


def start(fn: Callable, *args) -> Forked:
    """Run ``fn(*args)`` in a forked process; :meth:`Forked.result` gives what it returns."""
    return Forked(fn, args)
