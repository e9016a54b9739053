"""What cranksynth promises about files and errors (docs/files-and-errors.md).

Each test here is named beside its promise on that page.  Output files onto
devices, FIFOs and links; input files that are not regular or too large;
output directories that are mount points; a scheduler that never answers;
Ctrl-C; warnings of worker processes; the one-line errors of TOML files.
"""

from __future__ import annotations

import contextlib
import json
import os
import select
import signal
import socket
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from cli_run import bounded, run
from rods import DEFAULT_ROD_TOML

import cranksynth as cs
from cranksynth import files
from cranksynth.study import load_rod_file, load_study_file

ROOT = Path(__file__).resolve().parents[1]
ORBIT = ["orbit", "--case", "5", "--omega", "0.5", "--quiet"]


def _env(**extra: str) -> dict:
    """The environment of a subprocess that runs this tree's cranksynth."""
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
            **extra}


def assert_one_line(rc, err, code, *words):
    assert rc == code, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, err


# ---------------------------------------------------------------------------
# output files: devices, FIFOs, links are written in place, never replaced
# ---------------------------------------------------------------------------

class FifoReader(threading.Thread):
    """Reads a FIFO until its writer closes it (or ``seconds`` pass); opened at once,
    without blocking, so that a writer's open does not wait for a reader."""

    def __init__(self, path: Path, seconds: float = 60.0) -> None:
        super().__init__(daemon=True)
        self.fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        self.deadline = time.monotonic() + seconds
        self.data = b""

    def run(self) -> None:
        seen = False
        try:
            while time.monotonic() < self.deadline:
                r, _, _ = select.select([self.fd], [], [], 0.2)
                if not r:
                    continue
                b = os.read(self.fd, 1 << 16)
                if b:
                    self.data += b
                    seen = True
                elif seen:          # the writer closed it
                    return
                else:               # no writer yet: EOF until one opens it
                    time.sleep(0.05)
        finally:
            os.close(self.fd)


def _through_fifo(tmp_path: Path, name: str, flag: str, capsys) -> bytes:
    """What a reader of the FIFO ``name`` gets from ``cranksynth orbit ... flag FIFO``; the
    FIFO must still be one afterwards."""
    fifo = tmp_path / name
    os.mkfifo(fifo)
    reader = FifoReader(fifo)
    reader.start()
    rc, _, err = run([*ORBIT, flag, fifo], capsys)
    reader.join(70)
    assert rc == 0, err
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode), "the FIFO was replaced"
    return reader.data


def test_json_into_fifo_streams(tmp_path, capsys):
    ref = tmp_path / "ref.json"
    rc, _, err = run([*ORBIT, "--json", ref], capsys)
    assert rc == 0, err
    # the same document as the regular file's (the orbit recomputed: equal to 1e-12)
    a, b = json.loads(_through_fifo(tmp_path, "fifo", "--json", capsys)), json.loads(ref.read_text())
    assert a.keys() == b.keys()
    np.testing.assert_allclose(a["multipliers"], b["multipliers"], rtol=1e-10, atol=1e-12)


def test_plot_into_fifo_streams(tmp_path, capsys):
    data = _through_fifo(tmp_path, "fig.png", "--plot", capsys)
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def _null_device(tmp_path: Path) -> Path:
    """A character device of this test's own (the null device's numbers, 1:3): the
    system's /dev/null is never risked."""
    dev = tmp_path / "null"
    try:
        os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except (PermissionError, OSError) as exc:
        pytest.skip(f"cannot create a device node here: {exc}")
    return dev


def test_csv_and_json_onto_a_character_device(tmp_path, capsys):
    dev = _null_device(tmp_path)
    rc, _, err = run([*ORBIT, "--json", dev], capsys)
    assert rc == 0, err
    rc, _, err = run(["response", "--case", "5", "--omega", "0.4", "0.45", "--quiet", "--csv", dev], capsys)
    assert rc == 0, err
    st = os.lstat(dev)
    assert stat.S_ISCHR(st.st_mode) and st.st_rdev == os.makedev(1, 3), "the device was replaced"
    assert [p.name for p in tmp_path.iterdir()] == ["null"], "a temporary file was left"


