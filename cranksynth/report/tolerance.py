"""The report page of a tolerance study: histograms, violation probabilities, influences.

:func:`tolerance_report` writes a directory (``index.html``, ``data.json``,
``fig_*.png``), whole or not at all (:func:`cranksynth._util.outdir.write_directory`).
Every number on the page is read from ``data.json`` (the study's
:meth:`~cranksynth.analysis.sweep.ToleranceStudy.as_dict`, NaN written as null), in SI
units for a physical rod.  :func:`tolerance_section` is the page's body, for
embedding the study in another report.
"""

from __future__ import annotations

import importlib
import io
import json
import math
import os
from pathlib import Path

import numpy as np

from cranksynth import plotting  # noqa: F401  (selects the Agg backend before pyplot is imported)
from cranksynth._util import outdir
from cranksynth._util.data import to_data
from cranksynth.report._html import Renderer, esc, figure, page, table

plt = getattr(plotting, "plt", None) or importlib.import_module("matplotlib.pyplot")

__all__ = ["render_tolerance", "tolerance_figures", "tolerance_report", "tolerance_section"]

DPI = 110

GROUP_TITLES = {"instability": "Parametric instability interval",
                "response": "Response at the operating speed", "superharmonic": "Superharmonic peaks"}


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    plt.close(fig)
    return buf.getvalue()


def _histogram_panel(ax, study, q) -> None:
    """One quantity's histogram of the samples, with its nominal value and its limits."""
    x = study.values(q.name)
    x = x[np.isfinite(x)]
    if x.size:
        ax.hist(x, bins=min(60, max(10, int(math.sqrt(x.size)))), color="tab:blue", alpha=0.75)
    nom = study.nominal_value(q.name)
    if math.isfinite(nom):
        ax.axvline(nom, color="k", lw=1.0, ls="--", label="nominal")
    for lim in study.limits:
        if lim.quantity == q.name:
            ax.axvline(lim.value, color="tab:red", lw=1.4, label=f"limit {lim.op} {lim.value:g}")
    ax.set_xlabel(f"{q.name} [{q.unit}]" if q.unit else q.name, fontsize=8)
    ax.set_ylabel("samples", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 5), useOffset=False)
    if not x.size:
        ax.text(0.5, 0.5, "not found in the\nsearched window", transform=ax.transAxes,
                ha="center", va="center", fontsize=8)
    if ax.get_legend_handles_labels()[0]:       # a panel without a nominal or a limit has none
        ax.legend(fontsize=6, loc="upper right")


def _group_figure(study, group: str, qs: list) -> bytes:
    """The PNG of one group's histograms, three panels a row."""
    ncol = min(3, len(qs))
    nrow = math.ceil(len(qs) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 2.8 * nrow), squeeze=False)
    for ax, q in zip(axes.ravel(), qs, strict=False):
        _histogram_panel(ax, study, q)
    for ax in axes.ravel()[len(qs):]:
        ax.set_visible(False)
    fig.suptitle(GROUP_TITLES.get(group, group), fontsize=10)
    fig.tight_layout()
    return _png(fig)


