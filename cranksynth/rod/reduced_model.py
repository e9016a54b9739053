"""The flexible connecting rod as a :class:`~cranksynth.core.model.Model`.

Two families share the parameters ``(S, xi, mu2, mu3, mu4, omega)``:

* the single-mode equation (4.21) in its printed and consistent forms
  (:mod:`cranksynth.rod.single_mode`), state ``x = (v, v')`` with v the mid-span
  deflection over the rod length;
* the Galerkin projection of the transverse equation (4.14) with the axial
  force (4.9) onto ``sin(n pi x)``, n = 1..N (:mod:`cranksynth.rod.galerkin`),
  state ``x = (q_1..q_N, q_1'..q_N')`` with ``v(x, t) = sum_n q_n sin(n pi x)``;
  with one mode it is the third single-mode form, ``variant="galerkin"``.

:func:`rod` returns one shared model object per (variant, modes), so every
Design of that form uses the same compiled functions.
"""

from __future__ import annotations

import hashlib
import math
import pickle
from functools import cache, lru_cache

import casadi as ca
import numpy as np

from cranksynth.core._compile import c_name
from cranksynth.core.collocation import Buffered, model_kernel, start_model_kernel
from cranksynth.core.model import Model, check_in_domain
from cranksynth.errors import ParameterError, check_int
from cranksynth.rod import exact, galerkin
from cranksynth.rod.single_mode import PARAMETERS, Symbols, linear_response, rhs_expression
from cranksynth.rod.single_mode import VARIANTS as PRINTED_FORMS
from cranksynth.rod.slider import SliderForce

#: The forms of the rod equation: (4.21) as printed, (4.20) made dimensionless,
#: the Galerkin projection of the PDE (any number of modes), and the reduced exact
#: rod (:mod:`cranksynth.rod.exact`, the distributed rod's eta -> 0 limit).
VARIANTS = (*PRINTED_FORMS, "galerkin", "exact")

#: The variants with more than one mode, and the most modes of each.
MODAL_VARIANTS = {"galerkin": galerkin.MAX_MODES, "exact": exact.MAX_MODES}

PI = math.pi

#: Most flexural modes of the Galerkin rod.
MAX_MODES = galerkin.MAX_MODES

#: Largest length ratio r/L.  The rod angle's acceleration peaks at
#: xi Omega^2 / (1 - xi^2)^(3/2) (12 Omega^2 at xi = 0.9, 30 at 0.95, 351 at 0.99,
#: 3.5e8 at 0.999999) and every coefficient of the rod carries it: at 0.95 the
#: default mesh reproduces the multipliers of a 4x finer one to 1e-14 relative,
#: at 0.99 CVODES stops (too much work) and Newton finds no orbit, and nearer 1
#: a coarse orbit's multipliers are not reproduced by a finer mesh.  Real
#: mechanisms keep r/L below about 0.5 (the transmission angle).
XI_MAX = 0.95

#: Largest internal damping.  mu2 is the first mode's damping ratio: at 1 it is
#: critically damped (the rod no longer vibrates: nothing to design against).
#: Beyond it the fast decay rate ~2 mu2 is stiff for the Gauss collocation (not
#: L-stable): one orbit's closure over a period (tight Radau shooting from its
#: start) grows from 1e-11 at mu2 = 1 to 1e-10 at 2, 5e-9 at 10, 1.5e-7 at 100
#: and 7e-4 (of v') at 1e6, past the Newton tolerance.
MU2_MAX = 1.0

#: Largest frequency ratio.  The reduced rods take the axial field as quasi-static,
#: which holds below the first axial resonance Omega = 1/(pi eta) = 1.1 L/h (h the
#: depth of a rectangle): 1000 is that of a rod with L/h = 900, more slender than any
#: connecting rod (the default rod has 138).  Far beyond, the terms in Omega^2 and
#: Omega^4 leave the floating-point range (Omega = 1e300 overflowed).
OMEGA_MAX = 1000.0

