"""The study specification: the default study, merging, strict validation, files.

A *study* is a plain dict (so it can live in a TOML file): the rod (in SI
units, ``[rod]``, or a dimensionless ``[design]``), the speed range, the
operating speed and the design problem to optimize.  This module holds the
default (:data:`DEFAULT_STUDY`), checks what a user wrote
(:func:`study_spec`), and reads study, problem and rod files
(:func:`load_study_file`, :func:`load_rod_file`).  Nothing here computes.
"""

from __future__ import annotations

import copy
import warnings
from dataclasses import dataclass

from cranksynth._util import tables as t
from cranksynth._util.toml import load_toml, naming_file
from cranksynth.errors import ParameterError
from cranksynth.rod.params import (
    ALL_VARIANTS,
    DESIGN_FIELDS,
    DESIGN_KEYS,
    DISTRIBUTED,
    EXACT,
    PHYSICAL_DISTRIBUTED,
    PHYSICAL_FIELDS,
    PHYSICAL_REQUIRED,
    PHYSICAL_ROD_KEYS,
    ROD_KEYS,
    Design,
    resolved_variant,
)
from cranksynth.rod.reduced_model import MAX_MODES
from cranksynth.rod.slider import SliderForce
from cranksynth.rod.units import RodUnits
from cranksynth.study.ranges import harmonics_range

#: The default study.  A 0.5 m steel connecting rod of 20 mm x 4 mm section
#: bending about its weak axis, a 5 mm crank radius and a 157 g slider: in
#: the dimensionless form of section 2.4 this is S = 0.5, xi = 0.01 and
#: mu2 = 0.02 (Table 6.1, case 5, up to the rounding of mu_c), whose folds
#: and period doublings are known to 1e-7 (docs/validation.md).  Its first
#: flexural frequency is 235.8 rad/s, so Omega = 0.3 .. 3 spans about
#: 675 .. 6750 rpm.  The page's title and description are written from the
#: rod's numbers (:func:`describe_rod`), for this rod as for a user's.
DEFAULT_STUDY: dict = {
    "rod": {
        "L": 0.5, "r": 0.005, "E": 210e9, "I": 0.020 * 0.004**3 / 12, "A": 0.020 * 0.004,
        "rho": 7850.0, "m_slider": 0.157, "mu_c": 3.56e7, "mu_b": 0.0, "mu_s": 0.0,
    },
    "response": {"omega": [0.3, 3.0], "pd_branches": True, "pd_max_steps": 2000},
    "operating": {"rpm": 3000.0},
    "instability": {"near": 2.0},
    "tongue": {"parameter": "xi", "bounds": None, "omega": None},
    "superharmonic": {"S": [0.0, 1.5, 61], "orders": [2, 3]},
    "harmonics": {"kmax": 4, "omega": [0.3, 0.85, 221]},
    "verdict": {"superharmonic_threshold": 0.1, "validity": 0.02},
    "modal": {"orders": [1, 2, 3, 4], "convergence": True},
    "optimization": {
        "name": "narrowest parametric instability interval",
        "variables": {"S": [0.0, 1.5], "mu2": [0.01, 0.03]},
        "objective": {"type": "instability_width", "near": 2.0},
        "constraints": [
            {"type": "superharmonic_limit", "order": 2, "omega": 0.5, "max_amplitude": 3e-5},
            {"type": "floquet_margin", "omega": [0.3, 0.8], "rho_max": 0.98},
        ],
        "method": "scp",
    },
}

#: What the reduced ("quick") study changes: coarser grids, same structure.
QUICK_OVERRIDES: dict = {
    "superharmonic": {"S": [0.0, 1.5, 7]},
    "harmonics": {"omega": [0.3, 0.85, 45]},
    "response": {"pd_max_steps": 600},
}

#: Optimization methods of a study of the distributed rod: either runs one bounded SCP from the
#: study's design (study.sections.optimization.DISTRIBUTED_SCP_ITERATIONS).
DISTRIBUTED_METHODS = ("auto", "scp")

#: Keys a study file may have at the top level.
STUDY_KEYS = ("name", "description", "notes", "rod", "design", "variant", "modes", "response", "operating",
              "instability", "tongue", "superharmonic", "harmonics", "verdict", "modal", "optimization")

#: Keys of each table of a study file.
TABLE_KEYS: dict[str, tuple[str, ...]] = {
    "rod": (*ROD_KEYS, "slider_force"),
    "design": DESIGN_KEYS,
    "response": ("omega", "pd_branches", "pd_max_steps"),
    "operating": ("rpm", "omega"),
    "instability": ("near",),
    "tongue": ("parameter", "bounds", "omega", "ds_max"),
    "superharmonic": ("S", "orders"),
    "harmonics": ("kmax", "omega"),
    "verdict": ("superharmonic_threshold", "validity"),
    "modal": ("orders", "convergence", "samples"),
    "optimization": ("name", "variables", "objective", "constraints", "method"),
}

#: Tables a study file replaces as a whole instead of merging key by key into the
#: default: a rod or design is one object, an operating speed is rpm *or* omega, and an
#: optimization problem is the user's own (a merged-in default variable or constraint
#: would be a silent surprise).
WHOLE_TABLES = ("rod", "design", "operating", "optimization")

#: Keys of the ``[report]`` table of a design-problem file (study settings for its report).
REPORT_KEYS = ("name", "description", "response", "operating", "instability", "tongue",
               "superharmonic", "harmonics", "verdict", "modal")

