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
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cranksynth._util.data import fields_data
from cranksynth._util.tables import check_keys
from cranksynth.analysis.sweep.designs import (
    MAX_ITEMS,
    as_system,
    check_sweep_size,
    design_parameters,
    draw,
    tolerance_std,
    variates,
)
from cranksynth.analysis.sweep.engine import SweepOptions, sweep
from cranksynth.analysis.sweep.quantities import (
    NEWTON_MAX_STATES,
    STRESS_SCALES,
    band_peak,
    bending_gradient,
    response_stress,
)
from cranksynth.analysis.sweep.result import SweepResult
from cranksynth.analysis.sweep.stats import describe, linear_fit, wilson_interval
from cranksynth.analysis.sweep.tasks import STATUS_CODES, Task
from cranksynth.core.collocation import periodic_orbit
from cranksynth.core.continuation import IntervalStatus, instability_width
from cranksynth.core.sensitivity import (
    amplitude_gradient,
    harmonic_gradient,
    special_point_gradient,
    spectral_radius_gradient,
)
from cranksynth.errors import (
    ConvergenceError,
    ParameterError,
    check_finite,
    check_int,
    check_omega,
    check_positive,
)
from cranksynth.rod.modal import natural_frequencies
from cranksynth.rod.params import DISTRIBUTED, PHYSICAL_DISTRIBUTED, Design, distributed_section
from cranksynth.rod.params import ROD_KEYS as FILE_ROD_KEYS
from cranksynth.rod.ranges import RESONANCE_FACTOR, RESONANCES, Resonance, resonance, superharmonic
from cranksynth.rod.stress import VALIDITY

__all__ = ["GROUP_NAMES", "Limit", "Physical", "SECTION_TOLERANCES", "SI_TOLERANCES", "Search", "Tolerance",
           "ToleranceStudy",
           "parse_limit", "parse_tolerance", "physical_rod", "tolerance_study"]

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
_NONLINEAR = ("G",)

#: Unit suffixes a tolerance may carry (``"2g"``, ``"0.02mm"``, ``"2GPa"``), by SI unit.
_SUFFIXES = {"kg": {"kg": 1.0, "g": 1e-3, "mg": 1e-6}, "m": {"m": 1.0, "mm": 1e-3, "um": 1e-6},
             "Pa": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9}}

#: The least R^2 of the samples' linear fit at which the first-order influences describe a
#: quantity's spread: below it the quantity is not linear over the tolerances and the shares
#: of the exact sensitivities say nothing about what the samples do.
R2_MIN = 0.9

#: A tolerance whose first-order share is at least this must have its exact and fitted
#: slopes of one sign for the influences to be reported (a disagreement means the samples
#: do not follow the local derivative).
SHARE_CHECKED = 0.05

#: The interval statuses whose width is a value: both ends located (COMPLETE), or no
#: interval at ``near`` (NO_INTERVAL, width 0); BOUND's width is the search window's.
_WIDTH_FOUND = (STATUS_CODES[IntervalStatus.COMPLETE], STATUS_CODES[IntervalStatus.NO_INTERVAL])

#: Keys of a physical rod: a rod file's (:data:`cranksynth.rod.params.ROD_KEYS`: those of
#: :meth:`cranksynth.Design.from_physical` with ``c`` and ``allowable``, then the keys that
#: select the distributed rod and give its section), ``variant`` and ``modes``.
ROD_KEYS = (*FILE_ROD_KEYS, "variant", "modes")


# --------------------------------------------------------------------------- the rod


