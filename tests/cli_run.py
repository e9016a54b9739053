"""Running the command line inside a test: ``rc, out, err = run(argv, capsys)``; ``bounded``
makes a block that could hang fail instead."""

from __future__ import annotations

import contextlib
import signal

from cranksynth import cli


@contextlib.contextmanager
def bounded(seconds: float):
    """Fail (not hang) if the block takes longer than ``seconds`` (SIGALRM: the main thread)."""
    def alarm(signum, frame):
        raise TimeoutError(f"took longer than {seconds} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def run(argv, capsys):
    """(exit code, stdout, stderr) of ``cranksynth argv``; argparse exits become codes."""
    try:
        rc = cli.main([str(a) for a in argv])
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err
