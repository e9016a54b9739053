"""The distributed rod of chapter 2 as a toolkit model.

:mod:`cranksynth.rod.distributed` discretizes the chapter-2 rod (axial
displacement u, deflection v and bending angle theta of a viscoelastic
Timoshenko rod, the slider as the end condition) and validates it; this
module makes one discretization a :class:`~cranksynth.core.model.Model`, so
that every method of the toolkit runs on it: :func:`distributed_rod` returns
the shared model of a number of modes, and ``Design(..., eta=...)`` configures
it (``design.model``).

What the model adds to the discretization (docs/distributed.md, section 8):

* the parameter vector ``(S, xi, mu2, mu3, mu4, eta, alpha2, alpha3, offset, omega)``
  with omega last, and each parameter's domain;
* the structured stage evaluation (``stage_block_function``: per-node
  functions and constant matrices, compiled in seconds) instead of the flat
  expression graph, whose Jacobian takes minutes to compile;
* Radau IIA collocation: the rod's Kelvin-Voigt damping makes every mode above
  1/(2 mu2) (the axial and shear fields, the high flexural modes) overdamped,
  with decay rates up to 2 mu2 omega^2 ~ 5e6 for the default rod; Gauss points
  would give those modes multipliers near +1 (measured 0.9988 at degree 4,
  Omega = 1.5), Radau IIA gives ~0;
* the second-order structure ``q' = v(p) s`` of the state, which halves the
  stage elimination;
* a discretization chosen for the toolkit (:func:`shipped_discretization`):
  the first ``modes`` transverse (Timoshenko) and axial (bar with the end
  mass) frequencies within 1e-6 of their closed forms;
* outputs (mid-span deflection, modal amplitudes, deflection and curvature
  weights), a cold-start guess and the natural frequencies.
"""

from __future__ import annotations

import math
from functools import cache

import casadi as ca
import numpy as np
from numpy.polynomial import legendre as npleg

from cranksynth.core._compile import c_name
from cranksynth.core.model import Model, check_in_domain
from cranksynth.errors import ConvergenceError, ParameterError, check_finite, check_int
from cranksynth.rod import distributed as D
from cranksynth.rod.distributed_blocks import StageBlocks, StageSeconds
from cranksynth.rod.reduced_model import DOMAIN_WHY, MU2_MAX, OMEGA_MAX, XI_MAX
from cranksynth.rod.slider import SliderForce

#: Parameter order of the toolkit model (omega last, as every model has it).
#: ``offset`` is the piston-pin offset e/L (cranksynth.rod.slider for its sign).
PARAMETERS = ("S", "xi", "mu2", "mu3", "mu4", "eta", "alpha2", "alpha3", "offset", "omega")

#: Domain of each parameter: (lower, upper, lower open, upper open).
#: Largest shear flexibility E/(k' G).  An isotropic rod has 2 (1 + nu)/k': 3.06 for a steel
#: rectangle, about 10 for a thin-walled section (k' ~ 0.3); fibre composites along the
#: fibres reach E/G ~ 30-60.  Beyond, the rod is shear-soft (its buckling load and first
#: frequency fall by 1 + pi^2 eta^2 alpha2) and its orbits are not found: at eta = 0.02,
#: Omega = 1.5 the orbit is found at once at alpha2 = 100, fails after a long search at 300
#: and does not finish at 1000 (docs/limitations.md, Input limits).
ALPHA2_MAX = 100.0

#: Largest rotary inertia J/(rho I): 1 for a homogeneous section, a few for a layered one.
#: At eta = 0.02, Omega = 1.5 the orbit is found at alpha3 = 1000; at 1e4 Newton stalls at a
#: residual of 2e-10 (rounding) and the fallback starts search long without an orbit
#: (docs/limitations.md, Input limits).
ALPHA3_MAX = 100.0

#: The bounds on xi and mu2 are the reduced rods' (:data:`.rod.XI_MAX`, :data:`.rod.MU2_MAX`
#: say why); Omega's too: the discretization resolves at most 8 flexural modes (frequency
#: ratios up to about 64), so 1000 is far above anything it answers.
DOMAINS = {"S": (0.0, math.inf, False, True), "xi": (0.0, XI_MAX, True, False),
           "mu2": (0.0, MU2_MAX, False, False), "mu3": (0.0, math.inf, False, True),
           "mu4": (0.0, math.inf, False, True), "eta": (0.0, D.ETA_MAX, True, False),
           "alpha2": (0.0, ALPHA2_MAX, True, False), "alpha3": (0.0, ALPHA3_MAX, True, False),
           "offset": (-1.0, 1.0, True, True), "omega": (0.0, OMEGA_MAX, True, False)}

