"""A band design for a physical rod: least damping for a quiet, stable 2500-5000 rpm range.

The rod is the slender steel rod of the ``Design.from_physical`` docstring:
0.25 m between pins, a 20 mm x 4 mm section bending about its weak axis
(E = 210 GPa, rho = 7850 kg/m^3), a 12.5 mm crank and a 78.5 g slider, with
internal damping mu_c = 8.9 MPa s; so S = 0.5, xi = 0.05, mu2 = 0.02 and
omega_1t = 943.1 rad/s (9006 rpm).  The crank runs from 2500 to 5000 rpm,
through both superharmonic resonances (Omega = 1/3 at 3002 rpm and 1/2 at
4503 rpm), every speed converted with ``RodUnits.omega_from_rpm``.

The design problem (the same as ``examples/band_design.toml``, which the
script checks):

* variables: the mass ratio S in [0, 0.5] (slider 0 .. 78.5 g), the length
  ratio xi in [0.045, 0.055] (crank radius 11.25 .. 13.75 mm: the stroke may
  move by +-10 %), the internal damping mu2 in [0.002, 0.04];
* objective: the least mu2 (a damping treatment costs);
* constraints: the 2nd harmonic of the mid-span deflection <= 0.15 mm over
  4050..4950 rpm, the 3rd harmonic <= 2 um over 2790..3240 rpm, and every
  Floquet multiplier |lambda| <= 0.95 over 2500..5000 rpm (the periodic
  response is stable with a margin: disturbances decay by 5 % per revolution
  at least).

It is solved by SCP with exact gradients (progress shown), then re-checked
independently: dense warm-started sweeps of ``periodic_orbit`` (401 speeds in
each harmonic band) and a fresh ``frequency_response`` over the whole band.
The stability certificate (``cranksynth.analysis.certificates``)
is attached, and a robust one over manufacturing tolerances of S and mu2.

Outputs (``--out``, default ``studies/out/band_design``; each file written
whole or not at all): ``band_design.md``, ``data.json``, ``fig_response.png``
(response, 2nd and 3rd harmonic against rpm, before and after).

Usage::

    python studies/band_design.py [--out DIR] [--no-figures] [--no-robust] [--quiet]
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

ROD = {"L": 0.25, "r": 0.0125, "E": 210e9, "I": 0.020 * 0.004**3 / 12, "A": 0.020 * 0.004,
       "rho": 7850.0, "m_slider": 0.0785, "mu_c": 8.9e6}
BAND_RPM = (2500.0, 5000.0)
H2_RPM, H2_CAP_MM = (4050.0, 4950.0), 0.15
H3_RPM, H3_CAP_MM = (2790.0, 3240.0), 0.002
RHO_MAX = 0.95
VARIABLES = {"S": (0.0, 0.5), "xi": (0.045, 0.055), "mu2": (0.002, 0.04)}
TOLERANCES = {"S": 0.02, "mu2": 0.05}        # relative: slider mass +-2 %, damping +-5 %
DENSE = 401


def build(rod: dict = ROD):
    """(problem, design, scales, speeds) of the band design."""
    design, sc = cs.Design.from_physical(**rod)
    L = rod["L"]
    band = tuple(sc.omega_from_rpm(r) for r in BAND_RPM)
    h2 = tuple(sc.omega_from_rpm(r) for r in H2_RPM)
    h3 = tuple(sc.omega_from_rpm(r) for r in H3_RPM)
    prob = dz.DesignProblem(
        base=design, variables=dict(VARIABLES), objective=dz.damping_cost(mu2=1.0),
        constraints=[dz.superharmonic_limit(2, h2, H2_CAP_MM * 1e-3 / L, samples=13),
                     dz.superharmonic_limit(3, h3, H3_CAP_MM * 1e-3 / L, samples=9),
                     dz.floquet_margin(band, RHO_MAX, samples=9)],
        name="band design, 2500-5000 rpm")
    return prob, design, sc, {"band": band, "h2": h2, "h3": h3}


def same_as_example(prob: dz.DesignProblem) -> dict:
    """Compare with examples/band_design.toml (its speeds are written out in Omega)."""
    path = ROOT / "examples" / "band_design.toml"
    if not path.exists():
        return {"file": str(path), "same": None, "why": "file missing"}
    other = dz.DesignProblem.from_toml(str(path))
    a, b = prob.as_dict(), other.as_dict()
    diffs = []

    def cmp(x, y, where):
        if isinstance(x, dict) and isinstance(y, dict):
            for k in set(x) | set(y):
                cmp(x.get(k), y.get(k), f"{where}.{k}")
        elif isinstance(x, (list, tuple)) and isinstance(y, (list, tuple)) and len(x) == len(y):
            for i, (u, v) in enumerate(zip(x, y, strict=True)):
                cmp(u, v, f"{where}[{i}]")
        elif isinstance(x, float) or isinstance(y, float):
            if not (isinstance(x, (int, float)) and isinstance(y, (int, float))
                    and math.isclose(x, y, rel_tol=1e-9)):
                diffs.append(where)
        elif x != y:
            diffs.append(where)

    cmp(a, b, "problem")
    return {"file": "examples/band_design.toml", "same": not diffs, "differences": diffs}


def dense_check(design: cs.Design, speeds: dict, L: float) -> dict:
    """Constraints from fresh model calls over dense speed grids."""
    out = {}
    for key, order, cap_mm in (("h2", 2, H2_CAP_MM), ("h3", 3, H3_CAP_MM)):
        ws = np.linspace(*speeds[key], DENSE)
        vals, prev = [], None
        for w in ws:
            prev = cs.periodic_orbit(design, float(w), guess=prev)
            vals.append(prev.harmonic(order))
        vals = np.array(vals)
        i = int(np.argmax(vals))
        out[key] = {"max": float(vals[i]), "max_mm": float(vals[i] * L * 1e3), "cap_mm": cap_mm,
                    "omega_at_max": float(ws[i]), "ratio_to_cap": float(vals[i] * L * 1e3 / cap_mm)}
    br = cs.frequency_response(design, omega=speeds["band"])
    lo, hi = speeds["band"]
    rho = np.abs(br.multipliers).max(axis=1)
    out["floquet"] = {"max_spectral_radius": float(rho.max()),
                      "omega_at_max": float(br.omega[int(rho.argmax())]), "rho_max": RHO_MAX,
                      "special_points": [(sp.kind, sp.omega) for sp in br.special_points
                                         if lo < sp.omega < hi],
                      "branch_points": len(br), "stop_reason": br.stop_detail}
    out["feasible"] = bool(out["h2"]["ratio_to_cap"] <= 1 + 1e-6 and out["h3"]["ratio_to_cap"] <= 1 + 1e-6
                           and rho.max() <= RHO_MAX and not out["floquet"]["special_points"])
    return out


def curves(design: cs.Design, sc, rpm: np.ndarray) -> dict:
    """Amplitude and 2nd/3rd harmonics [mm] along a warm-started rpm sweep."""
    amp, h2, h3, prev = [], [], [], None
    for r in rpm:
        prev = cs.periodic_orbit(design, sc.omega_from_rpm(float(r)), guess=prev)
        amp.append(prev.amplitude)
        h = prev.harmonics(3)[0]
        h2.append(h[2])
        h3.append(h[3])
    k = sc.length * 1e3
    return {"rpm": rpm, "amplitude_mm": np.array(amp) * k, "h2_mm": np.array(h2) * k,
            "h3_mm": np.array(h3) * k}


def si(design: cs.Design, rod: dict, sc) -> dict:
    rhoAL = rod["rho"] * rod["A"] * rod["L"]
    return {"m_slider_g": design.S * rhoAL * 1e3, "crank_radius_mm": design.xi * rod["L"] * 1e3,
            "stroke_mm": 2e3 * design.xi * rod["L"],
            "mu_c_MPa_s": design.mu2 * 2 * rod["E"] / sc.omega_1t / 1e6}


def figure(before: dict, after: dict, path: Path, d0: cs.Design, d1: cs.Design) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(9, 10), sharex=True)
    lab0 = f"before: S = {d0.S:.3f}, xi = {d0.xi:.4f}, mu2 = {d0.mu2:.4f}"
    lab1 = f"after: S = {d1.S:.4f}, xi = {d1.xi:.4f}, mu2 = {d1.mu2:.5f}"
    for ax, key, title in ((axes[0], "amplitude_mm", "max |v_mid| [mm]"),
                           (axes[1], "h2_mm", "2nd harmonic of v_mid [mm]"),
                           (axes[2], "h3_mm", "3rd harmonic of v_mid [mm]")):
        ax.semilogy(before["rpm"], before[key], color="0.5", lw=1.2, label=lab0)
        ax.semilogy(after["rpm"], after[key], color="tab:blue", lw=1.5, label=lab1)
        ax.axvspan(*BAND_RPM, color="tab:green", alpha=0.07, lw=0)
        ax.set_ylabel(title)
        ax.grid(True, which="both", alpha=0.3)
    for ax, (lo, hi), cap in ((axes[1], H2_RPM, H2_CAP_MM), (axes[2], H3_RPM, H3_CAP_MM)):
        ax.plot([lo, hi], [cap, cap], color="tab:red", lw=2, label="cap over its band")
        ax.legend(fontsize=8, loc="upper left")
    axes[0].legend(fontsize=8, loc="upper left")
    axes[0].set_title(f"Band design {BAND_RPM[0]:.0f}-{BAND_RPM[1]:.0f} rpm (shaded): |lambda| <= {RHO_MAX}")
    axes[2].set_xlabel("crank speed [rpm]")
    fig.tight_layout()
    files.save_figure(fig, path, dpi=130)
    plt.close(fig)


def cert_summary(c) -> dict | None:
    if c is None:
        return None
    return {"certified": bool(getattr(c, "certified", getattr(c, "verified", False))),
            "claim": getattr(c, "claim", ""), "reasons": list(getattr(c, "reasons", ()))}


def independent_lmi_check(cert, design: cs.Design) -> dict:
    """P > 0 and M^T P M - rho_max^2 P < 0 in numpy, with fresh monodromies."""
    worst_p, worst_lmi = math.inf, -math.inf
    for i, w in enumerate(cert.sample_omega):
        M = cs.periodic_orbit(design, float(w)).monodromy
        P = np.asarray(cert.certificate.P[i])
        worst_p = min(worst_p, float(np.linalg.eigvalsh(0.5 * (P + P.T)).min()))
        lmi = M.T @ P @ M - RHO_MAX**2 * P
        worst_lmi = max(worst_lmi, float(np.linalg.eigvalsh(0.5 * (lmi + lmi.T)).max()))
    return {"min_eig_P": worst_p, "max_eig_lmi": worst_lmi, "ok": worst_p > 0 and worst_lmi < 0,
            "samples": len(cert.sample_omega)}


def markdown(data: dict) -> str:
    r, ch0, ch1 = data["result"], data["check_before"], data["check_after"]
    s0, s1 = data["si_before"], data["si_after"]
    out = ["# Band design of a physical rod (studies/band_design.py)", "",
           f"Rod: L = {ROD['L']} m, section 20 mm x 4 mm, E = 210 GPa, rho = 7850 kg/m^3; "
           f"omega_1t = {data['omega_1t']:.2f} rad/s ({data['rpm_at_omega_1']:.0f} rpm). "
           f"Omega = 1/3 at {data['rpm_third']:.0f} rpm, 1/2 at {data['rpm_half']:.0f} rpm.", "",
           f"Operating band {BAND_RPM[0]:.0f}-{BAND_RPM[1]:.0f} rpm = Omega "
           f"{data['speeds']['band'][0]:.5f}-{data['speeds']['band'][1]:.5f}. Problem file "
           f"equivalent: {data['example']['file']} (same problem: {data['example']['same']}).", "",
           f"Result ({r['method']}, {r['iterations']} iterations, {r['evaluations']} model evaluations, "
           f"{r['wall_time_s']:.1f} s): **{'success' if r['success'] else 'FAILED'}** ({r['message']})", "",
           "| | S | xi | mu2 | slider [g] | crank radius [mm] | mu_c [MPa s] |",
           "|---|---|---|---|---|---|---|"]
    for name, d, s in (("before", data["before"], s0), ("after", data["after"], s1)):
        out.append(f"| {name} | {d['S']:.6f} | {d['xi']:.6f} | {d['mu2']:.6f} | {s['m_slider_g']:.2f} | "
                   f"{s['crank_radius_mm']:.3f} | {s['mu_c_MPa_s']:.3f} |")
    out += ["", "Independent re-check (dense sweeps, fresh frequency response):", "",
            "| constraint | cap | before | after | after / cap |", "|---|---|---|---|---|"]
    for key, name in (("h2", f"2nd harmonic, {H2_RPM[0]:.0f}-{H2_RPM[1]:.0f} rpm [mm]"),
                      ("h3", f"3rd harmonic, {H3_RPM[0]:.0f}-{H3_RPM[1]:.0f} rpm [mm]")):
        out.append(f"| {name} | {ch1[key]['cap_mm']:g} | {ch0[key]['max_mm']:.4g} | "
                   f"{ch1[key]['max_mm']:.4g} | {ch1[key]['ratio_to_cap']:.6f} |")
    out.append(f"| max Floquet multiplier modulus, {BAND_RPM[0]:.0f}-{BAND_RPM[1]:.0f} rpm | {RHO_MAX} | "
               f"{ch0['floquet']['max_spectral_radius']:.5f} | {ch1['floquet']['max_spectral_radius']:.5f} | "
               f"{ch1['floquet']['max_spectral_radius'] / RHO_MAX:.5f} |")
    out += ["", f"Feasible on re-check: before {ch0['feasible']}, after {ch1['feasible']}.", "",
            "Active constraints at the optimum (within 1e-6 of the bound, relative): "
            + ", ".join(data["active"]) + ".", ""]
    if data["certificate"]:
        c = data["certificate"]
        verdict = "certified" if c["certified"] else "NOT certified"
        out += [f"Band certificate: **{verdict}**. {c['claim']}", "",
                f"Independent numpy check of the certificate's P with fresh monodromies: "
                f"min eig P = {data['lmi_check']['min_eig_P']:.3e} > 0, max eig(M^T P M - {RHO_MAX}^2 P) = "
                f"{data['lmi_check']['max_eig_lmi']:.3e} < 0 at {data['lmi_check']['samples']} speeds: "
                f"{'ok' if data['lmi_check']['ok'] else 'FAILED'}.", ""]
    else:
        out += ["No certificate was attached to the optimum (the optimizer's result has none).", ""]
    if data.get("robust"):
        rc = data["robust"]
        out += [f"Robust certificate over S +-{TOLERANCES['S']:.0%}, mu2 +-{TOLERANCES['mu2']:.0%}: "
                f"**{'certified' if rc['certified'] else 'NOT certified'}** "
                f"({rc.get('wall_time_s', 0):.1f} s). {rc['claim']}", ""]
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "studies" / "out" / "band_design"))
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--no-robust", action="store_true", help="skip the robust certificate")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    t_all = time.perf_counter()
    prob, d0, sc, speeds = build()
    L = sc.length
    if not args.quiet:
        print(f"rod: {d0}; omega_1t = {sc.omega_1t:.2f} rad/s; band {BAND_RPM} rpm = Omega {speeds['band']}",
              flush=True)
    t0 = time.perf_counter()
    res = cs.optimize(prob, method="scp", progress=not args.quiet, certify=True)
    wall = time.perf_counter() - t0
    d1 = res.design
    # active: within 1e-6 of its bound (harmonic caps relative to the cap, Jury margins absolute)
    active = [lab for lab, v in res.constraints.items()
              if v <= 1e-6 * (float(lab.split("<=")[1]) if "<=" in lab else 1.0)]
    data = {
        "rod": ROD, "omega_1t": sc.omega_1t, "rpm_at_omega_1": sc.rpm_from_omega(1.0),
        "rpm_half": sc.rpm_from_omega(0.5), "rpm_third": sc.rpm_from_omega(1 / 3),
        "speeds": speeds, "problem": prob.as_dict(), "example": same_as_example(prob),
        "before": d0.as_dict(), "after": d1.as_dict(),
        "si_before": si(d0, ROD, sc), "si_after": si(d1, ROD, sc),
        "result": {"success": res.ok, "message": res.message, "method": res.method,
                   "iterations": res.iterations, "objective": res.objective,
                   "evaluations": 1 + sum(1 for h in res.history if "accepted" in h),
                   "wall_time_s": wall, "history": res.history, "constraints": res.constraints},
        "active": active,
    }
    if not args.quiet:
        print("re-checking on dense grids ...", flush=True)
    data["check_before"] = dense_check(d0, speeds, L)
    data["check_after"] = dense_check(d1, speeds, L)
    cert = res.certificate
    data["certificate"] = cert_summary(cert)
    if cert is not None and hasattr(cert, "sample_omega"):
        data["lmi_check"] = independent_lmi_check(cert, d1)
    if not args.no_robust:
        from cranksynth.analysis.certificates import robust_certificate

        if not args.quiet:
            print("robust certificate ...", flush=True)
        t0 = time.perf_counter()
        tol = {k: v * getattr(d1, k) for k, v in TOLERANCES.items()}
        try:
            rc = robust_certificate(d1, omega=speeds["band"], tolerances=tol, grid=2, samples=33,
                                    rho_max=RHO_MAX)
            data["robust"] = {**cert_summary(rc), "tolerances": tol, "wall_time_s": time.perf_counter() - t0}
        except cs.ConvergenceError as exc:
            data["robust"] = {"certified": False, "claim": f"failed: {exc}", "tolerances": tol}
    if not args.no_figures:
        rpm = np.linspace(2000.0, 5500.0, 701)
        figure(curves(d0, sc, rpm), curves(d1, sc, rpm), out / "fig_response.png", d0, d1)
    data["wall_time_s"] = time.perf_counter() - t_all
    data["loadavg"] = [round(x, 2) for x in os.getloadavg()]
    md = markdown(data)
    files.write_json(out / "data.json", data)
    files.write_text(out / "band_design.md", md)
    if not args.quiet:
        print(md)
    ok = res.ok and data["check_after"]["feasible"] and (data["certificate"] is None
                                                              or data["certificate"]["certified"])
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
