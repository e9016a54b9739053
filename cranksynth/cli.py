"""cranksynth: the flexible connecting rod of a slider-crank, from the command line.

Exit status: 0 success, 1 numerical failure (:class:`ConvergenceError`, an
infeasible optimization, out of memory, a lost Dask scheduler), 2 bad input
(:class:`ParameterError`, malformed files, bad flags, refused output paths),
130 interrupted (Ctrl-C, at any moment: after it no output is written, even
when a library swallowed the KeyboardInterrupt).  Every error prints one
line, never a traceback; bad input is found before any computation starts.
(An unexpected exception, a bug, prints one line too and exits 70;
``CRANKSYNTH_TRACEBACK=1`` shows the traceback.)
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Callable, Sequence

import numpy as np

from cranksynth import files
from cranksynth._util import interrupt, outdir
from cranksynth.errors import ConvergenceError, ExecutionError, ParameterError, check_int
from cranksynth.rod.distributed_model import MAX_MODES as DISTRIBUTED_MAX_MODES
from cranksynth.rod.exact import MAX_MODES as EXACT_MAX_MODES
from cranksynth.rod.params import ALL_VARIANTS, DEFAULT_MODES, DISTRIBUTED, Design
from cranksynth.rod.reduced_model import MAX_MODES

#: Exit status after Ctrl-C (128 + SIGINT, the shell's convention).
EXIT_INTERRUPTED = 130

#: Exit status of an internal error (a bug): EX_SOFTWARE of sysexits.h.
EXIT_BUG = 70


class Interrupted(Exception):
    """Ctrl-C, with the one line to print (what was kept, how to resume)."""


EPILOG = """examples:
  cranksynth report --out report                 # the default study of a real rod, as a web page
  cranksynth report my_rod.toml --out my_report   # your rod (a study file with a [rod] table)
  cranksynth orbit --physical rod.toml --rpm 3000
  cranksynth response --case 5 --omega 0.3 3.0 --pd-branches --plot resp.png
  cranksynth optimize examples/band_design.toml --report out/band
  cranksynth <command> --help                     # each command's flags and examples
