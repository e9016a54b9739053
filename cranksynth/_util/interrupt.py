"""Ctrl-C outside the command's own handling: one line and exit 130, never a traceback.

The ``cranksynth`` command turns Ctrl-C into one line and exit status 130
(``cli.main``).  Before ``main`` runs, Python is still importing the package
(about a second), and after it returns the interpreter is shutting down;
Python's own handling would print a traceback there, and late in the
shutdown (handlers reset to the system's default) the signal would kill the
process silently.  In the command's process only (its console script,
``python -m cranksynth`` or ``python -m cranksynth.cli``; never in a user's
program that imports cranksynth) those windows get :func:`_exit_interrupted` as the SIGINT handler
(one line, exit 130), and the process ends with the last atexit step, with
the command's exit status, before Python's finalization (where Ctrl-C would
kill it silently).
"""

from __future__ import annotations

import atexit
import multiprocessing.process
import os
import signal
import sys
import threading

#: Exit status after Ctrl-C (128 + SIGINT, the shell's convention).
EXIT_INTERRUPTED = 130


def is_command_line() -> bool:
    """True when this process runs the ``cranksynth`` command (not a worker process it
    started: a spawned worker is given its parent's ``sys.argv``)."""
    if multiprocessing.process.parent_process() is not None:
        return False
    argv0 = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else ""
    if argv0 in ("cranksynth", "cranksynth.exe"):
        return True
    orig = list(getattr(sys, "orig_argv", ()))
    modules = ("cranksynth", "cranksynth.cli")      # python -m of either runs the command
    return any(a == "-m" and b in modules for a, b in zip(orig, orig[1:], strict=False))


def _exit_interrupted(signum: int, frame: object) -> None:
    # os.write and os._exit: nothing that can itself be interrupted or run finalizers
    try:
        os.write(2, b"cranksynth: interrupted\n")
    finally:
        os._exit(EXIT_INTERRUPTED)


def _guard() -> None:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _exit_interrupted)


def _exit_at_last() -> None:
    # the last exit step cranksynth can reach.  Python's finalization after it (module
    # teardown, seconds with CasADi loaded) resets every handler written in Python to
    # SIG_DFL, where Ctrl-C kills the process silently (exit -2): the command's process
    # ends here instead, with the command's status, its streams flushed (everything else
    # it wrote is closed, and the atexit work of the libraries has run: registered later,
    # it runs earlier)
    status = _State.status
    if status is None:              # main did not run or did not return: Python's exit
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        return
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):   # a closed pipe, a closed stream
            pass
    os._exit(status)


def guard_import() -> None:
    """While the package imports (called first by ``cranksynth/__init__``): Ctrl-C in the
    command's process is one line and exit 130."""
    if is_command_line() and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        _guard()
        # registered before the package's imports register theirs: runs after them
        atexit.register(_exit_at_last)


class _State:
    received = False        # a Ctrl-C reached the command (see command_started)
    status: int | None = None   # the command's exit status, once main returned
    command_line = False    # is_command_line(), found when main started


def _raise_interrupt(signum: int, frame: object) -> None:
    _State.received = True
    raise KeyboardInterrupt


def command_started() -> None:
    """``main`` runs: from here Ctrl-C is a KeyboardInterrupt the command handles, and it
    is remembered: a library that catches the KeyboardInterrupt (a C solver's callback
    turning it into its own error, which a study then records as a failed step) cannot
    make the command carry on as if nothing happened (see :func:`check`)."""
    _State.received = False
    _State.command_line = is_command_line()
    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) in (
            signal.default_int_handler, _exit_interrupted):
        signal.signal(signal.SIGINT, _raise_interrupt)


def received() -> bool:
    """True if Ctrl-C reached the running command."""
    return _State.received


def check() -> None:
    """Raise KeyboardInterrupt if Ctrl-C reached the running command: called before an
    output is written, so that an interrupted command writes nothing."""
    if _State.received:
        raise KeyboardInterrupt


def command_ended(status: int | None) -> None:
    """``main`` is returning ``status`` (None: it raised).  In the command's process Ctrl-C
    from here to the exit is one line and exit 130, and the exit comes with the last atexit
    step (:func:`_exit_at_last`); in a program that called ``main`` the handler it had
    (Python's default) is back."""
    if _State.command_line:
        # the handler first: until it is swapped a Ctrl-C raises KeyboardInterrupt here,
        # outside every handler of the command (main catches the one that comes earlier)
        _guard()
        _State.status = status
    elif signal.getsignal(signal.SIGINT) is _raise_interrupt:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    _State.received = False


# imported first by cranksynth/__init__: the guard is on before the long imports start
guard_import()
