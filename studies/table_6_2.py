"""Reproduce Table 6.2 and the frequency-response figures of chapter 6.

For all 27 cases of Table 6.1 the period-1 frequency response, Omega 0.3 to
3.0, is continued with :func:`cranksynth.frequency_response`, and its folds
(LP) and period doublings (PD) are set beside the dissertation's Table 6.2
("Comparison of Bifurcation Data": an "Analytical" (method of multiple
scales) and an "AUTO" column), transcribed below as data.  By default the three
single-mode variants are computed: "printed" (eq. 4.21 as printed, the
package default), "consistent" (the term-by-term nondimensionalization of
eq. 4.20) and "galerkin" (the one-mode Galerkin projection of the beam
equation with the axial force 4.9), see docs/model.md.

Outputs (in ``--out``, default ``studies/out/table_6_2``; each file written
whole or not at all):

* ``table_6_2.md``   summary and the comparison table (Markdown);
* ``table_6_2.csv``  the same table, one row per point;
* ``fig_6_1.png``    case 5: response, period-2 branches, simulations from rest;
* ``fig_6_4.png``    cases 1, 4, 7 (S = 0, xi = 0.005, 0.01, 0.05);
* ``fig_6_5.png``    cases 2, 5, 8 (S = 0.5);
* ``fig_6_6.png``    cases 3, 6, 9 (S = 1);
* ``fig_6_12.png``   cases 4, 5, 6 (xi = 0.01, S = 0, 0.5, 1);
* ``fig_6_13.png``   cases 7, 8, 9 (xi = 0.05);
* ``data.json``      every number: the published table, every branch, the
  matched rows, the simulations, timings.

Usage::

    python studies/table_6_2.py [--out DIR] [--variants printed,consistent,galerkin] [--no-figures]

How points are paired.  The table's labels are not used consistently (for
cases 6, 21 and 27 the AUTO column's LP1 is the lower-Omega fold, for the
other cases the higher one), so each published number is paired with the
computed point of the same kind that makes the total distance smallest
(optimal assignment); the published label is kept beside it.  A published
"-" (no such point) or blank is ``None``; "PD2 > 3.00" is kept as the
string ``"> 3.00"``, and agrees with a computation that finds no PD2 below
Omega = 3.0.
"""

from __future__ import annotations

import argparse
import csv
import io
import itertools
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cranksynth as cs  # noqa: E402
from cranksynth import files  # noqa: E402

OMEGA = (0.3, 3.0)

# ---------------------------------------------------------------------------
# Table 6.2 of the dissertation ("Comparison of Bifurcation Data", chapter 6), as
# printed.  Per case: "analytical" and "auto" dicts keyed LP1 LP2 PD1
# PD2.  A float is a printed number; None is a printed "-" (or, case 18's AUTO
# PD cells, a blank); a string is an inequality as printed.  A key that is
# absent is a row the table does not print (the S = 0 cases have no LP row).
# Cases 10, 11, 12 and 24 are not in the table at all.  Values are copied
# verbatim, including the ones that look like misprints (case 2 analytical
# LP2 = 0.999, case 8 analytical LP2 = -2.8534, case 26 analytical PD2 = 2.0906).
# ---------------------------------------------------------------------------


def _c(ana, auto):
    return {"analytical": ana, "auto": auto}