def test_symlink_to_device_stays_a_link(tmp_path, capsys):
    dev = _null_device(tmp_path)
    link = tmp_path / "out.json"
    link.symlink_to(dev)
    rc, _, err = run([*ORBIT, "--json", link], capsys)
    assert rc == 0, err
    assert link.is_symlink() and os.readlink(link) == str(dev)
    assert stat.S_ISCHR(os.lstat(dev).st_mode)


def test_failed_write_leaves_the_old_file(tmp_path):
    f = tmp_path / "out.json"
    f.write_text("old\n")

    def half(tmp):
        Path(tmp).write_text("{\"a\": ")
        raise RuntimeError("the writer failed")

    with pytest.raises(RuntimeError):
        files.atomic_write(f, half)
    assert f.read_text() == "old\n" and [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_symlink_to_regular_file_replaces_its_target(tmp_path):
    target = tmp_path / "real.json"
    target.write_text("old\n")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    files.write_json(link, {"a": 1.5})
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert json.loads(target.read_text()) == {"a": 1.5}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "real.json"]


def test_dev_stdout_goes_to_stdout(tmp_path):
    """``--json`` onto a link to this process's stdout (what /dev/stdout is), through a pipe:
    the JSON arrives on stdout, parsed whole, and the link stays.  The test's own link, not
    /dev/stdout: a regression would replace only it."""
    link = tmp_path / "stdout"
    link.symlink_to("/proc/self/fd/1")
    p = subprocess.run([sys.executable, "-c", "import sys; from cranksynth.cli import main; sys.exit(main())",
                        *ORBIT, "--json", link], capture_output=True, text=True, env=_env(),
                       timeout=120, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["command"] == "orbit"
    assert link.is_symlink() and os.readlink(link) == "/proc/self/fd/1"


def test_write_into_a_directory_refused(tmp_path):
    d = tmp_path / "d"
    d.mkdir()
    with pytest.raises(cs.ParameterError, match="not a directory"):
        files.write_json(d, {"a": 1})
    link = tmp_path / "l"
    link.symlink_to(d)
    with pytest.raises(cs.ParameterError, match="not a directory"):
        files.write_text(link, "x")
    assert list(d.iterdir()) == []


def test_sweep_log_must_be_a_regular_file(tmp_path, capsys):
    fifo = tmp_path / "log.jsonl"
    os.mkfifo(fifo)
    with bounded(60):
        rc, _, err = run(["sweep", "--case", "5", "--omega", "0.5", "--grid", "S=0.4,0.5", "--serial",
                          "--quiet", "--out", fifo], capsys)
    assert_one_line(rc, err, 2, "regular sweep-log file")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


# ---------------------------------------------------------------------------
# input files: regular files of at most 1 MB, checked before reading
# ---------------------------------------------------------------------------

LOADERS = (load_study_file, load_rod_file, cs.DesignProblem.from_toml)


@pytest.mark.parametrize("loader", LOADERS, ids=lambda f: f.__qualname__)
def test_input_fifo_refused_without_blocking(tmp_path, loader):
    fifo = tmp_path / "in.toml"
    os.mkfifo(fifo)          # no writer: an open() for reading would wait for ever
    with bounded(10), pytest.raises(cs.ParameterError, match="FIFO"):
        loader(str(fifo))


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
def test_input_device_refused(device, capsys):
    with bounded(10):
        rc, _, err = run(["report", device, "--out", "/nonexistent-dir/r"], capsys)
    assert_one_line(rc, err, 2, "character device", device)
    with bounded(10):
        rc, _, err = run(["orbit", "--physical", device, "--omega", "0.5"], capsys)
    assert_one_line(rc, err, 2, "--physical", "character device")


def test_input_sparse_50GB_refused_before_reading(tmp_path, capsys):
    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:
        fh.truncate(50 * 10**9)       # sparse: no disk used, 50 GB of zeros to read
    t0 = time.perf_counter()
    with bounded(10):
        rc, _, err = run(["report", big, "--out", tmp_path / "r"], capsys)
    assert_one_line(rc, err, 2, "at most 1,000,000 bytes", "50,000,000,000 bytes")
    assert time.perf_counter() - t0 < 5.0


def test_input_at_the_cap_is_read(tmp_path):
    """The cap is the file's size: a valid rod file padded with a comment to exactly 1 MB loads."""
    from cranksynth._util.toml import MAX_FILE_BYTES

    f = tmp_path / "rod.toml"
    body = DEFAULT_ROD_TOML.encode()
    f.write_bytes(body + b"#" + b"x" * (MAX_FILE_BYTES - len(body) - 2) + b"\n")
    assert f.stat().st_size == MAX_FILE_BYTES
    d, _ = load_rod_file(str(f))
    ref = tmp_path / "ref.toml"
    ref.write_bytes(body)
    assert d == load_rod_file(str(ref))[0]
    f.write_bytes(f.read_bytes() + b"\n")
    with pytest.raises(cs.ParameterError, match="at most 1,000,000 bytes"):
        load_rod_file(str(f))


def test_toml_with_byte_order_mark(tmp_path):
    plain, bom = tmp_path / "a.toml", tmp_path / "b.toml"
    plain.write_text(DEFAULT_ROD_TOML, encoding="utf-8")
    bom.write_text(DEFAULT_ROD_TOML, encoding="utf-8-sig")
    assert bom.read_bytes()[:3] == b"\xef\xbb\xbf"
    assert load_rod_file(str(bom)) == load_rod_file(str(plain))


@pytest.mark.parametrize("loader, text, key", [
    (load_rod_file, DEFAULT_ROD_TOML.replace("L = 0.5", "L = -0.5"), "L"),
    (load_study_file, "[operating]\nrmp = 3000.0\n", "operating.rmp"),
    (cs.DesignProblem.from_toml, '[base]\nS = 0.5\nxi = 0.01\nmu2 = 0.02\n[variables]\nS = [1.0, 0.0]\n'
     '[objective]\ntype = "superharmonic_amplitude"\norder = 2\nomega = 0.5\n', "S"),
], ids=["rod", "study", "problem"])
def test_content_errors_name_the_file(tmp_path, loader, text, key):
    f = tmp_path / "in.toml"
    f.write_text(text)
    with pytest.raises(cs.ParameterError) as e:
        loader(str(f))
    assert e.value.name == key
    assert str(f) in str(e.value)


def test_content_error_names_the_file_on_the_command_line(tmp_path, capsys):
    f = tmp_path / "rod.toml"
    f.write_text(DEFAULT_ROD_TOML.replace("L = 0.5", "L = -0.5"))
    rc, _, err = run(["orbit", "--physical", f, "--omega", "0.5"], capsys)
    assert_one_line(rc, err, 2, str(f))


def test_huge_value_not_echoed_whole(tmp_path, capsys):
    f = tmp_path / "rod.toml"
    f.write_text(DEFAULT_ROD_TOML.replace("L = 0.5", 'L = "' + "9" * 900_000 + '"'))
    rc, _, err = run(["orbit", "--physical", f, "--omega", "0.5"], capsys)
    assert_one_line(rc, err, 2, "--physical" if "--physical" in err else "L", "900,002 characters")
    assert len(err) < 1000


def test_huge_key_not_echoed_whole(tmp_path, capsys):
    f = tmp_path / "study.toml"
    f.write_text("[operating]\n" + "r" * 500_000 + " = 1\n")
    rc, _, err = run(["report", f, "--out", tmp_path / "r"], capsys)
    assert_one_line(rc, err, 2, "operating.rrr", "500,010 characters", str(f))
    assert len(err) < 1000


# ---------------------------------------------------------------------------
# a scheduler address where something listens but never answers
# ---------------------------------------------------------------------------

@pytest.fixture
def silent_port():
    """A loopback port that accepts connections and never says a word."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(8)
    yield s.getsockname()[1]
    s.close()


@pytest.mark.slow
def test_silent_scheduler_api(silent_port):
    pytest.importorskip("distributed")
    from cranksynth.analysis.sweep import SweepOptions, Task

    assert SweepOptions().connect_timeout == 10.0
    designs = [cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed")]
    t0 = time.perf_counter()
    with bounded(30), pytest.raises(cs.ParameterError) as e:
        cs.sweep(designs, Task("steady_amplitude", {"omega": 0.5}), executor=f"tcp://127.0.0.1:{silent_port}",
                 progress=False, options=SweepOptions(connect_timeout=1.0))
    assert e.value.name == "scheduler" and "did not answer" in str(e.value)
    assert time.perf_counter() - t0 < 10.0


@pytest.mark.parametrize("cmd", [["sweep", "--grid", "S=0.4,0.5"],
                                 pytest.param(["tolerance", "--tol", "S=0.01", "--n", "4"],
                                              marks=pytest.mark.slow)])
def test_silent_scheduler_cli(silent_port, cmd, capsys):
    pytest.importorskip("distributed")
    with bounded(60):
        rc, _, err = run([*cmd, "--omega", "0.5", "--quiet", "--scheduler", f"tcp://127.0.0.1:{silent_port}",
                          "--connect-timeout", "1"], capsys)
    assert_one_line(rc, err, 2, "--scheduler", "did not answer", "within 1 s")


@pytest.mark.parametrize("bad", ["0", "-1", "nan", "1e9"])
def test_connect_timeout_range(bad, capsys):
    rc, _, err = run(["sweep", "--variant", "printed",
                      "--grid", "S=0.4,0.5", "--omega", "0.5", "--scheduler", "tcp://127.0.0.1:9",
                      "--connect-timeout", bad], capsys)
    assert_one_line(rc, err, 2, "--connect-timeout", "(0, 3600]")
    with pytest.raises(cs.ParameterError, match="connect_timeout"):
        sweep = __import__("cranksynth.analysis.sweep", fromlist=["SweepOptions"])
        sweep.SweepOptions(connect_timeout=float(bad))


# ---------------------------------------------------------------------------
# output directories at a mount point
# ---------------------------------------------------------------------------

def _in_mount_namespace(tmp_path: Path, code: str, options: str = "") -> subprocess.CompletedProcess:
    """Run ``code`` (Python) with a fresh tmpfs mounted at tmp_path/mnt, in a private mount
    namespace (nothing is visible outside it); skipped where mounting is not allowed."""
    import shutil

    mnt = tmp_path / "mnt"
    mnt.mkdir()
    unshare = shutil.which("unshare")
    if unshare is None:
        pytest.skip("no unshare(1)")
    probe = subprocess.run([unshare, "-m", "sh", "-c", f"mount -t tmpfs -o size=1m none {mnt}"],
                           capture_output=True, timeout=30)
    if probe.returncode != 0:
        pytest.skip(f"cannot mount here: {probe.stderr.decode().strip()}")
    env = _env(MNT=str(mnt))
    opts = f"size=1m{',' + options if options else ''}"
    script = f"mount -t tmpfs -o {opts} none {mnt} && exec {sys.executable} -c \"$0\""
    return subprocess.run([unshare, "-m", "sh", "-c", script, code], capture_output=True, text=True,
                          env=env, timeout=120, cwd=tmp_path)


FILL = """
import json, os, sys
from cranksynth._util import outdir
mnt = os.environ["MNT"]
os.mkdir(os.path.join(mnt, "lost+found"))           # as an ext4 root has it
ino = os.stat(mnt).st_ino
outdir.write_directory(mnt, {"index.html": b"<p>1</p>", "data.json": b"{}"}, kind="report")
first = sorted(os.listdir(mnt))
outdir.write_directory(mnt, {"index.html": b"<p>2</p>"}, kind="report")
second = sorted(os.listdir(mnt))
open(os.path.join(mnt, "user.txt"), "w").write("mine")
try:
    outdir.check_output_dir(mnt, force=True)
    refused = ""
except outdir.ParameterError as exc:
    refused = str(exc)
print(json.dumps({"first": first, "second": second, "same_inode": os.stat(mnt).st_ino == ino,
                  "html": open(os.path.join(mnt, "index.html")).read(), "refused": refused,
                  "user": open(os.path.join(mnt, "user.txt")).read()}))
"""


def test_empty_mount_point_is_filled_in_place(tmp_path):
    p = _in_mount_namespace(tmp_path, FILL)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["first"] == [".cranksynth-output.json", "data.json", "index.html", "lost+found"]
    # the second output replaces the first in place: data.json (the first's) is gone
    assert r["second"] == [".cranksynth-output.json", "index.html", "lost+found"]
    assert r["html"] == "<p>2</p>" and r["same_inode"]
    # a user's file there is refused even with --force, and kept
    assert "user.txt" in r["refused"] and r["user"] == "mine"


def test_read_only_mount_point_is_not_writable(tmp_path):
    code = ("import sys\nfrom cranksynth import cli\nimport os\n"
            "sys.exit(cli.main(['report', '--out', os.environ['MNT']]))")
    p = _in_mount_namespace(tmp_path, code, "ro")
    assert p.returncode == 2, p.stderr
    assert p.stderr.count("\n") == 1 and "not writable" in p.stderr and "Read-only" in p.stderr, p.stderr


# ---------------------------------------------------------------------------
# warnings raised in worker processes
# ---------------------------------------------------------------------------

def warning_task(design, omega: float = 0.5) -> dict:
    """A task that warns once per design (a mesh warning, as a coarse mesh gives) and
    returns the design's S: the sweep's warnings are known exactly."""
    import warnings

    warnings.warn(f"mesh too coarse at S={design.S:.3f}", cs.MeshWarning, stacklevel=1)
    return {"S": float(design.S)}


def _warned(executor, tmp_path, name):
    import warnings

    from cranksynth.analysis.sweep import SweepOptions, read_sweep

    designs = [cs.Design(S=s, xi=0.01, mu2=0.02, variant="printed") for s in np.linspace(0.1, 0.8, 8)]
    log = tmp_path / f"{name}.jsonl"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = cs.sweep(designs, warning_task, executor=executor, out=log, progress=False,
                       options=SweepOptions(workers=2, chunk=1, keep_workers=False))
    assert not res.failures
    shown = sorted(str(w.message) for w in caught if w.category is cs.MeshWarning)
    logged = sorted(w["message"] for line in log.read_text().splitlines()[1:]
                    for w in json.loads(line).get("warnings", ()))
    assert len(read_sweep(log).values) == 8
    return shown, logged


def test_worker_warnings_reach_the_sweep(tmp_path):
    expected = sorted(f"mesh too coarse at S={s:.3f}" for s in np.linspace(0.1, 0.8, 8))
    for executor in ("serial", "local"):
        shown, logged = _warned(executor, tmp_path, executor)
        assert shown == expected, executor
        assert logged == expected, executor


def test_worker_warnings_on_the_command_line(tmp_path, capsys):
    from cranksynth.analysis.sweep import register_task

    register_task("test_warning_task", warning_task, defaults={"omega": 0.5}, replace=True)
    lines = {}
    for flags in (["--serial"], ["--workers", "2"]):
        rc, _, err = run(["sweep", "--task", "test_warning_task", "--grid", "S=0.1:0.8:8", "--omega", "0.5",
                          "--chunk", "1", *flags], capsys)
        assert rc == 0, err
        lines[flags[0]] = sorted(ln for ln in err.splitlines() if "MeshWarning" in ln)
    assert len(lines["--serial"]) == 8 and lines["--workers"] == lines["--serial"]


# ---------------------------------------------------------------------------
# a user model's name: checked when the model is made, not deep in CasADi
# ---------------------------------------------------------------------------

def _duffing_rhs(t, x, p):
    import casadi as ca

    return [x[1], -0.1 * x[1] - x[0] - 0.1 * x[0] ** 3 + p["F"] * ca.cos(p["omega"] * t)]


@pytest.mark.parametrize("name", ["duffing (soft)", "a__b", "_x", "x_", "é", "x\n", "a" * 65, "", 3])
def test_forced_ode_name_refused(name):
    with pytest.raises(cs.ParameterError) as e:
        cs.models.ForcedODE(name, n=2, parameters={"F": 0.2, "omega": 1.0}, rhs=_duffing_rhs)
    assert e.value.name == "name" and "underscores" in str(e.value)


@pytest.mark.parametrize("name", ["duffing_soft", "D" * 64])
def test_forced_ode_name_accepted_solves(name):
    """Every accepted name compiles: the orbit equals that of the same equations under a plain name."""
    ref = cs.models.ForcedODE("duffing", n=2, parameters={"F": 0.2, "omega": 1.0}, rhs=_duffing_rhs)
    m = cs.models.ForcedODE(name, n=2, parameters={"F": 0.2, "omega": 1.0}, rhs=_duffing_rhs)
    a = cs.periodic_orbit(m.at(F=0.2), omega=0.8)
    b = cs.periodic_orbit(ref.at(F=0.2), omega=0.8)
    assert a.amplitude == pytest.approx(b.amplitude, rel=1e-12)


# ---------------------------------------------------------------------------
# Ctrl-C
# ---------------------------------------------------------------------------

def _mapped(pid: int, lib: str) -> bool:
    try:
        return lib in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def _interrupt_when(ready, seconds: float, argv: list) -> tuple[int, str]:
    """Start ``cranksynth argv``; send SIGINT once ``ready(pid)`` holds (or the process ended)
    plus ``seconds``; (exit status, stderr)."""
    p = subprocess.Popen([sys.executable, "-m", "cranksynth.cli", *argv], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, env=_env())
    try:
        deadline = time.monotonic() + 90
        while not ready(p.pid) and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.001)
        time.sleep(seconds)
        with contextlib.suppress(ProcessLookupError):
            p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    return p.returncode, err


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs /proc")
@pytest.mark.parametrize("lib, seconds", [("_multiarray_umath", 0.0), ("libcasadi", 0.0),
                                          pytest.param("_multiarray_umath", 0.05, marks=pytest.mark.slow),
                                          pytest.param("_multiarray_umath", 0.3, marks=pytest.mark.slow)])
def test_ctrl_c_while_importing(lib, seconds):
    # the guard is the package's first import: once numpy or casadi loads, it is on
    rc, err = _interrupt_when(lambda pid: _mapped(pid, lib), seconds, ORBIT[:-1])
    assert rc == 130 and err == "cranksynth: interrupted\n", (rc, err)


# ---------------------------------------------------------------------------
# the Dask scheduler killed during a sweep
# ---------------------------------------------------------------------------

@pytest.mark.slow
def test_scheduler_killed_mid_sweep(tmp_path):
    """A real scheduler and worker (subprocesses on loopback); the scheduler is killed while
    the sweep runs: exit 1, one line saying what the log keeps, and the log resumes."""
    pytest.importorskip("distributed")
    dask = Path(sys.executable).with_name("dask")
    if not dask.exists():
        pytest.skip("no dask command")
    env = _env()
    sf = tmp_path / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", sf], **quiet)]
    try:
        deadline = time.monotonic() + 60
        while not (sf.exists() and sf.stat().st_size) and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(0.3)
        addr = json.loads(sf.read_text())["address"]
        procs.append(subprocess.Popen([dask, "worker", "--scheduler-file", sf, "--nthreads", "1",
                                       "--nworkers", "1", "--no-dashboard"], **quiet))
        log = tmp_path / "sweep.jsonl"
        argv = [sys.executable, "-m", "cranksynth.cli", "sweep", "--omega", "0.5", "--grid", "S=0:1:3000",
                "--chunk", "1", "--quiet", "--scheduler", addr, "--out", log]
        sweep = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        # kill the scheduler once items are being logged
        deadline = time.monotonic() + 90
        while (not log.exists() or log.read_text().count("\n") < 5) and time.monotonic() < deadline:
            time.sleep(0.1)
        procs[0].kill()
        _, err = sweep.communicate(timeout=120)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait()
    assert sweep.returncode == 1, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("cranksynth: execution failed: the Dask scheduler") and "was lost" in err, err
    kept = int(err.split(" keeps the ")[1].split()[0])
    from cranksynth.analysis.sweep import read_sweep

    assert kept == len(read_sweep(log).values) >= 4


# ---------------------------------------------------------------------------
# out of memory
# ---------------------------------------------------------------------------

OOM = """
import resource, sys
import cranksynth
from cranksynth import cli
vm = int(open("/proc/self/status").read().split("VmSize:")[1].split()[0]) * 1024
resource.setrlimit(resource.RLIMIT_AS, (vm + 400 * 2**20, resource.RLIM_INFINITY))
sys.exit(cli.main(["sweep", "--case", "5", "--omega", "0.5", "--grid", "S=0:1:50000000",
                   "--max-items", "100000000", "--serial", "--quiet"]))
"""


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc")
def test_out_of_memory_is_one_line_not_a_bug(tmp_path):
    """A sweep of 5e7 designs (the cap raised) in a process allowed 400 MB more than it has."""
    env = _env()
    p = subprocess.run([sys.executable, "-c", OOM], capture_output=True, text=True, env=env, timeout=120,
                       cwd=tmp_path)
    assert p.returncode == 1, p.stderr
    assert p.stderr.count("\n") == 1 and p.stderr.startswith("cranksynth: out of memory:"), p.stderr


@pytest.mark.parametrize("after", [0.0, 0.02, pytest.param(0.005, marks=pytest.mark.slow),
                                   pytest.param(0.06, marks=pytest.mark.slow)])
def test_ctrl_c_as_the_command_ends(tmp_path, after):
    """SIGINT when the output file has appeared (the command is printing, returning, or the
    interpreter is shutting down): exit 0 with the output, or 130 with the one line; never
    a traceback, an 'exception ignored' or a silent death by the signal."""
    out = tmp_path / "o.json"
    rc, err = _interrupt_when(lambda pid: out.exists(), after, [*ORBIT[:-1], "--json", out])
    assert json.loads(out.read_text())["command"] == "orbit"
    assert (rc, err) in ((0, ""), (130, "cranksynth: interrupted\n")), (rc, err)


def test_ctrl_c_swallowed_by_a_library_writes_nothing(tmp_path, capsys, monkeypatch):
    """A library that catches the KeyboardInterrupt (as a solver callback turning it into its
    own error, handled as a failed step) does not make the command write its output and
    exit 0: it exits 130 and the --json file is not written."""
    from cranksynth.study import commands

    real = commands.orbit_result

    def swallowing(*a, **kw):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)           # the handler runs here and raises
        except KeyboardInterrupt:
            pass                      # swallowed
        return real(*a, **kw)

    monkeypatch.setattr(commands, "orbit_result", swallowing)
    out = tmp_path / "o.json"
    rc, _, err = run([*ORBIT, "--json", out], capsys)
    assert rc == 130 and err == "cranksynth: interrupted\n", (rc, err)
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_provenance_names_the_command_without_the_machines_path(monkeypatch):
    """A report's provenance is committed with the examples: its command is the one a user
    types (the program's name, then the arguments as given), not the path the installation put
    the console script at (it recorded '/.../bin/cranksynth report ...')."""
    from cranksynth._util.provenance import provenance

    monkeypatch.setattr("sys.argv", ["/opt/venv/bin/cranksynth", "report", "examples/engine_rod.toml",
                                     "--out", "examples/reports/engine_rod"])
    want = "cranksynth report examples/engine_rod.toml --out examples/reports/engine_rod"
    assert provenance()["command"] == want
    assert provenance(command="orbit")["command"] == "orbit"