#: The default rod: 0.5 m of steel, a 20 x 4 mm section bending about its weak
#: axis (eta = 0.004 / sqrt(12) / 0.5), a 5 mm crank and a 157 g slider
#: (S = 0.5), steel's shear flexibility E/(k' G) = 2.6 / 0.8497 (nu = 0.3,
#: rectangle), alpha3 = 1 (uniform rod), mu2 = 0.02.
DEFAULTS = {"S": 0.5, "xi": 0.01, "mu2": 0.02, "mu3": 0.0, "mu4": 0.0, "eta": 0.004 / math.sqrt(12.0) / 0.5,
            "alpha2": 2.6 * (12.0 + 3.3) / 13.0, "alpha3": 1.0, "offset": 0.0, "omega": 1.0}

#: Most flexural modes of the toolkit model (the stage blocks grow as modes^2).
MAX_MODES = 8

# the order in which rod.distributed's functions take the parameters
_INTERNAL = tuple(PARAMETERS.index(k) for k in D.PARAMETERS)


def check_parameter(name: str, value: object) -> float:
    """A parameter value of the distributed rod as a float, or ParameterError
    naming it with its domain (:data:`DOMAINS`)."""
    if name not in DOMAINS:
        raise ParameterError("parameter", name, f"one of {', '.join(PARAMETERS)}")
    why = {**DOMAIN_WHY, "omega": "the discretization resolves at most 8 flexural modes",
           "eta": "eta = sqrt(I/A)/L is the slenderness of a rod",
           "alpha2": "alpha2 = E/(k' G), the shear flexibility (3.06 for steel; beyond 100 the rod is "
                     "shear-soft and its orbits are not found)",
           "alpha3": "alpha3 = J/(rho I), the rotary inertia (1 for a uniform rod; beyond 100 no section)",
           "offset": "the piston-pin offset e/L; the crank turns only if |e/L| + xi < 1"}.get(name, "")
    return check_in_domain(name, value, DOMAINS[name], why)


def shipped_degree(modes: int) -> tuple[int, int]:
    """(degree, axial_degree) of the toolkit's discretization for ``modes`` modes.

    Both are :func:`~cranksynth.rod.distributed.default_degree`, 2 modes + 8
    (10 for one mode, n = 58 states): the forced response needs it, not only
    the frequencies.  For case 5 with eta = 0.01 the first harmonic of q_1
    against degree 12 is off by 3.5e-13 (Omega = 0.5) and 1.1e-9 (Omega = 1.5)
    at degree 10, 1.0e-11 and 1.1e-8 at 9, 6.3e-10 and 5.5e-7 at 8, and
    1.9e-6 and 1.2e-4 at degree 6 although degree 6 puts the first frequencies
    within 1e-7 of their closed forms: the axial field's forced (foreshortening)
    response needs the axial degree (docs/distributed.md section 8).
    """
    modes = check_int("modes", modes, 1, MAX_MODES)
    deg = D.default_degree(modes)
    return deg, deg


def shipped_discretization(modes: int) -> D.Discretization:
    """The :class:`~cranksynth.rod.distributed.Discretization` of :func:`shipped_degree`."""
    deg, ax = shipped_degree(modes)
    return D.discretization(int(modes), deg, ax)


