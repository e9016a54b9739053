"""The ``steady_amplitude`` task: the steady state reached by time integration.

Integrates one forcing period at a time (the stroboscopic map) until the
stroboscopic points repeat, then reports the peak of the primary output.
Slower than collocation (the ``orbit`` task) by two or three orders of
magnitude, but it finds the attractor a physical machine would settle on,
period-doubled ones included.
"""

from __future__ import annotations

import math

import numpy as np

from cranksynth.core.model import check_system
from cranksynth.core.simulate import MAX_PERIODS, SimulationOptions, simulate
from cranksynth.errors import (
    ConvergenceError,
    ParameterError,
    check_finite,
    check_int,
    check_omega,
    check_positive,
)

__all__ = ["steady_amplitude", "validate_steady"]

#: Estimated time of one period of the single-mode rod [s], for the cost the cap on
#: max_periods names (an estimate of the order only; docs/sweeps.md, "Tasks", gives it).
PERIOD_COST = 0.01

#: Estimated CPU time of one period of the default rod, the exact rod with 3 modes [s],
#: for the same cost (more modes cost more; docs/sweeps.md, "Tasks").
DEFAULT_ROD_PERIOD_COST = 0.06


def steady_amplitude(design, omega: float, v0: float = 0.0, vdot0: float = 0.0,
                     rtol: float = 1e-6, max_periods: int = 2000, max_multiple: int = 3,
                     samples_per_period: int = 128, v_max: float = 1.0) -> dict[str, float]:
    """Steady-state amplitude by time integration (the ``"steady_amplitude"`` task).

    Integrates the model (the rod: eq. 4.21) with :func:`cranksynth.simulate` one forcing period
    T = 2 pi / Omega at a time (the coefficients are T-periodic, so each period
    restarts from t = 0 with the last state: the stroboscopic map), until the
    stroboscopic points repeat with period p in 1..``max_multiple``, then reports
    max |v| over the last p periods.  Extrema between output samples are located
    on the cubic Hermite interpolant of (v, v'), so the amplitude does not
    depend on the sampling to first order.

    Parameters
    ----------
    design : Design or configured system
        The rod, or any configured model (its primary output is reported).
    omega : float
        Forcing frequency (the rod's frequency ratio Omega), > 0.
    v0, vdot0 : float, default 0
        Initial state at t = 0 of a two-state model (the rod); other models
        start from rest.  Where several stable responses coexist (between
        the folds of a resonance) this selects the one reached.
    rtol : float, default 1e-6
        Required relative accuracy of the stroboscopic point, in (0, 1e-2]:
        the estimated distance to the periodic orbit (successive differences
        extrapolated by their contraction ratio), over the state's size.
    max_periods : int, default 2000
        Give up (ConvergenceError) after this many periods, 2..100000 (each
        period is one integration, so the cap bounds an item's time: see
        :data:`PERIOD_COST` and docs/sweeps.md, "Tasks"; an undamped rod never
        settles).
    max_multiple : int, default 3
        Largest period multiple p looked for (p = 2 past a period doubling,
        3 for the 1/3 subharmonic), >= 1.
    samples_per_period : int, default 128
        Output samples per period (>= 16).
    v_max : float, default 1.0
        A primary output |y| (the rod: |v| = |v_mid / L|) beyond this is
        reported as divergence (ConvergenceError); the single-mode rod model
        is meaningless long before.

    Returns
    -------
    dict
        ``amplitude`` (max |y| of the primary output, the rod's max |v|, over
        the last ``period_multiple`` periods),
        ``period_multiple`` (p), ``periods`` (periods integrated),
        ``residual`` (the estimated relative error at stop).

    Raises
    ------
    ParameterError
        For an invalid omega or option.
    ConvergenceError
        If no periodic state is reached within ``max_periods`` (e.g. no damping,
        a quasi-periodic or chaotic response) or the response diverges.

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth.analysis.sweep import steady_amplitude
    >>> r = steady_amplitude(cs.Design(S=0.5, xi=0.01, mu2=0.02), omega=0.5)
    >>> round(r["amplitude"], 6), r["period_multiple"]
    (0.002378, 1.0)
    """
    check_system(design, "design")
    p = validate_steady({"omega": omega, "v0": v0, "vdot0": vdot0, "rtol": rtol,
                          "max_periods": max_periods, "max_multiple": max_multiple,
                          "samples_per_period": samples_per_period, "v_max": v_max})
    omega, rtol, m = p["omega"], p["rtol"], p["max_multiple"]
    period = 2.0 * math.pi / omega
    opts = SimulationOptions(samples_per_period=p["samples_per_period"])
    n = design.model.n
    if n != 2 and (p["v0"] or p["vdot0"]):
        raise ParameterError("v0", p["v0"], f"0 for model {design.model.name!r} ({n} states start at rest)")
    x = np.array([p["v0"], p["vdot0"]]) if n == 2 else np.zeros(n)
    points = [x]
    traces: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    history: list[float] = []
    for k in range(1, p["max_periods"] + 1):
        tr = simulate(design, omega, t_end=period, x0=x, options=opts)
        if np.abs(tr.v).max() > p["v_max"]:
            raise ConvergenceError(f"the response diverged: |v| > v_max = {p['v_max']} at Omega="
                                   f"{omega} in period {k}", k, history)
        x = np.array(tr.x[-1], dtype=float)
        points.append(x)
        traces.append((tr.t + 0.0, tr.v, tr.vdot, tr.x))
        del traces[:-m]
        best = math.inf
        for mult in range(1, m + 1):
            if k < 3 * mult:
                break
            err = _strobe_error(points, mult, traces)
            best = min(best, err)
            if err <= rtol:
                # A transient rotating by ~2 pi / mult per period makes the
                # mult-th iterate converge first even when the orbit has period
                # 1: report the smallest period the converged points repeat with.
                mult = next(q for q in range(1, mult + 1)
                            if mult % q == 0 and _strobe_diff(points, q, traces) <= 10 * rtol)
                amp = max(_peak_abs(t, v, vd) for t, v, vd, _ in traces[-mult:])
                return {"amplitude": amp, "period_multiple": float(mult), "periods": float(k),
                        "residual": err}
        history.append(best)
    raise ConvergenceError(f"no periodic steady state (period multiple <= {m}) at Omega={omega} "
                           f"within {p['max_periods']} periods (rtol={rtol})",
                           p["max_periods"], history)