@dataclass(frozen=True)
class Physical:
    """The SI description of a rod, and the conversions of its results.

    Attributes
    ----------
    si : dict
        L [m], r [m], E [Pa], I [m^4], A [m^2], rho [kg/m^3], m_slider [kg],
        mu_c [Pa s], mu_b [N m s], mu_s [N s/m].
    c : float
        Distance of the outer fibre from the neutral axis [m].
    omega_1t : float
        First flexural natural frequency [rad/s].
    section : dict or None
        The distributed rod's resolved section (G [Pa], nu, shear_coefficient,
        J [kg m]; :func:`cranksynth.rod.params.distributed_section`); None for the
        single-mode and N-mode rods.
    """

    si: dict
    c: float
    omega_1t: float
    section: dict | None = None

    @property
    def distributed(self) -> bool:
        """Whether the rod is the chapter-2 distributed rod (its stresses are its own)."""
        return self.section is not None

    @property
    def tolerance_names(self) -> dict:
        """The SI tolerances of this rod: :data:`SI_TOLERANCES`, and
        :data:`SECTION_TOLERANCES` for the distributed rod."""
        return {**SI_TOLERANCES, **(SECTION_TOLERANCES if self.distributed else {})}

    def si_value(self, name: str) -> float:
        """The nominal value of an SI tolerance's quantity."""
        return float(self.section[name] if name in SECTION_TOLERANCES else self.si[name])

    def parameter(self, name: str, value: float) -> float:
        """The design parameter of an SI quantity at ``value`` (exact: alpha2 = E / (k' G),
        alpha3 = J / (rho I); the others are linear, see :meth:`scale`)."""
        if name == "G":
            return self.si["E"] / (self.section["shear_coefficient"] * value)
        if name == "J":
            return value / (self.si["rho"] * self.si["I"])
        raise ParameterError("name", name, "G or J (the others are linear: use scale)")

    def stress_scales(self) -> dict:
        """The rod's SI section as the ``stress`` parameter of the per-sample task
        (:data:`~cranksynth.analysis.sweep.quantities.STRESS_SCALES`)."""
        s = self.si
        vals = {"omega_1t": self.omega_1t, "length": s["L"], "E": s["E"], "I": s["I"], "A": s["A"],
                "rho": s["rho"], "c": self.c}
        return {k: float(vals[k]) for k in STRESS_SCALES}

    @property
    def rpm_per_omega(self) -> float:
        """Crank speed [rpm] of Omega = 1."""
        return self.omega_1t * 60.0 / (2.0 * math.pi)

    @property
    def mm_per_v(self) -> float:
        """Mid-span deflection [mm] of v = 1 (v = v_mid / L)."""
        return self.si["L"] * 1e3

    def scale(self, name: str) -> float:
        """d(design parameter) / d(SI quantity) of an SI tolerance name at the nominal (all but
        G are linear)."""
        s = self.si
        if name == "G":
            return -self.parameter("G", self.section["G"]) / self.section["G"]
        if name == "J":
            return 1.0 / (s["rho"] * s["I"])
        rhoAL = s["rho"] * s["A"] * s["L"]
        return {"m_slider": 1.0 / rhoAL, "r": 1.0 / s["L"], "mu_c": self.omega_1t / (2.0 * s["E"]),
                "mu_b": math.pi**4 / (2.0 * rhoAL * s["L"] ** 2 * self.omega_1t),
                "mu_s": 1.0 / (2.0 * rhoAL * self.omega_1t)}[name]

    def as_dict(self) -> dict:
        return {"si": dict(self.si), "c": self.c, "omega_1t": self.omega_1t,
                "rpm_per_omega": self.rpm_per_omega, "mm_per_v": self.mm_per_v,
                "distributed": self.distributed,
                "section": None if self.section is None else dict(self.section)}


def physical_rod(rod: Mapping, variant: str | None = None) -> tuple[Design, Physical]:
    """The Design and :class:`Physical` of an SI rod.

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
    check_keys(rod, ROD_KEYS, "", "a key of a physical rod")
    si = {k: v for k, v in rod.items() if k not in ("c", "variant", "modes", *PHYSICAL_DISTRIBUTED)}
    for key in ROD_KEYS[:7]:
        if key not in si:
            raise ParameterError(key, None, "a value (required for a physical rod, SI units)")
    variant = variant or rod.get("variant")
    extra = {k: rod[k] for k in PHYSICAL_DISTRIBUTED if k in rod}
    if variant == DISTRIBUTED and "model" not in extra:
        # as a rod file's variant = "distributed": the distributed rod with the default section
        extra["model"] = DISTRIBUTED
    if extra.get("model") == DISTRIBUTED and variant is None:
        variant = DISTRIBUTED
    design, scales = Design.from_physical(**si, variant=variant, modes=rod.get("modes"), **extra)
    full = {k: float(si.get(k, 0.0)) for k in ROD_KEYS[:10]}
    c = rod.get("c")
    c = math.sqrt(3.0 * full["I"] / full["A"]) if c is None else check_positive("c", c)
    section = None
    if design.distributed:
        section = distributed_section(full["E"], full["I"], full["rho"],
                                      **{k: v for k, v in extra.items() if k != "model"})
    return design, Physical(full, c, scales.omega_1t, section)


def _sample_design(physical: Physical, design: Design, values: Mapping[str, float]) -> Design:
    """The distributed rod's design at the drawn values (name -> value) of its tolerances:
    Design.from_physical of the rod at the SI ones (eta, alpha2, alpha3 from the section),
    then the dimensionless ones (a tolerance on S or eta itself) set on it."""
    si = {**physical.si, **{k: v for k, v in values.items() if k in physical.si}}
    sec = {**physical.section, **{k: v for k, v in values.items() if k in SECTION_TOLERANCES}}
    d, _ = Design.from_physical(**si, variant=design.variant, modes=design.modes, model=DISTRIBUTED, **sec)
    plain = {k: v for k, v in values.items() if k not in physical.si and k not in SECTION_TOLERANCES}
    return d.replace(**plain) if plain else d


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


def _si_domain(name: str, physical: Physical) -> tuple[float, float, bool]:
    """(lo, hi, lo open) of an SI quantity's domain."""
    if name == "r":
        return 0.0, physical.si["L"], True
    if name in SECTION_TOLERANCES:
        return 0.0, math.inf, True
    return 0.0, math.inf, False


def _tolerances(system: Any, physical: Physical | None, tolerances: Mapping, distribution: str,
                truncate: float) -> tuple[Tolerance, ...]:
    if not isinstance(tolerances, Mapping) or not tolerances:
        raise ParameterError("tolerances", tolerances, "a non-empty dict name -> tolerance")
    params = design_parameters(system)
    out: list[Tolerance] = []
    seen: dict[str, str] = {}
    for name, raw in tolerances.items():
        si_names = physical.tolerance_names if physical is not None else {}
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
            d_lo, d_hi, open_lo = _si_domain(name, physical)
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