#: Domain of each rod parameter: (lower, upper, lower open, upper open).
DOMAINS = {"S": (0.0, math.inf, False, True), "xi": (0.0, XI_MAX, True, False),
           "mu2": (0.0, MU2_MAX, False, False), "mu3": (0.0, math.inf, False, True),
           "mu4": (0.0, math.inf, False, True), "omega": (0.0, OMEGA_MAX, True, False)}

#: Why a bounded parameter ends where it does (the messages of its ParameterError).
DOMAIN_WHY = {
    "xi": "beyond it the rod angle's acceleration, up to xi Omega^2/(1 - xi^2)^1.5, defeats the "
          "integrator and the mesh",
    "mu2": "mu2 is the first mode's damping ratio: at 1 it is critically damped",
    "omega": "the reduced rod's axial field is quasi-static only below the first axial resonance, "
             "1.1 L/h: 1000 is that of a rod 900 depths long",
}


class RodModel(Model):
    """The rod in one form: (4.21) printed or consistent, or the N-mode Galerkin.

    Use :func:`rod` (cached) rather than the constructor.

    Attributes
    ----------
    variant : str
    modes : int
        Flexural modes (1 for the printed and consistent forms).
    output : (n,) ndarray
        The mid-span deflection ``v(1/2, t) = sum_n sin(n pi / 2) q_n``.
    output_rate : (n,) ndarray
        Its rate (the velocity states).
    output_bound : float
        1: a mid-span deflection of one rod length means a diverged simulation.
    """

    output_bound = 1.0
    periodic_forcing = True        # the coefficients are functions of Omega t (model.py)

    def __init__(self, variant: str, modes: int = 1) -> None:
        if variant not in VARIANTS:
            raise ParameterError("variant", variant, " or ".join(map(repr, VARIANTS)))
        check_modes(variant, modes)
        self.variant = variant
        self.modes = modes
        self.name = (f"rod-{variant}" if modes == 1 and variant != "exact" else f"rod-{variant}-{modes}")
        self.n = 2 * modes
        self.parameter_names = PARAMETERS
        self.defaults = {"S": 0.5, "xi": 0.01, "mu2": 0.02, "mu3": 0.0, "mu4": 0.0, "omega": 1.0}
        self.state_names = (tuple(f"q{i}" for i in range(1, modes + 1))
                            + tuple(f"q{i}dot" for i in range(1, modes + 1))) if modes > 1 else ("v", "vdot")
        w = galerkin.midspan_weights(modes)
        self.output = np.concatenate([w, np.zeros(modes)])
        self.output_rate = np.concatenate([np.zeros(modes), w])

    def expression(self, t: ca.SX, x: ca.SX, p: ca.SX) -> ca.SX:
        if self.variant == "exact":
            return exact.rhs(t, x, p, self.modes)
        if self.variant == "galerkin":
            return galerkin.rhs(t, x, {k: p[i] for i, k in enumerate(PARAMETERS)}, self.modes)
        return rhs_expression(Symbols(t=t, x=x, p=p), self.variant)

    def check_value(self, name: str, value: object) -> float:
        return check_in_domain(name, value, DOMAINS[name], DOMAIN_WHY.get(name, ""))

    def domain(self, name: str) -> tuple[float, float, bool, bool]:
        self.index(name)
        return DOMAINS[name]

    def guess(self, values: np.ndarray, omega: float, t: np.ndarray):
        t = np.asarray(t, float)
        xi, mu2 = float(values[1]), float(values[2])
        if self.variant not in MODAL_VARIANTS:
            # the linear response (4.24)-(4.26): X sin(Omega t - varphi)
            X, ph = linear_response(xi, mu2, omega)
            arg = omega * t - ph
            x = np.stack([X * np.sin(arg), X * omega * np.cos(arg)], axis=-1)
            xd = np.stack([X * omega * np.cos(arg), -X * omega**2 * np.sin(arg)], axis=-1)
            return x, xd
        # each mode's linear response: q_n'' + 2 mu2 n^4 q_n' + n^4 q_n = (2/(n pi)) xi Omega^2 sin(Omega t)
        n = np.arange(1, self.modes + 1)
        Q = (2.0 / (n * math.pi)) * xi * omega**2 / (n**4 - omega**2 + 2j * mu2 * n**4 * omega)
        e = np.exp(1j * omega * t)[:, None] * Q[None, :]
        q, qd, qdd = e.imag, (1j * omega * e).imag, (-(omega**2) * e).imag
        return np.concatenate([q, qd], axis=1), np.concatenate([qd, qdd], axis=1)

    def shape_weights(self, x: float | np.ndarray, derivative: int = 0) -> np.ndarray:
        """Weights W (len(x), n) with ``v(x_i, t) = (W @ state)_i`` (``derivative`` 1:
        the slope v_x, 2: the curvature v_xx; dimensionless, over L, x in [0, 1]):
        ``v(x, t) = sum_n q_n sin(n pi x)`` (the single-mode forms: v sin(pi x))."""
        S = galerkin.shape_matrix(x, self.modes, check_int("derivative", derivative, 0, 2))
        return np.concatenate([S, np.zeros_like(S)], axis=1)

    def axial_force(self, t, states, rates, p, x) -> np.ndarray:
        """The axial force P(x, t) / (rho A L^2 omega_1t^2), tension positive, eq. (4.9)
        with the model's shape: (len(t), len(x)) from the states, their rates and
        the parameter vector (docs/strength.md)."""
        t = np.atleast_1d(np.asarray(t, float)).ravel()
        states, rates = np.asarray(states, float), np.asarray(rates, float)
        if self.variant != "galerkin":
            return single_mode_axial_force(t, states, rates, p, x, self.variant)
        N = self.modes
        xs = np.atleast_1d(np.asarray(x, float)).ravel()
        F = _axial_function(N, tuple(xs)).map(len(t), "serial")
        pm = np.repeat(np.asarray(p, float)[:, None], len(t), axis=1)
        out = F(t[None, :], states[:, :N].T, states[:, N:].T, rates[:, N:].T, pm)
        return np.asarray(out).T

    def mode_weights(self, mode: int) -> np.ndarray:
        """Weights of the modal coordinate q_mode (1..modes) in the state."""
        j = check_int("mode", mode, 1, self.modes)
        w = np.zeros(self.n)
        w[j - 1] = 1.0
        return w

    def __reduce__(self):
        return (rod, (self.variant, self.modes))


