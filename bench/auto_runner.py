"""The AUTO peer: XPPAUT's AUTO (PyPI ``xpplab``) on the rod model, eq. (4.21).

How the figures are taken (bench/README.md, "How the AUTO figures are taken"):

* the forcing is made autonomous with the oscillator
  ``x' = x + Omega y - x (x^2 + y^2)``, ``y' = -Omega x + y - y (x^2 + y^2)``,
  whose limit cycle is ``x = sin(Omega t)``, ``y = cos(Omega t)``; eq. (4.21) is
  written in ``x, y`` with the exact kinematics ``phi = -asin(xi sin Omega t)``
  and ``phi'``, ``phi''`` in closed form (:func:`ode_text`);
* XPPAUT integrates (CVODE, tol 1e-10) to the periodic steady state at
  ``Omega = omega_range[0]`` and then exactly one period, which is the run
  AUTO's periodic start reads;
* AUTO continues that orbit in ``Omega`` up to ``PARMAX = omega_range[1]`` with the
  settings of :data:`SETTINGS`; only the continuation call
  (``model.auto.start("periodic", "om")``) is timed, median over ``repeats``.

Everything not named in :data:`SETTINGS` keeps XPPAUT's default (EPSL = EPSU =
EPSS = 1e-4, ITMX 8, ITNW 7, NWTN 3, IAD 3, NPR 50, NORMMAX 1000), except NMAX,
raised from XPPAUT's 200 to :data:`NMAX` so that the branch always ends at PARMAX
(the fine setting needs about 1500 steps).

Example
-------
>>> import cranksynth as cs
>>> from bench.auto_runner import run_auto
>>> r = run_auto(cs.case(5), settings="default")          # doctest: +SKIP
>>> r.special_points                                       # doctest: +SKIP
[('LP', 0.93855...), ('LP', 0.90693...), ('PD', 1.82975...), ('PD', 2.22666...)]
"""

from __future__ import annotations

import math
import statistics
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["SETTINGS", "NMAX", "SPECIAL_KINDS", "ODE_SOURCES", "AutoSpecialPoint", "AutoResult",
           "ode_text", "model_ode", "run_auto", "xpplab_version"]

#: The two AUTO settings, "default" and "fine" (PARMAX comes from omega_range).
SETTINGS: dict[str, dict[str, float]] = {
    "default": {"ntst": 40, "ncol": 4, "ds": 0.01, "dsmin": 1e-6, "dsmax": 0.02},
    "fine": {"ntst": 60, "ncol": 4, "ds": 0.001, "dsmin": 1e-6, "dsmax": 0.002},
}

#: Step limit; XPPAUT's default of 200 would stop the fine setting near Omega = 0.7.
NMAX = 20000

#: AUTO labels that are bifurcations (EP = end point and MX = failure are not).
SPECIAL_KINDS = ("LP", "PD", "BP", "TR", "HB")

#: Start-orbit integration: output points over the one period AUTO reads.
_ORBIT_SAMPLES = 400


def xpplab_version() -> str:
    try:
        import xpplab

        return str(xpplab.__version__)
    except Exception:  # pragma: no cover - reported, not needed
        return "unavailable"


def _f(x: float) -> str:
    """A float as XPPAUT reads it: full precision, never numpy's repr."""
    return repr(float(x))


