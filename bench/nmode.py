"""The cost of N modes: orbit solves against N = 1..12, and the N = 4 vs N = 1 frequency response.

The targets: an N = 4 response at most 8x the N = 1 response on the same range;
the orbit cost against N printed for N = 1..12 (bench/README.md). In one run:

1. the orbit table: for a Table 6.1 case (default 5) as the Galerkin rod with
   N = 1..12 modes (``cs.Design(..., modes=N)``; N = 1 with variant "galerkin",
   the same equations family) at a couple of speeds, the median wall time of

   * warm: ``cs.periodic_orbit(d, W, guess=nb)``, nb the orbit at W (1 + 1e-3);
   * cold: ``cs.periodic_orbit(d, W)`` (the model's linear-response guess);

   timed as bench/orbits.py does (``time.perf_counter``, garbage collector off
   during a repeat); the first solve of each N (which loads, or with an empty
   cache compiles, the model's native code and builds its mesh functions) is
   timed apart as "setup";
2. the frequency response over Omega = 0.3 .. 5 for N = 1 and N = 4 (and the
   other ``--response-modes``), ``cs.frequency_response(d, omega=(0.3, 5))``,
   the repeats interleaved (N = 1, N = 4, N = 1, ...) so that both see the same
   machine load, medians and their ratio (target <= 8). The single-mode printed
   equation (4.21), what bench/auto_vs_cranksynth.py times, is shown beside.

Run from the repository root::

    python bench/nmode.py                        # ~1 min
    python bench/nmode.py --case 8 --omegas 0.5,0.95,1.5 --repeats 50
    python bench/nmode.py --response-modes 1,2,4,8 --json bench/out/nmode.json
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import cranksynth as cs
from cranksynth.core._compile import cache_dir

try:
    from bench.orbits import fresh_cache
except ImportError:  # run as a script from anywhere
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from orbits import fresh_cache


def timed(fn, repeats: int) -> tuple[float, list[float], object]:
    """Median wall time [s] of ``fn()`` over ``repeats`` calls, the times, the last result."""
    times, out = [], None
    gc_was = gc.isenabled()
    for _ in range(max(1, repeats)):
        gc.disable()
        t0 = time.perf_counter()
        out = fn()
        t1 = time.perf_counter()
        if gc_was:
            gc.enable()
        times.append(t1 - t0)
    return statistics.median(times), times, out


def design(case: int, modes: int, variant: str = "galerkin"):
    xi, S, mu2, mu3, mu4 = cs.TABLE_6_1[case]
    return cs.Design(S=S, xi=xi, mu2=mu2, mu3=mu3, mu4=mu4, modes=modes, variant=variant)


def orbit_table(case: int, omegas: list[float], modes: list[int], repeats: int,
                repeats_cold: int) -> list[dict]:
    rows = []
    print(f"Orbit cost against N: Table 6.1 case {case}, Galerkin rod, ncol 4, automatic ntst; "
          f"medians of {repeats} warm / {repeats_cold} cold solves")
    hdr = (f"{'N':>3} {'n':>3} {'setup':>8} |" + "".join(
        f" {'W=' + format(w, 'g'):>8} {'ntst':>4} {'warm':>8} {'cold':>8} {'it w/c':>6} {'amp':>10} |"
        for w in omegas))
    print(hdr)
    print("-" * len(hdr))
    for N in modes:
        d = design(case, N)
        t0 = time.perf_counter()
        cs.periodic_orbit(d, omegas[0])
        setup = time.perf_counter() - t0
        row = {"modes": N, "n": d.model.n, "setup_s": setup, "speeds": []}
        line = f"{N:>3} {d.model.n:>3} {setup:>7.2f}s |"
        for w in omegas:
            nb = cs.periodic_orbit(d, w * (1 + 1e-3))
            cs.periodic_orbit(d, w, guess=nb)                      # this mesh's functions built
            t_w, _, o_w = timed(lambda d=d, w=w, nb=nb: cs.periodic_orbit(d, w, guess=nb), repeats)
            t_c, _, o_c = timed(lambda d=d, w=w: cs.periodic_orbit(d, w), repeats_cold)
            row["speeds"].append({"omega": w, "ntst": o_c.ntst, "warm_ms": 1e3 * t_w, "cold_ms": 1e3 * t_c,
                                  "newton_warm": o_w.iterations, "newton_cold": o_c.iterations,
                                  "amplitude": o_c.amplitude_fast, "stable": bool(o_c.stable)})
            line += (f" {'':>8} {o_c.ntst:>4} {1e3 * t_w:>6.2f}ms {1e3 * t_c:>6.2f}ms "
                     f"{o_w.iterations:>3}/{o_c.iterations:<2} {o_c.amplitude_fast:>10.3e} |")
        rows.append(row)
        print(line, flush=True)
    print("-" * len(hdr))
    for j, w in enumerate(omegas):
        first, last = rows[0]["speeds"][j], rows[-1]["speeds"][j]
        print(f"W={w:g}: N={rows[-1]['modes']} / N={rows[0]['modes']} "
              f"warm x{last['warm_ms'] / first['warm_ms']:.1f}, "
              f"cold x{last['cold_ms'] / first['cold_ms']:.1f}; " + ", ".join(
                  f"N={r['modes']} x{r['speeds'][j]['warm_ms'] / first['warm_ms']:.1f}" for r in rows[1:]))
    return rows


def response_table(case: int, omega: tuple[float, float], modes: list[int], repeats: int) -> dict:
    systems = [(f"N={N}", design(case, N)) for N in modes]
    systems.insert(1 if modes and modes[0] == 1 else 0, ("N=1 printed", design(case, 1, "printed")))
    first = {}
    for label, d in systems:                                   # first calls: functions built or loaded
        t0 = time.perf_counter()
        cs.frequency_response(d, omega=omega)
        first[label] = time.perf_counter() - t0
    times: dict[str, list[float]] = {label: [] for label, _ in systems}
    result = {}
    for _ in range(max(1, repeats)):                           # interleaved: same load for all
        for label, d in systems:
            t, _, br = timed(lambda d=d: cs.frequency_response(d, omega=omega), 1)
            times[label].append(t)
            result[label] = br
    out = {"omega": list(omega), "case": case, "repeats": repeats, "curves": {}}
    print(f"\nFrequency response over Omega {omega[0]:g}..{omega[1]:g}, case {case}: medians of {repeats} "
          "interleaved repeats (first call apart)")
    base = statistics.median(times["N=1"]) if "N=1" in times else float("nan")
    for label, _ in systems:
        br = result[label]
        t = statistics.median(times[label])
        sp = ", ".join(f"{p.kind} {p.omega:.7f}" for p in br.special_points)
        out["curves"][label] = {"median_s": t, "times_s": times[label], "first_s": first[label],
                                "points": len(br), "steps": br.steps, "complete": bool(br.complete),
                                "special_points": [[p.kind, p.omega] for p in br.special_points],
                                "ratio_to_N1": t / base}
        print(f"  {label:<12} {t:7.3f} s (first {first[label]:6.2f} s), x{t / base:5.2f} of N=1, "
              f"{len(br):>4} points, complete {br.complete}: {sp}")
    if "N=4" in times and "N=1" in times:
        r = statistics.median(times["N=4"]) / base
        per_point = (statistics.median(times["N=4"]) / len(result["N=4"])) / (base / len(result["N=1"]))
        out["ratio_4_1"] = r
        out["ratio_4_1_per_point"] = per_point
        print(f"N=4 / N=1 (Galerkin, same range): x{r:.2f} (target <= 8); per branch point x{per_point:.2f}")
        if "N=1 printed" in times:
            rp = statistics.median(times["N=4"]) / statistics.median(times["N=1 printed"])
            out["ratio_4_1_printed"] = rp
            print(f"N=4 / N=1 printed eq. (4.21): x{rp:.2f}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", type=int, default=5, help="Table 6.1 case [5]")
    ap.add_argument("--omegas", default="0.5,1.5", help="speeds of the orbit table [0.5,1.5]")
    ap.add_argument("--modes", default="1-12", help="N of the orbit table [1-12]")
    ap.add_argument("--repeats", type=int, default=30, help="warm repeats per orbit [30]")
    ap.add_argument("--repeats-cold", type=int, default=10, help="cold repeats per orbit [10]")
    ap.add_argument("--response-modes", default="1,4", help="N of the response table [1,4]")
    ap.add_argument("--response-range", default="0.3,5", help="Omega range of the responses [0.3,5]")
    ap.add_argument("--repeats-response", type=int, default=5, help="repeats per response [5]")
    ap.add_argument("--no-orbits", action="store_true", help="only the response table")
    ap.add_argument("--fresh-cache", action="store_true",
                    help="use an empty native-code cache, so 'setup' and 'first' include compiling")
    ap.add_argument("--json", type=Path, default=None, help="also write all numbers to this JSON file")
    args = ap.parse_args(argv)
    with fresh_cache(args.fresh_cache):
        return _run(args)


def _ints(s: str) -> list[int]:
    """'1-12' or '1,2,4' as a list."""
    out = []
    for part in s.split(","):
        a, _, b = part.partition("-")
        out += range(int(a), int(b or a) + 1)
    return out


def _run(args) -> int:
    load0 = os.getloadavg()
    lib = sorted(p.name for p in cache_dir().glob("*.so")) if cache_dir().exists() else []
    print(f"{time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()}, {os.cpu_count()} cpus; load "
          f"{load0[0]:.2f}; native-code cache {cache_dir()} ({len(lib)} libraries)\n")
    orbits = [] if args.no_orbits else orbit_table(args.case, [float(w) for w in args.omegas.split(",")],
                                                    _ints(args.modes), args.repeats, args.repeats_cold)
    lo, hi = (float(x) for x in args.response_range.split(","))
    resp = response_table(args.case, (lo, hi), _ints(args.response_modes), args.repeats_response)
    load1 = os.getloadavg()
    print(f"\nload (1-min average): {load0[0]:.2f} at start, {load1[0]:.2f} at end")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"orbits": orbits, "response": resp,
                                         "load": [load0[0], load1[0]], "cached_libraries": len(lib)},
                                        indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
