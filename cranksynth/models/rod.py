"""The flexible connecting rod as a :class:`~cranksynth.models.base.Model`.

The single-mode rod (eq. 4.21 in its variants, :mod:`cranksynth.model`) has
the state ``x = (v, v')`` with v the mid-span deflection over the rod length,
and the parameters ``(S, xi, mu2, mu3, mu4, omega)``.  :func:`rod` returns one
shared model object per form, so every Design of that form uses the same
compiled functions.
"""

from __future__ import annotations

import math
from functools import cache

import casadi as ca
import numpy as np

from ..errors import ParameterError, check_finite
from ..model import PARAMETERS, VARIANTS, Symbols, linear_response, rhs_expression
from .base import Model

#: Domain of each rod parameter: (lower, upper, lower open, upper open).
DOMAINS = {"S": (0.0, math.inf, False, True), "xi": (0.0, 1.0, True, True),
           "mu2": (0.0, math.inf, False, True), "mu3": (0.0, math.inf, False, True),
           "mu4": (0.0, math.inf, False, True), "omega": (0.0, math.inf, True, True)}


class RodModel(Model):
    """The single-mode rod ODE (4.21) in one of its variants.

    Use :func:`rod` (cached) rather than the constructor.
    """

    def __init__(self, variant: str) -> None:
        if variant not in VARIANTS:
            raise ParameterError("variant", variant, " or ".join(map(repr, VARIANTS)))
        self.variant = variant
        self.name = f"rod-{variant}"
        self.n = 2
        self.parameter_names = PARAMETERS
        self.defaults = {"S": 0.5, "xi": 0.01, "mu2": 0.02, "mu3": 0.0, "mu4": 0.0, "omega": 1.0}
        self.state_names = ("v", "vdot")
        self.output = np.array([1.0, 0.0])

    def expression(self, t: ca.SX, x: ca.SX, p: ca.SX) -> ca.SX:
        return rhs_expression(Symbols(t=t, x=x, p=p), self.variant)

    def check_value(self, name: str, value: object) -> float:
        x = check_finite(name, value)
        lo, hi, lo_open, hi_open = DOMAINS[name]
        if (x < lo or (lo_open and x == lo)) or (x > hi or (hi_open and x == hi)):
            rng = ("(" if lo_open else "[") + f"{lo:g}, {hi:g}" + (")" if hi_open else "]")
            raise ParameterError(name, value, rng)
        return x

    def guess(self, values: np.ndarray, omega: float, t: np.ndarray):
        # the linear response (4.24)-(4.26): X sin(Omega t - varphi)
        X, ph = linear_response(float(values[1]), float(values[2]), omega)
        arg = omega * np.asarray(t, float) - ph
        x = np.stack([X * np.sin(arg), X * omega * np.cos(arg)], axis=-1)
        xd = np.stack([X * omega * np.cos(arg), -X * omega**2 * np.sin(arg)], axis=-1)
        return x, xd

    def __reduce__(self):
        return (rod, (self.variant,))


@cache
def rod(variant: str = "printed") -> RodModel:
    """The shared single-mode rod model of a variant ("printed", "consistent")."""
    return RodModel(variant)
