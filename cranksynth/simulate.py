"""Time integration of the rod ODE (CasADi CVODES, tight tolerances)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from .errors import ConvergenceError, ParameterError, check_finite, check_omega, check_positive
from .model import rhs_expression, symbols
from .params import Design


@dataclass(frozen=True)
class SimulationOptions:
    """How :func:`simulate` integrates.

    Parameters
    ----------
    rtol, atol : float
        CVODES relative and absolute tolerances, in (0, 1e-2].
    samples_per_period : int
        Output samples per forcing period 2 pi/Omega (>= 4).
    max_steps : int
        CVODES step limit between outputs.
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
        if int(self.samples_per_period) < 4:
            raise ParameterError("samples_per_period", self.samples_per_period, ">= 4")
        if int(self.max_steps) < 1:
            raise ParameterError("max_steps", self.max_steps, ">= 1")


@dataclass(frozen=True)
class Trajectory:
    """A time trace of the rod's mid-span deflection.

    Attributes
    ----------
    t : ndarray
        Dimensionless times omega_1t * t.
    v, vdot : ndarray
        Deflection v_mid / L and its time derivative at ``t``.
    design : Design
    omega : float
    options : SimulationOptions
    """

    t: np.ndarray
    v: np.ndarray
    vdot: np.ndarray
    design: Design
    omega: float
    options: SimulationOptions = field(repr=False)

    def last_periods(self, n: int = 1) -> Trajectory:
        """The samples of the last ``n`` forcing periods."""
        T = 2 * np.pi / self.omega
        keep = self.t >= self.t[-1] - n * T - 1e-12 * max(1.0, self.t[-1])
        return Trajectory(self.t[keep], self.v[keep], self.vdot[keep], self.design,
                          self.omega, self.options)


def simulate(design: Design, omega: float, t_end: float, v0: float = 0.0,
             vdot0: float = 0.0, t_start: float = 0.0,
             options: SimulationOptions | None = None) -> Trajectory:
    """Integrate eq. (4.21) from ``t_start`` to ``t_end``.

    Parameters
    ----------
    design : Design
    omega : float
        Frequency ratio Omega = omega / omega_1t, > 0.
    t_end : float
        Final dimensionless time (> t_start).
    v0, vdot0 : float
        Initial deflection and velocity at ``t_start``.
    t_start : float
        Initial time (the forcing phase is Omega t, so this matters).
    options : SimulationOptions, optional

    Returns
    -------
    Trajectory

    Raises
    ------
    ParameterError
        For invalid omega or times.
    ConvergenceError
        When CVODES fails (e.g. the deflection blows up).

    Examples
    --------
    >>> import cranksynth as cs
    >>> tr = cs.simulate(cs.Design(S=0.5, xi=0.01, mu2=0.02), omega=0.5, t_end=50.0)
    >>> bool(abs(tr.v).max() < 0.01)
    True
    """
    if not isinstance(design, Design):
        raise ParameterError("design", design, "a cranksynth.Design")
    omega = check_omega(omega)
    t_start = check_finite("t_start", t_start)
    t_end = check_finite("t_end", t_end)
    if t_end <= t_start:
        raise ParameterError("t_end", t_end, f"> t_start = {t_start}")
    v0 = check_finite("v0", v0)
    vdot0 = check_finite("vdot0", vdot0)
    opts = options or SimulationOptions()
    period = 2 * np.pi / omega
    # ceil with a relative tolerance: 2 periods at Omega = 1.5 give a quotient of
    # 128.00000000000003 in floating point, which must mean 128 intervals.
    q = (t_end - t_start) / period * opts.samples_per_period
    n = max(2, int(np.ceil(q - 1e-9 * max(1.0, q))) + 1)
    tgrid = np.linspace(t_start, t_end, n)
    p = design.vector(omega)
    x = np.array([v0, vdot0, t_start])
    out = np.empty((n, 2))
    out[0] = x[:2]
    F = _grid_integrator(design.variant, opts.rtol, opts.atol, opts.max_steps, tuple(tgrid - t_start))
    try:
        res = F(x0=x, p=p)
    except RuntimeError as exc:
        raise ConvergenceError(f"CVODES failed integrating to t={t_end}: {exc}") from None
    xf = np.asarray(res["xf"])
    out[1:] = xf[:2, :].T
    if not np.all(np.isfinite(out)):
        raise ConvergenceError("integration produced non-finite values")
    return Trajectory(tgrid, out[:, 0].copy(), out[:, 1].copy(), design, omega, opts)


@lru_cache(maxsize=64)
def _grid_integrator(variant: str, rtol: float, atol: float, max_steps: int,
                     grid: tuple[float, ...]) -> ca.Function:
    # Time enters the ODE explicitly; it is carried as a third state with
    # tdot = 1 so that the output grid can be relative to t_start while the
    # forcing phase stays Omega * t.  Cached per grid: repeated simulations of
    # the same length (sweeps, tests) reuse the compiled integrator.
    sym = symbols()
    tau = ca.SX.sym("tau")
    f = ca.substitute(rhs_expression(sym, variant), sym.t, tau)
    dae = {"x": ca.vertcat(sym.x, tau), "p": sym.p, "ode": ca.vertcat(f, 1)}
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": max_steps}
    return ca.integrator(f"rod_sim_{variant}", "cvodes", dae, 0.0, list(grid[1:]), opts)
