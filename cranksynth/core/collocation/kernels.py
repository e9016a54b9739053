"""The compiled CasADi functions of one collocation interval or stage point.

The stage residual of one interval (:func:`stage_residual`) and the functions built from
it: the interval function ``[R | dR/dK | dR/dx | dR/dp]^T`` and, for small stage blocks
(``n ncol <= CONDENSE_MAX``), the condensed interval function with the stage elimination in
compiled code; the stage function (the right-hand side and its derivatives at the stage
points, for large or structured models), the value function (the right-hand side alone, for
the Newton-chord corrector) and the compiled Schur kernel of a second-order model's stage
elimination; their zero-copy evaluators into numpy buffers and the background builds
(:func:`start_kernels`).  Each is cached per model (models hash by identity).
"""

from __future__ import annotations

from functools import cache

import casadi as ca
import numpy as np

from cranksynth.core._compile import c_name, compiled, compiled_keyed, start_keyed
from cranksynth.core._compile import start as start_compile
from cranksynth.core._gauss import tableau
from cranksynth.core.collocation.options import CollocationOptions
from cranksynth.core.model import Model, contract


def _cname(model: Model) -> str:
    """A C identifier for the model's compiled functions."""
    return c_name(contract(model).name)


def collocation_scheme(model: Model, options: CollocationOptions | None = None) -> str:
    """The collocation points of an orbit of a model: ``options.scheme`` where the options
    name one, else the model's own ("gauss" by default, "radau" for stiff models)."""
    if options is not None and options.scheme is not None:
        return options.scheme
    return contract(model).collocation_scheme


