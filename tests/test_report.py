"""The report main job: ``cranksynth report`` and its pieces.

The study is run once, in its reduced form (``quick=True``: coarser grids,
same sections and figures), and its report written to a temporary
directory; the tests then check that directory: the files, the embedded
images, that the numbers on the page are the numbers in data.json, that the
directory is replaced atomically, and (where Chromium is installed) that a
headless browser renders the page with every image loaded.
"""

from __future__ import annotations

import base64
import importlib
import json
import re
import shutil
import subprocess
import time
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from rods import SMALL_ROD, SMALL_ROD_TOML

import cranksynth as cs
from cranksynth import cli
from cranksynth._util.outdir import MARKER
from cranksynth.report import _figures, _html, optimization_report, write_directory, write_report
from cranksynth.study import DEFAULT_STUDY, run_study

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

#: The figures the main job must produce.
REQUIRED_FIGURES = {"response", "stability", "operating", "tongue", "superharmonic", "harmonics",
                    "campbell", "mms", "optimization", "certificate"}


class _Page(HTMLParser):
    """Collects <img> attributes, data-key spans (with their text) and <td> texts
    with the span texts cut out."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.imgs: list[dict] = []
        self.spans: list[dict] = []
        self.cells: list[str] = []
        self._span_stack: list[dict | None] = []
        self._td: list[str] | None = None
        self._in_keyed = 0
        self._skip = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag in ("script", "style"):
            self._skip += 1
        if tag == "img":
            self.imgs.append(a)
        if tag == "td":
            self._td = []
        if tag == "span":
            if "data-key" in a:
                rec = {"key": a["data-key"], "fmt": a.get("data-fmt"), "text": ""}
                self.spans.append(rec)
                self._span_stack.append(rec)
                self._in_keyed += 1
            else:
                self._span_stack.append(None)

    def handle_endtag(self, tag):
        if tag in ("script", "style"):
            self._skip -= 1
        if tag == "td" and self._td is not None:
            self.cells.append("".join(self._td))
            self._td = None
        if tag == "span" and self._span_stack:
            if self._span_stack.pop() is not None:
                self._in_keyed -= 1

    def handle_data(self, data):
        if self._skip:
            return
        for rec in self._span_stack:
            if rec is not None:
                rec["text"] += data
        if self._td is not None and not self._in_keyed:
            self._td.append(data)


def parse(path: Path) -> _Page:
    p = _Page()
    p.feed(path.read_text(encoding="utf-8"))
    return p


def lookup(data, key: str):
    cur = data
    for part in key.split("."):
        cur = cur[int(part)] if isinstance(cur, list) else cur[part]
    return cur


def expected_text(value, fmt: str) -> str:
    """What the page must show for ``value`` rendered with ``fmt`` (see cranksynth.report._html)."""
    if fmt == "none":
        assert value is None
        return "\u2013"
    if fmt == "str":
        return str(value)
    if fmt.startswith("bool:"):
        yes, no = fmt[5:].split("|")
        return yes if value else no
    return format(value, fmt)


@pytest.fixture(scope="module")
def study():
    # the page's machinery on the fast single-mode form (the default rod's page:
    # tests/test_mode_count.py::test_the_default_report_states_the_exact_rod_and_its_n)
    return run_study({"variant": "printed"}, quick=True, progress=False)


@pytest.fixture(scope="module")
def report_dir(study, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("rep") / "report"
    path = write_report(study, out)
    assert path == out.absolute() / "index.html"
    return out


@pytest.fixture(scope="module")
def data(report_dir) -> dict:
    def no_nan(x):
        raise AssertionError(f"data.json is not strict JSON: {x}")

    return json.loads((report_dir / "data.json").read_text(encoding="utf-8"), parse_constant=no_nan)


@pytest.fixture(scope="module")
def page(report_dir) -> _Page:
    return parse(report_dir / "index.html")


def test_report_files(report_dir, data, study):
    assert (report_dir / "index.html").stat().st_size > 10_000
    names = {f["name"] for f in data["figures"]}
    assert REQUIRED_FIGURES <= names, REQUIRED_FIGURES - names
    for f in data["figures"]:
        png = (report_dir / f["file"]).read_bytes()
        assert png[:8] == PNG_MAGIC
    assert study.failures == [] and data["failures"] == []
    # nothing but the report and its marker in the directory; no temporary directories beside it
    files = ["index.html", "data.json"] + [f["file"] for f in data["figures"]]
    assert sorted(p.name for p in report_dir.iterdir()) == sorted(files + [MARKER])
    marker = json.loads((report_dir / MARKER).read_text())
    assert marker["version"] == cs.__version__ and sorted(marker["files"]) == sorted(files)
    assert not [p for p in report_dir.parent.iterdir() if p.name.startswith(".")]


def test_data_json_holds_the_results_by_their_convention(study, data):
    # the status, message and run records of data.json, against the result objects
    # written out here by hand (not through cranksynth._util.data)
    res = study.objects["optimization"]
    opt = data["optimization"]
    assert opt["success"] is res.ok and opt["message"] == res.message and opt["method"] == res.method
    assert opt["certificate"]["status"] == res.certificate.certificate.status.value
    br = study.objects["branch"]
    assert data["response"]["stop"] == br.stop_reason.value
    assert data["response"]["segments"] == [
        {"start": s.start, "stop": s.stop, "reason": s.reason.value, "detail": s.detail,
         "exit": None if s.exit is None else [s.exit[0], float(s.exit[1])], "joined": s.joined}
        for s in br.segments]
    iv = study.objects["instability"]
    assert data["instability"]["status"] == iv.status.value
    assert data["instability"]["width"] == float(iv.width)
    cb = study.objects["campbell"]
    assert data["modal"]["campbell"]["crossings"] == [
        {"order": c.order, "mode": c.mode, "omega": float(c.omega), "frequency": float(c.frequency)}
        for c in cb.crossings]
    assert len(cb.crossings) >= 1


def test_images_are_embedded_pngs(report_dir, page, data):
    assert len(page.imgs) == len(data["figures"])
    import matplotlib.image

    for img in page.imgs:
        src = img["src"]
        assert src.startswith("data:image/png;base64,"), src[:40]
        png = base64.b64decode(src.split(",", 1)[1], validate=True)
        assert png[:8] == PNG_MAGIC
        assert png == (report_dir / img["data-file"]).read_bytes()
        arr = matplotlib.image.imread(report_dir / img["data-file"])
        assert arr.shape[0] > 100 and arr.shape[1] > 100
        assert img.get("alt")


def test_page_is_self_contained(report_dir):
    text = (report_dir / "index.html").read_text(encoding="utf-8")
    assert not re.search(r"""(src|href)\s*=\s*["'](https?:|//)""", text)
    assert "<link" not in text and "@import" not in text


