"""Checks of the generated XPPAUT files (bench/xpp_ode.py), printed in one run.

1. Right-hand side: XPPAUT's own evaluation of the generated file
   (``xpplab.Model.rhs``) against the CasADi function it was generated from, at
   random states on the forcing oscillator's limit cycle (``x = sin(theta)``,
   ``y = cos(theta)``, random theta and Omega in 0.3..5), for the printed and
   consistent eq. (4.21), the Galerkin rod with N = 1, 2, 4, 12 modes; and the
   hand-written file of bench/auto_runner.py against the same CasADi function.
2. Steady state: XPPAUT (CVODE, tol = atol = 1e-12) integrates the generated
   file from rest for a whole number of forcing periods (transient decayed
   by about e^-40), and its final state (full precision, XPPAUT's "initial
   conditions: last") is compared with cranksynth's periodic orbit at the same
   forcing phase (``orbit.state(atan2(x, y) / Omega)``), for the same models at a
   few speeds where the orbit is stable; the hand-written single-mode file beside.
3. Refusals: forms of t that the oscillator cannot express are refused, naming
   the instruction.

Run from the repository root::

    python bench/xpp_ode_check.py                # ~1 min
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

try:
    from bench.auto_runner import ode_text
    from bench.xpp_ode import UnsupportedOperation, design_ode, model_function, ode_from_function
except ImportError:  # run as a script from anywhere
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from auto_runner import ode_text
    from xpp_ode import UnsupportedOperation, design_ode, model_function, ode_from_function

import xpplab as xs

import cranksynth as cs


def _design(case: int, modes: int, variant: str, **changes):
    xi, S, mu2, mu3, mu4 = cs.TABLE_6_1[case]
    values = {"S": S, "xi": xi, "mu2": mu2, "mu3": mu3, "mu4": mu4} | changes
    return cs.Design(**values, modes=modes, variant=variant)


class _Loaded:
    """An xpplab model of an .ode text in a temporary directory removed on exit."""

    def __init__(self, text: str) -> None:
        self.tmp = tempfile.TemporaryDirectory(prefix="cranksynth-xppcheck-")
        path = Path(self.tmp.name) / "model.ode"
        path.write_text(text)
        self.model = xs.load(path)

    def __enter__(self):
        return self.model

    def __exit__(self, *exc) -> None:
        self.model.close()
        self.tmp.cleanup()


def check_rhs(d, text: str, samples: int, rng) -> tuple[float, float]:
    """max |f_xpp - f_casadi| and max |f| over random states on the oscillator's cycle."""
    f = model_function(d.model)
    n = d.model.n
    with _Loaded(text) as m:
        worst, scale = 0.0, 0.0
        for _ in range(samples):
            om, th = rng.uniform(0.3, 5.0), rng.uniform(0.0, 2 * math.pi)
            z = rng.normal(size=n) * 0.05 * np.r_[np.ones(n // 2), om * np.ones(n // 2)]
            m.set(om=om)
            fx = m.rhs(np.r_[z, math.sin(th), math.cos(th)])[:n]
            fc = np.asarray(f(th / om, z, d.vector(om))).ravel()
            worst, scale = max(worst, float(np.abs(fx - fc).max())), max(scale, float(np.abs(fc).max()))
    return worst, scale


def steady_state(d, text: str, omega: float, decay: float = 40.0) -> dict:
    """XPPAUT's steady state from rest against cranksynth's orbit at the same phase."""
    period = 2 * math.pi / omega
    periods = math.ceil(decay / (float(d.mu2) * period))
    with _Loaded(text) as m:
        variables = list(m.variables)
        m.set(om=omega, **{v: 0.0 for v in variables[:-2]}, x=0.0, y=1.0)
        m.set(meth="cvode", tol=1e-12, atol=1e-12, dt=period / 20, total=periods * period,
              maxstor=periods * 20 + 100, bound=1e6)
        t0 = time.perf_counter()
        m.run()
        t_xpp = time.perf_counter() - t0
        m.ic_last()
        z = np.array([float(m.get(v)) for v in variables])
    n = d.model.n
    theta = math.atan2(z[n], z[n + 1]) % (2 * math.pi)
    orb = cs.periodic_orbit(d, omega)
    fine = cs.periodic_orbit(d, omega, options=cs.CollocationOptions(h_max=0.1, ntst_min=96))
    zc = orb.state(theta / omega)
    zf = fine.state(theta / omega)
    return {"omega": omega, "periods": periods, "stable": bool(orb.stable), "xpp_s": t_xpp,
            "diff": float(np.abs(z[:n] - zc).max()), "diff_fine": float(np.abs(z[:n] - zf).max()),
            "cs_mesh": float(np.abs(zc - zf).max()), "scale": float(np.abs(zc).max()),
            "osc_radius_err": abs(math.hypot(z[n], z[n + 1]) - 1.0)}


def refusals() -> list[tuple[str, str]]:
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 2)
    forms = {"exp(t)": p[0] * ca.exp(t), "t^2": p[0] * t**2, "sin(t) (no Omega)": p[0] * ca.sin(t),
             "sin(1.5 Omega t)": p[0] * ca.sin(1.5 * p[1] * t), "a Omega t": p[0] * p[1] * t,
             "Omega t in x'": p[1] * t}
    out = []
    for label, e in forms.items():
        f = ca.Function("f", [t, x, p], [ca.vertcat(x[1], -x[0] + e)])
        try:
            ode_from_function(f, ["u", "v"], ["a", "om"], [1.0, 1.0])
            out.append((label, "NOT REFUSED"))
        except UnsupportedOperation as err:
            out.append((label, str(err)))
    # and one that is accepted: sin(2 Omega t + 0.3) through the angle-addition recursion
    f = ca.Function("f", [t, x, p], [ca.vertcat(x[1], -x[0] + p[0] * ca.sin(2 * (p[1] * t) + 0.3))])
    g = ode_from_function(f, ["u", "v"], ["a", "om"], [0.7, 1.3])
    th = 0.9
    with _Loaded(g.text) as m:
        got = m.rhs([0.1, 0.2, math.sin(th), math.cos(th)])[1]
    want = -0.1 + 0.7 * math.sin(2 * th + 0.3)
    out.append(("sin(2 Omega t + 0.3) accepted", f"xpp - exact {got - want:+.1e}"))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", type=int, default=5, help="Table 6.1 case [5]")
    ap.add_argument("--omegas", default="0.5,1.5,2.8", help="speeds of the steady-state check [0.5,1.5,2.8]")
    ap.add_argument("--samples", type=int, default=200, help="random states per right-hand-side check [200]")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(20261215)
    # friction switched on for the rhs check, so every term of the equations is exercised
    fr = {"mu3": 0.08, "mu4": 0.4}

    print("1. Right-hand side, XPPAUT evaluating the file vs the CasADi function (random states on the "
          "oscillator's cycle, Omega 0.3..5; mu3 = 0.08, mu4 = 0.4)\n")
    print(f"{'model':<26} {'file':<10} {'instr':>6} {'fixed':>6} {'lines':>6} {'max|d f|':>10} {'max|f|':>9}")
    for label, d in [("printed (4.21), N=1", _design(args.case, 1, "printed", **fr)),
                     ("consistent, N=1", _design(args.case, 1, "consistent", **fr)),
                     *[(f"galerkin, N={N}", _design(args.case, N, "galerkin", **fr)) for N in (1, 2, 4, 12)]]:
        g = design_ode(d)
        w, s = check_rhs(d, g.text, args.samples, rng)
        print(f"{label:<26} {'generated':<10} {g.n_instructions:>6} {g.n_fixed:>6} "
              f"{g.text.count(chr(10)):>6} {w:>10.1e} {s:>9.2e}", flush=True)
        if d.variant in ("printed", "consistent"):
            text = ode_text(d)
            w, s = check_rhs(d, text, args.samples, rng)
            print(f"{'':<26} {'hand':<10} {'':>6} {'':>6} {text.count(chr(10)):>6} {w:>10.1e} {s:>9.2e}")

    print(f"\n2. Steady state: XPPAUT (CVODE tol 1e-12) from rest vs cranksynth's orbit at the same phase, "
          f"case {args.case}\n")
    print(f"{'model':<22} {'file':<10} {'Omega':>6} {'periods':>7} {'stable':>6} {'|z_xpp - z_cs|':>14} "
          f"{'vs fine mesh':>12} {'cs mesh err':>11} {'max|z|':>9} {'xpp [s]':>7}")
    worst = 0.0
    omegas = [float(w) for w in args.omegas.split(",")]
    for label, d, hand in [("printed (4.21), N=1", _design(args.case, 1, "printed"), True),
                           ("galerkin, N=1", _design(args.case, 1, "galerkin"), False),
                           ("galerkin, N=2", _design(args.case, 2, "galerkin"), False),
                           ("galerkin, N=4", _design(args.case, 4, "galerkin"), False)]:
        files = [("generated", design_ode(d).text)] + ([("hand", ode_text(d))] if hand else [])
        for w in omegas:
            for fname, text in files:
                r = steady_state(d, text, w)
                worst = max(worst, r["diff"])
                print(f"{label:<22} {fname:<10} {w:>6.2f} {r['periods']:>7} {str(r['stable']):>6} "
                      f"{r['diff']:>14.1e} {r['diff_fine']:>12.1e} {r['cs_mesh']:>11.1e} {r['scale']:>9.2e} "
                      f"{r['xpp_s']:>7.2f}", flush=True)
    print(f"\nlargest |z_xpp - z_cs|: {worst:.1e} (target ~1e-8)")

    print("\n3. Forms of t the oscillator cannot express are refused:\n")
    for label, msg in refusals():
        print(f"  {label:<30} {msg}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
