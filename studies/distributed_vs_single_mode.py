"""The distributed rod against the single-mode equations: folds, period doublings, instability width.

For the default rod (Table 6.1 case 5: S = 0.5, xi = 0.01, mu2 = 0.02) the special
points of the period-1 response, the primary-resonance folds LP1 (upper) / LP2
(lower) near Omega 0.9-0.95 and the period doublings PD1 / PD2 near 1.83 / 2.23,
and the principal instability width PD2 - PD1 are computed for

1. the single-mode equations: eq. (4.21) as printed (``cs.case(5)``), its one-mode
   Galerkin projection (``variant="galerkin"``, the reference of the differences)
   and the N-mode Galerkin rod N = 2, 3 (``modes=N``);
2. the distributed rod (docs/distributed.md; ``cranksynth.models.distributed_rod``)
   for eta = 0.005, 0.01, 0.02 at alpha2 = 3.1 (steel), alpha2 = 30 (soft shear) at
   eta = 0.01, and bearing friction mu3 = 0, 0.02, 0.08 at eta = 0.01 (the single-mode
   printed and galerkin equations with the same mu3 beside them).

Every model is continued with ``cs.frequency_response`` over two narrow windows
only, Omega 0.85..1.0 (folds) and 1.75..2.35 (PDs): the full 0.3..3 response of the
distributed rod costs minutes.  The galerkin single mode is continued over 0.3..3 as
well, to check that the windows hold all its points.  A window whose branch is not
complete, that has fewer than two points of its kind, or has a point within 0.01 of
an edge is widened once (0.75..1.05, 1.6..2.6).

Discretization of the distributed rod: ``--degree`` P = Pu (default 8; ``--degree 0``
the shipped degree 10, ``Design(..., eta=...)``).  Measured on the shared 2-core
machine (case 5, eta = 0.01): the fold window takes about 105 s at degree 10 and 25 s
at degree 8, the PD window 5-9 s at both.  At degree 8 the first harmonic is off by
5.5e-7 at Omega = 1.5 (docs/distributed.md section 8.2); the run itself compares the
PDs at eta = 0.01 with the shipped degree (``degree_check`` in the outputs).

The default study's rod (0.5 m steel, 20 x 4 mm: S = 0.5, xi = 0.01, mu2 = 0.01999, the
slenderness eta = 0.00231 and alpha2 = 3.12 of ``Design.from_physical(...,
model="distributed", nu=0.3, shear_coefficient=5/6)``) is case 5 with its own eta: its
row is in the table beside the eta series.

``--table``: all of Table 6.1 instead, over the whole band 0.3..3: for each case the
special points (LP, PD, NS) of the distributed rod at eta = 0.01, alpha2 = 3.1 (with the
case's mu3 and mu4) against those of the galerkin single mode and of the two-mode Galerkin
rod, paired by ``cs.modal.pair_points``; written as ``distributed_table61.{md,json}``.
``--cases 1,5`` restricts it.

Usage::

    python studies/distributed_vs_single_mode.py [--out DIR] [--degree P] [--quick]
    python studies/distributed_vs_single_mode.py --table [--cases LIST] [--degree P]

Writes ``distributed_vs_single_mode.md``, ``distributed_vs_single_mode.json`` and
``distributed_vs_single_mode.png`` into ``--out`` (default
studies/out/distributed_vs_single_mode), each file whole or not at all.  82-272 s
measured (machine load); ``--quick`` (eta 0.02, 0.01 only, no alpha2 / mu3 runs, no
degree check) about 50 s.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cranksynth as cs  # noqa: E402
from cranksynth import files  # noqa: E402

NAME = "distributed_vs_single_mode"
BASE = {"S": 0.5, "xi": 0.01, "mu2": 0.02}
ETAS = (0.005, 0.01, 0.02)
QUICK_ETAS = (0.01, 0.02)
STEEL, SOFT = 3.1, 30.0
MU3S = (0.0, 0.02, 0.08)
WINDOWS = {"LP": ((0.85, 1.0), (0.75, 1.05)), "PD": ((1.75, 2.35), (1.6, 2.6))}
POINTS = ("LP1", "LP2", "PD1", "PD2")
#: Known error of the degree (docs/distributed.md 8.2: first harmonic of q_1 against degree 12).
DEGREE_ERROR = {6: (1.9e-6, 1.2e-4), 8: (6.3e-10, 5.5e-7), 9: (1.0e-11, 1.1e-8), 10: (3.5e-13, 1.1e-9)}
SHIPPED = cs.models.continuum.shipped_degree(1)[0]


def _window(system, kind: str) -> dict:
    """The points of one kind from the narrow window, widened once if needed."""
    tries = []
    for lo, hi in WINDOWS[kind]:
        t0 = time.perf_counter()
        try:
            br = cs.frequency_response(system, omega=(lo, hi))
        except Exception as exc:  # noqa: BLE001 - recorded and reported, the study goes on
            tries.append({"omega": [lo, hi], "error": f"{type(exc).__name__}: {exc}",
                          "seconds": time.perf_counter() - t0})
            continue
        pts = sorted(sp.omega for sp in br.special_points if sp.kind == kind)
        other = [(sp.kind, sp.omega) for sp in br.special_points if sp.kind != kind]
        tries.append({"omega": [lo, hi], "points": pts, "other": other, "complete": bool(br.complete),
                      "n_points": int(len(br.values)),
                      "seconds": time.perf_counter() - t0})
        edge = any(min(w - lo, hi - w) < 0.01 for w in pts)
        if br.complete and len(pts) == 2 and not edge:
            break
    ok = [t for t in tries if "points" in t]
    last = ok[-1] if ok else {"points": [], "complete": False}
    pts = last["points"]
    if kind == "LP":    # LP1 the upper fold (reached first going up), LP2 the lower
        vals = {"LP1": pts[-1], "LP2": pts[0]} if len(pts) >= 2 else {"LP1": None, "LP2": None}
    else:
        vals = {"PD1": pts[0], "PD2": pts[-1]} if len(pts) >= 2 else {"PD1": None, "PD2": None}
    return {"values": vals, "complete": bool(last["complete"]), "tries": tries,
            "seconds": sum(t["seconds"] for t in tries)}


def special_points(label: str, system, group: str, **info) -> dict:
    lp, pd = _window(system, "LP"), _window(system, "PD")
    vals = {**lp["values"], **pd["values"]}
    width = (vals["PD2"] - vals["PD1"]) if vals["PD1"] is not None and vals["PD2"] is not None else None
    row = {"model": label, "group": group, **info, **vals, "width": width,
           "complete": lp["complete"] and pd["complete"], "seconds": lp["seconds"] + pd["seconds"],
           "windows": {"LP": lp["tries"], "PD": pd["tries"]}}
    cells = " ".join("-" if vals[k] is None else f"{vals[k]:.6f}" for k in POINTS)
    print(f"{label:34s} {cells}  width {'-' if width is None else f'{width:.6f}'}  "
          f"complete {row['complete']}  {row['seconds']:.1f} s", flush=True)
    return row


def distributed(eta: float, alpha2: float, mu3: float, degree: int):
    """The configured distributed rod (the shipped degree through Design, else distributed_rod)."""
    if degree == SHIPPED:
        return cs.Design(**BASE, mu3=mu3, eta=eta, alpha2=alpha2, alpha3=1.0)
    model = cs.models.distributed_rod(1, degree=degree, axial_degree=degree)
    return model.at(**BASE, mu3=mu3, mu4=0.0, eta=eta, alpha2=alpha2, alpha3=1.0)


DEFAULT_ROD = {"eta": 0.0023094010767585028, "alpha2": 3.12, "mu2": 0.019985022041937126}


def default_rod(degree: int):
    """The default study's rod as the distributed model (its own eta, alpha2 and mu2)."""
    from cranksynth.study import DEFAULT_STUDY

    d, _ = cs.Design.from_physical(**DEFAULT_STUDY["rod"], model="distributed", nu=0.3,
                                   shear_coefficient=5 / 6)
    if degree == SHIPPED:
        return d
    model = cs.models.distributed_rod(1, degree=degree, axial_degree=degree)
    return model.at(S=d.S, xi=d.xi, mu2=d.mu2, mu3=d.mu3, mu4=d.mu4, eta=d.eta, alpha2=d.alpha2,
                    alpha3=d.alpha3)


