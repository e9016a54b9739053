"""What continuation returns: one result type for branches and curves."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from cranksynth._util.blas import single_threaded
from cranksynth._util.data import fields_data
from cranksynth.core.collocation import PeriodicOrbit, build_orbit, collocation_system, periodic_orbit
from cranksynth.core.continuation.options import ContinuationOptions
from cranksynth.core.special import SpecialPoint
from cranksynth.errors import ParameterError

#: Special points at which an orbit branch's stability changes (the ends of its unstable bands).
STABILITY_CHANGES = ("LP", "PD", "NS", "BP")


class StopReason(enum.StrEnum):
    """Why a branch (or a segment of it) ended.

    The value is a stable machine-readable string (it is what data.json and
    ``--json`` carry); ``Branch.stop_detail`` has the human sentence.
    """

    LEFT_RANGE = "left_range"
    """The branch left the box of parameter bounds (``Segment.exit`` says where)."""
    MAX_STEPS = "max_steps"
    """The step limit was reached."""
    MIN_STEP = "min_step"
    """The corrector failed at the smallest step."""
    LOCATION_FAILED = "location_failed"
    """A detected special point could not be located."""
    STOPPED_AT_POINT = "stopped_at_point"
    """Stopped at the first special point of a requested kind."""
    REJOINED = "rejoined"
    """A period-doubled branch came back onto the branch it left from."""
    UNRESOLVED = "unresolved"
    """The mesh does not resolve the orbit: a multiplier of the collocation's monodromy
    passed through infinity (a pole of one interval's transfer map), so the test
    functions changed sign where the orbit has no special point."""


@dataclass(frozen=True)
class Segment:
    """One continuous run of a branch: points ``start .. stop - 1``.

    Attributes
    ----------
    start, stop : int
        Point indices (stop exclusive).
    reason : StopReason
    detail : str
        Human sentence.
    exit : (str, float) or None
        Parameter name and bound where the run left the box.
    joined : bool
        The segment continues the previous one (a curve followed both ways
        from its start: the backward run reversed, then the forward run), so
        a plot draws through; otherwise there is a gap between them.
    """

    start: int
    stop: int
    reason: StopReason
    detail: str
    exit: tuple | None = None
    joined: bool = False

    def as_dict(self) -> dict:
        return fields_data(self)


@dataclass(frozen=True)
class Band:
    """An interval of a branch's parameter: an unstable band or a fold region.

    Attributes
    ----------
    lo, hi : float
        The ends in the branch's parameter, lo <= hi: the located special
        point's value where the end is one, else the value of the branch
        point where the band reaches the end of a run (the computed range).
    lo_point, hi_point : SpecialPoint or None
        The located special points at the ends (None: the end of a run).
    first, last : int
        Indices of the band's first and last branch points (branch order; a
        fold region's: the first fold's point before it, the second's).
    """

    lo: float
    hi: float
    lo_point: SpecialPoint | None
    hi_point: SpecialPoint | None
    first: int
    last: int

    @property
    def located(self) -> bool:
        """Both ends are located special points (the band lies inside the computed range)."""
        return self.lo_point is not None and self.hi_point is not None

    @property
    def width(self) -> float:
        """hi - lo."""
        return self.hi - self.lo


def _band(values: np.ndarray, a: SpecialPoint | None, ia: int, b: SpecialPoint | None, ib: int) -> Band:
    """A Band between two ends, each a special point or (None) the branch point there."""
    va = float(a.value) if a is not None else float(values[ia])
    vb = float(b.value) if b is not None else float(values[ib])
    if vb < va:
        va, vb, a, b = vb, va, b, a
    return Band(va, vb, a, b, int(min(ia, ib)), int(max(ia, ib)))


@dataclass(frozen=True)
class Branch:
    """A branch of periodic responses, or a curve of special points.

    Attributes
    ----------
    design : Design or Configured
        The system at the start (the continuation parameter varies along
        the branch if it is a design parameter).
    parameter : str
        The continuation parameter ("omega" or a design parameter); for an
        LP/PD curve the second parameter (Omega is the first).
    kind : {"orbit", "LP", "PD"}
        What the points are: periodic orbits, or folds / period doublings
        continued in two parameters.
    k : int
        Period multiple of the orbits (2 on a period-doubled branch).
    values : ndarray
        ``parameter`` along the branch.
    omega : ndarray
        Omega along the branch (constant when another parameter varies on an
        orbit branch).
    amplitude : ndarray
        max |y| of the primary output per point (on the collocation
        polynomial, error O(h^5); special points carry the refined amplitude).
    norm : ndarray
        RMS of the primary output per point.
    stable : ndarray of bool
    multipliers : (npoints, n) complex ndarray
    x0 : (npoints, n) ndarray
        State at t = 0 per point.
    special_points : list of SpecialPoint
        Located points, sorted along the branch (LP, PD, NS, BP on orbit
        branches; TP, the turning points of the second parameter, on curves).
    segments : tuple of Segment
        The continuous runs (a frequency response that turned at a fold and
        left by its start is continued from the other end: two segments).
    bounds : dict
        The requested range of each free parameter, ``{name: (lo, hi)}``.
    steps, rejected : int
        Accepted and rejected steps.
    wall_time : float
        Seconds.
    options : ContinuationOptions
    states, stages : ndarray
        The mesh states (npoints, ntst, n) and stages (npoints, ntst, n ncol)
        of every point; on a branch whose mesh adapted to the period
        (``ContinuationOptions.adapt_mesh``) an object array of one
        (ntst_i, n) / (ntst_i, n ncol) array per point, ntst_i its own mesh.
    """

    design: object
    parameter: str
    k: int
    values: np.ndarray
    omega: np.ndarray
    amplitude: np.ndarray
    norm: np.ndarray
    stable: np.ndarray
    multipliers: np.ndarray
    x0: np.ndarray
    special_points: list
    segments: tuple
    bounds: dict
    steps: int
    rejected: int
    wall_time: float
    options: ContinuationOptions = field(repr=False)
    states: np.ndarray = field(repr=False)
    stages: np.ndarray = field(repr=False)
    kind: str = "orbit"

    def __len__(self) -> int:
        return len(self.values)

    @property
    def stop_reason(self) -> StopReason:
        """Why the branch ended: the first run that did not end at the bounds
        (or by rejoining), else the first run's reason; ``segments`` has
        every run's."""
        for s in self.segments:
            if s.reason not in (StopReason.LEFT_RANGE, StopReason.REJOINED):
                return s.reason
        return self.segments[0].reason

    @property
    def stop_detail(self) -> str:
        """The runs' stop reasons in words."""
        return "; then ".join(s.detail for s in self.segments)

    @property
    def covered(self) -> tuple[float, float]:
        """The range of ``parameter`` the points span."""
        return float(np.min(self.values)), float(np.max(self.values))

    @property
    def complete(self) -> bool:
        """Whether the answer covers what was asked, checked from the points.

        An orbit branch is complete when its runs together cover the
        requested range of its parameter without a gap (every value in the
        range has a computed orbit on some run); a curve of special points
        when every run ended at the bounds or closed.  A run that failed
        (``MIN_STEP``, ``MAX_STEPS``, ``LOCATION_FAILED``) makes a curve
        incomplete.
        """
        if self.kind != "orbit":
            return all(s.reason in (StopReason.LEFT_RANGE, StopReason.REJOINED) for s in self.segments)
        lo, hi = self.bounds[self.parameter]
        # a joined segment continues the previous one from its last point
        runs = [self.values[max(s.start - s.joined, 0):s.stop] for s in self.segments if s.stop > s.start]
        spans = sorted((float(np.min(v)), float(np.max(v))) for v in runs)
        tol = 1e-9 * max(1.0, abs(lo), abs(hi))
        reach = lo
        for a, b in spans:
            if a > reach + tol:
                return False
            reach = max(reach, b)
        return bool(spans) and spans[0][0] <= lo + tol and reach >= hi - tol

    @property
    def turning_points(self) -> list[tuple[float, float]]:
        """(Omega, value) of the located turning points of a curve."""
        return [(sp.omega, sp.value) for sp in self.special_points if sp.kind == "TP"]

    def segment_of(self, i: int) -> int:
        """Index of the segment that holds point i."""
        for j, s in enumerate(self.segments):
            if s.start <= i < s.stop:
                return j
        raise IndexError(i)

    def design_at(self, i: int):
        """The system of point i (differs from ``design`` for design parameters)."""
        if self.kind == "orbit" and self.parameter == "omega":
            return self.design
        return self.design.replace(**{self.parameter: float(self.values[i])})

    @single_threaded
    def orbit(self, i: int) -> PeriodicOrbit:
        """Rebuild the PeriodicOrbit of point i (multipliers recomputed)."""
        i = int(i) % len(self)
        d = self.design_at(i)
        ntst, n = self.states[i].shape
        ncol = self.stages[i].shape[1] // n
        system = collocation_system(d.model, ncol, ntst, self.k, self.options.collocation.scheme)
        p = np.asarray(d.vector(self.omega[i]), float)
        # the multipliers need the state Jacobian only: with the omega column alone a
        # structured model (the distributed rod) evaluates its stage blocks with the
        # variant every frequency response has compiled, not one of all columns
        lin = system.linearize(self.states[i], self.stages[i], p, (d.model.np - 1,))
        return build_orbit(system, d, float(self.omega[i]), self.states[i], self.stages[i], lin,
                           [lin.residual_norm(system.period(p[-1]))], 0, self.options.collocation)

    def points(self, kind: str) -> list:
        """The special points of one kind."""
        return [sp for sp in self.special_points if sp.kind == kind]

    def runs(self) -> list[tuple[int, int]]:
        """Index ranges ``(start, stop)`` (stop exclusive) of the continuous runs: a joined
        segment continues the one before it."""
        out: list[list[int]] = []
        for s in self.segments:
            if s.stop <= s.start:
                continue
            if s.joined and out:
                out[-1][1] = s.stop
            else:
                out.append([s.start, s.stop])
        return [(a, b) for a, b in out] or [(0, len(self))]

    def nearest_index(self, value: float) -> int:
        """The branch point to start a solve at ``value`` of the parameter from: of the first
        pair of successive points (in branch order) that brackets it the nearer one, else
        the nearest point."""
        v = np.asarray(self.values, float)
        hits = np.nonzero((v[:-1] - value) * (v[1:] - value) <= 0)[0]
        if hits.size:
            i = int(hits[0])
            return i if abs(v[i] - value) <= abs(v[i + 1] - value) else i + 1
        return int(np.argmin(np.abs(v - value)))

    def orbit_at(self, omega: float) -> PeriodicOrbit:
        """The orbit at ``omega`` on an orbit branch in omega: the orbit of the branch point
        :meth:`nearest_index` picks where it is at ``omega`` exactly, else corrected from it
        by ``periodic_orbit`` with the branch's collocation options (its mesh follows omega
        unless the options fix one).  Where the branch passes ``omega`` several times (a fold
        region) it is the first pass along the branch.

        Raises
        ------
        ParameterError
            The branch is a curve or in another parameter; omega not finite and > 0.
        ConvergenceError
            The correction fails.
        """
        if self.kind != "orbit" or self.parameter != "omega":
            raise ParameterError("branch", f"a {self.kind} branch in {self.parameter}",
                                 "an orbit branch in omega for orbit_at")
        w = float(omega)
        if not (np.isfinite(w) and w > 0):
            raise ParameterError("omega", omega, "a finite frequency > 0")
        i = self.nearest_index(w)
        guess = self.orbit(i)
        if self.omega[i] == w:
            return guess
        return periodic_orbit(self.design, w, guess=guess, options=self.options.collocation, k=self.k)

    def peaks(self) -> np.ndarray:
        """Indices of the interior local maxima of ``amplitude`` along each continuous run
        (a point above its predecessor and not below its successor), in branch order."""
        a = np.asarray(self.amplitude, float)
        out = [i for p0, p1 in self.runs() for i in range(p0 + 1, p1 - 1) if a[i - 1] < a[i] >= a[i + 1]]
        return np.array(out, int)

    def unstable_bands(self) -> tuple[Band, ...]:
        """The intervals of the parameter over which an orbit branch is unstable: each run of
        unstable points of a continuous run, its ends the located special points where the
        stability changes (LP, PD, NS, BP at the point before the change) or, where the run
        starts or ends unstable, its end point (``lo_point`` / ``hi_point`` None)."""
        by_index = {sp.index: sp for sp in self.special_points if sp.kind in STABILITY_CHANGES}
        st = np.asarray(self.stable, bool)
        out = []
        for p0, p1 in self.runs():
            cuts = [p0, *(np.flatnonzero(st[p0 + 1:p1] != st[p0:p1 - 1]) + p0 + 1), p1]
            for a, b in zip(cuts[:-1], cuts[1:], strict=True):
                if st[a]:
                    continue
                start = by_index.get(a - 1) if a > p0 else None
                stop = by_index.get(b - 1) if b < p1 else None
                out.append(_band(self.values, start, a, stop, b - 1))
        return tuple(out)

    def fold_regions(self) -> tuple[Band, ...]:
        """The intervals of the parameter between pairs of folds (LP) of each continuous run,
        where the branch has three orbits (two stable and the unstable middle one).

        At a fold the branch turns back; the side it turns onto is the unstable middle
        branch when the point after the fold is unstable, and that region ends at the next
        fold.  A fold whose partner lies beyond the computed range (the point after it is
        stable and no region is open, or a region is open at the run's end) pairs with the
        run's end on its unstable side (``lo_point`` or ``hi_point`` None).
        """
        st = np.asarray(self.stable, bool)
        out = []
        for p0, p1 in self.runs():
            opened = None
            lps = sorted((sp for sp in self.points("LP") if p0 <= sp.index < p1), key=lambda sp: sp.index)
            for sp in lps:
                if opened is not None:
                    out.append(_band(self.values, opened, opened.index, sp, sp.index))
                    opened = None
                elif not st[min(sp.index + 1, p1 - 1)]:
                    opened = sp
                else:
                    out.append(_band(self.values, sp, sp.index, None, p0))
            if opened is not None:
                out.append(_band(self.values, opened, opened.index, None, p1 - 1))
        return tuple(out)

    def as_dict(self) -> dict:
        return {
            "design": self.design.as_dict(), "parameter": self.parameter, "kind": self.kind, "k": self.k,
            "values": self.values, "omega": self.omega, "amplitude": self.amplitude,
            "norm": self.norm, "stable": self.stable.astype(bool).tolist(),
            "multipliers": [[[float(z.real), float(z.imag)] for z in row] for row in self.multipliers],
            "special_points": [sp.as_dict() for sp in self.special_points],
            "stop_reason": self.stop_reason.value, "stop_detail": self.stop_detail,
            "complete": self.complete, "bounds": {k: list(v) for k, v in self.bounds.items()},
            "covered": list(self.covered), "segments": [s.as_dict() for s in self.segments],
            "steps": self.steps, "rejected": self.rejected, "wall_time": self.wall_time,
        }


#: A curve of special points is a Branch whose ``kind`` is "LP" or "PD".
Curve = Branch


class IntervalStatus(enum.StrEnum):
    """What :func:`~cranksynth.instability_width` found."""

    COMPLETE = "complete"
    """Both period doublings located inside the search range: ``width`` is exact."""
    BOUND = "bound"
    """An end lies beyond the search range: ``width`` is a lower bound."""
    NO_INTERVAL = "no_interval"
    """The orbit at ``near`` is stable against period doubling: width 0."""
    OTHER_INSTABILITY = "other_instability"
    """The orbit at ``near`` is unstable for another reason (a multiplier
    beyond +1, a complex pair outside the circle): there is no parametric
    interval to measure and ``width`` is nan."""


@dataclass(frozen=True)
class InstabilityInterval:
    """The principal parametric instability interval around ``near``.

    Attributes
    ----------
    pd1, pd2 : SpecialPoint or None
        The period doublings bounding the interval (None where the interval
        runs past the search range or does not exist).
    width : float
        ``pd2.omega - pd1.omega``; with an end beyond the range the range
        bound stands in for it (a lower bound, ``status`` BOUND); 0 when the
        orbit at ``near`` is stable against period doubling; nan when it is
        unstable for another reason.
    status : IntervalStatus
    near : float
    omega_range : (float, float)
    multipliers : ndarray
        Floquet multipliers of the orbit at ``near``.
    """

    pd1: object
    pd2: object
    width: float
    status: IntervalStatus
    near: float
    omega_range: tuple
    multipliers: np.ndarray = field(default_factory=lambda: np.zeros(0, complex), repr=False)

    @property
    def complete(self) -> bool:
        """True when ``width`` is exact (COMPLETE or NO_INTERVAL)."""
        return self.status in (IntervalStatus.COMPLETE, IntervalStatus.NO_INTERVAL)

    @property
    def ok(self) -> bool:
        """``width`` is exact (``complete``)."""
        return self.complete

    @property
    def message(self) -> str:
        """One line from the numbers: the width and its ends, or why there is no interval."""
        ends = ", ".join(f"{name} {'beyond the range' if sp is None else f'{float(sp.omega):.6g}'}"
                         for name, sp in (("PD1", self.pd1), ("PD2", self.pd2)))
        lo, hi = self.omega_range
        rng = f"searched Omega {float(lo):.6g}..{float(hi):.6g} around {self.near:.6g}"
        if self.status is IntervalStatus.COMPLETE:
            return f"width {self.width:.6g} between {ends}; {rng}"
        if self.status is IntervalStatus.BOUND:
            return f"width at least {self.width:.6g} ({ends}); {rng}"
        if self.status is IntervalStatus.NO_INTERVAL:
            return f"no interval: the orbit at {self.near:.6g} is stable against period doubling; {rng}"
        rho = float(np.max(np.abs(self.multipliers))) if len(self.multipliers) else float("nan")
        return (f"no parametric interval: the orbit at {self.near:.6g} is unstable otherwise "
                f"(largest |multiplier| {rho:.6g}); {rng}")

    def as_dict(self) -> dict:
        return {"pd1": None if self.pd1 is None else self.pd1.as_dict(),
                "pd2": None if self.pd2 is None else self.pd2.as_dict(),
                "width": self.width, "status": self.status.value, "complete": self.complete,
                "near": self.near, "omega_range": list(self.omega_range),
                "multipliers": [[float(z.real), float(z.imag)] for z in np.asarray(self.multipliers)]}
