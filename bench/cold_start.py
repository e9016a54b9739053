"""A first run against a warm one: the default study's report with an empty kernel cache and with a full one.

Runs ``cranksynth report --out DIR`` (the default study, the exact rod of 3 modes) in
fresh processes, alternately

* cold: ``CRANKSYNTH_CACHE`` a new empty directory, so every compiled kernel is
  generated and compiled by this run;
* warm: ``CRANKSYNTH_CACHE`` a directory filled by one untimed run beforehand;

and prints per run the wall time, the CPU time of the process and all its children
(the C compilers included), the compilers' CPU alone and the stall: the wall time the
numerics spent inside ``cranksynth.core._compile.compiled`` (waiting for a compiler, or
loading a cached library), then the medians and the ratios cold/warm, with the load
average before and after (the machine may be shared: CPU times are
the steadier numbers; the wall-time ratio is what a user waits).  Run from the
repository root::

    python bench/cold_start.py                      # 3 cold and 3 warm runs
    python bench/cold_start.py --runs 5 --jobs 1    # one background compiler thread
    python bench/cold_start.py --code /path/to/other/checkout   # the same against other code
    python bench/cold_start.py --runs 1 --waits     # and where the numerics waited

Every temporary directory it makes (caches, report directories) is removed at the end.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


#: The report command, with the wall time spent inside ``_compile.compiled`` (the
#: numerics waiting for a compiler, or loading a library) written to stderr at exit.
CLI = """\
import atexit, resource, sys, time
import cranksynth.core._compile as C
orig, stall, waits = C.compiled, [0.0], []
def timed(f, *args):
    t0 = time.perf_counter()
    try:
        return orig(f, *args)
    finally:
        dt = time.perf_counter() - t0
        stall[0] += dt
        if dt > 0.1:
            waits.append(f"{f.name()}:{dt:.2f}")
for m in list(sys.modules.values()):
    if getattr(m, "compiled", None) is orig:
        m.compiled = timed
def report():
    cc = resource.getrusage(resource.RUSAGE_CHILDREN)
    print(f"cold_start_stall={stall[0]:.3f}", file=sys.stderr)
    print(f"cold_start_cc={cc.ru_utime + cc.ru_stime:.3f}", file=sys.stderr)
    print(f"cold_start_waits={' '.join(waits)}", file=sys.stderr)
atexit.register(report)
from cranksynth.cli import main
sys.exit(main())
"""


def run_report(cache: Path, out: Path, code: Path,
               jobs: int | None) -> tuple[float, float, float, float, str]:
    """(wall, CPU, compilers' CPU, stall) seconds of one ``cranksynth report`` process and its
    waits: CPU with the compilers, the compilers' CPU alone (the process's waited children),
    stall the wall time its numerics spent in ``_compile.compiled``, waits each call of it
    longer than 0.1 s (``name:seconds``, in order)."""
    env = dict(os.environ, CRANKSYNTH_CACHE=str(cache), PYTHONPATH=str(code))
    env.pop("CRANKSYNTH_JIT", None)
    if jobs is not None:
        env["CRANKSYNTH_COMPILE_JOBS"] = str(jobs)
    c0, t0 = _children_cpu(), time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", CLI, "report", "--out", str(out)], env=env,
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if proc.returncode != 0:
        raise SystemExit(f"cranksynth report failed (exit {proc.returncode}): {proc.stderr.strip()[-400:]}")

    def value(name: str) -> str:
        return [line.split("=", 1)[1] for line in proc.stderr.splitlines()
                if line.startswith(f"cold_start_{name}=")][-1]

    return wall, cpu, float(value("cc")), float(value("stall")), value("waits")


def _load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="cold and warm runs each (default 3)")
    ap.add_argument("--jobs", type=int, default=None, help="CRANKSYNTH_COMPILE_JOBS (default: cranksynth's)")
    ap.add_argument("--waits", action="store_true",
                    help="print each wait of the numerics for a kernel longer than 0.1 s (kernel:seconds)")
    ap.add_argument("--code", default=str(Path(__file__).resolve().parents[1]),
                    help="checkout whose cranksynth runs (default: this one)")
    args = ap.parse_args()
    if args.runs < 1:
        raise SystemExit("--runs must be at least 1")
    code = Path(args.code).resolve()
    root = Path(tempfile.mkdtemp(prefix="cranksynth-cold-"))
    try:
        warm_cache = root / "warm-cache"
        print(f"code {code}, load average {_load()}; filling the warm cache ...", flush=True)
        run_report(warm_cache, root / "fill", code, args.jobs)
        cold, warm = [], []
        print(f"{'run':<8}{'wall [s]':>10}{'cpu [s]':>10}{'cc cpu [s]':>12}{'stall [s]':>11}"
              f"{'load (1 min)':>14}")
        for i in range(args.runs):
            for kind, rows in (("cold", cold), ("warm", warm)):
                cache = root / f"cold-cache-{i}" if kind == "cold" else warm_cache
                w, c, cc, st, waits = run_report(cache, root / f"{kind}-{i}", code, args.jobs)
                rows.append((w, c, cc, st))
                print(f"{kind:<8}{w:>10.2f}{c:>10.2f}{cc:>12.2f}{st:>11.2f}{os.getloadavg()[0]:>14.2f}",
                      flush=True)
                if args.waits and waits:
                    print(f"    waits [s]: {waits}", flush=True)
        mw = [statistics.median(r[j] for r in cold) / statistics.median(r[j] for r in warm) for j in (0, 1)]
        for kind, rows in (("cold", cold), ("warm", warm)):
            print(f"median {kind}: wall {statistics.median(r[0] for r in rows):.2f} s, "
                  f"cpu {statistics.median(r[1] for r in rows):.2f} s, "
                  f"compilers' cpu {statistics.median(r[2] for r in rows):.2f} s, "
                  f"stall {statistics.median(r[3] for r in rows):.2f} s")
        print(f"cold/warm (medians): wall {mw[0]:.2f}, cpu {mw[1]:.2f}; load average now {_load()}")
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