def test_numbers_on_the_page_come_from_data_json(page, data):
    # every keyed span (a few hundred: all of them, not a sample) shows the value at its key
    assert len(page.spans) > 150
    for sp in page.spans:
        value = lookup(data, sp["key"])
        assert sp["text"] == expected_text(value, sp["fmt"]), sp
    keys = {sp["key"] for sp in page.spans}
    for k in ("response.special_points.0.omega", "response.special_points.3.rpm", "instability.width",
              "tongue.tip.value", "design.si.L", "design.dimensionless.S", "operating.amplitude_mm",
              "superharmonic.curves.0.at_design", "optimization.objective",
              "optimization.certificate.max_rho", "provenance.timings.total"):
        assert k in keys, k


def test_table_cells_have_no_numbers_of_their_own(page):
    # a digit in a table cell outside a data-key span would be a number not taken from data.json;
    # identifiers (PD1, mu2, m^4) are not numbers
    loose = re.compile(r"(?<![\w^.])[-+]?\d+(\.\d+)?([eE][-+]?\d+)?(?![\w])")
    offenders = [c for c in page.cells if loose.search(c)]
    assert not offenders, offenders[:5]


def test_default_study_numbers(data):
    # the default rod is Table 6.1 case 5 up to mu2 = 0.019985 (instead of 0.02): its folds and
    # period doublings lie within 1e-4 of the case-5 reference values (docs/validation.md section 2)
    d = data["design"]["dimensionless"]
    assert d["S"] == pytest.approx(0.5, rel=1e-12) and d["xi"] == pytest.approx(0.01, rel=1e-12)
    assert d["mu2"] == pytest.approx(0.02, abs=2e-5)
    got = {sp["label"]: sp["omega"] for sp in data["response"]["special_points"]}
    ref = {"LP1": 0.9385508, "LP2": 0.906931, "PD1": 1.8297367, "PD2": 2.2266866}
    assert set(got) == set(ref)
    for k, w in ref.items():
        assert got[k] == pytest.approx(w, abs=1e-4), k
    sc = data["design"]["scales"]
    assert sc["rpm_at_omega_1"] == pytest.approx(sc["omega_1t"] * 60 / (2 * 3.141592653589793))
    sp = data["response"]["special_points"][2]
    assert sp["rpm"] == pytest.approx(sp["omega"] * sc["rpm_at_omega_1"])
    assert sp["amplitude_mm"] == pytest.approx(1e3 * sp["amplitude"] * DEFAULT_STUDY["rod"]["L"])
    iv = data["instability"]
    assert iv["width"] == pytest.approx(iv["pd2"]["omega"] - iv["pd1"]["omega"], abs=1e-9)
    assert 0.0 < data["tongue"]["tip"]["value"] < d["xi"]
    assert data["operating"]["rpm"] == pytest.approx(DEFAULT_STUDY["operating"]["rpm"])
    opt = data["optimization"]
    assert opt["success"] and opt["objective"] < opt["objective_start"]
    assert opt["certificate"] is not None and opt["certificate"]["certified"]