def _state_scale(traces: list, p: int) -> np.ndarray:
    # each state's size over the last p periods: the rod's deflection and
    # velocity differ by a factor Omega, so one norm for both would not do
    scale = np.max([np.abs(x).max(axis=0) for *_, x in traces[-p:]], axis=0)
    return np.maximum(scale, 1e-300)


def _strobe_diff(points: list[np.ndarray], p: int, traces: list, back: int = 0) -> float:
    """Relative max-norm difference of stroboscopic points p periods apart."""
    i = len(points) - 1 - back
    return float((np.abs(points[i] - points[i - p]) / _state_scale(traces, p)).max())


def _strobe_error(points: list[np.ndarray], p: int, traces: list) -> float:
    # Estimated relative distance of the last stroboscopic point from the
    # p-periodic orbit: the last difference of the p-th iterate map,
    # extrapolated geometrically by its contraction ratio (a plain difference
    # badly underestimates the error of a lightly damped rod, ratio ~ 1).
    a, b = _strobe_diff(points, p, traces), _strobe_diff(points, p, traces, back=p)
    if a == 0.0:
        return 0.0
    ratio = a / b if b > 0 else math.inf
    if ratio >= 0.999:
        return math.inf
    return a / (1.0 - ratio)


def _peak_abs(t: np.ndarray, v: np.ndarray, vdot: np.ndarray) -> float:
    """max |v| on the piecewise cubic Hermite interpolant of (t, v, vdot)."""
    h = np.diff(t)
    v0, v1, m0, m1 = v[:-1], v[1:], h * vdot[:-1], h * vdot[1:]
    a = 2 * v0 + m0 - 2 * v1 + m1
    b = -3 * v0 - 2 * m0 + 3 * v1 - m1
    c = m0
    best = float(np.abs(v).max())
    # roots of p'(s) = 3a s^2 + 2b s + c in (0, 1)
    A, B, C = 3 * a, 2 * b, c
    with np.errstate(invalid="ignore", divide="ignore"):
        disc = np.sqrt(np.maximum(B * B - 4 * A * C, 0.0))
        q = -0.5 * (B + np.copysign(disc, B))
        roots = [q / A, C / q]
        lin = np.abs(A) < 1e-14 * (np.abs(B) + np.abs(C) + 1e-300)
        roots.append(np.where(lin, -C / B, np.nan))
        for s in roots:
            ok = np.isfinite(s) & (s > 0) & (s < 1)
            if ok.any():
                ss = s[ok]
                val = ((a[ok] * ss + b[ok]) * ss + c[ok]) * ss + v0[ok]
                best = max(best, float(np.abs(val).max()))
    return best


def validate_steady(p: dict) -> dict:
    """Check (and normalize) the parameters of :func:`steady_amplitude`."""
    p = dict(p)
    p["omega"] = check_omega(p["omega"])
    p["v0"] = check_finite("v0", p["v0"])
    p["vdot0"] = check_finite("vdot0", p["vdot0"])
    p["rtol"] = check_positive("rtol", p["rtol"])
    if p["rtol"] > 1e-2:
        raise ParameterError("rtol", p["rtol"], "(0, 1e-2]")
    try:
        p["max_periods"] = check_int("max_periods", p["max_periods"], 2, MAX_PERIODS)
    except ParameterError as exc:
        # an undamped rod never settles: the cap is what a run may cost, not a guess at convergence
        raise ParameterError("max_periods", p["max_periods"], exc.allowed,
                             f"each period is one integration, about {PERIOD_COST * 1e3:.0f} ms for the "
                             f"single-mode rod and {DEFAULT_ROD_PERIOD_COST * 1e3:.0f} ms for the default "
                             f"rod (the exact rod, 3 modes; more for more modes): {MAX_PERIODS} periods take "
                             f"about {MAX_PERIODS * PERIOD_COST / 60:.0f} and "
                             f"{MAX_PERIODS * DEFAULT_ROD_PERIOD_COST / 60:.0f} min per item") from None
    for name, lo in (("max_multiple", 1), ("samples_per_period", 16)):
        p[name] = check_int(name, p[name], lo)
    p["v_max"] = check_positive("v_max", p["v_max"])
    return p