#: Caps on the study's grids (points); a larger grid is a ParameterError, not hours of work.
MAX_SUPERHARMONIC_POINTS = 1000
MAX_HARMONIC_POINTS = 2000
MAX_HARMONIC_ORDER = 10
MAX_KMAX = 20
MAX_PD_STEPS = 100_000


def merge(base: dict, over: dict, whole: tuple = WHOLE_TABLES) -> dict:
    """Deep merge: tables merge key by key (those in ``whole`` are replaced), other values replace."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict) and k not in whole:
            out[k] = merge(out[k], v, ())
        else:
            out[k] = copy.deepcopy(v)
    return out


# ---------------------------------------------------------------------------
# strict checks, one per table
# ---------------------------------------------------------------------------

def check_rod(rod: object, where: str = "rod") -> dict:
    """An SI rod table: known keys (with a did-you-mean), every required key (all missing
    ones named at once), numbers only; a ``slider_force`` sub-table checked by
    :meth:`~cranksynth.rod.slider.SliderForce.from_table` (:func:`rod_force`).  Names are
    dotted under ``where``."""
    rod = t.table(rod, where or "rod", "a table of SI quantities (" + ", ".join(PHYSICAL_FIELDS) + ")")
    t.check_keys(rod, (*ROD_KEYS, "slider_force"), where, f"a key of a rod ({', '.join(ROD_KEYS)})"
                 if not where else "")
    t.require(rod, PHYSICAL_REQUIRED, where, f"a {f'[{where}] table' if where else 'rod'} with every one of "
              f"{', '.join(PHYSICAL_REQUIRED)} (SI units)")
    for k, v in rod.items():
        if k == "slider_force":
            SliderForce.from_table(v, t.dotted(where, k))
            continue
        if k == "model":
            t.string(v, t.dotted(where, k), (DISTRIBUTED,))
        else:
            t.number(v, t.dotted(where, k))
    return rod


def rod_force(rod: dict, where: str = "rod", variant: str | None = None) -> SliderForce | None:
    """The checked slider force [N] of an SI rod table's ``slider_force`` sub-table (None
    without one).

    Parameters
    ----------
    rod : dict
        An SI rod table (a study file's ``[rod]``).
    where : str
        Where the table is, for messages (``rod`` names ``rod.slider_force.pressure``).
    variant : str, optional
        The study's variant: ``"distributed"`` selects the distributed rod as
        ``model = "distributed"`` does; ``"exact"`` the reduced exact rod.

    Raises
    ------
    ParameterError
        A malformed table (named by its dotted key), or a table for a rod that is neither
        the exact nor the distributed one (the force is built only there).
    """
    if "slider_force" not in rod:
        return None
    name = t.dotted(where, "slider_force")
    force = SliderForce.from_table(rod["slider_force"], name)
    if not has_machine(rod, variant):
        raise ParameterError(name, "a table", f'a table only with variant = "{EXACT}" or model = '
                             f'"{DISTRIBUTED}" in the rod table',
                             "the slider force is built in the exact and the distributed rod, not the "
                             f"{variant or 'default'} single-mode rod")
    return force


def has_machine(rod: dict, variant: str | None) -> bool:
    """Whether an SI rod table with a study's variant is a rod that has the pin offset and
    the slider force: the exact rod (``variant = "exact"``) or the distributed one."""
    return rod.get("model") == DISTRIBUTED or resolved_variant(variant) in (DISTRIBUTED, EXACT)


def rod_model(rod: dict, variant: str | None) -> dict:
    """The rod with ``model = "distributed"`` when the variant asks for the distributed rod
    (a rod file may say either); the section keys of :data:`PHYSICAL_DISTRIBUTED` need it.

    Raises
    ------
    ParameterError
        A section key (G, nu, shear_coefficient, J) without the distributed model, or the
        offset without the distributed or the exact rod, named.
    """
    if variant == DISTRIBUTED and "model" not in rod:
        rod = {**rod, "model": DISTRIBUTED}
    if "model" not in rod:
        # the exact rod has the pin offset too (not the section keys)
        exact = resolved_variant(variant) == EXACT
        extra = [k for k in PHYSICAL_DISTRIBUTED if k in rod and not (k == "offset" and exact)]
        if extra:
            raise ParameterError(extra[0], rod[extra[0]], f'a key only with model = "{DISTRIBUTED}"',
                                 "it belongs to the distributed rod (its section or the pin offset)")
    return rod


def _check_design(d: object, at, spec: dict) -> None:
    d = t.table(d, at("design"))
    t.check_keys(d, TABLE_KEYS["design"], at("design"))
    t.require(d, ("S", "xi", "mu2"), at("design"))
    for k, v in d.items():
        if k == "variant":
            t.string(v, at("design.variant"), ALL_VARIANTS)
        elif k == "modes":
            t.integer(v, at("design.modes"), 1, MAX_MODES)
        else:
            t.number(v, at(f"design.{k}"))
    for k in ("variant", "modes"):
        if k in d and k in spec and d[k] != spec[k]:
            raise ParameterError(at(f"design.{k}"), d[k],
                                 f"the top-level {k} {spec[k]!r} (or only one of them)")


def _check_response(r: dict, at) -> None:
    if "omega" in r:
        t.speed_range(r["omega"], at("response.omega"))
    if "pd_branches" in r:
        t.boolean(r["pd_branches"], at("response.pd_branches"))
    if "pd_max_steps" in r:
        t.integer(r["pd_max_steps"], at("response.pd_max_steps"), 1, MAX_PD_STEPS)


def _check_operating(op: dict, at) -> None:
    if "rpm" in op and "omega" in op:
        raise ParameterError(at("operating"), op, "rpm or omega, not both")
    for k in ("rpm", "omega"):
        if k in op:
            t.number(op[k], at(f"operating.{k}"), lo=0.0, lo_open=True)


def _check_instability(iv: dict, at) -> None:
    if "near" in iv:
        t.number(iv["near"], at("instability.near"), lo=0.0, lo_open=True)


def _check_tongue(tg: dict, at) -> None:
    if "parameter" in tg:
        t.string(tg["parameter"], at("tongue.parameter"), DESIGN_FIELDS)
    is_xi = tg.get("parameter", "xi") == "xi"
    if tg.get("bounds") is not None:
        what = "[lo, hi] with 0 <= lo < hi" + (" < 1 (xi)" if is_xi else "")
        lo, hi = (t.number(v, at("tongue.bounds"), lo=0.0)
                  for v in t.array(tg["bounds"], at("tongue.bounds"), 2, "[lo, hi] with 0 <= lo < hi"))
        if not lo < hi or (is_xi and hi >= 1.0):
            raise ParameterError(at("tongue.bounds"), tg["bounds"], what)
    if tg.get("omega") is not None:
        t.speed_range(tg["omega"], at("tongue.omega"))
    if "ds_max" in tg:
        t.number(tg["ds_max"], at("tongue.ds_max"), lo=0.0, hi=0.1, lo_open=True)


def _check_superharmonic(sh: dict, at) -> None:
    if "S" in sh:
        t.value_grid(sh["S"], at("superharmonic.S"), 0.0, False, 2, MAX_SUPERHARMONIC_POINTS)
    if "orders" in sh:
        what = f"a non-empty array of distinct integers 2..{MAX_HARMONIC_ORDER}"
        orders = t.array(sh["orders"], at("superharmonic.orders"), what=what)
        vals = [t.integer(o, at("superharmonic.orders"), 2, MAX_HARMONIC_ORDER) for o in orders]
        if not vals or len(set(vals)) != len(vals):
            raise ParameterError(at("superharmonic.orders"), sh["orders"], what)


def _check_harmonics(h: dict, at) -> None:
    if "kmax" in h:
        t.integer(h["kmax"], at("harmonics.kmax"), 1, MAX_KMAX)
    if "omega" in h:
        t.value_grid(h["omega"], at("harmonics.omega"), 0.0, True, 2, MAX_HARMONIC_POINTS)


def _check_verdict(v: dict, at) -> None:
    if "superharmonic_threshold" in v:
        t.number(v["superharmonic_threshold"], at("verdict.superharmonic_threshold"), lo=0.0, lo_open=True)
    if "validity" in v:
        t.number(v["validity"], at("verdict.validity"), lo=0.0, hi=0.5, lo_open=True)


def _check_modal(m: dict, at) -> None:
    if "orders" in m:
        what = "a non-empty array of distinct integers 1..20"
        orders = t.array(m["orders"], at("modal.orders"), what=what)
        vals = [t.integer(o, at("modal.orders"), 1, 20) for o in orders]
        if not vals or len(set(vals)) != len(vals):
            raise ParameterError(at("modal.orders"), m["orders"], what)
    if "convergence" in m:
        t.boolean(m["convergence"], at("modal.convergence"))
    if "samples" in m:
        t.integer(m["samples"], at("modal.samples"), 2, 500)


def _check_optimization(o: object, at) -> None:
    if not isinstance(o, dict):
        return
    t.require(o, ("variables", "objective"), at("optimization"), f"an [{at('optimization')}] table "
              "with variables and objective (it replaces the default problem as a whole)")
    if "method" in o:
        from cranksynth.analysis.design import METHODS

        t.string(o["method"], at("optimization.method"), METHODS)


def _check_texts(spec: dict, at) -> None:
    for key in ("name", "description"):
        if key in spec:
            t.string(spec[key], at(key))
    if "notes" in spec:
        for note in t.array(spec["notes"], at("notes"), what="an array of strings"):
            t.string(note, at("notes"))
    if "variant" in spec:
        t.string(spec["variant"], at("variant"), ALL_VARIANTS)
    if "modes" in spec:
        t.integer(spec["modes"], at("modes"), 1, MAX_MODES)


_TABLE_CHECKS = {"response": _check_response, "operating": _check_operating,
                 "instability": _check_instability, "tongue": _check_tongue,
                 "superharmonic": _check_superharmonic, "harmonics": _check_harmonics,
                 "verdict": _check_verdict, "modal": _check_modal}


def check_tables(spec: dict, where: str = "", allowed: tuple = STUDY_KEYS) -> None:
    """Check the tables a user wrote (before merging): keys, types, ranges; names are dotted
    (``operating.rmp``, ``report.response.omega``).

    Raises
    ------
    ParameterError
        The first problem found, named by its dotted key.
    """
    def at(key: str) -> str:
        return t.dotted(where, key)

    t.check_keys(spec, allowed, where, "a table of a study file" if not where else "")
    if "rod" in spec and "design" in spec:
        raise ParameterError(at("design"), spec["design"], "either a [rod] table (SI units) or a [design] "
                             "table (dimensionless), not both", "the file has both")
    _check_texts(spec, at)
    for key in spec:
        if key not in TABLE_KEYS or (key == "optimization" and spec[key] in (None, False)):
            continue
        if key == "optimization" and spec[key] is True:
            raise ParameterError(at(key), True, "a table (the design problem) or false (no optimization)")
        t.check_keys(t.table(spec[key], at(key)), TABLE_KEYS[key], at(key))
    if "rod" in spec:
        rod_force(check_rod(spec["rod"], at("rod")), at("rod"), spec.get("variant"))
    if "design" in spec:
        _check_design(spec["design"], at, spec)
    for key, check in _TABLE_CHECKS.items():
        if key in spec:
            check(spec[key] or {}, at)
    if "optimization" in spec:
        _check_optimization(spec["optimization"], at)


def study_spec(spec: dict | None = None, quick: bool = False) -> dict:
    """The full study specification: ``spec`` checked and merged over :data:`DEFAULT_STUDY`.

    Parameters
    ----------
    spec : dict, optional
        Tables to change (keys :data:`STUDY_KEYS`, each table's keys
        :data:`TABLE_KEYS`).  ``rod`` (SI) or ``design`` (dimensionless: S, xi,
        mu2, mu3, mu4), at most one of them, replaces the default rod as a
        whole; so do ``operating`` (``rpm`` or ``omega``) and ``optimization``
        (the whole problem: variables, objective, constraints, method; ``None``
        or ``false`` skips the optimization).  Other tables change only the
        keys given.  A study of its own ``rod`` or ``design`` without an
        ``operating`` table has no operating speed (not the default rod's 3000
        rpm): its operating-speed section and verdict are at the middle of the
        response range, and the page says so.  A study with its own rod or
        design runs no optimization unless it has an ``optimization`` table;
        with an ``operating`` speed and no ``response.omega`` it is centred on
        that speed (:func:`centred`): ``response.omega``, ``harmonics.omega``,
        ``superharmonic.S`` and ``superharmonic.orders`` it does not give are
        None here and derived by the runner (:mod:`cranksynth.study.ranges`).
    quick : bool
        Apply :data:`QUICK_OVERRIDES` (coarser grids) for tests.

    Raises
    ------
    ParameterError
        Naming the field as dotted key (``operating.rmp``, with a
        did-you-mean for unknown keys): an unknown table or key, a value of
        the wrong type (a string for a number, a float or bool for an
        integer) or out of range, both ``rod`` and ``design``, missing rod or
        design fields (all named at once), ``operating.rpm`` without an SI
        rod, a harmonics range outside the response range.
    """
    spec = t.table({} if spec is None else spec, "study", "a table of study settings")
    check_tables(spec)
    out = merge(_base_of(spec), spec)
    if quick:
        out = merge(out, QUICK_OVERRIDES, ())
    if out.get("optimization") is False:
        out["optimization"] = None
    _own_rod(out, spec)
    _distributed_optimization(out, spec)
    if "rpm" in out["operating"] and out.get("rod") is None:
        raise ParameterError("operating.rpm", out["operating"]["rpm"], "only with an SI [rod] table "
                             "(rpm needs omega_1t); give operating.omega for a dimensionless [design]")
    if out["response"]["omega"] is None or out["harmonics"]["omega"] is None:
        return out                      # checked by the runner once the range is derived
    lo, hi = out["response"]["omega"]
    w_lo, w_hi, _ = out["harmonics"]["omega"]
    if not max(w_lo, lo) < min(w_hi, hi):
        raise ParameterError("harmonics.omega", out["harmonics"]["omega"],
                             f"a range overlapping response.omega = [{lo:g}, {hi:g}]")
    return out


def _base_of(spec: dict) -> dict:
    """The default study without what a study's own rod replaces: the default rod (SI
    ``rod`` or dimensionless ``design``) and its operating speed."""
    base = copy.deepcopy(DEFAULT_STUDY)
    if "design" in spec:
        base.pop("rod")
        if "operating" not in spec:
            base["operating"] = {}      # the default rpm needs the default (SI) rod
    if "rod" in spec:
        base.pop("design", None)
        if "operating" not in spec:
            base["operating"] = {}      # the default rod's 3000 rpm is not this rod's operating speed
    return base


def _distributed_optimization(out: dict, spec: dict) -> None:
    """The optimization of a distributed rod's study: only its own problem, by a method that
    takes the rod's stage blocks."""
    if is_distributed(out) and out.get("optimization") and not spec.get("optimization"):
        # the default problem is the single-mode rod's: on the distributed rod one evaluation of
        # it (the instability width and 18 orbit samples with their gradients, what each SCP
        # iteration needs) takes over ten seconds of CPU (docs/distributed.md 8.4 measures it on the
        # default rod as distributed)
        out["optimization"] = None
        out["notes"] = [*out.get("notes", []), "No design optimization: a study of the distributed rod "
                        "optimizes only the problem of its own [optimization] table (one SCP run from its "
                        "design with an iteration limit); the default problem costs over ten seconds of CPU "
                        "per SCP iteration on this model (docs/distributed.md section 8.4)."]
    if is_distributed(out) and out.get("optimization"):
        method = out["optimization"].get("method", "auto")
        if method not in DISTRIBUTED_METHODS:
            # the NLP method refuses stage-block models; a multi-start is one SCP run per start
            raise ParameterError("optimization.method", method, f"one of {DISTRIBUTED_METHODS} for the "
                                 "distributed rod (one SCP run from the study's design)",
                                 "nlp does not take the rod's stage blocks and a multi-start runs SCP "
                                 "from every start")


