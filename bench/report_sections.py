"""Where a warm default report spends its CPU: each section of ``run_study`` and the figures.

Runs the default study's report (``cranksynth report --out DIR``: the default exact rod
with N = 3 modes) in fresh processes with the kernel cache as it is (run one report first
so that it is full), and prints per run the CPU time (``time.process_time``: this process
and its threads) of each section of ``cranksynth.study.runner.SECTIONS``, of writing the
report (its figures, the page, data.json) and of the whole, then the medians.  With
``--code DIR`` the runs alternate between this checkout and DIR (another checkout, a
baseline), so that both see the same load; the load average is printed before each run
(the machine may be shared: CPU times are the steadier numbers).  Run from the repository
root::

    python bench/report_sections.py                         # 3 runs of this checkout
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
import json, sys, time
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
R.SECTIONS[:] = [(n, t, w, timed(n, f), r) for n, t, w, f, r in R.SECTIONS]
t0 = time.process_time()
res = R.run_study(progress=False)
t1 = time.process_time()
write_report(res, sys.argv[1], force=True)
cpu["write"] = time.process_time() - t1
cpu["total"] = time.process_time() - t0
print(json.dumps(cpu))
"""


def run_once(code: Path, out: Path) -> dict:
    """CPU seconds by section of one warm report computed by the cranksynth at ``code``."""
    env = dict(os.environ, PYTHONPATH=str(code))
    proc = subprocess.run([sys.executable, "-c", RUN, str(out)], env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"the report failed (exit {proc.returncode}): {proc.stderr.strip()[-400:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs of each checkout (default 3)")
    ap.add_argument("--code", default=None, help="another checkout, run alternately with this one")
    args = ap.parse_args()
    if args.runs < 1:
        raise SystemExit("--runs: an integer >= 1")
    codes = [Path(__file__).resolve().parents[1]] + ([Path(args.code).resolve()] if args.code else [])
    times: dict[Path, list[dict]] = {c: [] for c in codes}
    with tempfile.TemporaryDirectory(prefix="report_sections_") as tmp:
        for i in range(args.runs):
            for j, code in enumerate(codes):
                load = " ".join(f"{v:.2f}" for v in os.getloadavg())
                t = run_once(code, Path(tmp) / f"r{i}_{j}")
                times[code].append(t)
                print(f"{code} run {i + 1} (load {load}): "
                      + ", ".join(f"{k} {v:.2f}" for k, v in t.items()), flush=True)
    names = list(times[codes[0]][0])
    print(f"\nmedian CPU [s] of {args.runs} run(s)")
    print("section".ljust(14) + "".join(str(c)[-24:].rjust(26) for c in codes))
    for k in names:
        print(k.ljust(14) + "".join(f"{statistics.median(r[k] for r in times[c]):26.2f}" for c in codes))


if __name__ == "__main__":
    main()
