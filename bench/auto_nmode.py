"""AUTO (XPPAUT via xpplab) on the N-mode Galerkin rod beside cranksynth, in one run.

For each Table 6.1 case (N = 2 modes by default; ``--variant exact``: the reduced
exact rod, the default model, instead of the Galerkin rod) and each Omega range
(0.3 .. 3 and 0.3 .. 5):

* AUTO on the .ode file generated from the model's CasADi expression
  (bench/xpp_ode.py), settings "default" and "fine" of bench/README.md
  (bench/auto_runner.py; PARMAX is the range's end), only the continuation
  call timed, median of the repeats;
* cranksynth, ``cs.frequency_response(cs.Design(..., modes=N), omega=range)``,
  median of the repeats (its first call in the process, which builds the
  model's CasADi graphs, is timed apart);
* a tight shooting reference (bench/nmode_shooting.py: DOP853 rtol 1e-12 on the
  state, variational and Omega-sensitivity equations): every LP, PD and NS
  (AUTO: TR) any tool reports is refined by Newton's method on (orbit, Omega)
  from that tool's state there.

Printed: per case the times and the ratio cranksynth / AUTO default (target
<= 0.25), per special point every tool's Omega and its difference from the
reference, and whether cranksynth and AUTO agree to 1e-5. ``--json`` writes all
of it.

Run from the repository root::

    python bench/auto_nmode.py                          # cases 2,5,8,26; both settings (~15 min)
    python bench/auto_nmode.py --settings default       # ~3 min
    python bench/auto_nmode.py --all --settings default --repeats 1
    python bench/auto_nmode.py --variant exact --modes 3 --cases 5 --ranges 3 --settings default
    python bench/auto_nmode.py --check-n1               # also: AUTO on the hand-written and the
                                                        # generated single-mode file, side by side
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

try:
    from bench.auto_runner import SETTINGS, run_auto, xpplab_version
    from bench.auto_vs_cranksynth import match, parse_cases, to_json, write_whole
    from bench.nmode_shooting import Shooting
except ImportError:  # run as a script from anywhere
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from auto_runner import SETTINGS, run_auto, xpplab_version
    from auto_vs_cranksynth import match, parse_cases, to_json, write_whole
    from nmode_shooting import Shooting

import cranksynth as cs
from cranksynth.core.continuation import ContinuationOptions

#: Special points of two tools agree when their Omega differ by at most this.
AGREE_TOL = 1e-5
#: A tool's point and a reference point of the same kind are one bifurcation within this.
MATCH_TOL = 5e-3
#: Refined points of the same kind closer than this are one point.
SAME_TOL = 1e-7
#: A diagnostic AUTO setting (not one of bench/README.md's two): "default" with the special-point
#: location tolerance EPSS tightened from 1e-4 to 1e-7 and its iteration limit ITMX
#: raised from 8 to 20 (with 8 it drops some folds it cannot locate that tightly).
EXTRA_SETTINGS = {"tight": {**SETTINGS["default"], "epss": 1e-7, "itmx": 20}}
ALL_SETTINGS = {**SETTINGS, **EXTRA_SETTINGS}
DEFAULT_CASES = (2, 5, 8, 26)
#: A tool reporting more special points than this on one curve is not refined
#: point by point (its points are listed, without a reference).
MAX_SEEDS = 40
#: An aborted cranksynth curve is re-run (untimed) up to this many steps for its special points.
PARTIAL_STEPS = 2500
KINDS = ("LP", "PD", "NS")


def _kind(k: str) -> str:
    return "NS" if k == "TR" else k


def nmode_design(case: int, modes: int, variant: str = "galerkin"):
    """Table 6.1 case ``case`` as the N-mode rod of ``variant`` ("galerkin" or "exact")."""
    xi, S, mu2, mu3, mu4 = cs.TABLE_6_1[case]
    return cs.Design(S=S, xi=xi, mu2=mu2, mu3=mu3, mu4=mu4, modes=modes, variant=variant)


class _Aborted(Exception):
    pass


def run_cranksynth(design, omega, repeats: int, max_time: float):
    """Median time, times, branch (None if aborted) and a note.

    A run is aborted (by its progress callback) after ``max_time`` seconds, so
    that the bench stays bounded; a run that is aborted, incomplete or takes
    more than 10 s is not repeated.
    """
    times, br, note = [], None, ""
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        last = [omega[0], 0]

        def progress(w, t0=t0, last=last):
            last[0], last[1] = w, last[1] + 1
            if time.perf_counter() - t0 > max_time:
                raise _Aborted

        try:
            br = cs.frequency_response(design, omega=omega, progress=progress)
        except _Aborted:
            times.append(time.perf_counter() - t0)
            # the points it had found: the same run stopped by its step limit (not timed)
            steps = min(last[1], PARTIAL_STEPS)
            part = cs.frequency_response(design, omega=omega, options=ContinuationOptions(max_steps=steps))
            return times[-1], times, part, (f"aborted after {max_time:g} s ({last[1]} steps, at Omega "
                                            f"{last[0]:.6f}); points of its first {steps} steps")
        times.append(time.perf_counter() - t0)
        if not br.complete:
            note = f"incomplete ({br.steps} steps)"
        if note or times[-1] > 10.0:
            break
    return statistics.median(times), times, br, note


def reference(shooting: Shooting, seeds, omega_range) -> tuple[list, float]:
    """Refine every seed (source, kind, omega, z0, theta0); merge duplicates."""
    refs: list[dict] = []
    t0 = time.perf_counter()
    for source, kind, omega, z0, theta0 in seeds:
        if kind not in KINDS:
            continue
        try:
            rp = shooting.refine(kind, omega, z0, theta0)
        except Exception as err:  # reported as "no reference", the bench goes on
            print(f"  reference from {source} {kind} {omega:.6f} failed: {err}", file=sys.stderr)
            continue
        if not rp.converged or not omega_range[0] <= rp.omega <= omega_range[1] + 0.1:
            continue
        for q in refs:
            if q["kind"] == kind and abs(q["omega"] - rp.omega) < SAME_TOL:
                q["seeds"].append(source)
                break
        else:
            refs.append({"kind": kind, "omega": rp.omega, "amplitude": rp.amplitude,
                         "residual": rp.residual, "iterations": rp.iterations, "seeds": [source],
                         "multipliers": [[float(m.real), float(m.imag)] for m in rp.multipliers]})
    refs.sort(key=lambda q: q["omega"])
    return refs, time.perf_counter() - t0


def point_rows(refs, tools: dict[str, list[tuple[str, float]]]) -> list[dict]:
    """One row per reference point (and per point no reference confirms)."""
    anchors = [(r["kind"], r["omega"]) for r in refs]
    rows = [{"kind": r["kind"], "ref": r["omega"]} for r in refs]
    extra: list[dict] = []
    for tool, pts in tools.items():
        m, unmatched = match(pts, anchors, MATCH_TOL)
        for j, i in m.items():
            rows[j][tool] = pts[i][1]
            rows[j]["d_" + tool] = pts[i][1] - rows[j]["ref"]
        for i in unmatched:
            for e in extra:
                if e["kind"] == pts[i][0] and tool not in e and abs(e["omega"] - pts[i][1]) < MATCH_TOL:
                    e[tool] = pts[i][1]
                    break
            else:
                extra.append({"kind": pts[i][0], "ref": float("nan"), "omega": pts[i][1], tool: pts[i][1]})
    out = rows + extra
    out.sort(key=lambda r: r["ref"] if np.isfinite(r["ref"]) else r["omega"])
    return out


def _f(x, fmt="{:.7f}") -> str:
    return "" if x is None or not np.isfinite(x) else fmt.format(x)


def _parse_args(argv=None) -> argparse.Namespace:
    """The command line (``argv``, default ``sys.argv[1:]``) as parsed options."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=parse_cases, default=list(DEFAULT_CASES),
                    help="Table 6.1 cases, e.g. 2,5,8 or 1-27 [2,5,8,26]")
    ap.add_argument("--all", action="store_true", help="all 27 cases")
    ap.add_argument("--modes", type=int, default=2, help="modes N of the rod [2]")
    ap.add_argument("--variant", choices=("galerkin", "exact"), default="galerkin",
                    help="the N-mode rod: the Galerkin of (4.14) or the reduced exact rod (the default "
                         "model; its .ode file is generated from its expression as the Galerkin rod's) "
                         "[galerkin]")
    ap.add_argument("--ranges", default="3,5", help="upper ends of the Omega ranges from 0.3 [3,5]")
    ap.add_argument("--settings", nargs="+", choices=list(ALL_SETTINGS), default=list(SETTINGS),
                    help="AUTO settings [default fine]; 'tight' = default with EPSS 1e-7, ITMX 20 "
                         "(diagnostic)")
    ap.add_argument("--repeats", type=int, default=3, help="timed repeats, AUTO default/tight and cranksynth")
    ap.add_argument("--repeats-fine", type=int, default=1, help="timed repeats, AUTO fine")
    ap.add_argument("--no-reference", action="store_true", help="skip the shooting reference")
    ap.add_argument("--check-n1", action="store_true",
                    help="also AUTO (default) on the hand-written and on the generated single-mode file")
    ap.add_argument("--cs-max-time", type=float, default=30.0,
                    help="abort a cranksynth curve after this many seconds [30]")
    ap.add_argument("--json", type=Path, default=None, help="write all numbers to this JSON file")
    return ap.parse_args(argv)


