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
spec, the design, the units and the ``data`` / ``objects`` being filled), one
module per section in :mod:`cranksynth.study.sections` (what they share in its
``common``), listed here in :data:`SECTIONS` in order; a section that fails numerically is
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

import re
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cranksynth._util.provenance import provenance
from cranksynth.errors import ConvergenceError, ParameterError
from cranksynth.rod.modal import max_modes, with_modes
from cranksynth.rod.params import DEFAULT_MODES, Design
from cranksynth.rod.units import RodUnits, units_of
from cranksynth.study import dissertation
from cranksynth.study import serialize as ser
from cranksynth.study.ranges import RESONANCES, StudyRange, harmonics_range, study_range
from cranksynth.study.sections.common import (
    CENTRED_RESPONSE_STEPS,
    DISTRIBUTED_PD_WINDOW,
    FAR_SECTIONS,
    Steps,
    StudyRun,
    far_above,
    given_operating,
    operating_omega,
    response_options,
    si_data,
    stress_available,
    validity_onset_text,
)
from cranksynth.study.sections.comparison import section_comparison
from cranksynth.study.sections.design import section_design
from cranksynth.study.sections.dissertation import section_dissertation
from cranksynth.study.sections.distributed import section_distributed
from cranksynth.study.sections.harmonics import DISTRIBUTED_HARMONIC_POINTS, crank_orders, section_harmonics
from cranksynth.study.sections.instability import section_instability
from cranksynth.study.sections.mms import section_mms
from cranksynth.study.sections.modal import MODAL_CHANGE_CAUTION, section_modal
from cranksynth.study.sections.operating import gas_load_data, no_operating_note, section_operating
from cranksynth.study.sections.optimization import (
    DISTRIBUTED_SCP_ITERATIONS,
    section_optimization,
    section_optimum,
)
from cranksynth.study.sections.pd_branches import (
    DISTRIBUTED_PD_STEPS,
    distributed_pd_window,
    section_pd_branches,
)
from cranksynth.study.sections.response import section_response, validity_onset
from cranksynth.study.sections.superharmonic import DISTRIBUTED_SUPERHARMONIC_POINTS, section_superharmonic
from cranksynth.study.sections.tongue import (
    DISTRIBUTED_TONGUE_FACTOR,
    DISTRIBUTED_TONGUE_STEPS,
    distributed_tongue_bounds,
    section_tongue,
)
from cranksynth.study.sections.verdict import section_verdict
from cranksynth.study.spec import (
    DEFAULT_STUDY,
    QUICK_OVERRIDES,
    design_of,
    merge,
    study_problem,
    study_spec,
)

#: The progress bar's name in this module (``sections.common.Steps``).
_Steps = Steps

#: The orchestration's names, and those of the sections' modules it gives as well (the tests and
#: the benches read them here).
__all__ = [
    "CENTRED_RESPONSE_STEPS", "COMPARISON", "DISTRIBUTED_HARMONIC_POINTS", "DISTRIBUTED_PD_STEPS",
    "DISTRIBUTED_PD_WINDOW", "DISTRIBUTED_SCP_ITERATIONS", "DISTRIBUTED_SUPERHARMONIC_POINTS",
    "DISTRIBUTED_TONGUE_FACTOR", "DISTRIBUTED_TONGUE_STEPS", "FAR_SECTIONS", "INCOMPLETE_WITHOUT",
    "MODAL_CHANGE_CAUTION", "OPTIMUM", "SECTIONS", "StudyResult", "StudyRun", "centred_spec",
    "crank_orders", "distributed_pd_window", "distributed_tongue_bounds", "far_above", "failure_reason",
    "gas_load_data", "given_operating", "no_operating_note", "not_studied", "operating_omega",
    "range_data", "response_options", "run_study", "section_comparison", "section_design",
    "section_dissertation", "section_distributed", "section_harmonics", "section_instability",
    "section_mms", "section_modal", "section_operating", "section_optimization", "section_optimum",
    "section_pd_branches", "section_response", "section_superharmonic", "section_tongue",
    "section_verdict", "sections_for", "si_data", "start_kernels", "stress_available",
    "study_model", "validity_onset", "validity_onset_text",
]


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


#: Sections a study runs in a second process beside the others (:func:`run_study` with
#: ``jobs=2``): each reads only the study's inputs and what the sections of
#: :data:`CONCURRENT_AFTER` give (the response branch, the instability interval, the
#: response's validity onset for a failure's reason), and no other section but those of
#: :data:`JOINED` reads what they give.  Together they cost about as much as the others.
CONCURRENT = ("pd_branches", "tongue", "optimization")

#: The sections the second process starts after (it is forked once they have run).
CONCURRENT_AFTER = ("design", "response", "instability")

#: Sections that read every other section's results: they run once both processes are done.
JOINED = ("verdict",)


@dataclass(frozen=True)
class SectionDelta:
    """What one section added to a :class:`StudyRun`, to be applied to another run's state.

    Attributes
    ----------
    data, objects : tuple of (str, object)
        The top-level entries of ``run.data`` / ``run.objects`` the section added or replaced,
        in the order it set them.
    notes, failures, incomplete : tuple of str
        What it appended to ``data["notes"]``, ``run.failures`` and ``run.incomplete``.
    """

    data: tuple
    objects: tuple
    notes: tuple
    failures: tuple
    incomplete: tuple


