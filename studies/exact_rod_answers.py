"""The headline design answers on the reduced exact rod, beside the dissertation's and (4.21)'s.

The dissertation's design answers come from its single-mode equation (4.21): the mass
ratio S that suppresses the Omega = 1/2 and 1/3 superharmonics, the width of the
principal parametric instability near Omega = 2, and the folds (LP) and period
doublings (PD) of Table 6.1's 27 cases (its Table 6.2).  This study re-derives each of
them on the reduced exact rod (``variant="exact"``, docs/exact.md), with the number of
modes N raised until one more mode moves every number by less than ``--tol`` (1e-4 in
Omega or S), and sets them beside the printed (4.21) ("single mode") and the
dissertation's own values:

* suppressing mass ratios: the 2nd harmonic 2|c_2| at Omega = 1/2 (xi 0.01, mu2 0.02,
  S in [0, 1]) and the 3rd 2|c_3| at Omega = 1/3 (xi 0.05, mu2 0.02, S in [0, 2.5])
  minimized over S by the multistart SCP of ``cs.optimize`` and, independently, by a
  grid of ``periodic_orbit`` harmonics refined by golden section
  (studies/optimal_mass_ratio.py's reference), for every local minimum;
* the instability width ``cs.instability_width(near=2)`` against S and mu2 at xi 0.01;
* every LP/PD/NS of the frequency response over Omega 0.3..3.0 of Table 6.1's cases.

Outputs (``--out``, default ``studies/out/exact_rod_answers``; written whole or not at
all): ``exact_rod_answers.md`` (the tables of docs/exact.md section 7) and ``data.json``.

Usage::

    python studies/exact_rod_answers.py [--out DIR] [--quick] [--cases 1,5,12]

``--quick`` runs three cases with N = 3 against 4 only, a coarser S grid and fewer widths.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from optimal_mass_ratio import CASES as SUPERHARMONICS  # noqa: E402
from optimal_mass_ratio import golden, grid_reference  # noqa: E402
from table_6_2 import TABLE_6_2  # noqa: E402  (the printed Table 6.2, transcribed there)

import cranksynth as cs  # noqa: E402
from cranksynth import files  # noqa: E402
from cranksynth.analysis import design as dz  # noqa: E402
from cranksynth.rod import mms  # noqa: E402

OMEGA = (0.3, 3.0)
#: Fewest and most modes tried: N = 3 is the first with mode 3 (docs/exact.md section 3).
N_FIRST, N_MAX = 3, 6
QUICK_CASES = (1, 5, 21)
#: The width grid at xi = 0.01 (the dissertation's cases 4-6 and 13-15 are on it).
WIDTH_S = (0.0, 0.25, 0.5, 0.75, 1.0)
WIDTH_MU2 = (0.01, 0.02, 0.04)


def exact(design: cs.Design, modes: int) -> cs.Design:
    """The design on the reduced exact rod with ``modes`` modes (the variant named explicitly)."""
    return cs.Design(S=design.S, xi=design.xi, mu2=design.mu2, mu3=design.mu3, mu4=design.mu4,
                     variant="exact", modes=modes)


def points(branch) -> list[tuple[str, float]]:
    """The LP/PD/NS of a complete branch, in order of Omega."""
    if not branch.complete:
        raise cs.ConvergenceError(f"frequency response incomplete ({branch.stop_reason})")
    return sorted(((sp.kind, float(sp.omega)) for sp in branch.special_points
                   if sp.kind in ("LP", "PD", "NS")), key=lambda p: p[1])


def change(a: list[tuple[str, float]], b: list[tuple[str, float]]) -> float:
    """Largest move of a special point from list a to list b (inf if the kinds differ)."""
    if [k for k, _ in a] != [k for k, _ in b]:
        return math.inf
    return max((abs(x - y) for (_, x), (_, y) in zip(a, b, strict=True)), default=0.0)


def converged(compute, tol: float, log, n_max: int | None = None) -> dict:
    """Raise N from N_FIRST until ``compute(N)`` and ``compute(N + 1)`` differ by < tol.

    ``compute(N)`` returns a flat list of (label, value); the answer is N's values with
    the move to N + 1 (the stated convergence).  At N_MAX the answer is N_MAX - 1's with
    ``converged`` False: the table marks it, it is not passed off as converged.
    """
    n_max = N_MAX if n_max is None else n_max
    prev = compute(N_FIRST)
    for n in range(N_FIRST, n_max):
        try:
            nxt = compute(n + 1)
        except cs.ConvergenceError as exc:
            # N's answer stands unconfirmed: the table says N + 1 failed
            log(f"   N = {n + 1} failed: {str(exc).splitlines()[0][:120]}")
            return {"modes": n, "values": prev, "next": None, "move": math.nan, "converged": False,
                    "failed": f"N = {n + 1}: {exc}"}
        move = change(prev, nxt)
        log(f"   N = {n} -> {n + 1}: largest move {move:.2e}")
        if move < tol or n + 1 == n_max:
            return {"modes": n, "values": prev, "next": nxt, "move": move, "converged": move < tol}
        prev = nxt
    raise AssertionError("unreachable: n_max > N_FIRST")


# ---------------------------------------------------------------------------
# Table 6.1's special points
# ---------------------------------------------------------------------------


def special_points(cases, tol: float, log, done=lambda rows: None, n_max: int | None = None) -> list[dict]:
    """Each case's points; ``done(rows)`` after each case (the long run writes as it goes)."""
    rows = []
    for n in cases:
        d = cs.case(n)
        t0 = time.process_time()
        try:
            res = converged(lambda N, d=d: points(cs.frequency_response(exact(d, N), omega=OMEGA)), tol, log,
                            n_max)
        except cs.ConvergenceError as exc:
            log(f"case {n:2d}: N = {N_FIRST} failed: {str(exc).splitlines()[0][:120]}")
            res = {"modes": N_FIRST, "values": [], "next": None, "move": math.nan, "converged": False,
                   "failed": f"N = {N_FIRST}: {exc}"}
        cpu = time.process_time() - t0
        printed = points(cs.frequency_response(cs.case(n, variant="printed"), omega=OMEGA))
        rows.append({"case": n, "design": d.as_dict(), "modes": res["modes"], "move": res["move"],
                     "converged": res["converged"], "next": res["next"], "failed": res.get("failed"),
                     "exact": res["values"], "printed": printed, "auto": TABLE_6_2.get(n, {}).get("auto"),
                     "cpu_s": cpu})
        log(f"case {n:2d}: N = {res['modes']}, " + ", ".join(f"{k} {w:.6f}" for k, w in res["values"]))
        done(rows)
    return rows


