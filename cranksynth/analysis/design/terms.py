"""Objectives and constraints of design problems, with exact gradients.

Every term evaluates at a configured system (a rod Design, or any model's
``model.at(...)``) to a :class:`TermValue`: a vector of values (one per speed
sample, so minimax objectives and band constraints linearize sample by
sample) and their gradients with respect to the design parameters (the
model's parameters but omega; the rod: S, xi, mu2, mu3, mu4).  Objectives
are minimized (their scalar value is the max over samples); constraints are
``g >= 0`` sample by sample.

Gradients come from :mod:`cranksynth.core.sensitivity` (implicit function theorem
on the collocation system); no finite differences.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cranksynth._util.fields import strict_fields
from cranksynth.core import sensitivity as se
from cranksynth.core.collocation import CollocationOptions, PeriodicOrbit, periodic_orbit
from cranksynth.core.continuation import ContinuationOptions, IntervalStatus, frequency_response, natural
from cranksynth.core.continuation import instability_width as _instability_width
from cranksynth.core.floquet import jury_margins
from cranksynth.errors import (
    ConvergenceError,
    InfeasibleDesign,
    ParameterError,
    check_finite,
    check_int,
    check_nonnegative,
    check_omega,
    check_positive,
)


@dataclass(frozen=True)
class TermValue:
    """Values and gradients of one term at one design.

    Attributes
    ----------
    values : (m,) ndarray
    grads : (m, nd) ndarray
        d value / d (design parameters), the model's order (the rod: S, xi,
        mu2, mu3, mu4).
    labels : tuple of str
        One per value, e.g. ``"h2@0.5"``.
    info : dict
        Term-specific detail (special points found, the worst sample...).
    """

    values: np.ndarray
    grads: np.ndarray
    labels: tuple
    info: dict = field(default_factory=dict)


class EvalCache:
    """Orbits and branches of one design, shared by all terms of a problem."""

    def __init__(self, design, collocation: CollocationOptions | None = None) -> None:
        self.design = design
        self.col = collocation or CollocationOptions()
        self._orbits: dict[float, PeriodicOrbit] = {}
        self._branches: dict[tuple, object] = {}
        self._widths: dict[float, object] = {}

    def orbit(self, omega: float, guess: PeriodicOrbit | None = None) -> PeriodicOrbit:
        key = round(float(omega), 12)
        if key not in self._orbits:
            if guess is None and self._orbits:
                near = min(self._orbits, key=lambda w: abs(w - key))
                guess = self._orbits[near] if abs(near - key) < 0.1 else None
            self._orbits[key] = periodic_orbit(self.design, float(omega), guess=guess,
                                               options=self.col)
        return self._orbits[key]

    def sweep(self, omegas) -> list[PeriodicOrbit]:
        """Orbits at increasing speeds, each warm-started from the previous
        (follows the branch the way a run-up of the machine does)."""
        return list(natural(self.design, omegas, corrector=lambda w, g: self.orbit(w, guess=g)).require())

    def branch(self, lo: float, hi: float):
        key = (round(lo, 12), round(hi, 12))
        if key not in self._branches:
            self._branches[key] = frequency_response(
                self.design, omega=(lo, hi), options=ContinuationOptions(collocation=self.col))
        return self._branches[key]

    def computed_branch(self, lo: float, hi: float):
        """The branch :meth:`branch` continued over [lo, hi] already, or None."""
        return self._branches.get((round(lo, 12), round(hi, 12)))

    def width(self, near: float, omega):
        key = (near, omega)
        if key not in self._widths:
            self._widths[key] = _instability_width(self.design, near=near, omega=omega)
        return self._widths[key]


def _label(system) -> str:
    fn = getattr(system, "label", None)
    return fn() if callable(fn) else repr(system)
#: Most speed samples a band term may ask for: each is a periodic orbit (and its
#: gradient) per optimizer iteration, so more is a mistake, not a finer answer.
MAX_SAMPLES = 1000


def _omega_arg(omega, name: str = "omega"):
    """A speed (float) or a band (lo, hi) with 0 < lo < hi, checked; lists become tuples."""
    if isinstance(omega, (list, tuple, np.ndarray)) and np.ndim(omega) >= 1:
        if len(omega) != 2:
            raise ParameterError(name, omega, "a speed > 0 or a band [lo, hi] with 0 < lo < hi")
        lo, hi = (check_omega(w, name) for w in omega)
        if not lo < hi:
            raise ParameterError(name, omega, "a speed or a band (lo, hi) with lo < hi")
        return (lo, hi)
    return check_omega(omega, name)


def _samples_arg(samples) -> int:
    return check_int("samples", samples, 2, MAX_SAMPLES)


def _speeds(omega, samples: int) -> np.ndarray:
    omega = _omega_arg(omega)
    if not isinstance(omega, tuple):
        return np.array([omega])
    return np.linspace(omega[0], omega[1], _samples_arg(samples))


def _normalize(term, **checked) -> None:
    """Store checked (normalized) field values on a frozen term."""
    for k, v in checked.items():
        object.__setattr__(term, k, v)


def _fmt(v) -> str:
    if isinstance(v, tuple):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def _omega_of(label: str) -> str:
    """The speed in a sample label ``"h2@0.5<=1e-06"`` -> ``"0.5"``."""
    return label.split("@", 1)[1].split("<", 1)[0] if "@" in label else "?"


def _design_grad(g: np.ndarray) -> np.ndarray:
    # the parameter vector ends with omega; the design parameters come first
    return np.asarray(g)[:-1]


class Term:
    """Base class: ``evaluate(cache) -> TermValue``; ``name`` for reports."""

    name = "term"

    def evaluate(self, cache: EvalCache) -> TermValue:  # pragma: no cover - interface
        raise NotImplementedError

    def as_dict(self) -> dict:
        d = {k: v for k, v in self.__dict__.items() if not k.startswith("_")}
        d["type"] = self.name
        return d

    def spec(self) -> str:
        """The term as the user wrote it: ``superharmonic_limit (order = 2, omega = 0.5, ...)``."""
        single = not isinstance(getattr(self, "omega", ()), tuple)     # samples mean nothing then
        fields = ", ".join(f"{k} = {_fmt(v)}" for k, v in self.as_dict().items()
                           if k != "type" and not isinstance(v, (Term, dict, list))
                           and not (k == "samples" and single))
        return f"{self.name} ({fields})" if fields else self.name

    def sample_part(self, label: str) -> str:
        """Which of several samples at one speed ``label`` is ("" if there is one)."""
        return ""

    def violation(self, label: str, value: float) -> str:
        """What a negative constraint sample ``label`` = ``value`` means, in the user's terms."""
        return f"its sample at Omega = {_omega_of(label)} is violated by {-value:.3g}"


