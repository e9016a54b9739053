"""The distributed-parameter connecting rod of chapter 2 (eqs. 2.51-2.59), discretized.

A viscoelastic Timoshenko-type rod (axial displacement ``u``, transverse
displacement ``v``, bending angle ``theta``) in the frame that rotates with the
rigid-body rod, pinned at the crank pin A (x = 0) and at the slider B (x = 1),
with bearing friction moments at both pins and the slider mass and its viscous
friction as the end condition at x = 1.  Everything is dimensionless as in
section 2.4 (lengths over L, time t = omega_1t t_dim); docs/distributed.md
derives the equations, settles the misprints and reports the validation.

The equations of motion are the Lagrange-d'Alembert equations of the rod
with the exact strains of Chow's theory (2.5)-(2.8), Kelvin-Voigt dissipation
(2.16)-(2.17) (optionally on the shear strain too), the kinetic energy of the
rod, its sections' rotation and the slider, and the bearing and slider
friction as a Rayleigh function (docs/distributed.md section 2, with the
departures from the print).  They are discretized by Ritz-Galerkin in
integrated Legendre polynomials, with the slider's elastic displacement
``delta`` as a coordinate, so ``u(0) = v(0) = 0`` and ``v(1) = -u(1) tan(phi)``
(2.57) hold identically and the mass matrix is constant and block diagonal
(docs/distributed.md sections 2.3 and 3).

State layout (``n = 2 * n_dof``, ``n_dof = axial_degree + 2 * degree - 1``)::

    x = [delta | a (axial_degree-1) | b (degree-1) | g (degree)              positions
         | tau_a delta' | tau_a a' | b' | tau_g g']                          scaled velocities

(``a``, ``b`` the coefficients of u / eta^2 and v, ``g`` the shear force in
units of E I / L^2; docs/distributed.md section 3), with the axial time scale
``tau_a = pi^2 eta`` and the shear-branch time scale
``tau_g = pi^2 eta^2 sqrt(alpha2 alpha3)``: the velocities of the stiff fields
are measured on their own time scales so that the Jacobian's blocks are of
comparable size (the axial frequencies are ~ 1/(pi^2 eta), the second,
shear-dominated Timoshenko spectrum ~ 1/(pi^2 eta^2 sqrt(alpha2 alpha3))).
:func:`layout` returns the slices.

The package's modules, one job each (every public name is re-exported here, so
``from cranksynth.rod.distributed import X`` is the way in):

* :mod:`.basis` -- the discretization (:class:`Discretization`, :func:`discretization`),
  the basis at the quadrature nodes and the state layout (:func:`layout`);
* :mod:`.parameters` -- the parameter order :data:`PARAMETERS` and its validation;
* :mod:`.lagrangian` -- the strains, energies and Rayleigh function, the mass
  matrix and the equations of motion (:func:`equations`, :func:`rhs_function`);
* :mod:`.structured` -- the per-node functions and constant matrices of the
  stage blocks the toolkit's collocation evaluates (:func:`stage_block_function`);
* :mod:`.frequencies` -- the natural frequencies at rest (:func:`natural_frequencies`);
* :mod:`.outputs` -- deflection and modal weights, the fields along the rod (:func:`fields`).
"""

from cranksynth.rod.distributed.basis import (
    MODES_MAX,
    PI,
    Basis,
    Discretization,
    default_degree,
    discretization,
    layout,
    minimum_degree,
)
from cranksynth.rod.distributed.frequencies import natural_frequencies
from cranksynth.rod.distributed.lagrangian import (
    Kinematics,
    Mechanics,
    accelerations,
    atan_minus_identity,
    equations,
    force_function,
    kinematics,
    mass_matrix,
    mechanics,
    rhs_function,
    rhs_jacobian_function,
    scales,
    slider_load,
)
from cranksynth.rod.distributed.outputs import (
    deflection_weights,
    field_function,
    fields,
    midspan_weights,
    modal_weights,
)
from cranksynth.rod.distributed.parameters import (
    ETA_MAX,
    PARAMETERS,
    check_parameters,
    parameter_vector,
    symbolic_parameters,
)
from cranksynth.rod.distributed.structured import (
    NODE_COORDINATES,
    Structure,
    boundary_function,
    boundary_second_function,
    node_function,
    node_second_function,
    outer_function,
    outer_second_function,
    stage_block_function,
    stage_parts_function,
    stage_parts_layout,
    stage_value_function,
    structure,
    velocity_function,
)

__all__ = [
    "ETA_MAX", "MODES_MAX", "NODE_COORDINATES", "PARAMETERS", "PI", "Basis", "Discretization", "Kinematics",
    "Mechanics", "Structure", "accelerations", "atan_minus_identity", "boundary_function",
    "boundary_second_function", "check_parameters", "default_degree", "deflection_weights", "discretization",
    "equations", "field_function", "fields", "force_function", "kinematics", "layout", "mass_matrix",
    "mechanics", "midspan_weights", "minimum_degree", "modal_weights", "natural_frequencies",
    "node_function", "node_second_function", "outer_function", "outer_second_function", "parameter_vector",
    "rhs_function", "rhs_jacobian_function", "scales", "slider_load", "stage_block_function",
    "stage_parts_function", "stage_parts_layout", "stage_value_function", "structure",
    "symbolic_parameters", "velocity_function",
]
