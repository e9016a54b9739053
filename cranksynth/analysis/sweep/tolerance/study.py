"""The tolerance study itself: :func:`tolerance_study`, from the checked inputs through the
nominal design and the samples' sweep to the :class:`~.result.ToleranceStudy`."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

from cranksynth.analysis.sweep.designs import MAX_ITEMS, as_system, check_sweep_size
from cranksynth.analysis.sweep.engine import SweepOptions, sweep
from cranksynth.analysis.sweep.tasks import Task
from cranksynth.analysis.sweep.tolerance.nominal import nominal_quantities
from cranksynth.analysis.sweep.tolerance.result import ToleranceStudy, quantity_catalog
from cranksynth.analysis.sweep.tolerance.sampler import sample_designs
from cranksynth.analysis.sweep.tolerance.search import search_plan
from cranksynth.analysis.sweep.tolerance.spec import (
    check_groups,
    check_orders,
    check_tolerances,
    parse_limit,
    physical_rod,
)
from cranksynth.errors import ParameterError, check_int, check_omega, check_positive
from cranksynth.rod.units import RodUnits

__all__ = ["check_limits", "operating_speed", "tolerance_study"]


def operating_speed(rpm: float | None, omega: float | None, physical: RodUnits | None,
                    groups: tuple) -> tuple[float | None, dict | None]:
    """The operating speed Omega of a tolerance study, given as rpm (a physical rod) or Omega,
    and its record (Omega, and rpm for a physical rod); None when no group needs one."""
    if rpm is not None and omega is not None:
        raise ParameterError("rpm", rpm, "not together with omega (give the speed once)")
    if rpm is not None:
        if physical is None:
            raise ParameterError("rpm", rpm, "only for a physical rod (omega_1t is needed); give omega")
        omega = check_positive("rpm", rpm) / physical.rpm_per_omega
    if omega is not None:
        omega = check_omega(omega)
        return omega, {"omega": omega, **({"rpm": omega * physical.rpm_per_omega} if physical else {})}
    if "response" in groups:
        raise ParameterError("rpm" if physical is not None else "omega", None,
                             "the operating speed (needed for the response quantities)")
    return None, None


def check_limits(lims: tuple, physical: RodUnits | None, groups: tuple, orders: tuple,
                 searches: tuple) -> None:
    """Each limit names a quantity the study computes (a physical rod's SI names or the
    dimensionless ones); the message lists them and the resonances not searched."""
    known = quantity_catalog(physical, groups, orders)
    if physical is not None:               # the dimensionless names are there too
        known += quantity_catalog(None, groups, orders)
    rpm_f = physical.rpm_per_omega if physical is not None else None
    for lim in lims:
        if lim.quantity not in {q.name for q in known}:
            skipped = [x.text(rpm_f) for x in searches if not x.searched]
            raise ParameterError("limits", lim.text, "a limit on one of "
                                 + ", ".join(q.name for q in quantity_catalog(physical, groups, orders))
                                 + (f" ({'; '.join(skipped)})" if skipped else ""))


def tolerance_study(rod: Any, tolerances: Mapping[str, Any], n: int = 1000, *,
                    distribution: str = "uniform", truncate: float = 3.0, seed: int = 0,
                    rpm: float | None = None, omega: float | None = None, near: float | None = None,
                    orders: Any = (2, 3), quantities: Any = None, limits: Sequence[Any] = (),
                    executor: Any = None, out: Any = None, progress: bool = True,
                    workers: int | None = None, options: SweepOptions | None = None,
                    max_items: int = MAX_ITEMS) -> ToleranceStudy:
    """A Monte Carlo over a rod's manufacturing tolerances.

    Parameters
    ----------
    rod : mapping, Design or configured system
        A physical rod: the SI keys of :meth:`cranksynth.Design.from_physical`
        (and optionally ``c`` [m], ``variant``, ``modes``; see :func:`physical_rod`); or a
        dimensionless design / any configured system (no SI names then).  The
        distributed rod runs as a physical rod (``model="distributed"`` and its
        section keys G, nu, shear_coefficient, J): each sample's design is then
        ``Design.from_physical`` of its drawn SI values (docs/sweeps.md, "Tolerance
        studies", gives the cost a sample); or as a dimensionless design
        (``Design(..., eta=...)``, ``distributed_rod(...).at(...)``;
        tolerances on eta, alpha2, alpha3 too).
    tolerances : dict
        Name -> tolerance.  Names: the design parameters (the rod: S, xi, mu2,
        mu3, mu4, dimensionless) or, for a physical rod, ``m_slider`` [kg],
        ``r`` [m], ``mu_c`` [Pa s], ``mu_b`` [N m s], ``mu_s`` [N s/m] and, for
        the physical distributed rod, ``G`` [Pa] and ``J`` [kg m] (one per
        parameter).  A value is a number in those units, or a string with a
        unit (``"2g"``, ``"0.02mm"``, ``"2GPa"``) or a percentage of the nominal
        (``"10%"``); >= 0, and the range it spans must stay in the domain.
    n : int, default 1000
        Samples, 1 .. ``max_items``.
    distribution : {"uniform", "normal"}
        Uniform in nominal +- tolerance, or normal with standard deviation
        tolerance truncated at +- ``truncate`` standard deviations.
    truncate : float, default 3
    seed : int, default 0
        Seed of the draws (the same seed gives the same samples, which is what
        lets ``out`` resume), >= 0.
    rpm, omega : float, optional
        The operating speed: crank speed [rpm] (a physical rod) or frequency
        ratio Omega; required for the ``response`` quantities.
    near : float, optional
        A speed inside the principal parametric instability interval (Omega); the
        interval is searched within +-25 % of it.  By default the search follows
        :mod:`cranksynth.rod.ranges`: +-25 % around twice the rod's first natural
        frequency at rest (:func:`cranksynth.natural_frequencies`), and not at all
        when that is more than ``RESONANCE_FACTOR`` (4) times the operating speed
        (:attr:`ToleranceStudy.searches` says so; no ``pd1``, ``pd2``, ``width``).
    orders : sequence of int, or dict order -> (lo, hi), default (2, 3)
        Superharmonic resonances to follow: the order-k peak is looked for within
        +-15 % of f1 / k (f1: the first natural frequency; not at all when f1 / k is
        more than 4 times the operating speed), or in the band given.
    quantities : sequence of str, optional
        Groups to compute: ``"response"``, ``"instability"``,
        ``"superharmonic"`` (default all; the response needs a speed).
    limits : sequence
        Limits (``"stress_MPa<=150"``, ``"pd1_rpm>=3300"``, or (quantity, op,
        value)) whose violation probabilities to report; quantity names as
        in :attr:`ToleranceStudy.quantities`.
    executor, out, progress, workers, options
        As for :func:`~cranksynth.sweep` (``executor="tcp://host:8786"`` runs
        the samples on a Dask scheduler; ``out`` is the resumable log).
    max_items : int, default MAX_ITEMS
        The most samples accepted.

    Returns
    -------
    ToleranceStudy
        For a physical rod of any model, ``stress_MPa`` and ``combined_MPa`` of each
        sample are :func:`cranksynth.peak_stress`'s ``bending`` and ``combined`` of its
        orbit at the operating speed (what the report prints), and the influences on
        ``stress_MPa`` come from its exact gradient at the nominal
        (:func:`~cranksynth.analysis.sweep.quantities.bending_gradient`).

    Raises
    ------
    ParameterError
        Bad rod, tolerance (negative, its range beyond the domain, an
        unknown name), n (< 1 or beyond ``max_items``), seed, limit,
        quantity group, speed, executor (an unreachable scheduler: within
        seconds) or log.
    ConvergenceError
        The nominal design's quantities cannot be computed.

    Examples
    --------
    >>> import cranksynth as cs
    >>> rod = dict(L=0.5, r=0.005, E=210e9, I=0.020 * 0.004**3 / 12, A=0.020 * 0.004,
    ...            rho=7850.0, m_slider=0.157, mu_c=3.56e7)
    >>> st = cs.tolerance_study(rod, {"m_slider": "2g", "mu_c": "10%"}, n=20, rpm=3000,
    ...                         quantities=["response"], limits=["stress_MPa<=125"],
    ...                         executor="serial", progress=False)
    >>> round(st.nominal_value("stress_MPa"), 1), st.influence("stress_MPa")[0]["tolerance"]
    (125.7, 'mu_c')
    """
    t0 = time.perf_counter()
    if not isinstance(distribution, str) or distribution not in ("uniform", "normal"):
        raise ParameterError("distribution", distribution, "'uniform' or 'normal'")
    truncate = check_positive("truncate", truncate)
    seed = check_int("seed", seed, 0)
    n = check_int("n", n, 1)
    check_sweep_size(n, max_items, "n", change="fewer samples (n, --n)")
    if isinstance(rod, Mapping) and ("model" not in rod or "L" in rod):
        design, physical = physical_rod(rod)
    else:
        design, physical = as_system(rod, "rod"), None
    groups = check_groups(quantities)
    asked = check_orders(orders) if "superharmonic" in groups else {}
    tols = check_tolerances(design, physical, tolerances, distribution, truncate)
    lims = tuple(parse_limit(x) for x in (limits or ()))
    omega, operating = operating_speed(rpm, omega, physical, groups)
    near_v = check_omega(near, "near") if near is not None and "instability" in groups else None
    searches = tuple(search_plan(design, groups, omega, near_v, asked))
    rpm_f = physical.rpm_per_omega if physical is not None else None
    parametric = next((x for x in searches if x.resonance.key == "parametric" and x.searched), None)
    near_v = None if parametric is None else parametric.resonance.omega
    bands = {x.resonance.order: x.window for x in searches if x.resonance.order is not None and x.searched}
    # a resonance far above the operating speed is not searched: its group has nothing to compute
    wanted = groups
    groups = tuple(g for g in groups if g == "response" or (g == "instability" and near_v is not None)
                   or (g == "superharmonic" and bands))
    if not groups:
        raise ParameterError("quantities", ",".join(wanted), "a group with something to compute ("
                             + "; ".join(x.text(rpm_f) for x in searches if not x.searched) + ")")
    check_limits(lims, physical, groups, tuple(bands), searches)

    values, grads, params = nominal_quantities(design, groups, omega, near_v, bands,
                                     physical.stress_scales() if physical is not None else None,
                                     None if parametric is None else parametric.window)
    t1 = time.perf_counter()
    designs, si_draws = sample_designs(design, physical, tols, n, seed, distribution, truncate)
    opts = options or SweepOptions(max_items=max_items)
    res = sweep(designs, Task("tolerance_quantities", params), executor=executor, out=out,
                progress=progress, workers=workers, options=opts)
    t2 = time.perf_counter()
    windows = {}
    if params["omega_range"] is not None:
        windows.update(dict.fromkeys(("pd1", "pd2", "width"), tuple(params["omega_range"])))
    for k, band in bands.items():
        windows[f"h{k}_peak"] = windows[f"h{k}_omega"] = tuple(band)
    return ToleranceStudy(design, physical, tols, distribution, truncate, seed, operating, near_v,
                          tuple(bands), groups, values, grads, lims, res,
                          {"nominal_s": t1 - t0, "samples_s": t2 - t1, "total_s": t2 - t0}, si_draws,
                          windows, searches)