TABLE_6_2: dict[int, dict[str, dict[str, float | str | None]]] = {
    1: _c({"PD1": 1.9855, "PD2": 2.0145}, {"PD1": 1.9700, "PD2": 2.0330}),
    2: _c({"LP1": 0.9711, "LP2": 0.999, "PD1": 1.9549, "PD2": 2.0451},
          {"LP1": None, "LP2": None, "PD1": 1.9131, "PD2": 2.1013}),
    3: _c({"LP1": 0.9270, "LP2": 0.9643, "PD1": 1.9287, "PD2": 2.0713},
          {"LP1": 0.9505, "LP2": 0.9390, "PD1": 1.8680, "PD2": 2.1670}),
    4: _c({"PD1": 1.9549, "PD2": 2.0450}, {"PD1": 1.9153, "PD2": 2.0996}),
    5: _c({"LP1": 0.8477, "LP2": 0.9296, "PD1": 1.9034, "PD2": 2.0966},
          {"LP1": 0.9353, "LP2": 0.9104, "PD1": 1.8290, "PD2": 2.2312}),
    6: _c({"LP1": 0.6925, "LP2": 0.9092, "PD1": 1.8533, "PD2": 2.1467},
          {"LP1": 0.8582, "LP2": 0.9215, "PD1": 1.7564, "PD2": 2.3909}),
    7: _c({"PD1": 1.7541, "PD2": 2.2459}, {"PD1": 1.6354, "PD2": 2.8600}),
    8: _c({"LP1": 0.7830, "LP2": -2.8534, "PD1": 1.5067, "PD2": 2.4931},
          {"LP1": 0.8430, "LP2": 0.7003, "PD1": 1.3593, "PD2": "> 3.00"}),
    9: _c({"LP1": None, "LP2": None, "PD1": 1.2600, "PD2": 2.7400},
          {"LP1": 0.8133, "LP2": 0.5956, "PD1": 1.0936, "PD2": "> 3.00"}),
    13: _c({"PD1": 1.9711, "PD2": 2.0289}, {"PD1": 1.9460, "PD2": 2.0664}),
    14: _c({"LP1": None, "LP2": None, "PD1": 1.9098, "PD2": 2.0902},
           {"LP1": None, "LP2": None, "PD1": 1.8406, "PD2": 2.2169}),
    15: _c({"LP1": 0.94222, "LP2": 0.9985, "PD1": 1.8575, "PD2": 2.1425},
           {"LP1": None, "LP2": None, "PD1": 1.7637, "PD2": 2.3811}),
    16: _c({"PD1": 1.7565, "PD2": 2.2435}, {"PD1": 1.6382, "PD2": 2.8602}),
    17: _c({"LP1": 0.7873, "LP2": None, "PD1": 1.5081, "PD2": 2.4919},
           {"LP1": 0.8473, "LP2": 0.7799, "PD1": 1.3625, "PD2": "> 3.0"}),
    18: _c({"LP1": 0.7293, "LP2": None, "PD1": 1.2609, "PD2": 2.7391},
           {"LP1": 0.8150, "LP2": None, "PD1": None, "PD2": None}),
    19: _c({"PD1": 1.9542, "PD2": 2.0458}, {"PD1": 1.8882, "PD2": 2.1314}),
    20: _c({"LP1": 0.8477, "LP2": None, "PD1": 1.9030, "PD2": 2.0970},
           {"LP1": 0.9376, "LP2": 0.9120, "PD1": 1.8156, "PD2": 2.2493}),
    21: _c({"LP1": 0.6925, "LP2": None, "PD1": 1.8531, "PD2": 2.1469},
           {"LP1": 0.8612, "LP2": 0.9202, "PD1": 1.7481, "PD2": 2.4045}),
    22: _c({"PD1": 1.7509, "PD2": 2.2491}, {"PD1": 1.5537, "PD2": None}),
    23: _c({"LP1": 0.7830, "LP2": None, "PD1": 1.5053, "PD2": 2.4947},
           {"LP1": None, "LP2": None, "PD1": 1.3400, "PD2": None}),
    25: _c({"PD1": 1.9549, "PD2": 2.0450}, {"PD1": 1.9141, "PD2": 2.1009}),
    26: _c({"LP1": 0.8477, "LP2": 0.9296, "PD1": 1.9034, "PD2": 2.0906},
           {"LP1": 0.9376, "LP2": 0.9088, "PD1": 1.8283, "PD2": 2.2319}),
    27: _c({"LP1": 0.6925, "LP2": 0.9092, "PD1": 1.8533, "PD2": 2.1467},
           {"LP1": 0.8554, "LP2": 0.9210, "PD1": 1.7560, "PD2": 2.3915}),
}

