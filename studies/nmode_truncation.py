"""What the N-mode Galerkin model says about the single-mode truncation of eq. (4.21).

Uses :mod:`cranksynth.rod.galerkin` directly (CasADi right-hand side,
scipy DOP853 shooting with the variational equations, Newton on
x(T) - x(0)), not the package's 2-state core, so that it runs for any N.
Four computations (docs/model.md section 7.6 quotes them):

1. **convergence in N**: mid-span amplitude max|v(1/2, t)| and peak curvature
   max|v_xx(x, t)| of the period-1 orbit for N = 1..6, cases 5 and 8, several speeds;
2. **the second mode near Omega = 2**: its 2nd harmonic (2 Omega = 4 = omega_2) along
   Omega 1.6..2.4 for cases 1, 4 and 5 (N = 4), against the estimate of
   :func:`mode2_estimate` (docs/model.md section 7.6);
3. **period doublings** PD1, PD2 of cases 4, 5 and 8 for N = 1, 2, 4 (Brent on det(M + I)
   with the orbit continued in Omega);
4. **beyond Omega = 2.3**: the leading Floquet multiplier and the second mode's response
   for case 5, Omega 2.3..5.0, N = 3 against N = 1 (the second mode's primary
   resonance at Omega = 4, the combination omega_1 + omega_2 = 5);
5. **the combination resonance**: where a complex pair of multipliers leaves the unit
   circle (Neimark-Sacker) near Omega = omega_1 + omega_2 = 5, cases 4 and 5, N = 2, 3
   (Brent on max|multiplier| - 1); the single-mode model has no such point.

Usage::

    python studies/nmode_truncation.py [--out DIR] [--quick]

Writes ``summary.md`` and ``data.json`` into ``--out`` (default
studies/out/nmode_truncation).  About 5-10 minutes on the shared 2-core machine
(``--quick``: a subset, about a minute).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cranksynth as cs  # noqa: E402
from cranksynth import files  # noqa: E402
from cranksynth.rod import galerkin as gal  # noqa: E402

PI = math.pi
X_GRID = np.linspace(0.0, 1.0, 201)


@cache
def functions(N: int):
    t, x, pv = ca.SX.sym("t"), ca.SX.sym("x", 2 * N), ca.SX.sym("p", 6)
    p = {k: pv[i] for i, k in enumerate(gal.PARAMETERS)}
    f = gal.rhs(t, x, p, N)
    return (ca.Function("f", [t, x, pv], [f]),
            ca.Function("fj", [t, x, pv], [f, ca.jacobian(f, x)]))


def pvec(d, om):
    return [d.S, d.xi, d.mu2, d.mu3, d.mu4, float(om)]


def linear_state(N, d, om):
    n = np.arange(1, N + 1)
    Q = 2.0 / (n * PI) * d.xi * om**2 / (n**4 - om**2 + 2j * d.mu2 * n**4 * om)
    return np.r_[Q.imag, om * Q.real]


def extend(x, N, d, om):
    """An (N-1)-mode state padded with the N-th mode's linear response."""
    lin = linear_state(N, d, om)
    return np.r_[x[:N - 1], lin[N - 1], x[N - 1:], lin[2 * N - 1]]


def orbit(N, d, om, x0=None, tol=1e-10, max_iter=25):
    """Period-1 orbit by shooting; returns (x0, monodromy) or raises RuntimeError."""
    _, fj = functions(N)
    pv, n2, T = pvec(d, om), 2 * N, 2 * PI / om

    def var(t, y):
        xd, A = fj(t, y[:n2], pv)
        return np.r_[np.asarray(xd).ravel(), (np.asarray(A) @ y[n2:].reshape(n2, n2)).ravel()]

    x = linear_state(N, d, om) if x0 is None else np.asarray(x0, float)
    hist = []
    for _ in range(max_iter):
        sol = solve_ivp(var, (0, T), np.r_[x, np.eye(n2).ravel()], method="DOP853", rtol=1e-11, atol=1e-15)
        if sol.status != 0:
            break
        G, M = sol.y[:n2, -1] - x, sol.y[n2:, -1].reshape(n2, n2)
        hist.append(float(np.max(np.abs(G))))
        if hist[-1] <= tol * np.max(np.abs(x)):
            return x, M
        if len(hist) > 3 and hist[-1] > hist[-4]:
            break
        x = x - np.linalg.solve(M - np.eye(n2), G)
    raise RuntimeError(f"shooting failed at Omega={om}, N={N}: {hist[-4:]}")


