"""Parameter sweeps: executors agree, a killed sweep resumes, bad input is named."""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import signal
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import cranksynth as cs
from cranksynth.analysis.sweep import (
    SweepOptions,
    Task,
    grid_designs,
    read_sweep,
    steady_amplitude,
    sweep,
    tolerance_designs,
)
from cranksynth.cli import main

BASE = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed")
TASK = ("steady_amplitude", {"omega": 0.5})
TESTS = str(Path(__file__).resolve().parent)


# ----------------------------------------------------------- tasks run by workers


@dataclass(frozen=True)
class CountingTask:
    """Leaves one file per call in ``calls`` (so recomputation is visible), then
    returns the linear response amplitude (4.24) of the design at Omega = 0.5."""

    calls: str = field(compare=False)   # not part of the task's identity
    delay: float = field(default=0.0, compare=False)
    omega: float = 0.5

    def __call__(self, design: cs.Design) -> dict[str, float]:
        Path(self.calls, f"{design.S!r}_{os.getpid()}_{uuid.uuid4().hex}").touch()
        time.sleep(self.delay)
        w = self.omega
        amp = (2 / math.pi) * design.xi * w**2 / math.hypot(1 - w**2, 2 * design.mu2 * w)
        return {"amplitude": amp, "S": design.S}


def calls_by_S(calls: Path) -> dict[float, int]:
    out: dict[float, int] = {}
    for f in calls.iterdir():
        s = float(f.name.split("_")[0])
        out[s] = out.get(s, 0) + 1
    return out


def fails_above(design: cs.Design) -> dict[str, float]:
    if design.S > 0.6:
        raise cs.ConvergenceError(f"synthetic failure at S={design.S}", 3, [1.0, 0.5, 0.4])
    return {"S2": design.S**2}


def buggy(design: cs.Design) -> dict[str, float]:
    if design.S > 0.6:
        raise ValueError("a bug in the task")
    return {"S2": design.S**2}


def scaled(design: cs.Design, k: float) -> dict[str, float]:
    return {"kS": k * design.S}


def resume_designs() -> list[cs.Design]:
    return grid_designs(BASE, {"S": np.linspace(0.0, 1.5, 16)})


# ------------------------------------------------------------------ design helpers


def test_grid_designs_c_order_and_names():
    g = grid_designs(BASE, {"S": [0.0, 1.0], "xi": [0.01, 0.05, 0.1]})
    assert [(d.S, d.xi) for d in g] == [(s, x) for s in (0.0, 1.0) for x in (0.01, 0.05, 0.1)]
    assert all(d.mu2 == 0.02 for d in g)
    assert len(grid_designs({"S": 0.5, "xi": 0.01, "mu2": 0.02}, {"mu2": np.linspace(0, 0.1, 5)})) == 5
    with pytest.raises(cs.ParameterError) as e:
        grid_designs(BASE, {"Omega": [1, 2]})
    assert e.value.name == "Omega"
    with pytest.raises(cs.ParameterError) as e:
        grid_designs(BASE, {"xi": [0.5, 1.0]})
    assert e.value.name == "xi"
    with pytest.raises(cs.ParameterError) as e:
        grid_designs(BASE, {"S": []})
    assert e.value.name == "S"
    with pytest.raises(cs.ParameterError) as e:
        grid_designs({"S": 0.5, "xi": 0.01}, {"S": [1]})
    assert e.value.name == "mu2"


def test_tolerance_designs_reproducible_and_bounded():
    a = tolerance_designs(BASE, {"S": 0.05, "mu2": 0.002}, n=200, seed=7)
    b = tolerance_designs(BASE, {"S": 0.05, "mu2": 0.002}, n=200, seed=7)
    assert a == b and len(a) == 200
    S = np.array([d.S for d in a])
    assert S.min() >= 0.45 and S.max() <= 0.55 and abs(S.mean() - 0.5) < 0.01
    assert all(d.xi == 0.01 for d in a)
    n = tolerance_designs(BASE, {"mu2": 0.002}, n=500, seed=1, distribution="normal")
    mu2 = np.array([d.mu2 for d in n])
    assert np.abs(mu2 - 0.02).max() <= 3 * 0.002 and 0.0015 < mu2.std() < 0.0025


@pytest.mark.parametrize("tol, n, kw, name", [
    ({"Q": 0.1}, 5, {}, "Q"),
    ({"variant": 0.1}, 5, {}, "variant"),
    ({"S": -0.01}, 5, {}, "tolerance of S"),
    ({"S": float("nan")}, 5, {}, "tolerance of S"),
    ({"mu2": 0.05}, 5, {}, "tolerance of mu2"),       # 0.02 - 0.05 < 0
    ({"xi": 0.01}, 5, {}, "tolerance of xi"),         # reaches xi = 0
    ({"mu2": 0.01}, 5, {"distribution": "normal"}, "tolerance of mu2"),  # 3 sigma < 0
    ({"S": 0.05}, 0, {}, "n"),
    ({"S": 0.05}, 2.5, {}, "n"),
    ({"S": 0.05}, 5, {"distribution": "lognormal"}, "distribution"),
    ({}, 5, {}, "tolerances"),
])
def test_tolerance_designs_bad_input_named(tol, n, kw, name):
    with pytest.raises(cs.ParameterError) as e:
        tolerance_designs(BASE, tol, n=n, seed=0, **kw)
    assert e.value.name == name


