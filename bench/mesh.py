"""What resolving every mode costs: the automatic mesh at low speed for N = 1..8 modes.

The automatic collocation mesh (cranksynth.core.collocation.intervals_for) starts
from h_max = 0.4 over the period and refines it until the estimated error of
every Floquet multiplier of the model's linearization is within mesh_tol (1e-9)
from |mu| = 0.05 up, and the decay rate within 1e-5 below.  For the Galerkin
rod with N modes (``cs.Design(S=0.5, xi=0.01, mu2=..., modes=N)``) at low
speed this prints, per (mu2, Omega, N):

* ``h_max``: the intervals of h_max alone (the mesh before the rates were
  taken into account) and ``auto``: the mesh chosen now;
* the cold orbit time on each (``cs.periodic_orbit(d, W)`` with ``ntst``
  fixed to that mesh; median of ``--repeats`` after one untimed solve, which
  builds the mesh's mapped functions);
* the multiplier errors on each against the orbit on 4x the automatic mesh
  (order 8: its own error is 4^8 = 65536 times smaller): ``err``, the largest
  error of the multipliers with |mu| >= 0.05, and ``exc``, the largest error
  over its tolerance (``multiplier_tolerance``: mesh_tol from |mu| = 0.05 up,
  below it the larger of mesh_tol and 1e-5 |mu ln|mu||, the decay rate to
  1e-5): at most 1 where every multiplier is resolved.

Run from the repository root::

    python bench/mesh.py                          # ~1 min
    python bench/mesh.py --modes 1-4 --omegas 0.3 --mu2 0.002 --repeats 3
    python bench/mesh.py --json bench/out/mesh.json
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import statistics
import time
from dataclasses import replace
from functools import partial

import numpy as np
from scipy.optimize import linear_sum_assignment

import cranksynth as cs
from cranksynth.core.collocation import MULTIPLIER_FLOOR, intervals_for, mesh_refinement, multiplier_tolerance


def _median_time(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(max(1, repeats)):
        gc.disable()
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
        gc.enable()
    return statistics.median(times)


def _errors(got: np.ndarray, ref: np.ndarray, tol: float) -> tuple[float, float]:
    """(largest |error| with |mu| >= floor, largest error over its tolerance
    ``multiplier_tolerance(|mu|, tol)``: <= 1 where every multiplier is resolved)."""
    r, c = linear_sum_assignment(np.abs(got[:, None] - ref[None, :]))
    g, w = got[r], ref[c]
    e = np.abs(g - w)
    big = np.abs(w) >= MULTIPLIER_FLOOR
    return (float(e[big].max()) if big.any() else 0.0,
            float(np.max(e / multiplier_tolerance(np.abs(w), tol))))


def _parse_modes(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(v) for v in text.split(",")]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", default="1-8", help="N of the table [1-8]")
    ap.add_argument("--omegas", default="0.3,0.5", help="speeds Omega [0.3,0.5]")
    ap.add_argument("--mu2", default="0.02,0.002", help="internal damping values [0.02,0.002]")
    ap.add_argument("--repeats", type=int, default=5, help="timed cold solves per mesh [5]")
    ap.add_argument("--json", default=None, help="also write the rows to this JSON file")
    args = ap.parse_args(argv)
    rows = []
    print(f"{'mu2':>6} {'Omega':>5} {'N':>2} | {'h_max':>5} {'auto':>5} | {'t h_max':>8} {'t auto':>8} | "
          f"{'err h_max':>9} {'err auto':>9} | {'exc h_max':>9} {'exc auto':>9}")
    for mu2 in (float(v) for v in args.mu2.split(",")):
        for om in (float(v) for v in args.omegas.split(",")):
            for N in _parse_modes(args.modes):
                d = cs.Design(S=0.5, xi=0.01, mu2=mu2, modes=N, variant="galerkin") if N > 1 else \
                    cs.Design(S=0.5, xi=0.01, mu2=mu2, variant="galerkin")
                base = cs.CollocationOptions()
                P = 2 * math.pi / om
                n_old = base.intervals(P, mesh_refinement(d))
                n_new = intervals_for(d, base, P, om)
                ref = cs.periodic_orbit(d, om, options=replace(base, ntst=4 * n_new))
                row = {"mu2": mu2, "omega": om, "modes": N, "ntst_h_max": n_old, "ntst_auto": n_new}
                for tag, n in (("h_max", n_old), ("auto", n_new)):
                    opts = replace(base, ntst=n)
                    row[f"time_{tag}_s"] = _median_time(partial(cs.periodic_orbit, d, om, options=opts),
                                                        args.repeats)
                    orb = cs.periodic_orbit(d, om, options=opts)
                    row[f"error_{tag}"], row[f"excess_{tag}"] = _errors(orb.multipliers, ref.multipliers,
                                                                       base.mesh_tol)
                rows.append(row)
                print(f"{mu2:6.3g} {om:5.2g} {N:2d} | {n_old:5d} {n_new:5d} | "
                      f"{row['time_h_max_s'] * 1e3:6.1f}ms {row['time_auto_s'] * 1e3:6.1f}ms | "
                      f"{row['error_h_max']:9.1e} {row['error_auto']:9.1e} | "
                      f"{row['excess_h_max']:9.1e} {row['excess_auto']:9.1e}", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"rows": rows, "mesh_tol": cs.CollocationOptions().mesh_tol}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
