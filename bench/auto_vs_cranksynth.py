"""AUTO (XPPAUT via xpplab) against cranksynth on the 27 cases of Table 6.1.

For every case: the frequency response Omega = 0.3 .. 3.0 of eq. (4.21) by

* AUTO, setting "default" (NTST 40, DS 0.01, DSMAX 0.02) and "fine" (NTST 60,
  DS 0.001, DSMAX 0.002), see bench/auto_runner.py;
* cranksynth, ``cs.frequency_response(design, omega=(0.3, 3.0))``, when the
  installed cranksynth has it (otherwise AUTO only);
* a tight-tolerance shooting reference (scipy DOP853, rtol 1e-12, written here
  independently of both): every LP/PD that either tool reports is refined by
  Newton's method on (orbit, Omega) with det(M -+ I) = 0, M the monodromy matrix.

Reported: wall times (median of repeats), their ratio, every special point of
each tool, its difference from the reference, points that a tool misses and
points that no reference confirms. Tables go to bench/out/ and to stdout.

Run from the repository root::

    python bench/auto_vs_cranksynth.py                    # all 27 cases
    python bench/auto_vs_cranksynth.py --cases 2,5,8 --settings default
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import platform
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

try:
    from bench.auto_runner import SETTINGS, run_auto, xpplab_version
except ImportError:  # run as a script from anywhere
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from auto_runner import SETTINGS, run_auto, xpplab_version

import cranksynth as cs

OMEGA_RANGE = (0.3, 3.0)
#: A tool's point and a reference point of the same kind are the same bifurcation
#: when their Omega differ by less than this (case 2's two folds are 1.7e-4 apart,
#: AUTO's default setting puts its single fold there 1.6e-3 away).
MATCH_TOL = 5e-3
#: A matched point further than this from the reference is flagged in the table.
FAR_TOL = 1e-4
#: Two refined points of the same kind closer than this are one point.
SAME_TOL = 1e-7
OUT_DIR = Path(__file__).resolve().parent / "out"
PI = math.pi


# --------------------------------------------------------------------------
# Tight-tolerance shooting reference (independent of AUTO and of cranksynth)
# --------------------------------------------------------------------------

def _rod_acceleration(design, omega: float):
    """v'' = a(t, v, w) of eq. (4.21) with the exact kinematics in t.

    Plain scalar arithmetic, so it also runs on complex (v, w): the Jacobian is
    taken by complex step, exact to rounding.
    """
    xi, S, mu2, mu3, mu4 = (float(getattr(design, k)) for k in ("xi", "S", "mu2", "mu3", "mu4"))
    printed = getattr(design, "variant", "printed") == "printed"
    om, om2 = omega, omega * omega
    a1 = PI**2 * (S + 1.0 / 3.0)
    a2 = PI**2 / 3 + PI**2 * S - 1.25
    a3 = (0.5 + S) * PI**2 * xi * om2
    pi4 = PI**4

    def acc(t, v, w):
        st, ct = math.sin(om * t), math.cos(om * t)
        sp = -xi * st                      # sin(phi)
        c = math.sqrt(1.0 - sp * sp)       # cos(phi)
        T = sp / c
        phid = -xi * om * ct / c
        phidd = xi * om2 * st * (1.0 - xi * xi) / c**3
        s_rel = st * c - ct * sp           # sin(Omega t - phi)
        c_rel = ct * c + st * sp           # cos(Omega t - phi)
        m = 1.0 + PI * T * v + 0.5 * S * pi4 * v * v
        q = (2 * mu2 * w + (2 / PI) * (phidd - 2 * xi * om2 * s_rel)
             + v * (1 + a1 * phidd * T + a2 * phid * phid + a3 * ct / c)
             + v * v * (PI * phidd + 2 * PI * xi * om2 * T * c_rel)
             + 0.5 * pi4 * S * v * w * w)
        if printed:
            q += (v * (2 * mu3 * PI**2 * (om - 2 * phid) * T + 2 * mu4 * PI**2 * (phid - om) * T)
                  + 2 * PI * phid * T * v * w + 0.5 * PI**2 * phidd * T * v**3
                  + (PI**2 * phid * T + mu4 * pi4) * v * v * w)
        else:
            q += (v * ((2 * mu3 / PI**2) * (om - phid) * T + 2 * mu4 * PI**2 * (phid - om) * T)
                  + 2 * PI * phid * v * w + PI**2 * phidd * T * v**3
                  + (PI**2 * phid * T + 0.5 * mu4 * pi4) * v * v * w)
        return -q / m

    return acc


_H = 1e-30


def _flow(design, omega: float, theta0: float, z0, rtol: float = 1e-12, dense: bool = False):
    """One forcing period from phase theta0 = Omega t0: end state, monodromy, solution."""
    acc = _rod_acceleration(design, omega)

    def rhs(t, y):
        v, w = y[0], y[1]
        av = acc(t, v + 1j * _H, w).imag / _H
        aw = acc(t, v, w + 1j * _H).imag / _H
        return [w, acc(t, v, w), y[3], av * y[2] + aw * y[3], y[5], av * y[4] + aw * y[5]]

    t0 = theta0 / omega
    sol = solve_ivp(rhs, (t0, t0 + 2 * PI / omega), [z0[0], z0[1], 1.0, 0.0, 0.0, 1.0],
                    method="DOP853", rtol=rtol, atol=1e-14, dense_output=dense)
    if sol.status != 0:
        raise RuntimeError(f"shooting integration failed: {sol.message}")
    y = sol.y[:, -1]
    M = np.array([[y[2], y[4]], [y[3], y[5]]])
    return y[:2], M, sol


@dataclass(frozen=True)
class ReferencePoint:
    """A special point located by tight-tolerance shooting."""

    kind: str
    omega: float
    amplitude: float
    multipliers: np.ndarray = field(repr=False)
    residual: float = float("nan")
    iterations: int = 0
    converged: bool = False
    seed_omega: float = float("nan")
    seeds: tuple[str, ...] = ()
    time_s: float = 0.0


def refine_special_point(design, kind: str, omega: float, z0, theta0: float, *,
                         tol: float = 1e-11, max_iter: int = 15) -> ReferencePoint:
    """Newton's method on (v0, w0, Omega) for a periodic orbit with det(M - s I) = 0.

    s = +1 for LP (a multiplier at +1: fold), s = -1 for PD. The phase theta0
    of the start state is held fixed. Jacobian: M - I exactly, the rest by
    forward differences (step 1e-7), which only slows Newton to a linear rate
    of about 1e-6 per iteration.
    """
    sigma = 1.0 if kind == "LP" else -1.0
    eye = np.eye(2)
    u = np.array([z0[0], z0[1], omega], float)
    t_start = time.perf_counter()

    def residual(u):
        zT, M, _ = _flow(design, u[2], theta0, u[:2])
        return np.r_[zT - u[:2], np.linalg.det(M - sigma * eye)], M

    converged, iterations, r = False, 0, np.full(3, np.inf)
    while iterations < max_iter:
        iterations += 1
        r, M = residual(u)
        J = np.empty((3, 3))
        J[:2, :2] = M - eye
        for j in range(3):
            h = 1e-7 * max(1.0, abs(u[2])) if j == 2 else 1e-6 * max(1e-2, np.abs(u[:2]).max())
            up = u.copy()
            up[j] += h
            rp, _ = residual(up)
            col = (rp - r) / h
            if j < 2:
                J[2, j] = col[2]
            else:
                J[:, 2] = col
        try:
            du = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            break
        u = u + du
        # Diverging (or jumping to another part of the branch): give up.
        if not np.all(np.isfinite(u)) or u[2] <= 0 or abs(du[2]) > 0.05:
            break
        if abs(du[2]) < tol and np.abs(du[:2]).max() < tol * 10 and np.abs(r).max() < 1e-8:
            converged = True
            break
    zT, M, sol = _flow(design, u[2], theta0, u[:2], dense=True)
    r = np.r_[zT - u[:2], np.linalg.det(M - sigma * eye)]
    tt = np.linspace(sol.t[0], sol.t[-1], 2001)
    amp = float(np.abs(sol.sol(tt)[0]).max())
    return ReferencePoint(kind=kind, omega=float(u[2]), amplitude=amp,
                          multipliers=np.linalg.eigvals(M), residual=float(np.abs(r).max()),
                          iterations=iterations, converged=converged and np.abs(r).max() < 1e-8,
                          seed_omega=float(omega), time_s=time.perf_counter() - t_start)


def _seed_states(auto_results, omega: float, amplitude: float, k: int = 4):
    """States (v, w) and phases of the k AUTO branch points nearest (omega, amplitude)."""
    cands = []
    for res in auto_results:
        d = ((res.omega - omega) / 2e-3) ** 2
        if np.isfinite(amplitude) and amplitude > 0:
            d = d + ((res.amplitude - amplitude) / (0.05 * amplitude)) ** 2
        for i in np.argsort(d)[:k]:
            cands.append((float(d[i]), res.state0[i]))
    cands.sort(key=lambda c: c[0])
    return [(s[:2], math.atan2(s[2], s[3])) for _, s in cands[:k]]


#: A seed without a state whose refinement lands further than this from it is
#: retried from other branch points (a neighbouring fold may have captured it).
RETRY_TOL = 1e-6


def _refine_seed(design, kind, omega, amp, u0, auto_results):
    if u0 is not None:
        starts = [((u0[0], u0[1]), math.atan2(u0[2], u0[3]))]
    else:
        starts = _seed_states(auto_results, omega, amp)
    best = None
    for z0, theta0 in starts:
        try:
            rp = refine_special_point(design, kind, omega, z0, theta0)
        except Exception:  # a failed start is tried from the next candidate
            continue
        if rp.converged and (best is None or abs(rp.omega - omega) < abs(best.omega - omega)):
            best = rp
        if best is not None and abs(best.omega - omega) < RETRY_TOL:
            break
    return best


def reference_points(design, seeds, auto_results) -> tuple[list[ReferencePoint], float]:
    """Refine every seed (source, kind, omega, amplitude, u0 or None); merge duplicates.

    A seed with AUTO's state u0 starts from it; one without (cranksynth's points)
    from the nearest AUTO branch points in (Omega, amplitude).
    """
    refs: list[ReferencePoint] = []
    t0 = time.perf_counter()
    for source, kind, omega, amp, u0 in seeds:
        if kind not in ("LP", "PD"):
            continue
        rp = _refine_seed(design, kind, omega, amp, u0, auto_results)
        if rp is None or not OMEGA_RANGE[0] <= rp.omega <= OMEGA_RANGE[1] + 0.1:
            continue
        for i, q in enumerate(refs):
            if q.kind == rp.kind and abs(q.omega - rp.omega) < SAME_TOL:
                refs[i] = ReferencePoint(**{**q.__dict__, "seeds": q.seeds + (source,)})
                break
        else:
            refs.append(ReferencePoint(**{**rp.__dict__, "seeds": (source,)}))
    refs.sort(key=lambda q: q.omega)
    return refs, time.perf_counter() - t0


# --------------------------------------------------------------------------
# cranksynth side
# --------------------------------------------------------------------------

@dataclass
class CsResult:
    wall_time_s: float = float("nan")
    wall_times_s: tuple = ()
    special_points: list = field(default_factory=list)   # (kind, omega, amplitude)
    error: str = ""


def find_frequency_response():
    """cranksynth's frequency_response and where it came from, or (None, reason)."""
    if hasattr(cs, "frequency_response"):
        return cs.frequency_response, "cs.frequency_response"
    try:  # built but not yet re-exported by the package
        from cranksynth.core.continuation import frequency_response
    except Exception as err:
        return None, f"cranksynth has no frequency_response ({type(err).__name__})"
    return frequency_response, "cranksynth.core.continuation.frequency_response (not yet in cs)"


