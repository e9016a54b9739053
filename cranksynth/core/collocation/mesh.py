"""The collocation mesh and its automatic size.

:class:`Mesh` (the intervals' left ends and widths in [0, 1]); :func:`intervals_for`, the
number of intervals of an orbit: ``h_max`` over the period (refined for the rod's length
ratio, :func:`mesh_refinement`), then refined until the multipliers of every mode of the
model's linearization about x = 0 (:func:`linear_rates`, the eigenvalues of
:func:`averaged_jacobian`) are resolved (docs/numerics.md section 2).
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from functools import cache, lru_cache

import numpy as np

from cranksynth.core.collocation.kernels import collocation_scheme, parameter_columns, stage_evaluator
from cranksynth.core.collocation.options import CollocationOptions
from cranksynth.core.model import Model, check_system, contract
from cranksynth.errors import check_int, check_nonnegative


def mesh_refinement(system) -> float:
    """The factor by which a system's orbits need a finer mesh (>= 1).

    The rod's orbits sharpen as the length ratio grows (the response and its
    nonlinear terms scale with xi), so beyond xi = 0.05 the interval length
    shrinks as 0.05 / xi: at xi = 0.1 the default 0.4 becomes 0.2, which
    brings the lower fold of Table 6.1 case 12 within 6e-8 of the
    tight-tolerance shooting reference (at 0.3 it was 2e-6 off).  Other
    models are not refined.  (:func:`intervals_for` keeps the refinement to
    the intervals of Omega = :data:`REFINED_SPEED` below that speed.)
    """
    xi = getattr(system, "xi", None) if "xi" in system.model.parameter_names else None
    if xi is None:
        return 1.0
    return max(1.0, float(xi) / 0.05)


#: The speed below which the length-ratio refinement adds no intervals beyond those it
#: adds at this speed.  What it resolves (the kinematics' peaks at large xi, the response
#: sharpening near resonance) is set by the forcing's phase, and a slower forcing widens it
#: in time: the refined count of Omega = 0.3 (the frequency responses' lowest speed)
#: resolves it in phase at every lower speed, and h_max over the period the rod's own
#: vibration.  0.05 / xi over the whole long period would pass the memory cap (the
#: distributed rod at xi = 0.35, Omega = 0.1: 1100 intervals of 58 states, 2.7 GB).
REFINED_SPEED = 0.3


def intervals_for(system, options: CollocationOptions, period: float, omega: float | None = None) -> int:
    """The mesh size of an orbit of ``period`` of a configured system.

    With ``options.ntst`` None: h_max over the period (:func:`mesh_refinement`
    for the rod's length ratio), refined until every mode of the model's
    linearization about x = 0 (:func:`linear_rates`,
    averaged over the forcing period at ``omega``) has its multiplier within
    its tolerance (:func:`multiplier_tolerance` of ``options.mesh_tol``,
    estimated by :func:`multiplier_errors`), unless the model says
    ``mesh_resolves_modes = False`` (the distributed rod) and
    ``options.resolve_modes`` does not override it.  The fastest mode
    retained sets the mesh where its multiplier matters: a mode damped to
    |mu| = 1e-15 over the period needs no resolution, a lightly damped one
    does.

    Parameters
    ----------
    system : Design or Configured
    options : CollocationOptions
    period : float
        The orbit's period ``2 pi k / omega``.
    omega : float, optional
        The forcing frequency; None: ``2 pi / period`` (k = 1).
    """
    m = system.model
    rates = None
    resolve = contract(m).mesh_resolves_modes if options.resolve_modes is None else options.resolve_modes
    w = 2 * math.pi / period if omega is None else float(omega)
    if options.ntst is None and resolve:
        rates = linear_rates(system, w)
    refine = mesh_refinement(system)
    # below REFINED_SPEED the refined intervals stay those of that speed: r P_ref / P of the period
    slow = period * w / REFINED_SPEED
    if period > slow:
        refine = max(1.0, refine * slow / period)
    return options.intervals(period, refine, m.n, m.np, rates, collocation_scheme(m, options))


#: Forcing-phase samples of :func:`averaged_jacobian` (a Gauss rule is exact for
#: the trigonometric polynomials of the rod's kinematics to far below rounding).
AVERAGE_POINTS = 64

#: Samples of the averaged Jacobian whose eigenvalues size the automatic mesh
#: (:func:`linear_rates`): the mesh needs the rates to a few digits only.
RATE_POINTS = 16


@cache
def _phase_rule(points: int) -> tuple[np.ndarray, np.ndarray]:
    s, w = np.polynomial.legendre.leggauss(points)
    return (s + 1.0) / 2.0, w / 2.0


@cache
def _jacobian_evaluator(model: Model, points: int):
    # only df/dx is read: the omega column alone is the stage block the orbits use already (a
    # structured model's full parameter block is a graph of its own, built and loaded for nothing)
    return stage_evaluator(model, points, parameter_columns(model, (model.np - 1,)))


def _averaged(model: Model, p: np.ndarray, points: int) -> np.ndarray:
    omega = float(p[-1])
    if omega == 0.0:
        s, w = np.zeros(1), np.ones(1)
    else:
        s, w = _phase_rule(points * contract(model).forcing_revolutions)
    # over the forcing's own period: a four-stroke force's two revolutions differ
    period = 2 * math.pi * contract(model).forcing_revolutions / max(omega, 1e-300)
    blocks = _jacobian_evaluator(model, s.size)(s * period, 0.0, p)
    return np.einsum("q,qij->ij", w, blocks[:, :, 1:1 + model.n])


def averaged_jacobian(system, omega: float = 0.0, points: int = AVERAGE_POINTS) -> np.ndarray:
    """df/dx at the state x = 0, averaged over one forcing period.

    Parameters
    ----------
    system : Design or Configured
    omega : float, default 0
        Forcing frequency, >= 0; at 0 the Jacobian at t = 0 (the rod at rest).
    points : int
        Gauss-Legendre points per crank revolution of the average over the forcing
        period ``[0, 2 pi k / omega]``, k = ``model.forcing_revolutions`` (two
        revolutions for a four-stroke slider force), 1..1024.

    Returns
    -------
    (n, n) ndarray
        The frozen-coefficient (time-averaged) linearization [1/time]: the
        parametric terms of zero mean drop out.
    """
    check_system(system, "system")
    omega = check_nonnegative("omega", omega)
    points = check_int("points", points, 1, 1024)
    return _averaged(system.model, np.asarray(system.vector(omega), float), points)


@lru_cache(maxsize=1024)
def _rates(model: Model, p: tuple) -> np.ndarray:
    J = _averaged(model, np.asarray(p, float), RATE_POINTS)
    if model.n == 2:
        # the single-mode rod's 2 x 2 in closed form: in a sweep every design
        # asks once, and numpy's eigvals costs more than the rest of the mesh choice
        (a, b), (c, d) = J.tolist()
        m, r = 0.5 * (a + d), cmath.sqrt(0.25 * (a - d) ** 2 + b * c)
        return np.array([m + r, m - r])
    return np.linalg.eigvals(J)


def linear_rates(system, omega: float) -> np.ndarray:
    """The eigenvalues of the linearization about x = 0, averaged over a forcing period.

    Each lightly damped mode of the model contributes a pair
    ``-zeta w +- i w sqrt(1 - zeta^2)``: the rates the collocation mesh must
    resolve for the Floquet multipliers of every mode (:func:`intervals_for`).
    Taken at omega rounded to 3 significant digits and cached per model and
    parameter vector.

    Parameters
    ----------
    system : Design or Configured
    omega : float
        Forcing frequency, > 0.

    Returns
    -------
    (n,) complex ndarray
        Eigenvalues [1/time], in no particular order.
    """
    # omega to 3 significant digits: the mesh needs the rates to a few digits,
    # and nearby speeds (a warm start's) then share one evaluation
    w = float(f"{float(omega):.3g}")
    p = tuple(float(v) for v in system.vector(w))
    return _rates(system.model, p).copy()


@dataclass(frozen=True)
class Mesh:
    """A mesh of [0, 1]: left ends ``tau`` and widths ``h`` (ntst each)."""

    tau: np.ndarray
    h: np.ndarray

    @classmethod
    def uniform(cls, ntst: int) -> Mesh:
        edges = np.linspace(0.0, 1.0, ntst + 1)
        return cls(edges[:-1].copy(), np.diff(edges))

    @property
    def ntst(self) -> int:
        return len(self.h)
