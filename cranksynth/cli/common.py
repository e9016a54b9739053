"""The pieces every command shares: exit statuses, the speed and output flags, the
multipliers' format, and the execution flags and Ctrl-C guard of the commands that
sweep.
"""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Sequence

import numpy as np

from cranksynth import files
from cranksynth._util import outdir
from cranksynth.errors import ExecutionError, ParameterError

#: Exit status after Ctrl-C (128 + SIGINT, the shell's convention).
EXIT_INTERRUPTED = 130

#: Exit status of an internal error (a bug): EX_SOFTWARE of sysexits.h.
EXIT_BUG = 70


class Interrupted(Exception):
    """Ctrl-C, with the one line to print (what was kept, how to resume)."""


def omega_from_args(args: argparse.Namespace, scales, single: bool) -> float | tuple[float, float]:
    """Resolve --omega (dimensionless) or --rpm (needs --physical), not both."""
    vals = args.omega
    if getattr(args, "rpm", None) is not None:
        if args.omega is not None:
            raise ParameterError("--rpm", args.rpm, "not combined with --omega (give the speed once)")
        if scales is None:
            raise ParameterError("--rpm", args.rpm, "only with --physical (omega_1t is needed)")
        vals = [scales.omega_from_rpm(r) for r in args.rpm]
    if vals is None:
        raise ParameterError("--omega", None, "a value (or LO HI) > 0")
    if single:
        if len(vals) != 1:
            raise ParameterError("--omega", vals, "exactly one value here")
        return float(vals[0])
    if len(vals) != 2:
        raise ParameterError("--omega", vals, "two values LO HI here")
    lo, hi = float(vals[0]), float(vals[1])
    # checked here, before a command chooses its mode count over the range (orbits to compute)
    if not 0.0 < lo < hi < float("inf"):
        name = "--rpm" if getattr(args, "rpm", None) is not None else "--omega"
        raise ParameterError(name, " ".join(f"{v:g}" for v in (args.rpm if name == "--rpm" else vals)),
                             "two speeds LO HI with 0 < LO < HI")
    return lo, hi


def add_output_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", metavar="PATH", default=None, help="write results as JSON ('-' = stdout)")
    p.add_argument("--plot", metavar="PATH", default=None,
                   help="write a figure; the format is the suffix (png, pdf, svg, ...)")
    p.add_argument("--quiet", action="store_true", help="no progress or summary output")


def check_outputs(args: argparse.Namespace) -> None:
    """Check the output paths of a command before its computation: a refused path
    or an unknown figure format costs nothing."""
    if getattr(args, "json", None) is not None:
        outdir.check_output_file(args.json, "--json")
    if getattr(args, "csv", None) is not None:
        outdir.check_output_file(args.csv, "--csv")
        if args.csv == "-" and getattr(args, "json", None) == "-":
            raise ParameterError("--csv", "-", "a file when --json goes to stdout (one of them only)")
    if getattr(args, "plot", None) is not None:
        outdir.check_output_file(args.plot, "--plot", stdout_ok=False)
        files.check_figure_format(args.plot, "--plot")


def add_omega_flags(p: argparse.ArgumentParser, nargs: str | int = "+") -> None:
    what = {1: ("W", "one value"), 2: (("LO", "HI"), "LO HI, a range")}.get(nargs,
                                                                          ("W", "one value, or LO HI"))
    p.add_argument("--omega", type=float, nargs=nargs, default=None, metavar=what[0],
                   help=f"frequency ratio Omega = crank speed / first flexural frequency ({what[1]})")
    p.add_argument("--rpm", type=float, nargs=nargs, default=None, metavar=what[0],
                   help=f"crank speed in rev/min instead of --omega ({what[1]}; needs --physical)")


def fmt_mult(mu) -> str:
    mu = complex(mu)
    if abs(mu.imag) < 1e-12 * max(1.0, abs(mu)):
        return f"{mu.real:+.8f}"
    return f"{mu.real:+.6f}{mu.imag:+.6f}j (|mu|={abs(mu):.6f})"


def validity_line(ratio: float, bound: float, what: str = "max|v|/L") -> str:
    return (f"  note: {what} = {ratio:.3g} exceeds the model's validity bound {bound:g} (a few % of L): "
            "the rod resonates badly; the amplitude and stress are not predictions")


def parse_assignments(flag: str, specs: Sequence[str] | None) -> list[tuple[str, str]]:
    out = []
    for spec in specs or ():
        name, sep, value = spec.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise ParameterError(flag, spec, "NAME=VALUE")
        out.append((name.strip(), value.strip()))
    return out


@contextlib.contextmanager
def sweep_interrupt(out: str | None, n: int, what: str = "items"):
    """Ctrl-C or a lost scheduler during a sweep: one line saying what the log keeps; an
    unreachable scheduler named as the flag that gave it."""
    try:
        yield
    except ParameterError as exc:
        if exc.name == "scheduler":
            raise ParameterError("--scheduler", exc.value, exc.allowed, exc.why) from None
        raise
    except ExecutionError as exc:
        if out is None:
            raise
        raise ExecutionError(f"{exc}; {out} keeps the {_kept(out)} finished of {n} {what}: run the same "
                             "command again to resume") from None
    except KeyboardInterrupt:
        if out is None:
            raise Interrupted("interrupted; nothing was kept (give --out PATH.jsonl to keep finished "
                              f"{what} and resume)") from None
        raise Interrupted(f"interrupted; {out} keeps the {_kept(out)} finished of {n} {what}: "
                          "run the same command again to resume") from None


def _kept(out: str) -> int:
    """Items a sweep log holds (0 if it cannot be read)."""
    from cranksynth.analysis.sweep import read_sweep

    try:
        return len(read_sweep(out).values)
    except ParameterError:
        return 0


def executor_from_args(args: argparse.Namespace) -> str:
    if args.serial and args.scheduler:
        raise ParameterError("--serial", True, "not combined with --scheduler")
    if args.scheduler is not None and ":" not in args.scheduler:
        raise ParameterError("--scheduler", args.scheduler, "a dask scheduler address like tcp://host:8786")
    if args.scheduler is not None:
        _quiet_dask()
    return "serial" if args.serial else (args.scheduler or "local")


def _quiet_dask() -> None:
    """distributed logs a lost scheduler as tracebacks on stderr; the command's one line says
    it instead (distributed sets its loggers' levels when imported: it is imported first)."""
    import logging

    with contextlib.suppress(ImportError):
        import distributed  # noqa: F401
    for name in [n for n in logging.root.manager.loggerDict if n.split(".")[0] in ("distributed", "tornado")]:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    for name in ("distributed", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def connect_timeout_from_args(args: argparse.Namespace) -> float:
    """--connect-timeout checked (seconds in (0, 3600])."""
    from cranksynth.analysis.sweep.backends import SCHEDULER_TIMEOUT

    if args.connect_timeout is None:
        return SCHEDULER_TIMEOUT
    t = args.connect_timeout
    if not (np.isfinite(t) and 0.0 < t <= 3600.0):
        raise ParameterError("--connect-timeout", t, "seconds in (0, 3600]")
    return float(t)


def add_connect_timeout(g: argparse._ArgumentGroup) -> None:
    g.add_argument("--connect-timeout", type=float, default=None, metavar="S",
                   help="seconds the --scheduler address has to answer [10]")


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (a message with a newline would break the
    one-line contract of stderr)."""
    return " ".join(str(exc).split())