def _auto_curves(d, n: int, rng, args, c: dict, tools: dict) -> tuple[dict, list]:
    """AUTO in every setting of ``args`` on one curve: the results by setting and their seeds.

    Records each setting's times and points (or its error) in the curve's entry ``c``
    and its special points in ``tools``; a setting reporting more than
    :data:`MAX_SEEDS` points gives no seeds for the reference.
    """
    autos, seeds = {}, []
    for s in args.settings:
        reps = args.repeats_fine if s == "fine" else args.repeats
        try:
            r = run_auto(d, rng, s if s in SETTINGS else ALL_SETTINGS[s], repeats=reps)
        except RuntimeError as err:
            c[f"auto_{s}_error"] = str(err).splitlines()[0]
            print(f"case {n} {rng} AUTO {s}: {err}", file=sys.stderr)
            continue
        autos[s] = r
        c[f"t_auto_{s}"] = r.wall_time_s
        c[f"auto_{s}"] = {"times": list(r.wall_times_s), "points": r.n_points, "stop": r.stop,
                          "special": [[p.kind, p.omega] for p in r.special],
                          "repeats_agree": r.repeats_agree, "ode_lines": r.ode_lines}
        tools[f"auto_{s}"] = [(_kind(p.kind), p.omega) for p in r.special]
        nz = d.model.n
        if len(r.special) <= MAX_SEEDS:
            seeds += [(f"auto_{s}", _kind(p.kind), p.omega, np.array(p.u0[:nz]),
                       math.atan2(p.u0[nz], p.u0[nz + 1])) for p in r.special]
    return autos, seeds


