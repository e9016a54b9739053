"""The typed data of a report page: one frozen dataclass per section of data.json.

:func:`from_data` reads the dict of ``data.json`` (as :func:`cranksynth.study.run_study`
writes it, or an optimization result's report) into a :class:`ReportData`, whose
attributes are the sections (``data.operating.rpm``, ``data.verdict.stress.bending_mpa``).
The section renderers (:mod:`cranksynth.report.sections`) read these attributes, so a
misspelt field is an ``AttributeError`` instead of a dash on the page.

A value the page shows is a leaf: :class:`Num` (a number), :class:`Text` (a string),
:class:`Flag` (a boolean) or :class:`Raw` (any JSON value, the provenance's options).
A leaf holds the value and its dotted key in data.json (``"operating.stress.bending_mpa"``,
``"response.special_points.0.omega"``), which the page's ``<span data-key>`` names.

Which fields may be absent: every field of every schema.  A study omits what it does
not compute (no SI rod: no ``rpm``; no slider force: no ``buckling_ratio``; a failed
section keeps only what it wrote before it failed and its ``reason``), and data.json
files of earlier versions lack the newer fields.  An absent field (or list, or
sub-object) is None; a field present with the JSON value null is a leaf whose value is
None (the page shows it as a dash).  A top-level section is always an instance: its
``given`` says whether data.json has it (a dict).  Keys the page does not show are
not read.

A value of the wrong JSON type (a string where a number belongs, a number where a
sub-object or a list belongs) is a :class:`~cranksynth.errors.ParameterError` naming
the field by its dotted key, e.g. ``operating.rpm='fast' is invalid: allowed a number
or null (a str in a report's data.json)``.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass, field
from functools import cache
from typing import Any, Union

from cranksynth.errors import ParameterError

__all__ = [
    "Advice", "Assumed", "AvoidRow", "Bearing", "Bound", "BranchPoints", "Certificate", "Checked",
    "ComparedModel", "Comparison", "ComparisonOperating", "ComparisonSide", "Constraint", "Convergence",
    "ConvergenceRow", "Crossing", "Design", "Difference", "Dimensionless", "Dissertation",
    "DissertationInstability", "DissertationOperating", "DissertationPeak", "DissertationPoint",
    "DissertationResponse", "DissertationRod", "DissertationSide", "Distributed", "DistributedModel",
    "DistributedOperating", "DistributedPoint", "EndCheck", "FigureFile", "Flag", "Frequency",
    "HardwareFlag", "Harmonic", "Harmonics", "Instability", "Interval", "IntervalEnd", "Jump",
    "LocalMinimum", "Margin", "Mms", "MmsRow", "Modal", "ModelSummary", "Multipliers", "NearOperating",
    "Nearest", "Num", "Operating", "OperatingCheck", "Optimization", "OptimizationBounded", "OptimumSI",
    "PdBounded", "PdBranch", "PdBranches", "Peak", "Point", "Printed", "Provenance", "Range", "Raw",
    "ReportData", "Resonance", "Response", "SI", "Scales", "Section", "SectionWarning", "SpecialPoint",
    "SpeedsToAvoid", "Stress", "Superharmonic", "SuperharmonicBounded", "SuperharmonicCurve",
    "SuperharmonicPeak", "Text", "Thresholds", "Tip", "Tongue", "TongueBounded", "UnstableInterval",
    "Variable", "Verdict", "from_data",
]


# ---------------------------------------------------------------------------
# the leaves: a value of data.json and its dotted key
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Num:
    """A number of data.json (int or float; None: the JSON null, shown as a dash)."""

    value: int | float | None
    key: str


@dataclass(frozen=True)
class Text:
    """A string of data.json (None: the JSON null)."""

    value: str | None
    key: str


@dataclass(frozen=True)
class Flag:
    """A boolean of data.json (None: the JSON null)."""

    value: bool | None
    key: str


@dataclass(frozen=True)
class Raw:
    """Any JSON value (the provenance's options: booleans, numbers, strings, lists)."""

    value: Any
    key: str


def _json(key: str) -> dict:
    """The field's metadata when its JSON key is not its name (``from``, a Python keyword)."""
    return {"json": key}


def _leaf_error(key: str, what: str, value) -> ParameterError:
    kind = type(value).__name__
    return ParameterError(key, value, what, why=f"{'an' if kind[0] in 'aeiou' else 'a'} {kind} in a report's "
                          "data.json")


def _num(value, key: str) -> Num:
    if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise _leaf_error(key, "a number or null", value)
    return Num(value, key)


def _text(value, key: str) -> Text:
    if value is not None and not isinstance(value, str):
        raise _leaf_error(key, "a string or null", value)
    return Text(value, key)


def _flag(value, key: str) -> Flag:
    if value is not None and not isinstance(value, bool):
        raise _leaf_error(key, "true, false or null", value)
    return Flag(value, key)


_LEAVES = {Num: _num, Text: _text, Flag: _flag, Raw: Raw}


# ---------------------------------------------------------------------------
# the reader: one function for every schema, driven by the dataclasses' type hints
# ---------------------------------------------------------------------------

@cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _optional(tp):
    """``X | None`` -> X (every field of a schema is optional)."""
    if typing.get_origin(tp) in (Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


def _read(tp, value, key: str):
    tp = _optional(tp)
    if tp in _LEAVES:
        return _LEAVES[tp](value, key)
    if value is None:
        return None
    origin = typing.get_origin(tp)
    if origin is tuple:
        if not isinstance(value, list):
            raise _leaf_error(key, "a list", value)
        item = typing.get_args(tp)[0]
        return tuple(_read(item, v, f"{key}.{i}") for i, v in enumerate(value))
    if origin is dict:
        if not isinstance(value, dict):
            raise _leaf_error(key, "an object", value)
        item = typing.get_args(tp)[1]
        return {str(k): _read(item, v, f"{key}.{k}") for k, v in value.items()}
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise _leaf_error(key, "an object", value)
        return _object(tp, value, key)
    raise TypeError(f"{tp!r}: not a type of a report schema")


def _object(cls: type, value: dict, key: str):
    hints = _hints(cls)
    kw = {}
    for f in dataclasses.fields(cls):
        if f.name == "given":
            continue
        name = f.metadata.get("json", f.name)
        if name in value:
            kw[f.name] = _read(hints[f.name], value[name], f"{key}.{name}" if key else name)
    return cls(**kw)


def _section(cls: type, data: dict, name: str):
    """A top-level section: an instance whether or not data.json has it (``given``)."""
    value = data.get(name)
    if value is None:
        return cls()
    if not isinstance(value, dict):
        raise _leaf_error(name, "an object", value)
    return dataclasses.replace(_object(cls, value, name), given=True)


# ---------------------------------------------------------------------------
# pieces several sections share
# ---------------------------------------------------------------------------

#: Floquet multipliers: (re, im) pairs.
Multipliers = tuple[tuple[Num, ...], ...]


@dataclass(frozen=True)
class SectionWarning:
    """A warning raised while a section was computed (``data[section]["warnings"]``)."""

    category: Text | None = None
    message: Text | None = None


@dataclass(frozen=True)
class Section:
    """What every top-level section may hold besides its numbers.

    Attributes
    ----------
    given : bool
        data.json has the section (an object, not null).
    not_studied : Text, optional
        Why the range rule left the section out.
    reason : Text, optional
        Why the section could not be computed (one line; data.json's ``error`` has the
        full message).
    warnings : tuple of SectionWarning, optional
    """

    given: bool = False
    not_studied: Text | None = None
    reason: Text | None = None
    warnings: tuple[SectionWarning, ...] | None = None


@dataclass(frozen=True)
class HardwareFlag:
    """A value outside plausible hardware (``level`` "warning" or a note)."""

    level: Text | None = None
    item: Text | None = None
    text: Text | None = None


@dataclass(frozen=True)
class SpecialPoint:
    """A located special point (LP, PD, NS) of a branch; SI columns where the rod has them."""

    label: Text | None = None
    kind: Text | None = None
    omega: Num | None = None
    rpm: Num | None = None
    amplitude: Num | None = None
    amplitude_mm: Num | None = None
    beyond_validity: Flag | None = None
    bending_mpa: Num | None = None
    multipliers: Multipliers | None = None
    precision: Num | None = None


@dataclass(frozen=True)
class Point:
    """A speed (Omega, rpm) with a label, a relation ("<", ">": a bound) and an amplitude."""

    label: Text | None = None
    omega: Num | None = None
    rpm: Num | None = None
    relation: Text | None = None
    amplitude: Num | None = None


@dataclass(frozen=True)
class Stress:
    """Stresses at a speed [MPa, N, deg]; the slider force's fields only with a slider force."""

    bending_mpa: Num | None = None
    axial_tension_mpa: Num | None = None
    axial_compression_mpa: Num | None = None
    combined_mpa: Num | None = None
    safety_factor: Num | None = None
    allowable_mpa: Num | None = None
    compression_force: Num | None = None
    euler_load: Num | None = None
    euler_ratio: Num | None = None
    valid: Flag | None = None
    validity: Num | None = None
    axial: Flag | None = None
    gas_force_max: Num | None = None
    gas_force_crank_deg: Num | None = None
    bending_crank_deg: Num | None = None
    combined_crank_deg: Num | None = None
    compression_crank_deg: Num | None = None
    buckling_load: Num | None = None
    buckling_ratio: Num | None = None


@dataclass(frozen=True)
class Dimensionless:
    """The dimensionless design (section 2.4); eta, alpha2, alpha3 for the distributed rod."""

    S: Num | None = None
    xi: Num | None = None
    mu2: Num | None = None
    mu3: Num | None = None
    mu4: Num | None = None
    eta: Num | None = None
    alpha2: Num | None = None
    alpha3: Num | None = None


@dataclass(frozen=True)
class Interval:
    """A principal parametric instability interval: its ends, width and status."""

    status: Text | None = None
    pd1: Point | None = None
    pd2: Point | None = None
    bounds: tuple[Bound, ...] | None = None
    omega_range: tuple[Num, ...] | None = None
    width: Num | None = None
    width_rpm: Num | None = None


@dataclass(frozen=True)
class Bound:
    """An end of an interval beyond the search range: "PD1" or "PD2", "<" or ">" the speed."""

    end: Text | None = None
    relation: Text | None = None
    omega: Num | None = None
    rpm: Num | None = None


# ---------------------------------------------------------------------------
# the sections
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Scales:
    """The SI scales of an SI rod: the first flexural frequency, the Euler load, the validity bound."""

    omega_1t: Num | None = None
    f_1t_hz: Num | None = None
    rpm_at_omega_1: Num | None = None
    euler_load: Num | None = None
    validity_mm: Num | None = None


@dataclass(frozen=True)
class SI:
    """An SI rod (m, Pa, kg, s), as the design section shows it."""

    L: Num | None = None
    r: Num | None = None
    E: Num | None = None
    I: Num | None = None
    A: Num | None = None
    rho: Num | None = None
    m_slider: Num | None = None
    mu_c: Num | None = None
    mu_b: Num | None = None
    mu_s: Num | None = None
    rhoAL: Num | None = None
    c: Num | None = None
    G: Num | None = None
    nu: Num | None = None
    shear_coefficient: Num | None = None
    J: Num | None = None
    allowable_mpa: Num | None = None


@dataclass(frozen=True)
class Design(Section):
    """``design``: the rod's parameters; ``scales`` and ``si`` only for an SI rod."""

    dimensionless: Dimensionless | None = None
    variant: Text | None = None
    scales: Scales | None = None
    si: SI | None = None
    hardware: tuple[HardwareFlag, ...] | None = None
    validity: Num | None = None


@dataclass(frozen=True)
class ModelSummary(Section):
    """``model``: the equations every section solves, in words."""

    summary: Text | None = None


@dataclass(frozen=True)
class Harmonic:
    """A harmonic of the operating orbit: its crank order and amplitude 2|c|."""

    crank_order: Num | None = None
    amplitude: Num | None = None
    amplitude_mm: Num | None = None


@dataclass(frozen=True)
class Operating(Section):
    """``operating``: the periodic response at the operating speed."""

    omega: Num | None = None
    rpm: Num | None = None
    k: Num | None = None
    amplitude: Num | None = None
    amplitude_mm: Num | None = None
    beyond_validity: Flag | None = None
    validity_reason: Text | None = None
    stable: Flag | None = None
    spectral_radius: Num | None = None
    multipliers: Multipliers | None = None
    stress: Stress | None = None
    harmonics: tuple[Harmonic, ...] | None = None


@dataclass(frozen=True)
class Margin:
    """The margin of the judged speed to the nearest fold region, instability or peak."""

    label: Text | None = None
    side: Text | None = None
    edge_omega: Num | None = None
    edge_rpm: Num | None = None
    margin_omega: Num | None = None
    margin_rpm: Num | None = None
    margin_percent: Num | None = None
    bound: Flag | None = None


@dataclass(frozen=True)
class Nearest:
    fold_region: Margin | None = None
    instability: Margin | None = None
    superharmonic: Margin | None = None


@dataclass(frozen=True)
class Jump:
    """A jump at a fold on a run-up or coast-down."""

    sweep: Text | None = None
    at: Text | None = None
    omega: Num | None = None
    rpm: Num | None = None
    amplitude: Num | None = None
    amplitude_mm: Num | None = None
    to_amplitude: Num | None = None
    to_amplitude_mm: Num | None = None
    beyond_validity: Flag | None = None


@dataclass(frozen=True)
class Advice:
    jumps: tuple[Jump, ...] | None = None


@dataclass(frozen=True)
class Verdict(Section):
    """``verdict``: ok / caution / not ok at the operating speed (or the range's middle)."""

    available: Flag | None = None
    status: Text | None = None
    operating_given: Flag | None = None
    omega: Num | None = None
    rpm: Num | None = None
    stable: Flag | None = None
    amplitude: Num | None = None
    amplitude_mm: Num | None = None
    stress: Stress | None = None
    reasons: tuple[Text, ...] | None = None
    cautions: tuple[Text, ...] | None = None
    nearest: Nearest | None = None
    runup_advice: tuple[Advice, ...] | None = None


@dataclass(frozen=True)
class Resonance:
    """A resonance the speed rule placed: studied (inside the range) or far outside it."""

    key: Text | None = None
    name: Text | None = None
    studied: Flag | None = None
    side: Text | None = None
    omega: Num | None = None
    rpm: Num | None = None
    ratio: Num | None = None


@dataclass(frozen=True)
class Range(Section):
    """``range``: the studied speeds and why (docs: the speed rule)."""

    omega: tuple[Num, ...] | None = None
    rpm: tuple[Num, ...] | None = None
    centred: Flag | None = None
    operating_given: Flag | None = None
    neighbourhood: tuple[Num, ...] | None = None
    factor: Num | None = None
    first_frequency: Num | None = None
    resonances: tuple[Resonance, ...] | None = None


@dataclass(frozen=True)
class AvoidRow:
    omega_from: Num | None = None
    rpm_from: Num | None = None
    relation_from: Text | None = None
    omega_to: Num | None = None
    rpm_to: Num | None = None
    relation_to: Text | None = None
    label: Text | None = None
    what: Text | None = None


@dataclass(frozen=True)
class SpeedsToAvoid(Section):
    """``speeds_to_avoid``: the table of the verdict."""

    rows: tuple[AvoidRow, ...] | None = None
    threshold: Num | None = None


@dataclass(frozen=True)
class EndCheck:
    """The orbit found from rest at a range's end."""

    found: Flag | None = None
    amplitude: Num | None = None
    amplitude_mm: Num | None = None
    stable: Flag | None = None


@dataclass(frozen=True)
class Peak:
    """The largest amplitude of the response."""

    omega: Num | None = None
    rpm: Num | None = None
    amplitude: Num | None = None
    amplitude_mm: Num | None = None
    beyond_validity: Flag | None = None
    other_orbit: Flag | None = None
    end_check: EndCheck | None = None


@dataclass(frozen=True)
class Checked:
    stable: Flag | None = None
    amplitude: Num | None = None
    amplitude_mm: Num | None = None


@dataclass(frozen=True)
class IntervalEnd:
    """An end of an unstable band: a special point, or the range's bound (``checked``)."""

    label: Text | None = None
    omega: Num | None = None
    rpm: Num | None = None
    relation: Text | None = None
    checked: Checked | None = None


@dataclass(frozen=True)
class UnstableInterval:
    from_: IntervalEnd | None = field(default=None, metadata=_json("from"))
    to: IntervalEnd | None = None


@dataclass(frozen=True)
class Response(Section):
    """``response``: the period-1 frequency response."""

    omega_range: tuple[Num, ...] | None = None
    rpm_range: tuple[Num, ...] | None = None
    n_points: Num | None = None
    stop_reason: Text | None = None
    peak: Peak | None = None
    special_points: tuple[SpecialPoint, ...] | None = None
    unstable_intervals: tuple[UnstableInterval, ...] | None = None
    validity_from: Point | None = None
    n_beyond_validity: Num | None = None


@dataclass(frozen=True)
class PdBranch:
    """A period-2 branch born at a period doubling."""

    from_: Text | None = field(default=None, metadata=_json("from"))
    from_omega: Num | None = None
    n_points: Num | None = None
    omega_min: Num | None = None
    omega_max: Num | None = None
    max_amplitude: Num | None = None
    max_amplitude_mm: Num | None = None
    beyond_validity: Flag | None = None
    special_points: tuple[SpecialPoint, ...] | None = None
    stop_reason: Text | None = None
    stop: Text | None = None


@dataclass(frozen=True)
class PdBounded:
    """The window a distributed rod's period-2 branches are followed over."""

    omega: tuple[Num, ...] | None = None
    rpm: tuple[Num, ...] | None = None
    window: Num | None = None
    max_steps: Num | None = None


@dataclass(frozen=True)
class PdBranches(Section):
    """``pd_branches``: the period-2 branches."""

    branches: tuple[PdBranch, ...] | None = None
    bounded: PdBounded | None = None


@dataclass(frozen=True)
class Instability(Section, Interval):
    """``instability``: the principal parametric interval near ``near``."""

    near: Num | None = None
    complete: Flag | None = None


@dataclass(frozen=True)
class Tip:
    value: Num | None = None
    omega: Num | None = None
    crank_radius_mm: Num | None = None


@dataclass(frozen=True)
class TongueBounded:
    """The bounds of a distributed rod's tongue and what the curve covered."""

    given_bounds: Flag | None = None
    given_omega: Flag | None = None
    factor: Num | None = None
    window: Num | None = None
    max_steps: Num | None = None
    covered: tuple[Num, ...] | None = None
    covered_mm: tuple[Num, ...] | None = None
    omega_covered: tuple[Num, ...] | None = None
    omega_covered_rpm: tuple[Num, ...] | None = None
    bounds_mm: tuple[Num, ...] | None = None
    omega_bounds_rpm: tuple[Num, ...] | None = None


@dataclass(frozen=True)
class Tongue(Section):
    """``tongue``: the PD curve in (Omega, parameter)."""

    available: Flag | None = None
    parameter: Text | None = None
    note: Text | None = None
    tip: Tip | None = None
    design_value: Num | None = None
    margin_factor: Num | None = None
    n_points: Num | None = None
    stop_reason: Text | None = None
    complete: Flag | None = None
    bounds: tuple[Num, ...] | None = None
    omega_bounds: tuple[Num, ...] | None = None
    bounded: TongueBounded | None = None


@dataclass(frozen=True)
class SuperharmonicCurve:
    order: Num | None = None
    omega: Num | None = None
    rpm: Num | None = None
    at_design: Num | None = None
    at_design_mm: Num | None = None
    grid_min_S: Num | None = None
    grid_min_amplitude: Num | None = None


@dataclass(frozen=True)
class SuperharmonicBounded:
    max_points: Num | None = None


@dataclass(frozen=True)
class Superharmonic(Section):
    """``superharmonic``: the k-th harmonic at Omega = 1/k against S."""

    curves: tuple[SuperharmonicCurve, ...] | None = None
    S: tuple[Num, ...] | None = None
    n_points: Num | None = None
    n_asked: Num | None = None
    design_S: Num | None = None
    bounded: SuperharmonicBounded | None = None


@dataclass(frozen=True)
class SuperharmonicPeak:
    order: Num | None = None
    omega: Num | None = None
    rpm: Num | None = None
    amplitude: Num | None = None
    amplitude_mm: Num | None = None


@dataclass(frozen=True)
class Harmonics(Section):
    """``harmonics``: the harmonic content along a run-up."""

    amplitude: Raw | None = None
    superharmonic_peaks: tuple[SuperharmonicPeak, ...] | None = None
    omega_range: tuple[Num, ...] | None = None
    n_points: Num | None = None
    kmax: Num | None = None


@dataclass(frozen=True)
class Crossing:
    """A crank order meeting a natural frequency (the Campbell diagram)."""

    order: Num | None = None
    mode: Num | None = None
    omega: Num | None = None
    rpm: Num | None = None
    frequency: Num | None = None
    modelled: Flag | None = None


@dataclass(frozen=True)
class NearOperating:
    margin_percent: Num | None = None
    order: Num | None = None
    mode: Num | None = None
    omega: Num | None = None
    rpm: Num | None = None


@dataclass(frozen=True)
class OperatingCheck:
    """The response at the operating speed with this model and with more modes."""

    amplitude: Num | None = None
    amplitude_mm: Num | None = None
    amplitude_more: Num | None = None
    amplitude_more_mm: Num | None = None
    modes: Num | None = None
    relative_change: Num | None = None
    stable: Flag | None = None
    stable_more: Flag | None = None
    converged: Flag | None = None
    threshold: Num | None = None


@dataclass(frozen=True)
class ConvergenceRow:
    """A special point with each mode count (keyed by the count, "1", "3", ...)."""

    label: Text | None = None
    omega: dict[str, Num] | None = None
    rpm: dict[str, Num] | None = None
    change: dict[str, Num] | None = None


@dataclass(frozen=True)
class Convergence:
    modes: tuple[Num, ...] | None = None
    model: Text | None = None
    rows: tuple[ConvergenceRow, ...] | None = None
    widths: dict[str, Interval] | None = None
    new_points: tuple[Point, ...] | None = None


@dataclass(frozen=True)
class Modal(Section):
    """``modal``: natural frequencies, the Campbell diagram's crossings, modal convergence."""

    variant: Text | None = None
    at_rest: tuple[Num, ...] | None = None
    at_rest_hz: tuple[Num, ...] | None = None
    at_rest_axial: tuple[Num, ...] | None = None
    at_rest_axial_hz: tuple[Num, ...] | None = None
    model_modes: Num | None = None
    modes_shown: Num | None = None
    crossings: tuple[Crossing, ...] | None = None
    near_operating: tuple[NearOperating, ...] | None = None
    operating_check: OperatingCheck | None = None
    convergence: Convergence | None = None


@dataclass(frozen=True)
class Frequency:
    kind: Text | None = None
    mode: Num | None = None
    omega: Num | None = None
    hz: Num | None = None
    euler_bernoulli: Num | None = None
    relative_change: Num | None = None


@dataclass(frozen=True)
class DistributedModel:
    """A model's response at the operating speed ("distributed" or a Galerkin rod of ``modes``)."""

    model: Text | None = None
    modes: Num | None = None
    amplitude: Num | None = None
    amplitude_mm: Num | None = None
    harmonic_1: Num | None = None
    stable: Flag | None = None
    spectral_radius: Num | None = None
    relative_change: Num | None = None


@dataclass(frozen=True)
class DistributedOperating:
    omega: Num | None = None
    rpm: Num | None = None
    models: tuple[DistributedModel, ...] | None = None


@dataclass(frozen=True)
class ComparedModel:
    key: Text | None = None
    modes: Num | None = None


@dataclass(frozen=True)
class DistributedPoint:
    """A special point's Omega by model key ("distributed" and each compared model's key)."""

    label: Text | None = None
    omega: dict[str, Num] | None = None
    rpm: Num | None = None
    relative_change: dict[str, Num] | None = None


@dataclass(frozen=True)
class Thresholds:
    amplitude: Num | None = None
    speed: Num | None = None
    damping: Num | None = None


@dataclass(frozen=True)
class Assumed:
    nu: Num | None = None
    shear_coefficient: Num | None = None


@dataclass(frozen=True)
class Bearing:
    decay_distributed: Num | None = None
    decay_single_mode: Num | None = None


@dataclass(frozen=True)
class Distributed(Section):
    """``distributed``: the distributed rod against the single-mode model, or the slenderness."""

    available: Flag | None = None
    kind: Text | None = None
    variant: Text | None = None
    eta: Num | None = None
    alpha2: Num | None = None
    alpha3: Num | None = None
    modes: Num | None = None
    band: tuple[Num, ...] | None = None
    thresholds: Thresholds | None = None
    assumed: Assumed | None = None
    bearing: Bearing | None = None
    frequencies: tuple[Frequency, ...] | None = None
    operating: DistributedOperating | None = None
    compared_models: tuple[ComparedModel, ...] | None = None
    special_points: tuple[DistributedPoint, ...] | None = None
    reasons: tuple[Text, ...] | None = None
    enough: Flag | None = None
    checked: tuple[Text, ...] | None = None
    unchecked: tuple[Text, ...] | None = None


@dataclass(frozen=True)
class DissertationRod:
    name: Text | None = None
    modes: Num | None = None


@dataclass(frozen=True)
class Printed:
    design: Dimensionless | None = None


@dataclass(frozen=True)
class DissertationSide:
    """One side (the rod, or eq. 4.21 printed) at the judged speed."""

    amplitude: Num | None = None
    amplitude_mm: Num | None = None
    beyond_validity: Flag | None = None
    stable: Flag | None = None
    spectral_radius: Num | None = None
    stress: Stress | None = None


@dataclass(frozen=True)
class Difference:
    """Printed minus rod, in the units the field names (percent: of the rod's)."""

    amplitude_percent: Num | None = None
    amplitude_mm: Num | None = None
    bending_percent: Num | None = None
    combined_percent: Num | None = None
    omega: Num | None = None
    rpm: Num | None = None
    percent: Num | None = None


@dataclass(frozen=True)
class DissertationOperating:
    omega: Num | None = None
    rpm: Num | None = None
    rod: DissertationSide | None = None
    printed: DissertationSide | None = None
    difference: Difference | None = None


@dataclass(frozen=True)
class DissertationPoint:
    rod: Point | None = None
    printed: Point | None = None
    difference: Difference | None = None


@dataclass(frozen=True)
class DissertationInstability:
    rod: Interval | None = None
    printed: Interval | None = None
    difference: dict[str, Difference] | None = None


@dataclass(frozen=True)
class DissertationPeak:
    """The largest response over the range: each side's (amplitude, speed)."""

    rod: Peak | None = None
    printed: Peak | None = None
    amplitude_percent: Num | None = None


@dataclass(frozen=True)
class DissertationResponse:
    peak: DissertationPeak | None = None
    omega_range: tuple[Num, ...] | None = None
    rpm_range: tuple[Num, ...] | None = None


@dataclass(frozen=True)
class Dissertation(Section):
    """``dissertation``: eq. (4.21) as printed against the rod the study analyses."""

    same: Flag | None = None
    note: Text | None = None
    available: Flag | None = None
    rod: DissertationRod | None = None
    printed: Printed | None = None
    left_out: tuple[Text, ...] | None = None
    operating: DissertationOperating | None = None
    response: DissertationResponse | None = None
    special_points: tuple[DissertationPoint, ...] | None = None
    printed_only: tuple[Point, ...] | None = None
    instability: DissertationInstability | None = None
    instability_note: Text | None = None


@dataclass(frozen=True)
class MmsRow:
    """A numerical special point paired with the MMS prediction of its kind."""

    kind: Text | None = None
    label: Text | None = None
    mms_label: Text | None = None
    valid: Flag | None = None
    window: tuple[Num, ...] | None = None
    omega_numerics: Num | None = None
    omega_mms: Num | None = None
    difference: Num | None = None
    relative_difference: Num | None = None
    rpm_numerics: Num | None = None
    rpm_mms: Num | None = None


@dataclass(frozen=True)
class Mms(Section):
    """``mms``: the multiple-scales predictions against the numerics."""

    available: Flag | None = None
    note: Text | None = None
    comparison: tuple[MmsRow, ...] | None = None


@dataclass(frozen=True)
class Variable:
    name: Text | None = None
    lower: Num | None = None
    upper: Num | None = None
    start: Num | None = None
    optimum: Num | None = None
    at_bound: Flag | None = None


@dataclass(frozen=True)
class OptimumSI:
    """An optimum (or start) as hardware [g, mm, Pa s, N m s, N s/m]."""

    m_slider_g: Num | None = None
    r_mm: Num | None = None
    mu_c: Num | None = None
    mu_b: Num | None = None
    mu_s: Num | None = None


@dataclass(frozen=True)
class LocalMinimum:
    """A distinct feasible end point of the multistart search (keyed by variable name)."""

    variables: dict[str, Num] | None = None
    objective: Num | None = None
    starts: Num | None = None
    inactive: tuple[Text, ...] | None = None
    spread: dict[str, tuple[Num, ...]] | None = None


@dataclass(frozen=True)
class Constraint:
    constraint: Text | None = None
    value: Num | None = None
    satisfied: Flag | None = None


@dataclass(frozen=True)
class OptimizationBounded:
    """A distributed rod's optimization: one SCP run, its iteration limit, no certificate."""

    max_iter: Num | None = None
    at_limit: Flag | None = None
    uncertified_band: Flag | None = None
    states: Num | None = None


@dataclass(frozen=True)
class Certificate:
    """The Lyapunov stability certificate of the floquet_margin band."""

    type: Text | None = None
    certified: Flag | None = None
    omega: tuple[Num, ...] | None = None
    rpm: tuple[Num, ...] | None = None
    n_samples: Num | None = None
    max_rho: Num | None = None
    rho_max: Num | None = None
    operating_inside: Flag | None = None
    operating_omega: Num | None = None
    operating_rpm: Num | None = None
    claim: Text | None = None
    reasons: tuple[Text, ...] | None = None


@dataclass(frozen=True)
class BranchPoints:
    special_points: tuple[SpecialPoint, ...] | None = None


@dataclass(frozen=True)
class Optimization(Section):
    """``optimization``: the result of the design optimization and its certificate."""

    name: Text | None = None
    objective_type: Text | None = None
    method: Text | None = None
    success: Flag | None = None
    message: Text | None = None
    iterations: Num | None = None
    n_constraints: Num | None = None
    n_satisfied: Num | None = None
    objective_start: Num | None = None
    objective: Num | None = None
    max_violation: Num | None = None
    timings: dict[str, Num] | None = None
    design: Dimensionless | None = None
    variables: tuple[Variable, ...] | None = None
    si: OptimumSI | None = None
    start_si: OptimumSI | None = None
    hardware: tuple[HardwareFlag, ...] | None = None
    local_minima: tuple[LocalMinimum, ...] | None = None
    tightest: tuple[Constraint, ...] | None = None
    constraints: tuple[Constraint, ...] | None = None
    response_after: BranchPoints | None = None
    bounded: OptimizationBounded | None = None
    certificate: Certificate | None = None


@dataclass(frozen=True)
class ComparisonOperating:
    amplitude: Num | None = None
    amplitude_mm: Num | None = None
    stable: Flag | None = None
    stress: Stress | None = None


@dataclass(frozen=True)
class ComparisonSide:
    """The start design or the optimum over the problem's band."""

    design: Dimensionless | None = None
    si: OptimumSI | None = None
    peak_amplitude: Num | None = None
    peak_amplitude_mm: Num | None = None
    max_spectral_radius: Num | None = None
    operating: ComparisonOperating | None = None
    special_points: tuple[SpecialPoint, ...] | None = None


@dataclass(frozen=True)
class Comparison(Section):
    """``comparison``: the start design and the optimum side by side."""

    start: ComparisonSide | None = None
    optimum: ComparisonSide | None = None
    omega_range: tuple[Num, ...] | None = None
    rpm_range: tuple[Num, ...] | None = None


@dataclass(frozen=True)
class Provenance(Section):
    """``provenance``: versions, platform, command, timings [s] and options."""

    versions: dict[str, Text] | None = None
    git_commit: Text | None = None
    platform: Text | None = None
    cpu_count: Num | None = None
    started: Text | None = None
    command: Text | None = None
    source: Text | None = None
    quick: Flag | None = None
    timings: dict[str, Num] | None = None
    options: dict[str, dict[str, Raw]] | None = None


@dataclass(frozen=True)
class FigureFile:
    name: Text | None = None
    file: Text | None = None


@dataclass(frozen=True)
class ReportData:
    """The typed data.json of a report page (a study's, or an optimization result's).

    Attributes
    ----------
    title, description, user_description : Text or None
    notes : tuple of Text
    figures : tuple of FigureFile
        The figures written beside the page.
    design, model, operating, verdict, range, speeds_to_avoid, response, pd_branches,
    instability, tongue, superharmonic, harmonics, modal, distributed, dissertation, mms,
    optimization, comparison, provenance : Section
        One schema per section; ``given`` is False when data.json lacks it.
    base : Dimensionless or None
        The base design of an optimization result's page.
    """

    title: Text | None = None
    description: Text | None = None
    user_description: Text | None = None
    notes: tuple[Text, ...] = ()
    figures: tuple[FigureFile, ...] = ()
    base: Dimensionless | None = None
    design: Design = field(default_factory=Design)
    model: ModelSummary = field(default_factory=ModelSummary)
    operating: Operating = field(default_factory=Operating)
    verdict: Verdict = field(default_factory=Verdict)
    range: Range = field(default_factory=Range)
    speeds_to_avoid: SpeedsToAvoid = field(default_factory=SpeedsToAvoid)
    response: Response = field(default_factory=Response)
    pd_branches: PdBranches = field(default_factory=PdBranches)
    instability: Instability = field(default_factory=Instability)
    tongue: Tongue = field(default_factory=Tongue)
    superharmonic: Superharmonic = field(default_factory=Superharmonic)
    harmonics: Harmonics = field(default_factory=Harmonics)
    modal: Modal = field(default_factory=Modal)
    distributed: Distributed = field(default_factory=Distributed)
    dissertation: Dissertation = field(default_factory=Dissertation)
    mms: Mms = field(default_factory=Mms)
    optimization: Optimization = field(default_factory=Optimization)
    comparison: Comparison = field(default_factory=Comparison)
    provenance: Provenance = field(default_factory=Provenance)


def from_data(data: dict) -> ReportData:
    """Read a report's data.json dict into its typed sections.

    Parameters
    ----------
    data : dict
        What data.json holds (:func:`json.load` of it, or a study's ``result.data``
        as read back from its JSON).

    Returns
    -------
    ReportData

    Raises
    ------
    ParameterError
        A value of the wrong JSON type, named by its dotted key
        (``operating.rpm='fast' is invalid: allowed a number or null (a str in a report's
        data.json)``).
    """
    if not isinstance(data, dict):
        raise _leaf_error("data", "an object", data)
    hints = _hints(ReportData)
    kw = {}
    for f in dataclasses.fields(ReportData):
        tp = hints[f.name]
        if isinstance(tp, type) and issubclass(tp, Section):
            kw[f.name] = _section(tp, data, f.name)
        elif data.get(f.name) is not None:
            value = _read(tp, data[f.name], f.name)
            kw[f.name] = value
    return ReportData(**kw)
