"""The study runner: one function per section, each filling ``data`` and ``objects``.

:func:`run_study` computes, for the study's rod,

1. the frequency response over the speed range, with stability and the
   special points (folds LP, period doublings PD), and the period-2
   branches that leave the PDs;
2. the periodic response at the operating speed (Floquet multipliers,
   harmonics, deflection in mm);
3. the principal parametric instability interval (PD1, PD2, width) and the
   instability tongue: the PD curve in (Omega, xi);
4. the superharmonic picture: the 2nd harmonic at Omega = 1/2 and the 3rd at
   Omega = 1/3 against the mass ratio S, and the harmonic content along the
   branch;
5. the multiple-scales (MMS) predictions beside the numerics;
6. one design optimization with its stability certificate.

For the distributed rod the costly sections run bounded (the ``DISTRIBUTED_*``
limits below: the period-2 branches over the window of the located PDs, the
tongue around PD1 and PD2 below 1.25 times the design's parameter, at most 7
values of S, one SCP run of at most 12 iterations), and each records under
``data[section]["bounded"]`` the limits it ran with; what it covered is in its
own data (the branches' and the curve's ranges and stop reasons).

Each section is a function ``section(run)`` of a :class:`StudyRun` (the
spec, the design, the units and the ``data`` / ``objects`` being filled),
listed in :data:`SECTIONS` in order; a section that fails numerically is
recorded in ``data`` and ``failures`` and the others go on (only the
frequency response is required).  Warnings raised inside a section (mesh,
MMS validity) are captured into ``data[section]["warnings"]`` instead of
being printed.

Examples
--------
>>> from cranksynth.study import run_study
>>> res = run_study(quick=True, progress=False)           # doctest: +SKIP
>>> res.data["response"]["special_points"][0]["kind"]     # doctest: +SKIP
'LP'
"""

from __future__ import annotations

import math
import re
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cranksynth._util.provenance import provenance
from cranksynth.core.model import contract
from cranksynth.errors import ConvergenceError, ParameterError
from cranksynth.rod.modal import max_modes, with_modes
from cranksynth.rod.params import DEFAULT_MODES, DISTRIBUTED, Design, distributed_section
from cranksynth.rod.stress import VALIDITY, StressResult, static_buckling_load
from cranksynth.rod.units import NoUnits, RodUnits, units_of
from cranksynth.study import dissertation, slender
from cranksynth.study import serialize as ser
from cranksynth.study import verdict as vd
from cranksynth.study.ranges import RESONANCES, StudyRange, harmonics_range, study_range
from cranksynth.study.spec import (
    DEFAULT_STUDY,
    QUICK_OVERRIDES,
    describe_design,
    describe_rod,
    design_of,
    merge,
    rod_title,
    study_problem,
    study_spec,
    tongue_bounds,
)


@dataclass
class StudyResult:
    """What :func:`run_study` computed.

    Attributes
    ----------
    data : dict
        JSON-ready: every number the report shows, under stable keys.
    objects : dict
        Branches, orbits, curves, the optimization result (for the figures).
    failures : list of str
        Sections that failed numerically (also recorded in ``data``), each with its full
        message.
    incomplete : list of str
        What the study was asked for and could not give, one line each: the verdict at the
        operating speed (its section failed), an optimization that failed or did not succeed
        (``cranksynth report`` exits 1 on these, 0 when only other sections failed).
    """

    data: dict
    objects: dict = field(default_factory=dict)
    failures: list = field(default_factory=list)
    incomplete: list = field(default_factory=list)


class _Steps:
    """A rich progress bar over the study's steps (or nothing)."""

    def __init__(self, steps: list[tuple[str, float]], enabled: bool) -> None:
        self.weights = dict(steps)
        self.progress = None
        self.task = None
        self.done = 0.0
        self.current = None
        if enabled:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self.progress = Progress(TextColumn("{task.description:<44}"), BarColumn(),
                                     TextColumn("{task.percentage:>3.0f}%"), TimeElapsedColumn(),
                                     console=Console(stderr=True), transient=False)
            self.task = self.progress.add_task("study", total=sum(self.weights.values()))

    def __enter__(self):
        if self.progress is not None:
            self.progress.start()
        return self

    def __exit__(self, *exc) -> None:
        if self.progress is not None:
            self.progress.update(self.task, description="done")
            self.progress.stop()

    def start(self, name: str, text: str) -> None:
        self.current = name
        if self.progress is not None:
            self.progress.update(self.task, description=text, completed=self.done)

    def fraction(self, f: float) -> None:
        """Progress within the current step, f in [0, 1]."""
        if self.progress is not None and self.current is not None:
            f = min(max(f, 0.0), 1.0)
            self.progress.update(self.task, completed=self.done + f * self.weights[self.current])

    def finish(self) -> None:
        self.done += self.weights.get(self.current, 0.0)
        if self.progress is not None:
            self.progress.update(self.task, completed=self.done)


@dataclass
class StudyRun:
    """The state a section works on.

    Attributes
    ----------
    spec : dict
        The full, checked specification.
    design : Design
        The design analysed.
    scales : RodUnits or None
    units : RodUnits or NoUnits
    lo, hi : float
        The response range in Omega.
    near : float
        The parametric resonance searched (instability, tongue).
    problem : DesignProblem or None
        The design problem to optimize.
    centre : StudyRange or None
        The range rule's result when the study is centred on its operating speed
        (:func:`centred_spec`); None when the study gives its range.
    data, objects : dict
        What the sections fill (see :class:`StudyResult`).
    bar : progress bar
        ``fraction(f)`` reports progress within the current section.
    """

    spec: dict
    design: Design
    scales: RodUnits | None
    units: RodUnits | NoUnits
    lo: float
    hi: float
    near: float
    problem: object
    data: dict
    objects: dict
    bar: _Steps | None = None
    failures: list = field(default_factory=list)
    incomplete: list = field(default_factory=list)
    start: Design | None = None
    subject: str = "design"
    centre: StudyRange | None = None

    def note(self, text: str) -> None:
        self.data["notes"].append(text)

    @property
    def validity(self) -> float:
        return float((self.spec.get("verdict") or {}).get("validity", VALIDITY))


# ---------------------------------------------------------------------------
# the studied range
# ---------------------------------------------------------------------------

def centred_spec(spec: dict, design: Design, scales: RodUnits | None, quick: bool) -> StudyRange:
    """Fill in the ranges a study centred on its operating speed leaves None
    (``spec.CENTRED_KEYS``) from the operating speed and the rod's first natural frequency
    at rest (:func:`cranksynth.study.ranges.study_range`), in place.

    Returns
    -------
    StudyRange

    Raises
    ------
    ParameterError
        A ``harmonics.omega`` the file gives that misses the derived response range.
    """
    from cranksynth.rod.modal import natural_frequencies

    rng = study_range(given_operating(spec, scales),
                      float(natural_frequencies(design, omega=0.0, kind="transverse")[0]))
    lo, hi = rng.omega
    spec["response"]["omega"] = [lo, hi]
    grids = merge(DEFAULT_STUDY, QUICK_OVERRIDES, ()) if quick else DEFAULT_STUDY
    h = spec["harmonics"]
    if h["omega"] is None:
        h["omega"] = [*harmonics_range(lo, hi), grids["harmonics"]["omega"][2]]
    elif not max(h["omega"][0], lo) < min(h["omega"][1], hi):
        raise ParameterError("harmonics.omega", h["omega"], f"a range overlapping the studied range "
                             f"Omega {lo:.4g}..{hi:.4g} (from the operating speed: give response.omega "
                             "to study another)")
    sh = spec["superharmonic"]
    if sh["S"] is None:
        # the default grid, widened to twice the design's S so that the design lies inside it
        s_hi = max(float(grids["superharmonic"]["S"][1]), 2.0 * design.S)
        sh["S"] = [0.0, s_hi, grids["superharmonic"]["S"][2]]
    if sh["orders"] is None:
        sh["orders"] = rng.orders
    return rng