#: Axial-force functions the Galerkin rod keeps, each for one tuple of positions: a bound,
#: so that a study of many orbits (peak_stress at each orbit's own peak position) does not
#: keep one function per orbit.  The exact rod's is one per model, any position
#: (:func:`cranksynth.rod.exact.axial_terms_function`).
AXIAL_CACHE = 16


@lru_cache(maxsize=AXIAL_CACHE)
def _axial_function(modes: int, xs: tuple[float, ...]) -> ca.Function:
    """(t, q, q', q'', p) -> P at the positions xs (one time; map it over times)."""
    t, q, qd, qdd = ca.SX.sym("t"), ca.SX.sym("q", modes), ca.SX.sym("qd", modes), ca.SX.sym("qdd", modes)
    p = ca.SX.sym("p", len(PARAMETERS))
    P = galerkin.axial_force(t, q, qd, qdd, {k: p[i] for i, k in enumerate(PARAMETERS)}, modes, np.array(xs))
    return ca.Function("axial_force", [t, q, qd, qdd, p], [P])


def kinematics_numeric(t: np.ndarray, xi: float, om: float):
    """phi, phi', phi'' of eq. (4.11), closed forms (docs/model.md section 2)."""
    th = om * t
    w = xi * np.sin(th)
    r = np.sqrt(1.0 - w**2)
    phi = -np.arcsin(w)
    phid = -xi * om * np.cos(th) / r
    phidd = xi * (1.0 - xi**2) * om**2 * np.sin(th) / r**3
    return th, phi, phid, phidd


