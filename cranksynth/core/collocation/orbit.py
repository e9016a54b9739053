"""The periodic steady state of a forced model: :func:`periodic_orbit`.

The request checked (:func:`orbit_multiple`: the period multiple against the forcing's
revolutions), the mesh sized, the starts tried in order (the caller's guess, then the cold
starts, preferring a stable orbit), the orbit refused if the model is not periodic with its
period (:func:`check_periodic_forcing`) and its mesh checked if the options ask
(:func:`mesh_error_estimate`, :class:`MeshWarning`).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from cranksynth._util.blas import single_threaded
from cranksynth.core import floquet
from cranksynth.core.collocation.mesh import intervals_for
from cranksynth.core.collocation.newton import solve_collocation
from cranksynth.core.collocation.options import MAX_K, CollocationOptions, MeshWarning
from cranksynth.core.collocation.result import OrbitStart, PeriodicOrbit, build_orbit
from cranksynth.core.collocation.starts import (
    MODEL_START_DAMPING,
    guess_from_orbit,
    homotopy,
    model_guess,
    ramp,
    simulation_guess,
    zero_guess,
)
from cranksynth.core.collocation.system import collocation_system
from cranksynth.core.model import Model, check_system, contract
from cranksynth.errors import ConvergenceError, ParameterError, check_int, check_omega


def orbit_multiple(model: Model, k: int | None) -> int:
    """The period multiple of an orbit of ``model``: ``k`` checked, or the model's own.

    The forced period of a model is ``model.forcing_revolutions`` crank revolutions
    (2 for a rod with a four-stroke, 720 deg, slider force), and an orbit's period
    ``k 2 pi / omega`` must hold a whole number of them.

    Parameters
    ----------
    model : Model
    k : int or None
        Period multiple 1..64, a multiple of ``model.forcing_revolutions``; None: that
        number itself (the ordinary response).

    Raises
    ------
    ParameterError
        Naming ``k``: out of 1..64, or not a multiple of the forcing's revolutions.
    """
    base = contract(model).forcing_revolutions
    if k is None:
        return base
    k = check_int("k", k, 1, MAX_K)
    if k % base:
        raise ParameterError("k", k, f"a multiple of {base} up to {MAX_K}",
                             f"the forcing (a four-stroke slider force) repeats every {base} crank "
                             "revolutions: an orbit spans whole forcing periods")
    return k


@single_threaded
def periodic_orbit(design, omega: float, guess: PeriodicOrbit | None = None,
                   options: CollocationOptions | None = None, k: int | None = None, *,
                   prefer_stable: bool = True) -> PeriodicOrbit:
    """The periodic steady state of a forced model at frequency ``omega``.

    Parameters
    ----------
    design : Design or Configured
        The rod design, or any configured model (``model.at(...)``).
    omega : float
        Forcing frequency (the rod's frequency ratio Omega), > 0.
    guess : PeriodicOrbit, optional
        A nearby orbit (e.g. at a neighbouring Omega) to start Newton from.
        Without one, Newton starts from the model's guess (the rod: the
        linear response (4.24)) or rest; if that fails, from the orbit at the
        model's ``cold_homotopy`` values continued to the configured ones
        (the distributed rod: eta from 0.02), then by a ramp in omega from
        speeds below and above, and last from the last period of a long
        simulation.  Without a guess, a start that reaches an unstable orbit
        is followed by the later ones: the first stable orbit is returned, the
        first unstable one only if no start reaches a stable one
        (``orbit.start`` names the start, :class:`OrbitStart`).  With a guess,
        the first orbit reached is returned, stable or not.
    options : CollocationOptions, optional
    k : int, optional
        Period multiple 1..64: solve for an orbit of period ``k 2 pi / Omega``
        (k = 2 for period-doubled responses).  A period-k solve from the
        linear guess converges to the period-1 orbit; start period-doubled
        branches from :func:`cranksynth.period_doubled_branch`.  Default: the
        model's ``forcing_revolutions`` (1; 2 for a rod with a four-stroke,
        720 deg, slider force, whose response repeats every two revolutions),
        and a given k must be a multiple of it (:func:`orbit_multiple`).
    prefer_stable : bool
        True (default): without a guess, a cold start that reaches an unstable orbit is
        followed by the later starts, as above (seconds more where no stable orbit exists).
        False, or with a guess (the caller follows an orbit: the orbit near it is wanted,
        and the cold starts are only a fallback): the first orbit any start reaches is
        returned, as for callers that want an orbit known to be unstable (a point inside
        an instability interval) or any orbit to continue from.

    Returns
    -------
    PeriodicOrbit

    Raises
    ------
    ParameterError
        Invalid omega, design or options, a mesh beyond the caps of
        :class:`CollocationOptions` (the message says what it would cost), or
        a model whose right-hand side is not periodic in t with the orbit's
        period (:func:`check_periodic_forcing`).
    ConvergenceError
        Newton failed from every start; carries the residual history.

    Examples
    --------
    >>> import cranksynth as cs
    >>> orb = cs.periodic_orbit(cs.Design(S=0.5, xi=0.01, mu2=0.02), omega=1.5)
    >>> orb.stable, round(orb.amplitude, 6)
    (True, 0.011509)
    """
    omega, k, opts = _orbit_request(design, omega, guess, options, k, prefer_stable)
    P = 2 * math.pi * k / omega
    ntst = intervals_for(design, opts, P, omega)
    system = collocation_system(design.model, opts.ncol, ntst, k, opts.scheme)
    p = np.asarray(design.vector(omega), float)
    def solve(make, max_iter: int, stall: int | None = None, min_damping: float = 1e-4):
        return lambda: solve_collocation(system, p, *make(), opts.tol, max_iter, min_damping, stall)

    starts = []
    if guess is not None:
        starts.append((OrbitStart.GUESS,
                       solve(lambda: guess_from_orbit(system, guess, omega), opts.max_iter)))
    # A start that has not converged in 12 iterations is far off (near a
    # resonance the linear response overshoots): the ramp is cheaper than
    # more iterations from it.
    starts.append((OrbitStart.MODEL, solve(lambda: model_guess(system, design, omega) or zero_guess(system),
                                           min(opts.max_iter, 12), stall=4, min_damping=MODEL_START_DAMPING)))
    if contract(design.model).cold_homotopy:
        starts.append((OrbitStart.HOMOTOPY, lambda: homotopy(system, design, omega, opts)))
    starts.append((OrbitStart.RAMP, lambda: ramp(system, design, omega, opts)))
    starts.append((OrbitStart.SIMULATION,
                   solve(lambda: simulation_guess(system, design, omega), opts.max_iter)))
    failures = []
    # a caller with a guess follows an orbit: the cold starts are its fallback, not a search
    prefer_stable = prefer_stable and guess is None
    unstable: PeriodicOrbit | None = None
    for start, run in starts:
        try:
            x, K, lin, hist, it = run()
        except ConvergenceError as exc:
            failures.append((start.value, exc))
            continue
        # a cold start can converge to a root of the truncated equations far beyond any
        # motion the model means (the exact rod: a q_1 of 47 rod lengths at Omega 1.65 of
        # examples/compressor_rod.toml, docs/limitations.md): that is no orbit of it
        size = float(np.max(np.abs(x @ design.model.output)))
        if size > contract(design.model).output_bound:
            failures.append((start.value, ConvergenceError(
                f"converged to a state beyond the model's bound: max |output| {size:.3g} > "
                f"{contract(design.model).output_bound:g} (a root of the truncated equations, not a motion)",
                it, [float(h) for h in hist])))
            continue
        orb = build_orbit(system, design, omega, x, K, lin, hist, it, opts, start)
        if not contract(design.model).periodic_forcing:
            check_periodic_forcing(orb)
        # The caller's guess is followed wherever it leads (continuation, refinement).  A
        # cold solve that reaches an unstable orbit may have missed the stable state beside
        # it (the exact rod at xi 0.35, S 1, Omega 0.5: the linear response and the ramp
        # reach unstable orbits, the simulation the stable state the rod settles to from
        # rest), so the later starts are tried; the first unstable orbit is kept for when
        # none of them reaches a stable one.
        if orb.stable or start is OrbitStart.GUESS or not prefer_stable:
            return _checked(orb, omega, opts)
        unstable = unstable or orb
    if unstable is not None:
        return _checked(unstable, omega, opts)
    last = failures[-1][1]
    # the last failure's count and history end the message (they are this error's)
    msg = "; ".join(f"from the {n} start: {e if e is not last else e.message}" for n, e in failures)
    raise ConvergenceError(f"no periodic orbit found at Omega={omega}: {msg}", last.iterations,
                           last.residuals)


def _orbit_request(design, omega: float, guess, options, k,
                   prefer_stable) -> tuple[float, int, CollocationOptions]:
    """(omega, k, options) of a :func:`periodic_orbit` call, each argument checked."""
    check_system(design, "design")
    # the model's own domain bounds the speed (the rod's: rod.OMEGA_MAX)
    omega = design.model.check_value("omega", check_omega(omega))
    k = orbit_multiple(design.model, k)
    opts = options or CollocationOptions()
    if not isinstance(opts, CollocationOptions):
        raise ParameterError("options", type(opts).__name__, "a CollocationOptions")
    if guess is not None and not isinstance(guess, PeriodicOrbit):
        raise ParameterError("guess", type(guess).__name__, "a PeriodicOrbit (or None)")
    if not isinstance(prefer_stable, bool):
        raise ParameterError("prefer_stable", prefer_stable, "True or False")
    return omega, k, opts


def _checked(orb: PeriodicOrbit, omega: float, opts: CollocationOptions) -> PeriodicOrbit:
    """The orbit :func:`periodic_orbit` returns, its mesh checked if the options ask."""
    if opts.mesh_check:
        _check_mesh(orb, omega, opts)
    return orb


#: Relative change of a model's right-hand side over the orbit's period beyond which it is
#: not periodic (rounding of sin(Omega (t + 2 pi/Omega)) is about 1e-15 relative).
PERIODICITY_RTOL = 1e-8


def check_periodic_forcing(orbit: PeriodicOrbit) -> None:
    """Refuse an orbit of a system that is not periodic with the orbit's period.

    The collocation closes x(0) = x(P) for any right-hand side; if f(t + P, x) differs
    from f(t, x) (P = k 2 pi/omega) the solution is no periodic orbit (integrated over
    two periods it does not repeat).  f is compared at the orbit's mesh states.

    Raises
    ------
    ParameterError
        Naming ``rhs``: the largest change of f over one forced period against the
        largest |f| on the orbit.
    """
    from cranksynth.core.simulate import rhs_function

    model, omega = orbit.model, orbit.omega
    f = rhs_function(model)
    t = np.asarray(orbit.mesh_tau, float) * orbit.period
    x = np.asarray(orbit.mesh_x[:-1], float).T
    p = np.asarray(orbit.design.vector(omega), float)[:, None]
    f0 = np.asarray(f(t[None, :], x, p))
    f1 = np.asarray(f(t[None, :] + orbit.period, x, p))
    diff, size = float(np.max(np.abs(f1 - f0))), float(np.max(np.abs(f0)))
    if not diff <= PERIODICITY_RTOL * max(size, 1e-300):
        raise ParameterError("rhs", contract(model).name, f"a right-hand side periodic in t with the period "
                             f"k 2 pi/omega = {orbit.period:.6g} (forcing terms in omega t)",
                             f"at Omega={omega:g} f(t + P, x) - f(t, x) is up to {diff:.3g} on the orbit "
                             f"(|f| up to {size:.3g}): no periodic orbit exists")


def mesh_error_estimate(orbit: PeriodicOrbit) -> float:
    """Richardson estimate of the multipliers' discretization error.

    Re-solves on a mesh of half the intervals (the method converges at
    order 2 ncol) and returns ``|lambda_N - lambda_N/2| / (2^(2 ncol) - 1)``.
    """
    opts = orbit.options
    coarse = CollocationOptions(ncol=opts.ncol, ntst=max(2, orbit.ntst // 2), tol=opts.tol,
                                max_iter=opts.max_iter)
    o2 = periodic_orbit(orbit.design, orbit.omega, guess=orbit, options=coarse, k=orbit.k)
    diff = floquet.multiplier_distance(orbit.multipliers, o2.multipliers)
    return diff / (2 ** (2 * opts.ncol) - 1)


def _check_mesh(orb: PeriodicOrbit, omega: float, opts: CollocationOptions) -> None:
    err = mesh_error_estimate(orb)
    if err > opts.mesh_tol:
        warnings.warn(
            f"mesh of ntst={orb.ntst} may be too coarse at Omega={omega:g}: "
            f"estimated multiplier error {err:.1e} > mesh_tol {opts.mesh_tol:.0e}; "
            f"increase ntst or decrease h_max", MeshWarning, stacklevel=3)