# ---------------------------------------------------------------------------
# Objectives
# ---------------------------------------------------------------------------


@strict_fields
@dataclass(frozen=True, eq=False)
class SuperharmonicAmplitude(Term):
    """Amplitude 2|c_order| of the order-th harmonic of the periodic response.

    At one speed, or its peak over a band (minimax by epigraph): the values
    are those at the ``samples`` speeds plus, when the largest lies between
    them, at the located peak (a warm-started sweep resolving the resonance
    width ~ mu2/order, then a secant on dA/dOmega = 0; ``info["omega_peak"]``),
    whose gradient at fixed Omega is exact by the envelope theorem.
    """

    order: int = 2
    omega: float | tuple = 0.5
    samples: int = 9
    name = "superharmonic_amplitude"

    def __post_init__(self) -> None:
        _normalize(self, order=check_int("order", self.order, 1), omega=_omega_arg(self.omega),
                   samples=_samples_arg(self.samples))

    def evaluate(self, cache: EvalCache) -> TermValue:
        ws = _speeds(self.omega, self.samples)
        orbits = cache.sweep(ws)
        info = {}
        if len(ws) > 1:
            # a resonance peak between the samples joins them, so the band
            # limit holds over the band, not only at the samples
            k = int(self.order)
            peak = _band_peak(cache, self.omega, lambda o: se.harmonic_gradient(o, k * o.k), k, self.samples)
            if peak is not None:
                orbits.append(peak)
                info["omega_peak"] = peak.omega
        vals, grads, labels = [], [], []
        for orb in orbits:
            # the crank order's index among the harmonics of the orbit's base frequency
            # Omega / k (k = 2 for a four-stroke slider force)
            a, g = se.harmonic_gradient(orb, int(self.order) * orb.k)
            vals.append(a)
            grads.append(_design_grad(g))
            labels.append(f"h{self.order}@{orb.omega:.6g}")
        return TermValue(np.array(vals), np.array(grads), tuple(labels), info)