# ---------------------------------------------------------------------------
# suppressing mass ratios
# ---------------------------------------------------------------------------


def optimum(base: cs.Design, case: dict, grid: int) -> dict:
    """Every local minimum over S (grid + golden) and the multistart SCP's optimum."""
    g = grid_reference(base, case["order"], case["omega"], case["S"], grid)
    prob = dz.DesignProblem(base=base, variables={"S": case["S"]},
                            objective=dz.superharmonic_amplitude(case["order"], case["omega"], samples=5),
                            name=case["label"])
    res = cs.optimize(prob, method="multistart")
    if not res.ok:
        raise cs.ConvergenceError(f"{case['label']}: multistart did not converge ({res.message})")
    return {"minima": g["minima"], "grid_step": g["step"], "multistart_S": float(res.design.S),
            "multistart_amplitude": float(res.objective),
            "amplitude_S0": float(g["amplitude"][0]), "amplitude_Smax": float(g["amplitude"][-1])}


#: The distributed rod's slenderness ratios for the check of the exact rod's minima (alpha2 3.1).
ETAS = (0.0025, 0.00125)


def distributed_minimum(base: cs.Design, case: dict, S0: float, half: float = 0.01) -> dict:
    """The distributed rod's minimum near the exact rod's S0 at both ETAS, extrapolated in eta^2."""
    at = {}
    for eta in ETAS:
        d = cs.Design(S=S0, xi=base.xi, mu2=base.mu2, eta=eta, alpha2=3.1)

        def h(s, d=d):
            return cs.periodic_orbit(d.replace(S=s), case["omega"]).harmonic(case["order"])

        S, amp, _ = golden(h, max(case["S"][0], S0 - half), min(case["S"][1], S0 + half), tol=1e-6)
        at[eta] = (S, amp)
    (s1, _), (s2, a2) = at[ETAS[0]], at[ETAS[1]]
    return {"eta": list(ETAS), "S": [s1, s2], "limit": s2 + (s2 - s1) / 3.0, "amplitude": a2}