def single_mode_axial_force(t, states, rates, p, x, variant: str = "printed") -> np.ndarray:
    """Axial force of the single-mode rod, P(x, t) / (rho A L^2 omega_1t^2), tension positive.

    Eq. (4.9) of the dissertation with the deflection v(t) sin(pi x) (u
    neglected in the accelerations, as for eq. 4.6), written out in
    docs/strength.md: the rod's axial inertia between x and the slider, the
    slider's inertia and friction on its rigid-body motion and on the
    foreshortening, the bearing moments, and the tan(phi) share of the
    transverse inertia.  Its Galerkin projection reproduces the axial-force
    terms of the model's equation (tests/test_stress.py checks it term by
    term).

    Parameters
    ----------
    t : (m,) array_like
        Dimensionless times.
    states, rates : (m, 2) array_like
        (v, v') and their time derivatives (v', v'').
    p : array_like
        (S, xi, mu2, mu3, mu4, Omega).
    x : (k,) array_like
        Positions in [0, 1].
    variant : {"printed", "consistent"}
        Which equation's bearing term to follow (the only axial term in which
        the two differ by more than a misprint, docs/strength.md).

    Returns
    -------
    (m, k) ndarray
    """
    t = np.asarray(t, float).ravel()
    x = np.atleast_1d(np.asarray(x, float)).ravel()
    S, xi, _, mu3, mu4, om = (float(v) for v in np.asarray(p, float)[:6])
    states, rates = np.asarray(states, float), np.asarray(rates, float)
    v, vd, vdd = states[:, 0], states[:, 1], rates[:, 1]
    th, phi, phid, phidd = kinematics_numeric(t, xi, om)
    T = np.tan(phi)
    c_tp, s_tp = np.cos(th - phi), np.sin(th - phi)
    col = (slice(None), None)
    X = x[None, :]
    # the rod's axial inertia from x to the slider, rho A int_L^x a_x dz
    rod = (-xi * om**2 * c_tp[col] * (X - 1.0)
           + ((2.0 * phid * vd + phidd * v) / PI)[col] * (np.cos(PI * X) + 1.0)
           - (phid**2)[col] * (X**2 - 1.0) / 2.0)
    # the slider: m4 (delta'' - Z''/cos phi) and mu_s (delta' - Z'/cos phi)
    slider = (S * (PI**2 / 2.0) * (vd**2 + v * vdd) + mu4 * PI**2 * v * vd
              - S * xi * om * np.cos(th) * (phid - om) / np.cos(phi) + S * T * phidd
              + 2.0 * mu4 * T * (phid - om))
    # the bearing moments (M_A + M_B) tan(phi) / L, as the variant's equation has them
    bearing = 2.0 * mu3 * (om - 2.0 * phid) * T if variant == "printed" else \
        (2.0 * mu3 / PI**4) * (om - phid) * T
    # rho A (tan phi / L) int_0^L (a_y x - a_x v) dx
    share = T * (-xi * om**2 * s_tp / 2.0 + phidd / 3.0 + vdd / PI + (2.0 / PI) * xi * om**2 * c_tp * v
                 + phid * v * vd + phidd * v**2 / 2.0)
    return rod + (slider + bearing + share)[col]




def check_modes(variant: str, modes: object) -> int:
    """``modes`` checked for ``variant`` (ParameterError naming the field and its range):
    1..12 for "galerkin", 1..8 for "exact", 1 for the printed and consistent forms."""
    if variant not in VARIANTS:
        raise ParameterError("variant", variant, " or ".join(map(repr, VARIANTS)))
    if variant in MODAL_VARIANTS:
        return check_int("modes", modes, 1, MODAL_VARIANTS[variant])
    modes = check_int("modes", modes, 1, MAX_MODES)
    if modes > 1:
        raise ParameterError("variant", variant, "'galerkin' or 'exact' with modes > 1",
                             "the printed and consistent forms are single-mode equations")
    return modes