def run_cranksynth(fr, design, repeats: int) -> CsResult:
    times, br = [], None
    try:
        for _ in range(max(1, repeats)):
            t0 = time.perf_counter()
            br = fr(design, omega=OMEGA_RANGE)
            times.append(time.perf_counter() - t0)
    except Exception as err:  # reported in the table, the bench goes on
        return CsResult(error=f"{type(err).__name__}: {err}".splitlines()[0][:200])
    pts = [(p.kind, float(p.omega), float(getattr(p, "amplitude", float("nan"))))
           for p in br.special_points]
    return CsResult(wall_time_s=float(statistics.median(times)), wall_times_s=tuple(times),
                    special_points=pts)


# --------------------------------------------------------------------------
# Matching and tables
# --------------------------------------------------------------------------

def match(points, anchors, tol=MATCH_TOL):
    """Greedy one-to-one matching of (kind, omega) points to anchors by |d omega|.

    Returns {anchor index: point index}, and the unmatched point indices.
    """
    pairs = sorted((abs(p[1] - a[1]), i, j) for i, p in enumerate(points)
                   for j, a in enumerate(anchors) if p[0] == a[0] and abs(p[1] - a[1]) < tol)
    used_p, used_a, out = set(), set(), {}
    for _, i, j in pairs:
        if i not in used_p and j not in used_a:
            used_p.add(i)
            used_a.add(j)
            out[j] = i
    return out, [i for i in range(len(points)) if i not in used_p]


