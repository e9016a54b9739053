"""Table 6.1's special points of the reduced exact rod against the distributed rod's eta -> 0 limit.

The reduced exact rod (``variant="exact"``, docs/exact.md) is the distributed rod's
eta -> 0 limit at fixed alpha2.  Its LP and PD of a Table 6.1 case are set against the
distributed rod's at two slenderness ratios, eta and eta/2, extrapolated in eta^2
(Richardson: L = P(eta/2) + (P(eta/2) - P(eta))/3).  The measured numbers, the rates and
why the tolerances are what they are: docs/exact.md section 7.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

import cranksynth as cs

ETAS = (0.0025, 0.00125)
ALPHA2 = 3.1
OMEGA = (0.3, 3.0)
#: Modes of the exact rod: one more moves every point of these cases by < 1.3e-5 (docs/exact.md 6.3).
MODES = 3
#: The cases with xi <= 0.01 and no bearing friction.  Not here: xi >= 0.05 (folds at max|v|
#: 0.17 to 0.5, far beyond the model's validity bound 0.02, not converged at N = 6), and
#: mu3 = 0.08 (cases 25-27: the bearing moment bends the rod ends, which the sine modes
#: represent slowly; case 26's PDs are 7e-4 and 1.0e-3 off the limit at N = 3, 2e-4 and 4.5e-4
#: at N = 6): docs/exact.md section 7.4.
CASES = (1, 2, 3, 4, 5, 6, 13, 14, 15, 19, 20, 21)
#: PDs (max|v| <= 0.011): |limit - exact| <= 7.3e-6 measured, the limit's O(eta^4) remainder;
#: 3e-5 allowed.  Where the eta/2 difference |d2| exceeds 5e-5 that remainder moves the ratio
#: d1/d2 off 4 by at most 3 * 7.3e-6 / 5e-5 = 0.44: the ratio must be eta^2's, 3.4 to 4.6.
PD_TOL = 3e-5
RATE_FROM = 5e-5
#: LPs (max|v| 0.04 to 0.13): the limit is good to 4e-6 (a third eta, 0.000625, for case 5:
#: the differences fall by 3.99 and 3.62), but the exact rod's own truncation (the sixth-order
#: terms it omits) shows: |limit - exact| / max|v|^2 is 1.1e-3 to 7.4e-3 over these cases
#: (up to 9.3e-5 at max|v| 0.11-0.13); twice the largest is allowed.
LP_TOL_PER_AMPLITUDE2 = 1.5e-2


def _rod(design: cs.Design, **kind) -> cs.Design:
    return cs.Design(S=design.S, xi=design.xi, mu2=design.mu2, mu3=design.mu3, mu4=design.mu4, **kind)


def _points(design: cs.Design, omega: tuple[float, float]) -> list[tuple[str, float, float]]:
    br = cs.frequency_response(design, omega=omega)
    assert br.complete, (design, omega, br.stop_reason)
    return sorted(((sp.kind, float(sp.omega), float(sp.amplitude)) for sp in br.special_points
                   if sp.kind in ("LP", "PD", "NS")), key=lambda p: p[1])


def _windows(pts, below: float = 0.08, above: float = 0.02, gap: float = 0.3) -> list[tuple[float, float]]:
    """Omega windows around clusters of points (the distributed rod's response costs ~50 ms a step:
    it is continued only where the exact rod has points).  A window starts well below its first
    point: the distributed rod's cold solve fails near the primary fold of case 4 (0.02 below it)."""
    out: list[list[float]] = []
    for _, w, _ in pts:
        if out and w - out[-1][1] < gap:
            out[-1][1] = w
        else:
            out.append([w, w])
    return [(max(OMEGA[0], a - below), min(OMEGA[1], b + above)) for a, b in out]


def compare(n: int) -> list[dict]:
    """Case ``n``: every special point of the exact rod, with the distributed rod's at both etas."""
    d = cs.case(n)
    mine = _points(_rod(d, variant="exact", modes=MODES), OMEGA)
    dist = {}
    for eta in ETAS:
        dist[eta] = []
        for win in _windows(mine):
            dist[eta] += _points(_rod(d, eta=eta, alpha2=ALPHA2), win)
    rows = []
    for eta in ETAS:
        assert [p[0] for p in dist[eta]] == [p[0] for p in mine], (n, eta, dist[eta], mine)
    for i, (kind, w, amp) in enumerate(mine):
        p1, p2 = dist[ETAS[0]][i][1], dist[ETAS[1]][i][1]
        limit = p2 + (p2 - p1) / 3.0
        rows.append({"case": n, "kind": kind, "exact": w, "amplitude": amp, "eta1": p1, "eta2": p2,
                     "limit": limit, "ratio": (p1 - w) / (p2 - w) if p2 != w else np.inf})
    return rows


@pytest.mark.slow
def test_table_6_1_special_points_are_the_distributed_rods_eta_to_zero_limit():
    """Every LP and PD of the small-xi cases of Table 6.1: the distributed rod's, extrapolated
    in eta^2, is the exact rod's within the tolerances above, and its PDs approach the exact
    rod's as eta^2 (the difference falls by 3.4 to 4.6 per halving of eta)."""
    t0 = time.process_time()
    bad = []
    for n in CASES:
        for r in compare(n):
            err = abs(r["limit"] - r["exact"])
            if r["kind"] == "PD":
                ok = err <= PD_TOL and (abs(r["eta2"] - r["exact"]) < RATE_FROM or 3.4 < r["ratio"] < 4.6)
            else:
                ok = err <= LP_TOL_PER_AMPLITUDE2 * r["amplitude"] ** 2
            if not ok:
                bad.append((r, err))
    assert not bad, bad
    print(f"CPU {time.process_time() - t0:.1f} s")
