"""The design flags every command shares, the design they give and the model a
command runs.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import TYPE_CHECKING

from cranksynth.cli.common import check_outputs, omega_from_args
from cranksynth.errors import ParameterError, check_int
from cranksynth.rod.params import ALL_VARIANTS, DISTRIBUTED, Design
from cranksynth.rod.reduced_model import MAX_MODES
from cranksynth.rod.units import RodUnits

if TYPE_CHECKING:                  # the study layer is imported when a file is read
    from cranksynth.study.spec import RodFile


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


@dataclass(frozen=True)
class FlagDesign:
    """What the design flags give a command.

    Attributes
    ----------
    design : Design
        The rod of the flags (of ``--physical``'s file, of ``--case``, or the default design).
    scales : RodUnits or None
        The SI scales of ``--physical``'s rod (rpm, mm, MPa); None for a dimensionless design.
    modes_given : bool
        Whether ``--modes`` or the rod file fixes the mode count (else the exact rod's is
        chosen by convergence: :func:`chosen_model`).
    file : RodFile or None
        ``--physical``'s file as read (:func:`cranksynth.study.read_rod_file`: its SI table,
        variant, modes and operating speed), None without it.
    """

    design: Design
    scales: RodUnits | None
    modes_given: bool
    file: RodFile | None = None


def design_from_args(args: argparse.Namespace, distributed: str | None = "") -> FlagDesign:
    """The design of the shared flags (and the SI scales of --physical), every flag checked.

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
        return _physical_design(args, flags, dist, modes, distributed)
    base, variant = _case_base(case_n, variant, modes, dist["eta"] is not None)
    vals = {k: (base[k] if v is None else v) for k, v in flags.items()}
    if dist["eta"] is not None or variant == DISTRIBUTED:
        return FlagDesign(_distributed_design(vals, dist, variant, modes), None, modes is not None)
    given = next((k for k, v in dist.items() if v is not None), None)
    if given is not None:
        raise ParameterError(f"--{given}", dist[given], "only with --eta (the distributed rod)")
    if modes is not None and modes > 1 and variant not in (None, "galerkin", "exact"):
        raise ParameterError("--variant", variant, "galerkin, exact (or no --variant) with --modes > 1")
    return FlagDesign(_flag_design(vals, variant, modes), None, modes is not None)


def _physical_design(args: argparse.Namespace, flags: dict, dist: dict, modes: int | None,
                     distributed: str | None) -> FlagDesign:
    """The rod of --physical, its file read once (the design and whether it fixes the modes
    come from that one reading); the design flags it excludes refused."""
    if any(v is not None for v in flags.values()):
        raise ParameterError("--physical", args.physical,
                             "not combined with --S/--xi/--mu2/--mu3/--mu4")
    given = next((k for k, v in dist.items() if v is not None), None)
    if given is not None:
        raise ParameterError(f"--{given}", dist[given], "not combined with --physical (the rod file "
                             "gives the section: model = \"distributed\" and G or nu, "
                             "shear_coefficient, J)")
    if getattr(args, "case", None) is not None:
        raise ParameterError("--case", args.case, "not combined with --physical")
    from cranksynth.study.spec import read_rod_file, rod_file_design

    read = read_rod_file(args.physical, "--physical")
    try:
        design, scales = rod_file_design(read, args.physical, variant=args.variant, modes=modes)
    except ParameterError as exc:
        if exc.name != "modes" or modes is None or read.modes is not None:
            raise
        # a count outside the rod's range that --modes gave, not the file: named as the flag
        why = (exc.why or "").removesuffix(f"in {args.physical}").removesuffix("; ") or None
        raise ParameterError("--modes", exc.value, exc.allowed, why) from None
    if distributed and design.distributed:
        raise ParameterError("model", DISTRIBUTED, f"a rod file without model = \"distributed\" "
                             f"here: {distributed}")
    return FlagDesign(design, scales, modes is not None or read.modes is not None, read)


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


def chosen_model(given: FlagDesign, omega, what: str = "") -> tuple[Design, dict]:
    """The design a command runs of the flags' ``given`` and the record of its model (``line``:
    what the output says).

    The exact rod without a mode count (no --modes, none in the rod file) takes the N that
    :func:`cranksynth.rod.modal.mode_count` chooses over the command's speed or range ``omega``
    (one more odd and even mode leave max|v|/L and every special point unchanged to 1e-4); a
    design whose modes are given, and the other variants, run as given.  ``what`` says where
    the range comes from when it is not the command's own speeds.
    """
    design = given.design
    if design.variant != "exact" or given.modes_given:
        note = " (modes as given)" if design.variant == "exact" else ""
        return design, {"model": design.variant, "modes": design.modes,
                        "line": f"model: {design.model_name}{note}"}
    from cranksynth.rod.modal import mode_count

    mc = mode_count(design, omega)
    record = mc.as_dict()
    record["line"] = f"model: {mc.summary()}{what}"
    return mc.design, record


def design_at_speed(args: argparse.Namespace) -> tuple[Design, RodUnits | None, float, dict]:
    """(design, scales, Omega, model record) of a command at one speed (simulate, orbit): its
    output paths, design flags and --omega/--rpm checked, then the model it runs chosen
    (:func:`chosen_model`) at that speed."""
    check_outputs(args)
    rod_flags = design_from_args(args)
    omega = omega_from_args(args, rod_flags.scales, single=True)
    design, model = chosen_model(rod_flags, omega)
    return design, rod_flags.scales, omega, model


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
