"""Quadratic Lyapunov certificates of sets of matrices (cvxpy SDPs, numpy checks).

For a square matrix M (a monodromy matrix: the linearized one-period map of
a periodic orbit) a symmetric P > 0 with

    M^T P M - rho^2 P <= 0                                            (LMI)

says that the quadratic form V(x) = x^T P x shrinks by at least rho^2 per
period: ``||M||_P = ||P^(1/2) M P^(-1/2)||_2 <= rho``, so every Floquet
multiplier has modulus <= rho.  The certificate is *checkable*: anybody can
verify P with two symmetric eigenvalue computations, without trusting the
solver that found it.  This module

* finds P by semidefinite programming (cvxpy; Clarabel, SCS as fallback),
  for a fixed rho (maximize a margin) or for the smallest rho (bisection),
  with one P per matrix (``mode="per_sample"``) or one common P for all
  (``mode="common"``);
* verifies every P in numpy (:func:`verify_certificate`), with a stated
  relative tolerance, every time a :class:`Certificate` is built;
* proves *refusals* by the theorem of the alternative
  (:func:`lyapunov_refutation`): Z_i >= 0 with
  ``W = sum_i (M_i Z_i M_i^T - rho^2 Z_i) > 0`` shows that no P > 0 satisfies
  the LMIs at rho, since ``tr(P W) = sum_i tr(Z_i (M_i^T P M_i - rho^2 P))``
  would be both > 0 and <= 0.

It needs only numpy and cvxpy: the matrices may come from any model.
:mod:`cranksynth.analysis.certificates` applies it to the rod's periodic
responses over a speed band and a box of design tolerances.  What the
certificates assert (and what they do not) is stated in each result's
``claim`` and in docs/certificates.md.

Public names: :class:`CertificateOptions`, :class:`Verification`,
:class:`Refutation`, :class:`Certificate`, :func:`lyapunov_certificate`,
:func:`lyapunov_refutation`, :func:`verify_certificate`, :func:`p_norm`,
and for the modules that build on them :func:`sym_sqrt` and :func:`read_only`.
"""

from __future__ import annotations

import enum
import math
import threading
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from cranksynth._util.fields import strict_fields
from cranksynth.errors import ConvergenceError, ParameterError, check_finite, check_int, check_positive

if TYPE_CHECKING:
    import cvxpy as cp
# cvxpy is imported by the functions that solve or check solvers: it would be most of
# the time `import cranksynth` takes, and orbits, sweeps and most commands never use it

__all__ = [
    "Certificate", "CertificateOptions", "Refutation", "Verification", "lyapunov_certificate",
    "lyapunov_refutation", "p_norm", "read_only", "sym_sqrt", "verify_certificate",
]

MODES = ("common", "per_sample")
DEFAULT_SOLVERS = ("CLARABEL", "SCS")


# ---------------------------------------------------------------------------
# Options and input checks
# ---------------------------------------------------------------------------


@strict_fields
@dataclass(frozen=True)
class CertificateOptions:
    """How certificates are searched for and checked (defaults rarely need changing).

    Parameters
    ----------
    rho_tol : float, default 1e-7
        Relative width of the final bisection bracket on rho: the achieved
        rho exceeds the best certifiable one by at most ``rho_tol * rho_hi``
        (within the class of P searched, see ``p_cap``).  In (0, 0.1).
    p_cap : float, default 1e4
        The SDP searches ``I <= P <= p_cap I``, i.e. P with condition number
        <= p_cap.  Strongly non-normal matrices may need a larger cap to be
        certified close to their spectral radius.  > 1.
    rtol : float, default 1e-9
        Relative tolerance of the numpy verification: P passes if
        ``lambda_min(P) > rtol ||P||`` and every
        ``lambda_max(M^T P M - rho^2 P) < -rtol ||P|| max(1, ||M||^2, rho^2)``.
        Rounding in these computations is about 1e-16 of the same scale, so
        the tolerance is a wide safety factor, not a fudge.  In (0, 1e-3).
    max_solves : int, default 80
        Bisection budget (SDP solves per group of matrices).  >= 1.
    solvers : tuple of str, default ("CLARABEL", "SCS")
        cvxpy solvers tried in turn when ``solver`` is not given to a call.
    """

    rho_tol: float = 1e-7
    p_cap: float = 1e4
    rtol: float = 1e-9
    max_solves: int = 80
    solvers: tuple = DEFAULT_SOLVERS

    def __post_init__(self) -> None:
        t = check_positive("rho_tol", self.rho_tol)
        if not t < 0.1:
            raise ParameterError("rho_tol", self.rho_tol, "(0, 0.1)")
        if not check_finite("p_cap", self.p_cap) > 1.0:
            raise ParameterError("p_cap", self.p_cap, "> 1")
        r = check_positive("rtol", self.rtol)
        if not r < 1e-3:
            raise ParameterError("rtol", self.rtol, "(0, 1e-3)")
        object.__setattr__(self, "rho_tol", t)
        object.__setattr__(self, "p_cap", float(self.p_cap))
        object.__setattr__(self, "rtol", r)
        object.__setattr__(self, "max_solves", check_int("max_solves", self.max_solves, 1))
        if not isinstance(self.solvers, (str, tuple, list)):
            raise ParameterError("solvers", self.solvers, "a cvxpy solver name or a sequence of them")
        names = self.solvers
        if tuple(names) == DEFAULT_SOLVERS:                  # defaults: whichever are installed
            import cvxpy as cp

            names = tuple(n for n in DEFAULT_SOLVERS if n in cp.installed_solvers()) or DEFAULT_SOLVERS
        try:
            object.__setattr__(self, "solvers", _check_solvers(names))
        except ParameterError as exc:
            raise ParameterError("solvers", exc.value, exc.allowed, exc.why) from None