def range_data(run: StudyRun) -> dict:
    """The studied range, why it is that range, and each resonance of ``ranges.RESONANCES``
    with its speed and whether the range covers it (in rpm for an SI rod)."""
    from cranksynth.study import ranges

    w, u, c = operating_omega(run), run.units, run.centre
    if c is not None:
        rows = c.resonances
    else:
        # a range the study gives: the resonances at the single-mode rod's multiples of Omega = 1
        rows = [ranges.Resonance(k, name, m, m / w, bool(run.lo <= m <= run.hi))
                for k, name, m, _ in RESONANCES]
    return {"centred": c is not None, "operating_given": given_operating(run.spec, run.scales) is not None,
            "omega": [ser.finite(run.lo), ser.finite(run.hi)],
            "rpm": [u.rpm(run.lo), u.rpm(run.hi)], "operating_omega": ser.finite(w),
            "operating_rpm": u.rpm(w), "neighbourhood": list(ranges.NEIGHBOURHOOD),
            "factor": ranges.RESONANCE_FACTOR,
            "first_frequency": ser.finite(c.first_frequency) if c is not None else None,
            "resonances": [{"key": r.key, "name": r.name, "omega": ser.finite(r.omega), "rpm": u.rpm(r.omega),
                            "ratio": ser.finite(r.ratio), "studied": r.studied,
                            "side": "above" if r.ratio > 1.0 else "below"} for r in rows]}


#: A centred study's response takes at least this many steps over its range: the default
#: step limit (0.1 in arclength) crosses the quasi-static response of a rod far below its
#: resonances, 0.016..0.25 for the compressor rod, in 7 points, a polygon on the page.
CENTRED_RESPONSE_STEPS = 40


def response_options(run: StudyRun):
    """The frequency response's continuation options: the defaults, with the step limit of a
    centred study set so that the branch has about :data:`CENTRED_RESPONSE_STEPS` points or
    more over the range."""
    from cranksynth.core.continuation import ContinuationOptions

    if run.centre is None:
        return None
    base = ContinuationOptions()
    ds_max = min(base.ds_max, (run.hi - run.lo) / CENTRED_RESPONSE_STEPS)
    return ContinuationOptions(ds_max=ds_max, ds0=min(base.ds0, ds_max))


def far_above(run: StudyRun, keys: tuple[str, ...]) -> str:
    """ "the principal parametric resonance at 115400 rpm (Omega 2) is far above the operating
    speed (32 times)" for the resonances ``keys`` a centred study's range does not cover ("" if it
    covers one, and for a study that gives its range)."""
    if run.centre is None:
        return ""
    rows = [r for r in run.data["range"]["resonances"] if r["key"] in keys]
    if not rows or any(r["studied"] for r in rows):
        return ""
    parts = [f"the {r['name']} at " + (f"{r['rpm']:.0f} rpm (Omega {r['omega']:.4g})" if r["rpm"] is not None
                                       else f"Omega {r['omega']:.4g}") for r in rows]
    times = ", ".join(f"{r['ratio']:.3g}" for r in rows)
    return (f"{' and '.join(parts)} {'is' if len(rows) == 1 else 'are'} far above the operating speed "
            f"({times} times; the study covers resonances up to {run.data['range']['factor']:g} times it)")


#: Sections a study centred on its operating speed leaves out when the resonances they are about
#: lie far above it (a study file that gives response.omega studies its own range instead).
FAR_SECTIONS = {"instability": ("parametric",), "tongue": ("parametric",),
                "superharmonic": ("superharmonic_2", "superharmonic_3")}


def not_studied(run: StudyRun, name: str) -> str:
    """Why a centred study leaves section ``name`` out ("" when it computes it)."""
    if run.centre is None or name not in FAR_SECTIONS:
        return ""
    if name == "superharmonic" and run.spec["superharmonic"]["orders"]:
        return ""                       # orders the file gives, or those the range covers
    return far_above(run, FAR_SECTIONS[name])


#: A speed in a failure's message ("Omega=0.7375").
_OMEGA = re.compile(r"Omega ?= ?([0-9]+(?:\.[0-9]*)?(?:e[-+]?[0-9]+)?)")


def failure_reason(exc: BaseException, run: StudyRun) -> str:
    """One line for a section that could not be computed: the failure's first clause (the
    iteration histories of the full message go to data.json and ``--verbose``), its speeds in
    rpm, and the speed from which the response exceeds the model's validity bound."""
    text = exc.message if isinstance(exc, ConvergenceError) else str(exc)
    text = " ".join(text.split(": ", 1)[0].split())
    speeds = [float(m.group(1)) for m in _OMEGA.finditer(text)]

    def at(m: re.Match) -> str:
        w = float(m.group(1))
        return f"Omega={w:.6g}" + (f" ({run.units.rpm(w):.0f} rpm)" if run.units.si else "")

    text = _OMEGA.sub(at, text)
    onset = (run.data.get("response") or {}).get("validity_from")
    grown = _DIVERGED.search(exc.message if isinstance(exc, ConvergenceError) else str(exc))
    if onset and (not speeds or max(speeds) >= onset["omega"]):
        text += (f" (the response is beyond the model's validity, max |v|/L > {run.validity:g}, from "
                 f"{validity_onset_text(run)} up)")
    elif grown:
        # no response onset to name (none computed, or it ends below): the simulation start's
        # growth from rest says the same at this speed
        text += (f" (from rest the response grows to max |v|/L = {float(grown.group(1)):.3g} there, far "
                 f"beyond the model's validity, {run.validity:g})")
    return text


#: The simulation start's divergence in a periodic_orbit failure ("diverges: max |output| 1.08").
_DIVERGED = re.compile(r"from the simulation start: diverges: max \|output\| ([0-9.]+(?:e[-+]?[0-9]+)?)")


def validity_onset_text(run: StudyRun) -> str:
    """ "14539 rpm" (or "Omega 0.2906"): where the response first exceeds the validity bound
    ("" where it never does or no response was computed)."""
    onset = (run.data.get("response") or {}).get("validity_from")
    if not onset:
        return ""
    return f"{onset['rpm']:.0f} rpm" if onset.get("rpm") is not None else f"Omega {onset['omega']:.4g}"


# ---------------------------------------------------------------------------
# sections
# ---------------------------------------------------------------------------

def _si_rod(run: StudyRun, design: Design) -> dict | None:
    """The SI rod of a design: the study's own rod, or (for an optimized design) the same
    length, section and material with the slider mass, crank radius and damping of the design."""
    if run.scales is None:
        return None
    if design is run.start or run.subject == "design":
        # the slider force is the design's (a SliderForce), not one of the rod's SI numbers
        rod = {k: v for k, v in run.spec["rod"].items() if k != "slider_force"}
        rod.setdefault("c", run.scales.c)
        rod.setdefault("allowable", run.scales.allowable)
    else:
        rod = run.scales.physical(design)
    for k in ("mu_c", "mu_b", "mu_s"):
        rod.setdefault(k, 0.0)
    return rod


def si_data(rod: dict | None) -> dict | None:
    """An SI rod as shown: every field, the rod mass, and the slider mass in g, crank radius in mm."""
    if rod is None:
        return None
    out = {k: (v if k == "model" else ser.finite(v)) for k, v in rod.items()}
    if rod.get("model") == DISTRIBUTED:
        # the section as the distributed rod uses it (the defaults of from_physical filled in)
        out.update({k: ser.finite(v) for k, v in distributed_section(
            rod["E"], rod["I"], rod["rho"], rod.get("G"), rod.get("nu"), rod.get("shear_coefficient"),
            rod.get("J")).items()})
    out["rhoAL"] = ser.finite(rod["rho"] * rod["A"] * rod["L"])
    out["m_slider_g"] = ser.finite(1e3 * rod["m_slider"])
    out["r_mm"] = ser.finite(1e3 * rod["r"])
    out["c_mm"] = ser.finite(1e3 * rod["c"]) if rod.get("c") else None
    out["allowable_mpa"] = ser.finite(rod["allowable"] / 1e6) if rod.get("allowable") else None
    return out


