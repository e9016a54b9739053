"""The slider-crank's rigid-body kinematics with a piston-pin offset (shared by the rod models).

Conventions: the crank angle ``theta = Omega t`` [rad] turns counter-clockwise,
theta = 0 with the crank pin A on the slider's side of O; the guide is the
line ``y = offset`` (offset = e/L, positive on the side the crank pin passes at
theta = 90 deg); the rod angle phi is measured from the guide to A-B,
counter-clockwise (eq. 4.11), so ``sin(phi) = offset - xi sin(theta)`` and the
slider's position along the guide is ``Z = xi cos(theta) + cos(phi)`` [L].  The
crank completes a turn only if ``|offset| + xi < 1``.  :func:`dead_centres` and
:func:`stroke` give the closed forms; docs/slider-force.md section 1 derives them.

:class:`SliderForce` is a gas or process force on the slider along the guide,
positive towards the crank, as a periodic table over one crank revolution
(0..360 deg) or two (0..720 deg), interpolated by the periodic cubic spline
(C2, through every point); :meth:`SliderForce.expression` is the same spline as
a CasADi expression.  The rod models take it in units of rho A L^2 omega_1t^2,
in which the Euler load is 1/pi^2 (docs/slider-force.md section 2).

Nothing here depends on a rod model: the CasADi expressions are what the rod
models differentiate, the numpy closed forms what their tests check against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

from cranksynth.errors import ParameterError, check_finite

__all__ = ["CompressorCycle", "SliderForce", "check_offset", "compressor_cycle", "dead_centres", "rod_angle",
           "slider_position", "stroke"]


def check_offset(offset: object, xi: float) -> float:
    """The pin offset e/L as a float, or ParameterError naming ``offset``.

    The crank completes a turn only if ``|offset| + xi < 1``.
    """
    e = check_finite("offset", offset)
    if not abs(e) + xi < 1.0:
        raise ParameterError("offset", offset, f"(-{1.0 - xi:g}, {1.0 - xi:g}), i.e. |offset| < 1 - xi",
                             "with |e/L| + r/L >= 1 the crank cannot complete a turn")
    return e


def rod_angle(t: ca.SX, xi: ca.SX, omega: ca.SX, offset: ca.SX | float = 0.0) -> tuple[ca.SX, ca.SX, ca.SX]:
    """The exact rod angle phi(t), ``sin(phi) = offset - xi sin(Omega t)``, and its two time derivatives.

    Parameters
    ----------
    t : casadi.SX
        Dimensionless time omega_1t t (a symbol: the derivatives are taken by AD).
    xi, omega, offset : casadi.SX or float
        r/L, the speed ratio Omega and the pin offset e/L (module docstring for its sign).

    Returns
    -------
    phi, phi_dot, phi_ddot : casadi.SX
        [rad] and its derivatives with respect to t.  With ``offset = 0`` the
        expression is eq. (4.11)'s ``-asin(xi sin(Omega t))`` to the last bit
        (``a - 0`` is ``a`` in floating point).
    """
    phi = -ca.asin(xi * ca.sin(omega * t) - offset)
    phid = ca.jacobian(phi, t)
    phidd = ca.jacobian(phid, t)
    return phi, phid, phidd


def slider_position(theta, xi: float, offset: float = 0.0) -> np.ndarray:
    """Z(theta) = xi cos(theta) + cos(phi): the slider's distance from O along the guide [L].

    ``theta`` is the crank angle [rad] (any shape).
    """
    th = np.asarray(theta, float)
    s = offset - xi * np.sin(th)
    return xi * np.cos(th) + np.sqrt(1.0 - s * s)


def dead_centres(xi: float, offset: float = 0.0) -> tuple[float, float]:
    """Crank angles [rad] of the outer (theta_o, Z largest) and inner (theta_i) dead centres.

    ``theta_o = asin(offset/(1 + xi))`` in (-pi/2, pi/2), ``theta_i = pi + asin(offset/(1 - xi))``.
    """
    e = check_offset(offset, check_finite("xi", xi))
    return math.asin(e / (1.0 + xi)), math.pi + math.asin(e / (1.0 - xi))


def stroke(xi: float, offset: float = 0.0) -> float:
    """The slider stroke sqrt((1 + xi)^2 - e^2) - sqrt((1 - xi)^2 - e^2) [L] (2 xi without offset)."""
    e = check_offset(offset, check_finite("xi", xi))
    return math.sqrt((1.0 + xi) ** 2 - e * e) - math.sqrt((1.0 - xi) ** 2 - e * e)


#: Relative mismatch of a table's first and last force accepted as periodic (rounding of a
#: table written to ~12 digits).
PERIODIC_TOLERANCE = 1e-9


@dataclass(frozen=True)
class SliderForce:
    """A periodic gas or process force on the slider, as a table over the crank angle.

    Parameters
    ----------
    crank_angle_deg : sequence of float
        Crank angles theta [deg] of the table, strictly increasing from 0 to 360
        (one revolution) or to 720 (a four-stroke cycle, two revolutions); at
        least 4 points.
    force : sequence of float
        The force at each angle, positive pushing the piston towards the crank;
        finite, the last equal to the first (periodic, to 1e-9 of the largest
        |force|).  Units: N for :meth:`cranksynth.Design.from_physical` and rod
        files; rho A L^2 omega_1t^2 (the Euler load is 1/pi^2) for a
        dimensionless :class:`cranksynth.Design`.

    Raises
    ------
    ParameterError
        Naming ``crank_angle_deg`` or ``force`` and what is wrong: unequal
        lengths, fewer than 4 points, not increasing, not starting at 0 or not
        ending at 360 or 720, NaN or infinite values, not periodic.

    Examples
    --------
    >>> from cranksynth.rod.slider import SliderForce
    >>> f = SliderForce(crank_angle_deg=[0, 90, 180, 270, 360], force=[1.0, 2.0, 1.0, 0.0, 1.0])
    >>> f.revolutions, float(f.value(math.pi / 2))
    (1, 2.0)
    """

    crank_angle_deg: tuple[float, ...]
    force: tuple[float, ...]

    def __post_init__(self) -> None:
        ang = _table("crank_angle_deg", self.crank_angle_deg)
        F = _table("force", self.force)
        if F.size != ang.size:
            raise ParameterError("force", f"{F.size} values", f"one per crank angle ({ang.size})",
                                 "the table's columns have unequal lengths")
        if ang.size < 4:
            raise ParameterError("crank_angle_deg", f"{ang.size} points", ">= 4 points",
                                 "a periodic cubic spline needs at least three intervals")
        if not np.all(np.diff(ang) > 0):
            k = int(np.argmax(np.diff(ang) <= 0))
            raise ParameterError("crank_angle_deg", f"[..., {ang[k]:g}, {ang[k + 1]:g}, ...]",
                                 "strictly increasing angles")
        if ang[0] != 0.0 or ang[-1] not in (360.0, 720.0):
            raise ParameterError("crank_angle_deg", f"{ang[0]:g} .. {ang[-1]:g}",
                                 "0 .. 360 (one revolution) or 0 .. 720 (a four-stroke cycle)")
        if abs(F[-1] - F[0]) > PERIODIC_TOLERANCE * max(1.0, float(np.max(np.abs(F)))):
            raise ParameterError("force", f"{F[0]:g} at 0 deg and {F[-1]:g} at {ang[-1]:g} deg",
                                 "a periodic table (the last value equal to the first)")
        F[-1] = F[0]
        object.__setattr__(self, "crank_angle_deg", tuple(float(a) for a in ang))
        object.__setattr__(self, "force", tuple(float(v) for v in F))

    @property
    def revolutions(self) -> int:
        """1 (a 360 deg table) or 2 (720 deg: the force, and the orbit, repeat every two turns)."""
        return 1 if self.crank_angle_deg[-1] == 360.0 else 2

    @cached_property
    def _spline(self) -> CubicSpline:
        return CubicSpline(np.radians(self.crank_angle_deg), self.force, bc_type="periodic")

    def value(self, theta, derivative: int = 0) -> np.ndarray:
        """F (or its ``derivative``-th derivative in theta) at crank angles ``theta`` [rad], any real."""
        period = 2.0 * math.pi * self.revolutions
        return self._spline(np.mod(np.asarray(theta, float), period), derivative)

    def expression(self, theta: ca.SX) -> ca.SX:
        """The same spline as a CasADi expression of the crank angle ``theta`` [rad]."""
        period = 2.0 * math.pi * self.revolutions
        th = theta - period * ca.floor(theta / period)
        knots = self._spline.x
        c = self._spline.c
        out = 0
        for i in range(knots.size - 2, -1, -1):
            h = th - knots[i]
            piece = ((c[0, i] * h + c[1, i]) * h + c[2, i]) * h + c[3, i]
            out = piece if i == knots.size - 2 else ca.if_else(th < knots[i + 1], piece, out)
        return out

    def mean(self) -> float:
        """The cycle mean of the spline, (1/Theta) int_0^Theta F dtheta over its period Theta
        (360 or 720 deg): the exact integral of the cubics."""
        sp = self._spline
        return float(sp.integrate(sp.x[0], sp.x[-1]) / (sp.x[-1] - sp.x[0]))

    def angle_of(self, value: float) -> float:
        """A crank angle [rad] in the table's period where the spline equals ``value``
        (the first root; ParameterError naming ``force`` when it never does)."""
        sp = self._spline
        roots = sp.solve(float(value), extrapolate=False)
        if roots.size == 0:
            # a table point where the spline meets the value exactly is a root too
            at = np.flatnonzero(sp.c[-1] == float(value))
            if at.size == 0:
                lo, hi = float(np.min(self.force)), float(np.max(self.force))
                raise ParameterError("force", value, f"a value the table takes ({lo:g} .. {hi:g})")
            return float(sp.x[at[0]])
        return float(roots[0])

    def largest(self) -> tuple[float, float]:
        """(largest force of the spline, its crank angle [deg]): the largest value at the
        table's points and at the zeros of the spline's derivative."""
        sp = self._spline
        cand = np.concatenate([sp.x, sp.derivative().roots(extrapolate=False)])
        # a constant piece's derivative vanishes identically: its "roots" are NaN
        cand = cand[np.isfinite(cand)]
        vals = sp(cand)
        k = int(np.argmax(vals))
        return float(vals[k]), math.degrees(float(cand[k]))

    @classmethod
    def from_table(cls, table: object, where: str = "slider_force") -> SliderForce:
        """The force [N] of a rod file's ``[slider_force]`` table.

        Keys: ``crank_angle_deg`` and either ``force`` [N] or ``pressure`` [Pa, gauge,
        pushing the piston towards the crank] with ``bore`` [m] (area pi bore^2 / 4)
        or ``area`` [m^2].  Errors name the key dotted under ``where``.
        """
        if not isinstance(table, dict):
            raise ParameterError(where, table, "a table with crank_angle_deg and force (or pressure "
                                 "with bore or area)")
        keys = ("crank_angle_deg", "force", "pressure", "bore", "area")
        for k in table:
            if k not in keys:
                raise ParameterError(f"{where}.{k}", table[k], f"a key of [{where}] ({', '.join(keys)})")
        if "crank_angle_deg" not in table:
            raise ParameterError(f"{where}.crank_angle_deg", None, "a list of crank angles [deg], 0 .. 360")
        if ("force" in table) == ("pressure" in table):
            raise ParameterError(f"{where}.force", table.get("force"),
                                 "either force [N] or pressure [Pa] with bore or area (one of them)")
        if "force" in table:
            if "bore" in table or "area" in table:
                k = "bore" if "bore" in table else "area"
                raise ParameterError(f"{where}.{k}", table[k], "only with pressure (force is in N)")
        else:
            if ("bore" in table) == ("area" in table):
                raise ParameterError(f"{where}.bore", table.get("bore"),
                                     "either bore [m] or area [m^2] with pressure (one of them)")
            k = "bore" if "bore" in table else "area"
            size = check_finite(f"{where}.{k}", table[k])
            if size <= 0:
                raise ParameterError(f"{where}.{k}", table[k], "> 0")
            area = math.pi * size**2 / 4 if k == "bore" else size
        values = table["force"] if "force" in table else table["pressure"]
        try:
            # validated as given (the pressure in Pa), then scaled to N
            out = cls(_table(f"{where}.crank_angle_deg", table["crank_angle_deg"]), values)
        except ParameterError as exc:
            if exc.name in ("crank_angle_deg", "force"):
                name = "pressure" if exc.name == "force" and "pressure" in table else exc.name
                raise ParameterError(f"{where}.{name}", exc.value, exc.allowed, exc.why) from None
            raise
        return out if "force" in table else out.scaled(area)

    def scaled(self, factor: float) -> SliderForce:
        """The same table with every force times ``factor`` (e.g. N -> rho A L^2 omega_1t^2)."""
        return SliderForce(self.crank_angle_deg, tuple(factor * v for v in self.force))


@dataclass(frozen=True)
class CompressorCycle:
    """The ideal indicator diagram of a single-acting reciprocating compressor (:func:`compressor_cycle`).

    Attributes
    ----------
    slider_force : SliderForce
        The gas force on the piston [N], (p - ambient) times the piston area, at the
        table's crank angles (a uniform grid with the four events added).
    suction, discharge, clearance, n, ambient, area : float
        The inputs: pressures [Pa, absolute], clearance volume over swept volume,
        polytropic index, piston area [m^2].
    xi, offset : float
        The mechanism (r/L, e/L) whose kinematics give the volume.
    outer_deg, suction_deg, inner_deg, discharge_deg : float
        Crank angles [deg, in [0, 360)] of the events: the outer dead centre (least
        volume; discharge ends, re-expansion begins), the end of re-expansion
        (p = suction: the suction valve opens), the inner dead centre (suction ends,
        compression begins) and the end of compression (p = discharge: the discharge
        valve opens).
    """

    slider_force: SliderForce
    suction: float
    discharge: float
    clearance: float
    n: float
    ambient: float
    area: float
    xi: float
    offset: float
    outer_deg: float
    suction_deg: float
    inner_deg: float
    discharge_deg: float

    def volume_ratio(self, theta) -> np.ndarray:
        """Cylinder volume over the swept volume at crank angles ``theta`` [rad]:
        clearance + (Z_outer - Z(theta)) / stroke."""
        return _volume_ratio(theta, self.clearance, self.xi, self.offset)

    def pressure(self, theta) -> np.ndarray:
        """The cycle's absolute pressure [Pa] at crank angles ``theta`` [rad] (exact, not the spline)."""
        events = (self.outer_deg, self.suction_deg, self.inner_deg, self.discharge_deg)
        return _cycle_pressure(theta, self.suction, self.discharge, self.clearance, self.n, self.xi,
                               self.offset, events)


