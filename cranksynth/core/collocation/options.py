"""How periodic orbits are discretized and solved: :class:`CollocationOptions`.

The options' fields and their ranges, the caps of one orbit's mesh (``MAX_INTERVALS``
intervals, ``MAX_BYTES`` of blocks, a period multiple of at most ``MAX_K``) and the
multiplier errors of a mesh size (:func:`multiplier_errors`, :func:`multiplier_tolerance`),
from which :meth:`CollocationOptions.intervals` sizes a mesh.  The bottom module of
:mod:`cranksynth.core.collocation`: it imports none of the others.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from cranksynth._util.fields import strict_fields
from cranksynth.core._gauss import stability_roots
from cranksynth.core.model import SCHEMES
from cranksynth.errors import ParameterError, check_int, check_positive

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
