"""Method-of-lines reference for the rod PDE: finite differences in x, implicit integration in t.

Written separately from :mod:`cranksynth.rod.galerkin` (nothing imported
from cranksynth; plain numpy/scipy) so that it checks the Galerkin projection
rather than repeating it.  It discretizes the PDE itself, dimensionless as in
docs/model.md (x in [0, 1], v = V/L, t = omega_1t t_dim)::

    (1/pi^4) (v_xxxx + 2 mu2 v_xxxxt) - (P v_x)_x + a_y = 0,   v = v_xx = 0 at x = 0 and 1,

    a_y = -xi Omega^2 sin(theta - phi) + phi'' x + v_tt - phi'^2 v,
    a_x = -xi Omega^2 cos(theta - phi) - 2 phi' v_t - phi'' v - phi'^2 x,

with the axial force of eq. (4.9) computed on the grid by quadrature::

    P(x) = int_1^x a_x dz + S delta'' + 2 mu4 delta' + (M_A + M_B) tan(phi)
           + tan(phi) int_0^1 (a_y x - a_x v) dx - (S Z'' + 2 mu4 Z') / cos(phi),
    delta = (1/2) int_0^1 v_x^2 dx,   Z = xi cos(theta) + cos(phi),
    M_A + M_B = -(2 mu3/pi^4) (Omega - 2 phi' - v_xt(0) - v_xt(1)).

Grid: n intervals, h = 1/n, unknowns at the n - 1 interior nodes x_i = i h
(pinned ends v_0 = v_n = 0; v_xx = 0 by the antisymmetric ghost values
v_-1 = -v_1, v_n+1 = -v_n-1).  v_xxxx by the five-point stencil, (P v_x)_x in
conservative form with P and the slopes s_j = (v_j+1 - v_j)/h at the
midpoints, delta by the midpoint rule on the slopes, int_1^x a_x dz by the
cumulative trapezoid rule, int_0^1 (...) dx by the trapezoid rule, v_x(0) and
v_x(1) by the ghost values (v_1/h, -v_n-1/h).  All second order in h, with
an error expansion in powers of h^2, so that Richardson extrapolation of two
grids (n and 2n) is fourth order.

v_tt appears inside P (through int a_y x dx and delta''): the discrete
equations are (I - a b^T) v_tt = r with a = D2 v, a rank-one update solved by
the Sherman-Morrison formula.  Time integration: scipy's Radau (A-stable;
the stiffest eigenvalues are about -2 mu2 16 n^4/pi^4, -1e5 at n = 80) with
the Jacobian of the linear part at time t (bending, Kelvin-Voigt damping,
and the axial force of the rigid-body motion, through the rank-one inverse
of the mass matrix); the nonlinear O(v) parts are left to the Newton
iteration.  The periodic steady state is the fixed point
of the period map, found by Anderson acceleration of the iteration
y -> y(T; y) from the linear response of the grid equations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps
from scipy.integrate import solve_ivp

PI = math.pi


def kinematics(t: float, xi: float, om: float) -> dict:
    """Exact rigid-body kinematics at time t: sin(phi) = -xi sin(Omega t) (eq. 4.11)."""
    th = om * t
    s, c = math.sin(th), math.cos(th)
    w = xi * s
    r = math.sqrt(1.0 - w * w)
    phi = -math.asin(w)
    phid = -xi * om * c / r
    phidd = xi * (1.0 - xi * xi) * om**2 * s / r**3
    # Z = xi cos(theta) + cos(phi), differentiated with d cos(phi)/dt = -sin(phi) phi'
    Zd = -xi * om * s - math.sin(phi) * phid
    Zdd = -xi * om**2 * c - math.cos(phi) * phid**2 - math.sin(phi) * phidd
    return {"phi": phi, "phid": phid, "phidd": phidd, "T": math.tan(phi), "cos": math.cos(phi),
            "sin_d": math.sin(th - phi), "cos_d": math.cos(th - phi), "Zd": Zd, "Zdd": Zdd}


class RodPDE:
    """The semi-discrete rod equations on n intervals.

    Parameters
    ----------
    design : object
        Any object with attributes ``S, xi, mu2, mu3, mu4``.
    omega : float
        Frequency ratio Omega.
    n : int
        Number of grid intervals (even, so that x = 1/2 is a node); 40-100.
    """

    def __init__(self, design, omega: float, n: int = 80) -> None:
        if n % 2 or n < 8:
            raise ValueError("n must be even and >= 8")
        self.S, self.xi, self.mu2 = float(design.S), float(design.xi), float(design.mu2)
        self.mu3, self.mu4 = float(design.mu3), float(design.mu4)
        self.omega = float(omega)
        self.n = n
        self.h = 1.0 / n
        self.x = np.linspace(0.0, 1.0, n + 1)          # all nodes, ends included
        self.xi_nodes = self.x[1:-1]
        m = n - 1
        h = self.h
        # five-point v_xxxx with the pinned-end ghosts folded in (rows 1 and n-1: 5, -4, 1)
        main = np.full(m, 6.0)
        main[0] = main[-1] = 5.0
        self.D4 = sps.diags([np.ones(m - 2), -4 * np.ones(m - 1), main, -4 * np.ones(m - 1), np.ones(m - 2)],
                            [-2, -1, 0, 1, 2], format="csr") / h**4
        self.mid = (np.arange(n) + 0.5) * h             # midpoints x_j+1/2, j = 0..n-1
        self.trap = np.full(n + 1, h)                   # trapezoid weights on all nodes
        self.trap[0] = self.trap[-1] = h / 2

    # ---- fields -------------------------------------------------------------------
    def _full(self, u: np.ndarray) -> np.ndarray:
        return np.concatenate(([0.0], u, [0.0]))

    def axial_force(self, t: float, v: np.ndarray, vt: np.ndarray):
        """Pieces of P: (P_d at midpoints, P_L without its v_tt part, b with P_L = P_L0 + b . v_tt)."""
        k = kinematics(t, self.xi, self.omega)
        xi, om, S, h = self.xi, self.omega, self.S, self.h
        X = self.x
        V, Vt = self._full(v), self._full(vt)
        ax = -xi * om**2 * k["cos_d"] - 2 * k["phid"] * Vt - k["phidd"] * V - k["phid"] ** 2 * X
        # int_1^x a_x dz on the nodes (cumulative trapezoid from x = 1), then at the midpoints
        seg = 0.5 * h * (ax[1:] + ax[:-1])
        Pd_nodes = -np.concatenate((np.cumsum(seg[::-1])[::-1], [0.0]))
        Pd_mid = 0.5 * (Pd_nodes[1:] + Pd_nodes[:-1])
        s, st = np.diff(V) / h, np.diff(Vt) / h          # slopes at the midpoints
        delta_d = h * np.dot(s, st)
        delta_dd0 = h * np.dot(st, st)                   # delta'' without the s s_tt part
        # a_y without v_tt, on all nodes (x = 1 included: v = 0 there, a_y(1) x = a_y(1))
        ay0 = -xi * om**2 * k["sin_d"] + k["phidd"] * X - k["phid"] ** 2 * V
        moment0 = np.dot(self.trap, ay0 * X - ax * V)
        vxt0, vxt1 = vt[0] / h, -vt[-1] / h              # ghost-value slopes at the ends
        bearing = -(2 * self.mu3 / PI**4) * (om - 2 * k["phid"] - vxt0 - vxt1) * k["T"]
        PL0 = (S * delta_dd0 + 2 * self.mu4 * delta_d + bearing + k["T"] * moment0
               - (S * k["Zdd"] + 2 * self.mu4 * k["Zd"]) / k["cos"])
        # v_tt parts of P_L: T int x v_tt dx (trapezoid, interior weights h) and
        # S h sum s_j (v_tt,j+1 - v_tt,j)/h
        b = k["T"] * h * self.xi_nodes + S * (s[:-1] - s[1:])
        return Pd_mid, PL0, b, k

    def _div_P_grad(self, P_mid: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(P v_x)_x at the interior nodes, conservative form."""
        s = np.diff(self._full(v)) / self.h
        flux = P_mid * s
        return np.diff(flux) / self.h

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """y = (v_1..v_n-1, v_t,1..v_t,n-1) -> y'."""
        m = self.n - 1
        v, vt = y[:m], y[m:]
        Pd_mid, PL0, b, k = self.axial_force(t, v, vt)
        xi, om = self.xi, self.omega
        r = (-(self.D4 @ (v + 2 * self.mu2 * vt)) / PI**4
             + PL0 * self._div_P_grad(np.ones(self.n), v) + self._div_P_grad(Pd_mid, v)
             + xi * om**2 * k["sin_d"] - k["phidd"] * self.xi_nodes + k["phid"] ** 2 * v)
        a = self._div_P_grad(np.ones(self.n), v)          # D2 v: coefficient of P_L
        # (I - a b^T) v_tt = r
        vtt = r + a * (np.dot(b, r) / (1.0 - np.dot(b, a)))
        return np.concatenate((vt, vtt))

    def jacobian(self, t: float, y: np.ndarray) -> sps.csc_matrix:
        """Jacobian of the linear operators (bending, damping, rigid-body axial force).

        The stiff operators are passed through the rank-one mass-matrix
        inverse at the current state, (I - a b^T)^-1 = I + a b^T / (1 - b . a):
        the slider inertia on the foreshortening (S delta'' in P) couples the
        bending force of every node into every node's v_tt, a term of size
        |a| |b| |D4| that is not small at n = 80 and stalls Newton if left out.
        The O(v) nonlinear remainder is left to the Newton iteration.  Returned
        as a sparse matrix although the rank-one part fills the lower blocks:
        scipy's Radau then factors it with SuperLU (single-threaded), which on
        a shared machine is several times faster than a threaded dense LU.
        """
        m = self.n - 1
        z = np.zeros(m)
        Pd_mid, PL0, _, k = self.axial_force(t, z, z)
        P = Pd_mid + PL0
        h2 = self.h**2
        D2P = sps.diags([P[1:-1] / h2, -(P[:-1] + P[1:]) / h2, P[1:-1] / h2], [-1, 0, 1])
        Av = (-self.D4 / PI**4 + D2P + k["phid"] ** 2 * sps.eye(m)).toarray()
        Aw = (-(2 * self.mu2 / PI**4) * self.D4).toarray()
        v, vt = y[:m], y[m:]
        _, _, b, _ = self.axial_force(t, v, vt)
        a = self._div_P_grad(np.ones(self.n), v)
        c = a / (1.0 - np.dot(b, a))
        J = np.zeros((2 * m, 2 * m))
        J[:m, m:] = np.eye(m)
        J[m:, :m] = Av + np.outer(c, b @ Av)
        J[m:, m:] = Aw + np.outer(c, b @ Aw)
        return sps.csc_matrix(J)

    # ---- linear response and steady state -------------------------------------------
    def linear_guess(self) -> np.ndarray:
        """State at t = 0 of the linear response to the load xi Omega^2 sin(theta) (1 - x)."""
        m = self.n - 1
        om = self.omega
        K = (self.D4 / PI**4).toarray()
        A = K - om**2 * np.eye(m) + 1j * om * (2 * self.mu2) * K
        V = np.linalg.solve(A, self.xi * om**2 * (1.0 - self.xi_nodes))
        return np.concatenate((V.imag, om * V.real))

    def period_map(self, y0: np.ndarray, rtol: float, atol: float, t_eval=None):
        T = 2 * PI / self.omega
        sol = solve_ivp(self.rhs, (0.0, T), y0, method="Radau", jac=self.jacobian, rtol=rtol, atol=atol,
                        t_eval=t_eval)
        if sol.status != 0:
            raise RuntimeError(f"Radau failed at Omega={self.omega}: {sol.message}")
        return sol


