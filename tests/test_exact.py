"""The reduced exact rod (variant "exact", cranksynth.rod.exact; docs/exact.md).

Fast: the closed-form projections against quadrature, the series of the exact strains
against the exact expressions, the equations at the undeformed rod against the rigid-body
loads and the modal stiffness and damping, the term-by-term equations against the AD of
the Lagrangian, the stage-by-stage orbit against the interval function's, bad input.  Slow:
the chord corrector's special points against full Newton's, periodic orbits against the
distributed rod as eta -> 0 (Richardson in eta^2 from 0.0025 and 0.00125).
"""

import math

import casadi as ca
import numpy as np
import pytest

import cranksynth as cs
from cranksynth.rod import distributed as Dm
from cranksynth.rod import exact as E

PI = math.pi


# --------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------

@pytest.mark.parametrize("modes", [0, 9, 2.5, True])
def test_exact_modes_outside_1_to_8_name_the_field(modes):
    with pytest.raises(cs.ParameterError, match=r"modes.*1\.\.8"):
        cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact", modes=modes)


def test_unknown_variant_names_the_choices():
    with pytest.raises(cs.ParameterError, match=r"variant.*'printed'.*'galerkin'.*'exact'.*'distributed'"):
        cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exakt")


def test_exact_design_configures_its_model():
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact", modes=3)
    assert d.model.n == 6 and d.model.variant == "exact" and d.model.name == "rod-exact-3"
    assert cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact", modes=1).model.name == "rod-exact-1"
    # without modes: the Design's default mode count (cranksynth.rod.params.DEFAULT_MODES)
    assert cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact").model.name == "rod-exact-3"


# --------------------------------------------------------------------------
# closed forms against quadrature
# --------------------------------------------------------------------------

def _quad(n=400):
    x, w = np.polynomial.legendre.leggauss(n)
    return (x + 1) / 2, w / 2


def test_gram_matrix_is_the_basis_integrals():
    x, w = _quad()
    kmax = 12
    B = np.vstack([np.ones_like(x), x] + [np.sin(k * PI * x) for k in range(1, kmax + 1)])
    np.testing.assert_allclose(E.gram(kmax), (B * w) @ B.T, atol=1e-14)


def test_series_products_are_the_pointwise_products():
    rng = np.random.default_rng(1)
    a, b = list(rng.normal(size=5)), list(rng.normal(size=4))
    x = np.linspace(0, 1, 13)

    def cos_series(c):
        return sum(ck * np.cos(k * PI * x) for k, ck in enumerate(c) if ck is not None)

    def sin_series(c):
        return sum(ck * np.sin(k * PI * x) for k, ck in enumerate(c) if ck is not None)

    np.testing.assert_allclose(cos_series(E.cos_product(a, b)), cos_series(a) * cos_series(b), atol=1e-13)
    np.testing.assert_allclose(cos_series(E.sin_sin_product(a, b)), sin_series(a) * sin_series(b), atol=1e-13)
    np.testing.assert_allclose(sin_series(E.sin_cos_product(a, b, 8)), sin_series(a) * cos_series(b),
                               atol=1e-13)


def _energy_function(N):
    jet, q, qd = ca.SX.sym("jet", len(E.JET)), ca.SX.sym("q", N), ca.SX.sym("qd", N)
    pv = ca.SX.sym("p", len(E.PARAMETERS))
    e = E.energies(jet, q, qd, {k: pv[i] for i, k in enumerate(E.PARAMETERS)}, N)
    return ca.Function("e", [jet, q, qd, pv], [e["delta"], e["w"], e["strain"]])


