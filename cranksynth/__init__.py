"""cranksynth: design toolkit for the flexible connecting rod of a slider-crank.

Public names are re-exported here; see docs/ (docs/api.md lists them).
"""

# first: in the command line's process, Ctrl-C while the package imports is one line
from ._util import interrupt as _interrupt  # noqa: F401, I001
from . import design, floquet, mms, models, sensitivity
from ._version import __version__  # noqa: F401  (the package version, cs.__version__)
from .cases import TABLE_6_1, case
from .collocation import CollocationOptions, MeshWarning, PeriodicOrbit, periodic_orbit
from .continuation import (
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
from .design import DesignProblem, OptimizationResult, optimize
from .errors import ConvergenceError, ExecutionError, ParameterError
from .modal import (
    Campbell,
    ModalConvergence,
    ModeCount,
    ModeCountStatus,
    campbell,
    modal_convergence,
    mode_count,
    natural_frequencies,
)
from .models.slider import CompressorCycle, SliderForce, compressor_cycle
from .params import Design, Scales, omega_from_rpm
from .simulate import SimulationOptions, Trajectory, simulate
from .special import SpecialPoint
from .stress import StressResult, peak_stress
from .sweep import (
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

__all__ = [
    "Campbell", "ModalConvergence", "ModeCount", "ModeCountStatus", "campbell", "modal_convergence",
    "mode_count", "natural_frequencies",
    "DesignProblem", "OptimizationResult", "design", "mms", "optimize",
    "Curve", "InstabilityInterval", "IntervalStatus", "Segment", "StopReason", "TongueOptions",
    "instability_width", "models", "period_doubled_branches", "sensitivity", "special_point_curve", "tongue",
    "SweepFailure", "SweepOptions", "SweepResult", "Task", "grid_designs", "read_sweep",
    "register_task", "sweep", "tolerance_designs", "ToleranceStudy", "tolerance_study",
    "Branch", "ContinuationOptions", "continuation", "frequency_response", "period_doubled_branch",
    "CollocationOptions", "MeshWarning", "PeriodicOrbit", "floquet", "periodic_orbit",
    "ConvergenceError", "Design", "ExecutionError", "ParameterError", "Scales", "SimulationOptions",
    "SliderForce", "CompressorCycle", "compressor_cycle",
    "SpecialPoint", "StressResult", "TABLE_6_1", "Trajectory", "case", "omega_from_rpm", "peak_stress",
    "simulate",
]
