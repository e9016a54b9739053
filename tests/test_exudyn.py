"""The reduced exact rod against Exudyn, an outside geometrically exact multibody code (slow).

tests/exudyn_rod.py is the Exudyn model (ANCF cable elements, the crank pin prescribed, the
slider a point mass on a prismatic guide).  Exudyn is the ``validation`` extra of
pyproject.toml; without it the test fails at its import of the model (it is not skipped: a
CI without the extra must not pass the validation silently).

Exudyn's own discretization at the settings used (8 elements, 200 steps a period, 16 or
20 periods from the straight rod): against 16 elements and 400 steps max|v| moves by
4.5e-4 relative at Omega = 0.45 and 2e-4 at 0.7, the last period differs from the one
before by < 2e-6 and 1.1e-4; the test's tolerance (0.5 %) is five times the larger.
"""

import pytest

import cranksynth as cs

#: (S, xi, mu2, Omega, periods): a superharmonic point and one below the primary resonance.
POINTS = [(1.0, 0.05, 0.05, 0.45, 16), (1.0, 0.05, 0.05, 0.7, 20)]


@pytest.mark.slow
@pytest.mark.parametrize("point", POINTS)
def test_exact_rod_against_exudyn(point):
    # imported here, so that without exudyn this test fails (ImportError) and the fast tier,
    # which only collects it, does not
    from exudyn_rod import steady_state

    S, xi, mu2, om, periods = point
    ref = steady_state(S, xi, mu2, om, elements=8, steps_per_period=200, periods=periods)
    assert abs(ref.change) < 2e-4          # the transient has decayed
    o = cs.periodic_orbit(cs.Design(S=S, xi=xi, mu2=mu2, variant="exact", modes=3), omega=om)
    assert o.stable
    assert abs(o.amplitude / ref.amplitude - 1) < 5e-3, (o.amplitude, ref.amplitude)
    for k in (1, 2, 3):
        mine, theirs = o.harmonic(k), ref.harmonic(k)
        assert abs(mine - theirs) < 5e-3 * max(theirs, 0.01 * ref.amplitude), (k, mine, theirs)
