"""The distributed rod's frequency response: the mesh adapted to the period along the branch,
the Newton-chord corrector and its residual-only evaluation, and the second derivatives of
its stage blocks (docs/distributed.md 8.2).

Independent references: the stage blocks, their second derivatives and the full
linearization the shortcuts replace (the same quantities computed the long way: the
compiled graphs, their reverse derivative), and orbits and special points on one
fixed mesh finer than any the adapted branch uses (the mesh of the lowest speed, as the
response was computed before the mesh adapted).
"""

from __future__ import annotations

import numpy as np
import pytest

import cranksynth as cs
from cranksynth.core import collocation as co
from cranksynth.core import sensitivity as se
from cranksynth.core._compile import compiled
from cranksynth.core.collocation import starts
from cranksynth.core.continuation.options import ContinuationOptions, TongueOptions

#: The default rod (tests/rods.py, Design.from_physical(..., model="distributed")), rounded.
ROD = dict(S=0.5, xi=0.01, mu2=0.02, eta=0.00231, alpha2=3.06, alpha3=1.0)


def rod(degree: int):
    return cs.models.distributed_rod(1, degree=degree, axial_degree=degree).at(**ROD)


def test_value_function_is_the_stage_blocks_first_column():
    model = cs.models.distributed_rod(1)
    rng = np.random.default_rng(5)
    p = np.asarray(model.at(**ROD).vector(1.3), float)
    fv, fb = compiled(model.stage_value_function()), co.stage_function(model, None)
    for _ in range(3):
        x, t = 1e-2 * rng.standard_normal(model.n), float(rng.uniform(0, 5))
        f, blk = np.asarray(fv(t, x, p)).ravel(), np.asarray(fb(t, x, p))
        assert np.max(np.abs(f - blk[0])) <= 1e-13 * np.max(np.abs(blk[0]))


def test_blas_assembled_stage_blocks_are_the_compiled_graphs():
    """The collocation's evaluator (the force Jacobians assembled by field-pair BLAS products
    over all stage points, rod/distributed_blocks.py) against the compiled MX graph that
    assembles them per point with sparse products: every column to rounding."""
    model = cs.models.distributed_rod(1)
    rng = np.random.default_rng(7)
    p = np.asarray(model.at(**ROD).vector(1.3), float)
    count = 6
    t = rng.uniform(0, 5, count)
    x = 1e-2 * rng.standard_normal((count, model.n))
    for cols in (None, (model.np - 1,)):
        fb = co.stage_function(model, cols)
        ref = np.stack([np.asarray(fb(t[i], x[i], p)).T for i in range(count)])   # (count, n, width)
        got = model.stage_block_evaluator(count, cols)(t, x, p)
        assert got.shape == ref.shape
        scale = np.maximum(np.abs(ref).max(axis=(0, 1)), 1e-300)                # per column
        assert np.max(np.abs(got - ref).max(axis=(0, 1)) / scale) <= 1e-13
    assert co.stage_evaluator(model, count, None).__class__.__name__ == "StageBlocks"


@pytest.mark.parametrize("machine", ["plain", "offset and slider force"])
def test_node_function_second_derivatives_are_the_compiled_graphs_reverse_sweep(machine):
    """The sensitivities' gradients of W : df/dx (rod/distributed_blocks.StageSeconds: node
    functions mapped over all nodes, weights by the transposed Khatri-Rao products) against
    the reverse derivative of the compiled MX graph (sensitivity.stage_second_function,
    the reference kept for it): every column to rounding, at states with deflections of a
    tenth of the rod (where the geometric nonlinearity counts) and random weights; also
    with a pin offset and a slider force (docs/slider-force.md)."""
    if machine == "plain":
        model, rod_values = cs.models.distributed_rod(1), ROD
    else:
        force = cs.SliderForce(crank_angle_deg=[0, 90, 180, 270, 360], force=[0.01, 0.03, 0.0, 0.02, 0.01])
        model, rod_values = cs.models.distributed_rod(1, slider_force=force), {**ROD, "offset": 0.05}
    rng = np.random.default_rng(11)
    F = se.stage_second_function(model)
    count = 5
    ev = model.stage_second_evaluator(count)
    for omega, amp in ((1.3, 1e-2), (2.1, 1e-1)):
        p = np.asarray(model.at(**rod_values).vector(omega), float)
        t = rng.uniform(0, 5, count)
        x = amp * rng.standard_normal((count, model.n))
        W = rng.standard_normal((count, model.n, model.n))
        ref = np.stack([np.asarray(F(t[i], x[i], p, W[i])).ravel() for i in range(count)])
        got = ev(t, x, p, W)
        assert got.shape == ref.shape == (count, 2 + model.n + model.np)
        scale = np.maximum(np.abs(ref).max(axis=0), 1e-300)                       # per column
        assert np.max(np.abs(got - ref).max(axis=0) / scale) <= 1e-12
    assert se._stage_seconds(model, 96).__class__.__name__ == "StageSeconds"


