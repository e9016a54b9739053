"""The cost of the reduced exact rod (variant "exact") against the printed (4.21), in one run.

The targets: the exact rod's graph compiles for N <= 8, and an orbit and a
frequency response of it cost at most 3x those of variant "printed".  In one run, side by
side for the printed form and the exact rod with N = 1, 2, 3, 5, 8 modes (Table 6.1 case 5,
S = 0.5, xi = 0.01, mu2 = 0.02):

1. the graph: instructions (``casadi.Function.n_instructions``) of the right-hand side
   and of its state Jacobian for N in ``--modes``, of the equations the model runs
   (:func:`cranksynth.rod.exact.equations_function`, assembled term by term) and, for
   ``--reference-modes``, of the Lagrangian's AD (``_lagrangian_equations_function``), and
   of the stage block the collocation compiles (f and its x, omega, t Jacobians, after
   cse), with the size of its generated C and the optimization level that size gets
   (``cranksynth.core._compile``);
2. the compile: with an empty native-code cache, the first ``cs.periodic_orbit`` of each
   N in ``--compile-modes`` (which builds and compiles the collocation's functions), its
   wall time and the CPU time of this process and of the compiler (children);
3. orbits: cold orbits (the model's linear-response guess) at ``--omegas`` for the printed
   form and N in ``--orbit-modes``, the median CPU time of 5 x ``--repeats`` solves,
   compiled functions warm, and the ratio to the printed form's;
4. responses: ``cs.frequency_response(d, omega=(0.3, 3))`` for the printed form and the
   exact rod with N in ``--response-modes``, interleaved repeats (all see the same load),
   median CPU and wall times, the ratio to the printed form (CPU), the curve's points
   and special points.

The machine's load average is printed with the results: on a shared machine CPU times
are the figures to compare (wall times include waiting for a core).

Run from the repository root::

    python bench/exact_rod.py                               # 10-20 minutes (N = 8's response)
    python bench/exact_rod.py --compile-modes 1 --orbit-modes 1 --response-modes 1 --repeats 1
    python bench/exact_rod.py --json bench/out/exact_rod.json
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca

import cranksynth as cs
from cranksynth.core import _compile
from cranksynth.rod import exact as E
from cranksynth.rod.reduced_model import O0_MODES

try:
    from bench.orbits import fresh_cache
except ImportError:  # run as a script from anywhere
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from orbits import fresh_cache

CASE5 = {"S": 0.5, "xi": 0.01, "mu2": 0.02}


def _cpu() -> tuple[float, float]:
    """(this process's CPU time, its waited-for children's) [s]."""
    return time.process_time(), resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime + \
        resource.getrusage(resource.RUSAGE_CHILDREN).ru_stime


def instructions(equations, N: int) -> tuple[int, int]:
    """Instructions of x' = (q', M^-1 F) and of its state Jacobian for an equations function."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2 * N), ca.SX.sym("p", len(E.PARAMETERS))
    M, F = equations(E.kinematics(t, p[1], p[5]), x[:N], x[N:], p)
    f = ca.vertcat(x[N:], ca.solve(M, F))
    return (ca.Function("f", [t, x, p], [f]).n_instructions(),
            ca.Function("j", [t, x, p], [ca.jacobian(f, x)]).n_instructions())


def c_size(f: ca.Function) -> int:
    """Bytes of the C code generated for ``f`` (what ``cranksynth.core._compile`` compiles)."""
    with tempfile.TemporaryDirectory(prefix="cranksynth-bench-") as tmp:
        cg = ca.CodeGenerator(f"{f.name()}.c", {"with_header": False})
        cg.add(f)
        cg.generate(tmp + os.sep)
        return os.path.getsize(os.path.join(tmp, f"{f.name()}.c"))


def label(N: int | None) -> str:
    return "printed" if N is None else f"N = {N}"


def modes(text: str) -> list[int]:
    return [int(n) for n in text.split(",") if n]


def design(N: int | None) -> cs.Design:
    """Case 5 as the exact rod with N modes, or as the printed (4.21) for None."""
    if N is None:
        return cs.Design(**CASE5, variant="printed")
    return cs.Design(**CASE5, variant="exact", modes=N)


def first_orbit(N: int, omega: float) -> dict:
    """Wall and CPU [s] of the first orbit with an empty cache (build + compile + solve)."""
    saved = os.environ.get("CRANKSYNTH_CACHE")
    try:
        with fresh_cache():
            w0, (c0, k0) = time.perf_counter(), _cpu()
            o = cs.periodic_orbit(design(N), omega=omega)
            w1, (c1, k1) = time.perf_counter(), _cpu()
    finally:                            # fresh_cache leaves the variable at its removed directory
        if saved is None:
            os.environ.pop("CRANKSYNTH_CACHE", None)
        else:
            os.environ["CRANKSYNTH_CACHE"] = saved
    return {"N": N, "wall": w1 - w0, "cpu": c1 - c0, "compiler_cpu": k1 - k0, "amplitude": o.amplitude}