#: The ranges a study centred on its operating speed derives when its file does not give them
#: (None in the full specification until the runner fills them in, study.ranges).
CENTRED_KEYS = (("response", "omega"), ("harmonics", "omega"), ("superharmonic", "S"),
                ("superharmonic", "orders"))


def centred(spec: dict) -> bool:
    """Whether a user's study is centred on its operating speed: it has its own rod (``rod`` or
    ``design``) and ``operating`` speed and no ``response.omega`` (study.ranges)."""
    return bool(("rod" in spec or "design" in spec) and spec.get("operating")
                and "omega" not in (spec.get("response") or {}))


def _own_rod(out: dict, spec: dict) -> None:
    """What the default study's settings do not carry over to a study of its own rod: the
    ranges (a centred study derives them, None until then) and the default problem."""
    if centred(spec):
        # the default rod's ranges would study speeds this rod never reaches: the runner derives
        # each range the file does not give from its operating speed (study.ranges)
        for table, key in CENTRED_KEYS:
            if key not in (spec.get(table) or {}):
                out[table][key] = None
    elif ("rod" in spec or "design" in spec) and "omega" in (spec.get("response") or {}) \
            and "omega" not in (spec.get("harmonics") or {}):
        # the run-up sweep follows the file's range, not the default rod's 0.3..0.85
        h = out["harmonics"]
        h["omega"] = [*harmonics_range(*out["response"]["omega"]), h["omega"][2]]
    if ("rod" in spec or "design" in spec) and "optimization" not in spec and not is_distributed(out):
        # the default problem is the default rod's (its S and mu2 ranges, its band Omega 0.3..0.8)
        out["optimization"] = None
        out["notes"] = [*out.get("notes", []), "No design optimization: this study has no [optimization] "
                        "table (a design problem for its own rod)."]


