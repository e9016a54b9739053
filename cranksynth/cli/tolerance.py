"""`cranksynth tolerance`: the manufacturing-tolerance study of a rod."""

from __future__ import annotations

import argparse
import sys

from cranksynth import files
from cranksynth._util import outdir
from cranksynth.cli.common import (
    add_connect_timeout,
    connect_timeout_from_args,
    executor_from_args,
    one_line,
    parse_assignments,
    sweep_interrupt,
)
from cranksynth.cli.design_flags import (
    DEFAULT_DESIGN,
    DISTRIBUTED_FLAGS,
    add_design_flags,
    design_from_args,
    model_line,
)
from cranksynth.errors import ParameterError, check_int
from cranksynth.rod.params import DISTRIBUTED

#: The command's name, its help line and the examples of its --help.
NAME = "tolerance"
HELP = ("manufacturing-tolerance study of a rod: distributions, violation probabilities, "
        "most influential tolerance")
EXAMPLES = ["cranksynth tolerance --physical rod.toml --rpm 3000 --tol m_slider=2g --tol r=0.02mm "
            "--n 1000 --limit stress_MPa<=130 --report tol",
            "cranksynth tolerance --tol S=5% --tol mu2=0.002 --n 200 --serial --json tol.json"]


def _tolerance_rod(args: argparse.Namespace) -> tuple[object, dict, bool]:
    """(rod for tolerance_study, its operating speed {"rpm": x} or {"omega": x} or {}, whether
    that speed is the file's own): the SI rod of --physical (and its file's [operating]), the
    dimensionless design of the design flags, or the default study's rod (at its 3000 rpm);
    each with the mode count --modes (or the rod file) gives, checked as for every command."""
    flags = [getattr(args, k) for k in (*DEFAULT_DESIGN, *DISTRIBUTED_FLAGS, "case")]
    # checks --physical (or the flags), --variant and --modes in full
    rod_flags = design_from_args(args)
    design = rod_flags.design
    if args.physical is None and all(v is None for v in flags) and args.variant != DISTRIBUTED:
        from cranksynth.study import DEFAULT_STUDY

        rod = dict(DEFAULT_STUDY["rod"])
        if args.variant or DEFAULT_STUDY.get("variant"):
            rod["variant"] = args.variant or DEFAULT_STUDY["variant"]
        if args.modes is not None:
            rod["modes"] = design.modes
        return rod, dict(DEFAULT_STUDY["operating"]), False
    if args.physical is None:
        return design, {}, False
    # the SI table read for the design (every command's reader of --physical)
    rod = dict(rod_flags.file.rod)
    if "slider_force" in rod:
        raise ParameterError("slider_force", "a table", "no [slider_force] in a tolerance study's rod file",
                             "its samples do not carry the slider force")
    # each sample is rebuilt from the SI rod: its variant and mode count are the design's
    rod["variant"] = design.variant
    rod["modes"] = design.modes
    return rod, dict(rod_flags.file.operating), True


def _tolerance_speed(args: argparse.Namespace, speed: dict, own: bool) -> tuple[float | None, float | None]:
    """(rpm, omega) of the study: --rpm or --omega, else the rod's (its file's [operating]);
    a flag that differs from the file's operating speed is refused."""
    given = {k: v for k, v in (("rpm", args.rpm), ("omega", args.omega)) if v is not None}
    if own and given and speed and given != speed:
        (flag, value), = given.items()
        (key, file_value), = speed.items()
        unit = " rpm" if key == "rpm" else " (Omega)"
        raise ParameterError(f"--{flag}", value, f"the operating speed of {args.physical} "
                             f"({key} = {file_value:g}{unit}), or no --{flag}")
    use = given or speed
    return use.get("rpm"), use.get("omega")


def _check_tolerance_flags(args: argparse.Namespace) -> tuple[int, int, float]:
    """Output paths, counts and the executor flags checked first; returns (item cap, n,
    the scheduler's connect time-out in s)."""
    from cranksynth.analysis.sweep import MAX_ITEMS, max_workers

    if args.json is not None:
        outdir.check_output_file(args.json, "--json")
    if args.out is not None:
        outdir.check_output_file(args.out, "--out", stdout_ok=False)
    if args.report is not None:
        outdir.check_output_dir(args.report, force=args.force, name="--report")
    max_items = MAX_ITEMS if args.max_items is None else check_int("--max-items", args.max_items, 1)
    n = check_int("--n", args.n, 1)
    if args.workers is not None:
        check_int("--workers", args.workers, 1, max_workers())
    executor_from_args(args)
    timeout = connect_timeout_from_args(args)
    if args.rpm is not None and args.omega is not None:
        raise ParameterError("--rpm", args.rpm, "not combined with --omega (give the speed once)")
    return max_items, n, timeout


