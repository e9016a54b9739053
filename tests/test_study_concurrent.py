"""run_study on two processes (``jobs=2``) against the same study on one (``jobs=1``).

The fast tests replace the sections by small functions that write data, notes, objects,
warnings and failures the way the real ones do (and say which process ran them), so that
what the second process adds is checked entry by entry: ``data`` (the order of its keys
too), the notes, the failures and the objects must be those of the sections run one after
the other.  The slow test runs the quick study's real sections both ways.
"""

from __future__ import annotations

import json
import math
import os
import warnings

import pytest

from cranksynth.errors import ConvergenceError, ParameterError
from cranksynth.study import plain, run_study, runner

#: The sections of the fake study, in the real study's order.
NAMES = ("design", "response", "pd_branches", "operating", "instability", "tongue", "superharmonic",
         "optimization", "verdict")


def _fake(name: str, fails: bool = False):
    def section(run) -> None:
        # the inputs it finds (the concurrent sections are forked once they have run)
        run.data[name] = {"name": name, "before": [k for k in ("design", "response") if k in run.data
                                                   and k != name]}
        run.note(f"note of {name}")
        run.objects[name] = os.getpid()
        warnings.warn(f"warning of {name}", RuntimeWarning, stacklevel=1)
        if name == "tongue":
            run.data["title"] = "retitled by the tongue"        # an entry it replaces
            run.data[name]["interval"] = run.objects.get("instability")
        if name == "verdict":
            run.data["verdict"]["keys"] = list(run.data)
        if fails:
            raise ConvergenceError(f"{name} did not converge at Omega=1.25")
    return section


def _study(monkeypatch, jobs: int, failing: tuple[str, ...] = ()):
    sections = [(n, n, 1.0, _fake(n, n in failing), n == "response") for n in NAMES]
    monkeypatch.setattr(runner, "SECTIONS", sections)
    # the sections are fakes: no kernels to start, the design's mode count as the study gives it
    monkeypatch.setattr(runner, "start_kernels", lambda run, names: None)
    res = run_study({"modes": 3}, quick=True, progress=False, jobs=jobs)
    data = dict(res.data)
    prov = data.pop("provenance")
    return res, data, prov


def test_two_processes_give_the_one_process_study_entry_by_entry(monkeypatch):
    one, d1, p1 = _study(monkeypatch, 1, failing=("optimization", "superharmonic"))
    two, d2, p2 = _study(monkeypatch, 2, failing=("optimization", "superharmonic"))
    assert json.dumps(plain(d2)) == json.dumps(plain(d1))          # the keys' order too
    assert list(d1) == list(d2)
    assert two.failures == one.failures and len(one.failures) == 2
    assert two.incomplete == one.incomplete == [one.incomplete[0]]
    assert "optimization" in one.incomplete[0]
    assert list(p2["timings"]) == list(p1["timings"]) == [*NAMES, "total"]
    # each section saw what it sees one after the other, and the verdict every other one
    assert d1["pd_branches"]["before"] == ["design", "response"]
    assert d1["tongue"]["interval"] == one.objects["instability"]       # the interval's process
    assert d1["verdict"]["keys"][-2:] == ["optimization", "verdict"]
    assert [n for n in d1["notes"] if n.startswith("note of")] == [f"note of {n}" for n in NAMES]
    assert d1["title"] == "retitled by the tongue"
    assert d1["tongue"]["warnings"] == [{"category": "RuntimeWarning", "message": "warning of tongue"}]
    # the concurrent sections ran in another process, the others here
    assert sorted(n for n in NAMES if two.objects[n] != os.getpid()) == sorted(runner.CONCURRENT)
    assert all(one.objects[n] == os.getpid() for n in NAMES)


def test_a_kernel_still_compiling_keeps_the_sections_in_this_process(monkeypatch):
    from cranksynth.core import _compile

    monkeypatch.setattr(_compile, "idle", lambda: False)
    two, d2, _ = _study(monkeypatch, 2)
    _, d1, _ = _study(monkeypatch, 1)
    assert all(two.objects[n] == os.getpid() for n in NAMES)
    assert json.dumps(plain(d2)) == json.dumps(plain(d1))