@pytest.mark.parametrize("scale", [0.02, 0.04])
def test_foreshortening_and_strain_energy_against_the_exact_integrals(scale):
    """delta = int (1 - sqrt(1 - v_x^2)) with v(1) = w = delta tan(phi), and the strain energy
    (1/(2 pi^4)) int v_xx^2 / (1 - v_x^2) of the inextensible rod (theta = asin v_x), by
    quadrature and a fixed-point iteration on w: the model's series leave O(q^6) and O(q^8)
    (relative O(v_x^4) and O(v_x^6)); the bounds fail if a series term is wrong (an error in
    the v_x^4 term of delta would be relative O(v_x^2))."""
    N = 3
    rng = np.random.default_rng(7)
    q = scale * rng.normal(size=N) / np.arange(1, N + 1)
    f = _energy_function(N)
    xi, om, t = 0.3, 1.3, 0.7
    jet = np.array(E.kinematics(t, xi, om)).ravel()
    T = jet[E.JET.index("T")]
    delta, w, strain = (float(v) for v in f(jet, q, np.zeros(N), [0.5, xi, 0.02, 0, 0, om]))
    x, wq = _quad()
    n = np.arange(1, N + 1)
    vx0 = np.cos(np.outer(x, n) * PI) @ (n * PI * q)
    vxx = -np.sin(np.outer(x, n) * PI) @ ((n * PI) ** 2 * q)
    ww = 0.0
    for _ in range(50):
        d_exact = wq @ (1 - np.sqrt(1 - (vx0 + ww) ** 2))
        ww = T * d_exact
    vmax = np.max(np.abs(vx0))
    # the first terms left out: (1/16) int v_x^6 of delta (relative O(v_x^4)), v_xx^2 v_x^6 of theta_x^2
    assert abs(delta - d_exact) < vmax**4 * d_exact
    assert abs(w - ww) < vmax**4 * abs(ww)
    u_exact = wq @ (vxx**2 / (1 - vx0**2)) / (2 * PI**4)
    assert abs(strain - u_exact) < 2 * vmax**6 * u_exact


def test_equations_at_the_undeformed_rod():
    """At q = q' = 0: M = I/2 exactly, and F_n = -(a_y loads projected) = -(gamma s_n + phi'' c_n)
    with the rigid-body transverse acceleration a_y = -xi Omega^2 sin(Omega t - phi) + phi'' x
    (exact kinematics, closed forms in numpy); dF/dq = -n^4/2 and dF/dq' = -mu2 n^4 at xi -> 0."""
    N = 4
    f = E.equations_function(N)
    n = np.arange(1, N + 1)
    s = (1 - (-1.0) ** n) / (n * PI)
    c = -((-1.0) ** n) / (n * PI)
    for xi, om, t in ((0.3, 1.7, 0.4), (0.05, 0.6, 2.9)):
        pv = [0.5, xi, 0.02, 0, 0, om]
        M, F = (np.array(v) for v in f(E.kinematics(t, xi, om), np.zeros(N), np.zeros(N), pv))
        np.testing.assert_allclose(M, np.eye(N) / 2, atol=1e-15)
        th = om * t
        phi = -np.arcsin(xi * np.sin(th))
        r = np.cos(phi)
        phidd = xi * (1 - xi**2) * om**2 * np.sin(th) / r**3
        gamma = -xi * om**2 * np.sin(th - phi)
        np.testing.assert_allclose(F.ravel(), -(gamma * s + phidd * c), rtol=1e-12, atol=1e-15)
    q, qd = ca.SX.sym("q", N), ca.SX.sym("qd", N)
    pv = [0.5, 0.0, 0.03, 0.0, 0.0, 1.2]
    Fs = f(E.kinematics(0.3, 0.0, 1.2), q, qd, pv)[1]
    Jq = np.array(ca.Function("j", [q, qd], [ca.jacobian(Fs, q)])(np.zeros(N), np.zeros(N)))
    Jd = np.array(ca.Function("j", [q, qd], [ca.jacobian(Fs, qd)])(np.zeros(N), np.zeros(N)))
    np.testing.assert_allclose(Jq, -np.diag(n**4.0) / 2, atol=1e-12)
    np.testing.assert_allclose(Jd, -0.03 * np.diag(n**4.0), atol=1e-12)