def suppressing(tol: float, grid_points: int | None, log) -> dict:
    out = {}
    for key, case in SUPERHARMONICS.items():
        base = cs.Design(S=0.5, xi=case["xi"], mu2=case["mu2"], variant="printed")
        grid = grid_points or case["grid"]
        log(f"== {case['label']} (xi {case['xi']}, mu2 {case['mu2']})")

        def compute(N, case=case, base=base, grid=grid):
            r = optimum(exact(base, N), case, grid)
            compute.results[N] = r
            return [("S", m["S"]) for m in sorted(r["minima"], key=lambda m: m["S"])]

        compute.results = {}
        res = converged(compute, tol, log)
        out[key] = {"case": dict(case), "modes": res["modes"], "move": res["move"],
                    "converged": res["converged"],
                    "exact": compute.results[res["modes"]],
                    "printed": optimum(base, case, grid),
                    "mms": [float(s) for s in mms.suppressing_mass_ratio(case["order"])]}
        out[key]["distributed"] = [distributed_minimum(base, case, m["S"]) for m in
                                   sorted(out[key]["exact"]["minima"], key=lambda m: m["S"])]
        log(f"   exact N = {res['modes']}: minima at S = {[round(s, 6) for _, s in res['values']]}")
    return out


# ---------------------------------------------------------------------------
# instability width
# ---------------------------------------------------------------------------


def width(design: cs.Design) -> tuple[float, float, float]:
    iv = cs.instability_width(design, near=2.0)
    if not iv.complete:
        raise cs.ConvergenceError(f"instability width at {design}: {iv.status}")
    return float(iv.pd1.omega), float(iv.pd2.omega), float(iv.width)


def widths(S_values, mu2_values, tol: float, log) -> list[dict]:
    rows = []
    for mu2 in mu2_values:
        for S in S_values:
            d = cs.Design(S=S, xi=0.01, mu2=mu2, variant="printed")

            def compute(N, d=d):
                a, b, w = width(exact(d, N))
                return [("PD1", a), ("PD2", b), ("width", w)]

            res = converged(compute, tol, log)
            auto = next((v["auto"] for n, v in TABLE_6_2.items()
                         if cs.cases.TABLE_6_1[n] == (0.01, S, mu2, 0.0, 0.0)), None)
            auto_w = auto["PD2"] - auto["PD1"] if auto and all(isinstance(auto.get(k), float)
                                                                for k in ("PD1", "PD2")) else None
            rows.append({"S": S, "mu2": mu2, "xi": 0.01, "modes": res["modes"], "move": res["move"],
                         "converged": res["converged"],
                         "exact": dict(res["values"]), "printed": dict(zip(("PD1", "PD2", "width"),
                                                                           width(d), strict=True)),
                         "auto_width": auto_w})
            log(f"S {S}, mu2 {mu2}: width exact {rows[-1]['exact']['width']:.6f} (N = {res['modes']}), "
                f"printed {rows[-1]['printed']['width']:.6f}")
    return rows


# ---------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------


