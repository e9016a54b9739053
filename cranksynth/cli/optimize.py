"""`cranksynth optimize`: the optimization of a design-problem file."""

from __future__ import annotations

import argparse
import sys

from cranksynth import files
from cranksynth._util import outdir
from cranksynth.cli.common import one_line
from cranksynth.cli.design_flags import model_line
from cranksynth.errors import ParameterError, check_int

#: The command's name, its help line and the examples of its --help.
NAME = "optimize"
HELP = "optimize S, xi and damping for a problem file (objective, constraints)"
EXAMPLES = ["cranksynth optimize examples/superharmonic_third.toml        # global search (1 variable)",
            "cranksynth optimize examples/band_design.toml --report out/band",
            "cranksynth optimize problem.toml --method scp --no-certify --json -"]


def _certificate_ok(c) -> bool:
    """A band certificate's ``certified`` (a plain certificate's ``verified``)."""
    return bool(getattr(c, "certified", getattr(c, "verified", False)))


def _optimize_summary(res) -> list[str]:
    prob = res.problem
    status = "success" if res.ok else "FAILED"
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


def optimum_si_lines(res, scales) -> list[str]:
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


def _problem(args: argparse.Namespace):
    """(problem, SI scales of its [rod] or None) of the problem file, every table checked; the
    file's notes printed."""
    from cranksynth.analysis.design import DesignProblem
    from cranksynth.study import load_study_file

    spec, problem = load_study_file(args.problem)      # every table checked, [report] too
    if problem is None:
        raise ParameterError("PROBLEM.toml", args.problem, "a design-problem file ([variables], "
                             "[objective], ...); this is a study file: run `cranksynth report` on it")
    assert isinstance(problem, DesignProblem)
    if not args.quiet:
        for note in spec.get("notes", []):
            print(f"cranksynth: note: {one_line(note)}", file=sys.stderr)
    scales = None
    if spec.get("rod") is not None:
        from cranksynth.study import design_of, study_spec

        _, scales = design_of(study_spec({k: v for k, v in spec.items() if k in ("rod", "variant")}))
    return problem, scales


def _status(args: argparse.Namespace, res) -> int:
    """The exit status of an optimization: 1 (with its line) if it failed or if --certify's
    certificate could not be verified."""
    if not res.ok:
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


def run(args: argparse.Namespace) -> int:
    from cranksynth.analysis.design import optimize

    if args.json is not None:
        outdir.check_output_file(args.json, "--json")
    if args.report is not None:
        outdir.check_output_dir(args.report, force=args.force, name="--report")
    problem, scales = _problem(args)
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
        print("\n".join(optimum_si_lines(res, scales)))
        if report is not None:
            print(f"  report: {report}")
    return _status(args, res)


def register(p: argparse.ArgumentParser) -> None:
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