def run(args: argparse.Namespace) -> int:
    from cranksynth.analysis.sweep import tolerance_study

    max_items, n, timeout = _check_tolerance_flags(args)
    tols = parse_assignments("--tol", args.tol)
    if not tols:
        raise ParameterError("--tol", None, "at least one NAME=TOL (S, xi, mu2 ... or, for a physical rod, "
                             "m_slider, r, mu_c, e.g. --tol m_slider=2g --tol mu_c=10%)")
    rod, speed, own = _tolerance_rod(args)
    rpm, omega = _tolerance_speed(args, speed, own)
    quantities = None if args.quantities is None else [q.strip() for q in args.quantities.split(",")]
    try:
        orders = [int(k) for k in args.orders.split(",")]
    except ValueError:
        raise ParameterError("--orders", args.orders, "orders like 2,3") from None
    executor = executor_from_args(args)
    from cranksynth.analysis.sweep import SweepOptions

    opts = SweepOptions(max_items=max_items, connect_timeout=timeout)
    try:
        with sweep_interrupt(args.out, n, "samples"):
            st = tolerance_study(rod, dict(tols), n=n, distribution=args.distribution, seed=args.seed,
                                 rpm=rpm, omega=omega, near=args.near, orders=orders,
                                 quantities=quantities, limits=args.limit or (), executor=executor,
                                 out=args.out, progress=not args.quiet, workers=args.workers,
                                 max_items=max_items, options=opts)
    except ParameterError as exc:
        flag = {"n": "--n", "rpm": "--rpm", "omega": "--omega", "limits": "--limit", "seed": "--seed",
                "quantities": "--quantities", "orders": "--orders", "near": "--near"}.get(exc.name)
        if flag is None:
            raise
        raise ParameterError(flag, exc.value, exc.allowed, exc.why) from None
    if args.json:
        files.write_json(args.json, st.as_dict())
    page = None
    if args.report is not None:
        from cranksynth.report.tolerance import tolerance_report

        page = tolerance_report(st, args.report, force=args.force)
    if not args.quiet and args.json != "-":
        print(model_line(st.design, "samples"))
        print("\n".join(st.summary_lines()))
        if page is not None:
            print(f"  report: {page}")
    if st.failures == st.n:
        first = st.samples.failures[0]
        print(f"cranksynth: numerical failure: all {st.n} samples failed; sample {first.index}: "
              f"{first.error}: {one_line(first.message)}", file=sys.stderr)
        return 1
    return 0


def register(p: argparse.ArgumentParser) -> None:
    add_design_flags(p)
    g = p.add_argument_group("tolerances and samples (no rod flags: the default study's rod at 3000 rpm)")
    g.add_argument("--tol", action="append", metavar="NAME=TOL",
                   help="a tolerance (repeatable): S, xi, mu2, mu3, mu4 (dimensionless) or, for a physical "
                        "rod, m_slider [kg], r [m], mu_c [Pa s], mu_b, mu_s (and G [Pa], J [kg m] for a "
                        "distributed rod file); a unit (2g, 0.02mm, 2GPa) or N%% of the nominal may be given")
    g.add_argument("--distribution", choices=("uniform", "normal"), default="uniform",
                   help="uniform in +-TOL, or normal with std TOL truncated at 3 std [uniform]")
    g.add_argument("--n", type=int, default=1000, help="number of samples [1000]")
    g.add_argument("--seed", type=int, default=0, help="seed of the draws, an integer >= 0 [0]")
    g.add_argument("--max-items", type=int, default=None, metavar="N",
                   help="the most samples accepted [100000]")
    g = p.add_argument_group("quantities")
    g.add_argument("--rpm", type=float, default=None,
                   help="operating crank speed [rpm] (a physical rod) [the rod file's [operating] rpm]")
    g.add_argument("--omega", type=float, default=None, help="operating speed as a frequency ratio Omega")
    g.add_argument("--near", type=float, default=None,
                   help="a speed inside the parametric instability interval, searched within +-25%% of it "
                        "[twice the rod's first natural frequency, and not searched when that is more "
                        "than 4 times the operating speed]")
    g.add_argument("--orders", default="2,3",
                   help="superharmonic orders whose peaks are followed, each within +-15%% of f1/k and not "
                        "when that is more than 4 times the operating speed [2,3]")
    g.add_argument("--quantities", default=None, metavar="GROUPS",
                   help="comma-separated groups: response, instability, superharmonic [all]")
    g.add_argument("--limit", action="append", metavar="Q<=V",
                   help="a limit (repeatable), e.g. stress_MPa<=130 or pd1_rpm>=3500: its violation "
                        "probability is reported with a 95%% Wilson interval")
    g = p.add_argument_group("execution and output")
    g.add_argument("--out", metavar="PATH.jsonl", default=None,
                   help="stream finished samples here; rerunning the same command resumes from it")
    g.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run the samples on a Dask cluster, e.g. tcp://10.0.0.5:8786")
    add_connect_timeout(g)
    g.add_argument("--workers", type=int, default=None, help="local worker processes [min(2, cpus)]")
    g.add_argument("--serial", action="store_true", help="run in this process, no workers")
    g.add_argument("--report", metavar="DIR", default=None,
                   help="write the report page (histograms, limits, influences) into DIR")
    g.add_argument("--force", action="store_true",
                   help="let --report replace a directory holding files cranksynth did not write")
    g.add_argument("--json", metavar="PATH", default=None, help="write the study as JSON ('-' = stdout)")
    g.add_argument("--quiet", action="store_true", help="no progress or summary output")