def _rhs_and_jacobian(equations, N):
    """(t, x, p) -> (f, df/dx) of x' = (q', M^-1 F) from an equations function (jet, q, q', p)."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2 * N), ca.SX.sym("p", len(E.PARAMETERS))
    M, F = equations(E.kinematics(t, p[1], p[5]), x[:N], x[N:], p)
    f = ca.vertcat(x[N:], ca.solve(M, F))
    return ca.Function("f", [t, x, p], [f, ca.jacobian(f, x)])


@pytest.mark.parametrize("N", [1, 2, 3])
def test_term_by_term_equations_are_the_lagrangians(N):
    """The equations assembled term by term from the fields' series (equations_function, what
    the model runs) against CasADi's AD of the Lagrangian (d^2 L/dq'^2, dL/dq - d/dt dL/dq'
    - dR/dq'; _lagrangian_equations_function) at random states, times and parameters, with
    the amplitudes of a primary resonance and beyond (|q| to 0.2): M, F, the right-hand side
    and its state Jacobian to 1e-12 relative (the sixth-order terms are 1e-3 of F there, so
    a wrong or missing term shows far above rounding)."""
    rng = np.random.default_rng(24 + N)
    new, old = E.equations_function(N), E._lagrangian_equations_function(N)
    fn, fo = _rhs_and_jacobian(new, N), _rhs_and_jacobian(old, N)
    for _ in range(6):
        t = rng.uniform(0, 20)
        p = [rng.uniform(0, 2), rng.uniform(0.001, 0.3), rng.uniform(0, 0.1), rng.uniform(0, 0.05),
             rng.uniform(0, 0.05), rng.uniform(0.1, 5)]
        x = rng.normal(0, 0.1, 2 * N) / np.tile(np.arange(1, N + 1), 2)
        jet = E.kinematics(t, p[1], p[5])
        for a, b in zip(new(jet, x[:N], x[N:], p), old(jet, x[:N], x[N:], p), strict=True):
            a, b = np.array(a), np.array(b)
            assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))
        for a, b in zip(fn(t, x, p), fo(t, x, p), strict=True):
            a, b = np.array(a), np.array(b)
            assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))


@pytest.mark.parametrize("N", [1, 2, 3])
def test_stage_block_is_the_forward_derivative_of_the_rhs(N):
    """The stage block the collocation compiles (stage_block_function: f with its x, p and t
    Jacobians, common subexpressions eliminated, transposed) against CasADi's plain forward
    derivative of rhs, at random states, times and parameters: every column to 1e-12 of its
    group's largest entry; the block of omega's column alone is those columns of the full one
    (to rounding: its common subexpressions are eliminated in another order)."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2 * N), ca.SX.sym("p", len(E.PARAMETERS))
    f = E.rhs(t, x, p, N)
    plain = ca.Function("plain", [t, x, p], [f, ca.jacobian(f, x), ca.jacobian(f, p), ca.jacobian(f, t)])
    full, omega = E.stage_block_function(N), E.stage_block_function(N, (5,))
    rng = np.random.default_rng(240 + N)
    for _ in range(5):
        tv = rng.uniform(0, 20)
        pv = [rng.uniform(0, 2), rng.uniform(0.001, 0.3), rng.uniform(0, 0.1), rng.uniform(0, 0.05),
              rng.uniform(0, 0.05), rng.uniform(0.1, 5)]
        xv = rng.normal(0, 0.1, 2 * N) / np.tile(np.arange(1, N + 1), 2)
        blk = np.array(full(tv, xv, pv)).T                       # (2N, 1 + 2N + 6 + 1)
        for got, want in zip(np.split(blk, [1, 1 + 2 * N, 1 + 2 * N + 6], axis=1),
                             (np.array(v) for v in plain(tv, xv, pv)), strict=True):
            assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))
        sub = np.array(omega(tv, xv, pv)).T
        cols = blk[:, [*range(1 + 2 * N), 1 + 2 * N + 5, 1 + 2 * N + 6]]
        assert np.max(np.abs(sub - cols)) <= 1e-13 * np.max(np.abs(cols))