def _fmt(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    return f"{x:g}"


def _n(r: dict) -> str:
    """N, and the move to N + 1 where it is not below the tolerance (or N + 1's failure)."""
    if r["converged"]:
        return f"{r['modes']}"
    if r.get("failed"):
        return f"{r['modes']}, **not converged**: the response failed at {r['failed'].split(':')[0]}"
    return f"{r['modes']}, **not converged**: {r['move']:.1e} to N + 1"


def markdown(sup: dict, wid: list, spec: list, meta: dict) -> str:
    out = ["# The headline answers on the reduced exact rod", "",
           f"`python studies/exact_rod_answers.py{' --quick' if meta['quick'] else ''}` "
           f"({meta['cpu_s']:.0f} s CPU, load average {meta['loadavg']}); N: modes of the exact rod, "
           f"one more mode moves every number of its row by < {meta['tol']:g}.", "",
           "## Suppressing mass ratios", "",
           "| resonance | exact rod: local minima S (N) | amplitude at the minima | multistart SCP | "
           "distributed rod, eta 0.0025 / 0.00125 -> 0 | "
           "printed (4.21): minima S | MMS (`mms.suppressing_mass_ratio`) | dissertation's text |",
           "|---|---|---|---|---|---|---|---|"]
    for r in sup.values():
        c, e, p = r["case"], r["exact"], r["printed"]
        mins = sorted(e["minima"], key=lambda m: m["S"])
        pmins = sorted(p["minima"], key=lambda m: m["S"])
        s_exact = ", ".join(f"{m['S']:.5f}" for m in mins)
        a_exact = ", ".join(f"{m['amplitude']:.3e}" for m in mins)
        s_printed = ", ".join(f"{m['S']:.5f}" for m in pmins)
        s_mms = ", ".join(f"{s:.5f}" for s in r["mms"])
        s_dist = "; ".join(f"{x['S'][0]:.5f} / {x['S'][1]:.5f} -> {x['limit']:.5f}" for x in r["distributed"])
        out.append(f"| {c['label']} (xi {c['xi']}, mu2 {c['mu2']}) | {s_exact} ({_n(r)}) | {a_exact} | "
                   f"{e['multistart_S']:.5f} | {s_dist} | {s_printed} | {s_mms} | "
                   f"about {c['dissertation_S']} |")
    out += ["", "## Principal instability width (xi 0.01)", "",
            "| S | mu2 | exact: PD1, PD2 | exact width (N) | printed width | change | dissertation (AUTO) |",
            "|---|---|---|---|---|---|---|"]
    for r in wid:
        e, p = r["exact"], r["printed"]
        out.append(f"| {r['S']:g} | {r['mu2']:g} | {e['PD1']:.5f}, {e['PD2']:.5f} | {e['width']:.5f} "
                   f"({_n(r)}) | {p['width']:.5f} | {100 * (e['width'] / p['width'] - 1):+.1f} % | "
                   f"{_fmt(r['auto_width'])} |")
    out += ["", "## Table 6.1's special points (Omega 0.3..3.0)", "",
            "| case | xi, S, mu2, mu3, mu4 | N | exact rod | printed (4.21) "
            "| dissertation's AUTO (Table 6.2) |",
            "|---|---|---|---|---|---|"]
    for r in spec:
        d = r["design"]
        auto = r["auto"]
        auto_s = "not in the table" if auto is None else ", ".join(
            f"{k} {_fmt(v)}" for k, v in auto.items())
        out.append(f"| {r['case']} | {d['xi']:g}, {d['S']:g}, {d['mu2']:g}, {d['mu3']:g}, {d['mu4']:g} | "
                   f"{_n(r)} | {', '.join(f'{k} {w:.5f}' for k, w in r['exact'])} | "
                   f"{', '.join(f'{k} {w:.5f}' for k, w in r['printed'])} | {auto_s} |")
    out.append("")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "studies" / "out" / "exact_rod_answers"))
    ap.add_argument("--quick", action="store_true",
                    help="three cases, N = 3 against 4 only, coarse S grid, fewer widths")
    ap.add_argument("--cases", default=None, help="comma-separated Table 6.1 cases (default all 27)")
    ap.add_argument("--tol", type=float, default=1e-4, help="mode convergence: largest move with N + 1")
    ap.add_argument("--only", default="suppressing,width,points",
                    help="comma-separated parts: suppressing, width, points")
    ap.add_argument("--max-modes", type=int, default=N_MAX,
                    help=f"points part: the most modes tried ({N_FIRST + 1}..8, default {N_MAX})")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    if not args.tol > 0:
        raise SystemExit("--tol: must be > 0")
    if not N_FIRST < args.max_modes <= 8:
        raise SystemExit(f"--max-modes: must be {N_FIRST + 1}..8")
    log = (lambda s: None) if args.quiet else (lambda s: print(s, flush=True))
    cases = (tuple(int(c) for c in args.cases.split(",")) if args.cases
             else QUICK_CASES if args.quick else tuple(cs.cases.TABLE_6_1))
    parts = set(args.only.split(","))
    if parts - {"suppressing", "width", "points"}:
        raise SystemExit(f"--only: parts are suppressing, width, points (got {args.only})")
    n_max = min(args.max_modes, N_FIRST + 1) if args.quick else args.max_modes
    t0 = time.process_time()
    out = Path(args.out)

    def write(sup, wid, spec) -> str:
        meta = {"cpu_s": time.process_time() - t0, "loadavg": [round(x, 2) for x in os.getloadavg()],
                "quick": args.quick, "tol": args.tol, "cases": list(cases), "omega": OMEGA,
                "parts": sorted(parts), "cases_done": [r["case"] for r in spec]}
        md = markdown(sup, wid, spec, meta)
        files.write_text(out / "exact_rod_answers.md", md)
        files.write_json(out / "data.json", {"meta": meta, "suppressing": sup, "widths": wid,
                                           "special_points": spec})
        return md

    sup = suppressing(args.tol, 101 if args.quick else None, log) if "suppressing" in parts else {}
    wid = widths(WIDTH_S[::2] if args.quick else WIDTH_S, WIDTH_MU2[1:2] if args.quick else WIDTH_MU2,
                 args.tol, log) if "width" in parts else []
    spec = (special_points(cases, args.tol, log, lambda rows: write(sup, wid, rows), n_max)
            if "points" in parts else [])
    log(write(sup, wid, spec))
    return 0


if __name__ == "__main__":
    sys.exit(main())
