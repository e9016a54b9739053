"""Declarative design problems: what to vary, what to minimize, what to respect."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from cranksynth._util.fields import strict_fields
from cranksynth._util.tables import check_keys, require, suggestion, table
from cranksynth._util.toml import load_toml, naming_file
from cranksynth.analysis.design.terms import CONSTRAINTS, OBJECTIVES, Term, Weighted, make_term
from cranksynth.core.model import check_system, contract
from cranksynth.errors import ParameterError, check_finite
from cranksynth.rod.params import DESIGN_FIELDS, DESIGN_KEYS, PHYSICAL_REQUIRED, PHYSICAL_ROD_KEYS, Design
from cranksynth.rod.slider import SliderForce

#: Tables of a problem file (``report`` holds study settings for ``cranksynth report``;
#: ``physical`` is the former name of ``rod``, still read, with a deprecation note).
TOP_KEYS = ("name", "base", "rod", "physical", "variables", "objective", "constraints", "report")

# The fields of a problem file's [rod] table are params.PHYSICAL_ROD_KEYS (SI units; the
# first seven are required; the distributed rod's section keys with model = "distributed").


class RodTableDeprecation(FutureWarning):
    """A problem file names its SI rod table ``[physical]``: the name is now ``[rod]``
    (as in study files); the old name is still read."""


def _checked_bounds(model, name: str, bounds: object) -> tuple[float, float]:
    """A design variable's bounds (lo, hi): a design parameter of the model, lo < hi, both
    inside its domain."""
    if name not in model.design_parameters:
        raise ParameterError("variables", name, f"names among {model.design_parameters}",
                             suggestion(name, model.design_parameters))
    if isinstance(bounds, (str, bytes)) or not hasattr(bounds, "__len__") or len(bounds) != 2:
        raise ParameterError(name, bounds, "bounds (lo, hi)")
    lo, hi = (check_finite(name, b) for b in bounds)
    if not lo < hi:
        raise ParameterError(name, bounds, "bounds with lo < hi (the range is empty)")
    for v in (lo, hi):
        try:
            model.check_value(name, v)
        except ParameterError as exc:
            raise ParameterError(name, bounds,
                                 f"bounds inside the domain of {name}: {exc.allowed}") from None
    return lo, hi


@strict_fields
@dataclass(frozen=True)
class DesignProblem:
    """A design optimization problem.

    Parameters
    ----------
    base : Design or Configured
        Fixed values of the parameters that are not varied, and the start
        (a rod Design, or any model's ``model.at(...)``).
    variables : dict
        ``{name: (lo, hi)}`` for names among the model's design parameters
        (the rod: S, xi, mu2, mu3, mu4; the distributed rod also eta, alpha2,
        alpha3); each range must lie in the parameter's domain (the rod: xi in
        (0, 0.95], mu2 in [0, 1], the others >= 0; eta in (0, 0.2], alpha2,
        alpha3 in (0, 100]).
    objective : Term
        An objective from :mod:`cranksynth.analysis.design` (minimized).
    constraints : sequence of Term
        Constraints ``g >= 0`` (floquet_margin, amplitude_limit, ...).
    name : str
        For reports.
    start_values : sequence of float, optional
        The optimizers' start: one value per variable (in the order of
        ``variables``), each inside its bounds.  Default: the base design's
        values, clipped into the bounds.

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth import design as dz
    >>> prob = dz.DesignProblem(base=cs.Design(S=0.5, xi=0.01, mu2=0.02),
    ...     variables={"S": (0.0, 1.0)}, objective=dz.superharmonic_amplitude(2, 0.5))
    >>> prob.start.tolist()
    [0.5]
    """

    base: object
    variables: dict
    objective: Term
    constraints: tuple = ()
    name: str = "design problem"
    start_values: tuple | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        check_system(self.base, "base")
        model = self.base.model
        if not isinstance(self.variables, dict) or not self.variables:
            raise ParameterError("variables", self.variables, "a non-empty {name: (lo, hi)} mapping")
        if not isinstance(self.name, str):
            raise ParameterError("name", self.name, "a string")
        clean = {name: _checked_bounds(model, name, bounds) for name, bounds in self.variables.items()}
        object.__setattr__(self, "variables", clean)
        self._check_slider_force()
        if not isinstance(self.objective, Term):
            raise ParameterError("objective", self.objective, f"an objective term ({sorted(OBJECTIVES)})")
        cons = tuple(self.constraints)
        for c in cons:
            if not isinstance(c, Term) or isinstance(c, Weighted):
                raise ParameterError("constraints", c, f"constraint terms ({sorted(CONSTRAINTS)})")
        object.__setattr__(self, "constraints", cons)
        if self.start_values is not None:
            object.__setattr__(self, "start_values", self._checked_start(self.start_values))

    def _check_slider_force(self) -> None:
        """A base with a slider force keeps it fixed over the box: refuse bounds of eta or
        alpha2 at which the force alone would buckle the rod (the static buckling load
        1/(pi^2 (1 + pi^2 alpha2 eta^2)) is least at their upper bounds), naming the variable."""
        if contract(self.base.model).slider_force is None:
            return
        upper = {n: hi for n, (_, hi) in self.variables.items() if n in ("eta", "alpha2")}
        if not upper:
            return
        try:
            self.base.replace(**upper)
        except ParameterError as exc:
            if exc.name != "slider_force":
                raise
            name = max(upper, key=lambda n: upper[n] / self.base.value(n))
            corner = ", ".join(f"{n}={v:g}" for n, v in upper.items())
            peak = self.base.slider_force.largest()[0]
            raise ParameterError(name, self.variables[name], "upper bounds at which the rod's static "
                                 f"buckling load stays above the slider force's largest value {peak:.6g}",
                                 f"at {corner} the force alone buckles the rod") from None

    def _checked_start(self, values: object) -> tuple:
        """``values`` as one float per variable, each inside its bounds, or a ParameterError
        (a start outside the box would be clipped into it without a word)."""
        names = list(self.variables)
        box = ", ".join(f"{n} in [{lo:g}, {hi:g}]" for n, (lo, hi) in self.variables.items())
        allowed = f"{len(names)} values ({box})"
        if isinstance(values, (str, bytes)) or not hasattr(values, "__len__") or len(values) != len(names):
            raise ParameterError("start_values", values, allowed)
        out = []
        for n, v in zip(names, values, strict=True):
            x = check_finite(f"start_values.{n}", v)
            lo, hi = self.variables[n]
            if not lo <= x <= hi:
                raise ParameterError(f"start_values.{n}", v, f"[{lo:g}, {hi:g}] (the bounds of {n})")
            out.append(x)
        return tuple(out)

    @property
    def names(self) -> tuple:
        return tuple(self.variables)

    @property
    def lower(self) -> np.ndarray:
        return np.array([b[0] for b in self.variables.values()])

    @property
    def upper(self) -> np.ndarray:
        return np.array([b[1] for b in self.variables.values()])

    @property
    def columns(self) -> list[int]:
        """Gradient columns (indices into the model's design parameters) of the variables."""
        fields = self.base.model.design_parameters
        return [fields.index(n) for n in self.names]

    @property
    def start(self) -> np.ndarray:
        """The start point: ``start_values`` if given, else the base design's values clipped.

        ``start_values`` lie inside the bounds (checked when the problem is made).
        """
        if self.start_values is not None:
            return np.array(self.start_values, float)
        z = np.array([self.base.value(n) for n in self.names], float)
        return np.clip(z, self.lower, self.upper)

    def design(self, z):
        """The configured system (a Design for the rod) for variable values z."""
        return self.base.replace(**{n: float(v) for n, v in zip(self.names, z, strict=True)})

    def with_start(self, z) -> DesignProblem:
        return DesignProblem(self.base, self.variables, self.objective, self.constraints,
                             self.name, tuple(float(v) for v in z))

    def as_dict(self) -> dict:
        return {"name": self.name, "base": self.base.as_dict(),
                "variables": {k: list(v) for k, v in self.variables.items()},
                "objective": self.objective.as_dict(),
                "constraints": [c.as_dict() for c in self.constraints]}

    @classmethod
    def from_dict(cls, data: dict) -> DesignProblem:
        """Build from a dict with tables base (or rod), variables, objective, constraints.

        Every table is read strictly: unknown keys are errors naming the key
        (with a did-you-mean), numbers must be numbers and integers integers.
        The SI rod table is ``[rod]`` (as in study files); ``[physical]``, its
        former name, is still read and gives a :class:`RodTableDeprecation`
        warning.

        Raises
        ------
        ParameterError
            Naming the field, e.g. ``rod.bogus``, ``variables.S``, ``rho_max``.
        """
        if not isinstance(data, dict):
            raise ParameterError("problem", data, "a table")
        check_keys(data, TOP_KEYS, "", "a table of a problem file")
        if "report" in data and not isinstance(data["report"], dict):
            raise ParameterError("report", data["report"], "a table of study settings")
        name = data.get("name", "design problem")
        if not isinstance(name, str):
            raise ParameterError("name", name, "a string")
        objective, constraints = _terms_of(data)
        return cls(base=_base_of(data), variables=_variables_of(data), objective=objective,
                   constraints=constraints, name=name)

    @classmethod
    def from_toml(cls, path: str) -> DesignProblem:
        """Load a problem file (see docs/optimization.md for the format).

        Raises
        ------
        ParameterError
            The file is missing or not TOML (named ``file``), or a field is
            malformed (see :meth:`from_dict`).
        """
        data = load_toml(path)
        with naming_file(path):
            return cls.from_dict(data)


def _base_of(data: dict) -> Design:
    """The base design of a problem file: its [rod] (SI) or its [base], not both."""
    if "rod" in data and "physical" in data:
        raise ParameterError("physical", data["physical"], "one SI rod table: [rod] ([physical] is "
                             "its former name)", "the file has both")
    where = "rod" if "rod" in data else "physical" if "physical" in data else None
    if where is None:
        if "base" not in data:
            raise ParameterError("base", None, "a [base] table with S, xi, mu2 (and mu3, mu4, "
                                 "variant), or a [rod] table in SI units")
        b = table(data["base"], "base", "a table with S, xi, mu2 (and mu3, mu4, variant)")
        check_keys(b, DESIGN_KEYS, "base")
        require(b, ("S", "xi", "mu2"), "base")
        return Design(**b)
    if where == "physical":
        warnings.warn("the problem file's [physical] table is now called [rod] (as in study files); "
                      "[physical] is still read", RodTableDeprecation, stacklevel=3)
    rod = dict(table(data[where], where, "a table of SI rod fields (" + ", ".join(PHYSICAL_ROD_KEYS) + ")"))
    force = None
    if "slider_force" in rod:
        # the exact or the distributed rod's gas or process force [N] (a [rod.slider_force] table)
        force = SliderForce.from_table(rod.pop("slider_force"), f"{where}.slider_force")
    check_keys(rod, PHYSICAL_ROD_KEYS, where)
    require(rod, PHYSICAL_REQUIRED, where, f"a [{where}] table with every one of "
            + ", ".join(PHYSICAL_REQUIRED) + " (SI units)")
    if "base" in data:
        # every dimensionless field is the rod's (xi = r/L, S = m_slider/(rho A L), ...): an
        # override would run one design and print the hardware of another
        raise ParameterError("base", data["base"], f"no [base] table with [{where}]: the SI rod gives "
                             f"{', '.join(DESIGN_FIELDS)}; change its SI values instead",
                             f"a [base] value would contradict the [{where}] hardware")
    try:
        base, _ = Design.from_physical(**rod, **({} if force is None else {"slider_force": force}))
    except ParameterError as exc:
        raise ParameterError(f"{where}.{exc.name}", exc.value, exc.allowed, exc.why) from None
    return base


def _variables_of(data: dict) -> dict:
    if "variables" not in data:
        raise ParameterError("variables", None, "a table {name = [lo, hi]}")
    variables = table(data["variables"], "variables", "a table {name = [lo, hi]}")
    bounds = {}
    for k, v in variables.items():
        if not isinstance(v, (list, tuple)) or len(v) != 2:
            raise ParameterError(f"variables.{k}", v, "[lo, hi]")
        bounds[k] = tuple(v)
    return bounds


def _terms_of(data: dict) -> tuple[Term, tuple]:
    if "objective" not in data:
        raise ParameterError("objective", None, "an [objective] table with a type")
    objective = make_term(data["objective"], OBJECTIVES, "[objective]")
    cons = data.get("constraints", [])
    if not isinstance(cons, list):
        raise ParameterError("constraints", cons, "an array of tables [[constraints]]")
    return objective, tuple(make_term(c, CONSTRAINTS, f"[[constraints]] {i}")
                            for i, c in enumerate(cons, start=1))
