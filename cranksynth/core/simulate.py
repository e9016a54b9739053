"""Time integration of a forced model (CasADi CVODES, tight tolerances)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import cache, lru_cache

import casadi as ca
import numpy as np

from cranksynth._util.fields import strict_fields
from cranksynth.core.model import Model, check_system, contract
from cranksynth.errors import (
    ConvergenceError,
    ParameterError,
    check_finite,
    check_int,
    check_omega,
    check_positive,
)

#: Most forcing periods one simulation may span (about 100 CVODES steps each).
MAX_PERIODS = 100_000

#: Most output samples one simulation may return (per state).
MAX_SAMPLES = 4_000_000


@strict_fields
@dataclass(frozen=True)
class SimulationOptions:
    """How :func:`simulate` integrates.

    Parameters
    ----------
    rtol, atol : float
        CVODES relative and absolute tolerances, in (0, 1e-2].
    samples_per_period : int
        Output samples per forcing period 2 pi/Omega, 4 .. 4096.
    max_steps : int
        CVODES step limit between outputs, 1 .. 10^7.
    """

    rtol: float = 1e-11
    atol: float = 1e-13
    samples_per_period: int = 64
    max_steps: int = 100000

    def __post_init__(self) -> None:
        for name in ("rtol", "atol"):
            val = check_positive(name, getattr(self, name))
            if val > 1e-2:
                raise ParameterError(name, val, "(0, 1e-2]")
        object.__setattr__(self, "samples_per_period",
                           check_int("samples_per_period", self.samples_per_period, 4, 4096))
        object.__setattr__(self, "max_steps", check_int("max_steps", self.max_steps, 1, 10**7))


@dataclass(frozen=True)
class Trajectory:
    """A time trace of a forced model.

    Attributes
    ----------
    t : ndarray
        Dimensionless times (the rod: omega_1t * t).
    x : (len(t), n) ndarray
        States at ``t``.
    v, vdot : ndarray
        The primary output (the rod: mid-span deflection v_mid / L) and its
        time derivative at ``t``.
    design : Design or Configured
    omega : float
    options : SimulationOptions
    """

    t: np.ndarray
    v: np.ndarray
    vdot: np.ndarray
    design: object
    omega: float
    options: SimulationOptions = field(repr=False)
    x: np.ndarray = field(default=None, repr=False)

    def last_periods(self, n: int = 1) -> Trajectory:
        """The samples of the last ``n`` forcing periods."""
        T = 2 * np.pi / self.omega
        keep = self.t >= self.t[-1] - n * T - 1e-12 * max(1.0, self.t[-1])
        return Trajectory(self.t[keep], self.v[keep], self.vdot[keep], self.design,
                          self.omega, self.options, None if self.x is None else self.x[keep])


def simulate(design, omega: float, t_end: float, v0: float = 0.0,
             vdot0: float = 0.0, t_start: float = 0.0,
             options: SimulationOptions | None = None, x0=None) -> Trajectory:
    """Integrate a forced model from ``t_start`` to ``t_end``.

    Parameters
    ----------
    design : Design or Configured
        The rod design or any configured model.
    omega : float
        Forcing frequency (the rod's frequency ratio Omega = omega / omega_1t), > 0.
    t_end : float
        Final dimensionless time (> t_start), at most :data:`MAX_PERIODS`
        forcing periods after it.
    v0, vdot0 : float
        Initial deflection and velocity of a two-state model (the rod).
    t_start : float
        Initial time (the forcing phase is Omega t, so this matters).
    options : SimulationOptions, optional
    x0 : sequence of float, optional
        Initial state (n values); replaces v0/vdot0.

    Returns
    -------
    Trajectory

    Raises
    ------
    ParameterError
        For invalid omega, times or initial state, or a request beyond the
        caps (the message says its cost).
    ConvergenceError
        When the primary output passes the model's ``output_bound`` (the
        rod: a deflection of one rod length): the response has diverged,
        also where CVODES gives up after that; or when CVODES fails before
        it (the message says between which samples, and how large the
        output had become).

    Examples
    --------
    >>> import cranksynth as cs
    >>> tr = cs.simulate(cs.Design(S=0.5, xi=0.01, mu2=0.02), omega=0.5, t_end=50.0)
    >>> bool(abs(tr.v).max() < 0.01)
    True
    """
    check_system(design, "design")
    model = design.model
    # the model's own domain bounds the speed (the rod's: rod.OMEGA_MAX)
    omega = model.check_value("omega", check_omega(omega))
    t_start = check_finite("t_start", t_start)
    t_end = check_finite("t_end", t_end)
    if t_end <= t_start:
        raise ParameterError("t_end", t_end, f"> t_start = {t_start}")
    opts = options or SimulationOptions()
    if not isinstance(opts, SimulationOptions):
        raise ParameterError("options", type(opts).__name__, "a SimulationOptions")
    if x0 is None:
        v0, vdot0 = check_finite("v0", v0), check_finite("vdot0", vdot0)
        if model.n != 2 and (v0 or vdot0):
            raise ParameterError("v0", v0, f"x0 with {model.n} values for model {model.name!r}")
        xs = np.array([v0, vdot0]) if model.n == 2 else np.zeros(model.n)
    else:
        try:
            xs = np.array(x0, dtype=float).ravel()
        except (TypeError, ValueError):
            raise ParameterError("x0", x0, f"{model.n} finite numbers") from None
        if xs.shape != (model.n,) or not np.all(np.isfinite(xs)):
            raise ParameterError("x0", x0, f"{model.n} finite numbers")
    period = 2 * np.pi / omega
    periods = (t_end - t_start) / period
    # ceil with a relative tolerance: 2 periods at Omega = 1.5 give a quotient of
    # 128.00000000000003 in floating point, which must mean 128 intervals.
    q = periods * opts.samples_per_period
    if periods > MAX_PERIODS or q > MAX_SAMPLES:
        most = min(MAX_PERIODS, MAX_SAMPLES / opts.samples_per_period)
        raise ParameterError("t_end", t_end, f"at most {most:.6g} forcing periods after t_start "
                             f"(t_end <= {t_start + most * period:.6g})",
                             f"{periods:.3g} periods would take about {periods * 1e-4:.3g} s of integration "
                             f"and {q * (model.n + 1) * 8 / 1e9:.3g} GB of samples; shorten t_end or lower "
                             f"samples_per_period")
    n = max(2, int(np.ceil(q - 1e-9 * max(1.0, q))) + 1)
    tgrid = np.linspace(t_start, t_end, n)
    p = np.asarray(design.vector(omega), float)
    out = np.empty((n, model.n))
    out[0] = xs
    F = grid_integrator(model, opts.rtol, opts.atol, opts.max_steps, tuple(tgrid - t_start))
    try:
        res = F(x0=np.concatenate([xs, [t_start]]), p=p)
    except RuntimeError as exc:
        raise _failure(model, opts, tgrid, xs, p, exc) from None
    xf = np.asarray(res["xf"])
    out[1:] = xf[:model.n, :].T
    if not np.all(np.isfinite(out)):
        raise ConvergenceError("integration produced non-finite values")
    v, vdot = output_and_rate(design, omega, tgrid, out)
    # a response beyond the model's bound (the rod: one rod length) has diverged:
    # CVODES can follow it to 1e66 without failing, and that is no trajectory
    bound = contract(model).output_bound
    over = np.flatnonzero(np.abs(v) > bound)
    if over.size:
        i = int(over[0])
        raise ConvergenceError(f"the response diverged: |output| = {abs(v[i]):.3g} passes the model's bound "
                               f"{bound:g} at t = {tgrid[i]:.6g} (max |output| {np.abs(v).max():.3g} by "
                               f"t = {t_end:g}); the model means nothing there")
    return Trajectory(tgrid, v, vdot, design, omega, opts, out)


def _failure(model: Model, opts: SimulationOptions, tgrid: np.ndarray, xs: np.ndarray, p: np.ndarray,
             exc: BaseException) -> ConvergenceError:
    """The error of a simulation CVODES gave up on: the grid integrated again one forcing
    period at a time, to say where it failed and whether the response had already passed
    the model's bound there (a diverging rod with several modes makes CVODES take too many
    steps before the end of the run, where the bound is checked)."""
    bound = contract(model).output_bound
    t_end = float(tgrid[-1])
    largest = 0.0
    x, i0 = xs, 0
    # the grid is uniform: each whole period shares one integrator, and each sample
    # interval another (the period that fails is stepped through sample by sample)
    for block in (opts.samples_per_period, 1):
        whole = tuple(tgrid[:block + 1] - tgrid[0])
        for i0 in range(i0, tgrid.size - 1, block):  # noqa: B020 (from where the periods failed)
            seg = tgrid[i0:i0 + block + 1]
            F = grid_integrator(model, opts.rtol, opts.atol, opts.max_steps,
                                whole if seg.size == block + 1 else tuple(seg - seg[0]))
            try:
                res = F(x0=np.concatenate([x, [seg[0]]]), p=p)
            except RuntimeError as err:
                if block == 1:
                    return ConvergenceError(
                        f"CVODES failed integrating to t={t_end:g}: it stopped between t = {seg[0]:.6g} "
                        f"and {seg[-1]:.6g} ({first_line(err)}); |output| reached {largest:.3g} by "
                        f"then, within the model's bound {bound:g}")
                break                      # this period again, one sample at a time
            xb = np.asarray(res["xf"])[:model.n].T
            v = xb @ model.output
            over = np.flatnonzero(~np.isfinite(v) | (np.abs(v) > bound))
            if over.size:
                i = int(over[0])
                return ConvergenceError(
                    f"the response diverged: |output| = {abs(v[i]):.3g} passes the model's bound "
                    f"{bound:g} at t = {seg[i + 1]:.6g} (CVODES gave up before t = {t_end:g}); the "
                    f"model means nothing there")
            largest = max(largest, float(np.abs(v).max()))
            x = xb[-1]
        else:
            break                          # every period integrated: not reproduced in blocks
    return ConvergenceError(f"CVODES failed integrating to t={t_end:g}: {first_line(exc)}")


def first_line(exc: BaseException) -> str:
    """The line of a CasADi/CVODES error that says what failed (its last one), without the
    source file and line of the CasADi interface that raised it."""
    text = str(exc).strip().splitlines()
    return re.sub(r"^\S*\.(?:cpp|hpp|c|h):\d+:\s*", "", text[-1]) if text else type(exc).__name__


def output_and_rate(design, omega: float, t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The primary output y = output @ x and its rate at states x (len(t), n)."""
    model = design.model
    v = x @ model.output
    rate = contract(model).output_rate
    if rate is not None:
        return v, x @ rate
    f = rhs_function(model)
    xd = np.asarray(f(t[None, :], x.T, np.asarray(design.vector(omega), float)[:, None])).T
    return v, xd @ model.output


