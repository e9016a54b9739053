"""The samples of a tolerance study: the drawn designs (for the physical distributed rod,
:meth:`cranksynth.Design.from_physical` of each sample's drawn SI values)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from cranksynth.analysis.sweep.designs import draw, variates
from cranksynth.analysis.sweep.tolerance.spec import SECTION_TOLERANCES
from cranksynth.rod.params import DISTRIBUTED, Design
from cranksynth.rod.units import RodUnits

__all__ = ["sample_design", "sample_designs"]


def sample_design(physical: RodUnits, design: Design, values: Mapping[str, float]) -> Design:
    """The distributed rod's design at the drawn values (name -> value) of its tolerances:
    Design.from_physical of the rod at the SI ones (eta, alpha2, alpha3 from the section),
    then the dimensionless ones (a tolerance on S or eta itself) and the nominal's pin offset
    e/L (L is not a tolerance) set on it."""
    si = {**physical.si, **{k: v for k, v in values.items() if k in physical.si}}
    sec = {**physical.section, **{k: v for k, v in values.items() if k in SECTION_TOLERANCES}}
    d, _ = Design.from_physical(**si, variant=design.variant, modes=design.modes, model=DISTRIBUTED, **sec)
    plain = {k: v for k, v in values.items() if k not in physical.si and k not in SECTION_TOLERANCES}
    if design.offset:
        plain["offset"] = design.offset
    return d.replace(**plain) if plain else d


def sample_designs(design: Any, physical: RodUnits | None, tols: tuple, n: int, seed: int,
                   distribution: str, truncate: float) -> tuple[list, dict[str, np.ndarray]]:
    """The n sampled systems and, for a physical distributed rod, the drawn SI values by
    tolerance name (else empty)."""
    if physical is not None and physical.distributed:
        # each sample is the rod at its drawn SI values (alpha2 is not linear in G), the same
        # variates as the parameter draws below would use
        z = variates(design, {t.parameter for t in tols}, n, seed, distribution, truncate)
        si_draws = {t.name: t.nominal + t.tolerance * z[t.parameter] for t in tols}
        designs = [sample_design(physical, design, {k: float(v[i]) for k, v in si_draws.items()})
                   for i in range(n)]
        return designs, si_draws
    draws = draw(design, {t.parameter: t.tolerance * t.scale for t in tols}, n, seed, distribution,
                 truncate)
    return [design.replace(**{k: float(v[i]) for k, v in draws.items()}) for i in range(n)], {}
