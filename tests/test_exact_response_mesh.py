"""The exact rod's frequency response where its mesh does not resolve its orbits.

Table 6.1 case 9 (xi 0.05, S 1) on the exact rod (N = 3): past the period doubling at
Omega 1.10 the period-1 branch climbs to max|v| 0.2-0.3 (fifteen times the models'
validity bound), where the orbit's own linearization is locally unstable (h Re lambda up
to 2 on the mesh sized for the rod at rest).  There one interval's collocation transfer
map passes a pole of the Gauss stability function: a multiplier of the monodromy goes
through infinity (+8.1e4 to -4.5e5 over one step near Omega 1.66), psi_LP = det(M - I)
changes sign without a zero, and its location (a "BP": Omega does not turn) cannot
converge.  The response now stops there for what it is (``StopReason.UNRESOLVED``).  The
reference is independent of the collocation: scipy's DOP853 (rtol 1e-12) integrates the
model's right-hand side and its variational equations over one period from the branch's
states (the model's CasADi expression).  docs/limitations.md says what stays open.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import cranksynth as cs
from cranksynth.core.continuation.engine import POLE_MODULUS, through_pole
from cranksynth.core.continuation.result import StopReason


def _period_map(design, omega: float, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x(T) and the monodromy from x0 at t = 0 by DOP853 (rtol 1e-12)."""
    m = design.model
    n = m.n
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", n), ca.SX.sym("p", m.np)
    f = m.expression(t, x, p)
    F = ca.Function("f", [t, x, p], [f, ca.jacobian(f, x)])
    pv = np.asarray(design.vector(omega), float)

    def rhs(tt, z):
        fv, J = F(tt, z[:n], pv)
        return np.concatenate([np.asarray(fv).ravel(), (np.asarray(J) @ z[n:].reshape(n, n)).ravel()])

    sol = solve_ivp(rhs, (0.0, 2 * math.pi / omega), np.concatenate([x0, np.eye(n).ravel()]),
                    method="DOP853", rtol=1e-12, atol=1e-14)
    assert sol.success
    return sol.y[:n, -1], sol.y[n:, -1].reshape(n, n)


def test_a_multiplier_through_infinity_is_told_from_one_through_plus_and_minus_one():
    """The step's two monodromies of case 9 (their real multipliers as measured) are a pole
    passage; a multiplier that grows, one that moves from 3 to -3 (through +1, 0 and -1: an
    LP and a PD in one step), one below POLE_MODULUS, and a large pair that changed sign
    together are not."""
    rot = np.array([[0.0, -0.07], [0.07, 0.0]]) - 0.07 * np.eye(2)

    def M(*real):
        out = np.zeros((len(real) + 2, len(real) + 2))
        out[:len(real), :len(real)] = np.diag(real)
        out[len(real):, len(real):] = rot
        return out

    a, b = M(8.09e4, -33.7, -0.295, 1.95e-4), M(-4.48e5, -29.7, -0.294, 1.88e-4)
    assert through_pole(a, b) == pytest.approx(8.09e4)
    assert through_pole(b, a) == pytest.approx(-4.48e5)
    assert through_pole(a, M(9.0e4, -33.0, -0.29, 1.9e-4)) is None
    assert through_pole(M(3.0, 0.5, 0.1, 0.01), M(-3.0, 0.5, 0.1, 0.01)) is None
    assert through_pole(M(0.5 * POLE_MODULUS, 0.5, 0.1, 0.01), M(-4e5, 0.5, 0.1, 0.01)) is None
    # a large real pair that reached the negative axis through a complex pair, while a third
    # multiplier crossed +1 (an LP in the same step): not a pole
    assert through_pole(M(300.0, 200.0, 1.1, 0.01), M(-300.0, -200.0, 0.9, 0.01)) is None


@pytest.mark.slow
def test_case_9_exact_rod_response_stops_where_its_mesh_fails_the_orbit():
    """The response stops UNRESOLVED (it stopped at a failed "BP" location), incomplete; at
    its last point the collocation's largest multiplier is not DOP853's from the same state,
    while the special points of max|v| < 0.1 it located on its way (the upper fold of the primary
    resonance at 0.81, the PD at 1.10, the LP at 2.63, where the mesh resolves the orbit) have a
    multiplier of DOP853's monodromy at +1 (LP) or -1 (PD) to 1e-6."""
    d = cs.case(9, variant="exact").replace(modes=3)
    br = cs.frequency_response(d, omega=(0.3, 3.0))
    assert not br.complete
    assert br.segments[-1].reason is StopReason.UNRESOLVED, br.segments[-1]
    assert "does not resolve the orbit" in br.stop_detail
    last = br.orbit(len(br.omega) - 1)
    _, M = _period_map(d, float(br.omega[-1]), last.state(0.0))
    coll = float(np.max(np.abs(last.multipliers)))
    shoot = float(np.max(np.abs(np.linalg.eigvals(M))))
    assert coll > POLE_MODULUS and abs(coll - shoot) > 0.1 * shoot, (coll, shoot)
    checked = 0
    for sp in br.special_points:
        if sp.kind not in ("LP", "PD") or sp.amplitude > 0.1:
            continue
        x0 = sp.orbit.state(0.0)
        xT, Ms = _period_map(d, sp.omega, x0)
        assert np.max(np.abs(xT - x0)) < 1e-7 * np.max(np.abs(x0)), (sp.kind, sp.omega)
        target = 1.0 if sp.kind == "LP" else -1.0
        assert np.min(np.abs(np.linalg.eigvals(Ms) - target)) < 1e-6, (sp.kind, sp.omega)
        checked += 1
    assert checked >= 3
