"""The superharmonic resonances: their peaks and tongues.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import has, num, table, val
from cranksynth.report.data import ReportData
from cranksynth.report.sections.common import failed, fig


def section_superharmonic(d: ReportData, figs: dict) -> str:
    s = d.superharmonic
    out = [failed(s)]
    si = d.design.scales is not None
    if s.curves is not None:
        rows = []
        for c in s.curves:
            rows.append(
                [num(c.order, "d"), num(c.omega, ".6g")]
                + ([num(c.rpm, ".1f")] if si else [])
                + [num(c.at_design, ".4e")]
                + ([num(c.at_design_mm, ".4g")] if si else [])
                + [num(c.grid_min_S, ".4g"), num(c.grid_min_amplitude, ".4e")]
            )
        head = (
            ["harmonic k", "Omega"]
            + (["rpm"] if si else [])
            + ["2|c_k| at this design"]
            + (["[mm]"] if si else [])
            + ["S of the smallest on the grid", "smallest 2|c_k|"]
        )
        n_s = len(s.S)
        bounded = ""
        if s.bounded is not None and val(s.n_asked) != n_s:
            bounded = (
                " For the distributed rod at most "
                f"{num(s.bounded.max_points, 'd')} values of S are computed (the study "
                f"asked for {num(s.n_asked, 'd')}); the smallest amplitude below is the "
                "smallest at those values."
            )
        out.append(
            f"<p>The superharmonic resonances: the k-th harmonic of the response at Omega = 1/k, "
            f"against the mass ratio S over a grid of {num(s.n_points, 'd')} values from "
            f"{num(s.S[0], 'g')} to "
            f"{num(s.S[n_s - 1], 'g')}.{bounded}</p>"
        )
        out.append(table(head, rows, set(range(len(head)))))
        parts = [
            f"order {num(c.order, 'd')} at Omega = {num(c.omega, '.4g')}"
            for c in s.curves
        ]
        cap = (
            "<b>Superharmonic amplitudes against the mass ratio.</b> One panel per harmonic ("
            + "; ".join(parts)
            + "), amplitude 2|c_k| on a log scale, from periodic orbits along the S "
            f"grid. The dashed line is this design (S = {num(s.design_S, '.4g')})"
            "; where available, the multiple-scales S that suppresses the superharmonic and the optimized "
            "S are marked."
        )
        out.append(fig(figs, "superharmonic", cap, "superharmonic amplitudes against S"))
    h = d.harmonics
    out.append(failed(h))
    if has(h.amplitude):
        rows = []
        for p in h.superharmonic_peaks or ():
            rows.append(
                [num(p.order, "d"), num(p.omega, ".5g")]
                + ([num(p.rpm, ".1f")] if si else [])
                + [num(p.amplitude, ".4e")]
                + ([num(p.amplitude_mm, ".4g")] if si else [])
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
            f"{num(h.omega_range[0], '.3g')} to {num(h.omega_range[1], '.3g')} "
            f"({num(h.n_points, 'd')} periodic orbits, each started from the previous one as "
            "in a run-up): amplitudes 2|c_k| of the first "
            f"{num(h.kmax, 'd')} harmonics of the crank frequency. The k-th harmonic peaks "
            "near Omega = 1/k (dotted lines): the superharmonic resonances."
        )
        out.append(fig(figs, "harmonics", cap, "harmonic content"))
    return "".join(out)