@pytest.mark.slow
def test_a_short_tongue_is_the_one_the_graphs_second_derivatives_give(monkeypatch):
    """A step each way of the default rod's PD curve in (Omega, xi) with the node-function
    second derivatives and with the compiled graph's reverse sweep (the reference path,
    ``stage_second_function``): the same points to 1e-9.  (Later steps need not be the
    same: their size follows the corrector's iteration count, 3 to 7 there, and the
    rounding of either path can change it by one.)"""
    system = rod(10)
    opts = TongueOptions(max_steps=1)

    def curve():
        return cs.tongue(system, "xi", bounds=(0.0, 0.0125), omega=(1.7878, 2.2623), options=opts)

    new = curve()
    monkeypatch.setattr(se, "_stage_seconds", lambda model, count: None)
    ref = curve()
    assert new.values.shape == ref.values.shape == (3,)
    assert np.max(np.abs(new.values - ref.values)) <= 1e-9
    assert np.max(np.abs(new.omega - ref.omega)) <= 1e-9
    assert np.max(np.abs(new.x0 - ref.x0)) <= 1e-9 * np.max(np.abs(ref.x0))


def test_residuals_and_the_cached_stage_solve_equal_the_linearizations():
    system = cs.models.distributed_rod(1).at(**ROD)            # the shipped degree (compiled once)
    S = co.collocation_system(system.model, 4, 24, 1)
    # the linear response (the model's guess), perturbed: any state will do
    x, K = starts.model_guess(S, system, 1.2)
    rng = np.random.default_rng(2)
    x = x + 1e-4 * rng.standard_normal(x.shape)
    K = K * (1 + 1e-4 * rng.standard_normal(K.shape))
    p = np.asarray(system.vector(1.2), float)
    lin = S.linearize(x, K, p, (system.model.np - 1,))
    R, C = S.residuals(x, K, p)
    assert np.max(np.abs(R - lin.R)) <= 1e-13 * np.max(np.abs(lin.R)) + 1e-12
    assert np.max(np.abs(C - lin.C)) <= 1e-15
    # the chord's LU-cached solve against the batched solve of the full linearization
    a = lin.stages.solve_vector(lin.R)
    assert np.max(np.abs(a - lin.a)) <= 1e-10 * np.max(np.abs(lin.a))


