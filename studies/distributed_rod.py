"""Distributed rod (cranksynth.rod.distributed) against the single-mode ODE and itself.

Prints the numbers quoted in docs/distributed.md: the Euler-Bernoulli limit of
the steady response (first harmonic of q_1 against the single-mode ODE (4.21)
in three forms), discretization convergence, and the monodromy of the orbits.
Run: PYTHONPATH=. python studies/distributed_rod.py [eb|conv|all]
"""

from __future__ import annotations

import math
import sys
import time

import casadi as ca
import numpy as np

sys.path.insert(0, "tests")
from distributed_periodic import Collocation, harmonic, scipy_residual  # noqa: E402

from cranksynth.rod import distributed as D  # noqa: E402
from cranksynth.rod.single_mode import equation_terms, kinematics, symbols  # noqa: E402

BASE = dict(S=0.5, xi=0.01, mu2=0.02, mu3=0.0, mu4=0.0, eta=0.01, alpha2=3.1, alpha3=1.0)


def single_mode_function(form: str) -> ca.Function:
    """(t, x, p6) -> (xdot, A) of (4.21): 'printed', 'consistent', or 'faithful' (consistent with the
    v^3 coefficient pi^2/2 of the printed form: the Galerkin projection of docs/model.md section 5)."""
    sym = symbols()
    m, q = equation_terms(sym, "printed" if form == "printed" else "consistent")
    if form == "faithful":
        xi, Om = sym.p[1], sym.p[5]
        phi, _, phidd = kinematics(sym.t, xi, Om)
        q = q - (math.pi**2 / 2) * phidd * ca.tan(phi) * sym.x[0] ** 3
    f = ca.vertcat(sym.x[1], -q / m)
    return ca.Function(form, [sym.t, sym.x, sym.p], [f, ca.jacobian(f, sym.x)])


def ode_harmonic(form: str, p: dict, omega: float, n_steps: int = 400) -> complex:
    fj = single_mode_function(form)
    pv = np.array([p["S"], p["xi"], p["mu2"], p["mu3"], p["mu4"], omega])
    orb = Collocation(fj, pv).orbit(omega, np.zeros(2), n_steps)
    return harmonic(orb, lambda t, X: X[:, 0])


def rod_orbit(p: dict, omega: float, disc, n_steps: int = 100, tableau: str = "radau"):
    pv = D.parameter_vector(dict(p, omega=omega))
    col = Collocation(D.rhs_jacobian_function(disc), pv, tableau)
    orb = col.orbit(omega, np.zeros(disc.n_state), n_steps)
    sl = D.layout(disc)
    wb, we = D.modal_weights(disc, 1)

    def q1(t, X):
        phi = -np.arcsin(p["xi"] * np.sin(omega * t))
        return X[:, sl["b"]] @ wb - p["eta"] ** 2 * np.sin(phi) * X[:, sl["delta"]][:, 0] * we

    return orb, harmonic(orb, q1, tableau=tableau), pv


def eb_limit(omegas=(0.5, 1.5), etas=(0.02, 0.01, 0.005), modes: int = 1, xi: float = 0.01) -> None:
    disc = D.discretization(modes)
    base = dict(BASE, xi=xi)
    for om in omegas:
        ref = {f: ode_harmonic(f, base, om) for f in ("faithful", "consistent", "printed")}
        c = []
        print(f"Omega={om}: |c1| single-mode faithful {abs(ref['faithful']):.10e}")
        for eta in etas:
            t0 = time.time()
            orb, c1, _ = rod_orbit(dict(base, eta=eta), om, disc)
            c.append(c1 - ref["faithful"])
            rel = {f: abs(c1 - r) / abs(r) for f, r in ref.items()}
            print(f"  eta={eta:<6} |c1|={abs(c1):.10e}  rel diff faithful {rel['faithful']:.3e} "
                  f"consistent {rel['consistent']:.3e} printed {rel['printed']:.3e}  "
                  f"|lambda|max {abs(orb.multipliers[0]):.4f}  ({time.time() - t0:.1f} s)")
        if len(c) >= 2:
            rem = (4 * c[-1] - c[-2]) / 3
            print(f"  Richardson remainder (last two eta) / |c1|: {abs(rem) / abs(ref['faithful']):.3e}")