@strict_fields
@dataclass(frozen=True, eq=False)
class PeakAmplitude(Term):
    """Largest max|v| of the response over a band (e.g. the bent primary
    resonance).  The branch is continued over the band; the value is the
    largest amplitude on it and the gradient that of the amplitude at that
    point with Omega fixed (envelope theorem: d/dOmega = 0 at an interior peak).
    """

    omega: tuple = (0.8, 1.1)
    name = "peak_amplitude"

    def __post_init__(self) -> None:
        om = _omega_arg(self.omega)
        if not isinstance(om, tuple):
            raise ParameterError("omega", self.omega, "a band [lo, hi] with 0 < lo < hi")
        _normalize(self, omega=om)

    def evaluate(self, cache: EvalCache) -> TermValue:
        lo, hi = self.omega
        br = cache.branch(lo, hi)
        i = int(np.argmax(br.amplitude))
        orb = br.orbit(i)
        refined = False
        if 0 < i < len(br) - 1:
            # The largest of the continuation points is not the peak: move to
            # dA/dOmega = 0, so value and envelope-theorem gradient are those
            # of the true (smooth) maximum, not of a sample whose speed jumps
            # with the design.
            orb, refined = _refine_peak(br, i, orb, cache.col)
        a, g = se.amplitude_gradient(orb)
        return TermValue(np.array([a]), np.array([_design_grad(g)]), (f"peak@{orb.omega:.6g}",),
                         {"omega_peak": orb.omega, "refined": refined})


def _refine_max(fn, solve, o_a: PeriodicOrbit, o_b: PeriodicOrbit, w_lo: float, w_hi: float,
                tol: float = 1e-11, max_iter: int = 12):
    """Secant iteration on d fn / dOmega = 0 from the orbits o_a, o_b.

    ``fn(orbit) -> (value, gradient over p)`` (Omega last); ``solve(w, guess)``
    computes an orbit.  Returns the orbit at the local maximum, or None when
    the iteration leaves [w_lo, w_hi], fails or does not converge.
    """
    def slope(o):
        return float(fn(o)[1][-1])

    a, b = (o_a.omega, slope(o_a)), (o_b.omega, slope(o_b))
    cur = o_b
    for _ in range(max_iter):
        if b[1] == a[1]:
            return None
        w = b[0] - b[1] * (b[0] - a[0]) / (b[1] - a[1])
        if not w_lo <= w <= w_hi:
            return None
        try:
            cur = solve(w, cur)
        except ConvergenceError:
            return None
        a, b = b, (w, slope(cur))
        if abs(b[0] - a[0]) < tol:
            return cur
    return None


def _refine_peak(br, i: int, orb: PeriodicOrbit, col: CollocationOptions):
    """The maximum of max|v| near branch point i (and its neighbours), on the
    branch's mesh.  Returns (orbit, refined)."""
    from dataclasses import replace

    opts = replace(col, ntst=orb.ntst)
    w_lo, w_hi = sorted((float(br.omega[i - 1]), float(br.omega[i + 1])))
    fn = se.amplitude_gradient
    j = i + 1 if fn(orb)[1][-1] > 0 else i - 1
    best = _refine_max(fn, lambda w, g: periodic_orbit(br.design, w, guess=g, options=opts),
                       orb, br.orbit(j), w_lo, w_hi)
    if best is None or best.amplitude < orb.amplitude - 1e-15:
        return orb, False
    return best, True