def cpu_median(fn, repeats: int) -> tuple[float, float, object]:
    """Median CPU and wall time [s] of ``fn()`` over ``repeats`` calls, and the last result."""
    cpu, wall, out = [], [], None
    for _ in range(max(1, repeats)):
        w0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(cpu), statistics.median(wall), out


def write_json(where: str, out: dict) -> None:
    """``out`` as JSON at ``where`` (its directory made), written whole or not at all."""
    path = Path(where)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(out, indent=1))
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", default="1,2,3,4,5,6,7,8")
    ap.add_argument("--reference-modes", default="1,2,3")
    ap.add_argument("--compile-modes", default="1,2,3,5,8")
    ap.add_argument("--omegas", default="0.5,1.2,1.5,2.5")
    ap.add_argument("--orbit-modes", default="1,2,3,5,8")
    ap.add_argument("--response-modes", default="1,2,3,5,8")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    out: dict = {"load_average_start": os.getloadavg()}
    print(f"load average {os.getloadavg()[0]:.1f} {os.getloadavg()[1]:.1f} {os.getloadavg()[2]:.1f}")

    print("\n1. instructions: rhs / state Jacobian, stage block (omega's column), its C [kB] and level"
          " (the Lagrangian's AD: rhs / Jacobian)")
    ref = set(modes(a.reference_modes))
    rows = []
    for N in modes(a.modes):
        new = instructions(E.equations_function(N), N)
        old = instructions(E._lagrangian_equations_function(N), N) if N in ref else None
        blockf = E.stage_block_function(N, (len(E.PARAMETERS) - 1,))
        block, size = blockf.n_instructions(), c_size(blockf)
        # the level the model asks for (the mode count's checks at -O0), else the size's
        level = "-O0" if N in O0_MODES else _compile._flags(size)[0]
        rows.append({"N": N, "rhs": new[0], "jacobian": new[1], "stage_block": block, "c_bytes": size,
                     "level": level, "lagrangian_rhs": old and old[0], "lagrangian_jacobian": old and old[1]})
        print(f"  N = {N}: {new[0]:7d} / {new[1]:7d}   stage block {block:7d}, {size // 1000:5d} kB {level}"
              + (f"   ({old[0]} / {old[1]})" if old else ""), flush=True)
    out["instructions"] = rows

    print("\n2. first orbit with an empty cache (Omega 1.5): wall, CPU, compiler CPU [s]")
    out["compile"] = []
    for N in [None] + modes(a.compile_modes):
        r = first_orbit(N, 1.5)
        out["compile"].append(r)
        print(f"  {label(N)}: {r['wall']:.1f}, {r['cpu']:.1f}, {r['compiler_cpu']:.1f}", flush=True)

    print("\n3. cold orbits, median CPU [ms] (ratio to printed)")
    keys = [None] + modes(a.orbit_modes)
    print("  Omega  " + "".join(f"{label(N):>16s}" for N in keys))
    out["orbits"] = []
    for om in (float(w) for w in a.omegas.split(",") if w):
        row: dict = {"omega": om}
        for N in keys:
            d = design(N)
            cs.periodic_orbit(d, omega=om)
            cpu = cpu_median(lambda d=d, om=om: cs.periodic_orbit(d, omega=om), 5 * a.repeats)[0]
            row[label(N)] = cpu * 1e3
        out["orbits"].append(row)
        base = row["printed"]
        cells = (f"{row[label(N)]:8.2f} ({row[label(N)] / base:4.1f}x)" for N in keys)
        print(f"  {om:5.2f}  " + "".join(cells), flush=True)

    print("\n4. frequency response over 0.3..3, median CPU / wall [s], ratio to printed (CPU)")
    keys = [None] + modes(a.response_modes)
    for N in keys:                      # warm: compiled and loaded
        cs.frequency_response(design(N), omega=(0.3, 3.0))
    times: dict = {N: ([], []) for N in keys}
    last: dict = {}
    for _ in range(max(1, a.repeats)):
        for N in keys:
            c, w, last[N] = cpu_median(lambda N=N: cs.frequency_response(design(N), omega=(0.3, 3.0)), 1)
            times[N][0].append(c)
            times[N][1].append(w)
    base = statistics.median(times[None][0])
    out["responses"] = []
    for N in keys:
        c, w, br = statistics.median(times[N][0]), statistics.median(times[N][1]), last[N]
        points = [(sp.kind, sp.omega) for sp in br.special_points]
        out["responses"].append({"N": N, "cpu": c, "wall": w, "ratio": c / base, "complete": br.complete,
                                 "stop_reason": str(br.stop_reason), "points": len(br.omega),
                                 "special_points": points})
        print(f"  {label(N)}: {c:.2f} / {w:.2f}  ({c / base:.2f}x)  {len(br.omega)} points, "
              f"{'complete' if br.complete else f'INCOMPLETE ({br.stop_reason})'}, "
              + " ".join(f"{k} {om:.7f}" for k, om in points), flush=True)
    out["load_average_end"] = os.getloadavg()
    print(f"\nload average {os.getloadavg()[0]:.1f} {os.getloadavg()[1]:.1f} {os.getloadavg()[2]:.1f}")
    if a.json:
        write_json(a.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
