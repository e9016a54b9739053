"""The study's section ``superharmonic``: the k-th harmonic at Omega = 1/k against S."""

from __future__ import annotations

import numpy as np

from cranksynth.study import serialize as ser
from cranksynth.study.sections.common import StudyRun, progress_corrector


def section_superharmonic(run: StudyRun) -> None:
    """The k-th harmonic at Omega = 1/k against the mass ratio S."""
    from cranksynth.core.collocation import periodic_orbit
    from cranksynth.core.continuation.natural import natural

    s_lo, s_hi, n = run.spec["superharmonic"]["S"]
    asked = int(n)
    if run.design.distributed:
        n = min(asked, DISTRIBUTED_SUPERHARMONIC_POINTS)
    grid = np.linspace(float(s_lo), float(s_hi), int(n))
    orders = [int(o) for o in run.spec["superharmonic"]["orders"]]
    curves, done, total = [], 0, len(orders) * (len(grid) + 1)
    for order in orders:
        w = 1.0 / order
        # the design's S stepped over the grid, each orbit started from the previous S's
        solve = progress_corrector(lambda s, g, w=w: periodic_orbit(run.design.replace(S=s), w, guess=g),
                                   run, total, done)
        orbits = natural(run.design, grid, parameter="S", omega=w, corrector=solve).require()
        amps = [o.harmonic(order * o.k) for o in orbits]
        done += len(grid)
        top = periodic_orbit(run.design, w)
        at = top.harmonic(order * top.k)
        done += 1
        i = int(np.argmin(amps))
        curves.append({"order": order, "omega": ser.finite(w), "rpm": run.units.rpm(w),
                       "amplitude": ser.floats(amps), "at_design": ser.finite(at),
                       "at_design_mm": run.units.mm(at), "grid_min_S": ser.finite(grid[i]),
                       "grid_min_amplitude": ser.finite(amps[i])})
    run.data["superharmonic"] = {"S": ser.floats(grid), "design_S": ser.finite(run.design.S),
                                 "curves": curves, "n_points": len(grid), "n_asked": asked}
    if run.design.distributed:
        run.data["superharmonic"]["bounded"] = {"max_points": DISTRIBUTED_SUPERHARMONIC_POINTS}


#: Values of S a distributed rod's superharmonics are computed at, at most (one orbit per value
#: and order, each started from the previous S's).
DISTRIBUTED_SUPERHARMONIC_POINTS = 7