TOOLS = ("auto_default", "auto_fine", "cranksynth")


def _anchor_rows(case: int, refs, tool_points: dict) -> tuple[list, list[dict]]:
    """The anchors (kind, omega) of one case's rows and the rows: the reference's points,
    or without a reference the points of the most complete tool available."""
    if refs:
        anchors = [(r.kind, r.omega) for r in refs]
        rows = [{"case": case, "kind": r.kind, "ref": r.omega, "ref_amplitude": r.amplitude}
                for r in refs]
        return anchors, rows
    base = next((t for t in ("cranksynth", "auto_fine", "auto_default")
                 if tool_points.get(t)), None)
    anchors = [(k, w) for k, w, *_ in tool_points.get(base, [])] if base else []
    rows = [{"case": case, "kind": k, "ref": float("nan"), "ref_amplitude": float("nan"),
             "anchor": base} for k, _ in anchors]
    return anchors, rows


def _merge_unconfirmed(extra: list[dict]) -> list[dict]:
    """Unconfirmed points of different tools at the same place share a row."""
    merged: list[dict] = []
    for e in sorted(extra, key=lambda e: next(e[t] for t in TOOLS if t in e)):
        w = next(e[t] for t in TOOLS if t in e)
        for r in merged:
            rw = next(r[t] for t in TOOLS if t in r)
            t_new = next(t for t in TOOLS if t in e)
            if r["kind"] == e["kind"] and abs(rw - w) < MATCH_TOL and t_new not in r:
                r[t_new] = w
                r["unconfirmed"] += "," + t_new
                break
        else:
            merged.append(dict(e))
    return merged