def _band_peak(cache: EvalCache, omega: tuple, fn, order: int, samples: int):
    """The orbit where ``fn`` (value, gradient) peaks over a band, between the
    samples: a warm-started sweep fine enough to resolve an order-``order``
    superharmonic resonance (half-width about mu2/order in Omega), then a
    secant refinement of the best sweep point.  None when the peak is at a
    band end (a sample already) or cannot be refined.
    """
    lo, hi = omega
    width = max(cache.design.mu2, 1e-3) / (2.0 * max(int(order), 1))
    n = int(min(400, max(4 * (int(samples) - 1) + 1, math.ceil((hi - lo) / width) + 1)))
    ws = np.linspace(lo, hi, n)
    orbits = cache.sweep(ws)
    vals = np.array([fn(o)[0] for o in orbits])
    i = int(np.argmax(vals))
    if i in (0, n - 1):
        return None
    o = orbits[i]
    j = i + 1 if fn(o)[1][-1] > 0 else i - 1
    best = _refine_max(fn, lambda w, g: cache.orbit(w, guess=g), o, orbits[j],
                       float(ws[i - 1]), float(ws[i + 1]))
    if best is None or fn(best)[0] < vals[i]:
        return o
    return best


@strict_fields
@dataclass(frozen=True, eq=False)
class InstabilityWidth(Term):
    """Width PD2 - PD1 of the principal parametric instability interval.

    Gradient: dOmega_PD2/dp - dOmega_PD1/dp from the extended system.  An end
    outside the search range is held at the range bound (the width is then a
    lower bound and ``info["complete"]`` is False); a closed interval has
    width 0 and gradient 0.
    """

    near: float = 2.0
    omega: tuple | None = None
    name = "instability_width"

    def __post_init__(self) -> None:
        om = None if self.omega is None else _omega_arg(self.omega)
        if om is not None and not isinstance(om, tuple):
            raise ParameterError("omega", self.omega, "None or a search band [lo, hi] with 0 < lo < hi")
        near = check_omega(self.near, "near")
        if om is not None and not om[0] < near < om[1]:
            raise ParameterError("near", self.near, f"inside the search band omega = {_fmt(om)}")
        _normalize(self, near=near, omega=om)

    def evaluate(self, cache: EvalCache) -> TermValue:
        iv = cache.width(self.near, self.omega)
        if iv.status is IntervalStatus.OTHER_INSTABILITY:
            mults = ", ".join(f"{m:.4g}" for m in iv.multipliers if abs(m) > 1.0)
            raise InfeasibleDesign(f"the instability width near Omega={self.near:g} is undefined at "
                                   f"{_label(cache.design)}: the response there is unstable for another "
                                   f"reason (multipliers {mults}), so no parametric interval exists")
        g = np.zeros(len(cache.design.model.design_parameters))
        if iv.pd2 is not None:
            g += _design_grad(se.special_point_gradient(iv.pd2))
        if iv.pd1 is not None:
            g -= _design_grad(se.special_point_gradient(iv.pd1))
        return TermValue(np.array([iv.width]), g[None, :], (f"width@{self.near:g}",),
                         {"complete": iv.complete,
                          "pd1": None if iv.pd1 is None else iv.pd1.omega,
                          "pd2": None if iv.pd2 is None else iv.pd2.omega})


@strict_fields
@dataclass(frozen=True, eq=False)
class DampingCost(Term):
    """Linear cost of treatments: sum_k weight_k * p_k (the rod: damping mu2, mu3, mu4)."""

    weights: dict = field(default_factory=lambda: {"mu2": 1.0})
    name = "damping_cost"

    def __post_init__(self) -> None:
        if not isinstance(self.weights, dict) or not self.weights:
            raise ParameterError("weights", self.weights,
                                 "a table {parameter = weight, ...} of weights >= 0 (the rod: mu2, mu3, mu4)")
        clean = {}
        for k, w in self.weights.items():
            if not isinstance(k, str) or not k.isidentifier():
                raise ParameterError("weights", k, "parameter names (the rod: mu2, mu3, mu4)")
            clean[k] = check_nonnegative(f"weights.{k}", w)
        _normalize(self, weights=clean)

    def evaluate(self, cache: EvalCache) -> TermValue:
        fields = cache.design.model.design_parameters
        g = np.zeros(len(fields))
        v = 0.0
        for k, w in self.weights.items():
            if k not in fields:
                raise ParameterError("weights", k, f"parameters of the model: {', '.join(fields)}")
            g[fields.index(k)] = w
            v += w * cache.design.value(k)
        return TermValue(np.array([v]), g[None, :], ("damping_cost",))