# ------------------------------------------------------------------------ quantities


@dataclass(frozen=True)
class _Quantity:
    """A quantity as shown: its name, the dimensionless value it scales, unit, label."""

    name: str
    key: str
    factor: float
    unit: str
    label: str
    group: str


def _catalog(physical: Physical | None, groups: Sequence[str], orders: Sequence[int]) -> list[_Quantity]:
    out = []
    si = physical is not None
    rpm = physical.rpm_per_omega if si else 1.0
    mm = physical.mm_per_v if si else 1.0
    if "instability" in groups:
        for key, label in (("pd1", "lower end of the parametric instability interval"),
                           ("pd2", "upper end of the parametric instability interval"),
                           ("width", "width of the parametric instability interval")):
            out.append(_Quantity(f"{key}_rpm" if si else key, key, rpm, "rpm" if si else "Omega", label,
                                 "instability"))
    if "response" in groups:
        out.append(_Quantity("deflection_mm" if si else "amplitude", "amplitude", mm, "mm" if si else "",
                             "peak mid-span deflection at the operating speed" if si
                             else "peak response amplitude at the operating speed", "response"))
        if si:
            kappa = "theta_x" if physical.distributed else "kappa"
            out.append(_Quantity("stress_MPa", "peak_bending", 1e-6, "MPa",
                                 f"peak bending stress E c |{kappa}| / L over span and period at the "
                                 "operating speed (cranksynth.peak_stress)", "response"))
            out.append(_Quantity("combined_MPa", "peak_combined", 1e-6, "MPa",
                                 "peak combined axial + bending stress at the outer fibre at the "
                                 "operating speed (cranksynth.peak_stress)", "response"))
        out.append(_Quantity("spectral_radius", "spectral_radius", 1.0, "",
                             "largest Floquet multiplier modulus at the operating speed (< 1: stable)",
                             "response"))
    if "superharmonic" in groups:
        for k in orders:
            out.append(_Quantity(f"h{k}_peak_mm" if si else f"h{k}_peak", f"h{k}_peak", mm,
                                 "mm" if si else "",
                                 f"peak amplitude of the order-{k} superharmonic resonance", "superharmonic"))
            out.append(_Quantity(f"h{k}_rpm" if si else f"h{k}_omega", f"h{k}_omega", rpm,
                                 "rpm" if si else "Omega", f"speed of the order-{k} superharmonic peak",
                                 "superharmonic"))
    return out


# ------------------------------------------------------------------------- the study