def test_adapted_response_orbits_are_the_fine_fixed_mesh_orbits():
    """Over 0.3..0.7 the period shrinks by 2.3: the mesh goes from 53 intervals to 24 and
    every point (corrected by the chord, some after a remesh) is the orbit that a fixed mesh of
    64 intervals gives at its speed, to the discretization's accuracy."""
    system = rod(4)
    br = cs.frequency_response(system, omega=(0.3, 0.7))
    assert br.complete
    meshes = [s.shape[0] for s in br.states]
    assert meshes[0] == 53 and meshes[-1] == 24 and len(set(meshes)) >= 3, meshes
    fine = co.CollocationOptions(ntst=64)
    for i in (len(br) // 3, len(br) - 2):
        orb = br.orbit(i)
        assert orb.ntst == meshes[i]
        # converged where the branch stored it: a Newton step from it moves no state by
        # more than 1e-10 of its size (the residual itself is no measure here: the
        # stiff axial rows make a residual of 3e-8 out of a state error of 5e-12)
        S = co.collocation_system(system.model, 4, orb.ntst, 1)
        p = np.asarray(system.vector(float(br.omega[i])), float)
        dx, dK, _ = S.newton_step(S.linearize(br.states[i], br.stages[i], p))
        assert np.abs(dx).max() < 1e-10 * np.abs(br.states[i]).max()
        assert np.abs(dK).max() < 1e-10 * np.abs(br.stages[i]).max()
        ref = cs.periodic_orbit(system, float(br.omega[i]), options=fine)
        assert abs(orb.harmonic(1, mode=1) - ref.harmonic(1, mode=1)) < 1e-9 * abs(ref.harmonic(1, mode=1))
        # the resolved (flexural) multipliers; the overdamped ones are ~0 on any mesh
        lead, lead_ref = (sorted(m[np.abs(m) > 1e-2], key=lambda z: (abs(z), z.imag))
                          for m in (orb.multipliers, ref.multipliers))
        assert len(lead) == len(lead_ref) == 2 and np.allclose(lead, lead_ref, atol=1e-8), (lead, lead_ref)


@pytest.mark.slow
def test_adapted_response_special_points_are_the_fixed_mesh_ones(full):
    """The folds of the default rod (degree 5 keeps it cheap) located on the adapted branch
    against one fixed mesh of 64 intervals over the whole range (the old way, with a finer mesh
    than the 53 the lowest speed sets): within 1e-7, the accuracy of the 24-interval mesh there
    (docs/distributed.md 8.2 measures 8.5e-8 at the lower fold, degree 10)."""
    if not full:
        pytest.skip("two responses, about 12 s in all, unless CRANKSYNTH_FULL=1")
    system = rod(5)
    adapted = cs.frequency_response(system, omega=(0.3, 1.0))
    fixed = cs.frequency_response(system, omega=(0.3, 1.0),
                                  options=ContinuationOptions(collocation=co.CollocationOptions(ntst=64)))
    a = [(sp.kind, sp.omega) for sp in adapted.special_points]
    b = [(sp.kind, sp.omega) for sp in fixed.special_points]
    assert [k for k, _ in a] == [k for k, _ in b] == ["LP", "LP"], (a, b)
    assert all(sp.orbit.ntst == 24 for sp in adapted.special_points)
    assert max(abs(x - y) for (_, x), (_, y) in zip(a, b, strict=True)) < 1e-7, (a, b)


def test_adapt_mesh_option_is_checked_and_an_explicit_mesh_stays_fixed():
    with pytest.raises(cs.ParameterError, match="adapt_mesh"):
        ContinuationOptions(adapt_mesh="yes")
    br = cs.frequency_response(rod(4), omega=(0.5, 0.6),
                               options=ContinuationOptions(collocation=co.CollocationOptions(ntst=30)))
    assert {s.shape[0] for s in br.states} == {30}
    # the single-mode model keeps its one mesh (its numbers are golden)
    br1 = cs.frequency_response(cs.case(5), omega=(0.3, 0.7))
    assert br1.states.ndim == 3 and br1.states.shape[1] == 53


def test_a_branch_rebuilds_its_orbits_with_one_blas_thread(monkeypatch):
    """Branch.orbit linearizes the point's many small blocks: with OpenBLAS's threads
    competing for busy cores one linearization of the default rod took 0.3 to 0.7 s
    instead of 20 ms (the distributed report's harmonics section).  It runs with one thread
    and restores the caller's count."""
    from cranksynth._util import blas

    libs = blas._libraries()
    if not libs or max(g() for g, _ in libs) < 2:
        pytest.skip("no multithreaded OpenBLAS loaded")
    br = cs.frequency_response(cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed"), omega=(0.5, 0.6))
    seen = []
    linearize = co.System.linearize

    def recording(self, *a, **kw):
        seen.append(max(g() for g, _ in libs))
        return linearize(self, *a, **kw)

    monkeypatch.setattr(co.System, "linearize", recording)
    before = [g() for g, _ in libs]
    orb = br.orbit(len(br) // 2)
    assert seen == [1]
    assert [g() for g, _ in libs] == before
    assert abs(orb.omega - br.omega[len(br) // 2]) == 0.0
