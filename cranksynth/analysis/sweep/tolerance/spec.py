"""A tolerance study's inputs, checked: the physical rod, its tolerances, limits, groups, orders.

The SI tolerances of a physical rod (:data:`SI_TOLERANCES`, and for the distributed rod
:data:`SECTION_TOLERANCES`) convert to the design parameters they vary through the rod's
:class:`~cranksynth.RodUnits` (``scale``, ``parameter``), built by
:meth:`cranksynth.Design.from_physical` (:func:`physical_rod`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cranksynth._util.data import fields_data
from cranksynth._util.tables import check_keys
from cranksynth.analysis.sweep.designs import design_parameters, tolerance_std
from cranksynth.errors import ParameterError, check_finite, check_int, check_omega
from cranksynth.rod.params import (
    DISTRIBUTED,
    PHYSICAL_DISTRIBUTED,
    PHYSICAL_REQUIRED,
    PHYSICAL_ROD_KEYS,
    Design,
)
from cranksynth.rod.units import RodUnits

__all__ = ["GROUP_NAMES", "NONLINEAR", "SECTION_TOLERANCES", "SI_TOLERANCES", "Limit", "Tolerance",
           "check_groups", "check_orders", "check_tolerances", "parse_limit", "parse_tolerance",
           "physical_rod",
           "si_domain", "tolerance_names"]

#: The quantity groups a study may compute (see :mod:`cranksynth.analysis.sweep.quantities`).
GROUP_NAMES = ("response", "instability", "superharmonic")

#: SI tolerances of a physical rod: name -> (design parameter, SI unit, shown unit, factor to it).
SI_TOLERANCES = {
    "m_slider": ("S", "kg", "g", 1e3),
    "r": ("xi", "m", "mm", 1e3),
    "mu_c": ("mu2", "Pa s", "Pa s", 1.0),
    "mu_b": ("mu3", "N m s", "N m s", 1.0),
    "mu_s": ("mu4", "N s/m", "N s/m", 1.0),
}

#: SI tolerances of the physical distributed rod's section, as :data:`SI_TOLERANCES`: the
#: shear modulus (alpha2 = E / (k' G)) and the rotary inertia per unit length (alpha3 =
#: J / (rho I)).  alpha2 is not linear in G: each sample's design is Design.from_physical's.
SECTION_TOLERANCES = {
    "G": ("alpha2", "Pa", "GPa", 1e-9),
    "J": ("alpha3", "kg m", "kg m", 1.0),
}

#: The SI tolerances whose parameter is not linear in them (alpha2 = E / (k' G)).
NONLINEAR = ("G",)

#: Unit suffixes a tolerance may carry (``"2g"``, ``"0.02mm"``, ``"2GPa"``), by SI unit.
_SUFFIXES = {"kg": {"kg": 1.0, "g": 1e-3, "mg": 1e-6}, "m": {"m": 1.0, "mm": 1e-3, "um": 1e-6},
             "Pa": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9}}


# --------------------------------------------------------------------------- the rod


def physical_rod(rod: Mapping, variant: str | None = None) -> tuple[Design, RodUnits]:
    """The Design and :class:`~cranksynth.RodUnits` of an SI rod, as
    :meth:`cranksynth.Design.from_physical` gives them.

    Parameters
    ----------
    rod : mapping
        The keys of :meth:`cranksynth.Design.from_physical` (L, r, E, I, A,
        rho, m_slider; mu_c, mu_b, mu_s default 0), optionally ``c`` [m]
        (default ``sqrt(3 I / A)``, the half-thickness of a rectangular
        section), ``allowable`` [Pa], ``variant`` and ``modes`` (the mode count,
        :meth:`cranksynth.Design.from_physical`'s; default the variant's own).
        ``model = "distributed"`` (or ``variant = "distributed"``) selects
        the distributed rod, with its section keys ``G``, ``nu``,
        ``shear_coefficient``, ``J`` (from_physical's defaults for those not
        given).

    Raises
    ------
    ParameterError
        An unknown or missing key, or a value out of its domain (named).
    """
    check_keys(rod, PHYSICAL_ROD_KEYS, "", "a key of a physical rod")
    si = {k: v for k, v in rod.items() if k not in ("variant", "modes", *PHYSICAL_DISTRIBUTED)}
    for key in PHYSICAL_REQUIRED:
        if key not in si:
            raise ParameterError(key, None, "a value (required for a physical rod, SI units)")
    variant = variant or rod.get("variant")
    extra = {k: rod[k] for k in PHYSICAL_DISTRIBUTED if k in rod}
    if variant == DISTRIBUTED and "model" not in extra:
        # as a rod file's variant = "distributed": the distributed rod with the default section
        extra["model"] = DISTRIBUTED
    if extra.get("model") == DISTRIBUTED and variant is None:
        variant = DISTRIBUTED
    # from_physical is the one SI-to-design path: its units carry the checked SI inputs, c
    # and the distributed rod's resolved section that the study's SI tolerances use
    return Design.from_physical(**si, variant=variant, modes=rod.get("modes"), **extra)


def tolerance_names(physical: RodUnits | None) -> dict:
    """The SI tolerances a rod takes: :data:`SI_TOLERANCES`, and :data:`SECTION_TOLERANCES`
    for the distributed rod; none without SI units (None)."""
    if physical is None:
        return {}
    return {**SI_TOLERANCES, **(SECTION_TOLERANCES if physical.distributed else {})}


# ------------------------------------------------------------------------ tolerances


@dataclass(frozen=True)
class Tolerance:
    """One tolerance of a study.

    Attributes
    ----------
    name : str
        As given: a design parameter (``"S"``) or an SI name (``"m_slider"``).
    parameter : str
        The design parameter it varies.
    nominal : float
        The nominal value, in ``unit``.
    tolerance : float
        Half-width (uniform) or standard deviation before truncation (normal), in ``unit``.
    unit : str
        SI unit of an SI tolerance; "" for a dimensionless one.
    scale : float
        d(parameter) / d(name): converts ``tolerance`` to the parameter's units.
    std : float
        Standard deviation of the drawn values, in ``unit``.
    """

    name: str
    parameter: str
    nominal: float
    tolerance: float
    unit: str
    scale: float
    std: float

    @property
    def shown(self) -> tuple[str, float]:
        """The unit a designer reads (g, mm for SI masses and lengths) and its factor."""
        table = {**SI_TOLERANCES, **SECTION_TOLERANCES}
        if self.unit and self.name in table:
            _, _, unit, f = table[self.name]
            return unit, f
        return "", 1.0

    def as_dict(self) -> dict:
        unit, f = self.shown
        return {"name": self.name, "parameter": self.parameter, "nominal": self.nominal,
                "tolerance": self.tolerance, "unit": self.unit, "scale": self.scale, "std": self.std,
                "shown_unit": unit, "nominal_shown": self.nominal * f, "tolerance_shown": self.tolerance * f,
                "relative": self.tolerance / self.nominal if self.nominal else math.nan}


def parse_tolerance(name: str, value: Any, nominal: float, unit: str = "") -> float:
    """A tolerance value: a number (in ``unit``, or dimensionless), or a string with a
    unit suffix (``"2g"``, ``"0.02mm"``) or a percentage of the nominal (``"10%"``).

    Raises
    ------
    ParameterError
        Named ``tolerance of NAME``: not a number, an unknown suffix, not finite.
    """
    key = f"tolerance of {name}"
    if isinstance(value, str):
        text = value.strip().replace(" ", "")
        m = re.fullmatch(r"([-+0-9.eE]+)([a-zA-Z%]*)", text)
        allowed = "a number" + (f" in {unit}" if unit else "") + ", N% of the nominal" + (
            "" if unit not in _SUFFIXES else f", or with a unit ({', '.join(_SUFFIXES[unit])})")
        if m is None:
            raise ParameterError(key, value, allowed)
        try:
            x = float(m.group(1))
        except ValueError:
            raise ParameterError(key, value, allowed) from None
        suffix = m.group(2)
        if suffix == "%":
            x = x / 100.0 * abs(nominal)
        elif suffix:
            factors = _SUFFIXES.get(unit, {})
            if suffix not in factors:
                raise ParameterError(key, value, allowed)
            x *= factors[suffix]
        return check_finite(key, x)
    return check_finite(key, value)


def si_domain(name: str, physical: RodUnits) -> tuple[float, float, bool]:
    """(lo, hi, lo open) of an SI quantity's domain."""
    if name == "r":
        return 0.0, physical.si["L"], True
    if name in SECTION_TOLERANCES:
        return 0.0, math.inf, True
    return 0.0, math.inf, False


