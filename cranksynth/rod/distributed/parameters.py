"""The distributed rod's numeric parameters: their order, validation and symbols."""

from __future__ import annotations

from collections.abc import Mapping

import casadi as ca
import numpy as np

from cranksynth.errors import ParameterError, check_finite
from cranksynth.rod.slider import check_offset

__all__ = ["ETA_MAX", "PARAMETERS", "check_parameters", "parameter_vector", "symbolic_parameters"]

#: Parameter names, in the order of the parameter vector of :func:`rhs_function`.
#: ``offset`` is the piston-pin offset e/L (:mod:`cranksynth.rod.slider`:
#: sin(phi) = offset - xi sin(Omega t)).
PARAMETERS = ("S", "xi", "mu2", "mu3", "mu4", "omega", "eta", "alpha2", "alpha3", "offset")
#: Largest slenderness eta = sqrt(I/A)/L accepted (L/h ~ 1.4 for a rectangle: beyond any rod).
ETA_MAX = 0.2


def check_parameters(p_values: Mapping[str, float]) -> dict[str, float]:
    """Validate numeric parameters; return them as floats.

    Ranges: S >= 0; 0 <= xi < 1; mu2, mu3, mu4 >= 0; omega >= 0;
    0 < eta <= 0.2; alpha2 > 0; alpha3 > 0; |offset| < 1 - xi (``offset`` may be
    left out: 0, a centred guide).

    Raises
    ------
    ParameterError
        Naming the first offending parameter.
    """
    if not isinstance(p_values, Mapping):
        raise ParameterError("p", p_values, f"a mapping with keys {PARAMETERS}")
    missing = [k for k in PARAMETERS if k not in p_values and k != "offset"]
    if missing:
        raise ParameterError(missing[0], None, "a value (required key of p)")
    # the pin offset is the one optional key: a centred guide unless given
    out = {k: check_finite(k, p_values.get(k, 0.0)) for k in PARAMETERS}
    for k in ("S", "mu2", "mu3", "mu4", "omega"):
        if out[k] < 0:
            raise ParameterError(k, p_values[k], ">= 0")
    if not 0.0 <= out["xi"] < 1.0:
        raise ParameterError("xi", p_values["xi"], "[0, 1)")
    if not 0.0 < out["eta"] <= ETA_MAX:
        raise ParameterError("eta", p_values["eta"], f"(0, {ETA_MAX}]",
                             "eta = sqrt(I/A)/L is the slenderness of a rod")
    for k in ("alpha2", "alpha3"):
        if out[k] <= 0:
            raise ParameterError(k, p_values[k], "> 0")
    check_offset(out["offset"], out["xi"])
    return out


def parameter_vector(p_values: Mapping[str, float]) -> np.ndarray:
    """Validated numeric parameter vector in the order of :data:`PARAMETERS`."""
    v = check_parameters(p_values)
    return np.array([v[k] for k in PARAMETERS])


def symbolic_parameters() -> tuple[ca.SX, dict[str, ca.SX]]:
    pv = ca.SX.sym("p", len(PARAMETERS))
    return pv, {k: pv[i] for i, k in enumerate(PARAMETERS)}