@strict_fields
@dataclass(frozen=True, eq=False)
class Weighted(Term):
    """Weighted sum of objectives: sum_k w_k * max_j term_k,j."""

    terms: tuple = ()
    name = "weighted"

    def __post_init__(self) -> None:
        if not isinstance(self.terms, (tuple, list)) or not self.terms:
            raise ParameterError("terms", self.terms, "a non-empty list of (weight, objective)")
        clean = []
        for item in self.terms:
            if not isinstance(item, (tuple, list)) or len(item) != 2:
                raise ParameterError("terms", item, "(weight, objective) pairs")
            w, t = item
            if not isinstance(t, Term) or isinstance(t, Weighted):
                raise ParameterError("terms", t, "objective terms (not nested weighted sums)")
            clean.append((check_nonnegative("weight", w), t))
        _normalize(self, terms=tuple(clean))

    def as_dict(self) -> dict:
        return {"type": self.name, "terms": [{"weight": w, **t.as_dict()} for w, t in self.terms]}


# ---------------------------------------------------------------------------
# Constraints (g >= 0)
# ---------------------------------------------------------------------------


@strict_fields
@dataclass(frozen=True, eq=False)
class FloquetMargin(Term):
    """Spectral radius of the monodromy <= rho_max at every speed of a band.

    Linearized as the Jury conditions on M / rho_max at the band samples
    (three smooth inequalities in (tr M, det M) per sample) for a two-state
    model, as ``rho_max - |lambda_1|`` with the exact gradient of the leading
    multiplier's modulus for more states.  The branch is
    also continued over the band: any LP/PD inside is reported, and the
    branch point of largest spectral radius is added as an extra sample, so
    an instability between samples cannot slip through.
    """

    omega: tuple = (0.3, 0.8)
    rho_max: float = 0.98
    samples: int = 9
    name = "floquet_margin"

    def __post_init__(self) -> None:
        om = _omega_arg(self.omega)
        if not isinstance(om, tuple):
            raise ParameterError("omega", self.omega, "a band [lo, hi] with 0 < lo < hi")
        r = check_positive("rho_max", self.rho_max)
        if r > 1.0:
            raise ParameterError("rho_max", r, "(0, 1]")
        _normalize(self, omega=om, rho_max=r, samples=_samples_arg(self.samples))

    def sample_part(self, label: str) -> str:
        return {"jury1": "multiplier product", "jury2": "+1 side", "jury3": "-1 side"}.get(
            label.split("@", 1)[0], "")

    def violation(self, label: str, value: float) -> str:
        # the three Jury conditions of M / rho_max (floquet.jury_margins), in words
        where = {"jury1": "a complex pair of Floquet multipliers (their product, det M)",
                 "jury2": "a real Floquet multiplier near +1 (a fold side)",
                 "jury3": "a real Floquet multiplier near -1 (a period-doubling side)"}
        what = where.get(label.split("@", 1)[0], "a Floquet multiplier")
        return (f"at Omega = {_omega_of(label)} {what} lies outside the disc |mu| <= rho_max = "
                f"{self.rho_max:g}")

    def evaluate(self, cache: EvalCache) -> TermValue:
        lo, hi = self.omega
        br = cache.branch(lo, hi)
        ws = list(_speeds(self.omega, self.samples))
        rho_branch = np.abs(br.multipliers).max(axis=1)
        iw = int(np.argmax(rho_branch))
        inside = [sp for sp in br.special_points if lo < sp.omega < hi]
        orbits = cache.sweep(ws)
        # the worst point of the continued branch joins the samples
        orbits.append(br.orbit(iw))
        vals, grads, labels = [], [], []
        rho = self.rho_max
        for orb in orbits:
            M = orb.monodromy
            if M.shape[0] == 2:
                # Jury's conditions: smooth in (tr M, det M), exact for a 2 x 2 M
                gtr = _design_grad(se.monodromy_function_gradient(orb, "trace"))
                gdet = _design_grad(se.monodromy_function_gradient(orb, "det"))
                m = jury_margins(M, rho)
                dm = np.array([-gdet, gdet / rho - gtr, gdet / rho + gtr])
                vals.extend(m)
                grads.extend(dm)
                labels.extend(f"jury{k + 1}@{orb.omega:.6g}" for k in range(3))
            else:
                # n > 2: the spectral radius itself (smooth where the leading multiplier is simple)
                r, gr = se.spectral_radius_gradient(orb)
                vals.append(rho - r)
                grads.append(-_design_grad(gr))
                labels.append(f"radius@{orb.omega:.6g}")
        info = {"max_spectral_radius": float(rho_branch.max()),
                "omega_worst": float(br.omega[iw]),
                "special_points": [(sp.kind, sp.omega) for sp in inside]}
        return TermValue(np.array(vals), np.array(grads), tuple(labels), info)