def _logging_compiler(tmp_path, monkeypatch, fail: bool = False):
    """An empty kernel cache and a compiler that logs its arguments, one call a line (and
    fails without compiling when ``fail``)."""
    import shutil

    log = tmp_path / "calls"
    cc = tmp_path / "cc"
    run = "exit 1" if fail else f'exec {shutil.which("cc") or shutil.which("gcc")} "$@"'
    cc.write_text(f'#!/bin/sh\necho "$@" >> {log}\n{run}\n')
    cc.chmod(0o755)
    monkeypatch.setenv("CRANKSYNTH_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(cc))
    monkeypatch.delenv("CRANKSYNTH_JIT", raising=False)
    monkeypatch.delenv("CRANKSYNTH_COMPILE_TIMEOUT", raising=False)
    return log, tmp_path / "cache"


def test_one_library_serves_every_parameter_column_set(tmp_path, monkeypatch):
    """The staged exact rod's stage evaluation (stage_block_evaluator) for omega's column, for
    (xi, omega) and for all against the virtual machine's evaluation of the uncompiled block of
    those columns alone (stage_block_function(columns)), at random points: every entry to 1e-13
    of the largest (the column sets' graphs eliminate common subexpressions in another order);
    all three from one compiled library, built at the default level (N = 2)."""
    from cranksynth.core import _compile

    log, cache = _logging_compiler(tmp_path, monkeypatch)
    # a model of its own (not the shared one another test may have compiled already)
    model = type(cs.Design(S=0.5, xi=0.01, mu2=0.02, modes=2).model)("exact", 2, 1e-3)
    rng = np.random.default_rng(91)
    count, n = 7, model.n
    t = rng.uniform(0, 20, count)
    x = rng.normal(0, 0.05, (count, n))
    p = np.array([0.5, 0.03, 0.02, 0.01, 0.01, 1.7])
    for columns in ((5,), (1, 5), None):
        got = model.stage_block_evaluator(count, columns)(t, x, p)
        vm = model.stage_block_function(columns)
        want = np.stack([np.array(vm(t[i], x[i], p)).T for i in range(count)])
        assert got.shape == want.shape == (count, n, 2 + n + (6 if columns is None else len(columns)))
        assert np.max(np.abs(got - want)) <= 1e-13 * np.max(np.abs(want))
    lib = _compile.library_path(model.stage_block_function(None))
    assert [f.name for f in cache.glob("*.so")] == [lib.name]
    calls = log.read_text().splitlines()
    assert len(calls) == 1 and calls[0].split()[0] == "-O1"


def test_stage_kernels_of_the_mode_count_checks_are_built_at_O0(tmp_path, monkeypatch):
    """N = 4 (O0_MODES: 4 and 5, the checks of the default N = 3): the stage kernel started for
    a mode count's check reaches the compiler with -O0 (a compiler that fails at once: only its
    arguments are looked at, and the failure falls back to the virtual machine with the one
    warning)."""
    from cranksynth.core import _compile
    from cranksynth.rod.reduced_model import O0_MODES, start_stage_kernel

    log, _ = _logging_compiler(tmp_path, monkeypatch, fail=True)
    monkeypatch.setattr(_compile, "_warned", False)
    four = type(cs.Design(S=0.5, xi=0.01, mu2=0.02, modes=4).model)("exact", O0_MODES[0], 1e-3)
    start_stage_kernel(four)
    graph = four.stage_block_function(None)
    with pytest.warns(RuntimeWarning, match="compiling stage_rod_exact_4_offset"):
        assert _compile.compiled(graph) is graph
    calls = log.read_text().splitlines()
    assert len(calls) == 1 and calls[0].split()[0] == "-O0"


def test_second_derivative_kernel_is_the_stage_blocks_reverse_sweep(monkeypatch):
    """The staged exact rod's own second derivatives (stage_second_evaluator: the SX graph of
    W : df/dx and its gradient, compiled) against the generic form of cranksynth.core.sensitivity
    (the reverse derivative of the stage block's call, here in the virtual machine) at random
    points and weights: every entry to 1e-12 of the largest."""
    from cranksynth.core import sensitivity
    from cranksynth.rod.reduced_model import StagedExactRodModel

    model = StagedExactRodModel("exact", 2, 1e-3)
    rng = np.random.default_rng(17)
    count, n = 6, model.n
    t = rng.uniform(0, 20, count)
    x = rng.normal(0, 0.05, (count, n))
    p = np.array([0.5, 0.03, 0.02, 0.01, 0.01, 1.7])
    W = rng.normal(size=(count, n, n))
    got = model.stage_second_evaluator(count)(t, x, p, W)
    monkeypatch.setenv("CRANKSYNTH_JIT", "0")
    generic = sensitivity.stage_second_function(model)
    want = np.stack([np.array(generic(t[i], x[i], p, W[i])).ravel() for i in range(count)])
    assert got.shape == want.shape == (count, 2 + n + 6)
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))


def test_staged_rods_multiplier_gradient_is_the_finite_differences():
    """d det(M + I)/dp of a two-mode exact-rod orbit (the second derivatives of
    cranksynth.core.sensitivity through the model's own kernel) against central differences of
    orbits on the same mesh, h = 1e-6: 1e-5 relative (tests/test_sensitivity.py's bound)."""
    from cranksynth.core import sensitivity
    from cranksynth.core.collocation import CollocationOptions

    d = cs.Design(S=0.5, xi=0.03, mu2=0.02, mu3=0.01, mu4=0.05, modes=2)
    omega = 1.6
    orb = cs.periodic_orbit(d, omega)
    g = sensitivity.monodromy_function_gradient(orb, "PD")
    opts = CollocationOptions(ntst=orb.ntst)
    eye = np.eye(orb.monodromy.shape[0])

    def val(design, om):
        return np.linalg.det(cs.periodic_orbit(design, om, guess=orb, options=opts).monodromy + eye)

    h = 1e-6
    fd = []
    for name in ("S", "xi", "mu2", "mu3", "mu4", "omega"):
        if name == "omega":
            fd.append((val(d, omega + h) - val(d, omega - h)) / (2 * h))
        else:
            v = getattr(d, name)
            up, down = d.replace(**{name: v + h}), d.replace(**{name: v - h})
            fd.append((val(up, omega) - val(down, omega)) / (2 * h))
    fd = np.array(fd)
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-7 * np.abs(fd).max())