class ExactRodModel(RodModel):
    """The reduced exact rod (:mod:`cranksynth.rod.exact`) as a rod model.

    Its axial force is the multiplier of the inextensibility constraint, which the
    reduced equations eliminate: :meth:`axial_force` recovers it from the balance of
    momentum (:func:`~cranksynth.rod.exact.axial_force_function`, docs/exact.md
    section 6), so :mod:`cranksynth.rod.stress` gives bending and axial stresses.
    With one mode the collocation's interval function carries its equations (it compiles
    in seconds and runs twice as fast as the stage-by-stage evaluation at this size);
    :class:`StagedExactRodModel` is the form of more modes.

    Attributes
    ----------
    offset : float
        The pin offset e/L (:mod:`cranksynth.rod.slider`), part of the model's graph
        (not a parameter of the vector): 0 unless built by :func:`exact_rod`.
    slider_force : SliderForce or None
        The slider force in units of rho A L^2 omega_1t^2, compiled into the graph.
    """

    def __init__(self, variant: str, modes: int = 1, offset: float = 0.0,
                 slider_force: SliderForce | None = None) -> None:
        super().__init__(variant, modes)
        self.position_states = modes        # x = (q, q'): the rows q' = 1 * q'
        self.offset = float(offset)
        self.slider_force = slider_force
        # a four-stroke (720 deg) table repeats every two revolutions: so do the orbits
        self.forcing_revolutions = 1 if slider_force is None else slider_force.revolutions
        # the offset and the table are part of the compiled graph: names of their own
        if self.offset != 0.0:
            self.name += f"-offset{abs(hash(self.offset)) % 10**8:08d}"
        if slider_force is not None:
            self.name += f"-force{abs(hash(slider_force)) % 10**8:08d}"

    def expression(self, t: ca.SX, x: ca.SX, p: ca.SX) -> ca.SX:
        return exact.rhs(t, x, p, self.modes, self.offset, self.slider_force)

    def axial_force(self, t, states, rates, p, x) -> np.ndarray:
        """The axial force N(x, t) / (rho A L^2 omega_1t^2), tension positive: (len(t), len(x)),
        from the states, their rates (q'' from the right-hand side) and the parameter vector
        (:func:`cranksynth.rod.exact.axial_force`; the slider force and the offset included)."""
        return exact.axial_force(t, states, rates, p, x, self.modes, self.offset, self.slider_force)

    def __reduce__(self):
        return (exact_rod, (self.modes, self.offset, self.slider_force))


#: Modes from which the exact rod evaluates its equations stage by stage
#: (:class:`StagedExactRodModel`): the interval function repeats the equations at every
#: stage and densifies their Jacobian, so from two modes on its compile dominates a run.
STAGED_MIN_MODES = 2


class StagedExactRodModel(ExactRodModel):
    """The reduced exact rod of :data:`STAGED_MIN_MODES` or more modes: it provides its
    stage evaluation (:func:`~cranksynth.rod.exact.stage_block_function`), compiled
    once and evaluated per stage point, where the collocation's interval function would
    inline the equations and their Jacobian at every stage, and its right-hand side alone
    (the continuation's Newton-chord corrector; docs/exact.md section 2)."""

    def stage_block_function(self, columns: tuple[int, ...] | None = None) -> ca.Function:
        """(t, x, p) -> [f | df/dx | df/dp[:, columns] | df/dt]^T, an SX Function."""
        tag = "" if columns is None else "_p" + "_".join(map(str, columns))
        return exact.stage_block_function(self.modes, columns, f"stage_{c_name(self.name)}{tag}",
                                          self.offset, self.slider_force)

    def kernel_key(self) -> str:
        """What this model's graphs depend on besides the package's source (the compile
        cache's key, :func:`cranksynth.core._compile.compiled_keyed`): its class and its
        constructor's arguments, the mode count, pin offset and slider force table."""
        args = (type(self).__qualname__, self.modes, self.offset, self.slider_force)
        return hashlib.sha256(pickle.dumps(args, protocol=4)).hexdigest()

    def stage_value_function(self) -> ca.Function:
        """(t, x, p) -> f (n x 1), the right-hand side alone: the continuation's
        Newton-chord corrector evaluates it where the full stage block is not needed."""
        t, x, p = ca.SX.sym("t"), ca.SX.sym("x", self.n), ca.SX.sym("p", self.np)
        return ca.Function(f"value_{c_name(self.name)}", [t, x, p], [self.expression(t, x, p)])

    def stage_block_evaluator(self, count: int, columns: tuple[int, ...] | None = None) -> ColumnStageBlocks:
        """The blocks of :meth:`stage_block_function` at ``count`` stage points at once, the
        parameter columns ``columns`` (None: all) taken from the all-columns kernel.

        One compiled library per rod then serves every column set (an orbit's Newton steps
        ask for omega's column, the mesh rates and the parameter derivatives for all):
        the omega-only graph is 90 % of the whole one at N = 3..5 and evaluates only
        a little faster, but a second library costs as much compiling as the first
        (docs/exact.md section 2 measures both).
        """
        return ColumnStageBlocks(_full_stage_kernel(self), count, self.n, self.np, columns)

    def stage_second_function(self) -> ca.Function:
        """(t, x, p, W) -> [psi | dpsi/dx | dpsi/dp | dpsi/dt], psi = W : df/dx, an SX Function
        (:func:`cranksynth.rod.exact.stage_second_function`)."""
        # not "stage_second_...": that is the generic graph's name (cranksynth.core.sensitivity)
        return exact.stage_second_function(self.modes, f"seconds_{c_name(self.name)}", self.offset,
                                           self.slider_force)

    def stage_second_evaluator(self, count: int) -> StageSecondPoints:
        """The gradients of weighted stage Jacobians ``W : df/dx`` at ``count`` points
        (:meth:`stage_second_function`, compiled at -O0: the parameter derivatives' kernel)."""
        return StageSecondPoints(_second_kernel(self), count, self.n, self.np)