def full_range_check() -> dict:
    """The galerkin single mode over 0.3..3: all its points, to compare with the windows."""
    t0 = time.perf_counter()
    br = cs.frequency_response(dataclasses.replace(cs.case(5), variant="galerkin"), omega=(0.3, 3.0))
    return {"points": [(sp.kind, sp.omega) for sp in br.special_points], "complete": bool(br.complete),
            "seconds": time.perf_counter() - t0}


def degree_check(degree: int, ref: dict) -> dict | None:
    """PDs at eta = 0.01 with the shipped degree against the study's degree (the cheap window)."""
    if degree == SHIPPED:
        return None
    t0 = time.perf_counter()
    pd = _window(distributed(0.01, STEEL, 0.0, SHIPPED), "PD")
    out = {"degree": SHIPPED, "seconds": time.perf_counter() - t0, **pd["values"]}
    out["diff"] = {k: _diff(ref, out, k) for k in ("PD1", "PD2")}
    print(f"degree check: shipped degree {SHIPPED} PD1 {_f(out['PD1'], '.7f')} PD2 {_f(out['PD2'], '.7f')} "
          f"(degree {degree} minus shipped: {_f(out['diff']['PD1'], '+.1e')}, "
          f"{_f(out['diff']['PD2'], '+.1e')})", flush=True)
    return out