def _influence_figure(study, rows: list) -> bytes:
    """The PNG of each tolerance's share of each quantity's first-order variance (``rows``:
    (quantity, its influence rows))."""
    names = [t.name for t in study.tolerances]
    fig, ax = plt.subplots(figsize=(7.2, 0.45 * len(rows) + 1.2))
    left = np.zeros(len(rows))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, tname in enumerate(names):
        share = np.array([next(r["share"] for r in infl if r["tolerance"] == tname) for _, infl in rows])
        ax.barh(range(len(rows)), share, left=left, color=colors[j % len(colors)], label=tname)
        left += share
    ax.set_yticks(range(len(rows)), [n for n, _ in rows], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel("share of the first-order variance (exact sensitivities x tolerance std)", fontsize=8)
    ax.legend(fontsize=7, ncol=len(names), loc="lower center", bbox_to_anchor=(0.5, 1.0))
    fig.tight_layout()
    return _png(fig)


def tolerance_figures(study) -> dict[str, bytes]:
    """PNG figures of a study: one histogram panel per quantity, grouped, and the
    influences (each tolerance's share of each quantity's first-order variance)."""
    figs = {}
    cat = study.catalog
    for group in study.groups:
        qs = [q for q in cat if q.group == group]
        if qs:
            figs[f"hist_{group}"] = _group_figure(study, group, qs)
    # only where the linear picture holds (ToleranceStudy.linear_check)
    rows = [(q.name, study.influence(q.name)) for q in cat if study.most_influential(q.name)]
    if rows:
        figs["influence"] = _influence_figure(study, rows)
    return figs


def _tolerance_rows(r: Renderer) -> list[list[str]]:
    rows = []
    for i, t in enumerate(r.get("tolerances") or []):
        k = f"tolerances.{i}"
        unit = esc(t.get("shown_unit") or "")
        rows.append([f"<code>{esc(t['name'])}</code>", f"<code>{esc(t['parameter'])}</code>",
                     r.num(f"{k}.nominal_shown", ".6g", unit), r.num(f"{k}.tolerance_shown", ".4g", unit),
                     r.num(f"{k}.relative", ".3%"), r.num(f"{k}.std", ".4g", esc(t.get("unit") or ""))])
    return rows


def _quantity_rows(r: Renderer, data: dict) -> tuple[list[list[str]], list[str]]:
    """The quantities table's rows and its notes: quantities not found in their window,
    deflections beyond the model's validity, influences the samples do not bear out."""
    rows, notes = [], []
    for i, q in enumerate(data["quantities"]):
        k = f"quantities.{i}"
        chk = q.get("linear_check")
        if q.get("most_influential"):
            most = (f"{r.text(k + '.most_influential')} ({r.num(k + '.influence.0.share', '.0%')}, "
                    f"R<sup>2</sup> {r.num(k + '.linear_check.r2', '.3f')})")
        elif chk and not chk["meaningful"]:
            most = "not reported: " + r.text(k + ".linear_check.reason")
        else:
            most = "&ndash;"
        if q.get("not_found") and not (q["stats"] or {}).get("n"):
            rows.append([f"<code>{esc(q['name'])}</code>", esc(q["unit"]), r.text(k + ".not_found"),
                         *[""] * 7])
        else:
            rows.append([f"<code>{esc(q['name'])}</code>", esc(q["unit"]), r.num(k + ".nominal", ".6g"),
                         r.num(k + ".stats.mean", ".6g"), r.num(k + ".stats.std", ".3g"),
                         r.num(k + ".stats.p1", ".6g"), r.num(k + ".stats.p50", ".6g"),
                         r.num(k + ".stats.p99", ".6g"), r.num(k + ".linear_std", ".3g"), most])
            if q.get("not_found"):
                notes.append(f"<code>{esc(q['name'])}</code>: {r.text(k + '.not_found')} (left out of its "
                             "statistics).")
        if q.get("beyond_validity"):
            notes.append(f'<span class="bad"><code>{esc(q["name"])}</code> is beyond the model\'s validity '
                         f"bound {r.num(k + '.validity_bound', '.3g', esc(q['unit']))} in "
                         f"{r.num(k + '.beyond_validity', 'd')} samples</span>: the model does not describe "
                         "that deflection.")
    return rows, notes


def _search_items(r: Renderer, data: dict, si: bool) -> list[str]:
    """One list item per searched (or not searched) resonance, in rpm for a physical rod."""
    out = []
    for i, x in enumerate(data.get("searches") or []):
        k = f"searches.{i}"
        at = r.num(k + ".rpm", ".6g", "rpm") if si else "Omega " + r.num(k + ".omega", ".6g")
        if not x["searched"]:
            out.append(f"<li>The {esc(x['name'])} at {at} is far above the operating speed "
                       f"({r.num(k + '.ratio', '.3g')} times): not searched.</li>")
            continue
        w = (f"{r.num(k + '.window_rpm.0', '.6g')}..{r.num(k + '.window_rpm.1', '.6g', 'rpm')}" if si else
             f"Omega {r.num(k + '.window.0', '.6g')}..{r.num(k + '.window.1', '.6g')}")
        how = ("the band given" if x["given"] and x["key"] != "parametric" else
               f"+-{r.num(k + '.margin', '.0%')} around " + ("the given near" if x["given"] else "it"))
        out.append(f"<li>The {esc(x['name'])} at {at}: searched in {w} ({how}).</li>")
    return out


def _summary_section(r: Renderer, data: dict) -> str:
    """The samples, the operating speed, the searched resonances, the rod and the tolerances."""
    si = r.has("physical")
    dist = "uniform in nominal +- tolerance" if data["distribution"] == "uniform" else \
        f"normal, standard deviation = tolerance, truncated at +- {r.num('truncate', 'g')} std"
    out = [f'<section id="summary"><h2>Samples</h2><p>{r.num("n", "d")} designs drawn ({esc(dist)}, seed '
           f'{r.num("seed", "d")}); {r.num("failed", "d")} could not be computed. Nominal design: '
           + ", ".join(f"{esc(k)} = {r.num('design.' + k, '.6g')}" for k, v in data["design"].items()
                       if isinstance(v, (int, float)) and not isinstance(v, bool)) + ".</p>"]
    if r.has("operating"):
        out.append("<p>Operating speed: " + (f"{r.num('operating.rpm', '.6g', 'rpm')} (" if si else "")
                   + f"Omega = {r.num('operating.omega', '.6g')}" + (")" if si else "") + ".</p>")
    searches = _search_items(r, data, si)
    if searches:
        out.append("<p>Where the resonances are searched (the windows of the report's speed rule, "
                   "cranksynth.rod.ranges: each resonance at its multiple of the rod's first natural "
                   "frequency at rest, with its margin; one more than " + r.num("resonance_factor", "g")
                   + " times the operating speed is not searched):</p><ul>" + "".join(searches) + "</ul>")
    if si:
        kappa = ("theta_x, the distributed rod's rotation field" if data["physical"].get("distributed")
                 else "kappa, the curvature of the whole deflected shape")
        stress = ("stresses of each orbit at the operating speed (cranksynth.peak_stress): bending E c "
                  f"|{kappa.split(',')[0]}| / L ({kappa}), its peak over span and period, and the combined "
                  "axial + bending stress at the outer fibre")
        out.append(f"<p>Rod: L = {r.num('physical.si.L', '.4g', 'm')}, first flexural frequency "
                   f"{r.num('physical.omega_1t', '.6g', 'rad/s')} (Omega = 1 is "
                   f"{r.num('physical.rpm_per_omega', '.6g', 'rpm')}); {esc(stress)}, with c = "
                   f"{r.num('physical.c', '.4g', 'm')}.</p>")
    out.append(table(["tolerance", "varies", "nominal", "tolerance", "relative", "std"],
                     _tolerance_rows(r), {2, 3, 4, 5}) + "</section>")
    return "".join(out)


def _limits_section(r: Renderer, data: dict) -> str:
    """Each limit's probability of violation (empty without limits)."""
    if not data.get("limits"):
        return ""
    rows = []
    for i, _ in enumerate(data["limits"]):
        k = f"limits.{i}"
        rows.append([f"<code>{r.text(k + '.limit.text')}</code>", r.num(k + ".p", ".4g"),
                     f"{r.num(k + '.lo', '.4g')} to {r.num(k + '.hi', '.4g')}",
                     f"{r.num(k + '.violations', 'd')} of {r.num(k + '.n', 'd')}",
                     r.num(k + ".failed", "d"), r.num(k + ".p_if_failed_violate", ".4g")])
    return ('<section id="limits"><h2>Limits</h2>'
            + table(["limit", "P(violation)", "95 % interval (Wilson score)", "violations",
                     "failed samples", "P if every failed sample violated"], rows, {1, 2, 3, 4, 5})
            + "<p>A quantity that does not exist for a sample (no instability interval, so no "
              "<code>pd1</code>) satisfies its limit.</p></section>")


def _quantities_section(r: Renderer, data: dict, figs: dict[str, bytes]) -> str:
    """The quantities' statistics with their notes, and each group's histograms."""
    rows, notes = _quantity_rows(r, data)
    out = ['<section id="quantities"><h2>Quantities</h2>'
           + table(["quantity", "unit", "nominal", "mean", "std", "1 %", "median", "99 %",
                    "first-order std", "most influential"], rows, set(range(2, 9)))
           + "".join(f"<p>{n}</p>" for n in notes)
           + "<p>First-order std: the root sum of squares of |dq/dx| std_x over the tolerances, from "
             "the exact sensitivities at the nominal design; close to the sample std where the "
             "quantity is nearly linear over the tolerances. The most influential tolerance is "
             f"given where the samples' linear fit has R<sup>2</sup> >= {r.num('r2_min', 'g')} and "
             "its slopes agree in sign with the exact ones.</p>"]
    for group in data["groups"]:
        name = f"hist_{group}"
        if name in figs:
            cap = (f"<b>{esc(GROUP_TITLES.get(group, group))}.</b> Histograms of the samples; dashed: the "
                   "nominal design; red: limits.")
            out.append(figure(name, figs[name], cap, f"histograms {group}"))
    out.append("</section>")
    return "".join(out)


def _influence_block(r: Renderer, i: int, q: dict) -> str:
    """One quantity's exact and fitted sensitivities, and each tolerance's effect."""
    k = f"quantities.{i}"
    rows = []
    for j, row in enumerate(q["influence"]):
        kk = f"{k}.influence.{j}"
        per = esc(row["unit"])
        rows.append([f"<code>{esc(row['tolerance'])}</code>", r.num(kk + ".sensitivity", ".5g", per),
                     r.num(f"{k}.regression.slopes.{row['tolerance']}", ".5g", per),
                     r.num(kk + ".std", ".4g", esc(row["std_unit"])),
                     r.num(kk + ".effect", ".4g", esc(q["unit"])), r.num(kk + ".share", ".1%")])
    return (f"<h3><code>{esc(q['name'])}</code> ({esc(q['label'])})</h3>"
            + table(["tolerance x", "dq/dx exact", "dq/dx fitted to the samples", "std_x",
                     "|dq/dx| std_x", "share"], rows, {1, 2, 3, 4, 5})
            + f"<p>Linear fit R<sup>2</sup> = {r.num(k + '.regression.r2', '.5f')}.</p>")


def _influence_section(r: Renderer, data: dict, figs: dict[str, bytes]) -> str:
    """The most influential tolerances of the quantities that have influences (else empty)."""
    blocks = [_influence_block(r, i, q) for i, q in enumerate(data["quantities"]) if q.get("influence")]
    if not blocks:
        return ""
    return ('<section id="influence"><h2>Most influential tolerances</h2><p>Exact sensitivities '
            "(implicit function theorem on the collocation system; envelope theorem at a peak) "
            "times each tolerance's standard deviation, against the slopes of a least-squares fit "
            "of the samples.</p>"
            + (figure("influence", figs["influence"], "<b>Influence.</b> Each tolerance's share of "
                      "each quantity's first-order variance.", "influence") if "influence" in figs
               else "") + "".join(blocks) + "</section>")


def _failures_section(r: Renderer, data: dict) -> str:
    """The samples that could not be computed (empty without failures)."""
    if not data.get("failures"):
        return ""
    rows = [[r.num(f"failures.{i}.index", "d"), r.text(f"failures.{i}.error"),
             r.text(f"failures.{i}.message")] for i, _ in enumerate(data["failures"])]
    return ('<section id="failures"><h2>Failed samples</h2>'
            + table(["sample", "error", "message"], rows) + "</section>")


def _provenance_section(r: Renderer, data: dict) -> str:
    """The provenance record, the timings and the versions."""
    p = "provenance"
    rows = [[esc(k), r.text(f"{p}.{k}") if isinstance(v, str) else r.num(f"{p}.{k}", "d" if isinstance(v, int)
                                                                          else ".3f")]
            for k, v in (data.get("provenance") or {}).items()
            if isinstance(v, (str, int, float)) and not isinstance(v, bool)]
    rows += [[esc(f"{k} [s]"), r.num(f"timings.{k}", ".2f")] for k in (data.get("timings") or {})]
    versions = (data.get("provenance") or {}).get("versions") or {}
    rows += [[esc(k), r.text(f"{p}.versions.{k}")] for k in versions]
    return '<section id="provenance"><h2>Provenance</h2>' + table(["item", "value"], rows) + "</section>"


def tolerance_section(data: dict, figs: dict[str, bytes]) -> str:
    """The HTML of a tolerance study (``data`` as read back from its data.json)."""
    r = Renderer(data)
    return "".join([_summary_section(r, data), _limits_section(r, data), _quantities_section(r, data, figs),
                    _influence_section(r, data, figs), _failures_section(r, data),
                    _provenance_section(r, data)])


def render_tolerance(data: dict, figs: dict[str, bytes]) -> str:
    """index.html of a tolerance study."""
    nav = [("summary", "Samples"), ("limits", "Limits"), ("quantities", "Quantities"),
           ("influence", "Influence"), ("provenance", "Provenance")]
    title = f"Tolerance study: {data['n']} samples"
    return page(title, esc(title), tolerance_section(data, figs), nav)


def tolerance_report(study, out: str | os.PathLike, force: bool = False) -> Path:
    """Write the report page of a :class:`~cranksynth.analysis.sweep.ToleranceStudy` into ``out``.

    Parameters
    ----------
    study : ToleranceStudy
    out : path
        The directory: new, empty or a previous cranksynth output (replaced
        atomically); anything else is refused unless ``force``
        (:func:`cranksynth._util.outdir.write_directory`).
    force : bool, default False

    Returns
    -------
    Path
        ``out/index.html``.
    """
    outdir.check_output_dir(out, force=force)
    data = json.loads(json.dumps(to_data(study.as_dict()), allow_nan=False))
    figs = tolerance_figures(study)
    data["figures"] = [{"name": n, "file": f"fig_{n}.png"} for n in figs]
    files = {"index.html": render_tolerance(data, figs).encode("utf-8"),
             "data.json": (json.dumps(data, indent=1) + "\n").encode("utf-8")}
    files.update({f"fig_{n}.png": png for n, png in figs.items()})
    return outdir.write_directory(out, files, force=force, kind="tolerance report") / "index.html"