#: Figure of the dissertation -> the cases it shows.
FIGURES = {
    "6.4": (1, 4, 7), "6.5": (2, 5, 8), "6.6": (3, 6, 9),
    "6.12": (4, 5, 6), "6.13": (7, 8, 9),
}

#: Speeds of the simulations from rest in the Fig. 6.1 equivalent (LSODE in the dissertation).
SIM_OMEGAS = (0.4, 0.5, 0.7, 0.85, 0.9, 0.95, 1.0, 1.1, 1.3, 1.6, 1.9, 2.0, 2.1, 2.2, 2.5, 2.9)

KINDS = ("LP", "PD")


# ---------------------------------------------------------------------------
# Pairing
# ---------------------------------------------------------------------------


def assign(targets: list[float], values: list[float]) -> dict[int, int]:
    """Optimal pairing of values to targets (min total |difference|), as {value i: target j}.

    Every value is paired when there are at least as many targets; otherwise
    the best ``len(targets)`` values are.
    """
    if not targets or not values:
        return {}
    best, best_cost = {}, math.inf
    if len(values) <= len(targets):
        for perm in itertools.permutations(range(len(targets)), len(values)):
            cost = sum(abs(values[i] - targets[j]) for i, j in enumerate(perm))
            if cost < best_cost:
                best, best_cost = dict(enumerate(perm)), cost
    else:
        for perm in itertools.permutations(range(len(values)), len(targets)):
            cost = sum(abs(values[i] - targets[j]) for j, i in enumerate(perm))
            if cost < best_cost:
                best, best_cost = {i: j for j, i in enumerate(perm)}, cost
    return best


def _computed_rows(n: int, kind: str, points: dict[str, list], variants: list) -> list[dict]:
    """One row per computed point of the first variant, the later variants' points paired in."""
    krows: list[dict] = []
    for sp in (sp for sp in points[variants[0]] if sp.kind == kind):
        krows.append({"case": n, "kind": kind, "label": sp.label,
                      variants[0]: sp.omega, f"{variants[0]}_label": sp.label,
                      f"{variants[0]}_amplitude": sp.amplitude})
    def ref(r):
        for var in variants:
            if r.get(var) is not None:
                return r[var]
        return math.nan

    for var in variants[1:]:
        pts = [sp for sp in points[var] if sp.kind == kind]
        # pair with the rows so far (a row made for an unpaired point of an
        # earlier variant has no first-variant value: pair with what it has)
        got = assign([ref(r) for r in krows], [sp.omega for sp in pts])
        for i, sp in enumerate(pts):
            if i in got:
                r = krows[got[i]]
            else:
                r = {"case": n, "kind": kind, "label": sp.label}
                krows.append(r)
            r[var], r[f"{var}_label"], r[f"{var}_amplitude"] = sp.omega, sp.label, sp.amplitude
    return krows


def _row_for(krows: list[dict], n: int, kind: str, lab: str, col: str, ref=None) -> dict:
    """The row a published entry without a computed partner goes to (made if none)."""
    r = next((r for r in krows if r["label"] == lab and f"{col}_label" not in r
              and (ref is None or not math.isfinite(ref(r)))), None)
    if r is None:
        r = {"case": n, "kind": kind, "label": lab}
        krows.append(r)
    return r


def _attach_published(n: int, kind: str, krows: list[dict], pub: dict, col: str, ref) -> None:
    labels = [lab for lab in (f"{kind}1", f"{kind}2") if lab in pub]
    num = [lab for lab in labels if isinstance(pub[lab], float)]
    # pair numbers with computed points only (rows made for a published
    # "-" or inequality have none)
    computed = [r for r in krows if math.isfinite(ref(r))]
    got = assign([ref(r) for r in computed], [pub[lab] for lab in num])
    for i, lab in enumerate(num):
        r = computed[got[i]] if i in got else _row_for(krows, n, kind, lab, col, ref)
        r[col], r[f"{col}_label"] = pub[lab], lab
    # "-", blanks and inequalities: beside the computed point of the same
    # label if it has no number yet, else on a row of their own
    for lab in labels:
        if lab not in num:
            r = _row_for(krows, n, kind, lab, col)
            r[col], r[f"{col}_label"] = pub[lab], lab


