"""Steady states by simulation from rest with scipy, for the cold-start tests (not a test module).

The state a rod settles to from the straight start at rest is what a cold
``periodic_orbit`` must find where that state is a stable period-1 orbit.
:func:`settle` integrates one forcing period at a time with ``solve_ivp``
until the period map stops moving the state (an estimate of the remaining
distance to the fixed point from the observed contraction, so a slowly
decaying transient is not mistaken for convergence), and gives up when the
output passes a bound (divergence) or the period limit is reached (no
period-1 state: a period-2 or chaotic response, or one too slow to settle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar


@dataclass(frozen=True)
class Settled:
    """A period-1 steady state: the state at t = periods * T, the periods
    integrated, and max |output| over one period (refined on the dense output)."""

    x: np.ndarray
    periods: int
    amplitude: float


def settle(fun, jac, x0: np.ndarray, omega: float, output: np.ndarray, *, method: str = "Radau",
           rtol: float = 1e-11, atol: float = 1e-13, tol: float = 1e-10, max_periods: int = 3000,
           bound: float = 1.0) -> Settled | None:
    """Simulate ``x' = fun(t, x)`` from ``x0`` at t = 0 to its period-1 steady state.

    Parameters
    ----------
    fun, jac : callables (t, x) -> (n,) and (n, n); jac may be None
    x0 : (n,) start (the straight rod at rest: zeros)
    omega : forcing frequency; the period is 2 pi / omega
    output : (n,) weights of the output (the mid-span deflection)
    tol : the estimated distance to the fixed point, relative to max |x|, at
        which the state counts as settled
    bound : a larger |output| means the simulation diverged

    Returns
    -------
    Settled, or None when the simulation diverges, fails or does not settle.
    """
    T = 2.0 * math.pi / omega
    x = np.asarray(x0, float)
    kw = {"jac": jac} if (jac is not None and method in ("Radau", "BDF", "LSODA")) else {}
    prev = math.inf
    for k in range(max_periods):
        sol = solve_ivp(fun, (k * T, (k + 1) * T), x, method=method, rtol=rtol, atol=atol, **kw)
        if sol.status != 0 or not np.all(np.isfinite(sol.y)) or np.max(np.abs(output @ sol.y)) > bound:
            return None
        xn = sol.y[:, -1]
        step = float(np.max(np.abs(xn - x)))
        x = xn
        rho = step / prev if prev > 0 else 0.0
        prev = step
        # remaining distance of a geometric approach: step rho / (1 - rho)
        if k >= 3 and rho < 0.999 and step * rho / (1.0 - rho) <= tol * max(np.max(np.abs(x)), 1e-12):
            return Settled(x, k + 1, _amplitude(fun, kw, x, (k + 1) * T, T, output, method, rtol, atol))
    return None


def _amplitude(fun, kw, x, t0, T, output, method, rtol, atol) -> float:
    """max |output| over [t0, t0 + T]: 2000 samples of the dense output, then Brent."""
    sol = solve_ivp(fun, (t0, t0 + T), x, method=method, rtol=rtol, atol=atol, dense_output=True, **kw)
    ts = np.linspace(t0, t0 + T, 2001)
    y = np.abs(output @ sol.sol(ts))
    i = int(np.argmax(y))
    lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, ts.size - 1)]
    res = minimize_scalar(lambda t: -abs(float(output @ sol.sol(t))), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-12 * T})
    return max(float(-res.fun), float(y[i]))
