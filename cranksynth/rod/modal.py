"""Natural frequencies, the Campbell diagram and modal convergence.

* :func:`natural_frequencies` -- the frequencies of the linearization about
  the undeformed rod (the state x = 0; a rod with a slider force: its static
  state compressed by the force's mean, or its value at a crank angle): at rest (``omega = 0``) the
  eigenvalues of ``df/dx``; at a crank speed, of ``df/dx`` averaged over one
  forcing period, a crank revolution or the two of a four-stroke slider force
  (frozen crank-angle averaging: the parametric terms with zero mean drop
  out, the centrifugal ones, ``phi'^2`` and the mean of the slider's inertia,
  stay).  Each damped pair ``-zeta w +- i w sqrt(1 - zeta^2)``
  gives its undamped natural frequency ``w = |lambda|``.
* :func:`campbell` -- those frequencies against the crank speed beside the
  crank-order lines ``k Omega``, with every crossing located: the speeds where
  an order of the excitation meets a natural frequency.
* :func:`modal_convergence` -- the special points and the instability width of
  the Galerkin rod for N = 1, 2, ... modes side by side (does an answer of the
  single-mode model survive more modes?).
* :func:`mode_count` -- the exact rod's mode count over a speed range: the
  smallest N that N + 1 and N + 2 modes leave unchanged to 1e-4.

Frequencies are dimensionless, in units of omega_1t (the rod's first
flexural frequency); ``RodUnits.rpm_from_omega`` turns them into crank speeds.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from cranksynth._util.data import fields_data
from cranksynth.core.collocation import averaged_jacobian, stage_evaluator
from cranksynth.core.continuation import Branch, InstabilityInterval, frequency_response, instability_width
from cranksynth.core.continuation.api import check_range
from cranksynth.core.model import check_system, contract
from cranksynth.errors import ConvergenceError, ParameterError, check_finite, check_int, check_nonnegative

KINDS = ("all", "transverse", "axial")


def natural_frequencies(design, omega: float = 0.0, kind: str = "all",
                        crank_angle_deg: float | None = None) -> np.ndarray:
    """Natural frequencies of the linearization about the undeformed rod (or, with a
    slider force, about the rod statically compressed by it).

    Parameters
    ----------
    design : Design or Configured
        The rod (any number of modes) or any configured model.
    omega : float, default 0
        Crank speed (frequency ratio), >= 0: 0 is the rod at rest; above, the
        linearization is averaged over one revolution (module docstring).
    kind : {"all", "transverse", "axial"}
        Which frequencies; models with an axial field (the distributed rod)
        tell them apart, for the others "transverse" is "all" and "axial" is
        refused.
    crank_angle_deg : float, optional
        A rod with a slider force is linearized at rest under a constant end
        force, so its bending frequencies carry the compression's geometric
        stiffness: the force's cycle mean (None, the default) or its value at
        this crank angle [deg, any real, modulo the table's 360 or 720 deg].
        The distributed rod about its static state under that force (also at
        a crank speed, averaged); the exact rod about the straight rod, at rest
        only (at ``omega > 0`` its averaged linearization carries the cycle
        mean, and an angle is refused).  Refused (ParameterError) for a rod
        without a slider force.

    Returns
    -------
    ndarray
        Sorted undamped natural frequencies ``|lambda|`` of the oscillatory
        eigenvalue pairs (dimensionless, in omega_1t); the Euler-Bernoulli
        rod at rest gives 1, 4, 9, 16, ...

    Examples
    --------
    >>> import cranksynth as cs
    >>> fr = cs.natural_frequencies(cs.Design(S=0.5, xi=0.01, mu2=0.02, modes=3))
    >>> [round(float(f), 9) for f in fr]
    [1.0, 4.0, 9.0]
    """
    check_system(design, "design")
    if kind not in KINDS:
        raise ParameterError("kind", kind, " or ".join(map(repr, KINDS)))
    own = contract(design.model)
    if crank_angle_deg is not None and own.slider_force is None:
        raise ParameterError("crank_angle_deg", crank_angle_deg, "None for a rod without a slider force",
                             "the angle picks the slider force's preload")
    if own.natural_frequencies is not None:
        extra = {} if crank_angle_deg is None else {"crank_angle_deg": crank_angle_deg}
        return np.sort(np.asarray(own.natural_frequencies(design, omega, kind, **extra), float))
    if kind == "axial":
        raise ParameterError("kind", kind, "'all' or 'transverse' (this model has no axial field)")
    if own.slider_force is not None and check_nonnegative("omega", omega) == 0.0:
        A = _preloaded_jacobian(design, crank_angle_deg)
    elif crank_angle_deg is not None:
        # the exact rod's linearization is about the straight rod, so at a crank speed the
        # averaged one carries the force's cycle mean: one angle's value is not in it
        raise ParameterError("crank_angle_deg", crank_angle_deg, "None at omega > 0 for this rod",
                             "at a crank speed its frequencies carry the slider force's cycle mean "
                             "(the linearization averaged over the cycle); the angle's preload is at rest")
    else:
        A = averaged_jacobian(design, omega)
    lam = np.linalg.eigvals(A)
    osc = lam[lam.imag > 1e-12 * np.maximum(1.0, np.abs(lam))]
    return np.sort(np.abs(osc))


def _preloaded_jacobian(design, crank_angle_deg: float | None) -> np.ndarray:
    """df/dx at x = 0 of a rod at rest (no crank motion: xi = 0, the offset's rod angle) under a
    constant slider force: the table's cycle mean (None) or its value at ``crank_angle_deg``.

    The exact rod's preload needs no static state: about the straight rod the force's
    geometric stiffness is linear in q.  At xi = 0 the only time dependence is the force, so
    the rod under the constant F0 is the rod under the table at a crank angle theta* where the
    spline equals F0 (:meth:`SliderForce.angle_of`), evaluated there at Omega = 1.
    """
    f = design.model.slider_force
    if crank_angle_deg is None:
        theta = f.angle_of(f.mean())
    else:
        theta = math.radians(check_finite("crank_angle_deg", crank_angle_deg))
    p = np.asarray(design.vector(1.0), float)
    p[design.model.index("xi")] = 0.0
    n = design.model.n
    return stage_evaluator(design.model, 1)(np.array([theta]), np.zeros(n), p)[0][:, 1:1 + n]


@dataclass(frozen=True)
class Crossing:
    """A speed where the crank order k excites mode j: ``k Omega = omega_j(Omega)``."""

    order: int
    mode: int
    omega: float
    frequency: float


@dataclass(frozen=True)
class Campbell:
    """Natural frequencies against crank speed, with the crank-order crossings.

    Attributes
    ----------
    omega : (m,) ndarray
        Crank speeds (frequency ratio).
    frequencies : (m, r) ndarray
        Natural frequencies at each speed (sorted).
    orders : tuple of int
        The crank orders drawn as lines ``k Omega``.
    crossings : list of Crossing
        Every crossing of an order line with a frequency curve inside the range.
    design : Design or Configured
    kind : str
    """

    omega: np.ndarray
    frequencies: np.ndarray
    orders: tuple
    crossings: list = field(default_factory=list)
    design: object = None
    kind: str = "all"

    def as_dict(self) -> dict:
        return {"omega": self.omega, "frequencies": self.frequencies, "orders": list(self.orders),
                "kind": self.kind,
                "crossings": [fields_data(c) for c in self.crossings]}


def campbell(design, omega: tuple[float, float] = (0.05, 5.0), samples: int = 60,
             orders: tuple[int, ...] = (1, 2, 3, 4), kind: str = "all") -> Campbell:
    """The Campbell diagram over a speed range.

    Parameters
    ----------
    design : Design or Configured
    omega : (float, float)
        Speed range, 0 < lo < hi.
    samples : int
        Speeds at which the frequencies are computed, 2..2000 (crossings are
        then located between them by Brent's method).
    orders : tuple of int
        Crank orders k >= 1 of the lines ``k Omega``.
    kind : {"all", "transverse", "axial"}

    Returns
    -------
    Campbell
    """
    lo, hi = check_range("omega", omega, lower=0.0)
    if lo <= 0.0:
        raise ParameterError("omega", omega, "0 < lo < hi")
    samples = check_int("samples", samples, 2, 2000)
    if isinstance(orders, (str, bytes)) or not hasattr(orders, "__iter__"):
        raise ParameterError("orders", orders, "a tuple of integers >= 1")
    ords = tuple(check_int("orders", k, 1, 100) for k in orders)
    ws = np.linspace(lo, hi, samples)
    rows = [natural_frequencies(design, float(w), kind) for w in ws]
    r = min(len(f) for f in rows)
    F = np.array([f[:r] for f in rows])
    crossings = []
    for k in ords:
        for j in range(r):
            g = k * ws - F[:, j]
            for i in np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0):
                def gap(w: float, j=j, k=k) -> float:
                    return k * w - natural_frequencies(design, w, kind)[j]
                try:
                    w0 = brentq(gap, ws[i], ws[i + 1], xtol=1e-12)
                except ValueError:
                    continue
                crossings.append(Crossing(k, j + 1, float(w0), float(k * w0)))
    crossings.sort(key=lambda c: c.omega)
    return Campbell(ws, F, ords, crossings, design, kind)


# ---------------------------------------------------------------------------
# modal convergence
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ModalConvergence:
    """Special points and the instability width of the Galerkin rod for several N.

    Attributes
    ----------
    modes : tuple of int
    branches : dict
        N -> the frequency response (Branch) over ``omega``.
    widths : dict
        N -> InstabilityInterval near ``near`` (None where not computed).
    rows : list of dict
        One row per special point of the largest N (kind, label) with its
        Omega for each N (None where that N has no such point) and the change
        from N - 1 to N.
    omega : (float, float)
    """

    modes: tuple
    branches: dict
    widths: dict
    rows: list
    omega: tuple

    def as_dict(self) -> dict:
        return {"modes": list(self.modes), "omega": list(self.omega), "rows": self.rows,
                "widths": {str(n): (None if iv is None else iv.as_dict()) for n, iv in self.widths.items()},
                "complete": {str(n): bool(b.complete) for n, b in self.branches.items()}}


def pair_points(ours: list, theirs: list) -> list:
    """For each special point of ``ours`` the matching point of ``theirs`` (or None).

    Points of one kind pair in their order along the branches when both branches have the
    same number of that kind (a fold pair moves as a pair: its upper fold may move past
    the other rod's lower one, so the nearest point is not the same fold); otherwise each
    takes the nearest unused point of its kind within 10 % in Omega.
    """
    out: list = [None] * len(ours)
    for kind in {sp.kind for sp in ours}:
        mine = [i for i, sp in enumerate(ours) if sp.kind == kind]
        other = [q for q in theirs if q.kind == kind]
        if len(mine) == len(other):
            for i, q in zip(mine, other, strict=True):
                out[i] = q
            continue
        used: set = set()
        for i in mine:
            sp = ours[i]
            cands = [(abs(q.omega - sp.omega), j) for j, q in enumerate(other)
                     if j not in used and abs(q.omega - sp.omega) <= 0.1 * sp.omega]
            if cands:
                j = min(cands)[1]
                used.add(j)
                out[i] = other[j]
    return out


def with_modes(design, n: int):
    """The design with ``n`` modes in its own family: the exact rod and the distributed rod keep
    their model, the dissertation's single-mode forms become the Galerkin rod of (4.14) (N = 1
    is its single-mode form)."""
    if design.distributed or design.variant == "exact":
        return design.replace(modes=n)
    return design.replace(variant="galerkin", modes=n)


def max_modes(design) -> int:
    """The most modes :func:`with_modes` builds for the design (8 for the exact and the
    distributed rod, 12 for the Galerkin rods)."""
    from cranksynth.rod import distributed_model as continuum
    from cranksynth.rod import exact, galerkin

    if design.distributed:
        return continuum.MAX_MODES
    return exact.MAX_MODES if design.variant == "exact" else galerkin.MAX_MODES


def modal_convergence(design, omega: tuple[float, float] = (0.3, 5.0),
                      modes: tuple[int, ...] = (1, 2, 3, 4), near: float | None = 2.0,
                      known: dict | None = None) -> ModalConvergence:
    """Every LP/PD/NS and the instability width for N = 1, 2, ... flexural modes.

    Parameters
    ----------
    design : Design
        The rod (:func:`with_modes`): the exact rod keeps its model with each N
        (1..8); the dissertation's forms are replaced by the Galerkin form with
        each N (N = 1 is the single-mode "galerkin" variant).  A distributed
        design keeps its model, discretized for each N (1..8; minutes per N
        over a wide band, docs/distributed.md section 8.3).
    omega : (float, float)
        Speed range (the second mode sits near Omega = 4: the default reaches 5).
    modes : tuple of int
        Increasing numbers of modes, each 1..12.
    near : float or None
        A speed inside the principal parametric interval (None: no widths).
    known : dict, optional
        N -> (Branch, InstabilityInterval or None) computed already: the frequency response
        of ``with_modes(design, N)`` over ``omega`` at the default ContinuationOptions and its
        ``instability_width(..., near=near)`` (a study's own response and interval), used
        instead of computing them again.  A branch of another design, range, parameter or
        options, or a width near another speed, is a ParameterError.

    Returns
    -------
    ModalConvergence
        ``rows`` pairs each special point of the largest N with the same
        point for every other N (:func:`pair_points`).

    Raises
    ------
    ConvergenceError
        A frequency response failed for some N.
    """
    from cranksynth.rod.params import Design

    if not isinstance(design, Design):
        raise ParameterError("design", type(design).__name__, "a cranksynth.Design (the rod)")
    if isinstance(modes, (str, bytes)) or not hasattr(modes, "__iter__"):
        raise ParameterError("modes", modes, "a tuple of integers 1..12")
    ns = tuple(check_int("modes", n, 1, 12) for n in modes)
    if not ns or list(ns) != sorted(set(ns)):
        raise ParameterError("modes", modes, "distinct integers 1..12 in increasing order")
    lo, hi = check_range("omega", omega, lower=0.0)
    known = _checked_known(known or {}, design, ns, (lo, hi), near)
    branches: dict[int, Branch] = {}
    widths: dict[int, InstabilityInterval | None] = {}
    for n in ns:
        # the distributed rod resolves n modes with its own discretization
        d = with_modes(design, n)
        if n in known:
            branches[n], widths[n] = known[n]
            if not branches[n].complete:
                raise ParameterError("known", f"an incomplete branch with N = {n}",
                                     f"a complete frequency response over Omega {lo:g}..{hi:g}")
            continue
        branches[n] = frequency_response(d, omega=(lo, hi))
        if not branches[n].complete:
            lo_c, hi_c = branches[n].covered
            raise ConvergenceError(f"the frequency response with N = {n} modes covers Omega {lo_c:.6g}.."
                                   f"{hi_c:.6g}, not {lo:g}..{hi:g}: {branches[n].stop_detail}")
        widths[n] = instability_width(d, near=near) if near is not None else None
    top = branches[ns[-1]].special_points
    paired = {n: pair_points(top, branches[n].special_points) for n in ns}
    rows = []
    for k, sp in enumerate(top):
        row = {"kind": sp.kind, "label": sp.label, "omega": {}}
        prev = None
        for n in ns:
            q = paired[n][k]
            w = None if q is None else float(q.omega)
            row["omega"][str(n)] = w
            row.setdefault("change", {})[str(n)] = None if (w is None or prev is None) else w - prev
            prev = w
        rows.append(row)
    return ModalConvergence(ns, branches, widths, rows, (lo, hi))


def _checked_known(known: dict, design, ns: tuple[int, ...], omega: tuple[float, float],
                   near: float | None) -> dict:
    """``known`` of :func:`modal_convergence`, each entry checked to be what it would compute."""
    from dataclasses import replace

    from cranksynth.core.collocation import orbit_multiple
    from cranksynth.core.continuation import ContinuationOptions

    out = {}
    for n, entry in known.items():
        if n not in ns or not isinstance(entry, tuple) or len(entry) != 2:
            raise ParameterError("known", f"entry {n!r}",
                                 f"N in {list(ns)} -> (Branch, InstabilityInterval or None)")
        br, iv = entry
        d = with_modes(design, n)
        # frequency_response records the mesh it chose in its options: the rest must be the defaults
        ok = (isinstance(br, Branch) and br.kind == "orbit" and br.parameter == "omega" and br.design == d
              and br.k == orbit_multiple(d.model, None)
              and replace(br.options, collocation=replace(br.options.collocation, ntst=None))
              == ContinuationOptions()
              and tuple(float(v) for v in br.bounds.get("omega", ())) == tuple(omega))
        if not ok:
            raise ParameterError("known", f"the branch given for N = {n}",
                                 f"the default frequency response of this design with N = {n} over "
                                 f"Omega {omega[0]:g}..{omega[1]:g}")
        if (iv is None) != (near is None) or (iv is not None and (
                not isinstance(iv, InstabilityInterval) or iv.near != float(near))):
            raise ParameterError("known", f"the instability interval given for N = {n}",
                                 f"instability_width(..., near={near}) of this design with N = {n}")
        out[int(n)] = (br, iv)
    return out


# ---------------------------------------------------------------------------
# The mode count of the exact rod, chosen by convergence over a speed range
# ---------------------------------------------------------------------------

#: Absolute tolerance of :func:`mode_count`: on max|v|/L (the mid-span deflection over the rod
#: length) and on each special point's Omega.  A twentieth of the exact rod's 0.2 % accuracy
#: at the toolkit's validity bound max|v| = 0.02 (docs/exact.md section 4 and 5).
MODE_TOLERANCE = 1e-4

#: Most modes :func:`mode_count` computes by default.  N = 3 is confirmed by N = 4 and 5 (5
#: modes: about 2.5x N = 3's frequency response, docs/exact.md section 5); beyond, each mode
#: adds about half again to the cost and mode 6's stage block compiles for minutes.
MODE_CAP = 5

#: Within this distance in Omega of a fold (of either N) :func:`mode_count` does not compare
#: max|v|: the response's slope is unbounded there, so a difference in max|v| measures the
#: fold's shift, which is compared as the fold's Omega itself.
FOLD_MARGIN = 0.005


class ModeCountStatus(enum.StrEnum):
    """Whether :func:`mode_count` found a converged N (the ``status`` of a :class:`ModeCount`)."""

    CONVERGED = "converged"
    CAP_REACHED = "not converged at the cap"


@dataclass(frozen=True)
class PointChange:
    """One special point of N and how far it moves with N + 1 and N + 2 modes.

    Attributes
    ----------
    kind, label : str
        As :class:`~cranksynth.core.continuation.SpecialPoint` (LP, PD, NS, BP).
    omega : float
        Its Omega with N modes.
    change : float
        The largest |Omega(N + k) - Omega(N)|, k = 1, 2 (inf where N + k has no such point).
    """

    kind: str
    label: str
    omega: float
    change: float


@dataclass(frozen=True)
class ModeCount:
    """The mode count of the exact rod over a speed range (:func:`mode_count`).

    Attributes
    ----------
    modes : int
        The chosen N: the smallest whose response and special points N + 1 and N + 2 modes
        leave unchanged to ``tolerance``; the cap when none is (``status``).
    compared : tuple of int
        The mode counts computed (1..the last one needed).
    omega : (float, float)
        The speed range checked (lo == hi: one speed, an orbit).
    response_change : float
        max over the range of |max|v|(N + k) - max|v|(N)|, k = 1, 2, for the last N tested
        (the chosen one, or cap - 2 at the cap), in units of L.
    points : tuple of PointChange
        That N's special points and their changes.
    status : ModeCountStatus
        CONVERGED, or CAP_REACHED: N = cap - 2 was not confirmed by cap - 1 and cap modes, and
        ``modes`` is the cap, the most modes computed, with no check of its own.
    tolerance : float
        The absolute tolerance on max|v|/L and on Omega.
    design : Design
        The design with ``modes`` modes.
    """

    modes: int
    compared: tuple
    omega: tuple
    response_change: float
    points: tuple
    status: ModeCountStatus
    tolerance: float
    design: object

    @property
    def converged(self) -> bool:
        """Whether the chosen N was confirmed by N + 1 and N + 2 modes."""
        return self.status is ModeCountStatus.CONVERGED

    @property
    def ok(self) -> bool:
        """Whether the chosen N converged (``status`` CONVERGED): ``converged``."""
        return self.converged

    @property
    def message(self) -> str:
        """One line: the model, N, the range and the changes (:meth:`summary`)."""
        return self.summary()

    @property
    def point_change(self) -> float:
        """The largest change of a special point's Omega (0 without special points)."""
        return max((p.change for p in self.points), default=0.0)

    def summary(self) -> str:
        """One line: the model, N and the range it was checked over."""
        lo, hi = self.omega
        where = f"Omega {lo:.6g}" if lo == hi else f"Omega {lo:.6g}..{hi:.6g}"
        tested = self.modes if self.converged else self.modes - 2
        change = (f"max|v|/L changes by {self.response_change:.1e}"
                  + (f", special points by {self.point_change:.1e} in Omega" if self.points else ""))
        if self.converged:
            return (f"the exact rod with N = {self.modes} modes (converged over {where}: {tested + 1} "
                    f"and {tested + 2} modes leave it to {self.tolerance:g}; {change})")
        return (f"the exact rod with N = {self.modes} modes, the cap (NOT converged over {where}: "
                f"from {tested} to {tested + 1} and {tested + 2} modes {change}, tolerance "
                f"{self.tolerance:g})")

    def as_dict(self) -> dict:
        return {"model": "exact", "modes": self.modes, "compared": list(self.compared),
                "omega": list(self.omega), "response_change": self.response_change,
                "points": [{"kind": p.kind, "label": p.label, "omega": p.omega, "change": p.change}
                           for p in self.points],
                "status": self.status.value, "tolerance": self.tolerance, "summary": self.summary()}


def _nearest(branch: Branch, omega: float, amplitude: float, scale: float) -> int:
    """The point of ``branch`` nearest (omega, amplitude), amplitude scaled by ``scale``."""
    d = np.abs(branch.omega - omega) + np.abs(branch.amplitude - amplitude) / scale
    return int(np.argmin(d))


def _response_change(base: Branch, other: Branch, lo: float, hi: float) -> float:
    """max |max|v|(other) - max|v|(base)| at base's points, other's orbits solved at the same
    Omega from its nearest point (away from the folds: FOLD_MARGIN)."""
    from cranksynth.core.collocation import periodic_orbit

    folds = [sp.omega for b in (base, other) for sp in b.special_points if sp.kind == "LP"]
    scale = max(float(np.max(base.amplitude)), 1e-12) / max(hi - lo, 1e-12)
    worst = 0.0
    for i, w in enumerate(base.omega):
        if any(abs(w - f) < FOLD_MARGIN for f in folds):
            continue
        guess = other.orbit(_nearest(other, w, base.amplitude[i], scale))
        try:
            theirs = periodic_orbit(other.design, float(w), guess=guess)
        except ConvergenceError:
            return math.inf
        # both on the collocation polynomial (what branches store): within 2e-7 of the refined
        # amplitude at the default mesh, and a fiftieth of the refinement's cost
        worst = max(worst, abs(theirs.amplitude_fast - base.amplitude[i]))
    return worst


def _point_changes(base: Branch, others: list) -> tuple:
    """Each special point of ``base`` and its largest move to the branches ``others``."""
    paired = [pair_points(base.special_points, other.special_points) for other in others]
    out = []
    for i, sp in enumerate(base.special_points):
        change = 0.0
        for other, pairs in zip(others, paired, strict=True):
            # the counts of each kind must agree: a point that appears or vanishes is a change
            if len(other.points(sp.kind)) != len(base.points(sp.kind)) or pairs[i] is None:
                change = math.inf
                break
            change = max(change, abs(pairs[i].omega - sp.omega))
        out.append(PointChange(sp.kind, sp.label, float(sp.omega), change))
    for other in others:
        # a point the base has none of
        if {sp.kind for sp in other.special_points} - {sp.kind for sp in base.special_points}:
            extra = next(sp for sp in other.special_points if not base.points(sp.kind))
            out.append(PointChange(extra.kind, extra.label, float(extra.omega), math.inf))
    return tuple(out)


def _start_kernels(design, counts) -> None:
    """Start compiling the kernels of the exact rod's orbits with these mode counts."""
    from cranksynth.core.collocation import start_kernels as start_orbit_kernels
    from cranksynth.rod.reduced_model import start_stage_kernel

    # the first comparison needs three mode counts: their kernels compile in the background,
    # in parallel with each other and with the first count's numerics, rather than one
    # after the other as each count's first orbit asks for its own; each count's stage block
    # first, the longest build (N = 3's, at -O1: the first orbit waits for it)
    for n in counts:
        model = design.replace(modes=n).model
        start_stage_kernel(model)
        start_orbit_kernels(model)


def _speed_range(omega) -> tuple[float, float]:
    """``mode_count``'s speed (lo == hi) or range as (lo, hi), 0 < lo <= hi."""
    if isinstance(omega, (str, bytes)) or np.ndim(omega) not in (0, 1) or np.size(omega) not in (1, 2):
        raise ParameterError("omega", omega, "a speed or a pair (lo, hi) with 0 < lo <= hi")
    lo, hi = (check_finite("omega", float(w)) for w in np.broadcast_to(np.ravel(omega), 2)) \
        if np.size(omega) == 1 else (check_finite("omega", w) for w in omega)
    if not 0.0 < lo <= hi:
        raise ParameterError("omega", omega, "a speed or a pair (lo, hi) with 0 < lo <= hi")
    return lo, hi


def _mode_response(design, lo: float, hi: float):
    """The cold orbit at lo (lo == hi) or the frequency response over [lo, hi] of one mode
    count, which must cover the range."""
    from cranksynth.core.collocation import periodic_orbit

    if lo == hi:
        return periodic_orbit(design, lo)
    br = frequency_response(design, omega=(lo, hi))
    if not br.complete:
        c_lo, c_hi = br.covered
        raise ConvergenceError(f"the exact rod's frequency response with N = {design.modes} modes covers "
                               f"Omega {c_lo:.6g}..{c_hi:.6g}, not {lo:g}..{hi:g}: "
                               f"{br.stop_detail}")
    return br


def _mode_changes(base, others: list, lo: float, hi: float, tolerance: float) -> tuple[float, tuple]:
    """The largest change of the response from ``base`` to ``others`` (nan: not compared,
    a special point moved beyond ``tolerance`` already) and the special points' changes."""
    if lo == hi:
        return max(abs(o.amplitude - base.amplitude) for o in others), ()
    points = _point_changes(base, others)
    if not all(p.change <= tolerance for p in points):
        return math.nan, points
    change = 0.0
    for o in others:
        change = max(change, _response_change(base, o, lo, hi))
        if change > tolerance:
            break
    return change, points


def mode_count(design, omega: float | tuple[float, float], tolerance: float = MODE_TOLERANCE,
               cap: int = MODE_CAP, start: int = 1) -> ModeCount:
    """The exact rod's mode count N, chosen by modal convergence over a speed range.

    N = 1, 2, ... is taken until N + 1 *and* N + 2 modes leave the response and every
    special point unchanged to ``tolerance`` (absolute, in max|v|/L and in Omega).  Both,
    because the even modes barely move the mid-span: N = 2 adds almost nothing to N = 1's
    response while mode 3 adds 2.3 % at Omega 2.5 (docs/exact.md section 3), so a check of
    N + 1 alone would pass falsely.  Over a range, the response is compared at the points of
    N's frequency response (the other N's orbit solved at the same Omega from its own
    branch's nearest point), except within :data:`FOLD_MARGIN` of a fold, and the special
    points are paired by :func:`pair_points` (a point that appears or vanishes is an
    infinite change).  At one speed the cold orbits are compared (where several responses
    coexist, between two folds, each N's cold orbit may be another of them: the check then
    errs towards more modes).

    Parameters
    ----------
    design : Design
        The exact rod (``variant="exact"``); its ``modes`` is replaced.
    omega : float or (float, float)
        The speed (an orbit) or the range (a frequency response), 0 < lo <= hi.
    tolerance : float, default :data:`MODE_TOLERANCE` (1e-4)
        In (0, 0.1].
    cap : int, default :data:`MODE_CAP` (5)
        Most modes computed, 3..8 (exact.MAX_MODES).
    start : int, default 1
        The first N tried, 1..cap - 2: a check that only raises N from a count chosen
        elsewhere (the report starts from the Design's default, DEFAULT_MODES).

    Returns
    -------
    ModeCount
        ``status`` CONVERGED with the smallest confirmed N, or CAP_REACHED with N = cap.

    Raises
    ------
    ParameterError
        Not an exact-rod Design; omega, tolerance or cap out of range.
    ConvergenceError
        A frequency response of some N does not cover the range, or a cold orbit fails.

    Examples
    --------
    >>> import cranksynth as cs
    >>> mc = cs.mode_count(cs.Design(S=0.5, xi=0.01, mu2=0.02), omega=2.5)
    >>> mc.modes, mc.status.value
    (3, 'converged')
    """
    from cranksynth.rod.exact import MAX_MODES
    from cranksynth.rod.params import Design

    if not isinstance(design, Design) or design.variant != "exact":
        raise ParameterError("design", getattr(design, "variant", type(design).__name__),
                             "a cranksynth.Design of the exact rod (variant 'exact')")
    lo, hi = _speed_range(omega)
    tolerance = check_finite("tolerance", tolerance)
    if not 0.0 < tolerance <= 0.1:
        raise ParameterError("tolerance", tolerance, "(0, 0.1]")
    cap = check_int("cap", cap, 3, MAX_MODES)
    start = check_int("start", start, 1, cap - 2)
    _start_kernels(design, range(start, start + 3))
    solved: dict = {}

    def result(n: int):
        if n not in solved:
            solved[n] = _mode_response(design.replace(modes=n), lo, hi)
        return solved[n]

    for n in range(start, cap - 1):
        base, others = result(n), [result(n + 1), result(n + 2)]
        change, points = _mode_changes(base, others, lo, hi, tolerance)
        if change <= tolerance and all(p.change <= tolerance for p in points):  # nan: False
            return ModeCount(n, tuple(sorted(solved)), (lo, hi), change, points,
                             ModeCountStatus.CONVERGED, tolerance, design.replace(modes=n))
    return ModeCount(cap, tuple(sorted(solved)), (lo, hi), change, points, ModeCountStatus.CAP_REACHED,
                     tolerance, design.replace(modes=cap))