def _cranksynth_curve(d, n: int, rng, args, c: dict, tools: dict) -> tuple[float, list]:
    """cranksynth on one curve: its median time and its seeds for the reference.

    Records its times, points and note in the curve's entry ``c`` (with the ratio to
    AUTO default, NaN if aborted) and its special points in ``tools``.
    """
    t_cs, times_cs, br, note = run_cranksynth(d, rng, args.repeats, args.cs_max_time)
    c["t_cranksynth"] = t_cs
    sps = [] if br is None else br.special_points
    c["cranksynth"] = {"times": times_cs, "points": 0 if br is None else len(br),
                       "complete": br is not None and bool(br.complete), "note": note,
                       "steps": 0 if br is None else br.steps,
                       "special": [[sp.kind, sp.omega] for sp in sps]}
    if br is not None:
        tools["cranksynth"] = [(sp.kind, float(sp.omega)) for sp in sps]
    seeds = []
    if len(sps) <= MAX_SEEDS:
        seeds = [("cranksynth", sp.kind, float(sp.omega), sp.orbit.x0, 0.0)
                 for sp in sps if sp.orbit is not None]
    if note:
        print(f"case {n} {rng} cranksynth: {note}, {len(sps)} special points", file=sys.stderr)
    aborted = note.startswith("aborted")
    c["ratio"] = float("nan") if aborted else t_cs / c.get("t_auto_default", float("nan"))
    return t_cs, seeds