"""

#: Examples shown by each command's --help.
EXAMPLES = {
    "simulate": ["cranksynth simulate --S 0.5 --xi 0.01 --mu2 0.02 --omega 0.5 --t-end 400 --json -",
                 "cranksynth simulate --physical rod.toml --rpm 1200 --plot v.png"],
    "orbit": ["cranksynth orbit --case 5 --omega 1.5 --plot orbit.png",
              "cranksynth orbit --physical rod.toml --rpm 3000          # rpm, mm and MPa printed too",
              "cranksynth orbit --case 5 --omega 0.95 --k 2 --json orbit.json",
              "cranksynth orbit --case 5 --eta 0.02 --alpha2 3.1 --omega 1.5   # the distributed rod"],
    "response": ["cranksynth response --case 5 --omega 0.3 3.0 --pd-branches --json r.json --plot r.png",
                 "cranksynth response --physical rod.toml --rpm 700 6700 --csv resp.csv",
                 "cranksynth response --S 0.2 --xi 0.05 --mu2 0.02 --omega 0.8 1.2"],
    "tongue": ["cranksynth tongue --case 5 --range 0 0.03 --plot tongue.png",
               "cranksynth tongue --physical rod.toml --param S --range 0 1.5 --json tongue.json",
               "cranksynth tongue --case 5 --eta 0.005 --alpha2 3.1 --range 0.0099 0.0101   # distributed"],
    "optimize": ["cranksynth optimize examples/superharmonic_third.toml        # global search (1 variable)",
                 "cranksynth optimize examples/band_design.toml --report out/band",
                 "cranksynth optimize problem.toml --method scp --no-certify --json -"],
    "report": ["cranksynth report --out report",
               "cranksynth report my_rod.toml --out my_report",
               "cranksynth report examples/band_design.toml --out band_report   # a design problem"],
    "reproduce": ["cranksynth reproduce --list", "cranksynth reproduce table_6_2 --out /tmp/studies",
                  "cranksynth reproduce all"],
    "modal": ["cranksynth modal --physical rod.toml --rpm 500 8000 --plot campbell.png",
              "cranksynth modal --case 5 --omega 0.3 5 --convergence 4 --json modal.json",
              "cranksynth modal --physical rod.toml --variant distributed   # transverse and axial, in Hz",
              "cranksynth modal --case 5 --eta 0.01 --alpha2 3.1 --omega 1.78 1.86 --convergence 2"],
    "tolerance": ["cranksynth tolerance --physical rod.toml --rpm 3000 --tol m_slider=2g --tol r=0.02mm "
                  "--n 1000 --limit stress_MPa<=130 --report tol",
                  "cranksynth tolerance --tol S=5% --tol mu2=0.002 --n 200 --serial --json tol.json"],
    "sweep": ["cranksynth sweep --case 5 --omega 0.5 --grid S=0:1:21 --json sweep.json",
              "cranksynth sweep --omega 0.5 --montecarlo 200 --tol S=0.05 --tol mu2=0.002 --out mc.jsonl"],
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (argparse's convention too)
        self.exit(2, f"cranksynth: error: {message}\n")


def add_design_flags(p: argparse.ArgumentParser) -> None:
    """The design flags every subcommand shares."""
    g = p.add_argument_group("design (dimensionless, or --physical)")
    g.add_argument("--S", type=float, default=None, help="mass ratio m_slider/(rho A L), >= 0 [0.5]")
    g.add_argument("--xi", type=float, default=None, help="length ratio r/L in (0, 0.95] [0.01]")
    g.add_argument("--mu2", type=float, default=None,
                   help="internal damping (the first mode's damping ratio) in [0, 1] [0.02]")
    g.add_argument("--mu3", type=float, default=None, help="bearing friction, >= 0 [0]")
    g.add_argument("--mu4", type=float, default=None, help="slider friction, >= 0 [0]")
    g.add_argument("--variant", choices=ALL_VARIANTS, default=None,
                   help="the rod equation: the reduced exact rod (the default; docs/exact.md), "
                        "the dissertation's (4.21) as printed, consistent with (4.20), the Galerkin "
                        "projection of (4.14), or the chapter-2 distributed rod (default with --eta; "
                        "with --physical: the rod file's section, model = \"distributed\")")
    g.add_argument("--modes", type=int, default=None, metavar="N",
                   help="flexural modes sin(n pi x), n = 1..N: 1..8 for the exact rod [chosen by "
                        "convergence over the command's speeds: the smallest N that N + 1 and N + 2 "
                        f"modes leave unchanged to 1e-4], 1..{MAX_MODES} for --variant galerkin [1], "
                        "1 for printed and consistent (the distributed rod: the modes it resolves, 1..8)")
    g.add_argument("--eta", type=float, default=None,
                   help="slenderness sqrt(I/A)/L in (0, 0.2]: the chapter-2 distributed rod (shear, "
                        "rotary and axial inertia; docs/distributed.md); needs --alpha2")
    g.add_argument("--alpha2", type=float, default=None,
                   help="shear flexibility E/(k' G) > 0 of the distributed rod (3.06 for a steel rectangle)")
    g.add_argument("--alpha3", type=float, default=None,
                   help="rotary inertia J/(rho I) > 0 of the distributed rod [1, a uniform rod]")
    g.add_argument("--physical", metavar="ROD.toml", default=None,
                   help="SI description of the rod (keys L r E I A rho m_slider "
                        "[mu_c mu_b mu_s c allowable]; the distributed rod: model = \"distributed\" "
                        "[G nu shear_coefficient J]); speeds may then be given with --rpm, and "
                        "results come in rpm, mm and MPa too")
    g.add_argument("--case", type=int, default=None, metavar="N",
                   help="start from case N (1..27) of the dissertation's Table 6.1, on its equation "
                        "(4.21) as printed unless --variant, --modes or --eta is given (as "
                        "cranksynth.case); "
                        "--S/--xi/--mu2/--mu3/--mu4 given as well override it")


DEFAULT_DESIGN = {"S": 0.5, "xi": 0.01, "mu2": 0.02, "mu3": 0.0, "mu4": 0.0}


#: The distributed rod's flags (the fields of Design they set).
DISTRIBUTED_FLAGS = ("eta", "alpha2", "alpha3")


def design_from_args(args: argparse.Namespace, distributed: str | None = ""):
    """Build (Design, Scales or None) from the shared flags.

    ``distributed``: "" if the command runs the distributed rod, else why it does not
    (a ParameterError naming --eta, --variant or the rod file's model then refuses it).
    """
    flags = {k: getattr(args, k) for k in DEFAULT_DESIGN}
    dist = {k: getattr(args, k, None) for k in DISTRIBUTED_FLAGS}
    variant = args.variant
    modes = None if args.modes is None else check_int("--modes", args.modes, 1, MAX_MODES)
    case_n = getattr(args, "case", None)
    if distributed:
        for k, v in dist.items():
            if v is not None:
                raise ParameterError(f"--{k}", v, f"no --{k} here: {distributed}")
        if variant == DISTRIBUTED:
            raise ParameterError("--variant", variant, f"not {DISTRIBUTED!r} here: {distributed}")
    if args.physical is not None:
        if any(v is not None for v in flags.values()):
            raise ParameterError("--physical", args.physical,
                                 "not combined with --S/--xi/--mu2/--mu3/--mu4")
        given = next((k for k, v in dist.items() if v is not None), None)
        if given is not None:
            raise ParameterError(f"--{given}", dist[given], "not combined with --physical (the rod file "
                                 "gives the section: model = \"distributed\" and G or nu, "
                                 "shear_coefficient, J)")
        if case_n is not None:
            raise ParameterError("--case", case_n, "not combined with --physical")
        from cranksynth.study import load_rod_file

        design, scales = load_rod_file(args.physical, variant=variant, name="--physical", modes=modes)
        if distributed and design.distributed:
            raise ParameterError("model", DISTRIBUTED, f"a rod file without model = \"distributed\" "
                                 f"here: {distributed}")
        return design, scales
    base, variant = _case_base(case_n, variant, modes, dist["eta"] is not None)
    vals = {k: (base[k] if v is None else v) for k, v in flags.items()}
    if dist["eta"] is not None or variant == DISTRIBUTED:
        return _distributed_design(vals, dist, variant, modes), None
    given = next((k for k, v in dist.items() if v is not None), None)
    if given is not None:
        raise ParameterError(f"--{given}", dist[given], "only with --eta (the distributed rod)")
    if modes is not None and modes > 1 and variant not in (None, "galerkin", "exact"):
        raise ParameterError("--variant", variant, "galerkin, exact (or no --variant) with --modes > 1")
    return _flag_design(vals, variant, modes), None


def _case_base(case_n: int | None, variant: str | None, modes: int | None,
               eta: bool) -> tuple[dict, str | None]:
    """The design values of --case (the default design without it) and the variant: a case
    names the dissertation's computation, so its equation as cranksynth.case has it (printed)
    unless --variant, --modes or --eta (the distributed rod of the case's parameters) is given."""
    if case_n is None:
        return DEFAULT_DESIGN, variant
    from cranksynth.rod.cases import TABLE_6_1

    if case_n not in TABLE_6_1:
        raise ParameterError("--case", case_n, f"an integer 1..{max(TABLE_6_1)} (Table 6.1)")
    base = dict(zip(("xi", "S", "mu2", "mu3", "mu4"), TABLE_6_1[case_n], strict=True))
    return base, ("printed" if variant is None and modes is None and not eta else variant)


def _flag_design(vals: dict, variant: str | None, modes: int | None) -> Design:
    """The rod of the dimensionless flags; --modes and --variant named as flags."""
    try:
        return Design(**vals, variant=variant, modes=modes)
    except ParameterError as exc:
        if exc.name in ("modes", "variant"):
            raise ParameterError(f"--{exc.name}", exc.value, exc.allowed, exc.why) from None
        raise


def _modes_given(args: argparse.Namespace) -> bool:
    """Whether the command line or the rod file fixes the mode count."""
    if args.modes is not None:
        return True
    if getattr(args, "physical", None) is None:
        return False
    from cranksynth.study import read_rod_file

    return read_rod_file(args.physical, "--physical")[3] is not None


def chosen_model(args: argparse.Namespace, design: Design, omega, what: str = "") -> tuple[Design, dict]:
    """The design a command runs and the record of its model (``line``: what the output says).

    The exact rod without a mode count (no --modes, none in the rod file) takes the N that
    :func:`cranksynth.rod.modal.mode_count` chooses over the command's speed or range ``omega``
    (one more odd and even mode leave max|v|/L and every special point unchanged to 1e-4); a
    design whose modes are given, and the other variants, run as given.  ``what`` says where
    the range comes from when it is not the command's own speeds.
    """
    if design.variant != "exact" or _modes_given(args):
        given = " (modes as given)" if design.variant == "exact" else ""
        return design, {"model": design.variant, "modes": design.modes,
                        "line": f"model: {design.model_name}{given}"}
    from cranksynth.rod.modal import mode_count

    mc = mode_count(design, omega)
    record = mc.as_dict()
    record["line"] = f"model: {mc.summary()}{what}"
    return mc.design, record


def model_line(design: Design, what: str) -> str:
    """The model line of a command that runs many designs (sweep, tolerance, optimize): the exact
    rod's mode count is the Design's (DEFAULT_MODES unless given), not chosen by convergence for
    each of ``what``."""
    line = f"model: {design.model_name}"
    if design.variant == "exact":
        line += f" (not chosen by convergence for each of the {what}: --modes sets it)"
    return line


def _distributed_design(vals: dict, dist: dict, variant: str | None, modes: int | None) -> Design:
    """The distributed rod of the flags; its fields' errors named as the flags."""
    if dist["eta"] is None:
        raise ParameterError("--eta", None, "a slenderness sqrt(I/A)/L in (0, 0.2] with --variant "
                             f"{DISTRIBUTED}")
    if dist["alpha2"] is None:
        raise ParameterError("--alpha2", None, "a shear flexibility E/(k' G) in (0, 100] with --eta "
                             "(3.06 for a steel rectangle)")
    kw = {k: v for k, v in dist.items() if v is not None}
    try:
        return Design(**vals, **kw, variant=variant, modes=modes)
    except ParameterError as exc:
        if exc.name in (*DISTRIBUTED_FLAGS, "modes", "variant"):
            raise ParameterError(f"--{exc.name}", exc.value, exc.allowed, exc.why) from None
        raise


def omega_from_args(args: argparse.Namespace, scales, single: bool) -> float | tuple[float, float]:
    """Resolve --omega (dimensionless) or --rpm (needs --physical), not both."""
    vals = args.omega
    if getattr(args, "rpm", None) is not None:
        if args.omega is not None:
            raise ParameterError("--rpm", args.rpm, "not combined with --omega (give the speed once)")
        if scales is None:
            raise ParameterError("--rpm", args.rpm, "only with --physical (omega_1t is needed)")
        vals = [scales.omega_from_rpm(r) for r in args.rpm]
    if vals is None:
        raise ParameterError("--omega", None, "a value (or LO HI) > 0")
    if single:
        if len(vals) != 1:
            raise ParameterError("--omega", vals, "exactly one value here")
        return float(vals[0])
    if len(vals) != 2:
        raise ParameterError("--omega", vals, "two values LO HI here")
    lo, hi = float(vals[0]), float(vals[1])
    # checked here, before a command chooses its mode count over the range (orbits to compute)
    if not 0.0 < lo < hi < float("inf"):
        name = "--rpm" if getattr(args, "rpm", None) is not None else "--omega"
        raise ParameterError(name, " ".join(f"{v:g}" for v in (args.rpm if name == "--rpm" else vals)),
                             "two speeds LO HI with 0 < LO < HI")
    return lo, hi


def add_output_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", metavar="PATH", default=None, help="write results as JSON ('-' = stdout)")
    p.add_argument("--plot", metavar="PATH", default=None,
                   help="write a figure; the format is the suffix (png, pdf, svg, ...)")
    p.add_argument("--quiet", action="store_true", help="no progress or summary output")


def check_outputs(args: argparse.Namespace) -> None:
    """Check the output paths of a command before its computation: a refused path
    or an unknown figure format costs nothing."""
    if getattr(args, "json", None) is not None:
        outdir.check_output_file(args.json, "--json")
    if getattr(args, "csv", None) is not None:
        outdir.check_output_file(args.csv, "--csv")
        if args.csv == "-" and getattr(args, "json", None) == "-":
            raise ParameterError("--csv", "-", "a file when --json goes to stdout (one of them only)")
    if getattr(args, "plot", None) is not None:
        outdir.check_output_file(args.plot, "--plot", stdout_ok=False)
        files.check_figure_format(args.plot, "--plot")


def add_omega_flags(p: argparse.ArgumentParser, nargs: str | int = "+") -> None:
    what = {1: ("W", "one value"), 2: (("LO", "HI"), "LO HI, a range")}.get(nargs,
                                                                          ("W", "one value, or LO HI"))
    p.add_argument("--omega", type=float, nargs=nargs, default=None, metavar=what[0],
                   help=f"frequency ratio Omega = crank speed / first flexural frequency ({what[1]})")
    p.add_argument("--rpm", type=float, nargs=nargs, default=None, metavar=what[0],
                   help=f"crank speed in rev/min instead of --omega ({what[1]}; needs --physical)")


def _cmd_simulate(args: argparse.Namespace) -> int:
    from cranksynth.core.simulate import simulate

    check_outputs(args)
    design, scales = design_from_args(args)
    omega = omega_from_args(args, scales, single=True)
    design, model = chosen_model(args, design, omega)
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


COMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None], Callable]] = {}