@strict_fields
@dataclass(frozen=True, eq=False)
class AmplitudeLimit(Term):
    """max|v| <= max_amplitude at one speed, or over a band: at its samples
    and at the located peak between them (as in :class:`SuperharmonicAmplitude`)."""

    omega: float | tuple = 0.5
    max_amplitude: float = 0.01
    samples: int = 9
    name = "amplitude_limit"

    def __post_init__(self) -> None:
        _normalize(self, omega=_omega_arg(self.omega), samples=_samples_arg(self.samples),
                   max_amplitude=check_positive("max_amplitude", self.max_amplitude))

    def violation(self, label: str, value: float) -> str:
        return (f"max|v| at Omega = {_omega_of(label)} is {self.max_amplitude - value:.4g}, above "
                f"max_amplitude = {self.max_amplitude:g}")

    def evaluate(self, cache: EvalCache) -> TermValue:
        vals, grads, labels = [], [], []
        orbits = cache.sweep(_speeds(self.omega, self.samples))
        if np.ndim(self.omega) == 1:
            peak = _band_peak(cache, self.omega, se.amplitude_gradient, 1, self.samples)
            if peak is not None:
                orbits.append(peak)
        for orb in orbits:
            a, g = se.amplitude_gradient(orb)
            vals.append(self.max_amplitude - a)
            grads.append(-_design_grad(g))
            labels.append(f"amp@{orb.omega:.6g}")
        return TermValue(np.array(vals), np.array(grads), tuple(labels))


@strict_fields
@dataclass(frozen=True, eq=False)
class SuperharmonicLimit(Term):
    """Harmonic amplitude 2|c_order| <= max_amplitude (one speed or a band)."""

    order: int = 2
    omega: float | tuple = 0.5
    max_amplitude: float = 1e-3
    samples: int = 9
    name = "superharmonic_limit"

    def __post_init__(self) -> None:
        _normalize(self, order=check_int("order", self.order, 1), omega=_omega_arg(self.omega),
                   samples=_samples_arg(self.samples),
                   max_amplitude=check_positive("max_amplitude", self.max_amplitude))

    def violation(self, label: str, value: float) -> str:
        return (f"the order-{self.order} harmonic amplitude 2|c_{self.order}| at Omega = {_omega_of(label)} "
                f"is {self.max_amplitude - value:.4g}, above max_amplitude = {self.max_amplitude:g}")

    def evaluate(self, cache: EvalCache) -> TermValue:
        tv = SuperharmonicAmplitude(self.order, self.omega, self.samples).evaluate(cache)
        return TermValue(self.max_amplitude - tv.values, -tv.grads,
                         tuple(f"{lab}<={self.max_amplitude:g}" for lab in tv.labels), tv.info)


@strict_fields
@dataclass(frozen=True, eq=False)
class ObjectiveLimit(Term):
    """Any objective term kept below a bound: ``bound - term >= 0`` (the
    epsilon-constraint of Pareto fronts)."""

    term: Term = None
    bound: float = 0.0
    name = "objective_limit"

    def __post_init__(self) -> None:
        if not isinstance(self.term, Term):
            raise ParameterError("term", self.term, "an objective term")
        _normalize(self, bound=check_finite("bound", self.bound))

    def spec(self) -> str:
        return f"objective_limit (bound = {self.bound:g} on {self.term.spec()})"

    def violation(self, label: str, value: float) -> str:
        return (f"{self.term.name} at Omega = {_omega_of(label)} is {self.bound - value:.4g}, above "
                f"bound = {self.bound:g}")

    def evaluate(self, cache: EvalCache) -> TermValue:
        tv = evaluate_objective(self.term, cache)
        return TermValue(self.bound - tv.values, -tv.grads,
                         tuple(f"{lab}<={self.bound:g}" for lab in tv.labels), tv.info)

    def as_dict(self) -> dict:
        return {"type": self.name, "bound": self.bound, "term": self.term.as_dict()}


