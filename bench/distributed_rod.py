"""Cost of the distributed rod in the toolkit against its discretization size.

For each transverse polynomial degree P (axial degree P too; the shipped
one-mode rod is P = 10) of the one-mode distributed rod
(``cranksynth.models.distributed_rod(1, degree=P)``), Table 6.1 case 5 with
eta = 0.01, alpha2 = 3.1, alpha3 = 1 (``--eta`` for another):

* compile: building and natively compiling the structured stage function,
  in a fresh cache directory (``--keep-cache`` uses the user's cache);
* cold: ``cs.periodic_orbit(system, 0.5)`` (linear-response start), after a
  first untimed solve on the same mesh;
* warm: the orbit at 0.5005 from the one at 0.5;
* response: ``cs.frequency_response(system, omega=(0.3, 3.0))`` with its
  points and special points.

Medians over ``--repeats`` (orbits) with ``time.perf_counter``; the frequency
response is timed once.  Run from the repository root::

    python bench/distributed_rod.py --degrees 6,8        # about 2 minutes
    python bench/distributed_rod.py                      # degrees 4, 6, 10 (degree 10: minutes)
    python bench/distributed_rod.py --no-response        # compile and orbit times only
    python bench/distributed_rod.py --degrees 6 --eta 0.00231
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--degrees", default="4,6,10", help="polynomial degrees P = Pu [4,6,10]")
    ap.add_argument("--eta", type=float, default=0.01, help="slenderness [0.01]")
    ap.add_argument("--repeats", type=int, default=5, help="orbit repeats [5]")
    ap.add_argument("--keep-cache", action="store_true", help="use the user's compile cache")
    ap.add_argument("--no-response", action="store_true", help="skip the frequency responses")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT / "bench"))
    from orbits import fresh_cache

    with fresh_cache(not args.keep_cache):
        _run(args)


def _run(args) -> None:
    sys.path.insert(0, str(ROOT))
    import cranksynth as cs
    from cranksynth import collocation as co

    print(f"case 5, eta = {args.eta:g}, alpha2 = 3.1, alpha3 = 1; one mode; cache "
          f"{'kept' if args.keep_cache else 'fresh'}")
    head = (f"{'P':>3} {'Pu':>3} {'n':>4} | {'compile':>8} | {'ntst':>4} {'cold':>9} {'warm':>9} | "
            f"{'response':>9} {'points':>6} special points")
    print(head)
    print("-" * (len(head) + 30))
    for deg in (int(s) for s in args.degrees.split(",")):
        model = cs.models.distributed_rod(1, degree=deg, axial_degree=deg)
        system = model.at(S=0.5, xi=0.01, mu2=0.02, eta=args.eta, alpha2=3.1, alpha3=1.0)
        t0 = time.perf_counter()
        co.stage_function(model, None)
        co.stage_function(model, (model.np - 1,))
        t_compile = time.perf_counter() - t0
        orb = cs.periodic_orbit(system, 0.5)
        cold = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            orb = cs.periodic_orbit(system, 0.5)
            cold.append(time.perf_counter() - t0)
        cs.periodic_orbit(system, 0.5005, guess=orb)
        warm = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            cs.periodic_orbit(system, 0.5005, guess=orb)
            warm.append(time.perf_counter() - t0)
        fr = "" if args.no_response else None
        if fr is None:
            t0 = time.perf_counter()
            br = cs.frequency_response(system, omega=(0.3, 3.0))
            t_fr = time.perf_counter() - t0
            sps = ", ".join(f"{sp.label} {sp.omega:.6f}" for sp in br.special_points)
            fr = f"{t_fr:8.2f}s {len(br.omega):6d} {sps}"
        tc, tw = statistics.median(cold) * 1e3, statistics.median(warm) * 1e3
        print(f"{model.disc.degree:3d} {model.disc.axial_degree:3d} {model.n:4d} | {t_compile:7.2f}s | "
              f"{orb.ntst:4d} {tc:7.1f}ms {tw:7.1f}ms | {fr}", flush=True)


if __name__ == "__main__":
    main()