@dataclass(frozen=True)
class ToleranceStudy:
    """The outcome of :func:`tolerance_study`.

    Attributes
    ----------
    design : configured system
        The nominal design.
    physical : Physical or None
        The SI rod (None for a dimensionless design): every quantity then has
        an SI name (``pd1_rpm``, ``deflection_mm``, ``stress_MPa``, ...).
    tolerances : tuple of Tolerance
    distribution : {"uniform", "normal"}
    truncate : float
    seed : int
    operating : dict or None
        ``omega`` (and ``rpm`` for a physical rod) of the operating speed.
    near : float or None
        The speed inside the parametric instability interval (twice the first natural
        frequency unless given); None when the interval was not searched (:attr:`searches`).
    orders : tuple of int
        Superharmonic orders searched.
    groups : tuple of str
        The quantity groups computed (those asked for that have something to search).
    nominal : dict
        The nominal design's dimensionless quantities.
    gradients : dict
        Dimensionless quantity -> {design parameter: exact derivative} at the
        nominal design (the superharmonic peak speeds have none).
    limits : tuple of Limit
    samples : SweepResult
        The sweep of the sampled designs (with its provenance).
    timings : dict
        Seconds of the nominal analysis and of the samples.
    si_draws : dict
        The physical distributed rod's drawn SI values (tolerance name -> (n,)
        array), from which each sample's design was made; empty otherwise.
    windows : dict
        The searched window (lo, hi) in Omega of each searched quantity's key
        (``pd1``, ``pd2``, ``width``: the instability interval's search range;
        ``h{k}_peak``, ``h{k}_omega``: the order-k band).  A sample whose
        value was not found inside it (an end beyond the range, a peak at an
        end of the band) has none (:meth:`found`).
    searches : tuple of Search
        Where the parametric interval and each superharmonic peak were searched
        (:mod:`cranksynth.rod.ranges`' windows from the operating speed and the rod's first
        natural frequency), or why one was not: a resonance far above the operating
        speed is not searched, and its quantities are not in the study.
    """

    design: Any
    physical: Physical | None
    tolerances: tuple
    distribution: str
    truncate: float
    seed: int
    operating: dict | None
    near: float | None
    orders: tuple
    groups: tuple
    nominal: dict
    gradients: dict
    limits: tuple
    samples: SweepResult
    timings: dict = field(default_factory=dict)
    si_draws: dict = field(default_factory=dict)
    windows: dict = field(default_factory=dict)
    searches: tuple = ()
    _arrays: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def _array(self, key: str) -> np.ndarray:
        # a 10^5-sample study asks for each column many times (summaries, fits, limits)
        if key not in self._arrays:
            self._arrays[key] = self.samples.array(key)
        return self._arrays[key]

    # -- what there is

    @property
    def catalog(self) -> list[_Quantity]:
        return _catalog(self.physical, self.groups, self.orders)

    @property
    def quantities(self) -> list[str]:
        """The quantity names (SI names for a physical rod)."""
        return [q.name for q in self.catalog]

    def _quantity(self, name: str) -> _Quantity:
        for q in self.catalog:
            if q.name == name or (self.physical is None and q.key == name):
                return q
        # a physical rod's dimensionless quantities are there too
        for q in _catalog(None, self.groups, self.orders):
            if q.name == name:
                return q
        raise ParameterError("quantity", name, "one of " + ", ".join(self.quantities))

    @property
    def n(self) -> int:
        return len(self.samples.designs)

    @property
    def failures(self) -> int:
        return len(self.samples.failures)

    # -- numbers

    def _has(self, key: str) -> bool:
        if "keys " not in self._arrays:
            self._arrays["keys "] = set(self.samples.keys)
        return key in self._arrays["keys "]

    def _found(self, key: str, value: Any, status: Any, speed: Any) -> Any:
        """Whether a dimensionless value (array or float) was found in its window: ``status``
        the interval's status code (for the width), ``speed`` the peak's speed (for a peak)."""
        if key == "width":
            found = np.isin(status, _WIDTH_FOUND)
        elif key in self.windows and key not in ("pd1", "pd2"):
            # a peak at an end of the band is the band's largest value, not a resonance peak
            lo, hi = self.windows[key]
            with np.errstate(invalid="ignore"):
                found = (np.asarray(speed) > lo) & (np.asarray(speed) < hi)
        else:
            found = True
        return found & np.isfinite(value)

    def _speed_key(self, key: str) -> str:
        return key[:-len("_peak")] + "_omega" if key.endswith("_peak") else key

    def found(self, name: str) -> np.ndarray:
        """Boolean mask of the samples that have the quantity: computed, and (for a searched
        quantity) found inside its window (:attr:`windows`)."""
        q = self._quantity(name)
        sk = self._speed_key(q.key)
        if not self._has(q.key) or (q.key in self.windows and not self._has(sk)):
            return np.zeros(self.n, bool)
        status = self._array("interval_status") if q.key == "width" else None
        speed = self._array(sk) if q.key in self.windows else None
        return np.asarray(self._found(q.key, self._array(q.key), status, speed), bool)

    def values(self, name: str) -> np.ndarray:
        """A quantity over the samples, in its unit (nan where a sample failed or where the
        quantity was not found in its window, :meth:`found`)."""
        q = self._quantity(name)
        if not self._has(q.key):
            return np.full(self.n, math.nan)
        return np.where(self.found(name), self._array(q.key) * q.factor, math.nan)

    def nominal_found(self, name: str) -> bool:
        """Whether the nominal design has the quantity inside its window."""
        q = self._quantity(name)
        nom = self.nominal
        return bool(self._found(q.key, float(nom.get(q.key, math.nan)), nom.get("interval_status", math.nan),
                                float(nom.get(self._speed_key(q.key), math.nan))))

    def nominal_value(self, name: str) -> float:
        """The nominal design's value in the quantity's unit (nan where it was not found)."""
        q = self._quantity(name)
        if not self.nominal_found(name):
            return math.nan
        return float(self.nominal.get(q.key, math.nan)) * q.factor

    def window(self, name: str) -> tuple[float, float] | None:
        """The searched window of a quantity in the unit of its speed (rpm for a physical
        rod, else Omega); None for a quantity that is not searched for."""
        q = self._quantity(name)
        if q.key not in self.windows:
            return None
        f = self.physical.rpm_per_omega if self.physical is not None and q.unit != "" else 1.0
        lo, hi = self.windows[q.key]
        return lo * f, hi * f

    def not_found_text(self, name: str) -> str | None:
        """``"not found in 86582..144303 rpm (the parametric instability interval's search
        range): 40 of 40 samples and the nominal design"`` when some computed samples (or the
        nominal design) have no value of a searched quantity inside its window, else None."""
        w = self.window(name)
        if w is None:
            return None
        ok = self.samples.ok
        missing = int((ok & ~self.found(name)).sum())
        if not missing and self.nominal_found(name):
            return None
        unit = "rpm" if self.physical is not None else "Omega"
        what = "the parametric instability interval's search range" if name.startswith(("pd", "width")) \
            else "the peak's band"
        return (f"not found in {w[0]:.6g}..{w[1]:.6g} {unit} ({what}): {missing} of {int(ok.sum())} "
                f"samples" + ("" if self.nominal_found(name) else " and the nominal design"))

    def validity_bound(self, name: str) -> float | None:
        """The model's validity bound of a deflection quantity in its unit (``VALIDITY`` of
        L: :data:`cranksynth.rod.stress.VALIDITY`); None for the others."""
        q = self._quantity(name)
        if q.key != "amplitude" and not q.key.endswith("_peak"):
            return None
        return VALIDITY * q.factor

    def beyond_validity(self, name: str) -> int:
        """Computed samples whose value exceeds the model's validity bound (0 for the other
        quantities); a peak's value at an end of its band counts too (the harmonic reaches it
        in the band even where the band holds no resonance peak)."""
        b = self.validity_bound(name)
        q = self._quantity(name)
        if b is None or not self._has(q.key):
            return 0
        with np.errstate(invalid="ignore"):
            return int((self._array(q.key) * q.factor > b).sum())

    def linear_check(self, name: str) -> dict | None:
        """Whether the first-order influences describe the samples: the fit's ``r2`` is at
        least :data:`R2_MIN` and, for each tolerance of share >= :data:`SHARE_CHECKED`, the
        exact and fitted slopes have one sign.  None without a gradient.

        Returns
        -------
        dict
            ``meaningful`` (bool), ``r2``, ``disagree`` (tolerances whose slopes disagree
            in sign) and ``reason`` (a phrase; "" when meaningful).
        """
        rows = self.influence(name)
        if rows is None:
            return None
        reg = self.regression(name)
        r2 = reg["r2"]
        disagree = [r["tolerance"] for r in rows if r["share"] >= SHARE_CHECKED
                    and not np.sign(r["sensitivity"]) == np.sign(reg["slopes"][r["tolerance"]])]
        reasons = []
        if not r2 >= R2_MIN:
            reasons.append(f"linear fit R^2 = {r2:.3g} < {R2_MIN:g}: not linear over the tolerances")
        if disagree:
            reasons.append("exact and fitted slopes of " + ", ".join(disagree) + " disagree in sign")
        return {"meaningful": not reasons, "r2": r2, "disagree": disagree, "reason": "; ".join(reasons)}

    def most_influential(self, name: str) -> str | None:
        """The tolerance of the largest first-order share where :meth:`linear_check` says the
        influences are meaningful; None otherwise (or without a gradient)."""
        chk = self.linear_check(name)
        if chk is None or not chk["meaningful"]:
            return None
        return self.influence(name)[0]["tolerance"]

    def sampled(self, tolerance: str) -> np.ndarray:
        """The drawn values of a tolerance's quantity, in its unit (kg, m, ... or dimensionless)."""
        t = self._tolerance(tolerance)
        if t.name in self.si_draws:
            return np.array(self.si_draws[t.name], float)
        p = self._array(t.parameter)
        return t.nominal + (p - self.design.value(t.parameter)) / t.scale

    def _tolerance(self, name: str) -> Tolerance:
        for t in self.tolerances:
            if name in (t.name, t.parameter):
                return t
        raise ParameterError("tolerance", name, "one of " + ", ".join(t.name for t in self.tolerances))

    def describe(self, name: str) -> dict:
        """Summary statistics of a quantity (see :func:`~cranksynth.analysis.sweep.stats.describe`)."""
        return describe(self.values(name))

    def probability(self, limit: Any, confidence: float = 0.95) -> dict:
        """The probability of violating a limit, with its Wilson score interval.

        Returns
        -------
        dict
            ``p`` (violations / computed samples), ``lo``, ``hi`` (the
            interval at ``confidence``), ``violations``, ``n`` (computed
            samples), ``failed`` and ``p_if_failed_violate`` (the estimate
            if every failed sample violated: an upper bound when there are
            failures), ``undefined`` (samples where the quantity does not
            exist, counted as satisfying the limit).
        """
        lim = parse_limit(limit)
        x = self.values(lim.quantity)
        ok = self.samples.ok
        n = int(ok.sum())
        k = int(lim.violated(x[ok]).sum())
        if n == 0:
            raise ConvergenceError(f"every sample of the tolerance study failed; no probability of "
                                   f"{lim.text}")
        lo, hi = wilson_interval(k, n, confidence)
        failed = self.n - n
        return {"limit": lim.as_dict(), "p": k / n, "lo": lo, "hi": hi, "confidence": confidence,
                "violations": k, "n": n, "failed": failed, "p_if_failed_violate": (k + failed) / self.n,
                "undefined": int((~np.isfinite(x[ok])).sum()), "interval": "Wilson score"}

    def gradient(self, name: str) -> dict[str, float] | None:
        """d(quantity)/d(tolerance quantity) at the nominal design, in their units (exact);
        None where the nominal design has no value of it (:meth:`nominal_found`)."""
        q = self._quantity(name)
        g = self.gradients.get(q.key)
        if g is None or not self.nominal_found(name):
            return None
        return {t.name: g[t.parameter] * q.factor * t.scale for t in self.tolerances}

    def influence(self, name: str) -> list[dict] | None:
        """Each tolerance's first-order contribution to a quantity's spread, largest first.

        Each row: ``sensitivity`` dq/dx (exact, in ``unit``: the quantity's unit
        per the tolerance's SI unit), ``std`` std_x (in ``std_unit``),
        ``effect = |dq/dx| std_x`` (the standard deviation the tolerance alone
        would give a linear quantity) and ``share = effect^2 / sum effect^2``;
        ``linear_std`` is the root sum of squares.  None for a quantity
        without a gradient (the peak speeds).
        """
        g = self.gradient(name)
        if g is None:
            return None
        unit = self._quantity(name).unit
        rows = [{"tolerance": t.name, "sensitivity": g[t.name], "unit": f"{unit or '1'}/{t.unit or '1'}",
                 "std": t.std, "std_unit": t.unit, "effect": abs(g[t.name]) * t.std, "effect_unit": unit}
                for t in self.tolerances]
        total = sum(r["effect"] ** 2 for r in rows)
        for r in rows:
            r["share"] = r["effect"] ** 2 / total if total > 0 else 0.0
        return sorted(rows, key=lambda r: -r["effect"])

    def linear_std(self, name: str) -> float:
        rows = self.influence(name)
        return math.nan if rows is None else math.sqrt(sum(r["effect"] ** 2 for r in rows))

    def regression(self, name: str) -> dict:
        """A least-squares fit of the samples, q ~ c + sum_i b_i (x_i - nominal_i): the
        slopes b (per tolerance, in the tolerance's unit) and R^2 -- a check of the
        exact sensitivities and of how linear the quantity is over the tolerances."""
        X = np.column_stack([self.sampled(t.name) - t.nominal for t in self.tolerances])
        y = self.values(name)
        if np.isfinite(y).sum() < len(self.tolerances) + 2:
            nan = math.nan
            return {"slopes": {t.name: nan for t in self.tolerances}, "intercept": nan, "r2": nan}
        b, c, r2 = linear_fit(X, y)
        return {"slopes": {t.name: float(v) for t, v in zip(self.tolerances, b, strict=True)},
                "intercept": c, "r2": r2}

    # -- forms

    def as_dict(self) -> dict:
        """Everything a report shows, JSON-friendly (``data.json`` of the report page)."""
        qs = []
        for q in self.catalog:
            infl = self.influence(q.name)
            reg = self.regression(q.name) if infl is not None else None
            qs.append({"name": q.name, "key": q.key, "unit": q.unit, "label": q.label, "group": q.group,
                       "nominal": self.nominal_value(q.name), "stats": self.describe(q.name),
                       "influence": infl, "linear_std": self.linear_std(q.name),
                       "most_influential": self.most_influential(q.name),
                       "linear_check": self.linear_check(q.name), "regression": reg,
                       "window": self.window(q.name), "not_found": self.not_found_text(q.name),
                       "validity_bound": self.validity_bound(q.name),
                       "beyond_validity": self.beyond_validity(q.name),
                       "nominal_beyond_validity": bool(self.validity_bound(q.name) is not None
                                                       and self.nominal_value(q.name)
                                                       > self.validity_bound(q.name))})
        prov = dict(self.samples.provenance)
        return {
            "kind": "tolerance_study", "design": self.design.as_dict(),
            "physical": None if self.physical is None else self.physical.as_dict(),
            "tolerances": [t.as_dict() for t in self.tolerances], "distribution": self.distribution,
            "truncate": self.truncate, "seed": self.seed, "n": self.n, "failed": self.failures,
            "failures": [f.as_dict() for f in self.samples.failures[:20]],
            "operating": self.operating, "near": self.near, "orders": list(self.orders),
            "searches": [x.as_dict(self._rpm_per_omega) for x in self.searches],
            "resonance_factor": RESONANCE_FACTOR,
            "groups": list(self.groups), "quantities": qs, "r2_min": R2_MIN, "validity": VALIDITY,
            "limits": [self.probability(lim) for lim in self.limits] if self.samples.ok.any() else [],
            "timings": dict(self.timings),
            "provenance": {k: prov.get(k) for k in ("executor", "workers", "start_method", "chunk", "out",
                                                    "resumed", "computed", "started", "finished",
                                                    "wall_time_s", "versions", "host", "task")},
        }

    @property
    def _rpm_per_omega(self) -> float | None:
        return None if self.physical is None else self.physical.rpm_per_omega

    def _validity_notes(self, q: _Quantity) -> list[str]:
        over = self.beyond_validity(q.name)
        if not over:
            return []
        b = self.validity_bound(q.name)
        raw = float(self.nominal.get(q.key, math.nan)) * q.factor
        where = "" if self.nominal_found(q.name) or q.key == "amplitude" else \
            ", the band's largest value, at its end"
        return [f"  note: {q.name} is beyond the model's validity bound {b:.3g} {q.unit} ({VALIDITY:g} of L) "
                f"in {over} of {int(self.samples.ok.sum())} samples (nominal {raw:.3g} {q.unit}{where}): "
                f"the model does not describe that deflection"]

    def summary_lines(self) -> list[str]:
        """The study as text: tolerances, quantities (SI for a physical rod), limits."""
        si = self.physical is not None
        pv = self.samples.provenance
        what = self.design.label()
        if si:
            s_ = self.physical.si
            what = (f"the rod L = {s_['L'] * 1e3:g} mm, r = {s_['r'] * 1e3:g} mm, m_slider = "
                    f"{s_['m_slider'] * 1e3:g} g ({what})")
        lines = [f"tolerance study of {what}: {self.n} samples ({self.distribution}), "
                 f"{self.failures} failed, in {self.timings.get('total_s', math.nan):.1f} s "
                 f"({pv.get('resumed', 0)} resumed; {pv.get('executor')}, {pv.get('workers')} workers)"]
        if self.operating is not None:
            op = self.operating
            lines.append("  operating speed: " + (f"{op['rpm']:g} rpm (Omega = {op['omega']:.6g})" if si
                                                  else f"Omega = {op['omega']:.6g}"))
        lines += ["  " + x.text(self._rpm_per_omega) for x in self.searches]
        for t in self.tolerances:
            unit, f = t.shown
            sym = "+-" if self.distribution == "uniform" else "sigma"
            lines.append(f"  tolerance {t.name}: {t.nominal * f:.6g} {unit} {sym} "
                         f"{t.tolerance * f:.4g} {unit}"
                         + (f" ({t.parameter} {sym} {abs(t.tolerance * t.scale):.4g}"
                            + (" to first order" if t.name in _NONLINEAR else "") + ")" if t.unit else ""))
        lines.append(f"  {'quantity':<18} {'unit':<6} {'nominal':>11} {'mean':>11} {'std':>10} "
                     f"{'1 %':>11} {'99 %':>11}  most influential (share)")
        notes = []
        for q in self.catalog:
            s = self.describe(q.name)
            infl = self.influence(q.name)
            chk = self.linear_check(q.name)
            if chk is None:
                most = "-"
            elif chk["meaningful"]:
                most = f"{infl[0]['tolerance']} ({infl[0]['share']:.0%}, R^2 {chk['r2']:.3f})"
            else:
                most = "- (see note)"
                notes.append(f"  note: {q.name}: no influence reported: {chk['reason']}")
            missing = self.not_found_text(q.name)
            if s["n"] == 0 and missing is not None:
                lines.append(f"  {q.name:<18} {q.unit:<6} {missing}")
                notes += self._validity_notes(q)
                continue
            lines.append(f"  {q.name:<18} {q.unit:<6} {self.nominal_value(q.name):>11.6g} {s['mean']:>11.6g} "
                         f"{s['std']:>10.3g} {s['p1']:>11.6g} {s['p99']:>11.6g}  {most}")
            if missing is not None:
                notes.append(f"  note: {q.name}: {missing} (left out of its statistics)")
            notes += self._validity_notes(q)
        lines += notes
        for lim in self.limits:
            if not self.samples.ok.any():
                break
            p = self.probability(lim)
            lines.append(f"  limit {lim.text}: P(violation) = {p['p']:.4g} (95 % Wilson interval "
                         f"{p['lo']:.4g} to {p['hi']:.4g}), {p['violations']} of {p['n']}"
                         + (f"; {p['failed']} failed samples (all violating: {p['p_if_failed_violate']:.4g})"
                            if p["failed"] else "")
                         + (f"; {p['undefined']} samples without the quantity (counted as satisfying)"
                            if p["undefined"] else ""))
        return lines