def model_tableau(model: Model, ncol: int,
                  scheme: str | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(c, A, b) of the ncol-stage collocation method of ``scheme`` (None: the model's)."""
    return tableau(ncol, collocation_scheme(model) if scheme is None else scheme)


def stage_residual(model: Model, ncol: int, scheme: str | None = None):
    """Symbols and the SX stage residual of one collocation interval.

    Returns ``(x_j, K_j, tau_j, h_j, p, k, R)`` with
    ``R_i = K_i - P f(P (tau_j + c_i h_j), x_j + h_j sum_l a_il K_l, p)``,
    ``P = 2 pi k / Omega``.  Every function of the interval (residual and
    Jacobians here, second derivatives in :mod:`.sensitivity`, the NLP's
    constraints in :mod:`.design.nlp`) is built from this one expression.
    """
    c, A, _ = model_tableau(model, ncol, scheme)
    n, npar = model.n, model.np
    ts, xs, ps = ca.SX.sym("t"), ca.SX.sym("x", n), ca.SX.sym("p", npar)
    f = ca.Function("f", [ts, xs, ps], [model.expression(ts, xs, ps)])
    xj = ca.SX.sym("xj", n)
    K = ca.SX.sym("K", n * ncol)
    tau = ca.SX.sym("tau")
    h = ca.SX.sym("h")
    p = ca.SX.sym("p", npar)
    k = ca.SX.sym("k")
    P = 2 * ca.pi * k / p[npar - 1]
    Ks = [K[n * i:n * (i + 1)] for i in range(ncol)]
    R = []
    for i in range(ncol):
        Xi = xj + h * sum(A[i, l] * Ks[l] for l in range(ncol))
        R.append(Ks[i] - P * f(P * (tau + c[i] * h), Xi, p))
    return xj, K, tau, h, p, k, ca.vertcat(*R)


def _graph_name(kind: str, model: Model, ncol: int, scheme: str) -> str:
    # Gauss graphs keep the names they always had (and so their cached libraries)
    return f"{kind}_{_cname(model)}_{ncol}" + ("" if scheme == "gauss" else f"_{scheme}")


@cache
def _interval_graph(model: Model, ncol: int, scheme: str | None = None) -> ca.Function:
    scheme = collocation_scheme(model) if scheme is None else scheme
    xj, K, tau, h, p, k, R = stage_residual(model, ncol, scheme)
    block = ca.densify(ca.horzcat(R, ca.jacobian(R, K), ca.jacobian(R, xj), ca.jacobian(R, p)))
    return ca.Function(_graph_name("interval", model, ncol, scheme), [xj, K, tau, h, p, k], [block.T],
                       ["x", "K", "tau", "h", "p", "k"], ["block"])


def interval_function(model: Model, ncol: int, scheme: str | None = None) -> ca.Function:
    """One interval: (x_j, K_j, tau_j, h_j, p, k) -> [R | dR/dK | dR/dx | dR/dp]^T.

    The transposed block layout makes the mapped output, read column-major
    into a C-ordered numpy array of shape (N, n m, 1 + n m + n + np), come out
    as ``[j, row, column]`` of the per-interval block: no copies or transposes.
    ``scheme``: the collocation points (None: the model's).
    """
    return _interval_function(model, ncol, collocation_scheme(model) if scheme is None else scheme)


@cache
def _interval_function(model: Model, ncol: int, scheme: str) -> ca.Function:
    return compiled(_interval_graph(model, ncol, scheme))


#: Largest stage block (n ncol) whose elimination is compiled with the
#: interval function.  The symbolic solve costs O((n m)^3) operations of
#: generated code; up to 16 (the rod's 8, four states) it makes an interval
#: function that returns the condensed blocks directly, about twice as fast
#: as numpy's batched solve of many small systems; beyond, numpy solves.
CONDENSE_MAX = 16


def condensed_interval_function(model: Model, ncol: int, scheme: str | None = None) -> ca.Function:
    """One interval: (x_j, K_j, tau_j, h_j, p, k) -> two blocks, in compiled code:

    * ``[R | a | B | E | dR/dK]^T`` with ``[a | B | E] = (dR/dK)^-1 [R | dR/dx | dR/dp]``
      (the stage elimination of the condensed Newton step);
    * ``[e | h Bm a | Phi | G]^T``: the interval's end state
      ``e = x_j + h Bm K_j``, the transfer matrix ``Phi = I - h Bm B`` and
      ``G = -h Bm E`` (``Bm`` sums the stages with the weights b).
    ``scheme``: the collocation points (None: the model's).
    """
    return _condensed_function(model, ncol, collocation_scheme(model) if scheme is None else scheme)


@cache
def _condensed_function(model: Model, ncol: int, scheme: str) -> ca.Function:
    return compiled(_condensed_graph(model, ncol, scheme))


@cache
def _condensed_graph(model: Model, ncol: int, scheme: str | None = None) -> ca.Function:
    scheme = collocation_scheme(model) if scheme is None else scheme
    xj, K, tau, h, p, k, R = stage_residual(model, ncol, scheme)
    n = model.n
    _, _, bw = model_tableau(model, ncol, scheme)
    Bm = ca.DM(np.kron(bw[None, :], np.eye(n)))
    RK = ca.jacobian(R, K)
    sol = ca.solve(RK, ca.horzcat(R, ca.jacobian(R, xj), ca.jacobian(R, p)))
    a, B, E = sol[:, 0], sol[:, 1:1 + n], sol[:, 1 + n:]
    block = ca.densify(ca.horzcat(R, sol, RK))
    mesh = ca.densify(ca.horzcat(xj + h * ca.mtimes(Bm, K), h * ca.mtimes(Bm, a),
                                 ca.DM.eye(n) - h * ca.mtimes(Bm, B), -h * ca.mtimes(Bm, E)))
    return ca.Function(_graph_name("condensed", model, ncol, scheme), [xj, K, tau, h, p, k],
                       [block.T, mesh.T], ["x", "K", "tau", "h", "p", "k"], ["block", "mesh"])


@cache
def mapped_intervals(model: Model, ncol: int, ntst: int, condensed: bool, scheme: str) -> ca.Function:
    # p and k are shared by all intervals (reduce_in), the rest is mapped.
    fun = (condensed_interval_function(model, ncol, scheme) if condensed
           else interval_function(model, ncol, scheme))
    return fun.map(f"intervals_{ntst}", "serial", ntst, [4, 5], [])


#: Stage blocks (n ncol) above this are assembled in numpy from the model's
#: right-hand side and its derivatives at the stage points, compiled per stage
#: (``stage_function``), instead of from one interval function: the interval
#: function repeats the right-hand side ncol times and densifies its
#: (n m) x (n m) Jacobian, a graph that grows as n^2 m^2 and takes minutes to
#: compile for a large model, while the stage function grows as n^2.
STAGEWISE_MIN = 48


def structured(model: Model) -> bool:
    """Whether a model provides its own stage evaluation (``stage_block_function``):
    its orbits always take the stagewise path (its expression graph is not
    meant to be differentiated as a whole)."""
    return contract(model).structured


def parameter_columns(model: Model, columns) -> tuple[int, ...] | None:
    """The parameter columns a stage evaluation computes: None for all.

    Only a structured model evaluates a subset (its parameter derivatives cost
    as much as its state Jacobian); a model built from its expression always
    computes all (they are cheap there).
    """
    if columns is None or not structured(model):
        return None
    cols = tuple(sorted({int(c) % model.np for c in columns}))
    return None if len(cols) == model.np else cols


def model_kernel(model: Model, what: str, build, level: str | None = None) -> ca.Function:
    """``compiled(build(), level)``; for a model with a ``kernel_key`` the cached library of
    the kernel ``what`` is found without building its graph
    (:func:`cranksynth.core._compile.compiled_keyed`).

    ``what`` names the kernel among the model's (its kind and columns); ``level`` as for
    :func:`cranksynth.core._compile.compiled`."""
    key = contract(model).kernel_key
    if key is None:
        return compiled(build(), level)
    return compiled_keyed(f"{what}\0{key}", build, level)


def start_model_kernel(model: Model, what: str, build, level: str | None = None) -> None:
    """Start compiling :func:`model_kernel`'s kernel in the background (returns at once);
    nothing when a model with a ``kernel_key`` has it in the index already, so a warm
    process builds no graph for it (:func:`cranksynth.core._compile.start_keyed`)."""
    key = contract(model).kernel_key
    if key is None:
        start_compile(build(), level)
        return
    start_keyed(f"{what}\0{key}", build, level)


@cache
def stage_function(model: Model, columns: tuple[int, ...] | None = None) -> ca.Function:
    """(t, x, p) -> [f | df/dx | df/dp[:, columns] | df/dt] (n x (2 + n + nc)), compiled.

    ``columns`` (from :func:`parameter_columns`): the parameters whose
    derivatives are computed, None for all.
    """
    if structured(model):
        return model_kernel(model, f"stage_block {columns}",
                            lambda: contract(model).stage_block_function(columns))
    return compiled(_stage_graph(model))


@cache
def _stage_graph(model: Model) -> ca.Function:
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", model.n), ca.SX.sym("p", model.np)
    f = model.expression(t, x, p)
    block = ca.densify(ca.horzcat(f, ca.jacobian(f, x), ca.jacobian(f, p), ca.jacobian(f, t)))
    return ca.Function(f"stage_{_cname(model)}", [t, x, p], [block.T], ["t", "x", "p"], ["block"])


def start_kernels(model: Model, ncol: int = 4) -> None:
    """Start compiling, in the background, the kernels an orbit of ``model`` uses.

    The interval function (condensed where the stage block is small enough)
    and the stage function (natural frequencies, mesh rates); returns at once
    (:func:`cranksynth.core._compile.start`).  A structured model compiles its own
    kernels when it builds them (only the compiled Schur kernel of its stage
    elimination, :func:`schur_function`, is started here), as does a model
    whose orbits take the stagewise path.
    """
    if structured(model):
        d = contract(model).position_states
        if 2 * d == model.n and schur_compiled(d, ncol, (model.np - 1,)):
            start_compile(_schur_graph(d, ncol, collocation_scheme(model)))
        return
    nm = model.n * ncol
    start_compile(_stage_graph(model))
    if nm <= STAGEWISE_MIN:
        scheme = collocation_scheme(model)
        if nm <= CONDENSE_MAX:
            start_compile(_condensed_graph(model, ncol, scheme))
        start_compile(_interval_graph(model, ncol, scheme))


@cache
def _stages_mapped(model: Model, count: int, columns: tuple[int, ...] | None = None) -> ca.Function:
    return stage_function(model, columns).map(f"stages_{count}", "serial", count, [2], [])


class Buffered:
    """Zero-copy evaluation of a mapped CasADi function of (t, x, p): inputs and
    the output live in numpy buffers (converting a CasADi DM of ~10^5 entries
    costs more than evaluating it).  ``x`` is (count, n), read column-major as
    the map's (n, count)."""

    def __init__(self, fun: ca.Function, count: int, n: int, n_par: int, out: tuple[int, ...]) -> None:
        self.buf, self.trigger = fun.buffer()
        self.t = np.zeros(count)
        self.x = np.zeros((count, n))          # column-major (n, count)
        self.p = np.zeros(n_par)
        self.out = np.zeros(out)
        for i, a in enumerate((self.t, self.x, self.p)):
            self.buf.set_arg(i, memoryview(a))
        self.buf.set_res(0, memoryview(self.out))

    def evaluate(self, t: np.ndarray, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The output at the points, in the buffer itself (overwritten by the next call)."""
        self.t[...] = t
        self.x[...] = x
        self.p[...] = p
        self.trigger()
        return self.out

    def __call__(self, t: np.ndarray, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The output at the points (a fresh array)."""
        return self.evaluate(t, x, p).copy()


class _StageEvaluator(Buffered):
    """The mapped stage function: blocks (count, n, width), column-major
    (width, n count): [point, row, column]."""

    def __init__(self, model: Model, count: int, columns: tuple[int, ...] | None) -> None:
        width = 2 + model.n + (model.np if columns is None else len(columns))
        super().__init__(_stages_mapped(model, count, columns), count, model.n, model.np,
                         (count, model.n, width))


def stage_evaluator(model: Model, count: int, columns: tuple[int, ...] | None = None):
    """The evaluator of the stage blocks at ``count`` points: ``ev(t, x, p)`` ->
    (count, n, 2 + n + nc).  The model's own ``stage_block_evaluator`` where it
    has one (the distributed rod assembles its force Jacobians by BLAS over all
    points), else the compiled :func:`stage_function` mapped over the points."""
    make = contract(model).stage_block_evaluator
    if make is not None:
        return make(count, columns)
    return _StageEvaluator(model, count, columns)


def has_values(model: Model) -> bool:
    """Whether a structured model also provides its right-hand side alone
    (``stage_value_function``): residual-only evaluations for a Newton-chord
    corrector (:meth:`System.residuals`)."""
    return structured(model) and contract(model).stage_value_function is not None


@cache
def _value_function(model: Model) -> ca.Function:
    # one graph and one library load per model, mapped for each count
    return model_kernel(model, "stage_value", contract(model).stage_value_function)


def value_function(model: Model) -> ca.Function:
    """The compiled right-hand side alone, (t, x, p) -> f (n x 1), of a model that gives it
    (``stage_value_function``, :func:`has_values`): one library per model, shared by the
    Newton-chord corrector and any caller that needs the rates alone."""
    return _value_function(model)


def start_value_kernel(model: Model) -> None:
    """Start compiling, in the background, the right-hand side alone of a model that gives
    it (``stage_value_function``: the continuation's Newton-chord corrector; returns at
    once); nothing for another model (:func:`start_model_kernel`)."""
    if has_values(model):
        start_model_kernel(model, "stage_value", contract(model).stage_value_function)


@cache
def _values_mapped(model: Model, count: int) -> ca.Function:
    return _value_function(model).map(f"values_{count}", "serial", count, [2], [])


class ValueEvaluator(Buffered):
    """The mapped right-hand side alone: (count, n)."""

    def __init__(self, model: Model, count: int) -> None:
        super().__init__(_values_mapped(model, count), count, model.n, model.np, (count, model.n))


#: Largest Schur complement (position states times stages, d m) whose elimination
#: the stagewise path runs in compiled code (:func:`schur_function`): the reduced
#: exact rod of 2 and 3 modes at ncol = 4 (8 and 12).  Its symbolic inverse grows as
#: (d m)^3 (about 11,000 instructions at 12, compiled in a few seconds); beyond,
#: numpy factorizes the Schur complements interval by interval.
SCHUR_COMPILED_MAX = 12


@cache
def _schur_graph(d: int, ncol: int, scheme: str) -> ca.Function:
    c_, A, b = tableau(ncol, scheme)
    n, m = 2 * d, ncol
    nc = 1
    width = 1 + n + nc
    F = ca.SX.sym("F", n, m * d)            # column i d + r: row d + r of f_x at stage i
    v = ca.SX.sym("v", d)
    c = ca.SX.sym("c")                      # P h
    h = ca.SX.sym("h")
    r = ca.SX.sym("r", width, n * m)        # [R | dR/dx | dR/dp]^T of the interval
    rows = [F[:, i * d:(i + 1) * d].T for i in range(m)]
    Fq = [row[:, :d] for row in rows]
    Fs = [row[:, d:] for row in rows]
    FqV = [Fq[i] * ca.repmat(v.T, d, 1) for i in range(m)]
    A2 = A @ A
    S = ca.blockcat([[(ca.DM.eye(d) if i == k else ca.DM.zeros(d, d)) - c * A[i, k] * Fs[i]
                      - c * c * A2[i, k] * FqV[i] for k in range(m)] for i in range(m)])
    Sinv = ca.inv(S)
    rt = r.T
    rq = [rt[i * n:i * n + d, :] for i in range(m)]
    rs = [rt[i * n + d:(i + 1) * n, :] for i in range(m)]
    rho = ca.vertcat(*[rs[i] + c * ca.mtimes(Fq[i], sum(A[i, l] * rq[l] for l in range(m)))
                       for i in range(m)])
    zs = ca.mtimes(Sinv, rho)
    zsi = [zs[i * d:(i + 1) * d, :] for i in range(m)]
    zq = [rq[i] + c * ca.repmat(v, 1, width) * sum(A[i, l] * zsi[l] for l in range(m)) for i in range(m)]
    sol = ca.vertcat(*[ca.vertcat(zq[i], zsi[i]) for i in range(m)])
    # the mesh blocks h sum_i b_i [a_i | B_i | E_i]: h Bm a, Phi = I - h Bm B, G = -h Bm E
    wsum = h * sum(b[i] * sol[i * n:(i + 1) * n, :] for i in range(m))
    mesh = ca.horzcat(wsum[:, 0], ca.DM.eye(n) - wsum[:, 1:1 + n], -wsum[:, 1 + n:])
    # the terms of System.rounding_levels: each stage residual's |K_i| + |P f_i| + P |f_x| |X_i|^
    # (the largest over the stages), each continuity residual's |x_j| + h |b| |K| + |x_j+1|
    x, xn, K, P = ca.SX.sym("x", n), ca.SX.sym("xn", n), ca.SX.sym("K", n * m), ca.SX.sym("P")
    Ka = ca.fabs(K)
    Ks = [Ka[i * n:(i + 1) * n] for i in range(m)]
    terms = []
    for i in range(m):
        Xa = ca.fabs(x) + h * sum(abs(A[i, l]) * Ks[l] for l in range(m))
        fxa = ca.vertcat(ca.fabs(v) * Xa[d:], ca.mtimes(ca.fabs(rows[i]), Xa))
        terms.append(Ks[i] + ca.fabs(K[i * n:(i + 1) * n] - rt[i * n:(i + 1) * n, 0]) + P * fxa)
    top = terms[0]
    for t in terms[1:]:
        top = ca.fmax(top, t)
    cont = ca.fabs(x) + h * sum(abs(b[i]) * Ks[i] for i in range(m)) + ca.fabs(xn)
    return ca.Function(f"schur_{scheme}_{d}_{ncol}", [F, v, c, h, r, x, xn, K, P],
                       [ca.densify(sol.T), ca.densify(Sinv.T), ca.densify(mesh.T),
                        ca.densify(ca.horzcat(top, cont))],
                       ["F", "v", "c", "h", "r", "x", "xn", "K", "P"], ["sol", "Sinv", "mesh", "noise"])


@cache
def schur_function(d: int, ncol: int, scheme: str) -> ca.Function:
    """One interval's reduced stage elimination and condensation, compiled:
    (F, v, c, h, r, x, xn, K, P) -> (sol^T, S^-T, mesh^T, noise).

    For a model with ``x = (q, s)``, ``q' = v s`` (:class:`SecondOrderStages`), ``d``
    position states and one parameter column: ``F`` (n x d m) holds the velocity rows
    of f_x at the m stages (column ``i d + r``: row ``d + r`` at stage i), ``c = P h``,
    ``r = [R | dR/dx | dR/dp]^T`` ((n + 2) x n m); ``sol = RK^-1 [R | dR/dx | dR/dp]``
    (= ``[a | B | E]``), ``S^-1`` the Schur complement's inverse (the chord's and the
    sensitivities' later solves) and ``mesh = [h Bm a | I - h Bm B | -h Bm E]``;
    with the interval's ends ``x``, ``xn``, its stages ``K`` and the period ``P``,
    ``noise`` (n x 2) holds the terms of :meth:`System.rounding_levels`: the largest
    over the stages of each state's stage-residual terms, and its continuity terms.
    """
    return compiled(_schur_graph(d, ncol, scheme))


@cache
def schur_mapped(d: int, ncol: int, scheme: str, ntst: int) -> ca.Function:
    return schur_function(d, ncol, scheme).map(f"schur_{ntst}", "serial", ntst, [1, 8], [])


def schur_compiled(d: int, ncol: int, columns) -> bool:
    """Whether the stagewise elimination of ``d`` position states at ``ncol`` stages,
    for the parameter ``columns`` (:func:`parameter_columns`), runs in the compiled
    Schur kernel (:func:`schur_function`: one column, d ncol <= SCHUR_COMPILED_MAX)."""
    return 0 < d * ncol <= SCHUR_COMPILED_MAX and columns is not None and len(columns) == 1


class IntervalEvaluator:
    """Zero-copy evaluation of the mapped interval function into numpy buffers."""

    def __init__(self, F: ca.Function, ntst: int, ncol: int, n: int, npar: int, condensed: bool) -> None:
        nm = n * ncol
        self.buf, self.trigger = F.buffer()
        self.x = np.zeros((ntst, n))
        self.K = np.zeros((ntst, nm))
        self.tau = np.zeros(ntst)
        self.h = np.zeros(ntst)
        self.p = np.zeros(npar)
        self.k = np.zeros(1)
        width = 2 + n + npar + nm if condensed else 1 + nm + n + npar
        self.out = np.zeros((ntst, nm, width))
        for i, a in enumerate((self.x, self.K, self.tau, self.h, self.p, self.k)):
            self.buf.set_arg(i, memoryview(a))
        self.buf.set_res(0, memoryview(self.out))
        self.mesh = None
        if condensed:
            self.mesh = np.zeros((ntst, n, 2 + n + npar))
            self.buf.set_res(1, memoryview(self.mesh))

    def __call__(self, x, K, p) -> np.ndarray:
        self.x[...] = x
        self.K[...] = K
        self.p[...] = p
        self.trigger()
        return self.out