def section_design(run: StudyRun) -> None:
    """The design analysed, in both unit systems, with its plausibility as hardware."""
    design, scales, units = run.design, run.scales, run.units
    rod = _si_rod(run, design)
    # the exact rod's offset is part of its model, not of its parameter vector (design.fields)
    shown = design.fields + (("offset",) if design.variant == "exact" and design.offset else ())
    dd = {"dimensionless": {k: ser.finite(getattr(design, k)) for k in shown},
          "variant": design.variant, "si": si_data(rod), "scales": None, "subject": run.subject,
          "hardware": vd.hardware_flags(rod, design), "validity": run.validity}
    if scales is not None:
        dd["scales"] = {"omega_1t": ser.finite(scales.omega_1t),
                        "f_1t_hz": ser.finite(scales.omega_1t / (2 * math.pi)),
                        "rpm_at_omega_1": units.rpm(1.0), "length": ser.finite(scales.length),
                        "time": ser.finite(scales.time), "euler_load": ser.finite(scales.euler_load),
                        "validity_mm": ser.finite(1e3 * run.validity * scales.length)}
    run.data["design"] = dd
    # the page speaks about this rod, from its own numbers
    generated = describe_rod(rod) if rod is not None else describe_design(design)
    if design.slider_force is not None and scales is not None:
        f = design.slider_force
        peak, angle = f.largest()
        cycle = "the revolution" if f.revolutions == 1 else "the two revolutions of a four-stroke cycle"
        generated += (f" A slider (gas or process) force acts on the piston: a table of "
                      f"{len(f.force)} points over {cycle}, at most "
                      f"{peak * scales.force:.4g} N at a crank angle of "
                      f"{angle % (360.0 * f.revolutions):.1f} deg.")
    if run.subject == "optimum":
        generated = "The optimized design of the problem below. " + generated
    if run.data["description"] and "user_description" not in run.data:
        run.data["user_description"] = run.data["description"]
    run.data["description"] = generated
    if not run.data["title"]:
        run.data["title"] = rod_title(run.spec["rod"]) if scales is not None else (
            f"Design S = {design.S:.4g}, xi = {design.xi:.4g}, mu2 = {design.mu2:.4g}")


def section_response(run: StudyRun) -> None:
    """The frequency response over the range (required: a failure stops the study)."""
    from cranksynth.core.continuation import frequency_response

    lo, hi, units = run.lo, run.hi, run.units

    def cb(w: float) -> None:
        run.bar.fraction((w - lo) / (hi - lo))

    br = frequency_response(run.design, omega=(lo, hi), options=response_options(run), progress=cb)
    run.objects["branch"] = br
    d = ser.branch_data(br, units)
    d.update({"omega_range": [lo, hi], "rpm_range": [units.rpm(lo), units.rpm(hi)],
              "complete": bool(br.complete)})
    i = int(np.argmax(br.amplitude))
    d["peak"] = {"omega": ser.finite(br.omega[i]), "rpm": units.rpm(br.omega[i]),
                 "amplitude": ser.finite(br.amplitude[i]), "amplitude_mm": units.mm(br.amplitude[i])}
    # the orbit found from rest at each end of the range (as `cranksynth orbit` finds it): a
    # branch can reach an end on another orbit (inside a fold region), and a band or the
    # peak there describes that orbit, not the response the rod starts on
    from cranksynth.study.commands import end_checks

    checks = end_checks(run.design, (lo, hi), units)
    d["end_checks"] = checks
    peak_check = vd.check_at(checks, d["peak"]["omega"])
    if peak_check is not None:
        d["peak"]["end_check"] = peak_check
        d["peak"]["other_orbit"] = bool(peak_check["amplitude"] is None or not math.isclose(
            peak_check["amplitude"], d["peak"]["amplitude"], rel_tol=1e-6))
    # the unstable bands end at the located special points (and a checked range end), not at
    # continuation points
    d["unstable_intervals"] = vd.unstable_bands(br, units, checks)
    d["fold_regions"] = vd.fold_regions(br, units, checks)
    _flag_amplitudes(run, d)
    run.data["response"] = d
    if not d["complete"]:
        raise ConvergenceError(f"the frequency response stopped at Omega={float(br.omega[-1]):.6g} "
                               f"before {hi:g}: {br.stop_detail}")


def _flag_amplitudes(run: StudyRun, d: dict) -> None:
    """Mark special points beyond the validity bound; bending stress at each (SI rod)."""
    br_points = {sp.label: sp for sp in run.objects["branch"].special_points}
    for p in d["special_points"]:
        p["beyond_validity"] = bool(p["amplitude"] is not None and p["amplitude"] > run.validity)
        sp = br_points.get(p["label"])
        if stress_available(run) and sp is not None and sp.orbit is not None:
            from cranksynth.rod.stress import peak_stress

            p["bending_mpa"] = ser.finite(peak_stress(sp.orbit, run.scales).bending / 1e6)
    d["peak"]["beyond_validity"] = bool(d["peak"]["amplitude"] > run.validity)
    d["n_beyond_validity"] = int(np.sum(np.asarray(run.objects["branch"].amplitude) > run.validity))
    w = validity_onset(run.objects["branch"], run.validity)
    d["validity_from"] = None if w is None else {"omega": ser.finite(w), "rpm": run.units.rpm(w)}


def validity_onset(branch, bound: float) -> float | None:
    """The lowest speed at which the branch's amplitude exceeds ``bound`` (linear between the
    two points that straddle it; the point's own speed where the branch starts beyond it),
    None where it never does."""
    w, a = np.asarray(branch.omega, float), np.asarray(branch.amplitude, float)
    out = [float(w[i]) for i in np.flatnonzero(a > bound)
           if i == 0 or a[i - 1] > bound]       # the branch starts (or a joined run restarts) beyond it
    for i in np.flatnonzero((a[:-1] <= bound) & (a[1:] > bound) | (a[:-1] > bound) & (a[1:] <= bound)):
        f = (bound - a[i]) / (a[i + 1] - a[i])
        out.append(float(w[i] + f * (w[i + 1] - w[i])))
    return min(out) if out else None


def stress_available(run: StudyRun) -> bool:
    """Whether stresses can be given: an SI rod with its section, and a model with a
    spatial shape (:func:`cranksynth.peak_stress` needs ``model.shape_weights``)."""
    return bool(run.scales is not None and run.scales.has_section
                and contract(run.design.model).has_shape)


def section_pd_branches(run: StudyRun) -> None:
    """The period-2 branches born at the period doublings (a distributed rod's over the window
    around its located PDs, :func:`distributed_pd_window`, with a bounded step count)."""
    from cranksynth.core.continuation import ContinuationOptions, period_doubled_branches

    br = run.objects["branch"]
    steps = int(run.spec["response"].get("pd_max_steps", 2000))
    rng = (run.lo, run.hi)
    bound = None
    if run.design.distributed:
        steps = min(steps, DISTRIBUTED_PD_STEPS)
        rng = distributed_pd_window(br, run.lo, run.hi)
        bound = {"omega": ser.floats(rng) if rng else None, "max_steps": steps,
                 "window": DISTRIBUTED_PD_WINDOW,
                 "rpm": [run.units.rpm(w) for w in rng] if rng else None}
    pdl = period_doubled_branches(br, rng, ContinuationOptions(max_steps=steps)) if rng else []
    run.objects["pd_branches"] = pdl
    rows = []
    for pd, b in pdl:
        amax = float(np.max(b.amplitude)) if len(b) else math.nan
        rows.append({"from": pd.label, "from_omega": ser.finite(pd.omega),
                     "from_rpm": run.units.rpm(pd.omega),
                     **ser.branch_data(b, run.units), "max_amplitude": ser.finite(amax),
                     "max_amplitude_mm": run.units.mm(amax), "beyond_validity": bool(amax > run.validity)})
    run.data["pd_branches"] = {"branches": rows, "bounded": bound}


