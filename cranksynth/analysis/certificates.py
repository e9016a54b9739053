"""Lyapunov certificates of the rod's periodic response over a speed band and a tolerance box.

The certificates themselves (a symmetric P > 0 with ``M^T P M <= rho^2 P``
for monodromy matrices M, found by cvxpy and checked in numpy, and the
refutations that prove none exists) are generic matrix numerics in
:mod:`cranksynth.core.lmi`; this module applies them to the periodic
responses of a design:

* over a speed band, one P per sampled speed, after the branch has been
  continued over the whole band (:func:`band_certificate`);
* over a box of design tolerances and a band, one common P for the
  monodromies of a grid of designs, with a first-order estimate of the
  continuum between the nodes from the exact dM/dp (:func:`robust_certificate`).

What the certificates assert (and what they do not) is stated in each
result's ``claim`` and in docs/certificates.md.

Public names: :class:`BandCertificate`, :class:`RobustEstimate`,
:class:`RobustCertificate`, :func:`band_certificate`,
:func:`robust_certificate`; the names of :mod:`cranksynth.core.lmi`
(:class:`CertificateOptions`, :class:`Verification`, :class:`Refutation`,
:class:`Certificate`, :func:`lyapunov_certificate`,
:func:`lyapunov_refutation`, :func:`verify_certificate`, :func:`p_norm`) are
re-exported here.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from cranksynth.core import sensitivity as _sens
from cranksynth.core.collocation import PeriodicOrbit, orbit_multiple
from cranksynth.core.continuation import Branch, ContinuationOptions, frequency_response
from cranksynth.core.lmi import (
    Certificate,
    CertificateOptions,
    CertificateStatus,
    Refutation,
    Verification,
    lyapunov_certificate,
    lyapunov_refutation,
    p_norm,
    verify_certificate,
)
from cranksynth.core.lmi import read_only as _ro
from cranksynth.core.lmi import sym_sqrt as _sym_sqrt
from cranksynth.core.model import check_system
from cranksynth.errors import ParameterError, check_finite

__all__ = [
    "BandCertificate", "Certificate", "CertificateOptions", "CertificateStatus", "Refutation",
    "RobustCertificate",
    "RobustEstimate", "Verification", "band_certificate", "lyapunov_certificate",
    "lyapunov_refutation", "p_norm", "robust_certificate", "verify_certificate",
]


# ---------------------------------------------------------------------------
# Periodic responses over a band
# ---------------------------------------------------------------------------


def _check_rho_max(rho_max) -> float:
    r = check_finite("rho_max", rho_max)
    if not 0.0 < r <= 1.0:
        raise ParameterError("rho_max", rho_max, "(0, 1]", "a bound on the Floquet multipliers' modulus")
    return r


def _check_band(omega) -> tuple[float, float]:
    try:
        lo, hi = (float(w) for w in omega)
    except (TypeError, ValueError):
        raise ParameterError("omega", omega, "a band (lo, hi) with 0 < lo < hi") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise ParameterError("omega", omega, "a band (lo, hi) with 0 < lo < hi")
    return lo, hi


def _sample_speeds(samples, lo: float, hi: float) -> np.ndarray:
    if isinstance(samples, (int, np.integer)) and not isinstance(samples, bool):
        if samples < 2:
            raise ParameterError("samples", samples, "an integer >= 2 or a sequence of speeds in the band")
        return np.linspace(lo, hi, int(samples))
    try:
        w = np.asarray(samples, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ParameterError("samples", samples, "an integer >= 2 or a sequence of speeds") from None
    if w.size == 0 or not np.all(np.isfinite(w)) or np.any(w < lo) or np.any(w > hi):
        raise ParameterError("samples", samples, f"speeds inside the band [{lo:g}, {hi:g}]")
    return np.unique(w)


def _orbits_on_branch(design, br: Branch, speeds: np.ndarray) -> list[PeriodicOrbit]:
    """Orbits of the continued branch at the given speeds (first crossing along the arc)."""
    return [br.orbit_at(float(w)) for w in speeds]


def _known_band(br, design, band: tuple[float, float], options: ContinuationOptions) -> Branch:
    """``br`` if it is the frequency response band_certificate would continue: of ``design``
    over ``band`` with ``options`` (the mesh frequency_response chose aside)."""
    from dataclasses import replace

    ok = (isinstance(br, Branch) and br.kind == "orbit" and br.parameter == "omega" and br.design == design
          and br.k == orbit_multiple(design.model, None)
          and tuple(float(v) for v in br.bounds.get("omega", ())) == tuple(band)
          and replace(br.options, collocation=replace(br.options.collocation, ntst=options.collocation.ntst))
          == options)
    if not ok:
        raise ParameterError("branch", "a branch of another design, band or options",
                             f"the frequency response of this design over Omega {band[0]:g}..{band[1]:g} "
                             "with the certificate's continuation options")
    return br


def _branch_facts(br: Branch, lo: float, hi: float, rho_max: float) -> dict:
    rad = np.max(np.abs(br.multipliers), axis=1)
    inside = tuple(sp for sp in br.special_points if lo <= sp.omega <= hi)
    return {"radius": rad, "special": inside, "reached": br.complete, "stop": br.stop_detail}


def _branch_reasons(facts: dict, rho_max: float, where: str = "") -> list[str]:
    out = []
    for sp in facts["special"]:
        lab = sp.label or sp.kind
        out.append(f"{where}{lab} ({sp.kind}) at Omega = {sp.omega:.7f} inside the band "
                   f"(|multipliers| = {', '.join(f'{abs(m):.4f}' for m in sp.multipliers)})")
    rad = facts["radius"]
    if rad.size and rad.max() >= rho_max:
        out.append(f"{where}branch spectral radius reaches {rad.max():.6f} >= rho_max = {rho_max:g}")
    if not facts["reached"]:
        out.append(f"{where}the branch does not cover the band ({facts['stop']})")
    return out


@dataclass(frozen=True, eq=False)
class BandCertificate:
    """Per-sample Lyapunov certificates for the periodic response over a speed band.

    Attributes
    ----------
    design : Design or Configured
    omega : (float, float)
        The band.
    rho_max : float
        Required bound on the multipliers' modulus.
    sample_omega : (n,) ndarray
        Speeds whose monodromies are certified: the requested samples plus
        the branch point of largest spectral radius.
    certificate : Certificate
        One P per sample (mode "per_sample"); ``certificate.rho`` is the
        achieved rho per sample (equal to the spectral radius up to the
        bisection tolerance for these near-normal monodromies).
    branch_omega, branch_spectral_radius : ndarray
        Every point of the continued branch, and max |multiplier| there.
    special_points : tuple of SpecialPoint
        LP/PD/NS/BP located on the branch inside the band.
    certified : bool
        True only if the certificate is verified, every achieved rho is
        < rho_max, the branch reached the end of the band, has no special
        point inside it and its spectral radius stays below rho_max at every
        branch point.
    reasons : tuple of str
        Why the band is not certified (empty when it is).
    claim : str
        What is asserted, and what is not.
    wall_time : float
        Seconds.
    branch : Branch
    """

    design: object
    omega: tuple
    rho_max: float
    sample_omega: np.ndarray
    certificate: Certificate
    branch_omega: np.ndarray
    branch_spectral_radius: np.ndarray
    special_points: tuple
    branch_reached: bool
    stop_reason: str
    wall_time: float = 0.0
    branch: Branch = field(default=None, repr=False)
    certified: bool = field(init=False)
    reasons: tuple = field(init=False)
    claim: str = field(init=False)

    def __post_init__(self) -> None:
        facts = {"radius": np.asarray(self.branch_spectral_radius), "special": self.special_points,
                 "reached": self.branch_reached, "stop": self.stop_reason}
        reasons = _branch_reasons(facts, self.rho_max)
        cert = self.certificate
        if not cert.verified:
            bad = np.nonzero(~cert.certified)[0]
            reasons.append("no verified Lyapunov matrix at Omega = "
                           + ", ".join(f"{self.sample_omega[i]:.6g}" for i in bad))
        over = np.nonzero(cert.rho >= self.rho_max)[0]
        if over.size:
            reasons.append("achieved rho >= rho_max at Omega = "
                           + ", ".join(f"{self.sample_omega[i]:.6g} ({cert.rho[i]:.6f})" for i in over))
        object.__setattr__(self, "reasons", tuple(reasons))
        object.__setattr__(self, "certified", not reasons)
        lo, hi = self.omega
        n = len(self.sample_omega)
        if self.certified:
            claim = (f"CERTIFIED at {n} speeds in [{lo:g}, {hi:g}]: each sampled periodic response "
                     f"has a quadratic Lyapunov function x^T P_i x (checked in numpy) with "
                     f"||M_i||_(P_i) <= rho_i <= {float(np.max(cert.rho)):.6f} < rho_max = "
                     f"{self.rho_max:g}, so it is asymptotically stable with every Floquet "
                     f"multiplier in |z| <= rho_i. Between the samples nothing is proved: the "
                     f"continued branch ({len(self.branch_omega)} points) supports, but does not "
                     f"prove, stability there (no LP/PD/NS detected, max spectral radius "
                     f"{float(np.max(self.branch_spectral_radius)):.6f}). The matrices are the "
                     f"collocation monodromies (the exact ODE's differ by the discretization "
                     f"error, ~1e-8 here, far below the margin).")
        else:
            claim = (f"NOT CERTIFIED over [{lo:g}, {hi:g}]: " + "; ".join(reasons) + ". "
                     f"Per-sample certificates with rho_i < rho_max exist at "
                     f"{int(np.sum(cert.certified & (cert.rho < self.rho_max)))} of {n} speeds; they "
                     f"say nothing about the band as a whole.")
        object.__setattr__(self, "claim", claim)

    @property
    def rho(self) -> np.ndarray:
        """Achieved rho per sample."""
        return self.certificate.rho

    @property
    def spectral_radius(self) -> np.ndarray:
        """Spectral radius per sample."""
        return self.certificate.spectral_radius

    def as_dict(self) -> dict:
        return {"design": self.design.as_dict(), "omega": list(self.omega), "rho_max": self.rho_max,
                "certified": self.certified, "reasons": list(self.reasons), "claim": self.claim,
                "sample_omega": self.sample_omega.tolist(),
                "special_points": [sp.as_dict() for sp in self.special_points],
                "max_branch_spectral_radius": float(np.max(self.branch_spectral_radius)),
                "certificate": self.certificate.as_dict(), "wall_time": self.wall_time}


def band_certificate(design, omega=(0.3, 0.8), samples=9, rho_max: float = 0.98, *,
                     solver=None, options: CertificateOptions | None = None,
                     continuation: ContinuationOptions | None = None,
                     branch: Branch | None = None) -> BandCertificate:
    """Certify the periodic response of ``design`` sample by sample over a speed band.

    The branch is continued over the whole band first (so that a fold or
    period doubling *between* samples is seen), then the monodromies at the
    samples, and at the branch point of largest spectral radius, each get
    their own Lyapunov matrix with the smallest verifiable rho.

    Parameters
    ----------
    design : Design or Configured
    omega : (float, float)
        Band 0 < lo < hi.
    samples : int or sequence of float, default 9
        Number of equally spaced speeds (>= 2, both ends included), or the
        speeds themselves (inside the band).
    rho_max : float, default 0.98
        Required bound on |multiplier|, in (0, 1].
    solver : str or sequence of str, optional
    options : CertificateOptions, optional
    continuation : ContinuationOptions, optional
        For :func:`cranksynth.frequency_response`.
    branch : Branch, optional
        That frequency response, computed already (an optimizer's last evaluation of the
        design continues the same band): used instead of continuing it again.  A branch
        of another design, band or options is a ParameterError.

    Returns
    -------
    BandCertificate
        ``certified`` is False, with ``reasons`` naming the LP/PD and its
        speed, if the branch has a special point inside the band, if any
        branch point has spectral radius >= rho_max, or if a sample cannot
        be certified below rho_max.

    Raises
    ------
    ParameterError
        Bad design, band, samples or rho_max.
    ConvergenceError
        Continuation, a periodic orbit or an SDP failed.

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth.analysis.certificates import band_certificate
    >>> bc = band_certificate(cs.case(5), omega=(1.7, 2.0))
    >>> bc.certified, bc.reasons[0][:28]
    (False, 'PD1 (PD) at Omega = 1.829736')
    """
    t0 = time.perf_counter()
    check_system(design, "design")
    lo, hi = _check_band(omega)
    speeds = _sample_speeds(samples, lo, hi)
    rho_max = _check_rho_max(rho_max)
    if branch is None:
        br = frequency_response(design, omega=(lo, hi), options=continuation)
    else:
        br = _known_band(branch, design, (lo, hi), continuation or ContinuationOptions())
    facts = _branch_facts(br, lo, hi, rho_max)
    iw = int(np.argmax(facts["radius"]))
    ws = np.unique(np.append(speeds, br.omega[iw])) if lo <= br.omega[iw] <= hi else speeds
    orbits = _orbits_on_branch(design, br, ws)
    cert = lyapunov_certificate([o.monodromy for o in orbits], rho=None, solver=solver,
                                mode="per_sample", options=options)
    return BandCertificate(design=design, omega=(lo, hi), rho_max=rho_max, sample_omega=_ro(ws),
                           certificate=cert, branch_omega=_ro(br.omega),
                           branch_spectral_radius=_ro(facts["radius"]),
                           special_points=facts["special"], branch_reached=facts["reached"],
                           stop_reason=br.stop_detail, wall_time=time.perf_counter() - t0, branch=br)


# ---------------------------------------------------------------------------
# Robust certificate over a box of design tolerances
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RobustEstimate:
    """First-order estimate of the P-norm of M between grid nodes (not a proof).

    Around node i the box and band are covered by the cell
    ``|p_k - p_k,i| <= h_k`` (half the grid spacing in each varied parameter,
    including Omega).  With the exact derivatives D_k = dM/dp_k at the node,
    the linear model ``M_i + sum_k delta_k D_k`` has P-norm convex in delta,
    so its maximum over the cell is attained at one of the cell's corners;
    both numbers below are evaluated exactly at the corners.  Only the
    Taylor remainder (second and higher order in h) is neglected, which is
    why the verdict says "suggests".

    Attributes
    ----------
    parameters : tuple of str
        Varied parameters (design fields, then "omega").
    half_width : (q,) ndarray
        h_k.
    p_norm : (N,) ndarray
        ``||M_i||_P`` at the nodes.
    drift : (N,) ndarray
        ``max_corners ||sum_k delta_k D_k||_P``: how far M can move inside a
        cell, to first order, in the P-norm.
    margin : (N,) ndarray
        ``rho_max - ||M_i||_P``: the room the certificate leaves at the node.
    linearized : (N,) ndarray
        ``max_corners ||M_i + sum_k delta_k D_k||_P`` (<= p_norm + drift; much
        smaller than that when M mostly rotates, as it does in Omega).
    drift_within_margin : bool
        drift < margin at every node (the triangle-inequality test).
    suggests : bool
        linearized < rho_max at every node: to first order the whole box x
        band stays inside the certified P-norm ball of radius rho_max.
    worst_ratio : float
        max_i drift_i / margin_i.
    """

    parameters: tuple
    half_width: np.ndarray
    p_norm: np.ndarray
    drift: np.ndarray
    margin: np.ndarray
    linearized: np.ndarray
    rho_max: float
    drift_within_margin: bool = field(init=False)
    suggests: bool = field(init=False)
    worst_ratio: float = field(init=False)

    def __post_init__(self) -> None:
        m = np.asarray(self.margin)
        object.__setattr__(self, "drift_within_margin", bool(np.all(self.drift < m)))
        object.__setattr__(self, "suggests", bool(np.all(self.linearized < self.rho_max)))
        ratio = np.where(m > 0, np.asarray(self.drift) / np.where(m > 0, m, 1.0), np.inf)
        object.__setattr__(self, "worst_ratio", float(np.max(ratio)))

    def statement(self) -> str:
        verdict = "suggests" if self.suggests else "does NOT suggest"
        return (f"first-order estimate (not a proof): within a grid cell M moves by at most "
                f"{float(np.max(self.drift)):.4g} in the P-norm (worst drift/margin ratio "
                f"{self.worst_ratio:.3g}); the linearized M reaches ||M||_P = "
                f"{float(np.max(self.linearized)):.6f}, which {verdict} that the whole box x band "
                f"stays within rho_max = {self.rho_max:g}")


@dataclass(frozen=True, eq=False)
class RobustCertificate:
    """One Lyapunov matrix for the monodromies on a grid over design tolerances and a band.

    Attributes
    ----------
    design : Design or Configured
        The nominal design.
    omega : (float, float)
    tolerances : dict
        name -> tolerance (the box is value +- tolerance).
    grid : int
        Nodes per varied parameter (the vertices are included).
    nodes : tuple of Design
        The grid designs (tensor product).
    sample_omega : (s,) ndarray
    certificate : Certificate
        Mode "common": one P for all ``len(nodes) * s`` monodromies
        (``monodromies[g * s + j]`` is node g at speed j).
    derivatives : (N, 2, 2, 6) ndarray
        Exact dM/dp at each matrix, p = (S, xi, mu2, mu3, mu4, omega).
    estimate : RobustEstimate
    node_special_points : tuple of tuple
        Special points inside the band, per node.
    node_branch_radius : (len(nodes),) ndarray
        Max spectral radius along each node's continued branch.
    certified : bool
        Certificate verified, its rho < rho_max, and every node's branch
        clean (no special point in the band, radius < rho_max, band reached).
    reasons : tuple of str
    claim : str
    wall_time : float
    """

    design: object
    omega: tuple
    tolerances: dict
    grid: int
    rho_max: float
    nodes: tuple
    sample_omega: np.ndarray
    certificate: Certificate
    derivatives: np.ndarray = field(repr=False)
    estimate: RobustEstimate = field(repr=False)
    node_special_points: tuple = field(repr=False)
    node_branch_radius: np.ndarray = field(repr=False)
    reasons: tuple = ()
    wall_time: float = 0.0
    certified: bool = field(init=False)
    claim: str = field(init=False)

    def __post_init__(self) -> None:
        reasons = list(self.reasons)
        cert = self.certificate
        if not cert.verified:
            reasons.append("the common Lyapunov matrix failed verification")
        if float(cert.rho[0]) >= self.rho_max:
            reasons.append(f"the best common rho {float(cert.rho[0]):.6f} is >= rho_max = {self.rho_max:g}"
                           f" (proved lower bound {float(cert.rho_lower[0]):.6f})")
        object.__setattr__(self, "reasons", tuple(reasons))
        object.__setattr__(self, "certified", not reasons)
        lo, hi = self.omega
        box = ", ".join(f"{k} = {getattr(self.design, k):g} +- {v:g}" for k, v in self.tolerances.items())
        n = len(cert.monodromies)
        if self.certified:
            claim = (f"CERTIFIED (convex hull of samples): one P with ||M||_P <= rho = "
                     f"{float(cert.rho[0]):.6f} < rho_max = {self.rho_max:g} for all {n} sampled "
                     f"monodromies ({len(self.nodes)} grid designs over {box or 'the nominal design'}"
                     f", vertices included, x {len(self.sample_omega)} speeds in [{lo:g}, {hi:g}]), "
                     f"and hence for every matrix in their convex hull. It does NOT prove stability "
                     f"on the continuum of the box x band: the monodromy there is not a convex "
                     f"combination of the sampled ones. The {self.estimate.statement()}.")
        else:
            claim = (f"NOT CERTIFIED over {box or 'the nominal design'} x [{lo:g}, {hi:g}]: "
                     + "; ".join(reasons) + ".")
        object.__setattr__(self, "claim", claim)

    def as_dict(self) -> dict:
        e = self.estimate
        return {"design": self.design.as_dict(), "omega": list(self.omega),
                "tolerances": dict(self.tolerances), "grid": self.grid, "rho_max": self.rho_max,
                "certified": self.certified, "reasons": list(self.reasons), "claim": self.claim,
                "sample_omega": self.sample_omega.tolist(), "nodes": [d.as_dict() for d in self.nodes],
                "certificate": self.certificate.as_dict(),
                "estimate": {"parameters": list(e.parameters), "half_width": e.half_width.tolist(),
                             "max_drift": float(np.max(e.drift)), "min_margin": float(np.min(e.margin)),
                             "max_linearized": float(np.max(e.linearized)), "suggests": e.suggests,
                             "drift_within_margin": e.drift_within_margin,
                             "worst_ratio": e.worst_ratio},
                "wall_time": self.wall_time}


def _check_tolerances(design, tolerances) -> dict[str, float]:
    if not isinstance(tolerances, Mapping):
        raise ParameterError("tolerances", tolerances, "a dict {name: tolerance}")
    out = {}
    for name, tol in tolerances.items():
        if name not in design.model.design_parameters:
            raise ParameterError("tolerances", name, f"names among {design.model.design_parameters}",
                                 "unknown tolerance name (the speed band is given by omega)")
        t = check_finite(f"tolerances[{name!r}]", tol)
        if t < 0:
            raise ParameterError(f"tolerances[{name!r}]", tol, ">= 0")
        v = design.value(name)
        for side in (v - t, v + t):
            try:
                design.replace(**{name: side})
            except ParameterError as exc:
                raise ParameterError(f"tolerances[{name!r}]", tol, f"a box inside the domain of {name}",
                                     f"{name} = {side:g} at the box edge: {exc}") from None
        out[name] = t
    return out


def _dM_dp(orbit: PeriodicOrbit) -> np.ndarray:
    """Exact dM_ab/dp (n, n, np) along the orbit family, one adjoint per entry."""
    system, lin, x, K, p = _sens.orbit_linearization(orbit)
    cond = _sens.condense(lin)
    d = cond.Ps[-1].shape[0]
    out = np.empty((d, d, len(p)))
    for a in range(d):
        for b in range(d):
            E = np.zeros((d, d))
            E[a, b] = 1.0
            part = _sens.monodromy_partials(system, lin, x, K, p, E)
            out[a, b] = _sens.total_derivative(lin, cond, part)
    return out


def robust_certificate(design, omega=(0.3, 0.8), tolerances: Mapping | None = None,
                       grid: int = 3, samples=33, rho_max: float = 0.98, *, solver=None,
                       options: CertificateOptions | None = None,
                       continuation: ContinuationOptions | None = None) -> RobustCertificate:
    """One Lyapunov matrix for the monodromies over a tolerance box and a speed band.

    The box ``[value - tol, value + tol]`` of each named design parameter is
    gridded with ``grid`` nodes per parameter (tensor product, vertices
    included); at each node the branch is continued over the band (its
    special points and spectral radius are checked as in
    :func:`band_certificate`) and the monodromies at the ``samples`` speeds
    are collected.  One common P with the smallest verifiable rho is then
    sought for all of them.

    Parameters
    ----------
    design : Design or Configured
        Nominal design (the box centre).
    omega : (float, float)
        Speed band.
    tolerances : dict, optional
        ``{name: tol}`` with names among S, xi, mu2, mu3, mu4 and tol >= 0.
        None or {}: only the nominal design (a common-P band certificate).
    grid : int, default 3
        Nodes per varied parameter, >= 2.
    samples : int or sequence of float, default 33
        Speeds in the band (see :func:`band_certificate`).  The hull claim
        holds for any number; the first-order estimate needs the Omega cells
        small against the free-oscillation phase rate d(2 pi/Omega)/dOmega =
        2 pi/Omega^2 (M rotates by about that many radians per unit Omega):
        on (0.3, 0.8), 9 speeds are too few for it, 33 enough.
    rho_max : float, default 0.98
        In (0, 1].
    solver, options, continuation
        As in :func:`band_certificate`.

    Returns
    -------
    RobustCertificate
        ``claim`` states exactly what is proved (every matrix in the convex
        hull of the sampled monodromies) and what is only estimated (the
        continuum of the box: first-order, from the exact dM/dp at the nodes,
        see :class:`RobustEstimate`).

    Raises
    ------
    ParameterError
        Unknown tolerance name, negative tolerance, a box leaving the
        design's domain, grid < 2, bad band, samples or rho_max.
    ConvergenceError
        Continuation, an orbit or an SDP failed.
    """
    t0 = time.perf_counter()
    check_system(design, "design")
    lo, hi = _check_band(omega)
    speeds = _sample_speeds(samples, lo, hi)
    rho_max = _check_rho_max(rho_max)
    tols = _check_tolerances(design, tolerances or {})
    if isinstance(grid, bool) or not isinstance(grid, (int, np.integer)) or grid < 2:
        raise ParameterError("grid", grid, "an integer >= 2 (nodes per parameter, vertices included)")
    varied = [k for k, t in tols.items() if t > 0]
    axes = [np.linspace(design.value(k) - tols[k], design.value(k) + tols[k], int(grid))
            for k in varied]
    nodes = tuple(design.replace(**dict(zip(varied, vals, strict=True)))
                  for vals in itertools.product(*axes)) if varied else (design,)
    mats, ders, specials, radii, reasons = [], [], [], [], []
    for node in nodes:
        br = frequency_response(node, omega=(lo, hi), options=continuation)
        facts = _branch_facts(br, lo, hi, rho_max)
        where = "node " + ", ".join(f"{k}={node.value(k):.6g}" for k in varied) + ": " if varied else ""
        reasons.extend(_branch_reasons(facts, rho_max, where))
        specials.append(facts["special"])
        radii.append(float(np.max(facts["radius"])))
        for orb in _orbits_on_branch(node, br, speeds):
            mats.append(orb.monodromy)
            ders.append(_dM_dp(orb))
    cert = lyapunov_certificate(mats, rho=None, solver=solver, mode="common", options=options)
    D = np.stack(ders)
    est = _estimate(cert, D, nodes, varied, tols, int(grid), speeds, rho_max, design)
    return RobustCertificate(design=design, omega=(lo, hi), tolerances=tols, grid=int(grid),
                             rho_max=rho_max, nodes=nodes, sample_omega=_ro(speeds), certificate=cert,
                             derivatives=_ro(D), estimate=est, node_special_points=tuple(specials),
                             node_branch_radius=_ro(radii), reasons=tuple(reasons),
                             wall_time=time.perf_counter() - t0)


def _estimate(cert: Certificate, D: np.ndarray, nodes: tuple, varied: list[str], tols: dict,
              grid: int, speeds: np.ndarray, rho_max: float, center) -> RobustEstimate:
    names = list(varied)
    params = center.model.parameter_names
    cols = [params.index(k) for k in varied]
    h = [tols[k] / (grid - 1) for k in varied]
    s = len(speeds)
    # node coordinates of matrix g * s + j and the box they live in
    coord = [np.repeat([nd.value(k) for nd in nodes], s) for k in varied]
    box = [(center.value(k) - tols[k], center.value(k) + tols[k]) for k in varied]
    if s > 1:
        names.append("omega")
        cols.append(params.index("omega"))
        h.append(0.5 * float(np.max(np.diff(speeds))))
        coord.append(np.tile(speeds, len(nodes)))
        box.append((float(speeds[0]), float(speeds[-1])))
    h = np.asarray(h, dtype=float)
    P = cert.P[0]
    Ph, Pih = _sym_sqrt(P)
    N = Ph[None] @ cert.monodromies @ Pih[None]                        # (n, 2, 2)
    pn = np.linalg.norm(N, ord=2, axis=(1, 2))
    if len(h):
        Dk = Ph[None, None] @ np.moveaxis(D[:, :, :, cols], 3, 1) @ Pih[None, None]   # (n, q, 2, 2)
        # the cell of a node is clipped to the box: no step outward from a face
        X = np.stack(coord, axis=1)                                    # (n, q)
        lo_b = np.array([b[0] for b in box])
        hi_b = np.array([b[1] for b in box])
        slack = 1e-12 * np.maximum(1.0, np.abs(X))
        dlo = np.where(X - h >= lo_b - slack, -h, np.maximum(lo_b - X, -h))
        dhi = np.where(X + h <= hi_b + slack, h, np.minimum(hi_b - X, h))
        pattern = np.array(list(itertools.product((0, 1), repeat=len(h))), dtype=bool)   # (c, q)
        delta = np.where(pattern[None], dhi[:, None, :], dlo[:, None, :])             # (n, c, q)
        dN = np.einsum("ncq,nqab->ncab", delta, Dk)
        drift = np.linalg.norm(dN, ord=2, axis=(2, 3)).max(axis=1)
        lin = np.linalg.norm(N[:, None] + dN, ord=2, axis=(2, 3)).max(axis=1)
    else:
        drift = np.zeros(len(pn))
        lin = pn.copy()
    return RobustEstimate(parameters=tuple(names), half_width=_ro(h), p_norm=_ro(pn), drift=_ro(drift),
                          margin=_ro(rho_max - pn), linearized=_ro(lin), rho_max=rho_max)
