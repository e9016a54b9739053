"""Periodic steady states by orthogonal collocation at Gauss points.

The forced problem fixes the period ``P = k 2 pi / Omega`` and the phase, so no
phase condition is needed.  Time is scaled to ``tau = t / P`` in [0, 1] so that
Omega is an ordinary parameter of the residual.  On each mesh interval
``[tau_j, tau_j + h_j]`` the unknowns are the mesh state ``x_j`` (n values) and
the ``m`` stage slopes ``K_j,i`` of the m-stage Gauss-Legendre implicit
Runge-Kutta method (orthogonal collocation at Gauss points, in the
Runge-Kutta basis)::

    K_j,i = P f(P (tau_j + c_i h_j), x_j + h_j sum_l a_il K_j,l, p)
    x_j+1 = x_j + h_j sum_i b_i K_j,i,        x_N = x_0.

One CasADi Function evaluates an interval's stage residual and its Jacobians
for any model (:mod:`cranksynth.models`); it is ``map``-ped over all intervals,
compiled, and cached per (model, ncol, ntst).  Newton is condensed interval by
interval (docs/numerics.md): the stages are eliminated with batched
(n m x n m) solves, leaving the n x n periodicity system
``(I - M) dx_0 = r``, where ``M = Phi_N-1 ... Phi_0`` is the monodromy matrix
of the discretization.  The same condensation gives the Floquet multipliers
(:mod:`cranksynth.core.floquet`), the continuation's bordered systems and the
design sensitivities.
"""

from __future__ import annotations

import cmath
import math
import warnings
from dataclasses import dataclass, field
from enum import StrEnum
from functools import cache, cached_property, lru_cache

import casadi as ca
import numpy as np
import scipy.linalg
import scipy.linalg.lapack

from cranksynth._util.blas import single_threaded
from cranksynth._util.fields import strict_fields
from cranksynth.core import floquet
from cranksynth.core._compile import c_name, compiled, compiled_keyed, start_keyed
from cranksynth.core._compile import start as start_compile
from cranksynth.core._gauss import (
    basis_coefficients,
    gauss_rule,
    integrated_basis,
    integrated_lagrange,
    lagrange_values,
    stability_roots,
    tableau,
)
from cranksynth.core.model import SCHEMES, Model, check_system, contract
from cranksynth.errors import (
    ConvergenceError,
    ParameterError,
    check_int,
    check_nonnegative,
    check_omega,
    check_positive,
)

#: Most mesh intervals one orbit may use.  An orbit at Omega = 0.3 needs 53
#: (the free period 2 pi holds 1/Omega forced periods' worth of oscillation);
#: the cap allows Omega down to about 8e-4 at k = 1.
MAX_INTERVALS = 20000

#: Most memory the collocation blocks of one orbit may take [bytes].
MAX_BYTES = 2 * 1024**3

#: Largest period multiple k.
MAX_K = 64


class MeshWarning(UserWarning):
    """The mesh is too coarse for the requested accuracy."""


def block_bytes(n: int, ncol: int, ntst: int, npar: int) -> int:
    """Memory of the per-interval blocks of one Newton step [bytes]: the
    mapped residual/Jacobian output, the stage Jacobians, the condensed
    blocks (about three times the output) and the prefix scan."""
    nm = n * ncol
    per = nm * (1 + nm + n + npar) * 4 + (n + n + 1) ** 2 * 2
    return 8 * ntst * per


@strict_fields
@dataclass(frozen=True)
class CollocationOptions:
    """How periodic orbits are discretized and solved.

    Parameters
    ----------
    ncol : int
        Gauss collocation points per interval, 1..7 (order 2 ncol at mesh points).
    ntst : int or None
        Number of mesh intervals, 2 .. MAX_INTERVALS.  None chooses it from
        the period: ``max(ntst_min, ceil(P / h))`` with ``h = h_max`` divided
        by the model's refinement factor (the rod refines beyond xi = 0.05),
        then refined until the multipliers of every mode of the model's
        linearization are resolved to ``mesh_tol`` (:func:`intervals_for`).
    h_max : float
        Largest interval length in dimensionless time when ntst is None
        (the free period is 2 pi), in (0, 10].
    ntst_min : int
        Smallest automatic ntst, 2 .. MAX_INTERVALS.
    tol : float
        Newton tolerance on the scaled residual (stage residuals divided by
        P, continuity residuals), in (0, 1e-3].
    max_iter : int
        Newton iteration limit, 1..200.
    mesh_check : bool
        After convergence, re-solve on a mesh of half the intervals and warn
        (:class:`MeshWarning`) if the Richardson estimate of the multiplier
        error exceeds ``mesh_tol``.
    mesh_tol : float
        Accuracy asked of the multipliers, > 0: by the automatic mesh (the
        estimated error of every multiplier from |mu| = MULTIPLIER_FLOOR up,
        absolute, relative above |mu| = 1; the smaller ones to RATE_TOL = 1e-5
        in their decay rate: :func:`intervals_for`) and by the mesh check.
    samples_per_interval : int
        Dense output samples per interval for ``orbit.t``/``orbit.v``, 1..64.
    resolve_modes : bool or None
        Whether the automatic mesh (ntst None) is refined for the multipliers
        of every mode: None follows the model (its ``mesh_resolves_modes``;
        the distributed rod says False), True refines for every model, False
        for none (the period's ``h_max`` only).  On the distributed rod True
        takes 2-4x the intervals and several times a response's CPU time; its
        multipliers are then within 1e-9 of a 4x finer mesh at Omega 2,
        1.9e-9 at 1 and 2.3e-9 at 0.3 (docs/limitations.md).
    scheme : {"gauss", "radau"} or None
        The collocation points in time: "gauss" (order 2 ncol), "radau" (Radau
        IIA, order 2 ncol - 1, L-stable: overdamped modes go to multipliers
        near 0, not +-1).  None (default): the model's ``collocation_scheme``
        (the distributed rod: "radau", every other model: "gauss").
    """

    ncol: int = 4
    ntst: int | None = None
    h_max: float = 0.4
    ntst_min: int = 24
    tol: float = 1e-11
    max_iter: int = 25
    mesh_check: bool = False
    mesh_tol: float = 1e-9
    samples_per_interval: int = 8
    resolve_modes: bool | None = None
    scheme: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "ncol", check_int("ncol", self.ncol, 1, 7))
        if self.ntst is not None:
            object.__setattr__(self, "ntst", check_int("ntst", self.ntst, 2, MAX_INTERVALS))
        h = check_positive("h_max", self.h_max)
        if h > 10.0:
            raise ParameterError("h_max", self.h_max, "(0, 10]")
        object.__setattr__(self, "ntst_min", check_int("ntst_min", self.ntst_min, 2, MAX_INTERVALS))
        tol = check_positive("tol", self.tol)
        if tol > 1e-3:
            raise ParameterError("tol", tol, "(0, 1e-3]")
        object.__setattr__(self, "max_iter", check_int("max_iter", self.max_iter, 1, 200))
        if not isinstance(self.mesh_check, bool):
            raise ParameterError("mesh_check", self.mesh_check, "True or False")
        if self.resolve_modes is not None and not isinstance(self.resolve_modes, bool):
            raise ParameterError("resolve_modes", self.resolve_modes, "None, True or False")
        if self.scheme is not None and self.scheme not in SCHEMES:
            raise ParameterError("scheme", self.scheme, "None, 'gauss' or 'radau'")
        check_positive("mesh_tol", self.mesh_tol)
        object.__setattr__(self, "samples_per_interval",
                           check_int("samples_per_interval", self.samples_per_interval, 1, 64))

    def intervals(self, period: float, refine: float = 1.0, n: int = 2, npar: int = 6,
                  rates: np.ndarray | None = None, scheme: str = "gauss") -> int:
        """The number of mesh intervals for an orbit of this period.

        ``refine`` divides the interval length (the rod's orbits sharpen as
        the length ratio grows: :func:`mesh_refinement`).  ``rates`` (the
        eigenvalues of the model's linearization, :func:`intervals_for`)
        refine the mesh further until :func:`multiplier_errors` of the
        ``scheme`` are within their tolerances (:func:`multiplier_tolerance`).  The count is checked against
        :data:`MAX_INTERVALS` and the memory it would take against
        :data:`MAX_BYTES` before anything is allocated.

        Raises
        ------
        ParameterError
            The mesh would exceed a cap; the message says what it would cost.
        """
        if self.ntst is not None:
            N = int(self.ntst)
        else:
            q = period * max(float(refine), 1.0) / self.h_max
            if not math.isfinite(q) or q > MAX_INTERVALS:
                cost = (f"the mesh would need {q:.3g} intervals and about "
                        f"{block_bytes(n, self.ncol, int(min(q, 1e12)), npar) / 1e9:.3g} GB")
                if self.h_max < CollocationOptions.h_max:
                    least = period * max(refine, 1.0) / MAX_INTERVALS
                    raise ParameterError("h_max", self.h_max, f">= {least:.3g} for this period (a mesh of at "
                                         f"most {MAX_INTERVALS} intervals)", cost)
                raise ParameterError(
                    "omega", f"a forced period of {period:.4g}",
                    f"a period of at most {MAX_INTERVALS * self.h_max / max(refine, 1.0):.4g} "
                    f"(a mesh of at most {MAX_INTERVALS} intervals)",
                    f"{cost}; raise the speed Omega (or lower the period multiple k)")
            N = max(int(self.ntst_min), int(math.ceil(q)))
            if rates is not None:
                N = self._resolving(N, np.asarray(rates, complex), period, scheme)
        nbytes = block_bytes(n, self.ncol, N, npar)
        if nbytes > MAX_BYTES:
            raise ParameterError("ntst", N, f"a mesh whose blocks fit in {MAX_BYTES / 1e9:.3g} GB",
                                 f"{N} intervals of {n} states x {self.ncol} stages need about "
                                 f"{nbytes / 1e9:.3g} GB; use fewer intervals, stages or states")
        return N

    def _resolving(self, N: int, rates: np.ndarray, period: float, scheme: str) -> int:
        """The least mesh from N on whose multiplier errors are within their tolerances
        (:func:`multiplier_tolerance` of ``MESH_SAFETY * mesh_tol``)."""
        if rates.size == 0:
            return N
        order = 2 * self.ncol - (scheme == "radau")

        def excess(N: int) -> float:
            err, size = multiplier_errors(rates, period, N, self.ncol, scheme)
            return float(np.max(err / multiplier_tolerance(size, MESH_SAFETY * self.mesh_tol)))

        ratio = excess(N)
        while ratio > 1.0:
            if N >= MAX_INTERVALS:
                raise ParameterError(
                    "mesh_tol", self.mesh_tol,
                    f">= {ratio * self.mesh_tol:.2g} for this period (what {MAX_INTERVALS} intervals reach)",
                    f"the fastest modes of the model (rates up to {np.abs(rates).max():.4g}) need a finer "
                    f"mesh over the period {period:.4g}; raise the speed Omega, lower k, or set ntst")
            # the error falls as N^-order: aim just past the tolerance, grow by 10 % to 4x
            grow = min(4.0, max(1.1, 1.02 * ratio ** (1.0 / order)))
            N = min(MAX_INTERVALS, int(math.ceil(N * grow)))
            ratio = excess(N)
        return N


#: Multipliers at least this large are resolved to ``mesh_tol`` by the automatic
#: mesh; smaller ones (modes that decay by more than a factor 20 over the
#: period) to :data:`RATE_TOL` in their decay rate.
MULTIPLIER_FLOOR = 0.05

#: Relative accuracy of the decay rate ``ln|mu| / P`` asked of the multipliers
#: below :data:`MULTIPLIER_FLOOR` (a multiplier error ``RATE_TOL |mu ln|mu||``).
RATE_TOL = 1e-5

#: The automatic mesh aims at this fraction of its tolerances: the estimate is
#: that of the frozen-coefficient linearization about x = 0, and an orbit's own
#: linearization differs from it by the orbit's amplitude.
MESH_SAFETY = 0.5


@cache
def _roots(ncol: int, scheme: str) -> tuple[tuple[complex, ...], tuple[complex, ...]]:
    return tuple(tuple(complex(v) for v in r) for r in stability_roots(ncol, scheme))


def multiplier_errors(rates: np.ndarray, period: float, ntst: int, ncol: int,
                      scheme: str = "gauss") -> tuple[np.ndarray, np.ndarray]:
    """Multiplier errors of a linear constant-coefficient system on a uniform mesh.

    Collocation of ``x' = J x`` on ``ntst`` intervals of length ``h = P / ntst``
    is ``ntst`` steps of its Runge-Kutta method, so each eigenvalue lambda of
    J gives the discrete multiplier ``R(h lambda)^ntst`` (R the method's
    stability function, from :func:`cranksynth.core._gauss.stability_roots`) in
    place of ``exp(lambda P)``.  For a periodic linearization whose
    coefficients vary little over the period (the rod), J is its average
    and these are the multipliers' discretization errors to leading order.

    Parameters
    ----------
    rates : (r,) complex ndarray
        Eigenvalues of J [1/time].
    period : float
        Period P > 0.
    ntst : int
        Mesh intervals, >= 1.
    ncol : int
        Collocation points per interval.
    scheme : {"gauss", "radau"}

    Returns
    -------
    error : (r,) ndarray
        ``|R^ntst - exp(lambda P)| / max(1, |exp(lambda P)|)``: absolute for
        multipliers inside the unit circle, relative outside (inf where R has
        a pole).
    size : (r,) ndarray
        ``|exp(lambda P)|``, the exact multipliers' moduli (inf beyond overflow).
    """
    # a scalar loop: the rate sets are small, and numpy's per-call overhead on
    # them would cost more than the mesh choice is worth on a warm orbit
    alpha, beta = _roots(ncol, scheme)
    h = period / ntst
    err, size = [], []
    for lam in np.asarray(rates, complex).ravel().tolist():
        z, b = lam * h, lam * period
        num = den = 1.0 + 0.0j
        for r in alpha:
            num *= 1.0 - z * r
        for r in beta:
            den *= 1.0 - z * r
        size.append(math.exp(b.real) if b.real < 700.0 else math.inf)
        if den == 0.0:
            err.append(math.inf)
        elif num == 0.0:
            err.append(min(size[-1], 1.0))
        else:
            # both multipliers through their logarithms, scaled by the larger, so
            # neither overflows (a 2 pi i ambiguity of the logarithm cancels)
            a = ntst * cmath.log(num / den)
            c = max(a.real, b.real)
            e = math.exp(c - max(b.real, 0.0)) * abs(cmath.exp(a - c) - cmath.exp(b - c))
            err.append(e if math.isfinite(e) else math.inf)
    return np.array(err), np.array(size)