#: The distributed rod's period-2 branches are followed over its located PDs widened by this
#: fraction of their spread (PD2 - PD1) on each side (of its Omega for a single PD).  At the
#: window's lower end the branch from PD2 of the default rod as distributed reaches max |v| =
#: 0.15, 7.5 times the 2 % validity bound (docs/distributed.md 8.4).
DISTRIBUTED_PD_WINDOW = 0.1

#: Step limit of each period-2 branch of a distributed rod (those of the default rod as
#: distributed reach the window's end in far fewer points: docs/distributed.md 8.4, from
#: ``python bench/distributed_report.py --rod default``).
DISTRIBUTED_PD_STEPS = 100


def distributed_pd_window(branch, lo: float, hi: float) -> tuple[float, float] | None:
    """The Omega window over which a distributed rod's period-2 branches are followed: the
    located PDs of ``branch`` widened by :data:`DISTRIBUTED_PD_WINDOW` of their spread on
    each side, clipped to the response range [lo, hi] (None without a PD)."""
    pds = [float(sp.omega) for sp in branch.points("PD")]
    if not pds:
        return None
    a, b = _widened(min(pds), max(pds))
    return max(lo, a), min(hi, b)


def _widened(a: float, b: float) -> tuple[float, float]:
    """[a, b] widened by :data:`DISTRIBUTED_PD_WINDOW` of its width on each side (of a for
    a single speed, a == b)."""
    pad = DISTRIBUTED_PD_WINDOW * (b - a if b > a else a)
    return a - pad, b + pad


def operating_omega(run: StudyRun) -> float:
    """The operating speed in Omega (the middle of the range if none was given)."""
    w = given_operating(run.spec, run.scales)
    return 0.5 * (run.lo + run.hi) if w is None else w


def given_operating(spec: dict, scales: RodUnits | None) -> float | None:
    """The operating speed a study gives, in Omega (None if it gives none)."""
    op = spec.get("operating") or {}
    if "rpm" in op:                       # study_spec: only with an SI rod
        return scales.omega_from_rpm(float(op["rpm"]))
    if "omega" in op:
        return float(op["omega"])
    return None


def no_operating_note(run: StudyRun, w: float) -> str:
    """The one line of a study that gives no operating speed: which range it studies and why,
    in rpm for an SI rod, and that the verdict is at the range's middle ``w`` (Omega)."""
    u = run.units

    def at(x: float) -> str:
        return f"{u.rpm(x):.0f} rpm (Omega {x:.4g})" if u.si else f"Omega {x:.4g}"

    lo, hi = run.lo, run.hi
    default = [lo, hi] == list(DEFAULT_STUDY["response"]["omega"])
    why = ("the range the study gives (response.omega)" if not default else
           "the default range in units of the rod's first flexural frequency, from below its "
           "superharmonic resonance of order 3 to above its principal parametric resonance")
    return (f"No operating speed was given (no [operating] table): the study covers {at(lo)} to {at(hi)}, "
            f"{why}; the operating-speed section and the verdict are at its middle, {at(w)}, not at an "
            "operating speed (give [operating] rpm to centre the study on one).")


def section_operating(run: StudyRun) -> None:
    """The periodic response at the operating speed."""
    from cranksynth.core.collocation import periodic_orbit

    w = operating_omega(run)
    given = given_operating(run.spec, run.scales) is not None
    if not given:
        run.note(no_operating_note(run, w))
    orb = periodic_orbit(run.design, w)
    run.objects["operating_orbit"] = orb
    run.data["operating"] = ser.orbit_data(orb, run.units, int(run.spec["harmonics"]["kmax"]))
    run.data["operating"]["given"] = given
    run.data["operating"]["beyond_validity"] = bool(orb.amplitude > run.validity)
    if orb.amplitude > run.validity:
        at = f"{run.units.rpm(w):.0f} rpm (Omega {w:.4g})" if run.units.si else f"Omega {w:.4g}"
        onset = validity_onset_text(run)
        run.data["operating"]["validity_reason"] = (
            f"The response at the operating speed {at} is beyond the model's validity: max |v|/L = "
            f"{orb.amplitude:.3g} > {run.validity:g}" + (f"; the response exceeds it from {onset} up" if onset
                                                       else ""))
    if stress_available(run):
        from cranksynth.rod.stress import peak_stress

        st = peak_stress(orb, run.scales, validity=run.validity)
        run.objects["operating_stress"] = st
        run.data["operating"]["stress"] = ser.stress_data(st)
        if run.design.slider_force is not None:
            run.data["operating"]["stress"].update(gas_load_data(run.design, run.scales, st))


def gas_load_data(design: Design, scales: RodUnits, st: StressResult) -> dict:
    """The slider force's numbers at the operating speed, in N: the largest gas force and its
    crank angle, the rod's static buckling load under an end force and the buckling ratio of
    the largest compression (gas plus inertia load, from the rod's own axial strain).

    Parameters
    ----------
    design : Design
        A distributed rod with a ``slider_force``.
    scales : RodUnits
        Its SI scales (from :meth:`Design.from_physical`).
    st : StressResult
        :func:`cranksynth.peak_stress` of its orbit at the operating speed.
    """
    peak, angle = design.slider_force.largest()
    load = static_buckling_load(design, scales)
    comp = st.compression_force
    return {"gas_force_max": ser.finite(peak * scales.force),
            # within the table's cycle: 0..720 deg for a four-stroke force
            "gas_force_crank_deg": ser.finite(angle % (360.0 * design.slider_force.revolutions)),
            "buckling_load": ser.finite(load),
            "buckling_ratio": None if comp is None else ser.finite(comp / load)}


def section_instability(run: StudyRun) -> None:
    """The principal parametric instability interval around ``near``."""
    from cranksynth.core.continuation import instability_width

    iv = instability_width(run.design, near=run.near)
    run.objects["instability"] = iv
    run.data["instability"] = ser.instability_data(iv, run.units)


def section_tongue(run: StudyRun) -> None:
    """The PD curve in (Omega, parameter) through the interval's first PD (a distributed rod's
    over :func:`distributed_tongue_bounds` with a bounded step count)."""
    from cranksynth.core.continuation import TongueOptions, special_point_curve

    iv = run.objects.get("instability")
    t_cfg = run.spec["tongue"]
    par = t_cfg.get("parameter", "xi")
    if iv is None or (iv.pd1 or iv.pd2) is None:
        from cranksynth.study.commands import no_tongue_reason

        run.data["tongue"] = {"parameter": par, "available": False, "note": no_tongue_reason(iv)}
        return
    # without the study's own ds_max the curve takes TongueOptions' steps: each point is a
    # converged PD point and the tip is located, so a finer spacing only adds points to draw
    ds = float(t_cfg.get("ds_max", TongueOptions.ds_max))
    steps = TongueOptions.max_steps
    if run.design.distributed:
        bounds, om = distributed_tongue_bounds(run.design, par, iv, t_cfg.get("bounds"), t_cfg.get("omega"))
        steps = DISTRIBUTED_TONGUE_STEPS
    else:
        bounds, om = tongue_bounds(run.design, par, run.near, t_cfg.get("bounds"), t_cfg.get("omega"))
    cv = special_point_curve(iv.pd1 or iv.pd2, par, bounds, omega=om,
                             options=TongueOptions(ds_max=ds, ds0=min(TongueOptions.ds0, ds),
                                                   max_steps=steps))
    run.objects["tongue"] = cv
    run.data["tongue"] = ser.tongue_data(cv, run.design, bounds, om, run.units)
    if run.design.distributed:
        # what the bounded curve covered, from its own points (tongue_data has its completeness)
        run.data["tongue"]["bounded"] = {
            "max_steps": steps, "factor": DISTRIBUTED_TONGUE_FACTOR, "window": DISTRIBUTED_PD_WINDOW,
            "covered": ser.floats(cv.covered),
            "omega_covered": ser.floats((np.min(cv.omega), np.max(cv.omega))),
            "given_bounds": bool(t_cfg.get("bounds")), "given_omega": bool(t_cfg.get("omega"))}
        b = run.data["tongue"]["bounded"]
        if run.scales is not None:
            # the same ranges in the rod's units: crank speed, and xi as the crank radius
            b["omega_bounds_rpm"] = [run.units.rpm(w) for w in om]
            b["omega_covered_rpm"] = [run.units.rpm(w) for w in b["omega_covered"]]
            if par == "xi":
                b["covered_mm"] = [ser.finite(1e3 * v * run.scales.length) for v in b["covered"]]
                b["bounds_mm"] = [ser.finite(1e3 * v * run.scales.length) for v in bounds]