@pytest.mark.slow
def test_eight_mode_stage_block_compiles(tmp_path, monkeypatch):
    """The largest model, N = 8 (5 MB of C): compiled natively (not left to the virtual
    machine, 20x slower) in under 60 s of compiler CPU (29 s measured at -O1), and the
    library evaluates the graph the virtual machine does, to 1e-12."""
    import resource

    from cranksynth.core import _compile
    monkeypatch.setenv("CRANKSYNTH_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("CRANKSYNTH_JIT", raising=False)
    monkeypatch.delenv("CRANKSYNTH_COMPILE_TIMEOUT", raising=False)
    graph = E.stage_block_function(8, None, "stage_exact_rod_8_test")

    def children():
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        return r.ru_utime + r.ru_stime

    c0 = children()
    native = _compile.compiled(graph)
    compiler_cpu = children() - c0
    assert native.class_name() != graph.class_name()          # the loaded library
    lib = _compile.library_path(graph)
    assert lib.exists()
    assert compiler_cpu < 60.0, compiler_cpu
    rng = np.random.default_rng(8)
    for _ in range(3):
        xv = rng.normal(0, 0.05, 16) / np.tile(np.arange(1, 9), 2)
        args = (rng.uniform(0, 20), xv, [0.5, 0.05, 0.02, 0.01, 0.01, rng.uniform(0.3, 5)])
        a, b = np.array(native(*args)), np.array(graph(*args))
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))


def test_stagewise_orbit_is_the_interval_functions(monkeypatch):
    """The model's own stage evaluation (stage_block_function, second-order stages) against
    the collocation's interval function built from the model's expression (the same
    equations through the other discretization code path): orbit and multipliers at a
    point of the primary resonance's upper branch, to Newton's tolerance."""
    from cranksynth.rod.reduced_model import ExactRodModel
    monkeypatch.setenv("CRANKSYNTH_JIT", "0")       # the reference's interval function: VM
    values = dict(S=0.5, xi=0.02, mu2=0.02, mu3=0.01, mu4=0.01)
    staged = cs.Design(**values, variant="exact", modes=2)
    plain = ExactRodModel("exact", 2).at(**values)
    assert staged.model.position_states == 2 and hasattr(staged.model, "stage_block_function")
    assert not hasattr(plain.model, "stage_block_function")
    assert not hasattr(cs.Design(**values, variant="exact", modes=1).model, "stage_block_function")
    a, b = cs.periodic_orbit(staged, omega=1.2), cs.periodic_orbit(plain, omega=1.2)
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-10 * np.abs(b.x).max())
    np.testing.assert_allclose(np.sort_complex(a.multipliers), np.sort_complex(b.multipliers), atol=1e-9)


@pytest.mark.slow
def test_chord_corrector_finds_the_special_points_of_full_newton():
    """The model's right-hand side alone (stage_value_function) turns on the continuation's
    Newton-chord corrector: the frequency response of 2 modes (Table 6.1 case 5) against the
    same model without it (full Newton at every corrector step): the same LP and PD to 1e-8
    (measured 3e-10)."""
    from cranksynth.rod.reduced_model import ExactRodModel, StagedExactRodModel

    class FullNewton(ExactRodModel):
        stage_block_function = StagedExactRodModel.stage_block_function

    values = dict(S=0.5, xi=0.01, mu2=0.02, mu3=0.0, mu4=0.0)
    a = cs.frequency_response(cs.Design(**values, variant="exact", modes=2), omega=(0.3, 3.0))
    b = cs.frequency_response(FullNewton("exact", 2).at(**values), omega=(0.3, 3.0))
    assert a.complete and b.complete
    kinds = [sp.kind for sp in a.special_points]
    assert kinds == [sp.kind for sp in b.special_points] == ["LP", "LP", "PD", "PD"]
    np.testing.assert_allclose([sp.omega for sp in a.special_points], [sp.omega for sp in b.special_points],
                               rtol=0, atol=1e-8)