def case_rows(case: int, refs, tool_points: dict) -> list[dict]:
    """One row per bifurcation: the reference (if any) and each tool's Omega."""
    anchors, rows = _anchor_rows(case, refs, tool_points)
    extra = []
    for tool in TOOLS:
        pts = tool_points.get(tool)
        if pts is None:
            continue
        m, unmatched = match([(p[0], p[1]) for p in pts], anchors)
        for j, i in m.items():
            rows[j][tool] = pts[i][1]
        for i in unmatched:
            extra.append({"case": case, "kind": pts[i][0], "ref": float("nan"),
                          "ref_amplitude": float("nan"), tool: pts[i][1], "unconfirmed": tool})
    out = rows + _merge_unconfirmed(extra)
    for r in out:
        for tool in TOOLS:
            if tool in r and np.isfinite(r["ref"]):
                r["d_" + tool] = r[tool] - r["ref"]
        if "cranksynth" in r and "auto_default" in r:
            r["cs_minus_auto"] = r["cranksynth"] - r["auto_default"]
    out.sort(key=lambda r: r["ref"] if np.isfinite(r["ref"])
             else next(r[t] for t in TOOLS if t in r))
    return out


def _fmt_w(x) -> str:
    return "" if x is None or not np.isfinite(x) else f"{x:.7f}"


def _fmt_d(x) -> str:
    return "" if x is None or not np.isfinite(x) else f"{x:+.1e}"


def _fmt_t(x) -> str:
    return "" if x is None or not np.isfinite(x) else f"{x:.3f}"


