"""The period-1 state a rod settles to from rest, by simulation and shooting (not a test module).

The reference of the cold-solve checks (tests/test_cold_start.py,
bench/cold_solves.py).  Independent of the collocation: CVODES integrates
the model's right-hand side from the straight rod at rest (q = q' = 0 at
t = 0) for ``settle_time`` (the slowest mode's transient decays as
exp(-mu2 t): 8 / mu2 leaves about 3e-4 of it), and single shooting polishes
the end state to the fixed point of the period map, with the monodromy
from the variational equations integrated alongside (CVODES, rtol 1e-12),
so its Floquet multipliers decide the stability.  The simulated state
counts as settled on that fixed point when the fixed point is stable and
the simulation's end state lies within ``SETTLED`` of it (max-norm over
max |x|); a simulation that has not yet come that close, or whose state still
moves, is continued (up to :data:`ROUNDS` settle times).  Anything else (a period-2 or chaotic
response, a shooting Newton that does not converge, an unstable fixed point)
is "no stable period-1 state" (:attr:`Rest.state` is None).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

#: Distance of the simulation's end state from the shooting fixed point (relative to max |x|)
#: within which the simulation counts as settled on it.
SETTLED = 1e-3

#: Settle times (8 / mu2 each) the simulation may take: from rest the rod can wander for
#: hundreds of periods before it settles (xi 0.1, S 0.5, Omega 0.9: 400 periods), and a
#: multiplier near 1 makes the last approach slow (|mu| 0.99 at N = 5, Omega 3.5).
ROUNDS = 8

#: Change of the state over the simulation's last period (relative to max |x|) above which it
#: is not near a period-1 state.
MOVING = 1e-2

#: Samples of one period in which max |v| is taken (with a parabola through the largest three:
#: the sampling error is below 1e-9 of max |v|).
SAMPLES = 4000


@dataclass(frozen=True)
class PeriodOne:
    """A stable period-1 state: x at t = 0 (mod the period), its multipliers, max |v|."""

    x0: np.ndarray
    multipliers: np.ndarray
    amplitude: float


@dataclass(frozen=True)
class Rest:
    """What a simulation from rest settles to: ``state`` (None: no stable period-1 state) and why."""

    state: PeriodOne | None
    why: str
    periods: int


#: Periods one call of the simulation integrator spans (its outputs: each period's end).
BLOCK = 10


@cache
def _integrators(model):
    """CVODES of the model in the time s = (t - t0) / T, t carried as a state: the simulation
    (rtol 1e-9, outputs at the ends of :data:`BLOCK` periods; it only has to bring the state
    into the fixed point's basin), the variational equations for shooting and the dense
    period for max |v| (both rtol 1e-12)."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", model.n), ca.SX.sym("p", model.np)
    tau, T = ca.SX.sym("tau"), ca.SX.sym("T")
    f = ca.substitute(model.expression(t, x, p), t, tau)
    ode = {"x": ca.vertcat(x, tau), "p": ca.vertcat(p, T), "ode": ca.vertcat(T * f, T)}

    def opts(rtol):
        # Adams with functional iteration: the rods' ODEs are not stiff at these mode counts, and
        # it needs no Jacobian (BDF's Newton solves cost more than the steps)
        return {"abstol": 1e-14, "reltol": rtol, "max_num_steps": 1000000,
                "linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional",
                "disable_internal_warnings": True, "show_eval_warnings": False}

    sim = ca.integrator("rest_sim", "cvodes", ode, 0.0, [float(k) for k in range(1, BLOCK + 1)], opts(1e-9))
    Phi = ca.SX.sym("Phi", model.n, model.n)
    var = ca.integrator("rest_var", "cvodes",
                        {"x": ca.vertcat(x, ca.vec(Phi), tau), "p": ca.vertcat(p, T),
                         "ode": ca.vertcat(T * f, ca.vec(T * (ca.jacobian(f, x) @ Phi)), T)},
                        0.0, 1.0, opts(1e-12))
    dense = ca.integrator("rest_dense", "cvodes", ode, 0.0, list(np.arange(1, SAMPLES + 1) / SAMPLES),
                          opts(1e-12))
    return sim, var, dense