def compare_case(n: int, points: dict[str, list], published: dict | None) -> list[dict]:
    """Rows of the comparison for one case and both kinds.

    ``points[variant]`` is the list of SpecialPoints of that variant's
    branch.  A row is one computed point of the first variant (or of a later
    variant / a published number that nothing pairs with), with the paired
    points and published numbers beside it.
    """
    variants = list(points)
    rows: list[dict] = []

    def ref(r):
        for var in variants:
            if r.get(var) is not None:
                return r[var]
        return math.nan

    for kind in KINDS:
        krows = _computed_rows(n, kind, points, variants)
        for col in ("auto", "analytical"):
            _attach_published(n, kind, krows, (published or {}).get(col, {}), col, ref)
        for r in krows:
            for var in variants:
                for col in ("auto", "analytical"):
                    a, b = r.get(var), r.get(col)
                    r[f"d_{var}_{col}"] = (a - b) if isinstance(a, float) and isinstance(b, float) else None
            r["verdict"] = verdict(r, variants[0], published is not None)
        rows.extend(krows)
    return rows


def verdict(r: dict, var: str, in_table: bool) -> str:
    """How the first variant's point compares with the AUTO column, in words."""
    ours, auto = r.get(var), r.get("auto", "absent")
    if not in_table:
        return "case not in Table 6.2"
    if auto == "absent":
        return "no row in Table 6.2" if ours is not None else ""
    if isinstance(auto, float):
        if ours is None:
            return "AUTO reports it, we do not find it"
        d = abs(ours - auto)
        return "agrees to 1e-3" if d <= 1e-3 else "agrees to 5e-3" if d <= 5e-3 else \
            "agrees to 1e-2" if d <= 1e-2 else f"differs by {d:.3f}"
    if isinstance(auto, str):
        return f"consistent (AUTO {auto}, none found below {OMEGA[1]})" if ours is None else \
            f"AUTO {auto} but found at {ours:.4f}"
    if auto is None:
        return "both: none" if ours is None else "AUTO: none (or blank); we find one"
    return ""


# ---------------------------------------------------------------------------
# Output
# ---------------------------------------------------------------------------


def fmt(x, nd=5) -> str:
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    if isinstance(x, float) and math.isnan(x):
        return ""
    return f"{x:.{nd}f}"


def fmt_d(x) -> str:
    return "" if x is None else f"{x:+.4f}"