def evaluate_objective(term: Term, cache: EvalCache) -> TermValue:
    """Evaluate an objective; a weighted sum returns its terms' values scaled
    by their weights (the scalar objective is the sum of their maxima)."""
    if isinstance(term, Weighted):
        vals, grads, labels, info = [], [], [], {"groups": []}
        for w, t in term.terms:
            tv = term_value = t.evaluate(cache)
            info["groups"].append((len(vals), len(vals) + len(tv.values)))
            vals.extend(w * term_value.values)
            grads.extend(w * term_value.grads)
            labels.extend(tv.labels)
        return TermValue(np.array(vals), np.array(grads), tuple(labels), info)
    tv = term.evaluate(cache)
    return TermValue(tv.values, tv.grads, tv.labels, {**tv.info, "groups": [(0, len(tv.values))]})


def scalar_objective(tv: TermValue) -> float:
    """Sum over groups of the maximum within each group."""
    return float(sum(tv.values[a:b].max() for a, b in tv.info["groups"]))


#: Names accepted in problem files and by :func:`make_term`.
OBJECTIVES = {"superharmonic_amplitude": SuperharmonicAmplitude, "peak_amplitude": PeakAmplitude,
              "instability_width": InstabilityWidth, "damping_cost": DampingCost,
              "weighted": Weighted}
CONSTRAINTS = {"floquet_margin": FloquetMargin, "amplitude_limit": AmplitudeLimit,
               "superharmonic_limit": SuperharmonicLimit, "objective_limit": ObjectiveLimit}

#: The limit field of each constraint: a table of a file must give it (:func:`make_term`).
LIMITS = {"floquet_margin": "rho_max", "amplitude_limit": "max_amplitude",
          "superharmonic_limit": "max_amplitude", "objective_limit": "bound"}


def _tuplify(v):
    return tuple(v) if isinstance(v, list) else v


def make_term(spec: dict, kinds: dict, where: str = "") -> Term:
    """Build a term from a dict ``{"type": name, **fields}`` (problem files).

    Parameters
    ----------
    spec : dict
        The table: ``type`` and the term's fields.
    kinds : dict
        :data:`OBJECTIVES` or :data:`CONSTRAINTS`.
    where : str, optional
        Where the table is (``"[objective]"``, ``"[[constraints]] 2"``), for messages.

    Raises
    ------
    ParameterError
        No or an unknown type, an unknown field (with a did-you-mean), a
        constraint without its limit (:data:`LIMITS`), or a field's value
        out of range or of the wrong type; named by the field.
    """
    from cranksynth._util.tables import suggestion

    at = f" in {where}" if where else ""
    if not isinstance(spec, dict) or "type" not in spec:
        raise ParameterError("type", spec, f"a table with a 'type' among {sorted(kinds)}", at.strip())
    spec = dict(spec)
    kind = spec.pop("type")
    if not isinstance(kind, str) or kind not in kinds:
        raise ParameterError("type", kind, f"one of {sorted(kinds)}",
                             "; ".join(x for x in (suggestion(kind, kinds), at.strip()) if x))
    cls = kinds[kind]
    allowed = [f for f in cls.__dataclass_fields__ if not f.startswith("_")]
    unknown = [k for k in spec if k not in allowed]
    if unknown:
        why = "; ".join(x for x in (suggestion(unknown[0], allowed), at.strip()) if x)
        raise ParameterError(str(unknown[0]), spec[unknown[0]], f"a field of {kind}: {', '.join(allowed)}",
                             why)
    limit = LIMITS.get(kind) if kinds is CONSTRAINTS else None
    if limit is not None and limit not in spec:
        # a constraint's limit is the designer's requirement: a default would be one nobody set
        raise ParameterError(limit, None, f"a value: a {kind} constraint states its limit",
                             at.strip())
    if kind == "weighted":
        spec["terms"] = _weighted_parts(spec.pop("terms", []), where)
    if kind == "objective_limit":
        if not isinstance(spec.get("term"), dict):
            raise ParameterError("term", spec.get("term"), "a table (e.g. [constraints.term]) "
                                 "with the objective to bound")
        spec["term"] = make_term(spec["term"], OBJECTIVES, f"{where or 'objective_limit'} term")
    return _construct(cls, kind, spec, at)


