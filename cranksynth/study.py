"""The default design study, as data, and the runner that computes it.

A *study* is a plain dict (so it can live in a TOML file): the rod (in SI
units, or a dimensionless design), the speed range, the operating speed and
the design problem to optimize.  :func:`run_study` computes, for that rod,

1. the frequency response over the speed range, with stability and the
   special points (folds LP, period doublings PD), and the period-2
   branches that leave the PDs;
2. the periodic response at the operating speed (Floquet multipliers,
   harmonics, deflection in mm);
3. the principal parametric instability interval (PD1, PD2, width) and the
   instability tongue: the PD curve in (Omega, xi);
4. the superharmonic picture: the 2nd harmonic at Omega = 1/2 and the 3rd at
   Omega = 1/3 against the mass ratio S, and the harmonic content along the
   branch;
5. the multiple-scales (MMS) predictions beside the numerics, where
   :mod:`cranksynth.mms` is available;
6. one design optimization with its stability certificate.

The result is a :class:`StudyResult`: ``data``, a JSON-ready dict holding
every number that the report shows (:mod:`cranksynth.report` renders from
it and writes it as ``data.json``), and ``objects``, the computed branches
and orbits for the figures.

Examples
--------
>>> from cranksynth.study import DEFAULT_STUDY, run_study
>>> res = run_study(quick=True, progress=False)           # doctest: +SKIP
>>> res.data["response"]["special_points"][0]["kind"]     # doctest: +SKIP
'LP'
"""

from __future__ import annotations

import copy
import importlib
import math
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .errors import ConvergenceError, ParameterError
from .models.rod import VARIANTS
from .params import DESIGN_FIELDS, DESIGN_KEYS, Design, Scales