def samples(N, d, om, x0, k=256):
    f, _ = functions(N)
    pv, T = pvec(d, om), 2 * PI / om
    tt = np.arange(k) * T / k
    sol = solve_ivp(lambda t, y: np.asarray(f(t, y, pv)).ravel(), (0, T), x0, method="DOP853",
                    rtol=1e-12, atol=1e-15, t_eval=tt)
    return tt, sol.y[:N]


def measures(N, d, om, x0):
    """Mid-span amplitude, peak curvature, modal harmonics (k = 1, 2) of an orbit."""
    _, Q = samples(N, d, om, x0)
    vm = gal.midspan_weights(N) @ Q
    curv = gal.shape_matrix(X_GRID, N, derivative=2) @ Q
    c = np.fft.rfft(Q, axis=1)[:, :3] / Q.shape[1]
    return {"amplitude": float(np.abs(vm).max()), "curvature": float(np.abs(curv).max()),
            "h1": (2 * np.abs(c[:, 1])).tolist(), "h2": (2 * np.abs(c[:, 2])).tolist()}


def leading(M):
    ev = np.linalg.eigvals(M)
    i = int(np.argmax(np.abs(ev)))
    return ev[i]


# ---------------------------------------------------------------------------


def convergence(cases_speeds, N_max=6):
    rows = []
    for n_case, om in cases_speeds:
        d = cs.case(n_case, variant="galerkin")
        x, per_N = None, []
        for N in range(1, N_max + 1):
            x, M = orbit(N, d, om, None if x is None else extend(x, N, d, om))
            m = measures(N, d, om, x)
            m["leading_multiplier_abs"] = float(abs(leading(M)))
            per_N.append(m)
        rows.append({"case": n_case, "omega": om, "by_N": per_N})
        print(f"convergence case {n_case} Omega {om}: amplitude N=1 {per_N[0]['amplitude']:.6g}, "
              f"N={N_max} {per_N[-1]['amplitude']:.6g}; curvature {per_N[0]['curvature']:.6g} -> "
              f"{per_N[-1]['curvature']:.6g}", flush=True)
    return rows


def mode2_estimate(d, om: float) -> float:
    """Amplitude of the second mode's 2nd harmonic from the O(xi) parametric terms.

    To first order the rod's modes respond linearly, q_n = Im(Q_n e^{i theta}),
    Q_n = (2/(n pi)) xi Omega^2 / (n^4 - Omega^2 + 2 i mu2 n^4 Omega), and the
    terms of order xi q that multiply cos(theta) (the crank-pin acceleration in
    the axial force, through K1, and the slider's rigid-body inertia S Z'') force
    mode 2 at 2 Omega with xi Omega^2 cos(theta) (k_1 q_1 + k_2 q_2),
    k_1 = -K1[1, 0] = 40/9 (the first mode's axial-force profile acting on the
    second), k_2 = 4 pi^2 S - K1[1, 1] = (2 S + 1) 2 pi^2 (the second mode's own
    parametric term, n^2 times the (S + 1/2) pi^2 of eq. 4.21).  The product
    with cos(theta) has the 2 Omega part (1/2) Im((k_1 Q_1 + k_2 Q_2) e^{2 i theta}).
    """
    K1 = gal.coefficients(2).K1
    n = np.array([1.0, 2.0])
    Q = 2.0 / (n * PI) * d.xi * om**2 / (n**4 - om**2 + 2j * d.mu2 * n**4 * om)
    k = np.array([-K1[1, 0], 4 * PI**2 * d.S - K1[1, 1]])
    force = 0.5 * d.xi * om**2 * np.dot(k, Q)
    return float(abs(force / (16 - 4 * om**2 + 2j * d.mu2 * 16 * 2 * om)))


def second_mode_near_2(cases, speeds, N=4):
    out = []
    for n_case in cases:
        d = cs.case(n_case, variant="galerkin")
        x = None
        rows = []
        for om in speeds:
            x, M = orbit(N, d, om, x)
            m = measures(N, d, om, x)
            est = mode2_estimate(d, om)
            x1n, M1 = orbit(1, d, om)
            m1 = measures(1, d, om, x1n)
            rows.append({"omega": om, "q2_h2": m["h2"][1], "estimate": est, "q1_h1": m["h1"][0],
                         "curvature": m["curvature"], "curvature_N1": m1["curvature"],
                         "amplitude": m["amplitude"], "amplitude_N1": m1["amplitude"],
                         "leading_abs": float(abs(leading(M))), "leading_abs_N1": float(abs(leading(M1)))})
        out.append({"case": n_case, "xi": d.xi, "rows": rows})
        r2 = min(rows, key=lambda r: abs(r["omega"] - 2.0))
        print(f"mode 2 near Omega=2, case {n_case}: q2 2nd harmonic {r2['q2_h2']:.4g} "
              f"(estimate {r2['estimate']:.4g}), curvature N={N} / N=1 = "
              f"{r2['curvature'] / r2['curvature_N1']:.4f}", flush=True)
    return out