# ---------------------------------------------------------------------- the function


def _groups(quantities: Any) -> tuple[str, ...]:
    if quantities is None:
        return GROUP_NAMES
    items = [quantities] if isinstance(quantities, str) else list(quantities)
    if not items:
        raise ParameterError("quantities", quantities, "one or more of " + ", ".join(GROUP_NAMES))
    for g in items:
        if g not in GROUP_NAMES:
            raise ParameterError("quantities", g, "one or more of " + ", ".join(GROUP_NAMES))
    return tuple(g for g in GROUP_NAMES if g in items)


def _orders(orders: Any) -> dict[int, tuple[float, float] | None]:
    """Order -> the band given (None: the rule's window, :func:`_searches`)."""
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


@dataclass(frozen=True)
class Search:
    """Where a tolerance study looks for one resonance, or why it does not.

    The windows are those of :mod:`cranksynth.rod.ranges` (the report's rule): each
    resonance at its multiple of the rod's first natural frequency at rest, with its
    margin (the parametric interval +-25 % around 2 f1, a superharmonic peak of order k
    +-15 % around f1 / k); one further above the operating speed than
    :data:`~cranksynth.rod.ranges.RESONANCE_FACTOR` times it is not searched.

    Attributes
    ----------
    resonance : Resonance
        The resonance (its speed ``omega`` in Omega, its ratio to the operating speed,
        nan without one; ``studied``: searched).
    window : (float, float) or None
        The searched speeds (Omega); None when it is not searched.
    given : bool
        Whether the caller gave the place (``near``, an order's band) rather than the rule.
    """

    resonance: Resonance
    window: tuple[float, float] | None
    given: bool = False

    @property
    def searched(self) -> bool:
        return self.window is not None

    def text(self, rpm_per_omega: float | None = None) -> str:
        """One line: where it is searched (rpm for a physical rod), or why it is not."""
        r = self.resonance
        if self.window is None:
            return r.far_text(rpm_per_omega) + ": not searched"
        f, unit = (rpm_per_omega, "rpm") if rpm_per_omega else (1.0, "Omega")
        lo, hi = self.window
        where = ("the band given" if self.given and r.key != "parametric" else
                 f"+-{r.margin:.0%} around {'near' if self.given else 'it'}")
        return (f"the {r.name} at {r.omega * f:.6g} {unit} is searched in {lo * f:.6g}..{hi * f:.6g} {unit} "
                f"({where})")

    def as_dict(self, rpm_per_omega: float | None = None) -> dict:
        r = self.resonance
        rpm = (lambda w: w * rpm_per_omega) if rpm_per_omega else (lambda w: None)
        return {"key": r.key, "name": r.name, "omega": r.omega, "rpm": rpm(r.omega),
                "ratio": r.ratio, "margin": r.margin, "searched": self.searched, "given": self.given,
                "window": None if self.window is None else list(self.window),
                "window_rpm": None if self.window is None or not rpm_per_omega
                else [rpm(w) for w in self.window], "text": self.text(rpm_per_omega)}