def run(etas: tuple, degree: int, extras: bool) -> dict:
    rows = []
    case5 = cs.case(5)
    rows.append(special_points("single mode, printed (4.21)", case5, "single", variant="printed", modes=1))
    rows.append(special_points("single mode, galerkin", dataclasses.replace(case5, variant="galerkin"),
                               "single", variant="galerkin", modes=1))
    for n in (2, 3):
        rows.append(special_points(f"Galerkin rod, N = {n}", dataclasses.replace(case5, variant="galerkin",
                                                                                modes=n),
                                   "single", variant="galerkin", modes=n))
    for eta in sorted(etas):
        rows.append(special_points(f"distributed, eta = {eta:g}, alpha2 = {STEEL:g}",
                                   distributed(eta, STEEL, 0.0, degree), "eta",
                                   eta=eta, alpha2=STEEL, mu3=0.0))
    rows.append(special_points(f"default rod, eta = {DEFAULT_ROD['eta']:.5f}, alpha2 = "
                               f"{DEFAULT_ROD['alpha2']:g}", default_rod(degree), "default",
                               **DEFAULT_ROD))
    if extras:
        rows.append(special_points(f"distributed, eta = 0.01, alpha2 = {SOFT:g}",
                                   distributed(0.01, SOFT, 0.0, degree), "alpha2", eta=0.01, alpha2=SOFT,
                                   mu3=0.0))
        for mu3 in MU3S:
            if mu3 == 0.0:
                continue    # the eta = 0.01, alpha2 = 3.1 row above
            rows.append(special_points(f"distributed, eta = 0.01, mu3 = {mu3:g}",
                                       distributed(0.01, STEEL, mu3, degree), "mu3", eta=0.01, alpha2=STEEL,
                                       mu3=mu3))
            for variant in ("printed", "galerkin"):
                rows.append(special_points(f"single mode, {variant}, mu3 = {mu3:g}",
                                           dataclasses.replace(case5, variant=variant, mu3=mu3), "mu3-single",
                                           variant=variant, modes=1, mu3=mu3))
    return {"rows": rows}


# ------------------------------------------------------------------------------------------- Table 6.1

TABLE_ETA = 0.01


def _points(system) -> dict:
    t0 = time.perf_counter()
    try:
        br = cs.frequency_response(system, omega=(0.3, 3.0))
    except cs.ConvergenceError as exc:
        return {"error": str(exc)[:300], "seconds": time.perf_counter() - t0}
    return {"points": [(sp.kind, float(sp.omega)) for sp in br.special_points],
            "complete": bool(br.complete), "n_points": int(len(br.values)),
            "seconds": time.perf_counter() - t0}


def pair(a: list, b: list) -> tuple[list, list, list]:
    """Points (kind, omega) of a paired with b's by ``cs.modal.pair_points`` (in branch order
    when a kind has as many points in both, else nearest): (pairs as (kind, omega_a,
    omega_b)), a's unpaired, b's unpaired."""
    pa = [SimpleNamespace(kind=k, omega=w) for k, w in a]
    pb = [SimpleNamespace(kind=k, omega=w) for k, w in b]
    got = cs.modal.pair_points(pa, pb)
    hit = {id(q) for q in got if q is not None}
    return ([(p.kind, p.omega, q.omega) for p, q in zip(pa, got, strict=True) if q is not None],
            [(p.kind, p.omega) for p, q in zip(pa, got, strict=True) if q is None],
            [(q.kind, q.omega) for q in pb if id(q) not in hit])


