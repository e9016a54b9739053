"""The nominal design of a tolerance study: its quantities, their exact gradients, and the
parameters of the per-sample task (``tolerance_quantities``, :mod:`cranksynth.analysis.sweep.tasks`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cranksynth.analysis.sweep.designs import design_parameters
from cranksynth.analysis.sweep.quantities import (
    NEWTON_MAX_STATES,
    band_peak,
    bending_gradient,
    response_stress,
)
from cranksynth.analysis.sweep.tasks import STATUS_CODES
from cranksynth.core.collocation import periodic_orbit
from cranksynth.core.continuation import IntervalStatus, instability_width
from cranksynth.core.sensitivity import (
    amplitude_gradient,
    harmonic_gradient,
    special_point_gradient,
    spectral_radius_gradient,
)

__all__ = ["nominal_quantities"]


def nominal_quantities(system: Any, groups: tuple, omega: float | None, near: float | None,
                       bands: dict[int, tuple[float, float]], stress: dict | None = None,
                       window: tuple[float, float] | None = None) -> tuple[dict, dict, dict]:
    """The nominal design's quantities, exact gradients and the samples' task parameters
    (``stress``: a physical rod's SI section, for its peak stresses by
    :func:`cranksynth.peak_stress`; the bending one's gradient is :func:`bending_gradient`'s,
    the combined one has none; ``window``: the instability interval's search range)."""
    names = design_parameters(system)

    def grad(g: np.ndarray) -> dict[str, float]:
        return {p: float(v) for p, v in zip(names, np.asarray(g)[:len(names)], strict=True)}

    values: dict[str, float] = {}
    grads: dict[str, dict] = {}
    params: dict[str, Any] = {"omega": None, "near": None, "omega_range": None, "pd_start": None,
                              "peaks": []}
    if "response" in groups:
        orb = periodic_orbit(system, omega)
        a, g = amplitude_gradient(orb)
        rho, gr = spectral_radius_gradient(orb)
        values.update(amplitude=a, spectral_radius=rho, stable=float(orb.stable))
        grads.update(amplitude=grad(g), spectral_radius=grad(gr))
        params["omega"] = omega
        if stress is not None:
            values.update(response_stress(orb, stress))
            grads["peak_bending"] = grad(bending_gradient(orb, stress, values["peak_bending_x"],
                                                          values["peak_bending_t"]))
            params["stress"] = stress
    if "instability" in groups:
        rng = tuple(window)
        iv = instability_width(system, near=near, omega=rng)
        values.update(pd1=iv.pd1.omega if iv.pd1 is not None else math.nan,
                      pd2=iv.pd2.omega if iv.pd2 is not None else math.nan, width=float(iv.width),
                      interval_status=STATUS_CODES[iv.status])
        params.update(near=near, omega_range=list(rng))
        if iv.status is IntervalStatus.COMPLETE:
            g1, g2 = special_point_gradient(iv.pd1), special_point_gradient(iv.pd2)
            grads.update(pd1=grad(g1), pd2=grad(g2), width=grad(g2 - g1))
            if system.model.n <= NEWTON_MAX_STATES:       # else the samples run the continuation
                params["pd_start"] = [iv.pd1.omega, iv.pd2.omega]
    if "superharmonic" in groups:
        for k, band in bands.items():
            best = band_peak(system, k, band)
            a, g = harmonic_gradient(best, k)
            values[f"h{k}_peak"], values[f"h{k}_omega"] = a, best.omega
            grads[f"h{k}_peak"] = grad(g)            # envelope theorem: d peak / dp at fixed Omega
            interior = band[0] < best.omega < band[1]
            params["peaks"].append([k, band[0], band[1], best.omega if interior else math.nan])
    return values, grads, params