def _times_table(case_table, tools_run) -> str:
    hdr = ["case", "xi", "S", "mu2", "mu3", "mu4"]
    if "auto_default" in tools_run:
        hdr += ["AUTO default", "pts"]
    if "auto_fine" in tools_run:
        hdr += ["AUTO fine", "pts"]
    if "cranksynth" in tools_run:
        hdr += ["cranksynth", "cs/AUTO default"]
    hdr += ["ref", "special points (AUTO default)"]
    out = ["| " + " | ".join(hdr) + " |\n|" + "---|" * len(hdr) + "\n"]
    for c in case_table:
        row = [str(c["case"])] + [f"{c[k]:g}" for k in ("xi", "S", "mu2", "mu3", "mu4")]
        if "auto_default" in tools_run:
            row += [_fmt_t(c.get("t_auto_default")), str(c.get("n_auto_default", ""))]
        if "auto_fine" in tools_run:
            row += [_fmt_t(c.get("t_auto_fine")), str(c.get("n_auto_fine", ""))]
        if "cranksynth" in tools_run:
            row += [_fmt_t(c.get("t_cranksynth")) or c.get("cs_error", "")[:40],
                    f"{c['ratio']:.3f}" if np.isfinite(c.get("ratio", np.nan)) else ""]
        row += [_fmt_t(c.get("t_ref")), c.get("auto_default_points", "")]
        out.append("| " + " | ".join(row) + " |\n")
    return "".join(out)


def _point_note(r, meta, tools_run) -> str:
    note = []
    if r.get("unconfirmed"):
        note.append(("no reference: " if meta["reference"] else "only: ") + r["unconfirmed"])
    missed = [t for t in tools_run if np.isfinite(r["ref"]) and t not in r]
    if missed:
        note.append("missed by " + ", ".join(missed))
    off = [t for t in tools_run if abs(r.get("d_" + t, 0.0)) > FAR_TOL]
    if off:
        note.append(f"off by > {FAR_TOL:g}: " + ", ".join(off))
    return "; ".join(note)


def _points_table(point_rows, meta, tools_run) -> str:
    both = "cranksynth" in tools_run and "auto_default" in tools_run
    hdr = ["case", "kind", "ref"]
    for t in TOOLS:
        if t in tools_run:
            hdr += [t.replace("_", " "), "d"]
    hdr += (["cs - AUTO default"] if both else []) + ["note"]
    out = ["| " + " | ".join(hdr) + " |\n|" + "---|" * len(hdr) + "\n"]
    for r in point_rows:
        row = [str(r["case"]), r["kind"], _fmt_w(r["ref"])]
        for t in TOOLS:
            if t in tools_run:
                row += [_fmt_w(r.get(t)), _fmt_d(r.get("d_" + t))]
        if both:
            row += [_fmt_d(r.get("cs_minus_auto"))]
        row.append(_point_note(r, meta, tools_run))
        out.append("| " + " | ".join(row) + " |\n")
    return "".join(out)


def markdown(meta, case_table, point_rows, summary, tools_run) -> str:
    f = io.StringIO()
    p = f.write
    p("# AUTO (xpplab) vs cranksynth: frequency responses of Table 6.1\n\n")
    p(f"{meta['date']} on {meta['machine']}; xpplab {meta['xpplab']}, cranksynth "
      f"{meta['cranksynth']}; Omega {OMEGA_RANGE[0]} to {OMEGA_RANGE[1]}. Command: "
      f"`{meta['command']}`\n\ncranksynth: {meta['cranksynth_call']}. Machine load: {meta['load']}.\n\n")
    p("AUTO times: wall time of the continuation call only, median of "
      f"{meta['repeats']} (default) / {meta['repeats_fine']} (fine) repeats. "
      + ("ref = tight-tolerance shooting (DOP853 rtol 1e-12) refining every point any tool "
         "reports; d = tool minus ref.\n\n" if meta["reference"] else
         "No reference run (--no-reference).\n\n"))
    p("## Summary\n\n")
    for k, v in summary.items():
        p(f"- {k}: {v}\n")
    p("\n## Times per case [s]\n\n")
    p(_times_table(case_table, tools_run))
    p("\n## Special points (Omega)\n\n")
    p(_points_table(point_rows, meta, tools_run))
    return f.getvalue()