def check_tolerances(system: Any, physical: RodUnits | None, tolerances: Mapping, distribution: str,
                     truncate: float) -> tuple[Tolerance, ...]:
    if not isinstance(tolerances, Mapping) or not tolerances:
        raise ParameterError("tolerances", tolerances, "a non-empty dict name -> tolerance")
    params = design_parameters(system)
    out: list[Tolerance] = []
    seen: dict[str, str] = {}
    for name, raw in tolerances.items():
        si_names = tolerance_names(physical)
        if name in si_names:
            par, unit = si_names[name][:2]
            nominal = physical.si_value(name)
            scale = physical.scale(name)
        elif name in params:
            par, unit, nominal, scale = name, "", system.value(name), 1.0
        else:
            known = [*params, *si_names]
            raise ParameterError(str(name), raw, "a tolerance of one of " + ", ".join(known)
                                 + ("" if physical is not None else " (SI names need a physical rod)"))
        if par in seen:
            raise ParameterError(str(name), raw, f"one tolerance per parameter ({seen[par]} and {name} "
                                 f"both vary {par})")
        seen[par] = name
        tol = parse_tolerance(name, raw, nominal, unit)
        key = f"tolerance of {name}"
        if tol < 0:
            raise ParameterError(key, raw, ">= 0")
        width = tol if distribution == "uniform" else truncate * tol
        lo, hi = nominal - width, nominal + width
        if unit:
            d_lo, d_hi, open_lo = si_domain(name, physical)
            if lo < d_lo or (open_lo and lo <= d_lo) or hi >= d_hi:
                dom = f"({d_lo:g}, {d_hi:g})" if open_lo else f"[{d_lo:g}, {d_hi:g})"
                raise ParameterError(key, raw, f"a range [{lo:g}, {hi:g}] {unit} inside {name}'s "
                                     f"domain {dom} {unit}", f"nominal {name}={nominal:g} {unit}")
        for end in (lo, hi):
            try:
                system.model.check_value(par, physical.parameter(name, end) if name in SECTION_TOLERANCES
                                         and unit else system.value(par) + (end - nominal) * scale)
            except ParameterError as exc:
                raise ParameterError(key, raw, f"a range [{lo:g}, {hi:g}] inside {par}'s domain "
                                     f"{exc.allowed}", f"nominal {name}={nominal:g}") from None
        out.append(Tolerance(str(name), par, float(nominal), tol, unit, float(scale),
                             tolerance_std(tol, distribution, truncate)))
    return tuple(out)


