"""The study's section ``harmonics``: the harmonic content along the branch, the superharmonic peaks."""

from __future__ import annotations

import numpy as np

from cranksynth.study import serialize as ser
from cranksynth.study.sections.common import StudyRun, progress_corrector

#: Points of the response branch the harmonics of a distributed rod are taken at, at most.
DISTRIBUTED_HARMONIC_POINTS = 21


def _branch_harmonics(run: StudyRun, w_lo: float, w_hi: float, n: int, kmax: int):
    """(Omega, harmonics) at up to ``n`` (and DISTRIBUTED_HARMONIC_POINTS) points of the study's
    response branch inside [w_lo, w_hi], in branch order.

    A distributed rod's orbits are expensive, and started cold or from the orbit at the
    previous speed in a fold region they took 5 to 16 Newton iterations, each a full
    linearization (the stubby rod of tests/test_distributed_cli_files.py); the
    branch's points are solved already, one linearization each rebuilds their orbits, and
    they follow the branch through the folds.
    """
    br = run.objects["branch"]
    idx = np.flatnonzero((br.omega >= w_lo) & (br.omega <= w_hi))
    if not len(idx):            # a range between two points of the branch: the nearest one
        idx = np.array([int(np.argmin(np.abs(br.omega - 0.5 * (w_lo + w_hi))))])
    m = min(n, DISTRIBUTED_HARMONIC_POINTS)
    if len(idx) > m:
        idx = idx[np.unique(np.linspace(0, len(idx) - 1, m).round().astype(int))]
    run.note(f"The harmonics of the distributed rod are those of {len(idx)} points of its response branch "
             f"in Omega {w_lo:.4g}..{w_hi:.4g} (at most {DISTRIBUTED_HARMONIC_POINTS}; no separate run-up).")
    rows = []
    for j, i in enumerate(idx):
        rows.append(crank_orders(br.orbit(int(i)), kmax))
        run.bar.fraction((j + 1) / len(idx))
    return np.asarray(br.omega[idx], float), np.array(rows)


def crank_orders(orb, kmax: int) -> np.ndarray:
    """Amplitudes 2|c| of the crank orders 1..kmax of an orbit: its harmonics n k of the base
    frequency Omega / k (k = 2 for a four-stroke slider force, whose half orders this table
    leaves out; the orbit's own harmonics hold them)."""
    return orb.harmonics(kmax * orb.k)[0][orb.k::orb.k]


def section_harmonics(run: StudyRun) -> None:
    """The harmonic content along a warm-started run-up, and the superharmonic peaks."""
    from cranksynth.core.collocation import periodic_orbit
    from cranksynth.core.continuation.natural import natural

    h_cfg = run.spec["harmonics"]
    kmax = int(h_cfg["kmax"])
    w_lo, w_hi, n = h_cfg["omega"]
    w_lo, w_hi = max(float(w_lo), run.lo), min(float(w_hi), run.hi)
    if run.design.distributed:
        grid, H = _branch_harmonics(run, w_lo, w_hi, int(n), kmax)
    else:
        grid = np.linspace(w_lo, w_hi, int(n))
        # a warm-started run-up: follows the branch as the machine speeds up
        orbits = natural(run.design, grid, corrector=progress_corrector(
            lambda w, g: periodic_orbit(run.design, w, guess=g), run, len(grid))).require()
        H = np.array([crank_orders(o, kmax) for o in orbits])
    peaks = []
    for order in range(2, kmax + 1):
        m = (grid >= 0.85 / order) & (grid <= 1.15 / order)
        if m.sum() < 3:
            continue
        idx = np.flatnonzero(m)
        j = int(idx[np.argmax(H[idx, order - 1])])
        peaks.append({"order": order, "omega": ser.finite(grid[j]), "rpm": run.units.rpm(grid[j]),
                      "amplitude": ser.finite(H[j, order - 1]), "amplitude_mm": run.units.mm(H[j, order - 1]),
                      "interior": bool(idx[0] < j < idx[-1])})
    run.data["harmonics"] = {"kmax": kmax, "omega": ser.floats(grid), "n_points": len(grid),
                             "omega_range": [ser.finite(w_lo), ser.finite(w_hi)],
                             "amplitude": [ser.floats(H[:, k]) for k in range(kmax)],
                             "superharmonic_peaks": peaks}
