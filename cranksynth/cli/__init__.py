"""cranksynth: the flexible connecting rod of a slider-crank, from the command line.

Exit status: 0 success, 1 numerical failure (:class:`ConvergenceError`, an
infeasible optimization, out of memory, a lost Dask scheduler), 2 bad input
(:class:`ParameterError`, malformed files, bad flags, refused output paths),
130 interrupted (Ctrl-C, at any moment: after it no output is written, even
when a library swallowed the KeyboardInterrupt).  Every error prints one
line, never a traceback; bad input is found before any computation starts.
(An unexpected exception, a bug, prints one line too and exits 70;
``CRANKSYNTH_TRACEBACK=1`` shows the traceback.)
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Callable, Sequence

from cranksynth._util import interrupt
from cranksynth.cli import (
    modal,
    optimize,
    orbit,
    report,
    reproduce,
    response,
    simulate,
    sweep,
    tolerance,
    tongue,
)
from cranksynth.cli.common import EXIT_BUG, EXIT_INTERRUPTED, Interrupted, one_line
from cranksynth.errors import ConvergenceError, ExecutionError, ParameterError

__all__ = ["COMMANDS", "EXIT_BUG", "EXIT_INTERRUPTED", "build_parser", "main"]


EPILOG = """examples:
  cranksynth report --out report                 # the default study of a real rod, as a web page
  cranksynth report my_rod.toml --out my_report   # your rod (a study file with a [rod] table)
  cranksynth orbit --physical rod.toml --rpm 3000
  cranksynth response --case 5 --omega 0.3 3.0 --pd-branches --plot resp.png
  cranksynth optimize examples/band_design.toml --report out/band
  cranksynth <command> --help                     # each command's flags and examples
"""

#: The commands in the order of --help, one module each.
_MODULES = (simulate, orbit, response, sweep, tolerance, optimize, modal, tongue, report, reproduce)

#: name -> (help line, register(parser): its flags, run(args) -> exit status) of each command.
COMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None], Callable]] = {
    m.NAME: (m.HELP, m.register, m.run) for m in _MODULES}

#: Examples shown by each command's --help.
EXAMPLES = {m.NAME: m.EXAMPLES for m in _MODULES}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (argparse's convention too)
        self.exit(2, f"cranksynth: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    from cranksynth._version import __version__

    parser = _Parser(prog="cranksynth", description=__doc__.splitlines()[0] if __doc__ else "",
                     epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"cranksynth {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (helptext, register, _) in COMMANDS.items():
        ex = EXAMPLES.get(name, [])
        epilog = ("examples:\n" + "".join(f"  {e}\n" for e in ex)) if ex else None
        sp = sub.add_parser(name, help=helptext, description=helptext, epilog=epilog,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
        register(sp)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``cranksynth argv``; returns the exit status (see the module docstring)."""
    interrupt.command_started()
    status = None
    try:
        status = _main(argv)
    except KeyboardInterrupt:
        # a Ctrl-C after _main's own handlers, as it returns: the command is interrupted
        # (its output, if any, is whole: files are written whole or not at all)
        print("cranksynth: interrupted", file=sys.stderr)
        status = EXIT_INTERRUPTED
    finally:
        try:
            interrupt.command_ended(status)
        except KeyboardInterrupt:
            # a Ctrl-C inside command_ended before its exit guard is in (the handler is
            # swapped there): the command is interrupted, as one that comes just before
            print("cranksynth: interrupted", file=sys.stderr)
            status = EXIT_INTERRUPTED
            interrupt.command_ended(status)
    return status


def _run(argv: Sequence[str] | None) -> int:
    """Parse ``argv`` and run its command; its exceptions are :func:`_main`'s."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:           # --help (0) or a bad flag (2, one line printed)
        return exc.code if isinstance(exc.code, int) else 2
    if not args.command:
        parser.print_help()
        return 2
    _, _, run = COMMANDS[args.command]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rc = int(run(args) or 0)
    if interrupt.received():
        # a Ctrl-C that a library swallowed: files.atomic_write and the report's
        # directory writer refused to write after it
        raise KeyboardInterrupt
    _print_notes(caught, args)
    return rc


def _main(argv: Sequence[str] | None) -> int:
    """:func:`_run` with every exception as one line on stderr and its exit status."""
    try:
        return _run(argv)
    except ParameterError as exc:
        print(f"cranksynth: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except ConvergenceError as exc:
        print(f"cranksynth: numerical failure: {one_line(exc)}", file=sys.stderr)
        return 1
    except ExecutionError as exc:
        print(f"cranksynth: execution failed: {one_line(exc)}", file=sys.stderr)
        return 1
    except Interrupted as exc:
        print(f"cranksynth: {one_line(exc)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except KeyboardInterrupt:
        print("cranksynth: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:
        print(f"cranksynth: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except MemoryError:
        # the machine's limit, not a bug: what was asked for does not fit
        print("cranksynth: out of memory: the computation asked for more memory than this process may "
              "use (a smaller sweep, --max-items, fewer modes or a coarser mesh need less)", file=sys.stderr)
        return 1
    except Exception as exc:  # noqa: BLE001 - a bug: one line, the traceback on request
        if os.environ.get("CRANKSYNTH_TRACEBACK"):
            raise
        print(f"cranksynth: internal error (a bug, please report it): {type(exc).__name__}: "
              f"{one_line(exc)} (CRANKSYNTH_TRACEBACK=1 shows where)", file=sys.stderr)
        return EXIT_BUG


def _print_notes(caught: list, args: argparse.Namespace) -> None:
    """Warnings of a finished command (mesh, multiple-scales validity, a deprecated table name),
    each once, as one line on stderr; never on top of an error's line (they are dropped then)."""
    if getattr(args, "quiet", False):
        return
    seen = set()
    for w in caught:
        text = f"cranksynth: note: {w.category.__name__}: {one_line(w.message)}"
        if text not in seen:
            seen.add(text)
            print(text, file=sys.stderr)