def run_table(cases: list[int], degree: int) -> dict:
    rows = []
    for k in cases:
        base = cs.case(k)
        gal = _points(dataclasses.replace(base, variant="galerkin"))
        two = _points(dataclasses.replace(base, variant="galerkin", modes=2))
        if degree == SHIPPED:
            rod = cs.Design(**{**base.as_dict(), "variant": None}, eta=TABLE_ETA, alpha2=STEEL)
        else:
            rod = cs.models.distributed_rod(1, degree=degree, axial_degree=degree).at(
                S=base.S, xi=base.xi, mu2=base.mu2, mu3=base.mu3, mu4=base.mu4, eta=TABLE_ETA,
                alpha2=STEEL, alpha3=1.0)
        dist = _points(rod)
        row = {"case": k, "design": {n: getattr(base, n) for n in ("S", "xi", "mu2", "mu3", "mu4")},
               "galerkin": gal, "two_modes": two, "distributed": dist}
        for name, other in (("distributed", dist), ("two_modes", two)):
            if "points" in gal and "points" in other:
                pairs, only_gal, only_other = pair(gal["points"], other["points"])
                row[f"{name}_vs_galerkin"] = {"pairs": pairs, "only_galerkin": only_gal,
                                              f"only_{name}": only_other}
        rows.append(row)
        print(f"case {k:2d}: " + _table_cells(row) + f"  ({dist['seconds']:.1f} s distributed)", flush=True)
    return {"rows": rows}


def _largest(cmp: dict | None) -> tuple[float | None, str]:
    if not cmp or not cmp["pairs"]:
        return None, "-"
    kind, wa, wb = max(cmp["pairs"], key=lambda p: abs(p[2] - p[1]))
    return wb - wa, f"{kind} {wa:.4f}"


def _table_cells(row: dict) -> str:
    out = []
    for name in ("galerkin", "distributed"):
        r = row[name]
        flag = "" if r.get("complete") else " (incomplete)"
        out.append("error" if "error" in r else f"{len(r['points'])} pts{flag}")
    for name in ("distributed", "two_modes"):
        d, where = _largest(row.get(f"{name}_vs_galerkin"))
        out.append("-" if d is None else f"{d:+.2e} at {where}")
    for name in ("distributed", "two_modes"):
        cmp = row.get(f"{name}_vs_galerkin")
        extra = [] if cmp is None else [f"{k} {w:.4f}" for k, w in cmp["only_galerkin"]] + \
            [f"+{k} {w:.4f}" for k, w in cmp[f"only_{name}"]]
        if len(extra) > 6:      # a branch wandering beyond the model's validity: count them
            extra = extra[:4] + [f"and {len(extra) - 4} more"]
        out.append(", ".join(extra) or "none")
    return " | ".join(out)


