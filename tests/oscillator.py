"""A damped linear oscillator x'' + 2 zeta x' + x = F cos(omega t) as a user's model,
with its exact steady-state amplitude (for sweep and tolerance-study tests)."""

import math

import casadi as ca

from cranksynth.models import ForcedODE


def oscillator_rhs(t, x, p):
    return [x[1], -2 * p["zeta"] * x[1] - x[0] + p["F"] * ca.cos(p["omega"] * t)]


OSCILLATOR = ForcedODE("oscillator", n=2, rhs=oscillator_rhs,
                       parameters={"zeta": 0.05, "F": 0.1, "omega": 1.0},
                       bounds={"zeta": (0.0, math.inf)})


def oscillator_amplitude(zeta: float, F: float, omega: float) -> float:
    """max |x| of the steady state: F / sqrt((1 - omega^2)^2 + (2 zeta omega)^2)."""
    return F / math.hypot(1.0 - omega**2, 2.0 * zeta * omega)
