"""The SI units of a rod: one object that turns dimensionless results into rpm, mm, N and Pa.

:class:`RodUnits` is what :meth:`cranksynth.Design.from_physical` returns beside the
design (``design, units = Design.from_physical(...)``): the scales of the rod
(omega_1t, L, the time 1/omega_1t), its section and material, the SI inputs it was
built from and, for the distributed rod, its resolved section.  Every SI number of the
package comes from it: the speeds of the CLI, the study's and the report's rpm and mm
columns (:meth:`RodUnits.rpm`, :meth:`RodUnits.mm`), the stresses
(:func:`cranksynth.peak_stress`), a tolerance study's SI tolerances and quantities.
``Design.from_physical`` is the one place SI inputs become a design and its units
(docs/model.md); the class's own constructor restores units from their scales (a sweep's
task parameters carry them so).

:data:`NO_UNITS` stands for a dimensionless study (a design given without SI values):
the same conversions, each None.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from cranksynth._util.data import finite
from cranksynth._util.fields import strict_fields
from cranksynth.errors import ParameterError, check_positive

__all__ = ["NO_UNITS", "NoUnits", "RodUnits", "omega_from_rpm", "units_of"]

#: The fields of :class:`RodUnits` that :func:`cranksynth.peak_stress` needs of a rod (SI:
#: rad/s, m, Pa, m^4, m^2, kg/m^3, m), in the order :meth:`RodUnits.stress_scales` gives them.
STRESS_FIELDS = ("omega_1t", "length", "E", "I", "A", "rho", "c")


def omega_from_rpm(rpm: float, omega_1t: float) -> float:
    """Frequency ratio Omega = (2 pi rpm / 60) / omega_1t.

    Parameters
    ----------
    rpm : float
        Crank speed [rev/min], > 0.
    omega_1t : float
        First flexural natural frequency [rad/s], > 0.
    """
    rpm = check_positive("rpm", rpm)
    omega_1t = check_positive("omega_1t", omega_1t)
    return 2.0 * math.pi * rpm / 60.0 / omega_1t


def _given(x: Any) -> bool:
    """Whether a value to convert is a finite number (None and nan convert to None)."""
    return x is not None and math.isfinite(float(x))


@strict_fields
@dataclass(frozen=True)
class RodUnits:
    """The SI units of a rod: its scales, section and material, and the conversions.

    Built by :meth:`cranksynth.Design.from_physical`, which fills every field.  The
    constructor takes the scales themselves: ``RodUnits(omega_1t, length)`` alone converts
    speeds and deflections but not stresses or masses (the section fields are then None).

    Attributes
    ----------
    omega_1t : float
        First flexural natural frequency of the pinned-pinned rod [rad/s], > 0.
    length : float
        Length scale L [m], > 0: the dimensionless deflection v is v_mid / L.
    time : float
        Time scale 1 / omega_1t [s].
    E, I, A, rho : float or None
        Young's modulus [Pa], second moment of area [m^4], section area
        [m^2] and density [kg/m^3] of the rod.
    c : float or None
        Outer-fibre distance from the neutral axis [m].
    allowable : float or None
        Allowable (or endurance) stress [Pa], if one was given.
    si : dict or None
        The SI rod ``from_physical`` was given, checked: L [m], r [m], E [Pa], I [m^4],
        A [m^2], rho [kg/m^3], m_slider [kg], mu_c [Pa s], mu_b [N m s], mu_s [N s/m]
        (:data:`~cranksynth.rod.params.PHYSICAL_FIELDS`' first ten, the damping 0 where
        not given); None for units restored from their scales.  A study's SI columns are
        given where it is set (``if units.si``).
    section : dict or None
        The distributed rod's resolved section (G [Pa], nu, shear_coefficient, J [kg m];
        :func:`cranksynth.rod.params.distributed_section`); None for the other rods.
    """

    omega_1t: float
    length: float
    time: float = field(init=False)
    E: float | None = None
    I: float | None = None  # noqa: E741 -- I is the conventional symbol
    A: float | None = None
    rho: float | None = None
    c: float | None = None
    allowable: float | None = None
    # dicts: left out of the hash (units with them still compare by value)
    si: dict | None = field(default=None, hash=False)
    section: dict | None = field(default=None, hash=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", 1.0 / self.omega_1t)

    # -- what is known

    @property
    def has_section(self) -> bool:
        """Whether the section and material are known (stresses and masses can be given)."""
        return None not in (self.E, self.I, self.A, self.rho, self.c)

    @property
    def distributed(self) -> bool:
        """Whether the rod is the chapter-2 distributed rod (its section is resolved)."""
        return self.section is not None

    def _need_section(self, what: str) -> None:
        if not self.has_section:
            raise ParameterError("scales", self, f"RodUnits with E, I, A, rho and c (from "
                                 f"Design.from_physical) for {what}")

    def _need_si(self, what: str) -> None:
        if self.si is None:
            raise ParameterError("units", self, f"RodUnits with the SI rod (from Design.from_physical) "
                                 f"for {what}")

    # -- speeds and deflections

    def omega_from_rpm(self, rpm: float) -> float:
        """Frequency ratio Omega for a crank speed in revolutions per minute (> 0)."""
        return omega_from_rpm(rpm, self.omega_1t)

    def rpm_from_omega(self, omega: float) -> float:
        """Crank speed [rpm] for a frequency ratio Omega (> 0)."""
        return check_positive("omega", omega) * self.omega_1t * 60.0 / (2.0 * math.pi)

    def deflection_m(self, v: float) -> float:
        """Mid-span deflection in metres for a dimensionless deflection v."""
        return v * self.length

    @property
    def rpm_per_omega(self) -> float:
        """Crank speed [rpm] of Omega = 1."""
        return self.omega_1t * 60.0 / (2.0 * math.pi)

    @property
    def mm_per_v(self) -> float:
        """Mid-span deflection [mm] of v = 1 (v = v_mid / L)."""
        return self.length * 1e3

    def rpm(self, omega: float | None) -> float | None:
        """Crank speed [rpm] of a frequency ratio, JSON-ready: None for None, nan or Omega <= 0."""
        if not _given(omega) or float(omega) <= 0:
            return None
        return finite(self.rpm_from_omega(float(omega)))

    def mm(self, v: float | None) -> float | None:
        """Mid-span deflection [mm] of a dimensionless deflection, JSON-ready (None for None, nan)."""
        if not _given(v):
            return None
        return finite(1e3 * self.deflection_m(float(v)))

    def rpm_width(self, d_omega: float | None) -> float | None:
        """A width in Omega as a width in rpm, JSON-ready (None for None, nan)."""
        if not _given(d_omega):
            return None
        return finite(float(d_omega) * self.omega_1t * 60.0 / (2.0 * math.pi))

    # -- forces and masses

    @property
    def rod_mass(self) -> float:
        """rho A L [kg]."""
        self._need_section("the rod mass")
        return self.rho * self.A * self.length

    @property
    def euler_load(self) -> float:
        """Euler buckling load of the pinned-pinned rod, pi^2 E I / L^2 [N]."""
        self._need_section("the Euler load")
        return math.pi**2 * self.E * self.I / self.length**2

    @property
    def force(self) -> float:
        """The unit of the dimensionless axial force, rho A L^2 omega_1t^2 [N]
        (= pi^2 times the Euler load)."""
        self._need_section("forces")
        return self.rho * self.A * self.length**2 * self.omega_1t**2

    def stress_scales(self) -> dict:
        """The scales :func:`cranksynth.peak_stress` needs (:data:`STRESS_FIELDS`), as floats:
        the ``stress`` parameter of a sweep's sample task, from which ``RodUnits(**it)``
        restores them."""
        self._need_section("stresses")
        return {k: float(getattr(self, k)) for k in STRESS_FIELDS}

    # -- the SI rod

    def physical(self, design: Any) -> dict:
        """The SI rod of a design with this rod's length, section and material.

        The inverse of :meth:`Design.from_physical`: ``m_slider = S rho A L``,
        ``r = xi L``, ``mu_c = 2 E mu2 / omega_1t``, ``mu_b = 2 mu3 rho A L^3
        omega_1t / pi^4``, ``mu_s = 2 mu4 rho A L omega_1t``; L, E, I, A, rho, c
        and allowable are this rod's.  Used to give an optimized design in SI.

        Parameters
        ----------
        design : Design
            A design of the rod (its S, xi, mu2, mu3, mu4).

        Returns
        -------
        dict
            Keys :data:`~cranksynth.rod.params.PHYSICAL_FIELDS` (allowable None if none was given).
        """
        self._need_section("an SI rod")
        L, w = self.length, self.omega_1t
        m = self.rho * self.A * L
        return {"L": L, "r": design.xi * L, "E": self.E, "I": self.I, "A": self.A, "rho": self.rho,
                "m_slider": design.S * m, "mu_c": 2.0 * self.E * design.mu2 / w,
                "mu_b": 2.0 * design.mu3 * m * L**2 * w / math.pi**4,
                "mu_s": 2.0 * design.mu4 * m * w, "c": self.c, "allowable": self.allowable}

    def si_value(self, name: str) -> float:
        """The nominal value of an SI input (``m_slider``, ``r``, ``mu_c``, ...) or of the
        distributed rod's section (``G``, ``J``)."""
        self._need_si(f"the SI value of {name}")
        source = self.section if self.section is not None and name in self.section else self.si
        if name not in source:
            raise ParameterError("name", name, "an SI input (" + ", ".join([*self.si, *(self.section or ())])
                                 + ")")
        return float(source[name])

    def parameter(self, name: str, value: float) -> float:
        """The design parameter of a section quantity at ``value`` (exact: alpha2 = E / (k' G),
        alpha3 = J / (rho I)); the other SI inputs are linear, see :meth:`scale`."""
        self._need_si(f"the parameter of {name}")
        if name == "G" and self.section is not None:
            return self.si["E"] / (self.section["shear_coefficient"] * value)
        if name == "J" and self.section is not None:
            return value / (self.si["rho"] * self.si["I"])
        raise ParameterError("name", name, "G or J of the distributed rod (the others are linear: use scale)")

    def scale(self, name: str) -> float:
        """d(design parameter) / d(SI input) at the nominal rod: S per kg of ``m_slider``, xi
        per m of ``r``, mu2, mu3, mu4 per unit of ``mu_c``, ``mu_b``, ``mu_s``; alpha2 per Pa
        of ``G`` and alpha3 per kg m of ``J`` for the distributed rod (all but G are linear)."""
        self._need_si(f"the scale of {name}")
        s = self.si
        if name in ("G", "J") and self.section is not None:
            if name == "G":
                return -self.parameter("G", self.section["G"]) / self.section["G"]
            return 1.0 / (s["rho"] * s["I"])
        rhoAL = s["rho"] * s["A"] * s["L"]
        scales = {"m_slider": lambda: 1.0 / rhoAL, "r": lambda: 1.0 / s["L"],
                  "mu_c": lambda: self.omega_1t / (2.0 * s["E"]),
                  "mu_b": lambda: math.pi**4 / (2.0 * rhoAL * s["L"] ** 2 * self.omega_1t),
                  "mu_s": lambda: 1.0 / (2.0 * rhoAL * self.omega_1t)}
        if name not in scales:
            raise ParameterError("name", name, "one of " + ", ".join(scales)
                                 + (", G, J" if self.section is not None else ""))
        return scales[name]()

    def as_dict(self) -> dict:
        """The SI rod, its scales and its section, JSON-friendly (a tolerance study's ``physical``)."""
        return {"si": None if self.si is None else dict(self.si), "c": self.c, "omega_1t": self.omega_1t,
                "rpm_per_omega": self.rpm_per_omega, "mm_per_v": self.mm_per_v,
                "distributed": self.distributed,
                "section": None if self.section is None else dict(self.section)}


class NoUnits:
    """The units of a dimensionless study: every SI conversion is None.

    It answers :class:`RodUnits`' conversions (``rpm``, ``mm``, ``rpm_width``) and ``si``
    (None), so code that prints or stores SI columns takes either.
    """

    si = None

    def rpm(self, omega: float | None) -> None:
        """No crank speed without omega_1t."""
        return None

    def mm(self, v: float | None) -> None:
        """No deflection in mm without the rod's length."""
        return None

    def rpm_width(self, d_omega: float | None) -> None:
        """No width in rpm without omega_1t."""
        return None

    def __repr__(self) -> str:
        return "NO_UNITS"


#: The units of a dimensionless study (:class:`NoUnits`).
NO_UNITS = NoUnits()


def units_of(units: RodUnits | None) -> RodUnits | NoUnits:
    """The units a study converts with: the rod's :class:`RodUnits`, or :data:`NO_UNITS`
    for a design without SI values (None)."""
    if units is None:
        return NO_UNITS
    if not isinstance(units, RodUnits):
        raise ParameterError("units", type(units).__name__, "RodUnits (from Design.from_physical) or None")
    return units