def markdown(rows: list[dict], variants: list[str], summary: list[str], timings: dict) -> str:
    out = io.StringIO()
    w = out.write
    w("# Table 6.2 of the dissertation, recomputed\n\n")
    w(f"Frequency response Omega {OMEGA[0]}..{OMEGA[1]} of eq. (4.21) for the 27 cases of Table 6.1, "
      "continued with `cranksynth.frequency_response` (defaults: every LP/PD located to 1e-10 in "
      "Omega), beside the published *Analytical* (MMS) and *AUTO* columns of Table 6.2. "
      "Generated by `studies/table_6_2.py`; see studies/README.md.\n\n")
    w("## Summary\n\n")
    for line in summary:
        w(f"- {line}\n")
    w("\n## Comparison\n\n")
    w("Published labels are shown where they were paired (the table's LP labels are not used "
      "consistently). `d` = ours minus published. '-' = none (a published '-' or blank, or no "
      "point found); an empty cell = no such row in the table.\n\n")
    head = ["case", "point"] + [f"ours ({v})" for v in variants] + ["AUTO", "d AUTO"]
    if len(variants) > 1:
        head += [f"d AUTO ({v})" for v in variants[1:]]
    head += ["Analytical", "d Analytical", f"verdict ({variants[0]} vs AUTO)"]
    w("| " + " | ".join(head) + " |\n")
    w("|" + "---|" * len(head) + "\n")
    for r in rows:
        cells = [str(r["case"]), r["label"]]
        cells += [fmt(r.get(v), 6) for v in variants]
        a = r.get("auto", "absent")
        cells.append("" if a == "absent" else (f"{r['auto_label']} = " + fmt(a, 4)))
        cells.append(fmt_d(r.get(f"d_{variants[0]}_auto")))
        for v in variants[1:]:
            cells.append(fmt_d(r.get(f"d_{v}_auto")))
        a = r.get("analytical", "absent")
        cells.append("" if a == "absent" else (f"{r['analytical_label']} = " + fmt(a, 4)))
        cells.append(fmt_d(r.get(f"d_{variants[0]}_analytical")))
        cells.append(r["verdict"])
        w("| " + " | ".join(cells) + " |\n")
    w("\n## Timings\n\n")
    for v in variants:
        t = timings[v]
        w(f"- {v}: 27 frequency responses in {t['total_s']:.2f} s "
          f"(continuation wall time {t['continuation_s']:.2f} s; slowest case {t['slowest_case']} "
          f"at {t['slowest_s']:.2f} s).\n")
    return out.getvalue()


def csv_text(rows: list[dict], variants: list[str]) -> str:
    cols = ["case", "kind", "label"]
    for v in variants:
        cols += [v, f"{v}_label", f"{v}_amplitude"]
    cols += ["auto", "auto_label", "analytical", "analytical_label"]
    for v in variants:
        cols += [f"d_{v}_auto", f"d_{v}_analytical"]
    cols += ["verdict"]
    buf = io.StringIO()
    wr = csv.writer(buf, lineterminator="\n")
    wr.writerow(cols)
    for r in rows:
        line = []
        for c in cols:
            x = r.get(c, "")
            if c in ("auto", "analytical") and c not in r:
                x = "absent"
            line.append("-" if x is None else (repr(x) if isinstance(x, float) else x))
        wr.writerow(line)
    return buf.getvalue()


def summarize(rows: list[dict], variants: list[str], failures: dict) -> list[str]:
    lines = []
    for v in variants:
        pairs = [(r["auto"], r[v]) for r in rows
                 if isinstance(r.get("auto"), float) and isinstance(r.get(v), float)]
        d = np.array([abs(b - a) for a, b in pairs]) if pairs else np.full(1, np.nan)
        n_pub = sum(isinstance(r.get("auto"), float) for r in rows)
        missing = sum(isinstance(r.get("auto"), float) and r.get(v) is None for r in rows)
        extra = sum(r.get("auto", "absent") is None and isinstance(r.get(v), float) for r in rows)
        both_none = sum(r.get("auto", "absent") is None and r.get(v) is None for r in rows)
        ineq = [(r.get(v) is None) for r in rows if isinstance(r.get("auto"), str)]
        by_kind = {}
        for k in KINDS:
            dk = np.array([abs(r[v] - r["auto"]) for r in rows if r["kind"] == k
                           and isinstance(r.get("auto"), float) and isinstance(r.get(v), float)])
            by_kind[k] = dk if dk.size else np.full(1, np.nan)
        lines.append(
            f"**{v}** vs AUTO: {len(pairs)} of the {n_pub} published AUTO numbers paired with a computed "
            f"point; |d| median {np.median(d):.4f}, max {d.max():.4f}; within 1e-3: "
            f"{int((d <= 1e-3).sum())}, 5e-3: {int((d <= 5e-3).sum())}, 1e-2: {int((d <= 1e-2).sum())}. "
            f"LP |d| median {np.median(by_kind['LP']):.4f} ({len(by_kind['LP'])}), "
            f"PD |d| median {np.median(by_kind['PD']):.4f} ({len(by_kind['PD'])}). "
            f"Published numbers with no computed point: {missing}; computed points where AUTO "
            f"has '-' or a blank: {extra}; both none: {both_none}; 'PD2 > 3' entries consistent: "
            f"{sum(ineq)} of {len(ineq)}.")
        pairs_a = [(r["analytical"], r[v]) for r in rows
                   if isinstance(r.get("analytical"), float) and isinstance(r.get(v), float)]
        da = np.array([abs(b - a) for a, b in pairs_a]) if pairs_a else np.full(1, np.nan)
        lines.append(f"**{v}** vs Analytical (MMS): {len(pairs_a)} pairs, |d| median {np.median(da):.4f}, "
                     f"max {da.max():.4f}.")
        if failures.get(v):
            lines.append(f"**{v}**: failed cases: {failures[v]}")
    return lines


