"""Progress of a sweep on stderr: a rich bar on a terminal, plain lines otherwise."""

from __future__ import annotations

import contextlib
import sys
import time
from typing import Any

__all__ = ["Progress", "progress"]


class Progress:
    """Progress of a sweep: a rich bar on a terminal, plain lines otherwise (a log file,
    a CI job), from the start: before the first item is done the user sees what runs."""

    def __init__(self, bar: Any, task_id: Any, name: str, total: int = 0, done: int = 0,
                 plain: bool = False) -> None:
        self.bar, self.task_id, self.name, self.failed = bar, task_id, name, 0
        self.total, self.done, self.plain = total, done, plain
        self.first = done + 1
        self.t0 = self.last = time.monotonic()
        self.shown = done

    def line(self, text: str) -> None:
        sys.stderr.write(text + "\n")
        sys.stderr.flush()

    def note(self, text: str) -> None:
        """Say what is happening (starting workers...) before items finish."""
        if self.bar is not None:
            self.bar.update(self.task_id, description=f"sweep {self.name} ({text})")
        elif self.plain:
            self.line(f"sweep {self.name}: {self.done}/{self.total} items, {text}")

    def advance(self, n: int = 1, failed: int = 0) -> None:
        """``n`` more items finished, ``failed`` of them with a recorded failure."""
        self.failed += failed
        self.done += n
        if self.bar is not None:
            desc = f"sweep {self.name}" + (f" ({self.failed} failed)" if self.failed else "")
            self.bar.update(self.task_id, advance=n, description=desc)
        elif self.plain:
            now = time.monotonic()
            # the first items, then every 5 s or 10 % (whichever comes first), and the last
            step = max(1, self.total // 10)
            first = self.done - n < self.first <= self.done
            if (first or self.done == self.total or now - self.last >= 5.0
                    or self.done // step > self.shown // step):
                self.last, self.shown = now, self.done
                self.line(f"sweep {self.name}: {self.done}/{self.total} items"
                          + (f" ({self.failed} failed)" if self.failed else "")
                          + f", {now - self.t0:.1f} s")


@contextlib.contextmanager
def progress(enabled: bool, total: int, done: int, name: str, before=None):
    """A :class:`Progress` for a sweep of ``total`` items, ``done`` of them resumed.

    ``before(progress)`` runs first, with plain lines (or nothing) only: it
    starts the worker processes before a rich bar starts its refresh thread,
    so the workers can be forked from a process with one thread.
    """
    if not enabled:
        p = Progress(None, None, name, total, done)
        if before is not None:
            before(p)
        yield p
        return
    if not sys.stderr.isatty():
        p = Progress(None, None, name, total, done, plain=True)
        p.line(f"sweep {name}: {total} items" + (f", {done} resumed from the log" if done else ""))
        if before is not None:
            before(p)
        yield p
        return
    if before is not None:
        before(Progress(None, None, name, total, done))
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.progress import Progress as RichProgress

    bar = RichProgress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                       TimeElapsedColumn(), TimeRemainingColumn(), console=Console(stderr=True))
    with bar:
        tid = bar.add_task(f"sweep {name}", total=total, completed=done)
        yield Progress(bar, tid, name, total, done)
