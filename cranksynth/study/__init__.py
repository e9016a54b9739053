"""Studies: the specification of a rod's analysis, its runner, its numbers.

A *study* is a plain dict (so it can live in a TOML file) describing one rod
and what to compute about it; :func:`run_study` computes it and returns a
:class:`StudyResult` whose ``data`` holds every number the report shows
(:mod:`cranksynth.report` renders it and writes it as ``data.json``).

* :mod:`.spec` -- the default study, merging, strict validation, study /
  problem / rod files;
* :mod:`.runner` -- :func:`run_study`: the sections in order, their failures and warnings;
* :mod:`.sections` -- one module per section of a study;
* :mod:`.serialize` -- JSON-ready numbers of results, with SI columns.

An example of a run is in :mod:`.runner`.
"""

from cranksynth._util.aliases import deprecated_name
from cranksynth.rod.units import units_of
from cranksynth.study.runner import SECTIONS, StudyResult, StudyRun, run_study
from cranksynth.study.serialize import (
    branch_data,
    certificate_data,
    instability_data,
    optimization_data,
    orbit_data,
    plain,
    point_data,
    tongue_data,
)
from cranksynth.study.spec import (
    DEFAULT_STUDY,
    QUICK_OVERRIDES,
    REPORT_KEYS,
    STUDY_KEYS,
    TABLE_KEYS,
    WHOLE_TABLES,
    RodFile,
    check_tables,
    describe_rod,
    design_of,
    load_rod_file,
    load_study_file,
    merge,
    problem_band,
    read_rod_file,
    study_problem,
    study_spec,
    tongue_bounds,
)

__all__ = ["DEFAULT_STUDY", "QUICK_OVERRIDES", "REPORT_KEYS", "SECTIONS", "STUDY_KEYS", "TABLE_KEYS",
           "WHOLE_TABLES", "RodFile", "StudyResult", "StudyRun", "branch_data", "certificate_data",
           "check_tables", "describe_rod", "design_of", "instability_data", "load_rod_file", "read_rod_file",
           "load_study_file", "merge", "optimization_data", "orbit_data", "plain", "point_data",
           "problem_band", "run_study", "study_problem", "study_spec", "tongue_bounds",
           "tongue_data"]


def __getattr__(name: str):
    """``Units``, the deprecated name of :func:`cranksynth.rod.units.units_of` (the rod's
    :class:`~cranksynth.RodUnits`, or :data:`~cranksynth.rod.units.NO_UNITS` for None)."""
    if name == "Units":
        return deprecated_name(__name__, name, "cranksynth.rod.units.units_of", units_of)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