def _register_simulate(p: argparse.ArgumentParser) -> None:
    add_design_flags(p)
    add_omega_flags(p, nargs=1)
    p.add_argument("--t-end", type=float, default=400.0, help="final dimensionless time [400]")
    p.add_argument("--v0", type=float, default=0.0, help="initial deflection [0]")
    p.add_argument("--vdot0", type=float, default=0.0, help="initial velocity [0]")
    p.add_argument("--x0", type=float, nargs="+", default=None, metavar="X",
                   help="the whole initial state (modal amplitudes then their rates, for --modes > 1)")
    add_output_flags(p)


COMMANDS["simulate"] = ("integrate the rod's equations in time", _register_simulate, _cmd_simulate)


# ---------------------------------------------------------------------------
# orbit and response
# ---------------------------------------------------------------------------


def _fmt_mult(mu) -> str:
    mu = complex(mu)
    if abs(mu.imag) < 1e-12 * max(1.0, abs(mu)):
        return f"{mu.real:+.8f}"
    return f"{mu.real:+.6f}{mu.imag:+.6f}j (|mu|={abs(mu):.6f})"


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


def _cmd_orbit(args: argparse.Namespace) -> int:
    from cranksynth.study.commands import orbit_result

    check_outputs(args)
    design, scales = design_from_args(args)
    omega = omega_from_args(args, scales, single=True)
    design, model = chosen_model(args, design, omega)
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
        return ", ".join(_fmt_mult(m) for m in mults)
    order = np.argsort(-np.abs(mults), kind="stable")
    head, rest = mults[order[:SHOWN_MULTIPLIERS]], mults[order[SHOWN_MULTIPLIERS:]]
    return (", ".join(_fmt_mult(m) for m in head)
            + f", and {len(rest)} more of modulus <= {np.abs(rest).max():.2e}")


def _validity_line(ratio: float, bound: float, what: str = "max|v|/L") -> str:
    return (f"  note: {what} = {ratio:.3g} exceeds the model's validity bound {bound:g} (a few % of L): "
            "the rod resonates badly; the amplitude and stress are not predictions")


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
            return out + ([_validity_line(data["amplitude"], data["validity"])]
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
        out.append(_validity_line(data["amplitude"], data["validity"]))
    return out


def _register_orbit(p: argparse.ArgumentParser) -> None:
    add_design_flags(p)
    add_omega_flags(p, nargs=1)
    p.add_argument("--k", type=int, default=None,
                   help="period multiple: solve for period k 2 pi/Omega [1; 2 with a four-stroke, "
                        "720 deg slider force]")
    add_output_flags(p)


COMMANDS["orbit"] = ("periodic steady state at one speed, with Floquet multipliers",
                     _register_orbit, _cmd_orbit)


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
                    + ", ".join(_fmt_mult(m) for m in sp.multipliers))
    if not br.special_points:
        rows.append(f"{indent}(no special points)")
    return rows


