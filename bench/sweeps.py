"""Sweep throughput and the tolerance study at scale (docs/sweeps.md, "Performance").

The targets: the 2000-design orbit grid ``--task orbit --omega 1.5
--grid S=0:1:2000`` at <= 2.5 ms a design serially; the two-worker run at
least 1.7 times faster than serial on a 2-core machine; a Dask LocalCluster
giving the local numbers to the last bit; a 10^4-sample tolerance study of the
default rod in minutes, its violation probability checked against a direct
count on 10^5 samples.

What is measured (``time.perf_counter``):

* ``orbit``: the solver alone, a cold ``cs.periodic_orbit(case, 1.5)`` for each
  of the 27 Table 6.1 cases (median of 5 solves each, after one untimed), and
  the median over the cases -- the per-design cost a sweep is compared with;
* ``serial``, ``local`` and ``kept``: ``sweep(grid, ("orbit", {"omega": 1.5}),
  out=log)`` with ``executor="serial"``, with ``workers=2`` after
  ``close_workers()`` (the workers started by the sweep, as in one CLI run),
  and once more with ``workers=2`` (the workers kept from the sweep before, as
  in a script or notebook that sweeps again), in turn ``--repeats`` times (so
  all see the same load); the wall time of the call (worker start and the log
  included) over 2000; the speed-ups are serial over local and over kept
  within each repeat, and every run's values are compared with the first
  serial run's bit for bit.  Beside it, from the items' CPU times in the logs (``cpu_s``), the
  speed-up two free cores would give: the serial items' CPU over the busiest
  worker's; and the share of a core the serial run got (its CPU over its wall
  time) -- below 100 % the machine was busy;
* ``cli``: the same sweeps as a user types them (``python -m cranksynth.cli
  sweep ... --serial`` and ``--workers 2``, the default model), wall time of the
  process (interpreter start and imports included), ``--cli-repeats`` times
  alternately, and the ratio of their medians;
* ``dask``: the grid on ``LocalCluster(n_workers=2, threads_per_worker=1,
  processes=True)`` through its address, compared bit for bit with the local
  run (last: the cluster leaves a thread behind, after which local sweeps spawn
  their workers instead of forking them);
* ``--tolerance``: ``cs.tolerance_study`` of the default study's rod (0.5 m
  steel, 20 x 4 mm, 5 mm crank, 157 g slider, 3000 rpm) with m_slider +- 5 g,
  r +- 0.05 mm, mu_c +- 10 % (uniform), ``--n`` samples (10^4) of every
  quantity on 2 workers, then 10x as many samples of the response alone (another
  seed) for a direct count of the limit ``stress_MPa <= 126`` (each sample's
  stresses: about 16 ms of CPU a response sample of the default rod,
  docs/sweeps.md).

The load average (``os.getloadavg``) is printed with every timing: the
machine is shared, and the medians are what to quote.

Run from the repository root::

    python bench/sweeps.py                       # the sweep numbers, ~1 minute
    python bench/sweeps.py --repeats 5 --tolerance --n 300 --json bench/out/sweeps.json
                                                 # + 300 samples of every quantity, 3000 of the response
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import cranksynth as cs  # noqa: E402
from cranksynth.analysis.sweep import grid_designs, sweep  # noqa: E402

TASK = ("orbit", {"omega": 1.5})
N = 2000


def load() -> str:
    return "load {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def bench_orbit() -> dict:
    times = []
    for k in sorted(cs.TABLE_6_1):
        d = cs.case(k)
        cs.periodic_orbit(d, 1.5)
        reps = []
        for _ in range(5):
            t0 = time.perf_counter()
            cs.periodic_orbit(d, 1.5)
            reps.append(time.perf_counter() - t0)
        times.append(statistics.median(reps))
    out = {"median_ms": 1e3 * statistics.median(times), "max_ms": 1e3 * max(times), "load": load()}
    print(f"cold orbit at Omega = 1.5, median over Table 6.1: {out['median_ms']:.3f} ms "
          f"(worst case {out['max_ms']:.3f} ms)  [{out['load']}]", flush=True)
    return out


def _cpu(log: Path) -> tuple[float, dict[str, float]]:
    """Total CPU seconds of a sweep's items and per worker process, from its log."""
    per: dict[str, float] = {}
    for line in log.read_text().split("\n")[1:-1]:
        rec = json.loads(line)
        per[rec["worker"]] = per.get(rec["worker"], 0.0) + rec.get("cpu_s", math.nan)
    return sum(per.values()), per


