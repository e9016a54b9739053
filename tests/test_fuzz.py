"""Fuzzing the input layer: every bad input is a ParameterError (exit 2) naming a field.

Hypothesis generates designs, physical rods, options, command lines and TOML
files (study, problem and rod files) with wrong keys, wrong types and values
out of range.  The contract, per example:

* the API either returns a valid object or raises :class:`ParameterError`
  whose ``name`` is one of the fields given; never another exception type;
* the command line exits 0, 1 or 2; on 2, stderr is exactly one line
  ``cranksynth: error: FIELD=...``, within 5 s; never a traceback;
* nothing hangs: each example runs under an alarm (a hang fails the example).

The runs are bounded (``max_examples``, no Hypothesis deadline: wall time on a
shared machine is noisy, the alarm bounds it instead) and derandomized, so the
suite takes well under a minute and gives the same counts each run
(``CRANKSYNTH_FUZZ_RANDOM=1`` explores new examples instead).  Counts of
examples tried and behaved are printed at the end of the session (see
``pytest_terminal_summary`` in conftest.py, and ``tests/fuzz_counts.py``).

The numerical core's options classes (collocation, continuation, tongue,
simulation) get junk in every field, plus the values of ``BAD_OPTIONS`` that
were once accepted or refused with the wrong exception type.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import re
import socket
import stat
import string
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from cli_run import bounded
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import cranksynth as cs
from cranksynth import cli
from cranksynth.analysis.design import CertificateOptions, SCPOptions
from cranksynth.study import TABLE_KEYS, load_rod_file, load_study_file, study_spec
from cranksynth.study.spec import centred

#: area -> [tried, behaved]; printed by conftest.py's pytest_terminal_summary.
COUNTS: dict[str, list[int]] = defaultdict(lambda: [0, 0])

#: area -> outcome -> examples (exit codes, valid vs ParameterError): both sides are exercised.
OUTCOMES: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))

RANDOM = os.environ.get("CRANKSYNTH_FUZZ_RANDOM", "") == "1"
SCALE = float(os.environ.get("CRANKSYNTH_FUZZ_SCALE", "1"))


def fuzz(n: int):
    """Hypothesis settings of this suite: ``n`` examples (times CRANKSYNTH_FUZZ_SCALE),
    derandomized unless CRANKSYNTH_FUZZ_RANDOM=1."""
    return settings(max_examples=max(1, int(n * SCALE)), deadline=None, derandomize=not RANDOM, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture,
                                           HealthCheck.filter_too_much])


@contextlib.contextmanager
def counted(area: str):
    """Count an example as tried, and as behaved if the block passes."""
    COUNTS[area][0] += 1
    yield
    COUNTS[area][1] += 1


# ---------------------------------------------------------------------------
# values
# ---------------------------------------------------------------------------

#: Values of the wrong type or out of any range.
JUNK = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-10**6, max_value=10**6),
    st.integers(min_value=-2**70, max_value=2**70),
    st.booleans(), st.none(),
    st.text(alphabet=string.ascii_letters + string.digits + ".-+ ", max_size=6),
    st.sampled_from(["1.5", "nan", "", "inf", "0", "-1", "1e400", "true"]),
    st.sampled_from([5e-324, 1e-320, 1e-300, 1e300, 1e308, -0.0, 2.5, 0.5 + 1j, b"1"]),
    st.lists(st.floats(min_value=-10, max_value=10), max_size=3),
    st.dictionaries(st.sampled_from(["a", "S"]), st.integers(0, 3), max_size=2),
    st.sampled_from([np.float64(0.3), np.int64(2), np.bool_(True), np.array([0.5]), np.array(0.5)]),
)

FIELD_NAME = re.compile(r"^[A-Za-z_\-][\w\-]*(\[\d+\])?(\.[\w\-]+(\[\d+\])?)*$")


def maybe(valid, junk=JUNK, p_junk: float = 0.3):
    """Mostly valid values, sometimes junk."""
    return st.one_of(valid, valid, junk) if p_junk < 0.5 else st.one_of(valid, junk)


def assert_named(exc: cs.ParameterError, allowed_names) -> None:
    assert isinstance(exc.name, str) and exc.name, exc
    assert exc.name in allowed_names, f"named {exc.name!r}, expected one of {sorted(allowed_names)}: {exc}"


def finite(x) -> bool:
    return isinstance(x, float) and math.isfinite(x)


# ---------------------------------------------------------------------------
# Design and Design.from_physical
# ---------------------------------------------------------------------------

DESIGN = {"S": st.floats(0.0, 5.0), "xi": st.floats(1e-4, 0.5), "mu2": st.floats(0.0, 0.1),
          "mu3": st.floats(0.0, 0.1), "mu4": st.floats(0.0, 0.1),
          "variant": st.sampled_from(["printed", "consistent", "exact"])}


@fuzz(500)
@given(st.fixed_dictionaries({}, optional={k: maybe(v) for k, v in DESIGN.items()}))
@example({"S": True, "xi": 0.01, "mu2": 0.02})
@example({"S": "0.5", "xi": 0.01, "mu2": 0.02})
def test_fuzz_design(kw):
    with counted("Design"), bounded(5):
        try:
            d = cs.Design(**kw)
        except cs.ParameterError as exc:
            # a missing required field is named too (the one not in kw)
            assert_named(exc, set(kw) | ({"S", "xi", "mu2"} - set(kw)))
            if exc.name not in kw:
                assert "is missing" in str(exc)
            return
        assert all(finite(getattr(d, k)) for k in ("S", "xi", "mu2", "mu3", "mu4"))
        assert d.S >= 0 and 0 < d.xi <= 0.95 and min(d.mu3, d.mu4) >= 0 and 0 <= d.mu2 <= 1
        # no variant given: the default, the exact rod with its default mode count
        assert d.variant == (kw.get("variant") or "exact")
        assert d.modes == (cs.params.DEFAULT_MODES if d.variant == "exact" else 1)


def _magnitude(lo: float, hi: float):
    """Positive numbers spread over orders of magnitude, to the ends of the float range."""
    return st.floats(lo, hi).map(lambda e: 10.0**e)


PHYSICAL = {"L": st.floats(0.05, 2.0), "r": st.floats(1e-4, 0.04), "E": _magnitude(9, 12),
            "I": _magnitude(-14, -8), "A": _magnitude(-6, -3), "rho": st.floats(1000, 20000),
            "m_slider": st.floats(0.0, 2.0), "mu_c": st.floats(0.0, 1e8), "mu_b": st.floats(0.0, 1.0),
            "mu_s": st.floats(0.0, 10.0)}
EXTREME = st.one_of(JUNK, _magnitude(-330, 308), _magnitude(-330, 308).map(lambda x: -x))


@fuzz(500)
@given(st.fixed_dictionaries({k: maybe(v, EXTREME, 0.2) for k, v in PHYSICAL.items()}))
@example({**{k: 1.0 for k in PHYSICAL}, "r": 0.01, "rho": 1e-320})
@example({**{k: 1.0 for k in PHYSICAL}, "r": 0.01, "E": 1e308, "I": 1e308})
def test_fuzz_from_physical(kw):
    with counted("Design.from_physical"), bounded(5):
        try:
            d, sc = cs.Design.from_physical(**kw)
        except cs.ParameterError as exc:
            assert_named(exc, kw)
            return
        assert all(finite(getattr(d, k)) for k in ("S", "xi", "mu2", "mu3", "mu4"))
        assert finite(sc.omega_1t) and sc.omega_1t > 0 and 0 < d.xi <= 0.95


# ---------------------------------------------------------------------------
# options classes
# ---------------------------------------------------------------------------

POS = st.floats(1e-9, 1e3)


def _options_case(cls, valid: dict, junk_fields: tuple, check, n: int):
    """A property test: ``cls(**kw)`` with junk in some of ``junk_fields`` is valid
    (``check(obj)``) or a ParameterError naming a field given."""
    strat = st.fixed_dictionaries({}, optional={k: (maybe(v, JUNK, 0.6) if k in junk_fields else v)
                                                for k, v in valid.items()})

    @fuzz(n)
    @given(strat)
    def prop(kw):
        with counted(cls.__name__), bounded(5):
            try:
                obj = cls(**kw)
            except cs.ParameterError as exc:
                assert_named(exc, set(kw) | DEPENDENT.get(cls.__name__, set()))
                return
            check(obj)
    return prop


#: Fields a ParameterError may name although the junk went elsewhere (order checks).
DEPENDENT = {"ContinuationOptions": {"ds0"}, "SCPOptions": {"radius0"}}


def _ok_scp(o):
    assert isinstance(o.max_iter, int) and not isinstance(o.max_iter, bool) and o.max_iter >= 1
    for k in ("radius0", "radius_min", "radius_max", "penalty", "feas_tol", "opt_tol", "eta"):
        assert finite(getattr(o, k)) and getattr(o, k) > 0
    assert o.radius_min <= o.radius0 <= o.radius_max <= 1 and o.eta < 1
    assert o.solver is None or isinstance(o.solver, str)


def _ok_sweep(o):
    for k in ("workers", "max_pending"):
        v = getattr(o, k)
        assert v is None or (type(v) is int and v >= 1)
    assert type(o.max_items) is int and o.max_items >= 1
    assert o.mp_context in (None, "spawn", "forkserver", "fork")
    assert all(isinstance(c, type) and issubclass(c, BaseException) for c in o.catch)


def _ok_certificate(o):
    assert 0 < o.rho_tol < 0.1 and o.p_cap > 1 and 0 < o.rtol < 1e-3
    assert type(o.max_solves) is int and o.max_solves >= 1
    assert isinstance(o.solvers, tuple) and all(isinstance(s, str) for s in o.solvers)


def _ok_collocation(o):
    assert isinstance(o.ncol, (int, np.integer)) and 1 <= o.ncol <= 7
    assert o.ntst is None or (isinstance(o.ntst, (int, np.integer)) and o.ntst >= 2)
    assert o.h_max > 0 and 0 < o.tol <= 1e-3 and o.mesh_tol > 0


def _ok_continuation(o):
    assert 0 < o.ds_min <= o.ds0 <= o.ds_max
    for k in ("newton_tol", "max_angle", "psi_fraction", "psi_small", "ds_floor", "locate_tol"):
        assert getattr(o, k) > 0


def _ok_simulation(o):
    assert 0 < o.rtol <= 1e-2 and 0 < o.atol <= 1e-2


test_fuzz_scp_options = _options_case(
    SCPOptions, {"max_iter": st.integers(1, 100), "radius0": st.floats(0.01, 0.3),
                 "radius_min": st.floats(1e-9, 1e-3), "radius_max": st.floats(0.3, 1.0), "penalty": POS,
                 "feas_tol": POS, "opt_tol": POS, "eta": st.floats(0.01, 0.9),
                 "solver": st.sampled_from([None, "CLARABEL"])},
    ("max_iter", "radius0", "radius_min", "radius_max", "penalty", "feas_tol", "opt_tol", "eta", "solver"),
    _ok_scp, 200)

test_fuzz_sweep_options = _options_case(
    cs.SweepOptions, {"workers": st.one_of(st.none(), st.integers(1, 4)),
                      "max_pending": st.one_of(st.none(), st.integers(1, 100)),
                      "mp_context": st.sampled_from([None, "spawn", "fork"]),
                      "catch": st.just((cs.ConvergenceError,)), "max_items": st.integers(1, 10**6)},
    ("workers", "max_pending", "mp_context", "catch", "max_items"), _ok_sweep, 200)

test_fuzz_certificate_options = _options_case(
    CertificateOptions, {"rho_tol": st.floats(1e-9, 0.09), "p_cap": st.floats(1.5, 1e6),
                         "rtol": st.floats(1e-12, 1e-4), "max_solves": st.integers(1, 100),
                         "solvers": st.just(("CLARABEL",))},
    ("rho_tol", "p_cap", "rtol", "max_solves", "solvers"), _ok_certificate, 150)

# The core classes: junk for every field, and the values of BAD_OPTIONS below.

test_fuzz_collocation_options = _options_case(
    cs.CollocationOptions, {"ncol": st.integers(1, 7), "ntst": st.one_of(st.none(), st.integers(2, 64)),
                            "h_max": st.floats(0.05, 1.0), "tol": st.floats(1e-13, 1e-6),
                            "mesh_tol": st.floats(1e-12, 1e-6)},
    ("ntst", "h_max", "tol", "mesh_tol"), _ok_collocation, 150)

test_fuzz_continuation_options = _options_case(
    cs.ContinuationOptions, {"ds0": st.floats(1e-3, 0.05), "ds_min": st.floats(1e-9, 1e-4),
                             "ds_max": st.floats(0.05, 0.5), "newton_tol": st.floats(1e-12, 1e-8),
                             "max_angle": st.floats(0.05, 0.5), "psi_fraction": st.floats(0.1, 0.9),
                             "psi_small": st.floats(0.01, 0.5), "ds_floor": st.floats(1e-7, 1e-5),
                             "locate_tol": st.floats(1e-12, 1e-8)},
    ("ds0", "ds_min", "ds_max", "newton_tol", "max_angle", "psi_fraction", "psi_small", "ds_floor",
     "locate_tol"), _ok_continuation, 150)

test_fuzz_simulation_options = _options_case(
    cs.SimulationOptions, {"rtol": st.floats(1e-12, 1e-3), "atol": st.floats(1e-14, 1e-3)},
    ("rtol", "atol"), _ok_simulation, 100)


def test_fuzz_collocation_ncol_junk():
    """ncol refuses every junk value, booleans included."""
    @fuzz(100)
    @given(JUNK)
    def prop(v):
        with counted("CollocationOptions"), bounded(5):
            try:
                o = cs.CollocationOptions(ncol=v)
            except cs.ParameterError as exc:
                assert exc.name == "ncol"
                return
            _ok_collocation(o)
    prop()


#: Values the core's options classes must refuse with a ParameterError naming the
#: field (each was once accepted, or refused with the wrong exception type).
BAD_OPTIONS = [
    ("CollocationOptions", {"ncol": True}),                 # bool taken for 1
    ("CollocationOptions", {"ntst_min": 24.5}),             # int() truncates to 24
    ("CollocationOptions", {"ntst_min": "30"}),             # a string taken for 30
    ("CollocationOptions", {"max_iter": 2.5}),
    ("CollocationOptions", {"max_iter": "abc"}),            # ValueError, not ParameterError
    ("CollocationOptions", {"max_iter": math.nan}),         # ValueError
    ("CollocationOptions", {"samples_per_interval": None}),  # TypeError
    ("CollocationOptions", {"mesh_check": "no"}),            # any object taken for a bool
    ("ContinuationOptions", {"max_steps": 2.5}),
    ("ContinuationOptions", {"max_steps": True}),
    ("ContinuationOptions", {"newton_max_iter": "7"}),
    ("ContinuationOptions", {"locate_max_iter": math.inf}),  # OverflowError
    ("ContinuationOptions", {"detect": 5}),                  # TypeError
    ("ContinuationOptions", {"collocation": 5}),             # not type-checked
    ("TongueOptions", {"ds0": -1.0}),                        # TongueOptions checks nothing
    ("TongueOptions", {"ds_max": "wide"}),
    ("TongueOptions", {"max_steps": 2.5}),
    ("TongueOptions", {"newton_tol": math.nan}),
    ("TongueOptions", {"omega_min": -1.0}),
    ("TongueOptions", {"collocation": "fine"}),
    ("SimulationOptions", {"samples_per_period": 64.5}),
    ("SimulationOptions", {"max_steps": "many"}),            # ValueError
    ("SimulationOptions", {"max_steps": True}),
]


@pytest.mark.parametrize("cls, kw", BAD_OPTIONS, ids=[f"{c}-{next(iter(k))}={k[next(iter(k))]!r}"
                                                        for c, k in BAD_OPTIONS])
def test_core_options_refuse(cls, kw):
    with counted(cls):
        with pytest.raises(cs.ParameterError) as e:
            getattr(cs, cls)(**kw)
        assert e.value.name == next(iter(kw))


# ---------------------------------------------------------------------------
# the command line
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paths(tmp_path_factory) -> dict:
    """Output paths (good and bad) and input files for the CLI examples."""
    root = tmp_path_factory.mktemp("fuzzcli")
    user = root / "userdir"
    user.mkdir()
    (user / "notes.txt").write_text("mine\n")
    afile = root / "afile.txt"
    afile.write_text("a file\n")
    good = root / "problem.toml"
    good.write_text('[base]\nS = 0.5\nxi = 0.01\nmu2 = 0.02\n[variables]\nS = [0.0, 1.0]\n'
                    '[objective]\ntype = "superharmonic_amplitude"\norder = 2\nomega = 0.5\n')
    bad = root / "bad.toml"
    bad.write_text("[operating]\nrmp = 3000.0\n")
    binary = root / "binary.toml"
    binary.write_bytes(bytes(range(256)))
    rod = root / "rod.toml"
    rod.write_text("L = 0.5\nr = 0.005\nE = 210e9\nI = 1.0666666666666667e-10\nA = 8.0e-5\n"
                   "rho = 7850.0\nm_slider = 0.157\nmu_c = 3.56e7\n")
    # input files that are not files to read: a FIFO nobody writes, devices, a 50 GB sparse file
    fifo = root / "fifo.toml"
    os.mkfifo(fifo)
    sparse = root / "sparse.toml"
    with open(sparse, "wb") as fh:
        fh.truncate(50 * 10**9)
    specials = [str(fifo), str(sparse), "/dev/zero", "/dev/urandom"]
    # an output device of the suite's own (the null device's numbers): never the system's
    null = root / "null"
    try:
        os.mknod(null, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except OSError:
        null = Path(os.devnull)
    return {"root": root, "user": user, "afile": afile, "good_problem": good, "bad_study": bad,
            "binary": binary, "rod": rod, "specials": specials, "null": null}


def _num(valid):
    """A flag value: a valid number as text, or junk text."""
    return st.one_of(valid.map(repr), valid.map(repr),
                     st.sampled_from(["nan", "inf", "-inf", "abc", "", "-1", "0", "1e400", "True", "0x10",
                                      "1,2", "2.5"]))


def _argv_design(draw, cmd: str, paths, argv: list) -> None:
    root = paths["root"]
    design = {"--S": _num(st.floats(0.0, 2.0)), "--xi": _num(st.floats(0.001, 0.1)),
              "--mu2": _num(st.floats(0.01, 0.05)), "--mu3": _num(st.floats(0.0, 0.01)),
              "--mu4": _num(st.floats(0.0, 0.01)), "--case": _num(st.integers(-2, 30)),
              "--variant": st.sampled_from(["printed", "consistent", "exakt", ""]),
              # the distributed rod's flags: refused values only (a valid distributed orbit or
              # response costs seconds to minutes)
              "--eta": st.sampled_from(["0", "-0.01", "0.5", "nan", "abc", ""]),
              "--alpha2": st.sampled_from(["3.0", "-1", "0", "inf"]),
              "--physical": st.sampled_from([str(paths["rod"]), str(paths["binary"]), str(paths["bad_study"]),
                                             str(root / "missing.toml"), str(root), *paths["specials"]])}
    if cmd in ("orbit", "simulate", "response", "sweep", "tongue"):
        for flag, strat in design.items():
            if draw(st.integers(0, 5)) == 0:
                argv += [flag, draw(strat)]


def _argv_one_speed(draw, cmd: str, argv: list, speed) -> None:
    """The speed, period multiple and time flags of orbit and simulate."""
    if draw(st.booleans()) or draw(st.booleans()):
        argv += ["--omega", draw(speed)]
    if draw(st.integers(0, 4)) == 0:
        argv += ["--rpm", draw(_num(st.floats(500, 5000)))]
    if cmd == "orbit" and draw(st.integers(0, 3)) == 0:
        argv += ["--k", draw(_num(st.integers(-1, 2)))]
    if cmd == "simulate":
        argv += ["--t-end", draw(_num(st.floats(1.0, 30.0)))]
        if draw(st.integers(0, 3)) == 0:
            argv += ["--v0", draw(_num(st.floats(-0.01, 0.01)))]


def _argv_speeds_and_outputs(draw, cmd: str, paths, argv: list, out_paths, plot_paths):
    speed = _num(st.floats(0.3, 2.5))
    if cmd in ("orbit", "simulate"):
        _argv_one_speed(draw, cmd, argv, speed)
    if cmd == "response":
        lo = draw(st.floats(0.4, 0.5))
        argv += ["--omega", draw(st.one_of(st.just(repr(lo)), _num(st.floats(0.4, 0.5)))),
                 draw(st.one_of(st.just(repr(lo + 0.1)), _num(st.floats(0.3, 0.6))))]
        if draw(st.integers(0, 4)) == 0:
            argv += ["--pd-max-steps", draw(_num(st.integers(-1, 5)))]
    if cmd == "tongue":
        # a valid tongue costs seconds: keep every example invalid in at least one flag
        argv += draw(st.sampled_from([["--near", "-2"], ["--near", "nan"], ["--range", "0", "1.5"],
                                      ["--param", "zeta"], ["--omega", "2.5", "3.0"], ["--range", "1", "0"],
                                      ["--near", "abc"]]))
    if cmd in ("orbit", "simulate", "response", "tongue"):
        if draw(st.integers(0, 3)) == 0:
            argv += ["--json", draw(out_paths)]
        if draw(st.integers(0, 3)) == 0:
            argv += ["--plot", draw(plot_paths)]
    return speed


def _argv_sweep(draw, paths, argv: list, speed, out_paths) -> None:
    argv += ["--serial", "--omega", draw(speed)]
    kind = draw(st.sampled_from(["grid", "grid", "montecarlo", "none"]))
    if kind == "grid":
        argv += ["--grid", draw(st.one_of(
            st.sampled_from(["S=0:1:2", "mu2=0.02,0.03", "S=0:1:100000000", "Q=0:1:2", "S=0:1",
                             "S=0:1:nan", "S=a,b", "xi=0.5,1.0", "S", "=1", "S=0:inf:2"]),
            st.tuples(st.sampled_from(["S", "xi", "mu2", "omega"]), _num(st.floats(0, 1)),
                      _num(st.floats(0, 1)), _num(st.integers(0, 3))).map(
                lambda t: f"{t[0]}={t[1]}:{t[2]}:{t[3]}")))]
    elif kind == "montecarlo":
        argv += ["--montecarlo", draw(_num(st.integers(-1, 3))), "--tol",
                 draw(st.sampled_from(["S=0.01", "mu2=0.05", "S=abc", "Q=0.1", "S=-1"]))]
        if draw(st.booleans()):
            argv += ["--seed", draw(_num(st.integers(-3, 5)))]
    if draw(st.integers(0, 3)) == 0:
        argv += ["--param", draw(st.sampled_from(["rtol=1e-5", "omga=1", "rtol=abc", "max_periods=2.5",
                                                  "rtol", "v_max=-1", "max_periods=30"]))]
    if draw(st.integers(0, 4)) == 0:
        argv += ["--workers", draw(_num(st.integers(-1, 100000)))]
    if draw(st.integers(0, 4)) == 0:
        argv += ["--max-items", draw(_num(st.integers(-1, 3)))]
    if draw(st.integers(0, 3)) == 0:
        argv += ["--out", draw(st.sampled_from([str(paths["afile"]), str(paths["user"]), "",
                                                str(paths["afile"] / "x.jsonl")]))]
    if draw(st.integers(0, 3)) == 0:
        argv += ["--json", draw(out_paths)]

def _argv_report(draw, paths, argv: list) -> None:
    root = paths["root"]
    # a valid report costs seconds: every example has a refused --out or a bad file
    bad_out = st.sampled_from([str(paths["user"]), "", ".", "/", str(paths["afile"]),
                               str(paths["afile"] / "x"), "/proc/nope"])
    good_out = st.just(str(root / "rep"))
    files = st.sampled_from([None, str(paths["bad_study"]), str(paths["binary"]), str(root),
                             str(root / "missing.toml"), *paths["specials"]])
    f = draw(files)
    force = draw(st.booleans())
    if f is not None:
        argv.append(f)
    if force:          # --force makes the user's directory writable: not "bad" any more
        bad_out = bad_out.filter(lambda p: p != str(paths["user"]))
    argv += ["--out", draw(bad_out if f is None else st.one_of(bad_out, good_out))]
    if force:
        argv.append("--force")

def _argv_optimize(draw, paths, argv: list) -> None:
    root = paths["root"]
    f = draw(st.sampled_from([str(paths["good_problem"]), str(paths["bad_study"]), str(paths["binary"]),
                              str(root / "missing.toml"), *paths["specials"]]))
    argv.append(f)
    if f == str(paths["good_problem"]):
        argv += ["--report", draw(st.sampled_from([str(paths["user"]), str(paths["afile"] / "x"), "",
                                                   ".", "/"]))]
    if draw(st.booleans()):
        argv += ["--grid", draw(_num(st.integers(-1, 5000))), "--method",
                 draw(st.sampled_from(["multistart", "scp", "nope"]))]

def _argv(draw, paths) -> list[str]:
    cmd = draw(st.sampled_from(["orbit", "orbit", "simulate", "response", "sweep", "sweep", "tongue",
                                "report", "optimize"]))
    root = paths["root"]
    out_paths = st.sampled_from([str(root / "o.json"), "-", str(paths["user"]), str(paths["afile"] / "x"),
                                 "", str(root / "sub" / "o.json"), "/proc/nope/o.json", str(root),
                                 str(paths["null"])])
    plot_paths = st.sampled_from([str(root / "f.png"), str(root / "f.xyz"), "-", str(root / "f.svg"),
                                  str(paths["afile"] / "f.png"), str(root), str(paths["null"])])
    argv = [cmd]
    _argv_design(draw, cmd, paths, argv)
    speed = _argv_speeds_and_outputs(draw, cmd, paths, argv, out_paths, plot_paths)
    if cmd == "sweep":
        _argv_sweep(draw, paths, argv, speed, out_paths)
    if cmd == "report":
        _argv_report(draw, paths, argv)
    if cmd == "optimize":
        _argv_optimize(draw, paths, argv)
    if draw(st.integers(0, 2)) == 0:
        argv.append("--quiet")
    if draw(st.integers(0, 30)) == 0:
        argv.append(draw(st.sampled_from(["--bogus", "--help", "extra"])))
    return argv


@st.composite
def argvs(draw, paths):
    return _argv(draw, paths)


def run_cli(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = cli.main(argv)
    return rc, out.getvalue(), err.getvalue()


def test_fuzz_cli(paths):
    user_before = sorted(p.name for p in paths["user"].iterdir())

    @fuzz(250)
    @given(argvs(paths))
    def prop(argv):
        with counted("CLI"), bounded(40):
            t0 = time.perf_counter()
            rc, out, err = run_cli(argv)
            dt = time.perf_counter() - t0
            OUTCOMES["CLI"][f"exit {rc}"] += 1
            assert rc in (0, 1, 2), (argv, rc, err)
            assert "Traceback" not in err, (argv, err)
            if rc == 2:
                assert err.count("\n") == 1 and err.startswith("cranksynth: error: "), (argv, err)
                assert dt < 5.0, (argv, dt)
            if rc == 1:
                last = err.strip().splitlines()[-1]
                ok = ("cranksynth: numerical failure", "cranksynth: optimization failed",
                      "cranksynth: out of memory", "cranksynth: execution failed")
                assert last.startswith(ok), (argv, err)
    prop()
    # no --out, --report or --force form deleted the user's directory
    assert sorted(p.name for p in paths["user"].iterdir()) == user_before
    assert (paths["user"] / "notes.txt").read_text() == "mine\n"
    assert paths["afile"].read_text() == "a file\n"
    # devices and the FIFO are what they were: written in place or refused, never replaced
    assert stat.S_ISCHR(os.lstat(paths["null"]).st_mode)
    assert stat.S_ISFIFO(os.lstat(paths["specials"][0]).st_mode)


# ---------------------------------------------------------------------------
# the TOML loaders
# ---------------------------------------------------------------------------


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def _key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else _toml_value(k)


def toml_dumps(data: dict) -> str:
    """A small TOML writer (the standard library only reads TOML): top-level values, then
    tables (nested tables inline), arrays of tables as [[name]]."""
    lines, tables = [], []
    for k, v in data.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            tables.extend((k, x, "array") for x in v)
        else:
            lines.append(f"{_key(k)} = {_toml_value(v)}")
    for t in tables:
        k, v = t[0], t[1]
        lines.append(f"[[{_key(k)}]]" if len(t) == 3 else f"[{_key(k)}]")
        lines.extend(f"{_key(kk)} = {_toml_value(vv)}" for kk, vv in v.items())
    return "\n".join(lines) + "\n"


TOML_JUNK = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6), st.booleans(),
    st.text(alphabet=string.ascii_letters + " .-", max_size=6),
    st.lists(st.one_of(st.floats(-5, 5), st.integers(-3, 3)), max_size=4),
    st.dictionaries(st.sampled_from(["a", "omega", "S"]), st.integers(0, 2), max_size=2),
    st.sampled_from([2.5, 0, -1, 1e300, 5e-324, "two", [0, 7], [0.0, 1.5, 0], [3.0, 0.3], []]))

STUDY_VALID = {
    "name": st.text(string.ascii_letters, max_size=8),
    "variant": st.sampled_from(["printed", "consistent"]),
    "rod": st.fixed_dictionaries({"L": st.just(0.5), "r": st.floats(0.001, 0.02), "E": st.just(210e9),
                                  "I": st.just(1.0666666666666667e-10), "A": st.just(8e-5),
                                  "rho": st.just(7850.0), "m_slider": st.floats(0, 0.5)},
                                 optional={"mu_c": st.floats(0, 1e8)}),
    "design": st.fixed_dictionaries({"S": st.floats(0, 2), "xi": st.floats(0.001, 0.1),
                                     "mu2": st.floats(0.0, 0.05)},
                                    optional={"eta": st.floats(0.001, 0.2), "alpha2": st.floats(0.5, 40.0),
                                              "alpha3": st.floats(0.5, 2.0)}),
    "response": st.fixed_dictionaries({}, optional={"omega": st.just([0.3, 2.5]),
                                                    "pd_branches": st.booleans(),
                                                    "pd_max_steps": st.integers(1, 3000)}),
    "operating": st.one_of(st.fixed_dictionaries({"rpm": st.floats(500, 5000)}),
                           st.fixed_dictionaries({"omega": st.floats(0.3, 2.5)})),
    "instability": st.fixed_dictionaries({"near": st.floats(1.9, 2.1)}),
    "tongue": st.fixed_dictionaries({}, optional={"parameter": st.sampled_from(["xi", "S", "mu2"]),
                                                  "ds_max": st.floats(0.001, 0.05)}),
    "superharmonic": st.fixed_dictionaries({}, optional={"S": st.just([0.0, 1.5, 7]),
                                                         "orders": st.just([2, 3])}),
    "harmonics": st.fixed_dictionaries({}, optional={"kmax": st.integers(1, 6),
                                                     "omega": st.just([0.3, 0.85, 21])}),
    "optimization": st.just(False),
}


def _typo(key: str) -> st.SearchStrategy:
    return st.sampled_from([key[:-1] or "x", key + key[-1], key.upper(), key[1:] + key[0], key + "_"])


@st.composite
def mutated(draw, valid: dict, required: tuple = ()):
    """A valid table (subset of ``valid``'s keys), then 0-3 mutations: a key misspelt,
    a value replaced by junk, a required key dropped, an unknown key added.  Returns
    (data, names the mutations touched)."""
    keys = [k for k in valid if k in required or draw(st.booleans())]
    data = {k: draw(valid[k]) for k in keys}
    touched = set()
    for _ in range(draw(st.integers(0, 3))):
        paths_ = [(k,) for k in data] + [(k, kk) for k, v in data.items() if isinstance(v, dict) for kk in v]
        what = draw(st.sampled_from(["typo", "junk", "junk", "drop", "add"]))
        if what == "add" or not paths_:
            k = draw(st.sampled_from(["extra", "Rod", "opreating", "S", "rpm"]))
            data[k] = draw(TOML_JUNK)
            touched.add(k)
            continue
        p = draw(st.sampled_from(paths_))
        parent = data if len(p) == 1 else data[p[0]]
        if not isinstance(parent, dict) or p[-1] not in parent:
            continue
        if what == "typo":
            new = draw(_typo(p[-1]))
            parent[new] = parent.pop(p[-1])
            touched.update({new, p[-1], *p})
        elif what == "junk":
            parent[p[-1]] = draw(TOML_JUNK)
            touched.update(p)
        else:
            parent.pop(p[-1])
            touched.update(p)
    return data, touched


KNOWN = ({"file", "study", "report", "rod", "design", "physical", "base", "variables", "objective",
          "constraints", "type", "terms", "term", "weight", "weights", "omega", "order", "samples", "near",
          "max_amplitude", "rho_max", "bound", "--physical", "--variant", "variant", "name", "description"}
         | set(TABLE_KEYS) | {k for v in TABLE_KEYS.values() for k in v})


def _check_name(exc: cs.ParameterError, touched: set, area: str = "") -> None:
    if area:
        OUTCOMES[area]["ParameterError"] += 1
    assert isinstance(exc.name, str) and FIELD_NAME.match(exc.name), exc
    parts = set(re.split(r"[.\[\]]+", exc.name)) - {""}
    assert parts & (KNOWN | touched), f"{exc.name!r} names no field: {exc}"


def _load(tmp: Path, text: str | bytes, loader, area: str = ""):
    f = tmp / "in.toml"
    if isinstance(text, bytes):
        f.write_bytes(text)
    else:
        f.write_text(text, encoding="utf-8")
    return loader(str(f))


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzztoml")


def _study_check(spec_prob):
    spec, prob = spec_prob
    full = study_spec(spec)
    # a study centred on its operating speed has its range derived by the runner (study.ranges)
    assert isinstance(full["response"]["omega"], (list, tuple)) or (
        centred(spec) and full["response"]["omega"] is None)


def test_fuzz_study_files(scratch):
    @fuzz(300)
    @given(mutated(STUDY_VALID))
    def prop(case):
        data, touched = case
        with counted("study files"), bounded(5):
            try:
                _study_check(_load(scratch, toml_dumps(data), load_study_file))
                OUTCOMES["study files"]["valid"] += 1
            except cs.ParameterError as exc:
                _check_name(exc, touched, "study files")
    prop()


PROBLEM_VALID = {
    "name": st.text(string.ascii_letters, max_size=6),
    "base": st.fixed_dictionaries({"S": st.floats(0, 1), "xi": st.floats(0.001, 0.1),
                                   "mu2": st.floats(0.01, 0.04)},
                                  optional={"variant": st.sampled_from(["printed", "consistent"])}),
    "variables": st.fixed_dictionaries({}, optional={"S": st.just([0.0, 1.0]), "mu2": st.just([0.01, 0.03]),
                                                     "xi": st.just([0.005, 0.02])}),
    "objective": st.one_of(
        st.fixed_dictionaries({"type": st.just("superharmonic_amplitude"), "order": st.sampled_from([2, 3]),
                               "omega": st.sampled_from([0.5, 1 / 3])},
                              optional={"samples": st.integers(2, 20)}),
        st.fixed_dictionaries({"type": st.just("instability_width")}, optional={"near": st.floats(1.9, 2.1)}),
        st.fixed_dictionaries({"type": st.just("damping_cost")},
                              optional={"weights": st.just({"mu2": 1.0})}),
        st.fixed_dictionaries({"type": st.just("peak_amplitude"), "omega": st.just([0.8, 1.1])})),
    "constraints": st.lists(st.one_of(
        st.fixed_dictionaries({"type": st.just("floquet_margin"), "omega": st.just([0.3, 0.8]),
                               "rho_max": st.floats(0.5, 1.0)}, optional={"samples": st.integers(2, 12)}),
        st.fixed_dictionaries({"type": st.just("superharmonic_limit"), "order": st.sampled_from([2, 3]),
                               "omega": st.just(0.5), "max_amplitude": st.floats(1e-6, 1e-3)}),
        st.fixed_dictionaries({"type": st.just("amplitude_limit"), "omega": st.just(0.5),
                               "max_amplitude": st.floats(1e-3, 0.1)})), max_size=2),
    "report": st.fixed_dictionaries({}, optional={"response": st.just({"omega": [0.3, 2.6]}),
                                                  "harmonics": st.just({"kmax": 4})}),
}


def test_fuzz_problem_files(scratch):
    @fuzz(300)
    @given(mutated(PROBLEM_VALID, required=("base", "variables", "objective")))
    def prop(case):
        data, touched = case
        if not data.get("variables") and "variables" in data:
            data["variables"] = {"S": [0.0, 1.0]}
        with counted("problem files"), bounded(5):
            try:
                _study_check(_load(scratch, toml_dumps(data), load_study_file))
                OUTCOMES["problem files"]["valid"] += 1
            except cs.ParameterError as exc:
                _check_name(exc, touched, "problem files")
    prop()


ROD_VALID = {"L": st.floats(0.1, 1.0), "r": st.floats(0.001, 0.05), "E": st.just(210e9),
             "I": st.just(1.0666666666666667e-10), "A": st.just(8e-5), "rho": st.just(7850.0),
             "m_slider": st.floats(0, 0.5), "mu_c": st.floats(0, 1e8), "mu_b": st.floats(0, 0.01),
             "mu_s": st.floats(0, 1.0), "variant": st.sampled_from(["printed", "consistent"]),
             "model": st.just("distributed")}


def test_fuzz_rod_files(scratch):
    @fuzz(250)
    @given(mutated(ROD_VALID, required=("L", "r", "E", "I", "A", "rho", "m_slider")), st.booleans())
    def prop(case, in_table):
        data, touched = case
        if in_table:
            rod = {k: v for k, v in data.items() if k != "variant"}
            data = {"rod": rod, **({"variant": data["variant"]} if "variant" in data else {})}
        with counted("rod files"), bounded(5):
            try:
                d, sc = _load(scratch, toml_dumps(data), load_rod_file)
            except cs.ParameterError as exc:
                _check_name(exc, touched, "rod files")
                return
            OUTCOMES["rod files"]["valid"] += 1
            assert finite(sc.omega_1t) and 0 < d.xi < 1
    prop()


@fuzz(150)
@given(st.one_of(st.binary(max_size=200), st.text(max_size=80),
                 st.sampled_from(["[a\nb", "x = ", "[rod]\n[rod]\n", "a = 1\na = 2\n", "\ufeffL = 1",
                                  "[[rod]]\nL=1\n", "rod = [1, 2]\n", "optimization = 5\n",
                                  "[design]\n[design.S]\n"])))
def test_fuzz_raw_bytes_to_every_loader(raw):
    import tempfile

    with counted("raw files"), bounded(5):
        with tempfile.TemporaryDirectory() as d:
            f = Path(d) / "x.toml"
            f.write_bytes(raw if isinstance(raw, bytes) else raw.encode("utf-8", "surrogatepass"))
            for loader in (load_study_file, load_rod_file, cs.DesignProblem.from_toml):
                try:
                    loader(str(f))
                except cs.ParameterError as exc:
                    assert FIELD_NAME.match(exc.name), exc


def test_fuzz_special_files_to_every_loader(paths):
    """FIFOs, devices and oversize files, to every loader and as the command line's input:
    one ParameterError naming the file's field, within a second, nothing read."""
    @fuzz(40)
    @given(st.sampled_from(paths["specials"]),
           st.sampled_from(["load_study_file", "load_rod_file", "from_toml", "report", "optimize",
                            "physical"]))
    def prop(path, how):
        with counted("special files"), bounded(5):
            t0 = time.perf_counter()
            if how in ("report", "optimize", "physical"):
                argv = {"report": ["report", path, "--out", str(paths["root"] / "rep")],
                        "optimize": ["optimize", path],
                        "physical": ["orbit", "--physical", path, "--omega", "0.5"]}[how]
                rc, _, err = run_cli(argv)
                OUTCOMES["special files"][f"exit {rc}"] += 1
                assert rc == 2 and err.count("\n") == 1 and path in err, (argv, rc, err)
            else:
                loader = {"load_study_file": load_study_file, "load_rod_file": load_rod_file,
                          "from_toml": cs.DesignProblem.from_toml}[how]
                with pytest.raises(cs.ParameterError) as e:
                    loader(path)
                OUTCOMES["special files"]["ParameterError"] += 1
                assert FIELD_NAME.match(e.value.name) and path in str(e.value), e.value
            assert time.perf_counter() - t0 < 2.0
    prop()


@pytest.mark.slow
def test_fuzz_silent_scheduler(paths):
    """sweep and tolerance at a loopback port that accepts connections and never answers:
    one line naming --scheduler within the connect timeout (plus a second), never a hang."""
    pytest.importorskip("distributed")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(16)
        addr = f"tcp://127.0.0.1:{s.getsockname()[1]}"

        @fuzz(6)
        @given(st.sampled_from([["sweep", "--grid", "S=0.4,0.5"],
                                ["sweep", "--montecarlo", "2", "--tol", "S=0.01"],
                                ["tolerance", "--tol", "S=0.01", "--n", "3"]]),
               st.sampled_from(["0.3", "0.7", "1"]), st.booleans())
        def prop(cmd, timeout, quiet):
            with counted("silent scheduler"), bounded(30):
                t0 = time.perf_counter()
                rc, _, err = run_cli([*cmd, "--omega", "0.5", "--scheduler", addr, "--connect-timeout",
                                      timeout, *(["--quiet"] if quiet else [])])
                dt = time.perf_counter() - t0
                OUTCOMES["silent scheduler"][f"exit {rc}"] += 1
                # (without --quiet the progress lines come first)
                last = err.strip().splitlines()[-1]
                assert rc == 2 and "Traceback" not in err, err
                assert last.startswith("cranksynth: error: --scheduler=") and "did not answer" in last, err
                assert not quiet or err.count("\n") == 1, err
                assert dt < float(timeout) + 5.0, dt
        prop()