def _curve_rows(n: int, rng, refs, tools: dict, autos: dict) -> list[dict]:
    """One curve's rows of :func:`point_rows`, with its case, range and cranksynth - AUTO."""
    rows = point_rows(refs, tools)
    for r in rows:
        r["case"], r["range"] = n, rng[1]
        for s in autos:
            a = r.get(f"auto_{s}")
            if a is not None and "cranksynth" in r:
                r[f"cs_minus_auto_{s}"] = r["cranksynth"] - a
    return rows


def _run_curve(d, n: int, rng, shooting, args) -> dict:
    """Every tool and the reference on one case's curve over the Omega range ``rng``.

    Returns the curve's entry (times, points, reference, rows); a progress line goes
    to stderr.
    """
    c = {"case": n, "range": list(rng), "design": d.as_dict()}
    tools: dict[str, list] = {}
    autos, seeds = _auto_curves(d, n, rng, args, c, tools)
    t_cs, cs_seeds = _cranksynth_curve(d, n, rng, args, c, tools)
    # cranksynth's seeds first: a point several seeds refine to keeps the first one's result.
    seeds = cs_seeds + seeds
    refs, c["t_ref"] = ([], 0.0) if shooting is None else reference(shooting, seeds, rng)
    c["reference"] = refs
    c["rows"] = _curve_rows(n, rng, refs, tools, autos)
    line = [f"case {n:2d} 0.3..{rng[1]:g}"]
    line += [f"AUTO {s} {autos[s].wall_time_s:.3f} s" for s in autos]
    line += [f"cs {t_cs:.3f} s", f"cs/AUTO {c['ratio']:.3f}",
             f"ref {len(refs)} pts {c['t_ref']:.1f} s"]
    print(" | ".join(line), file=sys.stderr, flush=True)
    return c


def main(argv=None) -> int:
    args = _parse_args(argv)
    cases = list(cs.TABLE_6_1) if args.all else args.cases
    ranges = [(0.3, float(h)) for h in args.ranges.split(",")]
    load0 = os.getloadavg()

    # cranksynth's first call builds (or loads) the model's functions: timed apart.
    t0 = time.perf_counter()
    cs.frequency_response(nmode_design(cases[0], args.modes, args.variant), omega=ranges[0])
    cs_first = time.perf_counter() - t0

    out_cases, all_rows = [], []
    for n in cases:
        d = nmode_design(n, args.modes, args.variant)
        shooting = None if args.no_reference else Shooting(d)
        for rng in ranges:
            c = _run_curve(d, n, rng, shooting, args)
            all_rows += c["rows"]
            out_cases.append(c)

    n1 = _check_n1(cases, ranges[0], args.repeats) if args.check_n1 else []
    meta = {"date": time.strftime("%Y-%m-%d %H:%M"),
            "machine": f"{platform.machine()}, {os.cpu_count()} cpus, Python {platform.python_version()}",
            "xpplab": xpplab_version(), "cranksynth": getattr(cs, "__version__", "?"),
            "command": " ".join(["python bench/auto_nmode.py",
                                 *(argv if argv is not None else sys.argv[1:])]),
            "modes": args.modes, "variant": args.variant,
            "settings": {s: ALL_SETTINGS[s] for s in args.settings},
            "repeats": args.repeats, "repeats_fine": args.repeats_fine, "cs_first_call_s": cs_first,
            "load": f"{load0[0]:.2f} at start, {os.getloadavg()[0]:.2f} at end (1-min load average)"}
    text = report(meta, out_cases, all_rows, args.settings, n1)
    print(text)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        write_whole(args.json, json.dumps({"meta": meta, "cases": out_cases, "check_n1": n1},
                                     indent=1, default=to_json))
    return 0


