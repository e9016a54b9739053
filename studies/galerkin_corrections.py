"""Which terms of the exact rod does eq. (4.14) lack?  The O(xi^2) gap of docs/distributed.md 5.1/5.4.

The N-mode Galerkin rod of (4.14) (cranksynth.rod.galerkin) with each of its
``corrections`` switched on, against the distributed rod as eta -> 0:

  shift   the xi^2 frequency-shift coefficient f at Omega = 1/3
          (cranksynth.rod.mms.distributed.shift_coefficient, xi = 0.01, 0.02), S = 0.5, mu2 = 0.02
  shift3  the same at Omega = 3 (xi = 0.005, 0.01), (4.14) and all three corrections
  c1      the first harmonic c_1 of q_1 at Omega = 1.5, xi = 0.02 (case 5 otherwise), relative to
          the faithful single-mode ODE, and the distributed rod's eta -> 0 value (Richardson on
          eta = 0.01, 0.005), as in the 5.1 table

Run: PYTHONPATH=. python studies/galerkin_corrections.py shift|shift3|c1 [N,N,...]
"""

from __future__ import annotations

import math
import sys
import time

import casadi as ca
import numpy as np

sys.path.insert(0, "tests")
sys.path.insert(0, "studies")
from distributed_periodic import Collocation, harmonic  # noqa: E402

from cranksynth.rod import galerkin  # noqa: E402
from cranksynth.rod.mms import distributed as md  # noqa: E402
from cranksynth.rod.reduced_model import RodModel  # noqa: E402
from cranksynth.rod.single_mode import PARAMETERS  # noqa: E402

SETS = ((), ("guide",), ("guide", "axial_inertia"), ("guide", "axial_inertia", "cubic"))


class CorrectedRod(RodModel):
    """The galerkin rod with some of :data:`cranksynth.rod.galerkin.CORRECTIONS`."""

    def __init__(self, modes: int, corrections: tuple[str, ...]) -> None:
        super().__init__("galerkin", modes)
        self.corrections = tuple(corrections)
        self.name = f"rod-galerkin-{modes}" + "".join(f"-{c}" for c in self.corrections)

    def expression(self, t, x, p):
        return galerkin.rhs(t, x, {k: p[i] for i, k in enumerate(PARAMETERS)}, self.modes, self.corrections)


def q1_of(xi: float, omega: float, N: int, guide: bool):
    """The rod's q_1 = 2 int v sin(pi x) dx (with the guide term v has the end part w x, w = T delta)."""
    def q1(t, X):
        s = xi * np.sin(omega * t)
        w = (-s / np.sqrt(1 - s * s)) * (math.pi**2 / 4) * (X[:, :N] ** 2 @ np.arange(1, N + 1) ** 2)
        return X[:, 0] + (2 / math.pi) * w * guide
    return q1


def shift(modes, omega: float = 1 / 3, xi=(0.01, 0.02), sets=SETS) -> None:
    print(f"Omega = {omega:.6f}, xi = {xi}")
    for N in modes:
        for cs_ in sets:
            t0 = time.perf_counter()
            r = md.shift_coefficient(CorrectedRod(N, cs_).at(S=0.5, xi=0.01, mu2=0.02), omega, xi)
            print(f"N={N} {'+'.join(cs_) or '(4.14)'}: f = {r.value:.5f} (estimates "
                  f"{r.estimates[0]:.5f} {r.estimates[1]:.5f}; {time.perf_counter() - t0:.1f} s)", flush=True)


def c1(modes, omega: float = 1.5, xi: float = 0.02) -> None:
    from distributed_rod import BASE, D, ode_harmonic, rod_orbit
    base = dict(BASE, xi=xi)
    ref = ode_harmonic("faithful", base, omega)
    print(f"Omega={omega}, xi={xi}: faithful single-mode c1 = {ref:.10e}")
    pv = np.array([0.5, xi, 0.02, 0.0, 0.0, omega])
    for N in modes:
        for cs_ in SETS:
            t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2 * N), ca.SX.sym("p", 6)
            f = galerkin.rhs(t, x, {k: p[i] for i, k in enumerate(PARAMETERS)}, N, cs_)
            fj = ca.Function("f", [t, x, p], [f, ca.jacobian(f, x)])
            orb = Collocation(fj, pv).orbit(omega, np.zeros(2 * N), 400)
            c = harmonic(orb, q1_of(xi, omega, N, "guide" in cs_))
            d = (c - ref) / ref
            print(f"  N={N} {'+'.join(cs_) or '(4.14)'}: (c1 - faithful)/faithful = "
                  f"{d.real:+.4e} {d.imag:+.4e}j", flush=True)
    cs = []
    for eta in (0.01, 0.005):
        _, c, _ = rod_orbit(dict(base, eta=eta), omega, D.discretization(1))
        cs.append(c)
    d = ((4 * cs[1] - cs[0]) / 3 - ref) / ref
    print(f"  distributed rod, eta -> 0 (Richardson on 0.01, 0.005): {d.real:+.4e} {d.imag:+.4e}j")


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "shift"
    Ns = [int(v) for v in sys.argv[2].split(",")] if len(sys.argv) > 2 else [1, 2, 4]
    if what == "shift3":
        shift(Ns if len(sys.argv) > 2 else [4], 3.0, (0.005, 0.01), (SETS[0], SETS[-1]))
    else:
        {"shift": shift, "c1": c1}[what](Ns)