def test_default_study_states_the_rods_slenderness(data, report_dir):
    # the closed forms of docs/distributed.md section 4 against the distributed model's own
    # eigenvalues for the same SI rod (steel, nu = 0.3, a rectangle)
    dd, _ = cs.Design.from_physical(**DEFAULT_STUDY["rod"], model="distributed")
    dist = data["distributed"]
    assert dist["kind"] == "single-mode" and dist["eta"] == pytest.approx(dd.eta, rel=1e-14)
    fr = {f["kind"]: f for f in dist["frequencies"]}
    w1 = cs.natural_frequencies(dd, kind="transverse")[0]
    assert fr["transverse"]["omega"] == pytest.approx(w1, rel=1e-6)
    assert fr["axial"]["omega"] == pytest.approx(cs.natural_frequencies(dd, kind="axial")[0], rel=1e-6)
    # a slender steel rod: the first frequency moves by 1e-4, but the closed forms do not
    # check the special points, so the section does not call the single-mode model enough
    assert abs(fr["transverse"]["relative_change"]) < 1e-3 and dist["enough"] is None
    assert dist["unchecked"] == ["response", "special points"]
    assert "flexural mode(s), not the distributed rod" in (report_dir / "index.html").read_text()


def test_failing_study_leaves_existing_report_untouched(tmp_path, monkeypatch, capsys):
    out = tmp_path / "report"
    write_directory(out, {"keep.txt": b"old report"})         # a previous cranksynth output

    def broken(*a, **k):
        raise cs.ConvergenceError("injected failure")

    # (cranksynth.core.continuation, the attribute, is the function of that name: take the module)
    monkeypatch.setattr(importlib.import_module("cranksynth.core.continuation"), "frequency_response", broken)
    rc = cli.main(["report", "--out", str(out), "--quick", "--quiet"])
    assert rc == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "injected failure" in err
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "keep.txt"]
    assert (out / "keep.txt").read_text() == "old report"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


@pytest.mark.slow
def test_failure_while_writing_leaves_existing_report_untouched(study, tmp_path, monkeypatch):
    out = tmp_path / "report"
    write_directory(out, {"keep.txt": b"old report"})         # a previous cranksynth output

    def broken(data, objects):
        raise RuntimeError("figure failed")

    monkeypatch.setitem(_figures.STUDY_FIGURES, "tongue", broken)
    with pytest.raises(RuntimeError, match="figure failed"):
        write_report(study, out)
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "keep.txt"]
    monkeypatch.undo()
    # a write that fails after some files are already in the temporary directory
    import os

    calls = []
    real_fsync = os.fsync

    def failing_fsync(fd):
        calls.append(fd)
        if len(calls) == 3:
            raise OSError("disk full")
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", failing_fsync)
    with pytest.raises(OSError, match="disk full"):
        write_report(study, out)
    monkeypatch.undo()
    assert len(calls) == 3
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "keep.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]
    # and a successful write replaces the old directory as a whole
    write_report(study, out)
    names = {p.name for p in out.iterdir()}
    assert "keep.txt" not in names and "index.html" in names
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_out_is_a_file(study, tmp_path):
    f = tmp_path / "report"
    f.write_text("x")
    with pytest.raises(cs.ParameterError):
        write_report(study, f)


# ---------------------------------------------------------------------------
# output directories: nothing the user wrote is lost, refusals come before the work
# ---------------------------------------------------------------------------


def _user_dir(tmp_path: Path) -> Path:
    v = tmp_path / "v"
    v.mkdir()
    (v / "notes.txt").write_text("x\n")
    return v


def _no_computation(monkeypatch) -> None:
    """Make any study or optimization fail loudly: the checks must come first."""
    import cranksynth.analysis.design as dz
    import cranksynth.study as st

    def ran(*a, **k):
        raise AssertionError("the computation ran before the output directory was checked")

    monkeypatch.setattr(st, "run_study", ran)
    monkeypatch.setattr(dz, "optimize", ran)


def _one_line_exit_2(argv, capsys, within: float = 5.0) -> str:
    t0 = time.perf_counter()
    rc = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("cranksynth: error: ") and "Traceback" not in err
    assert time.perf_counter() - t0 < within
    return err


