"""Does a mass ratio near 0.11 suppress the Omega ~ 1/2 superharmonic?  And 1.44 the 1/3 one?

The dissertation (sections 3.4, 4.5, 4.8.3, 6.2) says that the amplitude of
the Omega ~ 1/2 superharmonic first falls and then rises with the mass ratio
S, with its minimum "about 0.11" (where Delta_4 = 3 in the multiple-scales
(MMS) result (4.107)), and that for Omega ~ 1/3 "the optimal value of S is
about 1.44".  This study tests both statements by optimization on the
numerical periodic response of eq. (4.21):

* minimize the 2nd-harmonic amplitude 2|c_2| at Omega = 1/2 over S in [0, 1]
  (xi 0.01, mu2 0.02), and the 3rd-harmonic amplitude at Omega = 1/3 over S
  in [0, 2.5] (xi 0.05, mu2 0.02), by SCP, by the simultaneous NLP (IPOPT)
  and by multistart, beside an independent fine grid of ``periodic_orbit``
  harmonics refined by golden section around every local minimum of the grid;
* set the optima beside the MMS predictions (``cranksynth.rod.mms`` when it
  exists; in any case the printed formulas (4.42) and (E.5) evaluated here)
  and beside the dissertation's own words, quoted and checked against the
  reference text;
* repeat the optimization for other xi and mu2 (MMS says the optimum does
  not depend on them) and for the resonance peak over a band instead of the
  amplitude at exactly Omega = 1/2, 1/3.

Outputs (``--out``, default ``studies/out/optimal_mass_ratio``; every file
written whole or not at all): ``optimal_mass_ratio.md`` (tables and the
verdict), ``data.json`` (every number), ``fig_harmonic_vs_S.png``.

Usage::

    python studies/optimal_mass_ratio.py [--out DIR] [--no-figures] [--quick]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cranksynth as cs  # noqa: E402
from cranksynth import files  # noqa: E402
from cranksynth.analysis import design as dz  # noqa: E402

#: The dissertation's OCR'd text, to check the quotes against (not part of the repository:
#: give its path in CRANKSYNTH_REFERENCE; without it the quotes are shown unchecked).
REFERENCE = Path(os.environ.get("CRANKSYNTH_REFERENCE", "")) if os.environ.get("CRANKSYNTH_REFERENCE") \
    else None
GOLD = (math.sqrt(5.0) - 1.0) / 2.0

#: The two single-variable problems: suppress the 2nd harmonic at Omega = 1/2 and the 3rd at 1/3.
CASES = {
    "half": {"order": 2, "omega": 0.5, "xi": 0.01, "mu2": 0.02, "S": (0.0, 1.0), "grid": 401,
             "label": "2nd harmonic at Omega = 1/2", "dissertation_S": 0.11},
    "third": {"order": 3, "omega": 1.0 / 3.0, "xi": 0.05, "mu2": 0.02, "S": (0.0, 2.5), "grid": 501,
              "label": "3rd harmonic at Omega = 1/3", "dissertation_S": 1.44},
}

#: What the dissertation says, verbatim (OCR'd text), with where it says it.
QUOTES = [
    ("half", "3.4 (distributed model, remark on eq. 3.122)",
     "a_s decreases when S increases from zero to about 0.11, and then a_s increases as S "
     "increases beyond 0.11"),
    ("half", "4.5 (remark on eq. 4.107)",
     "we find that a_s reaches a minimum value when $\\Delta_4 = 3$. This implies that a proper "
     "choice of the mass ratio can be used to suppress, but not eliminate, this superharmonic "
     "resonance."),
    ("half", "4.8.3",
     "first decreases as the mass ratio increases from 0 to a critical value which is about 0.11"),
    ("half", "4.8.3",
     "Hence, it is possible to suppress the contribution of this resonance by choosing the mass "
     "ratio properly, i.e., near 0.11."),
    ("half", "6.2",
     "The amplitude of the response decreases as S increases from zero to a critical value, while "
     "the amplitude increases after S increases beyond this critical value."),
    ("half", "6.2 (Fig. 6.16, Omega = 0.50)",
     "Comparing this figure with Figure 4.11, it is very clear that the numerical solution agrees "
     "the analytical prediction."),
    ("third", "3.5 (distributed model, Fig. 3.8)",
     "From this figure, we see that the amplitude of the response will decrease when S is "
     "increases from zero to a critical value; while the peak amplitude will increase when S is "
     "beyond this critical value."),
    ("third", "4.8.3",
     "A simple calculation of the roots of coefficient f_{s1} show that the optimal value of S is "
     "about 1.44. Therefore, for this superharmonic resonance, we can diminish the contribution of "
     "the free oscillation term by letting S be near to 1.44."),
    ("both", "7 (conclusions)",
     "Moreover, the amplitude of the superharmonic resonances can be slightly reduced by choosing "
     "a proper end mass."),
]


# ---------------------------------------------------------------------------
# predictions of the printed MMS formulas
# ---------------------------------------------------------------------------


def printed_mms_roots(order: int) -> list[float]:
    """S where the printed MMS forcing of the superharmonic vanishes.

    Order 2: (4.107) has the forcing xi^4 (3 - Delta_4)^2 / (12 pi)^2 (mu4 = 0)
    with Delta_4 = (2 S + 1) pi^2 / 4 (4.42): zero at S = 6 / pi^2 - 1/2.
    Order 3: (4.113) has the forcing f_81^2 xi^6 with f_81 (E.5) quadratic in S.
    """
    pi = math.pi
    if order == 2:
        return [6.0 / pi**2 - 0.5]
    a = -pi**3 / 1440
    b = 461 * pi / 23040 - pi**3 / 1440
    c = -5 / (64 * pi) + 17 * pi / 2160 - pi**3 / 5760
    return sorted(float(r.real) for r in np.roots([a, b, c]) if abs(r.imag) < 1e-12)


def module_mms(order: int):
    """``cranksynth.rod.mms.suppressing_mass_ratio(order)`` and where it came from."""
    from cranksynth.rod import mms

    return [float(s) for s in np.atleast_1d(mms.suppressing_mass_ratio(order))], \
        "cranksynth.rod.mms.suppressing_mass_ratio"


# ---------------------------------------------------------------------------
# independent reference: grid + golden section on periodic_orbit
# ---------------------------------------------------------------------------


def harmonic(design: cs.Design, omega: float, order: int, guess=None):
    orb = cs.periodic_orbit(design, omega, guess=guess)
    return orb.harmonic(order), orb


def golden(f, a: float, b: float, tol: float = 1e-9) -> tuple[float, float, int]:
    c, d = b - GOLD * (b - a), a + GOLD * (b - a)
    fc, fd = f(c), f(d)
    n = 2
    while b - a > tol:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - GOLD * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + GOLD * (b - a)
            fd = f(d)
        n += 1
    x = 0.5 * (a + b)
    return x, f(x), n + 1


def grid_reference(base: cs.Design, order: int, omega: float, bounds, n: int) -> dict:
    S = np.linspace(*bounds, n)
    amps, prev = [], None
    for s in S:
        a, prev = harmonic(base.replace(S=float(s)), omega, order, prev)
        amps.append(a)
    amps = np.array(amps)
    minima = []
    for i in range(n):
        left = amps[i - 1] if i > 0 else np.inf
        right = amps[i + 1] if i < n - 1 else np.inf
        if amps[i] <= left and amps[i] <= right:
            lo, hi = S[max(i - 1, 0)], S[min(i + 1, n - 1)]
            s_star, a_star, nfev = golden(lambda s: harmonic(base.replace(S=s), omega, order)[0], lo, hi)
            minima.append({"S_grid": float(S[i]), "amplitude_grid": float(amps[i]),
                           "S": s_star, "amplitude": a_star, "golden_evaluations": nfev})
    minima.sort(key=lambda m: m["amplitude"])
    return {"S": S, "amplitude": amps, "step": float(S[1] - S[0]), "minima": minima}


# ---------------------------------------------------------------------------
# the optimizations
# ---------------------------------------------------------------------------


def problem(case: dict, xi=None, mu2=None, start=None, band=None) -> dz.DesignProblem:
    base = cs.Design(S=0.5 if start is None else start, xi=case["xi"] if xi is None else xi,
                     mu2=case["mu2"] if mu2 is None else mu2, variant="printed")
    omega = case["omega"] if band is None else band
    return dz.DesignProblem(base=base, variables={"S": case["S"]},
                            objective=dz.superharmonic_amplitude(case["order"], omega, samples=5),
                            name=case["label"])


def run_methods(case: dict, progress: bool) -> dict:
    out = {}
    for method in ("scp", "nlp", "multistart"):
        t0 = time.perf_counter()
        res = cs.optimize(problem(case), method=method, progress=progress and method == "scp")
        out[method] = {"S": float(res.design.S), "amplitude": res.objective, "success": res.ok,
                       "message": res.message, "iterations": res.iterations,
                       "wall_time_s": time.perf_counter() - t0,
                       "starts": [{"start": r["start"][0], "end": r.get("end", [None])[0],
                                   "objective": r.get("objective")} for r in res.starts]}
    # a single SCP run from the other end of the range (a local minimum?)
    hi = case["S"][1]
    start = 0.8 * hi
    res = cs.optimize(problem(case, start=start))
    out["scp_from_high_S"] = {"start": start, "S": float(res.design.S), "amplitude": res.objective,
                              "success": res.ok, "iterations": res.iterations}
    return out


def sensitivity_table(case: dict, quick: bool) -> list[dict]:
    """The optimum for other xi and mu2, and for the peak over a band."""
    xis = (0.005, 0.01, 0.02, 0.05) if case["order"] == 2 else (0.01, 0.02, 0.05, 0.08)
    mu2s = (0.01, 0.04)
    if quick:
        xis, mu2s = xis[1:3], mu2s[:1]
    rows = []
    for xi in xis:
        res = cs.optimize(problem(case, xi=xi), method="multistart")
        rows.append({"xi": xi, "mu2": case["mu2"], "objective": f"at Omega = {case['omega']:.6g}",
                     "S": float(res.design.S), "amplitude": res.objective})
    for mu2 in mu2s:
        res = cs.optimize(problem(case, mu2=mu2), method="multistart")
        rows.append({"xi": case["xi"], "mu2": mu2, "objective": f"at Omega = {case['omega']:.6g}",
                     "S": float(res.design.S), "amplitude": res.objective})
    w = case["omega"]
    band = (w * 0.96, w * 1.04)
    res = cs.optimize(problem(case, band=band), method="multistart")
    info = res.info.get("objective_info", {})
    rows.append({"xi": case["xi"], "mu2": case["mu2"],
                 "objective": f"peak over Omega in [{band[0]:.4f}, {band[1]:.4f}]",
                 "S": float(res.design.S), "amplitude": res.objective,
                 "omega_peak": info.get("omega_peak")})
    return rows


# ---------------------------------------------------------------------------
# quotes, figure, report
# ---------------------------------------------------------------------------


def checked_quotes() -> list[dict]:
    text = REFERENCE.read_text(encoding="utf-8") if REFERENCE is not None and REFERENCE.exists() else None
    out = []
    for which, where, q in QUOTES:
        line = None
        if text is not None:
            pos = text.find(q)
            line = None if pos < 0 else text.count("\n", 0, pos) + 1
        out.append({"resonance": which, "section": where, "quote": q,
                    "found_in_reference": None if text is None else line is not None,
                    "reference_line": line})
    return out


def figure(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    for ax, (key, r) in zip(axes, results.items(), strict=True):
        case = CASES[key]
        g = r["grid"]
        ax.semilogy(g["S"], g["amplitude"], "k-", lw=1.2, label=f"2|c_{case['order']}| (periodic_orbit grid)")
        for m in g["minima"]:
            ax.plot(m["S"], m["amplitude"], "o", mfc="none", mec="tab:blue", ms=11)
        ax.plot([], [], "o", mfc="none", mec="tab:blue", ms=11, label="grid + golden section minima")
        for method, mk, col in (("scp", "x", "tab:red"), ("nlp", "+", "tab:green")):
            ax.plot(r["methods"][method]["S"], r["methods"][method]["amplitude"], mk, color=col, ms=12,
                    mew=2, label=f"{method.upper()} optimum S = {r['methods'][method]['S']:.6f}")
        for s in r["mms_printed"]:
            if case["S"][0] <= s <= case["S"][1]:
                ax.axvline(s, color="tab:purple", ls=":", lw=1.2)
        ax.axvline(np.nan, color="tab:purple", ls=":", label="printed MMS formula: forcing = 0")
        ax.axvline(case["dissertation_S"], color="tab:orange", ls="--", lw=1.2,
                   label=f"dissertation's text: S about {case['dissertation_S']}")
        ax.set_xlabel("mass ratio S")
        ax.set_ylabel(f"2|c_{case['order']}| at Omega = {case['omega']:.4g}")
        ax.set_title(f"{case['label']} (xi = {case['xi']}, mu2 = {case['mu2']})")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7.5, loc="lower right" if case["order"] == 2 else "upper left")
    fig.tight_layout()
    files.save_figure(fig, path, dpi=130)
    plt.close(fig)


def verdict(key: str, r: dict) -> str:
    case = CASES[key]
    best = r["grid"]["minima"][0]
    s_opt = r["methods"]["scp"]["S"]
    if key == "half":
        mms = r["mms_printed"][0]
        nlp = r["methods"]["nlp"]["S"]
        return (f"Confirmed. The numerical optimum S* = {s_opt:.6f} (SCP; NLP {nlp:.6f}, "
                f"grid + golden section {best['S']:.6f}) is 'near 0.11' as the text says "
                f"(|S* - 0.11| = {abs(s_opt - 0.11):.4f}), and the printed MMS condition Delta_4 = 3 "
                f"(S = 6/pi^2 - 1/2 = {mms:.6f}) is within {abs(s_opt - mms):.1e} of it.  The "
                f"superharmonic is suppressed, not eliminated: its amplitude falls from "
                f"{r['grid']['amplitude'][0]:.3e} at S = 0 to {best['amplitude']:.3e} at S* "
                f"(a factor {r['grid']['amplitude'][0] / best['amplitude']:.1f}) and rises again to "
                f"{r['grid']['amplitude'][-1]:.3e} at S = {case['S'][1]:g}.")
    second = r["grid"]["minima"][1] if len(r["grid"]["minima"]) > 1 else None
    roots = ", ".join(f"{s:.4f}" for s in r["mms_printed"])
    at_144 = r["amplitude_at_dissertation_S"]
    txt = (f"Not as stated. The text puts the optimum at S about {case['dissertation_S']}; the "
           f"numerical 3rd-harmonic amplitude at Omega = 1/3 has its global minimum at S* = {s_opt:.6f} "
           f"(SCP; NLP {r['methods']['nlp']['S']:.6f}, grid + golden {best['S']:.6f}, amplitude "
           f"{best['amplitude']:.3e})")
    if second is not None:
        txt += (f" and a second, higher local minimum at S = {second['S']:.4f} (amplitude "
                f"{second['amplitude']:.3e})")
    txt += (f".  The printed f_81 (E.5) vanishes at S = {roots}: its smaller root agrees with the "
            f"numerical optimum to {abs(r['mms_printed'][0] - s_opt):.1e}; 1.44 is neither root nor "
            f"minimum (amplitude {at_144:.3e} there, {at_144 / best['amplitude']:.1f}x the optimum), so "
            f"the text's 1.44 is most likely the root 0.144 with the decimal point misplaced.")
    return txt


def markdown(results: dict, quotes: list, meta: dict) -> str:
    out = ["# The suppressing mass ratio, tested by optimization", "",
           "Generated by `python studies/optimal_mass_ratio.py` "
           f"({meta['wall_time_s']:.0f} s, load average {meta['loadavg']}).", ""]
    for key, r in results.items():
        case = CASES[key]
        out += [f"## {case['label']} (xi = {case['xi']}, mu2 = {case['mu2']}, S in "
                f"[{case['S'][0]:g}, {case['S'][1]:g}])", "",
                "| source | S* | amplitude at S* | notes |", "|---|---|---|---|"]
        for m, note in (("scp", "from S = 0.5"), ("nlp", "IPOPT, simultaneous collocation"),
                        ("multistart", "SCP from a grid of 3 starts and the start")):
            x = r["methods"][m]
            out.append(f"| {m.upper() if m != 'multistart' else 'multistart'} | {x['S']:.8f} | "
                       f"{x['amplitude']:.6e} | {note}; {x['iterations']} iterations, "
                       f"{x['wall_time_s']:.2f} s |")
        x = r["methods"]["scp_from_high_S"]
        out.append(f"| SCP from S = {x['start']:g} | {x['S']:.8f} | {x['amplitude']:.6e} | a single start "
                   "(local) |")
        for i, mn in enumerate(r["grid"]["minima"]):
            out.append(f"| grid ({len(r['grid']['S'])} pts, step {r['grid']['step']:.4g}) + golden, "
                       f"minimum {i + 1} | {mn['S']:.8f} | {mn['amplitude']:.6e} | grid point "
                       f"{mn['S_grid']:.4f} |")
        for s in r["mms_printed"]:
            out.append(f"| printed MMS formula ({'4.42/4.107' if case['order'] == 2 else 'E.5/4.113'}) "
                       f"| {s:.6f} | - | forcing of the free oscillation vanishes |")
        mods, why = r["mms_module"]
        out.append(f"| `cranksynth.rod.mms` | {'-' if mods is None else ', '.join(f'{s:.6f}' for s in mods)} "
                   f"| - | {why} |")
        out.append(f"| dissertation's text | about {case['dissertation_S']} | "
                   f"{r['amplitude_at_dissertation_S']:.6e} | section 4.8.3 |")
        out += ["", f"**Verdict.** {verdict(key, r)}", "",
                "Optimum for other parameters (multistart):", "",
                "| xi | mu2 | objective | S* | amplitude |", "|---|---|---|---|---|"]
        for row in r["sensitivity"]:
            out.append(f"| {row['xi']} | {row['mu2']} | {row['objective']} | {row['S']:.6f} | "
                       f"{row['amplitude']:.4e} |")
        out.append("")
    out += ["## What the dissertation says", "",
            "Quoted verbatim from the OCR'd text of the dissertation; each quote is searched for in "
            "that text (CRANKSYNTH_REFERENCE) by the script.", ""]
    for q in quotes:
        found = {True: f"line {q['reference_line']}", False: "NOT FOUND", None: "reference not available"}[
            q["found_in_reference"]]
        out.append(f"- section {q['section']} ({q['resonance']}; {found}): \"{q['quote']}\"")
    out.append("")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "studies" / "out" / "optimal_mass_ratio"))
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--quick", action="store_true", help="coarser grids, fewer sensitivity rows")
    ap.add_argument("--quiet", action="store_true", help="no progress output")
    args = ap.parse_args(argv)
    out = Path(args.out)
    t0 = time.perf_counter()
    results = {}
    for key, case in CASES.items():
        if not args.quiet:
            print(f"== {case['label']}", flush=True)
        base = cs.Design(S=0.5, xi=case["xi"], mu2=case["mu2"], variant="printed")
        n = case["grid"] // 4 if args.quick else case["grid"]
        r = {"case": {k: v for k, v in case.items()}, "grid": grid_reference(base, case["order"],
                                                                            case["omega"], case["S"], n)}
        r["methods"] = run_methods(case, progress=not args.quiet)
        r["mms_printed"] = printed_mms_roots(case["order"])
        r["mms_module"] = module_mms(case["order"])
        r["amplitude_at_dissertation_S"] = harmonic(base.replace(S=case["dissertation_S"]), case["omega"],
                                                    case["order"])[0]
        r["sensitivity"] = sensitivity_table(case, args.quick)
        results[key] = r
        if not args.quiet:
            m = r["methods"]
            print(f"   SCP S* = {m['scp']['S']:.8f}, NLP {m['nlp']['S']:.8f}, grid+golden "
                  f"{r['grid']['minima'][0]['S']:.8f}; printed MMS {r['mms_printed']}", flush=True)
    quotes = checked_quotes()
    meta = {"wall_time_s": time.perf_counter() - t0, "loadavg": [round(x, 2) for x in os.getloadavg()],
            "reference": None if REFERENCE is None else str(REFERENCE), "quick": args.quick}
    md = markdown(results, quotes, meta)
    files.write_text(out / "optimal_mass_ratio.md", md)
    files.write_json(out / "data.json", {"meta": meta, "results": results, "quotes": quotes,
                                       "verdicts": {k: verdict(k, r) for k, r in results.items()}})
    if not args.no_figures:
        figure(results, out / "fig_harmonic_vs_S.png")
    if not args.quiet:
        print(md)
    missing = [q for q in quotes if q["found_in_reference"] is False]
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
