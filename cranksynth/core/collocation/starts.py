"""The starts of a collocation solve: guesses and cold starts.

A guess from callables or from another orbit (:func:`guess_from_function`,
:func:`guess_from_orbit`); the cold starts of :func:`cranksynth.core.collocation.periodic_orbit`,
in the order it tries them: the model's own guess or rest (:func:`model_guess`,
:func:`zero_guess`), the homotopy from the model's ``cold_homotopy`` values
(:func:`homotopy`), the ramp in omega from speeds below and above (:func:`ramp`) and the
last period of a long simulation (:func:`simulation_guess`).
"""

from __future__ import annotations

import math

import numpy as np

from cranksynth.core import floquet
from cranksynth.core.collocation.newton import solve_collocation
from cranksynth.core.collocation.options import CollocationOptions
from cranksynth.core.collocation.result import PeriodicOrbit
from cranksynth.core.collocation.system import Linearization, System
from cranksynth.core.model import contract
from cranksynth.errors import ConvergenceError, ParameterError


def _nodes(system: System, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """Mesh times (N,) and stage times (N, m) of one period."""
    P = system.period(omega)
    tau = system.mesh.tau
    return P * tau, P * (tau[:, None] + system.c[None, :] * system.mesh.h[:, None])


def guess_from_function(system: System, omega: float, fun, dfun):
    """Mesh states and stages from callables x(t) and x'(t) (arrays (.., n))."""
    P = system.period(omega)
    t, ts = _nodes(system, omega)
    x = fun(t)
    K = P * dfun(ts.ravel()).reshape(system.ntst, -1)
    return x, K


def model_guess(system: System, cfg, omega: float):
    """The model's own guess (the rod: the linear response (4.24)); None if it has none."""
    p = np.asarray(cfg.vector(omega), float)
    t, ts = _nodes(system, omega)
    g = system.model.guess(p, omega, t)
    if g is None:
        return None
    x = g[0]
    K = system.period(omega) * system.model.guess(p, omega, ts.ravel())[1].reshape(system.ntst, -1)
    return np.asarray(x, float), K


def zero_guess(system: System):
    return np.zeros((system.ntst, system.n)), np.zeros((system.ntst, system.n * system.ncol))


def guess_from_orbit(system: System, orbit: PeriodicOrbit, omega: float):
    """Reuse an orbit as a guess (same mesh: as is; else interpolated)."""
    if orbit.k != system.k:
        raise ParameterError("guess", f"orbit with k={orbit.k}", f"an orbit with k={system.k}")
    if orbit.n != system.n:
        raise ParameterError("guess", f"orbit with {orbit.n} states", f"an orbit with {system.n} states")
    if (orbit.ntst == system.ntst and orbit.ncol == system.ncol
            and np.allclose(orbit.mesh_h, system.mesh.h)):
        return orbit.mesh_x[:-1].copy(), orbit.stages.reshape(orbit.ntst, -1).copy()
    # Different mesh: evaluate in phase (tau), so an orbit at
    # a neighbouring Omega maps onto the same forcing phase.
    scale = orbit.period / system.period(omega)

    def fun(t):
        return orbit.state(np.asarray(t) * scale)

    def dfun(t):
        # the derivative of the guess in the new time is the old one times scale
        return orbit.stage_rate(np.asarray(t) * scale) * scale

    return guess_from_function(system, omega, fun, dfun)


#: Forcing periods the simulation start integrates between its divergence checks.
SIMULATION_BLOCK = 10

#: Growth of the largest |output| over its first block that means the simulation
#: start diverges (a response building up from rest grows at most linearly).
SIMULATION_GROWTH = 1e3


def simulation_guess(system: System, cfg, omega: float, periods: int = 60):
    """The last period of a long simulation from the model's guess (or rest).

    Used where the other starts fail (near resonance at larger xi): the
    simulation settles on the stable response that a physical rod would show.
    It is checked every :data:`SIMULATION_BLOCK` periods and given up once
    the output passes the model's ``output_bound`` or grows
    :data:`SIMULATION_GROWTH` times beyond its first block: a diverging
    solution otherwise takes CVODES ever smaller steps (seconds) before it
    fails anyway.
    """
    from cranksynth.core.simulate import first_line, grid_integrator, state_at_nodes

    model = system.model
    p = np.asarray(cfg.vector(omega), float)
    g = model.guess(p, omega, np.zeros(1))
    x = np.zeros(system.n) if g is None else np.asarray(g[0][0], float)
    # the forcing's own period (two revolutions for a four-stroke slider force), so that
    # the simulation ends at a time where the orbit's phase starts
    Pf = 2 * math.pi * contract(model).forcing_revolutions / omega
    mu = getattr(cfg, "mu2", None)
    # Enough forcing periods for transients to decay by ~exp(-12) at rate mu2:
    # Newton then converges from there in a few iterations.
    rate = max(float(mu), 1e-3) if mu is not None else 0.02
    n_per = min(4000, max(periods, int(math.ceil(12.0 / rate / Pf))))
    F = grid_integrator(model, 1e-9, 1e-12, 100000, tuple(np.arange(4 * SIMULATION_BLOCK + 1) * (Pf / 4)))
    bound = contract(model).output_bound
    done, first = 0, 0.0
    while done < n_per:
        try:
            xs = np.asarray(F(x0=np.concatenate([x, [done * Pf]]), p=p)["xf"])[:system.n]
        except RuntimeError as exc:
            raise ConvergenceError(f"CVODES failed between {done} and "
                                   f"{done + SIMULATION_BLOCK} periods: {first_line(exc)}") from None
        done += SIMULATION_BLOCK
        x = xs[:, -1]
        peak = float(np.max(np.abs(model.output @ xs)))
        first = first or peak
        if not np.all(np.isfinite(xs)) or peak > bound or (first > 0 and peak > SIMULATION_GROWTH * first):
            raise ConvergenceError(f"diverges: max |output| {peak:.3g} in periods "
                                   f"{done - SIMULATION_BLOCK}..{done} (first {SIMULATION_BLOCK}: "
                                   f"{first:.3g}, the model's bound {bound:g})")
    t, ts = _nodes(system, omega)
    nodes = np.concatenate([t, ts.ravel()])
    states, rates = state_at_nodes(cfg, omega, x, done * Pf, nodes)
    N = system.ntst
    return states[:N], system.period(omega) * rates[N:].reshape(N, -1)


def _omega_tangent(system: System, lin: Linearization) -> tuple[np.ndarray, np.ndarray]:
    """d(x, K)/d omega at a converged solution (implicit function theorem on
    the condensed system: dx_j+1 = Phi_j dx_j + G_j d omega, dx_N = dx_0)."""
    g = lin.G[:, :, -1]
    Ps, q = floquet.affine_prefix(lin.Phi, g)
    dx0 = np.linalg.solve(np.eye(system.n) - Ps[-1], q[-1])
    dx = Ps[:-1] @ dx0 + q[:-1]
    dK = -(np.einsum("jab,jb->ja", lin.B, dx) + lin.E[:, :, -1])
    return dx, dK


#: Start speeds of the ramp, as factors of the target, per side: below it
#: first (the branch a run-up follows), then above (beyond a fold that bends
#: the branch back, the part above the fold is reached from higher speeds).
#: The second factor of a side is tried only if the first's start fails.
RAMP_SIDES = ((0.9, 0.7), (1.15, 1.5))

#: Largest relative change of the orbit the ramp's predictor may make in one step.
RAMP_CHANGE = 0.5


class _Side:
    """One side of the ramp: a converged orbit at w, marching to the target."""

    def __init__(self, x, K, lin, w: float, omega: float) -> None:
        self.x, self.K, self.lin, self.w = x, K, lin, w
        self.step = omega - w
        # a step this much smaller than the distance means a fold is in the way
        self.smallest = abs(omega - w) / 50.0
        self.failed = 0
        self.fold: tuple[float, float] | None = None
        self.alive = True

    def fold_ahead(self, lin: Linearization, w: float, omega: float) -> bool:
        """A fold between w and the target.  A real multiplier approaches +1
        at a fold, its distance d = 1 - lambda vanishing like the square root
        of the distance in omega, so d^2 extrapolates linearly to the fold.  (A
        complex pair must first become real: no fold is near while there is
        none.)"""
        mu = floquet.multipliers(floquet.monodromy(lin.Phi))
        real = mu.real[(np.abs(mu.imag) <= 1e-12 * np.abs(mu)) & (mu.real < 1.0)]
        d2 = float((1.0 - real.max()) ** 2) if real.size else math.inf
        ahead = False
        if self.fold is not None and d2 < self.fold[1]:
            w_f = w + d2 * (w - self.fold[0]) / (self.fold[1] - d2)
            ahead = (w_f - w) * (omega - w_f) > 0
        self.fold = (w, d2)
        return ahead


def ramp(system: System, cfg, omega: float, opts: CollocationOptions, max_solves: int = 40):
    """Natural continuation in omega to the target from speeds where the
    model's own start converges (its linear response is poor only near
    resonance), one from below and one from above, advanced in turn:
    tangent predictor, Newton corrector, step halved on failure and grown on
    success.  A side whose steps keep failing, or that sees a fold ahead,
    stops; below is the branch a run-up follows, above reaches the part of
    the branch beyond a fold that bends it back.  Returns the converged
    (x, K, lin, history, it).

    Raises
    ------
    ConvergenceError
        Neither side reaches the target within ``max_solves`` corrections.
    """
    solves = 0
    hist_all: list[float] = []
    sides = []
    for factors in RAMP_SIDES:
        for f in factors:
            w = omega * f
            try:
                x, K = model_guess(system, cfg, w) or zero_guess(system)
                x, K, lin, _, _ = solve_collocation(system, np.asarray(cfg.vector(w), float), x, K,
                                                    opts.tol, 12, min_damping=0.1, stall=3)
            except ConvergenceError as exc:
                hist_all.extend(exc.residuals)
                continue
            sides.append(_Side(x, K, lin, w, omega))
            break
    while solves < max_solves and any(sd.alive for sd in sides):
        for sd in sides:
            if not sd.alive:
                continue
            try:
                dx, dK = _omega_tangent(system, sd.lin)
            except np.linalg.LinAlgError:
                sd.alive = False
                continue
            # the predictor may change the orbit by a fraction of its size (a
            # longer step along a bending branch only costs a failed corrector)
            reach = RAMP_CHANGE * np.abs(sd.x).max() / max(np.abs(dx).max(), 1e-300)
            step = np.sign(sd.step) * min(abs(sd.step), reach)
            w_new = omega if abs(omega - sd.w) <= abs(step) else sd.w + step
            h = w_new - sd.w
            solves += 1
            try:
                # a corrector far off is abandoned early: the step is halved instead
                res = solve_collocation(system, np.asarray(cfg.vector(w_new), float), sd.x + h * dx,
                                        sd.K + h * dK, opts.tol, 8, min_damping=0.2, stall=2)
            except ConvergenceError as exc:
                hist_all.extend(exc.residuals)
                sd.step = 0.5 * h
                sd.failed += 1
                sd.alive = sd.failed < 5 and abs(sd.step) >= sd.smallest
                continue
            if w_new == omega:
                return res
            sd.x, sd.K, sd.lin = res[0], res[1], res[2]
            sd.alive = not sd.fold_ahead(sd.lin, w_new, omega)
            sd.w, sd.failed, sd.step = w_new, 0, 1.5 * h
    raise ConvergenceError(f"no ramp in Omega reached {omega:g} from below or above", solves, hist_all)


#: Most corrections the homotopy start spends between the model's easy values
#: and the configured ones.
HOMOTOPY_SOLVES = 30

#: The homotopy's first step, as a fraction of its (geometric) path; the step
#: grows 1.5 times on success and halves on failure down to 1/64 of the path.
HOMOTOPY_STEP = 1.0 / 3.0


def homotopy(system: System, cfg, omega: float, opts: CollocationOptions,
              max_solves: int = HOMOTOPY_SOLVES):
    """Natural continuation from the model's ``cold_homotopy`` values to the
    configured ones at fixed omega.

    The orbit at the easy values comes from the model's start (the ramp in
    omega where that fails); each homotopy parameter then moves along
    ``a (b / a)^s``, s from 0 to 1 (a geometric path: the distributed rod's
    axial stiffness grows as 1/eta^2), every corrector starting from the last
    converged orbit (the first iterations relax the stiff fields, which is
    what a tangent predictor would not save).  The mesh is the configured
    system's (a homotopy parameter must not change it).  Returns the
    converged (x, K, lin, history, it).

    Raises
    ------
    ConvergenceError
        The model has no homotopy, its easy values equal the configured ones,
        no orbit was found at the easy values, or the step fell below 1/64 of
        the path or ``max_solves`` corrections were spent; says where it stopped.
    """
    model = system.model
    target = np.asarray(cfg.vector(omega), float)
    easy = {name: float(value) for name, value in contract(model).cold_homotopy
            if float(value) != target[model.index(name)]}
    if not easy:
        raise ConvergenceError("the model has no homotopy from other parameter values", 0, [])
    start = cfg.replace(**easy)
    x, K = model_guess(system, start, omega) or zero_guess(system)
    try:
        x, K, *_ = solve_collocation(system, np.asarray(start.vector(omega), float), x, K, opts.tol, 12,
                                     min_damping=MODEL_START_DAMPING, stall=4)
    except ConvergenceError:
        try:
            x, K, *_ = ramp(system, start, omega, opts)
        except ConvergenceError as exc:
            raise ConvergenceError(f"the homotopy found no orbit at its start "
                                   f"{', '.join(f'{n}={v:g}' for n, v in easy.items())}: {exc.message}",
                                   exc.iterations, exc.residuals) from None
    index = [model.index(name) for name in easy]
    ends = [(easy[name], target[i]) for name, i in zip(easy, index, strict=True)]

    def point(s: float) -> np.ndarray:
        p = target.copy()
        for i, (a, b) in zip(index, ends, strict=True):
            p[i] = a * (b / a) ** s if a > 0.0 and b > 0.0 else a + s * (b - a)
        return p

    s, step, solves = 0.0, HOMOTOPY_STEP, 0
    history: list[float] = []
    while solves < max_solves and step >= 1.0 / 64.0:
        s_new = min(1.0, s + step)
        solves += 1
        try:
            res = solve_collocation(system, point(s_new), x, K, opts.tol, 12, min_damping=0.01, stall=3)
        except ConvergenceError as exc:
            history.extend(exc.residuals)
            step *= 0.5
            continue
        if s_new == 1.0:
            return res
        x, K, s, step = res[0], res[1], s_new, 1.5 * step
    where = ", ".join(f"{name}={v:.6g}" for name, v in zip(easy, point(s)[index], strict=True))
    raise ConvergenceError(f"the homotopy from {', '.join(f'{n}={v:g}' for n, v in easy.items())} "
                           f"stopped at {where}", solves, history)


#: The smallest Newton step fraction from the model's own start: a start that needs
#: shorter steps is far off (near a fold the linear response overshoots) and the ramp
#: reaches the orbit for less than the line search would spend there.
MODEL_START_DAMPING = 0.05