class DistributedRodModel(Model):
    """The discretized chapter-2 rod as a model (use :func:`distributed_rod`).

    State ``x = (q, s)``: the coordinates ``q = (delta, a, b, g)`` of
    :mod:`cranksynth.rod.distributed` (n_dof of them) and their scaled
    velocities; ``n = 2 n_dof`` (58 for one mode).

    Attributes
    ----------
    disc : Discretization
    modes : int
    output : (n,) ndarray
        The mid-span deflection v(1/2, t) over L from the interior functions
        (see :meth:`deflection_weights` for what is left out).
    output_rate : (n,) ndarray
        Its rate.
    slider_force : SliderForce or None
        The slider force F(Omega t) the rod carries, in units of rho A L^2 omega_1t^2
        (:mod:`cranksynth.rod.slider`), part of the model (its table is built
        into the compiled functions); None: none.
    """

    collocation_scheme = "radau"
    #: The automatic mesh follows the period (h_max), not the rates of the
    #: linearization: resolving the second flexural mode's multiplier to 1e-9
    #: would take 2-4x the intervals (the axial and shear modes map to ~0 at
    #: Radau points and ask nothing) and more than double a response's time
    #: (docs/limitations.md); ``CollocationOptions(resolve_modes=True)`` asks for it.
    mesh_resolves_modes = False
    output_bound = 1.0             # a mid-span deflection of one rod length: diverged
    periodic_forcing = True        # the crank enters through Omega t only
    #: From a tangent predictor the first Newton iteration of a continuation
    #: step only relaxes the stiff axial and shear fields (predictor residual
    #: ~1 to 10, after it ~1e-3, then quadratic): the step control does not
    #: count it.
    relaxation_iterations = 2
    #: At eta = 0.02 Newton converges from the linear response even at the
    #: primary resonance (S = 1.5, xi = 0.02, mu2 = 0.01, Omega = 1: two
    #: iterations); at eta = 0.0025 the stiff axial field makes it crawl from
    #: there (residual 2e2 after 25 iterations at Omega = 0.5), while a
    #: continuation in eta from 0.02 takes about five corrections of five
    #: iterations each.
    cold_homotopy = (("eta", 0.02),)

    def __init__(self, disc: D.Discretization, shear_damping: bool = True,
                 slider_force: SliderForce | None = None) -> None:
        self.disc = disc
        self.modes = disc.modes
        self.shear_damping = bool(shear_damping)
        self.slider_force = slider_force
        # a four-stroke (720 deg) table repeats every two revolutions: so do the orbits
        self.forcing_revolutions = 1 if slider_force is None else slider_force.revolutions
        shipped = shipped_discretization(disc.modes)
        tag = "" if disc == shipped else f"-p{disc.degree}a{disc.axial_degree}q{disc.quadrature}"
        if slider_force is not None:
            # the table is part of the compiled graph: its own name (the disk cache keys on the graph)
            tag += f"-force{abs(hash(slider_force)) % 10**8:08d}"
        self.name = f"rod-distributed-{disc.modes}{tag}" + ("" if shear_damping else "-nosheardamping")
        self.n = disc.n_state
        self.position_states = disc.n_dof
        self.parameter_names = PARAMETERS
        self.defaults = dict(DEFAULTS)
        sl = D.layout(disc)
        self._layout = sl
        names = (["delta"] + [f"a{k}" for k in range(2, disc.axial_degree + 1)]
                 + [f"b{k}" for k in range(2, disc.degree + 1)] + [f"g{m}" for m in range(disc.degree)])
        self.state_names = tuple(names) + tuple(f"{k}_dot" for k in names)
        self.output = self.deflection_weights(0.5)[0]
        self.output_rate = np.roll(self.output, disc.n_dof)

    # -- the contract ------------------------------------------------------------

    def internal(self, p):
        """The parameter vector reordered for :mod:`cranksynth.rod.distributed` (omega 6th)."""
        return p[list(_INTERNAL)] if isinstance(p, np.ndarray) else ca.vertcat(*[p[i] for i in _INTERNAL])

    def expression(self, t: ca.SX, x: ca.SX, p: ca.SX) -> ca.SX:
        pd = {k: p[i] for i, k in enumerate(PARAMETERS)}
        return D.equations(t, x, pd, self.disc, shear_damping=self.shear_damping, force=self.slider_force)

    def stage_block_function(self, columns: tuple[int, ...] | None = None) -> ca.Function:
        """The structured stage evaluation
        (:func:`~cranksynth.rod.distributed.stage_block_function`)."""
        tag = "" if columns is None else "_p" + "_".join(map(str, columns))
        name = "stage_" + c_name(self.name) + tag
        return D.stage_block_function(self.disc, PARAMETERS, self.shear_damping, columns, name,
                                      self.slider_force)

    def stage_block_evaluator(self, count: int, columns: tuple[int, ...] | None = None) -> StageBlocks:
        """The blocks of :meth:`stage_block_function` at ``count`` stage points at once,
        their force Jacobians assembled by BLAS (:class:`~cranksynth.rod.distributed_blocks.StageBlocks`)."""
        tag = "" if columns is None else "_p" + "_".join(map(str, columns))
        name = "parts_" + c_name(self.name) + tag
        return StageBlocks(self.disc, PARAMETERS, self.shear_damping, columns, count, name, self.slider_force)

    def stage_second_evaluator(self, count: int) -> StageSeconds:
        """The gradients of weighted stage Jacobians ``W : df/dx`` at ``count`` points
        (:class:`~cranksynth.rod.distributed_blocks.StageSeconds`: the second derivatives of
        :mod:`cranksynth.core.sensitivity` from the node functions, assembled by BLAS)."""
        # the stage blocks with the fewest parameter columns (a frequency response's: omega)
        blocks = self.stage_block_evaluator(count, (self.np - 1,))
        return StageSeconds(blocks, "second_" + c_name(self.name))

    def stage_value_function(self) -> ca.Function:
        """The right-hand side alone, structured as the stage block
        (:func:`~cranksynth.rod.distributed.stage_value_function`)."""
        name = "value_" + c_name(self.name)
        return D.stage_value_function(self.disc, PARAMETERS, self.shear_damping, name, self.slider_force)

    def check_value(self, name: str, value: object) -> float:
        return check_parameter(name, value)

    def domain(self, name: str) -> tuple[float, float, bool, bool]:
        self.index(name)
        return DOMAINS[name]

    def arclength_weights(self, values) -> np.ndarray:
        """Weights of the states in the continuation's arclength (AUTO's THU).

        They turn the coordinates into physical displacements over L: u =
        eta^2 (delta, a) coefficients, v = b coefficients, the shear angle
        alpha2 eta^2 g, and the velocities likewise (the stored axial and shear
        velocities are scaled by tau_a and tau_g).  Unweighted, the axial
        coordinates (the foreshortening v_x^2 / (2 eta^2), about 50) would be
        the arclength and the branch would crawl where v grows fastest.
        """
        v = np.asarray(values, float)
        eta2 = v[PARAMETERS.index("eta")] ** 2
        a2e = v[PARAMETERS.index("alpha2")] * eta2
        sl = self._layout
        w = np.ones(self.disc.n_dof)
        w[sl["axial"]] = eta2
        w[sl["g"]] = a2e
        return np.concatenate([w, w * _velocity(self, v)])

    # -- outputs -----------------------------------------------------------------

    def deflection_weights(self, x: float | np.ndarray, derivative: int = 0,
                           values: np.ndarray | None = None) -> np.ndarray:
        """Weights W (len(x), n) of the transverse deflection along the rod.

        ``(W @ state)_i`` is, for ``derivative`` 0, 1, 2: the deflection
        v(x_i)/L, the slope v_x, and the curvature.  The curvature is the
        Timoshenko one, theta_x = v_xx - alpha2 eta^2 g_x (the bending moment is
        E I theta_x / L, the bending stress E c theta_x / L at the fibre
        distance c) when ``values`` (the parameter vector, for eta and alpha2)
        is given, else v_xx (they differ by the shear term, about
        alpha2 (n pi eta)^2 relative: 1.6e-4 for mode 1 of the default rod).

        Left out: the slider's share -eta^2 sin(phi(t)) delta e_v(x) of v,
        which tilts the frame (v(1) = -u(1) tan phi); it is O(eta^2 xi) times
        the axial displacement (about 1e-7 of the deflection for the default
        rod; ``rod.distributed.fields`` includes it).
        """
        d = check_int("derivative", derivative, 0, 2)
        xs = np.atleast_1d(np.asarray(x, float))
        if xs.ndim != 1 or np.any(~np.isfinite(xs)) or np.any(xs < 0) or np.any(xs > 1):
            raise ParameterError("x", x, "positions in [0, 1]")
        b = self.disc.basis.at(xs)
        sl = self._layout
        W = np.zeros((xs.size, self.n))
        W[:, sl["b"]] = (b["Lv"], b["dLv"], b["d2Lv"])[d].T
        if d == 2 and values is not None:
            v = np.asarray(values, float)
            W[:, sl["g"]] = -v[PARAMETERS.index("alpha2")] * v[PARAMETERS.index("eta")] ** 2 * b["dP"].T
        return W

    def shape_weights(self, x: float | np.ndarray, derivative: int = 0) -> np.ndarray:
        """The shape contract of :mod:`cranksynth.rod.stress` and ``orbit.deflection``: the weights of
        v(x)/L, its slope v_x and v_xx (``derivative`` 0, 1, 2) at positions x in [0, 1]
        (:meth:`deflection_weights` without parameter values).  The bending curvature of
        the Timoshenko rod is :meth:`curvature_weights`."""
        return self.deflection_weights(x, derivative)

    def curvature_weights(self, x: float | np.ndarray, values) -> np.ndarray:
        """Weights W (len(x), n) of the bending curvature theta_x (times L) at positions x.

        The bending moment is E I theta_x / L and the bending stress E c theta_x / L
        (M = -E I theta_x, eq. 2.17: the curvature of the rotation field, not v_xx; they
        differ by the shear term alpha2 eta^2 g_x).  ``values`` is the parameter vector
        (``design.vector(omega)``: eta and alpha2 enter).
        """
        return self.deflection_weights(x, 2, np.asarray(values, float))

    #: :meth:`axial_force` needs no rates (the strain rate comes from the velocity states).
    axial_force_rates = False

    def axial_force(self, t, states, rates, p, x) -> np.ndarray:
        """The axial force N(x, t) / (rho A L^2 omega_1t^2), tension positive: (len(t), len(x)).

        The model's own constitutive law N = E A (e0 + 2 mu2 e0_t) (eq. 2.16, Kelvin-Voigt
        part included) with its exact strain of the median line e0 = sqrt((1 + u_x)^2 +
        v_x^2) - 1 (docs/distributed.md 2.1; the slider's elastic displacement in u and v
        included), the force along the deformed median line.  In these units it is
        (e0 + 2 mu2 e0_t) / (pi^4 eta^2) (E A = rho A L^2 omega_1t^2 / (pi^4 eta^2)).
        ``rates`` is not used (the strain rate is the derivative along the velocity
        states); ``p`` is the parameter vector of :data:`PARAMETERS`.
        """
        t = np.atleast_1d(np.asarray(t, float)).ravel()
        X = np.atleast_2d(np.asarray(states, float))
        if X.shape != (t.size, self.n):
            raise ParameterError("states", f"array of shape {X.shape}", f"({t.size}, {self.n})")
        xs = tuple(float(v) for v in np.atleast_1d(np.asarray(x, float)).ravel())
        fun = D.field_function(self.disc, xs, self.shear_damping).map(t.size, "serial")
        pin = self.internal(np.asarray(p, float))
        out = fun(t[None, :], X.T, np.repeat(pin[:, None], t.size, axis=1))
        return np.asarray(out[4]).T / math.pi**4

    def mode_weights(self, mode: int) -> np.ndarray:
        """Weights of the modal amplitude q_mode = 2 int_0^1 v(x) sin(mode pi x) dx
        (what the single- and N-mode models call q_mode; mode 1..degree)."""
        j = check_int("mode", mode, 1, self.disc.degree)
        t, wt = npleg.leggauss(max(96, 4 * self.disc.degree))
        xs, w = 0.5 * (t + 1.0), 0.5 * wt
        return (2.0 * w * np.sin(j * math.pi * xs)) @ self.deflection_weights(xs)

    # -- cold starts ---------------------------------------------------------------

    def guess(self, values: np.ndarray, omega: float, t: np.ndarray):
        """The linear response about the undeformed rod, by harmonic balance.

        The right-hand side at x = 0 (the rigid-body inertia loads) is
        expanded in harmonics k Omega, k <= 4, and each is passed through the
        crank-angle-averaged linearization A0: ``x_k = (i k Omega - A0)^-1 f_k``.
        Exact for the linear part up to the O(xi) modulation of A(t); Newton
        converges from it wherever the response is not near a resonance.  With a
        slider force the linearization is taken about the mean compressed state
        instead (the averaged static response to the mean load), where the
        compression's geometric stiffness is: about the undeformed rod the guess
        would miss the beam-column factor 1/(1 - F/F_cr) of the transverse response.
        """
        t = np.asarray(t, float)
        v = np.asarray(values, float)
        x0 = None
        if self.slider_force is not None:
            A0, fk = self._averaged(v, float(omega), kmax=0)
            x0 = np.linalg.solve(-A0, fk[0].real)
        A0, fk = self._averaged(v, float(omega), kmax=4, x0=x0)
        x = np.zeros((t.size, self.n)) if x0 is None else np.repeat(x0[None, :], t.size, axis=0)
        xd = np.zeros((t.size, self.n))
        for k, f in enumerate(fk):
            if k == 0:
                X = np.linalg.solve(-A0, f.real)
                x += X[None, :]
                continue
            X = np.linalg.solve(1j * k * omega * np.eye(self.n) - A0, f)
            e = np.exp(1j * k * omega * t)[:, None]
            x += 2.0 * (e * X[None, :]).real
            xd += 2.0 * (1j * k * omega * e * X[None, :]).real
        return x, xd

    def _averaged(self, values: np.ndarray, omega: float, kmax: int, x0: np.ndarray | None = None,
                  samples: int = 32):
        """The linearization A(t) at x0 (0) averaged over a crank period, and the
        complex harmonics f_k (k = 0..kmax) of f(t, x0) (f(t) = sum f_k e^{ik Omega t} + cc)."""
        fun = _numeric_stage(self)
        p = np.concatenate([values[:-1], [omega]]) if values.size == self.np else np.append(values, omega)
        T = 2 * math.pi / omega
        ts = T * np.arange(samples) / samples
        x0 = np.zeros(self.n) if x0 is None else x0
        blk = np.asarray(fun.map(samples)(ts[None, :], np.repeat(x0[:, None], samples, 1), p))
        blk = blk.reshape(-1, samples, self.n)                  # (W, samples, n)
        f = blk[0]                                                # (samples, n)
        A = blk[1:1 + self.n].transpose(1, 2, 0)                  # (samples, n, n): A[s, i, j] = df_i/dx_j
        F = np.fft.fft(f, axis=0) / samples
        return A.mean(axis=0), [F[k] for k in range(kmax + 1)]

    # -- natural frequencies ---------------------------------------------------------

    def natural_frequencies(self, values, omega: float = 0.0, kind: str = "all",
                            crank_angle_deg: float | None = None) -> np.ndarray:
        """Natural frequencies of the rod in units of omega_1t, sorted ascending.

        The eigenvalues +-i w of the linearization about the undeformed rod
        averaged over a crank revolution (at rest for ``omega`` = 0), with the
        dissipation (mu2, mu3, mu4) set to zero.  A rod with a slider force is
        linearized about its static state at rest under a constant end force
        instead (:meth:`preloaded_state`): the force's cycle mean, or its value
        at ``crank_angle_deg``; the compression's geometric stiffness lowers
        the bending frequencies, towards zero at the buckling load (the
        pinned-pinned beam-column: w_n^2 = w_n0^2 (1 - P/(n^2 P_E))).  Each
        eigenvector is classified
        as transverse or axial by the share of its kinetic energy in the
        transverse (b, g) and axial (delta, a) coordinates.  At rest the two
        decouple exactly (pinned-pinned Timoshenko frequencies, and the bar
        with the end mass S: beta tan beta = 1/S, w = beta/(pi^2 eta)); at
        speed the Coriolis coupling mixes them at O(xi Omega).

        Parameters
        ----------
        values : Design, Configured, array_like or mapping
            The configured rod (``Design(..., eta=...)``), its parameter vector
            (as ``system.vector(omega)``, omega ignored) or a mapping of the
            design parameters.
        omega : float
            Crank speed ratio Omega >= 0 of the averaging (0: at rest).
        kind : {"all", "transverse", "axial"}
            ``"transverse"``: the first ``modes`` transverse frequencies;
            ``"axial"``: the first ``modes`` axial ones; ``"all"``: both, merged.
        crank_angle_deg : float, optional
            Only for a rod with a slider force: the preload is the force at
            this crank angle [deg, any real, taken modulo the table's period]
            instead of its cycle mean (None, the default).

        Returns
        -------
        ndarray

        Raises
        ------
        ParameterError
            Bad values or kind; a discretization that does not resolve
            ``modes`` frequencies of a kind; ``crank_angle_deg`` without a
            slider force or not finite.
        ConvergenceError
            The static state under the preload was not found (see
            :meth:`preloaded_state`).
        """
        if kind not in ("all", "transverse", "axial"):
            raise ParameterError("kind", kind, "'all', 'transverse' or 'axial'")
        om = check_finite("omega", omega)
        if om < 0:
            raise ParameterError("omega", omega, ">= 0")
        v = self._vector(values)
        if self.slider_force is None:
            if crank_angle_deg is not None:
                raise ParameterError("crank_angle_deg", crank_angle_deg,
                                     "None for a rod without a slider force",
                                     "the angle picks the slider force's preload")
            x0 = np.zeros(self.n)
        else:
            x0 = self.preloaded_state(v, crank_angle_deg)
        for i in (PARAMETERS.index(k) for k in ("mu2", "mu3", "mu4")):
            v[i] = 0.0
        if om == 0.0:
            v[PARAMETERS.index("xi")] = 0.0
            # at xi = 0 the only time dependence is the force, which does not depend on the
            # state: the Jacobian at t = 0 is the rod's at rest
            blk = np.asarray(_numeric_stage(self)(0.0, x0, np.append(v[:-1], 0.0)))
            A = blk[1:1 + self.n].T
        else:
            A, _ = self._averaged(v, om, 0, x0=x0)
        lam, vec = np.linalg.eig(A)
        keep = lam.imag > 1e-9 * np.abs(lam)
        lam, vec = lam[keep], vec[:, keep]
        d = self.disc.n_dof
        sl = self._layout
        M = _mass(self, v)
        speed = vec[d:] * _velocity(self, v)[:, None]            # q' of each mode
        ax = np.arange(d)[sl["axial"]]
        tr = np.arange(d)[sl["transverse"]]
        e_ax = np.real(np.einsum("im,ij,jm->m", speed[ax].conj(), M[np.ix_(ax, ax)], speed[ax]))
        e_tr = np.real(np.einsum("im,ij,jm->m", speed[tr].conj(), M[np.ix_(tr, tr)], speed[tr]))
        w = lam.imag
        out = []
        for k, share in (("transverse", e_tr > e_ax), ("axial", e_ax >= e_tr)):
            if kind not in (k, "all"):
                continue
            wk = np.sort(w[share])
            if wk.size < self.modes:
                raise ParameterError("modes", self.modes, f"<= {wk.size} {k} frequencies for {self.disc}",
                                     "the discretization is too coarse for the requested modes")
            out.append(wk[:self.modes])
        return np.sort(np.concatenate(out))

    def preloaded_state(self, values, crank_angle_deg: float | None = None) -> np.ndarray:
        """The rod's static state at rest under a constant slider force (its preload).

        The force is the slider force's cycle mean (:meth:`SliderForce.mean`) or, with
        ``crank_angle_deg``, its value there.  At rest (xi = 0, no dissipation) the
        mechanism does not move and the force is the only time dependence of the
        equations, so the state under the constant force F0 is that under the table at
        a crank angle theta* where the table's spline equals F0
        (:meth:`SliderForce.angle_of`; theta* is the crank angle itself for
        ``crank_angle_deg``), found by Newton on the stage block at t = theta*, Omega = 1.

        Parameters
        ----------
        values : Design, Configured, array_like or mapping
            As for :meth:`natural_frequencies`.
        crank_angle_deg : float, optional
            The crank angle [deg] of the preload; None: the cycle mean.

        Returns
        -------
        (n,) ndarray
            The compressed, straight rod (the transverse coordinates stay 0).

        Raises
        ------
        ParameterError
            A rod without a slider force; ``crank_angle_deg`` not finite.
        ConvergenceError
            Newton did not reach a residual of 1e-10 in 20 iterations.
        """
        f = self.slider_force
        if f is None:
            raise ParameterError("slider_force", None, "a SliderForce", "the preload is the slider force's")
        v = self._vector(values)
        for k in ("xi", "mu2", "mu3", "mu4"):
            v[PARAMETERS.index(k)] = 0.0
        v[-1] = 1.0
        if crank_angle_deg is None:
            theta = f.angle_of(f.mean())
        else:
            theta = math.radians(check_finite("crank_angle_deg", crank_angle_deg))
        fun = _numeric_stage(self)
        x = np.zeros(self.n)
        history = []
        for _ in range(20):
            blk = np.asarray(fun(theta, x, v))
            history.append(float(np.max(np.abs(blk[0]))))
            dx = np.linalg.solve(blk[1:1 + self.n].T, blk[0])
            x = x - dx
            # the rates are small numbers (the force enters as pi^4 eta^2 F): converged when
            # the Newton step is at the state's rounding level
            if np.max(np.abs(dx)) <= 1e-12 * max(np.max(np.abs(x)), 1e-300):
                return x
        raise ConvergenceError(f"the static state under the slider force's preload was not found "
                               f"(Newton step {np.max(np.abs(dx)):.3g} of a state {np.max(np.abs(x)):.3g} "
                               f"after 20 iterations)", len(history), tuple(history))

    def _vector(self, values) -> np.ndarray:
        if callable(getattr(values, "vector", None)):
            # a configured system of this model (cranksynth.natural_frequencies passes the design)
            if values.model is not self:
                raise ParameterError("design", values.label(), f"a configuration of {self.name}")
            return np.asarray(values.vector(1.0), float)
        if isinstance(values, dict):
            v = np.array([self.check_value(k, values.get(k, self.defaults[k])) for k in PARAMETERS])
        else:
            v = np.array(values, float).ravel()
            if v.size == self.np - 1:
                v = np.append(v, 1.0)
            if v.size != self.np:
                raise ParameterError("values", f"{v.size} numbers", f"{self.np - 1} design parameters")
            for k, val in zip(PARAMETERS[:-1], v[:-1], strict=True):
                self.check_value(k, val)
        return v.astype(float)

    def __reduce__(self):
        return (_rebuild, (self.disc.modes, self.disc.degree, self.disc.axial_degree, self.disc.quadrature,
                           self.shear_damping, self.slider_force))