def bench_grid(repeats: int, tmp: Path) -> tuple[dict, object]:
    from cranksynth.analysis.sweep import close_workers

    base = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed")
    designs = grid_designs(base, {"S": np.linspace(0.0, 1.0, N)})
    ref = None
    rows = []
    for r in range(repeats):
        logs = tmp / f"serial{r}.jsonl", tmp / f"cold{r}.jsonl", tmp / f"kept{r}.jsonl"
        c0, t0 = time.process_time(), time.perf_counter()
        a = sweep(designs, TASK, executor="serial", progress=False, out=logs[0])
        ts, cs_ = time.perf_counter() - t0, time.process_time() - c0
        la = load()
        close_workers()                 # the cold run starts its workers (as one CLI sweep does)
        t0 = time.perf_counter()
        b = sweep(designs, TASK, workers=2, progress=False, out=logs[1])
        tl = time.perf_counter() - t0
        t0 = time.perf_counter()        # the next sweep of the process: workers kept
        k = sweep(designs, TASK, workers=2, progress=False, out=logs[2])
        tk = time.perf_counter() - t0
        lb = load()
        assert not b.provenance["workers_kept"] and k.provenance["workers_kept"]
        ref = ref or a
        same = a.values == ref.values and b.values == ref.values and k.values == ref.values
        cpu_serial, _ = _cpu(logs[0])
        cpu_local, per = _cpu(logs[1])
        # what the engine would give with a free core per worker: the serial items' CPU
        # over the busiest worker's (ignoring the start of the workers, measured in wall)
        ideal = cpu_serial / max(per.values())
        rows.append({"serial_s": ts, "local_s": tl, "kept_s": tk, "speedup": ts / tl,
                     "speedup_kept": ts / tk, "identical": same,
                     "serial_ms_per_design": 1e3 * ts / N, "local_ms_per_design": 1e3 * tl / N,
                     "kept_ms_per_design": 1e3 * tk / N,
                     "serial_core_share": cs_ / ts, "items_cpu_serial_s": cpu_serial,
                     "items_cpu_local_s": cpu_local, "cpu_speedup": ideal,
                     "start_method": b.provenance["start_method"], "load_serial": la, "load_local": lb})
        print(f"repeat {r + 1}: serial {1e3 * ts / N:.3f} ms/design ({ts:.2f} s, {cs_ / ts:.0%} of a core) "
              f"[{la}]; 2 workers {1e3 * tl / N:.3f} ms/design ({tl:.2f} s, {b.provenance['start_method']}), "
              f"kept {1e3 * tk / N:.3f} ({tk:.2f} s) [{lb}]; speed-up {ts / tl:.2f}, kept {ts / tk:.2f} "
              f"(from CPU times {ideal:.2f}); bit-identical {same}", flush=True)
        for f in logs:
            f.unlink()
    close_workers()
    keys = ("serial_ms_per_design", "local_ms_per_design", "kept_ms_per_design", "speedup", "speedup_kept",
            "cpu_speedup", "serial_core_share")
    med = {k: statistics.median(x[k] for x in rows) for k in keys}
    print(f"median of {repeats}: serial {med['serial_ms_per_design']:.3f} ms/design (target <= 2.5), "
          f"2 workers {med['local_ms_per_design']:.3f} ms/design, speed-up {med['speedup']:.2f} "
          f"(target >= 1.7), with the workers kept from the sweep before {med['speedup_kept']:.2f} "
          f"(from the items' CPU times {med['cpu_speedup']:.2f})", flush=True)
    return {"repeats": rows, "median": med, "all_identical": all(x["identical"] for x in rows)}, ref