def multiplier_tolerance(size: np.ndarray, tol: float) -> np.ndarray:
    """The error allowed each multiplier of modulus ``size`` for a tolerance ``tol``:
    ``tol`` from :data:`MULTIPLIER_FLOOR` up, below it the larger of ``tol`` and
    ``RATE_TOL |mu ln|mu||`` (the decay rate to ``RATE_TOL`` relative)."""
    out = [tol if not 0.0 < v < MULTIPLIER_FLOOR else max(tol, RATE_TOL * v * abs(math.log(v)))
           for v in np.asarray(size, float).ravel().tolist()]
    return np.array(out)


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
    resolve = m.mesh_resolves_modes if options.resolve_modes is None else options.resolve_modes
    w = 2 * math.pi / period if omega is None else float(omega)
    if options.ntst is None and resolve:
        rates = linear_rates(system, w)
    refine = mesh_refinement(system)
    # below REFINED_SPEED the refined intervals stay those of that speed: r P_ref / P of the period
    slow = period * w / REFINED_SPEED
    if period > slow:
        refine = max(1.0, refine * slow / period)
    return options.intervals(period, refine, m.n, m.np, rates, collocation_scheme(m, options))


# ---------------------------------------------------------------------------
# The discretized system
# ---------------------------------------------------------------------------


def _cname(model: Model) -> str:
    """A C identifier for the model's compiled functions."""
    return c_name(model.name)


def collocation_scheme(model: Model, options: CollocationOptions | None = None) -> str:
    """The collocation points of an orbit of a model: ``options.scheme`` where the options
    name one, else the model's own ("gauss" by default, "radau" for stiff models)."""
    if options is not None and options.scheme is not None:
        return options.scheme
    return contract(model).collocation_scheme


