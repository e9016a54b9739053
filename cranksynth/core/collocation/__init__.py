"""Periodic steady states by orthogonal collocation at Gauss points.

The forced problem fixes the period ``P = k 2 pi / Omega`` and the phase, so no
phase condition is needed.  Time is scaled to ``tau = t / P`` in [0, 1] so that
Omega is an ordinary parameter of the residual.  On each mesh interval
``[tau_j, tau_j + h_j]`` the unknowns are the mesh state ``x_j`` (n values) and
the ``m`` stage slopes ``K_j,i`` of the m-stage Gauss-Legendre implicit
Runge-Kutta method (orthogonal collocation at Gauss points, in the
Runge-Kutta basis)::

    K_j,i = P f(P (tau_j + c_i h_j), x_j + h_j sum_l a_il K_j,l, p)
    x_j+1 = x_j + h_j sum_i b_i K_j,i,        x_N = x_0.

One CasADi Function evaluates an interval's stage residual and its Jacobians
for any model (:mod:`cranksynth.models`); it is ``map``-ped over all intervals,
compiled, and cached per (model, ncol, ntst).  Newton is condensed interval by
interval (docs/numerics.md): the stages are eliminated with batched
(n m x n m) solves, leaving the n x n periodicity system
``(I - M) dx_0 = r``, where ``M = Phi_N-1 ... Phi_0`` is the monodromy matrix
of the discretization.  The same condensation gives the Floquet multipliers
(:mod:`cranksynth.core.floquet`), the continuation's bordered systems and the
design sensitivities.

The package's modules, each importing only those before it in this order:

* :mod:`.options` -- :class:`CollocationOptions`, the caps of a mesh (``MAX_INTERVALS``,
  ``MAX_BYTES``, ``MAX_K``) and the multiplier errors of a mesh size;
* :mod:`.kernels` -- the compiled CasADi functions of one interval or stage point (the
  interval and condensed interval functions, the stage and value functions, the Schur
  kernel) and their zero-copy evaluators;
* :mod:`.mesh` -- the :class:`Mesh` and its automatic size (:func:`intervals_for`, from the
  rates of the averaged linearization, :func:`linear_rates`);
* :mod:`.stages` -- the reduced stage elimination of a second-order model;
* :mod:`.system` -- the discretized :class:`System`: residuals, the condensed
  :class:`Linearization`, the Newton step, the sub-step refinement of an interval;
* :mod:`.newton` -- the damped condensed Newton at fixed parameters (:func:`solve_collocation`);
* :mod:`.harmonics` -- the harmonic quadrature on a mesh (:func:`harmonic_weights`);
* :mod:`.extremes` -- the peak searches (:func:`orbit_amplitude`, :func:`refined_extreme`,
  :func:`span_extreme`);
* :mod:`.result` -- the result :class:`PeriodicOrbit`, :class:`OrbitStart`, :func:`build_orbit`;
* :mod:`.starts` -- the guesses and cold starts (the model's guess, the homotopy, the ramp in
  omega, the simulation);
* :mod:`.orbit` -- :func:`periodic_orbit` and its checks (:func:`orbit_multiple`,
  :func:`check_periodic_forcing`, :func:`mesh_error_estimate`).

The package re-exports the modules' public names but the helpers they share among
themselves (:mod:`.kernels`' ``mapped_intervals``, ``schur_mapped`` and evaluators,
:mod:`.extremes`' ``MeshOrbit`` and ``shape_weights_of``, :mod:`.starts`' cold starts):
import those from their module.  A module's constant is read in that module (to change
``SCHUR_COMPILED_MAX`` in a test, patch :mod:`.kernels`, not the package).
"""