def ode_text(design, omega0: float = 0.3) -> str:
    """The XPPAUT .ode file of eq. (4.21) with autonomous forcing.

    State ``(v, w = v', x, y)``; on the oscillator's limit cycle ``x = sin(Omega t)``,
    ``y = cos(Omega t)``, so with ``c = cos(phi) = sqrt(1 - xi^2 x^2)``:

    * ``T = tan(phi) = -xi x / c``,
    * ``phi' = -xi Omega y / c``,
    * ``phi'' = xi Omega^2 x (1 - xi^2) / c^3``,
    * ``sin(Omega t - phi) = x (c + xi y)``, ``cos(Omega t - phi) = y c - xi x^2``,
    * ``cos(Omega t) / cos(phi) = y / c``.

    Parameters
    ----------
    design : cranksynth.Design (or any object with S, xi, mu2, mu3, mu4, variant)
        ``variant`` "printed" (default) or "consistent" (docs/model.md section 4).
    omega0 : float
        Initial value of the parameter ``om`` (Omega).
    """
    variant = getattr(design, "variant", "printed")
    if variant == "printed":
        terms = ("bear = 2*mu3*pi^2*(om - 2*phid)*tt",
                 "q4 = 2*pi*phid*tt*v*w + 0.5*pi^2*phidd*tt*v^3 + (pi^2*phid*tt + mu4*pi^4)*v^2*w")
    elif variant == "consistent":
        terms = ("bear = (2*mu3/pi^2)*(om - phid)*tt",
                 "q4 = 2*pi*phid*v*w + pi^2*phidd*tt*v^3 + (pi^2*phid*tt + 0.5*mu4*pi^4)*v^2*w")
    else:
        raise ValueError(f"variant must be 'printed' or 'consistent', got {variant!r}")
    lines = [
        f"# cranksynth rod, eq. (4.21) {variant}, forcing made autonomous by (x, y)",
        f"par xi={_f(design.xi)}, s={_f(design.S)}, mu2={_f(design.mu2)}",
        f"par mu3={_f(design.mu3)}, mu4={_f(design.mu4)}, om={_f(omega0)}",
        "cphi = sqrt(1 - xi^2*x^2)",
        "tt = -xi*x/cphi",
        "phid = -xi*om*y/cphi",
        "phidd = xi*om^2*x*(1 - xi^2)/cphi^3",
        "sinr = x*(cphi + xi*y)",
        "cosr = y*cphi - xi*x^2",
        "mm = 1 + pi*tt*v + 0.5*s*pi^4*v^2",
        "q1 = 2*mu2*w + (2/pi)*(phidd - 2*xi*om^2*sinr)",
        "q2 = v*(1 + pi^2*(s + 1/3)*phidd*tt + (pi^2/3 + pi^2*s - 5/4)*phid^2"
        " + (0.5 + s)*pi^2*xi*om^2*y/cphi)",
        terms[0],
        "q3 = v*(bear + 2*mu4*pi^2*(phid - om)*tt) + v^2*(pi*phidd + 2*pi*xi*om^2*tt*cosr)"
        " + 0.5*pi^4*s*v*w^2",
        terms[1],
        "v' = w",
        "w' = -(q1 + q2 + q3 + q4)/mm",
        "x' = x + om*y - x*(x^2 + y^2)",
        "y' = -om*x + y - y*(x^2 + y^2)",
        "init v=0, w=0, x=0, y=1",
        "@ meth=cvode, tol=1e-10, atol=1e-10, dt=0.05, total=100, maxstor=100000, bound=1e6",
        "done",
    ]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class AutoSpecialPoint:
    """One labelled bifurcation point as AUTO reports it.

    ``u0`` is AUTO's solution at the start of its period, ``(v, w, x, y)`` (N modes:
    ``(q_1..q_N, q_1'..q_N', x, y)``); the forcing phase there is
    ``atan2(x, y) = Omega t mod 2 pi``.
    """

    kind: str
    omega: float
    amplitude: float
    label: int
    index: int
    stable: bool
    period: float
    multipliers: np.ndarray = field(repr=False)
    u0: tuple[float, ...] = field(repr=False)


@dataclass(frozen=True)
class AutoResult:
    """One AUTO frequency-response curve and how long it took.

    Attributes
    ----------
    wall_time_s : float
        Median over the repeats of the wall time [s] of the continuation call
        ``model.auto.start("periodic", "om")`` (AUTO itself plus xpplab reading
        the points back into Python; ``read_time_s`` is the latter alone).
    special_points : list of (kind, omega)
        Every LP/PD/BP/TR AUTO labelled, in branch order.
    special : list of AutoSpecialPoint
        The same with amplitude, stability, multipliers and the state.
    omega, amplitude, stable, period : ndarray
        The branch: Omega, max |v| over the period (N modes: max |q_1|, the mid-span
        deflection for N <= 2), AUTO's stability flag, period.
    labels : list of (label, type, omega)
        Every labelled point, EP and regular saves included (raw AUTO output).
    stop : str
        Why the branch ended ("PARMAX", "NMAX" or what AUTO reported).
    """

    design: dict
    settings_name: str
    settings: dict
    omega_range: tuple[float, float]
    wall_time_s: float
    wall_times_s: tuple[float, ...]
    read_time_s: float
    special_points: list[tuple[str, float]]
    special: list[AutoSpecialPoint]
    omega: np.ndarray = field(repr=False)
    amplitude: np.ndarray = field(repr=False)
    stable: np.ndarray = field(repr=False)
    period: np.ndarray = field(repr=False)
    state0: np.ndarray = field(repr=False)
    labels: list[tuple[int, str, float]] = field(repr=False)
    stop: str = ""
    n_points: int = 0
    repeats_agree: bool = True
    start_residual: float = float("nan")
    start_amplitude: float = float("nan")
    settle_time: float = float("nan")
    xpplab_version: str = ""
    log_tail: str = field(default="", repr=False)
    variables: tuple[str, ...] = ()
    ode_source: str = "hand"
    ode_lines: int = 0

    def as_dict(self) -> dict:
        """JSON-friendly summary (no branch arrays)."""
        return {
            "design": self.design, "settings_name": self.settings_name,
            "settings": self.settings, "omega_range": list(self.omega_range),
            "wall_time_s": self.wall_time_s, "wall_times_s": list(self.wall_times_s),
            "read_time_s": self.read_time_s,
            "special_points": [[k, w] for k, w in self.special_points],
            "special": [{"kind": p.kind, "omega": p.omega, "amplitude": p.amplitude,
                         "label": p.label, "stable": p.stable, "period": p.period,
                         "multipliers": [[float(m.real), float(m.imag)] for m in p.multipliers]}
                        for p in self.special],
            "labels": [list(x) for x in self.labels], "stop": self.stop,
            "n_points": self.n_points, "repeats_agree": self.repeats_agree,
            "start_residual": self.start_residual, "start_amplitude": self.start_amplitude,
            "xpplab_version": self.xpplab_version, "variables": list(self.variables),
            "ode_source": self.ode_source, "ode_lines": self.ode_lines,
        }


