"""Continuation of periodic responses: one engine, several problems.

* :func:`frequency_response`, :func:`continuation` -- branches of periodic
  orbits in Omega or any parameter, with folds (LP), period doublings (PD),
  Neimark-Sacker points (NS) and branch points (BP) located;
* :func:`period_doubled_branch`, :func:`period_doubled_branches` -- the
  period-2T branches born at PDs;
* :func:`special_point_curve`, :func:`tongue` -- LP and PD curves in two
  parameters (instability tongues) with their turning points (TP);
* :func:`instability_width` -- the principal parametric instability interval.

All of them are problems (:mod:`.problems`) run by the pseudo-arclength
engine (:mod:`.engine`) and return a :class:`Branch` (:mod:`.result`).
Beside it, :func:`natural` (:mod:`.natural`) steps one parameter along a grid,
each orbit predicted from the ones before (a warm-started run-up), and returns
a :class:`NaturalBranch` with a typed :class:`NaturalStop`.
"""

from cranksynth.core.continuation.api import (
    check_range,
    continuation,
    default_tongue_bounds,
    domain_bounds,
    frequency_response,
    instability_width,
    period_doubled_branch,
    period_doubled_branches,
    special_point_curve,
    tongue,
)
from cranksynth.core.continuation.natural import (
    NaturalBranch,
    NaturalFailure,
    NaturalOptions,
    NaturalStop,
    natural,
)
from cranksynth.core.continuation.options import ContinuationOptions, TongueOptions
from cranksynth.core.continuation.result import (
    Band,
    Branch,
    Curve,
    InstabilityInterval,
    IntervalStatus,
    Segment,
    StopReason,
)

__all__ = ["Band", "Branch", "ContinuationOptions", "Curve", "InstabilityInterval", "IntervalStatus",
           "NaturalBranch", "NaturalFailure", "NaturalOptions", "NaturalStop", "Segment", "StopReason",
           "TongueOptions", "check_range", "continuation", "default_tongue_bounds", "domain_bounds",
           "frequency_response", "instability_width", "natural", "period_doubled_branch",
           "period_doubled_branches", "special_point_curve", "tongue"]