def convergence(omega: float = 0.5, eta: float = 0.01) -> None:
    p = dict(BASE, eta=eta)
    out = []
    for deg in (10, 12, 20):
        disc = D.Discretization(1, deg, deg, math.ceil(1.5 * deg) + 4)
        orb, c1, pv = rod_orbit(p, omega, disc)
        out.append(c1)
        print(f"degree {deg}: c1 = {c1:.12e}")
    print("rel change 10->20:", abs(out[0] - out[2]) / abs(out[2]),
          " 12->20:", abs(out[1] - out[2]) / abs(out[2]))
    orb2, c1b, _ = rod_orbit(p, omega, D.Discretization(1, 10, 10, 19), n_steps=200)
    print("steps 100->200 at degree 10:", abs(c1b - out[0]) / abs(out[0]))
    d10 = D.Discretization(1, 10, 10, 19)
    r, _ = scipy_residual(D.rhs_function(d10), D.parameter_vector(dict(p, omega=omega)),
                          omega, orb2.x0, jac=D.rhs_jacobian_function(d10))
    print("scipy Radau one-period residual from the periodic state:", r, "state max", np.max(np.abs(orb2.x0)))




def _pd_function(fj, pv_of, n_state, omega0, n_steps=80):
    """lambda(Omega) + 1 for the real multiplier nearest -1 of the periodic orbit, warm-started."""
    state = {"x0": np.zeros(n_state)}

    def psi(om):
        orb = Collocation(fj, pv_of(om)).orbit(om, state["x0"], n_steps)
        state["x0"] = orb.x0
        lam = orb.multipliers[:2]           # the mode-1 pair (complex outside the tongue, real inside)
        return float(np.real((lam[0] + 1) * (lam[1] + 1)))

    return psi


def _secant(psi, a, b, tol=1e-7, it=30):
    fa, fb = psi(a), psi(b)
    for _ in range(it):
        c = b - fb * (b - a) / (fb - fa)
        fc = psi(c)
        if abs(c - b) < tol:
            return c
        a, fa, b, fb = b, fb, c, fc
    return b


def parametric_tongue(eta: float = 0.01, xi: float = 0.01, mu4: float = 0.0, ode: bool = True) -> None:
    from cranksynth.rod.mms import distributed as md

    p = dict(BASE, eta=eta, xi=xi, mu4=mu4)
    disc = D.discretization(1)
    fj = D.rhs_jacobian_function(disc)
    ode_f = single_mode_function("faithful")
    lo, hi = md.transition_curves(p, [xi])
    print(f"MMS (3.58)+Delta_3: PD1 {lo[0]:.6f} PD2 {hi[0]:.6f} (center shift -2 Delta_3 = "
          f"{-2 * md.delta3(eta, 3.1, 1.0):.6f})")
    runs = [("single-mode faithful", ode_f, 2)] if ode else []
    for name, f, n in runs + [(f"distributed eta={eta} mu4={mu4}", fj, disc.n_state)]:
        if n == 2:
            def pv_of(om):
                return np.array([p["S"], p["xi"], p["mu2"], 0.0, p["mu4"], om])
        else:
            def pv_of(om):
                return D.parameter_vector(dict(p, omega=om))
        out = []
        for a, b in ((1.82, 1.835), (2.215, 2.23)):
            out.append(_secant(_pd_function(f, pv_of, n, a), a, b))
        print(f"{name}: PD1 {out[0]:.7f} PD2 {out[1]:.7f}")