def pd_points(n_case, N, brackets):
    d = cs.case(n_case, variant="galerkin")
    out = []
    for lo, hi in brackets:
        state = {"x": None}

        def psi(om, state=state):
            x0 = state["x"]
            if x0 is not None and len(x0) != 2 * N:
                x0 = None
            x, M = orbit(N, d, om, x0)
            state["x"] = x
            return float(np.linalg.det(M + np.eye(2 * N)))

        # walk from the stable side so the warm start follows the branch
        a, fa = lo, psi(lo)
        b, fb = hi, psi(hi)
        if fa * fb > 0:
            out.append(None)
            continue
        state["x"] = None
        om = brentq(psi, a, b, xtol=1e-9)
        out.append(om)
    return out


def beyond(n_case, speeds, N=3):
    d = cs.case(n_case, variant="galerkin")
    rows = []
    x = x1 = None
    for om in speeds:
        try:
            x, M = orbit(N, d, om, x)
            x1, M1 = orbit(1, d, om, x1)
        except RuntimeError as exc:
            rows.append({"omega": om, "error": str(exc)})
            x = x1 = None
            continue
        m, m1 = measures(N, d, om, x), measures(1, d, om, x1)
        rows.append({"omega": om, "leading": [leading(M).real, leading(M).imag],
                     "leading_N1": [leading(M1).real, leading(M1).imag],
                     "q2_h1": m["h1"][1], "q1_h1": m["h1"][0], "curvature": m["curvature"],
                     "curvature_N1": m1["curvature"], "amplitude": m["amplitude"],
                     "amplitude_N1": m1["amplitude"]})
    return rows


def ns_points(n_case, N, brackets):
    """Omega where the largest multiplier modulus crosses 1 (a complex pair: Neimark-Sacker)."""
    d = cs.case(n_case, variant="galerkin")
    state = {"x": None}

    def g(om):
        x, M = orbit(N, d, om, state["x"])
        state["x"] = x
        return float(np.max(np.abs(np.linalg.eigvals(M)))) - 1.0

    out = []
    for lo, hi in brackets:
        state["x"] = None
        ga, gb = g(lo), g(hi)
        if ga * gb > 0:
            out.append(None)
            continue
        om = brentq(g, lo, hi, xtol=1e-9)
        x, M = orbit(N, d, om, state["x"])
        lam = np.linalg.eigvals(M)
        lam = lam[np.argmax(np.abs(lam))]
        out.append({"omega": om, "multiplier": [lam.real, lam.imag],
                    "angle_deg": float(np.degrees(abs(np.angle(lam))))})
    return out