def _rebuild(modes, degree, axial_degree, quadrature, shear_damping, slider_force=None):
    return distributed_rod(modes, degree=degree, axial_degree=axial_degree, quadrature=quadrature,
                           shear_damping=shear_damping, slider_force=slider_force)


@cache
def _numeric_stage(model: DistributedRodModel) -> ca.Function:
    """The uncompiled stage block (for the few evaluations of guesses and frequencies)."""
    return model.stage_block_function(None)


def _mass(model: DistributedRodModel, v: np.ndarray) -> np.ndarray:
    t = ca.SX.sym("t")
    pv = ca.SX.sym("p", len(PARAMETERS))
    pd = {k: pv[i] for i, k in enumerate(PARAMETERS)}
    return np.array(ca.Function("M", [t, pv], [D.mass_matrix(model.disc, t, pd)])(0.0, v))


def _velocity(model: DistributedRodModel, v: np.ndarray) -> np.ndarray:
    return np.array(D.velocity_function(model.disc, PARAMETERS)(v)[0]).ravel()


@cache
def _cached(modes: int, degree: int, axial_degree: int, quadrature: int,
            shear_damping: bool, slider_force: SliderForce | None = None) -> DistributedRodModel:
    return DistributedRodModel(D.discretization(modes, degree, axial_degree, quadrature), shear_damping,
                               slider_force)