#: Mode counts whose staged exact-rod stage kernel is compiled at -O0: the default N is 3
#: (:data:`cranksynth.rod.params.DEFAULT_MODES`), and 4 and 5 are what confirm it
#: (:func:`cranksynth.rod.modal.mode_count`, cap 5: three orbits at a report's operating speed, a
#: few frequency responses over a command's range), work -O1's compile would dominate: -O1
#: takes several times -O0's compile for these blocks, and its faster code saves less than
#: that over so few solves.  From 6 modes on (chosen, not checked) -O1 stays: N = 8's response
#: at -O0 costs more than its compile saves (docs/exact.md section 5 measures both).
O0_MODES = (4, 5)


def _stage_level(model: StagedExactRodModel) -> str | None:
    return "-O0" if model.modes in O0_MODES else None


#: The all-columns stage block's name in the compile index: the one
#: :func:`cranksynth.core.collocation.stage_function` gives the same graph (columns None)
STAGE_KERNEL = "stage_block None"


@cache
def _full_stage_kernel(model: StagedExactRodModel) -> ca.Function:
    """The compiled all-columns stage block of a staged exact rod (one per model; a warm
    process loads it from the compile index without building its graph)."""
    return model_kernel(model, STAGE_KERNEL, lambda: model.stage_block_function(None), _stage_level(model))


#: Optimization level of the staged exact rod's second-derivative kernel: -O1 compiles it many
#: times slower than -O0 for code a few times faster a stage point, and the default report
#: evaluates too few points (its optimization and tongue) for that to repay the compile
#: (``python bench/compile_flags.py --exact 3 --flags "-O1" "-O0"`` prints both).
SECOND_LEVEL = "-O0"

#: The second-derivative kernel's name in the compile index.
SECOND_KERNEL = "exact_seconds"


@cache
def _second_kernel(model: StagedExactRodModel) -> ca.Function:
    """The compiled second-derivative kernel of a staged exact rod (one per model; a warm
    process loads it from the compile index without building its graph)."""
    return model_kernel(model, SECOND_KERNEL, model.stage_second_function, SECOND_LEVEL)


def start_stage_kernel(model: ExactRodModel) -> None:
    """Start compiling, in the background, the stage kernel of a staged exact rod
    (:meth:`StagedExactRodModel.stage_block_evaluator`'s; returns at once): its orbits
    build it when they first need it, the one-mode rod's kernels are started by
    :func:`cranksynth.core.collocation.start_kernels`.  Nothing for another model."""
    if isinstance(model, StagedExactRodModel):
        start_model_kernel(model, STAGE_KERNEL, lambda: model.stage_block_function(None), _stage_level(model))


def start_second_kernel(model: ExactRodModel) -> None:
    """Start compiling, in the background, the second-derivative kernel of a staged exact
    rod (:meth:`StagedExactRodModel.stage_second_evaluator`'s: the parameter derivatives of
    its tongues, optimizations and sensitivities; returns at once).  Nothing for another
    model."""
    if isinstance(model, StagedExactRodModel):
        start_model_kernel(model, SECOND_KERNEL, model.stage_second_function, SECOND_LEVEL)