def _design_dict(design) -> dict:
    return {k: float(getattr(design, k)) for k in ("xi", "S", "mu2", "mu3", "mu4")} | {
        "variant": getattr(design, "variant", "printed"), "modes": int(getattr(design, "modes", 1))}


#: Where the .ode file comes from: "hand" (:func:`ode_text`, eq. 4.21 printed or
#: consistent), "generated" (bench/xpp_ode.py, from the model's CasADi expression),
#: "auto" (hand when it applies, generated otherwise: the N-mode rod).
ODE_SOURCES = ("auto", "hand", "generated")


def model_ode(design, omega0: float, source: str = "auto") -> tuple[str, str]:
    """(.ode text, source used) for ``design``, see :data:`ODE_SOURCES`."""
    if source not in ODE_SOURCES:
        raise ValueError(f"source must be one of {ODE_SOURCES}, got {source!r}")
    hand_ok = getattr(design, "modes", 1) == 1 and getattr(design, "variant", "printed") in (
        "printed", "consistent")
    if source == "hand" or (source == "auto" and hand_ok):
        if not hand_ok:
            raise ValueError("the hand-written file is eq. (4.21), printed or consistent, one mode")
        return ode_text(design, omega0), "hand"
    try:
        from bench.xpp_ode import design_ode
    except ImportError:  # run as a script from bench/
        from xpp_ode import design_ode
    return design_ode(design, omega0).text, "generated"


def _settle_periods(design, omega0: float) -> int:
    """Forcing periods to integrate so the transient has decayed by ~e^-25.

    The linear decay rate is mu2; friction only adds to it. Capped, since AUTO's
    Newton corrector only needs a start near the orbit.
    """
    period = 2 * math.pi / omega0
    rate = max(float(design.mu2), 1e-3)
    return int(min(400, max(30, math.ceil(25.0 / (rate * period)))))