#: A distributed rod's tongue is continued from 0 to this multiple of the design's value of the
#: parameter (by default): the part of the curve through the tip and the design's two PDs.
DISTRIBUTED_TONGUE_FACTOR = 1.25

#: Step limit of a distributed rod's tongue in each direction from its PD (the default rod's
#: tongue as distributed is complete well within it; docs/distributed.md 8.4).
DISTRIBUTED_TONGUE_STEPS = 80


def distributed_tongue_bounds(design: Design, parameter: str, iv, bounds=None, omega=None):
    """Bounds of a distributed rod's tongue: the parameter from 0 to
    :data:`DISTRIBUTED_TONGUE_FACTOR` times its value (inside its domain), Omega over the
    located PDs of ``iv`` widened by :data:`DISTRIBUTED_PD_WINDOW` of the interval's
    width on each side; given ``bounds`` / ``omega`` are kept."""
    from cranksynth.core.continuation import domain_bounds

    if not bounds:
        v = float(getattr(design, parameter))
        top = DISTRIBUTED_TONGUE_FACTOR * v if v > 0 else 1.0
        bounds = domain_bounds(design, parameter, (0.0, min(0.99, top) if parameter == "xi" else top))
    if not omega:
        a = float(iv.pd1.omega) if iv.pd1 is not None else float(iv.omega_range[0])
        b = float(iv.pd2.omega) if iv.pd2 is not None else float(iv.omega_range[1])
        omega = _widened(a, b)
    return (float(bounds[0]), float(bounds[1])), (float(omega[0]), float(omega[1]))


def section_superharmonic(run: StudyRun) -> None:
    """The k-th harmonic at Omega = 1/k against the mass ratio S."""
    from cranksynth.core.collocation import periodic_orbit

    s_lo, s_hi, n = run.spec["superharmonic"]["S"]
    asked = int(n)
    if run.design.distributed:
        n = min(asked, DISTRIBUTED_SUPERHARMONIC_POINTS)
    grid = np.linspace(float(s_lo), float(s_hi), int(n))
    orders = [int(o) for o in run.spec["superharmonic"]["orders"]]
    curves, done, total = [], 0, len(orders) * (len(grid) + 1)
    for order in orders:
        w = 1.0 / order
        amps, prev = [], None
        for s in grid:
            prev = periodic_orbit(run.design.replace(S=float(s)), w, guess=prev)
            amps.append(prev.harmonic(order * prev.k))
            done += 1
            run.bar.fraction(done / total)
        top = periodic_orbit(run.design, w)
        at = top.harmonic(order * top.k)
        done += 1
        i = int(np.argmin(amps))
        curves.append({"order": order, "omega": ser.finite(w), "rpm": run.units.rpm(w),
                       "amplitude": ser.floats(amps), "at_design": ser.finite(at),
                       "at_design_mm": run.units.mm(at), "grid_min_S": ser.finite(grid[i]),
                       "grid_min_amplitude": ser.finite(amps[i])})
    run.data["superharmonic"] = {"S": ser.floats(grid), "design_S": ser.finite(run.design.S),
                                 "curves": curves, "n_points": len(grid), "n_asked": asked}
    if run.design.distributed:
        run.data["superharmonic"]["bounded"] = {"max_points": DISTRIBUTED_SUPERHARMONIC_POINTS}


#: Values of S a distributed rod's superharmonics are computed at, at most (one orbit per value
#: and order, each started from the previous S's).
DISTRIBUTED_SUPERHARMONIC_POINTS = 7


#: Points of the response branch the harmonics of a distributed rod are taken at, at most.
DISTRIBUTED_HARMONIC_POINTS = 21


def _branch_harmonics(run: StudyRun, w_lo: float, w_hi: float, n: int, kmax: int):
    """(Omega, harmonics) at up to ``n`` (and DISTRIBUTED_HARMONIC_POINTS) points of the study's
    response branch inside [w_lo, w_hi], in branch order.

    A distributed rod's orbits are expensive, and started cold or from the orbit at the
    previous speed in a fold region they took 5 to 16 Newton iterations, each a full
    linearization (the stubby rod of tests/test_distributed_cli_files.py); the
    branch's points are solved already, one linearization each rebuilds their orbits, and
    they follow the branch through the folds.
    """
    br = run.objects["branch"]
    idx = np.flatnonzero((br.omega >= w_lo) & (br.omega <= w_hi))
    if not len(idx):            # a range between two points of the branch: the nearest one
        idx = np.array([int(np.argmin(np.abs(br.omega - 0.5 * (w_lo + w_hi))))])
    m = min(n, DISTRIBUTED_HARMONIC_POINTS)
    if len(idx) > m:
        idx = idx[np.unique(np.linspace(0, len(idx) - 1, m).round().astype(int))]
    run.note(f"The harmonics of the distributed rod are those of {len(idx)} points of its response branch "
             f"in Omega {w_lo:.4g}..{w_hi:.4g} (at most {DISTRIBUTED_HARMONIC_POINTS}; no separate run-up).")
    rows = []
    for j, i in enumerate(idx):
        rows.append(crank_orders(br.orbit(int(i)), kmax))
        run.bar.fraction((j + 1) / len(idx))
    return np.asarray(br.omega[idx], float), np.array(rows)


def crank_orders(orb, kmax: int) -> np.ndarray:
    """Amplitudes 2|c| of the crank orders 1..kmax of an orbit: its harmonics n k of the base
    frequency Omega / k (k = 2 for a four-stroke slider force, whose half orders this table
    leaves out; the orbit's own harmonics hold them)."""
    return orb.harmonics(kmax * orb.k)[0][orb.k::orb.k]


def section_harmonics(run: StudyRun) -> None:
    """The harmonic content along a warm-started run-up, and the superharmonic peaks."""
    from cranksynth.core.collocation import periodic_orbit

    h_cfg = run.spec["harmonics"]
    kmax = int(h_cfg["kmax"])
    w_lo, w_hi, n = h_cfg["omega"]
    w_lo, w_hi = max(float(w_lo), run.lo), min(float(w_hi), run.hi)
    if run.design.distributed:
        grid, H = _branch_harmonics(run, w_lo, w_hi, int(n), kmax)
    else:
        grid = np.linspace(w_lo, w_hi, int(n))
        rows, prev = [], None
        for j, w in enumerate(grid):
            # warm-started run-up: follows the branch as the machine speeds up
            prev = periodic_orbit(run.design, float(w), guess=prev)
            rows.append(crank_orders(prev, kmax))
            run.bar.fraction((j + 1) / len(grid))
        H = np.array(rows)
    peaks = []
    for order in range(2, kmax + 1):
        m = (grid >= 0.85 / order) & (grid <= 1.15 / order)
        if m.sum() < 3:
            continue
        idx = np.flatnonzero(m)
        j = int(idx[np.argmax(H[idx, order - 1])])
        peaks.append({"order": order, "omega": ser.finite(grid[j]), "rpm": run.units.rpm(grid[j]),
                      "amplitude": ser.finite(H[j, order - 1]), "amplitude_mm": run.units.mm(H[j, order - 1]),
                      "interior": bool(idx[0] < j < idx[-1])})
    run.data["harmonics"] = {"kmax": kmax, "omega": ser.floats(grid), "n_points": len(grid),
                             "omega_range": [ser.finite(w_lo), ser.finite(w_hi)],
                             "amplitude": [ser.floats(H[:, k]) for k in range(kmax)],
                             "superharmonic_peaks": peaks}


