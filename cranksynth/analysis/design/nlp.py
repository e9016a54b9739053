"""Simultaneous collocation NLP (CasADi + IPOPT) for single-speed objectives.

Orbit unknowns (mesh states and stages at each speed) and design variables are
optimized together, the collocation equations being equality constraints:
no inner Newton solves, exact first and second derivatives by CasADi.  It
serves as a cross-check of the SCP method and as a fast path for objectives
and limits on harmonic amplitudes at fixed speeds.
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from cranksynth.analysis.design.problem import DesignProblem
from cranksynth.analysis.design.terms import DampingCost, SuperharmonicAmplitude, SuperharmonicLimit, Weighted
from cranksynth.core import sensitivity as se
from cranksynth.core.collocation import (
    CollocationOptions,
    model_tableau,
    periodic_orbit,
    stage_residual,
    structured,
)
from cranksynth.core.model import Model
from cranksynth.errors import ConvergenceError, ParameterError


@cache
def _residual(model: Model, ncol: int, scheme: str) -> ca.Function:
    # SX, not compiled: IPOPT needs CasADi's derivatives of it
    xj, K, tau, h, p, k, R = stage_residual(model, ncol, scheme)
    return ca.Function("R", [xj, K, tau, h, p, k], [R])


def _objective_parts(term):
    """(list of (weight, SuperharmonicAmplitude), list of (weight, DampingCost))."""
    if isinstance(term, Weighted):
        items = list(term.terms)
    else:
        items = [(1.0, term)]
    harm, damp = [], []
    for w, t in items:
        if isinstance(t, SuperharmonicAmplitude) and np.ndim(t.omega) == 0:
            harm.append((w, t))
        elif isinstance(t, DampingCost):
            damp.append((w, t))
        else:
            raise ParameterError("method", "nlp",
                                 "objectives made of single-speed superharmonic_amplitude and "
                                 "damping_cost terms (use method='scp' for the others)")
    return harm, damp


class NLPStatus(enum.StrEnum):
    """How IPOPT ended a :func:`solve_nlp` (its other endings raise ConvergenceError)."""

    #: IPOPT's "Solve_Succeeded": converged to its ``tol``
    SOLVED = "solved"
    #: IPOPT's "Solved_To_Acceptable_Level": converged to its ``acceptable_tol``
    ACCEPTABLE = "acceptable"


#: IPOPT's return statuses that give a result, and their :class:`NLPStatus`.
IPOPT_STATUSES = {"Solve_Succeeded": NLPStatus.SOLVED, "Solved_To_Acceptable_Level": NLPStatus.ACCEPTABLE}


@dataclass(frozen=True)
class NLPRun:
    """The end of one :func:`solve_nlp`.

    Attributes
    ----------
    z : ndarray
        The design variables, in ``problem.names`` order.
    objective : float
        The objective at ``z`` (IPOPT's value, unscaled).
    status : NLPStatus
        SOLVED or ACCEPTABLE (``message``: IPOPT's return status).
    stats : dict
        IPOPT's statistics (``return_status``, ``iter_count``, ...).
    timings : dict
        Seconds: ``total``.
    """

    z: np.ndarray
    objective: float
    status: NLPStatus
    stats: dict
    timings: dict

    @property
    def message(self) -> str:
        """One line: IPOPT's return status (``"IPOPT: Solve_Succeeded"``)."""
        return f"IPOPT: {self.stats['return_status']}"


def solve_nlp(problem: DesignProblem, collocation: CollocationOptions | None = None,
              ipopt_options: dict | None = None) -> NLPRun:
    """Solve the problem as one NLP.

    Returns
    -------
    NLPRun

    Raises
    ------
    ParameterError
        If the problem has terms this method does not support, or its model is
        evaluated by its own stage blocks (the distributed rod: the NLP needs the
        model's flat expression graph and its second derivatives, which take
        minutes to build for it; SCP and multi-start use the stage blocks).
    ConvergenceError
        If IPOPT does not report success.
    """
    model = problem.base.model
    if structured(model):
        raise ParameterError("method", "nlp", "'scp' or 'multistart' for the model "
                             f"{model.name!r}", "the simultaneous NLP differentiates the flat "
                             "expression graph, which this model replaces by its own stage blocks")
    harm, damp = _objective_parts(problem.objective)
    lims = []
    for c in problem.constraints:
        if isinstance(c, SuperharmonicLimit) and np.ndim(c.omega) == 0:
            lims.append(c)
        else:
            raise ParameterError("method", "nlp",
                                 "constraints that are single-speed superharmonic_limit terms")
    t0 = time.perf_counter()
    col = collocation or CollocationOptions()
    base = problem.base
    model = base.model
    nx = model.n
    w_out = model.output
    fields = model.design_parameters
    names = problem.names
    z = ca.MX.sym("z", len(names))
    pd = []
    for fld in fields:
        pd.append(z[names.index(fld)] if fld in names else base.value(fld))
    speeds = sorted({float(t.omega) for _, t in harm} | {float(c.omega) for c in lims})
    w_vars, w0, g_list = [z], [problem.start], []
    cn = {}
    for om in speeds:
        orb0 = periodic_orbit(problem.design(problem.start), om, options=col)
        N, m = orb0.ntst, orb0.ncol
        X = ca.MX.sym(f"x_{om}", nx, N)
        Kv = ca.MX.sym(f"K_{om}", nx * m, N)
        w_vars += [ca.vec(X), ca.vec(Kv)]
        w0 += [orb0.mesh_x[:-1].T.ravel(order="F"), orb0.stages.reshape(N, -1).T.ravel(order="F")]
        p = ca.vertcat(*pd, om)
        F = _residual(model, m, orb0.scheme).map(N, "serial")
        # the orbit's period multiple (2 for a four-stroke slider force)
        R = F(X, Kv, orb0.mesh_tau[None, :], orb0.mesh_h[None, :], ca.repmat(p, 1, N), orb0.k)
        _, _, b = model_tableau(model, m, orb0.scheme)
        Bm = np.kron(b[None, :], np.eye(nx))
        Xn = ca.horzcat(X[:, 1:], X[:, :1])
        C = X + (Bm @ Kv) * ca.repmat(ca.DM(orb0.mesh_h[None, :]), nx, 1) - Xn
        g_list += [ca.vec(R), ca.vec(C)]
        for n in {t.order for _, t in harm if float(t.omega) == om} | \
                {c.order for c in lims if float(c.omega) == om}:
            # crank order n is harmonic n k of the orbit's base frequency Omega / k
            alpha, beta = se.harmonic_weights(orb0.mesh_tau, orb0.mesh_h, m, int(n) * orb0.k,
                                              orb0.scheme)
            v0 = ca.mtimes(ca.DM(w_out[None, :]), X)             # (1, N): the primary output
            # (m, N): the output's component of the stages
            K0 = ca.vertcat(*[ca.mtimes(ca.DM(w_out[None, :]), Kv[i * nx:(i + 1) * nx, :]) for i in range(m)])
            re = ca.mtimes(v0, alpha.real) + ca.sum1(ca.sum2(K0 * ca.DM(beta.real.T)))
            im = ca.mtimes(v0, alpha.imag) + ca.sum1(ca.sum2(K0 * ca.DM(beta.imag.T)))
            cn[(om, int(n))] = (re, im)
    scale = 1.0
    amp0 = [2 * abs(complex(*[float(ca.Function("e", [ca.vertcat(*w_vars)], [q])(np.concatenate(w0)))
                              for q in cn[(float(t.omega), int(t.order))]])) for _, t in harm]
    scale = 1.0 / max(max(amp0, default=1.0), 1e-12)
    J = 0
    for w, t in harm:
        re, im = cn[(float(t.omega), int(t.order))]
        J += w * scale * 2 * ca.sqrt(re**2 + im**2 + 1e-40)
    for w, t in damp:
        for k, wk in t.weights.items():
            J += w * scale * wk * pd[fields.index(k)]
    glim = []
    for c in lims:
        re, im = cn[(float(c.omega), int(c.order))]
        glim.append((c.max_amplitude - 2 * ca.sqrt(re**2 + im**2 + 1e-40)) / c.max_amplitude)
    g_eq = ca.vertcat(*g_list)
    g = ca.vertcat(g_eq, *glim)
    wv = ca.vertcat(*w_vars)
    nlp = {"x": wv, "f": J, "g": g}
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-12,
            "ipopt.acceptable_tol": 1e-9, "ipopt.max_iter": 300, "ipopt.sb": "yes"}
    opts.update(ipopt_options or {})
    solver = ca.nlpsol("design_nlp", "ipopt", nlp, opts)
    nw = wv.shape[0]
    lbx = np.full(nw, -np.inf)
    ubx = np.full(nw, np.inf)
    lbx[:len(names)] = problem.lower
    ubx[:len(names)] = problem.upper
    ng_eq = g_eq.shape[0]
    lbg = np.concatenate([np.zeros(ng_eq), np.zeros(len(glim))])
    ubg = np.concatenate([np.zeros(ng_eq), np.full(len(glim), np.inf)])
    sol = solver(x0=np.concatenate(w0), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    status = stats.get("return_status", "unknown")
    if status not in IPOPT_STATUSES:
        raise ConvergenceError(f"IPOPT did not succeed: {status}", int(stats.get("iter_count", 0)))
    zopt = np.asarray(sol["x"]).ravel()[:len(names)]
    return NLPRun(zopt, float(sol["f"]) / scale, IPOPT_STATUSES[status], stats,
                  {"total": time.perf_counter() - t0})