def test_an_error_of_the_second_process_is_raised_here(monkeypatch):
    def broken(run) -> None:
        raise ParameterError("tongue.bounds", [2, 1], "LO < HI")

    sections = [(n, n, 1.0, broken if n == "tongue" else _fake(n), n == "response") for n in NAMES]
    monkeypatch.setattr(runner, "SECTIONS", sections)
    monkeypatch.setattr(runner, "start_kernels", lambda run, names: None)
    with pytest.raises(ParameterError, match="tongue.bounds"):
        run_study({"modes": 3}, quick=True, progress=False, jobs=2)


@pytest.mark.parametrize("jobs", [0, 3, 1.5, True, "2"])
def test_jobs_is_one_or_two(jobs):
    with pytest.raises(ParameterError, match="jobs"):
        runner.study_jobs(jobs)


def test_jobs_by_default_follow_the_cpus(monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
    assert runner.study_jobs(None) == 1
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    assert runner.study_jobs(None) == 2


def _figure_table(n: int) -> dict:
    """n small figures (a line each, its slope the figure's number) and who drew them."""
    from cranksynth.report._figures import plt

    def fig(i: int):
        def draw(data, objects):
            f, ax = plt.subplots(figsize=(2, 1.5))
            ax.plot([0, 1], [0, i])
            return f
        return draw

    return {f"f{i}": fig(i) for i in range(n)}


@pytest.mark.parametrize("jobs", [1, 2])
def test_the_figures_are_the_same_bytes_on_one_or_two_processes(monkeypatch, jobs):
    from cranksynth._util import forked
    from cranksynth.report import _draw_figures, _make_figures

    table = _figure_table(4)
    started = []
    real = forked.start
    monkeypatch.setattr(forked, "start", lambda *a: started.append(a) or real(*a))
    got = _make_figures({}, {}, table, jobs)
    # jobs=1 draws everything here; jobs=2 draws every other figure in the fork
    assert len(started) == (jobs == 2)
    assert list(got) == list(table)
    assert got == _draw_figures({}, {}, table)


def test_the_report_command_passes_its_jobs_to_the_study_and_the_figures(monkeypatch, tmp_path):
    from types import SimpleNamespace

    from cranksynth import cli, report, study

    seen = {}

    def fake_study(spec, **kw):
        seen["study"] = kw["jobs"]
        return SimpleNamespace(failures=[], incomplete=[], data={})

    def fake_write(res, out, force=False, jobs=None):
        seen["write"] = jobs
        return tmp_path / "index.html"

    monkeypatch.setattr(study, "run_study", fake_study)
    monkeypatch.setattr(report, "write_report", fake_write)
    assert cli.main(["report", "--jobs", "1", "--out", str(tmp_path / "r"), "--quiet"]) == 0
    assert seen == {"study": 1, "write": 1}


def test_write_report_refuses_a_bad_jobs_before_drawing(tmp_path):
    from cranksynth.report import write_report

    with pytest.raises(ParameterError, match="jobs"):
        write_report(None, tmp_path / "out", jobs=3)
    assert not (tmp_path / "out").exists()


def _close(a, b, path: str = "") -> list[str]:
    """Where two data trees differ beyond 1e-12 relative (wall times aside)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if list(a) != list(b):
            return [f"{path}: keys {list(a)} != {list(b)}"]
        return [m for k in a if k not in ("wall_time", "timings") for m in _close(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} != {len(b)} items"]
        return [m for i, (x, y) in enumerate(zip(a, b, strict=True)) for m in _close(x, y, f"{path}[{i}]")]
    if isinstance(a, float) and isinstance(b, float):
        return [] if math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-300) else [f"{path}: {a!r} != {b!r}"]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


@pytest.mark.slow
def test_the_quick_study_on_two_processes_is_the_one_process_study():
    """The real sections: every entry equal, numbers to 1e-12 (the certificate's achieved rho
    of the quick study differs in its last bit, docs/validation.md section 4)."""
    one = run_study(quick=True, progress=False, jobs=1)
    two = run_study(quick=True, progress=False, jobs=2)
    a, b = (plain({k: v for k, v in r.data.items() if k != "provenance"}) for r in (one, two))
    assert _close(a, b) == []
    assert two.failures == one.failures and two.incomplete == one.incomplete
    assert sorted(two.objects) == sorted(one.objects)