def is_distributed(spec: dict) -> bool:
    """Whether a study spec describes the distributed rod (eta in its ``design``, ``model`` in
    its ``rod``, or the variant "distributed")."""
    d, rod = spec.get("design") or {}, spec.get("rod") or {}
    return (spec.get("variant") == DISTRIBUTED or (isinstance(d, dict) and (
        "eta" in d or d.get("variant") == DISTRIBUTED)) or (isinstance(rod, dict) and "model" in rod))


def _prefixed(exc: ParameterError, prefix: str, names) -> ParameterError:
    """``exc`` with its name dotted under ``prefix`` when it is one of ``names``."""
    if exc.name in names:
        return ParameterError(f"{prefix}.{exc.name}", exc.value, exc.allowed, exc.why)
    return exc


def design_of(spec: dict) -> tuple[Design, RodUnits | None]:
    """Design (and RodUnits if the rod is given in SI units) of a study spec.

    Raises
    ------
    ParameterError
        A rod or design field out of its domain, named ``rod.L``, ``design.xi``...
    """
    variant, modes = spec.get("variant"), spec.get("modes")
    if spec.get("rod") is not None:
        rod = check_rod(spec["rod"], "rod")
        force = rod_force(rod, "rod", variant)
        try:
            si = rod_model({k: v for k, v in rod.items() if k != "slider_force"}, variant)
            if force is not None:
                si["slider_force"] = force
            return Design.from_physical(**si, variant=variant, modes=modes)
        except ParameterError as exc:
            raise _prefixed(exc, "rod", (*ROD_KEYS, "slider_force")) from None
    d = spec.get("design")
    if not isinstance(d, dict):
        raise ParameterError("design", d, "a table with S, xi, mu2 (or a rod table in SI units)")
    check_tables({"design": d})
    try:
        return Design(**{"variant": variant, "modes": modes, **d}), None
    except ParameterError as exc:
        raise _prefixed(exc, "design", DESIGN_KEYS) from None