def _first_frequency(system: Any) -> float:
    """The first (transverse) natural frequency of the system at rest, Omega units."""
    f = natural_frequencies(system, omega=0.0, kind="transverse")
    if not len(f):
        raise ParameterError("rod", system.label(), "a system with an oscillatory mode at rest (its first "
                             "natural frequency places the searched windows); give near and the "
                             "orders' bands")
    return float(f[0])


def _searches(system: Any, groups: tuple, operating: float | None, near: float | None,
              orders: dict[int, tuple[float, float] | None]) -> list[Search]:
    """Where the study looks for the parametric interval and each superharmonic peak:
    :mod:`cranksynth.rod.ranges`'s windows from the operating speed and the first natural
    frequency (``near`` and a given band instead where the caller gives them)."""
    out = []
    f1 = None
    if ("instability" in groups and near is None) or any(b is None for b in orders.values()):
        f1 = _first_frequency(system)
    if "instability" in groups:
        key, name, multiple, margin = next(x for x in RESONANCES if x[0] == "parametric")
        if near is not None:
            # the caller places it: searched around near with the rule's margin
            r = Resonance(key, name, near, near / operating if operating else math.nan, True, margin)
        else:
            r = resonance(key, name, multiple, margin, operating, f1)
        out.append(Search(r, r.window if r.studied else None, near is not None))
    for k, band in orders.items():
        if band is not None:
            r = superharmonic(k, operating, 0.5 * (band[0] + band[1]) * k)
            out.append(Search(Resonance(r.key, r.name, r.omega, r.ratio, True, r.margin), band, True))
        else:
            r = superharmonic(k, operating, f1)
            out.append(Search(r, r.window if r.studied else None))
    return out


