"""The kernel compiler (cranksynth/core/_compile.py): the compiled library and CasADi's virtual
machine evaluate the same graph; two processes compiling one kernel into one cache both
succeed and leave one library; a compile that times out is killed with its whole process
group; a compile that fails warns once and the orbit is still right (against shooting).
"""

import json
import os
import shutil
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import reference as ref

import cranksynth as cs
from cranksynth.core import _compile
from cranksynth.core.collocation.kernels import _condensed_graph
from cranksynth.rod.reduced_model import rod

ROOT = Path(__file__).resolve().parents[1]


def _script(path: Path, text: str) -> str:
    path.write_text("#!/bin/sh\n" + textwrap.dedent(text))
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return str(path)


def _small_function(name: str = "cj_small") -> ca.Function:
    x, y = ca.SX.sym("x", 3), ca.SX.sym("y")
    return ca.Function(name, [x, y], [ca.vertcat(ca.sin(x) * y, ca.sum1(ca.exp(-x * x)) / (1 + y * y))])


def _subprocess_env(cache: Path, **extra: str) -> dict:
    env = dict(os.environ, CRANKSYNTH_CACHE=str(cache), PYTHONPATH=str(ROOT))
    env.pop("CRANKSYNTH_JIT", None)
    env.update(extra)
    return env


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    """An empty kernel cache and a process that has not warned yet."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("CRANKSYNTH_CACHE", str(cache))
    monkeypatch.delenv("CRANKSYNTH_JIT", raising=False)
    monkeypatch.delenv("CRANKSYNTH_COMPILE_TIMEOUT", raising=False)
    monkeypatch.setattr(_compile, "_warned", False)
    return cache


def test_compiled_condensed_kernel_equals_the_virtual_machine(fresh):
    # the single-mode rod's condensed interval function (residual, stage
    # elimination, transfer matrices) at random arguments: the C code is the
    # same graph, so the two agree to rounding
    graph = _condensed_graph(rod("printed", 1), 4)
    _compile.start(graph)
    native = _compile.compiled(graph)
    assert native.class_name() != graph.class_name()          # really the loaded library
    assert list(fresh.glob("*.so")) == [_compile.library_path(graph)]
    rng = np.random.default_rng(7)
    for _ in range(5):
        args = [rng.uniform(-0.1, 0.1, 2), rng.uniform(-0.1, 0.1, 8), rng.uniform(0, 1), 1 / 24,
                np.array([0.5, 0.05, 0.02, 0.01, 0.01, rng.uniform(0.3, 3.0)]), 1.0]
        for a, b in zip(native(*args), graph(*args), strict=True):
            a, b = np.asarray(a), np.asarray(b)
            assert np.max(np.abs(a - b)) <= 1e-14 * max(1.0, np.max(np.abs(b)))


def test_keyed_kernel_is_loaded_without_its_graph_and_a_code_change_rebuilds_it(fresh, monkeypatch):
    # the first call builds the graph and compiles it; a later one (a later process: the
    # index is on disk) loads that library without calling build; the loaded kernel is the
    # graph (against the virtual machine); a different package source (the digest) or key
    # does not read the entry, and a torn entry falls back to building
    builds = []

    def build():
        builds.append(1)
        return _small_function("cj_keyed")

    first = _compile.compiled_keyed("test kernel", build)
    assert len(builds) == 1 and first.class_name() != "SXFunction"
    again = _compile.compiled_keyed("test kernel", build)
    assert len(builds) == 1 and again.class_name() != "SXFunction"
    graph = _small_function("cj_keyed")
    for x, y in ((np.array([0.3, -1.2, 2.0]), 0.7), (np.array([1e-3, 4.0, -0.5]), -2.5)):
        a, b = np.asarray(again(x, y)), np.asarray(graph(x, y))
        assert np.max(np.abs(a - b)) <= 1e-14 * max(1.0, np.max(np.abs(b)))
    _compile.compiled_keyed("another kernel", build)
    assert len(builds) == 2
    index = _compile._index_path("test kernel")
    index.write_text("cj_keyed\n")                        # torn: no library named
    _compile.compiled_keyed("test kernel", build)
    assert len(builds) == 3 and index.read_text().split("\n")[1].endswith(".so")
    monkeypatch.setattr(_compile, "source_digest", lambda: "other source")
    _compile.compiled_keyed("test kernel", build)
    assert len(builds) == 4


def test_keyed_start_builds_no_graph_for_an_indexed_kernel_and_keeps_the_level(fresh, monkeypatch):
    # a background start of a kernel the index already has builds nothing (a warm process
    # builds no graph); one it does not have is built and started once, at the level asked
    # for, and compiled_keyed then compiles that graph (not a second one) at that level too
    builds, levels = [], []

    def build():
        builds.append(1)
        return _small_function("cj_start")

    real_start, real_compiled = _compile.start, _compile.compiled
    monkeypatch.setattr(_compile, "start", lambda f, level=None: (levels.append(level), real_start(f, level)))
    _compile.start_keyed("start kernel", build, "-O0")
    assert builds == [1] and levels == ["-O0"]
    monkeypatch.setattr(_compile, "compiled",
                        lambda f, level=None: (levels.append(level), real_compiled(f, level))[1])
    _compile.start_keyed("start kernel", build, "-O0")
    assert builds == [1] and levels == ["-O0"]                # started already: nothing more
    _compile.compiled_keyed("start kernel", build, "-O0")
    assert builds == [1] and levels == ["-O0", "-O0"]         # the started graph, not a new one
    assert _compile._index_path("start kernel") not in _compile._started
    _compile.start_keyed("start kernel", build, "-O0")
    _compile.compiled_keyed("start kernel", build, "-O0")
    assert builds == [1] and levels == ["-O0", "-O0"]         # indexed: neither builds


def test_a_started_keyed_build_that_fails_is_not_silent(fresh, tmp_path, monkeypatch):
    # the graph start_keyed built is handed to compiled_keyed: when its background compile
    # fails, compiled_keyed warns (once) and returns that graph itself (the virtual machine),
    # builds no second graph and writes no index entry (a later process compiles again)
    monkeypatch.setenv("CC", _script(tmp_path / "cc", "exit 1\n"))
    builds = []

    def build():
        builds.append(_small_function("cj_failing"))
        return builds[-1]

    _compile.start_keyed("failing kernel", build)
    with pytest.warns(RuntimeWarning, match="compiling cj_failing failed"):
        out = _compile.compiled_keyed("failing kernel", build)
    assert len(builds) == 1 and out is builds[0]
    assert not _compile._index_path("failing kernel").exists()


def test_study_starts_the_kernels_of_its_sections(monkeypatch):
    # the default study's model (the exact rod, N = 3) with every section: start_kernels
    # queues, before the first section, each kernel the sections compile that the mode count
    # does not start itself (its stage blocks): the Schur elimination, the chord corrector's
    # right-hand side (the axial force's rates too: one library), the axial force's terms, the
    # second derivatives (the tongue), the printed form's (the dissertation section) and the
    # modal check's N + 1 right-hand side; a warm process (the index has them) builds none
    from types import SimpleNamespace

    from cranksynth.study import runner

    started = []
    monkeypatch.setattr(_compile, "_job", lambda f, level=None: started.append((f.name(), level)))
    monkeypatch.setattr(_compile, "_indexed", lambda index: None)
    monkeypatch.setattr(_compile, "_started", {})
    design = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact", modes=3)
    runner.start_kernels(SimpleNamespace(design=design), [s[0] for s in runner.SECTIONS])
    names = {name for name, _ in started}
    assert names == {"schur_gauss_3_4", "value_rod_exact_3", "exact_rod_axial_terms_3", "seconds_rod_exact_3",
                     "stage_rod_printed", "condensed_rod_printed_4", "interval_rod_printed_4", "rhs",
                     "value_rod_exact_4"}
    assert ("seconds_rod_exact_3", "-O0") in started
    assert [name for name, _ in started].count("value_rod_exact_3") == 1     # started once
    monkeypatch.setattr(_compile, "_indexed", lambda index: ("name", "lib.so"))
    monkeypatch.setattr(_compile, "_started", {})
    started.clear()
    runner.start_kernels(SimpleNamespace(design=design), ["tongue", "modal"])
    # the kernels without a key are looked up by their graphs, which their users build anyway
    assert {name for name, _ in started} == {"schur_gauss_3_4", "exact_rod_axial_terms_3"}


def test_staged_rod_axial_rates_come_from_its_right_hand_side_kernel(monkeypatch):
    # the stress module takes a staged exact rod's rates from the model's own right-hand-side
    # kernel (the Newton-chord corrector's): the same graph as the generic rhs_function, so
    # equal results (both in the virtual machine here, on a model object of this test's own)
    from cranksynth.core.simulate import rhs_function
    from cranksynth.rod import stress
    from cranksynth.rod.reduced_model import StagedExactRodModel

    monkeypatch.setenv("CRANKSYNTH_JIT", "0")
    model = StagedExactRodModel("exact", 2, 1e-3)
    fn = stress._rhs(model)
    assert fn.name() == f"value_{_compile.c_name(model.name)}"
    rng = np.random.default_rng(3)
    t, x = rng.uniform(0, 5, (1, 7)), rng.normal(0, 0.05, (4, 7))
    p = np.array([[0.5, 0.03, 0.02, 0.01, 0.01, 1.7]]).T
    assert np.array_equal(np.asarray(fn(t, x, p)), np.asarray(rhs_function(model)(t, x, p)))


def test_exact_rod_kernels_are_keyed_by_their_arguments():
    # the key names the mode count, the pin offset and the slider force: models differing in
    # any of them never share an entry; equal arguments give equal keys (a pickle, no id or hash)
    from cranksynth.rod.reduced_model import StagedExactRodModel, exact_rod
    from cranksynth.rod.slider import SliderForce

    force = SliderForce(crank_angle_deg=[0, 90, 180, 270, 360], force=[1e-3, 2e-3, 1e-3, 0.0, 1e-3])
    keys = {exact_rod(n, e, f).kernel_key() for n in (2, 3) for e in (0.0, 0.01) for f in (None, force)}
    assert len(keys) == 8
    copy = SliderForce(crank_angle_deg=[0, 90, 180, 270, 360], force=[1e-3, 2e-3, 1e-3, 0.0, 1e-3])
    other = StagedExactRodModel("exact", 3, 0.0, copy)         # another object, the same rod
    assert other is not exact_rod(3, 0.0, force)
    assert other.kernel_key() == exact_rod(3, 0.0, force).kernel_key()


@pytest.mark.slow
def test_two_processes_compiling_one_kernel_both_succeed_with_one_library(tmp_path):
    cache = tmp_path / "cache"
    marks = tmp_path / "marks"
    marks.mkdir()
    # the compiler of each process waits until both are compiling (up to 60 s): the
    # two builds of the kernel overlap
    cc = _script(tmp_path / "cc", f"""\
        touch {marks}/$$
        i=0
        while [ "$(ls {marks} | wc -l)" -lt 2 ] && [ $i -lt 600 ]; do sleep 0.1; i=$((i+1)); done
        exec {shutil.which("cc") or shutil.which("gcc")} "$@"
        """)
    prog = textwrap.dedent("""\
        import json, warnings
        import casadi as ca
        from cranksynth import _compile
        x, y = ca.SX.sym("x", 3), ca.SX.sym("y")
        f = ca.Function("cj_race", [x, y], [ca.vertcat(ca.sin(x) * y, ca.sum1(ca.exp(-x * x)) / (1 + y * y))])
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            g = _compile.compiled(f)
        print(json.dumps({"external": g.class_name() != f.class_name(),
                          "value": [float(v) for v in g([0.1, -0.2, 0.3], 0.7).full().ravel()]}))
        """)
    env = _subprocess_env(cache, CC=cc)
    procs = [subprocess.Popen([sys.executable, "-c", prog], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=240) for p in procs]
    for p, (_out, err) in zip(procs, outs, strict=True):
        assert p.returncode == 0, err
    assert len(list(marks.iterdir())) == 2                      # both compilers ran
    results = [json.loads(out) for out, _ in outs]
    f = _small_function("cj_race")
    expect = f([0.1, -0.2, 0.3], 0.7).full().ravel()
    for r in results:
        assert r["external"]
        assert np.max(np.abs(np.array(r["value"]) - expect)) <= 1e-15
    assert [q.name for q in cache.iterdir()] == [f"{_compile.library_path(f).name}"]   # no build directories


def _alive(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    return "State:\tZ" not in status        # a zombie has been killed (only not reaped yet)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_compile_timeout_kills_the_compiler_process_group(fresh, tmp_path, monkeypatch):
    # a "compiler" that starts a child (as cc starts cc1) and hangs
    cc = _script(tmp_path / "cc", f"""\
        sleep 120 &
        echo $! > {tmp_path}/child.pid
        echo $$ > {tmp_path}/driver.pid
        wait
        """)
    monkeypatch.setenv("CC", cc)
    monkeypatch.setenv("CRANKSYNTH_COMPILE_TIMEOUT", "1.5")
    f = _small_function("cj_timeout")
    t0 = time.perf_counter()
    with pytest.warns(RuntimeWarning, match="compiling cj_timeout failed.*timed out"):
        g = _compile.compiled(f)
    assert time.perf_counter() - t0 < 30
    assert g is f                                              # the virtual machine
    pids = [int((tmp_path / n).read_text()) for n in ("driver.pid", "child.pid")]
    deadline = time.time() + 10
    while any(_alive(p) for p in pids) and time.time() < deadline:
        time.sleep(0.05)
    assert not any(_alive(p) for p in pids)
    assert not fresh.exists() or list(fresh.iterdir()) == []   # no library, no build directory


def test_bad_compile_timeout_is_a_parameter_error(fresh, monkeypatch):
    monkeypatch.setenv("CRANKSYNTH_COMPILE_TIMEOUT", "-3")
    with pytest.raises(cs.ParameterError, match="CRANKSYNTH_COMPILE_TIMEOUT"):
        _compile.compiled(_small_function("cj_bad_timeout"))


@pytest.mark.slow
def test_failed_compile_warns_once_and_the_orbit_is_right(tmp_path):
    # a fresh process (its kernels not built yet) whose compiler always fails: every
    # kernel of the orbit falls back to the virtual machine, with one warning
    cc = _script(tmp_path / "cc", "echo 'cc: broken' >&2\nexit 1\n")
    prog = textwrap.dedent("""\
        import json, warnings
        import cranksynth as cs
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            orb = cs.periodic_orbit(cs.case(5), 1.5)
            orb2 = cs.periodic_orbit(cs.case(5), 2.6)
        print(json.dumps({"warnings": [str(w.message) for w in caught if w.category is RuntimeWarning],
                          "x0": [float(v) for v in orb.x0],
                          "multipliers": [[m.real, m.imag] for m in orb.multipliers],
                          "amplitude": orb.amplitude, "amplitude2": orb2.amplitude}))
        """)
    cache = tmp_path / "cache"
    p = subprocess.run([sys.executable, "-c", prog], env=_subprocess_env(cache, CC=cc),
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert len(r["warnings"]) == 1 and "failed" in r["warnings"][0]
    assert not cache.exists() or list(cache.iterdir()) == []
    so = ref.shooting_orbit(cs.case(5), 1.5)
    mult = np.array([complex(a, b) for a, b in r["multipliers"]])
    assert np.sort_complex(mult) == pytest.approx(np.sort_complex(so.multipliers), abs=1e-8)
    assert np.array(r["x0"]) == pytest.approx(so.x0, abs=1e-9)
    assert r["amplitude"] == pytest.approx(so.amplitude, abs=1e-9)
    assert r["amplitude2"] == pytest.approx(ref.shooting_orbit(cs.case(5), 2.6).amplitude, abs=1e-9)


def test_started_build_is_the_one_compiled_waits_for(fresh, tmp_path, monkeypatch):
    # a compiler that logs each call: start() then compiled() of one graph compile it once,
    # and a kernel already in the cache is not compiled again
    log = tmp_path / "calls"
    cc = _script(tmp_path / "cc", f"""\
        echo x >> {log}
        exec {shutil.which("cc") or shutil.which("gcc")} "$@"
        """)
    monkeypatch.setenv("CC", cc)
    f = _small_function("cj_started")
    _compile.start(f)
    _compile.start(f)
    g = _compile.compiled(f)
    assert log.read_text().count("x") == 1
    assert g.class_name() != f.class_name()
    _compile.start(_small_function("cj_started"))                # a new object, the same graph: cached
    assert log.read_text().count("x") == 1
    assert np.max(np.abs(g([0.4, 0.5, -0.6], 1.3).full() - f([0.4, 0.5, -0.6], 1.3).full())) <= 1e-15
    _compile.library_path(f).unlink()                             # removed from the cache by hand
    g2 = _compile.compiled(f)
    assert log.read_text().count("x") == 2 and _compile.library_path(f).exists()
    assert np.max(np.abs(g2([0.4, 0.5, -0.6], 1.3).full() - f([0.4, 0.5, -0.6], 1.3).full())) <= 1e-15


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_exit_kills_background_compilers_and_removes_their_build_directories(tmp_path):
    # a process that starts a build with a hanging "compiler" and exits at once
    cc = _script(tmp_path / "cc", f"""\
        echo $$ > {tmp_path}/driver.pid
        sleep 120 &
        echo $! > {tmp_path}/child.pid
        wait
        """)
    prog = textwrap.dedent(f"""\
        import os, time
        import casadi as ca
        from cranksynth import _compile
        x = ca.SX.sym("x")
        _compile.start(ca.Function("cj_exit", [x], [ca.sin(x)]))
        while not os.path.exists({str(tmp_path / "child.pid")!r}):
            time.sleep(0.05)
        """)
    cache = tmp_path / "cache"
    p = subprocess.run([sys.executable, "-c", prog], env=_subprocess_env(cache, CC=cc),
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    pids = [int((tmp_path / n).read_text()) for n in ("driver.pid", "child.pid")]
    deadline = time.time() + 10
    while any(_alive(q) for q in pids) and time.time() < deadline:
        time.sleep(0.05)
    assert not any(_alive(q) for q in pids)
    assert list(cache.iterdir()) == []


def test_bad_compile_level_is_a_parameter_error(fresh):
    with pytest.raises(cs.ParameterError) as exc:
        _compile.compiled(_small_function("cj_level"), "-O3")
    assert exc.value.name == "level" and "-O0" in str(exc.value)
