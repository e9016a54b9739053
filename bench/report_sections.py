"""Where a warm default report spends its CPU: each section of ``run_study`` and the figures.

Runs the default study's report (``cranksynth report --out DIR``: the default exact rod
with N = 3 modes) in fresh processes with the kernel cache as it is (run one report first
so that it is full), and prints per run the CPU time (``time.process_time``: this process
and its threads) of each section of ``cranksynth.study.runner.SECTIONS`` and, for the whole
study (``study``), writing the report (``write``: its figures, the page, data.json) and the
whole (``total``), the CPU of the process and its children (``resource.getrusage``) and the
wall-clock times (``study wall``, ``wall``).  ``--jobs`` runs ``run_study(jobs=...)``: with
``jobs=2`` the sections of ``runner.CONCURRENT`` run in a second process, so the sections'
own times are given for ``jobs=1`` only.  With ``--code DIR`` the runs alternate between
this checkout (each of its ``--jobs``) and DIR (another checkout, a baseline, one process),
so that all see the same load; the load average is printed before each run (the machine
may be shared: CPU times are the steadier numbers).  Run from the repository root::

    python bench/report_sections.py                         # 3 runs of jobs=1 and jobs=2
    python bench/report_sections.py --runs 3 --code /path/to/other/checkout

The report directories it writes are removed at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

#: One warm report, timed section by section (the sections' CPU from ``time.process_time``
#: around each function of SECTIONS; "write" is ``write_report``: figures, page, data.json).
RUN = """\
import inspect, json, resource, sys, time
import cranksynth.study.runner as R
from cranksynth.report import write_report
cpu = {}
def timed(name, fn):
    def section(run):
        t0 = time.process_time()
        try:
            return fn(run)
        finally:
            cpu[name] = time.process_time() - t0
    return section
def used():
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime
R.SECTIONS[:] = [(n, t, w, timed(n, f), r) for n, t, w, f, r in R.SECTIONS]
jobs = int(sys.argv[2])
kw = {"jobs": jobs} if "jobs" in inspect.signature(R.run_study).parameters else {}
if jobs != 1 and not kw:
    raise SystemExit("this checkout's run_study runs on one process only")
w0, c0 = time.perf_counter(), used()
res = R.run_study(progress=False, **kw)
w1, c1 = time.perf_counter(), used()
write_report(res, sys.argv[1], force=True)
w2, c2 = time.perf_counter(), used()
if jobs != 1:
    cpu = {}                # the second process's sections are timed there, not here
cpu.update({"study": c1 - c0, "write": c2 - c1, "total": c2 - c0, "study wall": w1 - w0, "wall": w2 - w0})
print(json.dumps(cpu))
"""


def run_once(code: Path, out: Path, jobs: int = 1) -> dict:
    """CPU seconds by section of one warm report computed by the cranksynth at ``code`` on
    ``jobs`` processes (the sections only with ``jobs=1``), and its totals."""
    env = dict(os.environ, PYTHONPATH=str(code))
    proc = subprocess.run([sys.executable, "-c", RUN, str(out), str(jobs)], env=env, capture_output=True,
                          text=True)
    if proc.returncode != 0:
        raise SystemExit(f"the report failed (exit {proc.returncode}): {proc.stderr.strip()[-400:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs of each checkout (default 3)")
    ap.add_argument("--code", default=None, help="another checkout, run alternately with this one (jobs=1)")
    ap.add_argument("--jobs", default="1,2", help="run_study's jobs for this checkout, comma-separated "
                    "(default 1,2)")
    args = ap.parse_args()
    if args.runs < 1:
        raise SystemExit("--runs: an integer >= 1")
    try:
        jobs = [int(j) for j in args.jobs.split(",")]
    except ValueError:
        raise SystemExit("--jobs: 1, 2 or 1,2") from None
    if not jobs or any(j not in (1, 2) for j in jobs):
        raise SystemExit("--jobs: 1, 2 or 1,2")
    here = Path(__file__).resolve().parents[1]
    configs = [(here, j) for j in jobs] + ([(Path(args.code).resolve(), 1)] if args.code else [])
    times: dict[tuple, list[dict]] = {c: [] for c in configs}
    with tempfile.TemporaryDirectory(prefix="report_sections_") as tmp:
        for i in range(args.runs):
            for j, (code, n) in enumerate(configs):
                load = " ".join(f"{v:.2f}" for v in os.getloadavg())
                t = run_once(code, Path(tmp) / f"r{i}_{j}", n)
                times[(code, n)].append(t)
                print(f"{code} jobs={n} run {i + 1} (load {load}): "
                      + ", ".join(f"{k} {v:.2f}" for k, v in t.items()), flush=True)
    names = list(dict.fromkeys(k for c in configs for r in times[c] for k in r))
    print(f"\nmedian [s] of {args.runs} run(s): CPU (this process and its children), wall where named")
    print("".ljust(14) + "".join(f"{str(c)[-16:]} jobs={n}".rjust(26) for c, n in configs))
    for k in names:
        cells = []
        for c in configs:
            vals = [r[k] for r in times[c] if k in r]
            cells.append(f"{statistics.median(vals):26.2f}" if vals else "-".rjust(26))
        print(k.ljust(14) + "".join(cells))


if __name__ == "__main__":
    main()
