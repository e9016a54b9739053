"""The distributed rod's collocation mesh and the accuracy of its multipliers.

The default mesh follows the period only (the model's ``mesh_resolves_modes``
is False); ``CollocationOptions(resolve_modes=True)`` refines it until the
frozen-coefficient estimate of every multiplier's error is within ``mesh_tol``
(docs/numerics.md section 2, docs/limitations.md).  The reference is the same
orbit on a 4x finer mesh (Radau IIA of order 7: 4^7 ~ 1.6e4 times smaller
errors).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cranksynth as cs
from cranksynth.core.collocation import CollocationOptions, intervals_for


def _rod(modes: int = 2) -> cs.Design:
    return cs.Design(S=0.5, xi=0.01, mu2=0.02, eta=0.00231, alpha2=3.06, modes=modes)


def _error(mu: np.ndarray, ref: np.ndarray, floor: float = 0.05) -> float:
    """The largest distance of a reference multiplier of modulus >= floor from ``mu``."""
    return max(float(np.min(np.abs(mu - r))) for r in ref if abs(r) >= floor)


def test_resolve_modes_false_and_none_give_the_period_mesh():
    d = _rod(1)
    for om in (0.3, 1.0, 2.0):
        P = 2 * math.pi / om
        by_period = max(24, math.ceil(P / 0.4))
        assert intervals_for(d, CollocationOptions(), P, om) == by_period
        assert intervals_for(d, CollocationOptions(resolve_modes=False), P, om) == by_period
        # the second flexural mode (|mu| 0.13 at Omega 1) asks for more than the period
        assert intervals_for(d, CollocationOptions(resolve_modes=True), P, om) > 1.5 * by_period
    # and False turns the refinement off for a model that asks for it (Table 6.1 case 5, N = 2
    # at mu2 = 0.002: 236 intervals resolved, the period's 53 otherwise)
    g = cs.Design(S=0.5, xi=0.01, mu2=0.002, modes=2, variant="galerkin")
    P = 2 * math.pi / 0.3
    assert intervals_for(g, CollocationOptions(resolve_modes=False), P, 0.3) == 53
    assert intervals_for(g, CollocationOptions(), P, 0.3) > 200


def test_resolve_modes_must_be_a_bool_or_none():
    with pytest.raises(cs.ParameterError) as exc:
        CollocationOptions(resolve_modes=1)
    assert exc.value.name == "resolve_modes"


@pytest.mark.slow
def test_resolved_mesh_meets_mesh_tol_where_the_default_does_not():
    # Omega = 2, inside the principal parametric instability: multipliers 1.28 (unstable),
    # 0.69 and the second flexural pair 0.37; the axial and shear modes map to ~0 (Radau IIA)
    d, om = _rod(2), 2.0
    accurate = cs.periodic_orbit(d, omega=om, options=CollocationOptions(resolve_modes=True))
    default = cs.periodic_orbit(d, omega=om)
    ref = cs.periodic_orbit(d, omega=om, options=CollocationOptions(ntst=4 * accurate.ntst)).multipliers
    assert default.ntst == 24 and accurate.ntst > 1.5 * default.ntst
    assert max(abs(ref)) > 1.2
    assert _error(accurate.multipliers, ref) < 1e-9          # measured 5.4e-10 on 45 intervals
    assert _error(default.multipliers, ref) > 1e-8           # measured 3.7e-8 on 24
