"""`cranksynth report`: a study run and written as an HTML report."""

from __future__ import annotations

import argparse
import sys

from cranksynth._util import outdir
from cranksynth.cli.common import one_line

#: The command's name, its help line and the examples of its --help.
NAME = "report"
HELP = ("run a study (default: the embedded one) and write an HTML report with figures "
        "and data.json")
EXAMPLES = ["cranksynth report --out report",
            "cranksynth report my_rod.toml --out my_report",
            "cranksynth report examples/band_design.toml --out band_report   # a design problem"]


def run(args: argparse.Namespace) -> int:
    import time

    from cranksynth.report import write_report
    from cranksynth.study import load_study_file, run_study

    t0 = time.perf_counter()
    # a refused --out, like a malformed file, fails before the study runs
    outdir.check_output_dir(args.out, force=args.force)
    spec, problem = (None, None) if args.file is None else load_study_file(args.file)
    res = run_study(spec, quick=args.quick, progress=not args.quiet, problem=problem,
                    source=args.file or "default study", jobs=args.jobs)
    path = write_report(res, args.out, force=args.force, jobs=args.jobs)
    if not args.quiet:
        n = len([f for f in path.parent.iterdir() if f.suffix == ".png"])
        print(f"report written: {path} ({n} figures, data.json) in {time.perf_counter() - t0:.1f} s")
    if args.verbose:
        for msg in res.failures:            # the full messages, iteration histories included
            print(f"cranksynth: detail: {one_line(msg)}", file=sys.stderr)
    if res.incomplete:
        # the verdict at the operating speed, or an optimization the study asked for, is missing
        what = "; ".join(res.incomplete)
        print(f"cranksynth: numerical failure: {what} (the report shows what was computed)",
              file=sys.stderr)
        return 1
    if not args.quiet:
        for name, d in res.data.items():
            if isinstance(d, dict) and d.get("reason"):
                print(f"cranksynth: note: section {name} not computed: {one_line(d['reason'])}",
                      file=sys.stderr)
    return 0


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", nargs="?", default=None, metavar="STUDY_OR_PROBLEM.toml",
                   help="a study file (tables rod/design, response, operating, ...; see "
                        "docs/getting-started.md) or a design-problem file (as for `optimize`); "
                        "default: the embedded default study")
    p.add_argument("--out", default="report", metavar="DIR",
                   help="report directory [report]: new, empty, or a previous cranksynth report "
                        "(replaced atomically); anything else is refused before the study runs")
    p.add_argument("--force", action="store_true",
                   help="replace --out even if it holds files cranksynth did not write (never the "
                        "working, home or root directory or their parents)")
    p.add_argument("--quick", action="store_true", help="reduced grids (a fast check of the pipeline)")
    p.add_argument("--jobs", type=int, choices=(1, 2), default=None,
                   help="processes the study's sections and the figures run on (default: 2 where "
                        "two CPUs are available; the same numbers, to rounding)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.add_argument("--verbose", action="store_true",
                   help="print the full message of each section that could not be computed (with its "
                        "iteration history; the page gives one line)")
