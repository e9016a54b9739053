"""Cost of the distributed rod in the toolkit against its discretization size.

For each transverse polynomial degree P (axial degree P too; the shipped
one-mode rod is P = 10) of the one-mode distributed rod
(``cranksynth.models.distributed_rod(1, degree=P)``), the default study's rod
(``--rod default``: ``cs.Design.from_physical(**DEFAULT_STUDY["rod"],
model="distributed")``, 0.5 m steel, eta = 0.00231) or Table 6.1 case 5 with
eta = 0.01, alpha2 = 3.1, alpha3 = 1 (``--rod case5``, ``--eta`` for another):

* compile: building and natively compiling the structured stage functions
  (the stage blocks' parts and the right-hand side alone), in a fresh cache
  directory (``--keep-cache`` uses the user's cache);
* cold: ``cs.periodic_orbit(system, 0.5)`` (linear-response start), after a
  first untimed solve on the same mesh;
* warm: the orbit at 0.5005 from the one at 0.5;
* response: ``cs.frequency_response(system, omega=(0.3, 3.0))`` (the mesh
  adapts to the period along the branch) with its points, its linearizations
  and chord iterations, the meshes its points lie on and its special points;
  the median of ``--response-repeats`` runs.

Medians over ``--repeats`` (orbits) with ``time.perf_counter``, and beside each wall
time the CPU time (``time.process_time``, for the compile also the C compiler's
processes: on a shared machine the steadier number), with the load average at the
start.  Run from the repository root::

    python bench/distributed_rod.py                      # default rod, degrees 6, 8, 10
    python bench/distributed_rod.py --degrees 10 --response-repeats 3
    python bench/distributed_rod.py --rod case5 --degrees 6,8
    python bench/distributed_rod.py --no-response        # compile and orbit times only
    python bench/distributed_rod.py --degrees 10 --keep-cache --resolve-modes   # the accurate mesh
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--degrees", default="6,8,10", help="polynomial degrees P = Pu [6,8,10]")
    ap.add_argument("--rod", choices=("default", "case5"), default="default",
                    help="the default study's rod or case 5 with --eta [default]")
    ap.add_argument("--eta", type=float, default=0.01, help="slenderness of the case-5 rod [0.01]")
    ap.add_argument("--repeats", type=int, default=5, help="orbit repeats [5]")
    ap.add_argument("--response-repeats", type=int, default=1, help="frequency-response repeats [1]")
    ap.add_argument("--keep-cache", action="store_true", help="use the user's compile cache")
    ap.add_argument("--no-response", action="store_true", help="skip the frequency responses")
    ap.add_argument("--resolve-modes", action="store_true",
                    help="responses on the mesh that resolves every mode's multipliers "
                         "(CollocationOptions(resolve_modes=True))")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT / "bench"))
    from orbits import fresh_cache

    with fresh_cache(not args.keep_cache):
        _run(args)


def _run(args) -> None:
    sys.path.insert(0, str(ROOT))
    import cranksynth as cs
    from cranksynth.core import collocation as co
    from cranksynth.core.collocation import kernels
    from cranksynth.core.continuation import problems
    from cranksynth.study.spec import DEFAULT_STUDY

    if args.rod == "default":
        d, _ = cs.Design.from_physical(**DEFAULT_STUDY["rod"], model="distributed")
        values = dict(S=d.S, xi=d.xi, mu2=d.mu2, eta=d.eta, alpha2=d.alpha2, alpha3=d.alpha3)
        what = "the default study's rod (from_physical)"
    else:
        values = dict(S=0.5, xi=0.01, mu2=0.02, eta=args.eta, alpha2=3.1, alpha3=1.0)
        what = "case 5"
    print(f"{what}: " + ", ".join(f"{k} = {v:.6g}" for k, v in values.items())
          + f"; one mode; cache {'kept' if args.keep_cache else 'fresh'}; load average "
          + " ".join(f"{v:.1f}" for v in os.getloadavg()))
    head = (f"{'P':>3} {'Pu':>3} {'n':>4} | {'compile (cpu)':>14} | {'ntst':>4} {'cold (cpu)':>18} "
            f"{'warm (cpu)':>18} | {'response (cpu)':>15} {'points':>6} {'lins':>5} {'chord':>5} "
            f"{'meshes':>10} special points")
    print(head)
    print("-" * (len(head) + 40))
    counts = {"lin": 0, "chord": 0}
    evaluate, chord = problems.Problem._evaluate, problems.Problem._chord

    def counted_evaluate(self, *a):
        counts["lin"] += 1
        return evaluate(self, *a)

    def counted_chord(self, *a):
        out = chord(self, *a)
        counts["chord"] += out[3]
        return out

    problems.Problem._evaluate, problems.Problem._chord = counted_evaluate, counted_chord
    response_options = (cs.ContinuationOptions(collocation=co.CollocationOptions(resolve_modes=True))
                        if args.resolve_modes else None)
    for deg in (int(s) for s in args.degrees.split(",")):
        model = cs.models.distributed_rod(1, degree=deg, axial_degree=deg)
        system = model.at(**values)
        t0, c0 = time.perf_counter(), _cpu(True)
        co.stage_evaluator(model, 4 * 24, None)
        co.stage_evaluator(model, 4 * 24, (model.np - 1,))
        kernels._values_mapped(model, 4 * 24)
        t_compile, c_compile = time.perf_counter() - t0, _cpu(True) - c0
        orb = cs.periodic_orbit(system, 0.5)
        cold, cold_cpu = [], []
        for _ in range(args.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            orb = cs.periodic_orbit(system, 0.5)
            cold.append(time.perf_counter() - t0)
            cold_cpu.append(time.process_time() - c0)
        cs.periodic_orbit(system, 0.5005, guess=orb)
        warm, warm_cpu = [], []
        for _ in range(args.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            cs.periodic_orbit(system, 0.5005, guess=orb)
            warm.append(time.perf_counter() - t0)
            warm_cpu.append(time.process_time() - c0)
        fr = "" if args.no_response else None
        if fr is None:
            times, cpus = [], []
            for _ in range(max(1, args.response_repeats)):
                counts.update(lin=0, chord=0)
                t0, c0 = time.perf_counter(), time.process_time()
                br = cs.frequency_response(system, omega=(0.3, 3.0), options=response_options)
                times.append(time.perf_counter() - t0)
                cpus.append(time.process_time() - c0)
            meshes = sorted({s.shape[0] for s in br.states})
            sps = ", ".join(f"{sp.label} {sp.omega:.7f}" for sp in br.special_points)
            rng = f"{meshes[0]}..{meshes[-1]}" if len(meshes) > 1 else f"{meshes[0]}"
            fr = (f"{statistics.median(times):6.2f}s ({statistics.median(cpus):5.2f}s) {len(br.omega):6d} "
                  f"{counts['lin']:5d} "
                  f"{counts['chord']:5d} {rng:>10} {sps}" + ("" if br.complete else " (incomplete)"))
            if len(times) > 1:
                fr += f"  [runs: {', '.join(f'{t:.1f}' for t in times)} s]"
        tc, tw = statistics.median(cold) * 1e3, statistics.median(warm) * 1e3
        cc, cw = statistics.median(cold_cpu) * 1e3, statistics.median(warm_cpu) * 1e3
        print(f"{model.disc.degree:3d} {model.disc.axial_degree:3d} {model.n:4d} | {t_compile:5.2f}s "
              f"({c_compile:5.2f}s) | {orb.ntst:4d} {tc:7.1f}ms ({cc:6.1f}ms) {tw:7.1f}ms ({cw:6.1f}ms) "
              f"| {fr}", flush=True)


def _cpu(children: bool = False) -> float:
    """CPU time of this process (and, with ``children``, of its finished child processes:
    the C compiler's)."""
    t = os.times()
    return t.user + t.system + ((t.children_user + t.children_system) if children else 0.0)


if __name__ == "__main__":
    main()