@cache
def rhs_function(model: Model) -> ca.Function:
    """Cached CasADi Function ``f(t, x, p) -> x'`` of a model."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", model.n), ca.SX.sym("p", model.np)
    return ca.Function("rhs", [t, x, p], [model.expression(t, x, p)], ["t", "x", "p"], ["xdot"])


def state_at_nodes(design, omega: float, x_start: np.ndarray, t_start: float,
                   nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """States and rates at ``t_start + nodes`` (nodes >= 0, within a period),
    integrated from ``x_start`` at ``t_start``."""
    model = design.model
    grid = np.unique(np.asarray(nodes, float))
    rel = tuple(np.concatenate([[0.0], grid[grid > 0.0]]))
    F = grid_integrator(model, 1e-10, 1e-12, 100000, rel)
    try:
        res = F(x0=np.concatenate([x_start, [t_start]]), p=np.asarray(design.vector(omega), float))
    except RuntimeError as exc:
        raise ConvergenceError(f"CVODES failed on the start period: {first_line(exc)}") from None
    xs = np.vstack([x_start, np.asarray(res["xf"])[:model.n].T])
    states = xs[np.searchsorted(np.asarray(rel), nodes)]
    f = rhs_function(model)
    rates = np.asarray(f(np.asarray(nodes)[None, :] + t_start, states.T,
                         np.asarray(design.vector(omega), float)[:, None])).T
    return states, rates


@lru_cache(maxsize=64)
def grid_integrator(model: Model, rtol: float, atol: float, max_steps: int,
                    grid: tuple[float, ...]) -> ca.Function:
    """CVODES integrator of a model over a relative output grid (cached).

    Time enters the ODE explicitly; it is carried as an extra state with
    tdot = 1 so that the output grid can be relative to t_start while the
    forcing phase stays Omega * t.  Cached per grid: repeated simulations of
    the same length (sweeps, tests) reuse the integrator.
    """
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", model.n), ca.SX.sym("p", model.np)
    tau = ca.SX.sym("tau")
    f = ca.substitute(model.expression(t, x, p), t, tau)
    dae = {"x": ca.vertcat(x, tau), "p": p, "ode": ca.vertcat(f, 1)}
    # CVODES prints its own failures to stderr; the ConvergenceError says it instead
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": max_steps, "disable_internal_warnings": True,
            "show_eval_warnings": False}
    return ca.integrator("sim", "cvodes", dae, 0.0, list(grid[1:]), opts)

