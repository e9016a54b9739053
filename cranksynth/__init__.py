"""cranksynth: design toolkit for the flexible connecting rod of a slider-crank.

Public names are re-exported here; see docs/ (docs/api.md lists them).
"""

# first: in the command line's process, Ctrl-C while the package imports is one line
from cranksynth._util import interrupt as _interrupt  # noqa: F401, I001
# second: the old module paths (cs.collocation, ...) as deprecated aliases (CHANGELOG.md)
from cranksynth._util import aliases as _aliases
from cranksynth import models
from cranksynth._version import __version__  # noqa: F401  (the package version, cs.__version__)
from cranksynth.analysis import design
from cranksynth.analysis.design import DesignProblem, OptimizationResult, OptimizationStatus, optimize
from cranksynth.analysis.sweep import (
    SweepFailure,
    SweepOptions,
    SweepResult,
    Task,
    ToleranceStudy,
    grid_designs,
    read_sweep,
    register_task,
    sweep,
    tolerance_designs,
    tolerance_study,
)
from cranksynth.core import floquet, sensitivity
from cranksynth.core.collocation import (
    CollocationOptions,
    MeshWarning,
    OrbitStart,
    PeriodicOrbit,
    periodic_orbit,
)
from cranksynth.core.continuation import (
    Branch,
    ContinuationOptions,
    Curve,
    InstabilityInterval,
    IntervalStatus,
    Segment,
    StopReason,
    TongueOptions,
    continuation,
    frequency_response,
    instability_width,
    period_doubled_branch,
    period_doubled_branches,
    special_point_curve,
    tongue,
)
from cranksynth.core.simulate import SimulationOptions, Trajectory, simulate
from cranksynth.core.special import SpecialPoint
from cranksynth.errors import ConvergenceError, ExecutionError, ParameterError
from cranksynth.rod import cases, modal, params, stress  # noqa: F401  (cs.stress.curvature, cs.modal.pair_points, ...)
from cranksynth.rod import mms
from cranksynth.rod.cases import TABLE_6_1, case
from cranksynth.rod.modal import (
    Campbell,
    ModalConvergence,
    ModeCount,
    ModeCountStatus,
    campbell,
    modal_convergence,
    mode_count,
    natural_frequencies,
)
from cranksynth.rod.params import Design
from cranksynth.rod.units import RodUnits, omega_from_rpm
from cranksynth.rod.slider import CompressorCycle, SliderForce, compressor_cycle
from cranksynth.rod.stress import StressResult, peak_stress

__all__ = [
    "Campbell", "ModalConvergence", "ModeCount", "ModeCountStatus", "campbell", "modal_convergence",
    "mode_count", "natural_frequencies",
    "DesignProblem", "OptimizationResult", "OptimizationStatus", "design", "mms", "optimize",
    "Curve", "InstabilityInterval", "IntervalStatus", "Segment", "StopReason", "TongueOptions",
    "instability_width", "models", "period_doubled_branches", "sensitivity", "special_point_curve", "tongue",
    "SweepFailure", "SweepOptions", "SweepResult", "Task", "grid_designs", "read_sweep",
    "register_task", "sweep", "tolerance_designs", "ToleranceStudy", "tolerance_study",
    "Branch", "ContinuationOptions", "continuation", "frequency_response", "period_doubled_branch",
    "CollocationOptions", "MeshWarning", "OrbitStart", "PeriodicOrbit", "floquet", "periodic_orbit",
    "ConvergenceError", "Design", "ExecutionError", "ParameterError", "RodUnits", "SimulationOptions",
    "SliderForce", "CompressorCycle", "compressor_cycle",
    "SpecialPoint", "StressResult", "TABLE_6_1", "Trajectory", "case", "omega_from_rpm", "peak_stress",
    "simulate",
]

# the import system binds an imported old path (the old module of cs.simulate) as an
# attribute here: the package's own functions of those names stay
_aliases.adopt(__name__)


def __getattr__(name: str):
    """``cs.collocation`` and the other modules that were the package's submodules
    (deprecated: :mod:`cranksynth._util.aliases`), and ``cs.Scales``, the deprecated name of
    :class:`RodUnits`."""
    if name == "Scales":
        return _aliases.deprecated_name(__name__, name, "cranksynth.RodUnits", RodUnits)
    return _aliases.attribute(__name__, name)
