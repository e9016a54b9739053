"""Compile time against run time of the report's largest kernels under several sets of C compiler flags.

For the printed rod's condensed interval function and the two-mode Galerkin rod's
condensed and plain interval functions, generates the C code once and, per flag set,
prints the compiler's CPU time and the evaluation time of the kernel mapped over 24
intervals (best of 5 x 200 calls); with ``--exact N`` instead the exact rod's stage block
and second-derivative kernel of N modes (the default study's: N = 3), mapped over 96 stage
points, a time per point.  Run from the repository root::

    python bench/compile_flags.py
    python bench/compile_flags.py --flags "-O2" "-O1" "-O1 -fno-inline"
    python bench/compile_flags.py --exact 3 --flags "-O1" "-O0"
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import tempfile
import time

import casadi as ca
import numpy as np

from cranksynth.core._compile import _compiler
from cranksynth.core.collocation.kernels import _condensed_graph, _interval_graph
from cranksynth.rod import exact
from cranksynth.rod.reduced_model import rod

INTERVALS = 24
POINTS = 96


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flags", nargs="+", default=["-O2", "-O1", "-O0"], help="flag sets, each one string")
    ap.add_argument("--exact", type=int, default=0, metavar="N",
                    help="the exact rod's stage block and second-derivative kernel of N modes instead")
    args = ap.parse_args()
    cc = _compiler()
    if cc is None:
        raise SystemExit("no C compiler found")
    rng = np.random.default_rng(1)
    if args.exact:
        n = 2 * args.exact
        point = [np.linspace(0, 6, POINTS)[None], rng.uniform(-0.01, 0.01, (n, POINTS)),
                 np.array([0.5, 0.01, 0.02, 0.0, 0.0, 1.5])]
        kernels = [(f"exact rod N={args.exact}, stage block", exact.stage_block_function(args.exact), point),
                   (f"exact rod N={args.exact}, second", exact.stage_second_function(args.exact),
                    [*point, rng.normal(size=(n, n * POINTS))])]
        count = POINTS
    else:
        kernels = [(label, g, None) for label, g in (
            ("printed rod, condensed", _condensed_graph(rod("printed", 1), 4)),
            ("2-mode Galerkin, condensed", _condensed_graph(rod("galerkin", 2), 4)),
            ("2-mode Galerkin, interval", _interval_graph(rod("galerkin", 2), 4)))]
        count = INTERVALS
    tmp = tempfile.mkdtemp(prefix="cranksynth-flags-")
    try:
        for label, g, inputs in kernels:
            cg = ca.CodeGenerator(f"{g.name()}.c", {"with_header": False})
            cg.add(g)
            cg.generate(tmp + os.sep)
            c = os.path.join(tmp, f"{g.name()}.c")
            if inputs is None:
                n, nk, npar = g.size1_in(0), g.size1_in(1), g.size1_in(4)
                inputs = [rng.uniform(-0.1, 0.1, (n, INTERVALS)), rng.uniform(-0.1, 0.1, (nk, INTERVALS)),
                          np.linspace(0, 1, INTERVALS)[None], np.full((1, INTERVALS), 1 / INTERVALS),
                          np.array([0.5, 0.05, 0.02, 0.01, 0.01, 1.5])[:npar], 1.0]
                shared = [4, 5]
            else:
                shared = [2]
            for i, flags in enumerate(args.flags):
                so = os.path.join(tmp, f"{g.name()}_{i}.so")
                c0 = _children_cpu()
                subprocess.run([cc, *flags.split(), "-fPIC", "-shared", c, "-o", so, "-lm"], check=True)
                compile_cpu = _children_cpu() - c0
                F = ca.external(g.name(), so).map("m", "serial", count, shared, [])
                F(*inputs)
                best = np.inf
                for _ in range(5):
                    t0 = time.process_time()
                    for _ in range(200):
                        F(*inputs)
                    best = min(best, (time.process_time() - t0) / 200)
                # per call of the 24 mapped intervals, or per stage point of the exact rod's kernels
                per, each = (" a point", best / count) if args.exact else ("", best)
                print(f"{label:32s}{os.path.getsize(c) // 1000:5d} kB  {flags:40s}"
                      f"compile {compile_cpu:5.2f} s CPU  eval {each * 1e6:7.1f} us{per}", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
