"""Which of the dissertation's single-mode conclusions survive more flexural modes?

The dissertation analyses one pinned-pinned mode (eq. 4.21) and justifies it by
citation only.  This study repeats its main numbers with the Galerkin rod of
N = 1..4 modes (cranksynth.rod.galerkin; ``Design(..., modes=N)``), through
the toolkit itself:

1. **special points**: every LP, PD and NS of the frequency response over
   Omega 0.3..5 (the second mode's resonance near 4 included) for the Table 6.1
   cases, N = 1..4 side by side (``cs.modal_convergence``), with the change from
   N - 1 to N;
2. **instability widths**: PD2 - PD1 of the principal parametric resonance per N;
3. **the suppressing mass ratio**: the S that minimizes the Omega = 1/2
   superharmonic (2nd harmonic of the mid-span deflection), per N, beside the
   single-mode MMS value 0.1079 (docs/mms.md) and the dissertation's "about 0.11";
4. **conclusions** stated from the numbers (summary.md).

Usage::

    python studies/modal_convergence.py [--out DIR] [--cases 1-27] [--quick]

Writes ``summary.md``, ``data.json`` and ``fig_modal_convergence.png`` into
``--out`` (default studies/out/modal_convergence), each file whole or not at all.
The default runs cases 2, 5, 8, 14, 23 and 26 (about 5 minutes on the shared 2-core
machine); ``--cases 1-27`` all of them; ``--quick`` cases 5 and 8 with N = 1..3 on
Omega 0.3..3.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cranksynth as cs  # noqa: E402
from cranksynth import files  # noqa: E402
from cranksynth.analysis import design as dz  # noqa: E402

DEFAULT_CASES = (2, 5, 8, 14, 23, 26)

#: The single-mode MMS value of the suppressing mass ratio (docs/mms.md).
MMS_S_HALF = 0.107927


def _cases(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out.extend(range(int(a), int(b or a) + 1))
    return out


def special_points(cases: list[int], modes: tuple, omega: tuple) -> dict:
    rows = {}
    for n in cases:
        t0 = time.perf_counter()
        mc = cs.modal_convergence(cs.case(n), omega=omega, modes=modes, near=2.0)
        rows[n] = {"rows": mc.rows,
                   "widths": {str(k): (None if iv is None else
                                       {"width": iv.width, "status": iv.status.value,
                                        "pd1": None if iv.pd1 is None else iv.pd1.omega,
                                        "pd2": None if iv.pd2 is None else iv.pd2.omega})
                              for k, iv in mc.widths.items()},
                   "seconds": time.perf_counter() - t0}
        print(f"case {n}: {len(mc.rows)} points, {rows[n]['seconds']:.1f} s", flush=True)
    return rows


def suppressing_mass_ratio(modes: tuple) -> dict:
    """S minimizing the 2nd harmonic at Omega = 1/2 (xi 0.01, mu2 0.02), per N (global multistart)."""
    out = {}
    for n in modes:
        base = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="galerkin", modes=n)
        prob = dz.DesignProblem(base=base, variables={"S": (0.0, 1.0)},
                                objective=dz.superharmonic_amplitude(order=2, omega=0.5))
        t0 = time.perf_counter()
        res = cs.optimize(prob, method="multistart", grid=5)
        out[str(n)] = {"S": float(res.design.S), "objective": float(res.objective),
                       "success": bool(res.ok), "seconds": time.perf_counter() - t0}
        print(f"N = {n}: S* = {res.design.S:.6f} (2|c_2| = {res.objective:.4e})", flush=True)
    return out


def _max_change(data: dict, kind: str, modes: tuple) -> tuple[float, float]:
    """Largest |Omega_last - Omega_1| and |Omega_last - Omega_prev| over the points of a
    kind that the single-mode model has too (the others are new: :func:`_new_points`)."""
    d1, dl = 0.0, 0.0
    first, prev, last = str(modes[0]), str(modes[-2]), str(modes[-1])
    for case in data.values():
        for r in case["rows"]:
            w = r["omega"]
            if r["kind"] != kind or w.get(first) is None or w.get(last) is None:
                continue
            d1 = max(d1, abs(w[last] - w[first]))
            if w.get(prev) is not None:
                dl = max(dl, abs(w[last] - w[prev]))
    return d1, dl


def _new_points(data: dict, modes: tuple) -> list[str]:
    """Points of the largest N that the single-mode model does not have."""
    first, last = str(modes[0]), str(modes[-1])
    return [f"case {case} {r['label']} at {r['omega'][last]:.4f}" for case, c in data.items()
            for r in c["rows"] if r["omega"].get(first) is None and r["omega"].get(last) is not None]


def summary(data: dict) -> str:
    modes = tuple(data["modes"])
    first, last = str(modes[0]), str(modes[-1])
    lines = [f"# Modal convergence: N = {', '.join(map(str, modes))} modes, Omega "
             f"{data['omega'][0]:g}..{data['omega'][1]:g}", ""]
    head = " | ".join(f"N = {n}" for n in modes)
    lines += [f"| case | point | {head} | N={modes[-1]} - N={modes[0]} |",
              "|---|---|" + "---|" * (len(modes) + 1)]
    for case, c in data["special_points"].items():
        for r in c["rows"]:
            ws = [r["omega"].get(str(n)) for n in modes]
            diff = (ws[-1] - ws[0]) if ws[0] is not None and ws[-1] is not None else None
            cells = " | ".join("-" if w is None else f"{w:.7f}" for w in ws)
            lines.append(f"| {case} | {r['label']} | {cells} | {'-' if diff is None else f'{diff:+.2e}'} |")
    lines += ["", "## Instability widths (principal parametric resonance)", "",
              "| case | " + " | ".join(f"N = {n}" for n in modes) + " |", "|---|" + "---|" * len(modes)]
    for case, c in data["special_points"].items():
        ws = [c["widths"].get(str(n)) for n in modes]
        cells = " | ".join("-" if w is None else (f"{w['width']:.6f}" if w["status"] == "complete"
                                                  else w["status"]) for w in ws)
        lines.append(f"| {case} | {cells} |")
    lp1, lpl = _max_change(data["special_points"], "LP", modes)
    pd1, pdl = _max_change(data["special_points"], "PD", modes)
    sm = data["suppressing_S"]
    new = _new_points(data["special_points"], modes)
    lines += ["", "## The suppressing mass ratio (Omega = 1/2, xi 0.01, mu2 0.02)", "",
              "| N | S* | 2 abs(c_2) at S* |", "|---|---|---|"]
    for n in modes:
        lines.append(f"| {n} | {sm[str(n)]['S']:.6f} | {sm[str(n)]['objective']:.4e} |")
    s_spread = max(v["S"] for v in sm.values()) - min(v["S"] for v in sm.values())
    lines += ["", "## Conclusions", "",
              f"- **Folds** (primary resonance): from N = {first} to {last} they move by at most {lp1:.1e} "
              f"in Omega, and by {lpl:.1e} between the last two N: the single-mode folds hold to "
              f"{'about 1e-3' if lp1 < 5e-3 else f'{lp1:.0e}'}.",
              f"- **Period doublings / instability interval**: PD points move by at most {pd1:.1e} from N = "
              f"{first} to {last} ({pdl:.1e} between the last two N): the single-mode interval is right to "
              "that size; its width changes accordingly (table above).",
              f"- **The suppression of the Omega = 1/2 superharmonic** survives, but its mass ratio moves: "
              f"S* = {sm[first]['S']:.4f} with N = {first}, {sm[last]['S']:.4f} with N = {last} (spread "
              f"{s_spread:.1e}; MMS single mode {MMS_S_HALF}, the dissertation's 'about 0.11').",
              "- **New with more modes** (the single-mode model has none of them): "
              + ("; ".join(new) if new else "nothing in this range") + ". Near Omega = 4 the second mode "
              "resonates (mid-span, a node of sin 2 pi x, then underestimates the deflection: use the span "
              "maximum); near omega_1 + omega_2 = 5 a complex pair can leave the unit circle (NS).", ""]
    return "\n".join(lines)


def figure(data: dict, path: Path) -> None:
    import matplotlib.pyplot as plt

    modes = tuple(data["modes"])
    fig, ax = plt.subplots(figsize=(7, 4))
    for case, c in data["special_points"].items():
        for r in c["rows"]:
            w0 = r["omega"].get(str(modes[-1]))
            ys = [abs(r["omega"][str(n)] - w0) if r["omega"].get(str(n)) is not None and w0 is not None
                  else np.nan for n in modes[:-1]]
            ax.semilogy(modes[:-1], np.maximum(ys, 1e-12), "o-", lw=0.8, ms=3,
                        label=f"case {case} {r['label']}")
    ax.set_xlabel("number of modes N")
    ax.set_ylabel(f"|Omega_N - Omega_{modes[-1]}|")
    ax.set_title("Special points against the number of Galerkin modes", fontsize=9)
    ax.legend(fontsize=5, ncol=3, frameon=False)
    fig.tight_layout()
    files.save_figure(fig, path, dpi=130)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "studies" / "out" / "modal_convergence"))
    ap.add_argument("--cases", type=_cases, default=list(DEFAULT_CASES), help="e.g. 1-27 or 2,5,8")
    ap.add_argument("--quick", action="store_true", help="cases 5 and 8, N = 1..3, Omega 0.3..3")
    args = ap.parse_args(argv)
    cases, modes, omega = (([5, 8], (1, 2, 3), (0.3, 3.0)) if args.quick
                           else (args.cases, (1, 2, 3, 4), (0.3, 5.0)))
    out = Path(args.out)
    t0 = time.perf_counter()
    data = {"modes": list(modes), "omega": list(omega), "cases": cases,
            "special_points": {str(k): v for k, v in special_points(cases, modes, omega).items()},
            "suppressing_S": suppressing_mass_ratio(modes)}
    data["seconds"] = time.perf_counter() - t0
    files.write_json(out / "data.json", data)
    files.write_text(out / "summary.md", summary(data))
    figure(data, out / "fig_modal_convergence.png")
    print(f"written {out} in {data['seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
