"""The chapter-4 multiple-scales (MMS) predictions beside the numerical solution of eq. (4.21).

What it computes (printed variant of (4.21) unless ``--variant consistent``):

1. Table 6.2 recomputed: for the Table 6.1 cases, the LP/PD points of the
   numerical period-1 response (``cs.frequency_response``, 0.3 <= Omega <= 3)
   beside ``cranksynth.rod.mms.predicted_special_points`` (chapter 4, first order;
   and the PDs with the O(epsilon^2) correction), the dissertation's printed
   "Analytical" column, and that column recomputed the way the dissertation
   evidently did it (PD: Omega = 2 +- sqrt(...), without the factor 2 of (4.37)).
2. Figs. 6.2/6.3 equivalents (cases 5 and 6): the MMS curves over the numerical
   response, amplitude by amplitude (max |v|) and harmonic by harmonic.
3. The PD1/PD2 agreement as xi -> 0: errors of the first-order MMS points, the
   estimated O(epsilon^2) error, and the second-order points.
4. The suppressing mass ratios: formula vs the numerical minimum of the 2nd
   (3rd) harmonic at Omega = 1/2 (1/3) over a fine S grid.
5. Where MMS stops being useful as xi grows: a Table 6.3 equivalent.
6. The subharmonic (Omega ~ 3) existence boundary and the 1/3 superharmonic's
   forcing and frequency shift: re-derived vs printed vs numerics.

Outputs (``--out``, default ``studies/out/mms_vs_numerics``; each file written
whole or not at all): ``mms_vs_numerics.md`` (tables, verdicts),
``data.json`` (every number), ``fig_6_2_case5.png``, ``fig_6_3_case6.png``,
``fig_pd_convergence.png``, ``fig_suppressing_S.png``, ``fig_table_6_3.png``.

Usage::

    python studies/mms_vs_numerics.py [--out DIR] [--quick] [--no-figures] [--variant printed]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from table_6_2 import TABLE_6_2  # noqa: E402  (the printed Table 6.2, transcribed there)

import cranksynth as cs  # noqa: E402
from cranksynth import files  # noqa: E402
from cranksynth.core.continuation import period_doubled_branch  # noqa: E402
from cranksynth.rod import mms  # noqa: E402
from cranksynth.rod.mms import coefficients as co  # noqa: E402

pi = math.pi
OMEGA = (0.3, 3.0)
#: Table 6.3 as printed: (S, mu2) -> (AUTO limit, MMS limit) in xi (None: "no limit").
TABLE_6_3 = {(0.0, 0.04): (0.35, None), (0.5, 0.04): (0.25, 0.05), (1.0, 0.04): (0.15, 0.036),
             (0.0, 0.02): (0.25, None), (0.5, 0.02): (0.20, 0.025), (1.0, 0.02): (0.10, 0.018)}


def quiet(fn, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mms.MMSValidityWarning)
        return fn(*a, **k)


def progress(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


# ---------------------------------------------------------------------------
# numerical helpers
# ---------------------------------------------------------------------------


class Chain:
    def __init__(self, design):
        self.design, self.orbit = design, None

    def __call__(self, w):
        self.orbit = cs.periodic_orbit(self.design, float(w), guess=self.orbit)
        return self.orbit


def numerical_pd(design, guess, h):
    from scipy.optimize import brentq

    ch = Chain(design)

    def psi(w):
        return float(np.linalg.det(ch(w).monodromy + np.eye(2)))

    a, b = guess - h, guess + h
    fa, fb = psi(a), psi(b)
    while fa * fb > 0:
        h *= 1.6
        a, b = guess - h, guess + h
        fa, fb = psi(a), psi(b)
    return brentq(psi, a, b, xtol=1e-11)


def response(design, omega=OMEGA):
    try:
        return cs.frequency_response(design, omega=omega)
    except Exception as exc:  # noqa: BLE001 - a failed branch is a result here
        return exc


def _shooting(variant):
    import casadi as ca

    from cranksynth.rod.single_mode import rhs_expression, symbols

    sym = symbols()
    tau, T = ca.SX.sym("tau"), ca.SX.sym("T")
    f = ca.substitute(rhs_expression(sym, variant), sym.t, tau)
    F = ca.integrator("mms_study_shoot", "cvodes",
                      {"x": ca.vertcat(sym.x, tau), "p": ca.vertcat(sym.p, T), "ode": T * ca.vertcat(f, 1)},
                      0.0, 1.0, {"abstol": 1e-13, "reltol": 1e-11, "max_num_steps": 500000})
    x0, d5, W, k = ca.MX.sym("x0", 2), ca.MX.sym("d", 5), ca.MX.sym("W"), ca.MX.sym("k")
    xf = F(x0=ca.vertcat(x0, 0), p=ca.vertcat(d5, W, 2 * pi * k / W))["xf"][:2]
    return ca.Function("P", [x0, d5, W, k], [xf, ca.jacobian(xf, x0), ca.jacobian(xf, W)])


def _newton_start(G, x, w0):
    """Newton on the period-3 shooting residual at fixed w0 (None if it does not converge)."""
    try:
        for _ in range(40):
            r, DG, M = G(np.array([*x, w0]))
            if np.linalg.norm(r) < 1e-11:
                return x, M
            x = x - np.linalg.solve(DG[:, :2], r)
    except (RuntimeError, np.linalg.LinAlgError):
        return None
    return None


def _subharmonic_start(G, design, mms_result, w0):
    """A stable period-3 orbit at w0 near the MMS upper state: (x, amplitude, MMS amplitude)."""
    lam = (2 / pi) * design.xi * w0**2 / (1 - w0**2)
    for c in mms_result.curves:
        j = np.flatnonzero(c.stable & (np.abs(c.omega - w0) < 3e-3))
        if not j.size:
            continue
        a = float(c.amplitude[j[0]])
        for beta in np.linspace(0, 2 * pi, 16, endpoint=False):
            got = _newton_start(G, np.array([a * math.cos(beta), a * w0 / 3 * math.sin(beta) + lam * w0]), w0)
            if got is None:
                continue
            x, M = got
            amp = math.hypot(x[0], (x[1] - lam * w0) * 3 / w0)
            if abs(amp - a) < 0.3 * a and np.abs(np.linalg.eigvals(M)).max() < 1:
                return x, amp, a
    return None


def _corrector(G, yp, t):
    """Pseudo-arclength corrector from the predicted point yp: (z, DG, M) or None."""
    z = yp.copy()
    for _it in range(12):
        r, DG, M = G(z)
        F = np.concatenate([r, [t @ (z - yp)]])
        if np.linalg.norm(F) < 1e-11:
            return z, DG, M
        z = z - np.linalg.solve(np.vstack([DG, t]), F)
    return None


def subharmonic_fold(design, mms_result, w0):
    """Numerical fold of the period-3 branch: Newton from the MMS upper state at w0,
    then pseudo-arclength towards higher Omega until det(M - I) changes sign."""
    P = _shooting(design.variant)

    def G(y):
        xf, J, dW = (np.asarray(a) for a in P(y[:2], design.vector(y[2])[:5], y[2], 3))
        return xf.ravel() - y[:2], np.hstack([J - np.eye(2), dW.reshape(2, 1)]), J

    start = _subharmonic_start(G, design, mms_result, w0)
    if start is None:
        return None
    y = np.array([*start[0], w0])
    _, DG, M = G(y)
    t = np.linalg.svd(DG)[2][-1]
    t *= np.sign(t[2])
    psi_old, h = np.linalg.det(M - np.eye(2)), 0.004
    for _ in range(400):
        for _a in range(10):
            got = _corrector(G, y + h * t, t)
            if got is not None:
                break
            h /= 2
        else:
            return None
        z, DG, M = got
        tn = np.linalg.svd(DG)[2][-1]
        tn = tn if tn @ t > 0 else -tn
        psi = np.linalg.det(M - np.eye(2))
        if psi * psi_old < 0:
            return {"fold": float(y[2] + (z[2] - y[2]) * psi_old / (psi_old - psi)),
                    "start_amplitude_numerics": start[1], "start_amplitude_mms": start[2]}
        y, t, psi_old = z, tn, psi
    return None


# ---------------------------------------------------------------------------
# 1. Table 6.2 recomputed
# ---------------------------------------------------------------------------


def printed_way_pd(design):
    """PD as the dissertation's Table 6.2 has them: Omega = 2 +- sqrt(xi^2 G^2 - mu2^2), G from (4.46)
    (with mu4, without mu3), i.e. without the factor 2 of Omega = 2 + 2 epsilon sigma_1 (4.37)."""
    g = design.xi * math.sqrt(4 * co.delta4(design.S) ** 2 + pi**4 * design.mu4**2)
    return [2 - math.sqrt(g * g - design.mu2**2), 2 + math.sqrt(g * g - design.mu2**2)] \
        if g > design.mu2 else []


def table_6_2(cases, variant):
    rows, branches = [], {}
    for n in cases:
        d = cs.case(n, variant=variant)
        br = response(d)
        num = [] if isinstance(br, Exception) else [p for p in br.special_points if p.kind in ("LP", "PD")]
        branches[n] = br
        m1 = quiet(mms.predicted_special_points, d)
        m2 = quiet(mms.predicted_special_points, d, order=2)
        pw = printed_way_pd(d)
        pub = TABLE_6_2.get(n, {}).get("analytical", {})
        for kind in ("LP", "PD"):
            a = sorted(p.omega for p in num if p.kind == kind)
            b = [p for p in m1 if p.kind == kind]
            b2 = [p for p in m2 if p.kind == kind]
            bs = sorted(b, key=lambda p: p.omega)
            b2s = sorted(b2, key=lambda p: p.omega)
            for i in range(max(len(a), len(bs))):
                w_num = a[i] if i < len(a) else None
                p1 = bs[i] if i < len(bs) else None
                p2 = b2s[i] if i < len(b2s) else None
                printed = [pub.get(f"{kind}1"), pub.get(f"{kind}2")]
                printed = sorted(x for x in printed if isinstance(x, float))
                rows.append({
                    "case": n, "kind": kind, "numerics": w_num,
                    "mms": None if p1 is None else p1.omega,
                    "mms_error": None if (p1 is None or w_num is None) else p1.omega - w_num,
                    "estimate": None if (p1 is None or kind != "PD") else p1.precision,
                    "mms2": None if (p2 is None or kind != "PD") else p2.omega,
                    "mms2_error": None if (p2 is None or w_num is None or kind != "PD") else p2.omega - w_num,
                    "printed_analytical": printed[i] if i < len(printed) else None,
                    "printed_way": (pw[i] if kind == "PD" and i < len(pw) else None),
                })
    return rows, branches


# ---------------------------------------------------------------------------
# 2. Figures 6.2 / 6.3
# ---------------------------------------------------------------------------


def figure_case(n, br, variant, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = cs.case(n, variant=variant)
    curves = quiet(mms.frequency_response, d, OMEGA)
    fig, ax = plt.subplots(1, 2, figsize=(13, 4.8))
    idx = np.arange(0, len(br), max(1, len(br) // 400))
    H = np.array([br.orbit(i).harmonics(3)[0] for i in idx])
    for s, ls in ((True, "-"), (False, "--")):
        m = np.where(br.stable == s, br.amplitude, np.nan)
        ax[0].plot(br.omega, m, "k" + ls, lw=1.2, label=f"numerics max|v| ({'stable' if s else 'unstable'})")
    pd_branches = []
    for sp in br.points("PD")[:1]:
        try:
            b2 = period_doubled_branch(sp, omega=(max(0.3, 0.6 * sp.omega), 3.0))
            pd_branches.append(b2)
        except Exception:  # noqa: BLE001
            pass
    for b2 in pd_branches:
        j = np.arange(0, len(b2), max(1, len(b2) // 300))
        h2 = np.array([b2.orbit(i).harmonics(1)[0][1] for i in j])
        ax[0].plot(b2.omega, b2.amplitude, color="0.6", lw=1, label="numerics period-2 max|v|")
        ax[1].plot(b2.omega[j], h2, ".", color="tab:purple", ms=2,
                   label="numerics period-2, Omega/2 harmonic")
    colors = {1.0: "tab:blue", 2.0: "tab:orange", 3.0: "tab:green", 0.5: "tab:purple", 1 / 3: "tab:brown"}
    for c in curves:
        col = colors.get(c.harmonic, "r")
        for s, ls in ((True, "-"), (False, ":")):
            y = np.where(c.stable == s, c.amplitude, np.nan)
            for a in ax:
                a.plot(c.omega, y, ls, color=col, lw=1.6 if c.harmonic == 1 else 1.2)
    ws = np.linspace(OMEGA[0], 0.75, 300)
    ch = Chain(d)
    Hs = np.array([ch(x).harmonics(3)[0] for x in ws])
    for k, col in ((1, "k"), (2, "0.4"), (3, "0.7")):
        ax[1].semilogy(ws, Hs[:, k], "-", color=col, lw=0.6)
    ax[1].semilogy(br.omega[idx], H[:, 1], "k.", ms=2, label="numerics harmonic 1")
    ax[1].semilogy(br.omega[idx], H[:, 2], ".", color="0.4", ms=2, label="numerics harmonic 2")
    ax[1].semilogy(br.omega[idx], H[:, 3], ".", color="0.7", ms=2, label="numerics harmonic 3")
    for a in ax:
        for sp in br.special_points:
            a.axvline(sp.omega, color="k", lw=0.4, alpha=0.4)
        for p in quiet(mms.predicted_special_points, d):
            a.axvline(p.omega, color="r", lw=0.6, ls="--", alpha=0.6)
        a.set_xlabel("Omega")
        a.set_xlim(*OMEGA)
    ax[0].set_ylabel("amplitude")
    ax[0].set_ylim(0, 1.15 * np.nanmax(br.amplitude))
    ax[1].set_ylim(1e-8, 1)
    ax[0].set_title(f"case {n}: MMS curves (colour: harmonic 1 blue, 2 orange, 3 green, "
                    "1/2 purple, 1/3 brown) over numerics (black)", fontsize=8)
    ax[1].set_title("harmonic amplitudes 2|c_k| (numerics: dots; MMS: lines); red dashed: MMS LP/PD",
                    fontsize=8)
    ax[1].legend(fontsize=6, loc="lower right")
    fig.tight_layout()
    files.atomic_write(path, lambda p: fig.savefig(p, dpi=130, format="png"))
    plt.close(fig)


def harmonic_comparison(n, br, variant):
    """Numerical harmonics at a few speeds beside the MMS amplitude for that harmonic."""
    d = cs.case(n, variant=variant)
    out = []
    for w, k, fn in ((1 / 3, 3, lambda: quiet(mms.superharmonic_resonance, d, 3).amplitude_at_resonance),
                     (0.5, 2, lambda: quiet(mms.superharmonic_resonance, d, 2).peak_amplitude),
                     (0.7, 1, lambda: float(quiet(mms.linear_response, d, [0.7]).amplitude[0])),
                     (1.5, 1, lambda: float(quiet(mms.linear_response, d, [1.5]).amplitude[0])),
                     (2.8, 1, lambda: float(quiet(mms.linear_response, d, [2.8]).amplitude[0]))):
        num = cs.periodic_orbit(d, w).harmonic(k)
        out.append({"case": n, "omega": w, "harmonic": k, "numerics": num, "mms": fn()})
    return out


# ---------------------------------------------------------------------------
# 3. PD convergence
# ---------------------------------------------------------------------------


def pd_convergence(variant, quick):
    rows = []
    series = [("mu2 = 4 xi", lambda xi: 4 * xi, [0.00125, 0.0025, 0.005, 0.01, 0.02]),
              ("mu2 = 0.02", lambda xi: 0.02, [0.005, 0.0075, 0.01, 0.015, 0.02])]
    for S in ((0.5,) if quick else (0.0, 0.5, 1.0)):
        for name, mu_of, xis in series:
            for xi in xis:
                d = cs.Design(S=S, xi=xi, mu2=mu_of(xi), variant=variant)
                r = quiet(mms.parametric_resonance, d)
                if not r.tongue:
                    continue
                for k in range(2):
                    try:
                        num = numerical_pd(d, r.pd_omega_second_order[k], 0.2 * r.error_estimate[k] + 1e-4)
                    except Exception:  # noqa: BLE001
                        num = float("nan")
                    rows.append({"S": S, "series": name, "xi": xi, "mu2": d.mu2, "pd": f"PD{k + 1}",
                                 "numerics": num, "mms": r.pd_omega[k], "error": r.pd_omega[k] - num,
                                 "estimate": r.error_estimate[k], "mms2": r.pd_omega_second_order[k],
                                 "error2": r.pd_omega_second_order[k] - num})
    return rows


def figure_pd(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for a, series in zip(ax, ("mu2 = 4 xi", "mu2 = 0.02"), strict=True):
        for S, col in ((0.0, "tab:blue"), (0.5, "tab:orange"), (1.0, "tab:green")):
            for pd, mk in (("PD1", "o"), ("PD2", "s")):
                rr = [r for r in rows if r["series"] == series and r["S"] == S and r["pd"] == pd]
                if not rr:
                    continue
                x = np.array([r["xi"] for r in rr])
                a.loglog(x, np.abs([r["error"] for r in rr]), mk + "-", color=col, ms=4,
                         label=f"S={S} {pd} first order")
                a.loglog(x, np.abs([r["error2"] for r in rr]), mk + ":", color=col, ms=3, mfc="none")
                a.loglog(x, [r["estimate"] for r in rr], "x", color=col, ms=5)
        a.set_xlabel("xi")
        a.set_ylabel("|Omega_MMS - Omega_numerics|")
        a.set_title(f"{series}: first order (solid), estimate (x), second order (dotted)", fontsize=8)
    ax[0].legend(fontsize=6)
    fig.tight_layout()
    files.atomic_write(path, lambda p: fig.savefig(p, dpi=130, format="png"))
    plt.close(fig)


# ---------------------------------------------------------------------------
# 4. suppressing mass ratios
# ---------------------------------------------------------------------------


def grid_min(S_grid, f):
    A = np.array([f(s) for s in S_grid])
    mins = []
    for i in range(1, len(S_grid) - 1):
        if A[i] <= A[i - 1] and A[i] <= A[i + 1]:
            c = np.polyfit(S_grid[i - 1:i + 2], A[i - 1:i + 2], 2)
            mins.append(float(-c[1] / (2 * c[0])))
    return mins, A


def suppression(variant, quick):
    out = {}
    step = 0.002 if quick else 0.0005
    for order, w, S_hi in ((2, 0.5, 1.0), (3, 1 / 3, 2.5)):
        res = []
        for xi, mu2 in ((0.01, 0.02), (0.01, 0.002)):
            grid = np.arange(0.0, S_hi + step / 2, step)
            mins, A = grid_min(grid, lambda s, xi=xi, mu2=mu2, w=w, order=order: cs.periodic_orbit(
                cs.Design(S=s, xi=xi, mu2=mu2, variant=variant), w).harmonic(order))
            res.append({"xi": xi, "mu2": mu2, "grid_step": step, "numerical_minima": mins,
                        "S": grid.tolist(), "amplitude": A.tolist()})
        out[order] = {"formula": list(mms.suppressing_mass_ratio(order, variant=variant)),
                      "printed_formula": list(mms.suppressing_mass_ratio(order, coefficients="printed")),
                      "text": {2: "about 0.11 (4.8.3)", 3: "about 1.40 (4.6), about 1.44 (4.8.3)"}[order],
                      "grids": res}
    return out


def figure_suppression(sup, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for a, order in zip(ax, (2, 3), strict=True):
        for g in sup[order]["grids"]:
            a.semilogy(g["S"], g["amplitude"], lw=1, label=f"numerics xi={g['xi']} mu2={g['mu2']}")
        for s in sup[order]["formula"]:
            a.axvline(s, color="r", lw=1, label=f"MMS (re-derived) {s:.4f}")
        for s in sup[order]["printed_formula"]:
            a.axvline(s, color="0.5", ls="--", lw=1, label=f"printed formula {s:.4f}")
        a.set_xlabel("S")
        a.set_ylabel(f"harmonic {order} at Omega = 1/{order}")
        a.legend(fontsize=6)
    fig.tight_layout()
    files.atomic_write(path, lambda p: fig.savefig(p, dpi=130, format="png"))
    plt.close(fig)


# ---------------------------------------------------------------------------
# 5. Table 6.3 equivalent
# ---------------------------------------------------------------------------


def usefulness(d, br):
    """Is the first-order MMS set of LP/PD points the numerical one, each within 10 %?"""
    m = quiet(mms.predicted_special_points, d)
    if isinstance(br, Exception):
        return False, "numerics failed", None
    num = [p for p in br.special_points if p.kind in ("LP", "PD")]
    worst = 0.0
    for kind in ("LP", "PD"):
        a = sorted(p.omega for p in num if p.kind == kind)
        b = sorted(p.omega for p in m if p.kind == kind and OMEGA[0] <= p.omega <= OMEGA[1])
        if len(a) != len(b):
            return False, f"{kind}: {len(b)} predicted, {len(a)} computed", None
        if not a:
            continue
        scale = (a[-1] - a[0]) if kind == "PD" else max(1.0 - min(a), 1e-3)
        if kind == "PD" and len(a) == 1:
            scale = abs(a[0] - 2.0)
        rel = max(abs(x - y) for x, y in zip(a, b, strict=True)) / scale
        worst = max(worst, rel)
    return worst <= 0.1, f"worst relative error {worst:.3f}", worst


def table_6_3(variant, quick):
    xis = [0.0025, 0.005, 0.01, 0.02, 0.03, 0.05, 0.1] if quick else \
        [0.0025, 0.005, 0.0075, 0.01, 0.015, 0.02, 0.025, 0.03, 0.04, 0.05, 0.07, 0.1, 0.15, 0.2, 0.25, 0.35]
    rows, summary = [], []
    for (S, mu2), (auto_lim, mms_lim) in TABLE_6_3.items():
        useful_up_to, numerics_up_to, failed = None, None, False
        dissertation = None
        for xi in xis:
            d = cs.Design(S=S, xi=xi, mu2=mu2, variant=variant)
            det = quiet(mms.primary_resonance, d, n=40).detuning
            if S > 0 and det >= 1 and dissertation is None:
                dissertation = xi
            br = response(d)
            ok_num = not isinstance(br, Exception) and br.complete
            ok, why, worst = usefulness(d, br)
            rows.append({"S": S, "mu2": mu2, "xi": xi, "mms_useful": ok, "why": why, "worst": worst,
                         "numerics_complete": ok_num,
                         "numerics_stop": str(br) if isinstance(br, Exception) else br.stop_detail,
                         "detuning": det})
            if ok_num:
                numerics_up_to = xi
            if ok and not failed:
                useful_up_to = xi
            else:
                failed = True
        # the dissertation's criterion, exactly: Delta_5 (xi/(pi mu2))^2 = 1
        exact = None if S == 0 else pi * mu2 * math.sqrt(8 / (pi**4 * S))
        summary.append({"S": S, "mu2": mu2, "printed_auto": auto_lim, "printed_mms": mms_lim,
                        "dissertation_criterion": exact, "mms_useful_up_to": useful_up_to,
                        "numerics_complete_up_to": numerics_up_to,
                        "first_grid_xi_detuning_ge_1": dissertation})
    return rows, summary, xis


def figure_table_6_3(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for (S, mu2), _ in TABLE_6_3.items():
        rr = [r for r in rows if r["S"] == S and r["mu2"] == mu2 and r["worst"] is not None]
        if rr:
            ax.loglog([r["xi"] for r in rr], [max(r["worst"], 1e-6) for r in rr], "o-", ms=3,
                      label=f"S={S}, mu2={mu2}")
    ax.axhline(0.1, color="k", lw=0.8, ls="--")
    ax.set_xlabel("xi")
    ax.set_ylabel("worst relative LP/PD error of first-order MMS")
    ax.legend(fontsize=7)
    fig.tight_layout()
    files.atomic_write(path, lambda p: fig.savefig(p, dpi=130, format="png"))
    plt.close(fig)


# ---------------------------------------------------------------------------
# 6. subharmonic and 1/3 superharmonic details
# ---------------------------------------------------------------------------


def subharmonic(variant):
    out = []
    for S, xi, mu2 in ((0.5, 0.01, 0.001), (0.5, 0.01, 0.005), (0.5, 0.01, 0.01), (1.0, 0.01, 0.002),
                       (0.5, 0.02, 0.004), (0.5, 0.01, 0.02)):
        d = cs.Design(S=S, xi=xi, mu2=mu2, variant=variant)
        r = quiet(mms.subharmonic_resonance, d)
        rp = quiet(mms.subharmonic_resonance, d, coefficients="printed")
        fold = r.fold_omega[0] if r.fold_omega else None
        num = subharmonic_fold(d, r, (fold - 0.03) if fold else 3.0) if fold else None
        a_fold = r.special_points[0].amplitude if r.special_points else None
        out.append({"S": S, "xi": xi, "mu2": mu2, "mms_fold": fold, "mms_fold_amplitude": a_fold,
                    "printed_fold": rp.fold_omega[0] if rp.fold_omega else None,
                    "numerics": num})
    return out


def third_details(variant):
    rows = []
    for S, mu3, mu4 in ((0.0, 0, 0), (0.5, 0, 0), (1.0, 0, 0), (1.3, 0, 0), (0.5, 0, 0.4), (0.5, 0.08, 0)):
        d = cs.Design(S=S, xi=0.002, mu2=0.002, mu3=mu3, mu4=mu4, variant=variant)
        r = mms.superharmonic_resonance(d, 3)
        rp = mms.superharmonic_resonance(d, 3, coefficients="printed")
        rows.append({"S": S, "mu3": mu3, "mu4": mu4, "numerics": cs.periodic_orbit(d, 1 / 3).harmonic(3),
                     "mms": r.amplitude_at_resonance, "printed": rp.amplitude_at_resonance,
                     "F3": [r.forcing.real, r.forcing.imag], "f8_printed": co.printed_f8_1(S)})
    shifts = []
    for S in (0.0, 0.5, 1.0):
        d = cs.Design(S=S, xi=0.05, mu2=0.0005, variant=variant)
        r = mms.superharmonic_resonance(d, 3)
        ch = Chain(d)
        c = r.peak_omega
        w = np.linspace(c - 1.5e-4, c + 1.5e-4, 121)
        h = np.array([ch(x).harmonic(3) for x in w])
        shifts.append({"S": S, "xi": 0.05, "mu2": 0.0005, "numerics": float(w[int(np.argmax(h))] - 1 / 3),
                       "mms": r.peak_omega - 1 / 3,
                       "printed_f7_1": -co.printed_f7_1(S) * 0.05**2 / 6})
    return rows, shifts


# ---------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------


def fmt(x, f=".6f"):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, f)


def report(data) -> str:
    L = []
    w = L.append
    w("# The multiple-scales analysis (chapter 4) beside the numerics\n")
    w(f"Generated by `python studies/mms_vs_numerics.py` ({data['wall_time']:.0f} s, variant "
      f"`{data['variant']}`{', --quick' if data['quick'] else ''}).  MMS = `cranksynth.rod.mms` "
      "(re-derived coefficients where the printed ones are wrong, docs/mms.md); numerics = "
      "`cs.frequency_response` / `cs.periodic_orbit` (LP/PD to 1e-10).\n")
    # 3
    w("## PD1/PD2 as xi -> 0\n")
    w("Error of the first-order (chapter 4) PDs, the estimated O(epsilon^2) term "
      "(`ParametricResonance.error_estimate`), and the error of the second-order PDs.\n")
    w("| S | series | xi | mu2 | PD | numerics | MMS (4.46) | error | estimate | error/estimate "
      "| MMS 2nd order | error |")
    w("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in data["pd_convergence"]:
        w(f"| {r['S']} | {r['series']} | {r['xi']} | {r['mu2']:.4g} | {r['pd']} | "
          f"{fmt(r['numerics'], '.7f')} | {fmt(r['mms'])} | {fmt(r['error'], '+.2e')} | "
          f"{fmt(r['estimate'], '.2e')} | "
          f"{fmt(abs(r['error']) / r['estimate'], '.3f')} | {fmt(r['mms2'])} | {fmt(r['error2'], '+.2e')} |")
    w("")
    # 4
    w("## Suppressing mass ratios\n")
    w("| order | MMS formula (re-derived) | printed formula | text | numerical grid minima "
      "(xi, mu2: S*) |")
    w("|---|---|---|---|---|")
    for order, s in data["suppression"].items():
        grids = "; ".join(f"({g['xi']}, {g['mu2']}): " + ", ".join(f"{m:.5f}" for m in g["numerical_minima"])
                          for g in s["grids"])
        w(f"| {order} | {', '.join(f'{x:.5f}' for x in s['formula'])} | "
          f"{', '.join(f'{x:.5f}' for x in s['printed_formula'])} | {s['text']} | {grids} |")
    w("")
    # 6
    w("## The 1/3 superharmonic: 3rd harmonic at Omega = 1/3 (xi = mu2 = 0.002)\n")
    w("| S | mu3 | mu4 | numerics | MMS (re-derived F3, f7) | MMS (printed f8_1, f7_1) |")
    w("|---|---|---|---|---|---|")
    for r in data["third"]["amplitudes"]:
        w(f"| {r['S']} | {r['mu3']} | {r['mu4']} | {r['numerics']:.4e} | {r['mms']:.4e} | "
          f"{r['printed']:.4e} |")
    w("\nPeak shift of the 3rd harmonic from Omega = 1/3 (xi = 0.05, mu2 = 0.0005; grid 2.5e-6):\n")
    w("| S | numerics | MMS (re-derived f7) | printed f7_1 (E.2) |")
    w("|---|---|---|---|")
    for r in data["third"]["shifts"]:
        w(f"| {r['S']} | {r['numerics']:+.3e} | {r['mms']:+.3e} | {r['printed_f7_1']:+.3e} |")
    w("\n## Subharmonic Omega ~ 3: existence boundary (fold of the period-3 branch)\n")
    w("Numerics: Newton on the period-3 shooting map from the MMS upper state 0.03 below the MMS fold, "
      "then pseudo-arclength to det(M - I) = 0; '-': no period-3 orbit found from the MMS guess.\n")
    w("| S | xi | mu2 | numerics | MMS (re-derived) | MMS amplitude at the fold "
      "| MMS (printed (4.122), (E.3)) |")
    w("|---|---|---|---|---|---|---|")
    for r in data["subharmonic"]:
        num = r["numerics"]["fold"] if r["numerics"] else None
        w(f"| {r['S']} | {r['xi']} | {r['mu2']} | {fmt(num, '.5f')} | {fmt(r['mms_fold'], '.5f')} | "
          f"{fmt(r['mms_fold_amplitude'], '.4f')} | {fmt(r['printed_fold'], '.5f')} |")
    # 1
    w("\n## Table 6.2 recomputed\n")
    w("`printed way`: the PD column recomputed as "
      "Omega = 2 +- sqrt(xi^2 (4 Delta_4^2 + pi^4 mu4^2) - mu2^2), i.e. (4.46) without the factor 2 "
      "of Omega = 2 + 2 epsilon sigma (4.37): it reproduces the printed Analytical PDs of the mu4 = 0 "
      "cases; those of cases 19-23 (mu4 = 0.4) correspond to mu4 = 0.080-0.084. "
      "Numerics: `cs.frequency_response` on 0.3-3.\n")
    w("| case | kind | numerics | MMS (ch. 4) | error | est. | MMS 2nd order | error | printed Analytical "
      "| printed way |")
    w("|---|---|---|---|---|---|---|---|---|---|")
    for r in data["table_6_2"]:
        w(f"| {r['case']} | {r['kind']} | {fmt(r['numerics'])} | {fmt(r['mms'])} | "
          f"{fmt(r['mms_error'], '+.4f')} | {fmt(r['estimate'], '.4f')} | {fmt(r['mms2'])} | "
          f"{fmt(r['mms2_error'], '+.4f')} | "
          f"{fmt(r['printed_analytical'], '.4f')} | {fmt(r['printed_way'], '.4f')} |")
    w("\nHarmonic amplitudes at fixed speeds (cases of the figures):\n")
    w("| case | Omega | harmonic | numerics | MMS |")
    w("|---|---|---|---|---|")
    for r in data["harmonics"]:
        w(f"| {r['case']} | {r['omega']:.4f} | {r['harmonic']} | {r['numerics']:.4e} | {r['mms']:.4e} |")
    # 5
    w("\n## Where MMS stops being useful (Table 6.3 equivalent)\n")
    w("MMS *useful* at xi: the first-order predicted LP and PD points in 0.3 <= Omega <= 3 are as many "
      "as the numerical ones, each within 10 % (PD: of the numerical nose width; LP: of 1 - Omega_LP); "
      "the limit is the last grid xi before the first failure.  Dissertation criterion: peak detuning "
      "Delta_5 a_p^2 = 1, i.e. xi = pi mu2 sqrt(8/(pi^4 S)).\n")
    w("| S | mu2 | printed AUTO | printed MMS | dissertation criterion (exact) | MMS useful up to "
      "| our numerics complete up to (grid) |")
    w("|---|---|---|---|---|---|---|")
    for r in data["table_6_3"]["summary"]:
        w(f"| {r['S']} | {r['mu2']} | {fmt(r['printed_auto'], '.3f')} | "
          f"{fmt(r['printed_mms'], '.3f') if r['printed_mms'] else 'no limit'} | "
          f"{fmt(r['dissertation_criterion'], '.4f') if r['dissertation_criterion'] else 'no limit'} | "
          f"{fmt(r['mms_useful_up_to'], 'g')} | {fmt(r['numerics_complete_up_to'], 'g')} |")
    w("\n| S | mu2 | xi | MMS useful | why | numerics |")
    w("|---|---|---|---|---|---|")
    for r in data["table_6_3"]["rows"]:
        w(f"| {r['S']} | {r['mu2']} | {r['xi']} | {'yes' if r['mms_useful'] else 'no'} | {r['why']} | "
          f"{r['numerics_stop']} |")
    return "\n".join(L) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "studies" / "out" / "mms_vs_numerics"))
    ap.add_argument("--quick", action="store_true", help="fewer cases, coarser grids")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--variant", default="printed", choices=("printed", "consistent"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    t0 = time.time()
    data = {"variant": args.variant, "quick": args.quick}
    cases = [1, 2, 4, 5, 6, 7, 8, 25] if args.quick else sorted(cs.TABLE_6_1)
    progress("Table 6.2 cases")
    data["table_6_2"], branches = table_6_2(cases, args.variant)
    progress("harmonics")
    data["harmonics"] = sum((harmonic_comparison(n, branches[n], args.variant) for n in (5, 6)), [])
    progress("PD convergence")
    data["pd_convergence"] = pd_convergence(args.variant, args.quick)
    progress("suppressing mass ratios")
    data["suppression"] = suppression(args.variant, args.quick)
    progress("1/3 superharmonic")
    amps, shifts = third_details(args.variant)
    data["third"] = {"amplitudes": amps, "shifts": shifts}
    progress("subharmonic")
    data["subharmonic"] = subharmonic(args.variant)
    progress("Table 6.3")
    rows, summary, xis = table_6_3(args.variant, args.quick)
    data["table_6_3"] = {"rows": rows, "summary": summary, "xi_grid": xis}
    if not args.no_figures:
        progress("figures")
        for n, name in ((5, "fig_6_2_case5.png"), (6, "fig_6_3_case6.png")):
            if not isinstance(branches.get(n), Exception) and n in branches:
                figure_case(n, branches[n], args.variant, out / name)
        figure_pd(data["pd_convergence"], out / "fig_pd_convergence.png")
        figure_suppression(data["suppression"], out / "fig_suppressing_S.png")
        figure_table_6_3(rows, out / "fig_table_6_3.png")
    data["wall_time"] = time.time() - t0
    data["numerics_branches"] = {
        str(n): (str(b) if isinstance(b, Exception) else [sp.as_dict() for sp in b.special_points])
        for n, b in branches.items()}
    files.atomic_write(out / "data.json", lambda p: Path(p).write_text(files.dumps(data)))
    files.atomic_write(out / "mms_vs_numerics.md", lambda p: Path(p).write_text(report(data)))
    progress(f"done in {data['wall_time']:.0f} s -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