def backbone(eta: float = 0.005, S: float = 0.5, amplitudes=(0.01, 0.02), mu2: float = 5e-4) -> None:
    """Free vibration (xi = Omega = 0) from v = a sin(pi x): frequency against amplitude.

    The fast axial and shear transients excited by the start decay within ~20 time
    units (Kelvin-Voigt: rate mu2 omega^2); the frequency is then read from the
    upward zero crossings of q_1 over the next cycles, the amplitude from the
    extrema, and (omega - omega_0)/a^2 is compared with Delta_2 (3.69).
    """
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    from cranksynth.rod.mms import distributed as md

    disc = D.discretization(1)
    p = dict(BASE, S=S, xi=0.0, mu2=mu2, eta=eta)
    pv = D.parameter_vector(dict(p, omega=0.0))
    f, fj = D.rhs_function(disc), D.rhs_jacobian_function(disc)
    sl = D.layout(disc)
    wb, _ = D.modal_weights(disc, 1)
    xs = np.linspace(0, 1, 200)
    Wb, _ = D.deflection_weights(disc, xs)
    w0 = md.timoshenko_frequency(1, eta, p["alpha2"], p["alpha3"])
    print(f"eta={eta} S={S}: omega_0 (Timoshenko) {w0:.7f}, Delta_2 (3.69) {md.delta2(S):.4f}, "
          f"chapter-4 lumped -Delta_5 {-S * math.pi**4 / 8:.4f}")
    for a in amplitudes:
        x0 = np.zeros(disc.n_state)
        x0[sl["b"]] = np.linalg.lstsq(Wb, a * np.sin(math.pi * xs), rcond=None)[0]
        sol = solve_ivp(lambda t, x: np.array(f(t, x, pv)).ravel(), (0, 80), x0, method="Radau", rtol=1e-10,
                        atol=1e-13, jac=lambda t, x: np.array(fj(t, x, pv)[1]), dense_output=True)

        def q1(t, sol=sol):
            return float(sol.sol(t)[sl["b"]] @ wb)

        ts = np.linspace(20, 80, 3000)
        qs = np.array([q1(t) for t in ts])
        up = [brentq(q1, ts[i], ts[i + 1], xtol=1e-13) for i in range(len(ts) - 1) if qs[i] < 0 <= qs[i + 1]]
        periods = np.diff(up)
        amp = 0.5 * (qs.max() - qs.min())
        amp_mean = np.mean(np.abs(qs[(ts > up[0]) & (ts < up[-1])]).max())
        om = 2 * math.pi / np.mean(periods)
        print(f"  a0={a}: omega {om:.7f}  amplitude ~{amp_mean:.5f} (max-min/2 {amp:.5f})  "
              f"(omega - omega_0)/a^2 = {(om - w0) / amp_mean**2:.3f}")



def superharmonic_half(eta: float = 0.005, xi: float = 0.01) -> None:
    """2 Omega harmonic of q_1 near Omega = omega_1/2 against (3.122) (and the single-mode ODE)."""
    from cranksynth.rod.mms import distributed as md

    p = dict(BASE, eta=eta, xi=xi)
    disc = D.discretization(1)
    w1 = md.timoshenko_frequency(1, eta, p["alpha2"], p["alpha3"])
    mu = md.modal_damping(p["mu2"], 0.0)
    F = xi**2 * md.half_forcing(p["S"], 0.0)
    sl = D.layout(disc)
    wb, we = D.modal_weights(disc, 1)
    for om in (w1 / 2 - 0.01, w1 / 2, w1 / 2 + 0.01):
        pv = D.parameter_vector(dict(p, omega=om))
        orb = Collocation(D.rhs_jacobian_function(disc), pv).orbit(om, np.zeros(disc.n_state), 100)

        def q1(t, X, om=om):
            phi = -np.arcsin(xi * np.sin(om * t))
            return X[:, sl["b"]] @ wb - eta**2 * np.sin(phi) * X[:, sl["delta"]][:, 0] * we

        a_num = 2 * abs(harmonic(orb, q1, k=2))
        ode = Collocation(single_mode_function("faithful"), np.array([p["S"], xi, p["mu2"], 0, 0, om]))
        a_ode = 2 * abs(harmonic(ode.orbit(om, np.zeros(2), 400), lambda t, X: X[:, 0], k=2))
        s = 2 * om - w1
        a_mms = F / math.hypot(mu, s)
        print(f"Omega={om:.6f}: 2-Omega amplitude of q_1: distributed {a_num:.6e}, single-mode {a_ode:.6e}, "
              f"MMS (3.122) {a_mms:.6e} (with s = 2 Omega - omega_1T)")



