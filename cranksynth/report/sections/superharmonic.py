"""The superharmonic resonances: their peaks and tongues.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import Renderer, table
from cranksynth.report.sections.common import failed, fig


def section_superharmonic(r: Renderer, figs: dict) -> str:
    out = [failed(r, "superharmonic")]
    si = r.has("design.scales")
    if r.has("superharmonic.curves"):
        rows = []
        for i, _ in enumerate(r.get("superharmonic.curves")):
            k = f"superharmonic.curves.{i}"
            rows.append(
                [r.num(f"{k}.order", "d"), r.num(f"{k}.omega", ".6g")]
                + ([r.num(f"{k}.rpm", ".1f")] if si else [])
                + [r.num(f"{k}.at_design", ".4e")]
                + ([r.num(f"{k}.at_design_mm", ".4g")] if si else [])
                + [r.num(f"{k}.grid_min_S", ".4g"), r.num(f"{k}.grid_min_amplitude", ".4e")]
            )
        head = (
            ["harmonic k", "Omega"]
            + (["rpm"] if si else [])
            + ["2|c_k| at this design"]
            + (["[mm]"] if si else [])
            + ["S of the smallest on the grid", "smallest 2|c_k|"]
        )
        n_s = len(r.get("superharmonic.S"))
        bounded = ""
        if r.has("superharmonic.bounded") and r.get("superharmonic.n_asked") != n_s:
            bounded = (
                " For the distributed rod at most "
                f"{r.num('superharmonic.bounded.max_points', 'd')} values of S are computed (the study "
                f"asked for {r.num('superharmonic.n_asked', 'd')}); the smallest amplitude below is the "
                "smallest at those values."
            )
        out.append(
            f"<p>The superharmonic resonances: the k-th harmonic of the response at Omega = 1/k, "
            f"against the mass ratio S over a grid of {r.num('superharmonic.n_points', 'd')} values from "
            f"{r.num('superharmonic.S.0', 'g')} to "
            f"{r.num('superharmonic.S.' + str(n_s - 1), 'g')}.{bounded}</p>"
        )
        out.append(table(head, rows, set(range(len(head)))))
        parts = [
            f"order {r.num(f'superharmonic.curves.{i}.order', 'd')} at Omega = "
            f"{r.num(f'superharmonic.curves.{i}.omega', '.4g')}"
            for i, _ in enumerate(r.get("superharmonic.curves"))
        ]
        cap = (
            "<b>Superharmonic amplitudes against the mass ratio.</b> One panel per harmonic ("
            + "; ".join(parts)
            + "), amplitude 2|c_k| on a log scale, from periodic orbits along the S "
            f"grid. The dashed line is this design (S = {r.num('superharmonic.design_S', '.4g')})"
            "; where available, the multiple-scales S that suppresses the superharmonic and the optimized "
            "S are marked."
        )
        out.append(fig(r, figs, "superharmonic", cap, "superharmonic amplitudes against S"))
    out.append(failed(r, "harmonics"))
    if r.has("harmonics.amplitude"):
        peaks = r.get("harmonics.superharmonic_peaks") or []
        rows = []
        for i, _ in enumerate(peaks):
            k = f"harmonics.superharmonic_peaks.{i}"
            rows.append(
                [r.num(f"{k}.order", "d"), r.num(f"{k}.omega", ".5g")]
                + ([r.num(f"{k}.rpm", ".1f")] if si else [])
                + [r.num(f"{k}.amplitude", ".4e")]
                + ([r.num(f"{k}.amplitude_mm", ".4g")] if si else [])
            )
        if rows:
            out.append("<h3>Superharmonic peaks along the run-up</h3>")
            out.append(
                table(
                    ["harmonic k", "Omega of the peak"]
                    + (["rpm"] if si else [])
                    + ["2|c_k|"]
                    + (["[mm]"] if si else []),
                    rows,
                    set(range(5)),
                )
            )
        cap = (
            "<b>Harmonic content of the response</b> from Omega = "
            f"{r.num('harmonics.omega_range.0', '.3g')} to {r.num('harmonics.omega_range.1', '.3g')} "
            f"({r.num('harmonics.n_points', 'd')} periodic orbits, each started from the previous one as "
            "in a run-up): amplitudes 2|c_k| of the first "
            f"{r.num('harmonics.kmax', 'd')} harmonics of the crank frequency. The k-th harmonic peaks "
            "near Omega = 1/k (dotted lines): the superharmonic resonances."
        )
        out.append(fig(r, figs, "harmonics", cap, "harmonic content"))
    return "".join(out)
