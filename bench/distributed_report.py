"""Cost of each section of a study of the distributed rod, with what the bounded sections covered.

Runs ``cranksynth.study.run_study`` on

* ``--rod default``: the default study with its rod as the distributed rod
  (``{"rod": {**DEFAULT_STUDY["rod"], "model": "distributed"}}``: 0.5 m steel, eta =
  0.00231, the response over Omega 0.3..3);
* ``--rod stubby``: the stubby rod of tests/test_distributed_cli_files.py, Table 6.1
  case 5 with eta = 0.02, alpha2 = 3.1 as a dimensionless ``[design]``, the response over
  Omega 0.85..1.0, operating speed 0.8;

neither has an ``[optimization]`` table, so neither optimizes (a distributed study runs
only a problem of its own table); ``--optimize`` adds the section problem of
tests/test_distributed_design.py (minimize the first harmonic at Omega = 1.2 over eta in
[0.005, 0.03] with the amplitude at 0.8 below 0.0117: one bounded SCP run);

and prints each section's wall time and process CPU time (the machine may be shared: the
CPU time is the steadier number), then what the period-2 branches, the tongue, the
superharmonics against S and the optimization covered.  Run from the repository root::

    python bench/distributed_report.py --rod default
    python bench/distributed_report.py --rod stubby --out /tmp/stubby_report
    python bench/distributed_report.py --rod stubby --optimize
"""

from __future__ import annotations

import argparse
import time

from cranksynth.study import DEFAULT_STUDY, run_study
from cranksynth.study import runner as rn

STUDIES = {
    "default": {"rod": {**DEFAULT_STUDY["rod"], "model": "distributed"}},
    "stubby": {"design": {"S": 0.5, "xi": 0.01, "mu2": 0.02, "eta": 0.02, "alpha2": 3.1},
               "response": {"omega": [0.85, 1.0]}, "operating": {"omega": 0.8},
               "harmonics": {"omega": [0.85, 1.0, 3]}, "modal": {"samples": 4}},
}

#: The eta section problem (``--optimize``).
SECTION_PROBLEM = {"name": "first harmonic above resonance, amplitude below it limited",
                   "variables": {"eta": [0.005, 0.03]},
                   "objective": {"type": "superharmonic_amplitude", "order": 1, "omega": 1.2},
                   "constraints": [{"type": "amplitude_limit", "omega": 0.8, "max_amplitude": 0.0117}]}


def _timed_sections() -> dict:
    """Wrap each section function so that its CPU time is recorded too."""
    cpu: dict = {}
    wrapped = []
    for name, text, weight, fn, required in rn.SECTIONS:
        def timed(run, fn=fn, name=name):
            t0 = time.process_time()
            try:
                fn(run)
            finally:
                cpu[name] = time.process_time() - t0
        wrapped.append((name, text, weight, timed, required))
    rn.SECTIONS[:] = wrapped
    return cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rod", choices=sorted(STUDIES), default="default")
    ap.add_argument("--out", help="also write the report into this directory")
    ap.add_argument("--optimize", action="store_true", help="add the eta section problem as [optimization]")
    args = ap.parse_args()
    spec = dict(STUDIES[args.rod])
    if args.optimize:
        spec["optimization"] = SECTION_PROBLEM
    cpu = _timed_sections()
    t0, c0 = time.perf_counter(), time.process_time()
    res = run_study(spec, progress=False)
    wall, total_cpu = time.perf_counter() - t0, time.process_time() - c0
    timings = res.data["provenance"]["timings"]
    print(f"{args.rod}: {res.data['design']['dimensionless']}")
    print(f"{'section':<16}{'wall [s]':>10}{'cpu [s]':>10}")
    for name, _, _, _, _ in rn.SECTIONS:
        if name in timings:
            print(f"{name:<16}{timings[name]:>10.1f}{cpu.get(name, float('nan')):>10.1f}")
    print(f"{'total':<16}{wall:>10.1f}{total_cpu:>10.1f}")
    print("failures:", res.failures or "none")
    d = res.data
    pb = d.get("pd_branches") or {}
    print("period-2 branches:", (pb.get("bounded") or {}).get("omega"),
          [(b["from"], b["n_points"], round(b["omega_min"], 6), round(b["omega_max"], 6), b["stop"])
           for b in pb.get("branches", [])])
    iv = d.get("instability") or {}
    print("instability:", iv.get("status"), iv.get("width"))
    tg = d.get("tongue") or {}
    print("tongue:", tg.get("bounds"), tg.get("omega_bounds"), "points", tg.get("n_points"),
          "complete", tg.get("complete"), "covered", (tg.get("bounded") or {}).get("covered"),
          "tip", tg.get("tip"))
    sh = d.get("superharmonic") or {}
    print("superharmonic: S", sh.get("S"), "asked", sh.get("n_asked"))
    o = d.get("optimization")
    if isinstance(o, dict) and "method" in o:
        print("optimization:", o["method"], o["iterations"], "iterations;", o["message"],
              "success", o["success"])
    if args.out:
        from cranksynth.report import write_report

        print("report:", write_report(res, args.out, force=True))


if __name__ == "__main__":
    main()