@pytest.mark.parametrize("form", ["v", "v/", "./v", "v/../v", "absolute"])
def test_report_refuses_a_directory_with_a_user_file(form, tmp_path, monkeypatch, capsys):
    v = _user_dir(tmp_path)
    monkeypatch.chdir(tmp_path)
    _no_computation(monkeypatch)
    err = _one_line_exit_2(["report", "--quick", "--out", str(v) if form == "absolute" else form], capsys)
    assert "--out=" in err and "notes.txt" in err and "--force" in err
    assert sorted(p.name for p in v.iterdir()) == ["notes.txt"] and (v / "notes.txt").read_text() == "x\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v"]


@pytest.mark.parametrize("out", [".", "", "..", "/", "~"])
@pytest.mark.parametrize("force", [False, True])
def test_report_never_replaces_the_working_home_or_root_directory(out, force, tmp_path, monkeypatch, capsys):
    work = tmp_path / "user" / "work"
    work.mkdir(parents=True)
    (work / "notes.txt").write_text("x\n")
    monkeypatch.chdir(work)
    monkeypatch.setenv("HOME", str(tmp_path / "user"))
    _no_computation(monkeypatch)
    out = str(tmp_path / "user") if out == "~" else out
    _one_line_exit_2(["report", "--quick", "--out", out] + (["--force"] if force else []), capsys)
    assert sorted(p.name for p in work.iterdir()) == ["notes.txt"]


def test_report_out_under_a_file_or_unwritable_fails_before_the_study(tmp_path, monkeypatch, capsys):
    f = tmp_path / "passwd"
    f.write_text("root:x:0:0\n")
    _no_computation(monkeypatch)
    assert "is a file, not a directory" in _one_line_exit_2(["report", "--quick", "--out", f / "x"], capsys)
    assert "cannot create files" in _one_line_exit_2(["report", "--out", "/proc/cranksynth-x"], capsys)
    assert f.read_text() == "root:x:0:0\n"


