"""Parameter sweeps on local processes or a Dask cluster, streamed to disk, resumable.

A sweep evaluates one *task* on many configured systems (rod designs or
``model.at(...)`` of any model): a design-space map (:func:`grid_designs`),
a Monte Carlo over manufacturing tolerances (:func:`tolerance_designs`), or
any list.  Designs travel in chunks, one task call per chunk, to worker
processes started once (or to Dask, one task per chunk); every finished item
is appended to a JSON-lines log, so an interrupted sweep keeps what it
finished and running it again computes only the rest (:mod:`.log`).

:func:`tolerance_study` is the designer's Monte Carlo of a rod: SI or
dimensionless tolerances in, the distributions of what is signed off
(instability interval in rpm, response and stress at the operating speed,
superharmonic peaks), violation probabilities with confidence intervals
and the most influential tolerance out.

Modules: :mod:`.engine` (chunks, workers, the sweep), :mod:`.backends`
(local processes, executors, Dask), :mod:`.log` (the log, resume),
:mod:`.progress`, :mod:`.result`, :mod:`.designs` (grids, draws, the size
cap), :mod:`.tasks` (registry, ``orbit``, ``instability_width``),
:mod:`.steady` (``steady_amplitude``), :mod:`.quantities` (what a tolerance
study computes per sample), :mod:`.stats`, :mod:`.tolerance`.

Examples
--------
>>> import cranksynth as cs
>>> from cranksynth.analysis.sweep import grid_designs, sweep
>>> base = cs.Design(S=0.5, xi=0.01, mu2=0.02)
>>> designs = grid_designs(base, {"S": [0.0, 1.0]})
>>> res = sweep(designs, ("steady_amplitude", {"omega": 0.5}), executor="serial",
...             progress=False)
>>> [round(float(a), 5) for a in res.array("amplitude")]
[0.00218, 0.0027]
"""

from cranksynth.analysis.sweep import quantities  # noqa: F401  (registers the tolerance_quantities task)
from cranksynth.analysis.sweep.backends import close_workers
from cranksynth.analysis.sweep.designs import (
    MAX_ITEMS,
    check_sweep_size,
    grid_designs,
    max_workers,
    tolerance_designs,
)
from cranksynth.analysis.sweep.engine import SweepOptions, default_chunk, sweep
from cranksynth.analysis.sweep.log import LOG_FORMAT, SweepLog, read_sweep
from cranksynth.analysis.sweep.result import SweepFailure, SweepResult
from cranksynth.analysis.sweep.steady import steady_amplitude
from cranksynth.analysis.sweep.tasks import (
    REQUIRED,
    TASKS,
    Task,
    TaskSpec,
    available_tasks,
    instability_width_task,
    orbit_task,
    register_task,
)
from cranksynth.analysis.sweep.tolerance import Limit, Tolerance, ToleranceStudy, tolerance_study

__all__ = [
    "LOG_FORMAT", "Limit", "MAX_ITEMS", "REQUIRED", "SweepFailure", "SweepLog", "SweepOptions", "SweepResult",
    "TASKS", "Task", "TaskSpec", "available_tasks", "check_sweep_size", "close_workers", "default_chunk",
    "grid_designs",
    "instability_width_task", "max_workers", "orbit_task", "read_sweep", "register_task",
    "Tolerance", "ToleranceStudy", "steady_amplitude", "sweep", "tolerance_designs",
    "tolerance_study",
]