def write_whole(path: Path, text: str) -> None:
    """Whole file or nothing: temp file, then rename."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _csv_text(rows: list[dict], cols: list[str]) -> str:
    f = io.StringIO()
    w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if isinstance(r.get(k), float) and not np.isfinite(r[k]) else r.get(k, ""))
                    for k in cols})
    return f.getvalue()


def parse_cases(s: str) -> list[int]:
    """Table 6.1 case numbers from "2,5,8" or "1-26" (an argparse type)."""
    out: list[int] = []
    for part in s.split(","):
        if "-" in part:
            a, b = part.split("-")
            out += range(int(a), int(b) + 1)
        elif part:
            out.append(int(part))
    bad = [c for c in out if c not in cs.TABLE_6_1]
    if bad:
        raise argparse.ArgumentTypeError(f"cases must be in 1..27, got {bad}")
    return out


def _parse_args(argv=None) -> argparse.Namespace:
    """The command line (``argv``, default ``sys.argv[1:]``) as parsed options."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=parse_cases, default=list(cs.TABLE_6_1),
                    help="e.g. 1-27 (default), 2,5,8")
    ap.add_argument("--settings", nargs="+", choices=list(SETTINGS), default=list(SETTINGS),
                    help="AUTO settings to run (default: both)")
    ap.add_argument("--repeats", type=int, default=3, help="timed repeats, AUTO default and cranksynth")
    ap.add_argument("--repeats-fine", type=int, default=1, help="timed repeats, AUTO fine")
    ap.add_argument("--no-cranksynth", action="store_true", help="AUTO (and reference) only")
    ap.add_argument("--no-reference", action="store_true", help="skip the shooting reference")
    ap.add_argument("--variant", choices=("printed", "consistent"), default="printed")
    ap.add_argument("--out", type=Path, default=OUT_DIR, help="output directory")
    return ap.parse_args(argv)


def _auto_case(design, n: int, args, c: dict) -> tuple[dict, dict, list]:
    """AUTO in every setting of ``args`` on case ``n``: results, special points and seeds.

    Records each setting's time, points and stop (or its error) in the case's entry ``c``.
    """
    autos, tool_points, seeds = {}, {}, []
    for s in args.settings:
        reps = args.repeats if s == "default" else args.repeats_fine
        try:
            r = run_auto(design, OMEGA_RANGE, s, repeats=reps)
        except RuntimeError as err:
            print(f"case {n} AUTO {s}: {err}", file=sys.stderr)
            c[f"auto_{s}_error"] = str(err).splitlines()[0]
            continue
        autos[s] = r
        c[f"t_auto_{s}"] = r.wall_time_s
        c[f"n_auto_{s}"] = r.n_points
        c[f"stop_auto_{s}"] = r.stop
        tool_points[f"auto_{s}"] = [(p.kind, p.omega, p.amplitude) for p in r.special]
        seeds += [(f"auto_{s}", p.kind, p.omega, p.amplitude, p.u0) for p in r.special]
        c[f"auto_{s}_points"] = " ".join(f"{k} {w:.7f}" for k, w in r.special_points)
        if not r.repeats_agree:
            print(f"case {n} AUTO {s}: repeats labelled different points", file=sys.stderr)
    return autos, tool_points, seeds


def _cranksynth_case(fr, design, n: int, args, c: dict, tool_points: dict, seeds: list) -> None:
    """cranksynth on case ``n``: its time and points (or its error) into ``c``, its
    special points into ``tool_points`` and its seeds appended to ``seeds``."""
    cr = run_cranksynth(fr, design, args.repeats)
    if cr.error:
        c["cs_error"] = cr.error
        print(f"case {n} cranksynth: {cr.error}", file=sys.stderr)
        return
    c["t_cranksynth"] = cr.wall_time_s
    tool_points["cranksynth"] = cr.special_points
    seeds += [("cranksynth", k, w, a, None) for k, w, a in cr.special_points]
    c["cs_points"] = " ".join(f"{k} {w:.7f}" for k, w, _ in cr.special_points)


def _case_dump(n: int, design, c: dict, autos: dict, refs, rows) -> dict:
    """Case ``n``'s entry of the JSON file: design, summary, AUTO runs, reference, rows."""
    return {"case": n, "design": design.as_dict(), "summary": c,
            "auto": {s: r.as_dict() for s, r in autos.items()},
            "reference": [{"kind": q.kind, "omega": q.omega, "amplitude": q.amplitude,
                           "residual": q.residual, "iterations": q.iterations,
                           "seeds": list(q.seeds),
                           "multipliers": [[float(m.real), float(m.imag)]
                                           for m in q.multipliers]} for q in refs],
            "points": rows}


