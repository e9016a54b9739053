"""`cranksynth sweep`: a task over many designs (a grid or a Monte Carlo), locally or on
Dask.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

import numpy as np

from cranksynth import files
from cranksynth._util import outdir
from cranksynth.cli.common import (
    add_connect_timeout,
    add_omega_flags,
    connect_timeout_from_args,
    executor_from_args,
    omega_from_args,
    one_line,
    parse_assignments,
    sweep_interrupt,
)
from cranksynth.cli.design_flags import add_design_flags, design_from_args, model_line
from cranksynth.errors import ParameterError, check_int

#: The command's name, its help line and the examples of its --help.
NAME = "sweep"
HELP = "evaluate a task over many designs (grid or Monte Carlo), locally or on Dask"
EXAMPLES = ["cranksynth sweep --case 5 --omega 0.5 --grid S=0:1:21 --json sweep.json",
            "cranksynth sweep --omega 0.5 --montecarlo 200 --tol S=0.05 --tol mu2=0.002 --out mc.jsonl"]


def _grid_axis(spec: str, value: str) -> tuple[int, Callable[[], list[float]]]:
    """``LO:HI:N`` (N points, ends included) or ``V1,V2,...``: (number of points, builder).

    The points are built only once the size of the whole grid is known to be
    within the cap (a grid of 10^8 points is refused before it is allocated).
    """
    bad = ParameterError("--grid", spec, "NAME=LO:HI:N or NAME=V1,V2,... (finite numbers, N an integer >= 1)")
    try:
        if ":" in value:
            lo, hi, n = value.split(":")
            lo, hi, n = float(lo), float(hi), int(n)
            if n < 1 or not (np.isfinite(lo) and np.isfinite(hi)):
                raise ValueError
            return n, lambda: [float(x) for x in np.linspace(lo, hi, n)]
        vals = [float(x) for x in value.split(",")]
        if not all(np.isfinite(vals)):
            raise ValueError
        return len(vals), lambda: vals
    except ValueError:
        raise bad from None


def _sweep_task(sw, args: argparse.Namespace, scales):
    """The sweep's Task from --task, --param and --omega/--rpm."""
    import json

    params: dict = {}
    for key, raw in parse_assignments("--param", args.param):
        try:
            params[key] = json.loads(raw)
        except ValueError:
            params[key] = raw
    if args.omega is not None or args.rpm is not None:
        n = len(args.omega if args.omega is not None else args.rpm)
        params["omega"] = omega_from_args(args, scales, single=n == 1)
    return sw.Task(args.task, params)


def _montecarlo_designs(sw, args: argparse.Namespace, base, tols, max_items: int) -> list:
    tol = {}
    for name, val in tols:
        try:
            tol[name] = float(val)
        except ValueError:
            raise ParameterError("--tol", f"{name}={val}", "NAME=TOL with a number") from None
    sw.check_sweep_size(args.montecarlo, max_items, "--montecarlo", args.montecarlo, args.workers,
                        "a smaller --montecarlo N")
    return sw.tolerance_designs(base, tol, n=args.montecarlo, seed=args.seed,
                                distribution=args.distribution, max_items=max_items)


def _grid_designs(sw, args: argparse.Namespace, base, axes, max_items: int) -> list:
    names = [g[0] for g in axes]
    dup = next((x for x in names if names.count(x) > 1), None)
    if dup:
        raise ParameterError("--grid", dup, "each parameter once")
    total = 1
    for _, n, _ in axes:
        total *= n
    sw.check_sweep_size(total, max_items, "--grid", " ".join(args.grid), args.workers,
                        "fewer points (N in NAME=LO:HI:N)")
    return sw.grid_designs(base, {name: make() for name, _, make in axes}, max_items=max_items)


def _sweep_designs(sw, args: argparse.Namespace, base, max_items: int) -> list:
    """The designs of --grid axes or of --montecarlo N --tol ... (sizes checked first)."""
    axes = [(name, *_grid_axis(f"{name}={val}", val))
            for name, val in parse_assignments("--grid", args.grid)]
    tols = parse_assignments("--tol", args.tol)
    if args.montecarlo is not None:
        if axes:
            raise ParameterError("--montecarlo", args.montecarlo, "not combined with --grid")
        if not tols:
            raise ParameterError("--tol", None, "at least one NAME=TOL with --montecarlo")
        return _montecarlo_designs(sw, args, base, tols, max_items)
    if tols:
        raise ParameterError("--tol", tols[0][0], "only with --montecarlo N")
    if axes:
        return _grid_designs(sw, args, base, axes, max_items)
    raise ParameterError("--grid", None, "at least one --grid NAME=LO:HI:N, or --montecarlo N --tol ...")


