"""The damped condensed Newton iteration at fixed parameters (:func:`solve_collocation`).

Every start of :func:`cranksynth.core.collocation.periodic_orbit` and the ramp and homotopy
between speeds and parameter values solve with it; the continuation's correctors are in
:mod:`cranksynth.core.continuation`.
"""

from __future__ import annotations

import math

import numpy as np

from cranksynth.core.collocation.system import System
from cranksynth.errors import ConvergenceError


def solve_collocation(system: System, p: np.ndarray, x: np.ndarray, K: np.ndarray,
                      tol: float, max_iter: int, min_damping: float = 1e-4, stall: int | None = None):
    """Damped condensed Newton at fixed parameters.

    A step is halved until it reduces the residual; below ``min_damping``
    the iteration fails (a far-off start), and so it does after ``stall``
    successive iterations that do not halve the residual (damped crawling
    far from the solution: a better start is cheaper).

    Returns
    -------
    x, K, lin, history, iterations
        The solution, the linearization at it (for the multipliers), the
        residual history and the number of iterations.

    Raises
    ------
    ConvergenceError
        No convergence in ``max_iter`` iterations, a failed line search or a
        singular Newton matrix; carries the residual history.
    """
    P = system.period(p[-1])
    history: list[float] = []
    # the Newton step needs no parameter derivatives; the omega column serves the ramp's tangent
    cols = (len(p) - 1,)
    try:
        lin = system.linearize(x, K, p, cols)
        r = lin.residual_norm(P)
        history.append(r)
        if not math.isfinite(r):
            raise ConvergenceError("collocation Newton: the start is not finite", 0, history)
        it = 0
        while r > tol and not lin.at_rounding_level(P, tol):
            if it >= max_iter:
                raise ConvergenceError("collocation Newton did not converge", it, history)
            dx, dK, _ = system.newton_step(lin)
            if lin.converged_step(P, tol, x, dx, K, dK):
                break
            lam = 1.0
            while True:
                xt, Kt = x + lam * dx, K + lam * dK
                lin_t = system.linearize(xt, Kt, p, cols)
                rt = lin_t.residual_norm(P)
                # Accept full steps near convergence (quadratic phase) and any step
                # that reduces the residual; otherwise backtrack.
                if np.isfinite(rt) and (rt < r or rt < 10 * tol or lin_t.at_rounding_level(P, tol)):
                    break
                lam *= 0.5
                if lam < min_damping:
                    raise ConvergenceError("collocation Newton: line search failed", it + 1,
                                           history + [rt])
            x, K, lin, r = xt, Kt, lin_t, rt
            it += 1
            history.append(r)
            if stall is not None and it >= stall and r > tol and not lin.at_rounding_level(P, tol) and all(
                    history[-i] > 0.5 * history[-i - 1] for i in range(1, stall + 1)):
                raise ConvergenceError("collocation Newton: no progress", it, history)
    except np.linalg.LinAlgError as exc:
        raise ConvergenceError(f"collocation Newton: singular Newton matrix ({exc})",
                               len(history), history) from None
    return x, K, lin, history, it
