"""Natural frequencies, the Campbell diagram and modal convergence.

* :func:`natural_frequencies` -- the frequencies of the linearization about
  the undeformed rod (the state x = 0; a rod with a slider force: its static
  state compressed by the force's mean, or its value at a crank angle): at rest (``omega = 0``) the
  eigenvalues of ``df/dx``; at a crank speed, of ``df/dx`` averaged over one
  crank revolution (frozen crank-angle averaging: the parametric terms with
  zero mean drop out, the centrifugal ones, ``phi'^2`` and the mean of the
  slider's inertia, stay).  Each damped pair ``-zeta w +- i w sqrt(1 - zeta^2)``
  gives its undamped natural frequency ``w = |lambda|``.
* :func:`campbell` -- those frequencies against the crank speed beside the
  crank-order lines ``k Omega``, with every crossing located: the speeds where
  an order of the excitation meets a natural frequency.
* :func:`modal_convergence` -- the special points and the instability width of
  the Galerkin rod for N = 1, 2, ... modes side by side (does an answer of the
  single-mode model survive more modes?).

Frequencies are dimensionless, in units of omega_1t (the rod's first
flexural frequency); ``Scales.rpm_from_omega`` turns them into crank speeds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .collocation import averaged_jacobian
from .continuation import Branch, InstabilityInterval, frequency_response, instability_width
from .continuation.api import check_range
from .errors import ConvergenceError, ParameterError, check_int
from .models.base import check_system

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
        A rod with a slider force (the distributed rod) is linearized about
        its static state at rest under a constant end force, so its bending
        frequencies carry the compression's geometric stiffness: the force's
        cycle mean (None, the default) or its value at this crank angle [deg].
        Refused (ParameterError) for a rod without a slider force.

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
    if crank_angle_deg is not None and getattr(design.model, "slider_force", None) is None:
        raise ParameterError("crank_angle_deg", crank_angle_deg, "None for a rod without a slider force",
                             "the angle picks the slider force's preload")
    own = getattr(design.model, "natural_frequencies", None)
    if own is not None:
        extra = {} if crank_angle_deg is None else {"crank_angle_deg": crank_angle_deg}
        return np.sort(np.asarray(own(design, omega, kind, **extra), float))
    if kind == "axial":
        raise ParameterError("kind", kind, "'all' or 'transverse' (this model has no axial field)")
    if crank_angle_deg is not None:
        # the exact rod's frequencies come from its linearization about the straight rod,
        # averaged over a revolution: the force's mean, never one crank angle's value
        raise ParameterError("crank_angle_deg", crank_angle_deg, "None for this rod",
                             "its frequencies carry the slider force's cycle mean, from the "
                             "linearization averaged over a revolution")
    lam = np.linalg.eigvals(averaged_jacobian(design, omega))
    osc = lam[lam.imag > 1e-12 * np.maximum(1.0, np.abs(lam))]
    return np.sort(np.abs(osc))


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
                "crossings": [{"order": c.order, "mode": c.mode, "omega": c.omega, "frequency": c.frequency}
                              for c in self.crossings]}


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


def modal_family(design, modes: int):
    """The design's rod with ``modes`` flexural modes, for comparisons of mode counts.

    A distributed design keeps its model, discretized for N modes; a reduced exact rod
    with a pin offset or a slider force keeps its model too (the Galerkin rods have
    neither: ``Design`` refuses them there), N = 1..8; every other design is the Galerkin
    rod of N modes (N = 1 is the single-mode "galerkin" variant), 1..12.
    """
    if design.distributed or (design.variant == "exact"
                              and (design.offset != 0.0 or design.slider_force is not None)):
        return design.replace(modes=modes)
    return design.replace(variant="galerkin", modes=modes)


def modal_family_max_modes(design) -> int:
    """The most modes :func:`modal_family` builds for the design (8 for the distributed
    rod and a loaded exact rod, 12 for the Galerkin rods)."""
    from .models import continuum, exact, galerkin

    if design.distributed:
        return continuum.MAX_MODES
    return exact.MAX_MODES if modal_family(design, 1).variant == "exact" else galerkin.MAX_MODES


def modal_convergence(design, omega: tuple[float, float] = (0.3, 5.0),
                      modes: tuple[int, ...] = (1, 2, 3, 4), near: float | None = 2.0) -> ModalConvergence:
    """Every LP/PD/NS and the instability width for N = 1, 2, ... flexural modes.

    Parameters
    ----------
    design : Design
        The rod; its modes and variant are replaced by the Galerkin form with
        each N (N = 1 is the single-mode "galerkin" variant).  A distributed
        design keeps its model, discretized for each N (1..8; minutes per N
        over a wide band, docs/distributed.md section 8.3), and so does an exact
        rod with a pin offset or a slider force (1..8; :func:`modal_family`).
    omega : (float, float)
        Speed range (the second mode sits near Omega = 4: the default reaches 5).
    modes : tuple of int
        Increasing numbers of modes, each 1..12.
    near : float or None
        A speed inside the principal parametric interval (None: no widths).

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
    from .params import Design

    if not isinstance(design, Design):
        raise ParameterError("design", type(design).__name__, "a cranksynth.Design (the rod)")
    if isinstance(modes, (str, bytes)) or not hasattr(modes, "__iter__"):
        raise ParameterError("modes", modes, "a tuple of integers 1..12")
    ns = tuple(check_int("modes", n, 1, 12) for n in modes)
    if not ns or list(ns) != sorted(set(ns)):
        raise ParameterError("modes", modes, "distinct integers 1..12 in increasing order")
    lo, hi = check_range("omega", omega, lower=0.0)
    branches: dict[int, Branch] = {}
    widths: dict[int, InstabilityInterval | None] = {}
    for n in ns:
        # the distributed rod resolves n modes with its own discretization
        d = modal_family(design, n)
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
