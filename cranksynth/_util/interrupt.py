"""Ctrl-C outside the command's own handling: one line and exit 130, never a traceback.

The ``cranksynth`` command turns Ctrl-C into one line and exit status 130
(``cli.main``).  Before ``main`` runs, Python is still importing the package
(about a second), and after it returns the interpreter is shutting down;
Python's own handling would print a traceback (or a line about an exception
ignored) there.  In the command's process only (its console script, or
``python -m cranksynth.cli``; never in a user's program that imports
cranksynth) those windows get :func:`_exit_interrupted` as the SIGINT handler.
"""

from __future__ import annotations

import os
import signal
import sys
import threading

#: Exit status after Ctrl-C (128 + SIGINT, the shell's convention).
EXIT_INTERRUPTED = 130


def is_command_line() -> bool:
    """True when this process runs the ``cranksynth`` command."""
    argv0 = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else ""
    if argv0 in ("cranksynth", "cranksynth.exe"):
        return True
    orig = list(getattr(sys, "orig_argv", ()))
    return any(a == "-m" and b == "cranksynth.cli" for a, b in zip(orig, orig[1:], strict=False))


def _exit_interrupted(signum: int, frame: object) -> None:
    # os.write and os._exit: nothing that can itself be interrupted or run finalizers
    try:
        os.write(2, b"cranksynth: interrupted\n")
    finally:
        os._exit(EXIT_INTERRUPTED)


def _guard() -> None:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _exit_interrupted)


def guard_import() -> None:
    """While the package imports (called first by ``cranksynth/__init__``): Ctrl-C in the
    command's process is one line and exit 130."""
    if is_command_line() and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        _guard()


def command_started() -> None:
    """``main`` runs: from here Ctrl-C is a KeyboardInterrupt the command handles."""
    if signal.getsignal(signal.SIGINT) is _exit_interrupted:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def command_ended() -> None:
    """``main`` is returning in the command's process: Ctrl-C from here to the exit is one
    line and exit 130 (the command's output is complete by then)."""
    if is_command_line():
        _guard()


# imported first by cranksynth/__init__: the guard is on before the long imports start
guard_import()