def figures(out: Path, branches: dict[int, object], fig61: dict) -> list[str]:
    from cranksynth.plotting import design_label, plot_branch, plt

    written = []
    for fig_id, cases in FIGURES.items():
        brs = [branches[n] for n in cases]
        labels = [f"case {n}: {design_label(branches[n].design)}" for n in cases]
        fig = plot_branch(brs, label=labels)
        ax = fig.axes[0]
        ax.set_xlim(*OMEGA)
        ax.set_title(f"Fig. {fig_id} equivalent: frequency response, cases "
                     f"{', '.join(map(str, cases))} (solid stable, dashed unstable)", fontsize=9)
        path = out / f"fig_{fig_id.replace('.', '_')}.png"
        files.save_figure(fig, path, dpi=130)
        plt.close(fig)
        written.append(path.name)
    # Fig. 6.1: case 5, its period-2 branches, and simulations from rest
    br = fig61["branch"]
    brs = [br] + [b for _, b in fig61["pd"]]
    labels = [f"case 5 continuation: {design_label(br.design)}"] + \
        [f"period-2 branch from {pd.label}" for pd, _ in fig61["pd"]]
    fig = plot_branch(brs, label=labels)
    ax = fig.axes[0]
    sims = fig61["sims"]
    ax.plot([s["omega"] for s in sims], [s["amplitude"] for s in sims], "k.", ms=7,
            label="simulation from rest (CVODES; max|v|, last 2 periods)")
    # the multiple-scales prediction of the primary resonance, as in the dissertation's figure
    # (its amplitude is that of the first harmonic; near Omega = 1 that is max |v| to O(xi))
    first = True
    for c in cs.mms.frequency_response(br.design, omega=OMEGA):
        if c.harmonic == 1.0 and c.omega.min() > 0.7 and c.omega.max() < 1.3:
            ax.plot(c.omega, c.amplitude, ":", color="0.35", lw=1.0,
                    label="multiple scales, primary resonance (4.92)" if first else "_nolegend_")
            first = False
    ax.legend(fontsize=7, frameon=False)
    ax.set_xlim(*OMEGA)
    ax.set_title("Fig. 6.1 equivalent, case 5:\ncontinuation, simulations from rest, multiple scales",
                 fontsize=9)
    fig.tight_layout()
    path = out / "fig_6_1.png"
    files.save_figure(fig, path, dpi=130)
    plt.close(fig)
    written.insert(0, path.name)
    return written