def section_modal(run: StudyRun) -> None:
    """Natural frequencies, the Campbell diagram over the range and the modal convergence
    (the study's modes against one more), with the crossings of modes the model leaves out."""
    from cranksynth.study.commands import modal_result

    m_cfg = run.spec["modal"]
    n = int(run.design.modes)
    dist = run.design.distributed
    top = max_modes(run.design)
    # the distributed rod's check against the Galerkin rods is its own section
    conv = (n, n + 1) if m_cfg.get("convergence", True) and n < top and not dist else None
    # a centred study far below the parametric resonance compares no instability widths
    near = None if far_above(run, FAR_SECTIONS["instability"]) else run.near
    cb, mc, data = modal_result(run.design, run.scales, (run.lo, run.hi), orders=tuple(m_cfg["orders"]),
                                samples=int(m_cfg.get("samples", 60)), convergence=conv, near=near,
                                known=_known_response(run, near) if conv else None)
    run.objects["campbell"] = cb
    run.objects["modal_convergence"] = mc
    data.pop("command")
    data.pop("design")
    data["variant"] = run.design.variant
    w = operating_omega(run)
    data["operating_omega"] = ser.finite(w)
    data["near_operating"] = [
        {**c, "margin_percent": ser.finite(100.0 * (w - c["omega"]) / c["omega"])}
        for c in data["crossings"] if not c["modelled"] and abs(w - c["omega"]) <= 0.1 * c["omega"]]
    if n < top and not dist:
        data["operating_check"] = _operating_check(run, w, n + 1)
    run.data["modal"] = data


def _known_response(run: StudyRun, near: float | None) -> dict | None:
    """The study's own response and instability interval for the modal check's first N (the
    same computations it would repeat: the default options over the study's range), or None
    when the study's differ (a centred study's step limit) or a section did not give them."""
    br, iv = run.objects.get("branch"), run.objects.get("instability")
    n = int(run.design.modes)
    # a dissertation's form is checked on the Galerkin rods, not on its own model
    if response_options(run) is not None or br is None or with_modes(run.design, n) != run.design or (
            near is not None and (iv is None or iv.near != near)):
        return None
    return {n: (br, iv if near is not None else None)}


def section_distributed(run: StudyRun) -> None:
    """Whether the simple model is enough: a distributed rod against the single-mode and N-mode
    Galerkin rods (frequencies, the operating speed, the located special points); a single-mode
    SI rod's slenderness, first Timoshenko and axial frequencies (closed forms)."""
    if run.design.distributed:
        run.data["distributed"] = slender.distributed_check(
            run.design, run.scales, run.units, operating_omega(run), (run.lo, run.hi),
            run.objects.get("branch"), run.objects.get("operating_orbit"))
    elif run.scales is not None and run.scales.has_section and run.subject == "design":
        run.data["distributed"] = slender.slenderness_check(run.design, run.scales, _si_rod(run, run.design))
    else:
        run.data["distributed"] = {"available": False}


def section_dissertation(run: StudyRun) -> None:
    """The dissertation's printed equation (4.21) against the study's rod: the response at the
    operating speed, each special point, the instability interval's ends
    (:func:`cranksynth.study.dissertation.dissertation_check`; the rod's response, orbit and
    interval are the study's own)."""
    iv = run.objects.get("instability")
    d, bp = dissertation.dissertation_check(
        run.design, run.scales, run.units, operating_omega(run), (run.lo, run.hi), run.objects["branch"],
        orbit=run.objects.get("operating_orbit"), interval=iv, near=run.near, options=response_options(run),
        validity=run.validity, stresses=stress_available(run))
    if d["available"] and iv is None:
        # the instability section was left out (far above a centred study's range) or failed
        why = (run.data.get("instability") or {}).get("not_studied") or "its section did not compute it"
        d["instability_note"] = f"the rod's instability interval is not in this report ({why})"
    run.objects["dissertation_branch"] = bp
    run.data["dissertation"] = d


#: Relative change of the operating response with one more mode beyond which the
#: verdict cautions that the study's model is not converged there.
MODAL_CHANGE_CAUTION = 0.05


def _operating_check(run: StudyRun, w: float, modes: int) -> dict:
    """The response at the operating speed with ``modes`` modes beside the study's (the exact
    rod's own, the Galerkin rod's for the dissertation's forms: :func:`~cranksynth.rod.modal.with_modes`)."""
    from cranksynth.core.collocation import periodic_orbit

    base = run.objects.get("operating_orbit") or periodic_orbit(run.design, w)
    more = periodic_orbit(with_modes(run.design, modes), w)
    a0, a1 = base.span_amplitude, more.span_amplitude
    change = (a1 - a0) / a0 if a0 > 0 else None
    return {"modes": modes, "omega": ser.finite(w), "amplitude": ser.finite(a0),
            "amplitude_more": ser.finite(a1), "amplitude_mm": run.units.mm(a0),
            "amplitude_more_mm": run.units.mm(a1), "relative_change": ser.finite(change),
            "stable": bool(base.stable), "stable_more": bool(more.stable),
            "spectral_radius_more": ser.finite(float(np.abs(more.multipliers).max())),
            "converged": bool(change is not None and abs(change) <= MODAL_CHANGE_CAUTION
                              and base.stable == more.stable),
            "threshold": MODAL_CHANGE_CAUTION}


def section_mms(run: StudyRun) -> None:
    """The multiple-scales predictions of chapter 4 beside the numerics (the single-mode
    equation only: another model gets a note saying so)."""
    from cranksynth.rod import mms

    design = run.design
    d = {"available": False, "note": "", "special_points": [], "comparison": [], "curves": [],
         "suppressing_S": []}
    run.data["mms"] = d
    if design.variant not in mms.MMS_VARIANTS:
        d["note"] = (f"the multiple-scales analysis of chapter 4 is that of the single-mode equation (4.21) "
                     f"({' or '.join(mms.MMS_VARIANTS)}); this study's rod is the {design.variant} form "
                     f"with {design.modes} mode{'s' if design.modes > 1 else ''}")
        run.note(f"The multiple-scales comparison is not in this report: {d['note']}.")
        return
    d["available"] = True
    d["special_points"] = [{**ser.point_data(sp, run.units), "window": list(w)}
                           for sp, w in mms.predicted_windows(design)]
    d["comparison"] = ser.compare_points(run.data["response"]["special_points"], d["special_points"],
                                         run.units)
    curves = [{"label": c.label, "omega": c.omega, "amplitude": c.amplitude, "harmonic": float(c.harmonic),
               "stable": c.stable} for c in mms.frequency_response(design, omega=(run.lo, run.hi))]
    run.objects["mms_curves"] = curves
    d["curves"] = [{"label": c["label"], "omega": ser.floats(c["omega"]),
                    "amplitude": ser.floats(c["amplitude"]), "harmonic": c["harmonic"],
                    "stable": [bool(x) for x in c["stable"]]} for c in curves]
    for order in (2, 3):
        vals = mms.suppressing_mass_ratio(order, mu3=design.mu3, mu4=design.mu4, variant=design.variant)
        d["suppressing_S"].append({"order": order, "S": ser.floats(np.atleast_1d(vals))})


#: SCP iteration limit of a distributed rod's optimization (SCP from the study's design: one
#: iteration evaluates the objective and every constraint sample with their exact gradients).
DISTRIBUTED_SCP_ITERATIONS = 12