def axial_amplification(eta: float, omega: float, S: float = 0.5) -> float:
    """Dynamic amplification of the parametric axial force by the rod's axial inertia.

    The O(xi) axial force of the crank-pin acceleration solves (dimensionless)
    U'' + k^2 U = -F0, U(0) = 0, U'(1) = S k^2 U(1) + S F0 with k = pi^2 eta Omega
    (bar with the end mass S, uniform body force); quasi-statically N = F0 (1 + S - x)
    (3.32).  Returns int N cos^2(pi x) dx / int N_qs cos^2(pi x) dx - 1, the relative
    change of the mode-1 parametric coefficient.
    """
    from scipy.integrate import quad

    k = eta * math.pi**2 * omega
    A = (math.sin(k) / k + S * math.cos(k)) / (k * math.cos(k) - S * k * k * math.sin(k))

    def w(x):
        return math.cos(math.pi * x) ** 2

    num = quad(lambda x: (A * k * math.cos(k * x) - math.sin(k * x) / k) * w(x), 0, 1)[0]
    return num / quad(lambda x: (1 + S - x) * w(x), 0, 1)[0] - 1



def superharmonic_third(eta: float = 0.005, xi: float = 0.05, n_steps: int = 150) -> None:
    """3 Omega harmonic of q_1 near Omega = omega_1/3: the distributed model, the single-mode ODE,
    chapter 3's (3.132) with the printed f11, f21 and chapter 4's re-derived lumped coefficients."""
    from scipy.optimize import least_squares

    from cranksynth.rod.mms import coefficients as co
    from cranksynth.rod.mms import distributed as md

    p = dict(BASE, eta=eta, xi=xi)
    disc = D.discretization(1)
    w1 = md.timoshenko_frequency(1, eta, p["alpha2"], p["alpha3"])
    mu = md.modal_damping(p["mu2"], 0.0)
    sl = D.layout(disc)
    wb, we = D.modal_weights(disc, 1)
    oms = w1 / 3 + np.array([-0.004, -0.002, 0.0, 0.002, 0.004])
    res = {"distributed": [], "single-mode": []}
    x0 = np.zeros(disc.n_state)
    for om in oms:
        pv = D.parameter_vector(dict(p, omega=om))
        orb = Collocation(D.rhs_jacobian_function(disc), pv).orbit(om, x0, n_steps)
        x0 = orb.x0

        def q1(t, X, om=om):
            phi = -np.arcsin(xi * np.sin(om * t))
            return X[:, sl["b"]] @ wb - eta**2 * np.sin(phi) * X[:, sl["delta"]][:, 0] * we

        res["distributed"].append(harmonic(orb, q1, k=3))
        ode = Collocation(single_mode_function("faithful"), np.array([p["S"], xi, p["mu2"], 0, 0, om]))
        res["single-mode"].append(harmonic(ode.orbit(om, np.zeros(2), 600), lambda t, X: X[:, 0], k=3))
    for name, c in res.items():
        c = np.array(c)

        # c_3 = F / (mu + i (3 Omega - W)) + B (complex B: the non-resonant 3 Omega response)
        def r(z, c=c):
            F = z[0] + 1j * z[1]
            B = z[2] + 1j * z[3]
            m = F / (mu + 1j * (3 * oms - z[4])) + B
            return np.r_[(m - c).real, (m - c).imag] / np.max(np.abs(c))

        z0 = [np.max(np.abs(c)) * mu, 0, 0, 0, 3 * oms[np.argmax(np.abs(c))]]
        z = least_squares(r, z0, xtol=1e-14, ftol=1e-14).x
        print(f"{name}: 2|c3| = {np.round(2 * np.abs(c), 9)}; fitted free-oscillation amplitude at the peak "
              f"2|F|/mu = {2 * abs(z[0] + 1j * z[1]) / mu:.4e}, resonance 3 Omega_r = {z[4]:.6f}, "
              f"|B| = {abs(z[2] + 1j * z[3]):.2e}")
    a3 = abs(md.f21(p["S"])) * xi**3 / mu
    lump = abs(co.third_forcing(p["S"])) * xi**3 / mu
    shift3 = w1 - md.f11(p["S"]) * xi**2 / 2
    shift4 = 1 - co.third_f7(p["S"]).real * xi**2 / 2
    print(f"chapter 3 (3.132) printed f21: a = {a3:.4e} at 3 Omega = {shift3:.6f}; "
          f"chapter 4 re-derived |F3|: a = {lump:.4e} at 3 Omega = {shift4:.6f}")



