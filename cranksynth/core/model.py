"""The model contract: a forced first-order ODE with named parameters.

Every numerical method of cranksynth (collocation, Floquet, continuation,
sensitivities, simulation, the design terms and certificates) works through
this contract and nothing else, so it runs on any model of any state
dimension n (docs/architecture.md):

* a :class:`Model` has a ``name``, a state dimension ``n`` and an ordered
  tuple of ``parameter_names`` whose last entry is always ``"omega"``, the
  angular frequency of the forcing (the period of the forced response is
  ``2 pi k / omega``); :meth:`Model.expression` returns the CasADi SX
  right-hand side ``x' = f(t, x, p)`` for symbols ``t`` (scalar), ``x``
  (n x 1) and ``p`` (parameters in that order);
* a configured system (``model.at(**values)``, a :class:`Configured`, or the
  rod's :class:`~cranksynth.rod.params.Design`) fixes every parameter but omega
  and offers ``model``, ``vector(omega)`` (the numeric parameter vector),
  ``value(name)`` and ``replace(**changes)``.

Models are pure factories (they build expressions, they hold no numerical
state); they compare and hash by identity, and the numerical layers cache
their compiled functions per model object.  :class:`ForcedODE` is the user's
way in: a Python function of CasADi symbols is all it takes.

A model's optional members (grouped by the protocols :class:`StageBlocks`,
:class:`RodGeometry`, :class:`ModalInfo` and :class:`ContinuationHints`) are
resolved once per model object by :func:`contract`, into a frozen
:class:`ModelContract` with the defaults filled in and each member's kind
checked; the numerical layers read that object, never the members by name.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from typing import Protocol, runtime_checkable

import casadi as ca
import numpy as np

from cranksynth._util.fields import strict_fields
from cranksynth.errors import ParameterError, check_finite, check_int

#: Largest state dimension a model may have: the condensed Newton step costs
#: O(N_int (n m)^3), and n = 200 already means 800 x 800 stage blocks.
MAX_STATES = 200


class Model:
    """Base class of forced ODE models (see the module docstring).

    Subclasses set ``name``, ``n``, ``parameter_names`` (``"omega"`` last),
    ``defaults``, ``state_names`` and ``output`` and implement
    :meth:`expression`; they may override :meth:`check_value` (the domain
    of each parameter, with :meth:`domain` its ends) and :meth:`guess` (a
    cold-start guess).

    Attributes
    ----------
    name : str
    n : int
        State dimension, 1 .. MAX_STATES.
    parameter_names : tuple of str
        The order of the parameter vector; the last is ``"omega"``.
    defaults : dict
        Default value of every parameter.
    state_names : tuple of str
    output : (n,) ndarray
        Weights of the primary output ``y = output @ x``: what amplitudes,
        ``orbit.v`` and ``orbit.harmonic(k)`` refer to (the rod's mid-span
        deflection; state 0 of a :class:`ForcedODE` unless given).
    collocation_scheme : {"gauss", "radau"}
        The collocation points the model is discretized with in time, unless
        ``CollocationOptions.scheme`` names others.  Gauss
        (order 2m, the default) unless the model has strongly damped modes the
        mesh cannot resolve: Gauss maps them to multipliers near +-1, Radau IIA
        (order 2m - 1, L-stable) to 0 (:mod:`cranksynth.core._gauss`).
    output_bound : float
        The largest ``|output|`` a response of the model can mean (the rods:
        1, a deflection of one rod length); a simulation start that passes it
        has diverged and is given up at once, a simulation that passes it
        is a ConvergenceError (:func:`cranksynth.simulate`), and a start of
        :func:`cranksynth.core.collocation.periodic_orbit` that converges beyond it
        (a root of truncated equations) is a failed start.  inf (the default)
        leaves the growth tests alone (:func:`cranksynth.core.collocation.periodic_orbit`).
    periodic_forcing : bool
        True when the right-hand side is 2 pi/omega-periodic in t by
        construction (the rods: their coefficients are functions of Omega t).
        False (the default, a user's :class:`ForcedODE`): every periodic orbit
        is checked for periodicity with its period, since the collocation
        closes x(0) = x(P) for any right-hand side and an orbit of a system
        that is not periodic would not repeat.
    forcing_revolutions : int
        Crank revolutions over which the right-hand side repeats: its forced
        period is ``forcing_revolutions 2 pi / omega``.  1 (the default) for
        every model but a rod with a four-stroke slider force (a 720 deg
        table: 2).  Periodic orbits have a period multiple ``k`` that is a
        multiple of it (:func:`cranksynth.core.collocation.orbit_multiple`), so
        the default orbit of such a rod spans two revolutions.
    mesh_resolves_modes : bool
        Whether the automatic collocation mesh is refined until the
        multipliers of every mode of the linearization about x = 0 are
        resolved (:func:`cranksynth.core.collocation.intervals_for`; True by
        default; ``CollocationOptions.resolve_modes`` overrides it).  The
        distributed rod says False: resolving its second flexural mode would
        take 2-4x the intervals (docs/limitations.md).
    position_states : int
        d > 0 declares the second-order structure ``x = (q, s)`` with
        ``q' = v(p) * s`` (v a positive vector that depends on the parameters
        only, n = 2 d): the stage elimination is then reduced to the d m
        velocity stages (:mod:`cranksynth.core.collocation`).  0: no structure.

    A model may also provide ``stage_block_function(columns)``: an
    (uncompiled) CasADi Function ``(t, x, p) -> [f | df/dx | df/dp[:, columns]
    | df/dt]^T`` (columns: indices of the parameters, None for all) that
    evaluates the right-hand side and its derivatives more cheaply than
    differentiating :meth:`expression` (the distributed rod's assembled
    Jacobians).  The numerical layers then use it for every stage evaluation,
    through ``stage_block_evaluator(count, columns)`` where the model also has
    that: an object whose call ``(t (count,), x (count, n), p)`` returns the
    (count, n, 2 + n + nc) blocks of ``count`` points at once (the distributed
    rod assembles them by BLAS, :mod:`cranksynth.rod.distributed_blocks`), and
    through ``stage_second_evaluator(count)`` where the model has that too: an
    object whose call ``(t (count,), x (count, n), p, W (count, n, n))`` returns
    the (count, 2 + n + np) gradients ``[psi | dpsi/dx | dpsi/dp | dpsi/dt]`` of
    ``psi = W : df/dx`` at each point (the second derivatives of
    :mod:`cranksynth.core.sensitivity`; without it they come from the reverse
    derivative of ``stage_block_function``'s graph).
    Two more optional members serve the continuation of stiff models
    (:mod:`cranksynth.core.continuation.problems`): ``arclength_weights(values)``,
    the (n,) weights of the states in the arclength (AUTO's THU; 1 without
    it: states of very different sizes would otherwise measure the step in the
    largest only), and ``relaxation_iterations``, the corrector iterations any
    predicted point needs to relax quasi-static fields, which the step control
    does not count (0 without it); the fields of the same names of
    ``ContinuationOptions`` override both.

    cold_homotopy : tuple of (name, value)
        Parameter values from which the model's own start converges where at
        the configured values it may not (the distributed rod: a thick rod,
        eta = 0.02, whose axial field is soft enough for Newton from the
        linear response).  A cold :func:`cranksynth.core.collocation.periodic_orbit`
        that fails from the model's start solves there and continues each such
        parameter, geometrically, to its configured value.  Empty (the
        default): no such start.
    """

    name: str
    n: int
    parameter_names: tuple[str, ...]
    defaults: Mapping[str, float]
    state_names: tuple[str, ...]
    output: np.ndarray
    collocation_scheme: str = "gauss"
    output_bound: float = math.inf
    periodic_forcing: bool = False
    forcing_revolutions: int = 1
    position_states: int = 0
    mesh_resolves_modes: bool = True
    cold_homotopy: tuple[tuple[str, float], ...] = ()

    # identity comparison and hashing: caches hold one compiled function per model object
    __hash__ = object.__hash__

    def __eq__(self, other: object) -> bool:
        return self is other

    @property
    def np(self) -> int:
        """Number of parameters (omega included)."""
        return len(self.parameter_names)

    @property
    def design_parameters(self) -> tuple[str, ...]:
        """The parameters a configured system fixes (all but omega)."""
        return self.parameter_names[:-1]

    def index(self, name: str) -> int:
        """Position of a parameter in the parameter vector."""
        try:
            return self.parameter_names.index(name)
        except ValueError:
            raise ParameterError("parameter", name,
                                 f"one of {', '.join(self.parameter_names)} (model {self.name!r})") from None

    def expression(self, t: ca.SX, x: ca.SX, p: ca.SX) -> ca.SX:
        """The right-hand side ``x'`` (n x 1 SX) for symbols t, x (n) and p (np)."""
        raise NotImplementedError

    def check_value(self, name: str, value: object) -> float:
        """Validate one parameter value (finite real; omega > 0)."""
        x = check_finite(name, value)
        if name == "omega" and x <= 0.0:
            raise ParameterError(name, value, "> 0")
        return x

    def domain(self, name: str) -> tuple[float, float, bool, bool]:
        """The values :meth:`check_value` admits for one parameter:
        ``(lo, hi, lo_open, hi_open)`` (an open end is excluded; +-inf for no
        bound).  A model that narrows :meth:`check_value` overrides this too,
        so that defaults (e.g. a tongue's bounds) can be placed inside it."""
        self.index(name)
        return (0.0, math.inf, True, True) if name == "omega" else (-math.inf, math.inf, False, False)

    def guess(self, values: np.ndarray, omega: float,
              t: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """A cold-start guess of the forced response: ``(x(t), x'(t))``,
        each (len(t), n); None when the model has none (Newton then starts
        from the zero state)."""
        return None

    def at(self, **values: float) -> Configured:
        """A configured system with the given parameter values (others default).

        Raises
        ------
        ParameterError
            An unknown parameter name or an invalid value.
        """
        return Configured.of(self, values)

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r}: n={self.n}, parameters {self.parameter_names}>"

    def __getstate__(self) -> dict:
        # a pickle or copy carries the definition, not the cached contract (whose bound
        # methods are the original's): the copy resolves its own
        state = dict(self.__dict__)
        state.pop(_CACHE, None)
        return state


def domain_text(domain: tuple[float, float, bool, bool]) -> str:
    """A domain ``(lo, hi, lo_open, hi_open)`` (as :meth:`Model.domain` gives it) written as
    an interval, e.g. "(0, 0.2]"."""
    lo, hi, lo_open, hi_open = domain
    return ("(" if lo_open else "[") + f"{lo:g}, {hi:g}" + (")" if hi_open else "]")


def check_in_domain(name: str, value: object, domain: tuple[float, float, bool, bool],
                    why: str = "") -> float:
    """``value`` as a float inside ``domain`` (see :func:`domain_text`), or a ParameterError
    naming the parameter with its domain (and ``why``, if given)."""
    x = check_finite(name, value)
    lo, hi, lo_open, hi_open = domain
    if (x < lo or (lo_open and x == lo)) or (x > hi or (hi_open and x == hi)):
        raise ParameterError(name, value, domain_text(domain), why)
    return x


def _as_column(value: object, n: int, what: str) -> ca.SX:
    """The user's rhs result as an n x 1 SX, or a ParameterError naming it."""
    if isinstance(value, (list, tuple)):
        try:
            value = ca.vertcat(*[ca.SX(v) if not isinstance(v, ca.SX) else v for v in value])
        except (NotImplementedError, TypeError, RuntimeError):
            raise ParameterError(what, type(value).__name__,
                                 "CasADi SX expressions (a list of them or an SX column)") from None
    if isinstance(value, (ca.DM, int, float, np.ndarray)) and not isinstance(value, bool):
        value = ca.SX(ca.DM(value))
    if not isinstance(value, ca.SX):
        raise ParameterError(what, type(value).__name__,
                             "CasADi SX expressions (a list of them or an SX column)")
    if value.shape == (1, n) and n > 1:
        value = value.T
    if value.shape != (n, 1):
        raise ParameterError(what, f"shape {value.shape}", f"{n} entries (one per state, n={n})")
    return value


def _parameter_names(parameters: object) -> tuple[str, ...]:
    """The parameter order: the user's, with omega moved last."""
    if not isinstance(parameters, Mapping):
        raise ParameterError("parameters", parameters, "a mapping {name: default value}")
    if "omega" not in parameters:
        raise ParameterError("parameters", sorted(parameters),
                             "a mapping that includes 'omega' (the forcing angular frequency)")
    for k in parameters:
        if not isinstance(k, str) or not k.isidentifier():
            raise ParameterError("parameters", k, "names that are Python identifiers")
    return tuple(k for k in parameters if k != "omega") + ("omega",)


def _bounds(bounds: Mapping | None, names: tuple[str, ...]) -> dict[str, tuple[float, float]]:
    out = {}
    for k, b in (bounds or {}).items():
        if k not in names:
            raise ParameterError("bounds", k, f"names among {', '.join(names)}")
        try:
            lo, hi = (float(v) for v in b)
        except (TypeError, ValueError):
            raise ParameterError(f"bounds[{k}]", b, "a pair (lo, hi)") from None
        if math.isnan(lo) or math.isnan(hi) or not lo <= hi:
            raise ParameterError(f"bounds[{k}]", b, "lo <= hi")
        out[k] = (lo, hi)
    return out


def _output(output: object, n: int) -> np.ndarray:
    if output is None:
        out = np.zeros(n)
        out[0] = 1.0
        return out
    try:
        out = np.array(output, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ParameterError("output", output, f"{n} finite weights, not all zero") from None
    if out.shape != (n,) or not np.all(np.isfinite(out)) or not np.any(out):
        raise ParameterError("output", output, f"{n} finite weights, not all zero")
    return out


def _build(rhs: Callable, n: int, names: tuple[str, ...]) -> tuple:
    """The expression graph of a user's rhs, built once: a wrong rhs fails
    here, naming the problem."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", n), ca.SX.sym("p", len(names))
    pd = {k: p[i] for i, k in enumerate(names)}
    try:
        out_expr = rhs(t, x, pd)
    except ParameterError:
        raise
    except Exception as exc:  # noqa: BLE001 - any failure of user code is a bad model
        raise ParameterError("rhs", getattr(rhs, "__name__", "rhs"),
                             f"a function rhs(t, x, p) of CasADi symbols (calling it raised "
                             f"{type(exc).__name__}: {exc})") from None
    col = _as_column(out_expr, n, "rhs")
    known = [t, *ca.vertsplit(x), *ca.vertsplit(p)]
    stray = [s for s in ca.symvar(col) if not any(ca.is_equal(s, q) for q in known)]
    if stray:
        raise ParameterError("rhs", str(stray[0]),
                             "an expression in t, x and the parameters only (unknown symbol)")
    return t, x, p, col


#: What a ForcedODE's name may be (see ForcedODE.__post_init__).
_MODEL_NAME = re.compile(r"(?=.{1,64}\Z)[A-Za-z][A-Za-z0-9]*(_[A-Za-z0-9]+)*")


@strict_fields
@dataclass(frozen=True, eq=False, repr=False)
class ForcedODE(Model):
    """A user-defined forced ODE ``x' = rhs(t, x, p)``.

    Parameters
    ----------
    name : str
        Used in labels and compiled-function names: 1 to 64 ASCII letters,
        digits and single underscores, starting with a letter
        (``"duffing_soft"``, not ``"duffing (soft)"``).
    n : int
        State dimension, 1 .. 200.
    parameters : mapping
        Parameter names to default values; must include ``"omega"``, the
        forcing angular frequency (> 0; the forced period is 2 pi / omega).
    rhs : callable
        ``rhs(t, x, p)`` with ``t`` a CasADi SX scalar, ``x`` an SX column of
        n states and ``p`` a dict of SX parameter symbols; returns the n
        entries of ``x'`` (an SX column or a list of SX).  Called once, at
        construction, to build the expression graph.
    output : sequence of float, optional
        Weights of the primary output (default: state 0).
    state_names : sequence of str, optional
    bounds : mapping, optional
        ``{name: (lo, hi)}`` allowed ranges of parameters (closed; use
        ``math.inf`` for an open end); values outside raise ParameterError.

    Examples
    --------
    A damped Duffing oscillator, x'' + 2 zeta x' + x + beta x^3 = F cos(omega t):

    >>> import casadi as ca
    >>> import cranksynth as cs
    >>> def f(t, x, p):
    ...     return [x[1], -2 * p["zeta"] * x[1] - x[0] - p["beta"] * x[0] ** 3
    ...             + p["F"] * ca.cos(p["omega"] * t)]
    >>> duffing = cs.models.ForcedODE("duffing", n=2, rhs=f,
    ...     parameters={"zeta": 0.05, "beta": 0.1, "F": 0.2, "omega": 1.0})
    >>> orb = cs.periodic_orbit(duffing.at(F=0.1), omega=0.5)
    >>> orb.stable
    True
    """

    name: str
    n: int
    parameters: Mapping[str, float]
    rhs: Callable = field(repr=False)
    output: np.ndarray | None = None
    state_names: tuple | None = None
    bounds: Mapping[str, tuple[float, float]] | None = None
    _expr: tuple = field(init=False, repr=False, default=())

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _MODEL_NAME.fullmatch(self.name):
            # the name is part of CasADi function names and of cache file names: CasADi takes
            # ASCII letters, digits and single underscores only, a file name 255 bytes
            raise ParameterError("name", self.name, "1 to 64 ASCII letters, digits and single underscores, "
                                 "starting with a letter (e.g. 'duffing_soft')")
        n = check_int("n", self.n, 1, MAX_STATES)
        object.__setattr__(self, "n", n)
        names = _parameter_names(self.parameters)
        object.__setattr__(self, "parameter_names", names)
        object.__setattr__(self, "bounds", _bounds(self.bounds, names))
        object.__setattr__(self, "defaults", {k: self.check_value(k, self.parameters[k]) for k in names})
        if not callable(self.rhs):
            raise ParameterError("rhs", self.rhs, "a function rhs(t, x, p) of CasADi SX symbols")
        object.__setattr__(self, "output", _output(self.output, n))
        sn = tuple(self.state_names) if self.state_names is not None else tuple(f"x{i}" for i in range(n))
        if len(sn) != n or not all(isinstance(s, str) for s in sn):
            raise ParameterError("state_names", self.state_names, f"{n} strings")
        object.__setattr__(self, "state_names", sn)
        object.__setattr__(self, "_expr", _build(self.rhs, n, names))

    def expression(self, t: ca.SX, x: ca.SX, p: ca.SX) -> ca.SX:
        t0, x0, p0, col = self._expr
        return ca.substitute([col], [t0, x0, p0], [t, x, p])[0]

    def check_value(self, name: str, value: object) -> float:
        x = super().check_value(name, value)
        lo, hi = (self.bounds or {}).get(name, (-math.inf, math.inf))
        if not lo <= x <= hi:
            raise ParameterError(name, value, f"[{lo:g}, {hi:g}] (model {self.name!r})")
        return x

    def domain(self, name: str) -> tuple[float, float, bool, bool]:
        lo, hi, lo_open, hi_open = super().domain(name)
        b_lo, b_hi = (self.bounds or {}).get(name, (-math.inf, math.inf))
        # the closed user bounds narrow the base domain (omega > 0)
        return (max(lo, b_lo), min(hi, b_hi), lo_open and lo >= b_lo, hi_open and hi <= b_hi)

    def __reduce__(self):
        # A model travels to worker processes as its definition; the rhs must
        # itself be picklable (a module-level function, or cloudpickle).
        return (ForcedODE, (self.name, self.n, dict(self.parameters), self.rhs, self.output,
                            self.state_names, dict(self.bounds or {})))


@dataclass(frozen=True, eq=False)
class Configured:
    """A model with every parameter but omega fixed (``model.at(...)``).

    Attributes
    ----------
    model : Model
    values : tuple of (name, value)
        The design parameters, in the model's order.
    """

    model: Model
    values: tuple

    @classmethod
    def of(cls, model: Model, values: Mapping[str, float]) -> Configured:
        unknown = [k for k in values if k not in model.parameter_names]
        if unknown:
            raise ParameterError(unknown[0], values[unknown[0]],
                                 f"a parameter of model {model.name!r}: {', '.join(model.parameter_names)}")
        if "omega" in values:
            raise ParameterError("omega", values["omega"],
                                 "passed to the solver (periodic_orbit(system, omega=...)), not to at()")
        vals = tuple((k, model.check_value(k, values.get(k, model.defaults[k])))
                     for k in model.design_parameters)
        return cls(model, vals)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Configured) and self.model is other.model and self.values == other.values

    def __hash__(self) -> int:
        return hash((id(self.model), self.values))

    def __getattr__(self, name: str) -> float:
        # parameter values as attributes, as on Design (system.k, system.F)
        if name.startswith("_") or name in ("model", "values"):
            raise AttributeError(name)
        for k, v in object.__getattribute__(self, "values"):
            if k == name:
                return v
        raise AttributeError(f"{type(self).__name__} of {self.model.name!r} has no parameter {name!r}")

    def value(self, name: str) -> float:
        """The value of a design parameter."""
        for k, v in self.values:
            if k == name:
                return v
        raise ParameterError("parameter", name, f"one of {', '.join(self.model.design_parameters)}")

    def vector(self, omega: float) -> np.ndarray:
        """The parameter vector in the model's order, omega last."""
        return np.array([v for _, v in self.values] + [float(omega)])

    def replace(self, **changes: float) -> Configured:
        """A copy with some parameters changed (validated)."""
        return Configured.of(self.model, {**dict(self.values), **changes})

    def as_dict(self) -> dict:
        return {"model": self.model.name, **dict(self.values)}

    def label(self) -> str:
        """Short text for titles and legends."""
        return f"{self.model.name}: " + ", ".join(f"{k}={v:g}" for k, v in self.values)

    def __repr__(self) -> str:
        return f"Configured({self.model.name!r}, " + ", ".join(f"{k}={v!r}" for k, v in self.values) + ")"


def check_system(system: object, name: str = "system") -> object:
    """A configured system (Design or ``model.at(...)``), or ParameterError."""
    if not isinstance(getattr(system, "model", None), Model) or not callable(getattr(system, "vector", None)):
        raise ParameterError(name, type(system).__name__,
                             "a configured system: a cranksynth.Design or model.at(...)")
    return system



# ---------------------------------------------------------------------------
# The declared optional members: protocols and the resolved contract
# ---------------------------------------------------------------------------


@runtime_checkable
class StageBlocks(Protocol):
    """A model that evaluates its own stage blocks (the distributed rod, the exact rod of 2
    or more modes): every member is optional on its own, :func:`contract` resolves each.

    ``position_states`` (int, 0..n) declares ``x = (q, s)`` with ``q' = v(p) s``;
    ``stage_block_function(columns)`` is an uncompiled CasADi Function ``(t, x, p) ->
    [f | df/dx | df/dp[:, columns] | df/dt]^T``; ``stage_block_evaluator(count, columns)``
    its blocks at ``count`` points at once, (count, n, 2 + n + nc);
    ``stage_second_evaluator(count)`` the gradients of ``W : df/dx`` at ``count`` points,
    (count, 2 + n + np); ``stage_value_function()`` the Function ``(t, x, p) -> f`` alone
    (the Newton-chord corrector); ``kernel_key()`` a string naming what the model's graphs
    depend on besides the package's source (the compile cache's key)."""

    position_states: int

    def stage_block_function(self, columns: tuple[int, ...] | None = None) -> ca.Function: ...

    def stage_block_evaluator(self, count: int, columns: tuple[int, ...] | None = None) -> Callable: ...

    def stage_second_evaluator(self, count: int) -> Callable: ...

    def stage_value_function(self) -> ca.Function: ...

    def kernel_key(self) -> str: ...


@runtime_checkable
class RodGeometry(Protocol):
    """A model with a deflected shape over a span (the rods): what stresses and shapes need.

    ``shape_weights(x, derivative)``: the (len(x), n) weights of the deflection (0), slope
    (1) or curvature (2) at span positions x in [0, 1]; ``curvature_weights(x, values)``:
    the bending curvature's weights when it is not v_xx (the Timoshenko rod's theta_x, a
    function of the parameter vector ``values``); ``axial_force(t, states, rates, p, x)``:
    the axial force over rho A L^2 omega_1t^2 at span positions x, (len(t), len(x)), tension
    positive; ``axial_force_rates`` (bool): whether it needs the state rates."""

    def shape_weights(self, x: np.ndarray, derivative: int = 0) -> np.ndarray: ...

    def curvature_weights(self, x: np.ndarray, values: np.ndarray) -> np.ndarray: ...

    def axial_force(self, t: np.ndarray, states: np.ndarray, rates: np.ndarray | None,
                    p: np.ndarray, x: np.ndarray) -> np.ndarray: ...

    axial_force_rates: bool


@runtime_checkable
class ModalInfo(Protocol):
    """A model with modes: ``natural_frequencies(values, omega, kind)`` (its own, in units of
    omega_1t), ``mode_weights(mode)`` ((n,) weights of modal coordinate ``mode``, 1-based),
    ``output_rate`` ((n,) weights of the output's rate in the state) and ``slider_force``
    (the rod's slider force table, or None)."""

    output_rate: np.ndarray
    slider_force: object | None

    def natural_frequencies(self, values: object, omega: float = 0.0, kind: str = "all") -> np.ndarray: ...

    def mode_weights(self, mode: int) -> np.ndarray: ...


@runtime_checkable
class ContinuationHints(Protocol):
    """A stiff model's defaults for the continuation (the distributed rod):
    ``arclength_weights(values)``, the (n,) weights of the states in the arclength, and
    ``relaxation_iterations``, the corrector iterations a predicted point needs to relax
    quasi-static fields.  ``ContinuationOptions`` fields of the same names override them."""

    relaxation_iterations: int

    def arclength_weights(self, values: np.ndarray) -> np.ndarray: ...


#: The collocation schemes a model or :class:`~cranksynth.core.collocation.CollocationOptions`
#: may name (:mod:`cranksynth.core._gauss`).
SCHEMES = ("gauss", "radau")

#: Most crank revolutions a model's forcing may take to repeat (an orbit's period multiple
#: is at most 64 and a multiple of it).
MAX_FORCING_REVOLUTIONS = 64

#: Most corrector iterations a model (or the continuation's options) may declare as
#: relaxation (the corrector's own limit is at most 100 iterations).
MAX_RELAXATION = 100


@dataclass(frozen=True, eq=False)
class ModelContract:
    """Every optional member of one model, resolved once by :func:`contract`: defaults filled
    in, kinds checked.  The numerical layers read this, never the model's attributes by name
    (docs/architecture.md, "The model contract", has the table of the members).

    Attributes
    ----------
    name : str
        The model's name.
    collocation_scheme : {"gauss", "radau"}
        The model's default collocation points (``CollocationOptions.scheme`` overrides it).
    output_bound : float
        The largest meaningful |output|, > 0 (inf: no bound).
    periodic_forcing : bool
        The right-hand side is 2 pi/omega-periodic by construction.
    forcing_revolutions : int
        Crank revolutions over which the forcing repeats, 1..64.
    position_states : int
        d in 0..n: ``x = (q, s)`` with ``q' = v(p) s`` (0: no structure).
    mesh_resolves_modes : bool
        Whether the automatic mesh resolves every mode of the linearization.
    cold_homotopy : tuple of (str, float)
        Design parameter values from which a failed cold start is continued.
    output_rate : (n,) ndarray or None
        Weights of the output's rate in the state; None: from the right-hand side.
    kernel_key : str or None
        The model's ``kernel_key()``, called once; None: the model has none.
    relaxation_iterations : int
        0..100, the model's default (``ContinuationOptions.relaxation_iterations`` overrides it).
    axial_force_rates : bool
        Whether ``axial_force`` needs the state rates.
    slider_force : object or None
        The rod's slider force table (core does not know its type), or None.
    mode_weights, stage_block_function, stage_block_evaluator : callable or None
    stage_second_evaluator, stage_value_function, arclength_weights : callable or None
    shape_weights, curvature_weights, axial_force, natural_frequencies : callable or None
        The model's own (bound) functions (:data:`FUNCTIONS`), None where it has none
        (the protocols :class:`StageBlocks`, :class:`RodGeometry`, :class:`ModalInfo`
        and :class:`ContinuationHints` give their signatures).
    """

    name: str
    collocation_scheme: str
    output_bound: float
    periodic_forcing: bool
    forcing_revolutions: int
    position_states: int
    mesh_resolves_modes: bool
    cold_homotopy: tuple[tuple[str, float], ...]
    output_rate: np.ndarray | None
    kernel_key: str | None
    relaxation_iterations: int
    axial_force_rates: bool
    slider_force: object | None
    mode_weights: Callable | None
    stage_block_function: Callable | None
    stage_block_evaluator: Callable | None
    stage_second_evaluator: Callable | None
    stage_value_function: Callable | None
    arclength_weights: Callable | None
    shape_weights: Callable | None
    curvature_weights: Callable | None
    axial_force: Callable | None
    natural_frequencies: Callable | None

    @property
    def structured(self) -> bool:
        """Whether the model evaluates its own stage blocks (``stage_block_function``)."""
        return self.stage_block_function is not None

    @property
    def has_shape(self) -> bool:
        """Whether the model has a deflected shape (``shape_weights``)."""
        return self.shape_weights is not None


#: The optional members whose value is a function of the model (None without it).
FUNCTIONS = ("mode_weights", "stage_block_function", "stage_block_evaluator", "stage_second_evaluator",
             "stage_value_function", "arclength_weights", "shape_weights", "curvature_weights",
             "axial_force", "natural_frequencies")

#: Every member of the contract (the fields of :class:`ModelContract`);
#: docs/architecture.md's table lists the same names.
MEMBERS = tuple(f.name for f in fields(ModelContract))

#: The instance attribute that caches a model's contract.  On the instance, not in a
#: WeakKeyDictionary: the contract holds the model's bound methods, which would keep a
#: dictionary's key alive; on the instance the two form a cycle the collector frees.
_CACHE = "_cranksynth_contract"


def contract(model: object) -> ModelContract:
    """The model's :class:`ModelContract`, resolved at the first call and cached on the model
    object (models compare and hash by identity; a copy or pickle resolves its own).

    Raises
    ------
    ParameterError
        A member of the wrong kind (a scheme other than "gauss" or "radau", a function that
        is not callable, a negative count ...), naming the member and the model; or an
        object that is not a :class:`Model`.
    """
    try:
        return model.__dict__[_CACHE]                 # only contract() sets it, on a Model
    except (AttributeError, KeyError):
        pass
    if not isinstance(model, Model):
        raise ParameterError("model", type(model).__name__, "a cranksynth Model")
    found = _resolve(model)
    object.__setattr__(model, _CACHE, found)          # a frozen ForcedODE too
    return found


class _Reader:
    """Reads a model's optional members, each with its default, checking its kind."""

    def __init__(self, model: Model) -> None:
        self.model = model
        self.name = model.name
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError("name", self.name, "a non-empty string (the model's name)")

    def bad(self, member: str, value: object, allowed: str) -> ParameterError:
        return ParameterError(member, value, allowed, f"a member of model {self.name!r}")

    def flag(self, member: str, default: bool) -> bool:
        value = getattr(self.model, member, default)
        if not isinstance(value, (bool, np.bool_)):
            raise self.bad(member, value, "True or False")
        return bool(value)

    def count(self, member: str, default: int, lo: int, hi: int) -> int:
        value = getattr(self.model, member, default)
        try:
            return check_int(member, value, lo, hi)
        except ParameterError:
            raise self.bad(member, value, f"an integer {lo}..{hi}") from None

    def function(self, member: str) -> Callable | None:
        value = getattr(self.model, member, None)
        if value is not None and not callable(value):
            raise self.bad(member, type(value).__name__, "a function (or no such member)")
        return value

    def scheme(self) -> str:
        value = getattr(self.model, "collocation_scheme", "gauss")
        if value not in SCHEMES:
            raise self.bad("collocation_scheme", value, "'gauss' or 'radau'")
        return value

    def bound(self) -> float:
        value = getattr(self.model, "output_bound", math.inf)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
                or not float(value) > 0.0:
            raise self.bad("output_bound", value, "a number > 0 (inf: no bound)")
        return float(value)

    def rate(self) -> np.ndarray | None:
        value = getattr(self.model, "output_rate", None)
        if value is None:
            return None
        rate = np.asarray(value)
        n = self.model.n
        if rate.shape != (n,) or not np.issubdtype(rate.dtype, np.number) or not np.all(np.isfinite(rate)):
            raise self.bad("output_rate", f"shape {rate.shape}", f"{n} finite weights (or None)")
        return rate

    def homotopy(self) -> tuple[tuple[str, float], ...]:
        value = getattr(self.model, "cold_homotopy", ())
        names = self.model.design_parameters
        try:
            pairs = tuple((str(k), float(v)) for k, v in value)
        except (TypeError, ValueError):
            raise self.bad("cold_homotopy", value, "pairs (parameter name, value)") from None
        for k, v in pairs:
            if k not in names or not math.isfinite(v):
                raise self.bad("cold_homotopy", (k, v), f"pairs (one of {', '.join(names)}, a finite value)")
        return pairs

    def key(self) -> str | None:
        fn = self.function("kernel_key")
        if fn is None:
            return None
        key = fn()
        if not isinstance(key, str):
            raise self.bad("kernel_key", type(key).__name__, "a function returning a string")
        return key


def _resolve(model: Model) -> ModelContract:
    read = _Reader(model)
    return ModelContract(
        name=read.name, collocation_scheme=read.scheme(), output_bound=read.bound(),
        periodic_forcing=read.flag("periodic_forcing", False),
        forcing_revolutions=read.count("forcing_revolutions", 1, 1, MAX_FORCING_REVOLUTIONS),
        position_states=read.count("position_states", 0, 0, model.n),
        mesh_resolves_modes=read.flag("mesh_resolves_modes", True),
        cold_homotopy=read.homotopy(), output_rate=read.rate(), kernel_key=read.key(),
        relaxation_iterations=read.count("relaxation_iterations", 0, 0, MAX_RELAXATION),
        axial_force_rates=read.flag("axial_force_rates", True),
        slider_force=getattr(model, "slider_force", None),
        **{member: read.function(member) for member in FUNCTIONS})
