"""Issue 25's "wrong numbers" items, each reproduced against an independent computation."""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

import cranksynth as cs
from cranksynth.models import ForcedODE

# ------------------------------------------- 1. the sweep's harmonics in the model's scheme

def _duffing_rhs(t, x, p):
    return [x[1], -2 * p["zeta"] * x[1] - x[0] - p["beta"] * x[0] ** 3 + p["F"] * ca.cos(p["omega"] * t)]


class _RadauDuffing(ForcedODE):
    """A Duffing oscillator discretized with Radau IIA points (as the distributed rod is)."""

    collocation_scheme = "radau"


def _duffing_shooting_harmonics(zeta, beta, F, omega, x0, kmax=3, samples=256):
    """2|c_n| of x(t) on the periodic orbit by scipy shooting (rtol 1e-12) and an FFT."""
    P = 2 * math.pi / omega

    def f(t, x):
        return [x[1], -2 * zeta * x[1] - x[0] - beta * x[0] ** 3 + F * math.cos(omega * t)]

    def flow(x):
        return solve_ivp(f, (0.0, P), x, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]

    x0 = fsolve(lambda x: flow(x) - x, x0, xtol=1e-13)
    t = np.arange(samples) * P / samples
    y = solve_ivp(f, (0.0, P), x0, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t).y[0]
    c = np.fft.rfft(y) / samples
    return 2 * np.abs(c[:kmax + 1])


def test_sweep_orbit_harmonics_use_the_models_collocation_scheme():
    from cranksynth.sweep import orbit_task, sweep

    model = _RadauDuffing("duffing_radau", n=2, rhs=_duffing_rhs,
                          parameters={"zeta": 0.05, "beta": 0.5, "F": 0.3, "omega": 1.0})
    d, om = model.at(), 0.45            # near the 1/2 superharmonic: a sizeable third harmonic
    orb = cs.periodic_orbit(d, omega=om)
    assert orb.scheme == "radau"
    ref = _duffing_shooting_harmonics(0.05, 0.5, 0.3, om, orb.x0)
    assert ref[3] / ref[1] > 0.01
    # the Radau orbit's discretization error at the default mesh is ~1e-7 relative; the
    # Gauss weights on a Radau polynomial were 0.1 % (first) and 1 % (third harmonic) off
    assert orb.harmonics(3)[0][[1, 3]] == pytest.approx(ref[[1, 3]], rel=1e-5)
    one = orbit_task(d, omega=om)
    assert [one["harmonic1"], one["harmonic3"]] == pytest.approx(ref[[1, 3]], rel=1e-5)
    res = sweep([d], ("orbit", {"omega": om}), executor="serial", progress=False)
    assert res.values[0]["harmonic3"] == pytest.approx(ref[3], rel=1e-5)