def bench_cli(repeats: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    argv = [sys.executable, "-m", "cranksynth.cli", "sweep", "--task", "orbit", "--omega", "1.5",
            "--grid", f"S=0:1:{N}", "--quiet"]
    runs: dict[str, list[float]] = {"serial": [], "workers2": []}
    for _ in range(repeats):             # alternately, so that both see the same load
        for name, extra in (("serial", ["--serial"]), ("workers2", ["--workers", "2"])):
            t0 = time.perf_counter()
            subprocess.run(argv + extra, check=True, env=env)
            runs[name].append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import cranksynth"], check=True, env=env)
    out = {name: {"wall_s": statistics.median(t), "runs_s": t} for name, t in runs.items()}
    out["import_s"] = time.perf_counter() - t0
    out["speedup"] = out["serial"]["wall_s"] / out["workers2"]["wall_s"]
    out["load"] = load()
    print(f"command line, medians of {repeats} alternating runs: --serial {out['serial']['wall_s']:.2f} s, "
          f"--workers 2 {out['workers2']['wall_s']:.2f} s, speed-up {out['speedup']:.2f} (target >= 1.7; "
          f"python -c 'import cranksynth' alone: {out['import_s']:.2f} s)  [{load()}]", flush=True)
    return out


def bench_dask(ref) -> dict:
    import logging

    import distributed

    logging.getLogger("distributed").setLevel(logging.ERROR)
    base = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed")
    designs = grid_designs(base, {"S": np.linspace(0.0, 1.0, N)})
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        sweep(designs[:64], TASK, executor=cluster.scheduler_address, progress=False)   # workers warm
        t0 = time.perf_counter()
        res = sweep(designs, TASK, executor=cluster.scheduler_address, progress=False)
        t = time.perf_counter() - t0
    same = res.values == ref.values
    print(f"Dask LocalCluster (2 worker processes): {1e3 * t / N:.3f} ms/design ({t:.2f} s), values "
          f"bit-identical to the local run: {same}  [{load()}]", flush=True)
    return {"wall_s": t, "ms_per_design": 1e3 * t / N, "identical": same, "load": load()}


def bench_tolerance(n: int) -> dict:
    from cranksynth.study import DEFAULT_STUDY

    rod = dict(DEFAULT_STUDY["rod"])
    tol = {"m_slider": "5g", "r": "0.05mm", "mu_c": "10%"}
    limit = "stress_MPa<=126"
    t0 = time.perf_counter()
    st = cs.tolerance_study(rod, tol, n=n, rpm=3000, seed=11, limits=[limit, "pd1_rpm>=4110"],
                            progress=False, workers=2)
    t_small = time.perf_counter() - t0
    l_small = load()
    print("\n".join(st.summary_lines()), flush=True)
    print(f"{n} samples of every quantity: {t_small:.1f} s ({t_small / 60:.2f} min) [{l_small}]", flush=True)
    t0 = time.perf_counter()
    big = cs.tolerance_study(rod, tol, n=10 * n, rpm=3000, seed=12, limits=[limit], progress=False, workers=2,
                             quantities=["response"], max_items=10 * n)
    t_big = time.perf_counter() - t0
    p1, p2 = st.probability(limit), big.probability(limit)
    se = math.sqrt(p1["p"] * (1 - p1["p"]) / p1["n"] + p2["p"] * (1 - p2["p"]) / p2["n"])
    inside = p1["lo"] <= p2["p"] <= p1["hi"]
    print(f"{10 * n} samples of the response: {t_big:.1f} s [{load()}]\n"
          f"P({limit}): {p1['p']:.4f} (Wilson 95 % {p1['lo']:.4f} .. {p1['hi']:.4f}, {p1['violations']} of "
          f"{p1['n']}) against the direct count {p2['p']:.4f} ({p2['violations']} of {p2['n']}; "
          f"{p2['lo']:.4f} .. {p2['hi']:.4f}); inside the interval: {inside}; difference "
          f"{(p1['p'] - p2['p']) / se:+.2f} combined standard errors", flush=True)
    infl = {q: st.influence(q)[0]["tolerance"] for q in st.quantities if st.influence(q)}
    return {"n": n, "wall_s": t_small, "load": l_small, "timings": st.timings, "failed": st.failures,
            "probability": p1, "check": {"n": 10 * n, "wall_s": t_big, "probability": p2, "inside": inside,
                                         "z": (p1["p"] - p2["p"]) / se},
            "most_influential": infl, "summary": st.summary_lines()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="serial/local repeats [3]")
    ap.add_argument("--no-cli", action="store_true", help="skip the command-line timings")
    ap.add_argument("--cli-repeats", type=int, default=5, help="alternating command-line runs of each [5]")
    ap.add_argument("--no-dask", action="store_true", help="skip the Dask LocalCluster run")
    ap.add_argument("--tolerance", action="store_true", help="also the 10^4-sample tolerance study")
    ap.add_argument("--n", type=int, default=10_000, help="samples of the tolerance study [10000]")
    ap.add_argument("--json", default=None, help="write the numbers here")
    args = ap.parse_args()
    print(f"bench/sweeps.py on {os.cpu_count()} CPUs, cranksynth {cs.__version__}  [{load()}]", flush=True)
    out = {"cpus": os.cpu_count(), "orbit": bench_orbit()}
    with tempfile.TemporaryDirectory() as tmp:
        out["grid"], ref = bench_grid(args.repeats, Path(tmp))
    if not args.no_cli:
        out["cli"] = bench_cli(args.cli_repeats)
    if args.tolerance:
        out["tolerance"] = bench_tolerance(args.n)
    if not args.no_dask:
        out["dask"] = bench_dask(ref)
    if args.json:
        cs.files.write_json(args.json, out)
    ok = out["grid"]["all_identical"] and out.get("dask", {}).get("identical", True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