def _check_solvers(solver) -> tuple[str, ...]:
    import cvxpy as cp

    names = (solver,) if isinstance(solver, str) else tuple(solver)
    if not names:
        raise ParameterError("solver", solver, "a cvxpy solver name or a non-empty sequence of them")
    installed = set(cp.installed_solvers())
    out = []
    for s in names:
        if not isinstance(s, str) or s.upper() not in installed:
            raise ParameterError("solver", s, f"an installed cvxpy solver: {sorted(installed)}")
        out.append(s.upper())
    return tuple(out)


def _as_stack(monodromies, name: str = "monodromies") -> np.ndarray:
    """Validate a sequence of square matrices -> read-only (n, d, d) float array."""
    if isinstance(monodromies, np.ndarray) and monodromies.ndim == 2:
        raise ParameterError(name, f"array of shape {monodromies.shape}",
                             "a sequence of square matrices (wrap a single matrix in a list)")
    try:
        mats = [np.asarray(m, dtype=float) for m in monodromies]
    except (TypeError, ValueError):
        raise ParameterError(name, type(monodromies).__name__,
                             "a sequence of real square matrices") from None
    if not mats:
        raise ParameterError(name, "an empty sequence", "at least one matrix")
    d = None
    for i, m in enumerate(mats):
        if m.ndim != 2 or m.shape[0] != m.shape[1] or m.shape[0] == 0:
            raise ParameterError(f"{name}[{i}]", f"array of shape {m.shape}", "a square matrix")
        if d is None:
            d = m.shape[0]
        elif m.shape[0] != d:
            raise ParameterError(f"{name}[{i}]", f"array of shape {m.shape}",
                                 f"a {d} x {d} matrix like {name}[0]")
        if not np.all(np.isfinite(m)):
            raise ParameterError(f"{name}[{i}]", "a matrix with non-finite entries", "finite entries")
    return _frozen(np.stack(mats))


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float, copy=True)
    a.setflags(write=False)
    return a


def _check_rho(rho) -> float:
    r = check_finite("rho", rho)
    if r <= 0.0:
        raise ParameterError("rho", rho, "> 0", "a contraction factor per period")
    return r

# ---------------------------------------------------------------------------
# numpy verification (independent of the solver)
# ---------------------------------------------------------------------------