def _print_case(n: int, settings, autos: dict, c: dict, refs) -> None:
    """Case ``n``'s progress line on stderr: each tool's time and AUTO's special points."""
    line = [f"case {n:2d}"]
    for s in settings:
        if s in autos:
            line.append(f"AUTO {s} {autos[s].wall_time_s:6.3f} s "
                        + " ".join(f"{k} {w:.6f}" for k, w in autos[s].special_points))
    if "t_cranksynth" in c:
        line.append(f"cs {c['t_cranksynth']:.3f} s")
    if "t_ref" in c:
        line.append(f"ref {len(refs)} pts {c['t_ref']:.1f} s")
    print(" | ".join(line), file=sys.stderr, flush=True)


def _run_case(fr, n: int, args) -> tuple[dict, list[dict], dict]:
    """Every tool (cranksynth if ``fr``) and the reference on case ``n``.

    Returns the case's entry of the times table, its rows of the points table and
    its entry of the JSON file.
    """
    design = cs.case(n, args.variant)
    c = {"case": n, **{k: float(getattr(design, k)) for k in ("xi", "S", "mu2", "mu3", "mu4")}}
    autos, tool_points, seeds = _auto_case(design, n, args, c)
    if fr is not None:
        _cranksynth_case(fr, design, n, args, c, tool_points, seeds)
    c["ratio"] = c.get("t_cranksynth", np.nan) / c.get("t_auto_default", np.nan)
    refs: list[ReferencePoint] = []
    if not args.no_reference and autos:
        # Prefer seeds from the finer runs: same refined point, fewer iterations.
        order = {"auto_fine": 0, "cranksynth": 1, "auto_default": 2}
        seeds.sort(key=lambda s: order.get(s[0], 3))
        refs, c["t_ref"] = reference_points(design, seeds, list(autos.values()))
    rows = case_rows(n, refs, tool_points)
    dump = _case_dump(n, design, c, autos, refs, rows)
    _print_case(n, args.settings, autos, c, refs)
    return c, rows, dump


def _write_outputs(out: Path, md: str, meta: dict, summary: dict, case_table, point_rows, dump) -> None:
    """The report into directory ``out``: markdown, the points and cases CSV, JSON."""
    out.mkdir(parents=True, exist_ok=True)
    write_whole(out / "auto_vs_cranksynth.md", md)
    pcols = ["case", "kind", "ref", "ref_amplitude"] + [x for t in TOOLS for x in (t, "d_" + t)] + [
        "cs_minus_auto", "unconfirmed"]
    write_whole(out / "auto_vs_cranksynth_points.csv", _csv_text(point_rows, pcols))
    ccols = ["case", "xi", "S", "mu2", "mu3", "mu4", "t_auto_default", "n_auto_default",
             "stop_auto_default", "t_auto_fine", "n_auto_fine", "stop_auto_fine", "t_cranksynth",
             "ratio", "t_ref", "auto_default_points", "auto_fine_points", "cs_points", "cs_error"]
    write_whole(out / "auto_vs_cranksynth_cases.csv", _csv_text(case_table, ccols))
    write_whole(out / "auto_vs_cranksynth.json",
           json.dumps({"meta": meta, "summary": summary, "cases": dump}, indent=1, default=to_json))


def main(argv=None) -> int:
    args = _parse_args(argv)

    fr, fr_source = (None, "not run (--no-cranksynth)") if args.no_cranksynth else find_frequency_response()
    have_cs = fr is not None
    if not have_cs:
        print(f"{fr_source}: AUTO only", file=sys.stderr)
    load_start = os.getloadavg()
    tools_run = [f"auto_{s}" for s in args.settings] + (["cranksynth"] if have_cs else [])
    cs_cold = float("nan")
    if have_cs:
        # The first call builds and caches the CasADi graphs; time it apart.
        t0 = time.perf_counter()
        first = run_cranksynth(fr, cs.case(args.cases[0], args.variant), 1)
        cs_cold = time.perf_counter() - t0 if not first.error else float("nan")

    case_table, point_rows, dump = [], [], []
    for n in args.cases:
        c, rows, case_dump = _run_case(fr, n, args)
        point_rows += rows
        case_table.append(c)
        dump.append(case_dump)

    summary = _summary(case_table, point_rows, tools_run, cs_cold)
    meta = {"date": time.strftime("%Y-%m-%d %H:%M"),
            "machine": f"{platform.machine()}, {os.cpu_count()} cpus, {platform.python_version()}",
            "xpplab": xpplab_version(), "cranksynth": getattr(cs, "__version__", "?"),
            "command": " ".join(["python bench/auto_vs_cranksynth.py", *(argv or sys.argv[1:])]),
            "repeats": args.repeats, "repeats_fine": args.repeats_fine, "cranksynth_call": fr_source,
            "reference": not args.no_reference,
            "load": f"{load_start[0]:.2f} at start, {os.getloadavg()[0]:.2f} at end (1-min load average)"}
    md = markdown(meta, case_table, point_rows, summary, tools_run)
    _write_outputs(args.out, md, meta, summary, case_table, point_rows, dump)
    print(md)
    return 0


