"""HTML reports with figures and JSON data.

A report is a directory::

    DIR/index.html     self-contained page (figures embedded as data URIs,
                       inline CSS, no external resources: opens offline)
    DIR/fig_*.png      the figures as separate files
    DIR/data.json      every number shown on the page, under the keys the
                       page's <span data-key="..."> elements name (read back into
                       one typed schema per section: cranksynth.report.data)
    DIR/.cranksynth-output.json   the marker: cranksynth's version and the
                       names of the files it wrote

written atomically: everything is built in a temporary directory beside DIR
and then renamed into place, so DIR is either the complete old report or the
complete new one (an existing DIR is replaced only after the new one is
whole; on Linux the two are swapped in one ``renameat2(RENAME_EXCHANGE)``).
An existing DIR is replaced only if it is empty or a previous cranksynth
output (its marker lists every file in it); anything else is refused before
any work, unless ``force=True`` (never the root, home or working directory or
their parents).  See :mod:`cranksynth._util.outdir`.

Public functions: :func:`study_report` (run a study and write its report),
:func:`write_report` (write a computed :class:`~cranksynth.study.StudyResult`),
:func:`optimization_report` (the report of an
:class:`~cranksynth.analysis.design.OptimizationResult`, used by its ``report``
method), :func:`render_study`, :func:`write_directory`.

Examples
--------
>>> from cranksynth.report import study_report
>>> path = study_report("report", quick=True, progress=False)   # doctest: +SKIP
>>> path.name                                                     # doctest: +SKIP
'index.html'
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from cranksynth._util import outdir
from cranksynth.report import sections
from cranksynth.report._html import esc, num, page, table, text
from cranksynth.report.data import Dimensionless, ReportData, from_data
from cranksynth.study import StudyResult, optimization_data, plain, run_study

__all__ = ["optimization_report", "register_section", "render_optimization", "render_study", "sections",
           "study_report", "write_directory", "write_report"]

register_section = sections.register_section


# ---------------------------------------------------------------------------
# atomic directory output (cranksynth._util.outdir)
# ---------------------------------------------------------------------------

def write_directory(out: str | os.PathLike, files: dict[str, bytes], force: bool = False) -> Path:
    """Write ``files`` (name -> bytes) as the report directory ``out``, atomically.

    See :func:`cranksynth._util.outdir.write_directory`: the directory is
    replaced as a whole, and only if it is new, empty or a previous
    cranksynth output (``force=True`` replaces any other directory but the
    root, home or working directory and their parents).

    Raises
    ------
    ParameterError
        ``out`` is refused (a file, a directory holding files cranksynth did
        not write, not writable...).
    """
    return outdir.write_directory(out, files, force=force, kind="report")


def _json_ready(data: dict) -> tuple[dict, bytes]:
    """(data as read back from its JSON, the JSON bytes): the page is rendered
    from exactly the values a reader of data.json gets."""
    text = json.dumps(plain(data), indent=1, allow_nan=False)
    return json.loads(text), text.encode("utf-8")


# ---------------------------------------------------------------------------
# the study report
# ---------------------------------------------------------------------------

def render_study(data: dict, figs: dict[str, bytes]) -> str:
    """index.html of a study (``data`` as read back from data.json): the title and the rod
    described from its own numbers, the notes, then each of :data:`sections.SECTIONS`.

    Raises
    ------
    ParameterError
        A value of ``data`` of the wrong type (:func:`cranksynth.report.data.from_data`).
    """
    d = from_data(data)
    body = [f'<p class="lead">{text(d.description)}</p>']
    if d.user_description is not None and d.user_description.value is not None:
        body.append(f'<p class="lead">{text(d.user_description)}</p>')
    for note in d.notes:
        body.append(f'<div class="note">{text(note)}</div>')
    nav = []
    for anchor, title, render in sections.SECTIONS:
        html_ = render(d, figs)
        if not html_:
            continue
        nav.append((anchor, title))
        body.append(f'<section id="{anchor}"><h2>{esc(title)}</h2>{html_}</section>')
    body.append(_files(d))
    return page(str(data.get("title", "cranksynth report")), text(d.title), "".join(body), nav)


def _files(d: ReportData) -> str:
    """The list of the figure files beside the page."""
    files = "".join(f"<li><code>{text(f.file)}</code></li>" for f in d.figures)
    return f"<h3>Files</h3><p>Beside this page: <code>data.json</code> and</p><ul>{files}</ul>"


def _make_figures(data: dict, objects: dict, table_: dict, jobs: int | None = None) -> dict[str, bytes]:
    """The figures of ``table_`` as PNG bytes, in its order: on two processes
    (:func:`cranksynth.study.runner.study_jobs` of ``jobs``) every other one drawn in a forked
    one (:mod:`cranksynth._util.forked`; the same bytes)."""
    from cranksynth._util import forked
    from cranksynth.core._compile import idle
    from cranksynth.study.runner import study_jobs

    names = list(table_)
    if study_jobs(jobs) == 1 or len(names) < 4 or not idle():
        return _draw_figures(data, objects, table_)
    there = forked.start(_draw_figures, data, objects, {n: table_[n] for n in names[1::2]})
    drawn = _draw_figures(data, objects, {n: table_[n] for n in names[0::2]})
    drawn.update(there.result())
    return {n: drawn[n] for n in names if n in drawn}


def _draw_figures(data: dict, objects: dict, table_: dict) -> dict[str, bytes]:
    from cranksynth.report._figures import DPI, plt, png_bytes

    out = {}
    for name, fn in table_.items():
        # drawn at the resolution they are saved at: the layout's text measurements are then
        # the saved drawing's own (one renderer, its text cache), not a second set at 100 dpi
        with plt.rc_context({"figure.dpi": DPI}):
            fig = fn(data, objects)
            if fig is not None:
                out[name] = png_bytes(fig)
    return out


def write_report(result: StudyResult, out: str | os.PathLike, force: bool = False,
                 jobs: int | None = None) -> Path:
    """Write the report of a computed study into the directory ``out``.

    Parameters
    ----------
    result : StudyResult
    out : path
        The report directory: new, empty or a previous cranksynth output
        (replaced atomically); see :func:`write_directory`.
    force : bool, default False
        Replace a directory holding files cranksynth did not write.
    jobs : {1, 2} or None
        Processes the figures are drawn on, as for :func:`~cranksynth.study.run_study`
        (None: 2 where two CPUs are available; the same bytes either way).

    Returns
    -------
    Path
        ``out/index.html``.

    Raises
    ------
    ParameterError
        ``out`` is refused (checked before the figures are drawn).
    """
    from cranksynth.report._figures import STUDY_FIGURES
    from cranksynth.study.runner import study_jobs

    outdir.check_output_dir(out, force=force)
    study_jobs(jobs)                    # a bad jobs is refused before the figures are drawn
    t0 = time.perf_counter()
    data = dict(result.data)
    figs = _make_figures(data, result.objects, STUDY_FIGURES, jobs)
    data["figures"] = [{"name": n, "file": f"fig_{n}.png"} for n in figs]
    prov = dict(data.get("provenance") or {})
    prov.setdefault("timings", {})["figures"] = time.perf_counter() - t0
    data["provenance"] = prov
    data, blob = _json_ready(data)
    html_text = render_study(data, figs)
    files = {"index.html": html_text.encode("utf-8"), "data.json": blob}
    files.update({f"fig_{n}.png": png for n, png in figs.items()})
    return write_directory(out, files, force=force) / "index.html"


def study_report(out: str | os.PathLike, spec: dict | None = None, quick: bool = False,
                 progress: bool = True, problem=None, source: str = "default study",
                 force: bool = False, jobs: int | None = None) -> Path:
    """Run a study (:func:`cranksynth.study.run_study`) and write its report.

    Parameters
    ----------
    out : path
        The report directory (replaced atomically if it exists; checked
        before the study runs, see :func:`write_directory`).
    spec, quick, progress, problem, source, jobs
        As for :func:`~cranksynth.study.run_study` (``jobs`` also for the figures).
    force : bool, default False
        Replace a directory holding files cranksynth did not write.

    Returns
    -------
    Path
        ``out/index.html``.
    """
    outdir.check_output_dir(out, force=force)
    res = run_study(spec, quick=quick, progress=progress, problem=problem, source=source, jobs=jobs)
    return write_report(res, out, force=force, jobs=jobs)


# ---------------------------------------------------------------------------
# the optimization report
# ---------------------------------------------------------------------------

def render_optimization(data: dict, figs: dict[str, bytes]) -> str:
    """index.html of an optimization result (``data`` as read back from data.json).

    Raises
    ------
    ParameterError
        A value of ``data`` of the wrong type (:func:`cranksynth.report.data.from_data`).
    """
    d = from_data(data)
    body = [f'<div class="note">{text(note)}</div>' for note in d.notes]
    nav = [("design", "Base design"), ("optimization", "Optimization"), ("provenance", "Provenance")]
    base, opt = d.base or Dimensionless(), d.optimization.design or Dimensionless()
    rows = [[f"<code>{k}</code>", num(getattr(base, k), ".6g"), num(getattr(opt, k), ".6g")]
            for k in ("S", "xi", "mu2", "mu3", "mu4")]
    parts = {"design": table(["parameter", "base (start)", "optimized"], rows, {1, 2}),
             "optimization": sections.optimization_body(d, figs),
             "provenance": sections.section_provenance(d.provenance)}
    for key, t in nav:
        body.append(f'<section id="{key}"><h2>{esc(t)}</h2>{parts[key]}</section>')
    body.append(_files(d))
    return page(str(data.get("title", "optimization report")), text(d.title), "".join(body), nav)


def optimization_report(result, directory: str | os.PathLike, force: bool = False) -> Path:
    """Write the report of an :class:`~cranksynth.analysis.design.OptimizationResult`.

    Writes ``index.html``, ``data.json`` (the result's numbers, and its full
    ``as_dict()`` under ``result``) and the figures (history; certificate if
    there is one) into ``directory``, atomically (see :func:`write_directory`
    for which directories are replaced).

    Parameters
    ----------
    result : OptimizationResult
    directory : path
    force : bool, default False
        Replace a directory holding files cranksynth did not write.

    Returns
    -------
    Path
        ``directory/index.html``.

    Raises
    ------
    ParameterError
        ``directory`` is refused (checked before anything is drawn).
    """
    from cranksynth._util.provenance import provenance
    from cranksynth.report._figures import fig_certificate, fig_optimization

    outdir.check_output_dir(directory, force=force)
    opt = optimization_data(result)
    data = {"schema": "cranksynth.report/1", "kind": "optimization",
            "title": f"Optimization report: {result.problem.name}", "notes": [],
            "base": {k: getattr(result.problem.base, k) for k in ("S", "xi", "mu2", "mu3", "mu4")},
            "optimization": opt, "result": plain(result.as_dict()),
            "provenance": provenance(source="optimization result", command="OptimizationResult.report",
                                     quick=False, timings=dict(result.timings))}
    if not result.ok:
        data["notes"].append(f"The optimization did not succeed: {result.message}")
    figs = _make_figures(data, {}, {"optimization": fig_optimization, "certificate": fig_certificate})
    data["figures"] = [{"name": n, "file": f"fig_{n}.png"} for n in figs]
    data, blob = _json_ready(data)
    files = {"index.html": render_optimization(data, figs).encode("utf-8"), "data.json": blob}
    files.update({f"fig_{n}.png": png for n, png in figs.items()})
    return outdir.write_directory(directory, files, force=force, kind="optimization report") / "index.html"
