"""`cranksynth orbit`: the periodic steady state at one speed, with its Floquet multipliers."""

from __future__ import annotations

import argparse

import numpy as np

from cranksynth import files
from cranksynth.cli.common import (
    add_omega_flags,
    add_output_flags,
    fmt_mult,
    validity_line,
)
from cranksynth.cli.design_flags import add_design_flags, design_at_speed

#: The command's name, its help line and the examples of its --help.
NAME = "orbit"
HELP = "periodic steady state at one speed, with Floquet multipliers"
EXAMPLES = ["cranksynth orbit --case 5 --omega 1.5 --plot orbit.png",
            "cranksynth orbit --physical rod.toml --rpm 3000          # rpm, mm and MPa printed too",
            "cranksynth orbit --case 5 --omega 0.95 --k 2 --json orbit.json",
            "cranksynth orbit --case 5 --eta 0.02 --alpha2 3.1 --omega 1.5   # the distributed rod"]


def run(args: argparse.Namespace) -> int:
    from cranksynth.study.commands import orbit_result

    design, scales, omega, model = design_at_speed(args)
    orb, data = orbit_result(design, scales, omega, args.k)
    data["model"] = model
    if args.json:
        files.write_json(args.json, data)
    if args.plot:
        from cranksynth.plotting import plot_orbit

        files.save_figure(plot_orbit(orb), args.plot, dpi=120)
    if not args.quiet and args.json != "-":
        amps = orb.harmonics(3)[0]
        print(model["line"])
        print(f"periodic orbit at Omega={omega:.8g} (k={orb.k}, period {orb.period:.8g}): "
              f"max|v| = {orb.amplitude:.8e}, {'stable' if orb.stable else 'UNSTABLE'}")
        print("  multipliers: " + _mult_list(orb.multipliers))
        # harmonic n of Omega / k is the crank order n / k
        order = "" if orb.k == 1 else f" (crank order n/{orb.k})"
        print(f"  harmonics 2|c_n| of Omega/{orb.k}{order}: " if orb.k > 1 else "  harmonics 2|c_n|: ",
              end="")
        print(", ".join(f"n={n}: {a:.4e}" for n, a in enumerate(amps) if n))
        print(f"  Newton: {orb.iterations} iterations, residual {orb.residuals[-1]:.1e}; "
              f"mesh ntst={orb.ntst}, ncol={orb.ncol}")
        print("\n".join(_orbit_si_lines(data)))
        if data["period_one_repeated"]:
            print(f"  note: this is the period-{orb.model.forcing_revolutions} orbit traversed "
                  f"{orb.k // orb.model.forcing_revolutions} times; period-doubled "
                  "orbits are found by `cranksynth response --pd-branches`")
    return 0


#: Multipliers printed by `orbit` at most (a distributed rod has dozens, most of them ~0).
SHOWN_MULTIPLIERS = 8


def _mult_list(mults) -> str:
    """The multipliers, largest first when there are more than SHOWN_MULTIPLIERS (with the count
    and the largest modulus of the rest)."""
    mults = np.asarray(mults)
    if len(mults) <= SHOWN_MULTIPLIERS:
        return ", ".join(fmt_mult(m) for m in mults)
    order = np.argsort(-np.abs(mults), kind="stable")
    head, rest = mults[order[:SHOWN_MULTIPLIERS]], mults[order[SHOWN_MULTIPLIERS:]]
    return (", ".join(fmt_mult(m) for m in head)
            + f", and {len(rest)} more of modulus <= {np.abs(rest).max():.2e}")


def _orbit_si_lines(data: dict) -> list[str]:
    """The orbit in SI (rpm, mm, MPa, N) and its validity."""
    out = []
    if data.get("rpm") is not None:
        harm = ", ".join(f"n={n}: {a:.4g} mm" for n, a in enumerate(data["harmonics_mm"]) if 1 <= n <= 3)
        out.append(f"  at {data['rpm']:.1f} rpm: max|v_mid| = {data['amplitude_mm']:.4g} mm; "
                   f"harmonics {harm}")
    st = data.get("stress")
    if st:
        sf = "" if st["safety_factor"] is None else f", safety factor {st['safety_factor']:.3g}"
        if st["axial_tension_mpa"] is None:
            # a model without an axial force (the reduced exact rod): its bending stresses only
            out.append(f"  stress: bending {st['bending_mpa']:.4g} MPa at x/L = {st['bending_x']:.3g} "
                       f"(crank {st['bending_crank_deg']:.4g} deg){sf}; no axial stress or buckling "
                       "check: this model has no axial force (docs/exact.md section 5)")
            return out + ([validity_line(data["amplitude"], data["validity"])]
                          if data.get("beyond_validity") else [])
        out.append(f"  stress: bending {st['bending_mpa']:.4g} MPa at x/L = {st['bending_x']:.3g} "
                   f"(crank {st['bending_crank_deg']:.4g} deg), axial "
                   f"{st['axial_tension_mpa']:.3g} MPa tension / {st['axial_compression_mpa']:.3g} MPa "
                   f"compression, combined {st['combined_mpa']:.4g} MPa at x/L = {st['combined_x']:.3g} "
                   f"(crank {st['combined_crank_deg']:.4g} deg){sf}")
        out.append(f"  buckling: largest compressive force {st['compression_force']:.4g} N = "
                   f"{st['euler_ratio']:.3g} of the Euler load {st['euler_load']:.4g} N "
                   f"(crank {st['compression_crank_deg']:.4g} deg)")
    if data.get("beyond_validity"):
        out.append(validity_line(data["amplitude"], data["validity"]))
    return out


def register(p: argparse.ArgumentParser) -> None:
    add_design_flags(p)
    add_omega_flags(p, nargs=1)
    p.add_argument("--k", type=int, default=None,
                   help="period multiple: solve for period k 2 pi/Omega [1; 2 with a four-stroke, "
                        "720 deg slider force]")
    add_output_flags(p)