def study_problem(spec: dict, design: Design):
    """The DesignProblem of a study's ``optimization`` table (None if it has none).

    Built before any computation so that a malformed problem costs nothing;
    errors are named under ``optimization.`` (``optimization.variables``).  The
    problem's base is the study's design itself, with its slider force (held fixed, in
    N, as the variables change: docs/slider-force.md section 9).
    """
    o_cfg = spec.get("optimization")
    if not o_cfg:
        return None
    from cranksynth.analysis.design import DesignProblem

    o_cfg = dict(o_cfg)
    o_cfg.pop("method", None)
    base = {k: v for k, v in design.as_dict().items() if k != "slider_force"}
    try:
        prob = DesignProblem.from_dict({"base": base, **o_cfg})
        if design.slider_force is None:
            return prob
        # the force is a table, not a field of a problem's [base]: the design carries it
        return DesignProblem(design, prob.variables, prob.objective, prob.constraints, prob.name)
    except ParameterError as exc:
        name = exc.name if exc.name.startswith("optimization") else f"optimization.{exc.name}"
        raise ParameterError(name, exc.value, exc.allowed, exc.why) from None


def tongue_bounds(design: Design, parameter: str, near: float, bounds=None, omega=None):
    """Default bounds of a tongue: parameter in [0, 3 x its value] (xi < 0.99),
    Omega in [0.6, 1.5] x near."""
    v = getattr(design, parameter)
    if not bounds:
        bounds = [0.0, min(0.99, 3.0 * v)] if parameter == "xi" else [0.0, max(3.0 * v, 1.0)]
    if not omega:
        omega = [0.6 * near, 1.5 * near]
    return (float(bounds[0]), float(bounds[1])), (float(omega[0]), float(omega[1]))