def _cmd_response(args: argparse.Namespace) -> int:
    from cranksynth.study.commands import response_result

    check_outputs(args)
    design, scales = design_from_args(args)
    lo, hi = omega_from_args(args, scales, single=False)
    check_int("--pd-max-steps", args.pd_max_steps, 1)
    design, model = chosen_model(args, design, (lo, hi))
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
            print(_validity_line(w["max_amplitude"], data["validity"], f"{w['branch']} max|v|/L")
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


def _register_response(p: argparse.ArgumentParser) -> None:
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


COMMANDS["response"] = ("frequency response over an Omega range: LP/PD/NS points, stability",
                        _register_response, _cmd_response)


def _parse_assignments(flag: str, specs: Sequence[str] | None) -> list[tuple[str, str]]:
    out = []
    for spec in specs or ():
        name, sep, value = spec.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise ParameterError(flag, spec, "NAME=VALUE")
        out.append((name.strip(), value.strip()))
    return out


def _grid_axis(spec: str, value: str) -> tuple[int, Callable[[], list[float]]]:
    """``LO:HI:N`` (N points, ends included) or ``V1,V2,...``: (number of points, builder).

    The points are built only once the size of the whole grid is known to be
    within the cap (a grid of 10^8 points is refused before it is allocated).
    """
    bad = ParameterError("--grid", spec, "NAME=LO:HI:N or NAME=V1,V2,... (finite numbers, N an integer >= 1)")
    try:
        if ":" in value:
            lo, hi, n = value.split(":")
            lo, hi, n = float(lo), float(hi), int(n)
            if n < 1 or not (np.isfinite(lo) and np.isfinite(hi)):
                raise ValueError
            return n, lambda: [float(x) for x in np.linspace(lo, hi, n)]
        vals = [float(x) for x in value.split(",")]
        if not all(np.isfinite(vals)):
            raise ValueError
        return len(vals), lambda: vals
    except ValueError:
        raise bad from None


@contextlib.contextmanager
def _sweep_interrupt(out: str | None, n: int, what: str = "items"):
    """Ctrl-C or a lost scheduler during a sweep: one line saying what the log keeps; an
    unreachable scheduler named as the flag that gave it."""
    try:
        yield
    except ParameterError as exc:
        if exc.name == "scheduler":
            raise ParameterError("--scheduler", exc.value, exc.allowed, exc.why) from None
        raise
    except ExecutionError as exc:
        if out is None:
            raise
        raise ExecutionError(f"{exc}; {out} keeps the {_kept(out)} finished of {n} {what}: run the same "
                             "command again to resume") from None
    except KeyboardInterrupt:
        if out is None:
            raise Interrupted("interrupted; nothing was kept (give --out PATH.jsonl to keep finished "
                              f"{what} and resume)") from None
        raise Interrupted(f"interrupted; {out} keeps the {_kept(out)} finished of {n} {what}: "
                          "run the same command again to resume") from None


def _kept(out: str) -> int:
    """Items a sweep log holds (0 if it cannot be read)."""
    from cranksynth.analysis.sweep import read_sweep

    try:
        return len(read_sweep(out).values)
    except ParameterError:
        return 0


def _sweep_task(sw, args: argparse.Namespace, scales):
    """The sweep's Task from --task, --param and --omega/--rpm."""
    import json

    params: dict = {}
    for key, raw in _parse_assignments("--param", args.param):
        try:
            params[key] = json.loads(raw)
        except ValueError:
            params[key] = raw
    if args.omega is not None or args.rpm is not None:
        n = len(args.omega if args.omega is not None else args.rpm)
        params["omega"] = omega_from_args(args, scales, single=n == 1)
    return sw.Task(args.task, params)


def _montecarlo_designs(sw, args: argparse.Namespace, base, tols, max_items: int) -> list:
    tol = {}
    for name, val in tols:
        try:
            tol[name] = float(val)
        except ValueError:
            raise ParameterError("--tol", f"{name}={val}", "NAME=TOL with a number") from None
    sw.check_sweep_size(args.montecarlo, max_items, "--montecarlo", args.montecarlo, args.workers,
                        "a smaller --montecarlo N")
    return sw.tolerance_designs(base, tol, n=args.montecarlo, seed=args.seed,
                                distribution=args.distribution, max_items=max_items)


def _grid_designs(sw, args: argparse.Namespace, base, axes, max_items: int) -> list:
    names = [g[0] for g in axes]
    dup = next((x for x in names if names.count(x) > 1), None)
    if dup:
        raise ParameterError("--grid", dup, "each parameter once")
    total = 1
    for _, n, _ in axes:
        total *= n
    sw.check_sweep_size(total, max_items, "--grid", " ".join(args.grid), args.workers,
                        "fewer points (N in NAME=LO:HI:N)")
    return sw.grid_designs(base, {name: make() for name, _, make in axes}, max_items=max_items)


def _sweep_designs(sw, args: argparse.Namespace, base, max_items: int) -> list:
    """The designs of --grid axes or of --montecarlo N --tol ... (sizes checked first)."""
    axes = [(name, *_grid_axis(f"{name}={val}", val))
            for name, val in _parse_assignments("--grid", args.grid)]
    tols = _parse_assignments("--tol", args.tol)
    if args.montecarlo is not None:
        if axes:
            raise ParameterError("--montecarlo", args.montecarlo, "not combined with --grid")
        if not tols:
            raise ParameterError("--tol", None, "at least one NAME=TOL with --montecarlo")
        return _montecarlo_designs(sw, args, base, tols, max_items)
    if tols:
        raise ParameterError("--tol", tols[0][0], "only with --montecarlo N")
    if axes:
        return _grid_designs(sw, args, base, axes, max_items)
    raise ParameterError("--grid", None, "at least one --grid NAME=LO:HI:N, or --montecarlo N --tol ...")


def _check_sweep_flags(sw, args: argparse.Namespace) -> int:
    """Output paths and counts checked before anything runs; returns the item cap."""
    if args.json is not None:
        outdir.check_output_file(args.json, "--json")
    if args.out is not None:
        outdir.check_output_file(args.out, "--out", stdout_ok=False)
    max_items = sw.MAX_ITEMS if args.max_items is None else check_int("--max-items", args.max_items, 1)
    if args.workers is not None:
        check_int("--workers", args.workers, 1, sw.max_workers())
    if args.seed is not None:
        check_int("--seed", args.seed, 0)
    return max_items


def _executor(args: argparse.Namespace) -> str:
    if args.serial and args.scheduler:
        raise ParameterError("--serial", True, "not combined with --scheduler")
    if args.scheduler is not None and ":" not in args.scheduler:
        raise ParameterError("--scheduler", args.scheduler, "a dask scheduler address like tcp://host:8786")
    if args.scheduler is not None:
        _quiet_dask()
    return "serial" if args.serial else (args.scheduler or "local")


def _quiet_dask() -> None:
    """distributed logs a lost scheduler as tracebacks on stderr; the command's one line says
    it instead (distributed sets its loggers' levels when imported: it is imported first)."""
    import logging

    with contextlib.suppress(ImportError):
        import distributed  # noqa: F401
    for name in [n for n in logging.root.manager.loggerDict if n.split(".")[0] in ("distributed", "tornado")]:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    for name in ("distributed", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def _connect_timeout(args: argparse.Namespace) -> float:
    """--connect-timeout checked (seconds in (0, 3600])."""
    from cranksynth.analysis.sweep.backends import SCHEDULER_TIMEOUT

    if args.connect_timeout is None:
        return SCHEDULER_TIMEOUT
    t = args.connect_timeout
    if not (np.isfinite(t) and 0.0 < t <= 3600.0):
        raise ParameterError("--connect-timeout", t, "seconds in (0, 3600]")
    return float(t)


def _add_connect_timeout(g: argparse._ArgumentGroup) -> None:
    g.add_argument("--connect-timeout", type=float, default=None, metavar="S",
                   help="seconds the --scheduler address has to answer [10]")


def _cmd_sweep(args: argparse.Namespace) -> int:
    import importlib

    # cranksynth.analysis.sweep (the attribute) is the function; the module is needed here
    sw = importlib.import_module("cranksynth.analysis.sweep")

    if args.list_tasks:
        for name, doc in sw.available_tasks().items():
            print(f"{name}: {doc}")
        return 0
    max_items = _check_sweep_flags(sw, args)
    base, scales = design_from_args(args)
    task = _sweep_task(sw, args, scales)
    designs = _sweep_designs(sw, args, base, max_items)
    executor = _executor(args)
    chunk = None if args.chunk is None else check_int("--chunk", args.chunk, 1, 10**4)
    opts = sw.SweepOptions(workers=args.workers, max_items=max_items, chunk=chunk,
                           connect_timeout=_connect_timeout(args))
    with _sweep_interrupt(args.out, len(designs)):
        res = sw.sweep(designs, task, executor=executor, out=args.out, progress=not args.quiet, options=opts)
    if args.json:
        files.write_json(args.json, res.as_dict())
    pv = res.provenance
    if not args.quiet and args.json != "-":
        where = f" -> {args.out}" if args.out else ""
        print(model_line(base, "designs"))
        print(f"sweep {task.name}: {pv['n']} items ({pv['resumed']} resumed, {pv['computed']} computed, "
              f"{pv['failed']} failed) in {pv['wall_time_s']:.2f} s{where}")
        for f in res.failures[:5]:
            print(f"  item {f.index} failed: {f.error}: {f.message}")
    if len(res.failures) == len(res.designs):
        first = res.failures[0]
        print(f"cranksynth: numerical failure: all {len(res.designs)} items of the sweep failed; item "
              f"{first.index}: {first.error}: {_one_line(first.message)}", file=sys.stderr)
        return 1
    return 0


def _register_sweep(p: argparse.ArgumentParser) -> None:
    add_design_flags(p)
    g = p.add_argument_group("task")
    g.add_argument("--task", default="steady_amplitude",
                   help="registered task name [steady_amplitude]; see --list-tasks")
    g.add_argument("--param", action="append", metavar="KEY=VALUE",
                   help="a task parameter (repeatable), e.g. --param rtol=1e-8")
    g.add_argument("--list-tasks", action="store_true", help="list the registered tasks and exit")
    add_omega_flags(p)
    g = p.add_argument_group("designs (around the design flags)")
    g.add_argument("--grid", action="append", metavar="NAME=LO:HI:N",
                   help="grid axis (repeatable): N points from LO to HI, or NAME=V1,V2,...")
    g.add_argument("--montecarlo", type=int, default=None, metavar="N",
                   help="N random designs within the --tol tolerances")
    g.add_argument("--tol", action="append", metavar="NAME=TOL",
                   help="tolerance of a parameter (repeatable), e.g. --tol S=0.05 --tol mu2=0.002")
    g.add_argument("--distribution", choices=("uniform", "normal"), default="uniform",
                   help="uniform in +-TOL, or normal with std TOL truncated at 3 std [uniform]")
    g.add_argument("--seed", type=int, default=None, help="random seed for --montecarlo, an integer >= 0")
    g.add_argument("--max-items", type=int, default=None, metavar="N",
                   help="the largest sweep accepted [100000]; a larger grid or --montecarlo is refused "
                        "before anything is allocated, with its cost")
    g = p.add_argument_group("execution")
    g.add_argument("--out", metavar="PATH.jsonl", default=None,
                   help="stream finished items here; rerunning resumes from it")
    g.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on a Dask cluster, e.g. tcp://10.0.0.5:8786 (pip install 'cranksynth[dask]')")
    _add_connect_timeout(g)
    g.add_argument("--workers", type=int, default=None,
                   help="local worker processes [min(2, cpus)], at most 4 per CPU; they die with "
                        "this process")
    g.add_argument("--serial", action="store_true", help="run in this process, no workers")
    g.add_argument("--chunk", type=int, default=None, metavar="N",
                   help="designs per task call [N/64, between 1 and 32]; a resumed sweep keeps its log's")
    p.add_argument("--json", metavar="PATH", default=None, help="write all results as JSON ('-' = stdout)")
    p.add_argument("--quiet", action="store_true", help="no progress or summary output")


COMMANDS["sweep"] = ("evaluate a task over many designs (grid or Monte Carlo), locally or on Dask",
                     _register_sweep, _cmd_sweep)


# ---------------------------------------------------------------------------
# tolerance
# ---------------------------------------------------------------------------

def _tolerance_rod(args: argparse.Namespace) -> tuple[object, dict, bool]:
    """(rod for tolerance_study, its operating speed {"rpm": x} or {"omega": x} or {}, whether
    that speed is the file's own): the SI rod of --physical (and its file's [operating]), the
    dimensionless design of the design flags, or the default study's rod (at its 3000 rpm)."""
    flags = [getattr(args, k) for k in (*DEFAULT_DESIGN, *DISTRIBUTED_FLAGS, "case")]
    if args.physical is None and all(v is None for v in flags) and args.variant != DISTRIBUTED:
        from cranksynth.study import DEFAULT_STUDY

        rod = dict(DEFAULT_STUDY["rod"])
        if args.variant or DEFAULT_STUDY.get("variant"):
            rod["variant"] = args.variant or DEFAULT_STUDY["variant"]
        return rod, dict(DEFAULT_STUDY["operating"]), False
    # checks --physical (or the flags) in full
    design, _ = design_from_args(args)
    if args.physical is None:
        return design, {}, False
    from cranksynth.study import read_rod_file, rod_file_operating

    # the study rebuilds each sample from the SI rod and its variant, with the variant's default
    # mode count: another --modes would be dropped, so it is refused
    default_n = DEFAULT_MODES if design.variant == "exact" else 1
    if design.modes != default_n:
        raise ParameterError("--modes", design.modes, f"{default_n} (the default of the "
                             f"{design.variant} rod) for the tolerance study of a physical rod ("
                             + ("its rod table has no modes; docs/sweeps.md)" if design.distributed else
                                "the command runs the variant's default mode count; docs/sweeps.md)"))
    # the reader of every command's --physical (its modes, 1 here, is not a key of the SI rod)
    rod, *_ = read_rod_file(args.physical, "--physical")
    if "slider_force" in rod:
        raise ParameterError("slider_force", "a table", "no [slider_force] in a tolerance study's rod file",
                             "its samples do not carry the slider force")
    rod["variant"] = design.variant
    return rod, rod_file_operating(args.physical), True


def _tolerance_speed(args: argparse.Namespace, speed: dict, own: bool) -> tuple[float | None, float | None]:
    """(rpm, omega) of the study: --rpm or --omega, else the rod's (its file's [operating]);
    a flag that differs from the file's operating speed is refused."""
    given = {k: v for k, v in (("rpm", args.rpm), ("omega", args.omega)) if v is not None}
    if own and given and speed and given != speed:
        (flag, value), = given.items()
        (key, file_value), = speed.items()
        unit = " rpm" if key == "rpm" else " (Omega)"
        raise ParameterError(f"--{flag}", value, f"the operating speed of {args.physical} "
                             f"({key} = {file_value:g}{unit}), or no --{flag}")
    use = given or speed
    return use.get("rpm"), use.get("omega")


def _check_tolerance_flags(args: argparse.Namespace) -> tuple[int, int, float]:
    """Output paths, counts and the executor flags checked first; returns (item cap, n,
    the scheduler's connect time-out in s)."""
    from cranksynth.analysis.sweep import MAX_ITEMS, max_workers

    if args.json is not None:
        outdir.check_output_file(args.json, "--json")
    if args.out is not None:
        outdir.check_output_file(args.out, "--out", stdout_ok=False)
    if args.report is not None:
        outdir.check_output_dir(args.report, force=args.force, name="--report")
    max_items = MAX_ITEMS if args.max_items is None else check_int("--max-items", args.max_items, 1)
    n = check_int("--n", args.n, 1)
    if args.workers is not None:
        check_int("--workers", args.workers, 1, max_workers())
    _executor(args)
    timeout = _connect_timeout(args)
    if args.rpm is not None and args.omega is not None:
        raise ParameterError("--rpm", args.rpm, "not combined with --omega (give the speed once)")
    return max_items, n, timeout


def _cmd_tolerance(args: argparse.Namespace) -> int:
    from cranksynth.analysis.sweep import tolerance_study

    max_items, n, timeout = _check_tolerance_flags(args)
    tols = _parse_assignments("--tol", args.tol)
    if not tols:
        raise ParameterError("--tol", None, "at least one NAME=TOL (S, xi, mu2 ... or, for a physical rod, "
                             "m_slider, r, mu_c, e.g. --tol m_slider=2g --tol mu_c=10%)")
    rod, speed, own = _tolerance_rod(args)
    rpm, omega = _tolerance_speed(args, speed, own)
    quantities = None if args.quantities is None else [q.strip() for q in args.quantities.split(",")]
    try:
        orders = [int(k) for k in args.orders.split(",")]
    except ValueError:
        raise ParameterError("--orders", args.orders, "orders like 2,3") from None
    executor = _executor(args)
    from cranksynth.analysis.sweep import SweepOptions

    opts = SweepOptions(max_items=max_items, connect_timeout=timeout)
    try:
        with _sweep_interrupt(args.out, n, "samples"):
            st = tolerance_study(rod, dict(tols), n=n, distribution=args.distribution, seed=args.seed,
                                 rpm=rpm, omega=omega, near=args.near, orders=orders,
                                 quantities=quantities, limits=args.limit or (), executor=executor,
                                 out=args.out, progress=not args.quiet, workers=args.workers,
                                 max_items=max_items, options=opts)
    except ParameterError as exc:
        flag = {"n": "--n", "rpm": "--rpm", "omega": "--omega", "limits": "--limit", "seed": "--seed",
                "quantities": "--quantities", "orders": "--orders", "near": "--near"}.get(exc.name)
        if flag is None:
            raise
        raise ParameterError(flag, exc.value, exc.allowed, exc.why) from None
    if args.json:
        files.write_json(args.json, st.as_dict())
    page = None
    if args.report is not None:
        from cranksynth.report.tolerance import tolerance_report

        page = tolerance_report(st, args.report, force=args.force)
    if not args.quiet and args.json != "-":
        print(model_line(st.design, "samples"))
        print("\n".join(st.summary_lines()))
        if page is not None:
            print(f"  report: {page}")
    if st.failures == st.n:
        first = st.samples.failures[0]
        print(f"cranksynth: numerical failure: all {st.n} samples failed; sample {first.index}: "
              f"{first.error}: {_one_line(first.message)}", file=sys.stderr)
        return 1
    return 0


def _register_tolerance(p: argparse.ArgumentParser) -> None:
    add_design_flags(p)
    g = p.add_argument_group("tolerances and samples (no rod flags: the default study's rod at 3000 rpm)")
    g.add_argument("--tol", action="append", metavar="NAME=TOL",
                   help="a tolerance (repeatable): S, xi, mu2, mu3, mu4 (dimensionless) or, for a physical "
                        "rod, m_slider [kg], r [m], mu_c [Pa s], mu_b, mu_s (and G [Pa], J [kg m] for a "
                        "distributed rod file); a unit (2g, 0.02mm, 2GPa) or N%% of the nominal may be given")
    g.add_argument("--distribution", choices=("uniform", "normal"), default="uniform",
                   help="uniform in +-TOL, or normal with std TOL truncated at 3 std [uniform]")
    g.add_argument("--n", type=int, default=1000, help="number of samples [1000]")
    g.add_argument("--seed", type=int, default=0, help="seed of the draws, an integer >= 0 [0]")
    g.add_argument("--max-items", type=int, default=None, metavar="N",
                   help="the most samples accepted [100000]")
    g = p.add_argument_group("quantities")
    g.add_argument("--rpm", type=float, default=None,
                   help="operating crank speed [rpm] (a physical rod) [the rod file's [operating] rpm]")
    g.add_argument("--omega", type=float, default=None, help="operating speed as a frequency ratio Omega")
    g.add_argument("--near", type=float, default=None,
                   help="a speed inside the parametric instability interval, searched within +-25%% of it "
                        "[twice the rod's first natural frequency, and not searched when that is more "
                        "than 4 times the operating speed]")
    g.add_argument("--orders", default="2,3",
                   help="superharmonic orders whose peaks are followed, each within +-15%% of f1/k and not "
                        "when that is more than 4 times the operating speed [2,3]")
    g.add_argument("--quantities", default=None, metavar="GROUPS",
                   help="comma-separated groups: response, instability, superharmonic [all]")
    g.add_argument("--limit", action="append", metavar="Q<=V",
                   help="a limit (repeatable), e.g. stress_MPa<=130 or pd1_rpm>=3500: its violation "
                        "probability is reported with a 95%% Wilson interval")
    g = p.add_argument_group("execution and output")
    g.add_argument("--out", metavar="PATH.jsonl", default=None,
                   help="stream finished samples here; rerunning the same command resumes from it")
    g.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run the samples on a Dask cluster, e.g. tcp://10.0.0.5:8786")
    _add_connect_timeout(g)
    g.add_argument("--workers", type=int, default=None, help="local worker processes [min(2, cpus)]")
    g.add_argument("--serial", action="store_true", help="run in this process, no workers")
    g.add_argument("--report", metavar="DIR", default=None,
                   help="write the report page (histograms, limits, influences) into DIR")
    g.add_argument("--force", action="store_true",
                   help="let --report replace a directory holding files cranksynth did not write")
    g.add_argument("--json", metavar="PATH", default=None, help="write the study as JSON ('-' = stdout)")
    g.add_argument("--quiet", action="store_true", help="no progress or summary output")


COMMANDS["tolerance"] = ("manufacturing-tolerance study of a rod: distributions, violation probabilities, "
                         "most influential tolerance", _register_tolerance, _cmd_tolerance)


# ---------------------------------------------------------------------------
# optimize
# ---------------------------------------------------------------------------


def _certificate_ok(c) -> bool:
    """A band certificate's ``certified`` (a plain certificate's ``verified``)."""
    return bool(getattr(c, "certified", getattr(c, "verified", False)))


def _optimize_summary(res) -> list[str]:
    prob = res.problem
    status = "success" if res.success else "FAILED"
    rows = [f"optimized {prob.name!r} by {res.method}: {status} ({res.message})"]
    for name, v, (lo, hi) in zip(prob.names, res.z, prob.variables.values(), strict=True):
        rows.append(f"  {name:<4} = {float(v):.8g}   in [{lo:g}, {hi:g}]")
    rows.append(f"  objective {prob.objective.name} = {res.objective:.8e}")
    if res.constraints:
        worst = min(res.constraints, key=res.constraints.get)
        v = res.constraints[worst]
        rows.append(f"  constraints: {len(res.constraints)} samples, "
                    + ("all met" if v >= 0 else f"violated (normalized violation {res.max_violation:.1e})"))
        if v < 0:
            rows.append(f"    {res.describe_constraint(worst)}")
    evals = 1 + sum(1 for h in res.history if "accepted" in h)
    extra = f", {len(res.starts)} starts" if res.starts else f", {evals} model evaluations"
    rows.append(f"  {res.iterations} iterations{extra}, {res.timings.get('total', float('nan')):.2f} s")
    cert = res.certificate
    if cert is not None:
        certs = cert if isinstance(cert, list) else [cert]
        for c in certs:
            rows.append(f"  certificate: {'verified' if _certificate_ok(c) else 'NOT verified'}"
                        + (f": {c.claim}" if getattr(c, "claim", None) else ""))
    return rows


def _optimum_si_lines(res, scales) -> list[str]:
    """The optimum as hardware (slider mass, crank radius, damping coefficients), the distinct
    local minima of a global search, and what is implausible."""
    from cranksynth.study.verdict import hardware_flags

    out = []
    si = scales.physical(res.design) if scales is not None and scales.has_section else None
    if si is not None:
        start = scales.physical(res.problem.base)
        out.append(f"  as hardware: slider {1e3 * si['m_slider']:.4g} g "
                   f"(start {1e3 * start['m_slider']:.4g} g), "
                   f"crank radius {1e3 * si['r']:.4g} mm (start {1e3 * start['r']:.4g} mm), "
                   f"Kelvin-Voigt damping mu_c = {si['mu_c']:.4g} Pa s (start {start['mu_c']:.4g})"
                   + (f", bearing mu_b = {si['mu_b']:.4g} N m s" if si["mu_b"] else "")
                   + (f", slider friction mu_s = {si['mu_s']:.4g} N s/m" if si["mu_s"] else ""))
    for j, m in enumerate(res.info.get("local_minima", [])):
        if j:
            where = ", ".join(f"{k} = {v:.6g}" for k, v in m["variables"].items())
            out.append(f"  another local minimum: {where}, objective {m['objective']:.6e} "
                       f"({m['starts']} of the starts)")
        if m.get("inactive"):
            spread = ", ".join(f"{k} = {lo:.6g} to {hi:.6g}" for k, (lo, hi) in m["spread"].items())
            out.append(f"  {'the optimum' if j == 0 else 'that minimum'} is flat: the objective does not "
                       f"depend on {', '.join(m['inactive'])} there; its {m['starts']} end points span "
                       f"{spread} at one objective value (the variables given are one of them)")
    for f in hardware_flags(si, res.design):
        out.append(f"  {'WARNING' if f['level'] == 'warning' else 'note'}: {f['item']}: {f['text']}")
    return out


def _check_optimize_flags(args: argparse.Namespace, problem) -> int | None:
    """--grid, --certify, --no-certify checked before the optimization; returns the grid."""
    from cranksynth.analysis.design.optimize import MAX_STARTS
    from cranksynth.analysis.design.terms import FloquetMargin

    grid = None if args.grid is None else check_int("--grid", args.grid, 2)
    n = len(problem.names)
    if grid is not None and args.method in ("multistart", "auto") and grid ** n > MAX_STARTS:
        raise ParameterError("--grid", grid, f"an integer >= 2 with grid ** {n} <= "
                             f"{MAX_STARTS} (each start is a whole SCP run)")
    if args.certify and args.no_certify:
        raise ParameterError("--certify", True, "not combined with --no-certify")
    if args.certify:
        if not any(isinstance(c, FloquetMargin) for c in problem.constraints):
            raise ParameterError("--certify", True, "a problem with a floquet_margin constraint "
                                 "(the speed band to certify)")
    return grid


def _cmd_optimize(args: argparse.Namespace) -> int:
    from cranksynth.analysis.design import DesignProblem, optimize
    from cranksynth.study import load_study_file

    if args.json is not None:
        outdir.check_output_file(args.json, "--json")
    if args.report is not None:
        outdir.check_output_dir(args.report, force=args.force, name="--report")
    spec, problem = load_study_file(args.problem)      # every table checked, [report] too
    if problem is None:
        raise ParameterError("PROBLEM.toml", args.problem, "a design-problem file ([variables], "
                             "[objective], ...); this is a study file: run `cranksynth report` on it")
    assert isinstance(problem, DesignProblem)
    if not args.quiet:
        for note in spec.get("notes", []):
            print(f"cranksynth: note: {_one_line(note)}", file=sys.stderr)
    scales = None
    if spec.get("rod") is not None:
        from cranksynth.study import design_of, study_spec

        _, scales = design_of(study_spec({k: v for k, v in spec.items() if k in ("rod", "variant")}))
    grid = _check_optimize_flags(args, problem)
    res = optimize(problem, method=args.method, grid=grid, progress=not args.quiet,
                   certify=False if args.no_certify else (True if args.certify else None))
    if args.json:
        files.write_json(args.json, res.as_dict())
    report = None
    if args.report is not None:
        from cranksynth.report import optimization_report

        report = optimization_report(res, args.report, force=args.force)
    if not args.quiet and args.json != "-":
        print(model_line(problem.base, "candidate designs"))
        print("\n".join(_optimize_summary(res)))
        print("\n".join(_optimum_si_lines(res, scales)))
        if report is not None:
            print(f"  report: {report}")
    if not res.success:
        print(f"cranksynth: optimization failed: {res.message}", file=sys.stderr)
        return 1
    if args.certify:
        certs = res.certificate if isinstance(res.certificate, list) else [res.certificate]
        if not all(_certificate_ok(c) for c in certs):
            why = "; ".join(r for c in certs for r in getattr(c, "reasons", ()))
            print("cranksynth: numerical failure: the stability certificate could not be verified"
                  + (f": {why}" if why else ""), file=sys.stderr)
            return 1
    return 0


def _register_optimize(p: argparse.ArgumentParser) -> None:
    p.add_argument("problem", metavar="PROBLEM.toml",
                   help="problem file: [base] or [rod], [variables], [objective], "
                        "[[constraints]] (docs/optimization.md)")
    p.add_argument("--method", choices=("auto", "scp", "nlp", "multistart"), default="auto",
                   help="auto: a global multi-start for up to 3 variables (every local minimum found is "
                        "listed), one SCP run beyond; scp: sequential convex programming from the base "
                        "design; nlp: IPOPT simultaneous NLP; multistart: SCP from a grid of starts [auto]")
    p.add_argument("--grid", type=int, default=None,
                   help="multistart: grid points per variable [5 for one variable, 3 for two; three "
                        "variables: the half-fraction corners]")
    p.add_argument("--certify", action="store_true",
                   help="require a verified Lyapunov stability certificate for the floquet_margin bands "
                        "(exit 1 without one); a problem with such a band is certified anyway")
    p.add_argument("--no-certify", action="store_true", help="skip the stability certificate")
    p.add_argument("--json", metavar="PATH", default=None, help="write the result as JSON ('-' = stdout)")
    p.add_argument("--report", metavar="DIR", default=None,
                   help="write a report into DIR (new, empty, or a previous cranksynth output; "
                        "checked before the optimization)")
    p.add_argument("--force", action="store_true",
                   help="let --report replace a directory holding files cranksynth did not write "
                        "(never the working, home or root directory or their parents)")
    p.add_argument("--quiet", action="store_true", help="no progress or summary output")


COMMANDS["optimize"] = ("optimize S, xi and damping for a problem file (objective, constraints)",
                        _register_optimize, _cmd_optimize)


# ---------------------------------------------------------------------------
# modal: natural frequencies, Campbell diagram, modal convergence
# ---------------------------------------------------------------------------


def _cmd_modal(args: argparse.Namespace) -> int:
    from cranksynth.study.commands import modal_result

    check_outputs(args)
    design, scales = design_from_args(args)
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


def _register_modal(p: argparse.ArgumentParser) -> None:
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


COMMANDS["modal"] = ("natural frequencies, the Campbell diagram (crank orders x modes), modal convergence",
                     _register_modal, _cmd_modal)


# ---------------------------------------------------------------------------
# tongue, report, reproduce
# ---------------------------------------------------------------------------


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


def _cmd_tongue(args: argparse.Namespace) -> int:
    from cranksynth.study.commands import check_tongue_args, tongue_result

    check_outputs(args)
    design, scales = design_from_args(args)
    par = args.param
    given = args.omega is not None or args.rpm is not None
    om = omega_from_args(args, scales, single=False) if given else None
    steps = args.max_steps
    if steps is None:
        steps = TONGUE_MAX_STEPS_DISTRIBUTED if design.distributed else TONGUE_MAX_STEPS
    check_tongue_args(design, par, args.range, args.near, om, steps)      # bad input costs nothing
    # the mode count at the design, over the speeds of the instability (its interval lies
    # within 25 % of `near` for the rod's damping and xi <= 0.35)
    design, model = chosen_model(args, design, om or (0.75 * args.near, 1.25 * args.near),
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


def _register_tongue(p: argparse.ArgumentParser) -> None:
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


COMMANDS["tongue"] = ("instability tongue: the PD curve in (Omega, parameter) and the interval width",
                      _register_tongue, _cmd_tongue)


def _cmd_report(args: argparse.Namespace) -> int:
    import time

    from cranksynth.report import write_report
    from cranksynth.study import load_study_file, run_study

    t0 = time.perf_counter()
    # a refused --out, like a malformed file, fails before the study runs
    outdir.check_output_dir(args.out, force=args.force)
    spec, problem = (None, None) if args.file is None else load_study_file(args.file)
    res = run_study(spec, quick=args.quick, progress=not args.quiet, problem=problem,
                    source=args.file or "default study")
    path = write_report(res, args.out, force=args.force)
    if not args.quiet:
        n = len([f for f in path.parent.iterdir() if f.suffix == ".png"])
        print(f"report written: {path} ({n} figures, data.json) in {time.perf_counter() - t0:.1f} s")
    if args.verbose:
        for msg in res.failures:            # the full messages, iteration histories included
            print(f"cranksynth: detail: {_one_line(msg)}", file=sys.stderr)
    if res.incomplete:
        # the verdict at the operating speed, or an optimization the study asked for, is missing
        what = "; ".join(res.incomplete)
        print(f"cranksynth: numerical failure: {what} (the report shows what was computed)",
              file=sys.stderr)
        return 1
    if not args.quiet:
        for name, d in res.data.items():
            if isinstance(d, dict) and d.get("reason"):
                print(f"cranksynth: note: section {name} not computed: {_one_line(d['reason'])}",
                      file=sys.stderr)
    return 0


def _register_report(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", nargs="?", default=None, metavar="STUDY_OR_PROBLEM.toml",
                   help="a study file (tables rod/design, response, operating, ...; see "
                        "docs/getting-started.md) or a design-problem file (as for `optimize`); "
                        "default: the embedded default study")
    p.add_argument("--out", default="report", metavar="DIR",
                   help="report directory [report]: new, empty, or a previous cranksynth report "
                        "(replaced atomically); anything else is refused before the study runs")
    p.add_argument("--force", action="store_true",
                   help="replace --out even if it holds files cranksynth did not write (never the "
                        "working, home or root directory or their parents)")
    p.add_argument("--quick", action="store_true", help="reduced grids (a fast check of the pipeline)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.add_argument("--verbose", action="store_true",
                   help="print the full message of each section that could not be computed (with its "
                        "iteration history; the page gives one line)")


COMMANDS["report"] = ("run a study (default: the embedded one) and write an HTML report with figures "
                      "and data.json", _register_report, _cmd_report)


def studies_dir():
    """The studies/ directory of the source tree (the package's parent)."""
    from pathlib import Path

    return Path(__file__).resolve().parents[1] / "studies"


def available_studies() -> dict:
    """name -> (path, first docstring line) of the scripts in studies/."""
    import ast

    root = studies_dir()
    out = {}
    if not root.is_dir():
        return out
    for f in sorted(root.glob("*.py")):
        if f.name.startswith("_"):
            continue
        try:
            doc = ast.get_docstring(ast.parse(f.read_text(encoding="utf-8"))) or ""
        except (SyntaxError, UnicodeDecodeError):
            doc = ""
        out[f.stem] = (f, doc.strip().splitlines()[0] if doc.strip() else "")
    return out


def _cmd_reproduce(args: argparse.Namespace) -> int:
    import subprocess
    import time

    studies = available_studies()
    if not studies:
        raise ParameterError("studies", str(studies_dir()),
                             "a directory with study scripts (a source checkout)")
    if args.name is None or args.list:
        if args.list and args.name is not None:
            raise ParameterError("--list", True, "without a study name")
        print(f"studies in {studies_dir()} (run one with `cranksynth reproduce NAME`, all with `all`):")
        for name, (_, doc) in studies.items():
            print(f"  {name:<24} {doc}")
        return 0
    names = list(studies) if args.name == "all" else [args.name]
    for n in names:
        if n not in studies:
            raise ParameterError("name", n, "one of " + ", ".join(["all", *studies]))
    base = outdir.check_parent_dir(args.out, "--out") if args.out is not None else studies_dir() / "out"
    failed = []
    for n in names:
        out = base / n
        t0 = time.perf_counter()
        if not args.quiet:
            print(f"reproduce {n} -> {out}", flush=True)
        rc = subprocess.run([sys.executable, str(studies[n][0]), "--out", str(out)], check=False).returncode
        if not args.quiet:
            print(f"  {n}: {'ok' if rc == 0 else f'FAILED (exit {rc})'} in {time.perf_counter() - t0:.1f} s",
                  flush=True)
        if rc != 0:
            failed.append(f"{n} (exit {rc})")
    if failed:
        print(f"cranksynth: numerical failure: {len(failed)} of {len(names)} studies failed: "
              + ", ".join(failed), file=sys.stderr)
        return 1
    return 0


def _register_reproduce(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", default=None,
                   help="a script of studies/ (without .py), or `all`; none: list them")
    p.add_argument("--list", action="store_true", help="list the studies and exit")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="parent of the output directories, one per study [studies/out]")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


COMMANDS["reproduce"] = ("run the scripts in studies/ that reproduce the dissertation's figures and tables",
                         _register_reproduce, _cmd_reproduce)


def build_parser() -> argparse.ArgumentParser:
    from cranksynth._version import __version__

    parser = _Parser(prog="cranksynth", description=__doc__.splitlines()[0] if __doc__ else "",
                     epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"cranksynth {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (helptext, register, _) in COMMANDS.items():
        ex = EXAMPLES.get(name, [])
        epilog = ("examples:\n" + "".join(f"  {e}\n" for e in ex)) if ex else None
        sp = sub.add_parser(name, help=helptext, description=helptext, epilog=epilog,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
        register(sp)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``cranksynth argv``; returns the exit status (see the module docstring)."""
    interrupt.command_started()
    status = None
    try:
        status = _main(argv)
    except KeyboardInterrupt:
        # a Ctrl-C after _main's own handlers, as it returns: the command is interrupted
        # (its output, if any, is whole: files are written whole or not at all)
        print("cranksynth: interrupted", file=sys.stderr)
        status = EXIT_INTERRUPTED
    finally:
        try:
            interrupt.command_ended(status)
        except KeyboardInterrupt:
            # a Ctrl-C inside command_ended before its exit guard is in (the handler is
            # swapped there): the command is interrupted, as one that comes just before
            print("cranksynth: interrupted", file=sys.stderr)
            status = EXIT_INTERRUPTED
            interrupt.command_ended(status)
    return status


def _main(argv: Sequence[str] | None) -> int:
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:           # --help (0) or a bad flag (2, one line printed)
            return exc.code if isinstance(exc.code, int) else 2
        if not args.command:
            parser.print_help()
            return 2
        _, _, run = COMMANDS[args.command]
        import warnings

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rc = int(run(args) or 0)
        if interrupt.received():
            # a Ctrl-C that a library swallowed: files.atomic_write and the report's
            # directory writer refused to write after it
            raise KeyboardInterrupt
        _print_notes(caught, args)
        return rc
    except ParameterError as exc:
        print(f"cranksynth: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except ConvergenceError as exc:
        print(f"cranksynth: numerical failure: {_one_line(exc)}", file=sys.stderr)
        return 1
    except ExecutionError as exc:
        print(f"cranksynth: execution failed: {_one_line(exc)}", file=sys.stderr)
        return 1
    except Interrupted as exc:
        print(f"cranksynth: {_one_line(exc)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except KeyboardInterrupt:
        print("cranksynth: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:
        print(f"cranksynth: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except MemoryError:
        # the machine's limit, not a bug: what was asked for does not fit
        print("cranksynth: out of memory: the computation asked for more memory than this process may "
              "use (a smaller sweep, --max-items, fewer modes or a coarser mesh need less)", file=sys.stderr)
        return 1
    except Exception as exc:  # noqa: BLE001 - a bug: one line, the traceback on request
        if os.environ.get("CRANKSYNTH_TRACEBACK"):
            raise
        print(f"cranksynth: internal error (a bug, please report it): {type(exc).__name__}: "
              f"{_one_line(exc)} (CRANKSYNTH_TRACEBACK=1 shows where)", file=sys.stderr)
        return EXIT_BUG


def _print_notes(caught: list, args: argparse.Namespace) -> None:
    """Warnings of a finished command (mesh, multiple-scales validity, a deprecated table name),
    each once, as one line on stderr; never on top of an error's line (they are dropped then)."""
    if getattr(args, "quiet", False):
        return
    seen = set()
    for w in caught:
        text = f"cranksynth: note: {w.category.__name__}: {_one_line(w.message)}"
        if text not in seen:
            seen.add(text)
            print(text, file=sys.stderr)


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line (a message with a newline would break the
    one-line contract of stderr)."""
    return " ".join(str(exc).split())


if __name__ == "__main__":
    sys.exit(main())