def model_tableau(model: Model, ncol: int,
                  scheme: str | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(c, A, b) of the ncol-stage collocation method of ``scheme`` (None: the model's)."""
    return tableau(ncol, collocation_scheme(model) if scheme is None else scheme)


def stage_residual(model: Model, ncol: int, scheme: str | None = None):
    """Symbols and the SX stage residual of one collocation interval.

    Returns ``(x_j, K_j, tau_j, h_j, p, k, R)`` with
    ``R_i = K_i - P f(P (tau_j + c_i h_j), x_j + h_j sum_l a_il K_l, p)``,
    ``P = 2 pi k / Omega``.  Every function of the interval (residual and
    Jacobians here, second derivatives in :mod:`.sensitivity`, the NLP's
    constraints in :mod:`.design.nlp`) is built from this one expression.
    """
    c, A, _ = model_tableau(model, ncol, scheme)
    n, npar = model.n, model.np
    ts, xs, ps = ca.SX.sym("t"), ca.SX.sym("x", n), ca.SX.sym("p", npar)
    f = ca.Function("f", [ts, xs, ps], [model.expression(ts, xs, ps)])
    xj = ca.SX.sym("xj", n)
    K = ca.SX.sym("K", n * ncol)
    tau = ca.SX.sym("tau")
    h = ca.SX.sym("h")
    p = ca.SX.sym("p", npar)
    k = ca.SX.sym("k")
    P = 2 * ca.pi * k / p[npar - 1]
    Ks = [K[n * i:n * (i + 1)] for i in range(ncol)]
    R = []
    for i in range(ncol):
        Xi = xj + h * sum(A[i, l] * Ks[l] for l in range(ncol))
        R.append(Ks[i] - P * f(P * (tau + c[i] * h), Xi, p))
    return xj, K, tau, h, p, k, ca.vertcat(*R)


def _graph_name(kind: str, model: Model, ncol: int, scheme: str) -> str:
    # Gauss graphs keep the names they always had (and so their cached libraries)
    return f"{kind}_{_cname(model)}_{ncol}" + ("" if scheme == "gauss" else f"_{scheme}")


@cache
def _interval_graph(model: Model, ncol: int, scheme: str | None = None) -> ca.Function:
    scheme = collocation_scheme(model) if scheme is None else scheme
    xj, K, tau, h, p, k, R = stage_residual(model, ncol, scheme)
    block = ca.densify(ca.horzcat(R, ca.jacobian(R, K), ca.jacobian(R, xj), ca.jacobian(R, p)))
    return ca.Function(_graph_name("interval", model, ncol, scheme), [xj, K, tau, h, p, k], [block.T],
                       ["x", "K", "tau", "h", "p", "k"], ["block"])


def interval_function(model: Model, ncol: int, scheme: str | None = None) -> ca.Function:
    """One interval: (x_j, K_j, tau_j, h_j, p, k) -> [R | dR/dK | dR/dx | dR/dp]^T.

    The transposed block layout makes the mapped output, read column-major
    into a C-ordered numpy array of shape (N, n m, 1 + n m + n + np), come out
    as ``[j, row, column]`` of the per-interval block: no copies or transposes.
    ``scheme``: the collocation points (None: the model's).
    """
    return _interval_function(model, ncol, collocation_scheme(model) if scheme is None else scheme)


@cache
def _interval_function(model: Model, ncol: int, scheme: str) -> ca.Function:
    return compiled(_interval_graph(model, ncol, scheme))


#: Largest stage block (n ncol) whose elimination is compiled with the
#: interval function.  The symbolic solve costs O((n m)^3) operations of
#: generated code; up to 16 (the rod's 8, four states) it makes an interval
#: function that returns the condensed blocks directly, about twice as fast
#: as numpy's batched solve of many small systems; beyond, numpy solves.
CONDENSE_MAX = 16


def condensed_interval_function(model: Model, ncol: int, scheme: str | None = None) -> ca.Function:
    """One interval: (x_j, K_j, tau_j, h_j, p, k) -> two blocks, in compiled code:

    * ``[R | a | B | E | dR/dK]^T`` with ``[a | B | E] = (dR/dK)^-1 [R | dR/dx | dR/dp]``
      (the stage elimination of the condensed Newton step);
    * ``[e | h Bm a | Phi | G]^T``: the interval's end state
      ``e = x_j + h Bm K_j``, the transfer matrix ``Phi = I - h Bm B`` and
      ``G = -h Bm E`` (``Bm`` sums the stages with the weights b).
    ``scheme``: the collocation points (None: the model's).
    """
    return _condensed_function(model, ncol, collocation_scheme(model) if scheme is None else scheme)


@cache
def _condensed_function(model: Model, ncol: int, scheme: str) -> ca.Function:
    return compiled(_condensed_graph(model, ncol, scheme))


@cache
def _condensed_graph(model: Model, ncol: int, scheme: str | None = None) -> ca.Function:
    scheme = collocation_scheme(model) if scheme is None else scheme
    xj, K, tau, h, p, k, R = stage_residual(model, ncol, scheme)
    n = model.n
    _, _, bw = model_tableau(model, ncol, scheme)
    Bm = ca.DM(np.kron(bw[None, :], np.eye(n)))
    RK = ca.jacobian(R, K)
    sol = ca.solve(RK, ca.horzcat(R, ca.jacobian(R, xj), ca.jacobian(R, p)))
    a, B, E = sol[:, 0], sol[:, 1:1 + n], sol[:, 1 + n:]
    block = ca.densify(ca.horzcat(R, sol, RK))
    mesh = ca.densify(ca.horzcat(xj + h * ca.mtimes(Bm, K), h * ca.mtimes(Bm, a),
                                 ca.DM.eye(n) - h * ca.mtimes(Bm, B), -h * ca.mtimes(Bm, E)))
    return ca.Function(_graph_name("condensed", model, ncol, scheme), [xj, K, tau, h, p, k],
                       [block.T, mesh.T], ["x", "K", "tau", "h", "p", "k"], ["block", "mesh"])


@cache
def _mapped(model: Model, ncol: int, ntst: int, condensed: bool, scheme: str) -> ca.Function:
    # p and k are shared by all intervals (reduce_in), the rest is mapped.
    fun = (condensed_interval_function(model, ncol, scheme) if condensed
           else interval_function(model, ncol, scheme))
    return fun.map(f"intervals_{ntst}", "serial", ntst, [4, 5], [])


#: Stage blocks (n ncol) above this are assembled in numpy from the model's
#: right-hand side and its derivatives at the stage points, compiled per stage
#: (``stage_function``), instead of from one interval function: the interval
#: function repeats the right-hand side ncol times and densifies its
#: (n m) x (n m) Jacobian, a graph that grows as n^2 m^2 and takes minutes to
#: compile for a large model, while the stage function grows as n^2.
STAGEWISE_MIN = 48


def structured(model: Model) -> bool:
    """Whether a model provides its own stage evaluation (``stage_block_function``):
    its orbits always take the stagewise path (its expression graph is not
    meant to be differentiated as a whole)."""
    return contract(model).structured


def parameter_columns(model: Model, columns) -> tuple[int, ...] | None:
    """The parameter columns a stage evaluation computes: None for all.

    Only a structured model evaluates a subset (its parameter derivatives cost
    as much as its state Jacobian); a model built from its expression always
    computes all (they are cheap there).
    """
    if columns is None or not structured(model):
        return None
    cols = tuple(sorted({int(c) % model.np for c in columns}))
    return None if len(cols) == model.np else cols


def model_kernel(model: Model, what: str, build, level: str | None = None) -> ca.Function:
    """``compiled(build(), level)``; for a model with a ``kernel_key`` the cached library of
    the kernel ``what`` is found without building its graph
    (:func:`cranksynth.core._compile.compiled_keyed`).

    ``what`` names the kernel among the model's (its kind and columns); ``level`` as for
    :func:`cranksynth.core._compile.compiled`."""
    key = contract(model).kernel_key
    if key is None:
        return compiled(build(), level)
    return compiled_keyed(f"{what}\0{key}", build, level)


def start_model_kernel(model: Model, what: str, build, level: str | None = None) -> None:
    """Start compiling :func:`model_kernel`'s kernel in the background (returns at once);
    nothing when a model with a ``kernel_key`` has it in the index already, so a warm
    process builds no graph for it (:func:`cranksynth.core._compile.start_keyed`)."""
    key = contract(model).kernel_key
    if key is None:
        start_compile(build(), level)
        return
    start_keyed(f"{what}\0{key}", build, level)


@cache
def stage_function(model: Model, columns: tuple[int, ...] | None = None) -> ca.Function:
    """(t, x, p) -> [f | df/dx | df/dp[:, columns] | df/dt] (n x (2 + n + nc)), compiled.

    ``columns`` (from :func:`parameter_columns`): the parameters whose
    derivatives are computed, None for all.
    """
    if structured(model):
        return model_kernel(model, f"stage_block {columns}", lambda: model.stage_block_function(columns))
    return compiled(_stage_graph(model))


@cache
def _stage_graph(model: Model) -> ca.Function:
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", model.n), ca.SX.sym("p", model.np)
    f = model.expression(t, x, p)
    block = ca.densify(ca.horzcat(f, ca.jacobian(f, x), ca.jacobian(f, p), ca.jacobian(f, t)))
    return ca.Function(f"stage_{_cname(model)}", [t, x, p], [block.T], ["t", "x", "p"], ["block"])


def start_kernels(model: Model, ncol: int = 4) -> None:
    """Start compiling, in the background, the kernels an orbit of ``model`` uses.

    The interval function (condensed where the stage block is small enough)
    and the stage function (natural frequencies, mesh rates); returns at once
    (:func:`cranksynth.core._compile.start`).  A structured model compiles its own
    kernels when it builds them (only the compiled Schur kernel of its stage
    elimination, :func:`schur_function`, is started here), as does a model
    whose orbits take the stagewise path.
    """
    if structured(model):
        d = contract(model).position_states
        if 2 * d == model.n and schur_compiled(d, ncol, (model.np - 1,)):
            start_compile(_schur_graph(d, ncol, collocation_scheme(model)))
        return
    nm = model.n * ncol
    start_compile(_stage_graph(model))
    if nm <= STAGEWISE_MIN:
        scheme = collocation_scheme(model)
        if nm <= CONDENSE_MAX:
            start_compile(_condensed_graph(model, ncol, scheme))
        start_compile(_interval_graph(model, ncol, scheme))


@cache
def _stages_mapped(model: Model, count: int, columns: tuple[int, ...] | None = None) -> ca.Function:
    return stage_function(model, columns).map(f"stages_{count}", "serial", count, [2], [])


class Buffered:
    """Zero-copy evaluation of a mapped CasADi function of (t, x, p): inputs and
    the output live in numpy buffers (converting a CasADi DM of ~10^5 entries
    costs more than evaluating it).  ``x`` is (count, n), read column-major as
    the map's (n, count)."""

    def __init__(self, fun: ca.Function, count: int, n: int, n_par: int, out: tuple[int, ...]) -> None:
        self.buf, self.trigger = fun.buffer()
        self.t = np.zeros(count)
        self.x = np.zeros((count, n))          # column-major (n, count)
        self.p = np.zeros(n_par)
        self.out = np.zeros(out)
        for i, a in enumerate((self.t, self.x, self.p)):
            self.buf.set_arg(i, memoryview(a))
        self.buf.set_res(0, memoryview(self.out))

    def evaluate(self, t: np.ndarray, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The output at the points, in the buffer itself (overwritten by the next call)."""
        self.t[...] = t
        self.x[...] = x
        self.p[...] = p
        self.trigger()
        return self.out

    def __call__(self, t: np.ndarray, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The output at the points (a fresh array)."""
        return self.evaluate(t, x, p).copy()


class _StageEvaluator(Buffered):
    """The mapped stage function: blocks (count, n, width), column-major
    (width, n count): [point, row, column]."""

    def __init__(self, model: Model, count: int, columns: tuple[int, ...] | None) -> None:
        width = 2 + model.n + (model.np if columns is None else len(columns))
        super().__init__(_stages_mapped(model, count, columns), count, model.n, model.np,
                         (count, model.n, width))


def stage_evaluator(model: Model, count: int, columns: tuple[int, ...] | None = None):
    """The evaluator of the stage blocks at ``count`` points: ``ev(t, x, p)`` ->
    (count, n, 2 + n + nc).  The model's own ``stage_block_evaluator`` where it
    has one (the distributed rod assembles its force Jacobians by BLAS over all
    points), else the compiled :func:`stage_function` mapped over the points."""
    make = contract(model).stage_block_evaluator
    if make is not None:
        return make(count, columns)
    return _StageEvaluator(model, count, columns)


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
        s, w = _phase_rule(points * model.forcing_revolutions)
    # over the forcing's own period: a four-stroke force's two revolutions differ
    period = 2 * math.pi * model.forcing_revolutions / max(omega, 1e-300)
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


def has_values(model: Model) -> bool:
    """Whether a structured model also provides its right-hand side alone
    (``stage_value_function``): residual-only evaluations for a Newton-chord
    corrector (:meth:`System.residuals`)."""
    return structured(model) and contract(model).stage_value_function is not None


@cache
def _value_function(model: Model) -> ca.Function:
    # one graph and one library load per model, mapped for each count
    return model_kernel(model, "stage_value", model.stage_value_function)


def value_function(model: Model) -> ca.Function:
    """The compiled right-hand side alone, (t, x, p) -> f (n x 1), of a model that gives it
    (``stage_value_function``, :func:`has_values`): one library per model, shared by the
    Newton-chord corrector and any caller that needs the rates alone."""
    return _value_function(model)


def start_value_kernel(model: Model) -> None:
    """Start compiling, in the background, the right-hand side alone of a model that gives
    it (``stage_value_function``: the continuation's Newton-chord corrector; returns at
    once); nothing for another model (:func:`start_model_kernel`)."""
    if has_values(model):
        start_model_kernel(model, "stage_value", model.stage_value_function)


@cache
def _values_mapped(model: Model, count: int) -> ca.Function:
    return _value_function(model).map(f"values_{count}", "serial", count, [2], [])


class _ValueEvaluator(Buffered):
    """The mapped right-hand side alone: (count, n)."""

    def __init__(self, model: Model, count: int) -> None:
        super().__init__(_values_mapped(model, count), count, model.n, model.np, (count, model.n))


class SecondOrderStages:
    """Stage elimination of a model with ``x = (q, s)``, ``q' = v(p) * s``.

    With ``f_x = [[0, V], [F_q, F_s]]`` at stage i (V = diag v) the stage
    Jacobian is ``RK = [[I, -X], [-Y, Z]]`` in (position, velocity) stages,
    ``X_il = P h a_il V``, ``Y_il = P h a_il F_q,i``, ``Z_il = delta_il I - P h
    a_il F_s,i``.  The position stages follow from the velocity stages
    (``dK_q = r_q + X dK_s``), which solve the Schur complement
    ``S = Z - Y X``, ``S_ik = delta_ik I - P h a_ik F_s,i - P^2 h^2 (A^2)_ik F_q,i V``:
    a (d m) x (d m) system instead of (2 d m) x (2 d m), an eighth of the
    factorization.

    Parameters
    ----------
    fx : (J, m, n, n) ndarray
        The right-hand side's state Jacobian at the stage points.
    A : (m, m) ndarray
        The collocation matrix.
    Ph : (J,) ndarray
        Period times interval width.
    d : int
        Position states (n = 2 d).
    """

    def __init__(self, fx: np.ndarray, A: np.ndarray, Ph: np.ndarray, d: int) -> None:
        J, m = fx.shape[:2]
        self._check(fx, d)
        self.A, self.Ph, self.d, self.m, self.J = A, Ph, d, m, J
        self.Fq = fx[:, :, d:, :d]
        # S_ik = delta_ik I - c A_ik F_s,i - c^2 (A^2)_ik F_q,i V (c = P h): for each
        # stage i the m blocks are combinations of the same two matrices, one
        # batched product (m x 2) @ (2 x d^2) instead of m^2 passes over them
        M2 = np.empty((J, m, 2, d, d))
        M2[:, :, 0] = fx[:, :, d:, d:]
        np.multiply(self.Fq, self.v[None, None, None, :], out=M2[:, :, 1])
        c = Ph[:, None, None]
        W = np.stack(np.broadcast_arrays(-c * A[None], -c * c * (A @ A)[None]), axis=-1)   # (J, m, m, 2)
        S = (W @ M2.reshape(J, m, 2, d * d)).reshape(J, m, m, d, d).transpose(0, 1, 3, 2, 4)
        S = S.reshape(J, m * d, m * d)           # a copy in (stage, row, stage, column) order
        S[:, np.arange(m * d), np.arange(m * d)] += 1.0
        self.S = S
        self._lu: list | None = None

    def _check(self, fx: np.ndarray, d: int) -> None:
        """Set ``v`` from the position rows of f_x, which must be ``q' = v s``."""
        top = fx[:, :, :d]
        self.v = fx[0, 0, np.arange(d), d + np.arange(d)].copy()
        if np.any(top[..., :d] != 0) or np.any(top[..., d:] != self.v * np.eye(d)):
            raise ValueError("the model declares position_states but its position rows are not q' = v s")

    def factors(self) -> list:
        """The LU factors of the Schur complements, one (lu, piv) per interval,
        computed on the first call and kept: the linearization's batched solve
        and a Newton-chord corrector's many single solves share them.

        Raises
        ------
        numpy.linalg.LinAlgError
            A singular Schur complement.
        """
        if self._lu is None:
            # LAPACK directly: scipy's wrappers cost more than these small solves
            getrf = scipy.linalg.lapack.dgetrf
            lus = []
            for Sj in self.S:
                lu, piv, info = getrf(Sj)
                if info != 0:
                    raise np.linalg.LinAlgError("singular stage Jacobian")
                lus.append((lu, piv))
            self._lu = lus
        return self._lu

    def _schur_solve(self, rho: np.ndarray, trans: int = 0) -> np.ndarray:
        """S_j^-1 rho_j (trans=1: S_j^-T) for every interval, rho (J, d m[, C])."""
        getrs = scipy.linalg.lapack.dgetrs
        return np.stack([getrs(lu, piv, rj, trans=trans)[0]
                         for (lu, piv), rj in zip(self.factors(), rho, strict=True)])

    def solve(self, r: np.ndarray) -> np.ndarray:
        """RK^-1 r for r of shape (J, n m, C) (stage-major rows)."""
        J, m, d = self.J, self.m, self.d
        C = r.shape[2]
        r4 = r.reshape(J, m, 2 * d, C)
        rq, rs = r4[:, :, :d], r4[:, :, d:]
        c1 = self.Ph[:, None, None, None]
        # batched matmuls, not einsum: BLAS, and most of the elimination's work
        # besides the factorization (A acts on the stage index of (J, m, d C))
        Arq = (self.A @ rq.reshape(J, m, d * C)).reshape(J, m, d, C)
        rho = rs + c1 * (self.Fq @ Arq)
        zs = self._schur_solve(rho.reshape(J, m * d, C)).reshape(J, m, d, C)
        zq = rq + c1 * self.v[None, None, :, None] * (self.A @ zs.reshape(J, m, d * C)).reshape(J, m, d, C)
        return np.concatenate([zq, zs], axis=2).reshape(J, 2 * m * d, C)

    def solve_vector(self, r: np.ndarray) -> np.ndarray:
        """RK^-1 r for one right-hand side per interval, r of shape (J, n m),
        with the kept LU factors (:meth:`factors`)."""
        return self.solve(r[:, :, None])[:, :, 0]

    def solve_transposed(self, g: np.ndarray) -> np.ndarray:
        """RK^-T g for g of shape (J, n m, C): ``S^T w = g_s + X^T g_q``,
        ``y_q = g_q + Y^T w``, ``y_s = w``."""
        J, m, d = self.J, self.m, self.d
        C = g.shape[2]
        g4 = g.reshape(J, m, 2 * d, C)
        gq, gs = g4[:, :, :d], g4[:, :, d:]
        c1 = self.Ph[:, None, None, None]
        At = self.A.T
        # batched matmuls, as in solve (the three-operand einsum runs as a slow plain loop)
        xg = c1 * self.v[None, None, :, None] * (At @ gq.reshape(J, m, d * C)).reshape(J, m, d, C)
        w = self._schur_solve((gs + xg).reshape(J, m * d, C), trans=1).reshape(J, m, d, C)
        FtW = np.swapaxes(self.Fq, 2, 3) @ w                                    # (J, m, d, C)
        yq = gq + c1 * (At @ FtW.reshape(J, m, d * C)).reshape(J, m, d, C)
        return np.concatenate([yq, w], axis=2).reshape(J, 2 * m * d, C)


class InvertedStages(SecondOrderStages):
    """The reduced stage elimination of :class:`SecondOrderStages` with the Schur
    complements' inverses given (computed in compiled code by the Schur kernel,
    :func:`schur_function`): its solves are batched products with them, no
    factorization and no loop over the intervals.

    Parameters
    ----------
    fx, A, Ph, d
        As for :class:`SecondOrderStages`.
    Sinv : (J, d m, d m) ndarray
        The inverses of the Schur complements ``S_j`` (stage-major rows and columns).
    check : bool
        Whether the position rows of ``fx`` are checked to be ``q' = v s`` (a System
        checks its model's on its first linearization: they are the model's structure).
    """

    def __init__(self, fx: np.ndarray, A: np.ndarray, Ph: np.ndarray, d: int, Sinv: np.ndarray,
                 check: bool = True) -> None:
        J, m = fx.shape[:2]
        if check:
            self._check(fx, d)
        else:
            self.v = fx[0, 0, np.arange(d), d + np.arange(d)].copy()
        self.A, self.Ph, self.d, self.m, self.J = A, Ph, d, m, J
        self.Fq = fx[:, :, d:, :d]
        self.Sinv = Sinv
        self._lu = None

    def factors(self) -> list:
        """The Schur complements' inverses (J, d m, d m): the factorization this elimination keeps."""
        return self.Sinv

    def _schur_solve(self, rho: np.ndarray, trans: int = 0) -> np.ndarray:
        return (np.swapaxes(self.Sinv, 1, 2) if trans else self.Sinv) @ rho


#: Largest Schur complement (position states times stages, d m) whose elimination
#: the stagewise path runs in compiled code (:func:`schur_function`): the reduced
#: exact rod of 2 and 3 modes at ncol = 4 (8 and 12).  Its symbolic inverse grows as
#: (d m)^3 (about 11,000 instructions at 12, compiled in a few seconds); beyond,
#: numpy factorizes the Schur complements interval by interval.
SCHUR_COMPILED_MAX = 12


@cache
def _schur_graph(d: int, ncol: int, scheme: str) -> ca.Function:
    c_, A, b = tableau(ncol, scheme)
    n, m = 2 * d, ncol
    nc = 1
    width = 1 + n + nc
    F = ca.SX.sym("F", n, m * d)            # column i d + r: row d + r of f_x at stage i
    v = ca.SX.sym("v", d)
    c = ca.SX.sym("c")                      # P h
    h = ca.SX.sym("h")
    r = ca.SX.sym("r", width, n * m)        # [R | dR/dx | dR/dp]^T of the interval
    rows = [F[:, i * d:(i + 1) * d].T for i in range(m)]
    Fq = [row[:, :d] for row in rows]
    Fs = [row[:, d:] for row in rows]
    FqV = [Fq[i] * ca.repmat(v.T, d, 1) for i in range(m)]
    A2 = A @ A
    S = ca.blockcat([[(ca.DM.eye(d) if i == k else ca.DM.zeros(d, d)) - c * A[i, k] * Fs[i]
                      - c * c * A2[i, k] * FqV[i] for k in range(m)] for i in range(m)])
    Sinv = ca.inv(S)
    rt = r.T
    rq = [rt[i * n:i * n + d, :] for i in range(m)]
    rs = [rt[i * n + d:(i + 1) * n, :] for i in range(m)]
    rho = ca.vertcat(*[rs[i] + c * ca.mtimes(Fq[i], sum(A[i, l] * rq[l] for l in range(m)))
                       for i in range(m)])
    zs = ca.mtimes(Sinv, rho)
    zsi = [zs[i * d:(i + 1) * d, :] for i in range(m)]
    zq = [rq[i] + c * ca.repmat(v, 1, width) * sum(A[i, l] * zsi[l] for l in range(m)) for i in range(m)]
    sol = ca.vertcat(*[ca.vertcat(zq[i], zsi[i]) for i in range(m)])
    # the mesh blocks h sum_i b_i [a_i | B_i | E_i]: h Bm a, Phi = I - h Bm B, G = -h Bm E
    wsum = h * sum(b[i] * sol[i * n:(i + 1) * n, :] for i in range(m))
    mesh = ca.horzcat(wsum[:, 0], ca.DM.eye(n) - wsum[:, 1:1 + n], -wsum[:, 1 + n:])
    # the terms of System.rounding_levels: each stage residual's |K_i| + |P f_i| + P |f_x| |X_i|^
    # (the largest over the stages), each continuity residual's |x_j| + h |b| |K| + |x_j+1|
    x, xn, K, P = ca.SX.sym("x", n), ca.SX.sym("xn", n), ca.SX.sym("K", n * m), ca.SX.sym("P")
    Ka = ca.fabs(K)
    Ks = [Ka[i * n:(i + 1) * n] for i in range(m)]
    terms = []
    for i in range(m):
        Xa = ca.fabs(x) + h * sum(abs(A[i, l]) * Ks[l] for l in range(m))
        fxa = ca.vertcat(ca.fabs(v) * Xa[d:], ca.mtimes(ca.fabs(rows[i]), Xa))
        terms.append(Ks[i] + ca.fabs(K[i * n:(i + 1) * n] - rt[i * n:(i + 1) * n, 0]) + P * fxa)
    top = terms[0]
    for t in terms[1:]:
        top = ca.fmax(top, t)
    cont = ca.fabs(x) + h * sum(abs(b[i]) * Ks[i] for i in range(m)) + ca.fabs(xn)
    return ca.Function(f"schur_{scheme}_{d}_{ncol}", [F, v, c, h, r, x, xn, K, P],
                       [ca.densify(sol.T), ca.densify(Sinv.T), ca.densify(mesh.T),
                        ca.densify(ca.horzcat(top, cont))],
                       ["F", "v", "c", "h", "r", "x", "xn", "K", "P"], ["sol", "Sinv", "mesh", "noise"])


@cache
def schur_function(d: int, ncol: int, scheme: str) -> ca.Function:
    """One interval's reduced stage elimination and condensation, compiled:
    (F, v, c, h, r, x, xn, K, P) -> (sol^T, S^-T, mesh^T, noise).

    For a model with ``x = (q, s)``, ``q' = v s`` (:class:`SecondOrderStages`), ``d``
    position states and one parameter column: ``F`` (n x d m) holds the velocity rows
    of f_x at the m stages (column ``i d + r``: row ``d + r`` at stage i), ``c = P h``,
    ``r = [R | dR/dx | dR/dp]^T`` ((n + 2) x n m); ``sol = RK^-1 [R | dR/dx | dR/dp]``
    (= ``[a | B | E]``), ``S^-1`` the Schur complement's inverse (the chord's and the
    sensitivities' later solves) and ``mesh = [h Bm a | I - h Bm B | -h Bm E]``;
    with the interval's ends ``x``, ``xn``, its stages ``K`` and the period ``P``,
    ``noise`` (n x 2) holds the terms of :meth:`System.rounding_levels`: the largest
    over the stages of each state's stage-residual terms, and its continuity terms.
    """
    return compiled(_schur_graph(d, ncol, scheme))


@cache
def _schur_mapped(d: int, ncol: int, scheme: str, ntst: int) -> ca.Function:
    return schur_function(d, ncol, scheme).map(f"schur_{ntst}", "serial", ntst, [1, 8], [])


def schur_compiled(d: int, ncol: int, columns) -> bool:
    """Whether the stagewise elimination of ``d`` position states at ``ncol`` stages,
    for the parameter ``columns`` (:func:`parameter_columns`), runs in the compiled
    Schur kernel (:func:`schur_function`: one column, d ncol <= SCHUR_COMPILED_MAX)."""
    return 0 < d * ncol <= SCHUR_COMPILED_MAX and columns is not None and len(columns) == 1


class _Evaluator:
    """Zero-copy evaluation of the mapped interval function into numpy buffers."""

    def __init__(self, F: ca.Function, ntst: int, ncol: int, n: int, npar: int, condensed: bool) -> None:
        nm = n * ncol
        self.buf, self.trigger = F.buffer()
        self.x = np.zeros((ntst, n))
        self.K = np.zeros((ntst, nm))
        self.tau = np.zeros(ntst)
        self.h = np.zeros(ntst)
        self.p = np.zeros(npar)
        self.k = np.zeros(1)
        width = 2 + n + npar + nm if condensed else 1 + nm + n + npar
        self.out = np.zeros((ntst, nm, width))
        for i, a in enumerate((self.x, self.K, self.tau, self.h, self.p, self.k)):
            self.buf.set_arg(i, memoryview(a))
        self.buf.set_res(0, memoryview(self.out))
        self.mesh = None
        if condensed:
            self.mesh = np.zeros((ntst, n, 2 + n + npar))
            self.buf.set_res(1, memoryview(self.mesh))

    def __call__(self, x, K, p) -> np.ndarray:
        self.x[...] = x
        self.K[...] = K
        self.p[...] = p
        self.trigger()
        return self.out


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


#: A residual within this many times its estimated rounding level counts as
#: converged (:meth:`Linearization.at_rounding_level`).  The estimate
#: eps (|K| + P |f| + P |f_x| |X|) bounds the measured floor of the
#: distributed rod's rows to within a factor 0.5..1.3 (docs/distributed.md).
NOISE_FACTOR = 8.0

#: Within this many times its rounding level a residual has stagnated: Newton
#: is then converged when its next step is below the tolerance relative to the
#: size of each state (:meth:`Linearization.converged_step`, AUTO's EPSU test).
#: The rounding estimate misses cancellation inside f: the distributed rod's
#: shear rows compute (v'' - theta'') / (alpha2 eta^2) and floor at up to 14
#: times it (measured at Omega = 0.852).
STAGNATION_FACTOR = 1000.0


def residuals_within(R: np.ndarray, C: np.ndarray, noise: tuple[np.ndarray, np.ndarray] | None,
                     period: float, tol: float, factor: float) -> bool:
    """Every stage residual within tol P and every continuity residual within
    tol, or within ``factor`` times its rounding level ``noise`` (False
    without one): the test of :meth:`Linearization.at_rounding_level`."""
    if noise is None:
        return False
    nR, nC = noise
    return bool(np.all(np.abs(R) <= np.maximum(tol * period, factor * nR))
                and np.all(np.abs(C) <= np.maximum(tol, factor * nC)))


def step_converged(R: np.ndarray, C: np.ndarray, noise: tuple[np.ndarray, np.ndarray] | None,
                   period: float, tol: float, x: np.ndarray, dx: np.ndarray, K: np.ndarray,
                   dK: np.ndarray) -> bool:
    """Newton has converged as far as rounding allows: the residuals R, C have
    stagnated near their rounding level (:data:`STAGNATION_FACTOR`) and the
    next correction of every state and stage is below ``tol`` relative to
    that component's size over the orbit (1 + max |x_i|), as AUTO's EPSU.
    False without a rounding estimate (``noise`` None)."""
    if not residuals_within(R, C, noise, period, tol, STAGNATION_FACTOR):
        return False
    sx = 1.0 + np.abs(x).max(axis=0)
    sK = 1.0 + np.abs(K).max(axis=0)
    return bool(np.all(np.abs(dx) <= tol * sx) and np.all(np.abs(dK) <= tol * sK))


@dataclass(frozen=True)
class Linearization:
    """The condensed linearization of the collocation system at a point.

    With ``dK_j = -(a_j + B_j dx_j + E_j dp)`` the stage corrections and
    ``dx_j+1 = Phi_j dx_j + c_j + G_j dp`` the mesh recursion, the monodromy
    is ``M = Phi_N-1 ... Phi_0``.

    Attributes
    ----------
    R : (N, nm) stage residuals;  C : (N, n) continuity residuals
    a : (N, nm); B : (N, nm, n); E : (N, nm, np)
    Phi : (N, n, n); c : (N, n); G : (N, n, np)
    RK : (N, nm, nm) stage Jacobians dR/dK, or None where the stage
    elimination is structured (``stages``; :meth:`stage_solve_transposed`
    solves with RK^T either way)
    stages : SecondOrderStages or None
    noise : the rounding levels of R and C (stagewise path), or None
    """

    R: np.ndarray
    C: np.ndarray
    a: np.ndarray
    B: np.ndarray
    E: np.ndarray
    Phi: np.ndarray
    c: np.ndarray
    G: np.ndarray
    RK: np.ndarray | None

    stages: SecondOrderStages | None = field(default=None, repr=False)
    noise: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    def residual_norm(self, period: float) -> float:
        return float(max(np.abs(self.R).max() / period, np.abs(self.C).max()))

    def at_rounding_level(self, period: float, tol: float) -> bool:
        """Every residual within ``tol`` (as :meth:`residual_norm`) or, where
        its own terms are so large that rounding alone exceeds that, within
        :data:`NOISE_FACTOR` times its rounding level (``noise``, estimated on
        the stagewise path: False where it is not).

        A stiff model's residual cannot fall below the rounding of the terms
        it is made of: for the distributed rod the axial rows carry the
        foreshortening v_x^2 / (2 eta^2), about 50 for the default rod, times
        stiffness entries of order 1/(pi^2 eta), so their residual floors at
        about 1e-9 against the 1e-11 the other rows reach.  Newton has then
        converged as far as floating point allows; further iterations only
        permute the rounding.
        """
        return residuals_within(self.R, self.C, self.noise, period, tol, NOISE_FACTOR)

    def converged_step(self, period: float, tol: float, x: np.ndarray, dx: np.ndarray, K: np.ndarray,
                       dK: np.ndarray) -> bool:
        """:func:`step_converged` at this linearization's residuals (False off
        the stagewise path: no rounding estimate)."""
        return step_converged(self.R, self.C, self.noise, period, tol, x, dx, K, dK)

    def stage_solve_transposed(self, g: np.ndarray) -> np.ndarray:
        """RK^-T g per interval, g of shape (N, n m, C)."""
        if self.stages is not None:
            return self.stages.solve_transposed(g)
        return np.linalg.solve(np.transpose(self.RK, (0, 2, 1)), g)


class System:
    """The collocation system of one (model, ncol, mesh, k, scheme).

    Parameters are passed at evaluation, so one System serves a whole branch.
    ``scheme`` is "gauss" or "radau", None for the model's (:func:`collocation_scheme`).
    """

    def __init__(self, model: Model, ncol: int, mesh: Mesh, k: int = 1, scheme: str | None = None) -> None:
        self.model = model
        self.n = model.n
        self.npar = model.np
        self.ncol = ncol
        self.mesh = mesh
        self.k = int(k)
        if scheme is not None and scheme not in SCHEMES:
            raise ParameterError("scheme", scheme, "None, 'gauss' or 'radau'")
        self.scheme = collocation_scheme(model) if scheme is None else scheme
        self.c, self.A, self.b = tableau(ncol, self.scheme)
        nm = self.n * ncol
        self.condensed = nm <= CONDENSE_MAX
        self.stagewise = nm > STAGEWISE_MIN or structured(model)
        d = contract(model).position_states
        self.position_states = d if d > 0 and 2 * d == self.n and self.stagewise else 0
        if not self.stagewise:
            self.F = _mapped(model, ncol, mesh.ntst, self.condensed, self.scheme)
            self._eval = _Evaluator(self.F, mesh.ntst, ncol, self.n, self.npar, self.condensed)
            self._eval.tau[...] = mesh.tau
            self._eval.h[...] = mesh.h
            self._eval.k[...] = self.k
        # Bmat maps an interval's stacked stages to sum_i b_i K_i.
        self.Bmat = np.kron(self.b[None, :], np.eye(self.n))
        self._stage_evaluators: dict = {}
        self._value_evaluator: _ValueEvaluator | None = None
        self._schur: tuple | None = None

    @property
    def ntst(self) -> int:
        return self.mesh.ntst

    def period(self, omega: float) -> float:
        return 2.0 * math.pi * self.k / omega

    def stage_blocks(self, x: np.ndarray, K: np.ndarray, tau: np.ndarray, h: np.ndarray,
                     p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """R (J, nm), dR/dK (J, nm, nm), dR/dx (J, nm, n), dR/dp (J, nm, np) of J
        intervals with left ends tau and widths h, from the model's right-hand
        side and its derivatives at the stage points (the stagewise path).
        See :meth:`stage_evaluation` for the formulas.
        """
        R, Rx, Rp, fx, P, _ = self.stage_evaluation(x, K, tau, h, p)
        return R, self.stage_jacobian(fx, h, P), Rx, Rp

    def stage_jacobian(self, fx: np.ndarray, h: np.ndarray, P: float) -> np.ndarray:
        """dR/dK (J, nm, nm) from the stage Jacobians fx (J, m, n, n)."""
        n, m = self.n, self.ncol
        J = len(h)
        RK = np.zeros((J, m, n, m, n))
        eye = np.eye(n)
        for i in range(m):
            for l in range(m):
                RK[:, i, :, l, :] = -P * self.A[i, l] * h[:, None, None] * fx[:, i]
            RK[:, i, :, i, :] += eye
        return RK.reshape(J, m * n, m * n)

    def _stage_points(self, x: np.ndarray, K: np.ndarray, tau: np.ndarray, h: np.ndarray):
        """The stages (J, m, n), the stage states X_i = x + h sum_l a_il K_l (J, m, n) and
        the stage times in periods, tau + c_i h (J, m), of J intervals."""
        J = len(h)
        Ks = K.reshape(J, self.ncol, self.n)
        X = x[:, None, :] + h[:, None, None] * np.einsum("il,jln->jin", self.A, Ks)
        return Ks, X, tau[:, None] + self.c[None, :] * h[:, None]

    def _continuity(self, x: np.ndarray, K: np.ndarray) -> np.ndarray:
        """The continuity residuals x_j + h_j sum_i b_i K_ji - x_j+1 (N, n), periodic."""
        C = x + self.mesh.h[:, None] * (K @ self.Bmat.T)
        C[:-1] -= x[1:]
        C[-1] -= x[0]
        return C

    def stage_evaluation(self, x: np.ndarray, K: np.ndarray, tau: np.ndarray, h: np.ndarray,
                         p: np.ndarray, columns: tuple[int, ...] | None = None):
        """R (J, nm), dR/dx (J, nm, n), dR/dp (J, nm, nc), the stage Jacobians
        f_x (J, m, n, n), the period P and the stage states X (J, m, n), for J
        intervals (the stagewise path); ``columns`` selects the parameters of
        dR/dp (None: all).  R, dR/dx and dR/dp are views of :meth:`stage_rhs`'s
        one array.
        """
        rhs, fx, P, X = self.stage_rhs(x, K, tau, h, p, columns)
        n = self.n
        return rhs[:, :, 0], rhs[:, :, 1:1 + n], rhs[:, :, 1 + n:], fx, P, X

    def stage_rhs(self, x: np.ndarray, K: np.ndarray, tau: np.ndarray, h: np.ndarray,
                  p: np.ndarray, columns: tuple[int, ...] | None = None):
        """[R | dR/dx | dR/dp] (J, nm, 1 + n + nc) in one array (the right-hand
        sides of the stage elimination), the stage Jacobians f_x (J, m, n, n), the
        period P and the stage states X (J, m, n), for J intervals (the stagewise
        path); ``columns`` selects the parameters of dR/dp (None: all).

        With ``P = 2 pi k / omega``, ``t_i = P (tau + c_i h)`` and the stage
        states ``X_i = x + h sum_l a_il K_l``: ``R_i = K_i - P f(t_i, X_i, p)``,
        so ``dR_i/dK_l = delta_il I - P h a_il f_x``, ``dR_i/dx = -P f_x``,
        ``dR_i/dp = -P f_p`` and, because P and t_i depend on omega,
        ``dR_i/domega = (P/omega) f + (P^2/omega)(tau + c_i h) f_t - P f_omega``.
        """
        n, m, npar = self.n, self.ncol, self.npar
        cols = list(range(npar)) if columns is None else list(columns)
        nc = len(cols)
        J = len(h)
        omega = float(p[-1])
        P = self.period(omega)
        Ks, X, s = self._stage_points(x, K, tau, h)
        key = (J * m, columns)
        ev = self._stage_evaluators.get(key)
        if ev is None:
            ev = self._stage_evaluators[key] = stage_evaluator(self.model, J * m, columns)
        blk = ev((P * s).ravel(), X.reshape(-1, n), p).reshape(J, m, n, -1)  # (J, m, n, 2 + n + nc)
        f, fx = blk[..., 0], blk[..., 1:1 + n]
        ft = blk[..., 1 + n + nc]
        # [R | Rx | Rp] in one array (the linearization's right-hand sides, R, Rx and Rp
        # its views): -P [f | f_x | f_p], then R = K - P f and omega's column completed
        rhs = -P * blk[..., :1 + n + nc]
        rhs[..., 0] += Ks
        if npar - 1 in cols:
            rhs[..., 1 + n + cols.index(npar - 1)] += (P / omega) * f + (P * P / omega) * s[:, :, None] * ft
        return rhs.reshape(J, m * n, 1 + n + nc), fx, P, X

    def residuals(self, x: np.ndarray, K: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The stage residuals R (N, nm) and continuity residuals C (N, n) alone,
        from the model's right-hand side without its derivatives (a model with
        :func:`has_values`; the chord iterations of the continuation corrector).
        The same R and C as :meth:`linearize` (to rounding)."""
        n, m = self.n, self.ncol
        J = self.ntst
        P = self.period(float(p[-1]))
        Ks, X, s = self._stage_points(x, K, self.mesh.tau, self.mesh.h)
        ev = self._value_evaluator
        if ev is None:
            ev = self._value_evaluator = _ValueEvaluator(self.model, J * m)
        f = ev((P * s).ravel(), X.reshape(-1, n), p).reshape(J, m, n)
        return (Ks - P * f).reshape(J, m * n), self._continuity(x, K)

    def rounding_levels(self, x: np.ndarray, K: np.ndarray, R: np.ndarray, fx: np.ndarray,
                        X: np.ndarray, P: float, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Estimated rounding errors of the stage residuals (N, nm) and the
        continuity residuals (N, n).

        A stage residual is computed from terms of size |K_i| + P |f_i| +
        P |f_x| |X_i|^ (f is a sum of terms of size |f_x| |X|), with
        |X_i|^ = |x_j| + h sum_l |a_il| |K_l| the size of what the stage state is
        summed from; a continuity residual from |x_j| + h |b| |K| + |x_j+1|.
        Each state's equation gets the largest of its values over the orbit
        (its rounding propagates through the periodic coupling; a pointwise
        bound underestimated the measured floor by up to 30 where a term
        crosses zero).  Times eps.
        """
        n, m = self.n, self.ncol
        J = len(h)
        Ka = np.abs(K)
        Xa = np.abs(x)[:, None, :] + h[:, None, None] * np.einsum("il,jln->jin", np.abs(self.A),
                                                                   Ka.reshape(J, m, n))
        terms = (Ka + np.abs(K - R)).reshape(J, m, n) + P * np.einsum("jiab,jib->jia", np.abs(fx), Xa)
        eps = np.finfo(float).eps
        hb = h[:, None] * (Ka @ np.abs(self.Bmat.T))
        nC = np.abs(x) + hb + np.abs(np.roll(x, -1, axis=0))
        nR = np.broadcast_to(terms.max(axis=(0, 1)), (J, m, n)).reshape(J, m * n)
        return eps * nR, eps * np.broadcast_to(nC.max(axis=0), (J, n))

    def linearize(self, x: np.ndarray, K: np.ndarray, p: np.ndarray, columns=None) -> Linearization:
        """Evaluate residuals and the condensed linearization.

        x : (N, n) mesh states x_0..x_N-1;  K : (N, nm) stages;  p : (np,)
        columns : parameter indices whose derivatives (E, G) are needed, or
        None for all.  A structured model (:func:`parameter_columns`) then
        computes only those; the other columns of E and G are nan, so a
        consumer that reads them cannot go unnoticed.

        Raises
        ------
        numpy.linalg.LinAlgError
            A singular stage Jacobian (callers turn it into a ConvergenceError).
        """
        n, nm, npar = self.n, self.n * self.ncol, self.npar
        if self.stagewise:
            cols = parameter_columns(self.model, columns)
            h = self.mesh.h
            rhs, fx, P, X = self.stage_rhs(x, K, self.mesh.tau, h, np.asarray(p, float), cols)
            R = rhs[:, :, 0].copy()        # kept by the Linearization; rhs is not
            stages = None
            if self.position_states and schur_compiled(self.position_states, self.ncol, cols):
                return self._schur_linearization(x, K, R, rhs, fx, P, cols)
            if self.position_states:
                # the reduced elimination needs no full stage Jacobian (it would take
                # N (n m)^2 doubles, 8 MB per point of a branch for the default rod)
                RK = None
                stages = SecondOrderStages(fx, self.A, P * h, self.position_states)
                sol = stages.solve(rhs)
            else:
                RK = self.stage_jacobian(fx, h, P)
                sol = np.linalg.solve(RK, rhs)
            if not np.all(np.isfinite(sol)):
                raise np.linalg.LinAlgError("singular stage Jacobian")
            if cols is not None:
                full = np.full((len(h), nm, 1 + n + npar), np.nan)
                full[:, :, :1 + n] = sol[:, :, :1 + n]
                full[:, :, [1 + n + c for c in cols]] = sol[:, :, 1 + n:]
                sol = full
            # only a structured (stiff) model converges to a rounding floor above the
            # tolerance; the other stagewise models keep the plain residual test
            noise = self.rounding_levels(x, K, R, fx, X, P, h) if structured(self.model) else None
            return self._condensed(x, K, R, RK, sol, stages, noise)
        blk = self._eval(x, K, p)
        R = blk[:, :, 0].copy()
        if self.condensed:
            sol = blk[:, :, 1:2 + n + npar]
            if not np.all(np.isfinite(sol)):
                raise np.linalg.LinAlgError("singular stage Jacobian")
            a, B, E = sol[:, :, 0].copy(), sol[:, :, 1:1 + n].copy(), sol[:, :, 1 + n:].copy()
            RK = blk[:, :, 2 + n + npar:].copy()
            m = self._eval.mesh
            C = m[:, :, 0].copy()
            C[:-1] -= x[1:]
            C[-1] -= x[0]
            c = C - m[:, :, 1]
            Phi, G = m[:, :, 2:2 + n].copy(), m[:, :, 2 + n:].copy()
            return Linearization(R, C, a, B, E, Phi, c, G, RK)
        RK = blk[:, :, 1:1 + nm].copy()
        # Solve for [a | B | E] = RK^-1 [R | Rx | Rp] in one batched call.
        rhs = np.concatenate([blk[:, :, :1], blk[:, :, 1 + nm:]], axis=2)
        return self._condensed(x, K, R, RK, np.linalg.solve(RK, rhs))

    def _schur_linearization(self, x, K, R, rhs, fx, P, cols) -> Linearization:
        """The Linearization of the stagewise path from the compiled Schur kernel
        (:func:`schur_function`, one parameter column ``cols``): the elimination,
        the Schur complements' inverses, the mesh blocks and the terms of the
        rounding levels in one mapped call."""
        n, m, d, npar = self.n, self.ncol, self.position_states, self.npar
        J = len(self.mesh.h)
        # the kernel reads raw buffers: every input a contiguous float64 array of its own
        F = np.ascontiguousarray(fx[:, :, d:, :], dtype=float)   # (J, m, d, n): F, column-major
        h = np.ascontiguousarray(self.mesh.h, dtype=float)
        c = P * h
        r = np.ascontiguousarray(rhs, dtype=float)
        sol = np.empty((J, n * m, n + 2))
        Sinv = np.empty((J, d * m, d * m))
        mesh = np.empty((J, n, n + 2))
        terms = np.empty((J, 2, n))
        xc = np.ascontiguousarray(x, dtype=float)
        xn = np.roll(xc, -1, axis=0)
        Kc = np.ascontiguousarray(K, dtype=float)
        Pv = np.array([P], dtype=float)
        # q' = v s checked on the first linearization; Sinv is filled below
        stages = InvertedStages(fx, self.A, c, d, Sinv, check=self._schur is None)
        kernel = self._schur
        if kernel is None:
            kernel = self._schur = _schur_mapped(d, m, self.scheme, J).buffer()
        buf, trigger = kernel
        for i, a in enumerate((F, stages.v, c, h, r, xc, xn, Kc, Pv)):
            buf.set_arg(i, memoryview(a))
        for i, a in enumerate((sol, Sinv, mesh, terms)):
            buf.set_res(i, memoryview(a))
        trigger()
        if not (np.all(np.isfinite(sol)) and np.all(np.isfinite(Sinv))):
            raise np.linalg.LinAlgError("singular stage Jacobian")
        E = np.full((J, n * m, npar), np.nan)
        E[:, :, cols[0]] = sol[:, :, 1 + n]
        G = np.full((J, n, npar), np.nan)
        G[:, :, cols[0]] = mesh[:, :, 1 + n]
        C = self._continuity(x, K)
        noise = None
        if structured(self.model):
            # System.rounding_levels from the kernel's terms
            eps = np.finfo(float).eps
            top = terms[:, 0].max(axis=0)
            noise = (eps * np.broadcast_to(np.tile(top, m), (J, n * m)),
                     eps * np.broadcast_to(terms[:, 1].max(axis=0), (J, n)))
        return Linearization(R, C, sol[:, :, 0], sol[:, :, 1:1 + n], E, mesh[:, :, 1:1 + n],
                             C - mesh[:, :, 0], G, None, stages, noise)

    def _condensed(self, x, K, R, RK, sol, stages: SecondOrderStages | None = None,
                   noise: tuple | None = None) -> Linearization:
        """The Linearization from the stage elimination ``sol = RK^-1 [R | Rx | Rp]``."""
        n = self.n
        a, B, E = sol[:, :, 0], sol[:, :, 1:1 + n], sol[:, :, 1 + n:]
        h = self.mesh.h
        C = self._continuity(x, K)
        # h sum_i b_i B_i: the weighted sum of the stage blocks (Bmat's kron
        # structure, not a product with its zeros)
        m = self.ncol
        J = len(h)
        Phi = np.eye(n)[None] - h[:, None, None] * np.einsum("i,jiab->jab", self.b, B.reshape(J, m, n, n))
        c = C - h[:, None] * (a @ self.Bmat.T)
        G = -h[:, None, None] * np.einsum("i,jiap->jap", self.b, E.reshape(J, m, n, -1))
        return Linearization(R, C, a, B, E, Phi, c, G, RK, stages, noise)

    def newton_step(self, lin: Linearization):
        """Solve the condensed Newton system for (dx, dK) at fixed parameters.

        Returns dx (N, n), dK (N, nm) and the monodromy M.
        """
        Ps, qs = floquet.affine_prefix(lin.Phi, lin.c)
        M = Ps[-1]
        dx0 = np.linalg.solve(np.eye(self.n) - M, qs[-1])
        dx = (Ps[:-1] @ dx0) + qs[:-1]
        dK = -(lin.a + np.einsum("jab,jb->ja", lin.B, dx))
        return dx, dK, M

    @single_threaded
    def refine_interval(self, j: int, xj: np.ndarray, Kguess, p: np.ndarray, nsub: int,
                        tol: float = 1e-13):
        """Re-integrate interval j with nsub Gauss sub-steps from x_j.

        The mesh value x_j is superconvergent (error O(h^2m)) but the
        polynomial inside an interval is only O(h^(m+1)); sub-stepping from
        x_j makes interior values about as accurate as the mesh values.  Used
        to locate max |y| to the accuracy of the multipliers.

        Returns the sub-mesh left ends (tau), widths, states (nsub+1, n) and
        stages (nsub, nm).
        """
        fun = None if self.stagewise else interval_function(self.model, self.ncol, self.scheme)
        hs = self.mesh.h[j] / nsub
        taus = self.mesh.tau[j] + hs * np.arange(nsub)
        n, nm = self.n, self.n * self.ncol
        xs = np.empty((nsub + 1, n))
        Ks = np.empty((nsub, nm))
        xs[0] = xj
        for i in range(nsub):
            K = np.asarray(Kguess(taus[i], hs)).ravel()
            for _ in range(20):
                floor = 0.0
                if fun is None:
                    hh, xi, Ki = np.array([hs]), xs[i][None], K[None]
                    cols = parameter_columns(self.model, (self.npar - 1,))
                    Rb, _, _, fx, P, X = self.stage_evaluation(xi, Ki, taus[i:i + 1], hh, p, cols)
                    R = Rb[0]
                    # a stiff model's stages converge to their rounding level (NOISE_FACTOR)
                    if structured(self.model):
                        floor = NOISE_FACTOR * float(self.rounding_levels(xi, Ki, Rb, fx, X, P, hh)[0].max())
                else:
                    blk = np.asarray(fun(xs[i], K, taus[i], hs, p, self.k)).T
                    R = blk[:, 0]
                if np.abs(R).max() < max(tol * max(1.0, np.abs(K).max()), floor):
                    break
                if fun is not None:
                    K = K - np.linalg.solve(blk[:, 1:1 + nm], R)
                elif self.position_states:
                    # the reduced elimination (the Schur complement of the velocity
                    # stages: a quarter of the unknowns of the stage Jacobian)
                    st = SecondOrderStages(fx, self.A, P * hh, self.position_states)
                    K = K - st.solve_vector(R[None])[0]
                else:
                    K = K - np.linalg.solve(self.stage_jacobian(fx, hh, P)[0], R)
            else:
                raise ConvergenceError("sub-step refinement did not converge", 20,
                                       [float(np.abs(R).max())])
            Ks[i] = K
            xs[i + 1] = xs[i] + hs * (self.Bmat @ K)
        return taus, np.full(nsub, hs), xs, Ks


def collocation_system(model: Model, ncol: int, ntst: int, k: int, scheme: str | None = None) -> System:
    """The cached collocation System of a model on a uniform mesh; ``scheme`` None: the
    model's (as ``CollocationOptions.scheme``)."""
    return _collocation_system(model, ncol, ntst, k, collocation_scheme(model) if scheme is None else scheme)


@lru_cache(maxsize=128)
def _collocation_system(model: Model, ncol: int, ntst: int, k: int, scheme: str) -> System:
    return System(model, ncol, Mesh.uniform(ntst), k, scheme)


# ---------------------------------------------------------------------------
# The result
# ---------------------------------------------------------------------------


def output_weights(model: Model, component: int | None = None, mode: int | None = None) -> np.ndarray:
    """Weights w of the scalar signal ``w @ x``: the model's primary output,
    state ``component``, or modal coordinate ``mode`` (models with modes)."""
    if component is not None and mode is not None:
        raise ParameterError("component", component, "not given together with mode")
    if component is not None:
        i = check_int("component", component, 0, model.n - 1)
        w = np.zeros(model.n)
        w[i] = 1.0
        return w
    if mode is not None:
        fn = contract(model).mode_weights
        if fn is None:
            raise ParameterError("mode", mode, f"not available: model {model.name!r} has no modes "
                                 "(use component=i)")
        return fn(mode)
    return model.output


class OrbitStart(StrEnum):
    """The start from which :func:`periodic_orbit` reached an orbit (``PeriodicOrbit.start``).

    ``GUESS``: the caller's orbit; the cold starts, tried in this order: ``MODEL`` (the
    model's own guess, the rod: the linear response, or rest), ``HOMOTOPY`` (the model's
    ``cold_homotopy`` values continued to the configured ones), ``RAMP`` (continuation in
    omega from speeds below and above), ``SIMULATION`` (the last period of a long
    simulation); ``NONE``: an orbit not made by :func:`periodic_orbit` (a branch's point).
    """

    GUESS = "guess"
    MODEL = "model"
    HOMOTOPY = "homotopy"
    RAMP = "ramp"
    SIMULATION = "simulation"
    NONE = "none"


@dataclass(frozen=True)
class PeriodicOrbit:
    """A periodic steady state of a forced model on its collocation mesh.

    Attributes
    ----------
    design : Design or Configured
        The configured system (a rod :class:`~cranksynth.Design` or
        ``model.at(...)``).
    omega : float
        Forcing frequency (the rod's frequency ratio Omega).
    k : int
        Period multiple: the orbit has period ``k 2 pi / Omega`` (1 for the
        ordinary response, 2 on period-doubled branches).
    period : float
        ``k 2 pi / Omega`` in dimensionless time.
    mesh_x : (N+1, n) ndarray
        States at the mesh points tau_j (x_N = x_0); also :attr:`x`.
    stages : (N, ncol, n) ndarray
        Stage slopes dx/dtau at the Gauss points of each interval.
    t, v, vdot : ndarray
        Dense samples over one period of the primary output ``y`` (the rod:
        mid-span deflection v and its rate) for plotting.
    monodromy : (n, n) ndarray
        Monodromy matrix of the discretization (condensed collocation Jacobian).
    multipliers : (n,) complex ndarray
        Floquet multipliers, sorted by decreasing modulus.
    stable : bool
        All multipliers strictly inside the unit circle.
    amplitude : float
        max |y| over the period, computed on first access: located on the
        collocation polynomial, then refined by Gauss sub-steps from the
        (superconvergent) mesh state, so it is as accurate as the multipliers.
    amplitude_fast : float
        max |y| on the collocation polynomial itself (error O(h^(ncol+1));
        what branches store for plotting).
    norm : float
        RMS of y over the period, sqrt((1/P) int y^2 dt).
    iterations : int
        Newton iterations used.
    residuals : tuple of float
        Residual norm history.
    options : CollocationOptions
    start : OrbitStart
        The start the orbit was reached from.  A cold solve returns the first stable
        orbit of its starts, so an unstable orbit from a cold start means that no start
        reached a stable one (:func:`periodic_orbit`).
    """

    design: object
    omega: float
    k: int
    period: float
    mesh_tau: np.ndarray = field(repr=False)
    mesh_h: np.ndarray = field(repr=False)
    mesh_x: np.ndarray = field(repr=False)
    stages: np.ndarray = field(repr=False)
    monodromy: np.ndarray = field(repr=False)
    multipliers: np.ndarray
    stable: bool
    amplitude_fast: float
    norm: float
    iterations: int
    residuals: tuple = field(repr=False)
    options: CollocationOptions = field(repr=False)
    start: OrbitStart = OrbitStart.NONE

    @property
    def model(self) -> Model:
        return self.design.model

    @cached_property
    def _dense(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ns = self.options.samples_per_interval
        s = np.arange(ns) / ns
        W = integrated_basis(self.ncol, tuple(s), self.scheme)           # (ns, m)
        X = self.mesh_x[:-1, None, :] + self.mesh_h[:, None, None] * np.einsum(
            "qm,jmn->jqn", W, self.stages)
        L = lagrange_values(self.nodes, s)                                # (ns, m)
        dX = np.einsum("qm,jmn->jqn", L, self.stages) / self.period      # dx/dt on the polynomial
        tau = (self.mesh_tau[:, None] + s[None, :] * self.mesh_h[:, None]).ravel()
        X = np.vstack([X.reshape(-1, self.n), self.mesh_x[-1]])
        dX = np.vstack([dX.reshape(-1, self.n), dX.reshape(-1, self.n)[:1]])
        return np.append(tau, 1.0) * self.period, X, dX

    @cached_property
    def amplitude(self) -> float:
        return refined_amplitude(self)

    @property
    def n(self) -> int:
        """State dimension."""
        return self.mesh_x.shape[1]

    @property
    def x(self) -> np.ndarray:
        """Mesh states (N+1, n), x_N = x_0."""
        return self.mesh_x

    @property
    def t(self) -> np.ndarray:
        """Dense sample times over one period (samples_per_interval per interval)."""
        return self._dense[0]

    @property
    def v(self) -> np.ndarray:
        """The primary output y = output @ x at :attr:`t` (the rod: mid-span deflection v)."""
        return self._dense[1] @ self.model.output

    @property
    def vdot(self) -> np.ndarray:
        """The rate of the primary output at :attr:`t` (the rod: the velocity state)."""
        rate = contract(self.model).output_rate
        if rate is not None:
            return self._dense[1] @ rate
        return self._dense[2] @ self.model.output

    @property
    def ntst(self) -> int:
        return len(self.mesh_h)

    @property
    def ncol(self) -> int:
        return self.stages.shape[1]

    @property
    def scheme(self) -> str:
        """The collocation points ("gauss" or "radau": the options', else the model's)."""
        return collocation_scheme(self.model, self.options)

    @property
    def nodes(self) -> np.ndarray:
        """The collocation nodes c (ncol,) in [0, 1] of each interval."""
        return tableau(self.ncol, self.scheme)[0]

    @property
    def x0(self) -> np.ndarray:
        """State at t = 0."""
        return self.mesh_x[0].copy()

    @property
    def spectral_radius(self) -> float:
        return float(np.abs(self.multipliers).max())

    def _eval_intervals(self, j: np.ndarray, s: np.ndarray) -> np.ndarray:
        W = integrated_lagrange(self.nodes, s)              # (q, m), arbitrary s
        Kj = self.stages[j]                                 # (q, m, n)
        return self.mesh_x[j] + self.mesh_h[j][:, None] * np.einsum("qm,qmn->qn", W, Kj)

    def locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Interval index j and local coordinate s in [0, 1) of times t."""
        tau = np.mod(np.asarray(t, float) / self.period, 1.0)
        edges = np.append(self.mesh_tau, 1.0)
        j = np.clip(np.searchsorted(edges, tau, side="right") - 1, 0, self.ntst - 1)
        s = (tau - self.mesh_tau[j]) / self.mesh_h[j]
        return j, s

    def state(self, t: float | np.ndarray) -> np.ndarray:
        """State at times t (periodically extended); shape (..., n)."""
        t = np.asarray(t, float)
        j, s = self.locate(t.ravel())
        return self._eval_intervals(j, s).reshape(t.shape + (self.n,))

    __call__ = state

    def stage_rate(self, t: np.ndarray) -> np.ndarray:
        """dx/dt on the collocation polynomial at times t, shape (len(t), n)."""
        t = np.asarray(t, float).ravel()
        j, s = self.locate(t)
        L = lagrange_values(self.nodes, s)
        return np.einsum("qm,qmn->qn", L, self.stages[j]) / self.period

    def deflection(self, x: float | np.ndarray, t: float | np.ndarray | None = None,
                   derivative: int = 0) -> np.ndarray:
        """The rod's shape: v(x, t) over the span (``derivative`` 1: the slope
        v_x, 2: the curvature v_xx), dimensionless (over L, x in [0, 1]).

        Parameters
        ----------
        x : float or array
            Positions along the rod, in [0, 1].
        t : float or array, optional
            Times (default: the dense samples :attr:`t`).

        Returns
        -------
        ndarray, shape (len(t), len(x))

        Raises
        ------
        ParameterError
            The model has no spatial shape (a user's ForcedODE).
        """
        W = _shape_weights(self.model)(np.atleast_1d(np.asarray(x, float)), derivative)   # (len(x), n)
        X = self._dense[1] if t is None else self.state(np.atleast_1d(np.asarray(t, float)))
        return X @ W.T

    @cached_property
    def span_amplitude(self) -> float:
        """max |v(x, t)| over the span and the period (a rod with a shape): the
        largest deflection anywhere, not only at mid-span (where the even modes
        have a node); as accurate as :attr:`amplitude` (:func:`span_extreme`)."""
        return span_extreme(self, 0)[0]

    def harmonics(self, kmax: int, component: int | None = None,
                  mode: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Amplitudes 2|c_n| and phases arg(c_n) of a signal for n = 0..kmax.

        The signal is the primary output (default), state ``component`` or
        modal coordinate ``mode``.  ``c_n = (1/P) int_0^P y(t) exp(-i n 2 pi t
        / P) dt`` with P the orbit's period, so n counts multiples of the
        orbit's base frequency (``Omega / k``).  The integral is
        :func:`harmonic_weights` (the package's one harmonic quadrature) on
        the collocation polynomial of the model's scheme.  The n = 0 entry is
        the mean |c_0| (not doubled).
        """
        kmax = check_int("kmax", kmax, 0)
        w = output_weights(self.model, component, mode)
        A, B = harmonic_weights(self.mesh_tau, self.mesh_h, self.ncol, kmax, self.scheme)
        cn = A @ (self.mesh_x[:-1] @ w) + np.einsum("knm,nm->k", B, self.stages @ w)
        amp = 2 * np.abs(cn)
        amp[0] = abs(cn[0].real)
        return amp, np.angle(cn)

    def harmonic(self, n: int, component: int | None = None, mode: int | None = None) -> float:
        """Amplitude 2|c_n| of the n-th harmonic of the base frequency Omega/k
        (of the primary output, state ``component`` or modal coordinate ``mode``)."""
        return float(self.harmonics(n, component, mode)[0][n])

    def as_dict(self) -> dict:
        return {
            "design": self.design.as_dict(), "omega": self.omega, "k": self.k,
            "period": self.period, "amplitude": self.amplitude, "norm": self.norm,
            "amplitude_fast": self.amplitude_fast,
            "stable": bool(self.stable), "multipliers": self.multipliers,
            "spectral_radius": self.spectral_radius, "ntst": self.ntst, "ncol": self.ncol,
            "iterations": self.iterations, "x0": self.x0,
            "harmonics": self.harmonics(6)[0],
        }


@lru_cache(maxsize=64)
def _harmonic_quadrature(ncol: int, kmax: int, scheme: str, tau: bytes,
                         h: bytes) -> tuple[np.ndarray, np.ndarray]:
    tau_, h_ = np.frombuffer(tau), np.frombuffer(h)
    nq = ncol + 8 + int(math.ceil(2 * kmax / len(h_)))
    s, wq, W = gauss_rule(ncol, nq, scheme)
    t = tau_[:, None] + s[None, :] * h_[:, None]                                     # (N, q)
    E = np.exp(-2j * np.pi * np.arange(kmax + 1)[:, None, None] * t[None]) * (wq[None, None, :]
                                                                             * h_[None, :, None])
    A, B = E.sum(axis=2), h_[None, :, None] * (E @ W)                                # (k, N), (k, N, m)
    # shared by every caller of one mesh: read-only so that none can change another's
    A.setflags(write=False)
    B.setflags(write=False)
    return A, B


def harmonic_weights(mesh_tau: np.ndarray, mesh_h: np.ndarray, ncol: int, kmax: int,
                     scheme: str = "gauss") -> tuple[np.ndarray, np.ndarray]:
    """The harmonic quadrature of a periodic orbit as weights on its mesh values and stages.

    The Fourier coefficients ``c_n = int_0^1 y(tau) exp(-2 pi i n tau) dtau``
    (tau = t / P) of a signal y on the collocation polynomial of ``scheme``
    are ``c_n = A[n] @ y_j + sum_jl B[n, j, l] K_jl`` with ``y_j`` the signal
    at the mesh points and ``K_jl`` its stage derivatives (over tau).  The
    integral is a Gauss rule with ncol + 8 + 2 kmax / ntst points per
    interval: exact for the polynomial part and far below the discretization
    error for the exponential.  :meth:`PeriodicOrbit.harmonics`, the sweep's
    ``orbit`` task and the harmonic sensitivities all use these weights
    (cached per mesh, so a chunk of orbits on one mesh costs two small
    products each).

    Parameters
    ----------
    mesh_tau, mesh_h : (N,) ndarray
        Interval starts and lengths in tau in [0, 1].
    ncol : int
        Collocation points per interval.
    kmax : int
        Highest harmonic, >= 0.
    scheme : {"gauss", "radau"}
        The orbit's collocation scheme (:func:`collocation_scheme`: the options', else the model's).

    Returns
    -------
    A : (kmax + 1, N) complex ndarray, read-only
    B : (kmax + 1, N, ncol) complex ndarray, read-only
    """
    return _harmonic_quadrature(int(ncol), int(kmax), scheme, np.ascontiguousarray(mesh_tau, float).tobytes(),
                                np.ascontiguousarray(mesh_h, float).tobytes())


# ---------------------------------------------------------------------------
# Amplitude and norm on the collocation polynomial
# ---------------------------------------------------------------------------


def orbit_amplitude(mesh: Mesh, x: np.ndarray, K: np.ndarray, ncol: int,
                    w: np.ndarray, scheme: str = "gauss") -> tuple[float, float]:
    """max |y| and the RMS norm of y = w @ x, on the collocation polynomial
    (of the collocation ``scheme``).

    The extreme is bracketed by dense samples, then refined by Newton on
    y'(s) = 0 within the interval (y is a polynomial of degree ncol there).
    """
    N = mesh.ntst
    K0 = K.reshape(N, ncol, -1) @ w
    x0 = x @ w
    ns = 4 * ncol
    W = integrated_basis(ncol, tuple(np.arange(ns + 1) / ns), scheme)
    V = x0[:, None] + mesh.h[:, None] * (K0 @ W.T)                     # (N, ns+1)
    amp = float(np.abs(V).max())
    coef = basis_coefficients(ncol, scheme)                           # L_l, highest first
    for sign, idx in ((1.0, int(np.argmax(V))), (-1.0, int(np.argmin(V)))):
        j, q = divmod(idx, ns + 1)
        _, val = polynomial_extreme(x0[j], mesh.h[j], K0[j], coef, q / ns, sign)
        amp = max(amp, abs(val))
    s, wq, Wg = gauss_rule(ncol, ncol + 2, scheme)   # y^2 has degree 2 ncol: exact
    Vg = x0[:, None] + mesh.h[:, None] * (K0 @ Wg.T)
    norm = math.sqrt(float(np.sum(mesh.h[:, None] * wq[None, :] * Vg**2)))
    return amp, norm


def _horner(c: list[float], x: float) -> float:
    # the same operations as numpy.polyval, without its per-call overhead
    y = 0.0
    for ci in c:
        y = y * x + ci
    return y


def polynomial_extreme(x0v: float, h: float, K0: np.ndarray, coef: np.ndarray, s0: float,
                       sign: float) -> tuple[float, float]:
    """Newton on y'(s) = 0 for one interval's polynomial; returns (s, y(s))."""
    dpoly = h * (K0 @ coef)
    vpoly = np.polyint(dpoly)
    ddpoly = np.polyder(dpoly)
    dl, ddl = dpoly.tolist(), ddpoly.tolist()
    sj = float(s0)
    for _ in range(30):
        d2 = _horner(ddl, sj)
        if d2 == 0.0:
            break
        step = _horner(dl, sj) / d2
        sj -= step
        if abs(step) < 1e-15:
            break
    if not 0.0 <= sj <= 1.0:
        grid = np.linspace(0.0, 1.0, 65)
        vals = sign * np.polyval(vpoly, grid)
        sj = grid[int(np.argmax(vals))]
    vl = vpoly.tolist()
    return sj, x0v + _horner(vl, sj) - _horner(vl, 0.0)


def refined_extreme(orbit: PeriodicOrbit, w: np.ndarray, nsub: int = 4,
                    refinements: dict | None = None) -> tuple[float, float]:
    """max over the period of |w @ x(t)| and where, as accurate as ``orbit.amplitude``.

    The same procedure as the orbit's amplitude (the extreme bracketed on the
    collocation polynomial, then the interval re-integrated with ``nsub``
    Gauss sub-steps from its superconvergent mesh state and the extreme of the
    sub-step polynomial located by Newton), for any output weights ``w``.

    ``refinements``: a dict kept by the caller for this one orbit, in which the
    re-integrated intervals are stored and looked up (keyed by interval and
    ``nsub``): the re-integration does not depend on ``w``, so the many weights of
    a search over the span (:func:`span_extreme`) and several outputs of one orbit
    share it, with the same numbers as without it.  None: nothing is kept.

    Returns
    -------
    (value, t) : the maximum of |w @ x| and its time.
    """
    w = np.asarray(w, float).ravel()
    system = collocation_system(orbit.model, orbit.ncol, orbit.ntst, orbit.k, orbit.scheme)
    p = np.asarray(orbit.design.vector(orbit.omega), float)
    c = orbit.nodes
    coef = basis_coefficients(orbit.ncol, orbit.scheme)
    N, ns = orbit.ntst, 4 * orbit.ncol
    W = integrated_basis(orbit.ncol, tuple(np.arange(ns + 1) / ns), orbit.scheme)
    K0 = orbit.stages @ w
    V = (orbit.mesh_x[:-1] @ w)[:, None] + orbit.mesh_h[:, None] * (K0 @ W.T)

    def kguess(tau, hs):
        ts = (tau + c * hs) * orbit.period
        j, s = orbit.locate(ts)
        L = lagrange_values(c, s)
        return np.einsum("qm,qmn->qn", L, orbit.stages[j]).ravel()

    best, t_best = 0.0, 0.0
    for sign in (1.0, -1.0):
        idx = int(np.argmax(sign * V))
        j0, q = divmod(idx, ns + 1)
        # the extreme may sit just across an interval boundary: try the neighbours
        cands = {j0} | ({(j0 - 1) % N} if q <= 1 else set()) | ({(j0 + 1) % N} if q >= ns - 1 else set())
        for j in cands:
            done = None if refinements is None else refinements.get((j, nsub))
            if done is None:
                done = system.refine_interval(j, orbit.mesh_x[j], kguess, p, nsub)
                if refinements is not None:
                    refinements[(j, nsub)] = done
            taus, hs, xs, Ks = done
            Ks0 = Ks.reshape(nsub, orbit.ncol, -1) @ w
            Vs = (xs[:-1] @ w)[:, None] + hs[:, None] * (Ks0 @ W.T)
            i0, qq = divmod(int(np.argmax(sign * Vs)), ns + 1)
            # a sample at a sub-step end is shared with the neighbouring sub-step,
            # where the extreme may lie (the first of the tied samples is picked)
            subs = {i0} | ({i0 - 1} if qq == 0 and i0 > 0 else set()) | (
                {i0 + 1} if qq == ns and i0 < nsub - 1 else set())
            found = [(i, *polynomial_extreme(xs[i] @ w, hs[i], Ks0[i], coef,
                                             qq / ns if i == i0 else (1.0 if i < i0 else 0.0), sign))
                     for i in subs]
            i, s_at, val = max(found, key=lambda f: abs(f[2]))
            for v_, tau in ((abs(val), taus[i] + s_at * hs[i]),
                            (float(np.abs(Vs).max()), None)):
                if v_ > best:
                    best = v_
                    if tau is None:
                        ii, q2 = divmod(int(np.argmax(np.abs(Vs))), ns + 1)
                        tau = taus[ii] + q2 / ns * hs[ii]
                    t_best = float(tau * orbit.period)
    return float(best), t_best


def refined_amplitude(orb: PeriodicOrbit, nsub: int = 4) -> float:
    """max |y| of the primary output, accurate to the mesh values' superconvergent order."""
    return refined_extreme(orb, orb.model.output, nsub)[0]


def _shape_weights(model: Model):
    fn = contract(model).shape_weights
    if fn is None:
        raise ParameterError("model", model.name, "a model with a spatial shape "
                             "(shape_weights(x, derivative)): this one has none")
    return fn


def span_extreme(orbit: PeriodicOrbit, derivative: int = 0, nx: int = 41,
                 refinements: dict | None = None) -> tuple[float, float, float]:
    """max over x in [0, 1] and t of |shape_weights(x, derivative) @ x(t)|: (value, x, t),
    for a model with a spatial shape (``model.shape_weights``).

    The span is scanned on ``nx`` points with the dense samples, then the best
    position is refined by a bounded scalar search of the refined extreme.
    ``refinements``: the orbit's store of re-integrated intervals, shared by every
    evaluation of the search (:func:`refined_extreme`); None: a store of this call's own.
    """
    from scipy.optimize import minimize_scalar

    refinements = {} if refinements is None else refinements

    model = orbit.model
    shape = _shape_weights(model)
    xs = np.linspace(0.0, 1.0, nx)
    ts = orbit.t
    F = np.abs(orbit.state(ts) @ shape(xs, derivative).T)
    i = int(np.argmax(F.max(axis=0)))

    def value(xv: float) -> float:
        return refined_extreme(orbit, shape([xv], derivative)[0], refinements=refinements)[0]

    lo, hi = xs[max(i - 1, 0)], xs[min(i + 1, nx - 1)]
    res = minimize_scalar(lambda xv: -value(xv), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-9})
    cands = [(value(xs[i]), xs[i]), (-res.fun, float(res.x))]
    best, xb = max(cands)
    return best, float(xb), refined_extreme(orbit, shape([xb], derivative)[0], refinements=refinements)[1]


# ---------------------------------------------------------------------------
# Guesses
# ---------------------------------------------------------------------------


def _nodes(system: System, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """Mesh times (N,) and stage times (N, m) of one period."""
    P = system.period(omega)
    tau = system.mesh.tau
    return P * tau, P * (tau[:, None] + system.c[None, :] * system.mesh.h[:, None])


def guess_from_function(system: System, omega: float, fun, dfun):
    """Mesh states and stages from callables x(t) and x'(t) (arrays (.., n))."""
    P = system.period(omega)
    t, ts = _nodes(system, omega)
    x = fun(t)
    K = P * dfun(ts.ravel()).reshape(system.ntst, -1)
    return x, K


def _model_guess(system: System, cfg, omega: float):
    """The model's own guess (the rod: the linear response (4.24)); None if it has none."""
    p = np.asarray(cfg.vector(omega), float)
    t, ts = _nodes(system, omega)
    g = system.model.guess(p, omega, t)
    if g is None:
        return None
    x = g[0]
    K = system.period(omega) * system.model.guess(p, omega, ts.ravel())[1].reshape(system.ntst, -1)
    return np.asarray(x, float), K


def _zero_guess(system: System):
    return np.zeros((system.ntst, system.n)), np.zeros((system.ntst, system.n * system.ncol))


def guess_from_orbit(system: System, orbit: PeriodicOrbit, omega: float):
    """Reuse an orbit as a guess (same mesh: as is; else interpolated)."""
    if orbit.k != system.k:
        raise ParameterError("guess", f"orbit with k={orbit.k}", f"an orbit with k={system.k}")
    if orbit.n != system.n:
        raise ParameterError("guess", f"orbit with {orbit.n} states", f"an orbit with {system.n} states")
    if (orbit.ntst == system.ntst and orbit.ncol == system.ncol
            and np.allclose(orbit.mesh_h, system.mesh.h)):
        return orbit.mesh_x[:-1].copy(), orbit.stages.reshape(orbit.ntst, -1).copy()
    # Different mesh: evaluate in phase (tau), so an orbit at
    # a neighbouring Omega maps onto the same forcing phase.
    scale = orbit.period / system.period(omega)

    def fun(t):
        return orbit.state(np.asarray(t) * scale)

    def dfun(t):
        # the derivative of the guess in the new time is the old one times scale
        return orbit.stage_rate(np.asarray(t) * scale) * scale

    return guess_from_function(system, omega, fun, dfun)


#: Forcing periods the simulation start integrates between its divergence checks.
SIMULATION_BLOCK = 10

#: Growth of the largest |output| over its first block that means the simulation
#: start diverges (a response building up from rest grows at most linearly).
SIMULATION_GROWTH = 1e3


def _simulation_guess(system: System, cfg, omega: float, periods: int = 60):
    """The last period of a long simulation from the model's guess (or rest).

    Used where the other starts fail (near resonance at larger xi): the
    simulation settles on the stable response that a physical rod would show.
    It is checked every :data:`SIMULATION_BLOCK` periods and given up once
    the output passes the model's ``output_bound`` or grows
    :data:`SIMULATION_GROWTH` times beyond its first block: a diverging
    solution otherwise takes CVODES ever smaller steps (seconds) before it
    fails anyway.
    """
    from cranksynth.core.simulate import first_line, grid_integrator, state_at_nodes

    model = system.model
    p = np.asarray(cfg.vector(omega), float)
    g = model.guess(p, omega, np.zeros(1))
    x = np.zeros(system.n) if g is None else np.asarray(g[0][0], float)
    # the forcing's own period (two revolutions for a four-stroke slider force), so that
    # the simulation ends at a time where the orbit's phase starts
    Pf = 2 * math.pi * model.forcing_revolutions / omega
    mu = getattr(cfg, "mu2", None)
    # Enough forcing periods for transients to decay by ~exp(-12) at rate mu2:
    # Newton then converges from there in a few iterations.
    rate = max(float(mu), 1e-3) if mu is not None else 0.02
    n_per = min(4000, max(periods, int(math.ceil(12.0 / rate / Pf))))
    F = grid_integrator(model, 1e-9, 1e-12, 100000, tuple(np.arange(4 * SIMULATION_BLOCK + 1) * (Pf / 4)))
    bound = contract(model).output_bound
    done, first = 0, 0.0
    while done < n_per:
        try:
            xs = np.asarray(F(x0=np.concatenate([x, [done * Pf]]), p=p)["xf"])[:system.n]
        except RuntimeError as exc:
            raise ConvergenceError(f"CVODES failed between {done} and "
                                   f"{done + SIMULATION_BLOCK} periods: {first_line(exc)}") from None
        done += SIMULATION_BLOCK
        x = xs[:, -1]
        peak = float(np.max(np.abs(model.output @ xs)))
        first = first or peak
        if not np.all(np.isfinite(xs)) or peak > bound or (first > 0 and peak > SIMULATION_GROWTH * first):
            raise ConvergenceError(f"diverges: max |output| {peak:.3g} in periods "
                                   f"{done - SIMULATION_BLOCK}..{done} (first {SIMULATION_BLOCK}: "
                                   f"{first:.3g}, the model's bound {bound:g})")
    t, ts = _nodes(system, omega)
    nodes = np.concatenate([t, ts.ravel()])
    states, rates = state_at_nodes(cfg, omega, x, done * Pf, nodes)
    N = system.ntst
    return states[:N], system.period(omega) * rates[N:].reshape(N, -1)


def _omega_tangent(system: System, lin: Linearization) -> tuple[np.ndarray, np.ndarray]:
    """d(x, K)/d omega at a converged solution (implicit function theorem on
    the condensed system: dx_j+1 = Phi_j dx_j + G_j d omega, dx_N = dx_0)."""
    g = lin.G[:, :, -1]
    Ps, q = floquet.affine_prefix(lin.Phi, g)
    dx0 = np.linalg.solve(np.eye(system.n) - Ps[-1], q[-1])
    dx = Ps[:-1] @ dx0 + q[:-1]
    dK = -(np.einsum("jab,jb->ja", lin.B, dx) + lin.E[:, :, -1])
    return dx, dK


#: Start speeds of the ramp, as factors of the target, per side: below it
#: first (the branch a run-up follows), then above (beyond a fold that bends
#: the branch back, the part above the fold is reached from higher speeds).
#: The second factor of a side is tried only if the first's start fails.
RAMP_SIDES = ((0.9, 0.7), (1.15, 1.5))

#: Largest relative change of the orbit the ramp's predictor may make in one step.
RAMP_CHANGE = 0.5


class _Side:
    """One side of the ramp: a converged orbit at w, marching to the target."""

    def __init__(self, x, K, lin, w: float, omega: float) -> None:
        self.x, self.K, self.lin, self.w = x, K, lin, w
        self.step = omega - w
        # a step this much smaller than the distance means a fold is in the way
        self.smallest = abs(omega - w) / 50.0
        self.failed = 0
        self.fold: tuple[float, float] | None = None
        self.alive = True

    def fold_ahead(self, lin: Linearization, w: float, omega: float) -> bool:
        """A fold between w and the target.  A real multiplier approaches +1
        at a fold, its distance d = 1 - lambda vanishing like the square root
        of the distance in omega, so d^2 extrapolates linearly to the fold.  (A
        complex pair must first become real: no fold is near while there is
        none.)"""
        mu = floquet.multipliers(floquet.monodromy(lin.Phi))
        real = mu.real[(np.abs(mu.imag) <= 1e-12 * np.abs(mu)) & (mu.real < 1.0)]
        d2 = float((1.0 - real.max()) ** 2) if real.size else math.inf
        ahead = False
        if self.fold is not None and d2 < self.fold[1]:
            w_f = w + d2 * (w - self.fold[0]) / (self.fold[1] - d2)
            ahead = (w_f - w) * (omega - w_f) > 0
        self.fold = (w, d2)
        return ahead


def _ramp(system: System, cfg, omega: float, opts: CollocationOptions, max_solves: int = 40):
    """Natural continuation in omega to the target from speeds where the
    model's own start converges (its linear response is poor only near
    resonance), one from below and one from above, advanced in turn:
    tangent predictor, Newton corrector, step halved on failure and grown on
    success.  A side whose steps keep failing, or that sees a fold ahead,
    stops; below is the branch a run-up follows, above reaches the part of
    the branch beyond a fold that bends it back.  Returns the converged
    (x, K, lin, history, it).

    Raises
    ------
    ConvergenceError
        Neither side reaches the target within ``max_solves`` corrections.
    """
    solves = 0
    hist_all: list[float] = []
    sides = []
    for factors in RAMP_SIDES:
        for f in factors:
            w = omega * f
            try:
                x, K = _model_guess(system, cfg, w) or _zero_guess(system)
                x, K, lin, _, _ = solve_collocation(system, np.asarray(cfg.vector(w), float), x, K,
                                                    opts.tol, 12, min_damping=0.1, stall=3)
            except ConvergenceError as exc:
                hist_all.extend(exc.residuals)
                continue
            sides.append(_Side(x, K, lin, w, omega))
            break
    while solves < max_solves and any(sd.alive for sd in sides):
        for sd in sides:
            if not sd.alive:
                continue
            try:
                dx, dK = _omega_tangent(system, sd.lin)
            except np.linalg.LinAlgError:
                sd.alive = False
                continue
            # the predictor may change the orbit by a fraction of its size (a
            # longer step along a bending branch only costs a failed corrector)
            reach = RAMP_CHANGE * np.abs(sd.x).max() / max(np.abs(dx).max(), 1e-300)
            step = np.sign(sd.step) * min(abs(sd.step), reach)
            w_new = omega if abs(omega - sd.w) <= abs(step) else sd.w + step
            h = w_new - sd.w
            solves += 1
            try:
                # a corrector far off is abandoned early: the step is halved instead
                res = solve_collocation(system, np.asarray(cfg.vector(w_new), float), sd.x + h * dx,
                                        sd.K + h * dK, opts.tol, 8, min_damping=0.2, stall=2)
            except ConvergenceError as exc:
                hist_all.extend(exc.residuals)
                sd.step = 0.5 * h
                sd.failed += 1
                sd.alive = sd.failed < 5 and abs(sd.step) >= sd.smallest
                continue
            if w_new == omega:
                return res
            sd.x, sd.K, sd.lin = res[0], res[1], res[2]
            sd.alive = not sd.fold_ahead(sd.lin, w_new, omega)
            sd.w, sd.failed, sd.step = w_new, 0, 1.5 * h
    raise ConvergenceError(f"no ramp in Omega reached {omega:g} from below or above", solves, hist_all)


#: Most corrections the homotopy start spends between the model's easy values
#: and the configured ones.
HOMOTOPY_SOLVES = 30

#: The homotopy's first step, as a fraction of its (geometric) path; the step
#: grows 1.5 times on success and halves on failure down to 1/64 of the path.
HOMOTOPY_STEP = 1.0 / 3.0


def _homotopy(system: System, cfg, omega: float, opts: CollocationOptions,
              max_solves: int = HOMOTOPY_SOLVES):
    """Natural continuation from the model's ``cold_homotopy`` values to the
    configured ones at fixed omega.

    The orbit at the easy values comes from the model's start (the ramp in
    omega where that fails); each homotopy parameter then moves along
    ``a (b / a)^s``, s from 0 to 1 (a geometric path: the distributed rod's
    axial stiffness grows as 1/eta^2), every corrector starting from the last
    converged orbit (the first iterations relax the stiff fields, which is
    what a tangent predictor would not save).  The mesh is the configured
    system's (a homotopy parameter must not change it).  Returns the
    converged (x, K, lin, history, it).

    Raises
    ------
    ConvergenceError
        The model has no homotopy, its easy values equal the configured ones,
        no orbit was found at the easy values, or the step fell below 1/64 of
        the path or ``max_solves`` corrections were spent; says where it stopped.
    """
    model = system.model
    target = np.asarray(cfg.vector(omega), float)
    easy = {name: float(value) for name, value in model.cold_homotopy
            if float(value) != target[model.index(name)]}
    if not easy:
        raise ConvergenceError("the model has no homotopy from other parameter values", 0, [])
    start = cfg.replace(**easy)
    x, K = _model_guess(system, start, omega) or _zero_guess(system)
    try:
        x, K, *_ = solve_collocation(system, np.asarray(start.vector(omega), float), x, K, opts.tol, 12,
                                     min_damping=MODEL_START_DAMPING, stall=4)
    except ConvergenceError:
        try:
            x, K, *_ = _ramp(system, start, omega, opts)
        except ConvergenceError as exc:
            raise ConvergenceError(f"the homotopy found no orbit at its start "
                                   f"{', '.join(f'{n}={v:g}' for n, v in easy.items())}: {exc.message}",
                                   exc.iterations, exc.residuals) from None
    index = [model.index(name) for name in easy]
    ends = [(easy[name], target[i]) for name, i in zip(easy, index, strict=True)]

    def point(s: float) -> np.ndarray:
        p = target.copy()
        for i, (a, b) in zip(index, ends, strict=True):
            p[i] = a * (b / a) ** s if a > 0.0 and b > 0.0 else a + s * (b - a)
        return p

    s, step, solves = 0.0, HOMOTOPY_STEP, 0
    history: list[float] = []
    while solves < max_solves and step >= 1.0 / 64.0:
        s_new = min(1.0, s + step)
        solves += 1
        try:
            res = solve_collocation(system, point(s_new), x, K, opts.tol, 12, min_damping=0.01, stall=3)
        except ConvergenceError as exc:
            history.extend(exc.residuals)
            step *= 0.5
            continue
        if s_new == 1.0:
            return res
        x, K, s, step = res[0], res[1], s_new, 1.5 * step
    where = ", ".join(f"{name}={v:.6g}" for name, v in zip(easy, point(s)[index], strict=True))
    raise ConvergenceError(f"the homotopy from {', '.join(f'{n}={v:g}' for n, v in easy.items())} "
                           f"stopped at {where}", solves, history)


# ---------------------------------------------------------------------------
# Newton
# ---------------------------------------------------------------------------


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


def build_orbit(system: System, cfg, omega: float, x: np.ndarray, K: np.ndarray,
                lin: Linearization, history, it: int, options: CollocationOptions,
                start: OrbitStart = OrbitStart.NONE) -> PeriodicOrbit:
    """The PeriodicOrbit of a converged collocation solution (``start``: where it came from)."""
    M = floquet.monodromy(lin.Phi)
    mults = floquet.multipliers(M)
    amp, norm = orbit_amplitude(system.mesh, x, K, system.ncol, system.model.output, system.scheme)
    return PeriodicOrbit(
        design=cfg, omega=float(omega), k=system.k, period=system.period(omega),
        mesh_tau=system.mesh.tau, mesh_h=system.mesh.h,
        mesh_x=np.vstack([x, x[:1]]), stages=K.reshape(system.ntst, system.ncol, system.n),
        monodromy=M, multipliers=mults, stable=bool(np.all(np.abs(mults) < 1.0)),
        amplitude_fast=amp, norm=norm, iterations=it, residuals=tuple(history), options=options,
        start=start)


#: The smallest Newton step fraction from the model's own start: a start that needs
#: shorter steps is far off (near a fold the linear response overshoots) and the ramp
#: reaches the orbit for less than the line search would spend there.
MODEL_START_DAMPING = 0.05


def orbit_multiple(model: Model, k: int | None) -> int:
    """The period multiple of an orbit of ``model``: ``k`` checked, or the model's own.

    The forced period of a model is ``model.forcing_revolutions`` crank revolutions
    (2 for a rod with a four-stroke, 720 deg, slider force), and an orbit's period
    ``k 2 pi / omega`` must hold a whole number of them.

    Parameters
    ----------
    model : Model
    k : int or None
        Period multiple 1..64, a multiple of ``model.forcing_revolutions``; None: that
        number itself (the ordinary response).

    Raises
    ------
    ParameterError
        Naming ``k``: out of 1..64, or not a multiple of the forcing's revolutions.
    """
    base = int(model.forcing_revolutions)
    if k is None:
        return base
    k = check_int("k", k, 1, MAX_K)
    if k % base:
        raise ParameterError("k", k, f"a multiple of {base} up to {MAX_K}",
                             f"the forcing (a four-stroke slider force) repeats every {base} crank "
                             "revolutions: an orbit spans whole forcing periods")
    return k


@single_threaded
def periodic_orbit(design, omega: float, guess: PeriodicOrbit | None = None,
                   options: CollocationOptions | None = None, k: int | None = None, *,
                   prefer_stable: bool = True) -> PeriodicOrbit:
    """The periodic steady state of a forced model at frequency ``omega``.

    Parameters
    ----------
    design : Design or Configured
        The rod design, or any configured model (``model.at(...)``).
    omega : float
        Forcing frequency (the rod's frequency ratio Omega), > 0.
    guess : PeriodicOrbit, optional
        A nearby orbit (e.g. at a neighbouring Omega) to start Newton from.
        Without one, Newton starts from the model's guess (the rod: the
        linear response (4.24)) or rest; if that fails, from the orbit at the
        model's ``cold_homotopy`` values continued to the configured ones
        (the distributed rod: eta from 0.02), then by a ramp in omega from
        speeds below and above, and last from the last period of a long
        simulation.  Without a guess, a start that reaches an unstable orbit
        is followed by the later ones: the first stable orbit is returned, the
        first unstable one only if no start reaches a stable one
        (``orbit.start`` names the start, :class:`OrbitStart`).  With a guess,
        the first orbit reached is returned, stable or not.
    options : CollocationOptions, optional
    k : int, optional
        Period multiple 1..64: solve for an orbit of period ``k 2 pi / Omega``
        (k = 2 for period-doubled responses).  A period-k solve from the
        linear guess converges to the period-1 orbit; start period-doubled
        branches from :func:`cranksynth.period_doubled_branch`.  Default: the
        model's ``forcing_revolutions`` (1; 2 for a rod with a four-stroke,
        720 deg, slider force, whose response repeats every two revolutions),
        and a given k must be a multiple of it (:func:`orbit_multiple`).
    prefer_stable : bool
        True (default): without a guess, a cold start that reaches an unstable orbit is
        followed by the later starts, as above (seconds more where no stable orbit exists).
        False, or with a guess (the caller follows an orbit: the orbit near it is wanted,
        and the cold starts are only a fallback): the first orbit any start reaches is
        returned, as for callers that want an orbit known to be unstable (a point inside
        an instability interval) or any orbit to continue from.

    Returns
    -------
    PeriodicOrbit

    Raises
    ------
    ParameterError
        Invalid omega, design or options, a mesh beyond the caps of
        :class:`CollocationOptions` (the message says what it would cost), or
        a model whose right-hand side is not periodic in t with the orbit's
        period (:func:`check_periodic_forcing`).
    ConvergenceError
        Newton failed from every start; carries the residual history.

    Examples
    --------
    >>> import cranksynth as cs
    >>> orb = cs.periodic_orbit(cs.Design(S=0.5, xi=0.01, mu2=0.02), omega=1.5)
    >>> orb.stable, round(orb.amplitude, 6)
    (True, 0.011509)
    """
    omega, k, opts = _orbit_request(design, omega, guess, options, k, prefer_stable)
    P = 2 * math.pi * k / omega
    ntst = intervals_for(design, opts, P, omega)
    system = collocation_system(design.model, opts.ncol, ntst, k, opts.scheme)
    p = np.asarray(design.vector(omega), float)
    def solve(make, max_iter: int, stall: int | None = None, min_damping: float = 1e-4):
        return lambda: solve_collocation(system, p, *make(), opts.tol, max_iter, min_damping, stall)

    starts = []
    if guess is not None:
        starts.append((OrbitStart.GUESS,
                       solve(lambda: guess_from_orbit(system, guess, omega), opts.max_iter)))
    # A start that has not converged in 12 iterations is far off (near a
    # resonance the linear response overshoots): the ramp is cheaper than
    # more iterations from it.
    starts.append((OrbitStart.MODEL, solve(lambda: _model_guess(system, design, omega) or _zero_guess(system),
                                           min(opts.max_iter, 12), stall=4, min_damping=MODEL_START_DAMPING)))
    if design.model.cold_homotopy:
        starts.append((OrbitStart.HOMOTOPY, lambda: _homotopy(system, design, omega, opts)))
    starts.append((OrbitStart.RAMP, lambda: _ramp(system, design, omega, opts)))
    starts.append((OrbitStart.SIMULATION,
                   solve(lambda: _simulation_guess(system, design, omega), opts.max_iter)))
    failures = []
    # a caller with a guess follows an orbit: the cold starts are its fallback, not a search
    prefer_stable = prefer_stable and guess is None
    unstable: PeriodicOrbit | None = None
    for start, run in starts:
        try:
            x, K, lin, hist, it = run()
        except ConvergenceError as exc:
            failures.append((start.value, exc))
            continue
        # a cold start can converge to a root of the truncated equations far beyond any
        # motion the model means (the exact rod: a q_1 of 47 rod lengths at Omega 1.65 of
        # examples/compressor_rod.toml, docs/limitations.md): that is no orbit of it
        size = float(np.max(np.abs(x @ design.model.output)))
        if size > design.model.output_bound:
            failures.append((start.value, ConvergenceError(
                f"converged to a state beyond the model's bound: max |output| {size:.3g} > "
                f"{design.model.output_bound:g} (a root of the truncated equations, not a motion)",
                it, [float(h) for h in hist])))
            continue
        orb = build_orbit(system, design, omega, x, K, lin, hist, it, opts, start)
        if not design.model.periodic_forcing:
            check_periodic_forcing(orb)
        # The caller's guess is followed wherever it leads (continuation, refinement).  A
        # cold solve that reaches an unstable orbit may have missed the stable state beside
        # it (the exact rod at xi 0.35, S 1, Omega 0.5: the linear response and the ramp
        # reach unstable orbits, the simulation the stable state the rod settles to from
        # rest), so the later starts are tried; the first unstable orbit is kept for when
        # none of them reaches a stable one.
        if orb.stable or start is OrbitStart.GUESS or not prefer_stable:
            return _checked(orb, omega, opts)
        unstable = unstable or orb
    if unstable is not None:
        return _checked(unstable, omega, opts)
    last = failures[-1][1]
    # the last failure's count and history end the message (they are this error's)
    msg = "; ".join(f"from the {n} start: {e if e is not last else e.message}" for n, e in failures)
    raise ConvergenceError(f"no periodic orbit found at Omega={omega}: {msg}", last.iterations,
                           last.residuals)


def _orbit_request(design, omega: float, guess, options, k,
                   prefer_stable) -> tuple[float, int, CollocationOptions]:
    """(omega, k, options) of a :func:`periodic_orbit` call, each argument checked."""
    check_system(design, "design")
    # the model's own domain bounds the speed (the rod's: rod.OMEGA_MAX)
    omega = design.model.check_value("omega", check_omega(omega))
    k = orbit_multiple(design.model, k)
    opts = options or CollocationOptions()
    if not isinstance(opts, CollocationOptions):
        raise ParameterError("options", type(opts).__name__, "a CollocationOptions")
    if guess is not None and not isinstance(guess, PeriodicOrbit):
        raise ParameterError("guess", type(guess).__name__, "a PeriodicOrbit (or None)")
    if not isinstance(prefer_stable, bool):
        raise ParameterError("prefer_stable", prefer_stable, "True or False")
    return omega, k, opts


def _checked(orb: PeriodicOrbit, omega: float, opts: CollocationOptions) -> PeriodicOrbit:
    """The orbit :func:`periodic_orbit` returns, its mesh checked if the options ask."""
    if opts.mesh_check:
        _check_mesh(orb, omega, opts)
    return orb


#: Relative change of a model's right-hand side over the orbit's period beyond which it is
#: not periodic (rounding of sin(Omega (t + 2 pi/Omega)) is about 1e-15 relative).
PERIODICITY_RTOL = 1e-8


def check_periodic_forcing(orbit: PeriodicOrbit) -> None:
    """Refuse an orbit of a system that is not periodic with the orbit's period.

    The collocation closes x(0) = x(P) for any right-hand side; if f(t + P, x) differs
    from f(t, x) (P = k 2 pi/omega) the solution is no periodic orbit (integrated over
    two periods it does not repeat).  f is compared at the orbit's mesh states.

    Raises
    ------
    ParameterError
        Naming ``rhs``: the largest change of f over one forced period against the
        largest |f| on the orbit.
    """
    from cranksynth.core.simulate import rhs_function

    model, omega = orbit.model, orbit.omega
    f = rhs_function(model)
    t = np.asarray(orbit.mesh_tau, float) * orbit.period
    x = np.asarray(orbit.mesh_x[:-1], float).T
    p = np.asarray(orbit.design.vector(omega), float)[:, None]
    f0 = np.asarray(f(t[None, :], x, p))
    f1 = np.asarray(f(t[None, :] + orbit.period, x, p))
    diff, size = float(np.max(np.abs(f1 - f0))), float(np.max(np.abs(f0)))
    if not diff <= PERIODICITY_RTOL * max(size, 1e-300):
        raise ParameterError("rhs", model.name, f"a right-hand side periodic in t with the period "
                             f"k 2 pi/omega = {orbit.period:.6g} (forcing terms in omega t)",
                             f"at Omega={omega:g} f(t + P, x) - f(t, x) is up to {diff:.3g} on the orbit "
                             f"(|f| up to {size:.3g}): no periodic orbit exists")


def mesh_error_estimate(orbit: PeriodicOrbit) -> float:
    """Richardson estimate of the multipliers' discretization error.

    Re-solves on a mesh of half the intervals (the method converges at
    order 2 ncol) and returns ``|lambda_N - lambda_N/2| / (2^(2 ncol) - 1)``.
    """
    opts = orbit.options
    coarse = CollocationOptions(ncol=opts.ncol, ntst=max(2, orbit.ntst // 2), tol=opts.tol,
                                max_iter=opts.max_iter)
    o2 = periodic_orbit(orbit.design, orbit.omega, guess=orbit, options=coarse, k=orbit.k)
    diff = floquet.multiplier_distance(orbit.multipliers, o2.multipliers)
    return diff / (2 ** (2 * opts.ncol) - 1)


def _check_mesh(orb: PeriodicOrbit, omega: float, opts: CollocationOptions) -> None:
    err = mesh_error_estimate(orb)
    if err > opts.mesh_tol:
        warnings.warn(
            f"mesh of ntst={orb.ntst} may be too coarse at Omega={omega:g}: "
            f"estimated multiplier error {err:.1e} > mesh_tol {opts.mesh_tol:.0e}; "
            f"increase ntst or decrease h_max", MeshWarning, stacklevel=3)