def simulations(design) -> list[dict]:
    """Steady amplitudes from rest (the dissertation's LSODE runs of Fig. 6.1)."""
    opts = cs.SimulationOptions(rtol=1e-9, atol=1e-12, samples_per_period=48)
    out = []
    for w in SIM_OMEGAS:
        # transients decay like exp(-mu2 t): leave exp(-25) of them
        periods = math.ceil(25.0 / design.mu2 / (2 * math.pi / w))
        t_end = periods * 2 * math.pi / w
        tr = cs.simulate(design, w, t_end=t_end, options=opts).last_periods(2)
        out.append({"omega": w, "t_end": t_end, "amplitude": float(np.abs(tr.v).max())})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "studies" / "out" / "table_6_2"),
                    help="output directory [studies/out/table_6_2]")
    ap.add_argument("--variants", default="printed,consistent,galerkin",
                    help="model variants, the first is the main one [printed,consistent,galerkin]")
    ap.add_argument("--no-figures", action="store_true", help="tables and data.json only")
    args = ap.parse_args(argv)
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    out = Path(args.out)
    t_all = time.perf_counter()

    from cranksynth import period_doubled_branches

    branches: dict[str, dict[int, object]] = {v: {} for v in variants}
    failures: dict[str, list] = {v: [] for v in variants}
    timings: dict[str, dict] = {}
    for v in variants:
        t0 = time.perf_counter()
        per = {}
        for n in sorted(cs.TABLE_6_1):
            t1 = time.perf_counter()
            try:
                branches[v][n] = cs.frequency_response(cs.case(n, variant=v), omega=OMEGA)
            except cs.ConvergenceError as exc:
                failures[v].append({"case": n, "error": str(exc)})
            per[n] = time.perf_counter() - t1
        slow = max(per, key=per.get)
        timings[v] = {"total_s": time.perf_counter() - t0, "per_case_s": per, "slowest_case": slow,
                      "slowest_s": per[slow],
                      "continuation_s": sum(b.wall_time for b in branches[v].values())}
        print(f"{v}: 27 cases in {timings[v]['total_s']:.2f} s", flush=True)

    rows = []
    for n in sorted(cs.TABLE_6_1):
        pts = {v: (branches[v][n].special_points if n in branches[v] else []) for v in variants}
        rows.extend(compare_case(n, pts, TABLE_6_2.get(n)))
    incomplete = {v: [n for n, b in branches[v].items() if not b.complete]
                  for v in variants}
    summary = summarize(rows, variants, failures)
    for v in variants:
        if incomplete[v]:
            summary.append(f"**{v}**: branches that stopped before Omega = {OMEGA[1]}: {incomplete[v]}")

    main_v = variants[0]
    fig61 = None
    written = []
    if not args.no_figures:
        t0 = time.perf_counter()
        br5 = branches[main_v][5]
        fig61 = {"branch": br5, "pd": period_doubled_branches(br5, OMEGA),
                 "sims": simulations(br5.design)}
        written = figures(out, branches[main_v], fig61)
        print(f"figures in {time.perf_counter() - t0:.2f} s", flush=True)

    md = markdown(rows, variants, summary, timings)
    files.write_text(out / "table_6_2.md", md)
    files.write_text(out / "table_6_2.csv", csv_text(rows, variants))
    data = {
        "omega_range": list(OMEGA), "variants": variants,
        "published_table_6_2": {str(k): v for k, v in TABLE_6_2.items()},
        "table_6_1": {str(k): dict(zip(("xi", "S", "mu2", "mu3", "mu4"), v, strict=True))
                      for k, v in cs.TABLE_6_1.items()},
        "rows": rows, "summary": summary, "failures": failures, "timings": timings,
        "branches": {v: {str(n): b.as_dict() for n, b in branches[v].items()} for v in variants},
        "figures": {"files": written, "cases": {k: list(c) for k, c in FIGURES.items()}},
    }
    if fig61 is not None:
        data["fig_6_1"] = {"simulations": fig61["sims"],
                           "pd_branches": [{"from": pd.label, "from_omega": pd.omega, "branch": b.as_dict()}
                                           for pd, b in fig61["pd"]]}
    data["total_s"] = time.perf_counter() - t_all
    files.write_json(out / "data.json", data)
    print("\n".join(s.replace("**", "") for s in summary))
    figs = f", {', '.join(written)}" if written else ""
    print(f"wrote {out}/table_6_2.md, table_6_2.csv, data.json{figs} in {data['total_s']:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
