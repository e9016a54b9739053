"""The outcome of a tolerance study: the quantities it shows (SI for a physical rod), their
statistics, the violation probabilities of the limits, the influences of the tolerances."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cranksynth.analysis.sweep.result import SweepResult
from cranksynth.analysis.sweep.stats import describe, linear_fit, wilson_interval
from cranksynth.analysis.sweep.tasks import STATUS_CODES
from cranksynth.analysis.sweep.tolerance.spec import NONLINEAR, Tolerance, parse_limit
from cranksynth.core.continuation import IntervalStatus
from cranksynth.errors import ConvergenceError, ParameterError
from cranksynth.rod.ranges import RESONANCE_FACTOR
from cranksynth.rod.stress import VALIDITY
from cranksynth.rod.units import RodUnits

__all__ = ["R2_MIN", "SHARE_CHECKED", "Quantity", "ToleranceStudy", "quantity_catalog"]

#: The least R^2 of the samples' linear fit at which the first-order influences describe a
#: quantity's spread: below it the quantity is not linear over the tolerances and the shares
#: of the exact sensitivities say nothing about what the samples do.
R2_MIN = 0.9

#: A tolerance whose first-order share is at least this must have its exact and fitted
#: slopes of one sign for the influences to be reported (a disagreement means the samples
#: do not follow the local derivative).
SHARE_CHECKED = 0.05

#: The interval statuses whose width is a value: both ends located (COMPLETE), or no
#: interval at ``near`` (NO_INTERVAL, width 0); BOUND's width is the search window's.
_WIDTH_FOUND = (STATUS_CODES[IntervalStatus.COMPLETE], STATUS_CODES[IntervalStatus.NO_INTERVAL])


# ------------------------------------------------------------------------ quantities


@dataclass(frozen=True)
class Quantity:
    """A quantity as shown: its name, the dimensionless value it scales, unit, label.

    Attributes
    ----------
    name : str
        As shown (``stress_MPa``; the dimensionless key without SI units).
    key : str
        The samples' dimensionless quantity it scales (``peak_bending``).
    factor : float
        The shown value over the dimensionless one (rpm per Omega, mm per v, 1e-6 MPa per Pa).
    unit, label : str
        The shown unit ("" for none) and what the quantity is, in words.
    group : str
        Its quantity group (:data:`~cranksynth.analysis.sweep.tolerance.spec.GROUP_NAMES`).
    """

    name: str
    key: str
    factor: float
    unit: str
    label: str
    group: str


def quantity_catalog(physical: RodUnits | None, groups: Sequence[str],
                     orders: Sequence[int]) -> list[Quantity]:
    out = []
    si = physical is not None
    rpm = physical.rpm_per_omega if si else 1.0
    mm = physical.mm_per_v if si else 1.0
    if "instability" in groups:
        for key, label in (("pd1", "lower end of the parametric instability interval"),
                           ("pd2", "upper end of the parametric instability interval"),
                           ("width", "width of the parametric instability interval")):
            out.append(Quantity(f"{key}_rpm" if si else key, key, rpm, "rpm" if si else "Omega", label,
                                 "instability"))
    if "response" in groups:
        out.append(Quantity("deflection_mm" if si else "amplitude", "amplitude", mm, "mm" if si else "",
                             "peak mid-span deflection at the operating speed" if si
                             else "peak response amplitude at the operating speed", "response"))
        if si:
            kappa = "theta_x" if physical.distributed else "kappa"
            out.append(Quantity("stress_MPa", "peak_bending", 1e-6, "MPa",
                                 f"peak bending stress E c |{kappa}| / L over span and period at the "
                                 "operating speed (cranksynth.peak_stress)", "response"))
            out.append(Quantity("combined_MPa", "peak_combined", 1e-6, "MPa",
                                 "peak combined axial + bending stress at the outer fibre at the "
                                 "operating speed (cranksynth.peak_stress)", "response"))
        out.append(Quantity("spectral_radius", "spectral_radius", 1.0, "",
                             "largest Floquet multiplier modulus at the operating speed (< 1: stable)",
                             "response"))
    if "superharmonic" in groups:
        for k in orders:
            out.append(Quantity(f"h{k}_peak_mm" if si else f"h{k}_peak", f"h{k}_peak", mm,
                                 "mm" if si else "",
                                 f"peak amplitude of the order-{k} superharmonic resonance", "superharmonic"))
            out.append(Quantity(f"h{k}_rpm" if si else f"h{k}_omega", f"h{k}_omega", rpm,
                                 "rpm" if si else "Omega", f"speed of the order-{k} superharmonic peak",
                                 "superharmonic"))
    return out


# ------------------------------------------------------------------------- the study


@dataclass(frozen=True)
class ToleranceStudy:
    """The outcome of :func:`tolerance_study`.

    Attributes
    ----------
    design : configured system
        The nominal design.
    physical : RodUnits or None
        The SI rod's units (None for a dimensionless design): every quantity then has
        an SI name (``pd1_rpm``, ``deflection_mm``, ``stress_MPa``, ...).
    tolerances : tuple of Tolerance
    distribution : {"uniform", "normal"}
    truncate : float
    seed : int
    operating : dict or None
        ``omega`` (and ``rpm`` for a physical rod) of the operating speed.
    near : float or None
        The speed inside the parametric instability interval (twice the first natural
        frequency unless given); None when the interval was not searched (:attr:`searches`).
    orders : tuple of int
        Superharmonic orders searched.
    groups : tuple of str
        The quantity groups computed (those asked for that have something to search).
    nominal : dict
        The nominal design's dimensionless quantities.
    gradients : dict
        Dimensionless quantity -> {design parameter: exact derivative} at the
        nominal design (the superharmonic peak speeds have none).
    limits : tuple of Limit
    samples : SweepResult
        The sweep of the sampled designs (with its provenance).
    timings : dict
        Seconds of the nominal analysis and of the samples.
    si_draws : dict
        The physical distributed rod's drawn SI values (tolerance name -> (n,)
        array), from which each sample's design was made; empty otherwise.
    windows : dict
        The searched window (lo, hi) in Omega of each searched quantity's key
        (``pd1``, ``pd2``, ``width``: the instability interval's search range;
        ``h{k}_peak``, ``h{k}_omega``: the order-k band).  A sample whose
        value was not found inside it (an end beyond the range, a peak at an
        end of the band) has none (:meth:`found`).
    searches : tuple of Search
        Where the parametric interval and each superharmonic peak were searched
        (:mod:`cranksynth.rod.ranges`' windows from the operating speed and the rod's first
        natural frequency), or why one was not: a resonance far above the operating
        speed is not searched, and its quantities are not in the study.
    """

    design: Any
    physical: RodUnits | None
    tolerances: tuple
    distribution: str
    truncate: float
    seed: int
    operating: dict | None
    near: float | None
    orders: tuple
    groups: tuple
    nominal: dict
    gradients: dict
    limits: tuple
    samples: SweepResult
    timings: dict = field(default_factory=dict)
    si_draws: dict = field(default_factory=dict)
    windows: dict = field(default_factory=dict)
    searches: tuple = ()
    _arrays: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def _array(self, key: str) -> np.ndarray:
        # a 10^5-sample study asks for each column many times (summaries, fits, limits)
        if key not in self._arrays:
            self._arrays[key] = self.samples.array(key)
        return self._arrays[key]

    # -- what there is

    @property
    def catalog(self) -> list[Quantity]:
        return quantity_catalog(self.physical, self.groups, self.orders)

    @property
    def quantities(self) -> list[str]:
        """The quantity names (SI names for a physical rod)."""
        return [q.name for q in self.catalog]

    def _quantity(self, name: str) -> Quantity:
        for q in self.catalog:
            if q.name == name or (self.physical is None and q.key == name):
                return q
        # a physical rod's dimensionless quantities are there too
        for q in quantity_catalog(None, self.groups, self.orders):
            if q.name == name:
                return q
        raise ParameterError("quantity", name, "one of " + ", ".join(self.quantities))

    @property
    def n(self) -> int:
        return len(self.samples.designs)

    @property
    def failures(self) -> int:
        return len(self.samples.failures)

    # -- numbers

    def _has(self, key: str) -> bool:
        if "keys " not in self._arrays:
            self._arrays["keys "] = set(self.samples.keys)
        return key in self._arrays["keys "]

    def _found(self, key: str, value: Any, status: Any, speed: Any) -> Any:
        """Whether a dimensionless value (array or float) was found in its window: ``status``
        the interval's status code (for the width), ``speed`` the peak's speed (for a peak)."""
        if key == "width":
            found = np.isin(status, _WIDTH_FOUND)
        elif key in self.windows and key not in ("pd1", "pd2"):
            # a peak at an end of the band is the band's largest value, not a resonance peak
            lo, hi = self.windows[key]
            with np.errstate(invalid="ignore"):
                found = (np.asarray(speed) > lo) & (np.asarray(speed) < hi)
        else:
            found = True
        return found & np.isfinite(value)

    def _speed_key(self, key: str) -> str:
        return key[:-len("_peak")] + "_omega" if key.endswith("_peak") else key

    def found(self, name: str) -> np.ndarray:
        """Boolean mask of the samples that have the quantity: computed, and (for a searched
        quantity) found inside its window (:attr:`windows`)."""
        q = self._quantity(name)
        sk = self._speed_key(q.key)
        if not self._has(q.key) or (q.key in self.windows and not self._has(sk)):
            return np.zeros(self.n, bool)
        status = self._array("interval_status") if q.key == "width" else None
        speed = self._array(sk) if q.key in self.windows else None
        return np.asarray(self._found(q.key, self._array(q.key), status, speed), bool)

    def values(self, name: str) -> np.ndarray:
        """A quantity over the samples, in its unit (nan where a sample failed or where the
        quantity was not found in its window, :meth:`found`)."""
        q = self._quantity(name)
        if not self._has(q.key):
            return np.full(self.n, math.nan)
        return np.where(self.found(name), self._array(q.key) * q.factor, math.nan)

    def nominal_found(self, name: str) -> bool:
        """Whether the nominal design has the quantity inside its window."""
        q = self._quantity(name)
        nom = self.nominal
        return bool(self._found(q.key, float(nom.get(q.key, math.nan)), nom.get("interval_status", math.nan),
                                float(nom.get(self._speed_key(q.key), math.nan))))

    def nominal_value(self, name: str) -> float:
        """The nominal design's value in the quantity's unit (nan where it was not found)."""
        q = self._quantity(name)
        if not self.nominal_found(name):
            return math.nan
        return float(self.nominal.get(q.key, math.nan)) * q.factor

    def window(self, name: str) -> tuple[float, float] | None:
        """The searched window of a quantity in the unit of its speed (rpm for a physical
        rod, else Omega); None for a quantity that is not searched for."""
        q = self._quantity(name)
        if q.key not in self.windows:
            return None
        f = self.physical.rpm_per_omega if self.physical is not None and q.unit != "" else 1.0
        lo, hi = self.windows[q.key]
        return lo * f, hi * f

    def not_found_text(self, name: str) -> str | None:
        """``"not found in 86582..144303 rpm (the parametric instability interval's search
        range): 40 of 40 samples and the nominal design"`` when some computed samples (or the
        nominal design) have no value of a searched quantity inside its window, else None."""
        w = self.window(name)
        if w is None:
            return None
        ok = self.samples.ok
        missing = int((ok & ~self.found(name)).sum())
        if not missing and self.nominal_found(name):
            return None
        unit = "rpm" if self.physical is not None else "Omega"
        what = "the parametric instability interval's search range" if name.startswith(("pd", "width")) \
            else "the peak's band"
        return (f"not found in {w[0]:.6g}..{w[1]:.6g} {unit} ({what}): {missing} of {int(ok.sum())} "
                f"samples" + ("" if self.nominal_found(name) else " and the nominal design"))

    def validity_bound(self, name: str) -> float | None:
        """The model's validity bound of a deflection quantity in its unit (``VALIDITY`` of
        L: :data:`cranksynth.rod.stress.VALIDITY`); None for the others."""
        q = self._quantity(name)
        if q.key != "amplitude" and not q.key.endswith("_peak"):
            return None
        return VALIDITY * q.factor

    def beyond_validity(self, name: str) -> int:
        """Computed samples whose value exceeds the model's validity bound (0 for the other
        quantities); a peak's value at an end of its band counts too (the harmonic reaches it
        in the band even where the band holds no resonance peak)."""
        b = self.validity_bound(name)
        q = self._quantity(name)
        if b is None or not self._has(q.key):
            return 0
        with np.errstate(invalid="ignore"):
            return int((self._array(q.key) * q.factor > b).sum())

    def linear_check(self, name: str) -> dict | None:
        """Whether the first-order influences describe the samples: the fit's ``r2`` is at
        least :data:`R2_MIN` and, for each tolerance of share >= :data:`SHARE_CHECKED`, the
        exact and fitted slopes have one sign.  None without a gradient.

        Returns
        -------
        dict
            ``meaningful`` (bool), ``r2``, ``disagree`` (tolerances whose slopes disagree
            in sign) and ``reason`` (a phrase; "" when meaningful).
        """
        rows = self.influence(name)
        if rows is None:
            return None
        reg = self.regression(name)
        r2 = reg["r2"]
        disagree = [r["tolerance"] for r in rows if r["share"] >= SHARE_CHECKED
                    and not np.sign(r["sensitivity"]) == np.sign(reg["slopes"][r["tolerance"]])]
        reasons = []
        if not r2 >= R2_MIN:
            reasons.append(f"linear fit R^2 = {r2:.3g} < {R2_MIN:g}: not linear over the tolerances")
        if disagree:
            reasons.append("exact and fitted slopes of " + ", ".join(disagree) + " disagree in sign")
        return {"meaningful": not reasons, "r2": r2, "disagree": disagree, "reason": "; ".join(reasons)}

    def most_influential(self, name: str) -> str | None:
        """The tolerance of the largest first-order share where :meth:`linear_check` says the
        influences are meaningful; None otherwise (or without a gradient)."""
        chk = self.linear_check(name)
        if chk is None or not chk["meaningful"]:
            return None
        return self.influence(name)[0]["tolerance"]

    def sampled(self, tolerance: str) -> np.ndarray:
        """The drawn values of a tolerance's quantity, in its unit (kg, m, ... or dimensionless)."""
        t = self._tolerance(tolerance)
        if t.name in self.si_draws:
            return np.array(self.si_draws[t.name], float)
        p = self._array(t.parameter)
        return t.nominal + (p - self.design.value(t.parameter)) / t.scale

    def _tolerance(self, name: str) -> Tolerance:
        for t in self.tolerances:
            if name in (t.name, t.parameter):
                return t
        raise ParameterError("tolerance", name, "one of " + ", ".join(t.name for t in self.tolerances))

    def describe(self, name: str) -> dict:
        """Summary statistics of a quantity (see :func:`~cranksynth.analysis.sweep.stats.describe`)."""
        return describe(self.values(name))

    def probability(self, limit: Any, confidence: float = 0.95) -> dict:
        """The probability of violating a limit, with its Wilson score interval.

        Returns
        -------
        dict
            ``p`` (violations / computed samples), ``lo``, ``hi`` (the
            interval at ``confidence``), ``violations``, ``n`` (computed
            samples), ``failed`` and ``p_if_failed_violate`` (the estimate
            if every failed sample violated: an upper bound when there are
            failures), ``undefined`` (samples where the quantity does not
            exist, counted as satisfying the limit).
        """
        lim = parse_limit(limit)
        x = self.values(lim.quantity)
        ok = self.samples.ok
        n = int(ok.sum())
        k = int(lim.violated(x[ok]).sum())
        if n == 0:
            raise ConvergenceError(f"every sample of the tolerance study failed; no probability of "
                                   f"{lim.text}")
        lo, hi = wilson_interval(k, n, confidence)
        failed = self.n - n
        return {"limit": lim.as_dict(), "p": k / n, "lo": lo, "hi": hi, "confidence": confidence,
                "violations": k, "n": n, "failed": failed, "p_if_failed_violate": (k + failed) / self.n,
                "undefined": int((~np.isfinite(x[ok])).sum()), "interval": "Wilson score"}

    def gradient(self, name: str) -> dict[str, float] | None:
        """d(quantity)/d(tolerance quantity) at the nominal design, in their units (exact);
        None where the nominal design has no value of it (:meth:`nominal_found`)."""
        q = self._quantity(name)
        g = self.gradients.get(q.key)
        if g is None or not self.nominal_found(name):
            return None
        return {t.name: g[t.parameter] * q.factor * t.scale for t in self.tolerances}

    def influence(self, name: str) -> list[dict] | None:
        """Each tolerance's first-order contribution to a quantity's spread, largest first.

        Each row: ``sensitivity`` dq/dx (exact, in ``unit``: the quantity's unit
        per the tolerance's SI unit), ``std`` std_x (in ``std_unit``),
        ``effect = |dq/dx| std_x`` (the standard deviation the tolerance alone
        would give a linear quantity) and ``share = effect^2 / sum effect^2``;
        ``linear_std`` is the root sum of squares.  None for a quantity
        without a gradient (the peak speeds).
        """
        g = self.gradient(name)
        if g is None:
            return None
        unit = self._quantity(name).unit
        rows = [{"tolerance": t.name, "sensitivity": g[t.name], "unit": f"{unit or '1'}/{t.unit or '1'}",
                 "std": t.std, "std_unit": t.unit, "effect": abs(g[t.name]) * t.std, "effect_unit": unit}
                for t in self.tolerances]
        total = sum(r["effect"] ** 2 for r in rows)
        for r in rows:
            r["share"] = r["effect"] ** 2 / total if total > 0 else 0.0
        return sorted(rows, key=lambda r: -r["effect"])

    def linear_std(self, name: str) -> float:
        rows = self.influence(name)
        return math.nan if rows is None else math.sqrt(sum(r["effect"] ** 2 for r in rows))

    def regression(self, name: str) -> dict:
        """A least-squares fit of the samples, q ~ c + sum_i b_i (x_i - nominal_i): the
        slopes b (per tolerance, in the tolerance's unit) and R^2 -- a check of the
        exact sensitivities and of how linear the quantity is over the tolerances."""
        X = np.column_stack([self.sampled(t.name) - t.nominal for t in self.tolerances])
        y = self.values(name)
        if np.isfinite(y).sum() < len(self.tolerances) + 2:
            nan = math.nan
            return {"slopes": {t.name: nan for t in self.tolerances}, "intercept": nan, "r2": nan}
        b, c, r2 = linear_fit(X, y)
        return {"slopes": {t.name: float(v) for t, v in zip(self.tolerances, b, strict=True)},
                "intercept": c, "r2": r2}

    # -- forms

    def as_dict(self) -> dict:
        """Everything a report shows, JSON-friendly (``data.json`` of the report page)."""
        qs = []
        for q in self.catalog:
            infl = self.influence(q.name)
            reg = self.regression(q.name) if infl is not None else None
            qs.append({"name": q.name, "key": q.key, "unit": q.unit, "label": q.label, "group": q.group,
                       "nominal": self.nominal_value(q.name), "stats": self.describe(q.name),
                       "influence": infl, "linear_std": self.linear_std(q.name),
                       "most_influential": self.most_influential(q.name),
                       "linear_check": self.linear_check(q.name), "regression": reg,
                       "window": self.window(q.name), "not_found": self.not_found_text(q.name),
                       "validity_bound": self.validity_bound(q.name),
                       "beyond_validity": self.beyond_validity(q.name),
                       "nominal_beyond_validity": bool(self.validity_bound(q.name) is not None
                                                       and self.nominal_value(q.name)
                                                       > self.validity_bound(q.name))})
        prov = dict(self.samples.provenance)
        return {
            "kind": "tolerance_study", "design": self.design.as_dict(),
            "physical": None if self.physical is None else self.physical.as_dict(),
            "tolerances": [t.as_dict() for t in self.tolerances], "distribution": self.distribution,
            "truncate": self.truncate, "seed": self.seed, "n": self.n, "failed": self.failures,
            "failures": [f.as_dict() for f in self.samples.failures[:20]],
            "operating": self.operating, "near": self.near, "orders": list(self.orders),
            "searches": [x.as_dict(self._rpm_per_omega) for x in self.searches],
            "resonance_factor": RESONANCE_FACTOR,
            "groups": list(self.groups), "quantities": qs, "r2_min": R2_MIN, "validity": VALIDITY,
            "limits": [self.probability(lim) for lim in self.limits] if self.samples.ok.any() else [],
            "timings": dict(self.timings),
            "provenance": {k: prov.get(k) for k in ("executor", "workers", "start_method", "chunk", "out",
                                                    "resumed", "computed", "started", "finished",
                                                    "wall_time_s", "versions", "host", "task")},
        }

    @property
    def _rpm_per_omega(self) -> float | None:
        return None if self.physical is None else self.physical.rpm_per_omega

    def _validity_notes(self, q: Quantity) -> list[str]:
        over = self.beyond_validity(q.name)
        if not over:
            return []
        b = self.validity_bound(q.name)
        raw = float(self.nominal.get(q.key, math.nan)) * q.factor
        where = "" if self.nominal_found(q.name) or q.key == "amplitude" else \
            ", the band's largest value, at its end"
        return [f"  note: {q.name} is beyond the model's validity bound {b:.3g} {q.unit} ({VALIDITY:g} of L) "
                f"in {over} of {int(self.samples.ok.sum())} samples (nominal {raw:.3g} {q.unit}{where}): "
                f"the model does not describe that deflection"]

    def summary_lines(self) -> list[str]:
        """The study as text: tolerances, quantities (SI for a physical rod), limits."""
        si = self.physical is not None
        pv = self.samples.provenance
        what = self.design.label()
        if si:
            s_ = self.physical.si
            what = (f"the rod L = {s_['L'] * 1e3:g} mm, r = {s_['r'] * 1e3:g} mm, m_slider = "
                    f"{s_['m_slider'] * 1e3:g} g ({what})")
        lines = [f"tolerance study of {what}: {self.n} samples ({self.distribution}), "
                 f"{self.failures} failed, in {self.timings.get('total_s', math.nan):.1f} s "
                 f"({pv.get('resumed', 0)} resumed; {pv.get('executor')}, {pv.get('workers')} workers)"]
        if self.operating is not None:
            op = self.operating
            lines.append("  operating speed: " + (f"{op['rpm']:g} rpm (Omega = {op['omega']:.6g})" if si
                                                  else f"Omega = {op['omega']:.6g}"))
        lines += ["  " + x.text(self._rpm_per_omega) for x in self.searches]
        for t in self.tolerances:
            unit, f = t.shown
            sym = "+-" if self.distribution == "uniform" else "sigma"
            lines.append(f"  tolerance {t.name}: {t.nominal * f:.6g} {unit} {sym} "
                         f"{t.tolerance * f:.4g} {unit}"
                         + (f" ({t.parameter} {sym} {abs(t.tolerance * t.scale):.4g}"
                            + (" to first order" if t.name in NONLINEAR else "") + ")" if t.unit else ""))
        lines.append(f"  {'quantity':<18} {'unit':<6} {'nominal':>11} {'mean':>11} {'std':>10} "
                     f"{'1 %':>11} {'99 %':>11}  most influential (share)")
        notes = []
        for q in self.catalog:
            s = self.describe(q.name)
            infl = self.influence(q.name)
            chk = self.linear_check(q.name)
            if chk is None:
                most = "-"
            elif chk["meaningful"]:
                most = f"{infl[0]['tolerance']} ({infl[0]['share']:.0%}, R^2 {chk['r2']:.3f})"
            else:
                most = "- (see note)"
                notes.append(f"  note: {q.name}: no influence reported: {chk['reason']}")
            missing = self.not_found_text(q.name)
            if s["n"] == 0 and missing is not None:
                lines.append(f"  {q.name:<18} {q.unit:<6} {missing}")
                notes += self._validity_notes(q)
                continue
            lines.append(f"  {q.name:<18} {q.unit:<6} {self.nominal_value(q.name):>11.6g} {s['mean']:>11.6g} "
                         f"{s['std']:>10.3g} {s['p1']:>11.6g} {s['p99']:>11.6g}  {most}")
            if missing is not None:
                notes.append(f"  note: {q.name}: {missing} (left out of its statistics)")
            notes += self._validity_notes(q)
        lines += notes
        for lim in self.limits:
            if not self.samples.ok.any():
                break
            p = self.probability(lim)
            lines.append(f"  limit {lim.text}: P(violation) = {p['p']:.4g} (95 % Wilson interval "
                         f"{p['lo']:.4g} to {p['hi']:.4g}), {p['violations']} of {p['n']}"
                         + (f"; {p['failed']} failed samples (all violating: {p['p_if_failed_violate']:.4g})"
                            if p["failed"] else "")
                         + (f"; {p['undefined']} samples without the quantity (counted as satisfying)"
                            if p["undefined"] else ""))
        return lines
