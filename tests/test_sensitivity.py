"""Exact derivatives against central finite differences (issue 6: 1e-5 relative)."""

import numpy as np
import pytest

import cranksynth as cs
from cranksynth.core import sensitivity as se
from cranksynth.core.collocation import CollocationOptions

NAMES = ("S", "xi", "mu2", "mu3", "mu4", "omega")


def _fd(fun, d, omega, name, h=1e-6):
    def at(sign):
        if name == "omega":
            return fun(d, omega + sign * h)
        return fun(d.replace(**{name: getattr(d, name) + sign * h}), omega)

    return (at(1) - at(-1)) / (2 * h)


@pytest.fixture(scope="module")
def design():
    # every parameter away from its bound, so central differences are valid
    return cs.case(8).replace(mu3=0.01, mu4=0.05)


@pytest.mark.parametrize("kind", ["trace", "det", "PD", "LP"])
@pytest.mark.parametrize("omega", [0.5, 1.2, 2.0])
def test_monodromy_function_gradients(design, kind, omega):
    orb = cs.periodic_orbit(design, omega)
    g = se.monodromy_function_gradient(orb, kind)
    opts = CollocationOptions(ntst=orb.ntst)
    I2 = np.eye(2)
    fun = {"trace": np.trace, "det": np.linalg.det, "PD": lambda M: np.linalg.det(M + I2),
           "LP": lambda M: np.linalg.det(M - I2)}[kind]

    def val(d, om):
        return fun(cs.periodic_orbit(d, om, guess=orb, options=opts).monodromy)

    fd = np.array([_fd(val, design, omega, n) for n in NAMES])
    # central differences with h = 1e-6 carry ~1e-9 relative truncation and
    # ~1e-10 rounding error at these magnitudes
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-7 * np.abs(fd).max())


def test_pd_location_gradient():
    # case 8's PD2 lies beyond 3; case 5 has both ends of the interval
    design = cs.case(5).replace(mu3=0.01, mu4=0.05)
    iv = cs.instability_width(design)
    assert iv.complete
    g1 = se.special_point_gradient(iv.pd1)
    g2 = se.special_point_gradient(iv.pd2)

    def loc(which):
        def f(d, _om):
            r = cs.instability_width(d)
            return (r.pd1 if which == 1 else r.pd2).omega
        return f

    for i, n in enumerate(NAMES[:5]):
        assert g1[i] == pytest.approx(_fd(loc(1), design, 2.0, n), rel=1e-5, abs=1e-8)
        assert g2[i] == pytest.approx(_fd(loc(2), design, 2.0, n), rel=1e-5, abs=1e-8)


def test_state_sensitivity_against_fd(design):
    orb = cs.periodic_orbit(design, 1.2)
    system, lin, x, K, p = se.orbit_linearization(orb)
    dx, dK = se.state_sensitivities(lin)
    opts = CollocationOptions(ntst=orb.ntst)

    def x0(d, om):
        return cs.periodic_orbit(d, om, guess=orb, options=opts).mesh_x[0]

    for i, n in enumerate(NAMES):
        np.testing.assert_allclose(dx[0, :, i], _fd(x0, design, 1.2, n), rtol=1e-5, atol=1e-9)
