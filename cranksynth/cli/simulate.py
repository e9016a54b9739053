"""`cranksynth simulate`: the rod's equations integrated in time."""

from __future__ import annotations

import argparse

import numpy as np

from cranksynth import files
from cranksynth.cli.common import add_omega_flags, add_output_flags
from cranksynth.cli.design_flags import add_design_flags, design_at_speed
from cranksynth.errors import ParameterError

#: The command's name, its help line and the examples of its --help.
NAME = "simulate"
HELP = "integrate the rod's equations in time"
EXAMPLES = ["cranksynth simulate --S 0.5 --xi 0.01 --mu2 0.02 --omega 0.5 --t-end 400 --json -",
            "cranksynth simulate --physical rod.toml --rpm 1200 --plot v.png"]


def run(args: argparse.Namespace) -> int:
    from cranksynth.core.simulate import simulate

    design, _, omega, model = design_at_speed(args)
    n = design.model.n
    if args.x0 is not None:
        if args.v0 or args.vdot0:
            raise ParameterError("--x0", args.x0, "not combined with --v0/--vdot0")
        if len(args.x0) != n:
            raise ParameterError("--x0", args.x0, f"{n} values (the model's states "
                                 f"{', '.join(design.model.state_names)})")
    elif n != 2 and (args.v0 or args.vdot0):
        raise ParameterError("--v0", args.v0, f"0 with --modes > 1 or --eta (give the {n} states with --x0)")
    tr = simulate(design, omega, t_end=args.t_end, v0=args.v0, vdot0=args.vdot0, x0=args.x0)
    if args.json:
        files.write_json(args.json, {"design": design.as_dict(), "model": model, "omega": omega,
                                   "t": tr.t, "v": tr.v, "vdot": tr.vdot})
    if args.plot:
        from cranksynth.plotting import plot_trajectory

        files.save_figure(plot_trajectory(tr), args.plot, dpi=120)
    if not args.quiet and args.json != "-":
        print(model["line"])
        print(f"simulated t in [0, {args.t_end:g}] at Omega={omega:.6g}: "
              f"max|v| over the last period = {np.abs(tr.last_periods(1).v).max():.6e}")
    return 0


def register(p: argparse.ArgumentParser) -> None:
    add_design_flags(p)
    add_omega_flags(p, nargs=1)
    p.add_argument("--t-end", type=float, default=400.0, help="final dimensionless time [400]")
    p.add_argument("--v0", type=float, default=0.0, help="initial deflection [0]")
    p.add_argument("--vdot0", type=float, default=0.0, help="initial velocity [0]")
    p.add_argument("--x0", type=float, nargs="+", default=None, metavar="X",
                   help="the whole initial state (modal amplitudes then their rates, for --modes > 1)")
    add_output_flags(p)