# --------------------------------------------------------------------------
# against the distributed rod as eta -> 0 (slow)
# --------------------------------------------------------------------------

def chord_distance_orbit(design, omega, samples=512):
    """max |v| and the amplitudes of harmonics 1..3 of the distributed rod's material mid-point
    distance from the line through the two pins (its fields, not the frame's deflection)."""
    o = cs.periodic_orbit(design, omega=omega)
    ts = np.arange(samples) * (2 * PI / omega) / samples
    pv = dict(S=design.S, xi=design.xi, mu2=design.mu2, mu3=design.mu3, mu4=design.mu4, omega=omega,
              eta=design.eta, alpha2=design.alpha2, alpha3=design.alpha3)
    fun = Dm.field_function(design.model.disc, (0.5, 1.0))
    X = np.array([o.state(t) for t in ts])
    out = fun.map(samples)(ts[None, :], X.T, np.repeat(Dm.parameter_vector(pv)[:, None], samples, 1))
    u, v = np.array(out[0]), np.array(out[1])
    d = (v[0] * (1 + u[1]) - (0.5 + u[0]) * v[1]) / np.hypot(1 + u[1], v[1])
    F = np.fft.rfft(d) / samples
    return np.array([np.max(np.abs(d))] + [2 * abs(F[k]) for k in (1, 2, 3)])


#: Points of this test (none of the issue's): (S, xi, mu2, mu3, mu4, Omega).
POINTS = [(1.0, 0.02, 0.03, 0.0, 0.0, 0.5),      # the superharmonic region below Omega = 1/2
          (1.0, 0.02, 0.03, 0.0, 0.0, 1.05),     # above the primary resonance, max|v| 0.06
          (0.2, 0.08, 0.02, 0.01, 0.02, 0.7)]    # bearing and slider friction, xi 0.08


@pytest.mark.slow
@pytest.mark.parametrize("point", POINTS)
def test_exact_rod_is_the_distributed_rods_eta_to_zero_limit(point):
    S, xi, mu2, mu3, mu4, om = point
    ref = {}
    for eta in (0.0025, 0.00125):
        d = cs.Design(S=S, xi=xi, mu2=mu2, mu3=mu3, mu4=mu4, eta=eta, alpha2=3.1)
        ref[eta] = chord_distance_orbit(d, om)
    limit = ref[0.00125] + (ref[0.00125] - ref[0.0025]) / 3        # Richardson in eta^2
    exact = cs.Design(S=S, xi=xi, mu2=mu2, mu3=mu3, mu4=mu4, variant="exact", modes=3)
    o = cs.periodic_orbit(exact, omega=om)
    mine = np.array([o.amplitude] + [o.harmonic(k) for k in (1, 2, 3)])
    tol = 0.015 if limit[0] > 0.06 else 0.005
    rel = np.abs(mine / limit - 1)
    # harmonics below 1 % of max|v| are held to that tolerance of max|v|
    small = limit < 0.01 * limit[0]
    rel[small] = np.abs(mine - limit)[small] / limit[0]
    assert np.all(rel < tol), (mine, limit, rel)


@pytest.mark.slow
def test_period_doublings_of_case_5_are_the_distributed_rods_limit():
    """Table 6.1 case 5 (S = 0.5, xi = 0.01, mu2 = 0.02): the distributed rod's PDs approach
    the exact rod's as eta^2 (the difference falls by about 4 per halving of eta), and its
    extrapolated limit is within 1e-4 of them (the printed (4.21): 2e-3 and 4e-3 off)."""
    rng = (1.6, 2.5)
    pds = {}
    for eta in (0.0025, 0.00125):
        br = cs.frequency_response(cs.Design(S=0.5, xi=0.01, mu2=0.02, eta=eta, alpha2=3.1), omega=rng)
        assert br.complete
        pds[eta] = np.array([sp.omega for sp in br.special_points if sp.kind == "PD"])
    br = cs.frequency_response(cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact", modes=3), omega=rng)
    assert br.complete
    mine = np.array([sp.omega for sp in br.special_points if sp.kind == "PD"])
    assert mine.size == 2 and pds[0.0025].size == 2 and pds[0.00125].size == 2
    ratio = (pds[0.0025] - mine) / (pds[0.00125] - mine)
    assert np.all((ratio > 3.4) & (ratio < 4.6)), ratio
    limit = pds[0.00125] + (pds[0.00125] - pds[0.0025]) / 3
    assert np.all(np.abs(limit - mine) < 1e-4), (limit, mine)