def _optimize(run: StudyRun):
    from cranksynth.analysis.design import SCPOptions, optimize

    # a design-problem report's method is the optimizer's default; a study's is its table's
    method = None if run.subject == "optimum" else (run.spec.get("optimization") or {}).get("method")
    if run.problem.base.distributed:
        # SCP from the study's design, bounded; no Lyapunov certificate by default (the
        # optimizer's default_certify: its SDP grows like n^6 in the rod's states)
        res = optimize(run.problem, method="scp", options=SCPOptions(max_iter=DISTRIBUTED_SCP_ITERATIONS))
    else:
        res = optimize(run.problem, method=method, certify=True)
    run.objects["optimization"] = res
    d = ser.optimization_data(res, run.units, operating_omega(run))
    if run.problem.base.distributed:
        from cranksynth.analysis.design.terms import FloquetMargin

        banded = any(isinstance(c, FloquetMargin) for c in run.problem.constraints)
        d["bounded"] = {"max_iter": DISTRIBUTED_SCP_ITERATIONS, "states": int(run.problem.base.model.n),
                        "at_limit": bool(res.iterations >= DISTRIBUTED_SCP_ITERATIONS),
                        "uncertified_band": bool(banded and res.certificate is None)}
    if run.scales is not None and run.scales.has_section:
        si = run.scales.physical(res.design)
        d["si"] = si_data({**si, "mu_b": si["mu_b"], "mu_s": si["mu_s"]})
        d["start_si"] = si_data(_si_rod(run, run.start))
    d["hardware"] = vd.hardware_flags(run.scales.physical(res.design) if run.scales is not None
                                      and run.scales.has_section else None, res.design)
    run.data["optimization"] = d
    if not res.success:
        # an infeasible or unconverged optimization is a failure of the study (exit 1),
        # as it is for `cranksynth optimize`; the report still shows what was reached
        msg = f"design optimization did not succeed: {res.message}"
        run.failures.append(msg)
        run.incomplete.append(" ".join(msg.split()))
        run.note(msg)
    return res


def section_optimization(run: StudyRun) -> None:
    """One design optimization with its stability certificate, and the response after it."""
    from cranksynth.core.continuation import frequency_response

    res = _optimize(run)
    after = None
    try:
        after = frequency_response(res.design, omega=(run.lo, run.hi))
    except ConvergenceError as exc:
        run.data["optimization"]["response_after_error"] = str(exc)
    run.objects["response_after"] = after
    if after is not None:
        run.data["optimization"]["response_after"] = ser.branch_data(after, run.units)


def section_optimum(run: StudyRun) -> None:
    """A design problem's report: optimize first; the rest of the study analyses the optimum."""
    res = _optimize(run)
    run.design = res.design
    run.objects["design"] = res.design


def section_comparison(run: StudyRun) -> None:
    """The start design beside the optimum over the same speed band: response, special
    points, the response and stresses at the operating speed."""
    from cranksynth.core.collocation import periodic_orbit
    from cranksynth.core.continuation import frequency_response

    w = operating_omega(run)
    sides = {}
    for name, design in (("start", run.start), ("optimum", run.design)):
        br = (run.objects.get("branch") if name == "optimum"
              else frequency_response(design, omega=(run.lo, run.hi)))
        if name == "start":
            run.objects["response_start"] = br
        orb = run.objects.get("operating_orbit") if name == "optimum" else periodic_orbit(design, w)
        side = {"design": {k: ser.finite(getattr(design, k)) for k in design.fields},
                "si": si_data(_si_rod(run, design)), "peak_amplitude": ser.finite(np.max(br.amplitude)),
                "peak_amplitude_mm": run.units.mm(np.max(br.amplitude)),
                "max_spectral_radius": ser.finite(np.abs(br.multipliers).max()),
                "complete": bool(br.complete),
                "special_points": [ser.point_data(sp, run.units) for sp in br.special_points],
                "unstable_intervals": vd.unstable_bands(br, run.units),
                "operating": ser.orbit_data(orb, run.units, 3)}
        if run.scales is not None and run.scales.has_section:
            from cranksynth.rod.stress import peak_stress

            side["operating"]["stress"] = ser.stress_data(peak_stress(orb, run.scales, validity=run.validity))
        sides[name] = side
    run.data["comparison"] = {"omega_range": [run.lo, run.hi], "rpm_range": [run.units.rpm(run.lo),
                              run.units.rpm(run.hi)], **sides}


def section_verdict(run: StudyRun) -> None:
    """Speeds to avoid, the operating speed's margins to them, and the verdict."""
    data = run.data
    threshold = float((run.spec.get("verdict") or {}).get("superharmonic_threshold",
                                                             vd.SUPERHARMONIC_THRESHOLD))
    resp = data.get("response") or {}
    peaks = vd.superharmonic_rows(data.get("harmonics"), threshold)
    rows = vd.speeds_to_avoid(resp.get("unstable_intervals", []), resp.get("fold_regions", []), peaks,
                              data.get("instability"), run.units)
    data["speeds_to_avoid"] = {"rows": rows, "superharmonic_peaks": peaks, "threshold": threshold}
    data["fold_regions"] = resp.get("fold_regions", [])
    op = data.get("operating") or {}
    data["margins"] = vd.margins(op["omega"], rows, run.units) if "omega" in op else []
    data["verdict"] = vd.verdict(data, threshold)


#: The sections of a study in order: (name, progress text, progress weight, function,
#: required).  A design problem's report (:func:`run_study` with ``problem``) runs
#: ``optimum`` first and ``comparison`` after the others instead of ``optimization``
#: (:func:`sections_for`).
SECTIONS: list[tuple[str, str, float, Callable[[StudyRun], None], bool]] = [
    ("design", "design", 0.0, section_design, True),
    ("response", "frequency response", 3.0, section_response, True),
    ("pd_branches", "period-2 branches", 6.0, section_pd_branches, False),
    ("operating", "operating speed", 0.5, section_operating, False),
    ("instability", "instability interval", 0.5, section_instability, False),
    ("tongue", "instability tongue (Omega, xi)", 2.0, section_tongue, False),
    ("superharmonic", "superharmonics vs S", 1.0, section_superharmonic, False),
    ("harmonics", "harmonics along the branch", 1.0, section_harmonics, False),
    ("modal", "natural frequencies and modal convergence", 1.5, section_modal, False),
    ("distributed", "distributed rod vs the simple model", 0.5, section_distributed, False),
    ("dissertation", "the dissertation's equation vs the rod", 0.5, section_dissertation, False),
    ("mms", "multiple scales vs numerics", 1.0, section_mms, False),
    ("optimization", "design optimization + certificate", 8.0, section_optimization, False),
    ("verdict", "verdict and speeds to avoid", 0.1, section_verdict, False),
]

OPTIMUM = ("optimization", "design optimization + certificate", 8.0, section_optimum, True)
COMPARISON = ("comparison", "start and optimum side by side", 3.0, section_comparison, False)


def _wanted(name: str, run: StudyRun) -> bool:
    if name == "optimization":
        return run.problem is not None
    if name == "pd_branches":
        return bool(run.spec["response"].get("pd_branches", True))
    return True


def start_kernels(run: StudyRun, names) -> None:
    """Start compiling the kernels the sections ``names`` will use, before the first runs.

    On a first run (an empty kernel cache) the compilers then work in the
    background, in parallel, while the first sections compute, instead of each
    kernel waiting for the section that first needs it: the study's model (its
    orbits, the Newton-chord corrector's right-hand side, the axial force's rates),
    the Galerkin rods of the modal check (its own modes and one more), and the
    parameter derivatives of the study's model when it optimizes or follows a
    tongue.  Only the start: every kernel is still built (or waited for) by the
    code that uses it.
    """
    from cranksynth.core.collocation import start_kernels as start_orbits
    from cranksynth.core.collocation import start_value_kernel
    from cranksynth.core.sensitivity import start_kernels as start_derivatives
    from cranksynth.rod.reduced_model import start_second_kernel
    from cranksynth.rod.stress import start_kernels as start_stress

    design = run.design
    # parameter derivatives (the interval second derivatives) are the optimization's
    (start_derivatives if "optimization" in names else start_orbits)(design.model)
    start_value_kernel(design.model)
    start_stress(design.model)
    if "dissertation" in names and design.variant != dissertation.PRINTED:
        printed = dissertation.printed_form(design).model
        start_orbits(printed)
        start_stress(printed)
    n = int(design.modes)
    if "modal" in names and not design.distributed:
        # the modal check takes orbits and frequencies of these, no parameter derivatives
        for m in range(n, min(n + 1, max_modes(design)) + 1):
            start_orbits(with_modes(design, m).model)
            start_value_kernel(with_modes(design, m).model)
    if "tongue" in names or "optimization" in names:
        # the exact rod's own second-derivative kernel (the generic ones start above)
        start_second_kernel(design.model)


