"""`cranksynth modal`: natural frequencies, the Campbell diagram and modal convergence."""

from __future__ import annotations

import argparse

from cranksynth import files
from cranksynth.cli.common import add_omega_flags, add_output_flags, check_outputs, omega_from_args
from cranksynth.cli.design_flags import add_design_flags, design_from_args
from cranksynth.errors import check_int
from cranksynth.rod.distributed_model import MAX_MODES as DISTRIBUTED_MAX_MODES
from cranksynth.rod.exact import MAX_MODES as EXACT_MAX_MODES
from cranksynth.rod.reduced_model import MAX_MODES

#: The command's name, its help line and the examples of its --help.
NAME = "modal"
HELP = "natural frequencies, the Campbell diagram (crank orders x modes), modal convergence"
EXAMPLES = ["cranksynth modal --physical rod.toml --rpm 500 8000 --plot campbell.png",
            "cranksynth modal --case 5 --omega 0.3 5 --convergence 4 --json modal.json",
            "cranksynth modal --physical rod.toml --variant distributed   # transverse and axial, in Hz",
            "cranksynth modal --case 5 --eta 0.01 --alpha2 3.1 --omega 1.78 1.86 --convergence 2"]


def run(args: argparse.Namespace) -> int:
    from cranksynth.study.commands import modal_result

    check_outputs(args)
    rod_flags = design_from_args(args)
    design, scales = rod_flags.design, rod_flags.scales
    given = args.omega is not None or args.rpm is not None
    lo, hi = omega_from_args(args, scales, single=False) if given else (0.05, 5.0)
    conv = None
    if args.convergence is not None:
        from cranksynth.rod.modal import max_modes

        # the most modes the design's own family has (the exact and the distributed rod 8)
        top = check_int("--convergence", args.convergence, 2, max_modes(design))
        conv = tuple(range(1, top + 1))
    check_int("--samples", args.samples, 2, 2000)
    for k in args.orders:
        check_int("--orders", k, 1, 100)
    cb, mc, data = modal_result(design, scales, (lo, hi), orders=tuple(args.orders), samples=args.samples,
                                modes_shown=args.show_modes, convergence=conv, near=args.near)
    if args.json:
        files.write_json(args.json, data)
    if args.plot:
        from cranksynth.plotting import plot_campbell

        files.save_figure(plot_campbell(cb, rpm=scales, modelled=design.modes), args.plot, dpi=120)
    if not args.quiet and args.json != "-":
        print(f"model: {design.model_name}" + (" (the modes the Campbell diagram shows; --modes sets them)"
                                               if design.variant == "exact" else ""))
        print("\n".join(_modal_lines(data, scales is not None)))
    return 0


def _modal_lines(data: dict, si: bool) -> list[str]:
    n = data["model_modes"]
    hz = data.get("at_rest_hz")
    freqs = ", ".join(f"{w:.6g}" + (f" ({hz[i]:.4g} Hz)" if hz else "")
                      for i, w in enumerate(data["at_rest"]))
    lo, hi = data["omega_range"]
    rng = f"Omega {lo:g}..{hi:g}" + (f" ({data['rpm_range'][0]:.0f}..{data['rpm_range'][1]:.0f} rpm)"
                                     if si else "")
    what = "natural frequencies at rest (in omega_1t)"
    if data.get("at_rest_axial") is not None:
        hz_a = data.get("at_rest_axial_hz")
        axial = ", ".join(f"{w:.6g}" + (f" ({hz_a[i]:.4g} Hz)" if hz_a else "")
                          for i, w in enumerate(data["at_rest_axial"]))
        what = "transverse natural frequencies at rest (in omega_1t)"
        freqs += f"; axial: {axial}"
    out = [f"{what}: {freqs}; the model has {n} mode"
           + ("s" if n > 1 else ""),
           f"crank-order crossings k Omega = omega_j over {rng}:"]
    for c in data["crossings"]:
        rpm = f" = {c['rpm']:.1f} rpm" if c.get("rpm") is not None else ""
        miss = "" if c["modelled"] else f"   (mode {c['mode']} is not in the model: --modes {c['mode']})"
        out.append(f"  order {c['order']} x mode {c['mode']}: Omega {c['omega']:.6f}{rpm}{miss}")
    if not data["crossings"]:
        out.append("  (none in the range)")
    conv = data.get("convergence")
    if conv:
        out += _convergence_lines(conv, si)
    return out


def _convergence_lines(conv: dict, si: bool) -> list[str]:
    """The special points (and widths) per N, as the API's ModalConvergence has them; the rpm
    beside each Omega for an SI rod."""
    ns = conv["modes"]
    lo, hi = conv["omega"]
    what = ("distributed rod, its own model discretized for N = " if conv.get("model") == "distributed"
            else "Galerkin rod, N = ")
    out = [f"modal convergence ({what}" + ", ".join(map(str, ns)) + f" modes; Omega {lo:g}..{hi:g}): "
           + ("Omega (rpm)" if si else "Omega") + " of each special point"]
    cw = 24 if si else 14

    def cell(w, rpm) -> str:
        if w is None:
            return f"{'-':>{cw}}"
        return f"{w:14.8f}" + (f" ({rpm:7.1f})" if si and rpm is not None else "")

    out.append("  " + f"{'point':<8}" + "".join(f"{'N=' + str(m):>{cw}}" for m in ns))
    for row in conv["rows"]:
        rpm = row.get("rpm") or {}
        out.append(f"  {row['label']:<8}" + "".join(cell(row["omega"][str(m)], rpm.get(str(m))) for m in ns))
    widths = conv.get("widths") or {}
    if any(widths.values()):
        w_rpm = conv.get("width_rpm") or {}
        cells = []
        for m in ns:
            w = widths.get(str(m))
            if not w:
                cells.append(f"{'-':>{cw}}")
                continue
            # an end beyond the search range: the width is a lower bound
            mark = ">=" if w.get("status") == "bound" else ""
            r = w_rpm.get(str(m)) if si else None
            txt = f"{mark}{w['width']:.8f}" + ("" if r is None else f" ({r:.1f})")
            cells.append(f"{txt:>{cw}}")
        out.append("  width  " + "".join(cells))
    for p in conv["new_points"]:
        out.append(f"  {p['label']} at Omega {p['omega']:.6f} appears only with more modes")
    return out


def register(p: argparse.ArgumentParser) -> None:
    add_design_flags(p)
    add_omega_flags(p, nargs=2)
    p.add_argument("--orders", type=int, nargs="+", default=[1, 2, 3, 4], metavar="K",
                   help="crank orders k of the lines k Omega [1 2 3 4]")
    p.add_argument("--samples", type=int, default=60, help="speeds of the Campbell diagram, 2..2000 [60]")
    p.add_argument("--show-modes", type=int, default=None, metavar="N",
                   help="modes drawn, at least the model's [one more than the model's], so crossings "
                        "with a mode the model leaves out are named")
    p.add_argument("--convergence", type=int, default=None, metavar="N",
                   help=f"also compare the special points and the instability width for N = 1..N "
                        f"modes of the design's own rod (one frequency response per N): the exact rod "
                        f"2..{EXACT_MAX_MODES}, the dissertation's forms as Galerkin modes "
                        f"2..{MAX_MODES}, the distributed rod its own model discretized for N modes "
                        f"(2..{DISTRIBUTED_MAX_MODES}; seconds per response point: give a narrow "
                        "--omega band)")
    p.add_argument("--near", type=float, default=2.0,
                   help="a speed inside the principal parametric interval, for the widths [2.0]")
    add_output_flags(p)
