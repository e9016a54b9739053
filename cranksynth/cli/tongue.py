"""`cranksynth tongue`: the instability tongue, a PD curve in (Omega, parameter), and the
interval's width.
"""

from __future__ import annotations

import argparse
import sys

from cranksynth import files
from cranksynth.cli.common import add_omega_flags, add_output_flags, check_outputs, omega_from_args
from cranksynth.cli.design_flags import add_design_flags, chosen_model, design_from_args

#: The command's name, its help line and the examples of its --help.
NAME = "tongue"
HELP = "instability tongue: the PD curve in (Omega, parameter) and the interval width"
EXAMPLES = ["cranksynth tongue --case 5 --range 0 0.03 --plot tongue.png",
            "cranksynth tongue --physical rod.toml --param S --range 0 1.5 --json tongue.json",
            "cranksynth tongue --case 5 --eta 0.005 --alpha2 3.1 --range 0.0099 0.0101   # distributed"]


#: Default step limit of each direction of a tongue's PD curve: the engine's (TongueOptions)
#: for the rod ODEs; for the distributed rod, whose curve costs seconds a step (docs/distributed.md
#: 8.4), a limit that keeps the default run to minutes.
TONGUE_MAX_STEPS = 2000


TONGUE_MAX_STEPS_DISTRIBUTED = 25


class _CurveProgress:
    """Progress of a PD curve on a terminal's stderr: steps taken of the limit, Omega, seconds."""

    def __init__(self, args: argparse.Namespace, what: str, limit: int) -> None:
        import time

        self.on = not args.quiet and sys.stderr.isatty()
        self.what, self.limit, self.steps, self.t0, self.clock = what, limit, 0, time.perf_counter(), time
        if self.on:
            sys.stderr.write(f"\r{what}: locating the period doublings ...")
            sys.stderr.flush()

    def __call__(self, omega: float) -> None:
        self.steps += 1
        if self.on:
            sec = self.clock.perf_counter() - self.t0
            sys.stderr.write(f"\r{self.what}: step {self.steps} (at most {self.limit} each way), "
                             f"Omega = {omega:.5f}, {sec:.0f} s   ")
            sys.stderr.flush()

    def end(self) -> None:
        if self.on:
            sys.stderr.write("\r" + " " * 78 + "\r")
            sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    from cranksynth.study.commands import check_tongue_args, tongue_result

    check_outputs(args)
    rod_flags = design_from_args(args)
    design, scales = rod_flags.design, rod_flags.scales
    par = args.param
    given = args.omega is not None or args.rpm is not None
    om = omega_from_args(args, scales, single=False) if given else None
    steps = args.max_steps
    if steps is None:
        steps = TONGUE_MAX_STEPS_DISTRIBUTED if design.distributed else TONGUE_MAX_STEPS
    check_tongue_args(design, par, args.range, args.near, om, steps)      # bad input costs nothing
    # the mode count at the design, over the speeds of the instability (its interval lies
    # within 25 % of `near` for the rod's damping and xi <= 0.35)
    design, model = chosen_model(rod_flags, om or (0.75 * args.near, 1.25 * args.near),
                                 "" if om else f", at the design's {par}")
    cb = _CurveProgress(args, f"PD curve in (Omega, {par})", steps)
    try:
        iv, cv, data = tongue_result(design, scales, par, args.range, args.near, om, steps, progress=cb)
    finally:
        cb.end()
    data["model"] = model
    if args.json:
        files.write_json(args.json, data)
    if args.plot:
        from cranksynth.plotting import plot_tongue

        files.save_figure(plot_tongue(data, scales), args.plot, dpi=120)
    if not args.quiet and args.json != "-":
        print(model["line"])
        print("\n".join(_tongue_lines(data, par, getattr(design, par), iv, cv, scales is not None)))
    return 0


