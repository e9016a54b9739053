"""`cranksynth response`: the frequency response over a speed range, its special points
and stability.
"""

from __future__ import annotations

import argparse
import sys

from cranksynth import files
from cranksynth.cli.common import (
    add_omega_flags,
    add_output_flags,
    check_outputs,
    fmt_mult,
    omega_from_args,
    validity_line,
)
from cranksynth.cli.design_flags import add_design_flags, chosen_model, design_from_args
from cranksynth.errors import check_int

#: The command's name, its help line and the examples of its --help.
NAME = "response"
HELP = "frequency response over an Omega range: LP/PD/NS points, stability"
EXAMPLES = ["cranksynth response --case 5 --omega 0.3 3.0 --pd-branches --json r.json --plot r.png",
            "cranksynth response --physical rod.toml --rpm 700 6700 --csv resp.csv",
            "cranksynth response --S 0.2 --xi 0.05 --mu2 0.02 --omega 0.8 1.2"]


def _progress(args: argparse.Namespace, what: str):
    """A progress callback writing to a terminal's stderr (None otherwise)."""
    if args.quiet or not sys.stderr.isatty():
        return None

    def show(value: float) -> None:
        sys.stderr.write(f"\r{what}: Omega = {value:.5f}   ")
        sys.stderr.flush()

    return show


def _end_progress(cb) -> None:
    if cb is not None:
        sys.stderr.write("\r" + " " * 40 + "\r")
        sys.stderr.flush()


def _special_table(br, indent: str = "  ", scales=None) -> list[str]:
    k = br.k
    si = scales is not None
    rows = [f"{indent}{'point':<10} {'Omega':>13}" + (f" {'rpm':>9}" if si else "") + f" {'max|v|':>13}"
            + (f" {'mm':>9}" if si else "") + f" {'precision':>9}  multipliers"]
    for sp in br.special_points:
        lab = sp.label if k == 1 else f"{sp.label}({k}T)"
        rpm = f" {scales.rpm_from_omega(sp.omega):9.1f}" if si else ""
        mm = f" {1e3 * scales.deflection_m(sp.amplitude):9.4g}" if si else ""
        rows.append(f"{indent}{lab:<10} {sp.omega:13.9f}{rpm} {sp.amplitude:13.6e}{mm} {sp.precision:9.1e}  "
                    + ", ".join(fmt_mult(m) for m in sp.multipliers))
    if not br.special_points:
        rows.append(f"{indent}(no special points)")
    return rows


def run(args: argparse.Namespace) -> int:
    from cranksynth.study.commands import response_result

    check_outputs(args)
    rod_flags = design_from_args(args)
    design, scales = rod_flags.design, rod_flags.scales
    lo, hi = omega_from_args(args, scales, single=False)
    check_int("--pd-max-steps", args.pd_max_steps, 1)
    design, model = chosen_model(rod_flags, (lo, hi))
    cb = _progress(args, "period-1 branch")
    try:
        br, pd_list, data = response_result(design, scales, lo, hi, args.pd_branches, args.pd_max_steps,
                                            progress=cb)
    finally:
        _end_progress(cb)
    data["model"] = model
    if args.json:
        files.write_json(args.json, data)
    if args.csv:
        from cranksynth.study.commands import CSV_COLUMNS, branch_table

        named = [("period-1", br)] + [(f"period-2 from {pd.label}", b) for pd, b in pd_list]
        files.write_csv(args.csv, CSV_COLUMNS, branch_table(named, scales))
    if args.plot:
        from cranksynth.plotting import design_label, plot_branch

        labels = [design_label(design)] + [f"period-2 from {pd.label}" for pd, _ in pd_list]
        fig = plot_branch([br] + [b for _, b in pd_list], label=labels)
        files.save_figure(fig, args.plot, dpi=120)
    if not args.quiet and args.json != "-" and args.csv != "-":
        rng = f"Omega {lo:g}..{hi:g}" + (f" ({data['rpm_range'][0]:.0f}..{data['rpm_range'][1]:.0f} rpm)"
                                         if scales is not None else "")
        print(model["line"])
        print(f"frequency response, {rng}: {len(br)} points in {br.wall_time:.2f} s, {br.stop_detail}")
        print("\n".join(_special_table(br, scales=scales)))
        print("\n".join(_band_lines(data)))
        for pd, b in pd_list:
            print(f"period-2 branch from {pd.label} (Omega={pd.omega:.9f}): {len(b)} points, "
                  f"Omega {b.omega.min():.6g}..{b.omega.max():.6g}, {b.stop_detail}")
            print("\n".join(_special_table(b, indent="    ", scales=scales)))
        for w in data["beyond_validity"]:
            mm = "" if w["max_amplitude_mm"] is None else f" ({w['max_amplitude_mm']:.4g} mm)"
            print(validity_line(w["max_amplitude"], data["validity"], f"{w['branch']} max|v|/L")
                  .replace(" exceeds", f"{mm} exceeds"))
    if not br.complete:
        lo_c, hi_c = br.covered
        print(f"cranksynth: numerical failure: the response covers Omega {lo_c:.6g}..{hi_c:.6g}, not "
              f"{lo:g}..{hi:g}: {br.stop_detail}",
              file=sys.stderr)
        return 1
    return 0


def _band_lines(data: dict) -> list[str]:
    """The unstable bands between located points ("PD2 > 27018 rpm" where an end lies beyond)."""
    out = []
    for b in data["unstable_intervals"]:
        ends = []
        for e in (b["from"], b["to"]):
            rel = "" if e["located"] else e["relation"] + " "
            rpm = "" if e["rpm"] is None else f" = {rel}{e['rpm']:.1f} rpm"
            ends.append(f"{e['label']} Omega {rel}{e['omega']:.7f}{rpm}")
        out.append("  unstable: " + " to ".join(ends))
    return out


def register(p: argparse.ArgumentParser) -> None:
    add_design_flags(p)
    add_omega_flags(p, nargs=2)
    p.add_argument("--pd-branches", action="store_true",
                   help="also follow the period-2 branches from each period doubling (PD)")
    p.add_argument("--pd-max-steps", type=int, default=2000,
                   help="continuation step limit per period-2 branch [2000]")
    p.add_argument("--csv", metavar="PATH", default=None,
                   help="write every branch point and special point as CSV ('-' = stdout): branch, run, "
                        "point, type (LP/PD/NS/BP), label, Omega, rpm, amplitude, mm, stable, multipliers")
    add_output_flags(p)
