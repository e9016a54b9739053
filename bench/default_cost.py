"""The default model's cost: orbits and responses of the exact rod, N = 1..3, against "printed".

The target: an orbit and a frequency response of the reduced exact rod (the default
model, :mod:`cranksynth.rod.exact`) cost at most 3x those of variant "printed" (4.21).
In one process, Table 6.1 case 5 (S = 0.5, xi = 0.01, mu2 = 0.02) as the printed form and
as the exact rod of each N in ``--modes``, every kernel compiled and loaded first:

1. orbits: cold ``cs.periodic_orbit`` (the model's linear-response guess) at each of
   ``--omegas``; per round and cell the median CPU time of ``--solves`` solves, the forms
   alternating within each round; the median over ``--rounds`` rounds and its ratio to the
   printed form's (the median of the rounds' ratios, with their range);
2. responses: ``cs.frequency_response(d, omega=(0.3, 3))`` once per form per round, the
   forms alternating; median CPU time over the rounds and the ratio as for the orbits;
3. where the time goes: per orbit the mesh intervals and the linearizations (the start
   and the Newton iterates, ``len(orbit.residuals)``), per response its points, and for the
   staged exact rod (N >= 2) the CPU time of its compiled stage blocks within one response
   (``ColumnStageBlocks``, timed by wrapping its call after the timed rounds).

CPU time is the process's (``time.process_time``): the machine may be shared, and the
load average is printed at the start and the end.  Run from the repository root::

    python bench/default_cost.py                      # 20 s at load 3, 2-3 minutes at load 14
    python bench/default_cost.py --rounds 7 --json bench/out/default_cost.json
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import cranksynth as cs
from cranksynth.rod import reduced_model

try:
    from bench.exact_rod import design, label, modes, write_json
except ImportError:  # run as a script from anywhere
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from exact_rod import design, label, modes, write_json

RANGE = (0.3, 3.0)


def cpu(fn) -> tuple[float, object]:
    """CPU time [s] of ``fn()`` and its result."""
    c0 = time.process_time()
    out = fn()
    return time.process_time() - c0, out


def load() -> str:
    return " ".join(f"{v:.1f}" for v in os.getloadavg())


def ratios(times: dict, keys: list, base) -> dict:
    """Per form: (median CPU, median of the rounds' ratios to ``base``, min, max ratio)."""
    out = {}
    for k in keys:
        r = [t / b for t, b in zip(times[k], times[base], strict=True)]
        out[k] = (statistics.median(times[k]), statistics.median(r), min(r), max(r))
    return out


def stage_share(d: cs.Design) -> tuple[float, float, int]:
    """(response CPU, CPU in the model's stage blocks, stage points evaluated) of one response."""
    call = reduced_model.ColumnStageBlocks.__call__
    acc = [0.0, 0]

    def timed(self, t, x, p):
        c0 = time.process_time()
        out = call(self, t, x, p)
        acc[0] += time.process_time() - c0
        acc[1] += len(t)
        return out

    reduced_model.ColumnStageBlocks.__call__ = timed
    try:
        total, _ = cpu(lambda: cs.frequency_response(d, omega=RANGE))
    finally:
        reduced_model.ColumnStageBlocks.__call__ = call
    return total, acc[0], acc[1]


def timed_rounds(designs: dict, omegas: list[float], rounds: int, solves: int) -> tuple[dict, dict]:
    """CPU times [s] per round: orbits by (N, omega) (each the median of ``solves`` solves) and
    responses by N, the forms alternating within every round."""
    orbit: dict = {(N, om): [] for N in designs for om in omegas}
    response: dict = {N: [] for N in designs}
    for _ in range(max(1, rounds)):
        for om in omegas:
            for N, d in designs.items():
                solve = lambda d=d, om=om: cs.periodic_orbit(d, omega=om)  # noqa: E731
                times = [cpu(solve)[0] for _ in range(max(1, solves))]
                orbit[(N, om)].append(statistics.median(times))
        for N, d in designs.items():
            response[N].append(cpu(lambda d=d: cs.frequency_response(d, omega=RANGE))[0])
    return orbit, response


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", default="1,2,3", help="the exact rod's N (comma separated)")
    ap.add_argument("--omegas", default="0.5,1.2,1.5,2.5")
    ap.add_argument("--rounds", type=int, default=5, help="alternating rounds (>= 1; medians over them)")
    ap.add_argument("--solves", type=int, default=5, help="orbit solves per cell and round (their median)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    keys = [None] + modes(a.modes)
    omegas = [float(w) for w in a.omegas.split(",") if w]
    out: dict = {"load_start": os.getloadavg()}
    print(f"load average {load()}", flush=True)
    designs = {N: design(N) for N in keys}
    info: dict = {}
    for N in keys:                  # compiled and loaded, and the orbits' mesh and linearizations
        for om in omegas:
            o = cs.periodic_orbit(designs[N], omega=om)
            info[(N, om)] = (len(o.mesh_h), len(o.residuals))
        info[N] = len(cs.frequency_response(designs[N], omega=RANGE).omega)
    orbit, response = timed_rounds(designs, omegas, a.rounds, a.solves)

    print(f"\n1. cold orbits, CPU [ms], median of {a.rounds} rounds (each the median of {a.solves} solves),"
          " ratio to printed (median of the rounds', range); intervals / linearizations")
    out["orbits"] = []
    for om in omegas:
        r = ratios({N: orbit[(N, om)] for N in keys}, keys, None)
        cells = []
        for N in keys:
            t, q, lo, hi = r[N]
            ntst, lin = info[(N, om)]
            cells.append(f"{label(N)} {t * 1e3:6.2f} ({q:4.1f}x {lo:4.1f}-{hi:4.1f}) {ntst}/{lin}")
            out["orbits"].append({"omega": om, "N": N, "cpu_ms": t * 1e3, "ratio": q, "ratio_min": lo,
                                  "ratio_max": hi, "intervals": ntst, "linearizations": lin})
        print(f"  Omega {om:4.2f}: " + "   ".join(cells), flush=True)

    print(f"\n2. frequency response over {RANGE[0]}..{RANGE[1]}, CPU [s], median of {a.rounds} rounds,"
          " ratio to printed (median of the rounds', range); points")
    r = ratios(response, keys, None)
    out["responses"] = []
    for N in keys:
        t, q, lo, hi = r[N]
        out["responses"].append({"N": N, "cpu_s": t, "ratio": q, "ratio_min": lo, "ratio_max": hi,
                                 "points": info[N]})
        print(f"  {label(N)}: {t:.3f} s ({q:.2f}x, {lo:.2f}-{hi:.2f}), {info[N]} points", flush=True)

    staged = [N for N in keys if N is not None and N >= reduced_model.STAGED_MIN_MODES]
    if staged:
        print("\n3. the staged exact rod's compiled stage blocks in one response: CPU [s], share, us a point")
        out["stage_blocks"] = []
        for N in staged:
            total, blocks, points = stage_share(designs[N])
            out["stage_blocks"].append({"N": N, "response_cpu_s": total, "stage_cpu_s": blocks,
                                        "points": points})
            print(f"  {label(N)}: {blocks:.3f} of {total:.3f} s ({blocks / total:.0%}), {points} points, "
                  f"{blocks / points * 1e6:.2f} us a point", flush=True)
    print(f"\nload average {load()}")
    if a.json:
        write_json(a.json, {**out, "load_end": os.getloadavg()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