from cranksynth.core.collocation.extremes import (
    orbit_amplitude,
    polynomial_extreme,
    refined_amplitude,
    refined_extreme,
    span_extreme,
)
from cranksynth.core.collocation.harmonics import harmonic_weights
from cranksynth.core.collocation.kernels import (
    CONDENSE_MAX,
    SCHUR_COMPILED_MAX,
    STAGEWISE_MIN,
    Buffered,
    collocation_scheme,
    condensed_interval_function,
    has_values,
    interval_function,
    model_kernel,
    model_tableau,
    parameter_columns,
    schur_compiled,
    schur_function,
    stage_evaluator,
    stage_function,
    stage_residual,
    start_kernels,
    start_model_kernel,
    start_value_kernel,
    structured,
    value_function,
)
from cranksynth.core.collocation.mesh import (
    AVERAGE_POINTS,
    RATE_POINTS,
    REFINED_SPEED,
    Mesh,
    averaged_jacobian,
    intervals_for,
    linear_rates,
    mesh_refinement,
)
from cranksynth.core.collocation.newton import solve_collocation
from cranksynth.core.collocation.options import (
    MAX_BYTES,
    MAX_INTERVALS,
    MAX_K,
    MESH_SAFETY,
    MULTIPLIER_FLOOR,
    RATE_TOL,
    CollocationOptions,
    MeshWarning,
    block_bytes,
    multiplier_errors,
    multiplier_tolerance,
)
from cranksynth.core.collocation.orbit import (
    PERIODICITY_RTOL,
    check_periodic_forcing,
    mesh_error_estimate,
    orbit_multiple,
    periodic_orbit,
)
from cranksynth.core.collocation.result import OrbitStart, PeriodicOrbit, build_orbit, output_weights
from cranksynth.core.collocation.stages import InvertedStages, SecondOrderStages
from cranksynth.core.collocation.starts import (
    HOMOTOPY_SOLVES,
    HOMOTOPY_STEP,
    MODEL_START_DAMPING,
    RAMP_CHANGE,
    RAMP_SIDES,
    SIMULATION_BLOCK,
    SIMULATION_GROWTH,
    guess_from_function,
    guess_from_orbit,
)
from cranksynth.core.collocation.system import (
    NOISE_FACTOR,
    STAGNATION_FACTOR,
    Linearization,
    System,
    collocation_system,
    residuals_within,
    step_converged,
)

__all__ = ["AVERAGE_POINTS", "Buffered", "CONDENSE_MAX", "CollocationOptions", "HOMOTOPY_SOLVES",
           "HOMOTOPY_STEP", "InvertedStages", "Linearization", "MAX_BYTES", "MAX_INTERVALS", "MAX_K",
           "MESH_SAFETY", "MODEL_START_DAMPING", "MULTIPLIER_FLOOR", "Mesh", "MeshWarning", "NOISE_FACTOR",
           "OrbitStart", "PERIODICITY_RTOL", "PeriodicOrbit", "RAMP_CHANGE", "RAMP_SIDES", "RATE_POINTS",
           "RATE_TOL", "REFINED_SPEED", "SCHUR_COMPILED_MAX", "SIMULATION_BLOCK", "SIMULATION_GROWTH",
           "STAGEWISE_MIN", "STAGNATION_FACTOR", "SecondOrderStages", "System", "averaged_jacobian",
           "block_bytes", "build_orbit", "check_periodic_forcing", "collocation_scheme", "collocation_system",
           "condensed_interval_function", "guess_from_function", "guess_from_orbit", "harmonic_weights",
           "has_values", "interval_function", "intervals_for", "linear_rates", "mesh_error_estimate",
           "mesh_refinement", "model_kernel", "model_tableau", "multiplier_errors", "multiplier_tolerance",
           "orbit_amplitude", "orbit_multiple", "output_weights", "parameter_columns", "periodic_orbit",
           "polynomial_extreme", "refined_amplitude", "refined_extreme", "residuals_within", "schur_compiled",
           "schur_function", "solve_collocation", "span_extreme", "stage_evaluator", "stage_function",
           "stage_residual", "start_kernels", "start_model_kernel", "start_value_kernel", "step_converged",
           "structured", "value_function"]