def run_auto(design, omega_range: tuple[float, float] = (0.3, 3.0), settings="default", *,
             repeats: int = 1, nmax: int = NMAX, ode: str = "auto", **overrides) -> AutoResult:
    """Continue the periodic response of ``design`` in Omega with XPPAUT's AUTO.

    Parameters
    ----------
    design : cranksynth.Design
        Parameters (xi, S, mu2, mu3, mu4) and model variant.
    omega_range : (float, float)
        Start Omega (the steady state is integrated there) and PARMAX.
    settings : {"default", "fine"} or dict
        A named entry of :data:`SETTINGS` or a dict of AUTO settings
        (``ntst, ncol, ds, dsmin, dsmax, ...``, see ``xpplab.auto.SETTINGS``).
    repeats : int
        Continuations to time (each from the same start orbit); the median is
        reported and every repeat must label the same points.
    nmax : int
        AUTO's step limit.
    ode : {"auto", "hand", "generated"}
        The .ode file: the hand-written eq. (4.21) (:func:`ode_text`), the one
        generated from the model's CasADi expression (bench/xpp_ode.py), or
        "auto": hand-written for the single-mode printed/consistent rod,
        generated otherwise (the N-mode Galerkin rod).
    **overrides
        Further AUTO settings on top of ``settings`` (e.g. ``epss=1e-7``).

    Returns
    -------
    AutoResult

    Raises
    ------
    RuntimeError
        If AUTO computes no points (xpplab's EngineError is chained).
    """
    import xpplab as xs

    if isinstance(settings, str):
        name = settings
        try:
            aset = dict(SETTINGS[settings])
        except KeyError:
            raise ValueError(f"settings must be one of {list(SETTINGS)} or a dict, "
                             f"got {settings!r}") from None
    else:
        name, aset = "custom", dict(settings)
    aset.update(overrides)
    lo, hi = float(omega_range[0]), float(omega_range[1])
    aset.update(parmin=0.0, parmax=hi, nmax=int(nmax))
    repeats = max(1, int(repeats))
    period = 2 * math.pi / lo

    with tempfile.TemporaryDirectory(prefix="cranksynth-auto-") as tmp:
        path = Path(tmp) / "rod.ode"
        text, source = model_ode(design, lo, ode)
        path.write_text(text)
        m = xs.load(path)
        variables = tuple(m.variables)
        rod_vars = variables[:-2]                  # the oscillator (x, y) is last
        out_var = rod_vars[0]                      # v, or q_1 (the mid-span for N <= 2)
        try:
            # Steady state at Omega = lo from rest, on the forcing's limit cycle.
            n_settle = _settle_periods(design, lo)
            m.set(om=lo, **{k: 0.0 for k in rod_vars}, x=0.0, y=1.0)
            sol = m.run(total=n_settle * period, dt=period / 50)
            start = {k: float(sol[k][-1]) for k in m.variables}
            times, diagrams = [], []
            for _ in range(repeats):
                m.auto.reset()
                m.set(om=lo, **start)
                # Exactly one period: XPPAUT's periodic start reads the orbit
                # and its period from the last run.
                orbit = m.run(total=period, dt=period / _ORBIT_SAMPLES)
                m.auto.set(**aset)
                t0 = time.perf_counter()
                d = m.auto.start("periodic", "om")
                times.append(time.perf_counter() - t0)
                diagrams.append(d)
            t0 = time.perf_counter()
            _ = m.auto.diagram
            read_time = time.perf_counter() - t0
            used = m.auto.settings
            log = m.log
        except Exception as err:
            raise RuntimeError(f"AUTO failed for {_design_dict(design)} ({name}): {err}") from err
        finally:
            m.close()

    d = diagrams[-1]
    if not len(d):
        raise RuntimeError(f"AUTO computed no points for {_design_dict(design)} ({name})")

    def sig(dd):
        return [(p.type, round(p.value, 12)) for p in dd.special()]

    agree = all(sig(x) == sig(d) for x in diagrams)
    pts = d.points
    omega = np.array([p.value for p in pts])
    amp = np.array([max(abs(p.umax[out_var]), abs(p.umin[out_var])) for p in pts])
    stable = np.array([bool(p.stable) for p in pts])
    per = np.array([p.period for p in pts])
    state0 = np.array([[p.u0[k] for k in variables] for p in pts])
    special = []
    for i, p in enumerate(pts):
        if p.label and p.type in SPECIAL_KINDS:
            special.append(AutoSpecialPoint(
                kind=p.type, omega=float(p.value), amplitude=float(amp[i]), label=int(p.label),
                index=i, stable=bool(p.stable), period=float(p.period),
                multipliers=np.asarray(p.multipliers, complex),
                u0=tuple(float(p.u0[k]) for k in variables)))
    labels = [(int(p.label), p.type, float(p.value)) for p in pts if p.label]
    last = pts[-1]
    if last.value >= hi:
        stop = "PARMAX"
    elif len(pts) >= nmax:
        stop = "NMAX"
    else:
        stop = f"{last.type or 'stopped'} at Omega={last.value:.6g}"
    resid = max(abs(orbit[k][-1] - orbit[k][0]) for k in rod_vars)
    return AutoResult(
        design=_design_dict(design), settings_name=name,
        settings={k: float(x) for k, x in used.items()}, omega_range=(lo, hi),
        wall_time_s=float(statistics.median(times)), wall_times_s=tuple(times),
        read_time_s=read_time,
        special_points=[(p.kind, p.omega) for p in special], special=special,
        omega=omega, amplitude=amp, stable=stable, period=per, state0=state0,
        labels=labels, stop=stop, n_points=len(pts), repeats_agree=agree,
        start_residual=float(resid),
        start_amplitude=float(np.abs(orbit[out_var]).max()), settle_time=n_settle * period,
        xpplab_version=xpplab_version(), log_tail="\n".join(log.strip().splitlines()[-12:]),
        variables=variables, ode_source=source, ode_lines=text.count("\n"))