@dataclass(frozen=True)
class SteadyState:
    """Periodic steady state of the grid equations.

    Attributes
    ----------
    t : ndarray
        Sample times over one period [0, T).
    v_mid : ndarray
        v(1/2, t) at those times.
    y0 : ndarray
        State at t = 0.
    iterations : int
        Period maps evaluated.
    residual : float
        max |y(T) - y(0)| / max |y(0)| of the returned state.
    """

    t: np.ndarray
    v_mid: np.ndarray
    y0: np.ndarray
    iterations: int
    residual: float


def steady_state(design, omega: float, n: int = 80, rtol: float = 1e-10, atol: float = 1e-13,
                 tol: float = 1e-8, history: int = 6, max_iter: int = 60, samples: int = 256) -> SteadyState:
    """Periodic steady state by Anderson-accelerated iteration of the period map.

    Plain iteration converges like exp(-mu2 k T) (the first mode's decay);
    Anderson mixing with ``history`` past residuals removes the few slow
    transient directions (the lowest modes) and converges in a few tens of
    periods.  Stops when max|y(T) - y(0)| <= tol max|y(0)|; the distance to the
    fixed point is then about that over (1 - |rho_1|), rho_1 the first mode's
    multiplier.

    Raises
    ------
    RuntimeError
        If the iteration does not reach ``tol`` in ``max_iter`` period maps.
    """
    sys_ = RodPDE(design, omega, n)
    y = sys_.linear_guess()
    dX: list[np.ndarray] = []
    dG: list[np.ndarray] = []
    y_prev = g_prev = None
    hist = []
    for it in range(1, max_iter + 1):
        g = sys_.period_map(y, rtol, atol).y[:, -1] - y
        res = float(np.max(np.abs(g)) / np.max(np.abs(y)))
        hist.append(res)
        if res <= tol:
            T = 2 * PI / omega
            tt = np.arange(samples) * T / samples
            sol = sys_.period_map(y, rtol, atol, t_eval=tt)
            return SteadyState(tt, sol.y[n // 2 - 1], y.copy(), it, res)
        if y_prev is not None:
            dX.append(y - y_prev)
            dG.append(g - g_prev)
            dX, dG = dX[-history:], dG[-history:]
        y_prev, g_prev = y.copy(), g.copy()
        if dG:
            Gm, Xm = np.column_stack(dG), np.column_stack(dX)
            gamma = np.linalg.lstsq(Gm, g, rcond=None)[0]
            y = y + g - (Xm + Gm) @ gamma
        else:
            y = y + g
    raise RuntimeError(f"period-map iteration did not converge at Omega={omega}: residuals {hist[-5:]}")


def harmonics(v: np.ndarray, kmax: int = 3) -> np.ndarray:
    """Complex amplitudes c_k, k = 0..kmax, of uniform samples over one period.

    v = c_0 + sum_k (c_k e^{i k theta} + c.c.), so 2 |c_k| is the amplitude of harmonic k.
    """
    return np.fft.rfft(v)[: kmax + 1] / len(v)
