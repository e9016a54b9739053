"""Manufacturing-tolerance studies: what a rod's tolerances do to what a designer signs off.

:func:`tolerance_study` takes a rod (SI quantities, or any configured
system), its tolerances (dimensionless S, xi, mu2, mu3, mu4 or, for a
physical rod, the slider mass ``m_slider``, crank radius ``r`` and damping
coefficients ``mu_c``, ``mu_b``, ``mu_s`` in SI units, and for the
distributed rod its shear modulus ``G`` and rotary inertia ``J``; uniform or
normal)
and a number of samples, and returns a :class:`ToleranceStudy`:

* the distribution of each quantity over the samples
  (:mod:`cranksynth.analysis.sweep.quantities`): the principal parametric
  instability interval (in rpm), the response and the bending stress at the
  operating speed (mm, MPa), the superharmonic peaks (mm, rpm), the Floquet
  spectral radius;
* for each limit (``"stress_MPa <= 150"``) the probability of violating it,
  with its 95 % Wilson score interval;
* the influence of each tolerance on each quantity, from the exact
  sensitivities at the nominal design (:mod:`cranksynth.core.sensitivity`):
  ``|dq/dp| sigma_p``, the first-order standard deviation each tolerance
  contributes, and the most influential tolerance;
* a check of that linear picture against the samples (a least-squares fit).

The samples run as a sweep (:func:`~cranksynth.sweep`): locally, on a Dask
scheduler, resumable from a JSON-lines log.

The stresses of a physical rod, whichever its model (the single-mode forms, the N-mode
Galerkin rod, the default exact rod, the distributed rod), are
:func:`cranksynth.peak_stress` of each sample's orbit at the operating speed: the peak
bending stress E c max|kappa| / L over span and period (``stress_MPa``; kappa the
curvature of the model's whole deflected shape, theta_x for the distributed rod) and the
peak combined axial + bending stress at the outer fibre (``combined_MPa``), with ``c`` the
outer fibre's distance from the neutral axis (by default ``sqrt(3 I / A)``, the
half-thickness of a rectangular section).  The physical distributed rod's samples are
:meth:`cranksynth.Design.from_physical` of the sampled SI values (so eta, alpha2, alpha3
follow the sampled section).

The package's modules, by job: :mod:`.spec` (the physical rod, the tolerances, limits,
quantity groups and orders, checked), :mod:`.search` (where each resonance is searched),
:mod:`.nominal` (the nominal design's quantities and exact gradients), :mod:`.sampler`
(the sampled designs), :mod:`.result` (:class:`ToleranceStudy`: the quantities, their
statistics and influences) and :mod:`.study` (:func:`tolerance_study`).  The names below
are re-exported here.
"""

from __future__ import annotations

from typing import Any

from cranksynth._util.aliases import deprecated_name
from cranksynth.analysis.sweep.tolerance.result import R2_MIN, SHARE_CHECKED, Quantity, ToleranceStudy
from cranksynth.analysis.sweep.tolerance.sampler import sample_design, sample_designs
from cranksynth.analysis.sweep.tolerance.search import Search, search_plan
from cranksynth.analysis.sweep.tolerance.spec import (
    GROUP_NAMES,
    SECTION_TOLERANCES,
    SI_TOLERANCES,
    Limit,
    Tolerance,
    parse_limit,
    parse_tolerance,
    physical_rod,
)
from cranksynth.analysis.sweep.tolerance.study import tolerance_study
from cranksynth.rod.params import PHYSICAL_ROD_KEYS
from cranksynth.rod.units import RodUnits

__all__ = ["GROUP_NAMES", "Limit", "R2_MIN", "SECTION_TOLERANCES", "SHARE_CHECKED", "SI_TOLERANCES",
           "Quantity", "Search", "Tolerance", "ToleranceStudy", "parse_limit", "parse_tolerance",
           "physical_rod", "sample_design", "sample_designs", "search_plan", "tolerance_study"]


def _physical(si: dict, c: float, omega_1t: float, section: dict | None = None) -> RodUnits:
    """The units of an SI rod from the fields of the deprecated ``Physical`` (si, c, omega_1t,
    section); :func:`physical_rod` (``Design.from_physical``) builds them from the rod itself."""
    return RodUnits(omega_1t=omega_1t, length=si["L"], E=si["E"], I=si["I"], A=si["A"], rho=si["rho"],
                    c=c, si=dict(si), section=section)


def __getattr__(name: str) -> Any:
    """The deprecated names: ``Physical`` (the rod's :class:`~cranksynth.RodUnits`, which
    :func:`physical_rod` returns) and ``ROD_KEYS``
    (:data:`cranksynth.rod.params.PHYSICAL_ROD_KEYS`)."""
    if name == "Physical":
        return deprecated_name(__name__, name, "cranksynth.rod.units.RodUnits", _physical)
    if name == "ROD_KEYS":
        return deprecated_name(__name__, name, "cranksynth.rod.params.PHYSICAL_ROD_KEYS", PHYSICAL_ROD_KEYS)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