def sections_for(run: StudyRun) -> list:
    """The sections this study runs, in order."""
    todo = [s for s in SECTIONS if _wanted(s[0], run)]
    if run.subject != "optimum":
        return todo
    todo = [s for s in todo if s[0] != "optimization"]
    todo.insert(0, OPTIMUM)
    todo.insert(len(todo) - 1, COMPARISON)
    return todo


#: Sections without which a study is incomplete (StudyResult.incomplete): the verdict at the
#: operating speed needs the first two; an optimization runs only when the study asks for one.
INCOMPLETE_WITHOUT = ("operating", "verdict", "optimization")


def _run_section(run: StudyRun, name: str, text: str, fn, required: bool, timings: dict) -> None:
    run.bar.start(name, text)
    t0 = time.perf_counter()
    far = not_studied(run, name)
    if far:
        run.data[name] = ({"parameter": run.spec["tongue"].get("parameter", "xi"), "available": False,
                           "note": f"No instability tongue: {far}."} if name == "tongue"
                          else {"not_studied": far})
        timings[name] = 0.0
        run.bar.finish()
        return
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                fn(run)
            finally:
                _record_warnings(run, name, caught)
    except (ConvergenceError, np.linalg.LinAlgError) as exc:
        if required:
            raise
        msg = f"{text} failed: {exc}"
        run.failures.append(msg)
        if not isinstance(run.data.get(name), dict):
            run.data[name] = {}
        run.data[name]["error"] = str(exc)
        run.data[name]["reason"] = reason = failure_reason(exc, run)
        run.note(f"Not computed: {text}: {reason}.")
        if name in INCOMPLETE_WITHOUT:
            run.incomplete.append(f"{text}: {reason}")
    finally:
        timings[name] = time.perf_counter() - t0
        run.bar.finish()


def _record_warnings(run: StudyRun, name: str, caught: list) -> None:
    """Warnings of a section, once each, into ``data[name]["warnings"]``."""
    seen, out = set(), []
    for w in caught:
        key = (w.category.__name__, str(w.message))
        if key not in seen:
            seen.add(key)
            out.append({"category": key[0], "message": key[1]})
    if out:
        if not isinstance(run.data.get(name), dict):
            run.data[name] = {}
        run.data[name].setdefault("warnings", []).extend(out)


def study_model(spec: dict, design: Design, scales: RodUnits | None) -> tuple[Design, dict]:
    """The design a study analyses and the record of its model (``summary``: what the page says).

    The exact rod without a mode count in the study keeps the Design's default N
    (:data:`~cranksynth.rod.params.DEFAULT_MODES`, converged over Omega 0.3..3 at Table 6.1's case 5,
    docs/exact.md section 3) unless N + 1 and N + 2 modes change the response at the operating
    speed (the middle of the range if none is given): then :func:`cranksynth.rod.modal.mode_count`
    raises it (three orbits, cheap).  Choosing N over the whole response range costs five
    frequency responses and their comparisons, as much as the budget of the whole report
    (docs/exact.md section 8), so the page states where N was checked and that
    `cranksynth response` checks a range.
    """
    if design.variant != "exact" or spec.get("modes") is not None or "modes" in (spec.get("design") or {}):
        return design, {"model": design.variant, "modes": design.modes, "summary": design.model_name}
    from cranksynth.rod.modal import mode_count

    w = given_operating(spec, scales)
    lo, hi = (float(v) for v in spec["response"]["omega"]) if spec["response"]["omega"] is not None \
        else (None, None)
    if w is None:
        w = 0.5 * (lo + hi) if lo is not None else 1.0
    mc = mode_count(design, w, start=DEFAULT_MODES)
    record = mc.as_dict()
    record["summary"] = (mc.summary() + ", at the operating speed only: `cranksynth response` checks N "
                         "over a range")
    return mc.design, record


def run_study(spec: dict | None = None, quick: bool = False, progress: bool = True,
              problem=None, source: str = "default study", analyse: str | None = None) -> StudyResult:
    """Compute a study.

    Parameters
    ----------
    spec : dict, optional
        Changes to :data:`~cranksynth.study.DEFAULT_STUDY` (see
        :func:`~cranksynth.study.study_spec`).
    quick : bool
        Reduced grids (:data:`~cranksynth.study.QUICK_OVERRIDES`), for tests;
        the structure and the list of figures are the same.
    progress : bool
        Show a progress bar (rich, on stderr).
    problem : DesignProblem, optional
        Optimize this problem instead of ``spec["optimization"]`` (used for
        ``cranksynth report problem.toml``).
    source : str
        Where the study came from (for the provenance section).
    analyse : {"design", "optimum"}, optional
        What the sections analyse: the study's design (the default for a
        study), or the optimum of the design problem, with the start beside
        it (the default when ``problem`` is given: a design-problem report).

    Returns
    -------
    StudyResult

    Raises
    ------
    ParameterError
        The study is malformed.
    ConvergenceError
        The frequency response itself failed (the other sections record
        their failures in ``data`` and ``failures`` instead of raising, so a
        report can still be written).
    """
    t_start = time.perf_counter()
    started = time.strftime("%Y-%m-%d %H:%M:%S %z")
    spec = study_spec(spec, quick=quick)
    design, scales = design_of(spec)
    design, model = study_model(spec, design, scales)
    # the problem is built (and checked) before any computation
    if analyse is None:
        analyse = "optimum" if problem is not None else "design"
    if analyse not in ("design", "optimum"):
        raise ParameterError("analyse", analyse, "'design' or 'optimum'")
    if problem is None:
        problem = study_problem(spec, design)
    else:
        from cranksynth.analysis.design import DesignProblem

        if not isinstance(problem, DesignProblem):
            raise ParameterError("problem", problem, "a DesignProblem or None")
    centre = None
    if spec["response"]["omega"] is None:
        centre = centred_spec(spec, design, scales, quick)
    lo, hi = (float(w) for w in spec["response"]["omega"])
    data: dict = {"schema": "cranksynth.report/1", "kind": "study", "title": spec.get("name", ""),
                  "description": spec.get("description", ""), "notes": list(spec.get("notes", [])),
                  "model": model}
    run = StudyRun(spec=spec, design=design, scales=scales, units=units_of(scales), lo=lo, hi=hi,
                   near=float(spec["instability"]["near"]), problem=problem, data=data,
                   objects={"design": design, "scales": scales}, start=design,
                   subject=analyse if problem is not None else "design", centre=centre)
    data["range"] = range_data(run)
    data["subject"] = run.subject
    todo = sections_for(run)
    if design.distributed:
        run.note("This study's rod is the distributed rod of chapter 2; the section 'Distributed rod vs the "
                 "single-mode model' says whether the simple model is enough here.")
    timings: dict = {}
    start_kernels(run, [n for n, _, _, _, _ in todo])
    with _Steps([(n, w) for n, _, w, _, _ in todo], progress) as bar:
        run.bar = bar
        for name, text, _, fn, required in todo:
            _run_section(run, name, text, fn, required, timings)
    if "optimization" not in data:
        data["optimization"] = None
    timings["total"] = time.perf_counter() - t_start
    from cranksynth.core.collocation import CollocationOptions
    from cranksynth.core.continuation import ContinuationOptions

    data["provenance"] = provenance(
        source=source, options={"collocation": CollocationOptions(), "continuation": ContinuationOptions()},
        started=started, quick=bool(quick), timings={k: ser.finite(v) for k, v in timings.items()}, spec=spec)
    data["failures"] = list(run.failures)
    return StudyResult(data=data, objects=run.objects, failures=run.failures, incomplete=run.incomplete)