def test_task_validation_names_the_parameter():
    with pytest.raises(cs.ParameterError) as e:
        Task("no_such_task")
    assert e.value.name == "task"
    with pytest.raises(cs.ParameterError) as e:
        Task("steady_amplitude")
    assert e.value.name == "omega"
    with pytest.raises(cs.ParameterError) as e:
        Task("steady_amplitude", {"omega": 0.5, "omga": 1})
    assert e.value.name == "omga"
    with pytest.raises(cs.ParameterError) as e:
        Task("steady_amplitude", {"omega": -0.5})
    assert e.value.name == "omega"
    with pytest.raises(cs.ParameterError) as e:
        sweep([BASE], TASK, executor="serial", progress=False, workers=0)
    assert e.value.name == "workers"
    with pytest.raises(cs.ParameterError) as e:
        sweep([BASE], TASK, executor="nowhere", progress=False)
    assert e.value.name == "executor"
    with pytest.raises(cs.ParameterError) as e:
        sweep([{"S": 0.5, "xi": 0.01, "mu2": 0.02, "Omega": 1.0}], TASK, executor="serial")
    assert e.value.name == "Omega"


# ------------------------------------------------------------- the built-in task


def test_steady_amplitude_periods_and_agreement_with_collocation():
    r = steady_amplitude(BASE, omega=1.5)
    # the transient rotates by ~2 pi / 3 per period here: must still be period 1
    assert r["period_multiple"] == 1.0 and r["residual"] <= 1e-6
    r2 = steady_amplitude(BASE, omega=2.0)  # inside the PD interval (1.8297, 2.2267)
    assert r2["period_multiple"] == 2.0
    if hasattr(cs, "periodic_orbit"):
        for om, res in ((0.5, steady_amplitude(BASE, omega=0.5)), (1.5, r)):
            assert res["amplitude"] == pytest.approx(cs.periodic_orbit(BASE, om).amplitude, rel=1e-6)
    with pytest.raises(cs.ConvergenceError):
        steady_amplitude(BASE.replace(mu2=0.0), omega=0.5, max_periods=30)


# -------------------------------------------------------------------- executors


def test_serial_and_process_pool_identical():
    ds = grid_designs(BASE, {"S": [0.0, 0.5, 1.0], "mu2": [0.02, 0.04]})
    a = sweep(ds, TASK, executor="serial", progress=False)
    b = sweep(ds, TASK, progress=False, workers=2)
    assert b.provenance["executor"].startswith("local processes") and b.provenance["workers"] == 2
    assert a.values == b.values and a.designs == b.designs
    assert a.ok.all() and not a.failures
    amp = a.array("amplitude")
    assert np.all((amp > 1e-3) & (amp < 1e-2))
    np.testing.assert_array_equal(a.array("S"), [d.S for d in ds])
    t = a.table()
    assert t.shape == (6,) and t["ok"].all()
    np.testing.assert_array_equal(t["amplitude"], amp)


def test_dask_local_cluster_same_numbers_as_local(tmp_path):
    distributed = pytest.importorskip("distributed")
    ds = grid_designs(BASE, {"S": [0.0, 0.5, 1.0]})
    local = sweep(ds, TASK, progress=False, workers=2)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            viaclient = sweep(ds, TASK, executor=client, progress=False)
        # a scheduler address: the sweep opens (and closes) its own client
        viaaddr = sweep(ds, TASK, executor=cluster.scheduler_address, progress=False,
                        out=tmp_path / "d.jsonl")
    assert viaclient.provenance["executor"].startswith("dask:")
    assert local.values == viaclient.values == viaaddr.values
    assert read_sweep(tmp_path / "d.jsonl").values == local.values


# --------------------------------------------------------------- streaming, resume