def _tongue_lines(data: dict, par: str, value: float, iv, cv, si: bool) -> list[str]:
    """The tongue's summary: what the curve covers of its bounds (complete only when every run
    ended at the bounds, checked from the runs), the interval at the design, the turning points."""
    t = data["tongue"]
    (b_lo, b_hi), (o_lo, o_hi) = t["bounds"], t["omega_bounds"]
    cov = t["covered"]
    (c_lo, c_hi), (w_lo, w_hi) = cov["values"], cov["omega"]
    rpm = f" ({cov['rpm'][0]:.1f}..{cov['rpm'][1]:.1f} rpm)" if si and cov["rpm"] else ""
    state = ("complete: each direction ended at the bounds" if t["complete"] else
             f"INCOMPLETE (at most {t['max_steps']} steps each way: --max-steps)")
    out = [f"PD curve in (Omega, {par}) from {data['start']}: {t['n_points']} points in "
           f"{t['wall_time']:.1f} s covering {par} {c_lo:.6g}..{c_hi:.6g}, Omega {w_lo:.6g}..{w_hi:.6g}{rpm} "
           f"of the bounds {par} [{b_lo:g}, {b_hi:g}], Omega [{o_lo:g}, {o_hi:g}]; {state}",
           f"  the runs: {cv.stop_detail}",
           f"  at {par}={value:g}: PD1 " + (f"{iv.pd1.omega:.8f}" if iv.pd1 else "-") + ", PD2 "
           + (f"{iv.pd2.omega:.8f}" if iv.pd2 else "-") + f", width {iv.width:.8f}"]
    for w, q in cv.turning_points:
        out.append(f"  turning point of the curve: {par} = {q:.8g} at Omega = {w:.8g}")
    if t["tip"] is not None and t["tip"]["located"]:
        tip = t["tip"]
        tip_si = "" if tip.get("rpm") is None else f" ({tip['rpm']:.1f} rpm)"
        if tip.get("crank_radius_mm") is not None:
            tip_si += f", a crank radius of {tip['crank_radius_mm']:.4g} mm"
        out.append(f"  tongue tip (located): {par} = {tip['value']:.10g} at Omega = "
                   f"{tip['omega']:.10g}{tip_si}")
    ivd = data["instability"]
    if si:
        e1 = f"{ivd['pd1']['rpm']:.1f}" if ivd["pd1"] else "-"
        e2 = f"{ivd['pd2']['rpm']:.1f}" if ivd["pd2"] else "-"
        for bnd in ivd["bounds"]:          # a bound stands in for an end beyond the range
            if bnd["end"] == "PD1":
                e1 = f"< {bnd['rpm']:.1f}"
            else:
                e2 = f"> {bnd['rpm']:.1f}"
        width = "" if ivd["width_rpm"] is None else (
            f", width {'>= ' if ivd['status'] == 'bound' else ''}{ivd['width_rpm']:.1f} rpm")
        out.append(f"  in rpm: PD1 {e1}, PD2 {e2}{width}")
    return out


def register(p: argparse.ArgumentParser) -> None:
    add_design_flags(p)
    p.add_argument("--param", default="xi",
                   help="the second parameter of the tongue, a parameter of the design's model [xi]")
    p.add_argument("--range", type=float, nargs=2, metavar=("LO", "HI"), default=None,
                   help="bounds of --param, 0 <= LO < HI inside its domain [0 .. 3 x its value: xi at most "
                        "0.99, the others at least 1; clipped to the domain, e.g. eta's (0, 0.2]]")
    p.add_argument("--near", type=float, default=2.0,
                   help="a speed inside the instability interval [2.0, the principal parametric resonance]")
    p.add_argument("--max-steps", type=int, default=None, metavar="N",
                   help=f"steps of each direction of the PD curve, 1..200000 [{TONGUE_MAX_STEPS}; the "
                        f"distributed rod: {TONGUE_MAX_STEPS_DISTRIBUTED}, its curve costs seconds a step]; "
                        "a curve stopped by it is reported incomplete")
    add_omega_flags(p, nargs=2)
    add_output_flags(p)
