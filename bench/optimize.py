"""Design-optimization wall times (the targets are listed in bench/README.md).

Targets: a single-variable optimization in under 5 s; a three-variable band
problem (Floquet margin over an operating band, superharmonic caps) in under
a minute, with exact derivatives (no finite differences) and progress shown.

Problems (the TOML files are the ones in examples/, so the bench and the
CLI solve the same thing):

* ``h2``: minimize the 2nd-harmonic amplitude at Omega = 0.5 over S in [0, 1]
  (xi 0.01, mu2 0.02; examples/superharmonic_half.toml), SCP and NLP;
* ``h3``: the 3rd harmonic at Omega = 1/3 over S in [0, 2.5] (xi 0.05), SCP
  from S = 0.5 and multistart from S = 2 (examples/superharmonic_third.toml);
* ``width``: minimize the PD1..PD2 instability width over (S, mu2) with a cap
  on the Omega = 1/2 superharmonic and a Floquet margin on Omega in [0.3, 0.8]
  (examples/width_vs_superharmonic.toml);
* ``band``: the three-variable band design of a physical rod
  (examples/band_design.toml): least mu2 over (S, xi, mu2) with 2nd/3rd
  harmonic caps over rpm bands and |lambda| <= 0.95 over 2500..5000 rpm.

Each is run once with progress shown (untimed: the first call in a process
loads compiled code and builds mapped functions), then ``--repeats`` times
silently; the median wall time is reported with iterations and model
evaluations (one evaluation = every term of the problem, values and exact
gradients, at one design).  Timings are wall clock on a shared machine: the
load average is recorded.

Run from the repository root::

    python bench/optimize.py                     # ~1-2 min
    python bench/optimize.py --problems h2,band --repeats 5
    python bench/optimize.py --json bench/out/optimize.json --md bench/out/optimize.md
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cranksynth as cs  # noqa: E402
from cranksynth import files  # noqa: E402
from cranksynth.analysis.design import DesignProblem  # noqa: E402

EXAMPLES = ROOT / "examples"

#: name -> (problem file, start S or None, method, target seconds or None)
RUNS = {
    "h2/scp": ("superharmonic_half.toml", None, "scp", 5.0),
    "h2/nlp": ("superharmonic_half.toml", None, "nlp", 5.0),
    "h3/scp": ("superharmonic_third.toml", 0.5, "scp", 5.0),
    "h3/multistart": ("superharmonic_third.toml", 2.0, "multistart", None),
    "h3/auto": ("superharmonic_third.toml", 2.0, "auto", 2.0),
    "width/scp": ("width_vs_superharmonic.toml", None, "scp", 60.0),
    "band/scp": ("band_design.toml", None, "scp", 60.0),
    "band/auto": ("band_design.toml", None, "auto", 60.0),
}


def evaluations(res) -> int:
    """Model evaluations of an SCP run: the start plus one per trial step."""
    return 1 + sum(1 for h in res.history if "accepted" in h)


def problem_for(fname: str, start_S):
    prob = DesignProblem.from_toml(str(EXAMPLES / fname))
    if start_S is not None:
        z = prob.start
        z[prob.names.index("S")] = start_S
        prob = prob.with_start(z)
    return prob


def bench_one(name: str, repeats: int) -> dict:
    fname, start_S, method, target = RUNS[name]
    prob = problem_for(fname, start_S)
    print(f"\n== {name}: {prob.name} ({method}, variables {', '.join(prob.names)})", flush=True)
    t0 = time.perf_counter()
    first = cs.optimize(prob, method=method, progress=True, certify=False)
    t_first = time.perf_counter() - t0
    times, res = [], first
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = cs.optimize(prob, method=method, certify=False)
        times.append(time.perf_counter() - t0)
    med = statistics.median(times) if times else t_first
    row = {
        "name": name, "problem": prob.name, "file": f"examples/{fname}", "method": method,
        "variables": dict(zip(prob.names, map(float, res.z), strict=True)),
        "objective": res.objective, "success": res.ok, "message": res.message,
        "iterations": res.iterations,
        "evaluations": None if res.method in ("nlp", "multistart") else evaluations(res),
        "starts": len(res.starts) if res.starts else None,
        "first_call_s": t_first, "times_s": times, "median_s": med, "target_s": target,
        "meets_target": None if target is None else med < target,
    }
    ev = "-" if row["evaluations"] is None else row["evaluations"]
    print(f"   {'ok' if res.ok else 'FAILED'}  z = {row['variables']}  objective {res.objective:.8e}")
    verdict = "" if target is None else \
        f"; target < {target:g} s: {'met' if row['meets_target'] else 'MISSED'}"
    print(f"   median {med:.3f} s over {repeats} (first call {t_first:.3f} s), "
          f"{res.iterations} iterations, {ev} model evaluations{verdict}", flush=True)
    return row


def markdown(rows: list[dict], meta: dict) -> str:
    out = ["# Design optimization timings (bench/optimize.py)", "",
           f"Load average at start {meta['loadavg_start']}, at end {meta['loadavg_end']}; "
           f"{meta['cpus']} CPUs; median of {meta['repeats']} runs after one run with progress.", "",
           "| run | variables at the optimum | objective | iterations | evaluations | median [s] "
           "| first call [s] | target |",
           "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        var = ", ".join(f"{k} = {v:.7g}" for k, v in r["variables"].items())
        ev = "-" if r["evaluations"] is None else str(r["evaluations"])
        if r["starts"]:
            ev = f"{r['starts']} starts"
        tgt = "-" if r["target_s"] is None else \
            f"< {r['target_s']:g} s: {'met' if r['meets_target'] else 'MISSED'}"
        out.append(f"| {r['name']} | {var} | {r['objective']:.6e} | {r['iterations']} | {ev} "
                   f"| {r['median_s']:.3f} | {r['first_call_s']:.3f} | {tgt} |")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", default="h2,h3,width,band",
                    help="comma-separated among h2, h3, width, band [all]")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per problem [3]")
    ap.add_argument("--json", default=str(ROOT / "bench" / "out" / "optimize.json"))
    ap.add_argument("--md", default=str(ROOT / "bench" / "out" / "optimize.md"))
    args = ap.parse_args(argv)
    wanted = [p.strip() for p in args.problems.split(",") if p.strip()]
    unknown = [p for p in wanted if not any(n.startswith(p + "/") for n in RUNS)]
    if unknown or args.repeats < 0:
        ap.error(f"unknown problem {unknown[0]!r}" if unknown else "--repeats must be >= 0")
    meta = {"loadavg_start": [round(x, 2) for x in os.getloadavg()], "cpus": os.cpu_count(),
            "repeats": args.repeats}
    rows = [bench_one(n, args.repeats) for n in RUNS if n.split("/")[0] in wanted]
    meta["loadavg_end"] = [round(x, 2) for x in os.getloadavg()]
    files.write_json(args.json, {"meta": meta, "runs": rows})
    md = markdown(rows, meta)
    files.write_text(args.md, md)
    print("\n" + md)
    missed = [r["name"] for r in rows if r["meets_target"] is False or not r["success"]]
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