def one_mode_rod(disc) -> tuple[ca.Function, np.ndarray]:
    """The distributed rod with v restricted to sin(pi x) (axial field, shear force and slider kept).

    Reduced coordinates r = (delta, a, beta, g) with b = beta b1, b1 the coefficients of sin(pi x) in
    the interior basis; M_r = T^T M T, F_r = T^T F (Lagrange-d'Alembert in the subspace).  Returns
    (t, x_r, p) -> (xdot_r, A) with x_r = (r, scaled r') and T.
    """
    sl = D.layout(disc)
    n = disc.n_dof
    grid = np.linspace(0, 1, 400)
    Wb, _ = D.deflection_weights(disc, grid)
    b1 = np.linalg.lstsq(Wb, np.sin(math.pi * grid), rcond=None)[0]
    idx_keep = [i for i in range(n) if not (sl["b"].start <= i < sl["b"].stop)]
    m = len(idx_keep) + 1
    T = np.zeros((n, m))
    for j, i in enumerate(idx_keep[: sl["b"].start]):
        T[i, j] = 1.0
    jb = sl["b"].start
    T[sl["b"], jb] = b1
    for j, i in enumerate(idx_keep[sl["b"].start:]):
        T[i, jb + 1 + j] = 1.0
    t = ca.SX.sym("t")
    xr = ca.SX.sym("x", 2 * m)
    pv, pd = D.symbolic_parameters()
    Td = ca.DM(T)
    # velocities scaled as in the full model (axial tau_a, shear tau_g, beta unscaled)
    tau_a, tau_g = D.scales(pd)
    na, ng = disc.axial_degree - 1, disc.degree
    scale = ca.vertcat(tau_a, tau_a * ca.DM.ones(na), 1, tau_g * ca.DM.ones(ng))
    rd = xr[m:] / scale
    q, qd = ca.mtimes(Td, xr[:m]), ca.mtimes(Td, rd)
    F = D.force_function(disc, True)(t, q, qd, pv)
    M = D.mass_matrix(disc, t, pd)
    acc = ca.solve(ca.mtimes([Td.T, M, Td]), ca.mtimes(Td.T, F))
    f = ca.vertcat(rd, scale * acc)
    return ca.Function("one_mode_rod", [t, xr, pv], [f, ca.jacobian(f, xr)]), T


def one_mode_limit(omega: float = 1.5, xi: float = 0.02, etas=(0.01, 0.005)) -> None:
    """Is the O(xi^2) remainder of docs/distributed.md 5.1 higher-mode coupling?  Restrict v to
    sin(pi x) and redo the eta -> 0 limit against the faithful single-mode ODE."""
    disc = D.discretization(1)
    fj, T = one_mode_rod(disc)
    base = dict(BASE, xi=xi)
    ref = ode_harmonic("faithful", base, omega)
    sl = D.layout(disc)
    jb = sl["b"].start
    c = []
    for eta in etas:
        pv = D.parameter_vector(dict(base, eta=eta, omega=omega))
        orb = Collocation(fj, pv).orbit(omega, np.zeros(2 * T.shape[1]), 100)
        c1 = harmonic(orb, lambda t, X: X[:, jb])
        c.append(c1 - ref)
        print(f"one-mode rod eta={eta}: rel diff to the faithful ODE {abs(c1 - ref) / abs(ref):.3e}")
    print(f"  Richardson remainder / |c1|: {abs((4 * c[-1] - c[-2]) / 3) / abs(ref):.3e}")