@pytest.mark.slow
def test_report_force_replaces_a_user_directory(study, tmp_path, monkeypatch, capsys):
    import cranksynth.study as st

    v = _user_dir(tmp_path)
    monkeypatch.setattr(st, "run_study", lambda *a, **k: study)
    assert cli.main(["report", "--out", str(v), "--force", "--quiet"]) == 0
    names = {p.name for p in v.iterdir()}
    assert "notes.txt" not in names and {"index.html", "data.json", MARKER} <= names
    # and then it is a previous cranksynth output: replaced without --force
    assert cli.main(["report", "--out", str(v), "--quiet"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v"]


def test_optimize_report_dir_is_checked_before_optimizing(tmp_path, monkeypatch, capsys):
    v = _user_dir(tmp_path)
    f = tmp_path / "problem.toml"
    f.write_text(PROBLEM)
    _no_computation(monkeypatch)
    err = _one_line_exit_2(["optimize", f, "--report", v, "--quiet"], capsys)
    assert err.startswith("cranksynth: error: --report=") and "notes.txt" in err
    assert sorted(p.name for p in v.iterdir()) == ["notes.txt"]


def test_optimization_result_report_refuses_a_user_directory(study, tmp_path):
    res = study.objects["optimization"]
    v = _user_dir(tmp_path)
    with pytest.raises(cs.ParameterError) as e:
        optimization_report(res, v)
    assert "notes.txt" in str(e.value)
    assert sorted(p.name for p in v.iterdir()) == ["notes.txt"]
    optimization_report(res, v, force=True)
    assert (v / "index.html").exists() and not (v / "notes.txt").exists()


@pytest.mark.slow
def test_report_exits_1_when_its_optimization_is_infeasible(study, tmp_path, monkeypatch, capsys):
    import dataclasses

    import cranksynth.analysis.design as dz

    ok = study.objects["optimization"]
    msg = ("infeasible: [[constraints]] 1, superharmonic_limit (order = 2, omega = 0.5, "
           "max_amplitude = 1e-09): the order-2 harmonic amplitude is too large")
    monkeypatch.setattr(dz, "optimize", lambda *a, **k: dataclasses.replace(
        ok, status=dz.OptimizationStatus.INFEASIBLE, message=msg))
    f = tmp_path / "study.toml"
    f.write_text("[response]\nomega = [0.3, 2.6]\npd_branches = false\n")
    out = tmp_path / "rep"
    rc = cli.main(["report", str(f), "--out", str(out), "--quick", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 1 and err.count("\n") == 1
    assert "design optimization did not succeed" in err and "superharmonic_limit" in err
    d = json.loads((out / "data.json").read_text())
    assert d["failures"] and d["optimization"]["success"] is False


def test_mms_section_is_the_mms_module_beside_the_numerics(study, data):
    """The section's rows are cranksynth.rod.mms's predictions for this design, paired with the
    located points of the response; the suppressing S is the design's (variant, frictions)."""
    from cranksynth.rod import mms

    m = data["mms"]
    design = study.objects["design"]
    pts = mms.predicted_special_points(design)
    assert m["available"] and [p["omega"] for p in m["special_points"]] == [p.omega for p in pts]
    located = {sp["label"]: sp["omega"] for sp in data["response"]["special_points"]}
    for row in m["comparison"]:
        assert row["difference"] == pytest.approx(row["omega_mms"] - located[row["label"]], abs=1e-12)
    ref = mms.suppressing_mass_ratio(2, mu3=design.mu3, mu4=design.mu4, variant=design.variant)
    assert m["suppressing_S"][0]["S"] == pytest.approx(list(np.atleast_1d(ref)), rel=1e-12)
    assert m["curves"] and all(len(c["omega"]) == len(c["amplitude"]) > 1 for c in m["curves"])


@pytest.mark.slow
def test_mms_section_says_when_the_model_has_no_mms():
    spec = {"design": {"S": 0.5, "xi": 0.01, "mu2": 0.02, "modes": 2}, "variant": "galerkin",
            "optimization": None,
            "response": {"omega": [1.6, 2.4], "pd_branches": False}, "superharmonic": {"S": [0.4, 0.6, 2]},
            "harmonics": {"omega": [1.6, 1.7, 3]}, "modal": {"convergence": False}}
    res = run_study(spec, progress=False)
    m = res.data["mms"]
    assert not m["available"] and "galerkin form with 2 modes" in m["note"]
    assert res.failures == []


def test_optimization_report(study, tmp_path):
    res = study.objects["optimization"]
    path = optimization_report(res, tmp_path / "opt")
    assert path.name == "index.html"
    d = json.loads((tmp_path / "opt" / "data.json").read_text())
    assert d["kind"] == "optimization" and d["optimization"]["success"]
    page = parse(path)
    assert len(page.spans) > 20
    for sp in page.spans:
        assert sp["text"] == expected_text(lookup(d, sp["key"]), sp["fmt"]), sp
    assert {f["name"] for f in d["figures"]} == {"optimization", "certificate"}
    for img in page.imgs:
        assert base64.b64decode(img["src"].split(",", 1)[1])[:8] == PNG_MAGIC
    assert optimization_report(res, tmp_path / "opt2").exists()


PROBLEM = """
name = "quick superharmonic problem"
[base]
S = 0.5
xi = 0.01
mu2 = 0.02
[variables]
S = [0.0, 1.0]
[objective]
type = "superharmonic_amplitude"
order = 2
omega = 0.5
[[constraints]]
type = "floquet_margin"
omega = [0.3, 0.6]
rho_max = 0.98
samples = 4
[report]
response = {omega = [0.3, 2.6]}
"""


@pytest.mark.slow
def test_report_of_a_problem_file(tmp_path, capsys):
    f = tmp_path / "problem.toml"
    f.write_text(PROBLEM)
    out = tmp_path / "rep"
    rc = cli.main(["report", str(f), "--out", str(out), "--quick"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert "report written" in cap.out
    d = json.loads((out / "data.json").read_text())
    assert d["optimization"]["name"] == "quick superharmonic problem"
    assert d["optimization"]["objective_type"] == "superharmonic_amplitude"
    assert d["design"]["si"] is None and d["response"]["omega_range"] == [0.3, 2.6]
    assert d["provenance"]["source"] == str(f)
    assert 0.0 < d["optimization"]["design"]["S"] < 0.5
    page = parse(out / "index.html")
    for sp in page.spans:
        assert sp["text"] == expected_text(lookup(d, sp["key"]), sp["fmt"]), sp


@pytest.mark.parametrize("content, what", [
    ("[nonsense]\nx = 1\n", "nonsense"),
    ("[rod]\nL = 0.5\n", "r"),
    ("this is not toml", "valid TOML"),
])
def test_report_bad_files(tmp_path, capsys, content, what):
    f = tmp_path / "bad.toml"
    f.write_text(content)
    rc = cli.main(["report", str(f), "--out", str(tmp_path / "rep"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and what in err and err.count("\n") == 1
    assert not (tmp_path / "rep").exists()


def test_reproduce_lists_the_studies(capsys):
    assert cli.main(["reproduce"]) == 0
    out = capsys.readouterr().out
    assert "table_6_2" in out
    try:
        cli.main(["reproduce", "no_such_study"])
    except SystemExit as exc:  # pragma: no cover - argparse path
        rc = exc.code
    else:
        rc = 2
    assert rc == 2


def test_tongue_command(capsys):
    rc = cli.main(["tongue", "--case", "5", "--range", "0", "0.03", "--json", "-"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    t = d["tongue"]
    assert t["parameter"] == "xi" and t["kind"] == "PD"
    assert d["instability"]["pd1"]["omega"] == pytest.approx(1.8297367, abs=1e-6)
    # the located tip is the onset of the instability: just below it no interval, just above one
    tip = t["tip"]
    assert tip["located"] and tip["value"] <= min(t["values"]) + 1e-15
    assert tip["value"] == pytest.approx(0.00202616383, abs=1e-10)
    below = cs.instability_width(cs.case(5).replace(xi=tip["value"] * (1 - 1e-4)), near=tip["omega"])
    above = cs.instability_width(cs.case(5).replace(xi=tip["value"] * (1 + 1e-4)), near=tip["omega"])
    assert below.width == 0.0 and above.width > 0.0


# ---------------------------------------------------------------------------
# a real browser
# ---------------------------------------------------------------------------

def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    for path in ("/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"):
        if Path(path).exists():
            return path
    return None


CHROMIUM = _chromium()
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium; CI installs it)")


def _browser(html_path: Path, profile: Path, *extra: str) -> subprocess.CompletedProcess:
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
           "--virtual-time-budget=10000", *extra, html_path.absolute().as_uri()]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)


@needs_chromium
def test_headless_chromium_renders_every_image(report_dir, page, tmp_path):
    shot = tmp_path / "shot.png"
    r = _browser(report_dir / "index.html", tmp_path / "profile1", f"--screenshot={shot}",
                 "--window-size=1200,4000")
    assert r.returncode == 0, r.stderr[-2000:]
    assert shot.read_bytes()[:8] == PNG_MAGIC and shot.stat().st_size > 50_000
    r = _browser(report_dir / "index.html", tmp_path / "profile2", "--dump-dom")
    assert r.returncode == 0, r.stderr[-2000:]
    body = re.search(r"<body[^>]*>", r.stdout)
    assert body, r.stdout[:500]
    assert 'data-images-loaded="all"' in body.group(0), body.group(0)
    n = int(re.search(r'data-images-ok="(\d+)"', body.group(0)).group(1))
    assert n == len(page.imgs) >= len(REQUIRED_FIGURES)


@needs_chromium
def test_headless_chromium_detects_a_broken_image(tmp_path):
    # the check itself: a page with one image that cannot decode reports "missing"
    bad = _html.figure("bad", b"not a png", "broken", "broken")
    text = _html.page("t", "t", bad, [])
    f = tmp_path / "bad.html"
    f.write_text(text, encoding="utf-8")
    r = _browser(f, tmp_path / "profile", "--dump-dom")
    assert r.returncode == 0
    assert 'data-images-loaded="missing"' in re.search(r"<body[^>]*>", r.stdout).group(0)


# ---------------------------------------------------------------------------
# issue 14: a rod that is not the default, the verdict, bands, bounds, problem reports
# ---------------------------------------------------------------------------

#: The rod of examples/band_design.toml: 0.25 m, 20 mm x 4 mm, 12.5 mm crank, 78.5 g slider.
OTHER_ROD = SMALL_ROD


def _page_text(path: Path) -> str:
    """The page's visible text (tags stripped, entities decoded, whitespace joined)."""
    import html as _h

    text = re.sub(r"<(script|style)[^>]*>.*?</\1>", " ", path.read_text(encoding="utf-8"), flags=re.S)
    return " ".join(_h.unescape(re.sub(r"<[^>]+>", " ", text)).split())


@pytest.fixture(scope="module")
def other(tmp_path_factory):
    res = run_study({"rod": OTHER_ROD, "variant": "printed", "optimization": False,
                     "response": {"pd_branches": False}}, quick=True, progress=False)
    out = tmp_path_factory.mktemp("other") / "report"
    write_report(res, out)
    data = json.loads((out / "data.json").read_text(encoding="utf-8"))
    return res, data, out


def test_the_page_describes_the_users_rod_from_its_numbers(other):
    res, data, out = other
    text = _page_text(out / "index.html")
    for want in ("0.25 m rod, 12.5 mm crank, 78.5 g slider", "0.25 m between the pins",
                 "crank radius 12.5 mm", "slider 78.5 g", "mu_c = 8.9e+06 Pa s"):
        assert want in text, want
    # nothing of the default rod (0.5 m, 5 mm crank, 157 g slider, 3.56e7 Pa s); this rod's own
    # mass is 157 g, so the slider is what must not be
    for unwanted in (r"(?<![\d.])0\.5 m\b", r"slider 157 g", r"157 g slider", r"(?<![\d.])5 mm crank",
                     r"3\.56e\+?07"):
        assert not re.search(unwanted, text), unwanted
    assert data["design"]["si"]["L"] == 0.25 and data["design"]["si"]["m_slider_g"] == pytest.approx(78.5)
    for sp in parse(out / "index.html").spans:
        assert sp["text"] == expected_text(lookup(data, sp["key"]), sp["fmt"]), sp


def test_unstable_bands_end_at_the_located_special_points(other, data):
    for d in (other[1], data):                           # this rod and the default one
        located = {(p["label"], p["omega"]) for p in d["response"]["special_points"]}
        ends = [e for b in d["response"]["unstable_intervals"] for e in (b["from"], b["to"])]
        assert ends
        for e in ends:
            if e["located"]:
                assert (e["label"], e["omega"]) in located, e        # the located value itself, exactly
        # every located end of a speed to avoid is a located point of the response or of the
        # instability interval, to the last digit (not a continuation point near it)
        exact = {p["omega"] for p in d["response"]["special_points"]}
        exact |= {d["instability"][k]["omega"] for k in ("pd1", "pd2") if d["instability"].get(k)}
        for row in d["speeds_to_avoid"]["rows"]:
            for end in ("from", "to"):
                if row[f"relation_{end}"] == "=" and not row["kind"].startswith("H"):
                    assert row[f"omega_{end}"] in exact, row
    pts = {p["label"]: p for p in data["response"]["special_points"]}
    band = next(b for b in data["response"]["unstable_intervals"] if b["kinds"] == "PD-PD")
    assert band["from"]["rpm"] == pts["PD1"]["rpm"] and band["to"]["rpm"] == pts["PD2"]["rpm"]


def test_an_incomplete_interval_is_shown_as_a_bound(other):
    res, data, out = other
    iv = data["instability"]
    assert iv["status"] == "bound" and iv["pd2"] is None and iv["complete"] is False
    b = iv["bounds"][0]
    sc = res.objects["scales"]
    assert b["end"] == "PD2" and b["relation"] == ">" and b["omega"] == iv["omega_range"][1]
    assert b["rpm"] == pytest.approx(sc.rpm_from_omega(b["omega"]), rel=1e-12)
    text = _page_text(out / "index.html")
    assert f"PD2 (beyond the search range) > {b['omega']:.7f} > {b['rpm']:.1f}" in text
    assert "width (a lower bound) ≥" in text
    # on the response range too: the band from PD1 runs past Omega = 3 (27018 rpm)
    band = next(x for x in data["response"]["unstable_intervals"] if x["from"]["label"] == "PD1")
    assert not band["complete"] and band["to"]["relation"] == ">"
    assert band["to"]["rpm"] == pytest.approx(sc.rpm_from_omega(3.0), rel=1e-12)
    assert f"> {band['to']['rpm']:.0f} rpm" in text


def test_verdict_margins_are_the_distances_to_the_speeds_to_avoid(data):
    v = data["verdict"]
    op = data["operating"]
    assert v["available"] and v["status"] in ("ok", "caution", "not ok")
    assert v["rpm"] == op["rpm"] and v["amplitude_mm"] == op["amplitude_mm"]
    assert v["stress"]["bending_mpa"] == op["stress"]["bending_mpa"]
    pts = {p["label"]: p for p in data["response"]["special_points"]}
    fold = v["nearest"]["fold_region"]
    # 3000 rpm lies above the fold region LP2-LP1: its nearer end is LP1
    assert fold["side"] == "below" and fold["edge_rpm"] == pts["LP1"]["rpm"]
    assert fold["margin_rpm"] == pytest.approx(pts["LP1"]["rpm"] - op["rpm"], rel=1e-12)
    assert fold["margin_percent"] == pytest.approx(100 * (pts["LP1"]["omega"] - op["omega"]) / op["omega"],
                                                   rel=1e-12)
    inst = v["nearest"]["instability"]
    assert inst["side"] == "above" and inst["edge_rpm"] == pts["PD1"]["rpm"]
    # a fold region below the operating speed: run-up and coast-down jumps at its two folds
    jumps = {j["at"]: j for a in v["runup_advice"] for j in a["jumps"]}
    assert jumps["LP1"]["sweep"] == "run-up" and jumps["LP2"]["sweep"] == "coast-down"
    assert jumps["LP2"]["amplitude"] == pts["LP2"]["amplitude"]


def test_tongue_shading_follows_the_curve_and_the_bounds(other):
    """The tongue of the 0.25 m rod leaves through both Omega bounds; its shading must hold the
    parametrically unstable points (a real multiplier below -1) and none of the stable ones,
    checked by fresh periodic orbits (Omega 2, xi 0.06 is one the straight chord drew stable)."""
    from matplotlib.path import Path as MPath

    from cranksynth.plotting import tongue_polygon

    res, data, _ = other
    t, iv = data["tongue"], data["instability"]
    assert t["stop_reason"].count("left the range at omega") == 2
    inside = (iv["pd1"]["omega"] + 0.3, t["design_value"])
    poly = MPath(tongue_polygon(t["omega"], t["values"], (*t["omega_bounds"], *t["bounds"]), inside))
    d = res.objects["design"]
    for w, xi in [(2.0, 0.06), (2.8, 0.12), (1.3, 0.12), (2.0, 0.001), (1.3, 0.02), (2.9, 0.01), (1.6, 0.06)]:
        mu = cs.periodic_orbit(d.replace(xi=xi), w).multipliers
        unstable = any(abs(m.imag) < 1e-9 and m.real < -1.0 for m in mu)
        assert poly.contains_point((w, xi)) == unstable, (w, xi, mu)


ROD_PROBLEM = f"""
name = "2nd harmonic of the 0.25 m rod"
[rod]
{SMALL_ROD_TOML}[variables]
S = [0.0, 1.0]
[objective]
type = "superharmonic_amplitude"
order = 2
omega = 0.5
[[constraints]]
type = "floquet_margin"
omega = [0.4, 0.6]
rho_max = 0.98
samples = 4
"""


@pytest.mark.slow
def test_a_problem_report_analyses_the_optimum_over_its_band(tmp_path, capsys):
    f = tmp_path / "problem.toml"
    f.write_text(ROD_PROBLEM)
    out = tmp_path / "rep"
    rc = cli.main(["report", str(f), "--out", str(out), "--quick", "--quiet"])
    assert rc == 0, capsys.readouterr().err
    d = json.loads((out / "data.json").read_text())
    assert d["subject"] == "optimum" and d["response"]["omega_range"] == [0.4, 0.6]
    opt = d["optimization"]
    assert opt["method"] == "multistart" and opt["success"]
    assert d["design"]["dimensionless"]["S"] == pytest.approx(opt["design"]["S"], rel=1e-12)
    # the page's rod is the optimum's hardware: its slider mass is S rho A L
    m = OTHER_ROD["rho"] * OTHER_ROD["A"] * OTHER_ROD["L"]
    assert d["design"]["si"]["m_slider"] == pytest.approx(opt["design"]["S"] * m, rel=1e-12)
    assert d["comparison"]["start"]["si"]["m_slider"] == pytest.approx(0.0785, rel=1e-12)
    assert d["comparison"]["optimum"]["design"]["S"] == opt["design"]["S"]
    cert = opt["certificate"]
    assert cert["certified"] and cert["omega"] == [0.4, 0.6] and cert["operating_inside"] is True
    assert cert["rpm"][0] == pytest.approx(d["comparison"]["rpm_range"][0], rel=1e-12)
    page = parse(out / "index.html")
    for sp in page.spans:
        assert sp["text"] == expected_text(lookup(d, sp["key"]), sp["fmt"]), sp
    assert "The operating speed" in _page_text(out / "index.html")


@pytest.mark.slow
@needs_chromium
def test_headless_chromium_screenshot_shows_the_verdict_first(other, tmp_path):
    """A screenshot of the top of the page: the verdict's status badge (green OK, amber
    CAUTION or red NOT OK) is drawn there, above the design tables."""
    import matplotlib.image

    _, data, out = other
    shot = tmp_path / "top.png"
    r = _browser(out / "index.html", tmp_path / "profile", f"--screenshot={shot}", "--window-size=1280,900")
    assert r.returncode == 0, r.stderr[-2000:]
    img = matplotlib.image.imread(shot)[:, :, :3]
    badge = {"ok": (0x1b, 0x7f, 0x3b), "caution": (0xb2, 0x6a, 0x00), "not ok": (0xc6, 0x28, 0x28)}
    want = np.array(badge[data["verdict"]["status"]]) / 255.0
    hits = np.all(np.abs(img - want) < 0.03, axis=2)
    rows = np.flatnonzero(hits.any(axis=1))
    assert hits.sum() > 150, "no verdict badge in the first 900 px"
    assert rows.min() < 450                                  # near the top, under the title


@pytest.mark.slow
def test_verdict_is_not_ok_inside_the_instability_interval(tmp_path):
    """4500 rpm lies between PD1 (4119.7 rpm) and PD2 (5013.4 rpm) of the default rod (printed): the
    periodic response there is unstable and the verdict says so, naming the interval."""
    res = run_study({"operating": {"rpm": 4500.0}, "variant": "printed", "optimization": False,
                     "response": {"pd_branches": False}}, quick=True, progress=False)
    v = res.data["verdict"]
    assert v["status"] == "not ok" and v["stable"] is False
    assert any("unstable" in r for r in v["reasons"]) and any("PD1 to PD2" in r for r in v["reasons"])
    inst = v["nearest"]["instability"]
    assert inst["side"] == "inside" and inst["margin_rpm"] == 0.0
    out = tmp_path / "rep"
    write_report(res, out)
    d = json.loads((out / "data.json").read_text())
    page = parse(out / "index.html")
    loose = re.compile(r"(?<![\w^.])[-+]?\d+(\.\d+)?([eE][-+]?\d+)?(?![\w])")
    assert not [c for c in page.cells if loose.search(c)]
    for sp in page.spans:
        assert sp["text"] == expected_text(lookup(d, sp["key"]), sp["fmt"]), sp