def _delta_of(run: StudyRun, section: tuple, timings: dict) -> SectionDelta:
    """Run ``section`` (as :func:`_run_section`) and return what it changed."""
    name, text, _, fn, required = section
    data, objects = dict(run.data), dict(run.objects)
    notes, failures, incomplete = len(run.data["notes"]), len(run.failures), len(run.incomplete)
    _run_section(run, name, text, fn, required, timings)
    return SectionDelta(
        data=tuple((k, v) for k, v in run.data.items() if k not in data or data[k] is not v),
        objects=tuple((k, v) for k, v in run.objects.items() if k not in objects or objects[k] is not v),
        notes=tuple(run.data["notes"][notes:]), failures=tuple(run.failures[failures:]),
        incomplete=tuple(run.incomplete[incomplete:]))


def _second_process(run: StudyRun, sections: list) -> tuple[list, dict]:
    """The second process of :func:`_run_two`: its sections' (name, delta) pairs and timings."""
    run.bar = Steps([], False)          # the parent's bar draws; this one only counts
    timings: dict = {}
    return [(s[0], _delta_of(run, s, timings)) for s in sections], timings


def _apply(run: StudyRun, base: tuple, todo: list, deltas: dict) -> None:
    """Set ``run``'s state to ``base`` with the ``deltas`` of ``todo``'s sections applied in order."""
    data, notes, objects, failures, incomplete = base
    data["notes"] = notes
    for name, _, _, _, _ in todo:
        d = deltas.get(name)
        if d is not None:
            data.update(d.data)
            objects.update(d.objects)
            notes.extend(d.notes)
            failures.extend(d.failures)
            incomplete.extend(d.incomplete)
    run.data, run.objects = data, objects
    run.failures[:], run.incomplete[:] = failures, incomplete


def _run_two(run: StudyRun, todo: list, timings: dict) -> None:
    """Run ``todo`` on two processes: the sections of :data:`CONCURRENT` in a forked one once
    those of :data:`CONCURRENT_AFTER` have run, the others here, then :data:`JOINED`.

    Every section from the first concurrent one on is recorded as a :class:`SectionDelta`
    and the deltas are applied in ``todo``'s order to the state before it, so that ``data``
    (its keys' order too), the notes, failures and objects are those of the sections run one
    after the other.  While a kernel is still compiling (a first run) the fork would not
    inherit its build: the concurrent sections then run here after the others.
    """
    from cranksynth._util import forked
    from cranksynth.core._compile import idle

    names = [s[0] for s in todo]
    first = min(names.index(n) for n in CONCURRENT if n in names)
    for s in todo[:first]:
        _run_section(run, s[0], s[1], s[3], s[4], timings)
    base = (dict(run.data), list(run.data["notes"]), dict(run.objects), list(run.failures),
            list(run.incomplete))
    rest = todo[first:]
    moved = [s for s in rest if s[0] in CONCURRENT]
    deltas: dict[str, SectionDelta] = {}
    waiting = [n for n in CONCURRENT_AFTER if n in names[first:]]
    proc = None
    for s in [None] + [s for s in rest if s[0] not in CONCURRENT and s[0] not in JOINED]:
        if s is not None:
            deltas[s[0]] = _delta_of(run, s, timings)
        if proc is None and all(n in deltas for n in waiting) and idle():
            proc = forked.start(_second_process, run, moved)
    if proc is None:                    # never forked: they run here
        deltas.update((s[0], _delta_of(run, s, timings)) for s in moved)
    else:
        out, seconds = proc.result()
        for name, delta in out:
            deltas[name] = delta
            run.bar.start(name, next(s[1] for s in moved if s[0] == name))
            run.bar.finish()
        timings.update(seconds)
    _apply(run, base, rest, deltas)
    for s in rest:
        if s[0] in JOINED:
            _run_section(run, s[0], s[1], s[3], s[4], timings)


def study_jobs(jobs: int | None) -> int:
    """The processes a study runs its sections on: ``jobs`` (1 or 2), or by default 2 where
    this process may use two CPUs or more and processes can be forked
    (:func:`cranksynth._util.forked.available`), else 1."""
    from cranksynth._util import forked

    if jobs is None:
        return 2 if forked.available() else 1
    if isinstance(jobs, bool) or jobs not in (1, 2):
        raise ParameterError("jobs", jobs, "1, 2 or None (2 where two CPUs are available)")
    if jobs == 2 and not forked.can_fork():
        raise ParameterError("jobs", jobs, "1 on a platform without fork")
    return int(jobs)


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
              problem=None, source: str = "default study", analyse: str | None = None,
              jobs: int | None = None) -> StudyResult:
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
    jobs : {1, 2}, optional
        Processes the sections run on: 2 runs those of :data:`CONCURRENT` in a forked
        process beside the others (a study of the design only; the numbers, their order
        and the notes are those of one process); 1 runs them one after the other.  By
        default 2 where two CPUs are available (:func:`study_jobs`).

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
    jobs = study_jobs(jobs)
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
    with Steps([(n, w) for n, _, w, _, _ in todo], progress) as bar:
        run.bar = bar
        if jobs == 2 and run.subject == "design" and any(n in CONCURRENT for n, _, _, _, _ in todo):
            _run_two(run, todo, timings)
            data = run.data
        else:
            for name, text, _, fn, required in todo:
                _run_section(run, name, text, fn, required, timings)
    # in the sections' order whichever process ran them
    timings = {n: timings[n] for n, _, _, _, _ in todo if n in timings}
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