def _advance(model, p, T, x, t0, blocks):
    """The state after ``blocks * BLOCK`` periods from x at t0 and its last period's change
    (max-norm over max |x|); None if it diverges."""
    sim = _integrators(model)[0]
    for k in range(blocks):
        xs = np.asarray(sim(x0=np.concatenate([x, [t0 + k * BLOCK * T]]), p=np.concatenate([p, [T]]))["xf"])
        if not np.all(np.isfinite(xs)) or np.max(np.abs(model.output @ xs[:model.n])) > 1.0:
            return None
        x = xs[:model.n, -1]
    return x, float(np.max(np.abs(x - xs[:model.n, -2])) / max(np.max(np.abs(x)), 1e-300))


def _shoot(model, p, T, x, iterations: int = 12):
    """Newton on x -> Phi_T(x) - x; (x*, monodromy) or None."""
    var = _integrators(model)[1]
    n = model.n
    for _ in range(iterations):
        res = np.asarray(var(x0=np.concatenate([x, np.eye(n).ravel(order="F"), [0.0]]),
                             p=np.concatenate([p, [T]]))["xf"])[:, 0]
        xT, M = res[:n], res[n:n + n * n].reshape(n, n, order="F")
        if not np.all(np.isfinite(res)):
            return None
        try:
            dx = np.linalg.solve(np.eye(n) - M, xT - x)
        except np.linalg.LinAlgError:
            return None
        x = x + dx
        # the integration's rounding (rtol 1e-12) bounds what the correction can resolve
        if np.max(np.abs(dx)) <= 1e-10 * max(np.max(np.abs(x)), 1e-12):
            return x, M
    return None


def amplitude(model, p, T, x0) -> float:
    """max |v| over one period from x0 at t = 0."""
    dense = _integrators(model)[2]
    xs = np.asarray(dense(x0=np.concatenate([x0, [0.0]]), p=np.concatenate([p, [T]]))["xf"])[:model.n]
    y = np.abs(model.output @ xs)
    i = int(np.argmax(y))
    a, b, c = y[i - 1], y[i], y[(i + 1) % y.size]
    den = a - 2 * b + c
    return float(b - 0.125 * (a - c) ** 2 / den) if den < 0 else float(b)


def settle_from_rest(design, omega: float, settle_time: float | None = None) -> Rest:
    """Simulate ``design`` from rest at ``omega`` and classify where it settles (module docstring)."""
    model = design.model
    p = np.asarray(design.vector(omega), float)
    T = 2 * math.pi / omega
    mu = max(float(design.mu2), 1e-3)
    blocks = max(1, math.ceil((settle_time or 8.0 / mu) / (BLOCK * T)))
    x = np.zeros(model.n)
    done = 0
    for _ in range(ROUNDS):
        adv = _advance(model, p, T, x, done * T, blocks)
        done += blocks * BLOCK
        if adv is None:
            return Rest(None, "diverged", done)
        x, change = adv
        if change > MOVING:
            # a period-2 or chaotic response (or one still far from its state): shooting from
            # it would only find, at best, an unstable period-1 orbit
            dist = change
            continue
        shot = _shoot(model, p, T, x.copy())
        if shot is None:
            return Rest(None, "shooting did not converge from the simulated state", done)
        xs, M = shot
        mults = np.linalg.eigvals(M)
        if np.max(np.abs(mults)) >= 1.0:
            return Rest(None, f"the period-1 orbit near the simulated state is unstable "
                              f"(|multiplier| {np.max(np.abs(mults)):.4f})", done)
        dist = np.max(np.abs(xs - x)) / max(np.max(np.abs(xs)), 1e-300)
        if dist <= SETTLED:
            return Rest(PeriodOne(xs, mults, amplitude(model, p, T, xs)), f"settled ({dist:.1e})", done)
    return Rest(None, f"not settled after {done} periods (last change or distance {dist:.1e})", done)