def _check_n1(cases, rng, repeats) -> list[dict]:
    """AUTO on the hand-written and the generated file of eq. (4.21) printed, one mode."""
    out = []
    for n in cases:
        d = cs.case(n)
        res = {src: run_auto(d, rng, "default", repeats=repeats, ode=src) for src in ("hand", "generated")}
        h, g = res["hand"], res["generated"]
        pairs = [abs(a[1] - b[1]) for a, b in zip(h.special_points, g.special_points, strict=False)]
        same_kinds = [k for k, _ in h.special_points] == [k for k, _ in g.special_points]
        out.append({"case": n, "t_hand": h.wall_time_s, "t_generated": g.wall_time_s,
                    "points_hand": h.n_points, "points_generated": g.n_points,
                    "same_labels": same_kinds, "max_d_omega": max(pairs, default=0.0),
                    "ode_lines_hand": h.ode_lines, "ode_lines_generated": g.ode_lines})
        print(f"check N=1 case {n}: hand {h.wall_time_s:.3f} s, generated {g.wall_time_s:.3f} s, "
              f"same labels {same_kinds}, max |d Omega| {max(pairs, default=0.0):.1e}", file=sys.stderr)
    return out


def report(meta, cases, rows, settings, n1) -> str:
    rod = {"galerkin": "Galerkin", "exact": "reduced exact"}[meta.get("variant", "galerkin")]
    lines = [f"# AUTO vs cranksynth on the {meta['modes']}-mode {rod} rod (generated .ode)", "",
             f"{meta['date']}, {meta['machine']}; xpplab {meta['xpplab']}; load {meta['load']}",
             f"command: {meta['command']}",
             f"cranksynth first call (builds the model's functions): {meta['cs_first_call_s']:.2f} s; "
             f"times: medians of {meta['repeats']} (fine: {meta['repeats_fine']}) repeats", "",
             "## Times [s]", ""]
    hdr = ["case", "Omega"] + [f"AUTO {s}" for s in settings] + ["cranksynth", "cs/AUTO default",
                                                                 "AUTO pts", "cs pts", "ref", "notes"]
    lines += ["| " + " | ".join(hdr) + " |", "|" + "---|" * len(hdr)]
    for c in cases:
        row = [str(c["case"]), f"0.3-{c['range'][1]:g}"]
        row += [_f(c.get(f"t_auto_{s}"), "{:.3f}") for s in settings]
        row += [_f(c["t_cranksynth"], "{:.3f}"), _f(c["ratio"], "{:.3f}"),
                str(c.get("auto_default", {}).get("points", "")), str(c["cranksynth"]["points"]),
                _f(c["t_ref"], "{:.1f}"), _notes(c, settings)]
        lines.append("| " + " | ".join(row) + " |")
    tools = [f"auto_{s}" for s in settings] + ["cranksynth"]
    lines += ["", "## Special points (Omega; d = tool - reference)", ""]
    hdr = ["case", "range", "kind", "ref"]
    for t in tools:
        hdr += [t.replace("_", " "), "d"]
    hdr += [f"cs - AUTO {s}" for s in settings]
    lines += ["| " + " | ".join(hdr) + " |", "|" + "---|" * len(hdr)]
    for r in rows:
        row = [str(r["case"]), f"{r['range']:g}", r["kind"], _f(r["ref"])]
        for t in tools:
            row += [_f(r.get(t)), _f(r.get("d_" + t), "{:+.1e}")]
        row += [_f(r.get(f"cs_minus_auto_{s}"), "{:+.1e}") for s in settings]
        lines.append("| " + " | ".join(row) + " |")
    lines += ["", "## Summary", ""]
    lines += summary(cases, rows, settings)
    if n1:
        lines += ["", "## Generated vs hand-written single-mode file (eq. 4.21 printed), AUTO default", "",
                  "| case | hand [s] | generated [s] | points | same labels | max d Omega |",
                  "|---|---|---|---|---|---|"]
        for e in n1:
            lines.append(f"| {e['case']} | {e['t_hand']:.3f} | {e['t_generated']:.3f} | "
                         f"{e['points_hand']}/{e['points_generated']} | {e['same_labels']} | "
                         f"{e['max_d_omega']:.1e} |")
        th = statistics.median(e["t_hand"] for e in n1)
        tg = statistics.median(e["t_generated"] for e in n1)
        lines.append(f"\nmedian: hand {th:.3f} s, generated {tg:.3f} s (generated/hand {tg / th:.2f})")
    return "\n".join(lines) + "\n"


