"""Reproduce Figs. 6.14, 6.15, 6.16, 4.11 and 4.12: the influence of the mass ratio S.

* Fig. 6.14  time traces at Omega = 1.00 for cases 7 and 8 (xi = 0.05; S = 0 and 0.5):
  "the larger the mass ratio is, the smaller the peak amplitude";
* Fig. 6.15  the nontrivial (period-2) responses of the principal parametric
  resonance for cases 5 and 6 (S = 0.5 and 1): "as S is increased these branches bend
  more, and the main nose of instability is enlarged";
* Fig. 6.16  the amplitude of the response at Omega = 1/2 against S (xi = 0.01, 0.05):
  the numerical counterpart of Fig. 4.11, whose minimum the text puts near S = 0.11;
* Figs. 4.11 / 4.12  the superharmonic resonances near Omega = 1/2 and 1/3 for several S
  (numerical: the 2nd / 3rd harmonic amplitude along the frequency response).

Usage: ``python studies/mass_ratio_figures.py [--out DIR]`` (default
studies/out/mass_ratio_figures).  Writes fig_6_14.png, fig_6_15.png, fig_6_16.png,
fig_4_11.png, fig_4_12.png, summary.md and data.json, each atomically.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import cranksynth as cs
from cranksynth import files
from cranksynth.plotting import plot_branch, plt


def fig_6_14(data: dict, out: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 3.4))
    data["fig_6_14"] = {}
    for c in (7, 8):
        d = cs.case(c)
        orb = cs.periodic_orbit(d, 1.0)
        tr = cs.simulate(d, 1.0, t_end=1500.0)
        last = tr.last_periods(3)
        ax.plot(last.t - last.t[0], last.v, label=f"case {c} (S={d.S:g})")
        data["fig_6_14"][f"case{c}"] = {
            "simulated_peak": float(np.abs(last.v).max()), "orbit_amplitude": orb.amplitude,
            "orbit_stable": orb.stable}
    ax.set_xlabel("t (last three periods of a simulation from rest)")
    ax.set_ylabel("v")
    ax.legend(fontsize=8)
    ax.set_title("Fig. 6.14 equivalent: Omega = 1.00, xi = 0.05", fontsize=9)
    fig.tight_layout()
    files.save_figure(fig, out / "fig_6_14.png", dpi=120)
    plt.close(fig)


def fig_6_15(data: dict, out: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    data["fig_6_15"] = {}
    for c, color in ((5, "C0"), (6, "C1")):
        d = cs.case(c)
        br = cs.frequency_response(d, omega=(1.2, 2.8))
        pds = br.points("PD")
        b2 = cs.period_doubled_branch(pds[1], omega=(1.2, 2.8))
        plot_branch([br, b2], ax=ax, color=color, label=f"case {c} (S={d.S:g})")
        data["fig_6_15"][f"case{c}"] = {
            "pd": [sp.omega for sp in pds], "width": pds[1].omega - pds[0].omega,
            "period2_stop": b2.stop_detail,
            "period2_amplitude_at_1.6": float(np.interp(1.6, b2.omega[::-1], b2.amplitude[::-1]))
            if b2.omega.min() < 1.6 else None}
    ax.set_title("Fig. 6.15 equivalent: period-2 responses near Omega = 2", fontsize=9)
    fig.tight_layout()
    files.save_figure(fig, out / "fig_6_15.png", dpi=120)
    plt.close(fig)


def fig_6_16(data: dict, out: Path) -> None:
    S = np.linspace(0.0, 1.0, 41)
    fig, ax = plt.subplots(figsize=(7, 3.6))
    data["fig_6_16"] = {"S": S.tolist()}
    for xi in (0.01, 0.05):
        amp, h2 = [], []
        prev = None
        for s in S:
            prev = cs.periodic_orbit(cs.Design(S=float(s), xi=xi, mu2=0.02, variant="printed"), 0.5,
                                     guess=prev)
            amp.append(prev.amplitude_fast)
            h2.append(prev.harmonic(2))
        i = int(np.argmin(h2))
        ax.plot(S, amp, label=f"max|v|, xi={xi:g}")
        ax.plot(S, h2, "--", label=f"2nd harmonic, xi={xi:g}")
        data["fig_6_16"][f"xi={xi:g}"] = {"amplitude": amp, "h2": h2, "S_min_h2_grid": float(S[i])}
    ax.set_yscale("log")
    ax.set_xlabel("S")
    ax.set_ylabel("amplitude at Omega = 1/2")
    ax.legend(fontsize=8)
    ax.set_title("Fig. 6.16 equivalent (mu2 = 0.02)", fontsize=9)
    fig.tight_layout()
    files.save_figure(fig, out / "fig_6_16.png", dpi=120)
    plt.close(fig)


def superharmonic_figure(order: int, xi: float, S_values, window, name: str, data: dict, out: Path):
    fig, ax = plt.subplots(figsize=(7, 3.6))
    data[name] = {}
    for s in S_values:
        d = cs.Design(S=float(s), xi=xi, mu2=0.02, variant="printed")
        br = cs.frequency_response(d, omega=window)
        h = np.array([br.orbit(i).harmonic(order) for i in range(len(br))])
        ax.plot(br.omega, h, label=f"S={s:g}")
        j = int(np.argmax(h))
        data[name][f"S={s:g}"] = {"peak_harmonic": float(h[j]), "omega_peak": float(br.omega[j])}
    ax.set_xlabel("Omega")
    ax.set_ylabel(f"{order}{'nd' if order == 2 else 'rd'} harmonic amplitude")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax.set_title(f"{name.replace('_', ' ')} equivalent: xi = {xi:g}, mu2 = 0.02", fontsize=9)
    fig.tight_layout()
    files.save_figure(fig, out / f"{name}.png", dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "out" / "mass_ratio_figures"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    t0 = time.perf_counter()
    data: dict = {}
    fig_6_14(data, out)
    fig_6_15(data, out)
    fig_6_16(data, out)
    superharmonic_figure(2, 0.05, (0.0, 0.11, 0.5, 1.0), (0.4, 0.6), "fig_4_11", data, out)
    superharmonic_figure(3, 0.05, (0.0, 0.144, 0.5, 1.44), (0.28, 0.4), "fig_4_12", data, out)
    data["wall_time"] = time.perf_counter() - t0
    f14, f15, f16 = data["fig_6_14"], data["fig_6_15"], data["fig_6_16"]
    lines = [
        "# Influence of the mass ratio (Figs. 6.14-6.16, 4.11, 4.12)", "",
        f"Fig. 6.14, Omega = 1: peak |v| case 7 (S=0) {f14['case7']['simulated_peak']:.4f}, "
        f"case 8 (S=0.5) {f14['case8']['simulated_peak']:.4f}.",
        f"Fig. 6.15: nose width case 5 {f15['case5']['width']:.6f}, case 6 {f15['case6']['width']:.6f}.",
        f"Fig. 6.16: 2nd harmonic at Omega = 1/2 smallest on the grid at S = "
        f"{f16['xi=0.01']['S_min_h2_grid']:.3f} (xi 0.01), {f16['xi=0.05']['S_min_h2_grid']:.3f} (xi 0.05).",
        "Fig. 4.11 peaks (2nd harmonic near 1/2): " + ", ".join(
            f"{k} {v['peak_harmonic']:.2e}" for k, v in data["fig_4_11"].items()),
        "Fig. 4.12 peaks (3rd harmonic near 1/3): " + ", ".join(
            f"{k} {v['peak_harmonic']:.2e}" for k, v in data["fig_4_12"].items()),
        "", f"Wall time {data['wall_time']:.1f} s.",
    ]
    files.write_text(out / "summary.md", "\n".join(lines) + "\n")
    files.write_json(out / "data.json", data)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