def sym_sqrt(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """P^(1/2) and P^(-1/2) of a stack of symmetric positive definite matrices."""
    w, V = np.linalg.eigh(P)
    w = np.maximum(w, np.finfo(float).tiny)
    s = np.sqrt(w)
    Vt = np.swapaxes(V, -1, -2)
    return (V * s[..., None, :]) @ Vt, (V / s[..., None, :]) @ Vt


def p_norm(M: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Induced norm ``||M||_P = ||P^(1/2) M P^(-1/2)||_2`` (stacks broadcast)."""
    Ph, Pih = sym_sqrt(np.asarray(P, dtype=float))
    return np.linalg.norm(Ph @ np.asarray(M, dtype=float) @ Pih, ord=2, axis=(-2, -1))


@dataclass(frozen=True, eq=False)
class Verification:
    """Result of checking candidate Lyapunov matrices in numpy.

    Attributes
    ----------
    certified : (n,) bool ndarray
        Per matrix: P_i symmetric, ``lambda_min(P_i) > rtol ||P_i||`` and
        ``lambda_max(F_i) < -tol_i`` with ``F_i = M_i^T P_i M_i - rho_i^2 P_i``.
    p_eigmin : (n,) ndarray
        Smallest eigenvalue of each P_i (must be > 0).
    lmi_residual : (n,) ndarray
        ``lambda_max(F_i)``: the LMI residual (must be < 0).
    margin : (n,) ndarray
        ``-lmi_residual / ||P_i||``: the LMI margin relative to P's scale
        (> 0 when certified); it bounds ``rho_i^2 - ||M_i||_{P_i}^2`` from
        below up to the factor cond(P_i).
    tolerance : (n,) ndarray
        The absolute tolerance ``tol_i`` applied to ``lambda_max(F_i)``.
    p_norm : (n,) ndarray
        ``||M_i||_{P_i}`` (nan if P_i is not positive definite): the
        contraction factor actually certified, <= rho_i when certified.
    spectral_radius : (n,) ndarray
        max |eig(M_i)|; a certificate implies ``spectral_radius <= p_norm``.
    asymmetry : (n,) ndarray
        ``||P_i - P_i^T|| / ||P_i||``; must be <= rtol.
    rtol : float
    """

    certified: np.ndarray
    p_eigmin: np.ndarray
    lmi_residual: np.ndarray
    margin: np.ndarray
    tolerance: np.ndarray
    p_norm: np.ndarray
    spectral_radius: np.ndarray
    asymmetry: np.ndarray
    rtol: float

    @property
    def verified(self) -> bool:
        """All matrices certified."""
        return bool(np.all(self.certified))


def verify_certificate(P, rho, monodromies=None, rtol: float = 1e-9) -> Verification:
    """Check Lyapunov matrices in numpy, without trusting any solver.

    Parameters
    ----------
    P : (d, d) or (n, d, d) array_like, or Certificate
        One matrix for all monodromies, or one per monodromy.  A
        :class:`Certificate` is re-checked from its own fields.
    rho : float or (n,) array_like
        The contraction factor(s) claimed, > 0.
    monodromies : sequence of (d, d) arrays
        Required unless ``P`` is a Certificate.
    rtol : float, default 1e-9
        Relative tolerance (see :class:`CertificateOptions`).

    Returns
    -------
    Verification

    Examples
    --------
    >>> import numpy as np
    >>> from cranksynth.core.lmi import verify_certificate
    >>> M = [np.array([[0.5, 0.1], [0.0, 0.4]])]
    >>> bool(verify_certificate(np.eye(2), 0.6, M).verified)
    True
    >>> bool(verify_certificate(np.eye(2), 0.45, M).verified)   # ||M||_2 > 0.45
    False
    """
    if isinstance(P, Certificate):
        return verify_certificate(P.P, P.rho, P.monodromies, P.rtol)
    if monodromies is None:
        raise ParameterError("monodromies", None, "a sequence of square matrices")
    M = _as_stack(monodromies)
    n, d, _ = M.shape
    Pa = np.asarray(P, dtype=float)
    if Pa.ndim == 2:
        Pa = np.broadcast_to(Pa, (n, *Pa.shape))
    if Pa.shape != (n, d, d):
        raise ParameterError("P", f"array of shape {np.shape(P)}", f"({d}, {d}) or ({n}, {d}, {d})")
    r = np.broadcast_to(np.asarray(rho, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(r)) or np.any(r <= 0):
        raise ParameterError("rho", rho, "> 0 and finite")
    rtol = check_positive("rtol", rtol)
    finite = np.all(np.isfinite(Pa), axis=(1, 2))
    Pa = np.where(finite[:, None, None], Pa, 0.0)
    scale = np.maximum(np.linalg.norm(Pa, ord=2, axis=(1, 2)), np.finfo(float).tiny)
    asym = np.linalg.norm(Pa - np.swapaxes(Pa, 1, 2), ord=2, axis=(1, 2)) / scale
    Ps = 0.5 * (Pa + np.swapaxes(Pa, 1, 2))
    p_min = np.linalg.eigvalsh(Ps)[:, 0]
    F = np.swapaxes(M, 1, 2) @ Ps @ M - (r**2)[:, None, None] * Ps
    F = 0.5 * (F + np.swapaxes(F, 1, 2))
    lmi = np.linalg.eigvalsh(F)[:, -1]
    mnorm = np.linalg.norm(M, ord=2, axis=(1, 2))
    tol = rtol * scale * np.maximum(1.0, np.maximum(mnorm**2, r**2))
    ok = finite & (asym <= rtol) & (p_min > rtol * scale) & (lmi < -tol)
    pn = np.full(n, np.nan)
    pd = p_min > 0
    if np.any(pd):
        pn[pd] = p_norm(M[pd], Ps[pd])
    rad = np.max(np.abs(np.linalg.eigvals(M)), axis=1)
    return Verification(certified=read_only(ok), p_eigmin=read_only(p_min), lmi_residual=read_only(lmi),
                        margin=read_only(-lmi / scale), tolerance=read_only(tol), p_norm=read_only(pn),
                        spectral_radius=read_only(rad), asymmetry=read_only(asym), rtol=rtol)


def read_only(a) -> np.ndarray:
    """A read-only copy of ``a`` (the arrays of a frozen result cannot be changed in place)."""
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


# ---------------------------------------------------------------------------
# Refutations (dual certificates of infeasibility)
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Refutation:
    """A checkable proof that no Lyapunov matrix exists at a given rho.

    With Z_i >= 0 and ``W = sum_i (M_i Z_i M_i^T - rho^2 Z_i)``, every P > 0
    satisfying all ``M_i^T P M_i <= rho^2 P`` would give
    ``tr(P W) = sum_i tr(Z_i (M_i^T P M_i - rho^2 P)) <= 0``.  If W is
    positive definite, ``tr(P W) > 0`` for every P > 0: no such P exists, at
    this rho or any smaller one.  If W is only nearly semidefinite
    (eigenvalues w_+ > 0 > w_-), the same argument excludes every P with
    condition number below ``sum(w_+) / |sum(w_-)|`` (``max_condition``).

    The checks are done in ``__post_init__`` from the stored matrices: Z is
    projected onto the semidefinite cone (eigenvalues clipped at 0) before W
    is formed, so the argument applies to the matrices actually used.  What
    rounding leaves of negative eigenvalues in the projected Z_i (~1e-17)
    changes ``tr(P W)`` by at most ~1e-17 (||M_i||^2 + rho^2) ||P||, far below
    the tolerance ``rtol * max(1, ||M||^2, rho^2)`` that lambda_min(W) must
    exceed.

    Attributes
    ----------
    monodromies : (k, d, d) ndarray
    rho : float
    Z : (k, d, d) ndarray
        The dual matrices as stored (projected: ``Z_psd``).
    indices : tuple of int
        Positions of the monodromies in the certificate that owns this proof.
    rtol : float
    W_eigs : (d,) ndarray
        Eigenvalues of W (with ``sum_i tr Z_i`` normalized to 1).
    proved : bool
        ``lambda_min(W) > rtol * scale``: no P > 0 at all certifies rho.
    max_condition : float
        inf when proved; otherwise every P with cond(P) < max_condition is
        excluded (0 if W has no positive part: nothing is proved).
    """

    monodromies: np.ndarray
    rho: float
    Z: np.ndarray
    indices: tuple = ()
    rtol: float = 1e-9
    Z_psd: np.ndarray = field(init=False, repr=False)
    W_eigs: np.ndarray = field(init=False)
    proved: bool = field(init=False)
    max_condition: float = field(init=False)

    def __post_init__(self) -> None:
        M = _as_stack(self.monodromies)
        Z = np.asarray(self.Z, dtype=float)
        if Z.shape != M.shape:
            raise ParameterError("Z", f"array of shape {Z.shape}", f"shape {M.shape}")
        rho = _check_rho(self.rho)
        object.__setattr__(self, "monodromies", M)
        object.__setattr__(self, "Z", _frozen(Z))
        object.__setattr__(self, "rho", rho)
        object.__setattr__(self, "indices", tuple(int(i) for i in self.indices))
        good = bool(np.all(np.isfinite(Z)))
        Zs = 0.5 * (np.nan_to_num(Z) + np.swapaxes(np.nan_to_num(Z), 1, 2))
        w, V = np.linalg.eigh(Zs)
        Zp = (V * np.maximum(w, 0.0)[:, None, :]) @ np.swapaxes(V, 1, 2)
        total = float(np.trace(Zp, axis1=1, axis2=2).sum())
        good = good and total > 0
        Zp = Zp / total if good else Zp
        W = np.sum(M @ Zp @ np.swapaxes(M, 1, 2) - rho**2 * Zp, axis=0)
        W = 0.5 * (W + W.T)
        eig = np.linalg.eigvalsh(W)
        mnorm = float(np.max(np.linalg.norm(M, ord=2, axis=(1, 2))))
        tol = self.rtol * max(1.0, mnorm**2, rho**2)       # Zp has unit total trace
        proved = good and bool(eig[0] > tol)
        pos = float(np.sum(eig[eig > tol]))
        neg = float(np.sum(np.abs(eig[eig <= tol]))) + tol * len(eig)
        kmax = math.inf if proved else (pos / neg if good and pos > 0 else 0.0)
        object.__setattr__(self, "Z_psd", _frozen(Zp))
        object.__setattr__(self, "W_eigs", read_only(eig))
        object.__setattr__(self, "proved", proved)
        object.__setattr__(self, "max_condition", kmax)

    def statement(self) -> str:
        """One sentence: what this refutation proves."""
        if self.proved:
            return (f"no P > 0 satisfies M^T P M <= rho^2 P for all {len(self.monodromies)} "
                    f"matrices at rho = {self.rho:.9g} (or any smaller rho): "
                    f"lambda_min(W) = {self.W_eigs[0]:.3e} > 0")
        if self.max_condition > 1.0:
            return (f"no P with condition number < {self.max_condition:.3g} certifies "
                    f"rho = {self.rho:.9g} (W is not positive definite: "
                    f"lambda_min(W) = {self.W_eigs[0]:.3e})")
        return f"nothing proved at rho = {self.rho:.9g}"


def lyapunov_refutation(monodromies, rho: float, solver=None,
                        options: CertificateOptions | None = None) -> Refutation:
    """Search for a proof that no common Lyapunov matrix certifies ``rho``.

    Solves the dual SDP ``maximize t s.t. Z_i >= 0, sum_i tr Z_i = 1,
    sum_i (M_i Z_i M_i^T - rho^2 Z_i) >= t I`` and checks the result in numpy
    (:class:`Refutation`).  ``proved`` is True when the LMIs are infeasible
    at ``rho`` for every P > 0.

    Parameters
    ----------
    monodromies : sequence of (d, d) arrays
    rho : float
        > 0.
    solver : str or sequence of str, optional
        cvxpy solver(s); default ``options.solvers``.
    options : CertificateOptions, optional

    Returns
    -------
    Refutation

    Raises
    ------
    ConvergenceError
        No solver returned status "optimal" (the dual problem is always
        feasible and bounded, so any other status is a solver failure).
    """
    import cvxpy as cp

    M = _as_stack(monodromies)
    rho = _check_rho(rho)
    opts = options or CertificateOptions()
    solvers = _check_solvers(solver) if solver is not None else opts.solvers
    n, d, _ = M.shape
    t = cp.Variable()
    if d == 2:
        z = cp.Variable((3, n))                       # z11, z12, z22 of each Z_i
        # W_kl = sum_i M_i[k,:] Z_i M_i[l,:]^T - rho^2 sum_i Z_i[k,l], linear in z
        def w(k, l):
            a, b = M[:, k, :], M[:, l, :]
            g = np.stack([a[:, 0] * b[:, 0], a[:, 0] * b[:, 1] + a[:, 1] * b[:, 0], a[:, 1] * b[:, 1]])
            jj = {(0, 0): 0, (0, 1): 1, (1, 1): 2}[(k, l)]
            return cp.sum(cp.multiply(g, z)) - rho**2 * cp.sum(z[jj])
        W11, W12, W22 = w(0, 0), w(0, 1), w(1, 1)
        cons = [cp.SOC(z[0] + z[2], cp.vstack([2 * z[1], z[0] - z[2]]), axis=0),
                cp.sum(z[0] + z[2]) == 1,
                cp.SOC(W11 + W22 - 2 * t, cp.hstack([2 * W12, W11 - W22]))]
        prob = cp.Problem(cp.Maximize(t), cons)
        _solve(prob, solvers, f"refutation SDP at rho={rho:.9g}", [t, z])
        zv = np.asarray(z.value)
        Zv = np.stack([np.array([[a, b], [b, c]]) for a, b, c in zv.T])
    else:
        Z = [cp.Variable((d, d), symmetric=True) for _ in range(n)]
        W = sum(M[i] @ Z[i] @ M[i].T - rho**2 * Z[i] for i in range(n))
        W = 0.5 * (W + W.T)
        cons = [zz >> 0 for zz in Z] + [sum(cp.trace(zz) for zz in Z) == 1, W - t * np.eye(d) >> 0]
        prob = cp.Problem(cp.Maximize(t), cons)
        _solve(prob, solvers, f"refutation SDP at rho={rho:.9g}", [t, *Z])
        Zv = np.stack([zz.value for zz in Z])
    return Refutation(M, rho, Zv, indices=tuple(range(n)), rtol=opts.rtol)


# ---------------------------------------------------------------------------
# The primal SDP, compiled once per (number of matrices, dimension, cap)
# ---------------------------------------------------------------------------

_LOCK = threading.Lock()


def _basis(d: int) -> list[tuple[int, int, np.ndarray]]:
    out = []
    for k in range(d):
        for l in range(k, d):
            E = np.zeros((d, d))
            E[k, l] = E[l, k] = 1.0
            out.append((k, l, E))
    return out


@lru_cache(maxsize=32)
def _primal(n: int, d: int, cap: float):
    """maximize eps s.t. I <= P <= cap I, M_i^T P M_i - rho^2 P + eps I <= 0.

    DPP form (cvxpy canonicalizes once, later solves only refill numbers):
    M^T P M is expanded over the entries of P, ``sum_kl P_kl C_kl`` with the
    constants ``C_kl = M^T E_kl M`` as parameters.  For 2 x 2 matrices the
    semidefinite constraints are written exactly as second-order cones
    (``X >= 0  <=>  x11 + x22 >= ||(2 x12, x11 - x22)||``), vectorized over
    the matrices: one cone constraint instead of n PSD blocks, so hundreds of
    monodromies cost milliseconds to canonicalize.  Always feasible (eps may
    be negative) and bounded (P is bounded): any status but "optimal" is a
    solver failure.

    Returns (problem, variables, eps, r2, set_matrices) where
    ``set_matrices(M)`` loads the (n, d, d) data and ``variables`` evaluate
    to P via ``_p_value``.
    """
    import cvxpy as cp

    basis = _basis(d)
    eps = cp.Variable()
    r2 = cp.Parameter(nonneg=True)
    if d == 2:
        p = cp.Variable(3)                                    # p11, p12, p22
        A = [cp.Parameter((n, 3)) for _ in range(3)]          # rows: entries 11, 12, 22 of C_kl
        f11 = A[0] @ p - r2 * p[0] + eps
        f12 = A[1] @ p - r2 * p[1]
        f22 = A[2] @ p - r2 * p[2] + eps
        cons = [cp.SOC(-(f11 + f22), cp.vstack([2 * f12, f11 - f22]), axis=0),
                cp.SOC(p[0] + p[2] - 2, cp.hstack([2 * p[1], p[0] - p[2]])),
                cp.SOC(2 * cap - p[0] - p[2], cp.hstack([2 * p[1], p[0] - p[2]]))]

        def set_matrices(M):
            C = np.stack([np.swapaxes(M, 1, 2) @ E @ M for _, _, E in basis], axis=-1)   # (n,2,2,3)
            for j, (k, l) in enumerate(((0, 0), (0, 1), (1, 1))):
                A[j].value = C[:, k, l, :]

        return cp.Problem(cp.Maximize(eps), cons), p, eps, r2, set_matrices
    P = cp.Variable((d, d), symmetric=True)
    C = [[cp.Parameter((d, d), symmetric=True) for _ in basis] for _ in range(n)]
    eye = np.eye(d)
    cons = [P >> eye, P << cap * eye]
    for i in range(n):
        F = sum(P[k, l] * C[i][b] for b, (k, l, _) in enumerate(basis)) - r2 * P + eps * eye
        cons.append(0.5 * (F + F.T) << 0)

    def set_matrices(M):
        for i in range(n):
            for b, (_, _, E) in enumerate(basis):
                C[i][b].value = M[i].T @ E @ M[i]

    return cp.Problem(cp.Maximize(eps), cons), P, eps, r2, set_matrices


def _p_value(var) -> np.ndarray:
    v = np.asarray(var.value, dtype=float)
    if v.ndim == 1:                                           # the 2 x 2 cone form
        return np.array([[v[0], v[1]], [v[1], v[2]]])
    return 0.5 * (v + v.T)


def _solve(prob: cp.Problem, solvers: Sequence[str], what: str, variables) -> tuple[str, str]:
    """Solve with each solver in turn; return (solver, status) of the first "optimal"."""
    import cvxpy as cp

    tried = []
    for s in solvers:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)    # inaccurate: handled below
                prob.solve(solver=s)
        except cp.error.SolverError as exc:
            tried.append(f"{s}: error {exc}")
            continue
        status = prob.status
        if status == cp.OPTIMAL and all(v.value is not None and np.all(np.isfinite(v.value))
                                        for v in variables):
            return s, status
        tried.append(f"{s}: status {status!r}")
    raise ConvergenceError(f"{what} failed with every solver ({'; '.join(tried)})")


class _Group:
    """Bisection on rho for one group of matrices sharing one P."""

    def __init__(self, M: np.ndarray, opts: CertificateOptions, solvers: tuple[str, ...]) -> None:
        self.M = M
        self.opts = opts
        self.solvers = solvers
        self.solves = 0
        self.last = ("", "")
        n, d, _ = M.shape
        self.prob, self.P, self.eps, self.r2, load = _primal(n, d, float(opts.p_cap))
        load(M)

    def sdp(self, rho: float) -> np.ndarray:
        """P maximizing the LMI margin at rho (solver status checked)."""
        if self.solves >= self.opts.max_solves:
            raise ConvergenceError(f"certificate bisection exceeded max_solves={self.opts.max_solves}",
                                   iterations=self.solves)
        self.r2.value = rho * rho
        self.solves += 1
        self.last = _solve(self.prob, self.solvers, f"Lyapunov SDP at rho={rho:.9g}",
                           [self.P, self.eps])
        P = _p_value(self.P)
        lam = float(np.linalg.eigvalsh(P)[0])
        # scale-free problem: rescale so that lambda_min(P) = 1 (P >= I, tight) for readability
        return P / lam if lam > 0 and np.isfinite(lam) else P

    def check(self, P: np.ndarray, rho: float) -> bool:
        return verify_certificate(P, rho, self.M, self.opts.rtol).verified

    def tighten(self, P: np.ndarray, rho: float) -> float:
        """The smallest rho this P verifiably certifies (<= rho)."""
        achieved = float(np.max(p_norm(self.M, P))) * (1.0 + 0.25 * self.opts.rho_tol)
        return achieved if achieved < rho and self.check(P, achieved) else rho

    def bisect(self) -> tuple[np.ndarray, float, float]:
        """(P, rho_achieved, rho_lo): verified P at rho_achieved; no verified P found below rho_lo."""
        tol = self.opts.rho_tol
        lo = float(np.max(np.abs(np.linalg.eigvals(self.M))))       # proved lower bound
        hi = float(np.max(np.linalg.norm(self.M, ord=2, axis=(1, 2))))
        hi = max(hi, lo, np.finfo(float).tiny) * (1.0 + 2.0 * tol) + np.finfo(float).tiny
        best = np.eye(self.M.shape[1])                             # P = I certifies hi
        if not self.check(best, hi):                               # pragma: no cover - safety
            raise ConvergenceError("P = I fails to certify rho = max ||M_i||_2 (numerical trouble)")
        probe = lo + tol * hi                                      # often already enough
        while hi - lo > tol * hi:
            rho = probe if probe is not None and lo < probe < hi else 0.5 * (lo + hi)
            probe = None
            P = self.sdp(rho)
            if self.check(P, rho):
                best, hi = P, self.tighten(P, rho)
            else:
                lo = rho
        return best, hi, lo

    def at(self, rho: float) -> tuple[np.ndarray, bool]:
        P = self.sdp(rho)
        return P, self.check(P, rho)


# ---------------------------------------------------------------------------
# Certificate
# ---------------------------------------------------------------------------


class CertificateStatus(enum.StrEnum):
    """What a :class:`Certificate` established (its ``status``)."""

    #: every matrix certified with its P and rho, checked in numpy
    CERTIFIED = "certified"
    #: a dual proof that no P > 0 exists at the requested rho (only with a fixed rho)
    REFUTED = "refuted"
    #: neither: no P verified, and no proof that none exists
    NOT_CERTIFIED = "not certified"


@dataclass(frozen=True, eq=False)
class Certificate:
    """Quadratic Lyapunov certificate(s) for a set of monodromy matrices.

    Everything after ``refutations`` is computed in ``__post_init__`` from the
    stored matrices by :func:`verify_certificate`: a Certificate built (or
    ``dataclasses.replace``-d) with a different P re-verifies itself, and
    the arrays are read-only.

    Attributes
    ----------
    monodromies : (n, d, d) ndarray
    P : (n, d, d) ndarray
        ``P[i]`` certifies ``monodromies[i]``; in mode "common" all ``P[i]``
        are the same matrix (also :attr:`common_P`).
    rho : (n,) ndarray
        Contraction factor claimed for each matrix (all equal in "common"
        mode): the requested rho, or the smallest one the bisection verified.
    mode : {"common", "per_sample"}
    solver : str
        The cvxpy solver of the last accepted SDP ("" if none was needed).
    solver_status : tuple of str
        cvxpy status of the last SDP of each group: "optimal" (any other
        status raises ConvergenceError), or "not needed" when P = I already
        met the bisection tolerance.
    solves : int
        SDPs solved in total.
    rtol : float
        Relative tolerance of the verification.
    refutations : tuple of Refutation
        Dual proofs found (lower bounds on rho, or the reason for a refusal).
    rho_requested : float or None
        The fixed rho asked for, None for the bisection.
    verification : Verification
    verified : bool
        Every matrix certified with its P and rho, checked in numpy.
    certified : (n,) bool ndarray
    spectral_radius, p_norm, lmi_residual, margin, p_eigmin : (n,) ndarray
        See :class:`Verification`.
    rho_lower : (n,) ndarray
        Proved lower bound on any certifiable rho for matrix i (within its
        group): the spectral radius, raised by proved refutations.
    status : CertificateStatus
        CERTIFIED (``ok``, ``verified``), REFUTED (a refutation proves that no
        P > 0 exists at the requested rho; only with a fixed rho) or
        NOT_CERTIFIED; ``message`` says it in one line.
    claim : str
        What the certificate asserts (or that it asserts nothing).
    """

    monodromies: np.ndarray
    P: np.ndarray
    rho: np.ndarray
    mode: str = "common"
    solver: str = ""
    solver_status: tuple = ()
    solves: int = 0
    rtol: float = 1e-9
    refutations: tuple = ()
    rho_requested: float | None = None
    verification: Verification = field(init=False, repr=False)
    verified: bool = field(init=False)
    certified: np.ndarray = field(init=False, repr=False)
    spectral_radius: np.ndarray = field(init=False, repr=False)
    p_norm: np.ndarray = field(init=False, repr=False)
    lmi_residual: np.ndarray = field(init=False, repr=False)
    margin: np.ndarray = field(init=False, repr=False)
    p_eigmin: np.ndarray = field(init=False, repr=False)
    rho_lower: np.ndarray = field(init=False, repr=False)
    status: CertificateStatus = field(init=False)
    claim: str = field(init=False)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ParameterError("mode", self.mode, " or ".join(map(repr, MODES)))
        M = _as_stack(self.monodromies)
        n, d, _ = M.shape
        P = np.asarray(self.P, dtype=float)
        if P.ndim == 2:
            P = np.broadcast_to(P, (n, *P.shape))
        if P.shape != (n, d, d):
            raise ParameterError("P", f"array of shape {np.shape(self.P)}", f"({n}, {d}, {d})")
        rho = np.broadcast_to(np.asarray(self.rho, dtype=float), (n,))
        object.__setattr__(self, "monodromies", M)
        object.__setattr__(self, "P", _frozen(P))
        object.__setattr__(self, "rho", _frozen(rho))
        object.__setattr__(self, "refutations", tuple(self.refutations))
        ver = verify_certificate(self.P, self.rho, M, self.rtol)
        if self.mode == "common" and not (np.all(self.P == self.P[0]) and np.all(self.rho == self.rho[0])):
            ok = np.zeros(n, bool)                     # a "common" certificate must share P and rho
            ver = Verification(**{**ver.__dict__, "certified": read_only(ok)})
        lower = ver.spectral_radius.copy()
        if self.mode == "common":
            lower[:] = lower.max()
        refuted = False
        for ref in self.refutations:
            if ref.proved:
                idx = list(ref.indices) if self.mode == "per_sample" else list(range(n))
                lower[idx] = np.maximum(lower[idx], ref.rho)
                if self.rho_requested is not None and ref.rho >= self.rho_requested:
                    refuted = True
        for name in ("certified", "spectral_radius", "p_norm", "lmi_residual", "margin", "p_eigmin"):
            object.__setattr__(self, name, getattr(ver, name))
        object.__setattr__(self, "verification", ver)
        object.__setattr__(self, "verified", ver.verified)
        object.__setattr__(self, "rho_lower", read_only(lower))
        status = (CertificateStatus.CERTIFIED if ver.verified else
                  CertificateStatus.REFUTED if refuted else CertificateStatus.NOT_CERTIFIED)
        object.__setattr__(self, "status", status)
        object.__setattr__(self, "claim", self._claim())

    @property
    def ok(self) -> bool:
        """Whether every matrix is certified (``status`` CERTIFIED, ``verified``)."""
        return self.status is CertificateStatus.CERTIFIED

    @property
    def message(self) -> str:
        """One line: the status, how many matrices pass and at which rho (the largest)."""
        n = len(self.monodromies)
        return (f"{self.status}: {int(np.sum(self.certified))} of {n} matrices at rho <= "
                f"{float(np.max(self.rho)):.9g} (spectral radius <= "
                f"{float(np.max(self.spectral_radius)):.9g}, {self.mode})")

    @property
    def common_P(self) -> np.ndarray | None:
        """The shared P in "common" mode (None in "per_sample" mode)."""
        return self.P[0] if self.mode == "common" else None

    def _claim(self) -> str:
        n, d = len(self.monodromies), self.monodromies.shape[1]
        if self.mode == "common":
            r = float(self.rho[0])
            if self.verified:
                return (f"CERTIFIED: one P (I <= P, checked in numpy) with M^T P M <= rho^2 P, "
                        f"i.e. ||P^(1/2) M P^(-1/2)||_2 <= rho = {r:.9g}, for each of the {n} given "
                        f"{d}x{d} matrices and therefore for every matrix in their convex hull (the "
                        f"set is a norm ball, convex in M) and every product of k such matrices "
                        f"(||.||_P <= rho^k): all their eigenvalues have modulus <= {r:.9g}. "
                        f"Nothing is asserted about matrices outside the hull.")
            why = "; ".join(f.statement() for f in self.refutations if f.proved or f.max_condition > 1)
            return (f"NOT CERTIFIED ({self.status}): no common P verified at rho = {r:.9g} for the "
                    f"{n} matrices" + (f"; {why}" if why else "") + ".")
        ok = int(np.sum(self.certified))
        head = "CERTIFIED" if self.verified else f"NOT CERTIFIED ({self.status}: {ok} of {n} pass)"
        return (f"{head}: for each of the {n} given {d}x{d} matrices separately a P_i with "
                f"||M_i||_(P_i) <= rho_i (max rho_i = {float(np.max(self.rho)):.9g}), checked in "
                f"numpy, hence spectral radius(M_i) <= rho_i for the certified ones. Per-sample P_i "
                f"say nothing about convex combinations of the M_i or any other matrix.")

    def as_dict(self) -> dict:
        """JSON-friendly summary (a refutation's ``max_condition`` is None when unconditional)."""
        return {
            "mode": self.mode, "verified": self.verified, "status": self.status,
            "claim": self.claim, "rho": self.rho.tolist(), "rho_lower": self.rho_lower.tolist(),
            "rho_requested": self.rho_requested, "P": self.P.tolist(),
            "spectral_radius": self.spectral_radius.tolist(), "p_norm": self.p_norm.tolist(),
            "lmi_residual": self.lmi_residual.tolist(), "margin": self.margin.tolist(),
            "p_eigmin": self.p_eigmin.tolist(), "solver": self.solver,
            "solver_status": list(self.solver_status), "solves": self.solves, "rtol": self.rtol,
            "refutations": [{"rho": f.rho, "proved": f.proved,
                             "max_condition": None if math.isinf(f.max_condition) else f.max_condition,
                             "W_eigs": f.W_eigs.tolist(), "indices": list(f.indices)}
                            for f in self.refutations],
        }


def lyapunov_certificate(monodromies, rho: float | None = None, solver=None, *,
                         mode: str = "common",
                         options: CertificateOptions | None = None) -> Certificate:
    """Find and verify quadratic Lyapunov matrices for a set of square matrices.

    The matrices are linear maps ``x -> M_i x`` (monodromy matrices of
    periodic orbits, say, or any discrete-time systems); a verified P proves
    ``||M_i x||_P < rho ||x||_P`` for every i and x, ``||x||_P = sqrt(x^T P x)``
    (with ``mode="per_sample"``, each M_i in its own P_i).
    Solves, with cvxpy, ``maximize eps`` over symmetric P subject to
    ``I <= P <= p_cap I`` and ``M_i^T P M_i - rho^2 P <= -eps I``; the P
    returned is then verified in numpy (:func:`verify_certificate`).

    Parameters
    ----------
    monodromies : sequence of (d, d) array_like
        The matrices M_i, at least one, all d x d with d >= 1, finite real entries.
        An SDP has O(d^2) unknowns, so its cost grows quickly with d.
    rho : float, optional
        Contraction factor to certify, > 0.  None: find the smallest
        verifiable rho by bisection between the largest spectral radius (a
        proved lower bound: an LMI at rho forces every eigenvalue into
        |z| <= rho) and ``max ||M_i||_2`` (certified by P = I); each step is
        an SDP, and each verified P is tightened to the rho it actually
        achieves, ``max_i ||M_i||_P``.
    solver : str or sequence of str, optional
        cvxpy solver name(s), tried in turn.  Default: Clarabel, then SCS.
    mode : {"common", "per_sample"}
        One P for all matrices, or one P_i per matrix (independent problems).
    options : CertificateOptions, optional

    Returns
    -------
    Certificate
        Check ``verified`` (and ``status``).  With a fixed ``rho`` that cannot
        be certified the result is returned with ``verified=False``, not
        raised: ``status`` is "refuted" when a dual proof (a
        :class:`Refutation`, also checked in numpy) shows that no P > 0 exists
        at that rho, "not certified" otherwise.  With ``rho=None`` the result
        is always verified (at worst at ``max ||M_i||_2`` with P = I) and
        ``rho_lower`` carries the proved lower bound.

    Raises
    ------
    ParameterError
        Empty list, non-square or mismatched matrices, non-finite entries,
        rho <= 0, unknown mode or solver.
    ConvergenceError
        An SDP ended with a status other than "optimal" with every solver
        (the problems are always feasible and bounded, so that is a solver
        failure), or the bisection exceeded ``options.max_solves``.

    Examples
    --------
    >>> import numpy as np
    >>> from cranksynth.core.lmi import lyapunov_certificate
    >>> M = np.array([[0.6, 0.5], [-0.3, 0.4]])    # eigenvalues 0.5 +- 0.3742i, ||M||_2 = 0.78
    >>> c = lyapunov_certificate([M])
    >>> c.verified, round(float(c.rho[0]), 5), round(float(c.spectral_radius[0]), 5)
    (True, 0.6245, 0.6245)
    >>> lyapunov_certificate([M], rho=0.6).status.value
    'refuted'
    """
    M = _as_stack(monodromies)
    if mode not in MODES:
        raise ParameterError("mode", mode, " or ".join(map(repr, MODES)))
    rho_req = None if rho is None else _check_rho(rho)
    opts = options or CertificateOptions()
    solvers = _check_solvers(solver) if solver is not None else opts.solvers
    n, d, _ = M.shape
    groups = [list(range(n))] if mode == "common" else [[i] for i in range(n)]
    Ps = np.empty((n, d, d))
    rhos = np.empty(n)
    statuses, refutations, solves, used = [], [], 0, ""
    with _LOCK:
        for idx in groups:
            g = _Group(M[idx], opts, solvers)
            if rho_req is None:
                P, r, lo = g.bisect()
                rad = float(np.max(np.abs(np.linalg.eigvals(M[idx]))))
                if mode == "common" and lo > rad * (1 + opts.rho_tol):
                    ref, k = _best_refutation(M[idx], lo, rad, solvers, opts, idx)
                    g.solves += k
                    if ref is not None:
                        refutations.append(ref)
            else:
                P, ok = g.at(rho_req)
                r = rho_req
                if not ok:
                    ref = lyapunov_refutation(M[idx], rho_req, solvers, opts)
                    g.solves += 1
                    refutations.append(Refutation(ref.monodromies, ref.rho, ref.Z, tuple(idx), opts.rtol))
            Ps[idx] = P
            rhos[idx] = r
            statuses.append(g.last[1] or "not needed")
            used = g.last[0] or used
            solves += g.solves
    return Certificate(M, Ps, rhos, mode=mode, solver=used, solver_status=tuple(statuses),
                       solves=solves, rtol=opts.rtol, refutations=tuple(refutations),
                       rho_requested=rho_req)


def _best_refutation(M, lo, rad, solvers, opts, idx) -> tuple[Refutation | None, int]:
    """A proved refutation just below the bisection's lower end (and the solves used)."""
    k = 0
    for f in (1.0, 1 - 1e-6, 1 - 1e-4, 1 - 1e-2):
        rho = lo * f
        if rho <= rad:
            break
        k += 1
        ref = lyapunov_refutation(M, rho, solvers, opts)
        if ref.proved:
            return Refutation(ref.monodromies, ref.rho, ref.Z, tuple(idx), opts.rtol), k
    return None, k