# ---------------------------------------------------------------------------
# the rod in words, from its own numbers
# ---------------------------------------------------------------------------

def _length(m: float) -> str:
    return f"{m:.4g} m" if m >= 0.1 else f"{1e3 * m:.4g} mm"


def _mass(kg: float) -> str:
    return f"{kg:.4g} kg" if kg >= 1.0 else f"{1e3 * kg:.4g} g"


def section_shape(I: float, A: float, c: float | None = None) -> tuple[float, float] | None:  # noqa: E741
    """(width b, depth h) [m] of the rectangle with this I and A (h = sqrt(12 I / A),
    b = A / h), or None when an outer-fibre distance c other than h/2 says the
    section is not a rectangle."""
    h = (12.0 * I / A) ** 0.5
    if c is not None and abs(c - h / 2) > 1e-9 * h:
        return None
    return A / h, h


def rod_title(rod: dict) -> str:
    """A short title from the rod's numbers: "0.25 m rod, 12.5 mm crank, 78.5 g slider"."""
    return f"{_length(rod['L'])} rod, {_length(rod['r'])} crank, {_mass(rod['m_slider'])} slider"


def describe_rod(rod: dict) -> str:
    """One paragraph describing an SI rod from its own numbers (never a default's text).

    Parameters
    ----------
    rod : dict
        SI fields (:data:`~cranksynth.rod.params.PHYSICAL_FIELDS`; the damping
        coefficients may be absent).
    """
    shape = section_shape(rod["I"], rod["A"], rod.get("c"))
    sec = f"section A = {1e6 * rod['A']:.4g} mm^2, I = {1e12 * rod['I']:.4g} mm^4"
    if shape is not None:
        b, h = shape
        sec += f" (a rectangle {1e3 * b:.3g} mm wide and {1e3 * h:.3g} mm deep in the plane of bending)"
    else:
        sec += f", outer fibre at c = {1e3 * rod['c']:.4g} mm"
    mass = rod["rho"] * rod["A"] * rod["L"]
    parts = [f"A connecting rod {_length(rod['L'])} between the pins, E = {rod['E'] / 1e9:.4g} GPa, "
             f"rho = {rod['rho']:.5g} kg/m^3, {sec}; rod mass {_mass(mass)}; "
             f"crank radius {_length(rod['r'])}; "
             f"slider {_mass(rod['m_slider'])}"]
    damp = [(k, u, w) for k, u, w in (("mu_c", "Pa s", "internal (Kelvin-Voigt) damping coefficient"),
                                      ("mu_b", "N m s", "bearing friction coefficient"),
                                      ("mu_s", "N s/m", "slider friction coefficient")) if rod.get(k)]
    parts += [f"{w} {k} = {rod[k]:.4g} {u}" for k, u, w in damp]
    if not damp:
        parts.append("no damping")
    if rod.get("allowable"):
        parts.append(f"allowable stress {rod['allowable'] / 1e6:.4g} MPa")
    if rod.get("model") == DISTRIBUTED:
        given = [f"{k} = {rod[k]:.4g}{u}" for k, u in (("G", " Pa"), ("nu", ""), ("shear_coefficient", ""),
                                                       ("J", " kg m")) if rod.get(k) is not None]
        parts.append("analysed as the distributed rod of chapter 2 (shear, rotary and axial inertia"
                     + (f"; {', '.join(given)}" if given else "; steel's nu = 0.3 and a rectangle's k'")
                     + ")")
    return "; ".join(parts) + "."


def describe_design(design: Design) -> str:
    """One sentence for a dimensionless design (no SI rod)."""
    extra = (f", eta = {design.eta:.4g}, alpha2 = {design.alpha2:.4g}, alpha3 = {design.alpha3:.4g}"
             if design.distributed else "")
    return (f"A dimensionless design S = {design.S:.4g}, xi = {design.xi:.4g}, mu2 = {design.mu2:.4g}, "
            f"mu3 = {design.mu3:.4g}, mu4 = {design.mu4:.4g}{extra} ({design.variant} model); no SI rod was "
            "given, so speeds are frequency ratios Omega and deflections fractions of the rod length.")


# ---------------------------------------------------------------------------
# files
# ---------------------------------------------------------------------------

def load_study_file(path: str) -> tuple[dict | None, object]:
    """Read a study or problem TOML file, checking every table strictly.

    Returns
    -------
    (spec, problem)
        A study file (tables among :data:`STUDY_KEYS`) gives ``(spec, None)``;
        a design-problem file (``objective``, ``variables``, ``base`` or
        ``rod``, see :meth:`cranksynth.DesignProblem.from_toml`) gives the
        study of its base design (its ``[rod]`` if any, so the report is in
        SI units) and the problem; an optional ``[report]`` table (keys
        :data:`REPORT_KEYS`) holds study settings for it (e.g.
        ``response = {omega = [0.3, 2.5]}``).  Without a ``response.omega``
        there, the report covers the problem's own speed band (the union of
        its terms' speeds).

    Raises
    ------
    ParameterError
        Missing or malformed file (named ``file``), or a malformed table
        (named by its dotted key: ``operating.rmp``, ``report.response.omega``,
        ``rod.bogus``...).
    """
    raw = load_toml(path)
    with naming_file(path):
        if any(k in raw for k in ("objective", "variables", "base", "physical", "constraints")):
            return _problem_study(raw)
        full = study_spec(raw)          # every table checked now, before any computation
        study_problem(full, design_of(full)[0])
    return raw, None