def test_resume_after_sigkill_recomputes_nothing_finished(tmp_path):
    out, calls1, calls2, calls3 = (tmp_path / "s.jsonl", tmp_path / "c1", tmp_path / "c2",
                                   tmp_path / "c3")
    for c in (calls1, calls2, calls3):
        c.mkdir()
    code = (f"import sys; sys.path.insert(0, {TESTS!r})\n"
            "from test_sweep import CountingTask, resume_designs\n"
            "from cranksynth.analysis.sweep import sweep\n"
            f"sweep(resume_designs(), CountingTask({str(calls1)!r}, 0.15), out={str(out)!r},"
            " progress=False, workers=2)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if out.exists() and out.read_bytes().count(b'"index"') >= 4:
                break
            time.sleep(0.02)
        assert proc.poll() is None, f"sweep ended before it was killed: {proc.stderr.read()!r}"
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its worker processes
    finally:
        proc.wait(timeout=30)
        proc.stderr.close()
    lines = out.read_bytes().split(b"\n")[1:-1]
    finished = {json.loads(x)["design"]["S"] for x in lines}
    ds = resume_designs()
    assert 4 <= len(finished) < len(ds)

    res = sweep(ds, CountingTask(str(calls2)), out=out, executor="serial", progress=False)
    again = calls_by_S(calls2)
    assert not finished & set(again), "finished items were recomputed"
    assert set(again) | finished == {d.S for d in ds} and all(n == 1 for n in again.values())
    assert res.provenance["resumed"] == len(finished)
    assert res.provenance["computed"] == len(ds) - len(finished)
    fresh = sweep(ds, CountingTask(str(calls3)), executor="serial", progress=False)
    assert res.values == fresh.values and res.designs == fresh.designs
    # a third run reads everything and computes nothing
    calls4 = tmp_path / "c4"
    calls4.mkdir()
    assert sweep(ds, CountingTask(str(calls4)), out=out, progress=False).values == fresh.values
    assert not any(calls4.iterdir())


def test_truncated_last_line_is_discarded(tmp_path):
    out, calls = tmp_path / "s.jsonl", tmp_path / "c"
    calls.mkdir()
    ds = grid_designs(BASE, {"S": [0.0, 0.25, 0.5, 0.75]})
    full = sweep(ds, CountingTask(str(calls)), out=out, executor="serial", progress=False)
    data = out.read_bytes()
    last = data[:-1].rsplit(b"\n", 1)[1]
    out.write_bytes(data[: len(data) - 1 - len(last) // 2])  # killed mid-write
    cut = json.loads(last)["design"]["S"]
    for f in calls.iterdir():
        f.unlink()
    res = sweep(ds, CountingTask(str(calls)), out=out, executor="serial", progress=False)
    assert calls_by_S(calls) == {cut: 1}
    assert res.values == full.values
    assert out.read_bytes() .count(b"\n") == 1 + len(ds)  # header + one line per item
    assert [json.loads(x) for x in out.read_bytes().split(b"\n")[1:-1]]


def test_log_of_other_sweep_or_garbage_is_refused(tmp_path):
    out, out2, out3 = tmp_path / "s.jsonl", tmp_path / "p.jsonl", tmp_path / "c.jsonl"
    ds = grid_designs(BASE, {"S": [0.0, 0.5]})
    sweep(ds, fails_above, out=out, executor="serial", progress=False)
    sweep(ds, functools.partial(scaled, k=1.0), out=out2, executor="serial", progress=False)
    sweep(ds, CountingTask(str(tmp_path)), out=out3, executor="serial", progress=False)
    for other, task in ((grid_designs(BASE, {"S": [0.0, 0.6]}), fails_above), (ds, buggy)):
        with pytest.raises(cs.ParameterError) as e:
            sweep(other, task, out=out, executor="serial", progress=False)
        assert e.value.name == "out" and str(out) in str(e.value)
    for task in (CountingTask(str(tmp_path), omega=0.7), functools.partial(scaled, k=2.0)):
        with pytest.raises(cs.ParameterError) as e:  # a callable's configuration counts
            sweep(ds, task, out=out3 if isinstance(task, CountingTask) else out2, executor="serial",
                  progress=False)
        assert e.value.name == "out"
    lines = out.read_text().split("\n")
    out.write_text("\n".join([lines[0], "{not json", *lines[1:]]))
    with pytest.raises(cs.ParameterError, match="line 2"):
        sweep(ds, fails_above, out=out, executor="serial", progress=False)
    notalog = tmp_path / "x.jsonl"
    notalog.write_text('{"some": "thing"}\n')
    with pytest.raises(cs.ParameterError) as e:
        sweep(ds, fails_above, out=notalog, executor="serial", progress=False)
    assert e.value.name == "out"


def test_log_in_use_by_another_sweep_is_refused(tmp_path):
    fcntl = pytest.importorskip("fcntl")
    out = tmp_path / "s.jsonl"
    with open(out, "ab") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(cs.ParameterError) as e:
            sweep([BASE], fails_above, out=out, executor="serial", progress=False)
    assert e.value.name == "out"


def test_failures_recorded_per_item_and_bugs_stop_the_sweep(tmp_path):
    ds = grid_designs(BASE, {"S": [0.0, 0.5, 1.0, 1.5]})
    for ex in ("serial", None):
        res = sweep(ds, fails_above, executor=ex, progress=False, out=tmp_path / f"{ex}.jsonl")
        assert [f.index for f in res.failures] == [2, 3]
        assert res.failures[0].error == "ConvergenceError" and "S=1.0" in res.failures[0].message
        assert res.values[2] is None and res.provenance["failed"] == 2
        np.testing.assert_array_equal(res.array("S2"), [0.0, 0.25, np.nan, np.nan])
        again = read_sweep(tmp_path / f"{ex}.jsonl")
        assert [f.index for f in again.failures] == [2, 3]
    out = tmp_path / "bug.jsonl"
    with pytest.raises(ValueError, match="a bug"):
        sweep(ds, buggy, out=out, executor="serial", progress=False)
    assert read_sweep(out).provenance["indices"] == [0, 1]  # finished items kept
    with pytest.raises(ValueError, match="a bug"):
        sweep(ds, buggy, progress=False, options=SweepOptions(workers=1))
    # recording other exception types is a choice
    res = sweep(ds, buggy, executor="serial", progress=False, options=SweepOptions(catch=(ValueError,)))
    assert [f.error for f in res.failures] == ["ValueError", "ValueError"]


def test_progress_bar_runs(capsys):
    res = sweep(grid_designs(BASE, {"S": [0.0, 1.0]}), fails_above, executor="serial", progress=True)
    assert len(res.failures) == 1
    assert "sweep" in capsys.readouterr().err


# ---------------------------------------------------------------------------- CLI


def test_cli_sweep_grid_json_and_resume(tmp_path, capsys):
    out, js = tmp_path / "s.jsonl", tmp_path / "s.json"
    argv = ["sweep", "--variant", "printed",
            "--task", "steady_amplitude", "--omega", "0.5", "--grid", "S=0:1:3",
            "--grid", "mu2=0.02,0.04", "--out", str(out), "--json", str(js), "--serial"]
    assert main(argv) == 0
    assert "6 items (0 resumed, 6 computed, 0 failed)" in capsys.readouterr().out
    data = json.loads(js.read_text())
    assert len(data["values"]) == 6 and data["provenance"]["task"]["params"]["omega"] == 0.5
    ref = sweep(grid_designs(BASE, {"S": [0, 0.5, 1], "mu2": [0.02, 0.04]}), TASK,
                executor="serial", progress=False)
    assert data["values"] == list(ref.values)
    assert main(argv + ["--quiet"]) == 0
    assert main(argv) == 0
    assert "6 items (6 resumed, 0 computed" in capsys.readouterr().out


@pytest.mark.slow
def test_cli_montecarlo(tmp_path, capsys):
    js = tmp_path / "mc.json"
    assert main(["sweep", "--variant", "printed",
                 "--omega", "0.5", "--montecarlo", "3", "--tol", "S=0.05", "--tol",
                 "mu2=0.002", "--seed", "4", "--json", str(js), "--quiet", "--workers", "1"]) == 0
    data = json.loads(js.read_text())
    assert [d["S"] for d in data["designs"]] == [
        d.S for d in tolerance_designs(BASE, {"S": 0.05, "mu2": 0.002}, n=3, seed=4)]


def test_cli_scheduler(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        assert main(["sweep", "--variant", "printed", "--omega", "0.5", "--grid", "S=0,1", "--scheduler",
                     cluster.scheduler_address, "--json", "-", "--quiet"]) == 0
    vals = json.loads(capsys.readouterr().out)["values"]
    assert vals == list(sweep(grid_designs(BASE, {"S": [0, 1]}), TASK, executor="serial",
                              progress=False).values)


@pytest.mark.parametrize("args, field", [
    (["--omega", "0.5", "--grid", "Q=0:1:3"], "Q"),
    (["--omega", "0.5", "--grid", "S=0:1"], "--grid"),
    (["--omega", "0.5", "--grid", "S"], "--grid"),
    (["--grid", "S=0:1:3"], "omega"),
    (["--omega", "-1", "--grid", "S=0:1:3"], "omega"),
    (["--omega", "0.5"], "--grid"),
    (["--omega", "0.5", "--montecarlo", "5"], "--tol"),
    (["--omega", "0.5", "--montecarlo", "5", "--tol", "mu2=0.05"], "tolerance of mu2"),
    (["--omega", "0.5", "--montecarlo", "5", "--tol", "S=abc"], "--tol"),
    (["--omega", "0.5", "--tol", "S=0.1", "--grid", "S=0,1"], "--tol"),
    (["--omega", "0.5", "--grid", "S=0,1", "--task", "nope"], "task"),
    (["--omega", "0.5", "--grid", "S=0,1", "--param", "omga=2"], "omga"),
    (["--omega", "0.5", "--grid", "S=0,1", "--workers", "0"], "--workers"),
    (["--omega", "0.5", "--grid", "S=0,1", "--scheduler", "nowhere"], "--scheduler"),
    (["--omega", "0.5", "--grid", "xi=0.5,1.0"], "xi"),
    (["--task", "orbit", "--omega", "1.0", "--grid", "S=0,1", "--param", 'options={"max_iter": "abc"}'],
     "options.max_iter"),
    (["--task", "instability_width", "--grid", "S=0,1", "--param", 'options={"nera": 2}'], "options.nera"),
])
def test_cli_bad_input_exits_2_naming_the_field(args, field, capsys):
    assert main(["sweep", *args, "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"cranksynth: error: {field}=")


def test_cli_resume_with_other_task_exits_2(tmp_path, capsys):
    out = str(tmp_path / "s.jsonl")
    assert main(["sweep", "--variant", "printed",
                 "--omega", "0.5", "--grid", "S=0,1", "--out", out, "--serial", "--quiet"]) == 0
    assert main(["sweep", "--variant", "printed",
                 "--omega", "0.6", "--grid", "S=0,1", "--out", out, "--serial", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cranksynth: error: out=") and "omega=0.5 there, 0.6 now" in err


def test_cli_list_tasks(capsys):
    assert main(["sweep", "--list-tasks"]) == 0
    assert "steady_amplitude:" in capsys.readouterr().out


# ------------------------------------------------------------- size cap, progress


def test_sweep_size_is_capped_before_anything_is_allocated():
    t0 = time.perf_counter()
    with pytest.raises(cs.ParameterError) as e:
        grid_designs(BASE, {"S": np.zeros(1000), "mu2": np.zeros(200)})
    assert e.value.name == "axes" and "200,000 items" in str(e.value) and "max_items" in str(e.value)
    with pytest.raises(cs.ParameterError) as e:
        tolerance_designs(BASE, {"S": 0.01}, n=10**9, seed=1)
    assert e.value.name == "n" and "TB" in str(e.value) and "--montecarlo" in str(e.value)
    assert time.perf_counter() - t0 < 1.0
    with pytest.raises(cs.ParameterError) as e:
        sweep(grid_designs(BASE, {"S": [0, 1, 2]}), TASK, executor="serial", progress=False,
              options=SweepOptions(max_items=2))
    assert e.value.name == "designs"
    assert len(grid_designs(BASE, {"S": [0, 1, 2]}, max_items=3)) == 3


@pytest.mark.parametrize("grid", [["S=0:1:100000000"], ["S=0:1:400", "mu2=0.01:0.03:400"]])
def test_cli_refuses_a_huge_sweep_at_once_saying_what_it_would_cost(grid, capsys):
    t0 = time.perf_counter()
    argv = ["sweep", "--omega", "0.5"] + [x for g in grid for x in ("--grid", g)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert time.perf_counter() - t0 < 5.0
    assert err.count("\n") == 1 and err.startswith("cranksynth: error: --grid=")
    assert "at most 100,000 sweep items" in err and "memory" in err and "N in NAME=LO:HI:N" in err
    assert "--max-items" in err


def test_seed_and_options_are_checked():
    with pytest.raises(cs.ParameterError) as e:
        tolerance_designs(BASE, {"S": 0.01}, n=3, seed=-1)
    assert e.value.name == "seed"
    for kw, name in (({"workers": 2.5}, "workers"), ({"workers": True}, "workers"),
                     ({"max_pending": "4"}, "max_pending"), ({"max_items": 0}, "max_items"),
                     ({"mp_context": ["spawn"]}, "mp_context")):
        with pytest.raises(cs.ParameterError) as e:
            SweepOptions(**kw)
        assert e.value.name == name


def test_progress_is_shown_from_the_first_item_without_a_terminal(capsys):
    sweep(grid_designs(BASE, {"S": [0.0, 0.5, 1.0]}), fails_above, executor="serial", progress=True)
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == "sweep tests.test_sweep.fails_above: 3 items" or lines[0].endswith(": 3 items")
    assert any("1/3 items" in x for x in lines) and any("3/3 items (1 failed)" in x for x in lines)
    sweep(grid_designs(BASE, {"S": [0.0, 0.5]}), fails_above, progress=True, workers=1)
    err = capsys.readouterr().err
    assert "starting workers" in err.splitlines()[1] and "1/2 items" in err


def test_a_user_file_is_never_taken_for_a_log_or_truncated(tmp_path):
    for content in (b"my notes, no newline", b"notes\nmore notes\n", b"\x00\x01binary"):
        f = tmp_path / "notes.txt"
        f.write_bytes(content)
        with pytest.raises(cs.ParameterError) as e:
            sweep([BASE], fails_above, out=f, executor="serial", progress=False)
        assert e.value.name == "out"
        assert f.read_bytes() == content
    with pytest.raises(cs.ParameterError, match="not a directory"):
        sweep([BASE], fails_above, out=tmp_path, executor="serial", progress=False)


# --------------------------------------------- workers die with the parent; Ctrl-C


SLOW = cs.Design(S=0.5, xi=0.01, mu2=0.005, variant="printed")   # steady_amplitude at Omega 0.5: about 0.4 s
SLOW_ARGV = ["sweep", "--variant", "printed", "--omega", "0.5", "--mu2", "0.005", "--grid", "S=0:1.5:40",
             "--workers", "2", "--quiet"]


def _session(sid: int) -> list[int]:
    """Live (not zombie) processes of a session, from /proc."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if int(fields[3]) == sid and fields[0] != "Z":
            pids.append(int(d.name))
    return pids


def _start_cli_sweep(out: Path):
    env = {**os.environ, "PYTHONPATH": str(Path(TESTS).parent)}
    return subprocess.Popen([sys.executable, "-m", "cranksynth.cli", *SLOW_ARGV, "--out", str(out)],
                            start_new_session=True, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)


def _wait_for_items(proc, out: Path, n: int) -> None:
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and proc.poll() is None:
        if out.exists() and out.read_bytes().count(b'"index"') >= n:
            return
        time.sleep(0.05)
    raise AssertionError(f"the sweep did not get to {n} items: rc={proc.poll()} {proc.stderr.read()!r}")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_kill_9_of_a_cli_sweep_leaves_no_worker_or_resource_tracker(tmp_path):
    out = tmp_path / "s.jsonl"
    proc = _start_cli_sweep(out)
    try:
        _wait_for_items(proc, out, 1)
        assert len(_session(proc.pid)) >= 3        # the sweep, 2 workers (and the resource tracker)
        os.kill(proc.pid, signal.SIGKILL)          # the parent only, as the OOM killer would
        proc.wait(timeout=30)
        deadline = time.monotonic() + 15
        while _session(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _session(proc.pid) == [], "processes outlived the killed sweep"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.stderr.close()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_exits_130_with_one_line_and_a_resumable_log(tmp_path):
    from cranksynth.analysis.sweep import SweepLog

    out = tmp_path / "s.jsonl"
    proc = _start_cli_sweep(out)
    try:
        _wait_for_items(proc, out, 2)
        t0 = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)          # what a terminal's Ctrl-C does
        rc = proc.wait(timeout=30)
        err = proc.stderr.read().decode()
        assert time.monotonic() - t0 < 10
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.stderr.close()
    assert rc == 130, err
    assert err.count("\n") == 1 and err.startswith("cranksynth: interrupted; ") and str(out) in err
    assert "run the same command again to resume" in err and "Traceback" not in err
    assert _session(proc.pid) == []
    kept = read_sweep(out)
    assert 2 <= len(kept.values) < 40 and f"keeps the {len(kept.values)} finished of 40" in err
    # the log is accepted for resuming by the same sweep (and would compute only the rest)
    designs = grid_designs(SLOW, {"S": np.linspace(0.0, 1.5, 40)})
    task = Task("steady_amplitude", {"omega": 0.5})
    log = SweepLog(out, task.identity, task.name, [d.as_dict() for d in designs], 1)
    try:
        assert sorted(log.done) == kept.provenance["indices"]
    finally:
        log.close()


# ------------------------------------------------- workers kept between sweeps


def _dead(pids, timeout: float = 15.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if all(_state(p) == "Z" for p in pids):
            return True
        time.sleep(0.05)
    return False


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "Z"


ORBIT = ("orbit", {"omega": 1.5})       # half a millisecond a design


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_are_kept_for_the_next_sweep_and_give_the_same_numbers():
    from cranksynth.analysis.sweep import close_workers
    from cranksynth.analysis.sweep.backends import kept_workers

    designs = grid_designs(BASE, {"S": np.linspace(0.0, 1.0, 24)})
    ref = sweep(designs, ORBIT, executor="serial", progress=False)
    close_workers()
    first = sweep(designs, ORBIT, workers=2, progress=False)
    pids = kept_workers()
    assert not first.provenance["workers_kept"] and len(pids) == 2
    second = sweep(designs, ORBIT, workers=2, progress=False)
    assert second.provenance["workers_kept"] and kept_workers() == pids
    assert first.values == second.values == ref.values
    # another worker count, or keep_workers=False, stops them first
    fresh = sweep(designs, ORBIT, progress=False, options=SweepOptions(workers=2, keep_workers=False))
    assert not fresh.provenance["workers_kept"] and fresh.values == ref.values
    assert kept_workers() == [] and _dead(pids)


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_kept_workers_are_not_reused_dead_or_after_an_error_or_a_new_task():
    from cranksynth.analysis.sweep import close_workers, register_task
    from cranksynth.analysis.sweep.backends import kept_workers
    from cranksynth.analysis.sweep.tasks import TASKS

    designs = grid_designs(BASE, {"S": np.linspace(0.0, 1.0, 8)})
    ref = sweep(designs, ORBIT, executor="serial", progress=False)
    sweep(designs, ORBIT, workers=2, progress=False)
    pids = kept_workers()
    os.kill(pids[0], signal.SIGKILL)             # a kept worker dies (the OOM killer)
    assert _dead(pids[:1])
    res = sweep(designs, ORBIT, workers=2, progress=False)
    assert not res.provenance["workers_kept"] and res.values == ref.values
    assert set(kept_workers()).isdisjoint(pids)
    # a task registered since the fork would be missing in the kept workers
    pids = kept_workers()
    register_task("test_scaled_kept", scaled, defaults={"k": 2.0})
    try:
        res = sweep(designs, "test_scaled_kept", workers=2, progress=False)
        assert not res.provenance["workers_kept"] and _dead(pids)
        assert list(res.array("kS")) == [2.0 * d.S for d in designs]
    finally:
        TASKS.pop("test_scaled_kept")
    # a sweep stopped by a task's bug keeps no worker
    with pytest.raises(ValueError, match="a bug in the task"):
        sweep(designs, buggy, workers=2, progress=False)
    assert kept_workers() == []
    close_workers()


KEEP_SCRIPT = """
import sys, time
import cranksynth as cs
from cranksynth.analysis.sweep import sweep
from cranksynth.analysis.sweep.backends import kept_workers
sweep([cs.Design(S=s, xi=0.01, mu2=0.02) for s in (0.1, 0.2, 0.3)], ("steady_amplitude", {"omega": 0.5}),
      workers=2, progress=False)
print(*kept_workers(), flush=True)
time.sleep(120)
"""


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_kill_9_of_a_process_holding_kept_workers_leaves_none():
    env = {**os.environ, "PYTHONPATH": str(Path(TESTS).parent)}
    proc = subprocess.Popen([sys.executable, "-c", KEEP_SCRIPT], start_new_session=True, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pids = [int(p) for p in proc.stdout.readline().split()]
        assert len(pids) == 2, proc.stderr.read()
        assert all(p in _session(proc.pid) for p in pids)      # idle, waiting for the next sweep
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        assert _dead(pids), "kept workers outlived the killed process"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.stdout.close()
        proc.stderr.close()


# ------------------------------------------------ chunks, any model, bit-identical


def test_default_chunk_depends_on_the_number_of_designs_only():
    from cranksynth.analysis.sweep import default_chunk
    from cranksynth.analysis.sweep.engine import plan_chunks

    assert [default_chunk(n) for n in (1, 63, 64, 2000, 8191, 10**4, 10**5)] == [1, 1, 1, 31, 127, 128, 128]
    # a chained task recomputes a partly recorded chunk from its start, recording the rest
    assert plan_chunks(10, 4, {0, 1, 4, 5, 6, 7}, chained=True) == [([0, 1, 2, 3], [2, 3]),
                                                                   ([8, 9], [8, 9])]
    assert plan_chunks(10, 4, {0, 1, 4, 5, 6, 7}, chained=False) == [([2, 3], [2, 3]), ([8, 9], [8, 9])]


def test_orbit_task_values_fast_amplitude_refined_on_request():
    from cranksynth.analysis.sweep import orbit_task
    from cranksynth.analysis.sweep.designs import system_record

    orb = cs.periodic_orbit(BASE, 1.5)
    fast = orbit_task(BASE, omega=1.5)
    assert fast["amplitude"] == orb.amplitude_fast
    assert orbit_task(BASE, omega=1.5, refine=True)["amplitude"] == orb.amplitude
    assert abs(orb.amplitude_fast / orb.amplitude - 1) < 1e-7          # the polynomial max is close
    for k in (1, 2, 3):       # the same quadrature, summed in another order
        assert fast[f"harmonic{k}"] == pytest.approx(orb.harmonic(k), rel=1e-12, abs=1e-14 * orb.amplitude)
    assert system_record(BASE) == BASE.as_dict()
    with pytest.raises(cs.ParameterError) as e:
        Task("orbit", {"omega": 1.5, "refine": "yes"})
    assert e.value.name == "refine"


def test_grid_lines_are_followed_with_warm_starts_and_every_executor_agrees(tmp_path):
    distributed = pytest.importorskip("distributed")
    ds = grid_designs(BASE, {"mu2": [0.02, 0.03], "S": np.linspace(0.0, 1.0, 9)})
    task = ("orbit", {"omega": 1.5})
    opts = SweepOptions(chunk=4, workers=2)
    serial = sweep(ds, task, executor="serial", progress=False, options=opts, out=tmp_path / "s.jsonl")
    local = sweep(ds, task, progress=False, options=opts, out=tmp_path / "l.jsonl")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        dask = sweep(ds, task, executor=cluster.scheduler_address, progress=False, options=opts)
    assert serial.values == local.values == dask.values                 # to the last bit
    # the workers write the log's lines: the same records as the serial sweep's, but for
    # the timings and the worker's name
    def items(name):
        recs = [json.loads(line) for line in (tmp_path / name).read_text().splitlines()[1:]]
        return sorted(({k: v for k, v in r.items() if k not in ("elapsed_s", "cpu_s", "worker")}
                       for r in recs), key=lambda r: r["index"])
    assert items("l.jsonl") == items("s.jsonl") and len(items("s.jsonl")) == len(ds)
    assert [r["design"] for r in items("l.jsonl")] == [d.as_dict() for d in ds]
    assert serial.provenance["chunk"] == 4 and local.provenance["chunk"] == 4
    # warm starts change nothing beyond Newton's tolerance: the same orbits as cold solves
    cold = [cs.periodic_orbit(d, 1.5).amplitude_fast for d in ds]
    np.testing.assert_allclose(serial.array("amplitude"), cold, rtol=1e-9)
    header = json.loads((tmp_path / "s.jsonl").read_text().split("\n")[0])
    assert header["chunk"] == 4
    with pytest.raises(cs.ParameterError) as e:          # a resumed log keeps its chunks
        sweep(ds, task, executor="serial", progress=False, out=tmp_path / "s.jsonl",
              options=SweepOptions(chunk=3))
    assert e.value.name == "chunk"


def test_a_chained_chunk_cut_short_is_recomputed_from_its_start_and_recorded_once(tmp_path):
    ds = grid_designs(BASE, {"S": np.linspace(0.0, 1.0, 8)})
    task = ("orbit", {"omega": 1.5})
    out = tmp_path / "s.jsonl"
    full = sweep(ds, task, executor="serial", progress=False, out=out, options=SweepOptions(chunk=4))
    lines = out.read_text().split("\n")
    kept = [x for x in lines[1:-1] if json.loads(x)["index"] not in (2, 3)]   # the 1st chunk's end lost
    out.write_text("\n".join([lines[0], *kept]) + "\n")
    res = sweep(ds, task, executor="serial", progress=False, out=out)
    assert res.values == full.values                                  # bit-identical to the full run
    assert res.provenance["resumed"] == 6 and res.provenance["computed"] == 2
    idx = [json.loads(x)["index"] for x in out.read_text().split("\n")[1:-1]]
    assert sorted(idx) == list(range(8))                              # nothing recorded twice


def test_a_user_model_sweeps_on_workers_and_dask(tmp_path):
    from oscillator import OSCILLATOR, oscillator_amplitude

    distributed = pytest.importorskip("distributed")
    base = OSCILLATOR.at()
    ds = grid_designs(base, {"zeta": [0.03, 0.05, 0.08], "F": [0.1, 0.2]})
    task = ("orbit", {"omega": 0.9})
    serial = sweep(ds, task, executor="serial", progress=False, out=tmp_path / "o.jsonl")
    local = sweep(ds, task, progress=False, workers=2)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        dask = sweep(ds, task, executor=cluster.scheduler_address, progress=False)
    assert serial.values == local.values == dask.values
    exact = [oscillator_amplitude(d.zeta, d.F, 0.9) for d in ds]
    np.testing.assert_allclose(serial.array("amplitude"), exact, rtol=1e-8)
    np.testing.assert_array_equal(serial.array("zeta"), [d.zeta for d in ds])
    back = read_sweep(tmp_path / "o.jsonl", model=OSCILLATOR)
    assert back.designs == serial.designs and back.values == serial.values
    assert read_sweep(tmp_path / "o.jsonl").designs[0] == {"model": "oscillator", "zeta": 0.03, "F": 0.1}
    with pytest.raises(cs.ParameterError) as e:
        tolerance_designs(base, {"zeta": 0.06}, n=3, seed=0)          # reaches zeta < 0, outside its bounds
    assert e.value.name == "tolerance of zeta"


def _closure_model():
    k = 1.3      # a closure: stdlib pickle cannot send this rhs, cloudpickle sends it by value

    def rhs(t, x, p):
        return [x[1], -2 * p["zeta"] * x[1] - k * x[0] + p["F"] * ca.cos(p["omega"] * t)]

    return cs.models.ForcedODE("closure", n=2, rhs=rhs, parameters={"zeta": 0.05, "F": 0.1, "omega": 1.0})


def test_a_model_whose_rhs_is_a_closure_travels_by_value_to_spawned_workers():
    pytest.importorskip("cloudpickle")
    model = _closure_model()
    ds = grid_designs(model.at(), {"zeta": [0.04, 0.06]})
    a = sweep(ds, ("orbit", {"omega": 1.0}), executor="serial", progress=False)
    b = sweep(ds, ("orbit", {"omega": 1.0}), progress=False,
              options=SweepOptions(workers=1, mp_context="spawn"))
    assert a.values == b.values
    assert b.provenance["start_method"] == "spawn"
    expect = [0.1 / math.hypot(1.3 - 1.0, 2 * z) for z in (0.04, 0.06)]
    np.testing.assert_allclose(a.array("amplitude"), expect, rtol=1e-8)


@pytest.mark.slow
def test_an_unreachable_scheduler_is_refused_within_seconds(capsys):
    import socket

    with socket.socket() as s:       # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    pytest.importorskip("distributed")
    t0 = time.perf_counter()
    with pytest.raises(cs.ParameterError) as e:
        sweep([BASE], TASK, executor=f"tcp://127.0.0.1:{port}", progress=False)
    assert e.value.name == "scheduler" and time.perf_counter() - t0 < 15
    t0 = time.perf_counter()
    assert main(["sweep", "--variant", "printed", "--omega", "0.5", "--grid", "S=0,1", "--scheduler", f"tcp://127.0.0.1:{port}",
                 "--quiet"]) == 2
    assert time.perf_counter() - t0 < 15
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("cranksynth: error: --scheduler=")


def test_workers_send_log_lines_only_for_a_sweep_that_keeps_a_log(tmp_path):
    """Without ``out`` a worker returns its chunk's records alone (encoding them as
    log lines would be work and pipe traffic nobody reads); with a log, the lines it
    encodes are the records with their designs, and the log holds them."""
    from cranksynth.analysis.sweep.engine import Transport, run_packed
    from cranksynth.analysis.sweep.tasks import resolve_task

    task = resolve_task(ORBIT)
    designs = grid_designs(BASE, {"S": [0.2, 0.4, 0.6]})
    tr = Transport()
    bare, none = run_packed(tr.pack(task, [0, 1, 2], designs, (), [0, 1, 2], encode=False))
    recs, lines = run_packed(tr.pack(task, [0, 1, 2], designs, (), [0, 1, 2], encode=True))
    assert none is None
    assert [r["values"] for r in bare] == [r["values"] for r in recs]
    logged = [json.loads(line) for line in lines.decode().splitlines()]
    assert [r["index"] for r in logged] == [0, 1, 2]
    assert [r["design"]["S"] for r in logged] == [0.2, 0.4, 0.6]
    assert [r["values"] for r in logged] == [r["values"] for r in recs]
    # end to end: two workers, with and without a log, the same numbers
    out = tmp_path / "s.jsonl"
    a = sweep(designs, ORBIT, workers=2, progress=False, out=out)
    b = sweep(designs, ORBIT, workers=2, progress=False)
    assert a.values == b.values == read_sweep(out).values