def _nominal(system: Any, groups: tuple, omega: float | None, near: float | None,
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


def _operating_speed(rpm: float | None, omega: float | None, physical: Physical | None,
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


def _check_limits(lims: tuple, physical: Physical | None, groups: tuple, orders: tuple,
                  searches: tuple) -> None:
    """Each limit names a quantity the study computes (a physical rod's SI names or the
    dimensionless ones); the message lists them and the resonances not searched."""
    known = _catalog(physical, groups, orders)
    if physical is not None:               # the dimensionless names are there too
        known += _catalog(None, groups, orders)
    rpm_f = physical.rpm_per_omega if physical is not None else None
    for lim in lims:
        if lim.quantity not in {q.name for q in known}:
            skipped = [x.text(rpm_f) for x in searches if not x.searched]
            raise ParameterError("limits", lim.text, "a limit on one of "
                                 + ", ".join(q.name for q in _catalog(physical, groups, orders))
                                 + (f" ({'; '.join(skipped)})" if skipped else ""))


def _sample_designs(design: Any, physical: Physical | None, tols: tuple, n: int, seed: int,
                    distribution: str, truncate: float) -> tuple[list, dict[str, np.ndarray]]:
    """The n sampled systems and, for a physical distributed rod, the drawn SI values by
    tolerance name (else empty)."""
    if physical is not None and physical.distributed:
        # each sample is the rod at its drawn SI values (alpha2 is not linear in G), the same
        # variates as the parameter draws below would use
        z = variates(design, {t.parameter for t in tols}, n, seed, distribution, truncate)
        si_draws = {t.name: t.nominal + t.tolerance * z[t.parameter] for t in tols}
        designs = [_sample_design(physical, design, {k: float(v[i]) for k, v in si_draws.items()})
                   for i in range(n)]
        return designs, si_draws
    draws = draw(design, {t.parameter: t.tolerance * t.scale for t in tols}, n, seed, distribution,
                 truncate)
    return [design.replace(**{k: float(v[i]) for k, v in draws.items()}) for i in range(n)], {}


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
    groups = _groups(quantities)
    asked = _orders(orders) if "superharmonic" in groups else {}
    tols = _tolerances(design, physical, tolerances, distribution, truncate)
    lims = tuple(parse_limit(x) for x in (limits or ()))
    omega, operating = _operating_speed(rpm, omega, physical, groups)
    near_v = check_omega(near, "near") if near is not None and "instability" in groups else None
    searches = tuple(_searches(design, groups, omega, near_v, asked))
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
    _check_limits(lims, physical, groups, tuple(bands), searches)

    values, grads, params = _nominal(design, groups, omega, near_v, bands,
                                     physical.stress_scales() if physical is not None else None,
                                     None if parametric is None else parametric.window)
    t1 = time.perf_counter()
    designs, si_draws = _sample_designs(design, physical, tols, n, seed, distribution, truncate)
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