def summary(data) -> str:
    L = ["# The single-mode truncation seen from the N-mode Galerkin model", "",
         "Generated by `studies/nmode_truncation.py` (variant galerkin, Table 6.1 cases).", ""]
    L += ["## 1. Convergence in N (period-1 orbit)", "",
          "| case | Omega | N | max abs v(1/2) | rel. to N=6 | max abs v_xx | rel. to N=6 "
          "| leading abs multiplier |",
          "|---|---|---|---|---|---|---|---|"]
    for r in data["convergence"]:
        ref = r["by_N"][-1]
        for N, m in enumerate(r["by_N"], 1):
            da = (m["amplitude"] - ref["amplitude"]) / ref["amplitude"]
            dc = (m["curvature"] - ref["curvature"]) / ref["curvature"]
            L.append(f"| {r['case']} | {r['omega']} | {N} | {m['amplitude']:.7f} | {da:+.2e} | "
                     f"{m['curvature']:.6f} | {dc:+.2e} | "
                     f"{m['leading_multiplier_abs']:.6f} |")
    L += ["", "## 2. The second mode's 2nd harmonic near Omega = 2 (N = 4)", "",
          "| case | xi | Omega | q2 2nd harmonic | estimate | q1 fundamental | curvature N=4 / N=1 | "
          "amplitude N=4 / N=1 | leading abs mult. N=4 (N=1) |", "|---|---|---|---|---|---|---|---|---|"]
    for c in data["mode2_near_2"]:
        for r in c["rows"]:
            L.append(f"| {c['case']} | {c['xi']} | {r['omega']} | {r['q2_h2']:.4e} | {r['estimate']:.4e} | "
                     f"{r['q1_h1']:.4e} | {r['curvature'] / r['curvature_N1']:.4f} | "
                     f"{r['amplitude'] / r['amplitude_N1']:.6f} | {r['leading_abs']:.4f} "
                     f"({r['leading_abs_N1']:.4f}) |")
    L += ["", "## 3. Period doublings against N", "", "| case | N | PD1 | PD2 |", "|---|---|---|---|"]
    for r in data["pd"]:
        cells = ["-" if v is None else f"{v:.7f}" for v in r["pd"]]
        L.append(f"| {r['case']} | {r['N']} | " + " | ".join(cells) + " |")
    L += ["", "## 4. Beyond Omega = 2.3: case 5, N = 3 against N = 1", "",
          "| Omega | leading multiplier N=3 | N=1 | q2 fundamental | q1 fundamental | curvature N=3 / N=1 |",
          "|---|---|---|---|---|---|"]
    for r in data["beyond"]:
        if "error" in r:
            L.append(f"| {r['omega']} | {r['error']} | | | | |")
            continue
        lm, l1 = complex(*r["leading"]), complex(*r["leading_N1"])
        L.append(f"| {r['omega']:.2f} | {lm.real:+.4f}{lm.imag:+.4f}i (abs {abs(lm):.4f}) | "
                 f"{l1.real:+.4f}{l1.imag:+.4f}i (abs {abs(l1):.4f}) | {r['q2_h1']:.4e} | {r['q1_h1']:.4e} | "
                 f"{r['curvature'] / r['curvature_N1']:.3f} |")
    L += ["", "## 5. Neimark-Sacker points (a complex pair through the unit circle)", "",
          "| case | N | onset Omega | multiplier | end Omega | multiplier |", "|---|---|---|---|---|---|"]
    for r in data["ns"]:
        cells = []
        for p in r["ns"]:
            if p is None:
                cells += ["-", ""]
            else:
                lam = complex(*p["multiplier"])
                cells += [f"{p['omega']:.6f}", f"{lam.real:+.4f}{lam.imag:+.4f}i ({p['angle_deg']:.1f} deg)"]
        L.append(f"| {r['case']} | {r['N']} | " + " | ".join(cells) + " |")
    return "\n".join(L) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "studies" / "out" / "nmode_truncation"))
    ap.add_argument("--quick", action="store_true", help="a subset (about a minute)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    q = args.quick
    data = {}
    data["convergence"] = convergence([(5, 1.2), (8, 0.5)] if q else
                                      [(5, 0.5), (5, 1.2), (5, 1.8), (5, 2.5), (8, 0.5), (8, 1.2)])
    near = [1.6, 1.8, 2.0, 2.2, 2.4] if q else [1.6, 1.7, 1.8, 1.9, 2.0, 2.1, 2.2, 2.3, 2.4]
    data["mode2_near_2"] = second_mode_near_2([5] if q else [1, 4, 5], near)
    data["pd"] = []
    for n_case, br in ((5, [(1.7, 1.9), (2.1, 2.35)]), (4, [(1.8, 1.97), (2.05, 2.2)]),
                       (8, [(1.2, 1.45), None])):
        if q and n_case != 5:
            continue
        for N in ((1, 2) if q else (1, 2, 4)):
            pts = pd_points(n_case, N, [b for b in br if b is not None])
            data["pd"].append({"case": n_case, "N": N, "pd": pts})
            print(f"PD case {n_case} N={N}: {pts}", flush=True)
    speeds = np.round(np.arange(2.3, 5.0001, 0.1 if q else 0.05), 4).tolist()
    data["beyond"] = beyond(5, speeds)
    data["ns"] = []
    for n_case, br in ((5, [(4.3, 4.8), (5.0, 5.6)]), (4, [(4.4, 4.9), (5.2, 5.9)])):
        if q and n_case != 5:
            continue
        for N in ((2,) if q else (1, 2, 3)):
            data["ns"].append({"case": n_case, "N": N, "ns": ns_points(n_case, N, br)})
            print(f"NS case {n_case} N={N}: {data['ns'][-1]['ns']}", flush=True)
    data["seconds"] = time.perf_counter() - t0
    out = Path(args.out)
    files.write_text(out / "summary.md", summary(data))
    files.write_json(out / "data.json", data)
    print(f"wrote {out}/summary.md, data.json in {data['seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