class StageSecondPoints:
    """The second-derivative kernel at ``count`` points through numpy buffers:
    ``ev(t (count,), x (count, n), p, W (count, n, n))`` -> (count, 2 + n + np), per point
    ``[psi | dpsi/dx | dpsi/dp | dpsi/dt]`` with ``psi = W : df/dx``.

    Parameters
    ----------
    kernel : casadi.Function
        (t, x, p, W) -> (2 + n + np) x 1 (:func:`cranksynth.rod.exact.stage_second_function`).
    count : int
        Stage points per call, >= 1.
    n, npar : int
        States and parameters of the model.
    """

    def __init__(self, kernel: ca.Function, count: int, n: int, npar: int) -> None:
        self.buf, self.trigger = kernel.map(f"seconds_{count}", "serial", count, [2], []).buffer()
        self.t = np.zeros(count)
        self.x = np.zeros((count, n))          # column-major (n, count), as the map reads it
        self.p = np.zeros(npar)
        self.W = np.zeros((count, n, n))       # per point its transpose, column-major
        self.out = np.zeros((count, 2 + n + npar))
        for i, a in enumerate((self.t, self.x, self.p, self.W)):
            self.buf.set_arg(i, memoryview(a))
        self.buf.set_res(0, memoryview(self.out))

    def __call__(self, t: np.ndarray, x: np.ndarray, p: np.ndarray, W: np.ndarray) -> np.ndarray:
        """The gradients at the points (a fresh array)."""
        self.t[...] = t
        self.x[...] = x
        self.p[...] = p
        self.W[...] = np.swapaxes(W, 1, 2)
        self.trigger()
        return self.out.copy()


class ColumnStageBlocks(Buffered):
    """Stage blocks of a compiled all-columns stage kernel at ``count`` points, through
    numpy buffers: ``ev(t (count,), x (count, n), p)`` -> (count, n, 2 + n + nc), the
    parameter columns ``columns`` (None: all np) selected from the whole block.

    Parameters
    ----------
    kernel : casadi.Function
        (t, x, p) -> [f | df/dx | df/dp | df/dt]^T, (2 + n + np) x n.
    count : int
        Stage points per call, >= 1.
    n, npar : int
        States and parameters of the model.
    columns : tuple of int, optional
        Parameter indices (0..npar - 1) of the returned df/dp columns; None for all.
    """

    def __init__(self, kernel: ca.Function, count: int, n: int, npar: int,
                 columns: tuple[int, ...] | None) -> None:
        super().__init__(kernel.map(f"stages_{count}", "serial", count, [2], []), count, n, npar,
                         (count, n, 2 + n + npar))
        self.select = None if columns is None else \
            np.r_[0:1 + n, [1 + n + int(c) for c in columns], 1 + n + npar]

    def __call__(self, t: np.ndarray, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The blocks at the points (a fresh array)."""
        out = self.evaluate(t, x, p)
        return out.copy() if self.select is None else out[:, :, self.select]


@cache
def rod(variant: str = "printed", modes: int = 1) -> RodModel:
    """The shared rod model of a variant ("printed", "consistent", "galerkin", "exact")
    and a number of modes (1..12 with "galerkin", 1..8 with "exact", else 1)."""
    if variant != "exact":
        return RodModel(variant, modes)
    return exact_rod(modes)


@cache
def exact_rod(modes: int = 1, offset: float = 0.0, slider_force: SliderForce | None = None) -> ExactRodModel:
    """The shared reduced exact rod of N modes (1..8) with a pin offset e/L and a slider force
    (dimensionless, units rho A L^2 omega_1t^2), both compiled into its graph; not checked
    here (:class:`cranksynth.Design` checks them: |offset| < 1 - xi, the force below the
    Euler load 1/pi^2)."""
    cls = StagedExactRodModel if check_modes("exact", modes) >= STAGED_MIN_MODES else ExactRodModel
    return cls("exact", modes, float(offset), slider_force)