def to_json(x):
    """``json.dumps`` default: numpy arrays and scalars as plain Python values."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    return str(x)


def _summary(case_table, rows, tools_run, cs_cold) -> dict:
    out: dict[str, str] = {}
    for t in tools_run:
        ts = [c[f"t_{t}"] for c in case_table if np.isfinite(c.get(f"t_{t}", np.nan))]
        if ts:
            out[f"{t} time per curve"] = (f"median {statistics.median(ts):.3f} s, min {min(ts):.3f}, "
                                          f"max {max(ts):.3f}, total {sum(ts):.2f} s over {len(ts)} cases")
    if "cranksynth" in tools_run:
        rs = [c["ratio"] for c in case_table if np.isfinite(c.get("ratio", np.nan))]
        if rs:
            out["cranksynth / AUTO default"] = (f"median {statistics.median(rs):.3f}, max {max(rs):.3f} "
                                                f"(target <= 0.25); first (cold) call {cs_cold:.2f} s")
    tr = [c["t_ref"] for c in case_table if "t_ref" in c]
    if tr:
        out["shooting reference"] = f"total {sum(tr):.1f} s, median {statistics.median(tr):.2f} s per case"
    nref = sum(1 for r in rows if np.isfinite(r["ref"]))
    if nref:
        nlp = sum(1 for r in rows if np.isfinite(r["ref"]) and r["kind"] == "LP")
        out["reference points"] = f"{nref} ({nlp} LP, {nref - nlp} PD)"
    if not nref:
        return out | _summary_unreferenced(rows, tools_run)
    for t in tools_run:
        found = sum(1 for r in rows if t in r and np.isfinite(r["ref"]))
        missed = [f"{r['case']}:{r['kind']} {r['ref']:.5f}" for r in rows
                  if np.isfinite(r["ref"]) and t not in r]
        uncon = [f"{r['case']}:{r['kind']} {r[t]:.5f}" for r in rows
                 if t in r and not np.isfinite(r["ref"])]
        errs = [abs(r["d_" + t]) for r in rows if "d_" + t in r]
        s = f"{found} of {nref} reference points"
        if errs:
            s += (f"; |Omega - ref| median {statistics.median(errs):.1e}, max {max(errs):.1e}, "
                  f"{sum(e <= 1e-7 for e in errs)} within 1e-7")
        if missed:
            s += "; missed " + ", ".join(missed)
        if uncon:
            s += "; unconfirmed " + ", ".join(uncon)
        out[f"{t} special points"] = s
    return out


def _summary_unreferenced(rows, tools_run) -> dict:
    """Without a reference: each tool against the anchor tool (cranksynth if run)."""
    out = {}
    anchor = next((r["anchor"] for r in rows if r.get("anchor")), None)
    for t in tools_run:
        pts = [r for r in rows if t in r]
        s = f"{len(pts)} points"
        if anchor and t != anchor:
            both = [abs(r[t] - r[anchor]) for r in pts if anchor in r]
            only = [f"{r['case']}:{r['kind']} {r[t]:.5f}" for r in pts if anchor not in r]
            absent = [f"{r['case']}:{r['kind']} {r[anchor]:.5f}" for r in rows
                      if anchor in r and t not in r]
            if both:
                s += (f"; vs {anchor}: {len(both)} matched, |d Omega| median "
                      f"{statistics.median(both):.1e}, max {max(both):.1e}")
            if only:
                s += f"; not reported by {anchor}: " + ", ".join(only)
            if absent:
                s += f"; reported only by {anchor}: " + ", ".join(absent)
        out[f"{t} special points"] = s
    return out


if __name__ == "__main__":
    sys.exit(main())