def distributed_rod(modes: int = 1, *, degree: int | None = None, axial_degree: int | None = None,
                    quadrature: int | None = None, shear_damping: bool = True,
                    slider_force: SliderForce | None = None) -> DistributedRodModel:
    """The shared distributed-rod model for ``modes`` flexural modes.

    Parameters
    ----------
    modes : int
        Flexural modes to resolve, 1..8.
    degree, axial_degree, quadrature : int, optional
        The discretization (defaults: :func:`shipped_degree`; quadrature
        ceil(1.5 degree) + 4 Gauss points).  Bounds as in
        :class:`~cranksynth.rod.distributed.Discretization`: a degree below
        2 modes + 2 is too coarse for the modes (ParameterError naming it).
    shear_damping : bool
        Kelvin-Voigt damping of the shear strain too (default; docs/distributed.md
        departure 4).  Without it the uniform-shear mode is undamped.
    slider_force : SliderForce, optional
        A gas or process force on the slider over one revolution, in units of
        rho A L^2 omega_1t^2 (:mod:`cranksynth.rod.slider`); each table is its
        own model (the table is built into the compiled functions).

    Returns
    -------
    DistributedRodModel
        One object per discretization: every design of it shares the compiled functions.

    Examples
    --------
    >>> import cranksynth as cs
    >>> m = cs.models.distributed_rod(1)
    >>> m.n, m.parameter_names[-1]
    (58, 'omega')
    """
    modes = check_int("modes", modes, 1, MAX_MODES)
    deg0, ax0 = shipped_degree(modes)
    deg = deg0 if degree is None else degree
    ax = (ax0 if degree is None else min(ax0, deg)) if axial_degree is None else axial_degree
    disc = D.discretization(modes, deg, ax, quadrature)
    if slider_force is not None and not isinstance(slider_force, SliderForce):
        raise ParameterError("slider_force", type(slider_force).__name__, "a SliderForce or None")
    return _cached(disc.modes, disc.degree, disc.axial_degree, disc.quadrature, bool(shear_damping),
                   slider_force)


__all__ = ["ALPHA2_MAX", "ALPHA3_MAX", "DEFAULTS", "DOMAINS", "MAX_MODES", "PARAMETERS",
           "DistributedRodModel", "check_parameter", "distributed_rod",
           "shipped_degree", "shipped_discretization"]