def _notes(c, settings) -> str:
    notes = []
    for s in settings:
        a = c.get(f"auto_{s}")
        if a is None:
            notes.append(f"AUTO {s}: {c.get(f'auto_{s}_error', 'not run')}")
        elif a["stop"] != "PARMAX":
            notes.append(f"AUTO {s} stopped: {a['stop']}")
        if a is not None and len(a["special"]) > MAX_SEEDS:
            notes.append(f"AUTO {s}: {len(a['special'])} points, not refined")
    cn = c["cranksynth"]
    if cn["note"]:
        notes.append(f"cranksynth {cn['note']}, {len(cn['special'])} special points")
    return "; ".join(notes)


def summary(cases, rows, settings) -> list[str]:
    out = []
    for t in [f"auto_{s}" for s in settings] + ["cranksynth"]:
        key = "t_" + t
        ts = [c[key] for c in cases if np.isfinite(c.get(key, np.nan))]
        if ts:
            out.append(f"- {t} time per curve: median {statistics.median(ts):.3f} s, "
                       f"min {min(ts):.3f}, max {max(ts):.3f}, total {sum(ts):.2f} s over {len(ts)} curves")
    rs = [c["ratio"] for c in cases if np.isfinite(c["ratio"])]
    if rs:
        bad = [f"{c['case']}@{c['range'][1]:g}: {c['ratio']:.3f}" for c in cases if c["ratio"] > 0.25]
        bad += [f"{c['case']}@{c['range'][1]:g}: cranksynth {c['cranksynth']['note']}" for c in cases
                if c["cranksynth"]["note"]]
        out.append(f"- cranksynth / AUTO default: median {statistics.median(rs):.3f}, max {max(rs):.3f} "
                   f"(target <= 0.25){'; above: ' + ', '.join(bad) if bad else ''}")
    nref = sum(1 for r in rows if np.isfinite(r["ref"]))
    out.append(f"- reference points: {nref} (" + ", ".join(
        f"{sum(1 for r in rows if np.isfinite(r['ref']) and r['kind'] == k)} {k}" for k in KINDS) + ")")
    for t in [f"auto_{s}" for s in settings] + ["cranksynth"]:
        errs = [abs(r["d_" + t]) for r in rows if "d_" + t in r]
        missed = [f"{r['case']}@{r['range']:g}:{r['kind']} {r['ref']:.6f}" for r in rows
                  if np.isfinite(r["ref"]) and t not in r]
        uncon = [f"{r['case']}@{r['range']:g}:{r['kind']} {r[t]:.6f}" for r in rows
                 if t in r and not np.isfinite(r["ref"])]
        s = f"- {t}: {len(errs)} of {nref} reference points"
        if errs:
            s += (f"; |d| median {statistics.median(errs):.1e}, max {max(errs):.1e}, "
                  f"{sum(e <= AGREE_TOL for e in errs)} within 1e-5, "
                  f"{sum(e <= 1e-7 for e in errs)} within 1e-7")
        if missed:
            s += "; missed " + ", ".join(missed)
        if uncon:
            s += "; no reference for " + ", ".join(uncon)
        out.append(s)
    for s in settings:
        key = f"cs_minus_auto_{s}"
        ds = [abs(r[key]) for r in rows if key in r]
        if ds:
            far = [f"{r['case']}@{r['range']:g}:{r['kind']} {r[key]:+.1e}" for r in rows
                   if key in r and abs(r[key]) > AGREE_TOL]
            only_cs = sum(1 for r in rows if "cranksynth" in r and f"auto_{s}" not in r)
            only_auto = sum(1 for r in rows if f"auto_{s}" in r and "cranksynth" not in r)
            out.append(f"- cranksynth vs AUTO {s}: {len(ds)} common points, "
                       f"{sum(d <= AGREE_TOL for d in ds)} "
                       f"agree to 1e-5 (required), max {max(ds):.1e}; {only_cs} reported by cranksynth only, "
                       f"{only_auto} by AUTO only" + ("; beyond 1e-5: " + ", ".join(far) if far else ""))
    return out


if __name__ == "__main__":
    sys.exit(main())