def _problem_study(raw: dict) -> tuple[dict, object]:
    """(study spec, DesignProblem) of a problem file."""
    from cranksynth.analysis.design import DesignProblem

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        prob = DesignProblem.from_dict(raw)
    notes = [str(w.message) for w in caught]
    report = raw.get("report", {})
    check_tables(report, "report", REPORT_KEYS)
    spec = dict(report)
    rod = raw.get("rod", raw.get("physical"))
    if rod is not None:
        spec["rod"] = {k: v for k, v in rod.items() if k not in ("variant", "modes")}
        spec["variant"], spec["modes"] = prob.base.variant, prob.base.modes
        d, _ = design_of(study_spec(spec))
        if any(abs(getattr(d, k) - getattr(prob.base, k)) > 1e-12 * max(1.0, abs(getattr(d, k)))
               for k in DESIGN_FIELDS):
            # [base] overrides parts of the SI rod: the rod's SI fields follow the base design
            # (same length, section and material; slider mass, crank radius, damping from it)
            _, sc = design_of(study_spec(spec))
            si = sc.physical(prob.base)
            # the distributed rod's section (model, G, nu, k', J) is the rod's own
            spec["rod"] = {**{k: v for k, v in si.items() if v is not None and k in PHYSICAL_FIELDS},
                           **{k: v for k, v in rod.items() if k in PHYSICAL_DISTRIBUTED}}
    else:
        spec["design"] = {k: getattr(prob.base, k) for k in prob.base.fields}
        spec["variant"], spec["modes"] = prob.base.variant, prob.base.modes
    if "response" not in report or "omega" not in (report.get("response") or {}):
        band = problem_band(prob)
        if band is not None:
            spec.setdefault("response", {})["omega"] = list(band)
            spec["response"].setdefault("pd_branches", False)
            if "omega" not in (report.get("harmonics") or {}):
                spec.setdefault("harmonics", {})["omega"] = [band[0], band[1], 221]
    if "operating" not in report and spec.get("response", {}).get("omega"):
        lo, hi = spec["response"]["omega"]
        spec["operating"] = {"omega": 0.5 * (lo + hi)}
    spec.setdefault("name", f"Design problem: {prob.name}")
    spec["notes"] = notes
    # the problem is the report's optimization: no default problem to set aside (and note)
    spec["optimization"] = False
    _report_spec_errors(spec)
    return spec, prob


def problem_band(problem) -> tuple[float, float] | None:
    """The speed band of a design problem: from the lowest to the highest Omega any of its
    terms samples (None if no term has a speed)."""
    ws: list[float] = []
    for term in (problem.objective, *problem.constraints):
        ws += [float(w) for w in term_speeds(term)]
    if not ws:
        return None
    lo, hi = min(ws), max(ws)
    if hi <= lo:
        lo, hi = 0.9 * lo, 1.1 * hi
    return lo, hi


def term_speeds(term) -> list[float]:
    """The Omega values a term names (its ``omega``: a speed or a band; weighted terms:
    each part's)."""
    parts = getattr(term, "terms", None)
    if parts:
        return [w for _, p in parts for w in term_speeds(p)]
    w = getattr(term, "omega", None)
    if w is None:
        return []
    if isinstance(w, (int, float)):
        return [float(w)]
    return [float(x) for x in w]


def _report_spec_errors(spec: dict) -> None:
    """Check a problem file's study (its [report] settings with its design), naming
    fields under ``report.``."""
    try:
        study_spec(spec)
    except ParameterError as exc:
        tables = ("operating", "response", "harmonics", "tongue", "superharmonic", "instability")
        if exc.name.split(".", 1)[0] in tables:
            raise ParameterError(f"report.{exc.name}", exc.value, exc.allowed, exc.why) from None
        raise


@dataclass(frozen=True)
class RodFile:
    """A rod file (``--physical``) as read once and checked: :func:`read_rod_file`.

    Attributes
    ----------
    rod : dict
        The SI fields (:data:`~cranksynth.rod.params.ROD_KEYS`), as in the file, and a rod
        file's ``[slider_force]`` table (a study file's ``[rod.slider_force]``) as
        ``slider_force``, a checked SliderForce [N].
    where : str
        ``"rod"`` for a study file's table, ``""`` for a rod file.
    variant : str or None
        The file's ``variant`` (None where it has none).
    modes : int or None
        The file's ``modes`` (None where it has none).
    operating : dict
        A study file's ``[operating]`` table (``rpm`` or ``omega``, checked with the study),
        ``{}`` for a file without one (a plain rod file has none).
    """

    rod: dict
    where: str
    variant: str | None
    modes: int | None
    operating: dict