def _check_sweep_flags(sw, args: argparse.Namespace) -> int:
    """Output paths and counts checked before anything runs; returns the item cap."""
    if args.json is not None:
        outdir.check_output_file(args.json, "--json")
    if args.out is not None:
        outdir.check_output_file(args.out, "--out", stdout_ok=False)
    max_items = sw.MAX_ITEMS if args.max_items is None else check_int("--max-items", args.max_items, 1)
    if args.workers is not None:
        check_int("--workers", args.workers, 1, sw.max_workers())
    if args.seed is not None:
        check_int("--seed", args.seed, 0)
    return max_items


def run(args: argparse.Namespace) -> int:
    import importlib

    # cranksynth.analysis.sweep (the attribute) is the function; the module is needed here
    sw = importlib.import_module("cranksynth.analysis.sweep")

    if args.list_tasks:
        for name, doc in sw.available_tasks().items():
            print(f"{name}: {doc}")
        return 0
    max_items = _check_sweep_flags(sw, args)
    rod_flags = design_from_args(args)
    base, scales = rod_flags.design, rod_flags.scales
    task = _sweep_task(sw, args, scales)
    designs = _sweep_designs(sw, args, base, max_items)
    executor = executor_from_args(args)
    chunk = None if args.chunk is None else check_int("--chunk", args.chunk, 1, 10**4)
    opts = sw.SweepOptions(workers=args.workers, max_items=max_items, chunk=chunk,
                           connect_timeout=connect_timeout_from_args(args))
    with sweep_interrupt(args.out, len(designs)):
        res = sw.sweep(designs, task, executor=executor, out=args.out, progress=not args.quiet, options=opts)
    if args.json:
        files.write_json(args.json, res.as_dict())
    pv = res.provenance
    if not args.quiet and args.json != "-":
        where = f" -> {args.out}" if args.out else ""
        print(model_line(base, "designs"))
        print(f"sweep {task.name}: {pv['n']} items ({pv['resumed']} resumed, {pv['computed']} computed, "
              f"{pv['failed']} failed) in {pv['wall_time_s']:.2f} s{where}")
        for f in res.failures[:5]:
            print(f"  item {f.index} failed: {f.error}: {f.message}")
    if len(res.failures) == len(res.designs):
        first = res.failures[0]
        print(f"cranksynth: numerical failure: all {len(res.designs)} items of the sweep failed; item "
              f"{first.index}: {first.error}: {one_line(first.message)}", file=sys.stderr)
        return 1
    return 0


def register(p: argparse.ArgumentParser) -> None:
    add_design_flags(p)
    g = p.add_argument_group("task")
    g.add_argument("--task", default="steady_amplitude",
                   help="registered task name [steady_amplitude]; see --list-tasks")
    g.add_argument("--param", action="append", metavar="KEY=VALUE",
                   help="a task parameter (repeatable), e.g. --param rtol=1e-8")
    g.add_argument("--list-tasks", action="store_true", help="list the registered tasks and exit")
    add_omega_flags(p)
    g = p.add_argument_group("designs (around the design flags)")
    g.add_argument("--grid", action="append", metavar="NAME=LO:HI:N",
                   help="grid axis (repeatable): N points from LO to HI, or NAME=V1,V2,...")
    g.add_argument("--montecarlo", type=int, default=None, metavar="N",
                   help="N random designs within the --tol tolerances")
    g.add_argument("--tol", action="append", metavar="NAME=TOL",
                   help="tolerance of a parameter (repeatable), e.g. --tol S=0.05 --tol mu2=0.002")
    g.add_argument("--distribution", choices=("uniform", "normal"), default="uniform",
                   help="uniform in +-TOL, or normal with std TOL truncated at 3 std [uniform]")
    g.add_argument("--seed", type=int, default=None, help="random seed for --montecarlo, an integer >= 0")
    g.add_argument("--max-items", type=int, default=None, metavar="N",
                   help="the largest sweep accepted [100000]; a larger grid or --montecarlo is refused "
                        "before anything is allocated, with its cost")
    g = p.add_argument_group("execution")
    g.add_argument("--out", metavar="PATH.jsonl", default=None,
                   help="stream finished items here; rerunning resumes from it")
    g.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on a Dask cluster, e.g. tcp://10.0.0.5:8786 (pip install 'cranksynth[dask]')")
    add_connect_timeout(g)
    g.add_argument("--workers", type=int, default=None,
                   help="local worker processes [min(2, cpus)], at most 4 per CPU; they die with "
                        "this process")
    g.add_argument("--serial", action="store_true", help="run in this process, no workers")
    g.add_argument("--chunk", type=int, default=None, metavar="N",
                   help="designs per task call [N/64, between 1 and 32]; a resumed sweep keeps its log's")
    p.add_argument("--json", metavar="PATH", default=None, help="write all results as JSON ('-' = stdout)")
    p.add_argument("--quiet", action="store_true", help="no progress or summary output")