def table_summary(data: dict) -> str:
    lines = [f"# Table 6.1: the distributed rod (eta = {TABLE_ETA:g}, alpha2 = {STEEL:g}, degree "
             f"{data['degree']}) against the galerkin single mode and the two-mode Galerkin rod", "",
             "Special points of `cs.frequency_response` over Omega 0.3..3 of each model, paired by "
             "`cs.modal.pair_points` (in branch order where a kind has as many points in both, else the "
             "nearest within 10 %); d = model minus galerkin single mode at the pair of "
             "largest |d|; unpaired points: a galerkin point the model lacks, +a point only the model "
             "has.", "",
             "| case | xi | S | mu2 | mu3 | mu4 | galerkin N = 1 | distributed | distributed: largest d | "
             "N = 2: largest d | unpaired, distributed | unpaired, N = 2 |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in data["rows"]:
        d = r["design"]
        cells = " | ".join(f"{d[n]:g}" for n in ("xi", "S", "mu2", "mu3", "mu4"))
        lines.append(f"| {r['case']} | {cells} | " + _table_cells(r) + " |")
    def largest(name: str) -> list[float]:
        ds = (_largest(r.get(f"{name}_vs_galerkin"))[0] for r in data["rows"])
        return [abs(x) for x in ds if x is not None]

    ds, ts = largest("distributed"), largest("two_modes")
    lines += ["", "## Conclusions", ""]
    if ds:
        lines.append(f"- Over {len(ds)} cases the distributed rod's special points lie within "
                     f"{max(ds):.2e} of the galerkin single mode's (median of the per-case largest "
                     f"{float(np.median(ds)):.2e}); the two-mode rod's within "
                     f"{max(ts) if ts else float('nan'):.2e}.")
    unp = [r["case"] for r in data["rows"]
           if (r.get("distributed_vs_galerkin") or {}).get("only_galerkin")
           or (r.get("distributed_vs_galerkin") or {}).get("only_distributed")]
    lines.append("- Cases where a point exists in one model only: "
                 + (", ".join(map(str, unp)) or "none") + ".")
    lines += ["", f"Total {data['seconds']:.0f} s wall clock (shared 2-core machine).", ""]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------- analysis

def _row(rows: list, **match) -> dict | None:
    for r in rows:
        if all(r.get(k) == v for k, v in match.items()):
            return r
    return None


def _diff(a: dict | None, b: dict | None, key: str) -> float | None:
    if a is None or b is None or a.get(key) is None or b.get(key) is None:
        return None
    return a[key] - b[key]


KEYS = (*POINTS, "width")


def analyse(data: dict) -> dict:
    rows = data["rows"]
    gal = _row(rows, group="single", variant="galerkin", modes=1)
    for r in rows:
        r["minus_galerkin"] = {k: _diff(r, gal, k) for k in KEYS}
    etas = sorted(r["eta"] for r in rows if r["group"] == "eta")
    scaling = []
    for e1, e2 in zip(etas[:-1], etas[1:], strict=False):
        big, small = _row(rows, group="eta", eta=e2), _row(rows, group="eta", eta=e1)
        ratios = {}
        for k in KEYS:
            db, ds = big["minus_galerkin"][k], small["minus_galerkin"][k]
            ratios[k] = None if db is None or ds is None or ds == 0 else db / ds
        scaling.append({"eta_from": e2, "eta_to": e1, "ratio": ratios, "expected": (e2 / e1) ** 2})
    increments = None
    if len(etas) >= 3:    # (d(4e) - d(2e)) / (d(2e) - d(e)): the eta-dependent part alone, 4 for eta^2
        d = [_row(rows, group="eta", eta=e)["minus_galerkin"] for e in etas[:3]]
        increments = {k: None if None in (d[0][k], d[1][k], d[2][k]) or d[1][k] == d[0][k]
                      else (d[2][k] - d[1][k]) / (d[1][k] - d[0][k]) for k in KEYS}
    fit = _fit(rows) if len(etas) >= 2 else None
    base = _row(rows, group="eta", eta=0.01)
    soft = _row(rows, group="alpha2")
    alpha2 = None if soft is None or base is None else {k: _diff(soft, base, k) for k in KEYS}
    prt = _row(rows, group="single", variant="printed")
    mu3 = {}
    for m in MU3S:
        if m == 0.0:
            continue
        d = _row(rows, group="mu3", mu3=m)
        ps = _row(rows, group="mu3-single", variant="printed", mu3=m)
        gs = _row(rows, group="mu3-single", variant="galerkin", mu3=m)
        if d is None:
            continue
        mu3[str(m)] = {"distributed": {k: _diff(d, base, k) for k in KEYS},
                       "printed": {k: _diff(ps, prt, k) for k in KEYS},
                       "galerkin": {k: _diff(gs, gal, k) for k in KEYS}}
    return {"scaling": scaling, "increments": increments, "fit": fit, "alpha2_effect": alpha2,
            "mu3_effect": mu3}


def _fit(rows: list) -> dict:
    """Least-squares d(eta) = c0 + c2 eta^2 of the differences from the galerkin single mode
    (c0: what remains as eta -> 0; exact for two etas, the residual shows the eta^4 part for three)."""
    rr = sorted((r for r in rows if r["group"] == "eta"), key=lambda r: r["eta"])
    out = {}
    for k in KEYS:
        pts = [(r["eta"], r["minus_galerkin"][k]) for r in rr if r["minus_galerkin"][k] is not None]
        if len(pts) < 2:
            out[k] = None
            continue
        e, d = np.array(pts).T
        a = np.column_stack([np.ones_like(e), e**2])
        c, *_ = np.linalg.lstsq(a, d, rcond=None)
        out[k] = {"c0": float(c[0]), "c2": float(c[1]), "residual": float(np.max(np.abs(a @ c - d)))}
    return out


# ---------------------------------------------------------------------------------------------- outputs

def _f(x, fmt=".6f") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def _table(rows: list, diff: bool = False) -> list[str]:
    if diff:
        out = ["| model | " + " | ".join(f"d{k}" for k in KEYS) + " |", "|---|" + "---|" * len(KEYS)]
        for r in rows:
            cells = " | ".join(_f(r["minus_galerkin"][k], "+.2e") for k in KEYS)
            out.append(f"| {r['model']} | {cells} |")
        return out
    out = ["| model | LP1 | LP2 | PD1 | PD2 | width | time |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        flag = "" if r["complete"] else " (branch not complete)"
        out.append(f"| {r['model']}{flag} | " + " | ".join(_f(r[k]) for k in KEYS)
                   + f" | {r['seconds']:.1f} s |")
    return out


def _conclusions(data: dict) -> list[str]:
    rows, an = data["rows"], data["analysis"]
    gal = _row(rows, group="single", variant="galerkin", modes=1)
    prt = _row(rows, group="single", variant="printed")
    n3 = _row(rows, group="single", modes=3)
    base = _row(rows, group="eta", eta=0.01)
    lines = []
    if base is not None:
        d = base["minus_galerkin"]
        lines.append(f"- At eta = 0.01 (steel) distributed minus galerkin single mode: "
                     f"LP1 {_f(d['LP1'], '+.2e')}, "
                     f"LP2 {_f(d['LP2'], '+.2e')}, PD1 "
                     f"{_f(d['PD1'], '+.2e')}, PD2 {_f(d['PD2'], '+.2e')}; the width changes by "
                     f"{_f(d['width'], '+.2e')} (of {_f(gal['width'], '.4f')}).")
    if n3 is not None:
        d3 = n3["minus_galerkin"]
        dp = prt["minus_galerkin"]
        lines.append(f"- Adding modes (N = 3 minus N = 1) moves the points by {_f(d3['LP1'], '+.1e')} (LP1), "
                     f"{_f(d3['LP2'], '+.1e')} (LP2), {_f(d3['PD1'], '+.1e')} (PD1), {_f(d3['PD2'], '+.1e')} "
                     f"(PD2); printed minus galerkin: LP2 {_f(dp['LP2'], '+.1e')}, "
                     f"PD2 {_f(dp['PD2'], '+.1e')}.")
    if an["scaling"]:
        sc = an["scaling"][0]
        inc, fit = an.get("increments"), an.get("fit") or {}
        line = (f"- Halving eta {sc['eta_from']:g} -> {sc['eta_to']:g} divides the differences only by "
                + ", ".join(f"{_f(sc['ratio'][k], '.2f')} ({k})" for k in POINTS))
        if inc:
            line += ("; their eta-dependent part (increments) falls by "
                     + ", ".join(f"{_f(inc[k], '.2f')} ({k})" for k in POINTS) + " per halving (eta^2: 4)")
        if fit:
            line += ("; what remains at eta -> 0 (fit c0 + c2 eta^2): "
                     + ", ".join(f"{_f(fit[k]['c0'] if fit[k] else None, '+.1e')} ({k})" for k in POINTS))
        lines.append(line + ".")
    if an["alpha2_effect"] is not None:
        a = an["alpha2_effect"]
        lines.append(f"- Soft shear (alpha2 = {SOFT:g} against {STEEL:g} at eta = 0.01) shifts LP1 by "
                     f"{_f(a['LP1'], '+.2e')}, PD1 by {_f(a['PD1'], '+.2e')}, PD2 by {_f(a['PD2'], '+.2e')}, "
                     f"the width by {_f(a['width'], '+.2e')}.")
    parts = []
    for m, e in an["mu3_effect"].items():
        dd = e["distributed"]
        row = _row(rows, group="mu3", mu3=float(m))
        folds = ("no fold in the widened window" if row["LP1"] is None
                 else f"LP2 {_f(dd['LP2'], '+.1e')}")
        parts.append(f"mu3 = {m}: width {_f(dd['width'], '+.1e')}, {folds} (printed: width "
                     f"{_f(e['printed']['width'], '+.1e')}, LP2 {_f(e['printed']['LP2'], '+.1e')}; galerkin: "
                     f"width {_f(e['galerkin']['width'], '+.1e')})")
    if parts:
        lines.append("- Bearing friction, change from mu3 = 0 (distributed, eta = 0.01): "
                     + "; ".join(parts) + ".")
    return lines


def _effects(an: dict) -> list[str]:
    lines = []
    if an["alpha2_effect"] is not None:
        lines += ["## Effect of alpha2 (distributed, eta = 0.01: alpha2 = 30 minus alpha2 = 3.1)", "",
                  "| " + " | ".join(f"d{k}" for k in KEYS) + " |", "|" + "---|" * len(KEYS),
                  "| " + " | ".join(_f(an["alpha2_effect"][k], "+.3e") for k in KEYS) + " |", ""]
    if an["mu3_effect"]:
        lines += ["## Effect of bearing friction mu3 (each model: mu3 minus mu3 = 0)", "",
                  "| mu3 | model | " + " | ".join(f"d{k}" for k in KEYS) + " |",
                  "|---|---|" + "---|" * len(KEYS)]
        for m, e in an["mu3_effect"].items():
            for name in ("distributed", "printed", "galerkin"):
                lines.append(f"| {m} | {name} | " + " | ".join(_f(e[name][k], "+.3e") for k in KEYS) + " |")
        lines.append("")
    return lines


def summary(data: dict) -> str:
    rows, an = data["rows"], data["analysis"]
    deg = data["degree"]
    e1, e2 = DEGREE_ERROR.get(deg, (None, None))
    lines = ["# Distributed rod against the single-mode equations (case 5: S = 0.5, xi = 0.01, mu2 = 0.02)",
             "",
             f"Distributed rod: one mode, degree P = Pu = {deg}"
             + (" (shipped)" if deg == SHIPPED else f" (shipped: {SHIPPED})")
             + (f"; known error of the first harmonic of q_1 against degree 12 (docs/distributed.md 8.2): "
                f"{e1:.1e} at Omega = 0.5, {e2:.1e} at Omega = 1.5." if e1 is not None else "."),
             "Folds from `cs.frequency_response` over Omega 0.85..1.0, PDs over 1.75..2.35 (widened once to "
             "0.75..1.05 / 1.6..2.6 when needed: see the json `windows`). LP1 is the upper fold, LP2 the "
             "lower; width = PD2 - PD1; time = both windows.", ""]
    chk = data["full_range_check"]
    lines += [f"Window check (galerkin single mode over 0.3..3, {chk['seconds']:.1f} s, complete "
              f"{chk['complete']}): " + ", ".join(f"{k} {w:.6f}" for k, w in chk["points"]) + ".", ""]
    dc = data.get("degree_check")
    if dc is not None:
        lines += [f"Degree check (eta = 0.01, PD window at the shipped degree {dc['degree']}, "
                  f"{dc['seconds']:.1f} s): PD1 {_f(dc['PD1'], '.7f')}, PD2 {_f(dc['PD2'], '.7f')}; degree "
                  f"{deg} minus shipped {_f(dc['diff']['PD1'], '+.1e')} / "
                  f"{_f(dc['diff']['PD2'], '+.1e')}.", ""]
    lines += ["## Special points", ""] + _table(rows) + [""]
    lines += ["## Differences from the galerkin single mode (model minus galerkin N = 1)", ""]
    lines += _table(rows, diff=True) + [""]
    if an["scaling"]:
        lines += ["## eta^2 scaling: difference at eta / difference at eta/2 (eta^2 gives 4)", "",
                  "| eta -> eta/2 | " + " | ".join(KEYS) + " |", "|---|" + "---|" * len(KEYS)]
        for s in an["scaling"]:
            lines.append(f"| {s['eta_from']:g} -> {s['eta_to']:g} | "
                         + " | ".join(_f(s["ratio"][k], ".3f") for k in KEYS) + " |")
        if an.get("increments"):
            e = sorted(r["eta"] for r in rows if r["group"] == "eta")
            lines.append(f"| increments (d({e[2]:g}) - d({e[1]:g})) / (d({e[1]:g}) - d({e[0]:g})) | "
                         + " | ".join(_f(an["increments"][k], ".3f") for k in KEYS) + " |")
        lines.append("")
    if an.get("fit"):
        lines += ["## Fit of the differences: d(eta) = c0 + c2 eta^2 (least squares over the etas)", "",
                  "| point | c0 (eta -> 0) | c2 | largest residual |", "|---|---|---|---|"]
        for k in KEYS:
            f = an["fit"][k]
            if f is not None:
                lines.append(f"| {k} | {f['c0']:+.3e} | {f['c2']:+.3e} | {f['residual']:.1e} |")
        lines.append("")
    lines += _effects(an)
    lines += ["## Conclusions", ""] + _conclusions(data)
    lines += ["", f"Total {data['seconds']:.0f} s wall clock (shared 2-core machine).", ""]
    return "\n".join(lines)


def figure(data: dict, path: Path) -> None:
    import matplotlib.pyplot as plt

    rows = sorted((r for r in data["rows"] if r["group"] == "eta"), key=lambda r: r["eta"])
    etas = np.array([r["eta"] for r in rows])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.8))
    for k, m in zip(POINTS, "os^v", strict=True):
        d = np.array([np.nan if r["minus_galerkin"][k] is None else abs(r["minus_galerkin"][k])
                      for r in rows])
        ax1.loglog(etas, d, m + "-", ms=4, lw=0.8, label=k)
    if len(etas):
        ref = np.nanmax([abs(rows[-1]["minus_galerkin"][k] or np.nan) for k in POINTS])
        ax1.loglog(etas, ref * (etas / etas[-1]) ** 2, "k:", lw=0.8, label="eta^2")
    ax1.set_xlabel("eta")
    ax1.set_ylabel("|Omega distributed - Omega galerkin N=1|")
    ax1.legend(fontsize=7, frameon=False)
    ax1.set_title("special points: distance from the single mode", fontsize=8)
    w = [r["width"] if r["width"] is not None else np.nan for r in rows]
    ax2.plot(etas, w, "o-", ms=4, label="distributed")
    gal = _row(data["rows"], group="single", variant="galerkin", modes=1)
    prt = _row(data["rows"], group="single", variant="printed")
    ax2.axhline(gal["width"], color="C1", ls="--", lw=0.8, label="galerkin N = 1")
    ax2.axhline(prt["width"], color="C2", ls=":", lw=0.8, label="printed (4.21)")
    ax2.set_xlabel("eta")
    ax2.set_ylabel("PD2 - PD1")
    ax2.legend(fontsize=7, frameon=False)
    ax2.set_title(f"instability width (degree {data['degree']})", fontsize=8)
    fig.tight_layout()
    files.save_figure(fig, path, dpi=130)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "studies" / "out" / NAME))
    ap.add_argument("--degree", type=int, default=8,
                    help=f"degree P = Pu of the distributed rod (0: the shipped {SHIPPED}) [8]")
    ap.add_argument("--quick", action="store_true", help="eta 0.02, 0.01 only; no alpha2 / mu3 runs")
    ap.add_argument("--table", action="store_true", help="all of Table 6.1 over 0.3..3 instead of case 5")
    ap.add_argument("--cases", default=None, help="Table 6.1 cases of --table, e.g. 1,5,26 [all]")
    args = ap.parse_args(argv)
    degree = SHIPPED if args.degree == 0 else args.degree
    out = Path(args.out)
    t0 = time.perf_counter()
    if args.table:
        cases = sorted(cs.TABLE_6_1) if args.cases is None else [int(c) for c in args.cases.split(",")]
        data = {"degree": degree, "eta": TABLE_ETA, "alpha2": STEEL, **run_table(cases, degree)}
        data["seconds"] = time.perf_counter() - t0
        files.write_json(out / "distributed_table61.json", data)
        files.write_text(out / "distributed_table61.md", table_summary(data))
        print(f"written {out} in {data['seconds']:.0f} s")
        return 0
    chk = full_range_check()
    print(f"galerkin over 0.3..3: {chk['points']} complete {chk['complete']}", flush=True)
    data = {"case": 5, "base": BASE, "degree": degree, "shipped_degree": SHIPPED, "quick": args.quick,
            "windows": {k: [list(w) for w in v] for k, v in WINDOWS.items()}, "full_range_check": chk,
            "known_degree_error": DEGREE_ERROR.get(degree)}
    data.update(run(QUICK_ETAS if args.quick else ETAS, degree, extras=not args.quick))
    ref = _row(data["rows"], group="eta", eta=0.01)
    data["degree_check"] = None if args.quick else degree_check(degree, ref)
    data["analysis"] = analyse(data)
    data["seconds"] = time.perf_counter() - t0
    files.write_json(out / f"{NAME}.json", data)
    files.write_text(out / f"{NAME}.md", summary(data))
    figure(data, out / f"{NAME}.png")
    print(f"written {out} in {data['seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