def _forces_without_u_in_rod_inertia(disc) -> ca.Function:
    """Generalized forces of the rod with u dropped from the rod's kinetic energy (the slider's kept):
    chapter 4's "we neglect the contribution of the axial displacement on the inertia forces"."""
    B = disc.basis
    sl = D.layout(disc)
    q, qd = ca.SX.sym("q", disc.n_dof), ca.SX.sym("qd", disc.n_dof)
    t = ca.SX.sym("t")
    pv, p = D.symbolic_parameters()
    xi, Om = p["xi"], p["omega"]
    eta2 = p["eta"] ** 2
    phi, phid, _ = kinematics_exact(t, xi, Om)

    def dt(e):
        return ca.jtimes(e, q, qd) + ca.jacobian(e, t)

    f = D.kinematics(B, q, t, p, sl, phi)
    w, x = ca.DM(B.w), ca.DM(B.x)
    pi4 = math.pi**4
    th = Om * t - phi
    Vx = -xi * Om * ca.sin(th) - phid * f.v
    Vy = xi * Om * ca.cos(th) + phid * x + dt(f.v)
    Xd = -xi * Om * ca.sin(Om * t) - ca.sin(phi) * phid + eta2 * qd[sl["delta"]][0]
    rot = 0.5 * p["alpha3"] * eta2 * pi4 * ca.dot(w, (phid + dt(f.theta)) ** 2)
    T = (0.5 * pi4 * ca.dot(w, Vx**2 + Vy**2) + rot
         + 0.5 * p["S"] * pi4 * Xd**2 + 0.5 * pi4 * eta2**2 * 1e-6 * ca.dot(qd[sl["a"]], qd[sl["a"]]))
    V = 0.5 * ca.dot(w, f.e0**2) / eta2 + 0.5 * ca.dot(w, f.gamma**2) / (p["alpha2"] * eta2) \
        + 0.5 * ca.dot(w, f.thetax**2)
    R = (p["mu2"] * ca.dot(w, dt(f.e0) ** 2) / eta2 + p["mu2"] * ca.dot(w, dt(f.thetax) ** 2)
         + p["mu2"] * ca.dot(w, dt(f.gamma) ** 2) / (p["alpha2"] * eta2))
    pq = ca.gradient(T, qd)
    F = ca.gradient(T, q) - ca.gradient(V, q) - ca.gradient(R, qd) - ca.jtimes(pq, q, qd) - ca.jacobian(pq, t)
    return ca.Function("F_noU", [t, q, qd, pv], [F, ca.hessian(T, qd)[0]])


def kinematics_exact(t, xi, om):
    from cranksynth.rod.single_mode import kinematics as k

    return k(t, xi, om)


def one_mode_without_u(omega: float = 1.5, xi: float = 0.02, eta: float = 0.005) -> None:
    """The one-mode rod with chapter 4's neglect of u in the rod's inertia, against the faithful ODE.

    The rod's axial inertia is replaced by a tiny one (1e-6 of it) so that the axial field stays an
    ODE; mu3 = mu4 = 0.  If the O(xi^2) remainder is chapter 4's dropping of the foreshortening in
    a_x, a_y, this variant reproduces the single-mode ODE."""
    disc = D.discretization(1)
    _, T = one_mode_rod(disc)
    Ff = _forces_without_u_in_rod_inertia(disc)
    m = T.shape[1]
    t = ca.SX.sym("t")
    xr = ca.SX.sym("x", 2 * m)
    pv, pd = D.symbolic_parameters()
    Td = ca.DM(T)
    tau_a = 1e-3 * math.pi**2 * pd["eta"]          # the axial frequencies are 1e3 x higher now
    tau_g = D.scales(pd)[1]
    na, ng = disc.axial_degree - 1, disc.degree
    scale = ca.vertcat(tau_a, tau_a * ca.DM.ones(na), 1, tau_g * ca.DM.ones(ng))
    rd = xr[m:] / scale
    F, M = Ff(t, ca.mtimes(Td, xr[:m]), ca.mtimes(Td, rd), pv)
    acc = ca.solve(ca.mtimes([Td.T, M, Td]), ca.mtimes(Td.T, F))
    f = ca.vertcat(rd, scale * acc)
    fj = ca.Function("noU", [t, xr, pv], [f, ca.jacobian(f, xr)])
    base = dict(BASE, xi=xi)
    jb = D.layout(disc)["b"].start
    ref = ode_harmonic("faithful", base, omega)
    d = []
    for e in (2 * eta, eta):
        pvn = D.parameter_vector(dict(base, eta=e, omega=omega))
        orb = Collocation(fj, pvn).orbit(omega, np.zeros(2 * m), 100)
        c1 = harmonic(orb, lambda t, X: X[:, jb])
        d.append(c1 - ref)
        print(f"one-mode rod without u in the rod inertia, eta={e}: rel diff to the faithful ODE "
              f"{abs(c1 - ref) / abs(ref):.3e}")
    print(f"  Richardson remainder / |c1|: {abs((4 * d[1] - d[0]) / 3) / abs(ref):.3e}")



