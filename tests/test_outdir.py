"""Output directories (cranksynth._util.outdir): nothing cranksynth did not write is lost.

These tests need no numerics: they write small directories through
``write_directory`` and check which existing directories are replaced, which
are refused (and that refusing changes nothing), that the parent chain and
writability are checked up front, that stale temporary directories of killed
runs are cleaned (only those), and that a kill -9 in the middle of a write
leaves the previous directory whole.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import cranksynth as cs
from cranksynth._util import outdir
from cranksynth._util.outdir import MARKER, check_output_dir, clean_stale, foreign_entries, write_directory

ROOT = Path(__file__).resolve().parents[1]


def snapshot(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())}


def dead_pid() -> int:
    """The pid of a process that has exited (and been reaped)."""
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def fake_stale(parent: Path, name: str, pid: int, files=("index.html",), marker=True,
               extra: str | None = None) -> Path:
    d = parent / f".{name}.tmp-abc123xy"
    d.mkdir()
    for f in files:
        (d / f).write_bytes(b"partial")
    if marker:
        (d / MARKER).write_text(json.dumps({"cranksynth_output": 1, "version": cs.__version__,
                                            "kind": "report", "host": os.uname().nodename, "pid": pid,
                                            "files": list(files)}))
    if extra:
        (d / extra).write_text("user")
    return d


# ---------------------------------------------------------------------------
# what may be replaced
# ---------------------------------------------------------------------------


def test_new_empty_and_previous_output_are_written(tmp_path):
    out = tmp_path / "a" / "b" / "rep"
    write_directory(out, {"index.html": b"one"}, kind="report")
    marker = json.loads((out / MARKER).read_text())
    assert marker["version"] == cs.__version__ and marker["files"] == ["index.html"]
    assert marker["kind"] == "report" and marker["cranksynth_output"] == outdir.MARKER_FORMAT
    # a previous output is replaced as a whole
    write_directory(out, {"index.html": b"two", "data.json": b"{}"})
    assert snapshot(out).keys() == {"index.html", "data.json", MARKER}
    assert (out / "index.html").read_bytes() == b"two"
    empty = tmp_path / "empty"
    empty.mkdir()
    write_directory(empty, {"x.txt": b"x"})
    assert (empty / "x.txt").read_bytes() == b"x"
    # nothing left beside them
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "empty"]


def test_directory_with_a_user_file_is_refused_and_untouched(tmp_path):
    v = tmp_path / "v"
    v.mkdir()
    (v / "notes.txt").write_text("x\n")
    before = snapshot(v)
    with pytest.raises(cs.ParameterError) as e:
        check_output_dir(v)
    assert e.value.name == "--out" and "notes.txt" in str(e.value) and "--force" in str(e.value)
    with pytest.raises(cs.ParameterError):
        write_directory(v, {"index.html": b"new"})
    assert snapshot(v) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v"]       # no temporary left


def test_user_file_added_to_a_previous_output_is_protected(tmp_path):
    out = tmp_path / "rep"
    write_directory(out, {"index.html": b"old"})
    (out / "my notes.txt").write_text("mine")
    with pytest.raises(cs.ParameterError, match="my notes.txt"):
        write_directory(out, {"index.html": b"new"})
    assert (out / "my notes.txt").read_text() == "mine" and (out / "index.html").read_bytes() == b"old"
    sub = tmp_path / "rep2"
    write_directory(sub, {"index.html": b"old"})
    (sub / "index.html").unlink()
    (sub / "index.html").mkdir()                 # a directory where a file was listed: not ours
    assert foreign_entries(sub) == ["index.html"]


def test_a_report_from_before_markers_is_recognised(tmp_path):
    old = tmp_path / "old"
    old.mkdir()
    (old / "index.html").write_text("<html>")
    (old / "data.json").write_text(json.dumps({"schema": "cranksynth.report/1"}))
    (old / "fig_response.png").write_bytes(b"\x89PNG")
    assert foreign_entries(old) == []
    write_directory(old, {"index.html": b"new"})
    assert (old / "index.html").read_bytes() == b"new"
    other = tmp_path / "other"
    other.mkdir()
    (other / "index.html").write_text("<html>")
    (other / "data.json").write_text(json.dumps({"schema": "someone else's"}))
    assert foreign_entries(other) == ["data.json", "index.html"]


def test_force_replaces_a_user_directory(tmp_path):
    v = tmp_path / "v"
    v.mkdir()
    (v / "notes.txt").write_text("x")
    (v / "sub").mkdir()
    write_directory(v, {"index.html": b"new"}, force=True)
    assert snapshot(v).keys() == {"index.html", MARKER}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v"]


@pytest.mark.parametrize("where", ["cwd", "parent_of_cwd", "home", "root"])
@pytest.mark.parametrize("force", [False, True])
def test_protected_directories_are_never_replaced(where, force, tmp_path, monkeypatch):
    work = tmp_path / "home" / "user" / "work"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    monkeypatch.setenv("HOME", str(tmp_path / "home" / "user"))
    (work / "mine.txt").write_text("x")
    target = {"cwd": ".", "parent_of_cwd": "..", "home": str(tmp_path / "home" / "user"), "root": "/"}[where]
    with pytest.raises(cs.ParameterError) as e:
        write_directory(target, {"index.html": b"x"}, force=force)
    assert e.value.name == "--out"
    assert (work / "mine.txt").read_text() == "x"
    assert sorted(p.name for p in work.iterdir()) == ["mine.txt"]


def test_empty_path_symlink_file_and_parent_chain(tmp_path):
    for bad in ("", "   "):
        with pytest.raises(cs.ParameterError, match="empty"):
            check_output_dir(bad)
    f = tmp_path / "file.txt"
    f.write_text("x")
    with pytest.raises(cs.ParameterError, match="a file of that name exists"):
        check_output_dir(f)
    with pytest.raises(cs.ParameterError, match="is a file, not a directory"):
        check_output_dir(f / "x")
    with pytest.raises(cs.ParameterError, match="is a file, not a directory"):
        check_output_dir(f / "x" / "y")
    target = tmp_path / "target"
    target.mkdir()
    (tmp_path / "link").symlink_to(target)
    with pytest.raises(cs.ParameterError, match="symbolic link"):
        check_output_dir(tmp_path / "link")
    assert f.read_text() == "x"


def test_unwritable_location_is_refused_up_front(tmp_path):
    # /proc refuses new entries even to root (os.access would say yes to root)
    with pytest.raises(cs.ParameterError, match="cannot create files"):
        check_output_dir("/proc/cranksynth-test-out")
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            with pytest.raises(cs.ParameterError, match="cannot create files"):
                check_output_dir(ro / "rep")
        finally:
            ro.chmod(0o700)


def test_check_output_file(tmp_path):
    assert outdir.check_output_file("-", "--json") is None
    with pytest.raises(cs.ParameterError):
        outdir.check_output_file("-", "--plot", stdout_ok=False)
    with pytest.raises(cs.ParameterError, match="directory of that name"):
        outdir.check_output_file(tmp_path, "--json")
    f = tmp_path / "f"
    f.write_text("x")
    with pytest.raises(cs.ParameterError, match="is a file, not a directory") as e:
        outdir.check_output_file(f / "out.json", "--json")
    assert e.value.name == "--json"
    assert outdir.check_output_file(tmp_path / "new" / "out.json", "--json") == tmp_path / "new" / "out.json"
    assert not (tmp_path / "new").exists()          # checking creates nothing


def test_a_file_appearing_during_the_write_is_kept(tmp_path, monkeypatch):
    out = tmp_path / "rep"
    write_directory(out, {"index.html": b"old"})
    real = outdir._write_file

    def write_and_meddle(path, content):
        real(path, content)
        (out / "appeared.txt").write_text("user")

    monkeypatch.setattr(outdir, "_write_file", write_and_meddle)
    with pytest.raises(cs.ParameterError, match="appeared.txt"):
        write_directory(out, {"index.html": b"new"})
    assert (out / "appeared.txt").read_text() == "user" and (out / "index.html").read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


# ---------------------------------------------------------------------------
# stale temporary directories
# ---------------------------------------------------------------------------


def test_stale_temporaries_of_dead_writers_are_removed_and_nothing_else(tmp_path):
    out = tmp_path / "rep"
    gone = dead_pid()
    stale = fake_stale(tmp_path, "rep", gone)
    live = tmp_path / ".rep.tmp-live0001"
    live.mkdir()
    (live / MARKER).write_text(json.dumps({"cranksynth_output": 1, "host": os.uname().nodename,
                                           "pid": os.getppid(), "files": []}))
    nomarker = tmp_path / ".rep.tmp-nomarker"
    nomarker.mkdir()
    (nomarker / "index.html").write_text("?")
    userfile = fake_stale(tmp_path, "rep2", gone, extra="mine.txt")
    (userfile).rename(tmp_path / ".rep.tmp-withuser")
    othername = fake_stale(tmp_path, "report", gone)            # another directory's temporary
    lookalike = tmp_path / ".rep.tmp-file"
    lookalike.write_text("a file, not a directory")
    removed = clean_stale(out)
    assert removed == [stale]
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted([live.name, nomarker.name, ".rep.tmp-withuser", othername.name, lookalike.name])
    # a write cleans before it writes
    again = fake_stale(tmp_path, "rep", gone)
    write_directory(out, {"index.html": b"x"})
    assert not again.exists()


def test_kill_9_during_a_write_leaves_the_previous_directory_whole(tmp_path):
    """A writer killed with SIGKILL in the middle of writing its files: DIR is still the
    whole previous output, and the next write removes the killed writer's temporary."""
    out = tmp_path / "rep"
    write_directory(out, {"index.html": b"old page", "data.json": b"{\"old\": 1}"})
    before = snapshot(out)
    code = textwrap.dedent(f"""
        import os, sys, time
        sys.path.insert(0, {str(ROOT)!r})
        from cranksynth._util import outdir
        real = os.fsync
        def slow(fd):
            real(fd)
            time.sleep(0.2)
        os.fsync = slow
        files = {{f"fig_{{i}}.png": b"x" * 100000 for i in range(200)}}
        outdir.write_directory({str(out)!r}, files)
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        tmp = None
        while time.monotonic() < deadline and proc.poll() is None:
            tmps = [p for p in tmp_path.iterdir() if p.name.startswith(".rep.tmp-")]
            if tmps and len(list(tmps[0].iterdir())) >= 3:
                tmp = tmps[0]
                break
            time.sleep(0.02)
        assert proc.poll() is None and tmp is not None, proc.stderr.read()
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
        proc.stderr.close()
    assert snapshot(out) == before                        # the old directory, whole
    assert tmp.exists() and (tmp / MARKER).exists()       # the killed writer's partial temporary
    write_directory(out, {"index.html": b"new page"})
    assert not tmp.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]
    assert (out / "index.html").read_bytes() == b"new page"
