"""What the sections of a study share: the :class:`StudyRun` they work on, its progress bar,
and the helpers several sections use (the operating speed, the SI rod, the centred study's
ranges, the distributed rod's PD window)."""

from __future__ import annotations

from dataclasses import dataclass, field

from cranksynth.core.model import contract
from cranksynth.rod.params import DISTRIBUTED, Design, distributed_section
from cranksynth.rod.stress import VALIDITY
from cranksynth.rod.units import NoUnits, RodUnits
from cranksynth.study import serialize as ser
from cranksynth.study.ranges import StudyRange


class Steps:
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
    bar: Steps | None = None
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


def validity_onset_text(run: StudyRun) -> str:
    """ "14539 rpm" (or "Omega 0.2906"): where the response first exceeds the validity bound
    ("" where it never does or no response was computed)."""
    onset = (run.data.get("response") or {}).get("validity_from")
    if not onset:
        return ""
    return f"{onset['rpm']:.0f} rpm" if onset.get("rpm") is not None else f"Omega {onset['omega']:.4g}"


def si_rod(run: StudyRun, design: Design) -> dict | None:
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


def stress_available(run: StudyRun) -> bool:
    """Whether stresses can be given: an SI rod with its section, and a model with a
    spatial shape (:func:`cranksynth.peak_stress` needs ``model.shape_weights``)."""
    return bool(run.scales is not None and run.scales.has_section
                and contract(run.design.model).has_shape)


#: The distributed rod's period-2 branches are followed over its located PDs widened by this
#: fraction of their spread (PD2 - PD1) on each side (of its Omega for a single PD).  At the
#: window's lower end the branch from PD2 of the default rod as distributed reaches max |v| =
#: 0.15, 7.5 times the 2 % validity bound (docs/distributed.md 8.4).
DISTRIBUTED_PD_WINDOW = 0.1


def progress_corrector(solve, run: StudyRun, total: int, done: int = 0):
    """``solve(value, guess)`` (a natural-parameter run's corrector) that also moves the
    section's progress bar: after the i-th solve it stands at (done + i) / total."""
    count = [done]

    def corrector(value: float, guess):
        orb = solve(value, guess)
        count[0] += 1
        run.bar.fraction(count[0] / total)
        return orb

    return corrector


def widened(a: float, b: float) -> tuple[float, float]:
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