def frequency_tables() -> None:
    """The convergence tables of docs/distributed.md 3.1 (transverse vs Timoshenko, axial vs the bar)."""
    from scipy.optimize import brentq

    from cranksynth.rod.mms import distributed as md

    rest = dict(S=0.5, xi=0.0, mu2=0.0, mu3=0.0, mu4=0.0, omega=0.0, eta=0.02, alpha2=3.1, alpha3=1.0)
    exact = np.array([md.timoshenko_frequency(n, 0.02, 3.1, 1.0) for n in range(1, 5)])
    for deg in (10, 12, 14, 16, 18):
        w = D.natural_frequencies(rest, D.Discretization(4, deg, deg, math.ceil(1.5 * deg) + 4), "transverse")
        print("degree", deg, " ".join(f"{e:.1e}" for e in np.abs(w / exact - 1)))
    for S in (0.5, 0.0, 2.0):
        half = math.pi / 2
        beta = half if S == 0 else brentq(lambda b, S=S: b * math.tan(b) - 1 / S, 1e-9, half - 1e-12)
        for eta in (0.02, 0.002):
            p = dict(rest, S=S, eta=eta)
            err = [abs(D.natural_frequencies(p, D.Discretization(1, 10, ax, 19), "axial")[0]
                       / (beta / (math.pi**2 * eta)) - 1) for ax in (2, 3, 4, 5, 6, 8)]
            print(f"axial S={S} eta={eta}:", " ".join(f"{e:.1e}" for e in err))



def spectra() -> None:
    """docs/distributed.md section 6 table and the bearing-friction decay rates of 5.2."""
    from cranksynth.rod.mms import distributed as md

    rest = dict(S=0.5, xi=0.0, mu2=0.0, mu3=0.0, mu4=0.0, omega=0.0, eta=0.02, alpha2=3.1, alpha3=1.0)
    print("eta alpha2 | omega_1..3 | axial omega_1 | MMS omega_1")
    for a2 in (3.1, 30.0):
        for eta in (0.005, 0.01, 0.02, 0.05, 0.1):
            p = dict(rest, eta=eta, alpha2=a2)
            w = D.natural_frequencies(p, 3, "transverse")
            wa = D.natural_frequencies(p, 1, "axial")[0]
            mms = md.natural_frequency(1, eta, a2, 1.0)
            print(eta, a2, np.round(w, 5), round(float(wa), 3), round(mms, 5))
    disc = D.discretization(2)
    for mu3 in (0.0, 0.01, 0.08):
        p = dict(rest, eta=0.005, mu2=0.02, mu3=mu3)
        A = np.array(D.rhs_jacobian_function(disc)(0.0, np.zeros(disc.n_state), D.parameter_vector(p))[1])
        lam = np.linalg.eigvals(A)
        lam = lam[lam.imag > 0.5]
        m = [lam[np.argmin(np.abs(lam.imag - k * k))] for k in (1, 2)]
        print(f"mu3={mu3}: decay of modes 1, 2: {[round(-z.real, 5) for z in m]}; re-derived "
              f"{[round(md.modal_damping(0.02, mu3, k), 5) for k in (1, 2)]}; printed "
              f"{[round(md.modal_damping(0.02, mu3, k, 'printed'), 5) for k in (1, 2)]}")


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "all"
    if what in ("eb", "all"):
        eb_limit()
    if what == "ebxi":
        eb_limit(omegas=(1.5,), etas=(0.01, 0.005), xi=float(sys.argv[2]))
    if what in ("conv", "all"):
        convergence()
    if what in ("pd", "all"):
        args = [float(a) for a in sys.argv[2:5]]
        parametric_tongue(*args) if args else parametric_tongue()
    if what == "freq":
        frequency_tables()
        spectra()
    if what == "onemode":
        one_mode_limit()
    if what == "nou":
        one_mode_without_u(eta=float(sys.argv[2]) if len(sys.argv) > 2 else 0.005)
    if what == "amp":
        for eta in (0.005, 0.01, 0.02):
            print(eta, [round(axial_amplification(eta, om), 5) for om in (1.82, 2.0, 2.23)])
    if what == "third":
        superharmonic_third()
    if what == "half":
        superharmonic_half()
    if what == "backbone":
        backbone(*[float(a) for a in sys.argv[2:4]])
