"""Periodic-orbit solve times: cranksynth collocation vs a scipy shooting reference.

The targets (docs/validation.md): a periodic orbit from a nearby guess in
<= 1 ms, a cold one (no guess) in <= 10 ms in the worst case over the 27
Table 6.1 cases at 20 speeds each (fold regions included) with no failure,
and multipliers that agree with a tight-tolerance shooting solution to 1e-8.
This script measures them, in one run, beside the independent scipy
implementation of tests/reference.py (DOP853 on the state and variational
equations, rtol 1e-12, atol 1e-14), timed the same way; then the cold grid;
then user models of 4 and 8 states (tests/test_models.py); then the orbit cost
against the number of modes N = 1..12 of the Galerkin rod (bench/nmode.py,
which also times the N = 4 against the N = 1 frequency response).

What is timed (``time.perf_counter``, garbage collector off during a
repeat, median over the repeats):

* warm: ``cs.periodic_orbit(d, W, guess=orb)`` with ``orb`` the orbit at
  ``W (1 + 1e-3)``; the reference: ``shooting_orbit(d, W, x0_guess=x0)``
  with ``x0`` the shooting orbit at the same neighbour.
* cold: ``cs.periodic_orbit(d, W)`` (linear-response start; a ramp in Omega
  from below and above where it fails; a simulation last) and
  ``shooting_orbit(d, W)`` (linear-response start).
* the cold grid: every Table 6.1 case at 12 speeds over 0.3..3 and 8 in the
  fold region 0.90..1.0, the median of ``--repeats-grid`` cold solves each;
  the worst and any failure are printed.
* cold+amp: the cold solve plus the refined amplitude (``orb.amplitude``,
  computed lazily), because the reference always computes its amplitude
  (a dense max |v| search); compare the reference with this column too.

The first call in a process loads (or, with an empty cache, compiles) the
native code of the collocation interval function (cranksynth/core/_compile.py),
and the first solve on each mesh size builds its mapped function; both are
timed once and reported separately, then every configuration is solved once
untimed before its repeats.

Run from the repository root::

    python bench/orbits.py                       # ~30 s on one core
    python bench/orbits.py --cases 5 --omegas 0.5,1.5 --repeats 100
    python bench/orbits.py --fresh-cache         # include the C compile in "first call"
    python bench/orbits.py --json bench/out/orbits.json
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def timed(fn, repeats: int) -> tuple[float, object]:
    """Median wall time [s] of ``fn()`` over ``repeats`` calls, and the last result."""
    wall, _, out = timed_cpu(fn, repeats)
    return wall, out


def timed_cpu(fn, repeats: int) -> tuple[float, float, object]:
    """Median wall and process CPU time [s] of ``fn()`` over ``repeats`` calls, and the last
    result (on a loaded machine the CPU time is the one to compare with a target)."""
    walls, cpus = [], []
    out = None
    gc_was = gc.isenabled()
    for _ in range(repeats):
        gc.disable()
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        t1, c1 = time.perf_counter(), time.process_time()
        if gc_was:
            gc.enable()
        walls.append(t1 - t0)
        cpus.append(c1 - c0)
    return statistics.median(walls), statistics.median(cpus), out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="1,5,8", help="Table 6.1 cases [1,5,8]")
    ap.add_argument("--omegas", default="0.5,0.95,1.5,2.0,2.8", help="speeds Omega [0.5,0.95,1.5,2.0,2.8]")
    ap.add_argument("--repeats", type=int, default=200, help="repeats of a warm solve [200]")
    ap.add_argument("--repeats-cold", type=int, default=60, help="repeats of a cold solve [60]")
    ap.add_argument("--repeats-ref", type=int, default=7, help="repeats of each reference solve [7]")
    ap.add_argument("--repeats-grid", type=int, default=3, help="repeats of each cold-grid solve [3]")
    ap.add_argument("--no-grid", action="store_true", help="skip the cold grid and the user models")
    ap.add_argument("--no-modes", action="store_true", help="skip the orbit cost against N modes")
    ap.add_argument("--modes-case", type=int, default=5, help="Table 6.1 case of the N-modes table [5]")
    ap.add_argument("--modes-omegas", default="0.5,1.5", help="speeds of the N-modes table [0.5,1.5]")
    ap.add_argument("--fresh-cache", action="store_true",
                    help="use an empty native-code cache, so the first call includes compiling")
    ap.add_argument("--json", default=None, help="also write all numbers to this JSON file")
    args = ap.parse_args(argv)

    with fresh_cache(args.fresh_cache):
        return _run(args)


@contextlib.contextmanager
def fresh_cache(enabled: bool = True):
    """With ``enabled``, an empty native-code cache (CRANKSYNTH_CACHE) for the block,
    removed afterwards, so that first calls include compiling; else nothing."""
    if not enabled:
        yield
        return
    before = os.environ.get("CRANKSYNTH_CACHE")
    with tempfile.TemporaryDirectory(prefix="cranksynth-bench-") as tmp:
        os.environ["CRANKSYNTH_CACHE"] = tmp
        try:
            yield
        finally:
            # the variable must not name the directory just removed
            if before is None:
                os.environ.pop("CRANKSYNTH_CACHE", None)
            else:
                os.environ["CRANKSYNTH_CACHE"] = before


def _run(args) -> int:
    sys.path.insert(0, str(ROOT / "tests"))
    sys.path.insert(0, str(ROOT))

    t0 = time.perf_counter()
    import cranksynth as cs
    from cranksynth.core import floquet
    from cranksynth.core._compile import cache_dir
    t_import = time.perf_counter() - t0
    from reference import shooting_orbit

    cached = sorted(p.name for p in cache_dir().glob("interval_*.so")) if cache_dir().exists() else []
    cases = [int(c) for c in args.cases.split(",")]
    omegas = [float(w) for w in args.omegas.split(",")]

    d0 = cs.case(cases[0])
    t0 = time.perf_counter()
    cs.periodic_orbit(d0, omegas[0])
    t_first = time.perf_counter() - t0
    t0 = time.perf_counter()
    cs.periodic_orbit(d0, omegas[0])
    t_second = time.perf_counter() - t0
    print(f"import cranksynth: {1e3 * t_import:.0f} ms; first solve in the process "
          f"(native code {'loaded from cache' if cached and not args.fresh_cache else 'compiled'} "
          f"+ mesh setup): {1e3 * t_first:.1f} ms; the same solve again: {1e3 * t_second:.2f} ms")
    print(f"cache: {cache_dir()}; ncol 4, automatic ntst; reference DOP853 rtol 1e-12 atol 1e-14\n")

    hdr = (f"{'case':>4} {'Omega':>6} {'ntst':>4} {'stab':>4} | {'warm':>8} {'cold':>8} {'cold+amp':>8} |"
           f" {'ref warm':>8} {'ref cold':>8} | {'x warm':>6} {'x cold':>6} {'x c+amp':>7} | {'|dmu|':>8}")
    print(hdr)
    print("-" * len(hdr))
    rows = []
    for n in cases:
        d = cs.case(n)
        for w in omegas:
            wn = w * (1 + 1e-3)
            nb = cs.periodic_orbit(d, wn)
            orb = cs.periodic_orbit(d, w, guess=nb)        # warm-up of this mesh/config
            cs.periodic_orbit(d, w)
            t_warm, o_w = timed(lambda d=d, w=w, nb=nb: cs.periodic_orbit(d, w, guess=nb), args.repeats)
            t_cold, o_c = timed(lambda d=d, w=w: cs.periodic_orbit(d, w), args.repeats_cold)
            t_camp, _ = timed(lambda d=d, w=w: cs.periodic_orbit(d, w).amplitude, args.repeats_cold)
            ref_nb = shooting_orbit(d, wn)
            t_rw, ref_w = timed(lambda d=d, w=w, x=ref_nb.x0: shooting_orbit(d, w, x0_guess=x),
                                args.repeats_ref)
            t_rc, ref_c = timed(lambda d=d, w=w: shooting_orbit(d, w), args.repeats_ref)
            same = float(abs(o_c.x0 - ref_c.x0).max())
            dmu = floquet.multiplier_distance(o_c.multipliers, ref_c.multipliers)
            damp = abs(o_c.amplitude - ref_c.amplitude)
            row = dict(case=n, omega=w, ntst=orb.ntst, stable=bool(orb.stable),
                       warm_ms=1e3 * t_warm, cold_ms=1e3 * t_cold, cold_amp_ms=1e3 * t_camp,
                       ref_warm_ms=1e3 * t_rw, ref_cold_ms=1e3 * t_rc,
                       ratio_warm=t_rw / t_warm, ratio_cold=t_rc / t_cold, ratio_cold_amp=t_rc / t_camp,
                       multiplier_diff=dmu, amplitude_diff=damp, x0_diff=same,
                       newton_warm=o_w.iterations, newton_cold=o_c.iterations,
                       ref_newton_warm=ref_w.iterations, ref_newton_cold=ref_c.iterations)
            rows.append(row)
            print(f"{n:>4} {w:>6.3g} {orb.ntst:>4} {'yes' if orb.stable else 'no':>4} |"
                  f" {row['warm_ms']:>6.2f}ms {row['cold_ms']:>6.2f}ms {row['cold_amp_ms']:>6.2f}ms |"
                  f" {row['ref_warm_ms']:>6.1f}ms {row['ref_cold_ms']:>6.1f}ms |"
                  f" {row['ratio_warm']:>6.0f} {row['ratio_cold']:>6.0f} {row['ratio_cold_amp']:>7.0f} |"
                  f" {dmu:>8.1e}" + ("   (different orbit!)" if same > 1e-6 else ""))

    def med(key):
        return statistics.median(r[key] for r in rows)

    print("-" * len(hdr))
    print(f"median over {len(rows)} configurations: warm {med('warm_ms'):.2f} ms (target <= 1), "
          f"cold {med('cold_ms'):.2f} ms, cold+amp {med('cold_amp_ms'):.2f} ms; "
          f"reference warm {med('ref_warm_ms'):.1f} ms, cold {med('ref_cold_ms'):.1f} ms")
    worst_w, worst_c = max(r["warm_ms"] for r in rows), max(r["cold_ms"] for r in rows)
    print(f"worst: warm {worst_w:.2f} ms, cold {worst_c:.2f} ms; speed-up over the reference (median):"
          f" warm x{med('ratio_warm'):.0f}, cold x{med('ratio_cold'):.0f},"
          f" cold+amp x{med('ratio_cold_amp'):.0f}")
    print(f"largest multiplier difference from the reference: {max(r['multiplier_diff'] for r in rows):.1e}"
          f" (target 1e-8); amplitude: {max(r['amplitude_diff'] for r in rows):.1e}")
    print("x = reference time / cranksynth time; |dmu| = multiplier distance, cold solves")
    grid = {} if args.no_grid else _cold_grid(cs, args.repeats_grid)
    users = {} if args.no_grid else _user_models(cs, args.repeats)
    modes = [] if args.no_modes else _modes_table(args.modes_case, args.modes_omegas)
    if args.json:
        from cranksynth import files

        files.write_json(args.json, {"import_s": t_import, "first_call_s": t_first,
                                   "second_call_s": t_second, "fresh_cache": args.fresh_cache,
                                   "cached_libraries": cached, "rows": rows, "cold_grid": grid,
                                   "user_models": users, "modes": modes,
                                   "repeats": {"warm": args.repeats, "cold": args.repeats_cold,
                                               "ref": args.repeats_ref}})
    return 0


def _cold_grid(cs, repeats: int) -> dict:
    """Cold solves over Table 6.1 x 20 speeds (fold regions included)."""
    import numpy as np

    speeds = np.concatenate([np.linspace(0.3, 3.0, 12), np.linspace(0.90, 1.0, 8)])
    times, cpus, fails = [], [], []
    for n in sorted(cs.TABLE_6_1):
        d = cs.case(n)
        for w in speeds:
            try:
                cs.periodic_orbit(d, float(w))          # this mesh's functions built
                t, c, _ = timed_cpu(lambda d=d, w=w: cs.periodic_orbit(d, float(w)), repeats)
                times.append((1e3 * t, n, float(w)))
                cpus.append((1e3 * c, n, float(w)))
            except cs.ConvergenceError as exc:
                fails.append((n, float(w), str(exc)[:120]))
    times.sort(reverse=True)
    cpus.sort(reverse=True)
    worst = ", ".join(f"case {n} at {w:.4f}: {t:.2f} ms" for t, n, w in times[:5])
    worst_cpu = ", ".join(f"case {n} at {w:.4f}: {t:.2f} ms" for t, n, w in cpus[:5])
    print(f"\ncold grid, {len(times) + len(fails)} solves (27 cases x 20 speeds, 8 of them in 0.90..1.0):"
          f" median {statistics.median(t for t, _, _ in times):.2f} ms, worst {times[0][0]:.2f} ms "
          f"(target <= 10), {len(fails)} failed (target 0)")
    print(f"  CPU time: median {statistics.median(t for t, _, _ in cpus):.2f} ms, worst {cpus[0][0]:.2f} ms")
    print(f"  slowest (wall): {worst}")
    print(f"  slowest (CPU): {worst_cpu}")
    for n, w, msg in fails:
        print(f"  FAILED case {n} at Omega={w:.4f}: {msg}")
    return {"median_ms": statistics.median(t for t, _, _ in times), "worst_ms": times[0][0],
            "median_cpu_ms": statistics.median(t for t, _, _ in cpus), "worst_cpu_ms": cpus[0][0],
            "slowest": times[:10], "slowest_cpu": cpus[:10], "failures": fails}


def _user_models(cs, repeats: int) -> dict:
    """Warm/cold orbits and a frequency response of the 4- and 8-state user models of tests/test_models.py."""
    from test_models import DUFFING_MATHIEU, ForcedODE, chain4_rhs

    chain = ForcedODE("chain4", n=8, rhs=chain4_rhs,
                      parameters={"zeta": 0.03, "beta": 0.3, "F": 0.05, "omega": 1.0})
    out = {}
    print()
    for label, system, w, rng in (("n=4 Duffing-Mathieu", DUFFING_MATHIEU.at(), 1.8, (1.5, 2.6)),
                                  ("n=8 chain", chain.at(), 0.7, (0.2, 2.2))):
        orb = cs.periodic_orbit(system, w)
        nb = cs.periodic_orbit(system, w * (1 + 1e-3))
        t_w, _ = timed(lambda s=system, w=w, nb=nb: cs.periodic_orbit(s, w, guess=nb), repeats)
        t_c, _ = timed(lambda s=system, w=w: cs.periodic_orbit(s, w), max(3, repeats // 10))
        cs.frequency_response(system, omega=rng)
        t_r, br = timed(lambda s=system, r=rng: cs.frequency_response(s, omega=r), 3)
        out[label] = {"ntst": orb.ntst, "warm_ms": 1e3 * t_w, "cold_ms": 1e3 * t_c, "response_s": t_r,
                      "points": len(br), "special_points": [(sp.kind, sp.omega) for sp in br.special_points]}
        print(f"{label}: ntst {orb.ntst}, warm orbit {1e3 * t_w:.2f} ms, cold {1e3 * t_c:.2f} ms; frequency "
              f"response {rng[0]:g}..{rng[1]:g}: {t_r:.3f} s, {len(br)} points, "
              + (", ".join(f"{sp.label} {sp.omega:.7f}" for sp in br.special_points) or "no special points"))
    return out


def _modes_table(case: int, omegas: str) -> list[dict]:
    """Warm/cold orbit cost of the Galerkin rod with N = 1..12 modes (bench/nmode.py)."""
    from bench.nmode import orbit_table

    print()
    return orbit_table(case, [float(w) for w in omegas.split(",")], list(range(1, 13)), 30, 10)


if __name__ == "__main__":
    sys.exit(main())
