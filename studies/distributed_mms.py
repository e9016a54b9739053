"""Chapter 3's nonlinear and xi^2 results against continuation of the distributed rod.

Prints the numbers of docs/distributed.md section 5.4:

  shift    the xi^2 coefficient of the free frequency (f11 at Omega = 1/3, f12 at Omega = 3)
           from Floquet multipliers (cranksynth.rod.mms.distributed.shift_coefficient), for the
           rod at two eta and degree 8/10, the galerkin single- and 4-mode rods and the two
           single-mode ODE forms, against the printed (A.30)/(A.33) and chapter 4's
           re-derived lumped coefficients;
  pd       Delta_2 and the mu4 a^3 damping from the slopes d(a^2)/dOmega of the period-2
           branches at PD1 and PD2 (Delta_eff = 1/(2 slope));
  primary  the folds and the peak of the primary resonance against (3.104).

Run: PYTHONPATH=. python studies/distributed_mms.py [shift|pd|primary|all]
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

import cranksynth as cs
from cranksynth.rod.mms import coefficients as co
from cranksynth.rod.mms import distributed as md

S = 0.5


def rod(eta: float = 0.005, degree: int = 8, **kw):
    values = dict(S=S, xi=0.01, mu2=0.02, mu3=0.0, mu4=0.0, eta=eta, alpha2=3.1, alpha3=1.0)
    values.update(kw)
    return cs.models.distributed_rod(1, degree=degree).at(**values)


def shift() -> None:
    models = [
        ("rod eta=0.005, degree 8", lambda: rod()),
        ("rod eta=0.005, degree 10", lambda: rod(degree=10)),
        ("rod eta=0.0025, degree 8", lambda: rod(0.0025)),
        ("galerkin N=1", lambda: cs.Design(S=S, xi=0.01, mu2=0.02, variant="galerkin")),
        ("galerkin N=4", lambda: cs.Design(S=S, xi=0.01, mu2=0.02, variant="galerkin", modes=4)),
        ("single-mode printed", lambda: cs.Design(S=S, xi=0.01, mu2=0.02, variant="printed")),
        ("single-mode consistent", lambda: cs.Design(S=S, xi=0.01, mu2=0.02, variant="consistent")),
    ]
    for omega, xis, printed, lumped in (
            (1 / 3, ((0.01, 0.02), (0.02, 0.04)), md.f11(S), co.third_f7(S).real),
            (3.0, ((0.005, 0.01), (0.0025, 0.005)), md.f12(S), co.sub_f7(S).real)):
        print(f"Omega = {omega:.6f}: printed {printed:.5f}; chapter 4 re-derived Re f7 (printed / consistent "
              f"ODE) {lumped:.5f} / "
              f"{(co.third_f7 if omega < 1 else co.sub_f7)(S, variant='consistent').real:.5f}")
        for name, make in models:
            t = time.perf_counter()
            rs = [md.shift_coefficient(make(), omega, x) for x in xis]
            est = "; ".join(f"xi {r.xi}: {r.estimates[0]:.5f} {r.estimates[1]:.5f} -> {r.value:.5f}"
                            for r in rs)
            print(f"  {name}: {est}  (omega_0 {rs[0].frequency:.7f}, {time.perf_counter() - t:.1f} s)")


def pd_slopes(design, window: float = 0.03):
    iv = cs.instability_width(design, near=2.0)
    out = []
    for pd in (iv.pd1, iv.pd2):
        b = cs.period_doubled_branch(pd, omega=(pd.omega - 2 * window, pd.omega + 0.01))
        x = np.asarray(b.omega) - pd.omega
        a = np.array([b.orbit(i).harmonic(1, mode=1) for i in range(len(x))])
        sel = np.abs(x) < window
        A = np.vstack([x[sel], x[sel] ** 2]).T
        out.append(float(np.linalg.lstsq(A, a[sel] ** 2, rcond=None)[0][0]))
    return iv, out


def pd() -> None:
    D2 = md.delta2(S)
    print(f"Delta_2 (3.69) = {D2:.4f}; slope 1/(2 Delta_2) = {1 / (2 * D2):.5f}")
    for eta, degree, xi, mu4 in ((0.005, 8, 0.01, 0.0), (0.005, 8, 0.005, 0.0), (0.005, 8, 0.0025, 0.0),
                                 (0.0025, 8, 0.005, 0.0), (0.0025, 10, 0.005, 0.0), (0.0025, 8, 0.0025, 0.0),
                                 (0.005, 8, 0.005, 0.2), (0.005, 8, 0.0025, 0.2)):
        t = time.perf_counter()
        mu2 = 2 * xi
        iv, (s1, s2) = pd_slopes(rod(eta, degree, xi=xi, mu2=mu2, mu4=mu4))
        d1, d2 = 1 / (2 * s1), 1 / (2 * s2)
        c = md.nonlinear_damping(mu4)
        R = xi * md.parametric_strength(S, mu4)
        mu = md.modal_damping(mu2, 0.0)
        h = math.sqrt(R * R - mu * mu)
        print(f"eta {eta} degree {degree} xi {xi} mu2 {mu2} mu4 {mu4}: "
              f"PDs {iv.pd1.omega:.6f} {iv.pd2.omega:.6f}; "
              f"Delta_eff PD1 {d1:.4f} PD2 {d2:.4f} (MMS {D2 + mu * c / h:.4f}, {D2 - mu * c / h:.4f}); "
              f"mean {(d1 + d2) / 2:.4f}, half-difference {(d1 - d2) / 2:.4f} = {(d1 - d2) / 2 / xi:.1f} xi "
              f"({time.perf_counter() - t:.0f} s)")


def primary() -> None:
    for xi in (0.002, 0.001):
        mu2 = 0.01 * (xi / 0.002) ** (2 / 3)
        t = time.perf_counter()
        br = cs.frequency_response(rod(xi=xi, mu2=mu2), omega=(0.9, 1.02))
        lps = sorted(p.omega for p in br.points("LP"))
        amp = np.array([br.orbit(i).harmonic(1, mode=1) for i in range(len(br.omega))])
        i = int(np.argmax(amp))
        # the peak between the branch's points: the vertex of the parabola through the three
        # points around the largest (Omega is monotonic there, on the upper branch)
        c2, c1, c0 = np.polyfit(br.omega[i - 1:i + 2], amp[i - 1:i + 2], 2)
        w_peak, a_peak = -c1 / (2 * c2), c0 - c1 * c1 / (4 * c2)
        F, mu, D2 = xi / math.pi, md.modal_damping(mu2, 0.0), md.delta2(S)
        centre = 1.0 - md.delta3(0.005, 3.1, 1.0)
        a = np.linspace(1e-3 * F / mu, F / mu, 400001)[:-1]
        r = np.sqrt(F**2 / a**2 - mu**2)
        folds = []
        for sign in (1.0, -1.0):
            w = centre + D2 * a**2 + sign * r
            dw = np.diff(w)
            folds += [float(w[j + 1]) for j in np.flatnonzero(np.sign(dw[1:]) != np.sign(dw[:-1]))]
        folds.sort()
        ap, wp = F / mu, centre + D2 * (F / mu) ** 2
        rel = [(f - n) / (1 - n) for f, n in zip(folds, lps, strict=True)]
        print(f"xi {xi} mu2 {mu2:.5f}: LPs {lps[0]:.6f} {lps[1]:.6f}, MMS {folds[0]:.6f} {folds[1]:.6f} "
              f"(error / (1 - Omega_LP) {rel[0]:+.3f} {rel[1]:+.3f}); "
              f"peak {a_peak:.5f} at {w_peak:.5f}, MMS {ap:.5f} at {wp:.5f} ({ap / a_peak - 1:+.2%}, "
              f"{(wp - w_peak) / (1 - w_peak):+.3f} of the detuning) "
              f"({time.perf_counter() - t:.0f} s)")


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "all"
    if what in ("shift", "all"):
        shift()
    if what in ("pd", "all"):
        pd()
    if what in ("primary", "all"):
        primary()