# ---------------------------------------------------------------------------- limits


_LIMIT = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=|<|>)\s*([-+0-9.eE]+)\s*$")


@dataclass(frozen=True)
class Limit:
    """A limit a quantity must respect: ``quantity op value`` (``"stress_MPa <= 150"``).

    A sample violates it when its value does not satisfy it.  A quantity that
    does not exist for a successful sample (nan: no instability interval, so
    no ``pd1``) satisfies it; samples whose computation failed are counted
    apart (:meth:`ToleranceStudy.probability`).
    """

    quantity: str
    op: str
    value: float

    @property
    def text(self) -> str:
        return f"{self.quantity} {self.op} {self.value:g}"

    def violated(self, x: np.ndarray) -> np.ndarray:
        """Boolean mask of the values violating the limit (nan: not violated)."""
        x = np.asarray(x, float)
        with np.errstate(invalid="ignore"):
            ok = {"<=": x <= self.value, ">=": x >= self.value, "<": x < self.value,
                  ">": x > self.value}[self.op]
        return ~ok & np.isfinite(x)

    def as_dict(self) -> dict:
        return {**fields_data(self), "text": self.text}


def parse_limit(spec: Any, name: str = "limits") -> Limit:
    """A :class:`Limit` from ``"stress_MPa<=150"``, ``(quantity, op, value)`` or a Limit.

    Raises
    ------
    ParameterError
        Named ``name``: not of that form, or a value that is not finite.
    """
    if isinstance(spec, Limit):
        return spec
    if isinstance(spec, str):
        m = _LIMIT.match(spec)
        if m is None:
            raise ParameterError(name, spec, "QUANTITY<=VALUE or QUANTITY>=VALUE (also < and >), "
                                 "e.g. stress_MPa<=150")
        q, op, v = m.groups()
    elif isinstance(spec, Sequence) and len(spec) == 3:
        q, op, v = spec
        if op not in ("<=", ">=", "<", ">") or not isinstance(q, str):
            raise ParameterError(name, spec, "(quantity, '<=' or '>=' or '<' or '>', value)")
    else:
        raise ParameterError(name, spec, "QUANTITY<=VALUE, or (quantity, op, value)")
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise ParameterError(name, spec, "a finite limit value") from None
    return Limit(q, op, check_finite(name, v))


# ------------------------------------------------------------------- groups and orders


def check_groups(quantities: Any) -> tuple[str, ...]:
    if quantities is None:
        return GROUP_NAMES
    items = [quantities] if isinstance(quantities, str) else list(quantities)
    if not items:
        raise ParameterError("quantities", quantities, "one or more of " + ", ".join(GROUP_NAMES))
    for g in items:
        if g not in GROUP_NAMES:
            raise ParameterError("quantities", g, "one or more of " + ", ".join(GROUP_NAMES))
    return tuple(g for g in GROUP_NAMES if g in items)


def check_orders(orders: Any) -> dict[int, tuple[float, float] | None]:
    """Order -> the band given (None: the rule's window,
    :func:`~cranksynth.analysis.sweep.tolerance.search.search_plan`)."""
    if isinstance(orders, Mapping):
        out: dict[int, tuple[float, float] | None] = {}
        for k, band in orders.items():
            k = check_int("orders", k, 2, 16)
            try:
                lo, hi = (check_omega(x, "orders") for x in band)
            except (TypeError, ValueError):
                raise ParameterError("orders", band, "a band (lo, hi) of speeds") from None
            if not lo < hi:
                raise ParameterError("orders", band, "a band lo < hi")
            out[k] = (lo, hi)
        return out
    if isinstance(orders, (str, bytes)) or not isinstance(orders, Sequence):
        raise ParameterError("orders", orders, "superharmonic orders (2, 3, ...) or {order: (lo, hi)}")
    return {check_int("orders", k, 2, 16): None for k in orders}