def _volume_ratio(theta, c: float, xi: float, e: float) -> np.ndarray:
    z_outer = math.sqrt((1.0 + xi) ** 2 - e * e)
    return c + (z_outer - slider_position(theta, xi, e)) / stroke(xi, e)


def _cycle_pressure(theta, ps: float, pd: float, c: float, n: float, xi: float, e: float,
                    events_deg: tuple[float, float, float, float]) -> np.ndarray:
    """The indicator diagram's pressure: re-expansion, suction, compression, discharge by the
    phase after the outer dead centre."""
    th = np.asarray(theta, float)
    o = math.radians(events_deg[0])
    phase = np.mod(th - o, 2 * math.pi)
    ends = [np.mod(math.radians(a) - o, 2 * math.pi) for a in events_deg[1:]]
    v = _volume_ratio(th, c, xi, e)
    return np.where(phase < ends[0], pd * (c / v) ** n,
                    np.where(phase < ends[1], ps,
                             np.where(phase < ends[2], ps * ((1.0 + c) / v) ** n, pd)))


def compressor_cycle(suction: float, discharge: float, clearance: float, n: float, *, xi: float,
                     offset: float = 0.0, bore: float | None = None, area: float | None = None,
                     ambient: float = 101325.0, step_deg: float = 5.0) -> CompressorCycle:
    """The gas force of the ideal compressor cycle: the standard indicator diagram.

    The cylinder head is beyond the slider (the gas pushes the piston towards the
    crank); the volume is V = V_s (clearance + (Z_outer - Z(theta)) / stroke) with the
    mechanism's exact kinematics.  From the outer dead centre (least volume) the
    clearance gas re-expands on the polytrope p V^n = discharge (clearance V_s)^n
    until p = suction, the cylinder fills at the suction pressure to the inner dead
    centre, the gas is compressed on p V^n = suction ((1 + clearance) V_s)^n until
    p = discharge, and is delivered at the discharge pressure back to the outer dead
    centre.  Valve dynamics, pressure losses and heat transfer are not modelled.

    Parameters
    ----------
    suction, discharge : float
        Absolute pressures [Pa], 0 < suction < discharge.
    clearance : float
        Clearance volume over swept volume, > 0.
    n : float
        Polytropic index, >= 1 (1: isothermal, 1.4: adiabatic air).
    xi, offset : float
        The mechanism: r/L in (0, 1) and the pin offset e/L (:func:`rod_angle`).
    bore, area : float
        The piston: its bore [m] (area pi bore^2/4) or its area [m^2], one of them.
    ambient : float, default 101325
        The pressure on the piston's back [Pa]: the force is (p - ambient) area.
    step_deg : float, default 5
        Spacing of the table's uniform grid [deg], in (0, 30]; the four events are
        added to it, so the spline passes through every corner of the diagram.

    Returns
    -------
    CompressorCycle

    Raises
    ------
    ParameterError
        An input out of its range, named; a pressure ratio at which the re-expanding
        clearance gas fills the whole cylinder (discharge/suction >= ((1 + c)/c)^n:
        no delivery).
    """
    ps = check_finite("suction", suction)
    pd = check_finite("discharge", discharge)
    if ps <= 0:
        raise ParameterError("suction", suction, "> 0 (an absolute pressure in Pa)")
    if pd <= ps:
        raise ParameterError("discharge", discharge, f"> suction ({ps:g} Pa)")
    c = check_finite("clearance", clearance)
    if c <= 0:
        raise ParameterError("clearance", clearance, "> 0 (clearance volume over swept volume)")
    n_ = check_finite("n", n)
    if n_ < 1:
        raise ParameterError("n", n, ">= 1 (1 isothermal, 1.4 adiabatic air)")
    x = check_finite("xi", xi)
    if not 0 < x < 1:
        raise ParameterError("xi", xi, "(0, 1)")
    e = check_offset(offset, x)
    if (bore is None) == (area is None):
        raise ParameterError("bore", bore, "either bore [m] or area [m^2] (one of them)")
    size = check_finite("bore" if area is None else "area", bore if area is None else area)
    if size <= 0:
        raise ParameterError("bore" if area is None else "area", size, "> 0")
    a = math.pi * size**2 / 4 if area is None else size
    amb = check_finite("ambient", ambient)
    step = check_finite("step_deg", step_deg)
    if not 0 < step <= 30:
        raise ParameterError("step_deg", step_deg, "(0, 30]")
    if pd / ps >= ((1 + c) / c) ** n_:
        raise ParameterError("discharge", discharge, f"< {ps * ((1 + c) / c) ** n_:.6g} Pa",
                             "at this pressure ratio the re-expanding clearance gas fills the cylinder: "
                             "no delivery")
    th_o, th_i = dead_centres(x, e)

    def at_volume(v: float, lo: float, hi: float) -> float:
        # the crank angle on the monotone stroke [lo, hi] where the volume ratio is v
        return brentq(lambda th: float(_volume_ratio(th, c, x, e)) - v, lo, hi,
                      xtol=1e-14, rtol=4 * np.finfo(float).eps)

    th_s = at_volume(c * (pd / ps) ** (1 / n_), th_o, th_i)
    th_d = at_volume((1 + c) * (ps / pd) ** (1 / n_), th_i, th_o + 2 * math.pi)
    events = [math.degrees(t) % 360.0 for t in (th_o, th_s, th_i, th_d)]
    grid = np.arange(0.0, 360.0 + step / 2, step)
    grid[-1] = 360.0
    ang = np.unique(np.concatenate([grid, events]))
    # drop grid points closer than 1e-6 deg to an event (a near-zero interval would be ill-conditioned)
    keep = [a for a in ang if a in events or min(abs(a - ev) for ev in events) > 1e-6]
    ang = np.array(sorted(set(keep) | {0.0, 360.0}))
    p = _cycle_pressure(np.radians(ang), ps, pd, c, n_, x, e, tuple(events))
    p[-1] = p[0]
    force = SliderForce(tuple(ang), tuple((p - amb) * a))
    return CompressorCycle(force, ps, pd, c, n_, amb, a, x, e, *events)


def _table(name: str, values: object) -> np.ndarray:
    """A table column as a 1-d float array, or ParameterError naming it."""
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, values, "a list of numbers") from None
    if arr.ndim != 1:
        raise ParameterError(name, f"an array of shape {arr.shape}", "a list of numbers")
    if not np.all(np.isfinite(arr)):
        k = int(np.argmax(~np.isfinite(arr)))
        raise ParameterError(name, f"{arr[k]} at entry {k}", "finite numbers")
    return arr