def read_rod_file(path: str, name: str = "--physical") -> RodFile:
    """The SI rod table of a rod file, checked: the one reader of every command's ``--physical``.

    Parameters
    ----------
    path : str
        A TOML file with the SI rod fields at the top level (and optionally
        ``variant``, ``modes``), or a study file with a ``[rod]`` table (the
        whole study file is checked).
    name : str
        How the file was given, for messages.

    Returns
    -------
    RodFile
        The rod table, where it is, the file's variant, modes and operating speed.

    Raises
    ------
    ParameterError
        As :func:`load_rod_file`.
    """
    data = load_toml(path, name)
    with naming_file(path):
        rod, where, variant, modes = _rod_table(data, name)
    operating = dict(data.get("operating") or {}) if where else {}
    return RodFile(rod, where, variant, modes, operating)


def _rod_table(data: dict, name: str) -> tuple[dict, str, str | None, int | None]:
    """The checked SI rod table of a rod file's content (see :func:`read_rod_file`)."""
    if "rod" in data or "design" in data:
        if "design" in data and "rod" not in data:
            raise ParameterError("design", data["design"], f"a [rod] table in SI units for {name} "
                                 "(a dimensionless design is given by --S --xi --mu2 ...)")
        t.table(data["rod"], "rod", "a table of SI quantities (" + ", ".join(PHYSICAL_FIELDS) + ")")
        study_spec(data)            # the file is a study file: check all of it
        rod = dict(data["rod"])
        force = rod_force(rod, "rod", data.get("variant"))
        if force is not None:
            rod["slider_force"] = force
        return rod, "rod", data.get("variant"), data.get("modes")
    t.check_keys(data, (*PHYSICAL_ROD_KEYS, "slider_force"), "",
                 f"a key of a rod file ({name})")
    rod = {k: v for k, v in data.items() if k not in ("variant", "modes", "slider_force")}
    file_variant, file_modes = data.get("variant"), data.get("modes")
    t.require(rod, PHYSICAL_REQUIRED, name,
              f"a rod file with every one of {', '.join(PHYSICAL_REQUIRED)} (SI units)")
    for k, v in rod.items():
        if k == "model":
            t.string(v, k, (DISTRIBUTED,))
        else:
            t.number(v, k)
    if file_variant is not None:
        t.string(file_variant, "variant", ALL_VARIANTS)
    if file_modes is not None:
        t.integer(file_modes, "modes", 1, MAX_MODES)
    if "slider_force" in data:
        # checked here (one line naming the key); the Design gets it as a SliderForce
        rod["slider_force"] = SliderForce.from_table(data["slider_force"])
    return rod, "", file_variant, file_modes


def load_rod_file(path: str, variant: str | None = None, name: str = "--physical", modes: int | None = None
                  ) -> tuple[Design, RodUnits]:
    """The Design and RodUnits of a rod file (``--physical``): a TOML file with the SI
    rod fields at the top level (and optionally ``variant`` and, for the distributed
    rod, a ``[slider_force]`` table: :meth:`~cranksynth.rod.slider.SliderForce.from_table`),
    or a study file with a ``[rod]`` table (the whole study file is checked).

    Parameters
    ----------
    path : str
    variant : str, optional
        The model variant asked for elsewhere (``--variant``); it must agree
        with the file's ``variant`` if the file has one.
    name : str
        How the file was given, for messages.

    Raises
    ------
    ParameterError
        Unreadable or malformed file (named ``name``), an unknown key (with a
        did-you-mean), missing rod fields (all named at once), a value that
        is not a number or out of its domain, a ``[design]`` table (a
        dimensionless design is given by the design flags instead).
    """
    return rod_file_design(read_rod_file(path, name), path, variant, modes)


def rod_file_design(read: RodFile, path: str, variant: str | None = None,
                    modes: int | None = None) -> tuple[Design, RodUnits]:
    """The Design and RodUnits of a rod file already read: :func:`load_rod_file` of what
    :func:`read_rod_file` returned (``read``) for ``path``, without reading the file again.

    Parameters
    ----------
    read : RodFile
        ``read_rod_file(path, name)``: the SI table, where it is, the file's variant and modes.
    path : str
        The file, for messages.
    variant, modes : optional
        As for :func:`load_rod_file`.

    Raises
    ------
    ParameterError
        As :func:`load_rod_file`.
    """
    with naming_file(path):
        return _design_of_rod(read.rod, read.where, read.variant, read.modes, path, variant, modes)


def _design_of_rod(rod: dict, where: str, file_variant: str | None, file_modes: int | None, path: str,
                   variant: str | None, modes: int | None) -> tuple[Design, RodUnits]:
    """The Design and RodUnits of a rod file's checked SI table (see :func:`load_rod_file`)."""
    if variant is not None and file_variant is not None and variant != file_variant:
        raise ParameterError("--variant", variant,
                             f"the variant of {path} ({file_variant!r}), or no --variant")
    if modes is not None and file_modes is not None and modes != file_modes:
        raise ParameterError("--modes", modes, f"the modes of {path} ({file_modes}), or no --modes")
    rod = dict(rod)
    force = rod.pop("slider_force", None)
    if force is not None and not has_machine(rod, variant or file_variant):
        raise ParameterError("slider_force", "a table", f'a table only with variant = "{EXACT}" or model = '
                             f'"{DISTRIBUTED}"',
                             "the slider force is built in the exact and the distributed rod")
    try:
        rod = rod_model(rod, variant or file_variant)
        if force is not None:
            rod["slider_force"] = force
        return Design.from_physical(**rod, variant=variant or file_variant,
                                    modes=modes or file_modes)
    except ParameterError as exc:
        raise (_prefixed(exc, where, ROD_KEYS) if where else exc) from None
