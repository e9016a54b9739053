"""Statistics of Monte Carlo samples: summaries, binomial confidence intervals, linear fits."""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

from cranksynth.errors import ParameterError

__all__ = ["PERCENTILES", "describe", "linear_fit", "wilson_interval"]

#: Percentiles reported by :func:`describe`.
PERCENTILES = (1, 5, 50, 95, 99)


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k / n.

    Parameters
    ----------
    k : int
        Successes (here: samples violating a limit), 0 <= k <= n.
    n : int
        Trials, >= 1.
    confidence : float, default 0.95
        Two-sided confidence level, in (0, 1).

    Returns
    -------
    (lo, hi) : float
        ``(p + z^2/2n -+ z sqrt(p (1 - p)/n + z^2/4n^2)) / (1 + z^2/n)`` with
        p = k/n and z the normal quantile of (1 + confidence)/2.  Unlike the
        normal approximation p -+ z sqrt(p(1-p)/n) it stays inside [0, 1] and
        keeps close to its nominal coverage for small k (k = 0 gives
        (0, z^2/(n + z^2)), about 3.8/n at 95 %).

    Examples
    --------
    >>> from cranksynth.analysis.sweep.stats import wilson_interval
    >>> [round(x, 4) for x in wilson_interval(10, 100)]
    [0.0552, 0.1744]
    """
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError("n", n, "an integer >= 1")
    if not isinstance(k, (int, np.integer)) or not 0 <= k <= n:
        raise ParameterError("k", k, f"an integer 0..{n}")
    if not 0.0 < confidence < 1.0:
        raise ParameterError("confidence", confidence, "(0, 1)")
    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p = k / n
    denom = 1.0 + z * z / n
    center = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denom
    # at k = 0 (k = n) the lower (upper) end is 0 (1) exactly; rounding must not say otherwise
    lo = 0.0 if k == 0 else max(0.0, center - half)
    hi = 1.0 if k == n else min(1.0, center + half)
    return lo, hi


def describe(x: np.ndarray) -> dict:
    """Count, mean, standard deviation, extremes and :data:`PERCENTILES` of the finite values."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"n": 0, "mean": math.nan, "std": math.nan, "min": math.nan, "max": math.nan,
                **{f"p{q}": math.nan for q in PERCENTILES}}
    pct = np.percentile(x, PERCENTILES)
    return {"n": int(x.size), "mean": float(x.mean()), "std": float(x.std(ddof=1)) if x.size > 1 else 0.0,
            "min": float(x.min()), "max": float(x.max()),
            **{f"p{q}": float(v) for q, v in zip(PERCENTILES, pct, strict=True)}}


def linear_fit(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Least squares y ~ c + X b over the rows where y is finite.

    Returns
    -------
    b : (k,) ndarray
        Slopes.
    c : float
        Intercept.
    r2 : float
        Coefficient of determination (1 - residual variance / variance of y).
    """
    X = np.asarray(X, float).reshape(len(y), -1)
    y = np.asarray(y, float)
    ok = np.isfinite(y)
    A = np.column_stack([np.ones(ok.sum()), X[ok]])
    coef, *_ = np.linalg.lstsq(A, y[ok], rcond=None)
    res = y[ok] - A @ coef
    var = float(np.var(y[ok]))
    r2 = 1.0 - float(np.var(res)) / var if var > 0 else 1.0
    return coef[1:], float(coef[0]), r2