#: The default study.  A 0.5 m steel connecting rod of 20 mm x 4 mm section
#: bending about its weak axis, a 5 mm crank radius and a 157 g slider: in
#: the dimensionless form of section 2.4 this is S = 0.5, xi = 0.01 and
#: mu2 = 0.02 (Table 6.1, case 5, up to the rounding of mu_c), whose folds
#: and period doublings are known to 1e-7 (DESIGN.md section 2).  Its first
#: flexural frequency is 235.8 rad/s, so Omega = 0.3 .. 3 spans about
#: 675 .. 6750 rpm.
DEFAULT_STUDY: dict = {
    "name": "Default study: 0.5 m steel connecting rod, 20 mm x 4 mm section, 5 mm crank",
    "description": (
        "A slender steel connecting rod (E = 210 GPa, rho = 7850 kg/m^3), 0.5 m between the "
        "pins, rectangular 20 mm x 4 mm section bending about its weak axis, driven by a "
        "5 mm crank; the slider weighs 157 g and the rod's internal (Kelvin-Voigt) damping "
        "coefficient is 3.56e7 Pa s."),
    "rod": {
        "L": 0.5, "r": 0.005, "E": 210e9, "I": 0.020 * 0.004**3 / 12, "A": 0.020 * 0.004,
        "rho": 7850.0, "m_slider": 0.157, "mu_c": 3.56e7, "mu_b": 0.0, "mu_s": 0.0,
    },
    "variant": "printed",
    "response": {"omega": [0.3, 3.0], "pd_branches": True, "pd_max_steps": 2000},
    "operating": {"rpm": 3000.0},
    "instability": {"near": 2.0},
    "tongue": {"parameter": "xi", "bounds": None, "omega": None},
    "superharmonic": {"S": [0.0, 1.5, 61], "orders": [2, 3]},
    "harmonics": {"kmax": 4, "omega": [0.3, 0.85, 221]},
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

#: Keys a study file may have at the top level.
STUDY_KEYS = ("name", "description", "rod", "design", "variant", "response", "operating",
              "instability", "tongue", "superharmonic", "harmonics", "optimization")

_ROD_KEYS = ("L", "r", "E", "I", "A", "rho", "m_slider", "mu_c", "mu_b", "mu_s")

#: Keys of each table of a study file.
TABLE_KEYS: dict[str, tuple[str, ...]] = {
    "rod": _ROD_KEYS,
    "design": DESIGN_KEYS,
    "response": ("omega", "pd_branches", "pd_max_steps"),
    "operating": ("rpm", "omega"),
    "instability": ("near",),
    "tongue": ("parameter", "bounds", "omega", "ds_max"),
    "superharmonic": ("S", "orders"),
    "harmonics": ("kmax", "omega"),
    "optimization": ("name", "variables", "objective", "constraints", "method"),
}

#: Tables a study file replaces as a whole instead of merging key by key into the
#: default: a rod or design is one object, an operating speed is rpm *or* omega, and an
#: optimization problem is the user's own (a merged-in default variable or constraint
#: would be a silent surprise).
WHOLE_TABLES = ("rod", "design", "operating", "optimization")

#: Keys of the ``[report]`` table of a design-problem file (study settings for its report).
REPORT_KEYS = ("name", "description", "response", "operating", "instability", "tongue",
               "superharmonic", "harmonics")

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


def _check_tables(spec: dict, where: str = "", allowed: tuple = STUDY_KEYS) -> None:
    """Check the tables a user wrote (before merging): keys, types, ranges; names are dotted
    (``operating.rmp``, ``report.response.omega``)."""
    from ._util import tables as t

    def at(key: str) -> str:
        return t.dotted(where, key)

    t.check_keys(spec, allowed, where, "a table of a study file" if not where else "")
    if "rod" in spec and "design" in spec:
        raise ParameterError(at("design"), spec["design"], "either a [rod] table (SI units) or a [design] "
                             "table (dimensionless), not both", "the file has both")
    for key in ("name", "description"):
        if key in spec:
            t.string(spec[key], at(key))
    if "variant" in spec:
        t.string(spec["variant"], at("variant"), VARIANTS)
    for key in spec:
        if key in TABLE_KEYS and not (key == "optimization" and spec[key] in (None, False)):
            if key == "optimization" and spec[key] is True:
                raise ParameterError(at(key), True, "a table (the design problem) or false (no optimization)")
            t.check_keys(t.table(spec[key], at(key)), TABLE_KEYS[key], at(key))
    if "rod" in spec:
        rod = spec["rod"]
        t.require(rod, _ROD_KEYS[:7], at("rod"), f"a [{at('rod')}] table with every one of "
                  f"{', '.join(_ROD_KEYS[:7])} (SI units)")
        for k, v in rod.items():
            t.number(v, at(f"rod.{k}"))
    if "design" in spec:
        d = spec["design"]
        t.require(d, ("S", "xi", "mu2"), at("design"))
        for k, v in d.items():
            if k == "variant":
                t.string(v, at("design.variant"), ("printed", "consistent"))
            else:
                t.number(v, at(f"design.{k}"))
        if "variant" in d and "variant" in spec and d["variant"] != spec["variant"]:
            raise ParameterError(at("design.variant"), d["variant"], f"the top-level variant "
                                 f"{spec['variant']!r} (or only one of them)")
    r = spec.get("response") or {}
    if "omega" in r:
        t.speed_range(r["omega"], at("response.omega"))
    if "pd_branches" in r:
        t.boolean(r["pd_branches"], at("response.pd_branches"))
    if "pd_max_steps" in r:
        t.integer(r["pd_max_steps"], at("response.pd_max_steps"), 1, MAX_PD_STEPS)
    if "operating" in spec:
        op = spec["operating"]
        if "rpm" in op and "omega" in op:
            raise ParameterError(at("operating"), op, "rpm or omega, not both")
        if "rpm" in op:
            t.number(op["rpm"], at("operating.rpm"), lo=0.0, lo_open=True)
        if "omega" in op:
            t.number(op["omega"], at("operating.omega"), lo=0.0, lo_open=True)
    if "near" in (spec.get("instability") or {}):
        t.number(spec["instability"]["near"], at("instability.near"), lo=0.0, lo_open=True)
    tg = spec.get("tongue") or {}
    if "parameter" in tg:
        t.string(tg["parameter"], at("tongue.parameter"), DESIGN_FIELDS)
    if tg.get("bounds") is not None:
        lo, hi = (t.number(v, at("tongue.bounds"), lo=0.0)
                  for v in t.array(tg["bounds"], at("tongue.bounds"), 2, "[lo, hi] with 0 <= lo < hi"))
        if not lo < hi or (tg.get("parameter", "xi") == "xi" and hi >= 1.0):
            raise ParameterError(at("tongue.bounds"), tg["bounds"], "[lo, hi] with 0 <= lo < hi"
                                 + (" < 1 (xi)" if tg.get("parameter", "xi") == "xi" else ""))
    if tg.get("omega") is not None:
        t.speed_range(tg["omega"], at("tongue.omega"))
    if "ds_max" in tg:
        t.number(tg["ds_max"], at("tongue.ds_max"), lo=0.0, hi=0.1, lo_open=True)
    sh = spec.get("superharmonic") or {}
    if "S" in sh:
        t.value_grid(sh["S"], at("superharmonic.S"), 0.0, False, 2, MAX_SUPERHARMONIC_POINTS)
    if "orders" in sh:
        orders = t.array(sh["orders"], at("superharmonic.orders"),
                         what=f"a non-empty array of distinct integers 2..{MAX_HARMONIC_ORDER}")
        vals = [t.integer(o, at("superharmonic.orders"), 2, MAX_HARMONIC_ORDER) for o in orders]
        if not vals or len(set(vals)) != len(vals):
            raise ParameterError(at("superharmonic.orders"), sh["orders"],
                                 f"a non-empty array of distinct integers 2..{MAX_HARMONIC_ORDER}")
    h = spec.get("harmonics") or {}
    if "kmax" in h:
        t.integer(h["kmax"], at("harmonics.kmax"), 1, MAX_KMAX)
    if "omega" in h:
        t.value_grid(h["omega"], at("harmonics.omega"), 0.0, True, 2, MAX_HARMONIC_POINTS)
    o = spec.get("optimization")
    if isinstance(o, dict):
        t.require(o, ("variables", "objective"), at("optimization"), f"an [{at('optimization')}] table "
                  "with variables and objective (it replaces the default problem as a whole)")
        if "method" in o:
            from .design import METHODS

            t.string(o["method"], at("optimization.method"), METHODS)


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
        keys given.  A study of a dimensionless ``design`` without an
        ``operating`` table takes the middle of the response range as its
        operating speed (an rpm needs an SI rod).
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
    from ._util import tables as t

    spec = t.table({} if spec is None else spec, "study", "a table of study settings")
    _check_tables(spec)
    base = copy.deepcopy(DEFAULT_STUDY)
    if "design" in spec:
        base.pop("rod")
        if "operating" not in spec:
            base["operating"] = {}      # the default rpm needs the default (SI) rod
    if "rod" in spec:
        base.pop("design", None)
    out = merge(base, spec)
    if quick:
        out = merge(out, QUICK_OVERRIDES, ())
    if out.get("optimization") is False:
        out["optimization"] = None
    if "rpm" in out["operating"] and out.get("rod") is None:
        raise ParameterError("operating.rpm", out["operating"]["rpm"], "only with an SI [rod] table "
                             "(rpm needs omega_1t); give operating.omega for a dimensionless [design]")
    lo, hi = out["response"]["omega"]
    w_lo, w_hi, _ = out["harmonics"]["omega"]
    if not max(w_lo, lo) < min(w_hi, hi):
        raise ParameterError("harmonics.omega", out["harmonics"]["omega"],
                             f"a range overlapping response.omega = [{lo:g}, {hi:g}]")
    return out


def _prefixed(exc: ParameterError, prefix: str, names) -> ParameterError:
    """``exc`` with its name dotted under ``prefix`` when it is one of ``names``."""
    if exc.name in names:
        return ParameterError(f"{prefix}.{exc.name}", exc.value, exc.allowed, exc.why)
    return exc


def design_of(spec: dict) -> tuple[Design, Scales | None]:
    """Design (and Scales if the rod is given in SI units) of a study spec.

    Raises
    ------
    ParameterError
        A rod or design field out of its domain, named ``rod.L``, ``design.xi``...
    """
    variant = spec.get("variant", "printed")
    if spec.get("rod") is not None:
        rod = spec["rod"]
        try:
            return Design.from_physical(**rod, variant=variant)
        except ParameterError as exc:
            raise _prefixed(exc, "rod", _ROD_KEYS) from None
        except TypeError:
            _check_tables({"rod": rod})   # names the key
            raise
    d = spec.get("design")
    if not isinstance(d, dict):
        raise ParameterError("design", d, "a table with S, xi, mu2 (or a rod table in SI units)")
    _check_tables({"design": d})
    try:
        return Design(**{"variant": variant, **d}), None
    except ParameterError as exc:
        raise _prefixed(exc, "design", DESIGN_KEYS) from None


def study_problem(spec: dict, design: Design):
    """The DesignProblem of a study's ``optimization`` table (None if it has none).

    Built before any computation so that a malformed problem costs nothing;
    errors are named under ``optimization.`` (``optimization.variables``).
    """
    o_cfg = spec.get("optimization")
    if not o_cfg:
        return None
    from .design import DesignProblem

    o_cfg = dict(o_cfg)
    o_cfg.pop("method", None)
    try:
        return DesignProblem.from_dict({"base": design.as_dict(), **o_cfg})
    except ParameterError as exc:
        name = exc.name if exc.name.startswith("optimization") else f"optimization.{exc.name}"
        raise ParameterError(name, exc.value, exc.allowed, exc.why) from None


def load_rod_file(path: str, variant: str | None = None, name: str = "--physical"
                  ) -> tuple[Design, Scales]:
    """The Design and Scales of a rod file (``--physical``): a TOML file with the SI
    rod fields at the top level (and optionally ``variant``), or a study file
    with a ``[rod]`` table (the whole study file is checked).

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
    from ._util import tables as t
    from ._util.toml import load_toml

    data = load_toml(path, name)
    if "rod" in data or "design" in data:
        if "design" in data and "rod" not in data:
            raise ParameterError("design", data["design"], f"a [rod] table in SI units for {name} "
                                 "(a dimensionless design is given by --S --xi --mu2 ...)")
        t.table(data["rod"], "rod", "a table of SI quantities (L, r, E, I, A, rho, m_slider, ...)")
        study_spec(data)            # the file is a study file: check all of it
        rod, where, file_variant = data["rod"], "rod", data.get("variant")
    else:
        t.check_keys(data, (*_ROD_KEYS, "variant"), "", f"a key of a rod file ({name})")
        rod = {k: v for k, v in data.items() if k != "variant"}
        where, file_variant = "", data.get("variant")
        t.require(rod, _ROD_KEYS[:7], name, f"a rod file with every one of {', '.join(_ROD_KEYS[:7])} "
                  "(SI units)")
        for k, v in rod.items():
            t.number(v, k)
        if file_variant is not None:
            t.string(file_variant, "variant", ("printed", "consistent"))
    if variant is not None and file_variant is not None and variant != file_variant:
        raise ParameterError("--variant", variant,
                             f"the variant of {path} ({file_variant!r}), or no --variant")
    try:
        return Design.from_physical(**rod, variant=variant or file_variant or "printed")
    except ParameterError as exc:
        raise (_prefixed(exc, where, _ROD_KEYS) if where else exc) from None


@dataclass
class StudyResult:
    """What :func:`run_study` computed.

    Attributes
    ----------
    data : dict
        JSON-ready: every number the report shows, under stable keys.
    objects : dict
        Branches, orbits, curves, the optimization result (for the figures).
    failures : list of str
        Sections that failed numerically (also recorded in ``data``).
    """

    data: dict
    objects: dict = field(default_factory=dict)
    failures: list = field(default_factory=list)


class _Steps:
    """A rich progress bar over the study's steps (or nothing)."""

    def __init__(self, steps: list[tuple[str, float]], enabled: bool) -> None:
        self.weights = dict(steps)
        self.progress = None
        self.task = None
        self.done = 0.0
        self.current = None
        if enabled:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self.progress = Progress(TextColumn("{task.description:<44}"), BarColumn(),
                                     TextColumn("{task.percentage:>3.0f}%"), TimeElapsedColumn(),
                                     console=Console(stderr=True), transient=False)
            self.task = self.progress.add_task("study", total=sum(self.weights.values()))

    def __enter__(self):
        if self.progress is not None:
            self.progress.start()
        return self

    def __exit__(self, *exc) -> None:
        if self.progress is not None:
            self.progress.update(self.task, description="done")
            self.progress.stop()

    def start(self, name: str, text: str) -> None:
        self.current = name
        if self.progress is not None:
            self.progress.update(self.task, description=text, completed=self.done)

    def fraction(self, f: float) -> None:
        """Progress within the current step, f in [0, 1]."""
        if self.progress is not None and self.current is not None:
            f = min(max(f, 0.0), 1.0)
            self.progress.update(self.task, completed=self.done + f * self.weights[self.current])

    def finish(self) -> None:
        self.done += self.weights.get(self.current, 0.0)
        if self.progress is not None:
            self.progress.update(self.task, completed=self.done)


# ---------------------------------------------------------------------------
# helpers that make numbers JSON-ready
# ---------------------------------------------------------------------------


def _f(x) -> float | None:
    """A finite float or None (JSON has no NaN)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _arr(a) -> list:
    return [_f(v) for v in np.asarray(a, float).ravel()]


def _mults(m) -> list:
    return [[_f(np.real(z)), _f(np.imag(z))] for z in np.asarray(m, complex).ravel()]


class _Units:
    """SI conversions of a study (None everywhere without Scales)."""

    def __init__(self, scales: Scales | None) -> None:
        self.scales = scales

    def rpm(self, omega) -> float | None:
        if self.scales is None or omega is None:
            return None
        return _f(self.scales.rpm_from_omega(float(omega)))

    def mm(self, v) -> float | None:
        if self.scales is None or v is None or not math.isfinite(float(v)):
            return None
        return _f(1e3 * self.scales.deflection_m(float(v)))


def _point(sp, units: _Units, k: int = 1) -> dict:
    mult = np.asarray(sp.multipliers, complex)
    return {"kind": sp.kind, "label": sp.label if k == 1 else f"{sp.label} ({k}T)",
            "omega": _f(sp.omega), "rpm": units.rpm(sp.omega), "amplitude": _f(sp.amplitude),
            "amplitude_mm": units.mm(sp.amplitude), "precision": _f(sp.precision),
            "multipliers": _mults(mult), "source": sp.source}


def _branch_data(br, units: _Units) -> dict:
    rho = np.abs(br.multipliers).max(axis=1) if len(br) else np.zeros(0)
    return {"k": int(br.k), "n_points": len(br), "omega": _arr(br.omega), "amplitude": _arr(br.amplitude),
            "stable": [bool(s) for s in br.stable], "spectral_radius": _arr(rho),
            "omega_min": _f(np.min(br.omega)), "omega_max": _f(np.max(br.omega)),
            "stop_reason": br.stop_detail, "stop": br.stop_reason.value, "complete": bool(br.complete),
            "steps": int(br.steps), "wall_time": _f(br.wall_time),
            "special_points": [_point(sp, units, br.k) for sp in br.special_points]}


def _versions() -> dict:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in ("cranksynth", "numpy", "scipy", "casadi", "cvxpy", "clarabel", "matplotlib", "rich"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _git_commit() -> str | None:
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    if not (root / ".git").exists():
        return None
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5, check=False)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return out.stdout.strip() + (" (with uncommitted changes)" if dirty.stdout.strip() else "")


def _mms():
    """(module, None) or (None, reason)."""
    try:
        return importlib.import_module("cranksynth.mms"), None
    except ImportError as exc:
        return None, f"cranksynth.mms is not available ({exc})"


# ---------------------------------------------------------------------------
# the runner
# ---------------------------------------------------------------------------

STEPS = [
    ("response", "frequency response", 3.0),
    ("pd_branches", "period-2 branches", 6.0),
    ("operating", "operating speed", 0.5),
    ("instability", "instability interval", 0.5),
    ("tongue", "instability tongue (Omega, xi)", 2.0),
    ("superharmonic", "superharmonics vs S", 1.0),
    ("harmonics", "harmonics along the branch", 1.0),
    ("mms", "multiple scales vs numerics", 1.0),
    ("optimization", "design optimization + certificate", 8.0),
]


def run_study(spec: dict | None = None, quick: bool = False, progress: bool = True,
              problem=None, source: str = "default study") -> StudyResult:
    """Compute a study.

    Parameters
    ----------
    spec : dict, optional
        Changes to :data:`DEFAULT_STUDY` (see :func:`study_spec`).
    quick : bool
        Reduced grids (:data:`QUICK_OVERRIDES`), for tests; the structure and
        the list of figures are the same.
    progress : bool
        Show a progress bar (rich, on stderr).
    problem : DesignProblem, optional
        Optimize this problem instead of ``spec["optimization"]`` (used for
        ``cranksynth report problem.toml``).
    source : str
        Where the study came from (for the provenance section).

    Returns
    -------
    StudyResult

    Raises
    ------
    ParameterError
        The study is malformed.
    ConvergenceError
        The frequency response itself failed (the other sections record
        their failures in ``data`` and ``failures`` instead of raising, so a
        report can still be written).
    """
    t_start = time.perf_counter()
    started = time.strftime("%Y-%m-%d %H:%M:%S %z")
    spec = study_spec(spec, quick=quick)
    design, scales = design_of(spec)
    # the problem is built (and checked) before any computation
    prob_of_spec = study_problem(spec, design) if problem is None else None
    if problem is not None:
        from .design import DesignProblem

        if not isinstance(problem, DesignProblem):
            raise ParameterError("problem", problem, "a DesignProblem or None")
    units = _Units(scales)
    data: dict = {"schema": "cranksynth.report/1", "kind": "study", "title": spec["name"],
                  "description": spec.get("description", ""), "notes": []}
    objects: dict = {"design": design, "scales": scales}
    failures: list[str] = []
    timings: dict = {}

    # -- the design in both unit systems -------------------------------------
    dd = {"dimensionless": {k: _f(getattr(design, k)) for k in DESIGN_FIELDS},
          "variant": design.variant, "si": None, "scales": None}
    if scales is not None:
        rod = {k: _f(v) for k, v in spec["rod"].items()}
        for k in ("mu_c", "mu_b", "mu_s"):
            rod.setdefault(k, 0.0)
        rod["rhoAL"] = _f(rod["rho"] * rod["A"] * rod["L"])
        dd["si"] = rod
        dd["scales"] = {"omega_1t": _f(scales.omega_1t), "f_1t_hz": _f(scales.omega_1t / (2 * math.pi)),
                        "rpm_at_omega_1": units.rpm(1.0), "length": _f(scales.length),
                        "time": _f(scales.time)}
    data["design"] = dd

    r_cfg = spec["response"]
    lo, hi = (float(w) for w in r_cfg["omega"])
    near = float(spec["instability"]["near"])
    steps = [(n, w) for n, _, w in STEPS
             if not (n == "optimization" and spec.get("optimization") is None and problem is None)
             and not (n == "pd_branches" and not r_cfg.get("pd_branches", True))]
    text = {n: t for n, t, _ in STEPS}

    def section(name: str, fn: Callable[[], None], required: bool = False) -> None:
        bar.start(name, text[name])
        t0 = time.perf_counter()
        try:
            fn()
        except (ConvergenceError, np.linalg.LinAlgError) as exc:
            if required:
                raise
            msg = f"{text[name]} failed: {exc}"
            failures.append(msg)
            data.setdefault(name, {})["error"] = str(exc)
            data["notes"].append(msg)
        finally:
            timings[name] = time.perf_counter() - t0
            bar.finish()

    with _Steps(steps, progress) as bar:
        # -- 1. frequency response ---------------------------------------------
        def response() -> None:
            from .continuation import frequency_response

            def cb(w: float) -> None:
                bar.fraction((w - lo) / (hi - lo))

            br = frequency_response(design, omega=(lo, hi), progress=cb)
            objects["branch"] = br
            d = _branch_data(br, units)
            d.update({"omega_range": [lo, hi], "rpm_range": [units.rpm(lo), units.rpm(hi)],
                      "complete": bool(br.complete)})
            i = int(np.argmax(br.amplitude))
            d["peak"] = {"omega": _f(br.omega[i]), "rpm": units.rpm(br.omega[i]),
                         "amplitude": _f(br.amplitude[i]), "amplitude_mm": units.mm(br.amplitude[i])}
            unstable = [(a, b) for a, b, st in _runs(br.stable) if not st]
            spans = [sorted((float(br.omega[a]), float(br.omega[b - 1]))) for a, b in unstable]
            d["unstable_intervals"] = [{"omega_from": _f(w0), "omega_to": _f(w1), "rpm_from": units.rpm(w0),
                                        "rpm_to": units.rpm(w1)} for w0, w1 in spans]
            data["response"] = d
            if not d["complete"]:
                raise ConvergenceError(f"the frequency response stopped at Omega="
                                       f"{float(br.omega[-1]):.6g} before {hi:g}: {br.stop_detail}")

        if "response" in dict(steps):
            section("response", response, required=True)

        # -- 1b. period-2 branches -----------------------------------------------
        def pd_branches() -> None:
            br = objects["branch"]
            from .continuation import ContinuationOptions, period_doubled_branches

            pdl = period_doubled_branches(br, (lo, hi), ContinuationOptions(
                max_steps=int(r_cfg.get("pd_max_steps", 2000))))
            objects["pd_branches"] = pdl
            data["pd_branches"] = {"branches": [{"from": pd.label, "from_omega": _f(pd.omega),
                                                 "from_rpm": units.rpm(pd.omega),
                                                 **_branch_data(b, units)} for pd, b in pdl]}

        if "pd_branches" in dict(steps):
            section("pd_branches", pd_branches)

        # -- 2. operating speed -------------------------------------------------------
        def operating() -> None:
            from .collocation import periodic_orbit

            op = spec.get("operating") or {}
            if "rpm" in op:                       # study_spec: only with an SI rod
                w = scales.omega_from_rpm(float(op["rpm"]))
            elif "omega" in op:
                w = float(op["omega"])
            else:
                w = 0.5 * (lo + hi)
                data["notes"].append(f"No operating speed was given: the operating-speed section uses "
                                     f"the middle of the response range, Omega = {w:.6g}.")
            orb = periodic_orbit(design, w)
            objects["operating_orbit"] = orb
            amps = orb.harmonics(int(spec["harmonics"]["kmax"]))[0]
            data["operating"] = {
                "omega": _f(w), "rpm": units.rpm(w), "amplitude": _f(orb.amplitude),
                "amplitude_mm": units.mm(orb.amplitude), "stable": bool(orb.stable),
                "spectral_radius": _f(orb.spectral_radius), "multipliers": _mults(orb.multipliers),
                "multiplier_moduli": _arr(np.abs(orb.multipliers)),
                "harmonics": [{"order": n, "amplitude": _f(a), "amplitude_mm": units.mm(a)}
                              for n, a in enumerate(amps) if n >= 1]}

        section("operating", operating)

        # -- 3. instability interval and tongue -------------------------------------
        def instability() -> None:
            from .continuation import instability_width

            iv = instability_width(design, near=near)
            objects["instability"] = iv
            data["instability"] = instability_data(iv, units)

        section("instability", instability)

        def tongue() -> None:
            from .continuation import special_point_curve

            iv = objects.get("instability")
            t_cfg = spec["tongue"]
            par = t_cfg.get("parameter", "xi")
            if iv is None or (iv.pd1 or iv.pd2) is None:
                data["tongue"] = {"parameter": par, "available": False,
                                  "note": "the response at the parametric resonance is stable: "
                                          "no period doubling to continue"}
                return
            from .continuation import TongueOptions

            bounds, om = tongue_bounds(design, par, near, t_cfg.get("bounds"), t_cfg.get("omega"))
            ds = float(t_cfg.get("ds_max", 0.01))
            cv = special_point_curve(iv.pd1 or iv.pd2, par, bounds, omega=om,
                                     options=TongueOptions(ds_max=ds, ds0=min(0.005, ds)))
            objects["tongue"] = cv
            data["tongue"] = tongue_data(cv, design, bounds, om, units)

        section("tongue", tongue)

        # -- 4. superharmonics ----------------------------------------------------
        def superharmonic() -> None:
            from .collocation import periodic_orbit

            s_lo, s_hi, n = spec["superharmonic"]["S"]
            grid = np.linspace(float(s_lo), float(s_hi), int(n))
            curves = []
            total = len(spec["superharmonic"]["orders"]) * (len(grid) + 1)
            done = 0
            for order in spec["superharmonic"]["orders"]:
                order = int(order)
                w = 1.0 / order
                amps, prev = [], None
                for s in grid:
                    prev = periodic_orbit(design.replace(S=float(s)), w, guess=prev)
                    amps.append(prev.harmonic(order))
                    done += 1
                    bar.fraction(done / total)
                at = periodic_orbit(design, w).harmonic(order)
                done += 1
                i = int(np.argmin(amps))
                curves.append({"order": order, "omega": _f(w), "rpm": units.rpm(w),
                               "amplitude": _arr(amps), "at_design": _f(at), "at_design_mm": units.mm(at),
                               "grid_min_S": _f(grid[i]), "grid_min_amplitude": _f(amps[i])})
            data["superharmonic"] = {"S": _arr(grid), "design_S": _f(design.S), "curves": curves}

        section("superharmonic", superharmonic)

        def harmonics() -> None:
            from .collocation import periodic_orbit

            h_cfg = spec["harmonics"]
            kmax = int(h_cfg["kmax"])
            w_lo, w_hi, n = h_cfg["omega"]
            w_lo, w_hi = max(float(w_lo), lo), min(float(w_hi), hi)
            grid = np.linspace(w_lo, w_hi, int(n))
            rows, prev = [], None
            for j, w in enumerate(grid):
                # warm-started run-up: follows the branch as the machine speeds up
                prev = periodic_orbit(design, float(w), guess=prev)
                rows.append(prev.harmonics(kmax)[0][1:])
                bar.fraction((j + 1) / len(grid))
            H = np.array(rows)
            peaks = []
            for order in range(2, kmax + 1):
                m = (grid >= 0.85 / order) & (grid <= 1.15 / order)
                if m.sum() < 3:
                    continue
                idx = np.flatnonzero(m)
                j = int(idx[np.argmax(H[idx, order - 1])])
                peaks.append({"order": order, "omega": _f(grid[j]), "rpm": units.rpm(grid[j]),
                              "amplitude": _f(H[j, order - 1]), "amplitude_mm": units.mm(H[j, order - 1]),
                              "interior": bool(idx[0] < j < idx[-1])})
            data["harmonics"] = {"kmax": kmax, "omega": _arr(grid), "n_points": len(grid),
                                 "omega_range": [_f(w_lo), _f(w_hi)],
                                 "amplitude": [_arr(H[:, k]) for k in range(kmax)],
                                 "superharmonic_peaks": peaks}

        section("harmonics", harmonics)

        # -- 5. MMS ------------------------------------------------------------------
        def mms() -> None:
            mod, why = _mms()
            d = {"available": mod is not None, "note": why or "", "special_points": [],
                 "comparison": [], "curves": [], "suppressing_S": []}
            data["mms"] = d
            if mod is None:
                data["notes"].append("The multiple-scales comparison is not in this report: " + why + ".")
                return
            fn = getattr(mod, "predicted_special_points", None)
            if fn is None:
                d["available"] = False
                d["note"] = "cranksynth.mms has no predicted_special_points(design)"
                data["notes"].append(f"The multiple-scales comparison is not in this report: {d['note']}.")
                return
            pts = list(fn(design))
            d["special_points"] = [_point(sp, units) if hasattr(sp, "kind") else dict(sp) for sp in pts]
            d["comparison"] = _compare(data["response"]["special_points"], d["special_points"], units)
            curves = _mms_curves(mod, design, lo, hi)
            objects["mms_curves"] = curves
            d["curves"] = [{"label": c["label"], "omega": _arr(c["omega"]), "amplitude": _arr(c["amplitude"])}
                           for c in curves]
            sup = getattr(mod, "suppressing_mass_ratio", None)
            if sup is not None:
                for order in (2, 3):
                    try:
                        vals = np.atleast_1d(sup(order))
                    except Exception as exc:  # noqa: BLE001 - an analytical hint must not stop the report
                        d["note"] += f" suppressing_mass_ratio({order}) failed: {exc}."
                        continue
                    d["suppressing_S"].append({"order": order, "S": _arr(vals)})

        section("mms", mms)

        # -- 6. optimization ----------------------------------------------------------
        def optimization() -> None:
            from .design import optimize

            method = (spec.get("optimization") or {}).get("method", "scp")
            prob = problem if problem is not None else prob_of_spec
            res = optimize(prob, method=method, certify=True)
            objects["optimization"] = res
            data["optimization"] = optimization_data(res, units)
            after = None
            try:
                from .continuation import frequency_response

                after = frequency_response(res.design, omega=(lo, hi))
            except ConvergenceError as exc:
                data["optimization"]["response_after_error"] = str(exc)
            objects["response_after"] = after
            if after is not None:
                data["optimization"]["response_after"] = _branch_data(after, units)
            if not res.success:
                # an infeasible or unconverged optimization is a failure of the study (exit 1),
                # as it is for `cranksynth optimize`; the report still shows what was reached
                msg = f"design optimization did not succeed: {res.message}"
                failures.append(msg)
                data["notes"].append(msg)

        if "optimization" in dict(steps):
            section("optimization", optimization)
        else:
            data["optimization"] = None

    timings["total"] = time.perf_counter() - t_start
    data["provenance"] = {
        "source": source, "quick": bool(quick), "started": started, "versions": _versions(),
        "git_commit": _git_commit(), "platform": platform.platform(),
        "cpu_count": _cpu_count(), "command": " ".join(sys.argv) if sys.argv else "",
        "options": {"collocation": _options_dict("collocation"),
                    "continuation": _options_dict("continuation")},
        "timings": {k: _f(v) for k, v in timings.items()}, "spec": spec,
    }
    data["failures"] = list(failures)
    return StudyResult(data=data, objects=objects, failures=failures)


def tongue_bounds(design: Design, parameter: str, near: float, bounds=None, omega=None):
    """Default bounds of a tongue: parameter in [0, 3 x its value] (xi < 0.99),
    Omega in [0.6, 1.5] x near."""
    v = getattr(design, parameter)
    if not bounds:
        bounds = [0.0, min(0.99, 3.0 * v)] if parameter == "xi" else [0.0, max(3.0 * v, 1.0)]
    if not omega:
        omega = [0.6 * near, 1.5 * near]
    return (float(bounds[0]), float(bounds[1])), (float(omega[0]), float(omega[1]))


def instability_data(iv, units: _Units | None = None) -> dict:
    """JSON-ready numbers of an :class:`~cranksynth.InstabilityInterval`."""
    units = units or _Units(None)
    sc = units.scales
    return {"near": _f(iv.near), "width": _f(iv.width), "complete": bool(iv.complete),
            "status": iv.status.value,
            "width_rpm": None if sc is None else _f(iv.width * sc.omega_1t * 60 / (2 * math.pi)),
            "pd1": None if iv.pd1 is None else _point(iv.pd1, units),
            "pd2": None if iv.pd2 is None else _point(iv.pd2, units),
            "omega_range": _arr(iv.omega_range)}


def _tip_dict(w: float, q: float, par: str, units: _Units) -> dict:
    tip = {"omega": _f(w), "value": _f(q), "rpm": units.rpm(w)}
    if par == "xi" and units.scales is not None:
        tip["crank_radius_mm"] = _f(1e3 * q * units.scales.length)
    return tip


def tongue_data(cv, design, bounds, omega, units: _Units | None = None) -> dict:
    """JSON-ready numbers of a PD (or LP) curve in (Omega, parameter).

    ``tip`` is the least parameter value among the curve's turning points,
    each located by the continuation engine (an Illinois iteration on the
    tangent's parameter component to an arclength bracket of 1e-11).
    """
    units = units or _Units(None)
    par = cv.parameter
    v = design.value(par)
    tips = [{**_tip_dict(w, q, par, units), "located": True} for w, q in cv.turning_points]
    tip = dict(min(tips, key=lambda t: t["value"])) if tips else None
    return {"parameter": par, "kind": cv.kind, "available": True, "design_value": _f(v),
            "bounds": _arr(bounds), "omega_bounds": _arr(omega), "omega": _arr(cv.omega),
            "values": _arr(cv.values), "amplitude": _arr(cv.amplitude), "n_points": len(cv.omega),
            "tip": tip, "turning_points": tips,
            "stop_reason": cv.stop_detail, "complete": bool(cv.complete), "wall_time": _f(cv.wall_time),
            "margin_factor": None if tip is None or not tip["value"] else _f(v / tip["value"])}


def _cpu_count() -> int:
    import os

    return int(os.cpu_count() or 1)


def _options_dict(which: str) -> dict:
    from dataclasses import asdict

    if which == "collocation":
        from .collocation import CollocationOptions

        return {k: v for k, v in asdict(CollocationOptions()).items() if _jsonable(v)}
    from .continuation import ContinuationOptions

    return {k: v for k, v in asdict(ContinuationOptions()).items() if k != "collocation" and _jsonable(v)}


def _jsonable(v) -> bool:
    return v is None or isinstance(v, (bool, int, float, str)) or (
        isinstance(v, (list, tuple)) and all(isinstance(x, (bool, int, float, str)) for x in v))


def _runs(stable) -> list[tuple[int, int, bool]]:
    s = np.asarray(stable, bool)
    if not len(s):
        return []
    cuts = np.flatnonzero(s[1:] != s[:-1]) + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [len(s)]])
    return [(int(a), int(b), bool(s[a])) for a, b in zip(starts, ends, strict=True)]


def _compare(numeric: list, predicted: list, units: _Units) -> list:
    """Pair each numerical LP/PD with the nearest unused MMS point of its kind."""
    rows, used = [], set()
    for sp in numeric:
        cands = [(abs(p["omega"] - sp["omega"]), j) for j, p in enumerate(predicted)
                 if p.get("kind") == sp["kind"] and j not in used and p.get("omega") is not None]
        row = {"kind": sp["kind"], "label": sp["label"], "omega_numerics": sp["omega"],
               "rpm_numerics": sp["rpm"], "omega_mms": None, "rpm_mms": None, "difference": None,
               "relative_difference": None, "mms_label": ""}
        if cands:
            _, j = min(cands)
            used.add(j)
            p = predicted[j]
            row.update({"omega_mms": _f(p["omega"]), "rpm_mms": units.rpm(p["omega"]),
                        "difference": _f(p["omega"] - sp["omega"]),
                        "relative_difference": _f((p["omega"] - sp["omega"]) / sp["omega"]),
                        "mms_label": p.get("label", "")})
        rows.append(row)
    for j, p in enumerate(predicted):
        if j not in used:
            rows.append({"kind": p.get("kind", ""), "label": "", "omega_numerics": None, "rpm_numerics": None,
                         "omega_mms": _f(p.get("omega")), "rpm_mms": units.rpm(p.get("omega")),
                         "difference": None, "relative_difference": None, "mms_label": p.get("label", "")})
    return rows


#: Names under which :mod:`cranksynth.mms` may offer frequency-response curves,
#: called as ``fn(design, omega=(lo, hi))``.
MMS_CURVE_FUNCTIONS = ("frequency_response", "response_curve", "frequency_response_curves", "response_curves")


def _mms_curves(mod, design: Design, lo: float, hi: float) -> list[dict]:
    """MMS amplitude curves, whatever container the module returns: an object
    or dict with ``omega`` and ``amplitude``, or a list/dict of those."""
    out: list[dict] = []

    def take(obj, label: str) -> None:
        get = (lambda k: obj.get(k)) if isinstance(obj, dict) else (lambda k: getattr(obj, k, None))
        w, a = get("omega"), get("amplitude")
        if w is not None and a is not None and np.size(w) == np.size(a) and np.size(w) > 1:
            out.append({"label": str(get("label") or get("name") or label), "omega": np.asarray(w, float),
                        "amplitude": np.asarray(a, float)})

    for name in MMS_CURVE_FUNCTIONS:
        fn = getattr(mod, name, None)
        if not callable(fn):
            continue
        try:
            res = fn(design, omega=(lo, hi))
        except Exception:  # noqa: BLE001 - an analytical overlay must not stop the report
            continue
        if isinstance(res, dict) and "omega" not in res:
            items = [(f"MMS {k}", v) for k, v in res.items()]
        elif isinstance(res, (list, tuple)):
            items = [(f"MMS curve {i + 1}", v) for i, v in enumerate(res)]
        else:
            items = [("MMS", res)]
        for label, item in items:
            take(item, label)
        if out:
            break
    return out


def certificate_data(cert, units: _Units | None = None) -> dict | None:
    """The numbers of a band certificate (or a list of them: the first is shown)."""
    if cert is None:
        return None
    units = units or _Units(None)
    if isinstance(cert, (list, tuple)):
        items = [certificate_data(c, units) for c in cert]
        return {**items[0], "all": items}
    get = lambda k, default=None: getattr(cert, k, default)  # noqa: E731
    inner = get("certificate")
    sample = get("sample_omega")
    rho = get("rho")
    out = {
        "type": type(cert).__name__,
        "certified": bool(get("certified", get("verified", False))),
        "verified": bool(get("verified", getattr(inner, "verified", False))),
        "status": str(get("status", getattr(inner, "status", ""))),
        "claim": str(get("claim", "")), "reasons": [str(r) for r in (get("reasons") or ())],
        "rho_max": _f(get("rho_max")), "omega": _arr(get("omega")) if get("omega") is not None else None,
        "rpm": None, "sample_omega": _arr(sample) if sample is not None else [],
        "rho": _arr(rho) if rho is not None else [],
        "spectral_radius": _arr(get("spectral_radius")) if get("spectral_radius") is not None else [],
        "branch_omega": _arr(get("branch_omega")) if get("branch_omega") is not None else [],
        "branch_spectral_radius": _arr(get("branch_spectral_radius"))
        if get("branch_spectral_radius") is not None else [],
        "n_samples": 0 if sample is None else int(np.size(sample)),
        "max_rho": None if rho is None or not np.size(rho) else _f(np.max(rho)),
        "solver": str(getattr(inner, "solver", "")),
        "wall_time": _f(get("wall_time")),
    }
    if out["omega"] and units.scales is not None:
        out["rpm"] = [units.rpm(w) for w in out["omega"]]
    return out


def optimization_data(res, units: _Units | None = None) -> dict:
    """JSON-ready numbers of an OptimizationResult (design before and after,
    every constraint sample, the history, the certificate)."""
    units = units or _Units(None)
    prob = res.problem
    start = dict(zip(prob.names, map(float, prob.start), strict=True))
    final = dict(zip(prob.names, map(float, res.z), strict=True))
    variables = [{"name": n, "lower": _f(lo), "upper": _f(hi), "start": _f(start[n]), "optimum": _f(final[n]),
                  "at_bound": bool(min(final[n] - lo, hi - final[n]) <= 1e-4 * (hi - lo))}
                 for n, (lo, hi) in prob.variables.items()]
    hist = []
    for h in res.history:
        row = {k: (_f(v) if isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)
                   else v) for k, v in dict(h).items() if k != "z"}
        if "z" in h:
            row["z"] = _arr(h["z"])
        hist.append(row)
    start_obj = None
    for h in res.history:
        if "objective" in h:
            start_obj = _f(h["objective"])
            break
    from .design.optimize import sample_name

    index = dict(res.info.get("constraint_index", {}) or {})
    # "label" is the internal sample label (stable, for programs); "constraint" names the
    # sample as the problem file wrote it (for people)
    cons = [{"label": k, "constraint": sample_name(prob, index, k), "value": _f(v),
             "satisfied": bool(v >= -1e-12)} for k, v in res.constraints.items()]
    binding = sorted(cons, key=lambda c: abs(c["value"]) if c["value"] is not None else math.inf)
    return {
        "name": prob.name, "method": res.method, "success": bool(res.success), "message": res.message,
        "iterations": int(res.iterations), "objective": _f(res.objective), "objective_start": start_obj,
        "objective_type": prob.objective.as_dict().get("type", ""), "problem": _plain(prob.as_dict()),
        "variables": variables, "max_violation": _f(res.max_violation), "constraints": cons,
        "n_constraints": len(cons), "n_satisfied": sum(c["satisfied"] for c in cons),
        "tightest": binding[:3],
        "design": {k: _f(getattr(res.design, k)) for k in DESIGN_FIELDS},
        "history": hist, "timings": {k: _f(v) for k, v in dict(res.timings).items()},
        "certificate": certificate_data(res.certificate, units),
        "info": _plain(res.info),
    }


def _plain(obj):
    """Numbers as floats (NaN -> None), tuples as lists: JSON-ready."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _f(obj)
    if isinstance(obj, complex):
        return [_f(obj.real), _f(obj.imag)]
    if obj is None or isinstance(obj, str):
        return obj
    if hasattr(obj, "as_dict"):
        return _plain(obj.as_dict())
    return str(obj)


def load_study_file(path: str) -> tuple[dict | None, object]:
    """Read a study or problem TOML file, checking every table strictly.

    Returns
    -------
    (spec, problem)
        A study file (tables among :data:`STUDY_KEYS`) gives ``(spec, None)``;
        a design-problem file (``objective``, ``variables``, ``base`` or
        ``physical``, see :meth:`cranksynth.DesignProblem.from_toml`) gives the
        study of its base design (its ``[physical]`` rod if any, so the report
        is in SI units) and the problem; an optional ``[report]`` table
        (keys :data:`REPORT_KEYS`) holds study settings for it (e.g.
        ``response = {omega = [0.3, 2.5]}``).

    Raises
    ------
    ParameterError
        Missing or malformed file (named ``file``), or a malformed table
        (named by its dotted key: ``operating.rmp``, ``report.response.omega``,
        ``physical.bogus``...).
    """
    from ._util.toml import load_toml

    raw = load_toml(path)
    if any(k in raw for k in ("objective", "variables", "base", "physical", "constraints")):
        from .design import DesignProblem

        prob = DesignProblem.from_dict(raw)
        report = raw.get("report", {})
        _check_tables(report, "report", REPORT_KEYS)
        spec = dict(report)
        if "physical" in raw:
            spec["rod"] = {k: v for k, v in raw["physical"].items() if k != "variant"}
            spec["variant"] = prob.base.variant
            d, _ = design_of(study_spec(spec))
            if any(abs(getattr(d, k) - getattr(prob.base, k)) > 1e-12 * max(1.0, abs(getattr(d, k)))
                   for k in DESIGN_FIELDS):
                # [base] overrides parts of the physical rod: the report uses the
                # dimensionless design (the SI columns would not match it)
                spec.pop("rod")
                spec["design"] = {k: getattr(prob.base, k) for k in DESIGN_FIELDS}
        else:
            spec["design"] = {k: getattr(prob.base, k) for k in DESIGN_FIELDS}
            spec["variant"] = prob.base.variant
        spec.setdefault("name", f"Design problem: {prob.name}")
        _report_spec_errors(spec)
        return spec, prob
    full = study_spec(raw)          # every table checked now, before any computation
    study_problem(full, design_of(full)[0])
    return raw, None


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