def _weighted_parts(terms: object, where: str) -> tuple:
    """The (weight, term) parts of a weighted objective's [[objective.terms]]."""
    if not isinstance(terms, list) or not terms or not all(isinstance(t, dict) for t in terms):
        raise ParameterError("terms", terms, "a non-empty array of tables [[objective.terms]] "
                             "with weight and type")
    parsed = []
    for i, t in enumerate(terms, start=1):
        t = dict(t)
        w = check_nonnegative("weight", t.pop("weight", 1.0))
        parsed.append((w, make_term(t, OBJECTIVES, f"{where or 'weighted'} terms {i}")))
    return tuple(parsed)


def _construct(cls, kind: str, spec: dict, at: str) -> Term:
    """``cls(**spec)``, its failures named by the field at fault."""
    try:
        return cls(**{k: _tuplify(v) for k, v in spec.items()})
    except ParameterError as exc:
        if at and not exc.why:
            raise ParameterError(exc.name, exc.value, exc.allowed, at.strip()) from None
        raise
    except (TypeError, ValueError, AttributeError) as exc:
        # a field's value that a term's own checks did not name: find the field
        for k, v in spec.items():
            if k in ("term", "terms"):
                continue
            try:
                cls(**{k: _tuplify(v)})
            except ParameterError:
                raise
            except (TypeError, ValueError, AttributeError) as e2:
                raise ParameterError(k, v, f"a valid value of {kind}.{k} ({e2})") from None
        raise ParameterError(kind, spec, f"valid fields ({exc})") from None


# convenience constructors (the names the issue uses)
def superharmonic_amplitude(order: int = 2, omega=0.5, samples: int = 9) -> SuperharmonicAmplitude:
    """Objective: the order-th harmonic amplitude at a speed or over a band."""
    return SuperharmonicAmplitude(order, _tuplify(omega), samples)


def instability_width(near: float = 2.0, omega=None) -> InstabilityWidth:
    """Objective: PD2 - PD1 of the principal parametric instability interval."""
    return InstabilityWidth(near, _tuplify(omega))


def peak_amplitude(omega=(0.8, 1.1)) -> PeakAmplitude:
    """Objective: the largest response amplitude over a band."""
    return PeakAmplitude(_tuplify(omega))


def damping_cost(**weights: float) -> DampingCost:
    """Objective: sum of weight * damping parameter (default mu2 with weight 1)."""
    return DampingCost(weights or {"mu2": 1.0})


def weighted(*terms) -> Weighted:
    """Objective: weighted sum, ``weighted((1.0, a), (0.5, b))``."""
    return Weighted(tuple(terms))


def floquet_margin(omega=(0.3, 0.8), rho_max: float = 0.98, samples: int = 9) -> FloquetMargin:
    """Constraint: spectral radius <= rho_max over a speed band."""
    return FloquetMargin(_tuplify(omega), rho_max, samples)


def amplitude_limit(omega=0.5, max_amplitude: float = 0.01, samples: int = 9) -> AmplitudeLimit:
    """Constraint: max|v| <= max_amplitude at a speed or over a band."""
    return AmplitudeLimit(_tuplify(omega), max_amplitude, samples)


def superharmonic_limit(order: int = 2, omega=0.5, max_amplitude: float = 1e-3,
                        samples: int = 9) -> SuperharmonicLimit:
    """Constraint: harmonic amplitude <= max_amplitude."""
    return SuperharmonicLimit(order, _tuplify(omega), max_amplitude, samples)


def objective_limit(term: Term, bound: float) -> ObjectiveLimit:
    """Constraint: an objective term <= bound."""
    return ObjectiveLimit(term, bound)
