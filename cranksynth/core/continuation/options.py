"""Options of the continuation engine (how a branch or curve is followed)."""

from __future__ import annotations

from dataclasses import dataclass, field

from cranksynth._util.fields import strict_fields
from cranksynth.core.collocation import CollocationOptions
from cranksynth.core.model import MAX_RELAXATION
from cranksynth.errors import ParameterError, check_int, check_positive

#: Event kinds the engine can detect on branches of periodic orbits.
DETECTABLE = ("LP", "PD", "NS", "BP")

#: Most steps one branch may take.
MAX_STEPS = 200_000

#: Largest arclength step.  The tangent-angle and corrector tests keep the accepted
#: steps shorter: over Omega 0.3..3 the largest Omega step of Table 6.1 cases 5, 12
#: and 20 is 0.65, and ds_max = 1 and 1e9 give the same branches step for step.  A
#: larger cap is never used; the bound refuses a typo rather than limit a branch.
DS_MAX = 1.0


@strict_fields
@dataclass(frozen=True)
class ContinuationOptions:
    """How a branch is followed (pseudo-arclength in (x_0, parameters)).

    Parameters
    ----------
    ds0, ds_min, ds_max : float
        Initial, smallest and largest arclength step, > 0 with
        ds_min <= ds0 <= ds_max <= 1 (:data:`DS_MAX`: the accepted steps stay
        shorter than 1 anyway).
    max_steps : int
        Step limit, 1 .. 200000 (the branch then stops with
        ``StopReason.MAX_STEPS``).
    newton_tol : float
        Corrector tolerance on the scaled residual, in (0, 1e-3].
    newton_max_iter : int
        Corrector iterations before a step is retried smaller, 1 .. 100.
    max_angle : float
        Largest angle [rad] between successive tangents before a step is
        rejected and retried smaller, in (0, pi/2].
    psi_fraction : float
        A test function that approaches zero may change by at most this
        fraction of its value in one step (resolves close pairs of folds), in (0, 1].
    psi_small : float
        The cap applies once |psi| is below this, > 0.
    ds_floor : float
        The step cap from ``psi_fraction`` never goes below this, > 0.
    locate_tol : float
        Location tolerance of special points in the parameter, in (0, 1e-3].
    locate_max_iter : int
        Illinois iterations per special point, 1 .. 200.
    detect : tuple of str
        Kinds to detect, from "LP", "PD", "NS", "BP".
    collocation : CollocationOptions
        Mesh and Newton options; the mesh is chosen for the longest period on
        the branch (fixed along it) unless the mesh adapts.
    adapt_mesh : bool or None
        Frequency responses only: let the mesh follow the period along the
        branch (the intervals ``collocation.intervals`` asks for at the
        current Omega; the orbit is interpolated and corrected on the new
        mesh), instead of the one mesh of the lowest Omega.  None (default):
        for models with a residual-only evaluation (the distributed rod),
        whose orbits cost in proportion to the mesh; an explicit
        ``collocation.ntst`` always fixes the mesh.
    arclength_weights : sequence of float or None
        The weights of the n states in the arclength (AUTO's THU), each finite and > 0,
        one per state of the model (checked when the branch starts).  None (default): the
        model's ``arclength_weights(values)`` at the configured parameters where it has
        one (the distributed rod), else 1 for every state.
    relaxation_iterations : int or None
        Corrector iterations a predicted point needs to relax quasi-static fields, which
        the step control does not count, 0 .. 100.  None (default): the model's
        ``relaxation_iterations`` (the distributed rod: 2), else 0.
    """

    ds0: float = 0.01
    ds_min: float = 1e-8
    ds_max: float = 0.1
    max_steps: int = 20000
    newton_tol: float = 1e-11
    newton_max_iter: int = 7
    max_angle: float = 0.2
    psi_fraction: float = 0.8
    psi_small: float = 0.1
    ds_floor: float = 2e-6
    locate_tol: float = 1e-10
    locate_max_iter: int = 40
    detect: tuple = DETECTABLE
    collocation: CollocationOptions = field(default_factory=CollocationOptions)
    adapt_mesh: bool | None = None
    arclength_weights: tuple | None = None
    relaxation_iterations: int | None = None

    def __post_init__(self) -> None:
        self._check_steps()
        object.__setattr__(self, "max_steps", check_int("max_steps", self.max_steps, 1, MAX_STEPS))
        for name, hi in (("newton_max_iter", 100), ("locate_max_iter", 200)):
            object.__setattr__(self, name, check_int(name, getattr(self, name), 1, hi))
        if not isinstance(self.detect, (tuple, list)) or not all(isinstance(k, str) for k in self.detect):
            raise ParameterError("detect", self.detect, f"a tuple of kinds among {DETECTABLE}")
        bad = set(self.detect) - set(DETECTABLE)
        if bad:
            raise ParameterError("detect", sorted(bad), f"a subset of {DETECTABLE}")
        object.__setattr__(self, "detect", tuple(self.detect))
        if not isinstance(self.collocation, CollocationOptions):
            raise ParameterError("collocation", type(self.collocation).__name__, "a CollocationOptions")
        if self.adapt_mesh is not None and not isinstance(self.adapt_mesh, bool):
            raise ParameterError("adapt_mesh", self.adapt_mesh, "True, False or None")
        if self.arclength_weights is not None:
            object.__setattr__(self, "arclength_weights", _weights(self.arclength_weights))
        if self.relaxation_iterations is not None:
            relax = check_int("relaxation_iterations", self.relaxation_iterations, 0, MAX_RELAXATION)
            object.__setattr__(self, "relaxation_iterations", relax)

    def _check_steps(self) -> None:
        """The step sizes, tolerances and angle: finite, > 0, ordered and below their caps."""
        for name in ("ds0", "ds_min", "ds_max", "newton_tol", "max_angle", "psi_fraction", "psi_small",
                     "ds_floor", "locate_tol"):
            check_positive(name, getattr(self, name))
        if self.ds_max > DS_MAX:
            raise ParameterError("ds_max", self.ds_max, f"(0, {DS_MAX:g}]",
                                 "the angle and corrector tests keep every accepted step shorter "
                                 "(a longer cap is never used)")
        if not self.ds_min <= self.ds0 <= self.ds_max:
            raise ParameterError("ds0", self.ds0, f"[ds_min, ds_max] = [{self.ds_min}, {self.ds_max}]")
        for name, hi in (("newton_tol", 1e-3), ("locate_tol", 1e-3), ("max_angle", 1.5707963267948966),
                         ("psi_fraction", 1.0)):
            if getattr(self, name) > hi:
                raise ParameterError(name, getattr(self, name), f"(0, {hi:g}]")

def _weights(value: object) -> tuple[float, ...]:
    """Arclength weights as a tuple of floats, each finite and > 0, or a ParameterError."""
    allowed = "None or a sequence of finite weights > 0, one per state"
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) == 0:
        raise ParameterError("arclength_weights", value, allowed)
    try:
        return tuple(check_positive("arclength_weights", w) for w in value)
    except ParameterError:
        raise ParameterError("arclength_weights", value, allowed) from None


@strict_fields
@dataclass(frozen=True)
class TongueOptions(ContinuationOptions):
    """How LP/PD curves are followed in two parameters (defaults for tongues).

    The fields of :class:`ContinuationOptions`, with steps sized for the
    (Omega, parameter) plane, plus:

    Parameters
    ----------
    omega_min : float or None
        Smallest Omega the curve may reach (sets the mesh), > 0; default the
        curve's lower Omega bound.
    """

    ds0: float = 0.005
    ds_min: float = 1e-7
    ds_max: float = 0.03
    max_steps: int = 2000
    newton_tol: float = 1e-10
    newton_max_iter: int = 8
    max_angle: float = 0.15
    omega_min: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.omega_min is not None:
            check_positive("omega_min", self.omega_min)
