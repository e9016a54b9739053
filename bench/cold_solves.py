"""Cold solves against simulations from rest: the exact rod and the distributed rod.

For every point of the grid (Table 6.1's cases x 20 speeds over Omega 0.05..5, and
the large-xi grid xi 0.1, 0.2, 0.35 x S 0, 0.5, 1 at mu2 0.02 over Omega 0.05..0.9)
it runs

* the reference: the exact rod (``variant="exact"``) simulated from rest to its
  steady state and polished by shooting, with the Floquet check
  (tests/rest_reference.py): a stable period-1 state, or none (and why);
* ``cs.periodic_orbit(design, Omega)`` with no guess for the exact rod and, with
  ``--distributed``, for the distributed rod at eta 0.0025, alpha2 3.06,

and prints one row per point: the reference's max|v| (or why there is none), each
cold solve's outcome (``S`` stable, ``u`` unstable, ``F`` ConvergenceError) with the
start that reached it (``orbit.start``: ``m`` the model's, ``h`` the homotopy, ``r``
the ramp, ``s`` the simulation), its CPU time and its max|v| relative to the
reference.  A point fails when the reference has a stable period-1 state and the cold
solve does not return it (the exact rod: max|v| to 1e-4 relative; the distributed rod,
a different model: to 1.5 %, its agreement with the exact rod where max|v| > 0.06,
docs/distributed.md), or when the reference has none and a cold solve claims a stable
orbit.  Run from the repository root::

    python bench/cold_solves.py                          # the exact rod, N = 3, the whole grid
    python bench/cold_solves.py --cases 1-6 --no-xi --distributed
    python bench/cold_solves.py --modes 5 --cases 5,12 --omegas 2.5,3.5,5

The reference takes 1-10 s of CPU a point where the rod settles and up to a minute
where it does not (it simulates up to 8 settle times of 8 / mu2), a cold solve of the
exact rod milliseconds (seconds where every start fails or finds only unstable orbits),
of the distributed rod 0.3-40 s: the whole grid takes hours (docs/exact.md section 4 says what ran).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

from rest_reference import settle_from_rest  # noqa: E402

import cranksynth as cs  # noqa: E402
from cranksynth.rod.cases import TABLE_6_1  # noqa: E402

OMEGAS = tuple(float(w) for w in np.linspace(0.05, 5.0, 20))
XI_GRID = tuple((xi, S) for xi in (0.1, 0.2, 0.35) for S in (0.0, 0.5, 1.0))
XI_OMEGAS = (0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9)

#: Agreement with the reference a cold solve must reach: the same model (the exact rod) to
#: 1e-4 in max|v|; the distributed rod at eta 0.0025 is another model, within 1.5 % of it.
EXACT_RTOL, DISTRIBUTED_RTOL = 1e-4, 1.5e-2


def _cases(text: str) -> list[int]:
    out: list[int] = []
    for part in filter(None, text.split(",")):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def cold(design, omega: float):
    """(outcome letter, CPU s, max|v| or nan, the orbit or the error message); the letter
    is followed by the start's initial (``S:s``: stable, from the simulation start)."""
    t0 = time.process_time()
    try:
        orb = cs.periodic_orbit(design, omega)
    except cs.ConvergenceError as exc:
        return "F", time.process_time() - t0, math.nan, exc.message
    return (("S" if orb.stable else "u") + ":" + orb.start.value[0], time.process_time() - t0,
            orb.amplitude, orb)


def verdict(ref, outcome: str, amp: float, rtol: float) -> str:
    outcome = outcome[0]
    if ref.state is None:
        return "ok" if outcome != "S" else "CLAIM"
    if outcome != "S":
        return "MISS"
    return "ok" if abs(amp - ref.state.amplitude) <= rtol * ref.state.amplitude else "DIFF"


def points(cases: list[int], with_xi: bool, omegas: tuple[float, ...]):
    for c in cases:
        xi, S, mu2, mu3, mu4 = TABLE_6_1[c]
        for w in omegas:
            yield f"case {c}", dict(S=S, xi=xi, mu2=mu2, mu3=mu3, mu4=mu4), w
    if with_xi:
        for xi, S in XI_GRID:
            for w in XI_OMEGAS:
                yield f"xi {xi:g} S {S:g}", dict(S=S, xi=xi, mu2=0.02), w


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="1-27",
                    help="Table 6.1 cases, e.g. 1-27 or 2,5,8, '' for none (default 1-27)")
    ap.add_argument("--omegas", default=None, help="speeds, comma separated (default 20 over 0.05..5)")
    ap.add_argument("--no-xi", action="store_true", help="leave out the large-xi grid")
    ap.add_argument("--modes", type=int, default=3, help="modes of the exact rod (default 3)")
    ap.add_argument("--distributed", action="store_true", help="cold solves of the distributed rod too")
    args = ap.parse_args()
    omegas = OMEGAS if args.omegas is None else tuple(float(w) for w in args.omegas.split(","))
    counts: dict[str, int] = {}
    times: dict[str, list[float]] = {"exact": [], "distributed": []}
    head = (f"{'point':<16}{'Omega':>7}  {'reference (exact rod from rest)':<34}"
            f"{'exact':>6}{'ms':>8}{'rel':>10}  ")
    if args.distributed:
        head += f"{'distr':>6}{'ms':>8}{'rel':>10}  "
    print(head + "verdict", flush=True)
    for label, values, w in points(_cases(args.cases), not args.no_xi, omegas):
        d = cs.Design(**values, variant="exact", modes=args.modes)
        ref = settle_from_rest(d, w)
        rtext = f"{ref.state.amplitude:.8f}" if ref.state is not None else ref.why[:33]
        row = f"{label:<16}{w:>7.3f}  {rtext:<34}"
        verdicts = []
        runs = [("exact", d, EXACT_RTOL)]
        if args.distributed:
            runs.append(("distributed", cs.Design(**values, eta=0.0025, alpha2=3.06), DISTRIBUTED_RTOL))
        for name, design, rtol in runs:
            outcome, cpu, amp, _ = cold(design, w)
            times[name].append(cpu)
            rel = (amp - ref.state.amplitude) / ref.state.amplitude if ref.state is not None else math.nan
            row += f"{outcome:>6}{1e3 * cpu:>8.1f}{rel:>10.2e}  "
            v = verdict(ref, outcome, amp, rtol)
            if v != "ok":
                verdicts.append(f"{name} {v}")
        key = "ok" if not verdicts else "; ".join(verdicts)
        for v in verdicts or ["ok"]:
            counts[v] = counts.get(v, 0) + 1
        print(row + key, flush=True)
    print("summary:", ", ".join(f"{k}: {n}" for k, n in sorted(counts.items())))
    for name, ts in times.items():
        if ts:
            print(f"{name}: cold solve CPU median {1e3 * float(np.median(ts)):.1f} ms, "
                  f"max {1e3 * max(ts):.1f} ms over {len(ts)} points")


if __name__ == "__main__":
    main()
